"""The simulation loop: a differential-drive robot driving a route through a world.

With people,
doors that change, sonar (and optionally laser) scans and noisy odometry, streamed to a log.

The loop asks a :class:`Driver` for the next place to go and follows a planned path there with
pure pursuit. A safety layer refuses any step that would bring the robot within its radius of an
obstacle or a person (it stops and, if blocked for long, replans), so the robot never collides;
the run's smallest clearance is reported so that tests can check it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from .. import __version__
from ..errors import ThrunmapError
from ..geometry import Pose, wrap_angle
from ..io.records import OdomRecord, PeopleRecord, Record, ScanRecord
from .robot import DriveLimits, Odometer, OdometryModel, integrate_arc
from .route import PlanningGrid, plan_tour, start_grid
from .sonar import LaserModel, SonarModel, simulate_laser, simulate_sonar
from .world import Obstacles, Person, World

__all__ = ["Driver", "SimConfig", "SimSummary", "TourDriver", "run_simulation"]


@dataclass(frozen=True)
class SimConfig:
    """Everything that shapes a run besides the world. ``duration`` None: one tour, then stop.

    Attributes
    ----------
    seed : int
        The run's one source of randomness (sensors and odometry draw from it).
    duration : float or None
        Simulated seconds to run, repeating the tour; None: one tour, then stop.
    max_duration : float
        Upper limit on a run without ``duration``, seconds.
    sonar : SonarModel or None
        The sonar ring; None for no sonar scans.
    laser : LaserModel or None
        The laser; None (the default) for no laser scans.
    odometry : OdometryModel
        The wheel encoders' errors.
    limits : DriveLimits
        Speed and acceleration limits of the base.
    dt : float
        Integration step, seconds.
    scan_rate : float
        Scans per second, Hz.
    odom_rate : float
        Odometry (and truth, people) records per second, Hz.
    plan_resolution : float
        Cell size of the ground-truth planning grid, metres.
    """

    seed: int = 0
    duration: float | None = None
    max_duration: float = 7200.0
    sonar: SonarModel | None = field(default_factory=SonarModel)
    laser: LaserModel | None = None
    odometry: OdometryModel = field(default_factory=OdometryModel)
    limits: DriveLimits = field(default_factory=DriveLimits)
    dt: float = 0.05
    scan_rate: float = 5.0
    odom_rate: float = 10.0
    plan_resolution: float = 0.1

    def metadata(self, world: World) -> dict[str, str]:
        """Return the log's ``thrunmap`` metadata record.

        All values strings, JSON where structured.

        Parameters
        ----------
        world : World
            The world simulated (its name, robot radius and start pose are recorded).

        Returns
        -------
        dict of str to str
            The record: simulator version, world, seed, sensor and odometry models, rates.
        """
        return {
            "simulator": f"thrunmap {__version__}",
            "world": world.name,
            "seed": str(self.seed),
            "robot_radius": repr(world.robot_radius),
            "sonar": json.dumps(self.sonar.as_dict() if self.sonar else None, sort_keys=True),
            "laser": json.dumps(self.laser.as_dict() if self.laser else None, sort_keys=True),
            "odometry": json.dumps(self.odometry.as_dict(), sort_keys=True),
            "start_pose": json.dumps([world.start.x, world.start.y, world.start.theta]),
            "rates": json.dumps({"dt": self.dt, "scan": self.scan_rate, "odom": self.odom_rate}),
        }


@dataclass
class SimSummary:
    """What happened in a run.

    Attributes
    ----------
    duration : float
        Simulated time, seconds.
    distance : float
        Distance driven, metres.
    scans : int
        Sonar scans taken.
    waypoints_reached, waypoints_skipped : int
        Goals reached, and goals skipped (unreachable, refused or timed out).
    safety_stops : int
        Steps whose translation the safety layer refused.
    replans : int
        Paths planned again (a door changed, or the robot was blocked).
    min_clearance : float
        Smallest distance from the robot centre to a static obstacle or door, metres.
    min_person_gap : float
        Smallest distance from the robot centre to a person's edge, metres.
    final_error : float
        Dead-reckoning position error at the end, metres.
    final_heading_error : float
        Dead-reckoning heading error at the end, radians.
    """

    duration: float = 0.0
    distance: float = 0.0
    scans: int = 0
    waypoints_reached: int = 0
    waypoints_skipped: int = 0
    safety_stops: int = 0
    replans: int = 0
    min_clearance: float = math.inf
    min_person_gap: float = math.inf
    final_error: float = 0.0
    final_heading_error: float = 0.0

    def as_dict(self) -> dict[str, float | int]:
        """Return the figures as a dict, field name to value."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


