# Jackal-style ROS 1 move_base parameters, written for mapcal's tests after the layout of
# jackal/jackal_navigation params (costmap_common_params.yaml, map_nav_params/*.yaml,
# base_local_planner_params.yaml; BSD-3-Clause, Clearpath Robotics). Values as there.
move_base:
  base_global_planner: navfn/NavfnROS
  base_local_planner: base_local_planner/TrajectoryPlannerROS
  controller_frequency: 20.0
  global_costmap:
    map_type: voxel
    origin_z: 0.0
    z_resolution: 1
    z_voxels: 2
    obstacle_range: 2.5
    raytrace_range: 3.0
    publish_voxel_map: false
    transform_tolerance: 0.5
    meter_scoring: true
    footprint: [[-0.21, -0.165], [-0.21, 0.165], [0.21, 0.165], [0.21, -0.165]]
    footprint_padding: 0.1
    global_frame: map
    robot_base_frame: base_link
    update_frequency: 20.0
    publish_frequency: 5.0
    width: 40.0
    height: 40.0
    resolution: 0.05
    origin_x: -20.0
    origin_y: -20.0
    static_map: true
    rolling_window: false
    plugins:
      - {name: static_layer, type: "costmap_2d::StaticLayer"}
      - {name: obstacles_layer, type: "costmap_2d::ObstacleLayer"}
      - {name: inflater_layer, type: "costmap_2d::InflationLayer"}
    obstacles_layer:
      observation_sources: scan
      scan: {sensor_frame: front_laser, data_type: LaserScan, topic: front/scan, marking: true,
             clearing: true, min_obstacle_height: -2.0, max_obstacle_height: 2.0,
             obstacle_range: 2.5, raytrace_range: 3.0}
    inflater_layer:
      inflation_radius: 0.30
  local_costmap:
    global_frame: odom
    rolling_window: true
    width: 10.0
    height: 10.0
    resolution: 0.05
  TrajectoryPlannerROS:
    odom_topic: odom
    holonomic_robot: false
    max_vel_x: 0.5
    min_vel_x: 0.1
    max_vel_theta: 1.57
    min_vel_theta: -1.57
    min_in_place_vel_theta: 0.314
    escape_vel: -0.5
    acc_lim_x: 1.0
    acc_lim_y: 0.0
    acc_lim_theta: 1.5
    xy_goal_tolerance: 0.1
    yaw_goal_tolerance: 0.1
    latch_xy_goal_tolerance: false
    sim_time: 1.7
    sim_granularity: 0.025
    vx_samples: 6
    vtheta_samples: 20
    meter_scoring: true
    pdist_scale: 0.6
    gdist_scale: 0.8
    occdist_scale: 0.02
    heading_lookahead: 0.325
    dwa: true
    oscillation_reset_dist: 0.05
  NavfnROS:
    allow_unknown: true
    default_tolerance: 0.1
