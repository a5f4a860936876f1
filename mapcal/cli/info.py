"""``mapcal info MAP.yaml``: size, resolution, origin and occupancy counts of a map."""

from __future__ import annotations

import argparse
import json
import sys

from mapcal.gridmap import DIALECTS, load_map, occupancy_counts


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``info`` sub-command."""
    p = subparsers.add_parser(
        "info", help="size, resolution, origin and occupancy counts of a map_server map",
        description="Print a map_server map's size, resolution, origin and the counts of free (0), "
                    "occupied (100), unknown (-1) and other OccupancyGrid values, as Nav2's "
                    "map_server would load them.")
    p.add_argument("map", metavar="MAP.yaml", help="map_server YAML file")
    p.add_argument("--dialect", choices=DIALECTS, default="nav2",
                   help="loader rules: nav2 (main/jazzy map_io, default) or ros1 (map_server)")
    p.add_argument("--max-pixels", type=int, default=None, metavar="N",
                   help="refuse images with more pixels (default 400000000 or $MAPCAL_MAX_PIXELS)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Load the map and print its summary."""
    occ_map = load_map(args.map, dialect=args.dialect, max_pixels=args.max_pixels)
    counts = occupancy_counts(occ_map.to_occupancy_grid())
    info = {
        "width": occ_map.width,
        "height": occ_map.height,
        "resolution": occ_map.resolution,
        "origin": list(occ_map.origin),
        **counts,
    }
    for warning in occ_map.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    if args.json:
        if occ_map.warnings:
            info["warnings"] = list(occ_map.warnings)
        print(json.dumps(info))
        return 0
    x_min, x_max, y_min, y_max = occ_map.extent()
    total = occ_map.width * occ_map.height
    print(f"map:        {occ_map.path}")
    print(f"image:      {occ_map.image_path} ({occ_map.width} x {occ_map.height} px, mode "
          f"{occ_map.mode}, negate {int(occ_map.negate)})")
    print(f"resolution: {occ_map.resolution:g} m/px "
          f"({occ_map.width * occ_map.resolution:.2f} x {occ_map.height * occ_map.resolution:.2f} m)")
    print(f"origin:     [{occ_map.origin[0]:g}, {occ_map.origin[1]:g}, {occ_map.origin[2]:g}] "
          f"(x {x_min:.2f}..{x_max:.2f} m, y {y_min:.2f}..{y_max:.2f} m)")
    print(f"thresholds: occupied {occ_map.occupied_thresh:g}, free {occ_map.free_thresh:g} "
          f"({args.dialect} rules)")
    for key in ("free", "occupied", "unknown", "other"):
        print(f"{key + ':':11} {counts[key]:>10} ({100.0 * counts[key] / total:5.1f} %)")
    if occ_map.origin[2] != 0.0:
        print("note:       origin yaw is stored but ignored, as by costmap_2d and navfn")
    return 0
