"""The floor plan (``layout.yaml``, docs/formats.md): image, VLP landmark marks and labels.

The floor plan is an ordinary 8-bit image in which dark pixels are obstacles
(``occupied_thresh`` / ``free_thresh`` as in map_server). Landmarks are the VLP
lights marked on it, with their world coordinates when the LED-ID database
gives them; labels are the semantic places ("D49 — Johnny's cubicle").

Identifiers follow the one id rule (:mod:`mapcal.ids`): the YAML integer ``1``
and the CSV text ``"1"`` name the same landmark, and two ids of one list that
are equal ignoring case and spacing are refused, naming both and their lines.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mapcal.errors import InputError, LayoutFieldError
from mapcal.gridmap import SAVER_FREE_THRESH, SAVER_OCCUPIED_THRESH, check_thresholds
from mapcal.ids import duplicate_ids, id_key, id_text
from mapcal.imageio import MAX_YAML_BYTES, load_yaml_mapping, read_gray_image, read_text_file
from mapcal.yamlio import sequence_item_lines

#: Keys a layout file may carry (anything else is refused, naming the key).
LAYOUT_KEYS = ("image", "nominal_resolution", "occupied_thresh", "free_thresh", "landmarks", "labels")


@dataclass(frozen=True)
class Landmark:
    """A VLP light marked on the floor plan.

    Attributes
    ----------
    id : str
        LED ID as decoded, normalised to text.
    pixel : tuple of 2 floats
        (u, v) of the mark on the floor-plan image, pixels (u right, v down).
    world : tuple of 3 floats or None
        LED world coordinates (x, y, z) in metres from the ID database; z is
        0.0 when the file gives only (x, y). None when unknown.
    """

    id: str
    pixel: tuple[float, float]
    world: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class LayoutLabel:
    """A named place on the floor plan.

    Attributes
    ----------
    id : str
        Short identifier ("D49").
    name : str
        Human name ("Johnny's cubicle"); the id when the file gives none.
    pixel : tuple of 2 floats
        (u, v) on the floor-plan image, pixels.
    yaw_deg : float or None
        Heading to arrive with, degrees in the image: 0 = +u, counter-clockwise
        positive as seen on screen. None = any heading.
    aliases : tuple of str
        Other names the place answers to.
    """

    id: str
    name: str
    pixel: tuple[float, float]
    yaw_deg: float | None = None
    aliases: tuple[str, ...] = ()


@dataclass(frozen=True, eq=False)
class Layout:
    """A floor plan read from ``layout.yaml``.

    Attributes
    ----------
    image : ndarray of shape (H, W), uint8
        Gray floor plan, row 0 = top (transparent pixels composited over white).
    path : Path
        The layout YAML it was read from.
    nominal_resolution : float or None
        Metres per pixel as drawn (not trusted; reports only).
    occupied_thresh, free_thresh : float
        map_server thresholds for classing the image's pixels.
    landmarks : tuple of Landmark
    labels : tuple of LayoutLabel
    """

    image: np.ndarray
    path: Path
    nominal_resolution: float | None
    occupied_thresh: float
    free_thresh: float
    landmarks: tuple[Landmark, ...]
    labels: tuple[LayoutLabel, ...]

    @property
    def height(self) -> int:
        """Number of image rows."""
        return int(self.image.shape[0])

    @property
    def width(self) -> int:
        """Number of image columns."""
        return int(self.image.shape[1])

    def landmark(self, landmark_id: Any) -> Landmark | None:
        """The landmark with this id (compared by the one id rule, :mod:`mapcal.ids`), or None."""
        key = id_key(id_text(landmark_id))
        return next((lm for lm in self.landmarks if id_key(lm.id) == key), None)


#: The id rule's text form, under the name this module has always exported (:func:`mapcal.ids.id_text`).
normalise_id = id_text


def _same_id_error(where: str, source: Path | None, kind: str, first: int, again: int,
                   ids: Sequence[str]) -> LayoutFieldError:
    """Two ids of one list that are the same id ignoring case and spacing: both, with their lines."""
    lines: list[int] = []
    if source is not None:
        try:
            lines = sequence_item_lines(read_text_file(source, what="layout", max_bytes=MAX_YAML_BYTES),
                                        kind)
        except InputError:
            lines = []

    def at(k: int) -> str:
        return f" (line {lines[k]})" if k < len(lines) else ""

    return LayoutFieldError(
        f"{where}: {kind}[{again}]{at(again)}: id {ids[again]!r} appears twice: it is the same id as "
        f"{kind}[{first}]{at(first)} {ids[first]!r} (ids are compared ignoring case and spacing, as "
        f"route queries match them); give one of them another id", field=f"{kind}[{again}].id")


def _field_error(where: str, field: str, message: str) -> LayoutFieldError:
    return LayoutFieldError(f"{where}: {field}: {message}", field=field)


def _field_id(value: Any, where: str, field: str) -> str:
    try:
        return normalise_id(value, f"{where}: {field}")
    except InputError as exc:
        raise LayoutFieldError(str(exc), field=field) from exc


def _finite_vector(value: Any, lengths: Sequence[int], where: str, field: str) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)) or len(value) not in lengths:
        want = " or ".join(f"[{', '.join('n' * k)}]" for k in lengths)
        raise _field_error(where, field, f"must be a list {want} of numbers, got {value!r}")
    out: list[float] = []
    for item in value:
        if isinstance(item, bool) or not isinstance(item, (int, float)):
            raise _field_error(where, field, f"must contain numbers, got {item!r}")
        if not math.isfinite(float(item)):
            raise _field_error(where, field, f"must contain finite numbers, got {item!r}")
        out.append(float(item))
    return tuple(out)


def check_on_image(landmarks: Sequence[Landmark], labels: Sequence[LayoutLabel],
                   size: tuple[int, int], where: str) -> None:
    """Refuse marks and labels that lie outside the image (a typo, or swapped u and v).

    Parameters
    ----------
    landmarks, labels : sequences of Landmark and LayoutLabel
        The marks, pixels (u, v) on the floor-plan image.
    size : tuple of 2 ints
        Image ``(width, height)`` in pixels; pixel centres are whole numbers, so
        the image spans u in [-0.5, width - 0.5] and v in [-0.5, height - 0.5].
    where : str
        The layout file, for messages.

    Raises
    ------
    LayoutFieldError
        Naming the first mark outside, with ``field`` such as ``"landmarks[2].pixel"``.
    """
    w, h = size
    groups: tuple[tuple[str, Sequence[Landmark | LayoutLabel]], ...] = (("landmarks", landmarks),
                                                                         ("labels", labels))
    for kind, items in groups:
        for k, item in enumerate(items):
            u, v = item.pixel
            if not (-0.5 <= u <= w - 0.5 and -0.5 <= v <= h - 0.5):
                raise LayoutFieldError(
                    f"{where}: {kind}[{k}] ({item.id}) pixel [{u:g}, {v:g}] lies outside the "
                    f"{w} x {h} image; pixels are (u, v) = (column, row) from the top-left",
                    field=f"{kind}[{k}].pixel")


def _entries(items: Any, where: str, source: Path | None, kind: str,
             allowed: tuple[str, ...]) -> Iterator[tuple[str, dict[str, Any], str]]:
    """The entries of the layout list ``kind``, checked as both lists are: (field path, entry, id).

    Each entry is a mapping with ``id`` and ``pixel`` and only ``allowed`` keys; its id
    follows the one id rule (:mod:`mapcal.ids`), and an id that is the same as an
    earlier one of the list is refused, naming both (and their lines, with ``source``).
    """
    if items is None:
        items = []
    if not isinstance(items, list):
        raise LayoutFieldError(f"{where}: field '{kind}' must be a list, got {type(items).__name__}",
                               field=kind)
    ids: list[str] = []
    for k, item in enumerate(items):
        at = f"{kind}[{k}]"
        if not isinstance(item, dict):
            raise _field_error(where, at, f"must be a mapping with 'id' and 'pixel', got {item!r}")
        unknown = sorted(map(str, set(item) - set(allowed)))
        if unknown:
            raise _field_error(where, at, f"unknown key(s) {', '.join(unknown)}; "
                                          f"allowed: {', '.join(allowed)}")
        if "id" not in item or "pixel" not in item:
            raise _field_error(where, f"{at}.{'pixel' if 'id' in item else 'id'}",
                               "needs both 'id' and 'pixel' [u, v]")
        ids.append(_field_id(item["id"], where, f"{at}.id"))
        if (twice := duplicate_ids(ids)) is not None:
            raise _same_id_error(where, source, kind, *twice, ids)
        yield at, item, ids[-1]


def _parse_landmarks(items: Any, where: str, source: Path | None = None) -> tuple[Landmark, ...]:
    out: list[Landmark] = []
    for at, item, lid in _entries(items, where, source, "landmarks", ("id", "pixel", "world")):
        u, v = _finite_vector(item["pixel"], (2,), where, f"{at}.pixel")
        world = None
        if item.get("world") is not None:
            w = _finite_vector(item["world"], (2, 3), where, f"{at}.world")
            world = (w[0], w[1], w[2] if len(w) == 3 else 0.0)
        out.append(Landmark(id=lid, pixel=(u, v), world=world))
    return tuple(out)


def _parse_labels(items: Any, where: str, source: Path | None = None) -> tuple[LayoutLabel, ...]:
    out: list[LayoutLabel] = []
    for at, item, lid in _entries(items, where, source, "labels",
                                  ("id", "name", "pixel", "yaw_deg", "aliases")):
        name = item.get("name", lid)
        if not isinstance(name, (str, int, float)) or isinstance(name, bool):
            raise _field_error(where, f"{at}.name", f"must be text, got {name!r}")
        u, v = _finite_vector(item["pixel"], (2,), where, f"{at}.pixel")
        yaw = item.get("yaw_deg")
        if yaw is not None:
            if isinstance(yaw, bool) or not isinstance(yaw, (int, float)) or not math.isfinite(yaw):
                raise _field_error(where, f"{at}.yaw_deg", f"must be a finite number of degrees, got {yaw!r}")
            yaw = float(yaw)
        aliases = item.get("aliases") or []
        if isinstance(aliases, str):
            aliases = [aliases]
        if not isinstance(aliases, list) or not all(isinstance(a, (str, int)) and
                                                     not isinstance(a, bool) for a in aliases):
            raise _field_error(where, f"{at}.aliases", f"must be a list of names, got {aliases!r}")
        out.append(LayoutLabel(id=lid, name=str(name), pixel=(u, v), yaw_deg=yaw,
                               aliases=tuple(str(a) for a in aliases)))
    return tuple(out)


@dataclass(frozen=True)
class LayoutFields:
    """The validated fields of a layout mapping, before its image is decoded.

    Attributes
    ----------
    image_path : Path
        The floor-plan image, resolved against the layout's folder.
    nominal_resolution : float or None
        Metres per pixel as drawn.
    occupied_thresh, free_thresh : float
        map_server thresholds.
    landmarks : tuple of Landmark
    labels : tuple of LayoutLabel
    """

    image_path: Path
    nominal_resolution: float | None
    occupied_thresh: float
    free_thresh: float
    landmarks: tuple[Landmark, ...]
    labels: tuple[LayoutLabel, ...]


def parse_layout_mapping(data: Mapping[Any, Any], base_dir: str | os.PathLike[str],
                         where: str, *, source: str | os.PathLike[str] | None = None) -> LayoutFields:
    """Validate a layout mapping (the parsed ``layout.yaml``) without touching its image.

    This is the one validator of layouts: :func:`load_layout` (and so ``calibrate``)
    and the layout editor's save both go through it, then through :func:`check_on_image`.

    Parameters
    ----------
    data : mapping
        The keys of docs/formats.md (``image``, ``nominal_resolution``, thresholds,
        ``landmarks``, ``labels``).
    base_dir : path-like
        Folder a relative ``image`` is resolved against (the layout file's folder).
    where : str
        The layout's name, for messages.
    source : path-like, optional
        The YAML file the mapping was read from: messages about two ids that are
        the same id then give both entries' line numbers.

    Returns
    -------
    LayoutFields

    Raises
    ------
    LayoutFieldError
        The first invalid field, named in the message and in ``field``.

    Examples
    --------
    >>> parse_layout_mapping({"image": "p.png", "labels": [{"id": "A", "pixel": [1]}]}, ".", "x.yaml")
    Traceback (most recent call last):
    ...
    mapcal.errors.LayoutFieldError: x.yaml: labels[0].pixel: must be a list [n, n] of numbers, got [1]
    """
    if not isinstance(data, Mapping):
        raise LayoutFieldError(f"{where}: a layout must be a mapping of keys to values, "
                               f"got a {type(data).__name__}", field="")
    unknown = sorted(str(k) for k in set(data) - set(LAYOUT_KEYS))
    if unknown:
        raise LayoutFieldError(f"{where}: unknown key(s) {', '.join(unknown)}; "
                               f"allowed: {', '.join(LAYOUT_KEYS)}", field=unknown[0])
    image_name = data.get("image")
    if not isinstance(image_name, str) or not image_name.strip():
        raise LayoutFieldError(f"{where}: field 'image' must name the floor-plan image file, "
                               f"got {image_name!r}", field="image")
    image_path = Path(image_name).expanduser()
    if not image_path.is_absolute():
        image_path = Path(os.fspath(base_dir)) / image_path
    nominal = data.get("nominal_resolution")
    if nominal is not None:
        if isinstance(nominal, bool) or not isinstance(nominal, (int, float)) \
                or not math.isfinite(nominal) or nominal <= 0:
            raise LayoutFieldError(f"{where}: field 'nominal_resolution' must be a number > 0 (m/px), "
                                   f"got {nominal!r}", field="nominal_resolution")
        nominal = float(nominal)
    try:
        occ, free = check_thresholds(data.get("occupied_thresh", SAVER_OCCUPIED_THRESH),
                                     data.get("free_thresh", SAVER_FREE_THRESH), where)
    except InputError as exc:
        field = "occupied_thresh" if "'occupied_thresh'" in str(exc) else "free_thresh"
        raise LayoutFieldError(str(exc), field=field) from exc
    src = Path(os.fspath(source)) if source is not None else None
    landmarks = _parse_landmarks(data.get("landmarks"), where, src)
    labels = _parse_labels(data.get("labels"), where, src)
    return LayoutFields(image_path=image_path, nominal_resolution=nominal, occupied_thresh=occ,
                        free_thresh=free, landmarks=landmarks, labels=labels)


def _composite_over_white(gray: np.ndarray, alpha: np.ndarray | None) -> np.ndarray:
    if alpha is None:
        return gray
    a = alpha.astype(np.float32) / 255.0
    return np.rint(gray.astype(np.float32) * a + 255.0 * (1.0 - a)).astype(np.uint8)


def load_layout(path: str | os.PathLike[str], *, max_pixels: int | None = None) -> Layout:
    """Read a floor plan described by ``layout.yaml`` (docs/formats.md).

    Parameters
    ----------
    path : path-like
        The layout YAML; ``image`` is relative to its folder.
    max_pixels : int, optional
        Refuse larger images before decoding (default: :mod:`mapcal.imageio`'s limit).

    Returns
    -------
    Layout

    Raises
    ------
    InputError
        A missing or malformed field, duplicate ids, an image that cannot be read.
    SizeLimitError
        YAML or image above its limit.

    Examples
    --------
    >>> load_layout("missing.yaml")
    Traceback (most recent call last):
    ...
    mapcal.errors.InputError: missing.yaml: layout not found; check the path
    """
    p = Path(os.fspath(path))
    data = load_yaml_mapping(p, what="layout")
    where = str(p)
    fields = parse_layout_mapping(data, p.parent, where, source=p)
    gray, alpha = read_gray_image(fields.image_path, what="layout image", max_pixels=max_pixels)
    img = _composite_over_white(gray, alpha)
    check_on_image(fields.landmarks, fields.labels, (int(img.shape[1]), int(img.shape[0])), where)
    img.setflags(write=False)
    return Layout(image=img, path=p, nominal_resolution=fields.nominal_resolution,
                  occupied_thresh=fields.occupied_thresh, free_thresh=fields.free_thresh,
                  landmarks=fields.landmarks, labels=fields.labels)
