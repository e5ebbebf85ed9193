"""Draw the pictures of docs/topology.md: each decision of extract-topology on an office floor.

Every picture is made from the ground-truth C-space of a procedural office floor
(:func:`thrunmap.sim.generator.office_plan`, ``reachable_free`` on ``world_grid_spec`` at
0.10 m, robot radius 0.25 m), cut to the bounding box of its free space plus one occupied
cell all round (as ``extract_topology`` cuts it), with the default options. The
intermediate steps (the distance transform, the two diagrams, the critical points and lines)
are recomputed here with the functions the extraction calls, in the order it calls them,
and checked against ``extract_topology``'s own result. North is up; one grid cell is a
square of ``k`` pixels.

Pictures (PNG, in ``--out``):

``topology_passage.png``
    A doorway's passage: the diagram, the passage (the diagram cells around the door's
    minimum of clearance below its rise level), its narrowest cells, the cells where it
    leaves the passage, the critical point and the critical line.
``topology_comb.png``
    A door in a wall at 30 degrees to the grid: the plain bisector rule grows a comb of
    branches along the staircase wall; ``branch_cells`` does not.
``topology_transforms.png``
    One floor extracted in its four rotations and two mirrors (``np.rot90``, ``np.fliplr``,
    ``np.flipud``), each mapped back onto the original: regions and lines.
``topology_line_sides.png``
    One critical line's cells, first cut out of free space, then given to the region on
    their side of the straight line between its ends.
``topology_corridor.png``
    A corridor of constant width with doors: the basin of a stretch between two doors at its
    rise level reaches the doors, which are narrower, so the corridor has no critical point.

Usage::

    .venv/bin/python tools/topology_figures.py --out docs/img    # make topology-figures

Parameters
----------
--out : path
    The folder to write into (created if missing; default docs/img).

Notes
-----
Deterministic: the floors are fixed seeds, the extraction has no randomness, and the same
pixels give the same PNG bytes.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw, ImageFont
from scipy import ndimage

from thrunmap.geometry import GridSpec, Pose
from thrunmap.render.common import _region_colours, atomic_save_image
from thrunmap.sim.generator import OfficePlan, office_plan
from thrunmap.sim.raster import reachable_free, world_grid_spec
from thrunmap.sim.world import Boxes, World
from thrunmap.topology import (
    LineCells,
    TopologyOptions,
    TopoMap,
    bisector_cells,
    branch_cells,
    clean_diagram,
    distance_and_basis,
    extract_topology,
    find_lines,
)

RESOLUTION = 0.10  # m per cell
OPTIONS = TopologyOptions()
EIGHT = np.ones((3, 3), dtype=bool)

# Colours (RGB).
OCCUPIED = (70, 70, 70)
FREE = (255, 255, 255)
DIAGRAM = (40, 100, 220)
DROPPED = (170, 195, 240)
COMB = (235, 120, 120)
BASIN = (255, 175, 60)
NARROW = (200, 20, 20)
EXIT = (30, 150, 60)
LINE = (120, 30, 150)
POINT = (0, 0, 0)
DIFFER = (230, 0, 0)
SIDE_A = ((160, 195, 240), (40, 90, 190))  # region, its line cells
SIDE_B = ((250, 205, 150), (215, 110, 20))
OTHER = (225, 225, 225)
GRID = (150, 150, 150)

Colour = tuple[int, int, int]
Cell = tuple[int, int]
Mask = NDArray[np.bool_]


def font(size: int = 13) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    """Return Pillow's bundled font at ``size`` pixels (the same on every machine)."""
    return ImageFont.load_default(size)


# --- floors --------------------------------------------------------------------------------


