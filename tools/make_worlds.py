"""Write the bundled worlds (thrunmap/worlds/*.yaml) from the floor plans below.

Run ``python tools/make_worlds.py`` from the repository root; the output is deterministic, so
re-running it leaves the files unchanged unless a plan here changed. docs/worlds.md lists the
measured grid statistics of each world.
"""

# Strategy: every plan is a few lines of axis-aligned wall runs with door gaps given as *clear*
# openings; the helpers shorten the wall pieces by half the thickness at each gap because the
# world format extends every wall segment by half its thickness at both ends. Furniture that
# must not create a cycle touches a wall face (2 cm gap at most), so its C-space blob merges
# with the wall's.

from __future__ import annotations

import sys
from itertools import pairwise
from pathlib import Path
from typing import Any

import yaml

T_OUT = 0.2  # outer walls
T_IN = 0.15  # partitions
TOUCH = 0.02  # gap between furniture and the wall face it stands against

Gap = tuple[float, float]


def _r(v: float) -> float:
    return round(float(v), 3)


class Plan:
    """A world document under construction."""

    def __init__(self, name: str, description: str) -> None:
        self.name = name
        self.description = description
        self.walls: list[dict[str, Any]] = []
        self.boxes: list[dict[str, Any]] = []
        self.doors: list[dict[str, Any]] = []
        self.people: list[dict[str, Any]] = []
        self.floor: list[dict[str, Any]] = []
        self.start: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def wall(self, pts: list[tuple[float, float]], t: float = T_IN, closed: bool = False) -> None:
        entry: dict[str, Any] = {"points": [[_r(x), _r(y)] for x, y in pts], "thickness": t}
        if closed:
            entry["closed"] = True
        self.walls.append(entry)

    def _run(self, a: float, b: float, gaps: list[Gap], t: float) -> list[tuple[float, float]]:
        pieces, cur = [], a
        for g0, g1 in sorted(gaps):
            end = g0 - t / 2
            if end > cur + 1e-9:
                pieces.append((cur, end))
            cur = g1 + t / 2
        if b > cur + 1e-9:
            pieces.append((cur, b))
        return pieces

    def hwall(
        self, y: float, x0: float, x1: float, gaps: list[Gap] | None = None, t: float = T_IN
    ) -> None:
        """A horizontal wall at ``y`` from ``x0`` to ``x1`` with clear openings ``gaps``."""
        for a, b in self._run(x0, x1, gaps or [], t):
            self.wall([(a, y), (b, y)], t)

    def vwall(
        self, x: float, y0: float, y1: float, gaps: list[Gap] | None = None, t: float = T_IN
    ) -> None:
        """A vertical wall at ``x`` from ``y0`` to ``y1`` with clear openings ``gaps``."""
        for a, b in self._run(y0, y1, gaps or [], t):
            self.wall([(x, a), (x, b)], t)

    def box(self, cx: float, cy: float, sx: float, sy: float, yaw: float = 0.0) -> None:
        entry: dict[str, Any] = {"center": [_r(cx), _r(cy)], "size": [_r(sx), _r(sy)]}
        if yaw:
            entry["yaw_deg"] = _r(yaw)
        self.boxes.append(entry)

    def door(
        self,
        a: tuple[float, float],
        b: tuple[float, float],
        *,
        open_: bool = True,
        schedule: list[tuple[float, bool]] | None = None,
        t: float = 0.05,
    ) -> None:
        entry: dict[str, Any] = {
            "from": [_r(a[0]), _r(a[1])],
            "to": [_r(b[0]), _r(b[1])],
            "thickness": t,
            "open": open_,
        }
        if schedule:
            entry["schedule"] = [{"t": _r(w), "open": o} for w, o in schedule]
        self.doors.append(entry)

    def person(
        self,
        waypoints: list[tuple[float, float]],
        *,
        speed: float = 0.7,
        pause: float = 2.0,
        loop: bool = False,
    ) -> None:
        self.people.append(
            {
                "waypoints": [[_r(x), _r(y)] for x, y in waypoints],
                "radius": 0.25,
                "speed": speed,
                "pause": pause,
                "loop": loop,
            }
        )

    def slip(self, cx: float, cy: float, sx: float, sy: float, slip: float) -> None:
        self.floor.append({"center": [_r(cx), _r(cy)], "size": [_r(sx), _r(sy)], "slip": slip})

    def as_dict(self) -> dict[str, Any]:
        x, y, h = self.start
        d: dict[str, Any] = {
            "format": "thrunmap-world/1",
            "name": self.name,
            "description": self.description,
            "robot": {"start": {"x": _r(x), "y": _r(y), "heading_deg": _r(h)}, "radius": 0.25},
            "walls": self.walls,
        }
        for key in ("boxes", "doors", "people", "floor"):
            if getattr(self, key):
                d[key] = getattr(self, key)
        return d


