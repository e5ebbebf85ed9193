"""The relation-metric table of `make intel`: our smoothed and forward-tracked trajectories, the
drifted odometry they started from, and the log's own corrected poses, beside the published
figures for this log.

    python tools/intel_report.py RUN_FOLDER RELATIONS TIME_OFFSET [LOG SEED ...]

With the source log and more seeds, the import with drift and the localization are repeated
for each of those seeds (into RUN_FOLDER/seed_N) and a second table gives the spread. RELATIONS
and LOG lie in the data folder, $THRUNMAP_DATA/real_logs/intel_lab (THRUNMAP_DATA defaults to
../shared/data; `make intel` passes them).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from thrunmap.evaluation.relations import RelationScore, relation_errors
from thrunmap.io.relations import Relation, read_relations
from thrunmap.io.tum import read_tum
from thrunmap.pipeline import CarmenImport, LocalizeJob, import_carmen, localize_log
from thrunmap.trajectory import Trajectory

# The relations are stamped at the raw log's 13,631 scan times; this log keeps 910 of its
# scans, so a relation is scored only where both its times lie within 0.02 s of a kept scan
# (interpolation over the seconds between kept scans would measure the interpolation), and
# only where no other time of the file lies that close to the same scan: the file pairs stamps
# 5-15 ms apart with 0.3 m of motion between them, and where the log kept one of such scans the
# relation measures the stamps (every trajectory scores it at its full length).
MAX_GAP = 0.02


def _score(
    trajectory: Trajectory, relations: list[Relation], offset: float, distinct: bool = True
) -> RelationScore:
    return relation_errors(
        trajectory, relations, time_offset=offset, max_gap=MAX_GAP, distinct_poses=distinct
    )


# Kümmerle et al. (2009), Table 2 ("Intel"), absolute translational error in metres.
PUBLISHED = [
    ("scan matching (published)", "0.220 +/- 0.296"),
    ("GMapping (published)", "0.070 +/- 0.083"),
    ("pose-graph methods (published)", "about 0.03"),
]


def _seeds(
    run: Path,
    source: Path,
    seeds: list[int],
    relations: list[Relation],
    offset: float,
    first: tuple[float, float],
) -> list[str]:
    """Import with drift from each seed, localize, and tabulate the relation errors.

    ``first`` is the main run's (forward, smoothed) translation error, for the mean over all
    seeds.
    """
    forward, smoothed = [first[0]], [first[1]]
    out = [
        "",
        "## Other drift seeds",
        "",
        "| drift seed | odometry: translation (m) | forward: translation (m) | "
        "smoothed: translation (m) | smoothed: rotation (deg) | ATE against the corrected "
        "poses, forward / smoothed (m) | closures accepted |",
        "|---|---|---|---|---|---|---|",
    ]
    for seed in seeds:
        folder = run / f"seed_{seed}"
        folder.mkdir(parents=True, exist_ok=True)
        log = folder / "intel.mcap"
        options = CarmenImport(
            drift=1.0, seed=seed, odometry_from="laser", truth_from_scans=True, force=True
        )
        import_carmen(source, log, options)
        job = LocalizeJob(sensor="laser", resolution=0.1, force=True, score=False, smooth=True)
        report = localize_log(log, folder / "localized", job).as_dict()
        loc = _score(read_tum(folder / "localized" / "trajectory.tum"), relations, offset)
        fwd = _score(read_tum(folder / "localized" / "forward.tum"), relations, offset)
        dr = _score(read_tum(folder / "localized" / "dead_reckoning.tum"), relations, offset)
        out.append(
            f"| {seed} | {dr.translation_mean:.3f} +/- {dr.translation_std:.3f} | "
            f"{fwd.translation_mean:.3f} +/- {fwd.translation_std:.3f} | "
            f"{loc.translation_mean:.3f} +/- {loc.translation_std:.3f} | "
            f"{loc.rotation_mean_deg:.2f} +/- {loc.rotation_std_deg:.2f} | "
            f"{report['forward']['ate_rmse']:.2f} / {report['localized']['ate_rmse']:.2f} | "
            f"{report['smoothing']['closures_accepted']} |"
        )
        forward.append(float(fwd.translation_mean or 0.0))
        smoothed.append(float(loc.translation_mean or 0.0))
    out += [
        "",
        f"Mean translation error over the {len(smoothed)} drift seeds (the run above and these): "
        f"forward {sum(forward) / len(forward):.3f} m, smoothed "
        f"{sum(smoothed) / len(smoothed):.3f} m.",
    ]
    return out


def main() -> int:
    if len(sys.argv) < 4:
        print(__doc__, file=sys.stderr)
        return 2
    run, relations_path, offset = Path(sys.argv[1]), Path(sys.argv[2]), float(sys.argv[3])
    for path in [relations_path, *(Path(a) for a in sys.argv[4:5])]:
        if not path.exists():
            print(
                f"Error: {path} not found (the Intel Research Lab data; set THRUNMAP_DATA)",
                file=sys.stderr,
            )
            return 1
    relations = read_relations(relations_path)
    rows: dict[str, RelationScore] = {}
    stamped: dict[str, RelationScore] = {}
    for name, path in (
        (
            "thrunmap localize --smooth (laser, drifted odometry)",
            run / "localized" / "trajectory.tum",
        ),
        ("its forward pass", run / "localized" / "forward.tum"),
        ("drifted odometry (its input)", run / "localized" / "dead_reckoning.tum"),
        ("the log's corrected poses (GMapping)", run / "reference.tum"),
    ):
        rows[name] = _score(read_tum(path), relations, offset)
        stamped[name] = _score(read_tum(path), relations, offset, distinct=False)
    first = next(iter(rows.values()))
    lines = [
        "# Intel Research Lab: relation metric",
        "",
        f"{first.scored + first.skipped_shared} of {len(relations)} relations have both times "
        f"among the log's scans (within {MAX_GAP} s). {first.skipped_shared} of them have a "
        "time that shares its scan with another time of the file (stamps 5-15 ms apart, 0.3 m "
        f"of motion between them): the table scores the other {first.scored}, and gives the "
        "score over all of them in its last column. The published figures use all relations "
        "of the raw log.",
        "",
        "| trajectory | translation (m) | rotation (deg) | translation, shared scans too (m) |",
        "|---|---|---|---|",
    ]
    for name, r in rows.items():
        a = stamped[name]
        lines.append(
            f"| {name} | {r.translation_mean:.3f} +/- {r.translation_std:.3f} | "
            f"{r.rotation_mean_deg:.2f} +/- {r.rotation_std_deg:.2f} | "
            f"{a.translation_mean:.3f} +/- {a.translation_std:.3f} |"
        )
    for name, value in PUBLISHED:
        lines.append(f"| {name} | {value} | | |")
    if len(sys.argv) > 4:
        main_run = (
            float(rows["its forward pass"].translation_mean or 0.0),
            float(first.translation_mean or 0.0),
        )
        seeds = [int(s) for s in sys.argv[5:]]
        lines += _seeds(run, Path(sys.argv[4]), seeds, relations, offset, main_run)
    text = "\n".join(lines) + "\n"
    (run / "relations.md").write_text(text)
    table = {name: r.as_dict() for name, r in rows.items()}
    (run / "relations.json").write_text(json.dumps(table, indent=2, sort_keys=True) + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
