"""The thin layer the CLI calls: each function runs one stage from files to files."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from . import __version__
from .errors import ThrunmapError
from .geometry import GridSpec, Pose
from .logs import LogReader, LogWriter, OdomRecord, ScanRecord, TopicNames
from .occupancy import MapData, OccupancyGrid, read_map, read_map_server, write_map
from .sensor_model import (
    ClassicSonarModel,
    Interpreter,
    LaserBeamModel,
    LocalGrid,
    SonarNetwork,
)
from .simulator import SimConfig, SimSummary, run_simulation
from .topology import TopologyOptions, extract_topology, prune, statistics, to_node_link
from .trajectory import Trajectory, read_tum
from .world import World, load_world

if TYPE_CHECKING:
    from .training import TrainConfig, TrainReport

__all__ = [
    "FreeSpace",
    "GridOptions",
    "build_grid",
    "export_ground_truth_map",
    "extract_topology_files",
    "interpret_log",
    "load_free_space",
    "score_map_files",
    "simulate_to_log",
    "train_model",
]


def simulate_to_log(
    world: str | Path | World,
    out: Path,
    config: SimConfig,
    *,
    progress: Callable[[float], None] | None = None,
) -> tuple[World, SimSummary, int]:
    """Simulate a run in ``world`` and write it to ``out`` (MCAP, via ``out.part``).

    Returns the world, the run's summary and the number of messages written.
    """
    w = world if isinstance(world, World) else load_world(world)
    with LogWriter(out, metadata=config.metadata(w), world_text=w.source) as writer:
        summary = run_simulation(w, config, writer.write, progress=progress)
    return w, summary, writer.count


def train_model(
    config: TrainConfig,
    out: Path,
    *,
    progress: Callable[[str, float, float], None] | None = None,
) -> tuple[TrainReport, Path, Path]:
    """Train the sonar network, write the model to ``out`` and its report beside it
    (``OUT.report.json`` and ``OUT.report.txt``). Returns the report and the two report paths."""
    from .training import train_network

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
    from .render import atomic_save_image, render_interpretation_sheet, render_scan_panel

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
        _check_sonar_layout(log, first, net)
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


def _check_sonar_layout(log: Path, scan: ScanRecord, net: SonarNetwork) -> None:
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
    from .raster import obstacle_grid, world_grid_spec  # evaluation reads ground truth as data
    from .world import world_from_text

    pose = min(truth, key=lambda r: abs(r.t - t)).pose
    world = world_from_text(world_text)
    spec = world_grid_spec(world, 0.05)
    occ = obstacle_grid(world, spec, t=t)
    half = grid.half
    offsets = (np.arange(grid.size) - half) * grid.resolution
    lx, ly = np.meshgrid(offsets, offsets)
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    wx, wy = pose.x + c * lx - s * ly, pose.y + s * lx + c * ly
    r = np.floor((wy - spec.origin_y) / spec.resolution).astype(int)
    q = np.floor((wx - spec.origin_x) / spec.resolution).astype(int)
    inside = (r >= 0) & (r < spec.rows) & (q >= 0) & (q < spec.cols)
    window = np.zeros(lx.shape, dtype=bool)
    window[inside] = occ[r[inside], q[inside]]
    return window


@dataclass(frozen=True)
class GridOptions:
    """What ``thrunmap build-grid`` integrates and how (see its --help)."""

    poses: str = "odom"  # "odom", "truth", or a TUM file path
    sensor: str = "network"  # "network", "classic" or "laser"
    model: Path | None = None
    resolution: float = 0.15
    extent: tuple[float, float, float, float] | None = None
    gamma: float = 0.9999
    init_map: Path | None = None
    mcap: Path | None = None
    force: bool = False
    score: bool = True
    extent_margin: float = 1.0
    update_margin: float = 0.15


def _scan_poses(
    log: Path, reader: LogReader, options: GridOptions, kind: str
) -> tuple[list[ScanRecord], Trajectory, Trajectory | None]:
    """The scans, the trajectory that places them, and the truth (None without it)."""
    names = reader.topics
    if options.poses == "truth" and not reader.has(names.truth):
        raise ThrunmapError(
            f"Log '{log}' has no ground truth ('{names.truth}'); use --poses odom or --poses FILE."
        )
    if options.poses == "odom":
        reader.require(names.odom, "nav_msgs/msg/Odometry", option="--odom-topic", what="odometry")
    scans: list[ScanRecord] = []
    odom_t: list[float] = []
    truth_t: list[float] = []
    odom_p: list[Pose] = []
    truth_p: list[Pose] = []
    # Read only what is needed: the scans, the odometry if it places them, the truth if it
    # places them or the map will be scored.
    wanted: tuple[str, ...] = (kind,)
    if options.poses == "odom":
        wanted += ("odom",)
    if options.poses == "truth" or options.score:
        wanted += ("truth",)
    for rec in reader.records(include=wanted):
        if isinstance(rec, ScanRecord):
            scans.append(rec)
        elif isinstance(rec, OdomRecord):
            (odom_t if rec.source == "odom" else truth_t).append(rec.t)
            (odom_p if rec.source == "odom" else truth_p).append(rec.pose)
    if not scans:
        raise ThrunmapError(f"Log '{log}' has no {kind} scans to integrate.")
    truth = Trajectory.of(truth_t, truth_p) if truth_t else None
    if options.poses == "odom":
        track = Trajectory.of(odom_t, odom_p)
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


def _interpreter(log: Path, options: GridOptions, first: ScanRecord) -> Interpreter:
    if options.sensor == "laser":
        return LaserBeamModel(
            first.angle_min,
            first.angle_increment,
            len(first.ranges),
            max_range=first.range_max,
            resolution=options.resolution,
        )
    net = SonarNetwork.load(options.model, resolution=options.resolution, count=len(first.ranges))
    _check_sonar_layout(log, first, net)
    if options.sensor == "classic":
        return ClassicSonarModel(
            count=net.count, max_range=net.max_range, resolution=options.resolution
        )
    return net


def _grid_spec(
    options: GridOptions, xy: NDArray[np.float64], reach: float, init: MapData | None
) -> GridSpec:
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
) -> dict[str, Any]:
    """Integrate a log's scans into an occupancy grid and write the map folder ``out``
    (through ``out.part``; an existing folder is replaced only with ``force``). Scores it
    against the log's world when the log carries one. Returns the summary."""
    from .render import render_map

    if out.exists() and not options.force:
        raise ThrunmapError(f"Output folder '{out}' exists; pass --force to replace it.")
    reader = LogReader(log, topics or TopicNames())
    kind = "laser" if options.sensor == "laser" else "sonar"
    topic = reader.topics.laser if kind == "laser" else reader.topics.sonar
    reader.require(topic, "sensor_msgs/msg/LaserScan", option=f"--{kind}-topic", what=kind)
    init = read_map(options.init_map) if options.init_map is not None else None
    if init is not None and abs(init.spec.resolution - options.resolution) > 1e-9:
        raise ThrunmapError(
            f"Initial map '{options.init_map}' has resolution "
            f"{init.spec.resolution:g} m; pass --resolution "
            f"{init.spec.resolution:g} to continue it."
        )
    scans, track, truth = _scan_poses(log, reader, options, kind)
    interp = _interpreter(log, options, scans[0])
    placed = [(scan, track.at(scan.t, tolerance=0.25)) for scan in scans]
    usable = [(scan, pose) for scan, pose in placed if pose is not None]
    if not usable:
        raise ThrunmapError(
            f"Log '{log}': no scan has a pose (scans and poses do not overlap in time)."
        )
    xy = np.array([[p.x, p.y] for _, p in usable])
    spec = _grid_spec(options, xy, interp.grid.max_range, init)
    grid = OccupancyGrid(spec, gamma=options.gamma, update_margin=options.update_margin)
    if init is not None:
        r0 = round((init.spec.origin_y - spec.origin_y) / spec.resolution)
        c0 = round((init.spec.origin_x - spec.origin_x) / spec.resolution)
        lo = np.zeros(spec.shape)
        ex = np.zeros(spec.shape, dtype=bool)
        lo[r0 : r0 + init.spec.rows, c0 : c0 + init.spec.cols] = init.log_odds
        ex[r0 : r0 + init.spec.rows, c0 : c0 + init.spec.cols] = init.explored
        grid.set_log_odds(lo, ex)
    chunk = 64
    for start in range(0, len(usable), chunk):
        block = usable[start : start + chunk]
        maps = interp.local_maps(np.stack([s.ranges for s, _ in block]))
        for local, (_, pose) in zip(maps, block, strict=True):
            grid.integrate(local, pose, local_resolution=interp.grid.resolution)
        if progress is not None:
            progress(start + len(block))
    first_scan, first_pose = usable[0]
    metadata = {
        "log": str(log),
        "poses": options.poses,
        "sensor": options.sensor,
        "model": str(options.model) if options.model else None,
        "gamma": options.gamma,
        "resolution": options.resolution,
        "scans": len(usable),
        "scans_without_pose": len(scans) - len(usable),
        "init_map": str(options.init_map) if options.init_map else None,
        "anchor": {"t": first_scan.t, "pose": [first_pose.x, first_pose.y, first_pose.theta]},
        "thrunmap": __version__,
    }
    score = None
    world_text = reader.world_text() if options.score else None
    if world_text is not None and truth is not None:
        from .scoring import score_map
        from .world import world_from_text  # evaluation reads ground truth as data

        data = MapData(
            spec,
            grid.probabilities.astype(np.float32),
            grid.log_odds.astype(np.float32),
            grid.explored,
            metadata,
        )
        score = score_map(data, world_from_text(world_text), truth)
    picture = render_map(grid.probabilities, grid.explored, path_xy=xy, spec=spec)
    _write_map_folder(out, grid, metadata, picture, score, force=options.force)
    if options.mcap is not None:
        with LogWriter(options.mcap) as writer:
            writer.occupancy_grid(scans[-1].t, spec, grid.probabilities, grid.explored)
    return {
        "map": str(out),
        "rows": spec.rows,
        "cols": spec.cols,
        "resolution": spec.resolution,
        "origin": [spec.origin_x, spec.origin_y],
        "explored_cells": int(grid.explored.sum()),
        **{
            k: v
            for k, v in metadata.items()
            if k in ("scans", "scans_without_pose", "poses", "sensor", "gamma")
        },
        "score": score,
    }