def rotated_world(world: World, degrees: float) -> World:
    """Return ``world`` turned by ``degrees`` counter-clockwise about the origin.

    Parameters
    ----------
    world : World
        A world without doors or people (an office floor).
    degrees : float
        The angle, counter-clockwise.

    Returns
    -------
    World
        Its walls, furniture and start pose turned; its ``source`` is left as it was.
    """
    if world.doors or world.people:
        raise ValueError("only worlds without doors and people are turned")
    turn = math.radians(degrees)
    rot = np.array([[math.cos(turn), -math.sin(turn)], [math.sin(turn), math.cos(turn)]])
    static = world.static
    boxes = Boxes(static.centre @ rot.T, static.half, static.yaw + turn)
    x, y = rot @ np.array([world.start.x, world.start.y])
    return replace(world, static=boxes, start=Pose(float(x), float(y), world.start.theta + turn))


@dataclass(frozen=True)
class Floor:
    """An office floor's ground-truth C-space, cut as ``extract_topology`` cuts it.

    Attributes
    ----------
    plan : OfficePlan
        The floor and its rooms, doors and corridors (unturned).
    degrees : float
        The angle the floor was turned by before it was rasterised.
    free : (rows, cols) ndarray of bool
        Free space: the bounding box of the reachable free cells plus one cell all round.
    spec : GridSpec
        The grid of ``free``, world frame (of the turned world).
    """

    plan: OfficePlan
    degrees: float
    free: Mask
    spec: GridSpec

    def cell(self, xy: tuple[float, float]) -> Cell:
        """Return the cell of a point of the unturned plan (x, y), metres."""
        turn = math.radians(self.degrees)
        x = xy[0] * math.cos(turn) - xy[1] * math.sin(turn)
        y = xy[0] * math.sin(turn) + xy[1] * math.cos(turn)
        return self.spec.cell_from_point(x, y)

    def door_cell(self, k: int) -> Cell:
        """Return the cell of the middle of door ``k``'s gap."""
        (ax, ay), (bx, by) = self.plan.doors[k].ends
        return self.cell(((ax + bx) / 2, (ay + by) / 2))


def office_floor(seed: int, *, degrees: float = 0.0) -> Floor:
    """Rasterise ``office:SEED`` (turned by ``degrees``) at :data:`RESOLUTION`.

    Parameters
    ----------
    seed : int
        The floor's seed.
    degrees : float
        Counter-clockwise turn of the world before rasterising.

    Returns
    -------
    Floor
        Its free space cut to the bounding box of the free cells plus one cell.
    """
    plan = office_plan(seed)
    world = rotated_world(plan.world, degrees) if degrees else plan.world
    spec = world_grid_spec(world, RESOLUTION)
    free = reachable_free(world, spec)
    rr, cc = np.nonzero(free)
    r0, r1 = max(int(rr.min()) - 1, 0), min(int(rr.max()) + 2, spec.rows)
    c0, c1 = max(int(cc.min()) - 1, 0), min(int(cc.max()) + 2, spec.cols)
    sub = GridSpec(
        RESOLUTION,
        spec.origin_x + c0 * RESOLUTION,
        spec.origin_y + r0 * RESOLUTION,
        r1 - r0,
        c1 - c0,
    )
    return Floor(plan, degrees, np.ascontiguousarray(free[r0:r1, c0:c1]), sub)


# --- the extraction's steps ----------------------------------------------------------------


@dataclass(frozen=True)
class Stages:
    """The intermediate results of ``extract_topology`` on one free-space mask (cells).

    Attributes
    ----------
    clearance : (rows, cols) ndarray of float64
        Cells to the nearest occupied cell.
    basis : (2, rows, cols) ndarray of int64
        The nearest occupied cell of every cell.
    plain : (rows, cols) ndarray of bool
        The plain bisector rule (``bisector_cells`` with ``min_angle_deg=0``).
    full : (rows, cols) ndarray of bool
        ``branch_cells``: the bisectors where free space separates the two basis points.
    diagram : (rows, cols) ndarray of bool
        ``full`` without its spurs and small pieces: the diagram the sweep runs on.
    opposite : (rows, cols) ndarray of bool
        The diagram's cells whose basis points lie on opposite sides (``--min-angle``).
    points : list of (int, int)
        The critical points, narrowest first.
    lines : list of LineCells
        Their critical lines, in the same order.
    topo : TopoMap
        ``extract_topology``'s result on the same mask.
    """

    clearance: NDArray[np.float64]
    basis: NDArray[np.int64]
    plain: Mask
    full: Mask
    diagram: Mask
    opposite: Mask
    points: list[Cell]
    lines: list[LineCells]
    topo: TopoMap


