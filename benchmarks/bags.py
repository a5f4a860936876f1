"""Bag reading: read + compose /tf + associate, against rosbags' raw read of the same bag.

A drive of about 100k messages is written with :func:`mapcal.bags.write.write_drive_bag`
(``/tf``: odom -> base_link at 20 Hz and map -> odom at 5 Hz, ``/tf_static``,
``/slam_pose`` at 20 Hz, ``/vlp/pose`` PointStamped near three lights), as a
ROS 1 bag and as a ROS 2 mcap bag. For each, in the same run:

- reference: ``rosbags`` AnyReader reading and deserialising every message
  (the least any reader of the bag must do);
- mapcal: :func:`mapcal.bags.streams.read_bag_streams` (the VLP topic with its
  landmarks, the ``map -> base_link`` trajectory composed from /tf) plus
  :func:`mapcal.keypoints.associate`.

The printed ratios are mapcal's CPU time over the reference's (best of ``--repeat``, the
three measured in turn):
over the raw read of the whole bag, and over the raw read of just the topics
mapcal decodes (/tf, /tf_static, /vlp/pose; about 60 % of the messages here)
-- the second shows what the tf composition and association add on top of
decoding.

Run::

    python benchmarks/bags.py              # ~100k messages, both formats
    python benchmarks/bags.py --seconds 600
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from mapcal.bags.streams import read_bag_streams
from mapcal.bags.write import write_drive_bag
from mapcal.keypoints import associate


def drive(seconds: float) -> dict[str, np.ndarray]:
    """A smooth loop past three lights: SLAM 20 Hz, odometry 10 Hz, VLP 10 Hz near the lights."""
    t = np.arange(0.0, seconds, 0.05)
    x, y = 5 * np.cos(t / 30), 4 * np.sin(t / 20)
    yaw = np.unwrap(np.arctan2(np.gradient(y), np.gradient(x)))
    slam = np.column_stack([x, y, yaw])
    odom_t = t[::2]
    odom = slam[::2] + np.column_stack([0.001 * odom_t, -0.0005 * odom_t, 1e-5 * odom_t])
    lights = np.array([[5.0, 0.0], [0.0, 4.0], [-5.0, 0.0]])
    vt = t[::2]
    vxy = slam[::2, :2]
    near = np.linalg.norm(vxy[:, None] - lights[None], axis=2).min(axis=1) < 1.0
    return {"slam_t": 1.7e9 + t, "slam_pose": slam, "odom_t": 1.7e9 + odom_t, "odom_pose": odom,
            "vlp_t": 1.7e9 + vt[near] + 0.3, "vlp_xy": vxy[near], "lights": lights}


def raw_read(path: Path, topics: tuple[str, ...] = ()) -> int:
    """rosbags alone: deserialise every message (of ``topics`` when given)."""
    from rosbags.highlevel import AnyReader

    n = 0
    with AnyReader([path]) as r:
        conns = [c for c in r.connections if not topics or c.topic in topics]
        for conn, _, raw in r.messages(connections=conns):
            r.deserialize(raw, conn.msgtype)
            n += 1
    return n


USED = ("/tf", "/tf_static", "/vlp/pose")


def ours(path: Path, lights: np.ndarray) -> int:
    """mapcal: both streams (tf composed) and the association."""
    marks = {str(k + 1): (float(x), float(y)) for k, (x, y) in enumerate(lights)}
    s = read_bag_streams(path, landmarks=marks)
    assert s.vlp is not None and s.slam is not None
    a = associate(s.vlp.t, s.slam.t, s.slam.pose, 0.1, 0.3)
    return a.n_paired


def best_interleaved(fns: list, repeat: int) -> list[float]:
    """Best CPU time (s) of each function, the functions run in turn ``repeat`` times.

    CPU time of this process (``time.process_time``: all three are single-threaded Python), and
    interleaved, so that other work on a shared machine slows none of them more than the others.
    """
    times: list[list[float]] = [[] for _ in fns]
    for _ in range(repeat):
        for k, fn in enumerate(fns):
            t0 = time.process_time()
            fn()
            times[k].append(time.process_time() - t0)
    return [min(t) for t in times]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=2200.0,
                    help="drive length, s (2200 s gives ~100k messages)")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    d = drive(args.seconds)
    with tempfile.TemporaryDirectory() as tmp:
        for fmt, name in (("ros1", "drive.bag"), ("mcap", "drive")):
            path = Path(tmp) / name
            write_drive_bag(path, fmt, slam_t=d["slam_t"], slam_pose=d["slam_pose"],
                            odom_t=d["odom_t"], odom_pose=d["odom_pose"], vlp_t=d["vlp_t"],
                            vlp_xy=d["vlp_xy"], time_offset=0.3)
            n = raw_read(path)
            paired = ours(path, d["lights"])
            n_used = raw_read(path, USED)
            t_ref, t_used, t_ours = best_interleaved(
                [lambda p=path: raw_read(p), lambda p=path: raw_read(p, USED),
                 lambda p=path: ours(p, d["lights"])], args.repeat)
            print(f"{fmt:5s} {n} messages: rosbags raw read of all {t_ref:.2f} s "
                  f"({n / t_ref / 1000:.0f}k msg/s), of the {n_used} on {', '.join(USED)} "
                  f"{t_used:.2f} s; mapcal read + compose + associate {t_ours:.2f} s "
                  f"({paired} VLP fixes paired); ratio {t_ours / t_ref:.2f} (all), "
                  f"{t_ours / t_used:.2f} (same topics)")


if __name__ == "__main__":
    main()
