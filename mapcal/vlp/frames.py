"""Ceiling-camera frames: a folder of ``<t>.png`` images (t = row-0 capture time, seconds).

Files whose name is a number followed by ``.png`` are frames and must decode as
images of the camera's size; other files are ignored (and counted).
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mapcal.errors import InputError
from mapcal.imageio import read_image
from mapcal.vlp.camera import CameraModel

_FRAME_NAME = re.compile(r"^[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?\.png$", re.IGNORECASE)


@dataclass(frozen=True)
class FrameList:
    """The frames of a folder, sorted by time.

    Attributes
    ----------
    t : ndarray of shape (N,)
        Capture time of row 0, seconds.
    paths : list of Path
    n_ignored : int
        Files in the folder that are not named like a frame.
    """

    t: np.ndarray
    paths: list[Path]
    n_ignored: int


def list_frames(folder: str | os.PathLike[str]) -> FrameList:
    """The ``<t>.png`` frames of a folder.

    Raises
    ------
    InputError
        Missing folder, no frame in it, or two files with the same time.
    """
    d = Path(folder)
    if not d.is_dir():
        raise InputError(f"--frames {d}: not a folder of <t>.png images (t = capture time of "
                         "row 0, seconds)")
    found: list[tuple[float, Path]] = []
    ignored = 0
    for p in d.iterdir():
        if p.is_file() and _FRAME_NAME.match(p.name):
            t = float(p.name[:-4])
            if math.isfinite(t):
                found.append((t, p))
                continue
        ignored += 1
    if not found:
        raise InputError(f"--frames {d}: no frame named <t>.png (e.g. 1700000000.125000.png)")
    found.sort(key=lambda x: x[0])
    ts = np.array([t for t, _ in found])
    if np.any(np.diff(ts) == 0):
        k = int(np.argmax(np.diff(ts) == 0))
        raise InputError(f"--frames {d}: {found[k][1].name} and {found[k + 1][1].name} have the "
                         "same capture time")
    return FrameList(ts, [p for _, p in found], ignored)


def read_frame(path: Path, cam: CameraModel) -> np.ndarray:
    """A frame as gray levels 0..255: uint8 as stored, else float32 (colour averaged,
    16-bit scaled).

    Raises
    ------
    InputError
        Not an image, or not of the camera's size.
    """
    img = read_image(path, what="frame", max_pixels=cam.width * cam.height * 4)
    if img.ndim == 3:
        n = min(img.shape[2], 3)
        img = img[:, :, :n].mean(axis=2) if n > 1 else img[:, :, 0]
    if img.dtype == np.uint8 and img.ndim == 2:
        gray = img
    else:
        gray = img.astype(np.float32)
        if img.dtype == np.uint16:
            gray /= np.float32(257.0)
    if gray.shape != (cam.height, cam.width):
        raise InputError(f"{path}: frame is {gray.shape[1]}x{gray.shape[0]} pixels, the camera "
                         f"file says {cam.width}x{cam.height}; use the camera.yaml of this camera")
    return gray
