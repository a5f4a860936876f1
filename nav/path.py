"""Path post-processing: cells to map-frame waypoints, smoothing, headings, length, cost."""

from __future__ import annotations

import numpy as np

from mapcal.gridmap import cell_to_map, map_to_cell


def cells_to_xy(cells: np.ndarray, resolution: float,
                origin: tuple[float, float, float]) -> np.ndarray:
    """Map-frame centres (m) of (row-from-bottom, col) cells, shape (K, 2)."""
    return cell_to_map(np.asarray(cells), resolution, origin).reshape(-1, 2)


def smooth_path(xy: np.ndarray, passable: np.ndarray, resolution: float,
                origin: tuple[float, float, float], window: int = 5,
                iterations: int = 3) -> np.ndarray:
    """Moving-average smoothing of a grid path that keeps every point in passable cells.

    Parameters
    ----------
    xy : ndarray of shape (K, 2)
        Map-frame path points (m); the end points are kept.
    passable : ndarray of shape (H, W), bool
        Cells the path may occupy (row 0 = bottom).
    resolution : float
        Metres per cell.
    origin : (x0, y0, yaw)
        Map origin.
    window : int
        Odd moving-average length in points.
    iterations : int
        Smoothing passes; a point that would land in an impassable cell keeps
        its previous position.

    Returns
    -------
    ndarray of shape (K, 2)
        A new array.
    """
    out = np.array(xy, dtype=float, copy=True)
    if len(out) <= 2 or window < 3:
        return out
    half = window // 2
    kernel = np.ones(window) / window
    h, w = passable.shape
    for _ in range(iterations):
        padded = np.pad(out, ((half, half), (0, 0)), mode="edge")
        cand = np.stack([np.convolve(padded[:, k], kernel, mode="valid") for k in range(2)], axis=1)
        cand[0], cand[-1] = out[0], out[-1]
        rc = map_to_cell(cand, resolution, origin)
        inside = (rc[:, 0] >= 0) & (rc[:, 0] < h) & (rc[:, 1] >= 0) & (rc[:, 1] < w)
        ok = inside.copy()
        ok[inside] = passable[rc[inside, 0], rc[inside, 1]]
        out = np.where(ok[:, None], cand, out)
    return out


def with_headings(xy: np.ndarray, final_yaw: float | None = None,
                  start_yaw: float | None = None) -> np.ndarray:
    """Add the direction of travel as yaw (rad, map frame) to each point.

    Parameters
    ----------
    xy : ndarray of shape (K, 2)
        Path points (m, map frame); K = 0 gives an empty result.
    final_yaw : float, optional
        Heading of the last point (the goal heading); default: the heading of
        the last travel (the last segment of non-zero length).
    start_yaw : float, optional
        The robot's heading at the first point: the heading of every point when
        the path has no travel at all (start and goal at one position), so that
        a goal without a heading keeps the start's. Without it such a path
        points along the map's +x axis (yaw 0).

    Returns
    -------
    ndarray of shape (K, 3)
        (x, y, yaw); yaw of point i is the direction to point i + 1. A point
        followed by no travel (a repeated position) keeps the heading of the
        travel before it; repeated points at the start take the first travel's.
    """
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    yaw = np.full(len(xy), 0.0 if start_yaw is None else float(start_yaw))
    if len(xy) >= 2:
        d = np.diff(xy, axis=0)
        moves = np.flatnonzero(np.any(d != 0.0, axis=1))
        if len(moves):
            heading = np.arctan2(d[moves, 1], d[moves, 0])
            # segment i takes the heading of the last move at or before it (the first move's
            # for the repeated points before any move); the last point, the last segment's
            last = np.searchsorted(moves, np.arange(len(d)), side="right") - 1
            yaw[:-1] = heading[np.maximum(last, 0)]
            yaw[-1] = yaw[-2]
    if final_yaw is not None and len(xy):
        yaw[-1] = final_yaw
    return np.column_stack([xy, yaw])


def path_length(xy: np.ndarray) -> float:
    """Polyline length in metres."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    return float(np.sum(np.hypot(*np.diff(xy[:, :2], axis=0).T))) if len(xy) > 1 else 0.0


def densify(xy: np.ndarray, spacing: float) -> np.ndarray:
    """Resample a polyline so consecutive points are at most ``spacing`` metres apart."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    if len(xy) < 2:
        return xy.copy()
    seg = np.hypot(*np.diff(xy, axis=0).T)
    n = np.maximum(1, np.ceil(seg / spacing).astype(int))
    idx = np.repeat(np.arange(len(seg)), n)
    first = np.repeat(np.cumsum(n) - n, n)
    t = (np.arange(int(n.sum())) - first) / np.repeat(n, n)
    pts = xy[idx] + (xy[idx + 1] - xy[idx]) * t[:, None]
    return np.vstack([pts, xy[-1:]])


def polyline_cost(xy: np.ndarray, trav: np.ndarray, resolution: float,
                  origin: tuple[float, float, float]) -> float:
    """Traversal cost of a polyline in Dijkstra's units (cells x cost), sampled at 1/10 cell.

    Each sub-segment costs its length in cells times the mean traversal cost
    of the cells holding its ends (inf if it touches an impassable cell).
    """
    pts = densify(xy, resolution / 10.0)
    rc = map_to_cell(pts, resolution, origin)
    h, w = trav.shape
    inside = (rc[:, 0] >= 0) & (rc[:, 0] < h) & (rc[:, 1] >= 0) & (rc[:, 1] < w)
    if not inside.all():
        return float("inf")
    t = trav[rc[:, 0], rc[:, 1]]
    seg = np.hypot(*np.diff(pts, axis=0).T) / resolution
    return float(np.sum(seg * 0.5 * (t[:-1] + t[1:])))
