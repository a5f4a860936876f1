"""A 360 degree lidar ray-cast against the truth raster, and log-odds occupancy mapping.

Ray casting marches every beam of every scan at once (sphere tracing on the
clearance map: each step advances by the distance to the nearest obstacle).
Mapping accumulates, for all beams at once, the cells each beam passes
(misses) and ends in (hits) with ``np.bincount`` and combines them as log
odds, as an occupancy-grid mapper (gmapping) does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

L_OCC = 0.85    # log odds added by a hit (p = 0.70)
L_FREE = -0.25  # log odds added by a pass-through (p = 0.44)
L_CLAMP = 6.0
SAMPLE_STEP = 0.75  # beam sampling step, cells


@dataclass(frozen=True)
class Scans:
    """Lidar scans.

    Attributes
    ----------
    angles : ndarray of shape (B,)
        Beam angles in the robot frame, radians.
    ranges : ndarray of shape (N, B)
        Measured ranges, metres; ``inf`` where the beam returned nothing.
    """

    angles: np.ndarray
    ranges: np.ndarray


def cast_rays(clear: np.ndarray, resolution: float, poses: np.ndarray, angles: np.ndarray,
              range_max: float, max_iter: int = 600) -> np.ndarray:
    """True ranges of beams from ``poses`` against the obstacles of a clearance map.

    Parameters
    ----------
    clear : ndarray of shape (H, W)
        Distance (m) from each cell centre to the nearest obstacle cell, 0 on
        obstacles; OccupancyGrid order (row 0 = bottom, origin at (0, 0)).
    resolution : float
        Cell size, metres.
    poses : ndarray of shape (N, 3)
        Sensor poses (x, y, yaw), world frame, metres / radians.
    angles : ndarray of shape (B,)
        Beam angles relative to the sensor heading, radians.
    range_max : float
        Beams without an obstacle within this distance return ``inf``.
    max_iter : int
        Cap on marching steps (grazing beams advance slowly).

    Returns
    -------
    ndarray of shape (N, B)
        Range to the first obstacle cell along each beam, metres, or ``inf``.
    """
    h, w = clear.shape
    theta = (poses[:, 2:3] + angles[None, :]).ravel()
    ox = np.repeat(poses[:, 0], len(angles))
    oy = np.repeat(poses[:, 1], len(angles))
    dx, dy = np.cos(theta), np.sin(theta)
    r = np.zeros(theta.shape)
    out = np.full(theta.shape, np.inf)
    active = np.arange(theta.size)
    fine = 0.3 * resolution
    for _ in range(max_iter):
        if active.size == 0:
            break
        ra = r[active]
        c = np.floor((ox[active] + ra * dx[active]) / resolution).astype(np.int64)
        rr = np.floor((oy[active] + ra * dy[active]) / resolution).astype(np.int64)
        inside = (c >= 0) & (c < w) & (rr >= 0) & (rr < h)
        d = np.zeros(active.shape, dtype=np.float32)
        d[inside] = clear[rr[inside], c[inside]]
        hit = inside & (d <= 0.0)
        out[active[hit]] = ra[hit]
        step = np.where(d > resolution, d - 0.5 * resolution, fine)
        r[active] = ra + step
        go = inside & ~hit & (r[active] <= range_max)
        active = active[go]
    out[out > range_max] = np.inf
    return out.reshape(len(poses), len(angles))


def noisy_ranges(true_ranges: np.ndarray, rng: np.random.Generator, *, sigma: float,
                 range_min: float, range_max: float, dropout: float = 0.01,
                 spurious: float = 0.003, far_dropout: float = 0.3,
                 mixed: float = 0.3) -> np.ndarray:
    """Measured ranges with the artefacts of a low-cost lidar (TurtleBot3 LDS-01).

    Gaussian noise; dropped beams (``dropout``, growing linearly to
    ``far_dropout`` between 70 % and 100 % of ``range_max``: weak far
    returns); short spurious returns (people, chair legs); and mixed pixels:
    at a depth edge between neighbouring beams (> 0.3 m) a beam returns, with
    probability ``mixed``, a range between the two surfaces.

    Parameters
    ----------
    true_ranges : ndarray of shape (N, B)
        Metres, ``inf`` = nothing in range; beams ordered by angle (wrapping).
    rng : numpy.random.Generator
    sigma : float
        Range noise, metres.
    range_min, range_max : float
        Sensor limits, metres.
    dropout, spurious, far_dropout, mixed : float
        Probabilities per beam.

    Returns
    -------
    ndarray of shape (N, B)
        Metres; ``inf`` = nothing within ``range_max``; ``nan`` = invalid
        reading (dropped or below ``range_min``), ignored by the mapper.
    """
    r = true_ranges + rng.normal(0.0, sigma, true_ranges.shape)
    here = np.nan_to_num(true_ranges, posinf=range_max)
    nxt = np.roll(here, -1, axis=1)
    edge = np.isfinite(true_ranges) & (np.abs(nxt - here) > 0.3)
    between = here + rng.random(here.shape) * (nxt - here)
    r = np.where(edge & (rng.random(here.shape) < mixed), between, r)
    u = rng.random(true_ranges.shape)
    short = rng.uniform(range_min, np.minimum(true_ranges, range_max))
    r = np.where(u < spurious, short, r)
    frac = np.clip((np.nan_to_num(true_ranges, posinf=0.0) / range_max - 0.7) / 0.3, 0.0, 1.0)
    p_drop = dropout + (far_dropout - dropout) * frac
    r = np.where((u >= spurious) & (u < spurious + p_drop), np.nan, r)
    r = np.where(r > range_max, np.inf, r)
    return np.where(r < range_min, np.nan, r)


@dataclass(frozen=True)
class GridSpec:
    """An OccupancyGrid's geometry: ``origin`` (x0, y0) of the lower-left corner, size, metres."""

    x0: float
    y0: float
    resolution: float
    rows: int
    cols: int


