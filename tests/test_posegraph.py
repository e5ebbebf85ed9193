"""Scan matching (thrunmap.mapping.scanmatch) and the pose graph (thrunmap.mapping.posegraph).

Synthetic worlds of line segments: ICP and the correlative search in a room and a corridor;
the pose graph on two laps of a loop corridor, scans ray cast from the true path and the
tracked path corrupted with heading drift and a scale error. Then ``thrunmap localize
--smooth`` end to end, on a small simulated log (fast) and on sample_logs/ (slow).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner, Result

import thrunmap.mapping.posegraph as posegraph
from thrunmap.geometry import Pose
from thrunmap.io.maps import read_map
from thrunmap.io.tum import read_tum
from thrunmap.mapping.posegraph import SmoothOptions, SmoothResult, smooth
from thrunmap.mapping.scanmatch import (
    CloudTarget,
    correlative_search,
    icp,
    scan_normals,
    scan_points,
    transform,
)
from thrunmap_cli.main import main

SAMPLES = Path(__file__).resolve().parent.parent / "sample_logs"

Segment = tuple[float, float, float, float]


def rect(x0: float, y0: float, x1: float, y1: float) -> list[Segment]:
    return [(x0, y0, x1, y0), (x1, y0, x1, y1), (x1, y1, x0, y1), (x0, y1, x0, y0)]


def box(cx: float, cy: float, w: float, h: float) -> list[Segment]:
    return rect(cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2)


def wall_points(segments: list[Segment], step: float) -> np.ndarray:
    """Points every ``step`` metres along each segment."""
    out = []
    for x0, y0, x1, y1 in segments:
        n = max(2, int(math.hypot(x1 - x0, y1 - y0) / step) + 1)
        t = np.linspace(0.0, 1.0, n)
        out.append(np.column_stack([x0 + t * (x1 - x0), y0 + t * (y1 - y0)]))
    return np.concatenate(out)


def angle_error_deg(a: float, b: float) -> float:
    return abs(math.degrees(math.remainder(a - b, math.tau)))


# --- ICP and the correlative search ------------------------------------------------------

# A 6 x 4 m room with a box inside. The sizes are deliberately not multiples of the
# correlative search's 5 cm cells: with walls exactly on cell boundaries, floor() splits
# their points between two cells and the search may land one cell off (still within the
# one-step tolerance below, but it hides what is measured).
ROOM = rect(0.0, 0.0, 6.02, 4.02) + rect(3.52, 1.02, 4.32, 1.62)
ROOM_TRUE = Pose(2.0, 2.0, 0.3)


@pytest.fixture(scope="module")
def room() -> tuple[CloudTarget, np.ndarray]:
    target = CloudTarget(wall_points(ROOM, 0.01))
    # The source sampled differently from the target, seen from the true pose.
    source = transform(wall_points(ROOM, 0.013), ROOM_TRUE.inverse())
    return target, source


def test_icp_recovers_room_pose_from_perturbed_start(room: tuple[CloudTarget, np.ndarray]) -> None:
    target, source = room
    start = Pose(ROOM_TRUE.x + 0.08, ROOM_TRUE.y - 0.06, ROOM_TRUE.theta + math.radians(3.0))
    m = icp(target, source, start)
    # Measured: 0.007 mm, 0.0004 deg.
    assert math.hypot(m.pose.x - ROOM_TRUE.x, m.pose.y - ROOM_TRUE.y) < 0.005
    assert angle_error_deg(m.pose.theta, ROOM_TRUE.theta) < 0.1
    assert m.inliers > 0.99
    assert m.rms < 0.002
    # The room constrains both translation directions.
    evals = np.linalg.eigvalsh(m.information[:2, :2])
    assert evals[0] > 0.1 * evals[1]


CORRIDOR_TRUE = Pose(1.0, 0.9, 0.05)


def corridor(seed: int) -> tuple[CloudTarget, np.ndarray]:
    """Two parallel walls 2 m apart, 40 m long; the source sees 8 m of them. 3 mm noise."""
    rng = np.random.default_rng(seed)
    walls = wall_points([(-20.0, 0.0, 20.0, 0.0), (-20.0, 2.0, 20.0, 2.0)], 0.01)
    walls[:, 1] += rng.normal(0.0, 0.003, len(walls))
    seen = wall_points([(-3.0, 0.0, 5.0, 0.0), (-3.0, 2.0, 5.0, 2.0)], 0.017)
    seen[:, 1] += rng.normal(0.0, 0.003, len(seen))
    return CloudTarget(walls), transform(seen, CORRIDOR_TRUE.inverse())


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_icp_in_corridor_leaves_along_corridor_to_prior(seed: int) -> None:
    target, source = corridor(seed)
    t = CORRIDOR_TRUE
    # The prior is 30 cm off along the corridor, 8 cm across it and 2 deg in heading; weak.
    prior = Pose(t.x + 0.3, t.y + 0.08, t.theta + math.radians(2.0))
    weak = np.eye(3)
    m = icp(target, source, prior, prior=prior, prior_information=weak)
    # Measured over seeds 0-3: along <= 0.16 mm, lateral <= 0.23 mm, heading <= 0.008 deg.
    assert abs(m.pose.x - prior.x) < 0.001
    assert abs(m.pose.y - t.y) < 0.002
    assert angle_error_deg(m.pose.theta, t.theta) < 0.05
    # The corridor leaves its length undetermined: that direction's information is tiny.
    evals = np.linalg.eigvalsh(m.information[:2, :2])
    assert evals[0] < 0.01 * evals[1]


def test_icp_in_corridor_without_degeneracy_handling_creeps() -> None:
    """With degenerate=0 and no prior, noise in the normals moves the pose along the corridor."""
    target, source = corridor(0)
    t = CORRIDOR_TRUE
    start = Pose(t.x + 0.3, t.y + 0.08, t.theta + math.radians(2.0))
    handled = icp(target, source, start, prior=start, prior_information=np.eye(3))
    free = icp(target, source, start, degenerate=0.0)
    # Measured (seed 0): handled 0.16 mm from the prior, free 4.2 mm.
    assert abs(handled.pose.x - start.x) < 0.001
    assert abs(free.pose.x - start.x) > 2 * abs(handled.pose.x - start.x)
    assert abs(free.pose.x - start.x) > 0.002
    # The lateral offset and heading are corrected either way.
    assert abs(free.pose.y - t.y) < 0.002


def _views_towards(points: np.ndarray, origin: tuple[float, float]) -> np.ndarray:
    v = np.asarray(origin, dtype=np.float64) - points
    out: np.ndarray = v / np.hypot(v[:, 0], v[:, 1])[:, None]
    return out


def test_icp_does_not_pull_a_wall_onto_its_far_face() -> None:
    """A 15 cm wall whose far face the map holds (seen from the next room): the scan of its
    near face matches nothing there, and the pose stays where the other walls put it."""
    inside = wall_points([(-3, -3, -3, 2), (3, -3, 3, 2), (-3, -3, 3, -3)], 0.01)
    far = wall_points([(-3, 2.15, 3, 2.15)], 0.01)
    points = np.concatenate([inside, far])
    views = np.concatenate([_views_towards(inside, (0, 0)), _views_towards(far, (0, 4))])
    true = Pose(0.2, -0.4, 0.1)
    near = wall_points([(-3, 2, 3, 2)], 0.013)
    seen = np.concatenate(
        [wall_points([(-3, -3, -3, 2), (3, -3, 3, 2), (-3, -3, 3, -3)], 0.013), near]
    )
    source = transform(seen, true.inverse())
    info = np.diag([0.05**-2, 0.05**-2, 0.02**-2])
    sided = icp(CloudTarget(points, views=views), source, true, prior=true, prior_information=info)
    plain = icp(CloudTarget(points), source, true, prior=true, prior_information=info)
    # Measured: 0.4 um with the sides, 6.0 cm without (pulled towards the far face).
    assert math.hypot(sided.pose.x - true.x, sided.pose.y - true.y) < 0.002
    assert plain.pose.y - true.y > 0.03
    # The near face's points are left unmatched: the other three walls' are all matched.
    assert sided.inliers == pytest.approx(1 - len(near) / len(seen), abs=0.01)


def test_a_surface_seen_at_a_grazing_angle_faces_either_way() -> None:
    """A wall first seen along its length may be matched from either side later."""
    wall = wall_points([(0.0, 0.0, 4.0, 0.0)], 0.01)
    # Seen from far along the wall, 1 degree off its line.
    target = CloudTarget(wall, views=_views_towards(wall, (60.0, 1.0)))
    assert not target.sided.any()
    seen_from_below = CloudTarget(wall, views=_views_towards(wall, (2.0, -2.0)))
    assert seen_from_below.sided.all()
    assert (seen_from_below.normals[:, 1] < 0).all()


def test_scan_normals_are_those_of_the_walls_and_unknown_at_a_corner() -> None:
    # A scan's end points along two walls meeting at (2, 1), in beam order.
    along = np.column_stack([np.linspace(0.0, 2.0, 41), np.full(41, 1.0)])
    down = np.column_stack([np.full(20, 2.0), np.linspace(0.95, 0.0, 20)])
    normals = scan_normals(np.concatenate([along, down]))
    known = ~np.isnan(normals[:, 0])
    # The first wall's normals are vertical, the second's horizontal.
    assert np.allclose(np.abs(normals[2:38, 1]), 1.0)
    assert np.allclose(np.abs(normals[44:58, 0]), 1.0)
    # The window centred on the corner gives none, nor do the scan's two ends; the windows
    # with one point round the corner lean less than 15 degrees.
    assert not known[40]
    assert not known[[0, 1, -2, -1]].any()
    assert abs(normals[39, 1]) > math.cos(math.radians(15.0))
    assert abs(normals[41, 0]) > math.cos(math.radians(15.0))


def test_icp_does_not_match_a_point_to_a_surface_across_its_own() -> None:
    """A wall's end near the wall round a corner: without the normals' check, its points are
    matched to that wall and pull the pose along the first wall."""
    corner = wall_points([(0.3, -1.0, 0.3, 1.0)], 0.01)
    target = CloudTarget(corner)
    # The source sees only a wall along x, ending 5 cm before the other wall.
    source = wall_points([(-1.0, 0.0, 0.25, 0.0)], 0.01)
    start = Pose(0.0, 0.0, 0.0)
    plain = icp(target, source, start, prior=start, prior_information=np.eye(3))
    checked = icp(
        target,
        source,
        start,
        prior=start,
        prior_information=np.eye(3),
        source_normals=scan_normals(source),
    )
    # Measured: the plain match lays the wall onto the other one (0.3 m along x, turned 90
    # degrees); with the check nothing is matched, and the pose stays.
    assert abs(plain.pose.x) > 0.05
    assert checked.inliers < 0.05
    assert abs(checked.pose.x) < 1e-6


@pytest.mark.parametrize(
    ("dx", "dy", "dth"), [(0.42, -0.43, 8.0), (-0.6, 0.0, -8.0), (-0.37, -0.47, -8.0)]
)
def test_correlative_search_finds_large_offset_in_room(
    room: tuple[CloudTarget, np.ndarray], dx: float, dy: float, dth: float
) -> None:
    target, source = room
    t = ROOM_TRUE
    start = Pose(t.x + dx, t.y + dy, t.theta + math.radians(dth))
    step, angle_step = 0.05, math.radians(1.0)
    pose, score, runner_up = correlative_search(
        target,
        source,
        start,
        window=0.8,
        angle_window=math.radians(10.0),
        resolution=step,
        angle_step=angle_step,
    )
    # Measured: within 0.03 m (the grid's nearest point) and 0 deg.
    assert abs(pose.x - t.x) <= step + 1e-9
    assert abs(pose.y - t.y) <= step + 1e-9
    assert abs(math.remainder(pose.theta - t.theta, math.tau)) <= angle_step + 1e-9
    assert score > 0.9
    assert runner_up < 0.8 * score


# --- The pose graph on a simulated loop ---------------------------------------------------

# A 20 x 10 m loop corridor (2 m wide around a 16 x 6 m block) with boxes against the walls
# at irregular places, so that places along it can be told apart.
LOOP = rect(0.0, 0.0, 20.0, 10.0) + rect(2.0, 2.0, 18.0, 8.0)
for _b in [
    (3.7, 0.2, 0.4, 0.4),
    (8.1, 0.15, 0.6, 0.3),
    (13.4, 0.2, 0.3, 0.4),
    (16.9, 2.2, 0.5, 0.4),
    (19.8, 3.1, 0.4, 0.5),
    (19.75, 6.6, 0.5, 0.8),
    (15.2, 9.8, 0.7, 0.4),
    (11.3, 7.85, 0.4, 0.3),
    (6.4, 9.8, 0.4, 0.4),
    (0.2, 7.3, 0.4, 0.6),
    (0.15, 4.1, 0.3, 0.3),
    (2.2, 5.2, 0.4, 0.5),
    (10.6, 2.2, 0.5, 0.4),
    (5.3, 1.8, 0.3, 0.4),
]:
    LOOP += box(*_b)
LOOP_SEGMENTS = np.array(LOOP)
MAX_RANGE = 10.0
BEAMS = np.linspace(-math.pi, math.pi, 360, endpoint=False)
STEP = 0.15  # metres between scans
LAPS = 2.1
DRIFT = math.radians(0.15)  # heading drift, radians per metre driven
SCALE = 0.01  # odometry scale error


def ray_cast(pose: Pose, angles: np.ndarray, segments: np.ndarray, max_range: float) -> np.ndarray:
    """Range along each beam to the nearest segment; ``max_range`` where none is closer."""
    a = pose.theta + angles
    d = np.column_stack([np.cos(a), np.sin(a)])  # (B, 2)
    p0 = segments[:, :2]
    e = segments[:, 2:] - p0  # (M, 2)
    w = p0 - np.array([pose.x, pose.y])
    den = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]  # (B, M)
    ok = np.abs(den) > 1e-12
    safe = np.where(ok, den, 1.0)
    t = (w[None, :, 0] * e[None, :, 1] - w[None, :, 1] * e[None, :, 0]) / safe
    u = (w[None, :, 0] * d[:, None, 1] - w[None, :, 1] * d[:, None, 0]) / safe
    hit = ok & (t > 0) & (u >= 0) & (u <= 1)
    r = np.where(hit, t, np.inf).min(axis=1)
    return np.asarray(np.minimum(r, max_range), dtype=np.float64)


def loop_path(step: float, laps: float, r: float = 0.6) -> list[Pose]:
    """The corridor's centre line with rounded corners, counter-clockwise from (10, 1)."""
    dense: list[tuple[float, float]] = []

    def line(a: tuple[float, float], b: tuple[float, float]) -> None:
        n = int(math.hypot(b[0] - a[0], b[1] - a[1]) / 0.005) + 1
        for s in np.linspace(0.0, 1.0, n, endpoint=False):
            dense.append((a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])))

    def arc(cx: float, cy: float, a0: float) -> None:
        n = int(r * math.pi / 2 / 0.005) + 1
        for s in np.linspace(0.0, math.pi / 2, n, endpoint=False):
            dense.append((cx + r * math.cos(a0 + s), cy + r * math.sin(a0 + s)))

    line((10, 1), (19 - r, 1))
    arc(19 - r, 1 + r, -math.pi / 2)
    line((19, 1 + r), (19, 9 - r))
    arc(19 - r, 9 - r, 0.0)
    line((19 - r, 9), (1 + r, 9))
    arc(1 + r, 9 - r, math.pi / 2)
    line((1, 9 - r), (1, 1 + r))
    arc(1 + r, 1 + r, math.pi)
    line((1 + r, 1), (10, 1))
    ring = np.array(dense + dense[:1])
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(ring, axis=0).T))])
    perimeter = float(s[-1])
    poses = []
    for q in np.arange(0.0, laps * perimeter, step):
        q = q % perimeter
        q2 = min(q + 0.01, perimeter)
        x, y = np.interp(q, s, ring[:, 0]), np.interp(q, s, ring[:, 1])
        x2, y2 = np.interp(q2, s, ring[:, 0]), np.interp(q2, s, ring[:, 1])
        poses.append(Pose(float(x), float(y), math.atan2(y2 - y, x2 - x)))
    return poses


