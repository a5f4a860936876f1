"""--time-offset auto (DESIGN 4.5, 6.7): the estimate, its refusals and the timing diagnosis."""

from __future__ import annotations

import numpy as np
import pytest

from mapcal import time_offset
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


def _stops(moving: bool, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Six 5 s stops under lights with SLAM logged only there (4 s gaps between), 8 mm SLAM
    noise; ``moving``: the robot creeps along at 0.3 m/s instead of standing still."""
    rng = np.random.default_rng(seed)
    lights = rng.uniform(-10, 10, (6, 2))
    vt, vxy, st, sxy = [], [], [], []
    for k, light in enumerate(lights):
        ts = 10.0 * k + np.arange(-0.5, 5.5, 0.05)
        tv = 10.0 * k + np.arange(0.025, 5.0, 0.1)
        creep = 0.3 if moving else 0.0
        path_s, path_v = creep * (ts - 10.0 * k), creep * (tv - 10.0 * k)
        st.append(ts)
        sxy.append(light + np.column_stack([path_s, 0.2 * np.sin(path_s)])
                   + rng.normal(0, 0.008, (ts.size, 2)))
        vt.append(tv)
        vxy.append(light + np.column_stack([path_v, 0.2 * np.sin(path_v)])
                   + rng.normal(0, 0.01, (tv.size, 2)))
    return np.concatenate(vt), np.concatenate(vxy), np.concatenate(st), np.concatenate(sxy)


def test_noisy_slam_of_a_robot_standing_still_is_not_motion() -> None:
    # SLAM noise alone differentiated at 20 Hz reads ~0.2 m/s; standing still under each light
    # the offset is not determined, whatever the search width (it was "+2.85 s +- 0.17 s")
    vt, vxy, st, sxy = _stops(moving=False)
    for width in (5.0, 20.0):
        with pytest.raises(CalibrationError, match="hardly moved"):
            estimate_time_offset(vt, vxy, st, sxy, max_offset=width)
    vt, vxy, st, sxy = _stops(moving=True)
    est = estimate_time_offset(vt + 0.4, vxy, st, sxy)
    assert abs(est.offset_s - 0.4) < 3 * est.sigma_s + 0.01
    assert 0.25 < est.speed_rms < 0.35    # the 0.3 m/s creep, net of the noise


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


def _passes_with_smooth_drift(seed: int, passes: int = 12, noise: float = 0.02
                              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """Passes under lights as :func:`_passes_with_drift`, the SLAM drift a smooth function of time
    (per axis three sinusoids, periods 60-200 s, 3 cm in all) as SLAM drift is over minutes.

    Also returns the noise-only bound on the offset's sigma: VLP noise over the root sum of the
    squared speeds at the observations (the drift can only add to it)."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, passes * 20.0, 0.05)
    pos = np.zeros((t.size, 2))
    for k in range(passes):
        light = rng.uniform(-5, 5, 2)
        a_in, a_out = rng.uniform(0, 2 * np.pi, 2)
        u = t - 20.0 * k
        sel = (u >= 0) & (u < 20.0)
        s_in = np.clip(0.2 * (u - 5.0), -1.0, 0.0)
        s_out = np.clip(0.2 * (u - 8.0), 0.0, 1.0)
        path = (light + s_in[:, None] * [np.cos(a_in), np.sin(a_in)]
                + s_out[:, None] * [np.cos(a_out), np.sin(a_out)])
        pos[sel] = path[sel]
    drift = np.zeros_like(pos)
    for j in range(2):
        for period, amp in zip(rng.uniform(60, 200, 3), rng.dirichlet(np.ones(3)) * 0.03, strict=True):
            drift[:, j] += amp * np.sin(2 * np.pi * t / period + rng.uniform(0, 2 * np.pi))
    vt = t[::2]
    near = ((vt % 20.0) > 0.5) & ((vt % 20.0) < 12.5)
    vxy = pos[::2][near] + rng.normal(0, noise, (int(near.sum()), 2))
    speed2 = float((np.gradient(pos, t, axis=0)[::2][near] ** 2).sum())
    return vt[near], vxy, 1.7e9 + t, pos + drift + rng.normal(0, 0.005, pos.shape), noise / speed2 ** 0.5


def test_smooth_drift_is_modelled_near_the_noise_bound() -> None:
    """With drift a smooth function of time the estimate is within 3 sigma on every drive, the
    sigma within 2.5 times the noise-only bound, and the RMS error over the drives within 2.5
    times that bound, while the plain rigid fit (the scan's minimum) is off by more."""
    errors, bounds, scan_errors = [], [], []
    for seed in range(4):
        vt, vxy, st, sxy, bound = _passes_with_smooth_drift(seed)
        est = estimate_time_offset(1.7e9 + vt + 0.8, vxy, st, sxy)
        err = est.offset_s - 0.8
        assert abs(err) < 3 * est.sigma_s
        assert bound <= est.sigma_s < 2.5 * bound
        scan = scan_offsets(1.7e9 + vt + 0.8, vxy, st, sxy, 0.8 + np.linspace(-0.3, 0.3, 601))
        errors.append(err)
        bounds.append(bound)
        scan_errors.append(scan.offsets[scan.best()] - 0.8)
    rms = float(np.sqrt(np.mean(np.square(errors))))
    assert rms < 2.5 * float(np.mean(bounds))
    assert rms < 0.5 * float(np.sqrt(np.mean(np.square(scan_errors))))


def test_stationary_robot_with_drift_is_refused() -> None:
    vt, vxy, st, sxy, _ = _passes_with_smooth_drift(1, passes=4)
    still_s = np.repeat(sxy[:1], st.size, 0) + np.linspace(0, 0.02, st.size)[:, None]  # drifting
    with pytest.raises(CalibrationError, match="hardly moved"):
        estimate_time_offset(1.7e9 + vt, np.repeat(vxy[:1], vt.size, 0), st, still_s)


def test_whitening_matches_the_dense_covariance_and_blocks_it() -> None:
    """L⁻¹ of the drift covariance: against a dense reference, and block-diagonal beyond GP_BLOCK."""
    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0, 300, 60))
    raw, cols = rng.normal(size=(60, 2)), rng.normal(size=(4, 60, 2))
    drift = time_offset._Drift(amp_m=0.01, length_s=30.0, noise_m=0.02)
    cov = 0.01 ** 2 * np.exp(-0.5 * ((t[:, None] - t[None, :]) / 30.0) ** 2) + 0.02 ** 2 * np.eye(60)
    rw, xw = time_offset._whiten(t, raw, cols, time_offset._factors(t, drift))
    # whitened inner products are those of the inverse covariance, per axis
    inv = np.linalg.inv(cov)
    assert np.allclose(rw @ rw, np.einsum("nd,nm,md->", raw, inv, raw))
    assert np.allclose(xw.T @ rw, np.einsum("knd,nm,md->k", cols, inv, raw))
    old = time_offset.GP_BLOCK
    try:
        time_offset.GP_BLOCK = 25                                     # 3 stretches of 20
        rw3, _ = time_offset._whiten(t, raw, cols, time_offset._factors(t, drift))
    finally:
        time_offset.GP_BLOCK = old
    blocked = sum(np.einsum("nd,nm,md->", raw[b], np.linalg.inv(cov[b, b]), raw[b])
                  for b in (slice(0, 20), slice(20, 40), slice(40, 60)))
    assert np.isclose(rw3 @ rw3, blocked)


