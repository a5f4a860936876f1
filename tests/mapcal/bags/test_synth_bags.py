"""Synthetic recordings (mapcal synth --bag-format ros1|mcap) against their ground truth."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from mapcal.bags.streams import BagStreamOptions, read_bag_streams
from mapcal.bags.write import MAP_ODOM_EVERY
from mapcal.calibrate import CalibrationOptions, calibrate
from mapcal.cli import main
from mapcal.gridmap import load_map
from mapcal.keypoints import read_slam_poses, read_vlp_csv
from mapcal.layout import load_layout
from mapcal.transform import apply


def bag_path(folder: Path) -> Path:
    """The recording inside a synth folder (recording.bag or the ROS 2 folder recording/)."""
    return folder / "recording.bag" if (folder / "recording.bag").exists() else folder / "recording"


def _truth(folder: Path) -> dict:
    return yaml.safe_load((folder / "ground_truth.yaml").read_text())


def test_streams_equal_the_written_ones(synth_bag: Path) -> None:
    layout = load_layout(synth_bag / "layout.yaml")
    marks = {lm.id: (lm.world[0], lm.world[1]) for lm in layout.landmarks}
    s = read_bag_streams(bag_path(synth_bag), landmarks=marks)
    slam = read_slam_poses(synth_bag / "slam.tum")
    vlp = read_vlp_csv(synth_bag / "vlp.csv")
    assert s.vlp is not None and s.slam is not None
    assert s.slam_source == "tf map -> base_link" and s.vlp_source.startswith("topic /vlp/pose")
    # /tf composed through map -> odom (5 Hz, interpolated) and odom -> base_link (20 Hz)
    assert np.allclose(s.slam.t, slam.t, atol=1e-6)
    at_map = slice(0, None, MAP_ODOM_EVERY)        # where map -> odom has a sample: exact
    assert np.allclose(s.slam.pose[at_map, :2], slam.pose[at_map, :2], atol=2e-5)
    gap = np.hypot(*(s.slam.pose[:, :2] - slam.pose[:, :2]).T)
    assert np.median(gap) < 0.02                   # between them: SLAM jitter not in map -> odom
    # VLP: header stamps on the VLP clock, nearest landmark = the true one
    assert np.allclose(s.vlp.t, vlp.t, atol=1e-6)
    assert np.array_equal(s.vlp.landmark_id, vlp.landmark_id)
    # the pose topic gives the SLAM estimate itself
    p = read_bag_streams(bag_path(synth_bag), BagStreamOptions(slam_topic="/slam_pose"), vlp="no")
    assert p.slam is not None and np.allclose(p.slam.pose[:, :2], slam.pose[:, :2], atol=2e-5)


def _label_errors(folder: Path, options: CalibrationOptions) -> tuple[np.ndarray, float]:
    truth = _truth(folder)
    layout = load_layout(folder / "layout.yaml")
    marks = {lm.id: (lm.world[0], lm.world[1]) for lm in layout.landmarks}
    s = read_bag_streams(bag_path(folder), landmarks=marks)
    assert s.vlp is not None and s.slam is not None
    cal = calibrate(layout, load_map(folder / "sensor_map.yaml"), s.vlp, s.slam, options)
    labels = list(truth["labels"].values())
    px = np.array([v["layout_px"] for v in labels], float)
    world = np.array([v["world"] for v in labels], float)
    return np.hypot(*(apply(cal.layout_to_map, px) - world).T), cal.time_offset_s


def test_auto_offset_recovers_the_clock_and_the_labels(synth_bag: Path) -> None:
    true = float(_truth(synth_bag)["time_offset"])
    assert true == 1.37
    given, _ = _label_errors(synth_bag, CalibrationOptions(make_maps=False, time_offset=true))
    auto, found = _label_errors(synth_bag, CalibrationOptions(make_maps=False, time_offset_auto=True))
    assert abs(found - true) < 0.03
    assert np.median(auto) <= 1.1 * np.median(given) + 0.002
    zero, _ = _label_errors(synth_bag, CalibrationOptions(make_maps=False, time_offset=0.0))
    assert np.median(zero) > np.median(auto)


def test_calibrate_from_bag_writes_the_offset(synth_bag: Path, tmp_path: Path) -> None:
    out = tmp_path / "cal"
    code = main(["calibrate", "--layout", str(synth_bag / "layout.yaml"), "--sensor-map",
                 str(synth_bag / "sensor_map.yaml"), "--bag", str(bag_path(synth_bag)),
                 "--out", str(out), "--time-offset", "auto", "--warp", "fast"])
    assert code == 0
    doc = yaml.safe_load((out / "calibration.yaml").read_text())
    assert doc["time_offset_estimated"] is True and abs(doc["time_offset_s"] - 1.37) < 0.03
    assert "/vlp/pose" in (out / "report.md").read_text()


def test_bag_export_round_trip(synth_bag: Path, tmp_path: Path) -> None:
    """bag-export's files, read back by calibrate's readers, are the streams calibrate --bag uses."""
    out = tmp_path / "exp"
    assert main(["bag-export", str(bag_path(synth_bag)), "--out", str(out),
                 "--layout", str(synth_bag / "layout.yaml")]) == 0
    layout = load_layout(synth_bag / "layout.yaml")
    marks = {lm.id: (lm.world[0], lm.world[1]) for lm in layout.landmarks}
    s = read_bag_streams(bag_path(synth_bag), landmarks=marks)
    slam, vlp = read_slam_poses(out / "slam.tum"), read_vlp_csv(out / "vlp.csv")
    assert s.slam is not None and s.vlp is not None
    # the same floats: calibrate gives the same result from the files as from the bag
    assert np.array_equal(slam.t, s.slam.t) and np.array_equal(slam.pose[:, :2], s.slam.pose[:, :2])
    assert np.allclose(slam.pose[:, 2], s.slam.pose[:, 2], rtol=0, atol=1e-12)
    assert np.array_equal(vlp.t, s.vlp.t) and np.array_equal(vlp.xy, s.vlp.xy)
    assert np.array_equal(vlp.landmark_id, s.vlp.landmark_id)
