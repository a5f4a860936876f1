"""Atomic outputs: write into a temporary folder, move into place at the end.

A failed run leaves no half-written output folder behind and never touches
its inputs.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from mapcal.errors import OutputError


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _publish(path: Path, mode: int) -> None:
    """Give a temporary file or folder the permissions an ordinary create would (mode & ~umask)."""
    os.chmod(path, mode & ~_umask())


def check_output_dir(out_dir: str | os.PathLike[str], force: bool = False) -> Path:
    """Check that ``out_dir`` can receive outputs and return it as a Path.

    Raises :class:`OutputError` when it exists and is a file, or is a non-empty
    folder and ``force`` is false.
    """
    out = Path(out_dir)
    if out.exists():
        if not out.is_dir():
            raise OutputError(f"--out {out}: exists and is not a folder; choose another path")
        if any(out.iterdir()) and not force:
            raise OutputError(
                f"--out {out}: folder exists and is not empty; choose another path or pass --force"
            )
    return out


@contextlib.contextmanager
def atomic_output_dir(out_dir: str | os.PathLike[str], force: bool = False) -> Iterator[Path]:
    """Yield a temporary folder that replaces ``out_dir`` when the block succeeds.

    The temporary folder is created beside ``out_dir`` (same file system, so
    the final move is a rename) with the permissions a plain ``mkdir`` would give. On an exception it is
    removed and ``out_dir`` is left as it was. With ``force`` an existing ``out_dir`` is
    replaced; without it, a non-empty ``out_dir`` raises :class:`OutputError`
    before anything is written.
    """
    out = check_output_dir(out_dir, force).absolute()
    parent = out.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=parent))
        _publish(tmp, 0o777)  # mkdtemp makes it private (0700); outputs are for sharing
    except OSError as exc:
        raise OutputError(f"--out {out}: cannot create a folder there ({exc.strerror})") from exc
    try:
        yield tmp
        if out.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=parent))
            os.replace(out, old / "x")
            os.replace(tmp, out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, out)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder, then rename."""
    target = Path(path)
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.tmp-", dir=target.parent)
    except OSError as exc:
        raise OutputError(f"{target}: cannot write there ({exc.strerror})") from exc
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        _publish(Path(tmp_name), 0o666)  # mkstemp makes it private (0600)
        os.replace(tmp_name, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp_name)
        raise
    return target
