from __future__ import annotations

import gzip
import json
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner, Result

from thrunmap.evaluation.relations import relation_errors
from thrunmap.geometry import Pose, wrap_angle
from thrunmap.io.carmen import CarmenError, read_carmen
from thrunmap.io.logs import LogReader
from thrunmap.io.records import OdomRecord, ScanRecord
from thrunmap.io.relations import Relation, read_relations
from thrunmap.io.tum import read_tum, write_tum
from thrunmap.trajectory import Trajectory
from thrunmap_cli.main import main


def run(*args: object) -> Result:
    return CliRunner().invoke(main, [str(a) for a in args])


def flaser(t: float, ranges: list[float], pose: tuple[float, float, float]) -> str:
    x, y, th = pose
    values = " ".join(f"{r:g}" for r in ranges)
    return f"FLASER {len(ranges)} {values} {x} {y} {th} {x} {y} {th} {t} host {t}"


def odom(t: float, x: float, y: float, th: float) -> str:
    return f"ODOM {x} {y} {th} 0.5 0.1 0 {t} host {t}"


def robotlaser(t: float, n: int) -> str:
    ranges = " ".join(["2.0"] * n)
    return (
        f"ROBOTLASER1 0 -1.5708 3.14159 {math.pi / (n - 1)} 30.0 0.01 0 {n} {ranges} 0 "
        f"0.1 0.2 0.3 1.0 2.0 0.5 0 0 0 0 0 {t} host {t}"
    )


def write_log(path: Path, lines: list[str]) -> Path:
    text = "\n".join(lines) + "\n"
    if path.suffix == ".gz":
        with gzip.open(path, "wt") as f:
            f.write(text)
    else:
        path.write_text(text)
    return path


LINES = [
    "# a comment",
    "PARAM robot_frontlaser_offset 0.0 nohost 0",
    odom(0.0, 0.0, 0.0, 0.0),
    flaser(0.5, [1.0] * 180, (0.0, 0.0, 0.0)),
    odom(1.0, 0.5, 0.0, 0.1),
    "ODOM 1 2 three 0 0 0 1.2 host 1.2",  # malformed
    odom(0.9, 9.0, 9.0, 0.0),  # out of order
    flaser(1.5, [2.0] * 180, (0.5, 0.0, 0.1)),
    "FLASER 180 1 2 3",  # truncated
    robotlaser(2.0, 361),
    "NEFF 12.5",
    odom(2.5, 1.0, 0.1, 0.2),
]


@pytest.mark.parametrize("name", ["log.clf", "log.clf.gz"])
def test_read_carmen_parses_lasers_odometry_and_counts_bad_lines(tmp_path: Path, name: str) -> None:
    log = read_carmen(write_log(tmp_path / name, LINES))
    assert [s.t for s in log.scans] == [0.5, 1.5, 2.0]
    first = log.scans[0]
    assert len(first.ranges) == 180
    assert first.angle_min == pytest.approx(-math.pi / 2)
    assert first.angle_increment == pytest.approx(math.pi / 180)
    assert first.max_range == pytest.approx(81.83)
    rl = log.scans[2]
    assert len(rl.ranges) == 361 and rl.max_range == 30.0
    assert (rl.pose.x, rl.pose.y, rl.pose.theta) == pytest.approx((1.0, 2.0, 0.5))
    assert [o.t for o in log.odometry] == [0.0, 1.0, 2.5]
    assert log.malformed == {"ODOM": 1, "FLASER": 1, "ODOM out of order": 1}
    assert log.skipped == {"PARAM": 1, "NEFF": 1}


def test_read_carmen_refuses_empty_logs_and_logs_without_lasers(tmp_path: Path) -> None:
    with pytest.raises(CarmenError, match="empty"):
        read_carmen(write_log(tmp_path / "empty.clf", []))
    (tmp_path / "empty.clf").write_text("")
    with pytest.raises(CarmenError, match="empty"):
        read_carmen(tmp_path / "empty.clf")
    with pytest.raises(CarmenError, match="no laser lines"):
        read_carmen(write_log(tmp_path / "odom.clf", [odom(0.0, 0, 0, 0), odom(1.0, 1, 0, 0)]))
    with pytest.raises(CarmenError, match="does not exist"):
        read_carmen(tmp_path / "missing.clf")


