"""Occupancy grids: Bayesian integration of local interpretations in log-odds, with decay.

[Thr98] equation (1) in log-odds, with the decay of section 2.4: for every scan T and every
cell, ``L_T = gamma * L_{T-1} + (logit(p_T) - logit(p0))``, where ``p_T`` is the scan's local
interpretation at the cell (0.5, i.e. nothing, outside its range). The prior p0 = 0.5 drops out.

The "walls" integration (``free_stop``, ``free_lag``; docs/occupancy.md) keeps the sum but
respects what the map knows: a scan's free evidence is held back a number of scans and then
added only where no strongly occupied cell lies between the robot and the cell. A sonar
reading at steep incidence misses its echo and reads long; the paper's integration lets it
clear the space behind a wall seen many times, and a tour's worth of such readings paints the
outside of a building free.

The map folder format (map_server yaml + pgm, ``map.npz``) is :mod:`thrunmap.io.maps`.
"""

from __future__ import annotations

import functools
import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from ..errors import GridError, MapError
from ..geometry import GridSpec, Pose
from ..jit import loader

__all__ = ["FREE_LAG", "FREE_STOP", "INTEGRATIONS", "OccupancyGrid", "Sample", "occupancy_grid"]

# How scans are folded in (docs/occupancy.md, "Integration"): "walls", a scan's free evidence
# is held back FREE_LAG scans and then stops at cells with P(occupied) >= FREE_STOP on its
# ray; "paper", [Thr98] equation (1) as it stands.
INTEGRATIONS = ("walls", "paper")
FREE_STOP = 0.7
FREE_LAG = 100


# _polar's tables: samples, along, ray_of, distance.
_Tables = tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.int64], NDArray[np.float64]]


@dataclass(frozen=True)
class _Pending:
    """A scan's free evidence held back by ``OccupancyGrid.free_lag``."""

    box: tuple[int, int, int, int]
    free: NDArray[np.bool_]
    evidence: NDArray[np.float64]
    cell: tuple[int, int]
    reach: float
    scan: int


@dataclass(frozen=True)
class Sample:
    """A scan's local map sampled on a grid's window: the first half of an integration.

    :meth:`OccupancyGrid.integrate` returns it with ``keep=True``, and another grid of the
    same layout and evidence settings integrates the same scan at the same pose from it
    without sampling again (``sample=``): the map that the tracker builds and the map that
    localize writes take one bilinear pass between them.

    Attributes
    ----------
    local : ndarray of float32
        The local map sampled (checked by its memory: the same array or a view of it).
    pose : Pose
        Where it was placed.
    local_resolution : float
        Its cell size, metres.
    settings : tuple
        The grid's :attr:`OccupancyGrid.sample_settings`.
    evidence, said, free : ndarray
        Per window cell: the log-odds evidence (0 where nothing is said), whether the scan
        says something, and whether it says free.
    """

    local: NDArray[np.float32]
    pose: Pose
    local_resolution: float
    settings: tuple[GridSpec, float, float]
    evidence: NDArray[np.float64]
    said: NDArray[np.bool_]
    free: NDArray[np.bool_]


def _same_array(a: NDArray[Any], b: NDArray[Any]) -> bool:
    """Whether two arrays are the same memory seen alike (an array and a view of it, say)."""
    return bool(
        a.__array_interface__["data"][0] == b.__array_interface__["data"][0]
        and a.shape == b.shape
        and a.strides == b.strides
        and a.dtype == b.dtype
    )


