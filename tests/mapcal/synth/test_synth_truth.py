"""The ground truth agrees with the written inputs, checked from the files only.

Independent truths: the sensor map's occupied cells (what the lidar saw), the
floor plan's dark pixels (what was drawn), the VLP and SLAM streams.
"""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import yaml
from scipy import ndimage

from mapcal.gridmap import load_map


def _load(scenario: Path):
    gt = yaml.safe_load((scenario / "ground_truth.yaml").read_text())
    lay = yaml.safe_load((scenario / "layout.yaml").read_text())
    return gt, lay


def _se2(d: dict, xy: np.ndarray) -> np.ndarray:
    c, s = math.cos(d["yaw"]), math.sin(d["yaw"])
    xy = np.asarray(xy, dtype=float)
    return np.stack([c * xy[..., 0] - s * xy[..., 1] + d["x"],
                     s * xy[..., 0] + c * xy[..., 1] + d["y"]], axis=-1)


def test_world_to_slam_maps_world_to_slam_entries(scenario: Path):
    gt, _ = _load(scenario)
    world = np.array([c["world"] for c in gt["corners"]] + [v["world"] for v in gt["labels"].values()])
    slam = np.array([c["slam"] for c in gt["corners"]] + [v["slam"] for v in gt["labels"].values()])
    np.testing.assert_allclose(_se2(gt["world_to_slam"], world), slam, atol=1e-5)
    back = _se2(gt["slam_to_world"], slam)
    np.testing.assert_allclose(back, world, atol=1e-5)


def test_corners_land_on_occupied_sensor_cells(scenario: Path):
    gt, _ = _load(scenario)
    smap = load_map(scenario / "sensor_map.yaml")
    occ = smap.to_occupancy_grid() == 100
    near = ndimage.binary_dilation(occ, structure=np.ones((5, 5), bool))   # within 2 cells
    rc = smap.map_to_cell(np.array([c["slam"] for c in gt["corners"]]))
    inside = (rc[:, 0] >= 0) & (rc[:, 0] < smap.height) & (rc[:, 1] >= 0) & (rc[:, 1] < smap.width)
    hit = np.zeros(len(rc), bool)
    hit[inside] = near[rc[inside, 0], rc[inside, 1]]
    assert hit.mean() >= 0.9, f"only {hit.mean():.0%} of {len(rc)} corners on occupied cells"


def test_corners_land_on_dark_floor_plan_pixels(scenario: Path):
    gt, lay = _load(scenario)
    plan = cv2.imread(str(scenario / lay["image"]), cv2.IMREAD_GRAYSCALE)
    darkest = ndimage.minimum_filter(plan, size=5)          # within 2 px
    uv = np.floor(np.array([c["layout_px"] for c in gt["corners"]]) + 0.5).astype(int)
    dark = darkest[uv[:, 1], uv[:, 0]] < 0.35 * 255           # occupied by occupied_thresh 0.65
    assert dark.mean() >= 0.9, f"only {dark.mean():.0%} of corners on dark plan pixels"


def test_landmark_pixels_are_the_projection_through_world_to_layout(scenario: Path):
    gt, lay = _load(scenario)
    a = np.asarray(gt["world_to_layout"])
    for lm in lay["landmarks"]:
        world = np.asarray(lm["world"][:2])
        np.testing.assert_allclose(lm["pixel"], a[:, :2] @ world + a[:, 2], atol=0.01)
        np.testing.assert_allclose(gt["landmarks"][lm["id"]]["layout_px"], lm["pixel"], atol=0.01)
    err = np.asarray(gt["layout_scale_error"])
    kind = gt["params"]["layout_kind"]
    lo, hi = (0.03, 0.15) if kind == "floormap" else (0.0, 0.01)
    assert np.all((np.abs(err) >= lo - 1e-9) & (np.abs(err) <= hi + 1e-9))


def test_labels_lie_in_their_cubicle_on_free_floor(scenario: Path):
    gt, lay = _load(scenario)
    a = np.asarray(gt["world_to_layout"])
    plan = cv2.imread(str(scenario / lay["image"]), cv2.IMREAD_GRAYSCALE)
    smap = load_map(scenario / "sensor_map.yaml")
    grid = smap.to_occupancy_grid()
    for lab in lay["labels"]:
        truth = gt["labels"][lab["id"]]
        np.testing.assert_allclose(lab["pixel"], truth["layout_px"], atol=1e-3)
        x0, y0, x1, y1 = truth["region_world"]
        corners = np.array([[x0, y0], [x1, y1]]) @ a[:, :2].T + a[:, 2]
        (u0, v1), (u1, v0) = corners
        u, v = lab["pixel"]
        assert u0 < u < u1 and v0 < v < v1, f"{lab['id']} pixel outside its region"
        ui, vi = int(round(u)), int(round(v))
        assert plan[vi - 2:vi + 3, ui - 2:ui + 3].min() > 200, f"{lab['id']} not on free plan floor"
        r, c = smap.map_to_cell(np.asarray(truth["slam"]))
        assert grid[r - 2:r + 3, c - 2:c + 3].max() < 65, f"{lab['id']} next to a mapped obstacle"


