"""The ``thrunmap`` command group; the subcommands live in one module per stage."""

from __future__ import annotations

import os
import signal
import sys
import threading
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any

import click

from thrunmap import __version__
from thrunmap.errors import ThrunmapError

from .exploration import explore, navigate
from .grid import build_grid, score_map
from .importers import import_group
from .localize import localize, score_relations
from .plan import evaluate_loss, plan
from .sensor import interpret, train_net
from .simulation import info, simulate, worlds
from .topology import extract_topology


class _Terminated(BaseException):
    """SIGTERM arrived: unwinds the run like KeyboardInterrupt, so every output still being
    written under a temporary name is removed on the way out (Python's default for SIGTERM is
    to die on the spot, leaving them behind)."""


@contextmanager
def _sigterm_unwinds() -> Iterator[None]:
    """Turn SIGTERM into :class:`_Terminated` in this process while a command runs."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    owner = os.getpid()

    def handler(signum: int, frame: FrameType | None) -> None:
        if os.getpid() != owner:  # a forked worker: die as the default would
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
            os.kill(os.getpid(), signal.SIGTERM)
            return
        raise _Terminated

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextmanager
def _warnings_as_lines() -> Iterator[None]:
    """Print the library's warnings (ThrunmapWarning: usable but unusual input) as one
    ``Warning: ...`` line on stderr each."""
    from thrunmap.errors import ThrunmapWarning

    def show(message: Any, category: type[Warning], *args: Any, **kwargs: Any) -> None:
        if issubclass(category, ThrunmapWarning):
            click.echo(f"Warning: {message}", err=True)
        else:
            shown(message, category, *args, **kwargs)

    shown = warnings.showwarning
    with warnings.catch_warnings():
        warnings.simplefilter("default", ThrunmapWarning)
        warnings.showwarning = show
        yield


class _Group(click.Group):
    """Turns the library's expected failures into one-line errors with exit code 1, and
    SIGINT and SIGTERM into a clean stop (exit codes 130 and 143, nothing half-written left)."""

    def invoke(self, ctx: click.Context) -> Any:
        try:
            with _sigterm_unwinds(), _warnings_as_lines():
                return super().invoke(ctx)
        except _Terminated:
            click.echo("Error: stopped by SIGTERM; no output was written.", err=True)
            raise SystemExit(128 + signal.SIGTERM) from None
        except KeyboardInterrupt:
            click.echo("\nError: interrupted (SIGINT); no output was written.", err=True)
            raise SystemExit(128 + signal.SIGINT) from None
        except ThrunmapError as err:
            # One line, whatever the message quotes (a parser's multi-line report).
            raise click.ClickException(" ".join(str(err).split())) from err
        except OSError as err:  # disk full, permissions: expected outside our control
            raise click.ClickException(
                f"{err.strerror or err}: {err.filename or ''}".rstrip(": ")
            ) from err


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="thrunmap")
def main() -> None:
    """Maps a robot can plan with, from sonar and odometry logs (Thrun 1998).

    \b
    Pipeline:  simulate / explore / navigate -> LOG.mcap -> build-grid / localize -> map
               -> extract-topology -> plan / evaluate-loss
    Start with:  thrunmap simulate --world map1 --out run.mcap && thrunmap info run.mcap
    """


for _command in (
    simulate,
    explore,
    navigate,
    info,
    worlds,
    train_net,
    interpret,
    build_grid,
    score_map,
    localize,
    score_relations,
    extract_topology,
    plan,
    evaluate_loss,
    import_group,
):
    main.add_command(_command)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
