"""Options and printing shared by the command modules (``calibrate`` and ``demo``).

Command modules import this helper module, never each other.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path

from mapcal.calibrate import (
    METHODS,
    MODEL_CHOICES,
    WARPS,
    Calibration,
    CalibrationOptions,
)

TIME_OFFSET_HELP = ("VLP clock minus SLAM clock, seconds; subtracted from VLP times "
                    "(a VLP clock 2 s ahead needs --time-offset 2). Default 0")


def _float(name: str) -> Callable[[str], float]:
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} expects a number, got {text!r}") from None
        return value
    return parse


def add_calibration_arguments(p: argparse.ArgumentParser, *,
                              time_offset_help: str = TIME_OFFSET_HELP) -> None:
    """The calibration options shared by ``calibrate`` (and ``demo``)."""
    p.add_argument("--method", choices=METHODS, default="lsq",
                   help="thesis (chapter-5 pairwise method), lsq (least squares, default) or "
                        "ransac (robust, needs >= 4 landmarks)")
    p.add_argument("--model", choices=MODEL_CHOICES, default="auto",
                   help="similarity (rotation, one scale), axis-scale (a scale per plan axis) or "
                        "auto (default: axis-scale when >= 3 well-spread landmarks support it)")
    p.add_argument("--warp", choices=WARPS, default="thesis",
                   help="map warping: thesis (forward mapping, default) or fast (cv2.warpAffine)")
    p.add_argument("--max-dt", type=_float("--max-dt"), default=0.1, metavar="S",
                   help="pair a VLP observation only when SLAM poses lie within S seconds on both "
                        "sides (default 0.1)")
    p.add_argument("--time-offset", type=_float("--time-offset"), default=0.0, metavar="S",
                   help=time_offset_help)
    p.add_argument("--resolution", type=_float("--resolution"), default=None, metavar="M",
                   help="metres per pixel of the calibrated map (default: the sensor map's)")
    p.add_argument("--no-map-aspect", dest="map_aspect", action="store_false",
                   help="with 2 landmarks and --model auto, keep a similarity instead of fitting "
                        "the plan's aspect ratio to the sensor map's walls")


def options_from_args(args: argparse.Namespace) -> CalibrationOptions:
    """CalibrationOptions from parsed arguments (validated there)."""
    return CalibrationOptions(method=args.method, model=args.model, warp=args.warp,
                              max_dt=args.max_dt, time_offset=args.time_offset,
                              resolution=args.resolution, map_aspect=args.map_aspect)


def print_summary(cal: Calibration, out: Path, notes: list[str]) -> None:
    """The few lines ``calibrate`` prints on success."""
    print(f"calibrated with {cal.method} / {cal.model} ({cal.model_reason})")
    print(f"  {len(cal.keypoints)} landmarks, RMS residual {cal.rms_residual_m:.3f} m; "
          f"sensor rotation {cal.sensor_rotation_deg:.1f} deg; plan scale "
          f"{cal.layout_scale[0]:.3f} x {cal.layout_scale[1]:.3f}")
    for w in cal.warnings:
        print(f"  warning: {w}")
    for n in notes:
        print(f"  label: {n}")
    print(f"wrote {out}/: calibration.yaml, calibrated_map.yaml/.pgm, aligned_sensor_map.pgm, "
          "overlay.png, labels.yaml, report.md")
