"""Grid planning: the paper's value iteration and an exact shortest-path engine.

Both answer for the same cost model ([Thr98] section 2.5; PAPER_NOTES 2.5 and 3.2).

The cost model: 8-connected moves between passable cells, a move from cell a to its
neighbour b costing ``step * weight[b]`` (step 1 or sqrt 2 cells; ``weight`` 1 on free
space, or ``1 + k * P(occupied)`` as the notes decide for occupancy grids), and a diagonal
move allowed only when both cells it cuts past are passable (no corner cutting). V(x) is the
cost of the cheapest path from x to any goal cell.

- :func:`shortest_costs` is the exact engine: scipy's Dijkstra on the move graph.
- :class:`ValueIteration` is the paper's algorithm: V = 0 on goals and infinity elsewhere,
  then sweeps of ``V(x) <- min(V(x), min_n V(n) + cost(x -> n))`` until nothing changes,
  only inside the bounding box of the cells that changed in the sweep before; and, when the
  map changes, the selective reset (values that became too small, i.e. lower than any
  neighbour can support, are set to infinity, repeatedly) before it resumes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "MOVES",
    "ROW_MAJOR",
    "SweepStats",
    "ValueIteration",
    "descend_path",
    "descent_pointers",
    "move_graph",
    "restrict_graph",
    "shortest_costs",
]

SQRT2 = math.sqrt(2.0)
# (d_row, d_col, step length in cells), in a fixed order (ties are broken by it).
MOVES: tuple[tuple[int, int, float], ...] = (
    (-1, 0, 1.0),
    (0, -1, 1.0),
    (0, 1, 1.0),
    (1, 0, 1.0),
    (-1, -1, SQRT2),
    (-1, 1, SQRT2),
    (1, -1, SQRT2),
    (1, 1, SQRT2),
)
# The moves by the row-major index of the cell they lead to: the tie-break of PAPER_NOTES 3.2.
ROW_MAJOR = sorted(MOVES, key=lambda m: (m[0], m[1]))


def _shift(a: NDArray[Any], dr: int, dc: int, fill: object) -> NDArray[Any]:
    """Return ``out[r, c] = a[r + dr, c + dc]``, ``fill`` where that is off the grid."""
    out = np.full_like(a, fill)
    rows, cols = a.shape
    r0, r1 = max(0, -dr), min(rows, rows - dr)
    c0, c1 = max(0, -dc), min(cols, cols - dc)
    out[r0:r1, c0:c1] = a[r0 + dr : r1 + dr, c0 + dc : c1 + dc]
    return out


def _allowed(
    passable: NDArray[np.bool_], clear: NDArray[np.bool_] | None = None
) -> list[NDArray[np.bool_]]:
    """Return, per move, where it may start: both ends passable, diagonals not cutting corners."""
    # The two cells a diagonal cuts past must be ``clear`` (default ``passable``): a plan
    # confined to some regions may still cut past a free cell of another.
    side = passable if clear is None else clear
    out = []
    for dr, dc, _ in MOVES:
        ok = passable & _shift(passable, dr, dc, False)
        if dr and dc:
            ok &= _shift(side, dr, 0, False) & _shift(side, 0, dc, False)
        out.append(ok)
    return out


def move_graph(passable: NDArray[np.bool_], weight: NDArray[np.floating] | None = None) -> object:
    """Build the move graph of the cost model ([Thr98] section 2.5).

    Parameters
    ----------
    passable : (H, W) ndarray of bool
        Cells the robot may occupy.
    weight : (H, W) ndarray of float or None
        Cost factor of entering each cell; None: 1 everywhere.

    Returns
    -------
    (H*W, H*W) scipy.sparse.csr_matrix of float64
        The moves over row-major cell indices: entry (a, b) is the cost of moving from a to
        b, ``step * weight[b]`` with step 1 or sqrt 2 cells.
    """
    from scipy.sparse import csr_matrix

    rows, cols = passable.shape
    w = np.ones(passable.shape) if weight is None else np.asarray(weight, dtype=np.float64)
    index = np.arange(rows * cols).reshape(rows, cols)
    src, dst, cost = [], [], []
    for (dr, dc, step), ok in zip(MOVES, _allowed(passable), strict=True):
        r, c = np.nonzero(ok)
        src.append(index[r, c])
        dst.append(index[r + dr, c + dc])
        cost.append(step * w[r + dr, c + dc])
    return csr_matrix(
        (np.concatenate(cost), (np.concatenate(src), np.concatenate(dst))),
        shape=(rows * cols, rows * cols),
    )


def restrict_graph(graph: Any, mask: NDArray[np.bool_]) -> Any:
    """Keep only the moves between cells of ``mask``.

    Parameters
    ----------
    graph : (N, N) scipy.sparse matrix
        A move graph over row-major cell indices, as :func:`move_graph` builds it.
    mask : (N,) ndarray of bool
        The cells kept, by row-major index.

    Returns
    -------
    (N, N) scipy.sparse.csr_matrix of float64
        ``D G D`` with D the mask's diagonal.
    """
    from scipy.sparse import csr_matrix, diags

    d = diags(mask.astype(np.float64))
    return csr_matrix(d @ graph @ d)


def descent_pointers(
    values: NDArray[np.float64], passable: NDArray[np.bool_], free: NDArray[np.bool_]
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Find, for every cell, the cell steepest descent moves to and the step length.

    The neighbour with the least ``V + step`` among the allowed moves, ties to the smallest
    row-major index (PAPER_NOTES 3.2); a cell where no move descends points at itself.

    Parameters
    ----------
    values : (H, W) ndarray of float64
        V, cost to the goal (inf where unreachable).
    passable : (H, W) ndarray of bool
        Cells the robot may occupy.
    free : (H, W) ndarray of bool
        Cells a diagonal move may cut past.

    Returns
    -------
    nxt : (H*W,) ndarray of int64
        Row-major index of the cell each cell moves to (its own index where none descends).
    step : (H*W,) ndarray of float64
        Length of that move, cells: 1, sqrt 2, or 0 where none descends.
    """
    rows, cols = values.shape
    index = np.arange(rows * cols).reshape(rows, cols)
    best = np.full(values.shape, np.inf)
    nxt = index.copy()
    step_len = np.zeros(values.shape)
    pad_v = np.pad(values, 1, constant_values=np.inf)
    pad_p = np.pad(passable, 1, constant_values=False)
    pad_f = np.pad(free, 1, constant_values=False)
    for dr, dc, step in ROW_MAJOR:
        v = pad_v[1 + dr : 1 + dr + rows, 1 + dc : 1 + dc + cols]
        ok = passable & pad_p[1 + dr : 1 + dr + rows, 1 + dc : 1 + dc + cols]
        if dr and dc:
            # Diagonals may cut past any free cell, as in the move graph.
            ok &= pad_f[1 + dr : 1 + dr + rows, 1 : 1 + cols]
            ok &= pad_f[1 : 1 + rows, 1 + dc : 1 + dc + cols]
        cand = np.where(ok, v + step, np.inf)
        better = cand < best - 1e-9
        best = np.where(better, cand, best)
        nxt = np.where(better, index + dr * cols + dc, nxt)
        step_len = np.where(better, step, step_len)
    # Only moves that descend count; a cell at a minimum points at itself.
    flat_v = values.ravel()
    down = flat_v[nxt.ravel()] < flat_v - 1e-12
    return np.where(down, nxt.ravel(), index.ravel()), np.where(down, step_len.ravel(), 0.0)


