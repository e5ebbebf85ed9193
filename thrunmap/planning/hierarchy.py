"""The hierarchical planner of [Thr98] section 3.2, for one query.

The topological plan (hop count over the region graph, or with ``metric`` the metric
planner's region sequence, :mod:`.metric`), the triplet plans that drive the robot through
it, and the final-goal plan inside the last region; beside it the grid-optimal path.

For the plan T_1 .. T_n and each triple <T_i, T_i+1, T_i+2> (T_n+1 := T_n), a plan over the
cells of T_i, T_i+1 and T_i+2 leads to the cost-nearest cell of T_i+2; the robot follows it
(steepest descent) while in T_i and hands over to the next triple when it enters T_i+1. In
T_n a plan to the goal, moving only through T_n, takes it home. Moves break ties by the
smallest row-major cell index (PAPER_NOTES 3.2). Hop-count plans break ties as
:func:`hop_plan` says: planned from the smaller region id, each step to the smallest id one
hop nearer, and the other direction is the reverse.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from itertools import pairwise
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ThrunmapError
from ..io.topology import PlanTables
from .grid import MOVES, ValueIteration, shortest_costs
from .metric import LineGraph

__all__ = [
    "HierarchicalPlan",
    "PlanError",
    "PlanSummary",
    "build_tables",
    "check_tables",
    "hop_plan",
    "path_length",
    "plan_query",
    "plan_triples",
    "region_cells",
    "region_plans",
    "triplet_pointers",
]

# Moves by the row-major index of the cell they lead to: the tie-break of PAPER_NOTES 3.2.
_ROW_MAJOR = sorted(MOVES, key=lambda m: (m[0], m[1]))


class PlanError(ThrunmapError):
    """A query that cannot be planned (bad point, unreachable goal)."""


@dataclass(frozen=True)
class PlanSummary:
    """The lengths of one hierarchical plan against the grid-optimal path.

    Attributes
    ----------
    regions : list of int
        The region sequence.
    hierarchical_length, optimal_length : float
        Path lengths, metres.
    loss : float
        ``hierarchical_length - optimal_length``, metres.
    loss_percent : float
        The loss in percent of the optimal length (0 for a zero-length path).
    hierarchical_cells, optimal_cells : int
        Moves along each path.
    """

    regions: list[int]
    hierarchical_length: float
    optimal_length: float
    loss: float
    loss_percent: float
    hierarchical_cells: int
    optimal_cells: int

    def as_dict(self) -> dict[str, Any]:
        """Return the fields as a JSON object (``plan --json``)."""
        return asdict(self)


@dataclass(frozen=True)
class HierarchicalPlan:
    """One query's plan.

    Attributes
    ----------
    regions : list of int
        The region sequence T_1 .. T_n.
    path : list of (int, int)
        The driven path, cells (row, col), start to goal.
    optimal : list of (int, int)
        The grid-optimal path, cells (row, col).
    """

    regions: list[int]
    path: list[tuple[int, int]]
    optimal: list[tuple[int, int]]

    def summary(self, resolution: float) -> PlanSummary:
        """Measure the driven and the optimal path.

        Parameters
        ----------
        resolution : float
            Cell size, metres.

        Returns
        -------
        PlanSummary
            The region sequence, both lengths (metres) and the loss.
        """
        hier = path_length(self.path) * resolution
        best = path_length(self.optimal) * resolution
        return PlanSummary(
            regions=self.regions,
            hierarchical_length=hier,
            optimal_length=best,
            loss=hier - best,
            loss_percent=100.0 * (hier - best) / best if best > 0 else 0.0,
            hierarchical_cells=len(self.path) - 1,
            optimal_cells=len(self.optimal) - 1,
        )


def path_length(path: list[tuple[int, int]]) -> float:
    """Measure a path of 8-connected moves.

    Parameters
    ----------
    path : list of (int, int)
        Cells (row, col), each one move from the one before.

    Returns
    -------
    float
        The length, cells (1 per straight move, sqrt 2 per diagonal one).
    """
    total = 0.0
    for (r0, c0), (r1, c1) in pairwise(path):
        total += math.sqrt(2.0) if (r0 != r1 and c0 != c1) else 1.0
    return total


def hop_plan(neighbours: list[list[int]], start: int, goal: int) -> list[int] | None:
    """Find the hop-count region sequence from ``start`` to ``goal`` ([Thr98] section 3.2).

    The plan between regions m < M is planned from m: each step goes to the neighbour one
    hop nearer M (breadth-first hop counts from M) with the smallest id. The plan from M to
    m is that sequence reversed (plans are symmetric, as [Thr98]'s are), so the smallest-id
    rule holds along the plan from the smaller region only: on a ring of six regions 1 -> 4
    is [1, 0, 5, 4] and 4 -> 1 is [4, 5, 0, 1], not [4, 3, 2, 1].

    Parameters
    ----------
    neighbours : list of list of int
        The adjacent regions of every region, sorted.
    start, goal : int
        Region ids.

    Returns
    -------
    list of int or None
        The regions T_1 = ``start`` .. T_n = ``goal``; None when the goal is not connected.
    """
    if start > goal:
        back = _hop_plan(neighbours, goal, start)
        return None if back is None else back[::-1]
    return _hop_plan(neighbours, start, goal)


def _hop_plan(neighbours: list[list[int]], start: int, goal: int) -> list[int] | None:
    """Return the hop-count plan from ``start`` to ``goal``, ties to the smallest id."""
    dist = {goal: 0}
    frontier = [goal]
    while frontier:
        nxt = []
        for node in frontier:
            for m in neighbours[node]:
                if m not in dist:
                    dist[m] = dist[node] + 1
                    nxt.append(m)
        frontier = nxt
    if start not in dist:
        return None
    path = [start]
    while path[-1] != goal:
        here = path[-1]
        path.append(min(m for m in neighbours[here] if dist.get(m) == dist[here] - 1))
    return path


def _descend(
    values: NDArray[np.float64],
    passable: NDArray[np.bool_],
    start: tuple[int, int],
    stop: NDArray[np.bool_],
    free: NDArray[np.bool_],
) -> list[tuple[int, int]]:
    """Steepest descent in V from ``start`` until a cell of ``stop`` (or V = 0)."""
    rows, cols = values.shape
    path = [start]
    r, c = start
    for _ in range(rows * cols):
        if stop[r, c] or values[r, c] <= 0.0:
            break
        best, nxt = math.inf, None
        for dr, dc, step in _ROW_MAJOR:
            rr, cc = r + dr, c + dc
            if not (0 <= rr < rows and 0 <= cc < cols and passable[rr, cc]):
                continue
            if dr and dc and not (free[r + dr, c] and free[r, c + dc]):
                continue
            cand = values[rr, cc] + step
            if cand < best - 1e-9:
                best, nxt = cand, (rr, cc)
        if nxt is None or not values[nxt] < values[r, c]:
            raise PlanError(f"the plan is stuck at cell {r, c} (no descending move)")
        r, c = nxt
        path.append(nxt)
    return path


def _values(
    passable: NDArray[np.bool_], goals: NDArray[np.bool_], free: NDArray[np.bool_]
) -> NDArray[np.float64]:
    """Run value iteration in the bounding box of ``passable``, diagonals past any free cell."""
    out = np.full(passable.shape, np.inf)
    rr, cc = np.nonzero(passable)
    if len(rr) == 0:
        return out
    r0, r1 = max(0, rr.min() - 1), rr.max() + 2
    c0, c1 = max(0, cc.min() - 1), cc.max() + 2
    vi = ValueIteration(passable[r0:r1, c0:c1], goals[r0:r1, c0:c1], clear=free[r0:r1, c0:c1])
    vi.solve()
    out[r0:r1, c0:c1] = vi.values
    return out


def _walk(
    moves: tuple[NDArray[np.int64], NDArray[np.int64]],
    start: tuple[int, int],
    labels: NDArray[np.int32],
    here: int,
) -> list[tuple[int, int]]:
    """Follow a triplet table from ``start`` while in region ``here``."""
    cells, nxt = moves
    cols = labels.shape[1]
    lookup = dict(zip(cells.tolist(), nxt.tolist(), strict=True))
    out: list[tuple[int, int]] = []
    cell = start[0] * cols + start[1]
    for _ in range(len(cells) + 1):
        r, c = divmod(cell, cols)
        if labels[r, c] != here:
            return out
        step = lookup[cell]
        if step == cell:
            raise PlanError(f"the triplet plan is stuck at cell {(r, c)}")
        cell = step
        out.append(divmod(cell, cols))
    raise PlanError("the triplet plan runs in a circle")


def plan_query(
    labels: NDArray[np.int32],
    neighbours: list[list[int]],
    start: tuple[int, int],
    goal: tuple[int, int],
    metric: LineGraph | None = None,
    tables: PlanTables | None = None,
) -> HierarchicalPlan:
    """Plan one query hierarchically, and the grid-optimal path beside it ([Thr98] section 3.2).

    With ``metric`` the region sequence is the metric planner's (:mod:`.metric`, over the
    critical lines, for these two cells) instead of the hop-count plan; the triplet and
    final-goal planners that drive it are the same. With ``tables`` the hop-count region
    plan and the triplet legs are looked up; only the final-goal plan is computed.

    Parameters
    ----------
    labels : (rows, cols) ndarray of int32
        Region id per cell, -1 outside free space.
    neighbours : list of list of int
        The adjacent regions of every region, sorted.
    start, goal : (int, int)
        Cells (row, col), both free.
    metric : LineGraph, optional
        The line graph of ``labels`` (:class:`~thrunmap.planning.metric.LineGraph`); hop
        count without.
    tables : PlanTables, optional
        Precomputed hop-count plans (:func:`build_tables`); not with ``metric``.

    Returns
    -------
    HierarchicalPlan
        The region sequence, the driven path and the optimal path, cells (row, col).

    Raises
    ------
    PlanError
        The goal is not connected to the start, or a plan gets stuck.
    ValueError
        Both ``metric`` and ``tables`` were given.
    """
    free = labels >= 0
    a, b = int(labels[start]), int(labels[goal])
    if metric is not None and tables is not None:
        raise ValueError("the plan tables hold hop-count plans; give them without metric")
    if metric is not None:
        regions = metric.plan(start, goal)
    elif tables is not None:
        regions = tables.plans.get((a, b))
    else:
        regions = hop_plan(neighbours, a, b)
    if regions is None:
        raise PlanError(f"the goal's region {b} is not connected to the start's region {a}")
    goal_mask = np.zeros_like(free)
    goal_mask[goal] = True
    optimal_v = shortest_costs(free, goal_mask)
    if not np.isfinite(optimal_v[start]):
        raise PlanError("the goal cannot be reached from the start on the grid")
    optimal = _descend(optimal_v, free, start, goal_mask, free)
    path = [start]
    padded = [*regions, regions[-1]]
    i = 0
    while i < len(regions) - 1:
        here, nxt, then = padded[i], padded[i + 1], padded[i + 2]
        if tables is not None:
            path.extend(_walk(tables.moves[(here, nxt, then)], path[-1], labels, here))
        else:
            passable = np.isin(labels, [here, nxt, then])
            values = _values(passable, labels == then, free)
            leg = _descend(values, passable, path[-1], labels == nxt, free)
            path.extend(leg[1:])
        # Entered T_i+1 (or, cutting a corner, a region further along): the next triple.
        reached = int(labels[path[-1]])
        i = regions.index(reached, i + 1) if reached in regions[i + 1 :] else i + 1
    final = _values(labels == b, goal_mask, free)
    if not np.isfinite(final[path[-1]]):
        raise PlanError(f"the goal cannot be reached inside its region {b}")
    path.extend(_descend(final, labels == b, path[-1], goal_mask, free)[1:])
    return HierarchicalPlan(regions, path, optimal)


def region_cells(labels: NDArray[np.int32], regions: int) -> list[NDArray[np.int64]]:
    """Return the cells of each region, row-major indices in ascending order, from one sort.

    Parameters
    ----------
    labels : (rows, cols) ndarray of int32
        Region id per cell, -1 outside free space.
    regions : int
        Number of regions (ids 0 .. regions - 1).

    Returns
    -------
    list of (K_r,) ndarray of int64
        Per region, its cells.
    """
    flat = labels.ravel()
    order = np.argsort(flat, kind="stable")
    bounds = np.searchsorted(flat[order], np.arange(regions + 1))
    return [np.asarray(order[bounds[r] : bounds[r + 1]], dtype=np.int64) for r in range(regions)]


def build_tables(labels: NDArray[np.int32], neighbours: list[list[int]]) -> PlanTables:
    """All hop-count region plans and their triplet plans, for look-ups ([Thr98] section 3.2).

    Parameters
    ----------
    labels : (rows, cols) ndarray of int32
        Region id per cell, -1 outside free space.
    neighbours : list of list of int
        The adjacent regions of every region, sorted.

    Returns
    -------
    PlanTables
        The plan of every ordered pair of connected regions, and for every triple those
        plans use, the next cell (row-major index) from each cell of its first region.
    """
    from .grid import move_graph

    plans = region_plans(neighbours)
    free = labels >= 0
    graph = move_graph(free).tocsr()  # type: ignore[attr-defined]
    cells_of = region_cells(labels, len(neighbours))
    moves: dict[tuple[int, int, int], tuple[NDArray[np.int64], NDArray[np.int64]]] = {}
    toward: tuple[tuple[int, int], NDArray[np.int64], NDArray[np.float64]] | None = None
    # Grouped by (T_i+1, T_i+2): the distances to T_i+2 within those two regions serve every
    # T_i that comes before them.
    for a, b, c in sorted(plan_triples(plans), key=lambda t: (t[1], t[2], t[0])):
        if toward is None or toward[0] != (b, c):
            toward = ((b, c), *_toward(graph, cells_of, b, c))
        _, inside, to_c = toward
        pointer = _banded_pointers(graph, labels, free, cells_of[a], inside, to_c)
        if pointer is None:  # a shortcut through T_i: the whole search (exact either way)
            pointer = triplet_pointers(graph, labels, free, (a, b, c))[0][cells_of[a]]
        moves[(a, b, c)] = (cells_of[a], pointer)
    return PlanTables(plans, moves)


def _toward(
    graph: Any, cells_of: list[NDArray[np.int64]], b: int, c: int
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Return the cells of regions ``b`` and ``c`` (sorted) and their cost to ``c`` within them."""
    from scipy.sparse.csgraph import dijkstra

    inside = np.union1d(cells_of[b], cells_of[c])
    sub = graph[inside][:, inside]
    to_c = dijkstra(
        sub.T, directed=True, indices=np.searchsorted(inside, cells_of[c]), min_only=True
    )
    return inside, np.asarray(to_c, dtype=np.float64)


