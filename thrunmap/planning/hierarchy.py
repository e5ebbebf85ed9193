"""The hierarchical planner of [Thr98] section 3.2, for one query.

The topological plan (hop count over the region graph), the triplet plans that drive the
robot through it, and the final-goal plan inside the last region; beside it the grid-optimal
path.

For the plan T_1 .. T_n and each triple <T_i, T_i+1, T_i+2> (T_n+1 := T_n), a plan over the
cells of T_i, T_i+1 and T_i+2 leads to the cost-nearest cell of T_i+2; the robot follows it
(steepest descent) while in T_i and hands over to the next triple when it enters T_i+1. In
T_n a plan to the goal, moving only through T_n, takes it home. Ties go to the smallest
region id (plans) and the smallest row-major cell index (moves), as PAPER_NOTES 3.2 fixes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from itertools import pairwise
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ThrunmapError
from ..io.topology import LinkRecord, NodeRecord, PlanTables
from .grid import MOVES, ValueIteration, shortest_costs

__all__ = [
    "HierarchicalPlan",
    "PlanError",
    "PlanSummary",
    "build_tables",
    "check_tables",
    "edge_costs",
    "hop_plan",
    "metric_plan",
    "path_length",
    "plan_query",
    "plan_triples",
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

    From the smaller-numbered of the two regions, each step goes to the neighbour one hop
    nearer the other with the smallest id; the plan the other way is the same sequence
    reversed (plans are symmetric, as [Thr98]'s are).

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


def metric_plan(
    neighbours: list[list[int]],
    costs: dict[tuple[int, int], float],
    start: int,
    goal: int,
) -> list[int] | None:
    """Find the region sequence of least total metric edge cost.

    Ties go to the smaller total hop count, then to the smallest next region; plans are
    symmetric like :func:`hop_plan`'s. Dijkstra is written out: the graphs have tens of
    nodes, and the tie-breaking must be exact.

    Parameters
    ----------
    neighbours : list of list of int
        The adjacent regions of every region, sorted.
    costs : dict of (int, int) to float
        Edge cost per ordered pair of adjacent regions, metres, symmetric
        (:func:`edge_costs`).
    start, goal : int
        Region ids.

    Returns
    -------
    list of int or None
        The regions ``start`` .. ``goal``; None when the goal is not connected.
    """
    if start > goal:
        back = metric_plan(neighbours, costs, goal, start)
        return None if back is None else back[::-1]
    import heapq

    best: dict[int, tuple[float, int]] = {goal: (0.0, 0)}
    heap = [(0.0, 0, goal)]
    while heap:
        cost, hops, node = heapq.heappop(heap)
        if (cost, hops) > best[node]:
            continue
        for m in neighbours[node]:
            cand = (cost + costs[(m, node)], hops + 1)
            if m not in best or cand < best[m]:
                best[m] = cand
                heapq.heappush(heap, (cand[0], cand[1], m))
    if start not in best:
        return None
    path = [start]
    while path[-1] != goal:
        here = path[-1]
        cost_here, hops_here = best[here]
        path.append(
            min(
                m
                for m in neighbours[here]
                if m in best
                and abs(best[m][0] + costs[(here, m)] - cost_here) < 1e-9
                and best[m][1] == hops_here - 1
            )
        )
    return path


def edge_costs(
    nodes: Sequence[NodeRecord], links: Sequence[LinkRecord]
) -> dict[tuple[int, int], float]:
    """Metric edge costs of a topology.

    Parameters
    ----------
    nodes : sequence of NodeRecord
        The regions, with their centroids (m).
    links : sequence of LinkRecord
        The critical lines, with their critical points (m).

    Returns
    -------
    dict of (int, int) to float
        For both directions of every edge: from one region's centroid to the critical point
        of the line between them and on to the other's centroid (m), the cheapest line where
        there are several.
    """
    centroid = {int(n["id"]): n["centroid"] for n in nodes}
    out: dict[tuple[int, int], float] = {}
    for link in links:
        a, b = int(link["source"]), int(link["target"])
        px, py = link["critical_point"]
        cost = math.dist(centroid[a], (px, py)) + math.dist((px, py), centroid[b])
        for key in ((a, b), (b, a)):
            out[key] = min(out.get(key, math.inf), cost)
    return out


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
    costs: dict[tuple[int, int], float] | None = None,
    tables: PlanTables | None = None,
) -> HierarchicalPlan:
    """Plan one query hierarchically, and the grid-optimal path beside it ([Thr98] section 3.2).

    With ``costs`` the region sequence minimises metric edge costs instead of hops. With
    ``tables`` (made with the same costs) the region plan and the triplet legs are looked
    up; only the final-goal plan is computed.

    Parameters
    ----------
    labels : (rows, cols) ndarray of int32
        Region id per cell, -1 outside free space.
    neighbours : list of list of int
        The adjacent regions of every region, sorted.
    start, goal : (int, int)
        Cells (row, col), both free.
    costs : dict of (int, int) to float, optional
        Metric edge costs, metres (:func:`edge_costs`); hop count without.
    tables : PlanTables, optional
        Precomputed plans (:func:`build_tables`).

    Returns
    -------
    HierarchicalPlan
        The region sequence, the driven path and the optimal path, cells (row, col).

    Raises
    ------
    PlanError
        The goal is not connected to the start, or a plan gets stuck.
    """
    free = labels >= 0
    a, b = int(labels[start]), int(labels[goal])
    if tables is not None:
        regions = tables.plans.get((a, b))
    elif costs is None:
        regions = hop_plan(neighbours, a, b)
    else:
        regions = metric_plan(neighbours, costs, a, b)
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


def build_tables(
    labels: NDArray[np.int32],
    neighbours: list[list[int]],
    costs: dict[tuple[int, int], float] | None = None,
) -> PlanTables:
    """All region plans and their triplet plans, for look-ups ([Thr98] section 3.2).

    Parameters
    ----------
    labels : (rows, cols) ndarray of int32
        Region id per cell, -1 outside free space.
    neighbours : list of list of int
        The adjacent regions of every region, sorted.
    costs : dict of (int, int) to float, optional
        Metric edge costs (:func:`edge_costs`); hop count without.

    Returns
    -------
    PlanTables
        The plan of every ordered pair of connected regions, and for every triple those
        plans use, the next cell (row-major index) from each cell of its first region.
    """
    from .grid import move_graph

    plans = region_plans(neighbours, costs)
    free = labels >= 0
    graph = move_graph(free).tocsr()  # type: ignore[attr-defined]
    flat = labels.ravel()
    moves: dict[tuple[int, int, int], tuple[NDArray[np.int64], NDArray[np.int64]]] = {}
    for triple in sorted(plan_triples(plans)):
        pointer, _ = triplet_pointers(graph, labels, free, triple)
        cells = np.flatnonzero(flat == triple[0])
        moves[triple] = (cells, pointer[cells])
    return PlanTables(plans, moves)


def check_tables(
    tables: PlanTables,
    labels: NDArray[np.int32],
    neighbours: list[list[int]],
    costs: dict[tuple[int, int], float] | None = None,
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
    costs : dict of (int, int) to float, optional
        The metric edge costs the tables were made with; hop count without.

    Raises
    ------
    PlanError
        The tables do not match; the message says to extract the topology again.
    """
    plans = region_plans(neighbours, costs)
    flat = labels.ravel()
    ok = tables.plans == plans and set(tables.moves) == plan_triples(plans)
    if ok:
        for (first, _, _), (cells, nxt) in tables.moves.items():
            if len(nxt) != len(cells) or not np.array_equal(cells, np.flatnonzero(flat == first)):
                ok = False
                break
    if not ok:
        raise PlanError(
            "the plan tables do not match the topology's regions and graph; "
            "extract the topology again"
        )


def region_plans(
    neighbours: list[list[int]], costs: dict[tuple[int, int], float] | None = None
) -> dict[tuple[int, int], list[int]]:
    """Plan every ordered pair of connected regions ([Thr98] section 3.2).

    Parameters
    ----------
    neighbours : list of list of int
        The adjacent regions of every region, sorted.
    costs : dict of (int, int) to float, optional
        Metric edge costs, metres (:func:`edge_costs`); hop count without.

    Returns
    -------
    dict of (int, int) to list of int
        The region sequence per (start, goal) pair, ``(a, a)`` included.
    """
    n = len(neighbours)
    plans: dict[tuple[int, int], list[int]] = {}
    for a in range(n):
        for b in range(n):
            p = (
                hop_plan(neighbours, a, b)
                if costs is None
                else metric_plan(neighbours, costs, a, b)
            )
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
