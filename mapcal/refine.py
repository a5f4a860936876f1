"""Wall refinement (docs/method.md 6.5): lay the plan's walls onto the sensor map's obstacles.

Three landmarks fix a transform but not a rough plan's local errors; the
plan's walls carry far more information. After the key-point fit,
:func:`refine_on_walls` refines the same model (similarity or axis-scale,
layout pixels -> sensor pixels) by robust chamfer matching:

- **plan wall points**: occupied plan pixels within 2 px of free plan space
  (the lidar sees wall faces, not their inside; anti-aliased drawings put a gray
  pixel between ink and floor), at most ``max_points`` of them;
- **both directions**: the distance of each plan wall point to the sensor
  map's obstacles, and of each sensor obstacle face to the plan's walls (only
  faces near a plan wall under the landmark fit). Sliding the plan's walls
  onto clutter lowers the first but leaves the real walls the robot saw far
  from any plan wall, so the second holds the fit on the walls both maps share;
- **truncated** at ``tau`` (points farther away - furniture, text, walls the
  robot never saw - weigh alike, so they cannot pull), read bilinearly; a
  soft-L1 loss down-weights the rest of the clutter;
- **regularised by the key points**: each key point's residual, in units of
  its measured noise, is part of the same least-squares problem, so the fit
  stays where the landmarks say within their spread;
- coarse to fine: ``tau`` = max(0.3 m, 3 x key-point noise), halved down to the
  misfit's 0.3 m truncation.

The refinement is kept only when it lowers the wall misfit (the mean of both
directions' truncated distances, metres, at 0.3 m) by at least 3 % and moves
no key point by more than 2.5 times its noise; the report and
``calibration.yaml`` give the misfit before and after either way. (A
leave-one-out test on the key points was tried as a further check and
dropped: with 3 landmarks on the Halmstad maps it vetoed 13 of 136 accepted
refinements, every one of which had lowered the held-out error, by 15 px in
the median.)

A kept refinement carries :class:`WallInformation` (:meth:`_WallProblem.information`):
the Gauss-Newton information of the wall residuals about the refined parameters,
both as the solver weighted them and as the walls honestly hold it (one
independent measurement per wall segment, :func:`wall_segments`; the residual
variance the mean squared inlying distance, floored at a pixel's quantisation),
from which :mod:`mapcal.uncertainty` gives the labels the refined transform's
uncertainty (docs/method.md 6.6).

With ``smooth=True`` a smooth non-rigid stage follows
(:class:`SmoothTransform`: the affine fit plus a quadratic displacement, 6
parameters under a Gaussian prior of 2 key-point noises each), kept only when,
fitted to either half of the walls (a checkerboard of blocks), it fits the
other half at least 1 % better than an affine fit to the same half. It is a
library and benchmark option: ``layout_to_map`` is one affine matrix and the
maps are warped with it, so ``mapcal calibrate`` does not use it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import cv2
import numpy as np
from scipy.ndimage import map_coordinates
from scipy.optimize import least_squares
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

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
#: Points per direction the smooth stage uses (its 11-parameter fits are run five times).
SMOOTH_POINTS = 1_500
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
#: Relative held-out misfit decrease (on each half of the walls) needed to keep a smooth
#: correction.
SMOOTH_MIN_GAIN = 0.01
#: Prior spread of each smooth-correction coefficient, in key-point noises.
SMOOTH_PRIOR = 2.0


@dataclass(frozen=True)
class WallInformation:
    """What the walls tell about a refined layout px -> sensor px transform (6.6).

    The parameters are those the refinement solves for (:func:`params_of`):
    rotation (rad), log scale (one, or u and v), and the translation of
    ``centre`` (sensor px).

    Attributes
    ----------
    information : ndarray of shape (P, P)
        Fisher information of the wall residuals about the parameters (P = 4 for a
        similarity, 5 for an axis-scale model), counting one independent measurement
        per wall segment (:meth:`_WallProblem.information`): what the walls truly tell.
    solver_information : ndarray of shape (P, P)
        The information the refinement's least-squares problem gives the walls (their
        weight :data:`WALL_WEIGHT` against the key points' noise): what the solver did
        with them, which sets how far the refined fit follows the walls.
    centre : ndarray of shape (2,)
        Layout px the parameters turn about.
    isotropic : bool
        True for a similarity (P = 4).
    segments : int
        Independent wall measurements counted (:func:`wall_segments`, mean of the two
        directions).
    sigma_px : float
        RMS of the inlying wall distances (the residual noise, model error included), sensor px.
    """

    information: np.ndarray
    solver_information: np.ndarray
    centre: np.ndarray
    isotropic: bool
    segments: int
    sigma_px: float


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
        Symmetric wall misfit, metres: the mean of (plan wall points to sensor obstacles)
        and (sensor obstacle faces near a plan wall to the plan's walls), each distance
        capped at 0.3 m; with too few walls to refine, the first term alone (NaN when it
        could not be measured).
    keypoint_shift_m : tuple of float
        How far each key point's mapped position moved, metres.
    transform : AffineTransform
        The transform to use (refined, or the key-point fit unchanged).
    wall_points : int
        Plan wall points that lie on known sensor-map space.
    smooth : SmoothTransform or None
        The affine-plus-smooth placement to use instead of ``transform`` when it was
        asked for and the held-out walls supported it, else None.
    smooth_reason : str
        What the smooth stage did or why not ('' when it was not asked for).
    wall_information : WallInformation or None
        The walls' information about the refined transform when the refinement was
        applied (the label uncertainty then combines it with the landmarks', 6.6).
    """

    applied: bool
    reason: str
    misfit_before_m: float
    misfit_after_m: float
    keypoint_shift_m: tuple[float, ...]
    transform: AffineTransform
    wall_points: int
    smooth: SmoothTransform | None = None
    smooth_reason: str = ""
    wall_information: WallInformation | None = None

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


