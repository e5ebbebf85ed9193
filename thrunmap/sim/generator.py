"""Procedural office floors: ``office_world(seed)`` draws a building from a seed.

A floor is a rectangular building with one or two corridors along its long axis and rooms on
both sides of them, separated by partition walls; every room has a door gap (0.9-1.2 m) onto a
corridor and furniture standing against its walls. With cycles, either the two corridors are
joined at both ends (the middle row of rooms becomes an island) or some rooms have two doors
onto the corridor. The result is an ordinary world document (``thrunmap-world/1``), so the
World's ``source`` can be stored in a log and read back with :func:`world_from_text`.
``office_plan(seed)`` draws the same floor and returns with it the truth it was drawn from:
the rooms, doors and corridors (:class:`OfficePlan`), for checks that know the answer.
"""

# Strategy: lay the floor out in a frame whose x axis is the building's long side, as rows of
# rooms separated by corridors; cut each row into rooms of drawn widths; put one door per room
# (two for rooms chosen to make cycles) and furniture flush against walls, rejecting any piece
# that comes near a door's approach or less than 0.8 m from another piece, so no room is ever
# closed off and no furniture stands free (which would add a cycle). Swap x and y at the end
# when the drawn building is taller than wide. All randomness comes from one
# numpy.random.default_rng(seed) stream, drawn in a fixed order, so a seed fixes the world.

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import pairwise
from typing import Any

import numpy as np
import yaml

from ..errors import WorldError
from .world import FORMAT, World, world_from_dict

__all__ = ["OfficeDoor", "OfficePlan", "office_plan", "office_world"]

T_OUT = 0.2  # outer wall thickness, m
T_IN = 0.15  # partition thickness, m
TOUCH = 0.02  # gap between furniture and the wall it stands against, m
DOOR_APPROACH = 1.3  # depth of the furniture-free zone in front of a door, m
FURNITURE_GAP = 0.8  # least gap between two pieces of furniture, m

Rect = tuple[float, float, float, float]  # xmin, ymin, xmax, ymax


def _r(v: float) -> float:
    return round(float(v), 3)


@dataclass
class _Room:
    """A room's inner faces and its doors, each door (wall side, gap start, gap end)."""

    x0: float
    y0: float
    x1: float
    y1: float
    doors: list[tuple[str, float, float]] = field(default_factory=list)

    def keep_out(self) -> list[Rect]:
        """Rectangles in front of the doors where no furniture may stand."""
        out: list[Rect] = []
        for side, g0, g1 in self.doors:
            if side == "south":
                out.append((g0 - 0.3, self.y0, g1 + 0.3, self.y0 + DOOR_APPROACH))
            else:
                out.append((g0 - 0.3, self.y1 - DOOR_APPROACH, g1 + 0.3, self.y1))
        return out


class _Floor:
    """Walls and boxes of a floor in the long-axis frame."""

    def __init__(self, length: float, width: float) -> None:
        self.length, self.width = length, width
        self.walls: list[tuple[list[tuple[float, float]], float, bool]] = []
        self.boxes: list[Rect] = []

    def face(self, coord: float, axis_max: float) -> float:
        """Half the thickness of the wall at ``coord`` (outer walls at 0 and ``axis_max``)."""
        return T_OUT / 2 if coord in (0.0, axis_max) else T_IN / 2

    def run(
        self, horizontal: bool, at: float, a: float, b: float, gaps: list[tuple[float, float]]
    ) -> None:
        """Add a partition from ``a`` to ``b`` at ``at``, with clear openings ``gaps``."""
        cur = a
        for g0, g1 in sorted(gaps):
            end = g0 - T_IN / 2
            if end > cur + 1e-9:
                self._piece(horizontal, at, cur, end)
            cur = g1 + T_IN / 2
        if b > cur + 1e-9:
            self._piece(horizontal, at, cur, b)

    def _piece(self, horizontal: bool, at: float, a: float, b: float) -> None:
        pts = [(a, at), (b, at)] if horizontal else [(at, a), (at, b)]
        self.walls.append((pts, T_IN, False))


def _cuts(rng: np.random.Generator, a: float, b: float) -> list[float]:
    """Partition positions from ``a`` to ``b``: rooms 3-5 m wide, the last one up to 8 m."""
    cuts = [a]
    while b - cuts[-1] > 6.0:
        w = float(rng.uniform(3.0, 5.0))
        if b - (cuts[-1] + w) < 3.0:
            break
        cuts.append(round(cuts[-1] + w, 2))
    cuts.append(b)
    return cuts


def _overlaps(a: Rect, b: Rect, pad: float = 0.0) -> bool:
    return a[0] < b[2] + pad and b[0] < a[2] + pad and a[1] < b[3] + pad and b[1] < a[3] + pad


