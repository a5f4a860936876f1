"""bag-export / bag-info problems a new user met (review 7), each against independent truth.

- a ``--vlp-fields`` mapping onto an array, a message, a bool or text is refused before reading;
- one pose topic may feed both the SLAM and the VLP stream;
- a position-only VLP topic without ``--layout``: ``slam.tum`` is still written, and the output
  names the missing option;
- a bag is read by its contents whatever its extension.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from mapcal.bags.info import bag_info
from mapcal.bags.streams import BagStreamOptions, VlpNeedsOptionError, read_bag_streams
from mapcal.cli import main
from mapcal.errors import BagError
from mapcal.keypoints import read_slam_poses, read_vlp_csv

PJ = ("plotjuggler_rosbag2_test", "rosbag2_test")
MSG = ("std_msgs/Header header\nuint32[] ids\nfloat64[3] xyz\nbool seen\nstring name\n"
       "uint16 led_id\nfloat64 x\nfloat64 y\ngeometry_msgs/Point p\n")
KIND = "test_msgs/msg/Led"


def _recording(folder: Path) -> Path:
    return folder / "recording.bag" if (folder / "recording.bag").exists() else folder / "recording"


def _one_error(capsys: pytest.CaptureFixture[str], argv: list[str]) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err
    return err[0]


@pytest.fixture()
def led_bag(tmp_path: Path) -> Path:
    """A ROS 2 mcap bag with a custom /vlp type of every field kind, 6 messages 0.5 s apart."""
    ts = get_typestore(Stores.ROS2_HUMBLE)
    ts.register(get_types_from_msg(MSG, KIND))
    T = ts.types
    folder = tmp_path / "in" / "led"
    folder.parent.mkdir()
    with Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        vlp = w.add_connection("/vlp", KIND, typestore=ts)
        pose = w.add_connection("/pose", "geometry_msgs/msg/PoseStamped", typestore=ts)
        for i in range(6):
            stamp = T["builtin_interfaces/msg/Time"](sec=100 + i // 2, nanosec=500_000_000 * (i % 2))
            h = T["std_msgs/msg/Header"](stamp=stamp, frame_id="world")
            m = T[KIND](header=h, ids=np.array([i, i + 1], dtype=np.uint32),
                        xyz=np.array([1.0, 2.0, 3.0]), seen=bool(i % 2), name=f"L{i % 3}",
                        led_id=7 + i % 2, x=0.5 * i, y=-0.25 * i,
                        p=T["geometry_msgs/msg/Point"](x=1.0, y=2.0, z=0.0))
            w.write(vlp, 10**11 + i, ts.serialize_cdr(m, KIND))
            ps = T["geometry_msgs/msg/PoseStamped"](
                header=h, pose=T["geometry_msgs/msg/Pose"](
                    position=T["geometry_msgs/msg/Point"](x=float(i), y=2.0 * i, z=0.0),
                    orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)))
            w.write(pose, 10**11 + i, ts.serialize_cdr(ps, "geometry_msgs/msg/PoseStamped"))
    return folder


# --------------------------------------------------------------------------- 1. field kinds


@pytest.mark.parametrize("mapping, field, kind", [
    ("landmark_id=ids,x=x,y=y", "ids", "uint32[] (a list of values"),
    ("landmark_id=xyz,x=x,y=y", "xyz", "float64[3] (a list of values"),
    ("landmark_id=seen,x=x,y=y", "seen", "is bool"),
    ("landmark_id=p,x=x,y=y", "p", "geometry_msgs/msg/Point message, not one value"),
    ("landmark_id=header,x=x,y=y", "header", "e.g. landmark_id=header.frame_id"),
    ("landmark_id=led_id,x=name,y=y", "name", "is string"),
    ("landmark_id=led_id,x=x,y=xyz", "xyz", "float64[3]"),
    ("landmark_id=led_id,x=x,y=y,t=name", "name", "is string"),
    ("landmark_id=led_id,x=p,y=y", "p", "e.g. x=p.x"),
    ("landmark_id=led_id,x=x.q,y=y", "x", "float64, which has no fields"),
])
def test_non_scalar_or_wrong_kind_fields_are_refused(led_bag: Path, tmp_path: Path, capsys,
                                                     mapping: str, field: str, kind: str) -> None:
    key = next(k for k, _, p in (m.partition("=") for m in mapping.split(",")) if p.split(".")[0]
               == field)
    err = _one_error(capsys, ["bag-export", str(led_bag), "--out", str(tmp_path / "o"),
                              "--slam-topic", "/pose", "--vlp-fields", mapping])
    assert f"--vlp-fields {key}=" in err and f"'{field}" in err and kind in err, err
    assert not (tmp_path / "o").exists()


def test_scalar_fields_are_read(led_bag: Path, tmp_path: Path, capsys) -> None:
    """Integer, text and Header-stamp fields give the messages' own values (rosbags' read)."""
    assert main(["bag-export", str(led_bag), "--out", str(tmp_path / "o"), "--slam-topic", "/pose",
                 "--vlp-fields", "landmark_id=name,x=x,y=y,t=header"]) == 0
    vlp = read_vlp_csv(tmp_path / "o" / "vlp.csv")
    want_t, want = [], []
    with AnyReader([led_bag]) as r:
        for c, _, raw in r.messages(connections=[c for c in r.connections if c.topic == "/vlp"]):
            m = r.deserialize(raw, c.msgtype)
            want_t.append(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9)
            want.append((m.name, m.x, m.y))
    assert np.allclose(vlp.t, want_t)
    assert vlp.landmark_id.tolist() == [n for n, _, _ in want]
    assert np.array_equal(vlp.xy, np.array([(x, y) for _, x, y in want]))
    s = read_bag_streams(led_bag, BagStreamOptions(
        vlp_topic="/vlp", vlp_fields=(("landmark_id", "led_id"), ("x", "x"), ("y", "y")),
        slam_topic="/pose"))
    assert s.vlp is not None and s.vlp.landmark_id.tolist() == ["7", "8"] * 3


def test_real_bag_array_fields_are_refused(bags_dir: Path, tmp_path: Path, capsys) -> None:
    """The reviewer's commands on the plotjuggler recording: exit 2 and one line, not '[5. 6. 7.]'."""
    bag = bags_dir.joinpath(*PJ)
    for topic, mapping, kind in [
            ("/battery", "landmark_id=cell_voltage,x=voltage,y=current", "float32[]"),
            ("/imu", "landmark_id=orientation_covariance,x=linear_acceleration.x,"
                     "y=linear_acceleration.y", "float64[9]")]:
        err = _one_error(capsys, ["bag-export", str(bag), "--out", str(tmp_path / "o"),
                                  "--slam-topic", "/pose", "--vlp-topic", topic,
                                  "--vlp-fields", mapping])
        field = mapping.split(",")[0].split("=")[1]
        assert f"field '{field}' of {topic}" in err and kind in err and "landmark_id" in err
    assert not (tmp_path / "o").exists()


