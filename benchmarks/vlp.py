"""Camera VLP (``mapcal vlp``) on rendered ceiling-camera frames, scored against the renderer's truth.

Camera: 2048 x 1536 (the thesis's resolution), f = 1450 px (70 degrees across),
plumb_bob distortion, row time 20 us (a 31 ms readout); LEDs of 0.175 m at
2.70-2.85 m on a 1.5 m grid, 8-bit codes at 10 kHz (5 rows per bit, 40 rows per
code period; a whole LED spans ~100 rows). IMU roll/pitch noise
``--imu-sigma-deg`` (default 0.1 degrees) on the tilt given to the pipeline.

Cases (each ``--frames`` views; a view targets one LED, other LEDs may show too):

- ``full``: LED wholly inside the frame, tilt 0-5 degrees;
- ``partial``: 40-90 % visible (straight occluder edge, head-like disk, or the image border);
- ``low``: 20-40 % visible, same mechanisms;
- ``tilt``: LED wholly visible, tilt 5-15 degrees.

Frames are classified by the target LED's true visible fraction. Per class:
decoding rate (for ``partial`` among the frames whose visible rows span >= 1.5
code periods), median and 95th percentile of the horizontal base-position error
of the target LED's fixes; over everything: wrong ids + gross errors (> 0.5 m)
per answer. Each frame is located with the plane method (default), the range
method (eq. 3-6 made exact) and the ellipse fit, on the same image.

Speed: PNG-decode + locate per frame on 1 and 2 worker threads, next to PNG
decoding alone (the floor any frame reader pays), as frames per second and a ratio.

Tracking (``plane/circle + track``): each ``partial`` / ``low`` frame is preceded by
the frame 0.1 s earlier (robot 0.1 s back along its velocity, the occluder not yet
there; a border-clipped LED is clipped there too); ids carried from it
(:func:`mapcal.vlp.pipeline.apply_tracking`) are scored on the same frames.

End to end (``--e2e-seeds``): ``mapcal synth --camera-frames`` renders a scenario's
tour (4 lights) as frames of a ``--e2e-size`` crop of the camera at most
``--e2e-rate`` Hz, only with a light in view, with a smooth 0-2 degree roll/pitch
wobble; ``mapcal calibrate --frames`` calibrates from them and its label errors are
compared with calibrating with the scenario's own vlp.csv (true positions + N(0,
3 cm) noise, the thesis's few-cm VLP); its fixes are checked against the frames'
truth (wrong = LED not in the frame or > 0.5 m off).

Run::

    python benchmarks/vlp.py                  # 300 frames per case + 2 e2e seeds (~10 min)
    python benchmarks/vlp.py --frames 60 --e2e-seeds 1   # quick look
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
import tempfile
import time
from collections import defaultdict
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import cv2
import numpy as np

from mapcal.calibrate import CalibrationOptions, calibrate
from mapcal.cli import main as mapcal_main
from mapcal.gridmap import load_map, load_yaml_mapping
from mapcal.keypoints import read_slam_poses, read_vlp_csv
from mapcal.layout import load_layout
from mapcal.synth import SynthParams, generate, write_scenario
from mapcal.synth.camera_params import CameraFrameParams
from mapcal.transform import apply
from mapcal.vlp.camera import CameraModel, rpy_matrix
from mapcal.vlp.leds import Led, distinct_codes
from mapcal.vlp.pipeline import VlpOptions, apply_tracking, locate_frame
from mapcal.vlp.pose import PoseParams
from mapcal.vlp.render import (
    LedTruth,
    Occluder,
    RenderSettings,
    RobotState,
    View,
    render_frame,
)

CODE_PERIOD_ROWS = 40.0
CONFIGS = {"plane/circle": VlpOptions(), "range/circle": VlpOptions(pose=PoseParams(method="range")),
           "plane/ellipse": VlpOptions(pose=PoseParams(fit="ellipse"))}
#: The default config with ids carried from the frame 0.1 s before (``partial`` and ``low``).
TRACKED = "plane/circle + track"


def camera() -> CameraModel:
    """The benchmark camera (module docstring)."""
    K = np.array([[1450.0, 0.0, 1023.5], [0.0, 1450.0, 767.5], [0.0, 0.0, 1.0]])
    return CameraModel(2048, 1536, K, "plumb_bob", np.array([-0.12, 0.05, 0.0005, -0.0003, 0.0]),
                       2e-5)


def led_grid(rng: np.random.Generator, nx: int = 3, ny: int = 3, spacing: float = 1.5) -> list[Led]:
    """LEDs on a grid, heights 2.70-2.85 m, distinct codes at 10 kHz."""
    codes = distinct_codes(nx * ny)
    return [Led(str(k + 1), np.array([spacing * (k % nx), spacing * (k // nx),
                                      rng.uniform(2.70, 2.85)]), 0.175, codes[k], 10_000.0)
            for k in range(nx * ny)]


def robot_for_pixel(cam: CameraModel, led: Led, rpy: tuple[float, float, float],
                    uv: np.ndarray) -> np.ndarray:
    """Base position (x, y, 0) that puts ``led``'s centre at pixel ``uv`` under attitude ``rpy``."""
    R_wb = rpy_matrix(*rpy)
    d = R_wb @ cam.mount_R @ np.append(cam.undistort(uv[None, :])[0], 1.0)
    mount_w = R_wb @ cam.mount_xyz
    h = led.world[2] - mount_w[2]
    c = led.world - h / d[2] * d
    return np.array([c[0] - mount_w[0], c[1] - mount_w[1], 0.0])


