"""Tests of mapcal.warp: the thesis forward warp, the cv2 fast path and the enlarged canvas.

Truth comes from: exact lattice maps (identity, integer shifts, np.rot90), a
literal scatter implementation of the documented rule (np.bincount over every
source pixel, run on small maps), hand-computed conflicts, cv2.warpAffine for
the agreement, map_server's trinary lookup (reference notes: gray 0-89
occupied, 90-205 unknown, 206-255 free) and geometric invariants of the canvas.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mapcal.errors import InputError, MapcalError, SizeLimitError
from mapcal.gridmap import load_map
from mapcal.warp import (
    MAX_OUTPUT_PIXELS,
    TIE_TOLERANCE,
    classify,
    enlarged_canvas,
    rotation_about_centre,
    warp_map,
)

GRAY_OF_CLASS = {1: 0, 0: 254, -1: 205}
GRAYS = np.array([0, 30, 89, 90, 150, 205, 206, 230, 254, 255], np.uint8)


# --------------------------------------------------------------------------- helpers
def class_gray(gray: np.ndarray, occ: float = 0.65, free: float = 0.196,
               negate: bool = False) -> np.ndarray:
    """map_saver gray (0 / 254 / 205) of the class of each pixel."""
    cls = classify(gray, occ, free, negate)
    return np.where(cls == 1, 0, np.where(cls == 0, 254, 205)).astype(np.uint8)


def scaled_rotation(shape: tuple[int, int], angle_deg: float, sx: float, sy: float | None = None
                    ) -> tuple[np.ndarray, tuple[int, int]]:
    sy = sx if sy is None else sy
    mat = np.diag([sx, sy, 1.0]) @ rotation_about_centre(shape, math.radians(angle_deg))
    return enlarged_canvas(shape, mat)


def literal_thesis(gray: np.ndarray, mat: np.ndarray, out_shape: tuple[int, int],
                   occ: float = 0.65, free: float = 0.196, negate: bool = False) -> np.ndarray:
    """The documented rule, written the obvious way: scatter every source pixel."""
    h, w = gray.shape
    big_h, big_w = out_shape
    cls = classify(gray, occ, free, negate).ravel()
    v, u = np.mgrid[0:h, 0:w]
    u, v = u.ravel().astype(float), v.ravel().astype(float)
    tu = np.floor(mat[0, 0] * u + mat[0, 1] * v + mat[0, 2] + 0.5 + TIE_TOLERANCE).astype(int)
    tv = np.floor(mat[1, 0] * u + mat[1, 1] * v + mat[1, 2] + 0.5 + TIE_TOLERANCE).astype(int)
    ok = (tu >= 0) & (tu < big_w) & (tv >= 0) & (tv < big_h)
    lin = tv[ok] * big_w + tu[ok]
    g = gray.ravel()[ok].astype(np.int64)
    c = cls[ok]
    n = big_h * big_w
    count = np.bincount(lin, minlength=n).reshape(out_shape)
    gsum = np.bincount(lin, weights=g, minlength=n).reshape(out_shape)
    per_class = {k: np.bincount(lin[c == k], minlength=n).reshape(out_shape) for k in (1, 0, -1)}
    n_classes = sum((per_class[k] > 0).astype(int) for k in per_class)
    out = np.full(out_shape, 205, np.uint8)
    for k, pc in per_class.items():
        out[(n_classes == 1) & (pc > 0)] = GRAY_OF_CLASS[k]
    # conflicts: mean gray of every claimer of the 3x3 block
    cp, sp = np.pad(count, 1), np.pad(gsum, 1)
    block_n = sum(cp[1 + dy:1 + dy + big_h, 1 + dx:1 + dx + big_w]
                  for dy in (-1, 0, 1) for dx in (-1, 0, 1))
    block_s = sum(sp[1 + dy:1 + dy + big_h, 1 + dx:1 + dx + big_w]
                  for dy in (-1, 0, 1) for dx in (-1, 0, 1))
    conflict = n_classes >= 2
    if conflict.any():
        mean = np.floor(block_s[conflict] / block_n[conflict] + 0.5).astype(np.uint8)
        out[conflict] = class_gray(mean[None], occ, free, negate)[0]
    # holes inside the footprint: bilinear, edges replicated
    inv = np.linalg.inv(mat)
    tvv, tuu = np.mgrid[0:big_h, 0:big_w]
    pu = inv[0, 0] * tuu + inv[0, 1] * tvv + inv[0, 2]
    pv = inv[1, 0] * tuu + inv[1, 1] * tvv + inv[1, 2]
    hole = (count == 0) & (pu >= -0.5) & (pu <= w - 0.5) & (pv >= -0.5) & (pv <= h - 0.5)
    if hole.any():
        pu, pv = pu[hole], pv[hole]
        u0, v0 = np.floor(pu), np.floor(pv)
        wu, wv = pu - u0, pv - v0

        def at(uu: np.ndarray, vv: np.ndarray) -> np.ndarray:
            return gray[np.clip(vv, 0, h - 1).astype(int), np.clip(uu, 0, w - 1).astype(int)]

        val = (1 - wv) * ((1 - wu) * at(u0, v0) + wu * at(u0 + 1, v0)) \
            + wv * ((1 - wu) * at(u0, v0 + 1) + wu * at(u0 + 1, v0 + 1))
        out[hole] = class_gray(np.floor(val + 0.5).astype(np.uint8)[None], occ, free, negate)[0]
    return out


def office(size: int, seed: int) -> np.ndarray:
    """Small office-like map: unknown outside, walls, doors, furniture, speckle."""
    rng = np.random.default_rng(seed)
    img = np.full((size, size), 205, np.uint8)
    m = size // 12
    cv2.rectangle(img, (m, m), (size - m, size - m), 254, -1)
    cv2.rectangle(img, (m, m), (size - m, size - m), 0, 3)
    for pos in range(m + 40, size - m - 20, 45):
        cv2.line(img, (pos, m), (pos, size - m), 0, 2)
        cv2.line(img, (m, pos), (size - m, pos), 0, 2)
    for pos in range(m + 40, size - m - 20, 45):
        for door in range(m + 10, size - m - 20, 45):
            img[door:door + 10, pos - 1:pos + 2] = 254
            img[pos - 1:pos + 2, door + 15:door + 25] = 254
    for _ in range(size // 8):
        x, y = rng.integers(m + 5, size - m - 15, 2)
        w, h = rng.integers(3, 12, 2)
        cv2.rectangle(img, (int(x), int(y)), (int(x + w), int(y + h)),
                      0 if rng.random() < 0.7 else 205, -1)
    n = size * size // 2000
    img[rng.integers(m, size - m, n), rng.integers(m, size - m, n)] = 0
    return img


# --------------------------------------------------------------------------- classify
def test_classify_matches_map_server_trinary_table():
    levels = np.arange(256, dtype=np.uint8)[None]
    cls = classify(levels, 0.65, 0.196)[0]
    assert np.all(cls[:90] == 1) and np.all(cls[90:206] == -1) and np.all(cls[206:] == 0)
    neg = classify(levels, 0.65, 0.196, negate=True)[0]
    assert np.array_equal(neg, cls[::-1])
    assert cls.dtype == np.int8


@settings(max_examples=40, deadline=None)
@given(occ=st.floats(0.3, 1.0), free=st.floats(0.0, 0.3), negate=st.booleans(),
       seed=st.integers(0, 2**31))
def test_classify_is_nav2_inclusive_rule(occ, free, negate, seed):
    gray = np.random.default_rng(seed).integers(0, 256, (7, 9)).astype(np.uint8)
    p = gray.astype(np.float32) / np.float32(255)
    if not negate:
        p = np.float32(1) - p
    expect = np.where(p <= np.float32(free), 0, np.where(p >= np.float32(occ), 1, -1))
    assert np.array_equal(classify(gray, occ, free, negate), expect)


# --------------------------------------------------------------------------- exact lattice maps
@pytest.mark.parametrize("method", ["thesis", "fast"])
def test_identity_reproduces_classes(method):
    gray = np.random.default_rng(0).choice(GRAYS, (31, 47))
    out = warp_map(gray, np.eye(3), gray.shape, method=method)
    assert out.dtype == np.uint8 and out.shape == gray.shape
    assert np.array_equal(out, class_gray(gray))


@pytest.mark.parametrize("method", ["thesis", "fast"])
@pytest.mark.parametrize("shift", [(3, 5), (-4, 2), (0, -7)])
@pytest.mark.parametrize("negate", [False, True])
def test_integer_translation_is_exact(method, shift, negate):
    gray = np.random.default_rng(1).choice(GRAYS, (20, 25))
    tx, ty = shift
    mat = np.array([[1.0, 0, tx], [0, 1.0, ty], [0, 0, 1]])
    out = warp_map(gray, mat, (30, 35), method=method, negate=negate)
    expect = np.full((30, 35), 205, np.uint8)   # outside: unknown, whatever negate says
    src = class_gray(gray, negate=negate)
    rows = slice(max(ty, 0), min(20 + ty, 30))
    cols = slice(max(tx, 0), min(25 + tx, 35))
    expect[rows, cols] = src[rows.start - ty:rows.stop - ty, cols.start - tx:cols.stop - tx]
    assert np.array_equal(out, expect)
    # the enlarged canvas of a pure shift is the source grid itself
    mat2, shape2 = enlarged_canvas(gray.shape, mat)
    assert shape2 == gray.shape
    assert np.array_equal(warp_map(gray, mat2, shape2, method=method, negate=negate), src)


@pytest.mark.parametrize("method", ["thesis", "fast"])
@pytest.mark.parametrize("k", [1, 2, 3, -1])
@pytest.mark.parametrize("shape", [(12, 12), (13, 20), (8, 11)])
def test_rotation_by_quarter_turns_equals_rot90(method, k, shape):
    gray = np.random.default_rng(2).choice(GRAYS, shape)
    mat, out_shape = enlarged_canvas(shape, rotation_about_centre(shape, k * math.pi / 2))
    out = warp_map(gray, mat, out_shape, method=method)
    assert np.array_equal(out, np.rot90(class_gray(gray), k))


def test_rotation_is_counter_clockwise_on_screen():
    mat = rotation_about_centre((3, 3), math.pi / 2)
    # the right-middle pixel (2, 1) goes to the top-middle (1, 0)
    assert np.allclose(mat @ [2.0, 1.0, 1.0], [1.0, 0.0, 1.0])
    assert np.allclose(mat @ [1.0, 1.0, 1.0], [1.0, 1.0, 1.0])   # centre fixed


# --------------------------------------------------------------------------- the thesis rule
def test_conflict_takes_block_mean_of_claimers_hand_computed():
    # u is halved: source columns 1 and 2 both round to output column 1
    # (floor(0.5 + 0.5) = floor(1.0 + 0.5) = 1), 0 -> 0, 3 -> 2.
    mat = np.diag([0.5, 1.0, 1.0])
    row = np.array([[254, 0, 254, 254]], np.uint8)
    # output (1, 0) claimed by occupied 0 and free 254: block = output columns 0..2 of the one
    # row, claimers 254 + 0 + 254 + 254 = 762 over 4 -> 190.5 -> 191 -> p = 0.251: unknown
    assert warp_map(row, mat, (1, 3)).tolist() == [[254, 205, 254]]
    row = np.array([[0, 0, 254, 0]], np.uint8)
    # 0 + 0 + 254 + 0 = 254 over 4 -> 63.5 -> 64 -> p = 0.749 >= 0.65: occupied
    assert warp_map(row, mat, (1, 3)).tolist() == [[0, 0, 0]]
    # three rows: the block spans all twelve source pixels, 11 x 254 + 0 = 2794 over 12
    # -> 232.8 -> 233 -> p = 0.086: free (the two claimers alone would average 127: unknown)
    grid = np.full((3, 4), 254, np.uint8)
    grid[1, 1] = 0
    assert np.array_equal(warp_map(grid, mat, (3, 3)), np.full((3, 3), 254, np.uint8))


def test_conflict_neighbourhood_is_clipped_to_the_output():
    # same conflict on a 1 x 3 output whose block is cut by the image edge at column 0:
    # output (0, 0) claimed by source 0 and 1 (scale 1/3: 0 -> 0, 1 -> floor(0.83) = 0,
    # 2 -> floor(1.17) = 1, 3 -> 1, 4 -> floor(1.83) = 1, 5 -> 2)
    mat = np.diag([1 / 3, 1.0, 1.0])
    row = np.array([[0, 254, 254, 254, 254, 254]], np.uint8)
    # block of output 0 = outputs 0, 1: claimers 0, 254, 254, 254, 254 -> 1016 / 5 = 203.2
    # -> 203 -> p = 0.204: unknown
    assert warp_map(row, mat, (1, 3)).tolist() == [[205, 254, 254]]


@pytest.mark.parametrize("angle,sx,sy", [(23, 1.37, 1.37), (45, 1.0, 1.0), (-170, 0.6, 0.6),
                                         (90.5, 0.35, 0.5), (179.9, 2.5, 1.1), (-45, 1.2, 1.2),
                                         (10, 0.8, 1.6), (-120, 1.0, 0.7), (23, 0.5, 0.5),
                                         (23, 0.3, 0.3)])
@pytest.mark.parametrize("negate", [False, True])
def test_thesis_equals_literal_scatter_implementation(angle, sx, sy, negate):
    rng = np.random.default_rng(int(angle * 10) % 1000)
    gray = rng.choice(GRAYS, (23, 31))
    mat, out_shape = scaled_rotation(gray.shape, angle, sx, sy)
    got = warp_map(gray, mat, out_shape, negate=negate)
    assert np.array_equal(got, literal_thesis(gray, mat, out_shape, negate=negate))


# matrix entries on a 1e-4 grid: forward coordinates then never fall within float noise
# of TIE_TOLERANCE below a tie, where two correct float evaluations may round apart
ENTRY = st.floats(-2.5, 2.5).map(lambda x: round(x, 4))


@settings(max_examples=30, deadline=None)
@given(h=st.integers(1, 25), w=st.integers(1, 25), a=ENTRY, b=ENTRY, c=ENTRY, d=ENTRY,
       margin=st.integers(0, 2), seed=st.integers(0, 2**31))
def test_thesis_equals_literal_scatter_on_random_affine_maps(h, w, a, b, c, d, margin, seed):
    lin = np.array([[a, b], [c, d]])
    if abs(np.linalg.det(lin)) < 0.1 or np.abs(np.linalg.inv(lin)).sum(axis=1).max() > 12:
        return   # nearly singular: checked separately
    gray = np.random.default_rng(seed).choice(GRAYS, (h, w))
    mat = np.eye(3)
    mat[:2, :2] = lin
    mat, out_shape = enlarged_canvas((h, w), mat, margin=margin)
    assert np.array_equal(warp_map(gray, mat, out_shape), literal_thesis(gray, mat, out_shape))


def test_class_conflicts_also_happen_and_resolve_at_scale_one():
    # 45 degrees at scale 1.05: some output pixels are claimed by two source pixels
    gray = np.random.default_rng(5).choice(np.array([0, 254], np.uint8), (40, 40))
    mat, out_shape = scaled_rotation(gray.shape, 45, 1.05)
    u, v = np.meshgrid(np.arange(40.0), np.arange(40.0))
    tu = np.floor(mat[0, 0] * u + mat[0, 1] * v + mat[0, 2] + 0.5)
    tv = np.floor(mat[1, 0] * u + mat[1, 1] * v + mat[1, 2] + 0.5)
    _, counts = np.unique(tv * out_shape[1] + tu, return_counts=True)
    assert counts.max() >= 2
    assert np.array_equal(warp_map(gray, mat, out_shape), literal_thesis(gray, mat, out_shape))


@pytest.mark.parametrize("angle", [0, 30, -135, 179.9])
@pytest.mark.parametrize("scale", [1.37, 2.5, 4.0])
def test_upscaling_holes_are_filled(angle, scale):
    shape = (20, 30)
    mat, out_shape = scaled_rotation(shape, angle, scale)
    inv = np.linalg.inv(mat)
    tv, tu = np.mgrid[0:out_shape[0], 0:out_shape[1]]
    pu = inv[0, 0] * tu + inv[0, 1] * tv + inv[0, 2]
    pv = inv[1, 0] * tu + inv[1, 1] * tv + inv[1, 2]
    inside = (pu >= -0.5) & (pu <= shape[1] - 0.5) & (pv >= -0.5) & (pv <= shape[0] - 0.5)
    for value, expect in ((254, 254), (0, 0), (230, 254)):
        out = warp_map(np.full(shape, value, np.uint8), mat, out_shape)
        assert np.all(out[inside] == expect)          # no unknown speckle in the footprint
    # with walls: an unknown output cell inside the footprint only in the bilinear ramp
    # between a wall pixel and a free one (less than one source pixel wide)
    gray = np.full(shape, 254, np.uint8)
    gray[5:7, :] = 0
    gray[:, 12] = 0
    out = warp_map(gray, mat, out_shape)
    reach = 2 * math.ceil(scale) + 1
    occupied = cv2.dilate((out == 0).astype(np.uint8), np.ones((reach, reach), np.uint8)) > 0
    assert np.all(occupied[inside & (out == 205)])


def test_inputs_are_not_modified():
    gray = np.random.default_rng(3).choice(GRAYS, (15, 18))
    mat, out_shape = scaled_rotation(gray.shape, 33, 0.7)
    g0, m0 = gray.copy(), mat.copy()
    for method in ("thesis", "fast"):
        warp_map(gray, mat, out_shape, method=method)
    assert np.array_equal(gray, g0) and np.array_equal(mat, m0)


# --------------------------------------------------------------------------- thesis vs fast
@pytest.mark.parametrize("angle", [23, 90.5, -135, 179.5])
@pytest.mark.parametrize("scale", [0.5, 0.8, 1.0, 1.37, 2.5])
def test_thesis_and_fast_agree_on_office_maps(angle, scale):
    gray = office(300, seed=int(angle) % 7)
    mat, out_shape = scaled_rotation(gray.shape, angle, scale)
    thesis = classify(warp_map(gray, mat, out_shape), 0.65, 0.196)
    fast = classify(warp_map(gray, mat, out_shape, method="fast"), 0.65, 0.196)
    both = (thesis != -1) & (fast != -1)
    assert np.mean(thesis[both] == fast[both]) >= 0.99
    # the known sets differ more than the classes: bilinear leaves an unknown fringe on
    # wall edges (0 and 254 blend through 90..205), and when downscaling the thesis
    # averages thin walls with the free space around them where bilinear samples only 2x2
    either = (thesis != -1) | (fast != -1)
    overlap = np.count_nonzero(both) / np.count_nonzero(either)
    assert overlap >= (0.90 if scale < 0.8 else 0.95)
    if scale >= 0.8:   # cells cv2 knows are classed alike
        known_fast = fast != -1
        assert np.mean(thesis[known_fast] == fast[known_fast]) >= 0.99


def test_thesis_and_fast_agree_on_a_real_ros_map(shared_dir):
    occ_map = load_map(shared_dir / "data/ros_maps/turtlebot3_navigation2_map/map.yaml")
    gray = occ_map.image
    mat, out_shape = scaled_rotation(gray.shape, 23, 1.37)
    thesis = classify(warp_map(gray, mat, out_shape), 0.65, 0.196)
    fast = classify(warp_map(gray, mat, out_shape, method="fast"), 0.65, 0.196)
    both = (thesis != -1) & (fast != -1)
    assert np.mean(thesis[both] == fast[both]) >= 0.99
    n_src = np.count_nonzero(classify(gray, 0.65, 0.196) != -1)
    assert np.count_nonzero(thesis != -1) == pytest.approx(n_src * 1.37**2, rel=0.05)


def test_fast_marks_outside_unknown_when_thresholds_leave_no_unknown_gray():
    # occ 0.65 and free 0.649: no gray value 0..255 is unknown, so the outside is masked
    gray = np.full((10, 10), 254, np.uint8)
    mat, out_shape = scaled_rotation(gray.shape, 30, 1.0)
    out = warp_map(gray, mat, out_shape, method="fast", occupied_thresh=0.65, free_thresh=0.649)
    assert np.count_nonzero(out == 254) == pytest.approx(100, abs=12)
    assert set(np.unique(out)) == {205, 254}


# --------------------------------------------------------------------------- enlarged canvas
@pytest.mark.parametrize("angle", [-180, -179.99, -135, -90, -1e-9, 0, 37, 90, 179.99, 180])
@pytest.mark.parametrize("scale", [0.45, 1.0, 1.37])
def test_enlarged_canvas_keeps_every_known_cell(angle, scale):
    shape = (37, 52)
    gray = np.full(shape, 254, np.uint8)
    gray[0, :] = gray[-1, :] = gray[:, 0] = gray[:, -1] = 0   # known up to the corners
    mat, out_shape = scaled_rotation(shape, angle, scale)
    v, u = np.mgrid[0:shape[0], 0:shape[1]]
    tu = np.floor(mat[0, 0] * u + mat[0, 1] * v + mat[0, 2] + 0.5)
    tv = np.floor(mat[1, 0] * u + mat[1, 1] * v + mat[1, 2] + 0.5)
    assert tu.min() >= 0 and tv.min() >= 0
    assert tu.max() <= out_shape[1] - 1 and tv.max() <= out_shape[0] - 1
    assert tu.min() == 0 or tv.min() == 0   # tight on at least one side
    out = warp_map(gray, mat, out_shape)
    known = np.count_nonzero(out != 205)
    expect = shape[0] * shape[1] * scale * scale
    perimeter = 2 * (shape[0] + shape[1]) * scale
    assert abs(known - expect) <= perimeter + 4


@settings(max_examples=200, deadline=None)
@given(h=st.integers(1, 1000), w=st.integers(1, 1000), angle=st.floats(-4.0, 4.0),
       sx=st.floats(0.05, 8.0), sy=st.floats(0.05, 8.0), shear=st.floats(-0.5, 0.5),
       tx=st.floats(-1e4, 1e4), ty=st.floats(-1e4, 1e4), margin=st.integers(0, 5))
def test_enlarged_canvas_properties(h, w, angle, sx, sy, shear, tx, ty, margin):
    c, s = math.cos(angle), math.sin(angle)
    mat = np.array([[sx * c, -sx * s + shear, tx], [sy * s, sy * c, ty], [0.0, 0.0, 1.0]])
    if abs(np.linalg.det(mat[:2, :2])) < 1e-3:
        return
    mat2, (big_h, big_w) = enlarged_canvas((h, w), mat, margin=margin)
    # only a translation is added
    assert np.array_equal(mat2[:2, :2], mat[:2, :2]) and np.array_equal(mat2[2], [0, 0, 1])
    # every pixel (the corner pixels and their extent) lands inside, margin kept
    ext = np.array([[-0.5, -0.5, 1], [w - 0.5, -0.5, 1], [-0.5, h - 0.5, 1], [w - 0.5, h - 0.5, 1]])
    centres = np.array([[0, 0, 1], [w - 1, 0, 1], [0, h - 1, 1], [w - 1, h - 1, 1]], float)
    e = ext @ mat2[:2].T
    tol = 1e-6 * (1 + np.abs(e).max())
    assert e[:, 0].min() >= margin - 0.5 - tol and e[:, 1].min() >= margin - 0.5 - tol
    assert e[:, 0].max() <= big_w - margin - 0.5 + tol
    assert e[:, 1].max() <= big_h - margin - 0.5 + tol
    t = np.floor(centres @ mat2[:2].T + 0.5)
    assert t.min() >= margin and t[:, 0].max() <= big_w - 1 - margin
    assert t[:, 1].max() <= big_h - 1 - margin
    # and it is the smallest such canvas: the low edge sits on the margin, the high
    # edge within the last pixel
    assert e[:, 0].min() == pytest.approx(margin - 0.5, abs=tol)
    assert e[:, 1].min() == pytest.approx(margin - 0.5, abs=tol)
    assert e[:, 0].max() > big_w - margin - 1.5 - tol or big_w == 1 + 2 * margin
    assert e[:, 1].max() > big_h - margin - 1.5 - tol or big_h == 1 + 2 * margin


def test_rotation_about_centre_composes_like_the_thesis():
    shape = (40, 60)
    m = rotation_about_centre(shape, 0.3)
    centre = np.array([29.5, 19.5, 1.0])
    assert np.allclose(m @ centre, centre)
    assert np.allclose(m[:2, :2], [[math.cos(0.3), math.sin(0.3)], [-math.sin(0.3), math.cos(0.3)]])
    assert np.allclose(rotation_about_centre(shape, 0.3) @ rotation_about_centre(shape, -0.3),
                       np.eye(3))


# --------------------------------------------------------------------------- bad input
GOOD = np.full((5, 6), 254, np.uint8)


@pytest.mark.parametrize("matrix", [
    np.array([[np.nan, 0, 0], [0, 1, 0], [0, 0, 1]]),
    np.array([[1, 0, np.inf], [0, 1, 0], [0, 0, 1]]),
    np.zeros((3, 3)) + np.diag([0, 0, 1]),
    np.array([[1.0, 2.0, 0], [2.0, 4.0, 0], [0, 0, 1]]),      # singular
    np.array([[1.0, 0, 0], [0, 1.0, 0], [0.1, 0, 1]]),        # projective
    np.eye(2),
    [["a", 0, 0], [0, 1, 0], [0, 0, 1]],
])
def test_bad_matrix_raises_input_error(matrix):
    with pytest.raises(InputError, match="matrix"):
        warp_map(GOOD, matrix, (5, 6))
    with pytest.raises(InputError, match="matrix"):
        enlarged_canvas((5, 6), matrix)


@pytest.mark.parametrize("gray", [np.zeros((5, 6)), np.zeros((5, 6, 3), np.uint8),
                                  np.zeros((0, 4), np.uint8), np.zeros(5, np.uint8)])
def test_bad_image_raises_input_error(gray):
    with pytest.raises(InputError, match="uint8"):
        warp_map(gray, np.eye(3), (5, 6))


@pytest.mark.parametrize("kwargs,match", [
    ({"method": "cubic"}, "method"), ({"occupied_thresh": 1.5}, "occupied_thresh"),
    ({"free_thresh": float("nan")}, "free_thresh"), ({"occupied_thresh": True}, "occupied_thresh"),
])
def test_bad_options_raise_input_error(kwargs, match):
    with pytest.raises(InputError, match=match):
        warp_map(GOOD, np.eye(3), (5, 6), **kwargs)


@pytest.mark.parametrize("out_shape", [(0, 5), (5, -1), (2.5, 3), ("a", 3), (3,)])
def test_bad_out_shape_raises_input_error(out_shape):
    with pytest.raises(InputError, match="out_shape"):
        warp_map(GOOD, np.eye(3), out_shape)


def test_size_limits_and_extreme_downscale_are_user_errors():
    with pytest.raises(SizeLimitError):
        enlarged_canvas((1000, 1000), np.diag([100.0, 100.0, 1.0]))
    with pytest.raises(SizeLimitError):
        warp_map(GOOD, np.eye(3), (MAX_OUTPUT_PIXELS, 2))
    with pytest.raises(InputError, match="fast"):
        warp_map(GOOD, np.diag([0.01, 0.01, 1.0]), (2, 2))
    # the fast path handles it
    assert warp_map(GOOD, np.diag([0.01, 0.01, 1.0]), (2, 2), method="fast").shape == (2, 2)
    with pytest.raises(InputError, match="margin"):
        enlarged_canvas((5, 6), np.eye(3), margin=-1)
    assert issubclass(SizeLimitError, MapcalError)


# --------------------------------------------------------------------------- bands and threads
@pytest.mark.parametrize("threads", [1, 2])
def test_banded_and_threaded_solver_equals_literal(monkeypatch, threads):
    # tiny bands: conflicts and holes on band edges, blocks spanning two bands
    import mapcal.warp as warp_module

    monkeypatch.setattr(warp_module.thesis, "_BAND_PIXELS", 97)
    before = cv2.getNumThreads()
    cv2.setNumThreads(threads)
    try:
        for angle, scale in ((31, 0.6), (-100, 1.37), (45, 1.0)):
            gray = office(90, seed=3)
            mat, out_shape = scaled_rotation(gray.shape, angle, scale)
            assert np.array_equal(warp_map(gray, mat, out_shape),
                                  literal_thesis(gray, mat, out_shape))
    finally:
        cv2.setNumThreads(before)
