from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from thrunmap.evaluation.trajectory import trajectory_errors
from thrunmap.geometry import GridSpec, Pose
from thrunmap.io.logs import LogReader
from thrunmap.io.records import OdomRecord, ScanRecord
from thrunmap.mapping.localization import LocalizeOptions, MatchField, Objective, descend, localize
from thrunmap.mapping.occupancy import OccupancyGrid
from thrunmap.mapping.walls import (
    WallFrame,
    fold,
    scan_lines,
    wall_direction,
    wall_heading,
    wall_term,
)
from thrunmap.sensing.laser import LaserBeamModel
from thrunmap.sim.simulator import SimConfig, run_simulation
from thrunmap.sim.sonar import LaserModel
from thrunmap.sim.world import World
from thrunmap.trajectory import Trajectory

RES = 0.1


@pytest.fixture(scope="module")
def laser_run(two_rooms: World) -> tuple[list[ScanRecord], Trajectory, Trajectory]:
    """Laser scans (360 degrees), odometry and truth of 19 s in the two-room world (its
    door closes at 20 s)."""
    records: list[object] = []
    config = SimConfig(
        seed=1, duration=19.0, sonar=None, laser=LaserModel(beams=360, fov_deg=360.0)
    )
    run_simulation(two_rooms, config, records.append)
    scans = [r for r in records if isinstance(r, ScanRecord)]
    odo = [r for r in records if isinstance(r, OdomRecord) and r.source == "odom"]
    tru = [r for r in records if isinstance(r, OdomRecord) and r.source == "truth"]
    return (
        scans,
        Trajectory.of([r.t for r in odo], [r.pose for r in odo]),
        Trajectory.of([r.t for r in tru], [r.pose for r in tru]),
    )


def _model(scan: ScanRecord) -> LaserBeamModel:
    return LaserBeamModel(
        scan.angle_min,
        scan.angle_increment,
        len(scan.ranges),
        max_range=scan.range_max,
        resolution=RES,
    )


@pytest.fixture(scope="module")
def truth_map(
    laser_run: tuple[list[ScanRecord], Trajectory, Trajectory],
) -> tuple[OccupancyGrid, np.ndarray, LaserBeamModel]:
    """A map of the first 70 scans at their true poses, and all local maps."""
    scans, _, truth = laser_run
    model = _model(scans[0])
    maps = model.local_maps(np.stack([s.ranges for s in scans]))
    grid = OccupancyGrid(GridSpec.covering(-1.0, -1.0, 11.0, 9.0, RES))
    for scan, local in zip(scans[:70], maps[:70], strict=True):
        pose = truth.at(scan.t)
        assert pose is not None
        grid.integrate(local, pose, local_resolution=RES)
    return grid, maps, model


def test_fold_takes_directions_modulo_ninety_degrees() -> None:
    a = np.radians([0.0, 44.0, 46.0, 90.0, -91.0, 180.0 + 10.0])
    assert np.degrees(fold(a)) == pytest.approx([0.0, 44.0, -44.0, 0.0, -1.0, 10.0])


def test_scan_lines_find_a_wall_and_its_direction() -> None:
    # A wall 2 m away whose direction is 20 degrees off the robot's x axis: readings of a
    # ring of 24 sonars reach it between about -60 and 60 degrees of its normal.
    angles = np.radians(np.arange(24) * 15.0)
    tilt = math.radians(20.0)
    normal = tilt + math.pi / 2
    ranges = np.full(24, 6.5, dtype=np.float32)
    for i, a in enumerate(angles):
        off = a - normal
        if math.cos(off) > 0.5:
            ranges[i] = 2.0 / math.cos(off)
    lines = scan_lines(ranges, angles, max_range=6.5)
    assert len(lines) >= 1
    assert np.degrees(lines) == pytest.approx(20.0, abs=1e-4)
    # Noise-free readings from different walls never make a line.
    rng = np.random.default_rng(0)
    scattered = rng.uniform(0.5, 6.0, 24).astype(np.float32)
    assert len(scan_lines(scattered, angles, max_range=6.5)) == 0


