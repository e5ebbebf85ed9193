from __future__ import annotations

import math
from itertools import pairwise

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from thrunmap.planning.grid import (
    MOVES,
    ValueIteration,
    descend_path,
    move_graph,
    shortest_costs,
)


def random_map(seed: int, shape: tuple[int, int] = (30, 40), fill: float = 0.25) -> np.ndarray:
    """Free space with random rectangular obstacles."""
    rng = np.random.default_rng(seed)
    free = np.ones(shape, dtype=bool)
    for _ in range(int(fill * shape[0] * shape[1] / 12)):
        r, c = rng.integers(0, shape[0]), rng.integers(0, shape[1])
        free[r : r + rng.integers(1, 4), c : c + rng.integers(1, 5)] = False
    return free


def goal_cells(free: np.ndarray, seed: int, n: int = 2) -> np.ndarray:
    rng = np.random.default_rng(seed + 100)
    cells = np.argwhere(free)
    goals = np.zeros_like(free)
    for k in rng.choice(len(cells), size=n, replace=False):
        goals[tuple(cells[k])] = True
    return goals


def test_no_corner_cutting_and_step_costs() -> None:
    free = np.ones((3, 3), dtype=bool)
    free[0, 1] = False  # blocks the diagonal (1,0) -> (0,... ) past it
    graph = move_graph(free).tocsr()  # type: ignore[attr-defined]

    def idx(r: int, c: int) -> int:
        return r * 3 + c

    assert graph[idx(1, 1), idx(1, 2)] == 1.0
    assert graph[idx(1, 1), idx(2, 2)] == pytest.approx(math.sqrt(2))
    assert graph[idx(1, 0), idx(0, 1)] == 0  # into an obstacle
    assert graph[idx(1, 1), idx(0, 0)] == 0  # cuts past (0, 1)
    assert graph[idx(1, 1), idx(0, 2)] == 0
    assert graph[idx(1, 1), idx(2, 0)] == pytest.approx(math.sqrt(2))


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10_000))
def test_value_iteration_agrees_with_dijkstra(seed: int) -> None:
    free = random_map(seed)
    goals = goal_cells(free, seed)
    exact = shortest_costs(free, goals)
    vi = ValueIteration(free, goals)
    vi.solve()
    finite = np.isfinite(exact)
    assert (np.isfinite(vi.values) == finite).all()
    np.testing.assert_allclose(vi.values[finite], exact[finite], rtol=0, atol=1e-9)


def test_weighted_costs_agree_with_dijkstra() -> None:
    free = random_map(5)
    goals = goal_cells(free, 5)
    weight = 1.0 + 3.0 * np.random.default_rng(1).random(free.shape)
    exact = shortest_costs(free, goals, weight)
    vi = ValueIteration(free, goals, weight=weight)
    vi.solve()
    finite = np.isfinite(exact)
    np.testing.assert_allclose(vi.values[finite], exact[finite], atol=1e-9)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_selective_reset_equals_a_recomputation_after_the_map_changes(seed: int) -> None:
    free = random_map(seed)
    goals = goal_cells(free, seed)
    vi = ValueIteration(free, goals)
    first = vi.solve()
    # A wall appears across part of the map, and an obstacle elsewhere disappears.
    changed = free.copy()
    changed[10:12, 5:30] = False
    changed[goals] = True
    blocked = np.argwhere(~free)
    changed[tuple(blocked[len(blocked) // 2])] = True
    stats = vi.update_map(changed)
    scratch = ValueIteration(changed, goals)
    scratch.solve()
    finite = np.isfinite(scratch.values)
    assert (np.isfinite(vi.values) == finite).all()
    np.testing.assert_allclose(vi.values[finite], scratch.values[finite], atol=1e-9)
    assert stats.resets > 0
    # The bounding box keeps the re-plan cheaper than planning from scratch.
    assert stats.backups < 3 * first.backups


def test_bounding_box_gives_the_same_values_with_fewer_backups() -> None:
    free = random_map(7, shape=(60, 60))
    goals = goal_cells(free, 7, n=1)
    boxed = ValueIteration(free, goals)
    boxed.solve()
    changed = free.copy()
    changed[5:7, 5:12] = False
    changed[goals] = True
    with_box = boxed.update_map(changed)
    plain = ValueIteration(free, goals, bounding_box=False)
    plain.solve()
    without = plain.update_map(changed)
    np.testing.assert_array_equal(boxed.values, plain.values)
    assert with_box.backups <= without.backups


def test_steepest_descent_has_no_local_minima() -> None:
    free = random_map(11)
    goals = goal_cells(free, 11, n=3)
    vi = ValueIteration(free, goals)
    vi.solve()
    for r, c in np.argwhere(np.isfinite(vi.values))[::7]:
        path = descend_path(vi.values, free, (int(r), int(c)))
        end = path[-1]
        assert goals[end], (r, c, end)
        # Each step is an allowed move, and the path costs exactly V(start).
        cost = 0.0
        for (r0, c0), (r1, c1) in pairwise(path):
            (step,) = [s for dr, dc, s in MOVES if (dr, dc) == (r1 - r0, c1 - c0)]
            cost += step
        assert cost == pytest.approx(vi.values[r, c], abs=1e-9)


def test_unreachable_cells_stay_infinite() -> None:
    free = np.ones((10, 10), dtype=bool)
    free[:, 5] = False
    goals = np.zeros_like(free)
    goals[0, 0] = True
    vi = ValueIteration(free, goals)
    vi.solve()
    assert np.isinf(vi.values[:, 6:]).all() and np.isfinite(vi.values[:, :5]).all()
    assert descend_path(vi.values, free, (3, 8)) == []
