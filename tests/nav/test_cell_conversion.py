"""World <-> cell: every nav caller agrees with gridmap's rule at cell boundaries."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from mapcal.gridmap import map_to_cell, map_to_cell_scalar
from mapcal.nav.costmap import Costmap, InflationParams
from mapcal.nav.dwa import LocalGrid, legal_cells, path_fields
from mapcal.nav.route import attach_ends

H, W = 12, 14

resolutions = st.sampled_from([0.05, 0.025, 0.1, 0.03, 0.07, 0.2])
coords = st.floats(-50.0, 50.0, allow_nan=False).map(lambda v: round(v, 3))


def boundary(origin: float, res: float, k: int, nudge: int) -> float:
    """The k-th cell edge from the origin, moved ``nudge`` ulps (-1, 0, +1)."""
    x = origin + k * res
    for _ in range(abs(nudge)):
        x = math.nextafter(x, math.copysign(math.inf, nudge))
    return x


@settings(max_examples=300, deadline=None, derandomize=True)
@given(res=resolutions, x0=coords, y0=coords, k=st.integers(1, W - 2), j=st.integers(1, H - 2),
       nx=st.integers(-1, 1), ny=st.integers(-1, 1))
def test_all_callers_agree_at_cell_boundaries(res, x0, y0, k, j, nx, ny):
    origin = (x0, y0, 0.0)
    x, y = boundary(x0, res, k, nx), boundary(y0, res, j, ny)
    row, col = (int(v) for v in map_to_cell(np.array([x, y]), res, origin))
    assert map_to_cell_scalar(x, y, res, origin) == (row, col)
    costs = np.full((H, W), 254, np.uint8)
    costs[row, col] = 0
    cm = Costmap(costs=costs, distance=np.zeros((H, W), np.float32), resolution=res, origin=origin,
                 params=InflationParams())
    assert tuple(int(v) for v in cm.cell_of(np.array([x, y]))) == (row, col)
    # the DWA's obstacle look-up: legal exactly in the one free cell
    grid = LocalGrid(costs, res, origin)
    assert bool(legal_cells(np.array([[x, y]]), grid)[0])
    # the DWA's plan fields mark the cell holding the plan point
    index, _ = path_fields((H, W), np.array([[x, y], [x, y]]), res, origin)
    assert index[row, col] in (0, 1)
    # route keeps the exact end position when it is in the planned cell
    out = attach_ends(np.zeros((2, 2)), (x, y, math.nan), (x, y, math.nan), (row, col), (row, col), cm)
    np.testing.assert_array_equal(out, [[x, y], [x, y]])
