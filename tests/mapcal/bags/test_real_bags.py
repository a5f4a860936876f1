"""The real recordings in ../shared/data/bags, against rosbags' own reads as the reference."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from scipy.spatial.transform import Rotation

from mapcal.bags.info import bag_info
from mapcal.bags.reader import open_bag
from mapcal.bags.streams import BagStreamOptions, read_bag_streams

NAV2 = "evo_nav2_turtlebot_mcap/nav2_turtlebot.mcap"


def _raw_poses(path: Path, topic: str, default: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Header stamps (ns) and (x, y, yaw) of a pose topic, read with rosbags alone."""
    kw = {"default_typestore": get_typestore(Stores.ROS2_HUMBLE)} if default else {}
    t, pose = [], []
    with AnyReader([path], **kw) as r:
        conns = [c for c in r.connections if c.topic == topic]
        for c, _, raw in r.messages(connections=conns):
            m = r.deserialize(raw, c.msgtype)
            p = m.pose if c.msgtype.endswith("PoseStamped") else m.pose.pose
            q = p.orientation
            t.append(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec)
            yaw = Rotation.from_quat([q.x, q.y, q.z, q.w]).as_euler("zyx")[0]
            pose.append((p.position.x, p.position.y, yaw))
    return np.array(t, np.int64), np.array(pose)


