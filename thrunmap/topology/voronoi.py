"""The discrete Voronoi diagram of free space and the removal of its short spurs.

[Thr98] section 3.1, step 2.

The diagram is the set of free cells with at least two nearest obstacle cells (basis points);
on a grid, the cells beside the bisector of two different basis points. It is one cell thick
and 8-connected.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

__all__ = [
    "bisector_cells",
    "bisector_masks",
    "branch_cells",
    "clean_diagram",
    "distance_and_basis",
    "drop_spurs",
    "neighbour_count",
    "voronoi",
]


def voronoi(
    free: NDArray[np.bool_], *, basis_separation: float = 2.0, min_angle_deg: float = 120.0
) -> tuple[NDArray[np.bool_], NDArray[np.float64], NDArray[np.int64]]:
    """Compute the discrete Voronoi diagram of free space ([Thr98] section 3.1, step 2).

    Parameters
    ----------
    free : (rows, cols) ndarray of bool
        True = free; cells beyond the border count as occupied.
    basis_separation : float
        Cells: two 4-neighbours whose basis points lie at least this far apart straddle a
        bisector.
    min_angle_deg : float
        Degrees: the two basis points must be seen at least this far apart from the cell
        (0 keeps every branch; 120 leaves out the branches into room corners).

    Returns
    -------
    diagram : (rows, cols) ndarray of bool
        True on the diagram (free cells only).
    clearance : (rows, cols) ndarray of float64
        Cells: distance from every cell's centre to its nearest occupied cell's centre (0 on
        occupied cells).
    basis : (2, rows, cols) ndarray of int64
        The (row, col) of every cell's nearest occupied cell (-1 or ``rows``/``cols`` for the
        border beyond the grid).
    """
    dist, idx = distance_and_basis(free)
    diagram = bisector_cells(
        free, dist, idx, basis_separation=basis_separation, min_angle_deg=min_angle_deg
    )
    return diagram, dist, idx


def distance_and_basis(
    free: NDArray[np.bool_],
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Return every cell's clearance and basis point (cells beyond the grid are occupied).

    Parameters
    ----------
    free : (rows, cols) ndarray of bool
        True = free.

    Returns
    -------
    clearance : (rows, cols) ndarray of float64
        Cells from every cell's centre to its nearest occupied cell's centre (0 on occupied
        cells).
    basis : (2, rows, cols) ndarray of int64
        The (row, col) of that cell (-1 or ``rows``/``cols`` for the border beyond the grid).
    """
    padded = np.pad(free, 1, constant_values=False)
    dist, idx = ndimage.distance_transform_edt(padded, return_indices=True)
    return (
        np.ascontiguousarray(dist[1:-1, 1:-1]),
        np.ascontiguousarray(idx[:, 1:-1, 1:-1] - 1),
    )


def bisector_cells(
    free: NDArray[np.bool_],
    clearance: NDArray[np.float64],
    basis: NDArray[np.int64],
    *,
    basis_separation: float = 2.0,
    min_angle_deg: float = 120.0,
) -> NDArray[np.bool_]:
    """Return the Voronoi diagram's cells from a distance transform (see :func:`voronoi`).

    Parameters
    ----------
    free : (rows, cols) ndarray of bool
        True = free.
    clearance : (rows, cols) ndarray of float64
        Cells to the nearest occupied cell, as :func:`voronoi` returns it.
    basis : (2, rows, cols) ndarray of int64
        The nearest occupied cell of every cell, as :func:`voronoi` returns it.
    basis_separation, min_angle_deg : float
        As for :func:`voronoi`.

    Returns
    -------
    (rows, cols) ndarray of bool
        True on the diagram.
    """
    # Strategy: distance_transform_edt gives each free cell its nearest occupied cell (the
    # basis point). Where two 4-neighbours have basis points far apart, the two cells lie on
    # either side of the bisector of two different obstacle points; of each such pair the cell
    # with the larger clearance (ties: the one to the right or above) joins the diagram, which
    # keeps it one cell thick. Two points at clearance d seen at an angle a apart are
    # 2 d sin(a / 2) apart: that is the angle test.
    return bisector_masks(
        free, clearance, basis, basis_separation=basis_separation, angles_deg=(min_angle_deg,)
    )[0]