def against(face: float, depth: float, side: int) -> float:
    """Centre coordinate of furniture of ``depth`` standing against a wall face at ``face``;
    ``side`` +1 when the furniture lies on the positive side of the face."""
    return face + side * (TOUCH + depth / 2)


# --------------------------------------------------------------------------------------------
def map1() -> Plan:
    p = Plan(
        "map1",
        "Analogue of the 1994 AAAI mobile robot competition arena (Thrun 1998, "
        "map 1): a 32 x 23 m hall with an open area, partition walls forming rooms and a "
        "corridor, and free-standing partitions and tables that make about eight cycles.",
    )
    W, H = 32.0, 23.0
    p.wall([(0, 0), (W, 0), (W, H), (0, H)], T_OUT, closed=True)
    fo = T_OUT / 2  # inner face offset of the outer wall
    # Row of four rooms along the top; room B has two doors, rooms C and D share a door.
    p.hwall(16, 0, W, [(5.5, 6.5), (9.0, 10.0), (14.0, 15.0), (19.5, 20.5), (27.5, 28.5)])
    p.vwall(8, 16, H)
    p.vwall(16, 16, H)
    p.vwall(24, 16, H, [(19.5, 20.5)])
    # Two rooms in the lower right; room E also opens to the west.
    p.hwall(9, 22, W, [(24.0, 25.0), (29.5, 30.5)])
    p.vwall(27, 0, 9)
    p.vwall(22, 0, 9, [(2.0, 3.0)])
    # Free-standing partitions: a long one forming a corridor along the south wall, an L and a
    # straight screen in the open area.
    p.hwall(3.2, 3.0, 15.0)
    p.wall([(5.0, 7.0), (5.0, 11.0), (9.0, 11.0)])
    p.vwall(14.0, 7.5, 12.5)
    # Furniture: two free-standing tables, the rest against walls.
    p.box(18.5, 12.0, 2.0, 1.0)
    p.box(10.5, 6.5, 1.2, 1.2)
    p.box(against(fo, 0.5, +1), 20.0, 0.5, 1.5)  # cabinet, room A
    p.box(29.0, against(H - fo, 0.8, -1), 1.6, 0.8)  # desk, room D
    p.box(12.0, against(H - fo, 0.8, -1), 2.4, 0.8)  # bench, room B
    p.box(24.5, against(fo, 0.8, +1), 2.0, 0.8)  # table, room E
    p.box(against(W - fo, 0.6, -1), 4.5, 0.6, 1.2)  # cabinet, room F
    p.box(3.5, against(H - fo, 0.8, -1), 2.0, 0.8)  # desk, room A
    p.box(22.0, against(H - fo, 0.8, -1), 1.6, 0.8)  # desk, room C
    p.box(against(W - fo, 0.6, -1), 12.5, 0.6, 3.0)  # shelves, open area
    p.box(27.0, against(9.0 + T_IN / 2, 0.6, +1), 2.5, 0.6)  # counter, open area
    p.box(against(22.0 - T_IN / 2, 0.6, -1), 6.5, 0.6, 2.0)  # lockers, open area
    p.box(against(fo, 0.6, +1), 8.0, 0.6, 2.0)  # cabinet, open area
    p.box(against(8.0 + T_IN / 2, 0.4, +1), 19.5, 0.4, 2.0)  # shelf, room B
    p.slip(9.0, 1.6, 10.0, 2.4, 3.0)  # polished floor in the south corridor
    p.slip(20.0, 20.0, 3.0, 3.0, 2.5)  # rug in room C
    p.person([(17.0, 14.2), (30.0, 14.2)], speed=0.6, pause=3.0)
    p.person([(2.0, 6.0), (2.0, 13.5), (11.0, 13.5)], speed=0.8, pause=2.0)
    p.start = (16.5, 10.5, 0.0)
    return p


