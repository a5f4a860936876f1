"""Compiled kernels of the keep wall rule: one pass over the source, and the exact per-cell rule.

Both warps spend most of their time, when they shrink a map strongly, on
pixels that cannot change the result: a 4000 x 4000 px plan shrunk to 0.1
gives 275 000 cells, and the thesis rule and the wall scatter would otherwise
visit the 16 M source pixels several times in numpy. These numba kernels
(numba, cached on disk like :mod:`mapcal.nav.jit`; this module is imported
only when the compiled engine runs, see :mod:`mapcal.warp`, Engines, so
``mapcal --help`` and ordinary plans do not load numba; the GIL is
released so that row bands run on the threads cv2 uses) make one pass instead:

- :func:`scan_source` reads the source image eight pixels at a time (a
  ``uint64`` word; a block or word of one gray, the common case on paper and
  in free space, costs one table look-up, a mixed word is classified by
  byte-wise comparisons within the word), ORs the class bits of every 8 x 8
  block (or of its 4 x 4 quarters) and scatters every occupied pixel to the cell
  its centre rounds into
  (the keep rule's "held" cells, same arithmetic as
  :func:`mapcal.warp.walls.held_cell_indices`).
- :func:`window_flags` turns those block bits into the value each output cell
  gets from the block nearest ``A^-1 t`` (``cv2.warpAffine``, nearest): final
  where every claimer's block holds one class, else a mark for the finish.
- :func:`finish_cells` and :func:`resolve_conflicts` resolve the output cells
  the block gather left open by the thesis rule itself (claimers, holes, 3x3
  conflict mean: the same float64 operations, in the same order, as the numpy
  solver in :mod:`mapcal.warp.thesis`); the held cells are already occupied
  (``cv2.subtract`` of the held mask) and skipped eight at a time with the
  final cells.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numpy as np
from numba import njit

from mapcal.warp.classes import CODE_FREE, CODE_UNKNOWN

F = TypeVar("F", bound=Callable[..., Any])


def compiled(fn: F) -> F:
    """``numba.njit(cache=True, nogil=True)``, or without the cache when none can be written."""
    try:
        return cast(F, njit(cache=True, nogil=True)(fn))
    except RuntimeError:  # "cannot cache function ...: no locator available"
        return cast(F, njit(nogil=True)(fn))


def inlined(fn: F) -> F:
    """A helper compiled into its callers (no call, no array reference counting per call)."""
    return cast(F, njit(inline="always", nogil=True)(fn))

#: Class bits of the block summary: free, occupied, unknown, outside the image.
BIT_FREE, BIT_OCCUPIED, BIT_UNKNOWN, BIT_OUTSIDE = 1, 2, 4, 8
#: Gather markers (output grays 0, 205, 254 are final): resolve by the rule, or
#: "free/unknown unless held" (the window holds that class and occupied pixels only);
#: and the mark :func:`finish_cells` leaves on a conflict for :func:`resolve_conflicts`.
MARK_SOLVE, MARK_FREE_OR_WALL, MARK_UNKNOWN_OR_WALL, MARK_CONFLICT = 1, 2, 3, 4
_OCCUPIED, _UNKNOWN, _FREE = 0, 205, 254
#: Margin (source pixels) of :func:`_beyond_image`'s tests, far above float64 noise.
_EDGE_MARGIN = 1e-6
#: Candidate claimers per cell from which :func:`finish_cells` tries :func:`_two_class_cell`.
_TWO_CLASS_FROM = 120
#: Candidates per row from which :func:`_claim_classes` tests them without a branch.
_BRANCH_FREE_FROM = 5
#: The same for :func:`_claims` (its sums: at x0.17, 8 per row, 30 % faster; at x0.3, 5 per
#: row, 13 % slower).
_SUMS_BRANCH_FREE_FROM = 8
_ONES = np.uint64(0x0101010101010101)
#: Lowest and highest set bit of each byte (8 for 0), tables instead of branches.
_LOWEST_BIT = np.array([8] + [(b & -b).bit_length() - 1 for b in range(1, 256)], np.int64)
_HIGHEST_BIT = np.array([-1] + [b.bit_length() - 1 for b in range(1, 256)], np.int64)
_BYTE = np.uint64(0xFF)
_HIGH = np.uint64(0x8080808080808080)
#: The high bits of the four low bytes (pixels 0-3 of a word) and of the four high bytes.
_LEFT, _RIGHT = np.uint64(0x0000000080808080), np.uint64(0x8080808000000000)
_LOW7 = np.uint64(0x7F7F7F7F7F7F7F7F)
#: ``((x >> 7) * _GATHER) >> 56`` gathers the high bit of byte j of x into bit j.
_GATHER = np.uint64(0x0102040810204080)
_U7, _U56 = np.uint64(7), np.uint64(56)
_ALL = np.uint64(0xFFFFFFFFFFFFFFFF)
#: Margin (cells) on an 8 x 8 block's spread of cells, far above float64 noise (the same
#: as mapcal.warp.keep.holds_by_block's, so that a block spans at most 4 x 4 cells).
_SPREAD_MARGIN = 1e-6


@inlined
def _bytes_at_least(x: np.uint64, y: np.uint64) -> np.uint64:
    """The high bit of each byte of ``x`` that is >= the same byte of ``y`` (unsigned).

    Eight comparisons in one word: ``(x | 0x80..) - (y & 0x7f..)`` compares the low seven
    bits of every byte without a borrow crossing bytes (its high bit is set when
    ``x_low >= y_low``), and the bytes' own high bits decide where they differ.
    """
    low = (x | _HIGH) - (y & _LOW7)
    return ((x & ~y) | (~(x ^ y) & low)) & _HIGH


@inlined
def _bytes_within(x: np.uint64, lo: np.uint64, hi: np.uint64) -> np.uint64:
    """The high bit of each byte of ``x`` within ``[lo, hi]`` (both bytes repeated eight times)."""
    return _bytes_at_least(x, lo) & _bytes_at_least(hi, x)


@inlined
def _bytes_in(x: np.uint64, lo: np.uint64, hi: np.uint64, from_0: bool, to_255: bool
              ) -> np.uint64:
    """:func:`_bytes_within`, with one comparison for an interval from 0 or up to 255."""
    if from_0:
        return _bytes_at_least(hi, x)
    if to_255:
        return _bytes_at_least(x, lo)
    return _bytes_within(x, lo, hi)


@inlined
def _row_byte(high_bits: np.uint64) -> np.uint64:
    """The high bits of the eight bytes of a word gathered into one byte (bit j: byte j)."""
    return ((high_bits >> _U7) * _GATHER) >> _U56


@inlined
def _class_bits(occupied: np.uint64, free: np.uint64, unknown: np.uint64) -> int:
    """Class bits of the pixels whose bytes have their high bit set in these masks."""
    zero = np.uint64(0)
    return ((occupied != zero) * BIT_OCCUPIED) | ((free != zero) * BIT_FREE) \
        | ((unknown != zero) * BIT_UNKNOWN)


@compiled
def scan_source(words: np.ndarray, width: int, bits_of_gray: np.ndarray, ranges: np.ndarray,
                fwd: np.ndarray, row0: int, row1: int, blocks: np.ndarray, quarters: bool,
                held: np.ndarray, out_w: int, by_block: bool) -> None:
    """Block class bits and held cells of source rows ``[row0, row1)`` (in place).

    ``words`` is the source (its width padded to a multiple of 8 by repeating the
    last column) viewed as ``uint64``; ``bits_of_gray`` the class bit of each gray;
    ``ranges`` the grays ``[occupied_lo, occupied_hi, free_lo, free_hi]`` of the
    occupied and free classes (each an interval, empty when lo > hi; the other grays
    are unknown: :func:`mapcal.warp.keep.class_ranges`); ``fwd`` the 3x3 forward
    matrix; ``blocks`` (ceil(h/8), W8) gets the OR of the bits of each 8 x 8 block, or
    with ``quarters`` (2 ceil(h/8), 2 W8) of each 4 x 4 block (shape (0, 0): no
    summary, only the held cells);
    ``held``, the (H, W) output cells flattened plus one spare element, gets 255
    where an occupied pixel's centre rounds into a cell. Bands must start on
    multiples of 8 so that no two threads share a block row (held cells are only
    ever set to 255).

    Per 8-row band, one pass along the rows finds the words whose 8 x 8 block is one
    gray (paper, free space: one table look-up for the block); a row word of the
    other blocks is classified eight bytes at a time by comparing against the class
    intervals within the word (one comparison for an interval from 0 or up to 255),
    without branching on the data; a block's class bits come from its rows' class
    masks ORed (over rows 0-3 and 4-7 for the quarters). The blocks holding
    occupied pixels are listed with their 64 occupied bits, then held: with
    ``by_block`` (a block's cells span at most 4 x 4 cells, :func:`mapcal.warp.keep.scan`)
    a block at a time (:func:`_hold_block`), else a row word at a time (:func:`_hold_word`).
    """
    n_words = words.shape[1]
    summary = blocks.shape[0] > 0
    out_h = (held.shape[0] - 1) // out_w
    a, c = fwd[0, 0], fwd[1, 0]
    cu = fwd[0, 2] + 0.5 + 1e-9
    cv = fwd[1, 2] + 0.5 + 1e-9
    # the cells an 8 x 8 block can reach (by_block): its pixels' spread 7 (|a| + |b|) < n - 1
    # gives at most n values of the cell's u (the same for v); the margin covers the float
    # spread a few ulp over it (7 a = 1 - 1e-15 reached 3 cells, not 2)
    span_u = min(int(7.0 * (abs(fwd[0, 0]) + abs(fwd[0, 1])) + _SPREAD_MARGIN) + 2, 4)
    span_v = min(int(7.0 * (abs(fwd[1, 0]) + abs(fwd[1, 1])) + _SPREAD_MARGIN) + 2, 4)
    occupied_lo = np.uint64(min(max(ranges[0], 0), 255)) * _ONES   # an empty interval
    occupied_hi = np.uint64(min(max(ranges[1], 0), 255)) * _ONES   # (lo > hi) holds no byte
    free_lo = np.uint64(min(max(ranges[2], 0), 255)) * _ONES
    free_hi = np.uint64(min(max(ranges[3], 0), 255)) * _ONES
    zero = np.uint64(0)
    ru = np.empty(8)
    rv = np.empty(8)
    mixed = np.empty(n_words, np.uint64)   # per word: 0 iff the block is its first pixel's
    todo = np.empty(n_words, np.int64)     # gray
    occupied_blocks = np.empty(n_words, np.int64)      # k of each block with occupied pixels
    occupied_bits = np.empty(n_words, np.uint64)       # and its pixels, byte r = row r
    # one-sided class intervals (map_server's usual: occupied from gray 0, free up to 255)
    occupied_from_0 = (ranges[0] <= 0) & (ranges[0] <= ranges[1])
    occupied_to_255 = (ranges[1] >= 255) & (ranges[0] <= ranges[1])
    free_from_0 = (ranges[2] <= 0) & (ranges[2] <= ranges[3])
    free_to_255 = (ranges[3] >= 255) & (ranges[2] <= ranges[3])
    for v0 in range(row0, row1, 8):
        rows = min(8, row1 - v0)
        for r in range(8):   # the rows past row1 too (for _hold_block's corners)
            ru[r] = fwd[0, 1] * float(v0 + r) + cu
            rv[r] = fwd[1, 1] * float(v0 + r) + cv
        first = words[v0]
        if rows == 8:   # the block is one gray iff the OR and the AND of its rows are its fill
            r1, r2, r3 = words[v0 + 1], words[v0 + 2], words[v0 + 3]
            r4, r5, r6, r7 = words[v0 + 4], words[v0 + 5], words[v0 + 6], words[v0 + 7]
            for k in range(n_words):   # (one pass, vectorised: 2x faster than row by row)
                fill = (first[k] & _BYTE) * _ONES
                mixed[k] = ((first[k] | r1[k] | r2[k] | r3[k] | r4[k] | r5[k] | r6[k] | r7[k])
                            ^ fill) \
                    | ((first[k] & r1[k] & r2[k] & r3[k] & r4[k] & r5[k] & r6[k] & r7[k]) ^ fill)
        else:
            for k in range(n_words):
                mixed[k] = first[k] ^ ((first[k] & _BYTE) * _ONES)
            for r in range(1, rows):
                row = words[v0 + r]
                for k in range(n_words):
                    mixed[k] |= row[k] ^ ((first[k] & _BYTE) * _ONES)
        if summary:
            top = blocks[v0 >> 2] if quarters else blocks[v0 >> 3]   # quarters: 4 x 4 blocks,
            bottom = blocks[(v0 >> 2) + 1] if quarters else top        # the band's two rows
        n_todo = 0
        n_occupied = 0
        for k in range(n_words):
            acc = bits_of_gray[first[k] & _BYTE]
            if summary and quarters:
                top[2 * k] = top[2 * k + 1] = bottom[2 * k] = bottom[2 * k + 1] = acc
            elif summary:
                top[k] = acc
            todo[n_todo] = k   # the mixed blocks, and the (rare) ones of one occupied gray
            n_todo += (mixed[k] != zero) | (acc & BIT_OCCUPIED != 0)
        for i in range(n_todo):
            k = todo[i]
            pixels = zero
            # the high bit of each byte (pixel) of each class, ORed over rows 0-3 and 4-7
            occupied_top = free_top = unknown_top = zero
            occupied_bottom = free_bottom = unknown_bottom = zero
            # two loops, so that the held-only scan's stays as short (the fast warp's)
            for r in range(0 if summary else rows):
                occupied = _bytes_in(words[v0 + r, k], occupied_lo, occupied_hi,
                                     occupied_from_0, occupied_to_255)
                pixels |= _row_byte(occupied) << np.uint64(8 * r)
            for r in range(rows if summary else 0):
                y = words[v0 + r, k]
                occupied = _bytes_in(y, occupied_lo, occupied_hi, occupied_from_0,
                                     occupied_to_255)
                pixels |= _row_byte(occupied) << np.uint64(8 * r)
                free = _bytes_in(y, free_lo, free_hi, free_from_0, free_to_255)
                unknown = ~(occupied | free) & _HIGH
                if r < 4:
                    occupied_top |= occupied
                    free_top |= free
                    unknown_top |= unknown
                else:
                    occupied_bottom |= occupied
                    free_bottom |= free
                    unknown_bottom |= unknown
            occupied_blocks[n_occupied] = k
            occupied_bits[n_occupied] = pixels
            n_occupied += pixels != zero
            if summary and quarters:
                top[2 * k] = _class_bits(occupied_top & _LEFT, free_top & _LEFT,
                                         unknown_top & _LEFT)
                top[2 * k + 1] = _class_bits(occupied_top & _RIGHT, free_top & _RIGHT,
                                             unknown_top & _RIGHT)
                bottom[2 * k] = _class_bits(occupied_bottom & _LEFT, free_bottom & _LEFT,
                                            unknown_bottom & _LEFT)
                bottom[2 * k + 1] = _class_bits(occupied_bottom & _RIGHT,
                                                free_bottom & _RIGHT, unknown_bottom & _RIGHT)
            elif summary:
                top[k] = _class_bits(occupied_top | occupied_bottom, free_top | free_bottom,
                                     unknown_top | unknown_bottom)
        for i in range(n_occupied):
            u0 = 8 * occupied_blocks[i]
            pixels = occupied_bits[i]
            if u0 + 8 > width:   # the padding columns are not pixels
                pixels &= _ONES * np.uint64((1 << (width - u0)) - 1)
            if by_block:
                _hold_block(held, out_w, out_h, u0, pixels, ru, rv, fwd, span_u, span_v)
                continue
            for r in range(rows):
                row_bits = int((pixels >> np.uint64(8 * r)) & _BYTE)
                if row_bits:
                    _hold_word(held, out_w, out_h, u0, row_bits, ru[r], rv[r], a, c)


@inlined
def _hold_block(held: np.ndarray, out_w: int, out_h: int, u0: int, pixels: np.uint64,
                ru: np.ndarray, rv: np.ndarray, fwd: np.ndarray, span_u: int, span_v: int
                ) -> None:
    """Hold the cells of the occupied pixels of the 8 x 8 block at column ``u0`` (bit
    ``8 r + j`` of ``pixels``: pixel ``u0 + j`` of the band's row r; ``ru``, ``rv`` the
    rows' offsets, as in :func:`_hold_word`) when its 64 pixels span at most 4 x 4 cells.

    The cell of every pixel, by the same arithmetic as :func:`_hold_word`, is ORed as a
    bit of a 4 x 4 set around the block's lowest cell (the cell index is monotone in u
    and in v, so the lowest is at the corner the matrix's signs give), without a branch
    on the pixels; then one store per cell the block can reach (``span_u`` x ``span_v``,
    2 x 2 when shrinking to 0.1; the spare element takes those not in the set), again
    without a branch: 4 stores instead of one per occupied row word (up to 8 each).
    """
    a, b, c, d = fwd[0, 0], fwd[0, 1], fwd[1, 0], fwd[1, 1]
    sink = held.shape[0] - 1
    low_u = math.floor(a * float(u0 + (0 if a >= 0.0 else 7)) + ru[0 if b >= 0.0 else 7])
    low_v = math.floor(c * float(u0 + (0 if c >= 0.0 else 7)) + rv[0 if d >= 0.0 else 7])
    cells = 0
    for r in range(8):
        row_bits = int((pixels >> np.uint64(8 * r)) & _BYTE)
        for j in range(8):
            tu = math.floor(a * float(u0 + j) + ru[r]) - low_u
            tv = math.floor(c * float(u0 + j) + rv[r]) - low_v
            cells |= ((row_bits >> j) & 1) << (4 * tu + tv)
    if span_u == 2 and span_v == 2:   # (shrinking to below 0.11-0.14: the stores unrolled)
        u0_in, u1_in = (low_u >= 0) & (low_u < out_w), (low_u >= -1) & (low_u < out_w - 1)
        v0_in, v1_in = (low_v >= 0) & (low_v < out_h), (low_v >= -1) & (low_v < out_h - 1)
        first = low_v * out_w + low_u
        held[sink + (cells & 1 == 1) * u0_in * v0_in * (first - sink)] = 255
        held[sink + ((cells >> 1) & 1 == 1) * u0_in * v1_in * (first + out_w - sink)] = 255
        held[sink + ((cells >> 4) & 1 == 1) * u1_in * v0_in * (first + 1 - sink)] = 255
        held[sink + ((cells >> 5) & 1 == 1) * u1_in * v1_in * (first + out_w + 1 - sink)] = 255
        return
    for du in range(span_u):
        for dv in range(span_v):
            tu = low_u + du
            tv = low_v + dv
            ok = ((cells >> (4 * du + dv)) & 1 == 1) & (tu >= 0) & (tu < out_w) & (tv >= 0) \
                & (tv < out_h)
            held[sink + ok * (tv * out_w + tu - sink)] = 255


@inlined
def _hold_word(held: np.ndarray, out_w: int, out_h: int, u0: int, occupied: int,
               ru: float, rv: float, a: float, c: float) -> None:
    """Hold the cells of the occupied pixels ``u0 + j`` (bit j of ``occupied``, nonzero;
    the caller clears the bits of padding columns) of a row.

    ``held`` is the (out_h, out_w) output cells flattened plus a spare element, the
    sink of the stores of the pixels left out (not occupied, or mapped off the output).
    The cell of pixel u, ``floor(a u + ru), floor(c u + rv)``, is monotone in u along
    each axis (float rounding is monotone), so when the first and the last occupied pixel
    fall in one cell all the pixels between do too: one store (most words when shrinking
    strongly); else eight, with no branch.
    """
    sink = held.shape[0] - 1
    lo = _LOWEST_BIT[occupied]
    hi = _HIGHEST_BIT[occupied]
    tu0 = math.floor(a * float(u0 + lo) + ru)
    tv0 = math.floor(c * float(u0 + lo) + rv)
    tu1 = math.floor(a * float(u0 + hi) + ru)
    tv1 = math.floor(c * float(u0 + hi) + rv)
    if tu0 == tu1 and tv0 == tv1:
        ok = (tu0 >= 0) & (tu0 < out_w) & (tv0 >= 0) & (tv0 < out_h)
        held[sink + ok * (tv0 * out_w + tu0 - sink)] = 255
        return
    for j in range(8):
        tu = math.floor(a * float(u0 + j) + ru)
        tv = math.floor(c * float(u0 + j) + rv)
        ok = ((occupied >> j) & 1 == 1) & (tu >= 0) & (tu < out_w) & (tv >= 0) & (tv < out_h)
        held[sink + ok * (tv * out_w + tu - sink)] = 255


@compiled
def finish_cells(out: np.ndarray, out_words: np.ndarray, gray: np.ndarray,
                 code_of_gray: np.ndarray, gray_of_gray: np.ndarray, fwd: np.ndarray,
                 inv: np.ndarray, axes: np.ndarray, holes: bool, blocks: np.ndarray,
                 shift: int, ranges: np.ndarray, conflicts: np.ndarray, row0: int,
                 row1: int) -> int:
    """Final gray of output rows ``[row0, row1)`` of the block gather ``out`` (in place).

    Returns the number of :data:`MARK_CONFLICT` cells left; ``conflicts`` gets their
    flat indices (all of them when the number is at most its length).

    ``out`` (H, W) is the gather with the held cells already occupied (0);
    ``out_words`` its whole 8-byte words viewed as ``uint64`` (``out``'s buffer must
    start on a word), read to skip eight final cells at a time. The marked cells:
    :data:`MARK_SOLVE` cells get the thesis rule (:mod:`mapcal.warp.thesis`) unless
    the blocks (``blocks``, side ``1 << shift``, from :func:`scan_source`) that hold
    their candidate claimers have one class besides occupied; those, and the
    "or wall" markers, are that class X, unless ``holes`` (some cells may have no
    claimer, :func:`mapcal.warp.keep.covers_every_cell` false) and the four source
    pixels around ``A^-1 t`` are not all X: then the cell is X if it has a claimer,
    else the rule decides (a hole: bilinear). A hole whose four neighbours are all X
    is X by the rule too (a convex mix of X's grays is an X gray), so the claimer
    test runs only next to walls. ``axes`` is ``[[offset, low, high] for u, for v]``
    of the candidate claimers.

    Without holes, two more cases skip the per-candidate rule. The pixel nearest
    ``A^-1 t`` claims the cell (it lies in the disc of diameter sqrt(2) that the
    claimers' parallelogram holds), so:

    - at the footprint's edge (candidates beyond the image) a cell whose parallelogram
      lies beyond the image is a hole (:func:`_beyond_image`), and one whose nearest pixel
      is in the image has a claimer, so it is decided as if inside (one class X in its
      in-image blocks: X);
    - a cell whose blocks hold free and unknown pixels is its nearest pixel's class
      unless a candidate of the other class claims it, tested only in the blocks
      holding that class (:func:`_two_class_cell`, for cells of >=
      :data:`_TWO_CLASS_FROM` candidates).

    Every step is compiled into the loop (no call): with a call on even a rare path,
    numba's handling of the array arguments made every cell of the loop about twice as
    slow, so a conflict is only marked :data:`MARK_CONFLICT`, for
    :func:`resolve_conflicts`.
    """
    height, width = out.shape
    if out_words.shape[0] != height * width // 8:
        raise ValueError("finish_cells: out_words must be out's whole 8-byte words")
    flat = out.reshape(-1)
    gray_h, gray_w = gray.shape
    n_conflicts = 0
    low_mark = np.uint64(MARK_SOLVE) * _ONES
    # the nearest-pixel test pays where the candidates are many (x0.1: 196; at x0.3, 25,
    # it was 5 % slower than testing them all)
    two_class = not holes and (axes[0, 2] - axes[0, 1] + 1) * (axes[1, 2] - axes[1, 1] + 1) \
        >= _TWO_CLASS_FROM
    high_mark = np.uint64(MARK_UNKNOWN_OR_WALL) * _ONES
    for tv in range(row0, row1):
        base = tv * width
        i = base
        stop = base + width
        while i < stop:
            if (i & 7) == 0 and i + 8 <= stop \
                    and _bytes_within(out_words[i >> 3], low_mark, high_mark) == np.uint64(0):
                i += 8   # eight final cells
                continue
            mark = flat[i]
            if mark < MARK_SOLVE or mark > MARK_UNKNOWN_OR_WALL:
                i += 1
                continue
            tu = i - base
            if mark == MARK_SOLVE:   # the gather's window was wide: look at the claimers' blocks
                near, leaves = _claimer_blocks(float(tu), float(tv), blocks, shift, gray_h,
                                               gray_w, inv, axes)
                other = near & (BIT_FREE | BIT_UNKNOWN)
                single = (other == BIT_FREE) | (other == BIT_UNKNOWN)
                if leaves and not holes:   # the footprint's edge
                    pu = inv[0, 0] * tu + inv[0, 1] * tv + inv[0, 2]
                    pv = inv[1, 0] * tu + inv[1, 1] * tv + inv[1, 2]
                    if _beyond_image(float(tu), float(tv), inv, gray_h, gray_w):
                        flat[i] = _hole_gray(pu, pv, gray, gray_of_gray)   # no claimer
                        i += 1
                        continue
                    # without holes the pixel nearest A^-1 t claims the cell (it lies in the
                    # disc of diameter sqrt(2) the claimers' parallelogram holds)
                    qu, qv = math.floor(pu + 0.5), math.floor(pv + 0.5)
                    if (qu >= 0) & (qu < gray_w) & (qv >= 0) & (qv < gray_h):
                        leaves = False   # it has a claimer (and claimers are the image's)
                    elif other == BIT_UNKNOWN and single and not (
                            -0.5 <= pu <= gray_w - 0.5 and -0.5 <= pv <= gray_h - 0.5):
                        flat[i] = _UNKNOWN   # claimed by unknown, or a hole outside
                        i += 1
                        continue
                if leaves or not single:
                    value = MARK_SOLVE
                    if two_class and not leaves:   # free and unknown blocks: the nearest pixel
                        value = _two_class_cell(tu, tv, gray, ranges, blocks, shift, fwd,
                                                inv, axes)
                    if value == MARK_SOLVE:
                        value = _thesis_cell(tu, tv, gray, ranges, gray_of_gray, fwd, inv,
                                             axes)
                    flat[i] = value
                    if value == MARK_CONFLICT:   # listed while the list has room
                        if n_conflicts < conflicts.shape[0]:
                            conflicts[n_conflicts] = i
                        n_conflicts += 1
                    i += 1
                    continue
                mark = MARK_FREE_OR_WALL if other == BIT_FREE else MARK_UNKNOWN_OR_WALL
            code = CODE_FREE if mark == MARK_FREE_OR_WALL else CODE_UNKNOWN
            value = _FREE if mark == MARK_FREE_OR_WALL else _UNKNOWN
            if holes:   # are the four pixels around A^-1 t (edges replicated) all of class X?
                pu = inv[0, 0] * tu + inv[0, 1] * tv + inv[0, 2]
                pv = inv[1, 0] * tu + inv[1, 1] * tv + inv[1, 2]
                ua, ub, va, vb, _, _ = _bilinear_corners(pu, pv, gray_h, gray_w)
                if ((code_of_gray[gray[va, ua]] != code) | (code_of_gray[gray[va, ub]] != code)
                        | (code_of_gray[gray[vb, ua]] != code)
                        | (code_of_gray[gray[vb, ub]] != code)) \
                        and _claims(float(tu), float(tv), gray, fwd, inv, axes, False)[0] == 0:
                    value = _thesis_cell(tu, tv, gray, ranges, gray_of_gray, fwd, inv,
                                         axes)
            flat[i] = value
            i += 1
    return n_conflicts


@compiled
def window_flags(blocks: np.ndarray, pad: int, holes: bool, out: np.ndarray) -> None:
    """The gather's value for each block: of the OR of the class bits over the
    (2 pad + 1)^2 blocks around it, ``blocks`` (h, w) padded by ``pad`` blocks of
    :data:`BIT_OUTSIDE` on every side; ``out`` has shape (h + 2 pad, w + 2 pad).

    The values (:mod:`mapcal.warp.keep`): a window of one class X of free / unknown besides
    occupied pixels is X's gray without ``holes`` (every cell has a claimer: the cell is X
    unless held, and the held cells are written over it) and "X or wall"
    (:data:`MARK_FREE_OR_WALL`, :data:`MARK_UNKNOWN_OR_WALL`) with them, for the hole test
    of :func:`finish_cells`; a window wholly outside the image is unknown; any other is
    :data:`MARK_SOLVE`.

    Every loop runs over whole rows with its own index as the only subscript, and the
    values are selects, not a table: numba checks an index such as ``i - 2`` for being
    negative and a table look-up is a gather, and either kept the loop scalar (on 254 k
    bytes, a 5-term OR over ``i - 2 .. i + 2`` took 512 us, 15x five vectorised ORs; a
    16-entry table 97 us against 4.5 us of selects). cv2's shifted ORs and table took
    0.25-0.30 ms at x0.1 in the warp, waking its threads ten times; this takes 0.11 ms.
    """
    h, w = blocks.shape
    rows, width = out.shape
    if rows != h + 2 * pad or width != w + 2 * pad:   # (numba checks no bounds)
        raise ValueError("window_flags: out must have shape (h + 2 pad, w + 2 pad)")
    outside = np.uint8(BIT_OUTSIDE)
    line = np.full(w + 4 * pad, outside, np.uint8)   # a block row between 2 pad outside
    inner = line[2 * pad:]
    span = 2 * pad + 1
    across = np.empty((span, width), np.uint8)   # the OR along rows of the last span rows
    window = np.empty(width, np.uint8)
    free_or_wall = np.uint8(MARK_FREE_OR_WALL if holes else _FREE)
    unknown_or_wall = np.uint8(MARK_UNKNOWN_OR_WALL if holes else _UNKNOWN)
    for q in range(rows + 2 * pad):   # out's row q - pad (beyond out for q < pad or past rows)
        dst = across[q % span]
        if q < 2 * pad or q >= h + 2 * pad:   # a row of outside blocks
            for i in range(width):
                dst[i] = outside
        else:
            row = blocks[q - 2 * pad]
            for i in range(w):
                inner[i] = row[i]
            for i in range(width):
                dst[i] = line[i]
            for d in range(1, span):
                shifted = line[d:]
                for i in range(width):
                    dst[i] = dst[i] | shifted[i]
        if q < 2 * pad:
            continue
        v = q - 2 * pad   # out's row v: the OR of rows v - pad .. v + pad along columns
        first = across[0]
        for i in range(width):
            window[i] = first[i]
        for r in range(1, span):
            below = across[r]
            for i in range(width):
                window[i] = window[i] | below[i]
        dst = out[v]
        for i in range(width):
            bits = window[i]
            one_class = (bits & (BIT_FREE | BIT_UNKNOWN | BIT_OUTSIDE))
            wall = (bits & BIT_OCCUPIED) != 0
            value = np.uint8(MARK_SOLVE)
            value = np.uint8(_UNKNOWN) if bits == BIT_OUTSIDE else value
            value = (free_or_wall if wall else np.uint8(_FREE)) if one_class == BIT_FREE \
                else value
            value = (unknown_or_wall if wall else np.uint8(_UNKNOWN)) \
                if one_class == BIT_UNKNOWN else value
            dst[i] = value


@inlined
def _claimer_blocks(tu: float, tv: float, blocks: np.ndarray, shift: int, height: int,
                    width: int, inv: np.ndarray, axes: np.ndarray) -> tuple[int, int]:
    """OR of the class bits (without :data:`BIT_OUTSIDE`) of the blocks (side ``1 << shift``
    pixels) holding the candidate claimers inside the (height, width) image of cell
    (tu, tv) (:func:`_claims`' window), and whether that window leaves the image."""
    pu = inv[0, 0] * tu + inv[0, 1] * tv + inv[0, 2]
    pv = inv[1, 0] * tu + inv[1, 1] * tv + inv[1, 2]
    u0 = int(math.floor(pu + axes[0, 0]) + axes[0, 1])
    u1 = int(math.floor(pu + axes[0, 0]) + axes[0, 2])
    v0 = int(math.floor(pv + axes[1, 0]) + axes[1, 1])
    v1 = int(math.floor(pv + axes[1, 0]) + axes[1, 2])
    leaves = (u0 < 0) | (v0 < 0) | (u1 >= width) | (v1 >= height)
    bits = 0
    for bv in range(max(v0, 0) >> shift, (min(v1, height - 1) >> shift) + 1):
        for bu in range(max(u0, 0) >> shift, (min(u1, width - 1) >> shift) + 1):
            bits |= blocks[bv, bu]
    return bits & ~BIT_OUTSIDE, leaves


@inlined
def _beyond_image(tu: float, tv: float, inv: np.ndarray, height: int, width: int) -> bool:
    """Whether the source region whose pixel centres claim cell (tu, tv), the parallelogram
    ``A^-1 (t + [-1/2, 1/2)^2)``, lies beyond one side of the pixel centres' hull
    ``[0, w - 1] x [0, h - 1]`` (by :data:`_EDGE_MARGIN`): then no pixel claims the cell."""
    left = right = above = below = True
    for corner in range(4):
        du = -0.5 if corner & 1 else 0.5
        dv = -0.5 if corner & 2 else 0.5
        pu = inv[0, 0] * (tu + du) + inv[0, 1] * (tv + dv) + inv[0, 2]
        pv = inv[1, 0] * (tu + du) + inv[1, 1] * (tv + dv) + inv[1, 2]
        left &= pu < -_EDGE_MARGIN
        right &= pu > width - 1 + _EDGE_MARGIN
        above &= pv < -_EDGE_MARGIN
        below &= pv > height - 1 + _EDGE_MARGIN
    return left | right | above | below


@inlined
def _candidates(tu: float, tv: float, height: int, width: int, fwd: np.ndarray,
                inv: np.ndarray, axes: np.ndarray) -> tuple[int, int, int, int, int, int, float,
                                                            float, float, float]:
    """The candidate claimers of cell (tu, tv) inside the image: ``base_u, base_v`` and the
    offset ranges ``kx0..kx1``, ``ky0..ky1``; the offsets ``du0, dv0`` of candidate (0, 0)
    from the cell's low edges (plus the rounding half); and ``p = A^-1 t``."""
    pu = inv[0, 0] * tu + inv[0, 1] * tv + inv[0, 2]
    pv = inv[1, 0] * tu + inv[1, 1] * tv + inv[1, 2]
    base_u = math.floor(pu + axes[0, 0])
    base_v = math.floor(pv + axes[1, 0])
    du0 = fwd[0, 0] * base_u + fwd[0, 1] * base_v + (fwd[0, 2] + 0.5 + 1e-9) - tu
    dv0 = fwd[1, 0] * base_u + fwd[1, 1] * base_v + (fwd[1, 2] + 0.5 + 1e-9) - tv
    bu, bv = int(base_u), int(base_v)
    return (bu, bv, max(int(axes[0, 1]), -bu), min(int(axes[0, 2]), width - 1 - bu),
            max(int(axes[1, 1]), -bv), min(int(axes[1, 2]), height - 1 - bv), du0, dv0, pu, pv)


@inlined
def _class_bit(g: int, occupied_lo: int, occupied_hi: int, free_lo: int, free_hi: int) -> int:
    """Class bit of gray ``g`` by the class intervals (:func:`mapcal.warp.keep.class_ranges`)."""
    if (g >= occupied_lo) & (g <= occupied_hi):
        return BIT_OCCUPIED
    return BIT_FREE if (g >= free_lo) & (g <= free_hi) else BIT_UNKNOWN


@inlined
def _claim_classes(tu: float, tv: float, gray: np.ndarray, ranges: np.ndarray,
                   fwd: np.ndarray, inv: np.ndarray, axes: np.ndarray
                   ) -> tuple[int, float, float]:
    """Class bits (1 << code) of the claimers of cell (tu, tv) (0: none), and ``A^-1 t``.

    ``ranges`` are the grays ``[occupied_lo, occupied_hi, free_lo, free_hi]``
    (:func:`mapcal.warp.keep.class_ranges`). The claim test of :func:`_claims`
    (``floor(d) == 0`` is ``0 <= d < 1``) and the class by comparisons; along rows of
    :data:`_BRANCH_FREE_FROM` candidates or more without a branch (a strong shrink's
    50-200 candidates: 1.5-2x faster than testing each; on rows of 2-4, 5-10 % slower).
    """
    height, width = gray.shape
    bu, bv, kx0, kx1, ky0, ky1, du0, dv0, pu, pv = _candidates(tu, tv, height, width, fwd, inv,
                                                               axes)
    occupied_lo, occupied_hi, free_lo, free_hi = ranges[0], ranges[1], ranges[2], ranges[3]
    classes = 0
    for ky in range(ky0, ky1 + 1):
        row = gray[bv + ky]
        along_u = fwd[0, 1] * ky
        along_v = fwd[1, 1] * ky
        if kx1 - kx0 + 1 < _BRANCH_FREE_FROM:   # a few candidates: test each
            for kx in range(kx0, kx1 + 1):
                du = du0 + (fwd[0, 0] * kx + along_u)
                dv = dv0 + (fwd[1, 0] * kx + along_v)
                if (du >= 0.0) & (du < 1.0) & (dv >= 0.0) & (dv < 1.0):
                    g = row[bu + kx]
                    classes |= _class_bit(g, occupied_lo, occupied_hi, free_lo, free_hi)
            continue
        for kx in range(kx0, kx1 + 1):
            du = du0 + (fwd[0, 0] * kx + along_u)
            dv = dv0 + (fwd[1, 0] * kx + along_v)
            g = row[bu + kx]
            bit = _class_bit(g, occupied_lo, occupied_hi, free_lo, free_hi)
            classes |= bit if (du >= 0.0) & (du < 1.0) & (dv >= 0.0) & (dv < 1.0) else 0
    return classes, pu, pv


@inlined
def _claims(tu: float, tv: float, gray: np.ndarray, fwd: np.ndarray, inv: np.ndarray,
            axes: np.ndarray, sixteen: bool) -> tuple[int, int]:
    """Count and gray sum of the claimers of cell (tu, tv).

    ``sixteen`` (the caller's, for all its cells, and only when ``axes`` give rows of at
    most 16 candidates: a longer row would lose those past 16): the candidates of a row
    are tested as 16, those past the row's end left out, a loop of a fixed length that
    the compiler turns into vector operations (x0.1, 14 per row: 2.5x faster; for rows
    of 8 or fewer, slower).
    """
    height, width = gray.shape
    bu, bv, kx0, kx1, ky0, ky1, du0, dv0, _, _ = _candidates(tu, tv, height, width, fwd, inv,
                                                             axes)
    count = 0
    total = 0
    if sixteen:
        last = width - 1 - bu   # the row's last pixel (kx1 <= last)
        for ky in range(ky0, ky1 + 1):
            row = gray[bv + ky]
            along_u = fwd[0, 1] * ky
            along_v = fwd[1, 1] * ky
            for k in range(16):
                kx = kx0 + k
                du = du0 + (fwd[0, 0] * kx + along_u)
                dv = dv0 + (fwd[1, 0] * kx + along_v)
                claims = (kx <= kx1) & (du >= 0.0) & (du < 1.0) & (dv >= 0.0) & (dv < 1.0)
                count += claims
                total += row[bu + min(kx, last)] * claims
        return count, total
    for ky in range(ky0, ky1 + 1):
        row = gray[bv + ky]
        if kx1 - kx0 + 1 < _SUMS_BRANCH_FREE_FROM:   # a few candidates: test each
            for kx in range(kx0, kx1 + 1):
                du = du0 + (fwd[0, 0] * kx + fwd[0, 1] * ky)
                dv = dv0 + (fwd[1, 0] * kx + fwd[1, 1] * ky)
                if (du >= 0.0) & (du < 1.0) & (dv >= 0.0) & (dv < 1.0):
                    count += 1
                    total += row[bu + kx]
            continue
        for kx in range(kx0, kx1 + 1):
            du = du0 + (fwd[0, 0] * kx + fwd[0, 1] * ky)
            dv = dv0 + (fwd[1, 0] * kx + fwd[1, 1] * ky)
            claims = (du >= 0.0) & (du < 1.0) & (dv >= 0.0) & (dv < 1.0)
            count += claims
            total += row[bu + kx] * claims
    return count, total


@inlined
def _two_class_cell(tu: int, tv: int, gray: np.ndarray, ranges: np.ndarray,
                    blocks: np.ndarray, shift: int, fwd: np.ndarray, inv: np.ndarray,
                    axes: np.ndarray) -> int:
    """The thesis rule for a cell that is not held, has no holes around it and whose
    nearest pixel (``A^-1 t`` rounded) is in the image, with its candidates (those in the
    image) in blocks of free and unknown (and occupied) pixels; :data:`MARK_SOLVE` when
    this cannot tell (left to :func:`_thesis_cell`).

    Without holes the pixel nearest ``A^-1 t`` claims the cell (:func:`finish_cells`), so
    its class X is one of the claimers'; the cell is X unless a pixel of the other class
    claims it too (a conflict), and only the candidates in blocks holding that class are
    tested (next to walls, one or two of the nine blocks), stopping at the first.
    """
    height, width = gray.shape
    bu, bv, kx0, kx1, ky0, ky1, du0, dv0, pu, pv = _candidates(float(tu), float(tv), height,
                                                               width, fwd, inv, axes)
    occupied_lo, occupied_hi, free_lo, free_hi = ranges[0], ranges[1], ranges[2], ranges[3]
    nearest = _class_bit(gray[int(math.floor(pv + 0.5)), int(math.floor(pu + 0.5))],
                         occupied_lo, occupied_hi, free_lo, free_hi)
    if nearest == BIT_OCCUPIED:   # float noise between the held and the claim arithmetic
        return MARK_SOLVE
    wanted = (BIT_FREE | BIT_UNKNOWN) & ~nearest
    size = 1 << shift
    for block_v in range((bv + ky0) >> shift, ((bv + ky1) >> shift) + 1):
        for block_u in range((bu + kx0) >> shift, ((bu + kx1) >> shift) + 1):
            if not blocks[block_v, block_u] & wanted:
                continue
            first_v, first_u = block_v * size, block_u * size   # the block's first pixel
            for ky in range(max(ky0, first_v - bv), min(ky1, first_v + size - 1 - bv) + 1):
                row = gray[bv + ky]
                for kx in range(max(kx0, first_u - bu), min(kx1, first_u + size - 1 - bu) + 1):
                    du = du0 + (fwd[0, 0] * kx + fwd[0, 1] * ky)
                    dv = dv0 + (fwd[1, 0] * kx + fwd[1, 1] * ky)
                    if (du >= 0.0) & (du < 1.0) & (dv >= 0.0) & (dv < 1.0) \
                            and _class_bit(row[bu + kx], occupied_lo, occupied_hi, free_lo,
                                           free_hi) == wanted:
                        return MARK_CONFLICT
    return _FREE if nearest == BIT_FREE else _UNKNOWN


@inlined
def _thesis_cell(tu: int, tv: int, gray: np.ndarray, ranges: np.ndarray,
                 gray_of_gray: np.ndarray, fwd: np.ndarray, inv: np.ndarray,
                 axes: np.ndarray) -> int:
    """The thesis rule for one output cell (see :mod:`mapcal.warp.thesis`), or
    :data:`MARK_CONFLICT` for a conflict (claimers of several classes)."""
    classes, pu, pv = _claim_classes(float(tu), float(tv), gray, ranges, fwd, inv, axes)
    if classes == 0:
        return _hole_gray(pu, pv, gray, gray_of_gray)
    if classes & (classes - 1):   # claimers of several classes: left to resolve_conflicts
        return MARK_CONFLICT
    return _OCCUPIED if classes == BIT_OCCUPIED else (_FREE if classes == BIT_FREE else _UNKNOWN)


@compiled
def resolve_conflicts(out: np.ndarray, cells: np.ndarray, gray: np.ndarray,
                      gray_of_gray: np.ndarray, fwd: np.ndarray, inv: np.ndarray,
                      axes: np.ndarray) -> None:
    """The :data:`MARK_CONFLICT` cells (flat indices ``cells``) of ``out`` (in place; after
    :func:`finish_cells`): the mean gray of the claimers of the 3x3 block around each
    (the thesis rule 3). Apart from the loop of :func:`finish_cells` because a call on
    its rare path cost that loop's every cell (numba's argument handling)."""
    height, width = out.shape
    flat = out.reshape(-1)
    sixteen = 8 < axes[0, 2] - axes[0, 1] + 1 <= 16   # rows of 9-16 candidates (_claims)
    for n in range(cells.shape[0]):
        i = cells[n]
        tv = i // width
        tu = i - tv * width
        total = 0
        number = 0
        for dv in range(-1, 2):
            for du in range(-1, 2):
                nu, nv = tu + du, tv + dv
                if 0 <= nu < width and 0 <= nv < height:
                    count, gray_sum = _claims(float(nu), float(nv), gray, fwd, inv, axes,
                                              sixteen)
                    total += gray_sum
                    number += count
        flat[i] = gray_of_gray[min(max((2 * total + number) // (2 * number), 0), 255)]


@inlined
def _hole_gray(pu: float, pv: float, gray: np.ndarray, gray_of_gray: np.ndarray) -> int:
    """Gray of a cell no pixel claims, ``p = A^-1 t``: bilinear inside the image's extent
    (edges replicated), unknown outside it (the thesis rule 1)."""
    height, width = gray.shape
    if not (-0.5 <= pu <= width - 0.5 and -0.5 <= pv <= height - 0.5):
        return _UNKNOWN
    ua, ub, va, vb, wu, wv = _bilinear_corners(pu, pv, height, width)
    top = (1.0 - wu) * float(gray[va, ua]) + wu * float(gray[va, ub])
    bottom = (1.0 - wu) * float(gray[vb, ua]) + wu * float(gray[vb, ub])
    value = (1.0 - wv) * top + wv * bottom
    return int(gray_of_gray[min(max(int(math.floor(value + 0.5)), 0), 255)])


@inlined
def _bilinear_corners(pu: float, pv: float, height: int, width: int
                      ) -> tuple[int, int, int, int, float, float]:
    """The columns ``ua, ub``, rows ``va, vb`` (edges replicated) and weights ``wu, wv`` of
    the bilinear interpolation at source point ``(pu, pv)`` (the thesis' hole filling)."""
    u0, v0 = math.floor(pu), math.floor(pv)
    ua, ub = min(max(int(u0), 0), width - 1), min(max(int(u0) + 1, 0), width - 1)
    va, vb = min(max(int(v0), 0), height - 1), min(max(int(v0) + 1, 0), height - 1)
    return ua, ub, va, vb, pu - u0, pv - v0
