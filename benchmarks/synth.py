"""Benchmark: one default ``mapcal synth`` scenario, and its two hot loops against references.

Run ``python benchmarks/synth.py``. Prints

1. the wall time of one default scenario (20 x 15 m, 0.05 m map, 3 lights),
   generated and written, median of 3 runs (target: < 15 s on 2 cores);
2. ray casting: our sphere tracing on the clearance map vs. a fixed-step
   march (numpy, step = truth_res / 2) of the same beams: times, ratio and
   the range agreement;
3. log-odds mapping: our all-beams ``np.bincount`` accumulation vs. a Python
   loop drawing each beam with ``skimage.draw.line`` (Bresenham), on a subset
   of scans: times per beam, ratio and the agreement of the resulting
   free / occupied / unknown classes.

scikit-image is needed only here (``pip install scikit-image``).
"""

from __future__ import annotations

import math
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from mapcal.synth import SynthParams, generate, lidar, write_scenario
from mapcal.synth.tour import clearance_map
from mapcal.synth.world import build_world, rasterize

try:
    from skimage.draw import line as sk_line
except ImportError:  # pragma: no cover - the mapping comparison is skipped then
    sk_line = None


def time_default(runs: int = 3) -> float:
    """Median seconds to generate and write the default scenario."""
    times = []
    for _ in range(runs):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            write_scenario(generate(SynthParams()), Path(tmp))
            times.append(time.perf_counter() - t0)
    return statistics.median(times)


def march_fixed(occ: np.ndarray, res: float, poses: np.ndarray, angles: np.ndarray,
                range_max: float) -> np.ndarray:
    """Reference ray casting: sample every beam every res/2 up to range_max (vectorised)."""
    step = res / 2
    s = np.arange(step, range_max + step, step)
    out = np.full((len(poses), len(angles)), np.inf)
    for i0 in range(0, len(poses), 20):
        p = poses[i0:i0 + 20]
        th = p[:, 2:3] + angles[None, :]
        x = p[:, 0:1, None] + np.cos(th)[..., None] * s
        y = p[:, 1:2, None] + np.sin(th)[..., None] * s
        c = np.clip(np.floor(x / res).astype(int), 0, occ.shape[1] - 1)
        r = np.clip(np.floor(y / res).astype(int), 0, occ.shape[0] - 1)
        hit = occ[r, c]
        first = hit.argmax(axis=-1)
        any_hit = hit.any(axis=-1)
        out[i0:i0 + 20] = np.where(any_hit, s[first], np.inf)
    return out


def reference_counts(start: np.ndarray, end: np.ndarray, hit: np.ndarray,
                     spec: lidar.GridSpec) -> tuple[np.ndarray, np.ndarray]:
    """Reference mapper: one Bresenham line per beam, in a Python loop."""
    hits = np.zeros((spec.rows, spec.cols), np.int64)
    misses = np.zeros((spec.rows, spec.cols), np.int64)
    cs = np.floor((start[:, 0] - spec.x0) / spec.resolution).astype(int)
    rs = np.floor((start[:, 1] - spec.y0) / spec.resolution).astype(int)
    ce = np.floor((end[:, 0] - spec.x0) / spec.resolution).astype(int)
    re = np.floor((end[:, 1] - spec.y0) / spec.resolution).astype(int)
    for i in range(len(start)):
        rr, cc = sk_line(rs[i], cs[i], re[i], ce[i])
        misses[rr[:-1], cc[:-1]] += 1
        if hit[i]:
            hits[rr[-1], cc[-1]] += 1
        else:
            misses[rr[-1], cc[-1]] += 1
    return hits, misses


def classes(grid: np.ndarray) -> np.ndarray:
    """0 free, 1 occupied, 2 unknown (map_saver's thresholds)."""
    return np.where(grid < 0, 2, np.where(grid >= 65, 1, np.where(grid <= 25, 0, 2)))


def main() -> int:
    p = SynthParams()
    total = time_default()
    print(f"default scenario (20 x 15 m, 0.05 m, 3 lights), generate + write: {total:.2f} s "
          f"(median of 3; target < 15 s)")

    rng = np.random.default_rng(0)
    world = build_world(rng, p.width, p.height)
    occ = rasterize(world, p.truth_resolution)
    clear = clearance_map(occ, p.truth_resolution)
    free = np.argwhere(clear > 0.4)
    pick = free[rng.choice(len(free), 300, replace=False)]
    poses = np.column_stack([(pick[:, 1] + 0.5) * p.truth_resolution,
                             (pick[:, 0] + 0.5) * p.truth_resolution,
                             rng.uniform(-math.pi, math.pi, len(pick))])
    angles = lidar.beam_angles(p.lidar_beams)
    t0 = time.perf_counter()
    ours = lidar.cast_rays(clear, p.truth_resolution, poses, angles, p.range_max)
    t_ours = time.perf_counter() - t0
    t0 = time.perf_counter()
    ref = march_fixed(occ, p.truth_resolution, poses, angles, p.range_max)
    t_ref = time.perf_counter() - t0
    both = np.isfinite(ours) & np.isfinite(ref)
    agree = np.mean(np.isfinite(ours) == np.isfinite(ref))
    print(f"ray casting, {ours.size} beams: sphere tracing {t_ours * 1e3:.0f} ms, fixed-step march "
          f"{t_ref * 1e3:.0f} ms, ratio {t_ref / t_ours:.1f}x; hit/no-hit agree on {agree:.2%}, "
          f"median |dr| {np.median(np.abs(ours[both] - ref[both])) * 1e3:.1f} mm")

    if sk_line is None:
        print("log-odds mapping comparison skipped: it needs scikit-image "
              "(pip install scikit-image) for the reference mapper")
        return 0
    scans = lidar.Scans(angles, lidar.noisy_ranges(ours[:40], rng, sigma=p.range_sigma,
                                                   range_min=p.range_min, range_max=p.range_max))
    start, end, hit = lidar.beam_endpoints(poses[:40], scans, p.range_max - 0.5)
    spec = lidar.grid_for(np.concatenate([start, end]), p.resolution)
    t0 = time.perf_counter()
    h1, m1 = lidar.log_odds(start, end, hit, spec)
    t_ours = time.perf_counter() - t0
    t0 = time.perf_counter()
    h2, m2 = reference_counts(start, end, hit, spec)
    t_ref = time.perf_counter() - t0
    c1, c2 = classes(lidar.occupancy_grid(h1, m1)), classes(lidar.occupancy_grid(h2, m2))
    known = (h2 + m2) >= 10
    print(f"log-odds mapping, {len(start)} beams: bincount {t_ours / len(start) * 1e6:.2f} us/beam, "
          f"per-beam skimage.draw.line loop {t_ref / len(start) * 1e6:.2f} us/beam, ratio "
          f"{t_ref / t_ours:.1f}x; same class on {np.mean(c1[known] == c2[known]):.1%} of "
          f"cells the reference touched >= 10 times; pass-throughs {m1.sum() / m2.sum():.2f}x "
          "the reference's (a beam also counts the cells it clips diagonally)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
