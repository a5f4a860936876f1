"""Calibration accuracy on synthetic scenarios, scored from ``ground_truth.yaml`` only.

For every seed × landmark count × plan kind a scenario is generated with
:mod:`mapcal.synth` and written to a temporary folder; the files a user would
have (layout.yaml, sensor_map.yaml, vlp.csv, slam.tum) are read back with
mapcal's readers and calibrated with each method (default model ``auto``). The
maps are not warped (``make_maps=False``): only the transforms decide the
score, and warping would add minutes without changing a number.

Errors, metres, in the map frame (= the landmarks' world frame):

- label: ``|layout_to_map(label.layout_px) − label.world|``
- corner: ``|layout_to_map(corner.layout_px) − corner.world|`` (wall/furniture corners)
- slam: ``|slam_to_map(world_to_slam(p)) − p|`` at the labels (how well the SLAM frame is placed)

The clock offset is given to the calibration as the user would
(``--time-offset`` = ground truth ``time_offset``); ``--zero-offset`` leaves it 0.

Run::

    python benchmarks/accuracy.py                 # 20 seeds, the full table (a few minutes)
    python benchmarks/accuracy.py --seeds 3       # quick look
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

from mapcal.calibrate import METHODS, CalibrationOptions, calibrate
from mapcal.errors import MapcalError
from mapcal.gridmap import load_map, load_yaml_mapping
from mapcal.keypoints import read_slam_poses, read_vlp_csv
from mapcal.layout import load_layout
from mapcal.synth import SynthParams, generate, write_scenario
from mapcal.transform import apply, se2_matrix

TARGETS = {3: (0.05, 0.15), 2: (0.10, None)}   # landmarks: (median, 95th) with the default method


def swap_mark(folder: Path, index: int = 2) -> str:
    """Swap u and v of one landmark's pixel in layout.yaml (a typing slip); returns its id.

    When the swapped pixel falls outside the plan, the mark is moved by a fifth
    of the plan's size instead (still a wrong mark, metres off).
    """
    import yaml

    doc = load_yaml_mapping(folder / "layout.yaml", what="layout")
    lm = doc["landmarks"][index]
    u, v = lm["pixel"]
    layout = load_layout(folder / "layout.yaml")
    if v < layout.width and u < layout.height and abs(u - v) > 0.2 * min(layout.width, layout.height):
        lm["pixel"] = [v, u]
    else:
        lm["pixel"] = [u + 0.2 * layout.width * (1 if u < layout.width / 2 else -1),
                       v + 0.2 * layout.height * (1 if v < layout.height / 2 else -1)]
    (folder / "layout.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    return str(lm["id"])


def drop_landmark(folder: Path, landmark_id: str) -> None:
    """Remove one landmark from layout.yaml (the run without it, to compare the consensus with)."""
    import yaml

    doc = load_yaml_mapping(folder / "layout.yaml", what="layout")
    doc["landmarks"] = [lm for lm in doc["landmarks"] if str(lm["id"]) != landmark_id]
    (folder / "layout.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))


def score(folder: Path, method: str, model: str, zero_offset: bool,
          refine: str = "walls") -> dict[str, np.ndarray | str]:
    """Calibrate one scenario folder and return its errors (m) and the model used."""
    truth = load_yaml_mapping(folder / "ground_truth.yaml", what="ground truth")
    options = CalibrationOptions(method=method, model=model, make_maps=False, refine=refine,
                                 time_offset=0.0 if zero_offset else float(truth["time_offset"]))
    cal = calibrate(load_layout(folder / "layout.yaml"), load_map(folder / "sensor_map.yaml"),
                    read_vlp_csv(folder / "vlp.csv"), read_slam_poses(folder / "slam.tum"), options)
    labels = list(truth["labels"].values())
    lab_px = np.array([v["layout_px"] for v in labels], dtype=float)
    lab_w = np.array([v["world"] for v in labels], dtype=float)
    cor_px = np.array([c["layout_px"] for c in truth["corners"]], dtype=float)
    cor_w = np.array([c["world"] for c in truth["corners"]], dtype=float)
    w2s = truth["world_to_slam"]
    slam_chain = cal.slam_to_map_matrix() @ se2_matrix(w2s["x"], w2s["y"], w2s["yaw"])
    unc = cal.label_uncertainty(lab_px)
    return {
        "r95": np.full(len(lab_px), np.nan) if unc is None else unc.r95_m,
        "label": np.hypot(*(apply(cal.layout_to_map, lab_px) - lab_w).T),
        "corner": np.hypot(*(apply(cal.layout_to_map, cor_px) - cor_w).T),
        "slam": np.hypot(*(apply(slam_chain, lab_w) - lab_w).T),
        "model": cal.model,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=20, help="seeds per cell (default 20)")
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--landmarks", type=int, nargs="+", default=[2, 3, 5])
    ap.add_argument("--kinds", nargs="+", default=["blueprint", "floormap"])
    ap.add_argument("--methods", nargs="+", default=list(METHODS), choices=METHODS)
    ap.add_argument("--model", default="auto", choices=["auto", "similarity", "axis-scale"])
    ap.add_argument("--refine", choices=["walls", "none"], default="walls",
                    help="wall refinement (default walls; none = the landmark fit alone)")
    ap.add_argument("--no-wrong", action="store_true",
                    help="skip the rows with one wrong landmark among 5 (u and v of its pixel "
                         "swapped) and with that landmark removed")
    ap.add_argument("--zero-offset", action="store_true",
                    help="calibrate with --time-offset 0 instead of the true clock offset")
    args = ap.parse_args(argv)

    errors: dict[tuple[str, int, str], dict[str, list[np.ndarray]]] = defaultdict(lambda: defaultdict(list))
    models: dict[tuple[str, int, str], Counter] = defaultdict(Counter)
    failures: dict[tuple[str, int, str], list[str]] = defaultdict(list)
    t_gen = t_cal = 0.0
    start = time.perf_counter()
    for kind in args.kinds:
        for n in args.landmarks:
            for seed in range(args.first_seed, args.first_seed + args.seeds):
                t0 = time.perf_counter()
                scenario = generate(SynthParams(seed=seed, landmarks=n, layout_kind=kind))
                with tempfile.TemporaryDirectory(prefix="mapcal-acc-") as tmp:
                    folder = Path(tmp)
                    write_scenario(scenario, folder)
                    t1 = time.perf_counter()
                    t_gen += t1 - t0
                    for method in args.methods:
                        key = (kind, n, method)
                        try:
                            res = score(folder, method, args.model, args.zero_offset, args.refine)
                        except MapcalError as exc:
                            failures[key].append(f"seed {seed}: {exc}")
                            continue
                        for part in ("label", "corner", "slam", "r95"):
                            errors[key][part].append(res[part])
                        models[key][str(res["model"])] += 1
                    if n == 5 and "lsq" in args.methods and not args.no_wrong:
                        wrong = swap_mark(folder)       # one wrong landmark among 5
                        for row in ("5, one wrong", "5, the wrong one removed"):
                            if row != "5, one wrong":
                                drop_landmark(folder, wrong)   # what the consensus can reach
                            key = (kind, row, "lsq")
                            try:
                                res = score(folder, "lsq", args.model, args.zero_offset, args.refine)
                            except MapcalError as exc:
                                failures[key].append(f"seed {seed}: {exc}")
                                continue
                            for part in ("label", "corner", "slam", "r95"):
                                errors[key][part].append(res[part])
                            models[key][str(res["model"])] += 1
                    t_cal += time.perf_counter() - t1
            print(f"  {kind} / {n} landmarks done ({time.perf_counter() - start:.0f} s)",
                  file=sys.stderr, flush=True)

    print(f"\nCalibration accuracy, {args.seeds} seeds per row, model {args.model}, "
          f"--refine {args.refine}, "
          f"{'zero' if args.zero_offset else 'true'} clock offset; errors in metres "
          "(labels and wall corners pooled; slam = SLAM-frame placement at the labels)\n")
    print("| plan | landmarks | method | model used | median | 95th pct | max | slam median | "
          "r95 coverage | median r95 / median label error | failed |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    verdicts = []
    rows = [(kind, n, method) for kind in args.kinds for n in args.landmarks for method in args.methods]
    rows += [(kind, row, "lsq") for kind in args.kinds
             for row in ("5, one wrong", "5, the wrong one removed")
             if 5 in args.landmarks and "lsq" in args.methods and not args.no_wrong]
    for kind, n, method in rows:
                key = (kind, n, method)
                if not errors[key]["label"]:
                    print(f"| {kind} | {n} | {method} | — | — | — | — | — | — | — | "
                          f"{len(failures[key])} |")
                    continue
                pooled = np.concatenate(errors[key]["label"] + errors[key]["corner"])
                slam = np.concatenate(errors[key]["slam"])
                lab = np.concatenate(errors[key]["label"])
                r95 = np.concatenate(errors[key]["r95"])
                ok95 = np.isfinite(r95)
                cover = float(np.mean(lab[ok95] <= r95[ok95])) if ok95.any() else float("nan")
                ratio = float(np.median(r95[ok95]) / np.median(lab[ok95])) if ok95.any() else float("nan")
                med, p95 = float(np.median(pooled)), float(np.percentile(pooled, 95))
                used = ", ".join(f"{m} {c}" for m, c in sorted(models[key].items()))
                print(f"| {kind} | {n} | {method} | {used} | {med:.3f} | {p95:.3f} | "
                      f"{pooled.max():.3f} | {np.median(slam):.3f} | {100 * cover:.0f} % | "
                      f"{ratio:.1f} | {len(failures[key])} |")
                if method == "lsq" and n in TARGETS:
                    t_med, t_95 = TARGETS[n]
                    ok = med <= t_med and (t_95 is None or p95 <= t_95)
                    verdicts.append(f"{kind}, {n} landmarks, lsq: median {med:.3f} (target ≤ {t_med})"
                                    + (f", 95th {p95:.3f} (target ≤ {t_95})" if t_95 else "")
                                    + (" — met" if ok else " — MISSED"))
    print("\nThesis (real robot, blueprint): 0.85 m with 2 key points, 0.275 m with 3.")
    for kind in args.kinds:    # the consensus against the run without the wrong landmark
        got = [np.concatenate(errors[(kind, row, "lsq")]["label"] + errors[(kind, row, "lsq")]["corner"])
               for row in ("5, one wrong", "5, the wrong one removed")
               if errors[(kind, row, "lsq")]["label"]]
        if len(got) == 2:
            ratio = float(np.median(got[0]) / np.median(got[1]))
            verdicts.append(f"{kind}, one wrong landmark among 5: median {np.median(got[0]):.4f} = "
                            f"{ratio:.2f} x the run without it (target <= 1.25)"
                            + (" — met" if ratio <= 1.25 else " — MISSED"))
    for v in verdicts:
        print(v)
    for key, msgs in failures.items():
        for m in msgs[:3]:
            print(f"failed {key}: {m}")
    print(f"\ntime: scenario generation {t_gen:.0f} s, calibration (read + fit, all methods) "
          f"{t_cal:.0f} s, total {time.perf_counter() - start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
