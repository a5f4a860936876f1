"""The Open-RMF office drawing (0.0085 m/px, 2-4 px walls) calibrated onto its 0.0506 m/px scan.

Data: ``../shared/data/formats/rmf/`` (Apache-2.0, Open-RMF rmf_demos; read in place, copied
only into a temporary folder). The layout is made here from its ``office.building.yaml``: the six
drawing features that traffic-editor's constraints tie to features of the laser-scan layer play the
VLP lights (world = drawing pixels x the level scale 0.0084655 m/px, y up); the robot stands under
each for 5 s, VLP fixes (3 cm noise) at 10 Hz, SLAM poses (8 mm noise) at 20 Hz at the same place
in the scan by traffic-editor's solved layer transform. Only the maps are real here: the thin
double-line walls, text, door arcs and furniture of the drawing, and what the scan saw.
Labels: the named waypoints ``coe`` and ``lounge``.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from mapcal.calibrate import CalibrationOptions
from mapcal.gridmap import load_map, map_to_pixel
from mapcal.jobs.calibration import calibrate_to_folder
from mapcal.layout import load_layout
from mapcal.transform import apply
from mapcal.warp import wall_cells
from mapcal.warp.classes import code_lut

LEVEL_SCALE = 0.0084655      # m per drawing pixel (the level's measurements)
SCAN_RESOLUTION = 0.0506424  # m per scan pixel (the layer's transform)


def _features(building: dict) -> tuple[np.ndarray, np.ndarray]:
    level = building["levels"]["L1"]
    scan = {f["id"]: (f["x"], f["y"]) for f in level["layers"]["office_laserscan"]["features"]}
    draw = {f["id"]: (f["x"], f["y"]) for f in level["features"]}
    pairs = []
    for c in level["constraints"]:
        a, b = c["ids"]
        if a in scan and b in draw:
            pairs.append((draw[b], scan[a]))
        elif b in scan and a in draw:
            pairs.append((draw[a], scan[b]))
    return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])


def make_office_inputs(rmf: Path, folder: Path) -> dict[str, Path]:
    """layout.yaml, sensor_map.yaml, vlp.csv and slam.tum for the office in ``folder``."""
    building = yaml.safe_load((rmf / "office.building.yaml").read_text())
    drawing_px, _ = _features(building)
    shutil.copy(rmf / "office.png", folder / "office.png")
    shutil.copy(rmf / "office.building.yaml", folder / "office.building.yaml")
    shutil.copy(rmf / "office_scan.png", folder / "office_scan.png")
    waypoints = {v[3]: (v[0], v[1]) for v in building["levels"]["L1"]["vertices"]
                 if len(v) > 3 and v[3]}
    world = np.column_stack([drawing_px[:, 0], -drawing_px[:, 1]]) * LEVEL_SCALE
    layout = {"image": "office.png", "nominal_resolution": LEVEL_SCALE,
              "landmarks": [{"id": k + 1, "pixel": [float(u), float(v)],
                             "world": [float(x), float(y), 2.7]}
                            for k, ((u, v), (x, y)) in enumerate(zip(drawing_px, world, strict=True))],
              "labels": [{"id": "coe", "name": "CoE room", "pixel": list(waypoints["coe"])},
                         {"id": "lounge", "name": "Lounge", "pixel": list(waypoints["lounge"])}]}
    (folder / "layout.yaml").write_text(yaml.safe_dump(layout, sort_keys=False))
    (folder / "sensor_map.yaml").write_text(
        f"image: office_scan.png\nresolution: {SCAN_RESOLUTION}\norigin: [0.0, 0.0, 0.0]\n"
        "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    sensor = load_map(folder / "sensor_map.yaml")
    # where the robot stood, in scan pixels: the world positions through traffic-editor's solved
    # scan-layer transform (drawing metres = R(yaw) scale (u, -v) + (tx, -ty))
    tf = building["levels"]["L1"]["layers"]["office_laserscan"]["transform"]
    c, s = np.cos(tf["yaw"]), np.sin(tf["yaw"])
    q = (world - [tf["translation_x"], -tf["translation_y"]]) @ np.array([[c, -s], [s, c]])
    slam_xy = sensor.pixel_to_map(np.column_stack([q[:, 0], -q[:, 1]]) / tf["scale"])
    rng = np.random.default_rng(7)
    vlp_rows, slam_rows = ["t,landmark_id,x,y"], []
    for k in range(len(world)):
        t0 = 10.0 * k
        for t in np.arange(t0, t0 + 5.0, 0.1):
            x, y = world[k] + rng.normal(0, 0.03, 2)
            vlp_rows.append(f"{t + 0.025:.3f},{k + 1},{x:.4f},{y:.4f}")
        for t in np.arange(t0 - 0.5, t0 + 5.5, 0.05):
            x, y = slam_xy[k] + rng.normal(0, 0.008, 2)
            slam_rows.append(f"{t:.3f} {x:.4f} {y:.4f} 0 0 0 0 1")
    (folder / "vlp.csv").write_text("\n".join(vlp_rows) + "\n")
    (folder / "slam.tum").write_text("\n".join(slam_rows) + "\n")
    return {name: folder / name for name in ("layout.yaml", "sensor_map.yaml", "vlp.csv", "slam.tum")}


@pytest.fixture(scope="module")
def office(shared_dir, tmp_path_factory):
    rmf = shared_dir / "data" / "formats" / "rmf"
    if not (rmf / "office.png").is_file():
        pytest.skip("the Open-RMF office drawing is not in ../shared")
    inputs = make_office_inputs(rmf, tmp_path_factory.mktemp("rmf-in"))
    out = tmp_path_factory.mktemp("rmf") / "out"
    cal, _ = calibrate_to_folder(inputs["layout.yaml"], inputs["sensor_map.yaml"],
                                 inputs["vlp.csv"], inputs["slam.tum"], out, CalibrationOptions())
    return inputs, out, cal


def _held_cells(inputs: dict[str, Path], cal) -> np.ndarray:
    """Cells of the calibrated grid holding plan wall pixels (forward map of every one)."""
    layout = load_layout(inputs["layout.yaml"])
    m = cal.calibrated_map
    corners = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    to_px = map_to_pixel(apply(cal.layout_to_map, corners), m.resolution, m.origin, m.height)
    mat = np.eye(3)
    mat[:2, 0], mat[:2, 1], mat[:2, 2] = to_px[1] - to_px[0], to_px[2] - to_px[0], to_px[0]
    code = code_lut(layout.occupied_thresh, layout.free_thresh, False)[layout.image]
    return wall_cells(code, mat, m.image.shape)


def _wall_segments(folder: Path, cal) -> np.ndarray:
    """The building's wall segments in the map frame, shape (S, 2, 2), metres."""
    building = yaml.safe_load((folder / "office.building.yaml").read_text())
    level = building["levels"]["L1"]
    vertices = np.array([[v[0], v[1]] for v in level["vertices"]], dtype=float)
    ends = np.array([[w[0], w[1]] for w in level["walls"]])
    xy = apply(cal.layout_to_map, vertices)
    return np.stack([xy[ends[:, 0]], xy[ends[:, 1]]], axis=1)


