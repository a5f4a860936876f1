"""Calibration pipeline: floor plan + SLAM sensor map + VLP/SLAM streams -> one :class:`Calibration`.

Steps (docs/formats.md, docs/method.md):

1. associate VLP observations with interpolated SLAM poses; group them into
   one key point per landmark (landmark ids the floor plan lacks are ignored
   and counted);
2. key points on both maps: on the floor plan the landmark's mark plus the
   robot's offset from the light at the plan's local scale; on the sensor
   map the SLAM position through the map's origin and resolution;
3. choose the model (``auto``: axis-scale when at least 3 well-spread
   landmarks show a significant difference between the plan's axis scales);
4. estimate layout pixels -> sensor pixels with ``thesis``, ``lsq`` or
   ``ransac``; leave-one-out residuals;
5. frames: the map frame is the landmarks' world frame when they carry world
   coordinates (``slam_to_map`` = the rigid fit of SLAM to VLP positions),
   else the SLAM frame turned so the plan's u axis is +x;
6. maps (optional): the floor plan and the sensor map warped onto one grid in
   the map frame at the output resolution (image axes = map axes, yaw 0). The
   grid is enlarged to hold the whole plan and every known sensor cell (the
   thesis' crop lost cells turned to negative coordinates).

The library never prints: ``progress`` (a callable taking a step name) is
called before each step so a caller can report slow ones.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from mapcal import gridmap
from mapcal.errors import CalibrationError, DegenerateGeometryError, InputError, SizeLimitError
from mapcal.gridmap import OccupancyMap
from mapcal.ids import id_key
from mapcal.keypoints import (
    Association,
    KeyPoint,
    SlamTrajectory,
    VlpObservations,
    associate,
    group_keypoints,
    layout_keypoints,
)
from mapcal.layout import Landmark, Layout
from mapcal.model_choice import (
    aspect_undetermined,
    axis_scale_ratio,
    choose_model,
    map_aspect_fit,
)
from mapcal.robust import Rejection, consensus_fit, consensus_fit_checked, leave_one_out, ransac
from mapcal.transform import (
    MODELS,
    AffineTransform,
    AxisScaleTransform,
    SimilarityTransform,
    ThesisTransform,
    apply,
    compose,
    rotation,
    se2_from_matrix,
    se2_matrix,
)
from mapcal.uncertainty import (
    ASPECT_PRIOR,
    ASPECT_SIGMA,
    FitNoise,
    LabelUncertainty,
    fit_noise_from_streams,
    label_covariances,
)

if TYPE_CHECKING:   # cv2 and SciPy load only when a calibration runs (``mapcal --help`` stays light)
    from mapcal.fusion import FusionSummary
    from mapcal.refine import Refinement

METHODS = ("thesis", "lsq", "ransac")
MODEL_CHOICES = ("auto", "similarity", "axis-scale")
WARPS = ("thesis", "fast")
WALL_RULES = ("keep", "average")
REFINE_CHOICES = ("walls", "none")

#: Largest calibrated grid, in cells (guards against a tiny --resolution).
MAX_OUTPUT_CELLS = 100_000_000


@dataclass(frozen=True)
class CalibrationOptions:
    """Settings of :func:`calibrate` (the ``mapcal calibrate`` options).

    Attributes
    ----------
    method : {"thesis", "lsq", "ransac"}
    model : {"auto", "similarity", "axis-scale"}
    warp : {"thesis", "fast"}
        Map warping (``fast`` = cv2.warpAffine).
    max_dt : float
        Association window on each side, seconds.
    time_offset : float
        VLP clock minus SLAM clock, seconds (subtracted from VLP times).
    resolution : float or None
        Output m/px; None = the sensor map's.
    ransac_threshold_m : float
        RANSAC inlier distance, metres.
    make_maps : bool
        Warp the maps (False: transforms and key points only, e.g. for benchmarks).
    map_aspect : bool
        With ``--model auto`` (lsq / ransac) and landmarks that cannot fix two axis
        scales (2 of them, or collinear / poorly spread), search the plan's
        aspect ratio that best lays its walls onto the sensor map's
        (:func:`map_aspect_fit`).
    time_offset_auto : bool
        ``--time-offset auto``: estimate the offset from the streams
        (:func:`mapcal.time_offset.estimate_time_offset`); ``time_offset`` is then ignored.
    max_offset : float
        Half-width of that search (and of the timing diagnosis), seconds.
    reject : bool
        ``lsq`` with >= 4 landmarks: leave out a landmark whose leave-one-out
        residual shows it wrong (``--no-reject``: keep all).
    wall_rule : {"keep", "average"}
        ``keep``: a calibrated cell holding any occupied plan pixel is occupied
        (thin walls survive shrinking); ``average``: the thesis' plain rule.
    refine : {"walls", "none"}
        ``walls``: refine the landmark fit on the maps' walls (:mod:`mapcal.refine`).
    """

    method: str = "lsq"
    model: str = "auto"
    warp: str = "thesis"
    max_dt: float = 0.1
    time_offset: float = 0.0
    resolution: float | None = None
    ransac_threshold_m: float = 0.25
    make_maps: bool = True
    map_aspect: bool = True
    time_offset_auto: bool = False
    max_offset: float = 5.0
    reject: bool = True
    wall_rule: str = "keep"
    refine: str = "walls"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.max_offset) and self.max_offset > 0):
            raise InputError(f"--max-offset must be a number of seconds > 0, got {self.max_offset}")
        for name, value, allowed in (("--method", self.method, METHODS),
                                     ("--model", self.model, MODEL_CHOICES),
                                     ("--warp", self.warp, WARPS),
                                     ("--wall-rule", self.wall_rule, WALL_RULES),
                                     ("--refine", self.refine, REFINE_CHOICES)):
            if value not in allowed:
                raise InputError(f"{name} {value!r} is not one of {', '.join(allowed)}")
        if self.resolution is not None and not (math.isfinite(self.resolution) and self.resolution > 0):
            raise InputError(f"--resolution must be a number of metres per pixel > 0, got {self.resolution}")
        if not (math.isfinite(self.ransac_threshold_m) and self.ransac_threshold_m > 0):
            raise InputError(f"RANSAC threshold must be > 0 m, got {self.ransac_threshold_m}")


@dataclass(frozen=True)
class CalibratedKeyPoint:
    """A key point on both maps with its fit residuals.

    Attributes
    ----------
    landmark : str
    layout_px : tuple of 2 floats
        Floor-plan pixels (u, v).
    slam_xy : tuple of 2 floats
        SLAM frame, metres.
    sensor_px : tuple of 2 floats
        Sensor-map pixels (u, v).
    map_xy : tuple of 2 floats
        ``layout_to_map(layout_px)``, map frame, metres.
    n : int
        Paired observations.
    spread_m : float
        Median distance of the SLAM positions from their centre, metres.
    residual_m : float
        Distance between the mapped layout key point and the sensor key point, metres.
    loo_residual_m : float or None
        The same with this landmark left out of the fit; None when the rest
        cannot determine the model.
    inlier : bool
        Used by the final fit (False only for RANSAC outliers).
    """

    landmark: str
    layout_px: tuple[float, float]
    slam_xy: tuple[float, float]
    sensor_px: tuple[float, float]
    map_xy: tuple[float, float]
    n: int
    spread_m: float
    residual_m: float
    loo_residual_m: float | None
    inlier: bool = True


@dataclass(frozen=True, eq=False)
class Calibration:
    """Result of :func:`calibrate`.

    Attributes
    ----------
    method, model : str
        What was used (``model`` is never ``auto``).
    model_reason : str
        Why this model (one sentence, for the report).
    resolution : float
        m/px of the calibrated map.
    layout_to_map : ndarray of shape (3, 3)
        Layout pixel (u, v, 1) -> map (x, y, 1), metres.
    layout_to_sensor_px : ndarray of shape (3, 3)
        Layout pixel -> sensor-map pixel (the fitted transform).
    slam_to_map : tuple of 3 floats
        SE(2) (x, y, yaw) taking SLAM-frame poses to the map frame.
    world_to_map : tuple of 3 floats or None
        SE(2) world -> map; identity when landmarks carry world coordinates, else None.
    sensor_rotation_deg : float
        Rotation applied to the sensor map to match the plan's orientation
        (thesis α_l − α_s), degrees, clockwise as seen on screen.
    layout_scale : tuple of 2 floats
        Layout px -> calibrated px along the plan's u and v.
    keypoints : tuple of CalibratedKeyPoint
    rms_residual_m : float
    n_observations, unpaired_observations, ignored_observations : int
        VLP rows read, rows without a SLAM pose, rows naming a landmark the plan lacks.
    warnings : tuple of str
    notes : tuple of str
        Facts worth reporting that are not problems (sorting, duplicates, choices).
    calibrated_map : OccupancyMap or None
        The floor plan in the map frame (0 / 254 / 205), when maps were made.
    aligned_sensor : ndarray of shape (H, W), uint8, or None
        The sensor map on the same grid.
    time_offset_s : float
        VLP clock minus SLAM clock used, seconds.
    time_offset_estimated : bool
        True when it came from ``--time-offset auto``.
    time_offset_sigma_s : float or None
        Its 1-sigma uncertainty when estimated, seconds.
    fused_map : OccupancyMap or None
        The navigation map of eq. 5-21 on the same grid: plan walls and sensor
        obstacles (:mod:`mapcal.fusion`).
    fusion : FusionSummary or None
        What each source contributed to ``fused_map``.
    wall_cells : (int, int) or None
        Cells holding plan wall pixels that are walls in ``calibrated_map``, and all such cells.
    fit_noise : FitNoise or None
        The key-point fit and its measured noise, for :meth:`label_uncertainty`.
    refinement : Refinement or None
        What the wall refinement did (None with ``--refine none`` or the thesis method).
    """

    method: str
    model: str
    model_reason: str
    resolution: float
    layout_to_map: np.ndarray
    layout_to_sensor_px: np.ndarray
    slam_to_map: tuple[float, float, float]
    world_to_map: tuple[float, float, float] | None
    sensor_rotation_deg: float
    layout_scale: tuple[float, float]
    keypoints: tuple[CalibratedKeyPoint, ...]
    rms_residual_m: float
    n_observations: int
    unpaired_observations: int
    ignored_observations: int
    warnings: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    calibrated_map: OccupancyMap | None = field(default=None, repr=False)
    aligned_sensor: np.ndarray | None = field(default=None, repr=False)
    time_offset_s: float = 0.0
    time_offset_estimated: bool = False
    time_offset_sigma_s: float | None = None
    fused_map: OccupancyMap | None = field(default=None, repr=False)
    fusion: FusionSummary | None = None
    wall_cells: tuple[int, int] | None = None
    fit_noise: FitNoise | None = field(default=None, repr=False)
    refinement: Refinement | None = None

    def label_uncertainty(self, layout_uv: np.ndarray) -> LabelUncertainty | None:
        """Covariance (map frame, m²) and ``r95_m`` of layout pixels placed by this
        calibration (docs/method.md 6.6); None when it cannot be estimated."""
        if self.fit_noise is None or len(layout_uv) == 0:
            return None
        try:
            return label_covariances(self.fit_noise, np.asarray(layout_uv, dtype=float))
        except DegenerateGeometryError:
            return None

    def slam_to_map_matrix(self) -> np.ndarray:
        """3×3 matrix of :attr:`slam_to_map`."""
        return se2_matrix(*self.slam_to_map)


# --------------------------------------------------------------------------- helpers


def affine_of(func: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """3×3 matrix of an affine point function, found by probing (0,0), (1,0), (0,1).

    Keeps pixel <-> map formulas in one home (:mod:`mapcal.gridmap`) while
    letting them be composed as matrices.
    """
    p = np.asarray(func(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])), dtype=float)
    out = np.eye(3)
    out[:2, 0], out[:2, 1], out[:2, 2] = p[1] - p[0], p[2] - p[0], p[0]
    return out


def _sensor_pixel_to_slam(sensor: OccupancyMap) -> np.ndarray:
    return affine_of(sensor.pixel_to_map)


def _auto_model(opt: CalibrationOptions, layout_px: np.ndarray, sensor_px: np.ndarray,
                names: list[str], resolution: float) -> tuple[str, str]:
    """``--model auto``; with RANSAC judged on the axis-scale consensus so outliers do not decide."""
    use = np.ones(len(names), dtype=bool)
    if opt.method == "lsq" and opt.reject and len(names) >= 4:
        _, use, _ = consensus_fit(AxisScaleTransform, layout_px, sensor_px,
                                  opt.ransac_threshold_m / resolution, names=names)
    if opt.method == "ransac" and len(names) >= 4:
        try:
            _, use = ransac((layout_px, sensor_px), AxisScaleTransform, 3,
                            opt.ransac_threshold_m / resolution, max_trials=2000, rng=0, names=names)
        except CalibrationError:
            use = np.ones(len(names), dtype=bool)
        if opt.reject and int(use.sum()) >= 4:
            idx = np.flatnonzero(use)
            _, keep, _ = consensus_fit(AxisScaleTransform, layout_px[idx], sensor_px[idx],
                                       opt.ransac_threshold_m / resolution,
                                       names=[names[k] for k in idx])
            use = use.copy()
            use[idx[~keep]] = False
    return choose_model(layout_px[use], sensor_px[use], [n for n, u in zip(names, use, strict=True) if u],
                        0.02 / resolution)


def _estimate(method: str, model: str, src: np.ndarray, dst: np.ndarray, names: list[str],
              threshold_px: float, warnings: list[str], reject_m: float | None = None,
              resolution: float = 1.0) -> tuple[AffineTransform, np.ndarray, dict[str, bool]]:
    """Fit layout px -> sensor px; returns the model, the inlier mask and LOO kwargs.

    ``reject_m`` (lsq, and ransac on its consensus set): leave out landmarks the
    leave-one-out residuals show wrong by more than this many metres
    (:func:`mapcal.robust.consensus_fit`); None keeps every landmark (``--no-reject``).
    """
    inliers = np.ones(len(src), dtype=bool)
    if method == "thesis":
        isotropic = model == "similarity"
        return (ThesisTransform.from_estimate(src, dst, names=names, isotropic=isotropic), inliers,
                {"isotropic": isotropic})
    cls = MODELS[model]
    if method == "ransac":
        if _ransac_applies(len(src), model):
            fit, inliers = ransac((src, dst), cls, cls.min_samples, threshold_px,
                                  max_trials=2000, rng=0, names=names)
            out = [names[k] for k in np.flatnonzero(~inliers)]
            if out:
                warnings.append(f"RANSAC rejected landmark(s) {', '.join(out)} as outliers")
            if reject_m is not None and int(inliers.sum()) >= 4:
                # the consensus the threshold admitted can still hold a mark wrong by less than
                # the threshold plus what the all-in fit absorbs: check it as lsq does
                idx = np.flatnonzero(inliers)
                fit, keep, _ = consensus_fit_checked(cls, src[idx], dst[idx],
                                                     [names[k] for k in idx], reject_m, resolution,
                                                     warnings)
                inliers = inliers.copy()
                inliers[idx[~keep]] = False
            return fit, inliers, {}
        warnings.append(f"--method ransac needs at least 4 landmarks, got {len(src)}: "
                        "used least squares (method: lsq)")
    if method == "lsq" and reject_m is not None:
        fit, inliers, _ = consensus_fit_checked(cls, src, dst, names, reject_m, resolution,
                                                warnings)
        return fit, inliers, {}
    return cls.from_estimate(src, dst, names=names), inliers, {}


def _loo_among_inliers(cls: Any, src: np.ndarray, dst: np.ndarray, inliers: np.ndarray,
                       fit: AffineTransform, kwargs: dict[str, bool]) -> tuple[float | None, ...]:
    """Leave-one-out residuals among the inliers; an outlier's is its residual under ``fit``
    (the fit of the others)."""
    out: list[float | None] = [float(r) for r in fit.residuals(src, dst)]
    idx = np.flatnonzero(inliers)
    for k, r in zip(idx, leave_one_out(cls, src[idx], dst[idx], None, **kwargs), strict=True):
        out[k] = r
    return tuple(out)


def _ransac_applies(n_landmarks: int, model: str) -> bool:
    """RANSAC runs with at least 4 landmarks and more than the model's minimal sample."""
    return n_landmarks >= 4 and n_landmarks > MODELS[model].min_samples


