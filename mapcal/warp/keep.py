"""The keep wall rule at the speed of cv2.warpAffine, exactly (no cell gained or lost).

:func:`held_mask` is :func:`mapcal.warp.walls.wall_cells` in one compiled
pass over the source (:func:`mapcal.warp.kernels.scan_source`); both warps
write its cells as occupied.

:func:`warp_thesis_keep` is ``warp_thesis`` followed by the keep rule, for
warps that shrink (``warp_map`` uses it when :func:`shrinks`; when enlarging,
most cells are holes and ``warp_thesis`` then :func:`held_mask` is faster).
Its shortcut: a cell whose claimers (and bilinear neighbours) all lie in a
window holding one class X of free / unknown plus occupied pixels is X by
the thesis rule when it has a claimer and none of them is occupied, and
occupied by the keep rule when one is - so only the held mask decides it,
and the thesis solver (3x3 conflict means, holes) runs only where free meets
unknown, near the image edge, or in a cell without a claimer (and, without
holes, mostly not even there: the pixel nearest ``A^-1 t`` claims the cell, see
:func:`mapcal.warp.kernels.finish_cells`). The windows
are judged on 8 x 8 pixel blocks, 4 x 4 where cells can be holes (the class
bits of each block, from the same pass), which flags more cells than pixel
windows would - cost, never a different result. Whether a cell has a claimer:
below a scale of about 0.7 always (:func:`covers_every_cell`: the parallelogram
``A^-1 (t + [-1/2, 1/2)^2)`` holding a cell's claimers holds a disc of
diameter its smaller height, and a disc of diameter over sqrt(2) always holds
a pixel centre); above, a cell without a claimer (a hole) is X too when the
four pixels its bilinear filling reads are all X, so the exact claim test runs
only where one of them is not (next to a wall).
"""

from __future__ import annotations

import functools
import itertools
import math
import os
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor, wait

import cv2
import numpy as np

from mapcal.gridmap import UNKNOWN_GRAY
from mapcal.warp.classes import CODE_FREE, CODE_OCCUPIED, CODE_TO_GRAY, CODE_UNKNOWN
from mapcal.warp.thesis import check_downscale, claimer_axes, worker_count

#: Margin on the no-hole condition (pixels), far above float64 noise.
_HOLE_MARGIN = 1e-6
#: Side of the scan's blocks (pixels): one uint64 word of 8 pixels, 8 rows.
_BLOCK = 8
#: Conflict cells finish_cells lists per band (more are found by a pass over the band).
_CONFLICTS_LISTED = 1 << 16


def shrinks(matrix: np.ndarray) -> bool:
    """Whether the warp shrinks along every direction (largest singular value below 1).

    ``warp_map`` uses :func:`warp_thesis_keep` for such warps; when enlarging,
    most cells are holes (no claimer) and ``warp_thesis`` then the held cells is faster.
    """
    (a, b), (c, d) = np.asarray(matrix, dtype=float)[:2, :2].tolist()
    # a 2 x 2 matrix's largest singular value, without cancellation
    return 0.5 * (math.hypot(a + d, b - c) + math.hypot(a - d, b + c)) < 1.0


def covers_every_cell(matrix: np.ndarray) -> bool:
    """Whether every output cell's preimage holds a source pixel centre (no holes).

    True when both heights of the parallelogram ``A^-1 [-1/2, 1/2)^2`` exceed
    sqrt(2) (module docstring), e.g. a similarity with scale below 0.707. Its sides are
    the columns of ``A^-1``, so its heights are ``1 / |row i of A|``.
    """
    (a, b), (c, d) = np.asarray(matrix, dtype=float)[:2, :2].tolist()
    return 1.0 / max(math.hypot(a, b), math.hypot(c, d)) > math.sqrt(2.0) + _HOLE_MARGIN


def _bands(rows: int, step: int) -> list[tuple[int, int]]:
    return [(r, min(r + step, rows)) for r in range(0, rows, step)]


