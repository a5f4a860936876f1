"""Ceiling-camera frames of a scenario's lights along its robot tour (``mapcal synth --camera-frames``).

What a user of ``mapcal vlp`` has (DESIGN.md 4.10), rendered by
:func:`mapcal.vlp.render.render_dataset` for the scenario's tour: ``camera.yaml``,
``leds.yaml`` (one LED per light, ids 1..L as in ``layout.yaml``), ``tilt.csv``,
``frames/<t>.png`` and the per-frame truth ``truth.csv``.

The camera is the thesis's (2048 x 1536, f = 1450 px, plumb_bob distortion, a
row time of 20 us) cut to a centred crop of ``width x height`` pixels: the same
optics and stripes (10 kHz codes: 5 rows per bit, 40 rows per 8-bit period; a
0.175 m LED at 2.7 m spans ~100 rows), fewer pixels. The default crop, 640 x
480, sees about +-0.55 m x +-0.4 m of ceiling around the robot (a PNG frame is
~0.17 MB; the full 2048 x 1536 frame is ~1.7 MB).

Frames are taken every ``1 / rate_hz`` seconds of the tour, and only where some
LED's centre projects into the image (a frame without a light in view tells
``mapcal vlp`` nothing), with a smooth roll/pitch wobble of the robot (up to
``wobble_deg``) that ``tilt.csv`` reports with N(0, ``imu_sigma_deg``) IMU noise.
Frame times are on the scenario's VLP clock (as ``vlp.csv``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mapcal.errors import InputError
from mapcal.synth.camera_params import (
    CAMERA_FOLDER,
    MAX_FRAMES,
    THESIS_DISTORTION,
    THESIS_FOCAL_PX,
    THESIS_ROW_TIME_S,
    CameraFrameParams,
)
from mapcal.synth.scenario import Scenario
from mapcal.vlp.camera import CameraModel, rpy_matrix
from mapcal.vlp.leds import Led, distinct_codes
from mapcal.vlp.render import RobotState, View, render_dataset


@dataclass(frozen=True)
class CameraFrames:
    """What :func:`write_camera_frames` wrote.

    Attributes
    ----------
    folder : Path
        The camera folder (camera.yaml, leds.yaml, tilt.csv, truth.csv, frames/).
    n_frames : int
    frame_bytes : int
        Total size of the PNG frames, bytes.
    leds_in_view : int
        (frame, LED) pairs whose LED centre projects into the frame.
    """

    folder: Path
    n_frames: int
    frame_bytes: int
    leds_in_view: int


def synth_camera(width: int = 640, height: int = 480) -> CameraModel:
    """The thesis camera cut to a centred ``width x height`` crop (module docstring).

    The crop keeps the focal length, the distortion (it acts on normalised
    coordinates) and the row time; the principal point moves to the crop's centre.
    """
    K = np.array([[THESIS_FOCAL_PX, 0.0, (width - 1) / 2.0],
                  [0.0, THESIS_FOCAL_PX, (height - 1) / 2.0], [0.0, 0.0, 1.0]])
    return CameraModel(width, height, K, "plumb_bob", np.array(THESIS_DISTORTION),
                       THESIS_ROW_TIME_S)


def scenario_leds(sc: Scenario, params: CameraFrameParams | None = None) -> list[Led]:
    """One LED per light of ``sc`` (ids 1..L, as the layout's landmarks), distinct 8-bit codes."""
    params = params or CameraFrameParams()
    z = sc.params.light_height
    codes = distinct_codes(len(sc.lights))
    return [Led(str(i + 1), np.array([x, y, z]), params.led_diameter_m, codes[i],
                params.bit_rate_hz) for i, (x, y) in enumerate(sc.lights)]


def _leds_in_view(cam: CameraModel, leds: list[Led], xy: np.ndarray, rpy: np.ndarray) -> np.ndarray:
    """Count (N,) of LED centres projecting into the image for base poses ``xy``, ``rpy`` (N, 3)."""
    R_wb = rpy_matrix(rpy[:, 0], rpy[:, 1], rpy[:, 2])                       # (N, 3, 3)
    R_wc = R_wb @ cam.mount_R
    centre = np.column_stack([xy, np.zeros(len(xy))]) + R_wb @ cam.mount_xyz   # (N, 3)
    count = np.zeros(len(xy), dtype=int)
    for led in leds:
        pc = np.einsum("nji,nj->ni", R_wc, led.world[None, :] - centre)         # optical frame
        ahead = pc[:, 2] > 0.1
        uv = np.full((len(xy), 2), -1.0)
        if ahead.any():
            uv[ahead] = cam.project(pc[ahead])
        count += (ahead & (uv[:, 0] >= 0) & (uv[:, 0] <= cam.width - 1)
                  & (uv[:, 1] >= 0) & (uv[:, 1] <= cam.height - 1))
    return count


def tour_views(sc: Scenario, cam: CameraModel, leds: list[Led],
               params: CameraFrameParams | None = None) -> tuple[list[View], int]:
    """Views along ``sc``'s tour at ``params.rate_hz`` where a light is in view; (views, LEDs in view).

    Row-0 times are on the VLP clock (``slam_clock_t0 + time_offset`` + tour time).
    """
    params = params or CameraFrameParams()
    rng = np.random.default_rng([sc.params.seed, 4_10])
    w1, w2 = rng.uniform(0.3, 0.8, 2)
    amp = math.radians(params.wobble_deg)
    inst = np.arange(0.0, sc.truth_traj.duration, 1.0 / params.rate_hz)
    pose = sc.truth_traj.at(inst)
    rpy = np.column_stack([amp * np.sin(w1 * inst), amp * np.sin(w2 * inst + 1.0), pose[:, 2]])
    in_view = _leds_in_view(cam, leds, pose[:, :2], rpy)
    keep = in_view > 0
    if int(keep.sum()) > MAX_FRAMES:
        raise InputError(f"camera frames: {int(keep.sum())} frames would show a light, more than "
                         f"{MAX_FRAMES}; lower --frame-rate")
    ahead = sc.truth_traj.at(inst[keep] + 0.05)[:, :2]
    behind = sc.truth_traj.at(inst[keep] - 0.05)[:, :2]
    vel = (ahead - behind) / 0.1
    t0 = float(sc.truth["slam_clock_t0"]) + float(sc.truth["time_offset"])
    views = [View(t0 + float(ti), RobotState(np.array([p[0], p[1], 0.0]), (float(r[0]), float(r[1]),
                                                                            float(r[2])),
                                             np.array([v[0], v[1], 0.0])))
             for ti, p, r, v in zip(inst[keep], pose[keep], rpy[keep], vel, strict=True)]
    return views, int(in_view.sum())


def write_camera_frames(sc: Scenario, folder: str | Path,
                        params: CameraFrameParams | None = None) -> CameraFrames:
    """Render ``sc``'s ceiling-camera frames into ``folder/camera/`` (module docstring).

    Parameters
    ----------
    sc : Scenario
    folder : path-like
        The scenario's (temporary) output folder; ``camera/`` is created in it.
    params : CameraFrameParams, optional
        Default :class:`~mapcal.synth.camera_params.CameraFrameParams` ().

    Returns
    -------
    CameraFrames
    """
    params = params or CameraFrameParams()
    cam = synth_camera(params.width, params.height)
    leds = scenario_leds(sc, params)
    views, in_view = tour_views(sc, cam, leds, params)
    out = Path(folder) / CAMERA_FOLDER
    out.mkdir(exist_ok=True)
    render_dataset(out, cam, leds, views, seed=sc.params.seed,
                   tilt_sigma=math.radians(params.imu_sigma_deg))
    size = sum(p.stat().st_size for p in (out / "frames").glob("*.png"))
    return CameraFrames(out, len(views), size, in_view)
