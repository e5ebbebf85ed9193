"""The compiled inner loops of mapping against their numpy and scipy references."""

from __future__ import annotations

import numpy as np
import pytest

import thrunmap.mapping.localization as localization
import thrunmap.mapping.occupancy as occupancy
from thrunmap.geometry import GridSpec, Pose
from thrunmap.mapping.occupancy import occupancy_grid

pytestmark = pytest.mark.skipif(
    occupancy._bilinear_kernel() is None, reason="the compiled loops need numba"
)


@pytest.mark.parametrize("seed", range(4))
def test_compiled_bilinear_equals_scipys(seed: int) -> None:
    """Inside, on the edges and beyond them (the constant 0.5), as map_coordinates gives."""
    rng = np.random.default_rng(seed)
    for _ in range(40):
        h, w = (int(v) for v in rng.integers(2, 40, 2))
        image = rng.random((h, w)).astype(np.float32)
        rows = rng.uniform(-2, h + 1, (20, 30))
        cols = rng.uniform(-2, w + 1, (20, 30))
        rows[0, :6] = [0.0, h - 1, h - 1 + 1e-9, -1e-9, 2.0, h - 1]  # edges and whole cells
        cols[0, :6] = [0.0, w - 1, 0.0, 0.0, w - 1, 0.5]
        ours = occupancy._bilinear(image, rows, cols)
        scipy = occupancy._bilinear_scipy(image, rows, cols)
        assert np.abs(ours - scipy).max() < 1e-12


def test_integration_with_the_compiled_interpolation_matches_scipys(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    rng = np.random.default_rng(5)
    locals_ = rng.random((30, 41, 41)).astype(np.float32)
    poses = [Pose(float(x), float(y), float(t)) for x, y, t in rng.uniform(1, 9, (30, 3))]

    def build() -> np.ndarray:
        grid = occupancy_grid(GridSpec(0.15, 0.0, 0.0, 70, 70))
        for local, pose in zip(locals_, poses, strict=True):
            grid.integrate(local, pose, local_resolution=0.15)
        grid.flush()
        return grid.probabilities

    fast = build()
    monkeypatch.setattr(occupancy, "_bilinear_kernel", lambda: None)
    assert np.abs(build() - fast).max() < 1e-9


def test_compiled_correlation_equals_the_numpy_one(monkeypatch: pytest.MonkeyPatch) -> None:
    """corr and its gradient, the scan partly off the grid."""
    rng = np.random.default_rng(2)
    match = localization.MatchField.__new__(localization.MatchField)
    match.spec = GridSpec(0.15, -3.0, -2.0, 80, 90)
    match.values = rng.random((80, 90))
    objective = localization.Objective.__new__(localization.Objective)
    objective.match = match
    objective.qx, objective.qy = rng.uniform(-4, 4, (2, 400))
    objective.w = rng.random(400)
    objective.w_norm = objective.w / objective.w.sum()
    poses = np.column_stack(
        [rng.uniform(-2, 14, 100), rng.uniform(-2, 12, 100), rng.uniform(-3, 3, 100)]
    )
    fast = [objective.correlation(p) for p in poses]
    monkeypatch.setattr(localization, "_correlation_kernel", lambda: None)
    for pose, (corr, grad) in zip(poses, fast, strict=True):
        ref_corr, ref_grad = objective.correlation(pose)
        assert abs(corr - ref_corr) < 1e-12
        assert np.abs(grad - ref_grad).max() < 1e-9
