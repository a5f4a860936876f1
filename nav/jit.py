"""The one way nav compiles a kernel: numba ``njit`` with an on-disk cache when one can be written.

numba caches compiled kernels next to the module (``__pycache__``) or, when
that folder is read-only (an installed site-packages), in the per-user cache
folder (``~/.cache/numba``; ``NUMBA_CACHE_DIR`` overrides both). When no
writable place exists, numba refuses ``cache=True`` at decoration time;
:func:`compiled` then falls back to compiling once per process (a few seconds
on first use) instead of failing the import. ``benchmarks/planning.py``
measures the compile and cache-load times.
"""

from __future__ import annotations

from typing import Callable, TypeVar, cast

from numba import njit

__all__ = ["compiled"]

F = TypeVar("F", bound=Callable[..., object])


def compiled(fn: F) -> F:
    """``numba.njit(cache=True, nogil=True)``, or without the cache when none can be written.

    Parameters
    ----------
    fn : function
        A nopython-compatible function.

    Returns
    -------
    numba dispatcher
        Compiled lazily on the first call.
    """
    try:
        return cast(F, njit(cache=True, nogil=True)(fn))
    except RuntimeError:  # "cannot cache function ...: no locator available"
        return cast(F, njit(nogil=True)(fn))
