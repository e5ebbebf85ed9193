"""Scan matching on point clouds: point-to-line ICP and a correlative search.

Two matchers of 2-D point clouds (a scan's end points, or the end points of several scans in
one frame), both used by the laser tracker and by the pose graph's loop closures:

- :func:`icp`: Gauss-Newton on point-to-line distances (each source point to the line through
  its nearest target point along the target's local normal), with a Huber weight, a shrinking
  correspondence gate and, optionally, a Gaussian prior on the pose. Along a direction the
  target does not constrain (a corridor's length), point-to-line residuals have no gradient,
  so the prior keeps the pose there instead of a bias pulling it: this is what removes the
  along-corridor creep of the grid correlation (docs/localization.md).
- :func:`correlative_search`: the exhaustive search of Olson (2009, "Real-time correlative
  scan matching") over a window of poses on a likelihood field of the target, coarse then
  fine, for matches whose initial guess is too poor for ICP to converge (loop closures).

Written here rather than taken from a library: the point-cloud libraries with ICP (Open3D and
its kin) are 3-D, large, and have neither the pose prior nor the information matrix a pose
graph needs; the algebra below is a few lines over scipy's cKDTree and ndimage.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..geometry import Pose, wrap_angle
from ..jit import loader

__all__ = [
    "DEGENERATE",
    "ICP_SIGMA",
    "CloudTarget",
    "Match",
    "PointMap",
    "correlative_search",
    "drop_degenerate",
    "icp",
    "scan_normals",
    "scan_points",
    "transform",
    "voxel_filter",
]

_F = NDArray[np.float64]


def scan_points(ranges: NDArray[np.float32], angles: NDArray[np.float64], max_range: float) -> _F:
    """Return a scan's end points in the robot frame: finite readings short of ``max_range``.

    Parameters
    ----------
    ranges : (B,) ndarray of float32
        One scan, metres (NaN, +inf and ``max_range`` say nothing about where a surface is).
    angles : (B,) ndarray of float64
        Beam directions relative to the heading, radians.
    max_range : float
        The sensor's maximum range, metres.

    Returns
    -------
    (N, 2) ndarray of float64
        The end points in beam order, metres.
    """
    r = np.asarray(ranges, dtype=np.float64)
    keep = np.isfinite(r) & (r < max_range - 1e-3) & (r > 0)
    a = np.asarray(angles, dtype=np.float64)[keep]
    return np.column_stack([r[keep] * np.cos(a), r[keep] * np.sin(a)])


def scan_normals(points: _F, *, window: int = 5, max_span: float = 1.0) -> _F:
    """Return the unit normals of a scan's end points from their neighbours in beam order.

    PCA over ``window`` consecutive end points centred on each (closed form, as for the
    map's normals); NaN where the neighbourhood is not line-like or spans more than
    ``max_span`` metres (a corner, a jump between surfaces, an edge of the scan).

    Parameters
    ----------
    points : (N, 2) ndarray of float64
        End points in beam order (:func:`scan_points`), metres.
    window : int
        Odd number of consecutive points per neighbourhood.
    max_span : float
        Largest distance between a neighbourhood's first and last point, metres.

    Returns
    -------
    (N, 2) ndarray of float64
        The normals, NaN where unknown.
    """
    n = len(points)
    out = np.full((n, 2), np.nan)
    if n < window:
        return out
    half = window // 2
    # The window's moments by differences of running sums (without _pca_normals' (n, window,
    # 2) copy): a scan's few hundred points cost microseconds.
    x = points[:, 0] - points[:, 0].mean()
    y = points[:, 1] - points[:, 1].mean()

    def window_sum(v: _F) -> _F:
        c = np.concatenate(([0.0], np.cumsum(v)))
        return c[window:] - c[:-window]

    sx, sy = window_sum(x) / window, window_sum(y) / window
    sxx = window_sum(x * x) / window - sx * sx
    syy = window_sum(y * y) / window - sy * sy
    sxy = window_sum(x * y) / window - sx * sy
    normals, ok = _scatter_normals(sxx, syy, sxy)
    span = np.hypot(
        points[window - 1 :, 0] - points[: n - window + 1, 0],
        points[window - 1 :, 1] - points[: n - window + 1, 1],
    )
    ok &= span <= max_span
    out[half : n - half][ok] = normals[ok]
    return out


def transform(points: _F, pose: Pose) -> _F:
    """Return ``points`` (in ``pose``'s frame) in the parent frame.

    Parameters
    ----------
    points : (N, 2) ndarray of float64
        Points, metres.
    pose : Pose
        The frame they are given in.

    Returns
    -------
    (N, 2) ndarray of float64
        The points in the parent frame, metres.
    """
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    x, y = points[:, 0], points[:, 1]
    return np.column_stack([pose.x + c * x - s * y, pose.y + s * x + c * y])


def voxel_filter(points: _F, size: float) -> _F:
    """Keep one point per square cell of ``size`` metres (the first in order), in order.

    Parameters
    ----------
    points : (N, 2) ndarray of float64
        Points, metres.
    size : float
        Cell size, metres.

    Returns
    -------
    (M, 2) ndarray of float64
        The kept points, M <= N, in their original order.
    """
    if len(points) == 0:
        return points
    keys = np.floor(points / size).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    return points[np.sort(first)]


def _normals(points: _F, tree: object, k: int = 6) -> tuple[_F, NDArray[np.bool_]]:
    """Return unit normals by PCA over each point's ``k`` nearest neighbours, and the usable."""
    n = len(points)
    if n < 3:
        return np.zeros((n, 2)), np.zeros(n, dtype=bool)
    kk = min(k, n)
    dist, idx = tree.query(points, k=kk)  # type: ignore[attr-defined]
    normals, ok = _pca_normals(points[idx])
    return normals, ok & (dist[:, -1] < 0.5)


def _pca_normals(nb: _F) -> tuple[_F, NDArray[np.bool_]]:
    """Return the normals of (n, k, 2) neighbourhoods, and which are line-like.

    The smallest eigenvector of each 2 x 2 scatter matrix, in closed form; line-like means
    the smallest eigenvalue is below a tenth of the largest.
    """
    centred = nb - nb.mean(axis=1, keepdims=True)
    sxx = (centred[..., 0] ** 2).mean(axis=1)
    syy = (centred[..., 1] ** 2).mean(axis=1)
    sxy = (centred[..., 0] * centred[..., 1]).mean(axis=1)
    return _scatter_normals(sxx, syy, sxy)


def _scatter_normals(sxx: _F, syy: _F, sxy: _F) -> tuple[_F, NDArray[np.bool_]]:
    """Return the normals of 2 x 2 scatter matrices (closed form), and which are line-like."""
    half_tr = 0.5 * (sxx + syy)
    disc = np.sqrt(np.maximum(0.25 * (sxx - syy) ** 2 + sxy**2, 0.0))
    small, large = half_tr - disc, half_tr + disc
    # The line's direction is the largest eigenvector; its normal is perpendicular.
    angle = 0.5 * np.arctan2(2 * sxy, sxx - syy)
    normals = np.column_stack([-np.sin(angle), np.cos(angle)])
    return normals, small <= 0.1 * np.maximum(large, 1e-12)


# sin(3 degrees): a surface seen at a steeper angle than this shows which side it faces.
# Chosen on the training offices (localize ATE over office:0-3, 5 minutes, laser: 0.011 m at
# 1 or 3 degrees, 0.021-0.030 m at 10, 0.08-0.84 m without the check).
_SIDED = math.sin(math.radians(3.0))
_SIDED2 = _SIDED**2
# icp's defaults: a point-to-line residual's sigma (metres), and the share of information
# below which a translation direction is left to the prior (see its ``degenerate``).
ICP_SIGMA = 0.03
DEGENERATE = 0.02
# cos(30 degrees): the largest angle between a point's normal and its match's.
_NORMAL_AGREE = math.cos(math.radians(30.0))


class CloudTarget:
    """A point cloud prepared for matching: a k-d tree, normals, and a likelihood field.

    Parameters
    ----------
    points : (N, 2) ndarray of float64
        The target's points, metres, in the frame the matches are expressed in.
    normals : (N, 2) ndarray of float64, optional
        Their unit normals, when known; by default estimated by PCA over each point's
        nearest neighbours, keeping the points on line-like surfaces.
    views : (N, 2) ndarray of float64, optional
        For each point, the direction from it towards the sensor that saw it. The normals are
        then turned to face that sensor, and a match pairs a point only with target points
        whose surface faces the sensor now (see :func:`icp`).

    Attributes
    ----------
    points : (N, 2) ndarray of float64
        The points with a usable normal (line-like neighbourhoods), metres.
    normals : (N, 2) ndarray of float64
        Their unit normals (facing the sensor that saw them, with ``views``).
    oriented : bool
        Whether the normals face their sensors (``views`` was given).
    """

    def __init__(self, points: _F, normals: _F | None = None, views: _F | None = None) -> None:
        from scipy.spatial import cKDTree

        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        self.all_points = pts
        if normals is not None:
            ok = np.ones(len(pts), dtype=bool)
        elif len(pts):
            normals, ok = _normals(pts, cKDTree(pts))
        else:
            normals, ok = np.zeros((0, 2)), np.zeros(0, dtype=bool)
        normals = np.asarray(normals)
        self.oriented = views is not None
        sided = np.zeros(len(pts), dtype=bool)
        if views is not None:
            facing = (normals * np.asarray(views).reshape(-1, 2)).sum(axis=1)
            normals = np.where((facing < 0)[:, None], -normals, normals)
            # Seen at a grazing angle, the side a point's surface faces is not known.
            sided = np.abs(facing) > _SIDED
        self.points, self.normals, self.sided = pts[ok], normals[ok], sided[ok]
        self.tree = cKDTree(self.points) if len(self.points) else None
        self._fields: dict[float, tuple[_F, float, float, float]] = {}

    def __len__(self) -> int:
        """Return the number of points with a usable normal."""
        return len(self.points)

    def field(self, resolution: float, sigma: float) -> tuple[_F, float, float, float]:
        """Return the likelihood field exp(-d^2 / 2 sigma^2) of all points, cached per resolution.

        Returns the field, its origin (x, y of the corner of cell (0, 0)) and the resolution.
        """
        from scipy import ndimage

        if resolution not in self._fields:
            pts = self.all_points
            pad = 3 * sigma + 2 * resolution
            lo = pts.min(axis=0) - pad
            hi = pts.max(axis=0) + pad
            shape = np.ceil((hi - lo) / resolution).astype(int) + 1
            occ = np.ones((int(shape[1]), int(shape[0])), dtype=bool)
            cells = np.floor((pts - lo) / resolution).astype(int)
            occ[cells[:, 1], cells[:, 0]] = False
            d = ndimage.distance_transform_edt(occ) * resolution
            f = np.exp(-0.5 * (d / sigma) ** 2)
            self._fields[resolution] = (f, float(lo[0]), float(lo[1]), resolution)
        return self._fields[resolution]


class PointMap:
    """End points of the scans tracked so far, world frame, one per square of ``voxel`` m.

    The first point seen in a square keeps it (later scans of the same wall add nothing), so
    the map grows with the area seen, not with the scans. The laser tracker's map.

    Parameters
    ----------
    voxel : float
        Side of the squares, metres.
    """

    def __init__(self, voxel: float) -> None:
        self.voxel = voxel
        self._seen: set[int] = set()
        self._chunks: list[_F] = []
        self._view_chunks: list[_F] = []
        self._all: _F | None = None
        self._views: _F | None = None

    def add(self, points: _F, origin: tuple[float, float]) -> None:
        """Add world-frame points (N, 2), metres, seen from ``origin``, to new squares."""
        if len(points) == 0:
            return
        keys = np.floor(points / self.voxel).astype(np.int64)
        codes = (keys[:, 0] << 32) ^ (keys[:, 1] & 0xFFFFFFFF)
        # A set answers "seen before?" in O(1) per point; a sorted array of codes would need
        # a merge of the whole map per scan.
        fresh = np.zeros(len(points), dtype=bool)
        seen = self._seen
        for k, code in enumerate(codes.tolist()):
            if code not in seen:
                seen.add(code)
                fresh[k] = True
        if fresh.any():
            kept = points[fresh]
            toward = np.asarray(origin, dtype=np.float64) - kept
            toward /= np.maximum(np.hypot(toward[:, 0], toward[:, 1]), 1e-9)[:, None]
            self._chunks.append(kept)
            self._view_chunks.append(toward)
            self._all = self._views = None

    def near(self, pose: Pose, radius: float) -> CloudTarget:
        """Return the points within ``radius`` of ``pose`` as a target, normals from the map.

        (Normals by PCA over the map's points, not from the single scan that first saw a
        square: measured on the loop, single-scan normals lost the wall ends and left 0.14 m
        of position error where the map's give 0.04 m.)
        """
        if self._all is None or self._views is None:  # both None after add()
            self._all = np.concatenate(self._chunks) if self._chunks else np.zeros((0, 2))
            self._views = (
                np.concatenate(self._view_chunks) if self._view_chunks else np.zeros((0, 2))
            )
        pts = self._all
        close = (pts[:, 0] - pose.x) ** 2 + (pts[:, 1] - pose.y) ** 2 <= radius**2
        return CloudTarget(pts[close], views=self._views[close])


@dataclass(frozen=True)
class Match:
    """The result of a match: the pose, how well it fits, and how well it is determined.

    Attributes
    ----------
    pose : Pose
        The source frame in the target frame, metres and radians.
    inliers : float
        Fraction of the source points within the final gate of a target line.
    rms : float
        Root mean square point-to-line distance of the inliers, metres.
    information : (3, 3) ndarray of float64
        J^T J of the point-to-line residuals at the pose, per square metre of residual (x, y
        in metres, theta in radians): the pose's information up to the residual variance.
    iterations : int
        Gauss-Newton iterations run.
    """

    pose: Pose
    inliers: float
    rms: float
    information: _F
    iterations: int

    def min_translation_information(self) -> float:
        """Return the smallest eigenvalue of the translational block of ``information``.

        Small where the target leaves a direction unconstrained (a corridor's length), which
        makes the match useless as a loop closure along that direction.

        Returns
        -------
        float
            The eigenvalue, per square metre.
        """
        return float(np.linalg.eigvalsh(self.information[:2, :2])[0])


def icp(
    target: CloudTarget,
    source: _F,
    initial: Pose,
    *,
    prior: Pose | None = None,
    prior_information: _F | None = None,
    sigma: float = ICP_SIGMA,
    gate: tuple[float, float] = (0.5, 0.1),
    iterations: int = 15,
    degenerate: float = DEGENERATE,
    source_normals: _F | None = None,
) -> Match:
    """Point-to-line ICP of ``source`` (in its own frame) onto ``target`` from ``initial``.

    Minimises sum rho(n_q . (R p + t - q)) / sigma^2 + (pose - prior)^T Lambda (pose - prior),
    rho the Huber loss at 2 sigma, over the correspondences of each iteration (each source
    point with its nearest target point within the gate, which shrinks linearly from
    ``gate[0]`` to ``gate[1]`` metres over the first six iterations; the search stops after
    half the iterations once a step moves less than 0.01 mm and 0.01 mrad).

    Parameters
    ----------
    target : CloudTarget
        The points to match onto, with normals.
    source : (N, 2) ndarray of float64
        The points to move, metres, in the source frame.
    initial : Pose
        The initial guess of the source frame in the target frame.
    prior : Pose, optional
        A Gaussian prior on the pose (the odometry prediction), with ``prior_information``.
    prior_information : (3, 3) ndarray of float64, optional
        Its information matrix (1/m^2 for x and y, 1/rad^2 for theta).
    sigma : float
        Standard deviation of a point-to-line residual, metres.
    gate : (float, float)
        Initial and final correspondence gate, metres.
    iterations : int
        Most Gauss-Newton iterations.
    degenerate : float
        A translation direction whose information is below this fraction of the strongest
        one's is left to the prior (or to ``initial`` without one): the scan does not
        determine it, and letting noise in the correspondences move the pose there is what
        makes trackers creep along corridors (Zhang et al. 2016, "On degeneracy of
        optimization-based state estimation problems"). 0 keeps every direction.
    source_normals : (N, 2) ndarray of float64, optional
        The source points' normals in the source frame (:func:`scan_normals`, NaN where
        unknown): a point is matched only to a target point whose normal lies within 30
        degrees of its own.

    Returns
    -------
    Match
        The pose found and its fit.
    """
    x = np.array([initial.x, initial.y, initial.theta], dtype=np.float64)
    if target.tree is None or len(source) == 0:
        return Match(initial, 0.0, math.inf, np.zeros((3, 3)), 0)
    done = 0
    for it in range(iterations):
        done = it + 1
        g = gate[0] + (gate[1] - gate[0]) * min(1.0, it / 6)
        inl, res, jac = _linearise(target, source, x, g, source_normals)
        if inl.sum() < 3:
            break
        # Huber weights at 2 sigma.
        a = np.abs(res)
        w = np.where(a <= 2 * sigma, 1.0, 2 * sigma / np.maximum(a, 1e-12))
        hess = (jac * w[:, None]).T @ jac / sigma**2
        grad = (jac * w[:, None]).T @ res / sigma**2
        hess, grad = drop_degenerate(hess, grad, degenerate)
        if prior is not None and prior_information is not None:
            d = x - np.array([prior.x, prior.y, prior.theta])
            d[2] = float(wrap_angle(d[2]))
            hess = hess + prior_information
            grad = grad + prior_information @ d
        try:
            step = -np.linalg.solve(hess + 1e-9 * np.eye(3), grad)
        except np.linalg.LinAlgError:
            break
        x = x + step
        if abs(step[0]) + abs(step[1]) < 1e-5 and abs(step[2]) < 1e-5 and it >= iterations // 2:
            break
    # The fit at the final pose, with the final gate.
    inl, res, jac = _linearise(target, source, x, gate[1], source_normals)
    rms = float(np.sqrt(np.mean(res**2))) if inl.any() else math.inf
    pose = Pose(float(x[0]), float(x[1]), float(wrap_angle(x[2])))
    return Match(pose, float(inl.mean()), rms, jac.T @ jac, done)


def _linearise(
    target: CloudTarget, source: _F, x: _F, gate: float, source_normals: _F | None = None
) -> tuple[NDArray[np.bool_], _F, _F]:
    """Correspondences within ``gate`` at pose ``x``, their point-to-line residuals, Jacobian.

    Returns the inlier mask over the source points, the residuals n . (R p + t - q) of the
    inliers (metres) and their (n_inliers, 3) Jacobian by x, y and theta.
    """
    assert target.tree is not None
    px, py = source[:, 0], source[:, 1]
    c, s = math.cos(x[2]), math.sin(x[2])
    world = source @ np.array([[c, s], [-s, c]])
    world += (x[0], x[1])
    wx, wy = world[:, 0], world[:, 1]
    dist, idx = target.tree.query(world, distance_upper_bound=gate)
    kernel = _match_kernel()
    if kernel is not None:
        no_normals = source_normals is None
        inl = np.zeros(len(source), dtype=np.bool_)
        res = np.empty(len(source))
        jac = np.empty((len(source), 3))
        count = kernel(
            source, world, dist, idx, target.points, target.normals, target.sided,
            target.oriented, source if no_normals else source_normals, not no_normals,
            x[0], x[1], c, s, gate, _SIDED2, _NORMAL_AGREE, inl, res, jac,
        )  # fmt: skip
        return inl, res[:count], jac[:count]
    found = np.flatnonzero(dist <= gate)
    j = idx[found]
    n = target.normals[j]
    keep = np.ones(len(found), dtype=bool)
    if target.oriented:
        # A surface seen from its other side (the far face of a thin wall, seen from the
        # next room) is no match for a point the sensor sees now: without this, the near
        # face of a wall seen for the first time is pulled onto its far face, a wall's
        # thickness away, and the heading with it. Only clear cases count, either way: a
        # surface seen or seen now at a grazing angle may face either side.
        tx, ty = x[0] - wx[found], x[1] - wy[found]
        facing = n[:, 0] * tx + n[:, 1] * ty
        # facing / |t| < -sin(3 deg), without the square root.
        keep &= ~(
            target.sided[j] & (facing < 0) & (facing * facing > _SIDED2 * (tx * tx + ty * ty))
        )
    if source_normals is not None:
        # A point and its match must lie on surfaces of about the same direction: a wall's
        # end matched to the wall round the corner, or to a normal that PCA tilted there,
        # pulls along the first wall, the direction a corridor leaves weakest.
        snx, sny = source_normals[found, 0], source_normals[found, 1]
        agree = np.abs((c * snx - s * sny) * n[:, 0] + (s * snx + c * sny) * n[:, 1])
        keep &= ~(agree < _NORMAL_AGREE)  # NaN (no source normal) keeps the match
    if not keep.all():
        found, j, n = found[keep], j[keep], n[keep]
    inl = np.zeros(len(source), dtype=bool)
    inl[found] = True
    q = target.points[j]
    res = n[:, 0] * (wx[found] - q[:, 0]) + n[:, 1] * (wy[found] - q[:, 1])
    fx, fy = px[found], py[found]
    jac = np.empty((len(found), 3))
    jac[:, 0] = n[:, 0]
    jac[:, 1] = n[:, 1]
    jac[:, 2] = n[:, 0] * (-s * fx - c * fy) + n[:, 1] * (c * fx - s * fy)
    return inl, res, jac


def _match_loop(
    source: Any, world: Any, dist: Any, idx: Any, points: Any, normals: Any, sided: Any,
    oriented: bool, source_normals: Any, use_normals: bool, x0: float, y0: float, c: float,
    s: float, gate: float, sided2: float, agree_min: float, inl: Any, res: Any, jac: Any,
) -> int:  # fmt: skip
    """Do :func:`_linearise`'s work after the k-d tree query, compiled.

    The same checks, residuals and Jacobian rows, in source order (numpy spends most of its
    time there on small arrays' overheads: a scan has a few hundred points). Returns the
    number of rows written.
    """
    k = 0
    for i in range(len(source)):
        if not dist[i] <= gate:
            continue
        j = idx[i]
        nx, ny = normals[j, 0], normals[j, 1]
        wx, wy = world[i, 0], world[i, 1]
        if oriented and sided[j]:
            tx, ty = x0 - wx, y0 - wy
            facing = nx * tx + ny * ty
            if facing < 0 and facing * facing > sided2 * (tx * tx + ty * ty):
                continue
        if use_normals:
            snx, sny = source_normals[i, 0], source_normals[i, 1]
            agree = abs((c * snx - s * sny) * nx + (s * snx + c * sny) * ny)
            if agree < agree_min:  # False for NaN: no source normal keeps the match
                continue
        inl[i] = True
        res[k] = nx * (wx - points[j, 0]) + ny * (wy - points[j, 1])
        px, py = source[i, 0], source[i, 1]
        jac[k, 0] = nx
        jac[k, 1] = ny
        jac[k, 2] = nx * (-s * px - c * py) + ny * (c * px - s * py)
        k += 1
    return k


_match_kernel = loader(_match_loop)


def drop_degenerate(hess: _F, grad: _F, ratio: float) -> tuple[_F, _F]:
    """Remove from the normal equations a translation direction the scan does not determine.

    The direction of the translation block's smallest eigenvalue, where that is below ``ratio``
    of the largest: (H, g) projected onto its complement (see :func:`icp`).
    """
    if ratio <= 0:
        return hess, grad
    a, b, c = hess[0, 0], hess[0, 1], hess[1, 1]
    half_tr = 0.5 * (a + c)
    disc = math.sqrt(max(0.25 * (a - c) ** 2 + b * b, 0.0))
    small, large = half_tr - disc, half_tr + disc
    if large <= 0 or small >= ratio * large:
        return hess, grad
    # The eigenvector of the smallest eigenvalue: perpendicular to the largest one's.
    angle = 0.5 * math.atan2(2 * b, a - c)
    u = np.array([-math.sin(angle), math.cos(angle), 0.0])
    proj = np.eye(3) - np.outer(u, u)
    return proj @ hess @ proj, proj @ grad


def _score_window(field: _F, cols: NDArray[np.int64], rows: NDArray[np.int64], half: int) -> _F:
    """Sum of ``field`` under the points shifted by every offset within +-half cells."""
    off = np.arange(-half, half + 1)
    rr = rows[:, None] + off[None, :]  # (N, W)
    cc = cols[:, None] + off[None, :]
    h, w = field.shape
    vr = (rr >= 0) & (rr < h)
    vc = (cc >= 0) & (cc < w)
    rr, cc = np.clip(rr, 0, h - 1), np.clip(cc, 0, w - 1)
    vals = field[rr[:, :, None], cc[:, None, :]] * (vr[:, :, None] & vc[:, None, :])
    return np.asarray(vals.sum(axis=0))  # (W rows, W cols)


def correlative_search(
    target: CloudTarget,
    source: _F,
    initial: Pose,
    *,
    window: float,
    angle_window: float,
    resolution: float = 0.05,
    sigma: float = 0.05,
    angle_step: float = math.radians(1.0),
    max_points: int = 200,
) -> tuple[Pose, float, float]:
    """Find the best pose on a grid of poses around ``initial`` by the likelihood field (Olson).

    Every heading within +-``angle_window`` in steps of ``angle_step`` and every offset within
    +-``window`` metres in steps of ``resolution``; the score of a pose is the mean of the
    target's likelihood field exp(-d^2 / 2 sigma^2) under the moved source points.

    Parameters
    ----------
    target : CloudTarget
        The points to match onto.
    source : (N, 2) ndarray of float64
        The points to move, metres, in the source frame.
    initial : Pose
        The centre of the search: the source frame in the target frame.
    window : float
        Half-width of the translation window, metres.
    angle_window : float
        Half-width of the heading window, radians.
    resolution : float
        Translation step and cell size of the field, metres.
    sigma : float
        Width of the likelihood field, metres.
    angle_step : float
        Heading step, radians.
    max_points : int
        Larger sources are scored on an even subsample of this many points.

    Returns
    -------
    pose : Pose
        The best pose on the grid.
    score : float
        Its score, in [0, 1].
    runner_up : float
        The best score of poses more than ``4 sigma + 2 resolution`` metres from it (or more
        than 4 angle steps off in heading): close to ``score`` when the match is ambiguous.
    """
    field, ox, oy, res = target.field(resolution, sigma)
    if len(source) > max_points:
        # An even subsample in beam order: the score is a mean, so it keeps its scale.
        source = source[np.linspace(0, len(source) - 1, max_points).astype(np.int64)]
    half = math.ceil(window / res)
    n_th = math.ceil(angle_window / angle_step)
    thetas = initial.theta + angle_step * np.arange(-n_th, n_th + 1)
    scores = np.empty((len(thetas), 2 * half + 1, 2 * half + 1))
    px, py = source[:, 0], source[:, 1]
    for k, th in enumerate(thetas):
        c, s = math.cos(th), math.sin(th)
        wx = initial.x + c * px - s * py
        wy = initial.y + s * px + c * py
        cols = np.floor((wx - ox) / res).astype(np.int64)
        rows = np.floor((wy - oy) / res).astype(np.int64)
        scores[k] = _score_window(field, cols, rows, half)
    scores /= max(len(source), 1)
    kb, rb, cb = (int(v) for v in np.unravel_index(int(np.argmax(scores)), scores.shape))
    best = float(scores[kb, rb, cb])
    pose = Pose(
        initial.x + (cb - half) * res,
        initial.y + (rb - half) * res,
        float(wrap_angle(thetas[kb])),
    )
    # The best pose far from the winner: a second basin of nearly the same height means the
    # place is ambiguous (a corridor, a row of equal rooms).
    sep = math.ceil((4 * sigma + 2 * res) / res)
    kk, rr, cc = np.meshgrid(
        np.arange(len(thetas)), np.arange(2 * half + 1), np.arange(2 * half + 1), indexing="ij"
    )
    far = (np.abs(rr - rb) > sep) | (np.abs(cc - cb) > sep) | (np.abs(kk - kb) > 4)
    runner_up = float(scores[far].max()) if far.any() else 0.0
    return pose, best, runner_up
