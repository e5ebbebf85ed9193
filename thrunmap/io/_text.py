"""Whitespace-separated numeric text files, line by line (TUM trajectories, relation files)."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator

from ..errors import ThrunmapError


def numeric_rows(
    text: str, *, count: int, bad_line: Callable[[int], ThrunmapError]
) -> Iterator[tuple[int, list[float]]]:
    """Yield ``(line number, values)`` for each line that is not blank or a ``#`` comment.

    Parameters
    ----------
    text : str
        The file's text.
    count : int
        How many numbers each line holds.
    bad_line : callable
        Makes the error for a line (its 1-based number) that is not ``count`` finite numbers.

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
        try:
            values = [float(v) for v in fields]
        except ValueError:
            values = []
        if len(values) != count or not all(math.isfinite(v) for v in values):
            raise bad_line(number)
        yield number, values
