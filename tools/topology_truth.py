"""Score extract-topology on procedural office floors against their truth (`make topology-truth`).

For office:0 .. office:N-1 at each resolution: the ground-truth C-space's topology (default
options) against the floor's plan, with the definitions of thrunmap.evaluation.topology_truth
(tests/test_topology_truth.py checks the same on a few floors). Prints a Markdown table, then
the problems of the floors that have any.

    .venv/bin/python tools/topology_truth.py --seeds 40 --resolutions 0.10,0.15
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from thrunmap.evaluation.topology_truth import FloorCheck, check_floor
from thrunmap.sim.generator import office_plan


def row(resolution: float, checks: list[FloorCheck]) -> str:
    doors = sum(c.doors for c in checks)
    found = sum(c.doors_found for c in checks)
    multiple = sum(c.doors_multiple for c in checks)
    crossing = sum(len({i for i, _ in c.room_crossings}) for c in checks)
    cuts = sum(len({i for i, _ in c.corridor_cuts}) for c in checks)
    agree = sum(c.transforms_agree for c in checks)
    worst = max((t.worst_cells for c in checks for t in c.transforms), default=0.0)
    fused = sum(len(c.fused) for c in checks)
    recall = float(np.mean([c.recall for c in checks]))
    precision = float(np.mean([c.precision for c in checks]))
    regions = float(np.mean([c.topo.regions for c in checks]))
    rooms = float(np.mean([len(c.plan.rooms) + 1 for c in checks]))
    seconds = float(np.mean([c.seconds for c in checks]))
    clean = sum(not c.problems() for c in checks)
    return (
        f"| {resolution:.2f} m | {len(checks)} | {found} / {doors} ({found / doors:.1%}) | "
        f"{multiple} | {crossing} | {cuts} | {agree} / {len(checks)} | {worst:.2f} | {fused} | "
        f"{recall:.2%} | {precision:.2%} | {regions:.1f} ({rooms:.1f}) | {seconds:.3f} | "
        f"{clean} / {len(checks)} |"
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=40, help="floors office:0 .. office:N-1")
    parser.add_argument("--resolutions", default="0.10,0.15", help="comma-separated, metres")
    args = parser.parse_args()
    resolutions = [float(r) for r in args.resolutions.split(",")]
    t0 = time.perf_counter()
    results: dict[float, list[FloorCheck]] = {
        res: [check_floor(office_plan(seed), res) for seed in range(args.seeds)]
        for res in resolutions
    }
    print(
        f"extract-topology (default options) on the ground-truth C-space of office:0 .. "
        f"office:{args.seeds - 1} (tests/test_topology_truth.py has the definitions).\n"
    )
    print(
        "| resolution | floors | doors with exactly one line | doors with 2+ lines "
        "| lines crossing a room | corridor cuts | floors where all 5 transforms agree "
        "| worst matched critical point, cells | fused regions | room recall | room precision "
        "| regions per floor (rooms + corridors) "
        "| seconds per extraction | floors without a problem |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for res in resolutions:
        print(row(res, results[res]))
    problems = [p for res in resolutions for c in results[res] for p in c.problems()]
    if problems:
        print(f"\n{len(problems)} problems:\n")
        for p in problems:
            print(f"- {p}")
    print(f"\n{time.perf_counter() - t0:.0f} s in all.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
