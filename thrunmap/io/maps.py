"""The map folder format: ``map.yaml``, ``map.pgm``, ``map.npz`` and ``map.png``.

``map.yaml`` + ``map.pgm`` (ROS map_server, trinary), ``map.npz``
(full-precision probabilities, log-odds, explored mask, resolution, origin, provenance) and
``map.png`` for people; reader and writer side by side (docs/occupancy.md).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import yaml
from numpy.typing import NDArray

from ..errors import MapError
from ..geometry import MIN_MAP_RESOLUTION, GridSpec, check_grid_cells
from ._text import json_object, load_npz

__all__ = [
    "FREE_THRESH",
    "OCCUPIED_THRESH",
    "GridLike",
    "MapData",
    "MapError",
    "read_grey_image",
    "read_map",
    "read_map_server",
    "trinary",
    "write_map",
]

OCCUPIED_THRESH = 0.65
FREE_THRESH = 0.196
# map_server pixel values of a trinary map (negate 0): occupied black, free white, unknown grey.
_PGM_OCCUPIED, _PGM_FREE, _PGM_UNKNOWN = 0, 254, 205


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
    """Read ``map.npz`` from a map folder (or the npz itself), every array checked.

    In a map folder, ``map.yaml`` and ``map.pgm`` (when there) are checked too, and must
    describe the same grid.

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
        The file is missing, unreadable or damaged; a key is missing; an array has the wrong
        dimensions, dtype or shape for its siblings; a probability is not in [0, 1] or a
        log-odds not finite; the resolution or origin is not finite or the resolution below
        :data:`~thrunmap.geometry.MIN_MAP_RESOLUTION`; the grid is larger than
        :data:`~thrunmap.geometry.MAX_GRID_CELLS`; or ``map.yaml`` / ``map.pgm`` describe
        another grid.
    """
    folder = Path(folder)
    path = folder / "map.npz" if folder.is_dir() else folder
    yaml_path = path.parent / "map.yaml" if path.name == "map.npz" else None
    # The map_server files first: a folder whose yaml is damaged is damaged, npz or not.
    server = _read_yaml(yaml_path) if yaml_path is not None and yaml_path.exists() else None
    if not path.is_file():
        raise MapError(
            f"Map '{folder}' has no map.npz; give a folder written by 'thrunmap build-grid'."
        )

    def damaged(why: str) -> MapError:
        return MapError(f"Map '{path}' {why}; rebuild it with 'thrunmap build-grid'.")

    arrays = load_npz(path, damaged)
    for key in ("probabilities", "log_odds", "explored", "resolution", "origin", "metadata"):
        if key not in arrays:
            raise damaged(f"has no '{key}' array")
    probs, log_odds, explored = arrays["probabilities"], arrays["log_odds"], arrays["explored"]
    if probs.ndim != 2 or probs.shape[0] < 1 or probs.shape[1] < 1:
        raise damaged(f"has probabilities of shape {probs.shape}, expected (rows, cols)")
    for key, a in (("probabilities", probs), ("log_odds", log_odds), ("explored", explored)):
        if a.shape != probs.shape:
            raise damaged(f"has '{key}' of shape {a.shape} but probabilities of {probs.shape}")
        want = "b" if key == "explored" else "f"
        if a.dtype.kind != want:
            raise damaged(f"has '{key}' of dtype {a.dtype}, expected {_KIND_NAMES[want]}")
    bad = int(np.count_nonzero(~((probs >= 0.0) & (probs <= 1.0))))  # NaN fails both
    if bad:
        raise damaged(f"has {bad} probabilities that are not in [0, 1] (NaN or out of range)")
    bad = int(np.count_nonzero(~np.isfinite(log_odds)))
    if bad:
        raise damaged(f"has {bad} log-odds that are not finite")
    res = _number_array(arrays["resolution"], (), "resolution", damaged)[0]
    ox, oy = _number_array(arrays["origin"], (2,), "origin", damaged)
    if res < MIN_MAP_RESOLUTION:
        raise damaged(f"has resolution {res:g} m, not at least {MIN_MAP_RESOLUTION:g} m")
    meta = json_object(arrays["metadata"], damaged)
    spec = GridSpec(res, ox, oy, probs.shape[0], probs.shape[1])
    if server is not None and yaml_path is not None:
        _check_siblings(spec, path, yaml_path, server)
    return MapData(spec, probs.astype(np.float32), log_odds.astype(np.float32), explored, meta)


_KIND_NAMES = {"b": "bool", "f": "floating point", "i": "integer", "u": "unsigned integer"}


def _number_array(
    a: NDArray[Any], shape: tuple[int, ...], key: str, damaged: Callable[[str], MapError]
) -> list[float]:
    """Return the finite values of a small numeric array of ``shape`` (a scalar: () or (1,))."""
    if a.dtype.kind not in "fiu" or (a.shape != shape and not (shape == () and a.shape == (1,))):
        raise damaged(f"has '{key}' of shape {a.shape} and dtype {a.dtype}, expected {shape}")
    values = [float(v) for v in a.ravel()]
    if not all(math.isfinite(v) for v in values):
        raise damaged(f"has '{key}' {values} that is not finite")
    return values


def _check_siblings(spec: GridSpec, path: Path, yaml_path: Path, server: _ServerYaml) -> None:
    """Refuse a map.npz whose folder's map.yaml or map.pgm describe another grid."""

    def close(a: float, b: float) -> bool:
        return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9)

    if not (
        close(spec.resolution, server.resolution)
        and close(spec.origin_x, server.origin[0])
        and close(spec.origin_y, server.origin[1])
    ):
        raise MapError(
            f"Map '{path}' (resolution {spec.resolution:g} m, origin ({spec.origin_x:g}, "
            f"{spec.origin_y:g})) does not match '{yaml_path}' (resolution "
            f"{server.resolution:g} m, origin ({server.origin[0]:g}, {server.origin[1]:g})); "
            "rebuild the map folder with 'thrunmap build-grid'."
        )
    image = server.image
    if not image.is_file():
        raise MapError(
            f"Map '{yaml_path}' names the image '{image}', which does not exist; rebuild the "
            "map folder with 'thrunmap build-grid'."
        )
    height, width = _image_shape(image)
    if (height, width) != spec.shape:
        raise MapError(
            f"Map '{path}' has {spec.rows} x {spec.cols} cells but '{image}' is "
            f"{height} x {width} pixels; rebuild the map folder with 'thrunmap build-grid'."
        )


