"""The editor page in a real browser: headless Chromium driven by Playwright.

Playwright for Python drives Debian's ``chromium`` (``executable_path``), so no browser is
downloaded (``playwright install`` is never needed). The tests skip, with the reason, only when
Playwright or a Chromium binary is missing; CI installs both (``.ci/run``).

One browser per module; each test gets its own server (in-process, port 0), page and layout copy.
The 1280 x 800 screenshot is kept in ``test-artifacts/`` (git-ignored; ``MAPCAL_TEST_ARTIFACTS``
overrides the folder).
"""

from __future__ import annotations

import math
import os
import shutil
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from mapcal.editor.server import EditorServer

sync_api = pytest.importorskip("playwright.sync_api", reason="Playwright for Python is not installed "
                               "(pip install '.[test]')")

CHROMIUM = os.environ.get("MAPCAL_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run"]
VIEWPORT = {"width": 1280, "height": 800}


@pytest.fixture(scope="module")
def browser() -> Iterator[object]:
    path = shutil.which(CHROMIUM) or (CHROMIUM if Path(CHROMIUM).is_file() else None)
    if path is None:
        pytest.skip(f"no Chromium at {CHROMIUM} (apt-get install chromium, or set MAPCAL_CHROMIUM)")
    with sync_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=path, args=CHROMIUM_ARGS)
        yield b
        b.close()


class Page:
    """A page of the editor with the few helpers the tests need; records console problems and requests."""

    def __init__(self, browser: object, server: EditorServer) -> None:
        self.context = browser.new_context(viewport=VIEWPORT)
        self.page = self.context.new_page()
        self.problems: list[str] = []
        self.requests: list[str] = []
        self.page.on("console",
                     lambda m: self.problems.append(m.text) if m.type in ("error", "warning") else None)
        self.page.on("pageerror", lambda e: self.problems.append(f"page error: {e}"))
        self.page.on("request", lambda r: self.requests.append(r.url))
        self.page.goto(server.url)
        self.page.wait_for_selector("body[data-ready=true]", timeout=20000)

    def point(self, u: float, v: float) -> tuple[float, float]:
        p = self.page.evaluate("([u, v]) => window.mapcalEditor.canvasPoint(u, v)", [u, v])
        return p["x"], p["y"]

    def image_at(self, x: float, y: float) -> tuple[float, float]:
        r = self.page.evaluate("() => { const r = document.getElementById('plan').getBoundingClientRect();"
                               " return [r.left, r.top]; }")
        u, v = self.page.evaluate("([x, y]) => window.mapcalEditor.toImage(x, y)", [x - r[0], y - r[1]])
        return u, v

    def click_plan(self, u: float, v: float) -> tuple[float, float]:
        """Click the plan at image pixel (u, v); returns the pixel the click really hit (whole CSS px)."""
        x, y = self.point(u, v)
        x, y = round(x), round(y)
        self.page.mouse.click(x, y)
        return self.image_at(x, y)

    def save_state(self) -> str:
        return self.page.get_attribute("#save-state", "data-state")

    def close(self) -> None:
        self.context.close()


@pytest.fixture()
def open_page(browser) -> Iterator:
    pages: list[Page] = []

    def _open(server: EditorServer) -> Page:
        pages.append(Page(browser, server))
        return pages[-1]

    yield _open
    for page in pages:
        page.close()


