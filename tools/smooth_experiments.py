"""The smoothing experiments of docs/localization.md (``make smooth-experiments``).

Forward tracking against smoothing (``localize --smooth``: the pose graph with loop closures)
on the runs of the localization experiments:

- the loop (the 60 x 20 m corridor loop), one tour per seed, laser and sonar: position error
  RMSE, maximum and final, and whether the run is consistent (no pose off by 0.2 m with the
  laser, 0.5 m with sonar: [Thr98]'s criterion of a usable map);
- map1, 15 minutes of driving per seed, sonar.

Writes OUT/smooth.md (tables) and OUT/smooth.json; the logs and runs stay in OUT/runs (the
logs are those of ``make localize-experiments``, shared when both run into one folder).

    python tools/smooth_experiments.py [--out results] [--jobs 2]
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from localize_experiments import LOOP_SEEDS, MAP1_SEEDS, _simulate

from thrunmap.pipeline import LocalizeJob, localize_log

CONSISTENT = {"laser": 0.2, "network": 0.5}


def _one(args: tuple[str, int, str, Path]) -> dict[str, Any]:
    world, seed, sensor, runs = args
    log = runs / f"{world}_s{seed}.mcap"
    run = localize_log(
        log,
        runs / f"{log.stem}_{sensor}_smooth",
        LocalizeJob(sensor=sensor, force=True, smooth=True),
    )
    report = run.as_dict()
    return {
        "world": world,
        "seed": seed,
        "sensor": sensor,
        "forward": report["forward"],
        "smoothed": report["localized"],
        "dead_reckoning": report["dead_reckoning"],
        "smoothing": report["smoothing"],
        "map_accuracy": (report["map_score"] or {}).get("accuracy"),
        "forward_map_accuracy": (report["forward_map_score"] or {}).get("accuracy"),
        "smooth_seconds": run.smooth_seconds,
    }


def _table(rows: list[dict[str, Any]], title: str) -> list[str]:
    out = [
        f"### {title}",
        "",
        "| sensor | seed | forward ATE / max (m) | smoothed ATE / max / final (m) | closures "
        "accepted / matched | map accuracy forward / smoothed | consistent forward / smoothed |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        f, s, sm = r["forward"], r["smoothed"], r["smoothing"]
        limit = CONSISTENT.get(r["sensor"], 0.5)
        out.append(
            f"| {r['sensor']} | {r['seed']} | {f['ate_rmse']:.3f} / {f['max_position']:.3f} | "
            f"{s['ate_rmse']:.3f} / {s['max_position']:.3f} / {s['final_position']:.3f} | "
            f"{sm['closures_accepted']} / {sm['closures_matched']} | "
            f"{r['forward_map_accuracy']:.3f} / {r['map_accuracy']:.3f} | "
            f"{'yes' if f['max_position'] < limit else 'no'} / "
            f"{'yes' if s['max_position'] < limit else 'no'} |"
        )
    return [*out, ""]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results"))
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    runs = args.out / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    work = [("loop", s, sensor, runs) for sensor in ("laser", "network") for s in LOOP_SEEDS]
    work += [("map1", s, "network", runs) for s in MAP1_SEEDS]
    with ProcessPoolExecutor(args.jobs) as pool:
        list(pool.map(_simulate, sorted({(w, s, runs) for w, s, _, _ in work})))
        rows = list(pool.map(_one, work))
    lines = ["# Smoothing: forward tracking against the pose graph", ""]
    lines += _table([r for r in rows if r["world"] == "loop"], "The loop, one tour")
    lines += _table([r for r in rows if r["world"] == "map1"], "map1, 15 minutes, 24 sonars")
    text = "\n".join(lines)
    (args.out / "smooth.md").write_text(text)
    (args.out / "smooth.json").write_text(json.dumps(rows, indent=2, sort_keys=True) + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
