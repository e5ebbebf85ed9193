"""Topologies of procedural office floors against the truth the floors were drawn from.

:func:`thrunmap.sim.generator.office_plan` knows every room, door and corridor of a floor, so
the regions and critical lines that ``extract_topology`` finds on the floor's ground-truth
C-space (``reachable_free`` on ``world_grid_spec``) can be judged without a human looking at
pictures. The definitions, all in the world frame, metres (``r`` is the robot's radius, 0.25 m;
``T`` a wall's thickness; a line's *segment* is the straight segment between its two ``ends``,
the basis points' cell centres):

- **Door axis**: the segment through the middle of a door's gap, perpendicular to its wall,
  reaching ``T / 2 + r + 0.2`` m to either side of the wall's centre line (0.525 m for the
  0.15 m partitions). **Passage box**: the gap along the wall, widened by one cell at each
  end, times the same ``2 (T / 2 + r + 0.2)`` m across. A line is *at* a door when its segment
  crosses (or touches) the door axis and its critical point lies in the passage box. In the
  C-space a door is a channel ``gap - 2 r`` wide whose clearance is least, and constant,
  across the wall's thickness; a doorway line runs from jamb to jamb within a cell of that
  plateau, so it meets both conditions at any resolution up to 0.15 m with more than 0.2 m to
  spare across the wall, and a line anywhere else meets neither.
- **Room crossing**: a line's segment meets a room's rectangle (the faces of its walls)
  shrunk by 0.6 m on every side (:data:`ROOM_MARGIN`). A doorway line stays in the passage
  box, at most ``r + 0.2`` = 0.45 m beyond the face of the door's wall, and 0.6 m is that plus
  one cell at 0.15 m; anything deeper cuts through the room itself (furniture, corners).
- **Corridor cut**: a line's segment meets a corridor's long centre line (mid-width, along
  its long side), extended by half the corridor's width at both ends, so that a line across
  the mouth of a link corridor, where it joins a main corridor, counts too. A corridor has
  constant width and its junctions are no doorways: a correct topology never cuts it.
- **Regions against rooms**: truth labels on the free cells, one per room (the free cells
  whose centres lie in its rectangle) and one for the corridors together (all corridors of a
  floor join without a door, one piece of free space with no narrow place, which a correct
  topology keeps as one region); free cells in the door passages have no label. As in
  ``bench/bench_room_segmentation.py``: recall is the mean over truth labels of the largest
  overlap with a region over the label's cells, precision the mean over regions of the
  largest overlap with a truth label over all the region's cells. A region is *fused* when it
  holds more than half of the cells of two or more truth labels.
- **Built maps** (:func:`check_map`): a map's topology lies in the map's own frame; its lines'
  points and its cells' centres are laid into the world by the map frame's pose there (by the
  map's anchor, or by the fit of its trajectory onto the truth), and judged as above (no
  transforms).
- **Transforms**: the free mask rotated by 90, 180 and 270 degrees (``np.rot90``) and mirrored
  (``np.fliplr``, ``np.flipud``), on a grid of the transformed shape (same resolution, origin
  0). It *agrees* when it gives as many regions and lines as the original and its critical
  points, mapped back cell by cell, match the original's one to one within
  :data:`MATCH_CELLS` cells each (an assignment that first maximises the pairs within the
  tolerance, then minimises their total distance; the worst distance is reported).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from ..geometry import GridSpec, Pose
from ..sim.generator import OfficeDoor, OfficePlan
from ..sim.raster import reachable_free, world_grid_spec
from ..topology import CriticalLine, TopologyOptions, TopoMap, extract_topology

__all__ = [
    "DOOR_REACH",
    "MATCH_CELLS",
    "ROOM_MARGIN",
    "TRANSFORMS",
    "DoorZone",
    "FloorCheck",
    "TransformCheck",
    "check_floor",
    "check_map",
    "check_transform",
    "corridor_centre_line",
    "corridor_cuts",
    "door_zone",
    "fused_regions",
    "labels_at",
    "lines_at_door",
    "room_crossings",
    "room_scores",
    "segment_meets_rect",
    "segments_intersect",
    "shrink",
    "transform_mask",
    "truth_labels",
]

DOOR_REACH = 0.2  # m beyond the robot radius on each side of a door's wall
ROOM_MARGIN = 0.6  # m a room's rectangle is shrunk by before lines are tested against it
MATCH_CELLS = 1.5  # cells a transformed critical point may lie from the original one

Point = tuple[float, float]
Segment = tuple[Point, Point]
Rect = tuple[float, float, float, float]

TRANSFORMS: dict[str, Callable[[NDArray[np.generic]], NDArray[np.generic]]] = {
    "rot90": lambda a: np.rot90(a, 1),
    "rot180": lambda a: np.rot90(a, 2),
    "rot270": lambda a: np.rot90(a, 3),
    "fliplr": np.fliplr,
    "flipud": np.flipud,
}

_EPS = 1e-9


def _orient(p: Point, q: Point, s: Point) -> float:
    return (q[0] - p[0]) * (s[1] - p[1]) - (q[1] - p[1]) * (s[0] - p[0])


def _on_segment(p: Point, q: Point, s: Point) -> bool:
    return (
        abs(_orient(p, q, s)) <= _EPS
        and min(p[0], q[0]) - _EPS <= s[0] <= max(p[0], q[0]) + _EPS
        and min(p[1], q[1]) - _EPS <= s[1] <= max(p[1], q[1]) + _EPS
    )


def segments_intersect(a: Segment, b: Segment) -> bool:
    """Tell whether two closed segments share a point (touching counts).

    Parameters
    ----------
    a, b : ((float, float), (float, float))
        The segments' end points (x, y).

    Returns
    -------
    bool
        True when they cross, touch or overlap.
    """
    p1, p2 = a
    p3, p4 = b
    d1, d2 = _orient(p3, p4, p1), _orient(p3, p4, p2)
    d3, d4 = _orient(p1, p2, p3), _orient(p1, p2, p4)
    if ((d1 > _EPS and d2 < -_EPS) or (d1 < -_EPS and d2 > _EPS)) and (
        (d3 > _EPS and d4 < -_EPS) or (d3 < -_EPS and d4 > _EPS)
    ):
        return True
    return (
        _on_segment(p3, p4, p1)
        or _on_segment(p3, p4, p2)
        or _on_segment(p1, p2, p3)
        or _on_segment(p1, p2, p4)
    )


def segment_meets_rect(seg: Segment, rect: Rect | None) -> bool:
    """Tell whether a closed segment meets a closed axis-aligned rectangle.

    Parameters
    ----------
    seg : ((float, float), (float, float))
        The segment's end points (x, y).
    rect : (float, float, float, float) or None
        (xmin, ymin, xmax, ymax); None (an empty rectangle) meets nothing.

    Returns
    -------
    bool
        True when some point of the segment lies in the rectangle.
    """
    if rect is None:
        return False
    (x0, y0), (x1, y1) = seg
    xmin, ymin, xmax, ymax = rect
    t0, t1 = 0.0, 1.0
    dx, dy = x1 - x0, y1 - y0
    for p, q in ((-dx, x0 - xmin), (dx, xmax - x0), (-dy, y0 - ymin), (dy, ymax - y0)):
        if abs(p) <= _EPS:
            if q < -_EPS:
                return False
            continue
        t = q / p
        if p < 0:
            t0 = max(t0, t)
        else:
            t1 = min(t1, t)
        if t0 > t1 + _EPS:
            return False
    return True


def shrink(rect: Rect, margin: float) -> Rect | None:
    """Shrink a rectangle by ``margin`` on every side.

    Parameters
    ----------
    rect : (float, float, float, float)
        (xmin, ymin, xmax, ymax), metres.
    margin : float
        Metres taken off each side.

    Returns
    -------
    (float, float, float, float) or None
        The smaller rectangle; None when nothing is left.
    """
    out = (rect[0] + margin, rect[1] + margin, rect[2] - margin, rect[3] - margin)
    return out if out[0] <= out[2] and out[1] <= out[3] else None


def _segment(line: CriticalLine) -> Segment:
    (ax, ay), (bx, by) = line.ends
    return ((float(ax), float(ay)), (float(bx), float(by)))


@dataclass(frozen=True)
class DoorZone:
    """Where a door's critical line must lie (module docstring).

    Attributes
    ----------
    door : int
        Index of the door in its plan.
    room : int
        The room it belongs to.
    gap : ((float, float), (float, float))
        The gap's end points on the wall's centre line, metres.
    axis : ((float, float), (float, float))
        The door axis: through the gap's middle, perpendicular to the wall, metres.
    box : (float, float, float, float)
        The passage box (xmin, ymin, xmax, ymax), metres.
    """

    door: int
    room: int
    gap: Segment
    axis: Segment
    box: Rect


def door_zone(
    door: OfficeDoor, index: int, *, resolution: float, radius: float, reach: float = DOOR_REACH
) -> DoorZone:
    """Build a door's axis and passage box.

    Parameters
    ----------
    door : OfficeDoor
        The door, from an :class:`~thrunmap.sim.generator.OfficePlan`.
    index : int
        Its index in the plan.
    resolution : float
        Cell size, metres (the box is one cell longer than the gap at each end).
    radius : float
        The robot's radius, metres.
    reach : float
        Metres beyond ``radius`` the zone reaches past each face of the wall.

    Returns
    -------
    DoorZone
    """
    (ax, ay), (bx, by) = door.ends
    half = door.thickness / 2.0 + radius + reach
    mx, my = (ax + bx) / 2.0, (ay + by) / 2.0
    if abs(ay - by) < abs(ax - bx):  # a horizontal wall: the gap runs along x
        axis = ((mx, my - half), (mx, my + half))
        box = (min(ax, bx) - resolution, my - half, max(ax, bx) + resolution, my + half)
    else:
        axis = ((mx - half, my), (mx + half, my))
        box = (mx - half, min(ay, by) - resolution, mx + half, max(ay, by) + resolution)
    return DoorZone(index, door.room, ((ax, ay), (bx, by)), axis, box)


def lines_at_door(lines: Sequence[CriticalLine], zone: DoorZone) -> list[int]:
    """Find the lines at a door: segment across its axis, critical point in its box.

    Parameters
    ----------
    lines : sequence of CriticalLine
        A topology's lines, world frame.
    zone : DoorZone
        The door's zone.

    Returns
    -------
    list of int
        Indices into ``lines``.
    """
    x0, y0, x1, y1 = zone.box
    out = []
    for i, line in enumerate(lines):
        cx, cy = line.critical_point
        if x0 <= cx <= x1 and y0 <= cy <= y1 and segments_intersect(_segment(line), zone.axis):
            out.append(i)
    return out


def room_crossings(
    lines: Sequence[CriticalLine], rooms: Sequence[Rect], *, margin: float = ROOM_MARGIN
) -> list[tuple[int, int]]:
    """Find the lines whose segments meet a room's rectangle shrunk by ``margin``.

    Parameters
    ----------
    lines : sequence of CriticalLine
        A topology's lines, world frame.
    rooms : sequence of (float, float, float, float)
        The rooms' rectangles, metres.
    margin : float
        Metres each rectangle is shrunk by on every side.

    Returns
    -------
    list of (int, int)
        (line index, room index) pairs.
    """
    inner = [shrink(r, margin) for r in rooms]
    return [
        (i, k)
        for i, line in enumerate(lines)
        for k, rect in enumerate(inner)
        if segment_meets_rect(_segment(line), rect)
    ]


def corridor_centre_line(rect: Rect) -> Segment:
    """Return a corridor's long centre line, extended by half its width at both ends.

    Parameters
    ----------
    rect : (float, float, float, float)
        The corridor's rectangle (xmin, ymin, xmax, ymax), metres.

    Returns
    -------
    ((float, float), (float, float))
        The centre line's end points, metres.
    """
    xmin, ymin, xmax, ymax = rect
    if xmax - xmin >= ymax - ymin:
        half, y = (ymax - ymin) / 2.0, (ymin + ymax) / 2.0
        return ((xmin - half, y), (xmax + half, y))
    half, x = (xmax - xmin) / 2.0, (xmin + xmax) / 2.0
    return ((x, ymin - half), (x, ymax + half))


def corridor_cuts(
    lines: Sequence[CriticalLine], corridors: Sequence[Rect]
) -> list[tuple[int, int]]:
    """Find the lines whose segments meet a corridor's centre line.

    Parameters
    ----------
    lines : sequence of CriticalLine
        A topology's lines, world frame.
    corridors : sequence of (float, float, float, float)
        The corridors' rectangles, metres.

    Returns
    -------
    list of (int, int)
        (line index, corridor index) pairs.
    """
    centres = [corridor_centre_line(c) for c in corridors]
    return [
        (i, k)
        for i, line in enumerate(lines)
        for k, centre in enumerate(centres)
        if segments_intersect(_segment(line), centre)
    ]


def labels_at(
    plan: OfficePlan, x: NDArray[np.float64], y: NDArray[np.float64]
) -> NDArray[np.int32]:
    """Label points by the room (or the corridors) they lie in.

    Parameters
    ----------
    plan : OfficePlan
        The floor.
    x, y : ndarray of float64
        The points, world frame, metres (any shapes that broadcast together).

    Returns
    -------
    ndarray of int32
        Room k is label k, the corridors together ``len(plan.rooms)``; -1 elsewhere (in a
        wall or a door passage, outside the building). The broadcast shape of ``x`` and ``y``.
    """
    x, y = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
    out = np.full(x.shape, -1, dtype=np.int32)
    n = len(plan.rooms)
    for label, rect in [*enumerate(plan.rooms), *((n, c) for c in plan.corridors)]:
        xmin, ymin, xmax, ymax = rect
        out[(x >= xmin) & (x <= xmax) & (y >= ymin) & (y <= ymax)] = label
    return out


def truth_labels(plan: OfficePlan, spec: GridSpec, free: NDArray[np.bool_]) -> NDArray[np.int32]:
    """Label the free cells by the room (or the corridors) their centres lie in.

    Parameters
    ----------
    plan : OfficePlan
        The floor.
    spec : GridSpec
        The grid, world frame.
    free : (rows, cols) ndarray of bool
        Its free cells.

    Returns
    -------
    (rows, cols) ndarray of int32
        Room k is label k, the corridors together ``len(plan.rooms)``; -1 elsewhere (not free,
        or in a door passage).
    """
    xs = spec.xs_of_cols(np.arange(spec.cols))
    ys = spec.ys_of_rows(np.arange(spec.rows))
    out = labels_at(plan, xs[None, :], ys[:, None])
    out[~free] = -1
    return out


def _overlaps(regions: NDArray[np.int32], truth: NDArray[np.int32]) -> NDArray[np.int64]:
    n_r = int(regions.max()) + 1 if regions.size else 0
    n_t = int(truth.max()) + 1 if truth.size else 0
    both = (regions >= 0) & (truth >= 0)
    flat = regions[both].astype(np.int64) * max(n_t, 1) + truth[both]
    return np.bincount(flat, minlength=n_r * n_t).reshape(n_r, n_t)


def room_scores(regions: NDArray[np.int32], truth: NDArray[np.int32]) -> tuple[float, float]:
    """Score regions against truth labels (recall, precision; module docstring).

    Parameters
    ----------
    regions : (rows, cols) ndarray of int32
        Region id per cell, -1 outside free space.
    truth : (rows, cols) ndarray of int32
        Truth label per cell (:func:`truth_labels`), -1 where none.

    Returns
    -------
    (float, float)
        Recall (mean over truth labels) and precision (mean over regions), in [0, 1].
    """
    overlap = _overlaps(regions, truth)
    n_r, n_t = overlap.shape
    t_sizes = np.bincount(truth[truth >= 0], minlength=n_t)
    r_sizes = np.bincount(regions[regions >= 0], minlength=n_r)
    t_keep, r_keep = t_sizes > 0, r_sizes > 0
    # No truth label among the cells (a map laid beside its floor) or no region: 0, not NaN.
    recall = (
        float(np.mean(overlap.max(axis=0)[t_keep] / t_sizes[t_keep]))
        if n_r and t_keep.any()
        else 0.0
    )
    precision = (
        float(np.mean(overlap.max(axis=1)[r_keep] / r_sizes[r_keep]))
        if n_t and r_keep.any()
        else 0.0
    )
    return recall, precision


def fused_regions(
    regions: NDArray[np.int32], truth: NDArray[np.int32]
) -> list[tuple[int, tuple[int, ...]]]:
    """Find the regions that hold more than half of two or more truth labels.

    Parameters
    ----------
    regions : (rows, cols) ndarray of int32
        Region id per cell, -1 outside free space.
    truth : (rows, cols) ndarray of int32
        Truth label per cell, -1 where none.

    Returns
    -------
    list of (int, tuple of int)
        Per fused region, its id and the labels it holds most of.
    """
    overlap = _overlaps(regions, truth)
    t_sizes = np.bincount(truth[truth >= 0], minlength=overlap.shape[1])
    most = overlap * 2 > t_sizes[None, :]
    return [
        (int(r), tuple(int(t) for t in np.flatnonzero(most[r])))
        for r in range(overlap.shape[0])
        if most[r].sum() >= 2
    ]


def transform_mask(
    free: NDArray[np.bool_], name: str
) -> tuple[NDArray[np.bool_], NDArray[np.intp], NDArray[np.intp]]:
    """Transform a mask, with the map from the transformed cells back to the original ones.

    Parameters
    ----------
    free : (rows, cols) ndarray of bool
        The mask.
    name : str
        A key of :data:`TRANSFORMS`.

    Returns
    -------
    (ndarray of bool, ndarray of intp, ndarray of intp)
        The transformed mask, and per transformed cell the original cell's row and column.
    """
    fn = TRANSFORMS[name]
    index = np.indices(free.shape)
    rows, cols = index[0], index[1]
    return (
        np.ascontiguousarray(fn(free)).astype(bool),
        np.ascontiguousarray(fn(rows)).astype(np.intp),
        np.ascontiguousarray(fn(cols)).astype(np.intp),
    )


@dataclass(frozen=True)
class TransformCheck:
    """A topology of a transformed mask against the original's (module docstring).

    Attributes
    ----------
    name : str
        The transform (a key of :data:`TRANSFORMS`).
    regions, lines : int
        Regions and lines of the transformed mask's topology.
    worst_cells : float
        The largest distance, cells, between critical points matched within
        :data:`MATCH_CELLS` (0 with none).
    unmatched : int
        Critical points of either topology left without a partner (the count difference).
    agrees : bool
        Same regions as the original, and its critical points and the original's matched one
        to one within :data:`MATCH_CELLS` (so as many lines too).
    missing : tuple of (float, float)
        The original's critical points (x, y), metres, with no partner within
        :data:`MATCH_CELLS`.
    extra : tuple of (float, float)
        The transformed topology's critical points mapped back (x, y), metres, likewise.
    """

    name: str
    regions: int
    lines: int
    worst_cells: float
    unmatched: int
    agrees: bool
    missing: tuple[Point, ...] = ()
    extra: tuple[Point, ...] = ()


def check_transform(
    topo: TopoMap, name: str, *, options: TopologyOptions | None = None
) -> TransformCheck:
    """Extract the topology of a transformed mask and match it to ``topo``.

    Parameters
    ----------
    topo : TopoMap
        The original topology.
    name : str
        A key of :data:`TRANSFORMS`.
    options : TopologyOptions, optional
        Extraction options (the defaults without).

    Returns
    -------
    TransformCheck
    """
    from scipy.optimize import linear_sum_assignment

    mask, back_r, back_c = transform_mask(topo.free, name)
    spec = GridSpec(topo.spec.resolution, 0.0, 0.0, mask.shape[0], mask.shape[1])
    other = extract_topology(mask, spec, options=options)
    ours = np.array([line.cell for line in topo.lines], dtype=float).reshape(-1, 2)
    theirs = np.array(
        [(back_r[line.cell], back_c[line.cell]) for line in other.lines], dtype=float
    ).reshape(-1, 2)
    worst = 0.0
    ours_ok = np.zeros(len(ours), dtype=bool)
    theirs_ok = np.zeros(len(theirs), dtype=bool)
    if len(ours) and len(theirs):
        cost = np.hypot(
            ours[:, None, 0] - theirs[None, :, 0], ours[:, None, 1] - theirs[None, :, 1]
        )
        # pairs beyond the tolerance cost more than all close pairs together: the assignment
        # matches as many points within MATCH_CELLS as can be, and among those the nearest
        capped = np.where(cost <= MATCH_CELLS, cost, 1e6)
        r_idx, c_idx = linear_sum_assignment(capped)
        close = cost[r_idx, c_idx] <= MATCH_CELLS
        ours_ok[r_idx[close]] = True
        theirs_ok[c_idx[close]] = True
        worst = float(cost[r_idx[close], c_idx[close]].max()) if close.any() else 0.0
    unmatched = abs(len(ours) - len(theirs))
    agrees = other.regions == topo.regions and bool(ours_ok.all() and theirs_ok.all())

    def points(cells: NDArray[np.float64]) -> tuple[Point, ...]:
        return tuple(topo.spec.point_from_cell(int(r), int(c)) for r, c in cells)

    return TransformCheck(
        name,
        other.regions,
        len(other.lines),
        worst,
        unmatched,
        agrees,
        points(ours[~ours_ok]),
        points(theirs[~theirs_ok]),
    )


@dataclass(frozen=True)
class FloorCheck:
    """A floor's topology against its truth at one resolution (module docstring).

    Attributes
    ----------
    name : str
        The world's name (``office:SEED``).
    resolution : float
        Cell size, metres.
    plan : OfficePlan
        The floor.
    topo : TopoMap
        The topology of its ground-truth C-space.
    truth : (rows, cols) ndarray of int32
        The truth labels (:func:`truth_labels`).
    zones : tuple of DoorZone
        Per door, its zone.
    door_lines : tuple of tuple of int
        Per door, the indices of the lines at it.
    room_crossings : tuple of (int, int)
        (line, room) pairs of lines crossing a room's interior.
    corridor_cuts : tuple of (int, int)
        (line, corridor) pairs of lines cutting a corridor.
    recall, precision : float
        The regions against the truth labels.
    fused : tuple of (int, tuple of int)
        Regions holding most of two or more truth labels.
    transforms : tuple of TransformCheck
        The transforms checked.
    seconds : float
        Time of the extraction on the original mask.
    """

    name: str
    resolution: float
    plan: OfficePlan = field(repr=False)
    topo: TopoMap = field(repr=False)
    truth: NDArray[np.int32] = field(repr=False)
    zones: tuple[DoorZone, ...] = field(repr=False)
    door_lines: tuple[tuple[int, ...], ...]
    room_crossings: tuple[tuple[int, int], ...]
    corridor_cuts: tuple[tuple[int, int], ...]
    recall: float
    precision: float
    fused: tuple[tuple[int, tuple[int, ...]], ...]
    transforms: tuple[TransformCheck, ...]
    seconds: float

    @property
    def doors(self) -> int:
        """Number of doors."""
        return len(self.door_lines)

    @property
    def doors_found(self) -> int:
        """Doors with exactly one line at them."""
        return sum(len(d) == 1 for d in self.door_lines)

    @property
    def doors_multiple(self) -> int:
        """Doors with two or more lines at them."""
        return sum(len(d) >= 2 for d in self.door_lines)

    @property
    def transforms_agree(self) -> bool:
        """Whether every checked transform agrees."""
        return all(t.agrees for t in self.transforms)

    def where(self) -> str:
        """Name the floor and resolution, for messages."""
        return f"{self.name} at {self.resolution:.2f} m"

    def describe_line(self, i: int) -> str:
        """Describe line ``i`` (critical point, ends, width), metres."""
        line = self.topo.lines[i]
        (ax, ay), (bx, by) = line.ends
        cx, cy = line.critical_point
        return (
            f"line {i} at ({cx:.2f}, {cy:.2f}) from ({ax:.2f}, {ay:.2f}) to ({bx:.2f}, {by:.2f}), "
            f"{line.width:.2f} m wide, regions {line.regions}"
        )

    def describe_door(self, k: int) -> str:
        """Describe door ``k``, its lines, or the nearest line when it has none."""
        zone = self.zones[k]
        (ax, ay), (bx, by) = zone.gap
        text = f"door {k} of room {zone.room}, gap ({ax:.2f}, {ay:.2f})-({bx:.2f}, {by:.2f})"
        found = self.door_lines[k]
        if found:
            return text + ": " + "; ".join(self.describe_line(i) for i in found)
        if not self.topo.lines:
            return text + ": no line (the topology has none)"
        mx, my = (ax + bx) / 2, (ay + by) / 2
        dist = [
            np.hypot(ln.critical_point[0] - mx, ln.critical_point[1] - my) for ln in self.topo.lines
        ]
        i = int(np.argmin(dist))
        return text + f": no line; nearest {self.describe_line(i)}, {dist[i]:.2f} m away"

    def door_problems(self) -> list[str]:
        """List the doors without exactly one line (check a), one line each."""
        return [
            f"{self.where()}: {self.describe_door(k)}"
            for k, d in enumerate(self.door_lines)
            if len(d) != 1
        ]

    def crossing_problems(self) -> list[str]:
        """List the lines across a room's interior or a corridor (check b), one line each."""
        out = [
            f"{self.where()}: {self.describe_line(i)} crosses room {k} "
            f"{self.plan.rooms[k]} (shrunk by {ROOM_MARGIN} m)"
            for i, k in self.room_crossings
        ]
        out += [
            f"{self.where()}: {self.describe_line(i)} cuts corridor {k} {self.plan.corridors[k]}"
            for i, k in self.corridor_cuts
        ]
        return out

    def transform_problems(self) -> list[str]:
        """List the transforms that disagree (check c), one line each."""
        return [
            f"{self.where()}: {t.name} gives {t.regions} regions and {t.lines} lines "
            f"(original {self.topo.regions} and {len(self.topo.lines)}), worst critical point "
            f"{t.worst_cells:.2f} cells away among the matched ones"
            + "".join(f"; no partner for ({x:.2f}, {y:.2f})" for x, y in t.missing)
            + "".join(f"; extra line at ({x:.2f}, {y:.2f})" for x, y in t.extra)
            for t in self.transforms
            if not t.agrees
        ]

    def fusion_problems(
        self, fused: Sequence[tuple[int, tuple[int, ...]]] | None = None
    ) -> list[str]:
        """List the fused regions (check d), one line each.

        Parameters
        ----------
        fused : sequence of (int, tuple of int), optional
            Fused regions of another labelling of the same floor (a pruned one, from
            :func:`fused_regions`); this check's own without.

        Returns
        -------
        list of str
        """
        n = len(self.plan.rooms)
        return [
            f"{self.where()}: region {r} holds most of "
            + ", ".join("the corridors" if t == n else f"room {t} {self.plan.rooms[t]}" for t in ts)
            for r, ts in (self.fused if fused is None else fused)
        ]

    def problems(self) -> list[str]:
        """List every failed check a-d of the module docstring, one line each."""
        return (
            self.door_problems()
            + self.crossing_problems()
            + self.transform_problems()
            + self.fusion_problems()
        )


