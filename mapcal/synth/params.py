"""Generator options of a synthetic scenario, validated in one place."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from mapcal.errors import InputError

LAYOUT_KINDS = ("blueprint", "floormap")


@dataclass(frozen=True)
class SynthParams:
    """Everything that decides a scenario; the same values always give the same files.

    Attributes
    ----------
    seed : int
        Random seed (numpy ``default_rng``).
    width, height : float
        Outer size of the building, metres (world x and y).
    landmarks : int
        Number of VLP lights (IDs 1..N), >= 1.
    layout_kind : {"blueprint", "floormap"}
        Accurate plan (per-axis scale error < 1 %) or rough floor map (3-15 %,
        moved / missing furniture, blurred lines).
    resolution : float
        Sensor (SLAM) map resolution, m/cell (gmapping ``delta``).
    plan_resolution : float
        Nominal m/px of the floor plan as drawn (written as ``nominal_resolution``).
    truth_resolution : float
        Raster resolution of the world used for ray casting, m/cell.
    light_height : float
        Ceiling height of the lights (z), metres.
    view_radius : float
        Horizontal distance from a light within which the camera decodes it, metres.
    vlp_sigma : float
        VLP position noise (std. dev. per axis), metres.
    vlp_rate, slam_rate, scan_rate : float
        Sample rates of the VLP stream, the SLAM pose stream and the mapped scans, Hz.
        The TurtleBot3's LDS turns at 5 Hz; ``scan_rate`` 2.5 maps every other scan,
        as gmapping does with ``throttle_scans: 2`` (half the ray casting, the same map).
    lidar_beams : int
        Beams per 360 degree scan.
    range_min, range_max, range_sigma : float
        Lidar limits and range noise, metres (TurtleBot3 LDS: 0.12, 3.5, ~0.01).
    drift_amplitude : float
        Bound of the SLAM estimate's position drift against the truth, metres.
    time_offset : float or None
        VLP clock minus SLAM clock, seconds; None: drawn from the seed (±0.2 s).
    """

    seed: int = 0
    width: float = 20.0
    height: float = 15.0
    landmarks: int = 3
    layout_kind: str = "floormap"
    resolution: float = 0.05
    plan_resolution: float = 0.03
    truth_resolution: float = 0.02
    light_height: float = 2.7
    view_radius: float = 0.6
    vlp_sigma: float = 0.03
    vlp_rate: float = 10.0
    slam_rate: float = 20.0
    scan_rate: float = 2.5
    lidar_beams: int = 360
    range_min: float = 0.12
    range_max: float = 3.5
    range_sigma: float = 0.01
    drift_amplitude: float = 0.03
    time_offset: float | None = None

    def __post_init__(self) -> None:
        _positive("--width", self.width, minimum=8.0, maximum=200.0)
        _positive("--height", self.height, minimum=6.0, maximum=200.0)
        _positive("--resolution", self.resolution, maximum=0.5)
        _positive("--plan-resolution", self.plan_resolution, maximum=0.5)
        _positive("truth_resolution", self.truth_resolution, maximum=0.05)
        if not isinstance(self.landmarks, int) or not 1 <= self.landmarks <= 50:
            raise InputError(f"--landmarks must be an integer from 1 to 50, got {self.landmarks!r}")
        if self.layout_kind not in LAYOUT_KINDS:
            raise InputError(f"--layout-kind must be one of {', '.join(LAYOUT_KINDS)}, "
                             f"got {self.layout_kind!r}")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise InputError(f"--seed must be a non-negative integer, got {self.seed!r}")
        if self.width * self.height / self.truth_resolution ** 2 > 60_000_000:
            raise InputError(f"--width {self.width} x --height {self.height} m is too large for "
                             f"the truth raster at {self.truth_resolution} m; use a smaller building")
        if self.width * self.height / self.plan_resolution ** 2 > MAX_PLAN_PIXELS:
            raise InputError(f"--plan-resolution {self.plan_resolution:g} m/px gives a floor plan "
                             f"of {self.width * self.height / self.plan_resolution ** 2:.3g} pixels "
                             f"for a {self.width:g} x {self.height:g} m building, more than "
                             f"{MAX_PLAN_PIXELS:,}; use a coarser --plan-resolution")
        if self.width * self.height / self.resolution ** 2 > 50_000_000:
            raise InputError(f"--resolution {self.resolution} m gives more than 50 million cells "
                             f"for a {self.width} x {self.height} m building; use a coarser resolution")
        for name in ("light_height", "view_radius", "vlp_sigma", "vlp_rate", "slam_rate",
                     "scan_rate", "range_min", "range_max", "range_sigma", "drift_amplitude"):
            _positive(name, getattr(self, name), allow_zero=name in ("vlp_sigma", "range_sigma",
                                                                      "drift_amplitude"))
        if self.time_offset is not None and not (isinstance(self.time_offset, (int, float))
                                                 and math.isfinite(self.time_offset)
                                                 and abs(self.time_offset) <= 60):
            raise InputError(f"--time-offset must be a number of seconds within ±60, got "
                             f"{self.time_offset!r}")
        if self.range_min >= self.range_max:
            raise InputError(f"range_min {self.range_min} m must be below range_max {self.range_max} m")
        if not isinstance(self.lidar_beams, int) or not 8 <= self.lidar_beams <= 2000:
            raise InputError(f"lidar_beams must be an integer from 8 to 2000, got {self.lidar_beams!r}")

    def as_dict(self) -> dict[str, Any]:
        """The parameters as a plain dict (for ``ground_truth.yaml``; ``time_offset`` only when set)."""
        out = asdict(self)
        if out["time_offset"] is None:      # drawn from the seed: the files stay as before
            del out["time_offset"]
        return out


#: Largest floor plan synth renders, pixels (16 M: rendering takes about 25 bytes per pixel).
MAX_PLAN_PIXELS = 16_000_000


def _positive(name: str, value: Any, *, minimum: float = 0.0, maximum: float = math.inf,
              allow_zero: bool = False) -> None:
    """Raise :class:`InputError` unless ``value`` is a finite number in range."""
    ok = isinstance(value, (int, float)) and math.isfinite(value)
    if ok:
        ok = value >= 0 if allow_zero else value > 0
    if not ok:
        rule = ">= 0" if allow_zero else "> 0"
        raise InputError(f"{name} must be a finite number {rule}, got {value!r}")
    if not minimum <= value <= maximum:
        raise InputError(f"{name} must lie between {minimum:g} and {maximum:g}, got {value!r}")
