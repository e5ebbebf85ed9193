"""Commands around logs and worlds: simulate, info, worlds."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import click
from rich.table import Table

from .options import (
    emit_json,
    err_console,
    json_option,
    out_console,
    out_option,
    parse_point,
    progress_bar,
    quiet_option,
    seed_option,
    sonars_option,
    topic_options,
)


@click.command()
@click.option(
    "--world",
    "-w",
    default="map1",
    show_default=True,
    help="Bundled world name, office:SEED (procedural office), or a world file.",
)
@out_option(help_text="Log to write (.mcap).")
@seed_option
@click.option(
    "--duration",
    type=click.FloatRange(min=0, min_open=True),
    default=None,
    help="Seconds to drive (the tour repeats); default: one tour of the world.",
)
@sonars_option
@click.option(
    "--laser",
    type=click.Choice(["none", "180", "360"]),
    default="none",
    show_default=True,
    help="Also simulate a laser range finder with this many beams on /scan "
    "(over --laser-fov: 180 beams 1 degree apart, 360 beams 0.5 degrees apart).",
)
@click.option(
    "--laser-fov",
    type=click.Choice(["180", "360"]),
    default="180",
    show_default=True,
    help="Laser field of view in degrees, centred on the heading.",
)
@click.option("--no-sonar", is_flag=True, help="Leave the sonar out (laser-only logs).")
@click.option(
    "--odom-noise",
    type=click.FloatRange(min=0),
    default=1.0,
    show_default=True,
    help="Multiplier of every odometry error (0: perfect dead reckoning).",
)
@click.option(
    "--max-speed",
    type=click.FloatRange(min=0.05, max=2.0),
    default=0.9,
    show_default=True,
    help="Top speed, m/s.",
)
@click.option(
    "--scan-rate",
    type=click.FloatRange(min=0.5, max=50),
    default=5.0,
    show_default=True,
    help="Scans per second.",
)
@click.option(
    "--odom-rate",
    type=click.FloatRange(min=1, max=100),
    default=10.0,
    show_default=True,
    help="Odometry, /tf and ground-truth messages per second.",
)
@click.option(
    "--robot-radius",
    type=click.FloatRange(min=0.1, max=1.0),
    default=None,
    help="Override the world's robot radius (m).",
)
@click.option(
    "--no-people",
    is_flag=True,
    help="Leave the world's people out (to measure what moving obstacles do to a map).",
)
@click.option(
    "--doors",
    type=click.Choice(["schedule", "open", "closed"]),
    default="schedule",
    show_default=True,
    help="Doors as the world's schedule says, or all open, or all closed, for the whole run.",
)
@click.option(
    "--explore",
    is_flag=True,
    help="Explore instead of touring: map with the sonar network as it goes and move by "
    "steepest descent in the exploration value function, until no unexplored cell of the "
    "world's extent that it has not yet had within 2 m is reachable (or --duration).",
)
@click.option(
    "--goal",
    default=None,
    metavar="X,Y",
    help="Drive to this point (metres, world frame) by the value function over the robot's "
    "own map, mapping on the way (point-to-point navigation).",
)
@click.option(
    "--poses",
    type=click.Choice(["truth", "estimated"]),
    default="truth",
    show_default=True,
    help="With --explore/--goal: map at the true poses, or at the poses the robot tracks "
    "itself (odometry, map matching and walls, as localize does).",
)
@click.option(
    "--gamma",
    type=click.FloatRange(min=0, max=1, min_open=True),
    default=0.9999,
    show_default=True,
    help="With --explore/--goal: decay of the robot's map per scan (1: no decay).",
)
@click.option(
    "--resolution",
    type=click.FloatRange(min=0.05, max=0.5),
    default=0.15,
    show_default=True,
    help="With --explore/--goal: cell size of the robot's map, metres.",
)
@click.option(
    "--init-map",
    type=click.Path(path_type=Path, file_okay=False),
    default=None,
    help="With --explore/--goal: start from this map folder (from --map-out or build-grid "
    "--poses truth in the same world) instead of an empty map.",
)
@click.option(
    "--map-out",
    type=click.Path(path_type=Path, file_okay=False),
    default=None,
    help="With --explore/--goal: write the robot's final map as a map folder (build-grid's files).",
)
@click.option(
    "--png",
    type=click.Path(path_type=Path, dir_okay=False),
    default=None,
    help="With --explore/--goal: draw the value function mid-run and the path over the "
    "map ([Thr98] Fig. 12).",
)
@click.option(
    "--compare-planners",
    is_flag=True,
    help="With --explore/--goal: also time every value-function update with the reset "
    "alone and from scratch (with and without the bounding box), for the report.",
)
@click.option("--force", is_flag=True, help="Replace an existing --map-out folder.")
@quiet_option
@json_option
def simulate(
    world: str,
    out: Path,
    seed: int,
    duration: float | None,
    sonars: str,
    laser: str,
    laser_fov: str,
    no_sonar: bool,
    odom_noise: float,
    max_speed: float,
    scan_rate: float,
    odom_rate: float,
    robot_radius: float | None,
    no_people: bool,
    doors: str,
    explore: bool,
    goal: str | None,
    poses: str,
    gamma: float,
    resolution: float,
    init_map: Path | None,
    map_out: Path | None,
    png: Path | None,
    compare_planners: bool,
    force: bool,
    quiet: bool,
    as_json: bool,
) -> None:
    """Drive the simulated robot through a world and record an MCAP log.

    The robot tours the world on a route planned on the ground-truth configuration space,
    recording /sonar, /scan (with --laser), /odom, /tf, /ground_truth and /people, with the
    world attached. The log is written to OUT.part and renamed when complete.

    \b
    Examples:
      thrunmap simulate --world map1 --out map1.mcap
      thrunmap simulate --world map1 --duration 900 --seed 3 --out long.mcap
      thrunmap simulate --world loop --laser 180 --out loop.mcap
      thrunmap simulate --world loop --laser 360 --laser-fov 360 --no-sonar --out ring.mcap
      thrunmap simulate --world office:7 --sonars 16 --out office7.mcap
      thrunmap simulate --world map1 --explore --out explore.mcap
    """
    from thrunmap.pipeline import simulate_to_log
    from thrunmap.pipeline.run import (
        DriveOptions,
        driver_report,
        make_driver,
        write_driver_outputs,
    )
    from thrunmap.sim.robot import DriveLimits, OdometryModel
    from thrunmap.sim.simulator import SimConfig
    from thrunmap.sim.sonar import LaserModel, SonarModel
    from thrunmap.sim.world import world_variant
    from thrunmap.sim.worlds import load_world

    if no_sonar and laser == "none":
        raise click.UsageError("--no-sonar needs --laser 180 or --laser 360: a log needs a sensor.")
    if out.suffix != ".mcap":
        raise click.UsageError(f"--out '{out}' must end in .mcap.")
    w = load_world(world)
    if robot_radius is not None or no_people or doors != "schedule":
        w = world_variant(w, robot_radius=robot_radius, people=not no_people, doors=doors)
    config = SimConfig(
        seed=seed,
        duration=duration,
        sonar=None if no_sonar else SonarModel(count=int(sonars)),
        laser=None if laser == "none" else LaserModel(beams=int(laser), fov_deg=float(laser_fov)),
        odometry=OdometryModel().scaled(odom_noise),
        limits=DriveLimits(max_speed=max_speed),
        scan_rate=scan_rate,
        odom_rate=odom_rate,
    )
    drives = explore or goal is not None
    if explore and goal is not None:
        raise click.UsageError("--explore and --goal exclude each other: explore, or go to a goal.")
    used = [
        name
        for name, on in (
            ("--poses", poses != "truth"),
            ("--gamma", gamma != 0.9999),
            ("--resolution", resolution != 0.15),
            ("--init-map", init_map is not None),
            ("--map-out", map_out is not None),
            ("--png", png is not None),
            ("--compare-planners", compare_planners),
        )
        if on
    ]
    if used and not drives:
        raise click.UsageError(f"{used[0]} applies to a mapping robot: add --explore or --goal.")
    if map_out is not None and map_out.exists() and not force:
        raise click.UsageError(f"--map-out '{map_out}' exists; pass --force to replace it.")
    if png is not None and png.suffix != ".png":
        raise click.UsageError(f"--png '{png}' must end in .png.")
    console = err_console(quiet or as_json)
    driver = None
    if drives:
        options = DriveOptions(
            mode="goal" if goal is not None else "explore",
            goal=parse_point(goal, "--goal") if goal is not None else None,
            poses="estimated" if poses == "estimated" else "truth",
            gamma=gamma,
            resolution=resolution,
            init_map=init_map,
            compare_planners=compare_planners,
        )
        driver = make_driver(w, config, options)
    with progress_bar(duration or 0, f"simulating {w.name}", quiet=quiet or not duration) as tick:
        w, summary, count = simulate_to_log(w, out, config, progress=tick, driver=driver)
    result: dict[str, Any] = {
        "log": str(out),
        "world": w.name,
        "seed": seed,
        "messages": count,
        **summary.as_dict(),
    }
    if driver is not None:
        write_driver_outputs(w, driver, map_out=map_out, png=png, force=force)
        result["exploration" if explore else "navigation"] = driver_report(w, driver)
    if as_json:
        emit_json(result)
        return
    console.print(
        f"[bold]{out}[/]: {w.name}, seed {seed}, {summary.duration:.1f} s, "
        f"{summary.distance:.1f} m driven, {summary.scans} sonar scans, {count} messages"
    )
    console.print(
        f"dead reckoning at the end: {summary.final_error:.2f} m, "
        f"{math.degrees(summary.final_heading_error):.1f} deg off; smallest clearance "
        f"{summary.min_clearance:.2f} m (radius {w.robot_radius} m); "
        f"waypoints {summary.waypoints_reached} reached, {summary.waypoints_skipped} skipped"
    )
    if driver is not None:
        print_driver_report(console, result["exploration" if explore else "navigation"])


@click.command()
@click.argument("log", type=click.Path(path_type=Path))
@topic_options
@click.option(
    "--no-sonar-stats",
    is_flag=True,
    help="Skip comparing sonar readings with the true ranges (faster).",
)
@click.option(
    "--png",
    type=click.Path(path_type=Path, dir_okay=False),
    default=None,
    help="Draw the true path, dead reckoning and sonar echoes over the world.",
)
@json_option
def info(
    log: Path,
    sonar_topic: str,
    laser_topic: str,
    odom_topic: str,
    truth_topic: str,
    no_sonar_stats: bool,
    png: Path | None,
    as_json: bool,
) -> None:
    """Summarise a log: topics, counts, duration, distance, drift and sonar quality.

    With ground truth in the log, prints the dead-reckoning position and heading error (final
    and maximum); with the simulator's world attached, the fraction of sonar readings within
    10 cm of the true range, too short, too long, or with no echo.

    \b
    Examples:
      thrunmap info sample_logs/map1_sonar.mcap
      thrunmap info run.mcap --png run.png
      thrunmap info run.mcap --json | jq .dead_reckoning
      thrunmap info other.mcap --odom-topic /wheel_odom --sonar-topic /sonar_ring
    """
    from thrunmap.evaluation.info import log_info
    from thrunmap.io.logs import TopicNames

    topics = TopicNames(sonar=sonar_topic, laser=laser_topic, odom=odom_topic, truth=truth_topic)
    result = log_info(log, topics=topics, sonar_stats=not no_sonar_stats)
    if png is not None:
        from thrunmap.pipeline.pictures import world_picture
        from thrunmap.render import atomic_save_image, render_run

        picture = render_run(
            None if result.world is None else world_picture(result.world),
            truth_xy=result.truth_xy,
            odom_xy=result.odom_xy,
            scan_points=result.sonar_points,
        )
        atomic_save_image(picture, png)
    if as_json:
        emit_json(result.as_dict())
        return
    console = out_console()
    console.print(
        f"[bold]{log}[/]  {result.size_bytes / 1e6:.2f} MB, "
        f"{result.duration:.1f} s ({result.start:.1f} .. {result.end:.1f})"
    )
    if result.metadata:
        md = result.metadata
        console.print(
            f"recorded by {md.get('simulator', '?')} in world "
            f"'{md.get('world', '?')}', seed {md.get('seed', '?')}"
        )
    table = Table("topic", "type", "messages", box=None, pad_edge=False)
    for topic, t in result.topics.items():
        table.add_row(topic, t["type"], str(t["count"]))
    console.print(table)
    if result.distance is not None:
        console.print(f"distance driven: {result.distance:.1f} m")
    for topic, n in result.invalid_ranges.items():
        console.print(f"[yellow]skipped {n} NaN, infinite or negative ranges on {topic}[/]")
    dr = result.dead_reckoning
    if dr:
        console.print(
            f"dead reckoning vs truth: final {dr['final_position']:.2f} m / "
            f"{dr['final_heading_deg']:.1f} deg, max {dr['max_position']:.2f} m / "
            f"{dr['max_heading_deg']:.1f} deg"
        )
    if result.sonar is not None and result.sonar.readings:
        f = result.sonar.fractions()
        console.print(
            f"sonar ({result.sonar.readings} readings with a surface in range): "
            f"{f['correct']:.1%} within {result.sonar.tolerance * 100:.0f} cm, "
            f"{f['short']:.1%} too short, {f['long']:.1%} too long, "
            f"{f['no_echo']:.1%} no echo"
        )


@click.command()
@click.argument("names", nargs=-1)
@click.option(
    "--png",
    type=click.Path(path_type=Path),
    default=None,
    help="Render to this PNG file (one world) or into this folder (several).",
)
@click.option(
    "--export-map",
    type=click.Path(path_type=Path, file_okay=False),
    default=None,
    help="Write the ground-truth C-space as a map folder (one world) or folders in this "
    "folder (several), at --resolution; --force replaces.",
)
@click.option("--force", is_flag=True, help="Replace existing --export-map folders.")
@click.option(
    "--resolution",
    type=click.FloatRange(min=0.01, max=1.0),
    default=0.1,
    show_default=True,
    help="Grid resolution (m) for --stats and --png.",
)
@click.option(
    "--stats",
    is_flag=True,
    help="Free C-space cells reachable from the start and independent cycles.",
)
@click.option(
    "--at",
    "at_time",
    type=float,
    default=0.0,
    show_default=True,
    help="Time (s) at which to show doors.",
)
@json_option
def worlds(
    names: tuple[str, ...],
    png: Path | None,
    export_map: Path | None,
    force: bool,
    resolution: float,
    stats: bool,
    at_time: float,
    as_json: bool,
) -> None:
    """List the bundled worlds, or show and render the named ones.

    NAMES are bundled world names, office:SEED, or world files; none means every bundled world.

    \b
    Examples:
      thrunmap worlds
      thrunmap worlds map1 map2 map3 --stats --resolution 0.15
      thrunmap worlds map1 --png map1.png --resolution 0.05
      thrunmap worlds office:3 --png office3.png
      thrunmap worlds map1 --export-map maps/gt_map1 --resolution 0.15
    """
    from thrunmap.pipeline.pictures import world_picture
    from thrunmap.render import atomic_save_image, render_world
    from thrunmap.sim.raster import grid_stats
    from thrunmap.sim.worlds import bundled_world_names, load_world

    selected = list(names) or bundled_world_names()
    many = len(selected) > 1
    if png is not None and many:
        png.mkdir(parents=True, exist_ok=True)
    rows = []
    for name in selected:
        w = load_world(name)
        xmin, ymin, xmax, ymax = w.bounds()
        row: dict[str, Any] = {
            "name": w.name,
            "size_m": [round(xmax - xmin, 2), round(ymax - ymin, 2)],
            "doors": len(w.doors),
            "people": len(w.people),
            "description": w.description,
        }
        if stats:
            row.update(grid_stats(w, resolution).as_dict())
        if png is not None:
            target = png / f"{w.name.replace(':', '_')}.png" if many else png
            picture = world_picture(w, resolution=resolution, t=at_time)
            atomic_save_image(render_world(picture), target)
            row["png"] = str(target)
        if export_map is not None:
            from thrunmap.pipeline import export_ground_truth_map

            folder = export_map / w.name.replace(":", "_") if many else export_map
            export_ground_truth_map(w, folder, resolution=resolution, force=force)
            row["map"] = str(folder)
        rows.append(row)
    if as_json:
        emit_json(rows)
        return
    table = Table(
        "world",
        "size (m)",
        *(["free cells", "cycles"] if stats else []),
        "description",
        box=None,
        pad_edge=False,
    )
    for row in rows:
        extra = [f"{row['free_cells']:,} @ {resolution:g} m", str(row["cycles"])] if stats else []
        table.add_row(
            row["name"],
            f"{row['size_m'][0]:g} x {row['size_m'][1]:g}",
            *extra,
            row["description"],
        )
    console = out_console()
    console.print(table)
    for row in rows:
        for key in ("png", "map"):
            if key in row:
                console.print(f"wrote {row[key]}")


def print_driver_report(console: Any, e: dict[str, Any]) -> None:
    """The exploration or navigation part of simulate's summary."""
    if e["mode"] == "goal":
        if e["reached"]:
            state = "reached the goal"
        elif e["unreachable"]:
            state = "found no way to the goal in its map"
        else:
            state = "stopped by --duration"
        console.print(f"navigation {state}; {e['goals']} legs, {e['holds']} waits")
    else:
        state = "finished" if e["finished"] else "stopped by --duration"
        console.print(
            f"exploration {state}: {e['coverage']:.1%} of the free C-space explored; "
            f"{e['goals']} goals"
        )
    at = ", ".join(f"{k} at {v:.0f} s" for k, v in e["coverage_reached_at"].items() if v)
    console.print(
        f"value function: {e['value_updates']} updates, {e['backups']:,} backups, "
        f"{e['cells_reset']:,} cells reset; coverage {e['coverage']:.1%}"
        + (f" ({at})" if at else "")
    )
    if "position_error" in e:
        p = e["position_error"]
        console.print(
            f"own position estimate: RMSE {p['rmse']:.2f} m, max {p['max']:.2f} m, "
            f"final {p['final']:.2f} m"
        )
    for name, cost in e.get("planner", {}).items():
        if cost.get("updates"):
            console.print(
                f"re-planning, {name}: {cost['backups_mean']:,.0f} backups and "
                f"{cost['seconds_mean'] * 1000:.1f} ms per update on average "
                f"(max {cost['seconds_max'] * 1000:.1f} ms)"
            )
    for name, d in e.get("doors", {}).items():
        if not d["open_at_start"]:
            console.print(
                f"{name} (closed): first cell occupied in the map at scan "
                f"{d['first_cell_occupied_scan']}, closed for the planner at scan "
                f"{d['closed_in_map_scan']}, every cell occupied at scan "
                f"{d['all_cells_occupied_scan']}"
            )
