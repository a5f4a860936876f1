"""The synthetic building: walls, rooms, corridors, cubicles as boxes in metres, and its raster.

World frame: metres, x right, y up; the building's outer walls span
``[0, width] x [0, height]``. Every obstacle is an axis-aligned box; a
:class:`Place` is a labelled spot (cubicle floor, room entrance, test bench).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

OUTER_WALL = 0.15  # [m] outer wall thickness
INNER_WALL = 0.12  # [m] interior wall thickness
PARTITION = 0.06   # [m] cubicle partition thickness
DESK_DEPTH = 0.65  # [m]
DOOR_WIDTH = 0.9   # [m]
OPENING_WIDTH = 1.4  # [m] openings between corridor and open office

#: Box kinds; the floor plan draws all but chairs and clutter (bins, plants, boxes).
KINDS = ("wall", "partition", "pillar", "desk", "table", "bench", "cabinet", "chair", "clutter")


@dataclass(frozen=True)
class Box:
    """An axis-aligned obstacle, world frame, metres.

    Attributes
    ----------
    x0, y0, x1, y1 : float
        Lower-left and upper-right corners, metres (x0 < x1, y0 < y1).
    kind : str
        One of :data:`KINDS`.
    text : str
        Text the floor plan writes on it (a label id or room name), or "".
    """

    x0: float
    y0: float
    x1: float
    y1: float
    kind: str
    text: str = ""

    @property
    def on_plan(self) -> bool:
        """Whether a person drawing the floor plan draws this box (not chairs and clutter)."""
        return self.kind not in ("chair", "clutter")

    @property
    def furniture(self) -> bool:
        """Movable furniture (desks, tables, benches, cabinets, chairs)."""
        return self.kind in ("desk", "table", "bench", "cabinet", "chair")


@dataclass(frozen=True)
class Place:
    """A labelled place, world frame.

    Attributes
    ----------
    id, name : str
        Label id (``D49``) and human name (``Johnny's cubicle``).
    xy : tuple of 2 floats
        The spot a robot is sent to, metres (on free floor).
    yaw : float
        Heading to arrive with, radians, counter-clockwise from +x.
    region : tuple of 4 floats
        (x0, y0, x1, y1) of the cubicle / room / bench area the label names, metres.
    aliases : tuple of str
        Other names a query may use.
    """

    id: str
    name: str
    xy: tuple[float, float]
    yaw: float
    region: tuple[float, float, float, float]
    aliases: tuple[str, ...] = ()


@dataclass(frozen=True)
class World:
    """A building: obstacles, places and coverage points for the robot tour.

    Attributes
    ----------
    width, height : float
        Outer size, metres.
    boxes : tuple of Box
    places : tuple of Place
    coverage : ndarray of shape (K, 2)
        Points the tour should visit to map the floor (corridor, aisles, rooms), metres.
    light_spots : ndarray of shape (M, 2)
        Candidate light positions over open floor the tour passes (corridor, aisles), metres.
    """

    width: float
    height: float
    boxes: tuple[Box, ...]
    places: tuple[Place, ...]
    coverage: np.ndarray
    light_spots: np.ndarray


# --------------------------------------------------------------------------- generation
def build_world(rng: np.random.Generator, width: float, height: float) -> World:
    """Generate a random but plausible office floor.

    Layout: a band of rooms with doors along one long side, a corridor, a wall
    with openings, and an open-plan office with rows of cubicles (back to back
    islands, aisles, a test bench, pillars). The whole floor is mirrored in x
    and/or y at random.

    Parameters
    ----------
    rng : numpy.random.Generator
    width, height : float
        Outer size of the building, metres (>= 8 x 6).

    Returns
    -------
    World
    """
    t = OUTER_WALL
    boxes: list[Box] = [Box(0.0, 0.0, width, t, "wall"), Box(0.0, height - t, width, height, "wall"),
                        Box(0.0, 0.0, t, height, "wall"), Box(width - t, 0.0, width, height, "wall")]
    places: list[Place] = []
    coverage: list[tuple[float, float]] = []
    spots: list[tuple[float, float]] = []

    room_depth = float(np.clip(rng.uniform(0.22, 0.28) * height, 2.6, 4.5))
    corridor = float(rng.uniform(1.5, 1.9))
    y_rw0 = height - t - room_depth - INNER_WALL     # corridor wall, lower face
    y_ow1 = y_rw0 - corridor                          # office wall, upper face
    y_ow0 = y_ow1 - INNER_WALL
    y_corr = y_rw0 - corridor / 2

    _rooms(rng, width, t, y_rw0, height - t, boxes, places, coverage)
    _office_wall(rng, width, t, y_ow0, y_ow1, boxes)
    for x in np.linspace(t + 0.8, width - t - 0.8, max(2, int(round((width - 2 * t) / 3.0)))):
        coverage.append((float(x), y_corr))
        spots.append((float(x), y_corr))
    _open_office(rng, width, t, y_ow0, boxes, places, coverage, spots)

    boxes = _dedupe(boxes)
    boxes += _clutter(rng, width, height, boxes, places)
    world = World(width, height, tuple(boxes), tuple(places),
                  np.asarray(coverage, dtype=float), np.asarray(spots, dtype=float))
    return mirror_world(world, bool(rng.random() < 0.5), bool(rng.random() < 0.5))


def _rooms(rng: np.random.Generator, width: float, t: float, y_wall: float, y_top: float,
           boxes: list[Box], places: list[Place], coverage: list[tuple[float, float]]) -> None:
    """Rooms between the corridor wall (lower face ``y_wall``) and the top wall ``y_top``."""
    y0 = y_wall + INNER_WALL
    depth = y_top - y0
    span = width - 2 * t
    k = max(2, int(round(span / rng.uniform(4.0, 5.5))))
    w = 1.0 + 0.25 * rng.uniform(-1.0, 1.0, k)
    edges = t + np.concatenate([[0.0], np.cumsum(w / w.sum() * span)])
    door_x: list[float] = []
    kinds = ("meeting", "office", "lab", "storage")
    names = {"meeting": "Meeting room", "office": "Office", "lab": "Lab", "storage": "Store room"}
    for i in range(k):
        xa = edges[i] + (INNER_WALL / 2 if i > 0 else 0.0)
        xb = edges[i + 1] - (INNER_WALL / 2 if i < k - 1 else 0.0)
        if i < k - 1:
            boxes.append(Box(edges[i + 1] - INNER_WALL / 2, y0, edges[i + 1] + INNER_WALL / 2,
                             y_top, "wall"))
        dx = float(rng.uniform(xa + 0.75, xb - 0.75))
        door_x.append(dx)
        kind = kinds[int(rng.integers(len(kinds)))]
        rid = f"R{301 + i}"
        _room_furniture(rng, kind, rid, xa, y0, xb, y_top, dx, boxes)
        label_y = y0 + 0.6
        places.append(Place(rid, names[kind], (dx, label_y), math.pi / 2, (xa, y0, xb, y_top),
                            (names[kind].lower(),) if kind != "office" else ()))
        coverage.append((dx, label_y))
        coverage.append(((xa + xb) / 2, y0 + 0.5 * depth))
    # corridor wall with one door per room
    x = 0.0
    for dx in door_x:
        boxes.append(Box(x, y_wall, dx - DOOR_WIDTH / 2, y0, "wall"))
        x = dx + DOOR_WIDTH / 2
    boxes.append(Box(x, y_wall, width, y0, "wall"))


def _room_furniture(rng: np.random.Generator, kind: str, rid: str, xa: float, ya: float,
                    xb: float, yb: float, door_x: float, boxes: list[Box]) -> None:
    """Furniture of one room [xa, xb] x [ya, yb]; keeps the door zone (lower 1.0 m) free."""
    rw, rd = xb - xa, yb - ya
    cx = (xa + xb) / 2
    if kind == "meeting":
        tw = min(0.45 * rw, rw - 1.8)
        td = min(0.3 * rd, rd - 2.2)
        cy = ya + 1.0 + (rd - 1.0) / 2
        boxes.append(Box(cx - tw / 2, cy - td / 2, cx + tw / 2, cy + td / 2, "table",
                         f"{rid} MEETING"))
    elif kind == "office":
        n = 2 if rw > 3.4 else 1
        dw = min(1.4, (rw - 0.4) / n - 0.2)
        xs = np.linspace(xa + 0.2, xb - 0.2 - dw, n)
        for _j, x in enumerate(xs):
            boxes.append(Box(float(x), yb - 0.7, float(x) + dw, yb, "desk"))
    elif kind == "lab":
        boxes.append(Box(xa + 0.5, yb - 0.8, xb - 0.5, yb, "bench"))
        side_x = xa if door_x > cx else xb - 0.5
        boxes.append(Box(side_x, ya + 1.2, side_x + 0.5, min(ya + 2.4, yb - 1.0), "cabinet"))
    else:
        top = yb - 0.2
        boxes.append(Box(xa, ya + 1.2, xa + 0.5, top, "cabinet"))
        boxes.append(Box(xb - 0.5, ya + 1.2, xb, top, "cabinet"))


def _office_wall(rng: np.random.Generator, width: float, t: float, y0: float, y1: float,
                 boxes: list[Box]) -> None:
    """The wall between corridor and open office, with 2-3 wide openings."""
    n = 3 if width >= 16 else 2
    seg = np.linspace(t + 0.4, width - t - 0.4, n + 1)
    x = 0.0
    for i in range(n):
        lo, hi = seg[i], seg[i + 1]
        c = float(rng.uniform(lo + 0.25 * (hi - lo), hi - 0.25 * (hi - lo)))
        boxes.append(Box(x, y0, c - OPENING_WIDTH / 2, y1, "wall"))
        x = c + OPENING_WIDTH / 2
    boxes.append(Box(x, y0, width, y1, "wall"))


def _open_office(rng: np.random.Generator, width: float, t: float, y_top: float,
                 boxes: list[Box], places: list[Place], coverage: list[tuple[float, float]],
                 spots: list[tuple[float, float]]) -> None:
    """Rows of cubicles between the bottom wall (inner face ``t``) and ``y_top``."""
    cd = float(rng.uniform(1.6, 1.9))    # cubicle depth
    aisle = float(rng.uniform(1.2, 1.5))
    side = float(rng.uniform(1.1, 1.4))  # side / cross aisles
    rows: list[tuple[float, int]] = []   # (y of the back, +1 opens up / -1 opens down)
    y = t
    if y_top - t >= cd + aisle:
        rows.append((t, +1))
        y = t + cd
    aisle_y: list[float] = []
    while y + 2 * aisle + 2 * cd <= y_top + 1e-9:
        aisle_y.append(y + aisle / 2)
        rows.append((y + aisle + cd, -1))
        rows.append((y + aisle + cd, +1))
        y += aisle + 2 * cd
    aisle_y.append((y + y_top) / 2)
    x_lo, x_hi = t + side, width - t - side
    segments = [(x_lo, x_hi)]
    if x_hi - x_lo > 10.0:
        mid = (x_lo + x_hi) / 2 + float(rng.uniform(-1.0, 1.0))
        segments = [(x_lo, mid - side / 2), (mid + side / 2, x_hi)]
    cw = float(rng.uniform(1.9, 2.3))
    slots: list[tuple[float, float, float, int]] = []  # (x0, x1, y_back, facing)
    for yb, facing in rows:
        for lo, hi in segments:
            n = int((hi - lo) // cw)
            off = lo + (hi - lo - n * cw) / 2
            slots += [(off + j * cw, off + (j + 1) * cw, yb, facing) for j in range(n)]
    bench = [s for s in slots if s[2] == t][-2:] if rows and rows[0][0] == t else slots[-2:]
    cubicles = [s for s in slots if s not in bench]
    ids = _cubicle_ids(rng, len(cubicles))
    for (x0, x1, yb, facing), cid in zip(cubicles, ids, strict=True):
        _cubicle(rng, x0, x1, yb, facing, cd, against_wall=yb == t, cid=cid, boxes=boxes,
                 places=places)
    if bench:
        x0, x1 = min(s[0] for s in bench), max(s[1] for s in bench)
        yb, facing = bench[0][2], bench[0][3]
        far = yb + facing * 0.8
        boxes.append(Box(x0 + 0.1, min(yb, far), x1 - 0.1, max(yb, far), "bench", "TEST BENCH"))
        places.append(Place("TB", "Test bench", ((x0 + x1) / 2, yb + facing * 1.4),
                            -facing * math.pi / 2, (x0, min(yb, yb + facing * cd), x1,
                                                    max(yb, yb + facing * cd)),
                            ("test bench", "bench")))
    # pillars engaged in the side walls beside the cubicle islands
    for yb, facing in rows:
        if facing == -1:
            s = float(rng.uniform(0.3, 0.45))
            boxes.append(Box(t, yb - s / 2, t + s, yb + s / 2, "pillar"))
            boxes.append(Box(width - t - s, yb - s / 2, width - t, yb + s / 2, "pillar"))
    n_pts = max(2, int(round((width - 2 * t) / 3.0)))
    for ay in aisle_y:
        coverage += [(float(x), ay) for x in np.linspace(t + side / 2, width - t - side / 2, n_pts)]
        spots += [(float(x), ay) for x in np.linspace(x_lo + 0.3, x_hi - 0.3, n_pts)]
    for lo, _hi in segments[1:]:
        coverage.append((lo - side / 2, (t + y_top) / 2))


def _cubicle_ids(rng: np.random.Generator, n: int) -> list[str]:
    """Ids in slot order: B01..B13 with the pair D49, D50 at a random place (thesis ids)."""
    if n < 2:
        return ["D49"][:n]
    b_count = n - 2
    b_ids = [f"B{i:02d}" for i in range(1, b_count + 1)]
    j = int(rng.integers(0, b_count + 1))
    return b_ids[:j] + ["D49", "D50"] + b_ids[j:]


_NAMES = {"D49": ("Johnny's cubicle", ("johnny",)), "D50": ("Frederick's cubicle", ("frederick",))}


def _cubicle(rng: np.random.Generator, x0: float, x1: float, yb: float, facing: int, cd: float,
             *, against_wall: bool, cid: str, boxes: list[Box], places: list[Place]) -> None:
    """One cubicle: back and side partitions, a desk along the back, a chair, its label."""
    p = PARTITION
    y_open = yb + facing * cd
    ylo, yhi = min(yb, y_open), max(yb, y_open)
    if not against_wall:
        boxes.append(Box(x0 - p / 2, yb - p / 2, x1 + p / 2, yb + p / 2, "partition"))
    boxes.append(Box(x0 - p / 2, ylo, x0 + p / 2, yhi, "partition"))
    boxes.append(Box(x1 - p / 2, ylo, x1 + p / 2, yhi, "partition"))
    back = yb + facing * (0.0 if against_wall else p / 2)
    front = back + facing * DESK_DEPTH
    boxes.append(Box(x0 + p / 2, min(back, front), x1 - p / 2, max(back, front), "desk", cid))
    left = bool(rng.random() < 0.5)
    cx = x0 + p / 2 + 0.12 if left else x1 - p / 2 - 0.57
    c0 = front + facing * 0.05
    c1 = c0 + facing * 0.45
    boxes.append(Box(cx, min(c0, c1), cx + 0.45, max(c0, c1), "chair"))
    name, aliases = _NAMES.get(cid, (f"Cubicle {cid}", ()))
    label = ((x0 + x1) / 2, (front + y_open) / 2)
    places.append(Place(cid, name, label, -facing * math.pi / 2,
                        (x0 + p / 2, min(back, y_open), x1 - p / 2, max(back, y_open)), aliases))


def _clutter(rng: np.random.Generator, width: float, height: float, boxes: list[Box],
             places: list[Place]) -> list[Box]:
    """Small objects against the outer walls (bins, plants, boxes) that no floor plan shows.

    Candidates keep 0.5 m from every other obstacle except the wall they stand
    against, and 1.2 m from every labelled place, so doors, openings and
    aisles stay passable.
    """
    t = OUTER_WALL
    n = int(rng.integers(4, 9)) * max(1, int(round(width * height / 300.0)))
    out: list[Box] = []
    others = [b for b in boxes if b.kind != "wall" or not _is_outer(b, width, height)]
    for _ in range(6 * n):
        if len(out) >= n:
            break
        s = float(rng.uniform(0.2, 0.45))
        side = int(rng.integers(4))
        if side in (0, 1):
            x = float(rng.uniform(t + 0.5, width - t - 0.5 - s))
            y = t if side == 0 else height - t - s
        else:
            y = float(rng.uniform(t + 0.5, height - t - 0.5 - s))
            x = t if side == 2 else width - t - s
        cand = Box(x, y, x + s, y + s, "clutter")
        if any(_gap(cand, b) < 0.5 for b in others + out):
            continue
        if any(math.hypot(p.xy[0] - (x + s / 2), p.xy[1] - (y + s / 2)) < 1.2 for p in places):
            continue
        out.append(cand)
    return out


def _is_outer(b: Box, width: float, height: float) -> bool:
    """True for the four outer walls."""
    return (b.x1 - b.x0 >= width - 1e-9) or (b.y1 - b.y0 >= height - 1e-9)


def _gap(a: Box, b: Box) -> float:
    """Distance between two boxes, metres (0 when they touch or overlap)."""
    dx = max(b.x0 - a.x1, a.x0 - b.x1, 0.0)
    dy = max(b.y0 - a.y1, a.y0 - b.y1, 0.0)
    return math.hypot(dx, dy)


def _dedupe(boxes: list[Box]) -> list[Box]:
    """Drop repeated boxes (shared partitions), keeping the first; order is preserved."""
    seen: set[tuple[float, ...]] = set()
    out = []
    for b in boxes:
        key = tuple(round(v, 6) for v in (b.x0, b.y0, b.x1, b.y1))
        if key not in seen and b.x1 - b.x0 > 1e-6 and b.y1 - b.y0 > 1e-6:
            seen.add(key)
            out.append(b)
    return out


def mirror_world(world: World, flip_x: bool, flip_y: bool) -> World:
    """Mirror the whole floor in x (x -> width - x) and/or y; a new World."""
    if not (flip_x or flip_y):
        return world
    w, h = world.width, world.height

    def fx(a: float, b: float) -> tuple[float, float]:
        return (w - b, w - a) if flip_x else (a, b)

    def fy(a: float, b: float) -> tuple[float, float]:
        return (h - b, h - a) if flip_y else (a, b)

    boxes = []
    for b in world.boxes:
        x0, x1 = fx(b.x0, b.x1)
        y0, y1 = fy(b.y0, b.y1)
        boxes.append(replace(b, x0=x0, y0=y0, x1=x1, y1=y1))
    places = []
    for p in world.places:
        x = w - p.xy[0] if flip_x else p.xy[0]
        y = h - p.xy[1] if flip_y else p.xy[1]
        yaw = p.yaw
        if flip_x:
            yaw = math.pi - yaw
        if flip_y:
            yaw = -yaw
        yaw = math.atan2(math.sin(yaw), math.cos(yaw))
        rx0, rx1 = fx(p.region[0], p.region[2])
        ry0, ry1 = fy(p.region[1], p.region[3])
        places.append(replace(p, xy=(x, y), yaw=yaw, region=(rx0, ry0, rx1, ry1)))

    def pts(a: np.ndarray) -> np.ndarray:
        out = a.copy()
        if flip_x:
            out[:, 0] = w - out[:, 0]
        if flip_y:
            out[:, 1] = h - out[:, 1]
        return out

    return World(w, h, tuple(boxes), tuple(places), pts(world.coverage), pts(world.light_spots))


# --------------------------------------------------------------------------- raster
def rasterize(world: World, resolution: float, *, include_unplanned: bool = True) -> np.ndarray:
    """Occupied cells of the world at ``resolution``.

    Parameters
    ----------
    world : World
    resolution : float
        Cell size, metres.
    include_unplanned : bool
        Rasterise chairs and clutter too (the lidar sees them; the plan does not).

    Returns
    -------
    ndarray of bool, shape (ceil(height / res), ceil(width / res))
        True = occupied. OccupancyGrid order: row 0 is the bottom, cell (r, c)
        has its centre at ((c + 0.5) res, (r + 0.5) res).
    """
    rows = int(math.ceil(world.height / resolution - 1e-9))
    cols = int(math.ceil(world.width / resolution - 1e-9))
    occ = np.zeros((rows, cols), dtype=bool)
    for b in world.boxes:
        if not (b.on_plan or include_unplanned):
            continue
        c0, c1 = (int(math.ceil(v / resolution - 0.5)) for v in (b.x0, b.x1))
        r0, r1 = (int(math.ceil(v / resolution - 0.5)) for v in (b.y0, b.y1))
        occ[max(r0, 0):max(r1, r0 + 1), max(c0, 0):max(c1, c0 + 1)] = True
    return occ