def _image_corners(width: int, height: int) -> np.ndarray:
    """Outer corners of a width × height image, pixel coordinates."""
    return np.array([[-0.5, -0.5], [width - 0.5, -0.5], [-0.5, height - 0.5],
                     [width - 0.5, height - 0.5]])


def _known_outline(sensor: OccupancyMap) -> np.ndarray | None:
    """Pixel corners of the first and last known cell of every row of the sensor map, or None.

    Any affine image of the known cells has its extreme points among these
    (a linear function is extreme at a row's ends), so their bounding box in
    the map frame is exact, not the box of a rotated box.
    """
    from mapcal.warp import classify

    known = classify(sensor.image, sensor.occupied_thresh, sensor.free_thresh, sensor.negate) != -1
    rows = np.flatnonzero(known.any(axis=1))
    if rows.size == 0:
        return None
    first = np.argmax(known[rows], axis=1)
    last = known.shape[1] - 1 - np.argmax(known[rows, ::-1], axis=1)
    ends = np.concatenate([np.column_stack([first, rows]), np.column_stack([last, rows])]).astype(float)
    offsets = np.array([[-0.5, -0.5], [0.5, -0.5], [-0.5, 0.5], [0.5, 0.5]])
    return (ends[:, None, :] + offsets[None, :, :]).reshape(-1, 2)


