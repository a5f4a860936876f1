"""bag-info / bag-export / calibrate --bag on bad recordings: exit 2, one line, nothing written."""

from __future__ import annotations

import json
import shutil
import sqlite3
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from mapcal.cli import main


def bag_path(folder: Path) -> Path:
    """The recording inside a synth folder (recording.bag or the ROS 2 folder recording/)."""
    return folder / "recording.bag" if (folder / "recording.bag").exists() else folder / "recording"

FIX_MSG = "std_msgs/Header header\nuint32 led_id\nfloat64 x\nfloat64 y\n"


def _fails(capsys: pytest.CaptureFixture[str], argv: list[str], *needles: str) -> str:
    assert main(argv) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    err = lines[-1]
    assert err.startswith("error: ") and all(ln.startswith("mapcal: ") for ln in lines[:-1]), lines
    for n in needles:
        assert n in err, err
    return err


def _custom_bag(folder: Path, topics: dict[str, str], strip_definitions: bool = False) -> Path:
    """A small ROS 2 bag: PointStamped or custom vlp_msgs/Fix topics (sqlite3 v8 or mcap)."""
    ts = get_typestore(Stores.ROS2_HUMBLE)
    ts.register(get_types_from_msg(FIX_MSG, "vlp_msgs/msg/Fix"))
    T = ts.types
    plugin = StoragePlugin.SQLITE3 if strip_definitions else StoragePlugin.MCAP
    with Writer(folder, version=8 if strip_definitions else 9, storage_plugin=plugin) as w:
        for topic, kind in topics.items():
            c = w.add_connection(topic, kind, typestore=ts)
            for i in range(5):
                h = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=10 + i, nanosec=0),
                                             frame_id="world")
                m = (T[kind](header=h, led_id=3, x=1.0, y=2.0) if kind.endswith("Fix") else
                     T[kind](header=h, point=T["geometry_msgs/msg/Point"](x=1.0, y=2.0, z=0.0)))
                w.write(c, (10 + i) * 10**9, ts.serialize_cdr(m, kind))
    if strip_definitions:
        db = sqlite3.connect(folder / f"{folder.name}.db3")
        db.execute("DELETE FROM message_definitions")
        db.commit()
        db.close()
    return folder


