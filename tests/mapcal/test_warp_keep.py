"""The fast keep wall rule against simple exact references, on small random plans.

``warp_map(walls="keep")`` must equal the method's own rule
(``walls="average"``) with every cell that holds an occupied pixel written as
occupied, the held cells found here by a literal forward scatter of the
occupied pixels, on either engine (compiled kernels and numpy). Both are
exact: no cell gained, none lost. The random plans have thin lines at any
angle, unknown blobs, text-like noise and any gray;
the matrices shrink strongly (the 8 x 8 block path), mildly (holes possible)
and enlarge. Hypothesis runs derandomised (the same examples every run).
"""

from __future__ import annotations

import math
import os
import signal
import time
import warnings

import cv2
import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mapcal.gridmap import FREE_GRAY, UNKNOWN_GRAY
from mapcal.warp import code_lut, enlarged_canvas, keep, kernels, rotation_about_centre, wall_cells, warp_map
from mapcal.warp.keep import class_ranges, covers_every_cell, held_mask, scan
from mapcal.warp.thesis import claimer_axes

GRAYS = np.array([0, 30, 89, 90, 150, 205, 206, 230, 254, 255], np.uint8)


def held_literal(gray: np.ndarray, mat: np.ndarray, out_shape: tuple[int, int],
                 negate: bool = False) -> np.ndarray:
    """Cells an occupied pixel's centre rounds into (half up), by a plain forward scatter."""
    occupied = code_lut(0.65, 0.196, negate)[gray] == 1
    v, u = np.nonzero(occupied)
    tu = np.floor(mat[0, 0] * u + (mat[0, 1] * v + (mat[0, 2] + 0.5 + 1e-9))).astype(int)
    tv = np.floor(mat[1, 0] * u + (mat[1, 1] * v + (mat[1, 2] + 0.5 + 1e-9))).astype(int)
    inside = (tu >= 0) & (tu < out_shape[1]) & (tv >= 0) & (tv < out_shape[0])
    out = np.zeros(out_shape, bool)
    out[tv[inside], tu[inside]] = True
    return out