class Driver(Protocol):
    """Chooses where the robot goes next; exploration plugs in here.

    This is everything the simulation loop asks of a driver.

    Attributes
    ----------
    max_detour : tuple of (float, float), or None
        ``(factor, slack)``: the loop refuses a leg whose true path (planned on the ground
        truth) is longer than ``factor * straight + slack`` metres, ``straight`` being the
        straight-line distance from the robot to the goal; :meth:`next_goal` is then asked
        again at the same instant. None: every leg with a path is driven (a driver that plans
        on the ground truth itself, like :class:`TourDriver`).
    leg_timeout : float
        Seconds a leg may take; after that the goal counts as skipped and :meth:`next_goal`
        is asked for another.
    handoff : float
        Metres: 0 drives every leg to a stop on its point (within 0.15 m); more ends a leg
        once that little of its path is left, at speed, and asks for the next point then (a
        driver that replans as it goes keeps the robot moving).
    """

    max_detour: tuple[float, float] | None
    leg_timeout: float
    handoff: float

    def observe(self, record: Record) -> None:
        """Receive one record of the run, in time order, right after the log's sink.

        Parameters
        ----------
        record : Record
            Every record the run produces: scans, odometry (``odom`` and ``truth``), people.
        """
        ...

    def next_goal(self, pose: Pose, t: float) -> tuple[float, float] | None:
        """Return the next point to drive to.

        Parameters
        ----------
        pose : Pose
            The robot's true pose, world frame (metres, radians). A driver that acts on its
            own belief hands back a point at the offset it means from where it thinks it is.
        t : float
            Simulated time, seconds.

        Returns
        -------
        tuple of (float, float), or None
            ``(x, y)`` in the world frame, metres; None when the run is over.
        """
        ...


class TourDriver:
    """Visits ``points`` in order (the first is where the robot starts).

    With ``repeat`` it
    goes back and forth along them forever: 1, 2, .., n-1, n-2, .., 0, 1, ..

    Parameters
    ----------
    points : (N, 2) ndarray of float64
        Tour points, world frame, metres (planned on the ground truth, so no detour check).
    repeat : bool
        Go back and forth for ever instead of stopping at the last point.
    """

    # The tour is planned on the ground truth: every leg has a true path, however long.
    max_detour: tuple[float, float] | None = None
    leg_timeout: float = 240.0
    handoff: float = 0.0

    def __init__(self, points: NDArray[np.float64], *, repeat: bool) -> None:
        self.points = [(float(x), float(y)) for x, y in points]
        self.repeat = repeat
        self.i = 0
        self.step = 1

    def observe(self, record: Record) -> None:
        """Ignore the record: the tour is fixed in advance, records change nothing."""

    def next_goal(self, pose: Pose, t: float) -> tuple[float, float] | None:
        """Return the next tour point (world frame, metres), or None at the end of a single tour.

        Parameters
        ----------
        pose : Pose
            The robot's true pose, world frame (unused: the tour is fixed).
        t : float
            Simulated time, seconds (unused).

        Returns
        -------
        tuple of (float, float), or None
            ``(x, y)`` in the world frame, metres; None when a single tour is over.
        """
        n = len(self.points)
        nxt = self.i + self.step
        if not 0 <= nxt < n:
            if not self.repeat or n < 2:
                return None
            self.step = -self.step
            nxt = self.i + self.step
        self.i = nxt
        return self.points[nxt]


