"""The ``thrunmap`` command group and its subcommands."""

from __future__ import annotations

import json
import math
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import click
from rich.table import Table

from thrunmap import __version__
from thrunmap.errors import ThrunmapError
from thrunmap.training import EVALUATION_WORLDS, TrainConfig

from .options import (
    err_console,
    json_option,
    out_console,
    out_option,
    progress_bar,
    quiet_option,
    seed_option,
    topic_options,
)


class _Group(click.Group):
    """Turns the library's expected failures into one-line errors with exit code 1."""

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except ThrunmapError as err:
            raise click.ClickException(str(err)) from err
        except OSError as err:  # disk full, permissions: expected outside our control
            raise click.ClickException(
                f"{err.strerror or err}: {err.filename or ''}".rstrip(": ")
            ) from err


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="thrunmap")
def main() -> None:
    """Maps a robot can plan with, from sonar and odometry logs (Thrun 1998).

    \b
    Pipeline:  simulate -> LOG.mcap -> build-grid / localize -> map -> extract-topology
               -> plan / evaluate-loss
    Start with:  thrunmap simulate --world map1 --out run.mcap && thrunmap info run.mcap
    """


def _emit_json(data: Any) -> None:
    click.echo(json.dumps(data, indent=2, sort_keys=True, default=float))


