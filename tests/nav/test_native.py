"""The C extension's kernels against the numba kernels and SciPy's exact Dijkstra.

Both engines run the same steps in the same floating-point order, so the
fields and costmaps must be identical, not merely close. Skips when the
extension is not built (an install without a C compiler).
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mapcal.nav import costmap as costmap_module
from mapcal.nav.bucket_field import bucket_potential, pad_costs, traversal_lut
from mapcal.nav.costmap import InflationParams, inflate
from mapcal.nav.dijkstra import NavfnParams, navfn_potential, traversal_costs
from mapcal.nav.jit import kernel_engine, native_kernels

pytestmark = pytest.mark.skipif(native_kernels() is None,
                                reason="the C extension mapcal.nav._native is not built")


def _random_static(seed: int, h: int, w: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    static = np.zeros((h, w), dtype=np.uint8)
    static[rng.random((h, w)) < 0.06] = 254
    static[rng.random((h, w)) < 0.04] = 255
    return static


@given(st.integers(0, 2**32 - 1), st.integers(3, 60), st.integers(3, 60), st.booleans(),
       st.integers(1, 200), st.floats(0.0, 10.0))
@settings(max_examples=40, deadline=None, derandomize=True)
def test_native_field_equals_numba_and_exact_dijkstra(seed: int, h: int, w: int, early: bool,
                                                      neutral: int, factor: float) -> None:
    params = NavfnParams(neutral_cost=float(neutral), cost_factor=factor)
    costs = inflate(_random_static(seed, h, w), 0.05, InflationParams(inflation_radius=0.2)).costs
    padded, lut = pad_costs(costs), traversal_lut(params)
    free = np.argwhere(np.isfinite(lut[costs]))
    if len(free) < 2:
        return
    rng = np.random.default_rng(seed)
    goal, start = (tuple(int(x) for x in free[i]) for i in rng.integers(len(free), size=2))
    stop = start if early else None
    native = bucket_potential(padded, lut, goal, stop, engine="native")
    numba = bucket_potential(padded, lut, goal, stop, engine="numba")
    np.testing.assert_array_equal(native, numba)
    if not early:
        exact = navfn_potential(traversal_costs(costs, params), goal)
        np.testing.assert_allclose(native[1:-1, 1:-1], exact, rtol=1e-12)


@given(st.integers(0, 2**32 - 1), st.integers(3, 60), st.integers(3, 60), st.integers(1, 200),
       st.floats(0.0, 10.0))
@settings(max_examples=40, deadline=None, derandomize=True)
def test_native_astar_field_equals_numba(seed: int, h: int, w: int, neutral: int,
                                         factor: float) -> None:
    from mapcal.nav.astar_field import astar_potential

    params = NavfnParams(neutral_cost=float(neutral), cost_factor=factor)
    costs = inflate(_random_static(seed, h, w), 0.05, InflationParams(inflation_radius=0.2)).costs
    padded, lut = pad_costs(costs), traversal_lut(params)
    free = np.argwhere(np.isfinite(lut[costs]))
    if len(free) < 2:
        return
    rng = np.random.default_rng(seed)
    goal, start = (tuple(int(x) for x in free[i]) for i in rng.integers(len(free), size=2))
    native = astar_potential(padded, lut, goal, start, engine="native")
    numba = astar_potential(padded, lut, goal, start, engine="numba")
    np.testing.assert_array_equal(native, numba)


def test_native_astar_refuses_wrong_buffers() -> None:
    kernels = native_kernels()
    c = np.zeros(25, dtype=np.uint8)
    with pytest.raises(ValueError, match="lut"):
        kernels.astar(c, np.zeros(10), 5, np.zeros(25), np.zeros(25, np.uint8), 12, 6, 1.0, 8)
    with pytest.raises(ValueError, match="bad sizes"):  # a source on the padding
        kernels.astar(c, np.zeros(256), 5, np.zeros(25), np.zeros(25, np.uint8), 2, 6, 1.0, 8)


def test_native_kernels_refuse_a_grid_without_an_impassable_ring() -> None:
    # the kernels step to every neighbour without bounds checks: a passable cell on the
    # outer ring would let them read and write outside the buffers (a crash, not an error)
    kernels = native_kernels()
    lut = traversal_lut(NavfnParams())
    c = np.zeros(64, dtype=np.uint8)   # 8 x 8, all free: the ring too
    with pytest.raises(ValueError, match="outer ring"):
        kernels.dial(c, lut, 8, np.full(64, np.inf), np.zeros(64, np.uint8), 27, -1, 1.0, 4, 8)
    with pytest.raises(ValueError, match="outer ring"):
        kernels.astar(c, lut, 8, np.full(64, np.inf), np.zeros(64, np.uint8), 27, 45, 0.5, 8)
    with pytest.raises(ValueError, match="outer ring"):
        kernels.descend(np.zeros(64), c, lut, 8, 27)
    with pytest.raises(ValueError, match="bad sizes"):   # a start on the left column
        kernels.descend(np.zeros(64), pad_costs(np.zeros((6, 6), np.uint8)).reshape(-1), lut, 8,
                        16)


def test_native_buckets_grow_on_a_wide_open_map() -> None:
    """A 600^2 empty map: wavefronts of thousands of cells outgrow the first bucket capacity."""
    costs = np.zeros((600, 600), dtype=np.uint8)
    lut = traversal_lut(NavfnParams())
    native = bucket_potential(pad_costs(costs), lut, (300, 300), engine="native")
    numba = bucket_potential(pad_costs(costs), lut, (300, 300), engine="numba")
    np.testing.assert_array_equal(native, numba)


@pytest.mark.parametrize("inflate_unknown", [False, True])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_native_inflation_pass_equals_numba(seed: int, inflate_unknown: bool) -> None:
    import cv2

    static = _random_static(seed, 80, 97)
    dt = cv2.distanceTransform((static != 254).view(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    lut = np.random.default_rng(seed).integers(0, 254, 40).astype(np.uint8)
    outs = []
    for merge in (costmap_module._merge_inflation, native_kernels().merge_inflation):
        merged = np.empty(static.size, dtype=np.uint8)
        distance = np.empty(static.size, dtype=np.float32)
        merge(static.reshape(-1), dt.reshape(-1), lut, inflate_unknown, merged, distance)
        outs.append((merged, distance))
    np.testing.assert_array_equal(outs[0][0], outs[1][0])
    np.testing.assert_array_equal(outs[0][1], outs[1][1])


def test_native_kernel_refuses_wrong_buffers() -> None:
    kernels = native_kernels()
    c = np.zeros(25, dtype=np.uint8)
    with pytest.raises(ValueError, match="lut"):
        kernels.dial(c, np.zeros(10), 5, np.zeros(25), np.zeros(25, np.uint8), 12, -1, 1.0, 4, 8)
    with pytest.raises(ValueError, match="dist"):
        kernels.dial(c, np.zeros(256), 5, np.zeros(24), np.zeros(25, np.uint8), 12, -1, 1.0, 4, 8)


def test_engine_names_are_checked() -> None:
    with pytest.raises(ValueError, match="unknown kernel engine"):
        kernel_engine("fortran")
    assert kernel_engine() == "native"


def test_a_fresh_route_loads_no_numba(tmp_path, office_map) -> None:
    """With the extension, `mapcal route` plans without importing numba (no JIT start-up)."""
    from mapcal.gridmap import save_map

    save_map(office_map, tmp_path / "map.yaml")
    script = textwrap.dedent(f"""
        import sys
        from mapcal.cli import main
        code = main(["route", "--map", {str(tmp_path / 'map.yaml')!r}, "--from", "0,-1",
                     "--to", "3.5,-1", "--json"])
        print("numba" in sys.modules, code, file=sys.stderr)
    """)
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         cwd=tmp_path)
    assert run.stderr.split()[-2:] == ["False", "0"], run.stderr


@given(st.integers(0, 2**32 - 1), st.integers(3, 50), st.integers(3, 50))
@settings(max_examples=40, deadline=None, derandomize=True)
def test_native_descent_equals_python_and_numba(seed: int, h: int, w: int) -> None:
    from mapcal.nav.bucket_field import descend_padded

    costs = inflate(_random_static(seed, h, w), 0.05, InflationParams(inflation_radius=0.2)).costs
    padded, lut = pad_costs(costs), traversal_lut(NavfnParams())
    free = np.argwhere(np.isfinite(lut[costs]))
    if len(free) < 2:
        return
    rng = np.random.default_rng(seed)
    goal, start = (tuple(int(x) for x in free[i]) for i in rng.integers(len(free), size=2))
    pot = bucket_potential(padded, lut, goal)
    if not np.isfinite(pot[start[0] + 1, start[1] + 1]):
        return
    native = descend_padded(pot, padded, lut, start)  # default: the C extension
    python = descend_padded(pot, padded, lut, start, use_kernel=False)
    numba = descend_padded(pot, padded, lut, start, use_kernel=True)
    np.testing.assert_array_equal(native, python)
    np.testing.assert_array_equal(native, numba)
    assert tuple(native[-1]) == goal


def test_native_descent_reports_a_stall() -> None:
    """A potential that is not a distance field (a local minimum) stalls, as the kernel says."""
    from mapcal.nav.bucket_field import descend_padded

    costs = np.zeros((5, 5), dtype=np.uint8)
    pot = np.full((7, 7), 10.0)
    pot[3, 3] = 5.0  # a pit that is not the goal (0)
    pot[1, 1] = 0.0
    with pytest.raises(ValueError, match="stalled"):
        descend_padded(pot, pad_costs(costs), traversal_lut(NavfnParams()), (2, 2))