@contextmanager
def _output_folder(out: Path, *, force: bool) -> Iterator[Path]:
    """Yield a temporary folder ``out.part`` to fill; on success it replaces ``out`` (which
    may exist only with ``force``), on failure it is removed and ``out`` is left as it was."""
    import shutil

    if out.exists() and not force:
        raise ThrunmapError(f"Output folder '{out}' exists; pass --force to replace it.")
    part = out.with_name(out.name + ".part")
    if part.exists():
        shutil.rmtree(part)
    part.mkdir(parents=True)
    try:
        yield part
        if out.exists():
            old = out.with_name(out.name + ".old")
            if old.exists():
                shutil.rmtree(old)
            os.replace(out, old)
            os.replace(part, out)
            shutil.rmtree(old)
        else:
            os.replace(part, out)
    finally:
        if part.exists():
            shutil.rmtree(part)


def _write_map_folder(
    out: Path,
    grid: OccupancyGrid,
    metadata: dict[str, Any],
    picture: Any,
    score: dict[str, Any] | None,
    *,
    force: bool,
) -> None:
    """The map folder: map_server files, npz, pictures and the score."""
    import io

    from .render import render_relief

    with _output_folder(out, force=force) as part:
        buf = io.BytesIO()
        picture.save(buf, format="PNG")
        write_map(part, grid, metadata, png=buf.getvalue())
        render_relief(grid.probabilities).save(part / "map_relief.png", format="PNG")
        if score is not None:
            (part / "map_score.json").write_text(json.dumps(score, indent=2, sort_keys=True) + "\n")


