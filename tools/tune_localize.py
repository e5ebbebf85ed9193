"""Choose localize's gains on training worlds (procedural offices), never the evaluation worlds.

Simulates one run per office seed with sonar and laser, localizes each with every combination
of the gains on a small grid per sensor, and prints a table of the mean position error (ATE
RMSE) over the runs, best first. ``make tune-localize`` runs it; docs/localization.md records
the result and the defaults in thrunmap/localization.py follow it.

    python tools/tune_localize.py [--seeds 0,1,2,3] [--duration 300] [--out results/tune]
        [--sensors network,laser]
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

from thrunmap.mapping.localization import LocalizeOptions
from thrunmap.pipeline import LocalizeJob, localize_log, simulate_to_log
from thrunmap.sim.simulator import SimConfig
from thrunmap.sim.sonar import LaserModel

# The laser's points matcher uses a4 alone (the walls' heading); a1 and a3 weigh the grid
# matcher's terms.
GRIDS = {
    "network": {"a1": (40.0, 200.0, 1000.0), "a3": (0.0, 0.3, 1.0), "a4": (1.0, 3.0)},
    "laser": {"a4": (0.0, 0.1, 0.3, 1.0, 3.0, 10.0)},
}


def _simulate(args: tuple[int, float, Path]) -> Path:
    seed, duration, folder = args
    log = folder / f"office{seed}.mcap"
    if not log.exists():
        config = SimConfig(seed=seed, duration=duration, laser=LaserModel())
        simulate_to_log(f"office:{seed}", log, config)
    return log


def _run(args: tuple[Path, str, dict[str, float], Path]) -> tuple[str, dict[str, float], float]:
    log, sensor, gains, folder = args
    job = LocalizeJob(
        sensor=sensor,
        score=False,
        force=True,
        options=replace(LocalizeOptions.tuned(sensor), **gains),
    )
    name = "_".join(f"{k}{v:g}" for k, v in gains.items())
    out = folder / f"{log.stem}_{sensor}_{name}"
    report = localize_log(log, out, job).as_dict()
    return sensor, gains, float(report["localized"]["ate_rmse"])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0,1,2,3")
    parser.add_argument("--duration", type=float, default=300.0)
    parser.add_argument("--out", type=Path, default=Path("results/tune_localize"))
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument(
        "--sensors", default=",".join(GRIDS), help="Comma-separated: network, laser."
    )
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    sensors = args.sensors.split(",")
    unknown = sorted(set(sensors) - set(GRIDS))
    if unknown:
        parser.error(f"unknown sensor {unknown[0]!r} in --sensors; choose from {', '.join(GRIDS)}")
    args.out.mkdir(parents=True, exist_ok=True)
    with ProcessPoolExecutor(args.jobs) as pool:
        logs = list(pool.map(_simulate, [(s, args.duration, args.out) for s in seeds]))
        work = [
            (log, sensor, dict(zip(grid, values, strict=True)), args.out)
            for sensor, grid in GRIDS.items()
            if sensor in sensors
            for values in itertools.product(*grid.values())
            for log in logs
        ]
        results = list(pool.map(_run, work))
    table: dict[tuple[str, str], list[float]] = {}
    for sensor, gains, ate in results:
        table.setdefault((sensor, json.dumps(gains, sort_keys=True)), []).append(ate)
    rows = sorted(table.items(), key=lambda kv: (kv[0][0], sum(kv[1]) / len(kv[1])))
    print("| sensor | gains | mean ATE RMSE (m) | worst run (m) |")
    print("|---|---|---|---|")
    for (sensor, gains), ates in rows:
        print(f"| {sensor} | {gains} | {sum(ates) / len(ates):.3f} | {max(ates):.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
