"""The region graph ([Thr98] section 3.1).

The ``TopoMap`` and ``CriticalLine`` records, one node per region and one edge per critical line,
and the graph's statistics (cycles, the hop-count plans between all regions and the triplets they
use).

The graph is a multigraph: two critical lines between the same two regions are two edges, so
they make a cycle.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..geometry import GridSpec
from ..io.topology import TopologyStatistics

__all__ = ["CriticalLine", "TopoMap", "hop_plans", "statistics", "triplets"]


@dataclass(frozen=True)
class CriticalLine:
    """A critical line ([Thr98] section 3.1, step 3).

    It runs from a critical point to its two basis points.

    Attributes
    ----------
    regions : (int, int)
        The two regions it separates, smaller id first.
    cell : (int, int)
        The critical point's cell (row, col).
    end_cells : ((int, int), (int, int))
        The line's two ends (row, col): the first occupied cell on either side of the
        passage (in an even passage, the critical point's two basis points).
    critical_point : (float, float)
        The critical point's cell centre (x, y), metres, world frame: the middle of the
        line's free cells.
    ends : ((float, float), (float, float))
        The ends' cell centres (x, y), metres, world frame.
    width : float
        Distance between the two ends, metres.
    """

    regions: tuple[int, int]
    cell: tuple[int, int]
    end_cells: tuple[tuple[int, int], tuple[int, int]]
    critical_point: tuple[float, float]
    ends: tuple[tuple[float, float], tuple[float, float]]
    width: float


@dataclass
class TopoMap:
    """Regions and critical lines of a free-space mask.

    Attributes
    ----------
    free : (rows, cols) ndarray of bool
        The free-space mask it was extracted from (True = free).
    spec : GridSpec
        The grid's geometry (metres, world frame); ``spec.shape == free.shape``.
    labels : (rows, cols) ndarray of int32
        Region id per free cell, -1 elsewhere; ids dense from 0.
    lines : list of CriticalLine
        The critical lines, one graph edge each.
    voronoi : (rows, cols) ndarray of bool
        The Voronoi diagram, for pictures.
    critical : list of (int, int)
        The critical points' cells (row, col), for pictures.
    clearance : (rows, cols) ndarray of float64
        Distance to the nearest occupied cell, metres.
    """

    free: NDArray[np.bool_]
    spec: GridSpec
    labels: NDArray[np.int32]
    lines: list[CriticalLine]
    voronoi: NDArray[np.bool_]
    critical: list[tuple[int, int]]
    clearance: NDArray[np.float64] = field(repr=False)

    @property
    def regions(self) -> int:
        """Number of regions."""
        return int(self.labels.max()) + 1 if self.labels.size and self.labels.max() >= 0 else 0

    @property
    def edges(self) -> list[tuple[int, int]]:
        """(a, b) with a < b per critical line, in line order (a multigraph's edges)."""
        return [(int(line.regions[0]), int(line.regions[1])) for line in self.lines]

    def neighbours(self) -> list[set[int]]:
        """Find the adjacent regions of every region.

        Returns
        -------
        list of set of int
            Per region id, the ids of the regions a critical line joins it to.
        """
        out: list[set[int]] = [set() for _ in range(self.regions)]
        for a, b in self.edges:
            out[a].add(b)
            out[b].add(a)
        return out

    def components(self) -> int:
        """Count the connected components of the region graph.

        Returns
        -------
        int
            Components, isolated regions included.
        """
        parent = list(range(self.regions))

        def find(i: int) -> int:
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = parent[i]
            return i

        for a, b in self.edges:
            parent[find(a)] = find(b)
        return len({find(i) for i in range(self.regions)})

    @property
    def cycles(self) -> int:
        """Independent cycles of the multigraph: edges - nodes + components."""
        return len(self.edges) - self.regions + self.components()


def hop_plans(topo: TopoMap) -> dict[tuple[int, int], list[int]]:
    """Plan every ordered pair of connected regions by hop count ([Thr98] section 3.2).

    The plans are the ones :func:`thrunmap.planning.hierarchy.hop_plan` makes (ties broken as
    PAPER_NOTES fixes), so the statistics count the plans the planner follows.

    Parameters
    ----------
    topo : TopoMap
        Its region graph is used; left unchanged.

    Returns
    -------
    dict of (int, int) to list of int
        ``(start, goal)`` region ids to the region sequence from ``start`` to ``goal``, both
        included (``[start]`` when they are equal); pairs in different components are
        absent.
    """
    from ..planning.hierarchy import region_plans

    return region_plans([sorted(s) for s in topo.neighbours()])


def triplets(topo: TopoMap, plans: dict[tuple[int, int], list[int]] | None = None) -> int:
    """Count the distinct triplets the hop-count plans use ([Thr98] section 3.2).

    A triplet is <T_i, T_i+1, T_i+2> of a plan T_1 ... T_n, with T_n+1 := T_n.

    Parameters
    ----------
    topo : TopoMap
        Its region graph is used when ``plans`` is not given; left unchanged.
    plans : dict of (int, int) to list of int, optional
        The plans :func:`hop_plans` makes for ``topo`` (computed when not given).

    Returns
    -------
    int
        The number of distinct triplets.
    """
    from ..planning.hierarchy import plan_triples

    return len(plan_triples(plans or hop_plans(topo)))


def statistics(topo: TopoMap) -> TopologyStatistics:
    """Compute a topology's figures ([Thr98] section 3.2, Tables 2 and 3).

    Regions, edges, independent cycles, triplets, and the mean plan length in regions.

    Parameters
    ----------
    topo : TopoMap
        Left unchanged.

    Returns
    -------
    TopologyStatistics
        What ``topology.json`` stores as ``graph.statistics``; the mean plan length counts
        regions per plan over ordered pairs of distinct connected regions (1.0 with none).
    """
    plans = hop_plans(topo)
    lengths = [len(p) for (s, g), p in plans.items() if s != g]
    return TopologyStatistics(
        regions=topo.regions,
        edges=len(topo.edges),
        cycles=topo.cycles,
        components=topo.components(),
        triplets=triplets(topo, plans),
        critical_lines=len(topo.lines),
        mean_plan_regions=float(np.mean(lengths)) if lengths else 1.0,
    )
