"""The demo: calibrate the embedded scenario, answer a query from landmark 1, drive it, write it all.

:func:`run_demo` is the whole ``mapcal demo`` job. Everything goes into one
folder, written atomically: the calibration outputs, ``route.csv``,
``route.json``, ``route.png`` and a route section in ``report.md``.

With ``from_frames`` the VLP stream is not the scenario's ``vlp.csv`` but camera
VLP on its ceiling-camera frames (``camera/``: frames, camera.yaml, leds.yaml,
tilt.csv, as ``mapcal synth --camera-frames`` writes them), as
``mapcal calibrate --frames`` does; that stream is written as ``vlp.csv``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mapcal.atomic import atomic_output_dir, atomic_write_bytes, prepare_output
from mapcal.calibrate import CalibrationOptions
from mapcal.demo_data import demo_scenario_dir
from mapcal.errors import InputError
from mapcal.imageio import load_yaml_mapping
from mapcal.jobs.calibration import (
    CalibrationRun,
    Progress,
    calibration_inputs,
    run_calibration,
    write_calibration_files,
)
from mapcal.jobs.camera_calibration import VLP_FILE, CameraSources, camera_calibration_run
from mapcal.jobs.routing import Endpoints, route_summary_lines, write_route_files
from mapcal.nav.route import RouteResult
from mapcal.transform import apply
from mapcal.vlp.pipeline import VlpRun

DEFAULT_QUERY = "go to D49"


def recorded_time_offset(src: Path) -> float:
    """The clock offset (VLP minus SLAM, seconds) the scenario was recorded with (0 if unknown)."""
    truth_path = src / "ground_truth.yaml"
    if not truth_path.is_file():
        return 0.0
    value = load_yaml_mapping(truth_path, what="demo ground truth").get("time_offset", 0.0)
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else 0.0


def _route_section(lines: list[str], notes: tuple[str, ...], query: str, start: str) -> str:
    """The report's route section: the query, the summary lines, the planner's notes."""
    body = [f"- {line}" for line in lines] + [f"- note: {n}" for n in notes]
    return "\n".join(["", "## Route", "",
                      f"Query {query!r} from {start} on the fused map (fused_map.yaml: plan walls "
                      "and sensor obstacles):",
                      "", *body, "",
                      "Files: route.csv (x, y, yaw in the map frame), route.json, route.png.", ""])


@dataclass(frozen=True)
class DemoRun:
    """What the demo did: the calibration, the route (with simulation) and its summary lines."""

    scenario: Path
    calibration: CalibrationRun
    endpoints: Endpoints
    route: RouteResult
    summary: list[str]
    camera_vlp: VlpRun | None = None


def run_demo(out: Path, options: CalibrationOptions, *, query: str = DEFAULT_QUERY,
             force: bool = False, progress: Progress | None = None,
             scenario: Path | None = None, from_frames: bool = False) -> DemoRun:
    """Calibrate the demo scenario, plan ``query`` from landmark 1 with simulation, write to ``out``.

    Parameters
    ----------
    out : Path
        Output folder (new or empty; ``force`` replaces one mapcal wrote).
    options : CalibrationOptions
        Calibration options (use :func:`recorded_time_offset` for the clock offset).
    query : str
        Where to send the robot, resolved against the calibrated labels.
    scenario : Path or None
        The scenario folder (default: the embedded demo, ``maps/demo``).
    from_frames : bool
        Start from the scenario's ceiling-camera frames (``camera/``) instead of its
        ``vlp.csv`` (module docstring).
    """
    from mapcal.nav.route import plan_route
    from mapcal.semantic.query import parse_route_query

    src = scenario if scenario is not None else demo_scenario_dir()
    camera = demo_camera(src) if from_frames else None
    target = prepare_output(out, force=force, inputs=[
        ("the demo scenario", src),
        *calibration_inputs(src / "layout.yaml", src / "sensor_map.yaml", src / "vlp.csv",
                            src / "slam.tum")])
    step = progress or Progress()
    camera_vlp: VlpRun | None = None
    vlp_bytes = b""
    if camera is not None:
        cam_run = camera_calibration_run(src / "layout.yaml", src / "sensor_map.yaml", camera,
                                         src / "slam.tum", options, progress=step)
        result, camera_vlp, vlp_bytes = cam_run.calibration, cam_run.vlp, cam_run.vlp_csv
    else:
        result = run_calibration(src / "layout.yaml", src / "sensor_map.yaml", src / "vlp.csv",
                                 src / "slam.tum", options, progress=step)
    cal = result.calibration
    if cal.fused_map is None or not result.layout.landmarks:
        raise InputError(f"{src}: the demo scenario has no landmarks or no map to route on")
    first = result.layout.landmarks[0]
    start_xy = apply(cal.layout_to_map, np.array([first.pixel]))[0]
    goal = parse_route_query(query, result.labels).goal
    step(f"routing {query!r} with simulation")
    # the fused map (eq. 5-21): the plan's walls and the obstacles the robot saw
    route = plan_route(cal.fused_map, (float(start_xy[0]), float(start_xy[1])),
                       (goal.x, goal.y, goal.yaw), simulate=True, goal_id=goal.id)
    step(None)
    ends = Endpoints((float(start_xy[0]), float(start_xy[1]), None), (goal.x, goal.y, goal.yaw),
                     {"id": f"landmark {first.id}", "name": "under the first VLP light"},
                     {"id": goal.id, "name": goal.name})
    summary = route_summary_lines(route, ends.goal_info) if route.reachable else \
        [f"not reachable: {'; '.join(route.notes)}"]
    with atomic_output_dir(target) as tmp:
        write_calibration_files(result, tmp)
        if camera_vlp is not None:
            atomic_write_bytes(tmp / VLP_FILE, vlp_bytes)
        if route.reachable:
            write_route_files(route, tmp, ends)
        with open(tmp / "report.md", "a", encoding="utf-8") as fh:
            fh.write(_route_section(summary, route.notes if route.reachable else (), query,
                                    f"landmark {first.id}"))
    return DemoRun(src, result, ends, route, summary, camera_vlp)


def demo_camera(src: Path) -> CameraSources:
    """The scenario's ceiling-camera inputs (``src/camera/``).

    Raises
    ------
    InputError
        The scenario has no camera frames.
    """
    cam = src / "camera"
    need = [cam / "frames", cam / "camera.yaml", cam / "leds.yaml", cam / "tilt.csv"]
    missing = [p for p in need if not p.exists()]
    if missing:
        raise InputError(f"{missing[0]}: the scenario has no ceiling-camera frames; write them "
                         "with `mapcal synth --camera-frames` (see maps/README.md) or run the "
                         "demo without --from-frames")
    return CameraSources(need[0], need[1], need[2], need[3])