def _image_shape(path: Path) -> tuple[int, int]:
    """Return an image's (height, width) from its header, checking a PGM's length too."""
    with open(path, "rb") as f:
        head = f.read(65536)
    if head.startswith(b"P5"):
        width, height, start = _pgm_header(head, path)
        size = path.stat().st_size
        if size < start + width * height:
            raise MapError(
                f"Image '{path}' is truncated ({size - start} of {width * height} pixels); "
                "export the map again."
            )
        return height, width
    from PIL import Image

    with _image_errors(path), Image.open(path) as img:  # reads the header only
        width, height = img.size
    return height, width


@contextmanager
def _image_errors(path: Path) -> Iterator[None]:
    """Turn PIL's failures on ``path`` into one-line MapErrors.

    Decompression-bomb warnings are silenced: the callers check the size themselves.
    """
    import warnings

    from PIL import Image, UnidentifiedImageError

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            yield
    except MapError:
        raise
    except FileNotFoundError:
        raise MapError(f"Image '{path}' does not exist; check the path.") from None
    except Image.DecompressionBombError as err:
        raise MapError(
            f"Image '{path}' is too large to decode ({err}); crop or downsample it."
        ) from None
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError, EOFError) as err:
        raise MapError(
            f"Image '{path}' is not a readable image ({type(err).__name__}: {err}); give a "
            "PNG or PGM map image."
        ) from None


