"""Benchmark: the thesis map warp and ``--warp fast`` against cv2.warpAffine.

Each case warps an office-like trinary map (rooms, corridors, doors, furniture,
SLAM-like speckle, unknown outside the building) of N x N pixels by a rotation
of 23 degrees and a scale of 1.37 onto the enlarged canvas, and reports

- the time of ``warp_map(method="thesis")``, ``warp_map(method="fast")`` and
  the reference ``cv2.warpAffine(INTER_LINEAR)`` (same canvas, default cv2
  threads), best of ``--repeat`` runs, and the ratios to the reference;
- the peak memory of each, as the resident-set high-water mark of a fresh
  subprocess per case minus the same process's high-water mark just before
  the warp (tracemalloc does not see cv2's allocations);
- the agreement: % of known cells (known in either result) classed the same
  as the reference, ``classify(cv2.warpAffine(gray, INTER_LINEAR,
  borderValue=205))``.

Run: ``python benchmarks/warp.py`` (sizes 1000 2000 4000) or
``python benchmarks/warp.py --sizes 500 1000`` for a quick run.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time

import cv2
import numpy as np

ANGLE_DEG = 23.0
SCALE = 1.37


def office_map(size: int, seed: int = 0) -> np.ndarray:
    """An office-like map_saver image (0 occupied, 254 free, 205 unknown) of size x size px.

    A building (free) inside unknown surroundings, outer walls 4 px thick, a
    grid of rooms about 80-120 px wide with 3 px walls and 16 px doors,
    furniture blocks, a few occupied speckles and unknown blobs like a SLAM map.
    """
    rng = np.random.default_rng(seed)
    img = np.full((size, size), 205, np.uint8)
    m = size // 20
    cv2.rectangle(img, (m, m), (size - m, size - m), 254, -1)
    cv2.rectangle(img, (m, m), (size - m, size - m), 0, 4)
    xs = np.cumsum(rng.integers(80, 121, size // 60)) + m
    ys = np.cumsum(rng.integers(80, 121, size // 60)) + m
    xs, ys = xs[xs < size - m - 40], ys[ys < size - m - 40]
    for x in xs:
        cv2.line(img, (int(x), m), (int(x), size - m), 0, 3)
    for y in ys:
        cv2.line(img, (m, int(y)), (size - m, int(y)), 0, 3)
    # doors: gaps in every wall segment between crossings
    cells_x = np.concatenate([[m], xs, [size - m]])
    cells_y = np.concatenate([[m], ys, [size - m]])
    for x in xs:
        for y0, y1 in zip(cells_y[:-1], cells_y[1:]):
            d = int(rng.integers(y0 + 8, max(y0 + 9, y1 - 24)))
            img[d:d + 16, int(x) - 2:int(x) + 3] = 254
    for y in ys:
        for x0, x1 in zip(cells_x[:-1], cells_x[1:]):
            d = int(rng.integers(x0 + 8, max(x0 + 9, x1 - 24)))
            img[int(y) - 2:int(y) + 3, d:d + 16] = 254
    # furniture and unknown blobs (SLAM shadows)
    n_obj = (size // 40) ** 2 // 4
    cx = rng.integers(m + 10, size - m - 30, n_obj)
    cy = rng.integers(m + 10, size - m - 30, n_obj)
    wh = rng.integers(6, 24, (n_obj, 2))
    kind = rng.random(n_obj)
    for x, y, (w, h), k in zip(cx, cy, wh, kind):
        value = 0 if k < 0.7 else 205
        cv2.rectangle(img, (int(x), int(y)), (int(x + w), int(y + h)), value, -1)
    # occupied speckle inside the building, like lidar noise
    n_sp = size * size // 4000
    sx = rng.integers(m, size - m, n_sp)
    sy = rng.integers(m, size - m, n_sp)
    img[sy, sx] = 0
    return img


def case_matrix(size: int) -> tuple[np.ndarray, tuple[int, int]]:
    from mapcal.warp import enlarged_canvas, rotation_about_centre

    rot = rotation_about_centre((size, size), math.radians(ANGLE_DEG))
    return enlarged_canvas((size, size), np.diag([SCALE, SCALE, 1.0]) @ rot)


def _peak_rss_mib() -> float:
    with open("/proc/self/status", encoding="ascii") as fh:
        for line in fh:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def _reset_peak() -> None:
    try:   # Linux: writing 5 to clear_refs resets VmHWM to the current RSS
        with open("/proc/self/clear_refs", "w", encoding="ascii") as fh:
            fh.write("5")
    except OSError:
        pass


def run_one(size: int, which: str, repeat: int) -> dict[str, float]:
    """Time one implementation on one size in this process (called in a subprocess)."""
    from mapcal.warp import warp_map

    gray = office_map(size)
    mat, out_shape = case_matrix(size)
    inverse = np.linalg.inv(mat)[:2]

    def call() -> np.ndarray:
        if which == "cv2":
            return cv2.warpAffine(gray, inverse, (out_shape[1], out_shape[0]),
                                  flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                                  borderMode=cv2.BORDER_CONSTANT, borderValue=205)
        return warp_map(gray, mat, out_shape, method=which)

    _reset_peak()
    before = _peak_rss_mib()
    out = call()
    peak = _peak_rss_mib() - before
    del out
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = call()
        times.append(time.perf_counter() - t0)
        del out
    return {"time_ms": 1e3 * min(times), "peak_mib": peak}


def agreement(size: int) -> dict[str, float]:
    """% of known cells classed as the cv2 reference, for thesis and fast."""
    from mapcal.warp import classify, warp_map

    gray = office_map(size)
    mat, out_shape = case_matrix(size)
    inverse = np.linalg.inv(mat)[:2]
    ref = cv2.warpAffine(gray, inverse, (out_shape[1], out_shape[0]),
                         flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                         borderMode=cv2.BORDER_CONSTANT, borderValue=205)
    ref_cls = classify(ref, 0.65, 0.196)
    result = {}
    for method in ("thesis", "fast"):
        got = classify(warp_map(gray, mat, out_shape, method=method), 0.65, 0.196)
        known = (got != -1) | (ref_cls != -1)
        result[method] = 100.0 * float(np.mean(got[known] == ref_cls[known]))
        result[f"{method}_known"] = int(np.count_nonzero(got != -1))
    result["source_known"] = int(np.count_nonzero(classify(gray, 0.65, 0.196) != -1))
    return result


def _subprocess(size: int, which: str, repeat: int) -> dict[str, float]:
    code = (f"import json, sys; sys.path.insert(0, {sys.path[0]!r}); import warp as b; "
            f"print(json.dumps(b.run_one({size}, {which!r}, {repeat})))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 2000, 4000],
                        help="map side lengths in pixels (default 1000 2000 4000)")
    parser.add_argument("--repeat", type=int, default=5, help="timed runs per case (best kept)")
    args = parser.parse_args(argv)
    print(f"warp benchmark: office map N x N, rotation {ANGLE_DEG} deg, scale {SCALE}, "
          f"cv2 {cv2.__version__}, cv2 threads {cv2.getNumThreads()}")
    header = (f"{'N':>5} {'canvas':>11} {'cv2 ms':>8} {'thesis ms':>10} {'ratio':>6} "
              f"{'fast ms':>8} {'ratio':>6} {'cv2 MiB':>8} {'thesis MiB':>10} {'fast MiB':>9} "
              f"{'agree thesis %':>14} {'agree fast %':>12}")
    print(header)
    for size in args.sizes:
        res = {w: _subprocess(size, w, args.repeat) for w in ("cv2", "thesis", "fast")}
        agree = agreement(size)
        _, out_shape = case_matrix(size)
        ref = res["cv2"]["time_ms"]
        print(f"{size:>5} {out_shape[0]:>5}x{out_shape[1]:<5} {ref:>8.1f} "
              f"{res['thesis']['time_ms']:>10.1f} {res['thesis']['time_ms'] / ref:>6.2f} "
              f"{res['fast']['time_ms']:>8.1f} {res['fast']['time_ms'] / ref:>6.2f} "
              f"{res['cv2']['peak_mib']:>8.0f} {res['thesis']['peak_mib']:>10.0f} "
              f"{res['fast']['peak_mib']:>9.0f} {agree['thesis']:>14.3f} {agree['fast']:>12.3f}",
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
