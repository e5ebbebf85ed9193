"""Stages around logs and sensor models: simulate, train-net, interpret."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from ..errors import ThrunmapError
from ..exploration.drivers import GoalDriver, MappingDriver
from ..io.logs import LogReader, LogWriter, OdomRecord, ScanRecord, TopicNames
from ..sensing.sensor_model import (
    ClassicSonarModel,
    Interpreter,
    LaserBeamModel,
    LocalGrid,
    SonarNetwork,
)
from ..sim.simulator import SimConfig, SimSummary, run_simulation
from ..sim.world import World
from ..sim.worlds import load_world
from .sensors import check_sonar_layout

if TYPE_CHECKING:
    from ..sensing.training import TrainConfig, TrainReport


def simulate_to_log(
    world: str | Path | World,
    out: Path,
    config: SimConfig,
    *,
    progress: Callable[[float], None] | None = None,
    driver: Any = None,
) -> tuple[World, SimSummary, int]:
    """Simulate a run in ``world`` and write it to ``out`` (MCAP, via ``out.part``); with
    ``driver`` (for example an ExploreDriver) it chooses the goals instead of the tour.

    Returns the world, the run's summary and the number of messages written.
    """
    w = world if isinstance(world, World) else load_world(world)
    with LogWriter(out, metadata=config.metadata(w), world_text=w.source) as writer:
        summary = run_simulation(w, config, writer.write, driver=driver, progress=progress)
    return w, summary, writer.count


@dataclass(frozen=True)
class DriveOptions:
    """How a mapping robot drives itself (``simulate --explore`` or ``--goal``): its map's
    resolution and decay, true or estimated poses, an initial map, and whether to time the
    other ways of re-planning beside the one it uses."""

    mode: Literal["explore", "goal"] = "explore"
    goal: tuple[float, float] | None = None
    poses: Literal["truth", "estimated"] = "truth"
    gamma: float = 0.9999
    resolution: float = 0.15
    init_map: Path | None = None
    compare_planners: bool = False


def make_driver(world: World, config: SimConfig, options: DriveOptions) -> MappingDriver:
    """A driver for ``world``: its map covers the world's extent (the only thing it is told
    of the world) and interprets the ring the config simulates. Checks the start and the goal
    against the world, with one-line errors."""
    from ..exploration.drivers import ExploreDriver, GoalDriver, init_log_odds
    from ..mapping.occupancy import read_map
    from ..sim.raster import cspace_grid, reachable_free, world_grid_spec

    if config.sonar is None:
        raise ThrunmapError("A mapping robot maps with the sonar; leave out --no-sonar.")
    spec = world_grid_spec(world, options.resolution)
    # Evaluation and input checks only: the driver itself never sees these masks' source.
    free = reachable_free(world, spec)
    start = world.start
    if free.sum() < 10:
        raise ThrunmapError(
            f"World '{world.name}': the robot (radius {world.robot_radius:g} m) has no free "
            f"space around its start ({start.x:g}, {start.y:g}); move robot.start into the open."
        )
    init = None
    if options.init_map is not None:
        init = init_log_odds(read_map(options.init_map), spec)
    net = SonarNetwork.load(count=config.sonar.count, resolution=options.resolution)
    common: dict[str, Any] = {
        "start": start,
        "poses": options.poses,
        "gamma": options.gamma,
        "init": init,
        "compare_planners": options.compare_planners,
        "evaluate": free,
        "radius": world.robot_radius,
    }
    driver: MappingDriver
    if options.mode == "goal":
        if options.goal is None:
            raise ThrunmapError("Point-to-point navigation needs a goal (--goal X,Y).")
        gx, gy = options.goal
        r, c = spec.cell_from_point(gx, gy)
        if not spec.contains(r, c):
            x0, y0, x1, y1 = world.bounds()
            raise ThrunmapError(
                f"Goal ({gx:g}, {gy:g}) is outside world '{world.name}' "
                f"(x {x0:g}..{x1:g}, y {y0:g}..{y1:g})."
            )
        if not free[r, c]:
            blocked = cspace_grid(world, spec)[r, c]
            rr, cc = np.nonzero(free)
            k = int(np.argmin((rr - r) ** 2 + (cc - c) ** 2))
            nx, ny = spec.point_from_cell(int(rr[k]), int(cc[k]))
            why = (
                "is in an obstacle (or closer to one than the robot's radius)"
                if blocked
                else "cannot be reached from the start"
            )
            raise ThrunmapError(
                f"Goal ({gx:g}, {gy:g}) {why}; the nearest reachable point is ({nx:.2f}, {ny:.2f})."
            )
        driver = GoalDriver(spec, net, (gx, gy), **common)
    else:
        # The robot is told the extent of the region to explore (its map's extent less the
        # margin): the cells beyond the outer wall are not worth a trip.
        x0, y0, x1, y1 = world.bounds()
        cx, cy = spec.cell_centres()
        area = (cx >= x0) & (cx <= x1) & (cy >= y0) & (cy <= y1)
        driver = ExploreDriver(spec, net, area=area, **common)
    for i, door in enumerate(world.doors):
        n = max(2, math.ceil(math.dist(door.a, door.b) / (spec.resolution / 4)))
        xs = np.linspace(door.a[0], door.b[0], n)
        ys = np.linspace(door.a[1], door.b[1], n)
        cells = sorted({driver.cell_of(float(x), float(y)) for x, y in zip(xs, ys, strict=True)})
        rows = np.array([rc[0] for rc in cells], dtype=np.intp)
        cols = np.array([rc[1] for rc in cells], dtype=np.intp)
        driver.watch_cells[f"door{i}"] = (rows, cols)
    return driver


def driver_report(world: World, driver: MappingDriver, threshold: float = 0.5) -> dict[str, Any]:
    """What a mapping run did: coverage of the ground-truth free C-space by the robot's map
    (final and over time), whether it finished, goals and planning cost, the position error
    when it tracked its own pose, and when each door's cells crossed ``threshold``."""
    assert driver.evaluate is not None
    free = driver.evaluate
    total = max(int(free.sum()), 1)
    covered = int((driver.grid.explored & free).sum())
    s = driver.stats
    series = [(t, n / total) for t, _, n in s.coverage]
    reached = {}
    for share in (0.5, 0.9, 0.99):
        first = next((t for t, f in series if f >= share), None)
        reached[f"{round(share * 100)}%"] = first
    out: dict[str, Any] = {
        "mode": "goal" if isinstance(driver, GoalDriver) else "explore",
        "poses": driver.poses,
        "gamma": driver.grid.gamma,
        "coverage": covered / total,
        "coverage_reached_at": reached,
        "coverage_series": [[round(t, 2), round(f, 5)] for t, f in series],
        "finished": s.finished,
        "goals": s.goals,
        "holds": s.holds,
        "value_updates": s.updates,
        "backups": s.backups,
        "cells_reset": s.resets,
        "scans": s.scans,
    }
    if isinstance(driver, GoalDriver):
        out["goal"] = list(driver.goal)
        out["reached"] = driver.reached
        out["unreachable"] = s.unreachable
    if driver.tracker is not None and s.truths:
        err = np.array(
            [math.hypot(e.x - t.x, e.y - t.y) for e, t in zip(s.estimates, s.truths, strict=True)]
        )
        out["position_error"] = {
            "rmse": float(np.sqrt(np.mean(err**2))),
            "max": float(err.max()),
            "final": float(err[-1]),
            "diverged": driver.tracker.result.diverged,
        }
    if s.planner:
        out["planner"] = {name: cost.summary() for name, cost in s.planner.items()}
    doors = {}
    for i, door in enumerate(world.doors):
        history = s.watch.get(f"door{i}", [])
        centre = ((door.a[0] + door.b[0]) / 2, (door.a[1] + door.b[1]) / 2)
        seen = next(
            (n + 1 for n, p in enumerate(s.truths) if math.dist((p.x, p.y), centre) < 3.0), None
        )
        doors[f"door{i}"] = {
            "open_at_start": door.is_open(0.0),
            "first_within_3m_scan": seen,
            "first_cell_occupied_scan": next(
                (n for n, _, hi, _ in history if hi >= threshold), None
            ),
            "closed_in_map_scan": next((n for n, _, _, cut in history if cut), None),
            "all_cells_occupied_scan": next(
                (n for n, lo, _, _ in history if lo >= threshold), None
            ),
            "final_min_p": history[-1][1] if history else None,
            "final_max_p": history[-1][2] if history else None,
        }
    if doors:
        out["doors"] = doors
    return out