def params_of(fit: AffineTransform, isotropic: bool, centre: np.ndarray) -> np.ndarray:
    """Parameters of a similarity / axis-scale layout px -> sensor px fit, as refined.

    Parameters
    ----------
    fit : AffineTransform
    isotropic : bool
        True: (rotation rad, log scale, t_x, t_y); False: (rotation, log s_u, log s_v, t_x, t_y).
    centre : ndarray of shape (2,)
        Layout px whose image (sensor px) is the translation.

    Returns
    -------
    ndarray of shape (4,) or (5,)
    """
    a = fit.params[:2, :2]
    theta = math.atan2(a[1, 0], a[0, 0])
    su, sv = float(np.hypot(*a[:, 0])), float(np.hypot(*a[:, 1]))
    t = apply(fit.params, centre[None])[0]
    if isotropic:
        return np.array([theta, math.log(math.sqrt(su * sv)), t[0], t[1]])
    return np.array([theta, math.log(su), math.log(sv), t[0], t[1]])


def matrix_of(x: np.ndarray, isotropic: bool, centre: np.ndarray) -> np.ndarray:
    """The 3x3 layout px -> sensor px matrix of :func:`params_of`'s parameters."""
    theta = x[0]
    su, sv = (math.exp(x[1]), math.exp(x[1])) if isotropic else (math.exp(x[1]), math.exp(x[2]))
    c, s = math.cos(theta), math.sin(theta)
    lin = np.array([[c * su, -s * sv], [s * su, c * sv]])
    out = np.eye(3)
    out[:2, :2] = lin
    out[:2, 2] = x[-2:] - lin @ centre
    return out


