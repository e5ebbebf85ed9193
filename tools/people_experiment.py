"""The people experiment of docs/dynamic.md (``make people``): what people walking through the
world (moving obstacles) do to the map and to localization.

map1, 24 sonars, 10 minutes of driving per run, seeds 1, 2, 3, in three conditions:

- ``none``: ``simulate --no-people``;
- ``world``: the world's own 2 people;
- ``crowd``: a variant of map1 with 10 people: the world's 2 and 8 more, each walking back and
  forth on a straight line through free space that keeps 0.6 m from walls and furniture and
  2 m from the other people's routes, with both ends at least 1.2 m off the paths the
  simulator plans for its tour (see crowd_world_text).

Every run is simulated, mapped from the true poses (``build-grid --poses truth``, all maps on
one extent) and localized (``localize``), each through the command line. Beside the scores
that build-grid and localize report, the true-pose map is read on the cells the crowd walks
through (within a person's radius of a route, at least 0.5 m from walls): in a map that moving
obstacles did not wreck they are free.

Writes OUT/people.md (tables) and OUT/people.json; the runs stay in OUT/people_runs; the
picture (the true-pose maps of ``none`` and ``crowd``, seed 1) goes to --figure.

    python tools/people_experiment.py [--out results] [--jobs 2] [--tables-only]
        [--figure docs/img/people_maps.png]
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from thrunmap.io.logs import LogReader
from thrunmap.io.maps import read_map
from thrunmap.io.records import OdomRecord, PeopleRecord, ScanRecord, TopicNames
from thrunmap.render import atomic_save_image, render_localization
from thrunmap.sim.raster import distance_field
from thrunmap.sim.route import plan_tour
from thrunmap.sim.simulator import SimConfig
from thrunmap.sim.world import World, world_from_text
from thrunmap.sim.worlds import load_world

WORLD = "map1"
SEEDS = (1, 2, 3)
DURATION = 600.0
CONDITIONS = ("none", "world", "crowd")
CROWD = 10  # people in the crowd world, the world's own included
PERSON_RADIUS = 0.25
WALL_CLEARANCE = PERSON_RADIUS + 0.35  # a route keeps this far from walls and furniture
ROUTE_SPACING = 2.0  # and this far from every other route
ROUTE_LENGTH = (4.0, 12.0)
OFF_PATH = 1.2  # a route's ends keep this far from the paths the robot drives
LATTICE = 0.25  # candidate route ends, metres apart
SPEEDS = (0.5, 0.8)  # m/s, the added people's speeds rise evenly from the first to the second
START_CLEARANCE = 2.0  # no person starts this close to the robot
CELL_WALL_CLEARANCE = 0.5  # route cells this close to a wall are left out of the route score
EXTENT_MARGIN = 7.5  # the maps' extent: the world's bounds plus the sonar's reach and 1 m


def _segment_distance(
    p: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Distance of points ``p`` (N, 2) to the segment a-b."""
    ab = b - a
    t = np.clip(((p - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    return np.asarray(np.hypot(*(p - (a + t[:, None] * ab)).T))


Segment = tuple[NDArray[np.float64], NDArray[np.float64]]


def _segments(people: list[dict[str, Any]]) -> list[Segment]:
    out: list[Segment] = []
    for person in people:
        wp = np.asarray(person["waypoints"], dtype=float)
        out += [(wp[i], wp[i + 1]) for i in range(len(wp) - 1)]
    return out


def crowd_world_text(base: World) -> str:
    """``base`` (map1) with people added until there are CROWD, as YAML.

    The routes are placed by the tour the simulator plans (``plan_tour``, the paths it drives
    between the tour's waypoints): a route's two ends are points of a 0.25 m lattice in free
    space, at least OFF_PATH from those paths and WALL_CLEARANCE from walls and furniture, so
    that a person resting at the end of its route seldom stands in the robot's way (the robot
    leaves the planned paths when it replans); in between, a route may cross them anywhere.
    Routes are straight, 4 to 12 m long, keep WALL_CLEARANCE from walls along their whole
    length and ROUTE_SPACING from the routes chosen before, and no person starts within
    START_CLEARANCE of the robot; the longest are taken first. Speeds rise evenly from 0.5 to
    0.8 m/s down the list. Deterministic: no random choice.
    """
    data = yaml.safe_load(base.source)
    people: list[dict[str, Any]] = list(data.get("people") or [])
    extra = CROWD - len(people)
    grid, tour = plan_tour(base, resolution=SimConfig().plan_resolution)
    legs = [grid.path(a, b) for a, b in itertools.pairwise(tour)]
    paths = np.concatenate([leg for leg in legs if leg is not None])
    tree = cKDTree(paths)
    roomy = grid.clearance >= WALL_CLEARANCE  # at the planning grid's cells

    def free(p: NDArray[np.float64]) -> NDArray[np.bool_]:
        return grid.spec.lookup(roomy, p[:, 0], p[:, 1], outside=False)

    x0, y0, x1, y1 = base.bounds()
    xs, ys = np.meshgrid(
        LATTICE * np.arange(math.ceil(x0 / LATTICE), math.floor(x1 / LATTICE) + 1),
        LATTICE * np.arange(math.ceil(y0 / LATTICE), math.floor(y1 / LATTICE) + 1),
    )
    ends = np.stack([xs.ravel(), ys.ravel()], axis=1)
    start = np.array([base.start.x, base.start.y])
    ends = ends[
        free(ends)
        & (tree.query(ends)[0] >= OFF_PATH)
        & (np.hypot(*(ends - start).T) >= START_CLEARANCE)
    ]
    candidates: list[tuple[float, int, int]] = []
    for i in range(len(ends)):
        for j in range(i + 1, len(ends)):
            length = float(np.hypot(*(ends[j] - ends[i])))
            if ROUTE_LENGTH[0] <= length <= ROUTE_LENGTH[1]:
                line = np.linspace(ends[i], ends[j], math.ceil(length / 0.05) + 1)
                if free(line).all():
                    candidates.append((length, i, j))
    candidates.sort(key=lambda c: (-c[0], c[1], c[2]))
    static = base.obstacles(0.0)
    used = _segments(people)
    for length, i, j in candidates:
        if len(people) >= CROWD:
            break
        a, b = ends[i], ends[j]
        line = np.linspace(a, b, math.ceil(length / 0.05) + 1)
        if any(float(_segment_distance(line, c, d).min()) < ROUTE_SPACING for c, d in used):
            continue
        if min(static.distance(float(x), float(y)) for x, y in line) < WALL_CLEARANCE:
            continue  # the lattice lookup above is to the planning grid's cells; this is exact
        k = len(people) - (CROWD - extra)
        used.append((a, b))
        people.append(
            {
                "waypoints": [[round(float(v), 2) for v in a], [round(float(v), 2) for v in b]],
                "radius": PERSON_RADIUS,
                "speed": round(SPEEDS[0] + (SPEEDS[1] - SPEEDS[0]) * k / max(extra - 1, 1), 2),
                "pause": 1.0,
                "loop": False,
            }
        )
    if len(people) < CROWD:
        raise SystemExit(f"only {len(people)} people fit the rules for the crowd")
    data["name"] = f"{base.name}-crowd"
    data["description"] = f"{base.name} with {len(people)} people walking through it."
    data["people"] = people
    return yaml.safe_dump(data, sort_keys=False)


def _cli(*args: str) -> dict[str, Any]:
    """One thrunmap command with --json; its result."""
    cmd = [sys.executable, "-m", "thrunmap_cli.main", *args, "-q", "--json"]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{done.stderr}")
    result: dict[str, Any] = json.loads(done.stdout)
    return result


def _route_cells(
    folder: Path, world: World, people: list[dict[str, Any]]
) -> tuple[dict[str, Any], NDArray[np.bool_]]:
    """The true-pose map read on the crowd's route cells; and those cells."""
    data = read_map(folder)
    spec = data.spec
    xs, ys = spec.cell_centres()
    centres = np.stack([np.broadcast_to(xs, spec.shape), np.broadcast_to(ys, spec.shape)], -1)
    flat = centres.reshape(-1, 2)
    near = np.full(len(flat), np.inf)
    for a, b in _segments(people):
        near = np.minimum(near, _segment_distance(flat, a, b))
    walls = distance_field(spec, world.obstacles(0.0), max_distance=1.0)
    cells = (near.reshape(spec.shape) <= PERSON_RADIUS) & (walls >= CELL_WALL_CLEARANCE)
    seen = cells & data.explored
    p = data.probabilities[seen].astype(np.float64)
    return {
        "cells": int(cells.sum()),
        "explored": int(seen.sum()),
        "occupied_share": float((p >= 0.5).mean()) if len(p) else 0.0,
        "mean_p": float(p.mean()) if len(p) else 0.0,
        "max_p": float(p.max()) if len(p) else 0.0,
    }, cells


def _log_stats(log: Path) -> dict[str, Any]:
    """From the log: the longest time (s) the robot stood without moving on (turning on the
    spot counts as standing), and the sonar readings that ended on a person (within 0.1 m of
    the person's circle), counted and as a share of all readings."""
    truth: dict[float, tuple[float, float, float]] = {}
    people: dict[float, NDArray[np.float64]] = {}
    scans: list[ScanRecord] = []
    for r in LogReader(log, TopicNames()).records(include=("sonar", "truth", "people")):
        if isinstance(r, OdomRecord):
            truth[round(r.t, 3)] = (r.pose.x, r.pose.y, r.pose.theta)
        elif isinstance(r, PeopleRecord):
            people[round(r.t, 3)] = np.asarray(r.xy, dtype=float).reshape(-1, 2)
        elif isinstance(r, ScanRecord):
            scans.append(r)
    longest, since = 0.0, min(truth)
    times = sorted(truth)
    for before, now in itertools.pairwise(times):
        (x0, y0, _), (x1, y1, _) = truth[before], truth[now]
        if math.hypot(x1 - x0, y1 - y0) > 1e-4:
            since = now
        longest = max(longest, now - since)
    on_people = readings = 0
    for scan in scans:
        t = round(scan.t, 3)
        readings += len(scan.ranges)
        if t not in people or t not in truth or not len(people[t]):
            continue
        x, y, theta = truth[t]
        a = theta + scan.angles
        ends = np.stack([x + scan.ranges * np.cos(a), y + scan.ranges * np.sin(a)], axis=1)
        gap = np.hypot(
            ends[:, None, 0] - people[t][None, :, 0], ends[:, None, 1] - people[t][None, :, 1]
        )
        on_people += int((np.abs(gap - PERSON_RADIUS) < 0.1).any(axis=1).sum())
    return {
        "longest_wait": round(longest, 3),
        "readings_on_people": on_people,
        "readings_on_people_share": on_people / max(readings, 1),
    }


def _extent(world: World) -> str:
    x0, y0, x1, y1 = world.bounds()
    m = EXTENT_MARGIN
    return f"{x0 - m:g},{y0 - m:g},{x1 + m:g},{y1 + m:g}"


def _one(args: tuple[str, int, Path, Path, str]) -> dict[str, Any]:
    condition, seed, runs, crowd_file, extent = args
    name = f"{WORLD}_{condition}_s{seed}"
    log = runs / f"{name}.mcap"
    sim_args = ["--world", str(crowd_file) if condition == "crowd" else WORLD]
    if condition == "none":
        sim_args.append("--no-people")
    sim = _cli(
        "simulate",
        *sim_args,
        "--duration",
        f"{DURATION:g}",
        "--seed",
        str(seed),
        "--out",
        str(log),
        "--force",
    )
    stats = _log_stats(log)
    grid = _cli(
        "build-grid",
        str(log),
        "--poses",
        "truth",
        "--extent",
        extent,
        "--out",
        str(runs / f"{name}_truth"),
        "--force",
    )
    loc = _cli("localize", str(log), "--out", str(runs / f"{name}_loc"), "--force")
    return {
        "condition": condition,
        "seed": seed,
        "simulation": {
            k: sim[k] if math.isfinite(sim[k]) else None  # no people: no gap to them
            for k in ("distance", "scans", "safety_stops", "replans", "min_person_gap")
            if k in sim
        },
        **stats,
        "true_pose_map_score": grid["score"],
        "localized": loc["localized"],
        "dead_reckoning": loc["dead_reckoning"],
        "diverged": loc["diverged"],
        "localized_map_score": loc["map_score"],
    }


def _mean(rows: list[dict[str, Any]], *keys: str) -> float:
    values = []
    for r in rows:
        v: Any = r
        for k in keys:
            v = v[k]
        values.append(float(v))
    return float(np.mean(values))


MEAN_KEYS = {
    "map_accuracy": ("true_pose_map_score", "accuracy"),
    "map_cross_entropy": ("true_pose_map_score", "cross_entropy"),
    "map_auc": ("true_pose_map_score", "auc"),
    "free_explored_fraction": ("true_pose_map_score", "free_explored_fraction"),
    "route_occupied_share": ("route_cells", "occupied_share"),
    "route_mean_p": ("route_cells", "mean_p"),
    "route_max_p": ("route_cells", "max_p"),
    "ate_rmse": ("localized", "ate_rmse"),
    "max_position": ("localized", "max_position"),
    "final_position": ("localized", "final_position"),
    "final_heading_deg": ("localized", "final_heading_deg"),
    "dead_reckoning_ate_rmse": ("dead_reckoning", "ate_rmse"),
    "localized_map_accuracy": ("localized_map_score", "accuracy"),
    "localized_map_cross_entropy": ("localized_map_score", "cross_entropy"),
    "safety_stops": ("simulation", "safety_stops"),
    "distance": ("simulation", "distance"),
    "longest_wait": ("longest_wait",),
    "readings_on_people": ("readings_on_people",),
    "readings_on_people_share": ("readings_on_people_share",),
}


def _people_count(condition: str, base: World) -> int:
    return {"none": 0, "world": len(base.people), "crowd": CROWD}[condition]


def _tables(report: dict[str, Any], world: World) -> str:
    rows, means = report["runs"], report["means"]
    lines = [
        "# People (moving obstacles)",
        "",
        f"{WORLD}, 24 sonars, {DURATION:g} s of driving per run, seeds "
        f"{', '.join(str(s) for s in SEEDS)}; map from true poses on one extent "
        f"({report['extent']}), localized map from `thrunmap localize`. Route cells: the "
        f"{report['route_cells']} cells within {PERSON_RADIUS} m of a crowd route and at least "
        f"{CELL_WALL_CLEARANCE} m from walls, read in the true-pose map (the same cells in every "
        "condition).",
        "",
        "## Means per condition",
        "",
        "The map from true poses, and how the robot got on:",
        "",
        "| condition | people | sonar readings on people | accuracy | cross-entropy | AUC | "
        "free C-space explored | route cells P >= 0.5 | route cells max P | driven (m) | "
        "safety stops | longest wait (s) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in CONDITIONS:
        m = means[c]
        lines.append(
            f"| {c} | {_people_count(c, world)} | {m['readings_on_people']:.0f} "
            f"({m['readings_on_people_share']:.1%}) | {m['map_accuracy']:.3f} | "
            f"{m['map_cross_entropy']:.3f} | {m['map_auc']:.3f} | "
            f"{m['free_explored_fraction']:.1%} | {m['route_occupied_share']:.1%} | "
            f"{m['route_max_p']:.2g} | {m['distance']:.0f} | {m['safety_stops']:.0f} | "
            f"{m['longest_wait']:.1f} |"
        )
    lines += [
        "",
        "Localization (position errors after anchoring the first pose on the truth):",
        "",
        "| condition | people | ATE RMSE (m) | max error (m) | final error (m) | "
        "final heading (deg) | dead reckoning ATE (m) | localized map accuracy | "
        "localized map cross-entropy |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for c in CONDITIONS:
        m = means[c]
        lines.append(
            f"| {c} | {_people_count(c, world)} | {m['ate_rmse']:.2f} | "
            f"{m['max_position']:.2f} | {m['final_position']:.2f} | "
            f"{m['final_heading_deg']:.1f} | {m['dead_reckoning_ate_rmse']:.2f} | "
            f"{m['localized_map_accuracy']:.3f} | {m['localized_map_cross_entropy']:.3f} |"
        )
    lines += [
        "",
        "## Every run",
        "",
        "| condition | seed | driven (m) | sonar readings on people | "
        "true-pose map accuracy / CE / AUC | route cells "
        "P >= 0.5 / mean P / max P | localized ATE / max / final (m) | DR ATE (m) | "
        "localized map accuracy / CE | diverged | safety stops | longest wait (s) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        s, rc, e = r["true_pose_map_score"], r["route_cells"], r["localized"]
        ls = r["localized_map_score"]
        lines.append(
            f"| {r['condition']} | {r['seed']} | {r['simulation']['distance']:.0f} | "
            f"{r['readings_on_people']} | "
            f"{s['accuracy']:.3f} / {s['cross_entropy']:.3f} / {s['auc']:.3f} | "
            f"{rc['occupied_share']:.1%} / {rc['mean_p']:.2g} / {rc['max_p']:.2g} | "
            f"{e['ate_rmse']:.2f} / {e['max_position']:.2f} / {e['final_position']:.2f} | "
            f"{r['dead_reckoning']['ate_rmse']:.2f} | {ls['accuracy']:.3f} / "
            f"{ls['cross_entropy']:.3f} | {r['diverged']} | {r['simulation']['safety_stops']} | "
            f"{r['longest_wait']:.1f} |"
        )
    lines += [
        "",
        "## The crowd",
        "",
        "| person | waypoints | speed (m/s) | pause (s) |",
        "|---|---|---|---|",
    ]
    for n, p in enumerate(report["crowd_people"], 1):
        wp = " - ".join(f"({x:g}, {y:g})" for x, y in p["waypoints"])
        lines.append(f"| {n} | {wp} | {p['speed']:g} | {p['pause']:g} |")
    return "\n".join(lines) + "\n"


def _figure(runs: Path, people: list[dict[str, Any]], out: Path) -> None:
    """The true-pose maps of ``none`` and ``crowd`` (seed 1) side by side, and the crowd's map
    again with its routes drawn in blue."""
    none = read_map(runs / f"{WORLD}_none_s{SEEDS[0]}_truth")
    crowd = read_map(runs / f"{WORLD}_crowd_s{SEEDS[0]}_truth")
    if none.spec != crowd.spec:
        raise SystemExit("the maps of the picture do not share one grid")
    routes = [(np.asarray(p["waypoints"], dtype=float), (40, 90, 230)) for p in people]
    picture = render_localization(
        [
            ("no people", none.probabilities, none.explored, []),
            (f"{CROWD} people", crowd.probabilities, crowd.explored, []),
            (f"{CROWD} people, their routes (blue)", crowd.probabilities, crowd.explored, routes),
        ],
        none.spec,
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_save_image(picture, out)


def _write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(text)
    os.replace(tmp, path)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results"))
    parser.add_argument("--jobs", type=int, default=2, help="Runs at a time (at most 2).")
    parser.add_argument("--figure", type=Path, default=Path("docs/img/people_maps.png"))
    parser.add_argument(
        "--tables-only", action="store_true", help="Remake the tables from OUT/people.json."
    )
    args = parser.parse_args()
    runs = args.out / "people_runs"
    runs.mkdir(parents=True, exist_ok=True)
    base = load_world(WORLD)
    crowd_text = crowd_world_text(base)
    world_from_text(crowd_text, origin="the crowd world")  # a valid world file, or an error
    crowd_people: list[dict[str, Any]] = yaml.safe_load(crowd_text)["people"]
    if args.tables_only:
        report = json.loads((args.out / "people.json").read_text())
    else:
        extent = _extent(base)
        with tempfile.TemporaryDirectory() as tmp:
            crowd_file = Path(tmp) / f"{WORLD}_crowd.yaml"
            crowd_file.write_text(crowd_text)
            work = [(c, s, runs, crowd_file, extent) for c in CONDITIONS for s in SEEDS]
            with ThreadPoolExecutor(max(1, min(args.jobs, 2))) as pool:
                rows = list(pool.map(_one, work))
        for r in rows:
            folder = runs / f"{WORLD}_{r['condition']}_s{r['seed']}_truth"
            r["route_cells"], cells = _route_cells(folder, base, crowd_people)
        means = {
            c: {
                k: _mean([r for r in rows if r["condition"] == c], *keys)
                for k, keys in MEAN_KEYS.items()
            }
            for c in CONDITIONS
        }
        report = {
            "world": WORLD,
            "seeds": list(SEEDS),
            "duration": DURATION,
            "extent": extent,
            "route_cells": int(cells.sum()),
            "crowd_people": crowd_people,
            "runs": rows,
            "means": means,
        }
        _write(args.out / "people.json", json.dumps(report, indent=2, sort_keys=True) + "\n")
        _figure(runs, crowd_people, args.figure)
    text = _tables(report, base)
    _write(args.out / "people.md", text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
