"""Ground-truth ceiling-camera frames: rolling-shutter OOK LEDs seen by a tilted pinhole camera.

Every pixel's ray (through the lens distortion) is intersected with each LED's
plane, so the LED's image is the true perspective projection of its disk under
any tilt (not a drawn ellipse). Row ``r`` is exposed at ``t0 + r * row_time_s``
for ``exposure_rows`` row times: the LED's level in that row is its code's
on-fraction over the exposure, between the "off" level (above the background,
as a dimmed LED is) and the "on" level. The camera centre moves along the
robot's velocity from row to row (rolling-shutter skew). Occluders (disks and
straight edges in the image) hide parts of LEDs; the image border clips them.
Then a Gaussian blur (optics) and Gaussian noise (sensor).

:func:`render_frame` returns the image and, per LED, the truth: visible
fraction, visible rows, the robot base position at the time the LED's centre
row was exposed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from mapcal.atomic import atomic_write_bytes
from mapcal.vlp.camera import CameraModel, camera_yaml, rpy_matrix
from mapcal.vlp.leds import Led, leds_yaml


@dataclass(frozen=True)
class RenderSettings:
    """Photometry of rendered frames (8-bit gray levels).

    Attributes
    ----------
    background, off_level, on_level, occluder_level : float
        Ceiling, LED off, LED on, occluding object.
    noise_sigma : float
        Sensor noise, gray levels.
    blur_sigma : float
        Optical blur, pixels.
    exposure_rows : float
        Exposure time of a row, in row times.
    """

    background: float = 30.0
    off_level: float = 95.0
    on_level: float = 235.0
    occluder_level: float = 30.0
    noise_sigma: float = 2.5
    blur_sigma: float = 1.0
    exposure_rows: float = 1.0


@dataclass(frozen=True)
class Occluder:
    """Something between the camera and the ceiling, in frame pixels.

    ``kind="disk"``: ``params = (u, v, radius)``; ``kind="edge"``: ``params =
    (u, v, nx, ny)``, hiding the half-plane ``((u', v') - (u, v)) . (nx, ny) > 0``.
    """

    kind: str
    params: tuple[float, ...]

    def coverage(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Fraction of each pixel hidden (anti-aliased over one pixel)."""
        if self.kind == "disk":
            uc, vc, rad = self.params
            return np.clip(0.5 + rad - np.hypot(u - uc, v - vc), 0.0, 1.0)
        uc, vc, nx, ny = self.params
        n = math.hypot(nx, ny)
        return np.clip(0.5 + ((u - uc) * nx + (v - vc) * ny) / n, 0.0, 1.0)


@dataclass(frozen=True)
class RobotState:
    """Robot at the frame's row-0 time: base position (world, m), attitude (rad), velocity (m/s)."""

    xyz: np.ndarray
    rpy: tuple[float, float, float]
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))


@dataclass(frozen=True)
class LedTruth:
    """Truth for one LED in one frame.

    Attributes
    ----------
    led_id : str
    visible_fraction : float
        Visible share of the LED's image area (occluders and image border), 0..1.
    visible_rows : int
        Span of frame rows showing the visible part.
    t : float
        Exposure time of the LED centre's row, seconds.
    base_xyz : ndarray of shape (3,)
        Robot base at ``t``, world frame, metres.
    center_uv : ndarray of shape (2,)
        Projection of the LED centre, pixels.
    """

    led_id: str
    visible_fraction: float
    visible_rows: int
    t: float
    base_xyz: np.ndarray
    center_uv: np.ndarray


def _row_levels(led: Led, phase: float, t_rows: np.ndarray, row_time: float,
                s: RenderSettings) -> np.ndarray:
    """LED gray level per row: its code's on-fraction over each row's exposure."""
    bits = led.bits.astype(float)
    n = len(bits)
    k = np.linspace(0.0, 1.0, 9)[None, :] * s.exposure_rows * row_time
    pos = (t_rows[:, None] + k) * led.bit_rate_hz + phase * n
    on = bits[np.floor(pos).astype(np.int64) % n].mean(axis=1)
    return s.off_level + (s.on_level - s.off_level) * on


