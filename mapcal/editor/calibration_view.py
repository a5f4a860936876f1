"""A calibration's results as the editor shows them on the plan.

Reads a calibrate ``--out`` folder's ``calibration.yaml`` (per key point
``residual_m``, ``loo_residual_m``, ``inlier``) and, when present,
``labels.yaml`` (per label ``r95_m``), and turns the metric numbers into plan
pixels with the calibration's own ``layout_to_map``:

- ``fitted_px``: where the fitted transform puts the light the robot saw, on the
  plan (the key point's SLAM position through ``slam_to_map`` and the inverse of
  ``layout_to_map``, less the key point's offset from its mark). For an outlier
  this is where the mark probably belongs.
- ``r95_px``: a label's 95 % placement radius in plan pixels.

calibration.yaml keeps no record of the layout it was made from, so whether it
belongs to the layout being edited is judged from its key points
(:func:`check_calibration_belongs`): a calibration of another floor plan is
refused, one of this plan edited since (landmarks removed or moved) is shown
with warnings.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mapcal.errors import InputError
from mapcal.imageio import load_yaml_mapping
from mapcal.layout import LayoutFields, normalise_id

CALIBRATION_FILE = "calibration.yaml"
LABELS_FILE = "labels.yaml"

#: How far outside the plan a key point of it may lie, as a fraction of the plan's width and height.
#: A key point is where the robot stood under a light (its mark plus the robot's offset), on the
#: floor the plan shows; the margin leaves room for noise near the plan's edge.
OUTSIDE_MARGIN = 0.10

#: A key point farther than this from its landmark's mark (metres, at the calibration's scale)
#: was not made from that mark: the robot's offset from its light is under 1.5 m (calibrate warns
#: beyond that), so the mark was moved since, or the key point is of another plan.
MOVED_M = 3.0


def _ids(ids: Sequence[str], limit: int = 8) -> str:
    shown = ", ".join(ids[:limit])
    return shown + (f" and {len(ids) - limit} more" if len(ids) > limit else "")


def check_calibration_belongs(keypoints: Sequence[tuple[str, tuple[float, float]]],
                              marks: Mapping[str, tuple[float, float]],
                              image_size: tuple[int, int] | None, metres_per_px: float | None,
                              where: str, layout_name: str) -> list[str]:
    """Refuse a calibration of another floor plan; warn about one of this plan edited since.

    Parameters
    ----------
    keypoints : sequence of (landmark id, layout_px)
        The calibration's key points: normalised ids, plan pixels (u, v).
    marks : mapping
        The layout's landmarks: id -> mark, plan pixels (u, v).
    image_size : (width, height) or None
        The plan's size in pixels; None skips the outside-the-plan test.
    metres_per_px : float or None
        The calibration's plan scale (from ``layout_to_map``); None skips the
        distance-to-mark test.
    where, layout_name : str
        The calibration folder and the layout file, for messages.

    Returns
    -------
    list of str
        Warnings, one line each: key-point landmarks the layout no longer has,
        marks farther than :data:`MOVED_M` from their key point.

    Raises
    ------
    InputError
        The calibration is of another plan: a key point lies outside the plan by
        more than :data:`OUTSIDE_MARGIN` of its size, none of its landmarks is in
        the layout, or most of those that are lie farther than :data:`MOVED_M`
        from their marks.
    """
    fix = f"give the --out folder of a 'mapcal calibrate --layout {layout_name}' run"
    if image_size is not None:
        w, h = image_size
        mu, mv = OUTSIDE_MARGIN * w, OUTSIDE_MARGIN * h
        outside = [(lid, px) for lid, px in keypoints
                   if not (-0.5 - mu <= px[0] <= w - 0.5 + mu and -0.5 - mv <= px[1] <= h - 0.5 + mv)]
        if outside:
            lid, (u, v) = outside[0]
            raise InputError(f"--calibration {where}: {len(outside)} of its {len(keypoints)} key points "
                             f"lie outside the {w} x {h} plan of {layout_name} (landmark {lid} at "
                             f"[{u:.0f}, {v:.0f}] px): it is the calibration of another floor plan; "
                             f"{fix}")
    unknown = [lid for lid, _ in keypoints if lid not in marks]
    known = [(lid, px) for lid, px in keypoints if lid in marks]
    if keypoints and not known:
        raise InputError(f"--calibration {where}: none of its landmarks ({_ids(unknown)}) is in "
                         f"{layout_name}: it is the calibration of another floor plan; {fix}")
    moved: list[tuple[str, float]] = []
    if metres_per_px:
        for lid, px in known:
            d = math.dist(px, marks[lid]) * metres_per_px
            if d > MOVED_M:
                moved.append((lid, d))
    if known and 2 * len(moved) > len(known):
        far = ", ".join(f"{lid}: {d:.1f} m" for lid, d in moved[:8])
        raise InputError(f"--calibration {where}: {len(moved)} of the {len(known)} landmarks it shares "
                         f"with {layout_name} lie more than {MOVED_M:g} m from their marks ({far}): it "
                         f"is the calibration of another floor plan; {fix}")
    warnings = []
    if unknown:
        warnings.append(f"--calibration {where}: landmark(s) {_ids(unknown)} of the calibration are "
                        f"not in {layout_name} (removed since?); their results are not shown")
    if moved:
        far = ", ".join(f"{lid} ({d:.1f} m)" for lid, d in moved[:8])
        warnings.append(f"--calibration {where}: the marks of landmark(s) {far} are farther than "
                        f"{MOVED_M:g} m from the calibration's key points (moved since?); their "
                        "results describe the old marks")
    return warnings


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return None
    return float(value)


def _layout_to_map(doc: Mapping[str, Any]) -> np.ndarray | None:
    """The 3 x 3 layout-pixel -> map-metre matrix, or None when absent or singular."""
    try:
        m = np.asarray(doc.get("layout_to_map"), dtype=float)
    except (TypeError, ValueError):
        return None
    if m.shape != (3, 3) or not np.all(np.isfinite(m)) or abs(np.linalg.det(m[:2, :2])) < 1e-15:
        return None
    return m


def _slam_to_map(doc: Mapping[str, Any]) -> tuple[float, float, float] | None:
    pose = doc.get("slam_to_map")
    if not isinstance(pose, Mapping):
        return None
    vals = [_number(pose.get(k)) for k in ("x", "y", "yaw")]
    if any(v is None for v in vals):
        return None
    return vals[0], vals[1], vals[2]  # type: ignore[return-value]


def _pair(value: Any) -> tuple[float, float] | None:
    if not isinstance(value, Sequence) or isinstance(value, str) or len(value) != 2:
        return None
    a, b = _number(value[0]), _number(value[1])
    return None if a is None or b is None else (a, b)


def _fitted_px(kp: Mapping[str, Any], mark: tuple[float, float] | None, to_map: np.ndarray | None,
               slam_to_map: tuple[float, float, float] | None) -> list[float] | None:
    """Plan pixel where the fit puts this landmark's light (see the module docstring)."""
    slam_xy, layout_px = _pair(kp.get("slam_xy")), _pair(kp.get("layout_px"))
    if to_map is None or slam_to_map is None or slam_xy is None or layout_px is None or mark is None:
        return None
    x, y, yaw = slam_to_map
    c, s = math.cos(yaw), math.sin(yaw)
    map_xy = np.array([x + c * slam_xy[0] - s * slam_xy[1], y + s * slam_xy[0] + c * slam_xy[1], 1.0])
    uv = np.linalg.solve(to_map, map_xy)
    return [round(float(uv[0]) - layout_px[0] + mark[0], 3), round(float(uv[1]) - layout_px[1] + mark[1], 3)]