def _furnish(rng: np.random.Generator, room: _Room, back: str) -> list[Rect]:
    """Place a desk, maybe a cabinet and a shelf flush against walls, away from doors."""
    w, d = room.x1 - room.x0, room.y1 - room.y0
    sign = 1.0 if back == "south" else -1.0
    wall_y = room.y0 if back == "south" else room.y1
    cands: list[Rect] = []
    # desk on the back wall
    dw, dd = float(rng.uniform(1.2, min(1.8, w - 1.2))), float(rng.uniform(0.6, 0.8))
    dx = float(rng.uniform(room.x0 + 0.2, room.x1 - 0.2 - dw))
    y_near = wall_y + sign * TOUCH
    y_far = y_near + sign * dd
    cands.append((dx, min(y_near, y_far), dx + dw, max(y_near, y_far)))
    # cabinet in a back corner
    if rng.random() < 0.7:
        cw, cd = 0.5, float(rng.uniform(0.8, 1.2))
        left = bool(rng.random() < 0.5)
        x0 = room.x0 + TOUCH if left else room.x1 - TOUCH - cw
        y_far = y_near + sign * cd
        cands.append((x0, min(y_near, y_far), x0 + cw, max(y_near, y_far)))
    # shelf on a side wall, half way along
    if rng.random() < 0.6 and d > 3.2:
        sw, sl = float(rng.uniform(0.3, 0.45)), float(rng.uniform(1.0, min(2.0, d - 2.2)))
        left = bool(rng.random() < 0.5)
        x0 = room.x0 + TOUCH if left else room.x1 - TOUCH - sw
        yc = (room.y0 + room.y1) / 2 + float(rng.uniform(-0.3, 0.3))
        cands.append((x0, yc - sl / 2, x0 + sw, yc + sl / 2))
    keep = room.keep_out()
    placed: list[Rect] = []
    for c in cands:
        if any(_overlaps(c, k) for k in keep):
            continue
        if any(_overlaps(c, p, FURNITURE_GAP) for p in placed):
            continue
        placed.append(c)
    return placed


def _door_gap(rng: np.random.Generator, a: float, b: float, where: str) -> tuple[float, float]:
    """Draw a 0.9-1.2 m door gap on the span ``a``..``b``: anywhere, near the left or right."""
    dw = float(rng.uniform(0.9, 1.2))
    if where == "left":
        g0 = a + float(rng.uniform(0.3, 0.5))
    elif where == "right":
        g0 = b - dw - float(rng.uniform(0.3, 0.5))
    else:
        g0 = float(rng.uniform(a + 0.4, b - 0.4 - dw))
    return (round(g0, 2), round(g0 + dw, 2))


@dataclass(frozen=True)
class OfficeDoor:
    """A door gap of an office floor, world frame.

    Attributes
    ----------
    ends : ((float, float), (float, float))
        The gap's two end points (x, y) on the wall's centre line, metres: the clear opening
        between the two wall pieces, lower coordinate first.
    thickness : float
        Thickness of the wall the gap is in, metres.
    room : int
        Index into :attr:`OfficePlan.rooms` of the room the door belongs to.
    """

    ends: tuple[tuple[float, float], tuple[float, float]]
    thickness: float
    room: int


@dataclass(frozen=True)
class OfficePlan:
    """A procedural office floor and the truth it was drawn from, world frame.

    Attributes
    ----------
    world : World
        The floor, exactly as :func:`office_world` returns it.
    rooms : tuple of (float, float, float, float)
        Per room, its inner rectangle (xmin, ymin, xmax, ymax), metres: the faces of its
        walls, furniture inside.
    doors : tuple of OfficeDoor
        Every door gap, rooms in order and each room's doors in order.
    corridors : tuple of (float, float, float, float)
        The corridors' rectangles (xmin, ymin, xmax, ymax) between wall faces, metres: the
        main corridor(s) along the building's long axis, then the link corridor(s) that join
        two main corridors at the building's end(s), between the main corridors' faces. The
        rectangles touch but do not overlap.
    cycles : bool
        Whether the floor was drawn with cycles (see :func:`office_world`).
    """

    world: World
    rooms: tuple[Rect, ...]
    doors: tuple[OfficeDoor, ...]
    corridors: tuple[Rect, ...]
    cycles: bool


def office_world(seed: int, *, cycles: bool | None = None) -> World:
    """Draw a procedural office floor from ``seed``.

    The floor alone; :func:`office_plan` gives the same floor with its rooms, doors and
    corridors.

    Parameters
    ----------
    seed : int
        Seed of ``numpy.random.default_rng``; the same seed always gives the same world.
    cycles : bool or None
        True for a floor whose free space has at least one cycle, False for none, None to
        let the seed decide (a fair coin).

    Returns
    -------
    World
        Named ``office:SEED``, with ``source`` holding its world YAML. Building 15-35 m by
        12-25 m; one corridor (two when the short side is 17 m or more), 1.6-2.4 m wide;
        rooms 3-8 m wide; doors 0.9-1.2 m; the robot starts in a corridor.

    Raises
    ------
    WorldError
        When ``seed`` is negative.
    """
    return office_plan(seed, cycles=cycles).world


