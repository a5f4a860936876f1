"""The one way nav compiles a kernel: numba ``njit`` with an on-disk cache when one can be written.

numba caches compiled kernels next to the module (``__pycache__``) or, when
that folder is read-only (an installed site-packages), in the per-user cache
folder (``~/.cache/numba``; ``NUMBA_CACHE_DIR`` overrides both). When no
writable place exists, numba refuses ``cache=True`` at decoration time;
:func:`compiled` then falls back to compiling once per process (a few seconds
on first use) instead of failing. numba itself is imported on the first call
of a kernel, so importing a nav module (e.g. for ``mapcal --help``) does not
load it. ``benchmarks/planning.py`` measures the compile and cache-load times.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, TypeVar, cast

__all__ = ["compiled"]

F = TypeVar("F", bound=Callable[..., Any])


def _jit(fn: Callable[..., Any]) -> Callable[..., Any]:
    from numba import njit

    try:
        return cast(Callable[..., Any], njit(cache=True, nogil=True)(fn))
    except RuntimeError:  # "cannot cache function ...: no locator available"
        return cast(Callable[..., Any], njit(nogil=True)(fn))


def compiled(fn: F) -> F:
    """``numba.njit(cache=True, nogil=True)`` on first call, or without the cache when none can be written.

    Parameters
    ----------
    fn : function
        A nopython-compatible function.

    Returns
    -------
    function
        Same signature; compiles (or loads from the cache) on its first call.
    """
    kernel: list[Callable[..., Any]] = []

    @functools.wraps(fn)
    def call(*args: Any) -> Any:
        if not kernel:
            kernel.append(_jit(fn))
        return kernel[0](*args)

    return cast(F, call)
