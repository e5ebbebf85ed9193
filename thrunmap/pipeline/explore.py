"""The mapping robot's stages (``thrunmap explore`` and ``thrunmap navigate``).

A driver that maps as it goes, its evaluation against the world's ground truth, its report and its
files.

The drivers (:mod:`thrunmap.exploration`) see only what a robot would; everything that
needs the truth (the free C-space it should cover, the doors, its true poses) is here, in
:class:`TruthWatch`, which sits between the simulator and the driver and reads the driver's map
and poses after every record.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ..errors import ThrunmapError
from ..exploration import (
    ExploreDriver,
    GoalDriver,
    MappingDriver,
    PlannerCost,
    init_log_odds,
)
from ..geometry import Pose
from ..io.records import OdomRecord, Record
from ..sensing.network import SonarNetwork
from ..sim.raster import cspace_grid, reachable_free, world_grid_spec
from ..sim.simulator import SimConfig
from ..sim.world import World
from ._files import refuse_other_world
from .grid import GAMMA, RESOLUTION

__all__ = [
    "DoorWatch",
    "DriveOptions",
    "DriverReport",
    "PlannerSummary",
    "PositionError",
    "TruthWatch",
    "driver_report",
    "make_driver",
    "write_driver_outputs",
]

Cells = tuple[NDArray[np.intp], NDArray[np.intp]]


@dataclass(frozen=True)
class DriveOptions:
    """How a mapping robot drives itself (``thrunmap explore`` or ``thrunmap navigate``).

    Attributes
    ----------
    mode : {"explore", "goal"}
        Explore until nothing is left, or navigate to ``goal``.
    goal : tuple of (float, float), or None
        The goal of ``mode="goal"``, the robot's map frame, metres. The map frame is the
        world frame: the robot is told its start pose in the world.
    poses : {"truth", "estimated"}
        Map at the true poses, or at the poses the robot tracks itself.
    gamma : float
        Decay of the robot's map per scan, in (0, 1].
    resolution : float
        Cell size of the robot's map, metres.
    init_map : Path, optional
        A map folder to start from instead of an empty map.
    compare_planners : bool
        Also time the other ways of re-planning beside the one the robot uses.
    integration : str or None
        How the robot's map folds scans in: "walls" (free evidence held back and stopped at
        walls the map holds) or "paper" ([Thr98] eq. 1). None: "walls" when exploring,
        "paper" when navigating (a door that opens must clear from the map; the walls
        integration stops the free evidence at the door cells the sonar's wide cone first
        called occupied).
    model : Path, optional
        The sonar network the robot interprets its scans with (a ``train-net`` model for
        the simulated ring); default the shipped one.
    """

    mode: Literal["explore", "goal"] = "explore"
    goal: tuple[float, float] | None = None
    poses: Literal["truth", "estimated"] = "truth"
    gamma: float = GAMMA
    resolution: float = RESOLUTION
    init_map: Path | None = None
    compare_planners: bool = False
    integration: str | None = None
    model: Path | None = None


def make_driver(world: World, config: SimConfig, options: DriveOptions) -> MappingDriver:
    """Make a mapping driver for ``world`` ([Thr98] section 2.5).

    Its map covers the world's extent (the only thing it is told of the world besides its start
    pose) and it interprets the ring the config simulates. The start and the goal are checked
    against the world's ground truth, with one-line errors; the driver itself never sees it.

    Parameters
    ----------
    world : World
        The world the run is simulated in.
    config : SimConfig
        The run's settings; ``config.sonar`` must be set (the robot maps with the sonar).
    options : DriveOptions
        Exploring or navigating, and how.

    Returns
    -------
    MappingDriver
        An :class:`ExploreDriver` or a :class:`GoalDriver`; wrap it in :class:`TruthWatch` to
        evaluate the run.

    Raises
    ------
    ThrunmapError
        No sonar; no free space at the start; a goal missing, outside the world, in an
        obstacle or unreachable; an initial map that does not fit the robot's grid.
    """
    from ..io.maps import read_map

    if config.sonar is None:
        raise ThrunmapError("A mapping robot maps with the sonar; leave out --no-sonar.")
    spec = world_grid_spec(world, options.resolution)
    # Input checks only: the driver itself never sees this mask's source.
    free = reachable_free(world, spec)
    start = world.start
    if free.sum() < 10:
        raise ThrunmapError(
            f"World '{world.name}': the robot (radius {world.robot_radius:g} m) has no free "
            f"space around its start ({start.x:g}, {start.y:g}); move robot.start into the open."
        )
    init = None
    if options.init_map is not None:
        data = read_map(options.init_map)
        refuse_other_world(data, world.name, options.init_map)
        init = init_log_odds(data, spec)
    net = SonarNetwork.load(options.model, count=config.sonar.count, resolution=options.resolution)
    common: dict[str, Any] = {
        "start": start,
        "poses": options.poses,
        "gamma": options.gamma,
        "init": init,
        "compare_planners": options.compare_planners,
        "radius": world.robot_radius,
        "integration": options.integration or ("paper" if options.mode == "goal" else "walls"),
    }
    if options.mode == "goal":
        if options.goal is None:
            raise ThrunmapError("Point-to-point navigation needs a goal (--goal X,Y).")
        gx, gy = options.goal
        r, c = spec.cell_from_point(gx, gy)
        if not spec.contains(r, c):
            x0, y0, x1, y1 = world.bounds()
            raise ThrunmapError(
                f"Goal ({gx:g}, {gy:g}) is outside world '{world.name}' "
                f"(x {x0:g}..{x1:g}, y {y0:g}..{y1:g})."
            )
        if not free[r, c]:
            blocked = cspace_grid(world, spec)[r, c]
            rr, cc = np.nonzero(free)
            k = int(np.argmin((rr - r) ** 2 + (cc - c) ** 2))
            nx, ny = spec.point_from_cell(int(rr[k]), int(cc[k]))
            why = (
                "is in an obstacle (or closer to one than the robot's radius)"
                if blocked
                else "cannot be reached from the start"
            )
            raise ThrunmapError(
                f"Goal ({gx:g}, {gy:g}) {why}; the nearest reachable point is ({nx:.2f}, {ny:.2f})."
            )
        driver: MappingDriver = GoalDriver(spec, net, (gx, gy), **common)
    else:
        # The robot is told the extent of the region to explore (its map's extent less the
        # margin): the cells beyond the outer wall are not worth a trip.
        x0, y0, x1, y1 = world.bounds()
        cx, cy = spec.cell_centres()
        area = (cx >= x0) & (cx <= x1) & (cy >= y0) & (cy <= y1)
        driver = ExploreDriver(spec, net, area=area, **common)
    driver.model_file = None if options.model is None else str(options.model)
    return driver


class TruthWatch:
    """A mapping driver as the simulator drives it, watched against the world's ground truth.

    It is the simulator's driver (it forwards every call to ``driver``) and after each one reads
    what the driver exposes, its map and its poses: the free C-space its map has explored at
    every value-function update, its true pose at every scan it integrated, and each door's
    cells in its map at every scan.

    Parameters
    ----------
    world : World
        The world the run is simulated in (its ground truth).
    driver : MappingDriver
        The driver to watch, from :func:`make_driver`.

    Attributes
    ----------
    free : (H, W) ndarray of bool
        The free C-space reachable from the start, on the driver's grid.
    door_cells : dict of str to tuple of ((N,) ndarray of intp, (N,) ndarray of intp)
        ``door0``, ``door1``, ...: the driver's cells each door's line crosses.
    free_seen : list of int
        At each of the driver's value-function updates (``driver.stats.coverage``), the cells
        of ``free`` its map had explored.
    truths : list of Pose
        The true pose (world frame) at each scan the driver integrated.
    doors : dict of str to list of (int, float, float, bool)
        Per door, at each integrated scan: the scan's number (from 1), the smallest and
        largest probability of occupancy of its cells in the robot's map, and whether the map
        shuts them off for the planner.
    max_detour, leg_timeout, handoff
        The driver's (the members of :class:`thrunmap.sim.simulator.Driver`).
    """

    def __init__(self, world: World, driver: MappingDriver) -> None:
        self.world, self.driver = world, driver
        self.max_detour: tuple[float, float] | None = driver.max_detour
        self.leg_timeout: float = driver.leg_timeout
        self.handoff: float = driver.handoff
        spec = driver.grid.spec
        self.free = reachable_free(world, spec)
        self.door_cells: dict[str, Cells] = {}
        for i, door in enumerate(world.doors):
            n = max(2, math.ceil(math.dist(door.a, door.b) / (spec.resolution / 4)))
            xs = np.linspace(door.a[0], door.b[0], n)
            ys = np.linspace(door.a[1], door.b[1], n)
            cells = sorted(
                {driver.cell_of(float(x), float(y)) for x, y in zip(xs, ys, strict=True)}
            )
            rows = np.array([rc[0] for rc in cells], dtype=np.intp)
            cols = np.array([rc[1] for rc in cells], dtype=np.intp)
            self.door_cells[f"door{i}"] = (rows, cols)
        self.free_seen: list[int] = []
        self.truths: list[Pose] = []
        self.doors: dict[str, list[tuple[int, float, float, bool]]] = {}
        self._truth: Pose | None = None

    def observe(self, record: Record) -> None:
        """Pass ``record`` to the driver, then note what changed in its map.

        Parameters
        ----------
        record : Record
            A record of the run, in time order.
        """
        if isinstance(record, OdomRecord) and record.source == "truth":
            self._truth = record.pose
        d = self.driver
        before = d.stats.scans
        d.observe(record)
        if d.stats.scans > before:
            assert self._truth is not None  # the driver integrates a scan only after a pose
            self.truths.append(self._truth)
            # The probabilities only where there are doors to read them at.
            p = d.grid.probabilities if self.door_cells else None
            for name, cells in self.door_cells.items():
                assert p is not None
                v = p[cells]
                entry = (d.stats.scans, float(v.min()), float(v.max()), d.closed_for_planner(cells))
                self.doors.setdefault(name, []).append(entry)
        self._note_coverage()

    def next_goal(self, pose: Pose, t: float) -> tuple[float, float] | None:
        """Ask the driver for its next goal (see :meth:`MappingDriver.next_goal`).

        Parameters
        ----------
        pose : Pose
            The robot's true pose, world frame.
        t : float
            Simulated time, seconds.

        Returns
        -------
        tuple of (float, float), or None
            The goal, world frame, metres; None when the run is over.
        """
        goal = self.driver.next_goal(pose, t)
        self._note_coverage()
        return goal

    def _note_coverage(self) -> None:
        """Record the free cells explored, once per value-function update the last call made."""
        # The map changes only when a scan is integrated, and an update follows the scan in
        # the same call: the map now is the map of every update that call made.
        updates = len(self.driver.stats.coverage)
        if updates > len(self.free_seen):
            seen = int((self.driver.grid.explored & self.free).sum())
            self.free_seen.extend([seen] * (updates - len(self.free_seen)))


@dataclass(frozen=True)
class PositionError:
    """How far the robot's own pose estimate was from the truth, over the scans it integrated.

    Attributes
    ----------
    rmse : float
        Root mean square of the position error, metres.
    max : float
        The largest position error, metres.
    final : float
        The position error at the last scan, metres.
    diverged : int
        Scans whose tracking search diverged (the prediction was used instead).
    """

    rmse: float
    max: float
    final: float
    diverged: int

    def as_dict(self) -> dict[str, Any]:
        """Return the errors as JSON values (keys as the field names)."""
        return {"rmse": self.rmse, "max": self.max, "final": self.final, "diverged": self.diverged}


@dataclass(frozen=True)
class PlannerSummary:
    """The cost of one way of re-planning, per value-function update.

    The first update, from scratch for every method, is left out. The figures are None when
    there was no update to summarise.

    Attributes
    ----------
    updates : int
        Updates summarised.
    backups_mean, backups_median, backups_max : float or None
        Bellman backups per update: mean, median, largest.
    seconds_mean, seconds_median, seconds_max : float or None
        Wall-clock seconds per update: mean, median, largest.
    """

    updates: int
    backups_mean: float | None = None
    backups_median: float | None = None
    backups_max: float | None = None
    seconds_mean: float | None = None
    seconds_median: float | None = None
    seconds_max: float | None = None

    @classmethod
    def of(cls, cost: PlannerCost) -> PlannerSummary:
        """Summarise ``cost`` (see :meth:`PlannerCost.summary`).

        Parameters
        ----------
        cost : PlannerCost
            One way of re-planning's recorded backups and seconds per update.

        Returns
        -------
        PlannerSummary
            Its figures, or ``updates=0`` and None figures when there was no update.
        """
        figures = cost.summary()
        if not figures["updates"]:
            return cls(updates=0)
        return cls(
            updates=int(figures["updates"]),
            backups_mean=figures["backups_mean"],
            backups_median=figures["backups_median"],
            backups_max=figures["backups_max"],
            seconds_mean=figures["seconds_mean"],
            seconds_median=figures["seconds_median"],
            seconds_max=figures["seconds_max"],
        )

    def as_dict(self) -> dict[str, Any]:
        """Return the figures as JSON values: ``updates`` only when there were none."""
        if not self.updates:
            return {"updates": 0}
        return {
            "updates": self.updates,
            "backups_mean": self.backups_mean,
            "backups_median": self.backups_median,
            "backups_max": self.backups_max,
            "seconds_mean": self.seconds_mean,
            "seconds_median": self.seconds_median,
            "seconds_max": self.seconds_max,
        }


@dataclass(frozen=True)
class DoorWatch:
    """One door of the world as the robot's map saw it.

    Scans are numbered from 1, counted among those the driver integrated; None where it never
    happened.

    Attributes
    ----------
    open_at_start : bool
        Whether the door was open at time 0.
    first_within_3m_scan : int or None
        The first scan at which the robot was within 3 m of the door's centre.
    first_cell_occupied_scan : int or None
        The first scan at which one of the door's cells in the map reached the threshold
        probability of occupancy.
    closed_in_map_scan : int or None
        The first scan at which the map shut the door off for the planner.
    all_cells_occupied_scan : int or None
        The first scan at which every one of the door's cells reached the threshold.
    final_min_p, final_max_p : float or None
        The smallest and largest probability of occupancy of the door's cells at the last scan.
    """

    open_at_start: bool
    first_within_3m_scan: int | None
    first_cell_occupied_scan: int | None
    closed_in_map_scan: int | None
    all_cells_occupied_scan: int | None
    final_min_p: float | None
    final_max_p: float | None

    def as_dict(self) -> dict[str, Any]:
        """Return the door's figures as JSON values (keys as the field names)."""
        return {
            "open_at_start": self.open_at_start,
            "first_within_3m_scan": self.first_within_3m_scan,
            "first_cell_occupied_scan": self.first_cell_occupied_scan,
            "closed_in_map_scan": self.closed_in_map_scan,
            "all_cells_occupied_scan": self.all_cells_occupied_scan,
            "final_min_p": self.final_min_p,
            "final_max_p": self.final_max_p,
        }