def test_labels_reachable_by_a_turtlebot_on_the_sensor_map(scenario: Path):
    gt, _ = _load(scenario)
    smap = load_map(scenario / "sensor_map.yaml")
    grid = smap.to_occupancy_grid()
    radius = int(math.ceil(0.105 / smap.resolution))
    yy, xx = np.mgrid[-radius:radius + 1, -radius:radius + 1]
    disk = xx ** 2 + yy ** 2 <= radius ** 2
    traversable = (grid == 0) & ~ndimage.binary_dilation(grid == 100, structure=disk)
    lab, _ = ndimage.label(traversable)
    r0, c0 = smap.map_to_cell(np.zeros(2))                  # the SLAM origin = start pose
    start = lab[r0, c0]
    assert start > 0
    reach = [lab[tuple(smap.map_to_cell(np.asarray(v["slam"])))] == start
             for v in gt["labels"].values()]
    assert np.mean(reach) >= 0.9


def test_vlp_observations_lie_within_view_of_their_landmark(scenario: Path):
    gt, _ = _load(scenario)
    vlp = np.loadtxt(scenario / "vlp.csv", delimiter=",", skiprows=1)
    lights = {int(k): np.asarray(v["world"][:2]) for k, v in gt["landmarks"].items()}
    d = np.array([np.linalg.norm(row[2:4] - lights[int(row[1])]) for row in vlp])
    p = gt["params"]
    assert d.max() <= p["view_radius"] + 5 * p["vlp_sigma"]
    assert set(vlp[:, 1].astype(int)) == set(lights)         # the tour visits every light


def test_time_offset_and_poses_agree_with_vlp(scenario: Path):
    """VLP world fixes, moved to SLAM time by ``time_offset``, match the SLAM poses."""
    gt, _ = _load(scenario)
    vlp = np.loadtxt(scenario / "vlp.csv", delimiter=",", skiprows=1)
    tum = np.loadtxt(scenario / "slam.tum", comments="#")
    fix_slam = _se2(gt["world_to_slam"], vlp[:, 2:4])

    def errors(offset: float) -> np.ndarray:
        t = vlp[:, 0] - offset
        slam_xy = np.stack([np.interp(t, tum[:, 0], tum[:, i]) for i in (1, 2)], axis=1)
        return np.linalg.norm(fix_slam - slam_xy, axis=1)

    err = errors(gt["time_offset"])
    assert np.percentile(err, 95) < 0.12
    assert np.median(err) < 0.06
    if abs(gt["time_offset"]) > 0.05:                          # the sign is VLP minus SLAM
        assert np.median(err) < np.median(errors(-gt["time_offset"]))


def test_tour_starts_under_landmark_1(scenario: Path):
    gt, _ = _load(scenario)
    first = next(line for line in (scenario / "slam.tum").read_text().splitlines()
                 if not line.startswith("#"))
    start_world = _se2(gt["slam_to_world"], np.array(first.split()[1:3], dtype=float))
    assert np.linalg.norm(start_world - np.asarray(gt["landmarks"][1]["world"][:2])) < 0.05


def test_landmarks_spread_over_both_axes(scenario: Path):
    gt, _ = _load(scenario)
    pts = np.array([v["world"][:2] for v in gt["landmarks"].values()])
    sv = np.linalg.svd(pts - pts.mean(axis=0), compute_uv=False)
    assert sv[1] / math.sqrt(len(pts)) > 1.0                 # not collinear


def test_sensor_map_is_a_map_saver_map(scenario: Path):
    text = yaml.safe_load((scenario / "sensor_map.yaml").read_text())
    assert (text["occupied_thresh"], text["free_thresh"], text["image"]) == (
        0.65, 0.196, "sensor_map.pgm")
    gray = cv2.imread(str(scenario / "sensor_map.pgm"), cv2.IMREAD_UNCHANGED)
    assert set(np.unique(gray)) <= {0, 205, 254}
    assert np.mean(gray == 254) > 0.2 and np.mean(gray == 0) > 0.01


def test_odometry_drifts_more_than_slam(scenario: Path):
    """Against the VLP fixes (truth + 3 cm noise), wheel odometry is worse than the SLAM estimate."""
    gt, _ = _load(scenario)
    vlp = np.loadtxt(scenario / "vlp.csv", delimiter=",", skiprows=1)
    fix = _se2(gt["world_to_slam"], vlp[:, 2:4])             # odom frame = SLAM frame at t0
    t = vlp[:, 0] - gt["time_offset"]
    err = {}
    for name in ("slam.tum", "odom.tum"):
        tum = np.loadtxt(scenario / name, comments="#")
        np.testing.assert_allclose(tum[0, 1:3], 0.0, atol=0.02)
        xy = np.stack([np.interp(t, tum[:, 0], tum[:, i]) for i in (1, 2)], axis=1)
        err[name] = np.linalg.norm(fix - xy, axis=1)
    late = t >= np.quantile(t, 2 / 3)                        # odometry drift grows with time
    assert np.median(err["odom.tum"][late]) > 2 * np.median(err["slam.tum"][late])
