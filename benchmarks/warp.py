"""Benchmark: the thesis map warp and ``--warp fast`` against cv2.warpAffine.

Each case warps an office-like trinary map (rooms, corridors, doors, furniture,
SLAM-like speckle, unknown outside the building) of N x N pixels by a rotation
of 23 degrees and a scale of 1.37 onto the enlarged canvas, and reports

- the time of ``warp_map(method="thesis")``, ``warp_map(method="fast")`` and
  the reference ``cv2.warpAffine(INTER_LINEAR)`` (same canvas, default cv2
  threads), best of ``--repeat`` runs taken round-robin in one process, and
  the ratios to the reference. ``thesis`` / ``fast`` run the keep wall rule
  on the compiled engine (``engine="compiled"``, numba loaded by the warm-up);
  ``thesis np`` / ``fast np`` on the numpy engine (``engine="numpy"``), which
  ``engine="auto"`` takes in a fresh process on plans under
  ``mapcal.warp.COMPILED_MIN_PIXELS_SOLVER`` / ``_SCATTER`` source pixels;
- the peak memory of each, as the resident-set high-water mark of a fresh
  subprocess per case minus the same process's high-water mark just before
  the warp (tracemalloc does not see cv2's allocations);
- the agreement with the reference ``classify(cv2.warpAffine(gray,
  INTER_LINEAR, borderValue=205))``: same class among cells known in both,
  among cells the reference knows, and the overlap of the known sets;
- the wall rule against its plain definition (``walls="average"`` with every
  cell that :func:`mapcal.warp.wall_cells` finds written as occupied): wall
  cells lost and cells made occupied beyond it (both must be 0: the fast keep
  rule is exact), and the cells where the two engines differ (must be 0).

Run: ``python benchmarks/warp.py`` (sizes 1000 2000 4000) or
``python benchmarks/warp.py --sizes 500 1000`` for a quick run;
``python benchmarks/warp.py --map thin --sizes 4000 --scales 0.1 0.17 0.3 0.5 0.7 0.9``
for the thin-wall plan shrunk at several scales.
"""

from __future__ import annotations