def test_wall_direction_is_the_dominant_direction_modulo_ninety() -> None:
    lines = np.radians([3.0, 93.0, -87.0, 2.0, 4.0, 40.0])
    theta = wall_direction(lines)
    assert theta is not None and math.degrees(theta) == pytest.approx(3.0, abs=0.2)
    assert wall_direction(np.zeros(0)) is None


def test_wall_direction_median_ignores_a_corner_window() -> None:
    # Twenty lines along the walls and two windows that span a corner, 12 degrees off.
    lines = np.radians([0.0] * 10 + [90.0] * 10 + [12.0, 12.0])
    mean, median = wall_direction(lines), wall_direction(lines, median=True)
    assert mean is not None and median is not None
    assert math.degrees(mean) > 0.9
    assert abs(math.degrees(median)) < 1e-9


def _drifting_lines(
    rng: np.random.Generator, wall: float, drift: tuple[float, float], line_sigma: float
) -> list[tuple[float, float, np.ndarray]]:
    """A run's steps: travel, turn, and the lines placed at a drifting odometry heading."""
    steps, error = [], 0.0
    for k in range(400):
        travel, turn = (0.0, 0.0) if k == 0 else (0.12, float(rng.normal(0.0, 0.05)))
        error += float(
            rng.normal(0.0, math.sqrt(drift[0] ** 2 * travel + drift[1] ** 2 * abs(turn)))
        )
        n = int(rng.integers(0, 5))
        walls = wall + rng.integers(0, 4, n) * math.pi / 2
        steps.append((travel, turn, walls + error + rng.normal(0.0, line_sigma, n)))
    return steps


def test_wall_frame_weighs_the_lines_by_how_well_odometry_placed_them() -> None:
    # Lines seen along a drifting odometry heading: the filter's estimate of the wall
    # direction in the start's frame beats the first 25 scans' mean, whatever the wall, and
    # its sigma says how far off it is.
    drift, line_sigma = (math.radians(0.81), math.radians(0.41)), math.radians(2.2)
    rng = np.random.default_rng(7)
    first, filtered, z = [], [], []
    for _ in range(60):
        wall = math.radians(float(rng.uniform(-40.0, 40.0)))
        steps = _drifting_lines(rng, wall, drift, line_sigma)
        reference = wall_direction(np.concatenate([s[2] for s in steps[:25]]))
        assert reference is not None
        frame = WallFrame(reference, line_sigma=line_sigma, drift=drift)
        for travel, turn, lines in steps:
            frame.predict(travel, turn)
            frame.update(lines)
        first.append(float(fold(reference - wall)))
        filtered.append(float(fold(frame.direction - wall)))
        z.append(filtered[-1] / frame.sigma)
    rms_first, rms_filtered = (
        np.sqrt(np.mean(np.square(first))),
        np.sqrt(np.mean(np.square(filtered))),
    )
    assert rms_filtered < rms_first
    # Calibrated: the errors are about one sigma.
    assert 0.6 < float(np.sqrt(np.mean(np.square(z)))) < 1.5
    # Lines far off the walls (furniture) are left out.
    frame = WallFrame(0.0, line_sigma=line_sigma, drift=drift)
    frame.update(np.radians([0.5, 30.0, -20.0]))
    assert frame.lines == 1


def test_wall_frame_follows_the_odometry_error_but_keeps_the_start() -> None:
    # Precise lines, and an odometry heading that turns 3 degrees off over the first 50
    # scans: the estimate stays near the start's wall direction (the first 25 scans' mean is
    # 0.7 degrees off), and later lines still count.
    frame = WallFrame(0.0, line_sigma=math.radians(1.0), drift=(math.radians(0.81), 0.0))
    for k in range(200):
        frame.predict(0.0 if k == 0 else 0.12, 0.0)
        error = math.radians(3.0) * min(k / 50.0, 1.0)
        frame.update(np.array([0.0, math.pi / 2]) + error)
    assert abs(math.degrees(frame.direction)) < 0.2
    assert frame.lines == 400


