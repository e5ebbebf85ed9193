from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer
from rosbags.typesys import Stores, get_typestore

from thrunmap.errors import LogError, LogFormatError
from thrunmap.geometry import Pose
from thrunmap.io.logs import LogReader, LogWarning, LogWriter
from thrunmap.io.records import OdomRecord, PeopleRecord, Record, ScanRecord, TopicNames

if TYPE_CHECKING:
    from rosbags.typesys.store import MsgType

STORE = get_typestore(Stores.ROS2_JAZZY)
T = STORE.types


def _header(t: float, frame: str = "base_link") -> MsgType:
    sec = int(t)
    stamp = T["builtin_interfaces/msg/Time"](sec=sec, nanosec=round((t - sec) * 1e9))
    return T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)


def _scan_cdr(sec: int, ranges: Any, range_min: float, range_max: float) -> bytes:
    msg = T["sensor_msgs/msg/LaserScan"](
        header=_header(sec),
        angle_min=0.0,
        angle_max=0.26 * (len(ranges) - 1),
        angle_increment=0.26,
        time_increment=0.0,
        scan_time=0.0,
        range_min=range_min,
        range_max=range_max,
        ranges=np.asarray(ranges, np.float32),
        intensities=np.zeros(0, np.float32),
    )
    return bytes(STORE.serialize_cdr(msg, "sensor_msgs/msg/LaserScan"))


def laser_scan_cdr(sec: int, ranges: np.ndarray) -> bytes:
    return _scan_cdr(sec, ranges, 0.1, 6.5)


def odometry_cdr(t: float, frame: str = "base_link") -> bytes:
    """A nav_msgs/Odometry at the origin, stamped ``t`` seconds."""
    vec = T["geometry_msgs/msg/Vector3"]
    msg = T["nav_msgs/msg/Odometry"](
        header=_header(t, frame),
        child_frame_id="base_link",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](
            pose=T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
                orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
            ),
            covariance=np.zeros(36),
        ),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](
                linear=vec(x=0.0, y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=0.0)
            ),
            covariance=np.zeros(36),
        ),
    )
    return bytes(STORE.serialize_cdr(msg, "nav_msgs/msg/Odometry"))


def raw_mcap(
    path: Path, messages: list[tuple[str, str, int, bytes]], **writer_options: Any
) -> Path:
    """Write (topic, type, log time ns, CDR) messages with the bare mcap writer, in this order."""
    with open(path, "wb") as f:
        w = Writer(f, **writer_options)
        w.start(profile="ros2")
        schemas: dict[str, int] = {}
        channels: dict[str, int] = {}
        for topic, msgtype, ns, data in messages:
            if msgtype not in schemas:
                text, _ = STORE.generate_msgdef(msgtype, ros_version=2)
                schemas[msgtype] = w.register_schema(msgtype, "ros2msg", text.encode())
            if topic not in channels:
                channels[topic] = w.register_channel(topic, "cdr", schemas[msgtype])
            w.add_message(channels[topic], log_time=ns, publish_time=ns, data=data)
        w.finish()
    return path


def _records() -> list[Record]:
    """Records of every kind; scans with no echo (sonar at range_max, laser +inf and, as older
    logs hold it, range_max), odometry with variances."""
    rng = np.random.default_rng(0)
    out: list[Record] = []
    for i in range(20):
        t = i * 0.1
        out.append(OdomRecord(t, "truth", Pose(i * 0.1, -i * 0.05, 0.1 * i - 1.0), 0.5, 0.1))
        out.append(
            OdomRecord(
                t,
                "odom",
                Pose(i * 0.1, 0.0, -0.05 * i),
                0.5,
                0.1,
                (1e-4 * i, 2e-4 * i, 3e-5 * i),
                (1e-3, 2e-3),
            )
        )
        out.append(PeopleRecord(t, rng.random((2, 2))))
        if i % 2 == 0:
            sonar = (0.3 + rng.random(24) * 6.2).astype(np.float32)
            sonar[[3, 11]] = 6.5
            laser = (0.05 + rng.random(180) * 29.95).astype(np.float32)
            laser[40:50] = np.inf
            laser[60] = 30.0
            out.append(ScanRecord(t, "sonar", sonar, 0.0, 2 * math.pi / 24, 0.3, 6.5, 0.2))
            out.append(ScanRecord(t, "laser", laser, -math.pi / 2, math.pi / 179, 0.05, 30.0, 0.2))
    return out


