"""ROS navigation parameter files -> :class:`NavParams`, with the keys we did not use.

Reads the files users have: ROS 1 ``move_base`` YAML (one combined file or
the separate ``costmap_common_params`` / ``global_costmap_params`` /
``dwa_local_planner_params`` / ``base_local_planner_params`` files) and Nav2
``ros__parameters`` files (nav2_bringup's ``nav2_params.yaml``,
turtlebot3_navigation2's ``burger.yaml``). Parameter names and meanings are
ROS's; the rules of the upstream nodes decide what is read:

- **Costmap** (global costmap; ROS 1 common parameters at the top level):
  ``robot_radius``, ``footprint`` (a list or ROS's string ``"[[x, y], ...]"``,
  which takes precedence over the radius) and ``footprint_padding`` give the
  inscribed and circumscribed radii as costmap_2d computes them
  (:func:`mapcal.nav.costmap.footprint_radii`); ``track_unknown_space``; the
  layers listed in ``plugins`` (Nav2 names with ``plugin:`` types, ROS 1
  ``{name, type}`` entries) or, without a list, found by name: the inflation
  layer's ``enabled``, ``inflation_radius``, ``cost_scaling_factor``,
  ``inflate_unknown``, ``inflate_around_unknown``; the static layer's
  ``lethal_cost_threshold``, ``trinary_costmap``, ``track_unknown_space``.
  Sensor layers (obstacle, voxel, ``obstacles_laser`` ...) have no data offline
  and are skipped. Of the local costmap only ``width`` (the DWA window) is read.
- **Global planner**: only the active one: Nav2 ``planner_server``'s first
  ``planner_plugins`` entry (NavFn: ``tolerance``, ``allow_unknown``,
  ``use_astar: true`` selects A*; Smac 2D: ``tolerance``, ``allow_unknown``);
  ROS 1 ``base_global_planner`` (``NavfnROS`` or ``GlobalPlanner``; its
  ``default_tolerance``, ``allow_unknown``, ``neutral_cost``, ``cost_factor``,
  ``lethal_cost``, ``use_dijkstra: false`` selects A*).
- **Local planner**: only the active one: Nav2 ``controller_server``'s first
  ``controller_plugins`` entry and first goal checker (whose
  ``xy_goal_tolerance`` / ``yaw_goal_tolerance`` are the goal tolerances), ROS 1
  ``base_local_planner`` (move_base's default is TrajectoryPlannerROS). DWB
  names map to DWA's where the meaning is the same (:data:`DWB_NAMES`), as do
  the older DWA names (:data:`DWA_OLD_NAMES`) and TrajectoryPlannerROS's
  (:data:`TRAJECTORY_PLANNER_NAMES`; its signed ``min_vel_theta`` is not DWA's
  minimum speed and is not merged). DWB critic scales and MPPI critics are in
  other units and are not translated.

Keys that change nothing offline (frames, topics, rates, plugin lists) are
read silently; sections of other nodes (amcl, bt_navigator, ...) are skipped.
Every other key we do not use is listed in ONE warning - as ROS ignores
undeclared parameters - or, with ``strict=True`` (``--strict-params``), the
unknown ones are an error with "did you mean" suggestions. Values of a wrong
type or outside :data:`RANGES` are errors naming the key.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from mapcal.errors import InputError, ParamsError
from mapcal.imageio import load_yaml_mapping
from mapcal.nav.costmap import InflationParams, inflation_warning
from mapcal.nav.dijkstra import NavfnParams
from mapcal.nav.dwa import DWAParams
from mapcal.nav.recovery import RecoveryParams, behavior_name
from mapcal.yamlio import parse_yaml


@dataclass(frozen=True)
class NavParams:
    """All navigation parameters: costmap, global planner, local planner.

    Attributes
    ----------
    costmap : InflationParams
        Defaults: TurtleBot3 Burger radius, costmap_2d inflation defaults.
    planner : NavfnParams
        Defaults: navfn.
    dwa : DWAParams
        Defaults: :meth:`DWAParams.turtlebot3_burger` (the robot's own DWA
        weights); a parameter file overrides them key by key.
    recovery : RecoveryParams
        move_base's progress checks and recovery behaviours (simulation).
    global_planner : str or None
        The planner the file selects (``"astar"`` for NavFn ``use_astar: true``
        or global_planner ``use_dijkstra: false``, else ``"dijkstra"``); None
        when it does not say. ``--planner`` overrides it.
    """

    costmap: InflationParams = field(default_factory=InflationParams)
    planner: NavfnParams = field(default_factory=NavfnParams)
    dwa: DWAParams = field(default_factory=DWAParams.turtlebot3_burger)
    recovery: RecoveryParams = field(default_factory=RecoveryParams)
    global_planner: str | None = None


@dataclass(frozen=True)
class ParamsFile:
    """A parameter file as read: the parameters, what was not used, what was chosen.

    Attributes
    ----------
    params : NavParams
    warnings : tuple of str
        One line listing every key not used (unknown ones with suggestions;
        its count is of keys, a grouped entry counting each key it stands
        for), and one when ``inflation_radius`` is smaller than the inscribed
        radius (:func:`mapcal.nav.costmap.inflation_warning`, as Nav2 warns).
    notes : tuple of str
        What was read: active planner / controller, footprint radii, skipped sections.
    unknown : tuple of str
        Dotted paths of keys that no ROS component read here declares.
    """

    params: NavParams
    warnings: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    unknown: tuple[str, ...] = ()


#: Allowed ranges of numeric parameters (inclusive; None = unbounded), checked on reading
#: so that a file cannot ask for absurd work (a DWA window of a million samples, a
#: costmap inflation table of 10^8 cells).
RANGES: dict[str, tuple[float | None, float | None]] = {
    "robot_radius": (0.0, 5.0), "footprint_padding": (0.0, 1.0), "inflation_radius": (0.0, 10.0),
    "cost_scaling_factor": (0.0, 1000.0), "lethal_cost_threshold": (1, 100),
    "neutral_cost": (1.0, 252.0), "cost_factor": (0.0, 100.0), "lethal_cost": (2, 255),
    "tolerance": (0.0, 10.0),
    "max_vel_x": (0.01, 10.0), "min_vel_x": (-10.0, 10.0), "max_vel_theta": (0.01, 20.0),
    "min_vel_trans": (0.0, 10.0), "min_vel_theta": (0.0, 20.0),
    "acc_lim_x": (0.01, 100.0), "acc_lim_theta": (0.01, 100.0),
    "vx_samples": (1, 500), "vth_samples": (1, 500), "sim_time": (0.05, 10.0),
    "sim_granularity": (0.001, 1.0), "angular_sim_granularity": (0.001, 3.15),
    "path_distance_bias": (0.0, 1e6), "goal_distance_bias": (0.0, 1e6), "occdist_scale": (0.0, 1e6),
    "forward_point_distance": (0.0, 10.0), "oscillation_reset_dist": (0.0, 10.0),
    "oscillation_reset_angle": (0.0, 6.3), "xy_goal_tolerance": (0.0, 10.0),
    "yaw_goal_tolerance": (0.0, 6.3), "trans_stopped_vel": (0.0, 10.0),
    "theta_stopped_vel": (0.0, 20.0), "controller_frequency": (0.5, 100.0),
    "local_costmap_width": (0.5, 100.0), "angular_dist_threshold": (0.0, 3.15),
    "forward_sampling_distance": (0.0, 10.0), "rotate_to_heading_angular_vel": (0.0, 20.0),
    "number_of_retries": (0, 100), "oscillation_timeout": (0.0, 3600.0),
    "oscillation_distance": (0.0, 10.0), "required_movement_angle": (0.0, 6.3),
    "controller_patience": (0.0, 3600.0),
    "planner_patience": (0.0, 3600.0), "spin_dist": (0.0, 31.5), "backup_dist": (0.0, 10.0),
    "backup_speed": (0.0, 2.0), "wait_duration": (0.0, 600.0),
}
#: Largest |x| or |y| of a footprint point, metres (as ``robot_radius``'s upper bound).
FOOTPRINT_LIMIT = 5.0
#: Upper bound of the DWA rollout size: samples x trajectory points per control step.
MAX_ROLLOUT_POINTS = 5_000_000

#: DWB (Nav2) names -> DWA names with the same meaning.
DWB_NAMES = {"min_speed_xy": "min_vel_trans", "min_speed_theta": "min_vel_theta",
             "linear_granularity": "sim_granularity", "angular_granularity": "angular_sim_granularity",
             "vtheta_samples": "vth_samples", "trans_stopped_velocity": "trans_stopped_vel",
             "max_vel_x": "max_vel_x", "min_vel_x": "min_vel_x", "max_vel_theta": "max_vel_theta",
             "acc_lim_x": "acc_lim_x", "acc_lim_theta": "acc_lim_theta", "vx_samples": "vx_samples",
             "sim_time": "sim_time"}
#: Older dwa_local_planner names ROS 1 still accepts -> the current names.
DWA_OLD_NAMES = {"min_trans_vel": "min_vel_trans", "rot_stopped_vel": "theta_stopped_vel",
                 "max_rot_vel": "max_vel_theta", "min_rot_vel": "min_vel_theta",
                 "vtheta_samples": "vth_samples", "acc_limit_trans": "acc_lim_trans",
                 "max_trans_vel": "max_vel_trans"}
#: base_local_planner TrajectoryPlannerROS names -> DWA names with the same meaning.
TRAJECTORY_PLANNER_NAMES = {
    "max_vel_x": "max_vel_x", "min_vel_x": "min_vel_x", "max_vel_theta": "max_vel_theta",
    "max_rotational_vel": "max_vel_theta", "min_in_place_vel_theta": "min_vel_theta",
    "acc_lim_x": "acc_lim_x", "acc_lim_theta": "acc_lim_theta", "acc_lim_th": "acc_lim_theta",
    "sim_time": "sim_time", "sim_granularity": "sim_granularity",
    "angular_sim_granularity": "angular_sim_granularity", "vx_samples": "vx_samples",
    "vtheta_samples": "vth_samples", "xy_goal_tolerance": "xy_goal_tolerance",
    "yaw_goal_tolerance": "yaw_goal_tolerance", "oscillation_reset_dist": "oscillation_reset_dist",
    "controller_frequency": "controller_frequency",
}
#: MPPI limits with the same meaning as DWA's (the rest of MPPI is not modelled).
MPPI_NAMES = {"vx_max": "max_vel_x", "vx_min": "min_vel_x", "wz_max": "max_vel_theta",
              "ax_max": "acc_lim_x", "az_max": "acc_lim_theta"}

# Keys that change nothing in an offline plan on a static map: read silently.
_INFRA = frozenset({
    "plugin", "plugins", "plugin_names", "plugin_types", "filters", "use_sim_time", "global_frame",
    "robot_base_frame", "update_frequency", "publish_frequency", "transform_tolerance",
    "rolling_window", "static_map", "always_send_full_costmap", "height", "resolution",
    "origin_x", "origin_y", "footprint_topic", "map_topic", "map_subscribe_transient_local",
    "subscribe_to_updates", "first_map_only", "use_maximum", "unknown_cost_value",
    "map_type", "observation_sources", "obstacle_range", "raytrace_range", "max_obstacle_height",
    "initial_transform_timeout", "map_vis_z", "num_threads", "footprint_clearing_enabled",
    "restore_cleared_footprint", "introspection_mode", "costmap_update_timeout", "width",
    "expected_planner_frequency", "planner_plugins", "controller_plugins",
    "goal_checker_plugins", "goal_checker_plugin", "progress_checker_plugins",
    "progress_checker_plugin", "current_goal_checker", "current_progress_checker",
    "min_x_velocity_threshold", "min_y_velocity_threshold", "min_theta_velocity_threshold",
    "failure_tolerance", "enable_stamped_cmd_vel", "use_realtime_priority", "odom_topic",
    "speed_limit_topic", "publish_zero_velocity", "path_handler_plugins", "odom_duration",
    "search_window", "stateful", "visualize_potential", "publish_potential", "publish_scale",
    "debug_trajectory_details", "publish_traj_pc", "publish_cost_grid_pc", "global_frame_id",
    "publish_evaluation", "publish_global_plan", "publish_transformed_plan", "publish_local_plan",
    "publish_trajectories", "marker_lifetime", "restore_defaults", "short_circuit_trajectory_evaluation",
    "planner_frequency", "max_planning_retries", "conservative_reset_dist", "shutdown_costmaps",
    "clearing_rotation_allowed", "make_plan_clear_costmap", "make_plan_add_unreachable_goal",
    "base_global_planner", "base_local_planner", "visualize", "transform_timeout", "origin_z",
    "z_resolution", "z_voxels", "publish_voxel_map", "unknown_threshold", "mark_threshold",
    "combination_method", "footprint_padding_topic", "lethal_cost_threshold_topic",
})
# Known ROS parameters of the components read whose upstream effect mapcal does not model.
_NOT_MODELLED = frozenset({
    "custom_inscribed_radius", "inscribed_obstacle_cost_value", "max_vel_y", "min_vel_y",
    "acc_lim_y", "vy_samples", "decel_lim_x", "decel_lim_y", "decel_lim_theta", "acc_lim_trans",
    "max_vel_trans", "twirling_scale", "stop_time_buffer", "scaling_speed", "max_scaling_factor",
    "prune_plan", "prune_distance", "forward_prune_distance", "use_dwa", "latch_xy_goal_tolerance",
    "holonomic_robot", "critics", "default_critic_namespaces", "include_last_point",
    "time_granularity", "discretize_by_time", "limit_vel_cmd_in_traj", "max_speed_xy",
    "use_quadratic", "use_grid_path", "old_navfn_behavior", "orientation_mode",
    "orientation_window_size", "outline_map", "planner_window_x", "planner_window_y",
    "use_final_approach_orientation", "max_cycles_factor", "meter_scoring", "pdist_scale",
    "gdist_scale", "heading_lookahead", "heading_scoring", "heading_scoring_timestep",
    "simple_attractor", "y_vels", "escape_vel", "escape_reset_dist", "escape_reset_theta",
    "dwa", "min_vel_theta_signed", "sum_scores", "cheat_factor", "xy_goal_tolerance_dwb",
    "primary_controller", "max_angular_accel", "simulate_ahead_time", "rotate_to_goal_heading",
    "rotate_to_heading_once", "closed_loop", "use_rotate_to_heading", "path_length_tolerance",
    "allow_partial_planning", "penalize_negative_x",
})
# Holonomic (y) parameters: no effect on a differential-drive robot when zero.
_ZERO_IS_SILENT = frozenset({"max_vel_y", "min_vel_y", "acc_lim_y", "decel_lim_y", "vy_samples",
                             "twirling_scale"})

_COSTMAP_MAPPED = {"robot_radius", "footprint", "footprint_padding", "track_unknown_space",
                   "inflation_radius", "cost_scaling_factor", "inflate_unknown",
                   "lethal_cost_threshold", "trinary_costmap"}
_INFLATION_MAPPED = {"inflation_radius", "cost_scaling_factor", "inflate_unknown",
                     "inflate_around_unknown", "enabled"}
_STATIC_MAPPED = {"lethal_cost_threshold", "trinary_costmap", "track_unknown_space", "enabled"}
_DWA_FIELDS = {f.name for f in dataclasses.fields(DWAParams)}
#: move_base's progress checks and recovery behaviours (``mapcal.nav.recovery``): move_base level.
_RECOVERY_FIELDS = {f.name for f in dataclasses.fields(RecoveryParams)}

# Other nodes / namespaces: skipped without a word (ROS reads them elsewhere).
_OTHER_NODES = frozenset({
    "amcl", "bt_navigator", "bt_navigator_navigate_through_poses_rclcpp_node",
    "bt_navigator_navigate_to_pose_rclcpp_node", "map_server", "map_saver", "behavior_server",
    "recoveries_server", "smoother_server", "waypoint_follower", "velocity_smoother",
    "collision_monitor", "docking_server", "route_server", "lifecycle_manager",
    "robot_state_publisher", "controller_server_rclcpp_node", "planner_server_rclcpp_node",
    "local_costmap_client", "global_costmap_client", "local_costmap_rclcpp_node",
    "global_costmap_rclcpp_node", "loopback_simulator", "opennav_docking", "slam_toolbox",
    "ekf_node", "ekf_filter_node", "twist_mux", "conservative_reset", "aggressive_reset",
    "rotate_recovery", "clear_costmap_recovery", "keepout_filter_mask_server",
    "keepout_costmap_filter_info_server", "speed_filter_mask_server",
    "speed_costmap_filter_info_server", "collision_detector", "gps_waypoint_follower",
    "global_costmap_client_node", "local_costmap_client_node",
})
_ROS1_LOCAL = {"DWAPlannerROS": "dwa_local_planner/DWAPlannerROS",
               "TrajectoryPlannerROS": "base_local_planner/TrajectoryPlannerROS"}
_ROS1_GLOBAL = {"NavfnROS": "navfn/NavfnROS", "GlobalPlanner": "global_planner/GlobalPlanner"}
_SECTIONS = frozenset({"move_base", "global_costmap", "costmap", "local_costmap", "planner_server",
                       "controller_server", *_ROS1_LOCAL, *_ROS1_GLOBAL})
_LAYER_HINTS = ("obstacle", "voxel", "laser", "sonar", "range", "sensor", "denoise", "social",
                "keepout", "speed", "filter", "stvl", "spatio")


def _known_names() -> list[str]:
    """Every parameter name we know (for "did you mean" suggestions)."""
    names = set(_INFRA) | set(_NOT_MODELLED) | _COSTMAP_MAPPED | _INFLATION_MAPPED | _STATIC_MAPPED
    names |= _DWA_FIELDS | set(DWB_NAMES) | set(DWA_OLD_NAMES) | set(TRAJECTORY_PLANNER_NAMES)
    names |= set(MPPI_NAMES) | {f.name for f in dataclasses.fields(NavfnParams)} | _RECOVERY_FIELDS
    names |= {"default_tolerance", "use_astar", "use_dijkstra", "inflate_around_unknown",
              "min_vel_theta", "angular_dist_threshold"}
    return sorted(names)


class _Reader:
    """Collects mapped values, unused keys and notes while walking one document."""

    def __init__(self, where: str) -> None:
        self.where = where
        self.costmap: dict[str, Any] = {}
        self.common: dict[str, Any] = {}
        self.planner: dict[str, Any] = {}
        self.dwa: dict[str, Any] = {}
        self.recovery: dict[str, Any] = {}
        self.trans_limits: list[tuple[str, float]] = []
        self.global_planner: str | None = None
        self.unknown: list[str] = []
        self.unused: list[str] = []   # entries of the warning; one may stand for several keys
        self.unused_keys = 0          # the keys they stand for
        self.notes: list[str] = []
        self.goal_checker_read = False

    def not_used(self, entry: str, keys: int = 1) -> None:
        """List ``entry`` in the warning as ``keys`` ROS keys mapcal does not use."""
        self.unused.append(entry)
        self.unused_keys += keys

    # -- values ------------------------------------------------------------------------------
    def bad(self, msg: str) -> ParamsError:
        return ParamsError(f"{self.where}: {msg}")

    def number(self, path: str, value: Any, kind: type = float, name: str | None = None) -> Any:
        """A number of ``kind`` within :data:`RANGES` (by ``name``), else an error naming ``path``."""
        if kind is int:
            if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                    (isinstance(value, float) and not value.is_integer()):
                raise self.bad(f"parameter {path!r} must be an integer, got {value!r}")
            out: float = int(value)
        else:
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(float(value)):
                raise self.bad(f"parameter {path!r} must be a finite number, got {value!r}")
            out = float(value)
        lo, hi = RANGES.get(name or path.rsplit(".", 1)[-1], (None, None))
        if (lo is not None and out < lo) or (hi is not None and out > hi):
            raise self.bad(f"parameter {path!r} = {value!r} is out of range: allowed "
                           f"{_fmt(lo)}..{_fmt(hi)}")
        return out

    def boolean(self, path: str, value: Any) -> bool:
        if isinstance(value, bool):
            return value
        if isinstance(value, int) and value in (0, 1):
            return bool(value)
        raise self.bad(f"parameter {path!r} must be true or false, got {value!r}")

    def footprint(self, path: str, value: Any) -> tuple[tuple[float, float], ...]:
        """A footprint polygon: a YAML list or ROS's string form ``"[[x, y], ...]"``."""
        raw = value
        if isinstance(value, str):
            text = value.strip()
            if text in ("", "[]"):
                return ()
            try:
                raw = parse_yaml(text)
            except yaml.YAMLError:
                raw = None
        ok = isinstance(raw, list) and len(raw) >= 3 and all(
            isinstance(p, list) and len(p) == 2 and all(
                isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c)
                for c in p) for p in raw)
        if isinstance(raw, list) and not raw:
            return ()
        if not ok:
            raise self.bad(f"parameter {path!r} must be a polygon of at least 3 [x, y] points "
                           f"in metres, e.g. \"[[0.2, 0.15], [0.2, -0.15], [-0.2, -0.15], "
                           f"[-0.2, 0.15]]\", got {value!r}")
        assert isinstance(raw, list)
        if any(abs(c) > FOOTPRINT_LIMIT for p in raw for c in p):
            raise self.bad(f"parameter {path!r}: footprint points must lie within "
                           f"{FOOTPRINT_LIMIT:g} m of the robot's origin, got {value!r}")
        return tuple((float(p[0]), float(p[1])) for p in raw)

    def flag_unknown(self, path: str) -> None:
        self.unknown.append(path)

    def classify(self, path: str, key: str, value: Any = None) -> None:
        """A key of a section we read that we do not map: silent, not modelled or unknown."""
        if key in _INFRA:
            return
        if key in _ZERO_IS_SILENT and value == 0:
            return
        if key in _NOT_MODELLED or "." in key:  # "PathDist.scale": DWB critic parameters
            self.not_used(path)
            return
        self.flag_unknown(path)

    # -- costmaps ----------------------------------------------------------------------------
    def read_costmap(self, node: Mapping[str, Any], prefix: str, into: dict[str, Any]) -> None:
        """A costmap namespace: its own keys and its layers."""
        layers = self.layer_types(node, prefix)
        sensors = _observation_sources(node)
        for raw_key, value in node.items():
            key = str(raw_key)
            path = f"{prefix}.{key}" if prefix else key
            if isinstance(value, dict):
                kind = layers.get(key) if layers is not None else _layer_kind_by_name(key)
                if kind is None and layers is not None and key not in sensors \
                        and (_layer_kind_by_name(key) is not None or "plugin" in value):
                    self.notes.append(f"{path}: not in 'plugins', skipped as costmap_2d does")
                    continue
                if key in sensors or kind == "sensor":
                    continue
                if kind == "inflation":
                    self.read_inflation(value, path, into)
                elif kind == "static":
                    self.read_static(value, path, into)
                else:
                    self.flag_unknown(path + " (section)")
                continue
            if key in _COSTMAP_MAPPED:
                self.costmap_value(path, key, value, into)
            else:
                self.classify(path, key, value)

    def layer_types(self, node: Mapping[str, Any], prefix: str) -> dict[str, str] | None:
        """Layer name -> kind from a ``plugins`` list (Nav2 names or ROS 1 {name, type}); None without."""
        plugins = node.get("plugins")
        if plugins is None:
            return None
        if not isinstance(plugins, list):
            raise self.bad(f"parameter '{prefix}.plugins' must be a list of layers, got {plugins!r}")
        out: dict[str, str] = {}
        for entry in plugins:
            if isinstance(entry, dict):
                name, ptype = str(entry.get("name", "")), str(entry.get("type", ""))
            else:
                name = str(entry)
                section = node.get(name)
                ptype = str(section.get("plugin", "")) if isinstance(section, dict) else ""
            out[name] = _layer_kind(ptype) or _layer_kind_by_name(name) or "sensor"
        for name in node.get("filters") or []:
            out[str(name)] = "sensor"
        return out

    def costmap_value(self, path: str, key: str, value: Any, into: dict[str, Any]) -> None:
        if key == "footprint":
            into["footprint"] = self.footprint(path, value)
        elif key in ("track_unknown_space", "inflate_unknown", "trinary_costmap",
                     "inflate_around_unknown"):
            into[key] = self.boolean(path, value)
        elif key == "lethal_cost_threshold":
            into[key] = self.number(path, value, int)
        else:
            into[key] = self.number(path, value)

    def read_inflation(self, node: Mapping[str, Any], prefix: str, into: dict[str, Any]) -> None:
        for raw_key, value in node.items():
            key, path = str(raw_key), f"{prefix}.{raw_key}"
            if key == "enabled":
                into["inflation_enabled"] = self.boolean(path, value)
            elif key in _INFLATION_MAPPED:
                self.costmap_value(path, key, value, into)
            elif key == "custom_inscribed_radius":
                if self.number(path, value, name="_") > 0:
                    self.not_used(path)
            elif isinstance(value, dict):
                self.flag_unknown(path + " (section)")
            else:
                self.classify(path, key, value)

    def read_static(self, node: Mapping[str, Any], prefix: str, into: dict[str, Any]) -> None:
        for raw_key, value in node.items():
            key, path = str(raw_key), f"{prefix}.{raw_key}"
            if key == "enabled":
                if not self.boolean(path, value):
                    self.not_used(path + " (mapcal always plans on the map)")
            elif key in _STATIC_MAPPED:
                self.costmap_value(path, key, value, into)
            elif isinstance(value, dict):
                self.flag_unknown(path + " (section)")
            else:
                self.classify(path, key, value)

    def recovery_value(self, path: str, key: str, value: Any) -> None:
        """move_base's progress checks and recovery behaviours (:class:`RecoveryParams`)."""
        if key == "recovery_behaviors":
            if not isinstance(value, list):
                raise self.bad(f"parameter {path!r} must be a list of behaviours, got {value!r}")
            try:
                self.recovery[key] = tuple(behavior_name(v) for v in value)
            except ParamsError as exc:
                raise self.bad(f"parameter {path!r}: {exc}") from None
        elif key == "recovery_behavior_enabled":
            self.recovery[key] = self.boolean(path, value)
        elif key == "number_of_retries":
            self.recovery[key] = self.number(path, value, int)
        else:
            self.recovery[key] = self.number(path, value, name=key)

    def read_local_costmap(self, node: Mapping[str, Any], prefix: str) -> None:
        """Only the local window's ``width``; the rest belongs to the robot's live costmap.

        The other keys are listed as not used (the global costmap's values are the ones
        mapcal plans and simulates with), so a value set only here is not silently lost.
        """
        if "width" in node:
            self.dwa["local_costmap_width"] = self.number(f"{prefix}.width", node["width"],
                                                          name="local_costmap_width")
        rest = [str(k) for k in node if str(k) != "width"]
        if rest:
            shown = ", ".join(rest[:8]) + (f", ... ({len(rest)} in all)" if len(rest) > 8 else "")
            self.not_used(f"{prefix}: {shown} (the local costmap's own values; mapcal plans "
                          "and simulates with the global costmap's)", len(rest))

    # -- planners ----------------------------------------------------------------------------
    def read_global_planner(self, node: Mapping[str, Any], prefix: str, kind: str) -> None:
        """NavFn (ROS 1 / Nav2), global_planner or Smac 2D parameters."""
        if kind == "global_planner" and "cost_factor" not in node:
            self.planner["cost_factor"] = 3.0
            self.notes.append(f"{prefix}: global_planner's default cost_factor 3.0 (navfn's is 0.8)")
        for raw_key, value in node.items():
            key, path = str(raw_key), f"{prefix}.{raw_key}"
            if key in ("tolerance", "default_tolerance"):
                self.planner["tolerance"] = self.number(path, value, name="tolerance")
            elif key == "allow_unknown":
                self.planner["allow_unknown"] = self.boolean(path, value)
            elif key == "use_astar" and kind == "navfn":
                self.global_planner = "astar" if self.boolean(path, value) else "dijkstra"
            elif key == "use_dijkstra" and kind == "global_planner":
                self.global_planner = "dijkstra" if self.boolean(path, value) else "astar"
            elif key in ("neutral_cost", "cost_factor") and kind == "global_planner":
                self.planner[key] = self.number(path, value)
            elif key == "lethal_cost" and kind == "global_planner":
                self.planner[key] = self.number(path, value, int)
            elif kind == "other":
                self.not_used(path)
            elif isinstance(value, dict):
                self.flag_unknown(path + " (section)")
            else:
                self.classify(path, key, value)

    def read_nav2_planner_server(self, node: Mapping[str, Any], prefix: str) -> None:
        names = _name_list(node.get("planner_plugins"), ["GridBased"])
        active = names[0]
        for raw_key, value in node.items():
            key, path = str(raw_key), f"{prefix}.{raw_key}"
            if isinstance(value, dict):
                if key != active:
                    self.notes.append(f"{path}: not the active planner ({active}), skipped")
                    continue
                ptype = str(value.get("plugin", ""))
                kind = ("navfn" if "NavfnPlanner" in ptype else
                        "smac2d" if "SmacPlanner2D" in ptype else "other")
                self.notes.append(f"global planner: {path} ({ptype or 'no plugin type'})")
                if kind == "other":
                    self.notes.append(f"{path}: {ptype} is not NavFn; mapcal plans navfn-style "
                                      "Dijkstra/A* and reads its tolerance and allow_unknown only")
                sub = {k: v for k, v in value.items()}
                for k in ("tolerance", "allow_unknown"):
                    if k in sub and kind == "other":
                        self.planner[k] = (self.number(f"{path}.{k}", sub.pop(k), name="tolerance")
                                           if k == "tolerance" else self.boolean(f"{path}.{k}", sub.pop(k)))
                self.read_global_planner(sub, path, "navfn" if kind != "other" else "other")
                continue
            self.classify(path, key, value)

    def read_nav2_controller_server(self, node: Mapping[str, Any], prefix: str) -> None:
        controllers = _name_list(node.get("controller_plugins"), ["FollowPath"])
        checkers = _name_list(node.get("goal_checker_plugins", node.get("goal_checker_plugin")),
                              ["goal_checker"])
        progress_names = _name_list(node.get("progress_checker_plugins",
                                             node.get("progress_checker_plugin")), ["progress_checker"])
        progress = set(progress_names)
        progress |= set(_name_list(node.get("path_handler_plugins"), []))
        # read the goal checker first: its tolerances beat DWB's own xy_goal_tolerance
        for raw_key, value in node.items():
            key, path = str(raw_key), f"{prefix}.{raw_key}"
            if not isinstance(value, dict):
                if key == "controller_frequency":
                    self.dwa[key] = self.number(path, value)
                else:
                    self.classify(path, key, value)
            elif key == checkers[0]:
                self.read_goal_checker(value, path)
            elif key == progress_names[0]:
                self.read_progress_checker(value, path)
            elif key in checkers or key in progress or key == controllers[0]:
                continue
            elif key in controllers:
                self.notes.append(f"{path}: not the active controller ({controllers[0]}), skipped")
            else:
                self.flag_unknown(path + " (section)")
        active = node.get(controllers[0])
        if isinstance(active, dict):
            self.read_nav2_controller(active, f"{prefix}.{controllers[0]}")

    def read_progress_checker(self, node: Mapping[str, Any], prefix: str) -> None:
        """Nav2's progress checker: its allowance and radius are move_base's oscillation check."""
        self.notes.append(f"progress checker: {prefix} ({node.get('plugin', 'no plugin type')})")
        names = {"movement_time_allowance": "oscillation_timeout",
                 "required_movement_radius": "oscillation_distance",
                 "required_movement_angle": "required_movement_angle"}
        if "PoseProgressChecker" in str(node.get("plugin", "")):
            self.recovery["required_movement_angle"] = 0.5  # its default; distance or angle
        for raw_key, value in node.items():
            key, path = str(raw_key), f"{prefix}.{raw_key}"
            if key in names:
                self.recovery_value(path, names[key], value)
            elif key != "plugin":
                self.classify(path, key, value)

    def read_goal_checker(self, node: Mapping[str, Any], prefix: str) -> None:
        self.goal_checker_read = True
        self.notes.append(f"goal checker: {prefix} ({node.get('plugin', 'no plugin type')})")
        for raw_key, value in node.items():
            key, path = str(raw_key), f"{prefix}.{raw_key}"
            if key in ("xy_goal_tolerance", "yaw_goal_tolerance"):
                self.dwa[key] = self.number(path, value)
            elif key in ("trans_stopped_velocity", "rot_stopped_velocity"):
                continue
            else:
                self.classify(path, key, value)

    def read_nav2_controller(self, node: Mapping[str, Any], prefix: str) -> None:
        ptype = str(node.get("plugin", ""))
        self.notes.append(f"local planner: {prefix} ({ptype or 'no plugin type'})")
        body = dict(node)
        if "RotationShimController" in ptype:
            for key in ("angular_dist_threshold", "forward_sampling_distance",
                        "rotate_to_heading_angular_vel"):
                if key in body:
                    self.dwa[key] = self.number(f"{prefix}.{key}", body.pop(key))
            ptype = str(body.get("primary_controller", ""))
        if "DWBLocalPlanner" in ptype:
            self.read_dwa_like(body, prefix, DWB_NAMES, dialect="DWB")
        elif "MPPIController" in ptype or "RegulatedPurePursuit" in ptype:
            names = MPPI_NAMES if "MPPI" in ptype else {"desired_linear_vel": "max_vel_x"}
            used = []
            for key, dwa_name in names.items():
                if key in body:
                    self.dwa[dwa_name] = self.number(f"{prefix}.{key}", body.pop(key), name=dwa_name)
                    used.append(key)
            rest = [k for k in body if k != "plugin"]
            limits = f"mapcal simulates DWA with its limits {', '.join(used) or 'none'}"
            if rest:
                self.not_used(f"{prefix}: {len(rest)} parameters of {ptype} ({limits})", len(rest))
            else:
                self.notes.append(f"{prefix}: {ptype}: {limits}")
        else:  # the plugin choice itself is not used either: every key of the section counts
            self.not_used(f"{prefix}: controller {ptype or '(no plugin type)'} (not modelled; "
                          f"{len(body)} keys)", len(body))

    def read_dwa_like(self, node: Mapping[str, Any], prefix: str, names: Mapping[str, str],
                      dialect: str) -> None:
        """DWAPlannerROS, DWB or TrajectoryPlannerROS parameters via ``names`` -> DWA fields."""
        for raw_key, value in node.items():
            key, path = str(raw_key), f"{prefix}.{raw_key}"
            if isinstance(value, dict):
                if dialect == "DWB" and key[:1].isupper():  # a critic's namespace
                    self.not_used(path + f" ({len(value)} parameters)", len(value))
                else:
                    self.flag_unknown(path + " (section)")
                continue
            target = names.get(key)
            if dialect == "DWA" and target is None and key in _DWA_FIELDS:
                target = key
            if key in ("max_speed_xy", "max_vel_trans", "max_trans_vel"):
                self.trans_limits.append((path, self.number(path, value, name="max_vel_x")))
                continue
            if dialect == "DWB" and key in ("xy_goal_tolerance",) and self.goal_checker_read:
                self.not_used(path + " (the goal checker's tolerance applies)")
                continue
            if dialect == "DWB" and key == "xy_goal_tolerance":
                target = key
            if dialect == "TrajectoryPlannerROS" and key == "min_vel_theta":
                self.not_used(path + " (TrajectoryPlannerROS's signed lower bound, "
                              "not DWA's minimum speed)")
                continue
            if dialect == "TrajectoryPlannerROS" and key in ("path_distance_bias",
                                                             "goal_distance_bias", "occdist_scale"):
                if bool(node.get("meter_scoring", False)):
                    target = key
                else:
                    self.not_used(path + " (per cell without meter_scoring)")
                    continue
            if target is None or target == "acc_lim_trans":
                if target == "acc_lim_trans":
                    self.not_used(path)
                else:
                    self.classify(path, key, value)
                continue
            kind = int if target.endswith("_samples") else float
            self.dwa[target] = self.number(path, value, kind, name=target)

    # -- the document ------------------------------------------------------------------------
    def read_ros1(self, node: Mapping[str, Any], prefix: str) -> None:
        """A ROS 1 namespace (move_base or a file's top level)."""
        local = str(node.get("base_local_planner", "")) or None
        glob = str(node.get("base_global_planner", "")) or None
        present_local = [k for k in _ROS1_LOCAL if isinstance(node.get(k), dict)]
        present_global = [k for k in _ROS1_GLOBAL if isinstance(node.get(k), dict)]
        active_local = _active(local, _ROS1_LOCAL, present_local, "TrajectoryPlannerROS")
        active_global = _active(glob, _ROS1_GLOBAL, present_global, "NavfnROS")
        common: dict[str, Any] = {}
        for raw_key, value in node.items():
            key = str(raw_key)
            path = f"{prefix}.{key}" if prefix else key
            if key == "controller_frequency" and not isinstance(value, dict):
                self.dwa[key] = self.number(path, value)
            elif key in _RECOVERY_FIELDS:
                self.recovery_value(path, key, value)
            elif isinstance(value, dict) and (key in _SECTIONS or key in _OTHER_NODES
                                              or _node_parameters(key, value) is not None):
                self.read_section(key, value, path, active_local, active_global)
            else:
                common[key] = value  # costmap_common parameters, layers, move_base's own keys
        if common:
            self.read_costmap(common, prefix, self.common)

    def read_section(self, key: str, value: Any, path: str, active_local: str | None,
                     active_global: str | None) -> None:
        if key in _OTHER_NODES:
            return
        params = _node_parameters(key, value)
        if params is not None and key not in ("global_costmap", "local_costmap", "planner_server",
                                              "controller_server"):
            return  # another Nav2 node
        body = params if params is not None else value
        if key == "move_base":
            self.read_ros1(body, path)
        elif key in ("global_costmap", "costmap"):
            self.read_costmap(body, path, self.costmap)
        elif key == "local_costmap":
            self.read_local_costmap(body, path)
        elif key == "planner_server":
            self.read_nav2_planner_server(body, path)
        elif key == "controller_server":
            self.read_nav2_controller_server(body, path)
        elif key in _ROS1_LOCAL:
            if key != active_local:
                self.notes.append(f"{path}: not the active local planner ({active_local}), skipped")
            elif key == "DWAPlannerROS":
                self.notes.append(f"local planner: {path} (dwa_local_planner)")
                self.read_dwa_like(body, path, DWA_OLD_NAMES, dialect="DWA")
            else:
                self.notes.append(f"local planner: {path} (base_local_planner)")
                self.read_dwa_like(body, path, TRAJECTORY_PLANNER_NAMES,
                                   dialect="TrajectoryPlannerROS")
        elif key in _ROS1_GLOBAL:
            if key != active_global:
                self.notes.append(f"{path}: not the active global planner ({active_global}), skipped")
            else:
                self.notes.append(f"global planner: {path}")
                self.read_global_planner(body, path,
                                         "navfn" if key == "NavfnROS" else "global_planner")
        else:
            self.flag_unknown(path + " (section)")