def test_truncated_and_foreign_files(synth_bag: Path, tmp_path: Path, capsys) -> None:
    src = bag_path(synth_bag)
    data = (src.read_bytes() if src.is_file() else (src / "recording.mcap").read_bytes())
    (tmp_path / "in").mkdir()  # inputs apart from --out (DESIGN 5)
    cut = tmp_path / "in" / ("cut.bag" if src.is_file() else "cut.mcap")
    cut.write_bytes(data[: len(data) // 3])
    _fails(capsys, ["bag-info", str(cut)], str(cut), "damaged")
    _fails(capsys, ["bag-export", str(cut), "--out", str(tmp_path / "o")], "damaged")
    text = tmp_path / "in" / "notes.bag"
    text.write_text("t,x,y\n1,2,3\n")
    _fails(capsys, ["bag-info", str(text)], "not a ROS bag")
    _fails(capsys, ["calibrate", "--layout", str(synth_bag / "layout.yaml"), "--sensor-map",
                    str(synth_bag / "sensor_map.yaml"), "--bag", str(text), "--out",
                    str(tmp_path / "o")], "not a ROS bag")
    assert not (tmp_path / "o").exists()


def _second_mcap_chunk(data: bytes) -> int:
    """Offset of the second Chunk record (opcode 0x06) of an MCAP file."""
    pos, seen = 8, 0
    while pos + 9 <= len(data):
        op, length = data[pos], int.from_bytes(data[pos + 1:pos + 9], "little")
        if op == 0x06:
            seen += 1
            if seen == 2:
                return pos
        pos += 9 + length
    raise AssertionError("the test recording has fewer than 2 chunks")


def test_damage_inside_the_data_is_refused(synth_bag: Path, tmp_path: Path, capsys) -> None:
    """Garbled bytes inside a chunk: rosbags' mcap reader then ends the chunk early without an
    error, which must not pass as a shorter drive (the index's counts are checked)."""
    src = bag_path(synth_bag)
    (tmp_path / "in").mkdir()
    if src.is_file():
        data = bytearray(src.read_bytes())
        at, bad = int(len(data) * 0.6), tmp_path / "in" / "bad.bag"
    else:
        data = bytearray((src / "recording.mcap").read_bytes())
        at, bad = _second_mcap_chunk(bytes(data)) + 2000, tmp_path / "in" / "bad.mcap"
    data[at:at + 3000] = bytes((b * 7 + 13) % 256 for b in data[at:at + 3000])
    bad.write_bytes(bytes(data))
    out = tmp_path / "o"
    err = _fails(capsys, ["bag-export", str(bad), "--layout", str(synth_bag / "layout.yaml"),
                          "--out", str(out)], str(bad))
    assert "damaged" in err or "cannot decode" in err, err
    assert not out.exists()


def test_bag_info_json_keys(synth_bag: Path, capsys) -> None:
    assert main(["bag-info", str(bag_path(synth_bag)), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["storage"] in ("rosbag1", "mcap")
    assert {"path", "storage", "start", "end", "duration_s", "topics", "tf"} <= set(info)
    assert {(e["parent"], e["child"], e["static"]) for e in info["tf"]} == {
        ("map", "odom", False), ("odom", "base_link", False), ("base_link", "laser", True)}


def test_msg_def_option_is_the_same_everywhere() -> None:
    """bag-info, bag-export and calibrate share one --msg-def (help and parsing)."""
    import argparse

    from mapcal.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    found = {}
    for cmd in ("bag-info", "bag-export", "calibrate"):
        act = next(a for a in sub.choices[cmd]._actions if "--msg-def" in a.option_strings)
        found[cmd] = (act.help, act.metavar, tuple(act.default), type(act))
    assert len(set(found.values())) == 1, found


def test_vlp_topic_missing_or_ambiguous(synth_bag: Path, tmp_path: Path, capsys) -> None:
    base = ["calibrate", "--layout", str(synth_bag / "layout.yaml"), "--sensor-map",
            str(synth_bag / "sensor_map.yaml"), "--out", str(tmp_path / "o")]
    _fails(capsys, [*base, "--bag", str(bag_path(synth_bag)), "--vlp-topic", "/nope"],
           "no topic /nope", "/vlp/pose")
    two = _custom_bag(tmp_path / "two", {"/vlp_a": "geometry_msgs/msg/PointStamped",
                                         "/vlp_b": "geometry_msgs/msg/PointStamped"})
    _fails(capsys, [*base, "--bag", str(two), "--slam", str(synth_bag / "slam.tum")],
           "several topics", "/vlp_a", "/vlp_b")
    none = _custom_bag(tmp_path / "none", {"/fix": "geometry_msgs/msg/PointStamped"})
    _fails(capsys, [*base, "--bag", str(none), "--slam", str(synth_bag / "slam.tum")],
           "no topic name contains 'vlp'", "/fix")
    assert not (tmp_path / "o").exists()


def test_tf_chain_that_does_not_connect(synth_bag: Path, tmp_path: Path, capsys) -> None:
    _fails(capsys, ["bag-export", str(bag_path(synth_bag)), "--out", str(tmp_path / "o"),
                    "--layout", str(synth_bag / "layout.yaml"), "--slam-frames", "map,camera"],
           "no frame 'camera'", "odom (parent map)")
    assert not (tmp_path / "o").exists()


def test_custom_message_needs_its_definition(synth_bag: Path, tmp_path: Path, capsys) -> None:
    bag = _custom_bag(tmp_path / "fix", {"/vlp": "vlp_msgs/msg/Fix"}, strip_definitions=True)
    assert main(["bag-info", str(bag), "--json"]) == 0           # lists what it cannot decode
    info = json.loads(capsys.readouterr().out)
    assert info["topics"] == [{"name": "/vlp", "type": "vlp_msgs/msg/Fix", "count": 5}]
    assert info["cannot_decode"] == ["/vlp"] and info["embedded_definitions"] is False
    base = ["calibrate", "--layout", str(synth_bag / "layout.yaml"), "--sensor-map",
            str(synth_bag / "sensor_map.yaml"), "--slam", str(synth_bag / "slam.tum"),
            "--bag", str(bag), "--vlp-fields", "landmark_id=led_id,x=x,y=y", "--out",
            str(tmp_path / "o")]
    _fails(capsys, base, "vlp_msgs/msg/Fix", "--msg-def")
    defs = tmp_path / "defs" / "vlp_msgs" / "msg"
    defs.mkdir(parents=True)
    (defs / "Fix.msg").write_text(FIX_MSG)
    # with the definition the VLP stream reads; its stamps (10..14 s) do not meet the SLAM ones
    _fails(capsys, [*base, "--msg-def", str(tmp_path / "defs")], "VLP times", "SLAM times")
    assert not (tmp_path / "o").exists()
    from mapcal.bags.streams import BagStreamOptions, read_bag_streams
    s = read_bag_streams(bag, BagStreamOptions(vlp_fields=(("landmark_id", "led_id"), ("x", "x"),
                                                           ("y", "y")), msg_defs=(tmp_path / "defs",)),
                         slam=False)
    assert s.vlp is not None and np.array_equal(s.vlp.t, 10.0 + np.arange(5))
    assert set(s.vlp.landmark_id.tolist()) == {"3"}
    # a wrong field path names the fields that exist where it went wrong
    wrong = [*base[:-4], "--vlp-fields", "landmark_id=led,x=x,y=y", "--msg-def",
             str(tmp_path / "defs"), "--out", str(tmp_path / "o")]
    _fails(capsys, wrong, "no field 'led'", "the message has fields header, led_id, x, y")
    wrong[wrong.index("landmark_id=led,x=x,y=y")] = "landmark_id=led_id,x=header.q,y=y"
    _fails(capsys, wrong, "no field 'header.q'", "'header' has fields stamp, frame_id")


def test_streams_without_overlap_give_both_spans(synth_bag: Path, tmp_path: Path, capsys) -> None:
    (tmp_path / "in").mkdir()  # inputs apart from --out (DESIGN 5)
    moved = tmp_path / "in" / "vlp_late.csv"
    lines = (synth_bag / "vlp.csv").read_text().splitlines()
    rows = [lines[0]] + [",".join([f"{float(r.split(',')[0]) + 5000:.6f}", *r.split(",")[1:]])
                         for r in lines[1:]]
    moved.write_text("\n".join(rows) + "\n")
    base = ["calibrate", "--layout", str(synth_bag / "layout.yaml"), "--sensor-map",
            str(synth_bag / "sensor_map.yaml"), "--bag", str(bag_path(synth_bag)),
            "--vlp", str(moved), "--out", str(tmp_path / "o")]
    _fails(capsys, [*base, "--time-offset", "auto"], "VLP times", "SLAM times")
    _fails(capsys, base, "VLP times", "SLAM times")
    assert not (tmp_path / "o").exists()


def test_calibrate_needs_streams(synth_bag: Path, tmp_path: Path, capsys) -> None:
    _fails(capsys, ["calibrate", "--layout", str(synth_bag / "layout.yaml"), "--sensor-map",
                    str(synth_bag / "sensor_map.yaml"), "--vlp", str(synth_bag / "vlp.csv"),
                    "--out", str(tmp_path / "o")], "--bag")
    shutil.rmtree(tmp_path / "o", ignore_errors=True)


def test_export_never_writes_into_the_bag(tmp_path: Path, capsys) -> None:
    bag = _custom_bag(tmp_path / "b", {"/vlp": "geometry_msgs/msg/PointStamped"})
    before = sorted(p.name for p in bag.iterdir())
    _fails(capsys, ["bag-export", str(bag), "--out", str(bag / "streams")], "inside the folder")
    _fails(capsys, ["bag-export", str(bag), "--out", str(bag), "--force"])   # refused, whatever the words
    assert sorted(p.name for p in bag.iterdir()) == before
