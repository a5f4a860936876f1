"""Bright LED blobs, their stripe-free outline, and the outline points that lie on the LED's edge.

Steps (thesis 3.3.2 / 3.4, made robust):

1. :func:`find_blobs` -- threshold a block-averaged copy of the frame above the
   background, close the rolling-shutter stripes vertically, and take the
   connected components as candidate LEDs (regions of interest).
2. :func:`led_region` -- inside a region, classify the rows' levels into "on"
   and "off" (the off level is above the background), threshold half-way to the
   off level, close the stripes with a vertical line longer than the longest
   off run (the thesis's morphology), keep the largest component.
3. :func:`edge_points` -- the region's outer contour minus the points that are
   not on the LED's own edge: points on the image border, and points in
   concavities of the region (an occluder biting into the disk), judged by
   their distance from the region's convex hull. (The thesis deletes both
   points of a pair whose midpoint is dark; the hull test is the same idea
   without the O(N^2) pairs and keeps boundary points whose chord crosses the
   shadow.) Straight occluder edges stay; the RANSAC circle fit in
   :mod:`~mapcal.vlp.pose` removes them.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class Background:
    """Background level and pixel noise of a frame (gray levels)."""

    level: float
    sigma: float


@dataclass(frozen=True)
class Blob:
    """A candidate LED: region of interest in full-frame pixels (rows r0:r1, cols c0:c1)."""

    r0: int
    r1: int
    c0: int
    c1: int
    peak: float


@dataclass(frozen=True)
class LedRegion:
    """The lit LED region inside a blob's region of interest.

    Attributes
    ----------
    mask : ndarray of shape (H, W), bool
        Stripe-free lit region (ROI coordinates).
    lit : ndarray of shape (H, W), bool
        Pixels above the threshold before closing (for the stripe signal).
    threshold : float
        Gray level used.
    on_level, off_level : float
        Estimated LED levels (gray), above the background.
    """

    mask: np.ndarray
    lit: np.ndarray
    threshold: float
    on_level: float
    off_level: float


def estimate_background(gray: np.ndarray) -> Background:
    """Median and robust noise (MAD of horizontal neighbour differences) of a frame."""
    sub = np.asarray(gray[::8, ::8], dtype=np.float32)
    level = float(np.median(sub))
    rows = np.asarray(gray[::16, :], dtype=np.float32)
    diff = (rows[:, 1::2] - rows[:, 0:-1:2]).ravel()
    sigma = float(1.4826 * np.median(np.abs(diff - np.median(diff))) / np.sqrt(2.0))
    return Background(level, max(sigma, 0.5))


def find_blobs(gray: np.ndarray, bg: Background, close_rows: int, min_diameter_px: float = 6.0,
               max_side: int = 512) -> list[Blob]:
    """Candidate LED regions of a frame.

    Parameters
    ----------
    gray : ndarray of shape (H, W)
        Frame, any numeric type.
    bg : Background
    close_rows : int
        Vertical closing length, full-resolution rows (longer than any off run).
    min_diameter_px : float
        Smaller blobs are ignored.
    max_side : int
        The search runs on a block-averaged copy no larger than this.

    Returns
    -------
    list of Blob
    """
    h, w = gray.shape
    k = max(1, int(np.ceil(max(h, w) / max_side)))
    src = gray if gray.dtype in (np.uint8, np.uint16, np.float32) else gray.astype(np.float32)
    small = cv2.resize(src, (w // k, h // k), interpolation=cv2.INTER_AREA).astype(np.float32)
    peak = float(small.max())
    contrast = peak - bg.level
    if contrast < 12 * bg.sigma / k + 4:
        return []
    thr = bg.level + max(6 * bg.sigma / k, 0.12 * contrast)
    binary = (small > thr).astype(np.uint8)
    kr = max(3, int(np.ceil(close_rows / k)) + 2)
    mask = cv2.morphologyEx(binary, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_RECT,
                                                                             (3, kr)))
    n, _, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    blobs = []
    min_area = max(2.0, (min_diameter_px / k) ** 2 * 0.2)
    pad = 2 * k + 6
    for i in range(1, n):
        x, y, bw, bh, area = (int(v) for v in stats[i])
        if area < min_area:
            continue
        r0, r1 = max(0, y * k - pad), min(h, (y + bh) * k + pad)
        c0, c1 = max(0, x * k - pad), min(w, (x + bw) * k + pad)
        blobs.append(Blob(r0, r1, c0, c1, float(small[y:y + bh, x:x + bw].max())))
    return blobs


def _two_levels(values: np.ndarray) -> tuple[float, float]:
    """(low, high) cluster centres of 1-D values (Otsu split); equal when one cluster."""
    v = np.sort(values)
    if len(v) < 4 or v[-1] - v[0] < 1e-6:
        m = float(np.median(v))
        return m, m
    csum = np.cumsum(v)
    n = len(v)
    k = np.arange(1, n)
    m0 = csum[:-1] / k
    m1 = (csum[-1] - csum[:-1]) / (n - k)
    between = k * (n - k) * (m1 - m0) ** 2
    j = int(np.argmax(between))
    low, high = float(np.median(v[:j + 1])), float(np.median(v[j + 1:]))
    if high - low < 0.15 * (v[-1] - v[0]):
        m = float(np.median(v))
        return m, m
    return low, high


def distance_to_polygon(pts: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Distance (N,) of points (N, 2) from the closed polygon (M, 2) outline (vectorised)."""
    a = poly
    b = np.roll(poly, -1, axis=0)
    ab = b - a
    len2 = np.maximum((ab ** 2).sum(axis=1), 1e-12)
    t = ((pts[:, None, :] - a[None]) * ab[None]).sum(axis=2) / len2[None]
    proj = a[None] + np.clip(t, 0, 1)[:, :, None] * ab[None]
    return np.sqrt(((pts[:, None, :] - proj) ** 2).sum(axis=2)).min(axis=1)


