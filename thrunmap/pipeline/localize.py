"""The localize stage: track the pose while mapping, write the trajectory, the map, the report
and the Fig. 5 picture."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..errors import ThrunmapError
from ..geometry import Pose
from ..io.logs import LogReader, OdomRecord, ScanRecord, TopicNames
from ..mapping.localization import LocalizeOptions, localize
from ..mapping.occupancy import OccupancyGrid
from ..mapping.trajectory import Trajectory, trajectory_errors, write_tum
from ._files import map_data, output_folder, write_map_files
from .grid import GridOptions, grid_spec_for
from .sensors import interpreter_for


@dataclass(frozen=True)
class LocalizeJob:
    """What ``thrunmap localize`` reads and how (see its --help)."""

    sensor: str = "network"  # "network", "classic" or "laser"
    model: Path | None = None
    resolution: float = 0.15
    gamma: float = 0.9999
    update_margin: float = 0.15
    odometry: bool = True
    force: bool = False
    score: bool = True
    options: LocalizeOptions | None = None  # None: LocalizeOptions.tuned(sensor)


def _read(
    log: Path, reader: LogReader, job: LocalizeJob, kind: str
) -> tuple[list[ScanRecord], Trajectory | None, Trajectory | None]:
    names = reader.topics
    if job.odometry and not reader.has(names.odom):
        raise ThrunmapError(
            f"Log '{log}' has no odometry on '{names.odom}'; name its topic with --odom-topic, "
            "or pass --no-odometry to track by map matching alone."
        )
    scans: list[ScanRecord] = []
    series: dict[str, tuple[list[float], list[Pose]]] = {"odom": ([], []), "truth": ([], [])}
    wanted: tuple[str, ...] = (kind, "truth")
    if job.odometry:
        wanted += ("odom",)
    for rec in reader.records(include=wanted):
        if isinstance(rec, ScanRecord):
            scans.append(rec)
        elif isinstance(rec, OdomRecord):
            t, p = series[rec.source]
            t.append(rec.t)
            p.append(rec.pose)
    if not scans:
        raise ThrunmapError(f"Log '{log}' has no {kind} scans to localize.")
    odom = Trajectory.of(*series["odom"]) if series["odom"][0] else None
    if job.odometry and odom is None:
        raise ThrunmapError(
            f"Log '{log}' has an odometry topic '{names.odom}' without messages; pass "
            "--no-odometry to track by map matching alone."
        )
    truth = Trajectory.of(*series["truth"]) if series["truth"][0] else None
    return scans, odom, truth


def localize_log(
    log: Path,
    out: Path,
    job: LocalizeJob,
    *,
    topics: TopicNames | None = None,
    progress: Callable[[float], None] | None = None,
) -> dict[str, Any]:
    """Localize a log's scans while mapping and write the folder ``out``: trajectory.tum (the
    corrected poses at scan times), dead_reckoning.tum, the map as build-grid writes it,
    localize.json (the report) and localize.png (dead-reckoning map beside localized map)."""
    from ..render import render_localization, render_map

    if out.exists() and not job.force:
        raise ThrunmapError(f"Output folder '{out}' exists; pass --force to replace it.")
    reader = LogReader(log, topics or TopicNames())
    kind = "laser" if job.sensor == "laser" else "sonar"
    topic = reader.topics.laser if kind == "laser" else reader.topics.sonar
    reader.require(topic, "sensor_msgs/msg/LaserScan", option=f"--{kind}-topic", what=kind)
    scans, odom, truth = _read(log, reader, job, kind)
    placed: list[tuple[ScanRecord, Pose | None]] = [
        (s, odom.at(s.t, tolerance=0.25) if odom is not None else None) for s in scans
    ]
    usable: list[tuple[ScanRecord, Pose | None]] = placed
    if odom is not None:
        # Scans before the first odometry message (or in a gap of it) cannot be predicted.
        usable = [(s, p) for s, p in placed if p is not None]
        if not usable:
            raise ThrunmapError(
                f"Log '{log}': no scan falls within the odometry's time span "
                f"({odom.start:.2f} .. {odom.end:.2f} s); check the log or pass --no-odometry."
            )
    grid_options = GridOptions(sensor=job.sensor, model=job.model, resolution=job.resolution)
    interp = interpreter_for(
        log,
        scans[0],
        sensor=grid_options.sensor,
        model=grid_options.model,
        resolution=grid_options.resolution,
    )
    odo_poses = [p for _, p in usable if p is not None] if odom is not None else None
    # Localized poses leave the odometry's box by its drift: leave room for that (without
    # odometry the map grows from the start, so give it room in every direction).
    xy = np.array([[p.x, p.y] for p in odo_poses]) if odo_poses else np.zeros((1, 2))
    span = float(np.ptp(xy, axis=0).max())
    room = max(5.0, 0.1 * span) if odo_poses else 30.0
    margin = GridOptions(extent_margin=room, resolution=job.resolution)
    spec = grid_spec_for(margin, xy, interp.grid.max_range, None)
    grid = OccupancyGrid(spec, gamma=job.gamma, update_margin=job.update_margin)
    dead = (
        OccupancyGrid(spec, gamma=job.gamma, update_margin=job.update_margin)
        if odom is not None
        else None
    )
    first = usable[0][0]
    options = job.options or LocalizeOptions.tuned("laser" if job.sensor == "laser" else "sonar")
    result = localize(
        [s.ranges for s, _ in usable],
        [s.t for s, _ in usable],
        odo_poses,
        interpreter=interp,
        angles=first.angles,
        max_range=first.range_max,
        grid=grid,
        options=options,
        dead_reckoning=dead,
        progress=progress,
    )
    times, poses = result.times, result.poses
    anchor = {"t": times[0], "pose": [poses[0].x, poses[0].y, poses[0].theta]}
    report: dict[str, Any] = {
        "log": str(log),
        "sensor": job.sensor,
        "scans": len(usable),
        "scans_without_odometry": len(scans) - len(usable),
        "odometry": odom is not None,
        "diverged": result.diverged,
        "lines_per_scan": result.lines / len(usable),
        "theta_wall_deg": None if result.theta_wall is None else math.degrees(result.theta_wall),
        "options": asdict(options),
        "localized": None,
        "dead_reckoning": None,
        "map_score": None,
        "dead_reckoning_map_score": None,
    }
    truth_xy = None
    if truth is not None:
        report["localized"] = trajectory_errors(times, poses, truth)
        if odo_poses is not None:
            report["dead_reckoning"] = trajectory_errors(times, odo_poses, truth)
        first_true = truth.at(times[0], tolerance=0.5)
        if first_true is not None:
            # The true path in the map frame, for the picture.
            back = poses[0].compose(first_true.inverse())
            truth_xy = np.array(
                [[q.x, q.y] for q in (back.compose(p) for p in truth.poses)], dtype=np.float64
            )
    metadata = {
        "log": str(log),
        "poses": "localized",
        "sensor": job.sensor,
        "model": str(job.model) if job.model else None,
        "gamma": job.gamma,
        "resolution": job.resolution,
        "scans": len(usable),
        "anchor": anchor,
        "thrunmap": __version__,
    }
    world_text = reader.world_text() if job.score else None
    if world_text is not None and truth is not None:
        from ..evaluation.scoring import score_map
        from ..sim.world import world_from_text  # evaluation reads ground truth as data

        world = world_from_text(world_text)
        report["map_score"] = score_map(map_data(grid, metadata), world, truth)
        if dead is not None:
            report["dead_reckoning_map_score"] = score_map(
                map_data(dead, {**metadata, "poses": "odom"}), world, truth
            )
    est_xy = np.array([[p.x, p.y] for p in poses])
    true_path = [] if truth_xy is None else [(truth_xy, (0, 160, 0))]
    panels = [
        (
            "localized (blue; reference green)",
            grid.probabilities,
            grid.explored,
            [*true_path, (est_xy, (20, 60, 230))],
        ),
    ]
    if dead is not None and odo_poses is not None:
        odo_xy = np.array([[p.x, p.y] for p in odo_poses])
        panels.insert(
            0,
            (
                "dead reckoning (orange; reference green)",
                dead.probabilities,
                dead.explored,
                [*true_path, (odo_xy, (255, 120, 0))],
            ),
        )
    figure = render_localization(panels, spec)
    picture = render_map(grid.probabilities, grid.explored, path_xy=est_xy, spec=spec)
    with output_folder(out, force=job.force) as part:
        write_map_files(part, grid, metadata, picture, report["map_score"])
        write_tum(part / "trajectory.tum", Trajectory.of(times, poses))
        if odo_poses is not None:
            write_tum(part / "dead_reckoning.tum", Trajectory.of(times, odo_poses))
        figure.save(part / "localize.png", format="PNG")
        (part / "localize.json").write_text(json.dumps(report, indent=2, sort_keys=True) + "\n")
    # Timings go to the caller, not into the folder, whose bytes depend only on the inputs.
    return {
        "out": str(out),
        **report,
        "seconds": result.seconds,
        "scans_per_second": len(usable) / max(result.seconds, 1e-9),
    }
