"""The layout being edited: its file, its plan image, validation and atomic saves.

A :class:`LayoutDocument` is opened once per editor session. It fixes the plan
image (the only other file the editor reads) and validates every layout it
is given with :func:`mapcal.layout.parse_layout_mapping` and
:func:`mapcal.layout.check_on_image`, the same checks :func:`mapcal.layout.load_layout`
(and so ``mapcal calibrate``) applies. The image size comes from the file's
header, so opening a 10 000 x 8 000 plan does not decode it.
"""

from __future__ import annotations

import math
import os
import threading
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mapcal.atomic import atomic_replace_file
from mapcal.errors import InputError, LayoutFieldError, OutputError, SizeLimitError
from mapcal.gridmap import SAVER_FREE_THRESH, SAVER_OCCUPIED_THRESH
from mapcal.imageio import default_max_pixels, image_size_from_header, load_yaml_mapping, read_gray_image
from mapcal.layout import LAYOUT_KEYS, LayoutFields, check_on_image, parse_layout_mapping
from mapcal.yamlio import dump_yaml

#: Image types a browser shows as they are; others (PGM, TIFF, ...) are served converted to PNG.
BROWSER_IMAGE_TYPES = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg",
                       ".bmp": "image/bmp", ".gif": "image/gif", ".webp": "image/webp"}

#: Keys of a landmark and of a label, in the order they are written.
LANDMARK_KEYS = ("id", "pixel", "world")
LABEL_KEYS = ("id", "name", "pixel", "yaw_deg", "aliases")

#: The key the API adds to the layout's own keys: the plan image's [width, height] in pixels.
IMAGE_SIZE_KEY = "image_size"


@dataclass(frozen=True)
class PlanImage:
    """The floor-plan image of an editor session.

    Attributes
    ----------
    path : Path
        The image file.
    width, height : int
        Size in pixels.
    """

    path: Path
    width: int
    height: int


def plan_image(path: Path, max_pixels: int | None = None) -> PlanImage:
    """Check a plan image exists and read its size, from the header when the format has one.

    Raises
    ------
    InputError
        Missing or unreadable image.
    SizeLimitError
        More than ``max_pixels`` pixels (default :func:`mapcal.imageio.default_max_pixels`).
    """
    if not path.is_file():
        raise InputError(f"{path}: layout image not found; check the 'image' field or --image")
    limit = default_max_pixels() if max_pixels is None else max_pixels
    size = image_size_from_header(path)
    if size is None:  # no header reader for this format: let the decoder tell
        gray, _ = read_gray_image(path, what="layout image", max_pixels=limit)
        size = (int(gray.shape[1]), int(gray.shape[0]))
    w, h = size
    if w <= 0 or h <= 0:
        raise InputError(f"{path}: layout image header gives a {w} x {h} image")
    if w * h > limit:
        raise SizeLimitError(f"{path}: layout image is {w} x {h} px, above the {limit}-pixel limit "
                             "(MAPCAL_MAX_PIXELS raises it)")
    return PlanImage(path=path, width=w, height=h)


def _json_id(value: Any) -> int | str:
    """An id as the API shows it: whole numbers as integers, anything else as the text written."""
    if isinstance(value, float) and math.isfinite(value) and value == int(value):
        return int(value)
    return value if isinstance(value, (int, str)) else str(value)


def _drop_none(item: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in item.items() if v is not None}


