"""The thin layer the CLI calls: each function runs one stage from files to files."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from .logs import LogWriter
from .simulator import SimConfig, SimSummary, run_simulation
from .world import World, load_world

__all__ = ["simulate_to_log"]


def simulate_to_log(
    world: str | Path | World,
    out: Path,
    config: SimConfig,
    *,
    progress: Callable[[float], None] | None = None,
) -> tuple[World, SimSummary, int]:
    """Simulate a run in ``world`` and write it to ``out`` (MCAP, via ``out.part``).

    Returns the world, the run's summary and the number of messages written.
    """
    w = world if isinstance(world, World) else load_world(world)
    with LogWriter(out, metadata=config.metadata(w), world_text=w.source) as writer:
        summary = run_simulation(w, config, writer.write, progress=progress)
    return w, summary, writer.count
