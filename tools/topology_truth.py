"""Score extract-topology on procedural office floors against their truth (`make topology-truth`).

For office:0 .. office:N-1 at each resolution: the ground-truth C-space's topology (default
options) against the floor's plan, with the definitions of thrunmap.evaluation.topology_truth
(tests/test_topology_truth.py checks the same on a few floors). Prints a Markdown table, then
the problems of the floors that have any.

With --turns DEGREES, the floors are also turned by each angle (world_variant turn_deg),
rasterised in the turned frame and their topologies laid back into the plan's frame
(check_map): a table of the same checks per resolution and angle.

With --mapped SEEDS (`make topology-mapped`): the same checks on maps built from sonar, as a
user builds them. Each office:SEED is toured once (seed 1, the log kept in --runs as
office_SEED.mcap, the one `make map-scores` uses), localized with the 24-sonar network and
--smooth (office_SEED_loc) and its topology extracted as `extract-topology` does; the topology
is laid into the world by the map's anchor (its first pose) and by the rigid fit of its
trajectory (the frame's error taken out, the map's own shape left), and checked against the
floor's plan in both frames. With --turns too, each floor is turned by each angle before
it is toured (office_SEED_turned_DEG.mcap).

    .venv/bin/python tools/topology_truth.py --seeds 40 --resolutions 0.10,0.15
    .venv/bin/python tools/topology_truth.py --seeds 60 --turns 0,1,2,3,5,10,20,30,45
    .venv/bin/python tools/topology_truth.py --mapped 2000,2001,2002,2003,2004
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from thrunmap.evaluation.scoring import aligned_map_to_world, anchored_map_to_world
from thrunmap.evaluation.topology_truth import FloorCheck, check_floor, check_map
from thrunmap.evaluation.trajectory import trajectory_errors
from thrunmap.geometry import Pose
from thrunmap.io.logs import LogReader
from thrunmap.io.maps import read_map
from thrunmap.io.records import TopicNames
from thrunmap.io.tum import read_tum
from thrunmap.pipeline import LocalizeJob, localize_log, simulate_to_log
from thrunmap.pipeline.topo import load_free_space
from thrunmap.sim.generator import office_plan
from thrunmap.sim.raster import reachable_free, world_grid_spec
from thrunmap.sim.simulator import SimConfig
from thrunmap.sim.world import world_variant
from thrunmap.topology import extract_topology


def _door_cells(checks: list[FloorCheck]) -> str:
    """Doors with one line, with two or more, lines crossing a room, corridor cuts: cells."""
    doors = sum(c.doors for c in checks)
    found = sum(c.doors_found for c in checks)
    multiple = sum(c.doors_multiple for c in checks)
    crossing = sum(len({i for i, _ in c.room_crossings}) for c in checks)
    cuts = sum(len({i for i, _ in c.corridor_cuts}) for c in checks)
    return f"{found} / {doors} ({found / doors:.1%}) | {multiple} | {crossing} | {cuts}"


def _room_cells(checks: list[FloorCheck]) -> str:
    """Fused regions, mean room recall and precision: table cells."""
    fused = sum(len(c.fused) for c in checks)
    recall = float(np.mean([c.recall for c in checks]))
    precision = float(np.mean([c.precision for c in checks]))
    return f"{fused} | {recall:.2%} | {precision:.2%}"


def row(resolution: float, checks: list[FloorCheck]) -> str:
    agree = sum(c.transforms_agree for c in checks)
    worst = max((t.worst_cells for c in checks for t in c.transforms), default=0.0)
    regions = float(np.mean([c.topo.regions for c in checks]))
    rooms = float(np.mean([len(c.plan.rooms) + 1 for c in checks]))
    seconds = float(np.mean([c.seconds for c in checks]))
    clean = sum(not c.problems() for c in checks)
    return (
        f"| {resolution:.2f} m | {len(checks)} | {_door_cells(checks)} | "
        f"{agree} / {len(checks)} | {worst:.2f} | {_room_cells(checks)} | "
        f"{regions:.1f} ({rooms:.1f}) | {seconds:.3f} | {clean} / {len(checks)} |"
    )


def report(problems: list[str], title: str, t0: float) -> None:
    """Print the problems as a list under ``title``, then the time since ``t0``."""
    if problems:
        print(f"\n{len(problems)} {title}:\n")
        for p in problems:
            print(f"- {p}")
    print(f"\n{time.perf_counter() - t0:.0f} s in all.")


def counts(checks: list[FloorCheck]) -> str:
    """The door, crossing, cut, fusion and room figures of ``checks`` as table cells."""
    return f"{_door_cells(checks)} | {_room_cells(checks)}"


def turned(seeds: int, resolutions: list[float], turns: list[float]) -> None:
    """Print the checks on the floors turned by each of ``turns`` degrees (module docstring)."""
    print(
        "\nThe floors turned by an angle, rasterised in the turned frame, their topologies laid "
        "back into the plan's frame:\n"
    )
    print(
        "| resolution | turn, degrees | floors | doors with exactly one line "
        "| doors with 2+ lines | lines crossing a room | corridor cuts | fused regions "
        "| room recall | room precision |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for res in resolutions:
        for degrees in turns:
            checks = []
            for seed in range(seeds):
                plan = office_plan(seed)
                world = world_variant(plan.world, turn_deg=degrees)
                spec = world_grid_spec(world, res)
                topo = extract_topology(reachable_free(world, spec), spec)
                checks.append(check_map(plan, topo, Pose(0.0, 0.0, -np.radians(degrees))))
            print(f"| {res:.2f} m | {degrees:g} | {len(checks)} | {counts(checks)} |")


def mapped(seeds: list[int], runs: Path, turn: float = 0.0) -> None:
    """Check the topologies of sonar maps of ``seeds`` (module docstring); print the tables.

    With ``turn``, each floor is turned by that many degrees (``world_variant``) before it is
    toured, and its maps are laid back into the plan's frame."""
    t0 = time.perf_counter()
    runs.mkdir(parents=True, exist_ok=True)
    frames: dict[str, list[FloorCheck]] = {"anchor": [], "aligned": []}
    rows = []
    back = Pose(0.0, 0.0, -np.radians(turn))
    for seed in seeds:
        plan = office_plan(seed)
        name = f"office_{seed}" + (f"_turned_{turn:g}" if turn else "")
        log = runs / f"{name}.mcap"
        if not log.exists():
            world = world_variant(plan.world, turn_deg=turn) if turn else f"office:{seed}"
            simulate_to_log(world, log, SimConfig(seed=1))
        loc = runs / f"{name}_loc"
        if not (loc / "map.npz").exists():
            localize_log(log, loc, LocalizeJob(smooth=True, force=True))
        space = load_free_space(loc)
        topo = extract_topology(space.free, space.spec, largest_only=True)
        data = read_map(loc)
        truth = LogReader(log, TopicNames()).read(truth=True).truth
        assert truth is not None
        trajectory = read_tum(loc / "trajectory.tum")
        errors = trajectory_errors(trajectory.times, trajectory.poses, truth)
        assert errors is not None
        checks = {
            "anchor": check_map(plan, topo, back.compose(anchored_map_to_world(data, truth))),
            "aligned": check_map(plan, topo, back.compose(aligned_map_to_world(trajectory, truth))),
        }
        for frame, check in checks.items():
            frames[frame].append(check)
        a, b = checks["anchor"], checks["aligned"]
        rows.append(
            f"| office:{seed} | {topo.regions} ({len(plan.rooms) + 1}) | "
            f"{errors.ate_rmse:.2f} / {errors.aligned_rmse:.2f} | "
            f"{errors.aligned_rotation_deg:+.2f} | {a.doors_found} / {a.doors} | "
            f"{b.doors_found} / {b.doors} | {len(a.corridor_cuts)} / {len(b.corridor_cuts)} |"
        )
    print(
        "The topology of sonar maps (one tour, seed 1, the 24-sonar network, localize --smooth, "
        "extract-topology's defaults) against the floors' plans"
        + (f", the floors turned by {turn:g} degrees" if turn else "")
        + ".\n"
    )
    print(
        "| frame | floors | doors with exactly one line | doors with 2+ lines "
        "| lines crossing a room | corridor cuts | fused regions | room recall | room precision |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for frame, judged in frames.items():
        name = "by its anchor" if frame == "anchor" else "aligned on the truth"
        print(f"| {name} | {len(judged)} | {counts(judged)} |")
    print(
        "\n| floor | regions (rooms + corridors) | position error, m: ATE / aligned RMSE "
        "| rotation of the fit, degrees | doors found, anchor | doors found, aligned "
        "| corridor cuts, anchor / aligned |"
    )
    print("|---|---|---|---|---|---|---|")
    for row_text in rows:
        print(row_text)
    report([p for c in frames["aligned"] for p in c.problems()], "problems, aligned", t0)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=40, help="floors office:0 .. office:N-1")
    parser.add_argument("--resolutions", default="0.10,0.15", help="comma-separated, metres")
    parser.add_argument(
        "--turns", help="comma-separated angles, degrees: also check the floors turned by each"
    )
    parser.add_argument(
        "--mapped", help="comma-separated office seeds: check sonar maps of them instead"
    )
    parser.add_argument(
        "--runs", type=Path, default=Path("results/runs"), help="logs and maps of --mapped"
    )
    args = parser.parse_args()
    if args.mapped:
        turns = [float(d) for d in args.turns.split(",")] if args.turns else [0.0]
        for turn in turns:
            mapped([int(k) for k in args.mapped.split(",")], args.runs, turn)
        return 0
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
    if args.turns:
        turned(args.seeds, resolutions, [float(d) for d in args.turns.split(",")])
    report([p for res in resolutions for c in results[res] for p in c.problems()], "problems", t0)
    return 0


if __name__ == "__main__":
    sys.exit(main())
