"""Semantic labels: named places in the map frame.

A :class:`Label` is a named pose ("D49 — Johnny's cubicle") in the map frame
(metres, x right, y up; yaw in radians, counter-clockwise from +x, or ``None``
when the place has no preferred heading). Labels come from a floor plan
(``layout.yaml``, pixels) through the calibration's ``layout_to_map``
transform (:func:`labels_to_map`), or from a ``labels.yaml`` file in the map
frame (:func:`load_labels`, docs/formats.md)::

    frame: map
    labels:
      - {id: D49, name: "Johnny's cubicle", pose: [x, y, yaw], aliases: [johnny]}

``pose`` always has three numbers when written; a label without a heading
is written ``pose: [x, y, 0.0]`` with ``any_heading: true`` (DESIGN 4.7).
Reading also accepts ``pose: [x, y]`` (no heading). :func:`snap_to_free` moves labels
that were drawn on furniture (a desk in a cubicle) to the nearest free,
reachable cell of the calibrated map, with the robot's clearance.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from mapcal.atomic import atomic_write_bytes
from mapcal.errors import InputError, PlanningError, short_repr
from mapcal.gridmap import OccupancyMap, cell_on_map, describe_outside, load_yaml_mapping
from mapcal.ids import duplicate_ids, id_text
from mapcal.transform import wrap_heading
from mapcal.yamlio import dump_yaml

__all__ = [
    "Label",
    "LayoutLabelLike",
    "check_labels_on_map",
    "labels_from_mapping",
    "labels_to_map",
    "load_labels",
    "save_labels",
    "snap_to_free",
]


@dataclass(frozen=True)
class Label:
    """A named place in the map frame.

    Attributes
    ----------
    id : str
        Unique short identifier as written on the floor plan (``"D49"``).
    name : str
        Human name (``"Johnny's cubicle"``); the id when the plan gives none.
    x, y : float
        Position in the map frame, metres.
    yaw : float or None
        Heading to arrive with, radians, counter-clockwise from the map's +x
        axis, in (-pi, pi]; ``None`` when any heading will do.
    aliases : tuple of str
        Other names a person may use ("johnny").
    cov : tuple of 2 tuples of 2 floats, or None
        Placement covariance in the map frame, m² (docs/method.md 6.6).
    r95_m : float or None
        Radius about (x, y) holding the true position with 95 % probability, metres.
    """

    id: str
    name: str
    x: float
    y: float
    yaw: float | None = None
    aliases: tuple[str, ...] = ()
    cov: tuple[tuple[float, float], tuple[float, float]] | None = None
    r95_m: float | None = None

    @property
    def pose(self) -> tuple[float, float, float | None]:
        """``(x, y, yaw)`` in the map frame (metres, radians or ``None``)."""
        return (self.x, self.y, self.yaw)

    def describe(self) -> str:
        """``"D49 (Johnny's cubicle)"``, or just the id when the name is the id."""
        return self.id if self.name == self.id else f"{self.id} ({self.name})"


class LayoutLabelLike(Protocol):
    """What :func:`labels_to_map` needs of a floor-plan label (``mapcal.layout.LayoutLabel``).

    Read-only members, so frozen dataclasses qualify.
    """

    @property
    def id(self) -> str: ...
    @property
    def name(self) -> str | None: ...
    @property
    def pixel(self) -> tuple[float, float]: ...
    @property
    def yaw_deg(self) -> float | None: ...
    @property
    def aliases(self) -> Sequence[str]: ...


# --------------------------------------------------------------------------- reading


#: Largest |coordinate| of a label, metres (far beyond any building; keeps arithmetic finite).
MAX_COORDINATE_M = 1e7


def _finite(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{where} must be a number, got {short_repr(value)}")
    try:
        out = float(value)
    except OverflowError:  # a 400-digit integer
        out = math.inf
    if not math.isfinite(out) or abs(out) > MAX_COORDINATE_M:
        raise InputError(f"{where} must be a finite number of at most {MAX_COORDINATE_M:g} in "
                         f"size, got {short_repr(value)}")
    return out


def _text(value: Any, where: str) -> str:
    if isinstance(value, bool) or not isinstance(value, (str, int)):
        raise InputError(f"{where} must be a string (or an integer id), got {value!r}")
    out = str(value).strip()
    if not out:
        raise InputError(f"{where} must not be empty")
    return out


def _id(value: Any, where: str) -> str:
    """A label id by the one id rule (:func:`mapcal.ids.id_text`): text or an integer."""
    if isinstance(value, bool) or not isinstance(value, (str, int)):
        raise InputError(f"{where} must be a string (or an integer id), got {value!r}")
    return id_text(value, where)


def _aliases(value: Any, where: str) -> tuple[str, ...]:
    if value is None:
        return ()
    if isinstance(value, (str, int)) and not isinstance(value, bool):
        value = [value]
    if not isinstance(value, list):
        raise InputError(f"{where} must be a list of strings, got {value!r}")
    return tuple(_text(a, f"{where}[{i}]") for i, a in enumerate(value))


def _label_from_entry(entry: Any, where: str) -> Label:
    if not isinstance(entry, Mapping):
        raise InputError(f"{where} must be a mapping with id, pose (and name, aliases), got {entry!r}")
    unknown = set(entry) - {"id", "name", "pose", "aliases", "any_heading", "cov", "r95_m"}
    if unknown:
        raise InputError(
            f"{where}: unknown key(s) {sorted(map(str, unknown))}; "
            "allowed: id, name, pose, aliases, any_heading, cov, r95_m"
        )
    if "id" not in entry:
        raise InputError(f"{where}: missing 'id'")
    label_id = _id(entry["id"], f"{where}.id")
    name = _text(entry["name"], f"{where}.name") if entry.get("name") is not None else label_id
    pose = entry.get("pose")
    if not isinstance(pose, list) or len(pose) not in (2, 3):
        raise InputError(f"{where}.pose must be [x, y] or [x, y, yaw] (metres, radians), got {pose!r}")
    x = _finite(pose[0], f"{where}.pose[0] (x)")
    y = _finite(pose[1], f"{where}.pose[1] (y)")
    yaw = None
    any_heading = entry.get("any_heading", False)
    if not isinstance(any_heading, bool):
        raise InputError(f"{where}.any_heading must be true or false, got {any_heading!r}")
    if len(pose) == 3 and pose[2] is not None:
        yaw = wrap_heading(_finite(pose[2], f"{where}.pose[2] (yaw, radians)"))
    if any_heading:
        yaw = None
    aliases = _aliases(entry.get("aliases"), f"{where}.aliases")
    cov, r95 = _uncertainty(entry, where)
    return Label(id=label_id, name=name, x=x, y=y, yaw=yaw, aliases=aliases, cov=cov, r95_m=r95)


def _uncertainty(entry: Mapping[str, Any], where: str
                 ) -> tuple[tuple[tuple[float, float], tuple[float, float]] | None, float | None]:
    """``cov`` ([[sxx, sxy], [sxy, syy]], m²) and ``r95_m`` (m) of a labels.yaml entry, if given."""
    cov = entry.get("cov")
    out_cov = None
    if cov is not None:
        if not (isinstance(cov, list) and len(cov) == 2
                and all(isinstance(r, list) and len(r) == 2 for r in cov)):
            raise InputError(f"{where}.cov must be [[sxx, sxy], [sxy, syy]] (m²), got {cov!r}")
        c = [[_finite(v, f"{where}.cov[{i}][{j}]") for j, v in enumerate(r)]
             for i, r in enumerate(cov)]
        out_cov = ((c[0][0], c[0][1]), (c[1][0], c[1][1]))
    r95 = entry.get("r95_m")
    out_r95 = None if r95 is None else _finite(r95, f"{where}.r95_m")
    if out_r95 is not None and out_r95 < 0:
        raise InputError(f"{where}.r95_m must be >= 0 metres, got {r95!r}")
    return out_cov, out_r95


def labels_from_mapping(doc: Any, source: str = "labels") -> list[Label]:
    """Build labels from a parsed ``labels.yaml`` document (docs/formats.md).

    Parameters
    ----------
    doc : mapping
        ``{"frame": "map", "labels": [{id, name, pose, aliases}, ...]}``.
    source : str
        Name used in error messages (usually the file name).

    Returns
    -------
    list of Label
        In file order.

    Raises
    ------
    InputError
        A field is missing or malformed, the frame is not ``map``, or two
        labels share an id.
    """
    if not isinstance(doc, Mapping):
        raise InputError(f"{source}: expected a mapping with 'frame: map' and 'labels: [...]'")
    frame = doc.get("frame", "map")
    if frame != "map":
        raise InputError(
            f"{source}: field 'frame' must be 'map' (labels are poses in the map frame), got {frame!r}"
        )
    entries = doc.get("labels")
    if not isinstance(entries, list):
        raise InputError(f"{source}: field 'labels' must be a list, got {entries!r}")
    labels = [_label_from_entry(e, f"{source}: labels[{i}]") for i, e in enumerate(entries)]
    twice = duplicate_ids(lab.id for lab in labels)   # queries match ids by the same key
    if twice is not None:
        first, again = twice
        raise InputError(
            f"{source}: labels[{again}].id {labels[again].id!r} repeats labels[{first}] "
            f"({labels[first].id!r}); ids must be unique, ignoring case and spacing"
        )
    return labels


def load_labels(path: str | os.PathLike[str]) -> list[Label]:
    """Read a ``labels.yaml`` file (docs/formats.md) into labels in the map frame.

    Parameters
    ----------
    path : path-like
        The YAML file; size-limited and parsed with ``yaml.safe_load``.

    Returns
    -------
    list of Label
        In file order; positions in metres, yaw in radians (or ``None``).

    Raises
    ------
    MapcalError
        The file cannot be read, is too large, is not YAML, or its content is
        malformed (:class:`~mapcal.errors.InputError`).
    """
    doc = load_yaml_mapping(path, what="labels file")
    return labels_from_mapping(doc, source=str(path))


# --------------------------------------------------------------------------- writing


def labels_to_document(labels: Iterable[Label]) -> dict[str, Any]:
    """The ``labels.yaml`` document for ``labels`` (plain dicts and lists, docs/formats.md)."""
    out = []
    for lab in labels:
        pose = [lab.x, lab.y, 0.0 if lab.yaw is None else lab.yaw]
        entry: dict[str, Any] = {"id": lab.id, "name": lab.name, "pose": pose}
        if lab.yaw is None:
            entry["any_heading"] = True
        if lab.aliases:
            entry["aliases"] = list(lab.aliases)
        if lab.cov is not None:
            entry["cov"] = [[float(v) for v in row] for row in lab.cov]
        if lab.r95_m is not None:
            entry["r95_m"] = float(lab.r95_m)
        out.append(entry)
    return {"frame": "map", "labels": out}


def save_labels(labels: Iterable[Label], path: str | os.PathLike[str]) -> Path:
    """Write ``labels`` to ``path`` as ``labels.yaml`` (docs/formats.md), atomically.

    Floats are written with full precision, so :func:`load_labels` gives the
    same labels back. Returns the path written.

    Raises
    ------
    InputError
        Labels that :func:`load_labels` would refuse (e.g. two ids equal ignoring
        case, :mod:`mapcal.ids`): nothing is written, so no command is handed a
        labels file another refuses.
    """
    doc = labels_to_document(labels)
    labels_from_mapping(doc, source=f"{os.fspath(path)} (not written)")   # the reader's rules, first
    text = dump_yaml(doc, sort_keys=False, default_flow_style=None, allow_unicode=True)
    return atomic_write_bytes(path, text.encode("utf-8"))


# --------------------------------------------------------------------------- transform


def _affine_2x3(layout_to_map: Any) -> np.ndarray:
    mat = np.asarray(layout_to_map, dtype=float)
    if mat.shape not in ((3, 3), (2, 3)) or not np.all(np.isfinite(mat)):
        raise InputError(
            f"layout_to_map must be a finite 3x3 (or 2x3) affine matrix, got shape {mat.shape}"
        )
    if mat.shape == (3, 3) and not np.allclose(mat[2], [0.0, 0.0, 1.0]):
        raise InputError(f"layout_to_map must be affine (last row [0, 0, 1]), got {mat[2].tolist()}")
    if abs(np.linalg.det(mat[:2, :2])) < 1e-15:
        raise InputError("layout_to_map is singular (its 2x2 linear part has determinant 0)")
    return mat[:2]


def labels_to_map(layout_labels: Iterable[LayoutLabelLike], layout_to_map: Any) -> list[Label]:
    """Carry floor-plan labels into the map frame.

    Parameters
    ----------
    layout_labels : iterable of LayoutLabel
        Objects with ``id``, ``name`` (may be ``None``), ``pixel`` = (u, v) in
        layout pixels (u right, v down), ``yaw_deg`` (heading drawn on the plan,
        degrees, 0 = +u, counter-clockwise positive *as seen on screen*, i.e.
        towards -v; or ``None``) and ``aliases``.
    layout_to_map : array_like of shape (3, 3)
        Homogeneous affine transform, layout pixel (u, v, 1) -> map (x, y, 1) in
        metres (``calibration.yaml: layout_to_map``).

    Returns
    -------
    list of Label
        Positions ``A @ (u, v, 1)``; headings turned by the transform's linear
        part: the screen direction (cos t, -sin t) in pixels is mapped and its
        map-frame angle taken, so headings rotate with the transform and follow
        a per-axis scale. ``yaw_deg`` ``None`` stays ``None``.

    Examples
    --------
    A plan at 0.05 m/px whose top-left pixel is at y = 10 m (v down, y up):

    >>> class L:  # stand-in for mapcal.layout.LayoutLabel
    ...     id, name, pixel, yaw_deg, aliases = "D49", None, (20.0, 40.0), 90.0, ()
    >>> (lab,) = labels_to_map([L()], [[0.05, 0, 0], [0, -0.05, 10.0], [0, 0, 1]])
    >>> round(lab.x, 6), round(lab.y, 6), round(lab.yaw, 6)
    (1.0, 8.0, 1.570796)
    """
    mat = _affine_2x3(layout_to_map)
    linear = mat[:, :2]
    out: list[Label] = []
    for i, src in enumerate(layout_labels):
        where = f"layout label {i}"
        label_id = _text(src.id, f"{where}.id")
        where = f"layout label {label_id!r}"
        pixel = np.asarray(src.pixel, dtype=float)
        if pixel.shape != (2,) or not np.all(np.isfinite(pixel)):
            raise InputError(f"{where}.pixel must be [u, v] finite numbers, got {src.pixel!r}")
        x, y = mat @ np.array([pixel[0], pixel[1], 1.0])
        yaw = None
        if src.yaw_deg is not None:
            t = math.radians(_finite(src.yaw_deg, f"{where}.yaw_deg"))
            dx, dy = linear @ np.array([math.cos(t), -math.sin(t)])
            yaw = wrap_heading(math.atan2(dy, dx))
        name = _text(src.name, f"{where}.name") if src.name not in (None, "") else label_id
        aliases = _aliases(list(src.aliases) if src.aliases else None, f"{where}.aliases")
        out.append(Label(label_id, name, float(x), float(y), yaw, aliases))
    return out


# --------------------------------------------------------------------------- snapping


def check_labels_on_map(labels: Sequence[Label], occ_map: OccupancyMap, source: str) -> None:
    """Refuse labels outside the map, as ``mapcal route`` refuses a start or goal there.

    The map is the closed rectangle of its cells (:func:`mapcal.gridmap.cell_on_map`).

    Parameters
    ----------
    labels : sequence of Label
        Map-frame positions (m).
    occ_map : OccupancyMap
    source : str
        How the message names the labels, e.g. ``"--labels labels.yaml"``.

    Raises
    ------
    InputError
        One line naming the labels outside (the first few, with positions),
        the map's extent and what would fix it.
    """
    shape = (occ_map.height, occ_map.width)
    outside = [lab for lab in labels
               if cell_on_map(lab.x, lab.y, occ_map.resolution, occ_map.origin, shape) is None]
    if not outside:
        return
    first = outside[0]
    where = describe_outside(first.x, first.y, occ_map.resolution, occ_map.origin, shape)
    rest = ", ".join(f"{lab.id} ({lab.x:.3f}, {lab.y:.3f})" for lab in outside[1:7])
    more = f", ... ({len(outside) - 7} more)" if len(outside) > 7 else ""
    also = f"; also outside: {rest}{more}" if rest else ""
    what = occ_map.path or "the map"
    raise InputError(
        f"{source}: {len(outside)} of {len(labels)} labels lie outside {what}: "
        f"{first.describe()} {where}{also}; are the labels for another map? give labels "
        "in this map's frame (mapcal calibrate writes them for its fused map) or remove those")


def _free_and_obstacle(occ_map: OccupancyMap) -> tuple[np.ndarray, np.ndarray]:
    """Boolean (free, obstacle) masks in OccupancyGrid order (row 0 = bottom).

    Free: occupancy exactly 0 (known free). Obstacle: any occupancy evidence
    (> 0). Unknown (-1) is neither: not a target, not a wall.
    """
    grid = occ_map.to_occupancy_grid()
    return grid == 0, grid > 0


def snap_to_free(
    labels: Sequence[Label], occ_map: OccupancyMap, clearance_m: float,
    map_name: str | None = None, *, driven_xy: np.ndarray | None = None,
    by_labels: bool = False,
) -> tuple[list[Label], list[str]]:
    """Move labels that sit in or too near an obstacle to the nearest free cell.

    A cell is *acceptable* when it is known free and the Euclidean distance
    from its centre to the nearest obstacle cell centre exceeds
    ``clearance_m`` (e.g. the robot radius: the costmap's inscribed zone is
    then avoided). Acceptable cells are grouped into 4-connected regions, as
    the planners join cells (a diagonal step needs both side cells open, so
    cells touching only at a corner are not joined: :mod:`mapcal.nav.route`,
    the OMPL validity). The *main* region is where the robot can drive: the
    region holding most of the positions ``driven_xy`` the robot is known to
    have driven through (its SLAM trajectory), else, with ``by_labels``, the
    region holding most labels, else the largest region (on a map whose
    outside is free, that can be the space around the building). A label
    on an acceptable cell stays where it is (a note warns when that cell is
    outside the main region); any other label moves to the nearest acceptable
    cell of the main region (straight-line distance in metres), keeping its
    heading. Labels outside the map are moved the same way.

    Parameters
    ----------
    labels : sequence of Label
        Labels in the map frame (metres).
    occ_map : OccupancyMap
        The calibrated map.
    clearance_m : float
        Minimum distance to an obstacle, metres (>= 0).
    map_name : str, optional
        How the notes name the map the labels were checked on (default: its
        file, else "the map").
    driven_xy : ndarray of shape (M, 2), optional
        Map-frame positions (m) the robot drove through, e.g. the SLAM
        trajectory in the map frame; the region holding most of the cells
        they visit is the main region. Positions on no acceptable cell (outside
        the map, within the clearance of a wall) are not counted.
    by_labels : bool
        Without a counted ``driven_xy`` position, the region holding most
        labels (on acceptable cells) is the main one, not the largest (for
        labels that belong to the map, as a calibration's do).

    Returns
    -------
    labels : list of Label
        New labels, same order; unmoved labels are returned as they are.
    notes : list of str
        One line per moved or suspicious label, saying how far it moved.

    Raises
    ------
    InputError
        ``clearance_m`` is negative or not finite.
    PlanningError
        The map has no free cell with that clearance.
    """
    if not (isinstance(clearance_m, (int, float)) and math.isfinite(clearance_m) and clearance_m >= 0):
        raise InputError(f"clearance must be a finite distance >= 0 m, got {clearance_m!r}")
    if not labels:
        return [], []
    from scipy import ndimage  # here, not at the top: `mapcal --help` must not load SciPy

    free, obstacle = _free_and_obstacle(occ_map)
    res = float(occ_map.resolution)
    if obstacle.any():
        dist = ndimage.distance_transform_edt(~obstacle, sampling=res)
    else:
        dist = np.full(free.shape, np.inf)
    ok = free & (dist > clearance_m + 1e-9)   # a cell exactly at the clearance is inscribed
    if not ok.any():
        coarse = (f" (its cells are {res:g} m: a grid that coarse leaves no cell clear of "
                  "the walls; use a finer resolution)") if res > clearance_m else ""
        raise PlanningError(
            f"{map_name or occ_map.path or 'map'}: no free cell is farther than "
            f"{clearance_m:.3f} m (the robot's inscribed radius) from an obstacle{coarse}; "
            "check the map or lower the clearance (robot radius)"
        )
    # 4-connected, as the planners step (no corner cutting): the default structure is the cross
    regions, count = ndimage.label(ok)
    xy = np.array([[lab.x, lab.y] for lab in labels], dtype=float)
    target, main_words = _main_region(regions, count, occ_map, driven_xy,
                                      xy if by_labels else None)
    # nearest main-region cell for every cell (indices of the zero = target cells)
    _, (near_r, near_c) = ndimage.distance_transform_edt(~target, return_indices=True)

    where = map_name or (str(occ_map.path) if occ_map.path is not None else "the map")
    h, w = ok.shape
    # the map is the closed rectangle, as mapcal route has it (gridmap.cell_on_map): a label
    # on the upper edge lies in the last cell, not outside
    inside = np.array([cell_on_map(lab.x, lab.y, occ_map.resolution, occ_map.origin, (h, w))
                       is not None for lab in labels], dtype=bool)
    # the cell, clamped to the grid (inside, cell_on_map's; the upper edge in the last cell)
    rc = occ_map.map_to_cell(xy)
    r = np.clip(rc[:, 0], 0, h - 1)
    c = np.clip(rc[:, 1], 0, w - 1)
    stays = inside & ok[r, c]
    goal_rc = np.stack([near_r[r, c], near_c[r, c]], axis=1)
    new_xy = occ_map.cell_to_map(goal_rc)

    out: list[Label] = []
    notes: list[str] = []
    for i, lab in enumerate(labels):
        if stays[i]:
            out.append(lab)
            if not target[r[i], c[i]]:
                notes.append(
                    f"{lab.describe()} at ({lab.x:.3f}, {lab.y:.3f}) is in a free area not connected "
                    f"to the main free region of {where} ({main_words}); it may be unreachable there"
                )
            continue
        nx, ny = (float(v) for v in new_xy[i])
        moved = math.hypot(nx - lab.x, ny - lab.y)
        if not inside[i]:
            why = "outside the map"
        elif obstacle[r[i], c[i]]:
            why = "in an obstacle"
        elif not free[r[i], c[i]]:
            why = "in unknown space"
        elif regions[r[i], c[i]] == 0:
            why = f"closer than {clearance_m:.3f} m to an obstacle"
        else:  # pragma: no cover - stays[i] covers acceptable cells
            why = "not acceptable"
        notes.append(
            f"{lab.describe()}: moved {moved:.3f} m from ({lab.x:.3f}, {lab.y:.3f}) ({why}) to "
            f"({nx:.3f}, {ny:.3f}), the nearest reachable free cell with {clearance_m:.3f} m clearance"
        )
        out.append(Label(lab.id, lab.name, nx, ny, lab.yaw, lab.aliases))
    return out, notes


def _main_region(regions: np.ndarray, count: int, occ_map: OccupancyMap,
                 driven_xy: np.ndarray | None, label_xy: np.ndarray | None
                 ) -> tuple[np.ndarray, str]:
    """The main region's cells (bool, OccupancyGrid order) and how the notes describe it.

    The region (1..count; 0 = not acceptable) holding the most cells with a
    ``driven_xy`` position (map frame, m; a cell counts once, however long the
    robot stood there), else the one holding the most cells with a ``label_xy``
    position, else the largest; ties go to the larger region. Positions on no
    region are not counted.
    """
    sizes = np.bincount(regions.ravel(), minlength=count + 1)
    sizes[0] = 0
    h, w = regions.shape
    for xy, words in ((driven_xy, "the free space the robot drove through"),
                      (label_xy, "the free area holding most labels")):
        if xy is None or not len(xy):
            continue
        pts = np.asarray(xy, dtype=float).reshape(-1, 2)
        rc = occ_map.map_to_cell(pts[np.isfinite(pts).all(axis=1)])
        on = (rc[:, 0] >= 0) & (rc[:, 0] < h) & (rc[:, 1] >= 0) & (rc[:, 1] < w)
        cells = np.unique(rc[on], axis=0)  # each cell once: standing still is not driving more
        votes = np.bincount(regions[cells[:, 0], cells[:, 1]], minlength=count + 1)
        votes[0] = 0
        if votes.any():
            best = np.flatnonzero(votes == votes.max())
            return regions == int(best[np.argmax(sizes[best])]), words
    return regions == int(np.argmax(sizes)), "the largest free area"
