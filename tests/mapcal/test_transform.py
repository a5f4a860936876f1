"""Transforms and estimators: helpers, every model's shared properties, thesis invariants, RANSAC."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mapcal.errors import CalibrationError, DegenerateGeometryError
from mapcal.robust import leave_one_out, ransac
from mapcal.transform import (
    AffineTransform,
    AxisScaleTransform,
    SimilarityTransform,
    ThesisTransform,
    apply,
    circular_mean,
    compose,
    rotation,
    rotation_about,
    scaling,
    se2_from_matrix,
    se2_matrix,
    translation,
    wrap_angle,
)

ESTIMATORS = [SimilarityTransform, AxisScaleTransform, ThesisTransform]
SPREAD = np.array([[10.0, 20.0], [400.0, 35.0], [60.0, 300.0], [350.0, 280.0], [200.0, 150.0]])


def _truth(cls: type, rng: np.random.Generator) -> AffineTransform:
    theta = rng.uniform(-math.pi, math.pi)
    t = rng.uniform(-100, 100, 2)
    if cls is AxisScaleTransform:
        return AxisScaleTransform(scales=rng.uniform(0.3, 3.0, 2), rotation=theta, translation=t)
    return SimilarityTransform(scale=rng.uniform(0.3, 3.0), rotation=theta, translation=t)


# --------------------------------------------------------------------------- helpers


def test_helpers_compose_in_matrix_order():
    p = np.array([[1.0, 0.0]])
    m = compose(translation(5, 0), rotation(math.pi / 2), scaling(2))
    assert np.allclose(apply(m, p), [[5.0, 2.0]])
    assert np.allclose(apply(rotation_about(math.pi, (1, 1)), [[2.0, 1.0]]), [[0.0, 1.0]])
    pose = (1.5, -2.0, 2.9)
    assert np.allclose(se2_from_matrix(se2_matrix(*pose)), pose)


def test_circular_mean_across_pi():
    a = np.radians([179.0, -179.0, 178.0])
    assert abs(wrap_angle(circular_mean(a) - math.pi)) < math.radians(1.0)
    assert abs(np.mean(a) - math.pi) > 2.0          # why a plain mean is wrong
    with pytest.raises(DegenerateGeometryError):
        circular_mean(np.array([0.0, math.pi]))


# --------------------------------------------------------------------------- every model


@pytest.mark.parametrize("cls", ESTIMATORS)
def test_identity_and_exact_fit_of_identity(cls):
    ident = cls.identity()
    assert np.allclose(ident(SPREAD), SPREAD)
    fit = cls.from_estimate(SPREAD, SPREAD)
    assert np.allclose(fit.params, np.eye(3), atol=1e-9)
    assert np.allclose(fit.residuals(SPREAD, SPREAD), 0.0, atol=1e-9)


@pytest.mark.parametrize("cls", ESTIMATORS)
@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_inverse_round_trip_and_recovery(cls, seed):
    rng = np.random.default_rng(seed)
    truth = _truth(cls, rng)
    dst = truth(SPREAD)
    fit = cls.from_estimate(SPREAD, dst)
    assert np.allclose(fit.params, truth.params, atol=1e-7 * (1 + np.abs(truth.params).max()))
    assert np.allclose(fit.inverse(fit(SPREAD)), SPREAD, atol=1e-6)
    assert np.allclose(compose(fit.inverse.params, fit.params), np.eye(3), atol=1e-9)


@pytest.mark.parametrize("cls", ESTIMATORS)
def test_degenerate_inputs_raise_naming_landmarks(cls):
    with pytest.raises(DegenerateGeometryError, match="at least"):
        cls.from_estimate(SPREAD[:1], SPREAD[:1], names=["7"])
    same = np.repeat(SPREAD[:1], 3, axis=0)
    with pytest.raises(DegenerateGeometryError, match="A, B, C"):
        cls.from_estimate(same, SPREAD[:3], names=["A", "B", "C"])
    with pytest.raises(DegenerateGeometryError):
        cls.from_estimate(SPREAD[:3], np.full((3, 2), np.nan))


def test_axis_scale_refuses_collinear_and_unspanned_axes():
    line = np.array([[0.0, 0.0], [10.0, 10.0], [20.0, 20.0], [35.0, 35.0]])
    with pytest.raises(DegenerateGeometryError, match="collinear"):
        AxisScaleTransform.from_estimate(line, line * 2)
    flat = np.array([[0.0, 0.0], [100.0, 0.0], [50.0, 0.5]])
    with pytest.raises(DegenerateGeometryError, match="y axis"):
        AxisScaleTransform.from_estimate(flat, flat, names=["1", "2", "3"])


def test_similarity_rejects_mirror_images():
    mirrored = SPREAD * [1.0, -1.0]
    fit = SimilarityTransform.from_estimate(SPREAD, mirrored)   # best proper fit, not a reflection
    assert np.linalg.det(fit.params[:2, :2]) > 0
    assert fit.residuals(SPREAD, mirrored).max() > 10


# --------------------------------------------------------------------------- thesis invariants


@settings(max_examples=60, deadline=None)
@given(angle=st.one_of(st.floats(-math.pi, math.pi), st.sampled_from(
    [math.pi - 1e-6, -math.pi + 1e-6, math.pi - 0.01, -math.pi + 0.01])),
    scale=st.floats(0.2, 5.0), seed=st.integers(0, 10_000))
def test_thesis_orientation_and_scale_invariants(angle, scale, seed):
    rng = np.random.default_rng(seed)
    layout = rng.uniform(0, 500, (3, 2))
    if np.hypot(*(layout[1] - layout[0])) < 20 or np.hypot(*(layout[2] - layout[0])) < 20:
        layout[1] += 50.0
        layout[2] -= [0.0, 60.0]
    sensor = SimilarityTransform(scale=scale, rotation=angle, translation=(7.0, -3.0))(layout)
    fit = ThesisTransform.from_estimate(layout, sensor, isotropic=True)
    # after rotating the sensor map by φ the key-point lines point the same way on both maps
    rotated = apply(rotation(fit.sensor_rotation), sensor)
    for i, j in ((0, 1), (0, 2), (1, 2)):
        dl, ds = layout[j] - layout[i], rotated[j] - rotated[i]
        cross = (dl[0] * ds[1] - dl[1] * ds[0]) / (np.hypot(*dl) * np.hypot(*ds))
        assert abs(cross) < 1e-6 and dl @ ds > 0
        # after scaling the layout, key-point distances agree
        assert math.isclose(np.hypot(*(dl * fit.scales)), np.hypot(*ds), rel_tol=1e-6)
    assert np.allclose(fit(layout), sensor, atol=1e-6)


def test_thesis_per_axis_scale_is_weighted_and_refuses_unspanned_axis():
    layout = np.array([[0.0, 0.0], [200.0, 0.0]])
    sensor = layout * [1.5, 1.0]
    fit = ThesisTransform.from_estimate(layout, sensor, isotropic=True)
    assert math.isclose(fit.scales[0], 1.5)
    with pytest.raises(DegenerateGeometryError, match="v axis"):
        ThesisTransform.from_estimate(layout, sensor, names=["1", "2"])
    rect = np.array([[0.0, 0.0], [200.0, 0.0], [0.0, 100.0], [200.0, 100.0]])
    fit = ThesisTransform.from_estimate(rect, rect * [1.5, 0.8])   # diagonals' angle errors cancel
    assert np.allclose(fit.scales, [1.5, 0.8]) and abs(fit.sensor_rotation) < 1e-12
    three = rect[:3]
    biased = ThesisTransform.from_estimate(three, three * [1.5, 0.8])
    exact = AxisScaleTransform.from_estimate(three, three * [1.5, 0.8])
    assert abs(biased.sensor_rotation) > 0.01                       # the thesis' angle bias
    assert np.allclose(exact.scales, [1.5, 0.8]) and abs(exact.rotation) < 1e-12


# --------------------------------------------------------------------------- robust fitting


@pytest.mark.parametrize("cls", [SimilarityTransform, AxisScaleTransform])
def test_ransac_rejects_an_outlier(cls):
    rng = np.random.default_rng(3)
    src = np.vstack([SPREAD, [[420.0, 300.0], [30.0, 180.0]]])
    truth = _truth(cls, rng)
    dst = truth(src) + rng.normal(0, 0.01, src.shape)
    dst[2] += [40.0, -25.0]
    model, inliers = ransac((src, dst), cls, cls.min_samples, residual_threshold=0.5, rng=0)
    assert inliers.tolist() == [k != 2 for k in range(len(src))]
    assert np.allclose(model(src[inliers]), dst[inliers], atol=0.1)


def test_ransac_without_consensus_raises_and_checks_arguments():
    rng = np.random.default_rng(0)
    src, dst = rng.uniform(0, 100, (5, 2)), rng.uniform(0, 100, (5, 2))
    with pytest.raises(CalibrationError, match="consensus"):
        ransac((src, dst), AxisScaleTransform, 3, residual_threshold=1e-6)
    with pytest.raises(ValueError, match="residual_threshold"):
        ransac((src, dst), SimilarityTransform, 2, residual_threshold=0)
    with pytest.raises(ValueError, match="min_samples"):
        ransac((src, dst), AxisScaleTransform, 2, residual_threshold=1)


def test_leave_one_out_measures_held_out_error():
    truth = SimilarityTransform(scale=2.0, rotation=1.0, translation=(3, 4))
    dst = truth(SPREAD)
    dst[4] += [5.0, 0.0]
    loo = leave_one_out(SimilarityTransform, SPREAD, dst)
    assert loo[4] is not None and math.isclose(loo[4], 5.0, rel_tol=1e-6)
    assert all(v is not None and v < 5.0 for v in loo[:4])
    assert leave_one_out(AxisScaleTransform, SPREAD[:3], dst[:3]) == (None, None, None)
