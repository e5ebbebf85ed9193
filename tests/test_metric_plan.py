"""The metric topological planner (thrunmap.planning.metric) and the hop plans' tie rule.

On synthetic label grids whose answers are known by construction: a ring corridor three cells
wide, cut into regions by straight critical lines across it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest

from thrunmap.geometry import GridSpec
from thrunmap.io.topology import (
    TopologyStatistics,
    node_link_data,
    read_plan_tables,
    read_topology,
    write_topology,
)
from thrunmap.pipeline.plan import plan_files
from thrunmap.planning.grid import shortest_costs
from thrunmap.planning.hierarchy import (
    build_tables,
    hop_plan,
    path_length,
    plan_query,
    plan_triples,
    region_plans,
)
from thrunmap.planning.loss import evaluate_loss
from thrunmap.planning.metric import Line, LineGraph, lines_from_topology, loop_erased

H, W, BAND = 14, 40, 3
RESOLUTION = 0.1


def _ring_position(r: int, c: int) -> int:
    """Position along the ring corridor, clockwise from the top-left corner (cells)."""
    if r < BAND:
        return c
    if c >= W - BAND:
        return W + r
    if r >= H - BAND:
        return W + H + (W - c)
    return 2 * W + H + (H - r)


def _ring_labels(bounds: list[int], ids: list[int]) -> np.ndarray:
    """The ring corridor, region ``ids[k]`` from position ``bounds[k]`` on."""
    labels = np.full((H, W), -1, dtype=np.int32)
    for r in range(H):
        for c in range(W):
            if r < BAND or r >= H - BAND or c < BAND or c >= W - BAND:
                k = int(np.searchsorted(bounds, _ring_position(r, c), side="right")) - 1
                labels[r, c] = ids[k]
    return labels


# Six regions round the ring, clockwise 0, 5, 4, 3, 2, 1: 5 and 4 are short (along the top),
# 1 and 2 long (round the other three sides). A start in 0 and a goal in 3 are three hops
# apart either way; the hop plan takes 1 (the smaller id), the long way.
RING = _ring_labels([0, 12, 18, 24, 34, 70, 100], [0, 5, 4, 3, 2, 1, 0])
RING_LINES: list[Line] = [
    ((0, 5), ((0, 12), (2, 12))),
    ((4, 5), ((0, 18), (2, 18))),
    ((3, 4), ((0, 24), (2, 24))),
    ((2, 3), ((0, 34), (2, 34))),
    ((1, 2), ((11, 24), (13, 24))),
    ((0, 1), ((9, 0), (9, 2))),
]
RING_NEIGHBOURS = [[1, 5], [0, 2], [1, 3], [2, 4], [3, 5], [0, 4]]
START, GOAL = (1, 8), (1, 28)  # in regions 0 and 3, 20 cells apart along the top


def test_ring_construction() -> None:
    assert RING[START] == 0 and RING[GOAL] == 3
    assert int(RING.max()) == 5 and (RING >= 0).sum() == 2 * BAND * (H + W) - 4 * BAND * BAND
    for (a, b), ((r0, c0), (r1, c1)) in RING_LINES:
        assert {int(RING[r0, c0]), int(RING[r1, c1])} <= {a, b}


# ---- hop plans: one tie rule, the same in plan and evaluate-loss -------------------------


def test_hop_plans_on_a_ring_follow_the_documented_rule() -> None:
    # Planned from the smaller id, each step to the smallest id one hop nearer; the plan the
    # other way is the reverse (docs/topology.md, docs/planning.md).
    assert hop_plan(RING_NEIGHBOURS, 0, 3) == [0, 1, 2, 3]
    assert hop_plan(RING_NEIGHBOURS, 3, 0) == [3, 2, 1, 0]
    assert hop_plan(RING_NEIGHBOURS, 1, 4) == [1, 0, 5, 4]
    assert hop_plan(RING_NEIGHBOURS, 4, 1) == [4, 5, 0, 1]  # not [4, 3, 2, 1]
    plans = region_plans(RING_NEIGHBOURS)
    assert len(plans) == 36
    for a in range(6):
        for b in range(6):
            assert plans[(b, a)] == plans[(a, b)][::-1]
            assert plans[(a, b)] == hop_plan(RING_NEIGHBOURS, a, b)


@dataclass(frozen=True)
class _Line:
    regions: tuple[int, int]
    critical_point: tuple[float, float]
    ends: tuple[tuple[float, float], tuple[float, float]]
    width: float


def _write_ring(folder: Path) -> GridSpec:
    """Write the ring as a topology folder, its lines' ends in metres."""
    spec = GridSpec(RESOLUTION, -1.0, 2.0, H, W)
    lines = []
    for regions, (e0, e1) in RING_LINES:
        ends = spec.points_from_cells(np.array([e0, e1]))
        mid = ends.mean(axis=0)
        lines.append(
            _Line(
                regions,
                (float(mid[0]), float(mid[1])),
                ((float(ends[0, 0]), float(ends[0, 1])), (float(ends[1, 0]), float(ends[1, 1]))),
                float(np.hypot(*(ends[1] - ends[0]))),
            )
        )
    tables = build_tables(RING, RING_NEIGHBOURS)
    stats = TopologyStatistics(6, 6, 1, 1, len(plan_triples(tables.plans)), 6, 3.0)
    doc = node_link_data(RING, spec, lines, statistics=stats, source="ring", options={})
    folder.mkdir()
    write_topology(folder, doc, RING, tables)
    return spec


