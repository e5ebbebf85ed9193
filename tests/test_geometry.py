from __future__ import annotations

import math

import pytest

from thrunmap.geometry import GridSpec, Pose, quaternion_from_yaw, wrap_angle, yaw_from_quaternion


def test_compose_inverse_and_relative() -> None:
    a = Pose(1.0, 2.0, math.pi / 2)
    b = Pose(0.5, -0.25, 0.3)
    ab = a.compose(b)
    assert (ab.x, ab.y, ab.theta) == pytest.approx((1.25, 2.5, math.pi / 2 + 0.3))
    ident = a.compose(a.inverse())
    assert (ident.x, ident.y, ident.theta) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    back = ab.relative_to(a)
    assert (back.x, back.y, back.theta) == pytest.approx((b.x, b.y, b.theta))


def test_angles_and_quaternions() -> None:
    assert wrap_angle(3 * math.pi) == pytest.approx(-math.pi)
    for yaw in (-3.0, -0.5, 0.0, 1.0, 3.1):
        assert yaw_from_quaternion(*quaternion_from_yaw(yaw)) == pytest.approx(yaw)


def test_grid_cells_and_points() -> None:
    spec = GridSpec.covering(-1.0, 2.0, 3.05, 4.0, 0.5)
    assert (spec.rows, spec.cols) == (4, 9)
    assert spec.cell_from_point(-1.0, 2.0) == (0, 0)
    assert spec.point_from_cell(1, 2) == pytest.approx((0.25, 2.75))
    assert spec.cell_from_point(*spec.point_from_cell(3, 8)) == (3, 8)
    assert spec.contains(3, 8) and not spec.contains(4, 0)


def test_grid_lookup_of_world_points() -> None:
    import numpy as np

    spec = GridSpec(0.5, 0.0, 0.0, 2, 3)
    values = np.array([[True, False, True], [False, True, False]])
    got = spec.lookup(
        values,
        np.array([0.2, 0.7, 1.4, 0.6, -0.1, 5.0]),
        np.array([0.1, 0.1, 0.2, 0.9, 0.3, 0.3]),
        outside=True,
    )
    assert got.tolist() == [True, False, True, True, True, True]
    assert not spec.lookup(values, np.array([9.0]), np.array([9.0]), outside=False)[0]
