"""Camera model for ceiling-camera VLP: ROS camera_info YAML + ``row_time_s`` + ``mount``.

Frames (DESIGN.md 4.10): the camera's optical frame has x to the right of the
image (+u), y down the image (+v) and z along the optical axis. ``mount`` is the
optical frame's pose in ``base_link``; every roll/pitch/yaw is ROS's fixed-axis
convention ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (tf2's ``setRPY``).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from mapcal.errors import InputError, short_repr
from mapcal.imageio import load_yaml_mapping

#: Default mount (DESIGN.md 4.10): base centre, 0.2 m up, looking up, image top = robot front.
DEFAULT_MOUNT = {"x": 0.0, "y": 0.0, "z": 0.2, "roll": 0.0, "pitch": 0.0, "yaw": math.pi / 2}

#: Distortion models read from camera_info (ROS image_geometry's names).
DISTORTION_MODELS = ("plumb_bob", "rational_polynomial", "equidistant")


def rpy_matrix(roll: np.ndarray | float, pitch: np.ndarray | float,
               yaw: np.ndarray | float) -> np.ndarray:
    """Rotation matrices ``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (ROS / tf2 ``setRPY``).

    Parameters
    ----------
    roll, pitch, yaw : float or ndarray of shape (N,)
        Radians; fixed axes x, y, z applied in that order.

    Returns
    -------
    ndarray of shape (3, 3) or (N, 3, 3)
        Maps vectors of the rotated (child) frame into the parent frame.

    Examples
    --------
    >>> np.round(rpy_matrix(0.0, 0.0, math.pi / 2) @ [1.0, 0.0, 0.0], 12)
    array([0., 1., 0.])
    """
    r, p, y = (np.asarray(a, dtype=float) for a in (roll, pitch, yaw))
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    m = np.stack([
        cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
        sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,
        -sp, cp * sr, cp * cr,
    ], axis=-1)
    return m.reshape(m.shape[:-1] + (3, 3))


def yaml_number(value: Any, where: str) -> float:
    """A finite float from a YAML value; text like ``"1e-05"`` (YAML 1.2 floats) is accepted.

    Raises
    ------
    InputError
        Booleans, non-numbers, NaN and infinities.
    """
    if isinstance(value, bool) or value is None:
        raise InputError(f"{where}: expected a number, got {short_repr(value)}")
    try:
        num = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{where}: expected a number, got {short_repr(value)}") from None
    if not math.isfinite(num):
        raise InputError(f"{where}: expected a finite number, got {short_repr(value)}")
    return num


@dataclass(frozen=True)
class CameraModel:
    """A calibrated rolling-shutter camera and its pose on the robot.

    Attributes
    ----------
    width, height : int
        Image size, pixels.
    K : ndarray of shape (3, 3)
        Camera matrix (fx, fy, cx, cy in pixels).
    distortion_model : str
        One of :data:`DISTORTION_MODELS`.
    dist : ndarray of shape (K,)
        Distortion coefficients in ROS order (plumb_bob: k1, k2, p1, p2, k3).
    row_time_s : float
        Rolling-shutter delay from one image row to the next, seconds.
    mount_xyz : ndarray of shape (3,)
        Optical-frame origin in base_link, metres.
    mount_rpy : tuple of float
        Optical frame's roll, pitch, yaw in base_link, radians (R = Rz Ry Rx).
    """

    width: int
    height: int
    K: np.ndarray
    distortion_model: str
    dist: np.ndarray
    row_time_s: float
    mount_xyz: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.2]))
    mount_rpy: tuple[float, float, float] = (0.0, 0.0, math.pi / 2)

    @property
    def mount_R(self) -> np.ndarray:
        """Optical frame -> base_link rotation, shape (3, 3)."""
        return rpy_matrix(*self.mount_rpy)

    @property
    def focal_px(self) -> float:
        """Mean focal length, pixels."""
        return float(0.5 * (self.K[0, 0] + self.K[1, 1]))

    def undistort(self, uv: np.ndarray) -> np.ndarray:
        """Normalised image coordinates (x/z, y/z) of distorted pixels.

        Parameters
        ----------
        uv : ndarray of shape (N, 2)
            Pixel coordinates (u right, v down, origin at the top-left pixel's centre).

        Returns
        -------
        ndarray of shape (N, 2)
            Ideal pinhole coordinates in the optical frame (unit focal length).
        """
        pts = np.ascontiguousarray(np.asarray(uv, dtype=np.float64).reshape(-1, 1, 2))
        if len(pts) == 0:
            return np.zeros((0, 2))
        if self.distortion_model == "equidistant":
            out = cv2.fisheye.undistortPoints(pts, self.K, self.dist[:4].reshape(4, 1))
        else:
            out = cv2.undistortPoints(pts, self.K, self.dist,
                                      criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS,
                                                20, 1e-10))
        return np.asarray(out, dtype=float).reshape(-1, 2)

    def project(self, xyz: np.ndarray) -> np.ndarray:
        """Pixels of optical-frame points (z > 0) through the lens model.

        Parameters
        ----------
        xyz : ndarray of shape (N, 3)
            Points in the optical frame, metres.

        Returns
        -------
        ndarray of shape (N, 2)
            Distorted pixel coordinates (u, v).
        """
        pts = np.ascontiguousarray(np.asarray(xyz, dtype=np.float64).reshape(-1, 1, 3))
        if len(pts) == 0:
            return np.zeros((0, 2))
        zero = np.zeros(3)
        if self.distortion_model == "equidistant":
            out, _ = cv2.fisheye.projectPoints(pts, zero, zero, self.K,
                                               self.dist[:4].reshape(4, 1))
        else:
            out, _ = cv2.projectPoints(pts, zero, zero, self.K, self.dist)
        return np.asarray(out, dtype=float).reshape(-1, 2)


def _matrix(data: dict[str, Any], key: str, rows: int, cols: int | None, where: str) -> np.ndarray:
    block = data.get(key)
    if block is None:
        raise InputError(f"{where}: missing key '{key}' (ROS camera_info YAML, as written by "
                         "camera_calibration)")
    values = block.get("data") if isinstance(block, dict) else block
    if not isinstance(values, list):
        raise InputError(f"{where}: '{key}' must be a mapping with a 'data' list (or a list), "
                         f"got {block!r}")
    nums = np.array([yaml_number(v, f"{where}: {key}.data[{i}]") for i, v in enumerate(values)])
    if cols is not None and nums.size != rows * cols:
        raise InputError(f"{where}: '{key}' must have {rows * cols} numbers, got {nums.size}")
    return nums.reshape(rows, -1) if cols is not None else nums


def _mount(value: Any, where: str) -> tuple[np.ndarray, tuple[float, float, float]]:
    m = dict(DEFAULT_MOUNT)
    if value is not None:
        if not isinstance(value, dict):
            raise InputError(f"{where}: 'mount' must be a mapping {{x, y, z, roll, pitch, yaw}} "
                             f"(metres, radians), got {short_repr(value)}")
        unknown = sorted(set(value) - set(DEFAULT_MOUNT))
        if unknown:
            raise InputError(f"{where}: 'mount' has unknown key(s) {', '.join(map(str, unknown))}; "
                             "allowed: x, y, z, roll, pitch, yaw")
        for k, v in value.items():
            m[k] = yaml_number(v, f"{where}: mount.{k}")
    return np.array([m["x"], m["y"], m["z"]]), (m["roll"], m["pitch"], m["yaw"])


def read_camera(path: str | os.PathLike[str]) -> CameraModel:
    """Read ``camera.yaml``: ROS camera_info YAML plus ``row_time_s`` and optional ``mount``.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    CameraModel

    Raises
    ------
    InputError
        A missing key (named), a malformed matrix, a non-positive focal length or
        row time, an unknown distortion model.
    """
    p = Path(path)
    where = str(p)
    data = load_yaml_mapping(p, what="camera YAML")
    for key in ("image_width", "image_height", "camera_matrix", "distortion_model",
                "distortion_coefficients", "row_time_s"):
        if key not in data:
            raise InputError(f"{where}: missing key '{key}' (camera.yaml = ROS camera_info YAML "
                             "plus row_time_s and optional mount; docs/formats.md)")
    size = []
    for key in ("image_width", "image_height"):
        v = yaml_number(data[key], f"{where}: {key}")
        if v != int(v) or not 1 <= v <= 100_000:
            raise InputError(f"{where}: '{key}' must be a whole number of pixels, got "
                             f"{data[key]!r}")
        size.append(int(v))
    K = _matrix(data, "camera_matrix", 3, 3, where)
    if K[0, 0] <= 0 or K[1, 1] <= 0 or K[2, 2] != 1.0:
        raise InputError(f"{where}: camera_matrix must be [fx, 0, cx, 0, fy, cy, 0, 0, 1] with "
                         f"fx, fy > 0, got {K.ravel().tolist()}")
    model = str(data["distortion_model"]).strip()
    if model not in DISTORTION_MODELS:
        raise InputError(f"{where}: distortion_model {model!r} is not supported; use one of "
                         f"{', '.join(DISTORTION_MODELS)}")
    dist = _matrix(data, "distortion_coefficients", 1, None, where).ravel()
    need = {"plumb_bob": (4, 5, 8, 12, 14), "rational_polynomial": (8, 12, 14),
            "equidistant": (4,)}[model]
    if dist.size == 0:
        dist = np.zeros(need[0] if model != "plumb_bob" else 5)
    if dist.size not in need:
        raise InputError(f"{where}: distortion_model {model} takes {' or '.join(map(str, need))} "
                         f"coefficients, got {dist.size}")
    row_time = yaml_number(data["row_time_s"], f"{where}: row_time_s")
    if not 0 < row_time < 1e-2:
        raise InputError(f"{where}: row_time_s must be the rolling-shutter time from one row to "
                         f"the next, 0 < t < 0.01 s (typically 1e-5), got {data['row_time_s']!r}")
    xyz, rpy = _mount(data.get("mount"), where)
    return CameraModel(size[0], size[1], K, model, dist, row_time, xyz, rpy)


def camera_yaml(cam: CameraModel) -> str:
    """camera.yaml text for ``cam`` (camera_info keys + ``row_time_s`` + ``mount``)."""
    rpy = cam.mount_rpy
    x, y, z = (float(v) for v in cam.mount_xyz)
    k = ", ".join(f"{v:.9g}" for v in cam.K.ravel())
    d = ", ".join(f"{v:.9g}" for v in cam.dist)
    return (f"image_width: {cam.width}\nimage_height: {cam.height}\ncamera_name: ceiling_camera\n"
            f"camera_matrix:\n  rows: 3\n  cols: 3\n  data: [{k}]\n"
            f"distortion_model: {cam.distortion_model}\n"
            f"distortion_coefficients:\n  rows: 1\n  cols: {cam.dist.size}\n  data: [{d}]\n"
            f"row_time_s: {cam.row_time_s:.9f}\n"
            f"mount: {{x: {x:.6f}, y: {y:.6f}, z: {z:.6f}, roll: {rpy[0]:.9f}, "
            f"pitch: {rpy[1]:.9f}, yaw: {rpy[2]:.9f}}}\n")
