"""Camera VLP: ceiling-camera frames (a folder or a bag) -> ``vlp.csv`` (DESIGN.md 4.10).

:func:`vlp_to_csv` is the whole ``mapcal vlp`` job: check the output path, run
:func:`mapcal.vlp.pipeline.run_vlp`, write the fixes atomically.
"""

from __future__ import annotations

import os

from mapcal.atomic import check_output_file
from mapcal.errors import InputError
from mapcal.vlp.pipeline import VlpOptions, VlpRun, run_vlp, write_vlp_csv


def vlp_to_csv(frames_dir: str | os.PathLike[str], camera_path: str | os.PathLike[str],
               leds_path: str | os.PathLike[str], out: str | os.PathLike[str],
               tilt_path: str | os.PathLike[str] | None = None, opts: VlpOptions | None = None,
               force: bool = False, *, image_topic: str | None = None,
               imu_topic: str | None = None) -> VlpRun:
    """:func:`run_vlp` and write the fixes to ``out`` atomically (checked before any work).

    Returns
    -------
    VlpRun

    Raises
    ------
    InputError, OutputError
        Nothing is written when either is raised.
    """
    o = check_output_file(out, force, {"--frames": frames_dir, "--camera": camera_path,
                                    "--leds": leds_path, "--tilt": tilt_path})
    result = run_vlp(frames_dir, camera_path, leds_path, tilt_path, opts or VlpOptions(),
                     image_topic=image_topic, imu_topic=imu_topic)
    require_fixes(result, frames_dir)
    write_vlp_csv(result.fixes, o)
    return result


def require_fixes(result: VlpRun, frames_dir: str | os.PathLike[str]) -> None:
    """Refuse a run without a single fix, saying why (an empty stream would only fail later,
    in calibrate, with "no data rows").

    Raises
    ------
    InputError
    """
    if not result.fixes:
        why = ", ".join(f"{k}: {v}" for k, v in sorted(result.counts.items())) or "no LED blob found"
        raise InputError(f"--frames {frames_dir}: no LED was decoded in any of the "
                         f"{result.n_frames} frames ({why}); nothing written - check --camera "
                         "(row_time_s), --leds (codes, bit_rate_hz) and the exposure")
