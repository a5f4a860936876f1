"""Sampling-based global planners from OMPL on the costmap's validity.

The robot is a point in R^2 (map frame, metres) whose state is valid when its
costmap cell is passable for the Dijkstra planner (not lethal or inscribed;
unknown only with ``allow_unknown``) - the same validity as
:mod:`nav.dijkstra`. The objective is path length; the solution is
simplified (shortcutting + smoothing) and interpolated. ``ompl`` is imported
only here; without it the planners raise :class:`~mapcal.errors.DependencyError`.

All OMPL objects live inside :func:`plan_ompl` and are released before it
returns, which keeps nanobind's leak report at interpreter exit silent.
"""

from __future__ import annotations

import gc
import math
from dataclasses import dataclass

import numpy as np

from mapcal.errors import DependencyError, PlanningError

#: mapcal planner name -> OMPL geometric planner class name.
OMPL_PLANNERS = {
    "rrtstar": "RRTstar",
    "prm": "PRMstar",
    "rrtconnect": "RRTConnect",
    "informedrrtstar": "InformedRRTstar",
}


@dataclass(frozen=True)
class OmplResult:
    """A solved OMPL query.

    Attributes
    ----------
    xy : ndarray of shape (K, 2)
        Path in the map frame (m), start to goal.
    exact : bool
        Whether OMPL reported an exact solution.
    """

    xy: np.ndarray
    exact: bool


def _import_ompl():  # noqa: ANN202 - module objects
    try:
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou
    except ImportError as exc:  # pragma: no cover - depends on the platform
        raise DependencyError(
            "the OMPL planners need the 'ompl' package (pip install ompl; wheels exist for "
            f"Linux and macOS arm64); use --planner dijkstra or astar instead ({exc})") from None
    return ob, og, ou


def plan_ompl(passable: np.ndarray, resolution: float, origin: tuple[float, float, float],
              start_xy: tuple[float, float], goal_xy: tuple[float, float], planner: str, *,
              time_budget: float = 1.0, seed: int = 0) -> OmplResult:
    """Plan with an OMPL planner in R^2 over passable cells.

    Parameters
    ----------
    passable : ndarray of shape (H, W), bool
        Valid cells, OccupancyGrid order (row 0 = bottom).
    resolution : float
        Metres per cell.
    origin : (x0, y0, yaw)
        Map-frame pose of the lower-left corner.
    start_xy, goal_xy : (x, y)
        Map-frame positions (m) in passable cells.
    planner : {"rrtstar", "prm", "rrtconnect", "informedrrtstar"}
    time_budget : float
        Seconds of planning; RRT*, PRM* and Informed RRT* use all of it
        (anytime), RRT-Connect stops at its first solution.
    seed : int
        OMPL's random seed (set once per process by OMPL; later calls keep the first).

    Returns
    -------
    OmplResult

    Raises
    ------
    DependencyError
        OMPL is not installed.
    PlanningError
        No solution within the time budget.
    """
    if planner not in OMPL_PLANNERS:
        raise PlanningError(f"unknown OMPL planner {planner!r}; use one of {', '.join(OMPL_PLANNERS)}")
    ob, og, ou = _import_ompl()
    try:
        xy, exact = _solve(ob, og, ou, passable, resolution, origin, start_xy, goal_xy,
                           OMPL_PLANNERS[planner], time_budget, seed)
    finally:
        gc.collect()
    if xy is None:
        raise PlanningError(
            f"--planner {planner}: no path found within the {time_budget:g} s time budget; "
            "try --planner dijkstra (complete) or a larger budget")
    return OmplResult(xy=xy, exact=exact)


def _solve(ob, og, ou, passable, resolution, origin, start_xy, goal_xy, name,  # noqa: ANN001
           time_budget, seed):  # noqa: ANN202
    """Run one OMPL query; every OMPL object is local and dropped on return."""
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    if ou.RNG.getSeed() != seed:
        try:
            ou.RNG.setSeed(seed)
        except RuntimeError:  # OMPL allows seeding only before the first RNG is made
            pass
    h, w = passable.shape
    x0, y0 = float(origin[0]), float(origin[1])
    mask = np.ascontiguousarray(passable, dtype=np.uint8).tobytes()
    inv = 1.0 / resolution

    def valid(state) -> bool:  # noqa: ANN001 - OMPL state
        c = int(math.floor((state[0] - x0) * inv))
        r = int(math.floor((state[1] - y0) * inv))
        return 0 <= r < h and 0 <= c < w and mask[r * w + c] != 0

    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0, x0)
    bounds.setHigh(0, x0 + w * resolution)
    bounds.setLow(1, y0)
    bounds.setHigh(1, y0 + h * resolution)
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    ss.setStateValidityChecker(valid)
    si = ss.getSpaceInformation()
    extent = max(w, h) * resolution
    si.setStateValidityCheckingResolution(min(0.5, 0.5 * resolution / extent))
    start, goal = space.allocState(), space.allocState()
    start[0], start[1] = float(start_xy[0]), float(start_xy[1])
    goal[0], goal[1] = float(goal_xy[0]), float(goal_xy[1])
    ss.setStartAndGoalStates(start, goal, 0.5 * resolution)
    ss.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    ss.setPlanner(getattr(og, name)(si))
    solved = ss.solve(float(time_budget))
    if not bool(solved) or not ss.haveSolutionPath():
        return None, False
    exact = bool(ss.haveExactSolutionPath())
    ss.simplifySolution(min(1.0, float(time_budget)))
    path = ss.getSolutionPath()
    pts = np.array([[path.getState(i)[0], path.getState(i)[1]] for i in range(path.getStateCount())])
    del path, ss, si, space, bounds, start, goal
    return pts, exact
