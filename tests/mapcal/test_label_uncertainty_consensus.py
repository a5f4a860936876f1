"""Per-label r95 on plans a similarity cannot hold exactly, and the wrong landmark under axis-scale."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from mapcal.calibrate import CalibrationOptions, calibrate
from mapcal.robust import consensus_fit
from mapcal.transform import AxisScaleTransform, apply

sys.path.insert(0, str(Path(__file__).parent))
from test_calibrate import scenario, world_to_layout

# Key points of a generated scenario (mapcal synth, floormap, seed 1, 5 landmarks; the plan's
# axes stretched differently): layout pixels and sensor pixels. Landmark 3's mark had u and v
# swapped (the accuracy benchmark's "one wrong" row); CLEAN_3 is its true key point.
LAYOUT = np.array([[138.23, 373.09], [574.5, 111.76], [109.07, 320.3], [415.69, 373.33],
                   [68.11, 111.36]])
CLEAN_3 = np.array([316.68, 112.69])
SENSOR = np.array([[173.34, 333.72], [354.91, 69.27], [206.71, 149.36], [333.13, 247.3],
                   [62.36, 226.21]])


def _coverage(n: int, sx: float, sy: float, seeds: range) -> tuple[float, float]:
    hits, errors, radii = [], [], []
    for seed in seeds:
        cal = calibrate(*scenario(n=n, sx=sx, sy=sy, noise=0.03, seed=seed),
                        CalibrationOptions(make_maps=False))
        pts = np.random.default_rng(200 + seed).uniform([0, 0], [20, 15], (30, 2))
        uv = world_to_layout(pts, sx, sy)
        unc = cal.label_uncertainty(uv)
        assert unc is not None
        err = np.hypot(*(apply(cal.layout_to_map, uv) - pts).T)
        hits.append(err <= unc.r95_m)
        errors.append(err)
        radii.append(unc.r95_m)
    cover = float(np.mean(np.concatenate(hits)))
    return cover, float(np.median(np.concatenate(radii)) / np.median(np.concatenate(errors)))


@pytest.mark.parametrize("n", [2, 3])
def test_r95_covers_the_aspect_error_a_similarity_fit_leaves(n):
    """A plan drawn almost to scale (axes 0.6 % apart): the similarity fit's error away from the
    landmarks is the unmodelled aspect ratio, which the streams' noise does not show."""
    cover, ratio = _coverage(n, 0.03, 0.03018, range(6))
    # one aspect error for every seed: the radii hold it (or all miss it), so no upper bound
    # on the coverage here; the accuracy benchmark's rows mix aspects and give 80-99 %
    assert cover >= 0.8
    assert ratio <= 4.0


def test_a_wrong_mark_is_found_under_axis_scale_despite_a_high_leverage_landmark():
    """Landmark 5 is farther from the fit of the others (which the wrong mark bends) than the
    wrong landmark 3 is from theirs: the candidate is the one whose removal leaves the rest
    consistent."""
    fit, inliers, rejected = consensus_fit(AxisScaleTransform, LAYOUT, SENSOR, 5.0,
                                           names=list("12345"))
    assert inliers.tolist() == [True, True, False, True, True]
    assert [r.name for r in rejected] == ["3"]
    assert rejected[0].loo_residual > 100.0 and rejected[0].rms_without < 1.0
    assert float(fit.residuals(CLEAN_3[None], SENSOR[2:3])[0]) < 1.0   # the fit of the good four


def test_no_landmark_is_rejected_on_clean_stretched_scenarios():
    clean = LAYOUT.copy()
    clean[2] = CLEAN_3
    _, inliers, rejected = consensus_fit(AxisScaleTransform, clean, SENSOR, 5.0)
    assert inliers.all() and not rejected
    for seed in range(4):
        for n in (4, 5, 6):
            cal = calibrate(*scenario(n=n, seed=seed, noise=0.03), CalibrationOptions(make_maps=False))
            assert all(kp.inlier for kp in cal.keypoints), (seed, n)
            assert not any("misplaced" in w for w in cal.warnings)
