"""Route planning entry point: map + start + goal -> costmap, global plan, optional simulation.

:func:`plan_route` is what the command line (``mapcal route``, ``mapcal
navigate``, ``mapcal demo``) calls. Start and goal are map-frame positions
(metres) with an optional heading (radians). A start or goal in an
impassable cell moves to the nearest passable cell within the planner's
``tolerance`` (reported in ``notes``); farther, or outside the map, is a
:class:`~mapcal.errors.PlanningError`. An unreachable goal gives
``reachable=False`` with the reason in ``notes``: enclosed (start or goal
lies in an area closed off by walls, where no robot radius helps), or
blocked only by the inscribed inflation (then a smaller robot radius would
help), decided on the cells open with zero inflation.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

# The planner errors live in mapcal.errors (the one exception family); importable from here too.
from mapcal.errors import GoalOutsideMap, PlanningError, PoseOccupied, StartOutsideMap
from mapcal.gridmap import OccupancyMap, cell_to_map, map_to_cell_scalar
from mapcal.memory import check_memory
from mapcal.nav.bucket_field import bucket_potential, descend_padded, pad_costs, traversal_lut
from mapcal.nav.costmap import LETHAL_OBSTACLE, NO_INFORMATION, Costmap, build_costmap, static_layer
from mapcal.nav.dijkstra import passable_cells
from mapcal.nav.field_cache import FieldCache, map_digest, params_digest
from mapcal.nav.path import cells_to_xy, path_length, smooth_path, with_headings
from mapcal.nav.planners import PlannerSpec, PlanRequest, get_planner, planner_names
from mapcal.nav.ros_params import NavParams
from mapcal.nav.sim import SimulationResult
from mapcal.nav.sim import simulate as run_simulation
from mapcal.progress import ProgressFn, report
from mapcal.transform import wrap_heading

__all__ = ["PLANNERS", "GoalOutsideMap", "PoseOccupied", "RouteResult", "SimulationResult", "StartOutsideMap",
           "attach_ends", "plan_route"]

#: Planner names accepted by :func:`plan_route` and ``mapcal route --planner``
#: (from the table in :mod:`mapcal.nav.planners`).
PLANNERS = planner_names()


@dataclass(frozen=True)
class RouteResult:
    """A planned (and optionally simulated) route.

    Attributes
    ----------
    start, goal : (x, y, yaw)
        Requested poses in the map frame (m, rad); yaw wrapped to (-pi, pi], NaN
        when not given.
    planner : str
    reachable : bool
    length_m : float
        Length of the waypoint polyline, m; NaN when unreachable (there is no
        route; ``null`` in the JSON, as ``cost``).
    cost : float
        Path cost in Dijkstra units (cells x traversal cost); inf when unreachable.
    plan_ms : float
        Wall time of costmap + planning + extraction, ms.
    waypoints : ndarray of shape (N, 3)
        (x, y, yaw) in the map frame; yaw is the direction of travel, the last
        one the goal heading when given.
    simulation : SimulationResult or None
    notes : tuple of str
        What was adjusted or why the goal is unreachable.
    goal_id : str or None
        Label id of the goal, when it came from a label.
    costmap : Costmap or None
        The costmap planned on (for plots).
    snapped : dict
        ``{"start": (x, y, distance_m), "goal": ...}``: the free cell centre a
        start or goal in an impassable cell moved to (map frame, m).
    """

    start: tuple[float, float, float]
    goal: tuple[float, float, float]
    planner: str
    reachable: bool
    length_m: float
    cost: float
    plan_ms: float
    waypoints: np.ndarray
    simulation: SimulationResult | None
    notes: tuple[str, ...] = ()
    goal_id: str | None = None
    costmap: Costmap | None = field(default=None, repr=False, compare=False)
    snapped: dict[str, tuple[float, float, float]] = field(default_factory=dict)

    def to_json_dict(self, start_info: dict[str, Any] | None = None,
                     goal_info: dict[str, Any] | None = None) -> dict[str, Any]:
        """The ``mapcal route --json`` object (README, Commands).

        Parameters
        ----------
        start_info, goal_info : dict, optional
            Extra entries (e.g. ``{"id": "D49"}``) merged into ``start`` / ``goal``.
        """
        def pose(p: tuple[float, float, float], extra: dict[str, Any] | None,
                 ident: str | None) -> dict[str, Any]:
            out: dict[str, Any] = {"id": ident, "x": float(p[0]), "y": float(p[1]),
                                   "yaw": None if math.isnan(p[2]) else float(p[2])}
            out.update(extra or {})
            return out

        def with_snap(out: dict[str, Any], what: str) -> dict[str, Any]:
            if what in self.snapped:
                x, y, d = self.snapped[what]
                out["snapped"] = {"x": float(x), "y": float(y), "distance_m": float(d)}
            return out

        def num(v: float) -> float | None:
            return float(v) if math.isfinite(v) else None

        data: dict[str, Any] = {
            "start": with_snap(pose(self.start, start_info, None), "start"),
            "goal": with_snap(pose(self.goal, goal_info, self.goal_id), "goal"),
            "planner": self.planner,
            "reachable": bool(self.reachable),
            # no route, no length or cost: null, as in the object of a request that failed
            # before planning (cli._run), whatever a caller put into the fields
            "length_m": num(self.length_m) if self.reachable else None,
            "cost": num(self.cost) if self.reachable else None,
            "plan_ms": num(self.plan_ms),
            "waypoints": [[float(a) for a in row] for row in np.asarray(self.waypoints)],
        }
        if not self.reachable:
            data["reason"] = self.notes[-1] if self.notes else "goal unreachable"
        if self.simulation is not None:
            s = self.simulation
            data["simulation"] = {"arrived": bool(s.arrived), "final_error_m": num(s.final_error_m),
                                  "final_yaw_error": num(s.final_yaw_error), "time_s": num(s.time_s),
                                  "min_clearance_m": num(s.min_clearance_m),
                                  "collisions": int(s.collisions), "reason": s.reason,
                                  "recoveries": [e.to_json_dict() for e in s.recoveries],
                                  "replans": int(s.replans),
                                  "blocked_passages": [[round(x, 4), round(y, 4)]
                                                       for x, y in s.blocked_passages]}
        return data



#: Peak bytes per map cell of a route (costmap, traversal costs, the planner's arrays),
#: measured on 4000^2 maps (benchmarks/resources.py --big: bucket Dijkstra 28 B per cell,
#: process included; the compiled A* the same peak, 337 MB max RSS for both on the 4000^2
#: room, corner to corner). A*'s heap holds 24 B per open entry on top of Dijkstra's
#: arrays; 60 B leaves room for an open set of one entry per cell.
PLAN_BYTES_PER_CELL = {"dijkstra": 40, "astar": 60, "ompl": 80}

def _pose(value: Sequence[float | None], what: str) -> tuple[float, float, float]:
    """(x, y[, yaw]) -> (x, y, yaw) with NaN for a missing (or None) yaw, the yaw wrapped to (-pi, pi]."""
    vals = list(value)
    if len(vals) == 3 and vals[2] is None:
        vals = vals[:2]
    given = [v for v in vals if v is not None]
    try:
        nums = [float(v) for v in given] if len(given) == len(vals) else []
    except (TypeError, ValueError):
        nums = []
    if len(nums) not in (2, 3) or not all(math.isfinite(v) for v in nums):
        raise PlanningError(f"{what} must be (x, y) or (x, y, yaw) with finite numbers, got {value!r}")
    return (nums[0], nums[1], wrap_heading(nums[2]) if len(nums) == 3 else math.nan)


def _costmap(occ_map: OccupancyMap, params: NavParams,
             cache: FieldCache | None) -> tuple[Costmap, str]:
    grid = occ_map.to_occupancy_grid()
    key = ""
    if cache is not None:  # hashing the map is only needed to find cache entries
        digest = map_digest(grid, occ_map.resolution, occ_map.origin)
        key = f"{digest[:32]}-{params_digest(params.costmap)}"
        inputs = {"map_sha256": digest, "costmap": dataclasses.asdict(params.costmap)}
        costs = cache.load("costs", key, grid.shape, inputs)
        dist = cache.load("dist", key, grid.shape, inputs)
        if costs is not None and dist is not None:
            return Costmap(costs=costs, distance=dist, resolution=float(occ_map.resolution),
                           origin=occ_map.origin, params=params.costmap), key
    cm = build_costmap(grid, occ_map.resolution, occ_map.origin, params.costmap)
    if cache is not None:
        cache.save("costs", key, cm.costs, inputs)
        cache.save("dist", key, cm.distance, inputs)
    return cm, key


def _place(xy: tuple[float, float], what: str, cm: Costmap, passable: np.ndarray,
           tolerance: float, notes: list[str]) -> tuple[int, int]:
    """Cell of a start/goal position, snapped to the nearest passable cell within tolerance."""
    h, w = cm.shape
    x0, y0 = cm.origin[0], cm.origin[1]
    row, col = map_to_cell_scalar(xy[0], xy[1], cm.resolution, cm.origin)
    if not (0 <= row < h and 0 <= col < w):
        err = StartOutsideMap if what == "start" else GoalOutsideMap
        raise err(f"{what} ({xy[0]:.3f}, {xy[1]:.3f}) is outside the map "
                  f"(x {x0:.3f}..{x0 + w * cm.resolution:.3f}, "
                  f"y {y0:.3f}..{y0 + h * cm.resolution:.3f} m); give a position on the map")
    if passable[row, col]:
        return row, col
    k = int(math.ceil(tolerance / cm.resolution))
    r0, c0 = max(0, row - k), max(0, col - k)
    rows, cols = np.nonzero(passable[r0:row + k + 1, c0:col + k + 1])
    centre = np.array([(xy[1] - y0) / cm.resolution - 0.5, (xy[0] - x0) / cm.resolution - 0.5])
    what_is = {LETHAL_OBSTACLE: "an obstacle", NO_INFORMATION: "unknown space"}.get(
        int(cm.costs[row, col]), "the inflated zone around an obstacle (closer than the robot radius)")
    if len(rows):
        d = np.hypot(rows + r0 - centre[0], cols + c0 - centre[1]) * cm.resolution
        i = int(np.argmin(d))
        if d[i] <= tolerance:
            notes.append(f"{what} snapped {d[i]:.2f} m to the nearest free cell (it was in {what_is})")
            return int(rows[i] + r0), int(cols[i] + c0)
    raise PoseOccupied(f"{what} ({xy[0]:.3f}, {xy[1]:.3f}) is in {what_is} and no free cell is within "
                       f"the tolerance {tolerance:g} m; choose another {what} or raise 'tolerance' "
                       "in --params")


def _unreachable_reason(cm: Costmap, params: NavParams, s: tuple[int, int], g: tuple[int, int],
                        start_xy: tuple[float, float] | None = None,
                        static: np.ndarray | None = None) -> str:
    """Explain why no path connects s and g: enclosed, or blocked only by inflation.

    The cause is decided on the cells passable with zero inflation (the static
    layer ``static``: only lethal cells, and unknown ones without
    ``allow_unknown``, are closed), joined as the planners join them: a
    diagonal step needs both side cells open (no corner cutting), so two
    cells are connected exactly when a 4-connected chain joins them. When
    that chain exists, the inflation alone blocks the way and a smaller robot
    would pass; when it does not, the end whose region is the smaller one is
    enclosed (a start outside the building, in a closed room, in a pocket of
    an obstacle or in an unmapped area walled in is the start's fault, not
    the goal's) and no robot radius helps.

    Parameters
    ----------
    cm : Costmap
        The inflated costmap planned on.
    params : NavParams
    s, g : (row, col)
        The placed start and goal cells.
    start_xy : (x, y), optional
        The requested start position, map frame (m), for the message.
    static : ndarray of shape (H, W), uint8, optional
        Static layer costs (:func:`mapcal.nav.costmap.static_layer`); default: the
        costmap's lethal and unknown cells (inflated unknown cells then count as
        known).
    """
    base = static if static is not None else \
        np.where(cm.costs >= LETHAL_OBSTACLE, cm.costs, 0).astype(np.uint8)
    labels = _regions(passable_cells(base, params.planner), s, g)
    if labels[s] == labels[g]:
        return (f"goal unreachable: blocked by inflation - every connection is narrower than the "
                f"robot (inscribed radius {params.costmap.inscribed_radius:.3f} m); try a smaller "
                "robot_radius or footprint_padding in --params")
    if not params.planner.allow_unknown:
        lab2 = _regions(base != LETHAL_OBSTACLE, s, g)
        if lab2[s] == lab2[g]:
            return ("goal unreachable: the only connections cross unknown space; "
                    "set allow_unknown: true in --params to plan through it")
    walls = "walls" if params.planner.allow_unknown else "walls and unknown cells"
    return _enclosed_end(labels, cm, s, g, start_xy, walls)


def _regions(open_cells: np.ndarray, s: tuple[int, int], g: tuple[int, int]) -> np.ndarray:
    """4-connected region labels of ``open_cells`` with the two end cells open, int32 (H, W)."""
    import cv2  # here, not at the top: `mapcal --help` must not load OpenCV

    cells = open_cells.astype(np.uint8)
    cells[s] = cells[g] = 1  # placed ends are passable on the costmap planned on
    _, labels = cv2.connectedComponents(cells, connectivity=4)
    return np.asarray(labels)


def _enclosed_end(labels: np.ndarray, cm: Costmap, s: tuple[int, int], g: tuple[int, int],
                  start_xy: tuple[float, float] | None, walls: str = "walls") -> str:
    """The 'enclosed' message naming the end (start or goal) whose region is the smaller."""
    area_s, area_g = (int(np.count_nonzero(labels == labels[c])) for c in (s, g))
    cell_m2 = cm.resolution ** 2
    if area_s < area_g:
        x, y = start_xy if start_xy is not None else \
            (float(v) for v in cell_to_map(np.array(s), cm.resolution, cm.origin))
        return (f"goal unreachable: the start ({x:.2f}, {y:.2f}) is enclosed - it lies in an area "
                f"of {area_s * cell_m2:.2f} m^2 closed off by {walls}, which no route leaves for "
                f"any robot radius (the goal's region is {area_g * cell_m2:.2f} m^2); is the start "
                "outside the building, inside an obstacle or in an unmapped pocket? give a start "
                "in the goal's region")
    return (f"goal unreachable: it is enclosed - the goal's region ({area_g * cell_m2:.2f} m^2) is "
            f"closed off by {walls}, which no route enters for any robot radius (the start's "
            f"region is {area_s * cell_m2:.2f} m^2)")


def plan_route(occ_map: OccupancyMap, start: Sequence[float | None], goal: Sequence[float | None], *,
               params: NavParams | None = None, planner: str = "dijkstra", simulate: bool = False,
               cache_dir: Path | None = None, goal_id: str | None = None,
               rng_seed: int = 0, time_budget: float = 1.0,
               progress: ProgressFn | None = None) -> RouteResult:
    """Plan a route on a map, optionally driving it with the simulated DWA robot.

    Parameters
    ----------
    occ_map : OccupancyMap
        The map (its OccupancyGrid is used, row 0 = bottom).
    start, goal : (x, y) or (x, y, yaw)
        Map-frame positions (m) and optional headings (rad, any finite value:
        wrapped to (-pi, pi] in the result; a yaw of None is no heading); without a
        goal yaw there is no heading constraint at the goal.
    params : NavParams, optional
        Costmap, planner and DWA parameters (TurtleBot3 Burger / ROS defaults).
    planner : str
        One of :data:`PLANNERS`.
    simulate : bool
        Drive the plan with DWA and report the run.
    cache_dir : Path, optional
        Cache folder for costmaps and goal potential fields (Dijkstra).
    goal_id : str, optional
        Label id of the goal, carried into the JSON.
    rng_seed : int
        Seed of the sampling planners.
    time_budget : float
        Seconds for the OMPL planners.
    progress : callable, optional
        ``progress(stage, fraction)`` is called as the work goes on (stages
        "costmap", "plan", "simulate"; fraction 0..1), e.g. a
        :class:`mapcal.progress.TerminalProgress`.

    Returns
    -------
    RouteResult

    Raises
    ------
    PlanningError
        Unknown planner; start or goal outside the map, or occupied beyond the tolerance.
    """
    spec = get_planner(planner)
    if spec is None:
        raise PlanningError(f"unknown planner {planner!r}; use one of {', '.join(PLANNERS)}")
    p = params or NavParams()
    s_pose, g_pose = _pose(start, "start"), _pose(goal, "goal")
    rows, cols = occ_map.height, occ_map.width
    check_memory(rows * cols * PLAN_BYTES_PER_CELL.get(planner, PLAN_BYTES_PER_CELL["ompl"]),
                 f"planning with {planner} on {cols} x {rows} cells")
    cache = FieldCache(Path(cache_dir)) if cache_dir is not None else None
    t0 = time.perf_counter()
    report(progress, "costmap", 0.0)
    cm, key = _costmap(occ_map, p, cache)
    lut = traversal_lut(p.planner)
    passable = passable_cells(cm.costs, p.planner)
    notes: list[str] = []
    s = _place(s_pose[:2], "start", cm, passable, p.planner.tolerance, notes)
    g = _place(g_pose[:2], "goal", cm, passable, p.planner.tolerance, notes)
    snapped = _snapped(cm, {"start": (s_pose, s), "goal": (g_pose, g)})
    report(progress, "plan", 0.0)
    req = PlanRequest(costmap=cm, costs_padded=pad_costs(cm.costs), lut=lut,
                      passable=passable, start_rc=s, goal_rc=g, start_pose=s_pose,
                      goal_pose=g_pose, params=p, cache=cache,
                      cache_key=f"{key}-{params_digest(p.planner)}",
                      rng_seed=rng_seed, time_budget=time_budget)
    out = spec.plan(req)
    cost, xy = out.cost, out.xy
    if cache is not None:
        notes.extend(cache.notes)
    if not math.isfinite(cost):
        static = static_layer(occ_map.to_occupancy_grid(), p.costmap)
        notes.append(_unreachable_reason(cm, p, s, g, s_pose[:2], static))
        ms = (time.perf_counter() - t0) * 1e3
        return RouteResult(start=s_pose, goal=g_pose, planner=planner, reachable=False,
                           length_m=math.nan, cost=math.inf, plan_ms=ms,
                           waypoints=np.empty((0, 3)), simulation=None, notes=tuple(notes),
                           goal_id=goal_id, costmap=cm, snapped=snapped)
    if xy is None:
        assert out.cells is not None  # a reachable grid plan has cells
        xy = smooth_path(cells_to_xy(out.cells, cm.resolution, cm.origin), passable,
                         cm.resolution, cm.origin)
    xy = attach_ends(xy, s_pose, g_pose, s, g, cm)
    goal_yaw = None if math.isnan(g_pose[2]) else g_pose[2]
    waypoints = with_headings(xy, goal_yaw)
    ms = (time.perf_counter() - t0) * 1e3
    sim = None
    if simulate:
        start_yaw = waypoints[0, 2] if math.isnan(s_pose[2]) else s_pose[2]
        replan = _replanner(spec, req, (float(xy[-1, 0]), float(xy[-1, 1])), p)
        sim = run_simulation(waypoints, (xy[0, 0], xy[0, 1], start_yaw), tuple(xy[-1]), goal_yaw,
                             cm, p.dwa, allow_unknown=p.planner.allow_unknown,
                             recovery=p.recovery, replan=replan, progress=progress)
    return RouteResult(start=s_pose, goal=g_pose, planner=planner, reachable=True,
                       length_m=path_length(xy), cost=float(cost), plan_ms=ms, waypoints=waypoints,
                       simulation=sim, notes=tuple(notes), goal_id=goal_id, costmap=cm,
                       snapped=snapped)


def _snapped(cm: Costmap, ends: dict[str, tuple[tuple[float, float, float], tuple[int, int]]]
             ) -> dict[str, tuple[float, float, float]]:
    """Cell centres (x, y) and distances (m) of the ends that moved out of their own cell."""
    out: dict[str, tuple[float, float, float]] = {}
    for what, (pose, (row, col)) in ends.items():
        if map_to_cell_scalar(pose[0], pose[1], cm.resolution, cm.origin) != (row, col):
            x, y = (float(v) for v in cell_to_map(np.array([row, col]), cm.resolution, cm.origin))
            out[what] = (x, y, math.hypot(x - pose[0], y - pose[1]))
    return out


def _replanner(spec: PlannerSpec, req: PlanRequest, goal_xy: tuple[float, float],
               p: NavParams) -> Callable[[np.ndarray, np.ndarray | None], np.ndarray | None]:
    """The simulation's replanning: the planner that made the first plan, from the robot's pose.

    ``req`` is the first plan's request; each replan swaps in the robot's cell
    and pose, and closes the ``blocked`` cells (lethal) in a copy of the
    costmap. Dijkstra on the unchanged costmap computes the goal's whole
    potential field once and descends it on every later replan.
    """
    field: list[np.ndarray] = []
    g = req.goal_rc

    def replan(pose: np.ndarray, blocked: np.ndarray | None = None) -> np.ndarray | None:
        cm, padded, passable = req.costmap, req.costs_padded, req.passable
        if blocked is not None and blocked.any():
            costs = cm.costs.copy()
            costs[blocked] = LETHAL_OBSTACLE
            cm = dataclasses.replace(cm, costs=costs)
            padded, passable = pad_costs(costs), passable_cells(costs, p.planner)
            if not passable[g]:
                return None
        try:
            s = _place((float(pose[0]), float(pose[1])), "start", cm, passable,
                       p.planner.tolerance, [])
        except PlanningError:
            return None
        if spec.name == "dijkstra" and cm is req.costmap:
            if not field:
                field.append(bucket_potential(padded, req.lut, g))
            if not math.isfinite(float(field[0][s[0] + 1, s[1] + 1])):
                return None
            cells: np.ndarray | None = descend_padded(field[0], padded, req.lut, s)
            xy = None
        else:
            yaw = float(pose[2]) if len(pose) > 2 else math.nan
            out = spec.plan(dataclasses.replace(
                req, costmap=cm, costs_padded=padded, passable=passable, start_rc=s,
                start_pose=(float(pose[0]), float(pose[1]), yaw), cache=None))
            if not math.isfinite(out.cost):
                return None
            cells, xy = out.cells, out.xy
        if xy is None:
            assert cells is not None  # a reachable grid plan has cells
            xy = smooth_path(cells_to_xy(cells, cm.resolution, cm.origin), passable,
                             cm.resolution, cm.origin)
        path = np.vstack([np.asarray(pose[:2], dtype=float)[None, :], xy[1:]]) if len(xy) > 1 else xy
        if map_to_cell_scalar(goal_xy[0], goal_xy[1], cm.resolution, cm.origin) == g:
            path = np.vstack([path[:-1], np.asarray(goal_xy)[None, :]]) if len(path) > 1 else path
        return path

    return replan


def attach_ends(xy: np.ndarray, s_pose: tuple[float, float, float], g_pose: tuple[float, float, float],
                s: tuple[int, int], g: tuple[int, int], cm: Costmap) -> np.ndarray:
    """Use the exact start/goal positions when they lie in the planned end cells.

    Parameters
    ----------
    xy : ndarray of shape (K, 2)
        Path points, map frame (m), from the start cell to the goal cell.
    s_pose, g_pose : (x, y, yaw)
        Requested start and goal poses.
    s, g : (row, col)
        The planned start and goal cells.
    cm : Costmap

    Returns
    -------
    ndarray of shape (max(K, 2), 2)
        A new array.
    """
    out = np.array(xy, dtype=float, copy=True)
    if len(out) == 1:  # start and goal share a cell: keep both positions
        out = np.vstack([out, out])
    for idx, pose, cell in ((0, s_pose, s), (-1, g_pose, g)):
        if map_to_cell_scalar(pose[0], pose[1], cm.resolution, cm.origin) == tuple(cell):
            out[idx] = pose[:2]
    return out
