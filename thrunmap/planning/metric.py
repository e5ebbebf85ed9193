"""A metric topological planner: shortest paths over the graph of critical lines.

The hop-count plan of [Thr98] section 3.2 minimises the number of regions, which can send the
robot the long way round a cycle. This planner chooses the region sequence by length instead,
and plans over the critical lines, door to door (docs/planning.md, "The metric planner"):

- A line between regions A and B has a *portal* on each side: the cells of A with a legal move
  (8-connected, no corner cutting, as :func:`~thrunmap.planning.grid.move_graph`) into a cell of
  B, and the cells of B with one into A. Where several lines join the same A and B, each such
  boundary cell goes to the nearest of them (distance from the cell centre to the segment
  between the line's end cells; ties to the lower line index).
- Nodes: one per (line, side) with a non-empty portal. Edges: (l, A)-(l, B) costs the cheapest
  move between the two portals; (l1, R)-(l2, R), for two lines of one region R, the shortest
  grid distance inside R (Dijkstra over the moves between R's cells) between their R-side
  portals.
- A query from cell s in region A to cell g in region B joins s to every (l, A) node at its
  distance inside A to the portal, and g to every (l, B) node likewise; A == B gives [A].
  The region sequence is read off the cheapest path: A, then the region beyond each line it
  crosses; a path that comes back to a region it left is cut back to its first visit there
  (loop erasure), so that every plan visits each region once.

Ties (the rule, exactly as implemented): costs within ``TOLERANCE`` (1e-9 cells) count as
equal; among equal costs the path whose region sequence has fewer regions wins, then the
lexicographically smaller sequence (both before loop erasure). The search between line nodes
applies it at every relaxation; a query applies it to its candidates, one per (start-side
node, goal-side node) pair, each with the sequence of the node-to-node path: of those within
``TOLERANCE`` of the least cost, the first by (regions, sequence, start node, goal node).

Lengths are in cells (1 per straight move, sqrt 2 per diagonal one).
"""

from __future__ import annotations

import heapq
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..io.topology import Topology
from .grid import move_graph

__all__ = ["TOLERANCE", "Candidate", "Line", "LineGraph", "lines_from_topology", "loop_erased"]

# Costs closer than this (cells) are equal for the tie rule.
TOLERANCE = 1e-9

# A critical line: the two regions it separates, and its two end cells (row, col).
Line = tuple[tuple[int, int], tuple[tuple[int, int], tuple[int, int]]]


def lines_from_topology(topo: Topology) -> list[Line]:
    """Return a topology's critical lines with their end cells.

    Parameters
    ----------
    topo : Topology
        A topology folder read back; the links' ``ends`` are metres, world frame.

    Returns
    -------
    list of Line
        Per link, in order: ((source, target), ((r0, c0), (r1, c1))), the ends converted to
        cells with ``topo.spec``.
    """
    out: list[Line] = []
    for link in topo.links:
        ends = topo.spec.cells_from_points(np.asarray(link["ends"], dtype=np.float64))
        out.append(
            (
                (int(link["source"]), int(link["target"])),
                ((int(ends[0, 0]), int(ends[0, 1])), (int(ends[1, 0]), int(ends[1, 1]))),
            )
        )
    return out


def loop_erased(sequence: Sequence[int]) -> tuple[int, ...]:
    """Cut every return to a region back to the first visit there.

    Parameters
    ----------
    sequence : sequence of int
        Regions in the order a path visits them.

    Returns
    -------
    tuple of int
        The same start and end, each region once: ``(0, 2, 0, 3)`` gives ``(0, 3)``.
    """
    out: list[int] = []
    for r in sequence:
        if r in out:
            del out[out.index(r) + 1 :]
        else:
            out.append(r)
    return tuple(out)


def _segment_distance(
    points: NDArray[np.float64], p0: tuple[int, int], p1: tuple[int, int]
) -> NDArray[np.float64]:
    """Distances from points (K, 2) to the segment p0-p1, all in cells."""
    a = np.asarray(p0, dtype=np.float64)
    d = np.asarray(p1, dtype=np.float64) - a
    length2 = float(d @ d)
    t = np.zeros(len(points)) if length2 == 0 else np.clip((points - a) @ d / length2, 0.0, 1.0)
    return np.asarray(np.hypot(*(points - (a + t[:, None] * d)).T), dtype=np.float64)


