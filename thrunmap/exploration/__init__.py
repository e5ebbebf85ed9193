"""Mapping drivers: a robot that maps as it goes and moves by its own value function."""

from __future__ import annotations

from .drivers import (
    ExplorationStats,
    ExploreDriver,
    GoalDriver,
    MappingDriver,
    PlannerCost,
    init_log_odds,
)

__all__ = [
    "ExplorationStats",
    "ExploreDriver",
    "GoalDriver",
    "MappingDriver",
    "PlannerCost",
    "init_log_odds",
]
