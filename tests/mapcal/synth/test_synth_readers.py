"""A scenario read back through mapcal's own readers (layout, VLP, SLAM) agrees with its truth."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import yaml

import mapcal.keypoints as keypoints
import mapcal.layout as layout_mod


def test_readers_accept_the_files_and_key_points_match_truth(scenario: Path):
    gt = yaml.safe_load((scenario / "ground_truth.yaml").read_text())
    lay = layout_mod.load_layout(scenario / "layout.yaml")
    assert len(lay.landmarks) == len(gt["landmarks"])
    assert {lab.id for lab in lay.labels} == set(gt["labels"])
    vlp = keypoints.read_vlp_csv(scenario / "vlp.csv")
    slam = keypoints.read_slam_poses(scenario / "slam.tum")
    assoc = keypoints.associate(vlp.t, slam.t, slam.pose, max_dt=0.1,
                                time_offset=gt["time_offset"])
    assert assoc.paired.mean() > 0.95
    kps = keypoints.group_keypoints(vlp.landmark_id, vlp.xy, assoc.pose[:, :2], assoc.paired)
    w2s = gt["world_to_slam"]
    c, s = math.cos(w2s["yaw"]), math.sin(w2s["yaw"])
    for kp in kps:
        vx, vy = kp.vlp_xy
        slam_of_vlp = np.array([c * vx - s * vy + w2s["x"], s * vx + c * vy + w2s["y"]])
        # drift <= 3 cm plus VLP noise averaged over the visit
        assert np.linalg.norm(slam_of_vlp - np.asarray(kp.slam_xy)) < 0.06, kp.landmark
