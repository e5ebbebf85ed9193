"""The plan command: one hierarchical query on a topology."""

from __future__ import annotations

from pathlib import Path

import click

from .options import (
    FiniteFloatRange,
    emit_json,
    err_console,
    force_option,
    json_option,
    parse_point,
    progress_bar,
    quiet_option,
)


@click.command("plan")
@click.argument("topology", type=click.Path(path_type=Path, file_okay=False))
@click.option("--from", "start", required=True, metavar="X,Y", help="Start point (m, map frame).")
@click.option("--to", "goal", required=True, metavar="X,Y", help="Goal point (m, map frame).")
@click.option("--pruned", is_flag=True, help="Plan on the pruned topology.")
@click.option(
    "--metric",
    is_flag=True,
    help="Choose the region sequence by length instead of the paper's hop count: shortest "
    "paths over the critical lines, door to door, for these two points.",
)
@click.option(
    "--png",
    type=click.Path(path_type=Path, dir_okay=False),
    default=None,
    help="Draw the regions, the hierarchical path (red) and the grid-optimal path (blue).",
)
@force_option("Replace an existing --png file.")
@quiet_option
@json_option
def plan(
    topology: Path,
    start: str,
    goal: str,
    pruned: bool,
    metric: bool,
    png: Path | None,
    force: bool,
    quiet: bool,
    as_json: bool,
) -> None:
    """Plan a path with the topological map, as [Thr98] section 3.2.

    The hop-count plan over the region graph (with --metric the shortest path over the
    critical lines), driven through by the triplet plans and, in the goal's region, the
    final-goal plan; beside it the shortest grid path (8-connected, no
    corner cutting). Prints both lengths, the loss and the region sequence.

    \b
    Examples:
      thrunmap plan topo/map1 --from 3,4 --to 25,12
      thrunmap plan topo/map1 --from 3,4 --to 25,12 --pruned --png plan.png --json
    """
    from thrunmap.pipeline.plan import plan_files

    result = plan_files(
        topology,
        parse_point(start, "--from"),
        parse_point(goal, "--to"),
        pruned=pruned,
        picture=png,
        metric=metric,
        force=force,
    )
    if as_json:
        emit_json(result.as_dict())
        return
    console = err_console(quiet)
    s = result.summary
    console.print(
        f"regions {' -> '.join(str(r) for r in s.regions)}: hierarchical "
        f"{s.hierarchical_length:.2f} m, grid-optimal {s.optimal_length:.2f} m, "
        f"loss {s.loss:.2f} m ({s.loss_percent:.1f} %)"
    )


