"""The exploration picture: the value function and the path over the final map ([Thr98] Fig. 12)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw

from ..exploration import ValueSnapshot
from ..geometry import GridSpec
from .maps import render_map

__all__ = ["render_exploration"]


def render_exploration(
    snapshot: ValueSnapshot | None,
    probabilities: NDArray[np.floating],
    explored: NDArray[np.bool_],
    spec: GridSpec,
    *,
    true_xy: NDArray[np.float64],
    est_xy: NDArray[np.float64] | None = None,
    scale: int | None = None,
) -> Image.Image:
    """Draw the exploration picture, [Thr98] Fig. 12.

    (a) the exploration values V at one moment of the run (white where V is 0, unexplored;
    darker with larger V; dark red where V is infinite: impassable or cut off), the robot
    there as a dot; (b) the path travelled (green true, blue estimated) over the final map.

    Parameters
    ----------
    snapshot : ValueSnapshot or None
        The moment of panel (a): the values V, the robot's pose and the time; None: panel (b)
        alone.
    probabilities : (H, W) ndarray of float
        The final map, P(occupied) per cell, row 0 the lowest y.
    explored : (H, W) ndarray of bool
        Cells that have been observed.
    spec : GridSpec
        The grid of the map and of V.
    true_xy : (N, 2) ndarray of float64
        The true path, metres, world frame.
    est_xy : (M, 2) ndarray of float64 or None
        The estimated path, metres, world frame.
    scale : int or None
        Pixels per cell; None: about 800 pixels on the larger side (1 to 4).

    Returns
    -------
    PIL.Image.Image
        RGB, the panels in a row under their titles.
    """
    panels: list[tuple[str, Image.Image]] = []
    rows, cols = spec.shape
    k = scale or max(1, min(4, 800 // max(rows, cols)))

    def to_px(xy: NDArray[np.float64]) -> list[tuple[float, float]]:
        u = (xy[:, 0] - spec.origin_x) / spec.resolution * k
        v = (rows - (xy[:, 1] - spec.origin_y) / spec.resolution) * k
        return list(zip(u.tolist(), v.tolist(), strict=True))

    if snapshot is not None:
        v = np.asarray(snapshot.values, dtype=np.float64)
        finite = np.isfinite(v)
        top = float(v[finite].max()) if finite.any() else 1.0
        g = (255 - np.clip(v / max(top, 1e-9), 0, 1) * 215).astype(np.uint8)
        rgb = np.stack([g, g, g], axis=-1)
        rgb[~finite] = (90, 20, 20)
        img = Image.fromarray(rgb[::-1]).resize((cols * k, rows * k), Image.Resampling.NEAREST)
        pose = snapshot.pose
        ((u, w),) = to_px(np.array([[pose.x, pose.y]]))
        r = max(3, 2 * k)
        ImageDraw.Draw(img).ellipse((u - r, w - r, u + r, w + r), fill=(230, 60, 0))
        panels.append((f"(a) exploration values at t = {snapshot.t:.0f} s", img))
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
