"""Shortest lengths through a sequence of regions, by the regions' boundaries.

The engine of the loss experiment's plan-constrained lengths and its final-goal legs
(:mod:`thrunmap.planning.loss`): a path through a plan's regions crosses from each region to the
next by one move, so its length is a min-plus product of small matrices (distances inside a
region from the cells it is entered by, and the crossing moves). :func:`layered_lengths` is the
reference, a Dijkstra on the layered graph of the plan's regions (tested equal).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .hierarchy import region_cells

__all__ = ["Chains", "Geometry", "RegionBlocks", "layered_lengths", "minplus"]


class RegionBlocks:
    """The move graph cut into region-to-region blocks, cut once and kept.

    Parameters
    ----------
    graph : scipy.sparse.csr_matrix
        The move graph of free space over row-major cell indices.
    labels : (rows, cols) ndarray of int32
        Region id per cell, -1 outside free space.
    regions : int
        Number of regions.
    """

    def __init__(self, graph: Any, labels: NDArray[np.int32], regions: int) -> None:
        self.graph = graph
        self.cells = region_cells(labels, regions)
        self.blocks: dict[tuple[int, int], Any] = {}

    def region(self, r: int) -> NDArray[np.int64]:
        """Return the cells of region ``r``, row-major indices, ascending."""
        return self.cells[r]

    def block(self, a: int, b: int) -> Any:
        """Return the moves from the cells of ``a`` to those of ``b``, a sparse matrix."""
        if (a, b) not in self.blocks:
            self.blocks[(a, b)] = self.graph[self.region(a)][:, self.region(b)]
        return self.blocks[(a, b)]


def minplus(x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return the (a x m) by (m x b) min-plus product."""
    out = np.full((x.shape[0], y.shape[1]), np.inf)
    for k in range(x.shape[1]):
        np.minimum(out, x[:, k : k + 1] + y[k : k + 1, :], out=out)
    return out


class Geometry:
    """The region boundaries, computed once before the blocks and shared by them.

    Per adjacent pair of regions, the crossing moves (exit cells, landing cells, costs); per
    region, its search (``inside``) and the distances inside it from every cell a move from
    a neighbour lands on.
    """

    def __init__(
        self,
        blocks: RegionBlocks,
        inside: list[Any],
        local: NDArray[np.int64],
        neighbours: list[list[int]],
    ) -> None:
        self.blocks, self.inside, self.local = blocks, inside, local
        self.cross: dict[tuple[int, int], tuple[NDArray[np.int64], NDArray[np.int64], Any]] = {}
        for r, adjacent in enumerate(neighbours):
            for q in adjacent:
                block = blocks.block(r, q).tocoo()
                exits = np.unique(block.row)
                lands = np.unique(block.col)
                cost = np.full((len(exits), len(lands)), np.inf)
                cost[np.searchsorted(exits, block.row), np.searchsorted(lands, block.col)] = (
                    block.data
                )
                self.cross[(r, q)] = (blocks.region(r)[exits], blocks.region(q)[lands], cost)
        # Per region: its landing cells (sorted), and the distances inside it from them.
        self.landings: dict[int, tuple[NDArray[np.int64], NDArray[np.float64]]] = {}
        for r, adjacent in enumerate(neighbours):
            if not len(blocks.region(r)):
                continue
            order = np.unique(
                np.concatenate([self.cross[(p, r)][1] for p in adjacent] or [np.zeros(0, int)])
            ).astype(np.int64)
            self.landings[r] = (order, inside[r].lengths(order, blocks.region(r)))

    def crossing(self, r: int, q: int) -> tuple[NDArray[np.int64], NDArray[np.int64], Any]:
        """Exit cells of r towards q, landing cells in q, and the move costs between them."""
        return self.cross[(r, q)]

    def inside_from(self, r: int, cells: NDArray[np.int64]) -> NDArray[np.float64]:
        """Distances inside r from some of its cells (sorted, unique) to all of its cells."""
        order, dist = self.landings.get(r, (np.zeros(0, np.int64), np.zeros((0, 0))))
        at = np.searchsorted(order, cells)
        hit = at < len(order)
        hit[hit] = order[at[hit]] == cells[hit]
        if hit.all():
            return dist[at]
        # A cell entered otherwise (not by a move from a neighbour region): searched here.
        out = np.empty((len(cells), len(self.blocks.region(r))))
        out[hit] = dist[at[hit]]
        out[~hit] = self.inside[r].lengths(cells[~hit], self.blocks.region(r))
        return out


class Chains:
    """Plan-constrained shortest lengths from one block of starts, by the region boundaries.

    A path through the plan's regions crosses from each region to the next by one move, so
    the lengths are min-plus products of small matrices: inside a region, from the cells it
    was entered by to the cells it is left from (Dijkstra inside the region), and the
    crossing moves themselves. Chains with the same plan prefix are computed once per block.
    """

    def __init__(
        self, geometry: Geometry, inside: NDArray[np.float64], local: NDArray[np.int64]
    ) -> None:  # inside: distances inside the start region from the block's starts
        self.geometry, self.inside, self.local = geometry, inside, local
        self.prefix: dict[tuple[int, ...], NDArray[np.float64]] = {}

    def lengths(self, plan: list[int], goals: NDArray[np.int64]) -> NDArray[np.float64]:
        """Return plan-constrained lengths (block starts x ``goals``), cells."""
        if len(plan) == 1:
            return self.inside[:, self.local[goals]]
        u = self._landed(tuple(plan))
        _, lands, _ = self.geometry.crossing(plan[-2], plan[-1])
        return minplus(u, self.geometry.inside_from(plan[-1], lands)[:, self.local[goals]])

    def _landed(self, plan: tuple[int, ...]) -> NDArray[np.float64]:
        """Costs from the block's starts to the landing cells of the plan's last crossing."""
        if plan in self.prefix:
            return self.prefix[plan]
        exits, _, cost = self.geometry.crossing(plan[-2], plan[-1])
        if len(plan) == 2:
            before = self.inside[:, self.local[exits]]
        else:
            u = self._landed(plan[:-1])
            _, prev_lands, _ = self.geometry.crossing(plan[-3], plan[-2])
            before = minplus(
                u, self.geometry.inside_from(plan[-2], prev_lands)[:, self.local[exits]]
            )
        self.prefix[plan] = minplus(before, cost)
        return self.prefix[plan]


def layered_lengths(
    blocks_of: RegionBlocks,
    plan: list[int],
    starts: NDArray[np.int64],
    goals: NDArray[np.int64],
) -> NDArray[np.float64]:
    """Return shortest lengths (starts x goals) through the plan's regions, by a layered graph."""
    from scipy.sparse import bmat, csr_matrix
    from scipy.sparse.csgraph import dijkstra

    cells = [blocks_of.region(r) for r in plan]
    n = len(plan)
    blocks: list[list[Any]] = [[None] * n for _ in range(n)]
    for k in range(n):
        blocks[k][k] = blocks_of.block(plan[k], plan[k])
        if k + 1 < n:
            blocks[k][k + 1] = blocks_of.block(plan[k], plan[k + 1])
    layered = csr_matrix(bmat(blocks, format="csr"))
    offset = np.cumsum([0] + [len(c) for c in cells])
    first = {int(c): i for i, c in enumerate(cells[0])}
    last = {int(c): i for i, c in enumerate(cells[-1])}
    src = np.array([first[int(s)] for s in starts])
    dst = np.array([offset[-2] + last[int(g)] for g in goals])
    dist = dijkstra(layered, directed=True, indices=src)
    return np.asarray(dist[:, dst], dtype=np.float64)
