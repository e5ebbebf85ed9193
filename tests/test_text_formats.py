"""TUM trajectory and relation files: round trip, comments, and each kind of bad line."""

from __future__ import annotations

from pathlib import Path

import pytest

from thrunmap.errors import ThrunmapError
from thrunmap.geometry import Pose
from thrunmap.io.relations import read_relations
from thrunmap.io.tum import read_tum, write_tum
from thrunmap.trajectory import Trajectory, TrajectoryError


def test_tum_round_trip_skips_comments_and_blank_lines(tmp_path: Path) -> None:
    path = tmp_path / "t.tum"
    write_tum(path, Trajectory.of([0.0, 0.5], [Pose(1.0, 2.0, 0.3), Pose(1.5, 2.0, -0.2)]))
    path.write_text("# a comment\n\n" + path.read_text() + "   \n")
    back = read_tum(path)
    assert back.times == (0.0, 0.5)
    assert back.poses[1].x == pytest.approx(1.5) and back.poses[1].theta == pytest.approx(-0.2)


@pytest.mark.parametrize(
    ("body", "match"),
    [
        ("0 1 2 0 0 0 0\n", "line 1: expected 8 numbers"),
        ("# c\n0 1 2 0 0 0 0 x\n", "line 2: expected 8 numbers"),
        ("0 1 2 0 0 0 0 nan\n", "line 1: expected 8 numbers"),
        ("0 1 2 0 0 0 0 1\n0 1 2 0 0 0 0 1\n", "line 2: time 0.0 does not increase"),
        ("# only a comment\n", "holds no poses"),
    ],
)
def test_bad_tum_files_name_the_line(tmp_path: Path, body: str, match: str) -> None:
    path = tmp_path / "bad.tum"
    path.write_text(body)
    with pytest.raises(TrajectoryError, match=match):
        read_tum(path)


def test_relations_are_read_and_bad_lines_named(tmp_path: Path) -> None:
    path = tmp_path / "r.relations"
    path.write_text("# t1 t2 x y z roll pitch yaw\n1.0 2.0 0.5 0.0 0 0 0 0.1\n")
    (rel,) = read_relations(path)
    assert (rel.t1, rel.t2) == (1.0, 2.0) and rel.delta.theta == pytest.approx(0.1)
    path.write_text("1.0 2.0 0.5 0.0 0 0 0 0.1\n1.0 2.0 inf 0 0 0 0 0\n")
    with pytest.raises(ThrunmapError, match="line 2: expected 8 numbers"):
        read_relations(path)
    path.write_text("\n# nothing\n")
    with pytest.raises(ThrunmapError, match="holds no relations"):
        read_relations(path)
