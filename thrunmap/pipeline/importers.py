"""Importing logs recorded by other tools into the project's MCAP format."""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from itertools import pairwise
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..errors import ThrunmapError
from ..geometry import Pose, wrap_angle
from ..io.carmen import read_carmen
from ..io.logs import LogWriter
from ..io.records import OdomRecord, Record, ScanRecord
from ._files import check_outputs

__all__ = ["CarmenImport", "CarmenSummary", "drifted", "import_carmen"]


@dataclass(frozen=True)
class CarmenImport:
    """What ``thrunmap import carmen`` does (see its --help)."""

    drift: float = 0.0  # multiplier of the simulator's odometry error model; 0: as recorded
    seed: int = 0
    odometry_from: str = "auto"  # "odom" (ODOM lines), "laser" (the laser lines' poses), "auto"
    truth_from_scans: bool = False
    max_range: float = 81.83
    rear: bool = False
    force: bool = False
    tum: Path | None = None  # also write the laser lines' poses as a TUM trajectory


@dataclass(frozen=True)
class CarmenSummary:
    """What ``thrunmap import carmen`` converted.

    Attributes
    ----------
    out : str
        The MCAP log written.
    lines : int
        Lines read from the CARMEN log.
    scans : int
        Laser scans written (on /scan).
    odometry : int
        Odometry messages written (on /odom).
    odometry_from : str
        Where /odom came from: "ODOM lines" or "laser lines".
    malformed : dict of str to int
        Lines skipped, per kind (sorted by kind), as malformed or out of order.
    skipped : dict of str to int
        Lines of kinds the importer does not read, per kind (sorted by kind).
    readings : dict of str to int
        Laser readings that are not distances, per kind (sorted by kind): ``"no return"``
        (inf in the log, written as +Inf), ``"too close"`` (-inf) and ``"invalid"`` (nan or
        negative), both written as NaN; their lines are kept.
    messages : int
        Messages written to the log.
    duration : float
        Seconds from the first scan to the last.
    seconds : float
        Wall-clock seconds the import took.
    lines_per_second : float
        Lines read per wall-clock second.
    """

    out: str
    lines: int
    scans: int
    odometry: int
    odometry_from: str
    malformed: dict[str, int]
    skipped: dict[str, int]
    readings: dict[str, int]
    messages: int
    duration: float
    seconds: float
    lines_per_second: float

    def as_dict(self) -> dict[str, Any]:
        """Return the summary as JSON values (keys as the field names)."""
        return {
            "out": self.out,
            "lines": self.lines,
            "scans": self.scans,
            "odometry": self.odometry,
            "odometry_from": self.odometry_from,
            "malformed": dict(self.malformed),
            "skipped": dict(self.skipped),
            "readings": dict(self.readings),
            "messages": self.messages,
            "duration": self.duration,
            "seconds": self.seconds,
            "lines_per_second": self.lines_per_second,
        }


def drifted(poses: list[Pose], factor: float, seed: int) -> list[Pose]:
    """Simulate odometry drift along a trajectory.

    The result is what an odometer with the simulator's error model (scaled by ``factor``)
    would have measured along ``poses``: each increment is fed to the wheel-encoder model as
    a turn towards where the robot went, a straight drive there and a turn to its new
    heading (exact for any increment, sideways or backwards too, when the error is 0), and
    the measured motions are integrated from the first pose.

    Parameters
    ----------
    poses : list of Pose
        The trajectory, world frame, metres and radians.
    factor : float
        Scale of the simulator's odometry error model (0: no error).
    seed : int
        Seed of the error's random generator.

    Returns
    -------
    list of Pose
        The drifted trajectory, one pose per input pose, starting at ``poses[0]``, world
        frame, metres and radians.
    """
    from ..sim.robot import DriveLimits, Odometer, OdometryModel

    odometer = Odometer(OdometryModel().scaled(factor), DriveLimits(), np.random.default_rng(seed))
    out = [poses[0]]
    for a, b in pairwise(poses):
        step = b.relative_to(a)
        ds = math.hypot(step.x, step.y)
        if ds > 1e-9:
            # Face the direction of travel (or its opposite, driving backwards), drive, turn.
            face = math.atan2(step.y, step.x)
            if abs(face) > math.pi / 2:
                face, ds = float(wrap_angle(face + math.pi)), -ds
            odometer.step(0.0, face)
            odometer.step(ds, 0.0)
            odometer.step(0.0, float(wrap_angle(step.theta - face)))
        else:
            odometer.step(0.0, step.theta)
        out.append(poses[0].compose(odometer.pose))
    return out