def bisector_masks(
    free: NDArray[np.bool_],
    clearance: NDArray[np.float64],
    basis: NDArray[np.int64],
    *,
    basis_separation: float,
    angles_deg: tuple[float, ...],
) -> list[NDArray[np.bool_]]:
    """Return :func:`bisector_cells` for several angles at once (one pass over the grid).

    Parameters
    ----------
    free, clearance, basis : ndarray
        As for :func:`bisector_cells`.
    basis_separation : float
        As for :func:`voronoi`.
    angles_deg : tuple of float
        The ``min_angle_deg`` of each mask.

    Returns
    -------
    list of (rows, cols) ndarray of bool
        One diagram per angle.
    """
    dist, idx = clearance, basis
    out = [np.zeros(free.shape, dtype=bool) for _ in angles_deg]
    for axis in (0, 1):
        a = [slice(None), slice(None)]
        b = [slice(None), slice(None)]
        a[axis] = slice(0, -1)
        b[axis] = slice(1, None)
        ta, tb = tuple(a), tuple(b)
        both = free[ta] & free[tb]
        sep = np.hypot(idx[0][ta] - idx[0][tb], idx[1][ta] - idx[1][tb])
        near = np.minimum(dist[ta], dist[tb])
        far = dist[ta] > dist[tb]
        for mask, angle in zip(out, angles_deg, strict=True):
            spread = 2.0 * math.sin(math.radians(angle) / 2) * near
            on = both & (sep >= np.maximum(basis_separation, spread))
            mask[ta] |= on & far
            mask[tb] |= on & ~far
    return out


