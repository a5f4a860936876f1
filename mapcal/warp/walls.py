"""Thin walls through shrinking: which output cells hold an occupied source pixel.

When a map is shrunk (scale < 1) several source pixels fall into one output
cell. The thesis rule averages the grays of a mixed neighbourhood and the
cv2 path interpolates bilinearly; both turn a wall 2 px thick into free or
unknown space once a cell spans 6 px, and a planner then drives through it.
Nav2's costmap downsampler takes the maximum cost for the same reason. The
``keep`` wall rule (default) does the same here: a cell that *holds* an
occupied source pixel - the pixel's centre maps into it, the thesis' own
claim rule ``floor(A s + 1/2) = t`` - is occupied, whatever else it holds.

This module is the rule's plain numpy definition (:func:`wall_cells`, also
used for the counts in the calibration report): the scatter runs over the
occupied pixels only, in chunks, so its memory is bounded (about 100 MB of
temporaries) whatever the map's size; ``warp_map(engine="numpy")`` uses it.
The compiled engine computes the same cells in one pass over the source
(:mod:`mapcal.warp.keep`); the tests and ``benchmarks/warp.py`` check that
both give the same cells.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from mapcal.warp.classes import CODE_OCCUPIED

#: The wall rules: ``keep`` (a cell holding an occupied pixel is occupied) or
#: ``average`` (the thesis' plain rule, for reproducing the paper).
WALL_RULES: tuple[str, ...] = ("keep", "average")
#: Occupied pixels per scatter chunk (bounds the temporaries to ~100 MB).
_CHUNK = 2_000_000
#: Forward coordinates this close below a rounding tie (pixels) round up (as the thesis warp).
_TIE = 1e-9


def wall_cells(code: np.ndarray, matrix: np.ndarray, out_shape: tuple[int, int], *,
               near_other_classes: bool = False) -> np.ndarray:
    """Output cells that hold at least one occupied source pixel.

    Parameters
    ----------
    code : ndarray of shape (h, w), uint8
        Source class codes (:func:`mapcal.warp.classes.code_lut` applied to the image).
    matrix : ndarray of shape (3, 3)
        Forward affine map, source pixel (u, v, 1) -> output pixel (u', v', 1)
        (pixel centres, u right, v down).
    out_shape : (int, int)
        Output shape (H, W).
    near_other_classes : bool
        Scatter only occupied pixels with a pixel of another class (or the image
        edge) within the reach of an output cell's claimers and bilinear
        neighbours. The cells of the others hold only occupied pixels and read
        only occupied grays, so both warps already make them occupied: the
        result differs from the full one only in such cells, and
        ``warp_map(walls="keep")`` gives the same image either way, faster.

    Returns
    -------
    ndarray of shape out_shape, bool
        True where an occupied source pixel's centre rounds (half up) into the cell.

    Examples
    --------
    >>> code = np.zeros((4, 4), np.uint8); code[:, 1] = CODE_OCCUPIED   # a 1-px wall
    >>> wall_cells(code, np.diag([0.5, 0.5, 1.0]), (2, 2)).astype(int).tolist()
    [[1, 0], [1, 0]]
    """
    out = np.zeros(out_shape, dtype=bool)
    out.reshape(-1)[held_cell_indices(code, matrix, out_shape,
                                      near_other_classes=near_other_classes)] = True
    return out


def held_cell_indices(code: np.ndarray, matrix: np.ndarray, out_shape: tuple[int, int], *,
                      near_other_classes: bool = False) -> np.ndarray:
    """Flat indices (row-major, may repeat) of the cells :func:`wall_cells` marks.

    Cheaper than the mask when the output is large: ``out.reshape(-1)[idx] = 0``.
    """
    height, width = out_shape
    m = np.asarray(matrix, dtype=float)
    rows = np.arange(code.shape[0], dtype=np.float64)
    # the v part of the forward map, once per source row (plus the rounding half and the tie)
    row_u = m[0, 1] * rows + (m[0, 2] + 0.5 + _TIE)
    row_v = m[1, 1] * rows + (m[1, 2] + 0.5 + _TIE)
    occupied = code == CODE_OCCUPIED
    if near_other_classes:
        inv = np.linalg.inv(m)
        reach = int(math.ceil(0.5 * max(abs(inv[0, 0]) + abs(inv[0, 1]),
                                        abs(inv[1, 0]) + abs(inv[1, 1])))) + 1
        kernel = np.ones((2 * reach + 1, 2 * reach + 1), np.uint8)
        inner = cv2.erode(occupied.view(np.uint8), kernel, borderType=cv2.BORDER_CONSTANT,
                          borderValue=0)
        occupied &= inner == 0
    flat = np.flatnonzero(occupied)
    parts = []
    for start in range(0, flat.size, _CHUNK):   # bounded temporaries whatever the map
        v, u = np.divmod(flat[start:start + _CHUNK], code.shape[1])
        uf = u.astype(np.float64)
        tu = np.floor(m[0, 0] * uf + row_u[v]).astype(np.int64)
        tv = np.floor(m[1, 0] * uf + row_v[v]).astype(np.int64)
        inside = (tu >= 0) & (tu < width) & (tv >= 0) & (tv < height)
        parts.append(tv[inside] * width + tu[inside])
    return np.concatenate(parts) if parts else np.zeros(0, np.int64)


def wall_cells_kept(held: np.ndarray, warped: np.ndarray) -> tuple[int, int]:
    """How many of the cells holding plan walls are occupied in a warped map.

    Parameters
    ----------
    held : ndarray of shape (H, W), bool
        :func:`wall_cells` of the source.
    warped : ndarray of shape (H, W), uint8
        The warped map_saver image (0 occupied).

    Returns
    -------
    (kept, total) : tuple of int
    """
    total = int(np.count_nonzero(held))
    kept = int(np.count_nonzero(held & (warped == 0)))
    return kept, total
