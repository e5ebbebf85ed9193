"""MCAP logs of ROS 2 messages: the writer and the reader of the records in `records`.

A log is one bare ``.mcap`` file, profile ``ros2``, schemas ``ros2msg`` and messages ``cdr``,
with standard message types only (schema text and CDR from the rosbags typestore), so Foxglove,
``ros2 bag`` and rosbags open it. Topics (names configurable for logs from other tools):
``/sonar`` and ``/scan`` (sensor_msgs/msg/LaserScan), ``/odom`` and ``/ground_truth``
(nav_msgs/msg/Odometry), ``/tf`` (tf2_msgs/msg/TFMessage), ``/people``
(geometry_msgs/msg/PoseArray). A metadata record ``thrunmap`` and a ``world.yaml`` attachment
make simulated logs self-describing. Every channel carries the ``offered_qos_profiles`` (and
``topic_type_hash``) metadata that rosbag2's MCAP storage writes: one reliable, volatile,
keep-last (depth 10) profile, as a publisher of sensor streams offers it.

The log's clock is the header stamp: the time a scan or pose was measured. Records carry it,
and it must not run backwards within a topic (:class:`LogFormatError` naming the topic and the
times). The MCAP log time is the recorder's clock at receipt; it only interleaves the topics.
rosbag2 stamps it with the recording node's clock, which a system clock step or a restarted
``/clock`` can move backwards while the sensors' header stamps run on, so log times running
backwards within a topic are not an error: the reader keeps each topic in the order the file
holds it and warns once per pass (:class:`LogWarning`, counted in
:attr:`LogReader.log_time_backwards`).

Ranges follow REP 117 (informational distance measurements) in sensor_msgs/LaserScan:

- +Inf is no return within range. On a sonar topic it becomes a reading at ``range_max``, the
  sonar models' no echo (a sonar hears nothing from smooth walls met at a shallow angle as
  well as from open space); on a laser topic it stays +inf, which the laser beam model takes
  as free space along runs of such beams. Older logs that hold ``range_max`` for no echo read
  exactly as before.
- -Inf is an object too close to measure: NaN in the record. It says something is nearer than
  ``range_min`` but not where, and no sensor model has a reading for that (an obstacle at
  ``range_min`` would lie inside the robot), so it is treated as invalid.
- NaN is an invalid reading: NaN in the record.
- A finite reading below ``range_min`` or above ``range_max`` (negative ones included) is out
  of the sensor's limits, which the message says to discard: NaN in the record.

Each kind is counted per topic (:attr:`LogReader.no_return_ranges`, ``too_close_ranges``,
``invalid_ranges``, ``out_of_range_ranges``). The writer writes the same way: no echo as +Inf,
NaN as NaN, ``scan_time`` the scan period and ``time_increment`` 0 (every beam of a scan is
taken at one instant: the sonar ring fires at once, the simulated laser casts all its beams
from one pose), and odometry with its variances on the diagonals of the covariances.

Malformed bytes of any kind end in :class:`LogFormatError` naming the file.
"""

from __future__ import annotations

import heapq
import math
import os
import struct
import warnings
from collections.abc import Iterator, Mapping
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field
from functools import lru_cache
from itertools import pairwise
from pathlib import Path
from types import TracebackType
from typing import IO, Any, Literal, NamedTuple

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from numpy.typing import NDArray
from rosbags.typesys import Stores, get_typestore

from ..errors import LogError, LogFormatError, ThrunmapWarning
from ..geometry import GridSpec, Pose, quaternion_from_yaw, yaw_from_quaternion
from ..trajectory import Trajectory
from . import cdr
from .mcapwrite import ChunkWriter
from .records import (
    LogData,
    OdomRecord,
    PeopleRecord,
    Record,
    ScanKind,
    ScanRecord,
    TopicNames,
)

__all__ = [
    "METADATA_NAME",
    "OFFERED_QOS_PROFILES",
    "WORLD_ATTACHMENT",
    "LogReader",
    "LogWarning",
    "LogWriter",
]

METADATA_NAME = "thrunmap"
WORLD_ATTACHMENT = "world.yaml"
MCAP_MAGIC = b"\x89MCAP0\r\n"
LASER_SCAN = "sensor_msgs/msg/LaserScan"
ODOMETRY = "nav_msgs/msg/Odometry"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
POSE_ARRAY = "geometry_msgs/msg/PoseArray"
OCCUPANCY_GRID = "nav_msgs/msg/OccupancyGrid"

# The channel metadata rosbag2's MCAP storage writes (rosbag2_storage's YAML encoding of the
# offered profiles, format version 9: policies by name; durations as DDS reports "infinite"):
# one profile, reliable and volatile with keep-last history, as sensor publishers offer.
_INFINITE = "\n    sec: 9223372036\n    nsec: 854775807"
OFFERED_QOS_PROFILES = (
    "- history: keep_last\n"
    "  depth: 10\n"
    "  reliability: reliable\n"
    "  durability: volatile\n"
    f"  deadline:{_INFINITE}\n"
    f"  lifespan:{_INFINITE}\n"
    "  liveliness: automatic\n"
    f"  liveliness_lease_duration:{_INFINITE}\n"
    "  avoid_ros_namespace_conventions: false"
)
# Variance written for what planar odometry does not measure (z, roll, pitch): ROS's
# convention for "unknown" is a large variance, not 0 (which claims certainty).
UNMEASURED_VARIANCE = 1e6


