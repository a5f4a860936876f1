"""Simulated DWA runs: arrive within tolerance without collision (synthetic and real ROS maps)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mapcal.gridmap import load_map
from nav.route import plan_route
from nav.sim import clearance
from nav.costmap import build_costmap


def check_run(r, dwa):
    s = r.simulation
    assert s.arrived, s.reason
    assert s.collisions == 0 and s.min_clearance_m > 0
    assert s.final_error_m <= dwa.xy_goal_tolerance + 0.02
    if not math.isnan(r.goal[2]):
        assert s.final_yaw_error <= dwa.yaw_goal_tolerance + 1e-9
    assert np.hypot(*(s.trajectory[0, :2] - r.waypoints[0, :2])) < 1e-9


def test_synthetic_office_run(office_map):
    from nav.ros_params import NavParams

    r = plan_route(office_map, (0.0, -1.0, math.pi), (3.5, 1.0, -1.0), simulate=True)
    check_run(r, NavParams().dwa)


REAL = [
    ("turtlebot3_navigation2_map/map.yaml", (-2.0, -0.5, 0.0), (2.0, 0.5, 1.57)),
    ("turtlebot3_navigation2_map/map.yaml", (0.5, 1.8, -1.6), (-0.6, -1.8, 3.0)),
    ("nav2_bringup_tb3_sandbox/tb3_sandbox.yaml", (-2.0, -0.5, 1.0), (1.9, 0.3, None)),
]


@pytest.mark.parametrize("rel,start,goal", REAL)
def test_real_map_runs_arrive(shared_dir, rel, start, goal):
    from nav.ros_params import NavParams

    occ = load_map(shared_dir / "data" / "ros_maps" / rel)
    r = plan_route(occ, start, goal, simulate=True)
    assert r.reachable, r.notes
    check_run(r, NavParams().dwa)


def test_clearance_is_distance_to_nearest_occupied_cell_centre():
    grid = np.zeros((20, 20), np.int8)
    grid[10, 15] = 100
    cm = build_costmap(grid, 0.1, (0.0, 0.0, 0.0))
    # cell (10, 15) centre is (1.55, 1.05)
    assert clearance(np.array([1.05, 1.05]), cm, 2.0) == pytest.approx(0.5)
    assert clearance(np.array([0.2, 0.2]), cm, 0.5) == pytest.approx(0.5)
