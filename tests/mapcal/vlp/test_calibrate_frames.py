"""``mapcal calibrate --frames``: camera VLP straight into calibration, on the demo's rendered frames.

The demo scenario (maps/demo, written by ``mapcal synth --camera-frames``) has the
ceiling-camera frames of its tour; the label errors are measured against its
ground truth.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import yaml

from mapcal.cli import main
from mapcal.demo_data import demo_scenario_dir

DEMO = demo_scenario_dir()
CAM = DEMO / "camera"


def _offset() -> str:
    return str(yaml.safe_load((DEMO / "ground_truth.yaml").read_text())["time_offset"])


def _base(out: Path) -> list[str]:
    return ["calibrate", "--layout", str(DEMO / "layout.yaml"), "--sensor-map",
            str(DEMO / "sensor_map.yaml"), "--slam", str(DEMO / "slam.tum"), "--time-offset",
            _offset(), "--out", str(out)]


def _camera(cam: Path = CAM) -> list[str]:
    return ["--frames", str(cam / "frames"), "--camera", str(cam / "camera.yaml"), "--leds",
            str(cam / "leds.yaml"), "--tilt", str(cam / "tilt.csv")]


def _label_errors(out: Path) -> dict[str, float]:
    truth = yaml.safe_load((DEMO / "ground_truth.yaml").read_text())["labels"]
    labels = yaml.safe_load((out / "labels.yaml").read_text())["labels"]
    return {str(lab["id"]): float(np.hypot(*(np.array(lab["pose"][:2])
                                            - truth[str(lab["id"])]["world"])))
            for lab in labels}


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    tmp = tmp_path_factory.mktemp("calframes")
    out = {"frames": tmp / "frames_cal", "two_step": tmp / "two_step_cal",
           "recorded": tmp / "recorded_cal"}
    assert main([*_base(out["frames"]), *_camera()]) == 0
    vlp = tmp / "vlp" / "vlp.csv"
    assert main(["vlp", *_camera(), "--out", str(vlp)]) == 0
    assert main([*_base(out["two_step"]), "--vlp", str(vlp)]) == 0
    assert main([*_base(out["recorded"]), "--vlp", str(DEMO / "vlp.csv")]) == 0
    out["vlp"] = vlp
    return out


def test_frames_give_what_frames_then_vlp_then_calibrate_give(runs: dict[str, Path]) -> None:
    assert (runs["frames"] / "vlp.csv").read_bytes() == runs["vlp"].read_bytes()
    a, b = _label_errors(runs["frames"]), _label_errors(runs["two_step"])
    assert a.keys() == b.keys() and len(a) >= 20
    assert max(abs(a[k] - b[k]) for k in a) < 1e-3
    report = (runs["frames"] / "report.md").read_text()
    assert "camera VLP" in report and "vlp.csv" in report


def test_label_errors_are_those_of_the_recorded_vlp_stream(runs: dict[str, Path]) -> None:
    """Within 20 % (+ 1 cm) of calibrating with the scenario's own VLP (truth + 3 cm noise)."""
    ours = np.array(list(_label_errors(runs["frames"]).values()))
    base = np.array(list(_label_errors(runs["recorded"]).values()))
    assert np.median(ours) <= 1.2 * np.median(base) + 0.01
    assert np.median(ours) <= 0.05 and ours.max() <= 0.15


def _fails(args: list[str], capsys: pytest.CaptureFixture[str], *words: str) -> None:
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err, err
    for w in words:
        assert w in err, err


def test_bad_camera_input_is_one_line_and_writes_nothing(tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    cam = tmp_path / "cam"
    shutil.copytree(CAM, cam)
    lines = (cam / "camera.yaml").read_text().splitlines()
    (cam / "camera.yaml").write_text("\n".join(x for x in lines if not x.startswith("row_time_s")))
    out = tmp_path / "out"
    _fails([*_base(out), *_camera(cam)], capsys, "row_time_s")
    assert not out.exists()
    _fails([*_base(out), *_camera(), "--vlp", str(DEMO / "vlp.csv")], capsys, "--vlp", "--frames")
    _fails([*_base(out), "--frames", str(CAM / "frames")], capsys, "--camera")
    _fails([*_base(out), "--vlp", str(DEMO / "vlp.csv"), "--camera", str(CAM / "camera.yaml")],
           capsys, "--camera", "--frames")
    _fails([*_base(CAM / "x"), *_camera()], capsys, "--out")       # never inside an input
    assert not out.exists()


def _drop_key(cam: Path) -> None:
    lines = (cam / "camera.yaml").read_text().splitlines()
    (cam / "camera.yaml").write_text("\n".join(x for x in lines if not x.startswith("image_width")))


def _cyclic_twin(cam: Path) -> None:
    data = yaml.safe_load((cam / "leds.yaml").read_text())
    code = data["leds"][0]["code"]
    data["leds"][1]["code"] = code[2:] + code[:2]
    (cam / "leds.yaml").write_text(yaml.safe_dump(data))


def _no_diameter(cam: Path) -> None:
    lines = (cam / "leds.yaml").read_text().splitlines()
    k = next(i for i, x in enumerate(lines) if "diameter_m" in x)
    (cam / "leds.yaml").write_text("\n".join(lines[:k] + lines[k + 1:]) + "\n")


def _not_an_image(cam: Path) -> None:
    first = sorted((cam / "frames").iterdir())[0]
    first.write_text("not a picture\n")


def _short_tilt(cam: Path) -> None:
    lines = (cam / "tilt.csv").read_text().splitlines()
    (cam / "tilt.csv").write_text("\n".join(lines[:-4]) + "\n")


@pytest.mark.parametrize(("spoil", "word"), [
    (_drop_key, "image_width"), (_cyclic_twin, "cyclic shift"), (_no_diameter, "diameter_m"),
    (_not_an_image, "cannot be decoded"), (_short_tilt, "tilt does not cover")])
def test_the_issue_s_bad_inputs_through_calibrate_frames(
        tmp_path: Path, spoil: Callable[[Path], None], word: str,
        capsys: pytest.CaptureFixture[str]) -> None:
    cam = tmp_path / "cam"
    shutil.copytree(CAM, cam)
    spoil(cam)
    out = tmp_path / "out"
    _fails([*_base(out), *_camera(cam)], capsys, word)
    assert not out.exists()
