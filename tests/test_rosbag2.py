"""Bags from other tools: a rosbag2 folder (MCAP storage) written by rosbags, with the laser
on another topic and odometry only as the odom -> base_link transform on /tf."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner, Result
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from thrunmap.errors import LogError
from thrunmap.geometry import Pose, quaternion_from_yaw
from thrunmap.io.logs import LogReader
from thrunmap.io.records import OdomRecord, ScanRecord, TopicNames
from thrunmap_cli.main import main

LASER = "sensor_msgs/msg/LaserScan"
TF = "tf2_msgs/msg/TFMessage"


def run(*args: object) -> Result:
    return CliRunner().invoke(main, [str(a) for a in args])


def _stamp(types: Any, t: float) -> Any:
    sec = int(t)
    return types["builtin_interfaces/msg/Time"](sec=sec, nanosec=round((t - sec) * 1e9))


def _transform(types: Any, t: float, parent: str, child: str, pose: Pose) -> Any:
    qx, qy, qz, qw = quaternion_from_yaw(pose.theta)
    return types["geometry_msgs/msg/TransformStamped"](
        header=types["std_msgs/msg/Header"](stamp=_stamp(types, t), frame_id=parent),
        child_frame_id=child,
        transform=types["geometry_msgs/msg/Transform"](
            translation=types["geometry_msgs/msg/Vector3"](x=pose.x, y=pose.y, z=0.0),
            rotation=types["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
        ),
    )


@pytest.fixture(scope="module", params=["mcap", "sqlite3"])
def bag(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory, small_log: Path
) -> Path:
    """The small log's laser scans on /base_scan and its odometry as TF on /tf, with the
    transform interleaved with one the reader must ignore (map -> odom); in a bag of MCAP or
    of sqlite3 storage."""
    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    path = tmp_path_factory.mktemp("bags") / "other_tool"
    records = list(LogReader(small_log).records(include=("laser", "odom")))
    plugin = StoragePlugin.MCAP if request.param == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as w:
        scan_conn = w.add_connection("/base_scan", LASER, typestore=ts)
        tf_conn = w.add_connection("/tf", TF, typestore=ts)
        for rec in records:
            ns = round(rec.t * 1e9)
            if isinstance(rec, ScanRecord):
                n = len(rec.ranges)
                msg = T[LASER](
                    header=T["std_msgs/msg/Header"](stamp=_stamp(T, rec.t), frame_id="laser"),
                    angle_min=rec.angle_min,
                    angle_max=rec.angle_min + (n - 1) * rec.angle_increment,
                    angle_increment=rec.angle_increment,
                    time_increment=0.0,
                    scan_time=0.0,
                    range_min=rec.range_min,
                    range_max=rec.range_max,
                    ranges=rec.ranges.astype(np.float32),
                    intensities=np.zeros(0, dtype=np.float32),
                )
                w.write(scan_conn, ns, ts.serialize_cdr(msg, LASER))
            elif isinstance(rec, OdomRecord):
                tfs = [
                    _transform(T, rec.t, "map", "odom", Pose(0.0, 0.0, 0.0)),
                    _transform(T, rec.t, "odom", "base_link", rec.pose),
                ]
                w.write(tf_conn, ns, ts.serialize_cdr(T[TF](transforms=tfs), TF))
    return path


def test_reader_opens_a_rosbag2_folder_and_reads_tf_odometry(bag: Path, small_log: Path) -> None:
    reader = LogReader(bag, TopicNames(laser="/base_scan", odom="/tf"))
    got = list(reader.records(include=("laser", "odom")))
    want = list(LogReader(small_log).records(include=("laser", "odom")))
    assert len(got) == len(want)
    for a, b in zip(got, want, strict=True):
        assert type(a) is type(b) and a.t == pytest.approx(b.t, abs=1e-9)
        if isinstance(a, OdomRecord) and isinstance(b, OdomRecord):
            assert (a.pose.x, a.pose.y, a.pose.theta) == pytest.approx(
                (b.pose.x, b.pose.y, b.pose.theta), abs=1e-9
            )
        elif isinstance(a, ScanRecord) and isinstance(b, ScanRecord):
            np.testing.assert_array_equal(a.ranges, b.ranges)


def test_build_grid_and_localize_run_on_the_bag(tmp_path: Path, bag: Path) -> None:
    topics = ("--laser-topic", "/base_scan", "--odom-topic", "/tf")
    grid = run("build-grid", bag, "--sensor", "laser", *topics, "--out", tmp_path / "m", "--json")
    assert grid.exit_code == 0, grid.output
    assert json.loads(grid.output)["scans"] > 100
    loc = run("localize", bag, "--sensor", "laser", *topics, "--out", tmp_path / "l", "--json")
    assert loc.exit_code == 0, loc.output
    assert json.loads(loc.output)["odometry"] is True
    # Without the topic names the reader says where to look.
    plain = run("localize", bag, "--sensor", "laser", "--out", tmp_path / "x")
    assert plain.exit_code == 1 and "--laser-topic" in plain.output


def test_folders_that_are_not_mcap_bags_are_clear_errors(tmp_path: Path) -> None:
    with pytest.raises(LogError, match=r"metadata\.yaml"):
        LogReader(tmp_path)
    (tmp_path / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n  storage_identifier: zstd_blob\n"
        "  relative_file_paths: [a.blob]\n"
    )
    with pytest.raises(LogError, match="ros2 bag convert"):
        LogReader(tmp_path)
    (tmp_path / "metadata.yaml").write_text("rosbag2_bagfile_information: [not, a, mapping]\n")
    with pytest.raises(LogError, match=r"metadata\.yaml cannot be read"):
        LogReader(tmp_path)


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_a_bag_whose_recorder_clock_stepped_back_reads_as_recorded(
    tmp_path: Path, storage: str
) -> None:
    """Log times 5, 6, 3, 4 s on /base_scan (the recorder's clock stepped back) with header
    stamps 1 to 4 s: both storages read the scans in the order they were recorded, by their
    header stamps, with one warning; rosbags alone would sort the sqlite3 bag by log time."""
    from thrunmap.io.logs import LogWarning

    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    path = tmp_path / "stepped"
    with Writer(path, version=9, storage_plugin=plugin) as w:
        conn = w.add_connection("/base_scan", LASER, typestore=ts)
        for log_s, stamp in [(5, 1.0), (6, 2.0), (3, 3.0), (4, 4.0)]:
            msg = T[LASER](
                header=T["std_msgs/msg/Header"](stamp=_stamp(T, stamp), frame_id="laser"),
                angle_min=0.0,
                angle_max=0.1,
                angle_increment=0.1,
                time_increment=0.0,
                scan_time=0.0,
                range_min=0.1,
                range_max=10.0,
                ranges=np.full(2, stamp, dtype=np.float32),
                intensities=np.zeros(0, dtype=np.float32),
            )
            w.write(conn, log_s * 10**9, ts.serialize_cdr(msg, LASER))
    reader = LogReader(path, TopicNames(laser="/base_scan"))
    with pytest.warns(LogWarning, match="log times run backwards on '/base_scan'"):
        scans = [r for r in reader.records(include=("laser",)) if isinstance(r, ScanRecord)]
    assert [s.t for s in scans] == [1.0, 2.0, 3.0, 4.0]
    assert [float(s.ranges[0]) for s in scans] == [1.0, 2.0, 3.0, 4.0]
    assert reader.log_time_backwards == {"/base_scan": 1}
