"""Memory estimates before big steps: refuse with the figure rather than die.

Big steps (decoding a map image, building a costmap, a Dijkstra / A* field)
estimate the memory they need from the input's size and call
:func:`check_memory` before allocating. The limit is ``$MAPCAL_MAX_MEMORY``
(bytes, or with a K/M/G suffix, e.g. ``16G``), default :data:`DEFAULT_MAX_MEMORY`
(8 GiB), well under an ordinary workstation and never above 80 % of this
machine's physical memory.
"""

from __future__ import annotations

import os
import re

from mapcal.errors import InputError, SizeLimitError

#: Default memory limit, bytes (8 GiB).
DEFAULT_MAX_MEMORY = 8 << 30

_UNITS = {"": 1, "K": 1 << 10, "M": 1 << 20, "G": 1 << 30, "T": 1 << 40}


def _physical_memory() -> int | None:
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):  # pragma: no cover - not POSIX
        return None


def max_memory() -> int:
    """The memory limit in force, bytes (``$MAPCAL_MAX_MEMORY`` or the default).

    >>> os.environ["MAPCAL_MAX_MEMORY"] = "2G"; max_memory() == 2 << 30
    True
    >>> os.environ["MAPCAL_MAX_MEMORY"] = "lots"; max_memory()
    Traceback (most recent call last):
    ...
    mapcal.errors.InputError: MAPCAL_MAX_MEMORY must be a size > 0 ... got 'lots'
    >>> del os.environ["MAPCAL_MAX_MEMORY"]
    """
    given = os.environ.get("MAPCAL_MAX_MEMORY", "")
    raw = given.strip().upper().removesuffix("B")
    if raw:
        m = re.fullmatch(r"(\d{1,15})(?:\.(\d{1,6}))?\s*([KMGT]?)I?", raw)
        value = float(f"{m.group(1)}.{m.group(2) or 0}") * _UNITS[m.group(3)] if m else 0.0
        if value < 1:
            raise InputError(f"MAPCAL_MAX_MEMORY must be a size > 0 in bytes or with a K/M/G/T "
                             f"suffix (e.g. 16G), got {given!r}")
        return int(value)
    phys = _physical_memory()
    return min(DEFAULT_MAX_MEMORY, int(phys * 0.8)) if phys else DEFAULT_MAX_MEMORY


def format_bytes(n: float) -> str:
    """``1.5 GiB``-style size."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB"):
        if abs(n) < 1024 or unit == "TiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.1f} TiB"  # pragma: no cover


def check_memory(needed_bytes: float, step: str) -> None:
    """Refuse a step whose estimated memory exceeds :func:`max_memory`.

    Parameters
    ----------
    needed_bytes : float
        The step's estimated peak memory, bytes.
    step : str
        What the step is, for the message ("planning A* on 4000 x 4000 cells").

    Raises
    ------
    SizeLimitError
        Naming the step, the estimate, the limit and how to change it.
    """
    limit = max_memory()
    if needed_bytes > limit:
        raise SizeLimitError(f"{step} needs about {format_bytes(needed_bytes)} of memory, above "
                             f"the limit of {format_bytes(limit)}; use a smaller or coarser map, "
                             "or raise MAPCAL_MAX_MEMORY (e.g. MAPCAL_MAX_MEMORY=16G)")