def _nearest(
    cells: NDArray[np.int64], cols: int, ends: list[tuple[tuple[int, int], tuple[int, int]]]
) -> NDArray[np.int64]:
    """For each cell (row-major index), the index into ``ends`` of its nearest line."""
    rc = np.stack(np.divmod(cells, cols), axis=1).astype(np.float64)
    dist = np.stack([_segment_distance(rc, p0, p1) for p0, p1 in ends], axis=1)
    # The first line within the tolerance of the least distance: ties to the lower index.
    near = dist <= dist.min(axis=1, keepdims=True) + TOLERANCE
    return np.asarray(np.argmax(near, axis=1), dtype=np.int64)


@dataclass(frozen=True)
class Candidate:
    """One way a query can go: out of its start region by one node, into its goal's by another.

    Attributes
    ----------
    start, goal : int
        Indices of the start-side and goal-side node among their regions' nodes
        (:attr:`LineGraph.region_nodes`).
    cost : float
        The line graph's distance between the two nodes, cells.
    sequence : tuple of int
        The regions of the cheapest node-to-node path, as crossed (before loop erasure).
    plan : tuple of int
        ``loop_erased(sequence)``: the region plan.
    """

    start: int
    goal: int
    cost: float
    sequence: tuple[int, ...]
    plan: tuple[int, ...]


def _better(new: tuple[float, tuple[int, ...]], old: tuple[float, tuple[int, ...]]) -> bool:
    """Whether label ``new`` beats ``old`` by the tie rule: cost, then regions, then order."""
    if new[0] < old[0] - TOLERANCE:
        return True
    if new[0] > old[0] + TOLERANCE:
        return False
    return (len(new[1]), new[1]) < (len(old[1]), old[1])