def map2() -> Plan:
    p = Plan(
        "map2",
        "Analogue of the office wing of Thrun 1998, map 2: a 2 m corridor with "
        "offices on both sides, each with one 0.9-1.0 m door and furniture against the "
        "walls, so the free space has no cycles.",
    )
    W, H = 27.5, 12.0
    y0, y1 = 5.0, 7.0  # corridor walls
    fo = T_OUT / 2
    fi = T_IN / 2
    p.wall([(0, 0), (W, 0), (W, H), (0, H)], T_OUT, closed=True)
    south = [0.0, 4.0, 8.0, 12.0, 15.5, 19.5, 23.0, W]
    north = [0.0, 4.5, 8.5, 12.5, 16.5, 20.0, 23.5, W]
    s_doors = [(a + 0.6, a + 1.55) for a in south[:-1]]
    n_doors = [(b - 1.6, b - 0.6) for b in north[1:]]
    p.hwall(y0, 0, W, s_doors)
    p.hwall(y1, 0, W, n_doors)
    for x in south[1:-1]:
        p.vwall(x, 0, y0)
    for x in north[1:-1]:
        p.vwall(x, y1, H)
    # Furniture: a desk against the back wall, a cabinet in the far corner, shelves.
    for i, (a, b) in enumerate(pairwise(south)):
        w = b - a
        p.box(a + w / 2 + 0.3, against(fo, 0.8, +1), min(1.8, w - 1.2), 0.8)
        p.box(against(b - (fo if b == W else fi), 0.5, -1), against(y0 - fi, 1.0, -1), 0.5, 1.0)
        if i % 2 == 0:
            p.box(against(a + (fo if a == 0 else fi), 0.4, +1), 1.8, 0.4, 1.6)
    for i, (a, b) in enumerate(pairwise(north)):
        w = b - a
        p.box(a + w / 2 - 0.3, against(H - fo, 0.8, -1), min(1.8, w - 1.2), 0.8)
        p.box(against(a + (fo if a == 0 else fi), 0.5, +1), against(y1 + fi, 1.0, +1), 0.5, 1.0)
        if i % 2 == 1:
            p.box(against(b - (fo if b == W else fi), 0.4, -1), 9.8, 0.4, 1.6)
    # A bench in the corridor's dead end.
    p.box(against(fo, 0.45, +1), 6.0, 0.45, 1.2)
    p.start = (3.0, 6.0, 0.0)
    return p


def map3() -> Plan:
    p = Plan(
        "map3",
        "Analogue of the lab floor of Thrun 1998, map 3: a large open lab with "
        "one free-standing bench island (the single cycle), a corridor and four rooms "
        "off it, benches and cabinets along the walls.",
    )
    W, H = 28.0, 20.0
    fo, fi = T_OUT / 2, T_IN / 2
    p.wall([(0, 0), (W, 0), (W, H), (0, H)], T_OUT, closed=True)
    xl, xc = 15.0, 17.0  # lab east wall, corridor east wall
    p.vwall(xl, 0, H, [(9.0, 10.2)])
    p.vwall(xc, 0, H, [(2.0, 3.0), (7.0, 8.0), (12.0, 13.0), (17.0, 18.0)])
    for y in (5.0, 10.0, 15.0):
        p.hwall(y, xc, W)
    # The lab: a bench island in the middle, benches along the walls.
    p.box(7.0, 10.0, 6.0, 1.4)
    p.box(7.5, against(fo, 0.8, +1), 9.0, 0.8)
    p.box(7.5, against(H - fo, 0.8, -1), 9.0, 0.8)
    p.box(against(fo, 0.7, +1), 10.0, 0.7, 5.0)
    p.box(against(xl - fi, 0.6, -1), 3.0, 0.6, 2.0)
    p.box(against(xl - fi, 0.6, -1), 16.5, 0.6, 2.0)
    p.box(against(fo, 0.6, +1), 3.0, 0.6, 2.0)
    p.box(against(fo, 0.6, +1), 16.5, 0.6, 2.0)
    # Rooms: a desk against the back (east) wall and a cabinet each.
    for y in (0.0, 5.0, 10.0, 15.0):
        p.box(against(W - fo, 0.8, -1), y + 2.5, 0.8, 2.0)
        top = y + 5.0 - (fo if y == 15.0 else fi)
        p.box(23.0, against(top, 0.5, -1), 1.5, 0.5)
        p.box(21.0, against(y + (fo if y == 0.0 else fi), 0.4, +1), 1.5, 0.4)
    p.slip(7.0, 5.0, 4.0, 2.0, 3.0)
    p.start = (3.0, 5.0, 0.0)
    return p


