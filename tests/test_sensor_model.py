from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from thrunmap.errors import ModelError
from thrunmap.evaluation.metrics import auc, cross_entropy
from thrunmap.mapping.occupancy import OccupancyGrid
from thrunmap.sensing.classic import ClassicSonarModel
from thrunmap.sensing.laser import LaserBeamModel
from thrunmap.sensing.local_grid import LocalGrid
from thrunmap.sensing.network import SonarNetwork, default_model_path, sonar_features
from thrunmap.sensing.training import TrainConfig, train_network
from thrunmap.sim.world import world_from_text

SPACING = 2 * math.pi / 24


def cell_value(maps: np.ndarray, grid: LocalGrid, x: float, y: float) -> float:
    """The value of the local cell containing the robot-frame point (x, y)."""
    col = grid.half + round(x / grid.resolution)
    row = grid.half + round(y / grid.resolution)
    return float(maps[0, row, col])


def test_local_grid_is_robot_centred() -> None:
    g = LocalGrid(0.15, 6.5)
    assert g.size % 2 == 1 and g.half * 0.15 >= 6.5
    assert g.in_range[g.half, g.half] and not g.in_range[0, 0]
    assert g.distance.max() <= 6.5
    assert np.all((g.bearing >= 0) & (g.bearing < 2 * math.pi))


def test_features_are_the_four_sensors_nearest_in_direction() -> None:
    ranges = np.arange(24, dtype=np.float32)[None, :] * 0.25 + 0.5
    bearing = np.array([5.25 * SPACING, 23.5 * SPACING])
    x, j = sonar_features(bearing, np.array([1.3, 2.6]), ranges, count=24, max_range=6.5)
    assert list(j) == [5, 23]
    assert x[0, :, 0] == pytest.approx([0.25, 0.5])
    assert x[0, :, 1] == pytest.approx([1.3 / 6.5, 2.6 / 6.5])
    np.testing.assert_allclose(x[0, 0, 2:] * 6.5, ranges[0, [4, 5, 6, 7]], rtol=1e-6)
    np.testing.assert_allclose(x[0, 1, 2:] * 6.5, ranges[0, [22, 23, 0, 1]], rtol=1e-6)


@pytest.mark.parametrize("count", [24, 16])
def test_shipped_networks_give_probabilities_and_half_where_nothing_is_known(count: int) -> None:
    net = SonarNetwork.load(count=count)
    rng = np.random.default_rng(0)
    maps = net.local_maps(rng.uniform(0.3, 6.5, (20, count)).astype(np.float32))
    assert maps.shape == (20, net.grid.size, net.grid.size)
    assert np.all((maps >= 0) & (maps <= 1))
    assert np.all(maps[:, ~net.grid.in_range] == 0.5)
    ranges = np.full((1, count), 6.5, dtype=np.float32)
    ranges[0, 3] = np.nan
    maps = net.local_maps(ranges)
    spacing = 2 * math.pi / count
    bearing = 3.5 * spacing  # between sensors 3 and 4: its four readings include the NaN
    assert cell_value(maps, net.grid, 2 * math.cos(bearing), 2 * math.sin(bearing)) == 0.5


def test_shipped_network_reads_a_wall_and_is_unsure_behind_it() -> None:
    net = SonarNetwork.load(count=24)
    ranges = np.full((1, 24), 6.5, dtype=np.float32)
    ranges[0, [22, 23, 0, 1, 2]] = 2.0  # a wall 2 m ahead, seen by five sensors
    maps = net.local_maps(ranges)
    # Evidence as the occupancy grid takes it: free or occupied beyond the update margin, and
    # nothing (within the margin of 0.5) behind the wall.
    margin = OccupancyGrid.update_margin
    for x in (0.5, 1.0, 1.5):  # in front of the wall: free
        assert cell_value(maps, net.grid, x, 0.0) < 0.5 - margin
    assert cell_value(maps, net.grid, 2.0, 0.0) > 0.5 + margin  # at the echo: occupied
    assert abs(cell_value(maps, net.grid, 4.5, 0.0) - 0.5) < margin  # hidden behind it


