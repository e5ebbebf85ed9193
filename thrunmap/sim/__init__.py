"""The simulator, the one source of ground truth.

Worlds (``world``) and their catalogue
(``worlds``), the procedural office (``generator``), ground-truth rasters (``raster``), ray
casting (``raycast``), sonar and laser (``sonar``), the robot and its odometry (``robot``),
the coverage tour (``route``) and the simulation loop with its ``Driver`` protocol
(``simulator``). It writes logs through ``io``; the mapping side never imports it, so that it
works on logs from real robots.
"""

from __future__ import annotations

from .generator import OfficeDoor, OfficePlan, office_plan, office_world
from .raster import (
    GridStats,
    cspace_grid,
    distance_field,
    grid_stats,
    independent_cycles,
    obstacle_grid,
    reachable_free,
    world_grid_spec,
)
from .raycast import cast_rays
from .robot import DriveLimits, Odometer, OdometryModel, integrate_arc
from .route import PlanningGrid, plan_tour
from .simulator import Driver, SimConfig, SimSummary, TourDriver, run_simulation
from .sonar import LaserModel, SonarModel, simulate_laser, simulate_sonar, sonar_true_ranges
from .world import (
    FORMAT,
    Boxes,
    Door,
    FloorPatch,
    Obstacles,
    Person,
    World,
    world_from_dict,
    world_from_text,
    world_variant,
)
from .worlds import bundled_world_names, load_world

__all__ = [
    "FORMAT",
    "Boxes",
    "Door",
    "DriveLimits",
    "Driver",
    "FloorPatch",
    "GridStats",
    "LaserModel",
    "Obstacles",
    "Odometer",
    "OdometryModel",
    "OfficeDoor",
    "OfficePlan",
    "Person",
    "PlanningGrid",
    "SimConfig",
    "SimSummary",
    "SonarModel",
    "TourDriver",
    "World",
    "bundled_world_names",
    "cast_rays",
    "cspace_grid",
    "distance_field",
    "grid_stats",
    "independent_cycles",
    "integrate_arc",
    "load_world",
    "obstacle_grid",
    "office_plan",
    "office_world",
    "plan_tour",
    "reachable_free",
    "run_simulation",
    "simulate_laser",
    "simulate_sonar",
    "sonar_true_ranges",
    "world_from_dict",
    "world_from_text",
    "world_grid_spec",
    "world_variant",
]
