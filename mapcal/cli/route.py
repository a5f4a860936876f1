"""``mapcal route``: plan (and simulate) a route to a label or a coordinate goal."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from mapcal.atomic import atomic_output_dir, check_output_dir
from mapcal.errors import InputError, PlanningError

DESCRIPTION = """\
Plan a route on a map with an inflated costmap (costmap_2d) and a Dijkstra
potential field (navfn), or A* / an OMPL planner; --simulate drives it with the
DWA local planner on a simulated differential-drive robot (TurtleBot3 Burger
defaults; ROS parameter files via --params).

Goal: a QUERY resolved against --labels ("go to D49", "D49", "johnny",
"from B01 to D50") or --to X,Y[,YAW]. Start: --from X,Y[,YAW] or --from LABEL
(or the query's "from ..."). Coordinates are map-frame metres, yaw in radians;
negative values work (--from -1.5,2). A start or goal inside an obstacle is
moved to the nearest free cell within the planner tolerance (0.5 m) and
reported. --out DIR writes route.csv (x,y,yaw), route.png and route.json;
--json prints the route as one JSON object. --cache DIR keeps the potential
field of each goal, so repeated queries to one goal are fast (a changed map
or parameter makes a new entry).

Exit status: 0 routed, 2 bad request or unreachable goal (one 'error:' line).
"""


def register(subparsers: Any) -> None:
    """Add the ``route`` sub-command."""
    from mapcal.nav.planners import planner_help, planner_names

    p = subparsers.add_parser("route", help="plan a route to a label or position (Dijkstra + DWA)",
                              description=DESCRIPTION, epilog=_params_epilog(),
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("query", nargs="?", metavar="QUERY",
                   help='place query, e.g. "go to D49", "johnny", "from B01 to D50" (needs --labels)')
    p.add_argument("--map", required=True, metavar="MAP.yaml", help="map_server YAML")
    p.add_argument("--labels", metavar="labels.yaml", help="labels in the map frame")
    p.add_argument("--to", metavar="X,Y[,YAW]", help="goal position instead of a QUERY")
    p.add_argument("--from", dest="start", metavar="X,Y[,YAW]|LABEL", help="start pose or label")
    p.add_argument("--planner", default=planner_names()[0], metavar="NAME",
                   help=planner_help())
    p.add_argument("--params", metavar="ros_params.yaml",
                   help="ROS costmap / global_planner / DWAPlannerROS parameter YAML")
    p.add_argument("--simulate", action="store_true", help="drive the plan with DWA in simulation")
    p.add_argument("--out", metavar="DIR", help="write route.csv, route.png, route.json here")
    p.add_argument("--force", action="store_true", help="replace a non-empty --out folder")
    p.add_argument("--json", action="store_true", help="print the route as one JSON object")
    p.add_argument("--cache", metavar="DIR", help="cache folder for goal potential fields")
    p.add_argument("--time-budget", type=float, default=1.0, metavar="S",
                   help="planning time for the OMPL planners, seconds (default 1.0)")
    p.add_argument("--seed", type=int, default=0, help="random seed of the OMPL planners")
    p.set_defaults(func=run)


def _params_epilog() -> str:
    """The ROS parameter names --params reads, with their defaults."""
    import dataclasses
    import textwrap

    from mapcal.nav.ros_params import NavParams

    base = NavParams()
    parts = []
    for title, comp in (("costmap (costmap_2d, inflation layer)", base.costmap),
                        ("global planner (navfn / global_planner)", base.planner),
                        ("local planner (DWAPlannerROS)", base.dwa)):
        names = ", ".join(f"{f.name}={getattr(comp, f.name)}" for f in dataclasses.fields(comp))
        parts.append(textwrap.fill(f"{title}: {names}", width=88, subsequent_indent="  "))
    return "--params keys (ROS names, defaults):\n" + "\n".join(parts)


def parse_pose(text: str, option: str = "--from") -> tuple[float, float, float | None] | None:
    """``X,Y`` or ``X,Y,YAW`` (map-frame metres, radians) -> pose.

    Returns None when ``text`` is not a list of numbers, or is a single number:
    then it names a label (ids such as room numbers ``101`` are labels too).
    Raises :class:`InputError` for 4+ numbers or non-finite values.
    """
    parts = [t.strip() for t in text.replace(";", ",").split(",")]
    try:
        vals = [float(t) for t in parts]
    except ValueError:
        return None
    if len(vals) == 1:
        return None
    if len(vals) not in (2, 3) or not all(math.isfinite(v) for v in vals):
        raise InputError(f"{option} {text!r}: give X,Y or X,Y,YAW (finite metres, radians) "
                         "or a label")
    return (vals[0], vals[1], vals[2] if len(vals) == 3 else None)


def _resolve(args: argparse.Namespace) -> tuple[tuple, tuple, dict, dict]:
    """Start and goal poses plus their JSON descriptions (label ids)."""
    if args.query and args.to:
        raise InputError("give either a QUERY or --to X,Y[,YAW], not both")
    if not args.query and not args.to:
        raise InputError("no goal: give a QUERY (with --labels) or --to X,Y[,YAW]")
    labels = None
    if args.labels:
        from mapcal.semantic.labels import load_labels

        labels = load_labels(args.labels)
    start = goal = None
    start_info: dict = {}
    goal_info: dict = {}
    if args.query:
        if labels is None:
            raise InputError(f"QUERY {args.query!r} names a place: pass --labels labels.yaml "
                             "(or give the goal as --to X,Y[,YAW])")
        from mapcal.semantic.query import parse_route_query

        rq = parse_route_query(args.query, labels)
        goal = (rq.goal.x, rq.goal.y, rq.goal.yaw)
        goal_info = {"id": rq.goal.id, "name": rq.goal.name}
        if rq.start is not None:
            if args.start:
                raise InputError(f"QUERY {args.query!r} already names the start "
                                 f"({rq.start.id}); drop --from or the 'from' part")
            start = (rq.start.x, rq.start.y, rq.start.yaw)
            start_info = {"id": rq.start.id, "name": rq.start.name}
    else:
        goal = parse_pose(args.to, "--to")
        if goal is None:
            raise InputError(f"--to {args.to!r}: give X,Y or X,Y,YAW; use a QUERY for labels")
    if start is None:
        if not args.start:
            raise InputError("no start: give --from X,Y[,YAW] or --from LABEL "
                             '(or a query "from A to B")')
        start = parse_pose(args.start, "--from")
        if start is None:
            if labels is None:
                raise InputError(f"--from {args.start!r} names a label: pass --labels labels.yaml")
            from mapcal.semantic.query import resolve_label

            lab = resolve_label(args.start, labels)
            start = (lab.x, lab.y, lab.yaw)
            start_info = {"id": lab.id, "name": lab.name}
    return start, goal, start_info, goal_info


def _csv(waypoints: Any) -> bytes:
    lines = ["x,y,yaw"] + [f"{x:.6f},{y:.6f},{yaw:.6f}" for x, y, yaw in waypoints]
    return ("\n".join(lines) + "\n").encode()


def route_summary_lines(result: Any, start_info: dict, goal_info: dict) -> list[str]:
    """The route and simulation summary, one line each (printed, and used in reports)."""
    gid = goal_info.get("id")
    goal = f"{gid} " if gid else ""
    lines = [f"route to {goal}({result.goal[0]:.3f}, {result.goal[1]:.3f}) with {result.planner}: "
             f"reachable, length {result.length_m:.2f} m, cost {result.cost:.1f}, "
             f"planning {result.plan_ms:.1f} ms, {len(result.waypoints)} waypoints"]
    s = result.simulation
    if s is not None:
        state = "arrived" if s.arrived else f"did NOT arrive ({s.reason})"
        lines.append(f"simulation: {state} in {s.time_s:.1f} s, final error {s.final_error_m:.3f} m, "
                     f"yaw error {s.final_yaw_error:.3f} rad, min clearance {s.min_clearance_m:.3f} m, "
                     f"{s.collisions} collisions")
    return lines


def write_route_files(result: Any, folder: Path, start_info: dict, goal_info: dict) -> None:
    """Write route.csv (x,y,yaw), route.json (the --json object) and route.png into ``folder``."""
    from mapcal.nav.plot import render_route_png

    traj = result.simulation.trajectory if result.simulation is not None else None
    png = render_route_png(result.costmap, result.waypoints, traj,
                           title="; ".join(route_summary_lines(result, start_info, goal_info)))
    (folder / "route.csv").write_bytes(_csv(result.waypoints))
    doc = result.to_json_dict(start_info, goal_info)
    (folder / "route.json").write_text(json.dumps(doc, indent=1) + "\n")
    (folder / "route.png").write_bytes(png)


def run(args: argparse.Namespace) -> int:
    """Resolve start and goal, plan, print, write outputs."""
    from mapcal.gridmap import load_map
    from mapcal.nav.planners import planner_names
    from mapcal.nav.route import plan_route
    from mapcal.progress import cli_progress

    if args.planner not in planner_names():
        raise PlanningError(f"--planner {args.planner!r}: unknown planner; use one of "
                            f"{', '.join(planner_names())}")
    if args.out:
        check_output_dir(args.out, args.force)
    if not (args.time_budget > 0 and math.isfinite(args.time_budget)):
        raise InputError(f"--time-budget {args.time_budget}: must be a positive number of seconds")
    if args.cache:
        from mapcal.nav.field_cache import FieldCache

        FieldCache(Path(args.cache)).check_writable()
    start, goal, start_info, goal_info = _resolve(args)
    occ_map = load_map(args.map)
    params = None
    if args.params:
        from mapcal.nav.ros_params import load_nav_params

        params = load_nav_params(args.params)
    with cli_progress(json_output=args.json, label="mapcal route") as progress:
        result = plan_route(occ_map, start, goal, params=params, planner=args.planner,
                            simulate=args.simulate, cache_dir=Path(args.cache) if args.cache else None,
                            goal_id=goal_info.get("id"), rng_seed=args.seed,
                            time_budget=args.time_budget, progress=progress)
    if not result.reachable:
        raise PlanningError(f"--map {args.map}: " + "; ".join(result.notes))
    for note in result.notes:
        print(f"note: {note}", file=sys.stderr)
    doc = result.to_json_dict(start_info, goal_info)
    if args.out:
        with atomic_output_dir(args.out, args.force) as tmp:
            write_route_files(result, tmp, start_info, goal_info)
    if args.json:
        print(json.dumps(doc))
    else:
        for line in route_summary_lines(result, start_info, goal_info):
            print(line)
        if args.out:
            print(f"wrote {args.out}/route.csv, route.png, route.json")
    return 0
