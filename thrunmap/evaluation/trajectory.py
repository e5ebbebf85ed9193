"""A trajectory's errors against a reference (the ground truth of a simulated log)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from ..geometry import Pose, wrap_angle
from ..trajectory import Trajectory

__all__ = ["TrajectoryErrors", "rigid_fit", "trajectory_errors"]


@dataclass(frozen=True)
class TrajectoryErrors:
    """Position and heading errors of a trajectory against the truth.

    Attributes
    ----------
    ate_rmse : float
        Absolute trajectory error: the root mean square position error, metres.
    max_position : float
        Largest position error, metres.
    final_position : float
        Position error at the last covered time, metres.
    final_heading_deg : float
        Absolute heading error at the last covered time, degrees.
    max_heading_deg : float
        Largest absolute heading error, degrees.
    aligned_rmse : float
        Position error RMSE after the rigid motion that fits the trajectory best onto the
        truth (least squares over the positions, as TUM's ATE aligns): what is left is the
        trajectory's own distortion, not the choice of its frame, metres.
    aligned_max_position : float
        Largest position error after that alignment, metres.
    aligned_rotation_deg : float
        The alignment's rotation, degrees: how far the whole trajectory is turned against
        the truth about the start.
    """

    ate_rmse: float
    max_position: float
    final_position: float
    final_heading_deg: float
    max_heading_deg: float
    aligned_rmse: float = 0.0
    aligned_max_position: float = 0.0
    aligned_rotation_deg: float = 0.0

    def as_dict(self) -> dict[str, float]:
        """Return the errors as JSON values (the field names as keys).

        Returns
        -------
        dict of str to float
            One entry per field.
        """
        return asdict(self)


def trajectory_errors(
    times: Sequence[float], poses: Sequence[Pose], truth: Trajectory
) -> TrajectoryErrors | None:
    """Compute a trajectory's errors against the truth, its first pose anchored on the true one.

    Errors of a trajectory against the truth, after anchoring its first pose on the true one
    (a rigid transform, as dead reckoning from a known start).

    Parameters
    ----------
    times : sequence of float
        Times of the poses, seconds.
    poses : sequence of Pose
        The trajectory, in its own frame (metres, radians), one pose per time.
    truth : Trajectory
        The reference, map frame.

    Returns
    -------
    TrajectoryErrors or None
        None when the truth does not cover the first time (within 0.5 s) or any time.
    """
    if not times:
        return None
    first = truth.at(times[0], tolerance=0.5)
    if first is None:
        return None
    base = first.compose(poses[0].inverse())
    errs: list[float] = []
    heads: list[float] = []
    est: list[tuple[float, float]] = []
    ref: list[tuple[float, float]] = []
    for t, p in zip(times, poses, strict=True):
        true = truth.at(t)
        if true is None:
            continue
        q = base.compose(p)
        errs.append(math.hypot(q.x - true.x, q.y - true.y))
        heads.append(abs(float(wrap_angle(q.theta - true.theta))))
        est.append((q.x, q.y))
        ref.append((true.x, true.y))
    if not errs:
        return None
    aligned, rotation = _aligned_errors(np.asarray(est), np.asarray(ref))
    return TrajectoryErrors(
        ate_rmse=math.sqrt(sum(e * e for e in errs) / len(errs)),
        max_position=max(errs),
        final_position=errs[-1],
        final_heading_deg=math.degrees(heads[-1]),
        max_heading_deg=math.degrees(max(heads)),
        aligned_rmse=float(np.sqrt(np.mean(aligned**2))),
        aligned_max_position=float(aligned.max()),
        aligned_rotation_deg=math.degrees(rotation),
    )


def rigid_fit(est: np.ndarray, ref: np.ndarray) -> Pose:
    """Return the rigid motion that best lays the points ``est`` onto ``ref``.

    The least-squares rotation and translation between two point sets (Umeyama 1991, without
    scale), in closed form for the plane: the rotation's angle is the atan2 of the
    cross-covariance's antisymmetric and symmetric parts.

    Parameters
    ----------
    est, ref : (N, 2) ndarray of float64
        Corresponding points, metres; N >= 1.

    Returns
    -------
    Pose
        The motion T with ``T.compose`` of each ``est`` point as close to its ``ref`` point
        as a rigid motion allows (sum of squared distances).
    """
    ma, mb = est.mean(axis=0), ref.mean(axis=0)
    a, b = est - ma, ref - mb
    angle = math.atan2(
        float((a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]).sum()),
        float((a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]).sum()),
    )
    c, s = math.cos(angle), math.sin(angle)
    return Pose(
        float(mb[0] - (c * ma[0] - s * ma[1])), float(mb[1] - (s * ma[0] + c * ma[1])), angle
    )


def _aligned_errors(est: np.ndarray, ref: np.ndarray) -> tuple[np.ndarray, float]:
    """Return the position errors after the best rigid fit of ``est`` onto ``ref``, and its turn."""
    fit = rigid_fit(est, ref)
    c, s = math.cos(fit.theta), math.sin(fit.theta)
    moved = np.column_stack(
        [fit.x + c * est[:, 0] - s * est[:, 1], fit.y + s * est[:, 0] + c * est[:, 1]]
    )
    return np.hypot(*(moved - ref).T), fit.theta
