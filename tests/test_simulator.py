from __future__ import annotations

import numpy as np
import pytest

from thrunmap.geometry import Pose
from thrunmap.io.records import OdomRecord, PeopleRecord, Record, ScanRecord
from thrunmap.sim.generator import office_world
from thrunmap.sim.robot import OdometryModel
from thrunmap.sim.simulator import SimConfig, SimSummary, TourDriver, run_simulation
from thrunmap.sim.world import World


def run(world: World, config: SimConfig) -> tuple[list[Record], SimSummary]:
    records: list[Record] = []
    summary = run_simulation(world, config, records.append)
    return records, summary


def test_robot_never_collides_with_walls_doors_or_people(two_rooms: World) -> None:
    records, summary = run(two_rooms, SimConfig(seed=2, duration=60.0, sonar=None))
    truth = [r for r in records if isinstance(r, OdomRecord) and r.source == "truth"]
    people = {r.t: r.xy for r in records if isinstance(r, PeopleRecord)}
    r = two_rooms.robot_radius
    for rec in truth:
        obstacles = two_rooms.obstacles(rec.t, people_xy=people[rec.t])
        assert obstacles.distance(rec.pose.x, rec.pose.y) >= r, rec
    assert summary.min_clearance >= r
    assert summary.min_person_gap >= r
    assert summary.distance > 10.0


def test_records_are_time_ordered_at_the_configured_rates(two_rooms: World) -> None:
    records, _ = run(two_rooms, SimConfig(seed=1, duration=10.0, scan_rate=4.0, odom_rate=10.0))
    times = [r.t for r in records]
    assert times == sorted(times)
    scans = [r for r in records if isinstance(r, ScanRecord)]
    odom = [r for r in records if isinstance(r, OdomRecord) and r.source == "odom"]
    assert len(scans) == 41 and len(odom) == 101
    assert np.diff([s.t for s in scans]) == pytest.approx(0.25)


def test_same_seed_same_run_and_other_seed_other_noise(two_rooms: World) -> None:
    def sonar(seed: int) -> np.ndarray:
        recs, _ = run(two_rooms, SimConfig(seed=seed, duration=5.0))
        return np.concatenate([r.ranges for r in recs if isinstance(r, ScanRecord)])

    a, b, c = sonar(4), sonar(4), sonar(5)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_perfect_odometry_tracks_the_truth(two_rooms: World) -> None:
    _, summary = run(
        two_rooms,
        SimConfig(seed=0, duration=30.0, sonar=None, odometry=OdometryModel().scaled(0.0)),
    )
    assert summary.final_error < 1e-6
    noisy = run(two_rooms, SimConfig(seed=0, duration=30.0, sonar=None))[1]
    assert noisy.final_error > 1e-3


def test_one_tour_visits_every_waypoint_and_stops() -> None:
    world = office_world(3)
    _, summary = run(world, SimConfig(seed=0, sonar=None, max_duration=3000.0))
    assert summary.waypoints_skipped == 0 and summary.waypoints_reached > 5
    assert summary.duration < 3000.0  # ended because the tour was done


def test_closed_door_forces_a_replan_and_is_never_crossed(two_rooms: World) -> None:
    records, summary = run(two_rooms, SimConfig(seed=0, duration=60.0, sonar=None))
    assert summary.replans >= 1  # the door closes at t = 20 s
    truth = [r for r in records if isinstance(r, OdomRecord) and r.source == "truth"]
    sides = {r.pose.x < 5.0 for r in truth if r.t > 21.0}
    assert len(sides) == 1  # behind a closed door the robot stays in one room
    before = {r.pose.x < 5.0 for r in truth if r.t <= 20.0}
    assert len(before) == 2 or summary.waypoints_skipped >= 1


def test_tour_driver_goes_back_and_forth() -> None:
    driver = TourDriver(np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]), repeat=True)
    goals = [driver.next_goal(Pose(0, 0, 0), 0.0) for _ in range(6)]
    assert [g[0] for g in goals if g] == [1.0, 2.0, 1.0, 0.0, 1.0, 2.0]
    once = TourDriver(np.array([[0.0, 0.0], [1.0, 0.0]]), repeat=False)
    assert once.next_goal(Pose(0, 0, 0), 0.0) == (1.0, 0.0)
    assert once.next_goal(Pose(0, 0, 0), 0.0) is None


class _OneGoal:
    """A driver that sends the robot to one point and counts what it observes."""

    max_detour: tuple[float, float] | None = None
    leg_timeout: float = 240.0
    handoff: float = 0.0

    def __init__(self, goal: tuple[float, float]) -> None:
        self.goal: tuple[float, float] | None = goal
        self.seen: dict[str, int] = {}

    def observe(self, record: Record) -> None:
        name = type(record).__name__
        self.seen[name] = self.seen.get(name, 0) + 1

    def next_goal(self, pose: Pose, t: float) -> tuple[float, float] | None:
        goal, self.goal = self.goal, None
        return goal


def test_a_custom_driver_plugs_into_the_loop(two_rooms: World) -> None:
    driver = _OneGoal((3.5, 6.0))
    records: list[Record] = []
    summary = run_simulation(
        two_rooms, SimConfig(seed=0, max_duration=120.0), records.append, driver=driver
    )
    assert summary.waypoints_reached == 1 and summary.duration < 120.0
    final = [r for r in records if isinstance(r, OdomRecord) and r.source == "truth"][-1]
    assert np.hypot(final.pose.x - 3.5, final.pose.y - 6.0) < 0.3
    assert driver.seen["ScanRecord"] == sum(isinstance(r, ScanRecord) for r in records)
    assert driver.seen["OdomRecord"] == sum(isinstance(r, OdomRecord) for r in records)


