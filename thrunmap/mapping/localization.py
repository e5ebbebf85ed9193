"""Position tracking interleaved with mapping ([Thr98] section 2.3, equation (4)).

For every scan: predict the pose from odometry, then minimise

    J = a1 |xy - xy*|^2 + a2 (theta - theta*)^2 - a3 corr(pose) - a4 sum phi(Delta)

by gradient descent from the prediction within an iteration budget (anytime), and integrate
the scan into the global map at the corrected pose. ``corr`` correlates the scan's local map
with the global map built so far: the informative local cells are placed in the world at the
pose and the global map is read there by bilinear interpolation, so corr is differentiable in
the pose. ``phi`` is the wall-orientation reward of :mod:`thrunmap.walls`.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..geometry import Pose, wrap_angle
from ..io.records import ScanRecord
from ..jit import loader
from ..sensing.local_grid import Interpreter
from ..threads import ahead
from .occupancy import OccupancyGrid, Sample
from .scanmatch import (
    DEGENERATE,
    ICP_SIGMA,
    CloudTarget,
    Match,
    PointMap,
    drop_degenerate,
    icp,
    scan_normals,
    scan_points,
    transform,
)
from .walls import WallFrame, scan_lines_block, wall_direction, wall_heading, wall_term

__all__ = [
    "LocalizeOptions",
    "LocalizeResult",
    "MatchField",
    "Objective",
    "ScanFeatures",
    "Tracker",
    "descend",
    "localize",
    "matched_cells",
]


# The odometry's heading random walk (LocalizeOptions.odometry_drift): a differential drive
# whose wheels each err by 5 mm per square-root metre on a 0.5 m base, the simulator's
# Pioneer-class default, 0.81 degrees per square-root metre driven and 0.41 per square-root
# radian turned on the spot. The line sigma of the wall direction's filter: a sonar line
# scatters 2.2 degrees about the walls within 5 degrees of them (3 degrees over all lines),
# at the true poses of the training offices (office:0-3), but the lines of consecutive scans
# repeat the same view and do not average out as independent ones would. 6 degrees was
# chosen on office:0-11 (RMS error of the wall direction: the first 25 scans' mean 1.24
# degrees; the filter with 2.2 / 4 / 6 degrees 1.02 / 0.93 / 0.90; docs/localization.md).
ODOMETRY_DRIFT = (math.radians(0.81), math.radians(0.41))
WALL_LINE_SIGMA = math.radians(6.0)
# The grid matcher's Gaussian wall reward: its standard deviation, and the gain the sonar
# takes with it (chosen on the training offices, docs/localization.md "The gains"); the
# sonar's gain for the paper's phi, tuned the same way before.
WALL_SCALE = math.radians(5.0)
PAPER_WALL_GAIN = 3.0
WALL_REWARDS = ("gaussian", "paper")


@dataclass(frozen=True)
class LocalizeOptions:
    """Gains of J ([Thr98] equation (4)) and the search budget.

    :meth:`tuned` gives the defaults per sensor, chosen
    on training worlds (``make tune-localize``; docs/localization.md has the table).

    a1 per square metre and a2 per square radian weigh the odometry prediction; a3 the map
    correlation (a mean of P - 0.5 values, so at most 0.5); a4 the wall reward (per square
    radian and line). ``iterations``: evaluations of J per scan, the anytime budget.
    ``max_correction`` (m, rad): a search that ends farther from the prediction, or meets a
    value that is not finite, is taken as diverged and the prediction is used instead.
    ``match_margin``: local cells within this many metres of the local map's edge are left
    out of the correlation (beyond the map's frontier, they would slide scans backwards).
    ``smoothing``: the Gaussian (cells) over the map that widens the basin of attraction;
    the map is re-read every ``field_every`` scans. ``wall_init_scans``: the scans whose lines
    give the building's wall direction.

    Attributes
    ----------
    a1 : float
        Gain of the squared position offset from the odometry prediction, per m^2.
    a2 : float
        Gain of the squared heading offset from the prediction, per rad^2.
    a3 : float
        Gain of the map correlation.
    a4 : float
        "grid": gain of the wall-orientation reward, per rad^2 and line (the Gaussian
        reward's curvature at the walls is ``a4``, the paper's phi's slope ``a4`` times 30
        degrees). "points": weight of
        the walls' heading measurement (:func:`thrunmap.mapping.walls.wall_heading`), whose
        information is ``a4 / sigma^2``, sigma its measured precision (``Tracker``); 0 leaves
        it out.
    iterations : int
        Evaluations of J per scan (the anytime budget).
    map_matching : bool
        Use the correlation term.
    walls : bool
        Use the wall-orientation term.
    wall_scale : float or None
        "grid": the Gaussian wall reward's standard deviation, radians
        (:func:`thrunmap.mapping.walls.wall_term`); None for the paper's phi.
    wall_init_scans : int
        Number of first scans whose lines give the wall direction theta_wall (its first
        estimate, with the grid matcher and odometry).
    odometry_drift : tuple of (float, float)
        The odometry's heading random walk, for the wall direction's estimate: standard
        deviation per square-root metre of travel and per square-root radian of turning,
        radians.
    informative : float
        Local cells with P - 0.5 above this take part in the correlation.
    max_correction : tuple of (float, float)
        Largest accepted correction from the prediction, (metres, radians).
    step : tuple of (float, float)
        Initial descent steps, (metres for x and y, radians for theta).
    smoothing : float
        Standard deviation of the Gaussian over the match field, cells.
    field_every : int
        Scans between re-reads of the map into the match field.
    match_margin : float
        Local cells this close to the local map's edge are left out, metres.
    matcher : {"grid", "points"}
        How scans are matched against the map: "grid", the paper's J above (the local map
        correlated with the global map, by anytime descent); "points", point-to-line ICP of the
        scan's end points against the end points of the scans before, with the odometry
        prediction as a Gaussian prior (laser only: a sonar's few wide readings give no
        usable lines), and the walls' heading weighted by ``a4``. The gains a1..a3 and
        ``iterations`` belong to "grid".
    point_radius : float
        "points": end points within this distance of the prediction form the target, metres.
    point_voxel : float
        "points": the map keeps one end point per square of this size, metres.
    """

    a1: float = 200.0
    a2: float = 8.0
    a3: float = 0.3
    a4: float = 3.0
    iterations: int = 25
    map_matching: bool = True
    walls: bool = True
    wall_scale: float | None = WALL_SCALE
    wall_init_scans: int = 25
    odometry_drift: tuple[float, float] = ODOMETRY_DRIFT
    informative: float = 0.15
    max_correction: tuple[float, float] = (1.0, 0.35)
    step: tuple[float, float] = (0.02, 0.01)
    smoothing: float = 1.5
    field_every: int = 5
    match_margin: float = 2.0
    matcher: str = "grid"
    point_radius: float = 15.0
    point_voxel: float = 0.05

    def __post_init__(self) -> None:
        """Refuse a wall reward scale or an odometry drift that is not a usable angle."""
        if self.wall_scale is not None and not (
            math.isfinite(self.wall_scale) and self.wall_scale > 0
        ):
            raise ValueError(
                f"wall_scale must be a positive angle in radians or None, not {self.wall_scale!r}"
            )
        drift = tuple(self.odometry_drift)
        if len(drift) != 2 or not all(math.isfinite(d) and d >= 0 for d in drift):
            raise ValueError(
                "odometry_drift must be two finite, non-negative angles in radians (per "
                f"square-root metre and per square-root radian), not {self.odometry_drift!r}"
            )

    @classmethod
    def tuned(cls, sensor: str, *, wall_reward: str = "gaussian") -> LocalizeOptions:
        """Return the default gains for "sonar" (the network or the classic model) or "laser".

        Parameters
        ----------
        sensor : str
            ``"laser"`` for the laser's gains; anything else gives the sonar's.
        wall_reward : {"gaussian", "paper"}
            The grid matcher's wall reward: the Gaussian (the default) or the paper's phi,
            each with the sonar gain a4 chosen for it.

        Returns
        -------
        LocalizeOptions
            The tuned a1..a4, every other option at its default.

        Raises
        ------
        ValueError
            For another ``wall_reward``.
        """
        if wall_reward not in WALL_REWARDS:
            raise ValueError(f"wall_reward must be one of {WALL_REWARDS}, not {wall_reward!r}")
        laser = sensor == "laser"
        gains = TUNED["laser" if laser else "sonar"]
        paper = wall_reward == "paper"
        return cls(
            a1=gains["a1"],
            a2=gains["a2"],
            a3=gains["a3"],
            a4=PAPER_WALL_GAIN if paper and not laser else gains["a4"],
            wall_scale=None if paper else WALL_SCALE,
            matcher="points" if laser else "grid",
        )


# The laser's wall heading ("points" matcher): the scans over which its precision is
# measured (about 3 minutes at 5 scans/s), its sigma until 50 scans gave one (about one
# line's spread about the walls in the training offices, 0.52-0.57 degrees with true poses),
# and the floor (the bare loop's per-scan disagreement is about 0.03 degrees).
WALL_SIGMA_WINDOW = 1000
WALL_SIGMA_SCANS = 50
WALL_SIGMA_START = math.radians(0.5)
WALL_SIGMA_MIN = math.radians(0.02)
# The gate on its disagreement with the match: 3 sigma, and at least 1 degree (a wall
# direction's drift over a corner or two).
WALL_GATE_SIGMAS = 3.0
WALL_GATE_MIN = math.radians(1.0)


# The best of a grid of gains by mean position error over 5-minute runs in training worlds,
# tools/tune_localize.py: sonar a1, a3 on office:0..2 with the paper's phi (0.335 m, a4 3);
# then a2, a4 and the Gaussian reward's scale on office:0..5 (a4 10 at 5 degrees: 0.202 m
# against the paper's phi at a4 3, 0.279 m). The laser's a4 (its points
# matcher uses no other gain; a1 and a3 are the grid matcher's): office:0..3, a4 0, 0.1 and
# 0.3 all 0.011 m, 1 0.015 m, 10 0.017 m; the largest of the best.
TUNED: dict[str, dict[str, float]] = {
    "sonar": {"a1": 200.0, "a2": 8.0, "a3": 0.3, "a4": 10.0},
    "laser": {"a1": 1000.0, "a2": 8.0, "a3": 3.0, "a4": 0.3},
}


@dataclass
class LocalizeResult:
    """The corrected trajectory (scan times and poses), the map, and what happened.

    Attributes
    ----------
    times : list of float
        Scan times, seconds.
    poses : list of Pose
        The corrected pose at each scan, in the tracker's frame, metres and radians.
    theta_wall : float or None
        The building's wall direction, radians; None when it was not (yet) estimated.
    theta_wall_sigma : float or None
        Its standard deviation, radians, where a :class:`~thrunmap.mapping.walls.WallFrame`
        estimated it (the grid matcher with odometry); None otherwise.
    diverged : int
        Scans whose search diverged (the prediction was used instead).
    lines : int
        Wall lines found in the scans, in all.
    seconds : float
        Wall-clock time of :func:`localize`, seconds.
    """

    times: list[float] = field(default_factory=list)
    poses: list[Pose] = field(default_factory=list)
    theta_wall: float | None = None
    theta_wall_sigma: float | None = None
    diverged: int = 0
    lines: int = 0
    seconds: float = 0.0


class LeftWindow(Exception):
    """A search sampled a :class:`MatchField` outside the square it was computed on."""


class MatchField:
    """The global map as scans are matched against it.

    max(P - 0.5, 0) on explored cells (0 on
    free and unexplored ones), smoothed by a Gaussian of ``sigma`` cells for a wider basin of
    attraction.

    Parameters
    ----------
    grid : OccupancyGrid
        The global map built so far.
    sigma : float
        Standard deviation of the Gaussian, cells (0: no smoothing).
    around : tuple of (int, int), optional
        Compute the field only on the grid's cells within ``half`` cells (a square) of this
        cell (row, col): the same values there as on the whole grid. A sample that needs a
        cell of the grid outside that square raises :class:`LeftWindow`.
    half : int
        Half the side of that square, cells.

    Attributes
    ----------
    spec : GridSpec
        The map's layout, its frame, metres.
    values : (rows, cols) ndarray of float64
        The smoothed field, on the square's cells (the whole grid without ``around``).
    row0, col0 : int
        The grid cell of ``values[0, 0]``.
    """

    row0: int = 0
    col0: int = 0

    def __init__(
        self,
        grid: OccupancyGrid,
        sigma: float,
        *,
        around: tuple[int, int] | None = None,
        half: int = 0,
    ) -> None:
        from scipy import ndimage

        self.spec = grid.spec
        rows, cols = grid.spec.shape
        e0, e1, f0, f1 = 0, rows, 0, cols
        if around is not None:
            e0, e1 = max(0, around[0] - half), min(rows, around[0] + half + 1)
            f0, f1 = max(0, around[1] - half), min(cols, around[1] + half + 1)
            if e0 >= e1 or f0 >= f1:
                e0, e1, f0, f1 = 0, rows, 0, cols
        # Strategy: the Gaussian reaches int(4 sigma + 0.5) cells (scipy's truncate of 4), so
        # the field on the square is computed from the map on the square grown by that much
        # and cut back: every value the same as on the whole grid (scipy sums each output's
        # taps in the same order whatever the line's length; at the grid's own edges both
        # reflect alike). Tracking then costs a window of the map per refresh, not all of it.
        grow = int(4.0 * sigma + 0.5) + 1 if sigma > 0 else 0
        a0, a1 = max(0, e0 - grow), min(rows, e1 + grow)
        b0, b1 = max(0, f0 - grow), min(cols, f1 + grow)
        box = (slice(a0, a1), slice(b0, b1))
        log_odds = grid.values[box] * grid.scale
        p = np.clip(1.0 / (1.0 + np.exp(-np.clip(log_odds, -700.0, 700.0))), 1e-6, 1.0 - 1e-6)
        occ = np.where(grid.explored[box], np.maximum(p - 0.5, 0.0), 0.0)
        if sigma > 0:
            occ = ndimage.gaussian_filter(occ, sigma)
        self.values = np.ascontiguousarray(occ[e0 - a0 : e1 - a0, f0 - b0 : f1 - b0], np.float64)
        self.row0, self.col0 = e0, f0

    @property
    def whole(self) -> bool:
        """Whether the field covers the whole grid."""
        return self.values.shape == self.spec.shape

    def sample(
        self, wx: NDArray[np.float64], wy: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Sample the field at world points by bilinear interpolation, with its derivatives.

        The field and its x and y derivatives;
        0 outside the grid. (Written out rather than scipy's map_coordinates because the
        descent needs the derivatives of the same interpolant.) This is the interpolation of
        [Thr98] equation (3).

        Parameters
        ----------
        wx, wy : ndarray of float64
            Points in the map's frame, metres, any one shape.

        Returns
        -------
        value : ndarray of float64
            The field at the points, shape of ``wx``.
        dx, dy : ndarray of float64
            Its derivatives along x and y, per metre, shape of ``wx``.
        """
        spec = self.spec
        fx = (wx - spec.origin_x) / spec.resolution - 0.5
        fy = (wy - spec.origin_y) / spec.resolution - 0.5
        c0 = np.floor(fx).astype(np.int64)
        r0 = np.floor(fy).astype(np.int64)
        ax, ay = fx - c0, fy - r0
        inside = (c0 >= 0) & (r0 >= 0) & (c0 + 1 < spec.cols) & (r0 + 1 < spec.rows)
        c0, r0 = np.where(inside, c0 - self.col0, 0), np.where(inside, r0 - self.row0, 0)
        f = self.values
        if (
            not self.whole
            and ((c0 < 0) | (r0 < 0) | (c0 + 1 >= f.shape[1]) | (r0 + 1 >= f.shape[0])).any()
        ):
            raise LeftWindow
        g00, g01 = f[r0, c0], f[r0, c0 + 1]
        g10, g11 = f[r0 + 1, c0], f[r0 + 1, c0 + 1]
        val = g00 * (1 - ax) * (1 - ay) + g01 * ax * (1 - ay) + g10 * (1 - ax) * ay + g11 * ax * ay
        dgx = ((g01 - g00) * (1 - ay) + (g11 - g10) * ay) / spec.resolution
        dgy = ((g10 - g00) * (1 - ax) + (g11 - g01) * ax) / spec.resolution
        return val * inside, dgx * inside, dgy * inside


