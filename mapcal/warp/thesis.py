"""The thesis forward warp (chapter 5.4.3, eq. 5-16..5-19), exact and vectorised.

The thesis rule, made precise
-----------------------------
For an output pixel t, its *claimers* are the source pixels s with
``floor(A s + 1/2) = t`` (per axis, float64 arithmetic), ``A`` the matrix;
coordinates within ``TIE_TOLERANCE`` (1e-9 px) below a rounding tie count as
the tie (round half up), so that float noise such as ``cos(pi / 2) = 6e-17``
cannot split a lattice-preserving warp.

1. No claimer: if the inverse-mapped centre ``A^-1 t`` lies inside the source
   image's extent ``[-1/2, w - 1/2] x [-1/2, h - 1/2]`` (a hole left by
   upscaling), its gray value is the bilinear interpolation (eq. 5-18/5-19)
   of the four source pixels around ``A^-1 t`` (edge pixels replicated);
   otherwise it is outside the warped footprint and unknown.
2. Claimers of one class: that class (duplicates merged).
3. Claimers of several classes (a conflict): the gray value is the mean of
   the source gray values of all source pixels that claim any output pixel of
   the 3x3 block centred on t (t and its eight neighbours, inside the output),
   i.e. ``sum of claimers' grays / number of claimers`` over the block.

Gray values from rules 1 and 3 are stored as an 8-bit gray (rounded half up)
and classified by map_server's trinary rule with the caller's thresholds
(:func:`mapcal.warp.classes.classify`). The output is a map_saver trinary image: 0 occupied,
254 free, 205 unknown.

How it is fast
--------------
Only pixels near a class boundary can differ from their neighbours, so the
source classes are dilated and eroded (cv2) over the largest window any output
pixel's claimers and bilinear support can reach; an output pixel whose window
holds one class gets that class straight from a ``cv2.warpAffine``
nearest-neighbour gather. The remaining pixels (near walls and the footprint
edge, typically a few per cent) are solved exactly by the rule above: in row
bands, on the threads cv2 would use, each band enumerating the few candidate
claimers of its pixels in vectorised numpy (a conflict's 3x3 block is summed
from its distinct pixels once). Peak memory is the output plus a few copies of
the source; at 4000 x 4000 px scaled by 1.37 it is about 160 MiB.
"""

from __future__ import annotations

import functools
import math
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import cv2
import numpy as np

from mapcal.errors import InputError
from mapcal.gridmap import FREE_GRAY, OCCUPIED_GRAY, UNKNOWN_GRAY
from mapcal.warp.classes import CODE_FREE, CODE_OCCUPIED, CODE_OUTSIDE, CODE_TO_GRAY, CODE_UNKNOWN

#: Forward coordinates this close below a rounding tie (pixels) round up.
TIE_TOLERANCE = 1e-9
#: Largest candidate-claimer window side (source pixels) of the thesis warp;
#: it bounds the downscaling factor to about 1/16.
_MAX_CANDIDATE_SIDE = 33
#: Output pixels per band of the exact solver (bounds temporary memory: a band
#: holds at most this many pixels to solve, a few per cent in practice).
_BAND_PIXELS = 1 << 20
#: Marker in the nearest-neighbour gather: "window holds several classes".
_FLAG = 1


@dataclass(frozen=True)
class _Axis:
    """Candidate claimers of an output pixel t along one source axis.

    The candidates are ``floor(p + offset) + k`` for ``k`` in ``[low, high]``,
    ``p`` the coordinate of ``A^-1 t``; ``window`` is the range of offsets from
    cv2's nearest source pixel that holds them and both bilinear neighbours.
    """

    offset: float                 # 0 (from floor(p)) or 1/2 (from round(p))
    low: int
    high: int
    window: tuple[int, int]