def _xy(spec: GridSpec, cell: int) -> tuple[float, float]:
    return spec.point_from_cell(*divmod(cell, W))


@pytest.mark.parametrize("metric", [False, True])
def test_plan_and_evaluate_loss_use_the_same_plans(tmp_path: Path, metric: bool) -> None:
    spec = _write_ring(tmp_path / "ring")
    topo = read_topology(tmp_path / "ring")
    assert lines_from_topology(topo) == RING_LINES  # metres back to the same end cells
    graph = LineGraph(topo.labels, lines_from_topology(topo)) if metric else None
    tables = None if metric else read_plan_tables(tmp_path / "ring")
    report = evaluate_loss(
        topo.labels,
        topo.neighbours,
        RESOLUTION,
        spacing=3,
        detail=True,
        metric=graph,
        tables=tables,
    )
    assert report.pairs is not None and report.pair_plans is not None
    rng = np.random.default_rng(1)
    for k in rng.choice(len(report.pairs), size=12, replace=False):
        s, g, _, _, h = report.pairs[k]
        res = plan_files(tmp_path / "ring", _xy(spec, s), _xy(spec, g), metric=metric)
        assert res.looked_up is not metric
        assert tuple(res.summary.regions) == report.pair_plans[k]
        assert res.summary.hierarchical_length == pytest.approx(h * RESOLUTION, abs=1e-9)
    if not metric:  # the hop plans are the stored ones, whatever the cells
        for (s, g, *_), plan in zip(report.pairs, report.pair_plans, strict=True):
            assert list(plan) == hop_plan(RING_NEIGHBOURS, int(RING.flat[s]), int(RING.flat[g]))


def test_plan_command_with_metric(tmp_path: Path) -> None:
    from click.testing import CliRunner

    from thrunmap_cli.main import main

    spec = _write_ring(tmp_path / "ring")
    points = [f"{x},{y}" for x, y in (spec.point_from_cell(*START), spec.point_from_cell(*GOAL))]
    args = ["plan", str(tmp_path / "ring"), "--from", points[0], "--to", points[1], "--json"]
    hop = CliRunner().invoke(main, args)
    metric = CliRunner().invoke(main, [*args, "--metric"])
    assert hop.exit_code == 0 and metric.exit_code == 0, (hop.output, metric.output)
    hop_out, metric_out = json.loads(hop.output), json.loads(metric.output)
    assert hop_out["regions"] == [0, 1, 2, 3] and hop_out["looked_up"] is True
    assert metric_out["regions"] == [0, 5, 4, 3] and metric_out["metric"] is True
    assert metric_out["hierarchical_length"] == pytest.approx(20 * RESOLUTION)
    assert metric_out["loss"] == pytest.approx(0.0, abs=1e-9)
    assert hop_out["loss"] > 4.0


# ---- the metric planner ----------------------------------------------------------------