def drifted(true: list[Pose], rate: float, scale: float) -> list[Pose]:
    """Dead reckoning of ``true`` with a heading drift per metre and a scale error."""
    out = [true[0]]
    for k in range(1, len(true)):
        rel = true[k].relative_to(true[k - 1])
        d = math.hypot(rel.x, rel.y)
        out.append(
            out[-1].compose(Pose(rel.x * (1 + scale), rel.y * (1 + scale), rel.theta + rate * d))
        )
    return out


def position_errors(a: list[Pose], b: list[Pose]) -> np.ndarray:
    return np.array([math.hypot(p.x - q.x, p.y - q.y) for p, q in zip(a, b, strict=True)])


class Loop:
    def __init__(self) -> None:
        self.true = loop_path(STEP, LAPS)
        rng = np.random.default_rng(1)
        self.points = []
        for p in self.true:
            r = ray_cast(p, BEAMS, LOOP_SEGMENTS, MAX_RANGE)
            r = np.where(r < MAX_RANGE, r + rng.normal(0.0, 0.005, len(r)), r)
            self.points.append(scan_points(r.astype(np.float32), BEAMS, MAX_RANGE))
        self.forward = drifted(self.true, DRIFT, SCALE)
        self.options = SmoothOptions.for_sensor("laser")


