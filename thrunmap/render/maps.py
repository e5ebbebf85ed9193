"""Occupancy maps as pictures: grey levels, the relief, localization beside dead reckoning.

The relief follows [Thr98] Fig. 4, localization beside dead reckoning Fig. 5.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw
from scipy import ndimage

from ..geometry import GridSpec
from .common import _grey

if TYPE_CHECKING:
    from ..evaluation.scoring import MapErrors

__all__ = ["render_localization", "render_map", "render_map_errors", "render_relief"]


def _map_rgb(probabilities: NDArray[np.floating], explored: NDArray[np.bool_]) -> NDArray[np.uint8]:
    """Return the map's cells as RGB, north up: grey by P(occupied), unexplored pale blue."""
    g = _grey(np.asarray(probabilities, dtype=np.float32))
    rgb = np.stack([g, g, g], axis=-1)
    rgb[~explored[::-1]] = (215, 228, 240)
    return rgb


def _enlarge(rgb: NDArray[np.uint8], scale: int | None) -> tuple[Image.Image, int]:
    """Return the cells as an image of ``scale`` pixels per cell, and that scale.

    None: about 1200 pixels on the larger side (1 to 6 per cell).
    """
    rows, cols = rgb.shape[:2]
    k = scale or max(1, min(6, 1200 // max(rows, cols)))
    return Image.fromarray(rgb).resize((cols * k, rows * k), Image.Resampling.NEAREST), k


def render_map(
    probabilities: NDArray[np.floating],
    explored: NDArray[np.bool_],
    *,
    path_xy: NDArray[np.float64] | None = None,
    spec: GridSpec | None = None,
    scale: int | None = None,
) -> Image.Image:
    """Draw an occupancy grid for people.

    Grey levels by P(occupied) (white free, black occupied), unexplored cells pale blue;
    optionally a path in orange.

    Parameters
    ----------
    probabilities : (H, W) ndarray of float
        P(occupied) per cell, row 0 the lowest y.
    explored : (H, W) ndarray of bool
        Cells that have been observed.
    path_xy : (N, 2) ndarray of float64 or None
        A path, metres, map frame; drawn only with `spec`.
    spec : GridSpec or None
        The grid of `probabilities`, to place the path.
    scale : int or None
        Pixels per cell; None: about 1200 pixels on the larger side (1 to 6).

    Returns
    -------
    PIL.Image.Image
        RGB, north up.
    """
    rows = probabilities.shape[0]
    img, k = _enlarge(_map_rgb(probabilities, explored), scale)
    if path_xy is not None and spec is not None and len(path_xy) > 1:
        u = (path_xy[:, 0] - spec.origin_x) / spec.resolution * k
        v = (rows - (path_xy[:, 1] - spec.origin_y) / spec.resolution) * k
        ImageDraw.Draw(img).line(
            list(zip(u.tolist(), v.tolist(), strict=True)), fill=(255, 120, 0), width=max(1, k // 2)
        )
    return img


def render_map_errors(
    probabilities: NDArray[np.floating],
    explored: NDArray[np.bool_],
    errors: MapErrors,
    *,
    scale: int | None = None,
) -> Image.Image:
    """Draw a map with where it is wrong for a planner (``score-map --png``).

    The map as :func:`render_map` draws it; over it the edge of the true free C-space in blue,
    free cells beyond walls in red, and faces of walls the map does not call occupied in
    orange.

    Parameters
    ----------
    probabilities : (H, W) ndarray of float
        P(occupied) per cell, row 0 the lowest y.
    explored : (H, W) ndarray of bool
        Cells that have been observed.
    errors : MapErrors
        The scored cells (:func:`thrunmap.evaluation.scoring.score_and_errors`).
    scale : int or None
        Pixels per cell; None: about 1200 pixels on the larger side (1 to 6).

    Returns
    -------
    PIL.Image.Image
        RGB, north up.
    """
    rgb = _map_rgb(probabilities, explored)
    free = errors.true_free
    edge = free & ~ndimage.binary_erosion(free, structure=np.ones((3, 3), dtype=bool))
    rgb[edge[::-1]] = (40, 110, 230)
    rgb[errors.wall_gaps[::-1]] = (255, 150, 0)
    rgb[errors.false_free_beyond[::-1]] = (220, 0, 0)
    return _enlarge(rgb, scale)[0]


def render_relief(probabilities: NDArray[np.floating], *, scale: int | None = None) -> Image.Image:
    """Draw the map as a shaded surface whose height is P(occupied), lit from the north-west.

    In the spirit of [Thr98] Fig. 4: walls stand up as ridges, free space is the floor.

    Parameters
    ----------
    probabilities : (H, W) ndarray of float
        P(occupied) per cell, row 0 the lowest y.
    scale : int or None
        Pixels per cell (bilinear); None: about 1200 pixels on the larger side (1 to 6).

    Returns
    -------
    PIL.Image.Image
        RGB, north up.
    """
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
    """Draw maps side by side with paths over them, as [Thr98] Fig. 5.

    Every panel is cropped to what any of them explored, plus `margin`.

    Parameters
    ----------
    panels : sequence of (str, (H, W) ndarray, (H, W) ndarray of bool, paths)
        Per panel: its title, P(occupied) per cell, the explored cells, and its paths as a
        sequence of ((N, 2) ndarray of float64, (r, g, b) tuple of int): map-frame x, y in
        metres and a colour.
    spec : GridSpec
        The grid all panels share.
    margin : float
        Kept around the explored cells, metres.
    scale : int or None
        Pixels per cell; None: about 800 pixels on the larger side (1 to 4).

    Returns
    -------
    PIL.Image.Image
        RGB, the panels in a row under their titles.
    """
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
