"""The compiled inner loops of mapping against their numpy and scipy references."""

from __future__ import annotations

import numpy as np
import pytest

import thrunmap.mapping.localization as localization
import thrunmap.mapping.occupancy as occupancy
from thrunmap.geometry import GridSpec, Pose
from thrunmap.mapping.occupancy import occupancy_grid

pytestmark = pytest.mark.skipif(
    occupancy._fold_kernel() is None, reason="the compiled loops need numba"
)

# Every way of folding scans in: the paper's, "walls" with its lag, without, and with free
# evidence near the robot at once.
INTEGRATIONS = [
    {"integration": "paper"},
    {"integration": "walls"},
    {"integration": "walls", "free_lag": 0},
    {"integration": "walls", "free_lag": 7, "free_near": 1.0},
]


@pytest.mark.parametrize("seed", range(4))
def test_the_bilinear_reference_equals_scipys(seed: int) -> None:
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


def test_integration_matches_one_with_scipys_interpolation(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The compiled integration against the numpy path with scipy's map_coordinates."""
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
    monkeypatch.setattr(occupancy, "_fold_kernel", lambda: None)
    monkeypatch.setattr(occupancy, "_bilinear", occupancy._bilinear_scipy)
    assert np.abs(build() - fast).max() < 1e-9


@pytest.mark.parametrize("settings", INTEGRATIONS)
def test_compiled_integration_equals_the_numpy_one(
    monkeypatch: pytest.MonkeyPatch, settings: dict[str, object]
) -> None:
    """Every way of folding scans in, bit for bit: log-odds, explored and held-back cells.

    The local maps hold a free band and an occupied band, so walls build up, stop free
    evidence and are seen through; poses run off the grid's edges.
    """
    rng = np.random.default_rng(11)
    locals_ = rng.random((120, 41, 41)).astype(np.float32)
    locals_[:, :, :12] = 0.1
    locals_[:, 30:, :] = 0.95
    poses = [Pose(float(x), float(y), float(t)) for x, y, t in rng.uniform(-1.5, 11.5, (120, 3))]

    def build() -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
        grid = occupancy_grid(GridSpec(0.15, 0.0, 0.0, 70, 75), gamma=0.999, **settings)  # type: ignore[arg-type]
        pending = []
        for local, pose in zip(locals_, poses, strict=True):
            grid.integrate(local, pose, local_resolution=0.15)
            pending.append(grid.pending.copy())
        grid.flush()
        return grid.log_odds, grid.explored, pending

    fast = build()
    monkeypatch.setattr(occupancy, "_fold_kernel", lambda: None)
    slow = build()
    assert np.array_equal(fast[0], slow[0])
    assert np.array_equal(fast[1], slow[1])
    assert all(np.array_equal(a, b) for a, b in zip(fast[2], slow[2], strict=True))
    # Not a vacuous comparison: walls stopped some free evidence, and some was held back.
    assert fast[1].any() and (fast[0] > 2.0).any() and (fast[0] < -2.0).any()


def _objective(
    rng: np.random.Generator,
    lines: int,
    options: localization.LocalizeOptions | None = None,
) -> tuple[localization.Objective, Pose]:
    """A scan's J over a random match field, with wall lines; and its prediction."""
    match = localization.MatchField.__new__(localization.MatchField)
    match.spec = GridSpec(0.15, -3.0, -2.0, 80, 90)
    match.values = rng.random((80, 90))
    local = np.full((41, 41), 0.5, dtype=np.float32)
    local[rng.integers(0, 41, 60), rng.integers(0, 41, 60)] = 0.95
    prediction = Pose(*(float(v) for v in rng.uniform([2, 2, -3], [9, 8, 3])))
    objective = localization.Objective(
        match,
        local,
        0.15,
        prediction,
        rng.uniform(-np.pi, np.pi, lines),
        float(rng.uniform(-0.7, 0.7)),
        options or localization.LocalizeOptions(),
    )
    return objective, prediction


@pytest.mark.parametrize("wall_scale", [localization.WALL_SCALE, None])
@pytest.mark.parametrize("lines", [0, 3, 7, 20])
def test_compiled_descent_equals_the_python_one(
    monkeypatch: pytest.MonkeyPatch, lines: int, wall_scale: float | None
) -> None:
    """The same search (J, gradient, steps), from the prediction and from off it, with the
    Gaussian wall reward and with the paper's phi."""
    rng = np.random.default_rng(lines)
    options = localization.LocalizeOptions(wall_scale=wall_scale)
    problems = [_objective(rng, lines, options) for _ in range(25)]
    starts = [Pose(p.x + 0.2, p.y - 0.1, p.theta + 0.05) for _, p in problems]

    def run() -> list[Pose | None]:
        return [
            localization.descend(o, s, options) for (o, _), s in zip(problems, starts, strict=True)
        ]

    fast = run()
    monkeypatch.setattr(localization, "_descend_kernel", lambda: None)
    slow = run()
    found = [s for s in slow if s is not None]
    assert len(found) == len(slow) and all(f is not None for f in fast)
    moved = [abs(s.x - st.x) + abs(s.y - st.y) for s, st in zip(found, starts, strict=True)]
    assert max(moved) > 0.01  # the searches went somewhere
    for f, s in zip(fast, slow, strict=True):
        assert f is not None and s is not None
        assert abs(f.x - s.x) < 1e-9 and abs(f.y - s.y) < 1e-9 and abs(f.theta - s.theta) < 1e-9


def test_compiled_descent_gives_up_where_the_field_is_not_finite() -> None:
    objective, prediction = _objective(np.random.default_rng(3), 4)
    assert objective.match is not None
    objective.match.values[:] = np.nan
    assert localization.descend(objective, prediction, localization.LocalizeOptions()) is None


def _grid_with_walls(seed: int) -> occupancy.OccupancyGrid:
    rng = np.random.default_rng(seed)
    grid = occupancy_grid(GridSpec(0.15, 0.0, 0.0, 90, 110), integration="paper")
    for _ in range(40):
        local = np.full((41, 41), 0.3, dtype=np.float32)
        local[rng.integers(0, 41, 80), rng.integers(0, 41, 80)] = 0.97
        pose = Pose(*(float(v) for v in rng.uniform([0, 0, -3], [16, 13, 3])))
        grid.integrate(local, pose, local_resolution=0.15)
    return grid


@pytest.mark.parametrize("centre", [(45, 55), (2, 3), (88, 108), (45, 0)])
def test_a_windowed_match_field_has_the_whole_fields_values(centre: tuple[int, int]) -> None:
    """Inside the window, to the bit (also where it meets the grid's edges); beyond it, an error."""
    grid = _grid_with_walls(1)
    whole = localization.MatchField(grid, 1.5)
    part = localization.MatchField(grid, 1.5, around=centre, half=12)
    rows, cols = part.values.shape
    assert not part.whole and rows <= 25 and cols <= 25
    window = whole.values[part.row0 : part.row0 + rows, part.col0 : part.col0 + cols]
    assert np.array_equal(part.values, window) and window.any()
    spec = grid.spec
    cx, cy = spec.point_from_cell(*centre)
    wx, wy = np.array([cx, cx + 0.4]), np.array([cy, cy - 0.3])
    assert all(
        np.array_equal(a, b) for a, b in zip(part.sample(wx, wy), whole.sample(wx, wy), strict=True)
    )
    inward = 3.0 if centre[1] < 55 else -3.0  # towards the grid's middle: on the grid
    with pytest.raises(localization.LeftWindow):
        part.sample(np.array([cx + inward]), np.array([cy]))


def test_tracking_on_windows_of_the_field_equals_tracking_on_the_whole_field(
    monkeypatch: pytest.MonkeyPatch, two_rooms: object
) -> None:
    """The default window, windows so small that most searches leave them (and are done again
    on the whole field), and the whole field: the same poses."""
    from thrunmap.io.records import OdomRecord, ScanRecord
    from thrunmap.sensing.network import SonarNetwork
    from thrunmap.sim.simulator import SimConfig, run_simulation

    records: list[object] = []
    run_simulation(two_rooms, SimConfig(seed=2, duration=25.0), records.append)  # type: ignore[arg-type]
    scans = [r for r in records if isinstance(r, ScanRecord) and r.kind == "sonar"]
    odom = {r.t: r.pose for r in records if isinstance(r, OdomRecord) and r.source == "odom"}
    times = sorted(odom)
    at = [odom[max(t for t in times if t <= s.t)] for s in scans]
    net = SonarNetwork.load(count=24, resolution=0.15)

    def track() -> list[Pose]:
        grid = occupancy_grid(GridSpec(0.15, -12.0, -12.0, 160, 160), integration="paper")
        result = localization.localize(
            scans, at, interpreter=net, grid=grid, options=localization.LocalizeOptions()
        )
        return result.poses

    default = track()
    original_field, original_descend = localization.Tracker._field, localization.descend
    left = 0

    def tiny(self: localization.Tracker, local: np.ndarray, prediction: Pose) -> object:
        cell = self.grid.spec.cell_from_point(prediction.x, prediction.y)
        return localization.MatchField(self.grid, self.options.smoothing, around=cell, half=2)

    def counting(*args: object, **kwargs: object) -> object:
        nonlocal left
        try:
            return original_descend(*args, **kwargs)  # type: ignore[arg-type]
        except localization.LeftWindow:
            left += 1
            raise

    monkeypatch.setattr(localization.Tracker, "_field", tiny)
    monkeypatch.setattr(localization, "descend", counting)
    small = track()
    monkeypatch.setattr(
        localization.Tracker,
        "_field",
        lambda self, local, prediction: localization.MatchField(self.grid, self.options.smoothing),
    )
    full = track()
    monkeypatch.setattr(localization.Tracker, "_field", original_field)
    assert len(default) == len(scans) > 50
    assert left > 5  # the small windows were left, and the searches done again
    assert default == full
    assert small == full


@pytest.mark.parametrize("settings", INTEGRATIONS)
def test_a_grid_folding_in_another_grids_samples_builds_the_same_map(
    settings: dict[str, object],
) -> None:
    """Samples kept by the tracker's (paper) grid, folded into a grid of any integration."""
    rng = np.random.default_rng(4)
    locals_ = rng.random((60, 41, 41)).astype(np.float32)
    locals_[:, :, :12] = 0.1
    locals_[:, 30:, :] = 0.95
    poses = [Pose(float(x), float(y), float(t)) for x, y, t in rng.uniform(-1.5, 11.5, (60, 3))]
    spec = GridSpec(0.15, 0.0, 0.0, 70, 75)
    tracking = occupancy_grid(spec, integration="paper")
    shared = occupancy_grid(spec, **settings)  # type: ignore[arg-type]
    again = occupancy_grid(spec, **settings)  # type: ignore[arg-type]  # the same samples
    alone = occupancy_grid(spec, **settings)  # type: ignore[arg-type]
    kept = 0
    for local, pose in zip(locals_, poses, strict=True):
        sample = tracking.integrate(local, pose, local_resolution=0.15, keep=True)
        kept += sample is not None
        shared.integrate(local, pose, local_resolution=0.15, sample=sample)
        again.integrate(local, pose, local_resolution=0.15, sample=sample)
        alone.integrate(local, pose, local_resolution=0.15)
        assert np.array_equal(shared.log_odds, alone.log_odds)
        assert np.array_equal(shared.pending, alone.pending)
    for grid in (shared, again, alone):
        grid.flush()
    assert kept > 40  # the poses off the grid keep none
    for grid in (shared, again):
        assert np.array_equal(grid.log_odds, alone.log_odds)
        assert np.array_equal(grid.explored, alone.explored) and alone.explored.any()


def test_a_sample_of_another_scan_or_grid_is_refused() -> None:
    spec = GridSpec(0.15, 0.0, 0.0, 70, 75)
    local = np.full((41, 41), 0.9, dtype=np.float32)
    pose = Pose(5.0, 5.0, 0.3)
    sample = occupancy_grid(spec, integration="paper").integrate(
        local, pose, local_resolution=0.15, keep=True
    )
    assert sample is not None
    other = occupancy_grid(spec)
    for args in (
        (local.copy(), pose, spec),
        (local, Pose(5.0, 5.1, 0.3), spec),
        (local, pose, GridSpec(0.15, 0.0, 0.0, 70, 76)),
    ):
        with pytest.raises(ValueError, match="another scan"):
            occupancy_grid(args[2]).integrate(
                args[0], args[1], local_resolution=0.15, sample=sample
            )
    with pytest.raises(ValueError, match="another scan"):
        occupancy_grid(spec, update_margin=0.2).integrate(
            local, pose, local_resolution=0.15, sample=sample
        )
    other.integrate(local[:, :], pose, local_resolution=0.15, sample=sample)  # a view: the same
