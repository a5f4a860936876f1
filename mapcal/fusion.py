"""The fused navigation map (thesis eq. 5-21): plan walls and sensor obstacles on one grid.

The calibrated floor plan knows the building (walls, rooms, doors) but not
what moved in since; the sensor map knows what the robot saw (chairs, bins,
boxes) but only where it drove. The fused map, the one to plan on, is

- occupied where the plan draws an obstacle or the sensor saw one,
- free where either knows the cell free and neither sees an obstacle,
- unknown elsewhere.

A plan also draws things that are not obstacles: room names, dimension
lines, light symbols, door arcs. Two rules leave out what the robot can judge
(from the fused map only; ``calibrated_map`` stays the plan as drawn):
:func:`plan_drawings` drops a connected piece of plan "obstacle" no bigger
than ``max_extent_m`` that lies where the sensor map saw free floor and that
no sensor obstacle supports (text, symbols); :func:`seen_clear` drops single
plan obstacle cells the sensor saw free with nothing but free cells within
``CLEAR_RADIUS_M`` (a door's swing arc across a doorway the robot drove
through, furniture moved since). Drawings over unexplored space stay: the
sensor cannot judge them.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from mapcal.gridmap import FREE_GRAY, OCCUPIED_GRAY, UNKNOWN_GRAY

#: Largest plan drawing (bounding-box side, metres) that may be judged "not an obstacle".
MAX_DRAWING_EXTENT_M = 1.0
#: A piece counts as supported when this share of its cells lies near a sensor obstacle.
MIN_SUPPORT = 0.1
#: ... and as lying on seen floor when this share of its cells is free in the sensor map.
MIN_SEEN_FREE = 0.6
#: A plan obstacle cell the sensor saw free with only free cells this close is not there.
CLEAR_RADIUS_M = 0.25


@dataclass(frozen=True)
class FusionSummary:
    """What each source contributed to the fused map (cell counts).

    Attributes
    ----------
    plan_obstacle_cells : int
        Occupied in the fused map because the plan draws an obstacle there.
    sensor_obstacle_cells : int
        Occupied because the sensor map saw an obstacle there.
    both_cells : int
        Occupied in both.
    sensor_only_cells : int
        Obstacles only the sensor saw (furniture, clutter, changes since the plan).
    sensor_free_cells : int
        Cells the plan leaves unknown that the sensor map knows free.
    dropped_pieces, dropped_cells : int
        Plan drawings judged not to be obstacles (:func:`plan_drawings`), and their cells.
    seen_clear_cells : int
        Plan obstacle cells the sensor saw clear all round (:func:`seen_clear`: door
        arcs across doorways the robot drove through, furniture moved since).
    """

    plan_obstacle_cells: int
    sensor_obstacle_cells: int
    both_cells: int
    sensor_only_cells: int
    sensor_free_cells: int
    dropped_pieces: int
    dropped_cells: int
    seen_clear_cells: int = 0


def plan_drawings(plan: np.ndarray, sensor: np.ndarray, resolution: float, *,
                  max_extent_m: float = MAX_DRAWING_EXTENT_M,
                  tolerance_m: float = 0.15) -> tuple[np.ndarray, int]:
    """Plan "obstacle" cells that are drawings (text, symbols), not obstacles.

    Parameters
    ----------
    plan, sensor : ndarray of shape (H, W), uint8
        The calibrated plan and the aligned sensor map on one grid (map_saver
        grays: 0 occupied, 254 free, 205 unknown).
    resolution : float
        Metres per cell.
    max_extent_m : float
        Pieces (8-connected) with a bounding-box side above this stay.
    tolerance_m : float
        A sensor obstacle within this distance supports a plan cell
        (calibration error, wall thickness); at least 2 cells.

    Returns
    -------
    mask : ndarray of shape (H, W), bool
        Cells of the pieces judged drawings.
    pieces : int
        How many pieces.
    """
    occ = (plan == OCCUPIED_GRAY).astype(np.uint8)
    n, comp, stats, _ = cv2.connectedComponentsWithStats(occ, connectivity=8)
    if n <= 1:
        return np.zeros(plan.shape, bool), 0
    reach = max(2, int(np.ceil(tolerance_m / resolution)))
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * reach + 1, 2 * reach + 1))
    near = cv2.dilate((sensor == OCCUPIED_GRAY).astype(np.uint8), kernel) > 0
    flat = comp.reshape(-1)
    cells = np.bincount(flat, minlength=n).astype(float)
    support = np.bincount(flat, weights=near.reshape(-1), minlength=n) / np.maximum(cells, 1)
    seen_free = np.bincount(flat, weights=(sensor == FREE_GRAY).reshape(-1),
                            minlength=n) / np.maximum(cells, 1)
    extent = np.maximum(stats[:, cv2.CC_STAT_WIDTH], stats[:, cv2.CC_STAT_HEIGHT]) * resolution
    drop = (extent <= max_extent_m) & (support < MIN_SUPPORT) & (seen_free >= MIN_SEEN_FREE)
    drop[0] = False   # background
    return drop[comp], int(np.count_nonzero(drop))


def seen_clear(plan: np.ndarray, sensor: np.ndarray, resolution: float, *,
               radius_m: float = CLEAR_RADIUS_M) -> np.ndarray:
    """Plan obstacle cells the sensor map saw free, with only free cells within ``radius_m``.

    A real wall always has a sensor obstacle or unknown space (behind it) that
    close; a door's swing arc drawn across a doorway the robot drove through,
    or furniture moved since the plan was drawn, does not.

    Parameters
    ----------
    plan, sensor : ndarray of shape (H, W), uint8
        Same grid, map_saver grays.
    resolution : float
        Metres per cell.
    radius_m : float
        Radius of the free disc the sensor must have seen around the cell.

    Returns
    -------
    ndarray of shape (H, W), bool
    """
    reach = max(1, int(np.ceil(radius_m / resolution)))
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * reach + 1, 2 * reach + 1))
    clear = cv2.erode((sensor == FREE_GRAY).astype(np.uint8), disc,
                      borderType=cv2.BORDER_CONSTANT, borderValue=0) > 0
    return clear & (plan == OCCUPIED_GRAY)


def fuse_maps(plan: np.ndarray, sensor: np.ndarray, resolution: float, *,
              drop_drawings: bool = True) -> tuple[np.ndarray, FusionSummary]:
    """The fused navigation map of a calibrated plan and the aligned sensor map.

    Parameters
    ----------
    plan, sensor : ndarray of shape (H, W), uint8
        Same grid, map_saver grays (0 / 254 / 205), image row order.
    resolution : float
        Metres per cell.
    drop_drawings : bool
        Leave out plan drawings that are not obstacles (:func:`plan_drawings`).

    Returns
    -------
    fused : ndarray of shape (H, W), uint8
        map_saver grays: occupied where the plan (less its drawings) or the
        sensor has an obstacle, free where either knows free space, else unknown.
    summary : FusionSummary

    Examples
    --------
    >>> plan = np.array([[0, 254, 205]], np.uint8); sensor = np.array([[254, 0, 254]], np.uint8)
    >>> fuse_maps(plan, sensor, 0.05, drop_drawings=False)[0].tolist()
    [[0, 0, 254]]
    """
    if plan.shape != sensor.shape:
        raise ValueError(f"plan {plan.shape} and sensor {sensor.shape} must share one grid")
    plan_occ = plan == OCCUPIED_GRAY
    dropped, pieces = (plan_drawings(plan, sensor, resolution) if drop_drawings
                       else (np.zeros(plan.shape, bool), 0))
    clear = seen_clear(plan, sensor, resolution) & ~dropped if drop_drawings \
        else np.zeros(plan.shape, bool)
    dropped |= clear
    plan_occ &= ~dropped
    sensor_occ = sensor == OCCUPIED_GRAY
    occ = plan_occ | sensor_occ
    plan_free = (plan == FREE_GRAY) | dropped
    free = (plan_free | (sensor == FREE_GRAY)) & ~occ
    fused = np.full(plan.shape, UNKNOWN_GRAY, np.uint8)
    fused[free] = FREE_GRAY
    fused[occ] = OCCUPIED_GRAY
    summary = FusionSummary(
        plan_obstacle_cells=int(plan_occ.sum()), sensor_obstacle_cells=int(sensor_occ.sum()),
        both_cells=int((plan_occ & sensor_occ).sum()),
        sensor_only_cells=int((sensor_occ & ~plan_occ).sum()),
        sensor_free_cells=int(((sensor == FREE_GRAY) & (plan == UNKNOWN_GRAY) & ~occ).sum()),
        dropped_pieces=pieces, dropped_cells=int((dropped & ~clear).sum()),
        seen_clear_cells=int(clear.sum()))
    return fused, summary