def test_drift_model_fit_recovers_amplitude_and_noise() -> None:
    """REML of residuals drawn from the drift model (known amplitude and noise) recovers them."""
    rng = np.random.default_rng(7)
    t = np.sort(rng.uniform(0, 600, 800))
    cov = 0.015 ** 2 * np.exp(-0.5 * ((t[:, None] - t[None, :]) / 40.0) ** 2)
    drift = np.linalg.cholesky(cov + 1e-12 * np.eye(t.size)) @ rng.normal(size=(t.size, 2))
    cols = np.stack([rng.normal(size=(t.size, 2)), np.tile([1.0, 0.0], (t.size, 1)),
                     np.tile([0.0, 1.0], (t.size, 1)), rng.normal(size=(t.size, 2))])
    raw = drift + rng.normal(0, 0.03, (t.size, 2)) + cols[1] * 0.3 - cols[2] * 0.1
    _, fit = time_offset._fit_drift(t, raw, cols, 40.0)
    assert abs(fit.noise_m - 0.03) < 0.003
    assert 0.5 * 0.015 < fit.amp_m < 2.0 * 0.015


def test_long_drive_is_cut_into_stretches() -> None:
    """Beyond GP_BLOCK observations the covariance is blocked; the estimate still holds."""
    vt, vxy, st, sxy, bound = _passes_with_smooth_drift(2, passes=6)
    old = time_offset.GP_BLOCK
    try:
        time_offset.GP_BLOCK = 150                                    # ~700 fixes: 5 stretches
        est = estimate_time_offset(1.7e9 + vt + 0.8, vxy, st, sxy)
    finally:
        time_offset.GP_BLOCK = old
    assert abs(est.offset_s - 0.8) < 3 * est.sigma_s
    assert est.sigma_s < 3 * bound


