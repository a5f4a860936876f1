"""``mapcal demo [--out DIR]``: the whole job on the embedded scenario (``maps/demo/``).

Calibrates the demo floor plan against its SLAM map, then answers
"go to D49" from landmark 1 with the Dijkstra global planner and drives the
route with the DWA local planner in simulation. Everything goes into one
folder, written atomically: the calibration outputs, ``route.csv``,
``route.json``, ``route.png``, and a route section in ``report.md``.

The demo's streams were recorded with a known clock offset (its
``ground_truth.yaml``); it is used unless ``--time-offset`` is given.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from mapcal.atomic import FORCE_HELP
from mapcal.cli.options import (
    add_calibration_arguments,
    options_from_args,
    print_summary,
)

DEFAULT_OUT = "mapcal-demo"
DEFAULT_QUERY = "go to D49"


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``demo`` sub-command."""
    p = subparsers.add_parser(
        "demo", help="calibrate the embedded demo scenario, route to D49, write plots",
        description="Run mapcal on the embedded demo scenario (maps/demo/): calibrate its floor "
                    "plan against its SLAM map from the recorded VLP and SLAM streams, then plan "
                    f"'{DEFAULT_QUERY}' from landmark 1 on the fused map (plan walls and sensor "
                    "obstacles) and drive it with "
                    "the DWA local planner in simulation.")
    p.add_argument("--out", default=DEFAULT_OUT, metavar="DIR",
                   help=f"output folder (default ./{DEFAULT_OUT}; must be empty or new)")
    p.add_argument("--force", action="store_true", help=FORCE_HELP)
    p.add_argument("--from-frames", action="store_true",
                   help="start from the demo's ceiling-camera frames (maps/demo/camera/: 24 "
                        "frames of 320x240): camera VLP (mapcal vlp) instead of the recorded "
                        "vlp.csv, then the same calibration and route; writes its vlp.csv too")
    p.add_argument("--query", default=DEFAULT_QUERY, metavar="QUERY",
                   help=f"where to send the robot (default {DEFAULT_QUERY!r})")
    add_calibration_arguments(p)
    p.set_defaults(func=run, time_offset=None)


def run(args: argparse.Namespace) -> int:
    """Run :func:`mapcal.jobs.demo.run_demo` and print where everything went."""
    from mapcal.demo_data import demo_scenario_dir
    from mapcal.jobs.calibration import Progress
    from mapcal.jobs.demo import recorded_time_offset, run_demo
    from mapcal.progress import cli_progress

    src = demo_scenario_dir()
    print(f"demo scenario: {src}")
    if args.time_offset is None:
        args.time_offset = recorded_time_offset(src)
        print(f"clock offset recorded with the demo: --time-offset {args.time_offset:g} s")
    out = Path(args.out)
    with cli_progress(label="mapcal demo") as progress:
        demo = run_demo(out, options_from_args(args), query=args.query, force=args.force,
                        progress=Progress(progress), scenario=src, from_frames=args.from_frames)
    if demo.camera_vlp is not None:
        v = demo.camera_vlp
        print(f"camera VLP: {v.n_frames} frames of {src}/camera/frames -> {len(v.fixes)} fixes "
              f"({v.n_frames_without_fix} frames without a decodable LED); wrote {out}/vlp.csv")
    cal_run = demo.calibration
    print_summary(cal_run.calibration, out, cal_run.label_notes)
    for line in demo.summary:
        print(line)
    if demo.route.reachable:
        print(f"wrote {out}/route.csv, route.json, route.png; report: {out}/report.md; "
              f"picture: {out}/overlay.png")
    return 0
