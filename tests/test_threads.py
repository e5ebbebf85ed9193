"""BLAS at one thread: the network's local maps do not depend on the machine's cores."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from threadpoolctl import threadpool_info, threadpool_limits

from thrunmap.pipeline import GridOptions, build_grid
from thrunmap.sensing.network import SonarNetwork
from thrunmap.threads import one_blas_thread


def _threads() -> list[int]:
    return [int(i["num_threads"]) for i in threadpool_info() if i["user_api"] == "blas"]


def test_local_maps_are_the_same_whatever_blas_was_set_to() -> None:
    rng = np.random.default_rng(0)
    ranges = rng.uniform(0.3, 6.0, (64, 24)).astype(np.float32)
    net = SonarNetwork.load(count=24)
    with threadpool_limits(limits=1, user_api="blas"):
        one = net.local_maps(ranges)
        one_p = net.predict(rng.random((5000, 6)).astype(np.float32))
    rng = np.random.default_rng(0)
    ranges = rng.uniform(0.3, 6.0, (64, 24)).astype(np.float32)
    with threadpool_limits(limits=4, user_api="blas"):
        four = net.local_maps(ranges)
        four_p = net.predict(rng.random((5000, 6)).astype(np.float32))
    assert np.array_equal(one, four)
    assert np.array_equal(one_p, four_p)


def test_the_limit_nests_and_gives_the_setting_back() -> None:
    with threadpool_limits(limits=2, user_api="blas"):
        before = _threads()
        with one_blas_thread():
            assert set(_threads()) <= {1}
            with one_blas_thread():
                assert set(_threads()) <= {1}
            assert set(_threads()) <= {1}
        assert _threads() == before


def test_build_grid_writes_the_same_map_with_one_or_four_interpreting_threads(
    small_log: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    options = GridOptions(poses="truth", score=False, force=True)
    out = {}
    for workers in (1, 4):
        monkeypatch.setattr("thrunmap.threads.cores", lambda w=workers: w)
        build_grid(small_log, tmp_path / f"m{workers}", options)
        out[workers] = (tmp_path / f"m{workers}" / "map.npz").read_bytes()
    assert out[1] == out[4]


def test_without_threadpoolctl_the_network_interprets(monkeypatch: pytest.MonkeyPatch) -> None:
    import thrunmap.threads as threads

    ranges = np.full((3, 24), 2.0, dtype=np.float32)
    want = SonarNetwork.load(count=24).local_maps(ranges)
    monkeypatch.setattr(threads, "_controller", lambda: None)
    # BLAS keeps its own threads then: the same maps to float32 rounding, maybe not to the bit.
    got = SonarNetwork.load(count=24).local_maps(ranges)
    assert np.abs(got - want).max() < 1e-5


def test_ahead_gives_every_result_in_order_with_blas_held_at_one_thread() -> None:
    from thrunmap.threads import ahead

    seen_threads: list[list[int]] = []

    def work(k: int) -> int:
        seen_threads.append(_threads())
        return k * k

    with threadpool_limits(limits=2, user_api="blas"):
        before = _threads()
        assert list(ahead(work, range(23), name="test")) == [k * k for k in range(23)]
        assert list(ahead(work, [], name="test")) == []
        assert _threads() == before
    assert all(set(t) <= {1} for t in seen_threads) and len(seen_threads) == 23
