"""Costmap with costmap_2d semantics: static layer plus inflation layer.

Cost values are those of ``costmap_2d/cost_values.h``: free 0, inscribed 253,
lethal 254, no information 255. The inflation decay lives only in
:func:`compute_cost` (costmap_2d's ``computeCost``); every other use calls it.

Distances are exact Euclidean distances in cells from each cell centre to
the nearest lethal cell centre (``scipy.ndimage.distance_transform_edt``), as
the current Nav2 inflation layer computes them; ROS 1's wavefront is an
approximation of the same quantity.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mapcal.errors import ParamsError
from mapcal.gridmap import map_to_cell
from mapcal.memory import check_memory
from mapcal.nav.jit import compiled, native_kernels

#: costmap_2d cost values (cost_values.h).
FREE_SPACE = 0
INSCRIBED_INFLATED_OBSTACLE = 253
LETHAL_OBSTACLE = 254
NO_INFORMATION = 255

#: Peak bytes per cell of :func:`inflate` (squared distances, distance transform, costs, merge).
COSTMAP_BYTES_PER_CELL = 40


def describe_cost(cost: int) -> str:
    """A costmap_2d cost value in words, e.g. ``"253 (inscribed: nearer an obstacle than the
    robot's inscribed radius)"``, for messages."""
    c = int(cost)
    if c == NO_INFORMATION:
        words = "unknown space (no information)"
    elif c == LETHAL_OBSTACLE:
        words = "lethal: an obstacle"
    elif c == INSCRIBED_INFLATED_OBSTACLE:
        words = "inscribed: nearer an obstacle than the robot's inscribed radius"
    elif c == FREE_SPACE:
        words = "free"
    else:
        words = "inflated: near an obstacle"
    return f"{c} ({words})"