def shortest_costs(
    passable: NDArray[np.bool_],
    goals: NDArray[np.bool_],
    weight: NDArray[np.floating] | None = None,
) -> NDArray[np.float64]:
    """Compute V exactly, by Dijkstra from the goals on the reversed move graph.

    The exact engine for the cost model of [Thr98] section 2.5 (scipy.sparse.csgraph).

    Parameters
    ----------
    passable : (H, W) ndarray of bool
        Cells the robot may occupy.
    goals : (H, W) ndarray of bool
        Goal cells; those not passable are ignored.
    weight : (H, W) ndarray of float or None
        Cost factor of entering each cell; None: 1 everywhere.

    Returns
    -------
    (H, W) ndarray of float64
        The cost of the cheapest path from every cell to the nearest goal, in cells times
        weight; inf where no goal is reachable or the cell is not passable.
    """
    from scipy.sparse.csgraph import dijkstra

    graph = move_graph(passable, weight)
    sources = np.flatnonzero(goals & passable)
    if len(sources) == 0:
        return np.full(passable.shape, np.inf)
    dist = dijkstra(graph.T.tocsr(), directed=True, indices=sources, min_only=True)  # type: ignore[attr-defined]
    out = np.asarray(dist, dtype=np.float64).reshape(passable.shape)
    out[~passable] = np.inf
    return out


@dataclass
class SweepStats:
    """What a value-iteration run cost.

    Attributes
    ----------
    sweeps : int
        Sweeps over the grid (or its bounding box), the selective reset's passes included.
    backups : int
        Cell backups: cells updated, summed over sweeps.
    resets : int
        Cells set to infinity by the selective reset.
    """

    sweeps: int = 0
    backups: int = 0
    resets: int = 0