def test_wall_heading_lines_the_scan_up_with_the_walls() -> None:
    # Walls at 0 and 90 degrees; the robot at 20 degrees sees four of them, and two stray
    # lines (furniture at 30 and 33 degrees in the world).
    true = math.radians(20.0)
    psi = np.radians([-20.0, 70.0, -110.0, 160.0, 10.0, 13.0])
    for off in (0.4, -1.5, 4.0):
        found = wall_heading(true + math.radians(off), psi, 0.0)
        assert found is not None
        heading, n = found
        # The four walls within the window give the true heading, whatever the prediction.
        assert n == 4
        assert heading == pytest.approx(true, abs=1e-12)
    # Beyond the window the walls are not recognised.
    assert wall_heading(true + math.radians(6.0), psi, 0.0) is None
    # Too few lines: no measurement.
    assert wall_heading(true, psi[:2], 0.0) is None


def test_wall_term_matches_its_formula_and_derivative() -> None:
    lines = np.radians([10.0, 95.0, -30.0])
    for theta_deg in (-7.0, 0.0, 3.0, 12.0):
        th = math.radians(theta_deg)
        value, grad = wall_term(th, lines, 0.0)
        expected = 0.0
        for line in lines:
            delta = float(fold(th + line))
            if abs(delta) <= math.radians(15.0):
                expected += (abs(delta) - math.radians(15.0)) ** 2
        assert value == pytest.approx(expected)
        h = 1e-6
        fd = (wall_term(th + h, lines, 0.0)[0] - wall_term(th - h, lines, 0.0)[0]) / (2 * h)
        assert grad == pytest.approx(fd, rel=1e-4, abs=1e-6)


def test_gaussian_wall_reward_matches_its_formula_and_derivative() -> None:
    lines = np.radians([10.0, 95.0, -30.0, 44.0])
    scale = math.radians(5.0)
    for theta_deg in (-7.0, 0.0, 3.0, 12.0, 45.5):
        th = math.radians(theta_deg)
        value, grad = wall_term(th, lines, 0.0, scale)
        delta = fold(th + lines)
        assert value == pytest.approx(float((scale**2 * np.exp(-0.5 * (delta / scale) ** 2)).sum()))
        h = 1e-7
        fd = (wall_term(th + h, lines, 0.0, scale)[0] - wall_term(th - h, lines, 0.0, scale)[0]) / (
            2 * h
        )
        assert grad == pytest.approx(fd, rel=1e-4, abs=1e-9)
    # Near the walls the reward is a line's quadratic log-likelihood: s^2 - Delta^2 / 2.
    small = math.radians(0.5)
    value, _ = wall_term(small, np.zeros(1), 0.0, scale)
    assert value == pytest.approx(scale**2 - small**2 / 2, rel=1e-4)


def test_gaussian_wall_reward_weighs_the_lines_against_the_prediction() -> None:
    """With n lines on the walls and the prediction 2 degrees off, the search ends at the
    weighted mean (a2 theta* + n a4 / 2 theta_true) / (a2 + n a4 / 2), as a Kalman update
    would; the paper's phi (a cusp at the walls) takes the heading all the way to the lines."""
    true, off = 0.3, math.radians(2.0)
    lines = np.array([-0.3, -0.3 + math.pi / 2, -0.3 + math.pi])  # walls at theta_wall 0
    start = Pose(1.0, 2.0, true + off)
    gaussian = LocalizeOptions(map_matching=False, a2=8.0, a4=4.0, iterations=200)
    objective = Objective(None, np.full((3, 3), 0.5), RES, start, lines, 0.0, gaussian)
    found = descend(objective, start, gaussian)
    assert found is not None
    weight = len(lines) * gaussian.a4 / 2  # the reward's curvature at the walls, per line a4
    expected = (gaussian.a2 * (true + off) + weight * true) / (gaussian.a2 + weight)
    # (The Gaussian is quadratic to within 1 % over 2 degrees at a 5 degree scale.)
    assert found.theta == pytest.approx(expected, abs=math.radians(0.05))
    assert abs(found.theta - true) > math.radians(0.5)
    paper = LocalizeOptions(map_matching=False, a2=8.0, a4=4.0, iterations=200, wall_scale=None)
    objective = Objective(None, np.full((3, 3), 0.5), RES, start, lines, 0.0, paper)
    found = descend(objective, start, paper)
    assert found is not None
    assert found.theta == pytest.approx(true, abs=math.radians(0.01))


