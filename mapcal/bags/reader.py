"""Open ROS 1 / ROS 2 bags with ``rosbags`` and list what they hold (DESIGN 4.8).

One bag reader for every format ``rosbags`` knows: a ROS 1 ``.bag``, a ROS 2
folder with ``metadata.yaml`` (sqlite3 or mcap storage), or a bare ``.db3`` /
``.mcap`` file. Message definitions embedded in the bag are used; bags without
them (rosbag2 before Iron) are decoded with the ROS 2 Humble standard types
plus the ``.msg`` files given as ``msg_defs``.

Every failure of the library on a damaged or foreign file becomes a
:class:`~mapcal.errors.BagError` naming the file; nothing else is caught.
"""

from __future__ import annotations

import contextlib
import os
import re
import sqlite3
import struct
import tempfile
from collections import Counter
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mapcal.errors import BagError

#: Storage names of ``bag-info`` (DESIGN 4.8).
STORAGES = ("rosbag1", "sqlite3", "mcap")

_MAGIC = {b"#ROSBAG V2.0": "rosbag1", b"\x89MCAP": "mcap", b"SQLite format 3\x00": "sqlite3"}
#: The file name ending ``rosbags`` chooses its reader by, per storage.
SUFFIXES = {"rosbag1": ".bag", "mcap": ".mcap", "sqlite3": ".db3"}
_MSG_PATH = re.compile(r"(?P<pkg>[A-Za-z][\w]*)/msg/(?P<name>[A-Z]\w*)\.msg$")


def _library_errors() -> tuple[type[BaseException], ...]:
    """Exceptions ``rosbags`` raises on damaged or foreign input (its own and the low-level ones)."""
    from rosbags.highlevel import AnyReaderError
    from rosbags.rosbag1 import ReaderError as Reader1Error
    from rosbags.rosbag2 import ReaderError as Reader2Error
    from rosbags.typesys import TypesysError

    return (AnyReaderError, Reader1Error, Reader2Error, TypesysError, struct.error,
            sqlite3.Error, EOFError, OSError, ValueError, KeyError, IndexError, UnicodeDecodeError)


def bag_source(path: str | os.PathLike[str]) -> Path:
    """What to open for ``path``: the path itself, or the one data file of a folder without metadata.

    A folder that holds a single ``.db3`` / ``.mcap`` file but no ``metadata.yaml``
    (a bare recording copied into a folder) is read as that file.

    Raises
    ------
    BagError
        A folder without ``metadata.yaml`` that holds several data files.
    """
    p = Path(os.fspath(path))
    if p.is_dir() and not (p / "metadata.yaml").is_file():
        files = sorted(f for f in p.iterdir() if f.suffix in (".db3", ".mcap") and f.is_file())
        if len(files) == 1:
            return files[0]
        if len(files) > 1:
            names = ", ".join(f.name for f in files[:5])
            raise BagError(f"{p}: folder has no metadata.yaml and several data files ({names}); "
                           "pass one of them")
    return p


def detect_storage(path: str | os.PathLike[str]) -> str:
    """Storage of a bag from its bytes: ``rosbag1``, ``sqlite3`` or ``mcap``.

    Parameters
    ----------
    path : path-like
        A ROS 1 ``.bag``, a bare ``.db3`` / ``.mcap`` file, or a rosbag2 folder
        (its ``metadata.yaml`` names the storage; else its first data file decides).

    Raises
    ------
    BagError
        Missing path, or a file that is none of the three formats.
    """
    p = Path(os.fspath(path))
    if p.is_dir():
        files = sorted(f for f in p.iterdir() if f.suffix in (".db3", ".mcap"))
        meta = p / "metadata.yaml"
        if not meta.is_file() and not files:
            inside = sorted(f.name for f in p.iterdir()
                            if f.suffix == ".bag" or (f / "metadata.yaml").is_file())
            hint = f"; it holds {', '.join(inside[:5])}: pass one of them" if inside else ""
            raise BagError(f"{p}: folder is not a ROS 2 bag (no metadata.yaml, no .db3 or .mcap "
                           f"file); pass the bag folder, a .bag, .db3 or .mcap file{hint}")
        if files:
            return detect_storage(files[0])
        raise BagError(f"{p}: metadata.yaml names no data file beside it; the bag is incomplete")
    if not p.is_file():
        raise BagError(f"{p}: no such bag file or folder")
    with p.open("rb") as fh:
        head = fh.read(16)
    for magic, name in _MAGIC.items():
        if head.startswith(magic):
            return name
    raise BagError(f"{p}: not a ROS bag (starts with {head[:12]!r}; a ROS 1 bag starts with "
                   "'#ROSBAG V2.0', an MCAP file with 0x89 'MCAP', a .db3 with 'SQLite format 3')")


