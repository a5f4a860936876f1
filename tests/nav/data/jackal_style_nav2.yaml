# Jackal-style Nav2 parameters, written for mapcal's tests: Nav2's string footprint as
# ROS 2 launch files write it, with footprint_padding, a disabled static-layer-less
# global costmap, and a RotationShim in front of DWB.
global_costmap:
  global_costmap:
    ros__parameters:
      footprint: "[[-0.21, -0.165], [-0.21, 0.165], [0.21, 0.165], [0.21, -0.165]]"
      footprint_padding: 0.1
      robot_radius: 0.3
      resolution: 0.05
      track_unknown_space: true
      plugins: ["static_layer", "inflation_layer"]
      static_layer:
        plugin: "nav2_costmap_2d::StaticLayer"
        map_subscribe_transient_local: True
      inflation_layer:
        plugin: "nav2_costmap_2d::InflationLayer"
        cost_scaling_factor: 5.0e+0
        inflation_radius: 5e-1
        inflate_around_unknown: true
controller_server:
  ros__parameters:
    controller_frequency: 20.0
    controller_plugins: ["FollowPath"]
    goal_checker_plugins: ["goal_checker"]
    goal_checker:
      plugin: "nav2_controller::SimpleGoalChecker"
      xy_goal_tolerance: 0.2
      yaw_goal_tolerance: 0.3
    FollowPath:
      plugin: "nav2_rotation_shim_controller::RotationShimController"
      primary_controller: "dwb_core::DWBLocalPlanner"
      angular_dist_threshold: 0.6
      max_vel_x: 0.5
      max_speed_xy: 0.4
      max_vel_theta: 1.5
      min_speed_theta: 0.2
      linear_granularity: 0.05
      PathDist.scale: 32.0
planner_server:
  ros__parameters:
    planner_plugins: ["GridBased"]
    GridBased:
      plugin: "nav2_navfn_planner::NavfnPlanner"
      use_astar: true
      tolerance: 0.25