class _Crowd:
    """People walking their waypoints, waiting for the robot and turning back after too long."""

    def __init__(self, people: tuple[Person, ...]) -> None:
        self.people = people
        self.xy = np.array([p.waypoints[0] for p in people], dtype=float).reshape(-1, 2)
        self.target = [1 % len(p.waypoints) for p in people]
        self.step_dir = [1] * len(people)
        self.pause = [0.0] * len(people)
        self.blocked = [0.0] * len(people)

    def update(self, dt: float, robot_xy: tuple[float, float], robot_radius: float) -> None:
        for i, p in enumerate(self.people):
            if self.pause[i] > 0:
                self.pause[i] -= dt
                continue
            goal = np.asarray(p.waypoints[self.target[i]])
            delta = goal - self.xy[i]
            dist = float(np.hypot(*delta))
            step = min(dist, p.speed * dt)
            new = self.xy[i] + (delta / dist * step if dist > 0 else 0.0)
            gap = math.hypot(new[0] - robot_xy[0], new[1] - robot_xy[1])
            now = math.hypot(self.xy[i, 0] - robot_xy[0], self.xy[i, 1] - robot_xy[1])
            if gap < p.radius + robot_radius + 0.25 and gap < now:
                self.blocked[i] += dt
                if self.blocked[i] > 4.0:
                    self._advance(i, reverse=True)
                    self.blocked[i] = 0.0
                continue
            self.blocked[i] = 0.0
            self.xy[i] = new
            if dist <= p.speed * dt:
                self.pause[i] = p.pause
                self._advance(i)

    def _advance(self, i: int, *, reverse: bool = False) -> None:
        p = self.people[i]
        n = len(p.waypoints)
        if reverse:
            self.step_dir[i] = -self.step_dir[i]
            self._next_target(i)
            here = np.asarray(p.waypoints[self.target[i]], dtype=float)
            if float(np.hypot(*(here - self.xy[i]))) < 1e-6 and n > 1:
                # Turned back onto the waypoint it stands on: it would "arrive" at once and
                # walk on towards the robot again. Head for the one beyond instead.
                self._next_target(i)
            return
        self._next_target(i)

    def _next_target(self, i: int) -> None:
        p = self.people[i]
        n = len(p.waypoints)
        if p.loop:
            self.target[i] = (self.target[i] + self.step_dir[i]) % n
            return
        nxt = self.target[i] + self.step_dir[i]
        if not 0 <= nxt < n:
            self.step_dir[i] = -self.step_dir[i]
            nxt = self.target[i] + self.step_dir[i]
        self.target[i] = nxt


class _Follower:
    """Pure pursuit along a polyline with a lookahead, turning in place for large errors."""

    def __init__(
        self, path: NDArray[np.float64], lookahead: float = 0.5, handoff: float = 0.0
    ) -> None:
        self.path = path
        self.lookahead = lookahead
        # A leg shorter than twice the hand-off is driven to a stop: handed on at once, the
        # robot would coast on without a path.
        length = float(np.hypot(*np.diff(path, axis=0).T).sum()) if len(path) > 1 else 0.0
        self.handoff = handoff if length > 2.0 * handoff else 0.0
        self.k = 0

    def command(self, pose: Pose, limits: DriveLimits) -> tuple[float, float, bool]:
        """(v, omega, arrived) for the current pose."""
        pts = self.path
        window = pts[self.k : self.k + 40]
        d = np.hypot(window[:, 0] - pose.x, window[:, 1] - pose.y)
        self.k += int(np.argmin(d))
        end = pts[-1]
        to_end = math.hypot(end[0] - pose.x, end[1] - pose.y)
        if self.k >= len(pts) - 1 and to_end < 0.15:
            return 0.0, 0.0, True
        seg = np.hypot(*np.diff(pts[self.k :], axis=0).T)
        along = np.concatenate([[0.0], np.cumsum(seg)])
        if self.handoff > 0.0 and along[-1] + to_end < self.handoff:
            # Handed on at speed: the next leg starts from here.
            return 0.0, 0.0, True
        j = self.k + int(np.searchsorted(along, self.lookahead))
        target = pts[min(j, len(pts) - 1)]
        alpha = float(wrap_angle(math.atan2(target[1] - pose.y, target[0] - pose.x) - pose.theta))
        if abs(alpha) > math.radians(50):
            return 0.0, math.copysign(limits.max_turn_rate * 0.8, alpha), False
        dist = max(math.hypot(target[0] - pose.x, target[1] - pose.y), 1e-6)
        slow = 1.0 if self.handoff > 0.0 else min(1.0, to_end / 0.6 + 0.25)
        v = limits.max_speed * (1.0 - abs(alpha) / math.radians(75)) * slow
        omega = 2.0 * v * math.sin(alpha) / dist
        if abs(omega) > limits.max_turn_rate:
            v *= limits.max_turn_rate / abs(omega)
            omega = math.copysign(limits.max_turn_rate, omega)
        return v, omega, False