def grid_for(points: np.ndarray, resolution: float, margin: float = 0.5) -> GridSpec:
    """A grid aligned to multiples of ``resolution`` covering ``points`` (N, 2) plus ``margin`` m."""
    lo = np.floor((points.min(axis=0) - margin) / resolution) * resolution
    hi = np.ceil((points.max(axis=0) + margin) / resolution) * resolution
    cols, rows = np.round((hi - lo) / resolution).astype(int)
    return GridSpec(float(lo[0]), float(lo[1]), resolution, int(rows), int(cols))


def beam_endpoints(poses: np.ndarray, scans: Scans, max_urange: float) -> tuple[np.ndarray, ...]:
    """Beam start points, end points (m) and a hit flag, in the frame of ``poses``.

    Beams that returned nothing (``inf``) or beyond ``max_urange`` clear space
    up to ``max_urange`` without a hit (gmapping's ``maxUrange``); invalid
    readings (``nan``) are skipped.

    Returns
    -------
    start : ndarray (M, 2); end : ndarray (M, 2); hit : ndarray of bool (M,)
    """
    theta = (poses[:, 2:3] + scans.angles[None, :]).ravel()
    rng_ = scans.ranges.ravel()
    valid = ~np.isnan(rng_)
    hit = valid & (rng_ <= max_urange)
    length = np.where(hit, rng_, max_urange)[valid]
    theta = theta[valid]
    start = np.repeat(poses[:, :2], len(scans.angles), axis=0)[valid]
    end = start + length[:, None] * np.stack([np.cos(theta), np.sin(theta)], axis=1)
    return start, end, hit[valid]


def log_odds(start: np.ndarray, end: np.ndarray, hit: np.ndarray, spec: GridSpec,
             chunk: int = 2_000_000) -> tuple[np.ndarray, np.ndarray]:
    """Hit and pass-through counts of every cell, accumulated over all beams.

    Each beam is sampled every SAMPLE_STEP cells from its start to its end point; the
    cells it passes count one miss each (consecutive samples in the same cell
    count once, as a line-drawing mapper would); a hit beam counts its end
    cell as a hit instead. Beams are processed in chunks of about ``chunk``
    samples, all beams of a chunk at once.

    Parameters
    ----------
    start, end : ndarray of shape (M, 2)
        Beam start / end points in the grid's frame, metres.
    hit : ndarray of bool, shape (M,)
    spec : GridSpec

    Returns
    -------
    hits, misses : ndarray of int64, shape (rows, cols)
        OccupancyGrid order (row 0 = bottom).
    """
    step = SAMPLE_STEP * spec.resolution
    size = spec.rows * spec.cols
    misses = np.zeros(size, dtype=np.int64)
    vec = end - start
    length = np.linalg.norm(vec, axis=1)
    unit = vec / np.maximum(length, 1e-12)[:, None]
    end_cell = _cells(end[:, 0], end[:, 1], spec)
    n = np.floor(length / step).astype(np.int64) + 1
    bounds = np.searchsorted(np.cumsum(n), np.arange(chunk, n.sum() + chunk, chunk))
    lo = 0
    for hi in np.unique(np.concatenate([bounds, [len(n)]])):
        if hi <= lo:
            continue
        nn = n[lo:hi]
        beam = np.repeat(np.arange(lo, hi), nn)
        k = np.arange(int(nn.sum())) - np.repeat(np.cumsum(nn) - nn, nn)
        s = np.minimum(k * step, length[beam])
        cell = _cells(start[beam, 0] + s * unit[beam, 0], start[beam, 1] + s * unit[beam, 1], spec)
        new = np.ones(cell.shape, dtype=bool)
        new[1:] = (cell[1:] != cell[:-1]) | (beam[1:] != beam[:-1])
        keep = new & (cell >= 0) & ~(hit[beam] & (cell == end_cell[beam]))
        misses += np.bincount(cell[keep], minlength=size)
        lo = hi
    he = end_cell[hit]
    hits = np.bincount(he[he >= 0], minlength=size)
    return hits.reshape(spec.rows, spec.cols), misses.reshape(spec.rows, spec.cols)