def msg_types_from_files(paths: Sequence[str | os.PathLike[str]]) -> dict[str, Any]:
    """Message types from ``.msg`` files, for bags without embedded definitions (``--msg-def``).

    Parameters
    ----------
    paths : sequence of path-like
        ``.msg`` files or folders searched recursively for them; the type name
        comes from the path ``<pkg>/msg/<Name>.msg``.

    Returns
    -------
    dict
        rosbags field definitions by type name (``pkg/msg/Name``).

    Raises
    ------
    BagError
        A path that does not exist, a file not laid out as ``pkg/msg/Name.msg``,
        a folder without ``.msg`` files, or a definition rosbags cannot parse.
    """
    from rosbags.typesys import TypesysError, get_types_from_msg

    types: dict[str, Any] = {}
    for raw in paths:
        p = Path(os.fspath(raw))
        if p.is_dir():
            files = sorted(p.rglob("*.msg"))
            if not files:
                raise BagError(f"--msg-def {p}: folder holds no .msg file")
        elif p.is_file():
            files = [p]
        else:
            raise BagError(f"--msg-def {p}: no such file or folder")
        for f in files:
            m = _MSG_PATH.search(f.resolve().as_posix())
            if m is None:
                raise BagError(f"--msg-def {f}: the type name comes from the path "
                               "'<package>/msg/<Name>.msg'; put the file in such folders")
            name = f"{m['pkg']}/msg/{m['name']}"
            try:
                types.update(get_types_from_msg(f.read_text(encoding="utf-8"), name))
            except (TypesysError, UnicodeDecodeError) as exc:
                raise BagError(f"--msg-def {f}: not a valid .msg definition ({exc})") from None
    return types


@dataclass(frozen=True)
class BagTopic:
    """One topic of a bag (all its connections / publishers merged).

    Attributes
    ----------
    name : str
    type : str
        Message type, ROS 2 spelling (``geometry_msgs/msg/PoseStamped``).
    count : int
        Messages on the topic.
    decodable : bool
        True when the bag or the given definitions describe the type.
    """

    name: str
    type: str
    count: int
    decodable: bool


@dataclass
class Bag:
    """An open bag: its reader, storage and topics. Use :func:`open_bag`."""

    path: Path
    storage: str
    reader: Any                  # rosbags.highlevel.AnyReader (typed loosely: optional import)
    errors: tuple[type[BaseException], ...] = field(repr=False, default=())
    notes: tuple[str, ...] = ()  # facts about the file worth reporting (a misleading extension)

    @property
    def is_ros2(self) -> bool:
        """True for ROS 2 bags."""
        return bool(self.reader.is2)

    @property
    def start_ns(self) -> int:
        """First receive time, nanoseconds (the bag's clock, not the header stamps)."""
        return int(self.reader.start_time) if self.reader.message_count else 0

    @property
    def end_ns(self) -> int:
        """Last receive time, nanoseconds (rosbags' ``end_time`` is one past it)."""
        return int(self.reader.end_time) - 1 if self.reader.message_count else 0

    @property
    def embedded_definitions(self) -> bool:
        """True when the bag carries its message definitions (else standard types are assumed)."""
        from rosbags.interfaces import MessageDefinitionFormat

        return any(c.msgdef.format != MessageDefinitionFormat.NONE for c in self.reader.connections)

    def decodable(self, msgtype: str) -> bool:
        """Whether messages of ``msgtype`` can be decoded."""
        return msgtype in self.reader.typestore.fielddefs

    def topics(self) -> list[BagTopic]:
        """Topics sorted by name; several connections of one topic are merged."""
        merged: dict[str, tuple[str, int]] = {}
        for c in self.reader.connections:
            kind, n = merged.get(c.topic, (c.msgtype, 0))
            merged[c.topic] = (kind, n + int(c.msgcount))
        return [BagTopic(name, kind, n, self.decodable(kind))
                for name, (kind, n) in sorted(merged.items())]

    def connections(self, topic: str) -> list[Any]:
        """Every connection (publisher) of ``topic``."""
        return [c for c in self.reader.connections if c.topic == topic]

    def messages(self, connections: Iterable[Any]) -> Iterator[tuple[Any, Any]]:
        """Decoded messages of ``connections`` in bag order, as ``(connection, message)``.

        An empty selection yields nothing (``rosbags`` would yield every message).

        Raises
        ------
        BagError
            A type without definition, or data the library cannot decode.
        """
        conns = list(connections)
        if not conns:
            return
        for c in conns:
            if not self.decodable(c.msgtype):
                raise BagError(f"{self.path}: topic {c.topic} has type {c.msgtype}, whose "
                               "definition is not in the bag; pass --msg-def with its .msg file "
                               f"(laid out as {c.msgtype}.msg) or a folder holding it")
        deserialize = self.reader.deserialize
        it = self.reader.messages(connections=conns)
        read: Counter[int] = Counter()
        while True:
            try:
                item = next(it)
            except StopIteration:
                self._check_counts(conns, read)
                return
            except self.errors as exc:
                raise BagError(f"{self.path}: damaged bag while reading {conns[0].topic} "
                               f"({type(exc).__name__}: {exc})") from None
            conn, _, raw = item
            read[id(conn)] += 1
            try:
                msg = deserialize(raw, conn.msgtype)
            except self.errors as exc:
                raise BagError(f"{self.path}: cannot decode a {conn.msgtype} message on "
                               f"{conn.topic} ({type(exc).__name__}: {exc})") from None
            yield conn, msg


    def _check_counts(self, conns: list[Any], read: Counter[int]) -> None:
        """Refuse a bag whose data ended before its index said (a damaged chunk read as its end)."""
        for c in conns:
            if read[id(c)] < int(c.msgcount):
                raise BagError(f"{self.path}: damaged bag: {read[id(c)]} of the {int(c.msgcount)} "
                               f"messages its index lists on {c.topic} could be read; the file is "
                               "damaged or was cut while recording")


