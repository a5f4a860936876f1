"""Occupancy maps in ROS map_server format: the value type, reading, writing, pixel <-> map.

Conventions (the only home of these formulas in mapcal):

- Pixel coordinates (u, v): u to the right, v down, origin at the centre of
  the top-left pixel.
- Map frame (x, y): metres, x right, y up. ``origin = (x0, y0, yaw)`` is the
  pose of the lower-left corner of the lower-left pixel. The pixel (u, v) of
  an image with h rows has its centre at ``x = x0 + (u + 0.5) res``,
  ``y = y0 + (h - v - 0.5) res``. Like costmap_2d and navfn we store the yaw
  and ignore it in conversions (almost nothing in the ROS navigation stack
  uses it; see ros-planning/navigation#166).
- OccupancyGrid cells (r, c): nav_msgs order, row 0 = the bottom image row;
  the centre of cell (r, c) is ``x = x0 + (c + 0.5) res``, ``y = y0 + (r + 0.5) res``.

Reading follows Nav2's current ``map_io`` (main / jazzy) by default and ROS 1
map_server's ``image_loader.cpp`` with ``dialect="ros1"``; the two differ only
in threshold inclusiveness, the scale-mode formula, raw mode and alpha handling
(see :func:`occupancy_from_image`).
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mapcal.atomic import atomic_write_bytes
from mapcal.errors import InputError, OutputError
from mapcal.imageio import gray_and_alpha, load_yaml_mapping, read_image, to_8bit
from mapcal.occupancy import DIALECTS, MODES, occupancy_from_image

__all__ = ["DIALECTS", "MODES", "OccupancyMap", "cell_to_map", "check_thresholds", "grid_to_gray",
           "load_map", "load_yaml_mapping", "map_to_cell", "map_to_pixel", "occupancy_counts",
           "occupancy_from_image", "pixel_to_map", "save_map"]


#: Gray values map_saver writes.
FREE_GRAY, OCCUPIED_GRAY, UNKNOWN_GRAY = 254, 0, 205
#: Thresholds map_saver writes (never 0.25: it reloads 205 as free).
SAVER_OCCUPIED_THRESH, SAVER_FREE_THRESH = 0.65, 0.196

REQUIRED_KEYS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")


# --------------------------------------------------------------------------- conversions
def pixel_to_map(uv: np.ndarray, resolution: float, origin: tuple[float, float, float] | np.ndarray,
                 height: int) -> np.ndarray:
    """Map-frame position (m) of pixel coordinates.

    Parameters
    ----------
    uv : array_like of shape (N, 2) or (2,)
        Pixel coordinates (u right, v down, origin at the top-left pixel's centre).
    resolution : float
        Metres per pixel.
    origin : sequence of 3 floats
        (x0, y0, yaw) of the lower-left corner of the lower-left pixel; yaw ignored.
    height : int
        Number of image rows.

    Returns
    -------
    ndarray of the shape of ``uv``
        (x, y) in metres.

    Examples
    --------
    >>> pixel_to_map([0, 9], 0.1, (2.0, 3.0, 0.0), 10)
    array([2.05, 3.05])
    """
    uv = np.asarray(uv, dtype=float)
    x = origin[0] + (uv[..., 0] + 0.5) * resolution
    y = origin[1] + (height - uv[..., 1] - 0.5) * resolution
    return np.stack([x, y], axis=-1)


def map_to_pixel(xy: np.ndarray, resolution: float, origin: tuple[float, float, float] | np.ndarray,
                 height: int) -> np.ndarray:
    """Pixel coordinates (float) of map-frame positions; the inverse of :func:`pixel_to_map`.

    Parameters
    ----------
    xy : array_like of shape (N, 2) or (2,)
        Positions in metres, map frame.

    Returns
    -------
    ndarray of the shape of ``xy``
        (u, v); round with ``np.floor(uv + 0.5)`` for the pixel index.
    """
    xy = np.asarray(xy, dtype=float)
    u = (xy[..., 0] - origin[0]) / resolution - 0.5
    v = height - (xy[..., 1] - origin[1]) / resolution - 0.5
    return np.stack([u, v], axis=-1)


def cell_to_map(rc: np.ndarray, resolution: float,
                origin: tuple[float, float, float] | np.ndarray) -> np.ndarray:
    """Map-frame centre (m) of OccupancyGrid cells (row from the bottom, column).

    Parameters
    ----------
    rc : array_like of shape (N, 2) or (2,)
        (row, col) indices, row 0 = bottom row (nav_msgs order).

    Returns
    -------
    ndarray
        (x, y) of the cell centres in metres.
    """
    rc = np.asarray(rc, dtype=float)
    x = origin[0] + (rc[..., 1] + 0.5) * resolution
    y = origin[1] + (rc[..., 0] + 0.5) * resolution
    return np.stack([x, y], axis=-1)


def map_to_cell(xy: np.ndarray, resolution: float,
                origin: tuple[float, float, float] | np.ndarray) -> np.ndarray:
    """OccupancyGrid cell (row from the bottom, col) containing map-frame positions.

    As costmap_2d's ``worldToMap``: ``floor((x - x0) / res)``. Indices may be
    outside the grid; callers check bounds.

    Returns
    -------
    ndarray of int64
        (row, col).
    """
    xy = np.asarray(xy, dtype=float)
    col = np.floor((xy[..., 0] - origin[0]) / resolution)
    row = np.floor((xy[..., 1] - origin[1]) / resolution)
    return np.stack([row, col], axis=-1).astype(np.int64)


def map_to_cell_scalar(x: float, y: float, resolution: float,
                       origin: tuple[float, float, float] | np.ndarray) -> tuple[int, int]:
    """:func:`map_to_cell` for one position, without numpy overhead (for per-point callbacks).

    Parameters
    ----------
    x, y : float
        Map-frame position, m.
    resolution : float
        Metres per cell.
    origin : (x0, y0, yaw)
        Map-frame pose of the lower-left corner of cell (0, 0).

    Returns
    -------
    (row, col) : tuple of int
        ``floor((y - y0) / res), floor((x - x0) / res)``: the same cell as
        :func:`map_to_cell` for every input (the same IEEE operations); may be
        outside the grid.
    """
    return (math.floor((y - float(origin[1])) / resolution),
            math.floor((x - float(origin[0])) / resolution))


#: A position at most this many cells beyond a map edge lies on the edge: the float rounding of
#: ``x0 + width * res`` and of ``(x - x0) / res`` (far below a micrometre on any map) must not
#: decide whether the edge a message prints is on the map.
EDGE_TOLERANCE_CELLS = 1e-6


def cell_on_map(x: float, y: float, resolution: float,
                origin: tuple[float, float, float] | np.ndarray,
                shape: tuple[int, int]) -> tuple[int, int] | None:
    """The cell holding a map-frame position on the closed map rectangle, or None outside it.

    The map covers ``x0 <= x <= x0 + W * res`` and ``y0 <= y <= y0 + H * res``
    (metres), edges included: a position on the upper (or right) edge belongs
    to the last row (column), as one on the lower edge belongs to the first.
    Positions within :data:`EDGE_TOLERANCE_CELLS` of an edge are on it; farther
    out, or NaN, is outside. Inside, the cell is :func:`map_to_cell_scalar`'s.

    Parameters
    ----------
    x, y : float
        Map-frame position, m.
    resolution : float
        Metres per cell.
    origin : (x0, y0, yaw)
        Map-frame pose of the lower-left corner of cell (0, 0).
    shape : (H, W)
        Rows and columns of the grid.

    Returns
    -------
    (row, col) or None
    """
    h, w = shape
    fr = (y - float(origin[1])) / resolution
    fc = (x - float(origin[0])) / resolution
    tol = EDGE_TOLERANCE_CELLS
    if not (-tol <= fr <= h + tol and -tol <= fc <= w + tol):
        return None
    return min(max(math.floor(fr), 0), h - 1), min(max(math.floor(fc), 0), w - 1)


def describe_outside(x: float, y: float, resolution: float,
                     origin: tuple[float, float, float] | np.ndarray,
                     shape: tuple[int, int]) -> str:
    """``"(x, y) is outside the map (x lo..hi, y lo..hi m, edges included)"`` for a refused position.

    Printed with as many decimals (3 or more) as it takes for the refused
    coordinate to read outside the printed range (a value a micrometre past
    the edge is not printed as the edge itself).
    """
    h, w = shape
    x0, y0 = float(origin[0]), float(origin[1])
    ranges = ((x, x0, x0 + w * resolution), (y, y0, y0 + h * resolution))
    slack = EDGE_TOLERANCE_CELLS * resolution  # on the map, as cell_on_map decides
    digits = 3
    for digits in range(3, 13):
        if all(lo - slack <= v <= hi + slack
               or not round(lo, digits) <= round(v, digits) <= round(hi, digits)
               for v, lo, hi in ranges):
            break
    (xl, xh), (yl, yh) = ((f"{lo:.{digits}f}", f"{hi:.{digits}f}") for _, lo, hi in ranges)
    return (f"({x:.{digits}f}, {y:.{digits}f}) is outside the map (x {xl}..{xh}, y {yl}..{yh} m, "
            "edges included)")


# --------------------------------------------------------------------------- the value type
@dataclass(frozen=True, eq=False)
class OccupancyMap:
    """A map_server map: image, metadata and where it came from.

    Attributes
    ----------
    image : ndarray of shape (H, W), uint8
        Gray values in image row order (row 0 = top); colour images hold the
        channel average. Read-only: a writeable array given to the constructor
        is copied (the caller's array is left as it was); a read-only one is kept.
    resolution : float
        Metres per pixel.
    origin : tuple of 3 floats
        (x0, y0, yaw): pose of the lower-left corner of the lower-left pixel,
        metres and radians. The yaw is stored, not applied (as in ROS).
    negate, occupied_thresh, free_thresh, mode
        As in the map_server YAML.
    alpha : ndarray of shape (H, W), uint8, or None
        Alpha channel (255 opaque), when the image had one.
    path : Path or None
        The YAML file the map was read from.
    image_path : Path or None
        The image file the map was read from.
    dialect : {"nav2", "ros1"}
        Loader rules :meth:`to_occupancy_grid` applies by default.
    pixels : ndarray or None
        The image as stored (channels R, G, B, A), kept for exact dialect rules
        on colour images; None for gray images.
    warnings : tuple of str
        What a ROS user should know about how the file reads (e.g. a
        ``free_thresh`` that turns map_saver's unknown gray 205 into free).
    """

    image: np.ndarray
    resolution: float
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    negate: bool = False
    occupied_thresh: float = SAVER_OCCUPIED_THRESH
    free_thresh: float = SAVER_FREE_THRESH
    mode: str = "trinary"
    alpha: np.ndarray | None = None
    path: Path | None = None
    image_path: Path | None = None
    dialect: str = "nav2"
    pixels: np.ndarray | None = field(default=None, repr=False)
    warnings: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        img = np.asarray(self.image)
        if img.ndim != 2 or img.dtype != np.uint8 or img.size == 0:
            raise InputError("OccupancyMap.image must be a non-empty 2-D uint8 array, got "
                             f"{img.dtype} of shape {img.shape}")
        _check_resolution(self.resolution, "OccupancyMap")
        check_thresholds(self.occupied_thresh, self.free_thresh, "OccupancyMap")
        if self.mode not in MODES:
            raise InputError(f"OccupancyMap: unknown mode {self.mode!r}; use one of {', '.join(MODES)}")
        if self.dialect not in DIALECTS:
            raise InputError(f"OccupancyMap: unknown dialect {self.dialect!r}; use nav2 or ros1")
        if img.flags.writeable:
            # the map keeps its own read-only copy: the caller's array stays theirs, writeable
            img = img.copy()
            img.setflags(write=False)
        object.__setattr__(self, "image", img)
        object.__setattr__(self, "origin", tuple(float(o) for o in self.origin))

    @property
    def height(self) -> int:
        """Number of image rows."""
        return int(self.image.shape[0])

    @property
    def width(self) -> int:
        """Number of image columns."""
        return int(self.image.shape[1])

    @property
    def shape(self) -> tuple[int, int]:
        """(height, width) in pixels."""
        return (self.height, self.width)

    def to_occupancy_grid(self, dialect: str | None = None) -> np.ndarray:
        """OccupancyGrid values in nav_msgs order.

        Parameters
        ----------
        dialect : {"nav2", "ros1"}, optional
            Loader rules (default: the map's own :attr:`dialect`).

        Returns
        -------
        ndarray of shape (H, W), int8
            0..100 or -1 unknown; row 0 = the BOTTOM image row.
        """
        if self.pixels is not None:
            px = self.pixels
        elif self.alpha is not None:
            px = np.dstack([self.image, self.alpha])
        else:
            px = self.image
        values = occupancy_from_image(
            px, mode=self.mode, negate=self.negate, occupied_thresh=self.occupied_thresh,
            free_thresh=self.free_thresh, dialect=dialect or self.dialect)
        return np.ascontiguousarray(values[::-1])

    @classmethod
    def from_occupancy_grid(cls, grid: np.ndarray, resolution: float,
                            origin: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> OccupancyMap:
        """Build a trinary map from OccupancyGrid values, as map_saver renders them.

        Parameters
        ----------
        grid : ndarray of shape (H, W)
            Values 0..100 or -1 (any other negative is unknown), row 0 = bottom.
        resolution : float
            Metres per cell.
        origin : (x0, y0, yaw)
            Map-frame pose of the grid's lower-left corner.

        Returns
        -------
        OccupancyMap
            Gray 254 where ``0 <= v <= 25``, 0 where ``v >= 65``, 205 elsewhere
            (map_saver's rendering); thresholds 0.65 / 0.196, trinary, so that
            reloading gives 0 / 100 / -1.
        """
        x0, y0, yaw = (float(v) for v in origin)
        return cls(image=grid_to_gray(grid)[::-1].copy(), resolution=float(resolution),
                   origin=(x0, y0, yaw))

    def pixel_to_map(self, uv: np.ndarray) -> np.ndarray:
        """Map-frame (x, y) in metres of pixel coordinates (u, v); see :func:`pixel_to_map`."""
        return pixel_to_map(uv, self.resolution, self.origin, self.height)

    def map_to_pixel(self, xy: np.ndarray) -> np.ndarray:
        """Pixel coordinates (u, v) of map-frame positions (m); see :func:`map_to_pixel`."""
        return map_to_pixel(xy, self.resolution, self.origin, self.height)

    def cell_to_map(self, rc: np.ndarray) -> np.ndarray:
        """Map-frame centres of OccupancyGrid cells (row from bottom, col); see :func:`cell_to_map`."""
        return cell_to_map(rc, self.resolution, self.origin)

    def map_to_cell(self, xy: np.ndarray) -> np.ndarray:
        """OccupancyGrid cells (row from bottom, col) holding map positions; see :func:`map_to_cell`."""
        return map_to_cell(xy, self.resolution, self.origin)

    def extent(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the map in metres (for plotting)."""
        x0, y0 = self.origin[0], self.origin[1]
        return (x0, x0 + self.width * self.resolution, y0, y0 + self.height * self.resolution)


def grid_to_gray(grid: np.ndarray, occupied: int = 65, free: int = 25) -> np.ndarray:
    """map_saver's rendering of OccupancyGrid values: 254 free, 0 occupied, 205 otherwise.

    ``0 <= v <= free`` -> 254, ``v >= occupied`` -> 0, anything else (unknown,
    in between) -> 205, with map_saver's default thresholds (``--occ 65
    --free 25``). The array keeps its row order.
    """
    g = np.asarray(grid).astype(np.int16)
    out = np.full(g.shape, UNKNOWN_GRAY, dtype=np.uint8)
    out[(g >= 0) & (g <= free)] = FREE_GRAY
    out[g >= occupied] = OCCUPIED_GRAY
    return out


# --------------------------------------------------------------------------- YAML checks
def _check_resolution(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{where}: field 'resolution' must be a number (metres per pixel), "
                         f"got {value!r}")
    res = float(value)
    if not math.isfinite(res) or res <= 0:
        raise InputError(f"{where}: field 'resolution' must be a finite number > 0 (metres per "
                         f"pixel), got {value!r}")
    return res


def check_thresholds(occ: Any, free: Any, where: str) -> tuple[float, float]:
    """Validate map_server thresholds: numbers in [0, 1] with free below occupied.

    Returns ``(occupied_thresh, free_thresh)`` as floats; raises
    :class:`InputError` naming ``where`` and the field otherwise.
    """
    vals = []
    for name, v in (("occupied_thresh", occ), ("free_thresh", free)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
            raise InputError(f"{where}: field '{name}' must be a number in [0, 1], got {v!r}")
        if not 0.0 <= float(v) <= 1.0:
            raise InputError(f"{where}: field '{name}' must be in [0, 1], got {v!r}")
        vals.append(float(v))
    if vals[1] >= vals[0]:
        raise InputError(f"{where}: free_thresh ({vals[1]}) must be below occupied_thresh "
                         f"({vals[0]}); map_saver writes 0.196 and 0.65")
    return vals[0], vals[1]


def _check_origin(value: Any, where: str) -> tuple[float, float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise InputError(f"{where}: field 'origin' must be a list of 3 numbers [x, y, yaw], "
                         f"got {value!r}")
    out = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
            raise InputError(f"{where}: field 'origin' must hold 3 finite numbers [x, y, yaw], "
                             f"got {value!r}")
        out.append(float(v))
    return out[0], out[1], out[2]


def _check_negate(value: Any, where: str, dialect: str = "nav2") -> bool:
    if dialect == "ros1" and not (isinstance(value, int) and not isinstance(value, bool)):
        # ROS 1 map_server reads negate as an int (main.cpp 217-222): true/false is an error there
        raise InputError(f"{where}: field 'negate' must be 0 or 1 for ROS 1 map_server "
                         f"(it rejects {value!r}); write negate: {int(value is True)}"
                         if isinstance(value, bool) else
                         f"{where}: field 'negate' must be 0 or 1, got {value!r}")
    if isinstance(value, bool):
        return value
    if isinstance(value, int):
        return value != 0
    if isinstance(value, str) and value.strip().lower() in ("true", "false", "0", "1"):
        return value.strip().lower() in ("true", "1")
    raise InputError(f"{where}: field 'negate' must be 0 or 1 (or true/false), got {value!r}")


def _check_mode(value: Any, where: str, dialect: str = "nav2") -> str:
    if value is None:
        return "trinary"
    if dialect == "ros1" and isinstance(value, str) and value not in MODES:
        # ROS 1 map_server compares the exact strings (main.cpp 235-252)
        raise InputError(f"{where}: field 'mode' must be exactly trinary, scale or raw for ROS 1 "
                         f"map_server (it rejects {value!r})")
    if not isinstance(value, str) or value.strip().lower() not in MODES:
        raise InputError(f"{where}: field 'mode' must be one of {', '.join(MODES)}, got {value!r}")
    return value.strip().lower()


def parse_map_yaml(data: dict[str, Any], yaml_path: Path, dialect: str = "nav2") -> dict[str, Any]:
    """Validate a map_server YAML mapping and return its typed fields.

    Returns a dict with ``image_path`` (resolved against the YAML's folder),
    ``resolution``, ``origin``, ``negate``, ``occupied_thresh``,
    ``free_thresh`` and ``mode``. Raises :class:`InputError` naming the field.
    The ros1 dialect refuses what ROS 1 map_server refuses: ``negate: true``
    (it reads an int) and a ``mode`` not spelt exactly ``trinary`` / ``scale``
    / ``raw``; Nav2 accepts both.
    """
    where = str(yaml_path)
    missing = [k for k in REQUIRED_KEYS if k not in data]
    if missing:
        raise InputError(f"{where}: missing required field(s) {', '.join(missing)}; a map_server "
                         "YAML needs image, resolution, origin, negate, occupied_thresh, free_thresh")
    image = data["image"]
    if not isinstance(image, str) or not image.strip():
        raise InputError(f"{where}: field 'image' must be a non-empty file name, got {image!r}")
    image_path = Path(image)
    if not image_path.is_absolute():
        image_path = yaml_path.parent / image_path
    occ, free = check_thresholds(data["occupied_thresh"], data["free_thresh"], where)
    return {
        "image_path": image_path,
        "resolution": _check_resolution(data["resolution"], where),
        "origin": _check_origin(data["origin"], where),
        "negate": _check_negate(data["negate"], where, dialect),
        "occupied_thresh": occ,
        "free_thresh": free,
        "mode": _check_mode(data.get("mode"), where, dialect),
    }


def unknown_gray_warning(occ_map: OccupancyMap) -> str | None:
    """A warning when map_saver's unknown gray 205 reads as free under the map's thresholds.

    Nav2 humble's map_saver wrote ``free_thresh: 0.25`` by default; with it the
    unknown cells (205) of a trinary map load as free (navigation2#5278).
    """
    if occ_map.mode == "raw":
        return None
    probe = np.array([[UNKNOWN_GRAY]], dtype=np.uint8)
    value = occupancy_from_image(probe, mode=occ_map.mode, negate=occ_map.negate,
                                 occupied_thresh=occ_map.occupied_thresh,
                                 free_thresh=occ_map.free_thresh, dialect=occ_map.dialect)
    if int(value[0, 0]) != 0:
        return None
    count = int(np.count_nonzero(occ_map.image == UNKNOWN_GRAY))
    where = occ_map.path if occ_map.path is not None else "map"
    return (f"{where}: free_thresh {occ_map.free_thresh:g} reads map_saver's unknown gray "
            f"{UNKNOWN_GRAY} as FREE ({count} such pixels here), as ROS does; if those cells "
            f"are unknown, set free_thresh: {SAVER_FREE_THRESH} in the YAML")


# --------------------------------------------------------------------------- load / save
def load_map(yaml_path: str | os.PathLike[str], *, dialect: str = "nav2",
             max_pixels: int | None = None) -> OccupancyMap:
    """Read a ROS map_server map (YAML + PGM/PNG/BMP/JPEG image).

    Parameters
    ----------
    yaml_path : path-like
        The map YAML; a leading ``~/`` is expanded. ``image`` is relative to it.
    dialect : {"nav2", "ros1"}
        Loader rules used by :meth:`OccupancyMap.to_occupancy_grid`.
    max_pixels : int, optional
        Refuse larger images before decoding (default 400 M, or
        ``$MAPCAL_MAX_PIXELS``). YAML files above 1 MiB are refused before parsing.

    Returns
    -------
    OccupancyMap

    Raises
    ------
    InputError
        Any missing, malformed or out-of-range field, or an image that is
        missing, unreadable, corrupt or zero-sized.
    SizeLimitError
        YAML or image above its limit.

    Notes
    -----
    Colour images: the nav2 dialect takes the Rec. 601 luma of each pixel as
    Nav2 jazzy+ does (:func:`mapcal.imageio.luminance`); the ros1 dialect the
    channel mean, as ROS 1 (and Nav2 humble) do. 16-bit images are converted
    to 8 bits by rounding v / 257.
    """
    if dialect not in DIALECTS:
        raise InputError(f"unknown map dialect {dialect!r}; use one of {', '.join(DIALECTS)}")
    p = Path(os.fspath(yaml_path))
    if str(p).startswith("~/"):
        p = p.expanduser()
    fields = parse_map_yaml(load_yaml_mapping(p, what="map YAML"), p, dialect)
    raw = to_8bit(read_image(fields["image_path"], what="map image", max_pixels=max_pixels))
    gray, alpha = gray_and_alpha(raw)
    occ_map = OccupancyMap(
        image=gray, resolution=fields["resolution"], origin=fields["origin"],
        negate=fields["negate"], occupied_thresh=fields["occupied_thresh"],
        free_thresh=fields["free_thresh"], mode=fields["mode"],
        alpha=alpha,
        path=p, image_path=fields["image_path"], dialect=dialect,
        pixels=None if raw.ndim == 2 else raw,
    )
    warning = unknown_gray_warning(occ_map)
    if warning is not None:
        occ_map = dataclasses.replace(occ_map, warnings=(warning,))
    return occ_map


def encode_pgm(gray: np.ndarray, resolution: float) -> bytes:
    """P5 PGM bytes with map_saver's header comment (``# CREATOR: map_saver.cpp R m/pix``)."""
    g = np.ascontiguousarray(gray, dtype=np.uint8)
    h, w = g.shape
    header = f"P5\n# CREATOR: map_saver.cpp {resolution:.3f} m/pix\n{w} {h}\n255\n"
    return header.encode("ascii") + g.tobytes()


def map_yaml_text(image_name: str, resolution: float, origin: tuple[float, float, float],
                  mode: str | None = "trinary") -> str:
    """The YAML map_saver writes beside its PGM (thresholds 0.65 / 0.196, negate 0).

    Numbers are plain decimals (:func:`mapcal.yamlio.plain_float`); the origin
    is rounded to 1e-9 m, which removes float noise such as
    ``-0.5500000000000007`` left by arithmetic on it.
    """
    from mapcal.yamlio import plain_float

    ox, oy, oyaw = (plain_float(round(float(v), 9) + 0.0) for v in origin)
    lines = [f"image: {image_name}"]
    if mode is not None:
        lines.append(f"mode: {mode}")
    lines += [
        f"resolution: {plain_float(resolution)}",
        f"origin: [{ox}, {oy}, {oyaw}]",
        "negate: 0",
        f"occupied_thresh: {SAVER_OCCUPIED_THRESH}",
        f"free_thresh: {SAVER_FREE_THRESH}",
    ]
    return "\n".join(lines) + "\n"


def save_map(occ_map: OccupancyMap, yaml_path: str | os.PathLike[str], *,
             mode_key: bool = True) -> Path:
    """Write a map as ROS map_saver does: trinary PGM (254 / 0 / 205) and its YAML.

    The PGM is named after the YAML (``map.yaml`` -> ``map.pgm``) and written
    beside it; the YAML's ``image`` is that bare file name (relative), with
    ``occupied_thresh: 0.65``, ``free_thresh: 0.196``, ``negate: 0`` and the
    map's origin. Both files are written atomically.

    Parameters
    ----------
    occ_map : OccupancyMap
        The map; its OccupancyGrid values (own dialect) decide the gray values.
    yaml_path : path-like
        Where the YAML goes; its folder must exist.
    mode_key : bool
        Write ``mode: trinary`` (Nav2's saver does, ROS 1's does not; both
        loaders read it).

    Returns
    -------
    Path
        The YAML path.

    Raises
    ------
    OutputError
        The target is the map's own input file, or cannot be written.
    """
    y = Path(yaml_path)
    if y.suffix.lower() not in (".yaml", ".yml"):
        raise OutputError(f"{y}: map file name must end in .yaml")
    pgm = y.with_suffix(".pgm")
    for target in (y, pgm):
        for src in (occ_map.path, occ_map.image_path):
            if src is not None and Path(src).exists() and target.exists() \
                    and os.path.samefile(src, target):
                raise OutputError(f"{target}: refusing to overwrite an input map file; "
                                  "choose another output path")
    if not y.parent.is_dir():
        raise OutputError(f"{y.parent}: folder does not exist")
    gray = grid_to_gray(occ_map.to_occupancy_grid())[::-1]
    atomic_write_bytes(pgm, encode_pgm(gray, occ_map.resolution))
    text = map_yaml_text(pgm.name, occ_map.resolution, occ_map.origin,
                         "trinary" if mode_key else None)
    atomic_write_bytes(y, text.encode("utf-8"))
    return y


def occupancy_counts(grid: np.ndarray) -> dict[str, int]:
    """Counts of free (0), occupied (100), unknown (-1) and other OccupancyGrid values."""
    g = np.asarray(grid)
    free = int(np.count_nonzero(g == 0))
    occ = int(np.count_nonzero(g == 100))
    unknown = int(np.count_nonzero(g == -1))
    return {"free": free, "occupied": occ, "unknown": unknown,
            "other": int(g.size) - free - occ - unknown}