def score_map_files(
    map_folder: Path, log: Path, *, topics: TopicNames | None = None
) -> dict[str, Any]:
    """Score a map folder against a log's world and true poses."""
    from .scoring import score_map
    from .world import world_from_text  # evaluation reads ground truth as data

    data = read_map(map_folder)
    reader = LogReader(log, topics or TopicNames())
    world_text = reader.world_text()
    if world_text is None:
        raise ThrunmapError(f"Log '{log}' carries no world; only simulated logs can be scored.")
    truth_t: list[float] = []
    truth_p: list[Pose] = []
    for rec in reader.records(include=("truth",)):
        if isinstance(rec, OdomRecord):
            truth_t.append(rec.t)
            truth_p.append(rec.pose)
    if not truth_t:
        raise ThrunmapError(f"Log '{log}' has no ground truth ('{reader.topics.truth}').")
    return score_map(data, world_from_text(world_text), Trajectory.of(truth_t, truth_p))


@dataclass(frozen=True)
class FreeSpace:
    """A free-space mask (True = free, row 0 at the lowest y) with its grid geometry."""

    free: NDArray[np.bool_]
    resolution: float
    origin: tuple[float, float]
    source: str


def load_free_space(
    path: Path,
    *,
    threshold: float = 0.5,
    resolution: float | None = None,
    free_level: int = 250,
) -> FreeSpace:
    """Free space of a map folder (explored cells with P(occupied) below ``threshold``), a
    map_server yaml (its free cells; unknown counts as occupied), or an image (grey value of at
    least ``free_level`` is free; ``resolution`` m per pixel must be given)."""
    from PIL import Image, UnidentifiedImageError

    if not path.exists():
        raise ThrunmapError(
            f"Map '{path}' does not exist; give a map folder, a map_server yaml or an image."
        )
    if path.is_dir():
        data = read_map(path)
        free = data.explored & (data.probabilities < threshold)
        return FreeSpace(
            free, data.spec.resolution, (data.spec.origin_x, data.spec.origin_y), str(path)
        )
    if path.suffix in (".yaml", ".yml"):
        spec, tri = read_map_server(path)
        return FreeSpace(tri == 0, spec.resolution, (spec.origin_x, spec.origin_y), str(path))
    if resolution is None:
        raise ThrunmapError(f"Map '{path}' is an image: pass --resolution (metres per pixel).")
    try:
        with Image.open(path) as img:
            grey = np.asarray(img.convert("L"))
    except (UnidentifiedImageError, OSError) as err:
        raise ThrunmapError(f"Map '{path}' is not a readable image or map ({err}).") from err
    return FreeSpace(
        np.ascontiguousarray(grey[::-1] >= free_level), resolution, (0.0, 0.0), str(path)
    )


