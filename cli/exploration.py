"""The mapping robot's commands: explore, navigate ([Thr98] section 2.5)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import click

from .options import (
    duration_option,
    emit_json,
    err_console,
    json_option,
    mapping_robot_options,
    model_option,
    out_option,
    parse_point,
    progress_bar,
    quiet_option,
    robot_options,
    seed_option,
    sim_setup,
    world_option,
)

if TYPE_CHECKING:
    from thrunmap.pipeline.explore import DriveOptions, DriverReport
    from thrunmap.sim.simulator import SimConfig
    from thrunmap.sim.world import World


@click.command()
@world_option
@out_option(help_text="Log to write (.mcap).")
@seed_option
@duration_option("Seconds to explore at most; default: until nothing is left (at most two hours).")
@robot_options(no_sonar=False)
@mapping_robot_options()
@model_option
@quiet_option
@json_option
def explore(
    world: str,
    out: Path,
    seed: int,
    duration: float | None,
    poses: str,
    gamma: float,
    resolution: float,
    init_map: Path | None,
    map_out: Path | None,
    png: Path | None,
    compare_planners: bool,
    force: bool,
    model: Path | None,
    quiet: bool,
    as_json: bool,
    **robot: Any,
) -> None:
    """Explore a simulated world: map with the sonar network on the way and record the log.

    The robot moves by steepest descent in the exploration value function over its own map
    ([Thr98] section 2.5), until no unexplored cell of the world's extent that it has not yet
    had within 2 m is reachable (or --duration). The log is simulate's; the report (--json:
    the "exploration" part) gives the coverage of the free C-space over time, the planning
    cost and, with --poses estimated, its own position error.

    \b
    Examples:
      thrunmap explore --world map1 --out explore.mcap
      thrunmap explore --world map1 --poses estimated --png fig12.png --out e.mcap
      thrunmap explore --world door --doors open --map-out maps/door --out d1.mcap
      thrunmap explore --world map1 --model my24.npz --map-out maps/mine --out e.mcap
    """
    w, config = sim_setup(world, seed=seed, duration=duration, **robot)
    drive = drive_options(
        "explore",
        None,
        poses=poses,
        gamma=gamma,
        resolution=resolution,
        init_map=init_map,
        compare_planners=compare_planners,
        model=model,
    )
    run_robot(
        w,
        config,
        out,
        drive=drive,
        map_out=map_out,
        png=png,
        force=force,
        quiet=quiet,
        as_json=as_json,
    )


@click.command()
@world_option
@click.option(
    "--goal",
    required=True,
    metavar="X,Y",
    help="The point to drive to, metres, in the robot's map frame (the world frame: the robot "
    "is told its start pose).",
)
@out_option(help_text="Log to write (.mcap).")
@seed_option
@duration_option("Seconds to drive at most; default: until there (at most two hours).")
@robot_options(no_sonar=False)
@mapping_robot_options()
@model_option
@quiet_option
@json_option
def navigate(
    world: str,
    goal: str,
    out: Path,
    seed: int,
    duration: float | None,
    poses: str,
    gamma: float,
    resolution: float,
    init_map: Path | None,
    map_out: Path | None,
    png: Path | None,
    compare_planners: bool,
    force: bool,
    model: Path | None,
    quiet: bool,
    as_json: bool,
    **robot: Any,
) -> None:
    """Drive to a goal in a simulated world by the value function over the robot's own map,
    mapping on the way (point-to-point navigation), and record the log.

    Unexplored cells count as free; a way the map shows but the world refuses (a door that
    closed) makes the robot wait and look until its map learns it. The report (--json: the
    "navigation" part) says whether it got there and, per door, when its map saw the door shut.

    \b
    Examples:
      thrunmap navigate --world door --goal 3,7.2 --out d.mcap
      thrunmap navigate --world door --doors closed --goal 3,7.2 --init-map maps/door --out d2.mcap
    """
    point = parse_point(goal, "--goal")
    w, config = sim_setup(world, seed=seed, duration=duration, **robot)
    drive = drive_options(
        "goal",
        point,
        poses=poses,
        gamma=gamma,
        resolution=resolution,
        init_map=init_map,
        compare_planners=compare_planners,
        model=model,
    )
    run_robot(
        w,
        config,
        out,
        drive=drive,
        map_out=map_out,
        png=png,
        force=force,
        quiet=quiet,
        as_json=as_json,
    )


def drive_options(
    mode: Literal["explore", "goal"],
    goal: tuple[float, float] | None,
    *,
    poses: str,
    gamma: float,
    resolution: float,
    init_map: Path | None,
    compare_planners: bool,
    model: Path | None = None,
) -> DriveOptions:
    """The mapping robot's options from the command line's (explore, navigate, simulate)."""
    from thrunmap.pipeline.explore import DriveOptions

    return DriveOptions(
        mode=mode,
        goal=goal,
        poses="estimated" if poses == "estimated" else "truth",
        gamma=gamma,
        resolution=resolution,
        init_map=init_map,
        compare_planners=compare_planners,
        model=model,
    )


def run_robot(
    w: World,
    config: SimConfig,
    out: Path,
    *,
    drive: DriveOptions | None,
    map_out: Path | None = None,
    png: Path | None = None,
    force: bool = False,
    quiet: bool,
    as_json: bool,
) -> None:
    """Simulate one run to ``out`` (touring, or with ``drive`` a mapping robot, whose map
    and picture go to ``map_out`` and ``png``) and print its summary: simulate, explore and
    navigate end here."""
    from thrunmap.pipeline import simulate_to_log
    from thrunmap.pipeline._files import staged_outputs
    from thrunmap.pipeline.explore import (
        TruthWatch,
        driver_report,
        make_driver,
        write_driver_outputs,
    )

    if out.suffix != ".mcap":
        raise click.UsageError(f"--out '{out}' must end in .mcap.")
    if png is not None and png.suffix != ".png":
        raise click.UsageError(f"--png '{png}' must end in .png.")
    console = err_console(quiet or as_json)
    watch = None if drive is None else TruthWatch(w, make_driver(w, config, drive))
    duration = config.duration
    key = "exploration" if drive is not None and drive.mode == "explore" else "navigation"
    report = None
    # The log, the map and the picture appear together, or none of them.
    with staged_outputs(out, map_out, png, force=force) as staged:
        # Without --duration the run ends when the tour (or the exploration) does: the bar
        # then counts simulated seconds without a total.
        with progress_bar(duration, f"simulating {w.name}", quiet=quiet, unit="s") as tick:
            w, summary, count = simulate_to_log(
                w, staged.path(out), config, progress=tick, driver=watch
            )
        if watch is not None:
            write_driver_outputs(
                watch,
                map_out=None if map_out is None else staged.path(map_out),
                png=None if png is None else staged.path(png),
                force=True,
            )
            report = driver_report(watch)
    result: dict[str, Any] = {
        "log": str(out),
        "world": w.name,
        "seed": config.seed,
        "messages": count,
        **summary.as_dict(),
    }
    if report is not None:
        result[key] = report.as_dict()
    if as_json:
        emit_json(result)
        return
    console.print(
        f"[bold]{out}[/]: {w.name}, seed {config.seed}, {summary.duration:.1f} s, "
        f"{summary.distance:.1f} m driven, {summary.scans} sonar scans, {count} messages"
    )
    console.print(
        f"dead reckoning at the end: {summary.final_error:.2f} m, "
        f"{math.degrees(summary.final_heading_error):.1f} deg off; smallest clearance "
        f"{summary.min_clearance:.2f} m (radius {w.robot_radius} m); "
        f"waypoints {summary.waypoints_reached} reached, {summary.waypoints_skipped} skipped"
    )
    if report is not None:
        print_driver_report(console, report)


def print_driver_report(console: Any, e: DriverReport) -> None:
    """The exploration or navigation part of a run's summary."""
    if e.mode == "goal":
        if e.reached:
            state = "reached the goal"
        elif e.unreachable:
            state = "found no way to the goal in its map"
        else:
            state = "stopped by --duration"
        console.print(f"navigation {state}; {e.goals} legs, {e.holds} waits")
    else:
        state = "finished" if e.finished else "stopped by --duration"
        console.print(
            f"exploration {state}: {e.coverage:.1%} of the free C-space explored; {e.goals} goals"
        )
    at = ", ".join(f"{k} at {v:.0f} s" for k, v in e.coverage_reached_at.items() if v)
    console.print(
        f"value function: {e.value_updates} updates, {e.backups:,} backups, "
        f"{e.cells_reset:,} cells reset; coverage {e.coverage:.1%}" + (f" ({at})" if at else "")
    )
    if e.position_error is not None:
        p = e.position_error
        console.print(
            f"own position estimate: RMSE {p.rmse:.2f} m, max {p.max:.2f} m, final {p.final:.2f} m"
        )
    for name, cost in e.planner.items():
        if cost.updates and cost.seconds_mean is not None and cost.seconds_max is not None:
            console.print(
                f"re-planning, {name}: {cost.backups_mean:,.0f} backups and "
                f"{cost.seconds_mean * 1000:.1f} ms per update on average "
                f"(max {cost.seconds_max * 1000:.1f} ms)"
            )
    for name, d in e.doors.items():
        if not d.open_at_start:
            console.print(
                f"{name} (closed): first cell occupied in the map at scan "
                f"{d.first_cell_occupied_scan}, closed for the planner at scan "
                f"{d.closed_in_map_scan}, every cell occupied at scan "
                f"{d.all_cells_occupied_scan}"
            )