def _banded_pointers(
    graph: Any,
    labels: NDArray[np.int32],
    free: NDArray[np.bool_],
    first: NDArray[np.int64],
    inside: NDArray[np.int64],
    to_c: NDArray[np.float64],
) -> NDArray[np.int64] | None:
    """Steepest-descent pointers of the cells of T_i for a triple, from a search over T_i alone.

    :func:`triplet_pointers` searches all three regions; for a large T_i+1 adjacent to many
    regions (a corridor) that is most of the map, for every one of its many triples. Here the
    costs to T_i+2 within T_i+1 and T_i+2 (``to_c``, shared by every T_i) seed a search over
    T_i and the band of cells next to it. If that search lowers the cost of no band cell, no
    path through T_i shortens any path outside it, so the costs on T_i are exactly those of
    the three-region search, and so are the pointers (ties within 1e-9, as
    :func:`~thrunmap.planning.grid.descent_pointers` breaks them). Otherwise None: the caller
    runs the full search. No library searches from seeded costs, hence the virtual source.
    """
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    from .grid import descent_pointers

    rows_a = graph[first]
    near = np.unique(rows_a.indices)
    band = near[np.isin(near, inside, assume_unique=True)]
    band = band[~np.isin(band, first, assume_unique=True)]
    if len(band) == 0:
        return None
    nodes = np.concatenate([first, band])
    sort = np.argsort(nodes, kind="stable")
    nodes = nodes[sort]
    sub = graph[nodes][:, nodes].tocoo()
    n = len(nodes)
    seed = to_c[np.searchsorted(inside, band)]
    where_band = np.searchsorted(nodes, band)
    # Virtual node n reaches each band cell at its seeded cost (+1, as a stored weight must be
    # positive; taken off below).
    g = csr_matrix(
        (
            np.concatenate([sub.data, seed + 1.0]),
            (
                np.concatenate([sub.row, np.full(len(band), n)]),
                np.concatenate([sub.col, where_band]),
            ),
        ),
        shape=(n + 1, n + 1),
    )
    cost = np.asarray(dijkstra(g, directed=True, indices=n)[:n], dtype=np.float64) - 1.0
    if np.any(cost[where_band] < seed - 1e-9):
        return None
    cost[where_band] = seed
    # Descent on a window around T_i (its cells' neighbours all lie inside it).
    height, width = labels.shape
    r, col = np.divmod(nodes, width)
    fr, fc = np.divmod(first, width)
    r0, r1 = max(int(fr.min()) - 1, 0), min(int(fr.max()) + 2, height)
    c0, c1 = max(int(fc.min()) - 1, 0), min(int(fc.max()) + 2, width)
    values = np.full((r1 - r0, c1 - c0), np.inf)
    keep = (r >= r0) & (r < r1) & (col >= c0) & (col < c1)
    values[r[keep] - r0, col[keep] - c0] = cost[keep]
    passable = np.zeros(values.shape, dtype=bool)
    passable[r[keep] - r0, col[keep] - c0] = True
    nxt, _ = descent_pointers(values, passable, free[r0:r1, c0:c1])
    local = (fr - r0) * (c1 - c0) + (fc - c0)
    nr, nc = np.divmod(nxt[local], c1 - c0)
    return np.asarray((nr + r0) * width + (nc + c0), dtype=np.int64)