def test_import_carmen_writes_an_mcap_log_every_stage_reads(tmp_path: Path) -> None:
    src = write_log(tmp_path / "log.clf", LINES)
    out = tmp_path / "log.mcap"
    result = run("import", "carmen", src, "--out", out, "--truth-from-scans", "--json")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output)
    assert summary["scans"] == 3 and summary["odometry"] == 3
    assert summary["malformed"] == {"FLASER": 1, "ODOM": 1, "ODOM out of order": 1}
    records = list(LogReader(out).records(include=("laser", "odom", "truth")))
    scans = [r for r in records if isinstance(r, ScanRecord)]
    odo = [r for r in records if isinstance(r, OdomRecord) and r.source == "odom"]
    truth = [r for r in records if isinstance(r, OdomRecord) and r.source == "truth"]
    assert [s.t for s in scans] == [0.5, 1.5, 2.0] and len(odo) == 3 and len(truth) == 3
    assert scans[0].ranges.shape == (180,) and scans[0].range_max == pytest.approx(81.83)
    assert LogReader(out).has("/tf")
    again = run("import", "carmen", src, "--out", out)
    assert again.exit_code == 1 and "--force" in again.output


def test_bad_readings_keep_their_line_and_are_counted(tmp_path: Path) -> None:
    """nan, inf and -inf readings (and a negative one) used to make the whole line malformed;
    now the line is kept: inf as no return within range, the others as invalid, each counted,
    and the import reports them and writes them as REP 117 has it."""
    ranges = [2.0] * 180
    ranges[3], ranges[4], ranges[5], ranges[6] = math.nan, math.inf, math.inf, -math.inf
    ranges[7], ranges[8] = -1.0, 90.0  # negative; beyond the 81.83 m maximum range
    lines = [odom(0.0, 0, 0, 0), flaser(0.5, ranges, (0, 0, 0)), odom(1.0, 0.1, 0, 0)]
    src = write_log(tmp_path / "bad.clf", lines)
    log = read_carmen(src)
    assert len(log.scans) == 1 and not log.malformed
    assert log.readings == {"invalid": 2, "no return": 2, "too close": 1}
    r = log.scans[0].ranges
    assert np.isnan(r[[3, 6, 7]]).all() and np.isposinf(r[[4, 5]]).all()
    assert r[8] == np.float32(81.83) and (r[9:] == 2.0).all()
    out = tmp_path / "bad.mcap"
    result = run("import", "carmen", src, "--out", out, "--json")
    assert result.exit_code == 0, result.output
    assert json.loads(result.output)["readings"] == {"invalid": 2, "no return": 2, "too close": 1}
    reader = LogReader(out)
    (scan,) = [s for s in reader.records(include=("laser",)) if isinstance(s, ScanRecord)]
    np.testing.assert_array_equal(scan.ranges, r)
    assert reader.no_return_ranges == {"/scan": 2} and reader.invalid_ranges == {"/scan": 3}


def _square_path(n: int = 200) -> list[Pose]:
    poses = []
    x = y = th = 0.0
    for k in range(n):
        poses.append(Pose(x, y, th))
        x += 0.2 * math.cos(th)
        y += 0.2 * math.sin(th)
        if k % 25 == 24:
            th += math.pi / 2
    return poses


def test_drift_is_seeded_and_scales_with_the_factor(tmp_path: Path) -> None:
    from thrunmap.pipeline.importers import drifted

    poses = _square_path()
    same = drifted(poses, 0.0, 1)
    for a, b in zip(same, poses, strict=True):
        assert (a.x, a.y) == pytest.approx((b.x, b.y), abs=1e-9)
        assert float(wrap_angle(a.theta - b.theta)) == pytest.approx(0.0, abs=1e-9)

    def final_error(factor: float, seed: int) -> float:
        end = drifted(poses, factor, seed)[-1]
        return math.hypot(end.x - poses[-1].x, end.y - poses[-1].y)

    assert final_error(1.0, 3) == final_error(1.0, 3)
    assert final_error(1.0, 3) != final_error(1.0, 4)
    assert np.mean([final_error(4.0, s) for s in range(5)]) > np.mean(
        [final_error(1.0, s) for s in range(5)]
    )


