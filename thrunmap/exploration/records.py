"""What a mapping driver reports about its own run ([Thr98] section 2.5).

The value function now and then (:class:`ValueSnapshot`), the cost of each value-function update
(:class:`PlannerCost`) and what the driver did, as the robot itself knows it
(:class:`ExplorationStats`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..geometry import Pose
from ..planning.grid import SweepStats

__all__ = [
    "ExplorationStats",
    "PlannerCost",
    "ValueSnapshot",
]


@dataclass(frozen=True)
class ValueSnapshot:
    """The value function at one moment of a run, for the picture of [Thr98] Fig. 12 (a).

    Attributes
    ----------
    t : float
        Seconds since the start of the log.
    values : (H, W) ndarray of float32
        V over the robot's map, in cells of travel; inf where impassable or cut off.
    pose : Pose
        The robot's pose then, in its map's frame (metres and radians).
    """

    t: float
    values: NDArray[np.float32]
    pose: Pose


@dataclass
class PlannerCost:
    """Backups and wall-clock seconds of each value-function update, for one way of planning.

    Attributes
    ----------
    backups : list of int
        Bellman backups of each update.
    seconds : list of float
        Wall-clock seconds of each update.
    """

    backups: list[int] = field(default_factory=list)
    seconds: list[float] = field(default_factory=list)

    def add(self, sweep: SweepStats, seconds: float) -> None:
        """Note one update: its sweep's backups and its wall-clock ``seconds``.

        Parameters
        ----------
        sweep : SweepStats
            The update's sweep statistics (its ``backups`` are kept).
        seconds : float
            The update's wall-clock time, seconds.
        """
        self.backups.append(sweep.backups)
        self.seconds.append(seconds)

    def summary(self) -> dict[str, float]:
        """Summarise the updates: mean, median and largest figures per update.

        The first update, from scratch for
        every method, is left out, so the figures say what a re-plan costs.

        Returns
        -------
        dict of str to float
            ``updates`` (count), ``backups_mean``, ``backups_median``, ``backups_max``,
            ``seconds_mean``, ``seconds_median``, ``seconds_max``; only ``updates`` (0)
            when there was no update after the first.
        """
        b, s = np.array(self.backups[1:], dtype=float), np.array(self.seconds[1:])
        if len(b) == 0:
            return {"updates": 0}
        return {
            "updates": len(b),
            "backups_mean": float(b.mean()),
            "backups_median": float(np.median(b)),
            "backups_max": float(b.max()),
            "seconds_mean": float(s.mean()),
            "seconds_median": float(np.median(s)),
            "seconds_max": float(s.max()),
        }


@dataclass
class ExplorationStats:
    """What a driver did and what its planning cost, as the robot itself knows it.

    Attributes
    ----------
    goals, updates, backups, resets, holds : int
        Goals chosen, value-function updates, their Bellman backups and cells reset, and the
        times the robot held still to look.
    finished : bool
        Nothing left to explore, or the goal reached (or found unreachable).
    unreachable : bool
        Navigating: the map left no way to the goal.
    coverage : list of (float, int)
        At each value-function update: the time (seconds) and the explored cells of the
        robot's map.
    scans : int
        Sonar scans integrated.
    times : list of float
        Each integrated scan's time, seconds.
    estimates : list of Pose
        The pose each scan was integrated at (the true pose when mapping at true poses, else
        the tracker's estimate), map frame.
    planner : dict of str to PlannerCost
        With ``compare_planners``: the cost of every update done four ways.
    """

    goals: int = 0
    updates: int = 0
    backups: int = 0
    resets: int = 0
    holds: int = 0
    finished: bool = False
    unreachable: bool = False
    coverage: list[tuple[float, int]] = field(default_factory=list)
    scans: int = 0
    times: list[float] = field(default_factory=list)
    estimates: list[Pose] = field(default_factory=list)
    planner: dict[str, PlannerCost] = field(default_factory=dict)
