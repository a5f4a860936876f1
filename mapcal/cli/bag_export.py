"""``mapcal bag-export BAG --out DIR``: a bag's streams as slam.tum / vlp.csv (DESIGN 4.8)."""

from __future__ import annotations

import argparse
from pathlib import Path

from mapcal.cli.options import add_bag_stream_arguments, bag_options_from_args


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``bag-export`` sub-command."""
    p = subparsers.add_parser(
        "bag-export", help="write a bag's SLAM and VLP streams as slam.tum / vlp.csv",
        description="Read the SLAM trajectory (a pose topic or the /tf chain) and, when a VLP "
                    "topic is found or named, the VLP observations of a bag exactly as "
                    "'calibrate --bag' would, and write them as slam.tum (TUM) and vlp.csv into "
                    "--out (for evo, plots, or calibrate --vlp/--slam). A VLP topic that carries "
                    "positions only needs --layout for its landmark ids, a custom type "
                    "--vlp-fields: without them only slam.tum is written, and the output says "
                    "which option is missing (a topic named with --vlp-topic is refused "
                    "instead: its vlp.csv was asked for).")
    p.add_argument("bag", metavar="BAG", help="bag file or ROS 2 bag folder")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (must be empty or new)")
    p.add_argument("--layout", metavar="L.yaml", default=None,
                   help="floor plan whose landmarks (with world coordinates) name position-only "
                        "VLP messages; without it such a topic found by name is reported and "
                        "only slam.tum is written (one named with --vlp-topic is refused)")
    p.add_argument("--force", action="store_true", help="replace a folder mapcal wrote")
    add_bag_stream_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``mapcal bag-export``."""
    from mapcal.jobs.bag_export import export_bag

    out = Path(args.out)
    streams, files = export_bag(Path(args.bag), out, bag_options_from_args(args),
                                layout_path=Path(args.layout) if args.layout else None,
                                force=args.force)
    assert streams.slam is not None
    print(f"SLAM: {len(streams.slam)} poses from {streams.slam_source}, "
          f"{streams.slam.t[0]:.3f} ... {streams.slam.t[-1]:.3f} s")
    if streams.vlp is not None:
        print(f"VLP:  {len(streams.vlp)} observations from {streams.vlp_source}, "
              f"{streams.vlp.t[0]:.3f} ... {streams.vlp.t[-1]:.3f} s")
    elif streams.vlp_skipped:
        print(f"VLP:  vlp.csv not written: {streams.vlp_skipped}")
    else:
        print("VLP:  no topic name contains 'vlp' (name one with --vlp-topic): not written")
    for note in streams.notes:
        print(f"  note: {note}")
    print(f"wrote {out}/: {', '.join(f.name for f in files)}")
    return 0