@dataclass(frozen=True)
class _ServerYaml:
    """The checked fields of a map_server yaml."""

    image: Path
    resolution: float
    origin: tuple[float, float, float]
    occupied_thresh: float
    free_thresh: float
    negate: int
    mode: str


_MODES = ("trinary", "scale")


def _read_yaml(yaml_path: Path) -> _ServerYaml:
    """Read and check a map_server yaml (the image is not opened)."""

    def bad(why: str) -> MapError:
        return MapError(
            f"Map '{yaml_path}' is not a valid map_server yaml: {why}; fix it or export the "
            "map again."
        )

    try:
        text = Path(yaml_path).read_text()
    except FileNotFoundError:
        raise MapError(f"Map '{yaml_path}' does not exist; check the path.") from None
    except (OSError, UnicodeDecodeError) as err:
        raise MapError(f"Map '{yaml_path}' cannot be read ({err}).") from None
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise MapError(
            f"Map '{yaml_path}' is not a map_server yaml (YAML syntax error{where}); fix it or "
            "export the map again."
        ) from None
    if not isinstance(doc, dict):
        raise MapError(
            f"Map '{yaml_path}' is not a map_server yaml (not a mapping of keys); fix it or "
            "export the map again."
        )
    for key in ("image", "resolution", "origin", "occupied_thresh", "free_thresh"):
        if key not in doc:
            raise bad(f"it has no '{key}'")

    def number(key: str, value: Any) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise bad(f"'{key}' is {value!r}, not a number")
        if not math.isfinite(value):
            raise bad(f"'{key}' is {value!r}, not finite")
        return float(value)

    image = doc["image"]
    if not isinstance(image, str) or not image.strip():
        raise bad(f"'image' is {image!r}, not a file name")
    resolution = number("resolution", doc["resolution"])
    if resolution < MIN_MAP_RESOLUTION:
        raise bad(
            f"'resolution' is {resolution:g} m, not at least {MIN_MAP_RESOLUTION:g} m per pixel"
        )
    origin = doc["origin"]
    if not isinstance(origin, list) or len(origin) != 3:
        raise bad(f"'origin' is {origin!r}, expected [x, y, yaw]")
    ox, oy, yaw = (number("origin", v) for v in origin)
    if abs(yaw) > 1e-9:
        raise bad(f"'origin' has yaw {yaw:g}; only unrotated maps (yaw 0) are read")
    occ = number("occupied_thresh", doc["occupied_thresh"])
    free = number("free_thresh", doc["free_thresh"])
    for key, value in (("occupied_thresh", occ), ("free_thresh", free)):
        if not 0.0 <= value <= 1.0:
            raise bad(f"'{key}' is {value:g}, not in [0, 1]")
    if free > occ:
        raise bad(f"'free_thresh' {free:g} is above 'occupied_thresh' {occ:g}")
    negate = doc.get("negate", 0)
    if negate not in (0, 1) or isinstance(negate, float):
        raise bad(f"'negate' is {negate!r}, expected 0 or 1")
    mode = doc.get("mode", "trinary")
    if mode not in _MODES:
        raise bad(f"'mode' is {mode!r}, expected one of {', '.join(_MODES)}")
    return _ServerYaml(
        Path(yaml_path).parent / image, resolution, (ox, oy, yaw), occ, free, int(negate), mode
    )


