"""The simulate stage: a world and a run's settings in, one MCAP log out."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from ..io.logs import LogWriter
from ..sim.simulator import Driver, SimConfig, SimSummary, run_simulation
from ..sim.world import World
from ..sim.worlds import load_world

__all__ = ["simulate_to_log"]


def simulate_to_log(
    world: str | Path | World,
    out: Path,
    config: SimConfig,
    *,
    progress: Callable[[float], None] | None = None,
    driver: Driver | None = None,
) -> tuple[World, SimSummary, int]:
    """Simulate a run in ``world`` and write it to ``out`` (MCAP, via ``out.part``).

    Parameters
    ----------
    world : str, Path or World
        A bundled world's name, ``office:SEED``, a world file, or a loaded world.
    out : Path
        The log to write (``.mcap``); written to ``out.part`` and renamed when complete.
    config : SimConfig
        Seed, duration, sensors, odometry and rates.
    progress : callable taking a float, optional
        Called with the simulated time (seconds) at every scan.
    driver : Driver, optional
        Chooses the goals instead of the tour (a mapping driver, for example, wrapped in
        :class:`thrunmap.pipeline.explore.TruthWatch`).

    Returns
    -------
    world : World
        The world simulated.
    summary : SimSummary
        What happened in the run.
    count : int
        Messages written.
    """
    w = world if isinstance(world, World) else load_world(world)
    with LogWriter(out, metadata=config.metadata(w), world_text=w.source) as writer:
        summary = run_simulation(w, config, writer.write, driver=driver, progress=progress)
    return w, summary, writer.count
