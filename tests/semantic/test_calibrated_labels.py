"""Labels through a calibration: a synthetic scenario's ground truth vs. what `mapcal calibrate` writes."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from mapcal.cli import main
from mapcal.gridmap import load_map
from mapcal.layout import load_layout
from mapcal.semantic.labels import labels_to_map, load_labels

#: The thesis reports 0.275 m with three key points; labels must do clearly better.
LABEL_TARGET_M = 0.10


@pytest.fixture(scope="module")
def scenario(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("scenario")
    syn, cal = root / "syn", root / "cal"
    assert main(["synth", "--seed", "3", "--out", str(syn)]) == 0
    truth = yaml.safe_load((syn / "ground_truth.yaml").read_text())
    assert main(["calibrate", "--layout", str(syn / "layout.yaml"),
                 "--sensor-map", str(syn / "sensor_map.yaml"),
                 "--vlp", str(syn / "vlp.csv"), "--slam", str(syn / "slam.tum"), "--out", str(cal),
                 "--time-offset", str(truth["time_offset"])]) == 0
    return {"syn": syn, "cal": cal}


def _truth(scenario: dict[str, Path]) -> dict:
    return yaml.safe_load((scenario["syn"] / "ground_truth.yaml").read_text())


def test_true_transform_gives_true_label_poses(scenario: dict[str, Path]) -> None:
    truth = _truth(scenario)
    world_to_layout = np.vstack([np.asarray(truth["world_to_layout"], dtype=float), [0.0, 0.0, 1.0]])
    layout = load_layout(scenario["syn"] / "layout.yaml")
    labels = labels_to_map(layout.labels, np.linalg.inv(world_to_layout))
    assert len(labels) == len(truth["labels"]) > 3
    for lab in labels:
        gt = truth["labels"][lab.id]
        assert math.dist((lab.x, lab.y), gt["world"]) < 1e-3
        if gt.get("yaw") is not None:
            assert math.cos(lab.yaw - gt["yaw"]) == pytest.approx(1.0, abs=1e-9)


def test_calibrated_labels_match_ground_truth(scenario: dict[str, Path]) -> None:
    truth = _truth(scenario)
    cal = yaml.safe_load((scenario["cal"] / "calibration.yaml").read_text())
    assert cal["world_to_map"] == {"x": 0.0, "y": 0.0, "yaw": 0.0}      # map frame = world frame
    layout = load_layout(scenario["syn"] / "layout.yaml")
    carried = {lab.id: lab for lab in labels_to_map(layout.labels, cal["layout_to_map"])}
    written = load_labels(scenario["cal"] / "labels.yaml")
    assert {lab.id for lab in written} == set(truth["labels"])
    occ_map = load_map(scenario["cal"] / "calibrated_map.yaml")
    grid = occ_map.to_occupancy_grid()
    errors = []
    for lab in written:
        gt = truth["labels"][lab.id]
        c = carried[lab.id]
        errors.append(math.dist((c.x, c.y), gt["world"]))
        if gt.get("yaw") is not None:
            assert abs(math.remainder(lab.yaw - gt["yaw"], math.tau)) < 0.01
        if (lab.x, lab.y) == (c.x, c.y):
            assert math.dist((lab.x, lab.y), gt["world"]) < LABEL_TARGET_M
        else:   # moved off furniture: to a free cell, not far
            r, col = occ_map.map_to_cell(np.array([[lab.x, lab.y]]))[0]
            assert grid[r, col] == 0
            assert math.dist((lab.x, lab.y), (c.x, c.y)) < 1.5
    assert max(errors) < LABEL_TARGET_M
