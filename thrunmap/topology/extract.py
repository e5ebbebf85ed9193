"""Topological maps from occupancy grids: Voronoi diagram, critical points and lines, regions,
the region graph and its pruning ([Thr98] section 3.1).

Everything works on a boolean free-space mask (True = free) at a given resolution; thresholding
a probabilistic map, or reading a map_server map or an image, happens before.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from ..errors import ThrunmapError
from ..geometry import GridSpec
from ..io.topology import TopologyStatistics

__all__ = [
    "CriticalLine",
    "TopoMap",
    "TopologyError",
    "TopologyOptions",
    "extract_topology",
    "hop_plans",
    "prune",
    "statistics",
    "triplets",
    "voronoi",
]

_FOUR = ndimage.generate_binary_structure(2, 1)
_EIGHT = ndimage.generate_binary_structure(2, 2)


class TopologyError(ThrunmapError):
    """A map cannot be turned into a topology (no free space, not a map)."""


@dataclass(frozen=True)
class TopologyOptions:
    """The choices the paper leaves implicit (docs/topology.md).

    ``basis_separation`` (cells) and ``min_angle_deg``: a free cell is on the Voronoi diagram
    when a 4-neighbour's nearest obstacle cell lies at least ``basis_separation`` cells from its
    own and the two basis points are seen from the cell at least ``min_angle_deg`` apart (so the
    cell is about equally far from two obstacle points on opposite sides; the branches that
    run into the corners of rooms, where the two points sit on walls at right angles, are
    left out). ``epsilon`` (m): a critical point has the smallest clearance of the diagram
    within this distance, and ``min_depth`` (m) less than the largest there (a corridor of even
    width has no critical points). ``spur_length`` (m): diagram branches with a
    dead end shorter than this are dropped first. ``min_separation`` (m): of two critical points
    closer than this, the narrower stays. ``min_region_area`` (m^2): smaller regions are merged
    into the neighbour they share the longest border with. ``max_width`` (m): critical lines
    longer than this (a clearance of half of it) are not drawn: openings that wide are no
    doorways.
    """

    basis_separation: float = 2.0
    min_angle_deg: float = 120.0
    min_depth: float = 0.1
    epsilon: float = 1.0
    spur_length: float = 0.5
    min_separation: float = 1.0
    min_region_area: float = 2.0
    max_width: float = 3.0


@dataclass(frozen=True)
class CriticalLine:
    """A critical line ([Thr98] section 3.1, step 3): from a critical point to its two basis
    points.

    Attributes
    ----------
    regions : (int, int)
        The two regions it separates, smaller id first.
    cell : (int, int)
        The critical point's cell (row, col).
    end_cells : ((int, int), (int, int))
        The two basis points' cells (row, col).
    critical_point : (float, float)
        The critical point's cell centre (x, y), metres, world frame.
    ends : ((float, float), (float, float))
        The basis points' cell centres (x, y), metres, world frame.
    width : float
        Distance between the two basis points, metres.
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
        """The adjacent regions of every region."""
        out: list[set[int]] = [set() for _ in range(self.regions)]
        for a, b in self.edges:
            out[a].add(b)
            out[b].add(a)
        return out

    def components(self) -> int:
        """Connected components of the region graph."""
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