def render_frame(cam: CameraModel, leds: list[Led], t0: float, robot: RobotState,
                 rng: np.random.Generator, settings: RenderSettings = RenderSettings(),
                 occluders: tuple[Occluder, ...] = (),
                 phases: dict[str, float] | None = None) -> tuple[np.ndarray, list[LedTruth]]:
    """Render one ceiling-camera frame with its truth.

    Parameters
    ----------
    cam : CameraModel
    leds : list of Led
    t0 : float
        Exposure start of row 0, seconds.
    robot : RobotState
        Base pose at ``t0`` and velocity (constant over the frame).
    rng : numpy.random.Generator
        Sensor noise.
    settings : RenderSettings
    occluders : tuple of Occluder
    phases : dict, optional
        Per LED id, the code phase at t = 0 as a fraction of the period (default 0).

    Returns
    -------
    image : ndarray of shape (height, width), uint8
    truth : list of LedTruth
        One per LED whose image touches the frame (visible or not).
    """
    s = settings
    h, w = cam.height, cam.width
    canvas = np.full((h, w), s.background, dtype=np.float32)
    R_wb = rpy_matrix(*robot.rpy)
    R_wc = R_wb @ cam.mount_R
    c0 = robot.xyz + R_wb @ cam.mount_xyz
    pad = int(math.ceil(3 * s.blur_sigma)) + 3
    truths: list[LedTruth] = []
    ang = np.linspace(0, 2 * np.pi, 72, endpoint=False)
    for led in leds:
        rad = 0.5 * led.diameter_m
        ring = led.world + rad * np.column_stack([np.cos(ang), np.sin(ang), np.zeros_like(ang)])
        pc = (ring - c0) @ R_wc
        if np.any(pc[:, 2] <= 0.05):
            continue
        uvb = cam.project(pc)
        u0, v0 = np.floor(uvb.min(axis=0)).astype(int) - pad
        u1, v1 = np.ceil(uvb.max(axis=0)).astype(int) + pad
        if u1 < 0 or v1 < 0 or u0 >= w or v0 >= h or (u1 - u0) * (v1 - v0) > 4e6:
            continue
        uu, vv = np.meshgrid(np.arange(u0, u1 + 1, dtype=float), np.arange(v0, v1 + 1, dtype=float))
        xn = cam.undistort(np.column_stack([uu.ravel(), vv.ravel()]))
        d = np.column_stack([xn, np.ones(len(xn))]) @ R_wc.T
        cz = c0[None, :] + vv.ravel()[:, None] * cam.row_time_s * robot.velocity[None, :]
        with np.errstate(divide="ignore", invalid="ignore"):
            sd = (led.world[2] - cz[:, 2]) / d[:, 2]
            hit = cz[:, :2] + sd[:, None] * d[:, :2]
            dist = np.hypot(hit[:, 0] - led.world[0], hit[:, 1] - led.world[1])
            nd2 = (d ** 2).sum(axis=1)
            fp = sd * nd2 / (cam.focal_px * d[:, 2])
            cov = np.clip(0.5 + (rad - dist) / fp, 0.0, 1.0)
        cov = np.where((d[:, 2] > 0) & np.isfinite(cov), cov, 0.0).reshape(uu.shape)
        hidden = np.zeros_like(cov)
        for occ in occluders:
            hidden = 1.0 - (1.0 - hidden) * (1.0 - occ.coverage(uu, vv))
        inside = (uu >= 0) & (uu <= w - 1) & (vv >= 0) & (vv <= h - 1)
        seen = cov * (1.0 - hidden) * inside
        t_rows = t0 + np.arange(v0, v1 + 1) * cam.row_time_s
        phase = (phases or {}).get(led.id, 0.0)
        level = _row_levels(led, phase, t_rows, cam.row_time_s, s)[:, None]
        cu = cam.project(((led.world - c0) @ R_wc)[None, :])[0]
        t_c = t0 + cu[1] * cam.row_time_s
        rows = np.flatnonzero((seen > 0.5).any(axis=1))
        truths.append(LedTruth(led.id, float(seen.sum() / max(cov.sum(), 1e-9)),
                               int(rows[-1] - rows[0] + 1) if len(rows) else 0, float(t_c),
                               robot.xyz + robot.velocity * (t_c - t0), cu))
        a0, a1, b0, b1 = max(v0, 0), min(v1, h - 1) + 1, max(u0, 0), min(u1, w - 1) + 1
        if a0 >= a1 or b0 >= b1:
            continue
        sl = (slice(a0 - v0, a1 - v0), slice(b0 - u0, b1 - u0))
        region = canvas[a0:a1, b0:b1]
        base = region + (hidden[sl] * (s.occluder_level - s.background)).astype(np.float32)
        canvas[a0:a1, b0:b1] = base + (cov[sl] * (1.0 - hidden[sl])
                                       * (level[sl[0]] - s.background)).astype(np.float32)
    for occ in occluders:  # occluders also darken/lighten the ceiling away from LEDs
        if s.occluder_level != s.background:
            _paint_occluder(canvas, occ, s)
    if s.blur_sigma > 0:
        canvas = np.asarray(cv2.GaussianBlur(canvas, (0, 0), s.blur_sigma), dtype=np.float32)
    if s.noise_sigma > 0:
        canvas += rng.standard_normal(canvas.shape, dtype=np.float32) * np.float32(s.noise_sigma)
    return np.clip(np.rint(canvas), 0, 255).astype(np.uint8), truths


