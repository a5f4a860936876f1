"""Dynamic Window Approach local planner (dwa_local_planner semantics, vectorised).

One control step (:func:`dwa_step`) reads like dwa_local_planner's
``findBestPath``: the dynamic window around the current velocity
(:func:`dynamic_window`), a grid of (v, w) samples (:func:`sample_velocities`),
forward simulation of every sample at once (:func:`rollout`) and the scores
(:func:`score`), lowest total cost wins. Scores follow ROS noetic
(``dwa_planner.cpp``): distances in metres times ``path_distance_bias`` /
``goal_distance_bias`` (noetic's ``resolution * bias`` per cell) for the
trajectory end (path / goal) and for a point ``forward_point_distance`` ahead
of it (alignment / goal front), plus ``occdist_scale`` times the highest
costmap cost along the trajectory. Trajectories through lethal, inscribed,
off-map (or unknown, unless allowed) cells are rejected. Obstacle costs are
looked up in the costmap, never computed from obstacle points.

Frames: poses are (x, y, yaw) in the map frame (m, rad); velocities are
(v m/s, w rad/s) in the robot frame; the costmap is in OccupancyGrid order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mapcal.errors import ParamsError
from mapcal.gridmap import map_to_cell
from mapcal.nav.costmap import INSCRIBED_INFLATED_OBSTACLE, NO_INFORMATION


@dataclass(frozen=True)
class DWAParams:
    """DWAPlannerROS parameters (ROS names; TurtleBot3 Burger limits, noetic scoring defaults).

    Attributes
    ----------
    max_vel_x, min_vel_x : float
        Forward velocity limits, m/s (0.22, 0.0).
    max_vel_theta : float
        Absolute rotation limit, rad/s (2.84).
    min_vel_trans, min_vel_theta : float
        Samples slower than both are dropped, as in ROS (0.0 m/s, 0.4 rad/s: ROS's
        0.1 m/s minimum, with the near-goal speed limit, leaves only arcs that
        cannot reach a goal 0.1-0.2 m ahead - the "DWA stalls at the goal"
        problem - so forward speed has no minimum here; standing still is
        never a sample). ``min_vel_theta`` is also the slowest in-place turn
        at the goal.
    acc_lim_x, acc_lim_theta : float
        Accelerations, m/s^2 and rad/s^2 (2.5, 3.2).
    vx_samples, vth_samples : int
        Samples per axis of the window (20, 40 as TurtleBot3's DWA config).
    sim_time : float
        Forward simulation horizon, s (1.7).
    sim_granularity, angular_sim_granularity : float
        Step between trajectory points, m and rad (0.025, 0.1).
    path_distance_bias, goal_distance_bias, occdist_scale : float
        Score weights (0.6, 0.8, 0.01; noetic).
    forward_point_distance : float
        Metres ahead of the trajectory end scored for alignment (0.325).
    oscillation_reset_dist, oscillation_reset_angle : float
        Motion that clears an oscillation lock, m and rad (0.05, 0.2).
    xy_goal_tolerance, yaw_goal_tolerance : float
        Goal tolerances, m and rad (0.1, 0.1).
    trans_stopped_vel, theta_stopped_vel : float
        Below these the robot counts as stopped (0.1, 0.1).
    controller_frequency : float
        Hz; the control period ``1 / controller_frequency`` is DWA's sim_period (20).
    local_costmap_width : float
        Metres; the local costmap window (local_costmap ``width``) in which the
        local plan and local goal are taken (3.0).
    angular_dist_threshold, forward_sampling_distance, rotate_to_heading_angular_vel : float
        Nav2 RotationShimController in front of DWA (0.785 rad, 0.5 m, 1.8 rad/s):
        when the plan point ``forward_sampling_distance`` ahead is more than
        ``angular_dist_threshold`` off the robot's heading, the robot first turns
        in place towards it; 0 disables the shim.
    """

    max_vel_x: float = 0.22
    min_vel_x: float = 0.0
    max_vel_theta: float = 2.84
    min_vel_trans: float = 0.0
    min_vel_theta: float = 0.4
    acc_lim_x: float = 2.5
    acc_lim_theta: float = 3.2
    vx_samples: int = 20
    vth_samples: int = 40
    sim_time: float = 1.7
    sim_granularity: float = 0.025
    angular_sim_granularity: float = 0.1
    path_distance_bias: float = 0.6
    goal_distance_bias: float = 0.8
    occdist_scale: float = 0.01
    forward_point_distance: float = 0.325
    oscillation_reset_dist: float = 0.05
    oscillation_reset_angle: float = 0.2
    xy_goal_tolerance: float = 0.1
    yaw_goal_tolerance: float = 0.1
    trans_stopped_vel: float = 0.1
    theta_stopped_vel: float = 0.1
    controller_frequency: float = 20.0
    local_costmap_width: float = 3.0
    angular_dist_threshold: float = 0.785
    forward_sampling_distance: float = 0.5
    rotate_to_heading_angular_vel: float = 1.8

    def __post_init__(self) -> None:
        for name, value in self.__dict__.items():
            if name.endswith("_samples"):
                if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                    raise ParamsError(f"DWA parameter {name!r} must be an integer >= 1, got {value!r}")
                continue
            if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
                raise ParamsError(f"DWA parameter {name!r} must be a finite number, got {value!r}")
            if name != "min_vel_x" and value < 0:
                raise ParamsError(f"DWA parameter {name!r} must be >= 0, got {value!r}")
        positive = ("max_vel_x", "max_vel_theta", "sim_time", "sim_granularity",
                    "angular_sim_granularity", "controller_frequency", "acc_lim_x", "acc_lim_theta")
        for name in positive:
            if getattr(self, name) <= 0:
                raise ParamsError(f"DWA parameter {name!r} must be > 0, got {getattr(self, name)!r}")
        if self.min_vel_x > self.max_vel_x:
            raise ParamsError(f"DWA parameter 'min_vel_x' ({self.min_vel_x}) must not exceed "
                              f"'max_vel_x' ({self.max_vel_x})")

    @classmethod
    def turtlebot3_burger(cls) -> DWAParams:
        """The weights TurtleBot3 Burger's ROS DWA configuration ships with.

        ``path_distance_bias`` 32, ``goal_distance_bias`` 20, ``occdist_scale``
        0.02 (turtlebot3_navigation ``dwa_local_planner_params_burger.yaml``),
        with the limits above. Under noetic's scaling these weigh progress
        along the plan far above obstacle cost; with the bare noetic defaults
        (0.6 / 0.8 / 0.01) one metre of progress is worth only 80 cost units,
        so a robot whose way passes within ~0.2 m of an obstacle often prefers
        to stand still (``benchmarks/nav_success.py --dwa noetic`` shows it).
        """
        return cls(path_distance_bias=32.0, goal_distance_bias=20.0, occdist_scale=0.02)

    @property
    def sim_period(self) -> float:
        """Control period in seconds (``1 / controller_frequency``)."""
        return 1.0 / self.controller_frequency


@dataclass(frozen=True)
class LocalGrid:
    """What the local planner looks up: the costmap and its geometry.

    Attributes
    ----------
    costs : ndarray of shape (H, W), uint8
        costmap_2d costs, OccupancyGrid order.
    resolution : float
        Metres per cell.
    origin : (x0, y0, yaw)
        Map-frame pose of the lower-left corner.
    allow_unknown : bool
        Whether unknown (255) cells are legal.
    path_xy : ndarray of shape (K, 2), optional
        The global plan (m), densified.
    path_index : ndarray of shape (H, W), int32, optional
        Index of the plan point nearest to each cell (:func:`path_fields`); with
        it the path critics measure the distance to that point instead of
        searching the local plan points.
    path_s : ndarray of shape (K,), optional
        Arc length (m) of the plan at each point. With ``path_index`` the goal
        critics measure distance *along the plan* to the local goal (plus the
        distance to the plan), which, like ROS's obstacle-aware wavefront,
        never pulls the robot through an obstacle towards a goal behind it.
    """

    costs: np.ndarray
    resolution: float
    origin: tuple[float, float, float]
    allow_unknown: bool = False
    path_xy: np.ndarray | None = None
    path_index: np.ndarray | None = None
    path_s: np.ndarray | None = None


@dataclass(frozen=True)
class DWAResult:
    """The chosen command of one control step.

    Attributes
    ----------
    v, w : float
        Commanded velocities, m/s and rad/s (0, 0 when nothing is valid).
    cost : float
        Total score of the chosen trajectory (inf when nothing is valid).
    n_valid : int
        Number of legal samples.
    trajectory : ndarray of shape (T, 3)
        Poses of the chosen trajectory (map frame).
    """

    v: float
    w: float
    cost: float
    n_valid: int
    trajectory: np.ndarray


def path_fields(shape: tuple[int, int], path_xy: np.ndarray, resolution: float,
                origin: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Nearest plan point of every cell and the plan's arc length, for the DWA critics.

    Parameters
    ----------
    shape : (H, W)
        Costmap shape (OccupancyGrid order).
    path_xy : ndarray of shape (K, 2)
        Plan points (m), dense enough to touch every cell it crosses.
    resolution : float
    origin : (x0, y0, yaw)

    Returns
    -------
    index : ndarray of shape (H, W), int32
        Index into ``path_xy`` of the plan point in the plan cell nearest to
        each cell centre (cv2 distance transform with labels, 5x5 mask).
    s : ndarray of shape (K,)
        Cumulative arc length of the plan, m.
    """
    h, w = shape
    row, col = map_to_cell(path_xy, resolution, origin).T
    ok = (row >= 0) & (row < h) & (col >= 0) & (col < w)
    mask = np.ones(shape, dtype=np.uint8)
    mask[row[ok], col[ok]] = 0
    import cv2  # here, not at the top: `mapcal --help` must not load OpenCV

    _, found = cv2.distanceTransformWithLabels(mask, cv2.DIST_L2, 5,
                                                  labelType=cv2.DIST_LABEL_PIXEL)
    labels = np.asarray(found, dtype=np.int32)   # OpenCV 5 types it Mat | int or float array
    cell_index = np.zeros(shape, dtype=np.int32)
    cell_index[row[ok], col[ok]] = np.flatnonzero(ok).astype(np.int32)  # last visit wins
    zero = mask == 0
    label_to_index = np.zeros(int(labels.max()) + 1, dtype=np.int32)
    label_to_index[labels[zero]] = cell_index[zero]
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path_xy, axis=0).T))])
    return label_to_index[labels], s


