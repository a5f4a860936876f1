"""``mapcal info`` on real maps, and every map-reading error through the CLI (exit 2, one line)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from mapcal.cli import join_negative_values, main

GOOD = ("image: m.png\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n")


def run_cli(args: list[str], capsys) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc_info:
        raise SystemExit(main(args))
    out, err = capsys.readouterr()
    return int(exc_info.value.code), out, err


def test_info_json_on_nav2_testmap(shared_dir, capsys):
    code, out, _ = run_cli(["info", str(shared_dir / "data/ros_maps/nav2_map_server_test/testmap.yaml"),
                            "--json"], capsys)
    assert code == 0
    info = json.loads(out)
    assert info == {"width": 10, "height": 10, "resolution": 0.1, "origin": [2.0, 3.0, 1.0],
                    "free": 71, "occupied": 29, "unknown": 0, "other": 0}


def test_info_counts_match_gray_values(shared_dir, capsys):
    yml = shared_dir / "data/ros_maps/turtlebot3_navigation2_map/map.yaml"
    gray = cv2.imread(str(yml.parent / "map.pgm"), -1)
    code, out, _ = run_cli(["info", str(yml), "--json"], capsys)
    info = json.loads(out)
    assert code == 0
    assert (info["free"], info["occupied"], info["unknown"]) == (
        int((gray == 254).sum()), int((gray == 0).sum()), int((gray == 205).sum()))


def test_info_human_output(shared_dir, capsys):
    code, out, _ = run_cli(["info", str(shared_dir / "data/ros_maps/nav2_bringup_warehouse/warehouse.yaml")],
                           capsys)
    assert code == 0 and "1006 x 1674" in out and "0.03 m/px" in out


def write_case(d: Path, yaml_text: str | bytes | None, image: np.ndarray | bytes | None = None,
               image_name: str = "m.png") -> Path:
    if image is not None:
        if isinstance(image, bytes):
            (d / image_name).write_bytes(image)
        else:
            cv2.imwrite(str(d / image_name), image)
    y = d / "m.yaml"
    if yaml_text is not None:
        y.write_bytes(yaml_text if isinstance(yaml_text, bytes) else yaml_text.encode())
    return y


OK_IMG = np.full((4, 5), 254, np.uint8)
BAD_CASES = {
    "missing yaml": (None, OK_IMG, "not found"),
    "empty yaml": ("", OK_IMG, "empty"),
    "not a mapping": ("- 1\n- 2\n", OK_IMG, "mapping"),
    "invalid yaml": ("image: [unclosed\n", OK_IMG, "not valid YAML"),
    "missing key": (GOOD.replace("negate: 0\n", ""), OK_IMG, "negate"),
    "wrong type": (GOOD.replace("resolution: 0.05", "resolution: fast"), OK_IMG, "resolution"),
    "resolution zero": (GOOD.replace("resolution: 0.05", "resolution: 0"), OK_IMG, "resolution"),
    "resolution negative": (GOOD.replace("resolution: 0.05", "resolution: -0.05"), OK_IMG, "> 0"),
    "resolution nan": (GOOD.replace("resolution: 0.05", "resolution: .nan"), OK_IMG, "finite"),
    "resolution inf": (GOOD.replace("resolution: 0.05", "resolution: .inf"), OK_IMG, "finite"),
    "occupied above 1": (GOOD.replace("occupied_thresh: 0.65", "occupied_thresh: 1.5"), OK_IMG,
                         "occupied_thresh"),
    "free below 0": (GOOD.replace("free_thresh: 0.196", "free_thresh: -0.1"), OK_IMG, "free_thresh"),
    "free above occupied": (GOOD.replace("free_thresh: 0.196", "free_thresh: 0.7"), OK_IMG,
                            "below occupied_thresh"),
    "unknown mode": (GOOD + "mode: fancy\n", OK_IMG, "mode"),
    "origin two numbers": (GOOD.replace("[0.0, 0.0, 0.0]", "[0.0, 0.0]"), OK_IMG, "origin"),
    "origin text": (GOOD.replace("[0.0, 0.0, 0.0]", "here"), OK_IMG, "origin"),
    "origin nan": (GOOD.replace("[0.0, 0.0, 0.0]", "[.nan, 0, 0]"), OK_IMG, "origin"),
    "image missing": (GOOD, None, "not found"),
    "image empty name": (GOOD.replace("image: m.png", "image: ''"), OK_IMG, "image"),
    "image zero bytes": (GOOD, b"", "empty"),
    "image corrupt": (GOOD, b"\x89PNG\r\n\x1a\nnot really a png at all" * 3, "cannot be decoded"),
    "image not an image": (GOOD, b"hello world, this is text\n" * 10, "cannot be decoded"),
    "yaml not utf8": (b"image: \xff\xfe\n", OK_IMG, "UTF-8"),
}


@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_bad_map_input_exits_2_with_one_line(tmp_path, capsys, case):
    yaml_text, image, needle = BAD_CASES[case]
    y = write_case(tmp_path, yaml_text, image)
    before = sorted(tmp_path.iterdir())
    code, out, err = run_cli(["info", str(y)], capsys)
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert needle.lower() in lines[0].lower(), lines[0]
    assert "Traceback" not in err and out == ""
    assert sorted(tmp_path.iterdir()) == before


def test_image_above_pixel_limit_refused_before_decoding(tmp_path, capsys):
    # a PNG header announcing 100000 x 100000 pixels, with no image data behind it
    header = (b"\x89PNG\r\n\x1a\n" + b"\x00\x00\x00\rIHDR" + (100000).to_bytes(4, "big")
              + (100000).to_bytes(4, "big") + b"\x08\x00\x00\x00\x00" + b"\x00" * 4)
    y = write_case(tmp_path, GOOD, header)
    code, _, err = run_cli(["info", str(y)], capsys)
    assert code == 2 and "above the limit" in err and len(err.strip().splitlines()) == 1


def test_pixel_limit_is_overridable(tmp_path, capsys):
    y = write_case(tmp_path, GOOD, OK_IMG)
    code, _, err = run_cli(["info", str(y), "--max-pixels", "10"], capsys)
    assert code == 2 and "above the limit of 10" in err
    code, _, _ = run_cli(["info", str(y), "--max-pixels", "20"], capsys)
    assert code == 0


def test_yaml_above_1_mib_refused_before_parsing(tmp_path, capsys):
    y = write_case(tmp_path, GOOD + "# " + "x" * (1 << 20) + "\n", OK_IMG)
    code, _, err = run_cli(["info", str(y)], capsys)
    assert code == 2 and "limit" in err


def test_real_process_exit_code_and_no_traceback(tmp_path):
    y = write_case(tmp_path, GOOD.replace("resolution: 0.05", "resolution: -1"), OK_IMG)
    proc = subprocess.run([sys.executable, "-m", "mapcal", "info", str(y)],   # cwd: not the checkout
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.startswith("error: ") and proc.stderr.count("\n") == 1
    assert "Traceback" not in proc.stderr


def test_negative_option_values_are_joined():
    assert join_negative_values(["route", "--from", "-1.5,2.0", "--to", "3,4"]) == [
        "route", "--from=-1.5,2.0", "--to", "3,4"]
    assert join_negative_values(["--to=-1,2", "-h"]) == ["--to=-1,2", "-h"]


@pytest.mark.parametrize("argv", [["info"], ["info", "m.yaml", "--dialect", "ros3"],
                                  ["bogus"], ["info", "m.yaml", "--max-pixels", "many"]])
def test_usage_errors_are_one_line(argv, capsys):
    code, out, err = run_cli(argv, capsys)
    assert code == 2 and out == ""
    assert err.startswith("error: ") and err.count("\n") == 1, err
