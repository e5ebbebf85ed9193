"""The thin layer the CLI calls: each function runs one stage from files to files."""

from __future__ import annotations

from .explore import DriveOptions, TruthWatch, driver_report, make_driver, write_driver_outputs
from .grid import GridOptions, build_grid, score_map_files
from .importers import CarmenImport, import_carmen
from .localize import LocalizeJob, localize_log
from .sensing import interpret_log, train_model
from .simulate import simulate_to_log
from .topo import FreeSpace, export_ground_truth_map, extract_topology_files, load_free_space

__all__ = [
    "CarmenImport",
    "DriveOptions",
    "FreeSpace",
    "GridOptions",
    "LocalizeJob",
    "TruthWatch",
    "build_grid",
    "driver_report",
    "export_ground_truth_map",
    "extract_topology_files",
    "import_carmen",
    "interpret_log",
    "load_free_space",
    "localize_log",
    "make_driver",
    "score_map_files",
    "simulate_to_log",
    "train_model",
    "write_driver_outputs",
]
