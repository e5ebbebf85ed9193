"""Trajectories: timed poses, interpolation, and TUM files (``t x y z qx qy qz qw``, as evo
reads them)."""

from __future__ import annotations

import math
import os
from bisect import bisect_left
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ..errors import ThrunmapError
from ..geometry import Pose, quaternion_from_yaw, wrap_angle, yaw_from_quaternion

__all__ = ["Trajectory", "TrajectoryError", "read_tum", "trajectory_errors", "write_tum"]


class TrajectoryError(ThrunmapError):
    """A trajectory file is unreadable or does not cover what it must."""


@dataclass(frozen=True)
class Trajectory:
    """Poses at increasing times (seconds); frame given by context."""

    times: tuple[float, ...]
    poses: tuple[Pose, ...]

    @classmethod
    def of(cls, times: Sequence[float], poses: Sequence[Pose]) -> Trajectory:
        return cls(tuple(times), tuple(poses))

    def __len__(self) -> int:
        return len(self.times)

    @property
    def start(self) -> float:
        return self.times[0]

    @property
    def end(self) -> float:
        return self.times[-1]

    def at(self, t: float, *, tolerance: float = 1e-6) -> Pose | None:
        """The pose at ``t`` by linear interpolation (heading along the short arc); None when
        ``t`` lies outside the trajectory by more than ``tolerance`` seconds."""
        times = self.times
        if not times or t < times[0] - tolerance or t > times[-1] + tolerance:
            return None
        i = bisect_left(times, t)
        if i < len(times) and abs(times[i] - t) < 1e-9:
            return self.poses[i]
        if i == 0:
            return self.poses[0]
        if i >= len(times):
            return self.poses[-1]
        t0, t1 = times[i - 1], times[i]
        a = 0.0 if t1 == t0 else (t - t0) / (t1 - t0)
        p0, p1 = self.poses[i - 1], self.poses[i]
        return Pose(
            p0.x + a * (p1.x - p0.x),
            p0.y + a * (p1.y - p0.y),
            float(wrap_angle(p0.theta + a * float(wrap_angle(p1.theta - p0.theta)))),
        )


def write_tum(path: Path, trajectory: Trajectory) -> None:
    """Write a TUM trajectory through a temporary name (z = 0, rotation about z)."""
    lines = []
    for t, p in zip(trajectory.times, trajectory.poses, strict=True):
        qx, qy, qz, qw = quaternion_from_yaw(p.theta)
        lines.append(f"{t:.9f} {p.x:.6f} {p.y:.6f} 0.000000 {qx:.9f} {qy:.9f} {qz:.9f} {qw:.9f}")
    tmp = path.with_name(path.name + ".part")
    tmp.write_text("\n".join(lines) + "\n")
    os.replace(tmp, path)


def read_tum(path: Path) -> Trajectory:
    """Read a TUM trajectory; comment lines (``#``) and blank lines are skipped."""
    try:
        text = Path(path).read_text()
    except FileNotFoundError:
        raise TrajectoryError(f"Trajectory file '{path}' does not exist.") from None
    except (OSError, UnicodeDecodeError) as err:
        raise TrajectoryError(f"Trajectory file '{path}' cannot be read: {err}.") from err
    times: list[float] = []
    poses: list[Pose] = []
    for number, line in enumerate(text.splitlines(), start=1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        fields = line.split()
        try:
            values = [float(v) for v in fields]
        except ValueError:
            values = []
        if len(values) != 8 or not all(math.isfinite(v) for v in values):
            raise TrajectoryError(
                f"Trajectory file '{path}' line {number}: expected 8 numbers "
                "'t x y z qx qy qz qw' (TUM format)."
            )
        t, x, y, _, qx, qy, qz, qw = values
        if times and t <= times[-1]:
            raise TrajectoryError(
                f"Trajectory file '{path}' line {number}: time {t} does not "
                f"increase (previous {times[-1]})."
            )
        times.append(t)
        poses.append(Pose(x, y, yaw_from_quaternion(qx, qy, qz, qw)))
    if not times:
        raise TrajectoryError(f"Trajectory file '{path}' holds no poses.")
    return Trajectory.of(times, poses)


def trajectory_errors(
    times: Sequence[float], poses: Sequence[Pose], truth: Trajectory
) -> dict[str, float] | None:
    """Position and heading errors of a trajectory against the truth, after anchoring its first
    pose on the true one (a rigid transform, as dead reckoning from a known start):
    ``ate_rmse`` (absolute trajectory error, m), ``max_position``, ``final_position`` (m),
    ``final_heading_deg`` and ``max_heading_deg``. None when no time is covered by the truth."""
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
    return {
        "ate_rmse": math.sqrt(sum(e * e for e in errs) / len(errs)),
        "max_position": max(errs),
        "final_position": errs[-1],
        "final_heading_deg": math.degrees(heads[-1]),
        "max_heading_deg": math.degrees(max(heads)),
    }