def load_calibration_view(folder: str | os.PathLike[str], layout: LayoutFields, *,
                          image_size: tuple[int, int] | None = None,
                          layout_name: str = "the layout") -> dict[str, Any]:
    """The per-landmark and per-label results of a calibration, for the editor.

    Parameters
    ----------
    folder : path-like
        A ``mapcal calibrate --out`` folder (``calibration.yaml``, optional ``labels.yaml``).
    layout : LayoutFields
        The layout as the session opened it: its marks anchor ``fitted_px``.
    image_size : (width, height), optional
        The plan's size in pixels, for :func:`check_calibration_belongs`.
    layout_name : str
        The layout file, for messages.

    Returns
    -------
    dict
        ``{"folder", "method", "model", "rms_residual_m", "metres_per_px",
        "landmarks": [{"id", "residual_m", "loo_residual_m", "inlier", "n",
        "fitted_px"}], "labels": [{"id", "r95_m", "r95_px"}], "warnings": [str]}``;
        ids normalised to text (label ids compare ignoring case); numbers absent
        from the files are ``null``; ``warnings`` from :func:`check_calibration_belongs`.

    Raises
    ------
    InputError
        No ``calibration.yaml`` in the folder, it is not a YAML mapping, or it is
        the calibration of another floor plan (:func:`check_calibration_belongs`).
    """
    root = Path(os.fspath(folder))
    if not root.is_dir():
        raise InputError(f"--calibration {root}: not a folder; give a 'mapcal calibrate --out' folder")
    doc = load_yaml_mapping(root / CALIBRATION_FILE, what="calibration")
    to_map = _layout_to_map(doc)
    slam_to_map = _slam_to_map(doc)
    m_per_px = math.sqrt(abs(float(np.linalg.det(to_map[:2, :2])))) if to_map is not None else None
    marks = {lm.id: lm.pixel for lm in layout.landmarks}
    landmarks = []
    keypoints = doc.get("keypoints")
    parsed: list[tuple[str, Mapping[str, Any]]] = []
    for kp in keypoints if isinstance(keypoints, list) else []:
        if not isinstance(kp, Mapping) or "landmark" not in kp:
            continue
        try:
            parsed.append((normalise_id(kp["landmark"], f"{root / CALIBRATION_FILE}: keypoints landmark"),
                           kp))
        except InputError:
            continue
    warnings = check_calibration_belongs(
        [(lid, px) for lid, kp in parsed if (px := _pair(kp.get("layout_px"))) is not None], marks,
        image_size, m_per_px, str(root), layout_name)
    for lid, kp in parsed:
        inlier = kp.get("inlier")
        landmarks.append({
            "id": lid, "residual_m": _number(kp.get("residual_m")),
            "loo_residual_m": _number(kp.get("loo_residual_m")),
            "inlier": inlier if isinstance(inlier, bool) else None,
            "n": kp.get("n") if isinstance(kp.get("n"), int) else None,
            "fitted_px": _fitted_px(kp, marks.get(lid), to_map, slam_to_map)})
    labels = []
    if (root / LABELS_FILE).is_file():
        items = load_yaml_mapping(root / LABELS_FILE, what="labels file").get("labels")
        for item in items if isinstance(items, list) else []:
            if not isinstance(item, Mapping) or "id" not in item:
                continue
            try:
                lid = normalise_id(item["id"], f"{root / LABELS_FILE}: labels id")
            except InputError:
                continue
            r95 = _number(item.get("r95_m"))
            labels.append({"id": lid, "r95_m": r95,
                           "r95_px": None if r95 is None or not m_per_px else r95 / m_per_px})
    return {"folder": str(root), "method": doc.get("method") if isinstance(doc.get("method"), str) else None,
            "model": doc.get("model") if isinstance(doc.get("model"), str) else None,
            "rms_residual_m": _number(doc.get("rms_residual_m")), "metres_per_px": m_per_px,
            "landmarks": landmarks, "labels": labels, "warnings": warnings}
