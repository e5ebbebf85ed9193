"""Occupancy submaps and their matching (thrunmap.mapping.submaps), and the pose graph's sonar
closures built on them: a synthetic room seen from two poses, a corridor that leaves its length
undetermined, and two laps of tests/test_posegraph.py's loop corridor with local maps of a
short-range ring sensor and drifting odometry.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from tests.test_posegraph import (
    LOOP_SEGMENTS,
    angle_error_deg,
    drifted,
    loop_path,
    position_errors,
    ray_cast,
    rect,
)
from thrunmap.geometry import Pose
from thrunmap.mapping.posegraph import SmoothOptions, smooth
from thrunmap.mapping.submaps import Submap, build_submap, match_submaps
from thrunmap.sensing.local_grid import LocalGrid

RES = 0.1
RANGE = 3.0
GRID = LocalGrid(resolution=RES, max_range=RANGE)
RING = np.linspace(-math.pi, math.pi, 72, endpoint=False)


def local_map(pose: Pose, segments: np.ndarray) -> np.ndarray:
    """A ring sensor's local map at ``pose``: free before each beam's echo, occupied at it."""
    ranges = ray_cast(pose, RING, segments, RANGE)
    # Each in-range cell reads the beam nearest its bearing.
    bearing = np.mod(GRID.bearing + math.pi, 2 * math.pi) - math.pi
    beam = np.round((bearing + math.pi) / (2 * math.pi / len(RING))).astype(int) % len(RING)
    r = ranges[beam]
    p = np.full(GRID.distance.shape, 0.5)
    p[GRID.distance < r - RES] = 0.25
    p[(np.abs(GRID.distance - r) <= RES) & (r < RANGE)] = 0.85
    out = np.full(GRID.in_range.shape, 0.5, dtype=np.float32)
    out[GRID.in_range] = p
    return out


def submap_at(centre: Pose, path: list[Pose], segments: np.ndarray) -> Submap:
    """The submap of the scans along ``path`` (world poses), in the frame of ``centre``."""
    base = centre.inverse()
    return build_submap(
        [local_map(p, segments) for p in path],
        [base.compose(p) for p in path],
        half=5.0,
        resolution=RES,
        local_resolution=RES,
    )


ROOM = np.array(
    rect(0.0, 0.0, 6.03, 4.07) + rect(3.51, 1.04, 4.33, 1.62) + rect(0.8, 2.9, 1.5, 3.4)
)


def test_build_submap_places_walls_in_the_keyframe_frame() -> None:
    centre = Pose(2.0, 2.0, 0.4)
    sub = submap_at(centre, [centre], ROOM)
    # The informative cells are occupied ones, and they lie on the room's walls.
    assert sub.informative > 50 and (sub.weights > 0).all()
    c, s = math.cos(centre.theta), math.sin(centre.theta)
    wx = centre.x + c * sub.xy[:, 0] - s * sub.xy[:, 1]
    wy = centre.y + s * sub.xy[:, 0] + c * sub.xy[:, 1]
    d = np.full(len(wx), np.inf)
    for x0, y0, x1, y1 in ROOM:
        ex, ey = x1 - x0, y1 - y0
        t = np.clip(((wx - x0) * ex + (wy - y0) * ey) / (ex * ex + ey * ey), 0, 1)
        d = np.minimum(d, np.hypot(wx - x0 - t * ex, wy - y0 - t * ey))
    assert np.median(d) < 0.1 and d.max() < 0.3


@pytest.mark.parametrize(
    "offset", [Pose(0.37, -0.52, math.radians(4.0)), Pose(-0.6, 0.25, math.radians(-6.5))]
)
def test_match_submaps_recovers_the_offset_between_two_views_of_a_room(offset: Pose) -> None:
    a = Pose(2.4, 2.0, 0.3)
    b = a.compose(offset)
    path_a = [a.compose(Pose(0.3 * k, 0.0, 0.0)) for k in range(-2, 3)]
    path_b = [b.compose(Pose(0.0, 0.3 * k, 0.1 * k)) for k in range(-2, 3)]
    target, source = submap_at(a, path_a, ROOM), submap_at(b, path_b, ROOM)
    match = match_submaps(
        target, source, Pose(0.0, 0.0, 0.0), window=1.0, angle_window=math.radians(8.0)
    )
    assert math.hypot(match.pose.x - offset.x, match.pose.y - offset.y) < 0.03
    assert angle_error_deg(match.pose.theta, offset.theta) < 0.4
    assert match.overlap > 0.9 and match.score > 0.2
    # The room has one answer: the runner-up scores clearly less.
    assert match.runner_up < 0.8 * match.score


def test_a_corridor_leaves_its_length_undetermined() -> None:
    corridor = np.array([(0.0, 0.0, 30.0, 0.0), (0.0, 2.0, 30.0, 2.0)])
    a = Pose(10.0, 1.0, 0.0)
    b = Pose(10.4, 1.1, 0.02)
    path_a = [a.compose(Pose(0.3 * k, 0.0, 0.0)) for k in range(-3, 4)]
    path_b = [b.compose(Pose(0.3 * k, 0.0, 0.0)) for k in range(-3, 4)]
    match = match_submaps(
        submap_at(a, path_a, corridor),
        submap_at(b, path_b, corridor),
        Pose(0.0, 0.0, 0.0),
        window=1.0,
        angle_window=math.radians(5.0),
    )
    # Across the corridor and in heading the walls fix it; along it, shifts score the same.
    truth = b.relative_to(a)
    assert abs(match.pose.y - truth.y) < 0.05
    assert angle_error_deg(match.pose.theta, truth.theta) < 0.5
    assert match.runner_up > 0.9 * match.score


def test_sonar_smoothing_closes_a_drifted_loop_with_submaps() -> None:
    true = loop_path(0.25, 2.1)
    maps = [local_map(p, LOOP_SEGMENTS) for p in true]
    # The tracked poses drift in heading and scale.
    tracked = drifted(true, math.radians(0.3), 0.01)
    # A tracker without the wall term (its heading drifts): no heading priors, as localize
    # leaves them out then.
    options = replace(SmoothOptions.for_sensor("network"), heading_sigma=None)
    assert options.matcher == "submaps"
    result = smooth(
        tracked, [np.zeros((0, 2))] * len(true), options, local_maps=maps, local_resolution=RES
    )
    before = position_errors(tracked, true)
    after = position_errors(result.poses, true)
    summary = result.summary()
    assert summary["closures_accepted"] >= 10
    # Measured: tracked max 4.8 m, smoothed max 0.46 m; 32 of 67 candidates accepted (25
    # degenerate: the corridors' lengths), each within 4 cm and 0.4 degrees of the truth.
    assert before.max() > 4.0
    assert after.max() < 0.15 * before.max()
    keys = result.keyframes
    for c in result.closures:
        if c.accepted:
            t = true[keys[c.i]].relative_to(true[keys[c.j]])
            assert math.hypot(c.relative.x - t.x, c.relative.y - t.y) < 0.1
            assert angle_error_deg(c.relative.theta, t.theta) < 1.0


def test_smooth_with_submaps_needs_every_local_map() -> None:
    options = SmoothOptions.for_sensor("network")
    poses = [Pose(0.1 * k, 0.0, 0.0) for k in range(5)]
    with pytest.raises(ValueError, match="local map"):
        smooth(poses, [np.zeros((0, 2))] * 5, options)
    with pytest.raises(ValueError, match="local map"):
        maps = [np.zeros((3, 3), dtype=np.float32)] * 4
        smooth(poses, [np.zeros((0, 2))] * 5, options, local_maps=maps)
    with pytest.raises(ValueError, match="matcher"):
        smooth(poses, [np.zeros((0, 2))] * 5, replace(options, matcher="grid"))
