"""Tables 2 and 3 of [Thr98] from `make loss-tables`: our figures on the ground-truth C-space
topologies of map1, map2 and map3 beside the paper's.

    python tools/loss_tables.py RESULTS_FOLDER
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from thrunmap.pipeline.plan import PAPER, ROWS

MAPS = ("map1", "map2", "map3")


def table(folder: Path, pruned: bool) -> str:
    name = "pruned" if pruned else "unpruned"
    head = "| | " + " | ".join(f"{m} ours | {m} [Thr98]" for m in MAPS) + " |"
    lines = [
        f"## Table {'3' if pruned else '2'}: {name} topological maps (ground-truth C-space)",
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
    """The unpruned maps planned by metric edge costs instead of hop count."""
    lines = [
        "## Metric edge costs (unpruned): loss against the hop-count plans",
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
    folder = Path(sys.argv[1])
    text = table(folder, False) + "\n" + table(folder, True) + "\n" + metric(folder)
    (folder / "tables.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
