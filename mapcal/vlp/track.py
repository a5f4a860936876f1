"""LED ids carried across frames: an undecodable blob where a recently decoded LED must be.

A blob whose stripes cannot be decoded (too few rows, weak or ambiguous match)
takes the id of LED ``X`` only when all of these hold:

1. ``X`` was *decoded* (not itself tracked: no chains) in a frame within
   ``max_dt_s`` of the blob; its fix nearest in time, at ``t_a``, gives the
   robot position ``p_a``.
2. Located as ``X``, the blob puts the robot within the motion gate
   ``g = tolerance_m + max_speed * |t - t_a|`` of ``p_a`` (a robot at most
   ``max_speed`` fast cannot be farther).
3. No other LED ``Y`` could be the blob: located as ``Y`` (same outline, same
   camera height), it would put the robot more than ``g + margin_m`` from
   ``p_a``. If the blob were really ``Y``, the robot would be there, and the
   gate says it cannot be -- so passing (2) and (3) leaves ``X`` the only
   possible LED, given correct decoded fixes.
4. Exactly one candidate LED passes, only one blob of the frame passes for it,
   and the frame has no decoded fix of ``X`` already (one row per LED per frame).

A wrong id is worse than no id: every rule refuses rather than guesses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mapcal.errors import InputError
from mapcal.vlp import TRACK_MAX_DT_S, TRACK_MAX_SPEED
from mapcal.vlp.camera import CameraModel, rpy_matrix
from mapcal.vlp.leds import Led
from mapcal.vlp.pose import CameraFix, PoseParams, locate_camera


@dataclass(frozen=True)
class TrackParams:
    """Rules of :func:`identify_by_track` (module docstring).

    Attributes
    ----------
    max_dt_s : float
        Largest time from the blob to a decoded fix of the same LED, seconds (0: off).
    max_speed : float
        Fastest the robot moves, m/s.
    tolerance_m : float
        Error allowed on top of the motion (fix noise), metres.
    margin_m : float
        Extra distance by which every other LED must fail the gate, metres.
    """

    max_dt_s: float = TRACK_MAX_DT_S
    max_speed: float = TRACK_MAX_SPEED
    tolerance_m: float = 0.05
    margin_m: float = 0.1

    def __post_init__(self) -> None:
        for name in ("max_dt_s", "max_speed", "tolerance_m", "margin_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                shown = "--track-max-dt" if name == "max_dt_s" else f"track {name}"
                raise InputError(f"{shown} {value!r}: must be a finite number >= 0 (0 turns "
                                 "tracking off)" if name == "max_dt_s" else
                                 f"{shown} {value!r}: must be a finite number >= 0")


@dataclass(frozen=True)
class PendingBlob:
    """An LED blob that decoding left unknown, kept for :func:`identify_by_track`.

    Attributes
    ----------
    t : float
        Exposure time of the outline's mean row, seconds.
    frame_t : float
        Row-0 time of the blob's frame, seconds.
    uv : ndarray of shape (N, 2)
        Outline points, frame pixels.
    keep : ndarray of shape (N,), bool
        Points that may be on the LED's edge.
    rpy : ndarray of shape (3,)
        Robot roll, pitch, yaw at ``t``, radians.
    reason : str
        Why decoding answered unknown.
    """

    t: float
    frame_t: float
    uv: np.ndarray
    keep: np.ndarray
    rpy: np.ndarray
    reason: str


@dataclass(frozen=True)
class Anchors:
    """Decoded fixes that ids may be carried from, sorted by time.

    Attributes
    ----------
    t : ndarray of shape (K,)
        Fix times, seconds.
    led : ndarray of shape (K,), int
        LED indices.
    xy : ndarray of shape (K, 2)
        Robot base positions, world frame, metres.
    """

    t: np.ndarray
    led: np.ndarray
    xy: np.ndarray

    @classmethod
    def from_fixes(cls, fixes: list[tuple[float, int, np.ndarray]]) -> Anchors:
        """From (time, LED index, base xy) triples."""
        fixes = sorted(fixes, key=lambda f: f[0])
        return cls(np.array([f[0] for f in fixes], dtype=float),
                   np.array([f[1] for f in fixes], dtype=np.int64),
                   np.array([f[2][:2] for f in fixes], dtype=float).reshape(-1, 2))

    def nearest(self, t: float, max_dt: float) -> dict[int, tuple[float, np.ndarray]]:
        """Per LED decoded within ``max_dt`` of ``t``: (|dt|, base xy) of its fix nearest in time."""
        lo = int(np.searchsorted(self.t, t - max_dt, side="left"))
        hi = int(np.searchsorted(self.t, t + max_dt, side="right"))
        out: dict[int, tuple[float, np.ndarray]] = {}
        for k in range(lo, hi):
            dt = abs(float(self.t[k]) - t)
            led = int(self.led[k])
            if led not in out or dt < out[led][0]:
                out[led] = (dt, self.xy[k])
        return out


def _other_leds_clear(fix: CameraFix, idx: int, leds: list[Led], p_a: np.ndarray,
                      limit: float) -> bool:
    """True when no LED but ``idx``, seen as this outline, puts the robot within ``limit`` of ``p_a``."""
    x = leds[idx]
    h_x = float(x.world[2] - fix.camera_xyz[2])
    c = (x.world[:2] - fix.camera_xyz[:2]) / h_x                 # rectified centre, world-aligned
    offset = fix.camera_xyz[:2] - fix.base_xyz[:2]               # camera -> base, horizontal
    world = np.array([led.world for led in leds])
    h = world[:, 2] - fix.camera_xyz[2]
    base = world[:, :2] - h[:, None] * c[None, :] - offset[None, :]
    d = np.hypot(*(base - p_a[None, :]).T)
    d[idx] = np.inf
    return bool(np.all((d > limit) | (h <= 0.05)))


def identify_by_track(blob: PendingBlob, anchors: Anchors, cam: CameraModel, leds: list[Led],
                      exclude: set[int], rng: np.random.Generator,
                      pose: PoseParams | None = None,
                      params: TrackParams | None = None) -> tuple[int, CameraFix] | None:
    """The LED an undecoded blob must be, by the decoded fixes around it, or None.

    Parameters
    ----------
    blob : PendingBlob
    anchors : Anchors
        Decoded (not tracked) fixes of the run.
    cam : CameraModel
    leds : list of Led
    exclude : set of int
        LED indices already decoded in the blob's frame.
    rng : numpy.random.Generator
        RANSAC randomness.
    pose : PoseParams, optional
    params : TrackParams, optional

    Returns
    -------
    (LED index, CameraFix) or None
        None unless exactly one LED passes every rule of the module docstring.
    """
    pose = pose or PoseParams()
    params = params or TrackParams()
    if params.max_dt_s <= 0 or len(anchors.t) == 0:
        return None
    R_wb = rpy_matrix(*blob.rpy)
    passed: list[tuple[int, CameraFix]] = []
    for idx, (dt, p_a) in anchors.nearest(blob.t, params.max_dt_s).items():
        if idx in exclude:
            continue
        fix = locate_camera(blob.uv, blob.keep, cam, leds[idx], R_wb, rng, pose)
        if fix is None:
            continue
        gate = params.tolerance_m + params.max_speed * dt
        if float(np.hypot(*(fix.base_xyz[:2] - p_a))) > gate:
            continue
        if not _other_leds_clear(fix, idx, leds, p_a, gate + params.margin_m):
            continue
        passed.append((idx, fix))
    return passed[0] if len(passed) == 1 else None
