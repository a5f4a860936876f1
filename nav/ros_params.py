"""ROS navigation parameter files -> :class:`NavParams`.

Reads costmap_2d (common / global costmap, inflation and static layers),
navfn / global_planner and DWAPlannerROS parameters as ROS 1 ``move_base``
YAML or Nav2 ``ros__parameters`` files. Namespaces are walked recursively:
``move_base``, ``global_costmap``, ``inflation_layer``, ``DWAPlannerROS``,
``planner_server`` ... are transparent. Parameter names are ROS's; a few ROS
aliases are accepted (``default_tolerance`` -> ``tolerance``,
``vtheta_samples`` -> ``vth_samples``, ``max_rot_vel`` -> ``max_vel_theta``,
``min_rot_vel`` -> ``min_vel_theta``, ``inflation_layer.enabled``).
Costmap keys under ``local_costmap`` are ignored except its ``width`` (the DWA
local window); ``footprint`` polygons are accepted but not used (the robot
is the disc of ``robot_radius``); ROS keys that do not change planning (frames, rates, plugin
lists, footprint topics, ...) are accepted and ignored; sections of other
nodes (amcl, bt_navigator, ...) are skipped. Any other key, or a value of the
wrong type or range, raises :class:`~mapcal.errors.ParamsError` naming the
file, the key path and the value.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mapcal.errors import InputError, ParamsError
from mapcal.imageio import load_yaml_mapping
from mapcal.nav.costmap import InflationParams
from mapcal.nav.dijkstra import NavfnParams
from mapcal.nav.dwa import DWAParams
from mapcal.nav.recovery import RecoveryParams, behavior_name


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
    """

    costmap: InflationParams = field(default_factory=InflationParams)
    planner: NavfnParams = field(default_factory=NavfnParams)
    dwa: DWAParams = field(default_factory=DWAParams.turtlebot3_burger)
    recovery: RecoveryParams = field(default_factory=RecoveryParams)


_COMPONENTS = {"costmap": InflationParams, "planner": NavfnParams, "dwa": DWAParams,
               "recovery": RecoveryParams}
_ALIASES = {"default_tolerance": ("planner", "tolerance"),
            "vtheta_samples": ("dwa", "vth_samples"),
            "max_rot_vel": ("dwa", "max_vel_theta"),
            "min_rot_vel": ("dwa", "min_vel_theta")}
_TRANSPARENT = {
    "move_base", "costmap_common", "common", "global_costmap", "local_costmap", "costmap",
    "inflation_layer", "inflater_layer", "inflation", "static_layer", "static_map",
    "obstacle_layer", "obstacles_layer", "voxel_layer", "NavfnROS", "navfn", "GlobalPlanner",
    "global_planner", "DWAPlannerROS", "dwa_local_planner", "TrajectoryPlannerROS",
    "planner_server", "controller_server", "GridBased", "FollowPath", "ros__parameters",
    "general_goal_checker", "goal_checker", "progress_checker",
}
_SKIPPED = {
    "amcl", "bt_navigator", "bt_navigator_navigate_through_poses_rclcpp_node",
    "bt_navigator_navigate_to_pose_rclcpp_node", "map_server", "map_saver", "behavior_server",
    "recoveries_server", "smoother_server", "waypoint_follower", "velocity_smoother",
    "collision_monitor", "docking_server", "route_server", "lifecycle_manager",
    "robot_state_publisher", "controller_server_rclcpp_node",
    "planner_server_rclcpp_node", "local_costmap_client", "global_costmap_client",
    "local_costmap_rclcpp_node", "global_costmap_rclcpp_node", "observation_sources", "scan",
    "FollowPath.critics", "critics", "loopback_simulator", "opennav_docking",
    "conservative_reset", "aggressive_reset", "rotate_recovery", "clear_costmap_recovery",
}
_IGNORED = {
    "plugins", "plugin", "plugin_names", "plugin_types", "enabled", "global_frame",
    "robot_base_frame", "update_frequency", "publish_frequency", "transform_tolerance",
    "rolling_window", "static_map", "always_send_full_costmap", "width", "height", "resolution",
    "origin_x", "origin_y", "footprint", "footprint_topic", "map_topic", "map_subscribe_transient_local",
    "subscribe_to_updates", "first_map_only", "use_maximum", "trinary_costmap",
    "unknown_cost_value", "use_sim_time", "max_obstacle_height", "obstacle_range",
    "raytrace_range", "obstacle_max_range", "raytrace_max_range", "combination_method",
    "inflate_around_unknown", "visualize_potential", "planner_window_x", "planner_window_y",
    "use_astar", "use_dijkstra", "use_quadratic", "use_grid_path", "old_navfn_behavior",
    "outline_map", "publish_potential", "orientation_mode", "orientation_window_size",
    "publish_scale", "use_final_approach_orientation", "max_cycles_factor", "expected_planner_frequency",
    "planner_plugins", "controller_plugins", "goal_checker_plugins", "goal_checker_plugin",
    "progress_checker_plugin", "progress_checker_plugins", "controller_frequency_tolerance",
    "min_x_velocity_threshold", "min_y_velocity_threshold", "min_theta_velocity_threshold",
    "failure_tolerance", "max_vel_trans", "min_vel_y", "max_vel_y", "acc_lim_y", "acc_lim_trans",
    "vy_samples", "twirling_scale", "stop_time_buffer", "scaling_speed", "max_scaling_factor",
    "prune_plan", "use_dwa", "latch_xy_goal_tolerance", "holonomic_robot", "meter_scoring",
    "publish_cost_grid_pc", "publish_traj_pc", "global_plan_overwrite_orientation",
    "restore_defaults", "planner_frequency", "conservative_reset_dist", "clearing_rotation_allowed",
    "shutdown_costmaps", "max_planning_retries", "base_global_planner",
    "base_local_planner", "footprint_padding_topic", "lethal_cost_threshold_topic",
    "stateful", "debug_trajectory_details", "short_circuit_trajectory_evaluation",
    "map_type", "z_voxels", "z_resolution", "origin_z", "unknown_threshold", "mark_threshold",
    "publish_voxel_map", "footprint_clearing_enabled", "clearing", "marking", "sensor_frame",
    "data_type", "topic", "cost_lut_precision", "num_threads", "custom_inscribed_radius",
}