def _paint_occluder(canvas: np.ndarray, occ: Occluder, s: RenderSettings) -> None:
    """Occluder level on the ceiling where no LED was drawn (whole frame, vectorised)."""
    h, w = canvas.shape
    vv, uu = np.mgrid[0:h, 0:w].astype(np.float32)
    cov = occ.coverage(uu, vv).astype(np.float32)
    ceiling = np.abs(canvas - s.background) < 1e-3
    canvas[ceiling] += (cov * (s.occluder_level - s.background))[ceiling]


def frame_name(t: float) -> str:
    """File name of a frame captured (row 0) at ``t`` seconds: ``<t>.png`` with 6 decimals."""
    return f"{t:.6f}.png"


@dataclass(frozen=True)
class View:
    """One frame to render: row-0 time, robot state, occluders."""

    t0: float
    robot: RobotState
    occluders: tuple[Occluder, ...] = ()


TRUTH_HEADER = "frame_t,landmark_id,t,x,y,z,visible_fraction,visible_rows"


def render_dataset(folder: str | Path, cam: CameraModel, leds: list[Led], views: list[View],
                   *, seed: int = 0, settings: RenderSettings = RenderSettings(),
                   tilt_sigma: float = 0.0) -> list[tuple[View, list[LedTruth]]]:
    """Write what a user of ``mapcal vlp`` has, plus the truth, into an existing folder.

    Files: ``frames/<t>.png``, ``camera.yaml``, ``leds.yaml``, ``tilt.csv`` (the
    robot's attitude at ``t0 - 0.02`` and at the frame's end ``+ 0.02`` s, with
    N(0, ``tilt_sigma``) noise on roll and pitch as an IMU would add) and
    ``truth.csv`` (:data:`TRUTH_HEADER`: per frame and LED touching it, the
    exposure time of the LED's centre row, the true base position there, the
    visible fraction and rows).

    Parameters
    ----------
    folder : path-like
        Existing folder (use inside :func:`mapcal.atomic.atomic_output_dir`).
    cam, leds, views
        What to render; view times must be at least one frame time + 0.05 s apart.
    seed : int
        Noise and LED code phases.
    settings : RenderSettings
    tilt_sigma : float
        IMU roll/pitch noise, radians.

    Returns
    -------
    list of (View, list of LedTruth)
    """
    out = Path(folder)
    (out / "frames").mkdir(exist_ok=True)
    rng = np.random.default_rng(seed)
    phases = {led.id: float(rng.uniform()) for led in leds}
    span = cam.height * cam.row_time_s
    truth_rows, tilt_rows, result = [TRUTH_HEADER], ["t,roll,pitch,yaw"], []
    for view in sorted(views, key=lambda v: v.t0):
        img, truth = render_frame(cam, leds, view.t0, view.robot, rng, settings, view.occluders,
                                  phases)
        ok, png = cv2.imencode(".png", img, [cv2.IMWRITE_PNG_COMPRESSION, 1])
        if not ok:  # pragma: no cover - cv2 cannot fail on a uint8 gray image
            raise OSError("PNG encoding failed")
        atomic_write_bytes(out / "frames" / frame_name(view.t0), png.tobytes())
        r, p, y = view.robot.rpy
        for t in (view.t0 - 0.02, view.t0 + span + 0.02):
            nr, npi = rng.normal(0.0, tilt_sigma, 2) if tilt_sigma > 0 else (0.0, 0.0)
            tilt_rows.append(f"{t:.6f},{r + nr:.7f},{p + npi:.7f},{y:.7f}")
        for tr in truth:
            x, yy, z = (float(v) for v in tr.base_xyz)
            truth_rows.append(f"{view.t0:.6f},{tr.led_id},{tr.t:.6f},{x:.5f},{yy:.5f},{z:.5f},"
                              f"{tr.visible_fraction:.4f},{tr.visible_rows}")
        result.append((view, truth))
    atomic_write_bytes(out / "camera.yaml", camera_yaml(cam).encode("ascii"))
    atomic_write_bytes(out / "leds.yaml", leds_yaml(leds).encode("utf-8"))
    atomic_write_bytes(out / "tilt.csv", ("\n".join(tilt_rows) + "\n").encode("ascii"))
    atomic_write_bytes(out / "truth.csv", ("\n".join(truth_rows) + "\n").encode("ascii"))
    return result
