"""Costmap: inflation equals the costmap_2d formula evaluated directly."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mapcal.errors import ParamsError
from mapcal.nav.costmap import InflationParams, build_costmap, compute_cost


def direct_costmap(grid: np.ndarray, res: float, p: InflationParams) -> np.ndarray:
    """Brute force: nearest lethal cell by scanning all of them, then the ROS formula."""
    h, w = grid.shape
    lethal = np.argwhere(grid >= 100)
    out = np.zeros((h, w), dtype=int)
    r_in = p.robot_radius + p.footprint_padding
    for r in range(h):
        for c in range(w):
            v = int(grid[r, c])
            base = 254 if v >= 100 else (255 if v < 0 and p.track_unknown_space else 0)
            cost = 0
            if len(lethal):
                d = min(math.hypot(r - a, c - b) for a, b in lethal)
                if d <= math.ceil(p.inflation_radius / res):
                    if d == 0:
                        cost = 254
                    elif d * res <= r_in:
                        cost = 253
                    else:
                        cost = int(252 * math.exp(-p.cost_scaling_factor * (d * res - r_in)))
            if base == 255:
                keep = cost == 0 if p.inflate_unknown else cost < 253
                out[r, c] = 255 if keep else cost
            else:
                out[r, c] = max(base, cost)
    return out


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), res=st.sampled_from([0.025, 0.05, 0.1]),
       radius=st.floats(0.0, 0.3), inflation=st.floats(0.0, 0.6), k=st.floats(0.5, 20.0),
       unknown=st.booleans(), inflate_unknown=st.booleans())
def test_costmap_matches_direct_formula(seed, res, radius, inflation, k, unknown, inflate_unknown):
    rng = np.random.default_rng(seed)
    grid = np.where(rng.random((14, 17)) < 0.06, 100, 0).astype(np.int8)
    grid[rng.random(grid.shape) < 0.1] = -1
    p = InflationParams(robot_radius=radius, inflation_radius=inflation, cost_scaling_factor=k,
                        track_unknown_space=unknown, inflate_unknown=inflate_unknown)
    cm = build_costmap(grid, res, (0.0, 0.0, 0.0), p)
    np.testing.assert_array_equal(cm.costs.astype(int), direct_costmap(grid, res, p))


def test_compute_cost_values():
    p = InflationParams(robot_radius=0.1, footprint_padding=0.0, cost_scaling_factor=10.0)
    c = compute_cost(np.array([0.0, 1.0, 2.0, 3.0]), 0.05, p)
    assert list(c) == [254, 253, 253, int(252 * math.exp(-10 * 0.05))]


def test_no_lethal_cells_gives_free_map():
    cm = build_costmap(np.zeros((5, 6), np.int8), 0.05, (1.0, 2.0, 0.0))
    assert (cm.costs == 0).all() and cm.origin == (1.0, 2.0, 0.0)


def test_input_not_modified():
    grid = np.zeros((6, 6), np.int8)
    grid[3, 3] = 100
    before = grid.copy()
    build_costmap(grid, 0.05, (0, 0, 0))
    np.testing.assert_array_equal(grid, before)


@pytest.mark.parametrize("field,value", [("robot_radius", -0.1), ("inflation_radius", float("nan")),
                                         ("cost_scaling_factor", "10"), ("lethal_cost_threshold", 0)])
def test_bad_params_name_the_parameter(field, value):
    with pytest.raises(ParamsError, match=field):
        InflationParams(**{field: value})


# ------------------------------------------------------------------ layer switches of --params

def _wall_grid() -> np.ndarray:
    g = np.zeros((30, 30), np.int8)
    g[:, 15] = 100
    g[5:10, 3:8] = -1
    g[20, 3] = 50
    return g


def test_inflation_disabled_leaves_static_costs():
    g = _wall_grid()
    off = build_costmap(g, 0.05, (0, 0, 0), InflationParams(inflation_enabled=False))
    on = build_costmap(g, 0.05, (0, 0, 0), InflationParams())
    assert set(np.unique(off.costs)) == {0, 254, 255}
    assert (on.costs == 253).any() and not (off.costs == 253).any()
    assert np.array_equal(off.costs == 254, g >= 100)


def test_inflate_around_unknown_makes_unknown_a_source():
    g = _wall_grid()
    p = InflationParams(inflate_around_unknown=True)
    cm = build_costmap(g, 0.05, (0, 0, 0), p)
    assert (cm.costs[5:10, 3:8] == 254).all()            # Nav2: the unknown cell gets LETHAL
    assert cm.costs[7, 9] == 253 and cm.costs[12, 5] > 0  # inflated around it
    plain = build_costmap(g, 0.05, (0, 0, 0), InflationParams())
    assert plain.costs[7, 9] < 253 and (plain.costs[5:10, 3:8] == 255).all()


def test_trinary_costmap_false_scales_intermediate_values():
    g = _wall_grid()
    p = InflationParams(trinary_costmap=False, inflation_enabled=False)
    cm = build_costmap(g, 0.05, (0, 0, 0), p)
    assert cm.costs[20, 3] == int(50 / 100 * 254)          # costmap_2d interpretValue
    assert build_costmap(g, 0.05, (0, 0, 0), InflationParams()).costs[20, 3] < 253


def test_footprint_gives_the_inscribed_radius_of_the_costmap():
    burger = ((-0.105, -0.105), (-0.105, 0.105), (0.041, 0.105), (0.041, -0.105))
    p = InflationParams(footprint=burger, footprint_padding=0.01)
    assert p.inscribed_radius == pytest.approx(0.051)
    g = _wall_grid()
    cm = build_costmap(g, 0.01, (0, 0, 0), p)
    # 0.051 m at 0.01 m/cell: cells 1..5 from the wall are inscribed, the 6th is not
    row = cm.costs[0]
    assert (row[10:15] == 253).all() and row[9] < 253
    with pytest.raises(ParamsError, match="footprint"):
        InflationParams(footprint=((0, 0), (1, 1)))


def test_describe_cost_words():
    from mapcal.nav.costmap import describe_cost

    assert describe_cost(255) == "255 (unknown space (no information))"
    assert "inscribed" in describe_cost(253) and "lethal" in describe_cost(254)
    assert describe_cost(0) == "0 (free)" and "inflated" in describe_cost(100)
