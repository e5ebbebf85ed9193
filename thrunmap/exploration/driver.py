"""Autonomous exploration and point-to-point navigation ([Thr98] section 2.5).

Simulator
drivers that map as they go and move by steepest descent in a value function over their map.

A driver integrates every sonar scan into its own occupancy grid (the shipped network and
Bayes with decay), at the scan's true pose or at the pose its own position tracker
(:class:`thrunmap.localization.Tracker`, odometry + map matching + walls) estimates. Whenever the
simulator asks for the next goal it brings the value function up to date: V = 0 on the goal
cells (the unexplored cells worth a trip when exploring, the goal when navigating), the
cheapest cost to them from every other passable cell (a step into cell b costs ``step * (1 + k
P(occupied at b))``; explored cells with strong evidence of occupancy are impassable, grown by
the robot's radius). The paper finds it by value iteration with the selective reset and the
bounding box (:class:`thrunmap.planning.ValueIteration`); the robot finds the same values by
an exact search from scratch (:class:`thrunmap.planning.values.ExactValues`), far cheaper
on a map that changes everywhere at every scan. The next goal
is the point ``lookahead`` metres along the steepest descent from the robot's cell.

The robot acts on its belief: the goal is handed to the simulator as a point relative to the
robot (the same offset from the true pose as from the estimate). The simulator drives there on
its own ground-truth planner but refuses a leg whose true path is much longer than the
straight line (``max_detour``): that goal lies behind something the map has not seen yet.

The drivers know nothing of the world but its extent, their start pose and the records a robot
would have; their goals are in the robot's own map frame (anchored at the start pose it is
told). How well they did against the ground truth (coverage of the true free space, the doors,
the position error) is measured from outside, by :mod:`thrunmap.pipeline.explore`.
"""

from __future__ import annotations

import math
import time
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from ..errors import ThrunmapError
from ..geometry import GridSpec, Pose
from ..io.maps import MapData
from ..io.records import OdomRecord, Record, ScanRecord
from ..mapping.localization import LocalizeOptions, Tracker
from ..mapping.occupancy import occupancy_grid
from ..planning.grid import SweepStats, ValueIteration, descend_path
from ..planning.values import ExactValues
from ..sensing.network import SonarNetwork
from .records import ExplorationStats, PlannerCost, ValueSnapshot

# Scans the robot's own map holds a scan's free evidence back (6 s at 5 scans/s) with the
# "walls" integration, long enough for the walls around the robot to be seen, and metres from
# the robot within which free evidence goes in at once: the robot plans on its map and must
# see the space next to it.
EXPLORE_FREE_LAG = 30
EXPLORE_FREE_NEAR = 1.0

# The ways of keeping the value function up to date: the exact search from scratch
# (planning/values.py), and the paper's value iteration with the selective reset, with and
# without the bounding box, and from scratch with and without it.
PLANNERS = ("exact", "reset+box", "reset", "scratch+box", "scratch")

__all__ = [
    "PLANNERS",
    "MappingDriver",
    "init_log_odds",
]

PoseSource = Literal["truth", "estimated"]


