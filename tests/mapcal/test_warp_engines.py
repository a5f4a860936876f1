"""The keep wall rule's two engines give the same image; ``auto`` loads numba only where it pays.

``warp_map(engine="numpy")`` (the method's rule, then the numpy scatter of
mapcal.warp.walls) and ``warp_map(engine="compiled")`` (the numba kernels of
mapcal.warp.keep) run on the same random plans, both warps, shrinking
strongly, mildly and enlarging, with any rotation, shear and thresholds; the
images must be equal pixel for pixel. Hypothesis runs derandomised.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mapcal.errors import InputError
from mapcal.warp import ENGINES, enlarged_canvas, rotation_about_centre, warp_map

from .test_warp_keep import random_plan


def check_engines(gray: np.ndarray, mat: np.ndarray, out_shape: tuple[int, int], *,
                  negate: bool = False, occupied: float = 0.65, free: float = 0.196) -> None:
    for method in ("thesis", "fast"):
        images = {engine: warp_map(gray, mat, out_shape, method=method, negate=negate,
                                   occupied_thresh=occupied, free_thresh=free, engine=engine)
                  for engine in ENGINES}
        for engine in ("numpy", "auto"):
            diff = np.argwhere(images[engine] != images["compiled"])
            assert diff.size == 0, (method, engine, diff[:5])


@settings(max_examples=40, deadline=None, derandomize=True)
@given(h=st.integers(1, 80), w=st.integers(1, 80), scale=st.floats(0.07, 2.5),
       angle=st.floats(-180, 180), shear=st.floats(-0.3, 0.3), margin=st.integers(0, 3),
       negate=st.booleans(), paper=st.booleans(), thresholds=st.sampled_from(
           [(0.65, 0.196), (0.5, 0.5), (0.9, 0.05)]), seed=st.integers(0, 2**31))
def test_engines_agree_on_random_plans(h, w, scale, angle, shear, margin, negate, paper,
                                       thresholds, seed):
    gray = random_plan(h, w, seed, 255 if paper else 254)
    lin = np.array([[1.0, shear], [0.0, 1.0]]) * scale
    mat = np.eye(3)
    mat[:2, :2] = lin
    mat, out_shape = enlarged_canvas((h, w), mat @ rotation_about_centre((h, w),
                                                                          np.radians(angle)),
                                     margin=margin)
    check_engines(gray, mat, out_shape, negate=negate, occupied=thresholds[0],
                  free=thresholds[1])


@pytest.mark.parametrize("scale,angle", [(0.1, 23.0), (0.3, -17.0), (0.75, 40.0), (0.95, 5.0),
                                         (1.37, 23.0), (2.2, -60.0)])
def test_engines_agree_on_a_larger_plan(scale, angle):
    # shrinking strongly (block path), mildly (holes), enlarging; 211 x 333 px: the width is
    # not a multiple of the 8-pixel words
    gray = random_plan(211, 333, 11, 255)
    mat = np.diag([scale, scale, 1.0]) @ rotation_about_centre(gray.shape, np.radians(angle))
    mat, out_shape = enlarged_canvas(gray.shape, mat, margin=2)
    check_engines(gray, mat, out_shape)


def test_an_unknown_engine_is_refused():
    with pytest.raises(InputError, match="engine"):
        warp_map(np.zeros((2, 2), np.uint8), np.eye(3), (2, 2), engine="gpu")


def test_auto_does_not_load_numba_for_an_ordinary_plan_in_a_fresh_process(tmp_path):
    # calibrate on an ordinary plan must not pay numba's load; large plans would
    script = textwrap.dedent("""
        import sys
        import numpy as np
        from mapcal.warp import (COMPILED_MIN_PIXELS_SCATTER, COMPILED_MIN_PIXELS_SOLVER,
                                 compiled_pays, enlarged_canvas, warp_map)
        gray = np.full((500, 700), 255, np.uint8)
        gray[100:103, :] = 0
        for scale in (0.17, 1.5):
            mat, shape = enlarged_canvas(gray.shape, np.diag([scale, scale, 1.0]))
            for method in ("thesis", "fast"):
                warp_map(gray, mat, shape, method=method)
        shrink, grow = np.diag([0.2, 0.2, 1.0]), np.diag([1.5, 1.5, 1.0])
        side = int(np.ceil(np.sqrt(COMPILED_MIN_PIXELS_SOLVER)))
        big = int(np.ceil(np.sqrt(COMPILED_MIN_PIXELS_SCATTER)))
        print("numba" in sys.modules,
              compiled_pays((side - 1, side - 1), shrink, "thesis"),
              compiled_pays((side, side), shrink, "thesis"),
              compiled_pays((side, side), grow, "thesis"),
              compiled_pays((side, side), shrink, "fast"),
              compiled_pays((big, big), grow, "fast"))
        import numba  # noqa: F401
        print(compiled_pays((10, 10), shrink, "thesis"), compiled_pays((10, 10), grow, "fast"))
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         cwd=tmp_path, check=True).stdout.split()
    assert out == ["False", "False", "True", "False", "False", "True", "True", "True"]