def _run_bands(work: Callable[[tuple[int, int]], None], bands: list[tuple[int, int]]) -> None:
    """Run ``work`` on each band, on the threads cv2 would use (the kernels release the GIL).

    One task per thread, each taking the next band not yet taken (a shared counter) until
    none is left, and the calling thread runs one: a task per band cost 10-20 us of
    hand-over each, a tenth of a strong shrink's finishing pass.
    """
    workers = worker_count(len(bands))
    taken = itertools.count()   # next() is atomic under the GIL

    def run() -> None:
        for index in taken:
            if index >= len(bands):
                return
            work(bands[index])

    if workers == 1:
        run()
        return
    others = [_pool(workers - 1).submit(run) for _ in range(1, workers)]
    try:
        run()
    finally:
        wait(others)   # no kernel may still write when this returns or raises
    for task in others:
        task.result()


def _conflict_list() -> np.ndarray:
    """This thread's list for :func:`mapcal.warp.kernels.finish_cells`' conflict cells
    (kept: allocating 512 KiB per band cost two system calls each)."""
    listed: np.ndarray | None = getattr(_per_thread, "conflicts", None)
    if listed is None or listed.size != _CONFLICTS_LISTED:   # (tests change the length)
        listed = _per_thread.conflicts = np.empty(_CONFLICTS_LISTED, np.int64)
    return listed


_per_thread = threading.local()


@functools.cache
def _pool(workers: int) -> ThreadPoolExecutor:
    """The helper threads of :func:`_run_bands`, kept for the process (one pool per thread
    count in use): starting them anew cost 1-2 ms per warp, a sixth of a strong shrink's whole
    warp at 4000^2. A forked child starts its own (the parent's threads do not exist
    there)."""
    return ThreadPoolExecutor(max_workers=workers, thread_name_prefix="mapcal-warp")


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_pool.cache_clear)


