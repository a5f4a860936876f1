"""Differential-drive robot driving a global plan with the DWA planner.

At every control period (``1 / controller_frequency``) the robot takes the
plan points inside the local window ahead of its progress point, asks
:func:`mapcal.nav.dwa.dwa_step` for a command and executes it exactly (constant-arc
motion). As Nav2's RotationShimController, it first turns in place when the
plan ahead is more than ``angular_dist_threshold`` off its heading; after
``STALL_S`` seconds without progress it does the same (a rotate recovery).
Unlike Nav2, the point it turns to is the plan point ``forward_sampling_distance``
ahead only when the robot could drive straight to it; where the plan bends
round an obstacle it is the last plan point before that one the robot can
reach in a straight line (:func:`_shim_heading`). Within ``xy_goal_tolerance``
of the goal it stops and rotates in place to the goal heading (as ROS's
LatchedStopRotateController). Collisions are checked against the map's
occupied cells after every step.

Clearance and collision use costmap_2d's obstacle model: an occupied cell is
an obstacle point at its centre, and the robot (a disc of ``robot_radius``)
collides when its centre is closer than ``robot_radius`` to one of them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mapcal.nav.costmap import LETHAL_OBSTACLE, Costmap
from mapcal.nav.dwa import DWAParams, LocalGrid, dwa_step, legal_cells, path_fields
from mapcal.nav.path import densify

#: Seconds without 5 cm of progress after which the robot turns in place to the plan ahead
#: (move_base's rotate recovery); the DWA then takes over again.
STALL_S = 3.0


@dataclass(frozen=True)
class SimulationResult:
    """Outcome of a simulated run.

    Attributes
    ----------
    arrived : bool
        Within both goal tolerances and stopped before the time limit.
    final_error_m : float
        Distance from the final position to the goal, m.
    final_yaw_error : float
        Absolute heading error at the end, rad (0 when the goal has no heading).
    time_s : float
        Simulated time, s.
    min_clearance_m : float
        Smallest distance from the robot's edge to an occupied cell centre, m
        (negative = overlap; capped at the local window size).
    collisions : int
        Number of times the robot entered a collision.
    trajectory : ndarray of shape (N, 3)
        (x, y, yaw) at every control step, map frame.
    reason : str
        Why the run ended ("arrived", "timeout", "stuck: ...").
    """

    arrived: bool
    final_error_m: float
    final_yaw_error: float
    time_s: float
    min_clearance_m: float
    collisions: int
    trajectory: np.ndarray
    reason: str = ""


def wrap_angle(a: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def clearance(xy: np.ndarray, costmap: Costmap, reach: float) -> float:
    """Distance (m) from a position to the nearest occupied cell centre within ``reach`` metres.

    Returns ``reach`` when no occupied cell is that close.
    """
    res = costmap.resolution
    h, w = costmap.shape
    c = (xy[0] - costmap.origin[0]) / res
    r = (xy[1] - costmap.origin[1]) / res
    k = int(math.ceil(reach / res)) + 1
    r0, r1 = max(0, int(r) - k), min(h, int(r) + k + 1)
    c0, c1 = max(0, int(c) - k), min(w, int(c) + k + 1)
    if r0 >= r1 or c0 >= c1:
        return reach
    rows, cols = np.nonzero(costmap.costs[r0:r1, c0:c1] == LETHAL_OBSTACLE)
    if len(rows) == 0:
        return reach
    d = np.hypot((rows + r0 + 0.5) - r, (cols + c0 + 0.5) - c) * res
    return float(min(reach, d.min()))


def _advance(pose: np.ndarray, v: float, w: float, dt: float) -> np.ndarray:
    """Exact constant-arc motion of a differential-drive robot over dt seconds."""
    x, y, th = pose
    if abs(w) < 1e-9:
        return np.array([x + v * dt * math.cos(th), y + v * dt * math.sin(th), th])
    th1 = th + w * dt
    return np.array([x + v / w * (math.sin(th1) - math.sin(th)),
                     y - v / w * (math.cos(th1) - math.cos(th)), wrap_angle(th1)])


def _local_path(plan: np.ndarray, progress: int, pose: np.ndarray,
                half_width: float) -> tuple[np.ndarray, int]:
    """Plan points from the progress point while inside the local window; new progress index.

    The local goal (last returned point) has plan index ``progress + len(points) - 1``.
    """
    look = plan[progress:progress + 400]
    d = np.hypot(look[:, 0] - pose[0], look[:, 1] - pose[1])
    progress = progress + int(np.argmin(d))
    ahead = plan[progress:progress + int(4 * half_width / 0.01) + 2]
    inside = (np.abs(ahead[:, 0] - pose[0]) <= half_width) & (np.abs(ahead[:, 1] - pose[1]) <= half_width)
    stop = int(np.argmin(inside)) if not inside.all() else len(ahead)
    return ahead[:max(1, stop)], progress


def _stop_rotate(vel: tuple[float, float], yaw_err: float | None,
                 params: DWAParams) -> tuple[float, float, bool]:
    """LatchedStopRotate: slow down, then turn in place to the goal heading. Returns (v, w, done)."""
    dt = params.sim_period
    v, w = vel
    if abs(v) > 1e-3:
        return math.copysign(max(0.0, abs(v) - params.acc_lim_x * dt), v), \
            math.copysign(max(0.0, abs(w) - params.acc_lim_theta * dt), w), False
    if yaw_err is None or abs(yaw_err) <= params.yaw_goal_tolerance:
        done = abs(w) <= params.theta_stopped_vel
        return 0.0, math.copysign(max(0.0, abs(w) - params.acc_lim_theta * dt), w), done
    target = min(params.max_vel_theta, max(params.min_vel_theta, abs(yaw_err)))
    target = min(target, math.sqrt(2.0 * params.acc_lim_theta * abs(yaw_err)),
                 abs(w) + params.acc_lim_theta * dt)
    return 0.0, math.copysign(target, yaw_err), False


def _shim_heading(path: np.ndarray, grid: LocalGrid, progress: int, pose: np.ndarray,
                  params: DWAParams) -> float:
    """Heading error (rad) to the plan point ``forward_sampling_distance`` ahead of the progress point.

    Of the plan points from the progress point to that one, the last of the
    leading run the robot can drive to in a straight line (every cell on the
    segment but the robot's own legal for the local planner,
    :func:`mapcal.nav.dwa.legal_cells`, sampled at a quarter cell); the point itself
    when not even the first can be reached so. Where the plan bends round an
    obstacle the point ahead lies behind it, and facing it would face the
    robot into the obstacle, which is also where the DWA's forward-point
    critics pull it: a rotate recovery to that point cannot free a robot the
    DWA has stalled there.
    """
    path_s = grid.path_s
    if path_s is None:
        raise ValueError("the rotation shim needs the plan's arc lengths: build the LocalGrid with path_s")
    target = min(int(np.searchsorted(path_s, path_s[progress] + params.forward_sampling_distance)),
                 len(path) - 1)
    ahead = path[progress:target + 1]
    rel = ahead - pose[None, :2]
    n = max(2, int(math.ceil(float(np.hypot(rel[:, 0], rel[:, 1]).max()) / (0.25 * grid.resolution))) + 1)
    frac = np.linspace(0.0, 1.0, n)
    pts = (pose[None, None, :2] + rel[:, None, :] * frac[None, :, None]).reshape(-1, 2)
    own = np.all(np.floor((pts - np.asarray(grid.origin[:2])) / grid.resolution)
                 == np.floor((pose[:2] - np.asarray(grid.origin[:2])) / grid.resolution), axis=1)
    ok = (legal_cells(pts, grid) | own).reshape(len(ahead), n).all(axis=1)
    run = int(np.argmin(ok)) if not ok.all() else len(ok)  # length of the leading visible run
    tx, ty = ahead[run - 1] if run else ahead[-1]
    return wrap_angle(math.atan2(ty - pose[1], tx - pose[0]) - pose[2])


def _turn(err: float, w_now: float, w_max: float, params: DWAParams) -> float:
    """In-place turn rate towards a heading error within acceleration limits (stops on target)."""
    dt = params.sim_period
    target = min(w_max, max(params.min_vel_theta, abs(err)), math.sqrt(2.0 * params.acc_lim_theta * abs(err)))
    current = w_now if math.copysign(1.0, w_now) == math.copysign(1.0, err) else -abs(w_now)
    rate = min(target, abs(current) + params.acc_lim_theta * dt) if current >= 0 or err >= 0 else target
    return math.copysign(min(target, max(0.0, rate)), err)


@dataclass
class _Controller:
    """Controller memory between control periods (local to one :func:`simulate` call)."""

    progress: int = 0
    lock: int = 0  # oscillation critic: +1 / -1 forbids in-place turns of the other sign
    lock_pose: np.ndarray | None = None
    last_rot: int = 0
    rotating: bool = False  # rotation shim engaged
    moved_at: float = 0.0
    moved_from: np.ndarray | None = None
    no_valid: float = 0.0  # seconds without a legal DWA trajectory


def _update_oscillation(c: _Controller, pose: np.ndarray, v: float, w: float, p: DWAParams) -> None:
    """Lock the rotation sense after an in-place direction flip until the robot moved or turned enough."""
    rot = int(np.sign(w)) if abs(v) < p.trans_stopped_vel and abs(w) > 1e-6 else 0
    if rot and c.last_rot and rot != c.last_rot:
        c.lock, c.lock_pose = rot, pose.copy()
    if rot:
        c.last_rot = rot
    held = c.lock_pose
    if c.lock and held is not None and (np.hypot(*(pose[:2] - held[:2])) > p.oscillation_reset_dist
                                        or abs(wrap_angle(pose[2] - held[2])) > p.oscillation_reset_angle):
        c.lock = 0


def _follow(c: _Controller, pose: np.ndarray, vel: tuple[float, float], t: float, path: np.ndarray,
            grid: LocalGrid, dist_goal: float, p: DWAParams) -> tuple[float, float]:
    """One control period away from the goal: rotation shim / recovery, else DWA."""
    dt = p.sim_period
    local, c.progress = _local_path(path, c.progress, pose, 0.5 * p.local_costmap_width)
    if np.hypot(*(pose[:2] - c.moved_from)) > 0.05:
        c.moved_at, c.moved_from = t, pose[:2].copy()
    stalled = t - c.moved_at > STALL_S
    if stalled:
        c.moved_at = t  # rotate recovery: turn to the plan ahead, then hand back to DWA
    if p.angular_dist_threshold > 0:
        err = _shim_heading(path, grid, c.progress, pose, p)
        if abs(err) > p.angular_dist_threshold or stalled:
            c.rotating = True
        elif abs(err) < 0.5 * p.yaw_goal_tolerance + 0.05:
            c.rotating = False
        if c.rotating:
            if abs(vel[0]) >= 1e-3:  # brake before turning in place
                return max(0.0, vel[0] - p.acc_lim_x * dt), 0.0
            return 0.0, _turn(err, vel[1], p.rotate_to_heading_angular_vel, p)
    res = dwa_step(pose, vel, grid, local, p, rotation_lock=c.lock,
                   use_alignment=dist_goal > p.forward_point_distance,
                   goal_index=c.progress + len(local) - 1)
    v, w = res.v, res.w
    if res.n_valid == 0:  # no legal trajectory: turn in place towards the local goal
        c.no_valid += dt
        heading = math.atan2(local[-1, 1] - pose[1], local[-1, 0] - pose[0])
        v, w = 0.0, math.copysign(min(p.max_vel_theta, abs(vel[1]) + p.acc_lim_theta * dt),
                                  wrap_angle(heading - pose[2]) or 1.0)
    else:
        c.no_valid = 0.0
    _update_oscillation(c, pose, v, w, p)
    return v, w


def simulate(plan: np.ndarray, start: tuple[float, float, float], goal_xy: tuple[float, float],
             goal_yaw: float | None, costmap: Costmap, params: DWAParams | None = None, *,
             allow_unknown: bool = False, max_time: float | None = None) -> SimulationResult:
    """Drive a differential-drive robot along a global plan with DWA until the goal.

    Parameters
    ----------
    plan : ndarray of shape (K, 2) or (K, 3)
        Global plan in the map frame (m); densified to 1/4 cell internally.
    start : (x, y, yaw)
        Initial pose, map frame (m, rad).
    goal_xy : (x, y)
        Goal position, m.
    goal_yaw : float or None
        Goal heading (rad); None = any heading.
    costmap : Costmap
        The inflated costmap (the same the plan was made on).
    params : DWAParams, optional
    allow_unknown : bool
        Whether the local planner may drive through unknown cells.
    max_time : float, optional
        Time limit, s (default ``30 + 3 * plan length / max_vel_x``).

    Returns
    -------
    SimulationResult
    """
    p = params or DWAParams()
    dt = p.sim_period
    path = densify(np.asarray(plan, dtype=float)[:, :2], costmap.resolution / 4.0)
    pindex, ps = path_fields(costmap.shape, path, costmap.resolution, costmap.origin)
    limit = max_time if max_time is not None else 30.0 + 3.0 * float(ps[-1]) / p.max_vel_x
    grid = LocalGrid(costmap.costs, costmap.resolution, costmap.origin, allow_unknown,
                     path_xy=path, path_index=pindex, path_s=ps)
    radius = costmap.params.robot_radius
    reach = radius + 0.5
    goal = np.asarray(goal_xy, dtype=float)
    pose = np.asarray(start, dtype=float).copy()
    ctl = _Controller(lock_pose=pose.copy(), moved_from=pose[:2].copy())
    vel, t, latched, reason = (0.0, 0.0), 0.0, False, "timeout"
    traj = [pose.copy()]
    min_clear, collisions, in_collision = reach - radius, 0, False
    while t < limit:
        dist_goal = float(np.hypot(*(goal - pose[:2])))
        latched = latched or dist_goal <= p.xy_goal_tolerance
        if latched:
            yaw_err = None if goal_yaw is None else wrap_angle(goal_yaw - pose[2])
            v, w, done = _stop_rotate(vel, yaw_err, p)
            if done:
                reason = "arrived"
                break
        else:
            v, w = _follow(ctl, pose, vel, t, path, grid, dist_goal, p)
            if ctl.no_valid > 10.0:
                reason = "stuck: no valid DWA trajectory for 10 s"
                break
        pose = _advance(pose, v, w, dt)
        vel, t = (v, w), t + dt
        traj.append(pose.copy())
        clear = clearance(pose[:2], costmap, reach) - radius
        min_clear = min(min_clear, clear)
        collisions += int(clear < 0 and not in_collision)
        in_collision = clear < 0
    final_err = float(np.hypot(*(goal - pose[:2])))
    if reason == "timeout":
        reason = f"timeout after {t:.0f} s: " + _where(pose, final_err, costmap)
    yaw_error = 0.0 if goal_yaw is None else abs(wrap_angle(goal_yaw - pose[2]))
    return SimulationResult(arrived=reason == "arrived", final_error_m=final_err,
                            final_yaw_error=yaw_error, time_s=round(t, 6),
                            min_clearance_m=float(min_clear), collisions=collisions,
                            trajectory=np.asarray(traj), reason=reason)


def _where(pose: np.ndarray, final_err: float, costmap: Costmap) -> str:
    """Where a run stalled, for failure reasons."""
    cell = np.floor((pose[:2] - np.asarray(costmap.origin[:2])) / costmap.resolution).astype(int)
    here = int(costmap.costs[min(max(cell[1], 0), costmap.shape[0] - 1),
                             min(max(cell[0], 0), costmap.shape[1] - 1)])
    return (f"stalled at ({pose[0]:.2f}, {pose[1]:.2f}), {final_err:.2f} m from the goal, "
            f"costmap cost {here} there")