def test_relation_metric_is_zero_for_the_reference_and_measures_an_error(
    tmp_path: Path,
) -> None:
    poses = _square_path()
    times = [10.0 + 0.5 * k for k in range(len(poses))]
    track = Trajectory.of(times, poses)
    pairs = [(i, i + 7) for i in range(0, len(poses) - 7, 3)]
    lines = []
    for i, j in pairs:
        d = poses[j].relative_to(poses[i])
        # Relation times on another clock (offset 1000 s), on the poses.
        lines.append(f"{times[i] + 1000.0} {times[j] + 1000.0} {d.x} {d.y} 0 0 0 {d.theta}")
    lines.append("5000 5001 0 0 0 0 0 0")  # outside the trajectory: not scored
    path = tmp_path / "rel.relations"
    path.write_text("\n".join(lines) + "\n")
    relations = read_relations(path)
    exact = relation_errors(track, relations, time_offset=-1000.0)
    assert exact.scored == len(pairs) and exact.relations == len(pairs) + 1
    assert exact.translation_mean == pytest.approx(0.0, abs=1e-9)
    assert exact.rotation_mean_deg == pytest.approx(0.0, abs=1e-9)
    # Every pose turned by 1 degree more than the last: each relation over 7 steps is off.
    bent = Trajectory.of(
        times, [Pose(p.x, p.y, p.theta + math.radians(k)) for k, p in enumerate(poses)]
    )
    off = relation_errors(bent, relations, time_offset=-1000.0)
    assert off.rotation_mean_deg == pytest.approx(7.0, abs=1e-6)
    assert relation_errors(track, relations, time_offset=0.0).scored == 0
    # The command line gives the same figures.
    tum = tmp_path / "t.tum"
    write_tum(tum, bent)
    result = run("score-relations", tum, path, "--time-offset", "-1000", "--json")
    assert result.exit_code == 0, result.output
    assert json.loads(result.output)["rotation_mean_deg"] == pytest.approx(7.0, abs=1e-5)
    assert len(read_tum(tum)) == len(poses)


# -- relations on an interpolated trajectory --------------------------------------------------


def _motion(t: float) -> Pose:
    """A known motion: constant velocity in x and y, constant turn rate across the +/-pi wrap."""
    return Pose(1.0 + 0.4 * t, -2.0 + 0.25 * t, float(wrap_angle(2.8 + 0.35 * t)))


def _relations_of(
    motion: Callable[[float], Pose], pairs: list[tuple[float, float]]
) -> list[Relation]:
    return [Relation(a, b, motion(b).relative_to(motion(a))) for a, b in pairs]


def test_relations_interpolate_a_known_motion_exactly() -> None:
    # Poses every 2 s; relation times between them, from the analytic motion.
    times = [2.0 * k for k in range(11)]
    track = Trajectory.of(times, [_motion(t) for t in times])
    assert any(p.theta < 0 for p in track.poses) and track.poses[0].theta > 0  # wraps
    pairs = [(0.3, 1.7), (1.1, 6.9), (3.5, 4.5), (2.0, 13.3), (7.9, 19.99), (0.0, 20.0)]
    score = relation_errors(track, _relations_of(_motion, pairs), max_gap=1.0)
    assert (score.scored, score.skipped_outside, score.skipped_gap) == (len(pairs), 0, 0)
    assert score.translation_max == pytest.approx(0.0, abs=1e-9)
    assert score.rotation_mean_deg == pytest.approx(0.0, abs=1e-9)
    # The nearest pose instead of the interpolated one would be off by decimetres.
    nearest = [
        Relation(a, b, _motion(round(b / 2) * 2).relative_to(_motion(round(a / 2) * 2)))
        for a, b in pairs
    ]
    worst = relation_errors(track, nearest, max_gap=1.0).translation_max
    assert worst is not None and worst > 0.1


def test_relation_heading_interpolates_along_the_short_arc_across_the_wrap() -> None:
    # From just below +pi to just above -pi: a 0.2 rad left turn, not 6.08 rad to the right.
    track = Trajectory.of([0.0, 1.0], [Pose(0, 0, math.pi - 0.1), Pose(1, 0, -math.pi + 0.1)])
    mid = Pose(0.5, 0, math.pi).relative_to(track.poses[0])
    assert float(wrap_angle(mid.theta)) == pytest.approx(0.1)
    rel = [Relation(0.0, 0.5, mid)]
    score = relation_errors(track, rel)
    assert score.scored == 1
    assert score.rotation_mean_deg == pytest.approx(0.0, abs=1e-9)
    assert score.translation_mean == pytest.approx(0.0, abs=1e-9)