def segment_offset(fraction: float) -> float:
    """Distance (in radii) from a disk's centre of a line leaving ``fraction`` of it on one side."""
    d = np.linspace(-1, 1, 2001)
    vis = (np.arccos(-d) - (-d) * np.sqrt(1 - d * d)) / math.pi   # part with x < d
    return float(np.interp(fraction, vis, d))


def disk_offset(fraction: float, r: float, ro: float) -> float | None:
    """Centre distance of an occluding disk (radius ro) leaving ``fraction`` of a disk r visible."""
    s = np.linspace(0.0, r + ro, 800)
    with np.errstate(invalid="ignore"):
        a1 = r * r * np.arccos(np.clip((s * s + r * r - ro * ro) / (2 * s * r + 1e-12), -1, 1))
        a2 = ro * ro * np.arccos(np.clip((s * s + ro * ro - r * r) / (2 * s * ro + 1e-12), -1, 1))
        a3 = 0.5 * np.sqrt(np.clip((-s + r + ro) * (s + r - ro) * (s - r + ro) * (s + r + ro), 0, None))
    lens = np.where(s <= abs(r - ro), math.pi * min(r, ro) ** 2, a1 + a2 - a3)
    vis = 1 - lens / (math.pi * r * r)
    if fraction < vis.min() or fraction > vis.max():
        return None
    return float(np.interp(fraction, vis, s))