@lru_cache(maxsize=8)
def _reach(size: int, resolution: float, margin: float) -> NDArray[np.bool_]:
    """Mark local cells at least ``margin`` m inside the local map's range (cached per grid)."""
    half = size // 2
    ring = np.hypot(*np.mgrid[-half : size - half, -half : size - half]) * resolution
    return np.asarray(ring <= half * resolution - margin)


def matched_cells(
    local: NDArray[np.float32], local_resolution: float, options: LocalizeOptions
) -> list[tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]]:
    """Return the local cells each scan's match places in the map, with their weights.

    The cells more than ``options.informative`` above P = 0.5 and ``options.match_margin``
    inside the local map's range. They do not depend on the scan's pose, so a block of scans
    is done at once, ahead of the search.

    Parameters
    ----------
    local : (N, size, size) ndarray of float32
        N local maps, P(occupied), robot frame, robot at the middle cell.
    local_resolution : float
        Cell size of the local maps, metres.
    options : LocalizeOptions
        ``informative`` and ``match_margin``.

    Returns
    -------
    list of (qx, qy, w)
        Per scan: the cells' x and y in the robot frame (metres) and their weights P - 0.5,
        each a (K,) ndarray of float64, in row-major cell order.
    """
    size = local.shape[1]
    half = size // 2
    reach = _reach(size, local_resolution, options.match_margin)
    scan, rows, cols = np.nonzero((local - 0.5 > options.informative) & reach)
    qx = (cols - half) * local_resolution
    qy = (rows - half) * local_resolution
    w = local[scan, rows, cols].astype(np.float64) - 0.5
    cuts = np.searchsorted(scan, np.arange(1, len(local)))
    return list(zip(np.split(qx, cuts), np.split(qy, cuts), np.split(w, cuts), strict=True))


