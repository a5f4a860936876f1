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

from mapcal.atomic import atomic_output_dir
from mapcal.cli.calibrate import (Progress, add_calibration_arguments, check_inputs_and_out,
                                  options_from_args, print_summary, run_calibration,
                                  write_calibration_files)
from mapcal.demo_data import demo_scenario_dir
from mapcal.errors import InputError
from mapcal.imageio import load_yaml_mapping
from mapcal.transform import apply

DEFAULT_OUT = "mapcal-demo"
DEFAULT_QUERY = "go to D49"


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``demo`` sub-command."""
    p = subparsers.add_parser(
        "demo", help="calibrate the embedded demo scenario, route to D49, write plots",
        description="Run mapcal on the embedded demo scenario (maps/demo/): calibrate its floor "
                    "plan against its SLAM map from the recorded VLP and SLAM streams, then plan "
                    f"'{DEFAULT_QUERY}' from landmark 1 on the calibrated map and drive it with "
                    "the DWA local planner in simulation.")
    p.add_argument("--out", default=DEFAULT_OUT, metavar="DIR",
                   help=f"output folder (default ./{DEFAULT_OUT}; must be empty or new)")
    p.add_argument("--force", action="store_true", help="replace a non-empty --out folder")
    p.add_argument("--query", default=DEFAULT_QUERY, metavar="QUERY",
                   help=f"where to send the robot (default {DEFAULT_QUERY!r})")
    add_calibration_arguments(p)
    p.set_defaults(func=run, time_offset=None)


def _recorded_offset(src: Path) -> float:
    truth_path = src / "ground_truth.yaml"
    if not truth_path.is_file():
        return 0.0
    value = load_yaml_mapping(truth_path, what="demo ground truth").get("time_offset", 0.0)
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else 0.0


def _route_section(lines: list[str], notes: tuple[str, ...], query: str, start: str) -> str:
    """The report's route section: the query, the summary lines, the planner's notes."""
    body = [f"- {line}" for line in lines] + [f"- note: {n}" for n in notes]
    return "\n".join(["", "## Route", "", f"Query {query!r} from {start} on the calibrated map:",
                      "", *body, "",
                      "Files: route.csv (x, y, yaw in the map frame), route.json, route.png.", ""])


def run(args: argparse.Namespace) -> int:
    """Run the demo: calibrate, route, simulate, write."""
    from mapcal.cli.route import route_summary_lines, write_route_files
    from mapcal.nav.route import plan_route
    from mapcal.semantic.query import parse_route_query

    src = demo_scenario_dir()
    out = Path(args.out)
    print(f"demo scenario: {src}")
    check_inputs_and_out(out, args.force, {"the demo scenario": src})
    if args.time_offset is None:
        args.time_offset = _recorded_offset(src)
        print(f"clock offset recorded with the demo: --time-offset {args.time_offset:g} s")
    progress = Progress()
    result = run_calibration(src / "layout.yaml", src / "sensor_map.yaml", src / "vlp.csv",
                             src / "slam.tum", options_from_args(args), progress=progress)
    cal = result.calibration
    if cal.calibrated_map is None or not result.layout.landmarks:
        raise InputError(f"{src}: the demo scenario has no landmarks or no map to route on")
    first = result.layout.landmarks[0]
    start_xy = apply(cal.layout_to_map, [first.pixel])[0]
    query = parse_route_query(args.query, result.labels)
    goal = query.goal
    progress(f"routing {args.query!r} with simulation")
    route = plan_route(cal.calibrated_map, (float(start_xy[0]), float(start_xy[1]), None),
                       (goal.x, goal.y, goal.yaw), simulate=True, goal_id=goal.id)
    progress(None)
    start_info = {"id": f"landmark {first.id}", "name": "under the first VLP light"}
    goal_info = {"id": goal.id, "name": goal.name}
    summary = route_summary_lines(route, start_info, goal_info) if route.reachable else \
        [f"not reachable: {'; '.join(route.notes)}"]
    with atomic_output_dir(out, force=args.force) as tmp:
        write_calibration_files(result, tmp)
        if route.reachable:
            write_route_files(route, tmp, start_info, goal_info)
        with open(tmp / "report.md", "a", encoding="utf-8") as fh:
            fh.write(_route_section(summary, route.notes if route.reachable else (), args.query,
                                    f"landmark {first.id}"))
    print_summary(cal, out, result.label_notes)
    for line in summary:
        print(line)
    if route.reachable:
        print(f"wrote {out}/route.csv, route.json, route.png; report: {out}/report.md; "
              f"picture: {out}/overlay.png")
    return 0
