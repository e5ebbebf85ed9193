"""Simulated sonar ring and laser range finder.

The sonar follows the paper's footnote 2 ([Thr98] section 2.1): only the main cone, approximated
by a few rays; per ray one of three outcomes (a random short value, the correct distance, a random
large value) with probabilities that depend on the angle of incidence; the sensor reports the
first echo, the minimum over its rays. Side lobes, multiple bounces, cross-talk and temporal
correlation are not modelled. docs/simulator.md lists the parameters and the resulting outcome
frequencies.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import cast

import numpy as np
from numpy.typing import NDArray

from ..geometry import Pose
from .raycast import cast_rays
from .world import Obstacles

__all__ = ["LaserModel", "SonarModel", "simulate_laser", "simulate_sonar", "sonar_true_ranges"]


@dataclass(frozen=True)
class SonarModel:
    """A ring of ultrasonic transducers and its noise model.

    Transducer ``i`` points at ``i * 2*pi/count`` radians from the robot's heading and sits
    ``ring_radius`` m from the centre; ranges are reported from the ring centre, and
    ``max_range`` (also from the centre) means "no echo".

    Per ray, with incidence angle ``a`` (between the ray and the surface normal):
    ``p_long(a) = p_long_min + (p_long_max - p_long_min) * sigmoid((a - critical_deg) / width_deg)``
    (specular reflection: the echo misses the transducer), ``p_short`` (a spurious early echo:
    cross-talk, noise), and the rest is the correct distance plus Gaussian noise ``sigma``.
    A long outcome is "no echo" with probability ``p_no_echo`` and otherwise uniform between the
    true distance and ``max_range``.

    Attributes
    ----------
    count : int
        Number of transducers, 16 or 24.
    ring_radius : float
        Distance of each transducer from the robot centre, metres.
    cone_deg : float
        Opening of the main cone, degrees.
    rays : int
        Rays per cone, spread evenly over it.
    max_range, min_range : float
        Range limits from the ring centre, metres; ``max_range`` means no echo.
    sigma : float
        Standard deviation of the noise on a correct distance, metres.
    p_short : float
        Probability of a spurious early echo per ray.
    p_long_min, p_long_max : float
        Probability of a long outcome at head-on and at grazing incidence.
    critical_deg, width_deg : float
        Centre and width of the sigmoid in the incidence angle, degrees.
    p_no_echo : float
        Probability that a long outcome is "no echo" (``max_range``).

    Raises
    ------
    ValueError
        When ``count`` is not 16 or 24, or ``rays`` is less than 1.
    """

    count: int = 24
    ring_radius: float = 0.22
    cone_deg: float = 15.0
    rays: int = 5
    max_range: float = 6.5
    min_range: float = 0.3
    sigma: float = 0.02
    p_short: float = 0.01
    p_long_min: float = 0.02
    p_long_max: float = 0.97
    critical_deg: float = 25.0
    width_deg: float = 5.0
    p_no_echo: float = 0.5

    def __post_init__(self) -> None:
        """Check the transducer count and the rays per cone."""
        if self.count not in (16, 24):
            raise ValueError(f"sonar count must be 16 or 24, got {self.count}")
        if self.rays < 1:
            raise ValueError("a sonar cone needs at least one ray")

    @property
    def angles(self) -> NDArray[np.float64]:
        """(count,) transducer directions relative to the heading, radians."""
        return np.arange(self.count, dtype=np.float64) * (2 * math.pi / self.count)

    @property
    def ray_offsets(self) -> NDArray[np.float64]:
        """(rays,) ray directions within the cone, relative to the transducer axis, radians."""
        half = math.radians(self.cone_deg) / 2
        return np.linspace(-half, half, self.rays) if self.rays > 1 else np.zeros(1)

    def p_long(self, incidence_deg: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return the probability of a long (specular) outcome for one ray at this incidence angle.

        Parameters
        ----------
        incidence_deg : ndarray of float64
            Angles between the ray and the surface normal, degrees, any shape.

        Returns
        -------
        ndarray of float64
            Probabilities in [p_long_min, p_long_max], with the shape of ``incidence_deg``.
        """
        x = (np.asarray(incidence_deg) - self.critical_deg) / self.width_deg
        return self.p_long_min + (self.p_long_max - self.p_long_min) / (1.0 + np.exp(-x))

    def as_dict(self) -> dict[str, float | int]:
        """Return the parameters as a dict, field name to value."""
        return asdict(self)


def _ray_geometry(model: SonarModel, pose: Pose) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    heading = pose.theta + model.angles
    ox = pose.x + model.ring_radius * np.cos(heading)
    oy = pose.y + model.ring_radius * np.sin(heading)
    ray_angle = (heading[:, None] + model.ray_offsets[None, :]).ravel()
    origins = np.repeat(np.stack([ox, oy], axis=1), model.rays, axis=0)
    return origins, ray_angle


