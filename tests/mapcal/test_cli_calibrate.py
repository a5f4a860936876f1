"""``mapcal calibrate`` end to end on a fresh synthetic scenario, and every kind of bad input."""

from __future__ import annotations

import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from mapcal.atomic import MARKER
from mapcal.cli import main
from mapcal.gridmap import load_map
from mapcal.synth import SynthParams, generate, write_scenario

OUTPUTS = {"calibration.yaml", "calibrated_map.yaml", "calibrated_map.pgm",
           "aligned_sensor_map.yaml", "aligned_sensor_map.pgm", "fused_map.yaml", "fused_map.pgm",
           "overlay.png", "labels.yaml", "report.md"}
CAL_KEYS = ["method", "model", "resolution", "layout_to_map", "slam_to_map", "world_to_map",
            "sensor_rotation_deg", "layout_scale", "keypoints", "rms_residual_m",
            "unpaired_observations"]


@pytest.fixture(scope="module")
def scenario_dir(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("scenario")
    write_scenario(generate(SynthParams(seed=11, landmarks=3, layout_kind="floormap")), folder)
    return folder


@pytest.fixture()
def case(scenario_dir, tmp_path) -> Path:
    """A private copy of the scenario to spoil."""
    dst = tmp_path / "in"
    shutil.copytree(scenario_dir, dst)
    return dst


def _args(folder: Path, out: Path, *extra: str) -> list[str]:
    truth = yaml.safe_load((folder / "ground_truth.yaml").read_text())
    return ["calibrate", "--layout", str(folder / "layout.yaml"),
            "--sensor-map", str(folder / "sensor_map.yaml"), "--vlp", str(folder / "vlp.csv"),
            "--slam", str(folder / "slam.tum"), "--out", str(out),
            "--time-offset", str(truth["time_offset"]), *extra]


def test_end_to_end_label_errors_from_the_written_files(scenario_dir, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(_args(scenario_dir, out)) == 0
    assert "wrote" in capsys.readouterr().out
    assert {p.name for p in out.iterdir()} == OUTPUTS | {MARKER}
    truth = yaml.safe_load((scenario_dir / "ground_truth.yaml").read_text())
    labels = yaml.safe_load((out / "labels.yaml").read_text())
    assert labels["frame"] == "map"
    errors = [np.hypot(*(np.array(lab["pose"][:2]) - truth["labels"][str(lab["id"])]["world"]))
              for lab in labels["labels"]]
    assert len(errors) == len(truth["labels"])
    assert np.median(errors) < 0.05 and max(errors) < 0.2
    cal = yaml.safe_load((out / "calibration.yaml").read_text())
    assert [k for k in CAL_KEYS if k not in cal] == []
    assert cal["method"] == "lsq" and cal["model"] in ("similarity", "axis-scale")
    corner_px = np.array([c["layout_px"] for c in truth["corners"]])
    corner_w = np.array([c["world"] for c in truth["corners"]])
    m = np.array(cal["layout_to_map"])
    corner_err = np.hypot(*((corner_px @ m[:2, :2].T + m[:2, 2]) - corner_w).T)
    assert np.median(corner_err) < 0.05
    w2s, s2m = truth["world_to_slam"], cal["slam_to_map"]
    assert abs((w2s["yaw"] + s2m["yaw"] + np.pi) % (2 * np.pi) - np.pi) < 0.01
    plan = load_map(out / "calibrated_map.yaml")
    sensor = load_map(scenario_dir / "sensor_map.yaml")
    assert plan.resolution == sensor.resolution and plan.origin[2] == 0.0
    aligned = np.asarray(__import__("cv2").imread(str(out / "aligned_sensor_map.pgm"), 0))
    assert aligned.shape == plan.image.shape
    known_in = np.count_nonzero(sensor.to_occupancy_grid() != -1)
    known_out = np.count_nonzero(aligned != 205)
    assert 0.9 < known_out / known_in < 1.1                 # no known sensor cell is lost
    both = (plan.image < 100) & (aligned < 100)            # walls agree where both see them
    assert both.sum() > 0.3 * min((plan.image < 100).sum(), (aligned < 100).sum())


def test_fast_warp_and_resolution_option(scenario_dir, tmp_path):
    out = tmp_path / "out"
    assert main(_args(scenario_dir, out, "--warp", "fast", "--resolution", "0.1",
                      "--method", "thesis")) == 0
    assert load_map(out / "calibrated_map.yaml").resolution == 0.1
    cal = yaml.safe_load((out / "calibration.yaml").read_text())
    assert cal["method"] == "thesis" and cal["resolution"] == 0.1


def _fails(argv: list[str], out: Path, capsys, *needles: str) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err
    for needle in needles:
        assert needle in err, err
    assert not out.exists() or not any(out.iterdir())
    assert not any(p.name.startswith(".mapcal-") for p in out.parent.iterdir())
    return err


def test_no_pairing_names_both_time_ranges(case, tmp_path, capsys):
    out = tmp_path / "out"
    argv = _args(case, out)
    argv[argv.index("--time-offset") + 1] = "-5000"
    _fails(argv, out, capsys, "VLP times", "SLAM times", "--time-offset")


def test_a_bag_that_would_not_be_read_is_refused(case, tmp_path, capsys):
    # both streams as files: a --bag (here one that does not even exist) was silently dropped
    out = tmp_path / "out"
    _fails(_args(case, out, "--bag", str(tmp_path / "nobag.bag")), out, capsys,
           "would not be read", "drop --bag")


def test_unknown_landmark_ids(case, tmp_path, capsys):
    vlp = (case / "vlp.csv").read_text().splitlines()
    header = vlp[0].split(",")
    k = header.index("landmark_id")
    rows = [r.split(",") for r in vlp[1:]]
    for r in rows:
        if r[k] != "1":
            r[k] = "77"
    (case / "vlp.csv").write_text("\n".join([vlp[0]] + [",".join(r) for r in rows]) + "\n")
    out = tmp_path / "out"
    _fails(_args(case, out), out, capsys, "at least 2 landmarks")


@pytest.mark.parametrize(("name", "text", "needle"), [
    ("vlp.csv", "t,landmark_id,x,y\n1,1,nan,2\n", "column 'x'"),
    ("vlp.csv", "t,landmark_id,x\n1,1,2\n", "lacks column"),
    ("vlp.csv", "", "empty"),
    ("slam.tum", "", "empty"),
    ("slam.tum", "1 2 3 0 0 0 0 inf\n", "finite"),
    ("slam.tum", "1 2 3\n", "exactly 8"),
    ("sensor_map.yaml", "image: sensor_map.pgm\nresolution: -1\n", "sensor_map.yaml"),
    ("sensor_map.pgm", "P5 garbage", "sensor_map"),
    ("floor.png", "not a png", "floor.png"),
    ("layout.yaml", "image: floor.png\nlandmarks: 3\n", "landmarks"),
])
def test_bad_files(case, tmp_path, capsys, name, text, needle):
    (case / name).write_text(text)
    out = tmp_path / "out"
    _fails(_args(case, out), out, capsys, needle)


def test_coincident_and_collinear_landmarks(case, tmp_path, capsys):
    lay = yaml.safe_load((case / "layout.yaml").read_text())
    good = yaml.safe_dump(lay)
    lay["landmarks"][1]["pixel"] = lay["landmarks"][0]["pixel"]
    (case / "layout.yaml").write_text(yaml.safe_dump(lay))
    out = tmp_path / "out"
    _fails(_args(case, out), out, capsys, "same floor-plan pixel")
    lay = yaml.safe_load(good)
    p0, p1 = np.array(lay["landmarks"][0]["pixel"]), np.array(lay["landmarks"][1]["pixel"])
    lay["landmarks"][2]["pixel"] = (0.5 * (p0 + p1)).tolist()
    (case / "layout.yaml").write_text(yaml.safe_dump(lay))
    _fails(_args(case, out, "--model", "axis-scale"), out, capsys, "AxisScaleTransform")


def test_mirrored_landmark_marks_are_refused(case, tmp_path, capsys):
    lay = yaml.safe_load((case / "layout.yaml").read_text())
    height = cv2.imread(str(case / lay["image"]), cv2.IMREAD_GRAYSCALE).shape[0]
    for lm in lay["landmarks"]:          # the marks flipped upside down on the same image
        lm["pixel"][1] = height - 1 - lm["pixel"][1]
    (case / "layout.yaml").write_text(yaml.safe_dump(lay))
    out = tmp_path / "out"
    _fails(_args(case, out), out, capsys, "mirror image")


def test_ransac_with_three_landmarks_records_least_squares(scenario_dir, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(_args(scenario_dir, out, "--method", "ransac", "--warp", "fast")) == 0
    assert "needs at least 4 landmarks" in capsys.readouterr().out
    assert yaml.safe_load((out / "calibration.yaml").read_text())["method"] == "lsq"


def test_unsorted_and_duplicate_timestamps_are_handled_and_reported(case, tmp_path):
    lines = (case / "slam.tum").read_text().splitlines()
    body = [ln for ln in lines if not ln.startswith("#")]
    body = body[::-1] + body[:10]
    (case / "slam.tum").write_text("\n".join(body) + "\n")
    vlp = (case / "vlp.csv").read_text().splitlines()
    (case / "vlp.csv").write_text("\n".join([vlp[0]] + vlp[1:][::-1]) + "\n")
    out = tmp_path / "out"
    assert main(_args(case, out)) == 0
    report = (out / "report.md").read_text()
    assert "out of time order: sorted" in report and "repeated a timestamp" in report


def test_output_folder_rules(scenario_dir, tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("x")
    _fails_keep = main(_args(scenario_dir, out))
    assert _fails_keep == 2 and "--force" in capsys.readouterr().err
    assert (out / "keep.txt").exists()
    assert main(_args(scenario_dir, out, "--force")) == 2  # not a folder mapcal wrote
    assert "mapcal wrote" in capsys.readouterr().err and (out / "keep.txt").exists()
    (out / "keep.txt").unlink()
    assert main(_args(scenario_dir, out)) == 0  # an empty folder is used
    (out / "report.md").write_text("edited")
    assert main(_args(scenario_dir, out, "--max-dt", "-1", "--force")) == 2
    assert "--max-dt" in capsys.readouterr().err and (out / "report.md").read_text() == "edited"
    assert main(_args(scenario_dir, out, "--force")) == 0
    assert {p.name for p in out.iterdir()} == OUTPUTS | {MARKER}


def test_help(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["calibrate", "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    for opt in ("--method", "--model", "--warp", "--max-dt", "--time-offset", "--resolution", "--force"):
        assert opt in text
    assert "VLP clock minus SLAM clock" in text


# ------------------------------------------------------------------ the installed tool explains itself

def test_calibrate_accepts_max_pixels_which_the_size_error_suggests(case, tmp_path, capsys):
    code = main(_args(case, tmp_path / "out", "--max-pixels", "1000"))
    err = capsys.readouterr().err
    assert code == 2 and "--max-pixels" in err and "mapcal calibrate" in err
    n = int(err.split("MAPCAL_MAX_PIXELS=")[1].split()[0])
    assert main(_args(case, tmp_path / "out2", "--max-pixels", str(n * 4))) == 0


def test_calibrate_help_shows_input_formats(capsys):
    with pytest.raises(SystemExit):
        main(["calibrate", "--help"])
    text = capsys.readouterr().out
    assert "t,landmark_id,x,y" in text and "t tx ty tz qx qy qz qw" in text
    assert "mapcal calibrate --layout layout.yaml" in text and "mapcal formats" in text


def test_formats_command_prints_the_shipped_formats_doc(capsys, repo_dir):
    assert main(["formats"]) == 0
    assert capsys.readouterr().out == (repo_dir / "docs" / "formats.md").read_text(encoding="utf-8")


def test_ros_hand_off_files(scenario_dir, tmp_path):
    out = tmp_path / "out"
    assert main(_args(scenario_dir, out)) == 0
    aligned = load_map(out / "aligned_sensor_map.yaml")
    plan = load_map(out / "calibrated_map.yaml")
    assert aligned.origin == plan.origin and aligned.shape == plan.shape
    cal = yaml.safe_load((out / "calibration.yaml").read_text())
    s2m = cal["slam_to_map"]
    report = (out / "report.md").read_text()
    ros1 = next(line for line in report.splitlines() if line.startswith("rosrun tf "))
    parts = ros1.split()
    assert parts[:3] == ["rosrun", "tf", "static_transform_publisher"]
    x, y, z, yaw, pitch, roll = map(float, parts[3:9])
    assert (x, y, yaw) == pytest.approx((s2m["x"], s2m["y"], s2m["yaw"]), abs=1e-6)
    assert (z, pitch, roll) == (0, 0, 0) and parts[9:] == ["map", "slam_map", "100"]
    ros2 = next(line for line in report.splitlines() if line.startswith("ros2 run tf2_ros "))
    assert f"--yaw {parts[6]}" in ros2 and "--frame-id map --child-frame-id slam_map" in ros2


def test_sensor_map_free_thresh_025_is_warned_about(case, tmp_path, capsys):
    yml = case / "sensor_map.yaml"
    yml.write_text(yml.read_text().replace("free_thresh: 0.196", "free_thresh: 0.25"))
    assert main(_args(case, tmp_path / "out")) == 0
    out = capsys.readouterr().out
    assert "warning: " in out and "as FREE" in out and "free_thresh: 0.196" in out
    assert "as FREE" in (tmp_path / "out" / "report.md").read_text()
