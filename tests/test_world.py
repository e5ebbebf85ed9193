from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from thrunmap.errors import WorldError
from thrunmap.geometry import GridSpec
from thrunmap.sim.raster import cspace_grid, grid_stats, independent_cycles, obstacle_grid
from thrunmap.sim.world import World, world_from_text
from thrunmap.sim.worlds import load_world

HEADER = "format: thrunmap-world/1\nrobot: {start: {x: 0.5, y: 0.5}, radius: 0.25}\n"


def world(body: str, header: str = HEADER) -> World:
    return world_from_text(header + body, origin="test.yaml")


def test_box_rasterises_to_the_cells_it_covers() -> None:
    w = world("boxes:\n  - {center: [1.0, 1.0], size: [0.4, 0.2]}\n")
    spec = GridSpec(0.1, 0.0, 0.0, 20, 20)
    grid = obstacle_grid(w, spec)
    rows, cols = np.nonzero(grid)
    # Centres within half a cell of the box [0.8, 1.2] x [0.9, 1.1]: x 0.75..1.25, y 0.85..1.15.
    assert set(cols) == set(range(8, 12)) and set(rows) == set(range(9, 11))
    assert grid.sum() == 8


def test_thin_diagonal_wall_has_no_4_connected_gap() -> None:
    w = world(
        "walls:\n  - {points: [[0.03, 0.0], [2.03, 2.0]], thickness: 0.02}\n",
        HEADER.replace("x: 0.5, y: 0.5", "x: 0.5, y: 1.5"),
    )
    spec = GridSpec(0.1, 0.0, 0.0, 20, 20)
    free = ~obstacle_grid(w, spec)
    from scipy import ndimage

    _, n = ndimage.label(free)  # 4-connectivity by default
    assert n == 2


def test_a_start_closer_to_a_wall_than_the_radius_is_refused() -> None:
    body = "walls:\n  - {points: [[0.0, 0.7], [2.0, 0.7]], thickness: 0.1}\n"
    world(body, HEADER.replace("radius: 0.25", "radius: 0.1"))  # 0.15 m from the wall
    with pytest.raises(WorldError, match=r"test.yaml: robot: the start \(0.5, 0.5\) is 0.15 m"):
        world(body)


def test_cspace_is_the_obstacle_grown_by_the_robot_radius() -> None:
    w = world("boxes:\n  - {center: [2.0, 2.0], size: [0.02, 0.02]}\n")
    spec = GridSpec(0.02, 0.0, 0.0, 200, 200)
    occ = cspace_grid(w, spec, radius=0.3)
    xs, ys = spec.cell_centres()
    # Distance to a 2 cm box is within 1.5 cm of the distance to its centre.
    d = np.hypot(xs - 2.0, ys - 2.0)
    assert occ[d < 0.3 - 0.015].all()
    assert not occ[d > 0.3 + 0.015].any()
    area = occ.sum() * spec.resolution**2
    assert area == pytest.approx(math.pi * 0.31**2, rel=0.05)


def test_cycles_count_the_obstacle_islands() -> None:
    ring = (
        "walls:\n  - {points: [[0, 0], [10, 0], [10, 10], [0, 10]], closed: true}\n"
        "boxes:\n  - {center: [3, 5], size: [1, 1]}\n  - {center: [7, 5], size: [1, 1]}\n"
    )
    w = world(ring, header="format: thrunmap-world/1\nrobot: {start: {x: 1, y: 1}}\n")
    stats = grid_stats(w, 0.1)
    assert stats.cycles == 2
    free = np.ones((5, 5), bool)
    free[2, 2] = False
    assert independent_cycles(free) == 1
    free[0, :] = False  # the island touches nothing: still one hole
    assert independent_cycles(free) == 1


def test_door_schedule_changes_the_cspace(two_rooms: World) -> None:
    spec = GridSpec(0.1, 0.0, 0.0, 80, 100)
    r, c = spec.cell_from_point(5.0, 4.0)
    assert not cspace_grid(two_rooms, spec, t=0.0)[r, c]
    assert cspace_grid(two_rooms, spec, t=25.0)[r, c]
    assert grid_stats(two_rooms, 0.1).cycles == 1  # the tilted table is an island


@pytest.mark.parametrize(
    ("body", "match"),
    [
        ("walls:\n  - {points: [[0, 0]], thickness: 0.1}\n", r"walls\[0\].*at least 2"),
        ("walls:\n  - {points: [[0, 0], [1, 1]], thickness: -1}\n", "'thickness' must be positive"),
        ("boxes:\n  - {center: [1, x], size: [1, 1]}\n", r"boxes\[0\]\.center must be a point"),
        ("walls: []\n", "no walls or boxes"),
        ("walls:\n  - {points: [[0, 0], [1, 1]]}\nstairs: 3\n", "unknown keys"),
        (
            "walls:\n  - {points: [[0, 0], [1, 1]]}\n"
            "doors:\n  - {from: [0, 0], to: [1, 0], schedule: [{t: 5}, {t: 1}]}\n",
            "times must increase",
        ),
        (
            "walls:\n  - {points: [[0, 0], [1, 1]]}\n"
            "floor:\n  - {center: [1, 1], size: [2, -1], slip: 3}\n",
            r"floor\[0\]: 'size' must be positive",
        ),
    ],
)
def test_bad_world_files_name_the_problem(body: str, match: str) -> None:
    with pytest.raises(WorldError, match=match):
        world(body)


def test_bad_world_specs(tmp_path: Path) -> None:
    with pytest.raises(WorldError, match="format"):
        world_from_text("name: x\n", origin="x.yaml")
    with pytest.raises(WorldError, match="not valid YAML"):
        world_from_text("a: [1,\n", origin="x.yaml")
    with pytest.raises(WorldError, match=r"Unknown world 'nowhere'.*bundled"):
        load_world("nowhere")
    with pytest.raises(WorldError, match="does not exist"):
        load_world(tmp_path / "missing.yaml")
    with pytest.raises(WorldError, match="seed must be an integer"):
        load_world("office:abc")


@pytest.mark.parametrize("degrees", [30.0, -90.0])
def test_a_turned_world_is_the_same_building_turned(degrees: float) -> None:
    from thrunmap.sim.world import world_variant

    world = load_world("door")
    turned = world_variant(world, turn_deg=degrees)
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    rng = np.random.default_rng(0)
    x0, y0, x1, y1 = world.bounds()
    for x, y in zip(rng.uniform(x0, x1, 40), rng.uniform(y0, y1, 40), strict=True):
        for t in (0.0, 30.0, 90.0):  # doors open and shut on their schedules alike
            assert turned.obstacles(t).distance(c * x - s * y, s * x + c * y) == pytest.approx(
                world.obstacles(t).distance(x, y), abs=1e-9
            )
    start, moved = world.start, turned.start
    assert (moved.x, moved.y) == pytest.approx(
        (c * start.x - s * start.y, s * start.x + c * start.y)
    )
    assert math.remainder(
        moved.theta - start.theta - math.radians(degrees), math.tau
    ) == pytest.approx(0.0, abs=1e-12)
    # the attached text says what was simulated
    assert world_from_text(turned.source).obstacles(0.0).distance(
        moved.x, moved.y
    ) == pytest.approx(world.obstacles(0.0).distance(start.x, start.y))
