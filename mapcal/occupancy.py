"""Occupancy values of map images: the map_server rules (Nav2 and ROS 1 dialects).

:func:`occupancy_from_image` is the one home of the threshold, scale-mode, raw-mode
and alpha rules; :mod:`mapcal.gridmap` (maps) and :mod:`mapcal.warp` (warped
images) both use it.
"""

from __future__ import annotations

import numpy as np

from mapcal.errors import InputError
from mapcal.imageio import luminance, to_8bit

MODES = ("trinary", "scale", "raw")
DIALECTS = ("nav2", "ros1")


def occupancy_from_image(pixels: np.ndarray, *, mode: str = "trinary", negate: bool = False,
                         occupied_thresh: float = 0.65, free_thresh: float = 0.196,
                         dialect: str = "nav2") -> np.ndarray:
    """OccupancyGrid values of a map image, as map_server computes them.

    Parameters
    ----------
    pixels : ndarray of shape (H, W) or (H, W, C), uint8
        The image as stored, channels R, G, B(, A) (C = 2 is gray + alpha).
    mode : {"trinary", "scale", "raw"}
    negate : bool
        Swap black and white before thresholding.
    occupied_thresh, free_thresh : float
        Occupancy probability thresholds in [0, 1].
    dialect : {"nav2", "ros1"}
        ``"nav2"``: Nav2 main/jazzy ``map_io``: Rec. 601 luma of colour
        pixels as gray (:func:`mapcal.imageio.luminance`; humble averaged),
        inclusive thresholds (``>= occ``, ``<= free``; free wins), float32
        arithmetic, scale ``round(100 (p - free) / (occ - free))``, alpha < 255
        unknown in trinary and scale, raw = gray if <= 100 else -1.
        ``"ros1"``: ROS 1 ``image_loader.cpp``: strict thresholds, scale
        ``int(1 + 98 ratio)``, raw = gray wrapped to int8, and its alpha quirks
        (trinary averages alpha in as a colour; scale takes the last channel,
        the blue byte of an RGB image, as alpha and makes 0 unknown).

    Returns
    -------
    ndarray of shape (H, W), int8
        0..100 or -1, in IMAGE row order (row 0 = top); flip for nav_msgs order.
    """
    if mode not in MODES:
        raise InputError(f"unknown map mode {mode!r}; use one of {', '.join(MODES)}")
    if dialect not in DIALECTS:
        raise InputError(f"unknown map dialect {dialect!r}; use one of {', '.join(DIALECTS)}")
    px = to_8bit(np.asarray(pixels))
    if dialect == "ros1":
        return _occupancy_ros1(px, mode, negate, occupied_thresh, free_thresh)
    return _occupancy_nav2(px, mode, negate, occupied_thresh, free_thresh)


def _occupancy_nav2(px: np.ndarray, mode: str, negate: bool, occ_th: float,
                    free_th: float) -> np.ndarray:
    gray, alpha = luminance(px)
    # the value depends on the gray level alone: apply the rule to the 256 levels, then look up
    levels = _nav2_levels(mode, negate, occ_th, free_th)
    if gray.size == 0:
        out = levels[gray]
    else:  # cv2's table look-up: several times numpy's fancy indexing on a map
        import cv2  # here, not at the top: `mapcal --help` must not load OpenCV

        out = cv2.LUT(np.ascontiguousarray(gray), levels.view(np.uint8)).view(np.int8)
    if alpha is not None and mode != "raw":
        out[alpha < 255] = -1
    return out


def _nav2_levels(mode: str, negate: bool, occ_th: float, free_th: float) -> np.ndarray:
    """Nav2 ``map_io``'s OccupancyGrid value of each gray level 0..255 (int8, shape (256,))."""
    gray = np.arange(256, dtype=np.uint8)
    if mode == "raw":
        return np.where(gray <= 100, gray, -1).astype(np.int8)
    norm = gray.astype(np.float32) / np.float32(255.0)
    if not negate:
        norm = np.float32(1.0) - norm
    occ_f, free_f = np.float32(occ_th), np.float32(free_th)
    occupied = norm >= occ_f
    free = norm <= free_f
    out = np.full(gray.shape, -1, dtype=np.int8)
    out[occupied] = 100
    out[free] = 0
    if mode == "scale":
        mid = ~occupied & ~free
        ratio = (norm[mid] - free_f) / (occ_f - free_f)
        out[mid] = np.floor(ratio * np.float32(100.0) + np.float32(0.5)).astype(np.int8)
    return out


def _occupancy_ros1(px: np.ndarray, mode: str, negate: bool, occ_th: float,
                    free_th: float) -> np.ndarray:
    chans = px[:, :, None] if px.ndim == 2 else px
    n_channels = chans.shape[2]
    # image_loader.cpp: the alpha test reads the LAST byte whenever there is more than one
    # channel (for RGB that is blue); trinary mode averages every byte, alpha included.
    has_alpha_mask = n_channels in (2, 4)
    avg_channels = n_channels if (mode == "trinary" or not has_alpha_mask) else n_channels - 1
    color_avg = chans[:, :, :avg_channels].astype(np.float64).sum(axis=2) / avg_channels
    alpha = np.ones(color_avg.shape) if n_channels == 1 else chans[:, :, -1].astype(np.float64)
    if negate:
        color_avg = 255.0 - color_avg
    if mode == "raw":
        return color_avg.astype(np.uint8).view(np.int8)
    occ = (255.0 - color_avg) / 255.0
    out = np.full(color_avg.shape, -1, dtype=np.int8)
    occupied = occ > occ_th
    free = (occ < free_th) & ~occupied
    out[occupied] = 100
    out[free] = 0
    if mode == "scale":
        mid = ~occupied & ~free & (alpha >= 1.0)
        ratio = (occ[mid] - free_th) / (occ_th - free_th)
        out[mid] = (1.0 + 98.0 * ratio).astype(np.uint8).astype(np.int8)
    return out
