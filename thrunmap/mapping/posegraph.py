"""Backward re-estimation: a pose graph over the tracked poses, with loop closures.

[Thr98] section 6 names it as the next step: "re-estimating robot positions backwards in
time". The forward tracker (:mod:`thrunmap.mapping.localization`) places each scan against the
map of the scans before it, so its error only grows with the distance driven. Here the tracked
poses become the nodes of a pose graph (one keyframe every ``keyframe_distance`` metres or
``keyframe_angle`` radians), with

- a sequential edge between consecutive keyframes: the tracker's relative pose, whose
  uncertainty grows with the motion between them;
- a loop-closure edge wherever a keyframe's local cloud (the end points of the scans within
  ``cloud_travel`` metres of driving around it) matches the cloud of a keyframe visited much
  earlier: candidates lie within the pose uncertainty (a radius growing with the distance
  driven between them), the match is a correlative search on a likelihood field, coarse,
  refined by point-to-line ICP (:mod:`thrunmap.mapping.scanmatch`), and accepted only when it
  fits (inliers, residual), is unambiguous (no second basin of similar height) and is
  well-determined in both directions (not a corridor's length).

With sonar (``matcher="submaps"``) the closures are matched between occupancy submaps instead
of end-point clouds (:mod:`.submaps`): the local maps of the scans around each keyframe, free
space and walls, matched by correlation, with gates on the score, the runner-up and the
conditioning of the score's curvature.

The graph is optimised by Levenberg-Marquardt in GTSAM, the closures under a Cauchy kernel, as
closures are found (so that later candidates are searched around corrected poses), and once
more at the end, when closures whose error stays beyond the chi-square gate are dropped and the
graph optimised again. Every scan then takes its keyframe's corrected pose composed with its
tracked offset from it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..geometry import Pose, wrap_angle
from .scanmatch import CloudTarget, correlative_search, icp, transform, voxel_filter
from .submaps import Submap, build_submap, match_submaps

__all__ = ["Closure", "SmoothOptions", "SmoothResult", "smooth"]

# The 99.9 % quantile of chi-square with 3 degrees of freedom: a closure whose whitened error
# stays above it after optimisation disagrees with the rest of the graph.
CHI2_3DOF_999 = 16.27

#: The closure matchers of :attr:`SmoothOptions.matcher`.
MATCHERS = ("points", "submaps")


@dataclass(frozen=True)
class SmoothOptions:
    """How the pose graph is built and optimised (see the module docstring).

    :meth:`for_sensor` gives the defaults per sensor: the sonar's closures are gated far more
    strictly, since a false closure is worse than none.

    Attributes
    ----------
    keyframe_distance : float
        A new keyframe after this much driving, metres.
    keyframe_angle : float
        ... or this much turning, radians.
    cloud_travel : float
        A keyframe's cloud holds the scans within this much driving of it, metres.
    cloud_range : float
        Readings at or beyond this range stay out of the clouds, metres.
    voxel : float
        The clouds keep one point per square of this size, metres.
    min_loop_travel : float
        Two keyframes may close a loop only with this much driving between them, metres.
    match_distance : float
        Keyframes this far apart (plus the search radius) are matched: their clouds overlap.
    search_radius : float
        Half-width of the closure search around the estimated relative pose, metres, ...
    search_growth : float
        ... plus this fraction of the distance driven between the two keyframes ...
    max_search_radius : float
        ... up to this, metres.
    angle_window : float
        Half-width of the heading search, radians, plus ``angle_growth`` per metre driven.
    angle_growth : float
        Radians per metre driven between the two keyframes.
    max_angle_window : float
        The largest heading window, radians.
    candidates : int
        Most closure candidates matched per keyframe.
    closure_every : float
        Closures are searched from one keyframe per this much driving, metres.
    field_resolution : float
        Cell size of the correlative search's likelihood field, metres.
    min_inliers : float
        Least fraction of the keyframe's cloud within the final ICP gate of the older cloud.
    max_rms : float
        Largest RMS point-to-line distance of those inliers, metres.
    min_points : int
        Least number of points in each cloud.
    max_ambiguity : float
        Largest ratio of the runner-up's score to the best score of the correlative search
        (with submaps: of the submap match, :class:`.submaps.GridMatch`).
    min_conditioning : float
        Least ratio of the smallest to the largest eigenvalue of the match's translational
        information (with submaps: of the score's curvature), since a corridor leaves one
        direction undetermined.
    closure_sigma : tuple of (float, float)
        Standard deviations of a closure, (metres, radians).
    sequential_sigma : tuple of (float, float, float, float)
        Of a sequential edge (s0, s1, r0, r1): s0 + s1 d metres and r0 (1 + d) + r1 |dtheta|
        radians, for d metres driven and dtheta turned between the two keyframes.
    robust : float
        Width of the Cauchy kernel on closures, in standard deviations.
    chi2 : float
        The final gate on closures' whitened squared error.
    max_iterations : int
        Levenberg-Marquardt iterations per optimisation.
    matcher : {"points", "submaps"}
        How closures are matched: end-point clouds (correlative search and ICP), or occupancy
        submaps (:mod:`.submaps`; needs the scans' local maps).
    submap_travel : float
        A submap holds the scans within this much driving of its keyframe, metres.
    submap_half : float
        Half the side of a submap, metres.
    submap_resolution : float
        Cell size of the submaps, metres.
    min_score : float
        Least correlation score of a submap match (of at most 0.25).
    min_overlap : float
        Least fraction of the source submap's informative cells on explored target cells.
    heading_sigma : float or None
        Standard deviation of a prior on every keyframe's heading at its tracked value,
        radians; None leaves it out. The sonar tracker's wall term holds each heading to the
        building's wall direction, an absolute measurement that the sequential edges, which
        keep only relative motion, would lose: without it the closures turned whole maps
        (campus, 40 minutes: by 3.1 degrees, ATE 0.75 m forward, 1.45 m smoothed).
    """

    keyframe_distance: float = 0.3
    keyframe_angle: float = math.radians(15.0)
    cloud_travel: float = 1.0
    cloud_range: float = math.inf
    voxel: float = 0.05
    min_loop_travel: float = 8.0
    match_distance: float = 4.0
    search_radius: float = 0.5
    search_growth: float = 0.05
    max_search_radius: float = 3.0
    angle_window: float = math.radians(5.0)
    angle_growth: float = math.radians(0.1)
    max_angle_window: float = math.radians(20.0)
    candidates: int = 2
    closure_every: float = 0.5
    field_resolution: float = 0.05
    min_inliers: float = 0.6
    max_rms: float = 0.05
    min_points: int = 60
    max_ambiguity: float = 0.9
    min_conditioning: float = 0.05
    closure_sigma: tuple[float, float] = (0.05, 0.01)
    sequential_sigma: tuple[float, float, float, float] = (0.01, 0.02, 0.005, 0.03)
    robust: float = 1.0
    chi2: float = CHI2_3DOF_999
    max_iterations: int = 100
    matcher: str = "points"
    submap_travel: float = 3.0
    submap_half: float = 6.0
    submap_resolution: float = 0.1
    min_score: float = 0.05
    min_overlap: float = 0.5
    heading_sigma: float | None = None

    @classmethod
    def for_sensor(cls, sensor: str) -> SmoothOptions:
        """Return the defaults for ``"laser"`` or a sonar (``"network"``, ``"classic"``).

        Parameters
        ----------
        sensor : str
            ``"laser"`` for the laser's; anything else gives the sonar's.

        Returns
        -------
        SmoothOptions
            The options.
        """
        if sensor == "laser":
            return cls()
        # Sonar: clouds from short readings over several metres of driving (a sonar scan alone
        # holds 16-24 wide readings), coarser fields, and stricter acceptance.
        return cls(
            keyframe_distance=0.5,
            cloud_travel=3.0,
            cloud_range=3.0,
            voxel=0.1,
            min_loop_travel=15.0,
            match_distance=1.0,
            search_radius=0.5,
            search_growth=0.05,
            max_search_radius=2.0,
            angle_window=math.radians(5.0),
            closure_every=1.0,
            field_resolution=0.1,
            min_inliers=0.6,
            max_rms=0.1,
            min_points=80,
            closure_sigma=(0.15, 0.03),
            sequential_sigma=(0.02, 0.04, 0.01, 0.05),
            # Closures between occupancy submaps; the gates were chosen on the training offices.
            matcher="submaps",
            min_score=0.25,
            max_ambiguity=0.95,
            min_conditioning=0.2,
            # About twice the tracker's heading jitter between keyframes (1.2 degrees).
            heading_sigma=math.radians(2.0),
        )


@dataclass(frozen=True)
class Closure:
    """One loop-closure candidate that was matched.

    Attributes
    ----------
    i, j : int
        The keyframes (indices into ``SmoothResult.keyframes``): i the later, j the older.
    relative : Pose
        The matched pose of keyframe i in keyframe j's frame.
    inliers : float
        Fraction of i's cloud on j's.
    accepted : bool
        Whether the closure is in the final graph.
    reason : str
        Why it was rejected ("" when accepted): "fit", "ambiguous", "degenerate" (the match
        tests) or "chi2" (dropped after optimisation).
    """

    i: int
    j: int
    relative: Pose
    inliers: float
    accepted: bool
    reason: str = ""


@dataclass
class SmoothResult:
    """The re-estimated poses and what the pose graph did.

    Attributes
    ----------
    poses : list of Pose
        The re-estimated pose of every scan, in the tracker's frame.
    keyframes : list of int
        The scans that are nodes of the graph.
    closures : list of Closure
        Every matched candidate, accepted or not.
    candidates : int
        Closure candidates considered (within the search radius).
    iterations : int
        Levenberg-Marquardt iterations of the final optimisation.
    optimisations : int
        Optimisations run in all.
    error_before, error_after : float
        The graph's error (GTSAM's 0.5 sum of squared whitened residuals) at the tracked poses
        and at the result.
    heading_priors : bool
        Whether every keyframe's heading had a prior at its tracked value.
    seconds : float
        Wall-clock time, seconds.
    """

    poses: list[Pose] = field(default_factory=list)
    keyframes: list[int] = field(default_factory=list)
    closures: list[Closure] = field(default_factory=list)
    candidates: int = 0
    iterations: int = 0
    optimisations: int = 0
    error_before: float = 0.0
    error_after: float = 0.0
    seconds: float = 0.0
    heading_priors: bool = False

    def summary(self) -> dict[str, Any]:
        """Return the counts as JSON values (no timings: they go to the caller).

        Returns
        -------
        dict of str to Any
            keyframes, candidates, closures found / accepted / rejected by reason, iterations,
            optimisations, graph error before and after, whether headings had priors.
        """
        rejected: dict[str, int] = {}
        for c in self.closures:
            if not c.accepted:
                rejected[c.reason] = rejected.get(c.reason, 0) + 1
        return {
            "keyframes": len(self.keyframes),
            "candidates": self.candidates,
            "closures_matched": len(self.closures),
            "closures_accepted": sum(c.accepted for c in self.closures),
            "closures_rejected": dict(sorted(rejected.items())),
            "iterations": self.iterations,
            "optimisations": self.optimisations,
            "graph_error_before": self.error_before,
            "graph_error_after": self.error_after,
            "heading_priors": self.heading_priors,
        }


def _gtsam() -> Any:
    from ..errors import ThrunmapError

    try:
        import gtsam
    except ImportError as exc:  # pragma: no cover - gtsam is a dependency
        raise ThrunmapError(
            "Smoothing needs GTSAM, which is not installed; run 'pip install gtsam'."
        ) from exc
    return gtsam


def _keyframes(poses: Sequence[Pose], options: SmoothOptions) -> list[int]:
    """Return the scans that start a keyframe: the first, then after enough driving or turning."""
    keys = [0]
    last = poses[0]
    for s in range(1, len(poses)):
        p = poses[s]
        moved = math.hypot(p.x - last.x, p.y - last.y)
        turned = abs(float(wrap_angle(p.theta - last.theta)))
        if moved >= options.keyframe_distance or turned >= options.keyframe_angle:
            keys.append(s)
            last = p
    return keys


def _travel(poses: Sequence[Pose]) -> NDArray[np.float64]:
    """Distance driven up to each pose, metres."""
    xy = np.array([[p.x, p.y] for p in poses])
    steps = np.hypot(*np.diff(xy, axis=0).T) if len(xy) > 1 else np.zeros(0)
    return np.concatenate([[0.0], np.cumsum(steps)])


def _clouds(
    points: Sequence[NDArray[np.float64]],
    poses: Sequence[Pose],
    keys: list[int],
    travel: NDArray[np.float64],
    options: SmoothOptions,
) -> list[NDArray[np.float64]]:
    """Each keyframe's cloud: the scans within ``cloud_travel`` of it, in its frame."""
    out = []
    for k in keys:
        lo = int(np.searchsorted(travel, travel[k] - options.cloud_travel, side="left"))
        hi = int(np.searchsorted(travel, travel[k] + options.cloud_travel, side="right"))
        base = poses[k].inverse()
        parts = [transform(points[s], base.compose(poses[s])) for s in range(lo, hi)]
        cloud = np.concatenate(parts) if parts else np.zeros((0, 2))
        out.append(voxel_filter(cloud, options.voxel))
    return out


def _windows(
    driven: NDArray[np.float64], options: SmoothOptions
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return the closure search's half-widths (metres, radians) after ``driven`` metres."""
    radius = np.minimum(
        options.search_radius + options.search_growth * driven, options.max_search_radius
    )
    angle = np.minimum(
        options.angle_window + options.angle_growth * driven, options.max_angle_window
    )
    return radius, angle


def _sequential_noise(gtsam: Any, rel: Pose, options: SmoothOptions) -> Any:
    sxy0, sxy1, sth0, sth1 = options.sequential_sigma
    d = math.hypot(rel.x, rel.y)
    sxy = sxy0 + sxy1 * d
    sth = sth0 + sth1 * abs(rel.theta) + sth0 * d
    return gtsam.noiseModel.Diagonal.Sigmas(np.array([sxy, sxy, sth]))


class _Graph:
    """The factor graph and the current estimate, in GTSAM terms."""

    def __init__(self, gtsam: Any, poses: Sequence[Pose], options: SmoothOptions) -> None:
        self.gtsam, self.options = gtsam, options
        self.graph = gtsam.NonlinearFactorGraph()
        self.values = gtsam.Values()
        prior = gtsam.noiseModel.Diagonal.Sigmas(np.array([1e-3, 1e-3, 1e-4]))
        self.graph.add(gtsam.PriorFactorPose2(0, _g(gtsam, poses[0]), prior))
        for k, p in enumerate(poses):
            self.values.insert(k, _g(gtsam, p))
        if options.heading_sigma is not None:
            # A heading-only prior: the position's sigma is so wide that it carries nothing.
            heading = gtsam.noiseModel.Diagonal.Sigmas(np.array([1e3, 1e3, options.heading_sigma]))
            for k in range(1, len(poses)):
                self.graph.add(gtsam.PriorFactorPose2(k, _g(gtsam, poses[k]), heading))
        for k in range(1, len(poses)):
            rel = poses[k].relative_to(poses[k - 1])
            self.graph.add(
                gtsam.BetweenFactorPose2(
                    k - 1, k, _g(gtsam, rel), _sequential_noise(gtsam, rel, options)
                )
            )
        sx, sth = options.closure_sigma
        self.closure_noise = gtsam.noiseModel.Diagonal.Sigmas(np.array([sx, sx, sth]))
        self.robust_noise = gtsam.noiseModel.Robust.Create(
            gtsam.noiseModel.mEstimator.Cauchy.Create(options.robust), self.closure_noise
        )
        self.closure_factors: dict[int, int] = {}  # closure index -> factor index
        self.optimisations = 0
        self.iterations = 0

    def add_closure(self, index: int, closure: Closure) -> None:
        gtsam = self.gtsam
        self.closure_factors[index] = self.graph.size()
        self.graph.add(
            gtsam.BetweenFactorPose2(
                closure.j, closure.i, _g(gtsam, closure.relative), self.robust_noise
            )
        )

    def optimise(self) -> None:
        gtsam = self.gtsam
        params = gtsam.LevenbergMarquardtParams()
        params.setMaxIterations(self.options.max_iterations)
        optimizer = gtsam.LevenbergMarquardtOptimizer(self.graph, self.values, params)
        self.values = optimizer.optimize()
        self.iterations = int(optimizer.iterations())
        self.optimisations += 1

    def pose(self, k: int) -> Pose:
        p = self.values.atPose2(k)
        return Pose(float(p.x()), float(p.y()), float(p.theta()))

    def closure_chi2(self, closure: Closure) -> float:
        """Return the closure's squared whitened error here, without the kernel."""
        gtsam = self.gtsam
        factor = gtsam.BetweenFactorPose2(
            closure.j, closure.i, _g(gtsam, closure.relative), self.closure_noise
        )
        return 2.0 * float(factor.error(self.values))

    def drop(self, index: int) -> None:
        self.graph.remove(self.closure_factors.pop(index))


def _g(gtsam: Any, p: Pose) -> Any:
    return gtsam.Pose2(p.x, p.y, p.theta)


def _match(
    target: CloudTarget,
    source: NDArray[np.float64],
    initial: Pose,
    radius: float,
    angle: float,
    options: SmoothOptions,
) -> tuple[Pose, float, str]:
    """Match a keyframe's cloud onto an older one: (pose, inliers, "" or the rejection)."""
    res = options.field_resolution
    best, score, runner_up = correlative_search(
        target,
        source,
        initial,
        window=radius,
        angle_window=angle,
        resolution=4 * res,
        sigma=4 * res,
        angle_step=math.radians(2.0),
    )
    fine, score, _ = correlative_search(
        target,
        source,
        best,
        window=4 * res,
        angle_window=math.radians(2.0),
        resolution=res,
        sigma=res,
        angle_step=math.radians(0.5),
    )
    match = icp(target, source, fine, sigma=res, gate=(4 * res, 2 * res), degenerate=0.0)
    if match.inliers < options.min_inliers or match.rms > options.max_rms:
        return match.pose, match.inliers, "fit"
    if runner_up > options.max_ambiguity * max(score, 1e-12):
        return match.pose, match.inliers, "ambiguous"
    evals = np.linalg.eigvalsh(match.information[:2, :2])
    if evals[1] <= 0 or evals[0] < options.min_conditioning * evals[1]:
        return match.pose, match.inliers, "degenerate"
    moved = match.pose.relative_to(initial)
    if math.hypot(moved.x, moved.y) > radius + res or abs(moved.theta) > angle + 0.02:
        return match.pose, match.inliers, "fit"
    return match.pose, match.inliers, ""


def _submap_match(
    target: Submap,
    source: Submap,
    initial: Pose,
    radius: float,
    angle: float,
    options: SmoothOptions,
) -> tuple[Pose, float, str]:
    """Match a keyframe's submap onto an older one: (pose, overlap, "" or the rejection)."""
    match = match_submaps(
        target, source, initial, window=radius, angle_window=angle, angle_step=math.radians(1.0)
    )
    if match.overlap < options.min_overlap or match.score < options.min_score:
        return match.pose, match.overlap, "fit"
    if match.runner_up > options.max_ambiguity * match.score:
        return match.pose, match.overlap, "ambiguous"
    if match.conditioning < options.min_conditioning:
        return match.pose, match.overlap, "degenerate"
    return match.pose, match.overlap, ""


def smooth(
    poses: Sequence[Pose],
    points: Sequence[NDArray[np.float64]],
    options: SmoothOptions,
    *,
    local_maps: Sequence[NDArray[np.float32]] | None = None,
    local_resolution: float = 0.0,
) -> SmoothResult:
    """Re-estimate tracked poses on a pose graph with loop closures (module docstring).

    Parameters
    ----------
    poses : sequence of Pose
        The tracked pose of every scan, in time order, metres and radians.
    points : sequence of (N_s, 2) ndarray of float64
        Each scan's end points in the robot frame, metres (readings that hit something).
    options : SmoothOptions
        How to build and optimise the graph.
    local_maps : sequence of (h, w) ndarray of float32, optional
        Every scan's local map, for ``options.matcher == "submaps"``.
    local_resolution : float
        The local maps' cell size, metres.

    Returns
    -------
    SmoothResult
        The re-estimated pose of every scan, and what the graph did.

    Raises
    ------
    ValueError
        When the options name an unknown matcher or ask for local maps that were not given.
    """
    t0 = time.perf_counter()
    gtsam = _gtsam()
    result = SmoothResult()
    if len(poses) < 2:
        result.poses = list(poses)
        result.keyframes = list(range(len(poses)))
        return result
    if options.matcher not in MATCHERS:
        raise ValueError(f"matcher must be one of {MATCHERS}, not {options.matcher!r}")
    with_submaps = options.matcher == "submaps"
    if with_submaps and (local_maps is None or len(local_maps) != len(poses)):
        raise ValueError("matcher='submaps' needs every scan's local map")
    keys = _keyframes(poses, options)
    travel_all = _travel(poses)
    travel = travel_all[keys]
    key_poses = [poses[k] for k in keys]
    graph = _Graph(gtsam, key_poses, options)
    result.heading_priors = options.heading_sigma is not None
    result.error_before = float(graph.graph.error(graph.values))
    estimate = list(key_poses)
    submaps: dict[int, Submap] = {}

    def submap(k: int) -> Submap:
        if k not in submaps:
            assert local_maps is not None
            s = keys[k]
            lo = int(np.searchsorted(travel_all, travel_all[s] - options.submap_travel, "left"))
            hi = int(np.searchsorted(travel_all, travel_all[s] + options.submap_travel, "right"))
            base = poses[s].inverse()
            submaps[k] = build_submap(
                local_maps[lo:hi],
                [base.compose(poses[t]) for t in range(lo, hi)],
                half=options.submap_half,
                resolution=options.submap_resolution,
                local_resolution=local_resolution,
            )
        return submaps[k]

    if with_submaps:
        clouds: list[NDArray[np.float64]] = []
        enough = [True] * len(keys)
    else:
        trimmed = [p[np.hypot(p[:, 0], p[:, 1]) < options.cloud_range] for p in points]
        clouds = _clouds(trimmed, poses, keys, travel_all, options)
        enough = [len(c) >= options.min_points for c in clouds]
    targets: dict[int, CloudTarget] = {}
    last_search = -math.inf
    for i in range(len(keys)):
        if travel[i] - last_search < options.closure_every or not enough[i]:
            continue
        last_search = float(travel[i])
        older = np.nonzero(travel <= travel[i] - options.min_loop_travel)[0]
        if len(older) == 0:
            continue
        here = estimate[i]
        xy = np.array([[estimate[j].x, estimate[j].y] for j in older])
        dist = np.hypot(xy[:, 0] - here.x, xy[:, 1] - here.y)
        radius, angle = _windows(travel[i] - travel, options)
        # A keyframe this close shares part of the view; the search window is the
        # uncertainty, around the relative pose the estimate gives.
        within = dist <= options.match_distance + radius[older]
        near = older[within]
        order = near[np.argsort(dist[within], kind="stable")]
        chosen: list[int] = []
        for j in order.tolist():
            if not enough[j]:
                continue
            if all(abs(travel[j] - travel[c]) >= options.min_loop_travel for c in chosen):
                chosen.append(j)
            if len(chosen) >= options.candidates:
                break
        accepted = False
        for j in chosen:
            result.candidates += 1
            initial = here.relative_to(estimate[j])
            if with_submaps:
                rel, inliers, reason = _submap_match(
                    submap(j), submap(i), initial, float(radius[j]), float(angle[j]), options
                )
            else:
                if j not in targets:
                    targets[j] = CloudTarget(clouds[j])
                rel, inliers, reason = _match(
                    targets[j], clouds[i], initial, float(radius[j]), float(angle[j]), options
                )
            closure = Closure(i, j, rel, inliers, accepted=not reason, reason=reason)
            result.closures.append(closure)
            if closure.accepted:
                graph.add_closure(len(result.closures) - 1, closure)
                accepted = True
        if accepted:
            # Later candidates are searched around the corrected poses: keyframes up to i
            # from the graph, the rest carried forward by their tracked steps.
            graph.optimise()
            estimate[: i + 1] = [graph.pose(k) for k in range(i + 1)]
            for k in range(i + 1, len(keys)):
                estimate[k] = estimate[k - 1].compose(key_poses[k].relative_to(key_poses[k - 1]))
    graph.values = gtsam.Values()
    for k, p in enumerate(estimate):
        graph.values.insert(k, _g(gtsam, p))
    graph.optimise()
    # Closures the optimised graph cannot agree with are dropped, worst first, until all fit.
    while True:
        live = [(graph.closure_chi2(result.closures[c]), c) for c in graph.closure_factors]
        bad = [(e, c) for e, c in live if e > options.chi2]
        if not bad:
            break
        _, worst = max(bad)
        graph.drop(worst)
        result.closures[worst] = replace(result.closures[worst], accepted=False, reason="chi2")
        graph.optimise()
    estimate = [graph.pose(k) for k in range(len(keys))]
    result.error_after = float(graph.graph.error(graph.values))
    result.iterations = graph.iterations
    result.optimisations = graph.optimisations
    # Every scan: its keyframe's corrected pose and the tracked offset from that keyframe.
    out: list[Pose] = []
    k = 0
    for s in range(len(poses)):
        while k + 1 < len(keys) and keys[k + 1] <= s:
            k += 1
        out.append(estimate[k].compose(poses[s].relative_to(poses[keys[k]])))
    result.poses = out
    result.keyframes = keys
    result.seconds = time.perf_counter() - t0
    return result
