"""``maps/demo/`` is exactly what the command documented in ``maps/README.md`` generates."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import cv2
import numpy as np

from mapcal.cli import main
from mapcal.synth.scenario import FILES


def _documented_command(repo: Path) -> list[str]:
    text = (repo / "maps" / "README.md").read_text()
    m = re.search(r"^mapcal (synth [^\n]*--out maps/demo[^\n]*)$", text, re.MULTILINE)
    assert m, "maps/README.md must document the `mapcal synth ... --out maps/demo` command"
    return shlex.split(m.group(1))


def test_demo_is_reproduced_by_the_documented_command(repo_dir: Path, tmp_path: Path):
    demo = repo_dir / "maps" / "demo"
    args = _documented_command(repo_dir)
    out = tmp_path / "demo"
    args[args.index("maps/demo")] = str(out)
    assert main(args) == 0
    for name in FILES:
        if name.endswith(".png"):
            np.testing.assert_array_equal(cv2.imread(str(out / name), cv2.IMREAD_UNCHANGED),
                                          cv2.imread(str(demo / name), cv2.IMREAD_UNCHANGED),
                                          err_msg=name)
        else:
            assert (out / name).read_bytes() == (demo / name).read_bytes(), name
    cam, cam_demo = out / "camera", demo / "camera"          # the ceiling-camera frames
    for name in ("camera.yaml", "leds.yaml", "tilt.csv", "truth.csv"):
        assert (cam / name).read_bytes() == (cam_demo / name).read_bytes(), name
    frames = sorted(p.name for p in (cam / "frames").iterdir())
    assert frames == sorted(p.name for p in (cam_demo / "frames").iterdir()) and frames
    for name in frames:
        np.testing.assert_array_equal(cv2.imread(str(cam / "frames" / name), cv2.IMREAD_UNCHANGED),
                                      cv2.imread(str(cam_demo / "frames" / name),
                                                 cv2.IMREAD_UNCHANGED), err_msg=name)


def test_demo_is_small_and_a_floormap(repo_dir: Path):
    demo = repo_dir / "maps" / "demo"
    assert sum(p.stat().st_size for p in demo.rglob("*") if p.is_file()) < 4_000_000
    args = _documented_command(repo_dir)
    assert args[args.index("--layout-kind") + 1] == "floormap"
    assert "D49" in (demo / "layout.yaml").read_text()