def extract_topology_files(
    space: FreeSpace,
    out: Path,
    options: TopologyOptions,
    *,
    prune_graph: bool,
    force: bool,
    largest_only: bool = True,
) -> dict[str, Any]:
    """Extract the topology of ``space`` and write ``out``: topology.json (node-link),
    regions.npy, topology.png (Fig. 13 a-f), and with ``prune_graph`` the pruned pair too.
    With ``largest_only`` only the largest connected part of free space is kept (a built map's
    specks of free space beyond its walls are no places to plan through)."""
    from scipy import ndimage

    from .render import render_topology_panels

    free = space.free
    if largest_only and free.any():
        labels, n = ndimage.label(free)
        if n > 1:
            sizes = np.bincount(labels.ravel())[1:]
            free = labels == 1 + int(np.argmax(sizes))
    topo = extract_topology(free, space.resolution, options=options, origin=space.origin)
    pruned = prune(topo) if prune_graph else None
    extra = {"source": space.source, "options": asdict(options)}
    result: dict[str, Any] = {"topology": str(out), "unpruned": statistics(topo)}
    with _output_folder(out, force=force) as part:
        _write_json(part / "topology.json", to_node_link(topo, extra=extra))
        np.save(part / "regions.npy", topo.labels)
        render_topology_panels(topo, pruned=pruned).save(part / "topology.png", format="PNG")
        if pruned is not None:
            _write_json(part / "topology_pruned.json", to_node_link(pruned, extra=extra))
            np.save(part / "regions_pruned.npy", pruned.labels)
            result["pruned"] = statistics(pruned)
    return result


def _write_json(path: Path, data: Any) -> None:
    path.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")


def export_ground_truth_map(world: World, out: Path, *, resolution: float, force: bool) -> Path:
    """Write a world's ground-truth C-space as a map folder (free where the robot can reach
    and stand, occupied elsewhere; everything explored), for extract-topology and Nav2."""
    from .raster import reachable_free, world_grid_spec
    from .render import render_map

    spec = world_grid_spec(world, resolution)
    free = reachable_free(world, spec)
    grid = OccupancyGrid(spec, gamma=1.0)
    grid.set_log_odds(np.where(free, -12.0, 12.0), np.ones(spec.shape, dtype=bool))
    metadata = {
        "world": world.name,
        "poses": "ground truth",
        "sensor": "ground truth",
        "resolution": resolution,
        "thrunmap": __version__,
    }
    picture = render_map(grid.probabilities, grid.explored)
    _write_map_folder(out, grid, metadata, picture, None, force=force)
    return out
