"""numba's compiler for the few inner loops numpy cannot do fast, where numba imports.

Each compiled loop keeps a numpy or scipy path as its reference (tests hold the two equal) and
as the fallback where numba is missing (docs/install.md).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

__all__ = ["loader", "njit"]


def njit() -> Callable[[Any], Any] | None:
    """Return numba's ``njit(cache=True, nogil=True)`` decorator, or None without numba.

    ``cache``: the machine code is kept on disk beside the module (or in the user's cache
    folder), so a process loads rather than compiles it; ``nogil``: the loops run beside other
    threads.
    """
    try:
        import numba
    except ImportError:
        return None
    return numba.njit(cache=True, nogil=True)


def loader(loop: Callable[..., Any]) -> Callable[[], Any]:
    """Return a function that gives ``loop`` compiled by :func:`njit`, or None without numba.

    The loop is compiled (or loaded from the disk cache) on the first call and kept; the
    module that defines it imports without numba and without compiling.
    """

    @functools.cache
    def load() -> Any:
        compile_ = njit()
        return None if compile_ is None else compile_(loop)

    return load