def write(path: Path, records: Sequence[Record], **kwargs: Any) -> Path:
    with LogWriter(path, **kwargs) as w:
        for r in records:
            w.write(r)
    return path


def test_round_trip_gives_the_same_records(tmp_path: Path) -> None:
    recs = _records()
    path = write(tmp_path / "a.mcap", recs, metadata={"world": "x"}, world_text="format: x\n")
    reader = LogReader(path)
    back = list(reader.records())
    key = {OdomRecord: 0, PeopleRecord: 1, ScanRecord: 2}
    assert len(back) == len(recs)
    for a, b in zip(
        sorted(
            recs, key=lambda r: (r.t, key[type(r)], getattr(r, "source", getattr(r, "kind", "")))
        ),
        sorted(
            back, key=lambda r: (r.t, key[type(r)], getattr(r, "source", getattr(r, "kind", "")))
        ),
        strict=True,
    ):
        assert type(a) is type(b) and a.t == pytest.approx(b.t, abs=1e-9)
        if isinstance(a, ScanRecord):
            assert isinstance(b, ScanRecord)
            np.testing.assert_array_equal(a.ranges, b.ranges)
            assert a.kind == b.kind and a.range_max == pytest.approx(b.range_max)
            assert a.angle_increment == pytest.approx(b.angle_increment, rel=1e-6)
            assert a.scan_time == pytest.approx(b.scan_time)
        elif isinstance(a, OdomRecord):
            assert isinstance(b, OdomRecord)
            assert a.source == b.source
            assert (a.pose.x, a.pose.y, a.pose.theta) == pytest.approx(
                (b.pose.x, b.pose.y, b.pose.theta)
            )
            assert (a.v, a.omega) == pytest.approx((b.v, b.omega))
            assert a.pose_variance == b.pose_variance and a.twist_variance == b.twist_variance
        else:
            assert isinstance(b, PeopleRecord)
            np.testing.assert_allclose(a.xy, b.xy)
    assert reader.metadata() == {"world": "x"}
    assert reader.world_text() == "format: x\n"
    times = [r.t for r in back]
    assert times == sorted(times)
    assert reader.topic_info["/sonar"].count == 10
    assert not (tmp_path / "a.mcap.part").exists()
    # Nothing was out of the ordinary: no echo counts as no return, nothing as invalid.
    assert reader.no_return_ranges == {"/sonar": 20, "/scan": 100}
    assert reader.invalid_ranges == reader.out_of_range_ranges == reader.too_close_ranges == {}


