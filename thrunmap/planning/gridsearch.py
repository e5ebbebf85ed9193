"""Exact grid-shortest lengths from many starts, for the loss experiment.

The cost model is the free-space one of :func:`~thrunmap.planning.grid.move_graph`: 8-connected
moves of length 1 and sqrt 2 cells between free cells, no corner cutting. Every path length
is then ``m + n sqrt 2`` for whole ``m`` (straight moves) and ``n`` (diagonal moves), and two
paths of the same length have the same ``m`` and ``n`` (sqrt 2 is irrational); two different
lengths under 10^5 cells differ by more than 3e-6 (|q sqrt 2 - p| > 1 / (3 q)). A length is
reported in one canonical float, ``float(m) + float(n) * sqrt 2``, whichever engine found it,
so that the loss report's bytes do not depend on the engine.

Two engines give the same numbers:

- ``"kernel"``: Dial's bucket queue with buckets one cell wide (the shorter step), compiled
  with numba, on the grid itself (one bit per allowed move of a cell). A cell taken from
  bucket k has its final length: its predecessor on a shortest path is at least one cell
  nearer, so it was in an earlier bucket. Moves go one or two buckets on, so three buckets
  in a ring suffice, and every queue operation is O(1). No library offers this: scipy's
  Dijkstra is a general heap over a sparse matrix (several times slower here), and
  scikit-image's MCP allows corner cutting.
- ``"scipy"``: scipy's Dijkstra on the move graph, the reference, and the fallback where numba
  is not installed. Its float sums depend on the order of the moves along the path it found;
  the straight and diagonal moves of that path are counted by pointer doubling over its
  predecessors, and the length rebuilt in the canonical form.

``engine="auto"`` takes the kernel where numba imports, scipy otherwise.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ThrunmapError
from ..jit import loader
from .grid import MOVES, SQRT2, _allowed, _shift, move_graph, restrict_graph

__all__ = ["ENGINES", "GridSearch", "kernel_available", "warm"]

ENGINES = ("auto", "kernel", "scipy")
# Sources per scipy call on the fallback path: its predecessor matrices are sources x cells
# int32, several at once.
_SCIPY_BLOCK = 16


def _lengths(
    moves: NDArray[np.uint8],
    offsets: NDArray[np.int64],
    diagonal: NDArray[np.bool_],
    sources: NDArray[np.int64],
    targets: NDArray[np.int64],
    out: NDArray[np.float64],
) -> None:  # pragma: no cover - compiled
    """Dial's bucket-queue search from each source; the canonical lengths to the targets."""
    n_cells = moves.shape[0]
    root2 = math.sqrt(2.0)
    key = np.empty(n_cells)  # the length found so far, summed along its path
    diag = np.zeros(n_cells, np.int32)  # the diagonal moves of that path
    # A cell enters a bucket once per improvement: at most once per neighbour.
    ring = np.empty((3, 8 * n_cells + 1), np.int32)
    count = np.zeros(3, np.int64)
    step = np.empty(8)
    dn = np.empty(8, np.int32)
    for d in range(8):
        step[d] = root2 if diagonal[d] else 1.0
        dn[d] = 1 if diagonal[d] else 0
    for i in range(sources.shape[0]):
        s = sources[i]
        key[:] = np.inf
        key[s] = 0.0
        diag[s] = 0
        ring[0, 0] = s
        count[0] = 1
        count[1] = 0
        count[2] = 0
        bucket = 0
        empty = 0
        while empty < 3:
            slot = bucket % 3
            n_slot = count[slot]
            if n_slot == 0:
                empty += 1
                bucket += 1
                continue
            empty = 0
            # A move lands one bucket on (below bucket + 2) or two.
            near = (slot + 1) % 3
            far = (slot + 2) % 3
            lo = float(bucket)
            hi = lo + 1.0
            edge = lo + 2.0
            n_near = count[near]
            n_far = count[far]
            for k in range(n_slot):
                u = ring[slot, k]
                ku = key[u]
                if ku < lo or ku >= hi:  # improved into an earlier bucket since
                    continue
                bits = moves[u]
                nu = diag[u]
                for d in range(8):
                    if (bits >> d) & 1:
                        v = u + offsets[d]
                        cand = ku + step[d]
                        # Two sums of one length m + n sqrt 2 differ by rounding only;
                        # two different lengths by more than 3e-6 (module docstring).
                        if cand < key[v] - 1e-9:
                            key[v] = cand
                            diag[v] = nu + dn[d]
                            if cand < edge:
                                ring[near, n_near] = v
                                n_near += 1
                            else:
                                ring[far, n_far] = v
                                n_far += 1
            count[near] = n_near
            count[far] = n_far
            count[slot] = 0
            bucket += 1
        for j in range(targets.shape[0]):
            t = targets[j]
            kt = key[t]
            if kt < np.inf:
                n = diag[t]
                m = np.floor(kt - n * root2 + 0.5)  # kt is m + n sqrt 2 within rounding
                out[i, j] = m + np.float64(n) * root2
            else:
                out[i, j] = np.inf