def _bad(where: str, msg: str) -> ParamsError:
    return ParamsError(f"{where}: {msg}")


def _coerce(where: str, key: str, value: Any, kind: type) -> Any:
    """Check a YAML value against a dataclass field's type."""
    if kind is bool:
        if isinstance(value, bool):
            return value
        if value in (0, 1) and isinstance(value, int):
            return bool(value)
        raise _bad(where, f"parameter {key!r} must be true or false, got {value!r}")
    if kind is tuple:  # recovery_behaviors: names or move_base {name, type} entries
        if not isinstance(value, list):
            raise _bad(where, f"parameter {key!r} must be a list, got {value!r}")
        try:
            return tuple(behavior_name(v) for v in value)
        except ParamsError as exc:
            raise _bad(where, f"parameter {key!r}: {exc}") from None
    if kind is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        if isinstance(value, float) and value.is_integer():
            return int(value)
        raise _bad(where, f"parameter {key!r} must be an integer, got {value!r}")
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    raise _bad(where, f"parameter {key!r} must be a number, got {value!r}")


def _field_types() -> dict[str, tuple[str, type]]:
    types: dict[str, tuple[str, type]] = {}
    for comp, cls in _COMPONENTS.items():
        hints = {"bool": bool, "int": int, "float": float, "tuple[str, ...]": tuple}
        for f in dataclasses.fields(cls):
            types[f.name] = (comp, hints[str(f.type)] if isinstance(f.type, str) else f.type)
    return types


def _walk(node: dict[str, Any], prefix: tuple[str, ...], where: str,
          out: dict[str, dict[str, Any]], types: dict[str, tuple[str, type]]) -> None:
    for raw_key, value in node.items():
        key = str(raw_key)
        path = ".".join((*prefix, key))
        if isinstance(value, dict):
            if key in _SKIPPED:
                continue
            if key in _TRANSPARENT or key.endswith("_layer") or key.endswith("_checker"):
                _walk(value, (*prefix, key), where, out, types)
                continue
            raise _bad(where, f"unknown section {path!r}; expected ROS costmap / planner / "
                              "DWAPlannerROS namespaces such as move_base, global_costmap, "
                              "inflation_layer, DWAPlannerROS, ros__parameters")
        in_local = "local_costmap" in prefix
        if key == "width" and in_local:
            out["dwa"]["local_costmap_width"] = _coerce(where, path, value, float)
            continue
        comp, name = _ALIASES.get(key, (None, key))
        if comp is None and key in types:
            comp = types[key][0]
        if comp is None:
            if key in _IGNORED or key in _SKIPPED:
                continue
            raise _bad(where, f"unknown parameter {path!r} = {value!r}; see `mapcal route --help` "
                              "for the costmap, planner and DWAPlannerROS parameters read")
        if comp == "costmap" and in_local:
            continue
        out[comp][name] = _coerce(where, path, value, types[name][1])


def nav_params_from_mapping(data: dict[str, Any], where: str = "params") -> NavParams:
    """Build :class:`NavParams` from a parsed ROS parameter mapping (see the module docstring).

    Parameters
    ----------
    data : dict
        The YAML document.
    where : str
        Name used in error messages (the file).

    Returns
    -------
    NavParams
    """
    out: dict[str, dict[str, Any]] = {c: {} for c in _COMPONENTS}
    _walk(data, (), where, out, _field_types())
    base = NavParams()
    try:
        parts = {c: dataclasses.replace(getattr(base, c), **out[c]) for c in _COMPONENTS}
    except ParamsError as exc:
        raise _bad(where, str(exc)) from None
    return NavParams(**parts)


def load_nav_params(path: str | os.PathLike[str]) -> NavParams:
    """Read a ROS costmap / global_planner / DWAPlannerROS YAML into :class:`NavParams`.

    Parameters
    ----------
    path : path-like
        The YAML file (ROS 1 or Nav2 layout); absent parameters keep the
        TurtleBot3 Burger / ROS defaults.

    Returns
    -------
    NavParams

    Raises
    ------
    ParamsError
        Unreadable or malformed file, unknown key, or a value of the wrong type
        or range (the message names the file, key and value).
    """
    p = Path(path)
    try:
        data = load_yaml_mapping(p, what="--params file")
    except ParamsError:
        raise
    except InputError as exc:
        raise ParamsError(str(exc)) from None
    return nav_params_from_mapping(data, where=f"--params {p}")