def test_shipped_network_is_unsure_where_readings_disagree() -> None:
    net = SonarNetwork.load(count=24)
    ranges = np.full((1, 24), 1.0, dtype=np.float32)
    ranges[0, 0] = 6.5  # an isolated long reading among short neighbours
    maps = net.local_maps(ranges)
    agree = np.full((1, 24), 6.5, dtype=np.float32)
    free = net.local_maps(agree)
    p_disagree = cell_value(maps, net.grid, 3.0, 0.0)
    assert abs(p_disagree - 0.5) < 0.2
    assert p_disagree > cell_value(free, net.grid, 3.0, 0.0)


def test_model_file_round_trip(tmp_path: Path) -> None:
    net = SonarNetwork.load(count=24)
    net.save(tmp_path / "m.npz")
    back = SonarNetwork.load(tmp_path / "m.npz")
    ranges = np.random.default_rng(1).uniform(0.3, 6.5, (3, 24)).astype(np.float32)
    np.testing.assert_array_equal(net.local_maps(ranges), back.local_maps(ranges))
    assert back.metadata["count"] == 24 and "train_worlds" in back.metadata
    assert not (tmp_path / "m.npz.part").exists()


def test_bad_model_files(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match="does not exist"):
        SonarNetwork.load(tmp_path / "none.npz")
    (tmp_path / "junk.npz").write_bytes(b"\x00junk" * 10)
    with pytest.raises(ModelError, match="not a readable thrunmap model"):
        SonarNetwork.load(tmp_path / "junk.npz")
    with pytest.raises(ModelError, match="is for a 16-sonar ring but the scans have 24 beams"):
        SonarNetwork.load(default_model_path(16), count=24)
    net = SonarNetwork.load(count=24)
    arrays: dict[str, Any] = {"metadata": np.frombuffer(b'{"format": "other/9"}', dtype=np.uint8)}
    np.savez(tmp_path / "other.npz", **arrays)
    with pytest.raises(ModelError, match="format 'other/9'"):
        SonarNetwork.load(tmp_path / "other.npz")
    with pytest.raises(ModelError, match="expects scans of 24 beams"):
        net.local_maps(np.ones((1, 16), np.float32))


def test_classic_model_free_before_the_reading_occupied_at_it() -> None:
    model = ClassicSonarModel()
    ranges = np.full((1, 24), 6.5, dtype=np.float32)
    ranges[0, 0] = 3.0
    maps = model.local_maps(ranges)
    g = model.grid
    assert cell_value(maps, g, 1.5, 0.0) < 0.5
    assert cell_value(maps, g, 3.0, 0.0) > 0.5
    assert cell_value(maps, g, 3.0 + 0.8 * model.radius, 0.0) > 0.5  # grown to C-space
    assert cell_value(maps, g, 5.0, 0.0) == 0.5  # beyond the echo: unknown
    assert cell_value(maps, g, -2.0, 0.0) == 0.5  # no echo behind: says nothing


def test_laser_beam_model() -> None:
    beams = 180
    model = LaserBeamModel(-math.pi / 2 + math.pi / 360, math.pi / 180, beams, max_range=30.0)
    ranges = np.full((1, beams), 4.0, dtype=np.float32)
    maps = model.local_maps(ranges)
    g = model.grid
    assert cell_value(maps, g, 2.0, 0.0) == pytest.approx(model.p_free)
    assert cell_value(maps, g, 4.0, 0.0) == pytest.approx(model.p_occ)
    assert cell_value(maps, g, 3.6, 0.0) == pytest.approx(model.p_free)  # 0.4 m before the hit
    assert cell_value(maps, g, 6.0, 0.0) == 0.5
    assert cell_value(maps, g, -2.0, 0.0) == 0.5  # behind the laser: no beam


WALL_WORLD = """format: thrunmap-world/1
robot: {start: {x: 3.0, y: 3.0}}
walls:
  - {points: [[0, 0], [6, 0], [6, 6], [0, 6]], closed: true, thickness: 0.1}
"""