def _yaw_diff(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs((a - b + np.pi) % (2 * np.pi) - np.pi)


def test_amcl_pose_topic_is_reproduced_exactly(bags_dir: Path) -> None:
    s = read_bag_streams(bags_dir / NAV2, BagStreamOptions(slam_topic="/amcl_pose"), vlp="no")
    t, pose = _raw_poses(bags_dir / NAV2, "/amcl_pose")
    assert s.slam is not None
    assert np.array_equal(s.slam.t, t / 1e9)                       # header stamps, sim time
    assert s.slam.t[0] < 1000                                       # not the wall-clock receive time
    assert np.allclose(s.slam.pose[:, :2], pose[:, :2], atol=1e-12)
    assert _yaw_diff(s.slam.pose[:, 2], pose[:, 2]).max() < 1e-9


def test_tf_chain_reproduces_amcl_once_future_dating_is_undone(bags_dir: Path) -> None:
    """map->odom is stamped transform_tolerance (1.0 s) ahead: a few cm off without, ~0 with."""
    t, pose = _raw_poses(bags_dir / NAV2, "/amcl_pose")
    with open_bag(bags_dir / NAV2) as bag:
        from mapcal.bags.tf import read_tf, yaw_of
        buf = read_tf(bag)
    errs = {}
    for tol in (0.0, 1.0):
        xyz, q, ok = buf.postdated("map", int(tol * 1e9)).lookup("map", "base_link", t)
        assert ok.sum() == t.size - 1          # the first /amcl_pose precedes the first /tf
        errs[tol] = np.hypot(*(xyz[ok, :2] - pose[ok, :2]).T)
        assert _yaw_diff(yaw_of(q[ok]), pose[ok, 2]).max() < (0.2 if tol == 0 else 0.05)
    assert 0.01 < np.median(errs[0.0]) < 0.06
    assert np.median(errs[1.0]) < 0.001 and errs[1.0].max() < 0.03
    # the stream option does the same
    s = read_bag_streams(bags_dir / NAV2, BagStreamOptions(transform_tolerance=1.0), vlp="no")
    assert s.slam is not None and s.slam_source == "tf map -> base_link"
    assert any("extrapolation" in n for n in s.notes)


def test_ros1_bag_and_ros2_db3_give_identical_trajectories(bags_dir: Path) -> None:
    d = bags_dir / "evo_tf_example"
    opt = BagStreamOptions(slam_frames=("odom", "base_link"))
    a = read_bag_streams(d / "tf_example.bag", opt, vlp="no").slam
    b = read_bag_streams(d / "tf_example", opt, vlp="no").slam
    c = read_bag_streams(d / "tf_example" / "tf_example.db3", opt, vlp="no").slam
    assert a is not None and b is not None and c is not None
    assert len(a) == 517
    assert np.array_equal(a.t, b.t) and np.array_equal(a.pose, b.pose)
    assert np.array_equal(b.t, c.t) and np.array_equal(b.pose, c.pose)
    # reference: the raw odom -> base_footprint samples times the static base_footprint -> base_link
    with AnyReader([d / "tf_example.bag"]) as r:
        rows, static = [], None
        for conn, _, raw in r.messages():
            for tr in r.deserialize(raw, conn.msgtype).transforms:
                v, q = tr.transform.translation, tr.transform.rotation
                m = np.eye(4)
                m[:3, :3] = Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix()
                m[:3, 3] = [v.x, v.y, v.z]
                if conn.topic == "/tf_static":
                    static = m
                else:
                    rows.append((tr.header.stamp.sec * 10**9 + tr.header.stamp.nanosec, m))
    assert static is not None
    rows.sort(key=lambda r: r[0])
    ref = np.array([m @ static for _, m in rows])
    assert np.array_equal(a.t, np.array([r[0] for r in rows]) / 1e9)
    assert np.allclose(a.pose[:, :2], ref[:, :2, 3], atol=1e-12)
    # default frames: no 'map' frame here -> named in the error with the frames that exist
    from mapcal.errors import BagError
    with pytest.raises(BagError, match=r"no frame 'map'.*base_footprint \(parent odom\)"):
        read_bag_streams(d / "tf_example.bag", vlp="no")


def test_jackal_odometry_only_bag(bags_dir: Path) -> None:
    p = bags_dir / "robot_localization_test2" / "test2.bag"
    topic = "/jackal_velocity_controller/odom"
    s = read_bag_streams(p, BagStreamOptions(slam_topic=topic), vlp="no")
    t, pose = _raw_poses(p, topic)
    assert s.slam is not None and np.array_equal(s.slam.t, t / 1e9)
    assert np.allclose(s.slam.pose[:, :2], pose[:, :2], atol=1e-12)
    assert 47 < s.slam.t[0] < 48                                    # small, non-epoch stamps kept
    assert bag_info(p)["tf"] == []


def test_old_db3_without_definitions(bags_dir: Path) -> None:
    p = bags_dir / "plotjuggler_rosbag2_test" / "rosbag2_test"
    info = bag_info(p)
    assert info["storage"] == "sqlite3" and info["embedded_definitions"] is False
    assert {t["name"]: t["count"] for t in info["topics"]} == {
        "/battery": 1565, "/imu": 1565, "/parameter_events": 0, "/pose": 1565, "/rosout": 0}
    s = read_bag_streams(p, BagStreamOptions(slam_topic="/pose"), vlp="no")
    t, pose = _raw_poses(p, "/pose", default=True)
    assert s.slam is not None and np.allclose(s.slam.pose[:, 0], pose[:, 0])
    assert any("not unit quaternions" in n for n in s.notes)
    assert any("empty header.frame_id" in n for n in s.notes)


def test_bag_info_contract_on_nav2(bags_dir: Path) -> None:
    info = bag_info(bags_dir / NAV2)
    assert {"path", "storage", "start", "end", "duration_s", "topics", "tf"} <= set(info)
    assert info["storage"] == "mcap"
    assert abs(info["duration_s"] - 97.355) < 0.01
    edges = {(e["parent"], e["child"]): e for e in info["tf"]}
    assert edges[("map", "odom")]["count"] == 921 and not edges[("map", "odom")]["static"]
    assert edges[("base_link", "base_footprint")]["static"]
    assert len(info["tf"]) == 33
    assert all(set(t) == {"name", "type", "count"} for t in info["topics"])
    assert all({"parent", "child", "count", "static"} <= set(e) for e in info["tf"])


def test_bag_info_times_receive_for_the_bag_header_stamps_for_tf(bags_dir: Path) -> None:
    """start/end: the bag's receive times (as ros2 bag info); tf start/end: header stamps
    (sim time here), both against rosbags' own read."""
    receive, stamps = [], []
    with AnyReader([bags_dir / NAV2]) as r:
        for c, t_ns, raw in r.messages(connections=r.connections):
            receive.append(t_ns)
            if c.topic == "/tf":
                stamps += [tr.header.stamp.sec * 10**9 + tr.header.stamp.nanosec
                           for tr in r.deserialize(raw, c.msgtype).transforms
                           if tr.header.frame_id.lstrip("/") == "map"]
    info = bag_info(bags_dir / NAV2)
    assert info["start"] == min(receive) / 10**9 and info["end"] == max(receive) / 10**9
    assert info["start"] > 1.7e9                                       # wall clock
    edge = next(e for e in info["tf"] if (e["parent"], e["child"]) == ("map", "odom"))
    assert edge["start"] == min(stamps) / 10**9 and edge["end"] == max(stamps) / 10**9
    assert edge["start"] < 1000                                        # sim time


def test_empty_connection_selection_yields_nothing(bags_dir: Path) -> None:
    """rosbags yields every message for an empty filter; Bag.messages must not."""
    with open_bag(bags_dir / NAV2) as bag:
        assert list(bag.messages([])) == []
        assert list(bag.messages(bag.connections("/no_such_topic"))) == []


def test_a_folder_holding_one_bare_mcap_reads_as_that_file(bags_dir: Path) -> None:
    """Users pass the folder a recording was copied into: same info as the file itself, no traceback."""
    folder = bags_dir / NAV2.split("/")[0]
    assert not (folder / "metadata.yaml").exists()
    by_folder, by_file = bag_info(folder), bag_info(bags_dir / NAV2)
    assert by_folder["storage"] == by_file["storage"] == "mcap"
    assert by_folder["topics"] == by_file["topics"] and by_folder["tf"] == by_file["tf"]


def test_a_folder_of_bags_names_them(bags_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from mapcal.cli import main

    assert main(["bag-info", str(bags_dir / "evo_tf_example")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "tf_example.bag" in err