def without_spurs(full: Mask, clearance: NDArray[np.float64]) -> Mask:
    """Drop a diagram's spurs and its pieces no longer than a spur, as the extraction does."""
    return clean_diagram(full, max(1, round(OPTIONS.spur_length / RESOLUTION)), clearance)


def points_and_lines(
    free: Mask,
    diagram: Mask,
    opposite: Mask,
    clearance: NDArray[np.float64],
    basis: NDArray[np.int64],
) -> tuple[list[Cell], list[LineCells]]:
    """Find the critical points and lines of a diagram with the extraction's options."""
    points, _, lines = find_lines(free, diagram, opposite, clearance, basis, RESOLUTION, OPTIONS)
    return points, lines


def stages(free: Mask, spec: GridSpec) -> Stages:
    """Run the extraction's steps on ``free`` and check them against ``extract_topology``.

    Parameters
    ----------
    free : (rows, cols) ndarray of bool
        Free space, already cut to its bounding box plus one cell.
    spec : GridSpec
        Its grid.

    Returns
    -------
    Stages
        The steps, and the extraction's result.
    """
    clearance, basis = distance_and_basis(free)
    sep = OPTIONS.basis_separation
    plain = bisector_cells(free, clearance, basis, basis_separation=sep, min_angle_deg=0.0)
    full = branch_cells(free, clearance, basis, basis_separation=sep)
    diagram = without_spurs(full, clearance)
    opposite = diagram & bisector_cells(
        free, clearance, basis, basis_separation=sep, min_angle_deg=OPTIONS.min_angle_deg
    )
    points, lines = points_and_lines(free, diagram, opposite, clearance, basis)
    topo = extract_topology(free, spec, options=OPTIONS)
    # The steps must be the extraction's: the same diagram and the same lines.
    if not np.array_equal(topo.voronoi, diagram & topo.free):
        raise RuntimeError("the recomputed diagram differs from extract_topology's")
    mine = sorted(tuple(sorted(line.ends)) for line in lines if len(line.rows))
    theirs = sorted(tuple(sorted(line.end_cells)) for line in topo.lines)
    if not set(theirs) <= set(mine):
        raise RuntimeError("the recomputed lines differ from extract_topology's")
    return Stages(clearance, basis, plain, full, diagram, opposite, points, lines, topo)


def rise_level(c: float) -> float:
    """Return a passage's rise level T (cells) for its clearance c (cells)."""
    return c + max(OPTIONS.min_depth / RESOLUTION, OPTIONS.min_rise * c)


@dataclass(frozen=True)
class Passage:
    """The passage of one minimum of clearance along the diagram.

    Attributes
    ----------
    basin : (rows, cols) ndarray of bool
        The diagram cells 8-connected to the minimum whose clearance is below T.
    narrow : (rows, cols) ndarray of bool
        Its narrowest cells: basis points on opposite sides, clearance within a quarter of
        a cell of the minimum's.
    exits : (rows, cols) ndarray of bool
        The diagram cells beside the basin, at T or wider.
    clearance : float
        The minimum's clearance c, cells.
    level : float
        T, cells.
    """

    basin: Mask
    narrow: Mask
    exits: Mask
    clearance: float
    level: float


def passage_at(st: Stages, cell: Cell, clearance: float | None = None) -> Passage:
    """Return the passage of the minimum that ``cell`` belongs to.

    With ``clearance``, the basin of a minimum of that clearance at ``cell`` instead (its
    rise level; cells narrower than it may lie inside). Without, the minimum is found: the
    least clearance of a cell with opposite basis points in the basin, repeated until the
    basin at that minimum's rise level holds nothing narrower (the sweep's passage).
    """
    c = float(st.clearance[cell]) if clearance is None else clearance
    while True:
        level = rise_level(c)
        pieces, _ = ndimage.label(st.diagram & (st.clearance < level), structure=EIGHT)
        basin = pieces == pieces[cell]
        least = float(st.clearance[basin & st.opposite].min())
        if clearance is not None or least >= c - 1e-9:
            break
        c = least
    narrow = basin & st.opposite & (st.clearance >= c - 1e-9) & (st.clearance <= c + 0.25)
    exits = ndimage.binary_dilation(basin, structure=EIGHT) & st.diagram & ~basin
    return Passage(basin, narrow, exits, c, level)


