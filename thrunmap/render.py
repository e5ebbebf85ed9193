"""Pictures for people: worlds and grids as PNG images (row 0 at the bottom, as in the map)."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw

from .geometry import GridSpec
from .raster import cspace_grid, obstacle_grid, world_grid_spec
from .world import World

__all__ = [
    "atomic_save_image",
    "render_exploration",
    "render_interpretation_sheet",
    "render_localization",
    "render_loss_plot",
    "render_map",
    "render_plan",
    "render_relief",
    "render_run",
    "render_scan_panel",
    "render_topology_panels",
    "render_world",
]


def atomic_save_image(image: Image.Image, path: Path) -> None:
    """Save a PIL image through a temporary name, so a failure leaves no partial file."""
    tmp = path.with_name(path.name + ".part")
    image.save(tmp, format="PNG", optimize=False)
    os.replace(tmp, path)


def _scale_for(spec: GridSpec, target: int = 1200) -> int:
    return max(1, min(8, target // max(spec.rows, spec.cols)))


def render_world(world: World, *, resolution: float = 0.05, t: float = 0.0) -> Image.Image:
    """The world at time ``t``: obstacles black, C-space margin grey, free white, slip patches
    tinted, open doors green, closed doors red, people's routes blue, the start pose orange."""
    spec = world_grid_spec(world, resolution)
    obst = obstacle_grid(world, spec, t=t)
    cspace = cspace_grid(world, spec, t=t)
    rgb: NDArray[np.uint8] = np.full((*spec.shape, 3), 255, dtype=np.uint8)
    xs, ys = spec.cell_centres()
    for patch in world.floor:
        inside = (xs >= patch.xmin) & (xs <= patch.xmax) & (ys >= patch.ymin) & (ys <= patch.ymax)
        rgb[inside] = (255, 236, 200)
    rgb[cspace & ~obst] = (200, 200, 200)
    rgb[obst] = (0, 0, 0)
    scale = _scale_for(spec)
    img = Image.fromarray(rgb[::-1]).resize(
        (spec.cols * scale, spec.rows * scale), Image.Resampling.NEAREST
    )
    draw = ImageDraw.Draw(img)

    def px(x: float, y: float) -> tuple[float, float]:
        return (
            (x - spec.origin_x) / resolution * scale,
            (spec.rows - (y - spec.origin_y) / resolution) * scale,
        )

    for door in world.doors:
        colour = (0, 170, 0) if door.is_open(t) else (220, 0, 0)
        draw.line([px(*door.a), px(*door.b)], fill=colour, width=max(2, scale))
    for person in world.people:
        pts = [px(*p) for p in person.waypoints]
        if person.loop:
            pts.append(pts[0])
        draw.line(pts, fill=(40, 90, 230), width=max(1, scale // 2))
    sx, sy = px(world.start.x, world.start.y)
    r = world.robot_radius / resolution * scale
    draw.ellipse([sx - r, sy - r, sx + r, sy + r], outline=(255, 120, 0), width=max(2, scale // 2))
    hx = sx + r * 1.6 * np.cos(world.start.theta)
    hy = sy - r * 1.6 * np.sin(world.start.theta)
    draw.line([(sx, sy), (hx, hy)], fill=(255, 120, 0), width=max(2, scale // 2))
    return img


def render_run(
    world: World | None,
    *,
    truth_xy: NDArray[np.float64] | None,
    odom_xy: NDArray[np.float64] | None,
    scan_points: NDArray[np.float64] | None = None,
    resolution: float = 0.05,
) -> Image.Image:
    """A run over its world: echo end points seen from the true poses (blue dots), the true
    path (green) and dead reckoning anchored at the start (red)."""
    paths = [p for p in (truth_xy, odom_xy) if p is not None and len(p)]
    if world is not None:
        img = render_world(world, resolution=resolution)
        spec = world_grid_spec(world, resolution)
    else:
        allp = np.concatenate(paths) if paths else np.zeros((1, 2))
        lo, hi = allp.min(axis=0) - 2.0, allp.max(axis=0) + 2.0
        spec = GridSpec.covering(lo[0], lo[1], hi[0], hi[1], resolution)
        img = Image.new("RGB", (spec.cols, spec.rows), (255, 255, 255))
    scale = img.width / spec.cols
    draw = ImageDraw.Draw(img)

    def px(xy: NDArray[np.float64]) -> list[tuple[float, float]]:
        u = (xy[:, 0] - spec.origin_x) / resolution * scale
        v = (spec.rows - (xy[:, 1] - spec.origin_y) / resolution) * scale
        return list(zip(u.tolist(), v.tolist(), strict=True))

    if scan_points is not None:
        for u, v in px(scan_points):
            draw.point((u, v), fill=(60, 110, 255))
    width = max(2, round(scale / 2))
    if truth_xy is not None and len(truth_xy) > 1:
        draw.line(px(truth_xy), fill=(0, 160, 60), width=width)
    if odom_xy is not None and len(odom_xy) > 1:
        draw.line(px(odom_xy), fill=(220, 30, 30), width=width)
    return img


def _grey(p: NDArray[np.float32]) -> NDArray[np.uint8]:
    """P(occupied) as grey levels, white free, black occupied, rows flipped (y up)."""
    return np.asarray(np.clip((1.0 - p[::-1]) * 255.0, 0, 255).astype(np.uint8))


def render_scan_panel(
    ranges: NDArray[np.float32],
    angles: NDArray[np.float64],
    *,
    max_range: float,
    size: int,
    resolution: float,
    truth: NDArray[np.bool_] | None = None,
    scale: int = 4,
) -> Image.Image:
    """One scan seen from above in the robot frame (ahead is right): the true obstacles in the
    window (light grey, when known), each reading as a ray to its range with a dot at the echo,
    readings with no echo dashed, the robot at the centre."""
    base: NDArray[np.uint8] = np.full((size, size, 3), 255, dtype=np.uint8)
    if truth is not None:
        base[truth[::-1]] = (185, 185, 185)
    img = Image.fromarray(base).resize((size * scale, size * scale), Image.Resampling.NEAREST)
    draw = ImageDraw.Draw(img)
    centre = size * scale / 2.0
    ppm = scale / resolution
    for r, a in zip(ranges.tolist(), angles.tolist(), strict=True):
        if not np.isfinite(r):
            continue
        end = (centre + r * ppm * np.cos(a), centre - r * ppm * np.sin(a))
        if r >= max_range - 1e-6:
            draw.line([(centre, centre), end], fill=(150, 170, 230), width=1)
        else:
            draw.line([(centre, centre), end], fill=(40, 80, 220), width=2)
            draw.ellipse([end[0] - 3, end[1] - 3, end[0] + 3, end[1] + 3], fill=(220, 30, 30))
    rr = 0.25 * ppm
    draw.ellipse(
        [centre - rr, centre - rr, centre + rr, centre + rr], outline=(255, 120, 0), width=2
    )
    draw.line([(centre, centre), (centre + 1.6 * rr, centre)], fill=(255, 120, 0), width=2)
    return img


def render_interpretation_sheet(
    columns: list[list[tuple[str, Image.Image | NDArray[np.float32]]]], *, scale: int = 4
) -> Image.Image:
    """Panels in columns (one column per scan), each panel a picture or a local map of
    P(occupied) (drawn grey: white free, black occupied, 0.5 mid-grey), titled."""
    pictures: list[list[tuple[str, Image.Image]]] = []
    for column in columns:
        col = []
        for title, panel in column:
            if isinstance(panel, np.ndarray):
                g = _grey(panel)
                panel = (
                    Image.fromarray(g)
                    .convert("RGB")
                    .resize((g.shape[1] * scale, g.shape[0] * scale), Image.Resampling.NEAREST)
                )
            col.append((title, panel))
        pictures.append(col)
    w = max(p.width for col in pictures for _, p in col)
    h = max(p.height for col in pictures for _, p in col)
    title_h, pad = 16, 8
    rows = max(len(col) for col in pictures)
    sheet = Image.new(
        "RGB", (len(pictures) * (w + pad) + pad, rows * (h + title_h + pad) + pad), (255, 255, 255)
    )
    draw = ImageDraw.Draw(sheet)
    for i, col in enumerate(pictures):
        for j, (title, panel) in enumerate(col):
            x = pad + i * (w + pad)
            y = pad + j * (h + title_h + pad)
            draw.text((x, y), title, fill=(0, 0, 0))
            sheet.paste(panel, (x, y + title_h))
    return sheet


def render_map(
    probabilities: NDArray[np.floating],
    explored: NDArray[np.bool_],
    *,
    path_xy: NDArray[np.float64] | None = None,
    spec: GridSpec | None = None,
    scale: int | None = None,
) -> Image.Image:
    """An occupancy grid for people: grey levels by P(occupied) (white free, black occupied),
    unexplored cells pale blue; optionally a path (map frame) in orange."""
    g = _grey(np.asarray(probabilities, dtype=np.float32))
    rgb = np.stack([g, g, g], axis=-1)
    rgb[~explored[::-1]] = (215, 228, 240)
    rows, cols = g.shape
    k = scale or max(1, min(6, 1200 // max(rows, cols)))
    img = Image.fromarray(rgb).resize((cols * k, rows * k), Image.Resampling.NEAREST)
    if path_xy is not None and spec is not None and len(path_xy) > 1:
        u = (path_xy[:, 0] - spec.origin_x) / spec.resolution * k
        v = (rows - (path_xy[:, 1] - spec.origin_y) / spec.resolution) * k
        ImageDraw.Draw(img).line(
            list(zip(u.tolist(), v.tolist(), strict=True)), fill=(255, 120, 0), width=max(1, k // 2)
        )
    return img


def render_localization(
    panels: Sequence[
        tuple[
            str,
            NDArray[Any],
            NDArray[np.bool_],
            Sequence[tuple[NDArray[np.float64], tuple[int, int, int]]],
        ]
    ],
    spec: GridSpec,
    *,
    margin: float = 1.0,
    scale: int | None = None,
) -> Image.Image:
    """[Thr98] Fig. 5: maps side by side, each (title, probabilities, explored, paths) with its
    paths (map-frame x, y and a colour) drawn over it, cropped to what was explored."""
    seen = np.zeros(spec.shape, dtype=bool)
    for _, _, explored, _ in panels:
        seen |= explored
    rows_any, cols_any = np.nonzero(seen)
    pad = math.ceil(margin / spec.resolution)
    if len(rows_any):
        r0, r1 = max(0, rows_any.min() - pad), min(spec.rows, rows_any.max() + 1 + pad)
        c0, c1 = max(0, cols_any.min() - pad), min(spec.cols, cols_any.max() + 1 + pad)
    else:
        r0, r1, c0, c1 = 0, spec.rows, 0, spec.cols
    rows, cols = r1 - r0, c1 - c0
    k = scale or max(1, min(4, 800 // max(rows, cols)))
    title = 18
    sheet = Image.new("RGB", (len(panels) * (cols * k + 10) - 10, rows * k + title), "white")
    x_min = spec.origin_x + c0 * spec.resolution
    y_min = spec.origin_y + r0 * spec.resolution
    for n, (name, prob, explored, paths) in enumerate(panels):
        img = render_map(prob[r0:r1, c0:c1], explored[r0:r1, c0:c1], scale=k)
        draw = ImageDraw.Draw(img)
        for xy, colour in paths:
            if len(xy) < 2:
                continue
            u = (xy[:, 0] - x_min) / spec.resolution * k
            v = (rows - (xy[:, 1] - y_min) / spec.resolution) * k
            draw.line(list(zip(u.tolist(), v.tolist(), strict=True)), fill=colour, width=2)
        x0 = n * (cols * k + 10)
        sheet.paste(img, (x0, title))
        ImageDraw.Draw(sheet).text((x0 + 4, 3), name, fill=(0, 0, 0))
    return sheet


def render_exploration(
    snapshot: dict[str, Any] | None,
    probabilities: NDArray[np.floating],
    explored: NDArray[np.bool_],
    spec: GridSpec,
    *,
    true_xy: NDArray[np.float64],
    est_xy: NDArray[np.float64] | None = None,
    scale: int | None = None,
) -> Image.Image:
    """[Thr98] Fig. 12: (a) the exploration values V at one moment of the run (white where V
    is 0, unexplored; darker with larger V; dark red where V is infinite: impassable or cut
    off), the robot there as a dot; (b) the path travelled (green true, blue estimated) over
    the final map."""
    panels: list[tuple[str, Image.Image]] = []
    rows, cols = spec.shape
    k = scale or max(1, min(4, 800 // max(rows, cols)))

    def to_px(xy: NDArray[np.float64]) -> list[tuple[float, float]]:
        u = (xy[:, 0] - spec.origin_x) / spec.resolution * k
        v = (rows - (xy[:, 1] - spec.origin_y) / spec.resolution) * k
        return list(zip(u.tolist(), v.tolist(), strict=True))

    if snapshot is not None:
        v = np.asarray(snapshot["values"], dtype=np.float64)
        finite = np.isfinite(v)
        top = float(v[finite].max()) if finite.any() else 1.0
        g = (255 - np.clip(v / max(top, 1e-9), 0, 1) * 215).astype(np.uint8)
        rgb = np.stack([g, g, g], axis=-1)
        rgb[~finite] = (90, 20, 20)
        img = Image.fromarray(rgb[::-1]).resize((cols * k, rows * k), Image.Resampling.NEAREST)
        pose = snapshot["pose"]
        ((u, w),) = to_px(np.array([[pose.x, pose.y]]))
        r = max(3, 2 * k)
        ImageDraw.Draw(img).ellipse((u - r, w - r, u + r, w + r), fill=(230, 60, 0))
        panels.append((f"(a) exploration values at t = {snapshot['t']:.0f} s", img))
    img = render_map(probabilities, explored, scale=k)
    draw = ImageDraw.Draw(img)
    if len(true_xy) > 1:
        draw.line(to_px(true_xy), fill=(0, 160, 60), width=2)
    if est_xy is not None and len(est_xy) > 1:
        draw.line(to_px(est_xy), fill=(30, 90, 220), width=1)
    panels.append(("(b) path travelled and the map", img))
    title = 18
    width = sum(p.width for _, p in panels) + 10 * (len(panels) - 1)
    sheet = Image.new("RGB", (width, rows * k + title), "white")
    x0 = 0
    for name, p in panels:
        sheet.paste(p, (x0, title))
        ImageDraw.Draw(sheet).text((x0 + 4, 3), name, fill=(0, 0, 0))
        x0 += p.width + 10
    return sheet


def render_plan(
    labels: NDArray[np.int32],
    hierarchical: Sequence[tuple[int, int]],
    optimal: Sequence[tuple[int, int]],
    *,
    scale: int | None = None,
) -> Image.Image:
    """A plan on its map: regions in pale colours, the hierarchical path in red, the
    grid-optimal path in blue, start (green) and goal (black) marked."""
    rr, cc = np.nonzero(labels >= 0)
    if len(rr):
        # Crop to the free space and a margin of 5 cells.
        r0, c0 = max(0, int(rr.min()) - 5), max(0, int(cc.min()) - 5)
        r1, c1 = int(rr.max()) + 6, int(cc.max()) + 6
        labels = labels[r0:r1, c0:c1]
        hierarchical = [(r - r0, c - c0) for r, c in hierarchical]
        optimal = [(r - r0, c - c0) for r, c in optimal]
    rows, cols = labels.shape
    k = scale or max(1, min(6, 900 // max(rows, cols)))
    colours = _region_colours(max(int(labels.max()) + 1, 1))
    pale = (colours.astype(np.float64) * 0.35 + 255 * 0.65).astype(np.uint8)
    rgb = np.full((rows, cols, 3), 60, dtype=np.uint8)
    rgb[labels >= 0] = pale[labels[labels >= 0]]
    img = Image.fromarray(np.ascontiguousarray(rgb[::-1])).resize(
        (cols * k, rows * k), Image.Resampling.NEAREST
    )
    draw = ImageDraw.Draw(img)

    def px(cell: tuple[int, int]) -> tuple[float, float]:
        return ((cell[1] + 0.5) * k, (rows - cell[0] - 0.5) * k)

    for path, colour in ((optimal, (30, 90, 230)), (hierarchical, (220, 20, 20))):
        if len(path) > 1:
            draw.line([px(c) for c in path], fill=colour, width=max(2, k // 2))
    for cell, colour in ((hierarchical[0], (0, 160, 0)), (hierarchical[-1], (0, 0, 0))):
        x, y = px(cell)
        dot = max(3, k)
        draw.ellipse([x - dot, y - dot, x + dot, y + dot], fill=colour)
    return img


def render_loss_plot(
    bins: Sequence[dict[str, Any]], *, size: tuple[int, int] = (640, 360)
) -> Image.Image:
    """[Thr98] Fig. 18-20: the mean loss (m) against the shortest path's length (m), its
    topological part (red), its triplet part (blue) and their sum (black)."""
    w, h = size
    left, right, top, bottom = 56, 16, 16, 40
    img = Image.new("RGB", size, "white")
    draw = ImageDraw.Draw(img)
    xs = [(b["from_m"] + b["to_m"]) / 2 for b in bins if b["experiments"]]
    series = {
        (200, 30, 30): [b["topological_m"] for b in bins if b["experiments"]],
        (30, 90, 220): [b["triplet_m"] for b in bins if b["experiments"]],
        (0, 0, 0): [b["topological_m"] + b["triplet_m"] for b in bins if b["experiments"]],
    }
    x_max = max(xs, default=1.0) * 1.05 or 1.0
    y_max = max((max(v, default=0.0) for v in series.values()), default=0.0) * 1.1 or 1.0

    def px(x: float, y: float) -> tuple[float, float]:
        return (left + x / x_max * (w - left - right), h - bottom - y / y_max * (h - top - bottom))

    draw.line([px(0, 0), px(x_max, 0)], fill=(0, 0, 0))
    draw.line([px(0, 0), px(0, y_max)], fill=(0, 0, 0))
    for k in range(6):
        x, y = x_max * k / 5, y_max * k / 5
        draw.text((px(x, 0)[0] - 8, h - bottom + 6), f"{x:.0f}", fill=(0, 0, 0))
        draw.text((4, px(0, y)[1] - 6), f"{y:.2f}", fill=(0, 0, 0))
    draw.text((w // 2 - 80, h - 16), "shortest path length (m)", fill=(0, 0, 0))
    draw.text(
        (left + 8, top), "mean loss (m): topological red, triplet blue, total black", fill=(0, 0, 0)
    )
    for colour, ys in series.items():
        if len(xs) > 1:
            draw.line([px(x, y) for x, y in zip(xs, ys, strict=True)], fill=colour, width=2)
    return img


def render_relief(probabilities: NDArray[np.floating], *, scale: int | None = None) -> Image.Image:
    """The map as a shaded surface whose height is P(occupied), lit from the north-west, in
    the spirit of [Thr98] Fig. 4: walls stand up as ridges, free space is the floor."""
    p = np.asarray(probabilities, dtype=np.float64)
    height = p * 4.0  # exaggeration, in cells
    dy, dx = np.gradient(height)
    light = np.array([-1.0, 1.0, 1.5])
    light /= np.linalg.norm(light)
    shade = (-dx * light[0] - dy * light[1] + light[2]) / np.sqrt(dx * dx + dy * dy + 1.0)
    shade = np.clip(shade, 0.0, 1.0)
    base = np.stack([0.55 + 0.35 * p, 0.62 + 0.2 * (1 - p), 0.75 - 0.35 * p], axis=-1)
    rgb = np.clip(base * (0.35 + 0.65 * shade[..., None]), 0, 1)
    img8 = (rgb[::-1] * 255).astype(np.uint8)
    rows, cols = p.shape
    k = scale or max(1, min(6, 1200 // max(rows, cols)))
    return Image.fromarray(img8).resize((cols * k, rows * k), Image.Resampling.BILINEAR)


def _region_colours(n: int) -> NDArray[np.uint8]:
    """n distinct, deterministic pastel colours."""
    golden = 0.618033988749895
    hues = (np.arange(n) * golden) % 1.0
    import colorsys

    return np.array(
        [[int(255 * v) for v in colorsys.hsv_to_rgb(h, 0.45, 0.95)] for h in hues], dtype=np.uint8
    ).reshape(-1, 3)


def render_topology_panels(
    topo: Any, *, pruned: Any = None, scale: int | None = None
) -> Image.Image:
    """[Thr98] Fig. 13 a-f from a topology: the map, the Voronoi diagram, the critical points,
    the critical lines, the regions and the graph; with ``pruned``, Fig. 14 e-f beside them."""
    free = topo.free
    rows, cols = free.shape
    k = scale or max(1, min(4, 700 // max(rows, cols)))
    base = np.where(free[..., None], np.uint8(255), np.uint8(40)).repeat(3, axis=-1)

    def up(rgb: NDArray[np.uint8]) -> Image.Image:
        return Image.fromarray(np.ascontiguousarray(rgb[::-1])).resize(
            (cols * k, rows * k), Image.Resampling.NEAREST
        )

    def px(cell: tuple[int, int]) -> tuple[float, float]:
        return ((cell[1] + 0.5) * k, (rows - cell[0] - 0.5) * k)

    vor = base.copy()
    vor[topo.voronoi] = (30, 90, 230)
    crit = up(vor)
    d = ImageDraw.Draw(crit)
    rr = max(2, k + 1)
    for cell in topo.critical:
        x, y = px(cell)
        d.ellipse([x - rr, y - rr, x + rr, y + rr], fill=(220, 20, 20))

    def lines_on(img: Image.Image, t: Any) -> Image.Image:
        draw = ImageDraw.Draw(img)
        for line in t.lines:
            (r, c) = line["cell"]
            for end in line["ends"]:
                er = (end[1] - t.origin[1]) / t.resolution - 0.5
                ec = (end[0] - t.origin[0]) / t.resolution - 0.5
                draw.line(
                    [px((r, c)), px((round(er), round(ec)))],
                    fill=(220, 20, 20),
                    width=max(1, k // 2),
                )
        return img

    def regions_img(t: Any) -> Image.Image:
        colours = _region_colours(max(t.regions, 1))
        rgb = base.copy()
        rgb[t.labels >= 0] = colours[t.labels[t.labels >= 0]]
        return lines_on(up(rgb), t)

    def graph_img(t: Any) -> Image.Image:
        img = up(np.where(free[..., None], np.uint8(235), np.uint8(80)).repeat(3, axis=-1))
        draw = ImageDraw.Draw(img)
        cells = _region_anchor_cells(t)
        for line in t.lines:
            a, b = line["regions"]
            mid = px(tuple(line["cell"]))
            draw.line([px(cells[a]), mid, px(cells[b])], fill=(30, 30, 30), width=max(1, k // 2))
        for i, cell in enumerate(cells):
            x, y = px(cell)
            draw.ellipse([x - 3 * rr, y - 3 * rr, x + 3 * rr, y + 3 * rr], fill=(230, 120, 0))
            draw.text((x + 3 * rr, y - 3 * rr), str(i), fill=(0, 0, 0))
        return img

    panels = [
        ("a  map", up(base)),
        ("b  Voronoi diagram", up(vor)),
        ("c  critical points", crit),
        ("d  critical lines", lines_on(up(vor), topo)),
        ("e  regions", regions_img(topo)),
        ("f  topological graph", graph_img(topo)),
    ]
    if pruned is not None:
        panels += [("pruned regions", regions_img(pruned)), ("pruned graph", graph_img(pruned))]
    per_row = 2 if pruned is None else 4
    w, h = cols * k, rows * k
    title, pad = 16, 6
    nrows = math.ceil(len(panels) / per_row)
    sheet = Image.new(
        "RGB", (per_row * (w + pad) + pad, nrows * (h + title + pad) + pad), (255, 255, 255)
    )
    draw = ImageDraw.Draw(sheet)
    for i, (name, img) in enumerate(panels):
        x = pad + (i % per_row) * (w + pad)
        y = pad + (i // per_row) * (h + title + pad)
        draw.text((x, y), name, fill=(0, 0, 0))
        sheet.paste(img, (x, y + title))
    return sheet


def _region_anchor_cells(topo: Any) -> list[tuple[int, int]]:
    """A representative cell per region: the region's cell nearest to its centroid."""
    from scipy import ndimage

    out: list[tuple[int, int]] = []
    labels = topo.labels
    n = topo.regions
    if n == 0:
        return out
    centres = ndimage.center_of_mass(np.ones_like(labels), labels + 1, np.arange(1, n + 1))
    for i, (cr, cc) in enumerate(centres):
        rr, cc2 = np.nonzero(labels == i)
        j = int(np.argmin((rr - cr) ** 2 + (cc2 - cc) ** 2))
        out.append((int(rr[j]), int(cc2[j])))
    return out
