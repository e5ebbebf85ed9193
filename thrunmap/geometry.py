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

from .errors import GridError, ThrunmapError

_A = TypeVar("_A", float, NDArray[np.float64])
_T = TypeVar("_T", bound=np.generic)

__all__ = [
    "MAX_GRID_CELLS",
    "MIN_MAP_RESOLUTION",
    "GridSpec",
    "Pose",
    "check_grid_cells",
    "quaternion_from_yaw",
    "wrap_angle",
    "yaw_from_quaternion",
]


MAX_GRID_CELLS = 200_000_000
"""The most cells a grid may have: 2e8.

That is a 1.4 km square at 0.1 m or a 700 m square at 5 cm, beyond any building a robot maps;
its log-odds alone take 1.6 GB, which a workstation still allocates. A grid asked for beyond it
(an extent or a resolution typed wrong, a damaged file) is refused before anything is allocated.
"""

MIN_MAP_RESOLUTION = 1e-3
"""The finest cell size a map file or image may declare, metres (one millimetre).

Every map stage works in metres (region areas, passage widths, spur lengths); at a finer
resolution those turn into absurd cell counts, so a smaller value is a mistake in the file or
the option.
"""


def check_grid_cells(
    rows: float, cols: float, what: str, fix: str, error: type[ThrunmapError] = GridError
) -> None:
    """Refuse a grid of more than :data:`MAX_GRID_CELLS` cells before it is allocated.

    Parameters
    ----------
    rows, cols : float
        The grid's shape (may be non-integral or infinite estimates).
    what : str
        What asks for the grid, for the message (e.g. "The grid over 20 x 20 m at 1e-09 m").
    fix : str
        What to do, for the message (e.g. "coarsen --resolution or narrow --extent").
    error : type of ThrunmapError
        The error to raise (a file reader raises its own).

    Raises
    ------
    GridError
        (or ``error``) When ``rows * cols`` exceeds :data:`MAX_GRID_CELLS` (or is not finite).
    """
    cells = float(rows) * float(cols)
    if not math.isfinite(cells) or cells > MAX_GRID_CELLS:
        raise error(
            f"{what} needs {cells:.3g} cells, more than the limit of {MAX_GRID_CELLS:.0e}; {fix}."
        )


def wrap_angle(a: _A) -> _A:
    """Wrap an angle or an array of angles into [-pi, pi).

    Parameters
    ----------
    a : float or ndarray of float64
        Angle or angles, radians, any shape.

    Returns
    -------
    float or ndarray of float64
        The same angles in [-pi, pi), radians, with the shape of `a`.
    """
    return (a + math.pi) % (2 * math.pi) - math.pi


def yaw_from_quaternion(qx: float, qy: float, qz: float, qw: float) -> float:
    """Return the heading (rotation about z) of a unit quaternion.

    Parameters
    ----------
    qx, qy, qz, qw : float
        The quaternion's components (x, y, z, w), unit norm.

    Returns
    -------
    float
        The yaw, radians in [-pi, pi].
    """
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def quaternion_from_yaw(yaw: float) -> tuple[float, float, float, float]:
    """Return the unit quaternion of a rotation by ``yaw`` about z.

    Parameters
    ----------
    yaw : float
        Rotation about z, radians.

    Returns
    -------
    tuple of 4 float
        The quaternion (x, y, z, w), unit norm.
    """
    return (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))