def test_metric_plan_takes_the_short_side_of_the_ring() -> None:
    graph = LineGraph(RING, RING_LINES)
    assert graph.n_nodes == 12 and graph.n_edges == 12  # 6 crossings, 6 door-to-door edges
    hop = plan_query(RING, RING_NEIGHBOURS, START, GOAL)
    metric = plan_query(RING, RING_NEIGHBOURS, START, GOAL, metric=graph)
    assert hop.regions == [0, 1, 2, 3]
    assert metric.regions == [0, 5, 4, 3]
    assert graph.plan(GOAL, START) == [3, 4, 5, 0]
    goal_mask = np.zeros(RING.shape, dtype=bool)
    goal_mask[GOAL] = True
    optimum = shortest_costs(RING >= 0, goal_mask)[START]
    assert optimum == pytest.approx(20.0)
    assert path_length(metric.path) == pytest.approx(optimum, abs=1e-9)
    assert path_length(hop.path) > optimum + 40
    # The driven path follows the plan and makes only allowed moves.
    seen = [int(RING[metric.path[0]])]
    for (r0, c0), (r1, c1) in pairwise(metric.path):
        assert max(abs(r1 - r0), abs(c1 - c0)) == 1 and RING[r1, c1] >= 0
        if int(RING[r1, c1]) != seen[-1]:
            seen.append(int(RING[r1, c1]))
    assert seen == metric.regions


def test_start_and_goal_in_one_region_give_that_region() -> None:
    graph = LineGraph(RING, RING_LINES)
    assert graph.plan((1, 1), (8, 1)) == [0]
    assert graph.plan((12, 30), (12, 30)) == [2]
    plan = plan_query(RING, RING_NEIGHBOURS, (1, 1), (8, 1), metric=graph)
    assert plan.regions == [0] and plan.path[-1] == (8, 1)


def test_metric_plans_in_evaluate_loss_equal_plan_query() -> None:
    graph = LineGraph(RING, RING_LINES)
    report = evaluate_loss(RING, RING_NEIGHBOURS, RESOLUTION, spacing=2, detail=True, metric=graph)
    assert report.pairs is not None and report.pair_plans is not None
    assert report.experiments == len(report.pairs) > 4000 and report.not_reached == 0
    # From region 0 to region 2 the plan depends on the cells: down the left side and along
    # the bottom, or along the top and down the right side.
    plans = set(report.pair_plans)
    assert (0, 1, 2) in plans and (0, 5, 4, 3, 2) in plans
    rng = np.random.default_rng(0)
    for k in rng.choice(len(report.pairs), size=30, replace=False):
        s, g, d, c, h = report.pairs[k]
        query = plan_query(RING, RING_NEIGHBOURS, divmod(s, W), divmod(g, W), metric=graph)
        assert tuple(query.regions) == report.pair_plans[k]
        assert h == pytest.approx(path_length(query.path), abs=1e-9)
        assert d - 1e-9 <= c <= h + 1e-9


def test_metric_results_do_not_depend_on_the_number_of_processes() -> None:
    graph = LineGraph(RING, RING_LINES)
    one = evaluate_loss(RING, RING_NEIGHBOURS, RESOLUTION, spacing=2, metric=graph, jobs=1)
    two = evaluate_loss(RING, RING_NEIGHBOURS, RESOLUTION, spacing=2, metric=graph, jobs=2)
    assert json.dumps(one.as_dict(seconds=False), sort_keys=True) == json.dumps(
        two.as_dict(seconds=False), sort_keys=True
    )


def test_metric_planner_beats_hop_count_on_the_ring() -> None:
    graph = LineGraph(RING, RING_LINES)
    hop = evaluate_loss(RING, RING_NEIGHBOURS, RESOLUTION, spacing=2)
    metric = evaluate_loss(RING, RING_NEIGHBOURS, RESOLUTION, spacing=2, metric=graph)
    assert metric.experiments == hop.experiments
    assert metric.loss_total_percent <= hop.loss_total_percent
    assert hop.loss_topological_percent > 10.0  # the long way round, for a third of the pairs
    assert metric.loss_topological_percent < 0.01
    # The metric complexity adds the query's search: 12 nodes + start and goal, 12 edges,
    # and the joins (two nodes in each region).
    plan_part = metric.regions * metric.topological_path_regions
    assert plan_part < metric.complexity_topological <= plan_part + 14 + 12 + 4
    assert hop.complexity_topological == pytest.approx(hop.regions * hop.topological_path_regions)
    assert metric.complexity_factor == pytest.approx(
        metric.complexity_grid / metric.complexity_topological
    )


