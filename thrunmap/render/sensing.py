"""Sonar scans and their local interpretations, network beside classic ([Thr98] Fig. 3)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw

from .common import _grey

__all__ = ["render_interpretation_sheet", "render_scan_panel"]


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
    """Draw one scan seen from above in the robot frame (ahead is right).

    The true obstacles in the window (light grey, when known), each reading as a ray to its
    range with a dot at the echo, readings with no echo as thin pale rays, the robot at the
    centre. Part of the picture of [Thr98] Fig. 3.

    Parameters
    ----------
    ranges : (B,) ndarray of float32
        One scan, metres; NaN readings are left out.
    angles : (B,) ndarray of float64
        Direction of each beam, radians, robot frame.
    max_range : float
        The sensor's maximum range, metres; readings there or beyond are no echo.
    size : int
        Cells a side of the window, the robot at its centre.
    resolution : float
        Cell size, metres.
    truth : (size, size) ndarray of bool or None
        True obstacles in the window, robot frame, row 0 the lowest y.
    scale : int
        Pixels per cell.

    Returns
    -------
    PIL.Image.Image
        RGB, ``size * scale`` pixels a side.
    """
    base: NDArray[np.uint8] = np.full((size, size, 3), 255, dtype=np.uint8)
    if truth is not None:
        base[truth[::-1]] = (185, 185, 185)
    img = Image.fromarray(base).resize((size * scale, size * scale), Image.Resampling.NEAREST)
    draw = ImageDraw.Draw(img)
    centre = size * scale / 2.0
    ppm = scale / resolution
    for r, a in zip(ranges.tolist(), angles.tolist(), strict=True):
        if np.isnan(r) or r < 0:
            continue  # invalid (NaN) readings draw nothing
        r = min(r, max_range)  # +inf: no return within range (REP 117), drawn to the range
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
    """Lay out titled panels in columns, one column per scan ([Thr98] Fig. 3).

    Parameters
    ----------
    columns : list of list of (str, PIL.Image.Image or (H, W) ndarray of float32)
        Per column, the panels top to bottom with their titles: a picture, or a local map of
        P(occupied), row 0 the lowest y (drawn grey: white free, black occupied, 0.5
        mid-grey).
    scale : int
        Pixels per cell of the local maps.

    Returns
    -------
    PIL.Image.Image
        RGB, white background.
    """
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
