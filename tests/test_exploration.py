from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from scipy import ndimage

from tests.conftest import DOOR, ROOMS
from thrunmap.errors import ThrunmapError
from thrunmap.exploration import ExploreDriver, GoalDriver, MappingDriver
from thrunmap.pipeline.explore import (
    DriveOptions,
    DriverReport,
    TruthWatch,
    driver_report,
    make_driver,
)
from thrunmap.planning.grid import ValueIteration, descend_path
from thrunmap.sim.simulator import SimConfig, SimSummary, run_simulation
from thrunmap.sim.world import World, world_from_text, world_variant
from thrunmap_cli.main import main


def _run(
    world_text: str, options: DriveOptions, *, seed: int = 2, duration: float = 600.0
) -> tuple[TruthWatch, MappingDriver, SimSummary, DriverReport]:
    world = world_from_text(world_text, origin="test.yaml")
    return _run_world(world, options, seed=seed, duration=duration)


def _run_world(
    world: World, options: DriveOptions, *, seed: int = 2, duration: float = 600.0
) -> tuple[TruthWatch, MappingDriver, SimSummary, DriverReport]:
    """The run's truth watch, its driver, the simulator's summary and the report."""
    config = SimConfig(seed=seed, duration=duration)
    driver = make_driver(world, config, options)
    watch = TruthWatch(world, driver)
    summary = run_simulation(world, config, lambda rec: None, driver=watch)
    return watch, driver, summary, driver_report(watch)


def test_exploration_covers_a_small_world_and_stops_by_itself() -> None:
    _, driver, summary, report = _run(ROOMS, DriveOptions(compare_planners=True))
    assert isinstance(driver, ExploreDriver)
    assert report.finished is True
    assert summary.duration < 600.0  # it ended because nothing was left, not by the limit
    assert report.coverage > 0.97
    assert report.value_updates >= report.goals > 3
    # Coverage over time never falls and ends where the final figure is.
    shares = [f for _, f in report.coverage_series]
    assert shares == sorted(shares) and shares[-1] == pytest.approx(report.coverage, abs=0.02)
    # Every update was also done the four other ways, and the paper's value iteration (the
    # selective reset, from scratch, with and without the box) agreed with the robot's exact
    # search each time (the driver raises otherwise).
    assert set(report.planner) == {"exact", "reset+box", "reset", "scratch+box", "scratch"}
    assert report.planner["exact"].updates == report.value_updates - 1
    assert report.planner["reset+box"].updates == report.value_updates - 1


def test_exploration_skips_what_it_cannot_learn_and_ends_sooner() -> None:
    # Unexplored cells beyond the outer wall (the map's margin), cells the robot had within
    # 2 m that the sonar still said nothing of, and unexplored cells off the frontier are not
    # goals: the same coverage in well under half the time of chasing every unexplored cell
    # of the grid (the paper's V = 0 on every unexplored cell) but those it stood on.
    world = world_from_text(ROOMS, origin="test.yaml")
    watch, driver, summary, report = _run_world(world, DriveOptions())
    assert isinstance(driver, ExploreDriver)
    assert not driver.area.all() and driver.area.any()
    plain_world = world_from_text(ROOMS, origin="test.yaml")
    config = SimConfig(seed=2, duration=600.0)
    plain = make_driver(plain_world, config, DriveOptions())
    assert isinstance(plain, ExploreDriver)
    # Every unexplored cell it can reach, but not the cells it has stood on: the robot knows
    # those are free, and a robot standing on its own goal would stop at once.
    plain._goals = (  # type: ignore[method-assign]
        lambda explored, passable, p: ~explored & passable & ~plain._traversed
    )
    plain_watch = TruthWatch(plain_world, plain)
    plain_summary = run_simulation(plain_world, config, lambda rec: None, driver=plain_watch)
    plain_report = driver_report(plain_watch)
    assert report.finished and plain_report.finished
    assert report.coverage > 0.97 and plain_report.coverage > 0.97
    assert summary.duration < 0.5 * plain_summary.duration
    # What it gave up on holds no free C-space the robot would fit in: a stray unexplored
    # cell in the open (1 % of the free cells at most; the network's single scans say little
    # of a cell, so a few stay unsaid) is not worth the trip.
    dropped = ~driver.grid.explored & (driver._looked | ~driver.area)
    assert dropped.any() and (dropped & watch.free).sum() <= 0.01 * watch.free.sum()
    assert driver._disc is not None
    left = ndimage.binary_opening(~driver.grid.explored & watch.free, structure=driver._disc)
    assert not left.any()


