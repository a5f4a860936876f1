"""Write a synthetic drive as a robot recording: ROS 1 ``.bag`` or ROS 2 ``.mcap`` (rosbags' writers).

The bag holds what a ROS robot records (DESIGN 6.4 streams, header stamps on
each sensor's own clock):

- ``/tf``: ``odom -> base_link`` (wheel odometry, drifting without bound) at
  the SLAM rate and ``map -> odom`` (the SLAM correction, itself drifting) at a
  quarter of it, so that ``map -> base_link`` composed through both is the
  SLAM estimate;
- ``/tf_static``: ``base_link -> laser`` (a static edge the chain must pass over);
- ``/slam_pose``: the SLAM estimate as ``geometry_msgs/PoseStamped`` in ``map``;
- ``/vlp/pose``: VLP fixes as ``geometry_msgs/PointStamped`` in ``world``,
  stamped on the VLP clock (``time_offset`` ahead of the SLAM clock).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from mapcal.errors import InputError

BAG_FORMATS = ("none", "ros1", "mcap")
NS = 1_000_000_000
MAP_ODOM_EVERY = 4   # map -> odom published at a quarter of the SLAM rate


def _se2_compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a ∘ b for (N, 3) planar poses."""
    c, s = np.cos(a[:, 2]), np.sin(a[:, 2])
    return np.column_stack([a[:, 0] + c * b[:, 0] - s * b[:, 1],
                            a[:, 1] + s * b[:, 0] + c * b[:, 1], a[:, 2] + b[:, 2]])


def _se2_inverse(a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a[:, 2]), np.sin(a[:, 2])
    return np.column_stack([-(c * a[:, 0] + s * a[:, 1]), s * a[:, 0] - c * a[:, 1], -a[:, 2]])