def _artifacts(repo_dir: Path) -> Path:
    folder = Path(os.environ.get("MAPCAL_TEST_ARTIFACTS", repo_dir / "test-artifacts"))
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def test_add_edit_save(demo_layout, serve, open_page):
    """Two landmarks and a label added by clicking, fields typed, Ctrl-S: layout.yaml has them."""
    page = open_page(serve(demo_layout))
    p = page.page
    assert page.save_state() == "saved"
    p.click("#mode-landmark")
    hit_a = page.click_plan(500.0, 300.0)
    assert p.input_value("#lm-id") == "4"
    p.keyboard.press("l")  # still in landmark mode; the key works too
    hit_b = page.click_plan(600.0, 450.0)
    assert p.input_value("#lm-id") == "5" and page.save_state() == "unsaved"
    p.fill("#lm-wx", "4.5")
    p.fill("#lm-wy", "6.25")
    p.fill("#lm-wz", "2.7")
    p.fill("#lm-id", "17")
    p.keyboard.press("Escape")  # leave the field
    p.keyboard.press("b")
    hit_c = page.click_plan(650.0, 470.0)
    p.fill("#lb-id", "K1")
    p.fill("#lb-name", "Kitchen")
    p.fill("#lb-aliases", "kitchen, coffee")
    p.fill("#lb-yaw", "45")
    p.keyboard.press("Control+s")
    p.wait_for_selector("#save-state[data-state=saved]")
    saved = yaml.safe_load(demo_layout.read_text())
    landmarks = {lm["id"]: lm for lm in saved["landmarks"]}
    assert sorted(landmarks) == [1, 2, 3, 4, 17]
    assert "world" not in landmarks[4]
    assert landmarks[17]["world"] == [4.5, 6.25, 2.7]
    for lm, hit in ((landmarks[4], hit_a), (landmarks[17], hit_b)):
        assert math.dist(lm["pixel"], hit) < 0.01  # saved where the click fell (to 0.001 px)
    assert math.dist(landmarks[4]["pixel"], (500.0, 300.0)) < 1.0  # ~1 screen px at the fit zoom
    label = saved["labels"][-1]
    assert label == {"id": "K1", "name": "Kitchen", "pixel": label["pixel"], "yaw_deg": 45,
                     "aliases": ["kitchen", "coffee"]}
    assert math.dist(label["pixel"], hit_c) < 0.01
    assert p.inner_text("#save-state") == "All changes saved"
    assert page.problems == []


def test_duplicate_id_shows_the_error_and_saves_nothing(demo_layout, serve, open_page):
    page = open_page(serve(demo_layout))
    p = page.page
    before = demo_layout.read_bytes()
    p.click("#landmark-item-1")
    p.fill("#lm-id", "1")
    p.click("#save")
    p.wait_for_selector("#lm-id-error:not([hidden])")
    assert "appears twice" in p.inner_text("#lm-id-error")
    assert "appears twice" in p.inner_text("#message")
    assert page.save_state() == "error"
    assert "invalid" in p.get_attribute("#lm-id", "class")
    assert demo_layout.read_bytes() == before
    # fixing the field clears its error, and then the save goes through
    p.fill("#lm-id", "22")
    assert p.is_hidden("#lm-id-error")
    p.keyboard.press("Control+s")
    p.wait_for_selector("#save-state[data-state=saved]")
    assert [lm["id"] for lm in yaml.safe_load(demo_layout.read_text())["landmarks"]] == [1, 22, 3]


def test_outside_the_image_is_reported_on_the_pixel_field(demo_layout, serve, open_page):
    page = open_page(serve(demo_layout))
    p = page.page
    before = demo_layout.read_bytes()
    p.click("#label-item-0")
    p.fill("#lb-u", "9000")
    p.keyboard.press("Control+s")
    p.wait_for_selector("#lb-pixel-error:not([hidden])")
    assert "outside the 724 x 495 image" in p.inner_text("#lb-pixel-error")
    assert demo_layout.read_bytes() == before


