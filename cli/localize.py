"""The localize command: position tracking interleaved with mapping."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from .grid import _print_score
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
    from collections.abc import Callable

    from click.decorators import FC

    from thrunmap.evaluation.trajectory import TrajectoryErrors


def _gain(name: str, text: str) -> Callable[[FC], FC]:
    from thrunmap.mapping.localization import TUNED

    sonar, laser = TUNED["sonar"][name], TUNED["laser"][name]
    return click.option(
        f"--{name}",
        type=FiniteFloatRange(0, None),
        default=None,
        help=f"{text} [default: {sonar:g} for sonar, {laser:g} for laser]",
    )


def _print_errors(console: Any, name: str, e: TrajectoryErrors | None) -> None:
    if e is None:
        return
    console.print(
        f"{name}: position error RMSE {e.ate_rmse:.3f} m, max {e.max_position:.3f} m, "
        f"final {e.final_position:.3f} m; final heading error {e.final_heading_deg:.2f} deg"
    )


@click.command("localize")
@click.argument("log", type=click.Path(path_type=Path))
@click.option(
    "--out",
    "-o",
    type=click.Path(path_type=Path, file_okay=False),
    required=True,
    help="Folder to write (trajectory.tum, the map files, localize.json, localize.png).",
)
@sensor_option()
@model_option
@resolution_option()
@gamma_option()
@_gain("a1", "Gain of the odometry position term (per m^2).")
@_gain("a2", "Gain of the odometry heading term (per rad^2).")
@_gain("a3", "Gain of the map correlation.")
@_gain(
    "a4",
    "Gain of the wall-orientation reward (per rad^2 and line); with the laser, the weight of "
    "the walls' heading on each match (1: at its measured precision).",
)
@click.option(
    "--iterations",
    type=click.IntRange(1, 10_000),
    default=None,
    help="Evaluations of J per scan: the anytime budget.  [default: 25]",
)
@click.option(
    "--wall-reward",
    type=click.Choice(["gaussian", "paper"]),
    default=None,
    help="The sonar's wall reward in J: a Gaussian of 5 degrees, which weighs each line "
    "against the odometry, or the paper's phi = (|Delta| - 15 deg)^2, which turns the heading "
    "until a line lies on the walls (each with its own default --a4: 10 or 3). Not with "
    "--sensor laser, whose ICP takes the walls' heading as a measurement.  [default: gaussian]",
)
@click.option("--no-map-matching", is_flag=True, help="Leave the map correlation out of J.")
@click.option("--no-walls", is_flag=True, help="Leave the wall-orientation term out of J.")
@click.option(
    "--no-odometry",
    is_flag=True,
    help="Track without odometry (the last motion is repeated as the prediction).",
)
@click.option(
    "--smooth",
    is_flag=True,
    help="Re-estimate the poses backwards: a pose graph with loop closures, optimised by "
    "GTSAM; the trajectory and map are then the smoothed ones (OUT/forward.tum and "
    "OUT/smooth.png keep the forward pass).",
)
@integration_option
@force_option()
@click.option("--no-score", is_flag=True, help="Do not score the maps against the log's world.")
@topic_options
@quiet_option
@json_option
def localize(
    log: Path,
    out: Path,
    sensor: str,
    model: Path | None,
    resolution: float,
    gamma: float,
    a1: float | None,
    a2: float | None,
    a3: float | None,
    a4: float | None,
    iterations: int | None,
    wall_reward: str | None,
    no_map_matching: bool,
    no_walls: bool,
    no_odometry: bool,
    smooth: bool,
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
    """Track the robot's pose while mapping ([Thr98] section 2.3).

    For each scan the pose predicted by odometry is corrected by gradient descent on
    J = a1 |xy - xy*|^2 + a2 (theta - theta*)^2 - a3 corr - a4 sum phi: the odometry terms,
    the correlation of the scan's local map with the map built so far, and the reward for
    walls parallel or orthogonal to the building's wall direction (per line, a Gaussian of
    5 degrees; --wall-reward paper for the paper's phi). The scan is then
    integrated at the corrected pose. With the laser the search is point-to-line ICP against
    the scans' end points, refined by the walls' heading. Writes OUT/trajectory.tum (TUM, at
    scan times), OUT/dead_reckoning.tum, the map as build-grid writes it, OUT/localize.json
    (the report: with ground truth, position error RMSE, maximum and final, and final heading
    error, for localization and dead reckoning, and both maps' scores) and OUT/localize.png
    (the dead-reckoning map beside the localized one, true path green, odometry orange,
    estimate blue). With --smooth the poses are then re-estimated on a pose graph (sequential edges
    from the tracking, loop closures by scan matching against older parts of the map,
    optimised by GTSAM) and the map rebuilt from them; OUT/forward.tum and OUT/smooth.png
    (the forward map beside the smoothed one, closures red) keep the forward pass. The
    written maps fold the scans in at the final poses as --integration says (build-grid's
    option); the map tracked against is built scan by scan as the paper does.

    \b
    Examples:
      thrunmap localize sample_logs/map1_sonar.mcap --out runs/map1_loc
      thrunmap localize sample_logs/loop_sonar_laser.mcap --sensor laser --out runs/loop_laser
      thrunmap localize intel.mcap --sensor laser --smooth --out runs/intel
      thrunmap localize run.mcap --no-walls --out runs/map_only
      thrunmap localize run.mcap --no-map-matching --a4 1 --out runs/walls_only
    """
    from dataclasses import replace

    from thrunmap.io.records import TopicNames
    from thrunmap.mapping.localization import LocalizeOptions
    from thrunmap.pipeline import LocalizeJob, localize_log

    if sensor == "laser" and model is not None:
        raise click.UsageError("--model applies to the sonar network, not to --sensor laser.")
    if sensor == "laser" and wall_reward is not None:
        raise click.UsageError(
            "--wall-reward applies to the sonar's search, not to --sensor laser (its ICP takes "
            "the walls' heading as a measurement, weighted by --a4)."
        )
    changes: dict[str, Any] = {
        k: v
        for k, v in {"a1": a1, "a2": a2, "a3": a3, "a4": a4, "iterations": iterations}.items()
        if v is not None
    }
    tuned = LocalizeOptions.tuned(
        "laser" if sensor == "laser" else "sonar", wall_reward=wall_reward or "gaussian"
    )
    options = replace(tuned, map_matching=not no_map_matching, walls=not no_walls, **changes)
    job = LocalizeJob(
        sensor=sensor,
        model=model,
        resolution=resolution,
        gamma=gamma,
        odometry=not no_odometry,
        force=force,
        score=not no_score,
        options=options,
        smooth=smooth,
        integration=integration,
    )
    topics = TopicNames(sonar=sonar_topic, laser=laser_topic, odom=odom_topic, truth=truth_topic)
    console = err_console(quiet or as_json)
    with progress_bar(1.0, "localizing", quiet=quiet or as_json) as tick:
        result = localize_log(log, out, job, topics=topics, progress=tick)
    if as_json:
        emit_json(result.as_dict())
        return
    report = result.report
    console.print(
        f"[bold]{out}[/]: {report.scans} scans localized at "
        f"{result.scans_per_second:.0f} scans/s ({1000 / result.scans_per_second:.1f} ms "
        f"per scan), {report.diverged} searches fell back to odometry"
    )
    if report.scans_without_odometry:
        console.print(f"{report.scans_without_odometry} scans without odometry were left out")
    if report.smoothing is not None:
        sm = report.smoothing
        rejected = ", ".join(f"{n} {k}" for k, n in sm["closures_rejected"].items()) or "none"
        console.print(
            f"smoothed: {sm['keyframes']} keyframes, {sm['candidates']} closure candidates, "
            f"{sm['closures_accepted']} closures accepted (rejected: {rejected}), "
            f"{sm['iterations']} iterations in the last of {sm['optimisations']} "
            f"optimisations, {result.smooth_seconds:.1f} s"
        )
        _print_errors(console, "forward", report.forward)
    _print_errors(console, "smoothed" if report.smoothing else "localized", report.localized)
    _print_errors(console, "dead reckoning", report.dead_reckoning)
    if report.map_score is not None:
        console.print("localized map:", end=" ")
        _print_score(console, report.map_score)
    if report.aligned_map_score is not None and report.map_score is not None:
        turn = report.aligned_map_score.map_to_world[2] - report.map_score.map_to_world[2]
        turn = math.degrees(math.remainder(turn, math.tau))
        console.print(f"the map aligned on the truth (turned {turn:+.2f} degrees):", end=" ")
        _print_score(console, report.aligned_map_score)
    if report.dead_reckoning_map_score is not None:
        console.print("dead-reckoning map:", end=" ")
        _print_score(console, report.dead_reckoning_map_score)


@click.command("score-relations")
@click.argument("trajectory", type=click.Path(path_type=Path, dir_okay=False))
@click.argument("relations", type=click.Path(path_type=Path, dir_okay=False))
@click.option(
    "--time-offset",
    type=FiniteFloatRange(),
    default=0.0,
    show_default=True,
    help="Seconds added to the relations' times to reach the trajectory's clock.",
)
@click.option(
    "--max-gap",
    type=FiniteFloatRange(0, None),
    default=0.5,
    show_default=True,
    metavar="SECONDS",
    help="How far (s) a relation's time may be from the nearer of the two trajectory poses "
    "it is interpolated between; raise it for trajectories with sparse poses.",
)
@click.option(
    "--distinct-poses",
    is_flag=True,
    help="Skip relations with a time whose nearer trajectory pose is also the nearer pose of "
    "another time of the file (the trajectory kept one scan of several the relations were "
    "stamped at, so it cannot tell which).",
)
@json_option
def score_relations(
    trajectory: Path,
    relations: Path,
    time_offset: float,
    max_gap: float,
    distinct_poses: bool,
    as_json: bool,
) -> None:
    """Score a TUM trajectory by the relation metric of Kümmerle et al. (2009).

    Each relation (t1 t2 x y z roll pitch yaw: the pose at t2 in the frame of the pose at t1)
    is scored on the trajectory interpolated at its two times (linear in position, short arc
    in heading), when both lie within the trajectory's time span and within MAX_GAP of a
    trajectory pose; prints how many relations were scored and why the others were not, and
    the mean and standard deviation of the translational (m) and rotational (deg) errors.
    Relations with a time that shares its nearer pose with another time of the file are
    counted as "shared" (a trajectory that kept only some of the scans cannot tell those
    times apart); --distinct-poses leaves them out. Fails (exit 1) when no relation can be
    scored.

    \b
    Examples:
      thrunmap score-relations runs/intel/trajectory.tum intel.relations \\
          --time-offset -976052857.337 --max-gap 0.02 --distinct-poses
    """
    from thrunmap.errors import ThrunmapError
    from thrunmap.evaluation.relations import relation_errors
    from thrunmap.io.relations import read_relations
    from thrunmap.io.tum import read_tum

    result = relation_errors(
        read_tum(trajectory),
        read_relations(relations),
        time_offset=time_offset,
        max_gap=max_gap,
        distinct_poses=distinct_poses,
    )
    shared = f", {result.skipped_shared} at shared poses" if distinct_poses else ""
    if not result.scored:
        raise ThrunmapError(
            f"none of the {result.relations} relations could be scored on '{trajectory}' "
            f"({result.skipped_outside} outside the trajectory's time span, "
            f"{result.skipped_gap} beyond --max-gap {max_gap:g} s{shared}); check "
            "--time-offset, or raise --max-gap"
        )
    if as_json:
        emit_json(result.as_dict())
        return
    console = out_console()
    console.print(
        f"{result.scored} of {result.relations} relations scored "
        f"({result.skipped_outside} outside the trajectory, "
        f"{result.skipped_gap} beyond --max-gap{shared})"
    )
    if result.shared and not distinct_poses:
        console.print(
            f"{result.shared} of them have a time sharing its nearer pose with another time "
            "of the file; --distinct-poses leaves them out"
        )
    console.print(
        f"translation {result.translation_mean:.3f} +/- {result.translation_std:.3f} m, "
        f"rotation {result.rotation_mean_deg:.2f} +/- {result.rotation_std_deg:.2f} deg"
    )
