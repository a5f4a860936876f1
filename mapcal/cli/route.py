"""``mapcal route``: plan (and simulate) a route to a label or a coordinate goal."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from mapcal.atomic import FORCE_HELP

DESCRIPTION = """\
Plan a route on a map with an inflated costmap (costmap_2d) and a Dijkstra
potential field (navfn), or A* / an OMPL planner; --simulate drives it with the
DWA local planner on a simulated differential-drive robot (TurtleBot3 Burger
defaults; ROS parameter files via --params).

Goal: a QUERY resolved against --labels ("go to D49", "D49", "johnny",
"from B01 to D50") or --to X,Y[,YAW]. Start: --from X,Y[,YAW] or --from LABEL
(or the query's "from ..."). Coordinates are map-frame metres, yaw in radians
(wrapped to (-pi, pi], as the output shows it: --to 1,2,9 has yaw 2.717);
negative values work (--from -1.5,2). A goal without a yaw has no heading
constraint: its waypoint keeps the direction of travel (the start's yaw when
start and goal coincide). A start or goal inside an obstacle is
moved to the nearest free cell within the planner tolerance (0.5 m) and
reported. --out DIR writes route.csv (x,y,yaw), route.png and route.json;
--json prints the route as one JSON object. --cache DIR keeps the potential
field of each goal, so repeated queries to one goal are fast (a changed map
or parameter makes a new entry).

--params reads a ROS 1 move_base or Nav2 parameter file (nav2_params.yaml,
turtlebot3's burger.yaml, costmap_common_params.yaml, ...): the global costmap
(robot_radius or footprint + footprint_padding, inflation layer), the ACTIVE
global planner (planner_plugins / base_global_planner) and local planner
(controller_plugins + goal checker / base_local_planner). Keys not used are
listed in one warning on stderr (as ROS ignores undeclared parameters);
--strict-params makes unknown keys errors, with "did you mean" suggestions.
An inflation_radius smaller than the inscribed radius is warned about as Nav2
does: cells beyond it are not costed (as in costmap_2d), so routes may pass
nearer walls than the robot's radius.
The planner is --planner, else the file's (NavFn use_astar: true -> astar).

Exit status: 0 routed (with --simulate: and arrived); 2 bad request or
unreachable goal (one 'error:' line; with --json the object is still printed,
"reachable": false and "reason", "length_m" and "cost" null);
3 with --simulate when the plan was found but the simulated robot did NOT
arrive (the JSON says "arrived": false and the simulation's "reason"). A run
that arrived after touching an obstacle exits 0 but says "COLLIDED n times"
(the JSON's "collisions").
"""


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``route`` sub-command."""
    from mapcal.nav.planners import planner_help

    p = subparsers.add_parser("route", help="plan a route to a label or position (Dijkstra + DWA)",
                              description=DESCRIPTION, epilog=_params_epilog(),
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("query", nargs="?", metavar="QUERY",
                   help='place query, e.g. "go to D49", "johnny", "from B01 to D50" (needs --labels)')
    p.add_argument("--map", required=True, metavar="MAP.yaml", help="map_server YAML")
    p.add_argument("--labels", metavar="labels.yaml", help="labels in the map frame")
    p.add_argument("--to", metavar="X,Y[,YAW]", help="goal position instead of a QUERY")
    p.add_argument("--from", dest="start", metavar="X,Y[,YAW]|LABEL", help="start pose or label")
    p.add_argument("--planner", default=None, metavar="NAME",
                   help=planner_help() + "; with --params and no --planner, the file's choice "
                        "(NavFn use_astar: true -> astar)")
    p.add_argument("--params", metavar="ros_params.yaml",
                   help="ROS 1 move_base / Nav2 parameter YAML (costmap, planner, local planner)")
    p.add_argument("--strict-params", action="store_true",
                   help="unknown keys in --params are errors (default: one warning)")
    p.add_argument("--simulate", action="store_true", help="drive the plan with DWA in simulation")
    p.add_argument("--out", metavar="DIR", help="write route.csv, route.png, route.json here")
    p.add_argument("--force", action="store_true", help=FORCE_HELP)
    p.add_argument("--json", action="store_true", help="print the route as one JSON object")
    p.add_argument("--cache", metavar="DIR", help="cache folder for goal potential fields")
    p.add_argument("--time-budget", type=float, default=1.0, metavar="S",
                   help="planning time for the OMPL planners, seconds, at most 60 (PRM's "
                        "roadmap grows for as long as it is given; default 1.0)")
    p.add_argument("--seed", type=int, default=0,
                   help="random seed of the OMPL planners, 0..2**64-1 (default 0)")
    p.set_defaults(func=run)


def _params_epilog() -> str:
    """The ROS parameter names --params reads, with their defaults."""
    import dataclasses
    import textwrap

    from mapcal.nav.ros_params import NavParams, defaults_help, ranges_help

    base = NavParams()
    parts = []
    for title, comp in (("costmap (costmap_2d, inflation layer)", base.costmap),
                        ("global planner (navfn / global_planner)", base.planner),
                        ("local planner (DWAPlannerROS)", base.dwa),
                        ("recoveries (move_base / Nav2, --simulate)", base.recovery)):
        names = ", ".join(f"{f.name}={getattr(comp, f.name)}" for f in dataclasses.fields(comp))
        parts.append(textwrap.fill(f"{title}: {names}", width=88, subsequent_indent="  "))
    ranges = textwrap.fill("allowed ranges (errors name the key): " + ranges_help(), width=88,
                           subsequent_indent="  ")
    return ("--params keys (ROS names, mapcal defaults):\n" + "\n".join(parts) + "\n" + ranges
            + "\n" + defaults_help())


def run(args: argparse.Namespace) -> int:
    """Parse the request, run :func:`mapcal.jobs.routing.route_request`, print the result."""
    from mapcal.jobs.routing import RouteOptions, route_request, route_summary_lines
    from mapcal.progress import cli_progress

    options = RouteOptions(planner=args.planner, params=_path(args.params),
                           strict_params=args.strict_params, simulate=args.simulate,
                           cache=_path(args.cache), time_budget=args.time_budget, seed=args.seed)
    with cli_progress(json_output=args.json, label="mapcal route") as progress:
        run_ = route_request(Path(args.map), query=args.query, to=args.to, start=args.start,
                             labels_path=_path(args.labels), options=options, out=_path(args.out),
                             force=args.force, raise_unreachable=False, progress=progress)
    for warning in run_.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    if not run_.result.reachable:  # main() prints the one error line (with --json: the object)
        raise run_.unreachable_error(Path(args.map))
    for note in run_.notes:
        print(f"note: {note}", file=sys.stderr)
    if args.json:
        print(json.dumps(run_.to_json_dict()))
    else:
        for line in route_summary_lines(run_.result, run_.endpoints.goal_info):
            print(line)
        if args.out:
            print(f"wrote {args.out}/route.csv, route.png, route.json")
    sim = run_.result.simulation
    return 3 if sim is not None and not sim.arrived else 0


def _path(text: str | None) -> Path | None:
    return Path(text) if text else None
