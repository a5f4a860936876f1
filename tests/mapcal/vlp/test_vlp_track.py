"""Ids carried across frames (mapcal.vlp.track): right where the LED must be, never a wrong id."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mapcal.vlp.leds import Led
from mapcal.vlp.pipeline import FrameResult, VlpOptions, apply_tracking, locate_frame
from mapcal.vlp.render import LedTruth, Occluder, RobotState, render_frame
from mapcal.vlp.track import Anchors, TrackParams, identify_by_track

from .vlp_fixtures import small_camera, small_leds

CAM = small_camera()
LEDS = small_leds(3)          # 2 m apart along x: one in view at a time
RPY = (0.01, -0.02, 0.7)
VEL = np.array([0.1, 0.05, 0.0])


def _attitude(ts: np.ndarray) -> np.ndarray:
    return np.tile(np.array(RPY), (len(ts), 1))


def _frame(led: Led, offset: np.ndarray, t0: float, occluders: tuple[Occluder, ...] = (),
           seed: int = 0) -> tuple[FrameResult, list[LedTruth]]:
    """Locate a rendered frame of the robot at ``offset`` from ``led`` (base xy), moving at VEL."""
    robot = RobotState(np.array([led.world[0] + offset[0], led.world[1] + offset[1], 0.0]), RPY,
                       VEL)
    img, truth = render_frame(CAM, LEDS, t0, robot, np.random.default_rng(seed),
                              occluders=occluders)
    return locate_frame(img, t0, CAM, LEDS, _attitude), truth


def _few_rows(led: Led, offset: np.ndarray, t0: float) -> tuple[Occluder, ...]:
    """Occluders leaving a band of ~22 rows of the LED (an 8-bit period is 20 rows here)."""
    robot = RobotState(np.array([led.world[0] + offset[0], led.world[1] + offset[1], 0.0]), RPY, VEL)
    _, truth = render_frame(CAM, [led], t0, robot, np.random.default_rng(0))
    u, v = truth[0].center_uv
    return (Occluder("edge", (u, v + 11.0, 0.0, 1.0)), Occluder("edge", (u, v - 11.0, 0.0, -1.0)))


def test_a_blob_too_short_to_decode_takes_the_id_of_the_led_decoded_just_before() -> None:
    led = LEDS[1]
    first, _ = _frame(led, np.array([0.03, -0.02]), 1000.0)
    assert [f.landmark_id for f in first.fixes] == ["2"]
    off = np.array([0.03, -0.02]) + 0.1 * VEL[:2]
    second, truth = _frame(led, off, 1000.1, _few_rows(led, off, 1000.1), seed=1)
    assert not second.fixes and second.counts["unknown: too few rows"] == 1
    tracked = apply_tracking([first, second], CAM, LEDS)[1]
    assert [f.landmark_id for f in tracked.fixes] == ["2"] and tracked.fixes[0].tracked
    assert tracked.counts["tracked"] == 1 and tracked.counts["unknown: too few rows"] == 0
    true_xy = next(tr for tr in truth if tr.led_id == "2").base_xyz[:2]
    assert np.hypot(*(tracked.fixes[0].base_xyz[:2] - true_xy)) < 0.03
    # off, or the decoded frame too long ago: unknown stays unknown
    off_opts = VlpOptions(track=TrackParams(max_dt_s=0.0))
    assert not apply_tracking([first, second], CAM, LEDS, off_opts)[1].fixes
    late, _ = _frame(led, off, 1001.0, _few_rows(led, off, 1001.0), seed=2)
    assert not apply_tracking([first, late], CAM, LEDS)[1].fixes


def _pending(led: Led, offset: np.ndarray, t0: float):  # type: ignore[no-untyped-def]
    res, truth = _frame(led, offset, t0, _few_rows(led, offset, t0), seed=3)
    assert len(res.pending) == 1
    return res.pending[0], truth


def test_no_id_when_another_led_could_be_the_blob() -> None:
    """An LED 0.2 m from the true one would put the robot within the gate (0.15 m at 0.1 s) plus
    the margin (0.1 m) too: refuse."""
    blob, truth = _pending(LEDS[0], np.array([0.0, 0.02]), 2000.0)
    p = next(tr for tr in truth if tr.led_id == "1").base_xyz
    anchors = Anchors.from_fixes([(blob.t - 0.1, 0, p)])
    rng = np.random.default_rng(0)
    assert identify_by_track(blob, anchors, CAM, LEDS, set(), rng) is not None
    near = Led("9", LEDS[0].world + np.array([0.2, 0.0, 0.0]), 0.175, LEDS[2].code,
               LEDS[2].bit_rate_hz)
    assert identify_by_track(blob, anchors, CAM, [LEDS[0], near], set(), rng) is None
    # the frame already has LED 1 decoded: no second row for it
    assert identify_by_track(blob, anchors, CAM, LEDS, {0}, rng) is None


def test_an_anchor_of_another_led_never_names_the_blob() -> None:
    """The robot's position from LED 3 does not make the blob LED 3 (it is LED 1)."""
    blob, truth = _pending(LEDS[0], np.array([0.02, 0.0]), 3000.0)
    p = next(tr for tr in truth if tr.led_id == "1").base_xyz
    anchors = Anchors.from_fixes([(blob.t - 0.05, 2, p)])
    assert identify_by_track(blob, anchors, CAM, LEDS, set(), np.random.default_rng(0)) is None


@settings(max_examples=12, deadline=None, derandomize=True)
@given(true_led=st.integers(0, 2), anchor_led=st.integers(0, 2),
       dx=st.floats(-0.12, 0.12), dy=st.floats(-0.1, 0.1), dt=st.floats(-0.45, 0.45),
       jx=st.floats(-0.3, 0.3), jy=st.floats(-0.3, 0.3))
def test_a_tracked_id_is_never_wrong(true_led: int, anchor_led: int, dx: float, dy: float,
                                     dt: float, jx: float, jy: float) -> None:
    """Anchors anywhere near the robot (off by up to 0.42 m), of any LED, at any time within the
    window: the answer is the true LED or nothing."""
    blob, truth = _pending(LEDS[true_led], np.array([dx, dy]), 4000.0)
    p = next(tr for tr in truth if tr.led_id == LEDS[true_led].id).base_xyz
    anchors = Anchors.from_fixes([(blob.t + dt, anchor_led, p + np.array([jx, jy, 0.0]))])
    hit = identify_by_track(blob, anchors, CAM, LEDS, set(), np.random.default_rng(1))
    assert hit is None or hit[0] == true_led
    if hit is not None:
        assert np.hypot(*(hit[1].base_xyz[:2] - p[:2])) < 0.05
    if math.hypot(jx, jy) > 0.05 + abs(dt) + 0.05:    # farther than the gate allows
        assert hit is None


def test_track_params_are_checked() -> None:
    from mapcal.errors import InputError

    with pytest.raises(InputError, match="--track-max-dt"):
        TrackParams(max_dt_s=-1.0)
    with pytest.raises(InputError, match="max_speed"):
        TrackParams(max_speed=float("nan"))
