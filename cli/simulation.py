"""Commands around logs and worlds: simulate, info, worlds."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click
from rich.table import Table

from .exploration import drive_options, run_robot
from .options import (
    FiniteFloatRange,
    duration_option,
    emit_json,
    force_option,
    given,
    json_option,
    mapping_robot_options,
    out_console,
    out_option,
    parse_point,
    progress_bar,
    quiet_option,
    robot_options,
    seed_option,
    sim_setup,
    topic_options,
    world_option,
)


@click.command()
@world_option
@out_option(help_text="Log to write (.mcap).")
@seed_option
@duration_option("Seconds to drive (the tour repeats); default: one tour of the world.")
@robot_options(no_sonar=True)
@click.option(
    "--explore",
    is_flag=True,
    help="Deprecated (use thrunmap explore, with the same options; this one goes in the next "
    "release): explore instead of touring.",
)
@click.option(
    "--goal",
    default=None,
    metavar="X,Y",
    help="Deprecated (use thrunmap navigate --goal X,Y; this one goes in the next release): "
    "drive to this point by the value function over the robot's own map.",
)
@mapping_robot_options(prefix="With --explore/--goal (deprecated): ")
@quiet_option
@json_option
def simulate(
    world: str,
    out: Path,
    seed: int,
    duration: float | None,
    no_sonar: bool,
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
    **robot: Any,
) -> None:
    """Drive the simulated robot through a world and record an MCAP log.

    The robot tours the world on a route planned on the ground-truth configuration space,
    recording /sonar, /scan (with --laser), /odom, /tf, /ground_truth and /people, with the
    world attached. The log is written to OUT.part and renamed when complete. A robot that
    maps as it goes is ``thrunmap explore`` and ``thrunmap navigate``.

    \b
    Examples:
      thrunmap simulate --world map1 --out map1.mcap
      thrunmap simulate --world map1 --duration 900 --seed 3 --out long.mcap
      thrunmap simulate --world loop --laser 180 --out loop.mcap
      thrunmap simulate --world loop --laser 360 --laser-fov 360 --no-sonar --out ring.mcap
      thrunmap simulate --world office:7 --sonars 16 --out office7.mcap
    """

    if no_sonar and robot["laser"] == "none":
        raise click.UsageError("--no-sonar needs --laser 180 or --laser 360: a log needs a sensor.")
    if out.suffix != ".mcap":
        raise click.UsageError(f"--out '{out}' must end in .mcap.")
    drives = explore or goal is not None
    if explore and goal is not None:
        raise click.UsageError("--explore and --goal exclude each other: explore, or go to a goal.")
    ctx = click.get_current_context()
    used = [
        f"--{name.replace('_', '-')}"
        for name in (
            "poses",
            "gamma",
            "resolution",
            "init_map",
            "map_out",
            "png",
            "compare_planners",
        )
        if given(ctx, name)
    ]
    if used and not drives:
        raise click.UsageError(
            f"{used[0]} applies to a mapping robot: use thrunmap explore or thrunmap navigate "
            "(or, deprecated, add --explore or --goal)."
        )
    point = parse_point(goal, "--goal") if goal is not None else None
    w, config = sim_setup(world, seed=seed, duration=duration, no_sonar=no_sonar, **robot)
    drive = None
    if drives:
        new = "thrunmap explore" if explore else "thrunmap navigate --goal X,Y"
        click.echo(
            f"Note: simulate {'--explore' if explore else '--goal'} is deprecated and goes in "
            f"the next release; use '{new}' (same options).",
            err=True,
        )
        drive = drive_options(
            "goal" if point is not None else "explore",
            point,
            poses=poses,
            gamma=gamma,
            resolution=resolution,
            init_map=init_map,
            compare_planners=compare_planners,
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
@force_option("Replace --png if it exists.")
@json_option
def info(
    log: Path,
    sonar_topic: str,
    laser_topic: str,
    odom_topic: str,
    truth_topic: str,
    no_sonar_stats: bool,
    png: Path | None,
    force: bool,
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
    from thrunmap.io.records import TopicNames
    from thrunmap.pipeline import check_outputs

    check_outputs(png, force=force)
    topics = TopicNames(sonar=sonar_topic, laser=laser_topic, odom=odom_topic, truth=truth_topic)
    with progress_bar(1.0, "reading the log", quiet=False) as tick:
        result = log_info(log, topics=topics, sonar_stats=not no_sonar_stats, progress=tick)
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
    for note in result.range_notes():
        console.print(f"[yellow]ranges on {note}[/]")
    for topic, n in result.log_time_backwards.items():
        console.print(
            f"[yellow]{topic}: {n} messages logged before the one ahead of them (the "
            "recorder's clock stepped back; header stamps are used)[/]"
        )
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


def _file_name(world_name: str) -> str:
    """A world's name as a file name: ':' and spaces to '_' ("office:3 turned 30 deg")."""
    return world_name.replace(":", "_").replace(" ", "_")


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
@force_option("Replace existing --png files and --export-map folders.")
@click.option(
    "--resolution",
    type=FiniteFloatRange(min=0.01, max=1.0),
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
    type=FiniteFloatRange(min=0),
    default=0.0,
    show_default=True,
    help="Time (s) at which to show doors.",
)
@click.option(
    "--turn",
    type=FiniteFloatRange(min=-360.0, max=360.0),
    default=0.0,
    show_default=True,
    help="Turn each world by this many degrees about its origin (as simulate --turn).",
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
    turn: float,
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
      thrunmap worlds office:3 --turn 30 --export-map maps/office3_turned --resolution 0.15
    """
    from thrunmap.pipeline import check_outputs
    from thrunmap.pipeline.pictures import world_picture
    from thrunmap.render import atomic_save_image, render_world
    from thrunmap.sim.raster import grid_stats
    from thrunmap.sim.worlds import bundled_world_names, load_world

    selected = list(names) or bundled_world_names()
    many = len(selected) > 1
    loaded = [load_world(name) for name in selected]
    if turn:
        from thrunmap.sim.world import world_variant

        loaded = [world_variant(w, turn_deg=turn) for w in loaded]

    def png_of(w: Any) -> Path | None:
        if png is None:
            return None
        return png / f"{_file_name(w.name)}.png" if many else png

    def map_of(w: Any) -> Path | None:
        if export_map is None:
            return None
        return export_map / _file_name(w.name) if many else export_map

    # Every output is checked before the first is written.
    check_outputs(*(png_of(w) for w in loaded), *(map_of(w) for w in loaded), force=force)
    if png is not None and many:
        png.mkdir(parents=True, exist_ok=True)
    rows = []
    for w in loaded:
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
        target = png_of(w)
        if target is not None:
            picture = world_picture(w, resolution=resolution, t=at_time)
            atomic_save_image(render_world(picture), target)
            row["png"] = str(target)
        folder = map_of(w)
        if folder is not None:
            from thrunmap.pipeline import export_ground_truth_map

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
