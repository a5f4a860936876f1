"""On-disk cache of costmaps and goal potential fields.

Routes from many starts to one goal share one potential field. Entries are
keyed by a SHA-256 of the map's content (OccupancyGrid values, resolution,
origin), the parameters that shape them and, for fields, the goal cell, so a
changed map or parameter never reuses a stale entry. Files are ``.npy``
written atomically and read memory-mapped (path extraction touches only the
cells along the path). A damaged entry is ignored and recomputed: each entry
carries CRC-32s of its bytes, checked on every load. They guard against
damage (a truncated, zeroed or overwritten file), not against someone who can
write the cache folder, who could as well change the map itself.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import os
import shutil
import zlib
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor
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


#: Format of an entry's description file (bump when the layout changes).
ENTRY_VERSION = 2

#: Bytes per CRC-32 of an entry (slices are checked in parallel threads).
CHECKSUM_SLICE = 1 << 22


@dataclasses.dataclass(frozen=True)
class FieldCache:
    """A cache folder.

    Each entry is ``<kind>-<key>.npy`` (the array) plus ``<kind>-<key>.json``
    (written last: kind, key, the key's inputs, shape, dtype and the CRC-32
    of each 4 MiB slice of the array's bytes). An entry is used only when its description matches
    the request and the array's checksum matches; a bad entry (zeroed, NaN,
    random bytes, empty, a folder) is discarded, recomputed and noted in
    :attr:`notes`.

    Attributes
    ----------
    root : Path
        Folder holding the entries (created on first write).
    notes : list of str
        What was discarded, for the route's notes.
    """

    root: Path
    notes: list[str] = dataclasses.field(default_factory=list, compare=False)

    def check_writable(self) -> FieldCache:
        """Create the folder now and check it can be written (so a bad --cache fails up front).

        Folders created here are removed again when the check fails, so a
        failed run leaves no empty folder behind.

        Raises
        ------
        OutputError
            The folder cannot be created or is not writable.
        """
        missing = [p for p in (self.root, *self.root.parents) if not os.path.lexists(p)]
        try:
            self.root.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            _remove_empty(missing)
            raise OutputError(f"--cache {self.root}: cannot create the cache folder "
                              f"({exc.strerror}); choose a writable folder") from exc
        if not os.access(self.root, os.W_OK | os.X_OK):
            _remove_empty(missing)
            raise OutputError(f"--cache {self.root}: folder is not writable; choose a writable folder")
        return self

    def _file(self, kind: str, key: str, suffix: str = ".npy") -> Path:
        return self.root / f"{kind}-{key}{suffix}"

    def _discard(self, kind: str, key: str, why: str) -> None:
        for suffix in (".json", ".npy"):
            path = self._file(kind, key, suffix)
            try:
                if path.is_dir() and not path.is_symlink():
                    shutil.rmtree(path)
                elif os.path.lexists(path):
                    path.unlink()
            except OSError:
                pass
        self.notes.append(f"cache entry {kind}-{key[:12]}... was {why}: discarded and recomputed")

    def load(self, kind: str, key: str, shape: tuple[int, ...],
             inputs: Mapping[str, object] | None = None) -> np.ndarray | None:
        """The cached array (read-only, memory-mapped), or None when absent or bad.

        Parameters
        ----------
        kind, key : str
            The entry's name.
        shape : tuple of int
            The shape the caller expects.
        inputs : dict, optional
            What the key was computed from; must equal what was stored.
        """
        meta_path, path = self._file(kind, key, ".json"), self._file(kind, key)
        if not os.path.lexists(meta_path) and not os.path.lexists(path):
            return None
        try:
            meta = json.loads(meta_path.read_bytes()[:1 << 20])
            # copy-on-write: a writeable array (the compiled descent takes it as it is), never written back
            arr = np.load(path, mmap_mode="c", allow_pickle=False)
        except (OSError, ValueError, EOFError, TypeError) as exc:
            self._discard(kind, key, f"unreadable ({type(exc).__name__})")
            return None
        want = {"version": ENTRY_VERSION, "kind": kind, "key": key, "shape": list(shape),
                "inputs": _jsonable(inputs or {})}
        if not isinstance(meta, dict) or any(meta.get(k) != v for k, v in want.items()) \
                or meta.get("dtype") != str(arr.dtype) or tuple(arr.shape) != tuple(shape):
            self._discard(kind, key, "for other inputs or of another shape")
            return None
        if meta.get("crc32") != _checksum(arr):
            self._discard(kind, key, "damaged (checksum mismatch)")
            return None
        return arr

    def save(self, kind: str, key: str, array: np.ndarray,
             inputs: Mapping[str, object] | None = None) -> None:
        """Store an array and its description atomically (array first, description last).

        Raises
        ------
        OutputError
            The cache folder cannot be created or written.
        """
        self.check_writable()
        arr = np.ascontiguousarray(array)
        buf = io.BytesIO()
        np.save(buf, arr, allow_pickle=False)
        for suffix in (".json", ".npy"):  # a directory in the way is not ours to keep
            path = self._file(kind, key, suffix)
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path, ignore_errors=True)
        atomic_write_bytes(self._file(kind, key), buf.getvalue())
        meta = {"version": ENTRY_VERSION, "kind": kind, "key": key, "shape": list(arr.shape),
                "dtype": str(arr.dtype), "crc32": _checksum(arr), "inputs": _jsonable(inputs or {})}
        atomic_write_bytes(self._file(kind, key, ".json"), json.dumps(meta, sort_keys=True).encode())


def _checksum(arr: np.ndarray) -> list[int]:
    """CRC-32 of each :data:`CHECKSUM_SLICE`-byte slice of the array's bytes.

    The slices are summed in up to four threads (``zlib.crc32`` releases the
    GIL), straight from the array's buffer: a memory-mapped entry is read
    once, without a copy.
    """
    flat = np.ascontiguousarray(arr).reshape(-1).view(np.uint8)
    slices = [flat[i:i + CHECKSUM_SLICE].data for i in range(0, flat.size, CHECKSUM_SLICE)]
    if len(slices) < 2:
        return [zlib.crc32(s) for s in slices]
    with ThreadPoolExecutor(max_workers=min(4, os.cpu_count() or 1, len(slices))) as pool:
        return list(pool.map(zlib.crc32, slices))


def _jsonable(value: Mapping[str, object]) -> object:
    return json.loads(json.dumps(dict(value), sort_keys=True, default=str))


def _remove_empty(folders: list[Path]) -> None:
    for folder in folders:  # deepest first
        try:
            os.rmdir(folder)
        except OSError:
            break