@pytest.fixture(scope="module")
def loop() -> Loop:
    return Loop()


@pytest.fixture(scope="module")
def smoothed(loop: Loop) -> SmoothResult:
    return smooth(loop.forward, loop.points, loop.options)


def test_smoothing_a_drifted_loop_removes_the_drift(loop: Loop, smoothed: SmoothResult) -> None:
    forward = position_errors(loop.forward, loop.true)
    after = position_errors(smoothed.poses, loop.true)
    summary = smoothed.summary()
    assert len(smoothed.poses) == len(loop.true)
    # Measured: forward max 2.43 m; smoothed max 0.166 m, RMSE 0.118 m (most of it the 1 %
    # scale error, which closures cannot observe: a scaled loop still closes).
    assert forward.max() > 2.0
    assert after.max() < 0.25
    assert after.max() < 0.1 * forward.max()
    assert float(np.sqrt(np.mean(after**2))) < 0.15
    # Measured: 357 keyframes, 113 matched, 101 accepted, 12 ambiguous.
    assert summary["closures_accepted"] >= 50
    assert (
        summary["closures_accepted"] + sum(summary["closures_rejected"].values())
        == (summary["closures_matched"])
    )
    assert summary["graph_error_after"] > summary["graph_error_before"]


def test_accepted_closures_join_the_same_place(loop: Loop, smoothed: SmoothResult) -> None:
    keys = smoothed.keyframes
    accepted = [c for c in smoothed.closures if c.accepted]
    assert accepted
    near = 0
    for c in accepted:
        ti, tj = loop.true[keys[c.i]], loop.true[keys[c.j]]
        assert c.i > c.j
        truth = ti.relative_to(tj)
        # The matched relative pose is the true one. Measured: <= 1.3 cm, <= 0.065 deg.
        assert math.hypot(c.relative.x - truth.x, c.relative.y - truth.y) < 0.04
        assert angle_error_deg(c.relative.theta, truth.theta) < 0.3
        distance = math.hypot(ti.x - tj.x, ti.y - tj.y)
        assert distance < loop.options.max_search_radius
        near += distance < 0.5
    # Measured: 98 of 101 within 0.5 m; the farthest, 1.77 m apart, is the first closure, at
    # the end of the first lap, where the drift is largest (its relative pose is right).
    assert near >= 0.9 * len(accepted)