import argparse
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
        for y0, y1 in zip(cells_y[:-1], cells_y[1:], strict=True):
            d = int(rng.integers(y0 + 8, max(y0 + 9, y1 - 24)))
            img[d:d + 16, int(x) - 2:int(x) + 3] = 254
    for y in ys:
        for x0, x1 in zip(cells_x[:-1], cells_x[1:], strict=True):
            d = int(rng.integers(x0 + 8, max(x0 + 9, x1 - 24)))
            img[int(y) - 2:int(y) + 3, d:d + 16] = 254
    # furniture and unknown blobs (SLAM shadows)
    n_obj = (size // 40) ** 2 // 4
    cx = rng.integers(m + 10, size - m - 30, n_obj)
    cy = rng.integers(m + 10, size - m - 30, n_obj)
    wh = rng.integers(6, 24, (n_obj, 2))
    kind = rng.random(n_obj)
    for x, y, (w, h), k in zip(cx, cy, wh, kind, strict=True):
        value = 0 if k < 0.7 else 205
        cv2.rectangle(img, (int(x), int(y)), (int(x + w), int(y + h)), value, -1)
    # occupied speckle inside the building, like lidar noise
    n_sp = size * size // 4000
    sx = rng.integers(m, size - m, n_sp)
    sy = rng.integers(m, size - m, n_sp)
    img[sy, sx] = 0
    return img


def thin_wall_plan(size: int, seed: int = 0) -> np.ndarray:
    """A drawn floor plan of size x size px: white paper, walls 1-3 px thick at any angle, text.

    The hard case for shrinking (e.g. ``--scale 0.17``: a 0.0085 m/px drawing onto a
    0.05 m/px map, as the Open-RMF office): the thesis average and bilinear
    interpolation lose such walls, the ``keep`` wall rule must not.
    """
    rng = np.random.default_rng(seed)
    img = np.full((size, size), 255, np.uint8)
    for _ in range(size // 8):
        x0, y0 = rng.integers(0, size, 2)
        length = rng.integers(size // 40, size // 6)
        angle = rng.uniform(0, np.pi)
        x1, y1 = int(x0 + length * np.cos(angle)), int(y0 + length * np.sin(angle))
        cv2.line(img, (int(x0), int(y0)), (x1, y1), 0, int(rng.integers(1, 4)))
    for _ in range(size // 40):
        x, y = rng.integers(0, size - 200, 2)
        cv2.putText(img, "ROOM 101", (int(x), int(y) + 40), cv2.FONT_HERSHEY_SIMPLEX, 1.2, 0, 2)
    return img


def case_matrix(size: int, angle_deg: float = ANGLE_DEG, scale: float = SCALE
                ) -> tuple[np.ndarray, tuple[int, int]]:
    from mapcal.warp import enlarged_canvas, rotation_about_centre

    rot = rotation_about_centre((size, size), math.radians(angle_deg))
    return enlarged_canvas((size, size), np.diag([scale, scale, 1.0]) @ rot)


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


def _implementations(size: int, angle_deg: float, scale: float, kind: str = "office"
                     ) -> tuple[np.ndarray, dict[str, object]]:
    from mapcal.warp import warp_map

    gray = office_map(size) if kind == "office" else thin_wall_plan(size)
    mat, out_shape = case_matrix(size, angle_deg, scale)
    inverse = np.linalg.inv(mat)[:2]

    def reference() -> np.ndarray:
        return cv2.warpAffine(gray, inverse, (out_shape[1], out_shape[0]),
                              flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                              borderMode=cv2.BORDER_CONSTANT, borderValue=205)

    return gray, {
        "cv2": reference,
        "thesis": lambda: warp_map(gray, mat, out_shape, method="thesis", engine="compiled"),
        "fast": lambda: warp_map(gray, mat, out_shape, method="fast", engine="compiled"),
        "thesis_np": lambda: warp_map(gray, mat, out_shape, method="thesis", engine="numpy"),
        "fast_np": lambda: warp_map(gray, mat, out_shape, method="fast", engine="numpy"),
    }


def peak_memory(size: int, which: str, angle_deg: float = ANGLE_DEG, scale: float = SCALE,
                kind: str = "office") -> float:
    """Peak RSS growth (MiB) of one call (run in a fresh subprocess)."""
    _, impl = _implementations(size, angle_deg, scale, kind)
    _reset_peak()
    before = _peak_rss_mib()
    out = impl[which]()
    peak = _peak_rss_mib() - before
    del out
    return peak


def timings(size: int, repeat: int, angle_deg: float = ANGLE_DEG, scale: float = SCALE,
            kind: str = "office") -> dict[str, float]:
    """Best-of-``repeat`` wall time and process CPU time (ms, all threads) of each
    implementation, interleaved round-robin so that load from other processes hits
    all of them alike (keys ``name`` and ``name_cpu``)."""
    _, impl = _implementations(size, angle_deg, scale, kind)
    best = {name: math.inf for name in impl}
    cpu = {name: math.inf for name in impl}
    for call in impl.values():   # warm-up
        call()
    for _ in range(repeat):
        for name, call in impl.items():
            t0, c0 = time.perf_counter(), time.process_time()
            out = call()
            best[name] = min(best[name], time.perf_counter() - t0)
            cpu[name] = min(cpu[name], time.process_time() - c0)
            del out
    result = {name: 1e3 * t for name, t in best.items()}
    result.update({f"{name}_cpu": 1e3 * t for name, t in cpu.items()})
    return result


def agreement(size: int, angle_deg: float = ANGLE_DEG, scale: float = SCALE,
              kind: str = "office") -> dict[str, float]:
    """Agreement of thesis and fast with the cv2 reference, re-thresholded.

    ``both``: % of cells known in both results with the same class;
    ``ref``: % of the cells the reference knows that get the same class;
    ``overlap``: % of cells known in either result that are known in both.
    """
    from mapcal.warp import classify, wall_cells, warp_map
    from mapcal.warp.classes import code_lut

    gray, impl = _implementations(size, angle_deg, scale, kind)
    ref = classify(impl["cv2"](), 0.65, 0.196)
    mat, out_shape = case_matrix(size, angle_deg, scale)
    held = wall_cells(code_lut(0.65, 0.196, False)[gray], mat, out_shape)
    result = {}
    for method in ("thesis", "fast"):
        got = classify(impl[method](), 0.65, 0.196)
        both = (got != -1) & (ref != -1)
        either = (got != -1) | (ref != -1)
        known_ref = ref != -1
        result[f"{method}_both"] = 100.0 * float(np.mean(got[both] == ref[both]))
        result[f"{method}_ref"] = 100.0 * float(np.mean(got[known_ref] == ref[known_ref]))
        result[f"{method}_overlap"] = 100.0 * np.count_nonzero(both) / np.count_nonzero(either)
        result[f"{method}_walls"] = 100.0 * float(np.mean(got[held] == 1))
        # the keep rule against its definition: the method's average with held cells occupied
        exact = warp_map(gray, mat, out_shape, method=method, walls="average")
        exact[held] = 0
        keep = impl[method]()
        result[f"{method}_lost"] = float(np.count_nonzero((exact == 0) & (keep != 0)))
        result[f"{method}_extra"] = float(np.count_nonzero((exact != 0) & (keep == 0)))
        result[f"{method}_other"] = float(np.count_nonzero(exact != keep))
        result[f"{method}_engines"] = float(np.count_nonzero(impl[f"{method}_np"]() != keep))
    result["cv2_walls"] = 100.0 * float(np.mean(ref[held] == 1))
    return result


def _subprocess(size: int, which: str, angle_deg: float, scale: float, kind: str) -> float:
    code = (f"import sys; sys.path.insert(0, {sys.path[0]!r}); import warp as b; "
            f"print(b.peak_memory({size}, {which!r}, {angle_deg!r}, {scale!r}, {kind!r}))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    return float(proc.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 2000, 4000],
                        help="map side lengths in pixels (default 1000 2000 4000)")
    parser.add_argument("--repeat", type=int, default=5, help="timed runs per case (best kept)")
    parser.add_argument("--angle", type=float, default=ANGLE_DEG, help="rotation, degrees (23)")
    parser.add_argument("--scale", type=float, default=SCALE, help="scale factor (1.37)")
    parser.add_argument("--scales", type=float, nargs="+", default=None,
                        help="several scale factors, one table row each (overrides --scale)")
    parser.add_argument("--map", choices=["office", "thin"], default="office",
                        help="office: SLAM-like trinary map; thin: a drawn plan with 1-3 px walls "
                             "and text (use with --scale 0.17: shrinking keeps every wall cell)")
    args = parser.parse_args(argv)
    scales = args.scales or [args.scale]
    print(f"warp benchmark: {args.map} map N x N, rotation {args.angle} deg, scale "
          f"{' '.join(str(x) for x in scales)}, cv2 {cv2.__version__}, "
          f"cv2 threads {cv2.getNumThreads()}")
    header = (f"{'N':>5} {'scale':>5} {'canvas':>11} {'cv2 ms':>7} {'thesis ms':>9} {'ratio':>6} "
              f"{'fast ms':>7} {'ratio':>6} {'cpu ratio t/f':>13} {'thesis np ms':>12} "
              f"{'ratio':>6} {'fast np ms':>10} {'ratio':>6} {'cv2 MiB':>7} "
              f"{'thesis MiB':>10} {'fast MiB':>8} {'np t/f MiB':>10} "
              f"{'thesis both/ref/overlap %':>25} {'fast both/ref/overlap %':>23}")
    print(header)
    for size, scale in ((n, x) for n in args.sizes for x in scales):
        mem = {w: _subprocess(size, w, args.angle, scale, args.map)
               for w in ("cv2", "thesis", "fast", "thesis_np", "fast_np")}
        ms = timings(size, args.repeat, args.angle, scale, args.map)
        agree = agreement(size, args.angle, scale, args.map)
        _, out_shape = case_matrix(size, args.angle, scale)
        ref, ref_cpu = ms["cv2"], ms["cv2_cpu"]
        cpu = f"{ms['thesis_cpu'] / ref_cpu:.2f}/{ms['fast_cpu'] / ref_cpu:.2f}"
        t_agree = "/".join(f"{agree['thesis_' + k]:.2f}" for k in ("both", "ref", "overlap"))
        f_agree = "/".join(f"{agree['fast_' + k]:.2f}" for k in ("both", "ref", "overlap"))
        print(f"{size:>5} {scale:>5.2f} {out_shape[0]:>5}x{out_shape[1]:<5} {ref:>7.1f} "
              f"{ms['thesis']:>9.1f} {ms['thesis'] / ref:>6.2f} "
              f"{ms['fast']:>7.1f} {ms['fast'] / ref:>6.2f} {cpu:>13} "
              f"{ms['thesis_np']:>12.1f} {ms['thesis_np'] / ref:>6.2f} "
              f"{ms['fast_np']:>10.1f} {ms['fast_np'] / ref:>6.2f} "
              f"{mem['cv2']:>7.0f} {mem['thesis']:>10.0f} {mem['fast']:>8.0f} "
              f"{mem['thesis_np']:>4.0f}/{mem['fast_np']:<5.0f} "
              f"{t_agree:>25} {f_agree:>23}", flush=True)
        print(f"      wall-holding cells kept as walls: thesis {agree['thesis_walls']:.1f} %, "
              f"fast {agree['fast_walls']:.1f} %, plain cv2 {agree['cv2_walls']:.1f} %; keep rule vs "
              f"its definition: thesis {agree['thesis_lost']:.0f} lost / "
              f"{agree['thesis_extra']:.0f} extra / {agree['thesis_other']:.0f} differing cells, "
              f"fast {agree['fast_lost']:.0f} / {agree['fast_extra']:.0f} / "
              f"{agree['fast_other']:.0f}; numpy vs compiled engine: thesis "
              f"{agree['thesis_engines']:.0f}, fast {agree['fast_engines']:.0f} differing cells",
              flush=True)
    print("thesis / fast = the keep rule on the compiled engine (numba, loaded before timing); "
          "thesis np / fast np = the numpy engine (what engine='auto' runs in a fresh process "
          "below mapcal.warp.COMPILED_MIN_PIXELS_*);\n"
          "ratio = wall time / cv2.warpAffine(INTER_LINEAR) on the same canvas (best of "
          f"{args.repeat}); cpu ratio = the same for process CPU time (thesis/fast, compiled);\n"
          "MiB = peak RSS growth of one call in a fresh process; agreement with cv2 re-thresholded:"
          " 'both' = same class among cells known in both, 'ref' = among cells cv2 knows,\n"
          "'overlap' = cells known in both / known in either")
    return 0


if __name__ == "__main__":
    sys.exit(main())
