from __future__ import annotations

import json
import math
from itertools import pairwise
from pathlib import Path
from typing import cast

import numpy as np
import pytest
from click.testing import CliRunner, Result

from thrunmap.geometry import GridSpec
from thrunmap.io.topology import read_plan_tables, read_topology
from thrunmap.pipeline import export_ground_truth_map, extract_topology_files, load_free_space
from thrunmap.planning.grid import shortest_costs
from thrunmap.planning.hierarchy import hop_plan, path_length, plan_query
from thrunmap.sim.worlds import load_world
from thrunmap.topology import TopologyOptions
from thrunmap_cli.main import main


def run(*args: object) -> Result:
    return CliRunner().invoke(main, [str(a) for a in args])


@pytest.fixture(scope="module", params=["map2", "map3"])
def topo(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Ground-truth topologies: map2 has no cycle, map3 one."""
    folder = tmp_path_factory.mktemp("plan")
    world = load_world(request.param)
    gt = export_ground_truth_map(world, folder / "gt", resolution=0.15, force=True)
    space = load_free_space(gt)
    extract_topology_files(space, folder / "topo", TopologyOptions(), prune_graph=True, force=True)
    return folder / "topo"


def _load(topo: Path) -> tuple[np.ndarray, list[list[int]], GridSpec]:
    topology = read_topology(topo)
    return topology.labels, topology.neighbours, topology.spec


def _pairs(labels: np.ndarray, n: int, seed: int) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    rng = np.random.default_rng(seed)
    cells = np.argwhere(labels >= 0)
    picks = rng.choice(len(cells), size=(n, 2), replace=False)
    return [
        ((int(cells[a, 0]), int(cells[a, 1])), (int(cells[b, 0]), int(cells[b, 1])))
        for a, b in picks
    ]


def test_hierarchical_paths_are_valid_and_never_shorter_than_optimal(topo: Path) -> None:
    labels, nbrs, _ = _load(topo)
    free = labels >= 0
    for start, goal in _pairs(labels, 12, 3):
        plan = plan_query(labels, nbrs, start, goal)
        path = plan.path
        assert path[0] == start and path[-1] == goal
        for (r0, c0), (r1, c1) in pairwise(path):
            assert max(abs(r1 - r0), abs(c1 - c0)) == 1 and free[r1, c1]
            if r0 != r1 and c0 != c1:
                assert free[r0, c1] and free[r1, c0]  # no corner cutting
        # The regions along the path follow the plan, in order.
        seen = [int(labels[path[0]])]
        for cell in path[1:]:
            if int(labels[cell]) != seen[-1]:
                seen.append(int(labels[cell]))
        assert [r for r in seen if r in plan.regions] == plan.regions
        goal_mask = np.zeros_like(free)
        goal_mask[goal] = True
        best = shortest_costs(free, goal_mask)[start]
        assert path_length(plan.optimal) == pytest.approx(best, abs=1e-9)
        assert path_length(path) >= best - 1e-9


def test_hop_plan_takes_fewest_regions_with_smallest_ids_on_ties() -> None:
    # A square of regions 0-1-3 and 0-2-3: both are two hops; 1 < 2 wins. 4 hangs off 3.
    nbrs = [[1, 2], [0, 3], [0, 3], [1, 2, 4], [3]]
    assert hop_plan(nbrs, 0, 4) == [0, 1, 3, 4]
    assert hop_plan(nbrs, 4, 0) == [4, 3, 1, 0]  # the reverse of 0 -> 4
    for a in range(5):
        for b in range(5):
            assert hop_plan(nbrs, a, b) == cast(list[int], hop_plan(nbrs, b, a))[::-1]
    assert hop_plan(nbrs, 2, 2) == [2]
    assert hop_plan([[1], [0], []], 0, 2) is None


def test_plan_command_prints_lengths_and_draws(tmp_path: Path, topo: Path) -> None:
    labels, _, spec = _load(topo)
    (start, goal), *_ = _pairs(labels, 1, 9)
    res = spec.resolution
    ox, oy = spec.origin_x, spec.origin_y

    def xy(cell: tuple[int, int]) -> str:
        return f"{ox + (cell[1] + 0.5) * res},{oy + (cell[0] + 0.5) * res}"

    png = tmp_path / "plan.png"
    result = run("plan", topo, "--from", xy(start), "--to", xy(goal), "--png", png, "--json")
    assert result.exit_code == 0, result.output
    out = json.loads(result.output)
    assert out["hierarchical_length"] >= out["optimal_length"] - 1e-9
    assert out["loss"] == pytest.approx(out["hierarchical_length"] - out["optimal_length"])
    assert png.exists() and len(out["regions"]) >= 1
    assert math.isclose(out["from"][0], float(xy(start).split(",")[0]))
    pruned = run("plan", topo, "--from", xy(start), "--to", xy(goal), "--pruned", "--json")
    assert pruned.exit_code == 0, pruned.output
    assert len(json.loads(pruned.output)["regions"]) <= len(out["regions"])


def test_plan_bad_points_name_the_nearest_free_cell(tmp_path: Path, topo: Path) -> None:
    outside = run("plan", topo, "--from", "-500,-500", "--to", "1,1")
    assert outside.exit_code == 1
    assert "outside the map" in outside.output and "nearest free cell" in outside.output
    bad = run("plan", topo, "--from", "a,b", "--to", "1,1")
    assert bad.exit_code == 2 and "X,Y" in bad.output
    empty = tmp_path / "empty"
    empty.mkdir()
    missing = run("plan", empty, "--from", "1,1", "--to", "2,2")
    assert missing.exit_code == 1 and "extract-topology" in missing.output


def test_tabulated_plans_give_the_same_paths(topo: Path) -> None:
    labels, nbrs, _ = _load(topo)
    tables = read_plan_tables(topo)
    assert tables is not None
    regions = int(labels.max()) + 1
    assert len(tables.plans) == regions * regions  # one topology component: every pair
    for start, goal in _pairs(labels, 8, 5):
        live = plan_query(labels, nbrs, start, goal)
        looked = plan_query(labels, nbrs, start, goal, tables=tables)
        assert looked.regions == live.regions
        assert looked.path == live.path


@pytest.mark.parametrize("world", ["office:3", "office:11", "map2", "map1"])
def test_triplet_tables_equal_the_three_region_search(
    world: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """build_tables searches only each triple's first region, seeded with the costs of the
    other two (and falls back to the whole search where a path through the first region is a
    shortcut): every pointer must equal triplet_pointers' over the three regions."""
    import thrunmap.planning.hierarchy as hierarchy
    from thrunmap.planning.grid import move_graph
    from thrunmap.sim.raster import reachable_free, world_grid_spec
    from thrunmap.topology import extract_topology

    w = load_world(world)
    spec = world_grid_spec(w, 0.15)
    topo = extract_topology(reachable_free(w, spec), spec, options=TopologyOptions())
    labels = topo.labels
    neighbours = [sorted(s) for s in topo.neighbours()]
    full = hierarchy.triplet_pointers
    calls: list[tuple[int, int, int]] = []

    def counted(*args: object, **kwargs: object) -> object:
        calls.append(args[3])  # type: ignore[arg-type]
        return full(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(hierarchy, "triplet_pointers", counted)
    tables = hierarchy.build_tables(labels, neighbours)
    free = labels >= 0
    graph = move_graph(free).tocsr()  # type: ignore[attr-defined]
    triples = hierarchy.plan_triples(hierarchy.region_plans(neighbours))
    assert set(tables.moves) == triples
    for triple, (cells, nxt) in tables.moves.items():
        expected, _ = full(graph, labels, free, triple)
        np.testing.assert_array_equal(cells, np.flatnonzero(labels.ravel() == triple[0]))
        np.testing.assert_array_equal(nxt, expected[cells], err_msg=str(triple))
    assert len(calls) < len(triples)  # most triples took the search over their first region
    if world == "map1":
        assert calls  # its hall has shortcuts through regions: the fallback is exercised