@main.command()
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
@click.option(
    "--sonars",
    type=click.Choice(["24", "16"]),
    default="24",
    show_default=True,
    help="Transducers in the sonar ring.",
)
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
    """
    from thrunmap.pipeline import simulate_to_log
    from thrunmap.robot import DriveLimits, OdometryModel
    from thrunmap.simulator import SimConfig
    from thrunmap.sonar import LaserModel, SonarModel
    from thrunmap.world import load_world

    if no_sonar and laser == "none":
        raise click.UsageError("--no-sonar needs --laser 180 or --laser 360: a log needs a sensor.")
    if out.suffix != ".mcap":
        raise click.UsageError(f"--out '{out}' must end in .mcap.")
    w = load_world(world)
    if robot_radius is not None:
        w = replace(w, robot_radius=robot_radius)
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
    console = err_console(quiet or as_json)
    with progress_bar(duration or 0, f"simulating {w.name}", quiet=quiet or not duration) as tick:
        w, summary, count = simulate_to_log(w, out, config, progress=tick)
    result = {
        "log": str(out),
        "world": w.name,
        "seed": seed,
        "messages": count,
        **summary.as_dict(),
    }
    if as_json:
        _emit_json(result)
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


@main.command()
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
    from thrunmap.info import log_info
    from thrunmap.logs import TopicNames

    topics = TopicNames(sonar=sonar_topic, laser=laser_topic, odom=odom_topic, truth=truth_topic)
    result = log_info(log, topics=topics, sonar_stats=not no_sonar_stats)
    if png is not None:
        from thrunmap.render import atomic_save_image, render_run

        picture = render_run(
            result.world,
            truth_xy=result.truth_xy,
            odom_xy=result.odom_xy,
            scan_points=result.sonar_points,
        )
        atomic_save_image(picture, png)
    if as_json:
        _emit_json(result.as_dict())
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


def _int_list(text: str, *, name: str, low: int, high: int) -> tuple[int, ...]:
    try:
        values = tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise click.BadParameter(
            f"'{text}' is not a comma-separated list of integers.", param_hint=name
        ) from None
    if not values or any(not low <= v <= high for v in values):
        raise click.BadParameter(f"'{text}': each value must be in {low}..{high}.", param_hint=name)
    return values


_TRAIN = TrainConfig()  # the defaults of train-net, in one place


@main.command("train-net")
@out_option(help_text="Model file to write (.npz); the report goes beside it.")
@click.option(
    "--sonars",
    type=click.Choice(["24", "16"]),
    default="24",
    show_default=True,
    help="Transducers in the sonar ring.",
)
@click.option(
    "--train-worlds",
    type=click.IntRange(1, 1000),
    default=len(_TRAIN.train_seeds),
    show_default=True,
    help="Procedural training worlds office:0 .. office:N-1.",
)
@click.option(
    "--validation-worlds",
    type=click.IntRange(1, 100),
    default=len(_TRAIN.validation_seeds),
    show_default=True,
    help="Held-out validation worlds office:1000 .. office:1000+M-1.",
)
@click.option(
    "--scans-per-world",
    type=click.IntRange(1, 100_000),
    default=_TRAIN.scans_per_world,
    show_default=True,
    help="Simulated scans per training world.",
)
@click.option(
    "--cells-per-scan",
    type=click.IntRange(1, 100_000),
    default=_TRAIN.cells_per_scan,
    show_default=True,
    help="Training cells drawn from each scan's local grid.",
)
@click.option(
    "--hidden",
    default=",".join(map(str, _TRAIN.hidden)),
    show_default=True,
    help="Hidden layer widths, comma-separated (1 to 4 layers of 1..512).",
)
@click.option(
    "--epochs",
    type=click.IntRange(1, 10_000),
    default=_TRAIN.epochs,
    show_default=True,
    help="At most this many passes over the data.",
)
@click.option(
    "--patience",
    type=click.IntRange(1, 1000),
    default=_TRAIN.patience,
    show_default=True,
    help="Stop after this many epochs without a better validation loss.",
)
@click.option(
    "--batch-size", type=click.IntRange(16, 1_000_000), default=_TRAIN.batch_size, show_default=True
)
@click.option(
    "--learning-rate",
    type=click.FloatRange(0, 1, min_open=True),
    default=_TRAIN.learning_rate,
    show_default=True,
)
@click.option(
    "--resolution",
    type=click.FloatRange(0.02, 1.0),
    default=_TRAIN.resolution,
    show_default=True,
    help="Local grid resolution (m) of the training cells.",
)
@click.option(
    "--test-worlds",
    default=",".join(_TRAIN.test_worlds),
    show_default=True,
    help="Evaluation worlds to score on after training (comma-separated, or 'none').",
)
@click.option(
    "--hidden-target",
    type=click.Choice(["soft", "true"]),
    default="soft",
    show_default=True,
    help="Target of cells hidden behind the first surface: 0.5 (soft) or their true occupancy.",
)
@seed_option
@quiet_option
@json_option
def train_net(
    out: Path,
    sonars: str,
    train_worlds: int,
    validation_worlds: int,
    scans_per_world: int,
    cells_per_scan: int,
    hidden: str,
    epochs: int,
    patience: int,
    batch_size: int,
    learning_rate: float,
    resolution: float,
    test_worlds: str,
    hidden_target: str,
    seed: int,
    quiet: bool,
    as_json: bool,
) -> None:
    """Train the neural sonar interpretation on simulated scans.

    Simulates scans in procedural office worlds (never in the evaluation worlds map1, map2,
    map3, loop, campus, door), trains a small MLP on binary cross-entropy to give P(occupied)
    for each configuration-space cell from the four readings nearest in direction, stops early
    on held-out worlds, and scores the result against the classic inverse sonar model. Writes
    OUT (weights, normalisation, layout, provenance, scores) and OUT.report.json/.txt.

    \b
    Examples:
      thrunmap train-net --out sonar24.npz
      thrunmap train-net --sonars 16 --out sonar16.npz --seed 3
      thrunmap train-net --train-worlds 4 --scans-per-world 20 --epochs 3 --out tiny.npz
    """
    from thrunmap.pipeline import train_model

    if out.suffix != ".npz":
        raise click.UsageError(f"--out '{out}' must end in .npz.")
    layers = _int_list(hidden, name="--hidden", low=1, high=512)
    if len(layers) > 4:
        raise click.BadParameter("at most 4 hidden layers.", param_hint="--hidden")
    tests = (
        ()
        if test_worlds.strip().lower() == "none"
        else tuple(w.strip() for w in test_worlds.split(",") if w.strip())
    )
    unknown = sorted(set(tests) - set(EVALUATION_WORLDS))
    if unknown:
        raise click.BadParameter(
            f"{', '.join(unknown)}: test worlds must be among {', '.join(EVALUATION_WORLDS)}.",
            param_hint="--test-worlds",
        )
    config = TrainConfig(
        sonars=int(sonars),
        train_seeds=tuple(range(train_worlds)),
        validation_seeds=tuple(range(1000, 1000 + validation_worlds)),
        scans_per_world=scans_per_world,
        cells_per_scan=cells_per_scan,
        validation_scans_per_world=max(
            1, round(scans_per_world * _TRAIN.validation_scans_per_world / _TRAIN.scans_per_world)
        ),
        hidden=layers,
        epochs=epochs,
        batch_size=batch_size,
        learning_rate=learning_rate,
        patience=patience,
        resolution=resolution,
        seed=seed,
        hidden_target=0.5 if hidden_target == "soft" else None,
        test_worlds=tests,
    )
    console = err_console(quiet or as_json)
    with progress_bar(1.0, "training", quiet=quiet) as tick:

        def progress(stage: str, done: float, total: float) -> None:
            tick(done / max(total, 1.0))

        report, json_path, text_path = train_model(config, out, progress=progress)
    if as_json:
        _emit_json({"model": str(out), "report": str(json_path), **report.as_dict()})
        return
    console.print(f"[bold]{out}[/]: {report.summary()}")
    console.print(f"report: {json_path}, {text_path}")


@main.command()
@click.argument("log", type=click.Path(path_type=Path))
@click.option(
    "--scan",
    "scans",
    type=click.IntRange(min=0),
    multiple=True,
    required=True,
    help="Index of a scan to show (0 = first); repeat for several.",
)
@out_option(help_text="PNG to write.")
@click.option(
    "--model",
    type=click.Path(path_type=Path, dir_okay=False),
    default=None,
    help="Network model file (default: the one shipped for the ring size).",
)
@click.option(
    "--sensor",
    type=click.Choice(["sonar", "laser"]),
    default="sonar",
    show_default=True,
    help="Which scans to interpret.",
)
@click.option(
    "--resolution",
    type=click.FloatRange(0.02, 1.0),
    default=0.15,
    show_default=True,
    help="Local grid resolution (m).",
)
@topic_options
@json_option
def interpret(
    log: Path,
    scans: tuple[int, ...],
    out: Path,
    model: Path | None,
    sensor: str,
    resolution: float,
    sonar_topic: str,
    laser_topic: str,
    odom_topic: str,
    truth_topic: str,
    as_json: bool,
) -> None:
    """Draw scans and their local interpretations, as the paper's Fig. 3.

    For each chosen scan: the readings from above (with the true obstacles when the log carries
    its world), then the local occupancy maps of the network and of the classic inverse sonar
    model (for --sensor laser: the beam model). White is free, black occupied, grey unknown.

    \b
    Examples:
      thrunmap interpret sample_logs/map1_sonar.mcap --scan 40 --scan 300 --out fig3.png
      thrunmap interpret run.mcap --scan 10 --model my_model.npz --out scan10.png
      thrunmap interpret loop.mcap --sensor laser --scan 5 --out laser5.png
    """
    from thrunmap.logs import TopicNames
    from thrunmap.pipeline import interpret_log

    if out.suffix != ".png":
        raise click.UsageError(f"--out '{out}' must end in .png.")
    topics = TopicNames(sonar=sonar_topic, laser=laser_topic, odom=odom_topic, truth=truth_topic)
    result = interpret_log(
        log, list(scans), out, model=model, resolution=resolution, sensor=sensor, topics=topics
    )
    if as_json:
        _emit_json(result)
        return
    err_console(False).print(
        f"wrote {out}: scans {', '.join(map(str, scans))}, "
        f"{' beside '.join(result['interpreters'])}"
    )


def _extent(text: str | None) -> tuple[float, float, float, float] | None:
    if text is None:
        return None
    try:
        x0, y0, x1, y1 = (float(v) for v in text.split(","))
    except ValueError:
        raise click.BadParameter(
            f"'{text}' is not XMIN,YMIN,XMAX,YMAX in metres.", param_hint="--extent"
        ) from None
    if not (x1 > x0 and y1 > y0):
        raise click.BadParameter(
            f"'{text}': XMAX must exceed XMIN and YMAX YMIN.", param_hint="--extent"
        )
    return (x0, y0, x1, y1)


def _print_score(console: Any, score: dict[str, Any]) -> None:
    console.print(
        f"score on {score['explored_cells']:,} explored cells: cross-entropy "
        f"{score['cross_entropy']:.3f}, accuracy {score['accuracy']:.3f}, AUC {score['auc']:.3f}; "
        f"{score['free_explored_fraction']:.1%} of the free C-space explored"
    )


@main.command("build-grid")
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
@click.option(
    "--sensor",
    type=click.Choice(["network", "classic", "laser"]),
    default="network",
    show_default=True,
    help="Interpretation: the sonar network, the classic inverse "
    "sonar model, or the laser beam model (/scan).",
)
@click.option(
    "--model",
    type=click.Path(path_type=Path, dir_okay=False),
    default=None,
    help="Network model file (default: the one shipped for the ring size).",
)
@click.option(
    "--resolution",
    type=click.FloatRange(0, 2.0, min_open=True),
    default=0.15,
    show_default=True,
    help="Cell size (m).",
)
@click.option(
    "--extent",
    default=None,
    metavar="XMIN,YMIN,XMAX,YMAX",
    help="Map extent in metres (default: the trajectory plus the sensor range).",
)
@click.option(
    "--gamma",
    type=click.FloatRange(0, 1, min_open=True),
    default=0.9999,
    show_default=True,
    help="Decay of old evidence per scan (1: none).",
)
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
    type=click.FloatRange(0, 0.5, max_open=True),
    default=0.15,
    show_default=True,
    help="A scan updates a cell only where its local P(occupied) "
    "differs from 0.5 by more than this (weak evidence is left out).",
)
@click.option("--force", is_flag=True, help="Replace the output folder if it exists.")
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
    evidence decayed by GAMMA per scan. Writes OUT/map.yaml + map.pgm (ROS map_server,
    trinary), map.npz (probabilities, log-odds, explored mask), map.png, map_relief.png, and,
    when the log carries its world, map_score.json (cross-entropy, accuracy and AUC on explored
    cells against the ground-truth C-space).

    \b
    Examples:
      thrunmap build-grid sample_logs/map1_sonar.mcap --poses truth --out maps/map1
      thrunmap build-grid run.mcap --sensor classic --out maps/classic
      thrunmap build-grid run.mcap --poses localized.tum --out maps/localized
      thrunmap build-grid loop.mcap --sensor laser --resolution 0.1 --out maps/loop
      thrunmap build-grid door2.mcap --init-map maps/door1 --out maps/door2 --mcap map.mcap
    """
    from thrunmap.logs import TopicNames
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
    )
    topics = TopicNames(sonar=sonar_topic, laser=laser_topic, odom=odom_topic, truth=truth_topic)
    console = err_console(quiet or as_json)
    with progress_bar(0, "integrating", quiet=True) as tick:
        result = run_build(log, out, options, topics=topics, progress=tick)
    if as_json:
        _emit_json(result)
        return
    console.print(
        f"[bold]{out}[/]: {result['scans']} scans ({poses} poses, {sensor}) into "
        f"{result['cols']} x {result['rows']} cells at {resolution:g} m, "
        f"{result['explored_cells']:,} explored"
    )
    if result["score"] is not None:
        _print_score(console, result["score"])


