"""The robot-centred local grid and the interface of every sensor interpretation.

A sensor interpretation ([Thr98] section 2.1) turns one scan into a robot-centred local grid of
P(occupied) in configuration space (a cell is occupied when the robot's centre cannot stand
there), 0.5 where the scan says nothing. :class:`LocalGrid` lays out that grid,
:class:`Interpreter` is the interface the learned network (:mod:`thrunmap.sensing.network`),
the classic inverse sonar model (:mod:`thrunmap.sensing.classic`) and the laser beam model
(:mod:`thrunmap.sensing.laser`) share, and :func:`check_ranges` is their common check of the
scans they are given.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ..errors import ModelError

__all__ = ["Interpreter", "LocalGrid", "check_ranges"]


@dataclass(frozen=True)
class LocalGrid:
    """A square robot-centred grid in the robot frame (x ahead, y left).

    ``size`` cells a side at ``resolution`` m, the robot at the centre of the middle cell,
    covering ``max_range``. ``in_range`` marks the cells whose centre lies within ``max_range``
    of the robot; ``x``, ``y``, ``distance`` and ``bearing`` are those cells' centres, flattened
    in row-major order of ``in_range``.

    Attributes
    ----------
    resolution : float
        Cell size, metres.
    max_range : float
        Radius covered, metres.
    size : int
        Cells a side, ``2 * ceil(max_range / resolution) + 1`` (set from the two above).
    in_range : (size, size) ndarray of bool
        Cells whose centre lies within ``max_range``; rows are y, columns x, robot frame.
    x, y : (C,) ndarray of float64
        Centres of the C in-range cells, metres, robot frame.
    distance : (C,) ndarray of float64
        Distance of each in-range cell's centre from the robot, metres.
    bearing : (C,) ndarray of float64
        Direction of each in-range cell's centre from the heading, radians in [0, 2 pi).
    """

    resolution: float
    max_range: float
    size: int = field(init=False)
    in_range: NDArray[np.bool_] = field(init=False, repr=False)
    x: NDArray[np.float64] = field(init=False, repr=False)
    y: NDArray[np.float64] = field(init=False, repr=False)
    distance: NDArray[np.float64] = field(init=False, repr=False)
    bearing: NDArray[np.float64] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        """Lay out the cells and the centres of those within ``max_range``."""
        half = math.ceil(self.max_range / self.resolution)
        size = 2 * half + 1
        offsets = (np.arange(size) - half) * self.resolution
        xs, ys = np.meshgrid(offsets, offsets)  # rows are y, columns x
        d = np.hypot(xs, ys)
        mask = d <= self.max_range
        object.__setattr__(self, "size", size)
        object.__setattr__(self, "in_range", mask)
        object.__setattr__(self, "x", xs[mask])
        object.__setattr__(self, "y", ys[mask])
        object.__setattr__(self, "distance", d[mask])
        object.__setattr__(self, "bearing", np.mod(np.arctan2(ys[mask], xs[mask]), 2 * math.pi))

    @property
    def half(self) -> int:
        """Cells from the middle cell to an edge, ``size // 2``."""
        return self.size // 2

    def unflatten(self, values: NDArray[np.float32]) -> NDArray[np.float32]:
        """Spread values over the in-range cells into full local grids.

        Parameters
        ----------
        values : (B, C) ndarray of float32
            One value per in-range cell (the order of :attr:`x`), per scan.

        Returns
        -------
        (B, size, size) ndarray of float32
            The local grids, robot frame (rows y, columns x), 0.5 outside the range.
        """
        out = np.full((values.shape[0], self.size, self.size), 0.5, dtype=np.float32)
        out[:, self.in_range] = values
        return out


class Interpreter(Protocol):
    """Turns scans of ranges into robot-centred local grids of P(occupied).

    The interface of every sensor interpretation ([Thr98] section 2.1).

    Attributes
    ----------
    grid : LocalGrid
        The local grid the interpretations are given on.
    """

    grid: LocalGrid

    def local_maps(self, ranges: NDArray[np.float32]) -> NDArray[np.float32]:
        """Interpret scans as local grids of P(occupied).

        Parameters
        ----------
        ranges : (B, beams) ndarray of float32
            B scans, metres; NaN for an invalid reading.

        Returns
        -------
        (B, size, size) ndarray of float32
            P(occupied) in configuration space on :attr:`grid`, robot frame, 0.5 where the
            scan says nothing.
        """
        ...


def check_ranges(ranges: NDArray[Any], beams: int, what: str) -> NDArray[np.float32]:
    """Return scans as a (B, beams) float32 array, checking their beam count.

    The shared boundary check of every interpreter's ``local_maps``: a single scan of shape
    ``(beams,)`` becomes a batch of one, and anything that is not ``(B, beams)`` raises
    :class:`~thrunmap.errors.ModelError` naming ``what`` and the shape it got.

    Parameters
    ----------
    ranges : (B, beams) or (beams,) array_like of float
        Scans, metres; NaN for an invalid reading.
    beams : int
        Beams per scan the interpreter expects.
    what : str
        The interpreter, for the message (e.g. ``"The laser beam model"``).

    Returns
    -------
    (B, beams) ndarray of float32
        The scans.

    Raises
    ------
    ModelError
        The scans do not have ``beams`` beams.
    """
    r = np.asarray(ranges, dtype=np.float32)
    if r.ndim == 1:
        r = r[None, :]
    if r.ndim != 2 or r.shape[1] != beams:
        raise ModelError(f"{what} expects scans of {beams} beams, got shape {tuple(r.shape)}.")
    return r
