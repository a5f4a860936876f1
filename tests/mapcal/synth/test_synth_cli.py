"""``mapcal synth``: files and keys as docs/formats.md, bad options, determinism."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from mapcal.atomic import MARKER
from mapcal.cli import main
from mapcal.synth.scenario import FILES

from .conftest import SMALL, write_scenario


def test_writes_every_file(scenario: Path):
    assert sorted(p.name for p in scenario.iterdir()) == sorted([*FILES, MARKER])


def test_layout_yaml_follows_design_4_2(scenario: Path):
    lay = yaml.safe_load((scenario / "layout.yaml").read_text())
    assert set(lay) == {"image", "nominal_resolution", "occupied_thresh", "free_thresh",
                        "landmarks", "labels"}
    assert (scenario / lay["image"]).is_file()
    assert (lay["occupied_thresh"], lay["free_thresh"]) == (0.65, 0.196)
    ids = [lm["id"] for lm in lay["landmarks"]]
    assert ids == list(range(1, len(ids) + 1))
    for lm in lay["landmarks"]:
        assert set(lm) == {"id", "pixel", "world"} and len(lm["pixel"]) == 2 and len(lm["world"]) == 3
    for lab in lay["labels"]:
        assert {"id", "name", "pixel"} <= set(lab) <= {"id", "name", "pixel", "yaw_deg", "aliases"}
    by_id = {lab["id"]: lab for lab in lay["labels"]}
    assert {"D49", "D50"} <= set(by_id)
    assert by_id["D49"]["name"] == "Johnny's cubicle" and by_id["D49"]["aliases"] == ["johnny"]
    assert by_id["D50"]["aliases"] == ["frederick"]


def test_ground_truth_has_design_6_4_keys(scenario: Path):
    gt = yaml.safe_load((scenario / "ground_truth.yaml").read_text())
    assert set(gt["world_to_slam"]) == {"x", "y", "yaw"}
    assert isinstance(gt["time_offset"], float) and abs(gt["time_offset"]) < 0.5
    lay = yaml.safe_load((scenario / "layout.yaml").read_text())
    assert set(gt["labels"]) == {lab["id"] for lab in lay["labels"]}
    for entry in [*gt["labels"].values(), *gt["corners"]]:
        assert {"world", "slam", "layout_px"} <= set(entry)
        assert all(len(entry[k]) == 2 for k in ("world", "slam", "layout_px"))
    assert len(gt["corners"]) >= 10
    assert np.asarray(gt["world_to_layout"]).shape == (2, 3)
    assert gt["params"]["seed"] in (7, 21)


def test_streams_follow_design_4_3_and_4_4(scenario: Path):
    head = (scenario / "vlp.csv").read_text().splitlines()[0]
    assert head == "t,landmark_id,x,y"
    vlp = np.loadtxt(scenario / "vlp.csv", delimiter=",", skiprows=1)
    assert vlp.shape[1] == 4 and len(vlp) > 50
    tum = np.loadtxt(scenario / "slam.tum", comments="#")
    assert tum.shape[1] == 8
    assert np.all(np.diff(tum[:, 0]) > 0)
    np.testing.assert_allclose(np.diff(tum[:, 0]), 0.05, atol=1e-6)   # 20 Hz
    np.testing.assert_allclose(np.linalg.norm(tum[:, 4:8], axis=1), 1.0, atol=1e-6)
    assert np.all(tum[:, 3] == 0) and np.all(tum[:, 4:6] == 0)


def _run(args: list[str], capsys) -> tuple[int, str, str]:
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("bad, fragment", [
    (["--width", "-5"], "--width"),
    (["--height", "-1.5"], "--height"),
    (["--width", "0"], "--width"),
    (["--landmarks", "0"], "--landmarks"),
    (["--landmarks", "-2"], "--landmarks"),
    (["--resolution", "0"], "--resolution"),
    (["--resolution", "-0.05"], "--resolution"),
    (["--resolution", "nan"], "--resolution"),
    (["--plan-resolution", "0"], "--plan-resolution"),
    (["--seed", "-1"], "--seed"),
])
def test_bad_options_exit_2_with_one_line(bad, fragment, tmp_path, capsys):
    out = tmp_path / "out"
    code, stdout, err = _run(["synth", *bad, "--out", str(out)], capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and fragment in lines[0]
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_non_empty_out_needs_force(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    code, _, err = _run(["synth", "--width", "9", "--height", "7", "--out", str(out)], capsys)
    assert code == 2 and err.count("\n") == 1 and "--force" in err
    assert [p.name for p in out.iterdir()] == ["keep.txt"]
    code, _, err = _run(["synth", "--width", "9", "--height", "7", "--out", str(out), "--force"],
                        capsys)
    assert code == 2 and "mapcal wrote" in err  # --force never replaces a folder of the user's
    assert [p.name for p in out.iterdir()] == ["keep.txt"]
    (out / "keep.txt").unlink()
    assert _run(["synth", "--width", "9", "--height", "7", "--out", str(out)], capsys)[0] == 0
    code, _, _ = _run(["synth", "--width", "9", "--height", "8", "--out", str(out), "--force"],
                      capsys)
    assert code == 0 and sorted(p.name for p in out.iterdir()) == sorted([*FILES, MARKER])


def _contents(folder: Path) -> dict[str, object]:
    """Text files as bytes, images as arrays (PNG encoders may differ, pixels may not)."""
    out: dict[str, object] = {}
    for name in FILES:
        if name.endswith(".png"):
            out[name] = cv2.imread(str(folder / name), cv2.IMREAD_UNCHANGED)
        else:
            out[name] = (folder / name).read_bytes()
    return out


def test_same_seed_gives_identical_files(scenario: Path, tmp_path):
    args = SMALL["a"] if yaml.safe_load((scenario / "ground_truth.yaml").read_text())[
        "params"]["seed"] == 7 else SMALL["b"]
    again = _contents(write_scenario(tmp_path / "again", args))
    first = _contents(scenario)
    for name in FILES:
        if isinstance(first[name], np.ndarray):
            np.testing.assert_array_equal(first[name], again[name], err_msg=name)
        else:
            assert first[name] == again[name], name


def test_different_seeds_give_different_buildings(tmp_path):
    base = ["--width", "12", "--height", "9"]
    a = write_scenario(tmp_path / "s1", ["--seed", "1", *base])
    b = write_scenario(tmp_path / "s2", ["--seed", "2", *base])
    img_a, img_b = (cv2.imread(str(p / "floor.png"), 0) for p in (a, b))
    assert img_a.shape != img_b.shape or np.mean(img_a != img_b) > 0.05
    gt_a, gt_b = (yaml.safe_load((p / "ground_truth.yaml").read_text()) for p in (a, b))
    assert gt_a["world_to_slam"] != gt_b["world_to_slam"]
    corners_a = {tuple(c["world"]) for c in gt_a["corners"]}
    corners_b = {tuple(c["world"]) for c in gt_b["corners"]}
    assert len(corners_a & corners_b) < 0.5 * min(len(corners_a), len(corners_b))


def test_preview_renders_both_maps(scenario: Path, tmp_path):
    from mapcal.synth.preview import main as preview_main

    out = tmp_path / "preview.png"
    assert preview_main([str(scenario), str(out)]) == 0
    img = cv2.imread(str(out), cv2.IMREAD_COLOR)
    h, w = img.shape[:2]
    assert w > 1.8 * h                                        # two panels side by side
    left, right = img[:, : w // 2], img[:, w // 2:]
    for panel in (left, right):                               # each shows dark walls and white floor
        gray = cv2.cvtColor(panel, cv2.COLOR_BGR2GRAY)
        assert np.mean(gray < 60) > 0.003 and np.mean(gray > 240) > 0.2
    assert preview_main([str(tmp_path / "missing"), str(out)]) == 2


def test_preview_leaves_the_matplotlib_backend_alone(scenario: Path, tmp_path):
    """Rendering uses the Figure API: a caller's backend (and pyplot state) is not switched."""
    import subprocess
    import sys

    code = ("import sys, matplotlib; matplotlib.use('svg'); "
            "from mapcal.synth.preview import render_preview; "
            f"render_preview({str(scenario)!r}, {str(tmp_path / 'p.png')!r}); "
            "print(matplotlib.get_backend(), 'matplotlib.pyplot' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=tmp_path)
    assert out.stdout.split() == ["svg", "False"], out.stderr
