"""Pictures of the simulated world and of a run over it (the simulation stage).

The world comes in as a `WorldPicture`: rasters and shapes, already taken from the world by the
pipeline (``thrunmap.pipeline.pictures.world_picture``), so drawing never imports the simulator.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw

from ..geometry import GridSpec, Pose
from .common import _scale_for

__all__ = ["WorldPicture", "render_run", "render_world"]


@dataclass(frozen=True)
class WorldPicture:
    """What a picture of the world shows at one time.

    Attributes
    ----------
    spec : GridSpec
        The raster's grid.
    obstacles, cspace, floor : (H, W) ndarray of bool
        Obstacle cells, configuration-space obstacle cells, cells on a slip patch.
    doors : sequence of ((x, y), (x, y), bool)
        Each door's end points in metres (world frame) and whether it is open.
    routes : sequence of (N, 2) ndarray of float
        People's routes, closed when the person loops, metres.
    start : Pose
        The robot's start pose, world frame.
    robot_radius : float
        Metres.
    """

    spec: GridSpec
    obstacles: NDArray[np.bool_]
    cspace: NDArray[np.bool_]
    floor: NDArray[np.bool_]
    doors: Sequence[tuple[tuple[float, float], tuple[float, float], bool]]
    routes: Sequence[NDArray[np.float64]]
    start: Pose
    robot_radius: float


def render_world(picture: WorldPicture) -> Image.Image:
    """Draw the world.

    Obstacles black, C-space margin grey, free white, slip patches tinted, open doors green,
    closed doors red, people's routes blue, the start pose orange.

    Parameters
    ----------
    picture : WorldPicture
        What to draw.

    Returns
    -------
    PIL.Image.Image
        RGB, north up, a whole number of pixels per cell of ``picture.spec``.
    """
    spec = picture.spec
    resolution = spec.resolution
    obst = picture.obstacles
    rgb: NDArray[np.uint8] = np.full((*spec.shape, 3), 255, dtype=np.uint8)
    rgb[picture.floor] = (255, 236, 200)
    rgb[picture.cspace & ~obst] = (200, 200, 200)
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

    for a, b, is_open in picture.doors:
        colour = (0, 170, 0) if is_open else (220, 0, 0)
        draw.line([px(*a), px(*b)], fill=colour, width=max(2, scale))
    for route in picture.routes:
        pts = [px(float(x), float(y)) for x, y in route]
        draw.line(pts, fill=(40, 90, 230), width=max(1, scale // 2))
    start = picture.start
    sx, sy = px(start.x, start.y)
    r = picture.robot_radius / resolution * scale
    draw.ellipse([sx - r, sy - r, sx + r, sy + r], outline=(255, 120, 0), width=max(2, scale // 2))
    hx = sx + r * 1.6 * np.cos(start.theta)
    hy = sy - r * 1.6 * np.sin(start.theta)
    draw.line([(sx, sy), (hx, hy)], fill=(255, 120, 0), width=max(2, scale // 2))
    return img


def render_run(
    world: WorldPicture | None,
    *,
    truth_xy: NDArray[np.float64] | None,
    odom_xy: NDArray[np.float64] | None,
    scan_points: NDArray[np.float64] | None = None,
    resolution: float = 0.05,
) -> Image.Image:
    """Draw a run over its world.

    Echo end points seen from the true poses (blue dots), the true path (green) and dead
    reckoning anchored at the start (red).

    Parameters
    ----------
    world : WorldPicture or None
        The world under the run; None: a white background covering the paths with a 2 m
        margin.
    truth_xy : (N, 2) ndarray of float64 or None
        The true path, metres, world frame.
    odom_xy : (M, 2) ndarray of float64 or None
        Dead reckoning anchored at the start, metres, world frame.
    scan_points : (K, 2) ndarray of float64 or None
        Echo end points seen from the true poses, metres, world frame.
    resolution : float
        Metres per pixel when there is no world (the world's grid otherwise).

    Returns
    -------
    PIL.Image.Image
        RGB, north up.
    """
    paths = [p for p in (truth_xy, odom_xy) if p is not None and len(p)]
    if world is not None:
        img = render_world(world)
        spec = world.spec
        resolution = spec.resolution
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
