"""``mapcal demo [--out DIR]``: the whole job on the embedded scenario (``maps/demo/``).

Calibrates the demo floor plan against its SLAM map and says where every
output went. The demo's streams were recorded with a known clock offset
(its ``ground_truth.yaml``); it is used unless ``--time-offset`` is given.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from mapcal.cli.calibrate import (TIME_OFFSET_HELP, Progress, add_calibration_arguments,
                                  calibrate_to_folder, options_from_args, print_summary)
from mapcal.demo_data import demo_scenario_dir
from mapcal.imageio import load_yaml_mapping

DEFAULT_OUT = "mapcal-demo"


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``demo`` sub-command."""
    p = subparsers.add_parser(
        "demo", help="calibrate the embedded demo scenario and show where the outputs went",
        description="Run mapcal on the embedded demo scenario (maps/demo/): calibrate its floor "
                    "plan against its SLAM map from the recorded VLP and SLAM streams.")
    p.add_argument("--out", default=DEFAULT_OUT, metavar="DIR",
                   help=f"output folder (default ./{DEFAULT_OUT}; must be empty or new)")
    p.add_argument("--force", action="store_true", help="replace a non-empty --out folder")
    add_calibration_arguments(p, time_offset_help=TIME_OFFSET_HELP.replace(
        "Default 0", "Default: the offset recorded with the demo (its ground_truth.yaml)"))
    p.set_defaults(func=run, time_offset=None)


def _recorded_offset(src: Path) -> float:
    truth_path = src / "ground_truth.yaml"
    if not truth_path.is_file():
        return 0.0
    value = load_yaml_mapping(truth_path, what="demo ground truth").get("time_offset", 0.0)
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else 0.0


def run(args: argparse.Namespace) -> int:
    """Run the demo."""
    src = demo_scenario_dir()
    out = Path(args.out)
    print(f"demo scenario: {src}")
    if args.time_offset is None:
        args.time_offset = _recorded_offset(src)
        print(f"clock offset recorded with the demo: --time-offset {args.time_offset:g} s")
    cal, notes = calibrate_to_folder(src / "layout.yaml", src / "sensor_map.yaml", src / "vlp.csv",
                                     src / "slam.tum", out, options_from_args(args),
                                     force=args.force, progress=Progress())
    print_summary(cal, out, notes)
    return 0