def test_ties_go_to_the_lexicographically_smaller_sequence() -> None:
    # A mirror-symmetric ring of four regions: 0 along the top, 2 along the bottom, 1 and 3
    # the right and left sides. From the middle of the top to the middle of the bottom both
    # ways cost the same and cross as many regions: [0, 1, 2] is the smaller sequence.
    h, w = 15, 41
    labels = np.full((h, w), -1, dtype=np.int32)
    labels[:BAND, :] = 0
    labels[h - BAND :, :] = 2
    labels[BAND : h - BAND, w - BAND :] = 1
    labels[BAND : h - BAND, :BAND] = 3
    lines: list[Line] = [
        ((0, 1), ((BAND, w - BAND), (BAND, w - 1))),
        ((1, 2), ((h - BAND, w - BAND), (h - BAND, w - 1))),
        ((2, 3), ((h - BAND, 0), (h - BAND, BAND - 1))),
        ((0, 3), ((BAND, 0), (BAND, BAND - 1))),
    ]
    graph = LineGraph(labels, lines)
    top, bottom = (1, w // 2), (h - 2, w // 2)
    assert graph.plan(top, bottom) == [0, 1, 2]
    assert graph.plan(bottom, top) == [2, 1, 0]
    # Off the middle the cheaper side wins, whatever the ids.
    assert graph.plan((1, 5), (h - 2, 5)) == [0, 3, 2]
    assert graph.plan((h - 2, 5), (1, 5)) == [2, 3, 0]


def test_portals_go_to_the_nearest_of_parallel_lines() -> None:
    # Two regions, the top and bottom halves of the ring, joined by two lines (left, right).
    labels = np.where(RING >= 0, (np.arange(H)[:, None] >= H // 2).astype(np.int32), -1)
    labels = labels.astype(np.int32)
    lines: list[Line] = [
        ((0, 1), ((H // 2, 0), (H // 2, BAND - 1))),
        ((0, 1), ((H // 2, W - BAND), (H // 2, W - 1))),
    ]
    graph = LineGraph(labels, lines)
    assert graph.nodes == [(0, 0), (0, 1), (1, 0), (1, 1)]
    for (line, region), portal in zip(graph.nodes, graph.portals, strict=True):
        rows, cols = np.divmod(portal, W)
        assert len(portal) == BAND and (labels.flat[portal] == region).all()
        assert (cols < W // 2).all() if line == 0 else (cols >= W // 2).all()
        assert (rows == H // 2 - 1).all() if region == 0 else (rows == H // 2).all()
    # The crossings cost one move; the way round inside a half is the corridor's length.
    assert graph.edges[(0, 1)] == 1.0 and graph.edges[(2, 3)] == 1.0
    assert graph.edges[(0, 2)] == pytest.approx(graph.edges[(1, 3)])
    # A start and goal near the left line cross there, near the right one there.
    for s, g, line in (((5, 1), (9, 1), 0), ((5, W - 2), (9, W - 2), 1)):
        s_idx = np.array([s[0] * W + s[1]])
        g_idx = np.array([g[0] * W + g[1]])
        k = int(graph.choose(0, 1, graph.distances(0, s_idx), graph.distances(1, g_idx))[0, 0])
        chosen = graph.candidates(0, 1)[k]
        assert graph.nodes[graph.region_nodes[0][chosen.start]] == (line, 0)
        assert chosen.cost == 1.0 and chosen.plan == (0, 1)


def test_loop_erasure() -> None:
    assert loop_erased((0, 2, 0, 3)) == (0, 3)
    assert loop_erased((0, 1, 2, 1, 3)) == (0, 1, 3)
    assert loop_erased((4, 1, 2, 4)) == (4,)
    assert loop_erased((0, 1, 2)) == (0, 1, 2)
