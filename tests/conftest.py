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


# Small worlds of the exploration tests: two rooms with two openings, and two rooms joined
# by a door near the start and by a far opening at the top.
ROOMS = """format: thrunmap-world/1
name: rooms
robot: {start: {x: 1.5, y: 1.5, heading_deg: 0}}
walls:
  - {points: [[0, 0], [10, 0], [10, 6], [0, 6]], closed: true, thickness: 0.15}
  - {points: [[5, 0], [5, 2]], thickness: 0.1}
  - {points: [[5, 4], [5, 6]], thickness: 0.1}
"""

DOOR = """format: thrunmap-world/1
name: tworooms
robot: {start: {x: 2.0, y: 1.5, heading_deg: 0}}
walls:
  - {points: [[0, 0], [10, 0], [10, 8], [0, 8]], closed: true, thickness: 0.15}
  - {points: [[5, 0], [5, 1.0]], thickness: 0.1}
  - {points: [[5, 2.2], [5, 6.5]], thickness: 0.1}
doors:
  - {from: [5, 1.0], to: [5, 2.2], thickness: 0.05, open: true}
"""
