"""``mapcal bag-info BAG [--json]``: storage, time span, topics and tf edges of a bag (DESIGN 4.8)."""

from __future__ import annotations

import argparse
import json

from mapcal.cli.options import add_msg_def_argument, msg_defs_from_args


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``bag-info`` sub-command."""
    p = subparsers.add_parser(
        "bag-info", help="list a ROS 1 / ROS 2 bag's topics and tf frames",
        description="Storage (rosbag1, sqlite3, mcap), time span, topics with types and counts, "
                    "and the /tf + /tf_static frame pairs of a ROS 1 .bag, a ROS 2 bag folder, "
                    "a .db3 or a .mcap file. start/end/duration_s are the bag's receive times "
                    "(as 'ros2 bag info' / 'rosbag info' report them); each tf frame pair also "
                    "gives start/end of its header stamps (the clock calibrate uses, e.g. sim "
                    "time). Topics whose types the bag does not define are listed and named as "
                    "not decodable.")
    p.add_argument("bag", metavar="BAG", help="bag file or ROS 2 bag folder")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object: path, storage, start, end, duration_s, topics "
                        "[{name, type, count}], tf [{parent, child, count, static, start, end}], "
                        "cannot_decode, embedded_definitions")
    add_msg_def_argument(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``mapcal bag-info``."""
    from mapcal.bags.info import bag_info, format_bag_info

    info = bag_info(args.bag, msg_defs_from_args(args))
    if args.json:
        print(json.dumps(info))
    else:
        print("\n".join(format_bag_info(info)))
    return 0
