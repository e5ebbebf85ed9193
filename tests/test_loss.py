from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from thrunmap.io.topology import read_topology
from thrunmap.pipeline import export_ground_truth_map, extract_topology_files, load_free_space
from thrunmap.planning.grid import shortest_costs
from thrunmap.planning.hierarchy import path_length, plan_query
from thrunmap.planning.loss import LossReport, evaluate_loss
from thrunmap.planning.metric import Line, LineGraph, lines_from_topology
from thrunmap.sim.worlds import load_world
from thrunmap.topology import TopologyOptions


@pytest.fixture(scope="module", params=["map2", "map3"])
def topo(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> tuple[np.ndarray, list[list[int]], float, int, list[Line]]:
    folder = tmp_path_factory.mktemp("loss")
    world = load_world(request.param)
    gt = export_ground_truth_map(world, folder / "gt", resolution=0.15, force=True)
    extract_topology_files(
        load_free_space(gt), folder / "t", TopologyOptions(), prune_graph=False, force=True
    )
    t = read_topology(folder / "t")
    return t.labels, t.neighbours, t.spec.resolution, t.statistics.cycles, lines_from_topology(t)


def test_fast_evaluation_matches_a_simple_one_pair_by_pair(
    topo: tuple[np.ndarray, list[list[int]], float, int, list[Line]],
) -> None:
    labels, nbrs, res, *_ = topo
    report = evaluate_loss(labels, nbrs, res, spacing=12, detail=True)
    pairs = report.pairs
    assert pairs is not None
    assert report.experiments == len(pairs) > 100 and report.not_reached == 0
    free = labels >= 0
    cols = labels.shape[1]
    rng = np.random.default_rng(0)
    for k in rng.choice(len(pairs), size=40, replace=False):
        s, g, d, c, h = pairs[k]
        start, goal = divmod(s, cols), divmod(g, cols)
        # A Dijkstra for the pair, and the triplet policies walked cell by cell.
        goal_mask = np.zeros_like(free)
        goal_mask[goal] = True
        assert d == pytest.approx(shortest_costs(free, goal_mask)[start], abs=1e-9)
        plan = plan_query(labels, nbrs, start, goal)
        assert h == pytest.approx(path_length(plan.path), abs=1e-9)
        assert d - 1e-9 <= c <= h + 1e-9


def test_invariants_and_no_topological_loss_without_cycles(
    topo: tuple[np.ndarray, list[list[int]], float, int, list[Line]],
) -> None:
    labels, nbrs, res, cycles, _ = topo
    report = evaluate_loss(labels, nbrs, res, spacing=8, detail=True)
    assert report.pairs is not None
    d, c, h = (np.array([p[i] for p in report.pairs]) for i in (2, 3, 4))
    assert (c >= d - 1e-9).all() and (h >= c - 1e-9).all()
    assert report.loss_total_percent == pytest.approx(
        report.loss_topological_percent + report.loss_triplet_percent
    )
    assert 0.0 <= report.loss_free_fraction <= 1.0
    assert sum(b.experiments for b in report.loss_by_length) == report.experiments
    if cycles == 0:
        # Only one region sequence joins two regions of a tree; what the plan costs is the
        # odd shortest path that cuts through a third region, well under a per mille.
        assert report.loss_topological_percent < 0.1


def test_boundary_chains_equal_the_layered_dijkstra(
    topo: tuple[np.ndarray, list[list[int]], float, int, list[Line]],
) -> None:
    labels, nbrs, res, *_ = topo
    fast = evaluate_loss(labels, nbrs, res, spacing=10, detail=True)
    slow = evaluate_loss(labels, nbrs, res, spacing=10, detail=True, reference=True)
    assert fast.pairs is not None and slow.pairs is not None
    assert len(fast.pairs) == len(slow.pairs) > 100
    a = np.array([p[3] for p in fast.pairs])
    b = np.array([p[3] for p in slow.pairs])
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)
    assert fast.loss_topological_percent == pytest.approx(slow.loss_topological_percent)