def _judge(
    plan: OfficePlan,
    topo: TopoMap,
    lines: Sequence[CriticalLine],
    truth: NDArray[np.int32],
    *,
    name: str,
    checks: tuple[TransformCheck, ...],
    seconds: float,
) -> FloorCheck:
    """Check a topology, its lines in the world frame, against the floor's plan (checks a-d)."""
    resolution = topo.spec.resolution
    zones = tuple(
        door_zone(d, k, resolution=resolution, radius=plan.world.robot_radius)
        for k, d in enumerate(plan.doors)
    )
    recall, precision = room_scores(topo.labels, truth)
    return FloorCheck(
        name=name,
        resolution=resolution,
        plan=plan,
        topo=replace(topo, lines=list(lines)),
        truth=truth,
        zones=zones,
        door_lines=tuple(tuple(lines_at_door(lines, z)) for z in zones),
        room_crossings=tuple(room_crossings(lines, plan.rooms)),
        corridor_cuts=tuple(corridor_cuts(lines, plan.corridors)),
        recall=recall,
        precision=precision,
        fused=tuple(fused_regions(topo.labels, truth)),
        transforms=checks,
        seconds=seconds,
    )


def check_floor(
    plan: OfficePlan,
    resolution: float,
    *,
    options: TopologyOptions | None = None,
    transforms: Sequence[str] = tuple(TRANSFORMS),
) -> FloorCheck:
    """Extract the topology of a floor's ground-truth C-space and check it against the plan.

    Parameters
    ----------
    plan : OfficePlan
        The floor (:func:`~thrunmap.sim.generator.office_plan`).
    resolution : float
        Cell size, metres.
    options : TopologyOptions, optional
        Extraction options (the defaults without).
    transforms : sequence of str
        Keys of :data:`TRANSFORMS` to check (none: an empty sequence).

    Returns
    -------
    FloorCheck
    """
    world = plan.world
    spec = world_grid_spec(world, resolution)
    free = reachable_free(world, spec)
    t0 = time.perf_counter()
    topo = extract_topology(free, spec, options=options)
    seconds = time.perf_counter() - t0
    return _judge(
        plan,
        topo,
        topo.lines,
        truth_labels(plan, spec, free),
        name=world.name,
        checks=tuple(check_transform(topo, name, options=options) for name in transforms),
        seconds=seconds,
    )


