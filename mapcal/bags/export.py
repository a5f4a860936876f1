"""Streams as the files calibrate reads: ``vlp.csv`` (DESIGN 4.3) and ``slam.tum`` (4.4)."""

from __future__ import annotations

import numpy as np

from mapcal.keypoints import SlamTrajectory, VlpObservations


def vlp_csv_bytes(obs: VlpObservations) -> bytes:
    """``t,landmark_id,x,y`` CSV: seconds with 9 decimals (the nanosecond stamps), metres.

    Positions are written with all the digits of the float (shortest round-trip
    form), so that calibrate gives the same result from the file as from the bag.
    """
    lines = ["t,landmark_id,x,y"]
    lines += [f"{t:.9f},{i},{x!r},{y!r}"
              for t, i, (x, y) in zip(obs.t.tolist(), obs.landmark_id.tolist(), obs.xy.tolist(),
                                      strict=True)]
    return ("\n".join(lines) + "\n").encode("utf-8")


def tum_bytes(traj: SlamTrajectory, source: str = "") -> bytes:
    """TUM ``t tx ty tz qx qy qz qw``: the planar pose calibrate uses (tz = qx = qy = 0).

    Positions and quaternions with all the digits of the float (round trip), times with 9 decimals.
    """
    yaw = np.asarray(traj.pose[:, 2], dtype=float)
    qz, qw = np.sin(yaw / 2), np.cos(yaw / 2)
    head = f"# SLAM poses from {source or 'a bag'} (header stamps): t tx ty tz qx qy qz qw"
    lines = [head]
    lines += [f"{t:.9f} {x!r} {y!r} 0 0 0 {z!r} {w!r}"
              for t, x, y, z, w in zip(traj.t.tolist(), traj.pose[:, 0].tolist(),
                                       traj.pose[:, 1].tolist(), qz.tolist(), qw.tolist(),
                                       strict=True)]
    return ("\n".join(lines) + "\n").encode("ascii")