@dataclass(frozen=True)
class InflationParams:
    """Static and inflation layer parameters, ROS names and defaults.

    Attributes
    ----------
    robot_radius : float
        Metres; radius of the circular footprint (TurtleBot3 Burger 0.105),
        used when ``footprint`` is empty.
    footprint : tuple of (x, y) pairs
        The robot's polygon in its base frame, metres (costmap_2d ``footprint``);
        empty for a circular robot. It takes precedence over ``robot_radius``.
    footprint_padding : float
        Metres added to the footprint (costmap_2d default 0.01): each polygon
        vertex moves outward by the padding along each axis, as costmap_2d's
        ``padFootprint``; a circle's radius grows by the padding.
    inflation_radius : float
        Metres; cells farther than this from a lethal cell get no inflation cost (0.55).
    cost_scaling_factor : float
        1/m; decay rate of the exponential (10.0).
    track_unknown_space : bool
        Static layer: unknown (-1) cells become NO_INFORMATION (True) or free (False).
    lethal_cost_threshold : int
        Static layer: OccupancyGrid values at or above it are lethal (100).
    inflate_unknown : bool
        Inflation layer: whether unknown cells take inflation costs (False).
    inflation_enabled : bool
        The inflation layer's ``enabled``: False leaves the static costs alone
        (no inscribed or decaying costs; the robot plans as a point).
    inflate_around_unknown : bool
        Nav2 inflation layer: unknown cells are obstacle sources too (False).
    trinary_costmap : bool
        Static layer: True maps OccupancyGrid values below the lethal threshold
        to free; False scales them to ``value / lethal_cost_threshold * 254``.
    """

    robot_radius: float = 0.105
    footprint: tuple[tuple[float, float], ...] = ()
    footprint_padding: float = 0.01
    inflation_radius: float = 0.55
    cost_scaling_factor: float = 10.0
    track_unknown_space: bool = True
    lethal_cost_threshold: int = 100
    inflate_unknown: bool = False
    inflation_enabled: bool = True
    inflate_around_unknown: bool = False
    trinary_costmap: bool = True

    def __post_init__(self) -> None:
        for name in ("robot_radius", "footprint_padding", "inflation_radius",
                     "cost_scaling_factor"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or isinstance(value, bool) \
                    or not math.isfinite(value) or value < 0:
                raise ParamsError(f"costmap parameter {name!r} must be a finite number >= 0, "
                                  f"got {value!r}")
        if not 1 <= int(self.lethal_cost_threshold) <= 100:
            raise ParamsError("costmap parameter 'lethal_cost_threshold' must be in 1..100, "
                              f"got {self.lethal_cost_threshold!r}")
        if self.footprint:
            pts = np.asarray(self.footprint, dtype=float)
            if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 3 or not np.isfinite(pts).all():
                raise ParamsError("costmap parameter 'footprint' must hold at least 3 [x, y] "
                                  f"points in metres, got {self.footprint!r}")
            object.__setattr__(self, "footprint",
                               tuple((float(x), float(y)) for x, y in pts))

    @property
    def inscribed_radius(self) -> float:
        """Metres: the padded footprint's inscribed radius (:func:`footprint_radii`).

        A circular robot (no ``footprint``) gives ``robot_radius +
        footprint_padding``: the exact padded circle. costmap_2d approximates
        the circle by a 16-gon before padding, whose inscribed radius is a few
        millimetres smaller (0.1127 instead of 0.115 m for 0.105 + 0.01); the
        exact circle marks a few more cells INSCRIBED, which is on the safe side.
        """
        if self.footprint:
            return footprint_radii(self.footprint, self.footprint_padding)[0]
        return float(self.robot_radius + self.footprint_padding)

    @property
    def collision_radius(self) -> float:
        """Metres: the disc a simulated robot collides with - ``robot_radius``, or for a
        ``footprint`` its unpadded inscribed radius (a polygon's corners are not checked)."""
        if self.footprint:
            return footprint_radii(self.footprint, 0.0)[0]
        return float(self.robot_radius)

    @property
    def circumscribed_radius(self) -> float:
        """Metres: the padded footprint's circumscribed radius (:func:`footprint_radii`)."""
        if self.footprint:
            return footprint_radii(self.footprint, self.footprint_padding)[1]
        return float(self.robot_radius + self.footprint_padding)


def inflation_warning(params: InflationParams) -> str | None:
    """Nav2's warning when ``inflation_radius`` is smaller than the inscribed radius, else None.

    Nav2's inflation layer (``onFootprintChanged``) logs an error in exactly
    this case: "The configured inflation radius (...) is smaller than the
    computed inscribed radius (...) of your footprint, it is highly
    recommended to set inflation radius to be at least as big as the inscribed
    radius to avoid collisions". As there, cells are costed only out to the
    inflation radius (:func:`inflate`): those between the two radii stay free,
    so a plan may pass closer to an obstacle than the robot's inscribed radius.
    No warning when the inflation layer is disabled (the robot then plans as a
    point, which the parameter notes say).

    Parameters
    ----------
    params : InflationParams
        ``inflation_radius`` and the footprint's :attr:`~InflationParams.inscribed_radius`, metres.

    >>> print(inflation_warning(InflationParams(robot_radius=0.6)))  # doctest: +NORMALIZE_WHITESPACE
    the configured inflation radius (0.550 m) is smaller than the computed inscribed radius
    (0.610 m) of the footprint (as Nav2's inflation layer reports): cells 0.550-0.610 m from
    an obstacle get no cost, so routes may pass nearer an obstacle than the inscribed radius
    and the robot collides; set inflation_radius to at least the inscribed radius
    >>> inflation_warning(InflationParams()) is None
    True
    """
    inflation, inscribed = float(params.inflation_radius), params.inscribed_radius
    if not params.inflation_enabled or inflation >= inscribed:
        return None
    return (f"the configured inflation radius ({inflation:.3f} m) is smaller than the computed "
            f"inscribed radius ({inscribed:.3f} m) of the footprint (as Nav2's inflation layer "
            f"reports): cells {inflation:.3f}-{inscribed:.3f} m from an obstacle get no cost, so "
            "routes may pass nearer an obstacle than the inscribed radius and the robot collides; "
            "set inflation_radius to at least the inscribed radius")


def pad_footprint(points: np.ndarray, padding: float) -> np.ndarray:
    """costmap_2d's ``padFootprint``: each vertex moves ``padding`` outward along each axis.

    Parameters
    ----------
    points : array_like of shape (N, 2)
        Polygon vertices in the robot's base frame, metres.
    padding : float
        Metres; ``x += sign(x) * padding``, ``y += sign(y) * padding`` (sign 0 for 0).

    Returns
    -------
    ndarray of shape (N, 2)
    """
    pts = np.asarray(points, dtype=float)
    return pts + np.sign(pts) * float(padding)


def footprint_radii(points: object, padding: float = 0.0) -> tuple[float, float]:
    """Inscribed and circumscribed radii of a padded footprint, as costmap_2d computes them.

    costmap_2d (``footprint.cpp`` ``calculateMinAndMaxDistances``, applied to
    the padded polygon in ``Costmap2DROS::setRobotFootprint``): the inscribed
    radius is the smallest distance from the robot's origin to any edge
    segment, the circumscribed radius the largest vertex distance.

    Parameters
    ----------
    points : array_like of shape (N, 2)
        Polygon vertices (base frame, metres), N >= 3, in order.
    padding : float
        ``footprint_padding``, metres (:func:`pad_footprint`).

    Returns
    -------
    (inscribed, circumscribed) : tuple of float
        Metres.

    Examples
    --------
    TurtleBot3 Burger's ROS 1 footprint with the 0.01 m default padding:

    >>> burger = [[-0.105, -0.105], [-0.105, 0.105], [0.041, 0.105], [0.041, -0.105]]
    >>> [round(r, 4) for r in footprint_radii(burger, 0.01)]
    [0.051, 0.1626]
    """
    a = pad_footprint(np.asarray(points, dtype=float), padding)
    b = np.roll(a, -1, axis=0)
    d = b - a
    length_sq = np.einsum("ij,ij->i", d, d)
    t = np.clip(-np.einsum("ij,ij->i", a, d) / np.where(length_sq > 0, length_sq, 1.0), 0.0, 1.0)
    nearest = a + t[:, None] * d
    inscribed = float(np.min(np.hypot(nearest[:, 0], nearest[:, 1])))
    circumscribed = float(np.max(np.hypot(a[:, 0], a[:, 1])))
    return inscribed, circumscribed


@dataclass(frozen=True)
class Costmap:
    """A costmap in OccupancyGrid order (row 0 = bottom).

    Attributes
    ----------
    costs : ndarray of shape (H, W), uint8
        costmap_2d values 0..255.
    distance : ndarray of shape (H, W), float32
        Distance in cells from each cell centre to the nearest lethal cell
        centre (inf when the map has no lethal cell).
    resolution : float
        Metres per cell.
    origin : tuple of 3 floats
        Map-frame pose (x0, y0, yaw) of the lower-left corner of cell (0, 0).
    params : InflationParams
        The parameters the costmap was built with.
    """

    costs: np.ndarray
    distance: np.ndarray
    resolution: float
    origin: tuple[float, float, float]
    params: InflationParams

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols)."""
        return (int(self.costs.shape[0]), int(self.costs.shape[1]))

    def cell_of(self, xy: np.ndarray) -> np.ndarray:
        """Cells (row from the bottom, col) holding map-frame positions (m), int64, shape (..., 2).

        :func:`mapcal.gridmap.map_to_cell` on this costmap's grid; indices may be outside it.
        """
        return map_to_cell(xy, self.resolution, self.origin)


def compute_cost(distance_cells: np.ndarray, resolution: float,
                 params: InflationParams) -> np.ndarray:
    """costmap_2d's ``computeCost``: the inflation cost at a distance from a lethal cell.

    Parameters
    ----------
    distance_cells : array_like
        Distance from the lethal cell, in cells.
    resolution : float
        Metres per cell.
    params : InflationParams
        ``inscribed_radius`` and ``cost_scaling_factor``.

    Returns
    -------
    ndarray of uint8
        254 at distance 0, 253 where ``d * resolution <= inscribed_radius``,
        ``(uchar)(252 * exp(-k * (d * resolution - inscribed_radius)))`` beyond.
        The inflation radius cut-off is applied by :func:`inflate`.
    """
    d = np.asarray(distance_cells, dtype=float)
    metres = d * resolution
    r = params.inscribed_radius
    factor = np.exp(-params.cost_scaling_factor * (metres - r))
    decay = np.floor(252.0 * factor)
    cost = np.where(metres <= r, INSCRIBED_INFLATED_OBSTACLE, decay)
    cost = np.where(d == 0, LETHAL_OBSTACLE, cost)
    return cost.astype(np.uint8)


def static_layer(grid: np.ndarray, params: InflationParams) -> np.ndarray:
    """Static layer costs from OccupancyGrid values (costmap_2d ``interpretValue``, trinary).

    Parameters
    ----------
    grid : ndarray of shape (H, W), int8
        0..100 or -1 unknown, row 0 = bottom.
    params : InflationParams
        ``track_unknown_space`` and ``lethal_cost_threshold``.

    Returns
    -------
    ndarray of shape (H, W), uint8
        254 lethal, 255 unknown (or 0 without ``track_unknown_space``), 0 free;
        with ``trinary_costmap: false`` values between scale to
        ``(uchar)(value / lethal_cost_threshold * 254)`` as costmap_2d's
        ``interpretValue``.
    """
    g = np.asarray(grid).astype(np.int16)
    unknown = g < 0
    out = np.zeros(g.shape, dtype=np.uint8)
    if not params.trinary_costmap:
        known = ~unknown
        out[known] = (g[known] / params.lethal_cost_threshold * LETHAL_OBSTACLE).astype(np.uint8)
    out[g >= params.lethal_cost_threshold] = LETHAL_OBSTACLE
    if params.track_unknown_space:
        out[unknown] = NO_INFORMATION
    return out


def lethal_distance_sq(lethal: np.ndarray) -> np.ndarray:
    """Squared Euclidean distance in cells from every cell centre to the nearest lethal cell.

    Parameters
    ----------
    lethal : ndarray of shape (H, W), bool
        Lethal cells.

    Returns
    -------
    ndarray of shape (H, W), int64
        ``dr**2 + dc**2`` to the nearest lethal cell centre (exact up to
        ~3000 cells; the float32 distance of ``cv2.distanceTransform`` is
        squared and rounded); ``np.iinfo(np.int64).max`` everywhere when there
        is no lethal cell.
    """
    if not lethal.any():
        return np.full(lethal.shape, np.iinfo(np.int64).max, dtype=np.int64)
    import cv2  # here, not at the top: `mapcal --help` must not load OpenCV

    free = np.ascontiguousarray((~lethal).astype(np.uint8))
    d = cv2.distanceTransform(free, cv2.DIST_L2, cv2.DIST_MASK_PRECISE).astype(np.float64)
    np.multiply(d, d, out=d)
    return np.rint(d, out=d).astype(np.int64)


@compiled
def _merge_inflation(static: np.ndarray, dt: np.ndarray, lut: np.ndarray, inflate_unknown: bool,
                     merged: np.ndarray, distance: np.ndarray) -> None:  # pragma: no cover - compiled
    """One pass per cell: squared distance -> cost (lut), merged with the static layer's rules."""
    last = lut.shape[0] - 1
    for i in range(static.shape[0]):
        d = np.float64(dt[i])
        d2 = np.int64(np.rint(d * d))  # exact integer squared distance (see lethal_distance_sq)
        cost = lut[min(d2, last)]
        s = static[i]
        if s == NO_INFORMATION:
            keep = cost == 0 if inflate_unknown else cost < INSCRIBED_INFLATED_OBSTACLE
            merged[i] = NO_INFORMATION if keep else cost
        else:
            merged[i] = max(s, cost)
        distance[i] = np.float32(math.sqrt(np.float32(d2)))


