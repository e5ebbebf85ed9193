"""The loss and efficiency experiment of [Thr98] section 4 (Tables 2 and 3; PAPER_NOTES 4).

For start/goal pairs of an evenly spaced grid of free cells, three lengths:

- the grid-shortest path (8-connected, no corner cutting), by Dijkstra from every start;
- the plan-constrained shortest path: the shortest path through the regions of the
  hop-count plan in the plan's order, by Dijkstra on a layered graph (layer k: the cells of
  the plan's k-th region; moves within a layer or on to the next), from all starts of a
  region at once;
- the length the triplet and final-goal planners drive (:mod:`thrunmap.hierarchy`): per
  triple, the next cell of every cell by steepest descent (ties to the smallest row-major
  index), the leg to the entry into the next region by pointer doubling, then the
  distance inside the goal's region from the entry cell to the goal.

The topological loss is the second minus the first, the triplet loss the third minus the
second. Pairs whose driven path does not reach the goal are counted, never dropped silently.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .hierarchy import hop_plan, metric_plan
from .planning import descent_pointers, move_graph, restrict_graph

__all__ = ["LossResult", "evaluate_loss", "sample_cells"]


def sample_cells(free: NDArray[np.bool_], spacing: float) -> NDArray[np.int64]:
    """Row-major indices of the free cells on a grid ``spacing`` cells apart (rows and
    columns at the rounded multiples of ``spacing``, so it need not be a whole number)."""
    rows, cols = free.shape
    grid = np.zeros_like(free)
    r = np.unique(np.round(np.arange(0, rows, spacing)).astype(np.int64))
    c = np.unique(np.round(np.arange(0, cols, spacing)).astype(np.int64))
    grid[np.ix_(r[r < rows], c[c < cols])] = True
    return np.flatnonzero(free & grid)


@dataclass
class LossResult:
    experiments: int = 0
    not_reached: int = 0
    sum_shortest: float = 0.0
    sum_constrained: float = 0.0
    sum_driven: float = 0.0
    sum_plan_regions: float = 0.0
    sum_ratio_topo: float = 0.0
    sum_ratio_triplet: float = 0.0
    loss_free: int = 0
    max_loss: float = 0.0
    bins: dict[int, list[float]] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)
    pairs: list[tuple[int, int, float, float, float]] = field(default_factory=list)


def _legs(
    nxt: NDArray[np.int64], step: NDArray[np.float64], inside: NDArray[np.bool_]
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Following ``nxt`` from every cell while it is ``inside``: where it leaves (or gets
    stuck) and the length driven, by pointer doubling."""
    pos = np.where(inside, nxt, np.arange(len(nxt)))
    length = np.where(inside, step, 0.0)
    for _ in range(64):
        more = inside[pos]
        if not more.any():
            break
        length = length + np.where(more, length[pos], 0.0)
        pos = np.where(more, pos[pos], pos)
    return pos, length


