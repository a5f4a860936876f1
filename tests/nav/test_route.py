"""plan_route: reachability, snapping, errors, cache reuse and invalidation, JSON."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mapcal.errors import GoalOutsideMap, PlanningError, PoseOccupied
from mapcal.gridmap import OccupancyMap
from mapcal.nav.costmap import build_costmap
from mapcal.nav.dijkstra import NavfnParams
from mapcal.nav.ros_params import NavParams
from mapcal.nav.route import plan_route

from .conftest import staircase_room

JSON_KEYS = {"start", "goal", "planner", "reachable", "length_m", "cost", "plan_ms", "waypoints"}


def test_route_through_the_door(office_map):
    r = plan_route(office_map, (0.0, -1.0), (3.5, -1.0, 1.5708))
    assert r.reachable and r.planner == "dijkstra" and not r.notes
    wp = r.waypoints
    assert wp.shape[1] == 3
    np.testing.assert_allclose(wp[0, :2], [0.0, -1.0])
    np.testing.assert_allclose(wp[-1], [3.5, -1.0, 1.5708])
    # the path crosses the wall at x = 2.025 only through the door (y in -0.5..0.25)
    cross = np.argmin(np.abs(wp[:, 0] - 2.025))
    assert -0.5 <= wp[cross, 1] <= 0.25
    assert r.length_m >= math.hypot(3.5, 0) and r.cost > 0
    cm = build_costmap(office_map.to_occupancy_grid(), 0.05, office_map.origin)
    rc = office_map.map_to_cell(wp[:, :2])
    assert (cm.costs[rc[:, 0], rc[:, 1]] < 253).all()


def test_astar_same_cost_as_dijkstra(office_map):
    a = plan_route(office_map, (0.0, -1.0), (3.5, 1.0), planner="astar")
    d = plan_route(office_map, (0.0, -1.0), (3.5, 1.0), planner="dijkstra")
    assert a.cost == pytest.approx(d.cost, rel=1e-9)


def test_enclosed_goal_is_unreachable_with_reason(office_map):
    r = plan_route(office_map, (0.0, -1.0), (-0.1, 1.1))
    assert not r.reachable and "enclosed" in r.notes[-1]
    assert r.to_json_dict()["cost"] is None and r.to_json_dict()["length_m"] is None
    assert math.isnan(r.length_m)  # no route, no length (not a route of 0 m)


def test_goal_behind_narrow_gap_is_blocked_by_inflation(office_map):
    r = plan_route(office_map, (0.0, -1.0), (4.3, 1.3))
    assert not r.reachable and "inflation" in r.notes[-1] and "robot_radius" in r.notes[-1]
    small = NavParams(costmap=NavParams().costmap.__class__(robot_radius=0.05, footprint_padding=0.0))
    assert plan_route(office_map, (0.0, -1.0), (4.3, 1.3), params=small).reachable


def test_goal_in_wall_is_snapped_and_reported(office_map):
    wall_x = -1.0 + 60.5 * 0.05  # the middle wall
    r = plan_route(office_map, (0.0, -1.0), (wall_x, 1.0))
    assert r.reachable and "goal snapped" in r.notes[0]


def test_goal_in_wall_without_tolerance_is_an_error(office_map):
    wall_x = -1.0 + 60.5 * 0.05
    p = NavParams(planner=NavfnParams(tolerance=0.0))
    with pytest.raises(PoseOccupied, match="tolerance"):
        plan_route(office_map, (0.0, -1.0), (wall_x, 1.0), params=p)


@pytest.mark.parametrize("goal", [(10.0, 0.0), (0.0, -2.5), (math.nan, 0.0)])
def test_goal_outside_map(office_map, goal):
    with pytest.raises(PlanningError):
        plan_route(office_map, (0.0, -1.0), goal)
    if math.isfinite(goal[0]):
        with pytest.raises(GoalOutsideMap, match="outside the map"):
            plan_route(office_map, (0.0, -1.0), goal)


def test_unknown_planner(office_map):
    with pytest.raises(PlanningError, match="unknown planner 'bogus'"):
        plan_route(office_map, (0.0, -1.0), (3.5, -1.0), planner="bogus")


def test_cache_reuses_field_and_invalidates_on_map_change(office_map, office_grid_array, tmp_path):
    cache = tmp_path / "cache"
    first = plan_route(office_map, (0.0, -1.0), (3.5, -1.0), cache_dir=cache)
    files = set(cache.iterdir())
    assert any(f.name.startswith("potential-") for f in files)
    again = plan_route(office_map, (0.5, 1.0), (3.5, -1.0), cache_dir=cache)
    assert set(cache.iterdir()) == files  # same goal, same map: nothing new
    fresh = plan_route(office_map, (0.5, 1.0), (3.5, -1.0))
    assert again.cost == pytest.approx(fresh.cost, rel=1e-12)
    np.testing.assert_allclose(again.waypoints, fresh.waypoints)
    grid = office_grid_array
    grid[10:20, 80] = 100  # the map changes
    changed = OccupancyMap.from_occupancy_grid(grid, 0.05, office_map.origin)
    plan_route(changed, (0.0, -1.0), (3.5, -1.0), cache_dir=cache)
    assert len(set(cache.iterdir())) > len(files)
    assert first.cost > 0


def test_json_dict_keys(office_map):
    r = plan_route(office_map, (0.0, -1.0), (3.5, -1.0, 0.5), goal_id="D49", simulate=True)
    d = r.to_json_dict({"id": "B01"})
    assert set(d) == JSON_KEYS | {"simulation"}
    assert d["goal"] == {"id": "D49", "x": 3.5, "y": -1.0, "yaw": 0.5}
    assert d["start"]["id"] == "B01" and d["start"]["yaw"] is None
    assert set(d["simulation"]) == {"arrived", "final_error_m", "final_yaw_error", "time_s",
                                    "min_clearance_m", "collisions", "reason", "recoveries",
                                    "replans", "blocked_passages"}
    assert d["simulation"]["recoveries"] == [] and d["simulation"]["replans"] == 0
    assert d["simulation"]["reason"] == "arrived"
    assert d["simulation"]["arrived"] and d["simulation"]["collisions"] == 0


def test_inflation_layer_disabled_in_params_changes_the_route(office_map, tmp_path):
    """ROS: `inflation_layer.enabled: false` leaves no inscribed zone - the 0.2 m gap opens."""
    from mapcal.nav.ros_params import load_nav_params

    f = tmp_path / "p.yaml"
    f.write_text("global_costmap:\n  inflation_layer:\n    enabled: false\n")
    off = load_nav_params(f)
    pocket = (4.3, 1.3)  # reachable only through a 0.2 m gap, narrower than the robot
    assert not plan_route(office_map, (0.0, -1.0), pocket).reachable
    r = plan_route(office_map, (0.0, -1.0), pocket, params=off)
    assert r.reachable and r.costmap is not None and not (r.costmap.costs == 253).any()


def test_planner_errors_are_one_family_and_still_importable_from_route():
    import mapcal.errors as errors
    import mapcal.nav.route as route

    for name in ("StartOutsideMap", "GoalOutsideMap", "PoseOccupied"):
        cls = getattr(errors, name)
        assert getattr(route, name) is cls and issubclass(cls, errors.PlanningError)


def test_enclosed_start_is_named_not_the_goal(office_map):
    """A start inside the closed box (as a start outside the building): the message blames the start."""
    r = plan_route(office_map, (-0.1, 1.1), (0.0, -1.0))
    assert not r.reachable and "enclosed" in r.notes[-1]
    assert "the start (-0.1" in r.notes[-1] and "outside the building" in r.notes[-1]
    goal_side = plan_route(office_map, (0.0, -1.0), (-0.1, 1.1))
    assert "the start (" not in goal_side.notes[-1] and "the goal's region" in goal_side.notes[-1]


# ------------------------------------------------------------- why unreachable (fresh-eyes review)

@pytest.mark.parametrize("unknown_inside", [False, True])
def test_start_walled_in_by_a_staircase_wall_is_enclosed_not_inflation(unknown_inside, point_robot):
    occ = staircase_room(unknown_inside)
    inside, outside = (2.025, 2.025), (0.5, 0.5)
    # the truth: a robot of zero radius cannot leave either, so no radius would help
    assert not plan_route(occ, inside, outside, params=point_robot).reachable
    for params in (None, point_robot):
        r = plan_route(occ, inside, outside, params=params)
        assert not r.reachable and "inflation" not in r.notes[-1]
        assert "the start (2.02" in r.notes[-1] and "enclosed" in r.notes[-1]
        assert "for any robot radius" in r.notes[-1]
    back = plan_route(occ, outside, inside)
    assert "inflation" not in back.notes[-1] and "the goal's region" in back.notes[-1]


def test_blocked_by_inflation_only_when_a_point_robot_passes(office_map, point_robot):
    """The pocket behind the 0.2 m gap: blocked by inflation, and a zero-radius robot gets in."""
    r = plan_route(office_map, (4.3, 1.3), (0.0, -1.0))
    assert not r.reachable and "blocked by inflation" in r.notes[-1]
    assert plan_route(office_map, (4.3, 1.3), (0.0, -1.0), params=point_robot).reachable


def test_warehouse_shelf_start_is_enclosed(shared_dir, point_robot):
    """Nav2's warehouse map: a start in the unmapped inside of a shelf row (the review's case)."""
    from mapcal.gridmap import load_map

    occ = load_map(shared_dir / "data" / "ros_maps" / "nav2_bringup_warehouse" / "warehouse.yaml")
    shelf, aisle = (9.87, 9.06), (0.0, 0.0)
    assert not plan_route(occ, shelf, aisle, params=point_robot).reachable
    r = plan_route(occ, shelf, aisle)
    assert not r.reachable and "inflation" not in r.notes[-1]
    assert "the start (9.87, 9.06) is enclosed" in r.notes[-1]


def walled_room_in_unknown() -> OccupancyMap:
    """6 m x 6 m at 0.05 m, all unknown but a mapped 2 m room (walls closed) in the middle.

    As the Nav2 tb3_sandbox map: the arena is known, everything around it unmapped.
    """
    g = np.full((120, 120), -1, np.int8)
    g[40:81, 40:81] = 100
    g[41:80, 41:80] = 0
    return OccupancyMap.from_occupancy_grid(g, 0.05, (0.0, 0.0, 0.0))


def test_end_in_unknown_space_outside_the_mapped_area_is_named():
    """Goal out in the unmapped surroundings of a closed room: the goal is outside, not the start enclosed.

    The truth: the room (4 m^2, known) is the smaller region, but the goal's region is
    unknown space reaching the map border; the message must name the goal (and vice versa).
    """
    occ = walled_room_in_unknown()
    room, out = (3.0, 3.0), (0.5, 5.5)
    r = plan_route(occ, room, out)
    assert not r.reachable
    assert "the goal (0.50, 5.50) lies in unknown space outside the mapped area" in r.notes[-1]
    assert "enclosed" not in r.notes[-1] and "the start's region: 3.80 m^2, 0 % unknown" in r.notes[-1]
    back = plan_route(occ, out, room)
    assert "the start (0.50, 5.50) lies in unknown space outside the mapped area" in back.notes[-1]
    assert "give a start inside the mapped area" in back.notes[-1]


@pytest.mark.parametrize("forward", [True, False])
def test_tb3_sandbox_goal_out_in_unknown_space(shared_dir, forward):
    """Nav2's tb3_sandbox (94 % unknown): robot inside the arena, the other end out in unknown space."""
    from mapcal.gridmap import load_map

    occ = load_map(shared_dir / "data" / "ros_maps" / "nav2_bringup_tb3_sandbox" / "tb3_sandbox.yaml")
    arena, out = (-2.0, -0.5), (8.0, 8.0)
    r = plan_route(occ, arena, out) if forward else plan_route(occ, out, arena)
    end = "goal" if forward else "start"
    assert not r.reachable
    assert f"the {end} (8.00, 8.00) lies in unknown space outside the mapped area" in r.notes[-1]
    assert "enclosed" not in r.notes[-1] and "inflation" not in r.notes[-1]