@contextlib.contextmanager
def open_bag(path: str | os.PathLike[str],
             msg_defs: Sequence[str | os.PathLike[str]] = ()) -> Iterator[Bag]:
    """Open a bag for reading (context manager).

    Parameters
    ----------
    path : path-like
        ROS 1 ``.bag``, ROS 2 folder, bare ``.db3`` or ``.mcap``.
    msg_defs : sequence of path-like
        ``.msg`` files or folders for types the bag does not define.

    Yields
    ------
    Bag

    Raises
    ------
    BagError
        Not a bag, damaged, or unreadable.
    """
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    p = bag_source(path)
    storage = detect_storage(p)
    extra = msg_types_from_files(msg_defs)
    default = get_typestore(Stores.ROS2_HUMBLE)
    if extra:
        default.register(extra)
    errors = _library_errors()
    with contextlib.ExitStack() as stack:
        target, notes = _named_for_storage(p, storage, stack)
        try:
            reader = AnyReader([target], default_typestore=default)
            reader.open()
        except errors as exc:
            raise BagError(f"{p}: cannot read the {storage} bag ({exc}); the file is damaged, "
                           "truncated or still being recorded") from None
        try:
            if extra:
                missing = {k: v for k, v in extra.items() if k not in reader.typestore.fielddefs}
                if missing:
                    reader.typestore.register(missing)
            yield Bag(p, storage, reader, errors, notes)
        finally:
            reader.close()


def _named_for_storage(p: Path, storage: str, stack: contextlib.ExitStack) -> tuple[Path, tuple[str, ...]]:
    """A path ``rosbags`` reads as ``storage``: ``p``, or a link to it with the storage's extension.

    ``rosbags`` picks its reader by the extension (``.bag`` -> ROS 1, anything
    else -> ROS 2, ``.mcap`` / ``.db3`` -> that storage); a file whose contents
    say otherwise (a ROS 1 bag copied to ``x.mcap``) is read through a symbolic
    link named for its contents, in a temporary folder that ``stack`` removes.

    Raises
    ------
    BagError
        The extension disagrees and no link can be made (the file must then be renamed).
    """
    want = SUFFIXES[storage]
    if not p.is_file() or p.suffix == want:
        return p, ()
    named = f"'{p.suffix}'" if p.suffix else "no extension"
    tmp = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="mapcal-bag-")))
    link = tmp / f"{p.stem or 'bag'}{want}"
    try:
        link.symlink_to(p.resolve())
    except OSError as exc:
        raise BagError(f"{p}: the file's contents are a {storage} bag but its name has {named}; "
                       f"rename it to end in '{want}' (a link to read it could not be made: "
                       f"{exc.strerror or exc})") from None
    return link, (f"{p.name} is a {storage} bag by its contents although its name has {named}: "
                  "read as " + storage,)


def stamp_ns(header: Any) -> int:
    """A ROS header's stamp as int64 nanoseconds (``sec`` · 1e9 + ``nanosec``)."""
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def strip_frame(frame_id: str) -> str:
    """Frame id without ROS 1's leading ``/`` (tf2 ignores it)."""
    return frame_id.lstrip("/")
