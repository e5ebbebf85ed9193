"""The loss and efficiency experiment of [Thr98] section 4 (Tables 2 and 3; PAPER_NOTES 4).

For start/goal pairs of an evenly spaced grid of free cells, three lengths:

- the grid-shortest path (8-connected, no corner cutting), by Dijkstra from every start;
- the plan-constrained shortest path: the shortest path through the regions of the plan
  (the hop-count plan of the two regions, or with ``metric`` the metric planner's plan of the
  two cells) in the plan's order, by min-plus products over the region boundaries (tested
  against a Dijkstra on the layered graph: layer k the cells of the plan's k-th region, moves
  within a layer or on to the next), from all starts of a region at once;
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
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..io.topology import PlanTables
from .grid import SQRT2, move_graph
from .hierarchy import check_tables, plan_triples, region_plans, triplet_pointers
from .metric import LineGraph

__all__ = ["LossBin", "LossReport", "LossResult", "evaluate_loss", "sample_cells"]


@dataclass(frozen=True)
class LossBin:
    """The mean losses of the pairs whose shortest path is in [from_m, to_m) metres.

    Attributes
    ----------
    from_m, to_m : float
        The bin's bounds, metres of shortest path.
    experiments : int
        Pairs in the bin.
    topological_m, triplet_m : float
        Mean topological and triplet loss, metres.
    """

    from_m: float
    to_m: float
    experiments: int
    topological_m: float
    triplet_m: float


@dataclass(frozen=True)
class LossReport:
    """Every row of [Thr98] Tables 2 and 3 for one topology.

    Lengths are in metres unless named in cells; percentages are mean ratios to the shortest
    path, ``_of_means`` ones ratios of the means. Beside the tables: the loss by
    shortest-path length (Fig. 18-20) and the seconds each stage took.

    Attributes
    ----------
    grid_cells : int
        Free cells of the map.
    resolution : float
        Cell size, metres.
    spacing : float
        Distance between sampled starts and goals, cells.
    samples : int
        Sampled free cells (each a start and a goal).
    regions, triplets : int
        Regions of the topology, and distinct triples the region plans use.
    experiments : int
        Pairs counted: distinct cells, the goal reachable on the grid, and reached.
    not_reached : int
        Valid pairs whose driven path did not reach the goal (not in ``experiments``).
    shortest_path_m : float
        Mean grid-shortest length, metres.
    shortest_path_cells : float
        The same in cells.
    topological_path_regions : float
        Mean number of regions in the plan.
    path_with_topological_map_m : float
        Mean length the triplet and final-goal planners drive, metres.
    plan_constrained_path_m : float
        Mean shortest length through the plan's regions in order, metres.
    loss_topological_percent, loss_triplet_percent, loss_total_percent : float
        Mean ratio of the topological, triplet and total loss to the shortest length,
        percent.
    loss_topological_percent_of_means, loss_triplet_percent_of_means : float
        The mean losses as a ratio of the mean shortest length, percent.
    loss_free_fraction : float
        Fraction of the pairs with no loss at all (within 1e-6 cells).
    max_loss_m : float
        The largest total loss of a pair, metres.
    complexity_grid : float
        Free cells times the mean shortest length in cells ([Thr98] Table 3).
    complexity_topological : float
        Regions times the mean number of regions in a plan ([Thr98] Table 3); for metric
        plans plus the mean size of the query's search (docs/planning.md): the line graph's
        nodes and edges, the start and goal, and their joins to the nodes of their regions
        (0 for a start and goal in one region, which need no search).
    complexity_factor : float
        ``complexity_grid / complexity_topological`` (inf without regions).
    loss_by_length : list of LossBin
        Mean losses by shortest-path length, bins of ``bin_width`` metres (Fig. 18-20).
    seconds : dict of str to float
        Wall-clock seconds per stage.
    pairs : list of (int, int, float, float, float) or None
        With ``detail``: (start, goal, shortest, plan-constrained, driven) per pair, cells as
        row-major indices and lengths in cells; never serialised.
    pair_plans : list of tuple of int or None
        With ``detail``: the region plan of each pair of ``pairs``; never serialised.
    """

    grid_cells: int
    resolution: float
    spacing: float
    samples: int
    regions: int
    triplets: int
    experiments: int
    not_reached: int
    shortest_path_m: float
    shortest_path_cells: float
    topological_path_regions: float
    path_with_topological_map_m: float
    plan_constrained_path_m: float
    loss_topological_percent: float
    loss_triplet_percent: float
    loss_total_percent: float
    loss_topological_percent_of_means: float
    loss_triplet_percent_of_means: float
    loss_free_fraction: float
    max_loss_m: float
    complexity_grid: float
    complexity_topological: float
    complexity_factor: float
    loss_by_length: list[LossBin]
    seconds: dict[str, float]
    pairs: list[tuple[int, int, float, float, float]] | None = field(default=None, repr=False)
    pair_plans: list[tuple[int, ...]] | None = field(default=None, repr=False)

    def as_dict(self, *, seconds: bool = True) -> dict[str, Any]:
        """Return the report as a JSON object (``loss.json`` without ``seconds``, ``--json`` with).

        Parameters
        ----------
        seconds : bool
            Include the stage timings (they differ between runs).

        Returns
        -------
        dict of str to Any
            The fields but ``pairs`` and ``pair_plans``, ``loss_by_length`` as a list of
            objects.
        """
        skip = {"pairs", "pair_plans"} if seconds else {"pairs", "pair_plans", "seconds"}
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in skip}
        out["loss_by_length"] = [asdict(b) for b in self.loss_by_length]
        if seconds:
            out["seconds"] = dict(self.seconds)
        return out


def sample_cells(free: NDArray[np.bool_], spacing: float) -> NDArray[np.int64]:
    """Sample the free cells on a grid ``spacing`` cells apart ([Thr98] section 4).

    Rows and columns are at the rounded multiples of ``spacing``, so it need not be a whole
    number.

    Parameters
    ----------
    free : (rows, cols) ndarray of bool
        Free cells.
    spacing : float
        Distance between samples, cells.

    Returns
    -------
    (N,) ndarray of int64
        Row-major indices of the sampled free cells, ascending.
    """
    rows, cols = free.shape
    grid = np.zeros_like(free)
    r = np.unique(np.round(np.arange(0, rows, spacing)).astype(np.int64))
    c = np.unique(np.round(np.arange(0, cols, spacing)).astype(np.int64))
    grid[np.ix_(r[r < rows], c[c < cols])] = True
    return np.flatnonzero(free & grid)


@dataclass
class LossResult:
    """The running sums of the loss experiment, for one start region or merged.

    Lengths are in cells.

    Attributes
    ----------
    experiments, not_reached : int
        Pairs counted, and valid pairs whose driven path missed the goal.
    sum_shortest, sum_constrained, sum_driven : float
        Sums of the grid-shortest, plan-constrained and driven lengths, cells.
    sum_plan_regions : float
        Sum of the number of regions in each pair's plan.
    sum_search : float
        Sum of the size of each pair's metric search (nodes and edges it touches).
    sum_ratio_topo, sum_ratio_triplet : float
        Sums of the topological and triplet loss over the shortest length.
    loss_free : int
        Pairs with no loss.
    max_loss : float
        The largest total loss, cells.
    bins : dict of int to list of float
        Per shortest-length bin: [pairs, unused, topological loss sum, triplet loss sum].
    seconds : dict of str to float
        Seconds per stage.
    pairs : list of (int, int, float, float, float)
        (start, goal, shortest, plan-constrained, driven) per pair, when kept.
    pair_plans : list of tuple of int
        The region plan of each of ``pairs``, when kept.
    """

    experiments: int = 0
    not_reached: int = 0
    sum_shortest: float = 0.0
    sum_constrained: float = 0.0
    sum_driven: float = 0.0
    sum_plan_regions: float = 0.0
    sum_search: float = 0.0
    sum_ratio_topo: float = 0.0
    sum_ratio_triplet: float = 0.0
    loss_free: int = 0
    max_loss: float = 0.0
    bins: dict[int, list[float]] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)
    pairs: list[tuple[int, int, float, float, float]] = field(default_factory=list)
    pair_plans: list[tuple[int, ...]] = field(default_factory=list)

    def merge(self, other: LossResult) -> None:
        """Add the sums, bins and pairs of ``other`` to these, in place."""
        for name in (
            "experiments",
            "not_reached",
            "sum_shortest",
            "sum_constrained",
            "sum_driven",
            "sum_plan_regions",
            "sum_search",
            "sum_ratio_topo",
            "sum_ratio_triplet",
            "loss_free",
        ):
            setattr(self, name, getattr(self, name) + getattr(other, name))
        self.max_loss = max(self.max_loss, other.max_loss)
        for k, v in other.bins.items():
            acc = self.bins.setdefault(k, [0.0, 0.0, 0.0, 0.0])
            for i in range(4):
                acc[i] += v[i]
        self.pairs.extend(other.pairs)
        self.pair_plans.extend(other.pair_plans)


def _legs(
    nxt: NDArray[np.int64], step: NDArray[np.float64], inside: NDArray[np.bool_]
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Follow ``nxt`` while ``inside`` by pointer doubling: where each cell leaves, and how far."""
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
    metric: LineGraph | None = None,
    tables: PlanTables | None = None,
    progress: Callable[[float], None] | None = None,
) -> LossReport:
    """Compute every row of [Thr98] Tables 2 and 3 for a grid of sampled free cells.

    Parameters
    ----------
    labels : (rows, cols) ndarray of int32
        Region id per cell, -1 outside free space.
    neighbours : list of list of int
        The adjacent regions of every region, sorted.
    resolution : float
        Metres per cell.
    spacing : float
        Starts and goals are the free cells of a grid this many cells apart.
    bin_width : float
        Width (m) of the shortest-path length bins.
    detail : bool
        Keep every pair's lengths in ``LossReport.pairs``.
    reference : bool
        Plan-constrained lengths by the layered-graph Dijkstra (slow; for tests).
    jobs : int
        Processes for the per-region searches.
    metric : LineGraph, optional
        The line graph of ``labels`` (:class:`~thrunmap.planning.metric.LineGraph`): each
        pair's region plan is the metric planner's for its two cells; hop count without.
    tables : PlanTables, optional
        The topology's stored hop-count plan tables: the region plans and triplet plans are
        taken from them instead of computed; checked against the topology first. Not with
        ``metric``.
    progress : callable, optional
        Called with the fraction of the start samples done (0 to 1) as start regions finish.

    Returns
    -------
    LossReport
        The tables' rows, lengths in metres, for every ordered pair of distinct samples.

    Raises
    ------
    ValueError
        ``metric`` and ``tables`` were both given, or ``metric`` belongs to other labels.
    """
    from scipy.sparse.csgraph import dijkstra

    free = labels >= 0
    flat_labels = labels.ravel()
    samples = sample_cells(free, spacing)
    n_regions = len(neighbours)
    res = LossResult()
    t0 = time.perf_counter()
    graph = move_graph(free).tocsr()  # type: ignore[attr-defined]
    # 1. Grid-shortest lengths from the starts of one region at a time to all samples (so
    # that memory stays at one region's rows), in blocks spread over ``jobs`` processes
    # (scipy's Dijkstra holds the interpreter while it runs).

    # 2. Plans between regions, and the triplet tables.
    t0 = time.perf_counter()
    sample_region = flat_labels[samples]
    by_region = [np.flatnonzero(sample_region == r) for r in range(n_regions)]
    metric_dist: list[NDArray[np.float64]] | None = None
    if metric is not None:
        if tables is not None:
            raise ValueError("the plan tables hold hop-count plans; give them without metric")
        if metric.labels.shape != labels.shape or not np.array_equal(metric.labels, labels):
            raise ValueError("the line graph belongs to other region labels")
        # Every pair's plan, here in the parent (before any fork), for the triples they use;
        # the workers choose the same plans again, block by block.
        metric_dist = [metric.distances(r, samples[by_region[r]]) for r in range(n_regions)]
        plans: dict[tuple[int, int], list[int]] = {}
        used = _metric_plans(metric, metric_dist, by_region)
        triples = plan_triples({(k, k): list(p) for k, p in enumerate(used)})  # values only
        res.seconds["metric plans"] = time.perf_counter() - t0
        t0 = time.perf_counter()
    elif tables is not None:
        check_tables(tables, labels, neighbours)
        plans = tables.plans
        triples = plan_triples(plans)
    else:
        plans = region_plans(neighbours)
        triples = plan_triples(plans)
    entry: dict[tuple[int, int, int], tuple[NDArray[np.int64], NDArray[np.float64]]] = {}
    for triple in sorted(triples):
        if tables is not None:
            nxt, step = _pointers_from_table(tables.moves[triple], len(flat_labels), labels.shape)
        else:
            nxt, step = triplet_pointers(graph, labels, free, triple)
        entry[triple] = _legs(nxt, step, flat_labels == triple[0])
    res.seconds["triplet tables"] = time.perf_counter() - t0

    # 3. Per region pair: constrained and driven lengths for all its start/goal samples.
    t0 = time.perf_counter()
    # Distances inside each region from its samples (the final-goal planner), over the
    # region's own cells (``local`` numbers the cells of each region from 0). The move graph
    # is symmetric (unit weights), so distances to the samples are distances from them too.
    blocks = _Blocks(graph, flat_labels)
    local = np.full(len(flat_labels), -1, dtype=np.int64)
    inside_dist: dict[int, NDArray[np.float64]] = {}
    for r in range(n_regions):
        cells_r = blocks.region(r)
        local[cells_r] = np.arange(len(cells_r))
        if len(by_region[r]):
            inside_dist[r] = np.atleast_2d(
                dijkstra(blocks.block(r, r), directed=True, indices=local[samples[by_region[r]]])
            )
    chains = _Chains(blocks, inside_dist, local, neighbours)
    ctx = _Context(
        graph,
        samples,
        by_region,
        plans,
        entry,
        inside_dist,
        local,
        flat_labels,
        blocks,
        chains,
        resolution,
        bin_width,
        detail,
        reference,
        metric,
        metric_dist,
    )
    global _CTX
    _CTX = ctx
    if jobs > 1:
        import multiprocessing

        # Each start region is independent: the workers inherit the tables by fork. On any
        # exception here (an error, SIGINT, SIGTERM) the workers are stopped at once rather
        # than waited for.
        pool = multiprocessing.get_context("fork").Pool(jobs, initializer=_worker_signals)
        try:
            parts = _tracked(pool.imap(_region_pairs, range(n_regions)), by_region, progress)
        except BaseException:
            pool.terminate()
            raise
        finally:
            pool.close()
            pool.join()
    else:
        parts = _tracked(map(_region_pairs, range(n_regions)), by_region, progress)
    _CTX = None
    for part in parts:  # merged in region order, so the sums do not depend on ``jobs``
        res.merge(part)
    # Wall-clock of stage 3, split by the workers' share of their time in each part.
    wall = time.perf_counter() - t0
    busy = sum(p.seconds.get("total", 0.0) for p in parts) or 1.0
    grid = sum(p.seconds["grid search"] for p in parts) / busy * wall
    cons = sum(p.seconds["constrained search"] for p in parts) / busy * wall
    res.seconds.update({"grid search": grid, "constrained search": cons})
    res.seconds["pairs"] = wall - grid - cons
    return _report(
        res,
        free,
        resolution,
        n_regions,
        len(triples),
        samples,
        spacing,
        bin_width,
        res.pairs if detail else None,
        res.pair_plans if detail else None,
        metric is not None,
    )


