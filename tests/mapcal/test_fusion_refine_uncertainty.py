"""The fused map, the wall refinement and the per-label uncertainty, against known truth."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from mapcal.calibrate import CalibrationOptions, calibrate
from mapcal.fusion import fuse_maps, plan_drawings, seen_clear
from mapcal.refine import plan_wall_points, refine_on_walls
from mapcal.semantic.labels import Label, load_labels, save_labels
from mapcal.transform import AxisScaleTransform, SimilarityTransform, apply

from .room_plans import rooms

sys.path.insert(0, str(Path(__file__).parent))
from test_calibrate import scenario, world_to_layout

FREE, OCC, UNK = 254, 0, 205


# --------------------------------------------------------------------------- fused map
def test_fused_map_is_the_union_of_obstacles_and_free_where_either_knows():
    plan = np.full((40, 40), FREE, np.uint8)
    plan[:, 20] = OCC                              # a plan wall
    plan[:, 35:] = UNK                             # outside the plan
    sensor = np.full((40, 40), UNK, np.uint8)
    sensor[5:35, 5:39] = FREE
    sensor[10:12, 8:12] = OCC                      # a chair only the robot saw
    sensor[5:35, 20] = OCC
    fused, summary = fuse_maps(plan, sensor, 0.05)
    assert (fused[plan == OCC] == OCC).all() and (fused[10:12, 8:12] == OCC).all()
    assert (fused[6, 36] == FREE) and (fused[38, 38] == UNK)      # sensor free beyond the plan
    assert summary.sensor_only_cells == 8 and summary.both_cells == 30
    assert summary.plan_obstacle_cells == 40


def test_small_unsupported_drawings_on_seen_floor_are_left_out_walls_stay():
    plan = np.full((80, 80), FREE, np.uint8)
    plan[:, 40] = OCC                                            # a wall the sensor sees
    cv2.putText(plan, "R1", (10, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.5, OCC, 1)   # room text
    sensor = np.full((80, 80), FREE, np.uint8)
    sensor[:, 40] = OCC
    text = (plan == OCC) & (np.arange(80)[None, :] < 35)
    mask, pieces = plan_drawings(plan, sensor, 0.05)
    assert pieces >= 1 and np.array_equal(mask, text)
    fused, summary = fuse_maps(plan, sensor, 0.05)
    assert (fused[text] == FREE).all() and (fused[:, 40] == OCC).all()
    assert summary.dropped_cells == int(text.sum())
    # the same text over unexplored space stays (the sensor cannot judge it)
    sensor[:, :35] = UNK
    fused, summary = fuse_maps(plan, sensor, 0.05)
    assert (fused[text] == OCC).all() and summary.dropped_cells == 0


def test_a_door_arc_across_a_doorway_the_robot_drove_through_is_cleared():
    plan = np.full((100, 100), FREE, np.uint8)
    plan[50, :40] = OCC
    plan[50, 60:] = OCC                                          # wall with a 1 m doorway
    cv2.ellipse(plan, (40, 50), (20, 20), 0, 0, 90, OCC, 1)      # the door's swing arc
    sensor = plan.copy()
    sensor[sensor == OCC] = FREE
    sensor[50, :40] = OCC
    sensor[50, 60:] = OCC                                        # the robot saw the wall only
    clear = seen_clear(plan, sensor, 0.05)
    assert clear.any() and not clear[50].any()                   # wall cells never cleared
    fused, _ = fuse_maps(plan, sensor, 0.05)
    free = (fused == FREE).astype(np.uint8)
    _, comp = cv2.connectedComponents(free, connectivity=4)
    assert comp[20, 50] == comp[80, 50]                          # through the doorway


# --------------------------------------------------------------------------- wall refinement


def test_wall_refinement_recovers_a_biased_landmark_fit_within_the_key_point_noise():
    plan = rooms(corridor_wall=False)
    truth = AxisScaleTransform(scales=(0.5, 0.55), rotation=0.3, translation=(60.0, 20.0))
    sensor_img = cv2.warpAffine(plan, truth.params[:2], (300, 300), flags=cv2.INTER_NEAREST,
                                borderValue=UNK)
    kp = np.array([[60.0, 60.0], [340.0, 80.0], [200.0, 330.0]])
    sigma = np.full(3, 4.0)                                      # sensor px
    noisy = apply(truth.params, kp) + np.array([[3.0, -2.0], [-3.5, 2.5], [2.0, 3.0]])
    fit = AxisScaleTransform.from_estimate(kp, noisy)
    ref = refine_on_walls(plan_wall_points(plan, 0.65, 0.196), sensor_img, 0.65, 0.196, False,
                          0.05, fit, False, kp, noisy, sigma)
    probe = np.random.default_rng(0).uniform(30, 370, (200, 2))
    before = np.median(fit.residuals(probe, apply(truth.params, probe)))
    after = np.median(ref.transform.residuals(probe, apply(truth.params, probe)))
    assert ref.applied and ref.misfit_after_m < ref.misfit_before_m
    assert after < 0.5 * before
    assert max(ref.keypoint_shift_m) <= 2.5 * 4.0 * 0.05


def test_wall_refinement_is_refused_when_it_would_move_precise_key_points():
    plan = rooms(corridor_wall=False)
    truth = SimilarityTransform(scale=0.5, rotation=0.0, translation=(40.0, 40.0))
    sensor_img = cv2.warpAffine(plan, truth.params[:2], (300, 300), flags=cv2.INTER_NEAREST,
                                borderValue=UNK)
    kp = np.array([[60.0, 60.0], [340.0, 80.0], [200.0, 330.0]])
    wrong = apply(truth.params, kp) + [6.0, 0.0]       # key points "precisely" 6 px off
    fit = SimilarityTransform.from_estimate(kp, wrong)
    ref = refine_on_walls(plan_wall_points(plan, 0.65, 0.196), sensor_img, 0.65, 0.196, False,
                          0.05, fit, True, kp, wrong, np.full(3, 0.3))
    assert not ref.applied and ref.transform is fit
    assert math.isfinite(ref.misfit_before_m)


# --------------------------------------------------------------------------- uncertainty
def test_r95_is_honest_on_scenarios_with_ground_truth():
    hits, errors, radii = [], [], []
    for seed in range(12):
        layout, sensor, vlp, slam = scenario(n=4, seed=seed, noise=0.03)
        cal = calibrate(layout, sensor, vlp, slam, CalibrationOptions(make_maps=False))
        pts = np.random.default_rng(100 + seed).uniform([0, 0], [20, 15], (30, 2))
        uv = world_to_layout(pts, 0.03, 0.033)
        unc = cal.label_uncertainty(uv)
        assert unc is not None and unc.cov.shape == (30, 2, 2)
        assert np.allclose(unc.cov, np.transpose(unc.cov, (0, 2, 1)))
        err = np.hypot(*(apply(cal.layout_to_map, uv) - pts).T)
        hits.append(err <= unc.r95_m)
        errors.append(err)
        radii.append(unc.r95_m)
    coverage = float(np.mean(np.concatenate(hits)))
    ratio = float(np.median(np.concatenate(radii)) / np.median(np.concatenate(errors)))
    assert 0.80 <= coverage <= 0.995
    assert ratio <= 4.0


def test_labels_yaml_carries_cov_and_r95(tmp_path):
    lab = Label("D49", "Johnny's cubicle", 1.0, 2.0, 0.5, ("johnny",),
                cov=((0.0004, 0.0001), (0.0001, 0.0009)), r95_m=0.07)
    save_labels([lab], tmp_path / "labels.yaml")
    text = (tmp_path / "labels.yaml").read_text()
    assert "cov:" in text and "r95_m: 0.07" in text
    assert load_labels(tmp_path / "labels.yaml") == [lab]


@pytest.mark.parametrize("bad", ["cov: [[1, 2]]", "r95_m: -1"])
def test_bad_cov_or_r95_is_an_input_error(tmp_path, bad):
    from mapcal.errors import InputError

    (tmp_path / "labels.yaml").write_text(f"frame: map\nlabels:\n- id: A\n  pose: [0, 0]\n  {bad}\n")
    with pytest.raises(InputError, match="cov|r95_m"):
        load_labels(tmp_path / "labels.yaml")
