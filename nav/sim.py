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

Where the plan turns back within twice ``forward_point_distance`` ahead of the
progress point (a U-turn round a wall tip tighter than the robot's "nose"),
the DWA is run without its forward-point critics (alignment and goal front,
:func:`mapcal.nav.dwa.plan_turns_back`): there the heading that brings the
nose closest to the plan faces across the inside of the turn, and turning in
place towards it outscored every arc that follows the turn, so the robot stood
turning at the tip until a recovery fired, and the recoveries could not free it.

Above the controller sits move_base's / Nav2's supervision
(:mod:`mapcal.nav.recovery`): when progress stops (``oscillation_timeout``),
the local planner has no valid command (``controller_patience``) or no plan
exists from the pose (``planner_patience``), the next of ``recovery_behaviors``
(clear_costmap, spin, backup, wait) runs and the robot replans from where it
stands; every recovery is recorded in :attr:`SimulationResult.recoveries`.

Clearance and collision use costmap_2d's obstacle model: an occupied cell is
an obstacle point at its centre, and the robot (a disc of ``robot_radius``, or
of a footprint polygon's inscribed radius) collides when its centre is closer
than that radius to one of them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from mapcal.gridmap import map_to_cell
from mapcal.nav.costmap import LETHAL_OBSTACLE, Costmap, describe_cost
from mapcal.nav.dwa import DWAParams, LocalGrid, dwa_step, legal_cells, path_fields, plan_turns_back
from mapcal.nav.path import densify
from mapcal.nav.recovery import Behavior, RecoveryEvent, RecoveryParams, blocked_passage, start_behavior
from mapcal.progress import ProgressFn, report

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
        Smallest distance from the robot's edge to an occupied cell centre over
        the run, start pose included, m (negative = overlap; capped at the local
        window size, 0.5 m: no occupied cell within 0.5 m of the robot's edge).
    collisions : int
        Number of times the robot entered a collision.
    trajectory : ndarray of shape (N, 3)
        (x, y, yaw) at every control step, map frame.
    reason : str
        Why the run ended ("arrived", "timeout ...", "aborted: ...").
    recoveries : tuple of RecoveryEvent
        The recovery behaviours that ran, in order (empty when none fired).
    replans : int
        Global plans made from the robot's pose during the run (after recoveries).
    blocked_passages : tuple of (x, y)
        Centres (map frame, m) of the narrow passages the robot failed to pass and
        that later plans kept out of (:func:`mapcal.nav.recovery.blocked_passage`).
    """

    arrived: bool
    final_error_m: float
    final_yaw_error: float
    time_s: float
    min_clearance_m: float
    collisions: int
    trajectory: np.ndarray
    reason: str = ""
    recoveries: tuple[RecoveryEvent, ...] = ()
    replans: int = 0
    blocked_passages: tuple[tuple[float, float], ...] = ()

    def outcome(self, with_time: bool = False) -> str:
        """The run in words, collisions said plainly: ``"arrived, no collisions"``,
        ``"arrived but COLLIDED 15 times (the robot overlapped an obstacle)"``, ``"did NOT
        arrive (timeout ...), no collisions"``; ``with_time`` adds ``" in 53.9 s"`` after
        the state.

        A run that collided is not a clean arrival even when it ended within the goal
        tolerances (``arrived`` only says that).
        """
        state = "arrived" if self.arrived else f"did NOT arrive ({self.reason or 'stopped'})"
        if with_time:
            state += f" in {self.time_s:.1f} s"
        if self.collisions <= 0:
            return f"{state}, no collisions"
        times = "once" if self.collisions == 1 else f"{self.collisions} times"
        return f"{state} but COLLIDED {times} (the robot overlapped an obstacle)"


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
    own = np.all(map_to_cell(pts, grid.resolution, grid.origin)
                 == map_to_cell(pose[:2], grid.resolution, grid.origin), axis=1)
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
    nose = grid.path_s is None or not plan_turns_back(
        path, grid.path_s, c.progress, 2.0 * p.forward_point_distance, grid.resolution)
    res = dwa_step(pose, vel, grid, local, p, rotation_lock=c.lock,
                   use_alignment=nose and dist_goal > p.forward_point_distance,
                   goal_index=c.progress + len(local) - 1, use_goal_front=nose)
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


#: ``replan(pose, blocked) -> plan``: a new global plan (K, 2) from a pose to the goal, or None
#: when none exists; ``blocked`` (bool (H, W) or None) are cells the plan must keep out of.
ReplanFn = Callable[[np.ndarray, "np.ndarray | None"], "np.ndarray | None"]


@dataclass
class _Run:
    """State of one :func:`simulate` call that replans and recovers."""

    path: np.ndarray
    grid: LocalGrid
    ctl: _Controller
    osc_pose: np.ndarray
    osc_time: float = 0.0
    plan_failed_since: float | None = None
    recovery_index: int = 0
    behavior: Behavior | None = None
    events: list[RecoveryEvent] = field(default_factory=list)
    replans: int = 0
    extra_time: float = 0.0
    limit: float = 0.0  # time limit of the current plan, s (before extra_time)
    fixed_limit: bool = False  # simulate(max_time=...): new plans do not extend it
    blocked: np.ndarray | None = None  # cells closed after failed passages (planner and DWA)
    blocked_at: list[tuple[float, float]] = field(default_factory=list)


def _time_limit(path_s: np.ndarray, p: DWAParams) -> float:
    """Seconds a plan may take: 30 s plus three times its length at full speed."""
    return 30.0 + 3.0 * float(path_s[-1]) / p.max_vel_x


def _new_plan(run: _Run, plan: np.ndarray, costmap: Costmap, allow_unknown: bool,
              pose: np.ndarray, t: float, p: DWAParams) -> None:
    """Drive along a new global plan from the current pose (controller memory reset).

    The run's time limit grows when the new plan needs more time than is left
    (a detour round a passage the robot could not pass).
    """
    run.path = densify(np.asarray(plan, dtype=float)[:, :2], costmap.resolution / 4.0)
    pindex, ps = path_fields(costmap.shape, run.path, costmap.resolution, costmap.origin)
    costs = costmap.costs
    if run.blocked is not None:
        costs = costs.copy()
        costs[run.blocked] = LETHAL_OBSTACLE
    run.grid = LocalGrid(costs, costmap.resolution, costmap.origin, allow_unknown,
                         path_xy=run.path, path_index=pindex, path_s=ps)
    run.ctl = _Controller(lock_pose=pose.copy(), moved_from=pose[:2].copy(), moved_at=t)
    if not run.fixed_limit:
        run.limit = max(run.limit, t + _time_limit(ps, p))


def _replan(run: _Run, replan: ReplanFn | None, costmap: Costmap, allow_unknown: bool,
            pose: np.ndarray, t: float, p: DWAParams) -> bool:
    """Replan from the current pose (move_base's PLANNING state); False when no plan exists.

    With closed passages (``run.blocked``) the plan keeps out of them; when
    that leaves no plan, they are opened again and the plan may use them.
    """
    if replan is None:
        run.ctl = _Controller(lock_pose=pose.copy(), moved_from=pose[:2].copy(), moved_at=t,
                              progress=run.ctl.progress)
        return True
    plan = replan(pose, run.blocked)
    if (plan is None or len(plan) < 2) and run.blocked is not None:
        run.blocked = None  # the closed passages were the only way: try them again
        plan = replan(pose, None)
    if plan is None or len(plan) < 2:
        return False
    run.replans += 1
    _new_plan(run, plan, costmap, allow_unknown, pose, t, p)
    return True


def _close_failed_passage(run: _Run, pose: np.ndarray, costmap: Costmap,
                          oscillation_distance: float) -> None:
    """After a second recovery at the same place, close the narrow passage ahead.

    The robot is within ``oscillation_distance`` of where the previous recovery
    started: that recovery and its replan gave the same way back.
    :func:`mapcal.nav.recovery.blocked_passage` closes it for the planner and
    the local planner for the rest of the run (kept through
    ``clear_costmap``: the map has no sensor marks to clear, this is the run's
    memory of where the robot could not pass).
    """
    if len(run.events) < 2 or run.events[-1].trigger == "planner" or run.grid.path_s is None:
        return
    last, before = run.events[-1], run.events[-2]
    if math.hypot(last.x - before.x, last.y - before.y) >= oscillation_distance:
        return  # the robot got elsewhere between the two recoveries
    found = blocked_passage(run.path, run.grid.path_s, run.ctl.progress, pose, costmap)
    if found is None:
        return
    mask, where = found
    run.blocked = mask if run.blocked is None else run.blocked | mask
    run.blocked_at.append(where)


def _trigger(run: _Run, pose: np.ndarray, t: float, rp: RecoveryParams) -> str | None:
    """Which recovery trigger fired this period, if any (move_base's checks)."""
    turned = rp.required_movement_angle > 0 and \
        abs(wrap_angle(pose[2] - run.osc_pose[2])) >= rp.required_movement_angle
    if np.hypot(*(pose[:2] - run.osc_pose[:2])) >= rp.oscillation_distance or turned:
        run.osc_pose, run.osc_time = pose.copy(), t
        run.recovery_index = 0  # progress: the next recovery starts the sequence again
    if run.plan_failed_since is not None and t - run.plan_failed_since >= rp.planner_patience:
        return "planner"
    if run.ctl.no_valid >= rp.controller_patience:
        return "controller"
    if rp.oscillation_timeout > 0 and t - run.osc_time >= rp.oscillation_timeout:
        return "oscillation"
    return None


def _start_recovery(run: _Run, trigger: str, pose: np.ndarray, t: float, p: DWAParams,
                    rp: RecoveryParams) -> str | None:
    """Start the next recovery behaviour; returns an abort reason when none is left."""
    if not rp.recovery_behavior_enabled:
        return f"aborted: {trigger} trigger, recovery behaviours disabled"
    if run.recovery_index >= rp.number_of_retries:
        tried = ", ".join(e.behavior for e in run.events[len(run.events) - run.recovery_index:]) or "none"
        return f"aborted: {trigger} trigger after {run.recovery_index} recoveries without progress ({tried})"
    name = rp.recovery_behaviors[run.recovery_index % len(rp.recovery_behaviors)]
    run.recovery_index += 1
    run.events.append(RecoveryEvent(time_s=t, behavior=name, trigger=trigger,
                                    x=float(pose[0]), y=float(pose[1])))
    ahead = run.path[min(run.ctl.progress + 20, len(run.path) - 1)]
    sign = wrap_angle(math.atan2(ahead[1] - pose[1], ahead[0] - pose[0]) - pose[2])
    grid = run.grid
    run.behavior = start_behavior(name, rp, p.sim_period, min(p.max_vel_theta, 1.0),
                                  p.acc_lim_theta, p.acc_lim_x, sign,
                                  lambda pts: legal_cells(pts, grid))
    # the time lost before the trigger fired extends the run's limit (as the behaviour's own time)
    run.extra_time += min(t - run.osc_time, rp.oscillation_timeout if trigger == "oscillation"
                          else max(rp.controller_patience, rp.planner_patience))
    run.osc_time = t  # the recovery gets its own time before the progress check fires again
    run.ctl.no_valid = 0.0
    return None


def simulate(plan: np.ndarray, start: tuple[float, float, float], goal_xy: tuple[float, float],
             goal_yaw: float | None, costmap: Costmap, params: DWAParams | None = None, *,
             allow_unknown: bool = False, max_time: float | None = None,
             recovery: RecoveryParams | None = None, replan: ReplanFn | None = None,
             progress: ProgressFn | None = None) -> SimulationResult:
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
        Time limit, s (default ``30 + 3 * plan length / max_vel_x``, renewed from
        the replan's time for a longer plan), extended by the time every recovery
        took, its trigger's wait included.
    recovery : RecoveryParams, optional
        Progress checks and recovery behaviours (:mod:`mapcal.nav.recovery`;
        defaults: move_base / Nav2).
    replan : callable, optional
        ``replan(pose, blocked) -> plan or None``: a new global plan from the
        current pose keeping out of the ``blocked`` cells (bool (H, W) or None),
        used after every recovery (without it the robot keeps the first plan and
        only its controller memory is reset). After the second recovery in a row
        without progress the narrow passage ahead is closed
        (:func:`mapcal.nav.recovery.blocked_passage`) and the robot looks for
        another way; when there is none, the passage opens again.
    progress : callable, optional
        ``progress("simulate", fraction of the time limit)`` once per simulated second.

    Returns
    -------
    SimulationResult
        With the recoveries that fired (``recoveries``) and the replans made.
    """
    p = params or DWAParams()
    rp = recovery or RecoveryParams()
    dt = p.sim_period
    pose = np.asarray(start, dtype=float).copy()
    run = _Run(path=np.empty((0, 2)), grid=LocalGrid(costmap.costs, costmap.resolution, costmap.origin),
               ctl=_Controller(), osc_pose=pose.copy())
    if max_time is not None:
        run.limit, run.fixed_limit = float(max_time), True
    _new_plan(run, plan, costmap, allow_unknown, pose, 0.0, p)
    radius = costmap.params.collision_radius
    reach = radius + 0.5
    goal = np.asarray(goal_xy, dtype=float)
    vel, t, latched, reason = (0.0, 0.0), 0.0, False, "timeout"
    traj = [pose.copy()]
    # the start pose counts: a run that ends where it began (time 0) has the start's clearance
    min_clear, collisions, in_collision = clearance(pose[:2], costmap, reach) - radius, 0, False
    steps_per_report = max(1, int(round(1.0 / dt)))
    step = 0
    while t < run.limit + run.extra_time:
        step += 1
        if step % steps_per_report == 0:
            report(progress, "simulate", t / (run.limit + run.extra_time))
        dist_goal = float(np.hypot(*(goal - pose[:2])))
        latched = latched or dist_goal <= p.xy_goal_tolerance
        if latched:
            yaw_err = None if goal_yaw is None else wrap_angle(goal_yaw - pose[2])
            v, w, done = _stop_rotate(vel, yaw_err, p)
            if done:
                reason = "arrived"
                break
        elif run.behavior is not None:
            v, w, finished = run.behavior.step(pose, vel)
            run.extra_time += dt
            if finished:
                run.behavior = None
                # the progress check starts afresh (Nav2 resets its progress checker for the
                # new FollowPath): the behaviour's own turning and backing up is no progress
                run.osc_pose, run.osc_time = pose.copy(), t
                _close_failed_passage(run, pose, costmap, rp.oscillation_distance)
                ok = _replan(run, replan, costmap, allow_unknown, pose, t, p)
                run.plan_failed_since = None if ok else t
        else:
            trig = _trigger(run, pose, t, rp)
            if trig is not None:
                abort = _start_recovery(run, trig, pose, t, p, rp)
                if abort is not None:
                    reason = abort
                    break
                v, w = math.copysign(max(0.0, abs(vel[0]) - p.acc_lim_x * dt), vel[0]), 0.0
            elif run.plan_failed_since is not None:
                ok = _replan(run, replan, costmap, allow_unknown, pose, t, p)
                run.plan_failed_since = None if ok else run.plan_failed_since
                v, w = 0.0, 0.0
            else:
                v, w = _follow(run.ctl, pose, vel, t, run.path, run.grid, dist_goal, p)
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
                            trajectory=np.asarray(traj), reason=reason,
                            recoveries=tuple(run.events), replans=run.replans,
                            blocked_passages=tuple(run.blocked_at))


def _where(pose: np.ndarray, final_err: float, costmap: Costmap) -> str:
    """Where a run stalled, for failure reasons."""
    row, col = costmap.cell_of(pose[:2])
    here = int(costmap.costs[min(max(row, 0), costmap.shape[0] - 1),
                             min(max(col, 0), costmap.shape[1] - 1)])
    return (f"stalled at ({pose[0]:.2f}, {pose[1]:.2f}), {final_err:.2f} m from the goal, "
            f"costmap cost {describe_cost(here)} there")