def voronoi(
    free: NDArray[np.bool_], *, basis_separation: float = 2.0, min_angle_deg: float = 120.0
) -> tuple[NDArray[np.bool_], NDArray[np.float64], NDArray[np.int64]]:
    """The discrete Voronoi diagram of free space.

    Returns the diagram mask, the clearance (cells) of every cell, and the basis point (row,
    col) of every cell, shape (2, rows, cols), from the Euclidean distance transform.
    """
    # Strategy: distance_transform_edt gives each free cell its nearest occupied cell (the
    # basis point). Where two 4-neighbours have basis points far apart, the two cells lie on
    # either side of the bisector of two different obstacle points; of each such pair the cell
    # with the larger clearance (ties: the one to the right or above) joins the diagram, which
    # keeps it one cell thick. Two points at clearance d seen at an angle a apart are
    # 2 d sin(a / 2) apart: that is the angle test.
    padded = np.pad(free, 1, constant_values=False)
    dist, idx = ndimage.distance_transform_edt(padded, return_indices=True)
    dist = dist[1:-1, 1:-1]
    idx = idx[:, 1:-1, 1:-1] - 1
    diagram = np.zeros(free.shape, dtype=bool)
    for axis in (0, 1):
        a = [slice(None), slice(None)]
        b = [slice(None), slice(None)]
        a[axis] = slice(0, -1)
        b[axis] = slice(1, None)
        ta, tb = tuple(a), tuple(b)
        sep = np.hypot(idx[0][ta] - idx[0][tb], idx[1][ta] - idx[1][tb])
        spread = 2.0 * np.minimum(dist[ta], dist[tb]) * math.sin(math.radians(min_angle_deg) / 2)
        both = free[ta] & free[tb] & (sep >= np.maximum(basis_separation, spread))
        pick_a = both & (dist[ta] > dist[tb])
        pick_b = both & ~pick_a
        diagram[ta] |= pick_a
        diagram[tb] |= pick_b
    return diagram, dist, idx


def _neighbour_count(mask: NDArray[np.bool_]) -> NDArray[np.int64]:
    return np.asarray(
        ndimage.convolve(mask.astype(np.int64), np.ones((3, 3), dtype=np.int64), mode="constant")
        - mask,
        dtype=np.int64,
    )


def _drop_spurs(diagram: NDArray[np.bool_], length_cells: int) -> NDArray[np.bool_]:
    """Remove dead-end branches shorter than ``length_cells``: walk from each end point to the
    first junction and delete the walk if it is short."""
    d = diagram.copy()
    count = _neighbour_count(d)
    ends = np.argwhere(d & (count == 1))
    rows, cols = d.shape
    for r0, c0 in ends:
        path = [(int(r0), int(c0))]
        seen = {path[0]}
        r, c = path[0]
        while len(path) <= length_cells:
            nxt = [
                (r + dr, c + dc)
                for dr in (-1, 0, 1)
                for dc in (-1, 0, 1)
                if (dr or dc)
                and 0 <= r + dr < rows
                and 0 <= c + dc < cols
                and d[r + dr, c + dc]
                and (r + dr, c + dc) not in seen
            ]
            if len(nxt) != 1:
                break
            r, c = nxt[0]
            if count[r, c] > 2:  # reached a junction: the walk up to here is the spur
                break
            path.append((r, c))
            seen.add((r, c))
        else:
            continue
        if len(path) <= length_cells and count[r, c] > 2:
            for cell in path:
                d[cell] = False
    return d