def layout_json(data: Mapping[Any, Any], fields: LayoutFields) -> dict[str, Any]:
    """The API form of a validated layout: the keys of docs/formats.md, values JSON-ready.

    Ids keep the type they were written with (``1`` stays an integer, ``"D49"``
    text); numbers are the validated floats; optional keys absent from the file
    are left out of marks, and ``nominal_resolution`` is ``null`` when unset.
    """
    landmarks = []
    for raw, lm in zip(data.get("landmarks") or [], fields.landmarks, strict=True):
        world = raw.get("world")
        landmarks.append(_drop_none({
            "id": _json_id(raw["id"]), "pixel": list(lm.pixel),
            "world": None if world is None else [float(x) for x in world]}))
    labels = []
    for raw, lab in zip(data.get("labels") or [], fields.labels, strict=True):
        aliases = raw.get("aliases")
        labels.append(_drop_none({
            "id": _json_id(raw["id"]), "name": lab.name if "name" in raw else None,
            "pixel": list(lab.pixel), "yaw_deg": lab.yaw_deg,
            "aliases": None if aliases is None else list(lab.aliases)}))
    return {"image": data["image"], "nominal_resolution": fields.nominal_resolution,
            "occupied_thresh": fields.occupied_thresh, "free_thresh": fields.free_thresh,
            "landmarks": landmarks, "labels": labels}


def layout_yaml(data: Mapping[str, Any], header: str = "") -> bytes:
    """YAML text of a validated layout mapping, keys in docs/formats.md order.

    Parameters
    ----------
    data : mapping
        A layout that :func:`mapcal.layout.parse_layout_mapping` accepted.
    header : str
        Comment lines to keep at the top (the file's own leading comments).
    """
    doc: dict[str, Any] = {k: data[k] for k in LAYOUT_KEYS if data.get(k) is not None}
    for kind, keys in (("landmarks", LANDMARK_KEYS), ("labels", LABEL_KEYS)):
        doc[kind] = [{k: item[k] for k in keys if item.get(k) is not None}
                     for item in doc.get(kind) or []]
    # floats as plain decimals, strings YamlLoader would read as numbers quoted (mapcal.yamlio)
    text = dump_yaml(doc, sort_keys=False, default_flow_style=None, allow_unicode=True, width=100)
    return (header + text).encode("utf-8")


def _leading_comments(path: Path) -> str:
    """The comment lines at the top of an existing layout file (kept on save)."""
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError):
        return ""
    lines = []
    for line in text.splitlines():
        if not line.startswith("#"):
            break
        lines.append(line + "\n")
    return "".join(lines)


