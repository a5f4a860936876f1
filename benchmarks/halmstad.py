"""Held-out accuracy on real floor plans and sensor maps: the Halmstad Robot Maps correspondences.

Data: ``../shared/data/alignment/halmstad-robot-maps/`` (GPL-3.0, read in place,
never copied; see its SOURCE.md). Each of the 36 sensor->layout pairs has 20-60
hand-labelled corresponding key points (wall corners), about 10 px of
annotation noise and a few wrong labels. No metres-per-pixel is stated, so
errors are in sensor-map pixels and relative to the spread of the key points.

For every pair and landmark count k, ``--draws`` random subsets of k
correspondences play the landmarks (layout pixel -> sensor pixel, as
``mapcal calibrate`` fits them); all other correspondences are held out and
scored by their distance from the fitted transform. Methods: thesis, lsq,
ransac (inlier threshold 40 px; falls back to lsq below 4 landmarks, as the
pipeline does); models: similarity, axis-scale and auto (mapcal's choice rule,
:func:`mapcal.calibrate.choose_model`, with ``--noise-px`` as the known key
point noise floor; the default 10 px is the annotation noise SOURCE.md measures, as
the pipeline uses the VLP noise level, 2 cm). With a floor below the real noise
(e.g. ``--noise-px 5``) auto sometimes fits noise with 3 landmarks (about 4 %
worse than similarity at k = 3 in our runs).

Run::

    python benchmarks/halmstad.py                 # all pairs, k = 2 3 5 8, 20 draws
    python benchmarks/halmstad.py --draws 5       # quicker
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

from mapcal.calibrate import aspect_undetermined, choose_model, map_aspect_fit
from mapcal.errors import CalibrationError
from mapcal.gridmap import OccupancyMap
from mapcal.imageio import read_gray_image
from mapcal.layout import Layout
from mapcal.robust import ransac
from mapcal.transform import AxisScaleTransform, SimilarityTransform, ThesisTransform

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "alignment" / "halmstad-robot-maps"
CLASSES = {"similarity": SimilarityTransform, "axis-scale": AxisScaleTransform}
RANSAC_PX = 40.0


def fit(method: str, model: str, src: np.ndarray, dst: np.ndarray, noise_px: float):
    """Fit layout px -> sensor px like the pipeline; returns (transform, model used)."""
    if model == "auto":
        model = choose_model(src, dst, [str(i) for i in range(len(src))], noise_px)[0]
    if method == "thesis":
        return ThesisTransform.from_estimate(src, dst, isotropic=model == "similarity"), model
    cls = CLASSES[model]
    if method == "ransac" and len(src) >= 4 and len(src) > cls.min_samples:
        return ransac((src, dst), cls, cls.min_samples, RANSAC_PX, max_trials=2000, rng=0)[0], model
    return cls.from_estimate(src, dst), model


def load_maps(root: Path, pair: dict) -> tuple[Layout, OccupancyMap]:
    """The pair's layout (composited over white) and sensor map as mapcal values."""
    gray, alpha = read_gray_image(root / pair["layout_image"])
    if alpha is not None:
        a = alpha.astype(np.float32) / 255.0
        gray = np.rint(gray * a + 255.0 * (1.0 - a)).astype(np.uint8)
    layout = Layout(image=gray, path=root / pair["layout_image"], nominal_resolution=None,
                    occupied_thresh=0.65, free_thresh=0.196, landmarks=(), labels=())
    sensor_gray, _ = read_gray_image(root / pair["sensor_image"])
    # no m/px is known; 0.05 only sets the 0.3 m wall-distance cap to 6 px
    return layout, OccupancyMap(image=sensor_gray, resolution=0.05)


