"""An analytic inverse beam model for laser scans, in configuration space.

The laser counterpart of the sonar interpretations ([Thr98] section 2.1): one scan in, a
robot-centred local grid of P(occupied) out, behind the same
:class:`~thrunmap.sensing.local_grid.Interpreter` interface.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .local_grid import LocalGrid, check_ranges

__all__ = ["LaserBeamModel"]


@dataclass
class LaserBeamModel:
    """An analytic inverse beam model for laser scans, in configuration space.

    A cell is occupied (``p_occ``) when one of the scan's hit points lies within the robot
    ``radius`` of it (the obstacle grown to C-space), free (``p_free``) when the robot's disc
    around it lies in the scan's free space (every beam through the disc reaches beyond it),
    and unknown (0.5) otherwise. A reading at ``max_range`` (no echo, the older logs' way of
    saying so) is free up to ``no_return_free`` metres (default 0: it says nothing, since a
    dropout looks the same). A reading of +inf is REP 117's "no return within range": in a
    run of at least ``no_return_run`` adjacent +inf beams it is free up to ``max_range`` (open
    space across a span of beams), while a lone one, which a dropout among hits also gives, is
    taken as a reading at ``max_range``. NaN says nothing. Beams are indexed in the direction of
    ``angle_increment`` and wrap around for a full-circle scanner.

    Attributes
    ----------
    angle_min : float
        Direction of beam 0, radians, robot frame.
    angle_increment : float
        Angle from one beam to the next, radians (negative: clockwise).
    beams : int
        Beams per scan.
    max_range : float
        The scanner's maximum range, metres; a reading there or beyond is no echo, and +inf is
        no return within it.
    resolution : float
        Cell size of the local grid, metres.
    local_range : float
        Radius of the local grid, metres (at most ``max_range``).
    radius : float
        The robot's radius, metres.
    p_free, p_occ : float
        P(occupied) of a free and of an occupied cell.
    no_return_free : float
        Free space along a beam with no echo (a reading at ``max_range``, or a lone +inf),
        metres (0: none).
    no_return_run : int
        Adjacent +inf beams from which each of them is free up to ``max_range`` (0: never).
    grid : LocalGrid
        The local grid, set from ``resolution``, ``local_range`` and ``max_range``.
    """

    angle_min: float
    angle_increment: float
    beams: int
    max_range: float = 30.0
    resolution: float = 0.15
    local_range: float = 8.0
    radius: float = 0.25
    p_free: float = 0.2
    p_occ: float = 0.85
    no_return_free: float = 0.0
    no_return_run: int = 3
    grid: LocalGrid = field(init=False)

    def __post_init__(self) -> None:
        """Lay out the local grid and, per cell, the beams that decide it."""
        self.grid = LocalGrid(self.resolution, min(self.local_range, self.max_range))
        inc = abs(self.angle_increment)
        own, self._full_circle = self._own_beam(self.grid.bearing)
        rel = self._rel(self.grid.bearing)
        covered = self._full_circle | (
            (own >= 0) & (own < self.beams) & (np.abs(rel - own * inc) <= inc)
        )
        self._beam = np.where(covered, np.clip(own, 0, self.beams - 1), 0)
        self._covered = covered
        self._angles = self.angle_min + np.arange(self.beams) * self.angle_increment
        self._cells = np.stack([self.grid.x, self.grid.y], axis=1)
        self._pairs = self._disc_beams(inc)

    def _rel(self, bearing: NDArray[np.float64]) -> NDArray[np.float64]:
        """Angles from the first beam, the way the beams advance, in [-inc/2, 2 pi - inc/2)."""
        inc = abs(self.angle_increment)
        sign = 1.0 if self.angle_increment >= 0 else -1.0
        turned = np.mod(sign * (bearing - self.angle_min) + inc / 2, 2 * math.pi)
        return np.asarray(turned - inc / 2)

    def _own_beam(self, bearing: NDArray[np.float64]) -> tuple[NDArray[np.int64], bool]:
        """Return each bearing's nearest beam (modulo beams on a full circle), and if it is one."""
        inc = abs(self.angle_increment)
        full = abs(self.beams * inc - 2 * math.pi) < 1e-6
        k = np.rint(self._rel(bearing) / inc).astype(np.int64)
        return (k % self.beams if full else k), full

    def _disc_beams(
        self, inc: float
    ) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
        """Return flat (cell, beam, range needed) for the beams through each cell's disc."""
        # A beam must reach the far end of its chord through the robot's disc for the disc to
        # be free; the arrays are sorted by cell. Beams the scanner does not have (outside its
        # field of view) need an infinite range.
        d, bearing = self.grid.distance, self.grid.bearing
        half = np.arcsin(np.minimum(1.0, self.radius / np.maximum(d, 1e-9)))
        width = np.ceil(half / inc).astype(np.int64) + 1
        own, full_circle = self._own_beam(bearing)
        cells, beams, need = [], [], []
        for j in range(-int(width.max()), int(width.max()) + 1):
            sel = np.nonzero(width >= abs(j))[0]
            k = own[sel] + j
            beam_angle = self.angle_min + k * self.angle_increment
            delta = np.angle(np.exp(1j * (beam_angle - bearing[sel])))
            lateral = d[sel] * np.abs(np.sin(delta))
            through = lateral < self.radius
            if not full_circle:
                through &= np.abs(delta) < math.pi / 2 + 1e-9
            sel, k, delta, lateral = sel[through], k[through], delta[through], lateral[through]
            far = d[sel] * np.cos(delta) + np.sqrt(self.radius**2 - lateral**2)
            if full_circle:
                k = k % self.beams
            else:
                outside = (k < 0) | (k >= self.beams)
                far = np.where(outside, np.inf, far)
                k = np.clip(k, 0, self.beams - 1)
            cells.append(sel)
            beams.append(k)
            need.append(far)
        c, b, n = np.concatenate(cells), np.concatenate(beams), np.concatenate(need)
        order = np.argsort(c, kind="stable")
        return c[order], b[order], n[order]

    def local_maps(self, ranges: NDArray[np.float32]) -> NDArray[np.float32]:
        """Interpret laser scans as local grids of P(occupied) in configuration space.

        Parameters
        ----------
        ranges : (B, beams) or (beams,) ndarray of float32
            Laser scans, metres; ``max_range`` for no echo, +inf for no return within range,
            NaN for an invalid reading (it says nothing).

        Returns
        -------
        (B, size, size) ndarray of float32
            P(occupied) on :attr:`grid`, robot frame, 0.5 where the scan says nothing.

        Raises
        ------
        ModelError
            The scans do not have ``beams`` beams.
        """
        # Strategy: the C-space growth needs each cell's distance to the nearest hit point;
        # a k-d tree of the scan's hit points answers that for all cells at once. A cell is
        # free when the robot's disc around it lies in the scan's free space: every beam
        # that passes through the disc reaches beyond the disc (pairs precomputed by
        # _disc_beams, counted per cell with bincount).
        from scipy.spatial import cKDTree

        r = check_ranges(ranges, self.beams, "The laser beam model")
        d = self.grid.distance
        valid = np.isfinite(r) & (r < self.max_range - 1e-6)
        # +inf in a run of them: nothing within range along those beams; a lone +inf, or a
        # reading at max_range, is no echo (a dropout looks the same).
        clear = _in_runs(np.isposinf(r), self.no_return_run, wrap=self._full_circle)
        no_echo = (np.isfinite(r) | np.isposinf(r)) & ~valid & ~clear
        free_to = np.where(
            valid, r, np.where(clear, self.max_range, np.where(no_echo, self.no_return_free, 0.0))
        )
        cell, beam, need = self._pairs
        short = free_to[:, beam] < need  # (B, pairs): a beam ends inside the cell's disc
        blocked = np.zeros((r.shape[0], len(d)), dtype=np.int64)
        for i in range(r.shape[0]):
            blocked[i] = np.bincount(cell, weights=short[i], minlength=len(d))
        out = np.empty((r.shape[0], len(d)), dtype=np.float32)
        for i, scan in enumerate(r.astype(np.float64)):
            near = np.full(len(d), np.inf)
            if valid[i].any():
                pts = np.stack(
                    [
                        scan[valid[i]] * np.cos(self._angles[valid[i]]),
                        scan[valid[i]] * np.sin(self._angles[valid[i]]),
                    ],
                    axis=1,
                )
                near, _ = cKDTree(pts).query(self._cells, distance_upper_bound=self.radius)
            p = np.where(blocked[i] == 0, self.p_free, 0.5)
            p = np.where(near <= self.radius, self.p_occ, p)
            out[i] = np.where(self._covered, p, 0.5)
        return self.grid.unflatten(out)


def _in_runs(mask: NDArray[np.bool_], n: int, *, wrap: bool) -> NDArray[np.bool_]:
    """Return where ``mask`` (B, beams) lies in a run of at least ``n`` adjacent True beams.

    Runs wrap around from the last beam to the first when ``wrap`` (a full-circle scanner).
    """
    if n <= 0:
        return np.zeros_like(mask)
    beams = mask.shape[1]
    n = min(n, beams)
    if n == 1:
        return mask.copy()
    if wrap:
        ext = np.concatenate([mask[:, beams - (n - 1) :], mask, mask[:, : n - 1]], axis=1)
    else:
        ext = np.pad(mask, ((0, 0), (n - 1, n - 1)))
    view = np.lib.stride_tricks.sliding_window_view
    windows = view(ext, n, axis=1).all(axis=2)  # (B, beams + n - 1): n True beams from there
    return np.asarray(view(windows, n, axis=1).any(axis=2) & mask)
