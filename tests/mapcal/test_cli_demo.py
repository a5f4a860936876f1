"""``mapcal demo``: the whole job on the embedded scenario, checked against its ground truth."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from mapcal.atomic import MARKER
from mapcal.cli import main
from mapcal.demo_data import demo_scenario_dir

CALIBRATION_FILES = {"calibration.yaml", "calibrated_map.yaml", "calibrated_map.pgm",
                     "aligned_sensor_map.yaml", "aligned_sensor_map.pgm", "fused_map.yaml",
                     "fused_map.pgm", "overlay.png", "labels.yaml", "report.md"}
ROUTE_FILES = {"route.csv", "route.json", "route.png"}


@pytest.fixture(scope="module")
def demo_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo") / "out"
    assert main(["demo", "--out", str(out)]) == 0
    return out


def test_writes_every_output(demo_out):
    assert {p.name for p in demo_out.iterdir()} == CALIBRATION_FILES | ROUTE_FILES | {MARKER}


def test_labels_match_ground_truth(demo_out):
    truth = yaml.safe_load((demo_scenario_dir() / "ground_truth.yaml").read_text())
    labels = yaml.safe_load((demo_out / "labels.yaml").read_text())["labels"]
    errors = [np.hypot(*(np.array(lab["pose"][:2]) - truth["labels"][str(lab["id"])]["world"]))
              for lab in labels]
    assert len(errors) == len(truth["labels"])
    assert np.median(errors) <= 0.05 and max(errors) <= 0.15


def test_route_reaches_d49_from_landmark_1(demo_out):
    route = json.loads((demo_out / "route.json").read_text())
    truth = yaml.safe_load((demo_scenario_dir() / "ground_truth.yaml").read_text())
    lm1 = next(lm for lm in yaml.safe_load((demo_scenario_dir() / "layout.yaml").read_text())
               ["landmarks"] if str(lm["id"]) == "1")
    assert route["goal"]["id"] == "D49" and route["reachable"]
    assert np.hypot(route["start"]["x"] - lm1["world"][0], route["start"]["y"] - lm1["world"][1]) < 0.1
    d49 = truth["labels"]["D49"]["world"]
    assert np.hypot(route["waypoints"][-1][0] - d49[0], route["waypoints"][-1][1] - d49[1]) < 0.15
    sim = route["simulation"]
    assert sim["arrived"] and sim["collisions"] == 0 and sim["final_error_m"] <= 0.1
    assert "## Route" in (demo_out / "report.md").read_text()


def test_refuses_non_empty_out_without_force(tmp_path, capsys):
    (tmp_path / "keep.txt").write_text("x")
    assert main(["demo", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "--force" in err and err.count("\n") == 1
    assert [p.name for p in tmp_path.iterdir()] == ["keep.txt"]


def test_unknown_query_is_one_line_error(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["demo", "--out", str(out), "--query", "go to the moon"]) == 2
    assert capsys.readouterr().err.startswith("error: ") and not out.exists()


def test_installed_command_finds_the_demo_from_any_folder(tmp_path):
    """Run as a user does, outside the checkout: the demo scenario must come with the install."""
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "mapcal", "demo", "--out", "out"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "out" / "route.json").is_file() and "arrived" in proc.stdout


def test_from_frames_starts_from_the_demo_camera_frames(tmp_path, capsys):
    """`mapcal demo --from-frames`: camera VLP on maps/demo/camera, then the same job."""
    out = tmp_path / "out"
    assert main(["demo", "--from-frames", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "camera VLP: 24 frames" in printed
    assert {p.name for p in out.iterdir()} == CALIBRATION_FILES | ROUTE_FILES | {MARKER, "vlp.csv"}
    truth = yaml.safe_load((demo_scenario_dir() / "ground_truth.yaml").read_text())
    fixes = np.genfromtxt(out / "vlp.csv", delimiter=",", names=True, dtype=None, encoding="ascii")
    lights = {str(lm["id"]): lm["world"] for lm in
              yaml.safe_load((demo_scenario_dir() / "layout.yaml").read_text())["landmarks"]}
    assert len(fixes) >= 20
    for row in fixes:   # the robot is under the light it names (within the camera's view)
        assert np.hypot(row["x"] - lights[str(row["landmark_id"])][0],
                        row["y"] - lights[str(row["landmark_id"])][1]) < 0.6
    labels = yaml.safe_load((out / "labels.yaml").read_text())["labels"]
    errors = [np.hypot(*(np.array(lab["pose"][:2]) - truth["labels"][str(lab["id"])]["world"]))
              for lab in labels]
    assert np.median(errors) <= 0.05 and max(errors) <= 0.15
    route = json.loads((out / "route.json").read_text())
    assert route["reachable"] and route["simulation"]["arrived"]
