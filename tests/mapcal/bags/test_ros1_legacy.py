"""ROS 1 quirks: legacy tf/tfMessage, leading '/' in frame ids, several publishers on /tf."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from rosbags.rosbag1 import Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from mapcal.bags.info import bag_info
from mapcal.bags.streams import read_bag_streams


def _write(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """map -> odom (legacy tf/tfMessage, publisher /amcl) and /odom -> /base_link (tf2, /driver)."""
    ts = get_typestore(Stores.ROS1_NOETIC)
    for name in ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage"):
        ts.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", name))
    T = ts.types

    def tf(kind: str, t_ns: int, parent: str, child: str, x: float, yaw: float):
        h = T["std_msgs/msg/Header"](seq=0, stamp=T["builtin_interfaces/msg/Time"](
            sec=t_ns // 10**9, nanosec=t_ns % 10**9), frame_id=parent)
        tr = T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=x, y=0.0, z=0.0),
            rotation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2),
                                                       w=math.cos(yaw / 2)))
        return T[kind](transforms=[T["geometry_msgs/msg/TransformStamped"](
            header=h, child_frame_id=child, transform=tr)])

    t_odom = np.arange(0, 50, dtype=np.int64) * 10**8 + 10**9          # 10 Hz, 1.0 ... 5.9 s
    t_map = np.arange(0, 7, dtype=np.int64) * 10**9 // 1 + 10**9 // 2  # 1 Hz, 0.5 ... 6.5 s
    with Writer(path) as w:
        c1 = w.add_connection("/tf", "tf2_msgs/msg/TFMessage", typestore=ts, callerid="/driver")
        c2 = w.add_connection("/tf", "tf/msg/tfMessage", typestore=ts, callerid="/amcl")
        msgs = [(int(t), c1, tf("tf2_msgs/msg/TFMessage", int(t), "/odom", "/base_link",
                                0.1 * (t / 1e9), 0.0)) for t in t_odom]
        msgs += [(int(t), c2, tf("tf/msg/tfMessage", int(t), "map", "odom", 1.0, math.pi / 2))
                 for t in t_map]
        for t, c, m in sorted(msgs, key=lambda x: x[0]):
            w.write(c, t, ts.serialize_ros1(m, c.msgtype))
    return t_odom, t_map, 0.1 * t_odom / 1e9


def test_legacy_tf_two_publishers_and_slashes(tmp_path: Path) -> None:
    bag = tmp_path / "legacy.bag"
    t_odom, _, x_odom = _write(bag)
    info = bag_info(bag)
    assert [t["count"] for t in info["topics"] if t["name"] == "/tf"] == [57]
    assert {(e["parent"], e["child"]) for e in info["tf"]} == {("map", "odom"), ("odom", "base_link")}
    s = read_bag_streams(bag, vlp="no")
    assert s.slam is not None
    assert np.array_equal(s.slam.t, t_odom / 1e9)                       # inside map -> odom's span
    # map -> odom = translate 1 m in x, turn 90 deg: base_link's x in odom becomes y in map
    assert np.allclose(s.slam.pose[:, 0], 1.0, atol=1e-12)
    assert np.allclose(s.slam.pose[:, 1], x_odom, atol=1e-12)
    assert np.allclose(s.slam.pose[:, 2], math.pi / 2)