@click.command("evaluate-loss")
@click.argument("topology", type=click.Path(path_type=Path, file_okay=False))
@click.option(
    "--out",
    "-o",
    type=click.Path(path_type=Path, file_okay=False),
    required=True,
    help="Folder to write (loss.json, loss.csv, loss.md, loss.png).",
)
@click.option("--pruned", is_flag=True, help="Evaluate the pruned topology.")
@click.option(
    "--metric",
    is_flag=True,
    help="Plan each pair's region sequence by length (shortest paths over the critical "
    "lines, door to door) instead of hop count.",
)
@click.option(
    "--spacing",
    type=FiniteFloatRange(1, 1000),
    default=4.0,
    show_default=True,
    help="Starts and goals are the free cells of a grid this many cells apart (need not be "
    "whole: 2.34 gives map1's ground truth 24.4 million pairs, the paper had 23.9 million).",
)
@click.option("--all-pairs", is_flag=True, help="Every pair of free cells (--spacing 1).")
@click.option(
    "--bin-width",
    type=FiniteFloatRange(0, None, min_open=True),
    default=2.0,
    show_default=True,
    help="Width (m) of the shortest-path length bins of the loss distribution.",
)
@click.option(
    "--paper",
    type=click.Choice(["map1", "map2", "map3"]),
    default=None,
    help="Put the paper's column for this map beside ours in loss.md.",
)
@click.option(
    "--jobs",
    type=click.IntRange(1, 64),
    default=2,
    show_default=True,
    help="Processes for the blocks of starts (with --scheduler local: the Dask workers).",
)
@click.option(
    "--scheduler",
    metavar="ADDRESS|local|local-processes",
    default=None,
    help="Run the blocks of starts as tasks on Dask: the address of a running scheduler "
    "(tcp://host:8786; its workers need this thrunmap installed), 'local' for a "
    "LocalCluster of --jobs worker threads in this process (the searches release the GIL), "
    "or 'local-processes' for --jobs worker processes. Same results as a local run.",
)
@click.option(
    "--engine",
    type=click.Choice(["auto", "kernel", "scipy"]),
    default="auto",
    show_default=True,
    help="Grid-shortest search: the compiled bucket-queue kernel (numba), scipy's Dijkstra "
    "(the reference), or the kernel where numba is installed. Same lengths.",
)
@force_option()
@quiet_option
@json_option
def evaluate_loss(
    topology: Path,
    out: Path,
    pruned: bool,
    metric: bool,
    spacing: float,
    all_pairs: bool,
    bin_width: float,
    paper: str | None,
    jobs: int,
    scheduler: str | None,
    engine: str,
    force: bool,
    quiet: bool,
    as_json: bool,
) -> None:
    """The loss and efficiency experiment of [Thr98] section 4 (Tables 2 and 3).

    For every ordered pair of start and goal cells on an evenly spaced grid of free cells:
    the shortest grid path, the shortest path through the plan's regions in order (the
    hop-count plan, or with --metric each pair's metric plan),
    and the path the triplet and final-goal planners drive. Reports the mean lengths, the
    losses (topological: plan-constrained minus shortest; triplet: driven minus
    plan-constrained; as mean ratios and as ratios of means), the loss-free fraction, the
    largest loss, the loss by path length (Fig. 18-20), the backup-count complexity, and the
    time each stage took. Pairs that do not reach their goal are counted.

    \b
    Examples:
      thrunmap evaluate-loss topo/map1 --out loss/map1 --paper map1
      thrunmap evaluate-loss topo/map1 --pruned --spacing 2 --out loss/map1_pruned
      thrunmap evaluate-loss topo/map1 --all-pairs --scheduler tcp://head:8786 --out loss/all
    """
    from thrunmap.pipeline.plan import evaluate_loss_files, loss_table

    with progress_bar(1.0, "measuring pairs", quiet=quiet) as tick:
        result = evaluate_loss_files(
            topology,
            out,
            pruned=pruned,
            spacing=1.0 if all_pairs else spacing,
            bin_width=bin_width,
            paper=paper,
            force=force,
            jobs=jobs,
            metric=metric,
            progress=tick,
            scheduler=scheduler,
            engine=engine,
        )
    if as_json:
        emit_json(result.as_dict())
        return
    console = err_console(quiet)
    report = result.report
    console.print(loss_table(report, paper, pruned), markup=False)
    seconds = report.seconds
    total = sum(seconds.values())
    per_pair = 1e9 * total / max(report.experiments, 1)
    stages = ", ".join(f"{k} {v:.1f} s" for k, v in seconds.items())
    console.print(f"{total:.1f} s ({stages}); {per_pair:,.0f} ns per pair", markup=False)
    # One query: grid planning needs a search from its start; the hierarchical planner looks
    # its plan and legs up (the triplet tables are built once).
    grid_ms = 1000 * seconds.get("grid search", 0.0) * jobs / max(report.samples, 1)
    lookup_ns = 1e9 * seconds.get("pairs", 0.0) / max(report.experiments, 1)
    console.print(
        f"per query: grid planning {grid_ms:.2f} ms (one grid search, one core) against "
        f"hierarchical look-up {lookup_ns:,.0f} ns; backup-count complexity ratio "
        f"{report.complexity_factor:.3g}",
        markup=False,
    )
