"""``mapcal vlp`` on a ROS 2 bag with sensor_msgs/Image frames and an Imu topic (written here)."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest
from rosbags.rosbag2 import Writer
from rosbags.typesys import Stores, get_typestore

from mapcal.cli import main
from mapcal.keypoints import read_vlp_csv
from mapcal.vlp.bagframes import rpy_from_quaternion
from mapcal.vlp.camera import camera_yaml, rpy_matrix
from mapcal.vlp.leds import leds_yaml
from mapcal.vlp.render import render_frame

from .vlp_fixtures import small_camera, small_leds, views_under

TS = get_typestore(Stores.ROS2_HUMBLE)


def _header(t: float, frame: str):  # type: ignore[no-untyped-def]
    Time = TS.types["builtin_interfaces/msg/Time"]
    Header = TS.types["std_msgs/msg/Header"]
    return Header(stamp=Time(sec=int(math.floor(t)), nanosec=int(round((t % 1) * 1e9))),
                  frame_id=frame)


def _quat(rpy: tuple[float, float, float]) -> tuple[float, float, float, float]:
    r, p, y = (a / 2 for a in rpy)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list]:  # type: ignore[type-arg]
    root = tmp_path_factory.mktemp("vlpbag")
    cam, leds = small_camera(), small_leds(3)
    views = views_under(leds, np.random.default_rng(11), 4, t_start=1_700_000_100.0)
    rng = np.random.default_rng(2)
    Image, Imu = TS.types["sensor_msgs/msg/Image"], TS.types["sensor_msgs/msg/Imu"]
    CImage = TS.types["sensor_msgs/msg/CompressedImage"]
    Quat, Vec = TS.types["geometry_msgs/msg/Quaternion"], TS.types["geometry_msgs/msg/Vector3"]
    truths = []
    with Writer(root / "rec", version=8) as w:
        ci = w.add_connection("/ceiling_camera/image_raw", Image.__msgtype__, typestore=TS)
        cc = w.add_connection("/ceiling_camera/image_raw/compressed", CImage.__msgtype__, typestore=TS)
        cu = w.add_connection("/imu/data", Imu.__msgtype__, typestore=TS)
        for v in views:
            img, truth = render_frame(cam, leds, v.t0, v.robot, rng)
            truths.append(truth)
            stamp_ns = int(v.t0 * 1e9) + 5_000_000       # receive time after the stamp
            msg = Image(header=_header(v.t0, "ceiling_camera"), height=img.shape[0],
                        width=img.shape[1], encoding="mono8", is_bigendian=0, step=img.shape[1],
                        data=img.ravel())
            w.write(ci, stamp_ns, TS.serialize_cdr(msg, Image.__msgtype__))
            png = cv2.imencode(".png", img)[1].ravel()
            w.write(cc, stamp_ns, TS.serialize_cdr(CImage(header=_header(v.t0, "cam"), format="png",
                                                          data=png), CImage.__msgtype__))
            for dt in (-0.03, 0.0, 0.03):
                q = _quat(v.robot.rpy)
                imu = Imu(header=_header(v.t0 + dt, "imu"),
                          orientation=Quat(x=q[0], y=q[1], z=q[2], w=q[3]),
                          orientation_covariance=np.zeros(9), angular_velocity=Vec(x=0, y=0, z=0),
                          angular_velocity_covariance=np.zeros(9),
                          linear_acceleration=Vec(x=0, y=0, z=9.81),
                          linear_acceleration_covariance=np.zeros(9))
                w.write(cu, int((v.t0 + dt) * 1e9), TS.serialize_cdr(imu, Imu.__msgtype__))
    (root / "camera.yaml").write_text(camera_yaml(cam))
    (root / "leds.yaml").write_text(leds_yaml(leds))
    return root, truths


def _check(out: Path, truths: list) -> None:  # type: ignore[type-arg]
    obs = read_vlp_csv(out)
    flat = [t for tr in truths for t in tr]
    assert len(obs.t) >= 3
    for t, lid, xy in zip(obs.t, obs.landmark_id, obs.xy, strict=True):
        match = [x for x in flat if x.led_id == lid and abs(x.t - t) < 0.005]
        assert len(match) == 1
        assert np.hypot(*(match[0].base_xyz[:2] - xy)) < 0.02


@pytest.mark.parametrize("topic", ["/ceiling_camera/image_raw", "/ceiling_camera/image_raw/compressed"])
def test_bag_frames_with_the_imu_attitude(bag, tmp_path: Path, topic: str,  # type: ignore[no-untyped-def]
                                         capsys: pytest.CaptureFixture[str]) -> None:
    root, truths = bag
    out = tmp_path / "vlp.csv"
    assert main(["vlp", "--frames", str(root / "rec"), "--camera", str(root / "camera.yaml"),
                 "--leds", str(root / "leds.yaml"), "--image-topic", topic,
                 "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "frames read: 4" in printed and "(Imu)" in printed
    _check(out, truths)


def test_two_image_topics_need_a_choice(bag, tmp_path: Path,  # type: ignore[no-untyped-def]
                                        capsys: pytest.CaptureFixture[str]) -> None:
    root, _ = bag
    out = tmp_path / "vlp.csv"
    assert main(["vlp", "--frames", str(root / "rec"), "--camera", str(root / "camera.yaml"),
                 "--leds", str(root / "leds.yaml"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--image-topic" in err and "/ceiling_camera/image_raw/compressed" in err
    assert not out.exists()


def test_quaternion_to_ros_rpy() -> None:
    rng = np.random.default_rng(0)
    rpy = np.column_stack([rng.uniform(-1, 1, 50), rng.uniform(-1.4, 1.4, 50),
                           rng.uniform(-3, 3, 50)])
    q = np.array([_quat(tuple(r)) for r in rpy])
    back = rpy_from_quaternion(q)
    for a, b in zip(rpy, back, strict=True):
        assert np.allclose(rpy_matrix(*a), rpy_matrix(*b), atol=1e-9)
