"""``mapcal navigate``: the thesis's terminal workflow — pick a place, drive there, repeat.

Lists the labels with numbers, then reads one goal per line from stdin (a
number from the list, a label, or a query such as ``go to D49`` or ``from B01
to D50``), plans from the robot's pose (``--simulate``: and drives it with
DWA), prints one result line per goal and moves the robot there. Ends at EOF
or ``q``. A line that cannot be served prints ``error: ...`` on stderr and
the session goes on. Piped input works the same as a terminal; the prompt is
shown only when stdin is a terminal.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import tempfile
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from mapcal.cli.route import parse_pose
from mapcal.errors import InputError, MapcalError
from mapcal.gridmap import OccupancyMap, load_map
from mapcal.nav.costmap import InflationParams
from mapcal.nav.field_cache import FieldCache
from mapcal.semantic.labels import Label, load_labels, snap_to_free
from mapcal.semantic.query import parse_route_query, resolve_label

Pose = tuple[float, float, float | None]
#: plan(start_pose, goal_label) -> RouteResult (mapcal.nav.route)
Planner = Callable[[Pose, Label], Any]

QUIT = {"q", "quit", "exit", ":q"}
LIST = {"?", "l", "list", "ls", "help"}

DESCRIPTION = """\
Interactive (or scripted) navigation to named places.