def led_region(roi: np.ndarray, bg: Background, close_rows: int) -> LedRegion | None:
    """The stripe-free lit LED region in a region of interest.

    Parameters
    ----------
    roi : ndarray of shape (H, W), float32
        Gray levels of the region of interest.
    bg : Background
    close_rows : int
        Vertical closing length in rows (> longest off run).

    Returns
    -------
    LedRegion or None
        None when no row is clearly lit.
    """
    smooth = cv2.blur(roi, (3, 3))
    rowmax = smooth.max(axis=1)
    lit_rows = rowmax > bg.level + 8 * bg.sigma / 3 + 2
    if lit_rows.sum() < 2:
        return None
    off, on = _two_levels(rowmax[lit_rows])
    thr = max(bg.level + 0.5 * (off - bg.level), bg.level + 5 * bg.sigma / 3 + 1)
    lit = smooth > thr
    pad = close_rows // 2 + 2  # zero margin: closing must not grow the region to the ROI edge
    m = cv2.copyMakeBorder(lit.astype(np.uint8), pad, pad, 2, 2, cv2.BORDER_CONSTANT, value=0)
    m = cv2.morphologyEx(m, cv2.MORPH_CLOSE,
                         cv2.getStructuringElement(cv2.MORPH_RECT, (1, close_rows + 2)))
    m = cv2.morphologyEx(m, cv2.MORPH_OPEN, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3)))
    m = np.ascontiguousarray(m[pad:-pad, 2:-2])
    n, labels, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
    if n < 2:
        return None
    best = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    mask = labels == best
    return LedRegion(mask, lit & mask, float(thr), on, off)


def edge_points(mask: np.ndarray, origin: tuple[int, int], image_shape: tuple[int, int],
                concave_px: float = 1.5, border_px: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Outline of a region with its image-border and concave (occluder) points marked.

    Parameters
    ----------
    mask : ndarray of shape (H, W), bool
        Region in ROI coordinates.
    origin : (int, int)
        (row, col) of the ROI's top-left pixel in the frame.
    image_shape : (int, int)
        Frame (height, width).
    concave_px : float
        Points farther than this inside the region's convex hull are occluder edges.
    border_px : int
        Points this close to the frame's edge are the border, not the LED.

    Returns
    -------
    uv : ndarray of shape (N, 2)
        Outline points, frame pixels (u, v), half a pixel outward from the
        contour pixels' centres (the edge between lit and dark pixels).
    keep : ndarray of shape (N,), bool
        True for points that may lie on the LED's edge.
    """
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL,
                                   cv2.CHAIN_APPROX_NONE)
    if not contours:
        return np.zeros((0, 2)), np.zeros(0, dtype=bool)
    c = max(contours, key=len)
    pts = c.reshape(-1, 2).astype(float)
    hull = cv2.convexHull(c).reshape(-1, 2).astype(float)
    dist = distance_to_polygon(pts, hull) if len(hull) >= 3 else np.zeros(len(pts))
    uv = pts + np.array([origin[1], origin[0]], dtype=float)
    cen = uv.mean(axis=0)
    out = uv - cen
    norm = np.maximum(np.hypot(out[:, 0], out[:, 1]), 1e-9)
    uv = uv + 0.5 * out / norm[:, None]
    h, w = image_shape
    on_border = ((uv[:, 0] < border_px) | (uv[:, 1] < border_px)
                 | (uv[:, 0] > w - 1 - border_px) | (uv[:, 1] > h - 1 - border_px))
    keep = (dist <= concave_px) & ~on_border
    return uv, keep
