"""The plan stage: one hierarchical query on a topology folder, and the loss experiment."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np

from ..errors import ThrunmapError
from ..geometry import GridSpec
from ..io.topology import read_topology
from ..planning.hierarchy import PlanSummary, plan_query
from ..planning.loss import LossReport
from ._files import check_outputs

__all__ = [
    "LossExperiment",
    "PlanResult",
    "evaluate_loss_files",
    "loss_table",
    "plan_files",
]


def _cell(
    name: str, xy: tuple[float, float], labels: np.ndarray, spec: GridSpec
) -> tuple[int, int]:
    """Return the free cell at a world point; raise an error naming the nearest free cell."""
    from scipy import ndimage

    rows, cols = labels.shape
    r, c = spec.cell_from_point(xy[0], xy[1])
    free = labels >= 0
    if 0 <= r < rows and 0 <= c < cols and free[r, c]:
        return r, c
    _, (ir, ic) = ndimage.distance_transform_edt(~free, return_indices=True)
    rr, cc = min(max(r, 0), rows - 1), min(max(c, 0), cols - 1)
    nr, nc = int(ir[rr, cc]), int(ic[rr, cc])
    where = "outside the map" if not (0 <= r < rows and 0 <= c < cols) else "not in free space"
    nx, ny = spec.point_from_cell(nr, nc)
    raise ThrunmapError(
        f"The {name} point {xy[0]:g},{xy[1]:g} is {where}; the nearest free cell is at "
        f"{nx:.2f},{ny:.2f}."
    )


@dataclass(frozen=True)
class PlanResult:
    """One query planned on a topology folder (``plan``).

    Attributes
    ----------
    topology : str
        The folder.
    pruned, metric : bool
        The pruned topology; the metric planner's region sequence instead of hop count.
    looked_up : bool
        The region plan and triplet legs came from the folder's plan tables.
    start, goal : list of float
        The cell centres (x, y) of the start and goal cells, metres, world frame.
    summary : PlanSummary
        The region sequence, lengths and loss.
    hierarchical_path, optimal_path : list of list of float
        The two paths as cell centres (x, y), metres, world frame.
    """

    topology: str
    pruned: bool
    metric: bool
    looked_up: bool
    start: list[float]
    goal: list[float]
    summary: PlanSummary
    hierarchical_path: list[list[float]]
    optimal_path: list[list[float]]

    def as_dict(self) -> dict[str, Any]:
        """Return the result as a JSON object (``plan --json``)."""
        return {
            "topology": self.topology,
            "pruned": self.pruned,
            "metric": self.metric,
            "looked_up": self.looked_up,
            "from": self.start,
            "to": self.goal,
            **self.summary.as_dict(),
            "hierarchical_path": self.hierarchical_path,
            "optimal_path": self.optimal_path,
        }


def plan_files(
    topology: Path,
    start_xy: tuple[float, float],
    goal_xy: tuple[float, float],
    *,
    pruned: bool = False,
    picture: Path | None = None,
    metric: bool = False,
    force: bool = False,
) -> PlanResult:
    """Plan between two world points on a topology folder; optionally draw both paths.

    Parameters
    ----------
    topology : Path
        A folder written by extract-topology.
    start_xy, goal_xy : (float, float)
        World points (x, y), metres; each must lie in free space.
    pruned : bool
        Plan on the pruned topology.
    picture : Path, optional
        Draw the regions and both paths into this PNG.
    metric : bool
        Choose the region sequence with the metric planner (shortest paths over the critical
        lines, for these two cells; docs/planning.md) instead of hop count.
    force : bool
        Replace an existing ``picture``.

    Returns
    -------
    PlanResult
        The query's cells, region sequence, both paths (metres, world frame) and the loss.
    """
    from ..planning.metric import LineGraph, lines_from_topology

    check_outputs(picture, force=force)
    topo = read_topology(topology, pruned=pruned)
    labels, spec = topo.labels, topo.spec
    start = _cell("start", start_xy, labels, spec)
    goal = _cell("goal", goal_xy, labels, spec)
    # The hop-count plans were tabulated by extract-topology; metric ones are planned here,
    # and driven by the same triplet and final-goal planners (computed, not looked up).
    graph = LineGraph(labels, lines_from_topology(topo)) if metric else None
    tables = None if metric else topo.tables
    plan = plan_query(labels, topo.neighbours, start, goal, graph, tables)

    def world(cells: list[tuple[int, int]]) -> list[list[float]]:
        xy = spec.points_from_cells(np.array(cells, dtype=np.int64).reshape(-1, 2))
        return cast(list[list[float]], xy.tolist())

    result = PlanResult(
        topology=str(topology),
        pruned=pruned,
        metric=metric,
        looked_up=tables is not None,
        start=world([start])[0],
        goal=world([goal])[0],
        summary=plan.summary(spec.resolution),
        hierarchical_path=world(plan.path),
        optimal_path=world(plan.optimal),
    )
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


def loss_table(report: LossReport, paper: str | None, pruned: bool) -> str:
    """Write the report as a Markdown table, with [Thr98]'s column beside it when asked.

    Parameters
    ----------
    report : LossReport
        The figures of the loss experiment, lengths in metres.
    paper : {"map1", "map2", "map3"} or None
        Put [Thr98]'s column for this map beside ours.
    pruned : bool
        Take the paper's pruned column (Table 3) instead of Table 2's.

    Returns
    -------
    str
        Markdown, one row per line of the paper's tables, ending in a newline.
    """
    head = "| | ours |" + (f" [Thr98] {paper} |" if paper else "")
    lines = [head, "|---|---|" + ("---|" if paper else "")]
    for label, key, fmt in ROWS:
        row = f"| {label} | {fmt.format(getattr(report, key))} |"
        if paper:
            value = PAPER[paper].get(key)
            row += f" {fmt.format(value[1 if pruned else 0])} |" if value else " |"
        lines.append(row)
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class LossExperiment:
    """The loss experiment on one topology folder (``evaluate-loss``).

    Attributes
    ----------
    topology : str
        The folder.
    pruned, metric : bool
        The pruned topology; the metric planner instead of hop count.
    paper : str or None
        The map whose [Thr98] column loss.md shows.
    report : LossReport
        The figures.
    """

    topology: str
    pruned: bool
    paper: str | None
    metric: bool
    report: LossReport

    def as_dict(self, *, seconds: bool = True) -> dict[str, Any]:
        """Return the experiment as a JSON object.

        ``loss.json`` is written without ``seconds`` (timings differ between runs), ``--json``
        prints it with.

        Parameters
        ----------
        seconds : bool
            Include the stage timings.

        Returns
        -------
        dict of str to Any
            The report's fields, then ``topology``, ``pruned``, ``paper``, ``metric`` (and
            ``seconds``).
        """
        return {
            **self.report.as_dict(seconds=False),
            "topology": self.topology,
            "pruned": self.pruned,
            "paper": self.paper,
            "metric": self.metric,
            **({"seconds": dict(self.report.seconds)} if seconds else {}),
        }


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
    progress: Callable[[float], None] | None = None,
    scheduler: str | None = None,
    engine: str = "auto",
) -> LossExperiment:
    """Run the loss experiment on a topology folder and write ``out``.

    Writes loss.json, loss.csv (the loss by shortest-path length), loss.md (the table) and
    loss.png (Fig. 18-20). The hop-count region plans and triplet plans are read from the
    folder's plan tables (checked against its regions and graph); metric plans (one per
    start and goal cell) and their triplet plans are computed.

    Parameters
    ----------
    topology : Path
        A folder written by extract-topology.
    out : Path
        The folder to write (atomically).
    pruned : bool
        Evaluate the pruned topology.
    spacing : float
        Starts and goals are the free cells of a grid this many cells apart.
    bin_width : float
        Width (m) of the shortest-path length bins.
    paper : {"map1", "map2", "map3"} or None
        Put [Thr98]'s column beside ours in loss.md.
    force : bool
        Replace ``out`` if it exists.
    jobs : int
        Processes for the searches (workers of the local Dask cluster with
        a local ``scheduler``).
    metric : bool
        Plan each pair's region sequence with the metric planner (docs/planning.md).
    progress : callable, optional
        Called with the fraction of the start samples done (0 to 1).
    scheduler : str, optional
        Run the blocks of starts on Dask: a scheduler's address, ``"local"`` or
        ``"local-processes"`` (docs/planning.md, "Scale").
    engine : {"auto", "kernel", "scipy"}
        The grid-shortest search (:mod:`thrunmap.planning.gridsearch`).

    Returns
    -------
    LossExperiment
        The folder, the options and the report, lengths in metres.
    """
    from ..planning.loss import evaluate_loss, sample_cells
    from ..planning.metric import LineGraph, lines_from_topology
    from ..render import render_loss_plot
    from ._files import output_folder

    check_outputs(out, force=force)
    topo = read_topology(topology, pruned=pruned)
    cells = sample_cells(topo.labels >= 0, spacing)
    starts = len(cells)
    if starts < 2:
        raise ThrunmapError(
            f"Topology '{topology}': a grid every {spacing:g} cells holds {starts} free cell"
            f"{'' if starts == 1 else 's'}, so there are no start/goal pairs to measure; "
            "lower --spacing."
        )
    report = evaluate_loss(
        topo.labels,
        topo.neighbours,
        topo.spec.resolution,
        spacing=spacing,
        bin_width=bin_width,
        jobs=jobs,
        metric=LineGraph(topo.labels, lines_from_topology(topo)) if metric else None,
        tables=None if metric else topo.tables,
        progress=progress,
        scheduler=scheduler,
        engine=engine,
    )
    result = LossExperiment(str(topology), pruned, paper, metric, report)
    csv = ["from_m,to_m,experiments,topological_loss_m,triplet_loss_m"]
    csv += [
        f"{b.from_m:g},{b.to_m:g},{b.experiments},{b.topological_m:.6f},{b.triplet_m:.6f}"
        for b in report.loss_by_length
    ]
    with output_folder(out, force=force) as part:
        (part / "loss.json").write_text(
            json.dumps(result.as_dict(seconds=False), indent=2, sort_keys=True) + "\n"
        )
        (part / "loss.csv").write_text("\n".join(csv) + "\n")
        (part / "loss.md").write_text(loss_table(report, paper, pruned))
        render_loss_plot(report.loss_by_length).save(part / "loss.png", format="PNG")
    return result
