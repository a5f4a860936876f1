"""Compiled A*: the exact least cost (SciPy's Dijkstra), optimal traced paths, fewer cells than Dijkstra."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mapcal.nav import astar_field
from mapcal.nav.astar_field import astar_potential
from mapcal.nav.bucket_field import bucket_potential, descend_padded, pad_costs, traversal_lut
from mapcal.nav.costmap import build_costmap
from mapcal.nav.dijkstra import NavfnParams, astar, navfn_potential, path_cost, traversal_costs
from mapcal.nav.jit import native_kernels

from .test_bucket_field import PARAMS, office_costs, pick, random_costs

ENGINES = ["numba"] + (["native"] if native_kernels() is not None else [])


@settings(max_examples=30, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**31 - 1), density=st.floats(0.0, 0.35), which=st.integers(0, 2))
def test_cost_and_path_are_exact_dijkstras_on_random_grids(seed, density, which):
    params = PARAMS[which]
    costs = random_costs(seed, density=density)
    ends = pick(costs, params, np.random.default_rng(seed))
    if not ends:
        return
    goal, start = ends
    trav = traversal_costs(costs, params)
    exact = navfn_potential(trav, goal)[start]  # the oracle: SciPy's Dijkstra, whole field
    padded, lut = pad_costs(costs), traversal_lut(params)
    for engine in ENGINES:
        pot = astar_potential(padded, lut, goal, start, engine=engine)
        cost = pot[start[0] + 1, start[1] + 1]
        if not math.isfinite(exact):
            assert cost == math.inf
            continue
        assert cost == pytest.approx(exact, rel=1e-12)
        cells = descend_padded(pot, padded, lut, start)
        assert tuple(cells[0]) == start and tuple(cells[-1]) == goal
        assert len(cells) == 1 or np.abs(np.diff(cells, axis=0)).max() <= 1
        assert np.isfinite(trav[cells[:, 0], cells[:, 1]]).all()
        assert path_cost(trav, cells) == pytest.approx(exact, rel=1e-9)


@settings(max_examples=8, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**31 - 1))
def test_office_grids_agree_with_the_scipy_reference_astar(seed):
    costs = office_costs(seed)
    params = NavfnParams()
    rng = np.random.default_rng(seed)
    trav = traversal_costs(costs, params)
    padded, lut = pad_costs(costs), traversal_lut(params)
    for _ in range(3):
        goal, start = pick(costs, params, rng)
        ref, _ = astar(trav, start, goal, params.neutral_cost)
        cost = astar_potential(padded, lut, goal, start)[start[0] + 1, start[1] + 1]
        assert cost == pytest.approx(ref, rel=1e-12) if math.isfinite(ref) else cost == math.inf


def test_empty_map_costs_the_octile_distance():
    """No obstacles: every cell costs neutral_cost, so the least cost is the octile distance (x 50)."""
    costs = np.zeros((300, 400), np.uint8)
    padded, lut = pad_costs(costs), traversal_lut(NavfnParams())
    goal, start = (20, 30), (280, 370)
    dr, dc = abs(goal[0] - start[0]), abs(goal[1] - start[1])
    octile = 50.0 * (max(dr, dc) - min(dr, dc) + math.sqrt(2.0) * min(dr, dc))
    for engine in ENGINES:
        pot = astar_potential(padded, lut, goal, start, engine=engine)
        assert pot[start[0] + 1, start[1] + 1] == pytest.approx(octile, rel=1e-12)


def test_searches_fewer_cells_than_dijkstra_towards_a_near_start():
    """A* labels a narrow band towards the start; Dijkstra stopped at the start labels a whole disc."""
    costs = build_costmap(np.zeros((200, 200), np.int8), 0.05, (0, 0, 0)).costs
    padded, lut = pad_costs(costs), traversal_lut(NavfnParams())
    goal, start = (100, 90), (100, 110)
    a = astar_potential(padded, lut, goal, start)
    d = bucket_potential(padded, lut, goal, stop_rc=start)
    assert a[101, 111] == pytest.approx(d[101, 111], rel=1e-12)
    assert np.isfinite(a).sum() < 0.5 * np.isfinite(d).sum()


def test_heap_growth_gives_the_same_field(monkeypatch):
    costs = office_costs(3)
    params = NavfnParams()
    padded, lut = pad_costs(costs), traversal_lut(params)
    goal, start = pick(costs, params, np.random.default_rng(0))
    ref = {e: astar_potential(padded, lut, goal, start, engine=e) for e in ENGINES}
    monkeypatch.setattr(astar_field, "_FIRST_HEAP", 2)
    for engine in ENGINES:
        np.testing.assert_array_equal(astar_potential(padded, lut, goal, start, engine=engine),
                                      ref[engine])
    np.testing.assert_array_equal(ref[ENGINES[0]], ref[ENGINES[-1]])


def test_impassable_goal_is_refused():
    costs = np.zeros((5, 5), np.uint8)
    costs[2, 2] = 254
    with pytest.raises(ValueError, match="impassable"):
        astar_potential(pad_costs(costs), traversal_lut(NavfnParams()), (2, 2), (0, 0))