@dataclass
class OccupancyGrid:
    """A global occupancy grid in log-odds with decay ``gamma`` per integrated scan.

    ``values * scale`` is the log-odds (less the prior's); ``explored`` marks cells that some
    scan said something about (its local probability differed from 0.5 by more than
    ``update_margin``). Local probabilities are clipped to [p_clip, 1 - p_clip] before the
    logit so that no single scan is certain.

    Attributes
    ----------
    spec : GridSpec
        The grid's layout, world (``map``) frame, metres.
    gamma : float
        Decay per integrated scan, in (0, 1] ([Thr98] section 2.4; 0.9999 in the paper).
    p_clip : float
        Local probabilities are clipped to [p_clip, 1 - p_clip].
    update_margin : float
        Least distance of a local probability from 0.5 that counts as evidence.
    free_stop : float or None
        None: every scan's evidence goes in as it comes ([Thr98] eq. 1). Otherwise a
        scan's free evidence (local P < 0.5) does not reach cells that lie more than a cell
        behind a cell of P(occupied) >= ``free_stop`` on the straight line from the robot:
        a wall the map holds is not cleared by a specular reading through it.
    free_lag : int
        With ``free_stop``, scans a scan's free evidence is held back before that test, so
        that walls seen just after a specular reading still stop it; occupied evidence goes
        in at once. :meth:`flush` folds in what is still held.
    free_near : float
        With ``free_stop``, metres from the robot within which free evidence is not held
        back but goes in at once (still stopped by the walls the map holds then): a robot
        planning on its map must see the space around it.
    values : (rows, cols) ndarray of float64
        Log-odds divided by ``scale``.
    explored : (rows, cols) ndarray of bool
        Cells some scan said something about.
    scale : float
        Global factor of the decay; log-odds = ``values * scale``.
    scans : int
        Scans integrated so far.

    Raises
    ------
    MapError
        When ``gamma`` is not in (0, 1], ``p_clip`` not in (0, 0.5), ``update_margin`` not
        in [0, 0.5), ``free_stop`` not in (0.5, 1), ``free_lag`` negative or ``free_near``
        negative or not finite.
    GridError
        When the grid does not fit in memory.
    """

    spec: GridSpec
    gamma: float = 0.9999
    p_clip: float = 0.02
    update_margin: float = 0.15
    free_stop: float | None = None
    free_lag: int = 0
    free_near: float = 0.0
    values: NDArray[np.float64] = field(init=False)
    explored: NDArray[np.bool_] = field(init=False)
    scale: float = field(init=False, default=1.0)
    scans: int = field(init=False, default=0)
    _pending: deque[_Pending] = field(init=False, default_factory=deque, repr=False)
    _held: NDArray[np.float64] | None = field(init=False, default=None, repr=False)

    def __post_init__(self) -> None:
        """Check the parameters and start from an empty map (log-odds 0, nothing explored)."""
        if not 0.0 < self.gamma <= 1.0:
            raise MapError(f"gamma must be in (0, 1], got {self.gamma}.")
        if not 0.0 < self.p_clip < 0.5:
            raise MapError(f"p_clip must be in (0, 0.5), got {self.p_clip}.")
        if not 0.0 <= self.update_margin < 0.5:
            raise MapError(f"update_margin must be in [0, 0.5), got {self.update_margin}.")
        if self.free_stop is not None and not 0.5 < self.free_stop < 1.0:
            raise MapError(f"free_stop must be in (0.5, 1), got {self.free_stop}.")
        if self.free_lag < 0:
            raise MapError(f"free_lag must be at least 0, got {self.free_lag}.")
        if not (math.isfinite(self.free_near) and self.free_near >= 0.0):
            raise MapError(f"free_near must be a distance of at least 0, got {self.free_near}.")
        try:
            self.values = np.zeros(self.spec.shape, dtype=np.float64)
            self.explored = np.zeros(self.spec.shape, dtype=bool)
        except MemoryError:
            rows, cols = self.spec.shape
            raise GridError(
                f"A grid of {rows} x {cols} cells at {self.spec.resolution:g} m does not fit in "
                "memory; coarsen --resolution or narrow --extent."
            ) from None

    # Strategy: the decay multiplies every cell by gamma on every scan. Instead of touching all
    # cells, keep log-odds = scale * values: a scan multiplies `scale` by gamma and adds its
    # evidence divided by `scale` to the cells it covers; when `scale` has shrunk below
    # _RENORMALISE the values are multiplied out once and `scale` is reset to 1.
    _RENORMALISE = 1e-3

    @property
    def sample_settings(self) -> tuple[GridSpec, float, float]:
        """What a :class:`Sample` depends on besides its scan: the spec, ``p_clip``, margin.

        Grids with equal settings can fold in each other's samples.
        """
        return (self.spec, self.p_clip, self.update_margin)

    @property
    def log_odds(self) -> NDArray[np.float64]:
        """(rows, cols) log-odds of occupancy (prior 0.5)."""
        return self.values * self.scale

    @property
    def probabilities(self) -> NDArray[np.float64]:
        """(rows, cols) P(occupied), 0.5 where unexplored, kept within [1e-6, 1 - 1e-6]."""
        p = 1.0 / (1.0 + np.exp(-np.clip(self.log_odds, -700.0, 700.0)))
        return np.clip(p, 1e-6, 1.0 - 1e-6)

    @property
    def pending(self) -> NDArray[np.bool_]:
        """(rows, cols) cells whose free evidence is still held back (``free_lag``).

        They become explored as that evidence goes in, unless a wall the map learns by then
        hides them.
        """
        if self._held is None or not self._pending:
            return np.zeros(self.spec.shape, dtype=bool)
        # Free evidence is negative; what is left of it after rounding is far smaller.
        return self._held < -1e-9

    def set_log_odds(self, log_odds: NDArray[np.floating], explored: NDArray[np.bool_]) -> None:
        """Start from given log-odds and explored mask (``--init-map``).

        Parameters
        ----------
        log_odds : (rows, cols) ndarray of float
            Log-odds of occupancy per cell (prior 0.5), copied.
        explored : (rows, cols) ndarray of bool
            Cells some scan said something about, copied.

        Raises
        ------
        MapError
            When either array's shape is not the grid's, or a log-odds is not finite.
        """
        if log_odds.shape != self.spec.shape or explored.shape != self.spec.shape:
            raise MapError(
                f"The initial map has {log_odds.shape} log-odds and {explored.shape} explored "
                f"cells but the grid has {self.spec.shape}; give a map of the grid's shape."
            )
        if not np.isfinite(log_odds).all():
            raise MapError("The initial map has log-odds that are not finite; rebuild the map.")
        self.values = np.asarray(log_odds, dtype=np.float64).copy()
        self.explored = np.asarray(explored, dtype=bool).copy()
        self.scale = 1.0

    def integrate(
        self,
        local: NDArray[np.float32],
        pose: Pose,
        *,
        local_resolution: float,
        keep: bool = False,
        sample: Sample | None = None,
    ) -> Sample | None:
        """Fold one scan's local map in at ``pose``: decay by gamma, add the scan's evidence.

        The local map is size x size, robot frame, robot at the middle cell; ``pose`` is in
        the grid's frame. This is [Thr98] equation (1) in log-odds with the decay of
        section 2.4.

        Each global cell in reach takes the local map's value at its position in the robot
        frame by bilinear interpolation (the projection of [Thr98] equation (3)).

        Parameters
        ----------
        local : (size, size) ndarray of float32
            P(occupied) per local cell, robot frame (x ahead, y left), robot at the middle
            cell.
        pose : Pose
            The robot's pose in the grid's frame, metres and radians.
        local_resolution : float
            Cell size of the local map, metres.
        keep : bool
            Return the scan's :class:`Sample` (compiled integration only), for another grid.
        sample : Sample, optional
            This scan's sample from another grid of the same layout and evidence settings
            (``keep=True`` there): the same map as sampling again, without the pass.

        Returns
        -------
        Sample or None
            With ``keep`` and the compiled integration, the scan's sample; else None.

        Raises
        ------
        ValueError
            When ``sample`` belongs to another scan, pose or kind of grid.
        """
        if sample is not None and (
            not _same_array(sample.local, local)
            or sample.pose != pose
            or sample.local_resolution != local_resolution
            or sample.settings != self.sample_settings
        ):
            raise ValueError("The sample is of another scan, pose or grid; integrate without it.")
        self.scale *= self.gamma
        self.scans += 1
        if self.scale < self._RENORMALISE:
            self.values *= self.scale
            self.scale = 1.0
        kernel = _fold_kernel()
        if kernel is not None:
            return self._fold_compiled(kernel, local, pose, local_resolution, keep, sample)
        window = self._window(local, pose, local_resolution)
        if window is None:
            return None
        box, p = window
        said = np.abs(p - 0.5) > self.update_margin
        evidence = self._evidence(p, said)
        r0, r1, c0, c1 = box
        if self.free_stop is None:
            self.values[r0:r1, c0:c1] += evidence / self.scale
            self.explored[r0:r1, c0:c1] |= said
            return None
        # Occupied evidence now; free evidence after the lag, where no wall hides it then.
        # Without a lag, or next to the robot, free evidence goes in now where no wall hides
        # it now.
        free = said & (p < 0.5)
        cell = self.spec.cell_from_point(pose.x, pose.y)
        reach = (local.shape[0] // 2 + 1) * local_resolution
        if self.free_lag == 0 or self.free_near > 0.0:
            seen = ~self._shadowed(box, cell, reach)
            if self.free_lag == 0:
                said &= seen | ~free  # hidden free evidence is dropped
                free[...] = False
            else:
                tables, at = self._square(box, cell, reach)
                near = tables[3][at] <= self.free_near / self.spec.resolution
                free &= ~(seen & near)
        now = said & ~free
        self.values[r0:r1, c0:c1] += np.where(now, evidence, 0.0) / self.scale
        self.explored[r0:r1, c0:c1] |= now
        if self.free_lag == 0:
            return None
        held = np.where(free, evidence, 0.0)
        if self._held is None:
            self._held = np.zeros(self.spec.shape, dtype=np.float64)
        self._held[r0:r1, c0:c1] += held
        self._hold(_Pending(box, free, held, cell, reach, self.scans))
        return None

    def flush(self) -> None:
        """Fold in the free evidence still held back by ``free_lag``, oldest first.

        Call it when the scans end, before the map is read as final; integrating more
        scans afterwards is allowed.
        """
        while self._pending:
            self._apply_free(self._pending.popleft())

    def _apply_free(self, item: _Pending) -> None:
        """Add a held-back scan's free evidence where no strongly occupied cell hides it."""
        r0, r1, c0, c1 = item.box
        assert self._held is not None
        kernel = _fold_kernel()
        if kernel is not None:
            subtract = bool(self._pending)
            if not subtract:
                self._held[...] = 0.0  # no rounding left behind
            tables, k = self._tables(item.reach)
            kernel(
                _APPLY, False, self.values, self.explored, self._held, _NO_LOCAL, _NO_AXIS,
                _NO_AXIS, 1.0, 0.0, 1.0, 0, item.evidence, item.free, item.free, r0, c0,
                self.p_clip, self.update_margin, self.scale,
                self.gamma ** (self.scans - item.scan) / self.scale, self._threshold(), -1.0,
                subtract, *tables, k, item.cell[0], item.cell[1],
            )  # fmt: skip
            return
        self._held[r0:r1, c0:c1] -= item.evidence
        if not self._pending:
            self._held[...] = 0.0  # no rounding left behind
        seen = ~self._shadowed(item.box, item.cell, item.reach)
        # The evidence decays as if it had been added on time ([Thr98] section 2.4).
        weight = self.gamma ** (self.scans - item.scan) / self.scale
        self.values[r0:r1, c0:c1] += item.evidence * seen * weight
        self.explored[r0:r1, c0:c1] |= item.free & seen

    def _threshold(self) -> float:
        """Return the log-odds from which a cell stops free evidence (``free_stop``'s).

        Without ``free_stop`` (nothing is stopped) the default's, which the loop ignores.
        """
        stop = self.free_stop if self.free_stop is not None else FREE_STOP
        return math.log(stop / (1.0 - stop))

    def _hold(self, item: _Pending) -> None:
        """Hold a scan's free evidence back; fold in what has been held ``free_lag`` scans."""
        self._pending.append(item)
        while len(self._pending) > self.free_lag:
            self._apply_free(self._pending.popleft())

    def _tables(self, reach: float) -> tuple[_Tables, int]:
        """Return :func:`_polar`'s tables for ``reach`` and their square's half width."""
        tables = _polar(math.ceil(reach / self.spec.resolution) + 2)
        return tables, (tables[3].shape[0] - 1) // 2

    def _fold_compiled(
        self,
        kernel: Any,
        local: NDArray[np.float32],
        pose: Pose,
        local_resolution: float,
        keep: bool,
        sample: Sample | None,
    ) -> Sample | None:
        """Fold one scan in with the compiled loop: cell for cell the numpy path's arithmetic."""
        placed = self._place(local, pose, local_resolution)
        if placed is None:
            return None
        (r0, r1, c0, c1), gx, gy = placed
        half = local.shape[0] // 2
        reach = (half + 1) * local_resolution
        cell = self.spec.cell_from_point(pose.x, pose.y)
        tables, k = self._tables(reach)
        if self.free_stop is None:
            mode, held = _PAPER, _NO_HELD
        else:
            mode = _WALLS_NOW if self.free_lag == 0 else _WALLS_HELD
            if self._held is None:
                # Nothing held back yet: zeros, which leave the shadow test as it was.
                self._held = np.zeros(self.spec.shape, dtype=np.float64)
            held = self._held
        shape = (r1 - r0, c1 - c0)
        if sample is not None:
            # The held-back mode keeps and changes its free evidence: its own copies.
            copy = mode == _WALLS_HELD
            evidence = sample.evidence.copy() if copy else sample.evidence
            free = sample.free.copy() if copy else sample.free
            said = sample.said
        else:
            evidence = np.empty(shape)
            free = np.empty(shape, dtype=bool)
            said = np.empty(shape, dtype=bool)
        near = self.free_near / self.spec.resolution if self.free_near > 0.0 else -1.0
        kernel(
            mode, sample is not None, self.values, self.explored, held, np.ascontiguousarray(local),
            gx, gy, math.cos(pose.theta), math.sin(pose.theta), local_resolution, half, evidence,
            free, said, r0, c0, self.p_clip, self.update_margin, self.scale, 1.0,
            self._threshold(), near, True, *tables, k, cell[0], cell[1],
        )  # fmt: skip
        kept = None
        if keep and mode != _WALLS_HELD:
            kept = Sample(local, pose, local_resolution, self.sample_settings, evidence, said, free)
        if mode == _WALLS_HELD:
            self._hold(_Pending((r0, r1, c0, c1), free, evidence, cell, reach, self.scans))
        return kept

    def _evidence(self, p: NDArray[np.float64], said: NDArray[np.bool_]) -> NDArray[np.float64]:
        """Return the log-odds of ``p`` (clipped) where ``said``, 0 elsewhere."""
        q = np.clip(p, self.p_clip, 1.0 - self.p_clip)
        evidence = np.log(q / (1.0 - q))
        evidence[~said] = 0.0
        return evidence

    def _square(
        self, window: tuple[int, int, int, int], cell: tuple[int, int], reach: float
    ) -> tuple[_Tables, tuple[slice, slice]]:
        """Return :func:`_polar`'s tables for ``reach`` and the window's place in them.

        The tables' square holds the offsets around the robot's ``cell``.
        """
        tables, k = self._tables(reach)
        r0, r1, c0, c1 = window
        return tables, (
            slice(r0 - cell[0] + k, r1 - cell[0] + k),
            slice(c0 - cell[1] + k, c1 - cell[1] + k),
        )

    def _shadowed(
        self, window: tuple[int, int, int, int], cell: tuple[int, int], reach: float
    ) -> NDArray[np.bool_]:
        """Mark the window's cells that a strongly occupied cell hides from the robot's cell.

        A cell is hidden when, on the straight line from the robot to it, a cell at least
        one cell nearer holds log-odds of at least ``logit(free_stop)`` (counting the free
        evidence still held back). The strongly occupied cell itself is never hidden, so a
        wall that is gone (an opened door) is still worn away from its near face.
        """
        r0, r1, c0, c1 = window
        assert self.free_stop is not None
        threshold = self._threshold()
        # The map as it will stand once the free evidence held back is in.
        log_odds = self.values[r0:r1, c0:c1] * self.scale
        if self._held is not None:
            log_odds = log_odds + self._held[r0:r1, c0:c1]
        strong = log_odds >= threshold
        if not strong.any():
            return np.zeros(strong.shape, dtype=bool)
        # Strategy: march rays from the robot's cell to the first strong cell, on tables of
        # cell offsets made once per reach (_polar); a cell is hidden when it lies more than a
        # cell beyond that distance on its ray. Written here because the shadow depends on
        # the map as it stands when each scan arrives.
        (samples, along, ray_of, distance), at = self._square(window, cell, reach)
        square = np.zeros(distance.shape, dtype=bool)
        square[at] = strong
        hit = square.ravel()[samples]
        index = np.argmax(hit, axis=1)
        rays = np.arange(len(index))
        first = np.where(hit[rays, index], along[rays, index], np.inf)
        return np.asarray(distance[at] > first[ray_of[at]] + 1.0)

    def _place(
        self, local: NDArray[np.float32], pose: Pose, local_resolution: float
    ) -> tuple[tuple[int, int, int, int], NDArray[np.float64], NDArray[np.float64]] | None:
        """Return the grid window a local map at ``pose`` covers and its cells' offsets.

        The offsets are the window's column centres' x and row centres' y less the pose's;
        None when the window lies off the grid.
        """
        spec = self.spec
        reach = (local.shape[0] // 2 + 1) * local_resolution
        r0 = max(0, math.floor((pose.y - reach - spec.origin_y) / spec.resolution))
        r1 = min(spec.rows, math.ceil((pose.y + reach - spec.origin_y) / spec.resolution) + 1)
        c0 = max(0, math.floor((pose.x - reach - spec.origin_x) / spec.resolution))
        c1 = min(spec.cols, math.ceil((pose.x + reach - spec.origin_x) / spec.resolution) + 1)
        if r0 >= r1 or c0 >= c1:
            return None
        gx = spec.xs_of_cols(np.arange(c0, c1)) - pose.x
        gy = spec.ys_of_rows(np.arange(r0, r1)) - pose.y
        return (r0, r1, c0, c1), gx, gy

    def _window(
        self, local: NDArray[np.float32], pose: Pose, local_resolution: float
    ) -> tuple[tuple[int, int, int, int], NDArray[np.float64]] | None:
        """Return the window and the local map's P(occupied) on it, bilinear."""
        placed = self._place(local, pose, local_resolution)
        if placed is None:
            return None
        box, gx, gy = placed
        half = local.shape[0] // 2
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        # Global offsets into the robot frame, then into fractional local cell indices.
        lx = (c * gx[None, :] + s * gy[:, None]) / local_resolution + half
        ly = (-s * gx[None, :] + c * gy[:, None]) / local_resolution + half
        return box, _bilinear(local, ly, lx)


@functools.cache
def _polar(k: int) -> _Tables:
    """Return the ray tables of the square of cell offsets -k..k around a centre cell.

    Returns ``(samples, along, ray_of, distance)``: per ray (one per cell of arc at radius
    k) its samples, half a cell apart (a ray crossing a one-cell line slantwise still
    samples it), as flat indices into the (2k+1) x (2k+1) square and their distances from
    the centre in cells, both (rays, 2k) arrays; and per cell of the square, the ray through
    its centre and its distance from the centre, in cells.
    """
    rays = max(8, math.ceil(2.0 * math.pi * k))
    angles = np.arange(rays) * (2.0 * math.pi / rays)
    steps = np.arange(1, 2 * k + 1) * 0.5
    dr = np.rint(np.sin(angles)[:, None] * steps[None, :]).astype(np.int64)
    dc = np.rint(np.cos(angles)[:, None] * steps[None, :]).astype(np.int64)
    samples = (dr + k) * (2 * k + 1) + (dc + k)
    off = np.arange(-k, k + 1, dtype=np.float64)
    oy, ox = np.meshgrid(off, off, indexing="ij")
    ray_of = np.rint(np.arctan2(oy, ox) * (rays / (2.0 * math.pi))).astype(np.int64) % rays
    return samples, np.hypot(dr, dc).astype(np.float64), ray_of, np.hypot(oy, ox)


def _bilinear(
    image: NDArray[np.float32], rows: NDArray[np.float64], cols: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Bilinear samples of ``image`` at fractional (row, col); 0.5 outside the image.

    scipy's ``map_coordinates(order=1, mode="constant", cval=0.5)`` to rounding (tested), in
    the arithmetic of the compiled :func:`_fold_loop`, so that the integration's numpy path
    (its reference, and the path without numba) gives the same map to the bit: a sample
    beyond the first or last row or column is the constant; inside, the four neighbours (the
    last row or column weighs in alone on its edge).
    """
    img = np.asarray(image, dtype=np.float64)
    height, width = img.shape
    inside = (rows >= 0.0) & (rows <= height - 1) & (cols >= 0.0) & (cols <= width - 1)
    r = np.where(inside, rows, 0.0)
    c = np.where(inside, cols, 0.0)
    r0 = np.minimum(r.astype(np.int64), height - 2) if height > 1 else np.zeros(r.shape, int)
    c0 = np.minimum(c.astype(np.int64), width - 2) if width > 1 else np.zeros(c.shape, int)
    ar, ac = r - r0, c - c0
    r1, c1 = np.minimum(r0 + 1, height - 1), np.minimum(c0 + 1, width - 1)
    top = img[r0, c0] * (1.0 - ac) + img[r0, c1] * ac
    bottom = img[r1, c0] * (1.0 - ac) + img[r1, c1] * ac
    return np.where(inside, top * (1.0 - ar) + bottom * ar, 0.5)


def _bilinear_scipy(
    image: NDArray[np.float32], rows: NDArray[np.float64], cols: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Return :func:`_bilinear` by scipy (the check)."""
    return np.asarray(
        ndimage.map_coordinates(
            image.astype(np.float64), [rows, cols], order=1, mode="constant", cval=0.5
        )
    )


# What _fold_loop does: fold a window in by [Thr98] eq. 1; by "walls" without a lag; by
# "walls" with the free evidence held back; or add a held-back scan's free evidence.
_PAPER, _WALLS_NOW, _WALLS_HELD, _APPLY = 0, 1, 2, 3
_NO_HELD = np.zeros((1, 1))  # the paper's integration holds nothing back
_NO_LOCAL = np.zeros((1, 1), dtype=np.float32)  # mode 3 samples no local map
_NO_AXIS = np.zeros(0)


def _fold_loop(
    mode: int,
    sampled: bool,
    values: NDArray[np.float64],
    explored: NDArray[np.bool_],
    held: NDArray[np.float64],
    local: NDArray[np.float32],
    gx: NDArray[np.float64],
    gy: NDArray[np.float64],
    cos_t: float,
    sin_t: float,
    local_resolution: float,
    half: int,
    evidence: NDArray[np.float64],
    free: NDArray[np.bool_],
    said: NDArray[np.bool_],
    r0: int,
    c0: int,
    p_clip: float,
    margin: float,
    scale: float,
    weight: float,
    threshold: float,
    near: float,
    subtract: bool,
    samples: NDArray[np.int64],
    along: NDArray[np.float64],
    ray_of: NDArray[np.int64],
    distance: NDArray[np.float64],
    k: int,
    cell_r: int,
    cell_c: int,
) -> None:  # pragma: no cover - compiled
    """One scan's window into the grid, cell for cell the arithmetic of the numpy path.

    Modes 0-2 sample the local map on the window (``gx``, ``gy``: the window's offsets from
    the pose, as :meth:`OccupancyGrid._window`) into ``evidence``, ``said`` and ``free``
    (unless ``sampled``: they hold the sample already), then fold its evidence in; mode 2
    also writes the free evidence it holds back into ``evidence`` and ``free`` and adds it to
    ``held``. Mode 3 folds in a held-back scan's
    ``evidence`` where ``free``.
    """
    rows, cols = evidence.shape
    side = 2 * k + 1
    height, width = local.shape
    if mode == 3 and subtract:
        for i in range(rows):
            for j in range(cols):
                held[r0 + i, c0 + j] -= evidence[i, j]
    if mode != 3 and not sampled:
        for i in range(rows):
            for j in range(cols):
                # The bilinear sample of _bilinear at the cell's place in the local map.
                lx = (cos_t * gx[j] + sin_t * gy[i]) / local_resolution + half
                ly = (-sin_t * gx[j] + cos_t * gy[i]) / local_resolution + half
                if not (0.0 <= ly <= height - 1 and 0.0 <= lx <= width - 1):
                    q = 0.5
                else:
                    a0 = min(int(ly), height - 2) if height > 1 else 0
                    b0 = min(int(lx), width - 2) if width > 1 else 0
                    ar, ac = ly - a0, lx - b0
                    a1, b1 = min(a0 + 1, height - 1), min(b0 + 1, width - 1)
                    top = np.float64(local[a0, b0]) * (1.0 - ac) + np.float64(local[a0, b1]) * ac
                    bottom = np.float64(local[a1, b0]) * (1.0 - ac) + np.float64(local[a1, b1]) * ac
                    q = top * (1.0 - ar) + bottom * ar
                s = abs(q - 0.5) > margin
                said[i, j] = s
                free[i, j] = s and q < 0.5
                q = min(max(q, p_clip), 1.0 - p_clip)
                evidence[i, j] = math.log(q / (1.0 - q)) if s else 0.0
    if mode == 0:
        for i in range(rows):
            for j in range(cols):
                values[r0 + i, c0 + j] += evidence[i, j] / scale
                if said[i, j]:
                    explored[r0 + i, c0 + j] = True
        return
    # The shadow (OccupancyGrid._shadowed): the first strongly occupied sample of each ray.
    first = np.full(samples.shape[0], np.inf)
    if mode == 1 or mode == 3 or near >= 0.0:
        strong = np.zeros(side * side, dtype=np.bool_)
        for i in range(rows):
            for j in range(cols):
                if values[r0 + i, c0 + j] * scale + held[r0 + i, c0 + j] >= threshold:
                    strong[(r0 + i - cell_r + k) * side + (c0 + j - cell_c + k)] = True
        for ray in range(samples.shape[0]):
            for n in range(samples.shape[1]):
                if strong[samples[ray, n]]:
                    first[ray] = along[ray, n]
                    break
    for i in range(rows):
        for j in range(cols):
            sr, sc = r0 + i - cell_r + k, c0 + j - cell_c + k
            seen = distance[sr, sc] <= first[ray_of[sr, sc]] + 1.0
            e = evidence[i, j]
            if mode == 3:
                values[r0 + i, c0 + j] += e * (1.0 if seen else 0.0) * weight
                if free[i, j] and seen:
                    explored[r0 + i, c0 + j] = True
                continue
            s = said[i, j]
            f = free[i, j]
            if mode == 1:
                s = s and (seen or not f)
                f = False
            elif near >= 0.0 and f and seen and distance[sr, sc] <= near:
                f = False
            now = s and not f
            values[r0 + i, c0 + j] += (e if now else 0.0) / scale
            if now:
                explored[r0 + i, c0 + j] = True
            if mode == 2:
                free[i, j] = f
                evidence[i, j] = e if f else 0.0
                held[r0 + i, c0 + j] += evidence[i, j]


_fold_kernel = loader(_fold_loop)


def occupancy_grid(
    spec: GridSpec,
    *,
    gamma: float = 0.9999,
    update_margin: float = 0.15,
    integration: str = "walls",
    free_lag: int = FREE_LAG,
    free_near: float = 0.0,
) -> OccupancyGrid:
    """Return an empty occupancy grid that integrates scans the way ``integration`` says.

    Parameters
    ----------
    spec : GridSpec
        The grid's layout, metres.
    gamma : float
        Decay of old evidence per scan, in (0, 1].
    update_margin : float
        Least distance of a local probability from 0.5 that counts as evidence.
    integration : str
        One of :data:`INTEGRATIONS`.
    free_lag : int
        Scans a scan's free evidence is held back with "walls".
    free_near : float
        Metres from the robot within which "walls" adds free evidence at once.

    Returns
    -------
    OccupancyGrid
        The grid; with "walls", call its ``flush`` when the scans end.

    Raises
    ------
    MapError
        When ``integration`` is not one of :data:`INTEGRATIONS`, or a value the grid checks
        is out of range.
    """
    if integration not in INTEGRATIONS:
        raise MapError(
            f"Unknown integration '{integration}'; choose one of {', '.join(INTEGRATIONS)}."
        )
    walls = integration == "walls"
    return OccupancyGrid(
        spec,
        gamma=gamma,
        update_margin=update_margin,
        free_stop=FREE_STOP if walls else None,
        free_lag=free_lag if walls else 0,
        free_near=free_near if walls else 0.0,
    )
