"""ROS parameter files: ROS 1 move_base layouts, Nav2 ros__parameters, bad keys and values."""

from __future__ import annotations

import contextlib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mapcal.errors import ParamsError
from mapcal.nav.dwa import DWAParams
from mapcal.nav.ros_params import NavParams, load_nav_params, nav_params_from_mapping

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
    ("robot_radiuss: 0.2\n", "robot_radiuss"),
    ("DWAPlannerROS:\n  sim_time: fast\n", "sim_time"),
    ("DWAPlannerROS:\n  vx_samples: 2.5\n", "vx_samples"),
    ("inflation_radius: -1\n", "inflation_radius"),
    ("NavfnROS:\n  allow_unknown: maybe\n", "allow_unknown"),
    ("weird_section:\n  a: 1\n", "weird_section"),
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
