"""numba's compiler for the few inner loops numpy cannot do fast, where numba imports.

Each compiled loop keeps a numpy or scipy path as its reference (tests hold the two equal) and
as the fallback where numba is missing (docs/install.md).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__ = ["njit"]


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
