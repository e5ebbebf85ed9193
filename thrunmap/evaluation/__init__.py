"""Scores against ground truth, for reports and tables.

Map scores against the world a simulated log carries (``scoring``), the probabilistic metrics
(``metrics``), the relation metric of Kümmerle et al. (``relations``), trajectory errors
(``trajectory``) and log summaries (``info``). It reads ground truth (the world attached to a log)
through the simulator's rasters. ``topology_truth`` judges topologies of procedural office floors
against the rooms, doors and corridors they were drawn from (imported on its own).
"""

from __future__ import annotations

from .info import LogInfo, SonarStats, log_info
from .metrics import accuracy, auc, cross_entropy
from .relations import RelationScore, relation_errors
from .scoring import MapScore, score_map
from .trajectory import TrajectoryErrors, trajectory_errors

__all__ = [
    "LogInfo",
    "MapScore",
    "RelationScore",
    "SonarStats",
    "TrajectoryErrors",
    "accuracy",
    "auc",
    "cross_entropy",
    "log_info",
    "relation_errors",
    "score_map",
    "trajectory_errors",
]
