"""The localization experiments of docs/localization.md (``make localize-experiments``).

- map1, 15 minutes of driving per seed, sonar: dead reckoning against localization, and the
  map scores of the localized map, the dead-reckoning map and the map built with true poses.
- loop (the 60 x 20 m corridor loop), one tour per seed, laser and sonar: how many runs end
  with a final position error under 0.5 m and a consistent map (no pose along the run off by
  0.5 m or more, so no wall of the map is displaced by a robot radius twice over), as [Thr98]
  counts 5 of 5 laser runs and 2 of 4 sonar runs. Beside it, the wall direction the tracker
  found and the largest error once the whole run is aligned on the truth by a rigid motion:
  what is left when the error of the frame (the wall direction's) is taken out.

- What each source contributes: map1 (seed 1, sonar) and the loop (seed 2, laser) localized
  with map matching or the wall term switched off.

Writes OUT/localize.md (tables) and OUT/localize.json; the runs stay in OUT/runs.

    python tools/localize_experiments.py [--out results] [--jobs 2] [--tables-only]
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path
from typing import Any

from thrunmap.mapping.localization import LocalizeOptions
from thrunmap.pipeline import (
    GridOptions,
    LocalizeJob,
    build_grid,
    localize_log,
    simulate_to_log,
)
from thrunmap.sim.simulator import SimConfig
from thrunmap.sim.sonar import LaserModel

MAP1_SEEDS = (1, 2, 3, 4)
LOOP_SEEDS = (1, 2, 3, 4, 5)
FINAL_OK = 0.5
CONSISTENT = 0.5


def _simulate(args: tuple[str, int, Path]) -> Path:
    world, seed, runs = args
    log = runs / f"{world}_s{seed}.mcap"
    if not log.exists():
        # map1: 15 minutes of the tour, sonar only; loop: one tour, sonar and laser.
        if world == "map1":
            config = SimConfig(seed=seed, duration=900.0)
        else:
            config = SimConfig(seed=seed, laser=LaserModel())
        simulate_to_log(world, log, config)
    return log


VARIANTS = {
    "all sources": {},
    "no map matching": {"map_matching": False},
    "no wall term": {"walls": False},
}
ABLATION = (("map1", 1, "sonar"), ("loop", 2, "laser"))


def _one(args: tuple[str, int, str, Path, str]) -> dict[str, Any]:
    world, seed, sensor, runs, variant = args
    log = runs / f"{world}_s{seed}.mcap"
    model = "laser" if sensor == "laser" else "network"
    name = f"{log.stem}_{sensor}"
    options = replace(LocalizeOptions.tuned(sensor), **VARIANTS[variant])
    tag = "" if variant == "all sources" else "_" + variant.replace(" ", "_")
    loc = localize_log(
        log, runs / f"{name}_loc{tag}", LocalizeJob(sensor=model, force=True, options=options)
    ).as_dict()
    true_map = build_grid(
        log, runs / f"{name}_truth", GridOptions(poses="truth", sensor=model, force=True)
    ).as_dict()
    return {
        "variant": variant,
        "world": world,
        "seed": seed,
        "sensor": sensor,
        "scans": loc["scans"],
        "scans_per_second": loc["scans_per_second"],
        "diverged": loc["diverged"],
        "theta_wall_deg": loc["theta_wall_deg"],
        "theta_wall_sigma_deg": loc["theta_wall_sigma_deg"],
        "localized": loc["localized"],
        "dead_reckoning": loc["dead_reckoning"],
        "map_score": loc["map_score"],
        "dead_reckoning_map_score": loc["dead_reckoning_map_score"],
        "true_pose_map_score": true_map["score"],
    }


def _map1_table(rows: list[dict[str, Any]]) -> list[str]:
    out = [
        "| seed | DR ATE / max / final (m) | localized ATE / max / final (m) | final heading DR / "
        "loc (deg) | map accuracy DR / loc / true poses | map CE DR / loc / true poses |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        d, e = r["dead_reckoning"], r["localized"]
        s0, s1, s2 = r["dead_reckoning_map_score"], r["map_score"], r["true_pose_map_score"]
        out.append(
            f"| {r['seed']} | {d['ate_rmse']:.2f} / {d['max_position']:.2f} / "
            f"{d['final_position']:.2f} | {e['ate_rmse']:.2f} / {e['max_position']:.2f} / "
            f"{e['final_position']:.2f} | {d['final_heading_deg']:.1f} / "
            f"{e['final_heading_deg']:.1f} | {s0['accuracy']:.3f} / {s1['accuracy']:.3f} / "
            f"{s2['accuracy']:.3f} | {s0['cross_entropy']:.3f} / {s1['cross_entropy']:.3f} / "
            f"{s2['cross_entropy']:.3f} |"
        )
    return out


def _loop_table(rows: list[dict[str, Any]]) -> list[str]:
    out = [
        "| sensor | seed | DR final (m) | localized ATE / max / final (m) | wall direction (deg) "
        "| aligned max (m) / turn (deg) | map accuracy loc / true poses | final < 0.5 m | "
        "consistent (max < 0.5 m) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        d, e = r["dead_reckoning"], r["localized"]
        s1, s2 = r["map_score"], r["true_pose_map_score"]
        ok = e["final_position"] < FINAL_OK
        consistent = e["max_position"] < CONSISTENT
        r["final_ok"], r["consistent"] = ok, consistent
        out.append(
            f"| {r['sensor']} | {r['seed']} | {d['final_position']:.2f} | {e['ate_rmse']:.2f} / "
            f"{e['max_position']:.2f} / {e['final_position']:.2f} | {_wall(r)} | "
            f"{e['aligned_max_position']:.2f} / {e['aligned_rotation_deg']:.2f} | "
            f"{s1['accuracy']:.3f} / {s2['accuracy']:.3f} | {'yes' if ok else 'no'} | "
            f"{'yes' if consistent else 'no'} |"
        )
    for sensor in ("laser", "sonar"):
        mine = [r for r in rows if r["sensor"] == sensor]
        both = sum(1 for r in mine if r["final_ok"] and r["consistent"])
        aligned = sum(1 for r in mine if r["localized"]["aligned_max_position"] < CONSISTENT)
        out.append("")
        out.append(
            f"{sensor}: {both} of {len(mine)} runs end under {FINAL_OK} m with a consistent map; "
            f"{aligned} of {len(mine)} stay within {CONSISTENT} m once the whole run is aligned."
        )
    return out


def _wall(r: dict[str, Any]) -> str:
    """The run's wall direction, with its sigma where the tracker gave one."""
    if r.get("theta_wall_deg") is None:
        return ""
    sigma = r.get("theta_wall_sigma_deg")
    return f"{r['theta_wall_deg']:.2f}" + ("" if sigma is None else f" +- {sigma:.2f}")


