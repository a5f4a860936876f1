"""Ceiling-camera frames and IMU attitude from ROS 1 / ROS 2 bags (the ``rosbags`` library).

Images: ``sensor_msgs/Image`` (mono8, mono16, 8UC1, 16UC1, rgb8, bgr8, rgba8, bgra8,
bayer_*8) or ``sensor_msgs/CompressedImage`` (any format OpenCV decodes), on
``--image-topic`` or the bag's only image topic. The frame time is the
message's header stamp, taken as the exposure time of row 0 (DESIGN.md 4.8:
header stamps, never receive times). Attitude: ``sensor_msgs/Imu`` orientation
on ``imu_topic`` gives ``t,roll,pitch,yaw`` like ``tilt.csv``. Bags are opened
with :func:`mapcal.bags.reader.open_bag` (the one bag reader).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from mapcal.bags.reader import Bag, open_bag, stamp_ns
from mapcal.errors import InputError
from mapcal.vlp.camera import CameraModel
from mapcal.vlp.tilt import Tilt

IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
IMU_TYPE = "sensor_msgs/msg/Imu"
_BAYER = {"bayer_rggb8": cv2.COLOR_BayerRG2GRAY, "bayer_bggr8": cv2.COLOR_BayerBG2GRAY,
          "bayer_gbrg8": cv2.COLOR_BayerGB2GRAY, "bayer_grbg8": cv2.COLOR_BayerGR2GRAY}


def is_bag(path: str | os.PathLike[str]) -> bool:
    """True for a ROS 1 ``.bag``, a ROS 2 ``.db3`` / ``.mcap`` file or a bag folder."""
    p = Path(path)
    if p.is_file():
        return p.suffix.lower() in (".bag", ".db3", ".mcap")
    return p.is_dir() and (p / "metadata.yaml").is_file()


def _stamp(msg: Any) -> float:
    """Header stamp in seconds (from the int64 nanoseconds of :func:`stamp_ns`)."""
    return stamp_ns(msg.header) * 1e-9


def _choose(bag: Bag, types: tuple[str, ...], topic: str | None, what: str, option: str,
            path: Path) -> list[Any]:
    cands = sorted({c.topic for c in bag.reader.connections if c.msgtype in types})
    if topic is not None:
        conns = bag.connections(topic)
        if not conns:
            raise InputError(f"{path}: no topic {topic!r}; {what} topics: "
                             f"{', '.join(cands) or 'none'}")
        if conns[0].msgtype not in types:
            raise InputError(f"{path}: topic {topic} is {conns[0].msgtype}, not "
                             f"{' or '.join(types)}")
        return conns
    if not cands:
        raise InputError(f"{path}: the bag has no {' / '.join(t.split('/')[-1] for t in types)} "
                         f"topic ({what} messages are needed here)")
    if len(cands) > 1:
        raise InputError(f"{path}: {len(cands)} {what} topics ({', '.join(cands)}); name one "
                         f"with {option}")
    return bag.connections(cands[0])


def image_to_gray(msg: Any, msgtype: str, where: str) -> np.ndarray:
    """Gray levels (uint8, or float32 0..255 for 16-bit) of an Image / CompressedImage message."""
    data = np.asarray(msg.data, dtype=np.uint8)
    if msgtype.endswith("CompressedImage"):
        img = cv2.imdecode(data, cv2.IMREAD_UNCHANGED)
        if img is None:
            raise InputError(f"{where}: compressed image ({msg.format!r}) cannot be decoded")
        if img.ndim == 3:
            code = cv2.COLOR_BGR2GRAY if img.shape[2] == 3 else cv2.COLOR_BGRA2GRAY
            img = cv2.cvtColor(img, code)
        return img if img.dtype == np.uint8 else img.astype(np.float32) / np.float32(257.0)
    h, w, step, enc = int(msg.height), int(msg.width), int(msg.step), str(msg.encoding).lower()
    if h * step > data.size or h <= 0 or w <= 0:
        raise InputError(f"{where}: image {w}x{h} (step {step}) has only {data.size} bytes")
    rows = data[:h * step].reshape(h, step)
    if enc in ("mono8", "8uc1") or enc in _BAYER:
        img = rows[:, :w]
        return cv2.cvtColor(np.ascontiguousarray(img), _BAYER[enc]) if enc in _BAYER else img
    if enc in ("mono16", "16uc1"):
        dt = np.dtype(">u2" if msg.is_bigendian else "<u2")
        return rows[:, :2 * w].copy().view(dt).astype(np.float32) / np.float32(257.0)
    chans = {"rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4}.get(enc)
    if chans is None:
        raise InputError(f"{where}: image encoding {msg.encoding!r} is not supported (use mono8, "
                         "mono16, rgb8, bgr8, rgba8, bgra8 or bayer_*8)")
    px = rows[:, :chans * w].reshape(h, w, chans)
    return px[:, :, :3].mean(axis=2).astype(np.float32)


@dataclass(frozen=True)
class BagFrame:
    """A deserialised frame message; turning it into pixels runs in a worker thread."""

    msg: Any
    msgtype: str
    index: int


def iter_bag_frames(path: str | os.PathLike[str], topic: str | None) -> Iterator[BagFrame]:
    """Each image message of the bag, deserialised, in receive order (streamed)."""
    p = Path(path)
    with open_bag(p) as bag:
        conns = _choose(bag, IMAGE_TYPES, topic, "image", "--image-topic", p)
        for k, (conn, msg) in enumerate(bag.messages(conns)):
            yield BagFrame(msg, conn.msgtype, k)


def decode_bag_frame(frame: BagFrame, cam: CameraModel, where: str) -> tuple[float, np.ndarray]:
    """(header-stamp time, gray image) of a frame message, checked against the camera size."""
    gray = image_to_gray(frame.msg, frame.msgtype, f"{where} message {frame.index}")
    if gray.shape != (cam.height, cam.width):
        raise InputError(f"{where} message {frame.index}: image is {gray.shape[1]}x{gray.shape[0]} "
                         f"pixels, the camera file says {cam.width}x{cam.height}")
    return _stamp(frame.msg), gray


def rpy_from_quaternion(q: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (N, 3) of quaternions (N, 4) x, y, z, w (R = Rz Ry Rx, as tf2 getRPY)."""
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    x, y, z, w = q.T
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.column_stack([roll, pitch, yaw])


