"""The floor plan (``layout.yaml``, docs/formats.md): image, VLP landmark marks and labels.

The floor plan is an ordinary 8-bit image in which dark pixels are obstacles
(``occupied_thresh`` / ``free_thresh`` as in map_server). Landmarks are the VLP
lights marked on it, with their world coordinates when the LED-ID database
gives them; labels are the semantic places ("D49 — Johnny's cubicle").

Identifiers are normalised to strings (:func:`normalise_id`) so that the
YAML integer ``1`` and the CSV text ``"1"`` name the same landmark.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mapcal.errors import InputError, LayoutFieldError
from mapcal.gridmap import SAVER_FREE_THRESH, SAVER_OCCUPIED_THRESH, check_thresholds
from mapcal.imageio import load_yaml_mapping, read_gray_image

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
        """The landmark with this id (any spelling :func:`normalise_id` accepts), or None."""
        key = normalise_id(landmark_id)
        return next((lm for lm in self.landmarks if lm.id == key), None)


def normalise_id(value: Any, where: str = "id") -> str:
    """Text form of a landmark or label id: ``1``, ``1.0`` and ``" 1 "`` all give ``"1"``.

    Raises
    ------
    InputError
        Booleans, empty text, non-finite or fractional numbers, containers.
    """
    if isinstance(value, bool) or value is None:
        raise InputError(f"{where}: must be an integer or text, got {value!r}")
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        if not math.isfinite(value) or value != int(value):
            raise InputError(f"{where}: numeric id must be a whole number, got {value!r}")
        return str(int(value))
    if isinstance(value, str):
        text = value.strip()
        if not text:
            raise InputError(f"{where}: id is empty; give the LED or label id")
        try:
            num = float(text)
        except ValueError:
            return text
        if math.isfinite(num) and num == int(num) and text.lstrip("+-").replace(".", "", 1).isdigit():
            return str(int(num))
        return text
    raise InputError(f"{where}: must be an integer or text, got a {type(value).__name__}")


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


def _parse_landmarks(items: Any, where: str) -> tuple[Landmark, ...]:
    if items is None:
        items = []
    if not isinstance(items, list):
        raise LayoutFieldError(f"{where}: field 'landmarks' must be a list, got {type(items).__name__}",
                               field="landmarks")
    out: list[Landmark] = []
    seen: set[str] = set()
    for k, item in enumerate(items):
        at = f"landmarks[{k}]"
        if not isinstance(item, dict):
            raise _field_error(where, at, f"must be a mapping with 'id' and 'pixel', got {item!r}")
        unknown = sorted(map(str, set(item) - {"id", "pixel", "world"}))
        if unknown:
            raise _field_error(where, at, f"unknown key(s) {', '.join(unknown)}; allowed: id, pixel, world")
        if "id" not in item or "pixel" not in item:
            raise _field_error(where, f"{at}.{'pixel' if 'id' in item else 'id'}",
                               "needs both 'id' and 'pixel' [u, v]")
        lid = _field_id(item["id"], where, f"{at}.id")
        if lid in seen:
            raise LayoutFieldError(f"{where}: {at}: landmark id {lid!r} appears twice; ids must be unique",
                                   field=f"{at}.id")
        seen.add(lid)
        u, v = _finite_vector(item["pixel"], (2,), where, f"{at}.pixel")
        world = None
        if item.get("world") is not None:
            w = _finite_vector(item["world"], (2, 3), where, f"{at}.world")
            world = (w[0], w[1], w[2] if len(w) == 3 else 0.0)
        out.append(Landmark(id=lid, pixel=(u, v), world=world))
    return tuple(out)


def _parse_labels(items: Any, where: str) -> tuple[LayoutLabel, ...]:
    if items is None:
        items = []
    if not isinstance(items, list):
        raise LayoutFieldError(f"{where}: field 'labels' must be a list, got {type(items).__name__}",
                               field="labels")
    out: list[LayoutLabel] = []
    seen: set[str] = set()
    for k, item in enumerate(items):
        at = f"labels[{k}]"
        if not isinstance(item, dict):
            raise _field_error(where, at, f"must be a mapping with 'id' and 'pixel', got {item!r}")
        unknown = sorted(map(str, set(item) - {"id", "name", "pixel", "yaw_deg", "aliases"}))
        if unknown:
            raise _field_error(where, at, f"unknown key(s) {', '.join(unknown)}; "
                               "allowed: id, name, pixel, yaw_deg, aliases")
        if "id" not in item or "pixel" not in item:
            raise _field_error(where, f"{at}.{'pixel' if 'id' in item else 'id'}",
                               "needs both 'id' and 'pixel' [u, v]")
        lid = _field_id(item["id"], where, f"{at}.id")
        if lid in seen:
            raise LayoutFieldError(f"{where}: {at}: label id {lid!r} appears twice; ids must be unique",
                                   field=f"{at}.id")
        seen.add(lid)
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
                         where: str) -> LayoutFields:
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
    landmarks = _parse_landmarks(data.get("landmarks"), where)
    labels = _parse_labels(data.get("labels"), where)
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
    fields = parse_layout_mapping(data, p.parent, where)
    gray, alpha = read_gray_image(fields.image_path, what="layout image", max_pixels=max_pixels)
    img = _composite_over_white(gray, alpha)
    check_on_image(fields.landmarks, fields.labels, (int(img.shape[1]), int(img.shape[0])), where)
    img.setflags(write=False)
    return Layout(image=img, path=p, nominal_resolution=fields.nominal_resolution,
                  occupied_thresh=fields.occupied_thresh, free_thresh=fields.free_thresh,
                  landmarks=fields.landmarks, labels=fields.labels)