class LogWarning(ThrunmapWarning):
    """A log reads, but holds something unusual (log times running backwards)."""


@lru_cache(maxsize=1)
def _typestore() -> Any:
    return get_typestore(Stores.ROS2_JAZZY)


def _stamp(t: float) -> tuple[int, int]:
    ns = round(t * 1e9)
    return ns // 1_000_000_000, ns % 1_000_000_000


def _ns(t: float) -> int:
    return round(t * 1e9)


class LogWriter:
    """Writes records to ``path`` through ``path.part``; the file appears only on success.

    Use as a context manager; an exception inside the block removes the partial file.

    Parameters
    ----------
    path : Path
        The ``.mcap`` file to write.
    metadata : mapping of str to str, optional
        Written as the ``thrunmap`` metadata record (none when empty).
    world_text : str, optional
        The world definition (YAML), attached as ``world.yaml``.
    topics : TopicNames, optional
        Topic names to write to (default :class:`TopicNames`).
    scan_frames : mapping of str to str, optional
        Unused at present (no scan frame is written from it).
    """

    def __init__(
        self,
        path: Path,
        *,
        metadata: Mapping[str, str] | None = None,
        world_text: str | None = None,
        topics: TopicNames | None = None,
        scan_frames: Mapping[str, str] | None = None,
    ) -> None:
        self.path = Path(path)
        self.part = self.path.with_name(self.path.name + ".part")
        self.topics = topics or TopicNames()
        self.metadata = dict(metadata or {})
        self.world_text = world_text
        self.count = 0
        self._file: IO[bytes] | None = None
        self._writer: ChunkWriter | None = None
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        ts = _typestore()
        t = ts.types
        self._T = t
        self._ser = ts.serialize_cdr
        self._no_intensities = np.zeros(0, dtype=np.float32)
        # Covariances before the record's variances go in: z, roll, pitch (and their rates)
        # unknown for odometry, exact for truth.
        unmeasured = np.zeros((6, 6))
        unmeasured[[2, 3, 4], [2, 3, 4]] = UNMEASURED_VARIANCE
        self._covariance = {"odom": unmeasured.ravel().tolist(), "truth": [0.0] * 36}

    def __enter__(self) -> LogWriter:
        """Open ``path.part`` and start the MCAP file."""
        try:
            self._file = open(self.part, "wb")
        except OSError as err:
            raise LogError(f"Cannot write log '{self.path}': {err.strerror}.") from err
        self._writer = ChunkWriter(self._file)
        self._writer.start(profile="ros2", library="thrunmap")
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        """Finish the file and move it to ``path``; on an exception remove the partial file."""
        assert self._writer is not None and self._file is not None
        try:
            if exc_type is None:
                if self.metadata:
                    self._writer.add_metadata(METADATA_NAME, self.metadata)
                if self.world_text is not None:
                    self._writer.add_attachment(
                        0, 0, WORLD_ATTACHMENT, "application/yaml", self.world_text.encode()
                    )
                self._writer.finish()
            self._file.close()
            if exc_type is None:
                os.replace(self.part, self.path)
        finally:
            if exc_type is not None or self.part.exists():
                self.part.unlink(missing_ok=True)

    def _channel(self, topic: str, msgtype: str) -> int:
        if topic in self._channels:
            return self._channels[topic]
        assert self._writer is not None
        if msgtype not in self._schemas:
            text, _ = _typestore().generate_msgdef(msgtype, ros_version=2)
            self._schemas[msgtype] = self._writer.register_schema(
                name=msgtype, encoding="ros2msg", data=text.encode()
            )
        cid = self._writer.register_channel(
            topic=topic,
            message_encoding="cdr",
            schema_id=self._schemas[msgtype],
            metadata={
                "offered_qos_profiles": OFFERED_QOS_PROFILES,
                "topic_type_hash": _typestore().hash_rihs01(msgtype),
            },
        )
        self._channels[topic] = cid
        return cid

    def _write(self, topic: str, msgtype: str, t: float, data: bytes) -> None:
        assert self._writer is not None
        channel = self._channels.get(topic)
        if channel is None:
            channel = self._channel(topic, msgtype)
        ns = round(t * 1e9)
        self._writer.add_message(channel, ns, data, ns, self.count)
        self.count += 1

    def _header(self, t: float, frame: str) -> Any:
        sec, nsec = _stamp(t)
        return self._T["std_msgs/msg/Header"](
            stamp=self._T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec), frame_id=frame
        )

    def scan(
        self, rec: ScanRecord, *, frame: str = "base_link", scan_time: float | None = None
    ) -> None:
        """Write a sonar or laser scan as sensor_msgs/msg/LaserScan, ranges as REP 117 says.

        +inf is written as +Inf (no return within range) and NaN as NaN; a finite reading
        beyond ``range_max`` as ``range_max``. A sonar reading at ``range_max`` (the ring's no
        echo) is written as +Inf; a laser reading at ``range_max`` stays there (older logs' no
        echo, which the laser beam model does not take for free space), so that every record
        reads back as it was written. ``time_increment`` is 0: the beams of a scan are taken
        at one instant.

        Parameters
        ----------
        rec : ScanRecord
            The scan; sonar goes to ``topics.sonar``, laser to ``topics.laser``.
        frame : str
            The header's frame id.
        scan_time : float, optional
            Time between scans, seconds, as the message's ``scan_time`` (default the
            record's).
        """
        n = len(rec.ranges)
        ranges = np.array(rec.ranges, dtype=np.float32)
        top = np.float32(rec.range_max)
        if rec.kind == "sonar":
            ranges[ranges >= top - np.float32(1e-6)] = np.inf  # no echo
        else:
            ranges[(ranges > top) & np.isfinite(ranges)] = top
        sec, nsec = _stamp(rec.t)
        fields = (
            rec.angle_min,
            rec.angle_min + (n - 1) * rec.angle_increment,
            rec.angle_increment,
            0.0,
            rec.scan_time if scan_time is None else scan_time,
            rec.range_min,
            rec.range_max,
        )
        data = cdr.encode_scan(sec, nsec, frame, fields, ranges, self._no_intensities)
        topic = self.topics.sonar if rec.kind == "sonar" else self.topics.laser
        self._write(topic, LASER_SCAN, rec.t, data)

    def _pose_msg(self, pose: Pose) -> Any:
        qx, qy, qz, qw = quaternion_from_yaw(pose.theta)
        return self._T["geometry_msgs/msg/Pose"](
            position=self._T["geometry_msgs/msg/Point"](x=pose.x, y=pose.y, z=0.0),
            orientation=self._T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
        )

    def odometry(self, rec: OdomRecord) -> None:
        """Write odometry (frame odom, plus its /tf) or truth (frame map) as nav_msgs/Odometry.

        The covariances are diagonal: the record's variances of x, y and heading (pose) and of
        the forward speed and turn rate (twist); the sideways speed of a differential drive is
        0 with variance 0. For odometry, what planar dead reckoning does not measure (z, roll,
        pitch and their rates) gets a variance of 1e6, ROS's way of saying unknown; truth is
        exact there (0).

        Parameters
        ----------
        rec : OdomRecord
            The pose and velocities, frame ``odom`` or ``map`` by ``rec.source``.
        """
        frame = "odom" if rec.source == "odom" else "map"
        pose_cov = twist_cov = self._covariance[rec.source]  # row-major 6 x 6, diagonal
        if any(rec.pose_variance):
            pose_cov = pose_cov.copy()
            pose_cov[0], pose_cov[7], pose_cov[35] = map(float, rec.pose_variance)
        if any(rec.twist_variance):
            twist_cov = twist_cov.copy()
            twist_cov[0], twist_cov[35] = map(float, rec.twist_variance)
        qx, qy, qz, qw = quaternion_from_yaw(rec.pose.theta)
        x, y = rec.pose.x, rec.pose.y
        sec, nsec = _stamp(rec.t)
        values = [x, y, 0.0, qx, qy, qz, qw, *pose_cov]
        values += [rec.v, 0.0, 0.0, 0.0, 0.0, rec.omega, *twist_cov]
        data = cdr.encode_odometry(sec, nsec, frame, "base_link", values)
        topic = self.topics.odom if rec.source == "odom" else self.topics.truth
        self._write(topic, ODOMETRY, rec.t, data)
        if rec.source == "odom":
            tf = cdr.TransformFields(sec, nsec, "odom", "base_link", (x, y, 0.0), (qx, qy, qz, qw))
            self._write(self.topics.tf, TF_MESSAGE, rec.t, cdr.encode_tf([tf]))

    def people(self, rec: PeopleRecord) -> None:
        """Write people's positions as geometry_msgs/msg/PoseArray (frame map).

        Parameters
        ----------
        rec : PeopleRecord
            The positions, map frame, metres.
        """
        xy = np.asarray(rec.xy, dtype=np.float64).reshape(-1, 2)
        poses = np.zeros((len(xy), 7))
        poses[:, :2] = xy
        poses[:, 6] = 1.0  # heading 0: the quaternion (0, 0, 0, 1)
        sec, nsec = _stamp(rec.t)
        data = cdr.encode_pose_array(sec, nsec, "map", poses)
        self._write(self.topics.people, POSE_ARRAY, rec.t, data)

    def occupancy_grid(
        self,
        t: float,
        spec: GridSpec,
        probabilities: NDArray[np.floating],
        explored: NDArray[np.bool_],
        *,
        topic: str = "/map",
    ) -> None:
        """Write a map as nav_msgs/msg/OccupancyGrid (frame map).

        0..100 percent occupied,
        -1 where unexplored; row 0 of the data is the lowest y, as in ROS.

        Parameters
        ----------
        t : float
            Time of the message, seconds.
        spec : GridSpec
            The grid's layout, map frame, metres.
        probabilities : (H, W) ndarray of float
            P(occupied) per cell, in [0, 1].
        explored : (H, W) ndarray of bool
            Cells that were updated at least once.
        topic : str
            The topic to write to.
        """
        T = self._T
        data = np.where(explored, np.rint(np.asarray(probabilities) * 100.0), -1).astype(np.int8)
        sec, nsec = _stamp(t)
        info = T["nav_msgs/msg/MapMetaData"](
            map_load_time=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec),
            resolution=float(spec.resolution),
            width=spec.cols,
            height=spec.rows,
            origin=self._pose_msg(Pose(spec.origin_x, spec.origin_y, 0.0)),
        )
        msg = T[OCCUPANCY_GRID](header=self._header(t, "map"), info=info, data=data.ravel())
        self._write(topic, OCCUPANCY_GRID, t, self._ser(msg, OCCUPANCY_GRID))

    def write(self, rec: Record) -> None:
        """Write any record with :meth:`scan`, :meth:`odometry` or :meth:`people`.

        Parameters
        ----------
        rec : ScanRecord, OdomRecord or PeopleRecord
            The record to write.
        """
        if isinstance(rec, ScanRecord):
            self.scan(rec)
        elif isinstance(rec, OdomRecord):
            self.odometry(rec)
        else:
            self.people(rec)