def _holey_track() -> Trajectory:
    """Poses at 0, 1, 5 and 6 s: a 4 s hole in the middle."""
    times = [0.0, 1.0, 5.0, 6.0]
    return Trajectory.of(times, [_motion(t) for t in times])


# (t1, t2, expected class at max_gap 0.5): scored, gap (inside, too far) or outside
HOLE_CASES = [
    (0.2, 0.8, "scored"),
    (1.0, 5.0, "scored"),  # on poses: gap 0 however far apart
    (1.4, 4.5, "scored"),  # 0.4 s and exactly 0.5 s from a pose
    (0.5, 3.0, "gap"),  # 3.0 is 2 s from the nearer pose
    (2.0, 5.5, "gap"),
    (-0.5, 0.5, "outside"),
    (5.5, 6.01, "outside"),
    (3.0, 7.0, "outside"),  # outside wins over gap
    (0.0, 6.0, "scored"),  # the span's ends are inside
]


def test_relations_beyond_max_gap_or_outside_are_skipped_and_counted() -> None:
    track = _holey_track()
    relations = _relations_of(_motion, [(a, b) for a, b, _ in HOLE_CASES])
    score = relation_errors(track, relations)
    kinds = [k for _, _, k in HOLE_CASES]
    assert score.relations == len(HOLE_CASES)
    assert score.scored == kinds.count("scored")
    assert score.skipped_gap == kinds.count("gap")
    assert score.skipped_outside == kinds.count("outside")
    assert score.translation_max == pytest.approx(0.0, abs=1e-9)
    d = score.as_dict()
    assert (d["skipped_gap"], d["skipped_outside"]) == (2, 3)
    # A larger gap scores the relations in the hole (exactly: the motion is linear in time).
    wide = relation_errors(track, relations, max_gap=2.0)
    assert (wide.scored, wide.skipped_gap, wide.skipped_outside) == (6, 0, 3)
    assert wide.rotation_mean_deg == pytest.approx(0.0, abs=1e-9)
    # The time offset moves the relations onto the trajectory's clock.
    shifted = [Relation(r.t1 - 100, r.t2 - 100, r.delta) for r in relations]
    assert relation_errors(track, shifted).skipped_outside == len(relations)
    back = relation_errors(track, shifted, time_offset=100.0)
    assert (back.scored, back.skipped_gap, back.skipped_outside) == (4, 2, 3)
    with pytest.raises(ValueError, match="max_gap"):
        relation_errors(track, relations, max_gap=-1.0)


def _kept_one_in_two() -> tuple[Trajectory, list[Relation], int]:
    """A log that kept one scan of each burst the relations were stamped at.

    The raw scans come in pairs stamped 5 ms apart (the second 0.3 m further on); the
    trajectory holds the first of each pair. Relations join the two scans of a burst (at its
    stamps, with the true motion between them), and kept scans with each other; one relation
    joins a kept scan to a burst's second stamp. Returns the trajectory, the relations and how
    many of them have a time that shares its nearer pose with another time.
    """
    kept = [2.0 * k for k in range(8)]
    track = Trajectory.of(kept, [_motion(t) for t in kept])
    burst = [Relation(t, t + 0.005, _motion(t + 0.75).relative_to(_motion(t))) for t in kept[1:5]]
    plain = _relations_of(_motion, [(0.0, 2.0), (2.0, 14.0), (0.0, 14.0), (6.0, 14.0)])
    # The second stamp of the burst at 8 s, on another kept scan's relation.
    across = [Relation(0.0, 8.005, _motion(8.75).relative_to(_motion(0.0)))]
    # 2.0 and 6.0 are burst stamps too: their plain relations share those poses.
    return track, burst + plain + across, len(burst) + 3 + len(across)


def test_relations_at_a_pose_shared_by_two_times_are_counted_and_skipped_on_request() -> None:
    track, relations, shared = _kept_one_in_two()
    every = relation_errors(track, relations, max_gap=0.02)
    assert (every.scored, every.shared, every.skipped_shared) == (len(relations), shared, 0)
    # The burst relations are scored at their full length: their times land on one pose.
    assert every.translation_max is not None and every.translation_max > 0.3
    distinct = relation_errors(track, relations, max_gap=0.02, distinct_poses=True)
    assert (distinct.scored, distinct.skipped_shared) == (len(relations) - shared, shared)
    assert distinct.relations == distinct.scored + distinct.skipped_shared
    assert distinct.translation_max == pytest.approx(0.0, abs=1e-9)
    # One time quoted by two relations is one time, not two: nothing is shared.
    again = _relations_of(_motion, [(0.0, 4.0), (0.0, 10.0), (4.0, 10.0)])
    assert relation_errors(track, again, max_gap=0.02, distinct_poses=True).shared == 0


