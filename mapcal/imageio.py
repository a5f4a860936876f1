"""Size-limited reading of YAML files and 8-bit map images.

Both guards run before any parsing or decoding: a YAML file above
:data:`MAX_YAML_BYTES` and an image whose header announces more than
``max_pixels`` pixels are refused with a :class:`~mapcal.errors.SizeLimitError`
(decompression-bomb guard). YAML is parsed with :func:`mapcal.yamlio.parse_yaml` (a SafeLoader) only.
"""

from __future__ import annotations

import contextlib
import os
import struct
import sys
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
import yaml

from mapcal.errors import InputError, SizeLimitError, short_repr
from mapcal.memory import check_memory
from mapcal.yamlio import AliasBudgetError, parse_yaml

#: Largest YAML file read, in bytes (1 MiB): map and layout files are a few hundred bytes.
MAX_YAML_BYTES = 1 << 20

#: Default largest image, in pixels (400 megapixels); ``MAPCAL_MAX_PIXELS`` overrides it.
DEFAULT_MAX_PIXELS = 400_000_000

#: Bytes of memory decoding takes per pixel at most (16-bit RGBA as stored, plus its 8-bit copy).
DECODE_BYTES_PER_PIXEL = 12


def default_max_pixels() -> int:
    """The pixel limit in force: ``$MAPCAL_MAX_PIXELS`` (a positive integer), else 400 M.

    Raises InputError when the variable is set to anything else.
    """
    raw = os.environ.get("MAPCAL_MAX_PIXELS", "")
    if not raw.strip():
        return DEFAULT_MAX_PIXELS
    try:
        value = int(raw)
    except ValueError:
        value = 0
    if value <= 0:
        raise InputError(f"MAPCAL_MAX_PIXELS must be a whole number of pixels > 0, got {raw!r}")
    return value


def load_yaml_mapping(path: str | os.PathLike[str], *, what: str = "YAML file",
                      max_bytes: int = MAX_YAML_BYTES) -> dict[str, Any]:
    """Read a YAML file whose top level is a mapping.

    Parameters
    ----------
    path : path-like
        The file. A leading ``~/`` is expanded (as Nav2's map_server does).
    what : str
        What the file is, for messages ("map YAML", "layout").
    max_bytes : int
        Files larger than this are refused before parsing.

    Returns
    -------
    dict
        The mapping, keys as written.

    Raises
    ------
    InputError
        Missing, unreadable, empty, not YAML, or not a mapping.
    SizeLimitError
        Larger than ``max_bytes``.
    """
    p = Path(os.fspath(path))
    if str(p).startswith("~/"):
        p = p.expanduser()
    text = read_text_file(p, what=what, max_bytes=max_bytes)
    try:
        data = parse_yaml(text)
    except AliasBudgetError as exc:
        raise SizeLimitError(f"{p}: {what} is refused: {exc}") from exc
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None)
        surrogate = isinstance(problem, str) and "surrogate" in problem
        why = f": {problem}" if surrogate else ""
        raise InputError(f"{p}: {what} is not valid YAML{where}{why}") from exc
    except (RecursionError, ValueError, OverflowError) as exc:
        raise InputError(f"{p}: {what} cannot be parsed as YAML ({type(exc).__name__})") from exc
    if data is None:
        raise InputError(f"{p}: {what} is empty; it must be a YAML mapping of keys to values")
    if not isinstance(data, dict):
        raise InputError(
            f"{p}: {what} must be a YAML mapping of keys to values, got a {type(data).__name__}"
        )
    return data


#: Leading bytes of the image formats users pass by mistake where a YAML file belongs.
_IMAGE_MAGIC = ((b"\x89PNG\r\n\x1a\n", "PNG"), (b"P5", "PGM"), (b"P2\n", "PGM"), (b"P6", "PPM"),
                (b"\xff\xd8\xff", "JPEG"), (b"BM", "BMP"), (b"II*\x00", "TIFF"),
                (b"MM\x00*", "TIFF"), (b"GIF8", "GIF"))


