# Husky-style ROS 1 parameters, written for mapcal's tests after the layout of
# husky/husky_navigation config (costmap_common.yaml, costmap_global_static.yaml,
# planner.yaml; BSD-3-Clause, Clearpath Robotics): the costmap_common keys at the top
# level, costmap layers named `static`, `obstacles_laser` and `inflation`, and a planner
# file holding both TrajectoryPlannerROS and DWAPlannerROS sections (move_base reads only
# its base_local_planner, TrajectoryPlannerROS by default).
footprint: [[-0.5, -0.33], [-0.5, 0.33], [0.5, 0.33], [0.5, -0.33]]
footprint_padding: 0.01
robot_base_frame: base_link
update_frequency: 4.0
publish_frequency: 3.0
transform_tolerance: 0.5
resolution: 0.05
obstacle_range: 5.5
raytrace_range: 6.0
global_frame: map
rolling_window: false
track_unknown_space: true
plugins:
  - {name: static, type: "costmap_2d::StaticLayer"}
  - {name: inflation, type: "costmap_2d::InflationLayer"}
static:
  map_topic: /map
  subscribe_to_updates: true
obstacles_laser:
  observation_sources: laser
  laser: {data_type: LaserScan, clearing: true, marking: true, topic: front/scan, inf_is_valid: true}
inflation:
  inflation_radius: 1.0
controller_frequency: 5.0
recovery_behaviour_enabled: true
NavfnROS:
  allow_unknown: true
  default_tolerance: 0.1
TrajectoryPlannerROS:
  acc_lim_x: 2.5
  acc_lim_theta: 3.2
  max_vel_x: 1.0
  min_vel_x: 0.0
  max_vel_theta: 1.0
  min_vel_theta: -1.0
  min_in_place_vel_theta: 0.2
  holonomic_robot: false
  escape_vel: -0.1
  yaw_goal_tolerance: 0.1
  xy_goal_tolerance: 0.2
  latch_xy_goal_tolerance: false
  sim_time: 2.0
  sim_granularity: 0.02
  angular_sim_granularity: 0.02
  vx_samples: 6
  vtheta_samples: 20
  meter_scoring: true
  occdist_scale: 0.1
  pdist_scale: 0.75
  gdist_scale: 1.0
  heading_lookahead: 0.325
  heading_scoring: false
  dwa: true
  oscillation_reset_dist: 0.25
  escape_reset_dist: 0.1
  escape_reset_theta: 0.1
DWAPlannerROS:
  acc_lim_x: 2.5
  acc_lim_th: 3.2
  max_vel_x: 0.5
  min_vel_x: 0.0
  max_trans_vel: 0.5
  min_trans_vel: 0.1
  max_rot_vel: 1.0
  min_rot_vel: 0.2
  min_vel_theta: 0.2
  sim_time: 2.0