def test_false_closure_is_dropped_by_chi2(monkeypatch: pytest.MonkeyPatch, loop: Loop) -> None:
    """A closure 2 m wrong that passed the match tests is dropped after optimisation."""
    original: Callable[..., tuple[Pose, float, str]] = posegraph._match
    state = {"calls": 0, "accepted": 0, "bad": -1}

    def corrupted(*args: Any, **kwargs: Any) -> tuple[Pose, float, str]:
        pose, inliers, reason = original(*args, **kwargs)
        index = state["calls"]  # each call appends one closure
        state["calls"] += 1
        if reason == "":
            state["accepted"] += 1
            if state["accepted"] == 3:
                state["bad"] = index
                pose = Pose(pose.x + 2.0, pose.y, pose.theta)
        return pose, inliers, reason

    monkeypatch.setattr(posegraph, "_match", corrupted)
    result = smooth(loop.forward, loop.points, loop.options)
    assert state["bad"] >= 0
    assert len(result.closures) == state["calls"]
    bad = result.closures[state["bad"]]
    assert not bad.accepted
    assert bad.reason == "chi2"
    # Only that one: measured 1 chi2 rejection, 100 accepted; max error 0.166 m.
    assert result.summary()["closures_rejected"].get("chi2", 0) == 1
    assert result.summary()["closures_accepted"] >= 50
    assert position_errors(result.poses, loop.true).max() < 0.25


