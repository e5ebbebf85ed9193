"""CARMEN logs: the text format of the Radish data sets (Intel Research Lab, ACES, ...).

One message per line; the last field is the logger's timestamp (seconds), which this reader
takes as the message time. Understood:

- ``ODOM x y theta tv rv accel timestamp host logger_timestamp``
- ``FLASER n r_1 .. r_n x y theta odom_x odom_y odom_theta timestamp host logger_timestamp``
  (also ``RLASER``, the rear laser, skipped unless asked for): n beams over 180 degrees from
  -90 degrees, one every 180/n degrees.
- ``ROBOTLASER1 type start_angle fov resolution max_range accuracy remission_mode n r_1 .. r_n
  m e_1 .. e_m laser_x laser_y laser_theta robot_x robot_y robot_theta tv rv forward_safety
  side_safety turn_axis timestamp host logger_timestamp``

A reading that is not a distance is kept as REP 117 has it, and counted per kind
(:attr:`CarmenLog.readings`), so one bad reading does not lose its line: ``inf`` is no return
within range (+inf, as a laser log's +Inf), ``-inf`` too close to measure and ``nan`` or a
negative number invalid (both NaN, saying nothing). A reading beyond the maximum range is a no
return at the maximum range (the SICK code), as readings at it are.

``PARAM``, ``SYNC``, ``NEFF``, ``TRUEPOS`` and other messages, comment lines (``#``) and blank
lines are skipped; a line of a known kind that does not parse is counted per kind, never
raised, so one damaged line does not lose a 40-minute log. So is a message whose time is not
after the previous one of its kind ("ODOM out of order"): some published logs hold odometry
lines with zero or repeated timestamps, which no trajectory can follow. Written by hand because no
maintained Python package reads CARMEN logs.
"""

from __future__ import annotations

import gzip
import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import ThrunmapError
from ..geometry import Pose

__all__ = ["CarmenError", "CarmenLog", "CarmenOdom", "CarmenScan", "read_carmen"]

SKIPPED = frozenset({"PARAM", "SYNC", "NEFF", "TRUEPOS", "GPSNMEA", "NMEAGGA", "NMEARMC"})


class CarmenError(ThrunmapError):
    """A CARMEN log cannot be used."""


@dataclass(frozen=True)
class CarmenScan:
    """One laser scan and the robot pose the log gives with it.

    The pose is odometry in raw logs, a corrected pose in corrected ones.

    Attributes
    ----------
    t : float
        The logger's timestamp, seconds.
    ranges : (n,) ndarray of float32
        The readings, metres; ``max_range`` for no return (the log's code), +inf for no return
        within range, NaN for a reading too close to measure or invalid.
    angle_min : float
        Direction of the first beam, radians, robot frame.
    angle_increment : float
        Angle from one beam to the next, radians.
    max_range : float
        The laser's maximum range, metres; readings there or beyond are no return.
    pose : Pose
        The robot pose logged with the scan, the log's frame, metres and radians.
    """

    t: float
    ranges: NDArray[np.float32]
    angle_min: float
    angle_increment: float
    max_range: float
    pose: Pose


@dataclass(frozen=True)
class CarmenOdom:
    """One odometry message.

    Attributes
    ----------
    t : float
        The logger's timestamp, seconds.
    pose : Pose
        The odometry pose, odometry frame, metres and radians.
    v : float
        Translational velocity, metres per second.
    omega : float
        Rotational velocity, radians per second.
    """

    t: float
    pose: Pose
    v: float
    omega: float


@dataclass
class CarmenLog:
    """What :func:`read_carmen` took from a log, and what it could not use.

    Attributes
    ----------
    scans : list of CarmenScan
        The laser scans, in time order.
    odometry : list of CarmenOdom
        The odometry messages, in time order.
    malformed : Counter of str
        Lines of a known kind that did not parse or came out of order, per kind
        (``"ODOM out of order"`` for the latter).
    skipped : Counter of str
        Lines of other kinds, per kind.
    readings : Counter of str
        Laser readings of the scans kept that are not distances, per kind: ``"no return"``
        (inf), ``"too close"`` (-inf), ``"invalid"`` (nan or negative).
    lines : int
        Lines read, comments and blank lines included.
    """

    scans: list[CarmenScan] = field(default_factory=list)
    odometry: list[CarmenOdom] = field(default_factory=list)
    malformed: Counter[str] = field(default_factory=Counter)
    skipped: Counter[str] = field(default_factory=Counter)
    readings: Counter[str] = field(default_factory=Counter)
    lines: int = 0


def _open_text(path: Path) -> list[str]:
    """Return the lines of a plain or gzipped text file, or raise CarmenError."""
    try:
        if path.suffix == ".gz":
            with gzip.open(path, "rt", encoding="utf-8", errors="replace") as f:
                return f.read().splitlines()
        return path.read_text(encoding="utf-8", errors="replace").splitlines()
    except FileNotFoundError:
        raise CarmenError(f"CARMEN log '{path}' does not exist; check the path.") from None
    except (OSError, EOFError, gzip.BadGzipFile) as err:
        raise CarmenError(f"CARMEN log '{path}' cannot be read: {err}.") from err