def _output_grid(corners_xy: np.ndarray,
                 resolution: float) -> tuple[tuple[float, float, float], int, int]:
    """Origin and size of the calibrated grid covering ``corners_xy`` (map frame, metres)."""
    xy = np.asarray(corners_xy, dtype=float)
    x0 = math.floor(xy[:, 0].min() / resolution) * resolution
    y0 = math.floor(xy[:, 1].min() / resolution) * resolution
    width = int(math.ceil((xy[:, 0].max() - x0) / resolution - 1e-9))
    height = int(math.ceil((xy[:, 1].max() - y0) / resolution - 1e-9))
    if width * height > MAX_OUTPUT_CELLS:
        raise SizeLimitError(
            f"--resolution {resolution:g} m/px gives a {width} x {height} calibrated map, above "
            f"the {MAX_OUTPUT_CELLS}-cell limit; choose a coarser --resolution")
    return (x0, y0, 0.0), max(width, 1), max(height, 1)


@dataclass(frozen=True)
class CalibratedMaps:
    """The maps on the calibrated grid (:func:`_make_maps`).

    Attributes
    ----------
    plan : OccupancyMap
        The floor plan (``calibrated_map``).
    aligned_sensor : ndarray of shape (H, W), uint8
        The sensor map, map_saver grays.
    fused : ndarray of shape (H, W), uint8
        Plan walls and sensor obstacles (:func:`mapcal.fusion.fuse_maps`).
    fusion : FusionSummary
    wall_cells : (int, int)
        Cells holding plan wall pixels that are walls in ``plan``, and all such cells.
    """

    plan: OccupancyMap
    aligned_sensor: np.ndarray
    fused: np.ndarray
    fusion: FusionSummary
    wall_cells: tuple[int, int]


def _make_maps(layout: Layout, sensor: OccupancyMap, layout_to_map: np.ndarray,
               slam_to_map: np.ndarray, resolution: float, warp: str,
               wall_rule: str = "keep") -> CalibratedMaps:
    import cv2

    from mapcal.fusion import fuse_maps
    from mapcal.warp import code_lut, wall_cells, wall_cells_kept, warp_map

    sensor_to_map = compose(slam_to_map, _sensor_pixel_to_slam(sensor))
    corners = [apply(layout_to_map, _image_corners(layout.width, layout.height))]
    known = _known_outline(sensor)   # the grid holds the whole plan and every known sensor cell
    if known is not None:
        corners.append(apply(sensor_to_map, known))
    origin, width, height = _output_grid(np.concatenate(corners), resolution)
    map_to_out = affine_of(lambda xy: gridmap.map_to_pixel(xy, resolution, origin, height))
    m_layout = compose(map_to_out, layout_to_map)
    m_sensor = compose(map_to_out, sensor_to_map)
    if warp == "thesis":
        _check_thesis_reach(((f"the plan ({layout.path.name})", m_layout),
                             (f"the sensor map ({sensor.resolution:g} m/px)", m_sensor)),
                            resolution)
    plan = warp_map(layout.image, m_layout, (height, width), method=warp,
                    occupied_thresh=layout.occupied_thresh, free_thresh=layout.free_thresh,
                    walls=wall_rule)
    aligned = warp_map(sensor.image, m_sensor, (height, width), method=warp,
                       occupied_thresh=sensor.occupied_thresh, free_thresh=sensor.free_thresh,
                       negate=sensor.negate, walls=wall_rule)
    code = cv2.LUT(layout.image, code_lut(layout.occupied_thresh, layout.free_thresh, False))
    kept = wall_cells_kept(wall_cells(code, m_layout, (height, width)), plan)
    fused, summary = fuse_maps(plan, aligned, resolution)
    return CalibratedMaps(OccupancyMap(image=plan, resolution=resolution, origin=origin), aligned,
                          fused, summary, kept)