def _crossings(a0: np.ndarray, a1: np.ndarray, b0: np.ndarray, b1: np.ndarray) -> np.ndarray:
    """(len(a), len(b)) bool: segment a_i properly intersects segment b_j."""
    def orient(p, q, r):
        return np.sign((q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1])
                       - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0]))
    p, q = a0[:, None, :], a1[:, None, :]
    r, t = b0[None, :, :], b1[None, :, :]
    return (orient(p, q, r) * orient(p, q, t) < 0) & (orient(r, t, p) * orient(r, t, q) < 0)


def test_thin_walls_of_the_office_are_walls_in_the_calibrated_map(office):
    inputs, out, cal = office
    held = _held_cells(inputs, cal)
    plan = load_map(out / "calibrated_map.yaml")
    assert held.sum() > 1000
    kept = np.count_nonzero(plan.image[held] == 0) / held.sum()
    assert kept >= 0.9
    assert cal.wall_cells is not None and cal.wall_cells[0] >= 0.9 * cal.wall_cells[1]
    # all outputs share one grid
    for name in ("aligned_sensor_map.yaml", "fused_map.yaml"):
        other = load_map(out / name)
        assert other.image.shape == plan.image.shape and other.origin == plan.origin
        assert other.resolution == plan.resolution


def test_route_from_the_coe_room_to_the_lounge_crosses_no_wall(office):
    from mapcal.nav.route import plan_route
    from mapcal.semantic.labels import load_labels

    inputs, out, cal = office
    labels = {lab.id: lab for lab in load_labels(out / "labels.yaml")}
    fused = load_map(out / "fused_map.yaml")
    route = plan_route(fused, (labels["coe"].x, labels["coe"].y), (labels["lounge"].x,
                                                                    labels["lounge"].y))
    assert route.reachable
    # the building's own walls (traffic-editor wall segments; doors are separate objects, gaps)
    walls = _wall_segments(inputs["layout.yaml"].parent, cal)
    wp = np.asarray(route.waypoints)[:, :2]
    assert not _crossings(wp[:-1], wp[1:], walls[:, 0], walls[:, 1]).any()
    # a straight line from the CoE room to the lounge does cross walls: the check can fail
    line = np.array([[labels["coe"].x, labels["coe"].y], [labels["lounge"].x, labels["lounge"].y]])
    assert _crossings(line[:1], line[1:], walls[:, 0], walls[:, 1]).any()
    # the labels carry their placement uncertainty
    assert labels["coe"].r95_m is not None and 0 < labels["coe"].r95_m < 1.0
