"""Sensor streams of a tour: SLAM poses (with bounded drift) and VLP observations, and their files.

Clocks: the SLAM clock starts at ``t0`` when the robot starts; the VLP clock
runs ``time_offset`` seconds ahead of it (VLP clock minus SLAM clock), with
stamping jitter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mapcal.synth.tour import Trajectory


@dataclass(frozen=True)
class SE2:
    """A planar rigid transform ``p' = R(yaw) p + (x, y)``; applied to poses it maps frames."""

    x: float
    y: float
    yaw: float

    def apply(self, xy: np.ndarray) -> np.ndarray:
        """Transform points (N, 2), metres."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        xy = np.asarray(xy, dtype=float)
        return np.stack([c * xy[..., 0] - s * xy[..., 1] + self.x,
                         s * xy[..., 0] + c * xy[..., 1] + self.y], axis=-1)

    def apply_pose(self, pose: np.ndarray) -> np.ndarray:
        """Transform poses (N, 3): positions moved, ``yaw`` added to headings."""
        out = np.empty_like(np.asarray(pose, dtype=float))
        out[:, :2] = self.apply(pose[:, :2])
        out[:, 2] = pose[:, 2] + self.yaw
        return out

    def inverse(self) -> SE2:
        """The inverse transform."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return SE2(-(c * self.x + s * self.y), -(-s * self.x + c * self.y), -self.yaw)

    def as_dict(self) -> dict[str, float]:
        """``{x, y, yaw}`` rounded for files (yaw wrapped to (-pi, pi])."""
        yaw = math.atan2(math.sin(self.yaw), math.cos(self.yaw))
        return {"x": round(self.x, 9), "y": round(self.y, 9), "yaw": round(yaw, 12)}


def world_to_slam_from_start(start: np.ndarray) -> SE2:
    """The SLAM frame is the robot's start pose (as gmapping's map frame): world -> SLAM."""
    return SE2(float(start[0]), float(start[1]), float(start[2])).inverse()


def smooth_drift(t: np.ndarray, rng: np.random.Generator, amplitude: float,
                 yaw_amplitude: float) -> np.ndarray:
    """Bounded, slowly varying pose error (N, 3), zero at t = 0.

    Each component is a sum of three sinusoids with periods of 60-240 s;
    |dx|, |dy| <= ``amplitude`` (m) and |dyaw| <= ``yaw_amplitude`` (rad).
    """
    out = np.zeros((len(t), 3))
    for j, amp in enumerate((amplitude, amplitude, yaw_amplitude)):
        a = rng.dirichlet(np.ones(3)) * amp / 2
        w = 2 * math.pi / rng.uniform(60.0, 240.0, 3)
        ph = rng.uniform(0, 2 * math.pi, 3)
        out[:, j] = (a[None, :] * (np.sin(w[None, :] * t[:, None] + ph) - np.sin(ph))).sum(axis=1)
    return out


def wheel_odometry(truth_pose: np.ndarray, rng: np.random.Generator, *, scale_error: float,
                   yaw_scale_error: float, yaw_bias: float, dt: float) -> np.ndarray:
    """Integrated wheel odometry (N, 3) in the odom frame (the start pose is the origin).

    Each step's travelled distance and turn are taken from the truth, scaled by
    ``1 + scale_error`` / ``1 + yaw_scale_error`` (wheel radius and track
    errors), with a gyro-like ``yaw_bias`` (rad/s) and small white noise, then
    integrated with the midpoint rule: the drift grows without bound, as real
    odometry's does.

    Parameters
    ----------
    truth_pose : ndarray of shape (N, 3)
        True poses at a fixed step ``dt`` (s), world frame, yaw unwrapped.
    """
    d = np.diff(truth_pose, axis=0)
    heading = truth_pose[:-1, 2]
    ds = d[:, 0] * np.cos(heading) + d[:, 1] * np.sin(heading)        # signed forward motion
    ds = ds * (1 + scale_error) + rng.normal(0.0, 0.0005, len(ds))
    dth = d[:, 2] * (1 + yaw_scale_error) + yaw_bias * dt + rng.normal(0.0, 0.0005, len(ds))
    th = np.concatenate([[0.0], np.cumsum(dth)])
    mid = th[:-1] + dth / 2
    x = np.concatenate([[0.0], np.cumsum(ds * np.cos(mid))])
    y = np.concatenate([[0.0], np.cumsum(ds * np.sin(mid))])
    return np.column_stack([x, y, th])


@dataclass(frozen=True)
class VlpObservations:
    """VLP fixes: VLP-clock stamps (s), light id, world position (m)."""

    t: np.ndarray
    landmark: np.ndarray
    xy: np.ndarray


def vlp_observations(truth: Trajectory, lights: np.ndarray, rng: np.random.Generator, *,
                     rate: float, sigma: float, view_radius: float, t0: float,
                     time_offset: float, jitter: float = 0.004,
                     drop: float = 0.05) -> VlpObservations:
    """Sample VLP fixes while the robot is within ``view_radius`` (m) of a light.

    Fixes are taken at true instants ``k / rate`` (s since the start), stamped
    on the VLP clock ``t0 + instant + time_offset + N(0, jitter)``; position =
    true position + N(0, sigma) per axis; a fraction ``drop`` is lost.
    Landmark ids are 1-based indices into ``lights``.
    """
    inst = np.arange(0.0, truth.duration, 1.0 / rate)
    pos = truth.at(inst)[:, :2]
    d = np.linalg.norm(pos[:, None, :] - lights[None, :, :], axis=2)
    near = d.argmin(axis=1)
    seen = d[np.arange(len(inst)), near] <= view_radius
    noise = rng.normal(0.0, sigma, pos.shape)
    stamp = t0 + inst + time_offset + rng.normal(0.0, jitter, len(inst))
    keep = seen & (rng.random(len(inst)) >= drop)
    return VlpObservations(stamp[keep], near[keep] + 1, pos[keep] + noise[keep])


def write_vlp_csv(obs: VlpObservations) -> bytes:
    """``t,landmark_id,x,y`` CSV (docs/formats.md)."""
    lines = ["t,landmark_id,x,y"]
    lines += [f"{t:.6f},{int(i)},{x:.4f},{y:.4f}"
              for t, i, (x, y) in zip(obs.t, obs.landmark, obs.xy, strict=True)]
    return ("\n".join(lines) + "\n").encode("ascii")


def write_tum(t: np.ndarray, pose: np.ndarray,
              comment: str = "SLAM poses of the robot in the SLAM map frame") -> bytes:
    """TUM trajectory text: ``t tx ty tz qx qy qz qw`` (planar: tz = qx = qy = 0)."""
    yaw = np.arctan2(np.sin(pose[:, 2]), np.cos(pose[:, 2]))
    qz, qw = np.sin(yaw / 2), np.cos(yaw / 2)
    lines = [f"# {comment}: t tx ty tz qx qy qz qw"]
    lines += [f"{a:.6f} {x:.5f} {y:.5f} 0 0 0 {z:.7f} {w:.7f}"
              for a, x, y, z, w in zip(t, pose[:, 0], pose[:, 1], qz, qw, strict=True)]
    return ("\n".join(lines) + "\n").encode("ascii")