def _image_kind(path: Path) -> str | None:
    """The image format whose signature ``path`` starts with, or None."""
    try:
        with path.open("rb") as fh:
            head = fh.read(8)
    except OSError:
        return None
    for magic, name in _IMAGE_MAGIC:
        if not head.startswith(magic):
            continue
        if name in ("PGM", "PPM") and not head[2:3].isspace():
            continue
        if name == "BMP" and int.from_bytes(head[2:6], "little") != path.stat().st_size:
            continue  # a BMP header holds the file size; "BM..." text does not
        return name
    return None


def path_exists(path: Path, what: str) -> bool:
    """``path.exists()``, but a name too long, a permission denied etc. is an :class:`InputError`."""
    try:
        os.stat(path)
    except (FileNotFoundError, NotADirectoryError):
        return False
    except OSError as exc:
        raise InputError(f"{short_repr(str(path), 300)}: {what} cannot be opened "
                         f"({exc.strerror or type(exc).__name__}); check the path") from exc
    except ValueError as exc:  # embedded NUL
        raise InputError(f"{short_repr(str(path), 300)}: {what}: not a valid path ({exc})") from exc
    return True


def read_text_file(path: str | os.PathLike[str], *, what: str, max_bytes: int) -> str:
    """Read a UTF-8 text file (a BOM is dropped) after checking it exists and is small enough.

    Raises
    ------
    InputError
        Missing, not a file, unreadable, not UTF-8, or containing NUL bytes.
    SizeLimitError
        Larger than ``max_bytes`` (checked before reading).
    """
    p = Path(os.fspath(path))
    if not path_exists(p, what):
        raise InputError(f"{p}: {what} not found; check the path")
    if not p.is_file():
        raise InputError(f"{p}: {what} is not a file")
    kind = _image_kind(p)
    if kind is not None:
        raise InputError(f"{p}: this is an image ({kind}), not a {what}; pass the YAML that "
                         "names it (e.g. map.yaml with 'image: " + p.name + "')")
    size = p.stat().st_size
    if size > max_bytes:
        raise SizeLimitError(
            f"{p}: {what} is {size} bytes, above the {max_bytes}-byte limit; is this the right file?"
        )
    try:
        text = p.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"{p}: {what} is not UTF-8 text (byte {exc.start})") from exc
    except OSError as exc:
        raise InputError(f"{p}: cannot read {what} ({exc.strerror})") from exc
    if "\x00" in text:
        raise InputError(f"{p}: {what} contains NUL bytes; is this a text file?")
    return text


#: Formats whose size :func:`image_size_from_header` reads (every other format is refused).
HEADER_FORMATS = "PNG, PGM/PPM/PBM/PAM, BMP, JPEG, TIFF, WebP, GIF, Sun raster"


def image_size_from_header(path: str | os.PathLike[str]) -> tuple[int, int] | None:
    """Read (width, height) from an image header without decoding.

    Knows PNG, PNM (P1-P6, P7 PAM, PF/Pf), BMP, JPEG (segments scanned to the
    frame header however far it is), TIFF (classic and BigTIFF, first IFD),
    WebP (VP8, VP8L, VP8X), GIF and Sun raster. Returns None for other formats
    or headers it cannot parse: :func:`read_image` then refuses the file, so
    no image is ever decoded before its size is known.
    """
    try:
        with open(path, "rb") as fh:
            head = fh.read(64 * 1024)
            if head[:2] == b"\xff\xd8":
                return _jpeg_size(fh)
            if head[:4] in (b"II*\x00", b"MM\x00*", b"II+\x00", b"MM\x00+"):
                return _tiff_size(fh)
    except (OSError, struct.error, ValueError):
        return None
    if head.startswith(b"\x89PNG\r\n\x1a\n") and head[12:16] == b"IHDR" and len(head) >= 24:
        w, h = struct.unpack(">II", head[16:24])
        return int(w), int(h)
    if head[:2] == b"BM" and len(head) >= 26:
        w, h = struct.unpack("<ii", head[18:26])
        return abs(int(w)), abs(int(h))
    if head[:1] == b"P" and head[1:2] in (b"1", b"2", b"3", b"4", b"5", b"6", b"F", b"f"):
        return _pnm_size(head)
    if head[:2] == b"P7":
        return _pam_size(head)
    if head[:4] == b"RIFF" and head[8:12] == b"WEBP":
        return _webp_size(head)
    if head[:6] in (b"GIF87a", b"GIF89a") and len(head) >= 10:
        w, h = struct.unpack("<HH", head[6:10])
        return int(w), int(h)
    if head[:4] == b"\x59\xa6\x6a\x95" and len(head) >= 12:
        w, h = struct.unpack(">II", head[4:12])
        return int(w), int(h)
    return None


