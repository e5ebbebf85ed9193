"""Occupancy grids: Bayesian integration of local interpretations in log-odds, with decay.

[Thr98] equation (1) in log-odds, with the decay of section 2.4: for every scan T and every
cell, ``L_T = gamma * L_{T-1} + (logit(p_T) - logit(p0))``, where ``p_T`` is the scan's local
interpretation at the cell (0.5, i.e. nothing, outside its range). The prior p0 = 0.5 drops out.

Files: a map folder with ``map.yaml`` + ``map.pgm`` (ROS map_server, trinary), ``map.npz``
(full-precision probabilities, log-odds, explored mask, resolution, origin, provenance) and
``map.png`` for people.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray
from scipy import ndimage

from ..errors import ThrunmapError
from ..geometry import GridSpec, Pose

__all__ = [
    "FREE_THRESH",
    "OCCUPIED_THRESH",
    "MapData",
    "MapError",
    "OccupancyGrid",
    "read_map",
    "read_map_server",
    "trinary",
    "write_map",
]

OCCUPIED_THRESH = 0.65
FREE_THRESH = 0.196
# map_server pixel values of a trinary map (negate 0): occupied black, free white, unknown grey.
_PGM_OCCUPIED, _PGM_FREE, _PGM_UNKNOWN = 0, 254, 205


class MapError(ThrunmapError):
    """A map folder or file is missing, malformed, or does not fit."""


@dataclass
class OccupancyGrid:
    """A global occupancy grid in log-odds with decay ``gamma`` per integrated scan.

    ``values * scale`` is the log-odds (less the prior's); ``explored`` marks cells that some
    scan said something about (its local probability differed from 0.5 by more than
    ``update_margin``). Local probabilities are clipped to [p_clip, 1 - p_clip] before the
    logit so that no single scan is certain.
    """

    spec: GridSpec
    gamma: float = 0.9999
    p_clip: float = 0.02
    update_margin: float = 0.15
    values: NDArray[np.float64] = field(init=False)
    explored: NDArray[np.bool_] = field(init=False)
    scale: float = field(init=False, default=1.0)
    scans: int = field(init=False, default=0)

    def __post_init__(self) -> None:
        if not 0.0 < self.gamma <= 1.0:
            raise MapError(f"gamma must be in (0, 1], got {self.gamma}.")
        self.values = np.zeros(self.spec.shape, dtype=np.float64)
        self.explored = np.zeros(self.spec.shape, dtype=bool)

    # Strategy: the decay multiplies every cell by gamma on every scan. Instead of touching all
    # cells, keep log-odds = scale * values: a scan multiplies `scale` by gamma and adds its
    # evidence divided by `scale` to the cells it covers; when `scale` has shrunk below
    # _RENORMALISE the values are multiplied out once and `scale` is reset to 1.
    _RENORMALISE = 1e-3

    @property
    def log_odds(self) -> NDArray[np.float64]:
        """(rows, cols) log-odds of occupancy (prior 0.5)."""
        return self.values * self.scale

    @property
    def probabilities(self) -> NDArray[np.float64]:
        """(rows, cols) P(occupied), 0.5 where unexplored, kept within [1e-6, 1 - 1e-6]."""
        p = 1.0 / (1.0 + np.exp(-np.clip(self.log_odds, -700.0, 700.0)))
        return np.clip(p, 1e-6, 1.0 - 1e-6)

    def set_log_odds(self, log_odds: NDArray[np.floating], explored: NDArray[np.bool_]) -> None:
        """Start from given log-odds and explored mask (``--init-map``)."""
        if log_odds.shape != self.spec.shape or explored.shape != self.spec.shape:
            raise MapError("initial map has the wrong shape.")
        self.values = np.asarray(log_odds, dtype=np.float64).copy()
        self.explored = np.asarray(explored, dtype=bool).copy()
        self.scale = 1.0

    def integrate(self, local: NDArray[np.float32], pose: Pose, *, local_resolution: float) -> None:
        """Fold one scan's local map (size x size, robot frame, robot at the middle cell) in at
        ``pose`` (the grid's frame): decay everything by gamma, add the scan's evidence.

        Each global cell in reach takes the local map's value at its position in the robot
        frame by bilinear interpolation (the projection of [Thr98] equation (3)).
        """
        self.scale *= self.gamma
        self.scans += 1
        if self.scale < self._RENORMALISE:
            self.values *= self.scale
            self.scale = 1.0
        window = self._window(local, pose, local_resolution)
        if window is None:
            return
        (r0, r1, c0, c1), p = window
        said = np.abs(p - 0.5) > self.update_margin
        q = np.clip(p, self.p_clip, 1.0 - self.p_clip)
        evidence = np.log(q / (1.0 - q))
        evidence[~said] = 0.0
        self.values[r0:r1, c0:c1] += evidence / self.scale
        self.explored[r0:r1, c0:c1] |= said

    def _window(
        self, local: NDArray[np.float32], pose: Pose, local_resolution: float
    ) -> tuple[tuple[int, int, int, int], NDArray[np.float64]] | None:
        spec = self.spec
        half = local.shape[0] // 2
        reach = (half + 1) * local_resolution
        r0 = max(0, math.floor((pose.y - reach - spec.origin_y) / spec.resolution))
        r1 = min(spec.rows, math.ceil((pose.y + reach - spec.origin_y) / spec.resolution) + 1)
        c0 = max(0, math.floor((pose.x - reach - spec.origin_x) / spec.resolution))
        c1 = min(spec.cols, math.ceil((pose.x + reach - spec.origin_x) / spec.resolution) + 1)
        if r0 >= r1 or c0 >= c1:
            return None
        gx = spec.origin_x + (np.arange(c0, c1) + 0.5) * spec.resolution - pose.x
        gy = spec.origin_y + (np.arange(r0, r1) + 0.5) * spec.resolution - pose.y
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        # Global offsets into the robot frame, then into fractional local cell indices.
        lx = (c * gx[None, :] + s * gy[:, None]) / local_resolution + half
        ly = (-s * gx[None, :] + c * gy[:, None]) / local_resolution + half
        return (r0, r1, c0, c1), _bilinear(local, ly, lx)


def _bilinear(
    image: NDArray[np.float32], rows: NDArray[np.float64], cols: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Bilinear samples of ``image`` at fractional (row, col); 0.5 outside the image."""
    return np.asarray(
        ndimage.map_coordinates(
            image.astype(np.float64), [rows, cols], order=1, mode="constant", cval=0.5
        )
    )


def trinary(probabilities: NDArray[np.floating], explored: NDArray[np.bool_]) -> NDArray[np.int8]:
    """The map_server reading of a map: 100 occupied, 0 free, -1 unknown (unexplored, or
    between the thresholds)."""
    out = np.full(probabilities.shape, -1, dtype=np.int8)
    out[explored & (probabilities > OCCUPIED_THRESH)] = 100
    out[explored & (probabilities < FREE_THRESH)] = 0
    return out


def _pgm_from_trinary(t: NDArray[np.int8]) -> NDArray[np.uint8]:
    pix = np.full(t.shape, _PGM_UNKNOWN, dtype=np.uint8)
    pix[t == 100] = _PGM_OCCUPIED
    pix[t == 0] = _PGM_FREE
    return pix[::-1]  # image rows run from the top


def write_map(
    folder: Path, grid: OccupancyGrid, metadata: dict[str, Any], png: bytes | None = None
) -> None:
    """Write map.yaml, map.pgm, map.npz (and map.png when given) into ``folder`` (which must
    exist; the caller makes it atomic by writing into a temporary folder)."""
    spec = grid.spec
    probs = grid.probabilities
    pix = _pgm_from_trinary(trinary(probs, grid.explored))
    header = f"P5\n# thrunmap occupancy grid\n{spec.cols} {spec.rows}\n255\n".encode()
    (folder / "map.pgm").write_bytes(header + pix.tobytes())
    doc = {
        "image": "map.pgm",
        "mode": "trinary",
        "resolution": float(spec.resolution),
        "origin": [float(spec.origin_x), float(spec.origin_y), 0.0],
        "negate": 0,
        "occupied_thresh": OCCUPIED_THRESH,
        "free_thresh": FREE_THRESH,
    }
    (folder / "map.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    with open(folder / "map.npz", "wb") as f:
        np.savez_compressed(
            f,
            probabilities=probs.astype(np.float32),
            log_odds=grid.log_odds.astype(np.float32),
            explored=grid.explored,
            resolution=np.float64(spec.resolution),
            origin=np.array([spec.origin_x, spec.origin_y], dtype=np.float64),
            metadata=np.frombuffer(json.dumps(metadata, sort_keys=True).encode(), dtype=np.uint8),
        )
    if png is not None:
        (folder / "map.png").write_bytes(png)


@dataclass(frozen=True)
class MapData:
    """A map read back from its folder."""

    spec: GridSpec
    probabilities: NDArray[np.float32]
    log_odds: NDArray[np.float32]
    explored: NDArray[np.bool_]
    metadata: dict[str, Any]


def read_map(folder: Path) -> MapData:
    """Read ``map.npz`` from a map folder (or the npz itself)."""
    path = folder / "map.npz" if folder.is_dir() else folder
    try:
        with np.load(path, allow_pickle=False) as data:
            probs = data["probabilities"]
            log_odds = data["log_odds"]
            explored = data["explored"].astype(bool)
            res = float(data["resolution"])
            ox, oy = (float(v) for v in data["origin"])
            meta = json.loads(bytes(data["metadata"]).decode())
    except FileNotFoundError:
        raise MapError(
            f"Map '{folder}' has no map.npz; give a folder written by 'thrunmap build-grid'."
        ) from None
    except (OSError, ValueError, KeyError, json.JSONDecodeError, UnicodeDecodeError) as err:
        raise MapError(
            f"Map '{path}' cannot be read ({type(err).__name__}); rebuild it with "
            "'thrunmap build-grid'."
        ) from err
    if probs.shape != explored.shape or probs.shape != log_odds.shape or probs.ndim != 2:
        raise MapError(f"Map '{path}': its arrays do not have one shape.")
    spec = GridSpec(res, ox, oy, probs.shape[0], probs.shape[1])
    return MapData(spec, probs, log_odds, explored, meta)


def read_map_server(yaml_path: Path) -> tuple[GridSpec, NDArray[np.int8]]:
    """Load a map_server map (yaml + P5 pgm) by map_server's rule, as (spec, trinary grid with
    row 0 at the lowest y)."""
    try:
        doc = yaml.safe_load(Path(yaml_path).read_text())
        image = Path(yaml_path).parent / doc["image"]
        raw = image.read_bytes()
        res = float(doc["resolution"])
        ox, oy = float(doc["origin"][0]), float(doc["origin"][1])
        occ_t, free_t = float(doc["occupied_thresh"]), float(doc["free_thresh"])
        negate = int(doc.get("negate", 0))
    except FileNotFoundError as err:
        raise MapError(f"Map '{yaml_path}': {err.filename} does not exist.") from None
    except (OSError, KeyError, TypeError, ValueError, yaml.YAMLError) as err:
        raise MapError(
            f"Map '{yaml_path}' is not a map_server yaml ({type(err).__name__})."
        ) from err
    pix = _read_pgm(raw, image)
    p = pix.astype(np.float64) / 255.0 if negate else (255.0 - pix) / 255.0
    out = np.full(pix.shape, -1, dtype=np.int8)
    out[p > occ_t] = 100
    out[p < free_t] = 0
    grid = out[::-1]
    return GridSpec(res, ox, oy, grid.shape[0], grid.shape[1]), np.ascontiguousarray(grid)


def _read_pgm(raw: bytes, path: Path) -> NDArray[np.uint8]:
    """A binary (P5) 8-bit PGM; comments allowed in the header."""
    tokens: list[bytes] = []
    i = 0
    while len(tokens) < 4 and i < len(raw):
        if raw[i : i + 1] == b"#":
            while i < len(raw) and raw[i : i + 1] not in (b"\n", b"\r"):
                i += 1
        elif raw[i : i + 1].isspace():
            i += 1
        else:
            j = i
            while j < len(raw) and not raw[j : j + 1].isspace():
                j += 1
            tokens.append(raw[i:j])
            i = j
    if len(tokens) < 4 or tokens[0] != b"P5" or tokens[3] != b"255":
        raise MapError(f"Image '{path}' is not an 8-bit binary PGM (P5).")
    w, h = int(tokens[1]), int(tokens[2])
    data = raw[i + 1 : i + 1 + w * h]
    if len(data) != w * h:
        raise MapError(f"Image '{path}' is truncated.")
    return np.frombuffer(data, dtype=np.uint8).reshape(h, w)