def test_drag_undo_delete_and_zoom(demo_layout, serve, open_page):
    page = open_page(serve(demo_layout))
    p = page.page
    x, y = page.point(79.733, 263.865)  # landmark 1
    p.mouse.move(x, y)
    p.mouse.down()
    p.mouse.move(x + 30, y + 20, steps=5)
    p.mouse.up()
    moved = p.evaluate("() => window.mapcalEditor.state.doc.landmarks[0].pixel")
    scale = p.evaluate("() => window.mapcalEditor.state.view.scale")
    assert math.dist(moved, (79.733 + 30 / scale, 263.865 + 20 / scale)) < 0.01
    p.keyboard.press("ArrowRight")  # nudge one plan pixel
    nudged = p.evaluate("() => window.mapcalEditor.state.doc.landmarks[0].pixel")
    assert nudged[0] == pytest.approx(moved[0] + 1, abs=1e-3)
    p.keyboard.press("Control+z")
    p.keyboard.press("Control+z")
    assert p.evaluate("() => window.mapcalEditor.state.doc.landmarks[0].pixel") == [79.733, 263.865]
    assert page.save_state() == "saved"  # undone back to the file's state
    p.click("#landmark-item-2")
    p.focus("#plan")
    p.keyboard.press("Delete")
    assert p.inner_text("#landmark-count") == "2"
    # wheel zoom keeps the plan point under the cursor
    cx, cy = page.point(400.0, 250.0)
    p.mouse.move(cx, cy)
    p.mouse.wheel(0, -300)
    p.wait_for_function("() => window.mapcalEditor.state.view.scale > %f" % (scale * 1.2))
    u, v = page.image_at(cx, cy)
    assert math.dist((u, v), (400.0, 250.0)) < 0.5
    # drag on empty plan pans
    before = p.evaluate("() => [window.mapcalEditor.state.view.tx, window.mapcalEditor.state.view.ty]")
    p.mouse.move(cx + 5, cy + 200)
    p.mouse.down()
    p.mouse.move(cx + 105, cy + 150, steps=4)
    p.mouse.up()
    after = p.evaluate("() => [window.mapcalEditor.state.view.tx, window.mapcalEditor.state.view.ty]")
    assert after[0] - before[0] == pytest.approx(100, abs=1)
    assert after[1] - before[1] == pytest.approx(-50, abs=1)
    assert page.problems == []


def test_yaw_arrow_dragged(demo_layout, serve, open_page):
    page = open_page(serve(demo_layout))
    p = page.page
    p.click("#label-item-0")  # R301, yaw -90 (pointing down on screen)
    x, y = page.point(145.728, 380.308)
    p.mouse.move(x, y + 46)  # the handle, 46 CSS px along the arrow
    p.mouse.down()
    p.mouse.move(x + 60, y - 60, steps=5)  # up-right on screen = 45 degrees counter-clockwise from +u
    p.mouse.up()
    assert p.input_value("#lb-yaw") == "45"


def test_screenshot_no_network_no_csp_violation(demo_layout, serve, open_page, repo_dir, tmp_path):
    """The page at 1280 x 800 on the demo plan with a calibration; kept as a test artefact."""
    from mapcal.cli import main

    plan = demo_layout.parent
    for name in ("sensor_map.yaml", "sensor_map.pgm", "vlp.csv", "slam.tum"):
        shutil.copy(repo_dir / "maps" / "demo" / name, plan / name)
    cal = tmp_path / "cal"
    assert main(["calibrate", "--layout", str(demo_layout), "--sensor-map", str(plan / "sensor_map.yaml"),
                 "--vlp", str(plan / "vlp.csv"), "--slam", str(plan / "slam.tum"), "--out", str(cal)]) == 0
    server = serve(demo_layout, calibration_dir=cal)
    page = open_page(server)
    p = page.page
    p.click("#landmark-item-0")
    assert "inlier" in p.inner_text("#lm-calibration")
    assert "mm" in p.inner_text("#landmark-item-0")
    assert not p.is_hidden("#calibration-panel")
    shot = _artifacts(repo_dir) / "editor-1280x800.png"
    p.screenshot(path=str(shot))
    img = cv2.imread(str(shot))
    assert img.shape[:2] == (800, 1280)
    origin = f"http://127.0.0.1:{server.port}/"
    assert all(url.startswith(origin) for url in page.requests), page.requests
    assert page.problems == []  # no CSP refusals, no script errors, no 404s


