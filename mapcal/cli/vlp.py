"""``mapcal vlp``: robot positions from ceiling-camera frames (DESIGN.md 4.10, docs/formats.md)."""

from __future__ import annotations

import argparse
from pathlib import Path

from mapcal.cli.options import add_camera_vlp_arguments, vlp_options_from_args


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
    add_camera_vlp_arguments(p, required=True)
    p.add_argument("--out", required=True, metavar="VLP.csv",
                   help="CSV to write (missing folders are created)")
    p.add_argument("--force", action="store_true", help="replace an existing --out file")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``mapcal vlp`` and print what it found."""
    from mapcal.jobs.vlp import vlp_to_csv  # image code loads only when the command runs

    opts = vlp_options_from_args(args)
    res = vlp_to_csv(Path(args.frames), Path(args.camera), Path(args.leds), Path(args.out),
                     Path(args.tilt) if args.tilt else None, opts, force=args.force,
                     image_topic=args.image_topic, imu_topic=args.imu_topic)
    ids = sorted({f.landmark_id for f in res.fixes})
    tracked = sum(f.tracked for f in res.fixes)
    print(f"frames read: {res.n_frames}; LEDs decoded: {len(res.fixes)} fixes of "
          f"{len(ids)} LED(s) ({', '.join(ids) or 'none'})"
          f"{f', {tracked} of them by tracking' if tracked else ''}; frames without a "
          f"decodable LED: {res.n_frames_without_fix}")
    other = {k: v for k, v in sorted(res.counts.items()) if k not in ("decoded", "tracked")}
    if other:
        print("  not used: " + ", ".join(f"{v} {k}" for k, v in other.items()))
    print(f"  attitude: {res.tilt_source}")
    if res.n_ignored_files:
        print(f"  ignored {res.n_ignored_files} file(s) not named <t>.png")
    print(f"wrote {args.out}")
    return 0
