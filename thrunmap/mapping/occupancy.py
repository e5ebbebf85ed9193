"""Occupancy grids: Bayesian integration of local interpretations in log-odds, with decay.

[Thr98] equation (1) in log-odds, with the decay of section 2.4: for every scan T and every
cell, ``L_T = gamma * L_{T-1} + (logit(p_T) - logit(p0))``, where ``p_T`` is the scan's local
interpretation at the cell (0.5, i.e. nothing, outside its range). The prior p0 = 0.5 drops out.

The map folder format (map_server yaml + pgm, ``map.npz``) is :mod:`thrunmap.io.maps`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from ..errors import GridError, MapError
from ..geometry import GridSpec, Pose

__all__ = ["OccupancyGrid"]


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
        When ``gamma`` is not in (0, 1], ``p_clip`` not in (0, 0.5) or ``update_margin`` not
        in [0, 0.5).
    GridError
        When the grid does not fit in memory.
    """

    spec: GridSpec
    gamma: float = 0.9999
    p_clip: float = 0.02
    update_margin: float = 0.15
    values: NDArray[np.float64] = field(init=False)
    explored: NDArray[np.bool_] = field(init=False)
    scale: float = field(init=False, default=1.0)
    scans: int = field(init=False, default=0)

    def __post_init__(self) -> None:
        """Check the parameters and start from an empty map (log-odds 0, nothing explored)."""
        if not 0.0 < self.gamma <= 1.0:
            raise MapError(f"gamma must be in (0, 1], got {self.gamma}.")
        if not 0.0 < self.p_clip < 0.5:
            raise MapError(f"p_clip must be in (0, 0.5), got {self.p_clip}.")
        if not 0.0 <= self.update_margin < 0.5:
            raise MapError(f"update_margin must be in [0, 0.5), got {self.update_margin}.")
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
    def log_odds(self) -> NDArray[np.float64]:
        """(rows, cols) log-odds of occupancy (prior 0.5)."""
        return self.values * self.scale

    @property
    def probabilities(self) -> NDArray[np.float64]:
        """(rows, cols) P(occupied), 0.5 where unexplored, kept within [1e-6, 1 - 1e-6]."""
        p = 1.0 / (1.0 + np.exp(-np.clip(self.log_odds, -700.0, 700.0)))
        return np.clip(p, 1e-6, 1.0 - 1e-6)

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

    def integrate(self, local: NDArray[np.float32], pose: Pose, *, local_resolution: float) -> None:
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
        """
        self.scale *= self.gamma
        self.scans += 1
        if self.scale < self._RENORMALISE:
            self.values *= self.scale
            self.scale = 1.0
        window = self._window(local, pose, local_resolution)
        if window is None:
            return
        (r0, r1, c0, c1), p = window
        said = np.abs(p - 0.5) > self.update_margin
        q = np.clip(p, self.p_clip, 1.0 - self.p_clip)
        evidence = np.log(q / (1.0 - q))
        evidence[~said] = 0.0
        self.values[r0:r1, c0:c1] += evidence / self.scale
        self.explored[r0:r1, c0:c1] |= said

    def _window(
        self, local: NDArray[np.float32], pose: Pose, local_resolution: float
    ) -> tuple[tuple[int, int, int, int], NDArray[np.float64]] | None:
        spec = self.spec
        half = local.shape[0] // 2
        reach = (half + 1) * local_resolution
        r0 = max(0, math.floor((pose.y - reach - spec.origin_y) / spec.resolution))
        r1 = min(spec.rows, math.ceil((pose.y + reach - spec.origin_y) / spec.resolution) + 1)
        c0 = max(0, math.floor((pose.x - reach - spec.origin_x) / spec.resolution))
        c1 = min(spec.cols, math.ceil((pose.x + reach - spec.origin_x) / spec.resolution) + 1)
        if r0 >= r1 or c0 >= c1:
            return None
        gx = spec.xs_of_cols(np.arange(c0, c1)) - pose.x
        gy = spec.ys_of_rows(np.arange(r0, r1)) - pose.y
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        # Global offsets into the robot frame, then into fractional local cell indices.
        lx = (c * gx[None, :] + s * gy[:, None]) / local_resolution + half
        ly = (-s * gx[None, :] + c * gy[:, None]) / local_resolution + half
        return (r0, r1, c0, c1), _bilinear(local, ly, lx)


def _bilinear(
    image: NDArray[np.float32], rows: NDArray[np.float64], cols: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Bilinear samples of ``image`` at fractional (row, col); 0.5 outside the image."""
    return np.asarray(
        ndimage.map_coordinates(
            image.astype(np.float64), [rows, cols], order=1, mode="constant", cval=0.5
        )
    )
