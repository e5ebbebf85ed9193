"""The learned sonar interpretation of [Thr98] section 2.1 and its model file.

The network reads the four sonar readings nearest in direction to a cell together and answers
P(occupied) in configuration space. Its file (``.npz``) holds its weights and everything needed
to use them: input normalisation, sonar layout, range, training worlds and seeds, validation
scores. Inference is plain numpy, so mapping never needs torch (training it is
:mod:`thrunmap.sensing.training`).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ModelError
from ..io._text import json_object, load_npz
from ..threads import one_blas_thread
from .local_grid import LocalGrid, check_ranges

__all__ = [
    "MODEL_FORMAT",
    "SonarNetwork",
    "default_model_path",
    "sonar_features",
]

MODEL_FORMAT = "thrunmap-sonar-net/1"
N_INPUTS = 6  # angle within the sensor pair, distance, four readings
MAX_LAYERS = 16
"""The most layers a model file may have (train-net makes at most 5)."""
MAX_WIDTH = 4096
"""The most units a layer may have (train-net makes at most 512)."""
MIN_COUNT = 4
"""The fewest sonars in a ring: each cell reads the four nearest in direction."""
MAX_RANGE = 50.0
"""The longest sonar range a model may declare, metres (the local grid grows with its square)."""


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
        with one_blas_thread():  # the same bits on every machine (thrunmap/threads.py)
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
        r = check_ranges(ranges, self.count, f"The {self.count}-sonar network")
        with one_blas_thread():  # the same bits on every machine (thrunmap/threads.py)
            return self.grid.unflatten(self._interpret(r, chunk))

    def _interpret(self, r: NDArray[np.float32], chunk: int) -> NDArray[np.float32]:
        """Return P(occupied) of checked ranges ``r`` on the local grid's cells, flat."""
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
        return out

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
        """Read a model file, every array and the sonar layout checked.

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
            The file does not exist, is empty, truncated or damaged, has another format, lacks
            an array, has layers whose shapes do not chain from 6 inputs to 1 output (or more
            than :data:`MAX_LAYERS` layers, :data:`MAX_WIDTH` units), weights or a
            normalisation that are not finite (or a standard deviation not above 0), a ring of
            fewer than :data:`MIN_COUNT` sonars or a range not in (0, :data:`MAX_RANGE`] m,
            or is for another ring than ``count``.
        """
        path = default_model_path(count or 24) if path is None else Path(path)
        fix = "retrain it with 'thrunmap train-net' or leave --model out for the shipped model"

        def bad(why: str) -> ModelError:
            return ModelError(f"Model file '{path}' {why}; {fix}.")

        if path.is_dir():
            raise ModelError(
                f"Model file '{path}' is a folder; give a file written by 'thrunmap train-net'."
            )
        if not path.is_file():
            raise ModelError(
                f"Model file '{path}' does not exist; give a file written by "
                "'thrunmap train-net' or leave --model out for the default."
            )
        arrays = load_npz(
            path,
            lambda why: bad(f"is not a readable thrunmap model: the file {why}"),
            max_elements=MAX_WIDTH * MAX_WIDTH,
        )
        if "metadata" not in arrays:
            raise bad("has no 'metadata' (it is no thrunmap sonar model)")
        meta = json_object(arrays["metadata"], bad)
        if meta.get("format") != MODEL_FORMAT:
            raise ModelError(
                f"Model '{path}' has format {meta.get('format')!r}, expected "
                f"'{MODEL_FORMAT}'; retrain it with 'thrunmap train-net'."
            )
        layers = meta.get("layers")
        if isinstance(layers, bool) or not isinstance(layers, int) or not 1 <= layers <= MAX_LAYERS:
            raise bad(f"has {layers!r} layers in its metadata, expected 1 to {MAX_LAYERS}")
        ring = meta.get("count")
        if isinstance(ring, bool) or not isinstance(ring, int) or ring < MIN_COUNT:
            raise bad(
                f"is for a ring of {ring!r} sonars, expected an integer of at least {MIN_COUNT}"
            )
        max_range = meta.get("max_range")
        if (
            isinstance(max_range, bool)
            or not isinstance(max_range, int | float)
            or not 0.0 < max_range <= MAX_RANGE  # NaN fails too
        ):
            raise bad(f"has sonar range {max_range!r} m, expected a number in (0, {MAX_RANGE:g}]")

        def floats(key: str, shape: tuple[int, ...]) -> NDArray[np.float32]:
            if key not in arrays:
                raise bad(f"has no '{key}' array")
            a = arrays[key]
            if a.dtype.kind != "f":
                raise bad(f"has '{key}' of dtype {a.dtype}, expected floating point")
            if a.shape != shape:
                raise bad(f"has '{key}' of shape {a.shape}, expected {shape}")
            bad_values = int(np.count_nonzero(~np.isfinite(a)))
            if bad_values:
                raise bad(f"has {bad_values} values in '{key}' that are not finite")
            return a.astype(np.float32)

        weights: list[NDArray[np.float32]] = []
        biases: list[NDArray[np.float32]] = []
        inputs = N_INPUTS
        for i in range(layers):
            w = arrays.get(f"w{i}")
            if w is None:
                raise bad(f"has no 'w{i}' array (its metadata says {layers} layers)")
            if w.ndim != 2 or w.shape[1] != inputs:
                raise bad(
                    f"has 'w{i}' of shape {w.shape}, expected (units, {inputs}) to take the "
                    f"{'inputs' if i == 0 else f'{inputs} units of layer {i - 1}'}"
                )
            units = 1 if i == layers - 1 else w.shape[0]
            if not 1 <= units <= MAX_WIDTH:
                raise bad(f"has 'w{i}' of {w.shape[0]} units, expected 1 to {MAX_WIDTH}")
            weights.append(floats(f"w{i}", (units, inputs)))
            biases.append(floats(f"b{i}", (units,)))
            inputs = units
        mean, std = floats("mean", (N_INPUTS,)), floats("std", (N_INPUTS,))
        if not (std > 0.0).all():
            raise bad(f"has input standard deviations {std.tolist()}, not all above 0")
        if count is not None and ring != count:
            raise ModelError(
                f"Model '{path}' is for a {ring}-sonar ring but the scans "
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