def make_view(case: str, cam: CameraModel, leds: list[Led], rng: np.random.Generator,
              t0: float) -> tuple[View, str]:
    """A random view of ``case`` and the id of its target LED."""
    led = leds[int(rng.integers(len(leds)))]
    lo, hi = {"full": (0, 5), "partial": (0, 5), "low": (0, 5), "tilt": (5, 15)}[case]
    tilt = math.radians(rng.uniform(lo, hi))
    az = rng.uniform(0, 2 * math.pi)
    rpy = (tilt * math.cos(az), tilt * math.sin(az), float(rng.uniform(-math.pi, math.pi)))
    r_px = 0.5 * led.diameter_m / (led.world[2] - 0.2) * cam.focal_px
    w, h = cam.width, cam.height
    occ: tuple[Occluder, ...] = ()
    if case in ("full", "tilt"):
        uv = np.array([rng.uniform(r_px * 1.6 + 10, w - r_px * 1.6 - 10),
                       rng.uniform(r_px * 1.6 + 10, h - r_px * 1.6 - 10)])
    else:
        f = rng.uniform(0.4, 0.9) if case == "partial" else rng.uniform(0.2, 0.4)
        kind = rng.choice(["edge", "disk", "border"], p=[0.4, 0.3, 0.3])
        uv = np.array([rng.uniform(0.3 * w, 0.7 * w), rng.uniform(0.3 * h, 0.7 * h)])
        ang = rng.uniform(0, 2 * math.pi)
        n = np.array([math.cos(ang), math.sin(ang)])
        if kind == "edge":
            p0 = uv + segment_offset(f) * r_px * n
            occ = (Occluder("edge", (float(p0[0]), float(p0[1]), float(n[0]), float(n[1]))),)
        elif kind == "disk":
            ro = r_px * rng.uniform(0.7, 1.6)
            s = disk_offset(f, r_px, ro)
            if s is None:
                ro, s = r_px * 1.6, disk_offset(f, r_px, r_px * 1.6) or r_px
            c = uv + s * n
            occ = (Occluder("disk", (float(c[0]), float(c[1]), float(ro))),)
        else:
            d = segment_offset(f) * r_px
            side = int(rng.integers(4))
            if side == 0:
                uv[0] = (w - 1) - d
            elif side == 1:
                uv[0] = d
            elif side == 2:
                uv[1] = (h - 1) - d
            else:
                uv[1] = d
    xyz = robot_for_pixel(cam, led, rpy, uv)
    vel = np.append(rng.uniform(-0.2, 0.2, 2), 0.0)
    return View(t0, RobotState(xyz, rpy, vel), occ), led.id


def run_cases(args: argparse.Namespace, cam: CameraModel, leds: list[Led]):  # type: ignore[no-untyped-def]
    """Render and locate every case; per config, per class lists of results."""
    rng = np.random.default_rng(args.seed)
    imu = math.radians(args.imu_sigma_deg)
    phases = {led.id: float(rng.uniform()) for led in leds}
    rec: dict[str, list[dict]] = defaultdict(list)
    # what the pipeline is told may be wrong: LED heights and the focal length (model errors)
    told = [Led(led.id, led.world + np.array([0.0, 0.0, rng.normal(0, args.led_height_sigma)]),
                led.diameter_m, led.code, led.bit_rate_hz) for led in leds]
    K = cam.K.copy()
    K[0, 0] *= 1 + args.focal_error
    K[1, 1] *= 1 + args.focal_error
    told_cam = dataclasses.replace(cam, K=K)
    pngs: list[tuple[float, bytes, tuple[float, float, float]]] = []
    t = 1_700_000_000.0
    for case in args.cases:
        for k in range(args.frames):
            t += 0.1 + rng.uniform(0, 0.05)
            view, target = make_view(case, cam, leds, rng, t)
            img, truth = render_frame(cam, leds, t, view.robot, rng, RenderSettings(),
                                      view.occluders, phases)
            if case == "full" and len(pngs) < args.timing_frames:
                pngs.append((t, cv2.imencode(".png", img, [cv2.IMWRITE_PNG_COMPRESSION, 1])[1]
                             .tobytes(), view.robot.rpy))
            noisy = np.array(view.robot.rpy) + np.array([*rng.normal(0, imu, 2), 0.0])
            att = (lambda rpy: (lambda ts: np.tile(rpy, (len(ts), 1))))(noisy)
            by_id = {tr.led_id: tr for tr in truth}
            tgt = by_id[target]
            for name, opts in CONFIGS.items():
                res = locate_frame(img, t, told_cam, told, att, opts, np.random.default_rng(k))
                rec[name].append(_score(case, tgt, by_id, res))
                if name == "plane/circle" and case in ("partial", "low"):
                    before = _frame_before(cam, leds, view,
                                           np.random.default_rng([args.seed, k, 7]), phases)
                    prev = locate_frame(before, t - 0.1, told_cam, told, att, opts,
                                        np.random.default_rng([k, 1]))
                    both = apply_tracking([prev, res], told_cam, told, opts)
                    rec[TRACKED].append(_score(case, tgt, by_id, both[1]))
        print(f"  {case}: {args.frames} frames", file=sys.stderr, flush=True)
    return rec, pngs


