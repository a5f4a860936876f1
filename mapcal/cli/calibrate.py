"""``mapcal calibrate``: floor plan + sensor map + VLP/SLAM streams -> calibrated map, labels, report.

Parses the options and runs :func:`mapcal.jobs.calibration.calibrate_to_folder`,
which reads the inputs, calibrates, carries the layout's labels into the map
frame and writes every output into ``--out`` atomically.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from mapcal.atomic import FORCE_HELP
from mapcal.cli.options import (
    add_bag_stream_arguments,
    add_calibration_arguments,
    add_camera_vlp_arguments,
    bag_options_from_args,
    options_from_args,
    print_summary,
    vlp_options_from_args,
)
from mapcal.errors import InputError

INPUT_FORMATS = """\
input formats (all of them: 'mapcal formats', which prints docs/formats.md):
  --layout L.yaml     floor plan: image (any 8-bit image, relative to the YAML), landmarks
                      (id, pixel [u, v] = the light's mark, optional world [x, y, z]),
                      labels (id, name, pixel [u, v], optional yaw_deg, aliases)
                        image: floor.png
                        landmarks:
                          - {id: 1, pixel: [412.0, 233.5], world: [3.2, 7.9, 2.8]}
                        labels:
                          - {id: D49, name: "Johnny's cubicle", pixel: [530, 310], aliases: [johnny]}
  --sensor-map S.yaml ROS map_server YAML + PGM/PNG (as map_saver writes it)
  --vlp V.csv         header t,landmark_id,x,y: seconds, landmark id, VLP position (m)
                        t,landmark_id,x,y
                        1700000012.25,1,3.18,7.93
  --slam P.tum        TUM lines 't tx ty tz qx qy qz qw' (evo / rosbag exports) or CSV
                      t,x,y,yaw (seconds, metres, radians) of the robot in the SLAM map frame
  --bag BAG           a ROS 1 .bag / ROS 2 bag (.db3, .mcap) supplying the VLP and/or pose
                      streams not given as files ('mapcal bag-info BAG' lists its topics)
  --frames DIR|BAG    instead of --vlp: ceiling-camera frames, with --camera C.yaml --leds
                      L.yaml [--tilt T.csv] as `mapcal vlp` takes them (DESIGN 4.10)

example:
  mapcal calibrate --layout layout.yaml --sensor-map sensor_map.yaml --vlp vlp.csv \\
      --slam slam.tum --out calib/
  mapcal calibrate --layout layout.yaml --sensor-map sensor_map.yaml --frames camera/frames \\
      --camera camera/camera.yaml --leds camera/leds.yaml --tilt camera/tilt.csv \\
      --slam slam.tum --out calib/
"""


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``calibrate`` sub-command."""
    p = subparsers.add_parser(
        "calibrate", help="calibrate a floor plan against a SLAM map with VLP landmarks",
        description="Calibrate a floor plan (layout.yaml) against a SLAM sensor map using VLP "
                    "observations and SLAM poses recorded at the same time. Writes "
                    "calibration.yaml, calibrated_map, aligned_sensor_map and fused_map "
                    "(.yaml/.pgm; fused_map is the one to navigate on), overlay.png, labels.yaml "
                    "and report.md into --out.",
        epilog=INPUT_FORMATS, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--layout", required=True, metavar="L.yaml", help="floor plan (layout.yaml)")
    p.add_argument("--sensor-map", required=True, metavar="S.yaml", help="SLAM map (map_server YAML)")
    p.add_argument("--vlp", metavar="V.csv", default=None,
                   help="VLP observations: t,landmark_id,x,y (or from --bag)")
    p.add_argument("--slam", metavar="P.tum", default=None,
                   help="SLAM poses: TUM (t tx ty tz qx qy qz qw) or CSV t,x,y,yaw (or from --bag)")
    p.add_argument("--bag", metavar="BAG", default=None,
                   help="ROS 1 .bag, ROS 2 bag folder, .db3 or .mcap supplying whichever of "
                        "--vlp / --slam is not given")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (must be empty or new)")
    p.add_argument("--force", action="store_true", help=FORCE_HELP)
    p.add_argument("--max-pixels", type=int, default=None, metavar="N",
                   help="refuse plan / map images with more pixels (default 400000000 or "
                        "$MAPCAL_MAX_PIXELS)")
    add_calibration_arguments(p)
    add_bag_stream_arguments(p)
    g = p.add_argument_group(
        "camera VLP (DESIGN 4.10): --frames instead of --vlp runs `mapcal vlp` on the frames and "
        "calibrates with its stream (also written as vlp.csv into --out)")
    g.add_argument("--frames", metavar="DIR|BAG", default=None,
                   help="folder of <t>.png ceiling-camera frames, or a bag with an image topic")
    add_camera_vlp_arguments(g, required=False, method_flag="--vlp-method",
                             fit_flag="--vlp-fit")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``mapcal calibrate``."""
    from mapcal.jobs.calibration import Progress, calibrate_to_folder
    from mapcal.progress import cli_progress

    out = Path(args.out)
    if args.frames is not None:
        return _run_from_frames(args, out)
    camera_only = [f for f, v in (("--camera", args.camera), ("--leds", args.leds),
                                  ("--tilt", args.tilt)) if v is not None]
    if camera_only:
        raise InputError(f"{camera_only[0]} is a camera VLP input: give --frames DIR|BAG with it "
                         "(or leave it out and give --vlp V.csv)")
    if args.bag is None and (args.vlp is None or args.slam is None):
        raise InputError("calibrate needs --vlp V.csv and --slam P.tum, or --bag BAG for the "
                         "stream(s) not given as files")
    with cli_progress(label="mapcal calibrate") as progress:
        cal, notes = calibrate_to_folder(
            Path(args.layout), Path(args.sensor_map), Path(args.vlp) if args.vlp else None,
            Path(args.slam) if args.slam else None, out, options_from_args(args),
            force=args.force, progress=Progress(progress), bag=Path(args.bag) if args.bag else None,
            bag_options=bag_options_from_args(args), max_pixels=args.max_pixels)
    print_summary(cal, out, notes)
    return 0


def _run_from_frames(args: argparse.Namespace, out: Path) -> int:
    """``calibrate --frames``: camera VLP straight into the calibration."""
    from mapcal.jobs.calibration import Progress
    from mapcal.jobs.camera_calibration import CameraSources, calibrate_from_frames
    from mapcal.progress import cli_progress

    if args.vlp is not None:
        raise InputError("give either --vlp V.csv or --frames DIR|BAG (camera VLP), not both")
    if args.camera is None or args.leds is None:
        raise InputError("--frames needs --camera CAMERA.yaml and --leds LEDS.yaml (as mapcal vlp)")
    if args.slam is None and args.bag is None:
        raise InputError("calibrate --frames needs --slam P.tum, or --bag BAG for the SLAM poses")
    camera = CameraSources(Path(args.frames), Path(args.camera), Path(args.leds),
                           Path(args.tilt) if args.tilt else None, args.image_topic,
                           args.imu_topic)
    with cli_progress(label="mapcal calibrate") as progress:
        cal, notes, vlp = calibrate_from_frames(
            Path(args.layout), Path(args.sensor_map), camera,
            Path(args.slam) if args.slam else None, out, options_from_args(args),
            vlp_options_from_args(args), force=args.force, progress=Progress(progress),
            bag=Path(args.bag) if args.bag else None, bag_options=bag_options_from_args(args),
            max_pixels=args.max_pixels)
    tracked = sum(f.tracked for f in vlp.fixes)
    print(f"camera VLP: {vlp.n_frames} frames -> {len(vlp.fixes)} fixes"
          f"{f' ({tracked} by tracking)' if tracked else ''}, "
          f"{vlp.n_frames_without_fix} frames without a decodable LED; attitude: "
          f"{vlp.tilt_source}; wrote {out}/vlp.csv")
    print_summary(cal, out, notes)
    return 0
