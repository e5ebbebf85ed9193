"""Options shared by several commands, defined once and stacked as decorators."""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TypeVar

import click
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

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
    total: float, description: str, *, quiet: bool
) -> Iterator[Callable[[float], None]]:
    """A rich progress bar on stderr, shown only on a terminal and without --quiet; yields a
    callback taking the amount done so far."""
    if quiet or not sys.stderr.isatty():
        yield lambda done: None
        return
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.percentage:>3.0f}%"),
        TimeRemainingColumn(),
        console=Console(stderr=True),
        transient=True,
    ) as bar:
        task = bar.add_task(description, total=total)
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