class LayoutDocument:
    """One layout file and its plan image, as edited in a session.

    Parameters
    ----------
    layout_path : path-like
        The ``layout.yaml`` to edit. Created (image, thresholds, empty lists)
        when it does not exist and ``image_path`` is given.
    image_path : path-like, optional
        The plan image: needed for a new layout; for an existing one it must be
        the image the layout names.
    max_pixels : int, optional
        Refuse larger plan images.

    Raises
    ------
    InputError
        The layout is invalid (as ``calibrate`` would say), its image is missing,
        or ``image_path`` contradicts it.
    OutputError
        The layout's folder (for a symbolic link: its target's folder) cannot be written.
    """

    def __init__(self, layout_path: str | os.PathLike[str],
                 image_path: str | os.PathLike[str] | None = None,
                 max_pixels: int | None = None) -> None:
        self.path = Path(os.fspath(layout_path)).absolute()
        self._lock = threading.Lock()
        self._closed = False
        if self.path.exists():
            data = load_yaml_mapping(self.path, what="layout")
            fields = parse_layout_mapping(data, self.path.parent, str(self.path), source=self.path)
            self.image = plan_image(fields.image_path, max_pixels)
            if image_path is not None and not _same_file(Path(image_path), fields.image_path):
                raise InputError(f"{self.path}: names image {data['image']!r}, not --image {image_path}; "
                                 "drop --image to edit this layout, or give another LAYOUT.yaml")
            check_on_image(fields.landmarks, fields.labels, (self.image.width, self.image.height),
                           str(self.path))
        else:
            if image_path is None:
                raise InputError(f"{self.path}: layout not found; give --image PLAN.png to start a new one")
            if not self.file.parent.is_dir():
                raise InputError(f"{self.path}: folder {self.file.parent} does not exist")
            self.image = plan_image(Path(image_path).absolute(), max_pixels)
            try:
                rel = os.path.relpath(self.image.path, self.path.parent)
            except ValueError:  # another drive (Windows)
                rel = str(self.image.path)
            new = {"image": Path(rel).as_posix(), "occupied_thresh": SAVER_OCCUPIED_THRESH,
                   "free_thresh": SAVER_FREE_THRESH, "landmarks": [], "labels": []}
            header = "# Floor plan for mapcal (docs/formats.md); written by mapcal edit\n"
            atomic_replace_file(self.path, layout_yaml(new, header))
        if not os.access(self.file.parent, os.W_OK):
            raise OutputError(f"{self.path}: folder {self.file.parent} is not writable; "
                              "the editor could not save")

    @property
    def file(self) -> Path:
        """The file a save replaces: the layout, or the final target when it is a symbolic link."""
        return Path(os.path.realpath(self.path))

    @property
    def where(self) -> str:
        """The layout file's name, for messages."""
        return str(self.path)

    def validate(self, data: Any) -> tuple[dict[str, Any], LayoutFields]:
        """Validate a layout mapping as ``calibrate`` would, against this session's image.

        An ``image_size`` key (as :meth:`read` adds) is accepted when it matches the image.

        Returns
        -------
        (mapping, LayoutFields)
            The layout's keys, and the validated fields.

        Raises
        ------
        LayoutFieldError
            Naming the field; also when ``image`` names another image than the session's.
        """
        if not isinstance(data, Mapping):
            raise LayoutFieldError(f"{self.where}: the layout must be a JSON object, "
                                   f"got {type(data).__name__}", field="")
        mapping = dict(data)
        size = mapping.pop(IMAGE_SIZE_KEY, None)
        if size is not None and size != [self.image.width, self.image.height]:
            raise LayoutFieldError(f"{self.where}: image_size {size!r} is not the plan's "
                                   f"[{self.image.width}, {self.image.height}]", field=IMAGE_SIZE_KEY)
        fields = parse_layout_mapping(mapping, self.path.parent, self.where)
        if not _same_file(fields.image_path, self.image.path):
            raise LayoutFieldError(f"{self.where}: image {mapping['image']!r} is not the plan this "
                                   f"editor serves ({self.image.path.name}); keep 'image' as it was",
                                   field="image")
        check_on_image(fields.landmarks, fields.labels, (self.image.width, self.image.height), self.where)
        return mapping, fields

    def close(self) -> None:
        """Wait for a save in progress to finish and refuse any later one.

        Called when the server stops, so that the process never exits halfway through
        a save (which would leave a temporary file beside the layout).
        """
        with self._lock:
            self._closed = True

    def read(self) -> dict[str, Any]:
        """The layout on disk in API form (:func:`layout_json` plus ``image_size``).

        Raises
        ------
        InputError
            The file changed on disk and is no longer valid.
        """
        with self._lock:
            data = load_yaml_mapping(self.path, what="layout")
            mapping, fields = self.validate(data)
        return {**layout_json(mapping, fields), IMAGE_SIZE_KEY: [self.image.width, self.image.height]}

    def save(self, data: Any) -> dict[str, Any]:
        """Validate ``data`` and, when valid, replace the layout file atomically.

        The file's leading comment lines are kept, and so are its permissions
        (owner and group where allowed); a layout that is a symbolic link is
        saved through it, to its target (:func:`mapcal.atomic.atomic_replace_file`).
        Returns the saved layout in API form; on any error the file is left unchanged.
        """
        mapping, fields = self.validate(data)
        with self._lock:
            if self._closed:
                raise OutputError(f"{self.path}: the editor is stopping; the layout was not saved")
            atomic_replace_file(self.path, layout_yaml(mapping, _leading_comments(self.path)))
        return {**layout_json(mapping, fields), IMAGE_SIZE_KEY: [self.image.width, self.image.height]}


def _same_file(a: Path, b: Path) -> bool:
    """True when the two paths name the same file (after resolving links and ``..``)."""
    try:
        return a.resolve() == b.resolve() or (a.exists() and b.exists() and os.path.samefile(a, b))
    except OSError:
        return False
