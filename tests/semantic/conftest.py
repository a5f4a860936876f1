"""A small synthetic office for the semantic tests: a corridor, three rooms, a desk.

Grid 120 x 200 cells at 0.05 m (6 m x 10 m), origin (-1, -0.5): OccupancyGrid
order, row 0 = bottom. Corridor below y = 2.0 m; three rooms above a wall with
one door each; room 1 holds a desk on which label D49 is drawn; a closed
store room (no door) sits in room 3's corner.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mapcal.gridmap import OccupancyMap, save_map
from mapcal.semantic.labels import Label, save_labels

RES = 0.05
ORIGIN = (-1.0, -0.5, 0.0)


def office_grid() -> np.ndarray:
    """OccupancyGrid values (0 free, 100 wall, -1 unknown), row 0 = bottom."""
    g = np.zeros((120, 200), dtype=np.int8)
    g[:2, :] = g[-2:, :] = 100
    g[:, :2] = g[:, -2:] = 100
    g[50:52, :] = 100                      # wall between corridor and rooms (y = 2.0..2.1 m)
    g[52:, 70:72] = 100                    # room 1 | room 2
    g[52:, 140:142] = 100                  # room 2 | room 3
    for c0 in (25, 95, 165):               # one door per room, 0.9 m wide
        g[50:52, c0:c0 + 18] = 0
    g[95:118, 2:25] = 100                  # desk in room 1 (x -0.9..0.25, y 4.25..5.4)
    g[90:118, 180:198] = 100               # closed store room walls ...
    g[92:116, 182:196] = 0                 # ... with a free inside nobody can reach
    g[2:20, 150:198] = -1                  # an unexplored corner of the corridor
    return g


@pytest.fixture()
def office_map() -> OccupancyMap:
    """The synthetic office as an OccupancyMap."""
    return OccupancyMap.from_occupancy_grid(office_grid(), RES, ORIGIN)


OFFICE_LABELS = (
    Label("D49", "Johnny's cubicle", -0.35, 4.8, 1.5707963267948966, ("johnny",)),   # on the desk
    Label("D50", "Frederick's cubicle", 3.0, 4.0, 0.0, ("frederick", "fred")),
    Label("B01", "Test bench", 7.0, 3.5, None, ("bench",)),
    Label("C00", "Corridor start", 0.0, 1.0, 0.0, ()),
)


@pytest.fixture()
def office_labels() -> list[Label]:
    """Labels of the office (D49 drawn on the desk)."""
    return list(OFFICE_LABELS)


@pytest.fixture()
def office_files(tmp_path: Path, office_map: OccupancyMap, office_labels: list[Label]) -> dict[str, Path]:
    """map.yaml + map.pgm + labels.yaml of the office in ``tmp_path/in``."""
    d = tmp_path / "in"
    d.mkdir()
    yaml_path = save_map(office_map, d / "map.yaml")
    labels_path = save_labels(office_labels, d / "labels.yaml")
    return {"map": yaml_path, "labels": labels_path, "dir": d}
