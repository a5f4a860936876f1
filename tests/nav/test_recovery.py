"""Recovery behaviours: they fire when progress stops, replanning frees the robot, limits hold."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from mapcal.errors import ParamsError
from mapcal.gridmap import OccupancyMap
from mapcal.nav import planners
from mapcal.nav.bucket_field import pad_costs, traversal_lut
from mapcal.nav.costmap import build_costmap
from mapcal.nav.dijkstra import passable_cells
from mapcal.nav.planners import PlanRequest
from mapcal.nav.recovery import RecoveryParams, behavior_name, blocked_passage, start_behavior
from mapcal.nav.ros_params import NavParams, nav_params_from_mapping
from mapcal.nav.route import _replanner, plan_route  # _replanner: the simulation's replanning
from mapcal.nav.sim import simulate

FAST = RecoveryParams(oscillation_timeout=4.0, oscillation_distance=0.3, number_of_retries=3)


def blocked_plan() -> np.ndarray:
    """Straight from (0, -1) to (3.5, -1) through the office's middle wall (no door there)."""
    return np.column_stack([np.linspace(0.0, 3.5, 71), np.full(71, -1.0)])


def test_stalled_robot_runs_the_behaviours_round_robin_then_aborts(office_map):
    cm = build_costmap(office_map.to_occupancy_grid(), 0.05, office_map.origin)
    dwa = NavParams().dwa
    sim = simulate(blocked_plan(), (0.0, -1.0, 0.0), (3.5, -1.0), None, cm, dwa, recovery=FAST)
    assert not sim.arrived and sim.reason.startswith("aborted: oscillation trigger after 3 recoveries")
    assert [e.behavior for e in sim.recoveries] == ["clear_costmap", "spin", "backup"]
    assert all(e.trigger == "oscillation" for e in sim.recoveries)
    assert sim.collisions == 0 and sim.replans == 0
    # each recovery started where the robot was stuck: at the wall (x = 2.025), not elsewhere
    assert all(1.5 < e.x < 2.03 for e in sim.recoveries)


def test_replanning_after_a_recovery_reaches_the_goal(office_map):
    good = plan_route(office_map, (0.0, -1.0), (3.5, -1.0))
    cm = good.costmap
    calls = []

    def replan(pose: np.ndarray, blocked: np.ndarray | None = None) -> np.ndarray:
        calls.append(pose.copy())
        return plan_route(office_map, tuple(pose[:2]), (3.5, -1.0)).waypoints[:, :2]

    sim = simulate(blocked_plan(), (0.0, -1.0, 0.0), (3.5, -1.0), None, cm, NavParams().dwa,
                   replan=replan)  # default patience: time to turn towards the door
    assert sim.arrived and sim.collisions == 0, sim.reason
    assert sim.recoveries[0].behavior == "clear_costmap" and sim.replans >= 1 and calls


def test_easy_route_fires_no_recovery(office_map):
    r = plan_route(office_map, (0.0, -1.0, 0.0), (3.5, 1.0), simulate=True)
    assert r.simulation.arrived and r.simulation.recoveries == () and r.simulation.replans == 0


def test_disabled_recoveries_abort_at_the_first_trigger(office_map):
    cm = build_costmap(office_map.to_occupancy_grid(), 0.05, office_map.origin)
    rp = RecoveryParams(oscillation_timeout=2.0, recovery_behavior_enabled=False)
    sim = simulate(blocked_plan(), (0.0, -1.0, 0.0), (3.5, -1.0), None, cm, NavParams().dwa, recovery=rp)
    assert sim.reason == "aborted: oscillation trigger, recovery behaviours disabled" and not sim.recoveries


def drive(behavior, legal_pose=True, steps=2000):
    pose, vel = np.array([0.0, 0.0, 0.3]), (0.0, 0.0)
    for _ in range(steps):
        v, w, done = behavior.step(pose, vel)
        if done:
            return pose
        pose = pose + np.array([v * math.cos(pose[2]), v * math.sin(pose[2]), w]) * 0.05
        vel = (v, w)
    raise AssertionError("behaviour never finished")


def test_spin_turns_spin_dist_and_backup_drives_backup_dist():
    rp = RecoveryParams()
    spun = drive(start_behavior("spin", rp, 0.05, 1.0, 3.2, 2.5, -1.0, lambda p: np.ones(len(p), bool)))
    assert spun[2] - 0.3 == pytest.approx(-rp.spin_dist, abs=0.02)
    back = drive(start_behavior("backup", rp, 0.05, 1.0, 3.2, 2.5, 1.0, lambda p: np.ones(len(p), bool)))
    assert math.hypot(*back[:2]) == pytest.approx(rp.backup_dist, abs=0.01)
    assert back[0] < 0  # backwards: against the heading 0.3 rad
    stopped = drive(start_behavior("backup", rp, 0.05, 1.0, 3.2, 2.5, 1.0, lambda p: np.zeros(len(p), bool)))
    np.testing.assert_array_equal(stopped[:2], [0.0, 0.0])  # an obstacle behind: no motion


