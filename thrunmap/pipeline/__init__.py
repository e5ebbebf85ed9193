"""The thin layer the CLI calls: each function runs one stage from files to files."""

from __future__ import annotations

from .grid import GridOptions, build_grid, score_map_files
from .importers import CarmenImport, import_carmen
from .localize import LocalizeJob, localize_log
from .run import interpret_log, simulate_to_log, train_model
from .topo import FreeSpace, export_ground_truth_map, extract_topology_files, load_free_space

__all__ = [
    "CarmenImport",
    "FreeSpace",
    "GridOptions",
    "LocalizeJob",
    "build_grid",
    "export_ground_truth_map",
    "extract_topology_files",
    "import_carmen",
    "interpret_log",
    "load_free_space",
    "localize_log",
    "score_map_files",
    "simulate_to_log",
    "train_model",
]
