"""Regions of free space between the critical lines, and the whole extraction.

[Thr98] section 3.1: :func:`extract_topology` runs the Voronoi diagram, the critical points
and lines, the labelling of regions and the merging of small ones.

Everything works on a boolean free-space mask (True = free) at a given resolution; thresholding
a probabilistic map, or reading a map_server map or an image, happens before.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from ..errors import ThrunmapError
from ..geometry import GridSpec
from .critical import LineCells, critical_lines, critical_points
from .graph import CriticalLine, TopoMap
from .pruning import merge_small_regions
from .voronoi import drop_spurs, voronoi

__all__ = ["TopologyError", "TopologyOptions", "extract_topology", "label_regions"]

_FOUR = ndimage.generate_binary_structure(2, 1)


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
    diagram = drop_spurs(diagram, max(1, round(opt.spur_length / resolution)))
    opposite, _, _ = voronoi(
        free, basis_separation=opt.basis_separation, min_angle_deg=opt.min_angle_deg
    )
    opposite &= diagram
    chosen = critical_points(
        diagram,
        opposite,
        dist,
        steps=max(1, round(opt.epsilon / resolution)),
        max_clearance=opt.max_width / resolution / 2.0,
        min_depth=opt.min_depth / resolution,
        min_separation=opt.min_separation / resolution,
    )
    cut, raw_lines = critical_lines(free, idx, chosen, resolution=resolution)
    labels, lines = label_regions(free, cut, raw_lines, spec)
    topo = TopoMap(free, spec, labels, lines, diagram, chosen, dist * resolution)
    return merge_small_regions(topo, min_cells=opt.min_region_area / resolution**2)


def label_regions(
    free: NDArray[np.bool_], cut: NDArray[np.bool_], lines: list[LineCells], spec: GridSpec
) -> tuple[NDArray[np.int32], list[CriticalLine]]:
    """Label the regions between the critical lines ([Thr98] section 3.1).

    Also find the two regions each line separates.

    The regions are the 4-connected components of free space minus the line cells; a line
    separates the two regions with the most cells 4-beside it (ties: the smaller id) and is
    dropped when fewer than two regions touch it. Then each line cell goes to the nearest
    region.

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
    for line in lines:
        lr, lc = line.rows, line.cols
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
        out.append(_public_line(line, (a, b), spec))
    return _fill_lines(labels, free), out


def _fill_lines(labels: NDArray[np.int32], free: NDArray[np.bool_]) -> NDArray[np.int32]:
    """Give the free cells of critical lines to the nearest region."""
    unlabelled = free & (labels < 0)
    if not unlabelled.any() or not (labels >= 0).any():
        return labels
    _, (ir, ic) = ndimage.distance_transform_edt(labels < 0, return_indices=True)
    out = labels.copy()
    out[unlabelled] = labels[ir[unlabelled], ic[unlabelled]]
    return out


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
