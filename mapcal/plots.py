"""``overlay.png``: the calibrated floor plan and the aligned sensor map, readable on its own.

Floor-plan obstacles are drawn blue, sensor-map obstacles orange, cells where
both agree dark purple; free space is white, unknown light gray. Landmark
marks (green rings), SLAM key points (red crosses), labels (dots with their
ids on a white box, placed where they cover no other text or marker) and each
label's 95 % placement ellipse (from its ``cov``; magnified by a stated
factor when it would be smaller than a few pixels) are drawn on top. Around
the map: axes in metres (map frame), a scale bar and a legend. Drawing uses
OpenCV only (no display needed).
"""

from __future__ import annotations

import math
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
#: Largest map side in the overlay, pixels; bigger maps are shrunk by an integer factor.
MAX_OVERLAY_SIDE = 3000
#: Smallest map side in the overlay, pixels; smaller maps are enlarged by an integer factor.
MIN_OVERLAY_SIDE = 1200
#: chi-square(2) 95 % quantile: the 95 % ellipse is sqrt(5.991 * eigenvalue) along each axis.
CHI2_95 = 5.991

_PLAN_BGR = (200, 90, 20)       # blue
_SENSOR_BGR = (0, 140, 255)     # orange
_BOTH_BGR = (110, 30, 90)       # dark purple
_MARK_BGR = (0, 150, 0)         # green
_SLAM_BGR = (0, 0, 210)         # red
_LABEL_BGR = (150, 0, 150)      # magenta
_TEXT_BGR = (30, 30, 30)
_FONT = cv2.FONT_HERSHEY_SIMPLEX

Covariance = Sequence[Sequence[float]]


def _nice_step(span: float, target: int = 8) -> float:
    """A 1-2-5 step giving about ``target`` ticks over ``span``."""
    raw = max(span, 1e-9) / target
    mag = 10.0 ** math.floor(math.log10(raw))
    return next(m * mag for m in (1.0, 2.0, 5.0, 10.0) if m * mag >= raw)


def _map_image(cal: Calibration) -> np.ndarray:
    assert cal.calibrated_map is not None and cal.aligned_sensor is not None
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
    return img


class _Boxes:
    """Rectangles already used by text and markers (for placing labels without overlap)."""

    def __init__(self) -> None:
        self.boxes: list[tuple[int, int, int, int]] = []

    def free(self, box: tuple[int, int, int, int]) -> bool:
        x0, y0, x1, y1 = box
        return all(x1 <= a or x0 >= c or y1 <= b or y0 >= d for a, b, c, d in self.boxes)

    def add(self, box: tuple[int, int, int, int]) -> None:
        self.boxes.append(box)


def _text(img: np.ndarray, text: str, org: tuple[int, int], scale: float,
          colour: tuple[int, int, int],
          thick: int = 1) -> None:
    """Text on a white box (readable over any map colour); ``org`` is the top-left corner."""
    (tw, th), base = cv2.getTextSize(text, _FONT, scale, thick)
    x, y = org
    cv2.rectangle(img, (x - 2, y - 2), (x + tw + 2, y + th + base + 1), (255, 255, 255), -1)
    cv2.putText(img, text, (x, y + th), _FONT, scale, colour, thick, cv2.LINE_AA)


