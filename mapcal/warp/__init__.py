"""Warping map images by an affine matrix: the thesis forward mapping and a cv2 fast path.

The thesis (chapter 5.3.2 and 5.4.3, eq. 5-16..5-19; docs/method.md) warps a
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
top-left pixel (docs/formats.md, Conventions). A warp ``matrix`` is a forward 3x3 affine
map from source pixel ``(u, v, 1)`` to output pixel ``(u', v', 1)``. Angles
are radians, counter-clockwise as seen on screen.

The rule itself (claimers, holes, conflicts) is documented, and implemented,
in :mod:`mapcal.warp.thesis`; the occupancy classes in :mod:`mapcal.warp.classes`.

Engines
-------
The keep wall rule (``walls="keep"``) runs on one of two engines that give
identical images (tests/mapcal/test_warp_engines.py): ``"numpy"``, the method's
rule then the numpy scatter of the occupied pixels (:mod:`mapcal.warp.walls`),
and ``"compiled"``, numba kernels (:mod:`mapcal.warp.keep`): one pass over the
source and, for a shrinking thesis warp, the thesis solver only where free
meets unknown. The compiled engine is 2-110x faster (the most when shrinking
strongly: 4000^2 thin-wall plan, thesis at 0.1 82-107x, at 0.9 3.4x) in a process that has
numba loaded, but loading it costs a fresh process 0.5-1.2 s (numba's import
0.15-0.5 s plus its first dispatch and cache load; 0.55-0.86 s on this
project's 2-core machine at load 3, 1.1-1.2 s at load 4-7, 0.43-0.55 s inside
``mapcal calibrate``, which has SciPy loaded already; 7 s once per install
while the cache is written), more than the whole numpy warp of an ordinary
plan. ``engine="auto"`` (default, :func:`compiled_pays`) therefore takes the
compiled engine when numba is already loaded, or when the saving it would
bring, estimated from the source's pixel count, exceeds that load cost:

- a shrinking thesis warp (the numpy solver visits every source pixel): the
  compiled engine saved 35-50 ns per source pixel at 3000^2, 30-100 ns at
  4000^2 and 42-69 ns at 6000^2 (thin-wall and office plans of
  ``benchmarks/warp.py``, 23 deg, scales 0.1-0.8, 2 loaded cores), so it
  pays from :data:`COMPILED_MIN_PIXELS_SOLVER` = 25 M source pixels
  (about 1.2 s / 48 ns; a 5000 x 5000 px plan). In fresh ``mapcal
  calibrate`` runs on the demo plan scaled up, the plan warp took (numpy /
  compiled including numba's load) 0.21-0.32 / 0.36 s at 17.6 M pixels,
  0.73-0.80 / 0.43-0.56 s at 29 M and 0.49-0.95 / 0.36-0.45 s at 52 M: the
  break-even lies between the first two;
- any other keep warp (the kernels replace only the wall scatter): it saved
  5-20 ns per source pixel (4000^2, scales 0.1-1.37), so it pays from
  :data:`COMPILED_MIN_PIXELS_SCATTER` = 150 M (about 1.2 s / 8 ns).

``mapcal calibrate`` on ordinary plans thus never loads numba; once a large
plan's warp has loaded it, the sensor map's warp takes the kernels too.
"""

from __future__ import annotations

import math
from typing import Literal

import cv2
import numpy as np

from mapcal.errors import InputError, SizeLimitError
from mapcal.gridmap import OCCUPIED_GRAY, UNKNOWN_GRAY
from mapcal.warp.classes import CODE_TO_GRAY, CODE_UNKNOWN, check_gray, classify, code_lut
from mapcal.warp.keep import held_mask, shrinks, warp_thesis_keep
from mapcal.warp.thesis import TIE_TOLERANCE, warp_thesis
from mapcal.warp.walls import WALL_RULES, held_cell_indices, wall_cells, wall_cells_kept

