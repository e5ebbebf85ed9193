"""Options shared by several commands, defined once and stacked as decorators."""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import click
from rich.console import Console
from rich.progress import (
    BarColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

if TYPE_CHECKING:
    from thrunmap.sim.simulator import SimConfig
    from thrunmap.sim.world import World


class FiniteFloatRange(click.FloatRange):
    """``click.FloatRange`` that also refuses NaN and infinities (which compare as in range)."""

    name = "float range"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        """Convert like ``FloatRange``, then refuse a value that is not finite."""
        out = super().convert(value, param, ctx)
        if not math.isfinite(out):
            self.fail(f"{value!r} is not a finite number.", param, ctx)
        return out


F = TypeVar("F", bound=Callable[..., Any])

seed_option = click.option(
    "--seed",
    type=int,
    default=0,
    show_default=True,
    help="Seed of every random choice; same seed, same output bytes.",
)
quiet_option = click.option("--quiet", "-q", is_flag=True, help="No summary or progress on stderr.")
model_option = click.option(
    "--model",
    type=click.Path(path_type=Path, dir_okay=False),
    default=None,
    help="Network model file (default: the one shipped for the ring size).",
)
sonars_option = click.option(
    "--sonars",
    type=click.Choice(["24", "16"]),
    default="24",
    show_default=True,
    help="Transducers in the sonar ring.",
)


def force_option(help_text: str = "Replace the outputs if they exist.") -> Callable[[F], F]:
    """--force: the one rule of every command, an existing output is replaced only with it."""
    return click.option("--force", is_flag=True, help=help_text)


def _defaults() -> Any:
    """The library's defaults of the mapping options (GridOptions), read where they live."""
    from thrunmap.pipeline.grid import GridOptions

    return GridOptions()


SENSORS = ("network", "classic", "laser")


def sensor_option(help_text: str | None = None) -> Callable[[F], F]:
    """--sensor: which interpretation, the same three everywhere (network, classic, laser)."""
    return click.option(
        "--sensor",
        type=click.Choice(SENSORS),
        default=_defaults().sensor,
        show_default=True,
        help=help_text
        or "Interpretation: the sonar network, the classic inverse sonar model, or the laser "
        "beam model (/scan).",
    )


def resolution_option(
    default: float | None = None,
    help_text: str = "Cell size (m).",
    *,
    low: float = 0.01,
    high: float = 2.0,
) -> Callable[[F], F]:
    """--resolution in metres, within [low, high] (default: the library's map resolution)."""
    return click.option(
        "--resolution",
        type=FiniteFloatRange(low, high),
        default=_defaults().resolution if default is None else default,
        show_default=True,
        help=help_text,
    )


def optional_resolution_option(help_text: str) -> Callable[[F], F]:
    """--resolution without a default (for inputs that carry their own)."""
    return click.option(
        "--resolution", type=FiniteFloatRange(0.001, 10.0), default=None, help=help_text
    )


def gamma_option(help_text: str = "Decay of old evidence per scan (1: none).") -> Callable[[F], F]:
    """--gamma, the decay per scan of [Thr98] section 2.4, in (0, 1]."""
    return click.option(
        "--gamma",
        type=FiniteFloatRange(0, 1, min_open=True),
        default=_defaults().gamma,
        show_default=True,
        help=help_text,
    )


def given(ctx: click.Context, name: str) -> bool:
    """Whether the user gave option ``name`` (a parameter name), rather than its default."""
    source = ctx.get_parameter_source(name)
    return source is not None and source not in (
        click.core.ParameterSource.DEFAULT,
        click.core.ParameterSource.DEFAULT_MAP,
    )


integration_option = click.option(
    "--integration",
    type=click.Choice(["walls", "paper"]),
    default="walls",
    show_default=True,
    help="walls: a scan's free evidence is held back and stops at cells the map holds as "
    "occupied (no free space claimed through known walls); paper: every scan as [Thr98] eq. 1.",
)

json_option = click.option(
    "--json", "as_json", is_flag=True, help="Print machine-readable results as JSON on stdout."
)


def out_option(default: str | None = None, help_text: str = "Output file.") -> Callable[[F], F]:
    return click.option(
        "--out",
        "-o",
        type=click.Path(path_type=Path, dir_okay=False),
        default=default,
        required=default is None,
        show_default=True,
        help=help_text,
    )


def topic_options(func: F) -> F:
    """--sonar-topic, --laser-topic, --odom-topic, --truth-topic for logs from other tools."""
    for name, default, what in (
        ("truth", "/ground_truth", "ground-truth poses (nav_msgs/Odometry)"),
        (
            "odom",
            "/odom",
            "odometry: nav_msgs/Odometry, or a tf2_msgs/TFMessage topic such as /tf, read "
            "for its odom -> base_link transform",
        ),
        ("laser", "/scan", "laser scans (sensor_msgs/LaserScan)"),
        ("sonar", "/sonar", "sonar rings (sensor_msgs/LaserScan, one range per transducer)"),
    ):
        func = click.option(
            f"--{name}-topic",
            default=default,
            show_default=True,
            help=f"Topic of the {what}.",
        )(func)
    return func


def emit_json(data: Any) -> None:
    """Results as JSON on stdout (sorted keys, numpy scalars as floats)."""
    click.echo(json.dumps(data, indent=2, sort_keys=True, default=float))


def err_console(quiet: bool) -> Console:
    """A console on stderr (summaries never mix with --json output on stdout)."""
    return Console(stderr=True, quiet=quiet, highlight=False)


def out_console() -> Console:
    """A console on stdout, for commands whose report is their result (info, worlds)."""
    return Console(highlight=False, soft_wrap=True)


@contextmanager
def progress_bar(
    total: float | None, description: str, *, quiet: bool, unit: str = ""
) -> Iterator[Callable[[float], None]]:
    """A rich progress bar on stderr, shown only on a terminal and without --quiet.

    Yields a callback taking the amount done so far. With ``total`` None (a run whose length
    is not known in advance) the bar pulses and shows the amount done, in ``unit``.
    """
    if quiet or not sys.stderr.isatty():
        yield lambda done: None
        return
    if total is None:
        columns = [
            TextColumn("{task.description}"),
            BarColumn(),
            TextColumn("{task.completed:,.0f}" + (f" {unit}" if unit else "")),
            TimeElapsedColumn(),
        ]
    else:
        columns = [
            TextColumn("{task.description}"),
            BarColumn(),
            TextColumn("{task.percentage:>3.0f}%"),
            TimeRemainingColumn(),
        ]
    with Progress(*columns, console=Console(stderr=True), transient=True) as bar:
        task = bar.add_task(description, total=total)
        if total is None:
            yield lambda done: bar.update(task, completed=done)
        else:
            yield lambda done: bar.update(task, completed=min(done, total))


def parse_point(text: str, option: str) -> tuple[float, float]:
    """An X,Y option value in metres (wrong usage otherwise)."""
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise click.BadParameter(f"'{text}' is not X,Y in metres.", param_hint=option) from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise click.BadParameter(f"'{text}' is not a finite point.", param_hint=option)
    return (x, y)


# -- simulated runs: simulate, explore, navigate ------------------------------------------------

world_option = click.option(
    "--world",
    "-w",
    default="map1",
    show_default=True,
    help="Bundled world name, office:SEED (procedural office), or a world file.",
)


MAX_DURATION = 86_400.0  # a day of simulated time: more is a mistake, not an experiment


def duration_option(help_text: str) -> Callable[[F], F]:
    """--duration: simulated seconds, positive and at most a day; default None."""
    return click.option(
        "--duration",
        type=FiniteFloatRange(min=0, max=MAX_DURATION, min_open=True),
        default=None,
        help=help_text,
    )


def robot_options(*, no_sonar: bool) -> Callable[[F], F]:
    """The simulated robot and world variant: --sonars, --laser, --laser-fov, (--no-sonar),
    --odom-noise, --max-speed, --scan-rate, --odom-rate, --robot-radius, --no-people, --doors,
    --turn.
    Their values go to :func:`sim_setup` as they are; the defaults are the simulator's."""
    from thrunmap.sim.robot import DriveLimits
    from thrunmap.sim.simulator import SimConfig

    limits, sim = DriveLimits(), SimConfig()
    stack: list[Callable[[F], F]] = [
        sonars_option,
        click.option(
            "--laser",
            type=click.Choice(["none", "180", "360"]),
            default="none",
            show_default=True,
            help="Also simulate a laser range finder with this many beams on /scan "
            "(over --laser-fov: 180 beams 1 degree apart, 360 beams 0.5 degrees apart).",
        ),
        click.option(
            "--laser-fov",
            type=click.Choice(["180", "360"]),
            default="180",
            show_default=True,
            help="Laser field of view in degrees, centred on the heading.",
        ),
    ]
    if no_sonar:
        stack.append(
            click.option("--no-sonar", is_flag=True, help="Leave the sonar out (laser-only logs).")
        )
    stack += [
        click.option(
            "--odom-noise",
            type=FiniteFloatRange(min=0),
            default=1.0,
            show_default=True,
            help="Multiplier of every odometry error (0: perfect dead reckoning).",
        ),
        click.option(
            "--max-speed",
            type=FiniteFloatRange(min=0.05, max=2.0),
            default=limits.max_speed,
            show_default=True,
            help="Top speed, m/s.",
        ),
        click.option(
            "--scan-rate",
            type=FiniteFloatRange(min=0.5, max=50),
            default=sim.scan_rate,
            show_default=True,
            help="Scans per second.",
        ),
        click.option(
            "--odom-rate",
            type=FiniteFloatRange(min=1, max=100),
            default=sim.odom_rate,
            show_default=True,
            help="Odometry, /tf and ground-truth messages per second.",
        ),
        click.option(
            "--robot-radius",
            type=FiniteFloatRange(min=0.1, max=1.0),
            default=None,
            help="Override the world's robot radius (m).",
        ),
        click.option(
            "--no-people",
            is_flag=True,
            help="Leave the world's people out (to measure what moving obstacles do to a map).",
        ),
        click.option(
            "--doors",
            type=click.Choice(["schedule", "open", "closed"]),
            default="schedule",
            show_default=True,
            help="Doors as the world's schedule says, or all open, or all closed, for the "
            "whole run.",
        ),
        click.option(
            "--turn",
            type=FiniteFloatRange(min=-360.0, max=360.0),
            default=0.0,
            show_default=True,
            help="Turn the whole world by this many degrees about its origin (the same "
            "building in another orientation, to check that what is made of it does not "
            "depend on how it lies on the grid).",
        ),
    ]

    def decorate(func: F) -> F:
        for option in reversed(stack):
            func = option(func)
        return func

    return decorate


def mapping_robot_options(prefix: str = "") -> Callable[[F], F]:
    """The mapping robot's options (explore, navigate; ``simulate --explore/--goal``, whose
    help texts start with ``prefix``): --poses, --gamma, --resolution, --init-map, --map-out,
    --png, --compare-planners, and --force (for every output of the run)."""
    stack = [
        click.option(
            "--poses",
            type=click.Choice(["truth", "estimated"]),
            default="truth",
            show_default=True,
            help=f"{prefix}Map at the true poses, or at the poses the robot tracks itself "
            "(odometry, map matching and walls, as localize does).",
        ),
        gamma_option(f"{prefix}Decay of the robot's map per scan (1: no decay)."),
        resolution_option(
            help_text=f"{prefix}Cell size of the robot's map, metres.", low=0.05, high=0.5
        ),
        click.option(
            "--init-map",
            type=click.Path(path_type=Path, file_okay=False),
            default=None,
            help=f"{prefix}Start from this map folder (from --map-out or build-grid --poses "
            "truth in the same world) instead of an empty map.",
        ),
        click.option(
            "--map-out",
            type=click.Path(path_type=Path, file_okay=False),
            default=None,
            help=f"{prefix}Write the robot's final map as a map folder (build-grid's files).",
        ),
        click.option(
            "--png",
            type=click.Path(path_type=Path, dir_okay=False),
            default=None,
            help=f"{prefix}Draw the value function mid-run and the path over the map "
            "([Thr98] Fig. 12).",
        ),
        click.option(
            "--compare-planners",
            is_flag=True,
            help=f"{prefix}Also time every value-function update with the reset alone and from "
            "scratch (with and without the bounding box), for the report.",
        ),
        force_option("Replace the outputs (--out, --map-out, --png) if they exist."),
    ]

    def decorate(func: F) -> F:
        for option in reversed(stack):
            func = option(func)
        return func

    return decorate


def sim_setup(
    world: str,
    *,
    seed: int,
    duration: float | None,
    sonars: str,
    laser: str,
    laser_fov: str,
    odom_noise: float,
    max_speed: float,
    scan_rate: float,
    odom_rate: float,
    robot_radius: float | None,
    no_people: bool,
    doors: str,
    no_sonar: bool = False,
    turn: float = 0.0,
) -> tuple[World, SimConfig]:
    """The world (with its variant applied) and the ``SimConfig`` the options describe.

    Parameters
    ----------
    world : str
        A bundled world's name, ``office:SEED`` or a world file.
    seed, duration, sonars, laser, laser_fov, odom_noise, max_speed, scan_rate, odom_rate, \
robot_radius, no_people, doors, no_sonar, turn
        The option values of :func:`robot_options` and ``--seed``, ``--duration``.

    Returns
    -------
    world : thrunmap.sim.world.World
        The loaded world (radius, people, doors and orientation as the options say).
    config : thrunmap.sim.simulator.SimConfig
        The run's settings.
    """
    from thrunmap.sim.robot import DriveLimits, OdometryModel
    from thrunmap.sim.simulator import SimConfig
    from thrunmap.sim.sonar import LaserModel, SonarModel
    from thrunmap.sim.world import world_variant
    from thrunmap.sim.worlds import load_world

    if no_sonar and laser == "none":
        raise click.UsageError("--no-sonar needs --laser 180 or --laser 360: a log needs a sensor.")
    w = load_world(world)
    if robot_radius is not None or no_people or doors != "schedule" or turn:
        w = world_variant(
            w, robot_radius=robot_radius, people=not no_people, doors=doors, turn_deg=turn
        )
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
    return w, config