def _fmt(v: float | None) -> str:
    if v is None:
        return ""
    return str(int(v)) if float(v).is_integer() else f"{v:g}"


def _name_list(value: Any, default: list[str]) -> list[str]:
    if value is None:
        return default
    if isinstance(value, str):
        return [value]
    if isinstance(value, list) and value:
        return [str(v) for v in value]
    return default


def _active(selector: str | None, table: Mapping[str, str], present: list[str],
            default: str) -> str | None:
    """The section a ROS 1 move_base reads: the selected one, the only one, or move_base's default."""
    if selector:
        for name, full in table.items():
            if selector in (name, full) or selector.endswith("/" + name):
                return name
        return None
    if len(present) == 1:
        return present[0]
    return default if present else None


def _layer_kind(ptype: str) -> str | None:
    if "InflationLayer" in ptype:
        return "inflation"
    if "StaticLayer" in ptype:
        return "static"
    return "sensor" if ptype else None


def _layer_kind_by_name(name: str) -> str | None:
    low = name.lower()
    if "inflat" in low:
        return "inflation"
    if low in ("static_layer", "static", "static_map", "map") or low.startswith("static"):
        return "static"
    if any(h in low for h in _LAYER_HINTS):
        return "sensor"
    return None


def _observation_sources(node: Mapping[str, Any]) -> set[str]:
    value = node.get("observation_sources")
    return set(str(value).split()) if isinstance(value, str) else set()