def test_the_trail_is_four_connected_and_never_left_out() -> None:
    # Where the robot has been stays passable whatever the map says, and the trail is
    # 4-connected: value iteration does not cut corners, so a diagonal trail
    # through a doorway the map holds for closed would leave the robot shut in.
    _, driver, _, _ = _run(ROOMS, DriveOptions(), duration=10.0)
    trail = driver._traversed
    assert trail.sum() > 20
    _, pieces = ndimage.label(trail)  # 4-connectivity
    assert pieces == 1
    shape = driver.grid.spec.shape
    driver.grid.set_log_odds(np.full(shape, 500.0), np.ones(shape, dtype=bool))  # all walls
    passable, _, _ = driver.planning_maps()
    assert passable[trail].all() and not passable[~trail].any()


def test_exploration_value_function_has_no_local_minima() -> None:
    # The map after 8 s of exploring (of about 17): steepest descent from every cell with a
    # finite value must end at an unexplored cell (V = 0), never stall on the way.
    _, driver, _, _ = _run(ROOMS, DriveOptions(), duration=8.0)
    passable, goals, weight = driver.planning_maps()
    vi = ValueIteration(passable, goals, weight=weight)
    vi.solve()
    finite = np.argwhere(np.isfinite(vi.values) & ~goals)
    assert len(finite) > 500
    for r, c in finite[:: max(1, len(finite) // 400)]:
        path = descend_path(vi.values, passable, (int(r), int(c)), weight)
        end = path[-1]
        assert vi.values[end] == 0.0 and goals[end], (r, c)
        values = [vi.values[p] for p in path]
        assert all(b < a for a, b in itertools.pairwise(values))


def test_exploration_with_estimated_poses_tracks_itself() -> None:
    _, driver, _, report = _run(ROOMS, DriveOptions(poses="estimated"))
    assert driver.tracker is not None
    assert report.finished and report.coverage > 0.95
    assert report.position_error is not None
    assert report.position_error.rmse < 0.3
    assert report.position_error.max < 0.6


def test_goal_navigation_reaches_the_goal_through_unknown_space() -> None:
    watch, driver, summary, report = _run(DOOR, DriveOptions(mode="goal", goal=(8.0, 1.5)))
    assert isinstance(driver, GoalDriver) and report.reached
    truth = watch.truths[-1]
    assert math.hypot(truth.x - 8.0, truth.y - 1.5) < 0.5
    # The way through the open door: about 6 m, far shorter than round by the top.
    assert summary.distance < 9.0


def test_navigation_through_the_bundled_door_world_with_the_door_open() -> None:
    # The door experiment's first leg (docs/dynamic.md): straight through the open door. With
    # the "walls" integration and the network trained scan by scan, the free evidence stopped
    # at the door cells the wide cone first called occupied, and the open door stayed closed
    # in the robot's map; the network trained on integrated maps no longer calls them
    # occupied from afar, and both integrations go through.
    from thrunmap.sim.worlds import load_world

    world = world_variant(load_world("door"), doors="open")
    goal = DriveOptions(mode="goal", goal=(3.0, 7.2))
    _, driver, summary, report = _run_world(world, goal, seed=1, duration=60.0)
    assert driver.grid.free_stop is None  # the paper's integration
    assert report.reached and summary.distance < 10.0
    walls = DriveOptions(mode="goal", goal=(3.0, 7.2), integration="walls")
    _, _, walls_summary, through = _run_world(world, walls, seed=1, duration=60.0)
    assert through.reached and walls_summary.distance < 10.0


def _true_map(world: World, folder: Path, strength: float = 50.0) -> None:
    """A map folder holding the world as a long run would leave it: +strength log-odds on
    obstacles, -strength on free cells."""
    from thrunmap.mapping.occupancy import OccupancyGrid
    from thrunmap.pipeline._files import write_map_folder
    from thrunmap.render import render_map
    from thrunmap.sim.raster import obstacle_grid, world_grid_spec

    spec = world_grid_spec(world, 0.15)
    grid = OccupancyGrid(spec)
    occupied = obstacle_grid(world, spec)
    grid.set_log_odds(np.where(occupied, strength, -strength), np.ones(spec.shape, dtype=bool))
    picture = render_map(grid.probabilities, grid.explored)
    write_map_folder(folder, grid, {}, picture, None, force=False)


def test_closed_door_is_learnt_and_the_robot_goes_round(tmp_path: Path) -> None:
    open_world = world_variant(world_from_text(DOOR, origin="d.yaml"), doors="open")
    closed = world_variant(open_world, doors="closed")

    def closed_run(strength: float, gamma: float = 1.0) -> tuple[float, DriverReport]:
        folder = tmp_path / f"map{strength}"
        if not folder.exists():
            _true_map(open_world, folder, strength)
        options = DriveOptions(mode="goal", goal=(8.0, 1.5), init_map=folder, gamma=gamma)
        _, _, summary, report = _run_world(closed, options)
        assert report.reached and report.doors["door0"].open_at_start is False
        return summary.distance, report

    # With the door open, the map's way is the true one: straight through the door.
    _true_map(open_world, tmp_path / "map300", 300.0)
    goal = DriveOptions(mode="goal", goal=(8.0, 1.5), init_map=tmp_path / "map300")
    _, _, before, report = _run_world(open_world, goal)
    assert report.reached and report.holds == 0 and before.distance < 8.0
    # Closed: the robot comes to the door, waits while its map learns the door is shut (the
    # door's cells cross P = 0.5), then goes round by the top. The more evidence the map
    # had for the open door, the more scans that takes; the decay shortens it.
    distance, strong = closed_run(300.0)
    _, weak = closed_run(30.0)
    _, decayed = closed_run(300.0, gamma=0.98)
    scans: dict[str, int] = {}
    for name, r in (("strong", strong), ("weak", weak), ("decayed", decayed)):
        closed_at = r.doors["door0"].closed_in_map_scan
        assert closed_at is not None, name
        scans[name] = closed_at
    assert strong.holds > 0
    assert distance > before.distance + 6.0
    assert scans["weak"] < scans["strong"] and scans["decayed"] < scans["strong"], scans


def test_bad_goals_and_starts_are_clear_errors() -> None:
    world = world_from_text(DOOR, origin="d.yaml")
    config = SimConfig(seed=1)
    with pytest.raises(ThrunmapError, match=r"in an obstacle.*nearest reachable point"):
        make_driver(world, config, DriveOptions(mode="goal", goal=(5.0, 4.0)))
    with pytest.raises(ThrunmapError, match="outside world"):
        make_driver(world, config, DriveOptions(mode="goal", goal=(50.0, 4.0)))
    boxed = world_from_text(
        DOOR.replace(
            "doors:",
            "  - {points: [[7, 5], [9, 5], [9, 7.5], [7, 7.5]], closed: true, thickness: 0.1}\n"
            "doors:",
        ),
        origin="boxed.yaml",
    )
    with pytest.raises(ThrunmapError, match="cannot be reached from the start"):
        make_driver(boxed, config, DriveOptions(mode="goal", goal=(8.0, 6.2)))
    # A start inside a wall is refused when the world is read, before any driver is made.
    with pytest.raises(ThrunmapError, match=r"stuck\.yaml: robot: the start .* free space"):
        world_from_text(DOOR.replace("{x: 2.0, y: 1.5", "{x: 5.0, y: 4.0"), origin="stuck.yaml")


def test_deprecated_simulate_explore_and_goal_from_the_command_line(tmp_path: Path) -> None:
    world = tmp_path / "rooms.yaml"
    world.write_text(ROOMS)
    log = tmp_path / "explore.mcap"
    png = tmp_path / "fig12.png"
    result = CliRunner().invoke(
        main,
        [
            "simulate",
            "--world",
            str(world),
            "--explore",
            "--out",
            str(log),
            "--png",
            str(png),
            "--map-out",
            str(tmp_path / "own"),
            "--json",
        ],
    )
    assert result.exit_code == 0, result.output
    assert "deprecated" in result.stderr and "thrunmap explore" in result.stderr
    report = json.loads(result.stdout)["exploration"]
    assert report["finished"] and png.stat().st_size > 0
    assert (tmp_path / "own" / "map.yaml").exists()
    # Every stage reads the log.
    grid = CliRunner().invoke(
        main, ["build-grid", str(log), "--poses", "truth", "--out", str(tmp_path / "m"), "--json"]
    )
    assert grid.exit_code == 0, grid.output
    # Point-to-point from the explored map.
    goal = CliRunner().invoke(
        main,
        [
            "simulate",
            "--world",
            str(world),
            "--goal",
            "8,4.5",
            "--init-map",
            str(tmp_path / "own"),
            "--out",
            str(tmp_path / "goal.mcap"),
            "--json",
        ],
    )
    assert goal.exit_code == 0, goal.output
    assert "thrunmap navigate" in goal.stderr
    assert json.loads(goal.stdout)["navigation"]["reached"] is True


@pytest.mark.parametrize(
    ("args", "code", "text"),
    [
        (["--explore", "--no-sonar", "--laser", "180"], 1, "sonar"),
        (["--goal", "5,1"], 1, "in an obstacle"),
        (["--goal", "nowhere"], 2, "X,Y"),
        (["--explore", "--goal", "8,4"], 2, "exclude each other"),
        (["--poses", "estimated"], 2, "add --explore or --goal"),
        (["--explore", "--png", "x.jpg"], 2, "must end in .png"),
    ],
)
def test_simulate_bad_driver_options(tmp_path: Path, args: list[str], code: int, text: str) -> None:
    world = tmp_path / "rooms.yaml"
    world.write_text(ROOMS)
    result = CliRunner().invoke(
        main, ["simulate", "--world", str(world), "--out", str(tmp_path / "x.mcap"), *args]
    )
    assert result.exit_code == code, result.output
    assert text in result.output
    assert not (tmp_path / "x.mcap").exists()


def _corridor_and_room() -> ExploreDriver:
    """A robot's map of a corridor (rows 5-15, explored free) under a wall (rows 16-17)
    with a doorway (columns 18-23, unexplored) into an unexplored room (rows 18-39), and a
    band two cells thick left unexplored along the corridor's other wall (rows 3-4 beside
    rows 0-2), of which one is clear of the wall by the robot's radius."""
    from thrunmap.geometry import GridSpec, Pose
    from thrunmap.sensing.network import SonarNetwork

    spec = GridSpec(origin_x=0.0, origin_y=0.0, resolution=0.15, rows=40, cols=40)
    net = SonarNetwork.load(count=24, resolution=0.15)
    driver = ExploreDriver(spec, net, start=Pose(3.0, 1.5, 0.0))
    log_odds = np.zeros(spec.shape)
    explored = np.zeros(spec.shape, dtype=bool)
    log_odds[5:16] = -5.0
    explored[5:16] = True
    log_odds[16:18] = log_odds[0:3] = 100.0
    explored[16:18] = explored[0:3] = True
    explored[16:18, 18:24] = False
    log_odds[16:18, 18:24] = 0.0
    driver.grid.set_log_odds(log_odds, explored)
    return driver


def test_exploration_goals_are_the_frontier_where_the_robot_fits() -> None:
    driver = _corridor_and_room()
    _, goals, _ = driver.planning_maps()
    # The doorway's unexplored cells next to the corridor are the goals (those the robot's
    # disc clears of the wall's ends) ...
    assert goals[16, 19:23].all()
    # ... not the room beyond the wall (reached through the doorway, not through the wall),
    # nor the unexplored band along the other wall (too thin for the robot).
    assert not goals[18:, :].any()
    assert not goals[4].any()
    assert goals.sum() == goals[16:18, 18:24].sum()
