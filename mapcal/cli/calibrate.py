"""``mapcal calibrate``: floor plan + sensor map + VLP/SLAM streams -> calibrated map, labels, report.

Reads the inputs, runs :func:`mapcal.calibrate.calibrate`, carries the
layout's labels into the map frame (``mapcal.semantic.labels``) and writes every
output into ``--out`` atomically: on any error nothing is written.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mapcal.atomic import atomic_output_dir, check_output_dir
from mapcal.calibrate import (METHODS, MODEL_CHOICES, WARPS, Calibration, CalibrationOptions,
                              calibrate)
from mapcal.errors import InputError
from mapcal.gridmap import load_map
from mapcal.keypoints import read_slam_poses, read_vlp_csv
from mapcal.layout import Layout, load_layout
from mapcal.plots import write_overlay
from mapcal.report import write_calibration_yaml, write_maps, write_report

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


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``calibrate`` sub-command."""
    p = subparsers.add_parser(
        "calibrate", help="calibrate a floor plan against a SLAM map with VLP landmarks",
        description="Calibrate a floor plan (layout.yaml) against a SLAM sensor map using VLP "
                    "observations and SLAM poses recorded at the same time. Writes "
                    "calibration.yaml, calibrated_map.yaml/.pgm, aligned_sensor_map.pgm, "
                    "overlay.png, labels.yaml and report.md into --out.")
    p.add_argument("--layout", required=True, metavar="L.yaml", help="floor plan (layout.yaml)")
    p.add_argument("--sensor-map", required=True, metavar="S.yaml", help="SLAM map (map_server YAML)")
    p.add_argument("--vlp", required=True, metavar="V.csv", help="VLP observations: t,landmark_id,x,y")
    p.add_argument("--slam", required=True, metavar="P.tum",
                   help="SLAM poses: TUM (t tx ty tz qx qy qz qw) or CSV t,x,y,yaw")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (must be empty or new)")
    p.add_argument("--force", action="store_true", help="replace a non-empty --out folder")
    add_calibration_arguments(p)
    p.set_defaults(func=run)


class Progress:
    """Prints a step on stderr when it took more than ``min_seconds``."""

    def __init__(self, stream: Any = None, min_seconds: float = 1.0) -> None:
        self._stream = stream if stream is not None else sys.stderr
        self._min = min_seconds
        self._name: str | None = None
        self._start = 0.0

    def __call__(self, name: str | None) -> None:
        now = time.perf_counter()
        if self._name is not None and now - self._start > self._min:
            print(f"mapcal: {self._name}: {now - self._start:.1f} s", file=self._stream, flush=True)
        self._name, self._start = name, now


def options_from_args(args: argparse.Namespace) -> CalibrationOptions:
    """CalibrationOptions from parsed arguments (validated there)."""
    return CalibrationOptions(method=args.method, model=args.model, warp=args.warp,
                              max_dt=args.max_dt, time_offset=args.time_offset,
                              resolution=args.resolution, map_aspect=args.map_aspect)


@dataclass(frozen=True)
class CalibrationRun:
    """What ``calibrate`` computed, before anything is written.

    Attributes
    ----------
    calibration : Calibration
    layout : Layout
        The floor plan that was read (landmark marks, labels).
    labels : list of mapcal.semantic.labels.Label
        The layout's labels as map-frame poses (moved off obstacles).
    label_notes : list of str
        Which labels were moved, and how far.
    inputs : dict
        Input paths and options, for the report.
    """

    calibration: Calibration
    layout: Layout
    labels: list
    label_notes: list[str]
    inputs: dict[str, str]


def run_calibration(layout_path: Path, sensor_path: Path, vlp_path: Path, slam_path: Path,
                    options: CalibrationOptions, *,
                    progress: Progress | None = None) -> CalibrationRun:
    """Read the inputs, calibrate and carry the layout's labels into the map frame."""
    from mapcal.nav.costmap import InflationParams
    from mapcal.semantic.labels import labels_to_map, snap_to_free

    step = progress or Progress(min_seconds=float("inf"))
    step("reading inputs")
    layout = load_layout(layout_path)
    sensor = load_map(sensor_path)
    vlp = read_vlp_csv(vlp_path)
    slam = read_slam_poses(slam_path)
    cal = calibrate(layout, sensor, vlp, slam, options, progress=step)
    step("carrying labels to the map frame")
    labels = labels_to_map(layout.labels, cal.layout_to_map)
    notes: list[str] = []
    if labels and cal.calibrated_map is not None:
        # the same clearance navigate/export/route use: the default robot's inscribed radius,
        # so a label the calibration places is a cell the planner can stand on
        labels, notes = snap_to_free(labels, cal.calibrated_map,
                                     InflationParams().inscribed_radius)
    step(None)
    inputs = {"layout": str(layout_path), "sensor map": str(sensor_path), "VLP": str(vlp_path),
              "SLAM": str(slam_path), "options": _describe(options)}
    return CalibrationRun(cal, layout, labels, notes, inputs)


def write_calibration_files(result: CalibrationRun, folder: Path) -> None:
    """Write calibration.yaml, the maps, labels.yaml, overlay.png and report.md into ``folder``."""
    from mapcal.semantic.labels import save_labels

    cal, labels = result.calibration, result.labels
    write_calibration_yaml(cal, folder)
    write_maps(cal, folder)
    save_labels(labels, folder / "labels.yaml")
    write_overlay(cal, folder, [(lab.id, lab.x, lab.y) for lab in labels])
    write_report(cal, folder, inputs=result.inputs, label_notes=result.label_notes,
                 n_labels=len(labels))


def check_inputs_and_out(out: Path, force: bool, inputs: dict[str, Path]) -> None:
    """Refuse an --out that cannot be used or that is one of ``inputs`` (name as shown -> path)."""
    check_output_dir(out, force)
    for name, path in inputs.items():
        if Path(path).resolve() == Path(out).resolve():
            raise InputError(f"{name} {path} is the --out folder; choose another --out")


def calibrate_to_folder(layout_path: Path, sensor_path: Path, vlp_path: Path, slam_path: Path,
                        out: Path, options: CalibrationOptions, *, force: bool = False,
                        progress: Progress | None = None) -> tuple[Calibration, list[str]]:
    """Read the inputs, calibrate and write every output into ``out`` atomically.

    Returns the calibration and the label notes (moved labels).
    """
    check_inputs_and_out(out, force, {"--layout": layout_path, "--sensor-map": sensor_path,
                                      "--vlp": vlp_path, "--slam": slam_path})
    result = run_calibration(layout_path, sensor_path, vlp_path, slam_path, options,
                             progress=progress)
    with atomic_output_dir(out, force=force) as tmp:
        write_calibration_files(result, tmp)
    return result.calibration, result.label_notes


def _describe(o: CalibrationOptions) -> str:
    res = "sensor map's" if o.resolution is None else f"{o.resolution:g} m/px"
    return (f"--method {o.method} --model {o.model} --warp {o.warp} --max-dt {o.max_dt:g} "
            f"--time-offset {o.time_offset:g} (resolution: {res})")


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


def run(args: argparse.Namespace) -> int:
    """Run ``mapcal calibrate``."""
    out = Path(args.out)
    cal, notes = calibrate_to_folder(Path(args.layout), Path(args.sensor_map), Path(args.vlp),
                                     Path(args.slam), out, options_from_args(args),
                                     force=args.force, progress=Progress())
    print_summary(cal, out, notes)
    return 0
