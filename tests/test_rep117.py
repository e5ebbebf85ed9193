"""REP 117 ranges end to end: +Inf (no return within range) keeps its free space, -Inf (too
close) and NaN (invalid) say nothing, in a bag written by rosbags as other tools write them."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner, Result
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from tests.test_logs import odometry_cdr
from thrunmap.io.logs import LogReader
from thrunmap.io.maps import read_map
from thrunmap.io.records import ScanRecord
from thrunmap.sensing.laser import LaserBeamModel
from thrunmap_cli.main import main

STORE = get_typestore(Stores.ROS2_JAZZY)
T = STORE.types
LASER = "sensor_msgs/msg/LaserScan"
ODOMETRY = "nav_msgs/msg/Odometry"
BEAMS = 180
INC = math.pi / BEAMS
ANGLE_MIN = -math.pi / 2 + INC / 2


def run(*args: object) -> Result:
    return CliRunner().invoke(main, [str(a) for a in args])


def _header(t: float, frame: str) -> Any:
    sec = int(t)
    stamp = T["builtin_interfaces/msg/Time"](sec=sec, nanosec=round((t - sec) * 1e9))
    return T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)


def _scan(t: float, ranges: np.ndarray) -> bytes:
    msg = T[LASER](
        header=_header(t, "laser"),
        angle_min=ANGLE_MIN,
        angle_max=ANGLE_MIN + (BEAMS - 1) * INC,
        angle_increment=INC,
        time_increment=0.0,
        scan_time=0.2,
        range_min=0.05,
        range_max=10.0,
        ranges=ranges.astype(np.float32),
        intensities=np.zeros(0, dtype=np.float32),
    )
    return bytes(STORE.serialize_cdr(msg, LASER))


def _odometry(t: float) -> bytes:
    return odometry_cdr(t, "odom")


def sectors() -> np.ndarray:
    """One scan of a robot at the origin facing +x: a wall 3 m to the right (beams 0-59), no
    return ahead (60-119: the room's far side is out of range), invalid readings to the left
    (120-179), with two too-close readings among them."""
    ranges = np.empty(BEAMS, dtype=np.float32)
    angles = ANGLE_MIN + np.arange(BEAMS) * INC
    ranges[:60] = 3.0 / np.cos(angles[:60] + math.pi / 2)  # the wall y = -3
    ranges[:60] = np.minimum(ranges[:60], 9.0)
    ranges[60:120] = np.inf
    ranges[120:] = np.nan
    ranges[[150, 151]] = -np.inf
    return ranges


def bag(path: Path, ranges: np.ndarray) -> Path:
    """A rosbag2 bag (MCAP storage) from rosbags: 10 scans and odometry, standing still."""
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        scans = w.add_connection("/scan", LASER, typestore=STORE)
        odom = w.add_connection("/odom", ODOMETRY, typestore=STORE)
        for k in range(20):
            t = 100.0 + 0.1 * k
            w.write(odom, round(t * 1e9), _odometry(t))
            if k % 2 == 0:
                w.write(scans, round(t * 1e9) + 1, _scan(t, ranges))
    return path


def free_cells(folder: Path, lo_deg: float, hi_deg: float) -> int:
    """Free cells (P(occupied) < 0.5) 1 to 7 m from the origin between two bearings."""
    m = read_map(folder)
    rows, cols = np.indices(m.probabilities.shape)
    x = m.spec.origin_x + (cols + 0.5) * m.spec.resolution
    y = m.spec.origin_y + (rows + 0.5) * m.spec.resolution
    d, bearing = np.hypot(x, y), np.degrees(np.arctan2(y, x))
    inside = (d > 1.0) & (d < 7.0) & (bearing > lo_deg) & (bearing < hi_deg)
    return int((inside & m.explored & (m.probabilities < 0.5)).sum())


def test_inf_beams_give_free_space_and_nan_beams_none(tmp_path: Path) -> None:
    log = bag(tmp_path / "rep117", sectors())
    result = run("build-grid", log, "--sensor", "laser", "--poses", "odom", "--out", tmp_path / "m")
    assert result.exit_code == 0, result.output
    ahead = free_cells(tmp_path / "m", -25.0, 25.0)  # +Inf: out of range, so open
    left = free_cells(tmp_path / "m", 35.0, 85.0)  # NaN and -Inf: say nothing
    right = free_cells(tmp_path / "m", -85.0, -40.0)  # before the wall
    assert ahead > 500 and right > 100 and left == 0
    # The same scans with +Inf dropped (NaN): nothing ahead is known to be free.
    dropped = sectors()
    dropped[np.isposinf(dropped)] = np.nan
    plain = bag(tmp_path / "dropped", dropped)
    result = run(
        "build-grid", plain, "--sensor", "laser", "--poses", "odom", "--out", tmp_path / "d"
    )
    assert result.exit_code == 0, result.output
    assert free_cells(tmp_path / "d", -25.0, 25.0) == 0
    # info reports each kind of reading.
    info = json.loads(run("info", log, "--json").output)
    assert info["no_return_ranges"] == {"/scan": 600}
    assert info["too_close_ranges"] == {"/scan": 20}
    assert info["invalid_ranges"] == {"/scan": 580}
    assert info["out_of_range_ranges"] == {}


def test_sonar_no_return_is_the_no_echo_reading(tmp_path: Path) -> None:
    with Writer(tmp_path / "sonar", version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection("/sonar", LASER, typestore=STORE)
        ranges = np.full(BEAMS, 2.0, dtype=np.float32)
        ranges[5] = np.inf
        w.write(conn, 10**9, _scan(1.0, ranges))
    reader = LogReader(tmp_path / "sonar")
    (scan,) = [r for r in reader.records() if isinstance(r, ScanRecord)]
    assert scan.ranges[5] == np.float32(10.0) and reader.no_return_ranges == {"/sonar": 1}


def test_the_simulator_writes_no_echo_as_inf(small_log: Path) -> None:
    from rosbags.rosbag2 import Reader

    found = {"/sonar": 0, "/scan": 0}
    with Reader(small_log) as reader:
        for conn, _, raw in reader.messages():
            if conn.topic in found:
                msg: Any = STORE.deserialize_cdr(raw, LASER)
                r = np.asarray(msg.ranges)
                assert not (r == np.float32(msg.range_max)).any()
                found[conn.topic] += int(np.isposinf(r).sum())
                assert msg.scan_time == pytest.approx(0.2) and msg.time_increment == 0.0
    assert found["/sonar"] > 0 and found["/scan"] > 0
    # Read back, the sonar's +Inf is its no echo reading, the laser's stays +inf.
    scans = [r for r in LogReader(small_log).records() if isinstance(r, ScanRecord)]
    assert all(np.isfinite(s.ranges).all() for s in scans if s.kind == "sonar")
    assert any(np.isposinf(s.ranges).any() for s in scans if s.kind == "laser")


def _model(full_circle: bool = False) -> LaserBeamModel:
    beams = 360 if full_circle else BEAMS
    inc = 2 * math.pi / beams if full_circle else INC
    start = -math.pi if full_circle else ANGLE_MIN
    return LaserBeamModel(start, inc, beams, max_range=10.0, local_range=6.0)


def _value(model: LaserBeamModel, maps: np.ndarray, x: float, y: float) -> float:
    g = model.grid
    c = round(x / g.resolution) + g.size // 2
    r = round(y / g.resolution) + g.size // 2
    return float(maps[0, r, c])


def test_laser_model_frees_runs_of_inf_and_ignores_lone_ones_and_range_max() -> None:
    model = _model()
    walls = np.full(BEAMS, 5.0, dtype=np.float32)
    run_of_inf = walls.copy()
    run_of_inf[80:100] = np.inf  # nothing within range straight ahead
    lone = walls.copy()
    lone[90] = np.inf  # a dropout among hits
    older = walls.copy()
    older[80:100] = 10.0  # an older log's no echo at range_max
    maps = [model.local_maps(r[None, :]) for r in (walls, run_of_inf, lone, older)]
    ahead = [_value(model, m, 5.5, 0.0) for m in maps]  # beyond the wall's distance
    assert ahead[1] == pytest.approx(model.p_free)
    assert ahead[0] == pytest.approx(model.p_occ) or ahead[0] == 0.5
    assert ahead[2] == 0.5 and ahead[3] == 0.5  # no evidence of free space
    # Before the wall the lone +inf and the range_max run cut the discs they cross, as NaN does.
    nan = walls.copy()
    nan[90] = np.nan
    assert _value(model, maps[2], 3.0, 0.0) == _value(model, model.local_maps(nan[None]), 3.0, 0.0)
    # A full-circle scanner: a run across the last and first beams wraps around.
    ring = _model(full_circle=True)
    r = np.full(360, 5.0, dtype=np.float32)
    r[350:] = r[:10] = np.inf  # behind the robot (beam 0 points at -pi)
    assert _value(ring, ring.local_maps(r[None]), -5.5, 0.0) == pytest.approx(ring.p_free)