def _ablation_table(rows: list[dict[str, Any]]) -> list[str]:
    out = [
        "| run | sources | ATE / max / final (m) | final heading (deg) | map accuracy / CE |",
        "|---|---|---|---|---|",
    ]
    for world, seed, sensor in ABLATION:
        mine = [r for r in rows if (r["world"], r["seed"], r["sensor"]) == (world, seed, sensor)]
        if not mine:
            continue
        d, s = mine[0]["dead_reckoning"], mine[0]["dead_reckoning_map_score"]
        label = f"{world} seed {seed}, {sensor}"
        out.append(
            f"| {label} | odometry only | {d['ate_rmse']:.2f} / {d['max_position']:.2f} / "
            f"{d['final_position']:.2f} | {d['final_heading_deg']:.1f} | "
            f"{s['accuracy']:.3f} / {s['cross_entropy']:.3f} |"
        )
        for variant in VARIANTS:
            for r in mine:
                if r["variant"] != variant:
                    continue
                e, m = r["localized"], r["map_score"]
                out.append(
                    f"| {label} | {variant} | {e['ate_rmse']:.2f} / {e['max_position']:.2f} / "
                    f"{e['final_position']:.2f} | {e['final_heading_deg']:.1f} | "
                    f"{m['accuracy']:.3f} / {m['cross_entropy']:.3f} |"
                )
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results"))
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument(
        "--tables-only", action="store_true", help="Remake the tables from OUT/localize.json."
    )
    args = parser.parse_args()
    runs = args.out / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    full = "all sources"
    work = [("map1", s, "sonar", runs, full) for s in MAP1_SEEDS]
    work += [("loop", s, sensor, runs, full) for sensor in ("laser", "sonar") for s in LOOP_SEEDS]
    work += [(w, s, sensor, runs, v) for w, s, sensor in ABLATION for v in VARIANTS if v != full]
    if args.tables_only:
        rows = json.loads((args.out / "localize.json").read_text())
    else:
        logs = sorted({(w, s, runs) for w, s, _, _, _ in work})
        with ProcessPoolExecutor(args.jobs) as pool:
            list(pool.map(_simulate, logs))
            rows = list(pool.map(_one, work))
    full_rows = [r for r in rows if r["variant"] == full]
    map1 = [r for r in full_rows if r["world"] == "map1"]
    loop = [r for r in full_rows if r["world"] == "loop"]
    lines = ["# Localization experiments", "", "## map1, 15 minutes, 24 sonars", ""]
    lines += _map1_table(map1)
    lines += ["", "## loop, one tour, laser and sonar", ""]
    lines += _loop_table(loop)
    lines += ["", "## What each source contributes", ""]
    lines += _ablation_table(rows)
    speed = [r["scans_per_second"] for r in rows if r["sensor"] == "sonar"]
    lines += [
        "",
        f"sonar localization: {min(speed):.0f} .. {max(speed):.0f} scans/s "
        f"({args.jobs} runs at a time)",
    ]
    text = "\n".join(lines) + "\n"
    (args.out / "localize.md").write_text(text)
    (args.out / "localize.json").write_text(json.dumps(rows, indent=2, sort_keys=True) + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
