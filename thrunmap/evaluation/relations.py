"""The relation metric of Kümmerle et al., "On measuring the accuracy of SLAM algorithms"
(Autonomous Robots 27(4), 2009): a trajectory is scored by how well it reproduces relative
poses between pairs of times, checked by hand against the sensor data, rather than against
a global ground truth nobody has.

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
from typing import Any

from ..geometry import wrap_angle
from ..io.relations import Relation
from ..trajectory import Trajectory

__all__ = ["relation_errors"]


def _nearest(times: tuple[float, ...], t: float, tolerance: float) -> int | None:
    i = bisect_left(times, t)
    near = [j for j in (i - 1, i) if 0 <= j < len(times) and abs(times[j] - t) <= tolerance]
    return min(near, key=lambda j: abs(times[j] - t)) if near else None


def _stats(values: list[float]) -> tuple[float, float]:
    n = len(values)
    mean = sum(values) / n
    return mean, math.sqrt(sum((v - mean) ** 2 for v in values) / n)


def relation_errors(
    trajectory: Trajectory,
    relations: list[Relation],
    *,
    time_offset: float = 0.0,
    tolerance: float = 0.01,
) -> dict[str, Any]:
    """Translational (m) and rotational (degrees) relation errors of ``trajectory``: mean and
    standard deviation of the absolute errors and of the squared ones, and how many relations
    could be scored (both times matched to a trajectory pose)."""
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
    result: dict[str, Any] = {"relations": len(relations), "scored": len(trans)}
    if not trans:
        return result
    t_mean, t_std = _stats(trans)
    r_mean, r_std = _stats(rot)
    t2_mean, t2_std = _stats([v * v for v in trans])
    r2_mean, r2_std = _stats([v * v for v in rot])
    result.update(
        {
            "translation_mean": t_mean,
            "translation_std": t_std,
            "rotation_mean_deg": r_mean,
            "rotation_std_deg": r_std,
            "translation_squared_mean": t2_mean,
            "translation_squared_std": t2_std,
            "rotation_squared_mean_deg2": r2_mean,
            "rotation_squared_std_deg2": r2_std,
            "translation_max": max(trans),
        }
    )
    return result
