"""Commands around occupancy grids: build-grid, score-map."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from thrunmap.pipeline.grid import GridOptions

from .options import (
    FiniteFloatRange,
    emit_json,
    err_console,
    force_option,
    gamma_option,
    integration_option,
    json_option,
    model_option,
    out_console,
    progress_bar,
    quiet_option,
    resolution_option,
    sensor_option,
    topic_options,
)

if TYPE_CHECKING:
    from thrunmap.evaluation.scoring import MapScore


def _extent(text: str | None) -> tuple[float, float, float, float] | None:
    if text is None:
        return None
    try:
        x0, y0, x1, y1 = (float(v) for v in text.split(","))
    except ValueError:
        raise click.BadParameter(
            f"'{text}' is not XMIN,YMIN,XMAX,YMAX in metres.", param_hint="--extent"
        ) from None
    if not all(math.isfinite(v) for v in (x0, y0, x1, y1)):
        raise click.BadParameter(f"'{text}' is not four finite numbers.", param_hint="--extent")
    if not (x1 > x0 and y1 > y0):
        raise click.BadParameter(
            f"'{text}': XMAX must exceed XMIN and YMAX YMIN.", param_hint="--extent"
        )
    return (x0, y0, x1, y1)


def _print_score(console: Any, score: MapScore) -> None:
    console.print(
        f"score on {score.explored_cells:,} explored cells: cross-entropy "
        f"{score.cross_entropy:.3f}, accuracy {score.accuracy:.3f}, AUC {score.auc:.3f}; "
        f"{score.free_explored_fraction:.1%} of the free C-space explored"
    )
    console.print(
        f"for planning: {score.false_free_beyond_fraction:.1%} of the free cells beyond walls "
        f"({score.false_free_outside_fraction:.1%} outside the building), "
        f"wall recall {score.wall_recall:.1%}, {score.false_openings} false opening(s), "
        f"largest free piece {score.largest_free_component:,} cells "
        f"(true free C-space {score.grid_free_cells:,} cells of this grid)"
    )


@click.command("build-grid")
@click.argument("log", type=click.Path(path_type=Path))
@click.option(
    "--out",
    "-o",
    type=click.Path(path_type=Path, file_okay=False),
    required=True,
    help="Map folder to write (map.yaml, map.pgm, map.npz, map.png, ...).",
)
@click.option(
    "--poses",
    default="odom",
    show_default=True,
    help="Where the scans were taken: odom, truth (simulated logs), or a TUM file.",
)
@sensor_option()
@model_option
@resolution_option()
@click.option(
    "--extent",
    default=None,
    metavar="XMIN,YMIN,XMAX,YMAX",
    help="Map extent in metres (default: the trajectory plus the sensor range).",
)
@gamma_option()
@click.option(
    "--init-map",
    type=click.Path(path_type=Path, exists=False),
    default=None,
    help="Continue from this map folder.",
)
@click.option(
    "--mcap",
    "mcap_out",
    type=click.Path(path_type=Path, dir_okay=False),
    default=None,
    help="Also write the map as nav_msgs/msg/OccupancyGrid on /map.",
)
@click.option(
    "--update-margin",
    type=FiniteFloatRange(0, 0.5, max_open=True),
    default=GridOptions().update_margin,
    show_default=True,
    help="A scan updates a cell only where its local P(occupied) "
    "differs from 0.5 by more than this (weak evidence is left out).",
)
@integration_option
@force_option()
@click.option("--no-score", is_flag=True, help="Do not score against the log's ground truth.")
@topic_options
@quiet_option
@json_option
def build_grid(
    log: Path,
    out: Path,
    poses: str,
    sensor: str,
    model: Path | None,
    resolution: float,
    extent: str | None,
    gamma: float,
    init_map: Path | None,
    mcap_out: Path | None,
    update_margin: float,
    integration: str,
    force: bool,
    no_score: bool,
    sonar_topic: str,
    laser_topic: str,
    odom_topic: str,
    truth_topic: str,
    quiet: bool,
    as_json: bool,
) -> None:
    """Integrate a log's scans into a Bayesian occupancy grid.

    Each scan's local interpretation is added in log-odds at its pose, with all earlier
    evidence decayed by GAMMA per scan. With --integration walls (the default) a scan's
    free evidence is held back 100 scans and then stops at cells the map holds as occupied
    (P >= 0.7) on its ray, so specular readings do not clear space behind known walls;
    --integration paper adds every scan as the paper does. Writes OUT/map.yaml + map.pgm
    (ROS map_server, trinary), map.npz (probabilities, log-odds, explored mask), map.png,
    map_relief.png, and, when the log carries its world, map_score.json (cross-entropy,
    accuracy and AUC on explored cells against the ground-truth C-space, and the planner's
    scores: free space beyond walls, wall recall, false openings, the largest free piece).

    \b
    Examples:
      thrunmap build-grid sample_logs/map1_sonar.mcap --poses truth --out maps/map1
      thrunmap build-grid run.mcap --sensor classic --out maps/classic
      thrunmap build-grid run.mcap --poses localized.tum --out maps/localized
      thrunmap build-grid loop.mcap --sensor laser --resolution 0.1 --out maps/loop
      thrunmap build-grid door2.mcap --init-map maps/door1 --out maps/door2 --mcap map.mcap
    """
    from thrunmap.io.records import TopicNames
    from thrunmap.pipeline import GridOptions
    from thrunmap.pipeline import build_grid as run_build

    if poses not in ("odom", "truth") and not Path(poses).exists():
        raise click.BadParameter(
            f"'{poses}' is neither odom, truth nor an existing TUM file.", param_hint="--poses"
        )
    if sensor == "laser" and model is not None:
        raise click.UsageError("--model applies to the sonar network, not to --sensor laser.")
    options = GridOptions(
        poses=poses,
        sensor=sensor,
        model=model,
        resolution=resolution,
        extent=_extent(extent),
        gamma=gamma,
        init_map=init_map,
        mcap=mcap_out,
        force=force,
        score=not no_score,
        update_margin=update_margin,
        integration=integration,
    )
    topics = TopicNames(sonar=sonar_topic, laser=laser_topic, odom=odom_topic, truth=truth_topic)
    console = err_console(quiet or as_json)
    with progress_bar(1.0, "integrating", quiet=quiet or as_json) as tick:
        result = run_build(log, out, options, topics=topics, progress=tick)
    if as_json:
        emit_json(result.as_dict())
        return
    console.print(
        f"[bold]{out}[/]: {result.scans} scans ({poses} poses, {sensor}) into "
        f"{result.cols} x {result.rows} cells at {resolution:g} m, "
        f"{result.explored_cells:,} explored"
    )
    if result.score is not None:
        _print_score(console, result.score)


@click.command("score-map")
@click.argument("map_folder", type=click.Path(path_type=Path))
@click.argument("log", type=click.Path(path_type=Path))
@click.option(
    "--align",
    is_flag=True,
    help="Place the map by the best rigid fit of its own trajectory (MAP/trajectory.tum, as "
    "localize writes it) onto the true poses, not by its first pose: the map's shape without "
    "its frame's error, as an aligned ATE.",
)
@click.option(
    "--png",
    type=click.Path(path_type=Path, dir_okay=False),
    default=None,
    help="Draw the map with where it is wrong for a planner: free cells beyond walls red, "
    "wall faces it does not call occupied orange, the true free C-space's edge blue.",
)
@force_option("Replace an existing --png file.")
@topic_options
@json_option
def score_map(
    map_folder: Path,
    log: Path,
    align: bool,
    png: Path | None,
    force: bool,
    sonar_topic: str,
    laser_topic: str,
    odom_topic: str,
    truth_topic: str,
    as_json: bool,
) -> None:
    """Score a map folder against the ground truth of a simulated log.

    The map is placed in the world by its first pose (the anchor in map.npz) unless
    --align is given.

    \b
    Examples:
      thrunmap score-map maps/map1 sample_logs/map1_sonar.mcap
      thrunmap score-map maps/localized run.mcap --json
      thrunmap score-map maps/localized run.mcap --align --png errors.png
    """
    from thrunmap.io.records import TopicNames
    from thrunmap.pipeline import score_map_files

    topics = TopicNames(sonar=sonar_topic, laser=laser_topic, odom=odom_topic, truth=truth_topic)
    score = score_map_files(map_folder, log, topics=topics, align=align, picture=png, force=force)
    if as_json:
        emit_json({**score.as_dict(), "frame": "aligned" if align else "anchor"})
        return
    console = out_console()
    if align:
        x, y, theta = score.map_to_world
        console.print(
            f"map frame aligned on the truth: ({x:.3f} m, {y:.3f} m, "
            f"{math.degrees(theta):.2f} degrees)"
        )
    _print_score(console, score)
