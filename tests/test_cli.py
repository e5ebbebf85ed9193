from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest
from click.testing import CliRunner

from tests.conftest import DATA
from thrunmap_cli.main import main

if TYPE_CHECKING:
    from thrunmap.io.records import Record


@pytest.fixture()
def runner() -> CliRunner:
    return CliRunner()


def test_help_and_version(runner: CliRunner) -> None:
    result = runner.invoke(main, ["--help"])
    assert result.exit_code == 0 and "simulate" in result.output and "info" in result.output
    for command in ("simulate", "info", "worlds"):
        result = runner.invoke(main, [command, "--help"])
        assert result.exit_code == 0, result.output
        assert "Examples:" in result.output
    result = runner.invoke(main, ["--version"])
    assert result.exit_code == 0 and "0.1.0" in result.output


def test_simulate_then_info(runner: CliRunner, tmp_path: Path) -> None:
    log = tmp_path / "run.mcap"
    world = str(DATA / "two_rooms.yaml")
    result = runner.invoke(
        main,
        ["simulate", "-w", world, "-o", str(log), "--duration", "20", "--laser", "180", "--json"],
    )
    assert result.exit_code == 0, result.output
    sim = json.loads(result.output)
    assert sim["scans"] == 101 and log.exists() and not (tmp_path / "run.mcap.part").exists()
    result = runner.invoke(main, ["info", str(log), "--json"])
    assert result.exit_code == 0, result.output
    info = json.loads(result.output)
    assert info["topics"]["/sonar"]["count"] == 101
    assert info["topics"]["/scan"]["type"] == "sensor_msgs/msg/LaserScan"
    assert info["duration"] == pytest.approx(20.0)
    assert info["distance"] == pytest.approx(sim["distance"], rel=0.02)
    assert info["dead_reckoning"]["final_position"] == pytest.approx(sim["final_error"], abs=0.02)
    fractions = info["sonar"]
    assert sum(fractions[k] for k in ("correct", "short", "long", "no_echo")) == pytest.approx(1.0)
    assert 0.4 < fractions["correct"] < 0.9
    text = runner.invoke(main, ["info", str(log)])
    assert text.exit_code == 0 and "dead reckoning vs truth" in text.output


def test_simulate_a_turned_world(runner: CliRunner, tmp_path: Path) -> None:
    # --turn runs the same building turned about its origin: the log's world is the turned
    # one (its start turned), named for its frame, and a map of it is not scored against
    # the unturned log. (The drive itself differs: the route is planned on the turned grid.)
    import math

    from thrunmap.io.logs import LogReader
    from thrunmap.io.records import TopicNames
    from thrunmap.sim.world import world_from_text

    world = str(DATA / "two_rooms.yaml")
    logs = {}
    for turn in ("0", "30"):
        logs[turn] = tmp_path / f"run{turn}.mcap"
        args = ["simulate", "-w", world, "-o", str(logs[turn]), "--duration", "10", "--turn", turn]
        result = runner.invoke(main, args)
        assert result.exit_code == 0, result.output
    plain, turned = (
        world_from_text(LogReader(logs[t], TopicNames()).world_text() or "") for t in ("0", "30")
    )
    assert turned.name == f"{plain.name} turned 30 deg"
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    p, q = plain.start, turned.start
    assert (q.x, q.y) == pytest.approx((c * p.x - s * p.y, s * p.x + c * p.y))
    assert q.theta == pytest.approx(p.theta + math.radians(30))
    out = tmp_path / "map30"
    result = runner.invoke(
        main, ["build-grid", str(logs["30"]), "--poses", "truth", "-o", str(out)]
    )
    assert result.exit_code == 0, result.output
    result = runner.invoke(main, ["score-map", str(out), str(logs["0"])])
    assert result.exit_code == 1 and "another world" in result.output
    result = runner.invoke(
        main, ["simulate", "-w", world, "-o", str(tmp_path / "x.mcap"), "--turn", "400"]
    )
    assert result.exit_code == 2


def test_worlds_turned_by_a_quarter_are_the_same_floor(runner: CliRunner) -> None:
    args = ["worlds", "office:0", "--stats", "--json", "--resolution", "0.1"]
    plain = runner.invoke(main, args)
    turned = runner.invoke(main, [*args, "--turn", "90"])
    assert plain.exit_code == 0 and turned.exit_code == 0, plain.output + turned.output
    (a,), (b,) = json.loads(plain.output), json.loads(turned.output)
    assert b["name"] == "office:0 turned 90 deg"
    assert (b["rows"], b["cols"]) == (a["cols"], a["rows"])
    for key in ("free_cells", "all_free_cells", "cycles", "components"):
        assert b[key] == a[key], key


def test_same_seed_same_bytes(runner: CliRunner, tmp_path: Path) -> None:
    world = str(DATA / "two_rooms.yaml")
    for name in ("a", "b"):
        result = runner.invoke(
            main,
            [
                "simulate",
                "-q",
                "-w",
                world,
                "-o",
                str(tmp_path / f"{name}.mcap"),
                "--duration",
                "5",
                "--seed",
                "9",
            ],
        )
        assert result.exit_code == 0, result.output
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()