def _pnm_size(head: bytes) -> tuple[int, int] | None:
    tokens: list[bytes] = []
    for line in head[2:].split(b"\n"):
        line = line.split(b"#", 1)[0]
        tokens.extend(line.split())
        if len(tokens) >= 2:
            break
    try:
        return int(tokens[0]), int(tokens[1])
    except (IndexError, ValueError):
        return None


def _pam_size(head: bytes) -> tuple[int, int] | None:
    fields: dict[bytes, bytes] = {}
    for line in head[3:].split(b"\n"):
        parts = line.split(b"#", 1)[0].split()
        if parts == [b"ENDHDR"]:
            break
        if len(parts) == 2:
            fields[parts[0]] = parts[1]
    try:
        return int(fields[b"WIDTH"]), int(fields[b"HEIGHT"])
    except (KeyError, ValueError):
        return None


_SOF_MARKERS = frozenset((0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE,
                          0xCF))


def _jpeg_size(fh: BinaryIO) -> tuple[int, int] | None:
    """Walk the JPEG segments (each marker, then its 2-byte length) to the frame header."""
    fh.seek(2)
    for _ in range(100_000):  # a real file has tens of segments
        if fh.read(1) != b"\xff":
            return None
        byte = fh.read(1)
        while byte == b"\xff":  # fill bytes before a marker
            byte = fh.read(1)
        if not byte:
            return None
        marker = byte[0]
        if marker in (0xD8, 0x01) or 0xD0 <= marker <= 0xD7:
            continue  # no length
        if marker in (0xD9, 0xDA):
            return None  # image data before any frame header
        raw = fh.read(2)
        if len(raw) < 2:
            return None
        (length,) = struct.unpack(">H", raw)
        if marker in _SOF_MARKERS:
            frame = fh.read(5)
            if len(frame) < 5:
                return None
            h, w = struct.unpack(">HH", frame[1:5])
            return int(w), int(h)
        if length < 2:
            return None
        fh.seek(length - 2, os.SEEK_CUR)
    return None


