"""Settings of the scenario's ceiling-camera frames (:mod:`mapcal.synth.camera`).

Kept apart from the renderer so that ``mapcal synth --help`` reads the defaults
without loading OpenCV.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mapcal.errors import InputError

#: The thesis camera: full size, pixels; focal length, pixels; row time, seconds.
THESIS_SIZE = (2048, 1536)
THESIS_FOCAL_PX = 1450.0
THESIS_ROW_TIME_S = 2e-5
THESIS_DISTORTION = (-0.12, 0.05, 0.0005, -0.0003, 0.0)
#: Sub-folder of a synth output holding the camera files.
CAMERA_FOLDER = "camera"
#: More frames than this are refused (each is up to a few MB).
MAX_FRAMES = 5000


@dataclass(frozen=True)
class CameraFrameParams:
    """What :func:`write_camera_frames` renders.

    Attributes
    ----------
    width, height : int
        Crop of the thesis camera, pixels (16..2048 x 16..1536).
    rate_hz : float
        Frame rate cap, Hz (frames are taken at most this often, and only with a
        light in view); at most what the readout and the tilt samples allow.
    wobble_deg : float
        Amplitude of the robot's smooth roll and pitch, degrees.
    imu_sigma_deg : float
        IMU roll/pitch noise in ``tilt.csv``, degrees.
    bit_rate_hz : float
        OOK bit rate of every LED, Hz.
    led_diameter_m : float
        Diameter of every LED, metres.
    """

    width: int = 640
    height: int = 480
    rate_hz: float = 2.0
    wobble_deg: float = 2.0
    imu_sigma_deg: float = 0.1
    bit_rate_hz: float = 10_000.0
    led_diameter_m: float = 0.175

    def __post_init__(self) -> None:
        if not (16 <= self.width <= THESIS_SIZE[0] and 16 <= self.height <= THESIS_SIZE[1]):
            raise InputError(f"--frame-size {self.width}x{self.height}: a crop of the "
                             f"{THESIS_SIZE[0]}x{THESIS_SIZE[1]} thesis camera is needed, from "
                             "16x16 up to that size")
        readout = self.height * THESIS_ROW_TIME_S
        max_rate = 1.0 / (readout + 0.05)
        if not (math.isfinite(self.rate_hz) and 0.0 < self.rate_hz <= max_rate):
            raise InputError(f"--frame-rate {self.rate_hz:g}: must be > 0 and at most "
                             f"{max_rate:.1f} Hz at {self.height} rows (readout plus 0.05 s of "
                             "tilt samples per frame)")
        if not (0.0 <= self.wobble_deg <= 15.0 and 0.0 <= self.imu_sigma_deg <= 5.0):
            raise InputError("camera frames: wobble_deg must be in 0..15 and imu_sigma_deg in "
                             "0..5 degrees")
