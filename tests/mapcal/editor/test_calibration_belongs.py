"""--calibration of another floor plan is refused; one of this plan, edited since, is warned about.

calibration.yaml records no layout, so the editor judges it by its key points: each lies at its
landmark's mark plus the robot's offset from the light (under 1.5 m). A key point far outside
the plan, no landmark in common, or most shared landmarks far from their marks: another plan
(exit 2, one line). Some landmarks removed or moved: the results are shown, with warnings.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from mapcal.cli import main
from mapcal.editor.calibration_view import MOVED_M, load_calibration_view
from mapcal.editor.server import open_editor
from mapcal.errors import InputError
from mapcal.layout import Landmark, LayoutFields

#: layout px -> map metres: 3 cm/px, v flipped (the demo plan's scale)
TO_MAP = [[0.03, 0.0, 0.0], [0.0, -0.03, 15.0], [0.0, 0.0, 1.0]]
#: The demo layout's three marks (maps/demo/layout.yaml) on its 724 x 495 plan.
DEMO_MARKS = {1: (79.733, 263.865), 2: (673.282, 333.76), 3: (361.378, 93.518)}


def _fields(marks: dict[int, tuple[float, float]]) -> LayoutFields:
    return LayoutFields(image_path=Path("p.png"), nominal_resolution=None, occupied_thresh=0.65,
                        free_thresh=0.196, labels=(),
                        landmarks=tuple(Landmark(str(k), v) for k, v in marks.items()))


def _calibration(folder: Path, keypoints: dict[int, tuple[float, float]]) -> Path:
    """A calibrate --out folder whose key points (landmark -> layout_px) are the given ones."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "calibration.yaml").write_text(yaml.safe_dump({
        "method": "lsq", "model": "similarity", "layout_to_map": TO_MAP,
        "slam_to_map": {"x": 0.0, "y": 0.0, "yaw": 0.0}, "rms_residual_m": 0.01,
        "keypoints": [{"landmark": k, "layout_px": list(px), "n": 20,
                       "slam_xy": [0.03 * px[0], 15.0 - 0.03 * px[1]], "residual_m": 0.01,
                       "loo_residual_m": 0.02, "inlier": True} for k, px in keypoints.items()]}))
    return folder


def _view(folder: Path, marks: dict[int, tuple[float, float]]) -> dict:
    return load_calibration_view(folder, _fields(marks), image_size=(724, 495), layout_name="lay.yaml")


def test_a_calibration_of_this_plan_is_shown_without_warnings(tmp_path):
    # key points 0.5 m (17 px) from their marks: the robot beside its light
    kps = {k: (u + 12.0, v - 12.0) for k, (u, v) in DEMO_MARKS.items()}
    view = _view(_calibration(tmp_path / "cal", kps), DEMO_MARKS)
    assert view["warnings"] == [] and {lm["id"] for lm in view["landmarks"]} == {"1", "2", "3"}


def test_key_points_outside_the_plan_are_refused(tmp_path):
    kps = {1: (2131.1, 545.7), 2: (2297.0, 724.7), 3: (350.0, 90.0)}  # an RMF office's, 2-3x the plan
    with pytest.raises(InputError, match=r"2 of its 3 key points lie outside the 724 x 495 plan of "
                                         r"lay\.yaml \(landmark 1 at \[2131, 546\] px\).*another floor plan"):
        _view(_calibration(tmp_path / "cal", kps), DEMO_MARKS)


def test_a_key_point_just_beyond_the_edge_is_accepted(tmp_path):
    """A light at the plan's edge, the robot's VLP fix a little beyond it: still this plan."""
    marks = {**DEMO_MARKS, 4: (723.0, 494.0)}
    kps = {**DEMO_MARKS, 4: (723.0 + 30.0, 494.0 + 20.0)}  # 0.9 m / 0.6 m outside; margin 72 / 49 px
    assert _view(_calibration(tmp_path / "cal", kps), marks)["warnings"] == []


def test_no_landmark_in_common_is_refused(tmp_path):
    kps = {7: DEMO_MARKS[1], 8: DEMO_MARKS[2], 9: DEMO_MARKS[3]}
    with pytest.raises(InputError, match=r"none of its landmarks \(7, 8, 9\) is in lay\.yaml"):
        _view(_calibration(tmp_path / "cal", kps), DEMO_MARKS)


def test_shared_ids_far_from_their_marks_are_refused(tmp_path):
    """Another plan of the same size with ids 1..3 (what two synthetic scenarios give)."""
    kps = {1: (400.0, 300.0), 2: (100.0, 100.0), 3: DEMO_MARKS[3]}  # 9.67 m and 18.57 m off
    with pytest.raises(InputError, match=rf"2 of the 3 landmarks it shares with lay\.yaml lie more "
                                         rf"than {MOVED_M:g} m from their marks \(1: 9\.7 m, 2: 18\.6 m\)"):
        _view(_calibration(tmp_path / "cal", kps), DEMO_MARKS)


