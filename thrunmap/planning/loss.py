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
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..io.topology import PlanTables
from .boundaries import Chains, Geometry, RegionBlocks, layered_lengths
from .grid import SQRT2, move_graph
from .hierarchy import check_tables, plan_triples, region_plans, triplet_pointers
from .metric import LineGraph

__all__ = [
    "LossBin",
    "LossReport",
    "LossResult",
    "PreparedBlocks",
    "block_pairs",
    "block_size",
    "evaluate_loss",
    "prepare_blocks",
    "sample_cells",
]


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
    cells: NDArray[np.int64],
    target: NDArray[np.int64],
    step: NDArray[np.float64],
    region: int,
    flat_labels: NDArray[np.int32],
    local: NDArray[np.int64],
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Follow a triple's next cells while they stay in its first region, by pointer doubling.

    ``cells`` are the region's cells (in ``local`` order), ``target`` and ``step`` each one's
    next cell and the move's length. Returns, per cell, the first cell outside the region the
    chain reaches (a cell inside it where the chain stops there) and the length to it.
    """
    at = target.copy()
    length = step.copy()
    for _ in range(64):
        more = flat_labels[at] == region
        if not more.any():
            break
        ahead = local[at[more]]
        length[more] = length[more] + length[ahead]
        at[more] = at[ahead]
    return at, length


# Pairs per block of starts: a block's length matrices are starts x samples float64, about 16 MB
# each at this size, so that memory does not grow with the pair count.
PAIR_BLOCK = 1 << 21
MAX_BLOCK = 256


def block_size(samples: int) -> int:
    """Return how many starts one task measures: bounded pairs, so bounded memory.

    Depends on the sample count only (never on the processes or the scheduler), so that the
    sums are added in the same groups and order however the blocks are run.
    """
    return max(1, min(MAX_BLOCK, PAIR_BLOCK // max(samples, 1)))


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
    engine: str = "auto",
    scheduler: str | None = None,
) -> LossReport:
    """Compute every row of [Thr98] Tables 2 and 3 for a grid of sampled free cells.

    The pairs are measured in blocks of starts of one region (:func:`block_size`), each block
    reduced to its sums and histogram before the next, so that memory does not grow with the
    number of pairs. Blocks run in this process, in ``jobs`` forked processes, or as tasks on
    a Dask cluster (``scheduler``); their sums are merged in block order, so the report is the
    same to the bit in every case.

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
        Processes for the blocks (the workers of a local Dask cluster, ``scheduler="local"``).
    metric : LineGraph, optional
        The line graph of ``labels`` (:class:`~thrunmap.planning.metric.LineGraph`): each
        pair's region plan is the metric planner's for its two cells; hop count without.
    tables : PlanTables, optional
        The topology's stored hop-count plan tables: the region plans and triplet plans are
        taken from them instead of computed; checked against the topology first. Not with
        ``metric``.
    progress : callable, optional
        Called with the fraction of the start samples done (0 to 1) as blocks finish.
    engine : {"auto", "kernel", "scipy"}
        The grid-shortest search (:mod:`thrunmap.planning.gridsearch`); the same lengths.
    scheduler : str, optional
        Run the blocks on Dask (:mod:`thrunmap.planning.distributed`): a scheduler's address
        (``tcp://host:8786``), ``"local"`` for a LocalCluster of ``jobs`` worker threads or
        ``"local-processes"`` for one of worker processes.

    Returns
    -------
    LossReport
        The tables' rows, lengths in metres, for every ordered pair of distinct samples.

    Raises
    ------
    ValueError
        ``metric`` and ``tables`` were both given, or ``metric`` belongs to other labels.
    """
    res = LossResult()
    prepared = prepare_blocks(
        labels,
        neighbours,
        resolution,
        spacing=spacing,
        bin_width=bin_width,
        detail=detail,
        reference=reference,
        metric=metric,
        tables=tables,
        engine=engine,
    )
    res.seconds.update(prepared.seconds)
    ctx, tasks, samples = prepared.ctx, prepared.tasks, prepared.ctx.samples
    t0 = time.perf_counter()
    parts = _run(ctx, tasks, jobs, scheduler, progress, len(samples))
    for part in parts:  # merged in block order, so the sums do not depend on how they ran
        res.merge(part)
    # Wall-clock of the blocks, split by the workers' share of their time in each part.
    wall = time.perf_counter() - t0
    busy = sum(p.seconds.get("total", 0.0) for p in parts) or 1.0
    grid = sum(p.seconds["grid search"] for p in parts) / busy * wall
    cons = sum(p.seconds["constrained search"] for p in parts) / busy * wall
    res.seconds.update({"grid search": grid, "constrained search": cons})
    res.seconds["pairs"] = wall - grid - cons
    return _report(
        res,
        labels >= 0,
        resolution,
        len(neighbours),
        prepared.triplets,
        samples,
        spacing,
        bin_width,
        res.pairs if detail else None,
        res.pair_plans if detail else None,
        metric is not None,
    )


@dataclass
class PreparedBlocks:
    """The loss experiment before its blocks run (:func:`prepare_blocks`).

    Attributes
    ----------
    ctx : _Context
        The tables every block reads.
    tasks : list of (int, int, int)
        The blocks, in merge order: start region, first and one-past-last of its samples.
    triplets : int
        Distinct triples the plans use.
    seconds : dict of str to float
        Seconds the preparation took, by stage.
    """

    ctx: Any
    tasks: list[tuple[int, int, int]]
    triplets: int
    seconds: dict[str, float]


def prepare_blocks(
    labels: NDArray[np.int32],
    neighbours: list[list[int]],
    resolution: float,
    *,
    spacing: float = 1.0,
    bin_width: float = 2.0,
    detail: bool = False,
    reference: bool = False,
    metric: LineGraph | None = None,
    tables: PlanTables | None = None,
    engine: str = "auto",
) -> PreparedBlocks:
    """Build the tables of the loss experiment and cut its starts into blocks.

    The parameters are :func:`evaluate_loss`'s. Each block is then measured by
    :func:`block_pairs`, anywhere; a sample of blocks times a large experiment.

    Returns
    -------
    PreparedBlocks
        The tables and the blocks.

    Raises
    ------
    ValueError
        ``metric`` and ``tables`` were both given, or ``metric`` belongs to other labels.
    """
    from .gridsearch import GridSearch

    free = labels >= 0
    flat_labels = labels.ravel()
    samples = sample_cells(free, spacing)
    n_regions = len(neighbours)
    seconds: dict[str, float] = {}
    t0 = time.perf_counter()
    graph = move_graph(free).tocsr()  # type: ignore[attr-defined]

    # 1. Plans between regions, and the triplet tables.
    sample_region = flat_labels[samples]
    by_region = [np.flatnonzero(sample_region == r) for r in range(n_regions)]
    size = block_size(len(samples))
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
        used = _metric_plans(metric, metric_dist, by_region, size)
        triples = plan_triples({(k, k): list(p) for k, p in enumerate(used)})  # values only
        seconds["metric plans"] = time.perf_counter() - t0
        t0 = time.perf_counter()
    elif tables is not None:
        check_tables(tables, labels, neighbours)
        plans = tables.plans
        triples = plan_triples(plans)
    else:
        plans = region_plans(neighbours)
        triples = plan_triples(plans)
    blocks = RegionBlocks(graph, labels, n_regions)
    local = np.full(len(flat_labels), -1, dtype=np.int64)
    for r in range(n_regions):
        cells_r = blocks.region(r)
        local[cells_r] = np.arange(len(cells_r))
    # Each triple's legs, over the cells of its first region only (a triple's table of every
    # cell of the map would grow with regions x cells).
    entry: dict[tuple[int, int, int], tuple[NDArray[np.int64], NDArray[np.float64]]] = {}
    for triple in sorted(triples):
        cells_t = blocks.region(triple[0])
        if tables is not None:
            target, step = _pointers_from_table(tables.moves[triple], cells_t, labels.shape)
        else:
            nxt, step_all = triplet_pointers(graph, labels, free, triple)
            target, step = nxt[cells_t], step_all[cells_t]
        entry[triple] = _legs(cells_t, target, step, triple[0], flat_labels, local)
    seconds["triplet tables"] = time.perf_counter() - t0

    # 2. The blocks: per start region, its samples in runs of ``size``; for each, the grid
    # search, then per goal region the constrained and driven lengths.
    t0 = time.perf_counter()
    # Searches inside each region (the final-goal planner, the legs of the constrained paths).
    inside = [GridSearch(free, engine, within=labels == r) for r in range(n_regions)]
    geometry = Geometry(blocks, inside, local, neighbours)
    ctx = _Context(
        GridSearch(free, engine),
        samples,
        by_region,
        plans,
        entry,
        local,
        flat_labels,
        blocks,
        geometry,
        resolution,
        bin_width,
        detail,
        reference,
        metric,
        metric_dist,
    )
    tasks = [
        (r, k, min(k + size, len(by_region[r])))
        for r in range(n_regions)
        for k in range(0, len(by_region[r]), size)
    ]
    seconds["region tables"] = time.perf_counter() - t0
    return PreparedBlocks(ctx, tasks, len(triples), seconds)


def _run(
    ctx: _Context,
    tasks: list[tuple[int, int, int]],
    jobs: int,
    scheduler: str | None,
    progress: Callable[[float], None] | None,
    n_samples: int,
) -> list[LossResult]:
    """Measure every block, in order: here, in forked processes, or on Dask."""
    done = 0
    total = max(n_samples, 1)

    def tick(task: tuple[int, int, int]) -> None:
        nonlocal done
        done += task[2] - task[1]
        if progress is not None:
            progress(done / total)

    if scheduler is not None:
        from .distributed import run_blocks

        return run_blocks(ctx, tasks, scheduler, jobs, tick)
    if jobs <= 1 or len(tasks) <= 1:
        out = []
        for task in tasks:
            out.append(block_pairs(ctx, task))
            tick(task)
        return out
    import multiprocessing

    global _CTX
    _CTX = ctx
    # Each block is independent: the workers inherit the tables by fork. On any exception
    # here (an error, SIGINT, SIGTERM) the workers are stopped at once rather than waited for.
    pool = multiprocessing.get_context("fork").Pool(jobs, initializer=_worker_signals)
    try:
        out = []
        for task, part in zip(tasks, pool.imap(_forked_block, tasks), strict=True):
            out.append(part)
            tick(task)
        return out
    except BaseException:
        pool.terminate()
        raise
    finally:
        _CTX = None
        pool.close()
        pool.join()


def _worker_signals() -> None:
    """Leave SIGINT to the parent, which stops the workers and cleans up.

    A worker interrupted on its own would print its traceback.
    """
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _metric_plans(
    metric: LineGraph,
    dist: list[NDArray[np.float64]],
    by_region: list[NDArray[np.int64]],
    size: int,
) -> list[tuple[int, ...]]:
    """Return the distinct metric plans of all sample pairs, sorted (``size`` starts at a time)."""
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
            cands = metric.candidates(a, b)
            for k in range(0, len(by_region[a]), size):
                choice = metric.choose(a, b, dist[a][k : k + size], dist[b])
                used.update(cands[c].plan for c in np.unique(choice[choice >= 0]).tolist())
    return sorted(used)


def _pointers_from_table(
    moves: tuple[NDArray[np.int64], NDArray[np.int64]],
    cells: NDArray[np.int64],
    shape: tuple[int, int],
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Return a stored triplet plan's next cell and step length for each of ``cells``.

    The table holds the cells of the triple's first region, sorted, as ``cells`` are.
    """
    nxt_cells = moves[1]  # over ``cells``, as check_tables has made sure
    cols = shape[1]
    diagonal = (nxt_cells // cols != cells // cols) & (nxt_cells % cols != cells % cols)
    step = np.where(nxt_cells == cells, 0.0, np.where(diagonal, SQRT2, 1.0))
    return np.asarray(nxt_cells, dtype=np.int64), step


@dataclass
class _Context:
    """What :func:`block_pairs` needs: read-only, shared with forked or Dask workers."""

    grid: Any
    samples: NDArray[np.int64]
    by_region: list[NDArray[np.int64]]
    plans: dict[tuple[int, int], list[int]]
    entry: dict[tuple[int, int, int], tuple[NDArray[np.int64], NDArray[np.float64]]]
    local: NDArray[np.int64]
    flat_labels: NDArray[np.int32]
    blocks: Any
    geometry: Any
    resolution: float
    bin_width: float
    detail: bool
    reference: bool
    metric: LineGraph | None
    metric_dist: list[NDArray[np.float64]] | None


_CTX: _Context | None = None


def _forked_block(task: tuple[int, int, int]) -> LossResult:
    """Measure one block from the context the forked worker inherited."""
    assert _CTX is not None
    return block_pairs(_CTX, task)


@dataclass
class _Block:
    """One block of starts of a region: their sample indices, and the chains from them."""

    starts: NDArray[np.int64]
    chains: Chains


def block_pairs(ctx: _Context, task: tuple[int, int, int]) -> LossResult:
    """Measure every pair whose start is one of a block of starts, reduced to sums.

    Parameters
    ----------
    ctx : _Context
        The experiment's tables (:func:`evaluate_loss`).
    task : (int, int, int)
        The start region, and the first and one-past-last of its samples in the block.

    Returns
    -------
    LossResult
        The block's sums, bins and (with ``detail``) pairs.
    """
    a, lo, hi = task
    samples, by_region, plans = ctx.samples, ctx.by_region, ctx.plans
    metric, metric_dist = ctx.metric, ctx.metric_dist
    res = LossResult()
    res.seconds = {"grid search": 0.0, "constrained search": 0.0}
    t_all = time.perf_counter()
    starts = by_region[a][lo:hi]
    t = time.perf_counter()
    shortest = ctx.grid.lengths(samples[starts], samples)
    res.seconds["grid search"] = time.perf_counter() - t
    # Distances inside a from the block's starts (the final-goal planner when the goal is in
    # a, and the first leg of every plan-constrained path).
    inside = ctx.geometry.inside[a].lengths(samples[starts], ctx.blocks.region(a))
    blk = _Block(starts, Chains(ctx.geometry, inside, ctx.local))
    for b in range(len(by_region)):
        goals = by_region[b]
        if not len(goals):
            continue
        if metric is None:
            plan = plans.get((a, b))
            if plan is not None:
                _measure(ctx, blk, res, plan, goals, shortest, None, 0.0)
            continue
        if a == b:  # the metric plan of two cells of one region: [a], no search
            _measure(ctx, blk, res, [a], goals, shortest, None, 0.0)
            continue
        # The metric plan depends on the cells: group the pairs by their region sequence.
        assert metric_dist is not None
        choice = metric.choose(a, b, metric_dist[a][lo:hi], metric_dist[b])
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
                _measure(ctx, blk, res, list(key), goals, shortest, groups[key], search)
            else:  # no path of the line graph: valid pairs do not reach their goal
                d_all = shortest[:, goals]
                valid = np.isfinite(d_all) & (d_all > 0) & groups[key]
                res.not_reached += int(np.count_nonzero(valid))
    res.seconds["total"] = time.perf_counter() - t_all
    return res


def _measure(
    ctx: _Context,
    blk: _Block,
    res: LossResult,
    plan: list[int],
    goals: NDArray[np.int64],
    shortest: NDArray[np.float64],
    keep: NDArray[np.bool_] | None,
    search: float,
) -> None:
    """Add the pairs of a block's starts and some goals that follow ``plan`` to ``res``.

    ``goals`` index the samples; ``shortest`` (block starts x samples) holds the grid
    lengths; ``keep`` (block starts x goals) selects the pairs that follow the plan, all of
    them when None. ``search`` is the size of each pair's topological search (0 for stored
    plans).
    """
    samples, entry = ctx.samples, ctx.entry
    local, flat_labels, geometry = ctx.local, ctx.flat_labels, ctx.geometry
    resolution, bin_width, detail, reference = (
        ctx.resolution,
        ctx.bin_width,
        ctx.detail,
        ctx.reference,
    )
    n_regions = len(ctx.by_region)
    b = plan[-1]
    if keep is None:
        rows = np.arange(len(blk.starts))
        cols = np.arange(len(goals))
        d_all = shortest[:, goals]
    else:
        # Only the rows and columns with a pair of this plan (the lengths are per pair).
        rows, cols = np.flatnonzero(keep.any(axis=1)), np.flatnonzero(keep.any(axis=0))
        d_all = shortest[rows][:, goals[cols]]
    s_cells, g_cells = samples[blk.starts[rows]], samples[goals[cols]]
    # Plan-constrained shortest: the layered graph of the plan's regions.
    tc = time.perf_counter()
    if reference:
        constrained = layered_lengths(ctx.blocks, plan, s_cells, g_cells)
    else:
        constrained = blk.chains.lengths(plan, g_cells)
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
            at = local[pos[sel]]  # pos is in plan[k], the triple's first region
            new = leave[at]
            driven[sel] += length[at]
            nk = where[flat_labels[new]]
            stuck[np.flatnonzero(sel)[(nk <= k)]] = True
            pos[sel] = new
            stage[sel] = np.where(nk > k, nk, stage[sel])
    # The final-goal plan: from where the robot entered b (or its start, when it is in b) to
    # the goal, inside b.
    final = np.full((len(s_cells), len(g_cells)), np.inf)
    there = ~stuck
    if len(plan) == 1:
        final[there] = blk.chains.inside[rows[there]][:, local[g_cells]]
    elif there.any():
        cells, inverse = np.unique(pos[there], return_inverse=True)
        final[there] = geometry.inside_from(b, cells)[inverse][:, local[g_cells]]
    h_all = driven[:, None] + final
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
    # Not np.dot: BLAS sums in an order that depends on its threads (a Dask worker has one),
    # numpy's pairwise sum does not.
    res.sum_ratio_topo += float((topo * inv).sum())
    res.sum_ratio_triplet += float((trip * inv).sum())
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