def test_wall_scale_and_odometry_drift_must_be_usable_angles() -> None:
    for bad in (0.0, -0.1, math.nan, math.inf):
        with pytest.raises(ValueError, match="wall_scale"):
            LocalizeOptions(wall_scale=bad)
    for drift in ((math.nan, 0.0), (0.01, -0.01), (0.01, math.inf), (0.01,)):
        with pytest.raises(ValueError, match="odometry_drift"):
            LocalizeOptions(odometry_drift=drift)  # type: ignore[arg-type]
    assert LocalizeOptions.tuned("sonar", wall_reward="paper").wall_scale is None
    assert LocalizeOptions.tuned("sonar", wall_reward="paper").a4 == 3.0
    with pytest.raises(ValueError, match="wall_reward"):
        LocalizeOptions.tuned("sonar", wall_reward="cusp")


def test_gradient_of_j_matches_finite_differences(
    laser_run: tuple[list[ScanRecord], Trajectory, Trajectory],
    truth_map: tuple[OccupancyGrid, np.ndarray, LaserBeamModel],
) -> None:
    scans, _, truth = laser_run
    grid, maps, _ = truth_map
    match = MatchField(grid, 1.5)
    options = LocalizeOptions.tuned("laser")
    i = 80
    true = truth.at(scans[i].t)
    assert true is not None
    prediction = Pose(true.x + 0.1, true.y - 0.05, true.theta + 0.03)
    lines = scan_lines(scans[i].ranges, scans[i].angles, max_range=scans[i].range_max)
    objective = Objective(match, maps[i], RES, prediction, lines, 0.0, options)
    rng = np.random.default_rng(4)
    for _ in range(5):
        p = np.array([true.x, true.y, true.theta]) + rng.normal(0, [0.05, 0.05, 0.02])
        _, grad = objective(p)
        for k, h in enumerate((1e-5, 1e-5, 1e-6)):
            e = np.zeros(3)
            e[k] = h
            fd = (objective(p + e)[0] - objective(p - e)[0]) / (2 * h)
            assert grad[k] == pytest.approx(fd, rel=1e-3, abs=1e-5)


def test_map_matching_recovers_a_known_offset_to_under_a_cell(
    laser_run: tuple[list[ScanRecord], Trajectory, Trajectory],
    truth_map: tuple[OccupancyGrid, np.ndarray, LaserBeamModel],
) -> None:
    scans, _, truth = laser_run
    grid, maps, _ = truth_map
    match = MatchField(grid, 1.5)
    # Map matching alone: no pull towards the (wrong) prediction, no wall term.
    options = LocalizeOptions(a1=0.0, a2=0.0, walls=False, iterations=80)
    for i in (75, 85, 95):
        true = truth.at(scans[i].t)
        assert true is not None
        for dx, dy, dth in ((0.2, 0.0, 0.0), (0.0, -0.2, 0.0), (0.15, 0.1, 0.05)):
            start = Pose(true.x + dx, true.y + dy, true.theta + dth)
            objective = Objective(match, maps[i], RES, start, np.zeros(0), None, options)
            found = descend(objective, start, options)
            assert found is not None
            assert math.hypot(found.x - true.x, found.y - true.y) < RES
            assert abs(found.theta - true.theta) < math.radians(1.0)


def test_wall_term_brings_a_rotated_pose_back_within_a_degree(
    laser_run: tuple[list[ScanRecord], Trajectory, Trajectory],
) -> None:
    scans, _, truth = laser_run
    # The paper's phi: its 15 degree reach turns a heading 8 degrees off back onto the walls.
    options = LocalizeOptions(map_matching=False, a2=8.0, a4=1.0, iterations=60, wall_scale=None)
    for i in (20, 50, 80):
        scan = scans[i]
        true = truth.at(scan.t)
        assert true is not None
        lines = scan_lines(scan.ranges, scan.angles, max_range=scan.range_max)
        assert len(lines) >= 3
        for off in (math.radians(6.0), math.radians(-8.0)):
            start = Pose(true.x, true.y, true.theta + off)
            # The walls of the two-room world run along x and y: theta_wall = 0.
            objective = Objective(None, np.full((3, 3), 0.5), RES, start, lines, 0.0, options)
            found = descend(objective, start, options)
            assert found is not None
            assert abs(found.theta - true.theta) < math.radians(1.0)