class LineGraph:
    """The graph of critical lines of a region map, and the metric plans over it.

    Parameters
    ----------
    labels : (rows, cols) ndarray of int32
        Region id per free cell, -1 elsewhere; regions numbered densely from 0.
    lines : sequence of Line
        The critical lines: ((a, b), ((r0, c0), (r1, c1))). Lines with a == b or regions
        beyond the labels are ignored.
    graph : scipy.sparse.csr_matrix, optional
        The move graph of ``labels >= 0`` (:func:`~thrunmap.planning.grid.move_graph`),
        built when not given.

    Attributes
    ----------
    nodes : list of (int, int)
        (line index, region) per node, ascending.
    region_nodes : list of list of int
        The nodes of every region, ascending.
    portals : list of ndarray of int64
        Per node, its portal cells (row-major indices, ascending).
    to_portal : list of ndarray of float64
        Per node, the distance inside its region from every cell of the region (in the order
        of :attr:`cells`) to the portal, cells.
    cells : list of ndarray of int64
        Per region, its cells (row-major indices, ascending).
    edges : dict of (int, int) to float
        Edge costs (cells), for u < v.
    cost : (N, N) ndarray of float64
        Node-to-node distances by the tie rule's search (inf where unconnected).
    """

    def __init__(
        self, labels: NDArray[np.int32], lines: Sequence[Line], graph: Any | None = None
    ) -> None:
        from scipy.sparse.csgraph import dijkstra

        self.labels = labels
        flat = labels.ravel()
        cols = labels.shape[1]
        n_regions = int(labels.max()) + 1 if labels.size and labels.max() >= 0 else 0
        if graph is None:
            graph = move_graph(labels >= 0).tocsr()  # type: ignore[attr-defined]
        self.n_regions = n_regions
        self.cells = [np.flatnonzero(flat == r) for r in range(n_regions)]
        self.local = np.full(flat.size, -1, dtype=np.int64)
        for r in range(n_regions):
            self.local[self.cells[r]] = np.arange(len(self.cells[r]))
        by_pair: dict[tuple[int, int], list[int]] = {}
        for i, ((a, b), _) in enumerate(lines):
            if a != b and 0 <= a < n_regions and 0 <= b < n_regions:
                by_pair.setdefault((min(a, b), max(a, b)), []).append(i)
        portal: dict[tuple[int, int], NDArray[np.int64]] = {}
        crossing: dict[int, float] = {}
        for (a, b), idx in sorted(by_pair.items()):
            block = graph[self.cells[a]][:, self.cells[b]].tocoo()
            if block.nnz == 0:
                continue
            ends = [lines[i][1] for i in idx]
            # Moves are symmetric: the cells of b that a move from a lands on are b's side.
            exit_pos, row_of = np.unique(block.row, return_inverse=True)
            land_pos, col_of = np.unique(block.col, return_inverse=True)
            exits, lands = self.cells[a][exit_pos], self.cells[b][land_pos]
            owner_a, owner_b = _nearest(exits, cols, ends), _nearest(lands, cols, ends)
            move_a, move_b = owner_a[row_of], owner_b[col_of]
            for k, line in enumerate(idx):
                portal[(line, a)] = exits[owner_a == k]
                portal[(line, b)] = lands[owner_b == k]
                own = (move_a == k) & (move_b == k)
                if own.any():
                    crossing[line] = float(block.data[own].min())
        self.nodes = sorted(key for key, cells in portal.items() if len(cells))
        index = {node: i for i, node in enumerate(self.nodes)}
        self.portals = [portal[node] for node in self.nodes]
        self.node_region = np.array([r for _, r in self.nodes], dtype=np.int64)
        self.region_nodes: list[list[int]] = [[] for _ in range(n_regions)]
        for i, (_, r) in enumerate(self.nodes):
            self.region_nodes[r].append(i)
        self.to_portal: list[NDArray[np.float64]] = [np.zeros(0)] * len(self.nodes)
        edges: dict[tuple[int, int], float] = {}
        crossings: set[tuple[int, int]] = set()
        for line, cost in crossing.items():
            (a, b), _ = lines[line]
            if (line, a) in index and (line, b) in index:
                u, v = sorted((index[(line, a)], index[(line, b)]))
                edges[(u, v)] = cost
                crossings.add((u, v))
        for r in range(n_regions):
            ids = self.region_nodes[r]
            if not ids:
                continue
            inside = graph[self.cells[r]][:, self.cells[r]]
            for u in ids:
                self.to_portal[u] = np.asarray(
                    dijkstra(
                        inside, directed=True, indices=self.local[self.portals[u]], min_only=True
                    ),
                    dtype=np.float64,
                )
            for i, u in enumerate(ids):
                for v in ids[i + 1 :]:
                    d = float(self.to_portal[u][self.local[self.portals[v]]].min())
                    if np.isfinite(d):
                        edges[(u, v)] = d
        self.edges = edges
        n = len(self.nodes)
        self._adjacent: list[list[tuple[int, float, bool]]] = [[] for _ in range(n)]
        for (u, v), w in sorted(edges.items()):
            cross = (u, v) in crossings
            self._adjacent[u].append((v, w, cross))
            self._adjacent[v].append((u, w, cross))
        self.cost = np.full((n, n), np.inf)
        self._sequence: dict[tuple[int, int], tuple[int, ...]] = {}
        for u in range(n):
            for v, (c, seq) in self._search(u).items():
                self.cost[u, v] = c
                self._sequence[(u, v)] = seq
        self._candidates: dict[tuple[int, int], list[Candidate]] = {}

    @property
    def n_nodes(self) -> int:
        """Nodes of the line graph."""
        return len(self.nodes)

    @property
    def n_edges(self) -> int:
        """Edges of the line graph (crossings and in-region edges)."""
        return len(self.edges)

    def _search(self, source: int) -> dict[int, tuple[float, tuple[int, ...]]]:
        """Cheapest paths from one node, labels (cost, region sequence) by the tie rule.

        Written out rather than scipy's Dijkstra: the tie rule compares costs within a
        tolerance and then region sequences, which scipy's predecessors cannot break. Labels
        that improve by the rule are relaxed again even after their node was settled (a label
        within the tolerance may arrive later), so this is a label-correcting Dijkstra; the
        graphs have tens of nodes.
        """
        first: tuple[int, ...] = (int(self.node_region[source]),)
        best: dict[int, tuple[float, tuple[int, ...]]] = {source: (0.0, first)}
        heap: list[tuple[float, int, tuple[int, ...], int]] = [(0.0, 1, first, source)]
        while heap:
            cost, _, seq, u = heapq.heappop(heap)
            if best[u] != (cost, seq):
                continue  # superseded
            for v, w, cross in self._adjacent[u]:
                cand: tuple[float, tuple[int, ...]] = (
                    cost + w,
                    (*seq, int(self.node_region[v])) if cross else seq,
                )
                old = best.get(v)
                if old is None or _better(cand, old):
                    best[v] = cand
                    heapq.heappush(heap, (cand[0], len(cand[1]), cand[1], v))
        return best

    def candidates(self, a: int, b: int) -> list[Candidate]:
        """Return the connected (start node, goal node) pairs of regions a != b, in rank order.

        Parameters
        ----------
        a, b : int
            Start and goal region.

        Returns
        -------
        list of Candidate
            Sorted by (regions in the sequence, sequence, start node, goal node): the order
            in which the tie rule prefers them.
        """
        if (a, b) not in self._candidates:
            out = []
            starts = self.region_nodes[a] if a < self.n_regions else []
            goals = self.region_nodes[b] if b < self.n_regions else []
            for i, u in enumerate(starts):
                for j, v in enumerate(goals):
                    if np.isfinite(self.cost[u, v]):
                        seq = self._sequence[(u, v)]
                        out.append(Candidate(i, j, float(self.cost[u, v]), seq, loop_erased(seq)))
            out.sort(key=lambda c: (len(c.sequence), c.sequence, c.start, c.goal))
            self._candidates[(a, b)] = out
        return self._candidates[(a, b)]

    def distances(self, region: int, cells: NDArray[np.int64]) -> NDArray[np.float64]:
        """Distances inside a region from some of its cells to its nodes' portals.

        Parameters
        ----------
        region : int
            The region.
        cells : (K,) ndarray of int64
            Cells of the region, row-major indices.

        Returns
        -------
        (K, M) ndarray of float64
            Column m: the distance to the portal of ``region_nodes[region][m]``, cells.
        """
        at = self.local[np.asarray(cells, dtype=np.int64)]
        ids = self.region_nodes[region] if region < self.n_regions else []
        out = np.empty((len(at), len(ids)))
        for m, u in enumerate(ids):
            out[:, m] = self.to_portal[u][at]
        return out

    def choose(
        self,
        a: int,
        b: int,
        from_starts: NDArray[np.float64],
        to_goals: NDArray[np.float64],
    ) -> NDArray[np.int64]:
        """Choose the candidate of every start/goal pair, by the tie rule (vectorised).

        Parameters
        ----------
        a, b : int
            Start and goal region, a != b.
        from_starts : (S, M_a) ndarray of float64
            :meth:`distances` of the starts in ``a``.
        to_goals : (G, M_b) ndarray of float64
            :meth:`distances` of the goals in ``b``.

        Returns
        -------
        (S, G) ndarray of int64
            Index into :meth:`candidates` per pair; -1 where no path joins them.
        """
        cands = self.candidates(a, b)
        shape = (from_starts.shape[0], to_goals.shape[0])

        def total(c: Candidate) -> NDArray[np.float64]:
            out: NDArray[np.float64] = (from_starts[:, c.start] + c.cost)[:, None] + to_goals[
                None, :, c.goal
            ]
            return out

        best = np.full(shape, np.inf)
        for c in cands:
            np.minimum(best, total(c), out=best)
        limit = np.where(np.isfinite(best), best + TOLERANCE, -np.inf)
        choice = np.full(shape, -1, dtype=np.int64)
        for k, c in enumerate(cands):
            take = (choice < 0) & (total(c) <= limit)
            choice[take] = k
        return choice

    def plan(self, start: tuple[int, int], goal: tuple[int, int]) -> list[int] | None:
        """Plan the region sequence of one query.

        Parameters
        ----------
        start, goal : (int, int)
            Cells (row, col), both in a region.

        Returns
        -------
        list of int or None
            The regions from the start's to the goal's; ``[A]`` when both are in region A;
            None when no path of the line graph joins them.
        """
        a, b = int(self.labels[start]), int(self.labels[goal])
        if a < 0 or b < 0:
            raise ValueError("the start and the goal must lie in regions")
        if a == b:
            return [a]
        cols = self.labels.shape[1]
        s = np.array([start[0] * cols + start[1]], dtype=np.int64)
        g = np.array([goal[0] * cols + goal[1]], dtype=np.int64)
        k = int(self.choose(a, b, self.distances(a, s), self.distances(b, g))[0, 0])
        return None if k < 0 else list(self.candidates(a, b)[k].plan)
