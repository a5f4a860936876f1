"""--time-offset auto on synthetic robot recordings with an unknown clock offset.

For each seed a scenario is generated (``mapcal.synth``) with a clock offset
drawn uniformly from ±3 s, written as a ROS 1 bag (``/tf`` map -> odom ->
base_link with a drifting map -> odom, ``/vlp/pose`` PointStamped) and read
back with :func:`mapcal.bags.streams.read_bag_streams`. It is then calibrated
twice (no map warping: the transforms decide the labels): with the true
offset given, and with ``--time-offset auto``. Printed per seed: the offset
error and its reported 1-sigma, and the median label error (m) of both runs.

Targets (issue 12): offset error within 0.02 s; label error within 10 % of
the run given the true offset.

Run::

    python benchmarks/time_offset.py              # 10 seeds (0-9)
    python benchmarks/time_offset.py --first-seed 100 --offset-seed 1012   # 10 other seeds
    python benchmarks/time_offset.py --seeds 20 --landmarks 5
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from mapcal.bags.streams import landmark_positions, read_bag_streams
from mapcal.bags.write import write_drive_bag
from mapcal.calibrate import CalibrationOptions, calibrate
from mapcal.layout import load_layout
from mapcal.synth import SynthParams, generate, write_scenario
from mapcal.transform import apply


def label_errors(cal_layout_to_map: np.ndarray, truth: dict) -> np.ndarray:
    labels = list(truth["labels"].values())
    px = np.array([v["layout_px"] for v in labels], float)
    world = np.array([v["world"] for v in labels], float)
    return np.hypot(*(apply(cal_layout_to_map, px) - world).T)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=0, help="scenario seeds start here")
    ap.add_argument("--offset-seed", type=int, default=12, help="seed of the clock offsets drawn")
    ap.add_argument("--landmarks", type=int, default=3)
    args = ap.parse_args()
    rng = np.random.default_rng(args.offset_seed)
    rows = []
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        offset = round(float(rng.uniform(-3, 3)), 3)
        sc = generate(SynthParams(seed=seed, landmarks=args.landmarks, time_offset=offset))
        with tempfile.TemporaryDirectory() as tmp:
            folder = Path(tmp)
            write_scenario(sc, folder)
            bag = write_drive_bag(folder / "drive.bag", "ros1", slam_t=sc.slam_t,
                                  slam_pose=sc.slam_pose, odom_t=sc.odom_t, odom_pose=sc.odom_pose,
                                  vlp_t=sc.vlp.t, vlp_xy=sc.vlp.xy, time_offset=offset)
            layout = load_layout(folder / "layout.yaml")
            from mapcal.gridmap import load_map
            sensor = load_map(folder / "sensor_map.yaml")
            s = read_bag_streams(bag, landmarks=landmark_positions(layout.landmarks))
            assert s.vlp is not None and s.slam is not None
            given = calibrate(layout, sensor, s.vlp, s.slam,
                              CalibrationOptions(make_maps=False, time_offset=offset))
            auto = calibrate(layout, sensor, s.vlp, s.slam,
                             CalibrationOptions(make_maps=False, time_offset_auto=True))
        e_given = float(np.median(label_errors(given.layout_to_map, sc.truth)))
        e_auto = float(np.median(label_errors(auto.layout_to_map, sc.truth)))
        err = auto.time_offset_s - offset
        rows.append((err, auto.time_offset_sigma_s or 0.0, e_given, e_auto))
        print(f"seed {seed:2d}: offset {offset:+.3f} s, estimated {auto.time_offset_s:+.4f} s "
              f"(error {err:+.4f} s, sigma {auto.time_offset_sigma_s:.4f} s); median label error "
              f"{e_given:.4f} m given, {e_auto:.4f} m auto ({100 * (e_auto / e_given - 1):+.1f} %)")
    a = np.array(rows)
    within = np.abs(a[:, 0]) <= 0.02
    ratio = a[:, 3] / a[:, 2]
    print(f"offset error: median {np.median(np.abs(a[:, 0])):.4f} s, max {np.abs(a[:, 0]).max():.4f} s, "
          f"{int(within.sum())}/{len(a)} within 0.02 s, {int((np.abs(a[:, 0]) <= 2 * a[:, 1]).sum())}"
          f"/{len(a)} within 2 sigma")
    print(f"label error auto / given: median {np.median(ratio):.3f}, max {ratio.max():.3f}; "
          f"{int((ratio <= 1.10).sum())}/{len(a)} within 10 %")


if __name__ == "__main__":
    main()
