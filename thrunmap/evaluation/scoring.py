"""Scoring a map against ground truth: the world a simulated log carries, and its true poses.

A map built from odometry or estimated poses lives in its own frame; it is tied to the world
by its anchor (the first integrated scan's time and pose, recorded in map.npz) and the true
pose at that time. Every explored cell is compared with the ground-truth C-space at its
centre (occupied unless the robot can reach it and stand there).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..geometry import Pose
from ..mapping.occupancy import MapData
from ..mapping.trajectory import Trajectory
from ..sim.raster import reachable_free, world_grid_spec
from ..sim.world import World
from .metrics import accuracy, auc, cross_entropy

__all__ = ["score_map"]


def _map_to_world(data: MapData, truth: Trajectory) -> Pose:
    anchor = data.metadata.get("anchor")
    if data.metadata.get("poses") == "truth" or not anchor:
        return Pose(0.0, 0.0, 0.0)
    true = truth.at(float(anchor["t"]), tolerance=0.5)
    if true is None:
        return Pose(0.0, 0.0, 0.0)
    x, y, theta = anchor["pose"]
    return true.compose(Pose(x, y, theta).inverse())


def score_map(data: MapData, world: World, truth: Trajectory) -> dict[str, Any]:
    """Cross-entropy, accuracy (threshold 0.5), AUC on explored cells, and the fraction of the
    ground-truth free C-space (at the map's resolution) that the map explored."""
    spec = data.spec
    fine = world_grid_spec(world, min(0.05, spec.resolution / 3.0))
    free_fine = reachable_free(world, fine)
    transform = _map_to_world(data, truth)
    rows, cols = np.nonzero(data.explored)
    mx = spec.origin_x + (cols + 0.5) * spec.resolution
    my = spec.origin_y + (rows + 0.5) * spec.resolution
    c, s = math.cos(transform.theta), math.sin(transform.theta)
    wx = transform.x + c * mx - s * my
    wy = transform.y + s * mx + c * my
    occupied = ~fine.lookup(free_fine, wx, wy, outside=False)
    p = data.probabilities[rows, cols].astype(np.float64)
    truth_free_cells = int(reachable_free(world, world_grid_spec(world, spec.resolution)).sum())
    explored_free = int((~occupied).sum())
    target = occupied.astype(np.float64)
    return {
        "explored_cells": len(rows),
        "cross_entropy": cross_entropy(p, target),
        "accuracy": accuracy(p, target),
        "auc": auc(p, target),
        "free_explored_fraction": explored_free / truth_free_cells if truth_free_cells else 0.0,
        "truth_free_cells": truth_free_cells,
        "map_to_world": [transform.x, transform.y, transform.theta],
    }