def plan_turns_back(path_xy: np.ndarray, path_s: np.ndarray, index: int, distance: float,
                    resolution: float) -> bool:
    """Whether the plan turns by more than 90 degrees within ``distance`` metres ahead of ``index``.

    The forward-point critics (alignment, goal front) pull the robot's nose,
    a point ``forward_point_distance`` ahead of it, onto the plan. Where the
    plan turns back within about twice that distance (a U-turn round a wall
    tip, tighter than the nose's reach) no heading puts the nose on it: the
    heading that comes closest faces across the inside of the turn, at the tip,
    and an in-place rotation towards it outscores every arc that follows the
    turn, so the robot stands turning at the tip. The critics are dropped there,
    as ROS drops alignment within ``forward_point_distance`` of the goal
    ("trying to keep the nose close to anything destabilizes behavior").

    Parameters
    ----------
    path_xy : ndarray of shape (K, 2)
        Dense plan (m).
    path_s : ndarray of shape (K,)
        Its arc length (m).
    index : int
        Plan index of the robot's progress point.
    distance : float
        Arc length ahead to look at, m.
    resolution : float
        Cell size, m: plan directions are taken over one cell of arc (the
        plan is a chain of cell centres, its direction below that is noise).

    Returns
    -------
    bool
    """
    s0 = path_s[index]
    ks = np.searchsorted(path_s, [s0, s0 + resolution, s0 + distance, s0 + distance + resolution])
    k = np.minimum(ks, len(path_s) - 1)
    if k[3] <= k[1] or k[1] == k[0] or k[3] == k[2]:
        return False  # the plan ends within the distance
    d0 = path_xy[k[1]] - path_xy[k[0]]
    d1 = path_xy[k[3]] - path_xy[k[2]]
    return bool(float(np.dot(d0, d1)) < 0.0)


