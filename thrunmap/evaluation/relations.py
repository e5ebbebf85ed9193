"""The relation metric of Kümmerle et al.

"On measuring the accuracy of SLAM algorithms" (Autonomous Robots 27(4), 2009): a trajectory is
scored by how well it reproduces relative poses between pairs of times, checked by hand against the
sensor data, rather than against a global ground truth nobody has.

A relations file (:mod:`thrunmap.io.relations`) holds lines ``t1 t2 x y z roll pitch yaw``:
the pose of the robot at t2 in the frame of the robot at t1. The trajectory is interpolated at
both times (after adding ``time_offset`` to the file's times): linearly in x and y, along the
short arc in heading. A time is usable when it lies within the trajectory's time span and within
``max_gap`` seconds of the nearer of its two bracketing poses.

A trajectory may hold only some of the scans the relations were stamped at (a corrected log
that kept one scan in several). Where two distinct times of the file both have the same pose as
their nearer one within ``max_gap``, the trajectory cannot tell them apart, and a relation
between such times measures the stamps, not the trajectory (the Intel Research Lab's relations
pair stamps 5-15 ms apart with 0.3 m of motion between them). Such relations are counted as
``shared``; with ``distinct_poses`` they are skipped. For each relation whose two times
are both usable (and, with ``distinct_poses``, not shared), the error is
``delta_ref^-1 (+) delta_est``; its translation norm and rotation
angle are averaged over the relations (with standard deviations), as the benchmark's tables
report.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..geometry import wrap_angle
from ..io.relations import Relation
from ..trajectory import Trajectory

__all__ = ["DEFAULT_MAX_GAP", "RelationScore", "relation_errors"]

#: How far (seconds) an interpolated time may be from the nearer of its bracketing poses.
DEFAULT_MAX_GAP = 0.5


@dataclass(frozen=True)
class RelationScore:
    """The relation errors of a trajectory (``thrunmap score-relations``).

    The error figures are None when no relation could be scored. ``relations`` is
    ``scored + skipped_outside + skipped_gap``.

    Attributes
    ----------
    relations : int
        Relations in the file.
    scored : int
        Relations whose two times could both be interpolated on the trajectory.
    skipped_outside : int
        Relations with a time outside the trajectory's time span.
    skipped_gap : int
        Relations with both times inside the span but one farther than ``max_gap`` from the
        nearer of its bracketing poses.
    shared : int
        Relations with both times usable and one of them sharing its nearer pose with another
        distinct time of the file (counted whether skipped or scored).
    skipped_shared : int
        Of those, the ones skipped (``distinct_poses``).
    translation_mean, translation_std : float or None
        Mean and standard deviation of the translational error, metres.
    rotation_mean_deg, rotation_std_deg : float or None
        Mean and standard deviation of the rotational error, degrees.
    translation_squared_mean, translation_squared_std : float or None
        Mean and standard deviation of the squared translational error, square metres.
    rotation_squared_mean_deg2, rotation_squared_std_deg2 : float or None
        Mean and standard deviation of the squared rotational error, square degrees.
    translation_max : float or None
        The largest translational error, metres.
    """

    relations: int
    scored: int
    skipped_outside: int = 0
    skipped_gap: int = 0
    shared: int = 0
    skipped_shared: int = 0
    translation_mean: float | None = None
    translation_std: float | None = None
    rotation_mean_deg: float | None = None
    rotation_std_deg: float | None = None
    translation_squared_mean: float | None = None
    translation_squared_std: float | None = None
    rotation_squared_mean_deg2: float | None = None
    rotation_squared_std_deg2: float | None = None
    translation_max: float | None = None

    def as_dict(self) -> dict[str, Any]:
        """Return the score as JSON values.

        ``relations``, ``scored``, ``skipped_outside``, ``skipped_gap``, ``shared`` and
        ``skipped_shared``, then (when any
        relation was scored) the error figures, keys as the field names.

        Returns
        -------
        dict of str to Any
            The counts and figures, metres and degrees.
        """
        out: dict[str, Any] = {
            "relations": self.relations,
            "scored": self.scored,
            "skipped_outside": self.skipped_outside,
            "skipped_gap": self.skipped_gap,
            "shared": self.shared,
            "skipped_shared": self.skipped_shared,
        }
        if self.scored:
            out.update(
                {
                    "translation_mean": self.translation_mean,
                    "translation_std": self.translation_std,
                    "rotation_mean_deg": self.rotation_mean_deg,
                    "rotation_std_deg": self.rotation_std_deg,
                    "translation_squared_mean": self.translation_squared_mean,
                    "translation_squared_std": self.translation_squared_std,
                    "rotation_squared_mean_deg2": self.rotation_squared_mean_deg2,
                    "rotation_squared_std_deg2": self.rotation_squared_std_deg2,
                    "translation_max": self.translation_max,
                }
            )
        return out


def _interpolate(
    times: NDArray[np.float64], poses: NDArray[np.float64], query: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.float64], NDArray[np.int64]]:
    """Interpolate ``poses`` (N, 3) at sorted ``times`` (N,) for each time of ``query``.

    Returns the (M, 3) poses (meaningless where outside), whether each query time lies within
    [times[0], times[-1]], its distance (s) to the nearer of its two bracketing poses, and that
    pose's index.
    """
    n = len(times)
    nearest = np.zeros(query.shape, dtype=np.int64)
    if n == 0:
        empty = np.zeros(query.shape, dtype=np.float64)
        return np.zeros((len(query), 3)), np.zeros(query.shape, dtype=bool), empty, nearest
    inside = (query >= times[0]) & (query <= times[-1])
    if n == 1:
        return np.repeat(poses, len(query), axis=0), inside, np.zeros(query.shape), nearest
    # side="right" puts a time exactly on pose k into the interval [k, k + 1] (gap 0).
    hi = np.clip(np.searchsorted(times, query, side="right"), 1, n - 1)
    lo = hi - 1
    t0, t1 = times[lo], times[hi]
    span = t1 - t0
    safe = np.where(span > 0, span, 1.0)
    a = np.clip(np.where(span > 0, (query - t0) / safe, 0.0), 0.0, 1.0)
    p0, p1 = poses[lo], poses[hi]
    out = np.empty((len(query), 3), dtype=np.float64)
    out[:, :2] = p0[:, :2] + a[:, None] * (p1[:, :2] - p0[:, :2])
    out[:, 2] = wrap_angle(p0[:, 2] + a * wrap_angle(p1[:, 2] - p0[:, 2]))
    before, after = np.abs(query - t0), np.abs(t1 - query)
    gap = np.minimum(before, after)
    return out, inside, gap, np.where(before <= after, lo, hi)


def _stats(values: NDArray[np.float64]) -> tuple[float, float]:
    """Return the mean and the (population) standard deviation of ``values``."""
    return float(np.mean(values)), float(np.std(values))


def relation_errors(
    trajectory: Trajectory,
    relations: list[Relation],
    *,
    time_offset: float = 0.0,
    max_gap: float = DEFAULT_MAX_GAP,
    distinct_poses: bool = False,
) -> RelationScore:
    """Score ``trajectory`` by its relation errors (Kümmerle et al. 2009).

    The trajectory is interpolated at each relation's two times (plus ``time_offset``):
    linearly in x and y, and along the shorter arc in heading (the planar slerp). A time is
    usable when it lies within the trajectory's time span and the nearer of its two
    bracketing poses is at most ``max_gap`` seconds away (a time on a pose has gap 0); a
    relation is scored when both its times are usable. Translational (m) and rotational
    (degrees) errors: mean and standard deviation of the absolute errors and of the squared
    ones, and how many relations were scored or skipped (and why).

    Parameters
    ----------
    trajectory : Trajectory
        The poses to score, with their times (seconds).
    relations : list of Relation
        The reference relative poses.
    time_offset : float
        Seconds added to the relations' times to reach the trajectory's clock.
    max_gap : float
        How far (seconds) a relation's time may be from the nearer of the two trajectory
        poses it is interpolated between. The default, 0.5 s, keeps every interpolated pose
        close to an estimated one (a quarter of a metre of travel at 0.5 m/s); a trajectory
        with sparse poses needs more to score relations between them: half the spacing of its
        poses scores every relation within its span (the Intel Research Lab's corrected log has
        a scan about every 3 s, so ``max_gap=1.5``).
    distinct_poses : bool
        Skip the relations with a time that shares its nearer pose with another distinct time
        of the file (module docstring): for a trajectory that kept one scan in several of those
        the relations were stamped at. Without it they are scored, and counted as ``shared``.

    Returns
    -------
    RelationScore
        The counts and, when any relation was scored, the error figures.

    Raises
    ------
    ValueError
        ``max_gap`` is negative or not a number.
    """
    if not max_gap >= 0:
        raise ValueError(f"max_gap must be a non-negative number of seconds, not {max_gap!r}")
    count = len(relations)
    if not count:
        return RelationScore(relations=0, scored=0)
    times = np.asarray(trajectory.times, dtype=np.float64)
    query = np.array(
        [[r.t1 + time_offset, r.t2 + time_offset] for r in relations], dtype=np.float64
    ).reshape(-1)
    at, inside, gap, nearest = _interpolate(times, trajectory.array(), query)
    usable = inside & (gap <= max_gap)
    inside2 = inside.reshape(-1, 2).all(axis=1)
    near2 = (gap <= max_gap).reshape(-1, 2).all(axis=1)
    use = inside2 & near2
    skipped_outside = int((~inside2).sum())
    skipped_gap = int((inside2 & ~near2).sum())
    # The poses that are the nearer one of two or more distinct usable times.
    pairs = np.unique(np.stack([nearest[usable].astype(np.float64), query[usable]]), axis=1)
    times_per_pose = np.bincount(pairs[0].astype(np.int64), minlength=max(len(times), 1))
    shared_time = usable & (times_per_pose[nearest] > 1)
    shared2 = shared_time.reshape(-1, 2).any(axis=1) & use
    shared = int(shared2.sum())
    skipped_shared = 0
    if distinct_poses:
        use = use & ~shared2
        skipped_shared = shared
    counts = {
        "relations": count,
        "skipped_outside": skipped_outside,
        "skipped_gap": skipped_gap,
        "shared": shared,
        "skipped_shared": skipped_shared,
    }
    if not use.any():
        return RelationScore(scored=0, **counts)
    p = at.reshape(-1, 2, 3)[use]
    ref = np.array([[r.delta.x, r.delta.y, r.delta.theta] for r in relations], dtype=np.float64)
    ref = ref[use]
    # The estimated relative pose: the pose at t2 in the frame of the pose at t1.
    dx, dy = p[:, 1, 0] - p[:, 0, 0], p[:, 1, 1] - p[:, 0, 1]
    c, s = np.cos(p[:, 0, 2]), np.sin(p[:, 0, 2])
    ex, ey = c * dx + s * dy, -s * dx + c * dy
    eth = p[:, 1, 2] - p[:, 0, 2]
    # delta_ref^-1 (+) delta_est: its translation is the difference rotated, whose norm is
    # that of the difference; its angle is the difference of the angles.
    trans = np.hypot(ex - ref[:, 0], ey - ref[:, 1])
    rot = np.degrees(np.abs(wrap_angle(eth - ref[:, 2])))
    t_mean, t_std = _stats(trans)
    r_mean, r_std = _stats(rot)
    t2_mean, t2_std = _stats(trans * trans)
    r2_mean, r2_std = _stats(rot * rot)
    return RelationScore(
        scored=int(use.sum()),
        **counts,
        translation_mean=t_mean,
        translation_std=t_std,
        rotation_mean_deg=r_mean,
        rotation_std_deg=r_std,
        translation_squared_mean=t2_mean,
        translation_squared_std=t2_std,
        rotation_squared_mean_deg2=r2_mean,
        rotation_squared_std_deg2=r2_std,
        translation_max=float(trans.max()),
    )
