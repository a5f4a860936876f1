"""Calibrate a floor plan against a sensor map: read the inputs, fit, carry labels, write outputs.

:func:`calibrate_to_folder` is the whole ``mapcal calibrate`` job;
:func:`run_calibration` and :func:`write_calibration_files` are its two halves
(compute, then write), which ``mapcal demo`` uses to add a route to the same
folder.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from mapcal.atomic import OutputTarget, atomic_output_dir, prepare_output, with_images
from mapcal.bags.streams import BagStreamOptions, landmark_positions, read_bag_streams
from mapcal.calibrate import Calibration, CalibrationOptions, calibrate
from mapcal.errors import InputError
from mapcal.gridmap import load_map
from mapcal.keypoints import read_slam_poses, read_vlp_csv
from mapcal.layout import Layout, load_layout
from mapcal.plots import write_overlay
from mapcal.progress import ProgressFn, report
from mapcal.report import write_calibration_yaml, write_maps, write_report
from mapcal.semantic.labels import Label


class Progress:
    """Calibration's named steps as :mod:`mapcal.progress` calls (``progress(step, None)``).

    ``Progress(cli_progress_callback)`` shows each step on a terminal (the CLI
    passes :func:`mapcal.progress.cli_progress`'s callback, None off a
    terminal); ``Progress()`` is silent. Calling it with None ends the last step.
    """

    def __init__(self, progress: ProgressFn | None = None) -> None:
        self._progress = progress

    def __call__(self, name: str | None) -> None:
        if name is not None:
            report(self._progress, name, None)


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
    labels: list[Label]
    label_notes: list[str]
    inputs: dict[str, str]


def run_calibration(layout_path: Path, sensor_path: Path, vlp_path: Path | None,
                    slam_path: Path | None, options: CalibrationOptions, *,
                    progress: Progress | None = None, bag: Path | None = None,
                    bag_options: BagStreamOptions | None = None,
                    max_pixels: int | None = None) -> CalibrationRun:
    """Read the inputs, calibrate and carry the layout's labels into the map frame.

    ``bag`` supplies whichever of the VLP / SLAM streams has no file
    (``vlp_path`` / ``slam_path`` None), read with ``bag_options`` (DESIGN 4.8).
    ``max_pixels`` limits the plan and sensor-map images (default
    :func:`mapcal.imageio.default_max_pixels`).
    """
    from mapcal.nav.costmap import InflationParams
    from mapcal.semantic.labels import labels_to_map, snap_to_free

    step = progress or Progress()
    step("reading inputs")
    layout = load_layout(layout_path, max_pixels=max_pixels)
    sensor = load_map(sensor_path, max_pixels=max_pixels)
    vlp = read_vlp_csv(vlp_path) if vlp_path is not None else None
    slam = read_slam_poses(slam_path) if slam_path is not None else None
    sources = {"VLP": str(vlp_path), "SLAM": str(slam_path)}
    bag_notes: tuple[str, ...] = ()
    if bag is not None and vlp is not None and slam is not None:
        raise InputError(f"--bag {bag} would not be read: --vlp and --slam both give files; "
                         "drop --bag, or the one of them the bag should supply")
    if vlp is None or slam is None:
        if bag is None:
            raise InputError("give --vlp and --slam files, or --bag for the streams they lack")
        step("reading the bag")
        streams = read_bag_streams(bag, bag_options, landmarks=landmark_positions(layout.landmarks),
                                   vlp="required" if vlp is None else "no", slam=slam is None)
        vlp = vlp if vlp is not None else streams.vlp
        slam = slam if slam is not None else streams.slam
        if vlp_path is None:
            sources["VLP"] = f"{bag}: {streams.vlp_source}"
        if slam_path is None:
            sources["SLAM"] = f"{bag}: {streams.slam_source}"
        bag_notes = streams.notes
    assert vlp is not None and slam is not None
    cal = calibrate(layout, sensor, vlp, slam, options, progress=step)
    if bag_notes:
        cal = replace(cal, notes=cal.notes + bag_notes)
    if sensor.warnings:  # e.g. free_thresh 0.25: the sensor map's unknown cells read as free
        cal = replace(cal, warnings=tuple(sensor.warnings) + tuple(cal.warnings))
    step("carrying labels to the map frame")
    labels = labels_to_map(layout.labels, cal.layout_to_map)
    notes: list[str] = []
    if labels and cal.fused_map is not None:
        # the same clearance navigate/export/route use: the default robot's inscribed radius,
        # so a label the calibration places is a cell the planner can stand on (in the fused
        # map, the one to navigate on: plan walls and the obstacles the robot saw); the main
        # free region is where the robot drove (its SLAM trajectory in the map frame), else
        # the one holding most labels - not the largest, which can be the space outside
        to_map = cal.slam_to_map_matrix()
        labels, notes = snap_to_free(labels, cal.fused_map, InflationParams().inscribed_radius,
                                     map_name="the fused map (fused_map.yaml)",
                                     driven_xy=slam.pose[:, :2] @ to_map[:2, :2].T + to_map[:2, 2],
                                     by_labels=True)
    labels = with_uncertainty(labels, layout, cal)
    step(None)
    inputs = {"layout": str(layout_path), "sensor map": str(sensor_path), **sources,
              "options": describe_options(options)}
    return CalibrationRun(cal, layout, labels, notes, inputs)


def with_uncertainty(labels: list[Label], layout: Layout, cal: Calibration) -> list[Label]:
    """The labels with ``cov`` (m², map frame) and ``r95_m`` from the calibration (6.6).

    Estimated at each label's mark on the plan; labels are matched by id.
    """
    from dataclasses import replace

    marks = {lab.id: lab.pixel for lab in layout.labels}
    have = [lab for lab in labels if lab.id in marks]
    unc = cal.label_uncertainty(np.array([marks[lab.id] for lab in have], dtype=float)
                                .reshape(-1, 2))
    if unc is None:
        return labels
    def rounded(c: np.ndarray) -> tuple[tuple[float, float], tuple[float, float]]:
        return ((round(float(c[0, 0]), 9), round(float(c[0, 1]), 9)),
                (round(float(c[1, 0]), 9), round(float(c[1, 1]), 9)))

    extra = {lab.id: (rounded(c), round(float(r), 4))
             for lab, c, r in zip(have, unc.cov, unc.r95_m, strict=True)}
    return [replace(lab, cov=extra[lab.id][0], r95_m=extra[lab.id][1]) if lab.id in extra else lab
            for lab in labels]


def write_calibration_files(result: CalibrationRun, folder: Path) -> None:
    """Write calibration.yaml, the maps, labels.yaml, overlay.png and report.md into ``folder``."""
    from mapcal.semantic.labels import save_labels

    cal, labels = result.calibration, result.labels
    write_calibration_yaml(cal, folder)
    write_maps(cal, folder)
    save_labels(labels, folder / "labels.yaml")
    write_overlay(cal, folder, [(lab.id, lab.x, lab.y) for lab in labels],
                  [lab.cov for lab in labels])
    write_report(cal, folder, inputs=result.inputs, label_notes=result.label_notes,
                 n_labels=len(labels))


def calibration_inputs(layout_path: Path, sensor_path: Path, vlp_path: Path | None,
                       slam_path: Path | None) -> list[tuple[str, Path | None]]:
    """Every file ``calibrate`` reads, named as on the command line (YAMLs with their images)."""
    return [*with_images("--layout", layout_path), *with_images("--sensor-map", sensor_path),
            ("--vlp", vlp_path), ("--slam", slam_path)]


def check_inputs_and_out(out: Path, force: bool, inputs: dict[str, Path]) -> OutputTarget:
    """The ``--out`` guard (:func:`mapcal.atomic.prepare_output`) for ``inputs`` (name -> path).

    Map and layout YAMLs among the inputs bring the image they name. Returns
    the target to pass to :func:`mapcal.atomic.atomic_output_dir`.
    """
    expanded: list[tuple[str, Path | None]] = []
    for name, path in inputs.items():
        is_yaml = Path(path).suffix.lower() in (".yaml", ".yml") and Path(path).is_file()
        expanded += with_images(name, path) if is_yaml else [(name, path)]
    return prepare_output(out, inputs=expanded, force=force)


def calibrate_to_folder(layout_path: Path, sensor_path: Path, vlp_path: Path | None,
                        slam_path: Path | None, out: Path, options: CalibrationOptions, *,
                        force: bool = False, progress: Progress | None = None,
                        bag: Path | None = None,
                        bag_options: BagStreamOptions | None = None,
                        max_pixels: int | None = None) -> tuple[Calibration, list[str]]:
    """Read the inputs, calibrate and write every output into ``out`` atomically.

    ``bag`` supplies the VLP / SLAM stream whose file is None (DESIGN 4.8).
    Returns the calibration and the label notes (moved labels).
    """
    target: OutputTarget = prepare_output(out, force=force, inputs=[
        *calibration_inputs(layout_path, sensor_path, vlp_path, slam_path), ("--bag", bag)])
    result = run_calibration(layout_path, sensor_path, vlp_path, slam_path, options,
                             progress=progress, bag=bag, bag_options=bag_options,
                             max_pixels=max_pixels)
    with atomic_output_dir(target) as tmp:
        write_calibration_files(result, tmp)
    return result.calibration, result.label_notes


def describe_options(o: CalibrationOptions) -> str:
    """The options as the command line would spell them, for the report."""
    res = "sensor map's" if o.resolution is None else f"{o.resolution:g} m/px"
    offset = f"auto --max-offset {o.max_offset:g}" if o.time_offset_auto else f"{o.time_offset:g}"
    return (f"--method {o.method} --model {o.model} --warp {o.warp} --wall-rule {o.wall_rule} "
            f"--refine {o.refine}{'' if o.reject else ' --no-reject'} --max-dt {o.max_dt:g} "
            f"--time-offset {offset} (resolution: {res})")