# --- drawing -------------------------------------------------------------------------------


@dataclass(frozen=True)
class View:
    """A window of the grid drawn at ``k`` pixels per cell, north up.

    Attributes
    ----------
    r0, c0 : int
        The window's lowest row and column.
    rows, cols : int
        Its size, cells.
    k : int
        Pixels per cell.
    """

    r0: int
    c0: int
    rows: int
    cols: int
    k: int

    @classmethod
    def around(cls, centre: Cell, half: int, k: int, shape: tuple[int, int]) -> View:
        """Return the square window of ``2 half + 1`` cells around ``centre``, inside ``shape``."""
        size = 2 * half + 1
        r0 = min(max(centre[0] - half, 0), shape[0] - size)
        c0 = min(max(centre[1] - half, 0), shape[1] - size)
        return cls(max(r0, 0), max(c0, 0), min(size, shape[0]), min(size, shape[1]), k)

    @classmethod
    def whole(cls, shape: tuple[int, int], k: int) -> View:
        """Return the window of the whole grid."""
        return cls(0, 0, shape[0], shape[1], k)

    def px(self, cell: tuple[float, float]) -> tuple[float, float]:
        """Return the pixel (x, y) of a cell's centre."""
        return (
            (cell[1] - self.c0 + 0.5) * self.k,
            (self.rows - (cell[0] - self.r0) - 0.5) * self.k,
        )

    def image(self, rgb: NDArray[np.uint8]) -> Image.Image:
        """Return the window of an RGB cell image, upscaled, north up."""
        part = rgb[self.r0 : self.r0 + self.rows, self.c0 : self.c0 + self.cols]
        img = Image.fromarray(np.ascontiguousarray(part[::-1]))
        return img.resize((self.cols * self.k, self.rows * self.k), Image.Resampling.NEAREST)

    def grid(self, img: Image.Image, colour: Colour = GRID) -> None:
        """Draw the cell boundaries on ``img``, in place."""
        draw = ImageDraw.Draw(img)
        for i in range(1, self.cols):
            draw.line([(i * self.k, 0), (i * self.k, self.rows * self.k)], fill=colour)
        for i in range(1, self.rows):
            draw.line([(0, i * self.k), (self.cols * self.k, i * self.k)], fill=colour)


def base_image(free: Mask) -> NDArray[np.uint8]:
    """Return the map as an RGB cell image: free white, occupied dark grey."""
    out = np.empty((*free.shape, 3), dtype=np.uint8)
    out[...] = OCCUPIED
    out[free] = FREE
    return out


def paint(rgb: NDArray[np.uint8], mask: Mask, colour: Colour) -> None:
    """Colour the cells of ``mask``, in place."""
    rgb[mask] = colour


def dot(draw: ImageDraw.ImageDraw, xy: tuple[float, float], radius: float, fill: Colour) -> None:
    """Draw a filled disc of ``radius`` pixels with a white rim."""
    x, y = xy
    draw.ellipse([x - radius, y - radius, x + radius, y + radius], fill=fill, outline=FREE)


def draw_segment(
    draw: ImageDraw.ImageDraw, view: View, ends: Sequence[Cell], colour: Colour, width: int
) -> None:
    """Draw the straight segment between two cells' centres."""
    draw.line([view.px(ends[0]), view.px(ends[1])], fill=colour, width=width)