def _check_thesis_reach(maps: tuple[tuple[str, np.ndarray], ...], resolution: float) -> None:
    """InputError, in the command line's words, when the thesis warp cannot shrink a map onto
    the output grid (below about 1/16: a --resolution far coarser than the maps')."""
    from mapcal.warp.thesis import thesis_shrinks_within_reach

    for name, mat in maps:
        if not thesis_shrinks_within_reach(mat):
            shrink = 1.0 / math.sqrt(abs(float(np.linalg.det(mat[:2, :2]))))
            raise InputError(
                f"--resolution {resolution:g} m per cell shrinks {name} {shrink:.0f}-fold; the "
                "thesis warp shrinks to about 1/16: choose a finer --resolution (the default is "
                "the sensor map's) or --warp fast")


def _wall_warning(layout: Layout, kept: tuple[int, int], plan_m_per_px: float,
                  wall_rule: str) -> str | None:
    """A warning when the calibrated map lost plan walls, with what would keep them."""
    import cv2

    from mapcal.warp import classify

    if kept[1] == 0 or kept[0] >= 0.9 * kept[1]:
        return None
    occ = (classify(layout.image, layout.occupied_thresh, layout.free_thresh) == 1).astype(np.uint8)
    depth = cv2.distanceTransform(occ, cv2.DIST_L2, 3)[occ > 0]
    thick_m = 2.0 * float(np.median(depth)) * plan_m_per_px if depth.size else 0.0
    fix = "--wall-rule keep (the default) keeps every one, or " if wall_rule != "keep" else ""
    return (f"the calibrated map keeps only {100 * kept[0] / kept[1]:.0f} % of the {kept[1]} cells "
            f"that hold plan wall pixels (--wall-rule {wall_rule}; the plan's walls are about "
            f"{thick_m:.3f} m thick): {fix}a --resolution near {max(thick_m, 0.005):.3f} m/px "
            "keeps them whole")


# --------------------------------------------------------------------------- pipeline
#
# calibrate() is the sequence of the steps the module docstring names; each step is one
# function below, taking what earlier steps produced and appending its findings to the
# shared _Findings (warnings and notes keep the order in which the steps find them).


@dataclass
class _Findings:
    """Warnings and notes gathered by the steps, in order (for :class:`Calibration`)."""

    warnings: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    time_offset_sigma_s: float | None = None     # set by --time-offset auto
    refinement: Refinement | None = None         # set by the wall refinement


@dataclass(frozen=True)
class _Pairing:
    """Step 1: VLP observations paired with SLAM poses, grouped per landmark."""

    known: np.ndarray          # (N,) bool: the VLP row names a landmark the plan marks
    ignored: int               # rows naming a landmark the plan lacks
    assoc: Association         # of the known rows
    keypoints: tuple[KeyPoint, ...]
    names: list[str]           # landmark ids, in key-point order


@dataclass(frozen=True)
class _MapKeyPoints:
    """Step 2: the key points on both maps, and what the frames are built from."""

    sensor_px: np.ndarray                  # (K, 2) sensor-map pixels of the SLAM key points
    mark_px: np.ndarray                    # (K, 2) the landmarks' marks on the plan
    offsets: np.ndarray                    # (K, 2) robot minus light, world metres (0 without world)
    world_to_layout: np.ndarray            # (2, 2) initial world metres -> layout pixels
    world_to_slam: np.ndarray | None       # (3, 3) rigid VLP -> SLAM fit; None without world coords


@dataclass(frozen=True)
class _Estimate:
    """Step 4: the fitted layout px -> sensor px model."""

    fit: AffineTransform
    inliers: np.ndarray                    # (K,) bool
    loo_kwargs: dict[str, bool]            # from_estimate options for the leave-one-out fits
    layout_px: np.ndarray                  # (K, 2) layout key points the fit used
    layout_to_slam: np.ndarray             # (3, 3)
    model: str                             # the model used (never auto)
    reason: str
    aspect_ratio: float | None = None      # v/u ratio fixed by the walls (map-aspect search)


@dataclass(frozen=True)
class _Frames:
    """Step 5: the map frame."""

    slam_to_map: np.ndarray                # (3, 3)
    world_to_map: tuple[float, float, float] | None
    layout_to_map: np.ndarray              # (3, 3)


def calibrate(layout: Layout, sensor: OccupancyMap, vlp: VlpObservations, slam: SlamTrajectory,
              options: CalibrationOptions | None = None,
              progress: Callable[[str], None] | None = None) -> Calibration:
    """Calibrate ``layout`` against ``sensor`` from VLP and SLAM streams.

    The steps of the module docstring, in order: :func:`_pair_landmarks` (1),
    :func:`_keypoints_on_maps` (2), :func:`_choose_model` (3),
    :func:`_estimate_transform` and :func:`_residuals` (4), :func:`_map_frames`
    (5), :func:`_make_maps` (6).

    Parameters
    ----------
    layout : Layout
        Floor plan with landmark marks (and world coordinates) and labels.
    sensor : OccupancyMap
        The SLAM map; its frame is the SLAM poses' frame.
    vlp : VlpObservations
        World-frame robot positions while seeing landmarks.
    slam : SlamTrajectory
        SLAM-frame robot poses.
    options : CalibrationOptions, optional
    progress : callable, optional
        Called with a step name before each step.

    Returns
    -------
    Calibration

    Raises
    ------
    AssociationError
        No VLP observation pairs with a SLAM pose.
    DegenerateGeometryError
        Fewer than 2 landmarks remain, coincident marks, or geometry the chosen model cannot fit.
    CalibrationError
        Other impossibilities (e.g. no RANSAC consensus).
    """
    opt = options or CalibrationOptions()
    step = progress or (lambda _name: None)
    found = _Findings()

    if opt.time_offset_auto:
        step("estimating the clock offset")
        opt = _estimate_clock_offset(vlp, slam, opt, found)
    step("associating VLP observations with SLAM poses")
    pairing = _pair_landmarks(layout, vlp, slam, opt, found)
    step("estimating the transform")
    points = _keypoints_on_maps(layout, sensor, vlp, slam, pairing, opt, found)
    model, reason = _choose_model(opt, sensor, points, pairing.names)
    estimate = _estimate_transform(opt, layout, sensor, points, pairing.names, model, reason, found)
    points = _frame_from_inliers(points, pairing, estimate, opt)
    fit_noise, estimate = _noise_and_refinement(opt, layout, sensor, vlp, pairing, points,
                                                estimate, found, step)
    frames = _map_frames(points.world_to_slam, estimate.layout_to_slam)
    found.notes.append(f"model {estimate.model}: {estimate.reason}")

    step("computing residuals")
    res_m, keypoints = _residuals(opt, sensor, pairing, points, estimate, frames, found)
    resolution = opt.resolution or sensor.resolution
    maps = None
    if opt.make_maps:
        step(f"warping the maps ({opt.warp})")
        maps = _make_maps(layout, sensor, frames.layout_to_map, frames.slam_to_map, resolution,
                          opt.warp, opt.wall_rule)
        scales = rotation_and_scales(estimate.fit)[1]
        plan_m_per_px = float(np.mean(scales)) * sensor.resolution   # layout px -> sensor px
        lost = _wall_warning(layout, maps.wall_cells, plan_m_per_px, opt.wall_rule)
        if lost:
            found.warnings.append(lost)
        found.notes.append(f"{maps.wall_cells[0]} of the {maps.wall_cells[1]} cells holding plan "
                           f"wall pixels are walls in calibrated_map (--wall-rule {opt.wall_rule})")
    cal = _assemble(opt, sensor, vlp, pairing, estimate, frames, res_m, keypoints, found,
                    resolution, None if maps is None else maps.plan,
                    None if maps is None else maps.aligned_sensor)
    return replace(cal, fit_noise=fit_noise, refinement=found.refinement,
                   fused_map=None if maps is None else OccupancyMap(
                       image=maps.fused, resolution=resolution, origin=maps.plan.origin),
                   fusion=None if maps is None else maps.fusion,
                   wall_cells=None if maps is None else maps.wall_cells)


