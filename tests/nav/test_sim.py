"""Simulated DWA runs: arrive within tolerance without collision (synthetic and real ROS maps)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mapcal.gridmap import load_map
from mapcal.nav.costmap import build_costmap
from mapcal.nav.route import plan_route
from mapcal.nav.sim import clearance


def check_run(r, dwa):
    s = r.simulation
    assert s.arrived, s.reason
    assert s.collisions == 0 and s.min_clearance_m > 0
    assert s.final_error_m <= dwa.xy_goal_tolerance + 0.02
    if not math.isnan(r.goal[2]):
        assert s.final_yaw_error <= dwa.yaw_goal_tolerance + 1e-9
    assert np.hypot(*(s.trajectory[0, :2] - r.waypoints[0, :2])) < 1e-9


def test_synthetic_office_run(office_map):
    from mapcal.nav.ros_params import NavParams

    r = plan_route(office_map, (0.0, -1.0, math.pi), (3.5, 1.0, -1.0), simulate=True)
    check_run(r, NavParams().dwa)


REAL = [
    ("turtlebot3_navigation2_map/map.yaml", (-2.0, -0.5, 0.0), (2.0, 0.5, 1.57)),
    ("turtlebot3_navigation2_map/map.yaml", (0.5, 1.8, -1.6), (-0.6, -1.8, 3.0)),
    ("nav2_bringup_tb3_sandbox/tb3_sandbox.yaml", (-2.0, -0.5, 1.0), (1.9, 0.3, None)),
]


@pytest.mark.parametrize("rel,start,goal", REAL)
def test_real_map_runs_arrive(shared_dir, rel, start, goal):
    from mapcal.nav.ros_params import NavParams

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


def _thin_wall_map(wall_rows: int = 30):
    """3 m x 3 m room at 0.05 m with a one-cell wall up its middle (col 30) from the floor."""
    from mapcal.gridmap import OccupancyMap

    g = np.zeros((60, 60), np.int8)
    g[[0, -1], :] = 100
    g[:, [0, -1]] = 100
    g[:wall_rows, 30] = 100
    return OccupancyMap.from_occupancy_grid(g, 0.05, (0.0, 0.0, 0.0))


def test_shim_faces_reachable_plan_point_not_one_behind_a_wall():
    """Where the plan bends round a wall tip, the shim / rotate recovery target is on the robot's side.

    The plan point ``forward_sampling_distance`` ahead lies behind the wall;
    turning to it faced the robot into the wall, where the DWA's forward-point
    critics also pull it, so the rotate recovery could never free a stalled robot.
    """
    from mapcal.nav.dwa import DWAParams, LocalGrid, path_fields
    from mapcal.nav.path import densify
    from mapcal.nav.sim import _shim_heading

    occ = _thin_wall_map()
    r = plan_route(occ, (1.2, 1.0, math.pi / 2), (1.8, 1.0), simulate=False)
    cm = r.costmap
    path = densify(r.waypoints[:, :2], cm.resolution / 4.0)
    index, s = path_fields(cm.shape, path, cm.resolution, cm.origin)
    grid = LocalGrid(cm.costs, cm.resolution, cm.origin, True, path_xy=path, path_index=index, path_s=s)
    p = DWAParams()
    # the robot has cut the corner: left of the wall just below its tip (top at y = 1.5), its
    # progress point at the top of the U, the plan point 0.5 m further on down the far side
    progress = int(np.argmax(path[:, 0] > 1.45))
    pose = np.array([1.37, 1.46, 0.0])
    far = path[int(np.searchsorted(s, s[progress] + p.forward_sampling_distance))]
    assert far[0] > 1.55 and far[1] < 1.6 and np.hypot(*(path[progress] - pose[:2])) < 0.45
    yaw = pose[2] + _shim_heading(path, grid, progress, pose, p)
    plain = math.atan2(far[1] - pose[1], far[0] - pose[0])
    assert plain < 0.4  # facing the plain look-ahead point faces the wall tip
    assert yaw > 0.8  # the target is over the tip, reachable in a straight line


@pytest.mark.parametrize("start_y", [0.5, 1.0])
def test_u_turn_round_a_wall_tip_arrives(start_y):
    r = plan_route(_thin_wall_map(), (1.2, start_y, math.pi / 2), (1.8, start_y), simulate=True)
    from mapcal.nav.ros_params import NavParams

    check_run(r, NavParams().dwa)


def _tight_tip_map(corridor: int = 8, wall: int = 2, gap: int = 8, length: int = 30):
    """Two 0.4 m corridors up a 0.1 m wall, joined over its tip by a 0.4 m gap (0.05 m cells).

    The U-turn round the tip has a radius (~0.25 m) below the DWA's
    ``forward_point_distance`` (0.325 m), as the intel_lab turn at (16.2, 18.7).
    """
    from mapcal.gridmap import OccupancyMap

    g = np.zeros((3 + length + gap + 3, 3 + corridor + wall + corridor + 3), np.int8)
    g[:3], g[-3:], g[:, :3], g[:, -3:] = 100, 100, 100, 100
    g[:3 + length, 3 + corridor:3 + corridor + wall] = 100
    occ = OccupancyMap.from_occupancy_grid(g, 0.05, (0.0, 0.0, 0.0))
    start = ((3 + corridor / 2) * 0.05, 0.5, math.pi / 2)
    goal = ((3 + corridor + wall + corridor / 2) * 0.05, 0.5, -math.pi / 2)
    return occ, start, goal


@pytest.mark.parametrize("corridor,wall,gap", [(8, 2, 8), (10, 4, 9)])
def test_tight_u_turn_round_a_wall_tip_arrives_without_recovery(corridor, wall, gap):
    """A U-turn tighter than the forward point: the nose critics are dropped and the robot goes round.

    With alignment and goal front scored through the turn, the best heading
    for the nose faces across the inside of the turn, at the tip: the robot
    stood turning there and no recovery freed it (the intel_lab failure).
    """
    from mapcal.nav.ros_params import NavParams

    occ, start, goal = _tight_tip_map(corridor, wall, gap)
    r = plan_route(occ, start, goal, simulate=True)
    check_run(r, NavParams().dwa)
    assert r.simulation.recoveries == ()


def test_tight_u_turn_stalls_when_the_nose_critics_stay_on(monkeypatch):
    """The cause, shown: scoring the forward point through the tight turn stalls the robot at the tip."""
    import mapcal.nav.sim as sim_module

    monkeypatch.setattr(sim_module, "plan_turns_back", lambda *args: False)
    occ, start, goal = _tight_tip_map()
    s = plan_route(occ, start, goal, simulate=True).simulation
    assert not s.arrived and s.recoveries
    tip_y = (3 + 30) * 0.05
    assert all(abs(e.y - tip_y) < 0.4 for e in s.recoveries)  # stuck at the tip, not elsewhere
