"""Planning ([Thr98] sections 2.5, 3.2 and 4).

Grid planning by value iteration with the selective reset and bounding box, the exact shortest-path
engine and steepest descent (``grid``); the hierarchical planner over the region graph, its
hop-count and triplet plans (``hierarchy``); the metric topological planner over the critical
lines (``metric``); and the loss and efficiency experiment of Tables 2 and 3 (``loss``).
"""

from __future__ import annotations

from .grid import (
    MOVES,
    ROW_MAJOR,
    SweepStats,
    ValueIteration,
    descend_path,
    descent_pointers,
    move_graph,
    restrict_graph,
    shortest_costs,
)
from .hierarchy import (
    HierarchicalPlan,
    PlanError,
    PlanSummary,
    build_tables,
    check_tables,
    hop_plan,
    path_length,
    plan_query,
    plan_triples,
    region_plans,
    triplet_pointers,
)
from .loss import LossBin, LossReport, LossResult, evaluate_loss, sample_cells
from .metric import Candidate, Line, LineGraph, lines_from_topology, loop_erased

__all__ = [
    "MOVES",
    "ROW_MAJOR",
    "Candidate",
    "HierarchicalPlan",
    "Line",
    "LineGraph",
    "LossBin",
    "LossReport",
    "LossResult",
    "PlanError",
    "PlanSummary",
    "SweepStats",
    "ValueIteration",
    "build_tables",
    "check_tables",
    "descend_path",
    "descent_pointers",
    "evaluate_loss",
    "hop_plan",
    "lines_from_topology",
    "loop_erased",
    "move_graph",
    "path_length",
    "plan_query",
    "plan_triples",
    "region_plans",
    "restrict_graph",
    "sample_cells",
    "shortest_costs",
    "triplet_pointers",
]
