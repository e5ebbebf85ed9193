"""Re-planning cost inside the mapping loop: every value-function update of two simulated runs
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

from thrunmap.exploration import MappingDriver
from thrunmap.pipeline.explore import (
    DriveOptions,
    PlannerSummary,
    TruthWatch,
    make_driver,
    write_driver_outputs,
)
from thrunmap.sim.simulator import SimConfig, run_simulation
from thrunmap.sim.world import world_variant
from thrunmap.sim.worlds import load_world


def _run(
    world_name: str, doors: str, options: DriveOptions, duration: float
) -> tuple[TruthWatch, float]:
    world = world_variant(load_world(world_name), doors=doors)
    config = SimConfig(seed=1, duration=duration)
    watch = TruthWatch(world, make_driver(world, config, options))
    t0 = time.perf_counter()
    run_simulation(world, config, lambda rec: None, driver=watch)
    return watch, time.perf_counter() - t0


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


def main() -> int:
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
