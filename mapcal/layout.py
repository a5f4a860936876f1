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
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mapcal.errors import InputError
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


def _same_id_error(source: Path, kind: str, first: int, again: int, ids: Sequence[str]) -> InputError:
    """The message for two ids of one list that are the same id ignoring case and spacing."""
    try:
        lines = sequence_item_lines(read_text_file(source, what="layout", max_bytes=MAX_YAML_BYTES), kind)
    except InputError:
        lines = []

    def at(k: int) -> str:
        return f" (line {lines[k]})" if k < len(lines) else ""

    return InputError(
        f"{source}: {kind}[{again}]{at(again)} id {ids[again]!r} is the same id as {kind}[{first}]"
        f"{at(first)} {ids[first]!r}: ids are compared ignoring case and spacing (as route queries "
        f"match them); give one of them another id")


def _finite_vector(value: Any, lengths: Sequence[int], where: str) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)) or len(value) not in lengths:
        want = " or ".join(f"[{', '.join('n' * k)}]" for k in lengths)
        raise InputError(f"{where}: must be a list {want} of numbers, got {value!r}")
    out: list[float] = []
    for item in value:
        if isinstance(item, bool) or not isinstance(item, (int, float)):
            raise InputError(f"{where}: must contain numbers, got {item!r}")
        if not math.isfinite(float(item)):
            raise InputError(f"{where}: must contain finite numbers, got {item!r}")
        out.append(float(item))
    return tuple(out)


def _check_on_image(landmarks: Sequence[Landmark], labels: Sequence[LayoutLabel],
                    shape: tuple[int, ...], where: str) -> None:
    """Refuse marks and labels that lie outside the image (a typo, or swapped u and v)."""
    h, w = shape[:2]
    groups: tuple[tuple[str, Sequence[Landmark | LayoutLabel]], ...] = (("landmarks", landmarks),
                                                                        ("labels", labels))
    for kind, items in groups:
        for k, item in enumerate(items):
            u, v = item.pixel
            if not (-0.5 <= u <= w - 0.5 and -0.5 <= v <= h - 0.5):
                raise InputError(
                    f"{where}: {kind}[{k}] ({item.id}) pixel [{u:g}, {v:g}] lies outside the "
                    f"{w} x {h} image; pixels are (u, v) = (column, row) from the top-left")


def _entries(items: Any, where: str, source: Path, kind: str,
             allowed: tuple[str, ...]) -> Iterator[tuple[str, dict[str, Any], str]]:
    """The entries of the layout list ``kind``, checked as both lists are: (where, entry, id).

    Each entry is a mapping with ``id`` and ``pixel`` and only ``allowed`` keys; its id
    follows the one id rule, and one that repeats an earlier id of the list is refused.
    """
    if items is None:
        items = []
    if not isinstance(items, list):
        raise InputError(f"{where}: field '{kind}' must be a list, got {type(items).__name__}")
    ids: list[str] = []
    for k, item in enumerate(items):
        at = f"{where}: {kind}[{k}]"
        if not isinstance(item, dict):
            raise InputError(f"{at}: must be a mapping with 'id' and 'pixel', got {item!r}")
        unknown = sorted(set(item) - set(allowed))
        if unknown:
            raise InputError(f"{at}: unknown key(s) {', '.join(map(str, unknown))}; "
                             f"allowed: {', '.join(allowed)}")
        if "id" not in item or "pixel" not in item:
            raise InputError(f"{at}: needs both 'id' and 'pixel' [u, v]")
        ids.append(id_text(item["id"], f"{at}.id"))
        if (twice := duplicate_ids(ids)) is not None:
            raise _same_id_error(source, kind, *twice, ids)
        yield at, item, ids[-1]


def _parse_landmarks(items: Any, where: str, source: Path) -> tuple[Landmark, ...]:
    out: list[Landmark] = []
    for at, item, lid in _entries(items, where, source, "landmarks", ("id", "pixel", "world")):
        u, v = _finite_vector(item["pixel"], (2,), f"{at}.pixel")
        world = None
        if item.get("world") is not None:
            w = _finite_vector(item["world"], (2, 3), f"{at}.world")
            world = (w[0], w[1], w[2] if len(w) == 3 else 0.0)
        out.append(Landmark(id=lid, pixel=(u, v), world=world))
    return tuple(out)


def _parse_labels(items: Any, where: str, source: Path) -> tuple[LayoutLabel, ...]:
    out: list[LayoutLabel] = []
    for at, item, lid in _entries(items, where, source, "labels",
                                  ("id", "name", "pixel", "yaw_deg", "aliases")):
        name = item.get("name", lid)
        if not isinstance(name, (str, int, float)) or isinstance(name, bool):
            raise InputError(f"{at}.name: must be text, got {name!r}")
        u, v = _finite_vector(item["pixel"], (2,), f"{at}.pixel")
        yaw = item.get("yaw_deg")
        if yaw is not None:
            if isinstance(yaw, bool) or not isinstance(yaw, (int, float)) or not math.isfinite(yaw):
                raise InputError(f"{at}.yaw_deg: must be a finite number of degrees, got {yaw!r}")
            yaw = float(yaw)
        aliases = item.get("aliases") or []
        if isinstance(aliases, str):
            aliases = [aliases]
        if not isinstance(aliases, list) or not all(isinstance(a, (str, int)) and
                                                     not isinstance(a, bool) for a in aliases):
            raise InputError(f"{at}.aliases: must be a list of names, got {aliases!r}")
        out.append(LayoutLabel(id=lid, name=str(name), pixel=(u, v), yaw_deg=yaw,
                               aliases=tuple(str(a) for a in aliases)))
    return tuple(out)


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
    unknown = sorted(str(k) for k in set(data) - set(LAYOUT_KEYS))
    if unknown:
        raise InputError(f"{where}: unknown key(s) {', '.join(unknown)}; allowed: {', '.join(LAYOUT_KEYS)}")
    image_name = data.get("image")
    if not isinstance(image_name, str) or not image_name.strip():
        raise InputError(f"{where}: field 'image' must name the floor-plan image file, got {image_name!r}")
    image_path = Path(image_name).expanduser()
    if not image_path.is_absolute():
        image_path = p.parent / image_path
    nominal = data.get("nominal_resolution")
    if nominal is not None:
        if isinstance(nominal, bool) or not isinstance(nominal, (int, float)) \
                or not math.isfinite(nominal) or nominal <= 0:
            raise InputError(f"{where}: field 'nominal_resolution' must be a number > 0 (m/px), "
                             f"got {nominal!r}")
        nominal = float(nominal)
    occ, free = check_thresholds(data.get("occupied_thresh", SAVER_OCCUPIED_THRESH),
                                 data.get("free_thresh", SAVER_FREE_THRESH), where)
    landmarks = _parse_landmarks(data.get("landmarks"), where, p)
    labels = _parse_labels(data.get("labels"), where, p)
    gray, alpha = read_gray_image(image_path, what="layout image", max_pixels=max_pixels)
    img = _composite_over_white(gray, alpha)
    _check_on_image(landmarks, labels, img.shape, where)
    img.setflags(write=False)
    return Layout(image=img, path=p, nominal_resolution=nominal, occupied_thresh=occ,
                  free_thresh=free, landmarks=landmarks, labels=labels)