def _floats(fields: list[str]) -> list[float]:
    """Parse fields as finite floats (ValueError otherwise)."""
    values = [float(v) for v in fields]
    if not all(math.isfinite(v) for v in values):
        raise ValueError("not finite")
    return values


def _readings(fields: list[str], max_range: float) -> NDArray[np.float32]:
    """Parse laser readings (ValueError if one is not a number), as the module docstring says.

    ``inf`` stays +inf, ``-inf`` and negative numbers become NaN, readings beyond
    ``max_range`` become ``max_range``.
    """
    ranges = np.array([float(v) for v in fields], dtype=np.float32)
    top = np.float32(max_range)
    ranges[np.isneginf(ranges) | (ranges < 0)] = np.nan
    ranges[np.isfinite(ranges) & (ranges > top)] = top
    return ranges


def _count_readings(counts: Counter[str], fields: list[str], ranges: NDArray[np.float32]) -> None:
    """Count the readings of a kept scan that are not distances, per kind."""
    if np.isfinite(ranges).all():
        return
    raw = np.array([float(v) for v in fields])
    for kind, mask in (
        ("no return", np.isposinf(raw)),
        ("too close", np.isneginf(raw)),
        ("invalid", np.isnan(raw) | (np.isfinite(raw) & (raw < 0))),
    ):
        n = int(mask.sum())
        if n:
            counts[kind] += n


def _flaser(f: list[str], default_max: float) -> CarmenScan:
    """Parse the fields of an FLASER or RLASER line (ValueError or IndexError if malformed)."""
    n = int(f[1])
    if n <= 0 or len(f) < 2 + n + 9:
        raise ValueError("short")
    ranges = _readings(f[2 : 2 + n], default_max)
    x, y, th = _floats(f[2 + n : 5 + n])
    t = float(f[-1])
    inc = math.pi / n
    return CarmenScan(t, ranges, -math.pi / 2, inc, default_max, Pose(x, y, th))


def _robotlaser(f: list[str]) -> CarmenScan:
    """Parse the fields of a ROBOTLASER1 line (ValueError or IndexError if malformed)."""
    start, _fov, res, max_range = _floats(f[2:6])
    n = int(f[8])
    if n <= 0 or res <= 0 or max_range <= 0:
        raise ValueError("bad header")
    ranges = _readings(f[9 : 9 + n], max_range)
    m = int(f[9 + n])
    rest = f[10 + n + m :]
    if m < 0 or len(rest) < 14:
        raise ValueError("short")
    x, y, th = _floats(rest[3:6])
    return CarmenScan(float(f[-1]), ranges, start, res, max_range, Pose(x, y, th))


def _odom(f: list[str]) -> CarmenOdom:
    """Parse the fields of an ODOM line (ValueError or IndexError if malformed)."""
    if len(f) < 10:
        raise ValueError("short")
    x, y, th, tv, rv = _floats(f[1:6])
    return CarmenOdom(float(f[-1]), Pose(x, y, th), tv, rv)


def read_carmen(path: Path, *, max_range: float = 81.83, rear: bool = False) -> CarmenLog:
    """Parse a CARMEN log (plain or .gz).

    Lines that do not parse are counted in :attr:`CarmenLog.malformed`, never raised.

    Parameters
    ----------
    path : Path
        The log file; ``.gz`` is read through gzip.
    max_range : float
        Maximum range of FLASER and RLASER scans, metres: those lines carry none, and
        readings at or beyond it (81.83 m, the SICK code for "no return" in the Radish logs)
        are no returns.
    rear : bool
        Read RLASER lines instead of FLASER ones.

    Returns
    -------
    CarmenLog

    Raises
    ------
    CarmenError
        The log does not exist, cannot be read, is empty, or has no laser lines.
    """
    path = Path(path)
    log = CarmenLog()
    laser_kind = "RLASER" if rear else "FLASER"
    last = {"laser": -math.inf, "odom": -math.inf}
    for line in _open_text(path):
        log.lines += 1
        f = line.split()
        if not f or f[0].startswith("#"):
            continue
        kind = f[0]
        try:
            if kind in (laser_kind, "ROBOTLASER1"):
                scan = _flaser(f, max_range) if kind == laser_kind else _robotlaser(f)
                if scan.t <= last["laser"]:
                    log.malformed[f"{kind} out of order"] += 1
                    continue
                last["laser"] = scan.t
                log.scans.append(scan)
                first = 2 if kind == laser_kind else 9
                _count_readings(log.readings, f[first : first + len(scan.ranges)], scan.ranges)
            elif kind == "ODOM":
                odom = _odom(f)
                if odom.t <= last["odom"]:
                    log.malformed["ODOM out of order"] += 1
                    continue
                last["odom"] = odom.t
                log.odometry.append(odom)
            else:
                log.skipped[kind] += 1
        except (ValueError, IndexError):
            log.malformed[kind] += 1
    if log.lines == 0:
        raise CarmenError(f"CARMEN log '{path}' is empty.")
    if not log.scans:
        raise CarmenError(
            f"CARMEN log '{path}' has no laser lines ({laser_kind} or ROBOTLASER1); "
            f"it has {log.lines} lines"
            + (f", {sum(log.malformed.values())} of them malformed" if log.malformed else "")
            + "."
        )
    return log
