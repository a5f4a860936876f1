"""The floor plan a person would draw of a synthetic world: image, landmark marks, labels.

The plan is axis-aligned with the building and drawn at an unknown scale:
``(u, v) = A (x, y, 1)`` with ``A = [[su, 0, cu], [0, -sv, cv]]`` (u right,
v down, origin at the top-left pixel's centre). ``su = ku / r`` and
``sv = kv / r`` where ``r`` is the nominal m/px and ``ku, kv`` the per-axis
scale errors of the drawing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from mapcal.synth.world import Box, World

MARGIN = 0.5          # [m] white border around the building
WALL_GRAY = 25
FURNITURE_GRAY = 60   # filled furniture; dark enough for occupied_thresh 0.65
MARK_GRAY = 140       # landmark symbols
SHIFT = 4             # cv2 sub-pixel bits
FONT = cv2.FONT_HERSHEY_SIMPLEX


@dataclass(frozen=True)
class FloorPlan:
    """A rendered floor plan.

    Attributes
    ----------
    image : ndarray of uint8, shape (H, W)
        Gray image, row 0 = top; dark = walls / furniture.
    world_to_layout : ndarray of shape (2, 3)
        Affine from world (x, y, 1), metres, to layout pixels (u, v).
    nominal_resolution : float
        The m/px the plan claims (not its true scale).
    scale_error : tuple of 2 floats
        (ku - 1, kv - 1): relative error of the drawing's scale along u and v.
    changed : tuple of int
        Indices (into ``world.boxes``) of furniture drawn moved or left out.
    moves : tuple of tuple
        (box index, dx, dy) in metres for moved pieces; (index, nan, nan) if left out.
    """

    image: np.ndarray
    world_to_layout: np.ndarray
    nominal_resolution: float
    scale_error: tuple[float, float]
    changed: tuple[int, ...]
    moves: tuple[tuple[int, float, float], ...]

    def to_pixel(self, xy: np.ndarray) -> np.ndarray:
        """Layout pixel coordinates (N, 2) of world positions (N, 2), metres."""
        xy = np.asarray(xy, dtype=float)
        return xy @ self.world_to_layout[:, :2].T + self.world_to_layout[:, 2]


def plan_affine(world: World, resolution: float, ku: float, kv: float) -> tuple[np.ndarray, int, int]:
    """World -> layout affine and image size (width, height) for the given scale errors."""
    su, sv = ku / resolution, kv / resolution
    a = np.array([[su, 0.0, MARGIN * su - 0.5], [0.0, -sv, (world.height + MARGIN) * sv - 0.5]])
    width = int(math.ceil((world.width + 2 * MARGIN) * su))
    height = int(math.ceil((world.height + 2 * MARGIN) * sv))
    return a, width, height


def render_plan(world: World, kind: str, resolution: float, lights: np.ndarray,
                rng: np.random.Generator) -> FloorPlan:
    """Draw the plan: walls, furniture with its text, landmark marks.

    Parameters
    ----------
    world : World
    kind : {"blueprint", "floormap"}
        ``blueprint``: scale error < 1 %, crisp lines. ``floormap``: per-axis
        scale error 3-15 %, two room furniture pieces moved by 0.3-0.7 m and one
        left out, thicker anti-aliased walls, blur and gray noise.
    resolution : float
        Nominal m/px.
    lights : ndarray of shape (L, 2)
        Light positions, metres; marked with a ring, a cross and ``L<id>``.
    rng : numpy.random.Generator

    Returns
    -------
    FloorPlan
    """
    rough = kind == "floormap"
    if rough:
        ku, kv = 1.0 + rng.choice([-1.0, 1.0], 2) * rng.uniform(0.03, 0.15, 2)
    else:
        ku, kv = 1.0 + rng.uniform(-0.008, 0.008, 2)
    a, width, height = plan_affine(world, resolution, float(ku), float(kv))
    img: np.ndarray = np.full((height, width), 255, dtype=np.uint8)
    line = cv2.LINE_AA if rough else cv2.LINE_8
    movable = [i for i, b in enumerate(world.boxes)
               if b.kind in ("table", "cabinet", "bench") and b.text != "TEST BENCH"
               or (b.kind == "desk" and not b.text)]
    moves: list[tuple[int, float, float]] = []
    if rough and movable:
        pick = rng.permutation(movable)[:3]
        for j, i in enumerate(pick):
            if j == 2:
                moves.append((int(i), math.nan, math.nan))
            else:
                ang = rng.uniform(0, 2 * math.pi)
                dist = rng.uniform(0.3, 0.7)
                moves.append((int(i), dist * math.cos(ang), dist * math.sin(ang)))
    moved = {i: (dx, dy) for i, dx, dy in moves}
    wall_extra = int(rng.integers(1, 3)) if rough else 0
    fp = FloorPlan(img, a, resolution, (float(ku - 1), float(kv - 1)),
                   tuple(sorted(moved)), tuple(moves))
    for i, b in enumerate(world.boxes):
        if not b.on_plan:
            continue
        dx, dy = moved.get(i, (0.0, 0.0))
        if math.isnan(dx):
            continue
        poly = fp.to_pixel(np.array([[b.x0 + dx, b.y0 + dy], [b.x1 + dx, b.y0 + dy],
                                     [b.x1 + dx, b.y1 + dy], [b.x0 + dx, b.y1 + dy]]))
        _draw_box(img, b, poly, line, wall_extra)
    for k, xy in enumerate(lights):
        _draw_light(img, fp.to_pixel(xy[None, :])[0], 0.25 * a[0, 0], str(k + 1), line)
    for p in world.places:
        if p.id.startswith("R") and p.name != "Meeting room":
            box = p.region
            mid = fp.to_pixel(np.array([[(box[0] + box[2]) / 2, (box[1] + box[3]) / 2]]))[0]
            _put_text(img, f"{p.id} {p.name}", mid, 0.7 * (box[2] - box[0]) * a[0, 0],
                      0.25 * abs(a[1, 1]), WALL_GRAY, line)
    if rough:
        img = cv2.GaussianBlur(img, (0, 0), 0.6)
        noise = rng.normal(0.0, 2.0, img.shape)
        img = np.clip(img.astype(float) + noise, 0, 255).astype(np.uint8)
    img.setflags(write=False)
    return FloorPlan(img, a, resolution, fp.scale_error, fp.changed, fp.moves)


def _draw_box(img: np.ndarray, b: Box, poly: np.ndarray, line: int, wall_extra: int) -> None:
    """Fill one obstacle (in place on the plan being drawn) and write its text."""
    pts = [np.round(poly * (1 << SHIFT)).astype(np.int32)]   # one polygon, fixed point
    if b.kind in ("wall", "pillar", "partition"):
        cv2.fillPoly(img, pts, WALL_GRAY, line, SHIFT)
        if wall_extra and b.kind == "wall":
            cv2.polylines(img, pts, True, WALL_GRAY, wall_extra, line, SHIFT)
        return
    cv2.fillPoly(img, pts, FURNITURE_GRAY, line, SHIFT)
    cv2.polylines(img, pts, True, 0, 1, line, SHIFT)
    if b.text:
        lo, hi = poly.min(axis=0), poly.max(axis=0)
        _put_text(img, b.text, (lo + hi) / 2, 0.85 * (hi[0] - lo[0]), 0.6 * (hi[1] - lo[1]),
                  255, line)


def _put_text(img: np.ndarray, text: str, centre: np.ndarray, max_w: float, max_h: float,
              gray: int, line: int) -> None:
    """Write ``text`` centred at ``centre`` (u, v), as large as fits in max_w x max_h pixels."""
    (tw, th), _ = cv2.getTextSize(text, FONT, 1.0, 1)
    scale = min(max_w / tw, max_h / th, 1.2)
    if scale * th < 5:
        return
    (tw, th), _ = cv2.getTextSize(text, FONT, scale, 1)
    org = (int(round(centre[0] - tw / 2)), int(round(centre[1] + th / 2)))
    cv2.putText(img, text, org, FONT, scale, int(gray), 1, line)


def _draw_light(img: np.ndarray, uv: np.ndarray, radius: float, name: str, line: int) -> None:
    """A light symbol: ring, cross through the exact position, and its id beside it."""
    c = tuple(int(v) for v in np.round(uv * (1 << SHIFT)))
    r = int(round(radius * (1 << SHIFT)))
    cv2.circle(img, c, r, MARK_GRAY, 1, line, SHIFT)
    for d in ((1, 0), (0, 1)):
        p0 = (c[0] - d[0] * r, c[1] - d[1] * r)
        p1 = (c[0] + d[0] * r, c[1] + d[1] * r)
        cv2.line(img, p0, p1, MARK_GRAY, 1, line, SHIFT)
    _put_text(img, f"L{name}", uv + np.array([1.6 * radius + 6, -radius]), 40, 12, MARK_GRAY, line)