__all__ = ["COMPILED_MIN_PIXELS_SCATTER", "COMPILED_MIN_PIXELS_SOLVER", "ENGINES", "METHODS",
           "MAX_OUTPUT_PIXELS", "TIE_TOLERANCE", "WALL_RULES", "WarpMethod", "classify",
           "code_lut", "compiled_pays", "enlarged_canvas", "rotation_about_centre", "wall_cells",
           "wall_cells_kept", "warp_map"]

WarpMethod = Literal["thesis", "fast"]
METHODS: tuple[str, ...] = ("thesis", "fast")
#: How the keep wall rule runs: ``auto`` (:func:`compiled_pays` decides), ``compiled``
#: (numba kernels, :mod:`mapcal.warp.keep`) or ``numpy`` (:mod:`mapcal.warp.walls`).
ENGINES: tuple[str, ...] = ("auto", "compiled", "numpy")
#: Source pixels from which a shrinking thesis warp loads numba (module docstring, Engines).
COMPILED_MIN_PIXELS_SOLVER = 25_000_000
#: Source pixels from which the other keep warps load numba (module docstring, Engines).
COMPILED_MIN_PIXELS_SCATTER = 150_000_000

#: Largest output image (pixels) warp_map will allocate.
MAX_OUTPUT_PIXELS = 400_000_000
#: cv2.warpAffine addresses source pixels with 16-bit coordinates.
_CV2_MAX_SIDE = 32_000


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
    (a, b), (c, d) = mat[:2, :2].tolist()
    det = a * d - b * c
    scale = max(abs(a), abs(b), abs(c), abs(d))
    if not abs(det) > 1e-12 * max(1.0, scale * scale):
        raise InputError(f"warp: matrix is singular (determinant {det:.3g}); the key points "
                         f"are probably coincident or collinear")
    return mat


# --------------------------------------------------------------------------- entry point
def compiled_pays(src_shape: tuple[int, int], matrix: np.ndarray, method: str) -> bool:
    """Whether the keep wall rule should run on the compiled kernels (``engine="auto"``).

    Parameters
    ----------
    src_shape : (int, int)
        Source image shape (h, w) in pixels.
    matrix : ndarray of shape (3, 3)
        Forward affine map, source pixel -> output pixel.
    method : {"thesis", "fast"}
        The warp method.

    Returns
    -------
    bool
        True when numba is already loaded in this process (a kernel call then
        costs no start-up), or when the source has at least
        :data:`COMPILED_MIN_PIXELS_SOLVER` pixels (a shrinking thesis warp,
        whose numpy solver the kernels replace) or
        :data:`COMPILED_MIN_PIXELS_SCATTER` pixels (otherwise: the kernels
        replace only the wall scatter); module docstring, Engines.
    """
    from mapcal.nav.jit import numba_loaded

    if numba_loaded():
        return True
    pixels = int(src_shape[0]) * int(src_shape[1])
    if method == "thesis" and shrinks(matrix):
        return pixels >= COMPILED_MIN_PIXELS_SOLVER
    return pixels >= COMPILED_MIN_PIXELS_SCATTER