Prints the labels with numbers, then reads one goal per line: a number from
the list, a label id, name or alias, or a query ("go to D49", "take me to
Johnny's cubicle", "from B01 to D50"). Each goal is planned from the robot's
current pose (and driven with --simulate); one result line is printed per
goal and the robot's pose becomes the goal's (with --simulate: where the
simulated robot stopped). 'list' shows the labels again, 'q' or EOF ends the
session (exit 0). Bad lines print 'error: ...' on stderr and the session
continues. Labels in or too near an obstacle are first moved to the nearest
reachable free cell outside the costmap's inscribed radius, reported on stderr.

Example:  printf '1\\ngo to D50\\njohnny\\n' | mapcal navigate --map m.yaml --labels l.yaml --from 0,1
"""


def _seq(pose: Pose) -> tuple[float, ...]:
    """(x, y) or (x, y, yaw) as :func:`mapcal.nav.route.plan_route` takes poses."""
    return pose[:2] if pose[2] is None else (pose[0], pose[1], pose[2])  # type: ignore[return-value]


def _fmt_pose(pose: Pose) -> str:
    x, y, yaw = pose
    return f"({x:.3f}, {y:.3f}" + (f", yaw {yaw:.3f})" if yaw is not None else ")")


@dataclass
class Session:
    """State of a navigate session: labels, the robot's pose, how to plan, where to print."""

    labels: list[Label]
    pose: Pose
    plan: Planner
    out: TextIO
    err: TextIO
    as_json: bool = False

    def menu(self) -> None:
        """Print the numbered label list and the robot's pose."""
        print("labels (type a number, a label or a query such as 'go to D49'; 'q' quits):",
              file=self.out)
        width = len(str(len(self.labels)))
        id_width = max((len(lab.id) for lab in self.labels), default=0)
        for i, lab in enumerate(self.labels, 1):
            extra = f" (aka {', '.join(lab.aliases)})" if lab.aliases else ""
            name = "" if lab.name == lab.id else lab.name
            print(f"  {i:>{width}}  {lab.id:<{id_width}}  {name}{extra}".rstrip(), file=self.out)
        print(f"robot at {_fmt_pose(self.pose)}", file=self.out)

    def goal_of(self, line: str) -> tuple[Label | None, Label]:
        """(start label or None, goal label) named by an input line.

        A plain number picks from the menu, unless it is a label's id (room
        numbers): then the label is meant, and a clash with a different menu
        entry is reported rather than guessed.
        """
        if line.isascii() and line.isdigit():
            k = int(line)
            by_id = [lab for lab in self.labels if lab.id == line or lab.id == str(k)]
            in_menu = self.labels[k - 1] if 1 <= k <= len(self.labels) else None
            if by_id and in_menu is not None and by_id[0] is not in_menu:
                raise InputError(f"{line!r} is both menu number {k} ({in_menu.id}) and label "
                                 f"{by_id[0].id}; type 'go to {by_id[0].id}' for the label or "
                                 f"'{in_menu.id}' for the menu entry")
            if by_id:
                return None, by_id[0]
            if in_menu is None:
                raise InputError(f"no label number {k}; choose 1..{len(self.labels)} or type a label")
            return None, in_menu
        q = parse_route_query(line, self.labels)
        return q.start, q.goal

    def serve(self, line: str) -> None:
        """Plan (and drive) to the goal named by ``line``; print one result line."""
        start_label, goal = self.goal_of(line)
        start = self.pose if start_label is None else (start_label.x, start_label.y, start_label.yaw)
        result = self.plan(start, goal)
        self.pose = self._next_pose(result, goal, start)
        if self.as_json:
            doc = result.to_json_dict()
            doc["goal_label"] = {"id": goal.id, "name": goal.name}
            if start_label is not None:
                doc["start_label"] = {"id": start_label.id, "name": start_label.name}
            doc["robot"] = list(self.pose)
            print(json.dumps(doc), file=self.out, flush=True)
        else:
            print(self._summary(result, start_label, goal, start), file=self.out, flush=True)

    def _next_pose(self, result: Any, goal: Label, start: Pose) -> Pose:
        sim = getattr(result, "simulation", None)
        if sim is not None and len(sim.trajectory):
            x, y, yaw = (float(v) for v in sim.trajectory[-1][:3])
            return (x, y, yaw)
        if not result.reachable:
            return start
        yaw = goal.yaw
        if yaw is None and len(result.waypoints) and np.shape(result.waypoints)[-1] >= 3:
            yaw = float(result.waypoints[-1][2])
        return (goal.x, goal.y, yaw)

    def _summary(self, result: Any, start_label: Label | None, goal: Label, start: Pose) -> str:
        head = f"{goal.describe()}: " if start_label is None else \
            f"{start_label.describe()} -> {goal.describe()}: "
        if not result.reachable:
            why = "; ".join(getattr(result, "notes", ()) or ()) or "no path on the costmap"
            return head + f"unreachable from {_fmt_pose(start)} ({why}); robot stays"
        text = head + f"path {result.length_m:.2f} m, cost {result.cost:.0f}, planned in {result.plan_ms:.0f} ms"
        sim = getattr(result, "simulation", None)
        if sim is not None:
            state = "arrived" if sim.arrived else f"did not arrive ({sim.reason or 'stopped'})"
            text += (f"; drove {sim.time_s:.1f} s, {state}, final error {sim.final_error_m:.3f} m / "
                     f"{sim.final_yaw_error:.3f} rad, min clearance {sim.min_clearance_m:.3f} m, "
                     f"{sim.collisions} collisions")
        return text + f"; robot at {_fmt_pose(self.pose)}"

    def run(self, lines: Iterable[str]) -> int:
        """Serve every line until EOF or a quit word; returns the exit status (0)."""
        self.menu()
        for raw in lines:
            line = " ".join(raw.split())
            if line.casefold() in QUIT:
                break
            if line.casefold() in LIST:
                self.menu()
            elif line:
                try:
                    self.serve(line)
                except MapcalError as exc:
                    print(f"error: {' '.join(str(exc).split())}", file=self.err, flush=True)
        return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``navigate`` sub-command."""
    p = subparsers.add_parser(
        "navigate", help="pick places by number or name and drive there, one per line",
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--map", required=True, metavar="MAP.yaml", help="map_server YAML (calibrated map)")
    p.add_argument("--labels", required=True, metavar="labels.yaml", help="labels in the map frame")
    p.add_argument("--from", dest="start", required=True, metavar="X,Y[,YAW]|LABEL",
                   help="the robot's start pose (metres, radians) or a label")
    p.add_argument("--simulate", action="store_true",
                   help="drive each plan with the DWA local planner on a simulated robot")
    p.add_argument("--params", metavar="ros_params.yaml",
                   help="ROS costmap / planner / DWAPlannerROS parameter file")
    from mapcal.nav.planners import planner_help, planner_names

    p.add_argument("--planner", default=planner_names()[0], help=planner_help())
    p.add_argument("--cache", metavar="DIR",
                   help="keep the costmap and each goal's potential field here, across sessions "
                   "(default: a temporary folder for this session, removed at the end)")
    p.add_argument("--json", action="store_true", help="print one JSON object per goal (JSON lines)")
    p.add_argument("--no-snap", action="store_true",
                   help="use label positions as given, even in obstacles")
    p.set_defaults(func=run)


def _make_planner(occ_map: OccupancyMap, args: argparse.Namespace, params: Any, cache: Path) -> Planner:
    from mapcal.nav.route import plan_route  # the navigation package's route entry point

    def plan(start: Pose, goal: Label) -> Any:
        return plan_route(occ_map, _seq(start), _seq(goal.pose), params=params,
                          planner=args.planner, simulate=args.simulate, cache_dir=cache,
                          goal_id=goal.id)

    return plan


def run(args: argparse.Namespace) -> int:
    """Load map and labels, place the robot, then serve stdin line by line."""
    from mapcal.nav.planners import planner_names

    if args.planner not in planner_names():
        raise InputError(f"--planner {args.planner!r} is not a planner; use one of "
                         f"{', '.join(planner_names())}")
    occ_map = load_map(args.map)
    labels = load_labels(args.labels)
    if not labels:
        raise InputError(f"--labels {args.labels}: has no labels to navigate to")
    params = None
    if args.params:
        from mapcal.nav.ros_params import load_nav_params

        params = load_nav_params(args.params)
    with contextlib.ExitStack() as stack:
        if args.cache:
            FieldCache(Path(args.cache)).check_writable()
        cache = Path(args.cache) if args.cache else Path(stack.enter_context(
            tempfile.TemporaryDirectory(prefix="mapcal-navigate-")))
        plan = _make_planner(occ_map, args, params, cache)
        radius = (params.costmap if params is not None else InflationParams()).inscribed_radius
        return _session(occ_map, labels, plan, radius, args)


def _session(occ_map: OccupancyMap, labels: list[Label], plan: Planner, radius: float,
             args: argparse.Namespace) -> int:
    """Snap labels (clearance ``radius``, metres), place the robot, serve stdin."""
    if not args.no_snap:
        labels, notes = snap_to_free(labels, occ_map, radius)
        for note in notes:
            print(f"note: {note}", file=sys.stderr)
    pose = parse_pose(args.start)
    if pose is None:
        lab = resolve_label(args.start, labels)
        pose = (lab.x, lab.y, lab.yaw)
    x_min, x_max, y_min, y_max = occ_map.extent()
    if not (x_min <= pose[0] < x_max and y_min <= pose[1] < y_max):
        raise InputError(f"--from {args.start}: {_fmt_pose(pose)} is outside the map "
                         f"(x {x_min:.3f}..{x_max:.3f}, y {y_min:.3f}..{y_max:.3f} m); "
                         "give a start on the map")
    session = Session(labels, pose, plan, sys.stdout, sys.stderr, args.json)
    if sys.stdin.isatty():
        return session.run(_terminal_lines())
    return session.run(sys.stdin)


def _terminal_lines() -> Iterator[str]:
    """Lines typed at a terminal, with a prompt and (where available) readline editing."""
    try:
        import readline  # noqa: F401  (line editing and history for input())
    except ImportError:  # pragma: no cover - Windows
        pass
    while True:
        try:
            yield input("goal> ")
        except EOFError:
            print(file=sys.stdout)
            return
