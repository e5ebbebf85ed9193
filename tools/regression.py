"""The pipeline on the committed sample logs, reduced to the figures a regression guards.

For each log in sample_logs/: localize (and its map's score), extract the topology of the
localized map (unpruned and pruned), and for the mapped logs evaluate the loss on a coarse
grid of pairs. tests/test_regression.py compares the figures with tests/golden/regression.json
within the tolerances below; `make regen-golden` rewrites that file on purpose:

    python tools/regression.py --write tests/golden/regression.json
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "sample_logs"

# name: (log, sensor, topology and loss too)
RUNS = {
    "map1_sonar": ("map1_sonar.mcap", "network", True),
    "loop_laser": ("loop_sonar_laser.mcap", "laser", True),
    "door_sonar16": ("door_sonar16.mcap", "network", False),
}
LOSS_SPACING = 6.0

# figure name suffix -> (absolute tolerance, what it is)
TOLERANCES = {
    "ate_rmse": 0.05,
    "final_position": 0.10,
    "dr_ate_rmse": 0.01,
    "map_accuracy": 0.01,
    "map_cross_entropy": 0.05,
    "regions": 1,
    "cycles": 1,
    "pruned_regions": 1,
    "pruned_cycles": 1,
    "loss_topological_percent": 0.5,
    "loss_triplet_percent": 0.5,
    "shortest_path_m": 0.2,
}


def run(work: Path) -> dict[str, float]:
    """Every guarded figure, as a flat name -> value mapping."""
    from thrunmap.pipeline import LocalizeJob, extract_topology_files, load_free_space, localize_log
    from thrunmap.pipeline.plan import evaluate_loss_files
    from thrunmap.topology import TopologyOptions

    out: dict[str, float] = {}
    for name, (log, sensor, topo) in RUNS.items():
        loc = localize_log(
            SAMPLES / log, work / name, LocalizeJob(sensor=sensor, force=True)
        ).as_dict()
        out[f"{name}.ate_rmse"] = loc["localized"]["ate_rmse"]
        out[f"{name}.final_position"] = loc["localized"]["final_position"]
        out[f"{name}.dr_ate_rmse"] = loc["dead_reckoning"]["ate_rmse"]
        out[f"{name}.map_accuracy"] = loc["map_score"]["accuracy"]
        out[f"{name}.map_cross_entropy"] = loc["map_score"]["cross_entropy"]
        if not topo:
            continue
        stats = extract_topology_files(
            load_free_space(work / name),
            work / f"{name}_topo",
            TopologyOptions(),
            prune_graph=True,
            force=True,
        )
        assert stats.pruned is not None
        out[f"{name}.regions"] = stats.unpruned.regions
        out[f"{name}.cycles"] = stats.unpruned.cycles
        out[f"{name}.pruned_regions"] = stats.pruned.regions
        out[f"{name}.pruned_cycles"] = stats.pruned.cycles
        loss = evaluate_loss_files(
            work / f"{name}_topo", work / f"{name}_loss", spacing=LOSS_SPACING, force=True
        )
        for key in ("loss_topological_percent", "loss_triplet_percent", "shortest_path_m"):
            out[f"{name}.{key}"] = getattr(loss.report, key)
    return out


def compare(got: dict[str, float], want: dict[str, float]) -> list[str]:
    """One line per figure that moved beyond its tolerance (or appeared or vanished)."""
    problems = []
    for key in sorted(set(got) | set(want)):
        if key not in got or key not in want:
            problems.append(f"{key}: only in {'the run' if key in got else 'the golden file'}")
            continue
        tol = TOLERANCES[key.split(".", 1)[1]]
        moved = got[key] - want[key]
        if abs(moved) > tol:
            problems.append(
                f"{key} moved from {want[key]:.4g} to {got[key]:.4g} ({moved:+.4g}; "
                f"tolerance {tol:g})"
            )
    return problems


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", type=Path, help="Write the figures as the new golden file.")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        figures = run(Path(tmp))
    text = json.dumps(figures, indent=2, sort_keys=True) + "\n"
    if args.write:
        args.write.parent.mkdir(parents=True, exist_ok=True)
        args.write.write_text(text)
    print(text, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
