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
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

from thrunmap.mapping.localization import LocalizeOptions
from thrunmap.pipeline import LocalizeJob, localize_log, simulate_to_log
from thrunmap.sim.simulator import SimConfig
from thrunmap.sim.sonar import LaserModel

# The laser's points matcher uses a4 alone (the walls' heading). The sonar's wall reward: its
# gain a4 and the Gaussian's scale in degrees (None: the paper's phi); a1 200 and a3 0.3 were
# chosen on a grid of a1 (40, 200, 1000), a3 (0, 0.3, 1) and a4 (1, 3) with the paper's phi
# (docs/localization.md, "The gains").
GRIDS: dict[str, dict[str, tuple[float | None, ...]]] = {
    "network": {"a4": (3.0, 10.0, 30.0), "wall_scale_deg": (None, 3.0, 5.0, 8.0)},
    "laser": {"a4": (0.0, 0.1, 0.3, 1.0, 3.0, 10.0)},
}


def _simulate(args: tuple[int, float, Path]) -> Path:
    seed, duration, folder = args
    log = folder / f"office{seed}.mcap"
    if not log.exists():
        config = SimConfig(seed=seed, duration=duration, laser=LaserModel())
        simulate_to_log(f"office:{seed}", log, config)
    return log


def _run(
    args: tuple[Path, str, dict[str, float | None], Path],
) -> tuple[str, dict[str, float | None], float]:
    log, sensor, gains, folder = args
    changes: dict[str, float | None] = {k: v for k, v in gains.items() if k != "wall_scale_deg"}
    if "wall_scale_deg" in gains:
        deg = gains["wall_scale_deg"]
        changes["wall_scale"] = None if deg is None else math.radians(deg)
    job = LocalizeJob(
        sensor=sensor,
        score=False,
        force=True,
        options=replace(LocalizeOptions.tuned(sensor), **changes),
    )
    name = "_".join(f"{k}{'paper' if v is None else f'{v:g}'}" for k, v in gains.items())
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
    table: dict[tuple[str, str], list[float]] = {}  # (sensor, gains as JSON) -> ATE per run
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
