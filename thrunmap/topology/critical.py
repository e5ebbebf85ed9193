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

__all__ = ["LineCells", "critical_lines", "critical_points", "passage_half_widths"]


class LineCells(NamedTuple):
    """A critical line as grid cells, before it is given the regions it separates.

    Attributes
    ----------
    point : (int, int)
        The critical point's cell (row, col).
    ends : ((int, int), (int, int))
        The two basis points' cells (row, col).
    rows, cols : (N,) ndarray of int64
        The line's free cells, from the first end to the second.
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
    max_clearance: float,
    min_depth: float,
    min_rise: float,
    free: NDArray[np.bool_] | None = None,
    basis: NDArray[np.int64] | None = None,
) -> list[tuple[int, int]]:
    """Find the critical points of a Voronoi diagram ([Thr98] section 3.1, step 3).

    A critical point is the narrowest place of a *passage*: a stretch of the diagram that is
    narrower than the space on two sides of it. For a diagram cell p of clearance c, its
    passage is the 8-connected piece of the diagram around p whose clearance stays below the
    rise level ``T = c + max(min_depth, min_rise * c)``. p is critical when

    - no cell of its passage is narrower than p (p is the passage's minimum: the persistence
      of the minimum is at least ``T - c``),
    - the diagram leaves the passage, at the rise level or wider, on two sides: removing the
      passage's narrowest cells splits it into at least two pieces that reach a wider cell,
    - its clearance is at most ``max_clearance`` and its two basis points lie on opposite
      sides (``opposite``).

    Of the passage's narrowest cells (within a quarter of a cell of its minimum) the one
    nearest their mean position is the point. Every passage gives at most one point and two
    passages never share a cell, so no suppression radius is needed; nothing depends on the
    scan order or on the map's orientation except exact ties between cells equally near that
    mean (the first in row-major order).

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
    max_clearance : float
        Cells: points with a larger clearance (half of ``max_width``) are left out.
    min_depth : float
        Cells: the least rise of the clearance on both sides of a passage.
    min_rise : float
        The least rise as a fraction of the passage's clearance (0.4: the space on both sides
        is at least 1.4 times as wide).
    free, basis : ndarray, optional
        The free-space mask and the basis points (:func:`critical_lines`'s): with them, the
        point is the narrowest cell's cross-section, the shortest wall-to-wall line across
        the passage among its narrowest cells.

    Returns
    -------
    list of (int, int)
        The points' cells (row, col), narrowest first (ties in row-major order).
    """
    # Strategy: the minima of the clearance along the diagram and their persistence come from
    # one union-find pass over the diagram's cells in order of clearance (a merge tree; no
    # library computes persistence on a pixel graph with these tie rules, so it is written
    # out). Only minima that live at least up to their rise level are looked at further: a
    # breadth-first walk of their passage for the two-sided test.
    rows, cols = diagram.shape
    cells = np.flatnonzero(diagram.ravel())
    if len(cells) == 0:
        return []
    # With the free space, passages are measured by their half-widths, not by the clearance
    # of a diagram cell, which is half a cell short across a passage an even number of cells
    # wide (passage_half_widths).
    c = (passage_half_widths(clearance, free, diagram) if free is not None else clearance).ravel()
    index = np.full(rows * cols, -1, dtype=np.int64)
    index[cells] = np.arange(len(cells))
    nbrs = _diagram_neighbours(cells, index, rows, cols)
    values = c[cells]
    order = np.lexsort((cells, values))
    real = opposite.ravel()[cells].tolist()  # only these cells can be minima
    vals = values.tolist()
    ranked = order.tolist()
    passages = _sweep(ranked, nbrs, vals, real, max_clearance, min_depth, min_rise)
    chosen: list[tuple[int, int]] = []
    for k in sorted(passages, key=lambda i: (vals[i], int(cells[i]))):
        narrow = passages[k]
        rr, cc = np.divmod(cells[narrow], cols)
        if free is not None and basis is not None:
            # The narrowest cross-section: the shortest wall-to-wall line among the
            # passage's narrowest diagram cells (then the most central of those).
            # At most 8 cells tried, the nearest to their mean; each with the diagram's
            # direction there.
            if len(rr) > 8:
                near = np.lexsort((cells[narrow], (rr - rr.mean()) ** 2 + (cc - cc.mean()) ** 2))
                pick = np.sort(near[:8])
                rr, cc, narrow = rr[pick], cc[pick], [narrow[i] for i in pick]
            width = np.array(
                [
                    _section_width(
                        free, (int(a), int(b)), _normal(free, basis, diagram, (int(a), int(b)))
                    )
                    for a, b in zip(rr, cc, strict=True)
                ]
            )
            keep = width <= width.min() + 1e-6
            rr, cc, idxs = rr[keep], cc[keep], cells[narrow][keep]
        else:
            idxs = cells[narrow]
        mr, mc = rr.mean(), cc.mean()
        best = int(np.lexsort((idxs, (rr - mr) ** 2 + (cc - mc) ** 2))[0])
        chosen.append((int(rr[best]), int(cc[best])))
    chosen.sort(key=lambda rc: (clearance[rc], rc[0], rc[1]))
    return chosen


def passage_half_widths(
    clearance: NDArray[np.float64], free: NDArray[np.bool_], diagram: NDArray[np.bool_]
) -> NDArray[np.float64]:
    """Return the half-width of free space at each diagram cell, cells; the clearance elsewhere.

    The clearance of a cell is its centre's distance to the nearest occupied cell's centre.
    Across a passage of k free cells between two walls, the distance between the walls'
    cells is k + 1 and the half-width (k + 1) / 2: the clearance of the middle cell when k is
    odd, but half a cell more than either middle cell's when k is even, where the middle
    lies between two cells. A building turned off the grid's axes rasterises its walls as
    staircases, and its corridors run an even number of cells wide for a stretch and an odd
    number for the next; by clearance alone each even stretch is a cell narrower than the
    odd ones instead of half a cell, a minimum whose rise level the corridor's junctions
    exceed, so that the stretch passes for a passage and its line cuts the corridor.

    So at a diagram cell p of clearance d, for each free 8-neighbour q that lies uphill
    across the passage (its offset has a positive component s along the clearance's
    gradient at p), the middle between the two walls is at ``(d + d_q + s) / 2``; the
    half-width is the largest of those and d, and at most d + 1/2 (the most the middle can
    lie off a cell's centre). On a plateau or a ridge the gradient is 0 and the half-width
    is the clearance. The gradient is a central difference, so the half-widths turn and
    mirror with the grid.

    Parameters
    ----------
    clearance : (rows, cols) ndarray of float64
        Cells: distance to the nearest occupied cell.
    free : (rows, cols) ndarray of bool
        The free-space mask.
    diagram : (rows, cols) ndarray of bool
        The cells to measure.

    Returns
    -------
    (rows, cols) ndarray of float64
        The half-widths at the diagram's cells, ``clearance`` elsewhere.
    """
    rows, cols = free.shape
    out = np.array(clearance, dtype=np.float64, copy=True)
    r, c = np.nonzero(diagram)
    if len(r) == 0:
        return out
    g_r, g_c = np.gradient(np.where(free, clearance, 0.0))
    gr, gc = g_r[r, c], g_c[r, c]
    norm = np.hypot(gr, gc)
    sloped = norm > 1e-9
    safe = np.where(sloped, norm, 1.0)
    ur, uc = gr / safe, gc / safe
    d = clearance[r, c]
    best = d.copy()
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if not (dr or dc):
                continue
            qr, qc = r + dr, c + dc
            inside = (qr >= 0) & (qr < rows) & (qc >= 0) & (qc < cols)
            qr, qc = np.clip(qr, 0, rows - 1), np.clip(qc, 0, cols - 1)
            step = dr * ur + dc * uc
            ok = inside & sloped & free[qr, qc] & (step > 1e-9)
            best = np.where(ok, np.maximum(best, (d + clearance[qr, qc] + step) / 2.0), best)
    out[r, c] = np.minimum(best, d + 0.5)
    return out


def _section_width(
    free: NDArray[np.bool_], point: tuple[int, int], normal: tuple[float, float]
) -> float:
    """Return the length (cells) of the wall-to-wall line along ``normal`` through ``point``."""
    return math.dist(*_cross(free, point, normal)[0])


def _rise_level(c: float, min_depth: float, min_rise: float) -> float:
    """Return the clearance the diagram must reach on both sides of a passage of clearance c.

    At least ``min_rise`` times c more, and at least ``min_depth`` more.
    """
    return c + max(min_depth, min_rise * c)


def _sweep(
    ranked: list[int],
    nbrs: list[list[int]],
    vals: list[float],
    real: list[bool],
    max_clearance: float,
    min_depth: float,
    min_rise: float,
) -> dict[int, list[int]]:
    """Find the passages: the minima of the clearance along the diagram that pass the tests.

    One union-find pass over the cells in ``ranked`` order (by clearance; a merge tree). A
    real cell with no minimum among its processed neighbours' components is a new minimum,
    with a rise level :func:`_rise_level`. Where components meet, the
    younger of their minima dies (something narrower lies within its passage). When the
    pass reaches a living minimum's rise level, its component is exactly its passage (the
    cells below T connected to it): the two-sided test runs on it there. A minimum that
    fails it (a niche, a dead end) stops counting, so that it cannot outlive a doorway
    beside it that is wider but a true passage.

    Returns
    -------
    dict of int to list of int
        Per passage's minimum, its narrowest cells (within a quarter of a cell above it,
        with basis points on opposite sides).
    """
    # Written out: no library computes this merge tree with a test at each minimum's level.
    import heapq

    n = len(vals)
    parent = list(range(n))
    members: list[list[int]] = [[i] for i in range(n)]
    age = [n] * n  # per root: the order of its living minimum (n: none)
    best = [-1] * n  # per root: that minimum's cell
    done = [False] * n
    alive = [False] * n
    pending: list[tuple[float, int, int]] = []  # (rise level, order, minimum)
    passages: dict[int, list[int]] = {}

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    def evaluate(m: int) -> None:
        root = find(m)
        if not alive[m] or best[root] != m:
            return
        basin = members[root]
        inside = set(basin)
        exits = {j for i in basin for j in nbrs[i] if j not in inside}
        narrow = [i for i in basin if vals[m] - 1e-9 <= vals[i] <= vals[m] + 0.25 and real[i]]
        if exits and _sides(basin, exits, set(narrow), nbrs) >= 2:
            passages[m] = narrow
        else:
            alive[m] = False
            age[root], best[root] = n, -1

    for rank, k in enumerate(ranked):
        while pending and pending[0][0] <= vals[k]:
            evaluate(heapq.heappop(pending)[2])
        done[k] = True
        roots = {find(m) for m in nbrs[k] if done[m]}
        if real[k] and all(best[r] < 0 for r in roots) and vals[k] <= max_clearance:
            alive[k] = True  # a new minimum: nothing narrower reaches this cell
            age[k], best[k] = rank, k
            heapq.heappush(pending, (_rise_level(vals[k], min_depth, min_rise), rank, k))
        roots.add(k)
        old = min(roots, key=lambda r: (age[r], r))
        for young in roots:
            if young == old:
                continue
            if best[young] >= 0 and best[young] not in passages:
                alive[best[young]] = False  # it dies below its rise level
            parent[young] = old
            if len(members[old]) < len(members[young]):
                members[old], members[young] = members[young], members[old]
            members[old].extend(members[young])
            members[young] = []
    while pending:
        evaluate(heapq.heappop(pending)[2])
    return passages


def _diagram_neighbours(
    cells: NDArray[np.int64], index: NDArray[np.int64], rows: int, cols: int
) -> list[list[int]]:
    """Return, per diagram cell, the indices of its 8-neighbours on the diagram."""
    r, c = np.divmod(cells, cols)
    table = np.full((len(cells), 8), -1, dtype=np.int64)
    k = 0
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if not (dr or dc):
                continue
            rr, cc = r + dr, c + dc
            ok = (rr >= 0) & (rr < rows) & (cc >= 0) & (cc < cols)
            table[ok, k] = index[rr[ok] * cols + cc[ok]]
            k += 1
    return [[j for j in row if j >= 0] for row in table.tolist()]


def _sides(basin: list[int], exits: set[int], narrow: set[int], nbrs: list[list[int]]) -> int:
    """Count the pieces of passage-and-exits, without its narrowest cells, that hold an exit."""
    keep = (set(basin) | exits) - narrow
    seen: set[int] = set()
    sides = 0
    for e in sorted(exits):
        if e in seen or e in narrow:
            continue
        sides += 1
        stack = [e]
        seen.add(e)
        while stack:
            i = stack.pop()
            for j in nbrs[i]:
                if j in keep and j not in seen:
                    seen.add(j)
                    stack.append(j)
    return sides


def critical_lines(
    free: NDArray[np.bool_],
    basis: NDArray[np.int64],
    points: list[tuple[int, int]],
    *,
    resolution: float,
    diagram: NDArray[np.bool_] | None = None,
    max_length: list[float] | None = None,
) -> tuple[NDArray[np.bool_], list[LineCells]]:
    """Draw the critical lines through the critical points ([Thr98] section 3.1, step 3).

    A line crosses the passage at its point, at right angles to the Voronoi diagram there,
    from the first occupied cell on one side to the first on the other: in an even passage
    those are the point's two basis points, and on a coarse or ragged grid (where the
    nearest occupied cell may lie along the passage, not across it) the line still runs
    from wall to wall. The diagram's direction at the point is the main axis of the
    diagram cells within two cells of it (those 8-connected to it there); without
    ``diagram``, or with fewer than three such cells (and when the first line runs longer
    than ``max_length``), the line is cast along the segment between the point's basis
    point and the farthest basis point of its 8-neighbours. Both sides of a straight line
    are half-planes, which the region labelling relies on (docs/topology.md).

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
    diagram : (rows, cols) ndarray of bool, optional
        The Voronoi diagram the points lie on.
    max_length : list of float, optional
        Per point, the longest line (cells, end to end) that still crosses just the passage;
        a line cast along the diagram's axis that runs longer (out of the passage, into a
        room) is cast again between the basis points instead.

    Returns
    -------
    cut : (rows, cols) ndarray of bool
        The free cells on any line.
    lines : list of LineCells
        One per point, in the points' order.
    """
    cut = np.zeros_like(free)
    lines: list[LineCells] = []
    for i, (r, c) in enumerate(points):
        longest = math.inf if max_length is None else max_length[i]
        ends, cells_r, cells_c = _cross(free, (r, c), _normal(free, basis, diagram, (r, c)))
        if math.dist(*ends) > longest and diagram is not None:
            ends, cells_r, cells_c = _cross(free, (r, c), _normal(free, basis, None, (r, c)))
        lr = np.array(cells_r, dtype=np.int64)
        lc = np.array(cells_c, dtype=np.int64)
        cut[lr, lc] = True
        b1, b2 = ends
        # The line's point is the middle of its free cells (of two middle cells, the one
        # farther from the walls; ties: the first), whichever diagram cell found it.
        n = len(lr)
        mid = [(n - 1) // 2, n // 2]
        k = max(mid, key=lambda i: (_clear(basis, int(lr[i]), int(lc[i])), -i))
        lines.append(
            LineCells(
                point=(int(lr[k]), int(lc[k])),
                ends=(b1, b2),
                rows=lr,
                cols=lc,
                width=float(math.hypot(b1[0] - b2[0], b1[1] - b2[1]) * resolution),
            )
        )
    return cut, lines


def _cross(
    free: NDArray[np.bool_], point: tuple[int, int], normal: tuple[float, float]
) -> tuple[list[tuple[int, int]], list[int], list[int]]:
    """Cast a line through ``point`` along ``normal``: its two ends and its free cells."""
    r, c = point
    nr, nc = normal
    ends: list[tuple[int, int]] = []
    cells_r: list[int] = []
    cells_c: list[int] = []
    for sign in (-1.0, 1.0):
        walk_r, walk_c, end = _ray(free, (r, c), (sign * nr, sign * nc))
        ends.append(end)
        if sign < 0:
            walk_r, walk_c = walk_r[::-1], walk_c[::-1]
        cells_r.extend(walk_r)
        cells_c.extend(walk_c)
        if sign < 0:
            cells_r.append(r)
            cells_c.append(c)
    return ends, cells_r, cells_c


def _clear(basis: NDArray[np.int64], r: int, c: int) -> float:
    """Return the distance from cell (r, c) to its basis point, cells."""
    return math.hypot(float(basis[0, r, c] - r), float(basis[1, r, c] - c))


def _normal(
    free: NDArray[np.bool_],
    basis: NDArray[np.int64],
    diagram: NDArray[np.bool_] | None,
    point: tuple[int, int],
) -> tuple[float, float]:
    """Return the unit direction (row, col) across the passage at ``point``."""
    rows, cols = free.shape
    r, c = point
    if diagram is not None and diagram[r, c]:
        # The diagram cells within two cells of the point, 8-connected to it there.
        mine = [(r, c)]
        seen = {(r, c)}
        for qr, qc in mine:
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    nb = (qr + dr, qc + dc)
                    if (
                        nb not in seen
                        and abs(nb[0] - r) <= 2
                        and abs(nb[1] - c) <= 2
                        and 0 <= nb[0] < rows
                        and 0 <= nb[1] < cols
                        and diagram[nb]
                    ):
                        seen.add(nb)
                        mine.append(nb)
        if len(mine) >= 3:
            # The main axis of the cells (along the passage), from their 2 x 2 scatter
            # matrix in closed form: the angle 0.5 atan2(2 s_rc, s_rr - s_cc).
            n = len(mine)
            mr = sum(q[0] for q in mine) / n
            mc = sum(q[1] for q in mine) / n
            s_rr = sum((q[0] - mr) ** 2 for q in mine)
            s_cc = sum((q[1] - mc) ** 2 for q in mine)
            s_rc = sum((q[0] - mr) * (q[1] - mc) for q in mine)
            angle = 0.5 * math.atan2(2.0 * s_rc, s_rr - s_cc)
            return _canonical(-math.sin(angle), math.cos(angle))
    b1 = (int(basis[0, r, c]), int(basis[1, r, c]))
    best, b2 = -1.0, b1
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            rr, cc = r + dr, c + dc
            if (dr or dc) and 0 <= rr < rows and 0 <= cc < cols and free[rr, cc]:
                cand = (int(basis[0, rr, cc]), int(basis[1, rr, cc]))
                sep = math.hypot(cand[0] - b1[0], cand[1] - b1[1])
                if sep > best + 1e-9:
                    best, b2 = sep, cand
    length = math.hypot(b2[0] - b1[0], b2[1] - b1[1]) or 1.0
    return _canonical((b2[0] - b1[0]) / length, (b2[1] - b1[1]) / length)


def _canonical(nr: float, nc: float) -> tuple[float, float]:
    """Return the unit vector (nr, nc) or its opposite, whichever points up or right."""
    length = math.hypot(nr, nc) or 1.0
    nr, nc = nr / length, nc / length
    return (nr, nc) if (nr, nc) >= (0.0, 0.0) or (nr > 1e-12) else (-nr, -nc)


def _ray(
    free: NDArray[np.bool_], start: tuple[int, int], step: tuple[float, float]
) -> tuple[list[int], list[int], tuple[int, int]]:
    """March from ``start`` along ``step`` by half cells.

    Returns the free cells met, then the first occupied cell (or the last cell inside the
    grid).
    """
    rows, cols = free.shape
    out_r: list[int] = []
    out_c: list[int] = []
    last = start
    k = 1
    while True:
        fr = start[0] + 0.5 * k * step[0]
        fc = start[1] + 0.5 * k * step[1]
        cell = (math.floor(fr + 0.5), math.floor(fc + 0.5))
        k += 1
        if cell == last:
            continue
        if not (0 <= cell[0] < rows and 0 <= cell[1] < cols):
            return out_r, out_c, last
        if not free[cell]:
            return out_r, out_c, cell
        out_r.append(cell[0])
        out_c.append(cell[1])
        last = cell
