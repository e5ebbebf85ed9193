"""The map folder format: ``map.yaml``, ``map.pgm``, ``map.npz`` and ``map.png``.

``map.yaml`` + ``map.pgm`` (ROS map_server, trinary), ``map.npz``
(full-precision probabilities, log-odds, explored mask, resolution, origin, provenance) and
``map.png`` for people; reader and writer side by side (docs/occupancy.md).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import yaml
from numpy.typing import NDArray

from ..errors import ThrunmapError
from ..geometry import GridSpec

__all__ = [
    "FREE_THRESH",
    "OCCUPIED_THRESH",
    "GridLike",
    "MapData",
    "MapError",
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


class GridLike(Protocol):
    """What :func:`write_map` needs of a map (an ``OccupancyGrid`` has it).

    Attributes
    ----------
    spec : GridSpec
        The grid's geometry, metres, world frame.
    probabilities : (rows, cols) ndarray of float
        P(occupied) per cell.
    log_odds : (rows, cols) ndarray of float
        Log-odds of occupancy per cell.
    explored : (rows, cols) ndarray of bool
        Cells some scan said something about.
    """

    @property
    def spec(self) -> GridSpec:
        """The grid's geometry, metres, world frame."""
        ...

    @property
    def probabilities(self) -> NDArray[np.float64]:
        """(rows, cols) P(occupied) per cell."""
        ...

    @property
    def log_odds(self) -> NDArray[np.float64]:
        """(rows, cols) log-odds of occupancy per cell."""
        ...

    @property
    def explored(self) -> NDArray[np.bool_]:
        """(rows, cols) bool, cells some scan said something about."""
        ...


def trinary(probabilities: NDArray[np.floating], explored: NDArray[np.bool_]) -> NDArray[np.int8]:
    """Return the map_server reading of a map.

    Parameters
    ----------
    probabilities : (rows, cols) ndarray of float
        P(occupied) per cell.
    explored : (rows, cols) ndarray of bool
        Cells some scan said something about.

    Returns
    -------
    (rows, cols) ndarray of int8
        100 occupied, 0 free, -1 unknown (unexplored, or between the thresholds).
    """
    out = np.full(probabilities.shape, -1, dtype=np.int8)
    out[explored & (probabilities > OCCUPIED_THRESH)] = 100
    out[explored & (probabilities < FREE_THRESH)] = 0
    return out


def _pgm_from_trinary(t: NDArray[np.int8]) -> NDArray[np.uint8]:
    """Return map_server pixels of a trinary grid, image rows from the top."""
    pix = np.full(t.shape, _PGM_UNKNOWN, dtype=np.uint8)
    pix[t == 100] = _PGM_OCCUPIED
    pix[t == 0] = _PGM_FREE
    return pix[::-1]  # image rows run from the top


def write_map(
    folder: Path, grid: GridLike, metadata: dict[str, Any], png: bytes | None = None
) -> None:
    """Write map.yaml, map.pgm, map.npz (and map.png when given) into ``folder``.

    Parameters
    ----------
    folder : Path
        An existing folder (the caller makes the write atomic by filling a temporary folder).
    grid : GridLike
        The map: its spec, probabilities, log-odds and explored mask.
    metadata : dict
        Provenance, stored as JSON in ``map.npz`` (sorted keys).
    png : bytes, optional
        A picture of the map, written as ``map.png``.
    """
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
    """A map read back from its folder.

    Attributes
    ----------
    spec : GridSpec
        The grid's geometry, metres, world frame.
    probabilities : (rows, cols) ndarray of float32
        P(occupied) per cell.
    log_odds : (rows, cols) ndarray of float32
        Log-odds of occupancy per cell.
    explored : (rows, cols) ndarray of bool
        Cells some scan said something about.
    metadata : dict
        The provenance stored with the map.
    """

    spec: GridSpec
    probabilities: NDArray[np.float32]
    log_odds: NDArray[np.float32]
    explored: NDArray[np.bool_]
    metadata: dict[str, Any]


def read_map(folder: Path) -> MapData:
    """Read ``map.npz`` from a map folder (or the npz itself).

    Parameters
    ----------
    folder : Path
        A map folder written by :func:`write_map`, or its ``map.npz``.

    Returns
    -------
    MapData
        The map's spec, arrays (float32 probabilities and log-odds, bool explored mask)
        and provenance.

    Raises
    ------
    MapError
        The file is missing, unreadable, or its arrays disagree in shape.
    """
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
    """Load a map_server map (yaml + P5 pgm) by map_server's rule.

    Parameters
    ----------
    yaml_path : Path
        The map's yaml (``image``, ``resolution``, ``origin``, thresholds, ``negate``).

    Returns
    -------
    spec : GridSpec
        The map's geometry, metres, world frame.
    grid : (rows, cols) ndarray of int8
        100 occupied, 0 free, -1 unknown; row 0 at the lowest y.

    Raises
    ------
    MapError
        The yaml or its image is missing or malformed.
    """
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
    """Decode a binary (P5) 8-bit PGM; comments allowed in the header."""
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
