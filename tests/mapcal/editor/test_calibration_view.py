"""--calibration: per-landmark residuals and fitted positions, per-label r95, in plan pixels."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from mapcal.editor.calibration_view import load_calibration_view
from mapcal.errors import InputError
from mapcal.layout import Landmark, LayoutFields


def _fields(marks: dict[str, tuple[float, float]]) -> LayoutFields:
    return LayoutFields(image_path=Path("p.png"), nominal_resolution=None, occupied_thresh=0.65,
                        free_thresh=0.196, landmarks=tuple(Landmark(k, v) for k, v in marks.items()),
                        labels=())


def _slam_of(map_xy: np.ndarray, pose: tuple[float, float, float]) -> list[float]:
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    d = map_xy - np.array([x, y])
    return [float(c * d[0] + s * d[1]), float(-s * d[0] + c * d[1])]


def test_fitted_positions_and_radii_in_plan_pixels(tmp_path):
    """A synthetic calibration with a known transform: the light the robot saw maps back to truth."""
    to_map = np.array([[0.05, 0.0, -1.0], [0.0, -0.05, 20.0], [0.0, 0.0, 1.0]])  # 5 cm/px, v flipped
    pose = (2.0, -1.0, math.radians(30))
    marks = {"1": (100.0, 200.0), "2": (300.0, 50.0)}
    offset = np.array([3.0, -2.0])          # key point = mark + offset (robot beside the light)
    true_light = {"1": np.array([100.0, 200.0]), "2": np.array([340.0, 80.0])}  # 2 was marked wrongly
    keypoints = []
    for lid, mark in marks.items():
        kp_true = true_light[lid] + offset
        map_xy = (to_map @ [kp_true[0], kp_true[1], 1.0])[:2]
        keypoints.append({"landmark": int(lid),
                          "layout_px": [float(mark[0] + offset[0]), float(mark[1] + offset[1])],
                          "slam_xy": _slam_of(map_xy, pose), "n": 10,
                          "residual_m": 0.01 if lid == "1" else 2.5,
                          "loo_residual_m": 0.02, "inlier": lid == "1"})
    (tmp_path / "calibration.yaml").write_text(yaml.safe_dump({
        "method": "ransac", "model": "similarity", "layout_to_map": to_map.tolist(),
        "slam_to_map": {"x": pose[0], "y": pose[1], "yaw": pose[2]}, "keypoints": keypoints,
        "rms_residual_m": 0.01}))
    (tmp_path / "labels.yaml").write_text(yaml.safe_dump({"frame": "map", "labels": [
        {"id": "D49", "pose": [1, 2, 0], "r95_m": 0.1}, {"id": "B01", "pose": [1, 2, 0]}]}))
    view = load_calibration_view(tmp_path, _fields(marks))
    by_id = {lm["id"]: lm for lm in view["landmarks"]}
    np.testing.assert_allclose(by_id["1"]["fitted_px"], [100.0, 200.0], atol=1e-3)
    np.testing.assert_allclose(by_id["2"]["fitted_px"], [340.0, 80.0], atol=1e-3)
    assert by_id["2"]["inlier"] is False and by_id["2"]["residual_m"] == 2.5
    assert view["metres_per_px"] == pytest.approx(0.05)
    assert view["labels"] == [{"id": "D49", "r95_m": 0.1, "r95_px": pytest.approx(2.0)},
                              {"id": "B01", "r95_m": None, "r95_px": None}]


def test_missing_calibration_is_an_error(tmp_path):
    with pytest.raises(InputError, match="calibration.yaml: calibration not found"):
        load_calibration_view(tmp_path, _fields({}))


def test_demo_calibration_is_shown(repo_dir, tmp_path):
    """The real thing: calibrate the demo, then view it; every inlier's fitted position is near its mark."""
    out = tmp_path / "cal"
    demo = repo_dir / "maps" / "demo"
    plan = tmp_path / "plan"
    shutil.copytree(demo, plan)
    from mapcal.cli import main

    assert main(["calibrate", "--layout", str(plan / "layout.yaml"),
                 "--sensor-map", str(plan / "sensor_map.yaml"),
                 "--vlp", str(plan / "vlp.csv"), "--slam", str(plan / "slam.tum"), "--out", str(out)]) == 0
    from mapcal.editor.server import open_editor

    server = open_editor(plan / "layout.yaml", calibration_dir=out)
    try:
        view = server.app.calibration
    finally:
        server.server_close()
    assert view is not None and {lm["id"] for lm in view["landmarks"]} == {"1", "2", "3"}
    marks = {lm["id"]: lm["pixel"] for lm in yaml.safe_load((plan / "layout.yaml").read_text())["landmarks"]
             for lm in [dict(lm, id=str(lm["id"]))]}
    for lm in view["landmarks"]:
        assert lm["inlier"] is True
        # residuals of a few mm at ~3 cm/px: the fitted light is within a pixel of its mark
        assert math.dist(lm["fitted_px"], marks[lm["id"]]) < 1.0
