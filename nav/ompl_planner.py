"""Sampling-based global planners from OMPL on the costmap's validity.

The robot is a point in R^2 (map frame, metres) on the validity of
:mod:`mapcal.nav.dijkstra` (cells not lethal or inscribed; unknown only with
``allow_unknown``), kept one cell away from impassable cells so that OMPL's
discrete motion checks (every half cell) imply that the whole segment stays
in passable cells. The objective is path length; the solution is
simplified (shortcutting + smoothing) and interpolated. ``ompl`` is imported
only here; without it the planners raise :class:`~mapcal.errors.DependencyError`.

All OMPL objects live inside :func:`plan_ompl` and are released before it
returns, which keeps nanobind's leak report at interpreter exit silent.
"""

from __future__ import annotations

import contextlib
import gc
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import cv2
import numpy as np

from mapcal.errors import DependencyError, PlanningError
from mapcal.gridmap import map_to_cell_scalar
from mapcal.nav.planners import OMPL_PLANNERS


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


def _import_ompl() -> tuple[ModuleType, ModuleType, ModuleType]:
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
    if xy is None or not exact:
        raise PlanningError(
            f"--planner {planner}: no path found within the {time_budget:g} s time budget; "
            "try --planner dijkstra (complete) or a larger budget")
    return OmplResult(xy=xy, exact=exact)


def _solve(ob: ModuleType, og: ModuleType, ou: ModuleType, passable: np.ndarray, resolution: float,
           origin: tuple[float, float, float], start_xy: tuple[float, float],
           goal_xy: tuple[float, float], name: str, time_budget: float,
           seed: int) -> tuple[np.ndarray | None, bool]:
    """Run one OMPL query; every OMPL object is local and dropped on return."""
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    if ou.RNG.getSeed() != seed:
        with contextlib.suppress(RuntimeError):  # OMPL allows seeding only before the first RNG is made
            ou.RNG.setSeed(seed)
    h, w = passable.shape
    x0, y0 = float(origin[0]), float(origin[1])
    # A state is valid when its cell and its 8 neighbours are passable (the start and goal
    # cells excepted); with motion checks at most half a cell apart, every point of a
    # checked segment then lies in a passable cell.
    safe = cv2.erode(np.ascontiguousarray(passable, dtype=np.uint8), np.ones((3, 3), np.uint8),
                     borderType=cv2.BORDER_CONSTANT, borderValue=0)
    for x, y in (start_xy, goal_xy):
        r, c = map_to_cell_scalar(x, y, resolution, origin)
        if 0 <= r < h and 0 <= c < w and passable[r, c]:
            safe[r, c] = 1
    mask = safe.tobytes()

    def valid(state: Any) -> bool:   # an ompl.base.State (untyped extension)
        r, c = map_to_cell_scalar(state[0], state[1], resolution, origin)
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
    si.setStateValidityCheckingResolution(min(0.5, 0.5 * resolution / space.getMaximumExtent()))
    start, goal = space.allocState(), space.allocState()
    start[0], start[1] = float(start_xy[0]), float(start_xy[1])
    goal[0], goal[1] = float(goal_xy[0]), float(goal_xy[1])
    ss.setStartAndGoalStates(start, goal, 1e-9)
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
