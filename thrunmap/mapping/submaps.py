"""Occupancy submaps and their correlative matching, for loop closures with sonar.

A sonar scan holds 16 to 24 wide readings, and the end points of two passes by the same wall
rarely agree to a decimetre, so clouds of end points match poorly (:mod:`.scanmatch`). A
submap integrates the local maps of the scans around a keyframe (their free space as well as
their walls) into a small occupancy grid in the keyframe's frame; two submaps are matched by
the correlation of the older one's ``P - 0.5`` under the newer one's walls over a window of
poses, the translations of each
heading at once by FFT cross-correlation, then refined by bilinear look-ups.

The search is written here rather than taken from a library: the 2-D correlative scan
matchers in robotics libraries (Cartographer's, Karto's) are C++ without Python bindings, and
scipy offers the pieces (``scipy.fft``, ``scipy.ndimage.map_coordinates``) but not the search
over headings with its runner-up, which the closure gates need.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import fft as sfft
from scipy.ndimage import map_coordinates

from ..geometry import GridSpec, Pose
from .occupancy import OccupancyGrid

__all__ = ["GridMatch", "Submap", "build_submap", "match_submaps"]

_F = NDArray[np.float64]

#: Cells whose P - 0.5 is above this are the walls a submap is matched by.
INFORMATIVE = 0.15


@dataclass(frozen=True)
class Submap:
    """An occupancy submap in its keyframe's frame, centred on the keyframe.

    Attributes
    ----------
    values : (n, n) ndarray of float64
        ``P(occupied) - 0.5`` where some scan said something, 0 elsewhere.
    half : float
        The grid spans [-half, half] metres in x and y.
    resolution : float
        Cell size, metres.
    xy : (m, 2) ndarray of float64
        The centres of the occupied cells (P - 0.5 > 0.15), metres: what is matched.
    weights : (m,) ndarray of float64
        Their ``P - 0.5``.
    """

    values: _F
    half: float
    resolution: float
    xy: _F
    weights: _F

    @property
    def informative(self) -> int:
        """Return the number of occupied cells that are matched."""
        return len(self.weights)


def build_submap(
    local_maps: Sequence[NDArray[np.float32]],
    poses: Sequence[Pose],
    *,
    half: float,
    resolution: float,
    local_resolution: float,
) -> Submap:
    """Integrate local maps at poses (in the keyframe's frame) into a submap.

    Parameters
    ----------
    local_maps : sequence of (h, w) ndarray of float32
        The scans' local maps ([Thr98] section 2.1), robot frame.
    poses : sequence of Pose
        Each scan's pose in the keyframe's frame, metres and radians.
    half : float
        Half the submap's side, metres.
    resolution : float
        Its cell size, metres.
    local_resolution : float
        The local maps' cell size, metres.

    Returns
    -------
    Submap
        The submap.
    """
    n = max(1, round(2 * half / resolution))
    spec = GridSpec(resolution=resolution, origin_x=-half, origin_y=-half, rows=n, cols=n)
    grid = OccupancyGrid(spec, gamma=1.0)
    for local, pose in zip(local_maps, poses, strict=True):
        grid.integrate(local, pose, local_resolution=local_resolution)
    grid.flush()
    values = np.where(grid.explored, grid.probabilities - 0.5, 0.0)
    rows, cols = np.nonzero(values > INFORMATIVE)
    xy = np.column_stack([-half + (cols + 0.5) * resolution, -half + (rows + 0.5) * resolution])
    return Submap(values, half, resolution, xy, values[rows, cols])


@dataclass(frozen=True)
class GridMatch:
    """The best pose of one submap on another, and how distinct it is.

    Attributes
    ----------
    pose : Pose
        The source submap's frame in the target's.
    score : float
        The weighted mean of the target's ``P - 0.5`` under the source's occupied cells,
        each weighted by its own ``P - 0.5`` (at most 0.5; walls laid on the target's free
        space count against it).
    runner_up : float
        The best score at least ``separation`` metres or 3 degrees away from the best.
    overlap : float
        Fraction of the source's occupied cells on explored cells of the target.
    conditioning : float
        How well the translation is determined: the ratio of the smaller to the larger
        curvature of the score around the best translation (at the best heading), 0 to 1.
        A corridor's match scores alike all along the corridor: near 0.
    """

    pose: Pose
    score: float
    runner_up: float
    overlap: float
    conditioning: float


def _score(target: Submap, xy: _F, weights: _F, pose: Pose) -> tuple[float, float]:
    """Return the correlation score and the overlap of ``xy`` placed at ``pose``."""
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    x = c * xy[:, 0] - s * xy[:, 1] + pose.x
    y = s * xy[:, 0] + c * xy[:, 1] + pose.y
    col = (x + target.half) / target.resolution - 0.5
    row = (y + target.half) / target.resolution - 0.5
    v = map_coordinates(target.values, [row, col], order=1, mode="constant", cval=0.0)
    norm = max(float(np.abs(weights).sum()), 1e-12)
    return float(np.dot(weights, v)) / norm, float(np.mean(v != 0.0))


def match_submaps(
    target: Submap,
    source: Submap,
    initial: Pose,
    *,
    window: float,
    angle_window: float,
    angle_step: float = math.radians(1.0),
    separation: float = 0.3,
) -> GridMatch:
    """Find the pose of ``source`` on ``target`` within a window around ``initial``.

    Every heading ``angle_step`` apart within ``initial.theta +/- angle_window`` is tried, and
    for each the source's occupied cells, rotated, are splatted onto the target's grid and
    cross-correlated with it by FFT over the translations within ``window`` metres of
    ``initial`` (to the cell). The best is refined by bilinear look-ups, a quarter of a cell
    and a quarter of ``angle_step`` at a time.

    Parameters
    ----------
    target, source : Submap
        The submaps, each in its keyframe's frame, of the same resolution.
    initial : Pose
        The estimate of source's frame in target's.
    window : float
        Half-width of the translation search, metres.
    angle_window : float
        Half-width of the heading search, radians.
    angle_step : float
        Heading step, radians.
    separation : float
        How far (metres) from the best a pose must be to count as the runner-up (or 3 degrees
        in heading).

    Returns
    -------
    GridMatch
        The match.
    """
    res = target.resolution
    n = target.values.shape[0]
    reach = math.ceil(window / res)
    size = sfft.next_fast_len(n + 2 * reach + 1)
    padded = np.zeros((size, size))
    padded[:n, :n] = target.values
    target_f = sfft.rfft2(padded)
    weights = source.weights
    norm = max(float(np.abs(weights).sum()), 1e-12)
    sep = max(1, round(separation / res))
    angles = initial.theta + np.arange(-angle_window, angle_window + 1e-12, angle_step)
    lags = (np.arange(-reach, reach + 1) - reach) % size
    # Only shifts within the window (a disc).
    dr, dc = np.mgrid[-reach : reach + 1, -reach : reach + 1]
    in_window = dr * dr + dc * dc <= reach * reach
    per_angle: list[tuple[float, NDArray[np.float64]]] = []  # heading, scores of its shifts
    for theta in angles:
        c, s = math.cos(theta), math.sin(theta)
        x = c * source.xy[:, 0] - s * source.xy[:, 1] + initial.x
        y = s * source.xy[:, 0] + c * source.xy[:, 1] + initial.y
        cols = np.floor((x + target.half) / res).astype(np.int64) + reach
        rows = np.floor((y + target.half) / res).astype(np.int64) + reach
        inside = (cols >= 0) & (cols < size) & (rows >= 0) & (rows < size)
        image = np.zeros((size, size))
        np.add.at(image, (rows[inside], cols[inside]), weights[inside])
        # corr[k] = sum_m image[m] target[m + k] (circular; the padding keeps it from
        # wrapping). A source cell at target cell p sits at image[p + reach], so the shift d
        # cells scores corr[d - reach]: row i of ``shifts`` is the shift i - reach.
        corr = sfft.irfft2(target_f * np.conj(sfft.rfft2(image)), s=(size, size))
        shifts = np.where(in_window, corr[np.ix_(lags, lags)], -math.inf) / norm
        per_angle.append((float(theta), shifts))
    # The first heading with the best shift wins (argmax's order), as one pass would pick it.
    tops = [float(shifts.max()) for _, shifts in per_angle]
    theta, best_shifts = per_angle[int(np.argmax(tops))]
    r, q = divmod(int(np.argmax(best_shifts)), best_shifts.shape[1])
    conditioning = _conditioning(best_shifts, r, q, max(1, round(_CURVATURE_STEP / res)))
    # The runner-up: the best of the shifts far from the best (any heading), and of the
    # headings more than 3 degrees from the best.
    runner = -math.inf
    for (th, shifts), top in zip(per_angle, tops, strict=True):
        if abs(th - theta) > math.radians(3.0):
            runner = max(runner, top)
            continue
        masked = shifts.copy()
        masked[max(0, r - sep) : r + sep + 1, max(0, q - sep) : q + sep + 1] = -math.inf
        runner = max(runner, float(masked.max()))
    pose = Pose(initial.x + (q - reach) * res, initial.y + (r - reach) * res, theta)
    # Refine: a quarter cell and a quarter step at a time, to the neighbour that scores best.
    step_xy, step_th = res / 4, angle_step / 4
    current, _ = _score(target, source.xy, weights, pose)
    for _ in range(20):
        moved = False
        for dx, dy, dth in (
            (step_xy, 0, 0),
            (-step_xy, 0, 0),
            (0, step_xy, 0),
            (0, -step_xy, 0),
            (0, 0, step_th),
            (0, 0, -step_th),
        ):
            trial = Pose(pose.x + dx, pose.y + dy, pose.theta + dth)
            value, _ = _score(target, source.xy, weights, trial)
            if value > current + 1e-12:
                pose, current, moved = trial, value, True
        if not moved:
            break
    _, overlap = _score(target, source.xy, weights, pose)
    runner_up = max(runner, 0.0) if math.isfinite(runner) else 0.0
    return GridMatch(pose, current, runner_up, overlap, conditioning)


#: The curvature of the score is measured over this many metres (sonar walls are thick).
_CURVATURE_STEP = 0.2


def _conditioning(shifts: _F, r: int, q: int, h: int) -> float:
    """Return the ratio of the smaller to the larger curvature of ``shifts`` at (r, q).

    Second differences ``h`` cells apart along the rows, the columns and both diagonals give
    the 2 x 2 Hessian; 0 when the peak is too near the window's edge to measure.
    """
    n = shifts.shape[0]
    if not (h <= r < n - h and h <= q < n - h):
        return 0.0
    c = shifts[r, q]
    vals = [shifts[r + a, q + b] for a, b in ((h, 0), (-h, 0), (0, h), (0, -h), (h, h), (-h, -h))]
    vals += [shifts[r + h, q - h], shifts[r - h, q + h]]
    if not all(math.isfinite(v) for v in vals):
        return 0.0
    dyy = vals[0] + vals[1] - 2 * c
    dxx = vals[2] + vals[3] - 2 * c
    dxy = (vals[4] + vals[5] - vals[6] - vals[7]) / 4.0
    # Curvatures of -score (positive at a peak); a saddle or a flat direction gives <= 0.
    evals = np.linalg.eigvalsh(-np.array([[dxx, dxy], [dxy, dyy]]))
    if evals[1] <= 0.0:
        return 0.0
    return float(max(evals[0], 0.0) / evals[1])
