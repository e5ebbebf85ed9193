"""The plan stage: one hierarchical query on a topology folder."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ThrunmapError
from ..planning.hierarchy import PlanTables, plan_query


def load_topology(
    folder: Path, pruned: bool
) -> tuple[np.ndarray, list[list[int]], float, tuple[float, float], dict[str, Any]]:
    name = "topology_pruned" if pruned else "topology"
    meta_path, labels_path = (
        folder / f"{name}.json",
        folder / f"regions{'_pruned' if pruned else ''}.npy",
    )
    if not meta_path.exists() or not labels_path.exists():
        hint = " (extract it with --prune)" if pruned else ""
        raise ThrunmapError(
            f"'{folder}' has no {meta_path.name} and {labels_path.name}; give a folder written "
            f"by 'thrunmap extract-topology'{hint}."
        )
    try:
        meta = json.loads(meta_path.read_text())
        labels = np.load(labels_path)
        resolution = float(meta["graph"]["resolution"])
        origin = (float(meta["graph"]["origin"][0]), float(meta["graph"]["origin"][1]))
        n = len(meta["nodes"])
        neighbours: list[set[int]] = [set() for _ in range(n)]
        for link in meta["links"]:
            a, b = int(link["source"]), int(link["target"])
            neighbours[a].add(b)
            neighbours[b].add(a)
    except (OSError, ValueError, KeyError, TypeError, IndexError) as err:
        raise ThrunmapError(f"Topology '{folder}' cannot be read ({err}).") from err
    if labels.ndim != 2 or int(labels.max(initial=-1)) >= n:
        raise ThrunmapError(
            f"Topology '{folder}': {labels_path.name} does not match {meta_path.name} "
            "(regions beyond the graph's nodes); extract the topology again."
        )
    return labels.astype(np.int32), [sorted(s) for s in neighbours], resolution, origin, meta


def _cell(
    name: str, xy: tuple[float, float], labels: np.ndarray, res: float, origin: tuple[float, float]
) -> tuple[int, int]:
    """The free cell at a world point, or an error naming the nearest free cell."""
    from scipy import ndimage

    rows, cols = labels.shape
    r = int(np.floor((xy[1] - origin[1]) / res))
    c = int(np.floor((xy[0] - origin[0]) / res))
    free = labels >= 0
    if 0 <= r < rows and 0 <= c < cols and free[r, c]:
        return r, c
    _, (ir, ic) = ndimage.distance_transform_edt(~free, return_indices=True)
    rr, cc = min(max(r, 0), rows - 1), min(max(c, 0), cols - 1)
    nr, nc = int(ir[rr, cc]), int(ic[rr, cc])
    where = "outside the map" if not (0 <= r < rows and 0 <= c < cols) else "not in free space"
    nx, ny = origin[0] + (nc + 0.5) * res, origin[1] + (nr + 0.5) * res
    raise ThrunmapError(
        f"The {name} point {xy[0]:g},{xy[1]:g} is {where}; the nearest free cell is at "
        f"{nx:.2f},{ny:.2f}."
    )


def plan_files(
    topology: Path,
    start_xy: tuple[float, float],
    goal_xy: tuple[float, float],
    *,
    pruned: bool = False,
    picture: Path | None = None,
    metric: bool = False,
) -> dict[str, Any]:
    """Plan between two world points on a topology folder; optionally draw both paths. With
    ``metric`` the region sequence minimises metric edge costs instead of hops."""
    from ..planning.hierarchy import edge_costs

    labels, neighbours, res, origin, meta = load_topology(topology, pruned)
    start = _cell("start", start_xy, labels, res, origin)
    goal = _cell("goal", goal_xy, labels, res, origin)
    costs = edge_costs(meta) if metric else None
    # The hop-count plans were tabulated by extract-topology; metric ones are planned here.
    table_path = topology / ("plans_pruned.npz" if pruned else "plans.npz")
    tables = PlanTables.load(table_path) if table_path.exists() and not metric else None
    plan = plan_query(labels, neighbours, start, goal, costs, tables)

    def world(cells: list[tuple[int, int]]) -> list[list[float]]:
        return [[origin[0] + (c + 0.5) * res, origin[1] + (r + 0.5) * res] for r, c in cells]

    result: dict[str, Any] = {
        "topology": str(topology),
        "pruned": pruned,
        "metric": metric,
        "looked_up": tables is not None,
        "from": world([start])[0],
        "to": world([goal])[0],
        **plan.as_dict(res),
        "hierarchical_path": world(plan.path),
        "optimal_path": world(plan.optimal),
    }
    if picture is not None:
        from ..render import atomic_save_image, render_plan

        atomic_save_image(render_plan(labels, plan.path, plan.optimal), picture)
    return result


# [Thr98] Tables 2 and 3 as PAPER_NOTES section 4 restates them: (regular, pruned).
PAPER: dict[str, dict[str, tuple[float, float]]] = {
    "map1": {
        "grid_cells": (27280, 27280),
        "regions": (67, 40),
        "triplets": (626, 222),
        "shortest_path_m": (15.87, 15.87),
        "shortest_path_cells": (94.2, 94.2),
        "topological_path_regions": (7.84, 6.12),
        "path_with_topological_map_m": (16.38, 16.51),
        "loss_topological_percent": (1.82, 3.11),
        "loss_triplet_percent": (1.42, 0.94),
        "loss_total_percent": (3.24, 4.05),
        "experiments": (23881062, 23881062),
        "complexity_grid": (2.56e6, 2.56e6),
        "complexity_topological": (525, 245),
        "complexity_factor": (4.89e3, 1.05e4),
    },
    "map2": {
        "grid_cells": (20535, 20535),
        "regions": (22, 10),
        "triplets": (184, 30),
        "shortest_path_m": (9.42, 9.42),
        "shortest_path_cells": (84.8, 84.8),
        "topological_path_regions": (4.82, 3.25),
        "path_with_topological_map_m": (9.53, 9.45),
        "loss_topological_percent": (0.00, 0.00),
        "loss_triplet_percent": (1.19, 0.37),
        "loss_total_percent": (1.19, 0.37),
        "experiments": (1928540, 1928540),
        "complexity_grid": (1.74e6, 1.74e6),
        "complexity_topological": (106, 32.5),
        "complexity_factor": (1.64e4, 5.36e4),
    },
    "map3": {
        "grid_cells": (19236, 19236),
        "regions": (39, 19),
        "triplets": (352, 166),
        "shortest_path_m": (11.55, 11.55),
        "shortest_path_cells": (68.5, 68.5),
        "topological_path_regions": (6.99, 4.65),
        "path_with_topological_map_m": (11.65, 12.20),
        "loss_topological_percent": (0.03, 0.83),
        "loss_triplet_percent": (1.28, 5.22),
        "loss_total_percent": (1.31, 6.05),
        "experiments": (4576435, 4576435),
        "complexity_grid": (1.32e6, 1.32e6),
        "complexity_topological": (273, 88.4),
        "complexity_factor": (4.83e3, 1.49e4),
    },
}

ROWS = (
    ("grid cells", "grid_cells", "{:,.0f}"),
    ("regions", "regions", "{:,.0f}"),
    ("triplets", "triplets", "{:,.0f}"),
    ("shortest path (m)", "shortest_path_m", "{:.2f}"),
    ("shortest path (cell lengths)", "shortest_path_cells", "{:.1f}"),
    ("topological path (regions)", "topological_path_regions", "{:.2f}"),
    ("path with topological map (m)", "path_with_topological_map_m", "{:.2f}"),
    ("loss, topological planning (%)", "loss_topological_percent", "{:.2f}"),
    ("loss, triplet planning (%)", "loss_triplet_percent", "{:.2f}"),
    ("loss, total (%)", "loss_total_percent", "{:.2f}"),
    ("loss-free experiments", "loss_free_fraction", "{:.1%}"),
    ("largest loss (m)", "max_loss_m", "{:.2f}"),
    ("experiments", "experiments", "{:,.0f}"),
    ("experiments not reaching the goal", "not_reached", "{:,.0f}"),
    ("complexity, grid planning", "complexity_grid", "{:.3g}"),
    ("complexity, topological planning", "complexity_topological", "{:.3g}"),
    ("factor", "complexity_factor", "{:.3g}"),
)


def loss_table(report: dict[str, Any], paper: str | None, pruned: bool) -> str:
    """The report as a Markdown table, with the paper's column beside it when asked."""
    head = "| | ours |" + (f" [Thr98] {paper} |" if paper else "")
    lines = [head, "|---|---|" + ("---|" if paper else "")]
    for label, key, fmt in ROWS:
        row = f"| {label} | {fmt.format(report[key])} |"
        if paper:
            value = PAPER[paper].get(key)
            row += f" {fmt.format(value[1 if pruned else 0])} |" if value else " |"
        lines.append(row)
    return "\n".join(lines) + "\n"


