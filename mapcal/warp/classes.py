"""Occupancy classes of map image pixels (map_server trinary rule) and their codes.

Internal class codes are small integers usable as bit positions: free 0,
occupied 1, unknown 2, and 3 for "outside the image" (never a pixel's class).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from mapcal.errors import InputError
from mapcal.gridmap import FREE_GRAY, OCCUPIED_GRAY, UNKNOWN_GRAY, occupancy_from_image

CODE_FREE, CODE_OCCUPIED, CODE_UNKNOWN, CODE_OUTSIDE = 0, 1, 2, 3
#: map_saver output gray of each class code (a 256-entry table for cv2.LUT).
CODE_TO_GRAY = np.full(256, UNKNOWN_GRAY, dtype=np.uint8)
CODE_TO_GRAY[[CODE_FREE, CODE_OCCUPIED]] = FREE_GRAY, OCCUPIED_GRAY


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
    gray = check_gray(gray)
    lut = code_lut(occupied_thresh, free_thresh, negate)
    signed = np.array([0, 1, -1], dtype=np.int8)[lut]
    return signed[gray]


def code_lut(occupied_thresh: float, free_thresh: float, negate: bool) -> np.ndarray:
    """Internal class code (free 0, occupied 1, unknown 2) of each gray 0..255."""
    check_thresholds(occupied_thresh, free_thresh)
    return _code_lut(float(occupied_thresh), float(free_thresh), bool(negate)).copy()


@functools.lru_cache(maxsize=64)
def _code_lut(occupied_thresh: float, free_thresh: float, negate: bool) -> np.ndarray:
    """:func:`code_lut`, kept per thresholds (about 0.1 ms each time, 3 % of a strong shrink
    at 4000^2); callers get a copy."""
    levels = np.arange(256, dtype=np.uint8).reshape(1, 256)
    occ = occupancy_from_image(levels, mode="trinary", negate=negate,
                               occupied_thresh=occupied_thresh, free_thresh=free_thresh,
                               dialect="nav2")[0]
    lut = np.full(256, CODE_UNKNOWN, dtype=np.uint8)
    lut[occ == 0] = CODE_FREE
    lut[occ == 100] = CODE_OCCUPIED
    lut.flags.writeable = False
    return lut


def check_thresholds(occupied_thresh: float, free_thresh: float) -> None:
    """Raise InputError unless both thresholds are numbers in [0, 1]."""
    for name, value in (("occupied_thresh", occupied_thresh), ("free_thresh", free_thresh)):
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) \
                or not math.isfinite(float(value)) or not 0.0 <= float(value) <= 1.0:
            raise InputError(f"warp: {name} must be a number in [0, 1], got {value!r}")


def check_gray(gray: np.ndarray) -> np.ndarray:
    """The image as an array; InputError unless it is a non-empty 2-D uint8 array."""
    arr = np.asarray(gray)
    if arr.ndim != 2 or arr.dtype != np.uint8 or arr.size == 0:
        raise InputError(f"warp: the map image must be a non-empty 2-D uint8 gray array, got "
                         f"shape {arr.shape} dtype {arr.dtype}; convert it with "
                         f"mapcal.gridmap (read_gray_image) first")
    return arr
