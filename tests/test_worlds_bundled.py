"""The bundled worlds and the procedural office generator meet their design targets."""

from __future__ import annotations

from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage

from thrunmap.errors import WorldError
from thrunmap.geometry import GridSpec
from thrunmap.sim.generator import office_world
from thrunmap.sim.raster import cspace_grid, distance_field, grid_stats, world_grid_spec
from thrunmap.sim.world import World, world_from_text
from thrunmap.sim.worlds import bundled_world_names, load_world

# name: (resolution, free-cell range or None, cycle range)
TARGETS: dict[str, tuple[float, tuple[int, int] | None, tuple[int, int]]] = {
    "map1": (0.15, (25_000, 29_000), (7, 9)),
    "map2": (0.10, (19_000, 22_000), (0, 0)),
    "map3": (0.15, (18_000, 20_500), (1, 1)),
    "loop": (0.15, None, (1, 1)),
    "campus": (0.15, None, (3, 40)),
    "door": (0.10, None, (1, 1)),
}
FOUR = ndimage.generate_binary_structure(2, 1)


def clearance(world: World, x: float, y: float, t: float = 0.0) -> float:
    """Exact distance from (x, y) to the nearest obstacle at time ``t`` (capped at 1 m)."""
    tiny = 1e-4
    spec = GridSpec(tiny, x - tiny / 2, y - tiny / 2, 1, 1)
    return float(distance_field(spec, world.obstacles(t), max_distance=1.0)[0, 0])


def start_component(
    world: World, res: float, t: float = 0.0
) -> tuple[GridSpec, np.ndarray, np.ndarray]:
    """Grid spec, C-space free mask and the mask of the free component holding the start."""
    spec = world_grid_spec(world, res)
    free = ~cspace_grid(world, spec, t=t)
    labels, _ = ndimage.label(free, structure=FOUR)
    r, c = spec.cell_from_point(world.start.x, world.start.y)
    assert labels[r, c] > 0, "start cell is not free"
    return spec, free, labels == labels[r, c]


def test_all_bundled_worlds_present() -> None:
    assert set(TARGETS) <= set(bundled_world_names())


@pytest.mark.parametrize("name", sorted(TARGETS))
def test_bundled_world_stats(name: str) -> None:
    world = load_world(name)
    assert world.name == name
    assert world.description.strip()
    res, free_range, (cmin, cmax) = TARGETS[name]
    stats = grid_stats(world, res)
    if free_range is not None:
        assert free_range[0] <= stats.free_cells <= free_range[1], stats
    assert cmin <= stats.cycles <= cmax, stats
    # the robot starts in free C-space, with some room to spare
    assert clearance(world, world.start.x, world.start.y) > world.robot_radius + 0.05


@pytest.mark.parametrize("name", sorted(TARGETS))
def test_people_walk_in_free_space(name: str) -> None:
    world = load_world(name)
    for person in world.people:
        pts = list(person.waypoints) + ([person.waypoints[0]] if person.loop else [])
        for (ax, ay), (bx, by) in pairwise(pts):
            for s in np.linspace(0.0, 1.0, 25):
                x, y = ax + s * (bx - ax), ay + s * (by - ay)
                assert clearance(world, x, y) > person.radius, (name, x, y)


def test_loop_is_a_60_by_20_corridor_loop() -> None:
    world = load_world("loop")
    xmin, ymin, xmax, ymax = world.bounds()
    assert 59.0 <= xmax - xmin <= 63.0 and 19.0 <= ymax - ymin <= 23.0
    _, _, reach = start_component(world, 0.15)
    # a narrow band: the free C-space is far smaller than the enclosed area
    assert reach.sum() * 0.15**2 < 0.25 * (xmax - xmin) * (ymax - ymin)


def test_campus_is_large_and_cheap() -> None:
    world = load_world("campus")
    xmin, ymin, xmax, ymax = world.bounds()
    assert 100.0 <= xmax - xmin <= 110.0 and 58.0 <= ymax - ymin <= 68.0
    assert len(world.static) < 1500