def test_long_drive_is_refined_on_a_subsample() -> None:
    """Beyond REFINE_MAX_FIXES fixes the refinement takes every k-th one; the estimate and its
    (larger, honest) uncertainty still hold."""
    vt, vxy, st, sxy, bound = _passes_with_smooth_drift(2, passes=6)
    old = time_offset.REFINE_MAX_FIXES
    try:
        time_offset.REFINE_MAX_FIXES = 250                            # ~700 fixes: every 3rd
        est = estimate_time_offset(1.7e9 + vt + 0.8, vxy, st, sxy)
    finally:
        time_offset.REFINE_MAX_FIXES = old
    assert abs(est.offset_s - 0.8) < 3 * est.sigma_s
    assert bound < est.sigma_s < 5 * bound
    assert est.n_paired > 600            # reported over the whole drive


def test_a_search_of_a_billion_seconds_costs_only_the_overlap() -> None:
    """A VLP on wall-clock time against SLAM on sim time: ±2e9 s is searched only where the
    streams overlap (a grid of 2e9 / 0.05 candidates would not fit in memory)."""
    vt, vxy, st, sxy = _drive()
    sim = st - 1.7e9 + 100.0                                        # SLAM clock: sim time
    est = estimate_time_offset(1.7e9 + vt + 0.4, vxy, sim, sxy, max_offset=2e9)
    assert abs(est.offset_s - (1.7e9 - 100.0 + 0.4)) < 0.01
    with pytest.raises(CalibrationError, match="narrow --max-offset"):
        time_offset.candidate_offsets(np.arange(0.0, 1e5), np.arange(0.0, 1e5, 0.05), 0.0, 1e6,
                                      0.05, 0.1)
    diag = diagnose_disagreement(1.7e9 + vt + 0.4, vxy, sim, sxy, 0.0, max_offset=2e9)
    assert diag.better_offset_s is not None and abs(diag.better_offset_s - (1.7e9 - 99.6)) < 0.1


def test_world_coordinates_far_from_the_origin_change_nothing() -> None:
    vt, vxy, st, sxy = _drive()
    near = estimate_time_offset(1.7e9 + vt + 0.4, vxy, st, sxy)
    far = estimate_time_offset(1.7e9 + vt + 0.4, vxy + [1e4, -3e4], st, sxy + [2e5, 5e4])
    assert abs(far.offset_s - near.offset_s) < 1e-6
    assert abs(far.sigma_s - near.sigma_s) < 1e-6


def test_sparse_slam_asks_for_a_wider_pairing_window() -> None:
    vt, vxy, st, sxy = _drive()
    with pytest.raises(AssociationError, match="raise --max-dt"):
        estimate_time_offset(1.7e9 + vt, vxy, st[::20], sxy[::20])        # SLAM at 1 Hz


def test_empty_streams_are_refused_in_one_line() -> None:
    vt, vxy, st, sxy = _drive()
    with pytest.raises(AssociationError, match="no VLP observations"):
        estimate_time_offset(vt[:0], vxy[:0], st, sxy)
    with pytest.raises(AssociationError, match="no SLAM poses"):
        diagnose_disagreement(vt, vxy, st[:0], sxy[:0], 0.0)