def _noise_and_refinement(opt: CalibrationOptions, layout: Layout, sensor: OccupancyMap,
                          vlp: VlpObservations, pairing: _Pairing, points: _MapKeyPoints,
                          estimate: _Estimate, found: _Findings,
                          step: Callable[[str], None]) -> tuple[FitNoise, _Estimate]:
    """Step 4b: key-point noise from the streams (:mod:`mapcal.uncertainty`), then the wall
    refinement (:mod:`mapcal.refine`), which may replace the fit."""
    step("estimating placement uncertainty")
    known, assoc, kps, names = pairing.known, pairing.assoc, pairing.keypoints, pairing.names
    paired = assoc.paired
    use = np.flatnonzero(estimate.inliers)
    if estimate.aspect_ratio is not None:
        noise_cls: Any = SimilarityTransform
        pre: np.ndarray | None = np.diag([1.0, estimate.aspect_ratio, 1.0])
    else:
        noise_cls = ThesisTransform if opt.method == "thesis" else MODELS[estimate.model]
        pre = None
    p_sensor = _sensor_pixel_to_slam(sensor)
    seen = in_layout_spelling(vlp.landmark_id, [lm.id for lm in layout.landmarks])
    aspect_sigma = ASPECT_SIGMA if pre is not None else 0.0
    if estimate.model == "similarity":
        aspect_sigma = _unmodelled_aspect(sensor, estimate.layout_px[use],
                                          points.sensor_px[use], [names[k] for k in use])
    fit_noise = fit_noise_from_streams(
        seen[known][paired], vlp.xy[known][paired], assoc.pose[paired, :2],
        points.world_to_slam, [names[k] for k in use], np.array([kps[k].vlp_xy for k in use]),
        np.array([kps[k].slam_xy for k in use]), np.array([kps[k].spread_m for k in use]),
        np.array([kps[k].n for k in use]), model_class=noise_cls,
        layout_px=estimate.layout_px[use], sensor_px_to_slam=p_sensor,
        slam_to_map=_map_frames(points.world_to_slam, estimate.layout_to_slam).slam_to_map,
        pre=pre, kwargs=estimate.loo_kwargs if pre is None else {},
        marks_px=points.mark_px[use], aspect_sigma=aspect_sigma)
    if opt.refine != "walls" or opt.method == "thesis":
        return fit_noise, estimate
    from mapcal.refine import plan_wall_points, refine_on_walls

    step("refining the fit on the walls")
    ref = refine_on_walls(
        plan_wall_points(layout.image, layout.occupied_thresh, layout.free_thresh),
        sensor.image, sensor.occupied_thresh, sensor.free_thresh, sensor.negate,
        sensor.resolution, estimate.fit, estimate.model == "similarity", estimate.layout_px[use],
        points.sensor_px[use], fit_noise.sigma_slam_m / sensor.resolution)
    found.refinement = ref
    found.notes.append(f"wall refinement: {ref.reason}")
    if ref.applied:      # the labels' uncertainty is then the refined transform's (6.6)
        fit_noise = replace(fit_noise, wall=ref.wall_information)
        estimate = replace(estimate, fit=ref.transform,
                           layout_to_slam=compose(p_sensor, ref.transform.params))
    return fit_noise, estimate


def _frame_from_inliers(points: _MapKeyPoints, pairing: _Pairing, estimate: _Estimate,
                        opt: CalibrationOptions) -> _MapKeyPoints:
    """The VLP-to-SLAM frame refitted on the landmarks the plan fit kept, when it left some out.

    A label reaches the map frame through both fits (plan -> SLAM, SLAM -> world); on the same
    landmarks the SLAM drift at them cancels, as it does when the user removes a wrong mark.
    """
    if points.world_to_slam is None or bool(estimate.inliers.all()) \
            or int(estimate.inliers.sum()) < 2:
        return points
    kept = [kp for kp, use in zip(pairing.keypoints, estimate.inliers, strict=True) if use]
    return replace(points, world_to_slam=_world_to_slam(kept, robust=opt.reject)[0])


def _unmodelled_aspect(sensor: OccupancyMap, layout_px: np.ndarray, sensor_px: np.ndarray,
                       names: list[str]) -> float:
    """Relative uncertainty of the aspect ratio a similarity fit takes to be 1 (6.6).

    With >= 3 well-spread key points, the ratio their axis-scale fit shows and its
    standard error (the similarity was kept because the ratio is not significant,
    not because it is 0): ``hypot(ratio, se)``. Else nothing measures it (the walls
    did not show a clearly better ratio): the prior :data:`~mapcal.uncertainty.ASPECT_PRIOR`.
    """
    if aspect_undetermined(layout_px, sensor_px, names) is None:
        ratio, se = axis_scale_ratio(layout_px, sensor_px, 0.02 / sensor.resolution)
        return float(math.hypot(ratio, se))
    return ASPECT_PRIOR


def _estimate_clock_offset(vlp: VlpObservations, slam: SlamTrajectory, opt: CalibrationOptions,
                           found: _Findings) -> CalibrationOptions:
    """Step 0 (``--time-offset auto``): the options with the offset estimated from the streams."""
    from mapcal.time_offset import estimate_time_offset

    est = estimate_time_offset(vlp.t, vlp.xy, slam.t, slam.pose[:, :2], opt.max_offset, opt.max_dt)
    found.time_offset_sigma_s = est.sigma_s
    found.notes.append(est.describe())
    return replace(opt, time_offset=est.offset_s)


