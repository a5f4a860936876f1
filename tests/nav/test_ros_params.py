"""ROS parameter files: ROS 1 move_base layouts, Nav2 ros__parameters, bad keys and values."""

from __future__ import annotations

import contextlib
import math
import re
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mapcal.errors import ParamsError
from mapcal.nav.costmap import InflationParams, footprint_radii
from mapcal.nav.dijkstra import NavfnParams
from mapcal.nav.dwa import DWAParams
from mapcal.nav.ros_params import (
    NavParams,
    load_nav_params,
    nav_params_from_mapping,
    read_nav_params,
)

ROS1 = """
move_base:
  global_costmap:
    robot_radius: 0.2
    footprint_padding: 0.0
    global_frame: map
    update_frequency: 1.0
    inflation_layer:
      inflation_radius: 1.0
      cost_scaling_factor: 3.0
  local_costmap:
    width: 4.0
    inflation_radius: 0.3
  NavfnROS:
    allow_unknown: false
    default_tolerance: 0.2
  DWAPlannerROS:
    max_vel_x: 0.26
    max_vel_theta: 1.82
    vx_samples: 10
    vtheta_samples: 30
    path_distance_bias: 32.0
    xy_goal_tolerance: 0.05
"""

NAV2 = """
global_costmap:
  global_costmap:
    ros__parameters:
      robot_radius: 0.22
      plugins: ["static_layer", "inflation_layer"]
      inflation_layer:
        plugin: "nav2_costmap_2d::InflationLayer"
        cost_scaling_factor: 3.0
        inflation_radius: 0.55
      track_unknown_space: true
planner_server:
  ros__parameters:
    GridBased:
      plugin: "nav2_navfn_planner/NavfnPlanner"
      tolerance: 0.5
      use_astar: false
      allow_unknown: true
amcl:
  ros__parameters:
    alpha1: 0.2
"""


