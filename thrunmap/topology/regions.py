"""Regions of free space between the critical lines, and the whole extraction.

[Thr98] section 3.1: :func:`extract_topology` runs the Voronoi diagram, the critical points
and lines, the labelling of regions and the merging of small ones.

Everything works on a boolean free-space mask (True = free) at a given resolution; thresholding
a probabilistic map, or reading a map_server map or an image, happens before.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from ..errors import ThrunmapError
from ..geometry import GridSpec
from .critical import LineCells, critical_lines, critical_points
from .graph import CriticalLine, TopoMap
from .pruning import merge_small_regions
from .voronoi import bisector_cells, branch_cells, clean_diagram, distance_and_basis

__all__ = [
    "TopologyError",
    "TopologyOptions",
    "extract_topology",
    "find_lines",
    "label_regions",
]

_FOUR = ndimage.generate_binary_structure(2, 1)


class TopologyError(ThrunmapError):
    """A map cannot be turned into a topology (no free space, not a map)."""


@dataclass(frozen=True)
class TopologyOptions:
    """The choices the paper leaves implicit (docs/topology.md).

    ``basis_separation`` (cells) and ``min_angle_deg``: a free cell is on the Voronoi diagram
    when a 4-neighbour's nearest obstacle cell lies at least ``basis_separation`` cells from its
    own; only cells whose two basis points are seen at least ``min_angle_deg`` apart (on
    opposite sides, not in the corner of a room) can be critical points. ``min_depth`` (m)
    and ``min_rise`` (a fraction): a critical point is the narrowest cell of a passage, the
    piece of the diagram around it narrower than its clearance c plus
    ``max(min_depth, min_rise * c)``, and the diagram must leave that passage on two sides (a
    corridor of even width, or one whose sides open into doors, has none). ``spur_length``
    (m): diagram branches with a dead end shorter than this are dropped first.
    ``min_region_area`` (m^2): smaller regions are merged into the neighbour they share the
    longest border with. ``max_width`` (m): passages wider than this (a clearance of half of
    it) get no line: openings that wide are no doorways. ``room_area`` (m^2): pruning never
    merges two regions of at least this area (rooms). ``min_width`` (m): a passage whose
    line crosses fewer free cells than this is closed (a gap in a wall of a built map, not a
    way through; on a C-space map no real doorway is that narrow).
    """

    basis_separation: float = 2.0
    min_angle_deg: float = 120.0
    min_depth: float = 0.1
    min_rise: float = 0.4
    spur_length: float = 0.5
    min_region_area: float = 2.0
    max_width: float = 3.0
    room_area: float = 4.0
    min_width: float = 0.2


def extract_topology(
    free: NDArray[np.bool_],
    spec: GridSpec | float,
    *,
    options: TopologyOptions | None = None,
    largest_only: bool = False,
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
    largest_only : bool
        Keep only the largest 4-connected part of free space, after closing the passages
        narrower than ``min_width`` (the rest becomes occupied in the result).

    Returns
    -------
    TopoMap
        Its ``free`` is ``free`` less the passages closed and, with ``largest_only``, the
        parts cut off.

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
    if not free.any():
        raise TopologyError(
            "The map has no free space (after thresholding); check --threshold "
            "or the image's free level."
        )
    # Strategy: everything runs on the bounding box of free space plus one occupied cell all
    # round (the rest of a map is occupied or unknown and changes nothing), then goes back
    # into the whole grid. Passages narrower than min_width (a gap in a wall of a map built
    # from sonar) are closed: their line's cells become occupied, and with largest_only the
    # parts they cut off go.
    if largest_only:
        free = _largest_part(free)
    return _extract(free, spec, opt, largest_only=largest_only)


def _largest_part(free: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """Return the largest 4-connected part of free space (ties: the first found)."""
    labels, n = ndimage.label(free, structure=_FOUR)
    if n <= 1:
        return free
    sizes = np.bincount(labels.ravel())[1:]
    return np.asarray(labels == 1 + int(np.argmax(sizes)))


def _extract(
    free: NDArray[np.bool_], spec: GridSpec, opt: TopologyOptions, *, largest_only: bool
) -> TopoMap:
    """Run the extraction of :func:`extract_topology` on the bounding box of ``free``."""
    resolution = spec.resolution
    rr, cc = np.nonzero(free)
    r0, r1 = max(int(rr.min()) - 1, 0), min(int(rr.max()) + 2, free.shape[0])
    c0, c1 = max(int(cc.min()) - 1, 0), min(int(cc.max()) + 2, free.shape[1])
    sub = free[r0:r1, c0:c1]
    sub_spec = GridSpec(
        resolution,
        spec.origin_x + c0 * resolution,
        spec.origin_y + r0 * resolution,
        r1 - r0,
        c1 - c0,
    )
    dist, idx = distance_and_basis(sub)
    full = branch_cells(sub, dist, idx, basis_separation=opt.basis_separation)
    diagram = clean_diagram(full, max(1, round(opt.spur_length / resolution)), dist)
    opposite = diagram & bisector_cells(
        sub, dist, idx, basis_separation=opt.basis_separation, min_angle_deg=opt.min_angle_deg
    )
    _, cut, raw_lines = find_lines(sub, diagram, opposite, dist, idx, resolution, opt)
    narrow = [len(line.rows) * resolution < opt.min_width - 1e-9 for line in raw_lines]
    closed = np.zeros(sub.shape, dtype=bool)
    for line, is_narrow in zip(raw_lines, narrow, strict=True):
        if is_narrow:
            closed[line.rows, line.cols] = True
    if closed.any():
        sub = sub & ~closed
        cut &= ~closed
        raw_lines = [
            line for line, is_narrow in zip(raw_lines, narrow, strict=True) if not is_narrow
        ]
        if largest_only:
            kept = _largest_part(sub)
            cut &= kept
            raw_lines = [line for line in raw_lines if kept[line.rows, line.cols].all()]
            sub = kept
    sub_labels, lines = label_regions(sub, cut, raw_lines, sub_spec)
    labels = np.full(free.shape, -1, dtype=np.int32)
    labels[r0:r1, c0:c1] = sub_labels
    whole_free = np.zeros(free.shape, dtype=bool)
    whole_free[r0:r1, c0:c1] = sub
    whole_diagram = np.zeros(free.shape, dtype=bool)
    whole_diagram[r0:r1, c0:c1] = diagram & sub
    clearance = np.zeros(free.shape)
    clearance[r0:r1, c0:c1] = dist * resolution
    lines = [_shifted(line, r0, c0) for line in lines]
    points = [(line.point[0] + r0, line.point[1] + c0) for line in raw_lines]
    topo = TopoMap(whole_free, spec, labels, lines, whole_diagram, points, clearance)
    return merge_small_regions(topo, min_cells=opt.min_region_area / resolution**2)


def find_lines(
    free: NDArray[np.bool_],
    diagram: NDArray[np.bool_],
    opposite: NDArray[np.bool_],
    clearance: NDArray[np.float64],
    basis: NDArray[np.int64],
    resolution: float,
    options: TopologyOptions,
) -> tuple[list[tuple[int, int]], NDArray[np.bool_], list[LineCells]]:
    """Find a diagram's critical points and draw their lines, with ``options`` in metres.

    Parameters
    ----------
    free : (rows, cols) ndarray of bool
        True = free.
    diagram, opposite : (rows, cols) ndarray of bool
        The cleaned diagram, and its cells with basis points on opposite sides.
    clearance, basis : ndarray
        As :func:`~thrunmap.topology.voronoi.distance_and_basis` returns them.
    resolution : float
        m/cell.
    options : TopologyOptions
        The extraction's options.

    Returns
    -------
    points : list of (int, int)
        The critical points the sweep chose (:func:`~thrunmap.topology.critical_points`).
    cut : (rows, cols) ndarray of bool
        The free cells on any line.
    lines : list of LineCells
        One per point (:func:`~thrunmap.topology.critical_lines`).
    """
    points = critical_points(
        diagram,
        opposite,
        clearance,
        max_clearance=options.max_width / resolution / 2.0,
        min_depth=options.min_depth / resolution,
        min_rise=options.min_rise,
        free=free,
        basis=basis,
    )
    cut, lines = critical_lines(
        free,
        basis,
        points,
        resolution=resolution,
        diagram=diagram,
        max_length=[2.0 * (1.0 + options.min_rise) * clearance[p] + 2.0 for p in points],
    )
    return points, cut, lines


def _shifted(line: CriticalLine, dr: int, dc: int) -> CriticalLine:
    """Return a line whose cells are moved by (dr, dc) (its metres stay)."""
    (r, c), (b1, b2) = line.cell, line.end_cells
    return replace(
        line,
        cell=(r + dr, c + dc),
        end_cells=((b1[0] + dr, b1[1] + dc), (b2[0] + dr, b2[1] + dc)),
    )


def label_regions(
    free: NDArray[np.bool_], cut: NDArray[np.bool_], lines: list[LineCells], spec: GridSpec
) -> tuple[NDArray[np.int32], list[CriticalLine]]:
    """Label the regions between the critical lines ([Thr98] section 3.1).

    Also find the two regions each line separates.

    The regions are the 4-connected components of free space minus the line cells; a line
    separates the two regions with the most cells 4-beside it (ties: the smaller id) and is
    dropped when fewer than two regions touch it. Each cell of a line then goes to the
    region on its side of the straight line between the line's two ends (cells whose centre
    lies on it: to the smaller id), so that both regions end in a straight digital edge and
    a shortest path between two cells of one region never gains by crossing the line and
    coming back (docs/topology.md). Line cells left over (lines that separate nothing) go to
    a 4-neighbouring region, the smallest id first.

    Parameters
    ----------
    free : (rows, cols) ndarray of bool
        True = free.
    cut : (rows, cols) ndarray of bool
        The free cells on any line, as :func:`~thrunmap.topology.critical.critical_lines`
        returns them.
    lines : list of LineCells
        The lines, in cells.
    spec : GridSpec
        The grid's geometry (metres, world frame), for the lines' points.

    Returns
    -------
    labels : (rows, cols) ndarray of int32
        Region id per free cell, dense from 0 in row-major order of first cells; -1 elsewhere.
    critical_lines : list of CriticalLine
        The lines that separate two regions, in input order, their points at cell centres in
        metres.
    """
    rows, cols = free.shape
    labels = np.asarray(ndimage.label(free & ~cut, structure=_FOUR)[0], dtype=np.int32) - 1
    out: list[CriticalLine] = []  # labels: -1 where not free or on a line
    sides: list[tuple[LineCells, int, int]] = []
    for line in lines:
        lr, lc = line.rows, line.cols
        if len(lr) == 0:
            continue
        # The cells 4-beside the line (each once), free and on no line.
        nr = np.concatenate([lr - 1, lr + 1, lr, lr])
        nc = np.concatenate([lc, lc, lc - 1, lc + 1])
        ok = (nr >= 0) & (nr < rows) & (nc >= 0) & (nc < cols)
        flat = np.unique(nr[ok] * cols + nc[ok])
        ring_r, ring_c = np.divmod(flat, cols)
        keep = free[ring_r, ring_c] & ~cut[ring_r, ring_c]
        found, counts = np.unique(labels[ring_r[keep], ring_c[keep]], return_counts=True)
        touching = [(int(k), int(v)) for k, v in zip(found, counts, strict=True) if k >= 0]
        if len(touching) < 2:
            continue  # the line separates nothing
        touching.sort(key=lambda kv: (-kv[1], kv[0]))
        a, b = sorted((touching[0][0], touching[1][0]))
        out.append(_public_line(line, (a, b), spec))
        sides.append((line, a, b))
    filled = labels.copy()
    for line, a, b in sides:
        _split_line(filled, labels, line, a, b)
    return _fill_rest(filled, free), out


def _split_line(
    filled: NDArray[np.int32], labels: NDArray[np.int32], line: LineCells, a: int, b: int
) -> None:
    """Give a line's cells to region ``a`` or ``b`` by their side of the line, in place."""
    (r0, c0), (r1, c1) = line.ends
    nr, nc = c1 - c0, -(r1 - r0)  # a normal of the line
    rows, cols = labels.shape
    # Which side a lies on: the mean side of a's cells 4-beside the line.
    side = (line.rows - r0) * nr + (line.cols - c0) * nc
    votes = 0.0
    for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
        rr, cc = line.rows + dr, line.cols + dc
        ok = (rr >= 0) & (rr < rows) & (cc >= 0) & (cc < cols)
        rr, cc = rr[ok], cc[ok]
        s = (rr - r0) * nr + (cc - c0) * nc
        lab = labels[rr, cc]
        votes += float(np.sum(np.sign(s[lab == a]))) - float(np.sum(np.sign(s[lab == b])))
    sign_a = 1.0 if votes >= 0 else -1.0
    todo = filled[line.rows, line.cols] < 0  # a cell on two lines keeps its first region
    to_a = np.where(side * sign_a > 0, True, np.where(side * sign_a < 0, False, a < b))
    filled[line.rows[todo], line.cols[todo]] = np.where(to_a[todo], a, b).astype(np.int32)


def _fill_rest(labels: NDArray[np.int32], free: NDArray[np.bool_]) -> NDArray[np.int32]:
    """Give every free cell still without a region the smallest 4-neighbouring region."""
    out = labels.copy()
    while True:
        todo = free & (out < 0)
        if not todo.any() or not (out >= 0).any():
            return out
        big = np.iinfo(np.int32).max
        pad = np.pad(np.where(out >= 0, out, big), 1, constant_values=big)
        best = np.minimum.reduce([pad[:-2, 1:-1], pad[2:, 1:-1], pad[1:-1, :-2], pad[1:-1, 2:]])
        take = todo & (best < big)
        if not take.any():
            return out  # free cells cut off from every region (none in practice)
        out[take] = best[take]


def _public_line(line: LineCells, regions: tuple[int, int], spec: GridSpec) -> CriticalLine:
    """Return a line in cells as a CriticalLine, its points at cell centres in metres."""
    (r, c), (b1, b2) = line.point, line.ends
    return CriticalLine(
        regions=(regions[0], regions[1]),
        cell=(r, c),
        end_cells=(b1, b2),
        critical_point=spec.point_from_cell(r, c),
        ends=(spec.point_from_cell(*b1), spec.point_from_cell(*b2)),
        width=line.width,
    )