def _cells(x: np.ndarray, y: np.ndarray, spec: GridSpec) -> np.ndarray:
    """Flat cell index of points (m), or -1 outside the grid."""
    c = np.floor((x - spec.x0) / spec.resolution).astype(np.int64)
    r = np.floor((y - spec.y0) / spec.resolution).astype(np.int64)
    ok = (c >= 0) & (c < spec.cols) & (r >= 0) & (r < spec.rows)
    return np.where(ok, r * spec.cols + c, -1)


def occupancy_grid(hits: np.ndarray, misses: np.ndarray) -> np.ndarray:
    """OccupancyGrid values from counts: ``100 * p`` with log odds ``hits*L_OCC + misses*L_FREE``.

    Returns
    -------
    ndarray of int8, same shape
        0..100, or -1 where no beam touched the cell.
    """
    lo = np.clip(hits * L_OCC + misses * L_FREE, -L_CLAMP, L_CLAMP)
    p = 1.0 / (1.0 + np.exp(-lo))
    grid = np.round(100.0 * p).astype(np.int8)
    return np.where((hits + misses) > 0, grid, np.int8(-1)).astype(np.int8)


def simulate_scans(clear: np.ndarray, resolution: float, poses: np.ndarray, angles: np.ndarray,
                   rng: np.random.Generator, *, range_min: float, range_max: float,
                   sigma: float, chunk: int = 1500) -> tuple[np.ndarray, np.ndarray]:
    """True and measured ranges of scans from true ``poses``, ``chunk`` scans at a time.

    Parameters
    ----------
    clear : ndarray of shape (H, W)
        Truth clearance map (m), row 0 = bottom, origin (0, 0).
    resolution : float
        Its cell size, metres.
    poses : ndarray of shape (N, 3)
        True sensor poses, world frame.
    angles : ndarray of shape (B,)
        Beam angles, radians.
    rng : numpy.random.Generator
    range_min, range_max, sigma : float
        Lidar limits and noise, metres (see :func:`noisy_ranges`).

    Returns
    -------
    true, measured : ndarray of float32, shape (N, B)
        Metres; ``inf`` no return, ``nan`` invalid (measured only).
    """
    true = np.empty((len(poses), len(angles)), dtype=np.float32)
    meas = np.empty_like(true)
    for i in range(0, len(poses), chunk):
        r = cast_rays(clear, resolution, poses[i:i + chunk], angles, range_max)
        true[i:i + chunk] = r
        meas[i:i + chunk] = noisy_ranges(r, rng, sigma=sigma, range_min=range_min,
                                         range_max=range_max)
    return true, meas


def map_scans(poses: np.ndarray, scans: Scans, max_urange: float, resolution: float,
              chunk: int = 1500) -> tuple[np.ndarray, np.ndarray, GridSpec]:
    """Log-odds counts of all scans mapped from ``poses``, on a grid fitted to what they saw.

    Two passes over chunks of ``chunk`` scans (bounded memory): the extent of
    all beam end points, then :func:`log_odds` accumulation.

    Parameters
    ----------
    poses : ndarray of shape (N, 3)
        Poses the mapper believes (SLAM estimate), SLAM frame.
    scans : Scans
        Measured ranges (N, B).
    max_urange : float
        Readings beyond it only clear space (gmapping ``maxUrange``), metres.
    resolution : float
        Grid cell size, metres.

    Returns
    -------
    hits, misses : ndarray of int64, shape (rows, cols)
        Row 0 = bottom.
    spec : GridSpec
    """
    lo = np.full(2, np.inf)
    hi = np.full(2, -np.inf)
    for i in range(0, len(poses), chunk):
        part = Scans(scans.angles, scans.ranges[i:i + chunk].astype(float))
        _, end, _ = beam_endpoints(poses[i:i + chunk], part, max_urange)
        pts = np.concatenate([poses[i:i + chunk, :2], end])
        lo = np.minimum(lo, pts.min(axis=0))
        hi = np.maximum(hi, pts.max(axis=0))
    spec = grid_for(np.stack([lo, hi]), resolution)
    hits = np.zeros((spec.rows, spec.cols), dtype=np.int64)
    misses = np.zeros_like(hits)
    for i in range(0, len(poses), chunk):
        part = Scans(scans.angles, scans.ranges[i:i + chunk].astype(float))
        start, end, hit = beam_endpoints(poses[i:i + chunk], part, max_urange)
        h, m = log_odds(start, end, hit, spec)
        hits += h
        misses += m
    return hits, misses, spec


def beam_angles(count: int) -> np.ndarray:
    """Beam angles of a 360 degree scan with ``count`` beams, radians, from 0."""
    return np.arange(count) * (2.0 * math.pi / count)