@dataclass(frozen=True, slots=True)
class Pose:
    """A planar pose: position in metres and heading in radians.

    The frame is given by context: the world (``map``) frame for robot poses, a parent pose's
    frame for relative ones.

    Attributes
    ----------
    x, y : float
        Position, metres.
    theta : float
        Heading, radians counter-clockwise from +x.
    """

    x: float
    y: float
    theta: float

    def compose(self, other: Pose) -> Pose:
        """Compose two poses: ``self ⊕ other``.

        Parameters
        ----------
        other : Pose
            A pose given in this pose's frame, metres and radians.

        Returns
        -------
        Pose
            ``other`` in this pose's parent frame, heading wrapped into [-pi, pi).
        """
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            float(wrap_angle(self.theta + other.theta)),
        )

    def inverse(self) -> Pose:
        """Return the pose that undoes this one.

        ``p.compose(p.inverse())`` is the identity.

        Returns
        -------
        Pose
            The parent frame's origin seen from this pose, metres and radians.
        """
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose(
            -c * self.x - s * self.y, s * self.x - c * self.y, float(wrap_angle(-self.theta))
        )

    def relative_to(self, base: Pose) -> Pose:
        """Express this pose in ``base``'s frame.

        Parameters
        ----------
        base : Pose
            A pose in the same frame as this one, metres and radians.

        Returns
        -------
        Pose
            This pose relative to ``base``: ``base.compose(result) == self``.
        """
        return base.inverse().compose(self)