def init_log_odds(data: MapData, spec: GridSpec) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Place an initial map (``--init-map``) on the driver's grid.

    The map must have the same resolution and cells on the same lattice; cells outside it
    start unexplored.

    Parameters
    ----------
    data : MapData
        The map folder's contents, map frame.
    spec : GridSpec
        The driver's grid, map frame, metres.

    Returns
    -------
    log_odds : (H, W) ndarray of float64
        Log-odds of occupancy on ``spec``'s cells (0 where the map has none).
    explored : (H, W) ndarray of bool
        The cells the map had explored.

    Raises
    ------
    ThrunmapError
        When the resolutions differ, the cells do not line up, or the map does not overlap
        ``spec``.
    """
    s = data.spec
    if abs(s.resolution - spec.resolution) > 1e-9:
        raise ThrunmapError(
            f"The initial map has {s.resolution:g} m cells but the robot maps at "
            f"{spec.resolution:g} m; pass --resolution {s.resolution:g} or rebuild the map."
        )
    dc = (s.origin_x - spec.origin_x) / spec.resolution
    dr = (s.origin_y - spec.origin_y) / spec.resolution
    if abs(dc - round(dc)) > 1e-6 or abs(dr - round(dr)) > 1e-6:
        raise ThrunmapError(
            "The initial map's cells do not line up with the world's grid; build it from a "
            "run in the same world (thrunmap simulate --map-out, or build-grid --poses truth)."
        )
    r0, c0 = round(dr), round(dc)
    log_odds = np.zeros(spec.shape)
    explored = np.zeros(spec.shape, dtype=bool)
    # Overlap of the two grids, in each one's cells.
    a0, a1 = max(0, r0), min(spec.rows, r0 + s.rows)
    b0, b1 = max(0, c0), min(spec.cols, c0 + s.cols)
    if a0 >= a1 or b0 >= b1:
        raise ThrunmapError("The initial map does not overlap the world; check its origin.")
    log_odds[a0:a1, b0:b1] = data.log_odds[a0 - r0 : a1 - r0, b0 - c0 : b1 - c0]
    explored[a0:a1, b0:b1] = data.explored[a0 - r0 : a1 - r0, b0 - c0 : b1 - c0]
    return log_odds, explored


class MappingDriver:
    """The part shared by exploring and navigating ([Thr98] section 2.5).

    The robot's own map, its pose, the value
    function kept up to date, and the choice of the next goal along its steepest descent.

    Subclasses say which cells are the value function's zeros (:meth:`_goals`) and what
    happens when no goal is left (:meth:`_done`). A driver is a simulator driver (it has the
    members of :class:`thrunmap.sim.simulator.Driver`) but imports nothing of the simulator.

    Parameters
    ----------
    spec : GridSpec
        The robot's map: cells, origin and resolution, map frame, metres.
    interpreter : SonarNetwork
        Turns each sonar scan into a local map.
    start : Pose
        The start pose the robot is told, map frame (where its position tracker begins).
    poses : {"truth", "estimated"}
        Integrate scans at the true poses, or at the poses its own tracker estimates.
    gamma : float
        Decay of the map's log-odds per scan, in (0, 1].
    occupied : float
        Probability from which an explored cell counts as occupied (doubtful).
    k : float
        Cost of occupancy: a step into cell b costs ``step * (1 + k P(occupied at b))``.
    lookahead : float
        Metres along the steepest descent to the next goal.
    block : float
        Log-odds from which an explored cell is an obstacle to the planner.
    doubt : float
        Extra step cost of a doubtful cell.
    radius : float
        Robot radius, metres: obstacles grow by it.
    init : tuple of ((H, W) ndarray of float64, (H, W) ndarray of bool), optional
        An initial map's log-odds and explored mask on ``spec`` (:func:`init_log_odds`).
    compare_planners : bool
        Also do every value-function update the other ways of :data:`PLANNERS` and time them.
    snapshot_every : int
        Keep the value function of every n-th update for the picture.
    replan_every : int
        Bring the value function up to date every n scans (0: only when a goal is due).
    integration : str
        How the robot's map folds scans in: "walls" or "paper"
        (:func:`thrunmap.mapping.occupancy.occupancy_grid`).
    free_lag : int
        Scans the "walls" integration holds a scan's free evidence back (beyond 1 m of the
        robot; 0: none held back).
    planner : str
        How the value function is kept up to date, one of :data:`PLANNERS`: "exact" (an
        exact search from scratch, :class:`thrunmap.planning.values.ExactValues`) or the
        paper's value iteration ("reset+box": the selective reset and the bounding box). All
        give the same values; they differ in cost.

    Attributes
    ----------
    grid : OccupancyGrid
        The robot's own map.
    stats : ExplorationStats
        What it did, as it knows it.
    snapshots : list of ValueSnapshot
        The value function now and then.
    tracker : Tracker or None
        Its position tracker, with ``poses="estimated"``.
    """

    # A leg is about 2 m: if it takes longer than this, the goal is dropped and a new one chosen.
    leg_timeout: float = 15.0
    # The simulator refuses a leg whose true path is longer than factor * straight + slack
    # (metres): the goal then lies behind something the robot's map has not seen.
    max_detour: tuple[float, float] | None = (2.0, 1.0)
    # Asked for a goal again at the instant of the last one: that leg was refused.
    refused_at_once = True
    # Metres of a leg left when the simulator asks for the next goal, at speed: the robot
    # replans as it goes instead of stopping every ``lookahead`` metres.
    handoff: float = 0.6
    # The network model file the driver's maker loaded, for the reports (None: the shipped one).
    model_file: str | None = None

    def __init__(
        self,
        spec: GridSpec,
        interpreter: SonarNetwork,
        *,
        start: Pose,
        poses: PoseSource = "truth",
        gamma: float = 0.9999,
        occupied: float = 0.5,
        k: float = 2.0,
        lookahead: float = 2.0,
        block: float = 40.0,
        doubt: float = 10.0,
        radius: float = 0.25,
        init: tuple[NDArray[np.float64], NDArray[np.bool_]] | None = None,
        compare_planners: bool = False,
        snapshot_every: int = 20,
        replan_every: int = 5,
        integration: str = "walls",
        free_lag: int = EXPLORE_FREE_LAG,
        planner: str = "exact",
    ) -> None:
        # The robot plans on its map as it goes: free evidence is held back only briefly.
        self.grid = occupancy_grid(
            spec,
            gamma=gamma,
            integration=integration,
            free_lag=free_lag,
            free_near=EXPLORE_FREE_NEAR if free_lag else 0.0,
        )
        if init is not None:
            self.grid.set_log_odds(*init)
        self.interpreter = interpreter
        self.occupied, self.k, self.lookahead = occupied, k, lookahead
        self.block, self.doubt = block, doubt
        reach = radius / spec.resolution
        n = math.floor(reach)
        offsets = np.arange(-n, n + 1)
        disc = np.hypot(*np.meshgrid(offsets, offsets)) <= reach
        self._disc = disc if disc.size > 1 else None
        self.unbans = 0
        self._seen_at_unban = -1
        self._obstacles = np.zeros(spec.shape, dtype=bool)
        self._traversed = np.zeros(spec.shape, dtype=bool)
        # The cells within half the robot's radius of its centre, and at least the centre's
        # cell and its four neighbours (the robot's body covered them): the trail is then
        # 4-connected, as the planner needs (it does not cut corners; a diagonal trail through
        # a doorway the map holds for closed would not connect).
        m = max(1, math.floor(0.5 * radius / spec.resolution))
        foot = np.arange(-m, m + 1)
        self._foot = np.hypot(*np.meshgrid(foot, foot)) <= m
        self.poses = poses
        self.true_pose: Pose | None = None
        self.estimate: Pose | None = None
        self._odom: Pose | None = None
        self.tracker: Tracker | None = None
        if poses == "estimated":
            self.tracker = Tracker(
                angles=np.arange(interpreter.count, dtype=np.float64)
                * (2 * math.pi / interpreter.count),
                max_range=interpreter.max_range,
                grid=self.grid,
                options=LocalizeOptions.tuned("sonar"),
                local_resolution=interpreter.grid.resolution,
                start=start,
            )
        if planner not in PLANNERS:
            raise ValueError(f"unknown planner {planner!r}; choose one of {PLANNERS}")
        self.vi: ValueIteration | ExactValues | None = None
        self.stats = ExplorationStats()
        self.compare_planners = compare_planners
        self.planner = planner
        # With compare_planners, the other ways kept between updates (the selective resets).
        self._shadows: dict[str, ValueIteration | ExactValues] = {}
        self.snapshot_every = snapshot_every
        self.replan_every = replan_every
        self.snapshots: list[ValueSnapshot] = []
        self._banned = np.zeros(spec.shape, dtype=bool)
        self._last: tuple[float, tuple[int, int], list[tuple[int, int]]] | None = None

    # -- mapping -------------------------------------------------------------------------

    def observe(self, record: Record) -> None:
        """Take in one record: odometry updates the pose, a sonar scan goes into the map.

        Odometry and the pose source update the pose, a sonar scan is
        integrated into the map (and now and then the value function is brought up to date).

        Parameters
        ----------
        record : Record
            A record of the run, in time order; only ``/odom``, the pose source and ``/sonar``
            are used.
        """
        if isinstance(record, OdomRecord):
            if record.source == "truth":
                self.true_pose = record.pose
            else:
                self._odom = record.pose
        elif isinstance(record, ScanRecord) and record.kind == "sonar":
            if self.true_pose is None:
                return
            local = self.interpreter.local_maps(record.ranges[None, :])[0]
            res = self.interpreter.grid.resolution
            if self.tracker is None:
                pose = self.true_pose
                self.grid.integrate(local, pose, local_resolution=res)
            else:
                pose = self.tracker.step(record.ranges, local, record.t, self._odom)
            self.estimate = pose
            # Where the robot has stood is free, whatever the sonar later says of it (a
            # doorway seen from inside a room looks closed): its footprint stays passable.
            self._stamp(self._traversed, self._foot, pose)
            s = self.stats
            s.scans += 1
            s.times.append(record.t)
            s.estimates.append(pose)
            if self.replan_every and s.scans % self.replan_every == 0 and not s.finished:
                # The value function is kept up to date at regular intervals, interleaved
                # with the map updates, not only when a goal is due.
                self._refresh(self.belief(self.true_pose), record.t)

    def closed_for_planner(self, cells: tuple[NDArray[np.intp], NDArray[np.intp]]) -> bool:
        """Tell whether the robot's map shuts ``cells`` off, as a closed door would.

        None of them is passable for the
        planner (each is an obstacle or within the robot's radius of one), as a closed door
        would be.

        Parameters
        ----------
        cells : tuple of ((N,) ndarray of intp, (N,) ndarray of intp)
            Rows and columns of the map's cells, N >= 1.

        Returns
        -------
        bool
            True when every one of ``cells`` is blocked.
        """
        rows, cols = cells
        m = 0 if self._disc is None else self._disc.shape[0] // 2
        r0, r1 = max(0, int(rows.min()) - m), int(rows.max()) + m + 1
        c0, c1 = max(0, int(cols.min()) - m), int(cols.max()) + m + 1
        g = self.grid
        blocked = g.explored[r0:r1, c0:c1] & (g.log_odds[r0:r1, c0:c1] >= self.block)
        if self._disc is not None:
            blocked = ndimage.binary_dilation(blocked, structure=self._disc)
        return bool(blocked[rows - r0, cols - c0].all())

    def belief(self, pose: Pose) -> Pose:
        """Return where the robot thinks it is.

        Parameters
        ----------
        pose : Pose
            The true pose, world frame.

        Returns
        -------
        Pose
            The pose in the robot's map frame: ``pose`` itself when mapping at true poses,
            else the last scan's estimate moved by the motion since.
        """
        if self.tracker is None or self.estimate is None or self.true_pose is None:
            return pose
        # The estimate is of the last scan; move it by the true motion since (the robot's
        # odometry over a fraction of a second: negligible error).
        return self.estimate.compose(pose.relative_to(self.true_pose))

    def _to_world(self, pose: Pose, target: tuple[float, float]) -> tuple[float, float]:
        """Return a map-frame goal as the point at the same offset from the true pose."""
        if self.tracker is None:
            return target
        rel = Pose(target[0], target[1], 0.0).relative_to(self.belief(pose))
        out = pose.compose(rel)
        return out.x, out.y

    # -- planning ------------------------------------------------------------------------

    def _goals(
        self,
        explored: NDArray[np.bool_],
        passable: NDArray[np.bool_],
        p: NDArray[np.float64],
    ) -> NDArray[np.bool_]:
        """Return the value function's zeros.

        From the map's explored cells, the passable cells and P(occupied) (``p``).
        """
        raise NotImplementedError

    def _done(self, *, reached: bool) -> None:
        self.stats.finished = True

    def planning_maps(self) -> tuple[NDArray[np.bool_], NDArray[np.bool_], NDArray[np.float64]]:
        """Return what the value function is computed over, from the map as it stands now.

        Returns
        -------
        passable : (H, W) ndarray of bool
            Cells the robot may occupy.
        goals : (H, W) ndarray of bool
            The value function's zeros.
        weight : (H, W) ndarray of float64
            Cost factor of entering each cell.
        """
        explored = self.grid.explored
        p = self.grid.probabilities
        # A cell is an obstacle to the planner only when the evidence for it is strong (its
        # log-odds above ``block``). Occupied cells with weaker evidence stay passable at a
        # high cost: a doorway the wide sonar cone saw only from the side looks occupied,
        # but with far less evidence than a wall, and the robot must go and look.
        log_odds = self.grid.log_odds
        doubtful = explored & (p >= self.occupied)
        blocked = explored & (log_odds >= self.block)
        self._obstacles = blocked
        if self._disc is not None:
            # The robot is a disc: cells closer to an obstacle than its radius are out too.
            blocked = ndimage.binary_dilation(blocked, structure=self._disc)
        passable = (~blocked | self._traversed) & ~self._banned
        goals = self._goals(explored, passable, p)
        weight = np.where(explored, 1.0 + self.k * p, 1.0) + np.where(doubtful, self.doubt, 0.0)
        return passable, goals, weight

    def _update(self, passable: NDArray[np.bool_], goals: NDArray[np.bool_], weight: Any) -> None:
        t0 = time.perf_counter()
        if self.vi is None:
            self.vi = self._planner(self.planner, passable, goals, weight)
            sweep: SweepStats = self.vi.solve()
        else:
            sweep = self.vi.update_map(passable, goals, weight)
        used = time.perf_counter() - t0
        s = self.stats
        s.updates += 1
        s.backups += sweep.backups
        s.resets += sweep.resets
        if not self.compare_planners:
            return
        # The same update the other ways, for the report: the exact search or the selective
        # reset with the box (whichever the robot does not use), the reset without the box,
        # and value iteration from scratch with and without the box. Their values must agree.
        s.planner.setdefault(self.planner, PlannerCost()).add(sweep, used)
        for name in PLANNERS:
            if name == self.planner:
                continue
            t0 = time.perf_counter()
            kept = self._shadows.get(name)
            if name.startswith("scratch") or kept is None:
                kept = self._planner(name, passable, goals, weight)
                cost = kept.solve()
                if not name.startswith("scratch"):
                    self._shadows[name] = kept
            else:
                cost = kept.update_map(passable, goals, weight)
            s.planner.setdefault(name, PlannerCost()).add(cost, time.perf_counter() - t0)
            if not np.allclose(kept.values, self.vi.values, rtol=0, atol=1e-6, equal_nan=True):
                raise AssertionError(
                    f"the value function by {name!r} disagrees with {self.planner!r}"
                )

    @staticmethod
    def _planner(
        name: str, passable: NDArray[np.bool_], goals: NDArray[np.bool_], weight: Any
    ) -> ValueIteration | ExactValues:
        """Return a fresh value function of the way ``name`` (one of :data:`PLANNERS`)."""
        if name == "exact":
            return ExactValues(passable, goals, weight=weight)
        return ValueIteration(passable, goals, weight=weight, bounding_box=name.endswith("+box"))

    def _stamp(self, mask: NDArray[np.bool_], disc: NDArray[np.bool_], pose: Pose) -> None:
        """Set ``mask`` on ``disc`` (odd-sized, centred) around ``pose``'s cell, clipped."""
        r, c = self.cell_of(pose.x, pose.y)
        n = disc.shape[0] // 2
        rows, cols = self.grid.spec.shape
        r0, r1, c0, c1 = max(0, r - n), min(rows, r + n + 1), max(0, c - n), min(cols, c + n + 1)
        mask[r0:r1, c0:c1] |= disc[r0 - r + n : r1 - r + n, c0 - c + n : c1 - c + n]

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        """Return the map cell ``(row, col)`` of the point ``(x, y)``, clipped to the grid.

        Parameters
        ----------
        x, y : float
            The point, map frame, metres.

        Returns
        -------
        tuple of (int, int)
            The cell's row and column, within the grid.
        """
        spec = self.grid.spec
        return (
            min(max(int(np.floor((y - spec.origin_y) / spec.resolution)), 0), spec.rows - 1),
            min(max(int(np.floor((x - spec.origin_x) / spec.resolution)), 0), spec.cols - 1),
        )

    def _unreached(self, pose: Pose, t: float) -> bool:
        """Tell whether the last goal was not reached (refused or timed out)."""
        if self._last is None:
            return False
        if self.refused_at_once and t == self._last[0]:
            # Asked again at the instant the goal was given: the leg was refused, however
            # near the goal (else a refused goal within reach would come back for ever).
            return True
        r, c = self._last[1]
        gx, gy = self.grid.spec.point_from_cell(r, c)
        return math.hypot(pose.x - gx, pose.y - gy) > 0.8

    def _leave_out(self, path: list[tuple[int, int]], suspect: NDArray[np.bool_]) -> bool:
        """Leave out suspect cells ``path`` crossed and those within 2 cells; True if any."""
        crossed = [(r, c) for r, c in path if suspect[r, c]]
        for r, c in crossed:
            window = (slice(max(0, r - 2), r + 3), slice(max(0, c - 2), c + 3))
            self._banned[window] |= suspect[window]
        return bool(crossed)

    def _on_unreached(self, cell: tuple[int, int], t: float, path: list[tuple[int, int]]) -> bool:
        """Decide what to do about an unreached goal (its way there was ``path``).

        True: hold still
        for a moment.

        The way crossed cells the map holds for occupied on weak evidence: they are, after
        all; those cells and the doubtful ones around them (a wall's next cells) become
        obstacles. A way over free cells only: the goal lies in something the map has not
        seen; its immediate neighbourhood is left out.
        """
        g = self.grid
        # Never the robot's trail (it has been there), unless nothing else is left to blame.
        trail = self._traversed
        doubtful = g.explored & (g.probabilities >= self.occupied) & ~self._banned & ~trail
        crossed = self._leave_out(path, doubtful)
        if not crossed:
            r, c = cell
            window = (slice(max(0, r - 1), r + 2), slice(max(0, c - 1), c + 2))
            fresh = ~self._banned[window] & ~trail[window]
            self._banned[window] |= fresh if fresh.any() else True
        return False

    def next_goal(self, pose: Pose, t: float) -> tuple[float, float] | None:
        """Return the next point to drive to.

        ``lookahead`` metres along the steepest descent of the
        value function from the robot's cell.

        Parameters
        ----------
        pose : Pose
            The robot's true pose, world frame (only its offset to the goal is used when the
            robot tracks itself).
        t : float
            Simulated time, seconds.

        Returns
        -------
        tuple of (float, float), or None
            The goal, world frame, metres (the point at the same offset from ``pose`` as
            the chosen point from the robot's belief); the robot's own position to hold
            still; None when the run is over.
        """
        me = self.belief(pose)
        if self._unreached(me, t):
            assert self._last is not None
            if self._on_unreached(self._last[1], t, self._last[2]):
                self._last = None
                self.stats.holds += 1
                return pose.x, pose.y
        if self._early_done(me):
            return None
        cell = self.cell_of(me.x, me.y)
        passable, weight = self._refresh(me, t)
        assert self.vi is not None
        s = self.stats
        seen = int(self.grid.explored.sum())
        if (
            not math.isfinite(self.vi.values[cell])
            and self._banned.any()
            and seen > self._seen_at_unban
        ):
            # Cut off, perhaps by cells left out after a refused leg that were not to blame
            # (a door on the way to a goal behind a wall): forget what was left out and try
            # again, as long as the map grew since the last time (so this ends).
            self.unbans += 1
            self._seen_at_unban = seen
            self._banned[:] = False
            passable, weight = self._refresh(me, t)
        if not math.isfinite(self.vi.values[cell]):
            self._done(reached=False)
            return None
        path = descend_path(self.vi.values, passable, cell, weight)
        if len(path) < 2:
            self._done(reached=True)
            return None
        steps = max(1, round(self.lookahead / self.grid.spec.resolution))
        target = path[min(len(path) - 1, steps)]
        self._last = (t, target, path[: steps + 1])
        s.goals += 1
        return self._to_world(pose, self.grid.spec.point_from_cell(*target))

    def _refresh(self, me: Pose, t: float) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
        """Bring the value function up to date; note coverage and now and then a snapshot."""
        cell = self.cell_of(me.x, me.y)
        passable, goals, weight = self.planning_maps()
        # Where the robot stands is free whatever the map's margins say: around it only the
        # obstacle cells themselves are out (else a robot close to a wall, in a doorway, would
        # find itself cut off).
        r, c = cell
        near = (slice(max(0, r - 2), r + 3), slice(max(0, c - 2), c + 3))
        passable[near] |= ~self._obstacles[near] & ~self._banned[near]
        passable[cell] = True
        self._update(passable, goals, weight)
        assert self.vi is not None
        s = self.stats
        s.coverage.append((t, int(self.grid.explored.sum())))
        if (s.updates - 1) % self.snapshot_every == 0:
            self.snapshots.append(ValueSnapshot(t, self.vi.values.astype(np.float32), me))
        return passable, weight

    def _early_done(self, me: Pose) -> bool:
        return False
