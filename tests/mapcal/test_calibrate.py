"""Calibration pipeline on small synthetic key-point scenarios with exact ground truth."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from mapcal.calibrate import CalibrationOptions, affine_of, calibrate, in_layout_spelling
from mapcal.errors import CalibrationError, DegenerateGeometryError, InputError
from mapcal.gridmap import OccupancyMap
from mapcal.keypoints import SlamTrajectory, VlpObservations
from mapcal.layout import Landmark, Layout
from mapcal.model_choice import aspect_undetermined, choose_model
from mapcal.transform import apply, se2_matrix

PLAN_H = 600
WORLD_TO_SLAM = (3.0, -2.0, 2.5)
LIGHTS = np.array([[2.0, 2.0], [17.0, 3.0], [4.0, 13.0], [16.0, 12.5], [10.0, 7.0], [6.0, 8.0]])


def world_to_layout(xy: np.ndarray, sx: float, sy: float) -> np.ndarray:
    """The plan as drawn: sx, sy metres per pixel along u and v (v down)."""
    xy = np.asarray(xy, dtype=float)
    return np.column_stack([xy[:, 0] / sx + 10.0, PLAN_H - 10.0 - xy[:, 1] / sy])


def scenario(n=3, sx=0.03, sy=0.033, noise=0.02, seed=0, with_world=True, moved_mark=None,
             lights=LIGHTS):
    """Layout, sensor map, VLP and SLAM streams of a robot circling under each light."""
    rng = np.random.default_rng(seed)
    world = lights[:n]
    marks = world_to_layout(world, sx, sy)
    if moved_mark is not None:
        marks[moved_mark] += [60.0, -40.0]
    lms = tuple(Landmark(str(i + 1), (float(marks[i, 0]), float(marks[i, 1])),
                         (float(world[i, 0]), float(world[i, 1]), 2.7) if with_world else None)
                for i in range(n))
    layout = Layout(image=np.full((PLAN_H, 800), 254, np.uint8), path=Path("mem/layout.yaml"),
                    nominal_resolution=0.03, occupied_thresh=0.65, free_thresh=0.196,
                    landmarks=lms, labels=())
    sensor = OccupancyMap(image=np.full((500, 500), 205, np.uint8), resolution=0.05,
                          origin=(-12.0, -12.0, 0.0))
    w2s = se2_matrix(*WORLD_TO_SLAM)
    block = 10.0
    ts = np.arange(0.0, block * n, 0.02)

    def robot(t):
        stop = world[np.minimum((t // block).astype(int), n - 1)]
        return stop + 0.2 * np.column_stack([np.cos(t), np.sin(t)])

    slam = SlamTrajectory(t=ts, pose=np.column_stack([apply(w2s, robot(ts)), ts * 0.1]))
    tv = np.arange(0.01, block * n - 0.05, 0.1)
    ids = np.array([str(k + 1) for k in np.minimum((tv // block).astype(int), n - 1)])
    vlp = VlpObservations(t=tv, landmark_id=ids, xy=robot(tv) + rng.normal(0, noise, (tv.size, 2)))
    return layout, sensor, vlp, slam


def world_error(cal, sx=0.03, sy=0.033):
    pts = np.random.default_rng(1).uniform([0, 0], [20, 15], (200, 2))
    return np.hypot(*(apply(cal.layout_to_map, world_to_layout(pts, sx, sy)) - pts).T)


OPTS = dict(make_maps=False)


@pytest.mark.parametrize("method", ["thesis", "lsq", "ransac"])
def test_composed_transforms_map_layout_keypoints_onto_sensor_keypoints(method):
    layout, sensor, vlp, slam = scenario(n=5, noise=0.01)
    cal = calibrate(layout, sensor, vlp, slam, CalibrationOptions(method=method, **OPTS))
    s2m = cal.slam_to_map_matrix()
    for kp in cal.keypoints:
        via_layout = apply(cal.layout_to_map, np.array([kp.layout_px]))[0]
        via_slam = apply(s2m, np.array([kp.slam_xy]))[0]
        tol = 0.03 if method != "thesis" else 0.4       # the thesis' angle step is biased on stretched plans
        assert np.hypot(*(via_layout - via_slam)) < tol
        px = cal.layout_to_sensor_px @ [*kp.layout_px, 1.0]
        assert np.hypot(*(px[:2] - kp.sensor_px)) * sensor.resolution == pytest.approx(kp.residual_m)


def test_axis_scale_plan_lands_in_the_world_frame():
    layout, sensor, vlp, slam = scenario(n=3)
    cal = calibrate(layout, sensor, vlp, slam, CalibrationOptions(**OPTS))
    assert cal.model == "axis-scale" and "differ by" in cal.model_reason
    assert np.median(world_error(cal)) < 0.02 and world_error(cal).max() < 0.06
    chain = cal.slam_to_map_matrix() @ se2_matrix(*WORLD_TO_SLAM)
    assert np.allclose(chain, np.eye(3), atol=0.01)
    assert cal.world_to_map == (0.0, 0.0, 0.0)
    assert cal.layout_scale == pytest.approx((0.03 / 0.05, 0.033 / 0.05), rel=0.01)
    sim = calibrate(layout, sensor, vlp, slam, CalibrationOptions(model="similarity", **OPTS))
    assert np.median(world_error(sim)) > 5 * np.median(world_error(cal))


def test_auto_keeps_similarity_on_unstretched_plans_and_thesis_agrees_with_lsq():
    layout, sensor, vlp, slam = scenario(n=4, sx=0.03, sy=0.03, noise=0.02)
    lsq = calibrate(layout, sensor, vlp, slam, CalibrationOptions(**OPTS))
    thesis = calibrate(layout, sensor, vlp, slam, CalibrationOptions(method="thesis", **OPTS))
    assert lsq.model == thesis.model == "similarity"
    truth_deg = math.degrees(WORLD_TO_SLAM[2])           # sensor map turned back onto the plan
    assert lsq.sensor_rotation_deg == pytest.approx(truth_deg, abs=0.2)
    assert thesis.sensor_rotation_deg == pytest.approx(truth_deg, abs=0.3)
    assert np.median(world_error(lsq, 0.03, 0.03)) < 0.02


def test_without_world_coordinates_the_map_frame_follows_the_plan():
    layout, sensor, vlp, slam = scenario(n=3, with_world=False)
    cal = calibrate(layout, sensor, vlp, slam, CalibrationOptions(**OPTS))
    assert cal.world_to_map is None and any("world coordinates" in w for w in cal.warnings)
    lin = cal.layout_to_map[:2, :2]
    assert abs(lin[1, 0]) < 1e-9 and lin[0, 0] > 0 and lin[1, 1] < 0     # u -> +x, v -> -y


def test_ransac_rejects_a_misplaced_mark():
    layout, sensor, vlp, slam = scenario(n=6, moved_mark=4)
    cal = calibrate(layout, sensor, vlp, slam, CalibrationOptions(method="ransac", **OPTS))
    assert [kp.inlier for kp in cal.keypoints] == [True] * 4 + [False, True]
    assert np.median(world_error(cal)) < 0.03
    kept = calibrate(layout, sensor, vlp, slam, CalibrationOptions(reject=False, **OPTS))
    assert kept.keypoints[4].residual_m > 0.5 and all(kp.inlier for kp in kept.keypoints)
    assert any("5" in w and "residual" in w for w in kept.warnings)


def test_ransac_also_checks_its_consensus_for_a_mark_within_the_threshold(tmp_path):
    """A plan pixel typed with u and v swapped (0.36 m off) passes RANSAC's 0.25 m consensus,
    because the all-in fit absorbs part of it; the leave-one-out check lsq makes must still
    find it (a user's report: synth seed 7, 5 landmarks, landmark 3 swapped)."""
    import yaml

    from mapcal.gridmap import load_map
    from mapcal.keypoints import read_slam_poses, read_vlp_csv
    from mapcal.layout import load_layout
    from mapcal.synth import SynthParams, generate, write_scenario

    write_scenario(generate(SynthParams(seed=7, landmarks=5)), tmp_path)
    doc = yaml.safe_load((tmp_path / "layout.yaml").read_text())
    mark = doc["landmarks"][2]["pixel"]
    doc["landmarks"][2]["pixel"] = [mark[1], mark[0]]
    (tmp_path / "layout.yaml").write_text(yaml.safe_dump(doc))
    truth = yaml.safe_load((tmp_path / "ground_truth.yaml").read_text())
    inputs = (load_layout(tmp_path / "layout.yaml"), load_map(tmp_path / "sensor_map.yaml"),
              read_vlp_csv(tmp_path / "vlp.csv"), read_slam_poses(tmp_path / "slam.tum"))
    opts = {"time_offset": float(truth["time_offset"]), "make_maps": False}
    cal = calibrate(*inputs, CalibrationOptions(method="ransac", **opts))
    assert [kp.inlier for kp in cal.keypoints] == [True, True, False, True, True]
    assert any(w.startswith("landmark 3 looks misplaced") for w in cal.warnings)
    assert cal.rms_residual_m < 0.05
    kept = calibrate(*inputs, CalibrationOptions(method="ransac", reject=False, **opts))
    assert all(kp.inlier for kp in kept.keypoints) and kept.rms_residual_m > 0.08


@pytest.mark.parametrize("n", [4, 5, 6])
def test_default_lsq_leaves_out_a_misplaced_mark_and_names_it(n):
    layout, sensor, vlp, slam = scenario(n=n, moved_mark=n - 2)
    cal = calibrate(layout, sensor, vlp, slam, CalibrationOptions(**OPTS))
    assert [kp.inlier for kp in cal.keypoints] == [k != n - 2 for k in range(n)]
    assert np.median(world_error(cal)) < 0.03
    bad = cal.keypoints[n - 2]
    assert bad.loo_residual_m > 1.0 and cal.rms_residual_m < 0.05
    msg = [w for w in cal.warnings if "looks misplaced" in w]
    assert len(msg) == 1 and msg[0].startswith(f"landmark {n - 1} looks misplaced: ")
    assert f"{bad.loo_residual_m:.2f} m from the fit of the others" in msg[0]
    assert not any("residual(s) above" in w for w in cal.warnings)
    clean = calibrate(*scenario(n=n), CalibrationOptions(**OPTS))
    assert all(kp.inlier for kp in clean.keypoints)
    assert not any("misplaced" in w for w in clean.warnings)


def test_with_three_landmarks_a_wrong_mark_is_said_to_be_undetectable():
    layout, sensor, vlp, slam = scenario(n=3, moved_mark=1)
    cal = calibrate(layout, sensor, vlp, slam, CalibrationOptions(model="similarity", **OPTS))
    assert all(kp.inlier for kp in cal.keypoints)
    assert any("with 3 landmarks a wrong mark cannot be detected" in w for w in cal.warnings)


def test_unknown_landmark_ids_are_ignored_and_counted():
    layout, sensor, vlp, slam = scenario(n=3)
    ids = vlp.landmark_id.astype("<U8")
    ids[:5] = "99"
    cal = calibrate(layout, sensor, VlpObservations(t=vlp.t, landmark_id=ids, xy=vlp.xy), slam,
                    CalibrationOptions(**OPTS))
    assert cal.ignored_observations == 5 and any("99" in w for w in cal.warnings)
    ids[ids != "1"] = "99"
    # the fit fails for want of landmarks, and the error says why: ids the layout lacks
    with pytest.raises(DegenerateGeometryError, match=r"at least 2 landmarks .* name landmark "
                                                      r"id\(s\) 99 .* it marks 2, 3, which no "
                                                      r"observation names: a mistyped id"):
        calibrate(layout, sensor, VlpObservations(t=vlp.t, landmark_id=ids, xy=vlp.xy), slam)
    with pytest.raises(CalibrationError, match="no VLP landmark id"):
        calibrate(layout, sensor, VlpObservations(t=vlp.t, landmark_id=np.full(ids.size, "42"),
                                                  xy=vlp.xy), slam)


def test_a_mark_nobody_observes_next_to_an_id_nobody_marks_is_called_a_likely_typo():
    layout, sensor, vlp, slam = scenario(n=4)
    typo = replace(layout, landmarks=tuple(replace(lm, id="33") if lm.id == "3" else lm
                                           for lm in layout.landmarks))
    cal = calibrate(typo, sensor, vlp, slam, CalibrationOptions(**OPTS))
    (warning,) = [w for w in cal.warnings if "does not mark" in w]
    assert "id(s) 3 that" in warning and "it marks 33, which no observation names" in warning
    assert "mistyped" in warning
    # a mark never observed, with every observed id marked: only a note, no typo suspected
    extra = replace(layout, landmarks=layout.landmarks + (replace(layout.landmarks[0], id="77"),))
    cal = calibrate(extra, sensor, vlp, slam, CalibrationOptions(**OPTS))
    assert not any("mistyped" in w for w in cal.warnings)
    assert any("77 marked" in n and "never observed" in n for n in cal.notes)


def test_vlp_ids_match_layout_ids_by_the_id_rule():
    layout, sensor, vlp, slam = scenario(n=3)
    named = replace(layout, landmarks=tuple(replace(lm, id=f"Led-{lm.id}") for lm in layout.landmarks))
    shouted = np.char.add("LED-", vlp.landmark_id)          # the same ids, in another case
    want = calibrate(layout, sensor, vlp, slam, CalibrationOptions(**OPTS))
    got = calibrate(named, sensor, VlpObservations(t=vlp.t, landmark_id=shouted, xy=vlp.xy), slam,
                    CalibrationOptions(**OPTS))
    assert got.ignored_observations == 0
    assert [kp.landmark for kp in got.keypoints] == [lm.id for lm in named.landmarks]
    assert np.array_equal(got.layout_to_map, want.layout_to_map)
    assert in_layout_spelling(np.array(["b2", "B2", "x"]), ["B2"]).tolist() == ["B2", "B2", "x"]


def test_coincident_and_collinear_landmarks():
    layout, sensor, vlp, slam = scenario(n=3)
    same = Layout(**{**layout.__dict__, "landmarks": (
        layout.landmarks[0], Landmark("2", layout.landmarks[0].pixel, layout.landmarks[1].world),
        layout.landmarks[2])})
    with pytest.raises(DegenerateGeometryError, match="landmarks 1 and 2"):
        calibrate(same, sensor, vlp, slam, CalibrationOptions(**OPTS))
    line = np.array([[2.0, 2.0], [10.0, 6.0], [18.0, 10.0]])
    layout, sensor, vlp, slam = scenario(n=3, lights=line)
    with pytest.raises(DegenerateGeometryError, match="collinear"):
        calibrate(layout, sensor, vlp, slam, CalibrationOptions(model="axis-scale", **OPTS))
    cal = calibrate(layout, sensor, vlp, slam, CalibrationOptions(**OPTS))
    assert cal.model == "similarity"


def test_choose_model_needs_three_spread_points():
    pts = np.array([[0.0, 0.0], [100.0, 0.0]])
    assert choose_model(pts, pts, ["1", "2"], 0.4)[0] == "similarity"
    names = ["1", "2", "3"]
    assert "2 landmarks" in aspect_undetermined(pts, pts, names[:2])
    corridor = np.array([[0.0, 0.0], [100.0, 3.0], [200.0, 1.0]])
    assert aspect_undetermined(corridor, corridor * 0.5, names) is not None
    spread = np.array([[0.0, 0.0], [100.0, 0.0], [30.0, 90.0]])
    assert aspect_undetermined(spread, spread * [0.5, 0.6], names) is None
    assert choose_model(spread, spread * [0.5, 0.6], names, 0.4)[0] == "axis-scale"


def test_inputs_unchanged_and_progress_reported():
    layout, sensor, vlp, slam = scenario(n=3)
    before = (vlp.xy.copy(), slam.pose.copy())
    steps: list[str] = []
    calibrate(layout, sensor, vlp, slam, CalibrationOptions(**OPTS), progress=steps.append)
    assert np.array_equal(before[0], vlp.xy) and np.array_equal(before[1], slam.pose)
    assert steps[0].startswith("associating") and len(steps) >= 3


def test_affine_of_matches_gridmap_conversion():
    sensor = OccupancyMap(image=np.zeros((40, 30), np.uint8), resolution=0.05, origin=(-1.0, 2.0, 0.0))
    m = affine_of(sensor.pixel_to_map)
    uv = np.array([[0.0, 0.0], [29.0, 39.0], [3.5, 7.25]])
    assert np.allclose(apply(m, uv), sensor.pixel_to_map(uv))


def test_streams_out_of_step_are_flagged():
    layout, sensor, vlp, slam = scenario(n=3)
    shifted = VlpObservations(t=vlp.t + 3.0, landmark_id=vlp.landmark_id, xy=vlp.xy)
    cal = calibrate(layout, sensor, shifted, slam, CalibrationOptions(**OPTS))
    flagged = [w for w in cal.warnings if "disagree" in w]
    assert flagged and "fits clearly better: --time-offset 3.0" in flagged[0], cal.warnings
    good = calibrate(layout, sensor, shifted, slam, CalibrationOptions(time_offset=3.0, **OPTS))
    assert not any("disagree" in w for w in good.warnings)
    auto = calibrate(layout, sensor, shifted, slam, CalibrationOptions(time_offset_auto=True, **OPTS))
    assert auto.time_offset_estimated and abs(auto.time_offset_s - 3.0) < 0.05
    assert not any("disagree" in w for w in auto.warnings)


def test_a_landmark_lost_to_association_is_named():
    """A clock offset that leaves a landmark without paired observations: the fit rests on the
    others, which the user is told (with 2 left, an RMS of 0 says nothing)."""
    from mapcal.demo_data import demo_scenario_dir
    from mapcal.gridmap import load_map
    from mapcal.keypoints import read_slam_poses, read_vlp_csv
    from mapcal.layout import load_layout

    src = demo_scenario_dir()
    cal = calibrate(load_layout(src / "layout.yaml"), load_map(src / "sensor_map.yaml"),
                    read_vlp_csv(src / "vlp.csv"), read_slam_poses(src / "slam.tum"),
                    CalibrationOptions(time_offset=50.0, make_maps=False))
    assert len(cal.keypoints) == 2
    lost = [w for w in cal.warnings if "seen by VLP but with no observation paired" in w]
    assert len(lost) == 1 and lost[0].startswith("landmark(s) 1 ") and "2 points" in lost[0]


def test_a_resolution_too_coarse_for_the_thesis_warp_is_refused_in_the_options_words():
    layout, sensor, vlp, slam = scenario(n=3)
    with pytest.raises(InputError, match=r"--resolution 20 m per cell shrinks the plan .*-fold.*"
                                         r"finer --resolution .* or --warp fast"):
        calibrate(layout, sensor, vlp, slam, CalibrationOptions(resolution=20.0))
    coarse = calibrate(layout, sensor, vlp, slam, CalibrationOptions(resolution=20.0, warp="fast"))
    assert coarse.calibrated_map is not None and coarse.calibrated_map.resolution == 20.0


def test_one_landmark_with_wrong_world_coordinates_does_not_make_the_streams_disagree_everywhere():
    # VLP reports landmark 1 30 m away from where the other four put the robot: the streams'
    # agreement is judged on a rigid fit that leaves it out (it was the fit of all five, bent
    # by it: metres of disagreement at every landmark)
    layout, sensor, vlp, slam = scenario(n=5)
    xy = vlp.xy.copy()
    xy[vlp.landmark_id == "1"] += [30.0, 0.0]
    wrong = VlpObservations(t=vlp.t, landmark_id=vlp.landmark_id, xy=xy)
    cal = calibrate(layout, sensor, wrong, slam, CalibrationOptions(**OPTS))
    gaps = [float(w.split("disagree by ")[1].split(" m")[0]) for w in cal.warnings
            if "disagree by" in w]
    assert all(g < 0.2 for g in gaps), cal.warnings
    assert any(w.startswith("landmark 1: its VLP positions lie 29.9") for w in cal.warnings)
    plain = calibrate(layout, sensor, vlp, slam, CalibrationOptions(**OPTS))
    assert not any("disagree by" in w or "VLP positions lie" in w for w in plain.warnings)


def test_a_light_wrong_in_the_led_database_is_named_and_left_out_of_the_map_frame():
    # VLP and the layout's 'world' both put light 3 3 m east (one LED database): the plan fit
    # cannot see it (marks and SLAM agree), but the VLP-to-SLAM fit of the others can; the map
    # frame was bent by it (labels 0.8 m off, in the reviewer's seed-2 run) with no warning
    layout, sensor, vlp, slam = scenario(n=5)
    clean = calibrate(layout, sensor, vlp, slam, CalibrationOptions(**OPTS))
    xy = vlp.xy.copy()
    xy[vlp.landmark_id == "3"] += [3.0, 0.0]
    moved = tuple(replace(lm, world=(lm.world[0] + 3.0, lm.world[1], lm.world[2]))
                  if lm.id == "3" and lm.world is not None else lm for lm in layout.landmarks)
    wrong_layout = replace(layout, landmarks=moved)
    wrong_vlp = VlpObservations(t=vlp.t, landmark_id=vlp.landmark_id, xy=xy)
    cal = calibrate(wrong_layout, sensor, wrong_vlp, slam, CalibrationOptions(**OPTS))
    (named,) = [w for w in cal.warnings if w.startswith("landmark 3: its VLP positions lie")]
    assert "the map frame is fitted without it" in named
    assert np.allclose(cal.slam_to_map_matrix(), clean.slam_to_map_matrix(), atol=0.02)
    kept = calibrate(wrong_layout, sensor, wrong_vlp, slam, CalibrationOptions(reject=False, **OPTS))
    assert any("kept in the map frame's fit (--no-reject)" in w for w in kept.warnings)
    assert not np.allclose(kept.slam_to_map_matrix(), clean.slam_to_map_matrix(), atol=0.1)