def aspect_rows(root: Path, pairs: dict, ks: list[int], draws: int, rng: np.random.Generator) -> None:
    """Held-out error of lsq with the map-content aspect search (``--model auto`` with
    landmarks that cannot fix two scales) against plain similarity, same subsets."""
    print("\nMap-content aspect search (lsq, auto; layout walls onto sensor walls), same subsets "
          "for both columns:\n")
    print("| k | subsets | aspect used | similarity median px | with aspect median px "
          "| 95th px sim / aspect |")
    print("|---|---|---|---|---|---|")
    for k in ks:
        e_sim, e_asp, used, total = [], [], 0, 0
        for pair in pairs.values():
            layout_img, sensor_map = load_maps(root, pair)
            lay = np.asarray(pair["layout_col_row"], dtype=float)
            sen = np.asarray(pair["sensor_col_row"], dtype=float)
            for _ in range(draws):
                pick = rng.choice(len(lay), size=k, replace=False)
                held = np.setdiff1d(np.arange(len(lay)), pick)
                names = [str(i) for i in pick]
                sim = SimilarityTransform.from_estimate(lay[pick], sen[pick])
                best = sim
                if aspect_undetermined(lay[pick], sen[pick], names) is not None:
                    found = map_aspect_fit(layout_img, sensor_map, lay[pick], sen[pick])
                    if found is not None:
                        best, used = found[0], used + 1
                total += 1
                e_sim.append(sim.residuals(lay[held], sen[held]))
                e_asp.append(best.residuals(lay[held], sen[held]))
        a, b = np.concatenate(e_sim), np.concatenate(e_asp)
        print(f"| {k} | {total} | {used} | {np.median(a):.1f} | {np.median(b):.1f} | "
              f"{np.percentile(a, 95):.1f} / {np.percentile(b, 95):.1f} |")


def refine_rows(root: Path, pairs: dict, k: int, draws: int, noise_px: float,
                rng: np.random.Generator, smooth: bool = False) -> None:
    """Held-out error of lsq (landmarks only) against lsq + wall refinement, same subsets.

    The refinement is mapcal's (:func:`mapcal.refine.refine_on_walls`): the plan's wall faces
    laid on the sensor map's obstacles, regularised by the k landmarks at ``noise_px``. With
    ``smooth``, also the smooth non-rigid stage (:class:`mapcal.refine.SmoothTransform`), kept
    only when held-out walls support it. Reference columns: a similarity and a quadratic
    (6 + 6 parameters) fitted to all of the pair's labelled points, scored on the same
    held-out points (in-sample for them, so the best such a model can do).
    """
    from mapcal.refine import plan_wall_points, refine_on_walls

    print(f"\nWall refinement (lsq, auto, k = {k}; key-point noise {noise_px:g} px), same subsets "
          "for all columns:\n")
    extra = " smooth applied | smooth median px |" if smooth else ""
    print(f"| pair | subsets | applied | landmarks only median px | refined median px | ratio |"
          f"{extra} all-point similarity px | all-point quadratic px |")
    print("|---|---|---|---|---|---|" + ("---|---|" if smooth else "") + "---|---|")
    all_a, all_b, all_s, all_sim, all_q, worse, worse_s = [], [], [], [], [], [], []
    for name, pair in pairs.items():
        layout_img, sensor_map = load_maps(root, pair)
        walls = plan_wall_points(layout_img.image, 0.65, 0.196)
        lay = np.asarray(pair["layout_col_row"], dtype=float)
        sen = np.asarray(pair["sensor_col_row"], dtype=float)
        sim_all = SimilarityTransform.from_estimate(lay, sen)
        quad_all = _quadratic_residuals(lay, sen)
        e_a, e_b, e_s, e_sim, e_q, used, used_s = [], [], [], [], [], 0, 0
        for _ in range(draws):
            pick = rng.choice(len(lay), size=k, replace=False)
            held = np.setdiff1d(np.arange(len(lay)), pick)
            try:
                t, model = fit("lsq", "auto", lay[pick], sen[pick], noise_px)
            except CalibrationError:
                continue
            ref = refine_on_walls(walls, sensor_map.image, 0.65, 0.196, False, 0.05, t,
                                  model == "similarity", lay[pick], sen[pick],
                                  np.full(k, noise_px), smooth=smooth)
            used += ref.applied
            e_a.append(t.residuals(lay[held], sen[held]))
            e_b.append(ref.transform.residuals(lay[held], sen[held]))
            final = ref.smooth if ref.smooth is not None else ref.transform
            used_s += ref.smooth is not None
            e_s.append(final.residuals(lay[held], sen[held]))
            e_sim.append(sim_all.residuals(lay[held], sen[held]))
            e_q.append(quad_all[held])
        if not e_a:
            continue
        a, b, sm = np.concatenate(e_a), np.concatenate(e_b), np.concatenate(e_s)
        all_a.append(a)
        all_b.append(b)
        all_s.append(sm)
        all_sim.append(np.concatenate(e_sim))
        all_q.append(np.concatenate(e_q))
        ratio = float(np.median(b) / np.median(a))
        if ratio > 1.0:
            worse.append(name)
        if np.median(sm) > np.median(a):
            worse_s.append(name)
        cols = f" {used_s} | {np.median(sm):.1f} |" if smooth else ""
        print(f"| {name} | {len(e_a)} | {used} | {np.median(a):.1f} | {np.median(b):.1f} | "
              f"{ratio:.2f} |{cols} {np.median(all_sim[-1]):.1f} | {np.median(all_q[-1]):.1f} |")
    a, b = np.concatenate(all_a), np.concatenate(all_b)
    print(f"\nall pairs: landmarks only {np.median(a):.1f} px, refined {np.median(b):.1f} px "
          f"(ratio {np.median(b) / np.median(a):.2f}, target <= 0.8); buildings worse: "
          f"{', '.join(worse) or 'none'}")
    if smooth:
        sm = np.concatenate(all_s)
        print(f"with the smooth stage: {np.median(sm):.1f} px (ratio "
              f"{np.median(sm) / np.median(a):.2f}); buildings worse than landmarks only: "
              f"{', '.join(worse_s) or 'none'}")
    print(f"references on the same held-out points: similarity fitted to all points "
          f"{np.median(np.concatenate(all_sim)):.1f} px, quadratic fitted to all points "
          f"{np.median(np.concatenate(all_q)):.1f} px")