def _line_cells(
    a: tuple[float, float], b: tuple[float, float]
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    n = math.ceil(max(abs(b[0] - a[0]), abs(b[1] - a[1])) * 2) + 1
    t = np.linspace(0.0, 1.0, n)
    rr = np.rint(a[0] + (b[0] - a[0]) * t).astype(np.int64)
    cc = np.rint(a[1] + (b[1] - a[1]) * t).astype(np.int64)
    return rr, cc


def extract_topology(
    free: NDArray[np.bool_],
    spec: GridSpec | float,
    *,
    options: TopologyOptions | None = None,
) -> TopoMap:
    """Regions and critical lines of free space ([Thr98] section 3.1, steps 2 to 5).

    Parameters
    ----------
    free : (rows, cols) array_like of bool
        True = free; row 0 at the lowest y.
    spec : GridSpec or float
        The grid's geometry (metres, world frame), of shape (rows, cols); a float is the
        resolution (m/cell) of a grid with its origin at (0, 0).
    options : TopologyOptions, optional
        The choices the paper leaves open (defaults: docs/topology.md).

    Returns
    -------
    TopoMap

    Raises
    ------
    TopologyError
        The map is empty, has no free space, or does not fit ``spec``.
    """
    opt = options or TopologyOptions()
    free = np.asarray(free, dtype=bool)
    if free.ndim != 2 or free.size == 0:
        raise TopologyError("The map is empty.")
    if not isinstance(spec, GridSpec):
        spec = GridSpec(float(spec), 0.0, 0.0, free.shape[0], free.shape[1])
    if spec.shape != free.shape:
        raise TopologyError(f"The map is {free.shape} cells but its grid is {spec.shape}.")
    resolution = spec.resolution
    if not free.any():
        raise TopologyError(
            "The map has no free space (after thresholding); check --threshold "
            "or the image's free level."
        )
    diagram, dist, idx = voronoi(free, basis_separation=opt.basis_separation, min_angle_deg=0.0)
    diagram = _drop_spurs(diagram, max(1, round(opt.spur_length / resolution)))
    opposite, _, _ = voronoi(
        free, basis_separation=opt.basis_separation, min_angle_deg=opt.min_angle_deg
    )
    opposite &= diagram
    count = _neighbour_count(diagram)

    # Strategy: a critical point has the least clearance of the diagram within epsilon and is
    # no dead end; plateaus (equal clearance along a corridor) are thinned by keeping, among
    # candidates closer than min_separation, the narrowest, ties by row-major index.
    # The epsilon-neighbourhood is taken along the diagram (repeated 3 x 3 filters that never
    # leave it), so that a room's corner branch does not shadow the doorway beside it.
    steps = max(1, round(opt.epsilon / resolution))
    masked = np.where(opposite, dist, np.inf)
    local_min = masked.copy()
    local_max = np.where(diagram, dist, -np.inf)
    for _ in range(steps):
        local_min = np.where(
            opposite,
            ndimage.minimum_filter(local_min, size=3, mode="constant", cval=np.inf),
            np.inf,
        )
        local_max = np.where(
            diagram,
            ndimage.maximum_filter(local_max, size=3, mode="constant", cval=-np.inf),
            -np.inf,
        )
    width_limit = opt.max_width / resolution / 2.0
    candidates = np.argwhere(
        opposite
        & (masked <= local_min + 1e-9)
        & (count >= 2)
        & (dist <= width_limit)
        & (local_max >= dist + opt.min_depth / resolution)
    )
    order = sorted(candidates.tolist(), key=lambda rc: (dist[rc[0], rc[1]], rc[0], rc[1]))
    sep_cells = opt.min_separation / resolution
    chosen: list[tuple[int, int]] = []
    for r, c in order:
        if all((r - q[0]) ** 2 + (c - q[1]) ** 2 >= sep_cells**2 for q in chosen):
            chosen.append((int(r), int(c)))

    # Critical lines: from the point to its basis point and to the most distant basis point of
    # its 4-neighbours (the second one).
    rows, cols = free.shape
    cut = np.zeros_like(free)
    raw_lines: list[dict[str, Any]] = []
    for r, c in chosen:
        b1 = (int(idx[0, r, c]), int(idx[1, r, c]))
        best, b2 = -1.0, b1
        for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
            rr, cc = r + dr, c + dc
            if 0 <= rr < rows and 0 <= cc < cols and free[rr, cc]:
                cand = (int(idx[0, rr, cc]), int(idx[1, rr, cc]))
                sep = math.hypot(cand[0] - b1[0], cand[1] - b1[1])
                if sep > best:
                    best, b2 = sep, cand
        cells_r, cells_c = [], []
        for end in (b1, b2):
            lr, lc = _line_cells((r, c), end)
            cells_r.append(lr)
            cells_c.append(lc)
        lr, lc = np.concatenate(cells_r), np.concatenate(cells_c)
        ok = (lr >= 0) & (lr < rows) & (lc >= 0) & (lc < cols)
        lr, lc = lr[ok], lc[ok]
        keep = free[lr, lc]
        cut[lr[keep], lc[keep]] = True
        raw_lines.append(
            {
                "point": (r, c),
                "ends": (b1, b2),
                "cells": (lr[keep], lc[keep]),
                "width": float(math.hypot(b1[0] - b2[0], b1[1] - b2[1]) * resolution),
            }
        )

    labels = np.asarray(ndimage.label(free & ~cut, structure=_FOUR)[0], dtype=np.int32) - 1
    lines = []  # labels: -1 where not free or on a line
    for line in raw_lines:
        lr, lc = line["cells"]
        if len(lr) == 0:
            continue
        # The line's neighbourhood, in a window around it (not the whole map).
        r0, r1 = max(int(lr.min()) - 1, 0), min(int(lr.max()) + 2, rows)
        c0, c1 = max(int(lc.min()) - 1, 0), min(int(lc.max()) + 2, cols)
        ring = np.zeros((r1 - r0, c1 - c0), dtype=bool)
        ring[lr - r0, lc - c0] = True
        ring = (
            ndimage.binary_dilation(ring, structure=_FOUR) & ~cut[r0:r1, c0:c1] & free[r0:r1, c0:c1]
        )
        found, counts = np.unique(labels[r0:r1, c0:c1][ring], return_counts=True)
        sides = [(int(k), int(v)) for k, v in zip(found, counts, strict=True) if k >= 0]
        if len(sides) < 2:
            continue  # the line separates nothing
        sides.sort(key=lambda kv: (-kv[1], kv[0]))
        a, b = sorted((sides[0][0], sides[1][0]))
        lines.append({**line, "regions": (a, b)})
    labels = _fill_lines(labels, free)
    topo = TopoMap(free, spec, labels, [], diagram, chosen, dist * resolution)
    topo.lines = [_public_line(line, spec) for line in lines]
    _merge_small(topo, opt.min_region_area / resolution**2)
    return topo


def _fill_lines(labels: NDArray[np.int32], free: NDArray[np.bool_]) -> NDArray[np.int32]:
    """Give the free cells of critical lines to the nearest region."""
    unlabelled = free & (labels < 0)
    if not unlabelled.any() or not (labels >= 0).any():
        return labels
    _, (ir, ic) = ndimage.distance_transform_edt(labels < 0, return_indices=True)
    out = labels.copy()
    out[unlabelled] = labels[ir[unlabelled], ic[unlabelled]]
    return out


def _public_line(line: dict[str, Any], spec: GridSpec) -> CriticalLine:
    """A raw line (cells) as a CriticalLine, its points at cell centres in metres."""
    (r, c), (b1, b2) = line["point"], line["ends"]
    return CriticalLine(
        regions=(line["regions"][0], line["regions"][1]),
        cell=(r, c),
        end_cells=(b1, b2),
        critical_point=spec.point_from_cell(r, c),
        ends=(spec.point_from_cell(*b1), spec.point_from_cell(*b2)),
        width=line["width"],
    )


def _relabel(topo: TopoMap, old: int, new: int) -> None:
    """Merge region ``old`` into ``new``, renumber densely (ids above ``old`` move down by
    one), and drop lines that became internal."""
    lab = topo.labels
    lab[lab == old] = new
    topo.labels = np.where(lab > old, lab - 1, lab).astype(np.int32)

    def renum(x: int) -> int:
        x = new if x == old else x
        return x - 1 if x > old else x

    kept = []
    for line in topo.lines:
        a, b = (renum(x) for x in line.regions)
        if a != b:
            kept.append(replace(line, regions=(min(a, b), max(a, b))))
    topo.lines = kept


def _merge_small(topo: TopoMap, min_cells: float) -> None:
    """Merge regions smaller than ``min_cells`` into the neighbour they share the longest
    border with (smallest first, ties by the smaller id); a small region with no neighbour
    stays. One pass over the image for the borders, one to relabel."""
    # Strategy: region sizes and border lengths (8-neighbour cell pairs) are counted once;
    # merges update those counts in a union of dictionaries, and the image is relabelled once.
    import heapq

    n = topo.regions
    if n <= 1:
        return
    lab = topo.labels
    sizes = np.bincount(lab[lab >= 0], minlength=n).astype(np.int64).tolist()
    border: list[dict[int, int]] = [{} for _ in range(n)]
    for a, b in (
        (lab[:, :-1], lab[:, 1:]),
        (lab[:-1, :], lab[1:, :]),
        (lab[:-1, :-1], lab[1:, 1:]),
        (lab[:-1, 1:], lab[1:, :-1]),
    ):
        m = (a >= 0) & (b >= 0) & (a != b)
        if not m.any():
            continue
        pairs, counts = np.unique(
            np.stack([np.minimum(a[m], b[m]), np.maximum(a[m], b[m])]), axis=1, return_counts=True
        )
        for (x, y), k in zip(pairs.T.tolist(), counts.tolist(), strict=True):
            border[x][y] = border[x].get(y, 0) + k
            border[y][x] = border[y].get(x, 0) + k
    into_of = list(range(n))
    heap = [(sizes[i], i) for i in range(n) if sizes[i] < min_cells]
    heapq.heapify(heap)
    while heap:
        size, r = heapq.heappop(heap)
        if into_of[r] != r or size != sizes[r] or not border[r]:
            continue
        target = max(border[r].items(), key=lambda kv: (kv[1], -kv[0]))[0]
        into_of[r] = target
        sizes[target] += sizes[r]
        for k, v in border[r].items():
            del border[k][r]
            if k != target:
                border[target][k] = border[target].get(k, 0) + v
                border[k][target] = border[k].get(target, 0) + v
        border[r] = {}
        if sizes[target] < min_cells:
            heapq.heappush(heap, (sizes[target], target))

    def root(i: int) -> int:
        while into_of[i] != i:
            i = into_of[i]
        return i

    roots = [root(i) for i in range(n)]
    dense = {r: k for k, r in enumerate(sorted(set(roots)))}
    lut = np.array([dense[r] for r in roots], dtype=np.int32)
    topo.labels = np.where(lab >= 0, lut[np.maximum(lab, 0)], -1).astype(np.int32)
    kept = []
    for line in topo.lines:
        ra, rb = (int(lut[x]) for x in line.regions)
        if ra != rb:
            kept.append(replace(line, regions=(min(ra, rb), max(ra, rb))))
    topo.lines = kept


def prune(topo: TopoMap) -> TopoMap:
    """[Thr98] Table 3: merge adjacent regions while neither has more than two neighbours.

    Pairs joined by two or more lines are not merged (that would erase a cycle).

    Parameters
    ----------
    topo : TopoMap
        Left unchanged.

    Returns
    -------
    TopoMap
        The pruned copy: labels renumbered densely, lines that became internal dropped.
    """
    out = replace(topo, labels=topo.labels.copy(), lines=list(topo.lines))
    while True:
        nbrs = out.neighbours()
        multiplicity: dict[tuple[int, int], int] = {}
        for e in out.edges:
            multiplicity[e] = multiplicity.get(e, 0) + 1
        pair = next(
            (
                (a, b)
                for (a, b), k in sorted(multiplicity.items())
                if k == 1 and len(nbrs[a]) <= 2 and len(nbrs[b]) <= 2
            ),
            None,
        )
        if pair is None:
            return out
        _relabel(out, pair[1], pair[0])


def hop_plans(topo: TopoMap) -> dict[tuple[int, int], list[int]]:
    """The hop-count plan (region sequence) for every ordered pair of connected regions, as
    :func:`thrunmap.hierarchy.hop_plan` makes them ([Thr98] section 3.2; ties broken as
    PAPER_NOTES fixes), so the statistics count the plans the planner follows."""
    from ..planning.hierarchy import region_plans

    return region_plans([sorted(s) for s in topo.neighbours()])


def triplets(topo: TopoMap, plans: dict[tuple[int, int], list[int]] | None = None) -> int:
    """Distinct triples <T_i, T_i+1, T_i+2> (T_n+1 := T_n) used by the hop-count plans."""
    from ..planning.hierarchy import plan_triples

    return len(plan_triples(plans or hop_plans(topo)))


def statistics(topo: TopoMap) -> TopologyStatistics:
    """Regions, edges, independent cycles, triplets, and the mean plan length in regions.

    Parameters
    ----------
    topo : TopoMap

    Returns
    -------
    TopologyStatistics
        What ``topology.json`` stores as ``graph.statistics``.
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