def sonar_true_ranges(model: SonarModel, obstacles: Obstacles, pose: Pose) -> NDArray[np.float64]:
    """Compute the noise-free first-echo distance per transducer.

    From the ring centre, capped at
    ``max_range`` (what a perfect sonar would report).

    Parameters
    ----------
    model : SonarModel
        The ring's layout.
    obstacles : Obstacles
        Everything solid, world frame.
    pose : Pose
        The robot's pose, world frame, metres and radians.

    Returns
    -------
    (count,) ndarray of float64
        Distances from the ring centre, metres, at most ``max_range``.
    """
    origins, angles = _ray_geometry(model, pose)
    dist, _ = cast_rays(obstacles, origins, angles, max_range=model.max_range)
    per_sensor = dist.reshape(model.count, model.rays).min(axis=1) + model.ring_radius
    return cast(NDArray[np.float64], np.minimum(per_sensor, model.max_range))


def simulate_sonar(
    model: SonarModel, obstacles: Obstacles, pose: Pose, rng: np.random.Generator
) -> NDArray[np.float32]:
    """Simulate one scan of the ring at ``pose`` (world frame).

    Returns (count,) float32 ranges from the
    ring centre, ``max_range`` for no echo. The noise model is the paper's footnote 2
    ([Thr98] section 2.1), as described in :class:`SonarModel`.

    Parameters
    ----------
    model : SonarModel
        The ring and its noise model.
    obstacles : Obstacles
        Everything solid, world frame.
    pose : Pose
        The robot's pose, world frame, metres and radians.
    rng : numpy.random.Generator
        Source of the noise.

    Returns
    -------
    (count,) ndarray of float32
        Ranges from the ring centre, metres, in [min_range, max_range]; ``max_range`` for
        no echo.
    """
    origins, angles = _ray_geometry(model, pose)
    dist, cos_inc = cast_rays(obstacles, origins, angles, max_range=model.max_range)
    n = len(dist)
    incidence = np.degrees(np.arccos(np.clip(cos_inc, 0.0, 1.0)))
    p_long = model.p_long(incidence)
    u = rng.random(n)
    u_value = rng.random(n)
    noise = rng.normal(0.0, model.sigma, n)
    u_echo = rng.random(n)
    # Distances along each ray, from its transducer.
    reach = model.max_range - model.ring_radius
    nearest = model.min_range - model.ring_radius
    hit = np.isfinite(dist)
    d = np.where(hit, dist, reach)
    short = hit & (u < model.p_short)
    long_ = ~hit | (~short & (u < model.p_short + p_long))
    short_value = nearest + u_value * np.maximum(d - nearest, 0.0)
    long_value = np.where(
        u_echo < model.p_no_echo, np.inf, d + u_value * np.maximum(reach - d, 0.0)
    )
    value = np.where(short, short_value, np.where(long_, long_value, d + noise))
    first = value.reshape(model.count, model.rays).min(axis=1) + model.ring_radius
    first = np.clip(first, model.min_range, model.max_range)
    return cast(NDArray[np.float32], first.astype(np.float32))


@dataclass(frozen=True)
class LaserModel:
    """A planar laser range finder at the robot centre.

    ``beams`` beams over ``fov_deg``
    (centred on the heading, ``fov_deg / beams`` apart), Gaussian noise ``sigma``, max-range
    dropouts with probability ``p_dropout``; ``max_range`` means no return.

    Attributes
    ----------
    beams : int
        Number of beams.
    fov_deg : float
        Field of view, degrees, centred on the heading.
    max_range, min_range : float
        Range limits, metres; ``max_range`` means no return.
    sigma : float
        Standard deviation of the range noise, metres.
    p_dropout : float
        Probability that a beam returns ``max_range``.
    """

    beams: int = 180
    fov_deg: float = 180.0
    max_range: float = 30.0
    min_range: float = 0.05
    sigma: float = 0.01
    p_dropout: float = 0.002

    @property
    def angles(self) -> NDArray[np.float64]:
        """(beams,) beam directions relative to the heading, radians.

        ``fov / beams`` apart,
        symmetric about the heading (each beam at the centre of its share of the field).
        """
        step = math.radians(self.fov_deg) / self.beams
        return (np.arange(self.beams, dtype=np.float64) - (self.beams - 1) / 2.0) * step

    def as_dict(self) -> dict[str, float | int]:
        """Return the parameters as a dict, field name to value."""
        return asdict(self)


def simulate_laser(
    model: LaserModel, obstacles: Obstacles, pose: Pose, rng: np.random.Generator
) -> NDArray[np.float32]:
    """Simulate one laser scan at ``pose``: (beams,) float32 ranges, ``max_range`` for no return.

    The simulator puts +inf in the scans it records where this gives ``max_range`` (REP 117's
    no return, whether nothing is in range or the beam dropped out).

    Parameters
    ----------
    model : LaserModel
        The laser and its noise model.
    obstacles : Obstacles
        Everything solid, world frame.
    pose : Pose
        The robot's pose, world frame, metres and radians.
    rng : numpy.random.Generator
        Source of the noise.

    Returns
    -------
    (beams,) ndarray of float32
        Ranges from the robot centre, metres, in [min_range, max_range].
    """
    angles = pose.theta + model.angles
    origins = np.repeat([[pose.x, pose.y]], len(angles), axis=0)
    dist, _ = cast_rays(obstacles, origins, angles, max_range=model.max_range)
    noisy = dist + rng.normal(0.0, model.sigma, len(dist))
    drop = rng.random(len(dist)) < model.p_dropout
    noisy = np.where(drop | ~np.isfinite(dist), model.max_range, noisy)
    return np.clip(noisy, model.min_range, model.max_range).astype(np.float32)