def _tiff_size(fh: BinaryIO) -> tuple[int, int] | None:
    """Width and height (tags 256, 257) of a TIFF's first image file directory."""
    fh.seek(0)
    head = fh.read(16)
    order = "<" if head[:2] == b"II" else ">"
    big = struct.unpack(order + "H", head[2:4])[0] == 43
    if big:
        offset = struct.unpack(order + "Q", head[8:16])[0]
        count_fmt, entry_size, value_at = "Q", 20, 12
    else:
        offset = struct.unpack(order + "I", head[4:8])[0]
        count_fmt, entry_size, value_at = "H", 12, 8
    fh.seek(offset)
    raw = fh.read(struct.calcsize(count_fmt))
    (count,) = struct.unpack(order + count_fmt, raw)
    entries = fh.read(min(int(count), 4096) * entry_size)
    sizes: dict[int, int] = {}
    types = {3: "H", 4: "I", 16: "Q"}
    for i in range(len(entries) // entry_size):
        e = entries[i * entry_size:(i + 1) * entry_size]
        tag, typ = struct.unpack(order + "HH", e[:4])
        if tag in (256, 257) and typ in types:
            fmt = order + types[typ]
            sizes[tag] = struct.unpack(fmt, e[value_at:value_at + struct.calcsize(fmt)])[0]
    if 256 in sizes and 257 in sizes:
        return int(sizes[256]), int(sizes[257])
    return None


def _webp_size(head: bytes) -> tuple[int, int] | None:
    chunk = head[12:16]
    if chunk == b"VP8 " and len(head) >= 30 and head[23:26] == b"\x9d\x01\x2a":
        w, h = struct.unpack("<HH", head[26:30])
        return int(w & 0x3FFF), int(h & 0x3FFF)
    if chunk == b"VP8L" and len(head) >= 25 and head[20] == 0x2F:
        bits = int.from_bytes(head[21:25], "little")
        return int((bits & 0x3FFF) + 1), int(((bits >> 14) & 0x3FFF) + 1)
    if chunk == b"VP8X" and len(head) >= 30:
        return (int.from_bytes(head[24:27], "little") + 1, int.from_bytes(head[27:30], "little") + 1)
    return None


def _starts_with(path: Path, magic: bytes) -> bool:
    with open(path, "rb") as fh:
        return fh.read(len(magic)) == magic


def _jpeg_is_complete(path: Path) -> bool:
    """True when a JPEG file ends with its end-of-image marker (trailing padding allowed)."""
    with open(path, "rb") as fh:
        fh.seek(max(0, os.path.getsize(path) - 4096))
        tail = fh.read().rstrip(b"\x00\r\n\t ")
    return tail.endswith(b"\xff\xd9")


@contextlib.contextmanager
def _native_stderr_silenced() -> Iterator[None]:
    """Discard what native decoders (libpng's "libpng error: ...") print on file descriptor 2.

    mapcal reports a bad image itself, in one line. File descriptor 2 is
    shared by every thread, so threads decoding at once (``mapcal vlp``'s
    workers) share one silencing: the first to enter saves and redirects it,
    the last to leave puts it back. (Each thread saving and restoring on its
    own left stderr on /dev/null when their spans overlapped, which hid the
    command's error line.)
    """
    global _silenced_fd, _silence_depth
    with _SILENCE_LOCK:
        if _silence_depth == 0:
            try:
                sys.stderr.flush()
                saved = os.dup(2)
            except (OSError, ValueError):  # no usable fd 2 (embedded interpreter)
                saved = -1
            else:
                try:
                    with open(os.devnull, "wb") as null:
                        os.dup2(null.fileno(), 2)
                except OSError:
                    os.close(saved)
                    saved = -1
            _silenced_fd = saved
        _silence_depth += 1
    try:
        yield
    finally:
        with _SILENCE_LOCK:
            _silence_depth -= 1
            if _silence_depth == 0 and _silenced_fd >= 0:
                os.dup2(_silenced_fd, 2)
                os.close(_silenced_fd)
                _silenced_fd = -1


#: Shared state of :func:`_native_stderr_silenced` (the saved fd 2 and how many threads hold it).
_SILENCE_LOCK = threading.Lock()
_silenced_fd = -1
_silence_depth = 0


def read_image(path: str | os.PathLike[str], *, what: str = "image",
               max_pixels: int | None = None) -> np.ndarray:
    """Decode an image file as it is stored: uint8 or uint16, 1–4 channels, RGB(A) order.

    Parameters
    ----------
    path : path-like
        PGM, PNG, BMP, JPEG or any format OpenCV reads.
    what : str
        What the image is, for messages.
    max_pixels : int, optional
        Refuse images whose header announces more pixels (default
        :func:`default_max_pixels`).

    Returns
    -------
    ndarray of shape (H, W) or (H, W, C)
        Channels in R, G, B(, A) order (OpenCV's BGR is swapped back).

    Raises
    ------
    InputError
        Missing, unreadable, corrupt, zero-sized or of an unsupported depth.
    SizeLimitError
        Above ``max_pixels``.
    """
    limit = default_max_pixels() if max_pixels is None else int(max_pixels)
    p = Path(path)
    if not path_exists(p, what):
        raise InputError(f"{p}: {what} not found; check the path (relative paths are "
                         "relative to the YAML file)")
    if not p.is_file():
        raise InputError(f"{p}: {what} is not a file")
    if p.stat().st_size == 0:
        raise InputError(f"{p}: {what} is empty (0 bytes)")
    size = image_size_from_header(p)
    if size is None:
        raise InputError(f"{p}: {what} cannot be decoded safely: its size cannot be read from "
                         f"the header (not {HEADER_FORMATS}, or damaged); convert it to PNG or PGM")
    w, h = size
    if w <= 0 or h <= 0:
        raise InputError(f"{p}: {what} has zero size ({w}x{h} pixels)")
    if w * h > limit:
        raise SizeLimitError(
            f"{p}: {what} is {w}x{h} = {w * h} pixels, above the limit of {limit}; "
            f"set MAPCAL_MAX_PIXELS={w * h} (or pass --max-pixels {w * h} to mapcal "
            "calibrate / info) to allow it"
        )
    check_memory(w * h * DECODE_BYTES_PER_PIXEL, f"{p}: decoding the {w}x{h} {what}")
    import cv2  # here, not at the top: `mapcal --help` must not load OpenCV

    try:
        with _native_stderr_silenced():
            img = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
    except cv2.error as exc:
        raise InputError(f"{p}: {what} cannot be decoded ({exc.msg.strip() or 'corrupt'})") from exc
    if img is None:
        raise InputError(f"{p}: {what} cannot be decoded (corrupt or unsupported format)")
    if _starts_with(p, b"\xff\xd8") and not _jpeg_is_complete(p):
        raise InputError(f"{p}: {what} is a truncated JPEG (no end-of-image marker): part of "
                         "the picture is missing; use the complete file")
    if img.size == 0:
        raise InputError(f"{p}: {what} has zero size")
    if img.shape[0] * img.shape[1] > limit:
        raise SizeLimitError(f"{p}: {what} is {img.shape[1]}x{img.shape[0]} pixels, above the "
                             f"limit of {limit}; set MAPCAL_MAX_PIXELS to allow it")
    if img.dtype not in (np.uint8, np.uint16):
        raise InputError(f"{p}: {what} has {img.dtype} samples; only 8- and 16-bit images are "
                         "supported")
    if img.ndim == 3:
        if img.shape[2] == 3:
            img = img[:, :, ::-1]
        elif img.shape[2] == 4:
            img = img[:, :, [2, 1, 0, 3]]
        img = np.ascontiguousarray(img)
    return img


def to_8bit(img: np.ndarray) -> np.ndarray:
    """Convert a uint16 image to uint8 by rounding v / 257 (exact for 8-bit data stored as 16).

    uint8 input is returned unchanged.
    """
    if img.dtype == np.uint8:
        return img
    return ((img.astype(np.uint32) + 128) // 257).astype(np.uint8)


def split_alpha(px: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """(colour channels (H, W, C), alpha (H, W) or None) of an image as stored.

    Gray + alpha (2 channels) and RGBA (4) carry alpha last; gray (2-D) and RGB
    have none.
    """
    if px.ndim == 2:
        return px[:, :, None], None
    if px.shape[2] in (2, 4):
        return px[:, :, :-1], px[:, :, -1]
    return px, None


def gray_and_alpha(px: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """8-bit gray (rounded mean of the colour channels) and alpha (or None) of a uint8 image."""
    color, alpha = split_alpha(px)
    n = color.shape[2]
    if n == 1:
        gray = np.ascontiguousarray(color[:, :, 0])
    else:
        gray = ((color.astype(np.uint16).sum(axis=2) * 2 + n) // (2 * n)).astype(np.uint8)
    return gray, None if alpha is None else np.ascontiguousarray(alpha)


def luminance(px: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """8-bit Rec. 601 luma (and alpha) of a uint8 image, as Nav2 jazzy+ ``map_io`` reads colour.

    Nav2 main / jazzy / kilted convert the image with GraphicsMagick's
    ``GrayscaleType``, whose intensity is the Rec. 601 luma
    ``0.299 R + 0.587 G + 0.114 B``; here it is computed in integers as
    ``(9798 R + 19235 G + 3735 B + 16384) >> 15`` (rounded). Gray images are
    returned unchanged. (GraphicsMagick's own rounding was not checked
    bit for bit: at most one gray level of difference is possible.)
    """
    color, alpha = split_alpha(px)
    if color.shape[2] < 3:
        return gray_and_alpha(px)
    c = color.astype(np.uint32)
    gray = ((9798 * c[:, :, 0] + 19235 * c[:, :, 1] + 3735 * c[:, :, 2] + 16384) >> 15)
    return gray.astype(np.uint8), None if alpha is None else np.ascontiguousarray(alpha)


def read_gray_image(path: str | os.PathLike[str], *, what: str = "image",
                    max_pixels: int | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """Read an image as 8-bit gray (channel average) plus its alpha channel, if any.

    Colour pixels become the rounded mean of R, G and B; 16-bit samples are
    scaled to 8 bits (:func:`to_8bit`).

    Returns
    -------
    gray : ndarray of shape (H, W), uint8
        Image row order (row 0 = top).
    alpha : ndarray of shape (H, W), uint8, or None
        255 = opaque; None when the image has no alpha channel.
    """
    return gray_and_alpha(to_8bit(read_image(path, what=what, max_pixels=max_pixels)))
