"""Exact ray casting against the world's primitives (oriented boxes and circles).

Used by the simulated sonar and laser; it returns the distance to the first surface and the
cosine of the angle between the ray and that surface's normal (1 = head-on, 0 = grazing).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .world import Obstacles

__all__ = ["cast_rays"]


def cast_rays(
    obstacles: Obstacles,
    origins: NDArray[np.float64],
    angles: NDArray[np.float64],
    *,
    max_range: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Cast rays and return (distance, cos_incidence), each (R,).

    origins : (R, 2) metres, world frame; angles : (R,) radians, world frame.
    Rays that hit nothing within ``max_range`` get distance ``inf`` and cos_incidence 0.
    An origin inside an obstacle gives distance 0.

    Parameters
    ----------
    obstacles : Obstacles
        Boxes and circles, world frame.
    origins : (R, 2) ndarray of float64
        Ray origins, world frame, metres.
    angles : (R,) ndarray of float64
        Ray directions, world frame, radians.
    max_range : float
        Farthest hit counted, metres.

    Returns
    -------
    distance : (R,) ndarray of float64
        Distance to the first surface, metres; ``inf`` beyond ``max_range``, 0 from inside.
    cos_incidence : (R,) ndarray of float64
        Cosine of the angle between the ray and the surface normal, in [0, 1]
        (1 head-on, 0 grazing or no hit).
    """
    # Strategy: slab intersection in every box's own frame, vectorised over (rays x boxes)
    # after discarding the boxes that lie beyond max_range of every origin.
    origins = np.asarray(origins, dtype=float).reshape(-1, 2)
    angles = np.asarray(angles, dtype=float).ravel()
    n = len(angles)
    best = np.full(n, np.inf)
    best_cos = np.zeros(n)
    dx, dy = np.cos(angles), np.sin(angles)

    boxes = obstacles.boxes
    if len(boxes):
        lo, hi = origins.min(axis=0), origins.max(axis=0)
        reach = np.hypot(boxes.half[:, 0], boxes.half[:, 1]) + max_range
        near = np.all(
            (boxes.centre >= lo - reach[:, None]) & (boxes.centre <= hi + reach[:, None]), axis=1
        )
        idx = np.flatnonzero(near)
        if len(idx):
            c, s = np.cos(boxes.yaw[idx]), np.sin(boxes.yaw[idx])
            hx, hy = boxes.half[idx, 0], boxes.half[idx, 1]
            rx = origins[:, 0:1] - boxes.centre[idx, 0]
            ry = origins[:, 1:2] - boxes.centre[idx, 1]
            ox, oy = c * rx + s * ry, -s * rx + c * ry
            ux = c * dx[:, None] + s * dy[:, None]
            uy = -s * dx[:, None] + c * dy[:, None]
            with np.errstate(divide="ignore", invalid="ignore"):
                tx1, tx2 = (-hx - ox) / ux, (hx - ox) / ux
                ty1, ty2 = (-hy - oy) / uy, (hy - oy) / uy
            # A ray parallel to a slab is inside it (whole line) or outside (never).
            par_x = ux == 0
            par_y = uy == 0
            inx = np.abs(ox) <= hx
            iny = np.abs(oy) <= hy
            txmin = np.where(par_x, np.where(inx, -np.inf, np.inf), np.minimum(tx1, tx2))
            txmax = np.where(par_x, np.where(inx, np.inf, -np.inf), np.maximum(tx1, tx2))
            tymin = np.where(par_y, np.where(iny, -np.inf, np.inf), np.minimum(ty1, ty2))
            tymax = np.where(par_y, np.where(iny, np.inf, -np.inf), np.maximum(ty1, ty2))
            tmin = np.maximum(txmin, tymin)
            tmax = np.minimum(txmax, tymax)
            hit = (tmax >= np.maximum(tmin, 0.0)) & (tmin <= max_range)
            t = np.where(hit, np.maximum(tmin, 0.0), np.inf)
            j = np.argmin(t, axis=1)
            rows = np.arange(n)
            tb = t[rows, j]
            # The entry face is the slab whose entry parameter is the larger one.
            x_face = txmin[rows, j] >= tymin[rows, j]
            cos_b = np.where(x_face, np.abs(ux[rows, j]), np.abs(uy[rows, j]))
            better = tb < best
            best = np.where(better, tb, best)
            best_cos = np.where(better, cos_b, best_cos)

    if len(obstacles.circle_radius):
        cx = obstacles.circle_centre[:, 0] - origins[:, 0:1]
        cy = obstacles.circle_centre[:, 1] - origins[:, 1:2]
        b = cx * dx[:, None] + cy * dy[:, None]
        disc = b * b - (cx * cx + cy * cy) + obstacles.circle_radius**2
        with np.errstate(invalid="ignore"):
            root = np.sqrt(disc)
        t_in = b - root
        inside = (cx * cx + cy * cy) <= obstacles.circle_radius**2
        tc = np.where(inside, 0.0, np.where((disc >= 0) & (t_in >= 0), t_in, np.inf))
        j = np.argmin(tc, axis=1)
        rows = np.arange(n)
        tbest = tc[rows, j]
        tf = np.where(np.isfinite(tbest), tbest, 0.0)
        hx = dx * tf - cx[rows, j]
        hy = dy * tf - cy[rows, j]
        with np.errstate(invalid="ignore"):
            cos_c = np.abs(hx * dx + hy * dy) / obstacles.circle_radius[j]
        better = tbest < best
        best = np.where(better, tbest, best)
        best_cos = np.where(better, np.nan_to_num(cos_c), best_cos)

    far = best > max_range
    best[far] = np.inf
    best_cos[far] = 0.0
    return best, np.clip(best_cos, 0.0, 1.0)
