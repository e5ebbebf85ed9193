"""The simulated robot: differential-drive kinematics and wheel-encoder odometry with error.

The true motion is integrated exactly (arcs). Odometry sees each wheel's travel through its
encoder with a systematic scale error per wheel and random noise whose variance grows with the
distance the wheel rolled (more on slippery floor patches); it integrates those with the
nominal wheel base, which differs from the true one by a systematic factor. So dead reckoning
drifts both systematically and randomly, in translation and rotation.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..geometry import Pose, wrap_angle

__all__ = ["DriveLimits", "Odometer", "OdometryModel", "integrate_arc"]


@dataclass(frozen=True)
class DriveLimits:
    """Speed and acceleration limits of the base (B21 class).

    Attributes
    ----------
    max_speed : float
        Forward speed limit, m/s.
    max_turn_rate : float
        Turn rate limit, rad/s.
    max_accel : float
        Forward acceleration limit, m/s^2.
    max_turn_accel : float
        Angular acceleration limit, rad/s^2.
    wheel_base : float
        Distance between the wheels, metres.
    """

    max_speed: float = 0.9
    max_turn_rate: float = 1.2
    max_accel: float = 0.8
    max_turn_accel: float = 2.5
    wheel_base: float = 0.5


@dataclass(frozen=True)
class OdometryModel:
    """Wheel-encoder error model.

    ``scale_left`` / ``scale_right``: systematic relative error of each encoder's distance
    (wheel-radius error); ``base_error``: relative error of the nominal wheel base used to turn
    wheel travel into rotation; ``sigma``: random error, metres per sqrt(metre) of wheel travel,
    independent per wheel and per step; multiplied by the floor's slip factor.
    ``scaled(f)`` multiplies every error by ``f`` (0 gives perfect odometry).

    Attributes
    ----------
    scale_left, scale_right : float
        Systematic relative error of each encoder's distance.
    base_error : float
        Relative error of the nominal wheel base.
    sigma : float
        Random error, metres per sqrt(metre) of wheel travel.
    """

    scale_left: float = 0.0001
    scale_right: float = -0.0001
    base_error: float = 0.003
    sigma: float = 0.005

    def scaled(self, factor: float) -> OdometryModel:
        """Return the model with every error multiplied by ``factor`` (0: perfect odometry).

        Parameters
        ----------
        factor : float
            Factor on all four errors.

        Returns
        -------
        OdometryModel
            The scaled model.
        """
        return OdometryModel(
            self.scale_left * factor,
            self.scale_right * factor,
            self.base_error * factor,
            self.sigma * factor,
        )

    def as_dict(self) -> dict[str, float]:
        """Return the parameters as a dict, field name to value."""
        return asdict(self)


def integrate_arc(pose: Pose, ds: float, dtheta: float) -> Pose:
    """Move along an arc of length ``ds`` metres turning ``dtheta`` radians, exactly.

    Parameters
    ----------
    pose : Pose
        The start pose, metres and radians.
    ds : float
        Length of the arc, metres (negative backwards).
    dtheta : float
        Change of heading, radians.

    Returns
    -------
    Pose
        The end pose in the frame of ``pose``'s parent, heading wrapped into [-pi, pi).
    """
    if abs(dtheta) < 1e-9:
        mid = pose.theta + dtheta / 2
        return Pose(
            pose.x + ds * math.cos(mid),
            pose.y + ds * math.sin(mid),
            float(wrap_angle(pose.theta + dtheta)),
        )
    r = ds / dtheta
    th1 = pose.theta + dtheta
    return Pose(
        pose.x + r * (math.sin(th1) - math.sin(pose.theta)),
        pose.y - r * (math.cos(th1) - math.cos(pose.theta)),
        float(wrap_angle(th1)),
    )


class Odometer:
    """Dead reckoning from noisy wheel encoders, in the ``odom`` frame (starts at the origin).

    Parameters
    ----------
    model : OdometryModel
        The encoders' errors.
    limits : DriveLimits
        The base; its ``wheel_base`` splits motion into wheel travel.
    rng : numpy.random.Generator
        Source of the random error.

    Attributes
    ----------
    pose : Pose
        The dead-reckoned pose, ``odom`` frame, metres and radians.
    distance : float
        True distance travelled so far, metres.
    """

    def __init__(self, model: OdometryModel, limits: DriveLimits, rng: np.random.Generator) -> None:
        self.model, self.limits, self.rng = model, limits, rng
        self.pose = Pose(0.0, 0.0, 0.0)
        self.distance = 0.0

    def step(self, ds: float, dtheta: float, slip: float = 1.0) -> tuple[float, float]:
        """Feed one true motion increment; return the measured (ds, dtheta) it integrated.

        Parameters
        ----------
        ds : float
            True forward travel, metres.
        dtheta : float
            True change of heading, radians.
        slip : float
            Factor on the random error (the floor's slip at the robot).

        Returns
        -------
        ds : float
            Measured forward travel, metres.
        dtheta : float
            Measured change of heading, radians.
        """
        b = self.limits.wheel_base
        left = ds - dtheta * b / 2
        right = ds + dtheta * b / 2
        m = self.model
        sig = m.sigma * slip
        noise = self.rng.normal(0.0, 1.0, 2) * sig
        left_m = left * (1 + m.scale_left) + noise[0] * math.sqrt(abs(left))
        right_m = right * (1 + m.scale_right) + noise[1] * math.sqrt(abs(right))
        ds_m = (left_m + right_m) / 2
        dth_m = (right_m - left_m) / (b * (1 + m.base_error))
        self.pose = integrate_arc(self.pose, ds_m, dth_m)
        self.distance += abs(ds)
        return ds_m, dth_m