def test_written_messages_follow_rep117_and_ros_conventions(tmp_path: Path) -> None:
    """What other tools see: no echo as +Inf (the laser's older range_max reading kept),
    scan_time, time_increment 0, diagonal covariances with 1e6 for what planar odometry does
    not measure, and rosbag2's channel metadata, which rosbags parses."""
    from rosbags.interfaces import (
        ConnectionExtRosbag2,
        QosDurability,
        QosHistory,
        QosReliability,
    )
    from rosbags.rosbag2 import Reader

    recs = _records()
    path = write(tmp_path / "a.mcap", recs)
    odom = {round(r.t * 1e9): r for r in recs if isinstance(r, OdomRecord) and r.source == "odom"}
    seen: set[str] = set()
    with Reader(path) as reader:
        for conn in reader.connections:
            assert isinstance(conn.ext, ConnectionExtRosbag2)
            (qos,) = conn.ext.offered_qos_profiles
            assert qos.history == QosHistory.KEEP_LAST and qos.depth == 10
            assert qos.reliability == QosReliability.RELIABLE
            assert qos.durability == QosDurability.VOLATILE
        for conn, stamp, raw in reader.messages():
            msg: Any = STORE.deserialize_cdr(raw, conn.msgtype)
            if conn.topic == "/odom":  # rosbags reads the variances that were written
                rec = odom[stamp]
                diag = np.diag(np.asarray(msg.pose.covariance).reshape(6, 6))
                assert (diag[0], diag[1], diag[5]) == rec.pose_variance
                twist = np.diag(np.asarray(msg.twist.covariance).reshape(6, 6))
                assert (twist[0], twist[5]) == rec.twist_variance
            if conn.topic in seen:
                continue
            seen.add(conn.topic)
            if conn.topic == "/sonar":
                assert np.isposinf(msg.ranges[[3, 11]]).all() and np.isfinite(msg.ranges[:3]).all()
                assert msg.scan_time == pytest.approx(0.2) and msg.time_increment == 0.0
            elif conn.topic == "/scan":
                assert np.isposinf(msg.ranges[40:50]).all() and msg.ranges[60] == 30.0
            elif conn.topic in ("/odom", "/ground_truth"):
                pose = np.asarray(msg.pose.covariance).reshape(6, 6)
                twist = np.asarray(msg.twist.covariance).reshape(6, 6)
                assert (pose == np.diag(np.diag(pose))).all()
                unmeasured = 1e6 if conn.topic == "/odom" else 0.0
                assert (np.diag(pose)[2:5] == unmeasured).all()
                assert (np.diag(twist)[2:5] == unmeasured).all()
    assert {"/sonar", "/scan", "/odom", "/ground_truth"} <= seen
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    for channel in summary.channels.values():
        assert channel.metadata["topic_type_hash"].startswith("RIHS01_")


def test_read_gathers_scans_and_trajectories_in_one_pass(tmp_path: Path) -> None:
    recs = _records()
    path = write(tmp_path / "a.mcap", recs)
    reader = LogReader(path)
    data = reader.read("sonar", odometry=True, truth=True)
    sonar = [r for r in recs if isinstance(r, ScanRecord) and r.kind == "sonar"]
    assert [s.t for s in data.scans] == pytest.approx([s.t for s in sonar])
    assert all(s.kind == "sonar" for s in data.scans)
    for source, got in (("odom", data.odometry), ("truth", data.truth)):
        want = [r for r in recs if isinstance(r, OdomRecord) and r.source == source]
        assert got is not None and len(got) == len(want)
        assert got.times == pytest.approx(tuple(r.t for r in want))
        array = got.array()
        assert array.shape == (len(want), 3) and array.dtype == np.float64
        np.testing.assert_allclose(array, [[r.pose.x, r.pose.y, r.pose.theta] for r in want])
    # Only what is asked for.
    laser = reader.read("laser")
    assert len(laser.scans) == 10 and {s.kind for s in laser.scans} == {"laser"}
    assert laser.odometry is None and laser.truth is None
    truth_only = reader.read(truth=True)
    assert truth_only.scans == () and truth_only.odometry is None
    assert truth_only.truth is not None and len(truth_only.truth) == 20


def test_read_without_the_streams_gives_none(tmp_path: Path) -> None:
    scans = [r for r in _records() if isinstance(r, ScanRecord) and r.kind == "sonar"]
    data = LogReader(write(tmp_path / "s.mcap", scans)).read("sonar", odometry=True, truth=True)
    assert len(data.scans) == len(scans)
    assert data.odometry is None and data.truth is None