def office_plan(seed: int, *, cycles: bool | None = None) -> OfficePlan:
    """Draw a procedural office floor from ``seed``, with its ground-truth layout.

    Parameters
    ----------
    seed : int
        Seed of ``numpy.random.default_rng``; the same seed always gives the same floor.
    cycles : bool or None
        True for a floor whose free space has at least one cycle, False for none, None to
        let the seed decide (a fair coin).

    Returns
    -------
    OfficePlan
        The world (the one :func:`office_world` returns for the same arguments) and its rooms,
        doors and corridors in the world frame (x and y swapped where the building is taller
        than wide, as in the world).

    Raises
    ------
    WorldError
        When ``seed`` is negative.
    """
    if seed < 0:
        raise WorldError(f"World 'office:{seed}': the seed must be 0 or more, as in office:7.")
    rng = np.random.default_rng(seed)
    bw = round(float(rng.uniform(15.0, 35.0)) * 2) / 2
    bh = round(float(rng.uniform(12.0, 25.0)) * 2) / 2
    coin = bool(rng.random() < 0.5)
    want_cycles = coin if cycles is None else bool(cycles)
    length, width = max(bw, bh), min(bw, bh)
    transpose = bh > bw
    cw = round(float(rng.uniform(1.6, 2.4)), 1)
    floor = _Floor(length, width)
    floor.walls.append(([(0.0, 0.0), (length, 0.0), (length, width), (0.0, width)], T_OUT, True))

    # rows: (y of south wall, y of north wall, door side, x from, x to)
    rows: list[tuple[float, float, str, float, float]] = []
    corridors: list[tuple[float, float]] = []
    links: list[tuple[float, float]] = []  # link corridors: x from, x to
    two = width >= 17.0
    if two:
        top_d = min(5.5, (width - 2 * cw - 3.5) / 2)
        d1 = round(float(rng.uniform(3.5, top_d)), 1)
        d2 = round(float(rng.uniform(3.5, top_d)), 1)
        c1 = (d1, d1 + cw)
        c2 = (width - d2 - cw, width - d2)
        corridors = [c1, c2]
        left_link = True
        right_link = want_cycles
        if not want_cycles and rng.random() < 0.5:
            left_link, right_link = False, True
        mx0 = cw if left_link else 0.0
        mx1 = length - cw if right_link else length
        if left_link:
            links.append((T_OUT / 2, mx0 - T_IN / 2))
        if right_link:
            links.append((mx1 + T_IN / 2, length - T_OUT / 2))
        rows.append((0.0, c1[0], "north", 0.0, length))
        rows.append((c2[1], width, "south", 0.0, length))
        dm = c2[0] - c1[1]
        if dm >= 7.0:
            spine = round(c1[1] + dm / 2, 2)
            rows.append((c1[1], spine, "south", mx0, mx1))
            rows.append((spine, c2[0], "north", mx0, mx1))
        else:
            rows.append((c1[1], c2[0], "either", mx0, mx1))
        for x in (mx0, mx1):
            if 0.0 < x < length:
                floor.run(False, x, c1[1], c2[0], [])
    else:
        c0 = round(float(rng.uniform(0.4, 0.6)) * (width - cw), 1)
        c0 = min(max(c0, 3.0), width - cw - 3.0)
        corridors = [(c0, c0 + cw)]
        rows.append((0.0, c0, "north", 0.0, length))
        rows.append((c0 + cw, width, "south", 0.0, length))

    row_cuts = [_cuts(rng, xa, xb) for _, _, _, xa, xb in rows]
    single_cycles = want_cycles and not two
    if single_cycles and max(b - a for c in row_cuts for a, b in pairwise(c)) < 4.0:
        # no room is wide enough for two doors: merge the first two rooms of the first row
        del row_cuts[0][1]

    rooms: list[tuple[_Room, str]] = []  # room and its back wall side
    spans_on: dict[float, tuple[float, float]] = {}
    for (ys, yn, side, xa, xb), cuts in zip(rows, row_cuts, strict=True):
        for a, b in pairwise(cuts):
            room = _Room(
                a + floor.face(a, length),
                ys + floor.face(ys, width),
                b - floor.face(b, length),
                yn - floor.face(yn, width),
            )
            door_side = side
            if side == "either":
                door_side = "south" if rng.random() < 0.5 else "north"
            room.doors.append((door_side, *_door_gap(rng, room.x0, room.x1, "any")))
            rooms.append((room, "north" if door_side == "south" else "south"))
        for a in cuts[1:-1]:
            floor.run(False, a, ys, yn, [])
        for y in (ys, yn):
            if 0.0 < y < width:
                lo, hi = spans_on.get(y, (xa, xb))
                spans_on[y] = (min(lo, xa), max(hi, xb))

    if single_cycles:
        # one or two rooms get a second door: doors at the two ends of their corridor wall
        wide = [r for r, _ in rooms if r.x1 - r.x0 >= 3.8]
        n_double = 1 + int(rng.random() < 0.5)
        picks = rng.choice(len(wide), size=min(n_double, len(wide)), replace=False)
        for k in sorted(int(i) for i in picks):
            room = wide[k]
            side = room.doors[0][0]
            room.doors[0] = (side, *_door_gap(rng, room.x0, room.x1, "left"))
            room.doors.append((side, *_door_gap(rng, room.x0, room.x1, "right")))

    gaps_on: dict[float, list[tuple[float, float]]] = {}
    for room, _ in rooms:
        for side, g0, g1 in room.doors:
            y = room.y0 - T_IN / 2 if side == "south" else room.y1 + T_IN / 2
            gaps_on.setdefault(round(y, 3), []).append((g0, g1))
    for y, (xa, xb) in sorted(spans_on.items()):
        floor.run(True, y, xa, xb, gaps_on.get(round(y, 3), []))

    for room, back in rooms:
        floor.boxes.extend(_furnish(rng, room, back))

    cy = (corridors[0][0] + corridors[0][1]) / 2
    start = (1.5, cy, 0.0)
    n_rooms = len(rooms)
    name = f"office:{seed}"
    doc = _document(name, floor, start, transpose, n_rooms, len(corridors), want_cycles)
    world = world_from_dict(doc, origin=name, source=yaml.safe_dump(doc, sort_keys=False))

    def rect(x0: float, y0: float, x1: float, y1: float) -> Rect:
        return (_r(y0), _r(x0), _r(y1), _r(x1)) if transpose else (_r(x0), _r(y0), _r(x1), _r(y1))

    def point(x: float, y: float) -> tuple[float, float]:
        return (_r(y), _r(x)) if transpose else (_r(x), _r(y))

    doors: list[OfficeDoor] = []
    for k, (room, _) in enumerate(rooms):
        for side, g0, g1 in room.doors:
            y = room.y0 - T_IN / 2 if side == "south" else room.y1 + T_IN / 2
            doors.append(OfficeDoor((point(g0, y), point(g1, y)), T_IN, k))
    halls = [rect(T_OUT / 2, a + T_IN / 2, length - T_OUT / 2, b - T_IN / 2) for a, b in corridors]
    # link corridors run between the faces of the two main corridors
    halls += [rect(a, corridors[0][1] - T_IN / 2, b, corridors[-1][0] + T_IN / 2) for a, b in links]
    return OfficePlan(
        world=world,
        rooms=tuple(rect(r.x0, r.y0, r.x1, r.y1) for r, _ in rooms),
        doors=tuple(doors),
        corridors=tuple(halls),
        cycles=want_cycles,
    )


