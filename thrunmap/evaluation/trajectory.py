"""A trajectory's errors against a reference (the ground truth of a simulated log)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

from ..geometry import Pose, wrap_angle
from ..trajectory import Trajectory

__all__ = ["TrajectoryErrors", "trajectory_errors"]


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
    """

    ate_rmse: float
    max_position: float
    final_position: float
    final_heading_deg: float
    max_heading_deg: float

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
    for t, p in zip(times, poses, strict=True):
        true = truth.at(t)
        if true is None:
            continue
        q = base.compose(p)
        errs.append(math.hypot(q.x - true.x, q.y - true.y))
        heads.append(abs(float(wrap_angle(q.theta - true.theta))))
    if not errs:
        return None
    return TrajectoryErrors(
        ate_rmse=math.sqrt(sum(e * e for e in errs) / len(errs)),
        max_position=max(errs),
        final_position=errs[-1],
        final_heading_deg=math.degrees(heads[-1]),
        max_heading_deg=math.degrees(max(heads)),
    )