@dataclass(frozen=True, slots=True)
class GridSpec:
    """Geometry of a regular grid in the world frame.

    Cells are indexed (row, col); row 0 is the lowest y, column 0 the lowest x, and cell
    (r, c) covers ``[x0 + c*res, x0 + (c+1)*res) x [y0 + r*res, y0 + (r+1)*res)``.

    Attributes
    ----------
    resolution : float
        Cell size, metres per cell; finite and above 0.
    origin_x, origin_y : float
        Lower-left corner of cell (0, 0), metres, world frame; finite.
    rows, cols : int
        Shape of the grid; at most :data:`MAX_GRID_CELLS` cells.

    Raises
    ------
    GridError
        When the resolution or the origin is not finite, the resolution not above 0, the
        shape negative, or the grid larger than :data:`MAX_GRID_CELLS` cells.
    """

    resolution: float
    origin_x: float
    origin_y: float
    rows: int
    cols: int

    def __post_init__(self) -> None:
        """Check the geometry, so that no invalid or unallocatable grid exists."""
        if not (math.isfinite(self.resolution) and self.resolution > 0.0):
            raise GridError(
                f"A grid's resolution must be a finite number of metres above 0, got "
                f"{self.resolution!r}."
            )
        if not (math.isfinite(self.origin_x) and math.isfinite(self.origin_y)):
            raise GridError(
                f"A grid's origin must be finite, got ({self.origin_x!r}, {self.origin_y!r})."
            )
        if self.rows < 0 or self.cols < 0:
            raise GridError(f"A grid's shape must not be negative, got {self.rows} x {self.cols}.")
        check_grid_cells(
            self.rows,
            self.cols,
            f"A grid of {self.rows} x {self.cols} cells at {self.resolution:g} m",
            "coarsen --resolution or narrow --extent",
        )

    @property
    def shape(self) -> tuple[int, int]:
        """Shape (rows, cols) of the grid, as numpy arrays over it have."""
        return (self.rows, self.cols)

    @classmethod
    def covering(
        cls, xmin: float, ymin: float, xmax: float, ymax: float, resolution: float
    ) -> GridSpec:
        """Return the smallest grid at ``resolution`` covering a box, origin on its corner.

        Parameters
        ----------
        xmin, ymin, xmax, ymax : float
            The box's lower-left and upper-right corners, metres, world frame.
        resolution : float
            Cell size, metres.

        Returns
        -------
        GridSpec
            A grid of at least one row and one column with origin (xmin, ymin).

        Raises
        ------
        GridError
            When a corner or the resolution is not finite, the resolution not above 0, or the
            grid would have more than :data:`MAX_GRID_CELLS` cells (checked before any size
            is rounded, so that no huge number is ever formed).
        """
        if not all(math.isfinite(v) for v in (xmin, ymin, xmax, ymax)):
            raise GridError(
                f"The grid's extent ({xmin:g}, {ymin:g}) .. ({xmax:g}, {ymax:g}) m is not finite; "
                "give a finite --extent or check the poses."
            )
        if not (math.isfinite(resolution) and resolution > 0.0):
            raise GridError(
                f"A grid's resolution must be a finite number of metres above 0, got "
                f"{resolution!r}."
            )
        width, height = xmax - xmin, ymax - ymin
        check_grid_cells(
            max(1.0, width / resolution),
            max(1.0, height / resolution),
            f"The grid over {width:g} x {height:g} m at {resolution:g} m",
            "coarsen --resolution or narrow --extent",
        )
        cols = max(1, math.ceil(width / resolution - 1e-9))
        rows = max(1, math.ceil(height / resolution - 1e-9))
        return cls(resolution, xmin, ymin, rows, cols)

    def xs_of_cols(self, cols: ArrayLike) -> NDArray[np.float64]:
        """Return the world x of the centres of columns.

        Parameters
        ----------
        cols : array_like of int
            Column indices, any shape; columns off the grid are allowed.

        Returns
        -------
        ndarray of float64
            x of each column's centre, metres, world frame, with the shape of `cols`.
        """
        return self.origin_x + (np.asarray(cols) + 0.5) * self.resolution

    def ys_of_rows(self, rows: ArrayLike) -> NDArray[np.float64]:
        """Return the world y of the centres of rows.

        Parameters
        ----------
        rows : array_like of int
            Row indices, any shape; rows off the grid are allowed.

        Returns
        -------
        ndarray of float64
            y of each row's centre, metres, world frame, with the shape of `rows`.
        """
        return self.origin_y + (np.asarray(rows) + 0.5) * self.resolution

    def cell_centres(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Return the world coordinates of every cell centre.

        Returns
        -------
        xs, ys : (rows, cols) ndarray of float64
            x and y of each cell's centre, metres, world frame.
        """
        return np.meshgrid(
            self.xs_of_cols(np.arange(self.cols)), self.ys_of_rows(np.arange(self.rows))
        )

    def points_from_cells(self, cells: ArrayLike) -> NDArray[np.float64]:
        """Return the world points of cell centres.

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
        """Return the cells containing world points.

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
        """Return the cell containing a world point.

        Parameters
        ----------
        x, y : float
            The point, metres, world frame.

        Returns
        -------
        row, col : int
            The cell containing the point; it may lie outside the grid.
        """
        return (
            math.floor((y - self.origin_y) / self.resolution),
            math.floor((x - self.origin_x) / self.resolution),
        )

    def point_from_cell(self, row: int, col: int) -> tuple[float, float]:
        """Return the world point at the centre of a cell.

        Parameters
        ----------
        row, col : int
            The cell; cells off the grid are allowed.

        Returns
        -------
        x, y : float
            The cell's centre, metres, world frame.
        """
        return (
            self.origin_x + (col + 0.5) * self.resolution,
            self.origin_y + (row + 0.5) * self.resolution,
        )

    def contains(self, row: int, col: int) -> bool:
        """Tell whether a cell lies on the grid.

        Parameters
        ----------
        row, col : int
            The cell.

        Returns
        -------
        bool
            True when ``0 <= row < rows`` and ``0 <= col < cols``.
        """
        return 0 <= row < self.rows and 0 <= col < self.cols

    def lookup(
        self,
        values: NDArray[_T],
        x: NDArray[np.float64],
        y: NDArray[np.float64],
        *,
        outside: bool | float,
    ) -> NDArray[_T]:
        """Look up the values of the cells containing world points.

        Parameters
        ----------
        values : (rows, cols) ndarray
            One value per cell of this grid (bool or numbers).
        x, y : ndarray of float64
            The points, metres, world frame; any shape, the same for both.
        outside : bool or float
            The value for points off the grid.

        Returns
        -------
        ndarray
            The value of the cell containing each point, with the shape of `x` and the
            dtype of `values`.
        """
        r = np.floor((y - self.origin_y) / self.resolution).astype(np.int64)
        c = np.floor((x - self.origin_x) / self.resolution).astype(np.int64)
        inside = (r >= 0) & (r < self.rows) & (c >= 0) & (c < self.cols)
        out = np.full(np.shape(x), outside, dtype=values.dtype)
        out[inside] = values[r[inside], c[inside]]
        return out
