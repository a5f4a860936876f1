"""``mapcal synth --camera-frames``: ceiling-camera frames of the tour, checked against the scenario."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from mapcal.cli import main
from mapcal.vlp.camera import read_camera
from mapcal.vlp.frames import list_frames
from mapcal.vlp.leds import read_leds

ARGS = ["--seed", "7", "--width", "12", "--height", "9", "--camera-frames", "--frame-size",
        "320x240", "--frame-rate", "2"]


@pytest.fixture(scope="module")
def scenario(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("synthcam") / "s"
    assert main(["synth", *ARGS, "--out", str(out)]) == 0
    return out


def _truth(folder: Path) -> np.ndarray:
    return np.genfromtxt(folder / "camera" / "truth.csv", delimiter=",", names=True, dtype=None,
                         encoding="ascii")


def test_camera_files_describe_the_scenario(scenario: Path) -> None:
    cam = read_camera(scenario / "camera" / "camera.yaml")
    assert (cam.width, cam.height) == (320, 240)
    leds = read_leds(scenario / "camera" / "leds.yaml")
    marks = yaml.safe_load((scenario / "layout.yaml").read_text())["landmarks"]
    assert [led.id for led in leds] == [str(m["id"]) for m in marks]
    for led, m in zip(leds, marks, strict=True):
        np.testing.assert_allclose(led.world, m["world"], atol=1e-3)


def test_frames_only_with_a_light_in_view_at_most_at_the_rate(scenario: Path) -> None:
    frames = list_frames(scenario / "camera" / "frames")
    assert len(frames.t) >= 5 and np.all(np.diff(frames.t) >= 0.5 - 1e-6)
    truth = _truth(scenario)
    for t in frames.t:
        rows = truth[np.abs(truth["frame_t"] - t) < 1e-6]
        assert rows.size and rows["visible_fraction"].max() >= 0.35   # a light's centre in view


def test_frame_times_are_on_the_vlp_clock(scenario: Path) -> None:
    """Where the scenario's own VLP stream has a fix within 0.05 s of a frame's LED, the truth
    positions agree (3 cm VLP noise, 0.2 m/s robot)."""
    truth = _truth(scenario)
    vlp = np.genfromtxt(scenario / "vlp.csv", delimiter=",", names=True)
    checked = 0
    for row in truth[truth["visible_fraction"] > 0.9]:
        same = vlp[vlp["landmark_id"] == float(row["landmark_id"])]
        k = int(np.argmin(np.abs(same["t"] - row["t"]))) if len(same) else -1
        if k >= 0 and abs(same["t"][k] - row["t"]) < 0.05:
            assert np.hypot(same["x"][k] - row["x"], same["y"][k] - row["y"]) < 0.15
            checked += 1
    assert checked >= 3


@pytest.mark.parametrize(("option", "value", "word"), [
    ("--frame-size", "8x8", "--frame-size"), ("--frame-size", "4096x3072", "--frame-size"),
    ("--frame-rate", "100", "--frame-rate"), ("--frame-rate", "0", "--frame-rate")])
def test_bad_camera_options_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                         option: str, value: str, word: str) -> None:
    out = tmp_path / "s"
    assert main(["synth", "--seed", "1", "--camera-frames", option, value, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err and word in err
    assert not out.exists()
