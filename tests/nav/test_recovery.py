"""Recovery behaviours: they fire when progress stops, replanning frees the robot, limits hold."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mapcal.errors import ParamsError
from mapcal.nav.costmap import build_costmap
from mapcal.nav.recovery import RecoveryParams, behavior_name, start_behavior
from mapcal.nav.ros_params import NavParams, nav_params_from_mapping
from mapcal.nav.route import plan_route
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
