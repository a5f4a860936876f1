"""Unit tests of the synth building blocks against analytic truth."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mapcal.errors import InputError
from mapcal.synth import lidar
from mapcal.synth.floorplan import MARGIN, render_plan
from mapcal.synth.params import SynthParams
from mapcal.synth.streams import SE2, vlp_observations, world_to_slam_from_start
from mapcal.synth.tour import DWELL, V_MAX, W_MAX, Trajectory, clearance_map, drive
from mapcal.synth.world import Box, World, build_world, mirror_world, rasterize

RES = 0.02


def _room(w: float = 4.0, h: float = 3.0, t: float = 0.1) -> World:
    boxes = (Box(0, 0, w, t, "wall"), Box(0, h - t, w, h, "wall"), Box(0, 0, t, h, "wall"),
             Box(w - t, 0, w, h, "wall"))
    return World(w, h, boxes, (), np.zeros((0, 2)), np.zeros((0, 2)))


def _analytic_ranges(pose, angles, lo, hi):
    """Distance from pose to the inside faces of the box [lo, hi] along each beam."""
    th = pose[2] + angles
    dx, dy = np.cos(th), np.sin(th)
    with np.errstate(divide="ignore"):
        tx = np.where(dx > 0, (hi[0] - pose[0]) / dx, (lo[0] - pose[0]) / dx)
        ty = np.where(dy > 0, (hi[1] - pose[1]) / dy, (lo[1] - pose[1]) / dy)
    return np.minimum(np.abs(tx), np.abs(ty))


def test_cast_rays_matches_the_analytic_room():
    room = _room()
    occ = rasterize(room, RES)
    clear = clearance_map(occ, RES)
    poses = np.array([[1.3, 1.1, 0.3], [3.2, 2.0, -2.0], [0.6, 0.5, 1.0]])
    angles = lidar.beam_angles(360)
    got = lidar.cast_rays(clear, RES, poses, angles, range_max=3.5)
    for pose, r in zip(poses, got, strict=True):
        want = _analytic_ranges(pose, angles, (0.1, 0.1), (3.9, 2.9))
        inside = want < 3.4
        assert np.all(np.isfinite(r[inside]))
        assert np.max(np.abs(r[inside] - want[inside])) <= 1.5 * RES
        assert np.all(~np.isfinite(r[want > 3.55]))


def test_noisy_ranges_drop_and_limit():
    rng = np.random.default_rng(1)
    true = np.full((200, 360), 2.0)
    true[:, :10] = np.inf
    r = lidar.noisy_ranges(true, rng, sigma=0.01, range_min=0.12, range_max=3.5,
                           dropout=0.05, spurious=0.0, mixed=0.0)
    assert 0.04 < np.isnan(r).mean() < 0.06
    assert np.all(np.isinf(r[:, :10]) | np.isnan(r[:, :10]))
    finite = r[np.isfinite(r)]
    assert abs(finite.std() - 0.01) < 0.001 and abs(finite.mean() - 2.0) < 0.001


def test_noisy_ranges_mixed_pixels_and_weak_far_returns():
    rng = np.random.default_rng(2)
    true = np.where(np.arange(360) < 180, 1.0, 2.0)[None, :].repeat(500, axis=0)
    true[:, 300:] = 3.4                                     # far wall: weak returns
    r = lidar.noisy_ranges(true, rng, sigma=0.0, range_min=0.12, range_max=3.5, dropout=0.0,
                           spurious=0.0, far_dropout=0.3, mixed=1.0)
    edge = r[:, 179]                                       # beam at the 1 m -> 2 m depth edge
    assert np.all((edge >= 1.0) & (edge <= 2.0)) and edge.std() > 0.2
    np.testing.assert_array_equal(r[:, 10:170], 1.0)
    assert 0.2 < np.isnan(r[:, 301:359]).mean() < 0.35


def test_log_odds_counts_each_cell_of_a_beam_once():
    spec = lidar.GridSpec(0.0, 0.0, 0.05, 4, 40)
    start = np.array([[0.025, 0.025], [0.025, 0.125]])
    end = np.array([[1.025, 0.025], [0.525, 0.125]])
    hits, misses = lidar.log_odds(start, end, np.array([True, False]), spec)
    np.testing.assert_array_equal(misses[0, :20], 1)
    assert hits[0, 20] == 1 and misses[0, 20] == 0 and hits.sum() == 1
    np.testing.assert_array_equal(misses[2, :11], 1)        # no-hit beam clears its end cell
    assert misses.sum() == 20 + 11


def test_occupancy_grid_log_odds_rule():
    hits = np.array([[0, 1, 0, 1, 5]])
    misses = np.array([[0, 0, 4, 2, 1]])
    grid = lidar.occupancy_grid(hits, misses)
    p = 1 / (1 + np.exp(-(hits * lidar.L_OCC + misses * lidar.L_FREE)))
    np.testing.assert_array_equal(grid[0, 1:], np.round(100 * p[0, 1:]).astype(np.int8))
    assert grid[0, 0] == -1 and grid.dtype == np.int8


finite = st.floats(-50, 50, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(finite, finite, st.floats(-7, 7), finite, finite, st.floats(-7, 7))
def test_se2_inverse_and_pose_mapping(x, y, yaw, px, py, pyaw):
    t = SE2(x, y, yaw)
    pose = np.array([[px, py, pyaw]])
    back = t.inverse().apply_pose(t.apply_pose(pose))
    np.testing.assert_allclose(back[:, :2], pose[:, :2], atol=1e-9)
    assert math.isclose(math.remainder(back[0, 2] - pyaw, 2 * math.pi), 0.0, abs_tol=1e-9)
    # the start pose of a run is the SLAM origin with yaw 0
    origin = world_to_slam_from_start(pose[0]).apply_pose(pose)
    np.testing.assert_allclose(origin[0, :2], 0.0, atol=1e-9)
    assert math.isclose(math.remainder(origin[0, 2], 2 * math.pi), 0.0, abs_tol=1e-9)


def test_drive_respects_turtlebot_limits_and_dwells():
    path = np.array([[1.0, 1.0], [2.0, 1.0], [2.0, 2.0], [1.0, 2.0]])
    dwell = np.array([True, False, True, False])
    tr = drive(path, dwell, start_yaw=2.5)
    dt = np.diff(tr.t)
    assert np.all(dt > 0)
    v = np.linalg.norm(np.diff(tr.pose[:, :2], axis=0), axis=1) / dt
    w = np.abs(np.diff(tr.pose[:, 2])) / dt
    assert v.max() <= V_MAX + 1e-9 and w.max() <= W_MAX + 1e-9
    np.testing.assert_allclose(tr.pose[0], [1.0, 1.0, 2.5])
    still = (np.linalg.norm(np.diff(tr.pose[:, :2], axis=0), axis=1) < 1e-12) & (
        np.abs(np.diff(tr.pose[:, 2])) < 1e-12)
    assert np.isclose(dt[still].sum(), 2 * DWELL)
    assert isinstance(tr, Trajectory) and tr.duration > (3.0 / V_MAX)


def test_vlp_fixes_only_within_view_radius_and_stamped_with_offset():
    t = np.array([0.0, 100.0])
    tr = Trajectory(t, np.array([[0.0, 0.0, 0.0], [20.0, 0.0, 0.0]]))
    lights = np.array([[5.0, 0.3], [15.0, -0.2]])
    obs = vlp_observations(tr, lights, np.random.default_rng(0), rate=10.0, sigma=0.0,
                           view_radius=0.6, t0=1000.0, time_offset=0.25, jitter=0.0, drop=0.0)
    d = np.linalg.norm(obs.xy - lights[obs.landmark - 1], axis=1)
    assert d.max() <= 0.6 + 1e-9 and set(obs.landmark) == {1, 2}
    inst = obs.t - 1000.0 - 0.25                          # back to the SLAM clock
    np.testing.assert_allclose(obs.xy[:, 0], inst * 0.2, atol=1e-9)


def test_rasterize_area_and_mirror_round_trip():
    world = build_world(np.random.default_rng(3), 12.0, 9.0)
    occ = rasterize(world, RES)
    assert occ.shape == (450, 600)
    box = rasterize(_room(2.0, 2.0, 0.2), RES)
    assert box.sum() == round((2.0 * 2.0 - 1.6 * 1.6) / RES ** 2)      # 2 x 2 m room, 0.2 m walls
    twice = mirror_world(mirror_world(world, True, True), True, True)
    for a, b in zip(world.boxes, twice.boxes, strict=True):
        np.testing.assert_allclose([a.x0, a.y0, a.x1, a.y1], [b.x0, b.y0, b.x1, b.y1], atol=1e-9)
    assert {p.id for p in world.places} >= {"D49", "D50"}


def test_floor_plan_projection_and_marks():
    world = build_world(np.random.default_rng(4), 12.0, 9.0)
    lights = np.array([[3.0, 4.0]])
    plan = render_plan(world, "floormap", 0.03, lights, np.random.default_rng(5))
    su, sv = plan.world_to_layout[0, 0], -plan.world_to_layout[1, 1]
    ku, kv = 1 + np.asarray(plan.scale_error)
    assert math.isclose(su, ku / 0.03) and math.isclose(sv, kv / 0.03)
    # the building's top-left outer corner sits MARGIN metres in from the image's top-left edge
    u, v = plan.to_pixel(np.array([[0.0, world.height]]))[0]
    assert math.isclose(u + 0.5, MARGIN * su) and math.isclose(v + 0.5, MARGIN * sv)
    mu, mv = np.round(plan.to_pixel(lights)[0]).astype(int)
    assert plan.image[mv, mu] < 200                       # the light's cross is drawn there
    assert len(plan.moves) == 3


def test_drawn_walls_sit_where_world_to_layout_puts_them():
    """Pixel convention check: dark wall pixels span the projected wall faces (to 1 px)."""
    world = _room(6.0, 4.0, 0.3)
    plan = render_plan(world, "blueprint", 0.02, np.zeros((0, 2)), np.random.default_rng(0))
    row = int(round(plan.to_pixel(np.array([[3.0, 2.0]]))[0, 1]))
    dark = np.flatnonzero(plan.image[row] < 128)
    (u_out, _), (u_in, _) = plan.to_pixel(np.array([[0.0, 2.0], [0.3, 2.0]]))
    left = dark[dark < plan.image.shape[1] / 2]
    assert abs(left.min() - u_out) <= 1.0 and abs(left.max() - u_in) <= 1.0
    col = int(round(plan.to_pixel(np.array([[3.0, 2.0]]))[0, 0]))
    dark_v = np.flatnonzero(plan.image[:, col] < 128)
    (_, v_top), (_, v_in) = plan.to_pixel(np.array([[3.0, 4.0], [3.0, 3.7]]))
    top = dark_v[dark_v < plan.image.shape[0] / 2]
    assert abs(top.min() - v_top) <= 1.0 and abs(top.max() - v_in) <= 1.0


@pytest.mark.parametrize("kwargs", [dict(width=-1.0), dict(height=0.0), dict(landmarks=0),
                                    dict(resolution=0.0), dict(resolution=float("inf")),
                                    dict(layout_kind="sketch"), dict(seed=-3),
                                    dict(width=500.0)])
def test_params_reject_bad_values(kwargs):
    with pytest.raises(InputError):
        SynthParams(**kwargs)
