"""CDR bytes of the message types a log holds by the ten thousand, filled and read directly.

sensor_msgs/msg/LaserScan, nav_msgs/msg/Odometry, tf2_msgs/msg/TFMessage and
geometry_msgs/msg/PoseArray are fixed layouts:
a header (stamp, frame id), strings, then runs of float32 or float64. rosbags (the reference for
every type, and the only path for all others) builds a Python object per message and walks its
fields one by one; at tens of thousands of messages per second that is most of the cost of
reading or writing a log. Here the same bytes are packed and unpacked with one ``struct``
layout per message (numpy for the ranges). Little-endian CDR (XCDR1, encapsulation 0x0001)
only, as ROS 2 writes it.

The encoders give rosbags' ``serialize_cdr`` bytes exactly; the decoders give what rosbags'
``deserialize_cdr`` reads, or None for anything they do not take on (big-endian data, a size
that does not add up, a string without its terminating NUL or not UTF-8, trailing bytes
rosbags would refuse), which the caller then hands to rosbags, so that damaged bytes fail as
they always did. Both are tested against rosbags, on random and on damaged messages.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from functools import lru_cache
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "ScanFields",
    "decode",
    "decode_odometry",
    "decode_pose_array",
    "decode_scan",
    "decode_tf",
    "encode_odometry",
    "encode_pose_array",
    "encode_scan",
    "encode_tf",
    "odometry_of_message",
    "pose_array_of_message",
    "scan_of_message",
    "transforms_of_message",
]

_ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR, little-endian
_STAMP = struct.Struct("<iI")  # a header's stamp: sec, nanosec
_U32 = struct.Struct("<I")
_SCAN_FIELDS = struct.Struct("<7fI")  # the seven float32 fields, then the ranges' count
_ODOM_VALUES = struct.Struct("<85d")  # pose (7), its covariance (36), twist (6), covariance
_TRANSFORM = struct.Struct("<7d")  # translation, rotation
_POSE = struct.Struct("<7d")  # position, orientation
# rosbags accepts up to 3 bytes after the last field (the padding of a message to 4).
_SLACK = 3


def _pad(offset: int, size: int) -> int:
    """Bytes to add at ``offset`` (from the end of the encapsulation) to align to ``size``."""
    return -offset % size


@lru_cache(maxsize=64)  # a log has a handful of frame names
def _string(text: str) -> bytes:
    """Return a CDR string: its length with the NUL, the UTF-8 bytes, the NUL."""
    data = text.encode() + b"\x00"
    return _U32.pack(len(data)) + data


@lru_cache(maxsize=64)
def _frames(offset: int, frame_id: str, child_frame_id: str) -> bytes:
    """Return a header's frame id and a child frame id as CDR strings, then padding to 8.

    ``offset`` is where the first string starts, modulo 8: the bytes depend only on it and the
    names, so an encoder pays for them once per log.
    """
    out = _string(frame_id)
    out += b"\x00" * _pad(offset + len(out), 4) + _string(child_frame_id)
    return out + b"\x00" * _pad(offset + len(out), 8)


class ScanFields(NamedTuple):
    """The fields of a LaserScan that the log reader uses."""

    sec: int
    nanosec: int
    angle_min: float
    angle_increment: float
    scan_time: float
    range_min: float
    range_max: float
    ranges: NDArray[np.float32]


class OdometryFields(NamedTuple):
    """The fields of an Odometry that the log reader uses (covariances row-major 6 x 6)."""

    sec: int
    nanosec: int
    x: float
    y: float
    qx: float
    qy: float
    qz: float
    qw: float
    v: float
    omega: float
    pose_variance: tuple[float, float, float]
    twist_variance: tuple[float, float]


class TransformFields(NamedTuple):
    """One TransformStamped of a TFMessage."""

    sec: int
    nanosec: int
    frame_id: str
    child_frame_id: str
    translation: tuple[float, float, float]
    rotation: tuple[float, float, float, float]


def encode_scan(
    sec: int,
    nanosec: int,
    frame_id: str,
    fields: tuple[float, float, float, float, float, float, float],
    ranges: NDArray[np.float32],
    intensities: NDArray[np.float32],
) -> bytes:
    """Return a sensor_msgs/msg/LaserScan as CDR.

    Parameters
    ----------
    sec, nanosec : int
        The header's stamp.
    frame_id : str
        The header's frame.
    fields : tuple of 7 float
        angle_min, angle_max, angle_increment, time_increment, scan_time, range_min, range_max.
    ranges, intensities : ndarray of float32
        The readings.

    Returns
    -------
    bytes
        As rosbags' ``serialize_cdr`` writes them.
    """
    head = _STAMP.pack(sec, nanosec) + _string(frame_id)
    pad = _pad(len(head), 4)
    return b"".join(
        (
            _ENCAPSULATION,
            head,
            b"\x00" * pad,
            _SCAN_FIELDS.pack(*fields, len(ranges)),
            np.ascontiguousarray(ranges, dtype="<f4").tobytes(),
            _U32.pack(len(intensities)),
            np.ascontiguousarray(intensities, dtype="<f4").tobytes(),
        )
    )


def encode_odometry(
    sec: int,
    nanosec: int,
    frame_id: str,
    child_frame_id: str,
    values: Sequence[float],
) -> bytes:
    """Return a nav_msgs/msg/Odometry as CDR.

    Parameters
    ----------
    sec, nanosec : int
        The header's stamp.
    frame_id, child_frame_id : str
        The header's frame and the child frame.
    values : sequence of 85 float
        Position (x, y, z), orientation (x, y, z, w), the pose covariance (36, row-major),
        the twist (linear x, y, z, angular x, y, z) and its covariance (36).

    Returns
    -------
    bytes
        As rosbags' ``serialize_cdr`` writes them.
    """
    return b"".join(
        (
            _ENCAPSULATION,
            _STAMP.pack(sec, nanosec),
            _frames(_STAMP.size, frame_id, child_frame_id),
            _ODOM_VALUES.pack(*values),
        )
    )


def encode_tf(transforms: Sequence[TransformFields]) -> bytes:
    """Return a tf2_msgs/msg/TFMessage as CDR.

    Parameters
    ----------
    transforms : sequence of TransformFields
        The transforms, in order.

    Returns
    -------
    bytes
        As rosbags' ``serialize_cdr`` writes them.
    """
    out = bytearray(_U32.pack(len(transforms)))
    for tf in transforms:
        out += b"\x00" * _pad(len(out), 4)
        out += _STAMP.pack(tf.sec, tf.nanosec)
        out += _frames(len(out) % 8, tf.frame_id, tf.child_frame_id)
        out += _TRANSFORM.pack(*tf.translation, *tf.rotation)
    return _ENCAPSULATION + bytes(out)


def encode_pose_array(sec: int, nanosec: int, frame_id: str, poses: NDArray[np.float64]) -> bytes:
    """Return a geometry_msgs/msg/PoseArray as CDR.

    Parameters
    ----------
    sec, nanosec : int
        The header's stamp.
    frame_id : str
        The header's frame.
    poses : (N, 7) ndarray of float64
        Per pose: position (x, y, z), orientation (x, y, z, w).

    Returns
    -------
    bytes
        As rosbags' ``serialize_cdr`` writes them.
    """
    head = _STAMP.pack(sec, nanosec) + _string(frame_id)
    head += b"\x00" * _pad(len(head), 4) + _U32.pack(len(poses))
    if len(poses):
        head += b"\x00" * _pad(len(head), 8)
    return _ENCAPSULATION + head + np.ascontiguousarray(poses, dtype="<f8").tobytes()


def decode_pose_array(data: bytes) -> tuple[int, int, NDArray[np.float64]] | None:
    """Read a geometry_msgs/msg/PoseArray; None where rosbags should decide.

    Parameters
    ----------
    data : bytes
        The CDR message.

    Returns
    -------
    (int, int, (N, 7) ndarray of float64) or None
        The stamp and the poses, or None (see the module docstring).
    """
    head = _header(data)
    if head is None:
        return None
    sec, nanosec, at = head
    if at + 4 > len(data):
        return None
    (count,) = _U32.unpack_from(data, at)
    at += 4
    if count:
        at += _pad(at - 4, 8)
    end = at + 56 * count
    if not _complete(data, end):
        return None
    poses = np.frombuffer(data, dtype="<f8", count=7 * count, offset=at).reshape(count, 7)
    return sec, nanosec, poses.astype(np.float64)


def _read_string(data: bytes, at: int) -> tuple[str, int] | None:
    """Read a CDR string at ``at`` (absolute, aligned): the text and the offset after it."""
    if at + 4 > len(data):
        return None
    (length,) = _U32.unpack_from(data, at)
    end = at + 4 + length
    if length == 0 or end > len(data) or data[end - 1] != 0:
        return None
    try:
        return data[at + 4 : end - 1].decode(), end
    except UnicodeDecodeError:
        return None


def _header(data: bytes) -> tuple[int, int, int] | None:
    """Read the encapsulation and the header: stamp, and the offset after them aligned to 4."""
    if len(data) < 16 or data[:2] != b"\x00\x01":
        return None
    sec, nanosec = _STAMP.unpack_from(data, 4)
    text = _read_string(data, 12)
    if text is None:
        return None
    return sec, nanosec, text[1] + _pad(text[1] - 4, 4)


def _complete(data: bytes, end: int) -> bool:
    """Whether the message ends at ``end`` as rosbags would accept it."""
    return end <= len(data) <= end + _SLACK


def decode_scan(data: bytes) -> ScanFields | None:
    """Read a sensor_msgs/msg/LaserScan; None where rosbags should decide.

    Parameters
    ----------
    data : bytes
        The CDR message.

    Returns
    -------
    ScanFields or None
        The fields (``ranges`` a writable copy), or None (see the module docstring).
    """
    head = _header(data)
    if head is None:
        return None
    sec, nanosec, at = head
    if at + _SCAN_FIELDS.size > len(data):
        return None
    a_min, _, a_inc, _, scan_time, r_min, r_max, n = _SCAN_FIELDS.unpack_from(data, at)
    at += _SCAN_FIELDS.size
    if at + 4 * n + 4 > len(data):
        return None
    ranges = np.frombuffer(data, dtype="<f4", count=n, offset=at).astype(np.float32)
    at += 4 * n
    (m,) = _U32.unpack_from(data, at)
    end = at + 4 + 4 * m
    if not _complete(data, end):
        return None
    return ScanFields(sec, nanosec, a_min, a_inc, scan_time, r_min, r_max, ranges)


def decode_odometry(data: bytes) -> OdometryFields | None:
    """Read a nav_msgs/msg/Odometry; None where rosbags should decide.

    Parameters
    ----------
    data : bytes
        The CDR message.

    Returns
    -------
    OdometryFields or None
        The fields, or None (see the module docstring).
    """
    head = _header(data)
    if head is None:
        return None
    sec, nanosec, at = head
    child = _read_string(data, at)
    if child is None:
        return None
    at = child[1]
    at += _pad(at - 4, 8)
    end = at + _ODOM_VALUES.size
    if not _complete(data, end):
        return None
    v = _ODOM_VALUES.unpack_from(data, at)
    return OdometryFields(
        sec, nanosec, v[0], v[1], v[3], v[4], v[5], v[6], v[43], v[48],
        (v[7], v[14], v[42]), (v[49], v[84]),
    )  # fmt: skip


def decode_tf(data: bytes) -> list[TransformFields] | None:
    """Read a tf2_msgs/msg/TFMessage; None where rosbags should decide.

    Parameters
    ----------
    data : bytes
        The CDR message.

    Returns
    -------
    list of TransformFields or None
        The transforms, or None (see the module docstring).
    """
    if len(data) < 8 or data[:2] != b"\x00\x01":
        return None
    (count,) = _U32.unpack_from(data, 4)
    at = 8
    out = []
    for _ in range(count):
        at += _pad(at - 4, 4)
        if at + 8 > len(data):
            return None
        sec, nanosec = _STAMP.unpack_from(data, at)
        frame = _read_string(data, at + 8)
        if frame is None:
            return None
        at = frame[1] + _pad(frame[1] - 4, 4)
        child = _read_string(data, at)
        if child is None:
            return None
        at = child[1] + _pad(child[1] - 4, 8)
        if at + _TRANSFORM.size > len(data):
            return None
        t = _TRANSFORM.unpack_from(data, at)
        at += _TRANSFORM.size
        out.append(TransformFields(sec, nanosec, frame[0], child[0], t[:3], t[3:]))
    return out if _complete(data, at) else None


# The same fields from a message rosbags decoded (the reference path, and every message the
# fixed layouts decline).


def scan_of_message(msg: Any) -> ScanFields:
    """Return a LaserScan that rosbags decoded as the fields the reader uses."""
    return ScanFields(
        msg.header.stamp.sec,
        msg.header.stamp.nanosec,
        msg.angle_min,
        msg.angle_increment,
        msg.scan_time,
        msg.range_min,
        msg.range_max,
        np.array(msg.ranges, dtype=np.float32),
    )


def odometry_of_message(msg: Any) -> OdometryFields:
    """Return an Odometry that rosbags decoded as the fields the reader uses."""
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    pc, tc = msg.pose.covariance, msg.twist.covariance
    return OdometryFields(
        msg.header.stamp.sec,
        msg.header.stamp.nanosec,
        p.x,
        p.y,
        q.x,
        q.y,
        q.z,
        q.w,
        msg.twist.twist.linear.x,
        msg.twist.twist.angular.z,
        (pc.item(0), pc.item(7), pc.item(35)),
        (tc.item(0), tc.item(35)),
    )


def pose_array_of_message(msg: Any) -> tuple[int, int, NDArray[np.float64]]:
    """Return a PoseArray that rosbags decoded as its stamp and (N, 7) poses."""
    poses = [
        (p.position.x, p.position.y, p.position.z, p.orientation.x, p.orientation.y,
         p.orientation.z, p.orientation.w)
        for p in msg.poses
    ]  # fmt: skip
    return (
        msg.header.stamp.sec,
        msg.header.stamp.nanosec,
        np.array(poses, dtype=np.float64).reshape(-1, 7),
    )


def transforms_of_message(msg: Any) -> list[TransformFields]:
    """Return a TFMessage that rosbags decoded as the fields the reader uses."""
    out = []
    for tf in msg.transforms:
        p, q = tf.transform.translation, tf.transform.rotation
        out.append(
            TransformFields(
                tf.header.stamp.sec,
                tf.header.stamp.nanosec,
                tf.header.frame_id,
                tf.child_frame_id,
                (p.x, p.y, p.z),
                (q.x, q.y, q.z, q.w),
            )
        )
    return out


_DECODERS: dict[str, tuple[Callable[[bytes], Any], Callable[[Any], Any]]] = {
    "sensor_msgs/msg/LaserScan": (decode_scan, scan_of_message),
    "nav_msgs/msg/Odometry": (decode_odometry, odometry_of_message),
    "tf2_msgs/msg/TFMessage": (decode_tf, transforms_of_message),
    "geometry_msgs/msg/PoseArray": (decode_pose_array, pose_array_of_message),
}


def decode(data: bytes, msgtype: str, deserialize: Callable[[bytes, str], Any]) -> Any:
    """Return a message's fields: by its fixed layout, or from ``deserialize`` where declined.

    Parameters
    ----------
    data : bytes
        The CDR message.
    msgtype : str
        One of LaserScan, Odometry, TFMessage, PoseArray (full ROS 2 names).
    deserialize : callable
        rosbags' ``deserialize_cdr`` (it raises on bytes it cannot read).

    Returns
    -------
    ScanFields, OdometryFields, list of TransformFields or (sec, nanosec, poses)
        As the type's decoder returns them.
    """
    fast, of_message = _DECODERS[msgtype]
    fields = fast(data)
    return of_message(deserialize(data, msgtype)) if fields is None else fields