@dataclass(frozen=True)
class SmoothTransform:
    """An affine fit plus a smooth non-rigid correction: ``q = A p + D(p)``, sensor px.

    ``D(p) = [x^2, x y, y^2] @ coeffs`` with ``(x, y) = (p - centre) / half`` the layout
    pixel normalised to about [-1, 1] over the plan's walls: a quadratic displacement
    (6 parameters) that bends the plan as a whole, e.g. a drawing stretched more at
    one end than the other.

    Attributes
    ----------
    params : ndarray of shape (3, 3)
        The affine part ``A``, layout px -> sensor px.
    centre : ndarray of shape (2,)
        Layout px the basis is centred on.
    half : float
        Half the plan walls' extent, layout px.
    coeffs : ndarray of shape (3, 2)
        Displacement, sensor px, of each basis term at ``x = 1`` / ``y = 1``.
    """

    params: np.ndarray
    centre: np.ndarray
    half: float
    coeffs: np.ndarray

    def displacement(self, layout_px: np.ndarray) -> np.ndarray:
        """D(p), sensor px, for layout points of shape (N, 2)."""
        x, y = ((np.asarray(layout_px, dtype=float) - self.centre) / self.half).T
        return np.column_stack([x * x, x * y, y * y]) @ self.coeffs

    def __call__(self, layout_px: np.ndarray) -> np.ndarray:
        """Sensor px of layout points of shape (N, 2)."""
        return apply(self.params, layout_px) + self.displacement(layout_px)

    def inverse_points(self, sensor_px: np.ndarray) -> np.ndarray:
        """Layout px of sensor points (fixed-point inverse; the displacement is small)."""
        inv = np.linalg.inv(self.params)
        p = apply(inv, sensor_px)
        for _ in range(6):                  # contracts by |dD/dp| / scale per step
            p = apply(inv, sensor_px - self.displacement(p))
        return p

    def residuals(self, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
        """Distance, sensor px, of each mapped layout point from its sensor point."""
        d = self(src) - np.asarray(dst, dtype=float)
        return np.hypot(d[:, 0], d[:, 1])

    def max_displacement(self) -> float:
        """Largest |D| over the normalised square [-1, 1]^2, sensor px (on a 9 x 9 grid)."""
        g = np.linspace(-1.0, 1.0, 9)
        x, y = (a.ravel() for a in np.meshgrid(g, g))
        d = np.column_stack([x * x, x * y, y * y]) @ self.coeffs
        return float(np.max(np.hypot(d[:, 0], d[:, 1])))


def _forward(placed: np.ndarray | SmoothTransform, pts: np.ndarray) -> np.ndarray:
    return placed(pts) if isinstance(placed, SmoothTransform) else apply(placed, pts)


def _backward(placed: np.ndarray | SmoothTransform, pts: np.ndarray) -> np.ndarray:
    if isinstance(placed, SmoothTransform):
        return placed.inverse_points(pts)
    return apply(np.linalg.inv(placed), pts)


def _linear(placed: np.ndarray | SmoothTransform) -> np.ndarray:
    return placed.params if isinstance(placed, SmoothTransform) else placed


class _PlanDistance:
    """Distance (layout px) from any layout pixel to the nearest plan wall point."""

    def __init__(self, plan_points: np.ndarray) -> None:
        self.lo = np.floor(plan_points.min(axis=0)).astype(int) - 2
        size = np.ceil(plan_points.max(axis=0)).astype(int) - self.lo + 3
        img = np.full((int(size[1]), int(size[0])), 255, np.uint8)
        uv = np.rint(plan_points - self.lo).astype(int)
        img[uv[:, 1], uv[:, 0]] = 0
        self.dist = cv2.distanceTransform(img, cv2.DIST_L2, 5)

    def at(self, placed: np.ndarray | SmoothTransform, sensor_points: np.ndarray,
           cap: float) -> np.ndarray:
        """Distance, sensor px, of each sensor point to the plan walls as ``placed`` puts them
        (a layout px -> sensor px matrix or smooth transform), truncated at ``cap`` sensor px."""
        a = _linear(placed)[:2, :2]
        scale = math.sqrt(abs(np.linalg.det(a)))     # sensor px per plan px
        q = _backward(placed, sensor_points) - self.lo
        d = map_coordinates(self.dist, [q[:, 1], q[:, 0]], order=1, mode="constant", cval=1e9)
        return np.minimum(d * scale, cap)


def _sample(dist: np.ndarray, placed: np.ndarray | SmoothTransform, pts: np.ndarray,
            cap: float) -> np.ndarray:
    q = _forward(placed, pts)
    d = map_coordinates(dist, [q[:, 1], q[:, 0]], order=1, mode="constant", cval=cap)
    return np.minimum(d, cap)


def refine_on_walls(plan_points: np.ndarray, sensor_gray: np.ndarray, occupied_thresh: float,
                    free_thresh: float, negate: bool, resolution: float, fit: AffineTransform,
                    isotropic: bool, kp_layout: np.ndarray, kp_sensor: np.ndarray,
                    sigma_px: np.ndarray, smooth: bool = False) -> Refinement:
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
    smooth : bool
        Also try a :class:`SmoothTransform` starting from the (refined or landmark) fit,
        kept only when it lowers the wall misfit on walls it was not fitted to.

    Returns
    -------
    Refinement
    """
    rigid = _refine_rigid(plan_points, sensor_gray, occupied_thresh, free_thresh, negate,
                          resolution, fit, isotropic, kp_layout, kp_sensor, sigma_px)
    ref, problem = rigid
    if not smooth or problem is None:
        return ref
    corr, why = _smooth_stage(problem, ref.transform.params, kp_layout, kp_sensor,
                              np.maximum(np.asarray(sigma_px, dtype=float), 0.25), resolution)
    return replace(ref, smooth=corr, smooth_reason=why)


def _smooth_stage(problem: _WallProblem, matrix: np.ndarray, kp_layout: np.ndarray,
                  kp_sensor: np.ndarray, sigma: np.ndarray,
                  resolution: float) -> tuple[SmoothTransform | None, str]:
    """Fit affine and smooth placements on each half of the walls and score both on the
    other half; keep the smooth one fitted to all walls when both halves say it helps
    and it moves no key point beyond its noise."""
    start = AffineTransform(matrix)
    problem = problem.thinned(SMOOTH_POINTS)
    gains = []
    starts: list[AffineTransform | SmoothTransform] = [start]
    for fold in (0, 1):
        train, test = problem.split(fold), problem.split(1 - fold)
        if len(train.pts) < MIN_SUPPORT or len(test.pts) < MIN_SUPPORT:
            return None, "too few wall points for a held-out check of a smooth correction"
        affine = train.solve(start, kp_layout, kp_sensor, sigma, fine_only=True)
        bent = train.solve(start, kp_layout, kp_sensor, sigma, smooth=True, fine_only=True)
        assert isinstance(bent, SmoothTransform)
        gains.append(1.0 - test.misfit(bent) / max(test.misfit(affine), 1e-9))
        starts.append(bent)
    change = f"{-100 * gains[0]:+.1f} % / {-100 * gains[1]:+.1f} %"
    if min(gains) < SMOOTH_MIN_GAIN:
        return None, (f"a smooth correction did not fit held-out walls better than an affine "
                      f"fit (misfit {change} on the two halves): kept the affine fit")
    # the truncated chamfer has flat stretches where the solver can stop short of the
    # minimum (which one depends on the last bits of the BLAS arithmetic): solve on all
    # walls from the affine start and from both halves' solutions, keep the lowest cost
    solved = [problem.solve_with_cost(s, kp_layout, kp_sensor, sigma, smooth=True, fine_only=True)
              for s in starts]
    placed, _ = min(solved, key=lambda pc: pc[1])
    assert isinstance(placed, SmoothTransform)
    shift = np.hypot(*(placed(kp_layout) - apply(matrix, kp_layout)).T)
    if np.any(shift > KEYPOINT_SLACK * sigma):
        return None, (f"a smooth correction would move key point(s) beyond {KEYPOINT_SLACK:g} x "
                      "their noise: kept the affine fit")
    return placed, (f"a smooth correction fits held-out walls better than an affine fit "
                    f"(misfit {change} on the two halves), bending the plan by up to "
                    f"{placed.max_displacement() * resolution:.3f} m")


def _refine_rigid(plan_points: np.ndarray, sensor_gray: np.ndarray, occupied_thresh: float,
                  free_thresh: float, negate: bool, resolution: float, fit: AffineTransform,
                  isotropic: bool, kp_layout: np.ndarray, kp_sensor: np.ndarray,
                  sigma_px: np.ndarray) -> tuple[Refinement, _WallProblem | None]:
    """The affine wall refinement of :func:`refine_on_walls` and its problem (None when the
    walls could not be used)."""
    cls = classify(sensor_gray, occupied_thresh, free_thresh, negate)
    occ = cls == 1
    cap0 = MISFIT_TRUNCATION_M / resolution
    unchanged = Refinement(False, "", math.nan, math.nan, tuple(0.0 for _ in kp_layout), fit, 0)
    if occ.sum() < 50 or len(plan_points) < MIN_SUPPORT:
        return _with(unchanged, "too few walls on the plan or obstacles in the sensor map"), None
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
                     before=before, after=before, points=len(pts)), None
    plan_dist = _PlanDistance(plan_points)
    obstacles = _sensor_wall_points(cls)
    obstacles = obstacles[plan_dist.at(fit.params, obstacles, 2.0 * tau) < 2.0 * tau]

    def misfit(matrix: np.ndarray) -> float:
        """Symmetric truncated chamfer distance, metres."""
        there = float(np.mean(_sample(dist, matrix, pts, cap0)))
        back = float(np.mean(plan_dist.at(matrix, obstacles, cap0))) if len(obstacles) else there
        return 0.5 * (there + back) * resolution

    before = misfit(fit.params)
    problem = _WallProblem.build(dist, plan_dist, pts, obstacles, tau, cap0, isotropic,
                                 fit.params)
    refined = problem.solve(fit, kp_layout, kp_sensor, sigma)
    assert isinstance(refined, np.ndarray)
    after = misfit(refined)
    shift = np.hypot(*(apply(refined, kp_layout) - apply(fit.params, kp_layout)).T)
    shifts = tuple(float(s) * resolution for s in shift)
    transform: AffineTransform = (SimilarityTransform(refined) if isotropic
                                  else AxisScaleTransform(refined))
    moved = shift > KEYPOINT_SLACK * sigma
    if after > (1.0 - MIN_GAIN) * before:
        gain = "no gain" if after >= before else f"only {100 * (1 - after / before):.1f} % better"
        return Refinement(False, f"the wall fit gains less than {100 * MIN_GAIN:g} % (misfit "
                                 f"{before:.3f} m -> {after:.3f} m, {gain}): kept the landmark fit",
                          before, after, shifts,
                          fit, len(pts)), problem
    if moved.any():
        return Refinement(False, f"the wall fit would move key point(s) beyond "
                                 f"{KEYPOINT_SLACK:g} x their noise (up to {max(shifts):.3f} m): "
                                 "kept the landmark fit", before, after, shifts, fit,
                          len(pts)), problem
    return Refinement(True, f"walls refined the fit: misfit {before:.3f} m -> {after:.3f} m, key "
                            f"points moved at most {max(shifts):.3f} m (within their noise)",
                      before, after, shifts, transform, len(pts),
                      wall_information=problem.information(refined)), problem


@dataclass(frozen=True)
class _WallProblem:
    """The robust chamfer problem of one plan / sensor pair, ready to solve from any start."""

    dist: np.ndarray            # sensor px to the nearest sensor obstacle
    plan_dist: _PlanDistance
    pts: np.ndarray             # plan wall points (layout px), optimisation subsample
    obstacles: np.ndarray       # sensor obstacle faces (sensor px), optimisation subsample
    obstacles_layout: np.ndarray  # the same under the start fit, layout px
    caps: tuple[float, ...]     # truncations, coarse to fine, sensor px
    isotropic: bool
    centre: np.ndarray          # layout px the parameters turn about
    half: float                 # half the plan walls' extent, layout px

    @classmethod
    def build(cls, dist: np.ndarray, plan_dist: _PlanDistance, pts: np.ndarray,
              obstacles: np.ndarray, tau: float, cap0: float, isotropic: bool,
              start: np.ndarray) -> _WallProblem:
        caps = [tau]
        while caps[-1] > 1.5 * cap0:        # coarse to fine, ending at the misfit's truncation
            caps.append(max(caps[-1] / 2.0, cap0))
        obs = obstacles[::max(1, int(math.ceil(len(obstacles) / FIT_POINTS)))]
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        return cls(dist, plan_dist, pts[::max(1, int(math.ceil(len(pts) / FIT_POINTS)))], obs,
                   apply(np.linalg.inv(start), obs), tuple(caps), isotropic, (lo + hi) / 2.0,
                   max(float(np.max(hi - lo)) / 2.0, 1.0))

    def solve(self, start: AffineTransform | SmoothTransform, kp_layout: np.ndarray,
              kp_sensor: np.ndarray, sigma: np.ndarray, smooth: bool = False,
              fine_only: bool = False) -> np.ndarray | SmoothTransform:
        """The refined placement from ``start``, key points as regulariser: a layout px ->
        sensor px matrix, or with ``smooth`` a :class:`SmoothTransform` fitted jointly,
        each coefficient of its displacement held to about ``SMOOTH_PRIOR`` key-point
        noises by a Gaussian prior (starting from ``start``'s displacement when it has
        one). ``fine_only``: the last two truncations only (from a start the walls
        already refined)."""
        return self.solve_with_cost(start, kp_layout, kp_sensor, sigma, smooth, fine_only)[0]

    def solve_with_cost(self, start: AffineTransform | SmoothTransform, kp_layout: np.ndarray,
                        kp_sensor: np.ndarray, sigma: np.ndarray, smooth: bool = False,
                        fine_only: bool = False) -> tuple[np.ndarray | SmoothTransform, float]:
        """:meth:`solve` and the solver's final cost (its objective at the last truncation,
        comparable between starts of one problem)."""
        bend = start.coeffs.reshape(-1) if isinstance(start, SmoothTransform) else np.zeros(6)
        affine = AffineTransform(start.params) if isinstance(start, SmoothTransform) else start
        x = params_of(affine, self.isotropic, self.centre)
        n_rigid = len(x)
        prior = SMOOTH_PRIOR * float(np.sqrt(np.mean(sigma ** 2)))
        if smooth:
            x = np.concatenate([x, bend])
        w_there = math.sqrt(0.5 * WALL_WEIGHT / len(self.pts))
        w_back = math.sqrt(0.5 * WALL_WEIGHT / max(len(self.obstacles), 1))

        def placed(p: np.ndarray) -> np.ndarray | SmoothTransform:
            m = matrix_of(p[:n_rigid], self.isotropic, self.centre)
            return (SmoothTransform(m, self.centre, self.half, p[n_rigid:].reshape(3, 2))
                    if smooth else m)

        cost = math.inf
        for cap in self.caps[-2:] if fine_only else self.caps:
            trunc = np.minimum(self.dist, cap).astype(np.float32)
            scale = cap / 3.0

            def residuals(p: np.ndarray, trunc: np.ndarray = trunc, cap: float = cap,
                          scale: float = scale) -> np.ndarray:
                m = placed(p)
                there = _sample(trunc, m, self.pts, cap)
                back = self.plan_dist.at(m, self.obstacles, cap)
                k = (_forward(m, kp_layout) - kp_sensor) / sigma[:, None]
                return np.concatenate([w_there * there / scale, w_back * back / scale,
                                       k.reshape(-1), p[n_rigid:] / prior])

            result = least_squares(residuals, x, loss="soft_l1", f_scale=1.0, x_scale="jac",
                                   tr_solver="lsmr", max_nfev=60 if not smooth else 100)
            x, cost = result.x, float(result.cost)
        return placed(x), cost

    def information(self, matrix: np.ndarray) -> WallInformation:
        """The walls' Fisher information about the parameters at ``matrix`` (6.6).

        Gauss-Newton at the finest truncation: each inlying distance (below the
        truncation; a truncated one has no gradient) has a Jacobian (central
        differences of half a pixel's effect) and the soft-L1 weight the solver gave
        it; the residual variance is the mean squared inlying distance (the plan's
        own error included), floored at a pixel's quantisation (1/12 px²). Wall
        points are not independent: a misdrawn wall offsets all its points alike,
        and so does the sensor map's rasterisation of a straight wall (a fraction of
        a pixel, the same along it). So each wall segment (:func:`wall_segments`)
        counts as one measurement: the information of its points is averaged. The two
        directions see the same walls, so their informations are averaged, not added.
        ``solver_information`` is the information as :meth:`solve` weighs the walls
        (:data:`WALL_WEIGHT` over the points, at the finest truncation), all points.

        Parameters
        ----------
        matrix : ndarray of shape (3, 3)
            The refined layout px -> sensor px transform.

        Returns
        -------
        WallInformation
        """
        x0 = params_of(AffineTransform(matrix), self.isotropic, self.centre)
        cap = self.caps[-1]
        scale = cap / 3.0
        steps = np.full(len(x0), 0.5)
        steps[:len(x0) - 2] = 0.5 / self.half              # rotation, log scales
        # (d, J, positions, the solver's weight of each squared residual)
        parts: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []

        def there(m: np.ndarray) -> np.ndarray:
            return _sample(self.dist, m, self.pts, cap)

        def back(m: np.ndarray) -> np.ndarray:
            return self.plan_dist.at(m, self.obstacles, cap)

        n = len(x0)
        solver = np.zeros((n, n))
        for f, where, count in ((there, apply(matrix, self.pts), len(self.pts)),
                                (back, self.obstacles, len(self.obstacles))):
            d = f(matrix)
            jac = np.empty((len(d), n))
            for i, h in enumerate(steps):        # one column per parameter (4 or 5)
                e = np.zeros(n)
                e[i] = h
                jac[:, i] = (f(matrix_of(x0 + e, self.isotropic, self.centre))
                             - f(matrix_of(x0 - e, self.isotropic, self.centre))) / (2 * h)
            w2 = 0.5 * WALL_WEIGHT / max(count, 1) / scale ** 2   # as solve() weighs them
            rho = 1.0 / np.sqrt(1.0 + w2 * d ** 2)                # soft-L1 IRLS weight
            solver += np.einsum("k,ki,kj->ij", w2 * rho, jac, jac)
            keep = d < cap
            if keep.sum() >= MIN_SUPPORT:
                parts.append((d[keep], jac[keep], where[keep], rho[keep]))
        if not parts:
            return WallInformation(np.zeros((n, n)), solver, self.centre.copy(),
                                   self.isotropic, 0, math.nan)
        d_all = np.concatenate([p[0] for p in parts])
        sigma2 = max(float(np.mean(d_all ** 2)), 1.0 / 12.0)
        info = np.zeros((n, n))
        segments = []
        for _, jac, where, rho in parts:
            outer = np.einsum("k,ki,kj->kij", rho, jac, jac)
            block = wall_segments(where)
            size = np.bincount(block)
            sums = np.zeros((len(size), n, n))
            np.add.at(sums, block, outer)
            info += np.sum(sums / size[:, None, None], axis=0) / sigma2
            segments.append(len(size))
        return WallInformation(info / len(parts), solver, self.centre.copy(), self.isotropic,
                               int(np.mean(segments)), math.sqrt(sigma2))

    def thinned(self, n: int) -> _WallProblem:
        """The same problem on at most ``n`` points per direction (a regular subsample)."""
        step_p = max(1, int(math.ceil(len(self.pts) / n)))
        step_o = max(1, int(math.ceil(len(self.obstacles) / n)))
        return replace(self, pts=self.pts[::step_p], obstacles=self.obstacles[::step_o],
                       obstacles_layout=self.obstacles_layout[::step_o])

    def split(self, fold: int) -> _WallProblem:
        """The same problem on one of two spatial folds of its points (a checkerboard of
        blocks a quarter of the plan's extent wide; obstacles by where the start puts them
        on the plan)."""
        def block(p: np.ndarray) -> np.ndarray:
            b = np.floor((p - self.centre) / (self.half / 2.0)).astype(int)
            return (b[:, 0] + b[:, 1]) % 2 == fold

        return replace(self, pts=self.pts[block(self.pts)],
                       obstacles=self.obstacles[block(self.obstacles_layout)],
                       obstacles_layout=self.obstacles_layout[block(self.obstacles_layout)])

    def misfit(self, placed: np.ndarray | SmoothTransform) -> float:
        """Symmetric chamfer distance at the finest truncation, sensor px."""
        cap = self.caps[-1]
        there = float(np.mean(_sample(self.dist, placed, self.pts, cap)))
        if not len(self.obstacles):
            return there
        return 0.5 * (there + float(np.mean(self.plan_dist.at(placed, self.obstacles, cap))))


def wall_segments(where: np.ndarray) -> np.ndarray:
    """Label each wall point (px) with its wall segment: a connected run of one orientation.

    The local orientation of each point is that of its 9 nearest neighbours' scatter
    (principal axis), in four 45° bins; within a bin, points closer than three times
    the typical spacing (the median nearest-neighbour distance) are connected.
    Fragments of fewer than 9 points (corners, wall ends, where the orientation is
    ill-defined) join the segment of their nearest point in a larger one. A corner
    thus splits two walls, a straight wall stays one segment however long.

    Parameters
    ----------
    where : ndarray of shape (N, 2)

    Returns
    -------
    ndarray of shape (N,), int
        Segment index of each point, 0 .. S-1.
    """
    n = len(where)
    if n < 10:
        return np.zeros(n, dtype=np.int64)
    tree = cKDTree(where)
    dist, idx = tree.query(where, k=9)
    nb = where[idx] - where[idx].mean(axis=1, keepdims=True)          # (N, 9, 2)
    sxx, syy = np.mean(nb[..., 0] ** 2, axis=1), np.mean(nb[..., 1] ** 2, axis=1)
    sxy = np.mean(nb[..., 0] * nb[..., 1], axis=1)
    angle = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)                      # -pi/2 .. pi/2
    orient = np.rint(angle / (np.pi / 4)).astype(np.int64) % 4
    reach = 3.0 * max(float(np.median(dist[:, 1])), 1.0)
    out = np.empty(n, dtype=np.int64)
    first = 0
    for b in range(4):                  # four orientation bins
        sel = np.flatnonzero(orient == b)
        if not len(sel):
            continue
        pairs = cKDTree(where[sel]).query_pairs(reach, output_type="ndarray")
        graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])),
                           shape=(len(sel), len(sel)))
        count, lab = connected_components(graph, directed=False)
        out[sel] = lab + first
        first += count
    # fragments smaller than a neighbourhood (corners, wall ends) join the nearest segment
    size = np.bincount(out)
    big = size[out] >= 9
    if big.any() and not big.all():
        _, near = cKDTree(where[big]).query(where[~big])
        out[~big] = out[big][near]
    return np.unique(out, return_inverse=True)[1].ravel()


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
