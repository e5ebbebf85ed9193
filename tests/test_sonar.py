from __future__ import annotations

import math

import numpy as np
import pytest

from thrunmap.geometry import Pose
from thrunmap.sim.raycast import cast_rays
from thrunmap.sim.sonar import (
    LaserModel,
    SonarModel,
    simulate_laser,
    simulate_sonar,
    sonar_true_ranges,
)
from thrunmap.sim.world import world_from_text

WALL = world_from_text(
    "format: thrunmap-world/1\nrobot: {start: {x: 0, y: 0}}\n"
    "boxes:\n  - {center: [3.0, 0.0], size: [0.2, 40.0]}\n",  # face at x = 2.9
    origin="wall.yaml",
)


def test_ray_cast_distance_and_incidence() -> None:
    obstacles = WALL.obstacles()
    d, cos_inc = cast_rays(
        obstacles, np.zeros((3, 2)), np.radians([0.0, 60.0, 180.0]), max_range=10.0
    )
    assert d[0] == pytest.approx(2.9)
    assert cos_inc[0] == pytest.approx(1.0)
    assert d[1] == pytest.approx(2.9 / math.cos(math.radians(60)))
    assert cos_inc[1] == pytest.approx(0.5)
    assert math.isinf(d[2]) and cos_inc[2] == 0.0


def _outcomes(model: SonarModel, heading_deg: float, n: int) -> dict[str, float]:
    rng = np.random.default_rng(0)
    obstacles = WALL.obstacles()
    pose = Pose(0.0, 0.0, math.radians(heading_deg))
    true = sonar_true_ranges(model, obstacles, pose)[0]
    counts = {"correct": 0, "short": 0, "long": 0}
    for _ in range(n):
        r = float(simulate_sonar(model, obstacles, pose, rng)[0])
        if abs(r - true) <= 4 * model.sigma:
            counts["correct"] += 1
        elif r < true:
            counts["short"] += 1
        else:
            counts["long"] += 1
    return {k: v / n for k, v in counts.items()}


@pytest.mark.parametrize("incidence", [0.0, 25.0, 40.0])
def test_single_ray_outcome_frequencies_match_the_parameters(incidence: float) -> None:
    model = SonarModel(rays=1)
    f = _outcomes(model, incidence, 3000)
    p_long = float(model.p_long(np.array(incidence)))
    tol = 4 * math.sqrt(0.25 / 3000)
    assert f["short"] == pytest.approx(model.p_short, abs=tol)
    assert f["long"] == pytest.approx(p_long, abs=tol)
    assert f["correct"] == pytest.approx(1 - p_long - model.p_short, abs=tol)


def test_shallow_walls_mostly_read_too_long_and_head_on_walls_read_right() -> None:
    model = SonarModel()
    assert _outcomes(model, 50.0, 1000)["long"] > 0.5
    assert _outcomes(model, 0.0, 1000)["correct"] > 0.85


def test_first_echo_is_the_minimum_over_the_cone() -> None:
    model = SonarModel(p_short=0.0, p_long_min=0.0, p_long_max=0.0, sigma=0.0)
    pose = Pose(0.0, 0.0, math.radians(30.0))
    r = simulate_sonar(model, WALL.obstacles(), pose, np.random.default_rng(1))[0]
    # The ray nearest the wall normal (30 - 7.5 degrees) echoes first.
    expected = (2.9 - model.ring_radius * math.cos(math.radians(30))) / math.cos(
        math.radians(22.5)
    ) + model.ring_radius
    assert r == pytest.approx(expected, abs=1e-4)


def test_no_surface_in_range_reads_max_range() -> None:
    model = SonarModel()
    pose = Pose(0.0, 0.0, math.pi)  # transducer 0 faces away; nothing behind
    r = simulate_sonar(model, WALL.obstacles(), pose, np.random.default_rng(0))
    assert r[0] == pytest.approx(model.max_range)
    assert (r <= model.max_range).all() and (r >= model.min_range).all()


def test_laser_noise_and_dropouts() -> None:
    model = LaserModel(beams=1, fov_deg=1.0, sigma=0.02, p_dropout=0.05)
    rng = np.random.default_rng(5)
    reads = np.array(
        [simulate_laser(model, WALL.obstacles(), Pose(0, 0, 0), rng)[0] for _ in range(4000)]
    )
    drop = reads == model.max_range
    assert drop.mean() == pytest.approx(0.05, abs=0.015)
    assert reads[~drop].mean() == pytest.approx(2.9, abs=0.003)
    assert reads[~drop].std() == pytest.approx(0.02, rel=0.1)


def test_laser_beam_layout() -> None:
    half = LaserModel(beams=360, fov_deg=180.0).angles
    assert np.diff(half) == pytest.approx(math.radians(0.5))
    assert half[0] == pytest.approx(-half[-1]) and half[0] > -math.pi / 2
    ring = LaserModel(beams=360, fov_deg=360.0).angles
    assert np.diff(ring) == pytest.approx(math.radians(1.0))
