"""The two ways a mapping driver moves: exploring and navigating ([Thr98] section 2.5).

:class:`ExploreDriver` heads for what its map has not seen yet; :class:`GoalDriver` drives to a
goal, taking the unexplored for free. Both are :class:`~thrunmap.exploration.driver.MappingDriver`
subclasses that say which cells are the value function's zeros and when the run ends.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from ..geometry import GridSpec, Pose
from ..io.records import Record, ScanRecord
from ..sensing.network import SonarNetwork
from .driver import MappingDriver

__all__ = [
    "ExploreDriver",
    "GoalDriver",
]


class ExploreDriver(MappingDriver):
    """Exploration ([Thr98] section 2.5): head for what the map has not seen yet.

    V = 0 on the frontier: the unexplored cells of ``area`` (the region to explore; default
    the whole grid) that the robot has not yet had within ``look`` metres of itself, next to
    cells the map holds for free, in unexplored space the robot would fit in; free evidence
    the map still holds back counts as seen. Without a frontier (early on, when all free
    evidence is still held back), V = 0 on all of that unexplored space, held back or not.
    The run ends when no goal is reachable.

    Parameters
    ----------
    spec : GridSpec
        The robot's map, map frame, metres; as :class:`MappingDriver`.
    interpreter : SonarNetwork
        As :class:`MappingDriver`.
    look : float
        Metres: a cell that was this close to the robot and is still unexplored is no goal.
    area : (H, W) ndarray of bool, optional
        The cells worth exploring, on ``spec`` (default all).
    **kwargs
        The other options of :class:`MappingDriver`.
    """

    def __init__(
        self,
        spec: GridSpec,
        interpreter: SonarNetwork,
        *,
        look: float = 2.0,
        area: NDArray[np.bool_] | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init__(spec, interpreter, **kwargs)
        self.area = np.ones(spec.shape, dtype=bool) if area is None else area
        n = math.floor(look / spec.resolution)
        offsets = np.arange(-n, n + 1)
        self._look_disc = np.hypot(*np.meshgrid(offsets, offsets)) * spec.resolution <= look
        # Cells that were within ``look`` of the robot at some scan. One of them still
        # unexplored is one the sonar cannot interpret even from close by (inside a wall, at
        # the far side of a thick one): going back to it again teaches nothing, and chasing
        # such cells along the walls cost map1 a thousand seconds for 0.1 % of its free space.
        self._looked = np.zeros(spec.shape, dtype=bool)

    def observe(self, record: Record) -> None:
        """As :meth:`MappingDriver.observe`; a scan also marks the cells within ``look``."""
        if isinstance(record, ScanRecord) and record.kind == "sonar" and self.true_pose is not None:
            self._stamp(self._looked, self._look_disc, self.belief(self.true_pose))
        super().observe(record)

    def _goals(
        self,
        explored: NDArray[np.bool_],
        passable: NDArray[np.bool_],
        p: NDArray[np.float64],
    ) -> NDArray[np.bool_]:
        unexplored = ~explored & passable & ~self._looked & self.area
        # What the map has seen counts the free evidence still held back: it goes in seconds
        # later, and a robot that waited for it would drive into rooms it has already seen.
        pending = self.grid.pending
        unseen = unexplored & ~pending
        if self._disc is not None:
            # Worth a trip only where the robot would fit: unexplored space at least its
            # diameter across (an opening by its disc), not the thin bands the sonar leaves
            # along walls, which hold no free C-space.
            unexplored = ndimage.binary_opening(unexplored, structure=self._disc)
            unseen = ndimage.binary_opening(unseen, structure=self._disc)
        # The frontier ([Yam97]): the unexplored cells next to space the map holds for free.
        # Unexplored space beyond a wall is then reached through its doorway, not by way of
        # the wall's weak cells (passable at a cost, for doorways seen from the side).
        known_free = (explored & (p < self.occupied)) | pending
        front = unseen & ndimage.binary_dilation(known_free, structure=np.ones((3, 3), bool))
        # No frontier: at the start, when all free evidence beyond 1 m is held back, or when
        # the unseen space left lies behind free evidence still held back. Then head for the
        # unexplored space itself, held back or not.
        return front if front.any() else unexplored


class GoalDriver(MappingDriver):
    """Point-to-point navigation: V = 0 at the goal.

    Unexplored cells count as free, the
    optimistic assumption; the run ends when the robot is within ``tolerance`` of it, or when
    the map leaves no way there. A refused leg makes the robot wait and look (it is in front of
    something its map does not yet show, such as a door that closed) rather than give up the
    way.

    Parameters
    ----------
    spec : GridSpec
        The robot's map, map frame, metres; as :class:`MappingDriver`.
    interpreter : SonarNetwork
        As :class:`MappingDriver`.
    goal : tuple of (float, float)
        The goal, the robot's map frame, metres.
    tolerance : float
        Metres from the goal (by the robot's belief) at which it counts as reached.
    hold : float
        Seconds to hold still and look when a leg over cells the map holds for free is refused.
    patience : float
        Seconds of refused legs after which the way is left out.
    **kwargs
        The other options of :class:`MappingDriver` (``block`` and ``doubt`` default to 0).
    """

    # Navigating judges an unreached leg by distance alone (within 0.8 m of its point it
    # counts as reached), as the door experiment was measured.
    refused_at_once = False
    # Each leg is driven to a stop on its point: the last one ends at the goal.
    handoff = 0.0

    def __init__(
        self,
        spec: GridSpec,
        interpreter: SonarNetwork,
        goal: tuple[float, float],
        *,
        tolerance: float = 0.3,
        hold: float = 1.0,
        patience: float = 30.0,
        **kwargs: Any,
    ) -> None:
        # Navigating, an occupied cell is an obstacle (no benefit of the doubt: the robot is
        # not looking for doors, and a door that closed must stop being a way through).
        kwargs.setdefault("block", 0.0)
        kwargs.setdefault("doubt", 0.0)
        # Nor is free evidence held back: a doorway the robot looks through must open at once,
        # or it routes round while the free evidence waits (the occupied evidence does not).
        kwargs.setdefault("free_lag", 0)
        # And the paper's integration: the "walls" integration stops free evidence at the
        # cells the wide cone first called occupied, so an open door seen from afar would
        # stay closed in the map.
        kwargs.setdefault("integration", "paper")
        super().__init__(spec, interpreter, **kwargs)
        self.goal, self.tolerance, self.hold, self.patience = goal, tolerance, hold, patience
        self._waiting_since: float | None = None
        self.reached = False
        self._hold_until = -math.inf
        self._goal_cells = np.zeros(spec.shape, dtype=bool)
        r, c = self.cell_of(*goal)
        self._goal_cells[r, c] = True

    def _goals(
        self,
        explored: NDArray[np.bool_],
        passable: NDArray[np.bool_],
        p: NDArray[np.float64],
    ) -> NDArray[np.bool_]:
        passable |= self._goal_cells
        return self._goal_cells

    def _done(self, *, reached: bool) -> None:
        self.stats.finished = True
        self.reached = reached
        self.stats.unreachable = not reached

    def _early_done(self, me: Pose) -> bool:
        if math.hypot(me.x - self.goal[0], me.y - self.goal[1]) <= self.tolerance:
            self._done(reached=True)
            return True
        return False

    def _on_unreached(self, cell: tuple[int, int], t: float, path: list[tuple[int, int]]) -> bool:
        # The way led through unexplored cells, assumed free: they are not; leave them (and
        # the unexplored cells next to them) out. A way over cells the map holds for free:
        # the map is wrong there (a door that closed); wait and look, the map will learn.
        unknown = ~self.grid.explored & ~self._banned & ~self._goal_cells
        if self._leave_out(path, unknown):
            return False
        if self._waiting_since is None:
            self._waiting_since = t
        elif t - self._waiting_since > self.patience:
            # Waited long enough and the way is still refused: the map is wrong somewhere the
            # robot cannot see from here. Leave the way out beyond the robot's own cells.
            for r, c in path[3:]:
                self._banned[max(0, r - 1) : r + 2, max(0, c - 1) : c + 2] = True
            self._banned &= ~self._goal_cells
            self._waiting_since = None
            return False
        self._hold_until = t + self.hold
        return True

    def next_goal(self, pose: Pose, t: float) -> tuple[float, float] | None:
        """As :meth:`MappingDriver.next_goal`; while holding still, the robot's position."""
        if t < self._hold_until:
            self.stats.holds += 1
            return pose.x, pose.y
        if not self._unreached(self.belief(pose), t) and self._last is not None:
            self._waiting_since = None  # the last leg was driven: no longer waiting
        return super().next_goal(pose, t)
