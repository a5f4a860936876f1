"""The navigate session: goal after goal from the robot's current pose.

:class:`Session` holds the labels, the robot's pose and how to plan; it reads
one goal per line (a menu number, a label or a query), plans (and drives) it
and writes one result line or JSON object per goal. :func:`start_session`
builds one from a map, labels and a start, as ``mapcal navigate`` does.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO, TextIO

import numpy as np

from mapcal.errors import InputError, MapcalError, QueryError
from mapcal.gridmap import OccupancyMap, cell_on_map, describe_outside
from mapcal.jobs.routing import as_plan_pose, parse_pose
from mapcal.nav.ros_params import NavParams
from mapcal.semantic.labels import Label, snap_to_free
from mapcal.semantic.query import parse_route_query, resolve_label

Pose = tuple[float, float, float | None]
#: plan(start_pose, goal_label) -> RouteResult (mapcal.nav.route)
Planner = Callable[[Pose, Label], Any]

QUIT = {"q", "quit", "exit", ":q"}
LIST = {"?", "l", "list", "ls", "help"}



#: Longest goal line read, characters (a query is at most a few words).
MAX_LINE_CHARS = 500


class LongLine(str):
    """Stands for an input line longer than :attr:`limit` characters (its text is not kept)."""

    limit: int = MAX_LINE_CHARS


def bounded_lines(stream: BinaryIO, max_chars: int = MAX_LINE_CHARS) -> Iterator[str]:
    """Lines of a byte stream, decoded as UTF-8 (bad bytes replaced), never more than ``max_chars``.

    Reads at most ``4 * max_chars + 1`` bytes per line before deciding (UTF-8
    has at most 4 bytes per character); the rest of a longer line is skipped
    in bounded chunks and the line is yielded as a :class:`LongLine`. Memory
    stays bounded whatever the input.
    """
    limit = 4 * max_chars + 1
    while True:
        chunk = stream.readline(limit)
        if not chunk:
            return
        text = chunk.decode("utf-8", errors="replace")
        if len(text.rstrip("\r\n")) > max_chars or (len(chunk) == limit and not chunk.endswith(b"\n")):
            while chunk and not chunk.endswith(b"\n"):  # skip the rest of the long line
                chunk = stream.readline(1 << 16)
            yield LongLine()
            continue
        yield text


#: Two or more numbers separated by commas (or semicolons): a position as --from / --to take it.
_COORDINATES = re.compile(r"(?<![\w.+-])[-+]?[0-9.][0-9.eE+-]*(?:\s*[,;]\s*[-+]?[0-9.][0-9.eE+-]*)+"
                          r"(?![\w.])")


def _coordinates_in(line: str) -> str | None:
    """The position (``X,Y[,YAW]``-like text) in a goal line that named no label, or None."""
    for m in _COORDINATES.finditer(line):
        try:
            [float(t) for t in re.split(r"\s*[,;]\s*", m.group())]
        except ValueError:
            continue
        return m.group()
    return None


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
    #: The label the robot stands at (the ``--from`` label, then each goal reached), else None.
    at_label: Label | None = None

    def menu(self) -> None:
        """Print the numbered label list and the robot's pose (on ``err`` with ``as_json``).

        With ``as_json`` stdout carries JSON objects only, one per line
        (DESIGN 5), so the menu goes to the error stream.
        """
        out = self.err if self.as_json else self.out
        print("labels (type a number, a label or a query such as 'go to D49'; 'q' quits):",
              file=out)
        width = len(str(len(self.labels)))
        id_width = max((len(lab.id) for lab in self.labels), default=0)
        for i, lab in enumerate(self.labels, 1):
            extra = f" (aka {', '.join(lab.aliases)})" if lab.aliases else ""
            name = "" if lab.name == lab.id else lab.name
            print(f"  {i:>{width}}  {lab.id:<{id_width}}  {name}{extra}".rstrip(), file=out)
        print(f"robot at {_fmt_pose(self.pose)}", file=out)

    def goal_of(self, line: str) -> tuple[Label | None, Label]:
        """(start label or None, goal label) named by an input line.

        A plain number picks from the menu, unless it is a label's id (room
        numbers): then the label is meant, and a clash with a different menu
        entry is reported rather than guessed. A line that names no label but
        holds a position (``3,9``, ``go to -1.5, 2``) is refused as a position:
        goals here are labels (``mapcal route --to`` plans to positions).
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
        try:
            q = parse_route_query(line, self.labels)
        except QueryError as exc:
            coords = _coordinates_in(line)
            if coords is None:
                raise
            raise InputError(f"{coords!r} is a position: navigate takes goals by label only (a "
                             "menu number, a label id, name or alias, or a query such as 'go to "
                             f"{self.labels[0].id}'); for a position use mapcal route --to "
                             f"{coords.replace(' ', '')}") from exc
        return q.start, q.goal

    def serve(self, line: str) -> None:
        """Plan (and drive) to the goal named by ``line``; print one result line."""
        start_label, goal = self.goal_of(line)
        start = self.pose if start_label is None else (start_label.x, start_label.y, start_label.yaw)
        from_label = start_label if start_label is not None else self.at_label
        result = self.plan(start, goal)
        self.pose = self._next_pose(result, goal, start)
        if result.reachable:
            sim = getattr(result, "simulation", None)
            self.at_label = goal if sim is None or sim.arrived else None
        if self.as_json:
            info = None if from_label is None else {"id": from_label.id, "name": from_label.name}
            doc = result.to_json_dict(info, {"id": goal.id, "name": goal.name})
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
        arrive = goal.yaw
        if arrive is None and len(result.waypoints) and np.shape(result.waypoints)[-1] >= 3:
            arrive = float(result.waypoints[-1][2])
        return (goal.x, goal.y, arrive)

    def _summary(self, result: Any, start_label: Label | None, goal: Label, start: Pose) -> str:
        head = f"{goal.describe()}: " if start_label is None else \
            f"{start_label.describe()} -> {goal.describe()}: "
        if not result.reachable:
            why = "; ".join(getattr(result, "notes", ()) or ()) or "no path on the costmap"
            return head + f"unreachable from {_fmt_pose(start)} ({why}); robot stays"
        text = head + (f"path {result.length_m:.2f} m, cost {result.cost:.0f}, "
                       f"planned in {result.plan_ms:.0f} ms")
        sim = getattr(result, "simulation", None)
        if sim is not None:
            text += (f"; drove {sim.time_s:.1f} s, {sim.outcome()}, final error "
                     f"{sim.final_error_m:.3f} m / {sim.final_yaw_error:.3f} rad, min clearance "
                     f"{sim.min_clearance_m:.3f} m")
        return text + f"; robot at {_fmt_pose(self.pose)}"

    def run(self, lines: Iterable[str]) -> int:
        """Serve every line until EOF or a quit word; returns the exit status (0).

        A :class:`LongLine` (from :func:`bounded_lines`) is reported and skipped.
        """
        self.menu()
        for raw in lines:
            if isinstance(raw, LongLine):
                print(f"error: line of more than {raw.limit} characters skipped; type a label, "
                      "a number or a short query", file=self.err, flush=True)
                continue
            line = " ".join(raw.split())
            if line.casefold() in QUIT:
                break
            if line.casefold() in LIST:
                self.menu()
            elif line:
                try:
                    self.serve(line)
                except MapcalError as exc:
                    message = " ".join(str(exc).split())
                    if self.as_json:  # one object per goal line, so a script stays in step
                        print(json.dumps({"input": line, "reachable": False, "error": message}),
                              file=self.out, flush=True)
                    print(f"error: {message}", file=self.err, flush=True)
        return 0