@dataclass
class ValueIteration:
    """The paper's value iteration over a grid ([Thr98] section 2.5).

    Kept between calls so that a changed map is re-planned by the selective reset and a few
    sweeps inside a bounding box.

    Attributes
    ----------
    passable : (H, W) ndarray of bool
        Cells the robot may occupy.
    goals : (H, W) ndarray of bool
        Goal cells (V = 0), only passable ones.
    weight : (H, W) ndarray of float64 or None
        Cost factor of entering each cell; None: 1 everywhere.
    bounding_box : bool
        Sweep only inside the box of the cells that changed in the sweep before.
    clear : (H, W) ndarray of bool or None
        Free cells a diagonal may cut past; None: ``passable``.
    values : (H, W) ndarray of float64
        V, the cost to the nearest goal in cells times weight (inf where none is reachable
        yet); 0 on goals and inf elsewhere until :meth:`solve`.
    """

    passable: NDArray[np.bool_]
    goals: NDArray[np.bool_]
    weight: NDArray[np.float64] | None = None
    bounding_box: bool = True
    clear: NDArray[np.bool_] | None = None  # free cells a diagonal may cut past (default passable)
    values: NDArray[np.float64] = field(init=False)
    _allowed: list[NDArray[np.bool_]] = field(init=False, repr=False)
    _w: NDArray[np.float64] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        """Coerce the masks, keep passable goals and start V at 0 on goals, inf elsewhere."""
        self.passable = np.asarray(self.passable, dtype=bool)
        self.goals = np.asarray(self.goals, dtype=bool) & self.passable
        self._prepare()
        self.values = np.where(self.goals, 0.0, np.inf)

    def _prepare(self) -> None:
        """Precompute where each move is allowed and the cells' weights."""
        self._allowed = _allowed(self.passable, self.clear)
        self._w = (
            np.ones(self.passable.shape)
            if self.weight is None
            else np.asarray(self.weight, dtype=np.float64)
        )

    def _best(self, v: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return the min over moves of V(neighbour) + cost, inf where no move is allowed."""
        best = np.full(v.shape, np.inf)
        for (dr, dc, step), ok in zip(MOVES, self._allowed, strict=True):
            cand = _shift(v, dr, dc, np.inf) + step * _shift(self._w, dr, dc, 1.0)
            np.minimum(best, np.where(ok, cand, np.inf), out=best)
        return best

    def solve(self, *, box: tuple[int, int, int, int] | None = None) -> SweepStats:
        """Sweep until no value changes.

        Each sweep after the first covers only the box of the last sweep's changes (grown by
        one cell) when ``bounding_box``; :attr:`values` is updated in place.

        Parameters
        ----------
        box : (r0, r1, c0, c1) tuple of int or None
            Half-open rows [r0, r1) and columns [c0, c1) of the first sweep; None: the grid.

        Returns
        -------
        SweepStats
            What the sweeps cost.
        """
        stats = SweepStats()
        rows, cols = self.passable.shape
        r0, r1, c0, c1 = box if box is not None else (0, rows, 0, cols)
        free = self.passable & ~self.goals
        while r0 < r1 and c0 < c1:
            # One sweep (Jacobi: every cell from the values of the sweep before) over the box
            # grown by one cell, so that the neighbours of the box's cells take part.
            a0, a1, b0, b1 = max(0, r0 - 1), min(rows, r1 + 1), max(0, c0 - 1), min(cols, c1 + 1)
            sub = self.values[a0:a1, b0:b1]
            best = self._best_in(a0, a1, b0, b1)
            better = free[a0:a1, b0:b1] & (best < sub - 1e-12)
            stats.sweeps += 1
            stats.backups += int(free[a0:a1, b0:b1].sum())
            if not better.any():
                break
            sub[better] = best[better]
            if self.bounding_box:
                rr, cc = np.nonzero(better)
                r0, r1 = a0 + int(rr.min()), a0 + int(rr.max()) + 1
                c0, c1 = b0 + int(cc.min()), b0 + int(cc.max()) + 1
            else:
                r0, r1, c0, c1 = 0, rows, 0, cols
        return stats

    def _best_in(self, a0: int, a1: int, b0: int, b1: int) -> NDArray[np.float64]:
        """Return _best over the window [a0, a1) x [b0, b1), reading one cell beyond it."""
        rows, cols = self.passable.shape
        e0, e1, f0, f1 = max(0, a0 - 1), min(rows, a1 + 1), max(0, b0 - 1), min(cols, b1 + 1)
        v = self.values[e0:e1, f0:f1]
        w = self._w[e0:e1, f0:f1]
        best = np.full(v.shape, np.inf)
        for (dr, dc, step), ok in zip(MOVES, self._allowed, strict=True):
            cand = _shift(v, dr, dc, np.inf) + step * _shift(w, dr, dc, 1.0)
            np.minimum(best, np.where(ok[e0:e1, f0:f1], cand, np.inf), out=best)
        return best[a0 - e0 : a0 - e0 + (a1 - a0), b0 - f0 : b0 - f0 + (b1 - b0)]

    def update_map(
        self,
        passable: NDArray[np.bool_],
        goals: NDArray[np.bool_] | None = None,
        weight: NDArray[np.float64] | None = None,
    ) -> SweepStats:
        """Take a changed map, reset selectively, and re-solve in the box of what changed.

        The selective reset of [Thr98] section 2.5: values lower than any neighbour can
        support are set to infinity, repeatedly, before the sweeps resume.

        Parameters
        ----------
        passable : (H, W) ndarray of bool
            The new passable cells.
        goals : (H, W) ndarray of bool or None
            The new goal cells; None keeps the goals (those still passable).
        weight : (H, W) ndarray of float64 or None
            The new cost factors; None keeps them.

        Returns
        -------
        SweepStats
            The cost of the reset and the sweeps together.
        """
        passable = np.asarray(passable, dtype=bool)
        goals = self.goals if goals is None else np.asarray(goals, dtype=bool) & passable
        changed = (passable != self.passable) | (goals != self.goals)
        if weight is not None:
            old = self._w
            new = np.asarray(weight, dtype=np.float64)
            changed |= np.abs(new - old) > 0
        self.passable, self.goals = passable, goals & passable
        self.weight = weight if weight is not None else self.weight
        self._prepare()
        self.values[~self.passable] = np.inf
        self.values[self.goals] = 0.0
        stats = SweepStats()
        if not changed.any():
            return stats
        # Selective reset: a value lower than every neighbour can support came through a move
        # that no longer exists or got dearer; set it to infinity, and repeat for the values
        # that leaned on it. Only cells next to a change or to a reset cell can lose their
        # support, so each pass looks at the box of those grown by one cell.
        free = self.passable & ~self.goals
        rows, cols = self.passable.shape
        rr, cc = np.nonzero(changed)
        r0, r1, c0, c1 = int(rr.min()), int(rr.max()) + 1, int(cc.min()), int(cc.max()) + 1
        while True:
            a0, a1, b0, b1 = max(0, r0 - 1), min(rows, r1 + 1), max(0, c0 - 1), min(cols, c1 + 1)
            sub = self.values[a0:a1, b0:b1]
            support = self._best_in(a0, a1, b0, b1)
            too_small = free[a0:a1, b0:b1] & np.isfinite(sub) & (sub < support - 1e-9)
            stats.sweeps += 1
            stats.backups += int(free[a0:a1, b0:b1].sum())
            if not too_small.any():
                break
            stats.resets += int(too_small.sum())
            changed[a0:a1, b0:b1] |= too_small
            sub[too_small] = np.inf
            rr, cc = np.nonzero(too_small)
            r0, r1 = a0 + int(rr.min()), a0 + int(rr.max()) + 1
            c0, c1 = b0 + int(cc.min()), b0 + int(cc.max()) + 1
        rr, cc = np.nonzero(changed)
        box = (int(rr.min()), int(rr.max()) + 1, int(cc.min()), int(cc.max()) + 1)
        solved = self.solve(box=box if self.bounding_box else None)
        stats.sweeps += solved.sweeps
        stats.backups += solved.backups
        return stats


def descend_path(
    values: NDArray[np.float64],
    passable: NDArray[np.bool_],
    start: tuple[int, int],
    weight: NDArray[np.float64] | None = None,
    *,
    limit: int | None = None,
) -> list[tuple[int, int]]:
    """Follow steepest descent in V from ``start``.

    Each step takes the allowed move with the least V(neighbour) + cost (ties to the first in
    MOVES), until a cell with V = 0 or one where no move descends.

    Parameters
    ----------
    values : (H, W) ndarray of float64
        V, cost to the goal (inf where unreachable).
    passable : (H, W) ndarray of bool
        Cells the robot may occupy.
    start : (row, col) tuple of int
        The first cell.
    weight : (H, W) ndarray of float64 or None
        Cost factor of entering each cell; None: 1 everywhere.
    limit : int or None
        Most steps; None: the number of cells.

    Returns
    -------
    list of (row, col) tuple of int
        The cells from ``start`` on; [] when V is infinite at the start.
    """
    if not np.isfinite(values[start]):
        return []
    allowed = _allowed(np.asarray(passable, dtype=bool))
    w = np.ones(values.shape) if weight is None else weight
    rows, cols = values.shape
    path = [start]
    r, c = start
    for _ in range(limit if limit is not None else rows * cols):
        if values[r, c] <= 0.0:
            break
        best, nxt = math.inf, None
        for (dr, dc, step), ok in zip(MOVES, allowed, strict=True):
            if ok[r, c]:
                cand = values[r + dr, c + dc] + step * w[r + dr, c + dc]
                if cand < best - 1e-12:
                    best, nxt = cand, (r + dr, c + dc)
        if nxt is None or values[nxt] >= values[r, c]:
            break
        r, c = nxt
        path.append(nxt)
    return path