def random_plan(h: int, w: int, seed: int, background: int = 254) -> np.ndarray:
    """Paper (or free space) with 1-3 px lines at any angle, unknown blobs and gray noise."""
    rng = np.random.default_rng(seed)
    img = np.full((h, w), background, np.uint8)
    for _ in range(int(rng.integers(0, 6))):
        x0, y0, x1, y1 = (int(x) for x in rng.integers(-5, max(h, w) + 5, 4))
        cv2.line(img, (x0, y0), (x1, y1), int(rng.choice([0, 30, 89])), int(rng.integers(1, 4)))
    for _ in range(int(rng.integers(0, 3))):
        x, y = (int(c) for c in rng.integers(0, max(h, w), 2))
        cv2.circle(img, (x, y), int(rng.integers(1, 2 + max(h, w) // 4)), 205, -1)
    noise = rng.random((h, w)) < rng.choice([0.0, 0.01, 0.1])
    img[noise] = rng.choice(GRAYS, int(noise.sum()))
    return img


def check_keep(gray: np.ndarray, mat: np.ndarray, out_shape: tuple[int, int],
               negate: bool = False) -> None:
    held = held_literal(gray, mat, out_shape, negate)
    for method in ("thesis", "fast"):
        expected = warp_map(gray, mat, out_shape, method=method, walls="average", negate=negate)
        expected[held] = 0
        for engine in ("compiled", "numpy"):
            got = warp_map(gray, mat, out_shape, method=method, negate=negate, engine=engine)
            assert np.array_equal(got, expected), (method, engine,
                                                   np.argwhere(got != expected)[:5])


@settings(max_examples=40, deadline=None, derandomize=True)
@given(h=st.integers(1, 90), w=st.integers(1, 90), scale=st.floats(0.07, 0.7),
       angle=st.floats(-180, 180), shear=st.floats(-0.3, 0.3), margin=st.integers(0, 3),
       negate=st.booleans(), paper=st.booleans(), seed=st.integers(0, 2**31))
def test_keep_is_exact_when_shrinking_strongly(h, w, scale, angle, shear, margin, negate,
                                               paper, seed):
    gray = random_plan(h, w, seed, 255 if paper else 254)
    lin = np.array([[1.0, shear], [0.0, 1.0]]) * scale
    mat = np.eye(3)
    mat[:2, :2] = lin
    mat, out_shape = enlarged_canvas((h, w), mat @ rotation_about_centre((h, w),
                                                                          np.radians(angle)),
                                     margin=margin)
    check_keep(gray, mat, out_shape, negate)


# matrix entries on a 1e-4 grid (as in test_warp): no forward coordinate within float
# noise of a rounding tie, where two correct evaluations may round apart
ENTRY = st.floats(-2.5, 2.5).map(lambda x: round(x, 4))


@settings(max_examples=40, deadline=None, derandomize=True)
@given(h=st.integers(1, 40), w=st.integers(1, 40), a=ENTRY, b=ENTRY, c=ENTRY, d=ENTRY,
       margin=st.integers(0, 2), seed=st.integers(0, 2**31))
def test_keep_is_exact_on_random_affine_maps(h, w, a, b, c, d, margin, seed):
    lin = np.array([[a, b], [c, d]])
    if abs(np.linalg.det(lin)) < 0.1 or np.abs(np.linalg.inv(lin)).sum(axis=1).max() > 12:
        return   # nearly singular, or beyond the thesis warp's 1/16 (test_warp checks both)
    gray = random_plan(h, w, seed)
    mat = np.eye(3)
    mat[:2, :2] = lin
    mat, out_shape = enlarged_canvas((h, w), mat, margin=margin)
    check_keep(gray, mat, out_shape)


@pytest.mark.parametrize("scale,angle", [(0.1, 23.0), (0.17, -40.0), (0.5, 90.0), (0.8, 23.0), (0.9, 45.0),
                                         (1.0, 0.0), (1.37, 23.0), (2.0, 180.0)])
def test_keep_is_exact_on_a_larger_plan(scale, angle):
    # 203 x 301 px: the width is not a multiple of the 8-pixel words
    gray = random_plan(203, 301, 7, 255)
    mat = np.diag([scale, scale, 1.0]) @ rotation_about_centre(gray.shape, np.radians(angle))
    mat, out_shape = enlarged_canvas(gray.shape, mat, margin=1)
    check_keep(gray, mat, out_shape)


def test_held_mask_equals_wall_cells_on_strided_input():
    gray = random_plan(120, 160, 3)[::-1, ::2]   # a flipped, strided view
    mat, out_shape = enlarged_canvas(gray.shape, np.diag([0.3, 0.45, 1.0]))
    lut = code_lut(0.65, 0.196, False)
    assert np.array_equal(held_mask(gray, lut, mat, out_shape) == 255,
                          wall_cells(lut[gray], mat, out_shape))
    assert np.array_equal(wall_cells(lut[gray], mat, out_shape),
                          held_literal(np.ascontiguousarray(gray), mat, out_shape))


@settings(max_examples=60, deadline=None, derandomize=True)
@given(h=st.integers(1, 40), w=st.integers(1, 70), occupied=st.floats(0.0, 1.0),
       free=st.floats(0.0, 1.0), negate=st.booleans(), seed=st.integers(0, 2**31),
       uniform=st.floats(0.0, 0.9), scales=st.sampled_from([(0.3, 0.45), (0.12, 0.2)]))
def test_scan_matches_a_literal_pass_on_any_grays_and_thresholds(h, w, occupied, free, negate,
                                                                 seed, uniform, scales):
    # every gray 0..255 and any thresholds: the word-wise class comparisons of the scan
    # against the class table applied pixel by pixel (blocks: OR of 1 << code per 8 x 8 or
    # 4 x 4 block); the held cells a row word at a time and, where a block's pixels span
    # at most 4 x 4 cells, a block at a time
    rng = np.random.default_rng(seed)
    gray = rng.integers(0, 256, (h, w), dtype=np.uint8)
    gray[rng.random((h, w)) < uniform] = rng.integers(0, 256, dtype=np.uint8)
    lut = code_lut(occupied, free, negate)
    mat, out_shape = enlarged_canvas(gray.shape, np.diag([*scales, 1.0]) @ rotation_about_centre(
        gray.shape, float(rng.uniform(-3.0, 3.0))))
    assert keep.holds_by_block(mat) == (scales[1] < 0.3)
    if keep.holds_by_block(mat):
        held_by_word, _ = scan(gray, lut, mat, out_shape, 0, by_block=False)
        assert np.array_equal(held_by_word == 255, wall_cells(lut[gray], mat, out_shape))
    bit = np.array([kernels.BIT_FREE, kernels.BIT_OCCUPIED, kernels.BIT_UNKNOWN], np.uint8)
    code = np.full((-(-h // 8) * 8, -(-w // 8) * 8), 255, np.int64)
    code[:h, :w] = lut[gray]
    for side in (8, 4, 0):
        held, blocks = scan(gray, lut, mat, out_shape, side)
        assert np.array_equal(held == 255, wall_cells(lut[gray], mat, out_shape))
        if side == 0:   # held cells only
            assert blocks.size == 0
            continue
        assert blocks.shape == (8 // side * -(-h // 8), 8 // side * -(-w // 8))
        for bv in range(blocks.shape[0]):
            for bu in range(blocks.shape[1]):
                cell = code[side * bv:side * bv + side, side * bu:side * bu + side]
                cut = bool(np.any(cell == 255))   # cut by the image edge, or beyond it
                assert bool(blocks[bv, bu] & kernels.BIT_OUTSIDE) == cut, (side, bv, bu)
                if not cell.size or np.all(cell == 255):
                    continue
                expected = np.bitwise_or.reduce(bit[cell[cell != 255]])
                assert blocks[bv, bu] & ~np.uint8(kernels.BIT_OUTSIDE) == expected, (side, bv, bu)
    ranges = class_ranges(lut)
    for code_value, (lo, hi) in ((1, ranges[:2]), (0, ranges[2:])):
        assert np.array_equal(np.flatnonzero(lut == code_value), np.arange(lo, hi + 1))


@pytest.mark.parametrize("background,other", [(255, 205), (205, 254)])
@pytest.mark.parametrize("scale,angle", [(0.06, 0.0), (0.1, 23.0), (0.12, -71.0)])
def test_cells_where_free_meets_unknown_follow_the_rule_when_shrinking_strongly(
        background, other, scale, angle):
    # cells of many candidates whose blocks hold free and unknown pixels take the nearest
    # pixel's class unless the other class claims them too (only its blocks are searched):
    # on paper with unknown (anti-aliased) specks and on unknown ground with free rooms
    rng = np.random.default_rng(int(scale * 100) + background)
    gray = np.full((300, 420), background, np.uint8)
    for _ in range(40):
        x, y = (int(c) for c in rng.integers(0, 420, 2))
        cv2.circle(gray, (x, y % 300), int(rng.integers(1, 25)), other, -1)
        x0, y0, x1, y1 = (int(c) for c in rng.integers(0, 420, 4))
        cv2.line(gray, (x0, y0 % 300), (x1, y1 % 300), 0, int(rng.integers(1, 3)),
                 cv2.LINE_AA)
    specks = rng.random(gray.shape) < 0.01
    gray[specks] = rng.choice(GRAYS, int(specks.sum()))
    mat = np.diag([scale, scale, 1.0]) @ rotation_about_centre(gray.shape, np.radians(angle))
    mat, out_shape = enlarged_canvas(gray.shape, mat, margin=1)
    axis_u, axis_v = claimer_axes(np.linalg.inv(mat))
    candidates = (axis_u.high - axis_u.low + 1) * (axis_v.high - axis_v.low + 1)
    assert covers_every_cell(mat) and candidates >= kernels._TWO_CLASS_FROM
    check_keep(gray, mat, out_shape)


@pytest.mark.parametrize("axis", [0, 1])
def test_a_block_whose_spread_is_a_float_tie_keeps_every_held_cell(axis):
    # 7 a = 1 - 1e-15: the block's 8 pixels spread a few ulp over one cell, so the occupied
    # word at columns 56-63 reaches three cells, not two (found by a stress run: the block
    # path lost the third); along u, and the same transposed along v
    gray = np.full((1, 64), 254, np.uint8)
    gray[0, 56:] = 0
    mat = np.array([[0.14285714285714277, 0.0, -0.5000000009999955],
                    [0.0, 0.1, 0.0], [0.0, 0.0, 1.0]])
    out_shape = (1, 11)
    if axis:
        gray, out_shape = gray.T.copy(), (11, 1)
        mat = mat[[1, 0, 2]][:, [1, 0, 2]]
    held = held_literal(gray, mat, out_shape)
    assert held.sum() == 3
    lut = code_lut(0.65, 0.196, False)
    for by_block in (True, False):
        assert np.array_equal(scan(gray, lut, mat, out_shape, 0, by_block=by_block)[0] == 255, held)
    check_keep(gray, mat, out_shape)


def test_scan_by_block_refuses_a_matrix_whose_blocks_span_more_than_4_cells():
    gray = np.zeros((16, 16), np.uint8)
    with pytest.raises(ValueError, match="holds_by_block"):
        scan(gray, code_lut(0.65, 0.196, False), np.diag([0.5, 0.5, 1.0]), (8, 8), 0,
             by_block=True)


@pytest.mark.parametrize("scale,angle,expected", [(0.7, 45.0, True), (0.71, 45.0, False),
                                                  (0.7, 0.0, True), (0.9, 10.0, False)])
def test_covers_every_cell_holds_a_pixel_centre_in_every_cell(scale, angle, expected):
    # the claim behind the shortcut: where it says so, no output cell lacks a claimer
    mat = np.diag([scale, scale, 1.0]) @ rotation_about_centre((2, 2), np.radians(angle))
    assert covers_every_cell(mat) is expected
    gray = np.full((200, 200), 254, np.uint8)
    mat, out_shape = enlarged_canvas(gray.shape, mat)
    claimed = held_literal(np.zeros_like(gray), mat, out_shape)   # every pixel "occupied"
    tv, tu = np.indices(out_shape)
    inv = np.linalg.inv(mat)
    pu = inv[0, 0] * tu + inv[0, 1] * tv + inv[0, 2]
    pv = inv[1, 0] * tu + inv[1, 1] * tv + inv[1, 2]
    inner = (pu > 3) & (pu < 196) & (pv > 3) & (pv < 196)   # away from the footprint's edge
    assert claimed[inner].all() == expected   # and where it says no, some cell lacks one


@settings(max_examples=40, deadline=None, derandomize=True)
@given(h=st.integers(1, 30), w=st.integers(1, 30), pad=st.integers(0, 4), holes=st.booleans(),
       classes_only=st.booleans(), seed=st.integers(0, 2**31))
def test_window_flags_are_the_gather_value_of_each_bit_dilated(h, w, pad, holes, classes_only,
                                                                seed):
    # the summary's window OR against cv2's dilation of each bit plane of the padded blocks,
    # then the value of each OR as the module docstring of mapcal.warp.keep states it
    bits = np.random.default_rng(seed).integers(0, 16, (h, w)).astype(np.uint8)
    if classes_only:   # as the scan writes them inside the image
        bits &= kernels.BIT_FREE | kernels.BIT_OCCUPIED | kernels.BIT_UNKNOWN
    padded = cv2.copyMakeBorder(bits, pad, pad, pad, pad, cv2.BORDER_CONSTANT,
                                value=kernels.BIT_OUTSIDE)
    kernel = np.ones((2 * pad + 1, 2 * pad + 1), np.uint8)
    window = np.zeros_like(padded)
    for bit in (1, 2, 4, 8):
        window |= cv2.dilate(padded & bit, kernel, borderType=cv2.BORDER_CONSTANT,
                             borderValue=0)
    value = np.full(16, kernels.MARK_SOLVE, np.uint8)
    value[kernels.BIT_OUTSIDE] = UNKNOWN_GRAY
    for one, gray, mark in ((kernels.BIT_FREE, FREE_GRAY, kernels.MARK_FREE_OR_WALL),
                            (kernels.BIT_UNKNOWN, UNKNOWN_GRAY, kernels.MARK_UNKNOWN_OR_WALL)):
        value[one] = gray
        value[one | kernels.BIT_OCCUPIED] = mark if holes else gray
    got = np.empty_like(padded)
    kernels.window_flags(bits, pad, holes, got)
    assert np.array_equal(got, value[window])
    with pytest.raises(ValueError, match="out must have shape"):   # (numba checks no bounds)
        kernels.window_flags(bits, pad, holes, np.empty((h + 2 * pad, w + 2 * pad + 1), np.uint8))


@numba.njit
def _claims_three_ways(gray, fwd, inv, axes, out_h, out_w, sixteen):
    # per cell of the output and a 3-cell ring beyond it: _claims' count and gray sum with
    # and (when sixteen) without the 16-lane loop, and the literal floor(d) == 0 test of
    # every candidate; the first cell where they differ, else (0, 0, -1)
    height, width = gray.shape
    for tv in range(-3, out_h + 3):
        for tu in range(-3, out_w + 3):
            lanes = kernels._claims(float(tu), float(tv), gray, fwd, inv, axes, sixteen)
            plain = kernels._claims(float(tu), float(tv), gray, fwd, inv, axes, False)
            bu, bv, kx0, kx1, ky0, ky1, du0, dv0, _, _ = kernels._candidates(
                float(tu), float(tv), height, width, fwd, inv, axes)
            count = 0
            total = 0
            for ky in range(ky0, ky1 + 1):
                for kx in range(kx0, kx1 + 1):
                    du = du0 + (fwd[0, 0] * kx + fwd[0, 1] * ky)
                    dv = dv0 + (fwd[1, 0] * kx + fwd[1, 1] * ky)
                    if math.floor(du) == 0.0 and math.floor(dv) == 0.0:
                        count += 1
                        total += gray[bv + ky, bu + kx]
            if lanes[0] != count or lanes[1] != total or plain[0] != count \
                    or plain[1] != total:
                return tu, tv, count
    return 0, 0, -1


@pytest.mark.parametrize("scale", [0.3, 0.2, 0.14, 0.11, 0.09, 0.07, 0.062])
def test_claims_sum_the_literal_claimers_on_every_path(scale):
    # rows of fewer than 8 candidates (each tested), 8 or more (without a branch) and 9-16
    # (the fixed 16-lane loop resolve_conflicts takes): the same claimers as the literal
    # test, also for cells whose candidate rows the image's edges cut (the output spills
    # over the image on every side)
    rng = np.random.default_rng(int(scale * 1000))
    for _ in range(12):
        h, w = (int(x) for x in rng.integers(1, 90, 2))
        gray = rng.integers(0, 256, (h, w)).astype(np.uint8)
        lin = np.diag([scale, scale * rng.uniform(0.8, 1.25)]) @ rotation_about_centre(
            (2, 2), float(rng.uniform(-np.pi, np.pi)))[:2, :2]
        if rng.random() < 0.5:
            lin = lin @ np.diag([-1.0, 1.0])
        mat = np.eye(3)
        mat[:2, :2] = lin
        mat, (out_h, out_w) = enlarged_canvas((h, w), mat)
        mat[:2, 2] += rng.uniform(-0.5, 0.5, 2) * [out_w, out_h]
        inv = np.linalg.inv(mat)
        axis_u, axis_v = claimer_axes(inv)
        axes = np.array([[axis_u.offset, axis_u.low, axis_u.high],
                         [axis_v.offset, axis_v.low, axis_v.high]], np.float64)
        sixteen = 8 < axis_u.high - axis_u.low + 1 <= 16   # as resolve_conflicts chooses
        assert _claims_three_ways(gray, mat, inv, axes, out_h, out_w, sixteen)[2] == -1


@pytest.mark.parametrize("listed", [0, 1, 3])
def test_conflicts_beyond_the_list_are_found_by_a_pass_over_the_band(monkeypatch, listed):
    # finish_cells lists the conflict cells it leaves while its list has room; past that the
    # band is searched for them: a list of 0-3 entries must give the same image
    gray = random_plan(60, 80, 7)
    gray[20:40, 10:70] = 205   # unknown next to free: conflicts
    mat, out_shape = enlarged_canvas(gray.shape, np.diag([0.45, 0.45, 1.0])
                                     @ rotation_about_centre(gray.shape, 0.4))
    expected = warp_map(gray, mat, out_shape, engine="numpy")
    monkeypatch.setattr(keep, "_CONFLICTS_LISTED", listed)
    assert np.array_equal(warp_map(gray, mat, out_shape, engine="compiled"), expected)


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs os.fork")
def test_a_forked_child_warps_on_threads_of_its_own():
    # the band threads are kept for the process; a forked child has none of them, and a
    # warp there must start its own instead of waiting on the parent's forever
    gray = random_plan(64, 64, 3)
    mat, out_shape = enlarged_canvas(gray.shape, np.diag([0.3, 0.3, 1.0]))
    expected = warp_map(gray, mat, out_shape, engine="compiled")   # the pool now exists
    with warnings.catch_warnings():   # Python >= 3.12 warns about forking with threads
        warnings.simplefilter("ignore", DeprecationWarning)
        pid = os.fork()
    if pid == 0:   # the child: exit 0 when the warp matches
        code = 3
        try:
            if np.array_equal(warp_map(gray, mat, out_shape, engine="compiled"), expected):
                code = 0
        finally:
            os._exit(code)
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            assert os.waitstatus_to_exitcode(status) == 0
            return
        time.sleep(0.05)
    os.kill(pid, signal.SIGKILL)
    os.waitpid(pid, 0)
    pytest.fail("the warp in the forked child did not finish within 60 s")