def _worker_signals() -> None:
    """Leave SIGINT to the parent, which stops the workers and cleans up.

    A worker interrupted on its own would print its traceback.
    """
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _tracked(
    parts: Iterator[LossResult],
    by_region: list[NDArray[np.int64]],
    progress: Callable[[float], None] | None,
) -> list[LossResult]:
    """Collect the start regions' results in order, reporting the share of starts done."""
    total = max(sum(len(b) for b in by_region), 1)
    done = 0
    out = []
    for r, part in enumerate(parts):
        out.append(part)
        done += len(by_region[r])
        if progress is not None:
            progress(done / total)
    return out


def _metric_plans(
    metric: LineGraph, dist: list[NDArray[np.float64]], by_region: list[NDArray[np.int64]]
) -> list[tuple[int, ...]]:
    """Return the distinct metric plans of all sample pairs, sorted."""
    used: set[tuple[int, ...]] = set()
    for a in range(len(by_region)):
        if not len(by_region[a]):
            continue
        for b in range(len(by_region)):
            if not len(by_region[b]):
                continue
            if a == b:
                used.add((a,))
                continue
            choice = metric.choose(a, b, dist[a], dist[b])
            cands = metric.candidates(a, b)
            used.update(cands[k].plan for k in np.unique(choice[choice >= 0]).tolist())
    return sorted(used)