@dataclass(frozen=True)
class TopicInfo:
    """A topic's message type and message count, from a log's summary."""

    topic: str
    msgtype: str
    count: int


@dataclass
class LogReader:
    """Reads a log written by :class:`LogWriter` or by any tool.

    Any tool that records the same standard
    message types (topic names from ``topics``).

    Opening checks that the file exists and is an MCAP with a readable summary; iteration checks
    every message. Every failure is a :class:`LogError` naming the file. The counts below are
    those of the last pass of :meth:`records` (or :meth:`read`), per topic, topics without any
    left out; ranges follow REP 117 (see the module docstring).

    Attributes
    ----------
    path : Path
        The ``.mcap`` file (a rosbag2 directory is replaced by its ``.mcap`` file).
    topics : TopicNames
        Topic names to read from.
    invalid_ranges : dict of str to int
        Topic -> NaN ranges (invalid readings), NaN in the records.
    no_return_ranges : dict of str to int
        Topic -> +Inf ranges (no return within range): range_max on sonar topics, +inf on laser.
    too_close_ranges : dict of str to int
        Topic -> -Inf ranges (too close to measure), NaN in the records.
    out_of_range_ranges : dict of str to int
        Topic -> finite ranges below ``range_min`` or above ``range_max``, NaN in the records.
    log_time_backwards : dict of str to int
        Topic -> messages whose log time is before the previous one's on that topic.
    """

    path: Path
    topics: TopicNames = field(default_factory=TopicNames)
    invalid_ranges: dict[str, int] = field(default_factory=dict)
    no_return_ranges: dict[str, int] = field(default_factory=dict)
    too_close_ranges: dict[str, int] = field(default_factory=dict)
    out_of_range_ranges: dict[str, int] = field(default_factory=dict)
    log_time_backwards: dict[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        """Check the file and read its summary (topics, types, counts, time span)."""
        self.path = Path(self.path)
        if not self.path.exists():
            raise LogError(f"Log '{self.path}' does not exist; check the path.")
        if self.path.is_dir():
            from .rosbag2 import bag_file

            self.path = bag_file(self.path)
        self._info: dict[str, TopicInfo] = {}
        self._start = self._end = 0
        self._sequential = False
        self._check_magic()
        with self._open() as reader:
            summary = self._guard(reader.get_summary)
            if summary is None:
                raise self._format_error("it has no summary section (the file is truncated)")
            counts = summary.statistics.channel_message_counts if summary.statistics else {}
            for cid, channel in summary.channels.items():
                schema = summary.schemas.get(channel.schema_id)
                msgtype = _normalise_type(schema.name) if schema else ""
                if channel.message_encoding != "cdr":  # not decodable as CDR: never matches
                    msgtype = f"{msgtype} ({channel.message_encoding})"
                self._info[channel.topic] = TopicInfo(channel.topic, msgtype, counts.get(cid, 0))
            chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
            self._sequential = all(
                a.message_end_time <= b.message_start_time for a, b in pairwise(chunks)
            )
            if summary.statistics:
                self._start = summary.statistics.message_start_time
                self._end = summary.statistics.message_end_time

    def _check_magic(self) -> None:
        try:
            with open(self.path, "rb") as f:
                head = f.read(len(MCAP_MAGIC))
                f.seek(0, os.SEEK_END)
                size = f.tell()
                f.seek(max(0, size - len(MCAP_MAGIC)))
                tail = f.read(len(MCAP_MAGIC))
        except OSError as err:
            raise LogError(f"Log '{self.path}' cannot be read: {err.strerror}.") from err
        if size == 0:
            raise self._format_error("the file is empty")
        if head != MCAP_MAGIC:
            raise self._format_error(
                "it does not start with the MCAP magic bytes (not an MCAP file)"
            )
        if tail != MCAP_MAGIC:
            raise self._format_error(
                "it does not end with the MCAP magic bytes (the file is truncated)"
            )

    def _format_error(self, what: str) -> LogFormatError:
        return LogFormatError(
            f"Log '{self.path}' is not a valid MCAP log: {what}; "
            "re-record it or run 'thrunmap simulate' again."
        )

    def _guard(self, fn: Any, *args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except LogError:
            raise
        # Decoding untrusted bytes can fail in any layer (mcap records, decompression, CDR);
        # each such failure means the same thing to the user: the file is damaged.
        except Exception as err:
            raise self._format_error(_describe(err)) from err

    @contextmanager
    def _open(self) -> Iterator[Any]:
        with self._open_file() as (_, reader):
            yield reader

    @contextmanager
    def _open_file(self) -> Iterator[tuple[IO[bytes], Any]]:
        """Open the log; yield the file and mcap's reader of it (CRCs checked)."""
        try:
            f = open(self.path, "rb")  # noqa: SIM115 - closed below
        except OSError as err:
            raise LogError(f"Log '{self.path}' cannot be read: {err.strerror}.") from err
        try:
            yield f, self._guard(make_reader, f, validate_crcs=True)
        finally:
            f.close()

    @property
    def topic_info(self) -> dict[str, TopicInfo]:
        """Topic -> (type, message count), from the log's summary."""
        return dict(self._info)

    @property
    def start_time(self) -> float:
        """Log time of the first message, seconds (the recorder's clock, as ros2 bag info)."""
        return self._start / 1e9

    @property
    def end_time(self) -> float:
        """Log time of the last message, seconds (the recorder's clock, as ros2 bag info)."""
        return self._end / 1e9

    def has(self, topic: str) -> bool:
        """Return whether ``topic`` exists and holds messages.

        Parameters
        ----------
        topic : str
            The topic's name.

        Returns
        -------
        bool
            True when the log's summary counts at least one message on ``topic``.
        """
        return topic in self._info and self._info[topic].count > 0

    def require(self, topic: str, msgtype: str, *, option: str, what: str) -> None:
        """Fail unless ``topic`` exists with messages of ``msgtype``.

        Parameters
        ----------
        topic : str
            The topic's name.
        msgtype : str
            The message type expected, e.g. ``"sensor_msgs/msg/LaserScan"``.
        option : str
            The command-line option that names the topic, for the message.
        what : str
            What the topic holds, for the message.

        Raises
        ------
        LogError
            When the topic is missing or has another type.
        """
        if topic not in self._info:
            found = ", ".join(sorted(self._info)) or "none"
            raise LogError(
                f"Log '{self.path}' has no topic '{topic}' (found: {found}); "
                f"record {what} or pass {option}."
            )
        got = self._info[topic].msgtype
        if got != msgtype:
            raise LogError(
                f"Log '{self.path}': topic '{topic}' has type '{got}', expected "
                f"'{msgtype}'; pass {option} to name the right topic."
            )

    def metadata(self) -> dict[str, str]:
        """Return the ``thrunmap`` metadata record, or {} for logs from other tools.

        Returns
        -------
        dict of str to str
            The record's keys and values.
        """
        with self._open() as reader:
            for record in self._guard(lambda: list(reader.iter_metadata())):
                if record.name == METADATA_NAME:
                    return dict(record.metadata)
        return {}

    def world_text(self) -> str | None:
        """Return the world definition attached by the simulator, or None.

        Returns
        -------
        str or None
            The ``world.yaml`` attachment's text; None when the log has none.
        """
        with self._open() as reader:
            for att in self._guard(lambda: list(reader.iter_attachments())):
                if att.name == WORLD_ATTACHMENT:
                    try:
                        return bytes(att.data).decode()
                    except UnicodeDecodeError as err:
                        raise self._format_error("the world attachment is not UTF-8 text") from err
        return None

    def records(
        self, *, include: tuple[str, ...] = ("sonar", "laser", "odom", "truth", "people")
    ) -> Iterator[Record]:
        """Yield the records of the selected streams present in the log, in time order.

        Each topic's records come in the order the file holds them, and their header stamps
        (the records' times) must not run backwards; the topics are interleaved by log time.
        Log times running backwards within a topic are warned about once per pass
        (:class:`LogWarning`) and counted in :attr:`log_time_backwards`.

        Parameters
        ----------
        include : tuple of str
            Streams to read, of ``"sonar"``, ``"laser"``, ``"odom"``, ``"truth"``,
            ``"people"``; those whose topic the log lacks are left out.

        Yields
        ------
        ScanRecord, OdomRecord or PeopleRecord
            The records in time order (times in seconds, poses in their topic's frame).

        Raises
        ------
        LogError
            When a selected topic has the wrong message type.
        LogFormatError
            For damaged bytes, non-finite values, or header stamps going backwards within a
            topic.
        """
        wanted: dict[str, tuple[str, str]] = {}
        names = {
            "sonar": (self.topics.sonar, LASER_SCAN),
            "laser": (self.topics.laser, LASER_SCAN),
            "odom": (self.topics.odom, ODOMETRY),
            "truth": (self.topics.truth, ODOMETRY),
            "people": (self.topics.people, POSE_ARRAY),
        }
        for key in include:
            topic, msgtype = names[key]
            if topic in self._info:
                if key == "odom" and self._info[topic].msgtype == TF_MESSAGE:
                    msgtype = TF_MESSAGE  # odometry as the odom -> base_link transform
                self.require(topic, msgtype, option=f"--{key}-topic", what=key)
                wanted[topic] = (key, msgtype)
        if not wanted:
            return
        self.invalid_ranges, self.no_return_ranges = {}, {}
        self.too_close_ranges, self.out_of_range_ranges = {}, {}
        self.log_time_backwards = {}
        deserialize = _typestore().deserialize_cdr
        last: dict[str, float] = {}
        last_log: dict[str, int] = {}
        warned = False
        with self._messages(list(wanted)) as it:
            while True:
                # One guard around the decoding of a message (not around the yield).
                try:
                    item = next(it, None)
                    if item is None:
                        return
                    _, channel, message = item
                    key, msgtype = wanted[channel.topic]
                    # By the types' fixed layouts (thrunmap.io.cdr); rosbags for whatever
                    # those decline (so damage fails as it did).
                    fields = cdr.decode(message.data, msgtype, deserialize)
                    if msgtype == LASER_SCAN:
                        rec: Record = self._scan(key, fields, channel.topic)
                    elif msgtype == ODOMETRY:
                        rec = self._odometry(key, fields, channel.topic)
                    elif msgtype == TF_MESSAGE:
                        found = self._from_tf(fields, channel.topic)
                        if found is None:
                            continue
                        rec = found
                    else:
                        rec = self._people(fields)
                except LogError:
                    raise
                except Exception as err:
                    raise self._format_error(_describe(err)) from err
                topic = channel.topic
                if rec.t < last.get(topic, -math.inf):
                    raise LogFormatError(
                        f"Log '{self.path}': time goes backwards on '{topic}' "
                        f"({rec.t:.3f} s after {last[topic]:.3f} s); the log must be in time "
                        "order (header stamps, within each topic)."
                    )
                last[topic] = rec.t
                before = last_log.get(topic)
                if before is not None and message.log_time < before:
                    self.log_time_backwards[topic] = self.log_time_backwards.get(topic, 0) + 1
                    if not warned:
                        warned = True
                        warnings.warn(
                            f"Log '{self.path}': log times run backwards on '{topic}' "
                            f"({message.log_time / 1e9:.3f} s after {before / 1e9:.3f} s, at "
                            f"header stamp {rec.t:.3f} s; the recorder's clock stepped back); "
                            "records keep their header stamps, so the log reads as recorded.",
                            LogWarning,
                            stacklevel=2,
                        )
                last_log[topic] = message.log_time
                yield rec

    @contextmanager
    def _messages(self, topics: list[str]) -> Iterator[Iterator[Any]]:
        """Messages of ``topics`` as (schema, channel, message), each topic in file order.

        When the chunks follow each other in time (as every sequential recorder writes
        them), file order already interleaves the topics in time. Otherwise each topic is
        read on its own, in file order, and the topics are merged by log time: a topic whose
        log times run backwards is never reordered, so its header stamps are checked in the
        order it was recorded.
        """
        if self._sequential or len(topics) == 1:
            with self._open_file() as (f, reader):
                yield self._in_file_order(f, reader, topics)
            return
        with ExitStack() as stack:
            streams = [
                self._in_file_order(*stack.enter_context(self._open_file()), [topic])
                for topic in topics
            ]
            yield heapq.merge(*streams, key=lambda item: item[2].log_time)

    def _in_file_order(self, f: IO[bytes], reader: Any, topics: list[str]) -> Iterator[Any]:
        """Messages of ``topics`` in file order: mcap's ``iter_messages(log_time_order=False)``.

        Where the summary indexes chunks (every log an MCAP writer finishes), the chunks are
        read by mcap's own records and decompressed as mcap does (CRCs checked), but their
        message records are parsed here, straight from the chunk's bytes, and those of other
        channels skipped without an object: mcap's reader parses every field of every record
        through a stream object, which was most of a log's reading time. The same messages in
        the same order (tests/test_logs.py); damage fails as a LogFormatError either way.
        """
        summary = self._guard(reader.get_summary)
        if summary is None or not summary.chunk_indexes:
            messages: Iterator[Any] = self._guard(
                reader.iter_messages, topics=topics, log_time_order=False
            )
            return messages
        return _chunk_messages(f, summary, set(topics))

    def read(
        self, scans: ScanKind | None = None, *, odometry: bool = False, truth: bool = False
    ) -> LogData:
        """Read the scans of one kind and the trajectories asked for, in one pass over the file.

        Parameters
        ----------
        scans : {"sonar", "laser"} or None
            Which scans to gather (None: no scans).
        odometry : bool
            Gather the odometry trajectory (frame ``odom``).
        truth : bool
            Gather the ground-truth trajectory (frame ``map``).

        Returns
        -------
        LogData
            The scans in time order, and each trajectory asked for, or None where the log
            holds no messages of it. Streams whose topic the log lacks are left out (use
            :meth:`require` or :meth:`require_odometry` to insist on them).

        Raises
        ------
        LogFormatError
            As :meth:`records` does.
        """
        include: tuple[str, ...] = () if scans is None else (scans,)
        if odometry:
            include += ("odom",)
        if truth:
            include += ("truth",)
        found: list[ScanRecord] = []
        series: dict[str, tuple[list[float], list[Pose]]] = {"odom": ([], []), "truth": ([], [])}
        for rec in self.records(include=include):
            if isinstance(rec, ScanRecord):
                found.append(rec)
            elif isinstance(rec, OdomRecord):
                times, poses = series[rec.source]
                times.append(rec.t)
                poses.append(rec.pose)

        def trajectory(source: str) -> Trajectory | None:
            times, poses = series[source]
            return Trajectory.of(times, poses) if times else None

        return LogData(tuple(found), trajectory("odom"), trajectory("truth"))

    def require_odometry(self) -> None:
        """Fail unless the odometry topic holds nav_msgs/Odometry or tf2_msgs/TFMessage.

        Raises
        ------
        LogError
            When the topic is missing or has another type.
        """
        topic = self.topics.odom
        if topic in self._info and self._info[topic].msgtype == TF_MESSAGE:
            return
        self.require(topic, ODOMETRY, option="--odom-topic", what="odometry")

    def _from_tf(self, transforms: list[cdr.TransformFields], topic: str) -> OdomRecord | None:
        """Return the odom -> base_link (or base_footprint) transform as odometry, or None."""
        for tf in transforms:
            parent = tf.frame_id.lstrip("/")
            child = tf.child_frame_id.lstrip("/")
            if parent != "odom" or child not in ("base_link", "base_footprint"):
                continue
            t = tf.sec + tf.nanosec * 1e-9
            (x, y, _), (qx, qy, qz, qw) = tf.translation, tf.rotation
            if not all(math.isfinite(v) for v in (x, y, qx, qy, qz, qw)):
                raise LogFormatError(
                    f"Log '{self.path}': a transform on '{topic}' at {t:.3f} s is not "
                    "finite; the log is damaged."
                )
            return OdomRecord(t, "odom", Pose(x, y, yaw_from_quaternion(qx, qy, qz, qw)))
        return None

    def _scan(self, key: str, msg: cdr.ScanFields, topic: str) -> ScanRecord:
        t = msg.sec + msg.nanosec * 1e-9
        geometry = (msg.angle_min, msg.angle_increment, msg.range_min, msg.range_max)
        if not all(math.isfinite(v) for v in geometry) or msg.range_max <= 0:
            raise LogFormatError(
                f"Log '{self.path}': a scan on '{topic}' at {t:.3f} s has "
                "non-finite angles or range limits; the log is damaged."
            )
        if msg.range_min > msg.range_max:
            raise LogFormatError(
                f"Log '{self.path}': a scan on '{topic}' at {t:.3f} s has range_min "
                f"{msg.range_min:g} m above range_max {msg.range_max:g} m; the log is "
                "damaged."
            )
        kind: ScanKind = "sonar" if key == "sonar" else "laser"
        return ScanRecord(
            t,
            kind,
            self._ranges(msg.ranges, msg, kind, topic),
            float(msg.angle_min),
            float(msg.angle_increment),
            float(msg.range_min),
            float(msg.range_max),
            float(msg.scan_time),
        )

    def _people(self, msg: tuple[int, int, NDArray[np.float64]]) -> PeopleRecord:
        sec, nanosec, poses = msg
        return PeopleRecord(sec + nanosec * 1e-9, np.ascontiguousarray(poses[:, :2]))

    def _odometry(self, key: str, msg: cdr.OdometryFields, topic: str) -> OdomRecord:
        t = msg.sec + msg.nanosec * 1e-9
        values = (msg.x, msg.y, msg.qx, msg.qy, msg.qz, msg.qw, msg.v, msg.omega)
        if not all(math.isfinite(v) for v in values):
            raise LogFormatError(
                f"Log '{self.path}': an odometry message on '{topic}' at "
                f"{t:.3f} s has a non-finite pose or velocity; the log is damaged."
            )
        source: Literal["odom", "truth"] = "odom" if key == "odom" else "truth"
        return OdomRecord(
            t,
            source,
            Pose(msg.x, msg.y, yaw_from_quaternion(msg.qx, msg.qy, msg.qz, msg.qw)),
            float(msg.v),
            float(msg.omega),
            msg.pose_variance,
            msg.twist_variance,
        )

    def _ranges(
        self, ranges: NDArray[np.float32], msg: cdr.ScanFields, kind: ScanKind, topic: str
    ) -> NDArray[np.float32]:
        """Turn a scan's REP 117 ranges into the record's (see the module docstring); count."""
        top = np.float32(msg.range_max)
        # The limits as float32 holds them, with a relative margin of a few float32 steps.
        low = np.float32(max(msg.range_min, 0.0)) * np.float32(1 - 1e-6)
        high = top * np.float32(1 + 1e-6)
        ok = (ranges >= low) & (ranges <= high)  # NaN and +-Inf are not
        if ok.all():
            return ranges
        nan = np.isnan(ranges)
        no_return = np.isposinf(ranges)
        too_close = np.isneginf(ranges)
        outside = ~(ok | nan | no_return | too_close)
        for counts, mask in (
            (self.invalid_ranges, nan),
            (self.no_return_ranges, no_return),
            (self.too_close_ranges, too_close),
            (self.out_of_range_ranges, outside),
        ):
            n = int(mask.sum())
            if n:
                counts[topic] = counts.get(topic, 0) + n
        ranges[too_close | outside] = np.nan
        if kind == "sonar":
            ranges[no_return] = top
        return ranges


class _Message(NamedTuple):
    """A message's log time (ns) and CDR bytes, as mcap's Message gives them."""

    log_time: int
    data: bytes


_MESSAGE_OPCODE = 0x05
_RECORD_HEAD = struct.Struct("<BQ")  # opcode, content length
_MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time


def _chunk_messages(f: IO[bytes], summary: Any, topics: set[str]) -> Iterator[Any]:
    """Yield (schema, channel, message) of ``topics`` from the summary's chunks, in file order.

    The chunks that may hold them (by their message indexes; all of a chunk without any, as
    mcap's reader does), each read and decompressed by mcap, CRC checked; the message records
    parsed from the bytes with every length checked.
    """
    from mcap.records import Chunk
    from mcap.stream_reader import get_chunk_data_stream

    channels = summary.channels
    # Per channel asked for, what every one of its messages comes with.
    wanted = {
        cid: (summary.schemas.get(channel.schema_id) if channel.schema_id else None, channel)
        for cid, channel in channels.items()
        if channel.topic in topics
    }

    def may_hold(index: Any) -> bool:
        offsets = index.message_index_offsets
        return not offsets or any(
            channels[cid].topic in topics for cid in offsets if cid in channels
        )

    chunks = sorted(
        (c for c in summary.chunk_indexes if may_hold(c)), key=lambda c: c.chunk_start_offset
    )
    for index in chunks:
        f.seek(index.chunk_start_offset + 1 + 8)
        chunk = Chunk.read(ReadDataStream(f))
        data, size = get_chunk_data_stream(chunk, validate_crc=True)
        buf = data.read(size)
        if len(buf) != size:
            raise ValueError(f"chunk at {index.chunk_start_offset} is short of its records")
        view = memoryview(buf)
        pos = 0
        while pos < size:
            if pos + _RECORD_HEAD.size > size:
                raise ValueError(f"a record in the chunk at {index.chunk_start_offset} is cut")
            opcode, length = _RECORD_HEAD.unpack_from(view, pos)
            start = pos + _RECORD_HEAD.size
            pos = start + length
            if pos > size:
                raise ValueError(f"a record in the chunk at {index.chunk_start_offset} is cut")
            if opcode != _MESSAGE_OPCODE:
                continue
            if length < _MESSAGE_HEAD.size:
                raise ValueError("a message record is shorter than its header")
            cid, _, log_time, _ = _MESSAGE_HEAD.unpack_from(view, start)
            if cid not in wanted:
                if cid not in channels:
                    raise ValueError(f"a message names channel {cid}, which the log lacks")
                continue
            schema, channel = wanted[cid]
            yield schema, channel, _Message(log_time, bytes(view[start + _MESSAGE_HEAD.size : pos]))


def _normalise_type(name: str) -> str:
    """'sensor_msgs/LaserScan' and 'sensor_msgs/msg/LaserScan' name the same type."""
    parts = name.split("/")
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    return name


def _describe(err: Exception) -> str:
    text = str(err).strip().splitlines()[0] if str(err).strip() else ""
    name = type(err).__name__
    if name in ("EndOfFile", "EOFError"):
        return "it ends early (the file is truncated)"
    if name == "InvalidMagic":
        return "it does not start with the MCAP magic bytes"
    return f"{name}: {text}" if text else name