def _lethal_distance(lethal: np.ndarray) -> np.ndarray:
    """Distance in cells from every cell centre to the nearest lethal cell (inf without one)."""
    if not lethal.any():
        return np.full(lethal.shape, np.inf, dtype=np.float32)
    return np.sqrt(lethal_distance_sq(lethal).astype(np.float32))


def inflate(static: np.ndarray, resolution: float, params: InflationParams) -> Costmap:
    """Add the inflation layer to static costs.

    Parameters
    ----------
    static : ndarray of shape (H, W), uint8
        Static layer costs (254 lethal, 255 unknown, 0 free), row 0 = bottom.
    resolution : float
        Metres per cell.
    params : InflationParams
        Inflation parameters.

    Returns
    -------
    Costmap
        With origin (0, 0, 0); :func:`build_costmap` sets the map's origin.

    Notes
    -----
    Cells within ``ceil(inflation_radius / resolution)`` cells of a lethal
    cell take ``max(old, compute_cost(d))``; an unknown cell keeps 255 unless
    the cost is inscribed or lethal, or ``inflate_unknown`` is set and the cost
    is positive (costmap_2d's inflation update rule). ``inflate_around_unknown``
    makes unknown cells sources as well (Nav2; an unknown cell then becomes
    lethal, as there); ``inflation_enabled=False`` returns the static costs.
    Costs come from a lookup table over the integer squared distance
    (:func:`lethal_distance_sq`'s rounding), filled by :func:`compute_cost`;
    after OpenCV's distance transform, one compiled pass computes costs, merge
    and distances (the C extension's when built, else numba's; identical).
    """
    check_memory(static.size * COSTMAP_BYTES_PER_CELL,
                 f"building the costmap of {static.shape[1]} x {static.shape[0]} cells")
    static = np.ascontiguousarray(static, dtype=np.uint8)
    lethal = np.equal(static, LETHAL_OBSTACLE)
    if not params.inflation_enabled:
        return Costmap(costs=static.copy(), distance=_lethal_distance(lethal),
                       resolution=float(resolution), origin=(0.0, 0.0, 0.0), params=params)
    cell_radius = math.ceil(params.inflation_radius / resolution)
    r2 = cell_radius * cell_radius
    sources = lethal | np.equal(static, NO_INFORMATION) if params.inflate_around_unknown else lethal
    merged = np.empty_like(static)
    if not sources.any():  # no source cell: no inflation at all
        merged[...] = static
        distance = np.full(static.shape, np.inf, dtype=np.float32)
    else:
        import cv2  # here, not at the top: `mapcal --help` must not load OpenCV

        not_source = np.ascontiguousarray(~sources)
        dt = cv2.distanceTransform(not_source.view(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
        # the table only needs the distances this map has: its size is bounded by the map's,
        # not by inflation_radius / resolution (a 1e-5 m/px map would need a 22 GiB table)
        top = min(r2, int(np.rint(float(dt.max()) ** 2)))
        check_memory((top + 2) * 40, f"the inflation table of {top + 2} entries")
        lut = np.zeros(top + 2, dtype=np.uint8)
        lut[: top + 1] = compute_cost(np.sqrt(np.arange(top + 1)), resolution, params)
        distance = np.empty(static.shape, dtype=np.float32)
        kernels = native_kernels()  # the C extension when built, else numba
        merge = _merge_inflation if kernels is None else kernels.merge_inflation
        merge(static.reshape(-1), np.ascontiguousarray(dt, dtype=np.float32).reshape(-1), lut,
              bool(params.inflate_unknown), merged.reshape(-1), distance.reshape(-1))
        if sources is not lethal:  # Costmap.distance is to lethal cells only
            distance = _lethal_distance(lethal)
    return Costmap(costs=merged, distance=distance,
                   resolution=float(resolution), origin=(0.0, 0.0, 0.0), params=params)


def build_costmap(grid: np.ndarray, resolution: float, origin: tuple[float, float, float],
                  params: InflationParams | None = None) -> Costmap:
    """Static + inflation costmap of an OccupancyGrid.

    Parameters
    ----------
    grid : ndarray of shape (H, W), int8
        OccupancyGrid values, row 0 = bottom (``OccupancyMap.to_occupancy_grid()``).
    resolution : float
        Metres per cell.
    origin : (x0, y0, yaw)
        Map-frame pose of the lower-left corner.
    params : InflationParams, optional
        Defaults: TurtleBot3 Burger radius, ROS inflation defaults.

    Returns
    -------
    Costmap
    """
    p = params or InflationParams()
    cm = inflate(static_layer(grid, p), resolution, p)
    x0, y0, yaw = (float(o) for o in origin)
    return Costmap(costs=cm.costs, distance=cm.distance, resolution=cm.resolution,
                   origin=(x0, y0, yaw), params=p)