def _node_parameters(key: str, value: Any) -> dict[str, Any] | None:
    """A Nav2 node's ``ros__parameters`` (also nested ``name: name: ros__parameters``)."""
    if not isinstance(value, dict):
        return None
    if isinstance(value.get("ros__parameters"), dict):
        return value["ros__parameters"]
    inner = value.get(key)
    if isinstance(inner, dict) and isinstance(inner.get("ros__parameters"), dict):
        return inner["ros__parameters"]
    return None


def _suggest(path: str) -> str:
    key = path.split(" ")[0].rsplit(".", 1)[-1]
    names = [n for n in _known_names() if n != key]
    match = difflib.get_close_matches(key, names, n=1, cutoff=0.75)
    return f" (did you mean {match[0]!r}?)" if match else ""


def _short(items: list[str], limit: int = 12) -> str:
    shown = ", ".join(items[:limit])
    return shown + (f", ... ({len(items) - limit} more)" if len(items) > limit else "")


def _assemble(reader: _Reader) -> NavParams:
    """Dataclasses from the collected values (global costmap over common parameters)."""
    costmap = {**reader.common, **reader.costmap}
    dwa = dict(reader.dwa)
    base = NavParams()
    try:
        cm = dataclasses.replace(base.costmap, **costmap)
        if cm.footprint and "robot_radius" in costmap:
            reader.notes.append("footprint given: robot_radius is not used (as costmap_2d)")
        planner = dataclasses.replace(base.planner, **reader.planner)
        d = dataclasses.replace(base.dwa, **dwa)
        recovery = dataclasses.replace(base.recovery, **reader.recovery)
        for path, limit in reader.trans_limits:
            if limit < d.max_vel_x:
                d = dataclasses.replace(d, max_vel_x=limit)
                reader.notes.append(f"{path} {limit:g} m/s limits max_vel_x")
    except ParamsError as exc:
        raise ParamsError(f"{reader.where}: {exc}") from None
    steps = math.ceil(max(abs(d.max_vel_x), abs(d.min_vel_x)) * d.sim_time / d.sim_granularity
                      + d.max_vel_theta * d.sim_time / d.angular_sim_granularity)
    if d.vx_samples * d.vth_samples * steps > MAX_ROLLOUT_POINTS:
        raise ParamsError(f"{reader.where}: vx_samples x vth_samples x trajectory points "
                          f"({d.vx_samples} x {d.vth_samples} x {steps}) exceeds "
                          f"{MAX_ROLLOUT_POINTS:,} per control step; lower the samples or "
                          "sim_time, or raise sim_granularity / angular_sim_granularity")
    if cm.footprint or "footprint_padding" in costmap or "robot_radius" in costmap:
        shape = f"footprint of {len(cm.footprint)} points" if cm.footprint \
            else f"robot_radius {cm.robot_radius:g} m"
        reader.notes.append(f"{shape}, padding {cm.footprint_padding:g} m: inscribed radius "
                            f"{cm.inscribed_radius:.3f} m, circumscribed {cm.circumscribed_radius:.3f} m")
    if not cm.inflation_enabled:
        reader.notes.append("inflation layer disabled (enabled: false): no inflation costs")
    return NavParams(costmap=cm, planner=planner, dwa=d, recovery=recovery,
                     global_planner=reader.global_planner)