def _frame_before(cam: CameraModel, leds: list[Led], view: View, rng: np.random.Generator,
                  phases: dict[str, float]) -> np.ndarray:
    """The frame 0.1 s before ``view``: the robot 0.1 s back along its velocity, no occluder
    (it moved in since; an LED cut by the image border is cut there too)."""
    r = view.robot
    robot = RobotState(r.xyz - 0.1 * r.velocity, r.rpy, r.velocity)
    return render_frame(cam, leds, view.t0 - 0.1, robot, rng, RenderSettings(), (), phases)[0]


def _score(case: str, tgt: LedTruth, by_id: dict[str, LedTruth], res) -> dict:  # type: ignore[no-untyped-def]
    out = {"case": case, "fraction": tgt.visible_fraction, "rows": tgt.visible_rows,
           "decoded": False, "err": math.nan, "wrong": 0, "gross": 0, "answers": len(res.fixes),
           "duplicates": res.counts.get("duplicate", 0)}
    for f in res.fixes:
        tr = by_id.get(f.landmark_id)
        if tr is None or tr.visible_fraction <= 0:
            out["wrong"] += 1
            continue
        e = float(np.hypot(*(f.base_xyz[:2] - tr.base_xyz[:2])))
        if e > 0.5:
            out["gross"] += 1
        if f.landmark_id == tgt.led_id:
            out["decoded"], out["err"] = True, e
    return out


def report_cases(rec: dict[str, list[dict]]) -> list[str]:
    """Print the per-class table; return verdict lines for the default config."""
    classes = {"full >=90% visible, tilt <=5": lambda r: r["case"] == "full" and r["fraction"] >= 0.9,
               "40-90% visible": lambda r: r["case"] in ("partial", "low") and 0.4 <= r["fraction"] < 0.9,
               "20-40% visible": lambda r: r["case"] in ("partial", "low") and 0.2 <= r["fraction"] < 0.4,
               "tilt 5-15, >=90% visible": lambda r: r["case"] == "tilt" and r["fraction"] >= 0.9}
    print("| config | class | frames | decoded | decoded (>=1.5 periods) | median cm | 95th cm | max cm |")
    print("|---|---|---|---|---|---|---|---|")
    verdicts = []
    for name, rows in rec.items():
        for cname, sel in classes.items():
            rs = [r for r in rows if sel(r)]
            if not rs:
                continue
            dec = np.mean([r["decoded"] for r in rs])
            long_ = [r for r in rs if r["rows"] >= 1.5 * CODE_PERIOD_ROWS]
            dec_long = np.mean([r["decoded"] for r in long_]) if long_ else math.nan
            e = np.array([r["err"] for r in rs if r["decoded"]]) * 100
            med = float(np.median(e)) if len(e) else math.nan
            p95 = float(np.percentile(e, 95)) if len(e) else math.nan
            mx = float(e.max()) if len(e) else math.nan
            print(f"| {name} | {cname} | {len(rs)} | {dec:.1%} | {dec_long:.1%} ({len(long_)}) | "
                  f"{med:.2f} | {p95:.2f} | {mx:.2f} |")
            if name == "plane/circle":
                verdicts.append((cname, dec, dec_long, med, p95))
        answers = sum(r["answers"] for r in rows)
        bad = sum(r["wrong"] + r["gross"] for r in rows)
        dup = sum(r["duplicates"] for r in rows)
        print(f"| {name} | all | {len(rows)} answers {answers} | wrong ids + gross (>0.5 m): {bad} "
              f"({bad / max(answers, 1):.2%}) | duplicate rows suppressed: {dup} | | | |")
        if name == "plane/circle":
            verdicts.append(("bad", bad / max(answers, 1), 0, 0, 0))
    return _verdicts(verdicts)