def evaluate_loss(
    labels: NDArray[np.int32],
    neighbours: list[list[int]],
    resolution: float,
    *,
    spacing: float = 1.0,
    bin_width: float = 2.0,
    detail: bool = False,
    reference: bool = False,
    jobs: int = 1,
    costs: dict[tuple[int, int], float] | None = None,
) -> dict[str, Any]:
    """Every row of Tables 2 and 3 for the pairs of a ``spacing``-cell grid of free cells."""
    from scipy.sparse.csgraph import dijkstra

    free = labels >= 0
    rows, cols = free.shape
    flat_labels = labels.ravel()
    samples = sample_cells(free, spacing)
    n_regions = len(neighbours)
    res = LossResult()
    t0 = time.perf_counter()
    graph = move_graph(free).tocsr()  # type: ignore[attr-defined]
    # 1. Grid-shortest lengths between all samples (cells), in blocks of starts spread over
    # ``jobs`` processes (scipy's Dijkstra holds the interpreter while it runs).
    shortest = np.empty((len(samples), len(samples)))
    chunks = [samples[a : a + 256] for a in range(0, len(samples), 256)]
    if jobs > 1 and len(chunks) > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(jobs) as pool:
            parts = list(pool.map(_search, [(graph, s, samples) for s in chunks]))
    else:
        parts = [_search((graph, s, samples)) for s in chunks]
    for a, part in zip(range(0, len(samples), 256), parts, strict=True):
        shortest[a : a + len(part)] = part
    res.seconds["grid search"] = time.perf_counter() - t0

    # 2. Plans between regions, and the triplet tables.
    t0 = time.perf_counter()

    def region_plan(s: int, g: int) -> list[int] | None:
        if costs is None:
            return hop_plan(neighbours, s, g)
        return metric_plan(neighbours, costs, s, g)

    plans = {(s, g): region_plan(s, g) for s in range(n_regions) for g in range(n_regions)}
    triples: set[tuple[int, int, int]] = set()
    for plan in plans.values():
        if plan and len(plan) > 1:
            padded = [*plan, plan[-1]]
            triples.update((padded[i], padded[i + 1], padded[i + 2]) for i in range(len(plan) - 1))
    entry: dict[tuple[int, int, int], tuple[NDArray[np.int64], NDArray[np.float64]]] = {}
    for here, nxt_region, then in sorted(triples):
        passable = np.isin(labels, [here, nxt_region, then])
        goal_idx = np.flatnonzero(labels == then)
        sub = restrict_graph(graph, passable.ravel())
        values = dijkstra(sub.T, directed=True, indices=goal_idx, min_only=True)
        values = np.where(passable.ravel(), values, np.inf).reshape(rows, cols)
        nxt, step = descent_pointers(values, passable, free)
        entry[(here, nxt_region, then)] = _legs(nxt, step, flat_labels == here)
    res.seconds["triplet tables"] = time.perf_counter() - t0

    # 3. Per region pair: constrained and driven lengths for all its start/goal samples.
    t0 = time.perf_counter()
    sample_region = flat_labels[samples]
    by_region = [np.flatnonzero(sample_region == r) for r in range(n_regions)]
    # Distances inside each region from its goal samples (the final-goal planner).
    inside_dist: dict[int, NDArray[np.float64]] = {}
    region_graph: dict[int, Any] = {}
    for r in range(n_regions):
        region_graph[r] = restrict_graph(graph, flat_labels == r)
        if len(by_region[r]):
            inside_dist[r] = dijkstra(
                region_graph[r].T, directed=True, indices=samples[by_region[r]]
            )
    # The move graph is symmetric (unit weights), so distances to the samples are distances
    # from them too.
    inside_full = inside_dist
    constrained_time = 0.0
    blocks = _Blocks(graph, flat_labels)
    chains = _Chains(blocks, region_graph, inside_full, samples, by_region, neighbours)
    for a in range(n_regions):
        starts = by_region[a]
        if not len(starts):
            continue
        for b in range(n_regions):
            goals = by_region[b]
            plan = plans[(a, b)]
            if not len(goals) or plan is None:
                continue
            s_cells, g_cells = samples[starts], samples[goals]
            # Plan-constrained shortest: the layered graph of the plan's regions.
            tc = time.perf_counter()
            if reference:
                constrained = _constrained(blocks, plan, s_cells, g_cells)
            else:
                constrained = chains.lengths(plan, g_cells)
            constrained_time += time.perf_counter() - tc
            # Driven: the triplet legs, then the final-goal plan inside b.
            pos = s_cells.copy()
            driven = np.zeros(len(s_cells))
            stage = np.zeros(len(s_cells), dtype=np.int64)
            where = {region: k for k, region in enumerate(plan)}
            padded = [*plan, plan[-1]]
            stuck = np.zeros(len(s_cells), dtype=bool)
            for _ in range(len(plan) + 1):
                todo = (stage < len(plan) - 1) & ~stuck
                if not todo.any():
                    break
                for k in np.unique(stage[todo]):
                    sel = todo & (stage == k)
                    leave, length = entry[(padded[k], padded[k + 1], padded[k + 2])]
                    new = leave[pos[sel]]
                    driven[sel] += length[pos[sel]]
                    moved = flat_labels[new]
                    nk = np.array([where.get(int(m), -1) for m in moved])
                    stuck[np.flatnonzero(sel)[(nk <= k)]] = True
                    pos[sel] = new
                    stage[sel] = np.where(nk > k, nk, stage[sel])
            final = inside_dist[b][:, pos].T  # (starts, goals): entry cell -> goal in b
            driven_all = driven[:, None] + final
            driven_all[stuck] = np.inf
            best = shortest[starts[:, None], goals[None, :]]
            same = starts[:, None] == goals[None, :]
            ok = np.isfinite(driven_all) & ~same & np.isfinite(best) & (best > 0)
            res.not_reached += int((~np.isfinite(driven_all) & ~same & np.isfinite(best)).sum())
            if not ok.any():
                continue
            d, c, h = best[ok], constrained[ok], driven_all[ok]
            if detail:
                si, gi = np.nonzero(ok)
                res.pairs.extend(
                    zip(
                        s_cells[si].tolist(),
                        g_cells[gi].tolist(),
                        d.tolist(),
                        c.tolist(),
                        h.tolist(),
                        strict=True,
                    )
                )
            res.experiments += int(ok.sum())
            res.sum_shortest += float(d.sum())
            res.sum_constrained += float(c.sum())
            res.sum_driven += float(h.sum())
            res.sum_plan_regions += len(plan) * int(ok.sum())
            res.sum_ratio_topo += float(((c - d) / d).sum())
            res.sum_ratio_triplet += float(((h - c) / d).sum())
            res.loss_free += int((h - d <= 1e-6).sum())
            res.max_loss = max(res.max_loss, float((h - d).max()))
            bins = np.floor(d * resolution / bin_width).astype(np.int64)
            size = int(bins.max()) + 1
            counts = np.bincount(bins, minlength=size)
            topo_sum = np.bincount(bins, weights=c - d, minlength=size)
            trip_sum = np.bincount(bins, weights=h - c, minlength=size)
            for k in np.flatnonzero(counts):
                acc = res.bins.setdefault(int(k), [0.0, 0.0, 0.0, 0.0])
                acc[0] += float(counts[k])
                acc[2] += float(topo_sum[k])
                acc[3] += float(trip_sum[k])
    res.seconds["pairs"] = time.perf_counter() - t0 - constrained_time
    res.seconds["constrained search"] = constrained_time
    report = _report(res, free, resolution, n_regions, len(triples), samples, spacing, bin_width)
    if detail:
        report["pairs"] = res.pairs
    return report


