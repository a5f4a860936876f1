"""Loop-per-sample DWA scoring: the reference the vectorised :mod:`mapcal.nav.dwa` is checked against.

One velocity sample at a time, one trajectory point at a time, the critics
written out as in ``base_local_planner`` (path distance, goal distance with
the goal-front point, obstacle cost), with the same cell look-ups
(:func:`mapcal.gridmap.map_to_cell_scalar`). Slow by design; used by the test
suite (``tests/nav/test_dwa.py``) and ``benchmarks/planning.py``, never by the planner.
"""

from __future__ import annotations

import math

import numpy as np

from mapcal.gridmap import map_to_cell_scalar
from mapcal.nav.costmap import INSCRIBED_INFLATED_OBSTACLE
from mapcal.nav.dwa import DWAParams, LocalGrid, dynamic_window, rollout_steps, sample_velocities

__all__ = ["loop_dwa_command", "loop_dwa_scores"]


def _plan_distances(px: float, py: float, grid: LocalGrid, path: np.ndarray) -> tuple[float, float]:
    """(distance to the plan, distance to the plan's end along it) of one point."""
    if grid.path_index is None or grid.path_xy is None or grid.path_s is None:
        pd = min(math.hypot(px - a, py - b) for a, b in path)
        return pd, math.hypot(px - path[-1][0], py - path[-1][1])
    h, w = grid.costs.shape
    r, c = map_to_cell_scalar(px, py, grid.resolution, grid.origin)
    j = int(grid.path_index[min(max(r, 0), h - 1), min(max(c, 0), w - 1)])
    dist = math.hypot(px - grid.path_xy[j, 0], py - grid.path_xy[j, 1])
    return dist, abs(float(grid.path_s[-1]) - float(grid.path_s[j])) + dist


def loop_dwa_scores(pose: np.ndarray, samples: np.ndarray, grid: LocalGrid, path: np.ndarray,
                    params: DWAParams, n_steps: int) -> np.ndarray:
    """Total critic cost of every velocity sample, inf for illegal trajectories.

    Parameters
    ----------
    pose : (x, y, yaw)
        Robot pose, map frame (m, rad).
    samples : ndarray of shape (S, 2)
        (v, w) samples (m/s, rad/s).
    grid : LocalGrid
        Costmap (and, when present, the plan fields: then distances are
        looked up as the vectorised planner does, with the local goal at the
        plan's last point).
    path : ndarray of shape (K, 2)
        The local plan, map frame (m); its last point is the local goal.
    params : DWAParams
    n_steps : int
        Trajectory points per sample (:func:`mapcal.nav.dwa.rollout_steps`).

    Returns
    -------
    ndarray of shape (S,)
    """
    h, w = grid.costs.shape
    ux, uy = path[-1][0] - path[-2][0], path[-1][1] - path[-2][1]
    norm = math.hypot(ux, uy)
    front = (path[-1][0] + params.forward_point_distance * ux / norm,
             path[-1][1] + params.forward_point_distance * uy / norm)
    out = []
    for v, wz in np.asarray(samples).tolist():
        x, y, th = (float(a) for a in pose)
        worst, legal = 0, True
        px, py = x, y
        for k in range(1, n_steps + 1):
            t = params.sim_time * k / n_steps
            if abs(wz) < 1e-9:
                px, py = x + v * t * math.cos(th), y + v * t * math.sin(th)
            else:
                px = x + v / wz * (math.sin(th + wz * t) - math.sin(th))
                py = y - v / wz * (math.cos(th + wz * t) - math.cos(th))
            r, c = map_to_cell_scalar(px, py, grid.resolution, grid.origin)
            cost = int(grid.costs[r, c]) if 0 <= r < h and 0 <= c < w else 255
            if not (0 <= r < h and 0 <= c < w) or cost >= INSCRIBED_INFLATED_OBSTACLE:
                legal = False
                break
            worst = max(worst, cost)
        if not legal:
            out.append(math.inf)
            continue
        end_th = th + wz * params.sim_time
        fx = px + params.forward_point_distance * math.cos(end_th)
        fy = py + params.forward_point_distance * math.sin(end_th)
        pd, gd = _plan_distances(px, py, grid, path)
        pf, _ = _plan_distances(fx, fy, grid, path)
        gf = math.hypot(fx - front[0], fy - front[1])  # goal front: the goal pushed along the path
        out.append(params.path_distance_bias * (pd + pf) + params.goal_distance_bias * (gd + gf)
                   + params.occdist_scale * worst)
    return np.array(out)


def loop_dwa_command(pose: np.ndarray, vel: tuple[float, float], grid: LocalGrid, path: np.ndarray,
                     params: DWAParams) -> tuple[tuple[float, float], float]:
    """The (v, w) command of least cost and that cost ((0, 0), inf when no sample is legal).

    Samples come from :func:`mapcal.nav.dwa.dynamic_window` around ``vel`` with
    the distance to the plan's end, as :func:`mapcal.nav.dwa.dwa_step` draws them.
    """
    samples = sample_velocities(dynamic_window(vel, params, math.hypot(*(path[-1] - pose[:2]))), params)
    scores = loop_dwa_scores(pose, samples, grid, path, params, rollout_steps(samples, params))
    if not np.isfinite(scores).any():
        return (0.0, 0.0), math.inf
    best = int(np.argmin(scores))
    return (float(samples[best, 0]), float(samples[best, 1])), float(scores[best])
