"""``overlay.png``: the calibrated floor plan and the aligned sensor map in contrasting colours.

Floor-plan obstacles are drawn blue, sensor-map obstacles orange (where both
agree the pixel is dark purple); free space is white, unknown light gray.
Landmark marks (circles), SLAM key points (crosses) and labels (dots with
their ids) are drawn on top. Drawing uses OpenCV only (no display needed).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from mapcal import gridmap
from mapcal.atomic import atomic_write_bytes
from mapcal.calibrate import Calibration
from mapcal.errors import OutputError
from mapcal.transform import apply

OVERLAY_FILE = "overlay.png"
#: Largest overlay side in pixels; bigger maps are shrunk by an integer factor.
MAX_OVERLAY_SIDE = 3000
#: Smallest overlay side in pixels; smaller maps are enlarged by an integer factor (nearest).
MIN_OVERLAY_SIDE = 1200

_PLAN_BGR = np.array([200, 90, 20], dtype=np.uint8)      # blue
_SENSOR_BGR = np.array([0, 140, 255], dtype=np.uint8)    # orange
_BOTH_BGR = np.array([110, 30, 90], dtype=np.uint8)      # dark purple


def overlay_image(cal: Calibration, labels: Sequence[tuple[str, float, float]] = ()) -> np.ndarray:
    """BGR overlay of the calibration's maps, shape (H', W', 3), uint8.

    Parameters
    ----------
    cal : Calibration
        Must hold maps (``make_maps=True``).
    labels : sequence of (id, x, y)
        Labels in the map frame, metres.
    """
    if cal.calibrated_map is None or cal.aligned_sensor is None:
        raise OutputError("overlay needs a calibration with maps (make_maps=True)")
    m = cal.calibrated_map
    plan_occ = m.image < 100
    sens = cal.aligned_sensor
    sens_occ, sens_free = sens < 100, sens > 230
    known = (m.image > 230) | sens_free | plan_occ | sens_occ
    img = np.full((*m.image.shape, 3), 225, dtype=np.uint8)
    img[known] = 255
    img[plan_occ] = _PLAN_BGR
    img[sens_occ] = _SENSOR_BGR
    img[plan_occ & sens_occ] = _BOTH_BGR
    side = max(img.shape[:2])
    shrink = max(1, int(np.ceil(side / MAX_OVERLAY_SIDE)))
    grow = -(-MIN_OVERLAY_SIDE // side) if side < MIN_OVERLAY_SIDE else 1
    if shrink > 1:
        img = cv2.resize(img, (img.shape[1] // shrink, img.shape[0] // shrink),
                         interpolation=cv2.INTER_AREA)
    elif grow > 1:
        img = cv2.resize(img, (img.shape[1] * grow, img.shape[0] * grow),
                         interpolation=cv2.INTER_NEAREST)
    scale = grow / shrink    # overlay pixels per map pixel

    def to_px(xy: np.ndarray) -> np.ndarray:
        uv = gridmap.map_to_pixel(xy, m.resolution, m.origin, m.height)
        return np.rint((uv + 0.5) * scale - 0.5).astype(int)

    size = max(4, min(img.shape[:2]) // 80)
    font = max(0.35, min(img.shape[:2]) / 1500)
    marks = to_px(np.array([kp.map_xy for kp in cal.keypoints]))
    slam = to_px(apply(cal.slam_to_map_matrix(), np.array([kp.slam_xy for kp in cal.keypoints])))
    for kp, (mu, mv), (su, sv) in zip(cal.keypoints, marks, slam, strict=True):
        cv2.circle(img, (int(mu), int(mv)), size, (0, 160, 0), 2, cv2.LINE_AA)
        cv2.drawMarker(img, (int(su), int(sv)), (0, 0, 200), cv2.MARKER_CROSS, 2 * size, 2)
        cv2.putText(img, f"L{kp.landmark}", (int(mu) + size, int(mv) - size),
                    cv2.FONT_HERSHEY_SIMPLEX, 1.2 * font, (0, 110, 0), 2, cv2.LINE_AA)
    if labels:
        pts = to_px(np.array([[x, y] for _, x, y in labels], dtype=float))
        for (name, _, _), (u, v) in zip(labels, pts, strict=True):
            cv2.circle(img, (int(u), int(v)), max(2, size // 2), (60, 0, 160), -1, cv2.LINE_AA)
            cv2.putText(img, str(name), (int(u) + 3, int(v) + 3), cv2.FONT_HERSHEY_SIMPLEX, font,
                        (60, 0, 160), 1, cv2.LINE_AA)
    return img


def write_overlay(cal: Calibration, out_dir: Path,
                  labels: Sequence[tuple[str, float, float]] = ()) -> Path:
    """Write ``overlay.png`` into ``out_dir``; returns its path."""
    ok, data = cv2.imencode(".png", overlay_image(cal, labels))
    if not ok:  # pragma: no cover - cv2 failure
        raise OutputError(f"{out_dir}: could not encode {OVERLAY_FILE}")
    return atomic_write_bytes(Path(out_dir) / OVERLAY_FILE, data.tobytes())