def check_tables(
    tables: PlanTables,
    labels: NDArray[np.int32],
    neighbours: list[list[int]],
) -> None:
    """Check that stored plan tables belong to a topology.

    They must hold the same region plans, and a triplet plan for each triple they use, over
    the cells of its first region.

    Parameters
    ----------
    tables : PlanTables
        As read from a topology folder.
    labels : (rows, cols) ndarray of int32
        The topology's regions, -1 outside free space.
    neighbours : list of list of int
        The adjacent regions of every region, sorted.

    Raises
    ------
    PlanError
        The tables do not match; the message says to extract the topology again.
    """
    plans = region_plans(neighbours)
    ok = tables.plans == plans and set(tables.moves) == plan_triples(plans)
    if ok:
        cells_of = region_cells(labels, len(neighbours))  # a map may have thousands of triples
        for (first, _, _), (cells, nxt) in tables.moves.items():
            if len(nxt) != len(cells) or not np.array_equal(cells, cells_of[first]):
                ok = False
                break
    if not ok:
        raise PlanError(
            "the plan tables do not match the topology's regions and graph; "
            "extract the topology again"
        )


def region_plans(neighbours: list[list[int]]) -> dict[tuple[int, int], list[int]]:
    """Plan every ordered pair of connected regions by hop count ([Thr98] section 3.2).

    The plans :func:`hop_plan` makes: the tables of extract-topology, ``plan`` and
    ``evaluate-loss`` all come from here.

    Parameters
    ----------
    neighbours : list of list of int
        The adjacent regions of every region, sorted.

    Returns
    -------
    dict of (int, int) to list of int
        The region sequence per (start, goal) pair, ``(a, a)`` included.
    """
    n = len(neighbours)
    plans: dict[tuple[int, int], list[int]] = {}
    for a in range(n):
        for b in range(n):
            p = hop_plan(neighbours, a, b)
            if p is not None:
                plans[(a, b)] = p
    return plans