def test_large_plan_pans_zooms_and_adds(tmp_path, serve, open_page):
    """A 10 000 x 8 000 plan: it loads, zooms into a corner, and a click lands on the right pixel."""
    plan = np.full((8000, 10000), 255, np.uint8)
    plan[::500, :] = 0
    plan[:, ::500] = 0
    cv2.imwrite(str(tmp_path / "big.png"), plan, [cv2.IMWRITE_PNG_COMPRESSION, 1])
    layout = tmp_path / "layout.yaml"
    server = serve(layout, image_path=tmp_path / "big.png")
    page = open_page(server)
    p = page.page
    assert p.evaluate("() => window.mapcalEditor.state.size") == [10000, 8000]
    for _ in range(6):
        x, y = page.point(9500.0, 7500.0)
        p.mouse.move(round(x), round(y))
        p.mouse.wheel(0, -400)
        p.wait_for_timeout(50)
    assert p.evaluate("() => window.mapcalEditor.state.view.scale") > 0.5
    p.keyboard.press("l")
    hit = page.click_plan(9500.0, 7500.0)
    p.keyboard.press("Control+s")
    p.wait_for_selector("#save-state[data-state=saved]")
    (lm,) = yaml.safe_load(layout.read_text())["landmarks"]
    assert math.dist(lm["pixel"], hit) < 0.01 and math.dist(lm["pixel"], (9500.0, 7500.0)) < 1.0
    assert page.problems == []


def test_leaving_with_unsaved_changes_warns(demo_layout, serve, open_page):
    page = open_page(serve(demo_layout))
    p = page.page
    dialogs: list[str] = []

    def on_dialog(dialog: object) -> None:
        dialogs.append(dialog.type)
        dialog.dismiss()

    p.on("dialog", on_dialog)
    p.click("#label-item-3")
    p.fill("#lb-name", "Big office")
    assert page.save_state() == "unsaved"
    p.close(run_before_unload=True)
    p.wait_for_timeout(300)
    assert dialogs == ["beforeunload"]


def test_outlier_is_shown_and_moved_to_its_fitted_position(demo_layout, serve, open_page, tmp_path):
    """A calibration that left landmark 2 out: red in the list, and one click moves it to the fit."""
    cal = tmp_path / "cal"
    cal.mkdir()
    # layout px -> map m: 3 cm/px, v flipped; SLAM frame = map frame. Landmark 2's light was seen
    # 20 px right and 10 px up of its mark (key points here sit on their marks: no offset).
    to_map = [[0.03, 0.0, 0.0], [0.0, -0.03, 15.0], [0.0, 0.0, 1.0]]
    marks = {1: (79.733, 263.865), 2: (673.282, 333.76), 3: (361.378, 93.518)}
    seen = {1: marks[1], 2: (693.282, 323.76), 3: marks[3]}
    keypoints = [{"landmark": k, "layout_px": list(marks[k]), "n": 50,
                  "slam_xy": [0.03 * seen[k][0], 15.0 - 0.03 * seen[k][1]],
                  "residual_m": 0.67 if k == 2 else 0.004, "loo_residual_m": 0.7, "inlier": k != 2}
                 for k in marks]
    (cal / "calibration.yaml").write_text(yaml.safe_dump({
        "method": "ransac", "model": "similarity", "layout_to_map": to_map,
        "slam_to_map": {"x": 0.0, "y": 0.0, "yaw": 0.0}, "keypoints": keypoints, "rms_residual_m": 0.004}))
    (cal / "labels.yaml").write_text(yaml.safe_dump({"frame": "map", "labels": [
        {"id": "d49", "pose": [8.1, 13.3, 1.57], "r95_m": 0.3}]}))
    page = open_page(serve(demo_layout, calibration_dir=cal))
    p = page.page
    assert "outlier" in p.inner_text("#landmark-item-1")
    assert "r95 300 mm" in p.inner_text("#label-item-6")  # D49, matched ignoring case
    p.click("#landmark-item-1")
    assert "left out" in p.inner_text("#lm-calibration")
    p.click("#lm-snap")
    moved = p.evaluate("() => window.mapcalEditor.state.doc.landmarks[1].pixel")
    assert math.dist(moved, seen[2]) < 0.01
    p.keyboard.press("Control+s")
    p.wait_for_selector("#save-state[data-state=saved]")
    saved = yaml.safe_load(demo_layout.read_text())["landmarks"][1]
    assert math.dist(saved["pixel"], seen[2]) < 0.01
    assert page.problems == []