def _verdicts(v: list[tuple]) -> list[str]:  # type: ignore[type-arg]
    out = []
    for cname, dec, dec_long, med, p95 in v:
        if cname.startswith("full"):
            ok = med <= 1.0 and p95 <= 2.5 and dec >= 0.99
            out.append(f"full: median {med:.2f} cm (<= 1), 95th {p95:.2f} cm (<= 2.5), decoded "
                       f"{dec:.1%} (>= 99%) -- {'met' if ok else 'MISSED'}")
        elif cname.startswith("40"):
            ok = med <= 2.0 and dec_long >= 0.95
            out.append(f"40-90%: median {med:.2f} cm (<= 2), decoded {dec_long:.1%} of frames with "
                       f">= 1.5 periods (>= 95%) -- {'met' if ok else 'MISSED'}")
        elif cname.startswith("20"):
            out.append(f"20-40%: median {med:.2f} cm on answered frames (<= 5), answered {dec:.1%}"
                       f" -- {'met' if med <= 5.0 else 'MISSED'}")
        elif cname.startswith("tilt"):
            out.append(f"tilt 5-15: median {med:.2f} cm (<= 1.5) -- {'met' if med <= 1.5 else 'MISSED'}")
        else:
            out.append(f"wrong ids + gross errors: {dec:.2%} of answers (<= 0.5%) -- "
                       f"{'met' if dec <= 0.005 else 'MISSED'}")
    return out


def report_tracking(rec: dict[str, list[dict]]) -> list[str]:
    """Decoded fractions of the partial/low frames without and with ids carried across frames."""
    base = [r for r in rec["plane/circle"] if r["case"] in ("partial", "low")]
    tracked = rec.get(TRACKED, [])
    if not base or len(base) != len(tracked):
        return []
    out = []
    for cname, lo, hi in (("40-90%", 0.4, 0.9), ("20-40%", 0.2, 0.4)):
        pick = [i for i, r in enumerate(base) if lo <= r["fraction"] < hi]
        if not pick:
            continue
        parts = []
        for label, sel in (("all", lambda r: True),
                           (">= 1.5 periods", lambda r: r["rows"] >= 1.5 * CODE_PERIOD_ROWS),
                           ("< 1.5 periods", lambda r: r["rows"] < 1.5 * CODE_PERIOD_ROWS)):
            ids = [i for i in pick if sel(base[i])]
            if ids:
                b = np.mean([base[i]["decoded"] for i in ids])
                a = np.mean([tracked[i]["decoded"] for i in ids])
                parts.append(f"{label} {b:.1%} -> {a:.1%} ({len(ids)})")
        e = np.array([tracked[i]["err"] for i in pick if tracked[i]["decoded"]]) * 100
        med = f"{float(np.median(e)):.2f}" if len(e) else "nan"
        out.append(f"tracking, {cname} visible: decoded {'; '.join(parts)}; median {med} cm "
                   "with tracking")
    answers = sum(r["answers"] for r in tracked)
    bad = sum(r["wrong"] + r["gross"] for r in tracked)
    wrong = sum(r["wrong"] for r in tracked)
    out.append(f"tracking: wrong ids {wrong}, wrong + gross {bad} of {answers} answers "
               f"({bad / max(answers, 1):.2%}, <= 0.5%) -- {'met' if bad <= 0.005 * answers else 'MISSED'}")
    return out


