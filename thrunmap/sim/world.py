"""Indoor worlds: the world file format, its validation, and the obstacle state at a time.

A world is a floor plan in metres (format ``thrunmap-world/1``, YAML; docs/worlds.md is the
reference): walls as polylines with a thickness, furniture as (rotated) boxes, doors that open
and close on a schedule, people walking between waypoints, floor patches where the wheels slip
more, the robot's start pose and radius, and optionally a list of tour waypoints.

Every solid thing becomes one of two primitives, an oriented box or a circle, so distances,
rasterisation and ray casting need closed forms for just those two.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from ..errors import WorldError
from ..geometry import Pose

__all__ = [
    "FORMAT",
    "Boxes",
    "Door",
    "FloorPatch",
    "Obstacles",
    "Person",
    "World",
    "world_from_dict",
    "world_from_text",
    "world_variant",
]

FORMAT = "thrunmap-world/1"
DEFAULT_ROBOT_RADIUS = 0.25


@dataclass(frozen=True)
class Boxes:
    """Oriented boxes.

    centre (N, 2) metres, half (N, 2) half-extents along the box axes,
    yaw (N,) radians (box x axis against world x).

    Attributes
    ----------
    centre : (N, 2) ndarray of float64
        Box centres, world frame, metres.
    half : (N, 2) ndarray of float64
        Half-extents along each box's own x and y axes, metres.
    yaw : (N,) ndarray of float64
        Angle of each box's x axis against world x, radians.
    """

    centre: NDArray[np.float64]
    half: NDArray[np.float64]
    yaw: NDArray[np.float64]

    @classmethod
    def empty(cls) -> Boxes:
        """Return a set of no boxes."""
        return cls(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0))

    @classmethod
    def concat(cls, parts: Sequence[Boxes]) -> Boxes:
        """Join sets of boxes into one, in order.

        Parameters
        ----------
        parts : sequence of Boxes
            The sets to join (may be empty).

        Returns
        -------
        Boxes
            All their boxes, world frame.
        """
        if not parts:
            return cls.empty()
        return cls(
            np.concatenate([p.centre for p in parts]).reshape(-1, 2),
            np.concatenate([p.half for p in parts]).reshape(-1, 2),
            np.concatenate([p.yaw for p in parts]),
        )

    def __len__(self) -> int:
        """Return the number of boxes."""
        return len(self.yaw)

    def corners(self) -> NDArray[np.float64]:
        """Return the boxes' corners.

        Returns
        -------
        (N, 4, 2) ndarray of float64
            Corner points in the world frame, metres, counter-clockwise from the box's
            (-x, -y) corner.
        """
        signs = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=float)
        local = signs[None, :, :] * self.half[:, None, :]
        c, s = np.cos(self.yaw)[:, None], np.sin(self.yaw)[:, None]
        x = c * local[..., 0] - s * local[..., 1] + self.centre[:, None, 0]
        y = s * local[..., 0] + c * local[..., 1] + self.centre[:, None, 1]
        return np.stack([x, y], axis=-1)


@dataclass(frozen=True)
class Obstacles:
    """Everything solid at one instant: oriented boxes and circles (centre (M, 2), radius (M,)).

    Attributes
    ----------
    boxes : Boxes
        Walls, furniture and closed doors, world frame.
    circle_centre : (M, 2) ndarray of float64
        Centres of the circles (people), world frame, metres.
    circle_radius : (M,) ndarray of float64
        Their radii, metres.
    """

    boxes: Boxes
    circle_centre: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 2)))
    circle_radius: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))

    def distance(self, x: float, y: float) -> float:
        """Return the exact distance (m) from the point to the nearest obstacle; 0 inside one.

        Parameters
        ----------
        x, y : float
            The point, world frame, metres.

        Returns
        -------
        float
            Distance in metres; ``inf`` when there are no obstacles.
        """
        best = math.inf
        b = self.boxes
        if len(b):
            px, py = x - b.centre[:, 0], y - b.centre[:, 1]
            c, s = np.cos(b.yaw), np.sin(b.yaw)
            lx = np.maximum(np.abs(c * px + s * py) - b.half[:, 0], 0.0)
            ly = np.maximum(np.abs(-s * px + c * py) - b.half[:, 1], 0.0)
            best = float(np.min(np.hypot(lx, ly)))
        if len(self.circle_radius):
            d = np.hypot(x - self.circle_centre[:, 0], y - self.circle_centre[:, 1])
            best = min(best, float(np.min(np.maximum(d - self.circle_radius, 0.0))))
        return best


@dataclass(frozen=True)
class Door:
    """A door leaf filling the gap from ``a`` to ``b`` when closed.

    ``schedule`` holds (time in seconds, open) changes, sorted by time.

    Attributes
    ----------
    a, b : tuple of 2 float
        The ends of the doorway, world frame, metres.
    thickness : float
        Thickness of the leaf, metres.
    open : bool
        Whether the door is open before the first scheduled change.
    schedule : tuple of (float, bool)
        (time in seconds, open) changes, sorted by time.
    """

    a: tuple[float, float]
    b: tuple[float, float]
    thickness: float
    open: bool
    schedule: tuple[tuple[float, bool], ...] = ()

    def is_open(self, t: float) -> bool:
        """Return whether the door is open at time ``t`` seconds (after the changes up to ``t``).

        Parameters
        ----------
        t : float
            Time, seconds.

        Returns
        -------
        bool
            The state set by the last scheduled change at or before ``t``, else ``open``.
        """
        state = self.open
        for when, is_open in self.schedule:
            if t >= when:
                state = is_open
        return state

    def box(self) -> Boxes:
        """Return the closed leaf as one box, world frame, metres."""
        return _segment_boxes([self.a, self.b], self.thickness, extend=False)


@dataclass(frozen=True)
class Person:
    """A person: a circle walking its waypoints.

    At ``speed`` m/s, pausing ``pause`` s at each,
    back and forth (``loop: false``) or round (``loop: true``).

    Attributes
    ----------
    waypoints : tuple of (float, float)
        The points walked between, world frame, metres.
    radius : float
        Radius of the person's circle, metres.
    speed : float
        Walking speed, m/s.
    pause : float
        Time spent at each waypoint, seconds.
    loop : bool
        Walk round (last waypoint back to the first) instead of back and forth.
    """

    waypoints: tuple[tuple[float, float], ...]
    radius: float = 0.25
    speed: float = 0.7
    pause: float = 1.0
    loop: bool = False


@dataclass(frozen=True)
class FloorPatch:
    """An axis-aligned floor patch where odometry noise is multiplied by ``slip``.

    Attributes
    ----------
    xmin, ymin, xmax, ymax : float
        The patch's bounds, world frame, metres.
    slip : float
        Factor on the odometry noise inside the patch.
    """

    xmin: float
    ymin: float
    xmax: float
    ymax: float
    slip: float

    def contains(self, x: float, y: float) -> bool:
        """Return whether the point (world frame, metres) lies in the patch, bounds included."""
        return self.xmin <= x <= self.xmax and self.ymin <= y <= self.ymax


@dataclass(frozen=True)
class World:
    """A parsed, validated world.

    ``static`` holds walls and furniture; doors and people are
    kept apart because they change in time. ``source`` is the YAML text it was read from.

    Attributes
    ----------
    name : str
        The world's name.
    description : str
        Free text from the world file.
    static : Boxes
        Walls and furniture, world frame, metres.
    doors : tuple of Door
        The doors, with their schedules.
    people : tuple of Person
        The people walking in the world.
    floor : tuple of FloorPatch
        Patches where odometry noise is larger.
    start : Pose
        The robot's start pose, world frame, metres and radians.
    robot_radius : float
        The robot's radius, metres.
    tour : tuple of (float, float)
        Tour waypoints, world frame, metres (empty when the file gives none).
    source : str
        The YAML text the world was read from.
    furniture_count : int
        Number of ``boxes`` entries in the file.
    """

    name: str
    description: str
    static: Boxes
    doors: tuple[Door, ...]
    people: tuple[Person, ...]
    floor: tuple[FloorPatch, ...]
    start: Pose
    robot_radius: float
    tour: tuple[tuple[float, float], ...]
    source: str
    furniture_count: int = 0

    def obstacles(
        self, t: float = 0.0, *, people_xy: NDArray[np.float64] | None = None
    ) -> Obstacles:
        """Return the solid obstacles at time ``t`` seconds.

        Static boxes, closed doors, and people at
        ``people_xy`` ((P, 2) metres; None leaves people out).

        Parameters
        ----------
        t : float
            Time, seconds, for the doors' schedules.
        people_xy : (P, 2) ndarray of float64, optional
            Positions of the world's people, world frame, metres; None leaves people out.

        Returns
        -------
        Obstacles
            Everything solid at ``t``, world frame.
        """
        closed = [d.box() for d in self.doors if not d.is_open(t)]
        boxes = Boxes.concat([self.static, *closed]) if closed else self.static
        if people_xy is None or not self.people:
            return Obstacles(boxes)
        radii = np.array([p.radius for p in self.people], dtype=float)
        return Obstacles(boxes, np.asarray(people_xy, dtype=float).reshape(-1, 2), radii)

    def bounds(self) -> tuple[float, float, float, float]:
        """Return the bounding box of everything in the world.

        Returns
        -------
        tuple of 4 float
            (xmin, ymin, xmax, ymax) of everything in the world, doors included, metres,
            world frame (the start pose and people's waypoints count too).
        """
        all_boxes = Boxes.concat([self.static, *[d.box() for d in self.doors]])
        pts = [all_boxes.corners().reshape(-1, 2)] if len(all_boxes) else []
        pts.append(np.array([[self.start.x, self.start.y]]))
        for p in self.people:
            pts.append(np.asarray(p.waypoints, dtype=float))
        allp = np.concatenate(pts)
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])

    def slip_at(self, x: float, y: float) -> float:
        """Return the odometry noise multiplier at a point.

        1 outside every patch; patches multiply.

        Parameters
        ----------
        x, y : float
            The point, world frame, metres.

        Returns
        -------
        float
            The product of the ``slip`` of every patch holding the point.
        """
        factor = 1.0
        for patch in self.floor:
            if patch.contains(x, y):
                factor *= patch.slip
        return factor


def _segment_boxes(
    points: Sequence[Sequence[float]], thickness: float, *, extend: bool = True
) -> Boxes:
    """Return boxes for a polyline's segments, ``extend``-ed by half the thickness (no notch)."""
    p = np.asarray(points, dtype=float)
    a, b = p[:-1], p[1:]
    d = b - a
    length = np.hypot(d[:, 0], d[:, 1])
    keep = length > 1e-9
    a, d, length = a[keep], d[keep], length[keep]
    ext = thickness / 2.0 if extend else 0.0
    half = np.stack([length / 2.0 + ext, np.full(len(length), thickness / 2.0)], axis=1)
    return Boxes(a + d / 2.0, half, np.arctan2(d[:, 1], d[:, 0]))


class _Fields:
    """Reads typed fields from one mapping of the world file, with errors that say where."""

    def __init__(self, data: Any, where: str, origin: str) -> None:
        if not isinstance(data, Mapping):
            raise WorldError(f"{origin}: {where} must be a mapping, got {type(data).__name__}.")
        self.data, self.where, self.origin = data, where, origin

    def fail(self, msg: str) -> WorldError:
        return WorldError(f"{self.origin}: {self.where}: {msg}")

    def number(self, key: str, default: float | None = None, *, positive: bool = False) -> float:
        value = self.data.get(key, default)
        if value is None:
            raise self.fail(f"missing '{key}'.")
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(value)
        ):
            raise self.fail(f"'{key}' must be a finite number, got {value!r}.")
        if positive and value <= 0:
            raise self.fail(f"'{key}' must be positive, got {value!r}.")
        return float(value)

    def flag(self, key: str, default: bool) -> bool:
        value = self.data.get(key, default)
        if not isinstance(value, bool):
            raise self.fail(f"'{key}' must be true or false, got {value!r}.")
        return value

    def point(self, key: str) -> tuple[float, float]:
        return _point(self.data.get(key), f"{self.where}.{key}", self.origin)

    def points(self, key: str, minimum: int) -> tuple[tuple[float, float], ...]:
        value = self.data.get(key)
        if not isinstance(value, list) or len(value) < minimum:
            raise self.fail(f"'{key}' must be a list of at least {minimum} [x, y] points.")
        return tuple(
            _point(v, f"{self.where}.{key}[{i}]", self.origin) for i, v in enumerate(value)
        )

    def items(self, key: str) -> list[Any]:
        value = self.data.get(key, [])
        if not isinstance(value, list):
            raise self.fail(f"'{key}' must be a list.")
        return value