def tf_streams(slam_t: np.ndarray, slam_pose: np.ndarray, odom_t: np.ndarray,
               odom_pose: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``odom -> base_link`` at the SLAM stamps and ``map -> odom`` at every 4th of them.

    Returns
    -------
    (odom_t, odom_base, map_t, map_odom)
        Stamps (s) and planar poses (N, 3) of each edge; ``map_odom ∘ odom_base``
        equals ``slam_pose`` at the ``map_t`` stamps.
    """
    ob = np.column_stack([np.interp(slam_t, odom_t, odom_pose[:, i]) for i in range(3)])
    mo = _se2_compose(slam_pose, _se2_inverse(ob))
    k = np.arange(0, slam_t.size, MAP_ODOM_EVERY)
    return slam_t, ob, slam_t[k], mo[k]


class _Messages:
    """Builds messages of one typestore (ROS 1 headers carry ``seq``)."""

    def __init__(self, typestore: Any) -> None:
        self.ts = typestore
        self.t = typestore.types
        self.has_seq = "seq" in [f[0] for f in typestore.fielddefs["std_msgs/msg/Header"][1]]

    def header(self, t_ns: int, frame: str) -> Any:
        stamp = self.t["builtin_interfaces/msg/Time"](sec=t_ns // NS, nanosec=t_ns % NS)
        kw = {"seq": 0} if self.has_seq else {}
        return self.t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame, **kw)

    def transform(self, t_ns: int, parent: str, child: str, pose: np.ndarray) -> Any:
        v = self.t["geometry_msgs/msg/Vector3"](x=float(pose[0]), y=float(pose[1]), z=0.0)
        q = self.t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(pose[2] / 2),
                                                    w=math.cos(pose[2] / 2))
        return self.t["geometry_msgs/msg/TransformStamped"](
            header=self.header(t_ns, parent), child_frame_id=child,
            transform=self.t["geometry_msgs/msg/Transform"](translation=v, rotation=q))

    def tf(self, transforms: list[Any]) -> Any:
        return self.t["tf2_msgs/msg/TFMessage"](transforms=transforms)

    def pose(self, t_ns: int, frame: str, pose: np.ndarray) -> Any:
        p = self.t["geometry_msgs/msg/Point"](x=float(pose[0]), y=float(pose[1]), z=0.0)
        q = self.t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(pose[2] / 2),
                                                    w=math.cos(pose[2] / 2))
        return self.t["geometry_msgs/msg/PoseStamped"](
            header=self.header(t_ns, frame),
            pose=self.t["geometry_msgs/msg/Pose"](position=p, orientation=q))

    def point(self, t_ns: int, frame: str, xy: np.ndarray) -> Any:
        p = self.t["geometry_msgs/msg/Point"](x=float(xy[0]), y=float(xy[1]), z=0.0)
        return self.t["geometry_msgs/msg/PointStamped"](header=self.header(t_ns, frame), point=p)


def _ns(t: np.ndarray) -> np.ndarray:
    return np.round(np.asarray(t, dtype=float) * NS).astype(np.int64)


def write_drive_bag(path: str | Path, fmt: str, *, slam_t: np.ndarray, slam_pose: np.ndarray,
                    odom_t: np.ndarray, odom_pose: np.ndarray, vlp_t: np.ndarray,
                    vlp_xy: np.ndarray, time_offset: float) -> Path:
    """Write a drive as a bag (see the module docstring for the topics).

    Parameters
    ----------
    path : path-like
        ``.bag`` file (ros1) or bag folder (mcap); must not exist.
    fmt : {"ros1", "mcap"}
    slam_t, slam_pose : ndarray
        SLAM stamps (s, SLAM clock) and poses (N, 3) in ``map``.
    odom_t, odom_pose : ndarray
        Wheel odometry stamps (s) and poses (K, 3) in ``odom``.
    vlp_t, vlp_xy : ndarray
        VLP stamps (s, VLP clock) and world positions (metres).
    time_offset : float
        VLP clock minus SLAM clock (s): the bag's receive time of a VLP fix is
        its stamp minus this (the recorder runs on the SLAM clock).

    Returns
    -------
    Path
    """
    from rosbags.typesys import Stores, get_typestore

    if fmt not in ("ros1", "mcap"):
        raise InputError(f"--bag-format must be one of {', '.join(BAG_FORMATS)}, got {fmt!r}")
    ts = get_typestore(Stores.ROS1_NOETIC if fmt == "ros1" else Stores.ROS2_HUMBLE)
    if "tf2_msgs/msg/TFMessage" not in ts.fielddefs:       # the noetic store lacks tf2_msgs
        from rosbags.typesys import get_types_from_msg

        ts.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms",
                                       "tf2_msgs/msg/TFMessage"))
    mk = _Messages(ts)
    o_t, ob, m_t, mo = tf_streams(slam_t, slam_pose, odom_t, odom_pose)
    # (receive time ns, topic, header stamp ns, what, pose or position): built while writing
    items: list[tuple[int, str, int, str, np.ndarray]] = []
    first = int(_ns(slam_t[:1])[0])
    items.append((first, "/tf_static", first, "base_link>laser", np.array([0.05, 0.0, 0.0])))
    items += [(tn, "/tf", tn, "odom>base_link", p) for tn, p in zip(_ns(o_t).tolist(), ob, strict=True)]
    items += [(tn, "/tf", tn, "map>odom", p) for tn, p in zip(_ns(m_t).tolist(), mo, strict=True)]
    items += [(tn, "/slam_pose", tn, "pose", p) for tn, p in zip(_ns(slam_t).tolist(), slam_pose,
                                                                  strict=True)]
    shift = round(time_offset * NS)
    items += [(tn - shift, "/vlp/pose", tn, "point", xy) for tn, xy in zip(_ns(vlp_t).tolist(), vlp_xy,
                                                                         strict=True)]

    def build(stamp: int, what: str, value: np.ndarray) -> Any:
        if what == "pose":
            return mk.pose(stamp, "map", value)
        if what == "point":
            return mk.point(stamp, "world", value)
        parent, child = what.split(">")
        return mk.tf([mk.transform(stamp, parent, child, value)])

    items.sort(key=lambda it: it[0])
    types = {"/tf": "tf2_msgs/msg/TFMessage", "/tf_static": "tf2_msgs/msg/TFMessage",
             "/slam_pose": "geometry_msgs/msg/PoseStamped",
             "/vlp/pose": "geometry_msgs/msg/PointStamped"}
    out = Path(path)
    if fmt == "ros1":
        from rosbags.rosbag1 import Writer as Writer1

        with Writer1(out) as w1:
            conns = {topic: w1.add_connection(topic, kind, typestore=ts) for topic, kind in types.items()}
            for tn, topic, stamp, what, value in items:
                w1.write(conns[topic], tn, ts.serialize_ros1(build(stamp, what, value), types[topic]))
    else:
        from rosbags.rosbag2 import StoragePlugin
        from rosbags.rosbag2 import Writer as Writer2

        with Writer2(out, version=9, storage_plugin=StoragePlugin.MCAP) as w2:
            conns = {topic: w2.add_connection(topic, kind, typestore=ts) for topic, kind in types.items()}
            for tn, topic, stamp, what, value in items:
                w2.write(conns[topic], tn, ts.serialize_cdr(build(stamp, what, value), types[topic]))
    return out
