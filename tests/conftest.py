from __future__ import annotations

from pathlib import Path

import pytest

from thrunmap.io.logs import LogWriter
from thrunmap.sim.simulator import SimConfig, run_simulation
from thrunmap.sim.sonar import LaserModel
from thrunmap.sim.world import World
from thrunmap.sim.worlds import load_world

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="session")
def two_rooms() -> World:
    return load_world(DATA / "two_rooms.yaml")


@pytest.fixture(scope="session")
def small_log(tmp_path_factory: pytest.TempPathFactory, two_rooms: World) -> Path:
    """A 30 s log in the two-room world with sonar, laser, odometry, truth and people."""
    path = tmp_path_factory.mktemp("logs") / "small.mcap"
    config = SimConfig(seed=3, duration=30.0, laser=LaserModel(beams=90, fov_deg=180.0))
    with LogWriter(path, metadata=config.metadata(two_rooms), world_text=two_rooms.source) as w:
        run_simulation(two_rooms, config, w.write)
    return path