def sheet(
    panels: Sequence[tuple[str, Image.Image]],
    *,
    per_row: int,
    legend: Sequence[tuple[Colour, str]] = (),
    caption: str = "",
) -> Image.Image:
    """Put panels in rows under their titles, with a legend of swatches and a caption below.

    Parameters
    ----------
    panels : sequence of (str, PIL.Image.Image)
        Title and picture of each panel (all of one size).
    per_row : int
        Panels per row.
    legend : sequence of (colour, str)
        Swatches and their meaning, in one or more lines under the panels.
    caption : str
        A line of text under the legend.

    Returns
    -------
    PIL.Image.Image
        RGB, white background.
    """
    w = max(img.width for _, img in panels)
    h = max(img.height for _, img in panels)
    pad, title = 8, 20
    small = font(13)
    nrows = math.ceil(len(panels) / per_row)
    width = per_row * (w + pad) + pad
    # Lay the legend out in lines that fit the width.
    entries: list[list[tuple[Colour, str, int]]] = [[]]
    x = pad
    probe = ImageDraw.Draw(Image.new("RGB", (1, 1)))
    for colour, text in legend:
        span = 18 + int(probe.textlength(text, font=small)) + 16
        if x + span > width and entries[-1]:
            entries.append([])
            x = pad
        entries[-1].append((colour, text, x))
        x += span
    legend_h = 20 * len(entries) if legend else 0
    caption_lines = caption.split("\n") if caption else []
    height = nrows * (h + title + pad) + pad + legend_h + 18 * len(caption_lines) + 4
    out = Image.new("RGB", (width, height), FREE)
    draw = ImageDraw.Draw(out)
    for i, (name, img) in enumerate(panels):
        x = pad + (i % per_row) * (w + pad)
        y = pad + (i // per_row) * (h + title + pad)
        draw.text((x, y + 2), name, fill=(0, 0, 0), font=font(14))
        out.paste(img, (x, y + title))
        draw.rectangle([x - 1, y + title - 1, x + img.width, y + title + img.height], outline=GRID)
    y = nrows * (h + title + pad) + pad
    for line in entries if legend else []:
        for colour, text, x in line:
            draw.rectangle([x, y + 3, x + 12, y + 15], fill=colour, outline=(0, 0, 0))
            draw.text((x + 18, y + 2), text, fill=(0, 0, 0), font=small)
        y += 20
    for text in caption_lines:
        draw.text((pad, y + 2), text, fill=(60, 60, 60), font=small)
        y += 18
    return out


def metres(cells: float) -> str:
    """Format a length in cells as metres."""
    return f"{cells * RESOLUTION:.2f} m"


# --- (a) a doorway's passage ---------------------------------------------------------------


def figure_passage(seed: int = 0, door: int = 3) -> Image.Image:
    """A doorway of office:SEED: its passage, narrowest cells, exits, point and line."""
    floor = office_floor(seed)
    st = stages(floor.free, floor.spec)
    centre = floor.door_cell(door)
    point = min(st.points, key=lambda p: math.dist(p, centre))
    line = st.lines[st.points.index(point)]
    pas = passage_at(st, point)
    if not pas.narrow[point]:
        raise RuntimeError("the critical point is not among its passage's narrowest cells")
    view = View.around(centre, 20, 10, floor.free.shape)

    rgb = base_image(floor.free)
    paint(rgb, st.diagram, DIAGRAM)
    left = view.image(rgb)
    paint(rgb, pas.basin, BASIN)
    paint(rgb, pas.narrow, NARROW)
    paint(rgb, pas.exits, EXIT)
    right = view.image(rgb)
    draw = ImageDraw.Draw(right)
    draw_segment(draw, view, line.ends, LINE, 3)
    for end in line.ends:
        x, y = view.px(end)
        h = view.k / 2
        draw.rectangle([x - h, y - h, x + h, y + h], outline=LINE, width=3)
    dot(draw, view.px(point), view.k * 0.6, POINT)
    c, level = pas.clearance, pas.level
    return sheet(
        [
            ("the Voronoi diagram (branch_cells, spurs dropped)", left),
            (f"its passage: c = {metres(c)}, T = {metres(level)}", right),
        ],
        per_row=2,
        legend=[
            (DIAGRAM, "diagram"),
            (BASIN, "passage: below T"),
            (NARROW, "narrowest cells (c to c + 1/4 cell)"),
            (EXIT, "first cells at T or wider (two sides)"),
            (POINT, "critical point"),
            (LINE, "critical line and its two ends"),
        ],
        caption=(
            f"office:{seed}, door {door}, C-space at {RESOLUTION:.2f} m; "
            f"T = c + max(min_depth, min_rise c), min_depth {OPTIONS.min_depth} m, "
            f"min_rise {OPTIONS.min_rise}"
        ),
    )


# --- (b) the comb ----------------------------------------------------------------------------


def figure_comb() -> Image.Image:
    """A door in a wall at 30 degrees: the plain bisector rule's comb against branch_cells."""
    degrees = 30.0
    floor = office_floor(0, degrees=degrees)
    st = stages(floor.free, floor.spec)
    door = 12
    centre = floor.door_cell(door)
    view = View.around(centre, 32, 7, floor.free.shape)
    plain = without_spurs(st.plain, st.clearance)
    opposite_plain = plain & bisector_cells(
        floor.free,
        st.clearance,
        st.basis,
        basis_separation=OPTIONS.basis_separation,
        min_angle_deg=OPTIONS.min_angle_deg,
    )
    plain_points, plain_lines = points_and_lines(
        floor.free, plain, opposite_plain, st.clearance, st.basis
    )
    doors = len(floor.plan.doors)

    def panel(
        raw: Mask, diagram: Mask, colour: Colour, points: list[Cell], lines: list[LineCells]
    ) -> Image.Image:
        rgb = base_image(floor.free)
        paint(rgb, raw & ~diagram, DROPPED)
        paint(rgb, diagram, colour)
        img = view.image(rgb)
        draw = ImageDraw.Draw(img)
        for p, line in zip(points, lines, strict=True):
            draw_segment(draw, view, line.ends, LINE, 5)
            dot(draw, view.px(p), view.k * 0.9, POINT)
        return img

    return sheet(
        [
            (
                f"bisector rule: {len(plain_points)} points on the floor",
                panel(st.plain, plain, COMB, plain_points, plain_lines),
            ),
            (
                f"branch_cells: {len(st.points)} points on the floor",
                panel(st.full, st.diagram, DIAGRAM, st.points, st.lines),
            ),
        ],
        per_row=2,
        legend=[
            (COMB, "bisector rule (min_angle_deg=0)"),
            (DIAGRAM, "branch_cells"),
            (DROPPED, "dropped as spurs or small pieces"),
            (POINT, "critical point"),
            (LINE, "critical line"),
        ],
        caption=(
            f"office:0 turned by {degrees:.0f} degrees, door {door}, C-space at "
            f"{RESOLUTION:.2f} m; the floor has {doors} doors"
        ),
    )


# --- (c) rotations and mirrors -------------------------------------------------------------

TRANSFORMS: dict[str, Callable[[NDArray[np.generic]], NDArray[np.generic]]] = {
    "as drawn": lambda a: a,
    "np.rot90 1": lambda a: np.rot90(a, 1),
    "np.rot90 2": lambda a: np.rot90(a, 2),
    "np.rot90 3": lambda a: np.rot90(a, 3),
    "np.fliplr": np.fliplr,
    "np.flipud": np.flipud,
}


def figure_transforms() -> Image.Image:
    """One floor in four rotations and two mirrors, each mapped back: regions and lines."""
    seed = 20
    floor = office_floor(seed)
    rows, cols = floor.free.shape
    index = np.arange(rows * cols, dtype=np.int64).reshape(rows, cols)
    reference: NDArray[np.int32] | None = None
    colours: NDArray[np.uint8] | None = None
    reference_edges: list[tuple[int, ...]] | None = None
    view = View.whole(floor.free.shape, 2)
    panels: list[tuple[str, Image.Image]] = []
    for name, transform in TRANSFORMS.items():
        free_t = np.ascontiguousarray(transform(floor.free))
        back = np.asarray(transform(index))  # per transformed cell, its original cell index
        topo = extract_topology(
            free_t, GridSpec(RESOLUTION, 0.0, 0.0, *free_t.shape), options=OPTIONS
        )
        labels = np.full((rows, cols), -1, dtype=np.int32)
        br, bc = np.divmod(back, cols)
        labels[br, bc] = topo.labels
        if reference is None:
            reference = labels
            colours = _region_colours(max(topo.regions, 1))
        assert colours is not None
        # Colour each region as the original region it overlaps most.
        match = np.zeros(topo.regions, dtype=np.int64)
        for i in range(topo.regions):
            mine = reference[labels == i]
            mine = mine[mine >= 0]
            match[i] = np.bincount(mine).argmax() if mine.size else 0
        rgb = base_image(floor.free)
        inside = labels >= 0
        rgb[inside] = colours[match[labels[inside]]]
        differ = inside & (reference >= 0) & (match[np.maximum(labels, 0)] != reference)
        edges = sorted(tuple(sorted((int(match[a]), int(match[b])))) for a, b in topo.edges)
        if reference_edges is None:
            reference_edges = edges
        same = "same graph" if edges == reference_edges else "another graph"

        paint(rgb, differ, DIFFER)
        img = view.image(rgb)
        draw = ImageDraw.Draw(img)

        def orig(cell: Cell, back: NDArray[np.int64] = back) -> Cell:
            r, c = divmod(int(back[cell]), cols)
            return (r, c)

        for line in topo.lines:
            draw_segment(draw, view, [orig(e) for e in line.end_cells], LINE, 2)
        for p in topo.critical:
            dot(draw, view.px(orig(p)), 3.5, POINT)
        panels.append(
            (
                f"{name}: {topo.regions} regions, {len(topo.lines)} lines, {same}, "
                f"{int(differ.sum())} cells differ",
                img,
            )
        )
    return sheet(
        panels,
        per_row=3,
        legend=[
            (LINE, "critical line"),
            (POINT, "critical point"),
            (DIFFER, "cell in another region than as drawn"),
        ],
        caption=(
            f"office:{seed}, C-space at {RESOLUTION:.2f} m: the free mask transformed, "
            "extracted, and its regions and lines mapped back onto the floor as drawn"
        ),
    )


# --- (d) a line's cells, split by side -----------------------------------------------------


def figure_line_sides() -> Image.Image:
    """One line of the turned floor: its cells cut out, then given to the two sides."""
    degrees = 30.0
    floor = office_floor(0, degrees=degrees)
    st = stages(floor.free, floor.spec)
    topo = st.topo
    # The longest line (the widest door): the most cells to split.
    cells = max(st.lines, key=lambda c: (len(c.rows), -c.point[0], -c.point[1]))
    line = next(t for t in topo.lines if sorted(t.end_cells) == sorted(cells.ends))
    a, b = line.regions
    view = View.around(line.cell, 9, 22, floor.free.shape)
    on_line = np.zeros(floor.free.shape, dtype=bool)
    on_line[cells.rows, cells.cols] = True

    def region_image(split: bool) -> Image.Image:
        rgb = base_image(floor.free)
        paint(rgb, floor.free & (topo.labels >= 0), OTHER)
        for region, (light, dark) in ((a, SIDE_A), (b, SIDE_B)):
            paint(rgb, (topo.labels == region) & ~on_line, light)
            if split:
                paint(rgb, (topo.labels == region) & on_line, dark)
        if not split:
            paint(rgb, on_line, (110, 110, 110))
        img = view.image(rgb)
        view.grid(img)
        draw = ImageDraw.Draw(img)
        draw_segment(draw, view, line.end_cells, POINT, 2)
        for end in line.end_cells:
            dot(draw, view.px(end), 4, POINT)
        return img

    return sheet(
        [
            ("free space minus the line's cells", region_image(False)),
            ("each line cell to the region on its side", region_image(True)),
        ],
        per_row=2,
        legend=[
            ((110, 110, 110), "line cells"),
            (SIDE_A[0], f"region {a}"),
            (SIDE_A[1], f"line cells given to {a}"),
            (SIDE_B[0], f"region {b}"),
            (SIDE_B[1], f"line cells given to {b}"),
            (POINT, "the straight line between its ends"),
        ],
        caption=(
            f"office:0 turned by {degrees:.0f} degrees, its longest line ({len(cells.rows)} "
            f"cells), C-space at {RESOLUTION:.2f} m;\na cell whose centre lies on the straight "
            "line goes to the smaller id"
        ),
    )


# --- (e) a corridor of constant width ------------------------------------------------------


def figure_corridor() -> Image.Image:
    """office:0's corridor: a stretch's basin reaches the narrower doors; no cut."""
    floor = office_floor(0)
    st = stages(floor.free, floor.spec)
    xmin, ymin, xmax, ymax = floor.plan.corridors[0]
    # The stretch halfway between two neighbouring doors on the corridor, near the middle.
    mid_y = (ymin + ymax) / 2
    on_corridor = sorted(
        (ax + bx) / 2
        for door in floor.plan.doors
        for (ax, ay), (bx, by) in [door.ends]
        if abs(ay - by) < 1e-9 and min(abs(ay - ymin), abs(ay - ymax)) < 0.2
    )
    gaps = [(on_corridor[i] + on_corridor[i + 1]) / 2 for i in range(len(on_corridor) - 1)]
    x_mid = min(gaps, key=lambda x: abs(x - (xmin + xmax) / 2))
    guess = floor.cell((x_mid, mid_y))
    cells = np.argwhere(st.diagram)
    start = tuple(int(v) for v in cells[np.argmin(np.hypot(*(cells - guess).T))])
    cell: Cell = (start[0], start[1])
    c = float(st.clearance[cell])
    pas = passage_at(st, cell, clearance=c)
    narrower = pas.basin & st.opposite & (st.clearance < c - 1e-9)
    if not narrower.any():
        raise RuntimeError("the corridor's basin holds nothing narrower")
    lo = floor.cell((x_mid - 5.0, mid_y))
    hi = floor.cell((x_mid + 5.0, mid_y))
    half_rows = 16
    view = View(cell[0] - half_rows, lo[1], 2 * half_rows + 1, hi[1] - lo[1] + 1, 7)
    rgb = base_image(floor.free)
    paint(rgb, st.diagram, DIAGRAM)
    paint(rgb, pas.basin, BASIN)
    paint(rgb, narrower, NARROW)
    img = view.image(rgb)
    draw = ImageDraw.Draw(img)
    for p, line in zip(st.points, st.lines, strict=True):
        draw_segment(draw, view, line.ends, LINE, 4)
        dot(draw, view.px(p), 6, POINT)
    dot(draw, view.px(cell), 7, EXIT)
    return sheet(
        [
            (
                f"a stretch of the corridor: c = {metres(c)}, T = {metres(pas.level)}; "
                "its basin reaches narrower cells",
                img,
            )
        ],
        per_row=1,
        legend=[
            (DIAGRAM, "diagram"),
            (EXIT, "a cell of the stretch"),
            (BASIN, "the stretch's basin: below its T"),
            (NARROW, "narrower cells in that basin"),
            (POINT, "critical point"),
            (LINE, "critical line"),
        ],
        caption=f"office:0, its corridor, C-space at {RESOLUTION:.2f} m",
    )


FIGURES: dict[str, Callable[[], Image.Image]] = {
    "topology_passage.png": figure_passage,
    "topology_comb.png": figure_comb,
    "topology_transforms.png": figure_transforms,
    "topology_line_sides.png": figure_line_sides,
    "topology_corridor.png": figure_corridor,
}


def main(argv: Sequence[str] | None = None) -> int:
    """Write the pictures; return the exit status.

    Parameters
    ----------
    argv : sequence of str, optional
        The command line (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        0.
    """
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/img"), help="folder to write into")
    parser.add_argument(
        "--only", action="append", choices=sorted(FIGURES), help="just this picture (repeatable)"
    )
    args = parser.parse_args(argv)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    for name, make in FIGURES.items():
        if args.only and name not in args.only:
            continue
        image = make()
        atomic_save_image(image, out / name)
        size = (out / name).stat().st_size
        print(f"wrote {out / name} ({image.width} x {image.height}, {size // 1024} KB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
