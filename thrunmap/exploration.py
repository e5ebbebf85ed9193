"""Autonomous exploration ([Thr98] section 2.5): a simulator driver that maps as it goes and
moves by steepest descent in the exploration value function.

The driver integrates every sonar scan into its own occupancy grid (the shipped network and
Bayes, at the true pose of the scan) and, whenever the simulator asks for the next goal, brings
the value function up to date: V = 0 on unexplored cells, value iteration over the explored
free cells (a step into cell b costs ``step * (1 + k P(occupied at b))``; cells above the
occupancy threshold are impassable), with the selective reset and the bounding box of
:class:`thrunmap.planning.ValueIteration` when the map changed. The goal is the point
``lookahead`` metres along the steepest descent from the robot's cell (or where the descent
reaches unexplored space, if sooner). The run ends when no unexplored cell is reachable.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .geometry import GridSpec, Pose
from .logs import OdomRecord, Record, ScanRecord
from .occupancy import OccupancyGrid
from .planning import SweepStats, ValueIteration, descend_path
from .sensor_model import Interpreter

__all__ = ["ExplorationStats", "ExploreDriver"]


@dataclass
class ExplorationStats:
    """What exploring cost: goals chosen, value-iteration updates and their backups, the time
    of the last goal, and why it stopped."""

    goals: int = 0
    updates: int = 0
    backups: int = 0
    resets: int = 0
    finished: bool = False
    coverage: list[tuple[float, int]] = field(default_factory=list)


class ExploreDriver:
    """Chooses goals by the exploration value function over its own map."""

    # A leg is 2 m: if it takes longer than this, the goal is dropped and a new one chosen.
    leg_timeout = 15.0

    def __init__(
        self,
        spec: GridSpec,
        interpreter: Interpreter,
        *,
        occupied: float = 0.5,
        k: float = 2.0,
        lookahead: float = 2.0,
    ) -> None:
        self.grid = OccupancyGrid(spec, gamma=1.0)
        self.interpreter = interpreter
        self.occupied, self.k, self.lookahead = occupied, k, lookahead
        self.pose: Pose | None = None
        self.vi: ValueIteration | None = None
        self.stats = ExplorationStats()
        self._banned = np.zeros(spec.shape, dtype=bool)
        self._last: tuple[float, tuple[int, int]] | None = None

    def observe(self, record: Record) -> None:
        if isinstance(record, OdomRecord) and record.source == "truth":
            self.pose = record.pose
        elif isinstance(record, ScanRecord) and record.kind == "sonar" and self.pose is not None:
            local = self.interpreter.local_maps(record.ranges[None, :])[0]
            self.grid.integrate(local, self.pose, local_resolution=self.interpreter.grid.resolution)

    def _maps(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        explored = self.grid.explored
        p = self.grid.probabilities
        passable = (~explored | (p < self.occupied)) & ~self._banned
        goals = ~explored & passable
        weight = np.where(explored, 1.0 + self.k * p, 1.0)
        return passable, goals, weight

    def next_goal(self, pose: Pose, t: float) -> tuple[float, float] | None:
        spec = self.grid.spec
        cell = (
            int(np.floor((pose.y - spec.origin_y) / spec.resolution)),
            int(np.floor((pose.x - spec.origin_x) / spec.resolution)),
        )
        if self._last is not None:
            r, c = self._last[1]
            gx = spec.origin_x + (c + 0.5) * spec.resolution
            gy = spec.origin_y + (r + 0.5) * spec.resolution
            if math.hypot(pose.x - gx, pose.y - gy) > 0.8:
                # The last goal was not reached (the simulator could not plan to it, or the
                # leg timed out: it lies in something the map has not seen yet): leave its
                # neighbourhood out of the value function.
                self._banned[max(0, r - 3) : r + 4, max(0, c - 3) : c + 4] = True
        passable, goals, weight = self._maps()
        passable[cell] = True
        if self.vi is None:
            self.vi = ValueIteration(passable, goals, weight=weight)
            sweep: SweepStats = self.vi.solve()
        else:
            sweep = self.vi.update_map(passable, goals, weight)
        self.stats.updates += 1
        self.stats.backups += sweep.backups
        self.stats.resets += sweep.resets
        self.stats.coverage.append((t, int(self.grid.explored.sum())))
        if not math.isfinite(self.vi.values[cell]):
            self.stats.finished = True
            return None
        path = descend_path(self.vi.values, passable, cell, weight)
        if len(path) < 2:
            self.stats.finished = True
            return None
        steps = max(1, round(self.lookahead / spec.resolution))
        target = path[min(len(path) - 1, steps)]
        self._last = (t, target)
        self.stats.goals += 1
        r, c = target
        return (
            spec.origin_x + (c + 0.5) * spec.resolution,
            spec.origin_y + (r + 0.5) * spec.resolution,
        )
