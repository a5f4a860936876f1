"""Safe outputs: one ``--out`` guard for every command, atomic folders and files.

Every command that writes a folder goes through :func:`prepare_output` (the
checks, before any work) and :func:`atomic_output_dir` (write into a
temporary folder beside the target, move it into place at the end). The
rules (DESIGN 5):

- ``--out`` is resolved first (``~``, ``..``, symbolic links); an empty name
  is refused, as is a dangling symbolic link.
- ``--out`` may not be, contain or lie inside the folder of any input (every
  file the command reads: map images named in YAML files, parameters,
  labels, bags ...), nor be the current folder or one of its parents. An
  input folder (a bag, a cache) is its own folder. An input that does not
  exist is left to its reader (which says "not found"); ``--out`` may only not
  be, contain or lie inside its path (a cache folder created later).
- An existing, non-empty ``--out`` needs ``--force``, and ``--force``
  replaces only a folder mapcal wrote: every output folder carries the
  marker file :data:`MARKER`. Any other folder is refused.
- The final move never replaces something that appeared at ``--out`` while
  the command ran, unless ``--force`` allowed replacing a mapcal folder at
  the start.
- A failure (an exception, Ctrl-C, SIGTERM via the CLI's handler) removes the
  temporary folder and any parent folder the guard created; the old output is
  left as it was.

A user's own file edited in place (``mapcal edit``'s layout) is saved with
:func:`atomic_replace_file`: through a symbolic link to its target, keeping the
file's permissions (and owner and group where allowed).
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import stat
import tempfile
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

from mapcal import __version__
from mapcal.errors import InputError, OutputError, short_repr

#: Marker file written into every output folder; ``--force`` replaces only folders holding it.
MARKER = ".mapcal-output"

#: The help text of every command's ``--force``.
FORCE_HELP = (f"replace an existing --out folder, only one that mapcal wrote (it holds a {MARKER} "
              "marker); any other folder is refused")

#: Inputs as the guard takes them: (name shown in messages, path), or a mapping name -> path.
Inputs = Mapping[str, "str | os.PathLike[str] | None"] | Iterable[
    "tuple[str, str | os.PathLike[str] | None]"]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _publish(path: Path, mode: int) -> None:
    """Give a temporary file or folder the permissions an ordinary create would (mode & ~umask)."""
    os.chmod(path, mode & ~_umask())


def _strerror(exc: OSError) -> str:
    return exc.strerror or type(exc).__name__


def _resolve(path: str | os.PathLike[str], option: str) -> Path:
    """Absolute, ``~``-expanded, symlink-free path; OSErrors become one-line errors."""
    text = os.fspath(path)
    if not str(text).strip():
        raise OutputError(f"{option} is empty; give a folder name (an empty name would mean "
                          "the current folder)")
    try:
        return Path(text).expanduser().resolve()
    except (OSError, RuntimeError) as exc:
        why = _strerror(exc) if isinstance(exc, OSError) else "symbolic link loop"
        raise OutputError(f"{option} {short_repr(str(text))}: cannot resolve the path ({why})") from exc


def _exists(path: Path, option: str, error: type[Exception] = OutputError) -> bool:
    """``path.exists()`` (following links), with ENAMETOOLONG / EACCES as a one-line error."""
    try:
        os.stat(path)
    except FileNotFoundError:
        return False
    except NotADirectoryError:
        return False
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            return False
        raise error(f"{option} {short_repr(str(path))}: cannot be checked "
                    f"({_strerror(exc)})") from exc
    return True


def _is_within(path: Path, folder: Path) -> bool:
    """True when ``path`` is ``folder`` or lies below it (both resolved)."""
    return path == folder or folder in path.parents


def referenced_image(yaml_path: str | os.PathLike[str]) -> Path | None:
    """The image file a map or layout YAML names (``image:``, relative to the YAML), or None.

    Used to collect a command's inputs before it runs; a YAML that cannot be
    read gives None (the reader reports it properly later).
    """
    from mapcal.imageio import load_yaml_mapping

    try:
        data = load_yaml_mapping(yaml_path, what="YAML file")
    except (InputError, OSError):
        return None
    name = data.get("image")
    if not isinstance(name, str) or not name.strip():
        return None
    p = Path(name).expanduser()
    return p if p.is_absolute() else Path(os.fspath(yaml_path)).expanduser().parent / p


def with_images(name: str, yaml_path: str | os.PathLike[str] | None) -> list[tuple[str, Path]]:
    """``[(name, yaml), (name + " image", image)]`` for a map / layout YAML (empty for None)."""
    if yaml_path is None:
        return []
    out: list[tuple[str, Path]] = [(name, Path(yaml_path))]
    image = referenced_image(yaml_path)
    if image is not None:
        out.append((f"{name}'s image", image))
    return out


@dataclass(frozen=True)
class OutputTarget:
    """An output folder that passed the guard (see :func:`prepare_output`).

    Attributes
    ----------
    path : Path
        The folder, resolved (absolute, no symbolic links).
    given : str
        The name as the user gave it, for messages.
    option : str
        The option that named it (``--out``).
    state : str
        What was there at the check: ``"absent"``, ``"empty"`` (an empty
        folder) or ``"mapcal"`` (a folder mapcal wrote; replaced only because
        ``force`` was given).
    """

    path: Path
    given: str
    option: str
    state: str


def _iter_inputs(inputs: Inputs | None) -> list[tuple[str, str | os.PathLike[str]]]:
    if inputs is None:
        return []
    items = inputs.items() if isinstance(inputs, Mapping) else inputs
    return [(str(name), p) for name, p in items if p is not None and os.fspath(p) != ""]


def _check_missing_input(out: Path, shown: str, option: str, name: str,
                         src: str | os.PathLike[str], resolved: Path) -> None:
    """The guard for an input that does not exist (yet): only its own path is protected.

    A missing input file has no data to lose, and its reader reports it as not
    found; a missing folder (a ``--cache`` the command creates) is a folder, not
    a file whose parent would be protected. Either way ``out`` may not be the
    path, contain it or lie inside it: the command would create one inside the other.
    """
    if not (_is_within(resolved, out) or _is_within(out, resolved)):
        return
    what = ("is" if resolved == out else "contains" if _is_within(resolved, out)
            else "lies inside")
    raise OutputError(f"{option} {shown}: {what} the input {name} {short_repr(str(src), 300)} "
                      "(which does not exist yet); outputs go to a new folder outside the inputs")


def prepare_output(out: str | os.PathLike[str], *, inputs: Inputs | None = None,
                   force: bool = False, option: str = "--out") -> OutputTarget:
    """Check that ``out`` may receive a command's outputs; the one ``--out`` guard.

    Parameters
    ----------
    out : path-like
        The output folder as given (``~`` and relative paths allowed).
    inputs : mapping or iterable of (name, path), optional
        Every file (or folder, e.g. a ROS 2 bag or a scenario) the command
        reads, named as the user knows them (``"--map"``, ``"--map's image"``).
        ``None`` entries are skipped. An existing folder is protected as
        itself, an existing file through its folder; an input that does not
        exist protects only its own path (``out`` may not be, contain or lie
        inside it), so that its reader reports a missing file as not found and
        a cache folder the command will create is judged as a folder.
    force : bool
        Allow replacing an existing folder that mapcal wrote (holds :data:`MARKER`).
    option : str
        The option name used in messages.

    Returns
    -------
    OutputTarget
        Pass it to :func:`atomic_output_dir`.

    Raises
    ------
    OutputError
        ``out`` is empty, a dangling link, a file, the current folder or one of
        its parents, is / contains / lies inside an input's folder, is
        non-empty without ``force``, or (with ``force``) was not written by mapcal.
    InputError
        An input path cannot be checked (name too long, permission denied).
    """
    given = os.fspath(out)
    shown = short_repr(str(given), 300)
    if isinstance(given, str) and not given.strip():
        raise OutputError(f"{option} is empty; give a folder name (an empty name would mean the "
                          "current folder)")
    raw = Path(given).expanduser()
    if os.path.islink(raw) and not _exists(raw, option):
        raise OutputError(f"{option} {shown}: is a symbolic link to a missing "
                          f"{short_repr(os.readlink(raw))}; remove the link or choose another path")
    path = _resolve(given, option)
    try:
        cwd = Path.cwd().resolve()
    except OSError:  # the current folder was removed: nothing to protect there
        cwd = None
    if path.parent == path or (cwd is not None and _is_within(cwd, path)):
        raise OutputError(f"{option} {shown}: is the current folder or one of its parents "
                          f"({path}); choose a new folder for the outputs")
    for name, src in _iter_inputs(inputs):
        raw_src = Path(os.fspath(src)).expanduser()
        present = _exists(raw_src, f"{name}", InputError)
        try:
            resolved = raw_src.resolve()
        except (OSError, RuntimeError) as exc:
            raise InputError(f"{name} {short_repr(str(src), 300)}: cannot resolve the path") from exc
        if not present:
            _check_missing_input(path, shown, option, name, src, resolved)
            continue
        folder = resolved if resolved.is_dir() else resolved.parent
        if _is_within(folder, path):
            what = "is" if folder == path else "contains"
            raise OutputError(f"{option} {shown}: {what} the folder of the input {name} "
                              f"{short_repr(str(src), 300)}; outputs go to a new folder outside "
                              "the inputs' folders")
        if _is_within(path, folder):
            raise OutputError(f"{option} {shown}: lies inside the folder of the input {name} "
                              f"{short_repr(str(src), 300)} ({folder}); choose a folder outside the "
                              "inputs' folders")
    state = "absent"
    if _exists(path, option):
        if not path.is_dir():
            raise OutputError(f"{option} {shown}: exists and is not a folder; choose another path")
        try:
            entries = [e.name for e in os.scandir(path)]
        except OSError as exc:
            raise OutputError(f"{option} {shown}: cannot list the folder ({_strerror(exc)})") from exc
        if not entries:
            state = "empty"
        elif not force:
            raise OutputError(f"{option} {shown}: folder exists and is not empty; choose another "
                              "path or pass --force (which replaces only a folder mapcal wrote)")
        elif MARKER not in entries:
            raise OutputError(f"{option} {shown}: --force replaces only a folder mapcal wrote "
                              f"(one holding {MARKER}), and this one was not; remove it yourself "
                              "or choose another path")
        else:
            state = "mapcal"
    return OutputTarget(path=path, given=str(given), option=option, state=state)


def check_output_file(out: str | os.PathLike[str], force: bool,
                      inputs: dict[str, str | os.PathLike[str] | None]) -> Path:
    """The ``--out`` guard for a command that writes one file (``mapcal vlp``'s CSV).

    Refuses an output file that is an input or lies inside an input folder, is a folder,
    exists (unless ``force``), or whose path has a file where a folder would be. A
    missing folder is fine: :func:`write_output_file` creates it (as
    :func:`atomic_output_dir` creates an output folder's parents). Paths are resolved as
    :func:`prepare_output` resolves them (empty names and unresolvable paths are errors).

    Parameters
    ----------
    out : path-like
        The file to write.
    force : bool
        Allow replacing an existing file (never an input).
    inputs : dict
        Option name -> path of each input (None entries are skipped).

    Raises
    ------
    OutputError
    """
    o = Path(out)
    ro = _resolve(out, "--out")
    for name, path in inputs.items():
        if path is None:
            continue
        rp = _resolve(path, name)
        if ro == rp or (rp.is_dir() and _is_within(ro, rp)):
            raise OutputError(f"--out {o}: is or lies inside the input {name} {path}; write the "
                              "file elsewhere")
    if ro.is_dir():
        raise OutputError(f"--out {o}: is a folder; give the file to write, e.g. vlp.csv")
    if _exists(ro, "--out") and not force:
        raise OutputError(f"--out {o}: exists; choose another path or pass --force")
    for parent in ro.parents:
        if os.path.lexists(parent):
            if not parent.is_dir():
                raise OutputError(f"--out {o}: {parent} is a file, not a folder; choose another "
                                  "path")
            break
    return o


def write_output_file(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write a command's output file atomically, creating its missing folders.

    The folders created are removed again when the write fails, as
    :func:`atomic_output_dir` does for an output folder's parents.

    Raises
    ------
    OutputError
        A folder cannot be created or the file cannot be written.
    """
    target = Path(path)
    created = _missing_parents(target.absolute())
    try:
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"--out {short_repr(str(target), 300)}: cannot create the folder "
                              f"{target.parent} ({_strerror(exc)}); choose a writable "
                              "location") from exc
        atomic_write_bytes(target, data)
        created = []
    finally:
        _remove_created(created)
    return target


def check_output_dir(out_dir: str | os.PathLike[str], force: bool = False) -> Path:
    """Check ``out_dir`` with :func:`prepare_output` (no inputs) and return it resolved."""
    return prepare_output(out_dir, force=force).path


def _missing_parents(path: Path) -> list[Path]:
    """The ancestors of ``path`` that do not exist, nearest first."""
    missing = []
    for parent in path.parents:
        if os.path.lexists(parent):
            break
        missing.append(parent)
    return missing


def _remove_created(folders: list[Path]) -> None:
    for folder in folders:  # nearest first: each is empty once its child is gone
        with contextlib.suppress(OSError):
            os.rmdir(folder)


def _temp_dir(parent: Path, tag: str) -> Path:
    """A private temporary folder in ``parent`` whose name stays well below 255 bytes."""
    return Path(tempfile.mkdtemp(prefix=f".mapcal-{tag}-", dir=parent))


def _commit(tmp: Path, target: OutputTarget) -> None:
    """Move ``tmp`` to ``target.path`` under the rules of :func:`prepare_output`."""
    out, shown = target.path, short_repr(target.given, 300)
    appeared = OutputError(f"{target.option} {shown}: something appeared there while mapcal ran; "
                           "nothing was replaced and the new outputs were discarded; run again "
                           "with another --out")
    if target.state == "mapcal":
        if not (out / MARKER).is_file():
            raise appeared
        old = _temp_dir(out.parent, "old")
        try:
            os.replace(out, old / "x")
            try:
                os.replace(tmp, out)
            except OSError:
                os.replace(old / "x", out)
                raise
        finally:
            shutil.rmtree(old, ignore_errors=True)
        return
    if target.state == "empty":
        try:
            os.rmdir(out)  # only succeeds while it is still empty
        except FileNotFoundError:
            pass
        except OSError as exc:
            raise appeared from exc
    try:
        os.mkdir(out)  # claim the name: fails if anything appeared meanwhile
    except FileExistsError as exc:
        raise appeared from exc
    try:
        os.replace(tmp, out)  # replaces our own empty claim
    except OSError:
        with contextlib.suppress(OSError):
            os.rmdir(out)
        raise


@contextlib.contextmanager
def atomic_output_dir(out_dir: OutputTarget | str | os.PathLike[str],
                      force: bool = False) -> Iterator[Path]:
    """Yield a temporary folder that becomes the output folder when the block succeeds.

    Parameters
    ----------
    out_dir : OutputTarget or path-like
        A target from :func:`prepare_output` (the usual way: it has checked
        the inputs), or a path, which is checked here without inputs.
    force : bool
        With a path: as in :func:`prepare_output`; ignored for a target.

    The temporary folder is created beside the output (same file system, so
    the final move is a rename), holds the :data:`MARKER` file and gets the
    permissions a plain ``mkdir`` would give. On an exception (or
    KeyboardInterrupt) it is removed, with any parent folder created for it,
    and the old output is left as it was.

    Raises
    ------
    OutputError
        The folder cannot be created or moved into place (read-only folder,
        something appeared at the path meanwhile).
    """
    target = out_dir if isinstance(out_dir, OutputTarget) else prepare_output(out_dir, force=force)
    out, shown = target.path, short_repr(target.given, 300)
    created = _missing_parents(out)
    tmp: Path | None = None
    try:
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
            tmp = _temp_dir(out.parent, "tmp")
            _publish(tmp, 0o777)  # mkdtemp makes it private (0700); outputs are for sharing
            (tmp / MARKER).write_text(f"written by mapcal {__version__}; `--force` may replace "
                                      "this folder\n", encoding="utf-8")
        except OSError as exc:
            raise OutputError(f"{target.option} {shown}: cannot create a folder in {out.parent} "
                              f"({_strerror(exc)}); choose a writable location") from exc
        yield tmp
        try:
            _commit(tmp, target)
        except OSError as exc:
            raise OutputError(f"{target.option} {shown}: cannot move the outputs into place "
                              f"({_strerror(exc)}); nothing was changed there") from exc
        tmp = None
        created = []
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        _remove_created(created)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder, then rename."""
    target = Path(path)
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=".mapcal-tmp-", dir=target.parent)
    except OSError as exc:
        raise OutputError(f"{target}: cannot write there ({_strerror(exc)})") from exc
    # mkstemp makes it private (0600)
    _fill_and_rename(fd, tmp_name, target, data, lambda name: _publish(Path(name), 0o666))
    return target


def _fill_and_rename(fd: int, tmp_name: str, target: Path, data: bytes,
                     set_mode: Callable[[str], None], durable: bool = False) -> None:
    """Write ``data`` to the temporary file (``fd``, ``tmp_name``) beside ``target``, give it
    its mode (``set_mode``), and rename it onto ``target``; ``durable``: fsync before the
    rename. Any failure removes the temporary file and propagates."""
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            if durable:
                fh.flush()
                os.fsync(fh.fileno())
        set_mode(tmp_name)
        os.replace(tmp_name, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp_name)
        raise


def _keep_owner(tmp_name: str, old: os.stat_result) -> None:
    """Give the temporary file the owner and group of the file it replaces, where allowed.

    Only root may give a file to another user; an ordinary user may still set a
    group they belong to. What is not allowed is left as created (the saving user).
    """
    chown = getattr(os, "chown", None)
    if chown is None:  # pragma: no cover - Windows has no owners to keep
        return
    st = os.stat(tmp_name)
    if (st.st_uid, st.st_gid) == (old.st_uid, old.st_gid):
        return
    try:
        chown(tmp_name, old.st_uid, old.st_gid)
    except OSError:
        with contextlib.suppress(OSError):
            chown(tmp_name, -1, old.st_gid)


def atomic_replace_file(path: str | os.PathLike[str], data: bytes) -> Path:
    """Replace a user's file with ``data`` atomically, as an editor saves it in place.

    Unlike :func:`atomic_write_bytes` (made for new files in an output folder):

    - a symbolic link is written through: the file replaced is the link's final
      target, and the temporary file is made in the target's folder (so the
      rename stays on one file system); the link itself is left as it is;
    - the replaced file's permission bits are kept, and its owner and group
      where the saving user may set them (see :func:`_keep_owner`); a file
      that did not exist gets the ordinary ``0o666 & ~umask``;
    - the data is flushed to disk (``fsync``) before the rename.

    A failure at any step removes the temporary file and leaves the old file
    as it was. Hard links to the old file keep the old contents (the rename
    gives the name a new inode), and ACLs or extended attributes are not copied.

    Parameters
    ----------
    path : path-like
        The file to replace (or create), or a symbolic link to it.
    data : bytes
        The new contents.

    Returns
    -------
    Path
        The file written (the link's target for a link).

    Raises
    ------
    OutputError
        The target is not a regular file, its folder cannot be written, or the
        write fails (disk full ...); the old file is then unchanged.
    """
    given = Path(os.fspath(path))
    target = Path(os.path.realpath(given))
    try:
        old: os.stat_result | None = os.stat(target)
    except FileNotFoundError:
        old = None
    except OSError as exc:
        raise OutputError(f"{given}: cannot be checked ({_strerror(exc)})") from exc
    if old is not None and not stat.S_ISREG(old.st_mode):
        raise OutputError(f"{given}: {target} is not a regular file; nothing was written")
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=".mapcal-tmp-", dir=target.parent)
    except OSError as exc:
        raise OutputError(f"{given}: cannot write in {target.parent} ({_strerror(exc)})") from exc

    def set_mode(name: str) -> None:
        if old is None:
            _publish(Path(name), 0o666)
        else:
            _keep_owner(name, old)
            os.chmod(name, stat.S_IMODE(old.st_mode))  # after chown, which may clear set-id bits

    try:
        _fill_and_rename(fd, tmp_name, target, data, set_mode, durable=True)
    except OSError as exc:
        raise OutputError(f"{given}: cannot save ({_strerror(exc)}); the file was left as it "
                          "was") from exc
    return target
