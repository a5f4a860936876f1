"""DWA: vectorised scoring equals a per-sample loop; window and rollout invariants."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mapcal.errors import ParamsError
from mapcal.nav.costmap import build_costmap
from mapcal.nav.dwa import (
    DWAParams,
    LocalGrid,
    dwa_step,
    dynamic_window,
    plan_turns_back,
    rollout,
    rollout_steps,
    sample_velocities,
)
from mapcal.nav.dwa_reference import loop_dwa_scores


@pytest.mark.parametrize("seed", range(6))
def test_vectorised_dwa_matches_loop(seed):
    rng = np.random.default_rng(seed)
    grid = np.where(rng.random((60, 60)) < 0.01, 100, 0).astype(np.int8)
    cm = build_costmap(grid, 0.05, (0.0, 0.0, 0.0))
    free = np.argwhere(cm.costs < 200)
    r, c = free[rng.integers(len(free))]
    pose = np.array([(c + 0.5) * 0.05, (r + 0.5) * 0.05, rng.uniform(-math.pi, math.pi)])
    heading = np.array([math.cos(0.3 * seed), math.sin(0.3 * seed)])
    path = pose[:2] + np.linspace(0, 1.2, 25)[:, None] * heading
    p = DWAParams(vx_samples=6, vth_samples=9)
    vel = (rng.uniform(0, 0.22), rng.uniform(-1, 1))
    lg = LocalGrid(cm.costs, 0.05, cm.origin)
    res = dwa_step(pose, vel, lg, path, p)
    samples = sample_velocities(dynamic_window(vel, p), p)
    ref = loop_dwa_scores(pose, samples, lg, path, p, rollout_steps(samples, p))
    if np.isfinite(ref).any():
        best = int(np.argmin(ref))
        assert (res.v, res.w) == pytest.approx(tuple(samples[best]))
        assert res.cost == pytest.approx(ref[best], rel=1e-9)
        assert res.n_valid == int(np.isfinite(ref).sum())
    else:
        assert res.n_valid == 0 and (res.v, res.w) == (0.0, 0.0)


def test_window_respects_limits_and_acceleration():
    p = DWAParams()
    lo_v, hi_v, lo_w, hi_w = dynamic_window((0.2, 2.8), p)
    assert lo_v == pytest.approx(0.2 - 2.5 / 20) and hi_v == pytest.approx(0.22)
    assert hi_w == pytest.approx(2.84) and lo_w == pytest.approx(2.8 - 3.2 / 20)
    s = sample_velocities((lo_v, hi_v, lo_w, hi_w), p)
    assert (s[:, 0] >= lo_v - 1e-12).all() and (s[:, 1] <= hi_w + 1e-12).all()


def test_rollout_is_exact_arc():
    traj = rollout(np.array([1.0, 2.0, 0.0]), np.array([[0.2, 0.5], [0.2, 0.0]]), 2.0, 40)
    # circle of radius v / w = 0.4 around (1, 2.4)
    d = np.hypot(traj[0, :, 0] - 1.0, traj[0, :, 1] - 2.4)
    np.testing.assert_allclose(d, 0.4, atol=1e-12)
    np.testing.assert_allclose(traj[1, -1], [1.4, 2.0, 0.0], atol=1e-12)


def test_bad_dwa_params():
    with pytest.raises(ParamsError, match="vx_samples"):
        DWAParams(vx_samples=0)
    with pytest.raises(ParamsError, match="max_vel_x"):
        DWAParams(max_vel_x=-1.0)


def test_plan_turns_back_only_where_the_plan_reverses_within_the_distance():
    t = np.linspace(0.0, math.pi, 200)
    u_turn = np.concatenate([np.column_stack([np.zeros(40), np.linspace(-1.0, 0.0, 40, endpoint=False)]),
                             np.column_stack([0.25 - 0.25 * np.cos(t), 0.25 * np.sin(t)]),
                             np.column_stack([np.full(40, 0.5), np.linspace(0.0, -1.0, 40)])])
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(u_turn, axis=0).T))])
    entry = 39  # the U's start, (0, 0): the plan reverses within its half circle (0.79 m)
    assert plan_turns_back(u_turn, s, entry, 0.65, 0.05)  # 0.65 m on: past the 90-degree point
    assert not plan_turns_back(u_turn, s, entry, 0.3, 0.05)  # less than a quarter circle on
    assert not plan_turns_back(u_turn, s, 0, 0.65, 0.05)  # 1 m before the turn: straight ahead
    line = np.column_stack([np.linspace(0.0, 2.0, 100), np.zeros(100)])
    ls = np.linspace(0.0, 2.0, 100)
    assert not plan_turns_back(line, ls, 10, 0.65, 0.05)
    assert not plan_turns_back(line, ls, 95, 0.65, 0.05)  # the plan ends within the distance