@dataclass(frozen=True)
class DriverReport:
    """What a mapping run did, against the ground truth.

    The "exploration" or "navigation" part of ``thrunmap explore`` and ``thrunmap navigate``.

    Attributes
    ----------
    mode : str
        "explore" or "goal".
    poses : str
        Where the robot mapped: "truth" or "estimated".
    gamma : float
        Decay of the robot's map per scan.
    coverage : float
        Share of the free C-space (reachable from the start) the robot's map explored, 0..1.
    coverage_reached_at : dict of str to float or None
        ``"50%"``, ``"90%"``, ``"99%"``: simulated seconds at which the coverage first reached
        that share (None if it never did).
    coverage_series : tuple of (float, float)
        Per value-function update: simulated seconds (rounded to 0.01) and the coverage
        (rounded to 1e-5).
    finished : bool
        Nothing left to explore, or the goal reached (or found unreachable).
    goals, holds : int
        Goals chosen (navigating: legs), and times the robot held still to look.
    value_updates, backups, cells_reset : int
        Value-function updates, their Bellman backups and the cells reset.
    scans : int
        Scans the robot integrated.
    goal : tuple of (float, float), or None
        Navigating, the goal, map frame, metres; None exploring.
    reached, unreachable : bool or None
        Navigating, whether the robot got there and whether its map showed no way there;
        None exploring.
    position_error : PositionError or None
        With estimated poses, the error of the robot's own pose estimate.
    planner : dict of str to PlannerSummary
        With compared planners, the cost of each way of re-planning; empty otherwise.
    doors : dict of str to DoorWatch
        ``door0``, ``door1``, ...: each door of the world; empty without doors.
    model : str or None
        The network model file given (``--model``); None for the shipped one.
    """

    mode: str
    poses: str
    gamma: float
    coverage: float
    coverage_reached_at: dict[str, float | None]
    coverage_series: tuple[tuple[float, float], ...]
    finished: bool
    goals: int
    holds: int
    value_updates: int
    backups: int
    cells_reset: int
    scans: int
    goal: tuple[float, float] | None = None
    reached: bool | None = None
    unreachable: bool | None = None
    position_error: PositionError | None = None
    planner: dict[str, PlannerSummary] = field(default_factory=dict)
    doors: dict[str, DoorWatch] = field(default_factory=dict)
    model: str | None = None

    def as_dict(self) -> dict[str, Any]:
        """Return the report as JSON values.

        Keys are the field names; ``goal``, ``reached`` and ``unreachable`` only navigating,
        ``position_error``, ``planner``, ``doors`` and ``model`` only when there is one (nested
        dataclasses as their own dicts, tuples as lists).

        Returns
        -------
        dict of str to Any
            The report, ready for ``json.dumps``.
        """
        out: dict[str, Any] = {
            "mode": self.mode,
            "poses": self.poses,
            "gamma": self.gamma,
            "coverage": self.coverage,
            "coverage_reached_at": dict(self.coverage_reached_at),
            "coverage_series": [[t, f] for t, f in self.coverage_series],
            "finished": self.finished,
            "goals": self.goals,
            "holds": self.holds,
            "value_updates": self.value_updates,
            "backups": self.backups,
            "cells_reset": self.cells_reset,
            "scans": self.scans,
        }
        if self.goal is not None:
            out["goal"] = list(self.goal)
            out["reached"] = self.reached
            out["unreachable"] = self.unreachable
        if self.position_error is not None:
            out["position_error"] = self.position_error.as_dict()
        if self.planner:
            out["planner"] = {name: cost.as_dict() for name, cost in self.planner.items()}
        if self.doors:
            out["doors"] = {name: door.as_dict() for name, door in self.doors.items()}
        if self.model is not None:
            out["model"] = self.model
        return out