# --------------------------------------------------------------------------- 2. one topic, two streams


def test_one_pose_topic_feeds_both_streams(led_bag: Path, tmp_path: Path, capsys) -> None:
    assert main(["bag-export", str(led_bag), "--out", str(tmp_path / "o"), "--slam-topic", "/pose",
                 "--vlp-topic", "/pose", "--vlp-fields",
                 "landmark_id=pose.position.x,x=pose.position.x,y=pose.position.y"]) == 0
    out = capsys.readouterr().out
    assert "feeds both streams" in out and "no messages" not in out
    slam = read_slam_poses(tmp_path / "o" / "slam.tum")
    vlp = read_vlp_csv(tmp_path / "o" / "vlp.csv")
    assert len(slam.t) == len(vlp.t) == 6 and np.array_equal(slam.t, vlp.t)
    assert np.array_equal(vlp.xy, slam.pose[:, :2])
    assert np.array_equal(slam.pose[:, :2], np.column_stack([np.arange(6.0), 2.0 * np.arange(6)]))
    assert vlp.landmark_id.tolist() == [str(i) for i in range(6)]


def test_real_bag_same_topic_for_slam_and_vlp(bags_dir: Path) -> None:
    """The reviewer's /pose for both: 1565 poses and 1565 observations (rosbags counts 1565)."""
    bag = bags_dir.joinpath(*PJ)
    s = read_bag_streams(bag, BagStreamOptions(
        slam_topic="/pose", vlp_topic="/pose",
        vlp_fields=(("landmark_id", "pose.position.y"), ("x", "pose.position.x"),
                    ("y", "pose.position.y"))))
    count = next(t["count"] for t in bag_info(bag)["topics"] if t["name"] == "/pose")
    assert s.vlp is not None and s.slam is not None
    assert count == 1565 and len(s.slam.t) == len(s.vlp.t) == count
    assert np.array_equal(s.vlp.xy, s.slam.pose[:, :2])


# --------------------------------------------------------------------------- 3. VLP without --layout