def _crowding(crowd: _Crowd, pose: Pose, nxt: Pose, radius: float) -> bool:
    """Tell whether the step brings the robot closer to a person already within a polite gap."""
    if not crowd.people:
        return False
    reach = radius + np.array([p.radius for p in crowd.people]) + 0.3
    before = np.hypot(crowd.xy[:, 0] - pose.x, crowd.xy[:, 1] - pose.y)
    after = np.hypot(crowd.xy[:, 0] - nxt.x, crowd.xy[:, 1] - nxt.y)
    return bool(np.any((after < reach) & (after < before)))


def _door_state(world: World, t: float) -> tuple[bool, ...]:
    return tuple(d.is_open(t) for d in world.doors)


def run_simulation(
    world: World,
    config: SimConfig,
    sink: Callable[[Record], None],
    *,
    driver: Driver | None = None,
    progress: Callable[[float], None] | None = None,
) -> SimSummary:
    """Run the robot in ``world`` and pass every record to ``sink`` in time order.

    The default driver tours the world (planned on ground truth); with ``config.duration`` set
    the tour repeats until that many seconds have passed. Every record also goes to the
    driver's ``observe``, right after ``sink``.

    Parameters
    ----------
    world : World
        The world, its frame the world frame (metres).
    config : SimConfig
        Seed, duration, sensors, odometry and rates.
    sink : callable taking a Record
        Receives every record (a log writer's ``write``, or a list's ``append``).
    driver : Driver, optional
        Chooses the goals; default a :class:`TourDriver` over the planned tour.
    progress : callable taking a float, optional
        Called with the simulated time (seconds) at every scan.

    Returns
    -------
    SimSummary
        What happened: duration (s), distance (m), scans, legs, clearances (m), final
        dead-reckoning error (m, radians).
    """
    return _Run(world, config, sink, driver, progress).run()