def test_smoothing_is_deterministic(loop: Loop, smoothed: SmoothResult) -> None:
    again = smooth(loop.forward, loop.points, loop.options)
    assert again.poses == smoothed.poses
    assert again.keyframes == smoothed.keyframes
    assert again.closures == smoothed.closures
    assert again.summary() == smoothed.summary()


def test_smoothing_without_closures_keeps_the_forward_poses(loop: Loop) -> None:
    """The first lap alone has no loop: the graph is the sequential edges, the poses unchanged."""
    n = int(40.0 / STEP)
    result = smooth(loop.forward[:n], loop.points[:n], loop.options)
    assert result.closures == []
    assert position_errors(result.poses, loop.forward[:n]).max() < 1e-6


# --- thrunmap localize --smooth -----------------------------------------------------------


def run(*args: object) -> Result:
    return CliRunner().invoke(main, [str(a) for a in args])


@pytest.fixture(scope="module")
def small_smoothed(tmp_path_factory: pytest.TempPathFactory, small_log: Path) -> list[Path]:
    """Two runs of localize --smooth (laser) on the small simulated log."""
    outs = []
    for name in ("a", "b"):
        out = tmp_path_factory.mktemp("smooth") / name
        result = run(
            "localize", small_log, "--sensor", "laser", "--smooth", "--out", out, "--quiet"
        )
        assert result.exit_code == 0, result.output
        outs.append(out)
    return outs


