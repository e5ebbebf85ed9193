"""Exploration at building scale, and re-planning cost inside the mapping loop.

- campus (105 x 63 m, 15 cm cells) explored for one simulated hour: the share of its
  reachable free C-space explored, the wall time, and one value-function update on the
  robot's final map by the exact search (planning/values.py) against the paper's value
  iteration from scratch (goals: >= 95 % explored, <= 20 minutes of wall time); and what
  bounds the share: the floor explored per metre driven, the share of the distance driven
  between frontiers (10 s stretches that explored under 0.2 m^2 per metre), and the share the
  hour would reach at that rate at top speed, or without the travel at the run's pace.

Then every value-function update of two simulated runs
done five ways on the same map, the robot's exact search from scratch (planning/values.py),
the selective reset with and without the bounding box and value iteration from scratch with
and without it (the driver checks that all agree).

- exploring the door world (seed 1, doors open): V = 0 on every unexplored cell, so the zeros
  move with every scan and whole regions of V rise at once;
- navigating from a finished map of the door world to a goal beyond its door while the door is
  closed: one zero, small changes far from it, the case the paper's reset was made for.

[Thr98]: under 0.1 s typically after a reset, seconds from scratch (on 1990s hardware).
Prints milliseconds and backups per update, and each method's time as a ratio of the exact
search.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from thrunmap.exploration import MappingDriver
from thrunmap.io.records import OdomRecord
from thrunmap.pipeline.explore import (
    DriveOptions,
    PlannerSummary,
    TruthWatch,
    driver_report,
    make_driver,
    write_driver_outputs,
)
from thrunmap.planning.grid import ValueIteration
from thrunmap.planning.values import ExactValues
from thrunmap.sim.simulator import SimConfig, run_simulation
from thrunmap.sim.world import world_variant
from thrunmap.sim.worlds import load_world

TRAVEL = 0.2  # m^2 per metre: a 10 s stretch exploring less than this is travel
STRETCH = 10.0  # seconds


def _run(
    world_name: str,
    doors: str,
    options: DriveOptions,
    duration: float,
    path: list[tuple[float, float, float]] | None = None,
) -> tuple[TruthWatch, float]:
    world = world_variant(load_world(world_name), doors=doors)
    config = SimConfig(seed=1, duration=duration)
    watch = TruthWatch(world, make_driver(world, config, options))

    def sink(rec: object) -> None:
        if path is not None and isinstance(rec, OdomRecord) and rec.source == "truth":
            path.append((rec.t, rec.pose.x, rec.pose.y))

    t0 = time.perf_counter()
    run_simulation(world, config, sink, driver=watch)
    return watch, time.perf_counter() - t0


def _distance_split(
    path: list[tuple[float, float, float]],
    series: tuple[tuple[float, float], ...],
    area: float,
    duration: float,
    top_speed: float,
) -> None:
    """Print what bounds the coverage: floor explored per metre, and the travel's share."""
    t, x, y = (np.array(v) for v in zip(*path, strict=True))
    driven = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    cov = np.array(series)
    edges = np.arange(0.0, duration + STRETCH, STRETCH)
    explored = np.interp(edges, cov[:, 0], cov[:, 1]) * area
    moved = np.diff(np.interp(edges, t, driven))
    rate = np.diff(explored) / np.maximum(moved, 1e-9)
    per_metre = explored[-1] / driven[-1]
    busy = rate >= TRAVEL
    travel = float(moved[~busy].sum() / moved.sum())
    # Floor per metre over the stretches that explored: the rate without the travel.
    exploring = float(np.diff(explored)[busy].sum() / moved[busy].sum())
    print(
        f"  driven {driven[-1]:,.0f} m ({driven[-1] / duration:.2f} m/s); "
        f"{per_metre:.2f} m^2 explored per metre; {travel:.0%} of the distance between "
        f"frontiers (10 s stretches under {TRAVEL} m^2/m); {exploring:.2f} m^2/m where exploring"
    )
    print(
        f"  at that rate the hour at top speed ({top_speed} m/s) would explore "
        f"{min(1.0, per_metre * top_speed * duration / area):.0%}; without the travel, at the "
        f"run's pace, {min(1.0, exploring * driven[-1] / area):.0%}"
    )


def _report(title: str, driver: MappingDriver, seconds: float) -> None:
    costs = {name: PlannerSummary.of(c) for name, c in driver.stats.planner.items()}
    base = costs["exact"].seconds_mean
    assert base is not None
    print(f"{title}: {costs['reset+box'].updates} updates, run {seconds:.1f} s")
    for name, c in costs.items():
        assert c.seconds_mean is not None and c.seconds_max is not None
        print(
            f"  {name:12s} {c.seconds_mean * 1e3:7.2f} ms/update (max "
            f"{c.seconds_max * 1e3:6.1f})  {c.backups_mean:10,.0f} backups/update  "
            f"ratio {c.seconds_mean / base:5.2f}"
        )


def _campus() -> None:
    """Explore campus for a simulated hour, then time one update on its final map both ways."""
    path: list[tuple[float, float, float]] = []
    watch, seconds = _run("campus", "open", DriveOptions(), 3600.0, path)
    report = driver_report(watch)
    print(
        f"exploring campus for 3,600 simulated s: {report.coverage:.1%} of the reachable free "
        f"C-space, {seconds:.0f} s of wall time ({seconds / 3600.0:.3f} s per simulated s)"
    )
    for share in ("90%", "95%"):
        at = report.coverage_reached_at.get(share)
        print(f"  {share} reached at {'-' if at is None else f'{at:.0f} s'}")
    driver = watch.driver
    area = float(watch.free.sum()) * driver.grid.spec.resolution**2
    top = SimConfig(seed=1).limits.max_speed
    _distance_split(path, report.coverage_series, area, 3600.0, top)
    passable, goals, weight = driver.planning_maps()
    t0 = time.perf_counter()
    exact = ExactValues(passable, goals, weight=weight)
    exact.solve()
    t_exact = time.perf_counter() - t0
    t0 = time.perf_counter()
    paper = ValueIteration(passable, goals, weight=weight)
    sweeps = paper.solve()
    t_paper = time.perf_counter() - t0
    assert np.allclose(exact.values, paper.values, rtol=0, atol=1e-6, equal_nan=True)
    print(
        f"  one value-function update on the final map ({passable.size:,} cells): exact search "
        f"{t_exact * 1e3:.0f} ms, value iteration from scratch with the box {t_paper:.2f} s "
        f"({sweeps.sweeps} sweeps); ratio {t_exact / t_paper:.3f}"
    )


def main() -> int:
    _campus()
    explore, seconds = _run("door", "open", DriveOptions(compare_planners=True), 600.0)
    _report("exploring the door world", explore.driver, seconds)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "map"
        write_driver_outputs(explore, map_out=folder, png=None, force=False)
        goal = DriveOptions(mode="goal", goal=(3.0, 7.2), init_map=folder, compare_planners=True)
        navigate, seconds = _run("door", "closed", goal, 300.0)
    _report("navigating to (3, 7.2), door closed", navigate.driver, seconds)
    return 0


if __name__ == "__main__":
    sys.exit(main())