def write_driver_outputs(
    world: World,
    driver: MappingDriver,
    *,
    map_out: Path | None,
    png: Path | None,
    force: bool,
) -> None:
    """The robot's own map as a map folder (build-grid's files, ``--init-map`` reads it) and
    the picture of [Thr98] Fig. 12: the value function mid-run and the path over the map."""
    from ..render import atomic_save_image, render_exploration, render_map
    from ._files import write_map_folder

    s = driver.stats
    true_xy = np.array([[p.x, p.y] for p in s.truths]).reshape(-1, 2)
    est_xy = np.array([[p.x, p.y] for p in s.estimates]).reshape(-1, 2)
    if map_out is not None:
        metadata = {
            "source": "thrunmap simulate",
            "world": world.name,
            "poses": driver.poses,
            "gamma": driver.grid.gamma,
            "scans": s.scans,
        }
        picture = render_map(
            driver.grid.probabilities, driver.grid.explored, path_xy=est_xy, spec=driver.grid.spec
        )
        write_map_folder(map_out, driver.grid, metadata, picture, None, force=force)
    if png is not None:
        snap = driver.snapshots[len(driver.snapshots) // 3] if driver.snapshots else None
        atomic_save_image(
            render_exploration(
                snap,
                driver.grid.probabilities,
                driver.grid.explored,
                driver.grid.spec,
                true_xy=true_xy,
                est_xy=est_xy if driver.tracker is not None else None,
            ),
            png,
        )


def train_model(
    config: TrainConfig,
    out: Path,
    *,
    progress: Callable[[str, float, float], None] | None = None,
) -> tuple[TrainReport, Path, Path]:
    """Train the sonar network, write the model to ``out`` and its report beside it
    (``OUT.report.json`` and ``OUT.report.txt``). Returns the report and the two report paths."""
    from ..sensing.training import train_network

    model, report = train_network(config, progress=progress)
    model.save(out)
    base = out.with_suffix("")
    json_path = base.with_name(base.name + ".report.json")
    text_path = base.with_name(base.name + ".report.txt")
    _write_text(json_path, json.dumps(report.as_dict(), indent=2, sort_keys=True) + "\n")
    _write_text(text_path, report.summary() + "\n")
    return report, json_path, text_path


def _write_text(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(text)
    os.replace(tmp, path)


def interpret_log(
    log: Path,
    scans: Sequence[int],
    out: Path,
    *,
    model: Path | None = None,
    resolution: float = 0.15,
    sensor: str = "sonar",
    topics: TopicNames | None = None,
) -> dict[str, Any]:
    """Render chosen scans of a log and their interpretations side by side, like [Thr98]
    Fig. 3: the scan from above, then the local occupancy maps (network and classic for sonar,
    the beam model for laser). Returns what was drawn."""
    from ..render import atomic_save_image, render_interpretation_sheet, render_scan_panel

    reader = LogReader(log, topics or TopicNames())
    topic = reader.topics.sonar if sensor == "sonar" else reader.topics.laser
    reader.require(topic, "sensor_msgs/msg/LaserScan", option=f"--{sensor}-topic", what=sensor)
    wanted = set(scans)
    found: dict[int, ScanRecord] = {}
    truth: list[OdomRecord] = []
    n = 0
    for rec in reader.records(include=(sensor, "truth")):
        if isinstance(rec, ScanRecord):
            if n in wanted:
                found[n] = rec
            n += 1
        elif isinstance(rec, OdomRecord):
            truth.append(rec)
    missing = sorted(wanted - set(found))
    if missing:
        raise ThrunmapError(
            f"Log '{log}' has {n} {sensor} scans (0..{n - 1}); scan {missing[0]} is out of range."
        )
    first = found[scans[0]]
    interpreters: dict[str, Interpreter]
    if sensor == "sonar":
        count = len(first.ranges)
        net = SonarNetwork.load(model, resolution=resolution, count=count)
        check_sonar_layout(log, first, net)
        interpreters = {
            "network": net,
            "classic": ClassicSonarModel(
                count=count, max_range=net.max_range, resolution=resolution
            ),
        }
        max_range = net.max_range
    else:
        interpreters = {
            "beam model": LaserBeamModel(
                first.angle_min,
                first.angle_increment,
                len(first.ranges),
                max_range=first.range_max,
                resolution=resolution,
            )
        }
        max_range = min(first.range_max, 8.0)
    grid = next(iter(interpreters.values())).grid
    world_text = reader.world_text()
    columns = []
    for index in scans:
        scan = found[index]
        window = _true_window(world_text, truth, scan.t, grid) if world_text else None
        column: list[tuple[str, Any]] = [
            (
                f"scan {index} (t = {scan.t:.1f} s)",
                render_scan_panel(
                    scan.ranges,
                    scan.angles,
                    max_range=max_range,
                    size=grid.size,
                    resolution=resolution,
                    truth=window,
                ),
            )
        ]
        for name, interp in interpreters.items():
            column.append((name, interp.local_maps(scan.ranges[None, :])[0]))
        columns.append(column)
    atomic_save_image(render_interpretation_sheet(columns), out)
    return {
        "log": str(log),
        "scans": list(scans),
        "png": str(out),
        "sensor": sensor,
        "interpreters": list(interpreters),
        "resolution": resolution,
    }


def _true_window(world_text: str, truth: list[OdomRecord], t: float, grid: LocalGrid) -> Any:
    """Ground-truth obstacle cells of a robot-centred window at time ``t`` (None without truth)."""
    if not truth:
        return None
    from ..sim.raster import obstacle_grid, world_grid_spec  # evaluation reads ground truth as data
    from ..sim.world import world_from_text

    pose = min(truth, key=lambda r: abs(r.t - t)).pose
    world = world_from_text(world_text)
    spec = world_grid_spec(world, 0.05)
    occ = obstacle_grid(world, spec, t=t)
    half = grid.half
    offsets = (np.arange(grid.size) - half) * grid.resolution
    lx, ly = np.meshgrid(offsets, offsets)
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    wx, wy = pose.x + c * lx - s * ly, pose.y + s * lx + c * ly
    return spec.lookup(occ, wx, wy, outside=False)
