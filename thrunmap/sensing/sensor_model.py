"""Sensor interpretation: one scan in, a robot-centred local grid of P(occupied) out.

Three interpretations share one interface (:class:`Interpreter`): the learned network of the
paper ([Thr98] section 2.1), which reads the four sonar readings nearest in direction to a cell
together; the classic inverse sonar model that reads each reading on its own; and an analytic
inverse beam model for laser scans. All of them answer in configuration space (a cell is
occupied when the robot's centre cannot stand there) and give 0.5 where the scan says nothing.

The network's file (``.npz``) holds its weights and everything needed to use them: input
normalisation, sonar layout, range, training worlds and seeds, validation scores. Inference is
plain numpy, so mapping never needs torch.
"""

from __future__ import annotations

import json
import math
import os
import zipfile
from dataclasses import dataclass, field
from importlib import resources
from itertools import pairwise
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ..errors import ThrunmapError

__all__ = [
    "MODEL_FORMAT",
    "ClassicSonarModel",
    "Interpreter",
    "LaserBeamModel",
    "LocalGrid",
    "ModelError",
    "SonarNetwork",
    "default_model_path",
    "sonar_features",
]

MODEL_FORMAT = "thrunmap-sonar-net/1"
N_INPUTS = 6  # angle within the sensor pair, distance, four readings


class ModelError(ThrunmapError):
    """A sensor model file is missing, damaged, or does not fit the scans."""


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


def _check_ranges(ranges: NDArray[Any], beams: int, what: str) -> NDArray[np.float32]:
    """Return scans as (B, beams) float32, raising ModelError on another beam count."""
    r = np.asarray(ranges, dtype=np.float32)
    if r.ndim == 1:
        r = r[None, :]
    if r.ndim != 2 or r.shape[1] != beams:
        raise ModelError(f"{what} expects scans of {beams} beams, got shape {tuple(r.shape)}.")
    return r


def sonar_features(
    bearing: NDArray[np.float64],
    distance: NDArray[np.float64],
    ranges: NDArray[np.float32],
    *,
    count: int,
    max_range: float,
) -> tuple[NDArray[np.float32], NDArray[np.int64]]:
    """Compute the network's raw inputs for cells and scans ([Thr98] section 2.1).

    For a cell at ``bearing`` and ``distance``, the four sensors nearest in direction are
    ``j-1 .. j+2`` with ``j`` the sensor just before the cell's bearing. Inputs: the angle from
    sensor ``j`` as a fraction of the spacing (the angle relative to the first of the four,
    less one spacing), the distance over ``max_range``, and the four readings over
    ``max_range``.

    Parameters
    ----------
    bearing : (C,) ndarray of float64
        Direction of each cell from the heading, radians in [0, 2 pi), robot frame.
    distance : (C,) ndarray of float64
        Distance of each cell from the robot, metres.
    ranges : (B, count) ndarray of float32
        B sonar scans, metres, sensor k pointing at ``k * 2 pi / count``.
    count : int
        Sensors in the ring.
    max_range : float
        The sonar's maximum range, metres.

    Returns
    -------
    x : (B, C, 6) ndarray of float32
        The inputs per scan and cell.
    j : (C,) ndarray of int64
        The sensor just before each cell's bearing.
    """
    spacing = 2 * math.pi / count
    pos = bearing / spacing
    j = np.floor(pos).astype(np.int64) % count
    frac = (pos - np.floor(pos)).astype(np.float32)
    four = (j[:, None] + np.arange(-1, 3)[None, :]) % count  # (C, 4)
    b, c = ranges.shape[0], len(bearing)
    x = np.empty((b, c, N_INPUTS), dtype=np.float32)
    x[:, :, 0] = frac
    x[:, :, 1] = (distance / max_range).astype(np.float32)
    x[:, :, 2:] = ranges[:, four] / max_range
    return x, j