def _check_timing(vlp: VlpObservations, slam: SlamTrajectory, pairing: _Pairing,
                  world_to_slam: np.ndarray, opt: CalibrationOptions, found: _Findings) -> None:
    """Warn when the streams disagree: another clock offset clearly better, or timing not the cause."""
    from mapcal.time_offset import diagnose_disagreement

    paired = pairing.assoc.paired
    gap = float(np.median(np.hypot(*(apply(world_to_slam, vlp.xy[pairing.known][paired])
                                     - pairing.assoc.pose[paired, :2]).T)))
    if opt.time_offset_auto:
        if gap > 0.15:
            found.warnings.append(
                f"VLP and SLAM positions disagree by {gap:.2f} m (median) after the best rigid fit "
                "at the estimated clock offset: timing is not the cause; check the landmarks' "
                "world coordinates and the VLP frame")
        return
    timing = diagnose_disagreement(vlp.t, vlp.xy, slam.t, slam.pose[:, :2], opt.time_offset,
                                   opt.max_offset, opt.max_dt)
    if timing.better_offset_s is not None or gap > 0.15:
        found.warnings.append(f"VLP and SLAM positions disagree by {gap:.2f} m (median) after the "
                              f"best rigid fit: {timing.message}")


def _pair_landmarks(layout: Layout, vlp: VlpObservations, slam: SlamTrajectory,
                    opt: CalibrationOptions, found: _Findings) -> _Pairing:
    """Step 1: associate VLP observations with SLAM poses; one key point per marked landmark."""
    marks = {lm.id: lm for lm in layout.landmarks}
    seen = in_layout_spelling(vlp.landmark_id, list(marks))
    known = np.isin(seen, list(marks))
    ignored = int(np.count_nonzero(~known))
    unseen = sorted(set(marks) - set(seen[known].tolist()))
    unmarked = hint = ""
    if ignored:
        missing = sorted(set(vlp.landmark_id[~known].tolist()))
        unmarked = (f"{ignored} VLP observation(s) name landmark id(s) {', '.join(missing)} "
                    f"that {layout.path.name} does not mark")
        hint = (f"; it marks {', '.join(unseen)}, which no observation names: a mistyped id in "
                "one of the two?") if unseen else ""
        found.warnings.append(f"{unmarked}: ignored{hint}")
    elif unseen:
        found.notes.append(f"landmark(s) {', '.join(unseen)} marked in {layout.path.name} are "
                           "never observed by VLP: not used")
    if not known.any():
        raise CalibrationError(
            f"no VLP landmark id ({', '.join(sorted(set(vlp.landmark_id.tolist())))}) is marked in "
            f"{layout.path} (it has {', '.join(marks) or 'none'}); check the ids")
    for what, stream in (("VLP", vlp), ("SLAM", slam)):
        if stream.n_reordered:
            found.notes.append(f"{stream.n_reordered} {what} sample(s) were out of time order: sorted")
        if stream.n_duplicates:
            found.notes.append(f"{stream.n_duplicates} {what} sample(s) repeated a timestamp: dropped "
                               "(first kept)")
    assoc = associate(vlp.t[known], slam.t, slam.pose, opt.max_dt, opt.time_offset)
    if assoc.n_unpaired:
        found.warnings.append(f"{assoc.n_unpaired} of {int(known.sum())} VLP observations have no SLAM "
                              f"pose within --max-dt {opt.max_dt:g} s on both sides: not used")
    kps = group_keypoints(seen[known], vlp.xy[known], assoc.pose[:, :2], assoc.paired)
    names = [kp.landmark for kp in kps]
    lost = sorted(set(seen[known].tolist()) - set(names))
    if lost:
        found.warnings.append(
            f"landmark(s) {', '.join(lost)} seen by VLP but with no observation paired to a SLAM "
            f"pose: left out, so the fit rests on {len(names)} landmark(s)"
            + (" and its residual cannot show an error (2 points always fit exactly)"
               if len(names) == 2 else "")
            + "; check --time-offset and --max-dt")
    if len(kps) < 2:
        raise DegenerateGeometryError(
            f"calibration needs at least 2 landmarks with paired observations, got {len(kps)} "
            f"({', '.join(names) or 'none'}); "
            + (unmarked + hint if unmarked else "record the robot under more landmarks"))
    _check_marks_apart([marks[n].pixel for n in names], names)
    return _Pairing(known=known, ignored=ignored, assoc=assoc, keypoints=kps, names=names)


def in_layout_spelling(landmark_id: np.ndarray, layout_ids: Sequence[str]) -> np.ndarray:
    """VLP landmark ids written as the layout writes the same id (:mod:`mapcal.ids`: ``b2`` -> ``B2``).

    Parameters
    ----------
    landmark_id : ndarray of shape (N,), str
        Ids as the VLP stream gives them.
    layout_ids : sequence of str
        The layout's landmark ids (distinct by the id rule, as the layout reader ensures).

    Returns
    -------
    ndarray of shape (N,), str
        Each id in the layout's spelling when the layout has it, else unchanged.
    """
    by_key = {id_key(i): i for i in layout_ids}
    uniq, inverse = np.unique(np.asarray(landmark_id, dtype=str), return_inverse=True)
    return np.array([by_key.get(id_key(u), u) for u in uniq.tolist()], dtype=str)[inverse.reshape(-1)]


def _keypoints_on_maps(layout: Layout, sensor: OccupancyMap, vlp: VlpObservations,
                       slam: SlamTrajectory, pairing: _Pairing, opt: CalibrationOptions,
                       found: _Findings) -> _MapKeyPoints:
    """Step 2: key points on the sensor map (SLAM position) and the plan (mark + robot offset)."""
    marks = {lm.id: lm for lm in layout.landmarks}
    kps, names = pairing.keypoints, pairing.names
    sensor_px = sensor.map_to_pixel(np.array([kp.slam_xy for kp in kps]))
    mark_px = np.array([marks[n].pixel for n in names])
    has_world = all(marks[n].world is not None for n in names)
    if not has_world:
        found.warnings.append("not every landmark has world coordinates: the map frame is the SLAM "
                              "frame turned to the plan, and layout key points assume the robot was "
                              "under the light")
    world_to_slam = None
    if has_world:
        robust, dropped = _world_to_slam(kps, robust=True)
        world_to_slam = robust if opt.reject else _world_to_slam(kps)[0]
        for r in dropped:
            found.warnings.append(
                f"landmark {r.name}: its VLP positions lie {r.loo_residual:.2f} m from where the "
                f"rigid VLP-to-SLAM fit of the other landmarks puts them (RMS {r.rms_without:.2f} m "
                "without it): its world coordinates look wrong (in the VLP stream, or in the LED "
                "database both it and the layout come from); "
                + ("the map frame is fitted without it (--no-reject keeps it)" if opt.reject
                   else "kept in the map frame's fit (--no-reject)"))
        _check_timing(vlp, slam, pairing, robust, opt, found)
    light_xy = [world[:2] for n in names if (world := marks[n].world) is not None]
    offsets = (np.array([kp.vlp_xy for kp in kps]) - np.array(light_xy)
               if has_world else np.zeros_like(mark_px))
    world_to_layout = _initial_world_to_layout(mark_px, marks, names) if has_world else np.eye(2)
    far = [f"{n} ({d:.1f} m)" for n, d in zip(names, np.hypot(*offsets.T), strict=True) if d > 1.5]
    if far:
        found.warnings.append(f"the robot's VLP positions are far from the light's world position for "
                              f"landmark(s) {', '.join(far)}; check their 'world' coordinates")
    return _MapKeyPoints(sensor_px=sensor_px, mark_px=mark_px, offsets=offsets,
                         world_to_layout=world_to_layout, world_to_slam=world_to_slam)


