"""The relations file format of Kümmerle et al. (2009).

Lines ``t1 t2 x y z roll pitch yaw``,
the pose of the robot at t2 in the frame of the robot at t1 (the metric itself is
:mod:`thrunmap.evaluation.relations`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..errors import ThrunmapError
from ..geometry import Pose
from ._text import numeric_rows

__all__ = ["Relation", "read_relations"]


@dataclass(frozen=True)
class Relation:
    """One relation between two times.

    Attributes
    ----------
    t1, t2 : float
        The two times, seconds, on the relations file's clock.
    delta : Pose
        The robot's pose at ``t2`` in its frame at ``t1``, metres and radians.
    """

    t1: float
    t2: float
    delta: Pose


def read_relations(path: Path) -> list[Relation]:
    """Read a relations file (blank and ``#`` lines skipped).

    Parameters
    ----------
    path : Path
        The relations file.

    Returns
    -------
    list of Relation
        In file order; z, roll and pitch are dropped.

    Raises
    ------
    ThrunmapError
        The file is missing or unreadable, a line is not 8 finite numbers (the message names
        it), or it holds no relations.
    """
    try:
        text = Path(path).read_text()
    except FileNotFoundError:
        raise ThrunmapError(f"Relations file '{path}' does not exist; check the path.") from None
    except (OSError, UnicodeDecodeError) as err:
        raise ThrunmapError(f"Relations file '{path}' cannot be read: {err}.") from err
    out: list[Relation] = []
    rows = numeric_rows(
        text,
        count=8,
        bad_line=lambda number, why: ThrunmapError(
            f"Relations file '{path}' line {number}: expected 8 numbers "
            f"(t1 t2 x y z roll pitch yaw), {why}."
        ),
    )
    for _, values in rows:
        t1, t2, x, y, _z, _roll, _pitch, yaw = values
        out.append(Relation(t1, t2, Pose(x, y, yaw)))
    if not out:
        raise ThrunmapError(f"Relations file '{path}' holds no relations.")
    return out