def test_positions_only_vlp_without_layout_still_exports_slam(synth_bag: Path, tmp_path: Path,
                                                              capsys) -> None:
    bag = _recording(synth_bag)
    assert main(["bag-export", str(bag), "--out", str(tmp_path / "slam_only")]) == 0
    out = capsys.readouterr().out
    assert "vlp.csv not written" in out and "/vlp/pose" in out and "--layout" in out
    assert sorted(p.name for p in (tmp_path / "slam_only").iterdir() if p.name[0] != ".") \
        == ["slam.tum"]
    # the SLAM stream is the one the full export (with --layout) writes, byte for byte
    assert main(["bag-export", str(bag), "--out", str(tmp_path / "full"), "--layout",
                 str(synth_bag / "layout.yaml")]) == 0
    assert (tmp_path / "full" / "vlp.csv").is_file()
    assert (tmp_path / "slam_only" / "slam.tum").read_bytes() \
        == (tmp_path / "full" / "slam.tum").read_bytes()
    # VLP required (calibrate) still refuses, and so does a VLP topic the user named (DESIGN
    # 4.8: a named topic gives vlp.csv), and a --layout whose landmarks lack 'world'
    with pytest.raises(VlpNeedsOptionError, match="--layout"):
        read_bag_streams(bag, vlp="required")
    err = _one_error(capsys, ["bag-export", str(bag), "--out", str(tmp_path / "named"),
                              "--vlp-topic", "/vlp/pose"])
    assert "--layout" in err and not (tmp_path / "named").exists()
    (tmp_path / "in").mkdir()
    shutil.copy(synth_bag / "floor.png", tmp_path / "in")
    text = (synth_bag / "layout.yaml").read_text().splitlines()
    (tmp_path / "in" / "layout.yaml").write_text(
        "\n".join(ln for ln in text if not ln.strip().startswith("world:")) + "\n")
    err = _one_error(capsys, ["bag-export", str(bag), "--out", str(tmp_path / "no_world"),
                              "--layout", str(tmp_path / "in" / "layout.yaml")])
    assert "'world' coordinates" in err and not (tmp_path / "no_world").exists()


def test_custom_vlp_type_without_fields_exports_slam(led_bag: Path, tmp_path: Path, capsys) -> None:
    assert main(["bag-export", str(led_bag), "--out", str(tmp_path / "o"),
                 "--slam-topic", "/pose"]) == 0
    out = capsys.readouterr().out
    assert "vlp.csv not written" in out and "--vlp-fields" in out and KIND in out
    assert not (tmp_path / "o" / "vlp.csv").exists() and (tmp_path / "o" / "slam.tum").is_file()


# --------------------------------------------------------------------------- 4. extension vs contents


def _data_file(folder: Path) -> Path:
    bag = _recording(folder)
    return bag if bag.is_file() else bag / "recording.mcap"


@pytest.mark.parametrize("name", ["renamed.mcap", "renamed.db3", "renamed.bag", "renamed"])
def test_bag_is_read_by_its_contents(synth_bag: Path, tmp_path: Path, capsys, name: str) -> None:
    src = _data_file(synth_bag)
    agrees = Path(name).suffix == src.suffix          # the control: no note then
    (tmp_path / "in").mkdir()
    copy = tmp_path / "in" / name
    shutil.copyfile(src, copy)
    want = bag_info(src)
    got = bag_info(copy)
    assert got["storage"] == want["storage"] == ("rosbag1" if src.suffix == ".bag" else "mcap")
    assert got["topics"] == want["topics"] and got["tf"] == want["tf"]
    assert main(["bag-export", str(copy), "--out", str(tmp_path / "a"), "--layout",
                 str(synth_bag / "layout.yaml")]) == 0
    noted = f"{name} is a {want['storage']} bag by its contents" in capsys.readouterr().out
    assert noted != agrees
    assert main(["bag-export", str(src), "--out", str(tmp_path / "b"), "--layout",
                 str(synth_bag / "layout.yaml")]) == 0
    for f in ("slam.tum", "vlp.csv"):
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes()
    assert sorted(p.name for p in (tmp_path / "in").iterdir()) == [name]    # nothing left beside it


def test_misnamed_bag_without_links_says_to_rename(synth_bag: Path, tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    src = _data_file(synth_bag)
    copy = tmp_path / ("x.db3" if src.suffix == ".bag" else "x.bag")
    shutil.copyfile(src, copy)

    def refuse(self: Path, target: Path) -> None:
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(Path, "symlink_to", refuse)
    with pytest.raises(BagError, match=rf"contents are a \w+ bag but its name has '{copy.suffix}'; "
                                       rf"rename it to end in '{src.suffix}'"):
        bag_info(copy)