def _document(
    name: str,
    floor: _Floor,
    start: tuple[float, float, float],
    transpose: bool,
    n_rooms: int,
    n_corridors: int,
    with_cycles: bool,
) -> dict[str, Any]:
    """Build the world document, x and y swapped when ``transpose``."""

    def pt(x: float, y: float) -> list[float]:
        return [_r(y), _r(x)] if transpose else [_r(x), _r(y)]

    walls: list[dict[str, Any]] = []
    for pts, t, closed in floor.walls:
        entry: dict[str, Any] = {"points": [pt(x, y) for x, y in pts], "thickness": t}
        if closed:
            entry["closed"] = True
        walls.append(entry)
    boxes = []
    for x0, y0, x1, y1 in floor.boxes:
        size = [_r(y1 - y0), _r(x1 - x0)] if transpose else [_r(x1 - x0), _r(y1 - y0)]
        boxes.append({"center": pt((x0 + x1) / 2, (y0 + y1) / 2), "size": size})
    sx, sy = pt(start[0], start[1])
    w, h = (floor.width, floor.length) if transpose else (floor.length, floor.width)
    corridor_text = "one corridor" if n_corridors == 1 else "two corridors"
    description = (
        f"Procedural office floor {name}: {w:g} x {h:g} m, {corridor_text}, "
        f"{n_rooms} rooms{', with cycles' if with_cycles else ', no cycles'}."
    )
    return {
        "format": FORMAT,
        "name": name,
        "description": description,
        "robot": {
            "start": {"x": sx, "y": sy, "heading_deg": 90.0 if transpose else 0.0},
            "radius": 0.25,
        },
        "walls": walls,
        "boxes": boxes,
    }