def read_bag_tilt(path: str | os.PathLike[str], topic: str | None) -> Tilt:
    """Attitude samples from the bag's ``sensor_msgs/Imu`` orientation (header stamps).

    Raises
    ------
    InputError
        No (or several, without ``topic``) Imu topics, or no valid orientation.
    """
    p = Path(path)
    with open_bag(p) as bag:
        conns = _choose(bag, (IMU_TYPE,), topic, "Imu", "--imu-topic", p)
        t, q = [], []
        for _, msg in bag.messages(conns):
            o = msg.orientation
            if msg.orientation_covariance[0] == -1.0:   # REP 145: no orientation estimate
                continue
            t.append(_stamp(msg))
            q.append((o.x, o.y, o.z, o.w))
    if not t:
        raise InputError(f"{p}: the Imu topic carries no orientation (covariance[0] = -1); "
                         "give --tilt tilt.csv")
    ta, qa = np.array(t), np.array(q, dtype=float)
    order = np.argsort(ta, kind="stable")
    ta, qa = ta[order], qa[order]
    keep = np.r_[True, np.diff(ta) > 0]
    rpy = rpy_from_quaternion(qa[keep])
    rpy[:, 2] = np.unwrap(rpy[:, 2])
    return Tilt(ta[keep], rpy, f"{p} (Imu)")


def has_one_imu(path: str | os.PathLike[str]) -> bool:
    """True when the bag has exactly one ``sensor_msgs/Imu`` topic."""
    with open_bag(path) as bag:
        return len({c.topic for c in bag.reader.connections if c.msgtype == IMU_TYPE}) == 1
