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


def load_calibration_view(folder: str | os.PathLike[str], layout: LayoutFields) -> dict[str, Any]:
    """The per-landmark and per-label results of a calibration, for the editor.

    Parameters
    ----------
    folder : path-like
        A ``mapcal calibrate --out`` folder (``calibration.yaml``, optional ``labels.yaml``).
    layout : LayoutFields
        The layout as the session opened it: its marks anchor ``fitted_px``.

    Returns
    -------
    dict
        ``{"folder", "method", "model", "rms_residual_m", "metres_per_px",
        "landmarks": [{"id", "residual_m", "loo_residual_m", "inlier", "n",
        "fitted_px"}], "labels": [{"id", "r95_m", "r95_px"}]}``; ids normalised
        to text (label ids compare ignoring case); numbers absent from the files
        are ``null``.

    Raises
    ------
    InputError
        No ``calibration.yaml`` in the folder, or it is not a YAML mapping.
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
    for kp in keypoints if isinstance(keypoints, list) else []:
        if not isinstance(kp, Mapping) or "landmark" not in kp:
            continue
        try:
            lid = normalise_id(kp["landmark"], f"{root / CALIBRATION_FILE}: keypoints landmark")
        except InputError:
            continue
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
            "landmarks": landmarks, "labels": labels}
