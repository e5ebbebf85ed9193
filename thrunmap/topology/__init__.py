"""Topological maps from occupancy grids ([Thr98] section 3.1).

The Voronoi diagram of free space (``voronoi``), its critical points and lines (``critical``), the
regions between them and the whole extraction (``regions``), the region graph and its statistics
(``graph``), and the merging of small regions and pruning of the graph (``pruning``). Everything
works on a boolean free-space mask; ``pipeline.topo`` reads maps and writes topology folders.
"""

from __future__ import annotations

from .critical import LineCells, critical_lines, critical_points
from .graph import CriticalLine, TopoMap, hop_plans, statistics, triplets
from .pruning import merge_small_regions, prune
from .regions import TopologyError, TopologyOptions, extract_topology, find_lines, label_regions
from .voronoi import (
    bisector_cells,
    branch_cells,
    clean_diagram,
    distance_and_basis,
    drop_spurs,
    neighbour_count,
    voronoi,
)

__all__ = [
    "CriticalLine",
    "LineCells",
    "TopoMap",
    "TopologyError",
    "TopologyOptions",
    "bisector_cells",
    "branch_cells",
    "clean_diagram",
    "critical_lines",
    "critical_points",
    "distance_and_basis",
    "drop_spurs",
    "extract_topology",
    "find_lines",
    "hop_plans",
    "label_regions",
    "merge_small_regions",
    "neighbour_count",
    "prune",
    "statistics",
    "triplets",
    "voronoi",
]
