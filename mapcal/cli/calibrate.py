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
    bag_options_from_args,
    options_from_args,
    print_summary,
)
from mapcal.errors import InputError


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``calibrate`` sub-command."""
    p = subparsers.add_parser(
        "calibrate", help="calibrate a floor plan against a SLAM map with VLP landmarks",
        description="Calibrate a floor plan (layout.yaml) against a SLAM sensor map using VLP "
                    "observations and SLAM poses recorded at the same time. Writes "
                    "calibration.yaml, calibrated_map.yaml/.pgm, aligned_sensor_map.pgm, "
                    "overlay.png, labels.yaml and report.md into --out.")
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
    add_calibration_arguments(p)
    add_bag_stream_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``mapcal calibrate``."""
    from mapcal.jobs.calibration import Progress, calibrate_to_folder
    from mapcal.progress import cli_progress

    out = Path(args.out)
    if args.bag is None and (args.vlp is None or args.slam is None):
        raise InputError("calibrate needs --vlp V.csv and --slam P.tum, or --bag BAG for the "
                         "stream(s) not given as files")
    with cli_progress(label="mapcal calibrate") as progress:
        cal, notes = calibrate_to_folder(
            Path(args.layout), Path(args.sensor_map), Path(args.vlp) if args.vlp else None,
            Path(args.slam) if args.slam else None, out, options_from_args(args),
            force=args.force, progress=Progress(progress), bag=Path(args.bag) if args.bag else None,
            bag_options=bag_options_from_args(args))
    print_summary(cal, out, notes)
    return 0