def test_info_json_gives_the_metadata_as_json_values(tmp_path: Path) -> None:
    """Every metadata value that is JSON text comes out as JSON values, also JSON text inside
    a decoded value (an object stored as a string within an object, or encoded twice); text
    that is not strict JSON (NaN) stays a string, so the output is valid JSON."""
    import json

    from thrunmap.evaluation.info import log_info

    metadata = {
        "world": "x",
        "seed": "3",
        "sonar": '{"count": 24}',
        "laser": "null",
        "nested": json.dumps({"rates": json.dumps({"scan": 5.0}), "name": "7"}),
        "twice": json.dumps(json.dumps([1, 2])),
        "odd": "NaN",
    }
    path = write(tmp_path / "m.mcap", _records(), metadata=metadata)
    info = log_info(path, sonar_stats=False)
    assert info.metadata == metadata  # the record as the log holds it
    out = info.as_dict()
    assert out["metadata"] == {
        "world": "x",
        "seed": 3,
        "sonar": {"count": 24},
        "laser": None,
        "nested": {"rates": {"scan": 5.0}, "name": "7"},
        "twice": [1, 2],
        "odd": "NaN",
    }
    json.dumps(out, allow_nan=False)
    assert out["no_return_ranges"] == {"/sonar": 20, "/scan": 100}
    assert out["invalid_ranges"] == out["log_time_backwards"] == {}


def test_logs_decode_with_rosbags_and_mcap_ros2(small_log: Path) -> None:
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    seen: dict[str, int] = {}
    with Reader(small_log) as reader:
        for conn, _, raw in reader.messages():
            msg: Any = store.deserialize_cdr(raw, conn.msgtype)
            seen[conn.topic] = seen.get(conn.topic, 0) + 1
            if conn.topic == "/sonar":
                assert len(msg.ranges) == 24
    assert set(seen) == {"/sonar", "/scan", "/odom", "/tf", "/ground_truth", "/people"}
    with open(small_log, "rb") as f:
        mcap_reader = make_reader(f, decoder_factories=[DecoderFactory()])
        n = 0
        for schema, channel, _, decoded in mcap_reader.iter_decoded_messages():
            n += 1
            if channel.topic == "/odom":
                assert schema is not None and schema.name == "nav_msgs/msg/Odometry"
                assert decoded.header.frame_id == "odom" and decoded.child_frame_id == "base_link"
            if channel.topic == "/tf":
                assert decoded.transforms[0].child_frame_id == "base_link"
    assert n == sum(seen.values())