def _quadratic_residuals(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Residual (px) of each point under a full quadratic (1, u, v, u^2, uv, v^2 per axis)
    least-squares fit to all points; the coordinates are centred and scaled first."""
    c, h = src.mean(axis=0), max(float(np.ptp(src, axis=0).max()) / 2.0, 1.0)
    u, v = ((src - c) / h).T
    basis = np.column_stack([np.ones_like(u), u, v, u * u, u * v, v * v])
    coef, *_ = np.linalg.lstsq(basis, dst, rcond=None)
    return np.hypot(*(basis @ coef - dst).T)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", type=Path, default=DATA)
    ap.add_argument("--landmarks", type=int, nargs="+", default=[2, 3, 5, 8])
    ap.add_argument("--draws", type=int, default=20, help="random landmark subsets per pair and k")
    ap.add_argument("--noise-px", type=float, default=10.0,
                    help="known key-point noise floor for --model auto, px (default 10: the "
                         "annotation noise SOURCE.md measures, 6-20 px RMS, median 10.4)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--refine-draws", type=int, default=5,
                    help="subsets per pair for the wall-refinement rows, k = 3 (0 = skip)")
    ap.add_argument("--refine-only", action="store_true", help="only the wall-refinement rows")
    ap.add_argument("--smooth", action="store_true",
                    help="wall-refinement rows also with the smooth non-rigid stage (slower)")
    ap.add_argument("--aspect-draws", type=int, default=3,
                    help="subsets per pair for the map-content aspect rows (0 = skip; slower)")
    args = ap.parse_args(argv)
    src_json = args.data / "derived" / "sensor_to_layout_correspondences.json"
    if not src_json.is_file():
        print(f"error: {src_json} not found (the shared Halmstad data must sit beside the repo)",
              file=sys.stderr)
        return 2
    pairs = json.loads(src_json.read_text())["pairs"]
    rng = np.random.default_rng(args.seed)
    if args.refine_only:
        refine_rows(args.data, pairs, 3, args.refine_draws, args.noise_px, rng, args.smooth)
        return 0
    methods = ("thesis", "lsq", "ransac")
    models = ("similarity", "axis-scale", "auto")
    err_px: dict[tuple, list[np.ndarray]] = defaultdict(list)
    err_rel: dict[tuple, list[np.ndarray]] = defaultdict(list)
    failed: Counter = Counter()
    chosen: dict[tuple, Counter] = defaultdict(Counter)
    start = time.perf_counter()
    for _name, pair in pairs.items():
        layout = np.asarray(pair["layout_col_row"], dtype=float)
        sensor = np.asarray(pair["sensor_col_row"], dtype=float)
        spread = float(np.sqrt(np.mean(np.sum((sensor - sensor.mean(axis=0)) ** 2, axis=1))))
        for k in args.landmarks:
            if k >= len(layout) - 2:
                continue
            for _ in range(args.draws):
                pick = rng.choice(len(layout), size=k, replace=False)
                held = np.setdiff1d(np.arange(len(layout)), pick)
                for method in methods:
                    for model in models:
                        key = (k, method, model)
                        try:
                            t, used = fit(method, model, layout[pick], sensor[pick], args.noise_px)
                        except CalibrationError:
                            failed[key] += 1
                            continue
                        e = t.residuals(layout[held], sensor[held])
                        err_px[key].append(e)
                        err_rel[key].append(e / spread)
                        chosen[key][used] += 1
    ref = [p["similarity_fit_rms_px"] for p in pairs.values()]
    print(f"\nHalmstad Robot Maps: {len(pairs)} sensor->layout pairs, {args.draws} random landmark "
          f"subsets per pair and k; held-out correspondences scored (sensor px; relative = px / RMS "
          f"spread of the pair's key points). Reference: similarity fit on all points leaves "
          f"{np.median(ref):.1f} px RMS (median over pairs) - the annotation noise.\n")
    print("| k | method | model | used | median px | 95th px | median rel | 95th rel | failed |")
    print("|---|---|---|---|---|---|---|---|---|")
    for k in args.landmarks:
        for method in methods:
            for model in models:
                key = (k, method, model)
                if not err_px[key]:
                    print(f"| {k} | {method} | {model} | — | — | — | — | — | {failed[key]} |")
                    continue
                px, rel = np.concatenate(err_px[key]), np.concatenate(err_rel[key])
                used = ", ".join(f"{m} {c}" for m, c in sorted(chosen[key].items()))
                print(f"| {k} | {method} | {model} | {used} | {np.median(px):.1f} | "
                      f"{np.percentile(px, 95):.1f} | {100 * np.median(rel):.1f} % | "
                      f"{100 * np.percentile(rel, 95):.1f} % | {failed[key]} |")
    print("\nauto vs similarity (lsq), median held-out px:")
    for k in args.landmarks:
        a, s = err_px[(k, "lsq", "auto")], err_px[(k, "lsq", "similarity")]
        if a and s:
            ma, ms = np.median(np.concatenate(a)), np.median(np.concatenate(s))
            print(f"  k={k}: auto {ma:.1f} px, similarity {ms:.1f} px -> "
                  f"{'no worse' if ma <= ms * 1.02 else 'WORSE'}")
    if args.aspect_draws > 0:
        aspect_rows(args.data, pairs, [k for k in args.landmarks if k <= 3], args.aspect_draws, rng)
    if args.refine_draws > 0:
        refine_rows(args.data, pairs, 3, args.refine_draws, args.noise_px, rng, args.smooth)
    print(f"\ntime {time.perf_counter() - start:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