def timing(cam: CameraModel, leds: list[Led], pngs: list[tuple[float, bytes, tuple]]) -> list[str]:  # type: ignore[type-arg]
    """Frames per second: PNG decode alone vs decode + locate, 1 and 2 threads."""
    opts = VlpOptions()

    def decode_only(item: tuple) -> int:  # type: ignore[type-arg]
        return int(cv2.imdecode(np.frombuffer(item[1], np.uint8), cv2.IMREAD_UNCHANGED).shape[0])

    def full(item: tuple) -> int:  # type: ignore[type-arg]
        t, data, rpy = item
        img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED).astype(np.float32)
        att = lambda ts: np.tile(np.array(rpy), (len(ts), 1))  # noqa: E731
        return len(locate_frame(img, t, cam, leds, att, opts).fixes)

    out = []
    rates, cpu = {}, {}
    for name, fn in (("PNG decode only", decode_only), ("decode + mapcal vlp", full)):
        for workers in (1, 2):
            start, c0 = time.perf_counter(), time.process_time()
            with ThreadPoolExecutor(max_workers=workers) as pool:
                list(pool.map(fn, pngs))
            rates[(name, workers)] = len(pngs) / (time.perf_counter() - start)
            cpu[(name, workers)] = (time.process_time() - c0) / len(pngs)
    for workers in (1, 2):
        ratio = rates[("PNG decode only", workers)] / rates[("decode + mapcal vlp", workers)]
        out.append(f"{workers} thread(s): decode + locate {rates[('decode + mapcal vlp', workers)]:.1f} "
                   f"frames/s wall ({cpu[('decode + mapcal vlp', workers)] * 1000:.0f} ms CPU per "
                   f"frame), PNG decode alone {rates[('PNG decode only', workers)]:.1f} frames/s "
                   f"({cpu[('PNG decode only', workers)] * 1000:.0f} ms CPU); decode + locate takes "
                   f"{ratio:.2f}x the decode time")
    wall = rates[("decode + mapcal vlp", 2)]
    dedicated = 2.0 / cpu[("decode + mapcal vlp", 2)]
    load = os.getloadavg()[0]
    ok = wall >= 15 or dedicated >= 15
    out.append(f"speed: {wall:.1f} frames/s wall at {cam.width}x{cam.height} on 2 threads, "
               f"{dedicated:.1f} frames/s on 2 dedicated cores from the CPU time (load average "
               f"during the run {load:.1f}) (>= 15) -- {'met' if ok else 'MISSED'}")
    return out


def _label_errors(folder: Path, vlp: Path) -> np.ndarray:
    truth = load_yaml_mapping(folder / "ground_truth.yaml", what="ground truth")
    opts = CalibrationOptions(make_maps=False, time_offset=float(truth["time_offset"]))
    cal = calibrate(load_layout(folder / "layout.yaml"), load_map(folder / "sensor_map.yaml"),
                    read_vlp_csv(vlp), read_slam_poses(folder / "slam.tum"), opts)
    labels = list(truth["labels"].values())
    px = np.array([v["layout_px"] for v in labels], dtype=float)
    w = np.array([v["world"] for v in labels], dtype=float)
    return np.hypot(*(apply(cal.layout_to_map, px) - w).T)


def _tracked_wrong(cam_dir: Path, fixes_csv: Path) -> tuple[int, int]:
    """(fixes, wrong ones: LED not in its frame or > 0.5 m off the truth) of a vlp.csv."""
    truth = np.genfromtxt(cam_dir / "truth.csv", delimiter=",", names=True, dtype=None,
                          encoding="ascii")
    obs = read_vlp_csv(fixes_csv)
    wrong = 0
    for t, lid, xy in zip(obs.t, obs.landmark_id, obs.xy, strict=True):
        rows = truth[(truth["landmark_id"].astype(str) == lid) & (np.abs(truth["t"] - t) < 0.005)]
        if len(rows) != 1 or rows["visible_fraction"][0] <= 0 or \
                np.hypot(rows["x"][0] - xy[0], rows["y"][0] - xy[1]) > 0.5:
            wrong += 1
    return len(obs.t), wrong