def warp_map(gray: np.ndarray, matrix: np.ndarray, out_shape: tuple[int, int], *,
             method: str = "thesis", occupied_thresh: float = 0.65, free_thresh: float = 0.196,
             negate: bool = False, walls: str = "keep", engine: str = "auto") -> np.ndarray:
    """Warp an 8-bit map image by a forward affine matrix into a trinary map image.

    Parameters
    ----------
    gray : ndarray of shape (h, w), uint8
        Source map image (image row order, row 0 = top).
    matrix : array_like of shape (3, 3)
        Forward affine map from source pixel (u, v, 1) to output pixel
        (u', v', 1), pixel coordinates as in docs/formats.md, Conventions (u right, v
        down, origin at the top-left pixel's centre). See
        :func:`enlarged_canvas` for a canvas that loses no cell.
    out_shape : (int, int)
        Output shape (H, W) in pixels.
    method : {"thesis", "fast"}
        ``"thesis"``: the thesis forward mapping with the rule documented
        in :mod:`mapcal.warp.thesis` (rounding, duplicate merging,
        8-neighbourhood averaging of class conflicts, bilinear hole filling).
        ``"fast"``: ``cv2.warpAffine`` bilinear on the gray image (outside
        the source reads as an unknown gray), then :func:`classify`.
    occupied_thresh, free_thresh : float
        map_server thresholds that split the source gray into classes.
    negate : bool
        map_server ``negate`` of the source image.
    walls : {"keep", "average"}
        ``"keep"`` (default): an output cell that holds an occupied source
        pixel (its centre rounds into the cell) is occupied, whatever the
        method's rule gives - thin walls survive shrinking, as in Nav2's
        costmap downsampler (:mod:`mapcal.warp.walls`). Exactly the
        ``"average"`` result with those cells occupied (on large plans
        computed by compiled kernels, ``engine``). ``"average"``: the method's rule alone (the
        thesis' plain 8-neighbourhood average).
    engine : {"auto", "compiled", "numpy"}
        How the keep rule runs (module docstring, Engines): the same image
        either way. ``"auto"`` (default) takes the compiled kernels when numba
        is loaded or the plan is large enough that they repay loading it
        (:func:`compiled_pays`). Ignored for ``walls="average"``.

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
        singular matrix, unknown method, wall rule or engine, thresholds outside [0, 1], a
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
    if walls not in WALL_RULES:
        raise InputError(f"warp: unknown wall rule {walls!r} (--wall-rule); use one of "
                         f"{', '.join(WALL_RULES)}")
    if engine not in ENGINES:
        raise InputError(f"warp: unknown engine {engine!r}; use one of {', '.join(ENGINES)}")
    src = check_gray(gray)
    mat = _check_matrix(matrix)
    height, width = _check_shape(out_shape, "out_shape")
    if height * width > MAX_OUTPUT_PIXELS:
        raise SizeLimitError(f"warp: out_shape {out_shape!r} is over the limit of "
                             f"{MAX_OUTPUT_PIXELS} pixels")
    if max(src.shape) > _CV2_MAX_SIDE:
        raise SizeLimitError(f"warp: the map image is {src.shape[0]} x {src.shape[1]} pixels; "
                             f"sides over {_CV2_MAX_SIDE} are not supported (cv2 limit); crop it")
    lut = code_lut(occupied_thresh, free_thresh, negate)
    compiled = walls == "keep" and (
        engine == "compiled"
        or (engine == "auto" and compiled_pays(src.shape, mat, method)))
    if compiled and method == "thesis" and shrinks(mat):
        return warp_thesis_keep(src, mat, (height, width), lut)
    if method == "fast":
        out = _warp_fast(src, mat, (height, width), lut)
    else:
        out = warp_thesis(src, mat, (height, width), lut)
    if compiled:   # held cells are 255 in the mask: a saturating subtract makes them 0
        cv2.subtract(out, held_mask(src, lut, mat, (height, width)), dst=out)
    elif walls == "keep":
        out.reshape(-1)[held_cell_indices(cv2.LUT(src, lut), mat, (height, width),
                                          near_other_classes=True)] = OCCUPIED_GRAY
    return out


# --------------------------------------------------------------------------- fast path
def _warp_fast(src: np.ndarray, mat: np.ndarray, out_shape: tuple[int, int],
               lut: np.ndarray) -> np.ndarray:
    """cv2.warpAffine (INTER_LINEAR) on the gray image, then re-threshold."""
    height, width = out_shape
    inverse = np.linalg.inv(mat)[:2]
    to_gray = CODE_TO_GRAY[lut]
    unknown = np.flatnonzero(lut == CODE_UNKNOWN)
    if unknown.size:   # outside reads as an unknown gray, as cv2 users do with 205
        preferred = [g for g in (UNKNOWN_GRAY, 255 - UNKNOWN_GRAY) if lut[g] == CODE_UNKNOWN]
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