@dataclass(frozen=True)
class _Source:
    """Padded source arrays and the matrices the exact solver needs."""

    gray: np.ndarray       # (h + 2P) * (w + 2P) uint8, flattened, edges replicated
    bits: np.ndarray       # same, class bit (1 << code) of each pixel, 0 outside the image
    code: np.ndarray       # (h + 2P, w + 2P) uint8 class codes, CODE_OUTSIDE outside the image
    pad: int               # P
    padded_width: int      # w + 2P
    height: int            # h
    width: int             # w
    forward: np.ndarray    # (3, 3) matrix
    inverse: np.ndarray    # (3, 3) inverse
    axis_u: _Axis          # candidate claimers along u
    axis_v: _Axis          # along v
    gray_lut: np.ndarray   # (256,) uint8 output gray of each source gray


def warp_thesis(src: np.ndarray, mat: np.ndarray, out_shape: tuple[int, int],
                lut: np.ndarray) -> np.ndarray:
    """Warp ``src`` by the thesis rule (module docstring) into a map_saver image.

    ``src`` is a checked uint8 image, ``mat`` a checked forward 3x3 affine
    matrix, ``lut`` the class code of each gray (:func:`~mapcal.warp.classes.code_lut`).
    """
    ctx = _prepare_source(src, mat, lut)
    flags = _flag_image(ctx)
    height, width = out_shape
    out = np.empty(out_shape, np.uint8)
    rows = max(1, _BAND_PIXELS // width)
    bands = [(r, min(r + rows, height)) for r in range(0, height, rows)]

    def solve_band(band: tuple[int, int]) -> None:
        # rows [r0, r1) of ``out``: disjoint between tasks, so threads may share it;
        # cv2 (gather) and numpy (solve) release the GIL, so bands overlap
        _gather_band(ctx, flags, out, band)
        flat = out[band[0]:band[1]].reshape(-1)
        todo = np.flatnonzero(flat == _FLAG)
        if todo.size:
            flat[todo] = _solve_exact(ctx, todo + band[0] * width, out_shape)

    workers = worker_count(len(bands))
    if workers == 1:
        for band in bands:
            solve_band(band)
    else:   # numpy releases the GIL in its loops; use the threads cv2 would use
        with ThreadPoolExecutor(max_workers=workers) as pool:
            list(pool.map(solve_band, bands))
    return out


def worker_count(tasks: int) -> int:
    """Threads for ``tasks`` row bands: the threads cv2 would use, at most one per core."""
    return max(1, min(cv2.getNumThreads(), _cores(), tasks))


@functools.cache
def _cores() -> int:
    """``os.cpu_count()``, asked once (it reads /sys: about 20 us a call)."""
    return os.cpu_count() or 1


def _candidate_range(inverse: np.ndarray, row: int) -> _Axis:
    """The candidate claimers of an output pixel along one axis (see :class:`_Axis`).

    Claimers lie in ``A^-1 (t + [-1/2, 1/2)^2)``, within ``r = (|m0| + |m1|) / 2``
    of ``p`` on this axis: offsets ``[-floor(r), ceil(r)]`` from ``floor(p)``, or
    ``[-floor(r + 1/2), floor(r + 1/2)]`` from ``round(p)``; the shorter is used
    (one candidate when ``r < 1/2``, e.g. upscaling by more than 1.42). cv2's
    nearest source pixel is ``floor(p)`` or ``floor(p) + 1``, which bounds the window.
    """
    radius = 0.5 * (abs(inverse[row, 0]) + abs(inverse[row, 1]))
    low, high = -math.floor(radius), math.ceil(radius)
    half = math.floor(radius + 0.5)
    if 2 * half + 1 < high - low + 1:
        return _Axis(0.5, -half, half, (min(-half - 1, -1), max(half + 1, 1)))
    return _Axis(0.0, low, high, (min(low - 1, -1), max(high, 1)))


def claimer_axes(inverse: np.ndarray) -> tuple[_Axis, _Axis]:
    """Candidate claimers of an output pixel along u and v (:func:`_candidate_range`)."""
    return _candidate_range(inverse, 0), _candidate_range(inverse, 1)


def _within_reach(axis_u: _Axis, axis_v: _Axis) -> bool:
    """Whether the candidate window is at most :data:`_MAX_CANDIDATE_SIDE` (about 1/16)."""
    return max(axis_u.high - axis_u.low + 1, axis_v.high - axis_v.low + 1) <= _MAX_CANDIDATE_SIDE


def thesis_shrinks_within_reach(mat: np.ndarray) -> bool:
    """Whether the thesis warp can shrink by the forward matrix ``mat`` (source pixel -> output
    pixel): its candidate window stays within :data:`_MAX_CANDIDATE_SIDE` (about 1/16)."""
    return _within_reach(*claimer_axes(np.linalg.inv(np.asarray(mat, dtype=float))))


def check_downscale(mat: np.ndarray, axis_u: _Axis, axis_v: _Axis) -> None:
    """InputError when the candidate window is over :data:`_MAX_CANDIDATE_SIDE` (about 1/16)."""
    if not _within_reach(axis_u, axis_v):
        scale = float(np.sqrt(abs(np.linalg.det(mat[:2, :2]))))
        raise InputError(f"warp: the thesis warp supports downscaling to about 1/16, got a "
                         f"scale of {scale:.3g}; use --warp fast (method='fast') for this map")


def _prepare_source(src: np.ndarray, mat: np.ndarray, lut: np.ndarray) -> _Source:
    inverse = np.linalg.inv(mat)
    axis_u, axis_v = claimer_axes(inverse)
    check_downscale(mat, axis_u, axis_v)
    # R = reach of the windows around the nearest source pixel; the exact solver
    # reads candidates of the 3x3 neighbours of pixels flagged up to R outside
    # the image, up to 4 R + 2 out
    reach = max(-axis_u.window[0], axis_u.window[1], -axis_v.window[0], axis_v.window[1])
    pad = 4 * reach + 2
    code = cv2.copyMakeBorder(cv2.LUT(src, lut), pad, pad, pad, pad, cv2.BORDER_CONSTANT,
                              value=CODE_OUTSIDE)
    gray = cv2.copyMakeBorder(src, pad, pad, pad, pad, cv2.BORDER_REPLICATE)
    bit_of_code = np.zeros(256, np.uint8)
    for code_value in (CODE_FREE, CODE_OCCUPIED, CODE_UNKNOWN):
        bit_of_code[code_value] = 1 << code_value
    bits = cv2.LUT(code, bit_of_code)
    return _Source(gray=gray.reshape(-1), bits=bits.reshape(-1), code=code, pad=pad,
                   padded_width=gray.shape[1], height=src.shape[0], width=src.shape[1],
                   forward=mat, inverse=inverse, axis_u=axis_u, axis_v=axis_v,
                   gray_lut=CODE_TO_GRAY[lut])


def _flag_image(ctx: _Source) -> np.ndarray:
    """Padded source image of class grays, or _FLAG where the class is not uniform.

    A source pixel gets _FLAG when the window around it that can hold the
    claimers and bilinear neighbours of any output pixel gathering it
    (:class:`_Axis` ``window``) holds more than one class (the outside of the
    image counting as a class).
    """
    code = ctx.code
    (u0, u1), (v0, v1) = ctx.axis_u.window, ctx.axis_v.window
    kernel = np.ones((v1 - v0 + 1, u1 - u0 + 1), np.uint8)
    anchor = (-u0, -v0)
    mixed = cv2.compare(cv2.dilate(code, kernel, anchor=anchor),
                        cv2.erode(code, kernel, anchor=anchor), cv2.CMP_NE)
    # class gray where the window holds one class, _FLAG (1) where mixed (255)
    return cv2.max(cv2.min(cv2.LUT(code, CODE_TO_GRAY), cv2.bitwise_not(mixed)),
                   cv2.min(mixed, _FLAG))


def _gather_band(ctx: _Source, flags: np.ndarray, out: np.ndarray, band: tuple[int, int]
                 ) -> None:
    """Nearest-neighbour gather of ``flags`` into rows ``band`` of ``out`` (in place)."""
    row0, row1 = band
    inverse = ctx.inverse[:2].copy()
    inverse[:, 2] += ctx.pad + inverse[:, 1] * row0   # output row r of the band is row0 + r
    dst = out[row0:row1]
    got = cv2.warpAffine(flags, inverse, (out.shape[1], row1 - row0), dst=dst,
                         flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP,
                         borderMode=cv2.BORDER_CONSTANT, borderValue=UNKNOWN_GRAY)
    if not np.shares_memory(got, dst):   # cv2 allocated its own output
        dst[...] = got


def _claims(ctx: _Source, tu: np.ndarray, tv: np.ndarray, *, sums: bool = False
            ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None, np.ndarray, np.ndarray]:
    """Claimers of output pixels (tu, tv) (float64 arrays of shape (N,)).

    Returns
    -------
    classes : (N,) uint8, bit mask of the claimers' class codes (bit 0 free,
        1 occupied, 2 unknown); 0 when nothing claims the pixel
    count : (N,) int32 or None, number of claiming source pixels (if ``sums``)
    gray_sum : (N,) int32 or None, sum of their source gray values (if ``sums``)
    pu, pv : (N,) float64, the inverse-mapped centres ``A^-1 t`` (source pixels)
    """
    inv, fwd = ctx.inverse, ctx.forward
    pu = inv[0, 0] * tu + inv[0, 1] * tv + inv[0, 2]
    pv = inv[1, 0] * tu + inv[1, 1] * tv + inv[1, 2]
    au, av = ctx.axis_u, ctx.axis_v
    base_u, base_v = np.floor(pu + au.offset), np.floor(pv + av.offset)
    # forward position of the base candidate relative to t, shifted by 1/2: the
    # candidate claims t iff both lie in [0, 1) (floor(x + 1/2 + tol) == t)
    du0 = fwd[0, 0] * base_u + fwd[0, 1] * base_v + (fwd[0, 2] + 0.5 + TIE_TOLERANCE) - tu
    dv0 = fwd[1, 0] * base_u + fwd[1, 1] * base_v + (fwd[1, 2] + 0.5 + TIE_TOLERANCE) - tv
    base = (base_v.astype(np.int64) + ctx.pad) * ctx.padded_width \
        + (base_u.astype(np.int64) + ctx.pad)
    classes = np.zeros(tu.shape, np.uint8)
    count = np.zeros(tu.shape, np.int32) if sums else None
    gray_sum = np.zeros(tu.shape, np.int32) if sums else None
    for ky in range(av.low, av.high + 1):
        for kx in range(au.low, au.high + 1):
            du = du0 + (fwd[0, 0] * kx + fwd[0, 1] * ky)
            dv = dv0 + (fwd[1, 0] * kx + fwd[1, 1] * ky)
            idx = base + (ky * ctx.padded_width + kx)
            bit = ctx.bits.take(idx)          # 0 outside the image: no claim
            claim = (np.floor(du) == 0.0) & (np.floor(dv) == 0.0)
            np.bitwise_or(classes, bit, out=classes, where=claim)
            if count is not None and gray_sum is not None:
                claim &= bit != 0
                count += claim
                gray_sum += ctx.gray.take(idx) * claim
    return classes, count, gray_sum, pu, pv


def _solve_exact(ctx: _Source, flat_index: np.ndarray, out_shape: tuple[int, int]) -> np.ndarray:
    """Output gray of output pixels (flat indices) by the exact thesis rule."""
    height, width = out_shape
    tv_i, tu_i = np.divmod(flat_index, width)
    tu, tv = tu_i.astype(np.float64), tv_i.astype(np.float64)
    classes, _, _, pu, pv = _claims(ctx, tu, tv)
    # rule 2 (claimers of one class) by a table on the class bit mask; 0 (no
    # claimer) stays unknown unless a hole, _FLAG marks a conflict
    result = _CLASS_MASK_GRAY.take(classes)
    # rule 1: holes inside the footprint, bilinear
    hole = np.flatnonzero((classes == 0) & (pu >= -0.5) & (pu <= ctx.width - 0.5)
                          & (pv >= -0.5) & (pv <= ctx.height - 0.5))
    if hole.size:
        result[hole] = ctx.gray_lut.take(_bilinear_gray(ctx, pu.take(hole), pv.take(hole)))
    # rule 3: conflicts, 3x3-block mean of the claimers' grays
    conflict = np.flatnonzero(result == _FLAG)
    if conflict.size:
        result[conflict] = ctx.gray_lut.take(
            _block_mean_gray(ctx, tu.take(conflict), tv.take(conflict), out_shape))
    return result


#: Output gray by class bit mask (bit 0 free, 1 occupied, 2 unknown): one class
#: gives its gray, none gives unknown, several give _FLAG (a conflict).
_CLASS_MASK_GRAY = np.array([UNKNOWN_GRAY, FREE_GRAY, OCCUPIED_GRAY, _FLAG, UNKNOWN_GRAY,
                             _FLAG, _FLAG, _FLAG], np.uint8)


def _bilinear_gray(ctx: _Source, pu: np.ndarray, pv: np.ndarray) -> np.ndarray:
    """Bilinear gray (eq. 5-18, 5-19) at source points, edges replicated; uint8 rounded."""
    u0, v0 = np.floor(pu), np.floor(pv)
    wu, wv = pu - u0, pv - v0
    # the padding replicates the edge pixels, so no clipping is needed
    idx = (v0.astype(np.int64) + ctx.pad) * ctx.padded_width + (u0.astype(np.int64) + ctx.pad)
    g, below = ctx.gray, ctx.padded_width
    top = (1.0 - wu) * g.take(idx) + wu * g.take(idx + 1)
    bottom = (1.0 - wu) * g.take(idx + below) + wu * g.take(idx + below + 1)
    value = (1.0 - wv) * top + wv * bottom
    return np.clip(np.floor(value + 0.5), 0, 255).astype(np.uint8)


def _block_mean_gray(ctx: _Source, tu: np.ndarray, tv: np.ndarray,
                     out_shape: tuple[int, int]) -> np.ndarray:
    """Mean source gray of all claimers of the 3x3 output block around (tu, tv); uint8 rounded.

    The claimers of each distinct output pixel of the blocks are enumerated
    once (neighbouring conflicts share most of their blocks); the pixels are
    deduplicated with a scratch mask over the rows the blocks span.
    """
    height, width = out_shape
    row0 = max(int(tv.min()) - 1, 0)
    rows = min(int(tv.max()) + 2, height) - row0
    centre = (tv.astype(np.int64) - row0) * width + tu.astype(np.int64)   # scratch index
    members = []
    for dv in (-1, 0, 1):
        for du in (-1, 0, 1):
            inside = (tu + du >= 0) & (tu + du < width) & (tv + dv >= 0) & (tv + dv < height)
            members.append((np.flatnonzero(inside), centre[inside] + (dv * width + du)))
    seen = np.zeros(rows * width, bool)
    for _, member in members:
        seen[member] = True
    distinct = np.flatnonzero(seen)
    slot = np.zeros(rows * width, np.int64)
    slot[distinct] = np.arange(distinct.size)
    dv_, du_ = np.divmod(distinct, width)
    _, count, gray_sum, _, _ = _claims(ctx, du_.astype(np.float64),
                                       (dv_ + row0).astype(np.float64), sums=True)
    assert count is not None and gray_sum is not None
    total = np.zeros(tu.shape, np.int64)
    number = np.zeros(tu.shape, np.int64)
    for where, member in members:
        at = slot[member]
        total[where] += gray_sum[at]
        number[where] += count[at]
    # number > 0: the centre pixel itself has at least two claimers
    return np.clip((2 * total + number) // (2 * number), 0, 255).astype(np.uint8)
