"""``mapcal vlp`` end to end on rendered frames, and its bad-input errors (exit 2, one line)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from mapcal.cli import main
from mapcal.keypoints import read_vlp_csv
from mapcal.vlp.render import render_dataset

from .vlp_fixtures import small_camera, small_leds, views_under


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("vlpdata")
    leds = small_leds(3)
    render_dataset(folder, small_camera(), leds, views_under(leds, np.random.default_rng(7), 6),
                   seed=3)
    return folder


def _copy(dataset: Path, tmp_path: Path) -> Path:
    dst = tmp_path / "in"
    shutil.copytree(dataset, dst)
    return dst


def _args(d: Path, out: Path, tilt: bool = True) -> list[str]:
    args = ["vlp", "--frames", str(d / "frames"), "--camera", str(d / "camera.yaml"),
            "--leds", str(d / "leds.yaml"), "--out", str(out)]
    return args + (["--tilt", str(d / "tilt.csv")] if tilt else [])


def test_frames_to_vlp_csv_match_the_truth(dataset: Path, tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "vlp.csv"
    assert main(_args(dataset, out)) == 0
    printed = capsys.readouterr().out
    assert "frames read: 6" in printed and "frames without a decodable LED" in printed
    assert out.read_text().splitlines()[0] == "t,landmark_id,x,y,z"
    obs = read_vlp_csv(out)                       # what `mapcal calibrate --vlp` reads
    truth = np.genfromtxt(dataset / "truth.csv", delimiter=",", names=True, dtype=None,
                          encoding="ascii")
    assert len(obs.t) >= 5
    for t, lid, xy in zip(obs.t, obs.landmark_id, obs.xy, strict=True):
        row = truth[(truth["landmark_id"].astype(str) == lid)
                    & (np.abs(truth["t"] - t) < 0.005)]
        assert len(row) == 1
        assert np.hypot(row["x"][0] - xy[0], row["y"][0] - xy[1]) < 0.02


def _fails(args: list[str], capsys: pytest.CaptureFixture[str], *words: str) -> str:
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err
    for w in words:
        assert w in err, err
    return err


def test_camera_missing_a_key(dataset: Path, tmp_path: Path,
                              capsys: pytest.CaptureFixture[str]) -> None:
    d = _copy(dataset, tmp_path)
    text = (d / "camera.yaml").read_text().splitlines()
    (d / "camera.yaml").write_text("\n".join(x for x in text if not x.startswith("row_time_s")))
    out = tmp_path / "vlp.csv"
    _fails(_args(d, out), capsys, "row_time_s", "camera.yaml")
    assert not out.exists()


def test_codes_equal_under_cyclic_shift(dataset: Path, tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    d = _copy(dataset, tmp_path)
    leds = small_leds(3)
    code = leds[0].code
    text = (d / "leds.yaml").read_text().replace(leds[1].code, code[3:] + code[:3])
    (d / "leds.yaml").write_text(text)
    out = tmp_path / "vlp.csv"
    _fails(_args(d, out), capsys, "cyclic shift", "leds.yaml")
    assert not out.exists()


def test_led_without_diameter(dataset: Path, tmp_path: Path,
                              capsys: pytest.CaptureFixture[str]) -> None:
    d = _copy(dataset, tmp_path)
    text = (d / "leds.yaml").read_text()
    (d / "leds.yaml").write_text(text.replace("  diameter_m: 0.175\n", "", 1))
    out = tmp_path / "vlp.csv"
    _fails(_args(d, out), capsys, "diameter_m")
    assert not out.exists()


def test_non_image_named_like_a_frame(dataset: Path, tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    d = _copy(dataset, tmp_path)
    (d / "frames" / "1000.100000.png").write_text("not a picture\n")
    out = tmp_path / "vlp.csv"
    _fails(_args(d, out), capsys, "1000.100000.png", "cannot be decoded")
    assert not out.exists()


def test_tilt_not_covering_the_frames(dataset: Path, tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    d = _copy(dataset, tmp_path)
    lines = (d / "tilt.csv").read_text().splitlines()
    (d / "tilt.csv").write_text("\n".join(lines[:-4]) + "\n")   # last frames uncovered
    out = tmp_path / "vlp.csv"
    _fails(_args(d, out), capsys, "tilt does not cover frame time")
    assert not out.exists()


def test_without_tilt_a_single_led_gives_no_yaw(dataset: Path, tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "vlp.csv"
    _fails(_args(dataset, out, tilt=False), capsys, "--tilt", "yaw")
    assert not out.exists()


def test_out_is_never_an_input_nor_overwritten(dataset: Path, tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    d = _copy(dataset, tmp_path)
    before = (d / "tilt.csv").read_bytes()
    _fails(_args(d, d / "tilt.csv"), capsys, "--out")
    assert (d / "tilt.csv").read_bytes() == before
    _fails(_args(d, d / "frames" / "x.csv"), capsys, "--frames")
    existing = tmp_path / "old.csv"
    existing.write_text("keep\n")
    _fails(_args(d, existing), capsys, "--force")
    assert existing.read_text() == "keep\n"


def test_no_led_decoded_in_any_frame_is_an_error_and_writes_nothing(
        dataset: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Frames of LEDs whose codes are not the database's: an empty stream is refused here, not
    written for calibrate to refuse later."""
    d = _copy(dataset, tmp_path)
    frames = sorted((d / "frames").iterdir())
    for f in frames:                      # black frames: nothing to detect, nothing to decode
        import cv2

        cv2.imwrite(str(f), np.zeros((small_camera().height, small_camera().width), np.uint8))
    out = tmp_path / "vlp.csv"
    _fails(_args(d, out), capsys, "no LED was decoded", f"{len(frames)} frames")
    assert not out.exists()


def test_out_in_a_missing_folder_is_created(dataset: Path, tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    """Like every other output: missing folders are made, and removed again on failure."""
    out = tmp_path / "new" / "deeper" / "vlp.csv"
    assert main(_args(dataset, out)) == 0
    assert out.read_text().startswith("t,landmark_id,x,y,z\n")
    d = _copy(dataset, tmp_path)
    (d / "frames" / "1000.100000.png").write_text("not a picture\n")
    failed = tmp_path / "other" / "vlp.csv"
    _fails(_args(d, failed), capsys, "cannot be decoded")
    assert not (tmp_path / "other").exists()
    blocker = tmp_path / "file.txt"
    blocker.write_text("x")
    _fails(_args(dataset, blocker / "vlp.csv"), capsys, "is a file")
