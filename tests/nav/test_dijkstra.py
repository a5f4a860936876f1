"""Global planner: exact against scipy's Dijkstra on an independently built graph; A*; descent."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from mapcal.nav.costmap import build_costmap
from mapcal.nav.dijkstra import NavfnParams, astar, descend, navfn_potential, path_cost, traversal_costs


def reference_graph(trav: np.ndarray):
    """8-connected graph built cell by cell (independent of the vectorised builder)."""
    h, w = trav.shape
    rows, cols, vals = [], [], []
    for r in range(h):
        for c in range(w):
            if not math.isfinite(trav[r, c]):
                continue
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    if (dr, dc) == (0, 0):
                        continue
                    rr, cc = r + dr, c + dc
                    if not (0 <= rr < h and 0 <= cc < w) or not math.isfinite(trav[rr, cc]):
                        continue
                    if dr and dc and not (math.isfinite(trav[r + dr, c]) and math.isfinite(trav[r, c + dc])):
                        continue
                    rows.append(r * w + c)
                    cols.append(rr * w + cc)
                    vals.append(math.hypot(dr, dc) * (trav[r, c] + trav[rr, cc]) / 2)
    return coo_matrix((vals, (rows, cols)), shape=(h * w, h * w)).tocsr()


def random_trav(seed: int, shape=(13, 16), density=0.25):
    rng = np.random.default_rng(seed)
    grid = np.where(rng.random(shape) < density, 100, 0).astype(np.int8)
    grid[rng.random(shape) < 0.05] = -1
    cm = build_costmap(grid, 0.1, (0, 0, 0))
    return traversal_costs(cm.costs, NavfnParams()), rng


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), density=st.floats(0.0, 0.35))
def test_potential_equals_scipy_dijkstra(seed, density):
    trav, rng = random_trav(seed, density=density)
    free = np.argwhere(np.isfinite(trav))
    if len(free) == 0:
        return
    goal = tuple(int(v) for v in free[rng.integers(len(free))])
    pot = navfn_potential(trav, goal)
    ref = dijkstra(reference_graph(trav), directed=True, indices=goal[0] * trav.shape[1] + goal[1])
    ref = ref.reshape(trav.shape)
    np.testing.assert_array_equal(np.isfinite(pot), np.isfinite(ref))
    fin = np.isfinite(ref)
    np.testing.assert_allclose(pot[fin], ref[fin], rtol=1e-12, atol=1e-9)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_astar_and_descent_cost_equal_dijkstra(seed):
    trav, rng = random_trav(seed, shape=(20, 24), density=0.15)
    free = np.argwhere(np.isfinite(trav))
    if len(free) < 2:
        return
    i, j = rng.choice(len(free), 2, replace=False)
    s, g = tuple(int(v) for v in free[i]), tuple(int(v) for v in free[j])
    pot = navfn_potential(trav, g)
    cost, cells = astar(trav, s, g, NavfnParams().neutral_cost)
    if not math.isfinite(pot[s]):
        assert math.isinf(cost) and len(cells) == 0
        return
    assert cost == pytest.approx(pot[s], rel=1e-9)
    down = descend(pot, trav, s)
    for path in (cells, down):
        assert tuple(path[0]) == s and tuple(path[-1]) == g
        assert np.isfinite(trav[path[:, 0], path[:, 1]]).all()  # never lethal / inscribed
        assert (np.abs(np.diff(path, axis=0)).max(axis=1) == 1).all()  # 8-neighbour steps
        assert path_cost(trav, path) == pytest.approx(pot[s], rel=1e-9)


def test_traversal_cost_mapping():
    costs = np.array([[0, 100, 252, 253, 254, 255]], dtype=np.uint8)
    t = traversal_costs(costs, NavfnParams())
    assert t[0, :3].tolist() == pytest.approx([50.0, 130.0, 50 + 0.8 * 252])
    assert math.isinf(t[0, 3]) and math.isinf(t[0, 4]) and t[0, 5] == 253.0
    assert math.isinf(traversal_costs(costs, NavfnParams(allow_unknown=False))[0, 5])


def test_no_corner_cutting_between_diagonal_obstacles():
    inf = math.inf
    trav = np.array([[50, inf], [inf, 50]])
    pot = navfn_potential(trav, (0, 0))
    assert math.isinf(pot[1, 1])


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), margin=st.integers(0, 6))
def test_windowed_astar_is_exact_when_the_path_must_leave_the_window(seed, margin):
    rng = np.random.default_rng(seed)
    grid = np.zeros((30, 40), np.int8)
    grid[5:25, 20] = 100  # a wall between start and goal: the way round leaves a tight window
    grid[rng.random(grid.shape) < 0.05] = 100
    cm = build_costmap(grid, 0.05, (0, 0, 0))
    trav = traversal_costs(cm.costs, NavfnParams())
    s, g = (15, 10), (15, 30)
    if not (np.isfinite(trav[s]) and np.isfinite(trav[g])):
        return
    pot = navfn_potential(trav, g)
    cost, cells = astar(trav, s, g, NavfnParams().neutral_cost, margin=margin)
    if math.isfinite(pot[s]):
        assert cost == pytest.approx(pot[s], rel=1e-9)
        assert path_cost(trav, cells) == pytest.approx(cost, rel=1e-12)
    else:
        assert math.isinf(cost)
