"""Camera and robot position from one LED's outline (thesis eqs. 3-6..3-8, made exact).

With the robot's attitude ``R_wb`` (IMU) and the mount ``R_bc``, every outline
pixel becomes a world-frame ray ``d = R_wb R_bc K^-1 (u, v, 1)`` (after
undistortion). Dividing by its vertical component gives world-aligned
*rectified* coordinates ``m = (d_x, d_y) / d_z``, in which the LED's circular
edge is an exact circle (not the weak-perspective ellipse of eq. 3-6): a point
of the LED plane at horizontal offset ``q`` from the camera and height ``h``
above it has ``m = q / h``. So the circle fitted in ``m`` has centre
``(P_xy - c_xy) / h`` and radius ``(D / 2) / h``, where ``P`` is the LED centre,
``D`` its diameter and ``c`` the camera centre.

Two ways to get ``h`` (the camera-to-LED-plane height):

``"plane"`` (default)
    from the known heights: ``h = P_z - c_z`` with ``c_z`` from the mount and the
    tilt (robot on the floor, base_link at z = 0); the ray through the circle
    centre is intersected with the LED plane. The known radius ``D / (2h)`` also
    lets a partly hidden LED be fitted from a short arc (centre only).
``"range"``
    from the LED's apparent size, eq. 3-6 made exact: ``h = (D / 2) / rho`` with
    ``rho`` the fitted radius; the camera height then comes out of the fit.

The plane method is the more accurate (benchmarks/vlp.py measures both): the
height is known to millimetres, while the apparent radius carries the
outline's blur and threshold bias (a 0.5 px radius error on a 50 px radius is a
1 % range error) and cannot be measured from a short arc at all.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mapcal.errors import InputError
from mapcal.vlp import OUTLINE_FITS, POSE_METHODS
from mapcal.vlp.camera import CameraModel
from mapcal.vlp.fit import Circle, arc_coverage, conic_geometry, fit_circle, fit_ellipse_direct, ransac_circle
from mapcal.vlp.leds import Led

METHODS = POSE_METHODS
FITS = OUTLINE_FITS


@dataclass(frozen=True)
class PoseParams:
    """Settings of :func:`locate_camera`.

    Attributes
    ----------
    method : {"plane", "range"}
        Height from the known LED and camera heights, or from the apparent size.
    fit : {"circle", "ellipse"}
        Outline model in rectified coordinates: circle (exact for a level disk and
        a correct tilt) or the direct least-squares ellipse of ``>= 5`` points.
    inlier_px : float
        RANSAC threshold, pixels (converted with the focal length).
    min_points : int
        Fewest outline points accepted (>= 5, the thesis's rule).
    full_coverage : float
        Arc coverage (fraction of 10-degree sectors) from which the radius is
        fitted freely; below it the known radius is used (plane method).
    radius_tolerance : float
        Largest relative difference between the fitted and the expected radius
        (a larger one means a wrong blob, merged LEDs or wrong heights).
    """

    method: str = "plane"
    fit: str = "circle"
    inlier_px: float = 1.5
    min_points: int = 5
    full_coverage: float = 0.6
    radius_tolerance: float = 0.25


@dataclass(frozen=True)
class CameraFix:
    """A position from one LED.

    Attributes
    ----------
    base_xyz : ndarray of shape (3,)
        Robot base (base_link origin), world frame, metres.
    camera_xyz : ndarray of shape (3,)
        Camera optical centre, world frame, metres.
    n_points, n_inliers : int
        Outline points offered and kept by the fit.
    coverage : float
        Fraction of the circle's sectors holding inliers.
    radius_ratio : float
        Fitted radius / expected radius (1.0 when the known radius was used).
    """

    base_xyz: np.ndarray
    camera_xyz: np.ndarray
    n_points: int
    n_inliers: int
    coverage: float
    radius_ratio: float


def rectify(uv: np.ndarray, cam: CameraModel, R_wb: np.ndarray) -> np.ndarray:
    """World-aligned rectified coordinates ``m = (d_x, d_y) / d_z`` (N, 2) of pixels (N, 2).

    Rays pointing below the horizon (d_z <= 0.05) give NaN.
    """
    xn = cam.undistort(uv)
    d = np.column_stack([xn, np.ones(len(xn))]) @ (R_wb @ cam.mount_R).T
    with np.errstate(divide="ignore", invalid="ignore"):
        m = d[:, :2] / d[:, 2:3]
    m[d[:, 2] <= 0.05] = np.nan
    return m


def _fit(pts: np.ndarray, radius: float | None, fit: str) -> Circle:
    if fit == "ellipse" and radius is None:
        e = conic_geometry(fit_ellipse_direct(pts))
        return Circle(e.cx, e.cy, 0.5 * float(np.sqrt(e.major * e.minor)))
    return fit_circle(pts, radius=radius)


def locate_camera(uv: np.ndarray, keep: np.ndarray, cam: CameraModel, led: Led, R_wb: np.ndarray,
                  rng: np.random.Generator, params: PoseParams = PoseParams()) -> CameraFix | None:
    """Camera and robot base position from an LED outline.

    Parameters
    ----------
    uv : ndarray of shape (N, 2)
        Outline points, frame pixels (distorted).
    keep : ndarray of shape (N,), bool
        Points that may be on the LED's edge (:func:`~mapcal.vlp.detect.edge_points`).
    cam : CameraModel
    led : Led
    R_wb : ndarray of shape (3, 3)
        base_link -> world rotation (tilt and yaw), at the LED's exposure time.
    rng : numpy.random.Generator
        For RANSAC.
    params : PoseParams

    Returns
    -------
    CameraFix or None
        None when too few edge points remain or the fit fails its checks.
    """
    if params.method not in METHODS or params.fit not in FITS:
        raise InputError(f"pose method must be one of {METHODS} and fit one of {FITS}")
    m = rectify(uv[keep], cam, R_wb)
    m = m[np.all(np.isfinite(m), axis=1)]
    if len(m) < max(5, params.min_points):
        return None
    mount_w = R_wb @ cam.mount_xyz
    h_known = float(led.world[2] - mount_w[2])
    if h_known <= 0.05:
        return None
    r_known = 0.5 * led.diameter_m / h_known
    thr = params.inlier_px / cam.focal_px
    inl = ransac_circle(m, thr, rng, radius=r_known)
    if inl.sum() < max(5, params.min_points):
        return None
    pts = m[inl]
    try:
        circle = fit_circle(pts, radius=r_known)
        coverage = arc_coverage(pts, circle.cx, circle.cy)
        free = params.method == "range" or coverage >= params.full_coverage
        if free:
            circle = _fit(pts, None, params.fit)
    except InputError:
        return None
    ratio = circle.r / r_known
    if abs(ratio - 1.0) > params.radius_tolerance:
        return None
    if np.sqrt(np.mean(circle.residuals(pts) ** 2)) > 2 * thr:
        return None
    h = h_known if params.method == "plane" else 0.5 * led.diameter_m / circle.r
    cam_xyz = np.array([led.world[0] - h * circle.cx, led.world[1] - h * circle.cy,
                        led.world[2] - h])
    return CameraFix(cam_xyz - mount_w, cam_xyz, int(len(m)), int(inl.sum()), coverage,
                     float(ratio) if free else 1.0)
