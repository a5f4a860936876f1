"""Calibrate straight from ceiling-camera frames: ``mapcal calibrate --frames DIR|BAG ...``.

:func:`calibrate_from_frames` is the whole job: camera VLP
(:func:`mapcal.vlp.pipeline.run_vlp`, as ``mapcal vlp`` runs it) gives the VLP
stream, which is calibrated exactly as ``mapcal calibrate --vlp`` would
calibrate the ``vlp.csv`` that ``mapcal vlp`` writes; the stream is also
written into ``--out`` as ``vlp.csv``. :func:`camera_calibration_run` is the
compute half (nothing written), which ``mapcal demo --from-frames`` uses.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass, replace
from pathlib import Path

from mapcal.atomic import OutputTarget, atomic_output_dir, atomic_write_bytes, prepare_output
from mapcal.bags.streams import BagStreamOptions
from mapcal.calibrate import Calibration, CalibrationOptions
from mapcal.jobs.calibration import (
    CalibrationRun,
    Progress,
    calibration_inputs,
    run_calibration,
    write_calibration_files,
)
from mapcal.jobs.vlp import require_fixes
from mapcal.vlp.pipeline import VlpOptions, VlpRun, run_vlp, vlp_csv

#: Name of the camera VLP stream written beside the calibration outputs.
VLP_FILE = "vlp.csv"


@dataclass(frozen=True)
class CameraSources:
    """The camera VLP inputs, as ``mapcal vlp`` takes them (DESIGN 4.10).

    Attributes
    ----------
    frames : Path
        Folder of ``<t>.png`` frames, or a bag with an image topic.
    camera, leds : Path
        ``camera.yaml`` and ``leds.yaml``.
    tilt : Path or None
        ``tilt.csv`` (else a bag's Imu topic, else a level robot).
    image_topic, imu_topic : str or None
        Bag topics.
    """

    frames: Path
    camera: Path
    leds: Path
    tilt: Path | None = None
    image_topic: str | None = None
    imu_topic: str | None = None

    def inputs(self) -> list[tuple[str, Path | None]]:
        """The files read, named as on the command line (for the ``--out`` guard)."""
        return [("--frames", self.frames), ("--camera", self.camera), ("--leds", self.leds),
                ("--tilt", self.tilt)]


@dataclass(frozen=True)
class CameraCalibrationRun:
    """What :func:`camera_calibration_run` computed.

    Attributes
    ----------
    calibration : CalibrationRun
    vlp : VlpRun
        The camera VLP run (fixes, counts).
    vlp_csv : bytes
        The VLP stream as ``mapcal vlp`` writes it.
    """

    calibration: CalibrationRun
    vlp: VlpRun
    vlp_csv: bytes


def camera_calibration_run(layout_path: Path, sensor_path: Path, camera: CameraSources,
                           slam_path: Path | None, options: CalibrationOptions,
                           vlp_options: VlpOptions | None = None, *,
                           progress: Progress | None = None, bag: Path | None = None,
                           bag_options: BagStreamOptions | None = None,
                           max_pixels: int | None = None) -> CameraCalibrationRun:
    """Camera VLP from ``camera``'s frames, then the calibration with that stream (nothing written).

    Parameters
    ----------
    layout_path, sensor_path : Path
        Floor plan and SLAM map.
    camera : CameraSources
    slam_path : Path or None
        SLAM poses; None: from ``bag``.
    options : CalibrationOptions
    vlp_options : VlpOptions, optional
    progress, bag, bag_options, max_pixels
        As :func:`mapcal.jobs.calibration.run_calibration`.

    Raises
    ------
    InputError
        Bad camera input (as ``mapcal vlp``), no LED decoded, or bad calibration input.
    """
    step = progress or Progress()
    step(f"camera VLP from {camera.frames}")
    vlp = run_vlp(camera.frames, camera.camera, camera.leds, camera.tilt,
                  vlp_options or VlpOptions(), image_topic=camera.image_topic,
                  imu_topic=camera.imu_topic)
    require_fixes(vlp, camera.frames)
    data = vlp_csv(vlp.fixes)
    with tempfile.TemporaryDirectory(prefix="mapcal-camera-vlp-") as tmp:
        path = Path(tmp) / VLP_FILE   # the very file `mapcal vlp` would write, read back as such
        atomic_write_bytes(path, data)
        run = run_calibration(layout_path, sensor_path, path, slam_path, options,
                              progress=step, bag=bag, bag_options=bag_options,
                              max_pixels=max_pixels)
    tracked = sum(f.tracked for f in vlp.fixes)
    source = (f"{camera.frames}: camera VLP, {len(vlp.fixes)} fixes"
              f"{f' ({tracked} by tracking)' if tracked else ''} from {vlp.n_frames} frames "
              f"(camera {camera.camera}, LEDs {camera.leds}, attitude {vlp.tilt_source}); "
              f"written as {VLP_FILE}")
    run = replace(run, inputs={**run.inputs, "VLP": source})
    return CameraCalibrationRun(run, vlp, data)


def calibrate_from_frames(layout_path: Path, sensor_path: Path, camera: CameraSources,
                          slam_path: Path | None, out: Path, options: CalibrationOptions,
                          vlp_options: VlpOptions | None = None, *, force: bool = False,
                          progress: Progress | None = None, bag: Path | None = None,
                          bag_options: BagStreamOptions | None = None,
                          max_pixels: int | None = None
                          ) -> tuple[Calibration, list[str], VlpRun]:
    """The whole ``mapcal calibrate --frames`` job: camera VLP, calibrate, write ``out``.

    ``out`` gets every ``mapcal calibrate`` output plus ``vlp.csv`` (the camera
    VLP stream), atomically; the guard counts the camera inputs as inputs.

    Returns
    -------
    (Calibration, label notes, VlpRun)
    """
    target: OutputTarget = prepare_output(out, force=force, inputs=[
        *calibration_inputs(layout_path, sensor_path, None, slam_path), *camera.inputs(),
        ("--bag", bag)])
    res = camera_calibration_run(layout_path, sensor_path, camera, slam_path, options,
                                 vlp_options, progress=progress, bag=bag,
                                 bag_options=bag_options, max_pixels=max_pixels)
    with atomic_output_dir(target) as tmp:
        write_calibration_files(res.calibration, tmp)
        atomic_write_bytes(tmp / VLP_FILE, res.vlp_csv)
    return res.calibration.calibration, res.calibration.label_notes, res.vlp
