"""``mapcal vlp``: robot positions from ceiling-camera frames (DESIGN.md 4.10, docs/formats.md)."""

from __future__ import annotations

import argparse
from pathlib import Path

from mapcal.vlp import OUTLINE_FITS, POSE_METHODS


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``vlp`` sub-command."""
    p = subparsers.add_parser(
        "vlp", help="VLP positions from ceiling-camera frames (rolling-shutter LED ids)",
        description="Find the ceiling LEDs in each frame, decode their ids from the "
                    "rolling-shutter stripes of their on-off-keyed light, fit their outline "
                    "(also when partly hidden or cut by the image border) and write the robot "
                    "base position per decoded LED per frame: CSV t,landmark_id,x,y,z (world "
                    "frame, metres), the VLP stream `mapcal calibrate --vlp` reads. Frames "
                    "without a decodable LED are counted, never guessed.")
    p.add_argument("--frames", required=True, metavar="DIR|BAG",
                   help="folder of <t>.png frames (t = capture time of row 0, seconds), or a ROS "
                        "1 / ROS 2 bag with sensor_msgs Image or CompressedImage messages "
                        "(header stamp = row-0 time)")
    p.add_argument("--image-topic", metavar="T",
                   help="bag image topic (default: the bag's only Image/CompressedImage topic)")
    p.add_argument("--imu-topic", metavar="T",
                   help="bag sensor_msgs/Imu topic for the attitude when --tilt is not given "
                        "(default: the bag's only Imu topic, if any)")
    p.add_argument("--camera", required=True, metavar="CAMERA.yaml",
                   help="ROS camera_info YAML plus row_time_s and mount")
    p.add_argument("--leds", required=True, metavar="LEDS.yaml",
                   help="LED database: id, world [x, y, z], diameter_m, code, bit_rate_hz")
    p.add_argument("--out", required=True, metavar="VLP.csv", help="CSV to write")
    p.add_argument("--tilt", metavar="TILT.csv",
                   help="robot attitude t,roll,pitch,yaw (radians, R = Rz Ry Rx); without it "
                        "the robot is level and the yaw must come from frames with >= 2 LEDs")
    p.add_argument("--tilt-max-dt", type=float, default=0.1, metavar="S",
                   help="tilt samples needed within S seconds before and after each frame "
                        "(default 0.1)")
    p.add_argument("--method", choices=POSE_METHODS, default="plane",
                   help="camera height from the known LED and mount heights (plane, default, "
                        "more accurate) or from the LED's apparent size (range, eq. 3-6)")
    p.add_argument("--fit", choices=OUTLINE_FITS, default="circle",
                   help="outline model in tilt-rectified coordinates (default circle)")
    p.add_argument("--min-periods", type=float, default=1.5, metavar="P",
                   help="answer unknown when the LED spans fewer than P code periods of rows "
                        "(default 1.5)")
    p.add_argument("--workers", type=int, default=2, metavar="N",
                   help="frames processed in parallel (default 2)")
    p.add_argument("--force", action="store_true", help="replace an existing --out file")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``mapcal vlp`` and print what it found."""
    from mapcal.jobs.vlp import vlp_to_csv  # image code loads only when the command runs
    from mapcal.vlp.decode import DecodeParams
    from mapcal.vlp.pipeline import VlpOptions
    from mapcal.vlp.pose import PoseParams

    opts = VlpOptions(decode=DecodeParams(min_periods=args.min_periods),
                      pose=PoseParams(method=args.method, fit=args.fit),
                      tilt_max_gap_s=args.tilt_max_dt, workers=args.workers)
    res = vlp_to_csv(Path(args.frames), Path(args.camera), Path(args.leds), Path(args.out),
                     Path(args.tilt) if args.tilt else None, opts, force=args.force,
                     image_topic=args.image_topic, imu_topic=args.imu_topic)
    ids = sorted({f.landmark_id for f in res.fixes})
    print(f"frames read: {res.n_frames}; LEDs decoded: {len(res.fixes)} fixes of "
          f"{len(ids)} LED(s) ({', '.join(ids) or 'none'}); frames without a decodable LED: "
          f"{res.n_frames_without_fix}")
    other = {k: v for k, v in sorted(res.counts.items()) if k != "decoded"}
    if other:
        print("  not used: " + ", ".join(f"{v} {k}" for k, v in other.items()))
    print(f"  attitude: {res.tilt_source}")
    if res.n_ignored_files:
        print(f"  ignored {res.n_ignored_files} file(s) not named <t>.png")
    print(f"wrote {args.out}")
    return 0
