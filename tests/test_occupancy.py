from __future__ import annotations

import math
from pathlib import Path
from typing import cast

import numpy as np
import pytest

from thrunmap.geometry import GridSpec, Pose
from thrunmap.io.maps import MapError, read_map, read_map_server, trinary, write_map
from thrunmap.mapping.occupancy import OccupancyGrid
from thrunmap.sensing.local_grid import LocalGrid

LOCAL = LocalGrid(0.1, 2.0)
SPEC = GridSpec(0.1, -5.05, -5.05, 101, 101)  # cell centres on multiples of 0.1 m


def local_map(points: dict[tuple[float, float], float]) -> np.ndarray:
    """A local map of 0.5 with the given robot-frame points set."""
    m = np.full((LOCAL.size, LOCAL.size), 0.5, dtype=np.float32)
    for (x, y), p in points.items():
        m[LOCAL.half + round(y / 0.1), LOCAL.half + round(x / 0.1)] = p
    return m


def value_at(grid: OccupancyGrid, x: float, y: float) -> float:
    r, c = grid.spec.cell_from_point(x, y)
    return float(grid.log_odds[r, c])


def test_scan_lands_at_its_pose() -> None:
    grid = OccupancyGrid(SPEC, gamma=1.0)
    grid.integrate(local_map({(1.0, 0.0): 0.9}), Pose(1.0, 2.0, math.pi / 2), local_resolution=0.1)
    assert value_at(grid, 1.0, 3.0) == pytest.approx(math.log(9.0), rel=1e-6)
    assert grid.explored.sum() == 1


def test_integration_is_order_independent_without_decay() -> None:
    rng = np.random.default_rng(0)
    maps = [rng.uniform(0.05, 0.95, (LOCAL.size, LOCAL.size)).astype(np.float32) for _ in range(6)]
    poses = [
        Pose(*cast("tuple[float, float]", rng.uniform(-1, 1, 2)), rng.uniform(-3, 3))
        for _ in range(6)
    ]
    a, b = OccupancyGrid(SPEC, gamma=1.0), OccupancyGrid(SPEC, gamma=1.0)
    for m, p in zip(maps, poses, strict=True):
        a.integrate(m, p, local_resolution=0.1)
    for m, p in reversed(list(zip(maps, poses, strict=True))):
        b.integrate(m, p, local_resolution=0.1)
    np.testing.assert_allclose(a.log_odds, b.log_odds, atol=1e-9)
    np.testing.assert_array_equal(a.explored, b.explored)


def test_old_evidence_fades_at_gamma_to_the_n() -> None:
    gamma = 0.99
    grid = OccupancyGrid(SPEC, gamma=gamma)
    grid.integrate(local_map({(0.0, 0.0): 0.75}), Pose(0, 0, 0), local_resolution=0.1)
    empty = local_map({})
    for _ in range(50):
        grid.integrate(empty, Pose(0, 0, 0), local_resolution=0.1)
    assert value_at(grid, 0.0, 0.0) == pytest.approx(math.log(3.0) * gamma**50, rel=1e-9)


def test_renormalising_the_scale_changes_nothing() -> None:
    gamma = 0.5  # the scale underflows the renormalisation threshold every ten scans
    grid = OccupancyGrid(SPEC, gamma=gamma)
    expected = 0.0
    for i in range(40):
        p = 0.75 if i % 3 else 0.25  # exact in float32
        grid.integrate(local_map({(0.0, 0.0): p}), Pose(0, 0, 0), local_resolution=0.1)
        expected = gamma * expected + math.log(p / (1 - p))
    assert value_at(grid, 0.0, 0.0) == pytest.approx(expected, rel=1e-9)
    assert grid.scale >= OccupancyGrid._RENORMALISE


def test_a_wall_seen_many_times_converges_to_occupied() -> None:
    grid = OccupancyGrid(SPEC)
    for _ in range(30):
        grid.integrate(
            local_map({(1.0, 0.0): 0.7, (0.5, 0.0): 0.3}), Pose(0, 0, 0), local_resolution=0.1
        )
    r, c = grid.spec.cell_from_point(1.0, 0.0)
    assert grid.probabilities[r, c] > 0.999
    r, c = grid.spec.cell_from_point(0.5, 0.0)
    assert grid.probabilities[r, c] < 0.001
    assert grid.probabilities.min() > 0.0 and grid.probabilities.max() < 1.0


