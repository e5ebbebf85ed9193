"""Critical points and critical lines ([Thr98] section 3.1, step 3).

A critical point is a Voronoi diagram cell whose clearance is a local minimum along the
diagram (a doorway, a gap between furniture); its critical line joins it to its two basis
points and cuts free space there. Everything here is in cells; the caller converts metres.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from .voronoi import neighbour_count

__all__ = ["LineCells", "critical_lines", "critical_points"]


class LineCells(NamedTuple):
    """A critical line as grid cells, before it is given the regions it separates.

    Attributes
    ----------
    point : (int, int)
        The critical point's cell (row, col).
    ends : ((int, int), (int, int))
        The two basis points' cells (row, col).
    rows, cols : (N,) ndarray of int64
        The line's free cells, from the point to the first end, then to the second (a cell
        may repeat).
    width : float
        Distance between the two basis points, metres.
    """

    point: tuple[int, int]
    ends: tuple[tuple[int, int], tuple[int, int]]
    rows: NDArray[np.int64]
    cols: NDArray[np.int64]
    width: float


def critical_points(
    diagram: NDArray[np.bool_],
    opposite: NDArray[np.bool_],
    clearance: NDArray[np.float64],
    *,
    steps: int,
    max_clearance: float,
    min_depth: float,
    min_separation: float,
) -> list[tuple[int, int]]:
    """Find the critical points of a Voronoi diagram ([Thr98] section 3.1, step 3).

    Parameters
    ----------
    diagram : (rows, cols) ndarray of bool
        The diagram with every branch (:func:`~thrunmap.topology.voronoi.voronoi` with
        ``min_angle_deg=0``, spurs dropped).
    opposite : (rows, cols) ndarray of bool
        The cells of ``diagram`` whose two basis points lie on opposite sides (the diagram
        with ``min_angle_deg``); only these can be critical points.
    clearance : (rows, cols) ndarray of float64
        Cells: distance to the nearest occupied cell.
    steps : int
        The neighbourhood (epsilon), in 3 x 3 steps along the diagram.
    max_clearance : float
        Cells: points with a larger clearance (half of ``max_width``) are left out.
    min_depth : float
        Cells: the largest clearance within the neighbourhood must exceed the point's by at
        least this much.
    min_separation : float
        Cells: of two points closer than this, the narrower stays (ties: the first in
        row-major order).

    Returns
    -------
    list of (int, int)
        The points' cells (row, col), narrowest first (ties in row-major order).
    """
    count = neighbour_count(diagram)

    # Strategy: a critical point has the least clearance of the diagram within epsilon and is
    # no dead end; plateaus (equal clearance along a corridor) are thinned by keeping, among
    # candidates closer than min_separation, the narrowest, ties by row-major index.
    # The epsilon-neighbourhood is taken along the diagram (repeated 3 x 3 filters that never
    # leave it), so that a room's corner branch does not shadow the doorway beside it.
    masked = np.where(opposite, clearance, np.inf)
    local_min = masked.copy()
    local_max = np.where(diagram, clearance, -np.inf)
    for _ in range(steps):
        local_min = np.where(
            opposite,
            ndimage.minimum_filter(local_min, size=3, mode="constant", cval=np.inf),
            np.inf,
        )
        local_max = np.where(
            diagram,
            ndimage.maximum_filter(local_max, size=3, mode="constant", cval=-np.inf),
            -np.inf,
        )
    candidates = np.argwhere(
        opposite
        & (masked <= local_min + 1e-9)
        & (count >= 2)
        & (clearance <= max_clearance)
        & (local_max >= clearance + min_depth)
    )
    order = sorted(candidates.tolist(), key=lambda rc: (clearance[rc[0], rc[1]], rc[0], rc[1]))
    chosen: list[tuple[int, int]] = []
    for r, c in order:
        if all((r - q[0]) ** 2 + (c - q[1]) ** 2 >= min_separation**2 for q in chosen):
            chosen.append((int(r), int(c)))
    return chosen


def critical_lines(
    free: NDArray[np.bool_],
    basis: NDArray[np.int64],
    points: list[tuple[int, int]],
    *,
    resolution: float,
) -> tuple[NDArray[np.bool_], list[LineCells]]:
    """Draw the critical lines through the critical points ([Thr98] section 3.1, step 3).

    Each line runs from its point to the point's basis point and to the most distant basis
    point of its free 4-neighbours (the second one), drawn as cells.

    Parameters
    ----------
    free : (rows, cols) ndarray of bool
        True = free.
    basis : (2, rows, cols) ndarray of int64
        Every cell's nearest occupied cell (row, col), as
        :func:`~thrunmap.topology.voronoi.voronoi` returns it.
    points : list of (int, int)
        The critical points' cells (row, col).
    resolution : float
        m/cell, for the lines' widths.

    Returns
    -------
    cut : (rows, cols) ndarray of bool
        The free cells on any line.
    lines : list of LineCells
        One per point, in the points' order.
    """
    rows, cols = free.shape
    cut = np.zeros_like(free)
    lines: list[LineCells] = []
    for r, c in points:
        b1 = (int(basis[0, r, c]), int(basis[1, r, c]))
        best, b2 = -1.0, b1
        for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
            rr, cc = r + dr, c + dc
            if 0 <= rr < rows and 0 <= cc < cols and free[rr, cc]:
                cand = (int(basis[0, rr, cc]), int(basis[1, rr, cc]))
                sep = math.hypot(cand[0] - b1[0], cand[1] - b1[1])
                if sep > best:
                    best, b2 = sep, cand
        cells_r, cells_c = [], []
        for end in (b1, b2):
            lr, lc = _line_cells((r, c), end)
            cells_r.append(lr)
            cells_c.append(lc)
        lr, lc = np.concatenate(cells_r), np.concatenate(cells_c)
        ok = (lr >= 0) & (lr < rows) & (lc >= 0) & (lc < cols)
        lr, lc = lr[ok], lc[ok]
        keep = free[lr, lc]
        cut[lr[keep], lc[keep]] = True
        lines.append(
            LineCells(
                point=(r, c),
                ends=(b1, b2),
                rows=lr[keep],
                cols=lc[keep],
                width=float(math.hypot(b1[0] - b2[0], b1[1] - b2[1]) * resolution),
            )
        )
    return cut, lines


def _line_cells(
    a: tuple[float, float], b: tuple[float, float]
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Return the cells of the segment from cell ``a`` to cell ``b``, both included."""
    n = math.ceil(max(abs(b[0] - a[0]), abs(b[1] - a[1])) * 2) + 1
    t = np.linspace(0.0, 1.0, n)
    rr = np.rint(a[0] + (b[0] - a[0]) * t).astype(np.int64)
    cc = np.rint(a[1] + (b[1] - a[1]) * t).astype(np.int64)
    return rr, cc
