"""Resolve a route request ("go to D49", ``--to X,Y``) against labels and plan it.

:func:`route_request` is the whole ``mapcal route`` job: it resolves the start
and goal (:func:`resolve_endpoints`), plans with :func:`mapcal.nav.route.plan_route`
and, when asked, writes ``route.csv`` / ``route.json`` / ``route.png``
atomically (:func:`write_route_files`). Poses are map-frame metres and radians.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mapcal.atomic import OutputTarget, atomic_output_dir, prepare_output, with_images
from mapcal.errors import InputError, MapcalError, PlanningError, short_repr
from mapcal.nav.route import RouteResult
from mapcal.progress import ProgressFn
from mapcal.semantic.labels import Label
from mapcal.transform import wrap_heading

#: Largest |coordinate| accepted in a pose, metres (far beyond any map; keeps arithmetic finite).
MAX_COORDINATE = 1e7

#: OMPL seeds are unsigned 64-bit integers.
MAX_SEED = 2**64 - 1

#: A pose as the route job takes it: x, y (metres) and an optional yaw (radians).
Pose = tuple[float, float, float | None]


class UnreachableGoal(PlanningError):
    """No path joins start and goal; ``json_object`` is the ``--json`` object (``reachable: false``)."""

    def __init__(self, message: str, json_object: dict[str, Any]) -> None:
        super().__init__(message)
        self.json_object = json_object


def parse_pose(text: str, option: str = "--from", labels: bool = True) -> Pose | None:
    """``X,Y`` or ``X,Y,YAW`` (map-frame metres, radians) -> pose, the yaw wrapped to (-pi, pi].

    Returns None when ``text`` is not a list of numbers, or is a single number:
    then it names a label (ids such as room numbers ``101`` are labels too).
    Raises :class:`InputError` for 4+ numbers or non-finite values, naming
    ``option``; its hint offers a label only when ``labels`` is true (``--from``
    takes labels, ``--to`` does not: a labelled goal is a QUERY).

    >>> parse_pose("-1.5,2")
    (-1.5, 2.0, None)
    >>> parse_pose("D49") is None
    True
    >>> parse_pose("1,2,-3.2")[2]  # the same heading as 3.083 rad
    3.0831853071795865
    """
    parts = [t.strip() for t in text[:1000].replace(";", ",").split(",")]
    try:
        vals = [float(t) for t in parts]
    except ValueError:
        return None
    if len(vals) == 1:
        return None
    if len(vals) not in (2, 3) or not all(math.isfinite(v) and abs(v) <= MAX_COORDINATE
                                          for v in vals):
        other = " or a label" if labels else f"; {option} takes no labels: use a QUERY for labels"
        raise InputError(f"{option} {short_repr(text)}: give X,Y or X,Y,YAW (metres and radians, "
                         f"|value| <= {MAX_COORDINATE:g}){other}")
    return (vals[0], vals[1], wrap_heading(vals[2]) if len(vals) == 3 else None)


@dataclass(frozen=True)
class Endpoints:
    """Start and goal of a route request, with what named them.

    Attributes
    ----------
    start, goal : Pose
        Map-frame (x, y, yaw or None), metres and radians.
    start_info, goal_info : dict
        ``{"id", "name"}`` of the labels that named them (empty for coordinates).
    """

    start: Pose
    goal: Pose
    start_info: dict[str, str] = field(default_factory=dict)
    goal_info: dict[str, str] = field(default_factory=dict)


@dataclass
class ResolvedRequest:
    """What a route request has resolved so far, for the ``--json`` object of a failure.

    Filled as the job goes: the goal and start (pose, label info) once named,
    the planner once known (``--planner``, the parameter file's choice, else
    ``dijkstra``).

    Attributes
    ----------
    start, goal : (Pose, dict) or None
        Map-frame pose (metres, radians) and the ``{"id", "name"}`` of the label
        that named it (empty for coordinates).
    planner : str or None
    """

    start: tuple[Pose, dict[str, str]] | None = None
    goal: tuple[Pose, dict[str, str]] | None = None
    planner: str | None = None

    def failure_json(self, simulate: bool) -> dict[str, Any]:
        """The ``--json`` object of a request that failed before planning (README, DESIGN 5).

        Every key of a route is there: ``start`` / ``goal`` as far as resolved
        (else null), ``planner``, ``reachable`` false, ``length_m``, ``cost`` and
        ``plan_ms`` null, ``waypoints`` empty and, with ``simulate``,
        ``simulation`` null. The caller adds the ``reason``.
        """
        from mapcal.nav.route import end_json

        data: dict[str, Any] = {
            "start": end_json(*self.start) if self.start is not None else None,
            "goal": end_json(*self.goal) if self.goal is not None else None,
            "planner": self.planner, "reachable": False, "length_m": None, "cost": None,
            "plan_ms": None, "waypoints": []}
        if simulate:
            data["simulation"] = None
        return data


def _label_pose(lab: Label) -> Pose:
    return (lab.x, lab.y, lab.yaw)


def resolve_endpoints(query: str | None, to: str | None, start: str | None,
                      labels: Sequence[Label] | None,
                      resolved: ResolvedRequest | None = None) -> Endpoints:
    """Start and goal of a request: a QUERY or ``--to X,Y[,YAW]``, and ``--from``.

    Parameters
    ----------
    query : str or None
        A place query ("go to D49", "johnny", "from B01 to D50"); needs ``labels``.
    to : str or None
        The goal as ``X,Y[,YAW]`` instead of a query.
    start : str or None
        ``X,Y[,YAW]`` or a label; may be omitted when the query names the start.
    labels : sequence of Label or None
        The labels queries are resolved against (map frame).
    resolved : ResolvedRequest, optional
        Receives the goal and the start as each is resolved (so that a failure
        to resolve the other can still report it).
    """
    from mapcal.semantic.query import parse_route_query, resolve_label

    known = resolved if resolved is not None else ResolvedRequest()

    if query and to:
        raise InputError("give either a QUERY or --to X,Y[,YAW], not both")
    if not query and not to:
        raise InputError("no goal: give a QUERY (with --labels) or --to X,Y[,YAW]")
    start_pose: Pose | None = None
    start_info: dict[str, str] = {}
    goal_info: dict[str, str] = {}
    if query:
        if labels is None:
            raise InputError(f"QUERY {query!r} names a place: pass --labels labels.yaml "
                             "(or give the goal as --to X,Y[,YAW])")
        rq = parse_route_query(query, list(labels))
        goal = _label_pose(rq.goal)
        goal_info = {"id": rq.goal.id, "name": rq.goal.name}
        if rq.start is not None:
            if start:
                raise InputError(f"QUERY {query!r} already names the start "
                                 f"({rq.start.id}); drop --from or the 'from' part")
            start_pose = _label_pose(rq.start)
            start_info = {"id": rq.start.id, "name": rq.start.name}
    else:
        assert to is not None
        parsed = parse_pose(to, "--to", labels=False)
        if parsed is None:
            raise InputError(f"--to {to!r}: give X,Y or X,Y,YAW; use a QUERY for labels")
        goal = parsed
    known.goal = (goal, goal_info)
    if start_pose is not None:
        known.start = (start_pose, start_info)
    if start_pose is None:
        if not start:
            raise InputError("no start: give --from X,Y[,YAW] or --from LABEL "
                             '(or a query "from A to B")')
        start_pose = parse_pose(start, "--from")
        if start_pose is None:
            if labels is None:
                raise InputError(f"--from {start!r} names a label: pass --labels labels.yaml")
            lab = resolve_label(start, list(labels))
            start_pose = _label_pose(lab)
            start_info = {"id": lab.id, "name": lab.name}
        known.start = (start_pose, start_info)
    return Endpoints(start_pose, goal, start_info, goal_info)


def as_plan_pose(pose: Pose) -> tuple[float, ...]:
    """(x, y) or (x, y, yaw) as :func:`mapcal.nav.route.plan_route` takes poses."""
    return pose[:2] if pose[2] is None else (pose[0], pose[1], pose[2])


def route_summary_lines(result: RouteResult, goal_info: dict[str, str]) -> list[str]:
    """The route and simulation summary, one line each (printed, and used in reports)."""
    gid = goal_info.get("id")
    goal = f"{gid} " if gid else ""
    lines = [f"route to {goal}({result.goal[0]:.3f}, {result.goal[1]:.3f}) with {result.planner}: "
             f"reachable, length {result.length_m:.2f} m, cost {result.cost:.1f}, "
             f"planning {result.plan_ms:.1f} ms, {len(result.waypoints)} waypoints"]
    s = result.simulation
    if s is not None:
        lines.append(f"simulation: {s.outcome(with_time=True)}, final error "
                     f"{s.final_error_m:.3f} m, yaw error {s.final_yaw_error:.3f} rad, "
                     f"min clearance {s.min_clearance_m:.3f} m")
        if s.recoveries:
            fired = ", ".join(f"{e.behavior} at {e.time_s:.0f} s ({e.trigger})" for e in s.recoveries)
            lines.append(f"recoveries: {fired}; {s.replans} replans")
    return lines


def _csv(waypoints: Any) -> bytes:
    lines = ["x,y,yaw"] + [f"{x:.6f},{y:.6f},{yaw:.6f}" for x, y, yaw in waypoints]
    return ("\n".join(lines) + "\n").encode()


def write_route_files(result: RouteResult, folder: Path, ends: Endpoints) -> None:
    """Write route.csv (x,y,yaw), route.json (the ``--json`` object) and route.png into ``folder``."""
    from mapcal.nav.plot import render_route_png

    if result.costmap is None:
        raise ValueError("write_route_files needs the costmap the route was planned on (plan_route sets it)")
    traj = result.simulation.trajectory if result.simulation is not None else None
    png = render_route_png(result.costmap, result.waypoints, traj,
                           title="; ".join(route_summary_lines(result, ends.goal_info)))
    (folder / "route.csv").write_bytes(_csv(result.waypoints))
    doc = result.to_json_dict(ends.start_info, ends.goal_info)
    (folder / "route.json").write_text(json.dumps(doc, indent=1) + "\n")
    (folder / "route.png").write_bytes(png)


#: Longest --time-budget, seconds (OMPL's PRM grows its roadmap for as long as it is given).
MAX_TIME_BUDGET_S = 60.0


@dataclass(frozen=True)
class RouteOptions:
    """How to plan a request (see ``mapcal route --help``).

    Attributes
    ----------
    planner : str or None
        A name from :data:`mapcal.nav.route.PLANNERS`; None: what the parameter
        file selects (NavFn ``use_astar``), else ``dijkstra``.
    params : path or None
        A ROS parameter file (costmap, planner, DWA).
    strict_params : bool
        Unknown keys in ``params`` are an error instead of a warning.
    simulate : bool
        Drive the plan with DWA on a simulated robot.
    cache : path or None
        Folder keeping each goal's potential field.
    time_budget : float
        Seconds for the OMPL planners.
    seed : int
        Random seed of the OMPL planners.
    """

    planner: str | None = None
    params: Path | None = None
    strict_params: bool = False
    simulate: bool = False
    cache: Path | None = None
    time_budget: float = 1.0
    seed: int = 0


@dataclass(frozen=True)
class RouteRun:
    """A planned request: the endpoints as named, the planner's result, and what to tell.

    Attributes
    ----------
    endpoints : Endpoints
    result : RouteResult
    warnings : tuple of str
        The parameter file's warning (keys not used), for stderr.
    notes : tuple of str
        What the parameter file chose (active planner, radii), then the planner's notes.
    simulate : bool
        A simulation was asked for: the JSON then has ``simulation`` (null when
        the goal was unreachable, so nothing was driven).
    """

    endpoints: Endpoints
    result: RouteResult
    warnings: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    simulate: bool = False

    def to_json_dict(self) -> dict[str, Any]:
        """The ``mapcal route --json`` object (DESIGN 5)."""
        data = self.result.to_json_dict(self.endpoints.start_info, self.endpoints.goal_info)
        if self.simulate:
            data.setdefault("simulation", None)
        return data

    def unreachable_error(self, map_path: Path) -> UnreachableGoal:
        """The error of an unreachable goal, carrying the ``--json`` object."""
        return UnreachableGoal(f"--map {map_path}: " + "; ".join(self.result.notes),
                               self.to_json_dict())


def route_request(map_path: Path, *, query: str | None = None, to: str | None = None,
                  start: str | None = None, labels_path: Path | None = None,
                  options: RouteOptions = RouteOptions(), out: Path | None = None,
                  force: bool = False, raise_unreachable: bool = True,
                  progress: ProgressFn | None = None) -> RouteRun:
    """The whole ``mapcal route`` job: resolve, plan (and simulate), write.

    Parameters
    ----------
    map_path : Path
        map_server YAML of the map to plan on.
    query, to, start : str or None
        As in :func:`resolve_endpoints`.
    labels_path : Path or None
        ``labels.yaml`` (map frame) that queries and label starts resolve against.
    options : RouteOptions
        Planner, parameters, simulation, cache.
    out : Path or None
        Folder for route.csv / route.json / route.png (written atomically).
    raise_unreachable : bool
        Raise :class:`UnreachableGoal` for an unreachable goal (else return
        the run with ``result.reachable`` False and write nothing).
    progress : callable, optional
        ``progress(stage, fraction)`` for long work (:mod:`mapcal.progress`).

    Raises
    ------
    UnreachableGoal
        When the goal is unreachable (the message gives the planner's reason;
        ``json_object`` the ``--json`` object).
    """
    from mapcal.nav.route import PLANNERS

    # the planner as far as known before the parameter file is read (it may choose one); an
    # unknown --planner plans nothing, so it is not reported as the planner
    given = options.planner if options.planner in PLANNERS else None
    known = ResolvedRequest(planner=given or (None if options.params or options.planner
                                              else "dijkstra"))
    try:
        return _checked_route(map_path, query, to, start, labels_path, options, out, force,
                              raise_unreachable, progress, known)
    except MapcalError as exc:
        if exc.json_object is None:  # --json prints what the request had resolved
            exc.json_object = known.failure_json(options.simulate)
        raise


def _checked_route(map_path: Path, query: str | None, to: str | None, start: str | None,
                   labels_path: Path | None, options: RouteOptions, out: Path | None,
                   force: bool, raise_unreachable: bool, progress: ProgressFn | None,
                   known: ResolvedRequest) -> RouteRun:
    """:func:`route_request` after its first step: check the options and ``--out``, then route."""
    from mapcal.nav.route import PLANNERS

    if options.planner is not None and options.planner not in PLANNERS:
        raise PlanningError(f"--planner {options.planner!r}: unknown planner; "
                            f"use one of {', '.join(PLANNERS)}")
    target: OutputTarget | None = None
    if out is not None:
        target = prepare_output(out, force=force, inputs=[
            *with_images("--map", map_path), ("--labels", labels_path),
            ("--params", options.params), ("--cache", options.cache)])
    if not 0 < options.time_budget <= MAX_TIME_BUDGET_S:  # also refuses NaN
        raise InputError(f"--time-budget {options.time_budget:g}: must be a number of seconds in "
                         f"(0, {MAX_TIME_BUDGET_S:g}]")
    if not 0 <= options.seed <= MAX_SEED:
        raise InputError(f"--seed {short_repr(options.seed)}: OMPL seeds are 0..2**64-1")
    if options.cache is None:
        return _route(map_path, query, to, start, labels_path, options, target, progress,
                      raise_unreachable, known)
    from mapcal.nav.field_cache import FieldCache

    new_cache = [p for p in (options.cache, *options.cache.parents) if not os.path.lexists(p)]
    FieldCache(options.cache).check_writable()
    try:
        return _route(map_path, query, to, start, labels_path, options, target, progress,
                      raise_unreachable, known)
    except BaseException:
        for folder in new_cache:  # a failed run leaves no empty cache folder behind
            try:
                os.rmdir(folder)
            except OSError:
                break
        raise


def check_route_memory(map_path: Path, planner: str) -> None:
    """Refuse, before the map is decoded, a route whose planner would exceed the memory limit.

    The map's size comes from its image header (:func:`mapcal.imageio.image_size_from_header`);
    the per-cell figures are :data:`mapcal.nav.route.PLAN_BYTES_PER_CELL`. A map whose size
    cannot be read here is left to the reader, which reports it.
    """
    from mapcal.atomic import referenced_image
    from mapcal.imageio import image_size_from_header
    from mapcal.memory import check_memory
    from mapcal.nav.route import PLAN_BYTES_PER_CELL

    image = referenced_image(map_path)
    size = image_size_from_header(image) if image is not None else None
    if size is not None:
        per_cell = PLAN_BYTES_PER_CELL.get(planner, PLAN_BYTES_PER_CELL["ompl"])
        check_memory(size[0] * size[1] * per_cell,
                     f"--map {map_path}: planning with {planner} on {size[0]} x {size[1]} cells")


def _route(map_path: Path, query: str | None, to: str | None, start: str | None,
           labels_path: Path | None, options: RouteOptions,
           target: OutputTarget | None, progress: ProgressFn | None,
           raise_unreachable: bool = True, known: ResolvedRequest | None = None) -> RouteRun:
    """The part of :func:`route_request` after the checks of the options and of ``--out``.

    ``known`` receives the endpoints and the planner as they are resolved.
    """
    from mapcal.gridmap import load_map
    from mapcal.nav.route import plan_route

    known = known if known is not None else ResolvedRequest()

    if options.cache is None:  # every route then builds a costmap: load numba while the map is read
        from mapcal.nav.jit import preload_in_background

        preload_in_background()
    labels = None
    if labels_path is not None:
        from mapcal.semantic.labels import load_labels

        labels = load_labels(labels_path)
    ends = resolve_endpoints(query, to, start, labels, known)
    params = None
    warnings: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    if options.params is not None:  # before the map: it may choose the planner
        from mapcal.nav.ros_params import read_nav_params

        loaded = read_nav_params(options.params, strict=options.strict_params)
        params, warnings, notes = loaded.params, loaded.warnings, loaded.notes
    planner = options.planner or (params.global_planner if params is not None else None) \
        or "dijkstra"
    known.planner = planner
    check_route_memory(map_path, planner)
    occ_map = load_map(map_path)
    result = plan_route(occ_map, as_plan_pose(ends.start), as_plan_pose(ends.goal), params=params,
                        planner=planner, simulate=options.simulate,
                        cache_dir=options.cache, goal_id=ends.goal_info.get("id"),
                        rng_seed=options.seed, time_budget=options.time_budget,
                        progress=progress)
    run = RouteRun(ends, result, occ_map.warnings + warnings, notes + tuple(result.notes),
                   simulate=options.simulate)
    if not result.reachable:
        if raise_unreachable:
            raise run.unreachable_error(map_path)
        return run
    if target is not None:
        with atomic_output_dir(target) as tmp:
            write_route_files(result, tmp, ends)
    return run
