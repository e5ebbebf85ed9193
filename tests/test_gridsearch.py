"""The exact grid-shortest search: the compiled kernel against scipy's Dijkstra."""

from __future__ import annotations

import math

import numpy as np
import pytest

import thrunmap.planning.gridsearch as gridsearch
from thrunmap.errors import ThrunmapError
from thrunmap.planning.grid import move_graph, restrict_graph
from thrunmap.planning.gridsearch import GridSearch

needs_kernel = pytest.mark.skipif(
    not gridsearch.kernel_available(), reason="the kernel needs numba"
)


def _random_map(rng: np.random.Generator) -> np.ndarray:
    h, w = (int(x) for x in rng.integers(4, 45, 2))
    return rng.random((h, w)) > rng.uniform(0.05, 0.55)


def _scipy_raw(graph: object, sources: np.ndarray) -> np.ndarray:
    from scipy.sparse.csgraph import dijkstra

    return np.atleast_2d(dijkstra(graph, directed=True, indices=sources))


@needs_kernel
@pytest.mark.parametrize("seed", range(6))
def test_kernel_gives_scipys_lengths_on_random_maps(seed: int) -> None:
    """Every length from both engines is the same float, and scipy's own sum within 1e-9."""
    rng = np.random.default_rng(seed)
    for _ in range(8):
        free = _random_map(rng)
        cells = np.flatnonzero(free.ravel())
        if len(cells) < 2:
            continue
        sources = rng.choice(cells, min(12, len(cells)), replace=False)
        targets = np.arange(free.size)
        kernel = GridSearch(free, "kernel").lengths(sources, targets)
        reference = GridSearch(free, "scipy").lengths(sources, targets)
        assert np.array_equal(kernel, reference)
        raw = _scipy_raw(move_graph(free).tocsr(), sources)  # type: ignore[attr-defined]
        assert np.array_equal(np.isinf(raw), np.isinf(kernel))
        finite = np.isfinite(raw)
        assert np.abs(raw[finite] - kernel[finite]).max(initial=0.0) < 1e-9


@needs_kernel
@pytest.mark.parametrize("seed", range(3))
def test_searches_within_a_region_keep_to_it(seed: int) -> None:
    """``within``: the move graph restricted to the region's cells, cropped to its box."""
    rng = np.random.default_rng(100 + seed)
    for _ in range(8):
        free = _random_map(rng)
        within = free & (rng.random(free.shape) > 0.15)
        within[:, : free.shape[1] // 3] = False
        cells = np.flatnonzero(within.ravel())
        if len(cells) < 2:
            continue
        sources = rng.choice(cells, min(8, len(cells)), replace=False)
        targets = np.arange(free.size)
        kernel = GridSearch(free, "kernel", within).lengths(sources, targets)
        reference = GridSearch(free, "scipy", within).lengths(sources, targets)
        assert np.array_equal(kernel, reference)
        graph = restrict_graph(move_graph(free), within.ravel())
        raw = _scipy_raw(graph, sources)
        assert np.array_equal(np.isinf(raw), np.isinf(kernel))
        finite = np.isfinite(raw)
        assert np.abs(raw[finite] - kernel[finite]).max(initial=0.0) < 1e-9
        assert np.isinf(kernel[:, ~within.ravel()]).all()


@pytest.mark.parametrize("engine", ["kernel", "scipy"])
def test_lengths_are_canonical_and_do_not_cut_corners(engine: str) -> None:
    if engine == "kernel" and not gridsearch.kernel_available():
        pytest.skip("the kernel needs numba")
    free = np.ones((5, 7), dtype=bool)
    free[1, 1] = False
    search = GridSearch(free, engine)
    corner = search.lengths(np.array([0]), np.arange(free.size))[0].reshape(free.shape)
    assert corner[0, 6] == 6.0
    # (0, 0) to (2, 2): no diagonal may cut past (1, 1), so four straight moves.
    assert corner[2, 2] == 4.0
    # Two straight moves, then four diagonals: the canonical float m + n sqrt 2.
    assert corner[4, 6] == float(2) + float(4) * math.sqrt(2.0)
    # (0, 1) to (1, 0) would cut past (1, 1): two straight moves round (0, 0).
    assert search.lengths(np.array([1]), np.array([7]))[0, 0] == 2.0
    assert np.isinf(corner[1, 1])


def test_without_numba_auto_falls_back_and_kernel_is_refused(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(gridsearch, "_compiled", lambda: None)
    free = np.ones((3, 3), dtype=bool)
    assert GridSearch(free, "auto").engine == "scipy"
    with pytest.raises(ThrunmapError, match="needs numba"):
        GridSearch(free, "kernel")
    with pytest.raises(ValueError, match="unknown grid-search engine"):
        GridSearch(free, "fast")