def driver_report(watch: TruthWatch, threshold: float = 0.5) -> DriverReport:
    """Sum up what a mapping run did, against the ground truth.

    Parameters
    ----------
    watch : TruthWatch
        The watched driver, after the run.
    threshold : float
        Probability of occupancy at which a door's cell counts as occupied.

    Returns
    -------
    DriverReport
        The coverage of the free C-space over time, the planning counts; navigating, the goal
        and whether it was reached; with estimated poses, the position error; with compared
        planners, their costs; with doors, when the map learnt each.
    """
    driver = watch.driver
    free = watch.free
    total = max(int(free.sum()), 1)
    covered = int((driver.grid.explored & free).sum())
    s = driver.stats
    series = [(t, n / total) for (t, _), n in zip(s.coverage, watch.free_seen, strict=True)]
    reached: dict[str, float | None] = {}
    for share in (0.5, 0.9, 0.99):
        first = next((t for t, f in series if f >= share), None)
        reached[f"{round(share * 100)}%"] = first
    navigating = isinstance(driver, GoalDriver)
    truths = watch.truths
    position_error = None
    if driver.tracker is not None and truths:
        err = np.array(
            [math.hypot(e.x - t.x, e.y - t.y) for e, t in zip(s.estimates, truths, strict=True)]
        )
        position_error = PositionError(
            rmse=float(np.sqrt(np.mean(err**2))),
            max=float(err.max()),
            final=float(err[-1]),
            diverged=driver.tracker.result.diverged,
        )
    doors = {}
    for i, door in enumerate(watch.world.doors):
        history = watch.doors.get(f"door{i}", [])
        centre = ((door.a[0] + door.b[0]) / 2, (door.a[1] + door.b[1]) / 2)
        seen = next(
            (n + 1 for n, p in enumerate(truths) if math.dist((p.x, p.y), centre) < 3.0), None
        )
        doors[f"door{i}"] = DoorWatch(
            open_at_start=door.is_open(0.0),
            first_within_3m_scan=seen,
            first_cell_occupied_scan=next((n for n, _, hi, _ in history if hi >= threshold), None),
            closed_in_map_scan=next((n for n, _, _, cut in history if cut), None),
            all_cells_occupied_scan=next((n for n, lo, _, _ in history if lo >= threshold), None),
            final_min_p=history[-1][1] if history else None,
            final_max_p=history[-1][2] if history else None,
        )
    return DriverReport(
        mode="goal" if navigating else "explore",
        poses=driver.poses,
        gamma=driver.grid.gamma,
        coverage=covered / total,
        coverage_reached_at=reached,
        coverage_series=tuple((round(t, 2), round(f, 5)) for t, f in series),
        finished=s.finished,
        goals=s.goals,
        holds=s.holds,
        value_updates=s.updates,
        backups=s.backups,
        cells_reset=s.resets,
        scans=s.scans,
        goal=driver.goal if isinstance(driver, GoalDriver) else None,
        reached=driver.reached if isinstance(driver, GoalDriver) else None,
        unreachable=s.unreachable if navigating else None,
        position_error=position_error,
        planner={name: PlannerSummary.of(cost) for name, cost in s.planner.items()},
        doors=doors,
        model=driver.model_file,
    )


