"""Robot position from rendered frames against the renderer's truth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mapcal.vlp.pipeline import VlpOptions, locate_frame
from mapcal.vlp.pose import PoseParams
from mapcal.vlp.render import Occluder, RenderSettings, RobotState, render_frame

from .vlp_fixtures import small_camera, small_leds, views_under

CAM = small_camera()
LEDS = small_leds(3)


def _attitude(rpy: tuple[float, float, float]):  # type: ignore[no-untyped-def]
    return lambda t: np.tile(np.asarray(rpy), (len(t), 1))


def _errors(views, opts: VlpOptions | None = None, settings: RenderSettings | None = None):  # type: ignore[no-untyped-def]
    opts = VlpOptions() if opts is None else opts
    settings = RenderSettings() if settings is None else settings
    rng = np.random.default_rng(5)
    errs, wrong, unknown = [], 0, 0
    for v in views:
        img, truth = render_frame(CAM, LEDS, v.t0, v.robot, rng, settings, v.occluders)
        res = locate_frame(img, v.t0, CAM, LEDS, _attitude(v.robot.rpy), opts)
        seen = {t.led_id: t for t in truth if t.visible_fraction > 0}
        unknown += sum(n for k, n in res.counts.items() if k.startswith("unknown"))
        for f in res.fixes:
            if f.landmark_id not in seen:
                wrong += 1
                continue
            errs.append(float(np.linalg.norm(f.base_xyz[:2] - seen[f.landmark_id].base_xyz[:2])))
            assert f.t == pytest.approx(seen[f.landmark_id].t, abs=30 * CAM.row_time_s)
    return np.array(errs), wrong, unknown


def test_full_led_small_tilt_positions_within_a_centimetre() -> None:
    views = views_under(LEDS, np.random.default_rng(1), 12, tilt_deg=5.0)
    errs, wrong, _ = _errors(views)
    assert wrong == 0 and len(errs) >= 11
    assert np.median(errs) < 0.01 and errs.max() < 0.025


def test_range_method_also_works_but_plane_is_more_accurate() -> None:
    views = views_under(LEDS, np.random.default_rng(2), 12, tilt_deg=5.0)
    plane, _, _ = _errors(views)
    rng_, _, _ = _errors(views, VlpOptions(pose=PoseParams(method="range")))
    assert np.median(rng_) < 0.05
    assert np.median(plane) <= np.median(rng_)


def test_ellipse_fit_option_agrees_with_the_circle_fit() -> None:
    views = views_under(LEDS, np.random.default_rng(3), 8, tilt_deg=3.0)
    errs, wrong, _ = _errors(views, VlpOptions(pose=PoseParams(fit="ellipse")))
    assert wrong == 0 and np.median(errs) < 0.015


def test_half_hidden_by_a_straight_edge_or_a_head() -> None:
    rng = np.random.default_rng(4)
    views = []
    for k, v in enumerate(views_under(LEDS, rng, 10, tilt_deg=3.0)):
        ang = rng.uniform(0, 2 * math.pi)
        u, w = 159.5, 119.5
        # image-space occluders through the frame centre (the LED is near it)
        occ = (Occluder("edge", (u, w, math.cos(ang), math.sin(ang))) if k % 2 == 0
               else Occluder("disk", (u + 25 * math.cos(ang), w + 25 * math.sin(ang), 22.0)))
        views.append(type(v)(v.t0, v.robot, (occ,)))
    errs, wrong, _ = _errors(views)
    assert wrong == 0
    assert len(errs) >= 5 and np.median(errs) < 0.03


def test_too_few_rows_answers_unknown_not_a_guess() -> None:
    # robot placed so that only the LED's top rows are inside the frame (image bottom edge)
    led = LEDS[0]
    h = led.world[2] - 0.2
    rows_visible = 12                      # < 1.5 code periods (30 rows)
    v_led = CAM.height - 1 + 20.5 - rows_visible   # LED centre below the bottom edge
    dy = (v_led - CAM.K[1, 2]) / CAM.K[1, 1] * h    # image v = base -x with the default mount
    robot = RobotState(np.array([led.world[0] + dy, led.world[1], 0.0]), (0.0, 0.0, 0.0))
    img, truth = render_frame(CAM, LEDS, 50.0, robot, np.random.default_rng(0))
    t0 = next(t for t in truth if t.led_id == led.id)
    assert 0 < t0.visible_rows < 30
    res = locate_frame(img, 50.0, CAM, LEDS, _attitude((0.0, 0.0, 0.0)))
    assert res.fixes == []
    assert res.counts["unknown: too few rows"] >= 1


def test_without_tilt_two_leds_give_the_yaw() -> None:
    leds = small_leds(2)
    leds = [leds[0], type(leds[1])("2", np.array([0.6, 0.2, 2.75]), 0.175, leds[1].code,
                                    leds[1].bit_rate_hz)]
    cam = small_camera()
    robot = RobotState(np.array([0.3, 0.1, 0.0]), (0.0, 0.0, 0.7))
    from mapcal.vlp.camera import CameraModel
    wide = CameraModel(480, 360, np.array([[500.0, 0, 239.5], [0, 500.0, 179.5], [0, 0, 1]]),
                       cam.distortion_model, cam.dist, cam.row_time_s)
    img, truth = render_frame(wide, leds, 10.0, robot, np.random.default_rng(1))
    assert sum(t.visible_fraction > 0.99 for t in truth) == 2
    res = locate_frame(img, 10.0, wide, leds, None)
    assert len(res.fixes) == 2
    for f in res.fixes:
        assert np.linalg.norm(f.base_xyz[:2] - robot.xyz[:2]) < 0.02
    one = locate_frame(img, 10.0, wide, leds[:1], None)
    assert one.fixes == [] and one.counts["no yaw"] == 1
