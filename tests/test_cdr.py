"""The fixed-layout CDR of thrunmap.io.cdr against rosbags' serializer and deserializer."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from thrunmap.io import cdr
from thrunmap.io.logs import _typestore

TS = _typestore()
T = TS.types
LASER_SCAN = "sensor_msgs/msg/LaserScan"
ODOMETRY = "nav_msgs/msg/Odometry"
TF = "tf2_msgs/msg/TFMessage"
POSE_ARRAY = "geometry_msgs/msg/PoseArray"

frames = st.text(max_size=12)
f32 = st.floats(width=32)
f64 = st.floats()
stamps = st.tuples(st.integers(-(2**31), 2**31 - 1), st.integers(0, 2**32 - 1))


def _header(stamp: tuple[int, int], frame: str) -> Any:
    time = T["builtin_interfaces/msg/Time"](sec=stamp[0], nanosec=stamp[1])
    return T["std_msgs/msg/Header"](stamp=time, frame_id=frame)


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, np.ndarray):
        return bool(np.array_equal(a, np.asarray(b), equal_nan=True))
    if isinstance(a, tuple | list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return bool(a == b)


def _scan(stamp: tuple[int, int], frame: str, fields: list[float], ranges: list[float]) -> Any:
    names = ("angle_min", "angle_max", "angle_increment", "time_increment", "scan_time")
    kw = dict(zip((*names, "range_min", "range_max"), fields, strict=True))
    return T[LASER_SCAN](
        header=_header(stamp, frame),
        ranges=np.array(ranges, dtype=np.float32),
        intensities=np.zeros(len(ranges) % 3, dtype=np.float32),
        **kw,
    )


@settings(max_examples=150, deadline=None)
@given(stamps, frames, st.lists(f32, min_size=7, max_size=7), st.lists(f32, max_size=40))
def test_scans_encode_and_decode_as_rosbags_does(
    stamp: tuple[int, int], frame: str, fields: list[float], ranges: list[float]
) -> None:
    msg = _scan(stamp, frame, fields, ranges)
    ref = bytes(TS.serialize_cdr(msg, LASER_SCAN))
    ours = cdr.encode_scan(*stamp, frame, tuple(fields), msg.ranges, msg.intensities)  # type: ignore[arg-type]
    assert ours == ref
    got = cdr.decode_scan(ref)
    assert got is not None
    back = TS.deserialize_cdr(ref, LASER_SCAN)
    want = (
        back.header.stamp.sec, back.header.stamp.nanosec, back.angle_min, back.angle_increment,
        back.scan_time, back.range_min, back.range_max, back.ranges,
    )  # fmt: skip
    assert _same(tuple(got), want)
    assert got.ranges.flags.writeable


@settings(max_examples=150, deadline=None)
@given(stamps, frames, frames, st.lists(f64, min_size=85, max_size=85))
def test_odometry_encodes_and_decodes_as_rosbags_does(
    stamp: tuple[int, int], frame: str, child: str, v: list[float]
) -> None:
    vec = T["geometry_msgs/msg/Vector3"]
    msg = T[ODOMETRY](
        header=_header(stamp, frame),
        child_frame_id=child,
        pose=T["geometry_msgs/msg/PoseWithCovariance"](
            pose=T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=v[0], y=v[1], z=v[2]),
                orientation=T["geometry_msgs/msg/Quaternion"](x=v[3], y=v[4], z=v[5], w=v[6]),
            ),
            covariance=np.array(v[7:43]),
        ),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](
                linear=vec(x=v[43], y=v[44], z=v[45]), angular=vec(x=v[46], y=v[47], z=v[48])
            ),
            covariance=np.array(v[49:85]),
        ),
    )
    ref = bytes(TS.serialize_cdr(msg, ODOMETRY))
    assert cdr.encode_odometry(*stamp, frame, child, v) == ref
    got = cdr.decode_odometry(ref)
    assert got is not None
    want = (
        *stamp, v[0], v[1], v[3], v[4], v[5], v[6], v[43], v[48],
        (v[7], v[14], v[42]), (v[49], v[84]),
    )  # fmt: skip
    assert _same(tuple(got), want)


@settings(max_examples=100, deadline=None)
@given(
    st.lists(st.tuples(stamps, frames, frames, st.lists(f64, min_size=7, max_size=7)), max_size=4)
)
def test_transforms_encode_and_decode_as_rosbags_does(
    items: list[tuple[tuple[int, int], str, str, list[float]]],
) -> None:
    vec = T["geometry_msgs/msg/Vector3"]
    fields = [
        cdr.TransformFields(*stamp, frame, child, tuple(v[:3]), tuple(v[3:]))  # type: ignore[arg-type]
        for stamp, frame, child, v in items
    ]
    msg = T[TF](
        transforms=[
            T["geometry_msgs/msg/TransformStamped"](
                header=_header(stamp, frame),
                child_frame_id=child,
                transform=T["geometry_msgs/msg/Transform"](
                    translation=vec(x=v[0], y=v[1], z=v[2]),
                    rotation=T["geometry_msgs/msg/Quaternion"](x=v[3], y=v[4], z=v[5], w=v[6]),
                ),
            )
            for stamp, frame, child, v in items
        ]
    )
    ref = bytes(TS.serialize_cdr(msg, TF))
    assert cdr.encode_tf(fields) == ref
    got = cdr.decode_tf(ref)
    assert got is not None and _same(got, fields)


@settings(max_examples=100, deadline=None)
@given(stamps, frames, st.lists(st.lists(f64, min_size=7, max_size=7), max_size=5))
def test_pose_arrays_encode_and_decode_as_rosbags_does(
    stamp: tuple[int, int], frame: str, poses: list[list[float]]
) -> None:
    msg = T[POSE_ARRAY](
        header=_header(stamp, frame),
        poses=[
            T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=p[0], y=p[1], z=p[2]),
                orientation=T["geometry_msgs/msg/Quaternion"](x=p[3], y=p[4], z=p[5], w=p[6]),
            )
            for p in poses
        ],
    )
    ref = bytes(TS.serialize_cdr(msg, POSE_ARRAY))
    array = np.array(poses, dtype=np.float64).reshape(-1, 7)
    assert cdr.encode_pose_array(*stamp, frame, array) == ref
    got = cdr.decode_pose_array(ref)
    assert got is not None and _same(got, (*stamp, array))


def _sample(kind: str) -> bytes:
    if kind == LASER_SCAN:
        msg = _scan((3, 4), "base_link", [0.0, 3.0, 0.26, 0.0, 0.2, 0.1, 4.0], [1.0] * 24)
    elif kind == POSE_ARRAY:
        return cdr.encode_pose_array(3, 4, "map", np.ones((2, 7)))
    elif kind == TF:
        tf = cdr.TransformFields(3, 4, "odom", "base_link", (1.0, 2.0, 0.0), (0, 0, 0, 1.0))
        return cdr.encode_tf([tf])
    else:
        return cdr.encode_odometry(3, 4, "odom", "base_link", [0.5] * 85)
    return bytes(TS.serialize_cdr(msg, kind))


DECODERS = {
    LASER_SCAN: cdr.decode_scan,
    ODOMETRY: cdr.decode_odometry,
    TF: cdr.decode_tf,
    POSE_ARRAY: cdr.decode_pose_array,
}


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(sorted(DECODERS)), st.data())
def test_damaged_bytes_are_left_to_rosbags(kind: str, data: st.DataObject) -> None:
    """Where rosbags refuses the bytes the fast path declines them; where it reads them, the
    fast path reads the same values or declines."""
    raw = bytearray(_sample(kind))
    for _ in range(data.draw(st.integers(1, 3))):
        action = data.draw(st.sampled_from(["flip", "cut", "grow"]))
        if action == "flip" and raw:
            at = data.draw(st.integers(0, len(raw) - 1))
            raw[at] = data.draw(st.integers(0, 255))
        elif action == "cut":
            del raw[data.draw(st.integers(0, len(raw))) :]
        else:
            raw += bytes(data.draw(st.integers(1, 8)))
    damaged = bytes(raw)
    fast = DECODERS[kind](damaged)
    try:
        TS.deserialize_cdr(damaged, kind)
    except Exception:
        assert fast is None
        return
    if fast is None:
        return
    # rosbags read it too: the fast path's values must be what the reference gives for them.
    assert _same(DECODERS[kind](_reencode(kind, damaged)), fast)


def _reencode(kind: str, data: bytes) -> bytes:
    """rosbags' reading of ``data`` written back by rosbags (canonical bytes)."""
    return bytes(TS.serialize_cdr(TS.deserialize_cdr(data, kind), kind))