def test_score_relations_cli_distinct_poses(tmp_path: Path) -> None:
    track, relations, shared = _kept_one_in_two()
    tum, rel = tmp_path / "t.tum", tmp_path / "r.relations"
    write_tum(tum, track)
    rel.write_text(
        "".join(
            f"{r.t1!r} {r.t2!r} {r.delta.x!r} {r.delta.y!r} 0 0 0 {r.delta.theta!r}\n"
            for r in relations
        )
    )
    args = ("score-relations", tum, rel, "--max-gap", "0.02")
    text = run(*args)
    assert text.exit_code == 0, text.output
    assert f"{shared} of them have a time sharing its nearer pose" in text.output
    data = json.loads(run(*args, "--distinct-poses", "--json").output)
    assert (data["skipped_shared"], data["scored"]) == (shared, len(relations) - shared)
    assert data["translation_max"] == pytest.approx(0.0, abs=1e-6)
    text = run(*args, "--distinct-poses")
    assert f"{shared} at shared poses" in text.output


def _write_hole_inputs(tmp_path: Path) -> tuple[Path, Path]:
    tum = tmp_path / "t.tum"
    write_tum(tum, _holey_track())
    rel = tmp_path / "r.relations"
    rel.write_text(
        "".join(
            f"{a} {b} {d.x!r} {d.y!r} 0 0 0 {d.theta!r}\n"
            for a, b, d in (
                (r.t1, r.t2, r.delta)
                for r in _relations_of(_motion, [(a, b) for a, b, _ in HOLE_CASES])
            )
        )
    )
    return tum, rel


def test_score_relations_cli_reports_the_counts(tmp_path: Path) -> None:
    tum, rel = _write_hole_inputs(tmp_path)
    result = run("score-relations", tum, rel, "--json")
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert (data["relations"], data["scored"]) == (9, 4)
    assert (data["skipped_outside"], data["skipped_gap"]) == (3, 2)
    assert data["translation_max"] == pytest.approx(0.0, abs=1e-5)
    wide = json.loads(run("score-relations", tum, rel, "--json", "--max-gap", "2").output)
    assert (wide["scored"], wide["skipped_gap"]) == (6, 0)
    text = run("score-relations", tum, rel)
    assert text.exit_code == 0, text.output
    assert "4 of 9 relations scored (3 outside the trajectory, 2 beyond --max-gap)" in text.output
    assert "translation 0.000 +/- 0.000 m" in text.output
    assert "--max-gap SECONDS" in run("score-relations", "--help").output
    assert "--tolerance" not in run("score-relations", "--help").output


@pytest.mark.parametrize("extra", [[], ["--json"]], ids=["text", "json"])
@pytest.mark.parametrize(
    "why", [["--time-offset", "1000"], ["--max-gap", "0"]], ids=["offset", "gap"]
)
def test_score_relations_cli_fails_when_none_is_scored(
    tmp_path: Path, why: list[str], extra: list[str]
) -> None:
    tum, rel = _write_hole_inputs(tmp_path)
    # Keep only relations that have a time between poses (none lies on poses at both ends).
    rel.write_text("0.2 0.8 0 0 0 0 0 0\n1.4 4.5 0 0 0 0 0 0\n")
    result = run("score-relations", tum, rel, *why, *extra)
    assert result.exit_code == 1, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error: none of the 2 relations"), lines
    assert "--time-offset" in lines[0] and "--max-gap" in lines[0]


def test_relations_file_errors(tmp_path: Path) -> None:
    bad = tmp_path / "bad.relations"
    bad.write_text("1 2 3\n")
    result = run("score-relations", bad, bad)
    assert result.exit_code == 1
    from thrunmap.errors import ThrunmapError

    with pytest.raises(ThrunmapError, match="line 1"):
        read_relations(bad)
    assert isinstance(Relation(0, 1, Pose(0, 0, 0)).delta, Pose)
