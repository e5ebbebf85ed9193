"""Wall orientation and the wall term of the localization objective ([Thr98] section 2.3).

Straight lines in a scan, the building's wall direction, and the wall term.

Most indoor walls are parallel or orthogonal. Lines through the end points of five or more
adjacent readings give wall directions in the robot frame; at the start of mapping their
dominant direction modulo 90 degrees is the global wall direction theta_wall. Later, a line
seen at angle psi from the robot at heading theta is off by
``Delta = (theta + psi - theta_wall)`` folded into [-45, 45) degrees, and
``phi(Delta) = (|Delta| - 15 deg)^2`` for ``|Delta| <= 15 deg`` (0 beyond) rewards headings that
make walls parallel or orthogonal ([Thr98]); the tracker's default is a Gaussian reward of the
same sign, whose quadratic top weighs the lines against the odometry (:func:`wall_term`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "WallFrame",
    "fold",
    "scan_lines",
    "scan_lines_block",
    "wall_direction",
    "wall_heading",
    "wall_term",
]

_QUARTER = math.pi / 2
_WINDOW = math.radians(15.0)

# Lines farther than this from the wall directions are not walls of the grid (furniture, a
# skewed wall, a corner's two sides in one window) and say nothing about the heading.
HEADING_WINDOW = math.radians(5.0)


def fold(angle: NDArray[np.float64] | float) -> NDArray[np.float64]:
    """Fold angles into [-45, 45) degrees: directions modulo 90 degrees.

    Parameters
    ----------
    angle : float or ndarray of float64
        Angles, radians, any shape.

    Returns
    -------
    ndarray of float64
        The angles modulo pi/2, radians in [-pi/4, pi/4), with the shape of `angle`.
    """
    return np.asarray((np.asarray(angle) + _QUARTER / 2) % _QUARTER - _QUARTER / 2)


def scan_lines(
    ranges: NDArray[np.float32],
    angles: NDArray[np.float64],
    *,
    max_range: float,
    window: int = 5,
    max_rms: float = 0.05,
    min_length: float = 0.5,
) -> NDArray[np.float64]:
    """Find the directions of straight lines in a scan ([Thr98] section 2.3).

    A line runs through the end points of ``window`` adjacent valid readings where the points
    lie within ``max_rms`` metres of their fitted line and span ``min_length``.

    Parameters
    ----------
    ranges : (B,) ndarray of float32
        One scan, metres; NaN for an invalid reading, ``max_range`` or +inf (REP 117's no
        return) for no echo: neither ends a line.
    angles : (B,) ndarray of float64
        Direction of each beam, radians, robot frame, in scan order.
    max_range : float
        The sensor's maximum range, metres; readings there or beyond (+inf too) are no echo.
    window : int
        Adjacent readings per line.
    max_rms : float
        Largest RMS distance of the end points from their line, metres.
    min_length : float
        Shortest span of the end points along their line, metres.

    Returns
    -------
    (L,) ndarray of float64
        Direction of each line found, radians, robot frame, folded modulo 180 degrees into
        [-90, 90) degrees.
    """
    block = np.asarray(ranges)[None]
    return scan_lines_block(
        block, angles, max_range=max_range, window=window, max_rms=max_rms, min_length=min_length
    )[0]


def scan_lines_block(
    ranges: NDArray[np.float32],
    angles: NDArray[np.float64],
    *,
    max_range: float,
    window: int = 5,
    max_rms: float = 0.05,
    min_length: float = 0.5,
) -> list[NDArray[np.float64]]:
    """:func:`scan_lines` of every scan of a block at once (the same lines, to the bit).

    Parameters
    ----------
    ranges : (N, B) ndarray of float32
        N scans of the same beams.
    angles, max_range, window, max_rms, min_length
        As :func:`scan_lines`.

    Returns
    -------
    list of (L,) ndarray of float64
        Each scan's line directions, as :func:`scan_lines` returns them.
    """
    r = np.asarray(ranges, dtype=np.float64)
    if r.shape[1] < window:
        return [np.zeros(0, dtype=np.float64) for _ in range(len(r))]
    ok = np.isfinite(r) & (r < max_range - 1e-6)
    r = np.where(ok, r, 0.0)
    # Every window of adjacent readings at once: the 2 x 2 covariance of its end points in
    # closed form, its eigenvalues and the direction of the larger one.
    view = np.lib.stride_tricks.sliding_window_view
    px, py = view(r * np.cos(angles), window, axis=1), view(r * np.sin(angles), window, axis=1)
    dx = px - px.mean(axis=2, keepdims=True)
    dy = py - py.mean(axis=2, keepdims=True)
    sxx, syy, sxy = (dx * dx).mean(axis=2), (dy * dy).mean(axis=2), (dx * dy).mean(axis=2)
    mid, rad = (sxx + syy) / 2, np.hypot((sxx - syy) / 2, sxy)
    small, large = np.maximum(mid - rad, 0.0), np.maximum(mid + rad, 0.0)
    keep = (
        view(ok, window, axis=1).all(axis=2)
        & (np.sqrt(small) <= max_rms)
        & (2.0 * np.sqrt(3.0 * large) >= min_length)
    )
    direction = 0.5 * np.arctan2(2 * sxy[keep], (sxx - syy)[keep])
    folded = np.asarray((direction + math.pi / 2) % math.pi - math.pi / 2, dtype=np.float64)
    return np.split(folded, np.cumsum(keep.sum(axis=1))[:-1])


def wall_direction(line_angles_world: NDArray[np.float64], *, median: bool = False) -> float | None:
    """Estimate the dominant wall direction modulo 90 degrees ([Thr98] section 2.3).

    The circular mean of four times the angles, then the mean again over the lines within 15
    degrees of it (the window of phi), so that stray lines do not tilt it.

    Parameters
    ----------
    line_angles_world : (L,) ndarray of float64
        Line directions, radians, world frame.
    median : bool
        Refine with the median instead of the mean. For the laser's precise lines: the few
        windows that span a corner tilt the mean (loop, first 25 scans at the true poses: mean
        -0.14 degrees, median 0.001).

    Returns
    -------
    float or None
        theta_wall, radians in [-45, 45) degrees; None when there are no lines or their
        directions cancel out.
    """
    a = np.asarray(line_angles_world, dtype=np.float64)
    if len(a) == 0:
        return None
    c, s = np.cos(4 * a).sum(), np.sin(4 * a).sum()
    if math.hypot(c, s) < 1e-9:
        return None
    first = math.atan2(s, c) / 4.0
    near = a[np.abs(fold(a - first)) <= _WINDOW]
    if len(near):
        first += float(np.median(fold(near - first)) if median else np.mean(fold(near - first)))
    return float(fold(first))


class WallFrame:
    """The wall direction in the start's frame, from every scan's lines placed by odometry.

    The wall direction is only known in the frame of the start, where the heading is exact;
    a tracker that measures it from its own tracked headings confirms whatever it first
    believed, since those headings are held to it by the wall term. So the lines are placed
    at the odometry's heading instead, which the tracker does not touch. A line seen at scan
    k then lies at ``z = W + e_k + v`` (modulo 90 degrees): ``W`` the wall direction in the
    start's frame, ``e_k`` the odometry's heading error (a random walk from 0 at the start,
    its variance growing with the travel and the turning) and ``v`` the line's own scatter.
    A Kalman filter over the two states ``(W, W + e_k)`` gives the best linear estimate of
    ``W`` from all lines so far: early lines weigh most, and the estimate settles once the
    odometry's drift outgrows what new lines add. Written here because it is a two-state
    filter in closed form (ten lines), which no library call would make shorter.

    Parameters
    ----------
    reference : float
        A first estimate of the wall direction, radians (the states are kept relative to it).
    line_sigma : float
        Scatter of one line's direction about the walls, radians.
    drift : tuple of (float, float)
        The odometry's heading random walk: standard deviation per square-root metre of
        travel and per square-root radian of turning, radians.
    prior : float
        Standard deviation of ``reference``, radians.
    window : float
        Lines farther than this from the current wall direction (plus the odometry's error)
        are not walls of the grid and are left out, radians.
    """

    def __init__(
        self,
        reference: float,
        *,
        line_sigma: float,
        drift: tuple[float, float],
        prior: float = math.radians(10.0),
        window: float = HEADING_WINDOW,
    ) -> None:
        self.reference, self.line_var, self.drift = reference, line_sigma**2, drift
        self.window = window
        # The states (W, W + e_k) relative to the reference and their covariance, as plain
        # floats: a scan's update is a few multiplications, cheaper than numpy's 2 x 2 calls.
        self.x0 = self.x1 = 0.0
        self.p00 = self.p01 = self.p11 = prior**2
        self.lines = 0

    def predict(self, travel: float, turn: float) -> None:
        """Let the odometry's heading error grow by one step of ``travel`` m and ``turn`` rad."""
        a, b = self.drift
        self.p11 += a * a * abs(travel) + b * b * abs(turn)

    def update(self, directions: NDArray[np.float64]) -> None:
        """Take in one scan's lines, their directions placed at the odometry's heading (rad)."""
        for z in np.asarray(directions, dtype=np.float64).tolist():
            y = (z - self.reference - self.x1 + _QUARTER / 2) % _QUARTER - _QUARTER / 2
            if abs(y) > self.window:
                continue
            s = self.p11 + self.line_var
            k0, k1 = self.p01 / s, self.p11 / s
            self.x0 += k0 * y
            self.x1 += k1 * y
            p00, p01, p11 = self.p00, self.p01, self.p11
            self.p00, self.p01, self.p11 = p00 - k0 * p01, p01 - k0 * p11, p11 - k1 * p11
            self.lines += 1

    @property
    def direction(self) -> float:
        """The wall direction in the start's frame, radians in [-45, 45) degrees."""
        return float(fold(self.reference + self.x0))

    @property
    def sigma(self) -> float:
        """Standard deviation of :attr:`direction`, radians."""
        return math.sqrt(max(self.p00, 0.0))


def wall_heading(
    theta: float,
    line_angles: NDArray[np.float64],
    theta_wall: float,
    *,
    window: float = HEADING_WINDOW,
    min_lines: int = 3,
) -> tuple[float, int] | None:
    """Return the heading that lines the scan's lines up with the walls, and the lines used.

    The heading is ``theta - median(Delta)`` over the lines whose ``Delta = theta + psi -
    theta_wall`` (folded into [-45, 45) degrees) lies within ``window``; it does not depend on
    ``theta`` as long as ``theta`` is within ``window`` of the truth. The median, because the
    windows spanning a corner or a door jamb give stray directions.

    Parameters
    ----------
    theta : float
        The predicted heading, radians, world frame.
    line_angles : (L,) ndarray of float64
        Directions psi of the scan's lines, radians, robot frame.
    theta_wall : float
        The wall direction, radians, world frame.
    window : float
        Largest ``|Delta|`` of a line that counts, radians.
    min_lines : int
        Fewest lines that give a heading.

    Returns
    -------
    (float, int) or None
        The heading (radians, ``theta``'s branch) and the number of lines within the window;
        None when fewer than ``min_lines`` are.
    """
    delta = fold(theta + np.asarray(line_angles) - theta_wall)
    near = delta[np.abs(delta) <= window]
    if len(near) < min_lines:
        return None
    return theta - float(np.median(near)), len(near)


def wall_term(
    theta: float,
    line_angles: NDArray[np.float64],
    theta_wall: float,
    scale: float | None = None,
) -> tuple[float, float]:
    """Sum the wall reward over the lines at heading ``theta``, with its derivative in theta.

    ``Delta = theta + psi - theta_wall`` folded into [-45, 45) degrees. With ``scale`` None,
    the paper's ``phi(Delta) = (|Delta| - 15 deg)^2`` for ``|Delta| <= 15 deg``, 0 beyond
    ([Thr98] section 2.3). Its slope does not fall as ``Delta`` shrinks (a cusp at 0), so the
    search turns the heading until one line lies exactly on the walls whenever that is within
    a few degrees, and the heading jumps with each scan's line scatter. With a ``scale`` s,
    the Gaussian reward ``s^2 exp(-Delta^2 / (2 s^2))``: near the walls it is
    ``s^2 - Delta^2 / 2``, a line's quadratic log-likelihood, so that the search weighs the
    lines against the odometry's prediction as a Kalman update would; lines several s off
    (furniture, a corner) fade out.

    Parameters
    ----------
    theta : float
        The robot's heading, radians, world frame.
    line_angles : (L,) ndarray of float64
        Directions psi of the lines seen, radians, robot frame.
    theta_wall : float
        The wall direction, radians, world frame (as :func:`wall_direction` gives it).
    scale : float, optional
        The Gaussian reward's standard deviation, radians; None for the paper's phi.

    Returns
    -------
    value : float
        Sum of the reward over the lines, radians squared.
    grad : float
        Its derivative in ``theta``, radians.
    """
    delta = fold(theta + np.asarray(line_angles) - theta_wall)
    if scale is not None:
        e = np.exp(-0.5 * (delta / scale) ** 2)
        return float((scale**2 * e).sum()), float((-delta * e).sum())
    inside = np.abs(delta) <= _WINDOW
    gap = np.abs(delta[inside]) - _WINDOW
    value = float((gap**2).sum())
    grad = float((2.0 * gap * np.sign(delta[inside])).sum())
    return value, grad
