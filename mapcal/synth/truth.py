"""Ground truth of a scenario: wall / furniture corners and the ``ground_truth.yaml`` mapping."""

from __future__ import annotations

import math
from typing import Any

import cv2
import numpy as np

from mapcal.synth.floorplan import FloorPlan
from mapcal.synth.streams import SE2
from mapcal.synth.world import World

MIN_RETURNS = 5  # lidar returns near a corner for it to count as observed
MAX_CORNERS = 2000  # keeps ground_truth.yaml well under mapcal's 1 MiB YAML limit


def union_corners(world: World, solid: np.ndarray, truth_res: float, exclude: set[int],
                  start: np.ndarray, seen: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """Corners of the drawn obstacles' union that face reachable floor and that the lidar saw.

    A box corner is a corner of the union when exactly one or three of the four
    points diagonally 1.5 cells away are occupied; it faces the floor when one
    of its free diagonal points lies in the free region connected to ``start``;
    it was seen when at least MIN_RETURNS lidar returns fell within 3 cells of it.

    Parameters
    ----------
    world : World
    solid : ndarray of bool, shape (H, W)
        Truth raster of the drawn obstacles (no chairs), row 0 = bottom.
    truth_res : float
        Cell size of ``solid`` and ``seen``, metres.
    exclude : set of int
        Box indices left out (furniture drawn moved or not at all on the plan).
    start : ndarray of shape (2,)
        A point of the robot's free space, metres.
    seen : ndarray of int, shape (H, W)
        Number of true lidar returns per cell.

    Returns
    -------
    corners : ndarray of shape (K, 2)
        World positions, metres (unique, in box order; at most MAX_CORNERS,
        evenly thinned beyond).
    kinds : list of str
        Kind of the box each corner came from.
    """
    pts, kinds = [], []
    for i, b in enumerate(world.boxes):
        if i in exclude or not b.on_plan:
            continue
        for x, y in ((b.x0, b.y0), (b.x1, b.y0), (b.x1, b.y1), (b.x0, b.y1)):
            pts.append((x, y))
            kinds.append(b.kind)
    xy = np.asarray(pts, dtype=float)
    _, first = np.unique(np.round(xy, 4), axis=0, return_index=True)
    first = np.sort(first)
    xy, kinds = xy[first], [kinds[i] for i in first]
    h, w = solid.shape
    n_lab, lab = cv2.connectedComponents((~solid).astype(np.uint8), connectivity=4)
    sr, sc = (np.clip(np.floor(start[::-1] / truth_res).astype(int), 0, [h - 1, w - 1]))
    floor = lab == lab[sr, sc]
    d = 1.5 * truth_res
    occ_n = np.zeros(len(xy), dtype=int)
    faces = np.zeros(len(xy), dtype=bool)
    for ox, oy in ((d, d), (-d, d), (-d, -d), (d, -d)):
        r = np.clip(np.floor((xy[:, 1] + oy) / truth_res).astype(int), 0, h - 1)
        c = np.clip(np.floor((xy[:, 0] + ox) / truth_res).astype(int), 0, w - 1)
        occ_n += solid[r, c]
        faces |= floor[r, c]
    seen_wide = cv2.boxFilter(seen.astype(np.float32), -1, (7, 7), normalize=False) >= MIN_RETURNS
    r = np.clip(np.floor(xy[:, 1] / truth_res).astype(int), 0, h - 1)
    c = np.clip(np.floor(xy[:, 0] / truth_res).astype(int), 0, w - 1)
    keep = np.flatnonzero(((occ_n == 1) | (occ_n == 3)) & faces & seen_wide[r, c])
    if len(keep) > MAX_CORNERS:      # evenly thinned, deterministic
        keep = keep[np.linspace(0, len(keep) - 1, MAX_CORNERS).round().astype(int)]
    return xy[keep], [kinds[i] for i in keep]


def _r(v: Any, nd: int = 6) -> Any:
    """Round floats (and lists of floats) for stable, readable YAML."""
    if isinstance(v, (list, tuple, np.ndarray)):
        return [_r(x, nd) for x in v]
    return round(float(v), nd)


def ground_truth(*, world: World, plan: FloorPlan, world_to_slam: SE2, time_offset: float,
                 lights: np.ndarray, light_height: float, corners: np.ndarray,
                 corner_kinds: list[str], start_pose: np.ndarray, extra: dict[str, Any]) -> dict[str, Any]:
    """The ``ground_truth.yaml`` mapping (docs/formats.md keys first, then details).

    Parameters
    ----------
    world, plan : World, FloorPlan
    world_to_slam : SE2
        World-frame pose -> SLAM-frame pose.
    time_offset : float
        VLP clock minus SLAM clock, seconds.
    lights : ndarray of shape (L, 2)
        Light positions, metres (ids 1..L).
    corners : ndarray of shape (K, 2)
        Corner positions, metres, world frame.
    start_pose : ndarray of shape (3,)
        Robot start pose in the world (x, y, yaw).
    extra : dict
        Further keys (generator parameters, statistics).

    Returns
    -------
    dict
    """
    a = plan.world_to_layout
    labels = {}
    for p in world.places:
        xy = np.asarray(p.xy)[None, :]
        labels[p.id] = {
            "world": _r(xy[0]), "slam": _r(world_to_slam.apply(xy)[0]),
            "layout_px": _r(plan.to_pixel(xy)[0], 3),
            "yaw": _r(p.yaw), "name": p.name,
            "region_world": _r(p.region),
        }
    corner_list = [
        {"world": _r(w), "slam": _r(s), "layout_px": _r(px, 3), "kind": k}
        for w, s, px, k in zip(corners, world_to_slam.apply(corners), plan.to_pixel(corners),
                               corner_kinds, strict=True)
    ]
    landmarks = {
        i + 1: {"world": _r([x, y, light_height]), "slam": _r(world_to_slam.apply(np.array([x, y]))),
                "layout_px": _r(plan.to_pixel(np.array([[x, y]]))[0], 3)}
        for i, (x, y) in enumerate(lights)
    }
    changed = []
    for i, dx, dy in plan.moves:
        b = world.boxes[i]
        changed.append({"kind": b.kind, "world_box": _r([b.x0, b.y0, b.x1, b.y1]),
                        "moved_m": None if math.isnan(dx) else _r([dx, dy])})
    truth: dict[str, Any] = {
        "world_to_slam": world_to_slam.as_dict(),
        "time_offset": round(float(time_offset), 6),
        "labels": labels,
        "corners": corner_list,
        "slam_to_world": world_to_slam.inverse().as_dict(),
        "world_to_layout": [_r(row, 9) for row in a],
        "layout_scale_error": _r(plan.scale_error, 9),
        "layout_true_resolution": _r([plan.nominal_resolution / (1 + plan.scale_error[0]),
                                      plan.nominal_resolution / (1 + plan.scale_error[1])], 9),
        "layout_changes": changed,
        "landmarks": landmarks,
        "start_pose_world": _r(start_pose),
        "building_size": _r([world.width, world.height]),
    }
    truth.update(extra)
    return truth
