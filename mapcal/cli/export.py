"""``mapcal export``: map_server files, named poses and a Nav2 route graph."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from mapcal.atomic import atomic_output_dir, check_output_dir
from mapcal.errors import InputError, OutputError
from mapcal.gridmap import load_map
from mapcal.nav.costmap import InflationParams
from mapcal.semantic.export import FORMATS, export_map, write_poses, write_route_graph, write_waypoints
from mapcal.semantic.labels import load_labels, snap_to_free
from mapcal.semantic.route_graph import build_route_graph

DESCRIPTION = """\
Export a map (and its labels) for ROS navigation stacks.

  ros1     map.yaml + map.pgm as ROS 1 map_saver writes them; poses.yaml with --labels
  nav2     the same with 'mode: trinary' (Nav2 map_saver_cli); poses.yaml and
           waypoints.yaml (Nav2 RViz panel) with --labels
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
(robot_radius + footprint_padding) unless --no-snap;
each move is reported on stderr.
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``export`` sub-command."""
    p = subparsers.add_parser(
        "export", help="write map_server / Nav2 files, named poses, a Nav2 route graph",
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("map", metavar="MAP.yaml", help="map_server YAML of the map to export")
    p.add_argument("--format", required=True, choices=FORMATS, help="what to write")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (must be new or empty)")
    p.add_argument("--labels", metavar="labels.yaml", help="labels in the map frame (docs/formats.md)")
    p.add_argument("--force", action="store_true", help="replace a non-empty --out folder")
    p.add_argument("--dialect", choices=("nav2", "ros1"), default="nav2",
                   help="rules for reading MAP.yaml (default nav2: inclusive thresholds)")
    p.add_argument("--params", metavar="ros_params.yaml",
                   help="ROS costmap parameter file (robot_radius, inflation_radius, "
                   "cost_scaling_factor, ...) for snapping and edge checks")
    p.add_argument("--robot-radius", type=float, metavar="M",
                   help="robot_radius in metres, overrides --params "
                   f"(default {InflationParams().robot_radius}, TurtleBot3 Burger)")
    p.add_argument("--inflation-radius", type=float, metavar="M",
                   help=f"costmap inflation_radius in metres (default {InflationParams().inflation_radius})")
    p.add_argument("--no-snap", action="store_true",
                   help="keep label positions as given, even in obstacles")
    p.add_argument("--straight-only", action="store_true",
                   help="geojson: only straight label-to-label edges, no planned connections")
    p.set_defaults(func=run)


def _inside(path: Path, folder: Path) -> bool:
    try:
        path.resolve().relative_to(folder.resolve())
    except ValueError:
        return False
    return True


def _inflation_params(args: argparse.Namespace) -> InflationParams:
    """Costmap parameters: ``--params`` file, then the explicit options."""
    base = InflationParams()
    if args.params:
        from mapcal.nav.ros_params import load_nav_params

        base = load_nav_params(args.params).costmap
    changes = {k: v for k, v in (("robot_radius", args.robot_radius),
                                 ("inflation_radius", args.inflation_radius)) if v is not None}
    return dataclasses.replace(base, **changes)


def run(args: argparse.Namespace) -> int:
    """Load the inputs, write the export atomically, print what was written."""
    out = Path(args.out)
    check_output_dir(out, args.force)
    inputs = [Path(args.map)] + ([Path(args.labels)] if args.labels else [])
    for src in inputs:
        if out.exists() and _inside(src, out):
            raise OutputError(f"--out {out}: holds the input {src}; choose another output folder")
    if args.format == "geojson" and not args.labels:
        raise InputError("--format geojson: the route graph's nodes are labels; pass --labels labels.yaml")
    params = _inflation_params(args)
    occ_map = load_map(args.map, dialect=args.dialect)
    labels = load_labels(args.labels) if args.labels else []
    notes: list[str] = []
    if labels and not args.no_snap:
        labels, notes = snap_to_free(labels, occ_map, params.inscribed_radius)
    written: list[Path] = []
    with atomic_output_dir(out, args.force) as tmp:
        if args.format in ("ros1", "nav2"):
            written += export_map(occ_map, tmp, args.format)
            if labels:
                written.append(write_poses(labels, tmp / "poses.yaml"))
            if labels and args.format == "nav2":
                written.append(write_waypoints(labels, tmp / "waypoints.yaml"))
        else:
            graph, graph_notes = build_route_graph(occ_map, labels, inflation=params,
                                                   planned=not args.straight_only)
            notes += graph_notes
            written.append(write_route_graph(graph, tmp / "route_graph.geojson"))
    for note in notes:
        print(f"note: {note}", file=sys.stderr)
    for path in written:
        print(out / path.name)
    return 0