_compiled = loader(_lengths)


def warm() -> None:
    """Compile (or load from the disk cache) the kernel now, as a worker's first task would."""
    if _compiled() is not None:
        GridSearch(np.ones((2, 2), dtype=bool), "kernel").lengths(np.array([0]), np.array([3]))


def kernel_available() -> bool:
    """Return whether the compiled engine can be used (numba imports)."""
    return _compiled() is not None


class GridSearch:
    """Grid-shortest lengths over the free cells of one map, from any starts to any targets.

    Parameters
    ----------
    free : (H, W) ndarray of bool
        The free cells.
    engine : {"auto", "kernel", "scipy"}
        Which engine computes the lengths (module docstring); both give the same floats.
    within : (H, W) ndarray of bool, optional
        Only moves between two of these cells (one region's): the move graph of ``free``
        restricted to them, diagonals still allowed past any free cell. The search keeps
        only the bounding box of these cells.

    Raises
    ------
    ValueError
        An unknown engine.
    ThrunmapError
        ``"kernel"`` without numba.
    """

    def __init__(
        self,
        free: NDArray[np.bool_],
        engine: str = "auto",
        within: NDArray[np.bool_] | None = None,
    ) -> None:
        if engine not in ENGINES:
            raise ValueError(f"unknown grid-search engine {engine!r}; choose one of {ENGINES}")
        kernel = _compiled() if engine != "scipy" else None
        if engine == "kernel" and kernel is None:
            raise ThrunmapError(
                "The grid-search engine 'kernel' needs numba, which is not installed: "
                "pip install numba, or use --engine scipy."
            )
        self.engine = "kernel" if kernel is not None else "scipy"
        self._full_cols = free.shape[1]
        keep = None
        self._r0 = self._c0 = 0
        if within is not None:
            # A move between two cells of ``within`` and the two cells a diagonal cuts past
            # all lie in their bounding box.
            keep = within & free
            r, c = np.nonzero(keep)
            r0, r1 = (int(r.min()), int(r.max()) + 1) if len(r) else (0, 0)
            c0, c1 = (int(c.min()), int(c.max()) + 1) if len(c) else (0, 0)
            self._r0, self._c0 = r0, c0
            free, keep = free[r0:r1, c0:c1], keep[r0:r1, c0:c1]
        self.shape = free.shape
        cols = free.shape[1]
        if kernel is not None:
            # One bit per move that may start at the cell (the move graph's rule), the
            # grid padded by one cell so that no move leaves it.
            padded = np.pad(free, 1, constant_values=False)
            inner = None if keep is None else np.pad(keep, 1, constant_values=False)
            bits = np.zeros(padded.shape, np.uint8)
            for d, ok in enumerate(_allowed(padded)):
                if inner is not None:
                    dr, dc, _ = MOVES[d]
                    ok = ok & inner & _shift(inner, dr, dc, False)
                bits |= ok.astype(np.uint8) << np.uint8(d)
            self._moves = bits.ravel()
            self._offsets = np.array([dr * (cols + 2) + dc for dr, dc, _ in MOVES], np.int64)
            self._diagonal = np.array([bool(dr and dc) for dr, dc, _ in MOVES])
        else:
            graph = move_graph(free).tocsr()  # type: ignore[attr-defined]
            if keep is not None:
                graph = restrict_graph(graph, keep.ravel()).tocsr()
            self._graph = graph

    def _index(self, cells: NDArray[np.int64], pad: int) -> tuple[NDArray[np.int64], Any]:
        """Return indices into the kept grid (padded by ``pad``), and which cells lie in it."""
        r, c = np.divmod(np.asarray(cells, dtype=np.int64), self._full_cols)
        r, c = r - self._r0, c - self._c0
        rows, cols = self.shape
        inside = (r >= 0) & (r < rows) & (c >= 0) & (c < cols)
        return np.where(inside, (r + pad) * (cols + 2 * pad) + c + pad, 0), inside

    def lengths(
        self, sources: NDArray[np.int64], targets: NDArray[np.int64]
    ) -> NDArray[np.float64]:
        """Return the grid-shortest lengths, cells, from each source to each target.

        Parameters
        ----------
        sources, targets : (S,) and (T,) ndarray of int64
            Row-major cell indices of the whole map; sources must be free cells (of
            ``within``, when given).

        Returns
        -------
        (S, T) ndarray of float64
            ``m + n sqrt 2`` in the canonical float of the module docstring; inf where the
            target cannot be reached.
        """
        pad = 1 if self.engine == "kernel" else 0
        src, src_in = self._index(sources, pad)
        if not src_in.all():
            raise ValueError("a source lies outside the cells searched")
        dst, dst_in = self._index(targets, pad)
        out = np.empty((len(src), len(dst)))
        if self.engine == "kernel":
            _compiled()(self._moves, self._offsets, self._diagonal, src, dst, out)
        else:
            for k in range(0, len(src), _SCIPY_BLOCK):
                out[k : k + _SCIPY_BLOCK] = self._scipy(src[k : k + _SCIPY_BLOCK], dst)
        if not dst_in.all():
            out[:, ~dst_in] = np.inf
        return out

    def _scipy(self, sources: NDArray[np.int64], targets: NDArray[np.int64]) -> NDArray[np.float64]:
        """Run the reference: scipy's Dijkstra, its lengths rebuilt from its paths' moves."""
        from scipy.sparse.csgraph import dijkstra

        dist, pred = dijkstra(self._graph, directed=True, indices=sources, return_predecessors=True)
        dist = np.atleast_2d(dist)
        pred = np.atleast_2d(pred).astype(np.int64)
        n_src, n_cells = pred.shape
        cols = self.shape[1]
        cells = np.arange(n_cells, dtype=np.int64)
        has = pred >= 0
        # Per cell, the move that reached it: diagonal when row and column both change.
        diag = has & (pred // cols != cells // cols) & (pred % cols != cells % cols)
        n_diag = diag.astype(np.int64).ravel()
        n_step = has.astype(np.int64).ravel()
        base = (np.arange(n_src, dtype=np.int64) * n_cells)[:, None]
        ptr = (np.where(has, pred, cells[None, :]) + base).ravel()
        # Pointer doubling: after j rounds each cell holds the moves of the last 2^j of its
        # path and points 2^j cells back; the start points at itself and holds none.
        while True:
            nxt = ptr[ptr]
            if np.array_equal(nxt, ptr):
                break
            n_diag = n_diag + n_diag[ptr]
            n_step = n_step + n_step[ptr]
            ptr = nxt
        n_diag = n_diag.reshape(n_src, n_cells)[:, targets]
        n_straight = n_step.reshape(n_src, n_cells)[:, targets] - n_diag
        exact = n_straight.astype(np.float64) + n_diag.astype(np.float64) * SQRT2
        return np.where(np.isfinite(dist[:, targets]), exact, np.inf)