def read_map_server(yaml_path: Path) -> tuple[GridSpec, NDArray[np.int8]]:
    """Load a map_server map (yaml + image) by map_server's rule.

    Parameters
    ----------
    yaml_path : Path
        The map's yaml (``image``, ``resolution``, ``origin``, thresholds, ``negate``,
        ``mode`` trinary or scale).

    Returns
    -------
    spec : GridSpec
        The map's geometry, metres, world frame.
    grid : (rows, cols) ndarray of int8
        100 occupied, 0 free, -1 unknown; row 0 at the lowest y.

    Raises
    ------
    MapError
        The yaml or its image is missing or malformed: a key missing, the resolution not
        finite or below :data:`~thrunmap.geometry.MIN_MAP_RESOLUTION`, the origin not three
        finite numbers with yaw 0, a threshold outside [0, 1], ``negate`` not 0 or 1; the
        image unreadable, truncated, empty, or larger than
        :data:`~thrunmap.geometry.MAX_GRID_CELLS` pixels.
    """
    doc = _read_yaml(Path(yaml_path))
    image = doc.image
    try:
        raw = image.read_bytes()
    except FileNotFoundError:
        raise MapError(
            f"Map '{yaml_path}': its image '{image}' does not exist; put it beside the yaml."
        ) from None
    except OSError as err:
        raise MapError(f"Map '{yaml_path}': its image '{image}' cannot be read ({err}).") from None
    pix = _read_pgm(raw, image) if raw.startswith(b"P5") else read_grey_image(image)
    p = pix.astype(np.float64) / 255.0 if doc.negate else (255.0 - pix) / 255.0
    out = np.full(pix.shape, -1, dtype=np.int8)
    out[p > doc.occupied_thresh] = 100
    out[p < doc.free_thresh] = 0
    grid = out[::-1]
    ox, oy, _ = doc.origin
    spec = GridSpec(doc.resolution, ox, oy, grid.shape[0], grid.shape[1])
    return spec, np.ascontiguousarray(grid)


def _pgm_header(raw: bytes, path: Path) -> tuple[int, int, int]:
    """Parse a binary (P5) 8-bit PGM header: width, height and where the pixels start."""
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
        raise MapError(
            f"Image '{path}' is not an 8-bit binary PGM (P5, maxval 255); save it as an 8-bit "
            "PGM or PNG."
        )
    if not (tokens[1].isdigit() and tokens[2].isdigit()):
        raise MapError(
            f"Image '{path}' has a damaged PGM header (size {tokens[1]!r} x {tokens[2]!r}); "
            "export the map again."
        )
    w, h = int(tokens[1]), int(tokens[2])
    if w < 1 or h < 1:
        raise MapError(f"Image '{path}' is {w} x {h} pixels: it holds no map.")
    check_grid_cells(h, w, f"Image '{path}' of {w} x {h} pixels", "crop or downsample it", MapError)
    return w, h, i + 1


def _read_pgm(raw: bytes, path: Path) -> NDArray[np.uint8]:
    """Decode a binary (P5) 8-bit PGM; comments allowed in the header."""
    w, h, start = _pgm_header(raw, path)
    data = raw[start : start + w * h]
    if len(data) != w * h:
        raise MapError(
            f"Image '{path}' is truncated ({len(data)} of {w * h} pixels); export the map again."
        )
    return np.frombuffer(data, dtype=np.uint8).reshape(h, w)


def read_grey_image(path: Path) -> NDArray[np.uint8]:
    """Read an image file (PNG, PGM, ...) as grey values, its size checked before decoding.

    Parameters
    ----------
    path : Path
        The image.

    Returns
    -------
    (height, width) ndarray of uint8
        Grey values, image rows from the top.

    Raises
    ------
    MapError
        The file is no readable image, is truncated, has no pixels, or has more than
        :data:`~thrunmap.geometry.MAX_GRID_CELLS` of them.
    """
    from PIL import Image

    with _image_errors(path), Image.open(path) as img:  # bomb warnings: checked below
        w, h = img.size
        if w < 1 or h < 1:
            raise MapError(f"Image '{path}' is {w} x {h} pixels: it holds no map.")
        check_grid_cells(
            h, w, f"Image '{path}' of {w} x {h} pixels", "crop or downsample it", MapError
        )
        grey = np.asarray(img.convert("L"), dtype=np.uint8)
    if grey.ndim != 2 or grey.size == 0:
        raise MapError(f"Image '{path}' has no pixels: it holds no map.")
    return grey