def _point(value: Any, where: str, origin: str) -> tuple[float, float]:
    ok = (
        isinstance(value, (list, tuple))
        and len(value) == 2
        and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        and all(math.isfinite(v) for v in value)
    )
    if not ok:
        raise WorldError(f"{origin}: {where} must be a point [x, y] in metres, got {value!r}.")
    return (float(value[0]), float(value[1]))


_TOP_KEYS = {
    "format",
    "name",
    "description",
    "robot",
    "walls",
    "boxes",
    "doors",
    "people",
    "floor",
    "tour",
}


def world_from_dict(data: Any, *, origin: str = "<world>", source: str = "") -> World:
    """Validate a parsed world document and build the :class:`World`.

    Raises :class:`WorldError` naming the file, the entry and the problem.

    Parameters
    ----------
    data : Any
        The parsed YAML document (format ``thrunmap-world/1``, docs/worlds.md).
    origin : str
        Where it came from (a file name), for error messages and the default name.
    source : str
        The YAML text, kept as :attr:`World.source`.

    Returns
    -------
    World
        The world, lengths in metres, angles converted from degrees to radians.

    Raises
    ------
    WorldError
        Naming the file, the entry and the problem.
    """
    top = _Fields(data, "top level", origin)
    fmt = data.get("format")
    if fmt != FORMAT:
        raise top.fail(f"'format' must be '{FORMAT}', got {fmt!r}.")
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise top.fail(f"unknown keys {unknown}; allowed: {sorted(_TOP_KEYS)}.")
    name = str(data.get("name", Path(origin).stem))

    robot = _Fields(data.get("robot", {}), "robot", origin)
    radius = robot.number("radius", DEFAULT_ROBOT_RADIUS, positive=True)
    start_f = _Fields(robot.data.get("start"), "robot.start", origin)
    start = Pose(
        start_f.number("x"), start_f.number("y"), math.radians(start_f.number("heading_deg", 0.0))
    )

    parts: list[Boxes] = []
    for i, w in enumerate(top.items("walls")):
        wf = _Fields(w, f"walls[{i}]", origin)
        pts = list(wf.points("points", 2))
        if wf.flag("closed", False):
            pts.append(pts[0])
        parts.append(_segment_boxes(pts, wf.number("thickness", 0.1, positive=True)))
    furniture = top.items("boxes")
    for i, b in enumerate(furniture):
        bf = _Fields(b, f"boxes[{i}]", origin)
        cx, cy = bf.point("center")
        size = bf.point("size")
        if min(size) <= 0:
            raise bf.fail(f"'size' must be positive, got {list(size)}.")
        parts.append(
            Boxes(
                np.array([[cx, cy]]),
                np.array([size]) / 2.0,
                np.array([math.radians(bf.number("yaw_deg", 0.0))]),
            )
        )

    doors = []
    for i, d in enumerate(top.items("doors")):
        df = _Fields(d, f"doors[{i}]", origin)
        schedule = []
        for j, entry in enumerate(df.items("schedule")):
            ef = _Fields(entry, f"doors[{i}].schedule[{j}]", origin)
            schedule.append((ef.number("t"), ef.flag("open", True)))
        times = [s[0] for s in schedule]
        if times != sorted(times):
            raise df.fail("'schedule' times must increase.")
        doors.append(
            Door(
                df.point("from"),
                df.point("to"),
                df.number("thickness", 0.05, positive=True),
                df.flag("open", True),
                tuple(schedule),
            )
        )

    people = []
    for i, p in enumerate(top.items("people")):
        pf = _Fields(p, f"people[{i}]", origin)
        people.append(
            Person(
                pf.points("waypoints", 2),
                pf.number("radius", 0.25, positive=True),
                pf.number("speed", 0.7, positive=True),
                pf.number("pause", 1.0),
                pf.flag("loop", False),
            )
        )

    floor = []
    for i, f in enumerate(top.items("floor")):
        ff = _Fields(f, f"floor[{i}]", origin)
        (cx, cy), (sx, sy) = ff.point("center"), ff.point("size")
        if min(sx, sy) <= 0:
            raise ff.fail(f"'size' must be positive, got {[sx, sy]}.")
        floor.append(
            FloorPatch(
                cx - sx / 2, cy - sy / 2, cx + sx / 2, cy + sy / 2, ff.number("slip", positive=True)
            )
        )

    tour = top.points("tour", 1) if "tour" in data else ()
    static = Boxes.concat(parts)
    if len(static) == 0:
        raise top.fail("the world has no walls or boxes; add at least one wall.")
    clearance = Obstacles(static).distance(start.x, start.y)
    if clearance < radius:
        raise robot.fail(
            f"the start ({start.x:g}, {start.y:g}) is {max(clearance, 0.0):.2f} m from a wall or "
            f"box, less than the robot's radius {radius:g} m; move 'start' into free space."
        )
    return World(
        name,
        str(data.get("description", "")),
        static,
        tuple(doors),
        tuple(people),
        tuple(floor),
        start,
        radius,
        tuple(tour),
        source,
        len(furniture),
    )