def read_params_mapping(data: Mapping[str, Any], where: str = "params", *,
                        strict: bool = False) -> ParamsFile:
    """Read a parsed ROS parameter document (see the module docstring).

    Parameters
    ----------
    data : mapping
        The YAML document.
    where : str
        Name used in messages (the file).
    strict : bool
        Unknown keys are an error (with "did you mean" suggestions) instead of a warning.

    Returns
    -------
    ParamsFile

    Raises
    ------
    ParamsError
        A value of the wrong type or range (naming the key), or, with ``strict``,
        an unknown key.
    """
    reader = _Reader(where)
    if not isinstance(data, Mapping):
        raise ParamsError(f"{where}: expected a YAML mapping of ROS parameters")
    reader.read_ros1(data, "")
    params = _assemble(reader)
    unknown = [u + _suggest(u) for u in reader.unknown]
    if strict and unknown:
        raise ParamsError(f"{where}: unknown parameter{'s' if len(unknown) > 1 else ''} "
                          f"{_short(unknown)} (--strict-params; without it they are ignored with a "
                          "warning, as ROS ignores undeclared parameters)")
    warnings: list[str] = []
    parts = []
    if unknown:
        parts.append(f"unknown to the ROS components read: {_short(unknown)}")
    if reader.unused:
        parts.append(f"ROS parameters mapcal does not model: {_short(reader.unused)}")
    if parts:
        n = len(unknown) + reader.unused_keys
        warnings.append(f"{where}: {n} key{'s' if n != 1 else ''} not used; " + "; ".join(parts))
    radii = inflation_warning(params.costmap)
    if radii is not None:
        warnings.append(f"{where}: {radii}")
    return ParamsFile(params=params, warnings=tuple(warnings), notes=tuple(reader.notes),
                      unknown=tuple(reader.unknown))


