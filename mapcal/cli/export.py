"""``mapcal export``: map_server files, named poses and a Nav2 route graph."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mapcal.atomic import FORCE_HELP
from mapcal.jobs.export import MAX_RADIUS_M
from mapcal.nav.costmap import InflationParams
from mapcal.semantic.export import FORMATS

DESCRIPTION = """\
Export a map (and its labels) for ROS navigation stacks.

  ros1     map.yaml + map.pgm as ROS 1 map_saver writes them; poses.yaml with --labels
  nav2     the same with 'mode: trinary' (Nav2 map_saver_cli); poses.yaml and
           waypoints.yaml (Nav2 RViz panel) with --labels. The RViz Nav2 panel
           loads waypoints.yaml in Jazzy and later (its waypoint mode: "Load
           WPs"); Humble's panel has no waypoint file loading.
  geojson  route_graph.geojson, a Nav2 Route Server graph: one node per label,
           collision-free straight edges (checked on the inflated costmap) and
           planned connections through via nodes (needs --labels)

poses.yaml holds one named pose per label, keyed by label id, in the map frame:
  frame_id: map
  poses:
    D49: {name: ..., aliases: [...], pose: [x, y, theta], has_heading: true,
          position: {x, y, z}, orientation: {x, y, z, w}}
(pose as in a nav2_docking dock database, position/orientation as a
geometry_msgs/Pose; has_heading false: the label has no heading, theta 0).
waypoints.yaml is the Nav2 RViz panel's waypoint file (orientation [w, x, y, z]).
Route graph nodes carry metadata {kind: label, label_id, name, aliases, yaw} or
{kind: via}; edges {length_m, kind: straight | planned}, both directions.

Maps are written trinary (free 254, occupied 0, unknown 205) with
occupied_thresh 0.65 and free_thresh 0.196 - never 0.25, which would read the
unknown gray 205 back as free. Labels in or too near an obstacle are moved to
the nearest reachable free cell outside the costmap's inscribed radius
(robot_radius + footprint_padding, or a --params footprint polygon's inscribed
radius as costmap_2d computes it) unless --no-snap; each move is reported on
stderr. Labels outside the map are refused (exit 2, one error line naming
them), as mapcal route refuses a start or goal outside the map. --params keys
not used are listed in one warning on stderr (--strict-params: unknown keys
are errors); an inflation_radius smaller than the inscribed radius gets Nav2's
warning.
"""


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``export`` sub-command."""
    p = subparsers.add_parser(
        "export", help="write map_server / Nav2 files, named poses, a Nav2 route graph",
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("map", metavar="MAP.yaml", help="map_server YAML of the map to export")
    p.add_argument("--format", required=True, choices=FORMATS, help="what to write")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (must be new or empty)")
    p.add_argument("--labels", metavar="labels.yaml", help="labels in the map frame (docs/formats.md)")
    p.add_argument("--force", action="store_true", help=FORCE_HELP)
    p.add_argument("--dialect", choices=("nav2", "ros1"), default="nav2",
                   help="rules for reading MAP.yaml (default nav2: inclusive thresholds)")
    p.add_argument("--params", metavar="ros_params.yaml",
                   help="ROS costmap parameter file (robot_radius, inflation_radius, "
                   "cost_scaling_factor, ...) for snapping and edge checks")
    p.add_argument("--strict-params", action="store_true",
                   help="unknown keys in --params are errors (default: one warning)")
    p.add_argument("--robot-radius", type=float, metavar="M",
                   help=f"robot_radius in metres (0..{MAX_RADIUS_M:g}), overrides --params "
                   f"(default {InflationParams().robot_radius}, TurtleBot3 Burger)")
    p.add_argument("--inflation-radius", type=float, metavar="M",
                   help=f"costmap inflation_radius in metres, 0..{MAX_RADIUS_M:g} "
                        f"(default {InflationParams().inflation_radius})")
    p.add_argument("--no-snap", action="store_true",
                   help="keep label positions as given, even in obstacles")
    p.add_argument("--straight-only", action="store_true",
                   help="geojson: only straight label-to-label edges, no planned connections")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run :func:`mapcal.jobs.export.export_to_folder`; print what was written."""
    from mapcal.jobs.export import export_to_folder, inflation_params

    out = Path(args.out)
    warnings: list[str] = []
    params = inflation_params(Path(args.params) if args.params else None,
                              robot_radius=args.robot_radius, inflation_radius=args.inflation_radius,
                              strict=args.strict_params, warnings=warnings)
    for warning in warnings:
        print(f"warning: {warning}", file=sys.stderr)
    result = export_to_folder(Path(args.map), args.format, out,
                              labels_path=Path(args.labels) if args.labels else None,
                              inflation=params, dialect=args.dialect, snap=not args.no_snap,
                              straight_only=args.straight_only, force=args.force,
                              params_path=Path(args.params) if args.params else None)
    for warning in result.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    for note in result.notes:
        print(f"note: {note}", file=sys.stderr)
    for name in result.files:
        print(out / name)
    return 0