def branch_cells(
    free: NDArray[np.bool_],
    clearance: NDArray[np.float64],
    basis: NDArray[np.int64],
    *,
    basis_separation: float = 2.0,
    min_gap: float = 1.5,
) -> NDArray[np.bool_]:
    """Return the Voronoi diagram's cells between two *different* obstacles.

    As :func:`bisector_cells` with no angle test, but the cells between two basis points on
    one obstacle boundary are left out: the point halfway between the two basis points must
    be free with a clearance of at least ``min_gap`` cells (free space separates them). A
    wall drawn as a staircase of cells (any wall not along the grid) has basis points that
    jump every few cells, and without this test every jump grows a branch at right angles
    to the wall; the branches between the jambs of a door, between the two walls of a
    corridor or into a room's corner all pass.

    Parameters
    ----------
    free, clearance, basis : ndarray
        As for :func:`bisector_cells`.
    basis_separation : float
        Cells: two 4-neighbours whose basis points lie at least this far apart straddle a
        bisector.
    min_gap : float
        Cells: the least clearance of the point halfway between the two basis points.

    Returns
    -------
    (rows, cols) ndarray of bool
        True on the diagram.
    """
    rows, cols = free.shape
    out = np.zeros(free.shape, dtype=bool)
    for axis in (0, 1):
        a = [slice(None), slice(None)]
        b = [slice(None), slice(None)]
        a[axis] = slice(0, -1)
        b[axis] = slice(1, None)
        ta, tb = tuple(a), tuple(b)
        ra, ca, rb, cb = basis[0][ta], basis[1][ta], basis[0][tb], basis[1][tb]
        on = free[ta] & free[tb] & (np.hypot(ra - rb, ca - cb) >= basis_separation)
        # The clearance halfway between the two basis points: of the up to four cells
        # nearest that point, the largest (so that no rounding rule favours a direction).
        # Computed only where the first test holds (a small part of the grid).
        where = np.nonzero(on)
        mr2, mc2 = ra[where] + rb[where], ca[where] + cb[where]  # twice the halfway point
        gap = np.zeros(len(mr2))
        floor = np.full(len(mr2), np.inf)
        for r_half in (mr2 // 2, (mr2 + 1) // 2):
            for c_half in (mc2 // 2, (mc2 + 1) // 2):
                here = clearance[np.clip(r_half, 0, rows - 1), np.clip(c_half, 0, cols - 1)]
                gap = np.maximum(gap, here)
                floor = np.minimum(floor, here)
        # A passage two cells wide has free cells of clearance 1 all round its middle; two
        # basis points on one staircase wall have an occupied cell there.
        on[where] = (gap >= min_gap) | (floor >= 1.0)
        far = clearance[ta] > clearance[tb]
        out[ta] |= on & far
        out[tb] |= on & ~far
    return out


def neighbour_count(mask: NDArray[np.bool_]) -> NDArray[np.int64]:
    """Count the 8-neighbours of every cell that are set in ``mask``.

    Parameters
    ----------
    mask : (rows, cols) ndarray of bool
        A diagram (or any mask); cells beyond the border count as unset.

    Returns
    -------
    (rows, cols) ndarray of int64
        0 to 8 per cell (the cell itself not counted): on a one-cell-thick diagram, 1 at a
        dead end, 2 along a branch, 3 or more at a junction.
    """
    return np.asarray(
        ndimage.convolve(mask.astype(np.int64), np.ones((3, 3), dtype=np.int64), mode="constant")
        - mask,
        dtype=np.int64,
    )


def clean_diagram(
    diagram: NDArray[np.bool_], length_cells: int, clearance: NDArray[np.float64]
) -> NDArray[np.bool_]:
    """Drop a diagram's spurs (:func:`drop_spurs`) and its pieces of at most ``length_cells``.

    Pieces that short touch nothing: stubs beside a wall.

    Parameters
    ----------
    diagram : (rows, cols) ndarray of bool
        A diagram, left unchanged.
    length_cells : int
        The longest spur, and the largest piece, removed, in cells.
    clearance : (rows, cols) ndarray of float64
        Distance to the nearest occupied cell (spurs that widen towards their end stay).

    Returns
    -------
    (rows, cols) ndarray of bool
        The cleaned copy.
    """
    out = drop_spurs(diagram, length_cells, clearance)
    pieces, n_pieces = ndimage.label(out, structure=np.ones((3, 3), dtype=bool))
    if n_pieces:
        small = np.bincount(pieces.ravel(), minlength=n_pieces + 1) <= length_cells
        small[0] = False
        out &= ~small[pieces]
    return out


def drop_spurs(
    diagram: NDArray[np.bool_],
    length_cells: int,
    clearance: NDArray[np.float64] | None = None,
) -> NDArray[np.bool_]:
    """Remove the diagram's short dead-end branches (``--spur-length``, docs/topology.md).

    From each dead end, walk along the diagram to the first junction (a cell with three or
    more diagram neighbours in the input); a walk of at most ``length_cells`` cells that
    reaches one is deleted, the junction kept. Walks that stop elsewhere (a longer branch,
    an isolated piece) delete nothing. With ``clearance``, a walk whose dead end is wider
    than its junction is kept too: it does not run into a corner but out into open space
    (where a coarse grid broke the diagram between a doorway and the room beyond).

    Parameters
    ----------
    diagram : (rows, cols) ndarray of bool
        A one-cell-thick diagram, as :func:`voronoi` makes it; left unchanged.
    length_cells : int
        The longest spur removed, in cells.
    clearance : (rows, cols) ndarray of float64, optional
        Distance to the nearest occupied cell; keeps the spurs that widen towards their end.

    Returns
    -------
    (rows, cols) ndarray of bool
        A copy of ``diagram`` without the spurs.
    """
    d = diagram.copy()
    count = neighbour_count(d)
    ends = np.argwhere(d & (count == 1))
    rows, cols = d.shape
    for r0, c0 in ends:
        path = [(int(r0), int(c0))]
        seen = {path[0]}
        r, c = path[0]
        while len(path) <= length_cells:
            nxt = [
                (r + dr, c + dc)
                for dr in (-1, 0, 1)
                for dc in (-1, 0, 1)
                if (dr or dc)
                and 0 <= r + dr < rows
                and 0 <= c + dc < cols
                and d[r + dr, c + dc]
                and (r + dr, c + dc) not in seen
            ]
            if len(nxt) != 1:
                break
            r, c = nxt[0]
            if count[r, c] > 2:  # reached a junction: the walk up to here is the spur
                break
            path.append((r, c))
            seen.add((r, c))
        else:
            continue
        widens = clearance is not None and clearance[path[0]] > clearance[r, c]
        if len(path) <= length_cells and count[r, c] > 2 and not widens:
            for cell in path:
                d[cell] = False
    return d
