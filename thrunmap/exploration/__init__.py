"""Mapping drivers: a robot that maps as it goes ([Thr98] section 2.5).

It moves by its own value function, exploring the unexplored or navigating to a goal. The simulator
drives them through its ``Driver`` protocol; they use only the mapping side (occupancy grids,
position tracking, grid planning) and never import the simulator.
"""

from __future__ import annotations

from .driver import MappingDriver, init_log_odds
from .modes import ExploreDriver, GoalDriver
from .records import ExplorationStats, PlannerCost, ValueSnapshot

__all__ = [
    "ExplorationStats",
    "ExploreDriver",
    "GoalDriver",
    "MappingDriver",
    "PlannerCost",
    "ValueSnapshot",
    "init_log_odds",
]
