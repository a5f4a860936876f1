"""Streams as the files calibrate reads: ``vlp.csv`` (DESIGN 4.3) and ``slam.tum`` (4.4)."""

from __future__ import annotations

import numpy as np

from mapcal.keypoints import SlamTrajectory, VlpObservations


def vlp_csv_bytes(obs: VlpObservations) -> bytes:
    """``t,landmark_id,x,y`` CSV: seconds with 9 decimals (the nanosecond stamps), metres."""
    lines = ["t,landmark_id,x,y"]
    lines += [f"{t:.9f},{i},{x:.6f},{y:.6f}"
              for t, i, (x, y) in zip(obs.t.tolist(), obs.landmark_id.tolist(), obs.xy.tolist(),
                                      strict=True)]
    return ("\n".join(lines) + "\n").encode("utf-8")


def tum_bytes(traj: SlamTrajectory, source: str = "") -> bytes:
    """TUM ``t tx ty tz qx qy qz qw``: the planar pose calibrate uses (tz = qx = qy = 0)."""
    yaw = np.asarray(traj.pose[:, 2], dtype=float)
    qz, qw = np.sin(yaw / 2), np.cos(yaw / 2)
    head = f"# SLAM poses from {source or 'a bag'} (header stamps): t tx ty tz qx qy qz qw"
    lines = [head]
    lines += [f"{t:.9f} {x:.6f} {y:.6f} 0 0 0 {z:.9f} {w:.9f}"
              for t, x, y, z, w in zip(traj.t.tolist(), traj.pose[:, 0].tolist(),
                                       traj.pose[:, 1].tolist(), qz.tolist(), qw.tolist(),
                                       strict=True)]
    return ("\n".join(lines) + "\n").encode("ascii")