def nav_params_from_mapping(data: Mapping[str, Any], where: str = "params") -> NavParams:
    """:func:`read_params_mapping` without the report: just the :class:`NavParams`."""
    return read_params_mapping(data, where).params


def read_nav_params(path: str | os.PathLike[str], *, strict: bool = False) -> ParamsFile:
    """Read a ROS 1 / Nav2 navigation parameter YAML (see the module docstring).

    Parameters
    ----------
    path : path-like
        The YAML file; absent parameters keep the TurtleBot3 Burger / ROS defaults.
    strict : bool
        ``--strict-params``: unknown keys are errors.

    Returns
    -------
    ParamsFile
        The parameters, the one warning listing keys not used, and notes.

    Raises
    ------
    ParamsError
        Unreadable or malformed file, a value of the wrong type or range (the
        message names the file, key and value), or an unknown key with ``strict``.
    """
    p = Path(path)
    try:
        data = load_yaml_mapping(p, what="--params file")
    except ParamsError:
        raise
    except InputError as exc:
        raise ParamsError(str(exc)) from None
    return read_params_mapping(data, where=f"--params {p}", strict=strict)


def load_nav_params(path: str | os.PathLike[str], *, strict: bool = False) -> NavParams:
    """:func:`read_nav_params`, returning only the :class:`NavParams`."""
    return read_nav_params(path, strict=strict).params