def test_warehouse_start_outside_the_walls_is_named(shared_dir, point_robot):
    """Nav2's warehouse: a start in the unknown corner outside the walls (the review's case).

    A zero-radius robot gets in (so only the inflation blocks), but the message must say the
    start lies outside the mapped area, not only "blocked by inflation".
    """
    from mapcal.gridmap import load_map

    occ = load_map(shared_dir / "data" / "ros_maps" / "nav2_bringup_warehouse" / "warehouse.yaml")
    corner, aisle = (-15.1, -25.0), (0.0, 0.0)
    assert plan_route(occ, corner, aisle, params=point_robot).reachable
    r = plan_route(occ, corner, aisle)
    assert not r.reachable
    assert "the start (-15.10, -25.00) lies in unknown space outside the mapped area" in r.notes[-1]
    assert "narrower than the robot" in r.notes[-1] and "blocked by inflation" not in r.notes[-1]


def test_the_closed_upper_map_edge_is_on_the_map():
    """The warehouse's x geometry (x0 -15.1, 0.03 m, 1006 columns: upper edge 15.08 m, which
    float rounding puts just past the last column): the printed edge is a goal in the last
    cell, reached exactly; a value past it is refused and printed visibly outside the range."""
    occ = OccupancyMap.from_occupancy_grid(np.zeros((10, 1006), np.int8), 0.03, (-15.1, -0.15, 0.0))
    r = plan_route(occ, (14.5, 0.0), (15.08, 0.0))
    assert r.reachable and "goal" not in r.snapped
    np.testing.assert_allclose(r.waypoints[-1, :2], [15.08, 0.0])
    back = plan_route(occ, (15.08, 0.15), (14.5, 0.0))  # the top-right corner as a start
    assert back.reachable and "start" not in back.snapped
    with pytest.raises(GoalOutsideMap, match=r"goal \(15\.0801, 0\.0000\) is outside the map "
                                             r"\(x -15\.1000\.\.15\.0800, y -0\.1500\.\.0\.1500 m, "
                                             r"edges included\)"):
        plan_route(occ, (14.5, 0.0), (15.0801, 0.0))