class ScanFeatures(NamedTuple):
    """What a scan's match needs that does not depend on its pose (:meth:`Tracker.features`).

    Attributes
    ----------
    lines : (L,) ndarray of float64 or None
        The scan's wall lines, robot frame (None when the tracker uses no wall term).
    cells : tuple of three ndarray of float64 or None
        Its matched cells, as :func:`matched_cells` gives them (None when the tracker does not
        match against the map).
    """

    lines: NDArray[np.float64] | None
    cells: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]] | None


class Objective:
    """J and its gradient for one scan (see the module docstring).

    corr is the mean, weighted by the scan's confidence w = P_local - 0.5, of the match field
    under the scan's occupied cells. Only walls are matched with walls: with the signed
    product of (P_local - 0.5)(P_global - 0.5) over all cells, free cells pulled scans towards
    wherever the map was already free (most cells are free) and biased each match by a cell
    or more; so did normalising the field by the explored area.

    Parameters
    ----------
    match : MatchField or None
        The global map to correlate with; None leaves the correlation out.
    local : (size, size) ndarray of float32
        The scan's local map, P(occupied), robot frame, robot at the middle cell.
    local_resolution : float
        Cell size of the local map, metres.
    prediction : Pose
        The odometry prediction, map frame, metres and radians.
    lines : (L,) ndarray of float64
        Directions of the scan's wall lines relative to the robot, radians.
    theta_wall : float or None
        The building's wall direction, radians; None leaves the wall term out.
    options : LocalizeOptions
        Gains and switches.
    cells : tuple of three ndarray of float64, optional
        The scan's matched cells as :func:`matched_cells` gives them (computed from ``local``
        when not given).
    """

    def __init__(
        self,
        match: MatchField | None,
        local: NDArray[np.float32],
        local_resolution: float,
        prediction: Pose,
        lines: NDArray[np.float64],
        theta_wall: float | None,
        options: LocalizeOptions,
        cells: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]] | None = None,
    ) -> None:
        self.match, self.prediction, self.options = match, prediction, options
        if cells is None:
            cells = matched_cells(local[None], local_resolution, options)[0]
        self.qx, self.qy, self.w = cells
        self.w_norm = self.w / self.w.sum() if len(self.w) else self.w
        self.lines = lines
        self.theta_wall = theta_wall

    def correlation(self, pose: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        """Compute corr at ``pose`` (x, y, theta) and its gradient.

        Parameters
        ----------
        pose : (3,) ndarray of float64
            x, y (metres) and theta (radians), map frame.

        Returns
        -------
        corr : float
            The weighted mean of the match field under the scan's occupied cells.
        grad : (3,) ndarray of float64
            Its derivatives by x, y (per metre) and theta (per radian).
        """
        if self.match is None or len(self.w) == 0:
            return 0.0, np.zeros(3)
        x, y, th = (float(v) for v in pose)
        c, s = math.cos(th), math.sin(th)
        wx = x + c * self.qx - s * self.qy
        wy = y + s * self.qx + c * self.qy
        g, gx, gy = self.match.sample(wx, wy)
        dwx_dth = -s * self.qx - c * self.qy
        dwy_dth = c * self.qx - s * self.qy
        w = self.w / self.w.sum()
        grad = np.array([gx @ w, gy @ w, (gx * dwx_dth + gy * dwy_dth) @ w])
        return float(g @ w), grad

    def __call__(self, pose: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        """Evaluate J at ``pose`` and its gradient ([Thr98] equation (4)).

        Parameters
        ----------
        pose : (3,) ndarray of float64
            x, y (metres) and theta (radians), map frame.

        Returns
        -------
        j : float
            The value of J.
        grad : (3,) ndarray of float64
            Its derivatives by x, y (per metre) and theta (per radian).
        """
        x, y, th = (float(v) for v in pose)
        o = self.options
        p = self.prediction
        dth = float(wrap_angle(th - p.theta))
        j = o.a1 * ((x - p.x) ** 2 + (y - p.y) ** 2) + o.a2 * dth**2
        grad = np.array([2 * o.a1 * (x - p.x), 2 * o.a1 * (y - p.y), 2 * o.a2 * dth])
        if o.map_matching and o.a3:
            corr, dcorr = self.correlation(pose)
            j -= o.a3 * corr
            grad = grad - o.a3 * dcorr
        if o.walls and self.theta_wall is not None and len(self.lines):
            phi, dphi = wall_term(th, self.lines, self.theta_wall, o.wall_scale)
            j -= o.a4 * phi
            grad[2] -= o.a4 * dphi
        return j, grad


def descend(objective: Objective, start: Pose, options: LocalizeOptions) -> Pose | None:
    """Gradient descent on J from ``start`` within ``options.iterations`` evaluations.

    Each coordinate moves against the sign of its derivative by its own step, which grows by
    1.3 after a step that lowered J and halves after one that did not (x and y in metres,
    theta in radians, so the gradient's mixed units never have to be balanced). Every iterate
    is at least as good as the last, so the search can stop at any time: an anytime
    algorithm as [Thr98] asks. None when J or its gradient is not finite.

    Parameters
    ----------
    objective : Objective
        J for one scan.
    start : Pose
        Where the search starts (the prediction), map frame, metres and radians.
    options : LocalizeOptions
        The budget (``iterations``) and initial steps (``step``).

    Returns
    -------
    Pose or None
        The best pose found, heading wrapped into [-pi, pi); None when J or its gradient is
        not finite.
    """
    kernel = _descend_kernel() if isinstance(objective, Objective) else None
    if kernel is not None:
        return _descend_compiled(kernel, objective, start, options)
    p = np.array([start.x, start.y, start.theta])
    j, g = objective(p)
    if not (math.isfinite(j) and np.isfinite(g).all()):
        return None
    steps = np.array([options.step[0], options.step[0], options.step[1]])
    for _ in range(options.iterations):
        trial = p - steps * np.sign(g)
        jt, gt = objective(trial)
        if not (math.isfinite(jt) and np.isfinite(gt).all()):
            return None
        if jt < j:
            p, j, g = trial, jt, gt
            steps *= 1.3
        else:
            steps *= 0.5
            if steps.max() < 1e-5:
                break
    return Pose(float(p[0]), float(p[1]), float(wrap_angle(p[2])))


class Tracker:
    """Position tracking one scan at a time ([Thr98] section 2.3).

    :meth:`step` predicts the pose of the next scan,
    corrects it against the map built so far and integrates the scan there. :func:`localize`
    runs it over a log; the exploring robot runs it live.

    Poses are in the frame of ``start`` (the first scan is placed at its odometry pose, or at
    ``start`` when given). Without odometry the prediction is a constant-velocity model.

    Parameters
    ----------
    angles : (B,) ndarray of float64
        Beam directions relative to the heading, radians.
    max_range : float
        The sensor's maximum range, metres.
    grid : OccupancyGrid
        The map to build; scans are integrated at the corrected poses.
    options : LocalizeOptions
        Gains of J and the search budget.
    local_resolution : float
        Cell size of the local maps, metres.
    start : Pose, optional
        Where to place the first scan (default: its odometry pose, or the origin).

    Attributes
    ----------
    result : LocalizeResult
        The poses so far and what happened.
    est : Pose or None
        The last corrected pose; None before the first scan.
    keep_samples : bool
        Keep each scan's :class:`~thrunmap.mapping.occupancy.Sample` of the grid in
        ``last_sample``, for another map of the same layout at the same poses.
    last_sample : Sample or None
        The last scan's, with ``keep_samples``.
    """

    keep_samples: bool = False
    last_sample: Sample | None = None

    def __init__(
        self,
        *,
        angles: NDArray[np.float64],
        max_range: float,
        grid: OccupancyGrid,
        options: LocalizeOptions,
        local_resolution: float,
        start: Pose | None = None,
    ) -> None:
        self.grid, self.options, self.res = grid, options, local_resolution
        self.angles, self.max_range = angles, max_range
        self.start = start
        self.result = LocalizeResult()
        self.est: Pose | None = None
        self._last_step = Pose(0.0, 0.0, 0.0)
        self._last_odom: Pose | None = None
        self._init_lines: list[NDArray[np.float64]] = []
        self._init_steps: list[tuple[float, float, NDArray[np.float64]]] = []
        self._wall_frame: WallFrame | None = None
        self._wall_odom: Pose | None = None
        self._wall_offset = 0.0
        self._match: MatchField | None = None
        self._field_at = 0
        self.points_mode = options.matcher == "points"
        self.use_walls = options.walls and options.a4 > 0
        self.use_map = options.map_matching and options.a3 > 0 and not self.points_mode
        self._cloud = PointMap(options.point_voxel) if self.points_mode else None
        self._target: CloudTarget | None = None
        self._target_at: tuple[int, Pose] | None = None
        self._wall_misfit: deque[float] = deque(maxlen=WALL_SIGMA_WINDOW)
        # Lines through five or more adjacent readings ([Thr98]); for a laser's dense beams, as
        # many as span 10 degrees, so that a line is long enough to give a direction.
        spacing = abs(float(angles[1] - angles[0])) if len(angles) > 1 else math.pi
        self.window = max(5, math.ceil(math.radians(10.0) / spacing) + 1)

    def _field(self, local: NDArray[np.float32], prediction: Pose) -> MatchField:
        """Return the match field for the next scans (around the prediction, compiled search).

        The window holds the local map's reach and 3 m more on each side, for the motion
        until the next refresh and the search's own steps; a search that leaves it is done
        again on the whole grid (:class:`LeftWindow`). Without numba, the whole grid.
        """
        if _descend_kernel() is None:
            return MatchField(self.grid, self.options.smoothing)
        spec = self.grid.spec
        reach = (local.shape[0] // 2 + 1) * self.res + 3.0
        return MatchField(
            self.grid,
            self.options.smoothing,
            around=spec.cell_from_point(prediction.x, prediction.y),
            half=math.ceil(reach / spec.resolution),
        )

    def _match_points(
        self,
        ranges: NDArray[np.float32],
        prediction: Pose,
        odom: Pose | None,
        i: int,
        lines: NDArray[np.float64] | None = None,
        theta_wall: float | None = None,
    ) -> Pose:
        """Match the scan's end points against the point map by ICP; add them at the result."""
        assert self._cloud is not None
        options = self.options
        points = scan_points(ranges, self.angles, self.max_range)
        pose = prediction
        if i > 0 and len(points) >= 10:
            moved = (
                math.inf
                if self._target_at is None
                else math.hypot(
                    prediction.x - self._target_at[1].x, prediction.y - self._target_at[1].y
                )
            )
            if (
                self._target_at is None
                or i - self._target_at[0] >= options.field_every
                or moved > 1.0
            ):
                self._target = self._cloud.near(prediction, options.point_radius)
                self._target_at = (i, prediction)
            assert self._target is not None
            normals = scan_normals(points)
            prior_info = None
            if odom is not None and self._last_odom is not None:
                # The odometry's uncertainty over this step: 5 cm and 0.02 rad plus a tenth of
                # the motion (drifting encoders on real floors, not the simulator's model).
                inc = odom.relative_to(self._last_odom)
                dist = math.hypot(inc.x, inc.y)
                sxy = 0.05 + 0.1 * dist
                sth = 0.02 + 0.1 * abs(inc.theta) + 0.02 * dist
                prior_info = np.diag([sxy**-2, sxy**-2, sth**-2])
            found = icp(
                self._target,
                points,
                prediction,
                prior=prediction if prior_info is not None else None,
                prior_information=prior_info,
                gate=(0.5, 0.1),
                source_normals=normals,
            )
            ok = (
                found.inliers * len(points) >= 10
                and math.isfinite(found.pose.x)
                and not _too_far(found.pose, prediction, options)
            )
            if ok and theta_wall is not None and lines is not None and len(lines):
                found = self._wall_refine(found, prediction, prior_info, lines, theta_wall)
            if ok:
                pose = found.pose
            else:
                self.result.diverged += 1
        self._cloud.add(transform(points, pose), (pose.x, pose.y))
        return pose

    def _wall_refine(
        self,
        found: Match,
        prediction: Pose,
        prior_info: NDArray[np.float64] | None,
        lines: NDArray[np.float64],
        theta_wall: float,
    ) -> Match:
        """Refine a laser match with the walls' heading, where the walls agree with it.

        The paper's wall term for the laser: the heading at which the scan's lines are
        parallel or orthogonal to the walls is a measurement of the heading in the building's
        frame, which the point map, built by the tracker itself, is not (its heading error
        grows with every corner). It is taken at the match's heading, not the prediction's
        (odometry can be off by more than the 5 degree window when the robot turns fast
        between scans, and the lines in the window are then not walls), and used only where it
        lies within WALL_GATE_SIGMAS of its own measured sigma (and at least WALL_GATE_MIN) of
        the match. Its weight is ``a4 / sigma^2``, sigma the spread of its disagreement with
        the match over the recent scans (:meth:`_wall_sigma`), so that a building less square
        than assumed weakens it by itself.
        """
        measured = wall_heading(found.pose.theta, lines, theta_wall)
        if measured is None:
            return found
        misfit = float(wrap_angle(measured[0] - found.pose.theta))
        sigma = self._wall_sigma()
        self._wall_misfit.append(abs(misfit))
        if abs(misfit) > max(WALL_GATE_SIGMAS * sigma, WALL_GATE_MIN):
            return found
        # The match and the measurement combined as two Gaussians, by one Gauss-Newton step
        # at the match's correspondences: its information (the point-to-line residuals' at
        # ICP's sigma, and the odometry prior's) and the measurement's on the heading. The
        # heading's correlation with the position moves the position with it. (A second ICP
        # from the match, with the measurement as a prior, gave the same tours at 1.4 times
        # the cost.)
        weight = self.options.a4 / sigma**2
        # (ICP's own rule for a direction the scan does not determine: left to the prior.)
        info, _ = drop_degenerate(found.information / ICP_SIGMA**2, np.zeros(3), DEGENERATE)
        if prior_info is not None:
            info = info + prior_info
        info[2, 2] += weight
        try:
            step = np.linalg.solve(info, np.array([0.0, 0.0, weight * misfit]))
        except np.linalg.LinAlgError:
            return found
        pose = Pose(
            found.pose.x + float(step[0]),
            found.pose.y + float(step[1]),
            float(wrap_angle(found.pose.theta + float(step[2]))),
        )
        if not all(map(math.isfinite, (pose.x, pose.y, pose.theta))):
            return found
        if _too_far(pose, prediction, self.options):
            return found
        return replace(found, pose=pose)

    def _wall_sigma(self) -> float:
        """Return the walls' heading measurement's standard deviation, radians.

        1.4826 times the median of its recent absolute disagreements with the tracked heading
        (the MAD estimate of a Gaussian's sigma, robust to the scans whose lines were not
        walls), at least WALL_SIGMA_MIN; WALL_SIGMA_START until WALL_SIGMA_SCANS scans gave
        one.
        """
        if len(self._wall_misfit) < WALL_SIGMA_SCANS:
            return WALL_SIGMA_START
        return max(1.4826 * float(np.median(self._wall_misfit)), WALL_SIGMA_MIN)

    def features(
        self, ranges: NDArray[np.float32], local: NDArray[np.float32]
    ) -> list[ScanFeatures]:
        """Return the pose-free parts of a block of scans' matches, for :meth:`step`.

        Thread-safe: :func:`localize` computes them ahead of the search, with the local maps.

        Parameters
        ----------
        ranges : (N, B) ndarray of float32
            The scans' ranges, metres.
        local : (N, size, size) ndarray of float32
            Their local maps, P(occupied), robot frame.

        Returns
        -------
        list of ScanFeatures
            One per scan.
        """
        n = len(ranges)
        lines: list[NDArray[np.float64] | None] = [None] * n
        cells: list[Any] = [None] * n
        if self.use_walls:
            lines = list(
                scan_lines_block(ranges, self.angles, max_range=self.max_range, window=self.window)
            )
        if not self.points_mode and (self.use_map or self.use_walls):
            cells = matched_cells(local, self.res, self.options)
        return [ScanFeatures(a, b) for a, b in zip(lines, cells, strict=True)]

    def _wall_direction(
        self,
        i: int,
        lines: NDArray[np.float64],
        pose: Pose,
        prediction: Pose,
        odom: Pose | None,
    ) -> None:
        """Estimate theta_wall from scan ``i``'s lines (robot frame), into ``result``.

        The laser's ICP: its lines at the first scans' matched poses, by the median; the
        matched headings are precise, and the median resists the windows spanning a corner.
        The grid matcher with odometry: a :class:`~thrunmap.mapping.walls.WallFrame` over
        every scan's lines placed at the odometry's heading, started from the first scans'
        mean ([Thr98]); sonar headings are held by the wall term itself, so lines placed at
        them would only confirm the first estimate. Without odometry: the first scans' lines
        at the predicted poses, as [Thr98] does.
        """
        options, result = self.options, self.result
        if self.points_mode or (odom is None and self._wall_frame is None):
            if result.theta_wall is None:
                self._init_lines.append(
                    lines + (pose.theta if self.points_mode else prediction.theta)
                )
                if i + 1 >= options.wall_init_scans:
                    result.theta_wall = wall_direction(
                        np.concatenate(self._init_lines), median=self.points_mode
                    )
            return
        if odom is None:
            return
        if self._wall_odom is None:
            # The odometry's heading in the tracker's frame: odometry's own, turned to start
            # at the first pose's (the lines count modulo 90 degrees, so no unwrapping).
            self._wall_offset = pose.theta - odom.theta
            travel = turn = 0.0
        else:
            rel = odom.relative_to(self._wall_odom)
            travel, turn = math.hypot(rel.x, rel.y), rel.theta
        self._wall_odom = odom
        placed = lines + (odom.theta + self._wall_offset)
        frame = self._wall_frame
        if frame is None:
            self._init_steps.append((travel, turn, placed))
            if len(self._init_steps) < options.wall_init_scans:
                return
            first = wall_direction(np.concatenate([z for _, _, z in self._init_steps]))
            if first is None:
                return
            frame = self._wall_frame = WallFrame(
                first, line_sigma=WALL_LINE_SIGMA, drift=options.odometry_drift
            )
            steps, self._init_steps = self._init_steps, []
        else:
            steps = [(travel, turn, placed)]
        for travel, turn, z in steps:
            frame.predict(travel, turn)
            frame.update(z)
        result.theta_wall, result.theta_wall_sigma = frame.direction, frame.sigma

    def step(
        self,
        ranges: NDArray[np.float32],
        local: NDArray[np.float32],
        t: float,
        odom: Pose | None,
        features: ScanFeatures | None = None,
    ) -> Pose:
        """Track one scan, integrate it into the grid at the corrected pose, return that pose.

        Parameters
        ----------
        ranges : (B,) ndarray of float32
            The scan's ranges, metres (for the wall lines).
        local : (size, size) ndarray of float32
            The scan's local map, P(occupied), robot frame.
        t : float
            The scan's time, seconds.
        odom : Pose or None
            The odometry pose at ``t``, frame ``odom``; None without odometry.
        features : ScanFeatures, optional
            The scan's :meth:`features`, when computed ahead (else computed here).

        Returns
        -------
        Pose
            The corrected pose, in the tracker's frame, metres and radians.
        """
        options, result = self.options, self.result
        i = len(result.poses)
        if i == 0:
            first = self.start if self.start is not None else odom
            prediction = first if first is not None else Pose(0.0, 0.0, 0.0)
        else:
            assert self.est is not None
            if odom is not None and self._last_odom is not None:
                prediction = self.est.compose(odom.relative_to(self._last_odom))
            else:
                prediction = self.est.compose(self._last_step)
        if features is None:
            features = self.features(np.asarray(ranges)[None], np.asarray(local)[None])[0]
        lines = features.lines
        result.lines += 0 if lines is None else len(lines)
        theta_wall = result.theta_wall
        pose = prediction
        if self._cloud is not None:
            pose = self._match_points(ranges, prediction, odom, i, lines, theta_wall)
        elif i > 0 and (self.use_map or theta_wall is not None):
            if self.use_map and (self._match is None or i - self._field_at >= options.field_every):
                self._match, self._field_at = self._field(local, prediction), i
            objective = Objective(
                self._match if self.use_map else None,
                local,
                self.res,
                prediction,
                lines if lines is not None else np.zeros(0),
                theta_wall,
                options,
                features.cells,
            )
            try:
                found = descend(objective, prediction, options)
            except LeftWindow:
                # The search went beyond the window the field was computed on: the same field
                # on the whole grid (equal values on the window), and the same search again.
                self._match = objective.match = MatchField(self.grid, options.smoothing)
                found = descend(objective, prediction, options)
            if found is None or _too_far(found, prediction, options):
                result.diverged += 1
            else:
                pose = found
        if self.use_walls and lines is not None:
            self._wall_direction(i, lines, pose, prediction, odom)
        if i > 0:
            assert self.est is not None
            self._last_step = pose.relative_to(self.est)
        self.est = pose
        self._last_odom = odom
        self.last_sample = self.grid.integrate(
            local, pose, local_resolution=self.res, keep=self.keep_samples
        )
        result.times.append(float(t))
        result.poses.append(pose)
        return pose


def localize(
    scans: Sequence[ScanRecord],
    odometry: Sequence[Pose] | None,
    *,
    interpreter: Interpreter,
    grid: OccupancyGrid,
    options: LocalizeOptions,
    start: Pose | None = None,
    dead_reckoning: OccupancyGrid | None = None,
    written: OccupancyGrid | None = None,
    progress: Callable[[int], None] | None = None,
) -> LocalizeResult:
    """Track the pose through a log's scans and build ``grid`` on the way ([Thr98] 2.3).

    Parameters
    ----------
    scans : sequence of ScanRecord
        The scans in time order, all of one sensor: the beam angles and maximum range are
        those of the first.
    odometry : sequence of Pose or None
        The odometry pose at each scan's time, frame ``odom`` (metres, radians); None to
        track without odometry (the prediction is a constant-velocity model, the last
        estimated motion repeated).
    interpreter : Interpreter
        Turns the scans' ranges into local maps.
    grid : OccupancyGrid
        The map to build, frame ``odom``; the scans are integrated at the corrected poses.
    options : LocalizeOptions
        Gains of J and the search budget.
    start : Pose, optional
        Where to place the first scan (default: its odometry pose, or the origin).
    dead_reckoning : OccupancyGrid, optional
        When given, integrates the same local maps at the raw odometry poses (the map one
        would have without localization).
    written : OccupancyGrid, optional
        When given, integrates the same local maps at the corrected poses as they are found
        (a map integrated otherwise than ``grid``, whose scans need no second
        interpretation).
    progress : callable, optional
        Called with the number of scans tracked so far.

    Returns
    -------
    LocalizeResult
        The corrected poses at the scans' times (frame ``odom``), and what happened.
    """
    # Strategy: odometry increments between consecutive scans move the last estimate; the
    # search then corrects it against the map built from the scans before; the scan is
    # integrated at the corrected pose. Local maps come from the interpreter in batches.
    t0 = time.perf_counter()
    res = interpreter.grid.resolution
    first = scans[0]
    tracker = Tracker(
        angles=first.angles,
        max_range=first.range_max,
        grid=grid,
        options=options,
        local_resolution=res,
        start=start,
    )
    chunk = 128
    starts = range(0, len(scans), chunk)

    def interpret(base: int) -> tuple[NDArray[np.float32], list[ScanFeatures]]:
        ranges = np.stack([s.ranges for s in scans[base : base + chunk]])
        maps = interpreter.local_maps(ranges)
        return maps, tracker.features(ranges, maps)

    # The written map shares the tracking map's layout and evidence settings where it can:
    # it folds each scan in from the tracker's own sample of it.
    share = written is not None and written.sample_settings == grid.sample_settings
    tracker.keep_samples = share

    def side_maps(
        maps: NDArray[np.float32],
        poses: list[Pose],
        odoms: list[Pose | None],
        samples: list[Sample | None],
    ) -> None:
        """Fold a block into the maps the tracker does not read, in order."""
        for local, pose, odom, sample in zip(maps, poses, odoms, samples, strict=True):
            if written is not None:
                written.integrate(local, pose, local_resolution=res, sample=sample)
            if dead_reckoning is not None and odom is not None:
                dead_reckoning.integrate(local, odom, local_resolution=res)

    # The local maps do not depend on the poses, nor do the scans' wall lines and matched
    # cells: the next blocks are interpreted in threads (thrunmap/threads.py), and their
    # features computed there, while this one is tracked, and the maps the tracker does not read
    # are built in one more thread, block after block in order. The search itself is
    # sequential (each scan is matched against the map of the scans before it), so the poses
    # and maps are those of one block after the other.
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="side-maps") as side:
        folding: Future[None] | None = None
        blocks = ahead(interpret, starts, name="interpret")
        for base, (maps, features) in zip(starts, blocks, strict=True):
            poses: list[Pose] = []
            odoms: list[Pose | None] = []
            samples: list[Sample | None] = []
            block = zip(scans[base : base + chunk], maps, features, strict=True)
            for k, (scan, local, feature) in enumerate(block):
                odom = odometry[base + k] if odometry is not None else None
                poses.append(tracker.step(scan.ranges, local, scan.t, odom, feature))
                odoms.append(odom)
                samples.append(tracker.last_sample)
            if written is not None or dead_reckoning is not None:
                if folding is not None:
                    folding.result()
                folding = side.submit(side_maps, maps, poses, odoms, samples)
            if progress is not None:
                progress(min(base + chunk, len(scans)))
        if folding is not None:
            folding.result()
    result = tracker.result
    result.seconds = time.perf_counter() - t0
    return result


def _descend_compiled(
    kernel: Any, objective: Objective, start: Pose, options: LocalizeOptions
) -> Pose | None:
    """Return :func:`descend`'s result by the compiled loop (the same steps, to rounding)."""
    o, p, m = options, objective.prediction, objective.match
    lines = np.ascontiguousarray(objective.lines, dtype=np.float64)
    use_walls = bool(o.walls and objective.theta_wall is not None and len(lines))
    if m is not None:
        spec = m.spec
        field = (m.values, m.row0, m.col0, spec.rows, spec.cols)
        frame = (spec.origin_x, spec.origin_y, spec.resolution)
    else:
        field, frame = (_NO_FIELD, 0, 0, 1, 1), (0.0, 0.0, 1.0)
    out = np.empty(3)
    status = kernel(
        *field, *frame,
        bool(o.map_matching and o.a3 and m is not None and len(objective.w)),
        objective.qx, objective.qy, np.asarray(objective.w_norm, dtype=np.float64),
        p.x, p.y, p.theta, o.a1, o.a2, o.a3, o.a4,
        use_walls, lines, objective.theta_wall if objective.theta_wall is not None else 0.0,
        0.0 if o.wall_scale is None else o.wall_scale,
        start.x, start.y, start.theta, o.step[0], o.step[1], o.iterations, out,
    )  # fmt: skip
    if status == _LEFT_WINDOW:
        raise LeftWindow
    if status == _NOT_FINITE:
        return None
    return Pose(float(out[0]), float(out[1]), float(wrap_angle(float(out[2]))))


_NO_FIELD = np.zeros((1, 1))
# What _descend_loop returns.
_NOT_FINITE, _FOUND, _LEFT_WINDOW = 0, 1, 2


def _descend_loop(
    values: NDArray[np.float64],
    row0: int,
    col0: int,
    grid_rows: int,
    grid_cols: int,
    origin_x: float,
    origin_y: float,
    resolution: float,
    use_corr: bool,
    qx: NDArray[np.float64],
    qy: NDArray[np.float64],
    w: NDArray[np.float64],
    px: float,
    py: float,
    pth: float,
    a1: float,
    a2: float,
    a3: float,
    a4: float,
    use_walls: bool,
    lines: NDArray[np.float64],
    theta_wall: float,
    wall_scale: float,
    x: float,
    y: float,
    th: float,
    step_xy: float,
    step_th: float,
    iterations: int,
    out: NDArray[np.float64],
) -> int:  # pragma: no cover - compiled
    """:func:`descend` with J of :meth:`Objective.__call__`, compiled (where numba imports).

    The same J, gradient and steps as the Python loop over :class:`Objective` (its
    reference, tested equal to rounding: the sums here run in order, numpy's pairwise). One
    evaluation is the correlation's map look-ups and the wall term's few lines, without the
    Python calls around them that were most of a scan's search. ``values`` is the field on
    the grid's cells from (``row0``, ``col0``) on. Writes the best (x, y, theta) into
    ``out`` and returns 1; 0 when J or its gradient is not finite; 2 when a sample needed a
    grid cell outside ``values``.
    """
    quarter = math.pi / 2
    window = math.radians(15.0)
    rows, cols = values.shape
    grad = np.empty(3)
    trial_grad = np.empty(3)
    left = np.zeros(1, dtype=np.bool_)

    def objective(x: float, y: float, th: float, g: NDArray[np.float64]) -> float:
        dth = (th - pth + math.pi) % (2 * math.pi) - math.pi
        j = a1 * ((x - px) ** 2 + (y - py) ** 2) + a2 * dth**2
        g[0] = 2 * a1 * (x - px)
        g[1] = 2 * a1 * (y - py)
        g[2] = 2 * a2 * dth
        if use_corr:
            c, s = math.cos(th), math.sin(th)
            corr = 0.0
            gx_sum = 0.0
            gy_sum = 0.0
            gth_sum = 0.0
            for k in range(qx.shape[0]):
                wx = x + c * qx[k] - s * qy[k]
                wy = y + s * qx[k] + c * qy[k]
                fx = (wx - origin_x) / resolution - 0.5
                fy = (wy - origin_y) / resolution - 0.5
                c0 = math.floor(fx)
                r0 = math.floor(fy)
                if c0 < 0 or r0 < 0 or c0 + 1 >= grid_cols or r0 + 1 >= grid_rows:
                    continue  # outside the grid the field and its derivatives are 0
                ax = fx - c0
                ay = fy - r0
                c0 -= col0
                r0 -= row0
                if c0 < 0 or r0 < 0 or c0 + 1 >= cols or r0 + 1 >= rows:
                    left[0] = True
                    continue
                g00 = values[r0, c0]
                g01 = values[r0, c0 + 1]
                g10 = values[r0 + 1, c0]
                g11 = values[r0 + 1, c0 + 1]
                val = g00 * (1 - ax) * (1 - ay) + g01 * ax * (1 - ay) + g10 * (1 - ax) * ay
                val += g11 * ax * ay
                dgx = ((g01 - g00) * (1 - ay) + (g11 - g10) * ay) / resolution
                dgy = ((g10 - g00) * (1 - ax) + (g11 - g01) * ax) / resolution
                corr += val * w[k]
                gx_sum += dgx * w[k]
                gy_sum += dgy * w[k]
                gth_sum += (dgx * (-s * qx[k] - c * qy[k]) + dgy * (c * qx[k] - s * qy[k])) * w[k]
            j -= a3 * corr
            g[0] = g[0] - a3 * gx_sum
            g[1] = g[1] - a3 * gy_sum
            g[2] = g[2] - a3 * gth_sum
        if use_walls:
            phi = 0.0
            dphi = 0.0
            for n in range(lines.shape[0]):
                delta = (th + lines[n] - theta_wall + quarter / 2) % quarter - quarter / 2
                if wall_scale > 0:  # the Gaussian reward (0: the paper's phi)
                    e = math.exp(-0.5 * (delta / wall_scale) ** 2)
                    phi += wall_scale**2 * e
                    dphi += -delta * e
                elif abs(delta) <= window:
                    gap = abs(delta) - window
                    phi += gap**2
                    dphi += 2.0 * gap * (1.0 if delta > 0 else -1.0 if delta < 0 else 0.0)
            j -= a4 * phi
            g[2] -= a4 * dphi
        return j

    def finite(j: float, g: NDArray[np.float64]) -> bool:
        return (
            math.isfinite(j)
            and math.isfinite(g[0])
            and math.isfinite(g[1])
            and (math.isfinite(g[2]))
        )

    j = objective(x, y, th, grad)
    if left[0]:
        return 2
    if not finite(j, grad):
        return 0
    sx, sy, st = step_xy, step_xy, step_th
    for _ in range(iterations):
        tx = x - sx * np.sign(grad[0])
        ty = y - sy * np.sign(grad[1])
        tt = th - st * np.sign(grad[2])
        jt = objective(tx, ty, tt, trial_grad)
        if left[0]:
            return 2
        if not finite(jt, trial_grad):
            return 0
        if jt < j:
            x, y, th, j = tx, ty, tt, jt
            grad[:] = trial_grad
            sx *= 1.3
            sy *= 1.3
            st *= 1.3
        else:
            sx *= 0.5
            sy *= 0.5
            st *= 0.5
            if max(sx, sy, st) < 1e-5:
                break
    out[0] = x
    out[1] = y
    out[2] = th
    return 1


_descend_kernel = loader(_descend_loop)


def _too_far(pose: Pose, prediction: Pose, options: LocalizeOptions) -> bool:
    moved = math.hypot(pose.x - prediction.x, pose.y - prediction.y)
    turned = abs(float(wrap_angle(pose.theta - prediction.theta)))
    return moved > options.max_correction[0] or turned > options.max_correction[1]