def loop() -> Plan:
    p = Plan(
        "loop",
        "Analogue of the 60 x 20 m corridor loop of Thrun 1998 (section 4): a "
        "2 m wide featureless corridor round a closed block, 156 m along its centreline, "
        "with a few shallow door recesses; one cycle.",
    )
    W, H = 61.0, 21.0
    d = 2.0  # corridor width between wall centres
    depth, width = 0.5, 1.2
    recess_x = [12.0, 30.5, 49.0]

    def notched_edge(y: float, out: float) -> list[tuple[float, float]]:
        pts: list[tuple[float, float]] = []
        for x in recess_x:
            pts += [
                (x - width / 2, y),
                (x - width / 2, y + out),
                (x + width / 2, y + out),
                (x + width / 2, y),
            ]
        return pts

    outer = [
        (0.0, 0.0),
        *notched_edge(0.0, -depth),
        (W, 0.0),
        (W, H),
        *reversed(notched_edge(H, depth)),
        (0.0, H),
    ]
    p.wall(outer, T_OUT, closed=True)
    p.wall([(d, d), (W - d, d), (W - d, H - d), (d, H - d)], T_OUT, closed=True)
    p.start = (5.0, 1.0, 0.0)
    return p


def campus() -> Plan:
    p = Plan(
        "campus",
        "Analogue of the large building floor of Thrun 1998 (Fig. 4): a "
        "105 x 63 m floor with a ring corridor, rooms along the outside walls and a grid "
        "of corridors between blocks of offices.",
    )
    W, H = 105.0, 63.0
    fo, fi = T_OUT / 2, T_IN / 2
    p.wall([(0, 0), (W, 0), (W, H), (0, H)], T_OUT, closed=True)
    ring_out, cw = 6.0, 2.5  # rooms 6 m deep along the outside, ring corridor 2.5 m
    ri = ring_out + cw

    # --- outer rooms: partitions every ~4.5 m, door near each room's left end ------------
    def spans(a: float, b: float, target: float) -> list[float]:
        n = max(1, round((b - a) / target))
        return [a + (b - a) * i / n for i in range(n + 1)]

    xs = spans(ring_out, W - ring_out, 4.5)
    ys = spans(ring_out, H - ring_out, 4.5)
    gaps_x = [(a + 0.8, a + 1.8) for a in xs[:-1]]
    gaps_y = [(a + 0.8, a + 1.8) for a in ys[:-1]]
    p.hwall(ring_out, ring_out, W - ring_out, gaps_x)
    p.hwall(H - ring_out, ring_out, W - ring_out, gaps_x)
    p.vwall(ring_out, ring_out, H - ring_out, gaps_y)
    p.vwall(W - ring_out, ring_out, H - ring_out, gaps_y)
    for x in xs:
        p.vwall(x, 0, ring_out)
        p.vwall(x, H - ring_out, H)
    for y in ys[1:-1]:
        p.hwall(y, 0, ring_out)
        p.hwall(y, W - ring_out, W)
    for a, b in pairwise(xs):
        p.box((a + b) / 2 + 0.5, against(fo, 0.8, +1), 1.6, 0.8)
        p.box((a + b) / 2 + 0.5, against(H - fo, 0.8, -1), 1.6, 0.8)
    for a, b in pairwise(ys):
        p.box(against(fo, 0.8, +1), (a + b) / 2 + 0.5, 0.8, 1.6)
        p.box(against(W - fo, 0.8, -1), (a + b) / 2 + 0.5, 0.8, 1.6)
    # --- inner blocks: 4 x 3 blocks between 2.2 m corridors --------------------------------
    gx, gy = 2.2, 2.2
    x_lo, x_hi, y_lo, y_hi = ri, W - ri, ri, H - ri
    bw = (x_hi - x_lo - 3 * gx) / 4
    bh = (y_hi - y_lo - 2 * gy) / 3
    for i in range(4):
        for j in range(3):
            bx0 = x_lo + i * (bw + gx)
            by0 = y_lo + j * (bh + gy)
            bx1, by1 = bx0 + bw, by0 + bh
            if (i, j) == (1, 1):
                # a lecture hall with two doors on the south and one on the north
                p.hwall(by0, bx0, bx1, [(bx0 + 2.0, bx0 + 3.5), (bx1 - 3.5, bx1 - 2.0)])
                p.hwall(by1, bx0, bx1, [(bx0 + bw / 2 - 0.75, bx0 + bw / 2 + 0.75)])
                p.vwall(bx0, by0, by1)
                p.vwall(bx1, by0, by1)
                # rows of seats fixed to the west wall, an aisle along the east wall
                row = bw - 4.0
                for k in range(4):
                    p.box(bx0 + T_IN / 2 + row / 2, by0 + 3.0 + 2.2 * k, row, 0.6)
                continue
            rx = spans(bx0, bx1, 4.2)
            ym = (by0 + by1) / 2
            p.hwall(by0, bx0, bx1, [(a + 0.6, a + 1.6) for a in rx[:-1]])
            p.hwall(by1, bx0, bx1, [(b - 1.6, b - 0.6) for b in rx[1:]])
            p.vwall(bx0, by0, by1)
            p.vwall(bx1, by0, by1)
            p.hwall(ym, bx0, bx1)
            for x in rx[1:-1]:
                p.vwall(x, by0, by1)
            for a, b in pairwise(rx):
                p.box((a + b) / 2 + 0.4, against(ym - fi, 0.8, -1), 1.6, 0.8)
                p.box((a + b) / 2 - 0.4, against(ym + fi, 0.8, +1), 1.6, 0.8)
    p.slip(W / 2, ring_out + cw / 2, 20.0, cw, 3.0)
    p.start = (ring_out + cw / 2, 20.0, 90.0)
    return p