def import_carmen(src: Path, out: Path, options: CarmenImport) -> CarmenSummary:
    """Convert a CARMEN log into an MCAP log.

    The log gets /scan (sensor_msgs/LaserScan), /odom and /tf (from ODOM lines, or from the
    laser lines' poses when there are none), and with ``truth_from_scans`` the laser lines'
    poses on /ground_truth (for corrected logs, whose laser poses are a reference
    trajectory).

    Parameters
    ----------
    src : Path
        The CARMEN log (plain or ``.gz``).
    out : Path
        The MCAP log to write.
    options : CarmenImport
        Where the odometry comes from, its drift, the truth, the laser's range.

    Returns
    -------
    CarmenSummary
        What was read and written.

    Raises
    ------
    ThrunmapError
        ``out`` or ``options.tum`` exists without ``force`` or lies under a file; ODOM lines
        asked for and none usable. A failed import leaves neither file behind.
    """
    check_outputs(out, options.tum, force=options.force)
    t0 = time.perf_counter()
    log = read_carmen(src, max_range=options.max_range, rear=options.rear)
    if options.odometry_from == "odom" and not log.odometry:
        raise ThrunmapError(
            f"CARMEN log '{src}' has no usable ODOM lines; pass --odometry-from laser to take "
            "the laser lines' poses."
        )
    if log.odometry and options.odometry_from != "laser":
        odom_t = [o.t for o in log.odometry]
        odom_p = [o.pose for o in log.odometry]
        vel = [(o.v, o.omega) for o in log.odometry]
        odom_source = "ODOM lines"
    else:
        odom_t = [s.t for s in log.scans]
        odom_p = [s.pose for s in log.scans]
        vel = [(0.0, 0.0)] * len(odom_p)
        odom_source = "laser lines"
    if options.drift > 0:
        odom_p = drifted(odom_p, options.drift, options.seed)
    records: list[tuple[float, int, Record]] = []
    for k, s in enumerate(log.scans):
        rec = ScanRecord(s.t, "laser", s.ranges, s.angle_min, s.angle_increment, 0.0, s.max_range)
        records.append((s.t, k, rec))
        if options.truth_from_scans:
            records.append((s.t, k, OdomRecord(s.t, "truth", s.pose, 0.0, 0.0)))
    for k, (t, p, (v, w)) in enumerate(zip(odom_t, odom_p, vel, strict=True)):
        records.append((t, len(log.scans) + k, OdomRecord(t, "odom", p, v, w)))
    records.sort(key=lambda r: (r[0], r[1]))
    metadata = {
        "importer": f"thrunmap {__version__}",
        "source": str(src),
        "format": "carmen",
        "odometry": odom_source,
        "odometry_drift": json.dumps({"factor": options.drift, "seed": options.seed}),
        "truth": "laser-line poses of the source log" if options.truth_from_scans else "none",
    }
    tum_written = False
    try:
        with LogWriter(out, metadata=metadata) as writer:
            for _, _, message in records:
                writer.write(message)
            if options.tum is not None:  # inside: a TUM that cannot be written drops the log
                from ..io.tum import write_tum
                from ..trajectory import Trajectory

                poses = Trajectory.of([s.t for s in log.scans], [s.pose for s in log.scans])
                write_tum(options.tum, poses)
                tum_written = True
    except BaseException as err:
        if tum_written and options.tum is not None:
            options.tum.unlink(missing_ok=True)
        if isinstance(err, OSError):
            where = err.filename or out
            raise ThrunmapError(f"Cannot write '{where}': {err.strerror}.") from err
        raise
    seconds = time.perf_counter() - t0
    return CarmenSummary(
        out=str(out),
        lines=log.lines,
        scans=len(log.scans),
        odometry=len(odom_t),
        odometry_from=odom_source,
        malformed=dict(sorted(log.malformed.items())),
        skipped=dict(sorted(log.skipped.items())),
        readings=dict(sorted(log.readings.items())),
        messages=writer.count,
        duration=log.scans[-1].t - log.scans[0].t,
        seconds=seconds,
        lines_per_second=log.lines / max(seconds, 1e-9),
    )
