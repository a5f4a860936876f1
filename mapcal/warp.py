"""Warping map images by an affine matrix: the thesis forward mapping and a cv2 fast path.

The thesis (chapter 5.3.2 and 5.4.3, eq. 5-16..5-19; DESIGN section 6.1) warps a
map by splitting its pixels into occupied / unknown / free by the map_server
thresholds, forward-mapping every pixel coordinate, rounding with
``floor(x + 1/2)``, merging duplicates, resolving pixels claimed by several
classes by an 8-neighbourhood average and filling the holes that upscaling
leaves by bilinear interpolation. :func:`warp_map` implements exactly that
rule (``method="thesis"``) and, as ``method="fast"``, the usual
``cv2.warpAffine`` bilinear resampling followed by re-thresholding.

Conventions
-----------
Pixel coordinates (u, v): u to the right, v down, origin at the centre of the
top-left pixel (DESIGN section 3). A warp ``matrix`` is a forward 3x3 affine
map from source pixel ``(u, v, 1)`` to output pixel ``(u', v', 1)``. Angles
are radians, counter-clockwise as seen on screen.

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
(:func:`classify`). The output is a map_saver trinary image: 0 occupied,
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

import math
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np

from mapcal.errors import InputError, SizeLimitError
from mapcal.gridmap import FREE_GRAY, OCCUPIED_GRAY, UNKNOWN_GRAY, occupancy_from_image

WarpMethod = Literal["thesis", "fast"]
METHODS: tuple[str, ...] = ("thesis", "fast")

#: Forward coordinates this close below a rounding tie (pixels) round up.
TIE_TOLERANCE = 1e-9
#: Largest output image (pixels) warp_map will allocate.
MAX_OUTPUT_PIXELS = 400_000_000
#: cv2.warpAffine addresses source pixels with 16-bit coordinates.
_CV2_MAX_SIDE = 32_000
#: Largest candidate-claimer window side (source pixels) of the thesis warp;
#: it bounds the downscaling factor to about 1/16.
_MAX_CANDIDATE_SIDE = 33
#: Output pixels per band of the exact solver (bounds temporary memory: a band
#: holds at most this many pixels to solve, a few per cent in practice).
_BAND_PIXELS = 1 << 20

# Internal class codes (small integers, usable as bit positions).
_FREE, _OCC, _UNK, _OUT = 0, 1, 2, 3
#: Marker in the nearest-neighbour gather: "window holds several classes".
_FLAG = 1
#: Output gray of each internal class code (a 256-entry table for cv2.LUT).
_CODE_TO_GRAY = np.full(256, UNKNOWN_GRAY, dtype=np.uint8)
_CODE_TO_GRAY[[_FREE, _OCC]] = FREE_GRAY, OCCUPIED_GRAY


# --------------------------------------------------------------------------- classes
def classify(gray: np.ndarray, occupied_thresh: float, free_thresh: float,
             negate: bool = False) -> np.ndarray:
    """Occupancy class of every pixel of an 8-bit map image (map_server trinary rule).

    Parameters
    ----------
    gray : ndarray of shape (H, W), uint8
        Map image gray values (image row order).
    occupied_thresh, free_thresh : float
        Occupancy-probability thresholds in [0, 1], as in a map_server YAML.
    negate : bool
        Swap black and white before thresholding.

    Returns
    -------
    ndarray of shape (H, W), int8
        1 occupied, 0 free, -1 unknown, with Nav2's inclusive thresholds
        (``p >= occupied_thresh`` occupied, ``p <= free_thresh`` free, free
        wins; ``p = 1 - gray / 255``, or ``gray / 255`` when negated).

    Examples
    --------
    >>> classify(np.array([[0, 100, 205, 254]], np.uint8), 0.65, 0.196).tolist()
    [[1, -1, -1, 0]]
    """
    gray = _check_gray(gray)
    lut = _code_lut(occupied_thresh, free_thresh, negate)
    signed = np.array([0, 1, -1], dtype=np.int8)[lut]
    return signed[gray]


def _code_lut(occupied_thresh: float, free_thresh: float, negate: bool) -> np.ndarray:
    """Internal class code (free 0, occupied 1, unknown 2) of each gray 0..255."""
    _check_thresholds(occupied_thresh, free_thresh)
    levels = np.arange(256, dtype=np.uint8).reshape(1, 256)
    occ = occupancy_from_image(levels, mode="trinary", negate=bool(negate),
                               occupied_thresh=float(occupied_thresh),
                               free_thresh=float(free_thresh), dialect="nav2")[0]
    lut = np.full(256, _UNK, dtype=np.uint8)
    lut[occ == 0] = _FREE
    lut[occ == 100] = _OCC
    return lut


def _check_thresholds(occupied_thresh: float, free_thresh: float) -> None:
    for name, value in (("occupied_thresh", occupied_thresh), ("free_thresh", free_thresh)):
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) \
                or not math.isfinite(float(value)) or not 0.0 <= float(value) <= 1.0:
            raise InputError(f"warp: {name} must be a number in [0, 1], got {value!r}")


def _check_gray(gray: np.ndarray) -> np.ndarray:
    arr = np.asarray(gray)
    if arr.ndim != 2 or arr.dtype != np.uint8 or arr.size == 0:
        raise InputError(f"warp: the map image must be a non-empty 2-D uint8 gray array, got "
                         f"shape {arr.shape} dtype {arr.dtype}; convert it with "
                         f"mapcal.gridmap (read_gray_image) first")
    return arr


# --------------------------------------------------------------------------- matrices
def rotation_about_centre(shape: tuple[int, int], angle_rad: float) -> np.ndarray:
    """Forward 3x3 matrix rotating an image about its centre (thesis T_s2 R_s T_s1).

    Parameters
    ----------
    shape : (int, int)
        Image shape (H, W) in pixels.
    angle_rad : float
        Rotation angle in radians, counter-clockwise as seen on screen (v down).
        The thesis' R (eq. 5-3, 5-8) rotates clockwise by its angle, i.e. by
        ``-angle_rad`` here.

    Returns
    -------
    ndarray of shape (3, 3), float64
        Maps source pixel (u, v, 1) to rotated pixel (u', v', 1). The centre is
        the true image centre ``((W - 1) / 2, (H - 1) / 2)`` in pixel-centre
        coordinates (the thesis' (w/2, h/2) is off by half a pixel).

    Examples
    --------
    >>> m = rotation_about_centre((3, 3), np.pi / 2)
    >>> np.round(m @ [2.0, 1.0, 1.0], 9).tolist()   # right-middle pixel goes to the top
    [1.0, 0.0, 1.0]
    """
    height, width = _check_shape(shape, "shape")
    if not math.isfinite(float(angle_rad)):
        raise InputError(f"warp: rotation angle must be finite, got {angle_rad!r}")
    cu, cv = (width - 1) / 2.0, (height - 1) / 2.0
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    to_centre = np.array([[1.0, 0.0, -cu], [0.0, 1.0, -cv], [0.0, 0.0, 1.0]])
    rotate = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    back = np.array([[1.0, 0.0, cu], [0.0, 1.0, cv], [0.0, 0.0, 1.0]])
    return back @ rotate @ to_centre


def enlarged_canvas(shape: tuple[int, int], matrix: np.ndarray, margin: int = 0
                    ) -> tuple[np.ndarray, tuple[int, int]]:
    """Shift a warp so the whole warped image fits a canvas of non-negative pixels.

    The thesis crops the rotated map to ``max(w, max u) x max(h, max v)`` and
    loses cells rotated to negative coordinates (eq. 5-11..5-13); this returns
    the bounding box of the warped image extent instead, so no known cell is lost.

    Parameters
    ----------
    shape : (int, int)
        Source image shape (H, W) in pixels.
    matrix : array_like of shape (3, 3)
        Forward affine map, source pixel (u, v, 1) -> output pixel (u', v', 1).
    margin : int
        Extra pixels on every side of the canvas (>= 0).

    Returns
    -------
    matrix_out : ndarray of shape (3, 3), float64
        ``T @ matrix`` with T a translation that puts the low edges of the
        bounding box of the warped source extent (the outer edges of the four
        corner pixels, ``(-1/2, -1/2)`` ... ``(W - 1/2, H - 1/2)``) exactly on
        the low edges of output pixel ``(margin, margin)``; so a warp that maps
        the pixel lattice onto itself (quarter turns about the centre, integer
        shifts) keeps pixel centres on pixel centres.
    out_shape : (int, int)
        Canvas shape (H', W') in pixels.

    Examples
    --------
    >>> m, out_shape = enlarged_canvas((2, 3), np.diag([1.0, 1.0, 1.0]))
    >>> out_shape
    (2, 3)
    >>> enlarged_canvas((2, 3), np.diag([1.0, 0.0, 1.0]))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    mapcal.errors.InputError: warp: matrix is singular (determinant 0); ...
    """
    height, width = _check_shape(shape, "shape")
    mat = _check_matrix(matrix)
    if isinstance(margin, bool) or not isinstance(margin, (int, np.integer)) or margin < 0:
        raise InputError(f"warp: canvas margin must be an integer >= 0, got {margin!r}")
    corners = np.array([[-0.5, -0.5, 1.0], [width - 0.5, -0.5, 1.0],
                        [-0.5, height - 0.5, 1.0], [width - 0.5, height - 0.5, 1.0]])
    mapped = corners @ mat[:2].T
    low, high = mapped.min(axis=0), mapped.max(axis=0)
    eps = 1e-9 * (1.0 + np.abs(mapped).max())
    shift = -0.5 - low + margin
    size = np.maximum(np.ceil(high - low - eps), 1.0) + 2 * margin
    out_w, out_h = int(size[0]), int(size[1])
    if out_w * out_h > MAX_OUTPUT_PIXELS:
        raise SizeLimitError(f"warp: the warped canvas would be {out_h} x {out_w} pixels, over "
                             f"the limit of {MAX_OUTPUT_PIXELS}; check the scale of the warp "
                             f"matrix or use a coarser --resolution")
    translate = np.array([[1.0, 0.0, shift[0]], [0.0, 1.0, shift[1]], [0.0, 0.0, 1.0]])
    return translate @ mat, (out_h, out_w)


def _check_shape(shape: tuple[int, int], what: str) -> tuple[int, int]:
    try:
        height, width = (int(x) for x in shape)
        ok = all(not isinstance(x, bool) and int(x) == x for x in shape)
    except (TypeError, ValueError):
        ok, height, width = False, 0, 0
    if not ok or height <= 0 or width <= 0:
        raise InputError(f"warp: {what} must be two positive integers (H, W), got {shape!r}")
    return height, width


def _check_matrix(matrix: np.ndarray) -> np.ndarray:
    try:
        mat = np.asarray(matrix, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"warp: matrix must be a 3x3 array of numbers ({exc})") from None
    if mat.shape != (3, 3):
        raise InputError(f"warp: matrix must have shape (3, 3), got {mat.shape}")
    if not np.all(np.isfinite(mat)):
        raise InputError(f"warp: matrix must be finite, got {mat.tolist()}; check the key "
                         f"points the transform was estimated from")
    if mat[2, 0] != 0.0 or mat[2, 1] != 0.0 or mat[2, 2] != 1.0:
        raise InputError(f"warp: matrix must be affine (last row [0, 0, 1]), got last row "
                         f"{mat[2].tolist()}")
    det = float(np.linalg.det(mat[:2, :2]))
    scale = float(np.abs(mat[:2, :2]).max())
    if not abs(det) > 1e-12 * max(1.0, scale * scale):
        raise InputError(f"warp: matrix is singular (determinant {det:.3g}); the key points "
                         f"are probably coincident or collinear")
    return mat


# --------------------------------------------------------------------------- entry point
def warp_map(gray: np.ndarray, matrix: np.ndarray, out_shape: tuple[int, int], *,
             method: str = "thesis", occupied_thresh: float = 0.65, free_thresh: float = 0.196,
             negate: bool = False) -> np.ndarray:
    """Warp an 8-bit map image by a forward affine matrix into a trinary map image.

    Parameters
    ----------
    gray : ndarray of shape (h, w), uint8
        Source map image (image row order, row 0 = top).
    matrix : array_like of shape (3, 3)
        Forward affine map from source pixel (u, v, 1) to output pixel
        (u', v', 1), pixel coordinates as in DESIGN section 3 (u right, v
        down, origin at the top-left pixel's centre). See
        :func:`enlarged_canvas` for a canvas that loses no cell.
    out_shape : (int, int)
        Output shape (H, W) in pixels.
    method : {"thesis", "fast"}
        ``"thesis"``: the thesis forward mapping with the rule in this
        module's docstring (rounding, duplicate merging, 8-neighbourhood
        averaging of class conflicts, bilinear hole filling).
        ``"fast"``: ``cv2.warpAffine`` bilinear on the gray image (outside
        the source reads as an unknown gray), then :func:`classify`.
    occupied_thresh, free_thresh : float
        map_server thresholds that split the source gray into classes.
    negate : bool
        map_server ``negate`` of the source image.

    Returns
    -------
    ndarray of shape out_shape, uint8
        Trinary map image in map_saver gray values: 0 occupied, 254 free,
        205 unknown (to be read with ``negate: 0`` and map_saver's thresholds
        0.65 / 0.196, whatever the source's); output pixels no source pixel
        reaches are 205.

    Raises
    ------
    InputError
        Non-2-D or non-uint8 image, bad shape, non-finite, non-affine or
        singular matrix, unknown method, thresholds outside [0, 1], a
        downscale stronger than about 1/16 for ``"thesis"``.
    SizeLimitError
        Output over :data:`MAX_OUTPUT_PIXELS` or a source side over 32000 px.

    Examples
    --------
    >>> img = np.array([[0, 254], [205, 254]], np.uint8)
    >>> warp_map(img, np.eye(3), (2, 2)).tolist()
    [[0, 254], [205, 254]]
    """
    if method not in METHODS:
        raise InputError(f"warp: unknown method {method!r} (--warp); use one of "
                         f"{', '.join(METHODS)}")
    src = _check_gray(gray)
    mat = _check_matrix(matrix)
    height, width = _check_shape(out_shape, "out_shape")
    if height * width > MAX_OUTPUT_PIXELS:
        raise SizeLimitError(f"warp: out_shape {out_shape!r} is over the limit of "
                             f"{MAX_OUTPUT_PIXELS} pixels")
    if max(src.shape) > _CV2_MAX_SIDE:
        raise SizeLimitError(f"warp: the map image is {src.shape[0]} x {src.shape[1]} pixels; "
                             f"sides over {_CV2_MAX_SIDE} are not supported (cv2 limit); crop it")
    lut = _code_lut(occupied_thresh, free_thresh, negate)
    if method == "fast":
        return _warp_fast(src, mat, (height, width), lut)
    return _warp_thesis(src, mat, (height, width), lut)


# --------------------------------------------------------------------------- fast path
def _warp_fast(src: np.ndarray, mat: np.ndarray, out_shape: tuple[int, int],
               lut: np.ndarray) -> np.ndarray:
    """cv2.warpAffine (INTER_LINEAR) on the gray image, then re-threshold."""
    height, width = out_shape
    inverse = np.linalg.inv(mat)[:2]
    to_gray = _CODE_TO_GRAY[lut]
    unknown = np.flatnonzero(lut == _UNK)
    if unknown.size:   # outside reads as an unknown gray, as cv2 users do with 205
        preferred = [g for g in (UNKNOWN_GRAY, 255 - UNKNOWN_GRAY) if lut[g] == _UNK]
        border = int(preferred[0] if preferred else unknown[0])
        warped = cv2.warpAffine(src, inverse, (width, height),
                                flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                                borderMode=cv2.BORDER_CONSTANT, borderValue=border)
        return cv2.LUT(warped, to_gray)
    # thresholds leave no unknown gray: mark the outside with a warped mask instead
    warped = cv2.warpAffine(src, inverse, (width, height),
                            flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                            borderMode=cv2.BORDER_REPLICATE)
    inside = cv2.warpAffine(np.full(src.shape, 255, np.uint8), inverse, (width, height),
                            flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                            borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    out = cv2.LUT(warped, to_gray)
    out[inside < 128] = UNKNOWN_GRAY
    return out


# --------------------------------------------------------------------------- thesis path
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
    code: np.ndarray       # (h + 2P, w + 2P) uint8 class codes, _OUT outside the image
    pad: int               # P
    padded_width: int      # w + 2P
    height: int            # h
    width: int             # w
    forward: np.ndarray    # (3, 3) matrix
    inverse: np.ndarray    # (3, 3) inverse
    axis_u: _Axis          # candidate claimers along u
    axis_v: _Axis          # along v
    gray_lut: np.ndarray   # (256,) uint8 output gray of each source gray


def _warp_thesis(src: np.ndarray, mat: np.ndarray, out_shape: tuple[int, int],
                 lut: np.ndarray) -> np.ndarray:
    """The thesis forward mapping (module docstring), via a flagged nearest gather."""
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

    workers = max(1, min(cv2.getNumThreads(), os.cpu_count() or 1, len(bands)))
    if workers == 1:
        for band in bands:
            solve_band(band)
    else:   # numpy releases the GIL in its loops; use the threads cv2 would use
        with ThreadPoolExecutor(max_workers=workers) as pool:
            list(pool.map(solve_band, bands))
    return out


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


def _prepare_source(src: np.ndarray, mat: np.ndarray, lut: np.ndarray) -> _Source:
    inverse = np.linalg.inv(mat)
    axis_u, axis_v = _candidate_range(inverse, 0), _candidate_range(inverse, 1)
    side = max(axis_u.high - axis_u.low + 1, axis_v.high - axis_v.low + 1)
    if side > _MAX_CANDIDATE_SIDE:
        scale = float(np.sqrt(abs(np.linalg.det(mat[:2, :2]))))
        raise InputError(f"warp: the thesis warp supports downscaling to about 1/16, got a "
                         f"scale of {scale:.3g}; use --warp fast (method='fast') for this map")
    # R = reach of the windows around the nearest source pixel; the exact solver
    # reads candidates of the 3x3 neighbours of pixels flagged up to R outside
    # the image, up to 4 R + 2 out
    reach = max(-axis_u.window[0], axis_u.window[1], -axis_v.window[0], axis_v.window[1])
    pad = 4 * reach + 2
    code = cv2.copyMakeBorder(cv2.LUT(src, lut), pad, pad, pad, pad, cv2.BORDER_CONSTANT,
                              value=_OUT)
    gray = cv2.copyMakeBorder(src, pad, pad, pad, pad, cv2.BORDER_REPLICATE)
    bit_of_code = np.zeros(256, np.uint8)
    bit_of_code[[_FREE, _OCC, _UNK]] = 1 << _FREE, 1 << _OCC, 1 << _UNK
    bits = cv2.LUT(code, bit_of_code)
    return _Source(gray=gray.reshape(-1), bits=bits.reshape(-1), code=code, pad=pad,
                   padded_width=gray.shape[1], height=src.shape[0], width=src.shape[1],
                   forward=mat, inverse=inverse, axis_u=axis_u, axis_v=axis_v,
                   gray_lut=_CODE_TO_GRAY[lut])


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
    return cv2.max(cv2.min(cv2.LUT(code, _CODE_TO_GRAY), cv2.bitwise_not(mixed)),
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
