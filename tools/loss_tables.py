"""Tables 2 and 3 of [Thr98]: our figures beside the paper's, for map1, map2 and map3.

    python tools/loss_tables.py GT_FOLDER                       # `make loss-tables`
    python tools/loss_tables.py GT_FOLDER --mapped DIR --out results   # `make table2 table3`

GT_FOLDER holds the runs on the ground-truth C-space topologies ({map}_unpruned, {map}_pruned,
{map}_metric); --mapped the runs on the topologies of the localized sonar maps (the same three
kinds). With --out, OUT/table2.md and OUT/table3.md give both (mapped first: the paper's maps
were built from estimated poses; table2.md also the metric planner's losses) and
OUT/tables.json the figures behind them.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from thrunmap.pipeline.plan import PAPER, ROWS

MAPS = ("map1", "map2", "map3")


def table(folder: Path, pruned: bool, what: str = "ground-truth C-space") -> str:
    name = "pruned" if pruned else "unpruned"
    head = "| | " + " | ".join(f"{m} ours | {m} [Thr98]" for m in MAPS) + " |"
    lines = [
        f"## Table {'3' if pruned else '2'}: {name} topological maps ({what})",
        "",
        head,
        "|---|" + "---|---|" * len(MAPS),
    ]
    reports = {m: json.loads((folder / f"{m}_{name}" / "loss.json").read_text()) for m in MAPS}
    for label, key, fmt in ROWS:
        cells = []
        for m in MAPS:
            ours = fmt.format(reports[m][key])
            paper = PAPER[m].get(key)
            cells.append(f"{ours} | {fmt.format(paper[1 if pruned else 0]) if paper else ''}")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    spacing = ", ".join(f"{m} every {reports[m]['spacing']} cells" for m in MAPS)
    lines += ["", f"Starts and goals: free cells on a grid, {spacing}."]
    return "\n".join(lines) + "\n"


def metric(folder: Path) -> str:
    """The unpruned maps planned by the metric planner instead of hop count."""
    lines = [
        "## The metric planner (unpruned): loss against the hop-count plans",
        "",
        "| | " + " | ".join(f"{m} hops | {m} metric" for m in MAPS) + " |",
        "|---|" + "---|---|" * len(MAPS),
    ]
    hops = {m: json.loads((folder / f"{m}_unpruned" / "loss.json").read_text()) for m in MAPS}
    cost = {m: json.loads((folder / f"{m}_metric" / "loss.json").read_text()) for m in MAPS}
    for label, key in (
        ("topological path (regions)", "topological_path_regions"),
        ("path with topological map (m)", "path_with_topological_map_m"),
        ("loss, topological planning (%)", "loss_topological_percent"),
        ("loss, triplet planning (%)", "loss_triplet_percent"),
        ("loss, total (%)", "loss_total_percent"),
    ):
        cells = [f"{hops[m][key]:.2f} | {cost[m][key]:.2f}" for m in MAPS]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main() -> int:
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("gt", type=Path)
    parser.add_argument("--mapped", type=Path, default=None)
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--what", default="localized sonar maps of one tour, seed 1")
    args = parser.parse_args()
    gt = args.gt
    if args.mapped is None or args.out is None:
        text = table(gt, False) + "\n" + table(gt, True) + "\n" + metric(gt)
        (gt / "tables.md").write_text(text)
        print(text)
        return 0
    mapped_what = args.what
    figures: dict[str, dict[str, object]] = {}
    for pruned, number in ((False, 2), (True, 3)):
        name = "pruned" if pruned else "unpruned"
        text = (
            f"# Table {number} ({name})\n\n"
            + table(args.mapped, pruned, mapped_what)
            + "\n"
            + table(gt, pruned)
        )
        if not pruned:
            text += (
                "\n"
                + metric(args.mapped).replace("(unpruned)", f"(unpruned, {mapped_what})")
                + "\n"
                + metric(gt).replace("(unpruned)", "(unpruned, ground-truth C-space)")
            )
        (args.out / f"table{number}.md").write_text(text)
        print(text)
        for m in MAPS:
            figures[f"{m}_{name}_mapped"] = json.loads(
                (args.mapped / f"{m}_{name}" / "loss.json").read_text()
            )
            figures[f"{m}_{name}_ground_truth"] = json.loads(
                (gt / f"{m}_{name}" / "loss.json").read_text()
            )
        for m in MAPS:
            if not pruned:
                figures[f"{m}_metric_mapped"] = json.loads(
                    (args.mapped / f"{m}_metric" / "loss.json").read_text()
                )
                figures[f"{m}_metric_ground_truth"] = json.loads(
                    (gt / f"{m}_metric" / "loss.json").read_text()
                )
    (args.out / "tables.json").write_text(json.dumps(figures, indent=1, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
