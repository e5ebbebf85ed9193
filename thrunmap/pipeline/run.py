"""Stages around logs and sensor models: simulate, train-net, interpret."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ThrunmapError
from ..logs import LogReader, LogWriter, OdomRecord, ScanRecord, TopicNames
from ..sensor_model import (
    ClassicSonarModel,
    Interpreter,
    LaserBeamModel,
    LocalGrid,
    SonarNetwork,
)
from ..simulator import SimConfig, SimSummary, run_simulation
from ..world import World, load_world

if TYPE_CHECKING:
    from ..training import TrainConfig, TrainReport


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


def explore_driver(world: World, config: SimConfig, resolution: float = 0.15) -> Any:
    """An exploration driver for ``world``: its map covers the world's extent (the only
    thing it knows of the world) and interprets the ring the config simulates."""
    from ..exploration import ExploreDriver
    from ..raster import world_grid_spec
    from ..sensor_model import SonarNetwork

    if config.sonar is None:
        raise ThrunmapError("Exploration maps with the sonar; leave out --no-sonar.")
    net = SonarNetwork.load(count=config.sonar.count, resolution=resolution)
    return ExploreDriver(world_grid_spec(world, resolution), net)


def exploration_report(world: World, driver: Any) -> dict[str, Any]:
    """Coverage of the ground-truth free C-space by the driver's map, and its costs."""
    from ..raster import reachable_free

    free = reachable_free(world, driver.grid.spec)
    covered = int((driver.grid.explored & free).sum())
    s = driver.stats
    return {
        "coverage": covered / max(int(free.sum()), 1),
        "finished": s.finished,
        "goals": s.goals,
        "value_updates": s.updates,
        "backups": s.backups,
        "cells_reset": s.resets,
    }


def train_model(
    config: TrainConfig,
    out: Path,
    *,
    progress: Callable[[str, float, float], None] | None = None,
) -> tuple[TrainReport, Path, Path]:
    """Train the sonar network, write the model to ``out`` and its report beside it
    (``OUT.report.json`` and ``OUT.report.txt``). Returns the report and the two report paths."""
    from ..training import train_network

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


def check_sonar_layout(log: Path, scan: ScanRecord, net: SonarNetwork) -> None:
    """The scans must come from the ring the network was trained for."""
    count = len(scan.ranges)
    if abs(scan.range_max - net.max_range) > 1e-3:
        raise ThrunmapError(
            f"Log '{log}': the sonar reports ranges up to {scan.range_max:g} m but the model was "
            f"trained for {net.max_range:g} m; train one for this sonar with 'thrunmap train-net'."
        )
    if abs(scan.angle_min) > 1e-3 or abs(scan.angle_increment - 2 * math.pi / count) > 1e-3:
        raise ThrunmapError(
            f"Log '{log}': the sonar scans start at {math.degrees(scan.angle_min):.1f} deg with "
            f"{math.degrees(scan.angle_increment):.2f} deg spacing; the sonar models expect an "
            f"even ring from 0 deg ({360 / count:.2f} deg spacing)."
        )


def _true_window(world_text: str, truth: list[OdomRecord], t: float, grid: LocalGrid) -> Any:
    """Ground-truth obstacle cells of a robot-centred window at time ``t`` (None without truth)."""
    if not truth:
        return None
    from ..raster import obstacle_grid, world_grid_spec  # evaluation reads ground truth as data
    from ..world import world_from_text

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