def test_start_equal_to_goal_keeps_the_start_heading_and_reports_the_start_clearance(office_map):
    """Start = goal, no goal yaw: the waypoints keep the start's heading (nothing to travel, no
    heading to make up), and the simulation (time 0) reports the clearance at the start pose,
    computed here by brute force over every lethal cell centre."""
    from mapcal.nav.costmap import LETHAL_OBSTACLE

    start = (0.3, -1.6, 2.0)
    r = plan_route(office_map, start, start[:2], simulate=True)
    assert r.reachable and r.length_m == 0.0
    np.testing.assert_allclose(r.waypoints[:, 2], 2.0)
    sim = r.simulation
    assert sim is not None and sim.arrived and sim.time_s == 0.0
    cm = r.costmap
    assert cm is not None
    rows, cols = np.nonzero(cm.costs == LETHAL_OBSTACLE)
    centres = np.column_stack([cm.origin[0] + (cols + 0.5) * cm.resolution,
                               cm.origin[1] + (rows + 0.5) * cm.resolution])
    truth = np.hypot(*(centres - np.array(start[:2])).T).min() - cm.params.collision_radius
    assert truth < 0.5  # inside the reported window, so no cap applies
    assert sim.min_clearance_m == pytest.approx(truth)
    # without any heading there is none to keep: the map's +x axis, as documented
    np.testing.assert_allclose(plan_route(office_map, start[:2], start[:2]).waypoints[:, 2], 0.0)