def test_metric_plans_on_the_ground_truth(
    topo: tuple[np.ndarray, list[list[int]], float, int, list[Line]],
) -> None:
    labels, nbrs, res, _, lines = topo
    graph = LineGraph(labels, lines)
    report = evaluate_loss(labels, nbrs, res, spacing=12, detail=True, metric=graph)
    hop = evaluate_loss(labels, nbrs, res, spacing=12)
    assert report.pairs is not None and report.pair_plans is not None
    assert report.experiments == hop.experiments and report.not_reached == 0
    d, c, h = (np.array([p[i] for p in report.pairs]) for i in (2, 3, 4))
    assert (c >= d - 1e-9).all() and (h >= c - 1e-9).all()
    assert report.loss_topological_percent <= hop.loss_topological_percent + 0.05
    cols = labels.shape[1]
    rng = np.random.default_rng(4)
    for k in rng.choice(len(report.pairs), size=6, replace=False):
        s, g, _, _, length = report.pairs[k]
        plan = plan_query(labels, nbrs, divmod(s, cols), divmod(g, cols), metric=graph)
        assert tuple(plan.regions) == report.pair_plans[k]
        assert length == pytest.approx(path_length(plan.path), abs=1e-9)


def test_evaluate_loss_command_writes_the_tables(tmp_path: Path) -> None:
    from click.testing import CliRunner

    from thrunmap_cli.main import main

    world = load_world("map3")
    gt = export_ground_truth_map(world, tmp_path / "gt", resolution=0.15, force=True)
    extract_topology_files(
        load_free_space(gt), tmp_path / "t", TopologyOptions(), prune_graph=True, force=True
    )
    out = tmp_path / "loss"
    args = ["evaluate-loss", str(tmp_path / "t"), "--spacing", "9", "--paper", "map3"]
    result = CliRunner().invoke(main, [*args, "--out", str(out), "--json", "--jobs", "1"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    for name in ("loss.json", "loss.csv", "loss.md", "loss.png"):
        assert (out / name).exists(), name
    table = (out / "loss.md").read_text()
    assert "[Thr98] map3" in table and "19,236" in table
    assert json.loads((out / "loss.json").read_text())["experiments"] == report["experiments"]
    assert "seconds" not in json.loads((out / "loss.json").read_text())
    rows = (out / "loss.csv").read_text().splitlines()
    assert rows[0].startswith("from_m") and len(rows) > 2
    metric = CliRunner().invoke(
        main, [*args, "--metric", "--out", str(tmp_path / "m"), "--json", "--jobs", "1"]
    )
    assert metric.exit_code == 0, metric.output
    assert json.loads(metric.output)["metric"] is True
    again = CliRunner().invoke(main, [*args, "--out", str(out)])
    assert again.exit_code == 1 and "--force" in again.output


@pytest.mark.parametrize("seed", [2, 5])
def test_invariants_on_procedural_offices(tmp_path: Path, seed: int) -> None:
    world = load_world(f"office:{seed}")
    gt = export_ground_truth_map(world, tmp_path / "gt", resolution=0.2, force=True)
    extract_topology_files(
        load_free_space(gt), tmp_path / "t", TopologyOptions(), prune_graph=False, force=True
    )
    t = read_topology(tmp_path / "t")
    labels, nbrs, res = t.labels, t.neighbours, t.spec.resolution
    report = evaluate_loss(labels, nbrs, res, spacing=9, detail=True)
    assert report.experiments > 1000 and report.not_reached == 0
    assert report.pairs is not None
    d, c, h = (np.array([p[i] for p in report.pairs]) for i in (2, 3, 4))
    assert (c >= d - 1e-9).all()
    assert (h >= c - 1e-9).all()


def test_results_do_not_depend_on_the_number_of_processes(
    topo: tuple[np.ndarray, list[list[int]], float, int, list[Line]],
) -> None:
    labels, nbrs, res, *_ = topo
    one = evaluate_loss(labels, nbrs, res, spacing=11, jobs=1)
    two = evaluate_loss(labels, nbrs, res, spacing=11, jobs=2)
    assert json.dumps(one.as_dict(seconds=False), sort_keys=True) == json.dumps(
        two.as_dict(seconds=False), sort_keys=True
    )


def test_results_do_not_depend_on_the_grid_engine(
    topo: tuple[np.ndarray, list[list[int]], float, int, list[Line]],
) -> None:
    """The compiled kernel and scipy's Dijkstra give the same report, to the byte."""
    from thrunmap.planning.gridsearch import kernel_available

    if not kernel_available():
        pytest.skip("the kernel needs numba")
    labels, nbrs, res, *_ = topo
    kernel = evaluate_loss(labels, nbrs, res, spacing=11, engine="kernel")
    scipy = evaluate_loss(labels, nbrs, res, spacing=11, engine="scipy")
    assert json.dumps(kernel.as_dict(seconds=False), sort_keys=True) == json.dumps(
        scipy.as_dict(seconds=False), sort_keys=True
    )


def test_blocks_of_any_size_measure_the_same_pairs(
    topo: tuple[np.ndarray, list[list[int]], float, int, list[Line]],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Streaming: blocks of a few starts give the pairs and sums of one block per region."""
    import thrunmap.planning.loss as loss

    labels, nbrs, res, *_ = topo
    monkeypatch.setattr(loss, "MAX_BLOCK", 10**9)
    monkeypatch.setattr(loss, "PAIR_BLOCK", 10**12)
    whole = evaluate_loss(labels, nbrs, res, spacing=10, detail=True)
    monkeypatch.setattr(loss, "PAIR_BLOCK", 500)  # a few starts per block
    assert loss.block_size(whole.samples) < 10
    small = evaluate_loss(labels, nbrs, res, spacing=10, detail=True)
    assert whole.pairs is not None and small.pairs is not None
    assert whole.pair_plans is not None and small.pair_plans is not None
    # The same pairs, lengths and plans, in another order (block by block).
    assert sorted(zip(small.pairs, small.pair_plans, strict=True)) == sorted(
        zip(whole.pairs, whole.pair_plans, strict=True)
    )

    def flat(report: LossReport) -> dict[str, object]:
        out = report.as_dict(seconds=False)
        for k, row in enumerate(out.pop("loss_by_length")):
            out.update({f"bin {k} {name}": v for name, v in row.items()})
        return out

    a, b = flat(whole), flat(small)
    assert a.keys() == b.keys()
    for key, value in a.items():  # sums added in other groups: equal but for rounding
        assert b[key] == (pytest.approx(value, rel=1e-12) if isinstance(value, float) else value)


@pytest.mark.parametrize("scheduler", ["local", "local-processes"])
def test_dask_local_cluster_gives_the_local_result(tmp_path: Path, scheduler: str) -> None:
    """evaluate-loss --scheduler local: the blocks as Dask tasks, loss.json byte-identical.

    Both kinds of LocalCluster: worker threads in this process and worker processes.
    """
    pytest.importorskip("distributed")
    from click.testing import CliRunner

    from thrunmap_cli.main import main

    gt = export_ground_truth_map(load_world("map3"), tmp_path / "gt", resolution=0.15, force=True)
    extract_topology_files(
        load_free_space(gt), tmp_path / "t", TopologyOptions(), prune_graph=False, force=True
    )
    args = ["evaluate-loss", str(tmp_path / "t"), "--spacing", "6", "-q"]
    local = CliRunner().invoke(main, [*args, "--out", str(tmp_path / "a"), "--jobs", "1"])
    assert local.exit_code == 0, local.output
    dask = CliRunner().invoke(
        main, [*args, "--out", str(tmp_path / "b"), "--scheduler", scheduler, "--jobs", "2"]
    )
    assert dask.exit_code == 0, dask.output
    for name in ("loss.json", "loss.csv", "loss.md"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