def _choose_model(opt: CalibrationOptions, sensor: OccupancyMap, points: _MapKeyPoints,
                  names: list[str]) -> tuple[str, str]:
    """Step 3: the model and why (``--model``, or ``auto`` judged on the initial key points)."""
    if opt.model != "auto":
        return opt.model, "chosen with --model"
    layout_px = layout_keypoints(points.mark_px, points.offsets, points.world_to_layout)
    return _auto_model(opt, layout_px, points.sensor_px, names, sensor.resolution)


def _estimate_transform(opt: CalibrationOptions, layout: Layout, sensor: OccupancyMap,
                        points: _MapKeyPoints, names: list[str], model: str, reason: str,
                        found: _Findings) -> _Estimate:
    """Step 4: fit layout px -> sensor px, refining the plan's local scale once from the fit.

    The robot's offset from each light is carried onto the plan at the plan's local
    scale (world metres -> layout pixels); with world coordinates that scale is
    re-derived from the first fit and the fit repeated once.
    """
    p_sensor = _sensor_pixel_to_slam(sensor)
    world_to_layout = points.world_to_layout
    for _ in range(2):
        fit_warnings: list[str] = []     # the last pass's only
        estimate = _fit_once(opt, layout, sensor, points, names, world_to_layout, p_sensor,
                             model, reason, fit_warnings)
        if points.world_to_slam is None:
            break
        slam_to_map = np.linalg.inv(points.world_to_slam)
        world_to_layout = np.linalg.inv(compose(slam_to_map, estimate.layout_to_slam)[:2, :2])
    found.warnings.extend(fit_warnings)
    return estimate


def _fit_once(opt: CalibrationOptions, layout: Layout, sensor: OccupancyMap, points: _MapKeyPoints,
              names: list[str], world_to_layout: np.ndarray, p_sensor: np.ndarray, model: str,
              reason: str, warnings: list[str]) -> _Estimate:
    """One fit at a given plan scale: the estimator, then (``auto``) the map-aspect search."""
    layout_px = layout_keypoints(points.mark_px, points.offsets, world_to_layout)
    aspect_ratio: float | None = None
    fit, inliers, loo_kwargs = _estimate(opt.method, model, layout_px, points.sensor_px, names,
                                         opt.ransac_threshold_m / sensor.resolution, warnings,
                                         opt.ransac_threshold_m if opt.reject else None,
                                         sensor.resolution)
    used = model
    if opt.model == "auto" and model == "similarity" and opt.method != "thesis" \
            and opt.map_aspect and aspect_undetermined(layout_px, points.sensor_px, names) is not None:
        aspect = map_aspect_fit(layout, sensor, layout_px[inliers], points.sensor_px[inliers])
        if aspect is not None:
            fit, used, aspect_ratio = aspect[0], "axis-scale", aspect[1]
            reason = (f"{len(names)} landmarks cannot fix the plan's aspect ratio; the walls of "
                      f"both maps fit best at v/u scale ratio {aspect[1]:.3f} (wall distance "
                      f"{100 * (1 - aspect[2]):.0f} % lower than at 1)")
    return _Estimate(fit=fit, inliers=inliers, loo_kwargs=loo_kwargs, layout_px=layout_px,
                     layout_to_slam=compose(p_sensor, fit.params), model=used, reason=reason,
                     aspect_ratio=aspect_ratio)


def _map_frames(world_to_slam: np.ndarray | None, layout_to_slam: np.ndarray) -> _Frames:
    """Step 5: the map frame: the landmarks' world frame, else the SLAM frame turned to the plan's u."""
    if world_to_slam is not None:
        slam_to_map = np.linalg.inv(world_to_slam)
        world_to_map: tuple[float, float, float] | None = (0.0, 0.0, 0.0)
    else:
        u_dir = layout_to_slam[:2, 0]
        slam_to_map = rotation(-math.atan2(u_dir[1], u_dir[0]))
        world_to_map = None
    return _Frames(slam_to_map=slam_to_map, world_to_map=world_to_map,
                   layout_to_map=compose(slam_to_map, layout_to_slam))


def _residuals(opt: CalibrationOptions, sensor: OccupancyMap, pairing: _Pairing, points: _MapKeyPoints,
               estimate: _Estimate, frames: _Frames,
               found: _Findings) -> tuple[np.ndarray, tuple[CalibratedKeyPoint, ...]]:
    """Step 4 (cont.): residuals in metres, leave-one-out residuals, the calibrated key points."""
    names, model, layout_px, sensor_px = pairing.names, estimate.model, estimate.layout_px, points.sensor_px
    res_m = estimate.fit.residuals(layout_px, sensor_px) * sensor.resolution
    loo_cls = ThesisTransform if opt.method == "thesis" else MODELS[model]
    loo = _loo_among_inliers(loo_cls, layout_px, sensor_px, estimate.inliers, estimate.fit,
                             estimate.loo_kwargs)
    if model == "axis-scale" and any(v is None for v in loo):
        simple = _loo_among_inliers(
            ThesisTransform if opt.method == "thesis" else SimilarityTransform, layout_px,
            sensor_px, estimate.inliers, estimate.fit,
            {"isotropic": True} if opt.method == "thesis" else {})
        loo = tuple(s if v is None else v for v, s in zip(loo, simple, strict=True))
        found.notes.append("leave-one-out residuals use the similarity model where the other landmarks "
                           "cannot determine an axis-scale fit")
    map_xy = apply(frames.layout_to_map, layout_px)
    big = [f"{n} ({r:.2f} m)" for n, r, use in zip(names, res_m, estimate.inliers, strict=True)
           if r > 0.2 and use]
    if big:
        found.warnings.append(f"landmark residual(s) above 0.2 m: {', '.join(big)}; check those marks")
    calibrated = tuple(
        CalibratedKeyPoint(
            landmark=kp.landmark, layout_px=_pair(layout_px[k]), slam_xy=kp.slam_xy,
            sensor_px=_pair(sensor_px[k]), map_xy=_pair(map_xy[k]), n=kp.n, spread_m=kp.spread_m,
            residual_m=float(res_m[k]),
            loo_residual_m=None if loo_k is None else loo_k * sensor.resolution,
            inlier=bool(estimate.inliers[k]))
        for k, (kp, loo_k) in enumerate(zip(pairing.keypoints, loo, strict=True)))
    return res_m, calibrated


