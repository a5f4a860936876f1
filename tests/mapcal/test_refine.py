"""Wall refinement (mapcal.refine) against synthetic ground truth: what it keeps, what it refuses."""

from __future__ import annotations

import cv2
import numpy as np

from mapcal.refine import (
    SmoothTransform,
    _refine_rigid,
    plan_wall_points,
    refine_on_walls,
)
from mapcal.transform import SimilarityTransform, apply

from .room_plans import rooms

FREE, OCC, UNK = 254, 0, 205
KP = np.array([[60.0, 60.0], [340.0, 80.0], [200.0, 330.0]])      # key points, layout px


def _probe_error(placed, truth: SimilarityTransform | SmoothTransform) -> float:
    """Median distance, sensor px, between a placement and the truth over the plan."""
    probe = np.random.default_rng(0).uniform(30, 370, (300, 2))
    return float(np.median(placed.residuals(probe, truth(probe))))


def test_anti_aliased_walls_keep_their_faces():
    # a 2-px black wall with a gray (unknown) anti-aliasing pixel on each side: the wall
    # faces are two pixels from the free floor (the Halmstad apartment plans' outer walls)
    img = np.full((120, 120), 128, np.uint8)
    img[20:100, 20:100] = 255
    for a, b in ((19, 22), (97, 100)):
        img[a:b, 19:101] = 110
        img[19:101, a:b] = 110
        img[a + 1:b - 1, 20:100] = 0
        img[20:100, a + 1:b - 1] = 0
    pts = plan_wall_points(img, 0.65, 0.196)
    for axis, at in ((0, 20.5), (0, 98.5), (1, 20.5), (1, 98.5)):      # all four walls found
        assert np.sum(np.abs(pts[:, axis] - at) <= 1.0) >= 60


def test_a_refinement_that_would_hurt_is_refused():
    # shelves stand 12 plan px inside the west and north walls and hide them from the lidar:
    # laying the plan's walls on what the robot saw pulls the fit off the precise key points
    plan = rooms()
    world = plan.copy()
    cv2.rectangle(world, (18, 18), (382, 23), UNK, -1)
    cv2.rectangle(world, (18, 18), (23, 382), UNK, -1)
    cv2.rectangle(world, (30, 36), (40, 376), OCC, -1)
    cv2.rectangle(world, (36, 30), (376, 40), OCC, -1)
    truth = SimilarityTransform(scale=0.5, rotation=0.3, translation=(60.0, 20.0))
    sensor = cv2.warpAffine(world, truth.params[:2], (300, 300), flags=cv2.INTER_NEAREST,
                            borderValue=UNK)
    marked = truth(KP) + np.array([[0.5, -0.4], [-0.3, 0.5], [0.4, 0.3]])
    fit = SimilarityTransform.from_estimate(KP, marked)
    sigma = np.full(3, 0.8)
    walls = plan_wall_points(plan, 0.65, 0.196)
    _, problem = _refine_rigid(walls, sensor, 0.65, 0.196, False, 0.05, fit, True, KP, marked,
                               sigma)
    assert problem is not None
    raw = SimilarityTransform(problem.solve(fit, KP, marked, sigma))
    assert _probe_error(raw, truth) > 3.0 * _probe_error(fit, truth)     # it would hurt
    ref = refine_on_walls(walls, sensor, 0.65, 0.196, False, 0.05, fit, True, KP, marked, sigma)
    assert not ref.applied and ref.transform is fit
    assert "key point" in ref.reason


def _bent_scenario(coeffs: np.ndarray) -> tuple[np.ndarray, np.ndarray, SmoothTransform]:
    plan = rooms()
    affine = SimilarityTransform(scale=0.6, rotation=0.2, translation=(60.0, 20.0))
    truth = SmoothTransform(affine.params, np.array([200.0, 200.0]), 180.0, coeffs)
    vv, uu = np.mgrid[0:360, 0:360].astype(float)
    src = truth.inverse_points(np.column_stack([uu.ravel(), vv.ravel()])).astype(np.float32)
    sensor = cv2.remap(plan, src[:, 0].reshape(360, 360), src[:, 1].reshape(360, 360),
                       cv2.INTER_NEAREST, borderValue=UNK)
    return plan, sensor, truth


def test_a_smooth_correction_the_walls_support_recovers_a_bent_plan():
    bend = np.array([[6.0, -3.0], [4.0, 5.0], [-5.0, 6.0]])          # sensor px at the corners
    plan, sensor, truth = _bent_scenario(bend)
    marked = truth(KP) + np.array([[1.5, -1.0], [-1.2, 1.4], [1.0, 1.3]])
    fit = SimilarityTransform.from_estimate(KP, marked)
    ref = refine_on_walls(plan_wall_points(plan, 0.65, 0.196), sensor, 0.65, 0.196, False, 0.05,
                          fit, True, KP, marked, np.full(3, 2.0), smooth=True)
    assert ref.smooth is not None, ref.smooth_reason
    assert _probe_error(ref.smooth, truth) < 0.35 * _probe_error(ref.transform, truth)
    assert np.allclose(ref.smooth.inverse_points(ref.smooth(KP)), KP, atol=0.05)


def test_a_smooth_correction_is_not_kept_on_a_rigid_plan():
    plan, sensor, truth = _bent_scenario(np.zeros((3, 2)))
    marked = truth(KP) + np.array([[1.5, -1.0], [-1.2, 1.4], [1.0, 1.3]])
    fit = SimilarityTransform.from_estimate(KP, marked)
    ref = refine_on_walls(plan_wall_points(plan, 0.65, 0.196), sensor, 0.65, 0.196, False, 0.05,
                          fit, True, KP, marked, np.full(3, 2.0), smooth=True)
    assert ref.smooth is None and "held-out walls" in ref.smooth_reason
    assert _probe_error(ref.transform, truth) <= _probe_error(fit, truth) + 0.1


def test_the_smooth_transform_inverts_its_points():
    t = SmoothTransform(SimilarityTransform(scale=0.7, rotation=-0.4, translation=(5.0, 9.0)).params,
                        np.array([100.0, 80.0]), 90.0, np.array([[3.0, 1.0], [-2.0, 2.5], [1.0, -4.0]]))
    p = np.random.default_rng(1).uniform(0, 200, (50, 2))
    assert np.allclose(t.inverse_points(t(p)), p, atol=1e-3)
    assert np.allclose(apply(t.params, p) + t.displacement(p), t(p))