def dynamic_window(velocity: tuple[float, float], params: DWAParams,
                   goal_distance: float = math.inf) -> tuple[float, float, float, float]:
    """Velocities reachable within one control period: (v_lo, v_hi, w_lo, w_hi).

    As ROS's trajectory generator, the forward limit is lowered to
    ``goal_distance / sim_time`` (not below ``min_vel_x``) so that trajectories
    near the local goal end there instead of overshooting it.
    """
    v, w = velocity
    dt = params.sim_period
    v_max = max(min(params.max_vel_x, goal_distance / params.sim_time), params.min_vel_x)
    v_lo = max(params.min_vel_x, v - params.acc_lim_x * dt)
    v_hi = min(v_max, v + params.acc_lim_x * dt)
    w_lo = max(-params.max_vel_theta, w - params.acc_lim_theta * dt)
    w_hi = min(params.max_vel_theta, w + params.acc_lim_theta * dt)
    return v_lo, max(v_lo, v_hi), w_lo, max(w_lo, w_hi)


def _axis(lo: float, hi: float, n: int) -> np.ndarray:
    """``n`` evenly spaced values from lo to hi, with 0 included when the range spans it."""
    vals = np.linspace(lo, hi, n) if n > 1 else np.array([0.5 * (lo + hi)])
    if lo < 0.0 < hi:
        vals[np.argmin(np.abs(vals))] = 0.0
    return np.unique(vals)