@dataclass
class SonarNetwork:
    """The learned interpretation: an MLP from the six inputs to P(occupied).

    The network of [Thr98] section 2.1: ReLU between layers, a sigmoid at the end, inputs as
    :func:`sonar_features` makes them.

    Attributes
    ----------
    weights : list of (out, in) ndarray of float32
        Each layer's weights; the first takes 6 inputs, the last gives 1 output.
    biases : list of (out,) ndarray of float32
        Each layer's biases.
    mean, std : (6,) ndarray of float32
        Normalisation of the inputs: ``(x - mean) / std``.
    metadata : dict
        The sonar layout (``count``, ``max_range``), the C-space radius, the training worlds
        and seeds, and the validation scores.
    resolution : float
        Cell size of the local grid, metres.
    grid : LocalGrid
        The local grid, set from ``resolution`` and ``max_range``.
    count : int
        Sonars in the ring, from ``metadata``.
    max_range : float
        The sonar's maximum range, metres, from ``metadata``.
    """

    weights: list[NDArray[np.float32]]
    biases: list[NDArray[np.float32]]
    mean: NDArray[np.float32]
    std: NDArray[np.float32]
    metadata: dict[str, Any]
    resolution: float = 0.15
    grid: LocalGrid = field(init=False)

    def __post_init__(self) -> None:
        """Read the sonar layout from ``metadata`` and lay out the local grid."""
        self.count = int(self.metadata["count"])
        self.max_range = float(self.metadata["max_range"])
        self.with_resolution(self.resolution)

    def with_resolution(self, resolution: float) -> SonarNetwork:
        """Set the local grid's resolution and precompute each cell's share of layer one.

        Parameters
        ----------
        resolution : float
            Cell size of the local grid, metres.

        Returns
        -------
        SonarNetwork
            This network, changed in place.
        """
        # Strategy: layer one is affine in the inputs, and two of them (the cell's angle and
        # distance) are fixed per cell, so their share is precomputed per cell; the readings'
        # share depends only on the sensor group j, so it is computed once per group and scan.
        self.resolution = resolution
        self.grid = LocalGrid(resolution, self.max_range)
        g = self.grid
        spacing = 2 * math.pi / self.count
        pos = g.bearing / spacing
        self._group = (np.floor(pos).astype(np.int64)) % self.count
        cell_inputs = np.stack([pos - np.floor(pos), g.distance / self.max_range], axis=1)
        w1, b1 = self.weights[0], self.biases[0]
        scaled = (cell_inputs - self.mean[:2]) / self.std[:2]
        self._cell_part = (scaled.astype(np.float32) @ w1[:, :2].T + b1).astype(np.float32)
        self._four = (np.arange(self.count)[:, None] + np.arange(-1, 3)[None, :]) % self.count
        return self

    def predict(self, x: NDArray[np.float32]) -> NDArray[np.float32]:
        """Return P(occupied) for raw inputs.

        Parameters
        ----------
        x : (..., 6) ndarray of float32
            Inputs as :func:`sonar_features` makes them.

        Returns
        -------
        (...) ndarray of float32
            P(occupied) per input, in configuration space.
        """
        h = (x - self.mean) / self.std
        for w, b in zip(self.weights[:-1], self.biases[:-1], strict=True):
            h = np.maximum(h @ w.T + b, 0.0)
        z = h @ self.weights[-1].T + self.biases[-1]
        return (1.0 / (1.0 + np.exp(-z[..., 0]))).astype(np.float32)

    def local_maps(self, ranges: NDArray[np.float32], *, chunk: int = 8) -> NDArray[np.float32]:
        """Interpret scans as local grids of P(occupied).

        Parameters
        ----------
        ranges : (B, count) or (count,) ndarray of float32
            Sonar scans, metres; NaN for an invalid reading.
        chunk : int
            Scans evaluated together (bounds the memory used).

        Returns
        -------
        (B, size, size) ndarray of float32
            P(occupied) on :attr:`grid`, robot frame; cells that depend on an invalid reading,
            and cells out of range, are 0.5.

        Raises
        ------
        ModelError
            The scans do not have ``count`` beams.
        """
        r = _check_ranges(ranges, self.count, f"The {self.count}-sonar network")
        out = np.empty((r.shape[0], len(self._group)), dtype=np.float32)
        w1 = self.weights[0][:, 2:]
        mean, std = self.mean[2:], self.std[2:]
        for start in range(0, r.shape[0], chunk):
            block = r[start : start + chunk]
            readings = (block[:, self._four] / self.max_range - mean) / std  # (b, count, 4)
            group_part = np.nan_to_num(readings, nan=0.0) @ w1.T  # (b, count, H1)
            h = self._cell_part[None, :, :] + group_part[:, self._group, :]
            np.maximum(h, 0.0, out=h)
            for w, b in zip(self.weights[1:-1], self.biases[1:-1], strict=True):
                h = np.maximum(h @ w.T + b, 0.0)
            z = (h @ self.weights[-1].T + self.biases[-1])[..., 0]
            p = 1.0 / (1.0 + np.exp(-z))
            invalid = np.isnan(block).astype(np.int8)[:, self._four].max(axis=2)  # (b, count)
            bad = invalid[:, self._group] > 0
            p[bad] = 0.5
            out[start : start + chunk] = p
        return self.grid.unflatten(out)

    # -- files ---------------------------------------------------------------------------

    def save(self, path: Path) -> None:
        """Write the model to a file through a temporary name.

        Parameters
        ----------
        path : Path
            The ``.npz`` file; written as ``<name>.part`` first, then renamed.
        """
        arrays: dict[str, NDArray[Any]] = {"mean": self.mean, "std": self.std}
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            arrays[f"w{i}"] = w
            arrays[f"b{i}"] = b
        meta = {"format": MODEL_FORMAT, "layers": len(self.weights), **self.metadata}
        arrays["metadata"] = np.frombuffer(
            json.dumps(meta, sort_keys=True).encode(), dtype=np.uint8
        )
        tmp = path.with_name(path.name + ".part")
        with open(tmp, "wb") as f:
            np.savez(f, allow_pickle=False, **arrays)
        os.replace(tmp, path)

    @classmethod
    def load(
        cls, path: Path | str | None = None, *, resolution: float = 0.15, count: int | None = None
    ) -> SonarNetwork:
        """Read a model file.

        Parameters
        ----------
        path : Path or str or None
            A file written by :meth:`save`; None for the shipped default for ``count`` sonars
            (24 when ``count`` is None too).
        resolution : float
            Cell size of the local grid, metres.
        count : int or None
            Sonars in the scans' ring; when given, must match the file's sonar layout.

        Returns
        -------
        SonarNetwork

        Raises
        ------
        ModelError
            The file does not exist, cannot be read, has another format or input count,
            has layers that do not fit together, or is for another ring than ``count``.
        """
        path = default_model_path(count or 24) if path is None else Path(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                meta = json.loads(bytes(data["metadata"]).decode())
                if meta.get("format") != MODEL_FORMAT:
                    raise ModelError(
                        f"Model '{path}' has format {meta.get('format')!r}, expected "
                        f"'{MODEL_FORMAT}'; retrain it with 'thrunmap train-net'."
                    )
                layers = int(meta["layers"])
                weights = [data[f"w{i}"].astype(np.float32) for i in range(layers)]
                biases = [data[f"b{i}"].astype(np.float32) for i in range(layers)]
                mean, std = data["mean"].astype(np.float32), data["std"].astype(np.float32)
        except FileNotFoundError:
            raise ModelError(
                f"Model file '{path}' does not exist; give a file written by "
                "'thrunmap train-net' or leave --model out for the default."
            ) from None
        except ModelError:
            raise
        except (
            OSError,
            ValueError,
            KeyError,
            zipfile.BadZipFile,
            json.JSONDecodeError,
            UnicodeDecodeError,
        ) as err:
            raise ModelError(
                f"Model file '{path}' is not a readable thrunmap model "
                f"({type(err).__name__}); retrain it with 'thrunmap train-net'."
            ) from err
        if mean.shape != (N_INPUTS,) or std.shape != (N_INPUTS,) or weights[0].shape[1] != N_INPUTS:
            raise ModelError(
                f"Model '{path}' takes {weights[0].shape[1]} inputs, this version "
                f"uses {N_INPUTS}; retrain it with 'thrunmap train-net'."
            )
        for a, b in pairwise(weights):
            if b.shape[1] != a.shape[0]:
                raise ModelError(f"Model '{path}' has layers that do not fit together.")
        if count is not None and int(meta["count"]) != count:
            raise ModelError(
                f"Model '{path}' is for a {meta['count']}-sonar ring but the scans "
                f"have {count} beams; train one with 'thrunmap train-net --sonars "
                f"{count}' or pass a matching --model."
            )
        return cls(weights, biases, mean, std, meta, resolution)


def default_model_path(count: int) -> Path:
    """Return the model file shipped inside the package for a ``count``-sonar ring.

    Parameters
    ----------
    count : int
        Sonars in the ring.

    Returns
    -------
    Path
        ``thrunmap/models/sonar<count>.npz``; it may not exist for an unusual ring.
    """
    return Path(str(resources.files("thrunmap") / "models" / f"sonar{count}.npz"))


@dataclass
class ClassicSonarModel:
    """The classic hand-made inverse sonar model: each reading on its own (Moravec and Elfes).

    Inside a reading's cone (``cone_deg`` wide about the transducer axis): cells nearer than
    the reading minus the robot ``radius`` are free (``p_free``), cells within ``radius`` of
    the reading are occupied (``p_occ``, the echoing surface grown to configuration space),
    cells beyond are unknown (0.5). A reading at ``max_range`` (no echo) says nothing
    (``no_echo_free`` metres of free space in front of it instead, if positive). Where cones
    overlap, the readings' log-odds add. The baseline the network of [Thr98] section 2.1 is
    compared with.

    Attributes
    ----------
    count : int
        Sonars in the ring, sensor k pointing at ``k * 2 pi / count``.
    max_range : float
        The sonar's maximum range, metres; a reading there is no echo.
    resolution : float
        Cell size of the local grid, metres.
    cone_deg : float
        Full opening angle of a reading's cone, degrees.
    radius : float
        The robot's radius, metres.
    p_free, p_occ : float
        P(occupied) of a free and of an occupied cell in one reading's cone.
    no_echo_free : float
        Free space in front of a reading with no echo, metres (0: none).
    grid : LocalGrid
        The local grid, set from ``resolution`` and ``max_range``.
    """

    count: int = 24
    max_range: float = 6.5
    resolution: float = 0.15
    cone_deg: float = 25.0
    radius: float = 0.25
    p_free: float = 0.3
    p_occ: float = 0.75
    no_echo_free: float = 0.0
    grid: LocalGrid = field(init=False)

    def __post_init__(self) -> None:
        """Lay out the local grid and the (sensor, cell) pairs inside each cone."""
        self.grid = LocalGrid(self.resolution, self.max_range)
        axes = np.arange(self.count) * (2 * math.pi / self.count)
        off = np.angle(np.exp(1j * (self.grid.bearing[None, :] - axes[:, None])))
        inside = np.abs(off) <= math.radians(self.cone_deg) / 2
        # (pairs of sensor, cell) inside the cone: a sparse list keeps the work per scan small.
        self._sensor, self._cell = np.nonzero(inside)

    def local_maps(self, ranges: NDArray[np.float32]) -> NDArray[np.float32]:
        """Interpret scans reading by reading as local grids of P(occupied).

        Parameters
        ----------
        ranges : (B, count) or (count,) ndarray of float32
            Sonar scans, metres; NaN for an invalid reading (it says nothing).

        Returns
        -------
        (B, size, size) ndarray of float32
            P(occupied) on :attr:`grid`, robot frame, 0.5 where no reading says anything.

        Raises
        ------
        ModelError
            The scans do not have ``count`` beams.
        """
        r = _check_ranges(ranges, self.count, "The classic sonar model")
        d = self.grid.distance[self._cell]
        reading = r[:, self._sensor].astype(np.float64)  # (B, pairs)
        valid = np.isfinite(reading)
        no_echo = reading >= self.max_range - 1e-6
        free_to = np.where(no_echo, self.no_echo_free, reading - self.radius)
        lf, lo = _logit(self.p_free), _logit(self.p_occ)
        contrib = np.where(d < free_to, lf, 0.0)
        contrib = np.where(~no_echo & (np.abs(d - reading) <= self.radius), lo, contrib)
        contrib = np.where(valid, contrib, 0.0)
        total = np.zeros((r.shape[0], len(self.grid.distance)))
        for b in range(r.shape[0]):
            total[b] = np.bincount(self._cell, weights=contrib[b], minlength=total.shape[1])
        return self.grid.unflatten((1.0 / (1.0 + np.exp(-total))).astype(np.float32))


@dataclass
class LaserBeamModel:
    """An analytic inverse beam model for laser scans, in configuration space.

    A cell is occupied (``p_occ``) when one of the scan's hit points lies within the robot
    ``radius`` of it (the obstacle grown to C-space), free (``p_free``) when the robot's disc
    around it lies in the scan's free space (every beam through the disc reaches beyond it),
    and unknown (0.5) otherwise. A beam with no return is free up to ``no_return_free`` metres
    (default 0: it says nothing, since a dropout looks the same). Beams are indexed in the
    direction of ``angle_increment`` and wrap around for a full-circle scanner.

    Attributes
    ----------
    angle_min : float
        Direction of beam 0, radians, robot frame.
    angle_increment : float
        Angle from one beam to the next, radians (negative: clockwise).
    beams : int
        Beams per scan.
    max_range : float
        The scanner's maximum range, metres; a reading there or beyond is no return.
    resolution : float
        Cell size of the local grid, metres.
    local_range : float
        Radius of the local grid, metres (at most ``max_range``).
    radius : float
        The robot's radius, metres.
    p_free, p_occ : float
        P(occupied) of a free and of an occupied cell.
    no_return_free : float
        Free space along a beam with no return, metres (0: none).
    grid : LocalGrid
        The local grid, set from ``resolution``, ``local_range`` and ``max_range``.
    """

    angle_min: float
    angle_increment: float
    beams: int
    max_range: float = 30.0
    resolution: float = 0.15
    local_range: float = 8.0
    radius: float = 0.25
    p_free: float = 0.2
    p_occ: float = 0.85
    no_return_free: float = 0.0
    grid: LocalGrid = field(init=False)

    def __post_init__(self) -> None:
        """Lay out the local grid and, per cell, the beams that decide it."""
        self.grid = LocalGrid(self.resolution, min(self.local_range, self.max_range))
        inc = abs(self.angle_increment)
        own, self._full_circle = self._own_beam(self.grid.bearing)
        rel = self._rel(self.grid.bearing)
        covered = self._full_circle | (
            (own >= 0) & (own < self.beams) & (np.abs(rel - own * inc) <= inc)
        )
        self._beam = np.where(covered, np.clip(own, 0, self.beams - 1), 0)
        self._covered = covered
        self._angles = self.angle_min + np.arange(self.beams) * self.angle_increment
        self._cells = np.stack([self.grid.x, self.grid.y], axis=1)
        self._pairs = self._disc_beams(inc)

    def _rel(self, bearing: NDArray[np.float64]) -> NDArray[np.float64]:
        """Angles from the first beam, the way the beams advance, in [-inc/2, 2 pi - inc/2)."""
        inc = abs(self.angle_increment)
        sign = 1.0 if self.angle_increment >= 0 else -1.0
        turned = np.mod(sign * (bearing - self.angle_min) + inc / 2, 2 * math.pi)
        return np.asarray(turned - inc / 2)

    def _own_beam(self, bearing: NDArray[np.float64]) -> tuple[NDArray[np.int64], bool]:
        """Return each bearing's nearest beam (modulo beams on a full circle), and if it is one."""
        inc = abs(self.angle_increment)
        full = abs(self.beams * inc - 2 * math.pi) < 1e-6
        k = np.rint(self._rel(bearing) / inc).astype(np.int64)
        return (k % self.beams if full else k), full

    def _disc_beams(
        self, inc: float
    ) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
        """Return flat (cell, beam, range needed) for the beams through each cell's disc."""
        # A beam must reach the far end of its chord through the robot's disc for the disc to
        # be free; the arrays are sorted by cell. Beams the scanner does not have (outside its
        # field of view) need an infinite range.
        d, bearing = self.grid.distance, self.grid.bearing
        half = np.arcsin(np.minimum(1.0, self.radius / np.maximum(d, 1e-9)))
        width = np.ceil(half / inc).astype(np.int64) + 1
        own, full_circle = self._own_beam(bearing)
        cells, beams, need = [], [], []
        for j in range(-int(width.max()), int(width.max()) + 1):
            sel = np.nonzero(width >= abs(j))[0]
            k = own[sel] + j
            beam_angle = self.angle_min + k * self.angle_increment
            delta = np.angle(np.exp(1j * (beam_angle - bearing[sel])))
            lateral = d[sel] * np.abs(np.sin(delta))
            through = lateral < self.radius
            if not full_circle:
                through &= np.abs(delta) < math.pi / 2 + 1e-9
            sel, k, delta, lateral = sel[through], k[through], delta[through], lateral[through]
            far = d[sel] * np.cos(delta) + np.sqrt(self.radius**2 - lateral**2)
            if full_circle:
                k = k % self.beams
            else:
                outside = (k < 0) | (k >= self.beams)
                far = np.where(outside, np.inf, far)
                k = np.clip(k, 0, self.beams - 1)
            cells.append(sel)
            beams.append(k)
            need.append(far)
        c, b, n = np.concatenate(cells), np.concatenate(beams), np.concatenate(need)
        order = np.argsort(c, kind="stable")
        return c[order], b[order], n[order]

    def local_maps(self, ranges: NDArray[np.float32]) -> NDArray[np.float32]:
        """Interpret laser scans as local grids of P(occupied) in configuration space.

        Parameters
        ----------
        ranges : (B, beams) or (beams,) ndarray of float32
            Laser scans, metres; NaN for an invalid reading (it says nothing).

        Returns
        -------
        (B, size, size) ndarray of float32
            P(occupied) on :attr:`grid`, robot frame, 0.5 where the scan says nothing.

        Raises
        ------
        ModelError
            The scans do not have ``beams`` beams.
        """
        # Strategy: the C-space growth needs each cell's distance to the nearest hit point;
        # a k-d tree of the scan's hit points answers that for all cells at once. A cell is
        # free when the robot's disc around it lies in the scan's free space: every beam
        # that passes through the disc reaches beyond the disc (pairs precomputed by
        # _disc_beams, counted per cell with bincount).
        from scipy.spatial import cKDTree

        r = _check_ranges(ranges, self.beams, "The laser beam model")
        d = self.grid.distance
        valid = np.isfinite(r) & (r < self.max_range - 1e-6)
        no_return = np.isfinite(r) & ~valid
        free_to = np.where(valid, r, np.where(no_return, self.no_return_free, 0.0))
        cell, beam, need = self._pairs
        short = free_to[:, beam] < need  # (B, pairs): a beam ends inside the cell's disc
        blocked = np.zeros((r.shape[0], len(d)), dtype=np.int64)
        for i in range(r.shape[0]):
            blocked[i] = np.bincount(cell, weights=short[i], minlength=len(d))
        out = np.empty((r.shape[0], len(d)), dtype=np.float32)
        for i, scan in enumerate(r.astype(np.float64)):
            near = np.full(len(d), np.inf)
            if valid[i].any():
                pts = np.stack(
                    [
                        scan[valid[i]] * np.cos(self._angles[valid[i]]),
                        scan[valid[i]] * np.sin(self._angles[valid[i]]),
                    ],
                    axis=1,
                )
                near, _ = cKDTree(pts).query(self._cells, distance_upper_bound=self.radius)
            p = np.where(blocked[i] == 0, self.p_free, 0.5)
            p = np.where(near <= self.radius, self.p_occ, p)
            out[i] = np.where(self._covered, p, 0.5)
        return self.grid.unflatten(out)


def _logit(p: float) -> float:
    """Return the log-odds of probability ``p``."""
    return math.log(p / (1.0 - p))