def plan_triples(plans: dict[tuple[int, int], list[int]]) -> set[tuple[int, int, int]]:
    """Collect the distinct triples <T_i, T_i+1, T_i+2> (T_n+1 := T_n) the plans use.

    Parameters
    ----------
    plans : dict of (int, int) to list of int
        Region sequences, as :func:`region_plans` gives them.

    Returns
    -------
    set of (int, int, int)
        The triples ([Thr98] section 3.2).
    """
    triples: set[tuple[int, int, int]] = set()
    for p in plans.values():
        padded = [*p, p[-1]]
        triples.update((padded[i], padded[i + 1], padded[i + 2]) for i in range(len(p) - 1))
    return triples


def triplet_pointers(
    graph: Any,
    labels: NDArray[np.int32],
    free: NDArray[np.bool_],
    triple: tuple[int, int, int],
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Compute a triple's plan as steepest-descent pointers ([Thr98] section 3.2).

    Values come from Dijkstra over the three regions towards the third.

    Parameters
    ----------
    graph : scipy.sparse.csr_matrix, (rows * cols, rows * cols)
        The move graph of free space (:func:`~thrunmap.planning.grid.move_graph`), cells.
    labels : (rows, cols) ndarray of int32
        Region id per cell, -1 outside free space.
    free : (rows, cols) ndarray of bool
        Free cells.
    triple : (int, int, int)
        The regions <T_i, T_i+1, T_i+2>.

    Returns
    -------
    pointer : (rows * cols,) ndarray of int64
        The cell (row-major index) steepest descent moves to from every cell.
    step : (rows * cols,) ndarray of float64
        The length of that move, cells.
    """
    from scipy.sparse.csgraph import dijkstra

    from .grid import descent_pointers, restrict_graph

    passable = np.isin(labels, list(triple))
    values = dijkstra(
        restrict_graph(graph, passable.ravel()).T,
        directed=True,
        indices=np.flatnonzero(labels.ravel() == triple[2]),
        min_only=True,
    )
    values = np.where(passable.ravel(), values, np.inf).reshape(labels.shape)
    return descent_pointers(values, passable, free)