def test_headings_of_repeated_points_follow_the_travel():
    from mapcal.nav.path import with_headings

    xy = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [1.0, 1.0], [1.0, 1.0]])
    yaw = with_headings(xy)[:, 2]
    np.testing.assert_allclose(yaw, [0.0, 0.0, 0.0, math.pi / 2, math.pi / 2, math.pi / 2])
    down = with_headings(xy[::-1], start_yaw=1.0)[:, 2]  # travel exists: start_yaw unused
    np.testing.assert_allclose(down, [-math.pi / 2] * 3 + [math.pi] * 3)
    np.testing.assert_allclose(with_headings(xy[:2], None, -2.5)[:, 2], -2.5)
    assert with_headings(xy[:2], 0.7, -2.5)[-1, 2] == pytest.approx(0.7)
    assert with_headings(np.zeros((0, 2)), 0.7).shape == (0, 3)   # no point to give it to


def test_plan_route_wraps_the_headings(office_map):
    """Library level: any finite yaw is wrapped to (-pi, pi] (the same heading), None stays no heading."""
    r = plan_route(office_map, (0.0, -1.0, -7.0), (3.5, -1.0, 9.0), simulate=True)
    assert r.start[2] == pytest.approx(-7.0 + 2 * math.pi) and r.goal[2] == pytest.approx(9.0 - 2 * math.pi)
    assert r.waypoints[-1, 2] == pytest.approx(9.0 - 2 * math.pi)
    assert r.simulation is not None and r.simulation.arrived
    assert math.isnan(plan_route(office_map, (0.0, -1.0), (3.5, -1.0, None)).goal[2])
