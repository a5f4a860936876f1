"""Synthetic maps for the navigation tests (no shared data needed)."""

from __future__ import annotations

import numpy as np
import pytest

from mapcal.gridmap import OccupancyMap, save_map


def office_grid() -> np.ndarray:
    """6 m x 4 m at 0.05 m (80 rows x 120 cols, row 0 = bottom).

    Two rooms joined by a 0.75 m door (wall at col 60, door rows 30..44); a
    closed box (rows 55..70, cols 10..25) whose inside is enclosed; a pocket in
    the top right (rows 52..78, cols 97..118) reachable only through a 0.2 m
    gap, narrower than the robot.
    """
    g = np.zeros((80, 120), np.int8)
    g[[0, -1], :] = 100
    g[:, [0, -1]] = 100
    g[:, 60] = 100
    g[30:45, 60] = 0
    g[55, 10:26] = g[70, 10:26] = 100
    g[55:71, 10] = g[55:71, 25] = 100
    g[50, 95:] = 100
    g[50:, 95] = 100
    g[62:66, 95] = 0
    return g


def staircase_room(unknown_inside: bool) -> OccupancyMap:
    """4 m x 4 m at 0.05 m: a diamond room whose walls are one-cell diagonal staircases.

    The wall cells touch only at their corners, so an 8-connected labelling leaks through
    them, but no planner move does (a diagonal step needs both side cells open): the inside
    is closed off for any robot. ``unknown_inside`` leaves the inside unmapped (-1), as the
    shelf interiors of the Nav2 warehouse map.
    """
    g = np.zeros((80, 80), np.int8)
    g[[0, -1], :] = g[:, [0, -1]] = 100
    rr, cc = np.mgrid[0:80, 0:80]
    ring = np.abs(rr - 40) + np.abs(cc - 40)
    if unknown_inside:
        g[ring < 14] = -1
    g[ring == 14] = 100
    return OccupancyMap.from_occupancy_grid(g, 0.05, (0.0, 0.0, 0.0))


@pytest.fixture()
def point_robot():
    """NavParams of a robot of zero radius without inflation: plans on the static layer alone."""
    from mapcal.nav.costmap import InflationParams
    from mapcal.nav.ros_params import NavParams

    return NavParams(costmap=InflationParams(robot_radius=0.0, footprint_padding=0.0,
                                             inflation_enabled=False))


@pytest.fixture()
def office_grid_array() -> np.ndarray:
    """A fresh copy of :func:`office_grid`."""
    return office_grid()


@pytest.fixture()
def office_map() -> OccupancyMap:
    return OccupancyMap.from_occupancy_grid(office_grid(), 0.05, (-1.0, -2.0, 0.0))


@pytest.fixture()
def office_files(tmp_path, office_map):
    """map.yaml + labels.yaml in tmp_path/in."""
    d = tmp_path / "in"
    d.mkdir()
    save_map(office_map, d / "map.yaml")
    # cell (row, col) centre: x = -1 + (col + .5) * .05, y = -2 + (row + .5) * .05
    (d / "labels.yaml").write_text(
        "frame: map\n"
        "labels:\n"
        "  - {id: B01, name: Test bench, pose: [0.0, -1.0, 0.0]}\n"
        "  - {id: D49, name: \"Johnny's cubicle\", pose: [3.5, -1.0, 1.5708], aliases: [johnny]}\n"
        "  - {id: D50, name: \"Frederick's cubicle\", pose: [0.9, 1.1]}\n"
        "  - {id: BOX, name: Closed box, pose: [-0.1, 1.1]}\n"
        "  - {id: POCKET, name: Pocket, pose: [4.3, 1.3]}\n")
    return d
