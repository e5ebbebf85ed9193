"""``thrunmap info``: what a log holds, and, when it carries ground truth, how good it is.

Like ``ros2 bag info`` plus the figures a mapping user wants first: distance driven, how far
dead reckoning drifted from the truth, and how often the sonar told the truth (its readings
compared with noise-free ranges cast in the log's own world at the true poses).
"""

from __future__ import annotations

import json
import math
from bisect import bisect_left
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import LogError, ThrunmapError
from ..geometry import Pose, wrap_angle
from ..io.logs import LogReader
from ..io.records import OdomRecord, PeopleRecord, ScanRecord, TopicNames
from ..trajectory import Trajectory

__all__ = ["LogInfo", "SonarStats", "log_info"]


@dataclass
class SonarStats:
    """Sonar readings against the noise-free range.

    For readings whose true range is within
    the sensor's reach; ``out_of_range`` counts those with nothing to see.

    Attributes
    ----------
    readings : int
        Valid readings whose true range is within reach.
    correct : int
        Of those, readings within ``tolerance`` of the true range.
    short, long : int
        Readings shorter or longer than the true range by more than ``tolerance``.
    no_echo : int
        Readings at the maximum range (no echo).
    out_of_range : int
        Valid readings with nothing within reach to see.
    tolerance : float
        Largest error of a correct reading, metres.
    """

    readings: int = 0
    correct: int = 0
    short: int = 0
    long: int = 0
    no_echo: int = 0
    out_of_range: int = 0
    tolerance: float = 0.10

    def fractions(self) -> dict[str, float]:
        """Return the outcomes as fractions of ``readings``.

        Returns
        -------
        dict of str to float
            ``correct``, ``short``, ``long`` and ``no_echo``, each in [0, 1] (0 with no
            readings).
        """
        n = max(self.readings, 1)
        return {
            "correct": self.correct / n,
            "short": self.short / n,
            "long": self.long / n,
            "no_echo": self.no_echo / n,
        }