def sample_velocities(window: tuple[float, float, float, float], params: DWAParams) -> np.ndarray:
    """Grid of (v, w) samples in the window, shape (S, 2); too-slow samples dropped as ROS does."""
    v_lo, v_hi, w_lo, w_hi = window
    vv, ww = np.meshgrid(_axis(v_lo, v_hi, params.vx_samples),
                         _axis(w_lo, w_hi, params.vth_samples), indexing="ij")
    samples = np.column_stack([vv.ravel(), ww.ravel()])
    eps = 1e-6
    slow = ((np.abs(samples[:, 0]) + eps < params.min_vel_trans) &
            (np.abs(samples[:, 1]) + eps < params.min_vel_theta)) | \
        ((np.abs(samples[:, 0]) < eps) & (np.abs(samples[:, 1]) < eps))
    return samples[~slow]


def rollout_steps(samples: np.ndarray, params: DWAParams) -> int:
    """Number of trajectory points: the finest of ROS's per-sample counts over all samples."""
    if len(samples) == 0:
        return 1
    n_lin = np.max(np.abs(samples[:, 0])) * params.sim_time / params.sim_granularity
    n_ang = np.max(np.abs(samples[:, 1])) * params.sim_time / params.angular_sim_granularity
    return max(1, int(math.ceil(max(n_lin, n_ang))))


def rollout(pose: np.ndarray, samples: np.ndarray, sim_time: float, n_steps: int) -> np.ndarray:
    """Forward-simulate constant (v, w) arcs from a pose, all samples at once.

    Parameters
    ----------
    pose : ndarray of shape (3,)
        (x, y, yaw), map frame.
    samples : ndarray of shape (S, 2)
        (v, w) in m/s and rad/s.
    sim_time : float
        Horizon, s.
    n_steps : int
        Points per trajectory (at t = sim_time * k / n_steps, k = 1..n_steps).

    Returns
    -------
    ndarray of shape (S, n_steps, 3)
        Exact arc poses.
    """
    t = sim_time * np.arange(1, n_steps + 1) / n_steps
    # The chord of an arc has length v t sinc(w t / 2) and direction th0 + w t / 2 (exact,
    # w = 0 included). Everything but the factor v depends on (w, t) only, so the
    # trigonometry runs once per distinct w of the sample grid.
    w_values, which = np.unique(samples[:, 1], return_inverse=True)
    half = w_values[:, None] * (0.5 * t)
    mid = half + float(pose[2])
    reach = t * np.sinc(half / np.pi)
    v = samples[:, 0:1]
    out = np.empty((len(samples), n_steps, 3))
    out[..., 0] = float(pose[0]) + v * (reach * np.cos(mid))[which]
    out[..., 1] = float(pose[1]) + v * (reach * np.sin(mid))[which]
    out[..., 2] = (mid + half)[which]
    return out


