"""On-disk cache of costmaps and goal potential fields.

Routes from many starts to one goal share one potential field. Entries are
keyed by a SHA-256 of the map's content (OccupancyGrid values, resolution,
origin), the parameters that shape them and, for fields, the goal cell, so a
changed map or parameter never reuses a stale entry. Files are ``.npy``
written atomically and read memory-mapped (path extraction touches only the
cells along the path). A damaged entry is ignored and recomputed.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from mapcal.atomic import atomic_write_bytes
from mapcal.errors import OutputError

if TYPE_CHECKING:
    from _typeshed import DataclassInstance


def map_digest(grid: np.ndarray, resolution: float, origin: tuple[float, float, float]) -> str:
    """SHA-256 hex digest of an OccupancyGrid's values and geometry."""
    h = hashlib.sha256()
    h.update(json.dumps([list(grid.shape), str(grid.dtype), float(resolution),
                         [float(o) for o in origin]]).encode())
    h.update(np.ascontiguousarray(grid).tobytes())
    return h.hexdigest()


def params_digest(*params: DataclassInstance) -> str:
    """Short digest of frozen parameter dataclasses (field names and values)."""
    text = json.dumps([dataclasses.asdict(p) for p in params], sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclasses.dataclass(frozen=True)
class FieldCache:
    """A cache folder.

    Attributes
    ----------
    root : Path
        Folder holding the ``.npy`` entries (created on first write).
    """

    root: Path

    def check_writable(self) -> FieldCache:
        """Create the folder now and check it can be written (so a bad --cache fails up front).

        Raises
        ------
        OutputError
            The folder cannot be created or is not writable.
        """
        try:
            self.root.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"--cache {self.root}: cannot create the cache folder "
                              f"({exc.strerror}); choose a writable folder") from exc
        if not os.access(self.root, os.W_OK | os.X_OK):
            raise OutputError(f"--cache {self.root}: folder is not writable; choose a writable folder")
        return self

    def _file(self, kind: str, key: str) -> Path:
        return self.root / f"{kind}-{key}.npy"

    def load(self, kind: str, key: str, shape: tuple[int, ...]) -> np.ndarray | None:
        """The cached array (read-only, memory-mapped), or None when absent or damaged."""
        path = self._file(kind, key)
        if not path.is_file():
            return None
        try:
            arr = np.load(path, mmap_mode="r", allow_pickle=False)
        except (OSError, ValueError):
            return None
        return arr if tuple(arr.shape) == tuple(shape) else None

    def save(self, kind: str, key: str, array: np.ndarray) -> None:
        """Store an array atomically.

        Raises
        ------
        OutputError
            The cache folder cannot be created or written.
        """
        self.check_writable()
        buf = io.BytesIO()
        np.save(buf, np.ascontiguousarray(array), allow_pickle=False)
        atomic_write_bytes(self._file(kind, key), buf.getvalue())