def door() -> Plan:
    p = Plan(
        "door",
        "A lab (8 x 6 m) and a corridor (12 x 2 m) joined by one 1 m door that "
        "closes at t = 120 s, and a longer way round through a side corridor; tests "
        "re-planning when a door closes (Thrun 1998, section 3.2).",
    )
    fo, fi = T_OUT / 2, T_IN / 2
    p.wall([(0, 0), (9.6, 0), (9.6, 6), (12, 6), (12, 8), (0, 8)], T_OUT, closed=True)
    door_gap = (2.5, 3.5)
    p.hwall(6.0, 0.0, 8.0, [door_gap])
    p.vwall(8.0, 0.0, 6.0, [(0.6, 1.6)])
    p.door((door_gap[0], 6.0), (door_gap[1], 6.0), open_=True, schedule=[(120.0, False)])
    p.box(4.5, against(fo, 0.8, +1), 3.0, 0.8)  # bench
    p.box(against(fo, 0.6, +1), 4.0, 0.6, 1.2)  # cabinet
    p.box(6.5, against(6.0 - fi, 0.6, -1), 1.2, 0.6)  # shelf
    p.start = (2.0, 2.5, 90.0)
    return p


PLANS = [map1, map2, map3, loop, campus, door]


def main(argv: list[str]) -> int:
    root = Path(__file__).resolve().parents[1]
    out = Path(argv[1]) if len(argv) > 1 else root / "thrunmap" / "worlds"
    out.mkdir(parents=True, exist_ok=True)
    for make in PLANS:
        plan = make()
        text = yaml.safe_dump(plan.as_dict(), sort_keys=False, default_flow_style=None, width=100)
        (out / f"{plan.name}.yaml").write_text(text)
        print(f"wrote {out / (plan.name + '.yaml')}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
