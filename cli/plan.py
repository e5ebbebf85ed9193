"""The plan command: one hierarchical query on a topology."""

from __future__ import annotations

from pathlib import Path

import click

from .options import emit_json, err_console, json_option, quiet_option


def _point(text: str, option: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise click.BadParameter(f"'{text}' is not X,Y in metres.", param_hint=option) from None
    return (x, y)


@click.command("plan")
@click.argument("topology", type=click.Path(path_type=Path, file_okay=False))
@click.option("--from", "start", required=True, metavar="X,Y", help="Start point (m, map frame).")
@click.option("--to", "goal", required=True, metavar="X,Y", help="Goal point (m, map frame).")
@click.option("--pruned", is_flag=True, help="Plan on the pruned topology.")
@click.option(
    "--png",
    type=click.Path(path_type=Path, dir_okay=False),
    default=None,
    help="Draw the regions, the hierarchical path (red) and the grid-optimal path (blue).",
)
@quiet_option
@json_option
def plan(
    topology: Path,
    start: str,
    goal: str,
    pruned: bool,
    png: Path | None,
    quiet: bool,
    as_json: bool,
) -> None:
    """Plan a path with the topological map, as [Thr98] section 3.2.

    The hop-count plan over the region graph, driven through by the triplet plans and, in the
    goal's region, the final-goal plan; beside it the shortest grid path (8-connected, no
    corner cutting). Prints both lengths, the loss and the region sequence.

    \b
    Examples:
      thrunmap plan topo/map1 --from 3,4 --to 25,12
      thrunmap plan topo/map1 --from 3,4 --to 25,12 --pruned --png plan.png --json
    """
    from thrunmap.pipeline.plan import plan_files

    result = plan_files(
        topology,
        _point(start, "--from"),
        _point(goal, "--to"),
        pruned=pruned,
        picture=png,
    )
    if as_json:
        emit_json(result)
        return
    console = err_console(quiet)
    console.print(
        f"regions {' -> '.join(str(r) for r in result['regions'])}: hierarchical "
        f"{result['hierarchical_length']:.2f} m, grid-optimal {result['optimal_length']:.2f} m, "
        f"loss {result['loss']:.2f} m ({result['loss_percent']:.1f} %)"
    )
