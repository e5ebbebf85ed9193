from __future__ import annotations

from pathlib import Path

from click.testing import CliRunner

from cli.main import main
from thrunmap.pipeline.run import exploration_report, explore_driver
from thrunmap.simulator import SimConfig, run_simulation
from thrunmap.world import world_from_text

ROOMS = """format: thrunmap-world/1
name: rooms
robot: {start: {x: 1.5, y: 1.5, heading_deg: 0}}
walls:
  - {points: [[0, 0], [10, 0], [10, 6], [0, 6]], closed: true, thickness: 0.15}
  - {points: [[5, 0], [5, 2]], thickness: 0.1}
  - {points: [[5, 4], [5, 6]], thickness: 0.1}
"""


def test_exploration_covers_a_small_world_and_stops_by_itself() -> None:
    world = world_from_text(ROOMS, origin="rooms.yaml")
    config = SimConfig(seed=2, duration=600.0)
    driver = explore_driver(world, config)
    records: list[object] = []
    summary = run_simulation(world, config, records.append, driver=driver)
    report = exploration_report(world, driver)
    assert report["finished"] is True
    assert summary.duration < 600.0  # it ended because nothing was left, not by the limit
    assert report["coverage"] > 0.97
    assert report["value_updates"] >= report["goals"] > 3


def test_simulate_explore_writes_a_log_every_stage_reads(tmp_path: Path) -> None:
    world = tmp_path / "rooms.yaml"
    world.write_text(ROOMS)
    log = tmp_path / "explore.mcap"
    result = CliRunner().invoke(
        main, ["simulate", "--world", str(world), "--explore", "--out", str(log), "--json"]
    )
    assert result.exit_code == 0, result.output
    grid = CliRunner().invoke(
        main, ["build-grid", str(log), "--poses", "truth", "--out", str(tmp_path / "m"), "--json"]
    )
    assert grid.exit_code == 0, grid.output
    bad = CliRunner().invoke(
        main,
        [
            "simulate",
            "--world",
            str(world),
            "--explore",
            "--no-sonar",
            "--laser",
            "180",
            "--out",
            str(tmp_path / "x.mcap"),
        ],
    )
    assert bad.exit_code == 1 and "sonar" in bad.output
