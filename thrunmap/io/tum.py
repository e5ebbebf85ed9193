"""TUM trajectory files: the reader and the writer side by side.

One pose per line, ``t x y z qx qy qz qw``, as evo reads them.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from ..geometry import Pose, quaternion_from_yaw, yaw_from_quaternion
from ..trajectory import Trajectory, TrajectoryError
from ._text import numeric_rows

__all__ = ["read_tum", "write_tum"]


def write_tum(path: Path, trajectory: Trajectory) -> None:
    """Write a TUM trajectory through a temporary name (``path.part``, then renamed).

    Parameters
    ----------
    path : Path
        The file to write.
    trajectory : Trajectory
        Times (seconds) and planar poses (metres, radians); written with z = 0 and the
        heading as a rotation about z.
    """
    lines = []
    for t, p in zip(trajectory.times, trajectory.poses, strict=True):
        qx, qy, qz, qw = quaternion_from_yaw(p.theta)
        lines.append(f"{t:.9f} {p.x:.6f} {p.y:.6f} 0.000000 {qx:.9f} {qy:.9f} {qz:.9f} {qw:.9f}")
    tmp = path.with_name(path.name + ".part")
    tmp.write_text("\n".join(lines) + "\n")
    os.replace(tmp, path)


def read_tum(path: Path) -> Trajectory:
    """Read a TUM trajectory; comment lines (``#``) and blank lines are skipped.

    Parameters
    ----------
    path : Path
        The file to read.

    Returns
    -------
    Trajectory
        Times (seconds) and poses (x, y in metres, the yaw of the quaternion in radians; z
        and the other rotations are dropped), in the file's frame.

    Raises
    ------
    TrajectoryError
        When the file is missing or unreadable, a line is not 8 finite numbers (the message
        names the line and what is wrong), its quaternion has norm 0, times do not increase,
        or it holds no poses.
    """
    try:
        text = Path(path).read_text()
    except FileNotFoundError:
        raise TrajectoryError(f"Trajectory file '{path}' does not exist.") from None
    except (OSError, UnicodeDecodeError) as err:
        raise TrajectoryError(f"Trajectory file '{path}' cannot be read: {err}.") from err
    times: list[float] = []
    poses: list[Pose] = []
    rows = numeric_rows(
        text,
        count=8,
        bad_line=lambda number, why: TrajectoryError(
            f"Trajectory file '{path}' line {number}: expected 8 numbers "
            f"'t x y z qx qy qz qw' (TUM format), {why}."
        ),
    )
    for number, values in rows:
        t, x, y, _, qx, qy, qz, qw = values
        norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
        if norm < 1e-9:
            raise TrajectoryError(
                f"Trajectory file '{path}' line {number}: the quaternion qx qy qz qw has "
                "norm 0; give a unit quaternion (0 0 0 1 for heading 0)."
            )
        if abs(norm - 1.0) > 1e-6:  # normalised; unit ones are read exactly as written
            qx, qy, qz, qw = qx / norm, qy / norm, qz / norm, qw / norm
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