def test_weak_evidence_is_not_an_update() -> None:
    grid = OccupancyGrid(SPEC, update_margin=0.15)
    grid.integrate(local_map({(1.0, 0.0): 0.6}), Pose(0, 0, 0), local_resolution=0.1)
    assert not grid.explored.any() and not grid.log_odds.any()


def test_bad_gamma() -> None:
    with pytest.raises(MapError, match=r"gamma must be in \(0, 1\]"):
        OccupancyGrid(SPEC, gamma=1.5)


def test_map_server_round_trip_and_npz(tmp_path: Path) -> None:
    rng = np.random.default_rng(2)
    grid = OccupancyGrid(GridSpec(0.05, 1.25, -2.5, 30, 40), gamma=1.0)
    grid.set_log_odds(rng.normal(0, 3, grid.spec.shape), rng.random(grid.spec.shape) > 0.3)
    write_map(tmp_path, grid, {"poses": "truth"})
    spec, loaded = read_map_server(tmp_path / "map.yaml")
    assert spec == grid.spec
    np.testing.assert_array_equal(loaded, trinary(grid.probabilities, grid.explored))
    assert (tmp_path / "map.pgm").read_bytes()[:2] == b"P5"
    data = read_map(tmp_path)
    assert data.spec == grid.spec and data.metadata == {"poses": "truth"}
    np.testing.assert_allclose(data.probabilities, grid.probabilities, rtol=1e-6)
    np.testing.assert_array_equal(data.explored, grid.explored)
    with pytest.raises(MapError, match=r"has no map\.npz"):
        read_map(tmp_path / "nothing")


# -- the "walls" integration: free evidence held back and stopped at known walls -----------


def _wall_grid(**kwargs: float) -> OccupancyGrid:
    """A grid whose column at x = 1.0 m is strongly occupied (log-odds 5), for y in [-2, 2]."""
    grid = OccupancyGrid(SPEC, gamma=1.0, free_stop=0.7, **kwargs)  # type: ignore[arg-type]
    log_odds = np.zeros(SPEC.shape)
    r0, _ = SPEC.cell_from_point(0.0, -2.0)
    r1, c = SPEC.cell_from_point(1.0, 2.0)
    log_odds[r0 : r1 + 1, c] = 5.0
    grid.set_log_odds(log_odds, log_odds > 0)
    return grid


def _all_free() -> np.ndarray:
    return np.full((LOCAL.size, LOCAL.size), 0.2, dtype=np.float32)


def test_free_evidence_stops_at_a_strongly_occupied_cell() -> None:
    grid = _wall_grid()
    grid.integrate(_all_free(), Pose(0.0, 0.0, 0.0), local_resolution=0.1)
    free = math.log(0.2 / 0.8)
    assert value_at(grid, 0.5, 0.0) == pytest.approx(free)  # before the wall
    assert value_at(grid, -1.5, 0.3) == pytest.approx(free)  # no wall on that side
    assert value_at(grid, 1.5, 0.0) == 0.0  # behind it: hidden
    assert value_at(grid, 1.5, 1.0) == 0.0
    assert not grid.explored[grid.spec.cell_from_point(1.5, 0.0)]
    # The wall's near face takes the evidence, so a wall that is gone is worn away.
    assert value_at(grid, 1.0, 0.0) == pytest.approx(5.0 + free)
    # The paper's integration clears behind the wall too.
    paper = _wall_grid()
    paper.free_stop = None
    paper.integrate(_all_free(), Pose(0.0, 0.0, 0.0), local_resolution=0.1)
    assert value_at(paper, 1.5, 0.0) == pytest.approx(free)


def test_occupied_evidence_passes_walls_and_a_gone_wall_is_worn_away() -> None:
    grid = _wall_grid()
    grid.integrate(local_map({(1.5, 0.0): 0.9}), Pose(0.0, 0.0, 0.0), local_resolution=0.1)
    assert value_at(grid, 1.5, 0.0) == pytest.approx(math.log(9.0))
    # Free readings through a wall that has gone: the near face falls, then what lies behind.
    for _ in range(12):
        grid.integrate(_all_free(), Pose(0.0, 0.0, 0.0), local_resolution=0.1)
    assert value_at(grid, 1.0, 0.0) < 0.0
    assert value_at(grid, 1.5, 0.0) < 0.0