def test_missing_truncated_and_corrupt_logs(tmp_path: Path, small_log: Path) -> None:
    with pytest.raises(LogError, match="does not exist"):
        LogReader(tmp_path / "none.mcap")
    data = small_log.read_bytes()
    (tmp_path / "trunc.mcap").write_bytes(data[: len(data) // 2])
    with pytest.raises(LogFormatError, match="truncated"):
        LogReader(tmp_path / "trunc.mcap")
    (tmp_path / "empty.mcap").write_bytes(b"")
    with pytest.raises(LogFormatError, match="empty"):
        LogReader(tmp_path / "empty.mcap")
    (tmp_path / "text.mcap").write_text("not a log\n")
    with pytest.raises(LogFormatError, match="magic"):
        LogReader(tmp_path / "text.mcap")
    corrupt = bytearray(data)
    mid = len(corrupt) // 3
    corrupt[mid : mid + 64] = bytes(64)
    (tmp_path / "corrupt.mcap").write_bytes(bytes(corrupt))
    with pytest.raises(LogFormatError, match="not a valid MCAP log"):
        reader = LogReader(tmp_path / "corrupt.mcap")
        list(reader.records())


def test_missing_topic_and_wrong_type(tmp_path: Path) -> None:
    recs = [r for r in _records() if isinstance(r, OdomRecord)]
    path = write(tmp_path / "odom_only.mcap", recs)
    reader = LogReader(path)
    with pytest.raises(LogError, match=r"no topic '/sonar' \(found: /ground_truth, /odom, /tf\)"):
        reader.require("/sonar", "sensor_msgs/msg/LaserScan", option="--sonar-topic", what="sonar")
    # A LaserScan recorded on the odometry topic.
    scans = [r for r in _records() if isinstance(r, ScanRecord) and r.kind == "sonar"]
    path = write(tmp_path / "wrong.mcap", scans, topics=TopicNames(sonar="/odom"))
    with pytest.raises(
        LogError,
        match="'/odom' has type 'sensor_msgs/msg/LaserScan', expected 'nav_msgs/msg/Odometry'",
    ):
        list(LogReader(path).records())


def test_rep117_ranges_are_read_and_counted_by_kind(tmp_path: Path) -> None:
    """NaN invalid, -Inf too close, finite readings outside [range_min, range_max] (negative
    ones too): NaN in the record, each counted; +Inf (no return) is the sonar's no echo,
    range_max, and stays +inf for a laser; the limits themselves are readings."""
    r = np.full(24, 2.0, dtype=np.float32)
    r[[1, 5]] = np.nan
    r[7] = -1.0
    r[8] = 0.1  # below range_min 0.3
    r[9] = np.inf
    r[10] = -np.inf
    r[12], r[13] = 0.3, 6.5
    messages = [
        ("/sonar", "sensor_msgs/msg/LaserScan", 0, _scan_cdr(0, r, 0.3, 6.5)),
        ("/scan", "sensor_msgs/msg/LaserScan", 0, _scan_cdr(0, r, 0.3, 6.5)),
        ("/sonar", "sensor_msgs/msg/LaserScan", 10**9, _scan_cdr(1, [7.0, 2.0], 0.3, 6.5)),
    ]
    reader = LogReader(raw_mcap(tmp_path / "rep117.mcap", messages))
    sonar, laser, above = cast(list[ScanRecord], list(reader.records()))
    for scan in (sonar, laser):
        assert np.isnan(scan.ranges[[1, 5, 7, 8, 10]]).all()
        assert (scan.ranges[[12, 13]] == np.array([0.3, 6.5], dtype=np.float32)).all()
    assert sonar.ranges[9] == np.float32(6.5) and np.isposinf(laser.ranges[9])
    assert np.isnan(above.ranges[0]) and above.ranges[1] == 2.0
    assert reader.invalid_ranges == {"/sonar": 2, "/scan": 2}
    assert reader.no_return_ranges == {"/sonar": 1, "/scan": 1}
    assert reader.too_close_ranges == {"/sonar": 1, "/scan": 1}
    assert reader.out_of_range_ranges == {"/sonar": 3, "/scan": 2}


def test_older_logs_with_range_max_for_no_echo_read_as_before(tmp_path: Path) -> None:
    r = np.array([6.5, 2.0, 6.5, 0.3], dtype=np.float32)
    messages = [("/scan", "sensor_msgs/msg/LaserScan", 0, _scan_cdr(0, r, 0.3, 6.5))]
    reader = LogReader(raw_mcap(tmp_path / "old.mcap", messages))
    (scan,) = cast(list[ScanRecord], list(reader.records()))
    np.testing.assert_array_equal(scan.ranges, r)
    assert reader.no_return_ranges == reader.out_of_range_ranges == {}


def test_time_going_backwards_is_an_error(tmp_path: Path) -> None:
    # Header stamps that go backwards while the log times advance (a clock reset upstream).
    messages = [
        ("/odom", "nav_msgs/msg/Odometry", i * 10**9, odometry_cdr(stamp))
        for i, stamp in enumerate([5, 6, 3])
    ]
    path = raw_mcap(tmp_path / "back.mcap", messages)
    with pytest.raises(
        LogFormatError, match=r"time goes backwards on '/odom' \(3.000 s after 6.000 s\)"
    ):
        list(LogReader(path).records())


@pytest.mark.parametrize("chunk_size", [None, 300])
def test_log_times_running_backwards_are_warned_about_once(
    tmp_path: Path, chunk_size: int | None
) -> None:
    """The recorder's clock steps back twice on /odom (log times 5, 6, 3, 4, 2) while the header
    stamps run on: each topic is read in the order the file holds it, with its header stamps,
    whether the chunks follow each other in time (one chunk) or not (small chunks)."""
    odom = [
        ("/odom", "nav_msgs/msg/Odometry", log * 10**9, odometry_cdr(stamp))
        for log, stamp in [(5, 1), (6, 2), (3, 3), (4, 4), (2, 5)]
    ]
    scans = [
        ("/sonar", "sensor_msgs/msg/LaserScan", s * 10**9, laser_scan_cdr(s, np.ones(11)))
        for s in (1, 2, 3, 4, 5)
    ]
    options = {} if chunk_size is None else {"chunk_size": chunk_size}
    path = raw_mcap(tmp_path / "clock.mcap", odom + scans, **options)
    reader = LogReader(path)
    with pytest.warns(LogWarning, match=r"log times run backwards on '/odom' \(3.000 s after 6"):
        recs = list(reader.records())
    assert [r.t for r in recs if isinstance(r, OdomRecord)] == [1.0, 2.0, 3.0, 4.0, 5.0]
    assert [r.t for r in recs if isinstance(r, ScanRecord)] == [1.0, 2.0, 3.0, 4.0, 5.0]
    assert reader.log_time_backwards == {"/odom": 2}
    # read(), and so every stage, sees the same, and the warning is given once per pass.
    with pytest.warns(LogWarning) as caught:
        data = reader.read("sonar", odometry=True)
    assert len(caught) == 1
    assert data.odometry is not None and data.odometry.times == (1.0, 2.0, 3.0, 4.0, 5.0)


def test_header_stamps_running_backwards_with_log_times_are_an_error(tmp_path: Path) -> None:
    # Both clocks step back together (a restarted simulation): the records cannot be ordered.
    messages = [("/odom", "nav_msgs/msg/Odometry", s * 10**9, odometry_cdr(s)) for s in (5, 6, 3)]
    path = raw_mcap(tmp_path / "both.mcap", messages)
    with pytest.raises(LogFormatError, match=r"time goes backwards on '/odom' \(3.000 s after"):
        list(LogReader(path).records())


def test_other_topic_names(tmp_path: Path) -> None:
    names = TopicNames(sonar="/ring", odom="/wheel_odom", truth="/gt")
    path = write(tmp_path / "named.mcap", _records(), topics=names)
    assert not list(LogReader(path).records(include=("sonar",)))  # default names: nothing
    kinds = {type(r).__name__ for r in LogReader(path, names).records(include=("sonar", "odom"))}
    assert kinds == {"ScanRecord", "OdomRecord"}


def test_interrupted_write_leaves_nothing(tmp_path: Path) -> None:
    target = tmp_path / "x.mcap"
    with pytest.raises(RuntimeError), LogWriter(target) as w:
        w.write(_records()[0])
        raise RuntimeError("boom")
    assert not target.exists() and not (tmp_path / "x.mcap.part").exists()


def test_reads_a_bag_written_by_rosbags_under_other_topic_names(tmp_path: Path) -> None:
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as BagWriter

    bag = tmp_path / "bag"
    with BagWriter(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/robot/sonar", "sensor_msgs/msg/LaserScan", typestore=STORE)
        for i in range(5):
            writer.write(conn, (100 + i) * 10**9, laser_scan_cdr(100 + i, np.full(24, 1.5 + i)))
    (mcap_file,) = bag.glob("*.mcap")
    reader = LogReader(mcap_file, TopicNames(sonar="/robot/sonar"))
    scans = cast(list[ScanRecord], list(reader.records()))
    assert [s.t for s in scans] == [100.0, 101.0, 102.0, 103.0, 104.0]
    assert scans[2].ranges[0] == pytest.approx(3.5) and scans[0].kind == "sonar"


def test_chunks_out_of_time_order_are_merged(tmp_path: Path) -> None:
    # All of one topic, then all of the other, in small chunks: the chunks overlap in time.
    messages = [
        (topic, "sensor_msgs/msg/LaserScan", i * 10**9, laser_scan_cdr(i, np.ones(11)))
        for topic in ("/sonar", "/scan")
        for i in range(10)
    ]
    path = raw_mcap(tmp_path / "merged.mcap", messages, chunk_size=300)
    recs = list(LogReader(path).records())
    assert [r.t for r in recs] == sorted(r.t for r in recs) and len(recs) == 20


def _rewrite(source_log: Path, out: Path, **writer_options: Any) -> None:
    """Copy a log's messages into a new MCAP written with ``writer_options``."""
    with source_log.open("rb") as src, out.open("wb") as f:
        source = make_reader(src)
        writer = Writer(f, **writer_options)
        writer.start(profile="ros2")
        ids: dict[int, int] = {}
        for schema, channel, message in source.iter_messages():
            assert schema is not None
            if channel.id not in ids:
                sid = writer.register_schema(schema.name, schema.encoding, schema.data)
                ids[channel.id] = writer.register_channel(
                    channel.topic, channel.message_encoding, sid
                )
            writer.add_message(
                ids[channel.id],
                log_time=message.log_time,
                data=message.data,
                publish_time=message.publish_time,
            )
        writer.finish()


@pytest.mark.parametrize(
    ("compression", "index", "chunk"),
    [
        ("ZSTD", "ALL", 4096),
        ("LZ4", "ALL", 1 << 20),
        ("NONE", "NONE", 2048),
        ("ZSTD", "CHUNK", 8192),
    ],
)
def test_chunks_read_in_file_order_give_what_mcaps_reader_gives(
    tmp_path: Path, small_log: Path, compression: str, index: str, chunk: int
) -> None:
    """The log's own parsing of chunked messages: the same messages in the same order as
    mcap's iter_messages(log_time_order=False), for every topic selection, with and without
    message indexes, compressed every way mcap writes."""
    from itertools import combinations

    from mcap.writer import CompressionType, IndexType

    out = tmp_path / "rewritten.mcap"
    _rewrite(
        small_log,
        out,
        chunk_size=chunk,
        compression=CompressionType[compression],
        index_types=IndexType[index],
    )
    log = LogReader(out)
    topics = sorted(log.topic_info)
    assert len(topics) >= 3
    for k in (1, 2, len(topics)):
        for chosen in combinations(topics, k):
            with out.open("rb") as f:
                theirs = [
                    (c.topic, m.log_time, bytes(m.data))
                    for _, c, m in make_reader(f).iter_messages(
                        topics=list(chosen), log_time_order=False
                    )
                ]
            with log._open_file() as (f, reader):
                ours = [
                    (c.topic, m.log_time, m.data)
                    for _, c, m in log._in_file_order(f, reader, list(chosen))
                ]
            assert ours == theirs and ours


def test_a_chunk_cut_short_inside_is_a_format_error(tmp_path: Path, small_log: Path) -> None:
    """A message record whose length runs past its chunk (CRCs off, so the parsing itself
    must notice): one clear error, no traceback."""
    from mcap.writer import CompressionType

    log = tmp_path / "cut.mcap"
    _rewrite(small_log, log, compression=CompressionType.NONE, enable_crcs=False)
    with log.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    first = min(c.chunk_start_offset for c in summary.chunk_indexes)
    raw = bytearray(log.read_bytes())
    # The chunk's records start after its opcode, length, start and end times, sizes, CRC,
    # its (empty) compression's name and the records' length; walk to the first message.
    at = first + 1 + 8 + 8 + 8 + 8 + 4 + 4 + 8
    while raw[at] != 0x05:
        at += 9 + int.from_bytes(raw[at + 1 : at + 9], "little")
    raw[at + 1 : at + 9] = (1 << 40).to_bytes(8, "little")
    log.write_bytes(bytes(raw))
    reader = LogReader(log)
    with pytest.raises(LogFormatError, match="not a valid MCAP log"):
        list(reader.records())
    # Found by the chunk's parsing, not later by a message decoded from the wrong bytes.
    with reader._open_file() as (f, mcap), pytest.raises(ValueError, match="is cut"):
        list(reader._in_file_order(f, mcap, sorted(reader.topic_info)))