def test_ros_names_of_the_behaviours():
    move_base = {"move_base": {"recovery_behaviors": [
        {"name": "conservative_reset", "type": "clear_costmap_recovery/ClearCostmapRecovery"},
        {"name": "rotate_recovery", "type": "rotate_recovery/RotateRecovery"}],
        "oscillation_timeout": 8.0, "oscillation_distance": 0.3, "planner_patience": 4.0,
        "controller_patience": 12.0, "conservative_reset": {"reset_distance": 3.0}}}
    p = nav_params_from_mapping(move_base).recovery
    assert p.recovery_behaviors == ("clear_costmap", "spin")
    assert (p.oscillation_timeout, p.oscillation_distance, p.planner_patience,
            p.controller_patience) == (8.0, 0.3, 4.0, 12.0)
    nav2 = nav_params_from_mapping({"recovery_behaviors": ["spin", "backup", "wait"]}).recovery
    assert nav2.recovery_behaviors == ("spin", "backup", "wait")
    assert behavior_name("BackUp".lower().replace("backup", "back_up")) == "backup"
    with pytest.raises(ParamsError, match="recovery_behaviors.*dance"):
        nav_params_from_mapping({"recovery_behaviors": ["dance"]})


def two_door_map() -> OccupancyMap:
    """6 x 4 m, a wall at col 60 with a narrow door (5 cells, one passable column) near the
    start and a wide door (20 cells) far away."""
    g = np.zeros((80, 120), np.int8)
    g[[0, 1, 2, -3, -2, -1], :] = 100
    g[:, [0, 1, 2, -3, -2, -1]] = 100
    g[:, 60:62] = 100
    g[20:25, 60:62] = 0   # narrow door
    g[55:75, 60:62] = 0   # wide door
    return OccupancyMap.from_occupancy_grid(g, 0.05, (0.0, 0.0, 0.0))


def test_blocked_passage_closes_the_narrow_door_ahead_and_keeps_the_robot_free():
    occ = two_door_map()
    r = plan_route(occ, (2.0, 1.1), (4.0, 1.1))
    cm = r.costmap
    assert r.reachable
    path = r.waypoints[:, :2]
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
    pose = np.array([2.5, 1.1, 0.0])
    progress = int(np.argmin(np.hypot(*(path - pose[:2]).T)))
    mask, (x, y) = blocked_passage(path, s, progress, pose, cm)
    assert 3.0 <= x <= 3.1 and 1.0 <= y <= 1.25  # the narrow door (cols 60-61, rows 20-24)
    robot = cm.cell_of(pose[:2])
    assert not mask[robot[0], robot[1]]
    closed = cm.costs.copy()
    closed[mask] = 254
    open_cells = passable_cells(closed, NavParams().planner)
    _, lab = cv2.connectedComponents(open_cells.astype(np.uint8))
    a, b = cm.cell_of(np.array([2.0, 1.1])), cm.cell_of(np.array([4.0, 1.1]))
    assert lab[a[0], a[1]] == lab[b[0], b[1]]  # still connected: through the wide door
    assert not open_cells[20:25, 60:62].any()  # the narrow door is closed


def test_replan_keeps_out_of_blocked_cells_with_the_chosen_planner(monkeypatch):
    """After a recovery the simulation replans with the user's planner, round closed passages."""
    occ = two_door_map()
    used = []
    real = planners.get_planner("astar")
    spec = planners.PlannerSpec("astar", real.description,
                                lambda req: (used.append(req.start_rc), real.plan(req))[1])
    monkeypatch.setattr("mapcal.nav.route.get_planner", lambda name: spec)
    r = plan_route(occ, (2.0, 1.1), (4.0, 1.1), planner="astar")
    cm, p = r.costmap, NavParams()
    passable = passable_cells(cm.costs, p.planner)
    g = tuple(cm.cell_of(np.array([4.0, 1.1])))
    req = PlanRequest(costmap=cm, costs_padded=pad_costs(cm.costs), lut=traversal_lut(p.planner),
                      passable=passable, start_rc=tuple(cm.cell_of(np.array([2.0, 1.1]))), goal_rc=g,
                      start_pose=(2.0, 1.1, math.nan), goal_pose=(4.0, 1.1, math.nan), params=p)
    replan = _replanner(spec, req, (4.0, 1.1), p)
    n = len(used)
    pose = np.array([2.5, 1.1, 0.0])
    direct = replan(pose, None)
    path = r.waypoints[:, :2]
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
    mask, _ = blocked_passage(path, s, int(np.argmin(np.hypot(*(path - pose[:2]).T))), pose, cm)
    detour = replan(pose, mask)
    assert len(used) == n + 2  # both replans went through the chosen planner (A*)
    assert direct[:, 1].max() < 1.6 and detour[:, 1].max() > 2.7  # the detour takes the wide door
    cells = cm.cell_of(detour)
    assert not mask[cells[:, 0], cells[:, 1]].any()
    np.testing.assert_allclose(detour[0], pose[:2])
    np.testing.assert_allclose(detour[-1], [4.0, 1.1])


def test_nav2_progress_checker_is_the_oscillation_check():
    """Nav2's progress checker keys land on move_base's names; the defaults are Nav2's."""
    assert (RecoveryParams().oscillation_timeout, RecoveryParams().oscillation_distance) == (10.0, 0.5)
    doc = {"controller_server": {"ros__parameters": {
        "progress_checker_plugins": ["progress_checker"],
        "progress_checker": {"plugin": "nav2_controller::PoseProgressChecker",
                             "required_movement_radius": 0.4, "movement_time_allowance": 12.0}}}}
    p = nav_params_from_mapping(doc).recovery
    assert (p.oscillation_timeout, p.oscillation_distance, p.required_movement_angle) == (12.0, 0.4, 0.5)
    doc["controller_server"]["ros__parameters"]["progress_checker"]["movement_time_allowance"] = -1.0
    with pytest.raises(ParamsError, match="movement_time_allowance"):
        nav_params_from_mapping(doc)