@dataclass
class LogInfo:
    """The summary ``thrunmap info`` prints.

    Attributes
    ----------
    path : str
        The log's path.
    size_bytes : int
        The file's size, bytes.
    topics : dict of str to dict
        Topic -> ``{"type": message type, "count": messages}``.
    start, end : float
        Times of the first and last message, seconds.
    metadata : dict of str to str
        The ``thrunmap`` metadata record ({} for logs from other tools).
    has_world : bool
        Whether a valid world is attached.
    scans : dict of str to int
        Scan kind -> number of scans.
    invalid_ranges : dict of str to int
        Topic -> NaN ranges met (invalid readings, skipped).
    no_return_ranges : dict of str to int
        Topic -> +Inf ranges met (no return within range, REP 117; kept).
    too_close_ranges : dict of str to int
        Topic -> -Inf ranges met (too close to measure, skipped).
    out_of_range_ranges : dict of str to int
        Topic -> finite ranges below range_min or above range_max (skipped).
    log_time_backwards : dict of str to int
        Topic -> messages whose log time is before the previous one's (the recorder's clock
        stepped back; the records keep their header stamps).
    distance : float or None
        Distance driven (by the truth, else by odometry), metres; None with under 2 poses.
    dead_reckoning : dict of str to float or None
        ``final_position``, ``max_position`` (metres), ``final_heading_deg``,
        ``max_heading_deg`` (degrees) of odometry anchored at the first true pose; None
        without truth and odometry.
    sonar : SonarStats or None
        Sonar readings against noise-free ranges; None without a world, truth or sonar.
    world : World or None
        The attached world, when valid.
    truth_xy, odom_xy : (N, 2) ndarray of float64 or None
        True and anchored odometry positions, map frame, metres (for pictures).
    sonar_points : (K, 2) ndarray of float64 or None
        End points of the echoes of every tenth sonar scan, map frame, metres.
    """

    path: str
    size_bytes: int
    topics: dict[str, dict[str, Any]]
    start: float
    end: float
    metadata: dict[str, str]
    has_world: bool
    scans: dict[str, int] = field(default_factory=dict)
    invalid_ranges: dict[str, int] = field(default_factory=dict)
    no_return_ranges: dict[str, int] = field(default_factory=dict)
    too_close_ranges: dict[str, int] = field(default_factory=dict)
    out_of_range_ranges: dict[str, int] = field(default_factory=dict)
    log_time_backwards: dict[str, int] = field(default_factory=dict)
    distance: float | None = None
    dead_reckoning: dict[str, float] | None = None
    sonar: SonarStats | None = None
    world: Any = None
    # Paths for pictures (not part of the JSON): truth, and odometry anchored at the first
    # true pose, (N, 2) metres in the map frame; the first sonar scans' end points.
    truth_xy: np.ndarray | None = None
    odom_xy: np.ndarray | None = None
    sonar_points: np.ndarray | None = None

    @property
    def duration(self) -> float:
        """Time from the first to the last message, seconds."""
        return self.end - self.start

    def as_dict(self) -> dict[str, Any]:
        """Return the summary as JSON values (``thrunmap info --json``).

        Returns
        -------
        dict
            Path, size (bytes), topics, start, end and duration (seconds), the metadata
            record (each value that is JSON text decoded into JSON values, also where such
            text sits inside a decoded value, as the simulator stores structured values;
            other values as strings), whether a world is attached, scan counts, the range
            counts per topic (invalid, no return, too close, out of range), log times running
            backwards per topic, distance driven (metres), dead-reckoning errors and, when
            computed, the sonar statistics.
        """
        out = {
            "path": self.path,
            "size_bytes": self.size_bytes,
            "topics": self.topics,
            "start": self.start,
            "end": self.end,
            "duration": self.duration,
            "metadata": {k: _json_value(v) for k, v in self.metadata.items()},
            "has_world": self.has_world,
            "scans": self.scans,
            "invalid_ranges": self.invalid_ranges,
            "no_return_ranges": self.no_return_ranges,
            "too_close_ranges": self.too_close_ranges,
            "out_of_range_ranges": self.out_of_range_ranges,
            "log_time_backwards": self.log_time_backwards,
            "distance": self.distance,
            "dead_reckoning": self.dead_reckoning,
        }
        if self.sonar is not None:
            out["sonar"] = {
                "readings": self.sonar.readings,
                "out_of_range": self.sonar.out_of_range,
                "tolerance": self.sonar.tolerance,
                **self.sonar.fractions(),
            }
        return out

    def range_notes(self) -> list[str]:
        """Return one line per topic on its special ranges (REP 117), for people.

        Returns
        -------
        list of str
            E.g. ``"/scan: 12 no return (+Inf, kept), 1 invalid (NaN, skipped)"``;
            empty when every range was an ordinary reading.
        """
        kinds = (
            (self.no_return_ranges, "no return (+Inf, kept)"),
            (self.too_close_ranges, "too close (-Inf, skipped)"),
            (self.invalid_ranges, "invalid (NaN, skipped)"),
            (self.out_of_range_ranges, "outside range_min..range_max (skipped)"),
        )
        topics = sorted({t for counts, _ in kinds for t in counts})
        return [
            f"{topic}: " + ", ".join(f"{c[topic]} {what}" for c, what in kinds if topic in c)
            for topic in topics
        ]


def _json_value(value: Any) -> Any:
    """Decode the JSON text in a metadata value (``'3'`` -> 3, ``'{"count": 24}'`` -> a dict).

    The record holds only strings, so a string that is JSON text is decoded, whatever it
    holds; inside what it decodes to, strings that hold a JSON object, array or string
    (structured values stored as text within text) are decoded too, while other strings
    (``"7"`` inside an object) stay strings. NaN and infinities are not JSON: text that needs
    them stays a string.
    """
    if isinstance(value, str):
        decoded = _decode(value)
        return value if decoded is value else _nested(decoded)
    return _nested(value)


