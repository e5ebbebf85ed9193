"""The exploration and door experiments of docs/exploration.md (``make explore``).

- Exploration ([Thr98] section 2.5, Fig. 12): ``thrunmap explore`` in map1, map2, map3 and
  campus (seed 1): time, distance, coverage of the free C-space over time; map1 also with the
  robot tracking its own pose. In map1, map2 and map3 every value-function update is also
  done with the selective reset alone and from scratch (with and without the bounding box),
  for the planner's cost per update.
- The door (section 2.4, Fig. 11): runs in the door world with its door open go from the
  start to a goal just beyond the door (``thrunmap navigate``), each from the map the one
  before left (1 pass and 5 passes); from those maps (``--init-map``) the robot is sent to
  the same goal again, once with the door open and then with it closed, with the decay
  gamma = 1, 0.9999 and 0.999: scans until the door's cells cross P = 0.5, and the route
  before and after.

Writes OUT/explore.md and OUT/explore.json; the runs' JSON, logs and pictures (fig12_*.png,
fig11_door.png) go to OUT/explore_runs.

    python tools/explore_experiments.py [--out results] [--jobs 2]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

EXPLORE = ("map1", "map2", "map3", "campus")
COMPARE = {"map1", "map2", "map3"}
DOOR_GOAL = "3,7.2"
GAMMAS = ("1", "0.9999", "0.999")
PASSES = 5


def _thrunmap() -> str:
    return str(Path(sys.executable).with_name("thrunmap"))


def _simulate(name: str, args: list[str], runs: Path) -> dict[str, Any]:
    """One run: ``args`` start with the command (explore or navigate); its JSON report."""
    out = runs / f"{name}.json"
    if not out.exists():
        command, *rest = args
        cmd = [_thrunmap(), command, "--json", "--out", str(runs / f"{name}.mcap"), *rest]
        if "--force" not in cmd:
            cmd.append("--force")  # a rerun replaces what an interrupted one left
        done = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            raise SystemExit(f"{' '.join(cmd)} failed:\n{done.stdout}{done.stderr}")
        tmp = out.with_name(out.name + ".part")
        tmp.write_text(done.stdout)
        os.replace(tmp, out)
    return dict(json.loads(out.read_text()))


def _explore_runs(runs: Path, figures: Path) -> list[tuple[str, list[str]]]:
    jobs = []
    for world in EXPLORE:
        # campus: at most an hour of simulated time (the paper's robot explored its ring in
        # under 15 minutes), so that the experiment ends in reasonable time.
        limit = "3600" if world == "campus" else "7200"
        args = ["explore", "--world", world, "--seed", "1", "--duration", limit]
        args += ["--png", str(figures / f"fig12_{world}.png")]
        if world in COMPARE:
            args.append("--compare-planners")
        jobs.append((f"explore_{world}", args))
    jobs.append(
        (
            "explore_map1_estimated",
            [
                "explore",
                "--world",
                "map1",
                "--seed",
                "1",
                "--poses",
                "estimated",
                "--png",
                str(figures / "fig12_map1_estimated.png"),
            ],
        )
    )
    return jobs


def _explore_table(results: dict[str, dict[str, Any]]) -> list[str]:
    lines = [
        "| world | poses | finished | time | distance | free C-space explored "
        "| 50 % / 90 % / 99 % at | goals | value updates | backups "
        "| position error (RMSE / max) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results.values():
        e = r["exploration"]
        at = " / ".join(
            "-" if e["coverage_reached_at"][k] is None else f"{e['coverage_reached_at'][k]:.0f} s"
            for k in ("50%", "90%", "99%")
        )
        err = e.get("position_error")
        err_text = f"{err['rmse']:.2f} / {err['max']:.2f} m" if err else "-"
        lines.append(
            f"| {r['world']} | {e['poses']} | {'yes' if e['finished'] else 'no'} "
            f"| {r['duration']:.0f} s | {r['distance']:.0f} m | {e['coverage']:.1%} | {at} "
            f"| {e['goals']} | {e['value_updates']} | {e['backups'] / 1e6:.1f} M | {err_text} |"
        )
    return lines


def _planner_table(results: dict[str, dict[str, Any]]) -> list[str]:
    lines = [
        "| world | method | updates | backups per update (mean / max) | ms per update "
        "(mean / median / max) |",
        "|---|---|---|---|---|",
    ]
    for r in results.values():
        for method, c in r["exploration"].get("planner", {}).items():
            lines.append(
                f"| {r['world']} | {method} | {c['updates']} | {c['backups_mean']:,.0f} / "
                f"{c['backups_max']:,.0f} | {c['seconds_mean'] * 1e3:.1f} / "
                f"{c['seconds_median'] * 1e3:.1f} / {c['seconds_max'] * 1e3:.1f} |"
            )
    return lines


def _door_runs(runs: Path) -> tuple[list[tuple[str, list[str]]], dict[str, dict[str, Any]]]:
    """The first runs with the door open (1 and 5 passes, each from the map the pass before
    left), then the runs from their maps with the door open and closed."""
    base = ["navigate", "--world", "door", "--seed", "1", "--goal", DOOR_GOAL]
    results: dict[str, dict[str, Any]] = {}
    previous: Path | None = None
    for k in range(1, PASSES + 1):
        folder = runs / f"door_map_{k}"
        init = ["--init-map", str(previous)] if previous is not None else []
        name = f"door_first_pass{k}"
        _simulate(
            name, [*base, "--doors", "open", *init, "--map-out", str(folder), "--force"], runs
        )
        previous = folder
    jobs: list[tuple[str, list[str]]] = []
    for k in (1, PASSES):
        init = ["--init-map", str(runs / f"door_map_{k}")]
        jobs.append((f"door_open_after{k}", [*base, *init, "--doors", "open"]))
        for g in GAMMAS:
            jobs.append(
                (f"door_closed_after{k}_g{g}", [*base, *init, "--doors", "closed", "--gamma", g])
            )
    for name, a in jobs:
        results[name] = _simulate(name, a, runs)
    return jobs, results


def _door_table(results: dict[str, dict[str, Any]]) -> list[str]:
    lines = [
        "| run | door | gamma | reached | time | distance | waits | door first within 3 m "
        "(scan) | door closed in the map (scan) | all door cells P >= 0.5 (scan) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in results.items():
        n = r["navigation"]
        d = n["doors"]["door0"]
        lines.append(
            f"| {name} | {'open' if d['open_at_start'] else 'closed'} | {n['gamma']:g} "
            f"| {'yes' if n['reached'] else 'no'} | {r['duration']:.1f} s "
            f"| {r['distance']:.1f} m | {n['holds']} | {d['first_within_3m_scan']} "
            f"| {d['closed_in_map_scan'] if not d['open_at_start'] else '-'} "
            f"| {d['all_cells_occupied_scan'] if not d['open_at_start'] else '-'} |"
        )
    return lines


def _door_picture(runs: Path, figures: Path) -> None:
    """Fig. 11: the route with the door open and with it closed, over the world."""
    import numpy as np

    from thrunmap.io.logs import LogReader
    from thrunmap.io.records import OdomRecord, TopicNames
    from thrunmap.pipeline.pictures import world_picture
    from thrunmap.render import atomic_save_image, render_run
    from thrunmap.sim.world import world_from_text

    panels = []
    for name in (f"door_open_after{PASSES}", f"door_closed_after{PASSES}_g0.9999"):
        reader = LogReader(runs / f"{name}.mcap", TopicNames())
        xy = np.array(
            [
                [r.pose.x, r.pose.y]
                for r in reader.records(include=("truth",))
                if isinstance(r, OdomRecord)
            ]
        )
        world = world_from_text(reader.world_text() or "", origin=name)
        panels.append(render_run(world_picture(world), truth_xy=xy, odom_xy=None, scan_points=None))
    from PIL import Image

    sheet = Image.new("RGB", (sum(p.width for p in panels) + 10, max(p.height for p in panels)))
    sheet.paste((255, 255, 255), (0, 0, sheet.width, sheet.height))
    x = 0
    for p in panels:
        sheet.paste(p, (x, 0))
        x += p.width + 10
    atomic_save_image(sheet, figures / "fig11_door.png")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results"))
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args(argv)
    runs = args.out / "explore_runs"
    figures = runs
    runs.mkdir(parents=True, exist_ok=True)
    figures.mkdir(parents=True, exist_ok=True)

    jobs = _explore_runs(runs, figures)
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        # Longest first (campus), so the two workers finish together; the door's chain of
        # runs goes on the other worker meanwhile.
        ordered = sorted(jobs, key=lambda j: j[0] != "explore_campus")
        futures = {name: pool.submit(_simulate, name, a, runs) for name, a in ordered}
        door = pool.submit(_door_runs, runs)
        results = {name: f.result() for name, f in futures.items()}
        door_jobs, door_results = door.result()
    results.update(door_results)

    explore = {n: results[n] for n, _ in jobs}
    doors = {n: results[n] for n, _ in door_jobs}
    _door_picture(runs, figures)
    text = [
        "# Exploration and the door",
        "",
        "Made by `make explore` (tools/explore_experiments.py), seed 1.",
        "",
        "## Exploration (`thrunmap explore`)",
        "",
        *_explore_table(explore),
        "",
        "## The planner's cost per value-function update while exploring",
        "",
        "Each update done four ways on the same map (the first update of a run, from scratch "
        "for all, left out); wall-clock times of this run.",
        "",
        *_planner_table(explore),
        "",
        "## The door (`thrunmap navigate --doors open|closed --goal 3,7.2 --init-map` the map "
        "of 1 or 5 passes with the door open)",
        "",
        *_door_table(doors),
        "",
    ]
    summary = {
        "explore": {
            n: {k: v for k, v in r["exploration"].items() if k != "coverage_series"}
            for n, r in explore.items()
        },
        "door": {n: r["navigation"] for n, r in doors.items()},
    }
    for path, body in (
        (args.out / "explore.md", "\n".join(text)),
        (args.out / "explore.json", json.dumps(summary, indent=2, sort_keys=True) + "\n"),
    ):
        tmp = path.with_name(path.name + ".part")
        tmp.write_text(body)
        os.replace(tmp, path)
    print("\n".join(text))
    return 0


if __name__ == "__main__":
    sys.exit(main())
