"""Small geometric records and the frame conventions shared by every stage.

Conventions (docs/architecture.md): world points are (x, y) in metres in the ``map`` frame,
headings in radians counter-clockwise from +x. Grids are indexed (row, col); row 0 is the
lowest y, column 0 the lowest x; cell (r, c) covers
``[x0 + c*res, x0 + (c+1)*res) x [y0 + r*res, y0 + (r+1)*res)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

_A = TypeVar("_A", float, NDArray[np.float64])

__all__ = [
    "GridSpec",
    "Pose",
    "quaternion_from_yaw",
    "wrap_angle",
    "yaw_from_quaternion",
]


def wrap_angle(a: _A) -> _A:
    """Wrap an angle or an array of angles (radians) into [-pi, pi)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


def yaw_from_quaternion(qx: float, qy: float, qz: float, qw: float) -> float:
    """Heading (rotation about z) of a unit quaternion, radians."""
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def quaternion_from_yaw(yaw: float) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w) of a rotation by ``yaw`` radians about z."""
    return (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))


@dataclass(frozen=True, slots=True)
class Pose:
    """A planar pose: position in metres and heading in radians (frame given by context)."""

    x: float
    y: float
    theta: float

    def compose(self, other: Pose) -> Pose:
        """``self ⊕ other``: ``other`` given in this pose's frame, returned in the parent frame."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            float(wrap_angle(self.theta + other.theta)),
        )

    def inverse(self) -> Pose:
        """The pose that undoes this one: ``p.compose(p.inverse())`` is the identity."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose(
            -c * self.x - s * self.y, s * self.x - c * self.y, float(wrap_angle(-self.theta))
        )

    def relative_to(self, base: Pose) -> Pose:
        """This pose expressed in ``base``'s frame."""
        return base.inverse().compose(self)


@dataclass(frozen=True, slots=True)
class GridSpec:
    """Geometry of a regular grid: resolution (m/cell), origin of cell (0, 0)'s lower-left
    corner (metres, world frame) and shape (rows, cols)."""

    resolution: float
    origin_x: float
    origin_y: float
    rows: int
    cols: int

    @property
    def shape(self) -> tuple[int, int]:
        return (self.rows, self.cols)

    @classmethod
    def covering(
        cls, xmin: float, ymin: float, xmax: float, ymax: float, resolution: float
    ) -> GridSpec:
        """The smallest grid at ``resolution`` covering the box, origin on the box corner."""
        cols = max(1, math.ceil((xmax - xmin) / resolution - 1e-9))
        rows = max(1, math.ceil((ymax - ymin) / resolution - 1e-9))
        return cls(resolution, xmin, ymin, rows, cols)

    def xs_of_cols(self, cols: ArrayLike) -> NDArray[np.float64]:
        """World x (metres) of the centres of columns ``cols`` (any shape of ints)."""
        return self.origin_x + (np.asarray(cols) + 0.5) * self.resolution

    def ys_of_rows(self, rows: ArrayLike) -> NDArray[np.float64]:
        """World y (metres) of the centres of rows ``rows`` (any shape of ints)."""
        return self.origin_y + (np.asarray(rows) + 0.5) * self.resolution

    def cell_centres(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """World coordinates (x, y) of every cell centre, each an array of shape (rows, cols)."""
        return np.meshgrid(
            self.xs_of_cols(np.arange(self.cols)), self.ys_of_rows(np.arange(self.rows))
        )

    def points_from_cells(self, cells: ArrayLike) -> NDArray[np.float64]:
        """World points of cell centres.

        Parameters
        ----------
        cells : (N, 2) array_like of int
            (row, col) per cell; cells off the grid are allowed.

        Returns
        -------
        (N, 2) ndarray of float64
            (x, y) of each cell's centre, metres, world frame.
        """
        rc = np.asarray(cells).reshape(-1, 2)
        return np.stack([self.xs_of_cols(rc[:, 1]), self.ys_of_rows(rc[:, 0])], axis=1)

    def cells_from_points(self, points: ArrayLike) -> NDArray[np.int64]:
        """Cells containing world points.

        Parameters
        ----------
        points : (N, 2) array_like of float
            (x, y) per point, metres, world frame.

        Returns
        -------
        (N, 2) ndarray of int64
            (row, col) of the cell containing each point (may lie outside the grid).
        """
        xy = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        rows = np.floor((xy[:, 1] - self.origin_y) / self.resolution)
        cols = np.floor((xy[:, 0] - self.origin_x) / self.resolution)
        return np.stack([rows, cols], axis=1).astype(np.int64)

    def cell_from_point(self, x: float, y: float) -> tuple[int, int]:
        """(row, col) of the cell containing the point (may lie outside the grid)."""
        return (
            math.floor((y - self.origin_y) / self.resolution),
            math.floor((x - self.origin_x) / self.resolution),
        )

    def point_from_cell(self, row: int, col: int) -> tuple[float, float]:
        """World (x, y) of the centre of cell (row, col)."""
        return (
            self.origin_x + (col + 0.5) * self.resolution,
            self.origin_y + (row + 0.5) * self.resolution,
        )

    def contains(self, row: int, col: int) -> bool:
        return 0 <= row < self.rows and 0 <= col < self.cols

    def lookup(
        self,
        values: NDArray[np.bool_],
        x: NDArray[np.float64],
        y: NDArray[np.float64],
        *,
        outside: bool,
    ) -> NDArray[np.bool_]:
        """The values (rows, cols) of the cells containing world points (x, y), ``outside``
        for points off the grid."""
        r = np.floor((y - self.origin_y) / self.resolution).astype(np.int64)
        c = np.floor((x - self.origin_x) / self.resolution).astype(np.int64)
        inside = (r >= 0) & (r < self.rows) & (c >= 0) & (c < self.cols)
        out = np.full(np.shape(x), outside, dtype=bool)
        out[inside] = values[r[inside], c[inside]]
        return out
