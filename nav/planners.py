"""The global planners of ``mapcal route``: one table, name -> planner.

:data:`PLANNERS` is the only list of planner names: ``plan_route``, the CLI's
``--planner`` choices and ``--help`` text, and the OMPL planner names
(:data:`OMPL_PLANNERS`) all come from it. Each row's ``plan`` takes a
:class:`PlanRequest` (the costmap and the start/goal cells, already placed)
and returns a :class:`PlanOutput`.

This module imports only numpy at the top (the CLI reads the table for
``--help`` without loading SciPy, OpenCV or numba); each planner imports what
it needs when it runs.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from mapcal.nav.costmap import Costmap
    from mapcal.nav.field_cache import FieldCache
    from mapcal.nav.ros_params import NavParams

__all__ = ["OMPL_PLANNERS", "PLANNERS", "PlanOutput", "PlanRequest", "PlannerSpec",
           "planner_help", "planner_names"]


@dataclass(frozen=True)
class PlanRequest:
    """Everything a global planner gets: the costmap and placed start/goal cells.

    Attributes
    ----------
    costmap : Costmap
        The inflated costmap (row 0 = bottom).
    costs_padded : ndarray of shape (H + 2, W + 2), uint8
        The costs with a lethal one-cell border (:func:`mapcal.nav.bucket_field.pad_costs`).
    lut : ndarray of shape (256,), float64
        Traversal cost per costmap value (inf = impassable).
    passable : ndarray of shape (H, W), bool
        Cells with a finite traversal cost.
    start_rc, goal_rc : (row, col)
        Passable start and goal cells (row from the bottom).
    start_pose, goal_pose : (x, y, yaw)
        The requested poses, map frame (yaw NaN when not given).
    params : NavParams
    cache : FieldCache or None
        Where the Dijkstra planner keeps goal potential fields.
    cache_key : str
        Key of the costmap and planner parameters in the cache.
    rng_seed : int
        Seed of the sampling planners.
    time_budget : float
        Seconds for the OMPL planners.
    """

    costmap: Costmap
    costs_padded: np.ndarray
    lut: np.ndarray
    passable: np.ndarray
    start_rc: tuple[int, int]
    goal_rc: tuple[int, int]
    start_pose: tuple[float, float, float]
    goal_pose: tuple[float, float, float]
    params: NavParams
    cache: FieldCache | None = None
    cache_key: str = ""
    rng_seed: int = 0
    time_budget: float = 1.0

    def traversal(self) -> np.ndarray:
        """Per-cell traversal costs (H, W), float64, inf = impassable (made on each call)."""
        return self.lut[self.costmap.costs]


@dataclass(frozen=True)
class PlanOutput:
    """A planner's answer.

    Attributes
    ----------
    cost : float
        Path cost in traversal-cost units (cells x cost); inf when unreachable.
    cells : ndarray of shape (K, 2) or None
        Grid path, (row, col) from start to goal, for grid planners.
    xy : ndarray of shape (K, 2) or None
        Continuous path (map frame, m) for sampling planners, ends attached.
    """

    cost: float
    cells: np.ndarray | None = None
    xy: np.ndarray | None = None


@dataclass(frozen=True)
class PlannerSpec:
    """One row of the planner table.

    Attributes
    ----------
    name : str
        ``--planner`` value.
    description : str
        One line for ``--help``.
    plan : callable
        ``PlanRequest -> PlanOutput``.
    ompl_class : str or None
        OMPL geometric planner class name; set exactly for the planners that need OMPL.
    """

    name: str
    description: str
    plan: Callable[[PlanRequest], PlanOutput] = field(repr=False)
    ompl_class: str | None = None

    @property
    def needs_ompl(self) -> bool:
        """Whether the planner needs the optional ``ompl`` package."""
        return self.ompl_class is not None


def _plan_dijkstra(req: PlanRequest) -> PlanOutput:
    """Exact Dijkstra (bucket queue); with a cache, the whole goal field is kept for reuse."""
    from mapcal.nav.bucket_field import bucket_potential, descend_padded

    s, g = req.start_rc, req.goal_rc
    shape = req.costs_padded.shape
    pot: np.ndarray | None = None
    name = f"{req.cache_key}-{g[0]}_{g[1]}"
    inputs = {"costmap_key": req.cache_key, "goal_cell": [int(g[0]), int(g[1])]}
    if req.cache is not None:
        pot = req.cache.load("potential", name, shape, inputs)
    if pot is None:
        pot = bucket_potential(req.costs_padded, req.lut, g, None if req.cache is not None else s)
        if req.cache is not None:
            req.cache.save("potential", name, pot, inputs)
    cost = float(pot[s[0] + 1, s[1] + 1])
    if not math.isfinite(cost):
        return PlanOutput(cost=math.inf)
    return PlanOutput(cost=cost, cells=descend_padded(pot, req.costs_padded, req.lut, s))


def _plan_astar(req: PlanRequest) -> PlanOutput:
    """Exact A* (compiled binary heap, from the goal until the start is closed), traced as Dijkstra's."""
    from mapcal.nav.astar_field import astar_potential
    from mapcal.nav.bucket_field import descend_padded

    s = req.start_rc
    pot = astar_potential(req.costs_padded, req.lut, req.goal_rc, s)
    cost = float(pot[s[0] + 1, s[1] + 1])
    if not math.isfinite(cost):
        return PlanOutput(cost=math.inf)
    return PlanOutput(cost=cost, cells=descend_padded(pot, req.costs_padded, req.lut, s))