def _pointers_from_table(
    moves: tuple[NDArray[np.int64], NDArray[np.int64]], size: int, shape: tuple[int, int]
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Return a stored triplet plan as :func:`triplet_pointers` does, on its first region."""
    cells, nxt_cells = moves
    cols = shape[1]
    nxt = np.arange(size, dtype=np.int64)
    nxt[cells] = nxt_cells
    diagonal = (nxt_cells // cols != cells // cols) & (nxt_cells % cols != cells % cols)
    step = np.zeros(size)
    step[cells] = np.where(nxt_cells == cells, 0.0, np.where(diagonal, SQRT2, 1.0))
    return nxt, step


@dataclass
class _Context:
    """What :func:`_region_pairs` needs, shared with forked workers."""

    graph: Any
    samples: NDArray[np.int64]
    by_region: list[NDArray[np.int64]]
    plans: dict[tuple[int, int], list[int]]
    entry: dict[tuple[int, int, int], tuple[NDArray[np.int64], NDArray[np.float64]]]
    inside_dist: dict[int, NDArray[np.float64]]
    local: NDArray[np.int64]
    flat_labels: NDArray[np.int32]
    blocks: Any
    chains: Any
    resolution: float
    bin_width: float
    detail: bool
    reference: bool
    metric: LineGraph | None
    metric_dist: list[NDArray[np.float64]] | None


_CTX: _Context | None = None


def _region_pairs(a: int) -> LossResult:
    """Measure every pair whose start is in region ``a``, from the module's context."""
    ctx = _CTX
    assert ctx is not None
    graph, samples, by_region, plans = ctx.graph, ctx.samples, ctx.by_region, ctx.plans
    metric, metric_dist = ctx.metric, ctx.metric_dist
    n_regions = len(by_region)
    res = LossResult()
    res.seconds = {"grid search": 0.0, "constrained search": 0.0}
    t_all = time.perf_counter()
    starts = by_region[a]
    if not len(starts):
        return res
    t = time.perf_counter()
    shortest_a = np.concatenate(
        [
            _search((graph, samples[starts[k : k + 256]], samples))
            for k in range(0, len(starts), 256)
        ]
    )
    res.seconds["grid search"] = time.perf_counter() - t
    for b in range(n_regions):
        goals = by_region[b]
        if not len(goals):
            continue
        if metric is None:
            plan = plans.get((a, b))
            if plan is not None:
                _measure(ctx, res, plan, starts, goals, shortest_a, None, 0.0)
            continue
        if a == b:  # the metric plan of two cells of one region: [a], no search
            _measure(ctx, res, [a], starts, goals, shortest_a, None, 0.0)
            continue
        # The metric plan depends on the cells: group the pairs by their region sequence.
        assert metric_dist is not None
        choice = metric.choose(a, b, metric_dist[a], metric_dist[b])
        cands = metric.candidates(a, b)
        groups: dict[tuple[int, ...], NDArray[np.bool_]] = {}
        for k in np.unique(choice).tolist():
            key = cands[k].plan if k >= 0 else ()
            mask = choice == k
            groups[key] = groups[key] | mask if key in groups else mask
        # The query's search: the line graph, the start and goal, and their joins to it.
        search = float(
            metric.n_nodes + 2 + metric.n_edges + metric_dist[a].shape[1] + metric_dist[b].shape[1]
        )
        for key in sorted(groups):
            if key:
                _measure(ctx, res, list(key), starts, goals, shortest_a, groups[key], search)
            else:  # no path of the line graph: valid pairs do not reach their goal
                d_all = shortest_a[:, goals]
                valid = np.isfinite(d_all) & (d_all > 0) & groups[key]
                res.not_reached += int(np.count_nonzero(valid))
    res.seconds["total"] = time.perf_counter() - t_all
    return res


def _measure(
    ctx: _Context,
    res: LossResult,
    plan: list[int],
    starts: NDArray[np.int64],
    goals: NDArray[np.int64],
    shortest_a: NDArray[np.float64],
    keep: NDArray[np.bool_] | None,
    search: float,
) -> None:
    """Add the pairs of a start/goal block that follow ``plan`` to ``res``.

    ``starts`` and ``goals`` index the samples; ``keep`` (starts x goals) selects the pairs
    that follow the plan, all of them when None. ``search`` is the size of each pair's
    topological search (0 for stored plans).
    """
    samples, entry, inside_dist = ctx.samples, ctx.entry, ctx.inside_dist
    local, flat_labels, blocks, chains = ctx.local, ctx.flat_labels, ctx.blocks, ctx.chains
    resolution, bin_width, detail, reference = (
        ctx.resolution,
        ctx.bin_width,
        ctx.detail,
        ctx.reference,
    )
    n_regions = len(ctx.by_region)
    b = plan[-1]
    rows = cols = np.zeros(0, dtype=np.int64)
    if keep is None:
        s_cells, g_cells = samples[starts], samples[goals]
        d_all = shortest_a[:, goals]
    else:
        # Only the rows and columns with a pair of this plan (the lengths are per pair).
        rows, cols = np.flatnonzero(keep.any(axis=1)), np.flatnonzero(keep.any(axis=0))
        s_cells, g_cells = samples[starts[rows]], samples[goals[cols]]
        d_all = shortest_a[rows][:, goals[cols]]
    # Plan-constrained shortest: the layered graph of the plan's regions.
    tc = time.perf_counter()
    if reference:
        constrained = _constrained(blocks, plan, s_cells, g_cells)
    else:
        constrained = chains.lengths(plan, g_cells)
        if keep is not None:
            constrained = constrained[rows]
    res.seconds["constrained search"] += time.perf_counter() - tc
    # Driven: the triplet legs, then the final-goal plan inside b.
    pos = s_cells.copy()
    driven = np.zeros(len(s_cells))
    stage = np.zeros(len(s_cells), dtype=np.int64)
    where = np.full(n_regions, -1, dtype=np.int64)  # region -> its place in the plan
    where[plan] = np.arange(len(plan))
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
            nk = where[flat_labels[new]]
            stuck[np.flatnonzero(sel)[(nk <= k)]] = True
            pos[sel] = new
            stage[sel] = np.where(nk > k, nk, stage[sel])
    final = inside_dist[b][:, local[pos]].T  # (starts, goals): entry -> goal in b
    if keep is not None:
        final = final[:, cols]
    h_all = driven[:, None] + final
    h_all[stuck] = np.inf
    # A pair counts when it is two cells and the goal is reachable on the grid; it
    # reaches its goal when the driven length is finite. (One pass per test; most
    # blocks have every pair valid, and then nothing is copied.)
    valid = np.isfinite(d_all) & (d_all > 0)
    if keep is not None:
        valid &= keep[np.ix_(rows, cols)]
    reached = np.isfinite(h_all)
    res.not_reached += int(np.count_nonzero(valid & ~reached))
    ok = valid & reached
    n_ok = int(np.count_nonzero(ok))
    if n_ok == 0:
        return
    if n_ok == ok.size:
        d, c, h = d_all.ravel(), constrained.ravel(), h_all.ravel()
    else:
        d, c, h = d_all[ok], constrained[ok], h_all[ok]
    # Every length is m + n sqrt(2) cells for whole m, n (straight and diagonal moves), and
    # two different such lengths under 10^5 cells differ by more than 3e-6 (sqrt(2) is
    # badly approximable: |q sqrt(2) - p| > 1 / (3 q)). Lengths that two searches summed in
    # a different order agree on within 1e-7 are therefore the same length, and are made
    # equal, so that a topology without loss measures exactly 0.
    c = np.where(np.abs(c - d) <= 1e-7, d, c)
    h = np.where(np.abs(h - c) <= 1e-7, c, h)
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
        res.pair_plans.extend([tuple(plan)] * n_ok)
    topo = c - d
    trip = h - c
    inv = 1.0 / d
    total = topo + trip
    res.experiments += n_ok
    res.sum_shortest += float(d.sum())
    res.sum_constrained += float(c.sum())
    res.sum_driven += float(h.sum())
    res.sum_plan_regions += len(plan) * n_ok
    res.sum_search += search * n_ok
    res.sum_ratio_topo += float(np.dot(topo, inv))
    res.sum_ratio_triplet += float(np.dot(trip, inv))
    res.loss_free += int(np.count_nonzero(total <= 1e-6))
    res.max_loss = max(res.max_loss, float(total.max()))
    bins = (d * (resolution / bin_width)).astype(np.int64)  # d > 0: floor
    size = int(bins.max()) + 1
    counts = np.bincount(bins, minlength=size)
    topo_sum = np.bincount(bins, weights=topo, minlength=size)
    trip_sum = np.bincount(bins, weights=trip, minlength=size)
    for k in np.flatnonzero(counts):
        acc = res.bins.setdefault(int(k), [0.0, 0.0, 0.0, 0.0])
        acc[0] += float(counts[k])
        acc[2] += float(topo_sum[k])
        acc[3] += float(trip_sum[k])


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
        """Return the cells of region ``r``, row-major indices."""
        if r not in self.cells:
            self.cells[r] = np.flatnonzero(self.labels == r)
        return self.cells[r]

    def block(self, a: int, b: int) -> Any:
        """Return the moves from the cells of ``a`` to those of ``b``, a sparse matrix."""
        if (a, b) not in self.blocks:
            self.blocks[(a, b)] = self.graph[self.region(a)][:, self.region(b)]
        return self.blocks[(a, b)]


def _minplus(x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return the (a x m) by (m x b) min-plus product."""
    out = np.full((x.shape[0], y.shape[1]), np.inf)
    for k in range(x.shape[1]):
        np.minimum(out, x[:, k : k + 1] + y[k : k + 1, :], out=out)
    return out


class _Chains:
    """Plan-constrained shortest lengths by the region boundaries.

    A path through the plan's regions crosses from each region to the next by one move, so
    the lengths are min-plus products of small matrices: inside a region, from the cells it
    was entered by to the cells it is left from (Dijkstra inside the region), and the
    crossing moves themselves. Chains with the same start region and plan prefix are
    computed once.
    """

    def __init__(
        self,
        blocks: _Blocks,
        inside_dist: dict[int, NDArray[np.float64]],
        local: NDArray[np.int64],
        neighbours: list[list[int]],
    ) -> None:
        self.blocks, self.inside, self.local = blocks, inside_dist, local
        self.neighbours = neighbours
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
            dist = dijkstra(self.blocks.block(r, r), directed=True, indices=self.local[order])
            self.land_dist[r] = ({c: i for i, c in enumerate(order)}, np.atleast_2d(dist))
        return self.land_dist[r]

    def lengths(self, plan: list[int], goals: NDArray[np.int64]) -> NDArray[np.float64]:
        """Return plan-constrained lengths (start samples of ``plan[0]`` x ``goals``), cells."""
        a = plan[0]
        if len(plan) == 1:
            return self.inside[a][:, self.local[goals]]
        for k in range(len(plan) - 1):
            self.crossing(plan[k], plan[k + 1])
        key = tuple(plan)
        u = self._landed(key)
        index, dist = self.from_landings(plan[-1])
        _, lands, _ = self.crossing(plan[-2], plan[-1])
        rows = [index[int(c)] for c in lands]
        return _minplus(u, dist[rows][:, self.local[goals]])

    def _landed(self, plan: tuple[int, ...]) -> NDArray[np.float64]:
        """Costs from the start samples of plan[0] to the landing cells of the last crossing."""
        if plan in self.prefix:
            return self.prefix[plan]
        exits, _, cost = self.crossing(plan[-2], plan[-1])
        if len(plan) == 2:
            before = self.inside[plan[0]][:, self.local[exits]]
        else:
            u = self._landed(plan[:-1])
            index, dist = self.from_landings(plan[-2])
            _, prev_lands, _ = self.crossing(plan[-3], plan[-2])
            rows = [index[int(c)] for c in prev_lands]
            before = _minplus(u, dist[rows][:, self.local[exits]])
        self.prefix[plan] = _minplus(before, cost)
        return self.prefix[plan]


def _constrained(
    blocks_of: _Blocks,
    plan: list[int],
    starts: NDArray[np.int64],
    goals: NDArray[np.int64],
) -> NDArray[np.float64]:
    """Return shortest lengths (starts x goals) through the plan's regions, by a layered graph."""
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
    pairs: list[tuple[int, int, float, float, float]] | None,
    pair_plans: list[tuple[int, ...]] | None,
    metric: bool,
) -> LossReport:
    """Turn the sums of ``res`` into the report's means and ratios."""
    n = max(res.experiments, 1)
    mean_d = res.sum_shortest / n
    mean_c = res.sum_constrained / n
    mean_h = res.sum_driven / n
    plan_regions = res.sum_plan_regions / n
    grid_complexity = int(free.sum()) * mean_d
    topo_complexity = regions * plan_regions
    if metric:  # the line-graph search of each query (docs/planning.md)
        topo_complexity += res.sum_search / n
    return LossReport(
        grid_cells=int(free.sum()),
        resolution=resolution,
        spacing=spacing,
        samples=len(samples),
        regions=regions,
        triplets=triplets,
        experiments=res.experiments,
        not_reached=res.not_reached,
        shortest_path_m=mean_d * resolution,
        shortest_path_cells=mean_d,
        topological_path_regions=plan_regions,
        path_with_topological_map_m=mean_h * resolution,
        plan_constrained_path_m=mean_c * resolution,
        loss_topological_percent=100.0 * res.sum_ratio_topo / n,
        loss_triplet_percent=100.0 * res.sum_ratio_triplet / n,
        loss_total_percent=100.0 * (res.sum_ratio_topo + res.sum_ratio_triplet) / n,
        loss_topological_percent_of_means=100.0 * (mean_c - mean_d) / mean_d if mean_d else 0.0,
        loss_triplet_percent_of_means=100.0 * (mean_h - mean_c) / mean_d if mean_d else 0.0,
        loss_free_fraction=res.loss_free / n,
        max_loss_m=res.max_loss * resolution,
        complexity_grid=grid_complexity,
        complexity_topological=topo_complexity,
        complexity_factor=grid_complexity / topo_complexity if topo_complexity else math.inf,
        loss_by_length=[
            LossBin(
                from_m=k * bin_width,
                to_m=(k + 1) * bin_width,
                experiments=int(v[0]),
                topological_m=v[2] / v[0] * resolution,
                triplet_m=v[3] / v[0] * resolution,
            )
            for k, v in sorted(res.bins.items())
        ],
        seconds=res.seconds,
        pairs=pairs,
        pair_plans=pair_plans,
    )