def _track(
    laser_run: tuple[list[ScanRecord], Trajectory, Trajectory],
    odometry: Trajectory,
    options: LocalizeOptions,
) -> tuple[list[Pose], int, OccupancyGrid]:
    scans, _, _ = laser_run
    model = _model(scans[0])
    odo = [odometry.at(s.t) for s in scans]
    assert all(p is not None for p in odo)
    grid = OccupancyGrid(GridSpec.covering(-8.0, -8.0, 14.0, 14.0, RES))
    result = localize(
        scans,
        [p for p in odo if p is not None],
        interpreter=model,
        grid=grid,
        options=options,
    )
    return result.poses, result.diverged, grid


def test_with_perfect_odometry_the_trajectory_stays_on_it(
    laser_run: tuple[list[ScanRecord], Trajectory, Trajectory],
) -> None:
    scans, _, truth = laser_run
    # Truth as odometry, expressed in an odometry frame that starts at the origin.
    base = truth.poses[0].inverse()
    perfect = Trajectory.of(truth.times, [base.compose(p) for p in truth.poses])
    poses, diverged, _ = _track(laser_run, perfect, LocalizeOptions.tuned("laser"))
    errors = trajectory_errors([s.t for s in scans], poses, truth)
    assert diverged == 0
    assert errors is not None
    assert errors.ate_rmse < 0.5 * RES and errors.max_position < RES
    assert errors.max_heading_deg < 1.0


def test_localization_beats_dead_reckoning_with_noisy_odometry(
    laser_run: tuple[list[ScanRecord], Trajectory, Trajectory],
) -> None:
    scans, odometry, truth = laser_run
    times = [s.t for s in scans]
    poses, _, _ = _track(laser_run, odometry, LocalizeOptions.tuned("laser"))
    dr = trajectory_errors(times, [odometry.at(t) or Pose(0, 0, 0) for t in times], truth)
    loc = trajectory_errors(times, poses, truth)
    assert dr is not None and loc is not None
    assert loc.ate_rmse < dr.ate_rmse
    assert loc.final_heading_deg < 1.0


def test_a_search_that_runs_away_falls_back_to_the_prediction(
    laser_run: tuple[list[ScanRecord], Trajectory, Trajectory],
) -> None:
    scans, odometry, _ = laser_run
    # A huge map gain with a tiny allowed correction: every search "diverges".
    options = LocalizeOptions(a1=0.0, a2=0.0, a3=1e6, max_correction=(1e-4, 1e-5))
    poses, diverged, _ = _track(laser_run, odometry, options)
    assert diverged > len(scans) // 2
    assert all(math.isfinite(v) for p in poses for v in (p.x, p.y, p.theta))


def test_descend_gives_up_on_a_non_finite_objective() -> None:
    class Broken:
        def __call__(self, pose: np.ndarray) -> tuple[float, np.ndarray]:
            return (float("nan") if pose[0] > 0.5 else 0.0), np.ones(3)

    assert descend(Broken(), Pose(1.0, 0.0, 0.0), LocalizeOptions()) is None  # type: ignore[arg-type]


def test_sonar_log_without_odometry_topic_is_a_clear_error(tmp_path: Path) -> None:
    from thrunmap.errors import ThrunmapError
    from thrunmap.io.logs import LogWriter
    from thrunmap.pipeline import LocalizeJob, localize_log

    log = tmp_path / "scans_only.mcap"
    with LogWriter(log) as w:
        for k in range(3):
            w.write(
                ScanRecord(
                    t=0.2 * k,
                    kind="sonar",
                    ranges=np.full(24, 3.0, dtype=np.float32),
                    angle_min=0.0,
                    angle_increment=2 * math.pi / 24,
                    range_min=0.3,
                    range_max=6.5,
                )
            )
    with pytest.raises(ThrunmapError, match="--no-odometry"):
        localize_log(log, tmp_path / "out", LocalizeJob())
    assert not (tmp_path / "out").exists()
    assert LogReader(log).has("/sonar")


