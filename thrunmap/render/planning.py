"""Plans on a topology and the loss by path length ([Thr98] Fig. 18-20)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw

from ..planning.loss import LossBin
from .common import _pixel_of_cell, _region_colours

__all__ = ["render_loss_plot", "render_plan"]


def render_plan(
    labels: NDArray[np.int32],
    hierarchical: Sequence[tuple[int, int]],
    optimal: Sequence[tuple[int, int]],
    *,
    scale: int | None = None,
) -> Image.Image:
    """Draw a plan on its map ([Thr98] section 3.2).

    Regions in pale colours, the hierarchical path in red, the grid-optimal path in blue,
    start (green) and goal (black) marked.

    Parameters
    ----------
    labels : (rows, cols) ndarray of int32
        Region id per cell, -1 outside free space.
    hierarchical, optimal : sequence of (int, int)
        The two paths, cells (row, col).
    scale : int, optional
        Pixels per cell (default: fit about 900 pixels).

    Returns
    -------
    PIL.Image.Image
        RGB, cropped to the free space and a margin of 5 cells, north up.
    """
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
        return _pixel_of_cell(cell, rows, k)

    for path, colour in ((optimal, (30, 90, 230)), (hierarchical, (220, 20, 20))):
        if len(path) > 1:
            draw.line([px(c) for c in path], fill=colour, width=max(2, k // 2))
    for cell, colour in ((hierarchical[0], (0, 160, 0)), (hierarchical[-1], (0, 0, 0))):
        x, y = px(cell)
        dot = max(3, k)
        draw.ellipse([x - dot, y - dot, x + dot, y + dot], fill=colour)
    return img


def render_loss_plot(bins: Sequence[LossBin], *, size: tuple[int, int] = (640, 360)) -> Image.Image:
    """Plot the mean loss against the shortest path's length, as [Thr98] Fig. 18-20.

    The mean loss (m) against the shortest path's length (m): its topological part (red),
    its triplet part (blue) and their sum (black).

    Parameters
    ----------
    bins : sequence of LossBin
        The loss by shortest-path length.
    size : (int, int)
        Width and height, pixels.

    Returns
    -------
    PIL.Image.Image
        RGB, ``size`` pixels; the curves only when there are two bins with pairs or more.
    """
    w, h = size
    left, right, top, bottom = 56, 16, 16, 40
    img = Image.new("RGB", size, "white")
    draw = ImageDraw.Draw(img)
    xs = [(b.from_m + b.to_m) / 2 for b in bins if b.experiments]
    series = {
        (200, 30, 30): [b.topological_m for b in bins if b.experiments],
        (30, 90, 220): [b.triplet_m for b in bins if b.experiments],
        (0, 0, 0): [b.topological_m + b.triplet_m for b in bins if b.experiments],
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