def _place_text(img: np.ndarray, used: _Boxes, text: str, anchor: tuple[int, int], gap: int,
                scale: float, colour: tuple[int, int, int], thick: int = 1) -> None:
    """Write ``text`` beside ``anchor`` at the first of 8 positions that covers nothing drawn."""
    (tw, th), base = cv2.getTextSize(text, _FONT, scale, thick)
    h = th + base
    ax, ay = anchor
    options = [(ax + gap, ay - h // 2), (ax - gap - tw, ay - h // 2), (ax - tw // 2, ay - gap - h),
               (ax - tw // 2, ay + gap), (ax + gap, ay - gap - h), (ax + gap, ay + gap),
               (ax - gap - tw, ay - gap - h), (ax - gap - tw, ay + gap)]
    pick = options[0]
    for x, y in options:
        box = (x - 2, y - 2, x + tw + 2, y + h + 1)
        inside = box[0] >= 0 and box[1] >= 0 and box[2] < img.shape[1] and box[3] < img.shape[0]
        if inside and used.free(box):
            pick = (x, y)
            break
    used.add((pick[0] - 2, pick[1] - 2, pick[0] + tw + 2, pick[1] + h + 1))
    _text(img, text, pick, scale, colour, thick)


def landmark_text(landmark: str) -> str:
    """How a landmark is named on the overlay: ``L1`` for numeric ids, else the id itself.

    Examples
    --------
    >>> landmark_text("1"), landmark_text("LED-A")
    ('L1', 'LED-A')
    """
    return f"L{landmark}" if landmark.isdigit() else landmark


def overlay_image(cal: Calibration, labels: Sequence[tuple[str, float, float]] = (),
                  covariances: Sequence[Covariance | None] | None = None) -> np.ndarray:
    """BGR overlay of the calibration's maps with axes, scale bar and legend, uint8.

    Parameters
    ----------
    cal : Calibration
        Must hold maps (``make_maps=True``).
    labels : sequence of (id, x, y)
        Labels in the map frame, metres.
    covariances : sequence of 2×2 (m², map frame) or None, optional
        Each label's placement covariance; its 95 % ellipse is drawn.

    Returns
    -------
    ndarray of shape (H', W', 3), uint8
    """
    if cal.calibrated_map is None or cal.aligned_sensor is None:
        raise OutputError("overlay needs a calibration with maps (make_maps=True)")
    m = cal.calibrated_map
    img = _map_image(cal)
    side = max(img.shape[:2])
    shrink = max(1, int(np.ceil(side / MAX_OVERLAY_SIDE)))
    grow = -(-MIN_OVERLAY_SIDE // side) if side < MIN_OVERLAY_SIDE else 1
    if shrink > 1:
        img = cv2.resize(img, (img.shape[1] // shrink, img.shape[0] // shrink),
                         interpolation=cv2.INTER_AREA)
    elif grow > 1:
        img = cv2.resize(img, (img.shape[1] * grow, img.shape[0] * grow),
                         interpolation=cv2.INTER_NEAREST)
    scale = grow / shrink                      # overlay pixels per map cell
    px_per_m = scale / m.resolution

    def to_px(xy: np.ndarray) -> np.ndarray:
        uv = gridmap.map_to_pixel(np.asarray(xy, dtype=float).reshape(-1, 2), m.resolution,
                                  m.origin, m.height)
        return np.rint((uv + 0.5) * scale - 0.5).astype(int)

    font = max(0.45, min(img.shape[:2]) / 1800)
    size = max(6, min(img.shape[:2]) // 90)
    used = _Boxes()
    marks = to_px(np.array([kp.map_xy for kp in cal.keypoints]))
    slam = to_px(apply(cal.slam_to_map_matrix(), np.array([kp.slam_xy for kp in cal.keypoints])))
    for (mu, mv), (su, sv) in zip(marks, slam, strict=True):
        used.add((mu - size, mv - size, mu + size, mv + size))
        used.add((su - size, sv - size, su + size, sv + size))
    magnify = 1.0
    if labels and covariances:
        axes_m = [math.sqrt(CHI2_95 * max(float(np.linalg.eigvalsh(np.asarray(c))[-1]), 0.0))
                  for c in covariances if c is not None]
        if axes_m:
            median_px = float(np.median(axes_m)) * px_per_m
            while median_px * magnify < 6.0 and magnify < 1e4:
                magnify *= 10.0
    if labels:
        pts = to_px(np.array([[x, y] for _, x, y in labels], dtype=float))
        for k, (u, v) in enumerate(pts):
            cov = None if not covariances else covariances[k]
            if cov is not None:
                vals, vecs = np.linalg.eigh(np.asarray(cov, dtype=float))
                half = np.sqrt(CHI2_95 * np.maximum(vals, 0.0)) * px_per_m * magnify
                # map y is up, image v is down: the angle flips sign
                angle = -math.degrees(math.atan2(vecs[1, 1], vecs[0, 1]))
                cv2.ellipse(img, (int(u), int(v)), (max(1, int(round(half[1]))),
                                                    max(1, int(round(half[0])))),
                            angle, 0, 360, _LABEL_BGR, 1, cv2.LINE_AA)
            cv2.circle(img, (int(u), int(v)), max(3, size // 3), _LABEL_BGR, -1, cv2.LINE_AA)
            used.add((u - 4, v - 4, u + 4, v + 4))
    for kp, (mu, mv), (su, sv) in zip(cal.keypoints, marks, slam, strict=True):
        colour = _MARK_BGR if kp.inlier else (0, 0, 0)
        cv2.circle(img, (int(mu), int(mv)), size, colour, 2, cv2.LINE_AA)
        cv2.drawMarker(img, (int(su), int(sv)), _SLAM_BGR, cv2.MARKER_CROSS, 2 * size, 2)
        name = landmark_text(kp.landmark) + ("" if kp.inlier else " (left out)")
        _place_text(img, used, name, (int(mu), int(mv)), size + 4, 1.1 * font, (0, 100, 0), 2)
    for (name, _, _), (u, v) in zip(labels, to_px(np.array([[x, y] for _, x, y in labels],
                                                           dtype=float)) if labels else [],
                                    strict=True):
        _place_text(img, used, str(name), (int(u), int(v)), 6, font, _LABEL_BGR, 1)
    _scale_bar(img, px_per_m, font)
    return _frame(img, m, scale, font, magnify, bool(labels), bool(covariances))


def _scale_bar(img: np.ndarray, px_per_m: float, font: float) -> None:
    """A black-and-white scale bar in the map's lower-left corner."""
    length_m = _nice_step(img.shape[1] / px_per_m, 5)
    length = int(round(length_m * px_per_m))
    x0, y0 = 20, img.shape[0] - 25
    cv2.rectangle(img, (x0 - 8, y0 - 34), (x0 + length + 70, y0 + 14), (255, 255, 255), -1)
    cv2.rectangle(img, (x0, y0 - 6), (x0 + length, y0), (0, 0, 0), -1)
    cv2.rectangle(img, (x0 + length // 2, y0 - 6), (x0 + length, y0), (255, 255, 255), -1)
    cv2.rectangle(img, (x0, y0 - 6), (x0 + length, y0), (0, 0, 0), 1)
    cv2.putText(img, f"{length_m:g} m", (x0 + length + 8, y0), _FONT, font, _TEXT_BGR, 1,
                cv2.LINE_AA)


def _frame(img: np.ndarray, m: gridmap.OccupancyMap, scale: float, font: float,
           magnify: float, has_labels: bool, has_ellipses: bool) -> np.ndarray:
    """Put the map in a frame with metre axes (map frame) and a legend on the right."""
    (_, th), _ = cv2.getTextSize("0", _FONT, font, 1)
    left, bottom, top, right = int(9 * th) + 10, int(4 * th) + 10, 2 * th, int(26 * th)
    h, w = img.shape[:2]
    out = np.full((h + top + bottom, w + left + right, 3), 255, np.uint8)
    out[top:top + h, left:left + w] = img
    cv2.rectangle(out, (left - 1, top - 1), (left + w, top + h), (0, 0, 0), 1)
    x0, y0 = m.origin[0], m.origin[1]
    px_per_m = scale / m.resolution
    x1, y1 = x0 + w / px_per_m, y0 + h / px_per_m
    step = _nice_step(max(x1 - x0, y1 - y0))
    for x in np.arange(math.ceil(x0 / step) * step, x1 + 1e-9, step):
        u = left + int(round((x - x0) * px_per_m))
        cv2.line(out, (u, top + h), (u, top + h + 6), (0, 0, 0), 1)
        text = f"{x:g}"
        (tw, _), _ = cv2.getTextSize(text, _FONT, font, 1)
        cv2.putText(out, text, (u - tw // 2, top + h + 8 + th), _FONT, font, _TEXT_BGR, 1,
                    cv2.LINE_AA)
    for y in np.arange(math.ceil(y0 / step) * step, y1 + 1e-9, step):
        v = top + h - int(round((y - y0) * px_per_m))
        cv2.line(out, (left - 6, v), (left, v), (0, 0, 0), 1)
        text = f"{y:g}"
        (tw, _), _ = cv2.getTextSize(text, _FONT, font, 1)
        cv2.putText(out, text, (left - 10 - tw, v + th // 2), _FONT, font, _TEXT_BGR, 1,
                    cv2.LINE_AA)
    cv2.putText(out, "x [m] (map frame)", (left + w // 2 - 6 * th, top + h + 3 * th + 6), _FONT,
                font, _TEXT_BGR, 1, cv2.LINE_AA)
    cv2.putText(out, "y [m]", (8, top + h // 2), _FONT, font, _TEXT_BGR, 1, cv2.LINE_AA)
    _legend(out, (left + w + 2 * th, top + th), th, font, magnify, has_labels, has_ellipses)
    return out


def _legend(out: np.ndarray, org: tuple[int, int], th: int, font: float, magnify: float,
            has_labels: bool, has_ellipses: bool) -> None:
    x, y = org
    row = int(2.2 * th)
    sw = int(1.6 * th)
    cv2.putText(out, "Legend", (x, y + th), _FONT, 1.1 * font, _TEXT_BGR, 2, cv2.LINE_AA)
    y += row + th
    swatches = [(_PLAN_BGR, "floor-plan obstacle"), (_SENSOR_BGR, "sensor-map obstacle"),
                (_BOTH_BGR, "obstacle in both"), ((255, 255, 255), "free (either map)"),
                ((225, 225, 225), "unknown")]
    for colour, text in swatches:
        cv2.rectangle(out, (x, y), (x + sw, y + sw), colour, -1)
        cv2.rectangle(out, (x, y), (x + sw, y + sw), (0, 0, 0), 1)
        cv2.putText(out, text, (x + sw + th, y + sw - 2), _FONT, font, _TEXT_BGR, 1, cv2.LINE_AA)
        y += row
    c = (x + sw // 2, y + sw // 2)
    cv2.circle(out, c, sw // 2, _MARK_BGR, 2, cv2.LINE_AA)
    cv2.putText(out, "landmark mark on the plan", (x + sw + th, y + sw - 2), _FONT, font,
                _TEXT_BGR, 1, cv2.LINE_AA)
    y += row
    cv2.drawMarker(out, (x + sw // 2, y + sw // 2), _SLAM_BGR, cv2.MARKER_CROSS, sw, 2)
    cv2.putText(out, "robot (SLAM) at the light", (x + sw + th, y + sw - 2), _FONT, font,
                _TEXT_BGR, 1, cv2.LINE_AA)
    y += row
    cv2.circle(out, (x + sw // 2, y + sw // 2), sw // 2, (0, 0, 0), 2, cv2.LINE_AA)
    cv2.putText(out, "landmark left out", (x + sw + th, y + sw - 2), _FONT, font,
                _TEXT_BGR, 1, cv2.LINE_AA)
    y += row
    if has_labels:
        cv2.circle(out, (x + sw // 2, y + sw // 2), max(3, sw // 4), _LABEL_BGR, -1, cv2.LINE_AA)
        cv2.putText(out, "label", (x + sw + th, y + sw - 2), _FONT, font, _TEXT_BGR, 1,
                    cv2.LINE_AA)
        y += row
    if has_ellipses:
        cv2.ellipse(out, (x + sw // 2, y + sw // 2), (sw // 2, sw // 3), 0, 0, 360, _LABEL_BGR,
                    1, cv2.LINE_AA)
        text = "95 % placement ellipse" + (f" (x{magnify:g})" if magnify > 1 else "")
        cv2.putText(out, text, (x + sw + th, y + sw - 2), _FONT, font, _TEXT_BGR, 1, cv2.LINE_AA)


def write_overlay(cal: Calibration, out_dir: Path,
                  labels: Sequence[tuple[str, float, float]] = (),
                  covariances: Sequence[Covariance | None] | None = None) -> Path:
    """Write ``overlay.png`` into ``out_dir``; returns its path."""
    ok, data = cv2.imencode(".png", overlay_image(cal, labels, covariances))
    if not ok:  # pragma: no cover - cv2 failure
        raise OutputError(f"{out_dir}: could not encode {OVERLAY_FILE}")
    return atomic_write_bytes(Path(out_dir) / OVERLAY_FILE, data.tobytes())