def tiny_config(seed: int = 0, objective: str = "scan") -> TrainConfig:
    return TrainConfig(
        train_seeds=(0, 1),
        validation_seeds=(2,),
        scans_per_world=40,
        validation_scans_per_world=30,
        cells_per_scan=400,
        hidden=(16, 8),
        epochs=12,
        batch_size=1024,
        learning_rate=0.01,
        seed=seed,
        test_worlds=(),
        objective=objective,
        tour_cells=200,
        map_epochs=2,
        map_batch_cells=64,
    )


def test_network_learns_a_room_with_walls_at_known_distances() -> None:
    world = world_from_text(WALL_WORLD, origin="room.yaml")
    _, report = train_network(tiny_config(), worlds=lambda seed: world)
    scores = report.scores["validation (held-out office worlds)"]
    net, classic = scores["network"], scores["classic"]
    assert net["cross_entropy"] < 0.4
    assert net["cross_entropy"] < classic["cross_entropy"]
    assert net["auc"] > 0.85
    assert report.best_epoch >= 1 and len(report.history) == report.epochs_run


@pytest.mark.slow
def test_training_is_deterministic_from_its_seed() -> None:
    world = world_from_text(WALL_WORLD, origin="room.yaml")
    a, _ = train_network(tiny_config(3, "map"), worlds=lambda seed: world)
    b, _ = train_network(tiny_config(3, "map"), worlds=lambda seed: world)
    c, _ = train_network(tiny_config(4, "map"), worlds=lambda seed: world)
    for wa, wb in zip(a.weights, b.weights, strict=True):
        np.testing.assert_array_equal(wa, wb)
    assert not np.array_equal(a.weights[0], c.weights[0])


def test_metrics() -> None:
    y = np.array([0, 0, 1, 1])
    assert auc(np.array([0.1, 0.2, 0.8, 0.9]), y) == 1.0
    assert auc(np.array([0.9, 0.8, 0.2, 0.1]), y) == 0.0
    assert auc(np.array([0.5, 0.5, 0.5, 0.5]), y) == 0.5
    assert cross_entropy(np.full(4, 0.5), y) == pytest.approx(math.log(2))


def test_laser_beam_model_grows_hits_to_cspace() -> None:
    beams = 360
    inc = math.pi / beams
    model = LaserBeamModel(-math.pi / 2 + inc / 2, inc, beams, max_range=30.0)
    angles = model.angle_min + np.arange(beams) * inc
    # A wall along y = 0.3 m on the left: beams to the left hit it, the others see nothing.
    with np.errstate(divide="ignore"):
        ranges = np.where(angles > 0.01, 0.3 / np.sin(angles), 30.0)
    maps = model.local_maps(np.minimum(ranges, 30.0).astype(np.float32)[None, :])
    g = model.grid
    assert cell_value(maps, g, 2.0, 0.15) == pytest.approx(model.p_occ)  # within the radius
    assert cell_value(maps, g, 2.0, -0.9) == 0.5  # no return to the right: unknown


def test_laser_free_space_is_where_the_robot_fits() -> None:
    """A cell is free only when the robot's disc around it lies in the beams' free space: a
    grazing beam that passes along a wall within the robot radius does not free the cells it
    passes (they are C-space obstacle); cells a radius from every hit are free."""
    beams = 360
    inc = 2 * math.pi / beams
    model = LaserBeamModel(-math.pi, inc, beams, max_range=30.0, resolution=0.05)
    angles = model.angle_min + np.arange(beams) * inc
    # A corridor: walls along y = +1 and y = -1, closed 8 m ahead and behind.
    with np.errstate(divide="ignore"):
        side = 1.0 / np.abs(np.sin(angles))
        end = 8.0 / np.abs(np.cos(angles))
    maps = model.local_maps(np.minimum(side, end).astype(np.float32)[None, :])
    g = model.grid
    r = model.radius
    # 3 m ahead and 0.1 m inside the C-space margin of the left wall: its own beam passes on
    # to the wall farther ahead, but the disc around it reaches the wall.
    assert cell_value(maps, g, 3.0, 1.0 - r + 0.1) != pytest.approx(model.p_free)
    # Well inside the corridor: free.
    assert cell_value(maps, g, 3.0, 0.0) == pytest.approx(model.p_free)
    assert cell_value(maps, g, 3.0, 1.0 - r - 0.1) == pytest.approx(model.p_free)