def _search(args: tuple[Any, NDArray[np.int64], NDArray[np.int64]]) -> NDArray[np.float64]:
    """Dijkstra from some starts, kept at the sample cells."""
    from scipy.sparse.csgraph import dijkstra

    graph, starts, samples = args
    return np.asarray(dijkstra(graph, directed=True, indices=starts)[:, samples])


class _Blocks:
    """The move graph cut into region-to-region blocks, cut once and kept."""

    def __init__(self, graph: Any, flat_labels: NDArray[np.int32]) -> None:
        self.graph, self.labels = graph, flat_labels
        self.cells: dict[int, NDArray[np.int64]] = {}
        self.blocks: dict[tuple[int, int], Any] = {}

    def region(self, r: int) -> NDArray[np.int64]:
        if r not in self.cells:
            self.cells[r] = np.flatnonzero(self.labels == r)
        return self.cells[r]

    def block(self, a: int, b: int) -> Any:
        if (a, b) not in self.blocks:
            self.blocks[(a, b)] = self.graph[self.region(a)][:, self.region(b)]
        return self.blocks[(a, b)]


def _minplus(x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
    """(a x m) min-plus (m x b)."""
    out = np.full((x.shape[0], y.shape[1]), np.inf)
    for k in range(x.shape[1]):
        np.minimum(out, x[:, k : k + 1] + y[k : k + 1, :], out=out)
    return out


class _Chains:
    """Plan-constrained shortest lengths by the region boundaries: a path through the plan's
    regions crosses from each region to the next by one move, so the lengths are min-plus
    products of small matrices: inside a region, from the cells it was entered by to the
    cells it is left from (Dijkstra inside the region), and the crossing moves themselves.
    Chains with the same start region and plan prefix are computed once."""

    def __init__(
        self,
        blocks: _Blocks,
        region_graph: dict[int, Any],
        inside_dist: dict[int, NDArray[np.float64]],
        samples: NDArray[np.int64],
        by_region: list[NDArray[np.int64]],
        neighbours: list[list[int]],
    ) -> None:
        self.blocks, self.region_graph, self.inside = blocks, region_graph, inside_dist
        self.neighbours = neighbours
        self.samples, self.by_region = samples, by_region
        self.cross: dict[tuple[int, int], tuple[NDArray[np.int64], NDArray[np.int64], Any]] = {}
        self.land_dist: dict[int, tuple[dict[int, int], NDArray[np.float64]]] = {}
        self.prefix: dict[tuple[int, ...], NDArray[np.float64]] = {}

    def crossing(self, r: int, q: int) -> tuple[NDArray[np.int64], NDArray[np.int64], Any]:
        """Exit cells of r towards q, landing cells in q, and the move costs between them."""
        if (r, q) not in self.cross:
            block = self.blocks.block(r, q).tocoo()
            exits = np.unique(block.row)
            lands = np.unique(block.col)
            cost = np.full((len(exits), len(lands)), np.inf)
            cost[np.searchsorted(exits, block.row), np.searchsorted(lands, block.col)] = block.data
            self.cross[(r, q)] = (
                self.blocks.region(r)[exits],
                self.blocks.region(q)[lands],
                cost,
            )
        return self.cross[(r, q)]

    def from_landings(self, r: int) -> tuple[dict[int, int], NDArray[np.float64]]:
        """Distances inside r from every cell of r that a move from a neighbour lands on."""
        if r not in self.land_dist:
            from scipy.sparse.csgraph import dijkstra

            cells: set[int] = set()
            for p in self.neighbours[r]:
                cells.update(self.crossing(p, r)[1].tolist())
            order = sorted(cells)
            dist = dijkstra(self.region_graph[r], directed=True, indices=order)
            self.land_dist[r] = ({c: i for i, c in enumerate(order)}, np.atleast_2d(dist))
        return self.land_dist[r]

    def lengths(self, plan: list[int], goals: NDArray[np.int64]) -> NDArray[np.float64]:
        a = plan[0]
        if len(plan) == 1:
            return self.inside[a][:, goals]
        for k in range(len(plan) - 1):
            self.crossing(plan[k], plan[k + 1])
        key = tuple(plan)
        u = self._landed(key)
        index, dist = self.from_landings(plan[-1])
        _, lands, _ = self.crossing(plan[-2], plan[-1])
        rows = [index[int(c)] for c in lands]
        return _minplus(u, dist[rows][:, goals])

    def _landed(self, plan: tuple[int, ...]) -> NDArray[np.float64]:
        """Costs from the start samples of plan[0] to the landing cells of the last crossing."""
        if plan in self.prefix:
            return self.prefix[plan]
        exits, _, cost = self.crossing(plan[-2], plan[-1])
        if len(plan) == 2:
            before = self.inside[plan[0]][:, exits]
        else:
            u = self._landed(plan[:-1])
            index, dist = self.from_landings(plan[-2])
            _, prev_lands, _ = self.crossing(plan[-3], plan[-2])
            rows = [index[int(c)] for c in prev_lands]
            before = _minplus(u, dist[rows][:, exits])
        self.prefix[plan] = _minplus(before, cost)
        return self.prefix[plan]


def _constrained(
    blocks_of: _Blocks,
    plan: list[int],
    starts: NDArray[np.int64],
    goals: NDArray[np.int64],
) -> NDArray[np.float64]:
    """Shortest lengths (starts x goals) through the plan's regions in order: Dijkstra on a
    layered graph whose layer k holds the cells of plan[k]."""
    from scipy.sparse import bmat, csr_matrix
    from scipy.sparse.csgraph import dijkstra

    cells = [blocks_of.region(r) for r in plan]
    n = len(plan)
    blocks: list[list[Any]] = [[None] * n for _ in range(n)]
    for k in range(n):
        blocks[k][k] = blocks_of.block(plan[k], plan[k])
        if k + 1 < n:
            blocks[k][k + 1] = blocks_of.block(plan[k], plan[k + 1])
    layered = csr_matrix(bmat(blocks, format="csr"))
    offset = np.cumsum([0] + [len(c) for c in cells])
    first = {int(c): i for i, c in enumerate(cells[0])}
    last = {int(c): i for i, c in enumerate(cells[-1])}
    src = np.array([first[int(s)] for s in starts])
    dst = np.array([offset[-2] + last[int(g)] for g in goals])
    dist = dijkstra(layered, directed=True, indices=src)
    return np.asarray(dist[:, dst], dtype=np.float64)


def _report(
    res: LossResult,
    free: NDArray[np.bool_],
    resolution: float,
    regions: int,
    triplets: int,
    samples: NDArray[np.int64],
    spacing: float,
    bin_width: float,
) -> dict[str, Any]:
    n = max(res.experiments, 1)
    mean_d = res.sum_shortest / n
    mean_c = res.sum_constrained / n
    mean_h = res.sum_driven / n
    plan_regions = res.sum_plan_regions / n
    grid_complexity = int(free.sum()) * mean_d
    topo_complexity = regions * plan_regions
    return {
        "grid_cells": int(free.sum()),
        "resolution": resolution,
        "spacing": spacing,
        "samples": len(samples),
        "regions": regions,
        "triplets": triplets,
        "experiments": res.experiments,
        "not_reached": res.not_reached,
        "shortest_path_m": mean_d * resolution,
        "shortest_path_cells": mean_d,
        "topological_path_regions": plan_regions,
        "path_with_topological_map_m": mean_h * resolution,
        "plan_constrained_path_m": mean_c * resolution,
        "loss_topological_percent": 100.0 * res.sum_ratio_topo / n,
        "loss_triplet_percent": 100.0 * res.sum_ratio_triplet / n,
        "loss_total_percent": 100.0 * (res.sum_ratio_topo + res.sum_ratio_triplet) / n,
        "loss_topological_percent_of_means": 100.0 * (mean_c - mean_d) / mean_d if mean_d else 0.0,
        "loss_triplet_percent_of_means": 100.0 * (mean_h - mean_c) / mean_d if mean_d else 0.0,
        "loss_free_fraction": res.loss_free / n,
        "max_loss_m": res.max_loss * resolution,
        "complexity_grid": grid_complexity,
        "complexity_topological": topo_complexity,
        "complexity_factor": grid_complexity / topo_complexity if topo_complexity else math.inf,
        "loss_by_length": [
            {
                "from_m": k * bin_width,
                "to_m": (k + 1) * bin_width,
                "experiments": int(v[0]),
                "topological_m": v[2] / v[0] * resolution,
                "triplet_m": v[3] / v[0] * resolution,
            }
            for k, v in sorted(res.bins.items())
        ],
        "seconds": res.seconds,
    }