def check_map(plan: OfficePlan, topo: TopoMap, map_to_world: Pose) -> FloorCheck:
    """Check the topology of a map built of a floor against the floor's plan.

    The map's topology (``extract_topology`` of its free cells, in the map's own frame) is
    laid into the world by ``map_to_world``: its lines' points for the door, room and
    corridor checks, its cells' centres for the truth labels (the rooms their centres fall
    in). A map localized from sonar is placed by its anchor
    (:func:`~thrunmap.evaluation.scoring.anchored_map_to_world`) or by the fit of its
    trajectory (:func:`~thrunmap.evaluation.scoring.aligned_map_to_world`), which takes the
    frame's error out and leaves the map's own shape to judge. No transforms are checked.

    Parameters
    ----------
    plan : OfficePlan
        The floor the map was made in.
    topo : TopoMap
        The map's topology, map frame.
    map_to_world : Pose
        The map frame in the world frame.

    Returns
    -------
    FloorCheck
        Its ``topo`` holds the lines in the world frame (its grid and labels stay the map's),
        ``truth`` the labels of the map's cells.
    """
    c, s = math.cos(map_to_world.theta), math.sin(map_to_world.theta)

    def place(p: tuple[float, float]) -> Point:
        x, y = p
        return (map_to_world.x + c * x - s * y, map_to_world.y + s * x + c * y)

    lines = [
        replace(
            line,
            critical_point=place(line.critical_point),
            ends=(place(line.ends[0]), place(line.ends[1])),
        )
        for line in topo.lines
    ]
    spec = topo.spec
    rows, cols = np.indices(spec.shape)
    mx, my = spec.xs_of_cols(cols), spec.ys_of_rows(rows)
    truth = labels_at(plan, map_to_world.x + c * mx - s * my, map_to_world.y + s * mx + c * my)
    truth[~topo.free] = -1
    return _judge(plan, topo, lines, truth, name=f"{plan.world.name} (map)", checks=(), seconds=0.0)