def _point_segment_distance(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Distance (m) from each of (P, 2) points to the nearest path point of (K, 2)."""
    d = points[:, None, :] - path[None, :, :]
    return np.sqrt(np.min(np.einsum("pkj,pkj->pk", d, d), axis=1))


def score(trajs: np.ndarray, grid: LocalGrid, local_path: np.ndarray, local_goal: np.ndarray,
          params: DWAParams, use_alignment: bool = True, goal_index: int | None = None,
          use_goal_front: bool = True) -> np.ndarray:
    """Total cost of every trajectory (inf = rejected), dwa_local_planner's critics.

    Parameters
    ----------
    trajs : ndarray of shape (S, T, 3)
        From :func:`rollout`.
    grid : LocalGrid
        Costmap for the obstacle critic.
    local_path : ndarray of shape (K, 2)
        Global plan points inside the local window (m).
    local_goal : ndarray of shape (2,)
        The last of them (m).
    params : DWAParams
    use_alignment : bool
        Score the forward point's distance to the plan (ROS turns this off
        within ``forward_point_distance`` of the goal); the forward point's
        goal distance (goal front) is always scored.
    goal_index : int, optional
        Index of the local goal in the plan; with the grid's path fields the
        goal critics measure along the plan.
    use_goal_front : bool
        Score the forward point's distance to the goal front. Off, with the
        alignment critic, where the plan turns back within reach of the forward
        point (:func:`plan_turns_back`): no heading puts the nose on such a plan.

    Returns
    -------
    ndarray of shape (S,)
    """
    occ = _point_costs(trajs[..., :2], grid).max(axis=1)  # inf when any point is illegal
    end3 = trajs[:, -1, :]
    end = end3[:, :2]
    fwd = end + params.forward_point_distance * np.column_stack([np.cos(end3[:, 2]), np.sin(end3[:, 2])])
    near_e = _nearest_plan_index(end, grid)
    near_f = _nearest_plan_index(fwd, grid)
    path_e = _path_distance(end, near_e, grid, local_path)
    path_f = _path_distance(fwd, near_f, grid, local_path)
    total = params.path_distance_bias * path_e + params.occdist_scale * occ \
        + params.goal_distance_bias * _goal_distance(end, near_e, path_e, grid, local_goal, goal_index)
    if use_goal_front:
        front_xy, front_index = _goal_front(grid, local_path, goal_index, params.forward_point_distance)
        total = total + params.goal_distance_bias * _goal_distance(fwd, near_f, path_f, grid, front_xy,
                                                                   front_index)
    if use_alignment:
        total = total + params.path_distance_bias * path_f
    return np.where(np.isinf(occ), np.inf, total)  # also when occdist_scale is 0


def legal_cells(points: np.ndarray, grid: LocalGrid) -> np.ndarray:
    """Whether each map-frame point (P, 2) lies in a cell the obstacle critic accepts.

    Inside the map, below inscribed cost, and not unknown unless the grid
    allows unknown cells: exactly the cells :func:`score` lets a trajectory touch.
    """
    return np.isfinite(_point_costs(points, grid))


def _point_costs(xy: np.ndarray, grid: LocalGrid) -> np.ndarray:
    """Obstacle critic value of the cell under each map-frame point (``xy[..., :2]``); inf off the map."""
    h, w = grid.costs.shape
    rc = map_to_cell(xy[..., :2], grid.resolution, grid.origin)
    row, col = rc[..., 0], rc[..., 1]
    inside = (row.astype(np.uint64) < h) & (col.astype(np.uint64) < w)  # negatives wrap to huge
    flat = np.where(inside, row * w + col, 0)
    cost = _obstacle_lut(grid.allow_unknown)[grid.costs.reshape(-1)[flat]]
    cost[~inside] = np.inf
    return cost


def _obstacle_lut(allow_unknown: bool) -> np.ndarray:
    """Obstacle critic value per costmap cost: the cost itself, inf where illegal.

    Inscribed and lethal cells are illegal; unknown cells are illegal unless
    allowed, and then count as 252 (the highest legal cost).
    """
    lut = np.arange(256, dtype=np.float64)
    lut[INSCRIBED_INFLATED_OBSTACLE:] = np.inf
    if allow_unknown:
        lut[NO_INFORMATION] = INSCRIBED_INFLATED_OBSTACLE - 1
    return lut


def _goal_front(grid: LocalGrid, local_path: np.ndarray, goal_index: int | None,
                distance: float) -> tuple[np.ndarray, int | None]:
    """ROS's goal-front target: the local goal pushed ``distance`` further along the plan.

    Returns the target point and its plan index (None when it lies beyond the
    plan's end, on the extension of the last segment; then distances to it are straight).
    """
    if goal_index is not None and grid.path_s is not None and grid.path_xy is not None:
        s_target = grid.path_s[goal_index] + distance
        if s_target <= grid.path_s[-1]:
            k = int(np.searchsorted(grid.path_s, s_target))
            return grid.path_xy[k], k
        end, extra = grid.path_xy[-1], s_target - grid.path_s[-1]
        ref = grid.path_xy[:-1][np.hypot(*(grid.path_xy[:-1] - end).T) > 1e-9]
    else:
        end, extra = local_path[-1], distance
        ref = local_path[:-1][np.hypot(*(local_path[:-1] - end).T) > 1e-9]
    if len(ref) == 0:
        return end, None
    d = end - ref[-1]
    return end + extra * d / np.hypot(*d), None


def _nearest_plan_index(points: np.ndarray, grid: LocalGrid) -> np.ndarray | None:
    """Index of the plan point nearest to each point's cell (None without path fields)."""
    if grid.path_index is None or grid.path_xy is None:
        return None
    h, w = grid.costs.shape
    row, col = map_to_cell(points[:, :2], grid.resolution, grid.origin).T
    return grid.path_index[np.minimum(np.maximum(row, 0), h - 1), np.minimum(np.maximum(col, 0), w - 1)]


def _goal_distance(points: np.ndarray, near: np.ndarray | None, path_d: np.ndarray,
                   grid: LocalGrid, local_goal: np.ndarray, goal_index: int | None) -> np.ndarray:
    """Distance (m) to the local goal: along the plan when the fields exist, else straight."""
    if goal_index is None or near is None or grid.path_s is None:
        return np.hypot(points[:, 0] - local_goal[0], points[:, 1] - local_goal[1])
    return np.abs(grid.path_s[goal_index] - grid.path_s[near]) + path_d


def _path_distance(points: np.ndarray, near: np.ndarray | None, grid: LocalGrid,
                   local_path: np.ndarray) -> np.ndarray:
    """Distance (m) of points to the plan: to the field's nearest plan point, else searched."""
    if near is None or grid.path_xy is None:
        return _point_segment_distance(points, local_path)
    xy = grid.path_xy[near]
    return np.hypot(points[:, 0] - xy[:, 0], points[:, 1] - xy[:, 1])


def dwa_step(pose: np.ndarray, velocity: tuple[float, float], grid: LocalGrid,
             local_path: np.ndarray, params: DWAParams, *, use_alignment: bool = True,
             rotation_lock: int = 0, goal_index: int | None = None,
             use_goal_front: bool = True) -> DWAResult:
    """One DWA control step: the best (v, w) for the next control period.

    Parameters
    ----------
    pose : array_like of shape (3,)
        Robot pose (x, y, yaw), map frame (m, rad).
    velocity : (v, w)
        Current velocities (m/s, rad/s).
    grid : LocalGrid
        Costmap to score against.
    local_path : ndarray of shape (K, 2)
        Plan points within the local window; the last is the local goal.
    params : DWAParams
    use_alignment : bool
        Include the alignment critic (forward point to plan).
    rotation_lock : {-1, 0, 1}
        Oscillation critic: when nonzero, in-place rotations of the opposite
        sign are rejected.
    goal_index : int, optional
        Plan index of the local goal (for the along-plan goal critics).
    use_goal_front : bool
        Include the goal-front critic (forward point to the goal front).

    Returns
    -------
    DWAResult
    """
    pose = np.asarray(pose, dtype=float)
    local_path = np.asarray(local_path, dtype=float).reshape(-1, 2)
    to_goal = float(np.hypot(*(local_path[-1] - pose[:2])))
    samples = sample_velocities(dynamic_window(velocity, params, to_goal), params)
    trajs = rollout(pose, samples, params.sim_time, rollout_steps(samples, params))
    total = score(trajs, grid, local_path, local_path[-1], params, use_alignment, goal_index,
                  use_goal_front)
    if rotation_lock:
        in_place = np.abs(samples[:, 0]) < params.trans_stopped_vel
        total = np.where(in_place & (np.sign(samples[:, 1]) == -rotation_lock), np.inf, total)
    n_valid = int(np.isfinite(total).sum())
    if n_valid == 0:
        return DWAResult(0.0, 0.0, math.inf, 0, pose[None, :].copy())
    best = int(np.argmin(total))
    return DWAResult(float(samples[best, 0]), float(samples[best, 1]), float(total[best]),
                     n_valid, trajs[best])