def _assemble(opt: CalibrationOptions, sensor: OccupancyMap, vlp: VlpObservations, pairing: _Pairing,
              estimate: _Estimate, frames: _Frames, res_m: np.ndarray,
              keypoints: tuple[CalibratedKeyPoint, ...], found: _Findings, resolution: float,
              plan_map: OccupancyMap | None, aligned: np.ndarray | None) -> Calibration:
    """The :class:`Calibration` of the steps' results (scales at the output resolution)."""
    fit_rotation, scales = rotation_and_scales(estimate.fit)
    layout_scale = (scales[0] * sensor.resolution / resolution, scales[1] * sensor.resolution / resolution)
    fell_back = opt.method == "ransac" and not _ransac_applies(len(pairing.names), estimate.model)
    method_used = "lsq" if fell_back else opt.method
    return Calibration(
        method=method_used, model=estimate.model, model_reason=estimate.reason, resolution=resolution,
        layout_to_map=_frozen(frames.layout_to_map), layout_to_sensor_px=_frozen(estimate.fit.params),
        slam_to_map=se2_from_matrix(frames.slam_to_map), world_to_map=frames.world_to_map,
        sensor_rotation_deg=math.degrees(math.remainder(-fit_rotation, 2 * math.pi)),
        layout_scale=(float(layout_scale[0]), float(layout_scale[1])), keypoints=keypoints,
        rms_residual_m=float(np.sqrt(np.mean(res_m[estimate.inliers] ** 2))),
        n_observations=len(vlp), unpaired_observations=pairing.assoc.n_unpaired,
        ignored_observations=pairing.ignored, warnings=tuple(dict.fromkeys(found.warnings)),
        notes=tuple(found.notes), calibrated_map=plan_map, aligned_sensor=aligned,
        time_offset_s=float(opt.time_offset), time_offset_estimated=opt.time_offset_auto,
        time_offset_sigma_s=found.time_offset_sigma_s)


def rotation_and_scales(fit: AffineTransform) -> tuple[float, tuple[float, float]]:
    """Rotation (radians, +u towards +v) and the two axis scales of a fitted layout -> sensor model.

    Raises
    ------
    TypeError
        For a transform that is none of the calibration models.
    """
    if isinstance(fit, SimilarityTransform):
        return fit.rotation, (fit.scale, fit.scale)
    if isinstance(fit, AxisScaleTransform | ThesisTransform):
        return fit.rotation, fit.scales
    raise TypeError(f"{type(fit).__name__} is not a calibration model")


def _pair(v: np.ndarray) -> tuple[float, float]:
    return float(v[0]), float(v[1])


def _frozen(a: np.ndarray) -> np.ndarray:
    out = np.array(a, dtype=float)
    out.setflags(write=False)
    return out


def _check_marks_apart(pixels: Sequence[tuple[float, float]], names: Sequence[str]) -> None:
    p = np.asarray(pixels, dtype=float)
    d = np.hypot(*(p[:, None, :] - p[None, :, :]).transpose(2, 0, 1))
    i, j = np.triu_indices(len(p), k=1)
    close = d[i, j] < 1.0
    if close.any():
        k = int(np.argmax(close))
        raise DegenerateGeometryError(
            f"landmarks {names[i[k]]} and {names[j[k]]} are marked on the same floor-plan pixel "
            f"({p[i[k]].tolist()} and {p[j[k]].tolist()}); fix their 'pixel' in the layout")


class _RigidTransform:
    """A rotation and a translation (metres to metres), for :func:`consensus_fit`."""

    min_samples = 2

    @staticmethod
    def from_estimate(src: np.ndarray, dst: np.ndarray,
                      names: Sequence[str] | None = None) -> SimilarityTransform:
        return SimilarityTransform.from_estimate(src, dst, names=names, estimate_scale=False)


def _world_to_slam(kps: Sequence[KeyPoint], robust: bool = False
                   ) -> tuple[np.ndarray, tuple[Rejection, ...]]:
    """Rigid fit of VLP (world) key points onto SLAM key points, 3×3, and the key points it
    left out.

    ``robust``, with four key points or more: a pair its leave-one-out residual shows to be
    wrong (more than 0.5 m off the fit of the others) is left out (:func:`consensus_fit`): a
    light whose world coordinates are wrong (in the VLP stream and so, when both come from
    one LED database, in the layout too) would otherwise bend the map frame and, through it,
    every label (0.8 m with one light 3 m off among five), and make the streams' agreement
    (:func:`_check_timing`) read as metres off everywhere.
    """
    world = np.array([kp.vlp_xy for kp in kps])
    slam = np.array([kp.slam_xy for kp in kps])
    names = [kp.landmark for kp in kps]
    try:
        if robust and len(kps) >= 4:
            fit, _, dropped = consensus_fit(_RigidTransform, world, slam, 0.5, names=names)
            return fit.params, dropped
        return SimilarityTransform.from_estimate(world, slam, names=names,
                                                 estimate_scale=False).params, ()
    except DegenerateGeometryError as exc:
        raise DegenerateGeometryError(
            f"cannot relate the VLP (world) positions to the SLAM positions: {exc}; the robot "
            "must pass under at least two lights at different places, with both streams "
            "recording that motion") from exc


def _initial_world_to_layout(mark_px: np.ndarray, marks: Mapping[str, Landmark],
                             names: Sequence[str]) -> np.ndarray:
    """World metres -> layout pixels (2×2) from the marks and their world coordinates."""
    flip = np.diag([1.0, -1.0])
    world = np.array([w[:2] for n in names if (w := marks[n].world) is not None])
    if len(world) != len(names):
        raise ValueError("_initial_world_to_layout needs world coordinates for every landmark")
    if len(names) >= 4:   # a mark at the wrong place must not set the plan's scale
        _, good, _ = consensus_fit(AxisScaleTransform, mark_px @ flip, world, 0.5, names=names)
        mark_px, world = mark_px[good], world[good]
        names = [n for n, g in zip(names, good, strict=True) if g]
    fit = SimilarityTransform.from_estimate(mark_px @ flip, world, names=list(names))
    if len(names) >= 3:
        # pixel v grows downwards, world y upwards: marks that fit their world coordinates far
        # better WITHOUT that flip were drawn mirrored (or the plan image is flipped)
        proper = float(np.sqrt(np.mean(fit.residuals(mark_px @ flip, world) ** 2)))
        mirrored = SimilarityTransform.from_estimate(mark_px, world, names=list(names))
        mirror = float(np.sqrt(np.mean(mirrored.residuals(mark_px, world) ** 2)))
        if proper > 0.3 and proper > 5.0 * mirror:
            raise InputError(
                f"layout landmarks {', '.join(names)}: their marks are a mirror image of their "
                f"world coordinates (RMS misfit {proper:.2f} m, {mirror:.2f} m if mirrored); "
                "pixel v grows downwards - check that the plan image is not flipped and the "
                "marks' 'pixel' values are (u, v)")
    return np.linalg.inv(fit.params[:2, :2] @ flip)