def _plan_ompl(req: PlanRequest, name: str) -> PlanOutput:
    """An OMPL planner between the exact start/goal positions (after a reachability check)."""
    import cv2

    from mapcal.errors import PlanningError
    from mapcal.nav.ompl_planner import plan_ompl
    from mapcal.nav.path import cells_to_xy, polyline_cost
    from mapcal.nav.route import attach_ends

    cm = req.costmap
    # 4-connected: the grid planners never cut a corner, so cells touching only diagonally
    # (a leak through a staircase wall) are not joined
    _, labels = cv2.connectedComponents(req.passable.astype(np.uint8), connectivity=4)
    if labels[req.start_rc] != labels[req.goal_rc]:
        return PlanOutput(cost=math.inf)
    ends = attach_ends(cells_to_xy(np.array([req.start_rc, req.goal_rc]), cm.resolution, cm.origin),
                       req.start_pose, req.goal_pose, req.start_rc, req.goal_rc, cm)
    res = plan_ompl(req.passable, cm.resolution, cm.origin, (float(ends[0, 0]), float(ends[0, 1])),
                    (float(ends[1, 0]), float(ends[1, 1])), name,
                    time_budget=req.time_budget, seed=req.rng_seed)
    cost = polyline_cost(res.xy, req.traversal(), cm.resolution, cm.origin)
    if not math.isfinite(cost):
        raise PlanningError(
            f"--planner {name}: the OMPL path clips an impassable cell between its "
            "validity checks; try again with another --seed or use --planner dijkstra")
    return PlanOutput(cost=cost, xy=res.xy)


def _ompl_row(name: str, ompl_class: str, description: str) -> PlannerSpec:
    return PlannerSpec(name=name, description=description, ompl_class=ompl_class,
                       plan=lambda req: _plan_ompl(req, name))


#: The planner table (the first row is the default).
PLANNERS: tuple[PlannerSpec, ...] = (
    PlannerSpec("dijkstra", "exact 8-connected Dijkstra on navfn's costs (compiled bucket queue; "
                "goal fields cached with --cache)", _plan_dijkstra),
    PlannerSpec("astar", "exact A* with a Euclidean heuristic (compiled binary heap): dijkstra's "
                "cost, searching fewer cells when the goal is near or in sight, but up to ~3x slower "
                "when it must search most of the map", _plan_astar),
    _ompl_row("rrtstar", "RRTstar", "OMPL RRT* (anytime, uses the whole --time-budget)"),
    _ompl_row("prm", "PRMstar", "OMPL PRM* (anytime)"),
    _ompl_row("rrtconnect", "RRTConnect", "OMPL RRT-Connect (first solution)"),
    _ompl_row("informedrrtstar", "InformedRRTstar", "OMPL Informed RRT* (anytime)"),
)

#: mapcal planner name -> OMPL geometric planner class name (from :data:`PLANNERS`).
OMPL_PLANNERS: dict[str, str] = {p.name: p.ompl_class for p in PLANNERS if p.ompl_class is not None}


def planner_names() -> tuple[str, ...]:
    """Every planner name, default first."""
    return tuple(p.name for p in PLANNERS)


def get_planner(name: str) -> PlannerSpec | None:
    """The table row of a planner name, or None."""
    return next((p for p in PLANNERS if p.name == name), None)


def planner_help() -> str:
    """``--planner`` help text: one 'name: description' entry per row."""
    rows = "; ".join(f"{p.name}: {p.description}" + (" [needs ompl]" if p.needs_ompl else "")
                     for p in PLANNERS)
    return f"global planner (default {PLANNERS[0].name}). {rows}"
