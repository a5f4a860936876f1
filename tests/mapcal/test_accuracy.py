"""Accuracy against ground truth: synthetic scenarios (mapcal.synth) and real Halmstad correspondences."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mapcal.calibrate import CalibrationOptions, calibrate
from mapcal.gridmap import load_map, load_yaml_mapping
from mapcal.keypoints import read_slam_poses, read_vlp_csv
from mapcal.layout import load_layout
from mapcal.model_choice import choose_model
from mapcal.synth import SynthParams, generate, write_scenario
from mapcal.transform import AxisScaleTransform, SimilarityTransform, apply, se2_matrix


def _errors(folder, method):
    truth = load_yaml_mapping(folder / "ground_truth.yaml")
    cal = calibrate(load_layout(folder / "layout.yaml"), load_map(folder / "sensor_map.yaml"),
                    read_vlp_csv(folder / "vlp.csv"), read_slam_poses(folder / "slam.tum"),
                    CalibrationOptions(method=method, make_maps=False,
                                       time_offset=float(truth["time_offset"])))
    pts = list(truth["labels"].values()) + list(truth["corners"])
    px = np.array([p["layout_px"] for p in pts], dtype=float)
    world = np.array([p["world"] for p in pts], dtype=float)
    w2s = truth["world_to_slam"]
    chain = cal.slam_to_map_matrix() @ se2_matrix(w2s["x"], w2s["y"], w2s["yaw"])
    return cal, np.hypot(*(apply(cal.layout_to_map, px) - world).T), chain


@pytest.mark.parametrize(("seed", "kind"), [(21, "floormap"), (22, "blueprint")])
def test_three_landmarks_meet_the_accuracy_target(tmp_path, seed, kind):
    write_scenario(generate(SynthParams(seed=seed, landmarks=3, layout_kind=kind)), tmp_path)
    cal, err, chain = _errors(tmp_path, "lsq")
    assert np.median(err) <= 0.05 and np.percentile(err, 95) <= 0.15
    assert np.allclose(chain, np.eye(3), atol=0.05)      # SLAM frame placed in the world frame
    _, thesis_err, _ = _errors(tmp_path, "thesis")
    assert np.median(thesis_err) < 0.5                   # baseline, reported beside lsq
    if kind == "floormap" and cal.model == "axis-scale":
        assert np.median(err) <= np.median(thesis_err) + 1e-3


def test_two_landmarks_on_a_stretched_plan_use_the_walls_for_the_aspect_ratio(tmp_path):
    write_scenario(generate(SynthParams(seed=4, landmarks=2, layout_kind="floormap")), tmp_path)
    cal, err, _ = _errors(tmp_path, "lsq")
    assert cal.model == "axis-scale" and "aspect ratio" in cal.model_reason
    assert np.median(err) <= 0.10
    truth = load_yaml_mapping(tmp_path / "ground_truth.yaml")
    plain = calibrate(load_layout(tmp_path / "layout.yaml"), load_map(tmp_path / "sensor_map.yaml"),
                      read_vlp_csv(tmp_path / "vlp.csv"), read_slam_poses(tmp_path / "slam.tum"),
                      CalibrationOptions(make_maps=False, map_aspect=False,
                                         time_offset=float(truth["time_offset"])))
    assert plain.model == "similarity"
    px = np.array([p["layout_px"] for p in truth["corners"]], dtype=float)
    world = np.array([p["world"] for p in truth["corners"]], dtype=float)
    assert np.median(np.hypot(*(apply(plain.layout_to_map, px) - world).T)) > 2 * np.median(err)


@pytest.fixture(scope="module")
def halmstad(shared_dir):
    path = shared_dir / "data" / "alignment" / "halmstad-robot-maps" / "derived" / \
        "sensor_to_layout_correspondences.json"
    if not path.is_file():
        pytest.skip(f"{path} absent")
    return json.loads(path.read_text())["pairs"]


def test_halmstad_held_out_error_near_annotation_noise(halmstad):
    rng = np.random.default_rng(0)
    ratios, auto_vs_sim = [], []
    for name in ("E5_01->E5_layout", "F5_03->F5_layout", "HIH_02->HIH_layout", "KPT4A_01->KPT4A_layout"):
        pair = halmstad[name]
        layout = np.asarray(pair["layout_col_row"], dtype=float)
        sensor = np.asarray(pair["sensor_col_row"], dtype=float)
        for _ in range(5):
            pick = rng.choice(len(layout), size=6, replace=False)
            held = np.setdiff1d(np.arange(len(layout)), pick)
            sim = SimilarityTransform.from_estimate(layout[pick], sensor[pick])
            model = choose_model(layout[pick], sensor[pick], [str(i) for i in pick], 10.0)[0]
            auto = (AxisScaleTransform if model == "axis-scale" else SimilarityTransform) \
                .from_estimate(layout[pick], sensor[pick])
            e_sim = np.median(sim.residuals(layout[held], sensor[held]))
            ratios.append(e_sim / pair["similarity_fit_rms_px"])
            auto_vs_sim.append(np.median(auto.residuals(layout[held], sensor[held])) / e_sim)
    assert np.median(ratios) < 2.0              # six landmarks: held-out error ~ annotation noise
    assert np.median(auto_vs_sim) <= 1.02       # auto does not overfit unstretched plans
