"""The import commands: logs recorded by other tools into the project's MCAP format."""

from __future__ import annotations

from pathlib import Path

import click

from thrunmap.pipeline.importers import CarmenImport

from .options import (
    FiniteFloatRange,
    emit_json,
    err_console,
    json_option,
    quiet_option,
    seed_option,
)

_CARMEN = CarmenImport()  # the defaults, where the library defines them


@click.group("import")
def import_group() -> None:
    """Convert logs from other tools into thrunmap's MCAP format.

    \b
    Examples:
      thrunmap import carmen intel.clf --out intel.mcap
      thrunmap import carmen intel-corrected.log.gz --odometry-from laser --drift 1 \\
          --truth-from-scans --out intel.mcap
    """


@import_group.command("carmen")
@click.argument("log", type=click.Path(path_type=Path))
@click.option(
    "--out",
    "-o",
    type=click.Path(path_type=Path, dir_okay=False),
    required=True,
    help="MCAP log to write (/scan, /odom, /tf; /ground_truth with --truth-from-scans).",
)
@click.option(
    "--odometry-from",
    type=click.Choice(["auto", "odom", "laser"]),
    default="auto",
    show_default=True,
    help="Where /odom comes from: the ODOM lines, the poses on the laser lines, or ODOM "
    "lines when the log has them.",
)
@click.option(
    "--drift",
    type=FiniteFloatRange(0, 100),
    default=_CARMEN.drift,
    show_default=True,
    help="Add wheel-encoder drift to the odometry: the simulator's error model scaled by "
    "this factor (0: the odometry as recorded; 1: about 5 m in 500 m).",
)
@seed_option
@click.option(
    "--truth-from-scans",
    is_flag=True,
    help="Also write the laser lines' poses on /ground_truth (for corrected logs, whose "
    "laser poses are a reference trajectory).",
)
@click.option(
    "--tum",
    type=click.Path(path_type=Path, dir_okay=False),
    default=None,
    help="Also write the laser lines' poses as a TUM trajectory.",
)
@click.option(
    "--max-range",
    type=FiniteFloatRange(0, None, min_open=True),
    default=_CARMEN.max_range,
    show_default=True,
    help="FLASER readings at or beyond this are no returns (ROBOTLASER1 lines carry their own).",
)
@click.option("--rear", is_flag=True, help="Read the rear laser (RLASER) instead of FLASER.")
@click.option("--force", is_flag=True, help="Replace the output log if it exists.")
@quiet_option
@json_option
def carmen(
    log: Path,
    out: Path,
    odometry_from: str,
    drift: float,
    seed: int,
    truth_from_scans: bool,
    tum: Path | None,
    max_range: float,
    rear: bool,
    force: bool,
    quiet: bool,
    as_json: bool,
) -> None:
    """Convert a CARMEN log (FLASER / RLASER / ROBOTLASER1 and ODOM lines, plain or .gz).

    Lines that do not parse, and messages whose time is not after the previous one of their
    kind, are skipped and counted in the summary; a log without laser lines is an error.
    """
    from thrunmap.pipeline import CarmenImport, import_carmen

    options = CarmenImport(
        drift=drift,
        seed=seed,
        odometry_from=odometry_from,
        truth_from_scans=truth_from_scans,
        max_range=max_range,
        rear=rear,
        force=force,
        tum=tum,
    )
    result = import_carmen(log, out, options)
    if as_json:
        emit_json(result.as_dict())
        return
    console = err_console(quiet)
    console.print(
        f"[bold]{out}[/]: {result.scans} scans and {result.odometry} odometry messages "
        f"(from {result.odometry_from}) over {result.duration:.0f} s, "
        f"{result.lines:,} lines at {result.lines_per_second:,.0f} lines/s"
    )
    if result.readings:
        kinds = ", ".join(f"{v:,} {k}" for k, v in result.readings.items())
        console.print(f"laser readings that are not distances: {kinds}")
    if result.malformed:
        bad = ", ".join(f"{k} {v}" for k, v in result.malformed.items())
        console.print(f"skipped as malformed or out of order: {bad}")
