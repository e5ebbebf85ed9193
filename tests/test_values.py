"""The exact value function (planning/values.py) against the paper's value iteration."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.test_planning import goal_cells, random_map
from thrunmap.planning.grid import ValueIteration
from thrunmap.planning.values import ExactValues, exact_values, kernel_available

needs_kernel = pytest.mark.skipif(not kernel_available(), reason="numba is not installed")


def _weight(free: np.ndarray, seed: int) -> np.ndarray:
    return 1.0 + 12.0 * np.random.default_rng(seed).random(free.shape)


@needs_kernel
@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.05, 0.5))
def test_the_kernel_gives_value_iterations_fixed_point_and_scipys_floats(
    seed: int, fill: float
) -> None:
    free = random_map(seed, fill=fill)
    goals = goal_cells(free, seed, n=1 + seed % 4)
    weight = _weight(free, seed)
    kernel, settled = exact_values(free, goals, weight, engine="kernel")
    scipy, _ = exact_values(free, goals, weight, engine="scipy")
    # The same sums in the same order: the same floats.
    assert np.array_equal(kernel, scipy)
    vi = ValueIteration(free, goals, weight=weight)
    vi.solve()
    finite = np.isfinite(vi.values)
    assert np.array_equal(np.isfinite(kernel), finite)
    assert settled == int(finite.sum())
    np.testing.assert_allclose(kernel[finite], vi.values[finite], rtol=0, atol=1e-9)


@needs_kernel
def test_diagonals_cut_past_the_clear_cells_only() -> None:
    free = random_map(7, fill=0.4)
    clear = free.copy()
    # Passable only in the left half; diagonals may still cut past the free cells right of it.
    passable = free.copy()
    passable[:, free.shape[1] // 2 :] = False
    goals = goal_cells(passable, 7)
    vi = ValueIteration(passable, goals, clear=clear)
    vi.solve()
    values, _ = exact_values(passable, goals, clear=clear, engine="kernel")
    finite = np.isfinite(vi.values)
    assert np.array_equal(np.isfinite(values), finite)
    np.testing.assert_allclose(values[finite], vi.values[finite], rtol=0, atol=1e-9)
    # Without clear, the cells of the right half do not count: some values rise.
    narrower, _ = exact_values(passable, goals, engine="kernel")
    assert (narrower[finite] >= values[finite] - 1e-12).all()


def test_no_corner_cutting_past_a_blocked_cell() -> None:
    free = np.ones((2, 2), dtype=bool)
    free[0, 1] = False
    goals = np.zeros_like(free)
    goals[0, 0] = True
    for engine in ("auto", "scipy"):
        values, _ = exact_values(free, goals, engine=engine)
        # (1, 1) -> (0, 0) would cut past (0, 1): the way is round by (1, 0).
        assert values[1, 1] == pytest.approx(2.0)
        assert values[1, 0] == 1.0 and values[0, 1] == np.inf


def test_no_goal_gives_infinity_everywhere() -> None:
    free = random_map(3)
    for engine in ("auto", "scipy"):
        values, settled = exact_values(free, np.zeros_like(free), engine=engine)
        assert settled == 0 and np.isinf(values).all()


def test_update_map_equals_a_fresh_search() -> None:
    free = random_map(11)
    goals = goal_cells(free, 11)
    kept = ExactValues(free, goals, weight=_weight(free, 1))
    kept.solve()
    changed = free.copy()
    changed[10:14, 5:30] = False
    weight = _weight(free, 2)
    stats = kept.update_map(changed, weight=weight)
    fresh, settled = exact_values(changed, goals & changed, weight)
    assert np.array_equal(kept.values, fresh)
    assert stats.backups == settled and stats.sweeps == 1


def test_unknown_engine_is_refused() -> None:
    free = random_map(1)
    with pytest.raises(ValueError, match="unknown value-function engine"):
        exact_values(free, free, engine="fast")
