"""Compiled bucket-queue Dijkstra: the same field as SciPy's exact Dijkstra, paths within 1 %."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mapcal.nav import bucket_field
from mapcal.nav.bucket_field import bucket_potential, descend_padded, pad_costs, traversal_lut
from mapcal.nav.costmap import build_costmap
from mapcal.nav.dijkstra import NavfnParams, descend, navfn_potential, path_cost, traversal_costs
from mapcal.nav.jit import native_kernels


def random_costs(seed: int, shape: tuple[int, int] = (40, 50), density: float = 0.25) -> np.ndarray:
    rng = np.random.default_rng(seed)
    grid = np.where(rng.random(shape) < density, 100, 0).astype(np.int8)
    grid[rng.random(shape) < 0.05] = -1
    return build_costmap(grid, 0.05, (0, 0, 0)).costs


def office_costs(seed: int, n: int = 120) -> np.ndarray:
    """Rooms of 40 cells with 8-cell doors, random boxes, outer walls (0.05 m cells)."""
    rng = np.random.default_rng(seed)
    g = np.zeros((n, n), np.int8)
    for k in range(0, n, 40):
        g[k:k + 2, :] = 100
        g[:, k:k + 2] = 100
    for k in range(0, n, 40):
        for j in range(20, n, 40):
            g[k:k + 2, j - 4:j + 4] = 0
            g[j - 4:j + 4, k:k + 2] = 0
    boxes = rng.random((n // 6, n // 6)) < 0.12
    g[np.kron(boxes, np.ones((6, 6), bool))[:n, :n]] = 100
    g[:, [0, -1]] = 100
    g[[0, -1], :] = 100
    return build_costmap(g, 0.05, (0, 0, 0)).costs


def pick(costs: np.ndarray, params: NavfnParams, rng: np.random.Generator, k: int = 2) -> list:
    free = np.argwhere(np.isfinite(traversal_costs(costs, params)))
    return [tuple(int(v) for v in free[rng.integers(len(free))]) for _ in range(k)] if len(free) else []


PARAMS = [NavfnParams(), NavfnParams(cost_factor=3.0, neutral_cost=1.0),
          NavfnParams(allow_unknown=False)]


@settings(max_examples=30, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**31 - 1), density=st.floats(0.0, 0.35), which=st.integers(0, 2))
def test_field_equals_exact_dijkstra_on_random_grids(seed, density, which):
    params = PARAMS[which]
    costs = random_costs(seed, density=density)
    ends = pick(costs, params, np.random.default_rng(seed))
    if not ends:
        return
    goal, start = ends
    trav = traversal_costs(costs, params)
    exact = navfn_potential(trav, goal)
    padded, lut = pad_costs(costs), traversal_lut(params)
    pot = bucket_potential(padded, lut, goal)[1:-1, 1:-1]
    np.testing.assert_array_equal(np.isfinite(pot), np.isfinite(exact))
    fin = np.isfinite(exact)
    np.testing.assert_allclose(pot[fin], exact[fin], rtol=1e-12, atol=1e-9)
    if math.isfinite(exact[start]):  # early stop at the start: its path is still optimal
        early = bucket_potential(padded, lut, goal, stop_rc=start)
        cells = descend_padded(early, padded, lut, start)
        assert tuple(cells[0]) == start and tuple(cells[-1]) == goal
        assert len(cells) == 1 or np.abs(np.diff(cells, axis=0)).max() <= 1
        assert path_cost(trav, cells) <= exact[start] * 1.01
        assert path_cost(trav, cells) == pytest.approx(exact[start], rel=1e-9)


@settings(max_examples=8, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**31 - 1))
def test_paths_on_office_grids_cost_what_exact_dijkstra_says(seed):
    costs = office_costs(seed)
    params = NavfnParams()
    rng = np.random.default_rng(seed)
    trav = traversal_costs(costs, params)
    padded, lut = pad_costs(costs), traversal_lut(params)
    for _ in range(3):
        goal, start = pick(costs, params, rng)
        exact = navfn_potential(trav, goal)
        if not math.isfinite(exact[start]):
            continue
        cells = descend_padded(bucket_potential(padded, lut, goal, stop_rc=start), padded, lut, start)
        assert abs(path_cost(trav, cells) - exact[start]) <= 0.01 * exact[start]
        # the Python descent on the exact field takes the same cells
        np.testing.assert_array_equal(cells, descend(exact, trav, start))


def test_growing_buckets_gives_the_same_field(monkeypatch):
    costs = office_costs(3)
    params = NavfnParams()
    padded, lut = pad_costs(costs), traversal_lut(params)
    goal = pick(costs, params, np.random.default_rng(0), 1)[0]
    ref = bucket_potential(padded, lut, goal)
    monkeypatch.setattr(bucket_field, "_FIRST_CAPACITY", 16)
    np.testing.assert_array_equal(bucket_potential(padded, lut, goal), ref)


def test_lut_matches_traversal_costs():
    costs = np.arange(256, dtype=np.uint8).reshape(16, 16)
    for params in PARAMS:
        np.testing.assert_array_equal(traversal_lut(params)[costs], traversal_costs(costs, params))


def test_impassable_goal_is_refused():
    costs = np.full((5, 5), 254, np.uint8)
    with pytest.raises(ValueError, match="impassable"):
        bucket_potential(pad_costs(costs), traversal_lut(NavfnParams()), (2, 2))


def test_kernels_compile_without_a_writable_cache(monkeypatch):
    """No cache folder can be written (read-only install and home): compile per process, still work."""
    import numba
    import numba.core.caching as caching

    from mapcal.nav.jit import compiled

    monkeypatch.setattr(caching.CacheImpl, "_locator_classes", [])

    def twice(x):
        return 2 * x

    with pytest.raises(RuntimeError, match="no locator"):  # what numba itself does then
        numba.njit(cache=True)(twice)
    kernel = compiled(twice)
    assert kernel(21) == 42


@settings(max_examples=15, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**31 - 1), density=st.floats(0.0, 0.3))
def test_python_descent_takes_the_kernels_cells(seed, density):
    """The numba-free descent (cache hits in a fresh process) is the kernel's, step for step."""
    costs = random_costs(seed, density=density)
    params = NavfnParams()
    ends = pick(costs, params, np.random.default_rng(seed))
    if not ends:
        return
    goal, start = ends
    padded, lut = pad_costs(costs), traversal_lut(params)
    pot = bucket_potential(padded, lut, goal)
    if not math.isfinite(pot[start[0] + 1, start[1] + 1]):
        return
    kernel = descend_padded(pot, padded, lut, start, use_kernel=True)
    plain = descend_padded(pot, padded, lut, start, use_kernel=False)
    np.testing.assert_array_equal(plain, kernel)
    broken = pot.copy()  # a field that is not exact: both stall (or detour) alike
    broken[tuple(np.array(kernel[len(kernel) // 2]) + 1)] += 1e6

    def outcome(use_kernel: bool) -> str:
        try:
            return repr(descend_padded(broken, padded, lut, start, use_kernel=use_kernel).tolist())
        except ValueError as exc:
            return str(exc)

    assert outcome(False) == outcome(True)


@pytest.mark.parametrize("engine", ["numba"] + (["native"] if native_kernels() is not None else []))
def test_searches_refuse_grids_and_cells_they_could_overrun(engine):
    # an unpadded grid (passable outer ring) or a cell off the grid would send the kernels
    # outside their arrays: every entry point refuses them with ValueError
    from mapcal.nav.astar_field import astar_potential

    lut = traversal_lut(NavfnParams())
    bare = np.zeros((30, 30), np.uint8)
    padded = pad_costs(bare)
    with pytest.raises(ValueError, match="outer ring"):
        bucket_potential(bare, lut, (5, 5), engine=engine)
    with pytest.raises(ValueError, match="outer ring"):
        astar_potential(bare, lut, (5, 5), (9, 9), engine=engine)
    with pytest.raises(ValueError, match="outside"):
        bucket_potential(padded, lut, (30, 5), engine=engine)
    with pytest.raises(ValueError, match="outside"):
        astar_potential(padded, lut, (5, 5), (-1, 9), engine=engine)
    with pytest.raises(ValueError, match="outside"):
        bucket_potential(padded, lut, (5, 5), stop_rc=(5, 31), engine=engine)
    with pytest.raises(ValueError, match="256 entries"):
        bucket_potential(padded, np.array([1.0, np.inf]), (5, 5), engine=engine)
    with pytest.raises(ValueError, match="256 entries"):
        astar_potential(padded, lut[:10], (5, 5), (9, 9), engine=engine)
    pot = bucket_potential(padded, lut, (5, 5), engine=engine)
    with pytest.raises(ValueError, match="outer ring"):
        descend_padded(pot, np.zeros_like(padded), lut, (9, 9))
    with pytest.raises(ValueError, match="outside"):
        descend_padded(pot, padded, lut, (9, 30))
    with pytest.raises(ValueError, match="256 entries"):
        descend_padded(pot, padded, lut[:2], (9, 9), use_kernel=True)
