"""The robot tour: light placement, a coverage route on free floor, and its kinematics.

All positions are world-frame metres, yaw in radians counter-clockwise from +x.
The route is planned on a 0.1 m grid with Dijkstra (scipy.sparse.csgraph),
preferring the middle of corridors; the trajectory is a differential-drive
motion along it whose speed respects the TurtleBot3 Burger's limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage, sparse
from scipy.sparse import csgraph

from mapcal.errors import InputError

GRID = 0.1          # [m] route-planning cell
ROBOT_CLEAR = 0.25  # [m] minimum clearance of the route (radius 0.105 + margin)
V_MAX = 0.2         # [m/s] cruise speed (TurtleBot3 Burger max 0.22)
W_MAX = 1.0         # [rad/s] turn rate used while mapping (max 2.84)
DWELL = 3.0         # [s] pause under each light
LEG_LIMIT = 15.0    # [m, clearance-weighted] first search radius for the next route point


@dataclass(frozen=True)
class Trajectory:
    """Time-stamped true robot poses.

    Attributes
    ----------
    t : ndarray of shape (N,)
        Seconds since the start (SLAM clock, zero at the first pose), increasing.
    pose : ndarray of shape (N, 3)
        (x, y, yaw) in the world frame, metres / radians (yaw unwrapped, continuous).
    """

    t: np.ndarray
    pose: np.ndarray

    def at(self, times: np.ndarray) -> np.ndarray:
        """Poses (N, 3) at ``times`` (s), linear in x, y and unwrapped yaw; clamped at the ends."""
        times = np.asarray(times, dtype=float)
        return np.stack([np.interp(times, self.t, self.pose[:, i]) for i in range(3)], axis=-1)

    @property
    def duration(self) -> float:
        """Length of the tour, seconds."""
        return float(self.t[-1])


def clearance_map(occ: np.ndarray, resolution: float) -> np.ndarray:
    """Distance (m) from each cell centre to the nearest occupied cell centre; 0 on obstacles.

    Parameters
    ----------
    occ : ndarray of bool, shape (H, W)
        Occupied cells (any row order).
    resolution : float
        Cell size, metres.

    Returns
    -------
    ndarray of float32, shape (H, W)
    """
    free = (~occ).astype(np.uint8)
    return cv2.distanceTransform(free, cv2.DIST_L2, cv2.DIST_MASK_PRECISE) * np.float32(resolution)


def _coarse_clearance(clear: np.ndarray, truth_res: float) -> tuple[np.ndarray, int]:
    """Minimum clearance over blocks of GRID metres (row 0 = bottom)."""
    k = max(1, int(round(GRID / truth_res)))
    h, w = clear.shape[0] // k, clear.shape[1] // k
    blocks = clear[: h * k, : w * k].reshape(h, k, w, k)
    return blocks.min(axis=(1, 3)), k


def _grid_graph(cclear: np.ndarray) -> tuple[sparse.csr_matrix, np.ndarray]:
    """8-connected graph over route cells with clearance >= ROBOT_CLEAR; weights favour clearance."""
    h, w = cclear.shape
    free = cclear >= ROBOT_CLEAR
    penalty = 1.0 + 4.0 * np.exp(-(cclear - ROBOT_CLEAR) / 0.3)
    idx = np.arange(h * w).reshape(h, w)
    rows, cols, vals = [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        r0, r1 = max(0, -dr), h - max(0, dr)
        c0, c1 = max(0, -dc), w - max(0, dc)
        a = (slice(r0, r1), slice(c0, c1))
        b = (slice(r0 + dr, r1 + dr), slice(c0 + dc, c1 + dc))
        ok = free[a] & free[b]
        cost = math.hypot(dr, dc) * GRID * 0.5 * (penalty[a] + penalty[b])
        rows.append(idx[a][ok])
        cols.append(idx[b][ok])
        vals.append(cost[ok])
    g = sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(h * w, h * w))
    return g, free


def choose_lights(world_spots: np.ndarray, clear: np.ndarray, truth_res: float, n: int,
                  rng: np.random.Generator) -> np.ndarray:
    """Pick ``n`` light positions over open floor, spread over both axes.

    The first is random; each next one is one of the three candidates farthest
    from those chosen (farthest-point sampling), then nudged along the aisle.

    Parameters
    ----------
    world_spots : ndarray of shape (M, 2)
        Candidate spots (corridor and aisle centre lines), metres.
    clear : ndarray of shape (H, W)
        Truth clearance (m), row 0 = bottom.
    n : int
        Number of lights.

    Returns
    -------
    ndarray of shape (n, 2)
        Light positions (x, y), metres, rounded to millimetres.
    """
    jitter = world_spots + np.stack([rng.uniform(-0.6, 0.6, len(world_spots)),
                                     np.zeros(len(world_spots))], axis=1)
    cand = np.concatenate([world_spots, jitter])
    rc = np.floor(cand[:, ::-1] / truth_res).astype(int)
    rc = np.clip(rc, 0, np.array(clear.shape) - 1)
    cand = cand[clear[rc[:, 0], rc[:, 1]] >= 0.55]
    if len(cand) < n:
        raise InputError(f"--landmarks {n}: the building has only {len(cand)} open spots for "
                         "lights; use fewer landmarks or a larger --width/--height")
    best: list[int] = []
    best_spread = -1.0   # below any spread, so the first draw is kept
    for _ in range(12):
        chosen = [int(rng.integers(len(cand)))]
        for _ in range(1, n):
            d = np.min(np.linalg.norm(cand[:, None, :] - cand[chosen][None, :, :], axis=2), axis=1)
            order = np.argsort(-d, kind="stable")[:3]
            chosen.append(int(order[int(rng.integers(len(order)))]))
        spread = _spread(cand[chosen])
        if spread > best_spread:
            best, best_spread = chosen, spread
        if n < 3 or spread >= 2.0:
            break
    return np.round(cand[best], 3)


def _spread(pts: np.ndarray) -> float:
    """Smaller singular value of the centred points (m): 0 when they are collinear."""
    if len(pts) < 3:
        return float("inf")
    sv = np.linalg.svd(pts - pts.mean(axis=0), compute_uv=False)
    return float(sv[1] / math.sqrt(len(pts)))


def plan_route(occ: np.ndarray, truth_res: float, start: np.ndarray, lights: np.ndarray,
               coverage: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A route from ``start`` through every light and coverage point (greedy nearest next).

    Parameters
    ----------
    occ : ndarray of bool, shape (H, W)
        Truth raster, row 0 = bottom.
    truth_res : float
    start : ndarray of shape (2,)
        Start position (under light 1), metres.
    lights, coverage : ndarray of shape (L, 2), (K, 2)
        Points to visit, metres; points in obstacles snap to the nearest reachable cell.

    Returns
    -------
    path : ndarray of shape (P, 2)
        Polyline in metres; starts at ``start``.
    dwell : ndarray of bool, shape (P,)
        True at the points where the robot is under a light.
    """
    clear = clearance_map(occ, truth_res)
    cclear, _ = _coarse_clearance(clear, truth_res)
    graph, free = _grid_graph(cclear)
    h, w = free.shape
    start_rc = np.clip(np.floor(start[::-1] / GRID).astype(int), 0, [h - 1, w - 1])
    _, comp = csgraph.connected_components(graph, directed=False)
    reach = free & (comp.reshape(h, w) == comp[start_rc[0] * w + start_rc[1]])
    if not reach[start_rc[0], start_rc[1]]:
        reach = free & (comp.reshape(h, w) == np.bincount(comp[free.ravel()]).argmax())
    _, (ir, ic) = ndimage.distance_transform_edt(~reach, return_indices=True)
    pts = np.concatenate([start[None, :], lights[1:], coverage])
    prc = np.clip(np.floor(pts[:, ::-1] / GRID).astype(int), 0, [h - 1, w - 1])
    nodes = ir[prc[:, 0], prc[:, 1]] * w + ic[prc[:, 0], prc[:, 1]]
    nodes, first = np.unique(nodes, return_index=True)   # drop points sharing a cell
    nodes = nodes[np.argsort(first)]
    is_light = np.sort(first) < len(lights)                 # start and lights 2..N come first
    cells: list[int] = [int(nodes[0])]
    dwell_at: list[int] = [0]
    cur = 0
    left = np.arange(1, len(nodes))
    while left.size:                 # greedy nearest next, one Dijkstra (O(cells) memory) per leg
        for limit in (LEG_LIMIT, np.inf):   # most legs are short: search nearby first
            dist, pred = csgraph.dijkstra(graph, directed=False, indices=int(nodes[cur]),
                                          return_predecessors=True, limit=limit)
            d = dist[nodes[left]]
            if np.isfinite(d.min()):
                break
        if not np.isfinite(d.min()):
            break
        nxt = int(left[int(np.argmin(d))])
        seg = [int(nodes[nxt])]
        while seg[-1] != nodes[cur]:
            seg.append(int(pred[seg[-1]]))
        cells += seg[::-1][1:]
        if is_light[nxt]:
            dwell_at.append(len(cells) - 1)
        left = left[left != nxt]
        cur = nxt
    cells_arr = np.asarray(cells)
    xy = (np.stack([cells_arr % w, cells_arr // w], axis=1) + 0.5) * GRID
    dwell = np.zeros(len(xy), dtype=bool)
    dwell[dwell_at] = True
    # exact light / start positions where the robot dwells
    snap = np.concatenate([start[None, :], lights[1:]])
    for i in np.flatnonzero(dwell):
        j = int(np.argmin(np.linalg.norm(snap - xy[i], axis=1)))
        if np.linalg.norm(snap[j] - xy[i]) < 0.2:
            xy[i] = snap[j]
    return xy, dwell


def drive(path: np.ndarray, dwell: np.ndarray, start_yaw: float) -> Trajectory:
    """Differential-drive motion along a route polyline.

    The polyline is resampled every 5 cm and smoothed over 0.5 m; the robot
    first turns on the spot from ``start_yaw`` to the route direction; each
    step takes ``max(ds / V_MAX, |dyaw| / W_MAX)`` so that the speed stays
    within 0.2 m/s and the turn rate within 1 rad/s; it pauses DWELL seconds
    at the lights.

    Parameters
    ----------
    path : ndarray of shape (P, 2)
        Route, metres (world frame).
    dwell : ndarray of bool, shape (P,)
        Pause points.
    start_yaw : float
        Heading at the start, radians.

    Returns
    -------
    Trajectory
    """
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    keep = np.concatenate([[True], seg > 1e-9])
    path, dwell = path[keep], dwell[keep]
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    n = max(2, int(math.ceil(s[-1] / 0.05)) + 1)
    ss = np.linspace(0.0, s[-1], n)
    xy = np.stack([np.interp(ss, s, path[:, 0]), np.interp(ss, s, path[:, 1])], axis=1)
    xy = ndimage.uniform_filter1d(xy, size=11, axis=0, mode="nearest")
    xy[0] = path[0]
    dwell_idx = np.searchsorted(ss, s[dwell]).clip(0, n - 1)
    for i, p in zip(dwell_idx, path[dwell], strict=True):
        xy[i] = p
    d = np.diff(xy, axis=0)
    heading = np.arctan2(d[:, 1], d[:, 0])
    yaw = np.unwrap(np.concatenate([[start_yaw], heading, heading[-1:]]))
    pos = np.concatenate([xy[:1], xy])              # turn on the spot first
    ds = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    dt = np.maximum(ds / V_MAX, np.abs(np.diff(yaw)) / W_MAX)
    pause = np.zeros(len(pos))
    pause[dwell_idx + 1] = DWELL
    # a pause is a repeated pose DWELL seconds later
    reps = np.where(pause > 0, 2, 1)
    pos_r = np.repeat(pos, reps, axis=0)
    yaw_r = np.repeat(yaw, reps)
    step = np.repeat(np.concatenate([[0.0], dt]), reps)
    first_copy = np.concatenate([[True], np.diff(np.repeat(np.arange(len(pos)), reps)) != 0])
    step = np.where(first_copy, step, np.repeat(pause, reps))
    t = np.cumsum(step)
    t = t - t[0]
    keep_t = np.concatenate([[True], np.diff(t) > 1e-9])
    return Trajectory(t[keep_t], np.column_stack([pos_r, yaw_r])[keep_t])
