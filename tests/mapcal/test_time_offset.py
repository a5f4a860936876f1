"""--time-offset auto (DESIGN 4.5, 6.7): the estimate, its refusals and the timing diagnosis."""

from __future__ import annotations

import numpy as np
import pytest

from mapcal.errors import AssociationError, CalibrationError
from mapcal.time_offset import diagnose_disagreement, estimate_time_offset, scan_offsets


def _drive(seed: int = 0, noise: float = 0.02) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A robot on a smooth loop at ~0.3 m/s: SLAM at 20 Hz (its own frame), VLP at 10 Hz (world)."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 120.0, 0.05)
    world = np.column_stack([4 * np.cos(t / 13), 3 * np.sin(t / 9)])
    yaw = 0.7
    rot = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
    slam = world @ rot.T + [1.0, -2.0] + rng.normal(0, 0.005, world.shape)
    vt = t[::2] + 0.013
    vxy = np.column_stack([np.interp(vt, t, world[:, i]) for i in range(2)])
    return vt, vxy + rng.normal(0, noise, vxy.shape), 1.7e9 + t, slam


@pytest.mark.parametrize("true_offset", [-3.21, 0.0, 0.4, 2.5])
def test_recovers_the_offset_with_sign(true_offset: float) -> None:
    """Positive = the VLP clock is ahead: its stamps are the SLAM instants plus the offset."""
    vt, vxy, st, sxy = _drive()
    est = estimate_time_offset(1.7e9 + vt + true_offset, vxy, st, sxy)
    assert abs(est.offset_s - true_offset) < 0.01
    assert 0 < est.sigma_s < 0.02
    assert abs(est.offset_s - true_offset) < 4 * est.sigma_s + 0.002


def test_refines_below_the_slam_period() -> None:
    vt, vxy, st, sxy = _drive(noise=0.0)
    est = estimate_time_offset(1.7e9 + vt + 0.0237, vxy, st, sxy)
    assert abs(est.offset_s - 0.0237) < 0.005 < est.step_s           # step = 0.05 s SLAM period


def test_stationary_robot_is_refused_with_the_reason() -> None:
    vt, vxy, st, sxy = _drive()
    still_v = np.repeat(vxy[:1], vt.size, axis=0)
    still_s = np.repeat(sxy[:1], st.size, axis=0)
    with pytest.raises(CalibrationError, match="hardly moved"):
        estimate_time_offset(1.7e9 + vt, still_v, st, still_s)


def test_offset_beyond_the_search_is_refused() -> None:
    vt, vxy, st, sxy = _drive()
    with pytest.raises((CalibrationError, AssociationError), match="max-offset"):
        estimate_time_offset(1.7e9 + vt + 4.0, vxy, st, sxy, max_offset=2.0)


def test_no_overlap_gives_both_spans() -> None:
    vt, vxy, st, sxy = _drive()
    with pytest.raises(AssociationError, match=r"VLP times .* SLAM times"):
        estimate_time_offset(1.7e9 + vt + 500.0, vxy, st, sxy)


def test_scan_minimum_at_true_offset() -> None:
    vt, vxy, st, sxy = _drive(noise=0.0)
    scan = scan_offsets(1.7e9 + vt, vxy, st, sxy, np.linspace(-1, 1, 41))
    assert abs(scan.offsets[scan.best()] - 0.0) <= 0.05
    assert np.nanmax(scan.rms_m) > 10 * np.nanmin(scan.rms_m)


def test_diagnosis_names_the_better_offset_or_clears_timing() -> None:
    vt, vxy, st, sxy = _drive()
    wrong = diagnose_disagreement(1.7e9 + vt + 1.5, vxy, st, sxy, 0.0)
    assert wrong.better_offset_s is not None and abs(wrong.better_offset_s - 1.5) <= 0.05
    assert "fits clearly better" in wrong.message and "--time-offset 1.5" in wrong.message
    fine = diagnose_disagreement(1.7e9 + vt + 1.5, vxy + [0.5, 0.0] * (vt[:, None] > 60), st, sxy, 1.5)
    assert fine.better_offset_s is None and fine.message.startswith("timing is not the cause")
    still = diagnose_disagreement(1.7e9 + vt, np.repeat(vxy[:1], vt.size, 0), st,
                                  np.repeat(sxy[:1], st.size, 0), 0.0)
    assert still.better_offset_s is None and "hardly moved" in still.message


def _passes_with_drift(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Passes under 8 lights: in straight at 0.2 m/s, 3 s still, out another way; the SLAM pose
    carries a different constant 3 cm drift on every pass (what SLAM drift looks like over seconds)."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 8 * 20.0, 0.05)
    pos = np.zeros((t.size, 2))
    drift = np.zeros((t.size, 2))
    for k in range(8):
        light = rng.uniform(-5, 5, 2)
        a_in, a_out = rng.uniform(0, 2 * np.pi, 2)
        u = t - 20.0 * k
        sel = (u >= 0) & (u < 20.0)
        s_in = np.clip(0.2 * (u - 5.0), -1.0, 0.0)       # arrive at 5 s, 1 m from afar
        s_out = np.clip(0.2 * (u - 8.0), 0.0, 1.0)       # leave at 8 s
        path = (light + s_in[:, None] * [np.cos(a_in), np.sin(a_in)]
                + s_out[:, None] * [np.cos(a_out), np.sin(a_out)])
        pos[sel] = path[sel]
        drift[sel] = rng.normal(0, 0.03, 2)
    vt = t[::2]
    near = ((vt % 20.0) > 0.5) & ((vt % 20.0) < 12.5)       # the VLP sees the light near it only
    vxy = pos[::2][near] + rng.normal(0, 0.005, (int(near.sum()), 2))
    return vt[near], vxy, 1.7e9 + t, pos + drift + rng.normal(0, 0.002, pos.shape)


@pytest.mark.parametrize("seed", [2, 4, 5])
def test_drift_constant_during_a_pass_does_not_bias_the_offset(seed: int) -> None:
    """A constant drift during a straight pass looks like a time shift; it is modelled per pass.

    On these drives a plain rigid fit of the whole drive (the scan's minimum)
    is off by more than 0.02 s; the estimate must be within 0.01 s."""
    vt, vxy, st, sxy = _passes_with_drift(seed)
    true_offset = 0.8
    est = estimate_time_offset(1.7e9 + vt + true_offset, vxy, st, sxy)
    assert abs(est.offset_s - true_offset) < 0.01
    assert abs(est.offset_s - true_offset) < 3 * est.sigma_s + 0.002
    scan = scan_offsets(1.7e9 + vt + true_offset, vxy, st, sxy,
                        true_offset + np.linspace(-0.3, 0.3, 121))
    assert abs(scan.offsets[scan.best()] - true_offset) > 0.02


def test_straight_constant_speed_drive_is_refused_as_flat() -> None:
    """At constant velocity on a straight line a clock offset is just a shift along the line,
    which the rigid fit absorbs: the score is flat and the estimate must be refused."""
    rng = np.random.default_rng(4)
    t = np.arange(0.0, 60.0, 0.05)
    world = np.column_stack([0.2 * t, np.full(t.size, 1.0)])
    vt = t[20:-20:2]
    vxy = np.column_stack([0.2 * vt, np.full(vt.size, 1.0)]) + rng.normal(0, 0.02, (vt.size, 2))
    with pytest.raises(CalibrationError, match="hardly changes|edge of the search"):
        estimate_time_offset(1.7e9 + vt + 0.5, vxy, 1.7e9 + t, world + [3.0, -1.0])
