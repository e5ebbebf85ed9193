"""The thin layer the CLI calls: one function per stage, from files to files.

Stages: simulate, explore, build-grid and score-map, import carmen, localize, interpret and
train-net, extract-topology, plan and evaluate-loss. The top stage, and the only one where the
simulator's ground truth meets the mapping side.
"""

from __future__ import annotations

from ._files import StagedOutputs, check_outputs, staged_outputs
from .explore import (
    DoorWatch,
    DriveOptions,
    DriverReport,
    PlannerSummary,
    PositionError,
    TruthWatch,
    driver_report,
    make_driver,
    write_driver_outputs,
)
from .grid import GridOptions, GridResult, build_grid, grid_spec_for, score_map_files
from .importers import CarmenImport, CarmenSummary, drifted, import_carmen
from .localize import LocalizeJob, LocalizeReport, LocalizeRun, localize_log
from .pictures import world_picture
from .plan import LossExperiment, PlanResult, evaluate_loss_files, loss_table, plan_files
from .sensing import InterpretResult, interpret_log, train_model
from .sensors import check_sonar_layout, interpreter_for
from .simulate import simulate_to_log
from .topo import (
    FreeSpace,
    TopologyReport,
    export_ground_truth_map,
    extract_topology_files,
    load_free_space,
)

__all__ = [
    "CarmenImport",
    "CarmenSummary",
    "DoorWatch",
    "DriveOptions",
    "DriverReport",
    "FreeSpace",
    "GridOptions",
    "GridResult",
    "InterpretResult",
    "LocalizeJob",
    "LocalizeReport",
    "LocalizeRun",
    "LossExperiment",
    "PlanResult",
    "PlannerSummary",
    "PositionError",
    "StagedOutputs",
    "TopologyReport",
    "TruthWatch",
    "build_grid",
    "check_outputs",
    "check_sonar_layout",
    "drifted",
    "driver_report",
    "evaluate_loss_files",
    "export_ground_truth_map",
    "extract_topology_files",
    "grid_spec_for",
    "import_carmen",
    "interpret_log",
    "interpreter_for",
    "load_free_space",
    "localize_log",
    "loss_table",
    "make_driver",
    "plan_files",
    "score_map_files",
    "simulate_to_log",
    "staged_outputs",
    "train_model",
    "world_picture",
    "write_driver_outputs",
]
