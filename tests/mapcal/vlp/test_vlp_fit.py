"""Ellipse and circle fits against constructed truth; rotations against scipy."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from mapcal.errors import InputError
from mapcal.vlp.camera import rpy_matrix
from mapcal.vlp.fit import arc_coverage, conic_geometry, fit_circle, fit_ellipse_direct, ransac_circle


def _ellipse_points(cx: float, cy: float, a: float, b: float, ang: float, t: np.ndarray) -> np.ndarray:
    x, y = a * np.cos(t), b * np.sin(t)
    c, s = math.cos(ang), math.sin(ang)
    return np.column_stack([cx + c * x - s * y, cy + s * x + c * y])


@settings(max_examples=50, deadline=None, derandomize=True)
@given(cx=st.floats(-500, 500), cy=st.floats(-500, 500), a=st.floats(5, 200),
       ratio=st.floats(0.3, 0.95), ang=st.floats(-1.5, 1.5), start=st.floats(0, 6.28),
       span=st.floats(2.5, 6.28))
def test_direct_ellipse_fit_recovers_the_ellipse(cx: float, cy: float, a: float, ratio: float,
                                                 ang: float, start: float, span: float) -> None:
    t = np.linspace(start, start + span, 40)
    pts = _ellipse_points(cx, cy, a, a * ratio, ang, t)
    e = conic_geometry(fit_ellipse_direct(pts))
    assert e.cx == pytest.approx(cx, abs=1e-6 * max(a, 1) + 1e-6)
    assert e.cy == pytest.approx(cy, abs=1e-6 * max(a, 1) + 1e-6)
    assert e.major == pytest.approx(2 * a, rel=1e-6)
    assert e.minor == pytest.approx(2 * a * ratio, rel=1e-6)
    d = (e.angle - ang) % math.pi
    assert min(d, math.pi - d) < 1e-5


def test_conic_geometry_matches_the_corrected_thesis_formulas() -> None:
    # eq. 3-9 form: A x^2 + 2B xy + C y^2 + 2D x + 2E y - 1 = 0
    pts = _ellipse_points(3.0, -2.0, 4.0, 1.5, 0.4, np.linspace(0, 6, 30))
    conic = fit_ellipse_direct(pts)
    k = -conic[5]
    A, B, C, D, E = conic[0] / k, conic[1] / (2 * k), conic[2] / k, conic[3] / (2 * k), conic[4] / (2 * k)
    x0 = (B * E - C * D) / (A * C - B * B)          # eq. 3-10
    y0 = (B * D - A * E) / (A * C - B * B)          # eq. 3-11
    num = 2 * (A * x0 ** 2 + C * y0 ** 2 + 2 * B * x0 * y0 + 1)   # "+ 1", printed "- 1"
    root = math.sqrt((A - C) ** 2 + 4 * B ** 2)
    assert A + C < 0          # origin outside the ellipse: negative definite, printed signs hold
    a = 2 * math.sqrt(num / (A + C + root))         # eq. 3-12, numerator corrected
    b = 2 * math.sqrt(num / (A + C - root))         # eq. 3-13
    e = conic_geometry(conic)
    assert (x0, y0) == pytest.approx((3.0, -2.0), abs=1e-9)
    assert (e.major, e.minor) == pytest.approx((a, b), rel=1e-9)
    assert (a, b) == pytest.approx((8.0, 3.0), rel=1e-9)


def test_ellipse_fit_needs_five_points() -> None:
    with pytest.raises(InputError, match="at least 5"):
        fit_ellipse_direct(np.zeros((4, 2)))


def test_fixed_radius_circle_on_a_short_noisy_arc_beats_the_free_fit() -> None:
    rng = np.random.default_rng(4)
    t = np.linspace(0.0, 1.2, 40)                     # 69 degrees of arc
    pts = np.column_stack([10 + 50 * np.cos(t), 20 + 50 * np.sin(t)]) + rng.normal(0, 0.5, (40, 2))
    fixed = fit_circle(pts, radius=50.0)
    free = fit_circle(pts)
    err_fixed = math.hypot(fixed.cx - 10, fixed.cy - 20)
    err_free = math.hypot(free.cx - 10, free.cy - 20)
    assert err_fixed < 0.5 and err_fixed < err_free


def test_ransac_rejects_a_straight_occluder_edge() -> None:
    t = np.linspace(-2.0, 2.0, 60)
    arc = np.column_stack([50 * np.cos(t), 50 * np.sin(t)])
    chord = np.column_stack([np.full(30, 50 * math.cos(2.0)), np.linspace(-40, 40, 30)])
    pts = np.vstack([arc, chord])
    inl = ransac_circle(pts, 1.0, np.random.default_rng(0))
    assert inl[:60].all() and not inl[60:].any()
    c = fit_circle(pts[inl])
    assert (c.cx, c.cy, c.r) == pytest.approx((0.0, 0.0, 50.0), abs=1e-6)
    assert arc_coverage(pts[inl], c.cx, c.cy) == pytest.approx(0.64, abs=0.03)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(r=st.floats(-3.1, 3.1), p=st.floats(-1.5, 1.5), y=st.floats(-3.1, 3.1))
def test_rpy_matrix_is_ros_fixed_axis_order(r: float, p: float, y: float) -> None:
    ref = Rotation.from_euler("xyz", [r, p, y]).as_matrix()     # extrinsic x, then y, then z
    assert np.allclose(rpy_matrix(r, p, y), ref, atol=1e-12)


def test_default_mount_axes() -> None:
    R = rpy_matrix(0.0, 0.0, math.pi / 2)
    assert np.allclose(R @ [0, 0, 1], [0, 0, 1])    # optical z = base +z
    assert np.allclose(R @ [1, 0, 0], [0, 1, 0])    # optical x = base +y
    assert np.allclose(R @ [0, 1, 0], [-1, 0, 0])   # optical y = base -x (image top = front)
