"""Wall refinement (docs/method.md 6.5): lay the plan's walls onto the sensor map's obstacles.

Three landmarks fix a transform but not a rough plan's local errors; the
plan's walls carry far more information. After the key-point fit,
:func:`refine_on_walls` refines the same model (similarity or axis-scale,
layout pixels -> sensor pixels) by robust chamfer matching:

- **plan wall points**: occupied plan pixels within 2 px of free plan space
  (the lidar sees wall faces, not their inside), at most ``max_points`` of them;
- **distance**: the sensor map's distance transform to its occupied cells,
  truncated at ``tau`` (points farther away - furniture drawn elsewhere,
  text, walls the robot never saw - weigh alike, so they cannot pull), read
  bilinearly; a soft-L1 loss down-weights the rest of the clutter;
- **regularised by the key points**: each key point's residual, in units of
  its measured noise, is part of the same least-squares problem, so the fit
  stays where the landmarks say within their spread;
- coarse to fine: ``tau`` = max(0.3 m, 3 x key-point noise), then half.

The refinement is kept only when it lowers the wall misfit (mean truncated
distance of the wall points, metres, at a fixed 0.3 m truncation) by at least
3 % and moves no key point by more than 2.5 times its noise; the report and
``calibration.yaml`` give the misfit before and after either way. A smooth
non-rigid term is not fitted: ``layout_to_map`` is one affine matrix, and the
maps are warped with it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.ndimage import map_coordinates
from scipy.optimize import least_squares

from mapcal.transform import (
    AffineTransform,
    AxisScaleTransform,
    SimilarityTransform,
    apply,
)
from mapcal.warp.classes import classify

#: Wall points used (a regular subsample of the plan's wall faces).
MAX_POINTS = 20_000
#: Points per direction the optimisation uses (a regular subsample; 5 or 6 parameters
#: need far fewer than the misfit measure).
FIT_POINTS = 4_000
#: Fewest plan wall points near sensor obstacles for the walls to say anything.
MIN_SUPPORT = 200
#: How many independent key points the walls weigh as, together.
WALL_WEIGHT = 30.0
#: Truncation of the reported wall misfit, metres.
MISFIT_TRUNCATION_M = 0.3
#: Relative misfit decrease needed to keep a refinement.
MIN_GAIN = 0.03
#: A key point may move this many times its noise.
KEYPOINT_SLACK = 2.5


@dataclass(frozen=True)
class Refinement:
    """What the wall refinement did.

    Attributes
    ----------
    applied : bool
        True when the refined transform replaced the key-point fit.
    reason : str
        One sentence: what was done or why not.
    misfit_before_m, misfit_after_m : float
        Mean truncated distance of plan wall points to sensor obstacles, metres
        (NaN when it could not be measured).
    keypoint_shift_m : tuple of float
        How far each key point's mapped position moved, metres.
    transform : AffineTransform
        The transform to use (refined, or the key-point fit unchanged).
    wall_points : int
        Plan wall points that lie on known sensor-map space.
    """

    applied: bool
    reason: str
    misfit_before_m: float
    misfit_after_m: float
    keypoint_shift_m: tuple[float, ...]
    transform: AffineTransform
    wall_points: int

    def document(self) -> dict[str, object]:
        """The ``refinement`` mapping of calibration.yaml."""
        def r(x: float) -> float | None:
            return None if not math.isfinite(x) else round(float(x), 4)
        return {"method": "walls", "applied": self.applied, "reason": self.reason,
                "wall_misfit_before_m": r(self.misfit_before_m),
                "wall_misfit_after_m": r(self.misfit_after_m),
                "wall_points": self.wall_points,
                "keypoint_shift_m": [r(x) for x in self.keypoint_shift_m]}


def plan_wall_points(gray: np.ndarray, occupied_thresh: float, free_thresh: float,
                     max_points: int = MAX_POINTS) -> np.ndarray:
    """Occupied plan pixels within 2 px of free plan pixels (wall faces), layout pixels (u, v).

    Two pixels, not one: anti-aliased drawings put a gray (unknown) pixel between
    a wall's ink and the floor, and a 1-px test would drop exactly those walls
    (on the Halmstad apartment plans, all outer walls).

    Parameters
    ----------
    gray : ndarray of shape (H, W), uint8
    occupied_thresh, free_thresh : float
    max_points : int
        A regular subsample keeps at most this many.

    Returns
    -------
    ndarray of shape (N, 2), float
    """
    cls = classify(gray, occupied_thresh, free_thresh)
    free = cv2.dilate((cls == 0).astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
    v, u = np.nonzero((cls == 1) & free)
    step = max(1, int(math.ceil(u.size / max_points)))
    return np.column_stack([u[::step], v[::step]]).astype(float)


def _params_of(fit: AffineTransform, isotropic: bool, centre: np.ndarray) -> np.ndarray:
    a = fit.params[:2, :2]
    theta = math.atan2(a[1, 0], a[0, 0])
    su, sv = float(np.hypot(*a[:, 0])), float(np.hypot(*a[:, 1]))
    t = apply(fit.params, centre[None])[0]
    if isotropic:
        return np.array([theta, math.log(math.sqrt(su * sv)), t[0], t[1]])
    return np.array([theta, math.log(su), math.log(sv), t[0], t[1]])


def _matrix_of(x: np.ndarray, isotropic: bool, centre: np.ndarray) -> np.ndarray:
    theta = x[0]
    su, sv = (math.exp(x[1]), math.exp(x[1])) if isotropic else (math.exp(x[1]), math.exp(x[2]))
    c, s = math.cos(theta), math.sin(theta)
    lin = np.array([[c * su, -s * sv], [s * su, c * sv]])
    out = np.eye(3)
    out[:2, :2] = lin
    out[:2, 2] = x[-2:] - lin @ centre
    return out


class _PlanDistance:
    """Distance (layout px) from any layout pixel to the nearest plan wall point."""

    def __init__(self, plan_points: np.ndarray) -> None:
        self.lo = np.floor(plan_points.min(axis=0)).astype(int) - 2
        size = np.ceil(plan_points.max(axis=0)).astype(int) - self.lo + 3
        img = np.full((int(size[1]), int(size[0])), 255, np.uint8)
        uv = np.rint(plan_points - self.lo).astype(int)
        img[uv[:, 1], uv[:, 0]] = 0
        self.dist = cv2.distanceTransform(img, cv2.DIST_L2, 5)

    def at(self, matrix: np.ndarray, sensor_points: np.ndarray, cap: float) -> np.ndarray:
        """Distance, sensor px, of each sensor point to the plan walls placed by ``matrix``
        (layout px -> sensor px), truncated at ``cap`` sensor px."""
        scale = math.sqrt(abs(np.linalg.det(matrix[:2, :2])))     # sensor px per plan px
        q = apply(np.linalg.inv(matrix), sensor_points) - self.lo
        d = map_coordinates(self.dist, [q[:, 1], q[:, 0]], order=1, mode="constant", cval=1e9)
        return np.minimum(d * scale, cap)


def _sample(dist: np.ndarray, matrix: np.ndarray, pts: np.ndarray, cap: float) -> np.ndarray:
    q = apply(matrix, pts)
    d = map_coordinates(dist, [q[:, 1], q[:, 0]], order=1, mode="constant", cval=cap)
    return np.minimum(d, cap)


def refine_on_walls(plan_points: np.ndarray, sensor_gray: np.ndarray, occupied_thresh: float,
                    free_thresh: float, negate: bool, resolution: float, fit: AffineTransform,
                    isotropic: bool, kp_layout: np.ndarray, kp_sensor: np.ndarray,
                    sigma_px: np.ndarray) -> Refinement:
    """Refine a layout-px -> sensor-px fit on the maps' walls, regularised by the key points.

    Parameters
    ----------
    plan_points : ndarray of shape (N, 2)
        Plan wall points, layout pixels (:func:`plan_wall_points`).
    sensor_gray : ndarray of shape (H, W), uint8
        The sensor map image; ``occupied_thresh``, ``free_thresh``, ``negate`` its rule.
    resolution : float
        Sensor-map metres per pixel.
    fit : AffineTransform
        The key-point fit, layout pixels -> sensor pixels.
    isotropic : bool
        True for a similarity, False for an axis-scale model.
    kp_layout, kp_sensor : ndarray of shape (K, 2)
        The key points the fit used, layout and sensor pixels.
    sigma_px : ndarray of shape (K,)
        Their noise, sensor pixels per axis.

    Returns
    -------
    Refinement
    """
    cls = classify(sensor_gray, occupied_thresh, free_thresh, negate)
    occ = cls == 1
    cap0 = MISFIT_TRUNCATION_M / resolution
    unchanged = Refinement(False, "", math.nan, math.nan, tuple(0.0 for _ in kp_layout), fit, 0)
    if occ.sum() < 50 or len(plan_points) < MIN_SUPPORT:
        return _with(unchanged, "too few walls on the plan or obstacles in the sensor map")
    dist = cv2.distanceTransform(np.where(occ, 0, 255).astype(np.uint8), cv2.DIST_L2, 5)
    q = np.rint(apply(fit.params, plan_points)).astype(np.int64)
    inside = (q[:, 0] >= 0) & (q[:, 0] < occ.shape[1]) & (q[:, 1] >= 0) & (q[:, 1] < occ.shape[0])
    seen = np.zeros(len(q), bool)
    seen[inside] = cls[q[inside, 1], q[inside, 0]] != -1
    pts = plan_points[seen]
    sigma = np.maximum(np.asarray(sigma_px, dtype=float), 0.25)
    tau = max(cap0, 3.0 * float(np.sqrt(np.mean(sigma ** 2))))
    near = _sample(dist, fit.params, pts, 2.0 * tau) < tau
    if int(near.sum()) < MIN_SUPPORT:
        before = float(np.mean(_sample(dist, fit.params, pts, cap0))) * resolution \
            if len(pts) else math.nan
        return _with(unchanged, f"only {int(near.sum())} plan wall points lie near sensor "
                                f"obstacles (need {MIN_SUPPORT}): kept the landmark fit",
                     before=before, after=before, points=len(pts))
    plan_dist = _PlanDistance(plan_points)
    obstacles = _sensor_wall_points(cls)
    obstacles = obstacles[plan_dist.at(fit.params, obstacles, 2.0 * tau) < 2.0 * tau]

    def misfit(matrix: np.ndarray) -> float:
        """Symmetric truncated chamfer distance, metres."""
        there = float(np.mean(_sample(dist, matrix, pts, cap0)))
        back = float(np.mean(plan_dist.at(matrix, obstacles, cap0))) if len(obstacles) else there
        return 0.5 * (there + back) * resolution

    before = misfit(fit.params)
    centre = pts.mean(axis=0)
    x = _params_of(fit, isotropic, centre)
    fit_pts = pts[::max(1, int(math.ceil(len(pts) / FIT_POINTS)))]
    fit_obs = obstacles[::max(1, int(math.ceil(len(obstacles) / FIT_POINTS)))]
    w_there = math.sqrt(0.5 * WALL_WEIGHT / len(fit_pts))
    w_back = math.sqrt(0.5 * WALL_WEIGHT / max(len(fit_obs), 1))
    caps = [tau]
    while caps[-1] > 1.5 * cap0:            # coarse to fine, ending at the misfit's truncation
        caps.append(max(caps[-1] / 2.0, cap0))
    for cap in caps:
        trunc = np.minimum(dist, cap).astype(np.float32)
        scale = cap / 3.0

        def residuals(p: np.ndarray, trunc: np.ndarray = trunc, cap: float = cap,
                      scale: float = scale) -> np.ndarray:
            m = _matrix_of(p, isotropic, centre)
            there = _sample(trunc, m, fit_pts, cap)
            back = plan_dist.at(m, fit_obs, cap)
            k = (apply(m, kp_layout) - kp_sensor) / sigma[:, None]
            return np.concatenate([w_there * there / scale, w_back * back / scale,
                                   k.reshape(-1)])

        x = least_squares(residuals, x, loss="soft_l1", f_scale=1.0, x_scale="jac",
                          max_nfev=60).x
    refined = _matrix_of(x, isotropic, centre)
    after = misfit(refined)
    shift = np.hypot(*(apply(refined, kp_layout) - apply(fit.params, kp_layout)).T)
    shifts = tuple(float(s) * resolution for s in shift)
    transform: AffineTransform = (SimilarityTransform(refined) if isotropic
                                  else AxisScaleTransform(refined))
    moved = shift > KEYPOINT_SLACK * sigma
    if after > (1.0 - MIN_GAIN) * before:
        return Refinement(False, f"walls did not fit better (misfit {before:.3f} m -> "
                                 f"{after:.3f} m): kept the landmark fit", before, after, shifts,
                          fit, len(pts))
    if moved.any():
        return Refinement(False, f"the wall fit would move key point(s) beyond "
                                 f"{KEYPOINT_SLACK:g} x their noise (up to {max(shifts):.3f} m): "
                                 "kept the landmark fit", before, after, shifts, fit, len(pts))
    return Refinement(True, f"walls refined the fit: misfit {before:.3f} m -> {after:.3f} m, key "
                            f"points moved at most {max(shifts):.3f} m (within their noise)",
                      before, after, shifts, transform, len(pts))


def _sensor_wall_points(cls: np.ndarray, max_points: int = MAX_POINTS) -> np.ndarray:
    """Occupied sensor pixels within 2 px of free space (obstacle faces), sensor px (u, v)."""
    free = cv2.dilate((cls == 0).astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
    v, u = np.nonzero((cls == 1) & free)
    step = max(1, int(math.ceil(u.size / max_points)))
    return np.column_stack([u[::step], v[::step]]).astype(float)


def _with(r: Refinement, reason: str, *, before: float | None = None, after: float | None = None,
          points: int | None = None) -> Refinement:
    return Refinement(r.applied, reason or r.reason,
                      r.misfit_before_m if before is None else before,
                      r.misfit_after_m if after is None else after,
                      r.keypoint_shift_m, r.transform, r.wall_points if points is None else points)