def make_planner(occ_map: OccupancyMap, *, planner: str | None = "dijkstra", simulate: bool = False,
                 params: NavParams | None = None, cache: Path | None = None) -> Planner:
    """A ``plan(start, goal_label)`` function planning on ``occ_map`` (see ``plan_route``).

    ``planner`` None takes the parameter file's choice (``params.global_planner``), else dijkstra.
    numba and the route kernels start loading in a background thread here, so the
    session's first query does not wait for them (:func:`mapcal.nav.jit.preload_in_background`).
    """
    from mapcal.nav.jit import preload_in_background
    from mapcal.nav.route import PLANNERS, plan_route

    planner = planner or (params.global_planner if params is not None else None) or "dijkstra"
    if planner not in PLANNERS:
        raise InputError(f"--planner {planner!r} is not a planner; use one of {', '.join(PLANNERS)}")
    preload_in_background()

    def plan(start: Pose, goal: Label) -> Any:
        return plan_route(occ_map, as_plan_pose(start), as_plan_pose(goal.pose), params=params,
                          planner=planner, simulate=simulate, cache_dir=cache, goal_id=goal.id)

    return plan


def start_session(occ_map: OccupancyMap, labels: list[Label], start: str, plan: Planner, *,
                  radius: float, snap: bool, out: TextIO, err: TextIO,
                  as_json: bool = False) -> tuple[Session, list[str]]:
    """Snap labels (clearance ``radius``, metres), place the robot at ``start``, make the session.

    ``start`` is ``X,Y[,YAW]`` (map frame) or a label. Returns the session and
    the notes on moved labels.
    """
    if not labels:
        raise InputError("the labels file has no labels to navigate to")
    notes: list[str] = []
    if snap:
        labels, notes = snap_to_free(labels, occ_map, radius, by_labels=True)   # as export
    pose = parse_pose(start)
    at_label = None
    if pose is None:
        at_label = resolve_label(start, labels)
        pose = (at_label.x, at_label.y, at_label.yaw)
    shape = (occ_map.height, occ_map.width)
    if cell_on_map(pose[0], pose[1], occ_map.resolution, occ_map.origin, shape) is None:
        where = describe_outside(pose[0], pose[1], occ_map.resolution, occ_map.origin, shape)
        raise InputError(f"--from {start}: {where}; give a start on the map")
    return Session(labels, pose, plan, out, err, as_json, at_label), notes
