"""Trajectories: poses at increasing times, and interpolation between them.

A base module: the log reader (:mod:`thrunmap.io`), the mapping stages and the evaluation all
carry trajectories, so the type lives below all of them. The TUM file format is in
:mod:`thrunmap.io.tum`; errors against a reference in :mod:`thrunmap.evaluation.trajectory`.
"""

from __future__ import annotations

from bisect import bisect_left
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .errors import ThrunmapError
from .geometry import Pose, wrap_angle

__all__ = ["Trajectory", "TrajectoryError"]


class TrajectoryError(ThrunmapError):
    """A trajectory file is unreadable or does not cover what it must."""


@dataclass(frozen=True)
class Trajectory:
    """Poses at increasing times.

    Attributes
    ----------
    times : tuple of float
        Increasing times, seconds (the log's clock).
    poses : tuple of Pose
        One pose per time, metres and radians; the frame is given by context (``odom`` for
        odometry, ``map`` for ground truth).
    """

    times: tuple[float, ...]
    poses: tuple[Pose, ...]

    @classmethod
    def of(cls, times: Sequence[float], poses: Sequence[Pose]) -> Trajectory:
        """Build a trajectory from parallel sequences.

        Parameters
        ----------
        times : sequence of float
            Increasing times, seconds.
        poses : sequence of Pose
            One pose per time, metres and radians.

        Returns
        -------
        Trajectory
            The poses at those times, as tuples.
        """
        return cls(tuple(times), tuple(poses))

    def __len__(self) -> int:
        """Return the number of poses."""
        return len(self.times)

    @property
    def start(self) -> float:
        """The first time, seconds."""
        return self.times[0]

    @property
    def end(self) -> float:
        """The last time, seconds."""
        return self.times[-1]

    def array(self) -> NDArray[np.float64]:
        """Return the poses as an array.

        Returns
        -------
        (N, 3) ndarray of float64
            x, y (metres) and theta (radians) per pose, in the trajectory's frame.
        """
        return np.array([[p.x, p.y, p.theta] for p in self.poses], dtype=np.float64).reshape(-1, 3)

    def at(self, t: float, *, tolerance: float = 1e-6) -> Pose | None:
        """Return the pose at a time, by linear interpolation (heading along the short arc).

        Parameters
        ----------
        t : float
            Time, seconds.
        tolerance : float
            How far (seconds) ``t`` may lie outside the trajectory's time span; such a time
            takes the first or last pose.

        Returns
        -------
        Pose or None
            The pose at ``t`` in the trajectory's frame; None when ``t`` lies outside the
            trajectory by more than ``tolerance``.
        """
        times = self.times
        if not times or t < times[0] - tolerance or t > times[-1] + tolerance:
            return None
        i = bisect_left(times, t)
        if i < len(times) and abs(times[i] - t) < 1e-9:
            return self.poses[i]
        if i == 0:
            return self.poses[0]
        if i >= len(times):
            return self.poses[-1]
        t0, t1 = times[i - 1], times[i]
        a = 0.0 if t1 == t0 else (t - t0) / (t1 - t0)
        p0, p1 = self.poses[i - 1], self.poses[i]
        return Pose(
            p0.x + a * (p1.x - p0.x),
            p0.y + a * (p1.y - p0.y),
            float(wrap_angle(p0.theta + a * float(wrap_angle(p1.theta - p0.theta)))),
        )
