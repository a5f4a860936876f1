"""Calibration outputs: ``calibration.yaml`` (docs/formats.md), the maps beside it, and ``report.md``.

Writers take a :class:`~mapcal.calibrate.Calibration` and a folder (the
temporary folder of :func:`mapcal.atomic.atomic_output_dir`); every file is
written with :func:`mapcal.atomic.atomic_write_bytes`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from mapcal.atomic import atomic_write_bytes
from mapcal.calibrate import Calibration
from mapcal.errors import OutputError
from mapcal.gridmap import OccupancyMap, save_map
from mapcal.yamlio import dump_yaml

CALIBRATION_FILE = "calibration.yaml"
MAP_FILE = "calibrated_map.yaml"
ALIGNED_SENSOR_FILE = "aligned_sensor_map.yaml"
FUSED_MAP_FILE = "fused_map.yaml"
REPORT_FILE = "report.md"


def _yaml_id(value: str) -> int | str:
    """Numeric ids are written as YAML integers (``landmark: 1``), others as text."""
    return int(value) if value.isdigit() and str(int(value)) == value else value


def _r(x: float, nd: int = 6) -> float:
    return float(round(float(x), nd))


def _pose(p: Sequence[float]) -> dict[str, float]:
    return {"x": _r(p[0]), "y": _r(p[1]), "yaw": _r(p[2], 9)}


def calibration_document(cal: Calibration) -> dict[str, Any]:
    """The ``calibration.yaml`` mapping, keys in docs/formats.md order (plus ``loo_residual_m``, notes)."""
    doc: dict[str, Any] = {
        "method": cal.method,
        "model": cal.model,
        "model_reason": cal.model_reason,
        "resolution": _r(cal.resolution, 9),
        "layout_to_map": [[_r(v, 12) for v in row] for row in cal.layout_to_map.tolist()],
        "slam_to_map": _pose(cal.slam_to_map),
    }
    if cal.world_to_map is not None:
        doc["world_to_map"] = _pose(cal.world_to_map)
    doc["sensor_rotation_deg"] = _r(cal.sensor_rotation_deg, 4)
    doc["layout_scale"] = [_r(s, 6) for s in cal.layout_scale]
    doc["keypoints"] = [
        {"landmark": _yaml_id(kp.landmark), "layout_px": [_r(kp.layout_px[0], 3), _r(kp.layout_px[1], 3)],
         "slam_xy": [_r(kp.slam_xy[0], 4), _r(kp.slam_xy[1], 4)], "n": kp.n,
         "residual_m": _r(kp.residual_m, 4),
         "loo_residual_m": None if kp.loo_residual_m is None else _r(kp.loo_residual_m, 4),
         "inlier": kp.inlier}
        for kp in cal.keypoints]
    doc["rms_residual_m"] = _r(cal.rms_residual_m, 4)
    doc["refinement"] = (cal.refinement.document() if cal.refinement is not None
                         else {"method": "none", "applied": False})
    doc["unpaired_observations"] = cal.unpaired_observations
    doc["time_offset_s"] = _r(cal.time_offset_s, 6)
    doc["time_offset_estimated"] = cal.time_offset_estimated
    if cal.time_offset_sigma_s is not None:
        doc["time_offset_sigma_s"] = _r(cal.time_offset_sigma_s, 6)
    doc["ignored_observations"] = cal.ignored_observations
    if cal.calibrated_map is not None:
        doc["map_origin"] = [_r(v, 6) for v in cal.calibrated_map.origin]
        doc["map_size"] = [cal.calibrated_map.width, cal.calibrated_map.height]
    doc["warnings"] = list(cal.warnings)
    return doc


def write_calibration_yaml(cal: Calibration, out_dir: Path) -> Path:
    """Write ``calibration.yaml`` into ``out_dir``; returns its path."""
    text = "# mapcal calibration (docs/formats.md): layout pixel -> map metres, SLAM -> map\n"
    text += dump_yaml(calibration_document(cal), sort_keys=False, default_flow_style=None,
                      width=110, allow_unicode=True)
    return atomic_write_bytes(Path(out_dir) / CALIBRATION_FILE, text.encode("utf-8"))


def write_maps(cal: Calibration, out_dir: Path) -> list[Path]:
    """Write ``calibrated_map``, ``aligned_sensor_map`` and ``fused_map`` (``.yaml`` + ``.pgm``).

    All three are map_saver files on one grid (same size, resolution and origin).

    Raises
    ------
    OutputError
        The calibration was made without maps.
    """
    if cal.calibrated_map is None or cal.aligned_sensor is None or cal.fused_map is None:
        raise OutputError("this calibration has no maps (made with make_maps=False)")
    out = Path(out_dir)
    grid = cal.calibrated_map
    aligned = OccupancyMap(image=cal.aligned_sensor, resolution=grid.resolution, origin=grid.origin)
    paths = []
    for occ_map, name in ((grid, MAP_FILE), (aligned, ALIGNED_SENSOR_FILE),
                          (cal.fused_map, FUSED_MAP_FILE)):
        yaml_path = save_map(occ_map, out / name)
        paths += [yaml_path, yaml_path.with_suffix(".pgm")]
    return paths


def static_transform_commands(slam_to_map: tuple[float, float, float],
                              child_frame: str = "slam_map") -> tuple[str, str]:
    """``slam_to_map`` as ready ROS 1 and ROS 2 ``static_transform_publisher`` commands.

    ``slam_to_map`` (x, y in metres, yaw in radians) maps SLAM-frame poses to
    map-frame poses, i.e. it is the pose of the SLAM frame in the map frame:
    parent ``map``, child the SLAM map's frame.

    >>> ros1, ros2 = static_transform_commands((1.0, -2.5, 0.5))
    >>> ros1
    'rosrun tf static_transform_publisher 1.0 -2.5 0 0.5 0 0 map slam_map 100'
    >>> ros2.split(" --")[1:]
    ['x 1.0', 'y -2.5', 'z 0', 'yaw 0.5', 'pitch 0', 'roll 0', 'frame-id map', 'child-frame-id slam_map']
    """
    from mapcal.yamlio import plain_float

    x, y, yaw = (plain_float(round(float(v), 9) + 0.0) for v in slam_to_map)
    ros1 = f"rosrun tf static_transform_publisher {x} {y} 0 {yaw} 0 0 map {child_frame} 100"
    ros2 = (f"ros2 run tf2_ros static_transform_publisher --x {x} --y {y} --z 0 --yaw {yaw} "
            f"--pitch 0 --roll 0 --frame-id map --child-frame-id {child_frame}")
    return ros1, ros2


def _fmt(x: float | None, nd: int = 3) -> str:
    return "—" if x is None or not math.isfinite(x) else f"{x:.{nd}f}"


def report_markdown(cal: Calibration, *, inputs: dict[str, str] | None = None,
                    label_notes: Sequence[str] = (), n_labels: int | None = None) -> str:
    """``report.md``: what was done, the model choice, residuals per landmark, warnings."""
    lines = ["# mapcal calibration report", ""]
    if inputs:
        lines += ["## Inputs", ""] + [f"- {k}: `{v}`" for k, v in inputs.items()] + [""]
    frame = ("the landmarks' world frame (VLP coordinates)" if cal.world_to_map is not None
             else "the SLAM frame turned so the floor plan's u axis is +x")
    lines += [
        "## Result", "",
        f"- method: **{cal.method}**, model: **{cal.model}** — {cal.model_reason}",
        f"- map frame: {frame}",
        f"- calibrated resolution: {cal.resolution:g} m/px; floor-plan scale "
        f"{cal.layout_scale[0]:.4f} × {cal.layout_scale[1]:.4f} (layout px → calibrated px, u × v)",
        f"- sensor map rotation (thesis α_l − α_s): {cal.sensor_rotation_deg:.2f}°",
        f"- SLAM → map: x {cal.slam_to_map[0]:.3f} m, y {cal.slam_to_map[1]:.3f} m, "
        f"yaw {math.degrees(cal.slam_to_map[2]):.2f}°",
        f"- RMS key-point residual: {cal.rms_residual_m:.3f} m",
        f"- VLP observations: {cal.n_observations} read, {cal.unpaired_observations} without a SLAM "
        f"pose, {cal.ignored_observations} naming landmarks the plan lacks",
    ]
    if cal.calibrated_map is not None:
        m = cal.calibrated_map
        lines.append(f"- calibrated map: {m.width} × {m.height} px, origin "
                     f"[{m.origin[0]:.3f}, {m.origin[1]:.3f}, 0]")
    if n_labels is not None:
        lines.append(f"- labels carried to the map frame: {n_labels}")
    ros1, ros2 = static_transform_commands(cal.slam_to_map)
    lines += ["", "## ROS hand-off", "",
              ("Serve `calibrated_map.yaml` (or `aligned_sensor_map.yaml`, the robot's own map on "
               "the same grid) with map_server, and publish `slam_to_map` as a static transform "
               "from `map` to the SLAM map's frame (replace `slam_map` with its name, e.g. the "
               "`map_frame` of slam_toolbox / gmapping):"), "",
              "ROS 1 (x y z yaw pitch roll frame child period_ms):", "", "```sh", ros1, "```", "",
              "ROS 2:", "", "```sh", ros2, "```"]
    lines += ["", "## Key points", "",
              "| landmark | n | layout px (u, v) | SLAM (x, y) m | spread m | residual m | "
              "leave-one-out m | used |",
              "|---|---|---|---|---|---|---|---|"]
    for kp in cal.keypoints:
        lines.append(
            f"| {kp.landmark} | {kp.n} | {kp.layout_px[0]:.1f}, {kp.layout_px[1]:.1f} | "
            f"{kp.slam_xy[0]:.3f}, {kp.slam_xy[1]:.3f} | {kp.spread_m:.3f} | {kp.residual_m:.3f} | "
            f"{_fmt(kp.loo_residual_m)} | {'yes' if kp.inlier else 'outlier'} |")
    lines += ["", "Leave-one-out: the landmark's distance from the fit of all the others "
              "(— when the others cannot determine the model); it estimates the error at places "
              "without a landmark better than the residual does.", ""]
    if cal.refinement is not None:
        ref = cal.refinement
        lines += ["## Wall refinement", "",
                  f"- {ref.reason}",
                  f"- wall misfit (mean distance of {ref.wall_points} plan wall points to sensor "
                  "obstacles and of the sensor's obstacle faces to the plan's walls, capped at "
                  f"0.3 m): before {_fmt(ref.misfit_before_m)} m, after "
                  f"{_fmt(ref.misfit_after_m)} m; applied: {'yes' if ref.applied else 'no'}", ""]
    if cal.fusion is not None:
        f = cal.fusion
        lines += ["## Fused map (fused_map.yaml, the one to navigate on)", "",
                  f"- from the plan: {f.plan_obstacle_cells} obstacle cells; from the sensor map: "
                  f"{f.sensor_obstacle_cells} ({f.both_cells} in both, {f.sensor_only_cells} seen "
                  "only by the robot: furniture, clutter, changes since the plan)",
                  f"- {f.sensor_free_cells} cells the plan leaves unknown are free by the sensor map",
                  f"- left out as drawings, not obstacles: {f.dropped_pieces} small plan pieces "
                  f"({f.dropped_cells} cells: text, symbols) on floor the robot saw free with no "
                  f"sensor obstacle near, and {f.seen_clear_cells} plan obstacle cells the robot saw "
                  "free with free floor all round (0.25 m: door arcs across doorways it drove "
                  "through, furniture moved since)", ""]
    lines += ["## Warnings", ""] + ([f"- {w}" for w in cal.warnings] or ["- none"]) + [""]
    if cal.notes or label_notes:
        lines += ["## Notes", ""] + [f"- {n}" for n in (*cal.notes, *label_notes)] + [""]
    return "\n".join(lines)


def write_report(cal: Calibration, out_dir: Path, **kwargs: Any) -> Path:
    """Write ``report.md`` into ``out_dir`` (keyword arguments as :func:`report_markdown`)."""
    return atomic_write_bytes(Path(out_dir) / REPORT_FILE,
                              report_markdown(cal, **kwargs).encode("utf-8"))
