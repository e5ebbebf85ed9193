"""The value function of [Thr98] section 2.5 by an exact search, for maps that change every scan.

:class:`~thrunmap.planning.grid.ValueIteration` is the paper's algorithm: Jacobi sweeps until
nothing changes, with the selective reset and the bounding box. Its fixed point is the cost
of the cheapest path to a goal, ``V(a) = min over moves a -> b of V(b) + step * weight[b]``.
A mapping robot's map changes everywhere at every scan (the decay touches every cell's
weight), so the reset re-plans nearly all of it each time, and the sweeps it needs grow with
the longest path in cells: on a building floor of 300,000 cells an update costs seconds.

:class:`ExactValues` finds the same fixed point by Dijkstra's algorithm from the goals over
the reversed moves, from scratch at every update: each cell is settled once, O(N log N) for
N cells. Its values are the same floats: a settled cell's value is the least of
``V(b) + step * weight[b]`` over its neighbours b with their final values, the sum the sweeps
make (tested equal to value iteration from scratch on random maps).

Two engines, the same floats:

- ``"kernel"``: a binary heap with decrease-key over the grid itself, compiled with numba.
  No library offers it: scipy's Dijkstra needs the move graph as a sparse matrix, whose
  construction alone costs more than the search (the weights change at every update), and
  scikit-image's MCP cuts corners.
- ``"scipy"``: :func:`~thrunmap.planning.grid.shortest_costs` (scipy's Dijkstra on the move
  graph), the reference and the fallback where numba is not installed.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..errors import ThrunmapError
from ..jit import loader
from .grid import MOVES, SweepStats, shortest_costs

__all__ = ["VALUE_ENGINES", "ExactValues", "exact_values", "kernel_available"]

VALUE_ENGINES = ("auto", "kernel", "scipy")


def _search(
    passable: NDArray[np.bool_],
    clear: NDArray[np.bool_],
    goals: NDArray[np.bool_],
    weight: NDArray[np.float64],
    moves: NDArray[np.float64],
    out: NDArray[np.float64],
) -> int:  # pragma: no cover - compiled
    """Dijkstra from the goals over the reversed moves into ``out``; the cells settled."""
    rows, cols = passable.shape
    n = rows * cols
    ok = passable.ravel()
    side = clear.ravel()
    goal = goals.ravel()
    w = weight.ravel()
    value = out.ravel()
    value[:] = np.inf
    # Binary min-heap of cells with their keys beside them; where[cell]: its slot, -1
    # outside the heap.
    heap = np.empty(n, np.int64)
    keys = np.empty(n)
    where = np.full(n, -1, np.int64)
    size = 0
    for a in range(n):
        if goal[a] and ok[a]:
            value[a] = 0.0
            heap[size] = a
            keys[size] = 0.0
            where[a] = size
            size += 1
    n_moves = moves.shape[0]
    drs = np.empty(n_moves, np.int64)
    dcs = np.empty(n_moves, np.int64)
    steps = np.empty(n_moves)
    for d in range(n_moves):
        drs[d] = int(moves[d, 0])
        dcs[d] = int(moves[d, 1])
        steps[d] = moves[d, 2]
    settled = 0
    while size > 0:
        b = heap[0]
        where[b] = -1
        size -= 1
        if size > 0:
            # The last cell to the root, sifted down.
            last = heap[size]
            key = keys[size]
            i = 0
            while True:
                j = 2 * i + 1
                if j >= size:
                    break
                if j + 1 < size and keys[j + 1] < keys[j]:
                    j += 1
                if keys[j] >= key:
                    break
                heap[i] = heap[j]
                keys[i] = keys[j]
                where[heap[i]] = i
                i = j
            heap[i] = last
            keys[i] = key
            where[last] = i
        settled += 1
        rb = b // cols
        cb = b - rb * cols
        vb = value[b]
        wb = w[b]
        for d in range(n_moves):
            dr = drs[d]
            dc = dcs[d]
            # The cell a whose move (dr, dc) leads to b.
            ra = rb - dr
            ca = cb - dc
            if ra < 0 or ra >= rows or ca < 0 or ca >= cols:
                continue
            a = b - dr * cols - dc
            if not ok[a] or goal[a]:
                continue
            if dr != 0 and dc != 0 and not (side[a + dr * cols] and side[a + dc]):
                continue  # no corner cutting
            cand = vb + steps[d] * wb
            if cand < value[a]:
                value[a] = cand
                i = where[a]
                if i < 0:
                    i = size
                    size += 1
                while i > 0:  # sift up
                    p = (i - 1) // 2
                    if keys[p] <= cand:
                        break
                    heap[i] = heap[p]
                    keys[i] = keys[p]
                    where[heap[i]] = i
                    i = p
                heap[i] = a
                keys[i] = cand
                where[a] = i
    return settled


_compiled = loader(_search)


_MOVES = np.array(MOVES, dtype=np.float64)


def kernel_available() -> bool:
    """Return whether the compiled engine can be used (numba imports)."""
    return _compiled() is not None


def exact_values(
    passable: NDArray[np.bool_],
    goals: NDArray[np.bool_],
    weight: NDArray[np.floating] | None = None,
    clear: NDArray[np.bool_] | None = None,
    *,
    engine: str = "auto",
) -> tuple[NDArray[np.float64], int]:
    """Compute V exactly: the fixed point of value iteration, by Dijkstra from the goals.

    Parameters
    ----------
    passable : (H, W) ndarray of bool
        Cells the robot may occupy.
    goals : (H, W) ndarray of bool
        Goal cells (V = 0); those not passable are ignored.
    weight : (H, W) ndarray of float or None
        Cost factor of entering each cell, positive; None: 1 everywhere.
    clear : (H, W) ndarray of bool or None
        Cells a diagonal may cut past; None: ``passable``.
    engine : {"auto", "kernel", "scipy"}
        The compiled search, scipy's (the reference), or the first where numba imports.

    Returns
    -------
    values : (H, W) ndarray of float64
        V, in cells times weight; inf where no goal is reachable or the cell is not passable.
    settled : int
        Cells whose value the search settled (the goals included).

    Raises
    ------
    ValueError
        An unknown engine.
    ThrunmapError
        ``"kernel"`` without numba.
    """
    if engine not in VALUE_ENGINES:
        raise ValueError(f"unknown value-function engine {engine!r}; choose one of {VALUE_ENGINES}")
    passable = np.ascontiguousarray(passable, dtype=bool)
    goals = np.ascontiguousarray(goals, dtype=bool)
    w = (
        np.ones(passable.shape)
        if weight is None
        else np.ascontiguousarray(weight, dtype=np.float64)
    )
    kernel = _compiled() if engine != "scipy" else None
    if engine == "kernel" and kernel is None:
        raise ThrunmapError(
            "The value-function engine 'kernel' needs numba, which is not installed: "
            "pip install numba, or use the engine 'scipy'."
        )
    if kernel is None:
        if clear is not None and not np.array_equal(clear, passable):
            raise ValueError("the scipy engine cuts corners past passable cells only")
        values = shortest_costs(passable, goals, w)
        return values, int(np.isfinite(values).sum())
    side = passable if clear is None else np.ascontiguousarray(clear, dtype=bool)
    out = np.empty(passable.shape)
    settled = kernel(passable, side, goals, w, _MOVES, out)
    return out, int(settled)


class ExactValues:
    """V kept up to date by an exact search from scratch, with :class:`ValueIteration`'s calls.

    The same members the mapping drivers use: :attr:`values`, :meth:`solve` and
    :meth:`update_map`, whose statistics count the cells settled as backups (one sweep).

    Parameters
    ----------
    passable : (H, W) ndarray of bool
        Cells the robot may occupy.
    goals : (H, W) ndarray of bool
        Goal cells (V = 0), only passable ones.
    weight : (H, W) ndarray of float64 or None
        Cost factor of entering each cell; None: 1 everywhere.
    engine : {"auto", "kernel", "scipy"}
        As :func:`exact_values`.

    Attributes
    ----------
    values : (H, W) ndarray of float64
        V (inf where no goal is reachable), after :meth:`solve`; 0 on goals and inf elsewhere
        before.
    """

    def __init__(
        self,
        passable: NDArray[np.bool_],
        goals: NDArray[np.bool_],
        weight: NDArray[np.float64] | None = None,
        *,
        engine: str = "auto",
    ) -> None:
        self.passable = np.asarray(passable, dtype=bool)
        self.goals = np.asarray(goals, dtype=bool) & self.passable
        self.weight = weight
        self.engine = engine
        self.values = np.where(self.goals, 0.0, math.inf)

    def solve(self) -> SweepStats:
        """Compute V for the current map.

        Returns
        -------
        SweepStats
            One sweep; backups: the cells settled.
        """
        self.values, settled = exact_values(
            self.passable, self.goals, self.weight, engine=self.engine
        )
        return SweepStats(sweeps=1, backups=settled)

    def update_map(
        self,
        passable: NDArray[np.bool_],
        goals: NDArray[np.bool_] | None = None,
        weight: NDArray[np.float64] | None = None,
    ) -> SweepStats:
        """Take a changed map and compute V for it from scratch.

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
            As :meth:`solve`.
        """
        self.passable = np.asarray(passable, dtype=bool)
        new_goals = self.goals if goals is None else np.asarray(goals, dtype=bool)
        self.goals = new_goals & self.passable
        if weight is not None:
            self.weight = weight
        return self.solve()