def test_ros1_move_base_file(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text(ROS1)
    p = load_nav_params(f)
    assert p.costmap.robot_radius == 0.2 and p.costmap.inflation_radius == 1.0
    assert p.costmap.cost_scaling_factor == 3.0 and p.costmap.footprint_padding == 0.0
    assert p.planner.allow_unknown is False and p.planner.tolerance == 0.2
    assert p.dwa.max_vel_x == 0.26 and p.dwa.vth_samples == 30 and p.dwa.vx_samples == 10
    assert p.dwa.path_distance_bias == 32.0 and p.dwa.local_costmap_width == 4.0
    assert p.dwa.goal_distance_bias == NavParams().dwa.goal_distance_bias  # default kept


def test_nav2_file(tmp_path):
    f = tmp_path / "nav2.yaml"
    f.write_text(NAV2)
    p = load_nav_params(f)
    assert p.costmap.robot_radius == 0.22 and p.costmap.cost_scaling_factor == 3.0
    assert p.planner.tolerance == 0.5


def test_defaults_are_turtlebot3_burger():
    p = NavParams()
    assert p.costmap.robot_radius == 0.105 and p.dwa.max_vel_x == 0.22 and p.dwa.max_vel_theta == 2.84
    assert p.costmap.inflation_radius == 0.55 and p.costmap.cost_scaling_factor == 10.0
    assert (p.dwa.path_distance_bias, p.dwa.goal_distance_bias, p.dwa.occdist_scale) == (32.0, 20.0, 0.02)
    ros = DWAParams()  # the bare dataclass keeps dwa_local_planner's noetic defaults
    assert (ros.path_distance_bias, ros.goal_distance_bias, ros.occdist_scale) == (0.6, 0.8, 0.01)
    assert ros.sim_time == 1.7 and ros.forward_point_distance == 0.325


@pytest.mark.parametrize("text,match", [
    ("DWAPlannerROS:\n  sim_time: fast\n", "sim_time"),
    ("DWAPlannerROS:\n  vx_samples: 2.5\n", "vx_samples"),
    ("inflation_radius: -1\n", "inflation_radius"),
    ("NavfnROS:\n  allow_unknown: maybe\n", "allow_unknown"),
    ("- 1\n- 2\n", "mapping"),
    ("a: [1, \n", "bad.yaml"),
])
def test_bad_files_raise_params_error(tmp_path, text, match):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(ParamsError, match=match):
        load_nav_params(f)


def test_missing_file(tmp_path):
    with pytest.raises(ParamsError, match="not found"):
        load_nav_params(tmp_path / "nope.yaml")


@settings(max_examples=60, deadline=None)
@given(st.dictionaries(st.text(min_size=1, max_size=12),
                       st.one_of(st.integers(), st.floats(), st.text(max_size=5), st.booleans(),
                                 st.none()), max_size=4))
def test_arbitrary_mappings_never_crash(doc):
    with contextlib.suppress(ParamsError):
        nav_params_from_mapping(doc)


# ------------------------------------------------------------ unknown keys, strict mode, ranges

def test_local_costmap_values_are_named_as_not_used(tmp_path):
    """Only the global costmap is planned with; a robot_radius set only in local_costmap is named in
    the warning rather than lost silently (a fresh-eyes review)."""
    f = tmp_path / "p.yaml"
    f.write_text("local_costmap:\n  local_costmap:\n    ros__parameters:\n"
                 "      robot_radius: -1\n      width: 3\n")
    r = read_nav_params(f)
    assert r.params.costmap.robot_radius == NavParams().costmap.robot_radius
    (w,) = r.warnings
    assert "local_costmap" in w and "robot_radius" in w and "width" not in w



def test_unknown_keys_are_one_warning_and_strict_makes_them_errors(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("robot_radiuss: 0.2\nweird_section:\n  a: 1\ninflation_layer:\n  inflation_radus: 1.0\n")
    r = read_nav_params(f)
    assert len(r.warnings) == 1
    (w,) = r.warnings
    assert "robot_radiuss (did you mean 'robot_radius'?)" in w
    assert "inflation_layer.inflation_radus (did you mean 'inflation_radius'?)" in w
    assert "weird_section (section)" in w
    assert r.params == NavParams()  # nothing was mapped from misspelt keys
    with pytest.raises(ParamsError, match=r"robot_radiuss \(did you mean 'robot_radius'\?\).*strict"):
        read_nav_params(f, strict=True)


@pytest.mark.parametrize("text,key,rule", [
    ("DWAPlannerROS:\n  vx_samples: 100000\n", "vx_samples", "1..500"),
    ("DWAPlannerROS:\n  vtheta_samples: 501\n", "vtheta_samples", "1..500"),
    ("DWAPlannerROS:\n  sim_time: 1000\n", "sim_time", "0.05..10"),
    ("DWAPlannerROS:\n  sim_granularity: 0.00001\n", "sim_granularity", "0.001..1"),
    ("controller_frequency: 1e6\n", "controller_frequency", "0.5..100"),
    ("DWAPlannerROS:\n  max_vel_x: 0.0\n", "max_vel_x", "0.01..10"),
    ("inflation_layer:\n  inflation_radius: 1000\n", "inflation_radius", "0..10"),
])
def test_out_of_range_values_name_key_and_range(tmp_path, text, key, rule):
    f = tmp_path / "p.yaml"
    f.write_text(text)
    with pytest.raises(ParamsError, match=rf"{key}.*out of range: allowed {re.escape(rule)}"):
        load_nav_params(f)


def test_rollout_size_is_bounded(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("DWAPlannerROS:\n  vx_samples: 500\n  vth_samples: 500\n  sim_time: 10\n")
    with pytest.raises(ParamsError, match="vx_samples x vth_samples"):
        load_nav_params(f)


def test_yaml12_floats_are_numbers(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("inflation_layer:\n  inflation_radius: 5e-1\n  cost_scaling_factor: +1.0e+1\n"
                 "footprint_padding: 1e-05\n")
    p = load_nav_params(f)
    assert p.costmap.inflation_radius == 0.5 and p.costmap.cost_scaling_factor == 10.0
    assert p.costmap.footprint_padding == 1e-05


# ------------------------------------------------------------------ footprints

@pytest.mark.parametrize("footprint,padding,inscribed,circumscribed", [
    # TurtleBot3 burger (ROS 1 costmap_common_params_burger.yaml; ros_params SOURCE.md facts)
    ([[-0.105, -0.105], [-0.105, 0.105], [0.041, 0.105], [0.041, -0.105]], 0.01, 0.051,
     math.hypot(0.115, 0.115)),
    # Jackal: 0.42 x 0.33 m, padding 0.1
    ([[-0.21, -0.165], [-0.21, 0.165], [0.21, 0.165], [0.21, -0.165]], 0.1, 0.265,
     math.hypot(0.31, 0.265)),
    # Husky: 1.0 x 0.66 m, padding 0.01
    ([[-0.5, -0.33], [-0.5, 0.33], [0.5, 0.33], [0.5, -0.33]], 0.01, 0.34, math.hypot(0.51, 0.34)),
    # a triangle whose nearest edge point is a vertex-free foot: distance to the line x = 0.1
    ([[0.1, -1.0], [0.1, 1.0], [-1.0, 0.0]], 0.0, 0.1, math.hypot(0.1, 1.0)),
])
def test_footprint_radii_as_costmap_2d(tmp_path, footprint, padding, inscribed, circumscribed):
    assert footprint_radii(footprint, padding) == pytest.approx((inscribed, circumscribed), abs=1e-12)
    as_string = "[" + ", ".join(f"[{x}, {y}]" for x, y in footprint) + "]"
    for value in (footprint, as_string):  # a YAML list or ROS's string form
        f = tmp_path / "p.yaml"
        f.write_text(f"footprint: {value if isinstance(value, list) else repr(value)}\n"
                     f"footprint_padding: {padding}\nrobot_radius: 0.5\n")
        c = load_nav_params(f).costmap
        assert c.inscribed_radius == pytest.approx(inscribed, abs=1e-12)
        assert c.circumscribed_radius == pytest.approx(circumscribed, abs=1e-12)


@pytest.mark.parametrize("value", ["[[0, 0], [1, 1]]", "[[0, 0], [1], [1, 1]]", "'[[a, b]]'", "3",
                                   "'[[0, 0], [1e6, 0], [0, 1]]'"])
def test_bad_footprint_is_an_error_naming_the_key(tmp_path, value):
    f = tmp_path / "p.yaml"
    f.write_text(f"global_costmap:\n  footprint: {value}\n")
    with pytest.raises(ParamsError, match="global_costmap.footprint"):
        load_nav_params(f)


def test_empty_footprint_string_keeps_the_radius(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("global_costmap:\n  footprint: '[]'\n  robot_radius: 0.3\n  footprint_padding: 0.0\n")
    assert load_nav_params(f).costmap.inscribed_radius == 0.3


# ------------------------------------------------------------------ the real files

REAL = "ros_params"


def _real(shared_dir, name):
    path = shared_dir / "data" / REAL / name
    if not path.is_file():
        pytest.skip(f"{path} not present")
    return path


def test_every_real_file_loads(shared_dir):
    folder = shared_dir / "data" / REAL
    files = sorted(folder.glob("*.yaml"))
    assert len(files) >= 15
    for f in files:
        r = read_nav_params(f)
        assert len(r.warnings) <= 1, f.name
        assert r.unknown == (), (f.name, r.unknown)   # every key of the stock files is a ROS name
        assert read_nav_params(f, strict=True).params == r.params  # so --strict-params loads them


def test_nav2_humble_dwb(shared_dir):
    r = read_nav_params(_real(shared_dir, "nav2_params.humble.yaml"))
    p = r.params
    assert p.costmap.robot_radius == 0.22 and p.costmap.inscribed_radius == pytest.approx(0.23)
    assert p.costmap.cost_scaling_factor == 3.0 and p.costmap.inflation_radius == 0.55
    assert p.dwa.max_vel_x == 0.26 and p.dwa.max_vel_theta == 1.0 and p.dwa.sim_time == 1.7
    assert p.dwa.sim_granularity == 0.05 and p.dwa.angular_sim_granularity == 0.025
    assert p.dwa.min_vel_trans == 0.0 and p.dwa.min_vel_theta == 0.0  # min_speed_xy / _theta
    assert p.dwa.xy_goal_tolerance == 0.25  # the goal checker's, not DWB's own
    assert p.planner.tolerance == 0.5 and p.global_planner == "dijkstra"
    # the local costmap's own inflation (0.55, scaling 3.0) and radius never leak in
    (w,) = r.warnings
    assert "PathDist.scale" in w and "decel_lim_x" in w and "unknown" not in w
    assert any("FollowPath (dwb_core::DWBLocalPlanner)" in n for n in r.notes)


@pytest.mark.parametrize("name", ["nav2_params.jazzy.yaml", "nav2_params.main.yaml"])
def test_nav2_jazzy_main_mppi(shared_dir, name):
    r = read_nav_params(_real(shared_dir, name))
    p = r.params
    assert p.costmap.inflation_radius == 0.7 and p.costmap.inscribed_radius == pytest.approx(0.23)
    assert (p.dwa.max_vel_x, p.dwa.min_vel_x, p.dwa.max_vel_theta) == (0.5, -0.35, 1.9)
    assert p.dwa.xy_goal_tolerance == 0.25
    (w,) = r.warnings
    assert "MPPIController" in w


def test_tb3_nav2_burger_uses_the_goal_checker_tolerance(shared_dir):
    r = read_nav_params(_real(shared_dir, "tb3_nav2_burger.main.yaml"))
    p = r.params
    assert p.dwa.xy_goal_tolerance == 0.25 and p.dwa.yaw_goal_tolerance == 0.25
    assert p.costmap.robot_radius == 0.1 and p.costmap.inscribed_radius == pytest.approx(0.11)
    assert p.costmap.inflation_radius == 0.5 and p.costmap.cost_scaling_factor == 5.0
    assert p.dwa.max_vel_x == 0.3 and p.dwa.vth_samples == 40 and p.dwa.sim_time == 1.5
    assert "FollowPath.xy_goal_tolerance (the goal checker's tolerance applies)" in r.warnings[0]


def test_tb3_ros1_combined(shared_dir):
    r = read_nav_params(_real(shared_dir, "tb3_ros1_move_base_combined.yaml"))
    c = r.params.costmap
    assert c.inscribed_radius == pytest.approx(0.051) and c.circumscribed_radius == pytest.approx(
        math.hypot(0.115, 0.115))
    assert c.inflation_radius == 1.0 and c.cost_scaling_factor == 3.0
    d = r.params.dwa
    assert (d.max_vel_x, d.min_vel_x, d.max_vel_theta, d.min_vel_theta) == (0.22, -0.22, 2.75, 1.37)
    assert d.min_vel_trans == 0.11 and d.controller_frequency == 10.0 and d.local_costmap_width == 3
    (w,) = r.warnings
    assert "stop_time_buffer" in w and "max_vel_y" not in w.split("model:")[0]


@pytest.mark.parametrize("variant,inscribed", [("burger", 0.051), ("waffle", 0.087),
                                               ("waffle_pi", 0.087)])
def test_tb3_ros1_costmap_common(shared_dir, variant, inscribed):
    r = read_nav_params(_real(shared_dir, f"tb3_ros1_costmap_common_params_{variant}.yaml"))
    assert r.warnings == ()
    assert r.params.costmap.inscribed_radius == pytest.approx(inscribed)


def test_tb3_ros1_base_local_planner_keeps_dwa_min_vel_theta(shared_dir):
    r = read_nav_params(_real(shared_dir, "tb3_ros1_base_local_planner_params.yaml"))
    d = r.params.dwa
    assert d.min_vel_theta == 1.0  # min_in_place_vel_theta; the signed -1.0 is not merged
    assert (d.max_vel_x, d.min_vel_x, d.vth_samples, d.sim_time) == (0.18, 0.08, 20, 0.8)
    assert "TrajectoryPlannerROS.min_vel_theta (TrajectoryPlannerROS's signed" in r.warnings[0]


# ------------------------------------------------------------------ Jackal- and Husky-style files

DATA = Path(__file__).parent / "data"


def test_jackal_style_ros1():
    r = read_nav_params(DATA / "jackal_style_ros1.yaml")
    c = r.params.costmap
    assert c.inscribed_radius == pytest.approx(0.265) and c.inflation_radius == 0.3
    assert c.circumscribed_radius == pytest.approx(math.hypot(0.31, 0.265))
    d = r.params.dwa
    assert (d.max_vel_x, d.min_vel_x, d.max_vel_theta, d.min_vel_theta) == (0.5, 0.1, 1.57, 0.314)
    assert d.local_costmap_width == 10.0 and d.controller_frequency == 20.0
    assert r.params.planner.tolerance == 0.1
    (w,) = r.warnings
    assert "min_vel_theta (TrajectoryPlannerROS's signed" in w and "escape_vel" in w
    assert r.unknown == () and "unknown" not in w   # every key is a ROS name (voxel, odom_topic ...)
    assert read_nav_params(DATA / "jackal_style_ros1.yaml", strict=True).params == r.params


def test_husky_style_ros1_reads_only_the_active_local_planner():
    r = read_nav_params(DATA / "husky_style_ros1.yaml")
    c = r.params.costmap
    assert c.inscribed_radius == pytest.approx(0.34) and c.inflation_radius == 1.0
    assert c.track_unknown_space is True
    d = r.params.dwa
    # move_base's default base_local_planner is TrajectoryPlannerROS: DWAPlannerROS is skipped
    assert (d.max_vel_x, d.min_vel_theta, d.sim_granularity, d.vx_samples) == (1.0, 0.2, 0.02, 6)
    assert d.path_distance_bias == DWAParams.turtlebot3_burger().path_distance_bias
    assert d.controller_frequency == 5.0
    assert any("DWAPlannerROS: not the active local planner" in n for n in r.notes)
    (w,) = r.warnings
    assert "recovery_behaviour_enabled (did you mean 'recovery_behavior_enabled'?)" in w
    assert "pdist_scale" in w
    with pytest.raises(ParamsError, match="recovery_behaviour_enabled"):
        read_nav_params(DATA / "husky_style_ros1.yaml", strict=True)


def test_jackal_style_nav2_string_footprint_shim_and_astar():
    r = read_nav_params(DATA / "jackal_style_nav2.yaml")
    p = r.params
    assert p.costmap.inscribed_radius == pytest.approx(0.265)  # footprint beats robot_radius
    assert p.costmap.inflation_radius == 0.5 and p.costmap.cost_scaling_factor == 5.0
    assert p.costmap.inflate_around_unknown is True
    assert p.dwa.max_vel_x == 0.4  # max_speed_xy limits it
    assert p.dwa.angular_dist_threshold == 0.6 and p.dwa.min_vel_theta == 0.2
    assert p.dwa.sim_granularity == 0.05 and p.dwa.xy_goal_tolerance == 0.2
    assert p.global_planner == "astar" and p.planner.tolerance == 0.25
    assert "PathDist.scale" in r.warnings[0]


def test_inflation_enabled_false(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("global_costmap:\n  plugins:\n    - {name: inflation_layer, type: "
                 "'costmap_2d::InflationLayer'}\n  inflation_layer:\n    enabled: false\n")
    r = read_nav_params(f)
    assert r.params.costmap.inflation_enabled is False and r.warnings == ()


def test_layer_not_in_plugins_is_skipped(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("global_costmap:\n  plugins: [{name: static_layer, type: 'costmap_2d::StaticLayer'}]\n"
                 "  inflation_layer:\n    inflation_radius: 2.0\n")
    r = read_nav_params(f)
    assert r.params.costmap.inflation_radius == InflationParams().inflation_radius
    assert any("not in 'plugins'" in n for n in r.notes)


def test_global_planner_defaults_and_astar(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("base_global_planner: global_planner/GlobalPlanner\nGlobalPlanner:\n"
                 "  use_dijkstra: false\nNavfnROS:\n  default_tolerance: 3.0\n")
    r = read_nav_params(f)
    assert r.params.planner.cost_factor == 3.0 and r.params.global_planner == "astar"
    assert r.params.planner.tolerance == NavfnParams().tolerance  # NavfnROS is not active


@settings(max_examples=80, deadline=None, derandomize=True)
@given(st.floats(0.05, 2.0), st.floats(0.05, 2.0), st.floats(0.05, 2.0), st.floats(0.05, 2.0),
       st.floats(0.0, 0.3))
def test_rectangle_footprint_radii(front, back, left, right, padding):
    """A rectangle around the origin: inscribed = nearest side + padding, circumscribed = far corner."""
    rect = [[front, left], [-back, left], [-back, -right], [front, -right]]
    inscribed, circumscribed = footprint_radii(rect, padding)
    assert inscribed == pytest.approx(min(front, back, left, right) + padding, abs=1e-12)
    assert circumscribed == pytest.approx(
        math.hypot(max(front, back) + padding, max(left, right) + padding), abs=1e-12)
    assert InflationParams(footprint=tuple(map(tuple, rect)), footprint_padding=padding
                           ).collision_radius == pytest.approx(min(front, back, left, right))