def world_from_text(text: str, *, origin: str = "<world>") -> World:
    """Parse a world file's YAML text.

    Parameters
    ----------
    text : str
        The world file's YAML.
    origin : str
        Where it came from (a file name), for error messages.

    Returns
    -------
    World
        The validated world.

    Raises
    ------
    WorldError
        When the text is not YAML or not a valid world.
    """
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        first = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise WorldError(f"{origin}: not valid YAML ({first}).") from err
    return world_from_dict(data, origin=origin, source=text)


def world_variant(
    world: World,
    *,
    robot_radius: float | None = None,
    people: bool = True,
    doors: str = "schedule",
    turn_deg: float = 0.0,
) -> World:
    """Return ``world`` with the robot, people or doors changed, or the whole world turned.

    ``world`` with the robot's radius replaced, its people left out (``people=False``),
    every door held ``"open"`` or ``"closed"`` for the whole run, or everything turned by
    ``turn_deg`` about the world's origin (the same building in another orientation, to
    check that what is made of it does not depend on how it lies on a grid; named
    ``"NAME turned DEG deg"``, since its frame is another); the YAML text
    is edited the same way, so the log's attached world says what was simulated. Floor
    patches are axis-aligned boxes: turned, each keeps its size about its turned centre.

    Parameters
    ----------
    world : World
        The world to vary.
    robot_radius : float, optional
        A new robot radius, metres (None keeps the world's).
    people : bool
        Keep the world's people.
    doors : {"schedule", "open", "closed"}
        Keep the doors' schedules, or hold every door open or closed.
    turn_deg : float
        Degrees to turn the world by, counter-clockwise about its origin (0: as it is).

    Returns
    -------
    World
        The varied world, its ``source`` the edited YAML.

    Raises
    ------
    ValueError
        When ``doors`` is none of the three choices.
    """
    data = yaml.safe_load(world.source)
    if robot_radius is not None:
        data.setdefault("robot", {})["radius"] = robot_radius
    if not people:
        data.pop("people", None)
    if doors != "schedule":
        if doors not in ("open", "closed"):
            raise ValueError(f"doors must be 'schedule', 'open' or 'closed', got {doors!r}")
        for d in data.get("doors") or []:
            d["open"] = doors == "open"
            d.pop("schedule", None)
    if turn_deg:
        # Another orientation is another frame: the world gets its own name, so that a map of
        # it is not scored against, or continued with, a log of the world as it lay.
        _turn(data, turn_deg)
        data["name"] = f"{world.name} turned {turn_deg:g} deg"
    text = yaml.safe_dump(data, sort_keys=False)
    return world_from_dict(data, origin=world.name, source=text)


def _turn(data: dict[str, Any], degrees: float) -> None:
    """Turn a parsed world document by ``degrees`` about its origin, in place."""
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))

    def turn(p: Any) -> list[float]:
        x, y = float(p[0]), float(p[1])
        return [c * x - s * y, s * x + c * y]

    for wall in data.get("walls") or []:
        wall["points"] = [turn(p) for p in wall["points"]]
    for box in data.get("boxes") or []:
        box["center"] = turn(box["center"])
        box["yaw_deg"] = float(box.get("yaw_deg", 0.0)) + degrees
    for door in data.get("doors") or []:
        door["from"], door["to"] = turn(door["from"]), turn(door["to"])
    for person in data.get("people") or []:
        person["waypoints"] = [turn(p) for p in person["waypoints"]]
    for patch in data.get("floor") or []:
        patch["center"] = turn(patch["center"])
    if data.get("tour"):
        data["tour"] = [turn(p) for p in data["tour"]]
    start = (data.get("robot") or {}).get("start")
    if start:
        start["x"], start["y"] = turn([start["x"], start["y"]])
        start["heading_deg"] = float(start.get("heading_deg", 0.0)) + degrees