@pytest.mark.parametrize(
    ("args", "code", "message"),
    [
        (["info", "missing.mcap"], 1, "Error: Log 'missing.mcap' does not exist"),
        (["simulate", "-w", "atlantis", "-o", "x.mcap"], 1, "Error: Unknown world 'atlantis'"),
        (["simulate", "-o", "x.txt"], 2, "must end in .mcap"),
        (["simulate", "--no-sonar", "-o", "x.mcap"], 2, "--no-sonar needs --laser"),
        (["simulate", "-o", "x.mcap", "--duration", "-3"], 2, "Invalid value"),
        (["frobnicate"], 2, "No such command"),
        (["simulate", "-o", "nodir/x.mcap", "--duration", "1"], 1, "Cannot write log"),
    ],
)
def test_errors_are_one_line_with_exit_codes(
    runner: CliRunner,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    args: list[str],
    code: int,
    message: str,
) -> None:
    monkeypatch.chdir(tmp_path)
    result = runner.invoke(main, args)
    assert result.exit_code == code, result.output
    assert message in result.output
    assert "Traceback" not in result.output
    assert not list(tmp_path.glob("*.part")) and not (tmp_path / "x.mcap").exists()


def test_info_on_damaged_log(runner: CliRunner, tmp_path: Path, small_log: Path) -> None:
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(small_log.read_bytes()[:5000])
    result = runner.invoke(main, ["info", str(bad)])
    assert result.exit_code == 1
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("Error: Log") and "truncated" in lines[0]


def test_worlds_list_stats_and_render(runner: CliRunner, tmp_path: Path) -> None:
    result = runner.invoke(main, ["worlds", "--json"])
    assert result.exit_code == 0
    names = [row["name"] for row in json.loads(result.output)]
    assert {"map1", "map2", "map3", "loop", "campus", "door"} <= set(names)
    result = runner.invoke(
        main,
        [
            "worlds",
            str(DATA / "two_rooms.yaml"),
            "--stats",
            "--json",
            "--png",
            str(tmp_path / "w.png"),
        ],
    )
    assert result.exit_code == 0, result.output
    (row,) = json.loads(result.output)
    assert row["cycles"] == 1 and row["free_cells"] > 5000
    assert (tmp_path / "w.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _write(path: Path, records: Sequence[Record], **kwargs: Any) -> Path:
    from thrunmap.io.logs import LogWriter

    with LogWriter(path, **kwargs) as w:
        for r in records:
            w.write(r)
    return path


def test_info_on_logs_without_the_needed_topics_or_with_wrong_types(
    runner: CliRunner, tmp_path: Path
) -> None:
    import numpy as np

    from thrunmap.geometry import Pose
    from thrunmap.io.records import OdomRecord, PeopleRecord, ScanRecord, TopicNames

    people = _write(tmp_path / "people.mcap", [PeopleRecord(0.0, np.zeros((1, 2)))])
    result = runner.invoke(main, ["info", str(people)])
    assert result.exit_code == 1
    assert "has none of the topics thrunmap reads" in result.output
    assert "found: /people" in result.output and "--odom-topic" in result.output

    scan = ScanRecord(0.0, "sonar", np.ones(24, np.float32), 0.0, 0.26, 0.3, 6.5)
    wrong = _write(
        tmp_path / "wrong.mcap",
        [scan, OdomRecord(0.0, "truth", Pose(0, 0, 0))],
        topics=TopicNames(sonar="/odom"),
    )
    result = runner.invoke(main, ["info", str(wrong)])
    assert result.exit_code == 1
    assert "topic '/odom' has type 'sensor_msgs/msg/LaserScan'" in result.output
    assert "--odom-topic" in result.output


def test_info_reports_skipped_ranges(runner: CliRunner, tmp_path: Path) -> None:
    import numpy as np

    from thrunmap.io.records import ScanRecord

    ranges = np.ones(24, np.float32)
    ranges[:3] = [np.nan, -2.0, np.inf]
    log = _write(tmp_path / "nan.mcap", [ScanRecord(0.0, "sonar", ranges, 0.0, 0.26, 0.3, 6.5)])
    result = runner.invoke(main, ["info", str(log)])
    assert result.exit_code == 0, result.output
    assert (
        "ranges on /sonar: 1 no return (+Inf, kept), 1 invalid (NaN, skipped), 1 outside "
        "range_min..range_max (skipped)"
    ) in " ".join(result.output.split())
    data = json.loads(runner.invoke(main, ["info", str(log), "--json"]).output)
    assert data["invalid_ranges"] == {"/sonar": 1}
    assert data["no_return_ranges"] == {"/sonar": 1}
    assert data["out_of_range_ranges"] == {"/sonar": 1}


def test_unusual_logs_give_one_warning_line(runner: CliRunner, tmp_path: Path) -> None:
    """A log whose recorder clock stepped back reads (header stamps are the clock), and the CLI
    says so once, as one ``Warning:`` line, however many passes the command makes."""
    import numpy as np

    from tests.test_logs import laser_scan_cdr, odometry_cdr, raw_mcap

    odom = [
        ("/odom", "nav_msgs/msg/Odometry", log * 10**9, odometry_cdr(stamp))
        for log, stamp in [(5, 1), (6, 2), (3, 3), (4, 4), (2, 5)]
    ]
    scans = [
        ("/sonar", "sensor_msgs/msg/LaserScan", s * 10**9, laser_scan_cdr(s, np.ones(24)))
        for s in (1, 2, 3, 4, 5)
    ]
    log = raw_mcap(tmp_path / "clock.mcap", odom + scans)
    grid = ["build-grid", str(log), "-o", str(tmp_path / "map"), "--sensor", "laser"]
    for args in (["info", str(log)], [*grid, "--laser-topic", "/sonar"]):
        result = runner.invoke(main, args)
        assert result.exit_code == 0, result.output
        warned = [ln for ln in result.output.splitlines() if ln.startswith("Warning:")]
        assert len(warned) == 1 and "log times run backwards on '/odom'" in warned[0], warned
