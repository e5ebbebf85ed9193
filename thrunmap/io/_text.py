"""Checked reading shared by the file formats.

Whitespace-separated numeric text, line by line (TUM trajectories, relation files), and the
arrays of ``.npy`` and ``.npz`` files (maps, regions, plan tables, sensor models), whose headers
are checked against the file's size and against :data:`~thrunmap.geometry.MAX_GRID_CELLS`
before anything is allocated.
"""

from __future__ import annotations

import json
import math
import zipfile
import zlib
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np
from numpy.lib import format as npy_format
from numpy.typing import NDArray

from ..errors import ThrunmapError
from ..geometry import MAX_GRID_CELLS

__all__ = ["json_object", "load_npy", "load_npz", "numeric_rows"]

# What numpy and zipfile raise on damaged bytes.
_DAMAGED = (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zlib.error)


def numeric_rows(
    text: str, *, count: int, bad_line: Callable[[int, str], ThrunmapError]
) -> Iterator[tuple[int, list[float]]]:
    """Yield ``(line number, values)`` for each line that is not blank or a ``#`` comment.

    Parameters
    ----------
    text : str
        The file's text.
    count : int
        How many numbers each line holds.
    bad_line : callable
        Makes the error for a line that is not ``count`` finite numbers, from its 1-based
        number and what is wrong with it (e.g. "'nan' is not finite").

    Yields
    ------
    tuple of (int, list of float)
        The line's number and its ``count`` finite values.

    Raises
    ------
    ThrunmapError
        What ``bad_line`` makes, for the first bad line.
    """
    for number, line in enumerate(text.splitlines(), start=1):
        fields = line.split()
        if not fields or fields[0].startswith("#"):
            continue
        if len(fields) != count:
            raise bad_line(number, f"found {len(fields)} values")
        values: list[float] = []
        for field in fields:
            try:
                value = float(field)
            except ValueError:
                raise bad_line(number, f"{field[:20]!r} is not a number") from None
            if not math.isfinite(value):
                raise bad_line(number, f"{field[:20]!r} is not finite")
            values.append(value)
        yield number, values


def _header(fp: IO[bytes]) -> tuple[tuple[int, ...], np.dtype[Any], int]:
    """Read an ``.npy`` header: shape, dtype and the bytes of data it declares."""
    version = npy_format.read_magic(fp)
    if version == (1, 0):
        shape, _, dtype = npy_format.read_array_header_1_0(fp)
    elif version == (2, 0):
        shape, _, dtype = npy_format.read_array_header_2_0(fp)
    else:
        raise ValueError(f"npy format version {version}")
    if dtype.hasobject:
        raise ValueError("it holds Python objects")
    count = math.prod(shape)
    return shape, dtype, count * dtype.itemsize


def _check_header(
    name: str | None,
    fp: IO[bytes],
    size: int,
    max_elements: int,
    error: Callable[[str], ThrunmapError],
) -> None:
    """Check one array's header against the bytes that follow it and the size limit.

    ``name`` is the array's name in an ``.npz`` file, None for an ``.npy`` file itself.
    """
    array = f"array '{name}'" if name is not None else "array"
    try:
        shape, dtype, nbytes = _header(fp)
        start = fp.tell()
    except _DAMAGED as err:
        if name is None:
            raise error(f"is not an .npy file ({err})") from None
        raise error(f"has a damaged array '{name}' ({err})") from None
    count = math.prod(shape)
    if count > max_elements:
        raise error(
            f"declares an {array} of shape {shape} ({count:.3g} values), more than the limit "
            f"of {max_elements:.0e}"
        )
    if size - start != nbytes:
        raise error(
            f"is truncated or damaged (its {array} of shape {shape} and dtype {dtype} needs "
            f"{nbytes} bytes, the file holds {size - start})"
        )


def load_npz(
    path: Path,
    error: Callable[[str], ThrunmapError],
    *,
    max_elements: int = MAX_GRID_CELLS,
) -> dict[str, NDArray[Any]]:
    """Load every array of an ``.npz`` file, each header checked before it is read.

    Parameters
    ----------
    path : Path
        The file.
    error : callable
        Makes the error from what is wrong, a phrase to follow the file's name (e.g.
        "is truncated or not an .npz archive").
    max_elements : int
        The most values one array may hold.

    Returns
    -------
    dict of str to ndarray
        The arrays by name (without ``.npy``).

    Raises
    ------
    ThrunmapError
        What ``error`` makes: the file is empty, no zip archive, truncated or corrupt; an
        array holds objects, declares more data than it has, or more than ``max_elements``
        values.
    FileNotFoundError
        When the file does not exist (the caller names what to give instead).
    """
    size = Path(path).stat().st_size
    if size == 0:
        raise error("is empty (0 bytes)")
    try:
        with zipfile.ZipFile(path) as archive:
            for info in archive.infolist():
                name = info.filename.removesuffix(".npy")
                with archive.open(info) as member:
                    _check_header(name, member, info.file_size, max_elements, error)
    except ThrunmapError:
        raise
    except _DAMAGED as err:
        raise error(f"is truncated or not an .npz archive ({err})") from None
    try:
        with np.load(path, allow_pickle=False) as data:
            return {name: np.asarray(data[name]) for name in data.files}
    except _DAMAGED as err:
        raise error(f"has damaged data ({type(err).__name__}: {err})") from None


def load_npy(
    path: Path,
    error: Callable[[str], ThrunmapError],
    *,
    max_elements: int = MAX_GRID_CELLS,
) -> NDArray[Any]:
    """Load an ``.npy`` file, its header checked against its size before it is read.

    Parameters
    ----------
    path : Path
        The file.
    error : callable
        Makes the error from what is wrong, a phrase to follow the file's name.
    max_elements : int
        The most values the array may hold.

    Returns
    -------
    ndarray
        The array.

    Raises
    ------
    ThrunmapError
        What ``error`` makes: the file is empty or no ``.npy`` file, holds objects, declares
        more data than it has, or more than ``max_elements`` values.
    FileNotFoundError
        When the file does not exist.
    """
    size = Path(path).stat().st_size
    if size == 0:
        raise error("is empty (0 bytes)")
    with open(path, "rb") as f:
        _check_header(None, f, size, max_elements, error)
    try:
        return np.asarray(np.load(path, allow_pickle=False))
    except _DAMAGED as err:
        raise error(f"has damaged data ({type(err).__name__}: {err})") from None


def json_object(array: NDArray[Any], fail: Callable[[str], Exception]) -> dict[str, Any]:
    """Decode JSON text stored as a uint8 array in an npz (the files' metadata).

    Parameters
    ----------
    array : ndarray
        The stored bytes.
    fail : callable
        Makes the exception to raise from a reason ("has metadata that is not JSON text").

    Returns
    -------
    dict
        The decoded JSON object.
    """
    try:
        if array.dtype != np.uint8 or array.ndim != 1:
            raise ValueError(f"dtype {array.dtype}")
        meta = json.loads(array.tobytes().decode())
    except (ValueError, UnicodeDecodeError) as err:
        raise fail(f"has metadata that is not JSON text ({err})") from None
    if not isinstance(meta, dict):
        raise fail("has metadata that is not a JSON object")
    return meta
