"""The one way nav compiles a kernel: numba ``njit`` with an on-disk cache when one can be written.

numba caches compiled kernels next to the module (``__pycache__``) or, when
that folder is read-only (an installed site-packages), in the per-user cache
folder (``~/.cache/numba``; ``NUMBA_CACHE_DIR`` overrides both). When no
writable place exists, numba refuses ``cache=True`` at decoration time;
:func:`compiled` then falls back to compiling once per process (a few seconds
on first use) instead of failing.

numba is imported on the first call of a kernel, so importing a nav module
(e.g. for ``mapcal --help``) does not load it. That first call costs about
1.3 s in a fresh process whatever the kernel (numba's import ~0.4 s and its
first dispatch ~0.9 s, measured on a trivial cached function; each further
kernel loads from the cache in ~0.01 s, so merging kernels would not help).
Paths that do not need a kernel avoid it: a route from a cached potential
field traces its path without numba (:func:`mapcal.nav.bucket_field.descend_padded`),
and :func:`preload_in_background` pays the cost in a thread while the main
thread reads the map (``mapcal navigate`` starts it at start-up, ``mapcal
route`` without ``--cache`` at its start). ``benchmarks/planning.py``
measures the compile and cache-load times.

The route's hot loops (the bucket-queue Dijkstra, the A* search, the
inflation pass and the path descent) also exist ahead of time, as the C
extension ``mapcal.nav._native`` built at install time when a C compiler is
present (``setup.py``; optional, so an install without a compiler still
works). :func:`kernel_engine` picks it
first: a fresh ``mapcal route`` then loads no JIT at all. Both engines run
the same steps in the same floating-point order and give identical fields
(``tests/nav/test_native.py``). ``MAPCAL_KERNELS=numba`` in the environment
forces the numba kernels (for comparisons).
"""

from __future__ import annotations

import functools
import importlib
import os
import sys
import threading
import warnings
from collections.abc import Callable
from types import ModuleType
from typing import Any, TypeVar, cast

__all__ = ["ENGINES", "compiled", "kernel_engine", "native_kernels", "numba_loaded",
           "preload_in_background"]

F = TypeVar("F", bound=Callable[..., Any])

_LOCK = threading.Lock()  # one thread compiles / loads a kernel at a time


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
            with _LOCK:
                if not kernel:
                    kernel.append(_jit(fn))
        return kernel[0](*args)

    return cast(F, call)


#: Kernel engines: "auto" (native when built, else numba), "native" (the C extension), "numba".
ENGINES = ("auto", "native", "numba")


@functools.cache
def native_kernels() -> ModuleType | None:
    """The C extension ``mapcal.nav._native``, or None when it was not built (or is switched off).

    ``MAPCAL_KERNELS=numba`` in the environment switches it off; ``auto``, ``native`` or
    unset leave it on, and any other value warns (once; a UserWarning, as the CLI silences
    RuntimeWarnings) that it is ignored.
    """
    choice = os.environ.get("MAPCAL_KERNELS", "").strip().lower()
    if choice == "numba":
        return None
    if choice not in ("", "auto", "native"):
        warnings.warn(f"MAPCAL_KERNELS={os.environ['MAPCAL_KERNELS']!r} is not one of "
                      f"{', '.join(ENGINES)}; using auto", UserWarning, stacklevel=2)
    try:
        return importlib.import_module("mapcal.nav._native")
    except ImportError:
        return None


def kernel_engine(engine: str = "auto") -> str:
    """The engine a kernel call uses: ``"native"`` or ``"numba"``.

    Parameters
    ----------
    engine : {"auto", "native", "numba"}
        ``"auto"``: the C extension when it is built, else numba.

    Raises
    ------
    ValueError
        For an unknown engine, or ``"native"`` when the extension is not built.
    """
    if engine not in ENGINES:
        raise ValueError(f"unknown kernel engine {engine!r}; use one of {', '.join(ENGINES)}")
    if engine == "numba":
        return "numba"
    if native_kernels() is not None:
        return "native"
    if engine == "native":
        raise ValueError("the C extension mapcal.nav._native is not built (no C compiler at install?)")
    return "numba"


def numba_loaded() -> bool:
    """Whether numba is already imported in this process (a kernel call then costs no start-up)."""
    return "numba" in sys.modules


def _preload() -> None:
    """Import numba and load the route's kernels (inflation merge, bucket Dijkstra, descent)."""
    try:
        import numpy as np

        from mapcal.nav.bucket_field import bucket_potential, descend_padded, pad_costs, traversal_lut
        from mapcal.nav.costmap import InflationParams, inflate
        from mapcal.nav.dijkstra import NavfnParams

        static = np.zeros((6, 6), dtype=np.uint8)
        static[0, 0] = 254
        cm = inflate(static, 0.05, InflationParams())
        padded = pad_costs(cm.costs)
        lut = traversal_lut(NavfnParams())
        pot = bucket_potential(padded, lut, (5, 5))
        descend_padded(pot, padded, lut, (5, 4), use_kernel=True)
    except Exception:  # a warm-up only: the real call reports any problem
        pass


def preload_in_background() -> threading.Thread | None:
    """Start loading numba and the route kernels in a thread; None when already loaded.

    The kernels' first call then finds them ready (or waits for the thread's
    lock instead of loading them a second time). numba's import and cache
    load run mostly in C (llvmlite) and overlap with the main thread's map
    reading and hashing. The thread is not a daemon: a process that ends
    early (a bad request, exit 2) waits for it rather than tearing down the
    interpreter under LLVM's initialisation, which aborted the process
    ("terminate called without an active exception", exit 134) in about one
    run in five.

    Returns
    -------
    threading.Thread or None
        The started thread (join it to wait), or None when numba is already
        loaded or the route's kernels are the C extension's (nothing to load).
    """
    if numba_loaded() or native_kernels() is not None:  # the C kernels need no start-up
        return None
    thread = threading.Thread(target=_preload, name="mapcal-numba-preload", daemon=False)
    thread.start()
    return thread