class _Run:
    """The state of one simulation run; ``run`` is the loop, one method per phase of a step."""

    # Strategy: fixed-step integration (dt) of the true motion; odometry integrates the same
    # increments through the encoder error model; sensors fire every 1/rate seconds from the
    # true pose against the obstacles of that instant (doors, people).

    def __init__(
        self,
        world: World,
        config: SimConfig,
        sink: Callable[[Record], None],
        driver: Driver | None,
        progress: Callable[[float], None] | None,
    ) -> None:
        self.world, self.config, self.progress = world, config, progress
        rng = np.random.default_rng(config.seed)
        self.sensor_rng = np.random.default_rng(rng.integers(2**63))
        odom_rng = np.random.default_rng(rng.integers(2**63))
        if driver is None:
            grid, tour = plan_tour(world, resolution=config.plan_resolution)
            points = grid.xy(np.array(tour, dtype=np.int64))
            driver = TourDriver(points, repeat=config.duration is not None)
        else:
            # A driver of its own needs no tour, only the grid its legs are driven on.
            grid, _ = start_grid(world, resolution=config.plan_resolution)
        self.resolution = grid.spec.resolution
        self.grids: dict[tuple[bool, ...], PlanningGrid] = {_door_state(world, 0.0): grid}
        self.driver = driver

        def emit(rec: Record) -> None:
            sink(rec)
            driver.observe(rec)

        self.emit = emit
        self.limit = config.duration if config.duration is not None else config.max_duration
        self.crowd = _Crowd(world.people)
        self.radii = np.array([p.radius for p in world.people], dtype=float)
        self.odo = Odometer(config.odometry, config.limits, odom_rng)
        self.odo_cov = _OdometryCovariance(config.odometry, config.limits.wheel_base)
        self.pose = world.start
        self.v = self.omega = 0.0
        self.summary = SimSummary()
        self.follower: _Follower | None = None
        self.goal: tuple[float, float] | None = None
        self.blocked = 0.0
        self.crowded = 0.0
        self.leg_time = 0.0
        self.doors_now = _door_state(world, 0.0)
        # Walls, furniture and doors change only when a door does: one Obstacles per state.
        self.by_state: dict[tuple[bool, ...], Obstacles] = {}

    def obstacles_at(self, when: float, *, people: bool) -> Obstacles:
        state = _door_state(self.world, when)
        if state not in self.by_state:
            self.by_state[state] = self.world.obstacles(when)
        static = self.by_state[state]
        if people and self.world.people:
            return Obstacles(static.boxes, self.crowd.xy, self.radii)
        return static

    def run(self) -> SimSummary:
        cfg = self.config
        scan_every = max(1, round(1.0 / (cfg.scan_rate * cfg.dt)))
        odom_every = max(1, round(1.0 / (cfg.odom_rate * cfg.dt)))
        step = 0
        while True:
            t = step * cfg.dt
            if step % odom_every == 0:
                self.record_motion(t)
            if step % scan_every == 0:
                self.record_scans(t)
            if t >= self.limit - 1e-9 or not self.choose_leg(t):
                break
            self.drive(t)
            step += 1
        return self.finish(step * cfg.dt)

    def record_motion(self, t: float) -> None:
        self.emit(OdomRecord(t, "truth", self.pose, self.v, self.omega))
        self.emit(
            OdomRecord(
                t,
                "odom",
                self.odo.pose,
                self.v,
                self.omega,
                self.odo_cov.pose_variance(),
                self.odo_cov.twist_variance(self.v, self.omega, 1.0 / self.config.odom_rate),
            )
        )
        if self.world.people:
            self.emit(PeopleRecord(t, self.crowd.xy.copy()))

    def record_scans(self, t: float) -> None:
        # A scan holds what the sensor reports, as REP 117 has it: the sonar's no echo is a
        # reading at max_range (the sonar models' input; the log writer writes it as +Inf), the
        # laser's no return (nothing in range, or a dropout) is +inf.
        obstacles = self.obstacles_at(t, people=True)
        sonar, laser = self.config.sonar, self.config.laser
        period = 1.0 / self.config.scan_rate
        if sonar is not None:
            ranges = simulate_sonar(sonar, obstacles, self.pose, self.sensor_rng)
            inc = 2 * math.pi / sonar.count
            self.emit(
                ScanRecord(t, "sonar", ranges, 0.0, inc, sonar.min_range, sonar.max_range, period)
            )
            self.summary.scans += 1
        if laser is not None:
            ranges = simulate_laser(laser, obstacles, self.pose, self.sensor_rng)
            ranges[ranges >= np.float32(laser.max_range)] = np.inf
            angles = laser.angles
            inc = float(angles[1] - angles[0]) if laser.beams > 1 else 0.0
            self.emit(
                ScanRecord(
                    t,
                    "laser",
                    ranges,
                    float(angles[0]),
                    inc,
                    laser.min_range,
                    laser.max_range,
                    period,
                )
            )
        if self.progress is not None:
            self.progress(t)

    def plan_to(self, target: tuple[float, float], t: float) -> _Follower | None:
        """Plan a path from the current pose to ``target`` for the doors of time ``t``, or None."""
        state = _door_state(self.world, t)
        if state not in self.grids:
            self.grids[state] = PlanningGrid.build(
                self.world, self.world.obstacles(t), resolution=self.resolution
            )
        g = self.grids[state]
        a = g.node_near(self.pose.x, self.pose.y, within=0.6)
        b = g.node_near(target[0], target[1], within=1.0)
        path = g.path(a, b) if a >= 0 and b >= 0 else None
        if path is None:
            return None
        pts = np.vstack([[self.pose.x, self.pose.y], path])
        detour = self.driver.max_detour
        if detour is not None:
            # A driver that plans on its own map asks for nearby points; a true path much
            # longer than the straight line means the way it saw is blocked: refuse the leg.
            length = float(np.hypot(*np.diff(pts, axis=0).T).sum())
            straight = math.hypot(target[0] - self.pose.x, target[1] - self.pose.y)
            if length > detour[0] * straight + detour[1]:
                return None
        return _Follower(pts, handoff=self.driver.handoff)

    def choose_leg(self, t: float) -> bool:
        """Make sure there is a path to follow; False when the driver has nowhere left to go."""
        if _door_state(self.world, t) != self.doors_now:
            self.doors_now = _door_state(self.world, t)
            if self.goal is not None:
                self.follower = self.plan_to(self.goal, t)
                self.summary.replans += 1
        refused = 0
        while self.follower is None:
            self.goal = self.driver.next_goal(self.pose, t)
            if self.goal is None:
                return False
            self.follower = self.plan_to(self.goal, t)
            self.leg_time = 0.0
            if self.follower is None:
                self.summary.waypoints_skipped += 1
                refused += 1
                if refused > 10_000:
                    raise ThrunmapError(
                        f"Simulation in '{self.world.name}': the driver asked for 10,000 "
                        f"unreachable goals at t = {t:.1f} s without moving on."
                    )
        return True

    def drive(self, t: float) -> None:
        """One step of dt: command, safety layer, true motion, odometry."""
        cfg, limits, summary, r = (
            self.config,
            self.config.limits,
            self.summary,
            self.world.robot_radius,
        )
        assert self.follower is not None
        cmd_v, cmd_w, arrived = self.follower.command(self.pose, limits)
        if arrived or self.leg_time > self.driver.leg_timeout:
            if arrived:
                summary.waypoints_reached += 1
            else:
                summary.waypoints_skipped += 1
            self.follower = None
            if arrived and self.driver.handoff > 0.0:
                cmd_v, cmd_w = self.v, self.omega  # handed on at speed
            else:
                cmd_v = cmd_w = 0.0
        dv, dw = limits.max_accel * cfg.dt, limits.max_turn_accel * cfg.dt
        v = float(np.clip(cmd_v, self.v - dv, self.v + dv))
        omega = float(np.clip(cmd_w, self.omega - dw, self.omega + dw))

        pose = self.pose
        self.crowd.update(cfg.dt, (pose.x, pose.y), r)
        obstacles = self.obstacles_at(t + cfg.dt, people=True)
        nxt = integrate_arc(pose, v * cfg.dt, omega * cfg.dt)
        gap = obstacles.distance(nxt.x, nxt.y) if v != 0.0 else math.inf
        polite = v != 0.0 and _crowding(self.crowd, pose, nxt, r)
        self.crowded = self.crowded + cfg.dt if polite else 0.0
        if v != 0.0 and (
            # Too close, and closer than now: a step that moves away from the nearest obstacle
            # is always allowed, so the robot cannot get pinned where it stands.
            (gap < r + 0.02 and gap <= obstacles.distance(pose.x, pose.y))
            # The polite gap to people; after 6 s of waiting on it (a person who waits for
            # the robot in turn) only the hard margin above is kept.
            or (polite and self.crowded < 6.0)
        ):
            # Safety layer: refuse the translation, keep turning on the spot (always safe for
            # a round robot); replan after being blocked for a while.
            summary.safety_stops += 1
            # Pure pursuit cut a corner: follow the path's cells (all clear of obstacles by
            # the robot's radius and a margin) closely for the rest of the leg.
            if self.follower is not None:
                self.follower.lookahead = 0.15
            v = 0.0
            nxt = integrate_arc(pose, 0.0, omega * cfg.dt)
            self.blocked += cfg.dt
            if self.blocked > 2.0 and self.goal is not None:
                self.follower = self.plan_to(self.goal, t)
                summary.replans += 1
                self.blocked = 0.0
        else:
            self.blocked = 0.0
        static = self.obstacles_at(t + cfg.dt, people=False)
        summary.min_clearance = min(summary.min_clearance, static.distance(nxt.x, nxt.y))
        if self.world.people:
            gaps = np.hypot(self.crowd.xy[:, 0] - nxt.x, self.crowd.xy[:, 1] - nxt.y) - self.radii
            summary.min_person_gap = min(summary.min_person_gap, float(gaps.min()))
        ds = v * cfg.dt
        dtheta = float(wrap_angle(nxt.theta - pose.theta))
        slip = self.world.slip_at(pose.x, pose.y)
        self.odo_cov.step(self.odo.pose.theta, ds, dtheta, slip)
        self.odo.step(ds, dtheta, slip)
        summary.distance += abs(ds)
        self.pose, self.v, self.omega = nxt, v, omega
        self.leg_time += cfg.dt

    def finish(self, duration: float) -> SimSummary:
        summary, pose, r = self.summary, self.pose, self.world.robot_radius
        summary.duration = duration
        est = self.world.start.compose(self.odo.pose)
        summary.final_error = math.hypot(est.x - pose.x, est.y - pose.y)
        summary.final_heading_error = abs(float(wrap_angle(est.theta - pose.theta)))
        if summary.min_clearance < r:
            raise ThrunmapError(
                f"Simulation in '{self.world.name}' brought the robot within "
                f"{summary.min_clearance:.3f} m of an obstacle (radius {r} m); this is a "
                "simulator bug, please report it."
            )
        return summary