@main.command("score-map")
@click.argument("map_folder", type=click.Path(path_type=Path))
@click.argument("log", type=click.Path(path_type=Path))
@topic_options
@json_option
def score_map(
    map_folder: Path,
    log: Path,
    sonar_topic: str,
    laser_topic: str,
    odom_topic: str,
    truth_topic: str,
    as_json: bool,
) -> None:
    """Score a map folder against the ground truth of a simulated log.

    \b
    Examples:
      thrunmap score-map maps/map1 sample_logs/map1_sonar.mcap
      thrunmap score-map maps/localized run.mcap --json
    """
    from thrunmap.logs import TopicNames
    from thrunmap.pipeline import score_map_files

    topics = TopicNames(sonar=sonar_topic, laser=laser_topic, odom=odom_topic, truth=truth_topic)
    score = score_map_files(map_folder, log, topics=topics)
    if as_json:
        _emit_json(score)
        return
    _print_score(out_console(), score)


@main.command()
@click.argument("names", nargs=-1)
@click.option(
    "--png",
    type=click.Path(path_type=Path),
    default=None,
    help="Render to this PNG file (one world) or into this folder (several).",
)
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
    """
    from thrunmap.raster import grid_stats
    from thrunmap.render import atomic_save_image, render_world
    from thrunmap.world import bundled_world_names, load_world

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
            atomic_save_image(render_world(w, resolution=resolution, t=at_time), target)
            row["png"] = str(target)
        rows.append(row)
    if as_json:
        _emit_json(rows)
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
        if "png" in row:
            console.print(f"wrote {row['png']}")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
