"""Stages around occupancy grids: build-grid, score-map."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import MISSING, dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .. import __version__
from ..errors import ThrunmapError
from ..geometry import GridSpec, Pose
from ..io.logs import LogReader, LogWriter
from ..io.maps import MapData, read_map
from ..io.records import ScanKind, ScanRecord, TopicNames
from ..io.tum import read_tum
from ..mapping.occupancy import OccupancyGrid, occupancy_grid
from ..trajectory import Trajectory
from ._files import (
    check_outputs,
    map_data,
    other_world,
    refuse_other_world,
    staged_outputs,
    world_name,
    write_map_folder,
)
from .sensors import interpreter_for

if TYPE_CHECKING:
    from ..evaluation.scoring import MapScore
    from ..sensing.local_grid import Interpreter


# The mapping defaults, in one place: the decay and the evidence margin as the occupancy grid
# defines them, and the paper's cell size. Every stage and option takes them from here.
_OCCUPANCY = {f.name: f.default for f in fields(OccupancyGrid) if f.default is not MISSING}
GAMMA: float = _OCCUPANCY["gamma"]
UPDATE_MARGIN: float = _OCCUPANCY["update_margin"]
RESOLUTION = 0.15


@dataclass(frozen=True)
class GridOptions:
    """What ``thrunmap build-grid`` integrates and how (see its --help).

    Attributes
    ----------
    poses : str
        Where to place the scans: "odom", "truth", or a TUM file path.
    sensor : str
        The interpretation: "network", "classic" or "laser".
    model : Path or None
        A sensor model file (None: the shipped one).
    resolution : float
        Cell size, metres.
    extent : tuple of 4 float or None
        (xmin, ymin, xmax, ymax) of the grid, metres, frame of the poses; None: from the
        poses.
    gamma : float
        Decay of old evidence per scan, in (0, 1] ([Thr98] section 2.4).
    init_map : Path or None
        A map folder to continue.
    mcap : Path or None
        Also write the map as nav_msgs/msg/OccupancyGrid to this MCAP file.
    force : bool
        Replace an existing output folder.
    score : bool
        Score the map against the log's world when it carries one.
    extent_margin : float
        Margin beyond the poses' box and the sensor's reach, metres.
    update_margin : float
        Least distance of a local probability from 0.5 that counts as evidence.
    integration : str
        "walls" (free evidence stops at walls the map holds) or "paper" ([Thr98] eq. 1).
    """

    poses: str = "odom"  # "odom", "truth", or a TUM file path
    sensor: str = "network"  # "network", "classic" or "laser"
    model: Path | None = None
    resolution: float = RESOLUTION
    extent: tuple[float, float, float, float] | None = None
    gamma: float = GAMMA
    init_map: Path | None = None
    mcap: Path | None = None
    force: bool = False
    score: bool = True
    extent_margin: float = 1.0
    update_margin: float = UPDATE_MARGIN
    integration: str = "walls"


@dataclass(frozen=True)
class GridResult:
    """What ``thrunmap build-grid`` made: the summary it prints (``--json``).

    Attributes
    ----------
    map : str
        The map folder written.
    rows, cols : int
        The grid's size, cells.
    resolution : float
        Cell size, metres.
    origin : tuple of float
        (x, y) of the lower-left corner of cell (0, 0), metres, in the frame of the poses.
    explored_cells : int
        Cells that any scan said something about.
    scans : int
        Scans integrated.
    scans_without_pose : int
        Scans left out because no pose covered their time.
    poses : str
        Where the scans were placed: "odom", "truth" or the TUM file given.
    sensor : str
        The interpretation: "network", "classic" or "laser".
    gamma : float
        Decay of old evidence per scan.
    score : MapScore or None
        The map against the log's ground truth (None without a world, truth or scoring).
    """

    map: str
    rows: int
    cols: int
    resolution: float
    origin: tuple[float, float]
    explored_cells: int
    scans: int
    scans_without_pose: int
    poses: str
    sensor: str
    gamma: float
    score: MapScore | None

    def as_dict(self) -> dict[str, Any]:
        """Return the summary as JSON values (keys as the field names; ``score`` as its own dict).

        Returns
        -------
        dict of str to Any
            One entry per field; ``origin`` a list.
        """
        return {
            "map": self.map,
            "rows": self.rows,
            "cols": self.cols,
            "resolution": self.resolution,
            "origin": list(self.origin),
            "explored_cells": self.explored_cells,
            "scans": self.scans,
            "scans_without_pose": self.scans_without_pose,
            "poses": self.poses,
            "sensor": self.sensor,
            "gamma": self.gamma,
            "score": None if self.score is None else self.score.as_dict(),
        }


def _scan_poses(
    log: Path, reader: LogReader, options: GridOptions, kind: ScanKind
) -> tuple[tuple[ScanRecord, ...], Trajectory, Trajectory | None]:
    """Return the scans, the trajectory that places them, and the truth (None without it)."""
    names = reader.topics
    if options.poses == "truth" and not reader.has(names.truth):
        raise ThrunmapError(
            f"Log '{log}' has no ground truth ('{names.truth}'); use --poses odom or --poses FILE."
        )
    if options.poses == "odom":
        reader.require_odometry()
    # Read only what is needed: the scans, the odometry if it places them, the truth if it
    # places them or the map will be scored.
    data = reader.read(
        kind,
        odometry=options.poses == "odom",
        truth=options.poses == "truth" or options.score,
    )
    scans, truth = data.scans, data.truth
    if not scans:
        raise ThrunmapError(f"Log '{log}' has no {kind} scans to integrate.")
    if options.poses == "odom":
        track = data.odometry if data.odometry is not None else Trajectory.of([], [])
    elif options.poses == "truth":
        assert truth is not None
        track = truth
    else:
        track = read_tum(Path(options.poses))
        if scans[0].t < track.start - 0.05 or scans[-1].t > track.end + 0.05:
            raise ThrunmapError(
                f"Trajectory '{options.poses}' covers {track.start:.2f} .. {track.end:.2f} s but "
                f"the log's scans run {scans[0].t:.2f} .. {scans[-1].t:.2f} s; give poses for "
                "the whole log."
            )
    return scans, track, truth


def integrate_scans(
    interp: Interpreter,
    grid: OccupancyGrid,
    scans: Sequence[ScanRecord],
    poses: Sequence[Pose],
    *,
    progress: Callable[[float], None] | None = None,
) -> None:
    """Integrate every scan's local map into ``grid`` at its pose, in order.

    The scans are interpreted in blocks of 128 (the interpreter's batched path), the next
    blocks in threads (one per core) while this one is integrated; the grid's held-back free
    evidence is flushed at the end. The interpreter must be safe to call from threads (the
    bundled ones keep no state between calls).

    Parameters
    ----------
    interp : Interpreter
        Turns ranges into local maps.
    grid : OccupancyGrid
        The map to update.
    scans : sequence of ScanRecord
        The scans, in time order.
    poses : sequence of Pose
        The pose of each scan, the grid's frame.
    progress : callable, optional
        Called with the fraction of the scans integrated so far (0 to 1).
    """
    from ..threads import ahead

    chunk = 128
    starts = range(0, len(scans), chunk)

    def interpret(start: int) -> NDArray[np.float32]:
        return interp.local_maps(np.stack([s.ranges for s in scans[start : start + chunk]]))

    # Pipelined: the next blocks are interpreted in threads (one per core, BLAS at one
    # thread; thrunmap/threads.py) while this one is integrated, by a compiled loop that lets
    # go of the interpreter lock. The order of integration, and so the map, is the same as
    # one block after the other.
    for start, maps in zip(starts, ahead(interpret, starts, name="interpret"), strict=True):
        for local, pose in zip(maps, poses[start : start + chunk], strict=True):
            grid.integrate(local, pose, local_resolution=interp.grid.resolution)
        if progress is not None:
            progress(min(start + chunk, len(scans)) / len(scans))
    grid.flush()


def grid_spec_for(
    options: GridOptions, xy: NDArray[np.float64], reach: float, init: MapData | None
) -> GridSpec:
    """Return the grid a map is built on.

    Parameters
    ----------
    options : GridOptions
        ``extent`` (metres) when given, else the poses' box grown by ``reach`` and
        ``extent_margin``; ``resolution`` (metres).
    xy : (N, 2) ndarray of float64
        Positions of the scans, metres, in the frame of the poses.
    reach : float
        The sensor's range, metres.
    init : MapData or None
        A map to continue: the grid grows it by whole cells so that its cells keep their
        places.

    Returns
    -------
    GridSpec
        The grid's layout, in the frame of the poses, metres.
    """
    if options.extent is not None:
        x0, y0, x1, y1 = options.extent
    else:
        lo = xy.min(axis=0) - reach - options.extent_margin
        hi = xy.max(axis=0) + reach + options.extent_margin
        x0, y0, x1, y1 = float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])
    res = options.resolution
    if init is None:
        return GridSpec.covering(x0, y0, x1, y1, res)
    # Grow the initial map's grid by whole cells so that its cells keep their places.
    s = init.spec
    left = max(0, math.ceil((s.origin_x - x0) / res))
    down = max(0, math.ceil((s.origin_y - y0) / res))
    right = max(0, math.ceil((x1 - (s.origin_x + s.cols * res)) / res))
    up = max(0, math.ceil((y1 - (s.origin_y + s.rows * res)) / res))
    return GridSpec(
        res,
        s.origin_x - left * res,
        s.origin_y - down * res,
        s.rows + down + up,
        s.cols + left + right,
    )


def build_grid(
    log: Path,
    out: Path,
    options: GridOptions,
    *,
    topics: TopicNames | None = None,
    progress: Callable[[float], None] | None = None,
) -> GridResult:
    """Integrate a log's scans into an occupancy grid and write the map folder.

    The folder is written through ``out.part``; an existing one is replaced only with
    ``options.force``. The map is scored against the log's world when the log carries one
    (and its ground truth), and the score written to ``map_score.json``.

    Parameters
    ----------
    log : Path
        The MCAP log (or rosbag2 folder).
    out : Path
        The map folder to write.
    options : GridOptions
        What to integrate and how.
    topics : TopicNames, optional
        Where the streams live in the log (default: thrunmap's names).
    progress : callable, optional
        Called with the fraction of the scans integrated so far (0 to 1).

    Returns
    -------
    GridResult
        The summary.

    Raises
    ------
    ThrunmapError
        When ``out`` exists without ``options.force``, the log lacks the scans or the poses
        asked for, the initial map's resolution differs, or no scan has a pose.
    """
    from ..render import render_map

    check_outputs(out, options.mcap, force=options.force)
    reader = LogReader(log, topics or TopicNames())
    kind: ScanKind = "laser" if options.sensor == "laser" else "sonar"
    topic = reader.topics.laser if kind == "laser" else reader.topics.sonar
    reader.require(topic, "sensor_msgs/msg/LaserScan", option=f"--{kind}-topic", what=kind)
    init = read_map(options.init_map) if options.init_map is not None else None
    if init is not None and abs(init.spec.resolution - options.resolution) > 1e-9:
        raise ThrunmapError(
            f"Initial map '{options.init_map}' has resolution "
            f"{init.spec.resolution:g} m; pass --resolution "
            f"{init.spec.resolution:g} to continue it."
        )
    world_text = reader.world_text()
    world = world_name(world_text)
    if init is not None:
        refuse_other_world(init, world, options.init_map)
    scans, track, truth = _scan_poses(log, reader, options, kind)
    interp = interpreter_for(
        log, scans[0], sensor=options.sensor, model=options.model, resolution=options.resolution
    )
    placed = [(scan, track.at(scan.t, tolerance=0.25)) for scan in scans]
    usable = [(scan, pose) for scan, pose in placed if pose is not None]
    if not usable:
        raise ThrunmapError(
            f"Log '{log}': no scan has a pose (scans and poses do not overlap in time)."
        )
    xy = np.array([[p.x, p.y] for _, p in usable])
    spec = grid_spec_for(options, xy, interp.grid.max_range, init)
    grid = occupancy_grid(
        spec,
        gamma=options.gamma,
        update_margin=options.update_margin,
        integration=options.integration,
    )
    if init is not None:
        r0 = round((init.spec.origin_y - spec.origin_y) / spec.resolution)
        c0 = round((init.spec.origin_x - spec.origin_x) / spec.resolution)
        lo = np.zeros(spec.shape)
        ex = np.zeros(spec.shape, dtype=bool)
        lo[r0 : r0 + init.spec.rows, c0 : c0 + init.spec.cols] = init.log_odds
        ex[r0 : r0 + init.spec.rows, c0 : c0 + init.spec.cols] = init.explored
        grid.set_log_odds(lo, ex)
    integrate_scans(interp, grid, [s for s, _ in usable], [p for _, p in usable], progress=progress)
    first_scan, first_pose = usable[0]
    metadata = {
        "log": str(log),
        "poses": options.poses,
        "sensor": options.sensor,
        "model": str(options.model) if options.model else None,
        "gamma": options.gamma,
        "integration": options.integration,
        "resolution": options.resolution,
        "scans": len(usable),
        "scans_without_pose": len(scans) - len(usable),
        "init_map": str(options.init_map) if options.init_map else None,
        "anchor": {"t": first_scan.t, "pose": [first_pose.x, first_pose.y, first_pose.theta]},
        "thrunmap": __version__,
    }
    if world is not None:
        metadata["world"] = world
    score: MapScore | None = None
    if options.score and world_text is not None and truth is not None:
        from ..evaluation.scoring import score_if_placed
        from ..sim.world import world_from_text  # evaluation reads ground truth as data

        score = score_if_placed(map_data(grid, metadata), world_from_text(world_text), truth)
    picture = render_map(grid.probabilities, grid.explored, path_xy=xy, spec=spec)
    # The map folder and the --mcap log appear together, or neither does.
    with staged_outputs(out, options.mcap, force=options.force) as staged:
        write_map_folder(staged.path(out), grid, metadata, picture, score, force=True)
        if options.mcap is not None:
            with LogWriter(staged.path(options.mcap)) as writer:
                writer.occupancy_grid(scans[-1].t, spec, grid.probabilities, grid.explored)
    return GridResult(
        map=str(out),
        rows=spec.rows,
        cols=spec.cols,
        resolution=spec.resolution,
        origin=(spec.origin_x, spec.origin_y),
        explored_cells=int(grid.explored.sum()),
        scans=len(usable),
        scans_without_pose=len(scans) - len(usable),
        poses=options.poses,
        sensor=options.sensor,
        gamma=options.gamma,
        score=score,
    )


def score_map_files(
    map_folder: Path,
    log: Path,
    *,
    topics: TopicNames | None = None,
    align: bool = False,
    picture: Path | None = None,
    force: bool = False,
) -> MapScore:
    """Score a map folder against a log's world and true poses.

    Parameters
    ----------
    map_folder : Path
        A map folder as build-grid or localize writes it.
    log : Path
        A simulated log: it carries its world and ground truth.
    topics : TopicNames, optional
        Where the streams live in the log.
    align : bool
        Tie the map frame to the world by the best rigid fit of the map's own trajectory
        (``trajectory.tum`` in the folder, as localize writes it) onto the true poses, instead
        of by the map's anchor: the map's shape without its frame's error.
    picture : Path, optional
        A PNG to draw the map on with where it is wrong (free cells beyond walls red, wall
        gaps orange, the true free C-space's edge blue; :func:`render_map_errors`).
    force : bool
        Replace an existing ``picture``.

    Returns
    -------
    MapScore
        The map against the log's ground-truth C-space.

    Raises
    ------
    ThrunmapError
        When the log carries no world or no ground truth; when the map was made in another
        world (its metadata's ``world`` name) or its first scan lies outside the log's truth; with
        ``align``, when the folder has no trajectory or it does not overlap the truth in
        time; when ``picture`` exists without ``force``.
    """
    from ..evaluation.scoring import UnplacedMap, score_and_errors
    from ..render.common import atomic_save_image
    from ..render.maps import render_map_errors
    from ..sim.world import world_from_text  # evaluation reads ground truth as data

    check_outputs(picture, force=force)
    data = read_map(map_folder)
    reader = LogReader(log, topics or TopicNames())
    world_text = reader.world_text()
    if world_text is None:
        raise ThrunmapError(f"Log '{log}' carries no world; only simulated logs can be scored.")
    truth = reader.read(truth=True).truth
    if truth is None:
        raise ThrunmapError(f"Log '{log}' has no ground truth ('{reader.topics.truth}').")
    world = world_from_text(world_text)
    if other_world(data, world_name(world_text)):
        raise ThrunmapError(
            f"'{map_folder}' was made in another world than the log's ('{world.name}' in "
            f"'{log}'); score a map against a log of the world it was made in."
        )
    trajectory = None
    if align:
        path = map_folder / "trajectory.tum"
        if not path.is_file():
            raise ThrunmapError(
                f"'{path}' is missing: --align fits the map's own trajectory onto the truth; "
                "score a folder that localize wrote, or leave out --align."
            )
        trajectory = read_tum(path)
    try:
        score, errors = score_and_errors(data, world, truth, trajectory=trajectory)
    except UnplacedMap as err:
        raise ThrunmapError(
            f"Cannot place '{map_folder}' in '{log}': {err}; was the map made from this log?"
        ) from err
    if picture is not None:
        atomic_save_image(render_map_errors(data.probabilities, data.explored, errors), picture)
    return score