def test_landmarks_removed_or_moved_since_are_warned_about(tmp_path):
    """The same plan edited after calibrating: landmark 4 deleted, landmark 2's mark moved 6 m."""
    kps = {**DEMO_MARKS, 4: (500.0, 400.0)}
    marks = {**DEMO_MARKS, 2: (DEMO_MARKS[2][0] - 200.0, DEMO_MARKS[2][1])}
    view = _view(_calibration(tmp_path / "cal", kps), marks)
    assert len(view["warnings"]) == 2
    assert "landmark(s) 4 of the calibration are not in lay.yaml" in view["warnings"][0]
    assert "landmark(s) 2 (6.0 m) are farther than 3 m" in view["warnings"][1]
    assert {lm["id"] for lm in view["landmarks"]} == {"1", "2", "3", "4"}


@pytest.fixture(scope="module")
def scenario_calibration(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """`mapcal synth --seed 3` calibrated: a real calibration of another plan of the demo's size."""
    root = tmp_path_factory.mktemp("s3")
    assert main(["synth", "--seed", "3", "--out", str(root / "s3")]) == 0
    s3 = root / "s3"
    assert main(["calibrate", "--layout", str(s3 / "layout.yaml"), "--sensor-map",
                 str(s3 / "sensor_map.yaml"), "--vlp", str(s3 / "vlp.csv"), "--slam",
                 str(s3 / "slam.tum"), "--out", str(root / "cal")]) == 0
    return root


def test_a_real_calibration_is_refused_on_another_plan_and_shown_on_its_own(scenario_calibration,
                                                                            demo_layout):
    cal = scenario_calibration / "cal"
    with pytest.raises(InputError, match="another floor plan"):
        open_editor(demo_layout, calibration_dir=cal)
    server = open_editor(scenario_calibration / "s3" / "layout.yaml", calibration_dir=cal)
    try:
        assert server.app.calibration is not None and server.app.calibration["warnings"] == []
    finally:
        server.server_close()


def _edit(args: list[str], cwd: Path) -> subprocess.Popen[str]:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    return subprocess.Popen([sys.executable, "-m", "mapcal", "edit", "--no-browser", *args], cwd=cwd,
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_cli_refuses_another_plans_calibration_in_one_line(demo_layout, tmp_path):
    cal = _calibration(tmp_path / "cal", {1: (2131.1, 545.7), 2: (2297.0, 724.7), 3: (983.3, 634.7)})
    before = demo_layout.read_bytes()
    out, err = _edit([str(demo_layout), "--calibration", str(cal)], tmp_path).communicate(timeout=30)
    assert out == "" and err.startswith("error: --calibration ") and err.count("\n") == 1, err
    assert "another floor plan" in err
    assert demo_layout.read_bytes() == before


def test_cli_prints_the_warnings_and_serves(demo_layout, tmp_path):
    cal = _calibration(tmp_path / "cal", {**DEMO_MARKS, 4: (500.0, 400.0)})
    proc = _edit([str(demo_layout), "--calibration", str(cal)], tmp_path)
    try:
        assert proc.stdout is not None and proc.stdout.readline().startswith("mapcal edit: http://")
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=10)
    finally:
        proc.kill() if proc.poll() is None else None
    assert proc.returncode == 0 and out == ""
    assert "mapcal edit: warning: --calibration" in err and "landmark(s) 4 of the calibration" in err



def _calibration_panel(server) -> tuple[bool, list[str], list[str]]:
    """(warnings list hidden, its items, page errors) of the page, in Debian's Chromium.

    Skipped without Playwright or Chromium, as the other browser tests are.
    """
    sync_api = pytest.importorskip("playwright.sync_api")
    chromium = os.environ.get("MAPCAL_CHROMIUM", "/usr/bin/chromium")
    if not Path(chromium).is_file():
        pytest.skip(f"no Chromium at {chromium} (apt-get install chromium, or set MAPCAL_CHROMIUM)")
    with sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=chromium, args=["--no-sandbox", "--disable-gpu"])
        try:
            page = browser.new_page()
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(server.url)
            page.wait_for_selector("body[data-ready=true]", timeout=20000)
            assert not page.is_hidden("#calibration-panel")
            return (page.is_hidden("#calibration-warnings"),
                    page.locator("#calibration-warnings li").all_inner_texts(), errors)
        finally:
            browser.close()


def test_page_lists_the_warnings_in_the_calibration_panel(demo_layout, serve, tmp_path):
    cal = _calibration(tmp_path / "cal", {**DEMO_MARKS, 4: (500.0, 400.0)})
    hidden, items, errors = _calibration_panel(serve(demo_layout, calibration_dir=cal))
    assert not hidden and errors == []
    assert len(items) == 1 and "landmark(s) 4 of the calibration" in items[0]


def test_page_hides_the_warnings_list_when_there_are_none(demo_layout, serve, tmp_path):
    cal = _calibration(tmp_path / "cal", DEMO_MARKS)
    hidden, items, errors = _calibration_panel(serve(demo_layout, calibration_dir=cal))
    assert hidden and items == [] and errors == []
