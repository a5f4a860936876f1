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
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import TextIO

DESCRIPTION = """\
Interactive (or scripted) navigation to named places.

Prints the labels with numbers, then reads one goal per line: a number from
the list, a label id, name or alias, or a query ("go to D49", "take me to
Johnny's cubicle", "from B01 to D50"). Each goal is planned from the robot's
current pose (and driven with --simulate); one result line is printed per
goal and the robot's pose becomes the goal's (with --simulate: where the
simulated robot stopped). Positions are not goals here (a line '3,9' is
refused as such: plan to a position with 'mapcal route --to X,Y').
'list' shows the labels again, 'q' or EOF ends the
session (exit 0). Bad lines print 'error: ...' on stderr and the session
continues. Labels in or too near an obstacle are first moved to the nearest
reachable free cell outside the costmap's inscribed radius, reported on stderr.

Example:  printf '1\\ngo to D50\\njohnny\\n' | mapcal navigate --map m.yaml --labels l.yaml --from 0,1
"""


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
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
                   help="ROS 1 move_base / Nav2 parameter file (see 'mapcal route --help'); keys "
                   "not used are listed in one warning on stderr")
    p.add_argument("--strict-params", action="store_true",
                   help="unknown keys in --params are errors (default: one warning)")
    from mapcal.nav.planners import planner_help

    p.add_argument("--planner", default=None,
                   help=planner_help() + "; with --params and no --planner, the file's choice")
    p.add_argument("--cache", metavar="DIR",
                   help="keep the costmap and each goal's potential field here, across sessions "
                   "(default: a temporary folder for this session, removed at the end)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object per goal line on stdout and nothing else there "
                   "(JSON lines); the menu and prompt go to stderr")
    p.add_argument("--no-snap", action="store_true",
                   help="use label positions as given, even in obstacles")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Load map and labels, place the robot, then serve stdin line by line."""
    from mapcal.gridmap import load_map
    from mapcal.jobs.navigate import bounded_lines, make_planner, start_session
    from mapcal.nav.costmap import InflationParams
    from mapcal.nav.field_cache import FieldCache
    from mapcal.semantic.labels import load_labels

    occ_map = load_map(args.map)
    for warning in occ_map.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    labels = load_labels(args.labels)
    params = None
    if args.params:
        from mapcal.nav.ros_params import read_nav_params

        loaded = read_nav_params(args.params, strict=args.strict_params)
        params = loaded.params
        for warning in loaded.warnings:
            print(f"warning: {warning}", file=sys.stderr)
    with contextlib.ExitStack() as stack:
        if args.cache:
            FieldCache(Path(args.cache)).check_writable()
        cache = Path(args.cache) if args.cache else Path(stack.enter_context(
            tempfile.TemporaryDirectory(prefix="mapcal-navigate-")))
        plan = make_planner(occ_map, planner=args.planner, simulate=args.simulate, params=params,
                            cache=cache)
        radius = (params.costmap if params is not None else InflationParams()).inscribed_radius
        session, notes = start_session(occ_map, labels, args.start, plan, radius=radius,
                                       snap=not args.no_snap, out=sys.stdout, err=sys.stderr,
                                       as_json=args.json)
        for note in notes:
            print(f"note: {note}", file=sys.stderr)
        if sys.stdin.isatty():
            return session.run(_terminal_lines(sys.stderr if args.json else sys.stdout))
        # bytes, not sys.stdin: bounded lines, and binary input cannot crash the decoder
        return session.run(bounded_lines(sys.stdin.buffer))


def _terminal_lines(prompt_to: TextIO) -> Iterator[str]:
    """Lines typed at a terminal, with a prompt (on ``prompt_to``) and readline editing."""
    with contextlib.suppress(ImportError):  # no readline on Windows
        import readline  # noqa: F401  (line editing and history for input())
    while True:
        print("goal> ", end="", file=prompt_to, flush=True)
        try:
            yield input()
        except EOFError:
            print(file=prompt_to)
            return
