from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner, Result

from thrunmap.io.logs import LogReader, LogWriter
from thrunmap.io.maps import read_map
from thrunmap.io.records import OdomRecord, ScanRecord
from thrunmap.io.tum import read_tum
from thrunmap_cli.main import main


def run(*args: object) -> Result:
    return CliRunner().invoke(main, [str(a) for a in args])


def test_localize_writes_trajectory_map_report_and_picture(tmp_path: Path, small_log: Path) -> None:
    out = tmp_path / "loc"
    result = run("localize", small_log, "--sensor", "laser", "--out", out, "--json")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output)
    for name in (
        "trajectory.tum",
        "dead_reckoning.tum",
        "map.yaml",
        "map.pgm",
        "map.npz",
        "map_score.json",
        "localize.json",
        "localize.png",
    ):
        assert (out / name).exists(), name
    report = json.loads((out / "localize.json").read_text())
    scans = [r for r in LogReader(small_log).records(include=("laser",))]
    assert report["scans"] == summary["scans"] == len(scans)
    track = read_tum(out / "trajectory.tum")
    assert len(track) == len(scans)
    loc, dr = report["localized"], report["dead_reckoning"]
    assert loc is not None and dr is not None
    assert loc["ate_rmse"] < dr["ate_rmse"]
    assert report["map_score"]["accuracy"] > 0.8
    assert report["dead_reckoning_map_score"] is not None
    assert summary["scans_per_second"] > 0
    assert read_map(out).metadata["poses"] == "localized"
    # The map placed by its trajectory's fit onto the truth: what score-map --align gives.
    aligned = json.loads(run("score-map", out, small_log, "--align", "--json").output)
    ours = report["aligned_map_score"]
    for key in ("accuracy", "cross_entropy", "false_free_beyond", "wall_recall"):
        assert ours[key] == pytest.approx(aligned[key]), key
    # (trajectory.tum holds the poses to a micrometre)
    assert ours["map_to_world"] == pytest.approx(aligned["map_to_world"], abs=1e-5)


def test_localize_output_is_deterministic(tmp_path: Path, small_log: Path) -> None:
    for name in ("a", "b"):
        result = run("localize", small_log, "--out", tmp_path / name, "--quiet")
        assert result.exit_code == 0, result.output
    for name in ("trajectory.tum", "localize.json", "map.npz", "localize.png"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name


def test_switching_sources_off_changes_the_estimate(tmp_path: Path, small_log: Path) -> None:
    outputs = {}
    for flags in ((), ("--no-map-matching",), ("--no-walls",), ("--no-map-matching", "--no-walls")):
        out = tmp_path / ("x" + "".join(f.replace("-", "") for f in flags))
        result = run("localize", small_log, "--out", out, "--quiet", *flags)
        assert result.exit_code == 0, result.output
        outputs[flags] = (out / "trajectory.tum").read_text()
    assert len(set(outputs.values())) == 4
    # With both sources off the trajectory is dead reckoning.
    off = read_tum(tmp_path / "xnomapmatchingnowalls" / "trajectory.tum")
    dead = read_tum(tmp_path / "xnomapmatchingnowalls" / "dead_reckoning.tum")
    for a, b in zip(off.poses, dead.poses, strict=True):
        assert (a.x, a.y, a.theta) == pytest.approx((b.x, b.y, b.theta), abs=1e-9)


def test_wall_reward_paper_is_the_papers_phi_with_its_own_gain(
    tmp_path: Path, small_log: Path
) -> None:
    reports = {}
    for flags in ((), ("--wall-reward", "paper"), ("--wall-reward", "paper", "--a4", "10")):
        out = tmp_path / ("w" + "".join(flags).replace("-", ""))
        result = run("localize", small_log, "--out", out, "--quiet", "--no-score", *flags)
        assert result.exit_code == 0, result.output
        report = json.loads((out / "localize.json").read_text())
        reports[flags] = (report["options"], (out / "trajectory.tum").read_text())
    default, paper, paper10 = reports.values()
    assert default[0]["wall_scale"] > 0 and default[0]["a4"] == 10.0
    assert paper[0]["wall_scale"] is None and paper[0]["a4"] == 3.0
    assert paper10[0]["wall_scale"] is None and paper10[0]["a4"] == 10.0
    assert len({default[1], paper[1], paper10[1]}) == 3
    result = run("localize", small_log, "--out", tmp_path / "bad", "--wall-reward", "cusp")
    assert result.exit_code == 2 and "wall-reward" in result.output
    # The laser's search has no such term: asking for one is wrong usage, and writes nothing.
    out = tmp_path / "laser"
    result = run("localize", small_log, "--sensor", "laser", "--wall-reward", "paper", "--out", out)
    assert result.exit_code == 2 and "--wall-reward" in result.output
    assert not out.exists()


def _copy_without_odometry(src: Path, dst: Path, *, drop_before: float | None = None) -> None:
    reader = LogReader(src)
    with LogWriter(dst, world_text=reader.world_text()) as w:
        for rec in reader.records(include=("sonar", "odom", "truth")):
            dropped = drop_before is None or rec.t < drop_before
            if isinstance(rec, OdomRecord) and rec.source == "odom" and dropped:
                continue
            w.write(rec)


def test_log_without_odometry_is_a_clear_error_unless_asked(
    tmp_path: Path, small_log: Path
) -> None:
    log = tmp_path / "no_odom.mcap"
    _copy_without_odometry(small_log, log)
    result = run("localize", log, "--out", tmp_path / "o")
    assert result.exit_code == 1
    assert "no odometry" in result.output and "--no-odometry" in result.output
    assert not (tmp_path / "o").exists()
    ok = run("localize", log, "--out", tmp_path / "o", "--no-odometry", "--json")
    assert ok.exit_code == 0, ok.output
    report = json.loads(ok.output)
    assert report["odometry"] is False and report["dead_reckoning"] is None
    assert not (tmp_path / "o" / "dead_reckoning.tum").exists()


def test_scans_before_the_first_odometry_are_left_out_and_counted(
    tmp_path: Path, small_log: Path
) -> None:
    log = tmp_path / "late_odom.mcap"
    _copy_without_odometry(small_log, log, drop_before=5.0)
    result = run("localize", log, "--out", tmp_path / "o", "--json")
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    scans = sum(1 for r in LogReader(log).records(include=("sonar",)) if isinstance(r, ScanRecord))
    assert report["scans_without_odometry"] > 0
    assert report["scans"] + report["scans_without_odometry"] == scans


@pytest.mark.parametrize(
    ("args", "code", "message"),
    [
        (["--sensor", "laser", "--model", "x.npz"], 2, "--model applies to the sonar network"),
        (["--a1", "-1"], 2, "--a1"),
        (["--iterations", "0"], 2, "--iterations"),
    ],
)
def test_localize_bad_usage(
    tmp_path: Path, small_log: Path, args: list[str], code: int, message: str
) -> None:
    result = run("localize", small_log, "--out", tmp_path / "o", *args)
    assert result.exit_code == code, result.output
    assert message in result.output


def test_localize_refuses_to_overwrite(tmp_path: Path, small_log: Path) -> None:
    out = tmp_path / "o"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    result = run("localize", small_log, "--out", out)
    assert result.exit_code == 1 and "--force" in result.output
    assert (out / "keep.txt").read_text() == "mine"