def _nested(value: Any) -> Any:
    """Decode the JSON text held in the strings of a decoded value (see :func:`_json_value`)."""
    if isinstance(value, dict):
        return {k: _nested(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_nested(v) for v in value]
    if isinstance(value, str):
        decoded = _decode(value)
        if decoded is not value and isinstance(decoded, (dict, list, str)):
            return _nested(decoded)
    return value


def _decode(text: str) -> Any:
    """``text`` as a JSON value, or ``text`` itself when it is not strict JSON."""

    def refuse(name: str) -> Any:
        raise ValueError(name)

    try:
        return json.loads(text, parse_constant=refuse)
    except ValueError:
        return text


def log_info(
    path: Path,
    *,
    topics: TopicNames | None = None,
    sonar_stats: bool = True,
    progress: Callable[[float], None] | None = None,
) -> LogInfo:
    """Read the whole log and summarise it (see module docstring).

    Parameters
    ----------
    path : Path
        The log (``.mcap`` or a rosbag2 folder).
    topics : TopicNames, optional
        Topic names to read (default :class:`TopicNames`).
    sonar_stats : bool
        Compare the sonar readings with noise-free ranges cast in the attached world at the
        true poses (when the log has both).

    progress : callable, optional
        Called with the fraction done (0 to 1): the pass over the log, then the sonar
        statistics.

    Returns
    -------
    LogInfo
        The summary.

    Raises
    ------
    LogError
        When the log cannot be read or holds none of the sonar, laser and odometry topics.
    LogFormatError
        When the log is damaged.
    """
    reader = LogReader(path, topics or TopicNames())
    names = reader.topics
    if not any(reader.has(t) for t in (names.sonar, names.laser, names.odom)):
        found = ", ".join(sorted(reader.topic_info)) or "none"
        raise LogError(
            f"Log '{path}' has none of the topics thrunmap reads ({names.sonar}, {names.laser}, "
            f"{names.odom}; found: {found}); name them with --sonar-topic, --laser-topic or "
            "--odom-topic."
        )
    info = LogInfo(
        path=str(path),
        size_bytes=Path(path).stat().st_size,
        topics={
            k: {"type": v.msgtype, "count": v.count} for k, v in sorted(reader.topic_info.items())
        },
        start=reader.start_time,
        end=reader.end_time,
        metadata=reader.metadata(),
        has_world=False,
    )
    world_text = reader.world_text()
    world = None
    if world_text is not None:
        from ..sim.world import world_from_text  # evaluation reads ground truth as data

        try:
            world = world_from_text(world_text, origin=f"{path} (attached world)")
        except ThrunmapError:
            world = None
    info.has_world = world is not None

    odom_t: list[float] = []
    odom_p: list[Pose] = []
    truth_t: list[float] = []
    truth_p: list[Pose] = []
    people: list[PeopleRecord] = []
    sonar_scans: list[ScanRecord] = []
    span = max(reader.end_time - reader.start_time, 1e-9)
    share = 0.6 if sonar_stats else 1.0
    for k, rec in enumerate(reader.records()):
        if progress is not None and k % 500 == 0:
            progress(share * min(max((rec.t - reader.start_time) / span, 0.0), 1.0))
        if isinstance(rec, OdomRecord):
            (odom_t if rec.source == "odom" else truth_t).append(rec.t)
            (odom_p if rec.source == "odom" else truth_p).append(rec.pose)
        elif isinstance(rec, ScanRecord):
            info.scans[rec.kind] = info.scans.get(rec.kind, 0) + 1
            if rec.kind == "sonar":
                sonar_scans.append(rec)
        else:
            people.append(rec)
    info.invalid_ranges = dict(reader.invalid_ranges)
    info.no_return_ranges = dict(reader.no_return_ranges)
    info.too_close_ranges = dict(reader.too_close_ranges)
    info.out_of_range_ranges = dict(reader.out_of_range_ranges)
    info.log_time_backwards = dict(reader.log_time_backwards)

    track = truth_p if truth_p else odom_p
    if len(track) > 1:
        xy = np.array([[p.x, p.y] for p in track])
        info.distance = float(np.hypot(*np.diff(xy, axis=0).T).sum())
    info.world = world
    truth = Trajectory.of(truth_t, truth_p)
    if truth_p:
        info.truth_xy = np.array([[p.x, p.y] for p in truth_p])
        info.sonar_points = _scan_points(sonar_scans[::10], truth)
    if truth_p and odom_p:
        info.dead_reckoning, anchored = _drift(odom_t, odom_p, truth)
        info.odom_xy = np.array([[p.x, p.y] for p in anchored])
    elif odom_p:
        info.odom_xy = np.array([[p.x, p.y] for p in odom_p])
    if sonar_stats and world is not None and truth_p and sonar_scans:
        info.sonar = _sonar_stats(
            world,
            info.metadata,
            sonar_scans,
            truth,
            people,
            None if progress is None else (lambda done: progress(share + (1 - share) * done)),
        )
    return info


def _scan_points(scans: list[ScanRecord], truth: Trajectory) -> np.ndarray:
    """(K, 2) end points (map frame) of the echoes in ``scans`` seen from the true poses."""
    pts = []
    for scan in scans:
        pose = truth.at(scan.t)
        ok = np.isfinite(scan.ranges) & (scan.ranges < scan.range_max - 1e-6)
        if pose is None or not ok.any():
            continue
        a = pose.theta + scan.angles[ok]
        r = scan.ranges[ok].astype(np.float64)
        pts.append(np.stack([pose.x + r * np.cos(a), pose.y + r * np.sin(a)], axis=1))
    return np.concatenate(pts) if pts else np.zeros((0, 2))


def _drift(
    odom_t: list[float], odom_p: list[Pose], truth: Trajectory
) -> tuple[dict[str, float], list[Pose]]:
    """Return dead-reckoning errors (odometry anchored at the truth) and the anchored poses."""
    # Anchor at the first odometry message the truth covers (in imported logs the odometry
    # may start before the reference trajectory does).
    first = next((k for k, t in enumerate(odom_t) if truth.at(t) is not None), None)
    if first is None:
        return {}, list(odom_p)
    anchor = truth.at(odom_t[first])
    assert anchor is not None
    base = anchor.compose(odom_p[first].inverse())
    anchored = [base.compose(p) for p in odom_p]
    errs, heads = [], []
    for t, est in zip(odom_t, anchored, strict=True):
        true = truth.at(t)
        if true is None:
            continue
        errs.append(math.hypot(est.x - true.x, est.y - true.y))
        heads.append(abs(float(wrap_angle(est.theta - true.theta))))
    if not errs:
        return {}, anchored
    return {
        "final_position": errs[-1],
        "max_position": max(errs),
        "final_heading_deg": math.degrees(heads[-1]),
        "max_heading_deg": math.degrees(max(heads)),
    }, anchored


def _sonar_stats(
    world: Any,
    metadata: dict[str, str],
    scans: list[ScanRecord],
    truth: Trajectory,
    people: list[PeopleRecord],
    progress: Callable[[float], None] | None = None,
) -> SonarStats:
    from ..sim.sonar import SonarModel, sonar_true_ranges  # evaluation reads ground truth as data

    params = json.loads(metadata.get("sonar", "null") or "null")
    model = (
        SonarModel(**params) if isinstance(params, dict) else SonarModel(count=len(scans[0].ranges))
    )
    stats = SonarStats()
    people_t = [p.t for p in people]
    for k, scan in enumerate(scans):
        if progress is not None and k % 50 == 0:
            progress(k / len(scans))
        pose = truth.at(scan.t)
        if pose is None or len(scan.ranges) != model.count:
            continue
        xy = None
        if people:
            k = min(max(bisect_left(people_t, scan.t), 0), len(people) - 1)
            xy = people[k].xy
        true = sonar_true_ranges(model, world.obstacles(scan.t, people_xy=xy), pose)
        r = np.minimum(scan.ranges.astype(np.float64), model.max_range)  # +inf: no echo
        ok = np.isfinite(r)
        seen = ok & (true < model.max_range - 1e-6)
        stats.out_of_range += int((ok & ~seen).sum())
        rs, ts = r[seen], true[seen]
        stats.readings += len(rs)
        no_echo = rs >= model.max_range - 1e-6
        stats.no_echo += int(no_echo.sum())
        stats.correct += int((~no_echo & (np.abs(rs - ts) <= stats.tolerance)).sum())
        stats.short += int((~no_echo & (rs < ts - stats.tolerance)).sum())
        stats.long += int((~no_echo & (rs > ts + stats.tolerance)).sum())
    return stats
