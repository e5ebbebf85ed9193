"""Fewer regions ([Thr98] Table 3).

Merging regions too small to be rooms, and pruning the region graph.

Both keep region ids dense from 0 and drop the critical lines that end up inside one region.
"""

from __future__ import annotations

import heapq
from dataclasses import replace

import numpy as np

from .graph import TopoMap

__all__ = ["merge_small_regions", "prune"]


def merge_small_regions(topo: TopoMap, *, min_cells: float) -> TopoMap:
    """Merge regions smaller than ``min_cells`` into a neighbour ([Thr98] Table 3).

    Each goes into the neighbour it shares the longest border with (``--min-region-area``,
    docs/topology.md).

    The smallest region goes first (ties: the smaller id); a merged region that is still too
    small is merged again; a small region with no neighbour stays. Borders are 8-neighbour
    contacts between cells, whether or not a critical line lies between them.

    Parameters
    ----------
    topo : TopoMap
        Left unchanged.
    min_cells : float
        Cells: the smallest region kept (the area in m^2 over resolution^2).

    Returns
    -------
    TopoMap
        A copy with the merged labels (ids renumbered densely in the order of the old ids)
        and without the lines that became internal; ``topo`` itself when it has one region
        or none.
    """
    # Strategy: region sizes and border lengths (8-neighbour cell pairs) are counted once;
    # merges update those counts in a union of dictionaries, and the image is relabelled once.
    n = topo.regions
    if n <= 1:
        return topo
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
    labels = np.where(lab >= 0, lut[np.maximum(lab, 0)], -1).astype(np.int32)
    kept = []
    for line in topo.lines:
        ra, rb = (int(lut[x]) for x in line.regions)
        if ra != rb:
            kept.append(replace(line, regions=(min(ra, rb), max(ra, rb))))
    return replace(topo, labels=labels, lines=kept)


def prune(topo: TopoMap, *, room_area: float = 4.0) -> TopoMap:
    """[Thr98] Table 3: merge adjacent regions while neither has more than two neighbours.

    The first such pair (smallest ids) is merged, into the smaller id, until none is left.
    Pairs joined by two or more lines are not merged (that would erase a cycle), and neither
    are two regions of at least ``room_area`` each: a critical line between two such
    regions is a door between two rooms (or a room and a corridor), and pruning never fuses
    them; it folds the small pieces (a stretch of passage between two lines, an alcove) into
    their neighbours.

    Parameters
    ----------
    topo : TopoMap
        Left unchanged.
    room_area : float
        m^2: two regions this large or larger are never merged (0: the paper's rule alone).

    Returns
    -------
    TopoMap
        The pruned copy: labels renumbered densely, lines that became internal dropped.
    """
    out = replace(topo, labels=topo.labels.copy(), lines=list(topo.lines))
    room_cells = room_area / topo.spec.resolution**2
    while True:
        nbrs = out.neighbours()
        sizes = np.bincount(out.labels[out.labels >= 0], minlength=out.regions)
        multiplicity: dict[tuple[int, int], int] = {}
        for e in out.edges:
            multiplicity[e] = multiplicity.get(e, 0) + 1
        pair = next(
            (
                (a, b)
                for (a, b), k in sorted(multiplicity.items())
                if k == 1
                and len(nbrs[a]) <= 2
                and len(nbrs[b]) <= 2
                and (room_area <= 0 or min(sizes[a], sizes[b]) < room_cells)
            ),
            None,
        )
        if pair is None:
            return out
        _relabel(out, pair[1], pair[0])


def _relabel(topo: TopoMap, old: int, new: int) -> None:
    """Merge region ``old`` into ``new`` in place, renumber densely, drop internal lines."""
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