def scan(src: np.ndarray, lut: np.ndarray, matrix: np.ndarray, out_shape: tuple[int, int],
         side: int = 8, by_block: bool | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Held cells and block class bits of a source image, in one pass.

    Parameters
    ----------
    src : ndarray of shape (h, w), uint8
        Source gray image.
    lut : ndarray of shape (256,), uint8
        Class code of each gray (:func:`mapcal.warp.classes.code_lut`).
    matrix : ndarray of shape (3, 3)
        Forward affine map, source pixel -> output pixel (centres).
    out_shape : (int, int)
        Output shape (H, W).
    side : {8, 4, 0}
        Side of the blocks of the class summary (pixels); 0: no summary.
    by_block : bool, optional
        Hold the cells of an 8 x 8 block's occupied pixels a block at a time instead of a
        row word at a time; the same cells either way. Default: :func:`holds_by_block`;
        ``True`` for a matrix that fails it raises ValueError.

    Returns
    -------
    held : ndarray of shape out_shape, uint8
        255 where an occupied pixel's centre rounds into the cell (the cells of
        :func:`mapcal.warp.walls.wall_cells`), else 0.
    blocks : ndarray of shape (8 // side * ceil(h / 8), 8 // side * ceil(w / 8)), uint8
        OR of the class bits (:mod:`mapcal.warp.kernels`) of each side x side block;
        blocks cut by the image edge (or beyond it) also carry the outside bit.
        Shape (0, 0) for ``side=0``.
    """
    from mapcal.warp import kernels

    src = np.ascontiguousarray(src)
    height, width = src.shape
    padded_width = -(-width // _BLOCK) * _BLOCK
    padded = src if padded_width == width else cv2.copyMakeBorder(
        src, 0, 0, 0, padded_width - width, cv2.BORDER_REPLICATE)
    words = padded.view(np.uint64)
    bits, ranges, _ = _class_tables_of(lut)
    if side not in (0, 4, 8):
        raise ValueError(f"block side must be 4, 8 or 0, got {side!r}")
    per_block = _BLOCK // side if side else 0
    blocks = np.zeros((per_block * -(-height // _BLOCK), per_block * padded_width // _BLOCK),
                      np.uint8)
    held_flat = np.zeros(out_shape[0] * out_shape[1] + 1, np.uint8)   # + a spare cell
    fwd = np.ascontiguousarray(matrix, dtype=np.float64)

    if by_block is None:
        by_block = holds_by_block(fwd)
    elif by_block and not holds_by_block(fwd):
        raise ValueError("by_block needs a matrix that holds_by_block (a block's cells as "
                         "one 4 x 4 set)")

    def work(band: tuple[int, int]) -> None:
        kernels.scan_source(words, width, bits, ranges, fwd, band[0], band[1], blocks,
                            side == 4, held_flat, out_shape[1], by_block)

    # 8 bands, or 16 when shrinking strongly, where the last band's wait on the slower
    # thread was a tenth of the scan (x0.1: 5 % faster; 16 at x0.5 were up to 5 % slower)
    bands = 16 if by_block else 8
    _run_bands(work, _bands(height, _BLOCK * max(1, -(-height // (bands * _BLOCK)))))
    if side:
        blocks[:, width // side:] |= kernels.BIT_OUTSIDE   # cut by the edge, or beyond it
        blocks[height // side:] |= kernels.BIT_OUTSIDE
    return held_flat[:-1].reshape(out_shape), blocks


def holds_by_block(matrix: np.ndarray) -> bool:
    """Whether the 64 pixel centres of any 8 x 8 source block round into at most 4 x 4
    output cells (spread ``7 (|a| + |b|)`` under 3 cells along both output axes), so that
    :func:`scan` can hold a block's cells as one 16-bit set: shrinking to below about
    0.32 (0.43 without rotation)."""
    (a, b), (c, d) = np.asarray(matrix, dtype=float)[:2, :2].tolist()
    return 7.0 * max(abs(a) + abs(b), abs(c) + abs(d)) < 3.0 - _HOLE_MARGIN


def _class_tables_of(lut: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_class_tables` of a class table (keyed on its 256 bytes)."""
    return _class_tables(np.ascontiguousarray(lut, np.uint8).tobytes())


@functools.lru_cache(maxsize=16)
def _class_tables(lut_bytes: bytes) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The class bit of each gray (:mod:`mapcal.warp.kernels`), :func:`class_ranges` and the
    output gray of each gray of a class table given as its 256 bytes, kept per table
    (read-only; about 70 us a warp)."""
    from mapcal.warp import kernels

    lut = np.frombuffer(lut_bytes, np.uint8)
    bits = np.zeros(256, np.uint8)
    for code_value, bit in ((CODE_FREE, kernels.BIT_FREE), (CODE_OCCUPIED, kernels.BIT_OCCUPIED),
                            (CODE_UNKNOWN, kernels.BIT_UNKNOWN)):
        bits[lut == code_value] = bit
    ranges = class_ranges(lut)
    gray_of_gray = np.ascontiguousarray(CODE_TO_GRAY[lut])
    for table in (bits, ranges, gray_of_gray):
        table.flags.writeable = False
    return bits, ranges, gray_of_gray


def class_ranges(lut: np.ndarray) -> np.ndarray:
    """The occupied and free grays of a class table as ``[occ_lo, occ_hi, free_lo, free_hi]``.

    map_server's thresholds make each class an interval of grays (occupied the dark
    end, free the light end, or the reverse when negated; the unknown grays lie
    between); an empty class has lo > hi. Raises ValueError for a table that is not
    of that form (:func:`mapcal.warp.classes.code_lut` always is).
    """
    out = []
    for code_value in (CODE_OCCUPIED, CODE_FREE):
        grays = np.flatnonzero(lut == code_value)
        if grays.size and grays[-1] - grays[0] + 1 != grays.size:
            raise ValueError(f"class {code_value} is not one interval of grays")
        out += [int(grays[0]), int(grays[-1])] if grays.size else [1, 0]
    return np.array(out, np.int64)


def held_mask(src: np.ndarray, lut: np.ndarray, matrix: np.ndarray,
              out_shape: tuple[int, int]) -> np.ndarray:
    """Held cells as 0 / 255 (uint8): ``cv2.subtract(image, held)`` writes them as occupied."""
    held, _ = scan(src, lut, matrix, out_shape, side=0)
    return held


@functools.cache
def _nearest_slack() -> float:
    """How far (in source pixels) cv2's INTER_NEAREST warpAffine strays from the exact
    coordinate, measured once on a probe: 1/2 when it rounds (OpenCV 4.x-5.x), up to 1
    when it truncates; plus 1/32 for its fixed-point steps."""
    probe = np.arange(256, dtype=np.uint8).reshape(1, 256)
    worst = 0.0
    for scale in (0.0123, 0.1, 0.37, 0.77):
        for offset in np.linspace(0.0, 1.0, 41):
            mat = np.array([[scale, 0.0, 8.0 + offset], [0.0, 1.0, 0.0]])
            got = cv2.warpAffine(probe, mat, (256, 1),
                                 flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP,
                                 borderMode=cv2.BORDER_REPLICATE)[0].astype(float)
            exact = scale * np.arange(256) + 8.0 + offset
            worst = max(worst, float(np.abs(got - exact).max()))
    return max(worst, 0.5) + 1.0 / 32.0


def warp_thesis_keep(src: np.ndarray, mat: np.ndarray, out_shape: tuple[int, int],
                     lut: np.ndarray) -> np.ndarray:
    """``warp_thesis`` then the keep rule (meant for a ``mat`` that :func:`shrinks`).

    Same arguments and result as ``warp_thesis(src, mat, out_shape, lut)`` with
    the :func:`held_mask` cells written as occupied (a test checks equality).
    """
    from mapcal.warp import kernels

    inverse = np.linalg.inv(mat)
    axis_u, axis_v = claimer_axes(inverse)
    check_downscale(mat, axis_u, axis_v)
    holes = not covers_every_cell(mat)
    # the summary's blocks: 4 x 4 px where cells can be holes (each cell the gather leaves
    # open may then need the hole test, and finer blocks leave fewer: 4000^2 plans at 0.8
    # and 0.9, 15-22 % faster), else 8 x 8 (a quarter of the blocks: 0-20 % faster)
    side, shift = (4, 2) if holes else (_BLOCK, 3)   # shift: log2(side)
    held, blocks = scan(src, lut, mat, out_shape, side)
    # reach (pixels) of a cell's claimers and bilinear neighbours around p = A^-1 t, and
    # in blocks around the block cv2's nearest gather reads: j within ``slack`` blocks of
    # q = (p - c) / side (c = (side - 1) / 2), so p - side j lies within c -+ side slack
    reach = max(-axis_u.low, axis_u.high, -axis_v.low, axis_v.high) + 1
    slack = side * _nearest_slack()
    centre = (side - 1) / 2.0
    pad = max(-math.floor((centre - slack - reach) / side),
              math.floor((centre + slack + reach) / side))
    flags = np.empty((blocks.shape[0] + 2 * pad, blocks.shape[1] + 2 * pad), np.uint8)
    kernels.window_flags(blocks, pad, holes, flags)
    # output pixel t -> block coordinates (A^-1 t - c) / side + pad (block centres on integers)
    to_block = inverse[:2] / side
    to_block[:, 2] += pad - centre / side
    height, width = out_shape
    # the output over whole 8-byte words, read by the finish 8 cells at a time
    buffer = np.empty(-(-height * width // 8), np.uint64)
    out = buffer.view(np.uint8)[:height * width].reshape(height, width)
    out_words = buffer[:height * width // 8]
    got = cv2.warpAffine(flags, to_block, (width, height), dst=out,
                         flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP,
                         borderMode=cv2.BORDER_CONSTANT, borderValue=UNKNOWN_GRAY)
    if not np.shares_memory(got, out):   # cv2 allocated its own output
        out[...] = got
    axes = np.array([[axis_u.offset, axis_u.low, axis_u.high],
                     [axis_v.offset, axis_v.low, axis_v.high]], np.float64)
    gray = np.ascontiguousarray(src)
    fwd = np.ascontiguousarray(mat, dtype=np.float64)
    inv = np.ascontiguousarray(inverse, dtype=np.float64)
    _, ranges, gray_of_gray = _class_tables_of(lut)

    def work(band: tuple[int, int]) -> None:
        listed = _conflict_list()
        found = kernels.finish_cells(out, out_words, gray, lut, gray_of_gray, fwd, inv, axes,
                                     holes, blocks, shift, ranges, listed,
                                     band[0], band[1])
        if found > listed.size:   # more than the list holds: find them in the band
            band_cells = out[band[0]:band[1]].reshape(-1)
            listed = np.flatnonzero(band_cells == kernels.MARK_CONFLICT) + band[0] * width
        kernels.resolve_conflicts(out, listed[:found], gray, gray_of_gray, fwd, inv, axes)

    cv2.subtract(out, held, dst=out)   # held cells (255) become occupied (0)
    _run_bands(work, _bands(height, max(1, -(-height // 16))))
    return out
