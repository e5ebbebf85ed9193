from __future__ import annotations

import math

import numpy as np
import pytest

from thrunmap.geometry import Pose
from thrunmap.sim.robot import DriveLimits, Odometer, OdometryModel, integrate_arc


def drive(model: OdometryModel, *, metres: float, turn: float = 0.0, seed: int = 0) -> Odometer:
    odo = Odometer(model, DriveLimits(), np.random.default_rng(seed))
    steps = 200
    for _ in range(steps):
        odo.step(metres / steps, turn / steps)
    return odo


def test_perfect_odometry_is_exact() -> None:
    odo = drive(OdometryModel(0, 0, 0, 0), metres=10.0, turn=math.pi)
    true = Pose(0, 0, 0)
    for _ in range(200):
        true = integrate_arc(true, 10.0 / 200, math.pi / 200)
    assert (odo.pose.x, odo.pose.y, odo.pose.theta) == pytest.approx((true.x, true.y, true.theta))


def test_wheel_scale_error_stretches_distance_and_bends_heading() -> None:
    odo = drive(OdometryModel(0.01, 0.01, 0, 0), metres=10.0)
    assert odo.pose.x == pytest.approx(10.1)
    bent = drive(OdometryModel(-0.001, 0.001, 0, 0), metres=10.0)
    assert bent.pose.theta == pytest.approx(10.0 * 0.002 / 0.5, rel=1e-3)


def test_wheel_base_error_scales_rotation() -> None:
    odo = drive(OdometryModel(0, 0, 0.02, 0), metres=0.0, turn=2 * math.pi)
    assert odo.pose.theta == pytest.approx(2 * math.pi / 1.02 - 2 * math.pi, abs=1e-9)


def test_random_error_variance_grows_linearly_with_distance() -> None:
    model = OdometryModel(0, 0, 0, 0.01)

    def heading_var(metres: float) -> float:
        return float(np.var([drive(model, metres=metres, seed=s).pose.theta for s in range(300)]))

    v10, v40 = heading_var(10.0), heading_var(40.0)
    # Per wheel variance sigma^2 * |travel|; heading variance 2 sigma^2 d / b^2.
    assert v10 == pytest.approx(2 * 0.01**2 * 10 / 0.25, rel=0.25)
    assert v40 / v10 == pytest.approx(4.0, rel=0.35)


def test_scaled_model() -> None:
    m = OdometryModel().scaled(0.0)
    assert (m.scale_left, m.scale_right, m.base_error, m.sigma) == (0, 0, 0, 0)