def end_to_end(seed: int, size: tuple[int, int], rate: float, tmp: Path) -> tuple[float, float, str]:
    """(median label error with camera VLP, with the scenario's vlp.csv, summary) in metres.

    ``mapcal synth --camera-frames`` writes the scenario with its tour's frames (a ``size``
    crop of the thesis camera, at most ``rate`` Hz, only with a light in view);
    ``mapcal calibrate --frames`` calibrates from them.
    """
    sc = generate(SynthParams(seed=seed, landmarks=4))
    folder = tmp / f"scenario{seed}"
    folder.mkdir()
    write_scenario(sc, folder, camera=CameraFrameParams(width=size[0], height=size[1],
                                                        rate_hz=rate))
    cam_dir = folder / "camera"
    out = tmp / f"cal{seed}"
    code = mapcal_main(["calibrate", "--layout", str(folder / "layout.yaml"), "--sensor-map",
                        str(folder / "sensor_map.yaml"), "--slam", str(folder / "slam.tum"),
                        "--time-offset", str(sc.truth["time_offset"]),
                        "--frames", str(cam_dir / "frames"), "--camera",
                        str(cam_dir / "camera.yaml"), "--leds", str(cam_dir / "leds.yaml"),
                        "--tilt", str(cam_dir / "tilt.csv"), "--out", str(out)])
    if code != 0:
        raise RuntimeError(f"mapcal calibrate --frames failed on seed {seed}")
    ours = _label_errors(folder, out / "vlp.csv")
    base = _label_errors(folder, folder / "vlp.csv")
    n_frames = len(list((cam_dir / "frames").glob("*.png")))
    n, wrong = _tracked_wrong(cam_dir, out / "vlp.csv")
    return float(np.median(ours)), float(np.median(base)), \
        f"{n_frames} frames -> {n} fixes, {wrong} wrong"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=300, help="views per case (default 300)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--cases", nargs="+", default=["full", "partial", "low", "tilt"],
                    choices=["full", "partial", "low", "tilt"], help="cases to run (default all)")
    ap.add_argument("--imu-sigma-deg", type=float, default=0.1,
                    help="IMU roll/pitch noise, degrees (default 0.1)")
    ap.add_argument("--led-height-sigma", type=float, default=0.0, metavar="M",
                    help="error of the LED heights given to the pipeline, metres (default 0)")
    ap.add_argument("--focal-error", type=float, default=0.0, metavar="F",
                    help="relative error of the focal length given to the pipeline (default 0)")
    ap.add_argument("--timing-frames", type=int, default=60)
    ap.add_argument("--e2e-seeds", type=int, default=2)
    ap.add_argument("--e2e-size", default="1024x768", metavar="WxH",
                    help="end to end: crop of the thesis camera (default 1024x768)")
    ap.add_argument("--e2e-rate", type=float, default=5.0, metavar="HZ",
                    help="end to end: frame-rate cap (default 5)")
    args = ap.parse_args(argv)
    cam = camera()
    leds = led_grid(np.random.default_rng(args.seed + 1))
    rec, pngs = run_cases(args, cam, leds)
    print(f"\nCamera VLP on rendered frames: {cam.width}x{cam.height}, f {cam.focal_px:g} px, "
          f"row time {cam.row_time_s * 1e6:g} us, {len(leds)} LEDs of 0.175 m at 2.70-2.85 m, "
          f"IMU noise {args.imu_sigma_deg:g} deg; errors = horizontal base position, cm\n")
    verdicts = report_cases(rec)
    verdicts += report_tracking(rec)
    print()
    if pngs:
        verdicts += timing(cam, leds, pngs)
    if args.e2e_seeds:
        with tempfile.TemporaryDirectory(prefix="mapcal-vlp-") as tmp:
            for seed in range(args.e2e_seeds):
                size = tuple(int(v) for v in args.e2e_size.lower().split("x"))
                ours, base, what = end_to_end(seed, (size[0], size[1]), args.e2e_rate, Path(tmp))
                ok = ours <= 1.2 * base
                verdicts.append(f"end to end seed {seed} ({what}): median label error {ours:.3f} m "
                                f"with calibrate --frames vs {base:.3f} m with true VLP + 3 cm noise "
                                f"(ratio {ours / base:.2f}, <= 1.2) -- {'met' if ok else 'MISSED'}")
                print(f"  e2e seed {seed} done", file=sys.stderr, flush=True)
    print()
    for v in verdicts:
        print(v)
    return 0


if __name__ == "__main__":
    sys.exit(main())