def write_driver_outputs(
    watch: TruthWatch,
    *,
    map_out: Path | None,
    png: Path | None,
    force: bool,
) -> None:
    """Write the robot's own map as a map folder, and the picture of [Thr98] Fig. 12.

    Parameters
    ----------
    watch : TruthWatch
        The watched driver, after the run.
    map_out : Path, optional
        A map folder to write (build-grid's files; ``--init-map`` reads it), with the path at
        the robot's own poses drawn on its picture.
    png : Path, optional
        The value function mid-run and the true (and, tracking itself, the estimated) path
        over the final map.
    force : bool
        Replace an existing ``map_out`` folder.
    """
    from ..render import atomic_save_image, render_exploration, render_map
    from ._files import write_map_folder

    driver = watch.driver
    driver.grid.flush()  # the free evidence still held back, before the map is written
    s = driver.stats
    true_xy = np.array([[p.x, p.y] for p in watch.truths]).reshape(-1, 2)
    est_xy = np.array([[p.x, p.y] for p in s.estimates]).reshape(-1, 2)
    if map_out is not None:
        metadata = {
            # The same bytes whichever command ran the robot (simulate --explore did).
            "source": "thrunmap simulate",
            "world": watch.world.name,
            "poses": driver.poses,
            "gamma": driver.grid.gamma,
            "scans": s.scans,
        }
        if driver.model_file is not None:
            metadata["model"] = driver.model_file
        picture = render_map(
            driver.grid.probabilities, driver.grid.explored, path_xy=est_xy, spec=driver.grid.spec
        )
        write_map_folder(map_out, driver.grid, metadata, picture, None, force=force)
    if png is not None:
        snap = driver.snapshots[len(driver.snapshots) // 3] if driver.snapshots else None
        atomic_save_image(
            render_exploration(
                snap,
                driver.grid.probabilities,
                driver.grid.explored,
                driver.grid.spec,
                true_xy=true_xy,
                est_xy=est_xy if driver.tracker is not None else None,
            ),
            png,
        )