class _OdometryCovariance:
    """The covariance of dead reckoning's random error, propagated step by step.

    The :class:`~thrunmap.sim.robot.Odometer`'s noise model: each wheel's measured travel is off
    by ``sigma * slip * sqrt(|travel|)`` (independent per wheel and step), so a step's forward
    travel and turn have variances ``(vl + vr) / 4`` and ``(vl + vr) / b^2`` and covariance
    ``(vr - vl) / (2 b)``; the pose covariance (x, y, heading, odom frame) is carried through
    the unicycle model to first order. The systematic errors (encoder scales, wheel base) are a
    bias of the run, not noise, and are not in it. Starts at 0: the odom frame starts where the
    robot is.
    """

    def __init__(self, model: OdometryModel, wheel_base: float) -> None:
        self.sigma = model.sigma
        self.base = wheel_base * (1 + model.base_error)  # the base the odometer divides by
        self.half = wheel_base / 2
        self.p = np.zeros((3, 3))

    def step(self, heading: float, ds: float, dtheta: float, slip: float) -> None:
        """Add one step of true travel ``ds`` and turn ``dtheta`` from ``heading`` (odom frame)."""
        if ds == 0.0 and dtheta == 0.0:
            return
        s2 = (self.sigma * slip) ** 2
        vl, vr = s2 * abs(ds - dtheta * self.half), s2 * abs(ds + dtheta * self.half)
        b = self.base
        q = np.array(
            [[(vl + vr) / 4, (vr - vl) / (2 * b)], [(vr - vl) / (2 * b), (vl + vr) / b**2]]
        )
        mid = heading + dtheta / 2
        c, s = math.cos(mid), math.sin(mid)
        f = np.array([[1.0, 0.0, -ds * s], [0.0, 1.0, ds * c], [0.0, 0.0, 1.0]])
        g = np.array([[c, -ds * s / 2], [s, ds * c / 2], [0.0, 1.0]])
        self.p = f @ self.p @ f.T + g @ q @ g.T

    def pose_variance(self) -> tuple[float, float, float]:
        """Variances of x, y (m^2) and heading (rad^2) of the dead-reckoned pose."""
        return float(self.p[0, 0]), float(self.p[1, 1]), float(self.p[2, 2])

    def twist_variance(self, v: float, omega: float, period: float) -> tuple[float, float]:
        """Variances of speed and turn rate as the encoders measure them over ``period`` s."""
        s2 = self.sigma**2
        travel = abs(v - omega * self.half) * period + abs(v + omega * self.half) * period
        return s2 * travel / (4 * period**2), s2 * travel / (self.base**2 * period**2)