def ranges_help() -> str:
    """The allowed ranges of :data:`RANGES`, one line for ``--help``."""
    return ", ".join(f"{k} {_fmt(lo)}..{_fmt(hi)}" for k, (lo, hi) in RANGES.items())


#: Where mapcal's defaults differ from an upstream dialect's, and why (``route --help``, docs).
DEFAULT_DIFFERENCES = (
    ("ROS 1 navfn", "default_tolerance", "0.0", "0.5",
     "Nav2 NavFn's default; a label drawn on furniture still gets a route (the move is reported)"),
    ("ROS 1 global_planner", "cost_factor", "3.0", "0.8 (3.0 when the file selects GlobalPlanner)",
     "navfn's COST_FACTOR: costs spread over 50..251 instead of saturating beyond cost 68"),
    ("ROS 1 global_planner / Nav2 NavFn", "use_dijkstra / use_astar", "true / false",
     "--planner, else the file's choice (use_astar: true -> astar)", "one switch for both"),
    ("Nav2 costmap (code)", "track_unknown_space", "false", "true",
     "nav2_bringup's files set true for the global costmap; unknown stays unknown, not free"),
    ("ROS 1 / Nav2 costmap", "robot_radius", "0.46 / 0.1", "0.105", "TurtleBot3 Burger"),
    ("ROS 1 / Nav2 circular footprint", "inscribed radius", "16-gon, 0.1127 for 0.105 + 0.01",
     "exact circle, 0.115", "a few more cells inscribed: the safe side"),
    ("dwa_local_planner", "path_distance_bias / goal_distance_bias / occdist_scale",
     "0.6 / 0.8 / 0.01", "32 / 20 / 0.02", "TurtleBot3's DWA file; noetic scaling"),
    ("dwa_local_planner", "vx_samples / vth_samples", "3 / 20", "20 / 40", "TurtleBot3's DWA file"),
)


def defaults_help() -> str:
    """:data:`DEFAULT_DIFFERENCES` as text for ``--help`` and the docs."""
    import textwrap

    lines = ["defaults that differ from upstream (dialect: key upstream -> mapcal; why):"]
    for dialect, key, upstream, ours, why in DEFAULT_DIFFERENCES:
        lines.append(textwrap.fill(f"{dialect}: {key} {upstream} -> {ours}; {why}", width=88,
                                   initial_indent="  ", subsequent_indent="    "))
    return "\n".join(lines)
