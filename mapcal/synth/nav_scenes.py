"""Hard navigation scenes for the simulated robot: tight doors, wall tips, dead ends, walls ahead.

Each scene is a small OccupancyGrid map (0.05 m cells) with a start and a goal
pose chosen to stress the local planner and the recovery behaviours:

``door``
    Two rooms joined by a door 1, 2 or 3 cells wider than the robot's
    diameter (TurtleBot3 Burger: 0.21 m, i.e. 5, 6 or 7 free cells) in a wall
    1-5 cells thick; in half the scenes the door sits next to a room corner
    (2-6 cells from the outer wall), so the robot must turn hard before and
    after it.
``uturn``
    A wall (1-3 cells thick) standing from the bottom wall; start and goal on
    either side of its base, so the robot must go round its tip and turn back
    - through a gap between the tip and the top wall 4-11 cells (0.2-0.55 m)
    wider than the robot's diameter (narrower gaps: see the README).
``deadend``
    The start deep in a dead-end corridor 0.30-0.50 m wide, facing its closed
    end; the goal in the room outside.
``facing_wall``
    The start 0.18-0.26 m from a wall, facing it, with a second wall closing
    one side (the robot faces a corner); the goal behind the robot.

:func:`hard_scenes` draws them reproducibly from a seed. Poses are map-frame
(x, y, yaw), metres and radians; every start and goal lies at least
``robot_radius + 0.07`` m from the nearest occupied cell centre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mapcal.gridmap import OccupancyMap

__all__ = ["FAMILIES", "NavScene", "hard_scenes", "make_scene"]

#: Scene families, in the order :func:`hard_scenes` cycles through them.
FAMILIES = ("door", "uturn", "deadend", "facing_wall")

RES = 0.05  # m per cell
_Drawn = tuple[np.ndarray, tuple[float, float, float], tuple[float, float, float], str]
ROBOT_DIAMETER_CELLS = 4  # the TurtleBot3 Burger's 0.21 m, rounded down to whole cells


@dataclass(frozen=True)
class NavScene:
    """One hard scene.

    Attributes
    ----------
    family : str
        One of :data:`FAMILIES`.
    detail : str
        What varies (e.g. ``"door 6 cells"``).
    occ_map : OccupancyMap
    start, goal : (x, y, yaw)
        Map-frame poses (m, rad).
    """

    family: str
    detail: str
    occ_map: OccupancyMap
    start: tuple[float, float, float]
    goal: tuple[float, float, float]


def _room(w_m: float, h_m: float) -> np.ndarray:
    """Empty room with 3-cell outer walls, OccupancyGrid (row 0 = bottom)."""
    g = np.zeros((round(h_m / RES), round(w_m / RES)), dtype=np.int8)
    g[:3, :] = g[-3:, :] = 100
    g[:, :3] = g[:, -3:] = 100
    return g


def _xy(col: float, row: float) -> tuple[float, float]:
    """Map-frame centre of (fractional) cell (row, col) with origin (0, 0)."""
    return ((col + 0.5) * RES, (row + 0.5) * RES)


def _door(rng: np.random.Generator, extra: int) -> _Drawn:
    g = _room(6.0, 4.0)
    wall = int(rng.integers(55, 65))
    thick = int(rng.integers(1, 6))
    width = ROBOT_DIAMETER_CELLS + extra
    if rng.random() < 0.5:  # next to a corner: top or bottom of the wall
        gap = int(rng.integers(2, 7))
        lo = 3 + gap if rng.random() < 0.5 else 80 - 3 - gap - width
    else:
        lo = int(rng.integers(20, 80 - 20 - width))
    g[:, wall:wall + thick] = 100
    g[lo:lo + width, wall:wall + thick] = 0
    sx, sy = _xy(rng.uniform(14, wall - 14), rng.uniform(12, 68))
    gx, gy = _xy(rng.uniform(wall + thick + 14, 106), rng.uniform(12, 68))
    return g, (sx, sy, rng.uniform(-math.pi, math.pi)), (gx, gy, rng.uniform(-math.pi, math.pi)), \
        f"door {width} cells ({width * RES:.2f} m), wall {thick}"


def _uturn(rng: np.random.Generator) -> _Drawn:
    g = _room(4.0, 4.0)
    wall = int(rng.integers(36, 44))
    thick = int(rng.integers(1, 4))
    gap = ROBOT_DIAMETER_CELLS + int(rng.integers(4, 12))  # cells between the tip and the top wall
    g[:80 - 3 - gap, wall:wall + thick] = 100
    row = rng.uniform(10, 30)
    sx, sy = _xy(wall - rng.uniform(6, 12), row)
    gx, gy = _xy(wall + thick + rng.uniform(6, 12), rng.uniform(10, 30))
    return g, (sx, sy, rng.uniform(-math.pi, math.pi)), (gx, gy, rng.uniform(-math.pi, math.pi)), \
        f"wall {thick} cells, tip gap {gap * RES:.2f} m"


def _deadend(rng: np.random.Generator) -> _Drawn:
    g = _room(6.0, 4.0)
    width = int(rng.integers(6, 11))  # corridor, free cells (0.30-0.50 m)
    mid = 40
    lo, hi = mid - width // 2, mid - width // 2 + width
    x0 = 70  # the corridor runs from x0 to the right wall
    g[3:lo, x0:] = 100
    g[hi:-3, x0:] = 100
    sx, sy = _xy(rng.uniform(108, 112), rng.uniform(lo + 2.5, hi - 3.5))
    gx, gy = _xy(rng.uniform(12, 50), rng.uniform(12, 68))
    yaw = rng.uniform(-0.4, 0.4)  # facing the closed end (+x)
    return g, (sx, sy, yaw), (gx, gy, rng.uniform(-math.pi, math.pi)), \
        f"corridor {width * RES:.2f} m"


def _facing_wall(rng: np.random.Generator) -> _Drawn:
    g = _room(5.0, 4.0)
    wall = int(rng.integers(55, 70))
    g[20:60, wall:wall + 3] = 100  # a free-standing wall segment
    dist = rng.uniform(0.18, 0.26)
    row = rng.uniform(28, 52)
    side = int(rng.integers(0, 2))  # a second wall closing one side: the robot faces a corner
    arm = round(row + (0.25 if side else -0.25) / RES) + (0 if side else -2)
    g[arm:arm + 3, wall - 12:wall] = 100
    sx, sy = wall * RES - dist, (row + 0.5) * RES
    yaw = rng.uniform(-0.25, 0.25)  # facing the wall (+x)
    gx, gy = _xy(rng.uniform(12, wall - 30), rng.uniform(12, 68))
    return g, (sx, sy, yaw), (gx, gy, rng.uniform(-math.pi, math.pi)), f"{dist:.2f} m from the wall"


def _clear_enough(g: np.ndarray, pose: tuple[float, float, float], min_m: float) -> bool:
    rows, cols = np.nonzero(g >= 65)
    d = np.hypot((cols + 0.5) * RES - pose[0], (rows + 0.5) * RES - pose[1])
    return bool(d.min() >= min_m)


def make_scene(family: str, rng: np.random.Generator, door_extra: int = 1,
               robot_radius: float = 0.105) -> NavScene:
    """Draw one scene of a family.

    Parameters
    ----------
    family : str
        One of :data:`FAMILIES`.
    rng : numpy Generator
    door_extra : int
        ``door``: cells wider than the robot's diameter (1..3).
    robot_radius : float
        Metres; start and goal keep ``robot_radius + 0.07`` m from obstacles.

    Returns
    -------
    NavScene
    """
    for _ in range(100):
        if family == "door":
            g, s, t, detail = _door(rng, door_extra)
        elif family == "uturn":
            g, s, t, detail = _uturn(rng)
        elif family == "deadend":
            g, s, t, detail = _deadend(rng)
        elif family == "facing_wall":
            g, s, t, detail = _facing_wall(rng)
        else:
            raise ValueError(f"unknown scene family {family!r}; use one of {', '.join(FAMILIES)}")
        if _clear_enough(g, s, robot_radius + 0.07) and _clear_enough(g, t, robot_radius + 0.07):
            occ = OccupancyMap.from_occupancy_grid(g, RES, (0.0, 0.0, 0.0))
            return NavScene(family, detail, occ, (float(s[0]), float(s[1]), float(s[2])),
                            (float(t[0]), float(t[1]), float(t[2])))
    raise RuntimeError(f"could not draw a {family} scene with clear start and goal")


def hard_scenes(n_per_family: int = 25, seed: int = 0) -> list[NavScene]:
    """The hard benchmark set: ``n_per_family`` scenes of every family (doors: widths cycle 1, 2, 3).

    Parameters
    ----------
    n_per_family : int
    seed : int

    Returns
    -------
    list of NavScene
    """
    rng = np.random.default_rng(seed)
    out = []
    for family in FAMILIES:
        for i in range(n_per_family):
            out.append(make_scene(family, rng, door_extra=1 + i % 3))
    return out
