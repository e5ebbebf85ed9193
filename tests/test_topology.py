from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image
from scipy import ndimage

from thrunmap.geometry import GridSpec
from thrunmap.sim.generator import office_world
from thrunmap.sim.raster import reachable_free, world_grid_spec
from thrunmap.topology import (
    CriticalLine,
    TopologyError,
    TopoMap,
    extract_topology,
    prune,
    statistics,
)
from thrunmap_cli.main import main


def two_rooms_with_a_door() -> np.ndarray:
    free = np.zeros((32, 82), bool)
    free[1:31, 1:40] = True
    free[1:31, 42:81] = True
    free[12:20, 40:42] = True  # a door 0.8 m wide in a 0.2 m wall
    return free


def test_a_corridor_with_one_door_gives_two_regions_and_one_line_at_the_door() -> None:
    topo = extract_topology(two_rooms_with_a_door(), 0.1)
    assert topo.regions == 2 and topo.edges == [(0, 1)]
    (line,) = topo.lines
    r, c = line.cell
    assert 12 <= r < 20 and 39 <= c <= 42
    assert line.width == pytest.approx(0.9, abs=0.15)


def test_a_ring_corridor_has_exactly_one_cycle() -> None:
    free = np.zeros((60, 90), bool)
    free[2:58, 2:88] = True
    free[14:46, 14:76] = False  # the block the corridor runs round
    free[2:58, 44:46] = False  # two narrowings: doors in the ring
    free[6:10, 44:46] = True
    free[50:54, 44:46] = True
    topo = extract_topology(free, 0.1)
    assert topo.cycles == 1
    assert statistics(topo).components == 1


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_regions_partition_free_space_and_lines_touch_both_regions(seed: int) -> None:
    world = office_world(seed)
    spec = world_grid_spec(world, 0.15)
    free = reachable_free(world, spec)
    topo = extract_topology(free, 0.15)
    assert (topo.labels >= 0).sum() == free.sum()
    assert ((topo.labels >= 0) == free).all()
    assert set(np.unique(topo.labels[free])) == set(range(topo.regions))
    for line in topo.lines:
        a, b = line.regions
        r, c = line.cell
        near = topo.labels[max(r - 2, 0) : r + 3, max(c - 2, 0) : c + 3]
        assert a in near and b in near, line
    assert topo.cycles >= 0 and topo.components() == 1


def strip_map(edges: list[tuple[int, int]], n: int, resolution: float = 0.5) -> TopoMap:
    """A TopoMap with regions as vertical strips of 12 cells and the given edges (pruning)."""
    labels = np.repeat(np.arange(n, dtype=np.int32)[None, :], 4, axis=0).repeat(3, axis=1)
    free = np.ones(labels.shape, bool)
    spec = GridSpec(resolution, 0.0, 0.0, *labels.shape)
    lines = [
        CriticalLine(e, (0, 0), ((0, 0), (0, 0)), (0.0, 0.0), ((0.0, 0.0), (0.0, 0.0)), 1.0)
        for e in edges
    ]
    return TopoMap(free, spec, labels, lines, np.zeros_like(free), [], np.zeros(labels.shape))


def test_pruning_folds_a_corridor_chain_and_leaves_branching_nodes() -> None:
    # Hub 0 with arms 1, 2 and a chain 3-4-5 hanging off it.
    topo = strip_map([(0, 1), (0, 2), (0, 3), (3, 4), (4, 5)], 6)
    pruned = prune(topo)
    assert pruned.regions == 4  # the chain 3-4-5 became one region
    assert sorted(len(s) for s in pruned.neighbours()) == [1, 1, 1, 3]
    assert pruned.cycles == 0


def test_pruning_never_fuses_two_rooms() -> None:
    # The same chain with regions of 12 m^2 (rooms): nothing may merge; the paper's rule
    # alone (room_area 0) folds the chain as before.
    rooms = strip_map([(0, 1), (0, 2), (0, 3), (3, 4), (4, 5)], 6, resolution=1.0)
    assert prune(rooms).regions == 6
    assert prune(rooms, room_area=0.0).regions == 4
    # A small region (a stretch of passage, 3.2 m^2) between two rooms folds into one.
    cols = np.array([0, 0, 0, 0, 1, 2, 2, 2, 2], dtype=np.int32)
    labels = np.repeat(cols[None, :], 4, axis=0)
    small = replace(rooms, free=np.ones(labels.shape, bool), labels=labels, lines=rooms.lines[:1])
    small = replace(
        small,
        spec=GridSpec(0.9, 0.0, 0.0, *labels.shape),
        lines=[replace(rooms.lines[0], regions=(0, 1)), replace(rooms.lines[0], regions=(1, 2))],
    )
    pruned = prune(small)
    assert pruned.regions == 2 and pruned.edges == [(0, 1)]


def test_pruning_keeps_cycles() -> None:
    ring = strip_map([(0, 1), (1, 2), (2, 3), (3, 0)], 4)
    assert prune(ring).cycles == 1


