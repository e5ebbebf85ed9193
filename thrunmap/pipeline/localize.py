"""The localize stage: track the pose while mapping ([Thr98] section 2.3).

Track the pose while mapping, write the trajectory, the map, the report
and the Fig. 5 picture.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import __version__
from ..errors import ThrunmapError
from ..evaluation.trajectory import TrajectoryErrors, trajectory_errors
from ..geometry import Pose
from ..io.logs import LogReader
from ..io.records import ScanKind, ScanRecord, TopicNames
from ..io.tum import write_tum
from ..mapping.localization import LocalizeOptions, localize
from ..mapping.occupancy import OccupancyGrid, occupancy_grid
from ..mapping.posegraph import SmoothOptions, SmoothResult, smooth
from ..mapping.scanmatch import scan_points
from ..trajectory import Trajectory
from ._files import check_outputs, map_data, output_folder, world_name, write_map_files
from .grid import (
    GAMMA,
    RESOLUTION,
    UPDATE_MARGIN,
    GridOptions,
    grid_spec_for,
    integrate_scans,
)
from .sensors import interpreter_for

if TYPE_CHECKING:
    from ..evaluation.scoring import MapScore
    from ..sensing.local_grid import Interpreter


@dataclass(frozen=True)
class LocalizeJob:
    """What ``thrunmap localize`` reads and how (see its --help).

    Attributes
    ----------
    sensor : str
        The interpretation: "network", "classic" or "laser".
    model : Path or None
        A sensor model file (None: the default for ``sensor``).
    resolution : float
        Cell size of the map, metres.
    gamma : float
        Decay of old evidence per scan, in (0, 1] ([Thr98] section 2.4).
    update_margin : float
        Least distance of a local probability from 0.5 that counts as evidence.
    odometry : bool
        Predict the poses from odometry (False: by map matching alone).
    force : bool
        Replace an existing output folder.
    score : bool
        Score the maps against the log's world when it carries one.
    options : LocalizeOptions or None
        Gains of J and the search budget; None: ``LocalizeOptions.tuned(sensor)``.
    smooth : bool
        Re-estimate the tracked poses on a pose graph with loop closures
        (:mod:`thrunmap.mapping.posegraph`) and build the map from those.
    smooth_options : SmoothOptions or None
        How; None: ``SmoothOptions.for_sensor(sensor)``.
    integration : str
        How the written maps fold the scans in at the final poses: "walls" or "paper"
        (:func:`thrunmap.mapping.occupancy.occupancy_grid`). The map the tracker matches against
        is always built as the paper does, scan by scan.
    """

    sensor: str = "network"  # "network", "classic" or "laser"
    model: Path | None = None
    resolution: float = RESOLUTION
    gamma: float = GAMMA
    update_margin: float = UPDATE_MARGIN
    odometry: bool = True
    force: bool = False
    score: bool = True
    options: LocalizeOptions | None = None  # None: LocalizeOptions.tuned(sensor)
    smooth: bool = False
    smooth_options: SmoothOptions | None = None  # None: SmoothOptions.for_sensor(sensor)
    integration: str = "walls"


@dataclass(frozen=True)
class LocalizeReport:
    """What ``thrunmap localize`` found: the report it writes to ``localize.json``.

    Attributes
    ----------
    log : str
        The log read.
    sensor : str
        The interpretation: "network", "classic" or "laser".
    scans : int
        Scans tracked.
    scans_without_odometry : int
        Scans left out because the odometry did not cover their time.
    odometry : bool
        Whether odometry predicted the poses.
    diverged : int
        Searches that ran away and fell back to the prediction.
    lines_per_scan : float
        Mean number of straight lines found per scan (the wall term's input).
    theta_wall_deg : float or None
        The building's wall direction, degrees in the tracker's frame; None when not found.
    theta_wall_sigma_deg : float or None
        Its standard deviation, degrees, where the tracker estimated one (the grid matcher
        with odometry: :class:`~thrunmap.mapping.walls.WallFrame`); None otherwise.
    options : LocalizeOptions
        The gains and budget used.
    localized : TrajectoryErrors or None
        The localized trajectory against the truth (None without truth).
    dead_reckoning : TrajectoryErrors or None
        The odometry against the truth (None without truth or odometry).
    map_score : MapScore or None
        The localized map against the world (None without world, truth or scoring).
    dead_reckoning_map_score : MapScore or None
        The dead-reckoning map against the world.
    smoothing : dict or None
        With ``--smooth``: what the pose graph did (:meth:`SmoothResult.summary`); the
        trajectory, map and ``localized`` errors are then the smoothed ones.
    forward : TrajectoryErrors or None
        With ``--smooth`` and truth: the forward-tracked trajectory against the truth.
    forward_map_score : MapScore or None
        With ``--smooth``: the forward-tracked map against the world.
    aligned_map_score : MapScore or None
        The map placed by the best rigid fit of its trajectory onto the truth instead of by
        its first pose (``score-map --align``): its shape apart from its frame's error.
    """

    log: str
    sensor: str
    scans: int
    scans_without_odometry: int
    odometry: bool
    diverged: int
    lines_per_scan: float
    theta_wall_deg: float | None
    options: LocalizeOptions
    localized: TrajectoryErrors | None
    dead_reckoning: TrajectoryErrors | None
    map_score: MapScore | None
    dead_reckoning_map_score: MapScore | None
    smoothing: dict[str, Any] | None = None
    forward: TrajectoryErrors | None = None
    forward_map_score: MapScore | None = None
    theta_wall_sigma_deg: float | None = None
    aligned_map_score: MapScore | None = None

    def as_dict(self) -> dict[str, Any]:
        """Return the report as JSON values (the field names as keys; nested reports as dicts).

        Returns
        -------
        dict of str to Any
            One entry per field.
        """
        return {
            "log": self.log,
            "sensor": self.sensor,
            "scans": self.scans,
            "scans_without_odometry": self.scans_without_odometry,
            "odometry": self.odometry,
            "diverged": self.diverged,
            "lines_per_scan": self.lines_per_scan,
            "theta_wall_deg": self.theta_wall_deg,
            "theta_wall_sigma_deg": self.theta_wall_sigma_deg,
            "options": asdict(self.options),
            "localized": None if self.localized is None else self.localized.as_dict(),
            "dead_reckoning": (
                None if self.dead_reckoning is None else self.dead_reckoning.as_dict()
            ),
            "map_score": None if self.map_score is None else self.map_score.as_dict(),
            "aligned_map_score": (
                None if self.aligned_map_score is None else self.aligned_map_score.as_dict()
            ),
            "dead_reckoning_map_score": (
                None
                if self.dead_reckoning_map_score is None
                else self.dead_reckoning_map_score.as_dict()
            ),
            "smoothing": self.smoothing,
            "forward": None if self.forward is None else self.forward.as_dict(),
            "forward_map_score": (
                None if self.forward_map_score is None else self.forward_map_score.as_dict()
            ),
        }


@dataclass(frozen=True)
class LocalizeRun:
    """What :func:`localize_log` returns (``thrunmap localize --json``).

    The report and the
    timings, which stay out of the output folder (its bytes depend only on the inputs).

    Attributes
    ----------
    out : str
        The folder written.
    report : LocalizeReport
        The report written to ``localize.json``.
    seconds : float
        Time spent tracking, seconds (wall clock).
    scans_per_second : float
        Scans tracked per second.
    smooth_seconds : float
        Time spent smoothing (the pose graph, its matches and optimisations), seconds.
    """

    out: str
    report: LocalizeReport
    seconds: float
    scans_per_second: float
    smooth_seconds: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        """Return the run as JSON values.

        Returns
        -------
        dict of str to Any
            ``out``, the report's fields, ``seconds`` and ``scans_per_second`` as JSON values.
        """
        return {
            "out": self.out,
            **self.report.as_dict(),
            "seconds": self.seconds,
            "scans_per_second": self.scans_per_second,
            "smooth_seconds": self.smooth_seconds,
        }


def _read(
    log: Path, reader: LogReader, job: LocalizeJob, kind: ScanKind
) -> tuple[tuple[ScanRecord, ...], Trajectory | None, Trajectory | None]:
    """Return the scans, the odometry (None without it) and the truth (None without it)."""
    names = reader.topics
    if job.odometry and not reader.has(names.odom):
        raise ThrunmapError(
            f"Log '{log}' has no odometry on '{names.odom}'; name its topic with --odom-topic, "
            "or pass --no-odometry to track by map matching alone."
        )
    data = reader.read(kind, odometry=job.odometry, truth=True)
    if not data.scans:
        raise ThrunmapError(f"Log '{log}' has no {kind} scans to localize.")
    if job.odometry and data.odometry is None:
        raise ThrunmapError(
            f"Log '{log}' has an odometry topic '{names.odom}' without messages; pass "
            "--no-odometry to track by map matching alone."
        )
    return data.scans, data.odometry, data.truth


def _fraction(progress: Callable[[float], None], total: int) -> Callable[[int], None]:
    """Return a callback taking a count of ``total`` that reports the fraction done."""
    return lambda done: progress(done / max(total, 1))


def localize_log(
    log: Path,
    out: Path,
    job: LocalizeJob,
    *,
    topics: TopicNames | None = None,
    progress: Callable[[float], None] | None = None,
) -> LocalizeRun:
    """Localize a log's scans while mapping and write the folder ``out``.

    The folder holds trajectory.tum (the corrected poses at scan times, frame ``odom``),
    dead_reckoning.tum, the map as build-grid writes it, localize.json (the report) and
    localize.png (dead-reckoning map beside localized map). With ``job.smooth`` the
    trajectory and map are the pose graph's, and forward.tum and smooth.png (forward map
    beside smoothed map, closures drawn) are added.

    Parameters
    ----------
    log : Path
        The MCAP log (or rosbag2 folder).
    out : Path
        The folder to write (through ``out.part``; replaced only with ``job.force``).
    job : LocalizeJob
        What to read and how.
    topics : TopicNames, optional
        Where the streams live in the log.
    progress : callable, optional
        Called with the fraction of the scans tracked so far (0 to 1).

    Returns
    -------
    LocalizeRun
        The report and the timings.

    Raises
    ------
    ThrunmapError
        When ``out`` exists without ``job.force``, the log lacks the scans or the odometry
        asked for, or no scan falls within the odometry's time span.
    """
    from ..render import render_localization, render_map

    check_outputs(out, force=job.force)
    reader = LogReader(log, topics or TopicNames())
    kind: ScanKind = "laser" if job.sensor == "laser" else "sonar"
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

    def interpreter_at(resolution: float) -> Interpreter:
        """Return the log's interpreter with local maps of ``resolution`` metres."""
        return interpreter_for(
            log,
            scans[0],
            sensor=grid_options.sensor,
            model=grid_options.model,
            resolution=resolution,
        )

    interp = interpreter_at(grid_options.resolution)
    odo_poses = [p for _, p in usable if p is not None] if odom is not None else None
    # Localized poses leave the odometry's box by its drift: leave room for that (without
    # odometry the map grows from the start, so give it room in every direction).
    xy = np.array([[p.x, p.y] for p in odo_poses]) if odo_poses else np.zeros((1, 2))
    span = float(np.ptp(xy, axis=0).max())
    room = max(5.0, 0.1 * span) if odo_poses else 30.0
    margin = GridOptions(extent_margin=room, resolution=job.resolution)
    spec = grid_spec_for(margin, xy, interp.grid.max_range, None)
    grid = OccupancyGrid(spec, gamma=job.gamma, update_margin=job.update_margin)

    def new_grid() -> OccupancyGrid:
        """Return an empty grid for a written map, integrating as the job says."""
        return occupancy_grid(
            spec, gamma=job.gamma, update_margin=job.update_margin, integration=job.integration
        )

    dead = new_grid() if odom is not None else None
    paper = job.integration == "paper"
    # Without smoothing the corrected poses are final as they are found: the written map is
    # integrated on the way, from the tracker's own local maps.
    written = new_grid() if not paper and not job.smooth else None
    used = [s for s, _ in usable]
    options = job.options or LocalizeOptions.tuned("laser" if job.sensor == "laser" else "sonar")
    result = localize(
        used,
        odo_poses,
        interpreter=interp,
        grid=grid,
        options=options,
        dead_reckoning=dead,
        written=written,
        progress=None if progress is None else _fraction(progress, len(usable)),
    )
    times, poses = result.times, result.poses
    if dead is not None:
        dead.flush()
    forward_poses = poses
    smoothed: SmoothResult | None = None
    forward_grid: OccupancyGrid | None = None
    if job.smooth:
        smooth_options = job.smooth_options or SmoothOptions.for_sensor(job.sensor)
        if result.theta_wall is None:
            # The heading priors stand for the wall term's absolute headings; a track that
            # had no wall term (no theta_wall: --no-walls, a4 = 0, or no wall direction
            # found) drifts in heading, and closures must be free to correct it.
            smooth_options = replace(smooth_options, heading_sigma=None)
        local_maps = None
        sub_interp = interp
        if smooth_options.matcher == "submaps":
            # The submaps' local maps at the submaps' own resolution, whatever the map's.
            if not math.isclose(interp.grid.resolution, smooth_options.submap_resolution):
                sub_interp = interpreter_at(smooth_options.submap_resolution)
            local_maps = [
                m
                for start in range(0, len(used), 256)
                for m in sub_interp.local_maps(
                    np.stack([sc.ranges for sc in used[start : start + 256]])
                )
            ]
        smoothed = smooth(
            poses,
            [scan_points(sc.ranges, sc.angles, sc.range_max) for sc in used],
            smooth_options,
            local_maps=local_maps,
            local_resolution=sub_interp.grid.resolution,
        )
        poses = smoothed.poses
        forward_grid = grid
        if not paper:
            forward_grid = new_grid()
            integrate_scans(interp, forward_grid, used, forward_poses)
    if written is not None:
        written.flush()
        grid = written
    elif job.smooth:
        # The written map: the scans folded in at the final poses.
        grid = new_grid()
        integrate_scans(interp, grid, used, poses)
    anchor = {"t": times[0], "pose": [poses[0].x, poses[0].y, poses[0].theta]}
    localized: TrajectoryErrors | None = None
    forward_errors: TrajectoryErrors | None = None
    dead_errors: TrajectoryErrors | None = None
    truth_xy = None
    if truth is not None:
        localized = trajectory_errors(times, poses, truth)
        if smoothed is not None:
            forward_errors = trajectory_errors(times, forward_poses, truth)
        if odo_poses is not None:
            dead_errors = trajectory_errors(times, odo_poses, truth)
        first_true = truth.at(times[0], tolerance=0.5)
        if first_true is not None:
            # The true path in the map frame, for the picture.
            back = poses[0].compose(first_true.inverse())
            truth_xy = np.array(
                [[q.x, q.y] for q in (back.compose(p) for p in truth.poses)], dtype=np.float64
            )
    metadata = {
        "log": str(log),
        "poses": "smoothed" if job.smooth else "localized",
        "sensor": job.sensor,
        "model": str(job.model) if job.model else None,
        "gamma": job.gamma,
        "integration": job.integration,
        "resolution": job.resolution,
        "scans": len(usable),
        "anchor": anchor,
        "thrunmap": __version__,
    }
    world_text = reader.world_text()
    world_called = world_name(world_text)
    if world_called is not None:
        metadata["world"] = world_called
    map_score: MapScore | None = None
    aligned_score: MapScore | None = None
    dead_score: MapScore | None = None
    forward_score: MapScore | None = None
    if job.score and world_text is not None and truth is not None:
        from ..evaluation.scoring import TruthRasters, score_if_placed
        from ..sim.world import world_from_text  # evaluation reads ground truth as data

        world = world_from_text(world_text)
        # One rasterised truth for every map scored here (all of the same grid), and a map
        # the truth cannot place (its first scan before the truth starts) gets no score.
        rasters = TruthRasters.of(world, grid.spec.resolution)
        written_map = map_data(grid, metadata)
        map_score = score_if_placed(written_map, world, truth, rasters=rasters)
        aligned_score = score_if_placed(
            written_map, world, truth, trajectory=Trajectory.of(times, poses), rasters=rasters
        )
        if forward_grid is not None:
            forward_score = score_if_placed(
                map_data(forward_grid, {**metadata, "poses": "forward"}),
                world,
                truth,
                rasters=rasters,
            )
        if dead is not None:
            dead_score = score_if_placed(
                map_data(dead, {**metadata, "poses": "odom"}), world, truth, rasters=rasters
            )
    report = LocalizeReport(
        log=str(log),
        sensor=job.sensor,
        scans=len(usable),
        scans_without_odometry=len(scans) - len(usable),
        odometry=odom is not None,
        diverged=result.diverged,
        lines_per_scan=result.lines / len(usable),
        theta_wall_deg=None if result.theta_wall is None else math.degrees(result.theta_wall),
        theta_wall_sigma_deg=(
            None if result.theta_wall_sigma is None else math.degrees(result.theta_wall_sigma)
        ),
        options=options,
        localized=localized,
        dead_reckoning=dead_errors,
        map_score=map_score,
        dead_reckoning_map_score=dead_score,
        smoothing=None if smoothed is None else smoothed.summary(),
        forward=forward_errors,
        forward_map_score=forward_score,
        aligned_map_score=aligned_score,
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
    smooth_figure = None
    if smoothed is not None and forward_grid is not None:
        fwd_xy = np.array([[p.x, p.y] for p in forward_poses])
        keyed = [poses[k] for k in smoothed.keyframes]
        closures = [
            (np.array([[keyed[c.i].x, keyed[c.i].y], [keyed[c.j].x, keyed[c.j].y]]), (220, 0, 0))
            for c in smoothed.closures
            if c.accepted
        ]
        smooth_figure = render_localization(
            [
                (
                    "forward tracking (blue; reference green)",
                    forward_grid.probabilities,
                    forward_grid.explored,
                    [*true_path, (fwd_xy, (20, 60, 230))],
                ),
                (
                    "smoothed (blue; loop closures red)",
                    grid.probabilities,
                    grid.explored,
                    [*true_path, (est_xy, (20, 60, 230)), *closures],
                ),
            ],
            spec,
        )
    picture = render_map(grid.probabilities, grid.explored, path_xy=est_xy, spec=spec)
    with output_folder(out, force=job.force) as part:
        write_map_files(part, grid, metadata, picture, report.map_score)
        write_tum(part / "trajectory.tum", Trajectory.of(times, poses))
        if odo_poses is not None:
            write_tum(part / "dead_reckoning.tum", Trajectory.of(times, odo_poses))
        if smooth_figure is not None:
            write_tum(part / "forward.tum", Trajectory.of(times, forward_poses))
            smooth_figure.save(part / "smooth.png", format="PNG")
        figure.save(part / "localize.png", format="PNG")
        (part / "localize.json").write_text(
            json.dumps(report.as_dict(), indent=2, sort_keys=True) + "\n"
        )
    # Timings go to the caller, not into the folder, whose bytes depend only on the inputs.
    return LocalizeRun(
        out=str(out),
        report=report,
        seconds=result.seconds,
        scans_per_second=len(usable) / max(result.seconds, 1e-9),
        smooth_seconds=0.0 if smoothed is None else smoothed.seconds,
    )