def test_localize_smooth_writes_forward_pass_and_summary(small_smoothed: list[Path]) -> None:
    out = small_smoothed[0]
    for name in ("trajectory.tum", "forward.tum", "smooth.png", "localize.json", "localize.png"):
        assert (out / name).exists(), name
    assert len(read_tum(out / "forward.tum")) == len(read_tum(out / "trajectory.tum"))
    report = json.loads((out / "localize.json").read_text())
    sm = report["smoothing"]
    assert sm["keyframes"] > 0
    assert sm["closures_accepted"] + sum(sm["closures_rejected"].values()) == sm["closures_matched"]
    # (No ATE comparison here: on this 30 s log one closure moves the RMSE from 3.37 mm
    # forward to 3.66 mm, both far inside the closure's 5 cm sigma.)
    assert report["forward"] is not None and report["localized"] is not None
    assert read_map(out).metadata["poses"] == "smoothed"


def test_localize_smooth_is_deterministic_on_small_log(small_smoothed: list[Path]) -> None:
    a, b = small_smoothed
    for name in ("trajectory.tum", "forward.tum", "localize.json"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


@pytest.fixture(scope="module")
def sample_run(tmp_path_factory: pytest.TempPathFactory) -> Callable[..., Path]:
    """localize --smooth on a sample log, each set of arguments run once per module."""
    runs: dict[tuple[str, ...], Path] = {}

    def go(log: str, *flags: str, copy: int = 0) -> Path:
        key = (log, *flags, str(copy))
        if key not in runs:
            out = tmp_path_factory.mktemp("sample") / "out"
            result = run("localize", SAMPLES / log, *flags, "--smooth", "--out", out, "--quiet")
            assert result.exit_code == 0, result.output
            runs[key] = out
        return runs[key]

    return go


@pytest.mark.slow
@pytest.mark.parametrize(
    ("log", "flags"),
    [("loop_sonar_laser.mcap", ("--sensor", "laser")), ("map1_sonar.mcap", ())],
    ids=["laser", "sonar"],
)
def test_localize_smooth_is_deterministic_on_sample_log(
    sample_run: Callable[..., Path], log: str, flags: tuple[str, ...]
) -> None:
    a = sample_run(log, *flags)
    b = sample_run(log, *flags, copy=1)
    for name in ("trajectory.tum", "localize.json"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


@pytest.mark.slow
@pytest.mark.parametrize(
    ("log", "flags"),
    [
        ("loop_sonar_laser.mcap", ("--sensor", "laser")),
        ("loop_sonar_laser.mcap", ()),
        ("map1_sonar.mcap", ()),
    ],
)
def test_smoothing_never_worsens_sample_logs(
    sample_run: Callable[..., Path], log: str, flags: tuple[str, ...]
) -> None:
    out = sample_run(log, *flags)
    report = json.loads((out / "localize.json").read_text())
    assert (out / "forward.tum").exists() and (out / "smooth.png").exists()
    sm = report["smoothing"]
    assert sm["keyframes"] > 0
    assert sm["closures_accepted"] + sum(sm["closures_rejected"].values()) == sm["closures_matched"]
    assert report["localized"]["ate_rmse"] <= report["forward"]["ate_rmse"] + 1e-9


def test_compiled_match_gives_the_numpy_path_correspondences(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import thrunmap.mapping.scanmatch as scanmatch

    if scanmatch._match_kernel() is None:
        pytest.skip("numba is not installed")
    rng = np.random.default_rng(3)
    inside = wall_points(ROOM, 0.01)
    views = _views_towards(inside, (2.0, 2.0))
    # Some of the views reversed: those points' surfaces face away from the sensor.
    views[rng.random(len(views)) < 0.2] *= -1
    target = CloudTarget(inside, views=views)
    source = transform(wall_points(ROOM, 0.013), ROOM_TRUE.inverse())
    source += rng.normal(0.0, 0.01, source.shape)
    normals = scan_normals(source)
    x = np.array([ROOM_TRUE.x + 0.03, ROOM_TRUE.y - 0.02, ROOM_TRUE.theta + 0.01])
    for sn in (normals, None):
        compiled = scanmatch._linearise(target, source, x, 0.1, sn)
        monkeypatch.setattr(scanmatch, "_match_kernel", lambda: None)
        reference = scanmatch._linearise(target, source, x, 0.1, sn)
        monkeypatch.undo()
        assert compiled[0].sum() > 100
        assert (compiled[0] == reference[0]).all()
        np.testing.assert_allclose(compiled[1], reference[1], rtol=0, atol=1e-12)
        np.testing.assert_allclose(compiled[2], reference[2], rtol=0, atol=1e-12)


def test_heading_prior_keeps_the_tracked_headings_against_biased_closures(
    monkeypatch: pytest.MonkeyPatch, loop: Loop
) -> None:
    """Headings the tracker held absolutely (the walls) are not turned by closures' bias.

    The forward poses have exact headings and a 1 % scale error; every closure's heading is
    biased by 1.5 degrees, and closures are weighed as the sonar's are. Without the prior the
    graph bends the laps by the bias (measured: mean heading error 0.83 degrees, max position
    error 0.24 m); with the sonar's prior on every keyframe's heading they stay near the truth
    (0.30 degrees, 0.11 m; the forward pass 0 degrees, 0.12 m).
    """
    forward = drifted(loop.true, 0.0, SCALE)
    original: Callable[..., tuple[Pose, float, str]] = posegraph._match

    def biased(*args: Any, **kwargs: Any) -> tuple[Pose, float, str]:
        pose, inliers, reason = original(*args, **kwargs)
        return Pose(pose.x, pose.y, pose.theta + math.radians(1.5)), inliers, reason

    monkeypatch.setattr(posegraph, "_match", biased)

    def errors(options: SmoothOptions) -> tuple[float, float]:
        result = smooth(forward, loop.points, options)
        assert result.summary()["closures_accepted"] >= 10
        heading = [
            angle_error_deg(p.theta, q.theta) for p, q in zip(result.poses, loop.true, strict=True)
        ]
        return float(np.mean(heading)), float(position_errors(result.poses, loop.true).max())

    sonar = SmoothOptions.for_sensor("sonar")
    assert sonar.heading_sigma is not None
    options = replace(loop.options, closure_sigma=sonar.closure_sigma)
    free = errors(options)
    held = errors(replace(options, heading_sigma=sonar.heading_sigma))
    assert held[0] < 0.5 * free[0]
    assert held[1] < free[1]


@pytest.mark.parametrize(("flags", "priors"), [((), True), (("--no-walls",), False)])
def test_sonar_smoothing_holds_headings_only_where_the_walls_held_them(
    tmp_path: Path, small_log: Path, flags: tuple[str, ...], priors: bool
) -> None:
    # The heading priors stand for the wall term's absolute headings: without it the track
    # drifts in heading, and the closures must be free to turn it back.
    out = tmp_path / "out"
    result = run("localize", small_log, "--smooth", *flags, "--out", out, "--quiet")
    assert result.exit_code == 0, result.output
    report = json.loads((out / "localize.json").read_text())
    assert report["smoothing"]["heading_priors"] is priors