def test_bad_maps(tmp_path: Path) -> None:
    with pytest.raises(TopologyError, match="no free space"):
        extract_topology(np.zeros((10, 10), bool), 0.1)
    with pytest.raises(TopologyError, match="empty"):
        extract_topology(np.zeros((0, 0), bool), 0.1)
    whole = extract_topology(np.ones((20, 30), bool), 0.1)  # an all-white map: one region
    assert whole.regions == 1 and whole.lines == []
    runner = CliRunner()
    Image.fromarray(np.zeros((20, 20), np.uint8)).save(tmp_path / "black.png")
    result = runner.invoke(
        main,
        [
            "extract-topology",
            str(tmp_path / "black.png"),
            "--resolution",
            "0.05",
            "--out",
            str(tmp_path / "t"),
        ],
    )
    assert result.exit_code == 1 and "no free space" in result.output
    (tmp_path / "bad.yaml").write_text("image: [\n")
    result = runner.invoke(
        main, ["extract-topology", str(tmp_path / "bad.yaml"), "--out", str(tmp_path / "t")]
    )
    assert result.exit_code == 1 and "not a map_server yaml" in result.output
    result = runner.invoke(
        main, ["extract-topology", str(tmp_path / "black.png"), "--out", str(tmp_path / "t")]
    )
    assert result.exit_code == 1 and "pass --resolution" in result.output
    assert not (tmp_path / "t").exists()


@pytest.mark.parametrize(
    "option", ["--min-rise", "--min-width", "--room-area", "--max-width", "--min-depth"]
)
@pytest.mark.parametrize("value", ["nan", "inf", "-1"])
def test_topology_options_must_be_finite_and_in_range(
    tmp_path: Path, option: str, value: str
) -> None:
    Image.fromarray(np.full((20, 20), 255, np.uint8)).save(tmp_path / "white.png")
    result = CliRunner().invoke(
        main,
        [
            "extract-topology",
            str(tmp_path / "white.png"),
            "--resolution",
            "0.05",
            option,
            value,
            "--out",
            str(tmp_path / "t"),
        ],
    )
    assert result.exit_code == 2 and option in result.output, result.output
    assert not (tmp_path / "t").exists()


def test_cli_on_a_ground_truth_map(tmp_path: Path) -> None:
    runner = CliRunner()
    gt = tmp_path / "gt"
    result = runner.invoke(
        main, ["worlds", "office:2", "--export-map", str(gt), "--resolution", "0.15"]
    )
    assert result.exit_code == 0, result.output
    outs = []
    for name in ("a", "b"):
        out = tmp_path / name
        result = runner.invoke(
            main, ["extract-topology", str(gt), "--prune", "--out", str(out), "--json"]
        )
        assert result.exit_code == 0, result.output
        outs.append(out)
    data = json.loads((outs[0] / "topology.json").read_text())
    assert data["multigraph"] and not data["directed"]
    stats = data["graph"]["statistics"]
    assert stats["regions"] == len(data["nodes"]) and stats["edges"] == len(data["links"])
    assert stats["cycles"] == stats["edges"] - stats["regions"] + stats["components"]
    labels = np.load(outs[0] / "regions.npy")
    assert labels.max() + 1 == stats["regions"]
    pruned = json.loads((outs[0] / "topology_pruned.json").read_text())
    assert len(pruned["nodes"]) <= len(data["nodes"])
    assert (outs[0] / "topology.json").read_bytes() == (outs[1] / "topology.json").read_bytes()
    # the map_server yaml of the same map gives the same regions
    result = runner.invoke(
        main, ["extract-topology", str(gt / "map.yaml"), "--out", str(tmp_path / "c"), "--json"]
    )
    assert result.exit_code == 0, result.output
    assert json.loads(result.output)["unpruned"]["regions"] == stats["regions"]


@pytest.mark.parametrize("width", [5, 6, 7, 8])
def test_half_widths_are_half_the_distance_between_the_walls(width: int) -> None:
    from thrunmap.topology.critical import passage_half_widths
    from thrunmap.topology.voronoi import distance_and_basis

    free = np.zeros((width + 2, 30), dtype=bool)
    free[1 : width + 1, :] = True  # a corridor of `width` cells between two walls
    clearance, _ = distance_and_basis(free)
    diagram = np.zeros_like(free)
    diagram[1 : width + 1, 15] = True
    half = passage_half_widths(clearance, free, diagram)
    across = half[1 : width + 1, 15]
    # the walls' cells lie width + 1 apart: the middle's half-width is (width + 1) / 2, at
    # the middle cell (odd) or at both middle cells (even), half a cell above their clearance
    assert across.max() == pytest.approx((width + 1) / 2)
    middle = np.flatnonzero(np.isclose(across, (width + 1) / 2))
    assert len(middle) == (1 if width % 2 else 2)
    assert np.all(half <= clearance + 0.5 + 1e-12) and np.all(half >= clearance - 1e-12)
    assert np.array_equal(half[~diagram], clearance[~diagram])


def test_half_widths_turn_and_mirror_with_the_grid() -> None:
    from thrunmap.topology.critical import passage_half_widths
    from thrunmap.topology.voronoi import distance_and_basis

    rng = np.random.default_rng(3)
    free = ndimage.binary_opening(rng.random((40, 50)) > 0.3, iterations=1)
    free[0, :] = free[-1, :] = free[:, 0] = free[:, -1] = False
    diagram = free.copy()
    half = passage_half_widths(distance_and_basis(free)[0], free, diagram)
    for turns, mirror in ((1, False), (2, False), (3, False), (0, True), (1, True)):

        def turn(a: np.ndarray, turns: int = turns, mirror: bool = mirror) -> np.ndarray:
            return np.ascontiguousarray(np.rot90(np.fliplr(a) if mirror else a, turns))

        other = turn(free)
        mine = passage_half_widths(distance_and_basis(other)[0], other, turn(diagram))
        assert np.allclose(mine, turn(half), atol=1e-9)
