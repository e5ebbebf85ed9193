"""The relation metric of Kümmerle et al.

"On measuring the accuracy of SLAM algorithms" (Autonomous Robots 27(4), 2009): a trajectory is
scored by how well it reproduces relative poses between pairs of times, checked by hand against the
sensor data, rather than against a global ground truth nobody has.

A relations file (:mod:`thrunmap.io.relations`) holds lines ``t1 t2 x y z roll pitch yaw``:
the pose of the robot at t2 in the frame of the robot at t1. For each relation whose two times
both have a pose in the trajectory (within ``tolerance`` seconds, after adding ``time_offset``
to the file's times), the error is ``delta_ref^-1 (+) delta_est``; its translation norm and
rotation angle are averaged over the relations (with standard deviations), as the benchmark's
tables report.
"""

from __future__ import annotations

import math
from bisect import bisect_left
from dataclasses import dataclass
from typing import Any

from ..geometry import wrap_angle
from ..io.relations import Relation
from ..trajectory import Trajectory

__all__ = ["RelationScore", "relation_errors"]


@dataclass(frozen=True)
class RelationScore:
    """The relation errors of a trajectory (``thrunmap score-relations``).

    The error figures are None when no relation could be scored.

    Attributes
    ----------
    relations : int
        Relations in the file.
    scored : int
        Relations whose two times both matched a trajectory pose.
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

        ``relations`` and ``scored``, then (when any relation was scored) the error figures,
        keys as the field names.

        Returns
        -------
        dict of str to Any
            The counts and figures, metres and degrees.
        """
        out: dict[str, Any] = {"relations": self.relations, "scored": self.scored}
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


def _nearest(times: tuple[float, ...], t: float, tolerance: float) -> int | None:
    """Return the index of the time nearest ``t`` (sorted ``times``), None beyond ``tolerance``."""
    i = bisect_left(times, t)
    near = [j for j in (i - 1, i) if 0 <= j < len(times) and abs(times[j] - t) <= tolerance]
    return min(near, key=lambda j: abs(times[j] - t)) if near else None


def _stats(values: list[float]) -> tuple[float, float]:
    """Return the mean and the (population) standard deviation of ``values``."""
    n = len(values)
    mean = sum(values) / n
    return mean, math.sqrt(sum((v - mean) ** 2 for v in values) / n)


def relation_errors(
    trajectory: Trajectory,
    relations: list[Relation],
    *,
    time_offset: float = 0.0,
    tolerance: float = 0.01,
) -> RelationScore:
    """Score ``trajectory`` by its relation errors (Kümmerle et al. 2009).

    Translational (m) and rotational (degrees) errors: mean and standard deviation of the
    absolute errors and of the squared ones, and how many relations could be scored (both
    times matched to a trajectory pose).

    Parameters
    ----------
    trajectory : Trajectory
        The poses to score, with their times (seconds).
    relations : list of Relation
        The reference relative poses.
    time_offset : float
        Seconds added to the relations' times to reach the trajectory's clock.
    tolerance : float
        How far (seconds) a relation's time may be from the nearest trajectory pose.

    Returns
    -------
    RelationScore
        The counts and, when any relation was scored, the error figures.
    """
    times = trajectory.times
    trans: list[float] = []
    rot: list[float] = []
    for rel in relations:
        i = _nearest(times, rel.t1 + time_offset, tolerance)
        j = _nearest(times, rel.t2 + time_offset, tolerance)
        if i is None or j is None:
            continue
        est = trajectory.poses[j].relative_to(trajectory.poses[i])
        err = est.relative_to(rel.delta)
        trans.append(math.hypot(err.x, err.y))
        rot.append(math.degrees(abs(float(wrap_angle(err.theta)))))
    if not trans:
        return RelationScore(relations=len(relations), scored=0)
    t_mean, t_std = _stats(trans)
    r_mean, r_std = _stats(rot)
    t2_mean, t2_std = _stats([v * v for v in trans])
    r2_mean, r2_std = _stats([v * v for v in rot])
    return RelationScore(
        relations=len(relations),
        scored=len(trans),
        translation_mean=t_mean,
        translation_std=t_std,
        rotation_mean_deg=r_mean,
        rotation_std_deg=r_std,
        translation_squared_mean=t2_mean,
        translation_squared_std=t2_std,
        rotation_squared_mean_deg2=r2_mean,
        rotation_squared_std_deg2=r2_std,
        translation_max=max(trans),
    )
