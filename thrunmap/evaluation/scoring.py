"""Scoring a map against ground truth: the world a simulated log carries, and its true poses.

A map built from odometry or estimated poses lives in its own frame; it is tied to the world
by its anchor (the first integrated scan's time and pose, recorded in map.npz) and the true
pose at that time. Every explored cell is compared with the ground-truth C-space at its
centre (occupied unless the robot can reach it and stand there).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..geometry import Pose
from ..io.maps import MapData
from ..sim.raster import reachable_free, world_grid_spec
from ..sim.world import World
from ..trajectory import Trajectory
from .metrics import accuracy, auc, cross_entropy

__all__ = ["MapScore", "score_map"]


@dataclass(frozen=True)
class MapScore:
    """A map against the ground truth, as ``map_score.json`` and ``score-map --json`` hold it.

    Attributes
    ----------
    explored_cells : int
        Explored cells of the map, all of them scored.
    cross_entropy : float
        Mean cross-entropy of P(occupied) against the true C-space, nats per cell.
    accuracy : float
        Fraction of explored cells on the right side of P = 0.5.
    auc : float
        Area under the ROC curve of P(occupied) for the true occupancy.
    free_explored_fraction : float
        Explored free cells over the reachable free cells of the world at the map's
        resolution.
    truth_free_cells : int
        Reachable free cells of the world at the map's resolution.
    map_to_world : tuple of float
        (x, y, theta), metres and radians: the map frame in the world frame.
    """

    explored_cells: int
    cross_entropy: float
    accuracy: float
    auc: float
    free_explored_fraction: float
    truth_free_cells: int
    map_to_world: tuple[float, float, float]

    def as_dict(self) -> dict[str, Any]:
        """Return the score as JSON values (the field names as keys; ``map_to_world`` a list).

        Returns
        -------
        dict of str to Any
            One entry per field.
        """
        return {
            "explored_cells": self.explored_cells,
            "cross_entropy": self.cross_entropy,
            "accuracy": self.accuracy,
            "auc": self.auc,
            "free_explored_fraction": self.free_explored_fraction,
            "truth_free_cells": self.truth_free_cells,
            "map_to_world": list(self.map_to_world),
        }


def _map_to_world(data: MapData, truth: Trajectory) -> Pose:
    """Return the map frame in the world frame, from the map's anchor and the true poses."""
    anchor = data.metadata.get("anchor")
    if data.metadata.get("poses") == "truth" or not anchor:
        return Pose(0.0, 0.0, 0.0)
    true = truth.at(float(anchor["t"]), tolerance=0.5)
    if true is None:
        return Pose(0.0, 0.0, 0.0)
    x, y, theta = anchor["pose"]
    return true.compose(Pose(x, y, theta).inverse())


def score_map(data: MapData, world: World, truth: Trajectory) -> MapScore:
    """Score a map's explored cells against the ground-truth C-space at their centres.

    Parameters
    ----------
    data : MapData
        The map; its metadata's ``anchor`` (first scan's time and pose) ties its frame to the
        world unless its ``poses`` are "truth".
    world : World
        The log's world.
    truth : Trajectory
        The true poses, map frame.

    Returns
    -------
    MapScore
        Cross-entropy, accuracy (threshold 0.5) and AUC on explored cells, and the fraction of
        the ground-truth free C-space (at the map's resolution) that the map explored.
    """
    spec = data.spec
    fine = world_grid_spec(world, min(0.05, spec.resolution / 3.0))
    free_fine = reachable_free(world, fine)
    transform = _map_to_world(data, truth)
    rows, cols = np.nonzero(data.explored)
    mx = spec.xs_of_cols(cols)
    my = spec.ys_of_rows(rows)
    c, s = math.cos(transform.theta), math.sin(transform.theta)
    wx = transform.x + c * mx - s * my
    wy = transform.y + s * mx + c * my
    occupied = ~fine.lookup(free_fine, wx, wy, outside=False)
    p = data.probabilities[rows, cols].astype(np.float64)
    truth_free_cells = int(reachable_free(world, world_grid_spec(world, spec.resolution)).sum())
    explored_free = int((~occupied).sum())
    target = occupied.astype(np.float64)
    return MapScore(
        explored_cells=len(rows),
        cross_entropy=cross_entropy(p, target),
        accuracy=accuracy(p, target),
        auc=auc(p, target),
        free_explored_fraction=explored_free / truth_free_cells if truth_free_cells else 0.0,
        truth_free_cells=truth_free_cells,
        map_to_world=(transform.x, transform.y, transform.theta),
    )
