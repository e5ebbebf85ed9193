"""Shared helpers of the pictures: atomic PNG writes, scales, grey levels, region colours."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from PIL import Image

from ..geometry import GridSpec

__all__ = ["atomic_save_image"]


def atomic_save_image(image: Image.Image, path: Path) -> None:
    """Save a PIL image as PNG through a temporary name, so a failure leaves no partial file.

    Parameters
    ----------
    image : PIL.Image.Image
        The picture.
    path : Path
        The PNG file; written as ``<name>.part`` first, then renamed.
    """
    tmp = path.with_name(path.name + ".part")
    image.save(tmp, format="PNG", optimize=False)
    os.replace(tmp, path)


def _scale_for(spec: GridSpec, target: int = 1200) -> int:
    """Return pixels per cell (1 to 8) so that the larger side is about ``target`` pixels."""
    return max(1, min(8, target // max(spec.rows, spec.cols)))


def _grey(p: NDArray[np.float32]) -> NDArray[np.uint8]:
    """P(occupied) as grey levels, white free, black occupied, rows flipped (y up)."""
    return np.asarray(np.clip((1.0 - p[::-1]) * 255.0, 0, 255).astype(np.uint8))


def _region_colours(n: int) -> NDArray[np.uint8]:
    """Return ``n`` distinct, deterministic pastel colours, (n, 3) uint8 RGB."""
    golden = 0.618033988749895
    hues = (np.arange(n) * golden) % 1.0
    import colorsys

    return np.array(
        [[int(255 * v) for v in colorsys.hsv_to_rgb(h, 0.45, 0.95)] for h in hues], dtype=np.uint8
    ).reshape(-1, 3)


def _pixel_of_cell(cell: tuple[int, int], rows: int, k: int) -> tuple[float, float]:
    """Image (u, v) of the centre of grid cell (row, col), ``k`` pixels per cell, north up."""
    return ((cell[1] + 0.5) * k, (rows - cell[0] - 0.5) * k)
