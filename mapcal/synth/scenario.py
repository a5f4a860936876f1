"""One synthetic scenario from a seed: world, floor plan, SLAM run, streams and ground truth.

:func:`generate` computes everything in memory; :func:`write_scenario` writes the
files a real user would have (``layout.yaml`` + ``floor.png``, ``sensor_map.yaml``
+ ``.pgm``, ``vlp.csv``, ``slam.tum``, and the wheel odometry ``odom.tum``) and
``ground_truth.yaml``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from mapcal import __version__
from mapcal.atomic import atomic_write_bytes
from mapcal.errors import OutputError
from mapcal.gridmap import OccupancyMap, save_map
from mapcal.synth import lidar
from mapcal.synth.camera_params import CameraFrameParams
from mapcal.synth.floorplan import FloorPlan, render_plan
from mapcal.synth.params import SynthParams
from mapcal.synth.streams import (
    SE2,
    VlpObservations,
    smooth_drift,
    vlp_observations,
    wheel_odometry,
    world_to_slam_from_start,
    write_tum,
    write_vlp_csv,
)
from mapcal.synth.tour import Trajectory, choose_lights, clearance_map, drive, plan_route
from mapcal.synth.truth import ground_truth, union_corners
from mapcal.synth.world import World, build_world, rasterize
from mapcal.yamlio import dump_yaml

#: SLAM clock at the start of the tour (s), a ROS-like epoch.
SLAM_T0 = 1_700_000_000.0
#: Files of a scenario folder.
FILES = ("layout.yaml", "floor.png", "sensor_map.yaml", "sensor_map.pgm", "vlp.csv", "slam.tum",
         "odom.tum", "ground_truth.yaml")
ODOM_RATE = 10.0  # [Hz] wheel odometry stream
#: The recording of ``--bag-format``: a ROS 1 bag file or a ROS 2 bag folder (mcap storage).
BAG_FILES = {"ros1": "recording.bag", "mcap": "recording"}


@dataclass(frozen=True)
class Scenario:
    """A generated scenario (all in memory).

    Attributes
    ----------
    params : SynthParams
    world : World
    lights : ndarray of shape (L, 2)
        Light positions, world frame, metres (ids 1..L).
    plan : FloorPlan
    sensor_map : OccupancyMap
        SLAM map, SLAM frame.
    truth_traj : Trajectory
        True robot poses, world frame.
    slam_t : ndarray of shape (N,)
        SLAM stream stamps, SLAM clock, seconds.
    slam_pose : ndarray of shape (N, 3)
        SLAM estimate (x, y, yaw), SLAM frame.
    odom_t : ndarray of shape (K,)
        Wheel odometry stamps, SLAM clock, seconds.
    odom_pose : ndarray of shape (K, 3)
        Wheel odometry (x, y, yaw), odom frame (origin = start pose), with growing drift.
    vlp : VlpObservations
    world_to_slam : SE2
    layout : dict
        The ``layout.yaml`` mapping.
    truth : dict
        The ``ground_truth.yaml`` mapping.
    """

    params: SynthParams
    world: World
    lights: np.ndarray
    plan: FloorPlan
    sensor_map: OccupancyMap
    truth_traj: Trajectory
    slam_t: np.ndarray
    slam_pose: np.ndarray
    odom_t: np.ndarray
    odom_pose: np.ndarray
    vlp: VlpObservations
    world_to_slam: SE2
    layout: dict[str, Any]
    truth: dict[str, Any]


def generate(params: SynthParams) -> Scenario:
    """Generate a scenario; the same ``params`` always give the same result.

    Parameters
    ----------
    params : SynthParams

    Returns
    -------
    Scenario
    """
    rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(params.seed).spawn(8)]
    tr = params.truth_resolution
    world = build_world(rngs[0], params.width, params.height)
    solid = rasterize(world, tr)
    clear = clearance_map(solid, tr)
    lights = choose_lights(world.light_spots, clear, tr, params.landmarks, rngs[1])
    ang0 = rngs[2].uniform(0, 2 * math.pi)
    start_xy = lights[0] + rngs[2].uniform(0.0, 0.03) * np.array([math.cos(ang0), math.sin(ang0)])
    start_pose = np.array([start_xy[0], start_xy[1], rngs[2].uniform(-math.pi, math.pi)])
    path, dwell = plan_route(solid, tr, start_xy, lights, world.coverage)
    traj = drive(path, dwell, float(start_pose[2]))
    w2s = world_to_slam_from_start(start_pose)

    # SLAM estimate = truth in the SLAM frame + bounded smooth drift
    slam_t = np.arange(0.0, traj.duration, 1.0 / params.slam_rate)
    drift = smooth_drift(slam_t, rngs[3], params.drift_amplitude, math.radians(0.4))
    jitter = rngs[3].normal(0.0, 1.0, drift.shape) * np.array([0.008, 0.008, math.radians(0.15)])
    slam_pose = w2s.apply_pose(traj.at(slam_t)) + drift + jitter

    # wheel odometry: unbounded drift (wheel-radius, track and gyro-bias errors)
    odom_t = np.arange(0.0, traj.duration, 1.0 / ODOM_RATE)
    odom_err = {"scale_error": float(rngs[7].uniform(-0.015, 0.015)),
                "yaw_scale_error": float(rngs[7].uniform(-0.01, 0.01)),
                "yaw_bias": float(rngs[7].uniform(-5e-5, 5e-5))}
    odom_pose = wheel_odometry(traj.at(odom_t), rngs[7], dt=1.0 / ODOM_RATE, **odom_err)
    odom_drift = np.linalg.norm(odom_pose[:, :2] - w2s.apply_pose(traj.at(odom_t))[:, :2], axis=1)

    # lidar at the scan instants, mapped from the SLAM estimate
    scan_t = np.arange(0.0, traj.duration, 1.0 / params.scan_rate)
    scan_truth = traj.at(scan_t)
    angles = lidar.beam_angles(params.lidar_beams)
    true_r, meas = lidar.simulate_scans(clear, tr, scan_truth, angles, rngs[4],
                                        range_min=params.range_min, range_max=params.range_max,
                                        sigma=params.range_sigma)
    scan_est = np.column_stack([np.interp(scan_t, slam_t, slam_pose[:, i]) for i in range(3)])
    max_urange = params.range_max - 0.5  # gmapping maxUrange: longer readings only clear
    hits, misses, spec = lidar.map_scans(scan_est, lidar.Scans(angles, meas), max_urange,
                                         params.resolution)
    sensor = OccupancyMap.from_occupancy_grid(lidar.occupancy_grid(hits, misses),
                                              params.resolution, (spec.x0, spec.y0, 0.0))
    seen = _seen_cells(scan_truth, angles, np.where(true_r <= max_urange, true_r, np.inf),
                       solid.shape, tr)

    time_offset = round(float(rngs[5].uniform(-0.2, 0.2)), 3)   # drawn always: same streams
    if params.time_offset is not None:
        time_offset = float(params.time_offset)
    vlp = vlp_observations(traj, lights, rngs[5], rate=params.vlp_rate, sigma=params.vlp_sigma,
                           view_radius=params.view_radius, t0=SLAM_T0, time_offset=time_offset)
    plan = render_plan(world, params.layout_kind, params.plan_resolution, lights, rngs[6])
    corners, kinds = union_corners(world, rasterize(world, tr, include_unplanned=False), tr,
                                   set(plan.changed), start_xy, seen)
    layout = _layout(world, plan, lights, params.light_height)
    drift_err = np.linalg.norm(drift[:, :2], axis=1)
    extra = {
        "slam_clock_t0": SLAM_T0,
        "tour": {"duration_s": round(traj.duration, 3),
                 "length_m": round(float(np.linalg.norm(np.diff(traj.pose[:, :2], axis=0),
                                                        axis=1).sum()), 3),
                 "scans_mapped": int(len(scan_t)), "slam_poses": int(len(slam_t)),
                 "vlp_observations": int(len(vlp.t))},
        "slam_drift_max_m": round(float(drift_err.max()), 4),
        "slam_drift_max_yaw": round(float(np.abs(drift[:, 2]).max()), 6),
        "odometry": {"frame": "odom = the start pose (= SLAM frame at t0)", "rate_hz": ODOM_RATE,
                     **{k: round(v, 9) for k, v in odom_err.items()},
                     "drift_max_m": round(float(odom_drift.max()), 4),
                     "drift_end_m": round(float(odom_drift[-1]), 4)},
        "generator": f"mapcal.synth {__version__}",
        "params": params.as_dict(),
    }
    truth = ground_truth(world=world, plan=plan, world_to_slam=w2s, time_offset=time_offset,
                         lights=lights, light_height=params.light_height, corners=corners,
                         corner_kinds=kinds, start_pose=start_pose, extra=extra)
    return Scenario(params, world, lights, plan, sensor, traj, SLAM_T0 + slam_t, slam_pose,
                    SLAM_T0 + odom_t, odom_pose, vlp, w2s, layout, truth)


def _seen_cells(poses: np.ndarray, angles: np.ndarray, ranges: np.ndarray,
                shape: tuple[int, int], res: float, chunk: int = 1500) -> np.ndarray:
    """Number of true lidar returns in each truth cell (row 0 = bottom)."""
    counts = np.zeros(shape[0] * shape[1], dtype=np.int64)
    for i in range(0, len(poses), chunk):
        p, r_ = poses[i:i + chunk], ranges[i:i + chunk].astype(float)
        theta = np.broadcast_to(p[:, 2:3] + angles[None, :], r_.shape)
        ok = np.isfinite(r_)
        origin = np.broadcast_to(p[:, None, :2], r_.shape + (2,))[ok]
        x = origin[:, 0] + r_[ok] * np.cos(theta[ok])
        y = origin[:, 1] + r_[ok] * np.sin(theta[ok])
        r = np.clip(np.floor(y / res).astype(int), 0, shape[0] - 1)
        c = np.clip(np.floor(x / res).astype(int), 0, shape[1] - 1)
        counts += np.bincount(r * shape[1] + c, minlength=counts.size)
    return counts.reshape(shape)


def _layout(world: World, plan: FloorPlan, lights: np.ndarray, z: float) -> dict[str, Any]:
    """The ``layout.yaml`` mapping (docs/formats.md)."""
    lpx = plan.to_pixel(lights)
    labels = []
    for p in world.places:
        px = plan.to_pixel(np.asarray(p.xy)[None, :])[0]
        entry: dict[str, Any] = {"id": p.id, "name": p.name,
                                 "pixel": [round(float(px[0]), 3), round(float(px[1]), 3)],
                                 "yaw_deg": round(math.degrees(p.yaw), 3)}
        if p.aliases:
            entry["aliases"] = list(p.aliases)
        labels.append(entry)
    return {
        "image": "floor.png",
        "nominal_resolution": plan.nominal_resolution,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
        "landmarks": [{"id": i + 1, "pixel": [round(float(u), 3), round(float(v), 3)],
                       "world": [round(float(x), 3), round(float(y), 3), round(float(z), 3)]}
                      for i, ((u, v), (x, y)) in enumerate(zip(lpx, lights, strict=True))],
        "labels": labels,
    }


def _yaml(data: dict[str, Any], header: str) -> bytes:
    body = dump_yaml(data, sort_keys=False, default_flow_style=None, width=100,
                     allow_unicode=False)
    return (header + body).encode("utf-8")


def write_scenario(sc: Scenario, folder: str | Path, bag_format: str = "none",
                   camera: CameraFrameParams | None = None) -> list[Path]:
    """Write the scenario's files into an existing folder (use inside ``atomic_output_dir``).

    ``bag_format`` ``ros1`` / ``mcap`` also writes the streams as a robot
    recording (:data:`BAG_FILES`, :func:`mapcal.bags.write.write_drive_bag`).
    ``camera`` also renders the tour's ceiling-camera frames into ``camera/``
    (:func:`mapcal.synth.camera.write_camera_frames`).

    Returns
    -------
    list of Path
        The files written (:data:`FILES`, plus the bag and the ``camera/`` folder).
    """
    out = Path(folder)
    extra: list[Path] = []
    if camera is not None:
        from mapcal.synth.camera import write_camera_frames

        extra.append(write_camera_frames(sc, out, camera).folder)
    if bag_format != "none":
        from mapcal.bags.write import write_drive_bag

        extra.append(write_drive_bag(
            out / BAG_FILES[bag_format], bag_format, slam_t=sc.slam_t, slam_pose=sc.slam_pose,
            odom_t=sc.odom_t, odom_pose=sc.odom_pose, vlp_t=sc.vlp.t, vlp_xy=sc.vlp.xy,
            time_offset=float(sc.truth["time_offset"])))
    ok, png = cv2.imencode(".png", sc.plan.image, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    if not ok:  # pragma: no cover - cv2 cannot fail on a uint8 gray image
        raise OutputError(f"{out / 'floor.png'}: PNG encoding failed")
    atomic_write_bytes(out / "floor.png", png.tobytes())
    atomic_write_bytes(out / "layout.yaml", _yaml(
        sc.layout, f"# Floor plan of synthetic scenario seed {sc.params.seed} "
                   f"({sc.params.layout_kind}); docs/formats.md\n"))
    save_map(sc.sensor_map, out / "sensor_map.yaml")
    atomic_write_bytes(out / "vlp.csv", write_vlp_csv(sc.vlp))
    atomic_write_bytes(out / "slam.tum", write_tum(sc.slam_t, sc.slam_pose))
    atomic_write_bytes(out / "odom.tum", write_tum(
        sc.odom_t, sc.odom_pose, "wheel odometry of the robot in the odom frame (start pose = "
                                 "origin), drifting without bound"))
    atomic_write_bytes(out / "ground_truth.yaml", _yaml(sc.truth, (
        "# Ground truth of a mapcal synthetic scenario (docs/formats.md).\n"
        "# world_to_slam: SE(2) {x, y, yaw} taking world-frame poses to SLAM-frame poses:\n"
        "#   p_slam = R(yaw) p_world + (x, y); yaw_slam = yaw_world + yaw.\n"
        "# time_offset: VLP clock minus SLAM clock, seconds.\n"
        "# layout_px: floor-plan pixels (u right, v down, origin at the top-left pixel's centre);\n"
        "# world_to_layout: 2x3 affine, (u, v) = A (x, y, 1).\n")))
    return [out / f for f in FILES] + extra
