"""A small rolling-shutter camera and LED set for fast VLP tests (320 x 240 pixels)."""

from __future__ import annotations

import math

import numpy as np

from mapcal.vlp.camera import CameraModel
from mapcal.vlp.leds import Led, distinct_codes
from mapcal.vlp.render import Occluder, RobotState, View

ROW_TIME = 4e-5      # [s] 240 rows in 9.6 ms
BIT_RATE = 10_000.0  # [Hz] 2.5 rows per bit, an 8-bit code spans 20 rows


def small_camera(mount_rpy: tuple[float, float, float] = (0.0, 0.0, math.pi / 2)) -> CameraModel:
    """320 x 240, f = 600 px (narrow lens), mild barrel distortion, default mount."""
    K = np.array([[600.0, 0.0, 159.5], [0.0, 600.0, 119.5], [0.0, 0.0, 1.0]])
    return CameraModel(320, 240, K, "plumb_bob", np.array([-0.08, 0.02, 0.0003, -0.0002, 0.0]),
                       ROW_TIME, np.array([0.0, 0.0, 0.2]), mount_rpy)


def small_leds(n: int = 3) -> list[Led]:
    """``n`` LEDs of 0.175 m at 2.70..2.85 m, 2 m apart along x (one in view at a time)."""
    codes = distinct_codes(n)
    return [Led(str(i + 1), np.array([2.0 * i, 0.0, 2.70 + 0.05 * (i % 4)]), 0.175, codes[i],
                BIT_RATE) for i in range(n)]


def views_under(leds: list[Led], rng: np.random.Generator, n: int, *, tilt_deg: float = 3.0,
                t_start: float = 1000.0, occluders: tuple[Occluder, ...] = ()) -> list[View]:
    """``n`` views of a robot standing within 0.15 m of a random LED, random yaw and tilt."""
    views = []
    for k in range(n):
        led = leds[int(rng.integers(len(leds)))]
        xy = led.world[:2] + rng.uniform(-0.15, 0.15, 2)
        rpy = (math.radians(rng.uniform(-tilt_deg, tilt_deg)),
               math.radians(rng.uniform(-tilt_deg, tilt_deg)), float(rng.uniform(-math.pi, math.pi)))
        views.append(View(t_start + 0.2 * k, RobotState(np.array([xy[0], xy[1], 0.0]), rpy,
                                                        np.array([0.1, 0.0, 0.0])), occluders))
    return views
