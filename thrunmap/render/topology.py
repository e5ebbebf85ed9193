"""The panels of a topological map ([Thr98] Fig. 13)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw

from ..topology import TopoMap
from .common import _pixel_of_cell, _region_colours

__all__ = ["render_topology_panels"]


def render_topology_panels(
    topo: TopoMap, *, pruned: TopoMap | None = None, scale: int | None = None
) -> Image.Image:
    """[Thr98] Fig. 13 a-f from a topology.

    Parameters
    ----------
    topo : TopoMap
        The topology: the map, the Voronoi diagram, the critical points, the critical lines,
        the regions and the graph are drawn from it.
    pruned : TopoMap, optional
        Its pruned regions and graph (Fig. 14 e-f) go beside them.
    scale : int, optional
        Pixels per cell (default: fit about 700 pixels).

    Returns
    -------
    PIL.Image.Image
        RGB, the panels in rows of two (four with ``pruned``), north up.
    """
    free = topo.free
    rows, cols = free.shape
    k = scale or max(1, min(4, 700 // max(rows, cols)))
    base = np.where(free[..., None], np.uint8(255), np.uint8(40)).repeat(3, axis=-1)

    def up(rgb: NDArray[np.uint8]) -> Image.Image:
        return Image.fromarray(np.ascontiguousarray(rgb[::-1])).resize(
            (cols * k, rows * k), Image.Resampling.NEAREST
        )

    def px(cell: tuple[int, int]) -> tuple[float, float]:
        return _pixel_of_cell(cell, rows, k)

    vor = base.copy()
    vor[topo.voronoi] = (30, 90, 230)
    crit = up(vor)
    d = ImageDraw.Draw(crit)
    rr = max(2, k + 1)
    for cell in topo.critical:
        x, y = px(cell)
        d.ellipse([x - rr, y - rr, x + rr, y + rr], fill=(220, 20, 20))

    def lines_on(img: Image.Image, t: TopoMap) -> Image.Image:
        draw = ImageDraw.Draw(img)
        for line in t.lines:
            for end in line.end_cells:
                draw.line(
                    [px(line.cell), px(end)],
                    fill=(220, 20, 20),
                    width=max(1, k // 2),
                )
        return img

    def regions_img(t: TopoMap) -> Image.Image:
        colours = _region_colours(max(t.regions, 1))
        rgb = base.copy()
        rgb[t.labels >= 0] = colours[t.labels[t.labels >= 0]]
        return lines_on(up(rgb), t)

    def graph_img(t: TopoMap) -> Image.Image:
        img = up(np.where(free[..., None], np.uint8(235), np.uint8(80)).repeat(3, axis=-1))
        draw = ImageDraw.Draw(img)
        cells = _region_anchor_cells(t)
        for line in t.lines:
            a, b = line.regions
            mid = px(line.cell)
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


def _region_anchor_cells(topo: TopoMap) -> list[tuple[int, int]]:
    """Pick a representative cell per region: its cell nearest to its centroid."""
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