def test_block_features_are_those_of_each_scan_alone() -> None:
    """Lines and matched cells computed for a block at once, to the bit, as one at a time."""
    from thrunmap.mapping.localization import matched_cells
    from thrunmap.mapping.walls import scan_lines, scan_lines_block

    rng = np.random.default_rng(8)
    angles = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    ranges = rng.uniform(0.3, 4.0, (40, 24)).astype(np.float32)
    ranges[:, 5:12] = 2.0 / np.abs(np.cos(angles[5:12] - angles[8])).astype(np.float32)  # a wall
    ranges[3, 2] = np.nan
    ranges[4, :] = 6.0  # no echo anywhere
    block = scan_lines_block(ranges, angles, max_range=6.0)
    alone = [scan_lines(r, angles, max_range=6.0) for r in ranges]
    assert sum(len(a) for a in alone) > 20
    assert all(np.array_equal(a, b) for a, b in zip(block, alone, strict=True))
    local = rng.random((7, 41, 41)).astype(np.float32)
    local[2] = 0.5  # nothing to match
    options = LocalizeOptions()
    cells = matched_cells(local, 0.15, options)
    assert len(cells[2][0]) == 0 and all(len(c[0]) > 20 for k, c in enumerate(cells) if k != 2)
    half, size = 20, 41
    ring = np.hypot(*np.mgrid[-half : size - half, -half : size - half]) * 0.15
    reach = ring <= half * 0.15 - options.match_margin
    for one, (qx, qy, w) in zip(local, cells, strict=True):
        rows, cols = np.nonzero((one - 0.5 > options.informative) & reach)  # one scan alone
        assert np.array_equal(qx, (cols - half) * 0.15)
        assert np.array_equal(qy, (rows - half) * 0.15)
        assert np.array_equal(w, one[rows, cols].astype(np.float64) - 0.5)


@pytest.mark.slow
def test_laser_tour_of_the_loop_stays_consistent(tmp_path: Path) -> None:
    """One tour of the 156 m corridor loop with a laser: no pose 0.2 m off (the loop's
    corridors are 2 m wide and featureless for up to 17 m, and the tour never closes the
    loop, so only the forward tracker keeps the map consistent)."""
    from thrunmap.pipeline import LocalizeJob, localize_log, simulate_to_log

    log = tmp_path / "loop.mcap"
    simulate_to_log("loop", log, SimConfig(seed=2, laser=LaserModel()))
    report = localize_log(log, tmp_path / "loc", LocalizeJob(sensor="laser")).as_dict()
    # Measured: 0.060 m (seeds 1-15: 0.024-0.162 m); 0.22 m in the previous release, 0.21
    # m without the walls' heading (a4 = 0).
    assert report["localized"]["max_position"] < 0.2
    assert report["diverged"] == 0


def test_aligned_errors_take_out_a_turn_of_the_whole_trajectory_and_keep_its_distortion() -> None:
    # A 60 m straight drive, its start's pose exact and every later pose turned by 0.6 degrees
    # about it (a wall direction estimated 0.6 degrees off): 0.63 m off at its end, yet no
    # distortion once aligned; a bend is still seen after alignment.
    times = [float(k) for k in range(61)]
    true = [Pose(float(k), 0.0, 0.0) for k in range(61)]
    truth = Trajectory.of(times, true)
    turn = Pose(0.0, 0.0, math.radians(0.6))
    errors = trajectory_errors(times, true[:1] + [turn.compose(p) for p in true[1:]], truth)
    assert errors is not None
    assert errors.max_position == pytest.approx(2 * 60 * math.sin(math.radians(0.3)), rel=1e-9)
    assert errors.aligned_max_position < 1e-9
    assert errors.aligned_rotation_deg == pytest.approx(-0.6, abs=1e-9)
    bent = [Pose(p.x, 0.3 if 25 <= p.x <= 35 else 0.0, 0.0) for p in true]
    errors = trajectory_errors(times, bent, truth)
    assert errors is not None and errors.aligned_max_position > 0.2