def evaluate_loss_files(
    topology: Path,
    out: Path,
    *,
    pruned: bool = False,
    spacing: float = 1.0,
    bin_width: float = 2.0,
    paper: str | None = None,
    force: bool = False,
    jobs: int = 2,
    metric: bool = False,
) -> dict[str, Any]:
    """Run the loss experiment on a topology folder and write ``out``: loss.json, loss.csv
    (the loss by shortest-path length), loss.md (the table) and loss.png (Fig. 18-20)."""
    from ..planning.loss import evaluate_loss
    from ..render import render_loss_plot
    from ._files import output_folder

    if out.exists() and not force:
        raise ThrunmapError(f"Output folder '{out}' exists; pass --force to replace it.")
    from ..planning.hierarchy import edge_costs

    labels, neighbours, res, _, meta = load_topology(topology, pruned)
    report = evaluate_loss(
        labels,
        neighbours,
        res,
        spacing=spacing,
        bin_width=bin_width,
        jobs=jobs,
        costs=edge_costs(meta) if metric else None,
    )
    report.update({"topology": str(topology), "pruned": pruned, "paper": paper, "metric": metric})
    seconds = report.pop("seconds")
    csv = ["from_m,to_m,experiments,topological_loss_m,triplet_loss_m"]
    csv += [
        f"{b['from_m']:g},{b['to_m']:g},{b['experiments']},{b['topological_m']:.6f},"
        f"{b['triplet_m']:.6f}"
        for b in report["loss_by_length"]
    ]
    with output_folder(out, force=force) as part:
        (part / "loss.json").write_text(json.dumps(report, indent=2, sort_keys=True) + "\n")
        (part / "loss.csv").write_text("\n".join(csv) + "\n")
        (part / "loss.md").write_text(loss_table(report, paper, pruned))
        render_loss_plot(report["loss_by_length"]).save(part / "loss.png", format="PNG")
    # Timings go to the caller, not into the folder.
    return {**report, "seconds": seconds}