def test_scans_say_their_period_and_the_laser_no_return_is_inf(two_rooms: World) -> None:
    """scan_time is the scan period; a laser beam that returns nothing (here half of them
    drop out) is +inf, REP 117's no return, never max_range; the sonar's no echo stays at
    max_range, the sonar models' reading (the log writer writes it as +Inf)."""
    from thrunmap.sim.sonar import LaserModel

    laser = LaserModel(beams=90, p_dropout=0.5)
    records, _ = run(two_rooms, SimConfig(seed=1, duration=5.0, scan_rate=4.0, laser=laser))
    scans = [r for r in records if isinstance(r, ScanRecord)]
    assert {s.scan_time for s in scans} == {0.25}
    lasers = np.stack([s.ranges for s in scans if s.kind == "laser"])
    assert np.isposinf(lasers).mean() == pytest.approx(0.5, abs=0.05)
    assert not (lasers == np.float32(laser.max_range)).any()
    sonars = np.stack([s.ranges for s in scans if s.kind == "sonar"])
    assert np.isfinite(sonars).all() and (sonars == np.float32(6.5)).any()


def _heading_spread(two_rooms: World, model: OdometryModel) -> tuple[float, float]:
    """Spread of the final dead-reckoning heading error over seeds, and the variance the
    odometry reports for it."""
    errors, variances = [], []
    for seed in range(12):
        records, _ = run(two_rooms, SimConfig(seed=seed, duration=20.0, sonar=None, odometry=model))
        odom = [r for r in records if isinstance(r, OdomRecord) and r.source == "odom"]
        truth = [r for r in records if isinstance(r, OdomRecord) and r.source == "truth"]
        start, end = truth[0].pose, truth[-1].pose
        est = start.compose(odom[-1].pose)
        errors.append(float(np.angle(np.exp(1j * (est.theta - end.theta)))))
        variances.append(odom[-1].pose_variance[2])
    return float(np.std(errors)), float(np.sqrt(np.mean(variances)))


def test_odometry_variances_grow_and_match_the_noise_model(two_rooms: World) -> None:
    """The odometry's variances come from the encoder noise model: zero at the start and with
    perfect encoders, growing with travel, and the heading's standard deviation is what the
    random error (here alone, without the systematic errors) actually spreads it by."""
    records, _ = run(two_rooms, SimConfig(seed=0, duration=20.0, sonar=None))
    odom = [r for r in records if isinstance(r, OdomRecord) and r.source == "odom"]
    truth = [r for r in records if isinstance(r, OdomRecord) and r.source == "truth"]
    assert odom[0].pose_variance == (0.0, 0.0, 0.0)
    heading = [r.pose_variance[2] for r in odom]
    assert np.all(np.diff(heading) >= 0) and heading[-1] > 0
    assert odom[-1].pose_variance[0] + odom[-1].pose_variance[1] > 0
    assert any(r.twist_variance[0] > 0 for r in odom)
    assert all(r.pose_variance == (0.0, 0.0, 0.0) for r in truth)
    perfect, _ = run(
        two_rooms, SimConfig(seed=0, duration=5.0, sonar=None, odometry=OdometryModel().scaled(0))
    )
    assert all(
        r.pose_variance == (0.0, 0.0, 0.0) and r.twist_variance == (0.0, 0.0)
        for r in perfect
        if isinstance(r, OdomRecord)
    )
    spread, reported = _heading_spread(two_rooms, OdometryModel(0.0, 0.0, 0.0, sigma=0.02))
    assert 0.5 < spread / reported < 2.0


class _Points:
    """A driver that hands out points one by one, with a hand-off of its own."""

    max_detour: tuple[float, float] | None = None
    leg_timeout: float = 240.0

    def __init__(self, points: list[tuple[float, float]], handoff: float) -> None:
        self.points = list(points)
        self.handoff = handoff

    def observe(self, record: Record) -> None:
        pass

    def next_goal(self, pose: Pose, t: float) -> tuple[float, float] | None:
        return self.points.pop(0) if self.points else None


def test_a_leg_handed_off_keeps_the_robot_moving() -> None:
    from thrunmap.sim.world import world_from_text

    hall = world_from_text(
        "format: thrunmap-world/1\nname: hall\nrobot: {start: {x: 1.0, y: 2.0, heading_deg: 0}}\n"
        "walls:\n  - {points: [[0, 0], [14, 0], [14, 4], [0, 4]], closed: true, thickness: 0.2}\n",
        origin="hall.yaml",
    )
    points = [(3.0 + 2.0 * i, 2.0) for i in range(5)]

    def speeds(handoff: float) -> tuple[np.ndarray, SimSummary]:
        records: list[Record] = []
        config = SimConfig(seed=0, max_duration=60.0)
        summary = run_simulation(hall, config, records.append, driver=_Points(points, handoff))
        truth = [r for r in records if isinstance(r, OdomRecord) and r.source == "truth"]
        t = np.array([r.t for r in truth])
        xy = np.array([[r.pose.x, r.pose.y] for r in truth])
        v = np.hypot(*np.diff(xy, axis=0).T) / np.diff(t)
        return v[(t[1:] > 3.0) & (xy[1:, 0] < 10.0)], summary

    stop_and_go, stopped = speeds(0.0)
    handed, moving = speeds(0.6)
    assert stopped.waypoints_reached == moving.waypoints_reached == len(points)
    # Driven to a stop on every point, the robot slows down between legs (0.43 m/s at
    # worst, its acceleration limit keeps it from stopping); handed off, it keeps its
    # top speed (0.9 m/s) and is done sooner.
    assert stop_and_go.min() < 0.6
    assert handed.min() > 0.85
    assert moving.duration < stopped.duration - 1.0
