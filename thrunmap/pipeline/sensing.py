"""The sensing stages: train-net and interpret.

Train-net turns simulated scans into a sensor model; interpret draws a log's scans and their
local maps ([Thr98] Fig. 3).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ThrunmapError
from ..io.logs import LogReader
from ..io.records import OdomRecord, ScanKind, ScanRecord, TopicNames
from ..sensing.classic import ClassicSonarModel
from ..sensing.laser import LaserBeamModel
from ..sensing.local_grid import Interpreter, LocalGrid
from ..sensing.network import SonarNetwork
from ._files import check_outputs, staged_outputs
from .sensors import check_sonar_layout

if TYPE_CHECKING:
    from ..sensing.training import TrainConfig, TrainReport

__all__ = ["InterpretResult", "interpret_log", "train_model"]


@dataclass(frozen=True)
class InterpretResult:
    """What ``thrunmap interpret`` drew.

    Attributes
    ----------
    log : str
        The MCAP log read.
    scans : tuple of int
        Indices of the scans drawn (0-based, counted on the sensor's topic), in the order given.
    png : str
        The picture written.
    sensor : str
        Which scans: "sonar" or "laser".
    interpreters : tuple of str
        The interpretations beside each scan, left to right ("network", "classic" or
        "beam model").
    resolution : float
        Cell size of the local maps, metres.
    """

    log: str
    scans: tuple[int, ...]
    png: str
    sensor: str
    interpreters: tuple[str, ...]
    resolution: float

    def as_dict(self) -> dict[str, Any]:
        """Return the result as JSON values (keys as the field names, tuples as lists)."""
        return {
            "log": self.log,
            "scans": list(self.scans),
            "png": self.png,
            "sensor": self.sensor,
            "interpreters": list(self.interpreters),
            "resolution": self.resolution,
        }


def train_model(
    config: TrainConfig,
    out: Path,
    *,
    progress: Callable[[str, float, float], None] | None = None,
    force: bool = False,
) -> tuple[TrainReport, Path, Path]:
    """Train the sonar network ([Thr98] section 2.1) and write the model and its report.

    The model goes to ``out``, the report beside it (``OUT.report.json`` and
    ``OUT.report.txt``).

    Parameters
    ----------
    config : TrainConfig
        Worlds, scans, ring size, epochs and seed of the training.
    out : Path
        The model file to write (``.npz``).
    progress : callable taking (str, float, float), optional
        Called with the phase, the amount done and the total.
    force : bool
        Replace the model and its report if they exist (refused before training otherwise).

    Returns
    -------
    report : TrainReport
        The scores of the network and the classic model on held-out scans.
    json_path, text_path : Path
        The two report files written.
    """
    from ..sensing.training import train_network

    base = out.with_suffix("")
    json_path = base.with_name(base.name + ".report.json")
    text_path = base.with_name(base.name + ".report.txt")
    # Refused before hours of training, written together after them.
    with staged_outputs(out, json_path, text_path, force=force) as staged:
        model, report = train_network(config, progress=progress)
        model.save(staged.path(out))
        # The files hold no timings (same config and seed, same bytes); --json has them.
        _write_text(
            staged.path(json_path),
            json.dumps(report.as_dict(seconds=False), indent=2, sort_keys=True) + "\n",
        )
        _write_text(staged.path(text_path), report.summary(seconds=False) + "\n")
    return report, json_path, text_path


def _write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (through a ``.part`` file)."""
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
    sensor: str = "network",
    topics: TopicNames | None = None,
    force: bool = False,
) -> InterpretResult:
    """Render chosen scans of a log and their interpretations side by side ([Thr98] Fig. 3).

    Per scan: the scan from above, then the local occupancy maps (network and classic for
    sonar, the beam model for laser).

    Parameters
    ----------
    log : Path
        The MCAP log.
    scans : sequence of int
        Indices of the scans to draw (0-based, counted on the sensor's topic).
    out : Path
        The PNG to write.
    model : Path, optional
        A sonar network model file (default: the one shipped for the ring size).
    resolution : float
        Cell size of the local maps, metres.
    sensor : {"network", "classic", "laser"}
        The sonar network beside the classic model ([Thr98] Fig. 3), the classic model
        alone, or the laser beam model.
    topics : TopicNames, optional
        Topic names, for logs from other tools.
    force : bool
        Replace ``out`` if it exists.

    Returns
    -------
    InterpretResult
        What was drawn: the log, the scans, the picture, the sensor, the interpreters' names
        and the resolution (metres).
    """
    from ..render import atomic_save_image, render_interpretation_sheet, render_scan_panel

    check_outputs(out, force=force)
    reader = LogReader(log, topics or TopicNames())
    if sensor not in ("network", "classic", "laser"):
        raise ValueError(f"sensor must be network, classic or laser, not {sensor!r}")
    kind: ScanKind = "laser" if sensor == "laser" else "sonar"
    topic = reader.topics.sonar if kind == "sonar" else reader.topics.laser
    reader.require(topic, "sensor_msgs/msg/LaserScan", option=f"--{kind}-topic", what=kind)
    wanted = set(scans)
    found: dict[int, ScanRecord] = {}
    truth: list[OdomRecord] = []
    n = 0
    for rec in reader.records(include=(kind, "truth")):
        if isinstance(rec, ScanRecord):
            if n in wanted:
                found[n] = rec
            n += 1
        elif isinstance(rec, OdomRecord):
            truth.append(rec)
    missing = sorted(wanted - set(found))
    if missing:
        raise ThrunmapError(
            f"Log '{log}' has {n} {kind} scans (0..{n - 1}); scan {missing[0]} is out of range."
        )
    first = found[scans[0]]
    interpreters: dict[str, Interpreter]
    if kind == "sonar":
        count = len(first.ranges)
        net = SonarNetwork.load(model, resolution=resolution, count=count)
        check_sonar_layout(log, first, net)
        classic = ClassicSonarModel(count=count, max_range=net.max_range, resolution=resolution)
        # network: Fig. 3, the network beside the classic model; classic: the classic alone.
        interpreters = {"network": net, "classic": classic} if sensor == "network" else {}
        interpreters["classic"] = classic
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
    return InterpretResult(
        log=str(log),
        scans=tuple(scans),
        png=str(out),
        sensor=sensor,
        interpreters=tuple(interpreters),
        resolution=resolution,
    )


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