def test_held_back_free_evidence_lands_after_the_lag_with_its_decay() -> None:
    gamma = 0.99
    lagged = OccupancyGrid(SPEC, gamma=gamma, free_stop=0.7, free_lag=5)
    paper = OccupancyGrid(SPEC, gamma=gamma)
    rng = np.random.default_rng(3)
    maps = [rng.uniform(0.05, 0.6, (LOCAL.size, LOCAL.size)).astype(np.float32) for _ in range(9)]
    for i, m in enumerate(maps):
        pose = Pose(0.1 * i, 0.0, 0.2 * i)
        lagged.integrate(m, pose, local_resolution=0.1)
        paper.integrate(m, pose, local_resolution=0.1)
    # Occupied evidence is in at once; free evidence of the last five scans is still held.
    assert (lagged.log_odds > paper.log_odds + 1e-9).any()
    lagged.flush()
    # No cell reaches P = 0.7 here, so nothing is hidden: after the flush both maps agree.
    np.testing.assert_allclose(lagged.log_odds, paper.log_odds, atol=1e-9)
    np.testing.assert_array_equal(lagged.explored, paper.explored)


def test_a_wall_seen_within_the_lag_hides_the_free_evidence_that_came_before() -> None:
    # A specular reading clears the cells behind a wall before the wall is known; the wall is
    # then seen head-on, within the lag: the free evidence behind it never lands.
    grid = OccupancyGrid(SPEC, gamma=1.0, free_stop=0.7, free_lag=3)
    grid.integrate(_all_free(), Pose(0.0, 0.0, 0.0), local_resolution=0.1)
    wall = {(1.0, y / 10): 0.95 for y in range(-15, 16)}
    grid.integrate(local_map(wall), Pose(0.0, 0.0, 0.0), local_resolution=0.1)
    grid.flush()
    assert value_at(grid, 1.5, 0.0) == 0.0
    assert value_at(grid, 0.5, 0.0) == pytest.approx(math.log(0.2 / 0.8))


def test_free_evidence_next_to_the_robot_is_not_held_back() -> None:
    grid = OccupancyGrid(SPEC, gamma=1.0, free_stop=0.7, free_lag=5, free_near=0.5)
    grid.integrate(_all_free(), Pose(0.0, 0.0, 0.0), local_resolution=0.1)
    free = math.log(0.2 / 0.8)
    assert value_at(grid, 0.3, 0.0) == pytest.approx(free)  # within 0.5 m: at once
    assert value_at(grid, 1.5, 0.0) == 0.0  # farther: held back
    grid.flush()
    assert value_at(grid, 1.5, 0.0) == pytest.approx(free)
    assert value_at(grid, 0.3, 0.0) == pytest.approx(free)  # not counted twice
    # Next to the robot, a wall the map holds still stops it.
    walled = _wall_grid(free_lag=5, free_near=2.0)
    walled.integrate(_all_free(), Pose(0.0, 0.0, 0.0), local_resolution=0.1)
    assert value_at(walled, 1.5, 0.0) == 0.0
    walled.flush()
    assert value_at(walled, 1.5, 0.0) == 0.0


def test_pending_marks_the_free_evidence_still_held_back() -> None:
    grid = OccupancyGrid(SPEC, gamma=1.0, free_stop=0.7, free_lag=5, free_near=0.5)
    assert not grid.pending.any()
    grid.integrate(_all_free(), Pose(0.0, 0.0, 0.0), local_resolution=0.1)
    held = grid.pending
    # Held back beyond 0.5 m: pending and not yet explored; within it: explored at once.
    r, c = grid.spec.cell_from_point(1.5, 0.0)
    assert held[r, c] and not grid.explored[r, c]
    r, c = grid.spec.cell_from_point(0.3, 0.0)
    assert not held[r, c] and grid.explored[r, c]
    grid.flush()
    # Once in, nothing is pending and what was is explored.
    assert not grid.pending.any()
    assert grid.explored[held].all()
    # Without a lag nothing is ever pending.
    paper = OccupancyGrid(SPEC, gamma=1.0)
    paper.integrate(_all_free(), Pose(0.0, 0.0, 0.0), local_resolution=0.1)
    assert not paper.pending.any()