def test_door_world_has_a_second_route() -> None:
    world = load_world("door")
    assert len(world.doors) == 1
    door = world.doors[0]
    assert door.is_open(0.0) and not door.is_open(200.0)
    assert abs(np.hypot(door.b[0] - door.a[0], door.b[1] - door.a[1]) - 1.0) < 0.05
    mid = ((door.a[0] + door.b[0]) / 2, (door.a[1] + door.b[1]) / 2)
    res = 0.10
    spec = world_grid_spec(world, res)
    r, c = spec.cell_from_point(*mid)
    assert not cspace_grid(world, spec, t=0.0)[r, c]
    assert cspace_grid(world, spec, t=200.0)[r, c]
    # the corridor's far end is reachable from the lab both with the door open and closed
    far = spec.cell_from_point(11.0, 7.0)
    for t in (0.0, 200.0):
        _, _, reach = start_component(world, res, t=t)
        assert reach[far], t
    # and the door was a shortcut: closing it makes the corridor side of the door farther
    near = spec.cell_from_point(mid[0], mid[1] + 0.6)
    d_open = _steps(world, spec, near, 0.0)
    d_closed = _steps(world, spec, near, 200.0)
    assert d_closed > d_open + 50


def _steps(world: World, spec: GridSpec, goal: tuple[int, int], t: float) -> int:
    """4-connected steps from the start cell to ``goal`` through free C-space at ``t``."""
    free = ~cspace_grid(world, spec, t=t)
    frontier = np.zeros_like(free)
    frontier[spec.cell_from_point(world.start.x, world.start.y)] = True
    seen = frontier.copy()
    for step in range(1, free.size):
        frontier = ndimage.binary_dilation(frontier, FOUR) & free & ~seen
        if not frontier.any():
            break
        seen |= frontier
        if frontier[goal]:
            return step
    raise AssertionError("goal unreachable")


# ---------------------------------------------------------------------------- generator
def test_office_is_deterministic_and_seeded() -> None:
    a, b = office_world(3), office_world(3)
    assert a.source == b.source and a.name == "office:3"
    assert office_world(4).source != a.source
    assert load_world("office:3").source == a.source
    again = world_from_text(a.source, origin="again")
    np.testing.assert_array_equal(again.static.centre, a.static.centre)
    np.testing.assert_array_equal(again.static.half, a.static.half)
    with pytest.raises(WorldError, match="seed"):
        load_world("office:-1")


@pytest.mark.parametrize("seed", range(10))
def test_office_everything_reachable(seed: int) -> None:
    world = office_world(seed)
    xmin, ymin, xmax, ymax = world.bounds()
    assert 15.0 <= xmax - xmin <= 36.0 or 15.0 <= ymax - ymin <= 36.0
    assert clearance(world, world.start.x, world.start.y) > world.robot_radius + 0.05
    spec, free, reach = start_component(world, 0.15)
    xs, ys = spec.cell_centres()
    inside = (xs > xmin + 0.2) & (xs < xmax - 0.2) & (ys > ymin + 0.2) & (ys < ymax - 0.2)
    # every free cell inside the outline, less small pockets behind furniture, is reachable
    assert reach[inside & free].mean() > 0.98
    # and no room is closed off: no free component inside holds more than a few cells
    labels, n = ndimage.label(free & inside & ~reach, structure=FOUR)
    if n:
        assert np.bincount(labels.ravel())[1:].max() * 0.15**2 < 0.5


@pytest.mark.parametrize("seed", range(10))
def test_office_cycles_flag(seed: int) -> None:
    assert grid_stats(office_world(seed, cycles=True), 0.2).cycles >= 1
    assert grid_stats(office_world(seed, cycles=False), 0.2).cycles == 0


def test_a_folder_named_like_a_bundled_world_does_not_hide_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """`--world campus` in a folder that holds a folder 'campus' (a run's outputs) loads the
    bundled world; any other folder is a clear error."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "map1").mkdir()
    (tmp_path / "runs").mkdir()
    assert load_world("map1").name == "map1"
    with pytest.raises(WorldError, match="is a folder"):
        load_world("runs")
