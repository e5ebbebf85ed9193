"""The integrated-map objective of the sonar network (thrunmap.sensing.map_objective)."""

from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
import pytest

from thrunmap.geometry import Pose
from thrunmap.io.records import OdomRecord, Record, ScanRecord
from thrunmap.mapping.occupancy import OccupancyGrid
from thrunmap.sensing.map_objective import (
    P_CLIP,
    UPDATE_MARGIN,
    join_tours,
    map_scores,
    tour_cells,
)
from thrunmap.sensing.network import SonarNetwork
from thrunmap.sensing.training import TrainConfig, train_network
from thrunmap.sim.raster import world_grid_spec
from thrunmap.sim.simulator import SimConfig, run_simulation
from thrunmap.sim.sonar import SonarModel
from thrunmap.sim.world import world_from_text

ROOMS = """format: thrunmap-world/1
robot: {start: {x: 2.0, y: 2.0}}
walls:
  - {points: [[0, 0], [9, 0], [9, 5], [0, 5]], closed: true, thickness: 0.1}
  - {points: [[4.5, 0], [4.5, 2.0]], thickness: 0.1}
  - {points: [[4.5, 3.0], [4.5, 5]], thickness: 0.1}
"""


def test_evidence_rule_is_the_occupancy_grids() -> None:
    defaults = {f.name: f.default for f in fields(OccupancyGrid)}
    assert defaults["p_clip"] == P_CLIP
    assert defaults["update_margin"] == UPDATE_MARGIN


def test_tour_cells_sum_what_the_occupancy_grid_integrates() -> None:
    """Summed evidence per drawn cell agrees with a grid built from the same scans and poses.

    The tour's cells get their inputs from their exact bearing and distance, the grid from
    local maps resampled onto it, so the two agree in sign wherever either is sure; a
    mirrored bearing or a wrong frame would break that.
    """
    world = world_from_text(ROOMS, origin="rooms.yaml")
    sonar = SonarModel(count=24)
    net = SonarNetwork.load(None)
    config = SimConfig(seed=2)
    cells = tour_cells(world, sonar, config, np.random.default_rng(0), cells=400, stride=1)
    assert len(cells.occupied) == 400 and cells.occupied.any() and (~cells.occupied).any()
    assert np.all(np.diff(cells.cell) >= 0)
    records: list[Record] = []
    run_simulation(world, config, records.append)
    truth = {r.t: r.pose for r in records if isinstance(r, OdomRecord) and r.source == "truth"}
    scans = [r for r in records if isinstance(r, ScanRecord) and r.t in truth]
    spec = world_grid_spec(world, 0.15)
    grid = OccupancyGrid(spec, gamma=1.0)
    for scan in scans:
        pose: Pose = truth[scan.t]
        grid.integrate(net.local_maps(scan.ranges[None, :])[0], pose, local_resolution=0.15)
    grid.flush()
    drawn = np.unique(cells.cell)
    rows, cols = spec.cells_from_points(cells.centres[drawn]).T
    p = np.clip(net.predict(cells.inputs).astype(np.float64), P_CLIP, 1 - P_CLIP)
    z = np.where(np.abs(p - 0.5) < UPDATE_MARGIN, 0.0, np.log(p / (1 - p)))
    summed = np.bincount(cells.cell, weights=z, minlength=len(cells.occupied))[drawn]
    grid_log_odds = grid.log_odds[rows, cols]
    sure = (np.abs(summed) > 5) & (np.abs(grid_log_odds) > 5)
    assert sure.sum() > 100
    assert np.mean(np.sign(summed[sure]) == np.sign(grid_log_odds[sure])) > 0.97


def test_join_tours_keeps_each_tours_cells_apart() -> None:
    world = world_from_text(ROOMS, origin="rooms.yaml")
    sonar = SonarModel(count=24)
    rng = np.random.default_rng(1)
    a = tour_cells(world, sonar, SimConfig(seed=1), rng, cells=50, stride=4)
    b = tour_cells(world, sonar, SimConfig(seed=3), rng, cells=60, stride=4)
    both = join_tours([a, b])
    assert len(both.occupied) == 110 and len(both.cell) == len(a.cell) + len(b.cell)
    assert both.cell[len(a.cell) :].min() >= 50
    net = SonarNetwork.load(None)
    # Scores over the join are the cell-weighted scores of the parts.
    sa, sb, sj = map_scores(net, a), map_scores(net, b), map_scores(net, both)
    assert sj["cells"] == sa["cells"] + sb["cells"]
    weighted = (sa["accuracy"] * sa["cells"] + sb["accuracy"] * sb["cells"]) / sj["cells"]
    assert sj["accuracy"] == pytest.approx(weighted)


def test_map_objective_makes_better_maps_than_scan_by_scan() -> None:
    """Fine-tuned on integrated maps, the network's validation maps have lower cross-entropy."""
    world = world_from_text(ROOMS, origin="rooms.yaml")
    config = TrainConfig(
        train_seeds=(0, 1, 2),
        validation_seeds=(3,),
        scans_per_world=40,
        validation_scans_per_world=20,
        cells_per_scan=400,
        hidden=(16, 8),
        epochs=10,
        batch_size=1024,
        learning_rate=0.01,
        test_worlds=(),
        tour_cells=800,
        tour_stride=2,
        map_epochs=8,
        map_batch_cells=64,
    )
    model, report = train_network(config, worlds=lambda seed: world)
    maps = report.scores["validation tours (integrated maps)"]
    assert maps["network"]["cross_entropy"] < maps["network, scan objective"]["cross_entropy"]
    assert maps["network"]["accuracy"] >= maps["network, scan objective"]["accuracy"]
    assert len(report.map_history) == 8
    assert model.metadata["objective"] == "map"
    assert math.isfinite(report.map_history[-1]["validation_map_loss"])


def test_unknown_objective_is_refused() -> None:
    from thrunmap.errors import ThrunmapError

    with pytest.raises(ThrunmapError, match="objective"):
        TrainConfig(objective="maps")
    for bad, message in (
        ({"tour_stride": 0}, "tour_stride"),
        ({"map_epochs": 0}, "map_epochs"),
        ({"map_learning_rate": math.nan}, "map_learning_rate"),
        ({"scan_weight": -1.0}, "scan_weight"),
    ):
        with pytest.raises(ThrunmapError, match=message):
            TrainConfig(**bad)
