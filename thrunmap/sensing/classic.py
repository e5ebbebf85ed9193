"""The classic inverse sonar model: each reading interpreted on its own.

The hand-made model of Moravec and Elfes, the baseline the learned network of [Thr98]
section 2.1 is compared with; it answers in configuration space on a :class:`LocalGrid`, behind
the same :class:`~thrunmap.sensing.local_grid.Interpreter` interface.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .local_grid import LocalGrid, check_ranges

__all__ = ["ClassicSonarModel"]


@dataclass
class ClassicSonarModel:
    """The classic hand-made inverse sonar model: each reading on its own (Moravec and Elfes).

    Inside a reading's cone (``cone_deg`` wide about the transducer axis): cells nearer than
    the reading minus the robot ``radius`` are free (``p_free``), cells within ``radius`` of
    the reading are occupied (``p_occ``, the echoing surface grown to configuration space),
    cells beyond are unknown (0.5). A reading at ``max_range`` or beyond (no echo; +inf, REP
    117's no return, is the same to a sonar, which often hears nothing from a smooth wall met
    at a shallow angle) says nothing (``no_echo_free`` metres of free space in front of it
    instead, if positive); NaN says nothing. Where cones
    overlap, the readings' log-odds add. The baseline the network of [Thr98] section 2.1 is
    compared with.

    Attributes
    ----------
    count : int
        Sonars in the ring, sensor k pointing at ``k * 2 pi / count``.
    max_range : float
        The sonar's maximum range, metres; a reading there is no echo.
    resolution : float
        Cell size of the local grid, metres.
    cone_deg : float
        Full opening angle of a reading's cone, degrees.
    radius : float
        The robot's radius, metres.
    p_free, p_occ : float
        P(occupied) of a free and of an occupied cell in one reading's cone.
    no_echo_free : float
        Free space in front of a reading with no echo, metres (0: none).
    grid : LocalGrid
        The local grid, set from ``resolution`` and ``max_range``.
    """

    count: int = 24
    max_range: float = 6.5
    resolution: float = 0.15
    cone_deg: float = 25.0
    radius: float = 0.25
    p_free: float = 0.3
    p_occ: float = 0.75
    no_echo_free: float = 0.0
    grid: LocalGrid = field(init=False)

    def __post_init__(self) -> None:
        """Lay out the local grid and the (sensor, cell) pairs inside each cone."""
        self.grid = LocalGrid(self.resolution, self.max_range)
        axes = np.arange(self.count) * (2 * math.pi / self.count)
        off = np.angle(np.exp(1j * (self.grid.bearing[None, :] - axes[:, None])))
        inside = np.abs(off) <= math.radians(self.cone_deg) / 2
        # (pairs of sensor, cell) inside the cone: a sparse list keeps the work per scan small.
        self._sensor, self._cell = np.nonzero(inside)

    def local_maps(self, ranges: NDArray[np.float32]) -> NDArray[np.float32]:
        """Interpret scans reading by reading as local grids of P(occupied).

        Parameters
        ----------
        ranges : (B, count) or (count,) ndarray of float32
            Sonar scans, metres; ``max_range`` (or +inf) for no echo, NaN for an invalid
            reading (it says nothing).

        Returns
        -------
        (B, size, size) ndarray of float32
            P(occupied) on :attr:`grid`, robot frame, 0.5 where no reading says anything.

        Raises
        ------
        ModelError
            The scans do not have ``count`` beams.
        """
        r = check_ranges(ranges, self.count, "The classic sonar model")
        d = self.grid.distance[self._cell]
        reading = r[:, self._sensor].astype(np.float64)  # (B, pairs)
        valid = np.isfinite(reading) | np.isposinf(reading)
        no_echo = valid & (reading >= self.max_range - 1e-6)
        free_to = np.where(no_echo, self.no_echo_free, reading - self.radius)
        lf, lo = _logit(self.p_free), _logit(self.p_occ)
        contrib = np.where(d < free_to, lf, 0.0)
        contrib = np.where(~no_echo & (np.abs(d - reading) <= self.radius), lo, contrib)
        contrib = np.where(valid, contrib, 0.0)
        total = np.zeros((r.shape[0], len(self.grid.distance)))
        for b in range(r.shape[0]):
            total[b] = np.bincount(self._cell, weights=contrib[b], minlength=total.shape[1])
        return self.grid.unflatten((1.0 / (1.0 + np.exp(-total))).astype(np.float32))


def _logit(p: float) -> float:
    """Return the log-odds of probability ``p``."""
    return math.log(p / (1.0 - p))
