"""Labels: labels.yaml round trip, layout -> map transform, snapping off furniture."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mapcal.errors import InputError, MapcalError, PlanningError
from mapcal.gridmap import OccupancyMap
from mapcal.ids import id_key, id_text
from mapcal.semantic.labels import Label, labels_to_map, load_labels, save_labels, snap_to_free


@dataclass(frozen=True)
class LayoutLabel:
    """Stand-in with the fields of mapcal.layout.LayoutLabel."""

    id: str
    name: str | None
    pixel: tuple[float, float]
    yaw_deg: float | None = None
    aliases: tuple[str, ...] = ()


# ------------------------------------------------------------------ labels.yaml


def test_round_trip_keeps_every_field(tmp_path: Path, office_labels: list[Label]) -> None:
    path = save_labels(office_labels, tmp_path / "labels.yaml")
    assert load_labels(path) == office_labels
    text = path.read_text(encoding="utf-8")
    assert text.startswith("frame: map\n")


_names = st.text(st.characters(blacklist_categories=("Cs", "Cc")), min_size=1, max_size=12).filter(
    lambda s: s.strip() == s and s != "")


def _is_stored_id(text: str) -> bool:
    """True for text already in the id rule's stored form (so it reads back unchanged)."""
    try:
        return id_text(text) == text
    except InputError:
        return False   # normalises to nothing: the reader refuses it (tested below)


#: Ids as a labels file holds them: in the stored form, and distinct by the rule's key
#: (unique_by below), so no draw is an id pair the reader refuses as "the same id".
_ids = _names.filter(_is_stored_id)
_floats = st.floats(-1e6, 1e6, allow_nan=False)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(_ids, _names, _floats, _floats,
                          st.one_of(st.none(), st.floats(-3.14159, 3.14159)),
                          st.lists(_names, max_size=3)),
                min_size=0, max_size=5, unique_by=lambda t: id_key(t[0])))
def test_round_trip_property(tmp_path_factory: pytest.TempPathFactory, rows: list) -> None:
    labels = [Label(i, n, x, y, yaw, tuple(a)) for i, n, x, y, yaw, a in rows]
    path = save_labels(labels, tmp_path_factory.mktemp("rt") / "labels.yaml")
    assert load_labels(path) == labels


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("frame: odom\nlabels: []\n", "'frame' must be 'map'"),
        ("frame: map\nlabels: {a: 1}\n", "'labels' must be a list"),
        ("labels:\n  - {name: x, pose: [0, 0]}\n", "missing 'id'"),
        ("labels:\n  - {id: A, pose: [0]}\n", "labels[0].pose"),
        ("labels:\n  - {id: A, pose: [0, .nan]}\n", "pose[1]"),
        ("labels:\n  - {id: A, pose: [0, 0, yes]}\n", "pose[2]"),
        ("labels:\n  - {id: A, pose: [0, 0], colour: red}\n", "unknown key"),
        ("labels:\n  - {id: A, pose: [0, 0]}\n  - {id: A, pose: [1, 1]}\n", "repeats"),
        ("labels:\n  - {id: D49, pose: [0, 0]}\n  - {id: d49, pose: [1, 1]}\n", "ignoring case"),
        ("labels:\n  - {id: \"\\u200b\", pose: [0, 0]}\n", "empty once spaces"),
        ("labels:\n  - {id: A, pose: [0, 0], aliases: [[x]]}\n", "aliases[0]"),
        ("- just a list\n", "labels"),
        (": : :\n", "labels"),
    ],
)
def test_bad_labels_file_names_the_field(tmp_path: Path, text: str, needle: str) -> None:
    p = tmp_path / "labels.yaml"
    p.write_text(text, encoding="utf-8")
    with pytest.raises(MapcalError) as err:
        load_labels(p)
    assert needle in str(err.value)


def test_missing_labels_file(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="not found"):
        load_labels(tmp_path / "nope.yaml")


def test_yaw_is_wrapped_and_two_element_pose_has_no_yaw(tmp_path: Path) -> None:
    p = tmp_path / "labels.yaml"
    p.write_text("frame: map\nlabels:\n  - {id: 7, pose: [1, 2, 7.0]}\n  - {id: B, pose: [3, 4]}\n")
    a, b = load_labels(p)
    assert a.id == "7" and a.name == "7"
    assert a.yaw == pytest.approx(7.0 - 2 * math.pi)
    assert b.yaw is None


# ------------------------------------------------------------------ layout -> map


def _affine(theta: float, sx: float, sy: float, tx: float, ty: float) -> np.ndarray:
    """Map = R(theta) @ diag(sx, -sy) @ (u, v) + t: v points down on the plan, y up in the map."""
    c, s = math.cos(theta), math.sin(theta)
    lin = np.array([[c, -s], [s, c]]) @ np.diag([sx, -sy])
    return np.block([[lin, np.array([[tx], [ty]])], [np.zeros((1, 2)), np.ones((1, 1))]])


@pytest.mark.parametrize(
    ("theta", "sx", "sy", "yaw_deg", "expected_yaw"),
    [
        (0.0, 0.05, 0.05, 90.0, math.pi / 2),            # "up" on screen is +y
        (0.0, 0.05, 0.05, 0.0, 0.0),                     # +u is +x
        (0.0, 0.05, 0.05, -90.0, -math.pi / 2),          # "down" on screen is -y
        (math.pi / 2, 0.05, 0.05, 90.0, math.pi),        # plan turned 90 deg: up -> -x
        (math.pi / 2, 0.05, 0.05, 0.0, math.pi / 2),     # +u -> +y
        (0.0, 0.10, 0.05, 45.0, math.atan2(0.05, 0.10)),  # per-axis scale bends the diagonal
        (math.pi / 2, 0.10, 0.05, 45.0, math.atan2(0.05, 0.10) + math.pi / 2),
    ],
)
def test_heading_turns_with_the_transform(theta: float, sx: float, sy: float,
                                         yaw_deg: float, expected_yaw: float) -> None:
    mat = _affine(theta, sx, sy, 2.0, -1.0)
    (lab,) = labels_to_map([LayoutLabel("D49", "Johnny", (100.0, 40.0), yaw_deg)], mat)
    assert math.cos(lab.yaw - expected_yaw) == pytest.approx(1.0, abs=1e-12)


def test_positions_through_a_known_transform() -> None:
    # 90 deg rotation, 0.1 m/px along u, 0.05 m/px along v, translation (2, -1):
    # (u, v) -> R90 @ (0.1 u, -0.05 v) + t = (0.05 v + 2, 0.1 u - 1)
    mat = _affine(math.pi / 2, 0.10, 0.05, 2.0, -1.0)
    src = [LayoutLabel("A", None, (10.0, 20.0), None, ("a",)), LayoutLabel("B", "Bee", (0.0, 0.0))]
    a, b = labels_to_map(src, mat)
    assert (a.x, a.y) == pytest.approx((0.05 * 20 + 2.0, 0.1 * 10 - 1.0))
    assert (b.x, b.y) == pytest.approx((2.0, -1.0))
    assert a.yaw is None and a.name == "A" and a.aliases == ("a",) and b.name == "Bee"


@pytest.mark.parametrize("bad", [np.eye(2), np.zeros((3, 3)), [[1, 0, 0], [0, 1, 0], [1, 0, 1]],
                                 [[np.nan, 0, 0], [0, 1, 0], [0, 0, 1]]])
def test_bad_transform_is_an_input_error(bad: object) -> None:
    with pytest.raises(InputError, match="layout_to_map"):
        labels_to_map([LayoutLabel("A", None, (1.0, 1.0))], bad)


def test_bad_layout_label_pixel() -> None:
    with pytest.raises(InputError, match="'A'.pixel"):
        labels_to_map([LayoutLabel("A", None, (1.0, float("inf")))], np.eye(3))


# ------------------------------------------------------------------ snapping


def _reference_acceptable(occ_map: OccupancyMap, clearance: float) -> np.ndarray:
    """Free cells farther than ``clearance`` from any obstacle, via cv2 (independent of scipy)."""
    grid = occ_map.to_occupancy_grid()
    not_obstacle = (grid <= 0).astype(np.uint8)
    dist = cv2.distanceTransform(not_obstacle, cv2.DIST_L2, cv2.DIST_MASK_PRECISE) * occ_map.resolution
    return (grid == 0) & (dist > clearance + 1e-6)


def test_label_on_desk_moves_to_nearest_reachable_free_cell(office_map: OccupancyMap,
                                                            office_labels: list[Label]) -> None:
    clearance = 0.105
    moved, notes = snap_to_free(office_labels, office_map, clearance)
    assert moved[1:] == office_labels[1:]           # labels already in free space stay put
    d49 = moved[0]
    assert (d49.id, d49.name, d49.yaw, d49.aliases) == ("D49", "Johnny's cubicle",
                                                       office_labels[0].yaw, ("johnny",))
    ok = _reference_acceptable(office_map, clearance)
    r, c = office_map.map_to_cell(np.array([[d49.x, d49.y]]))[0]
    assert ok[r, c]
    # nearest acceptable cell in room 1 (the desk is in room 1; the corridor is farther)
    rr, cc = np.nonzero(ok)
    centres = office_map.cell_to_map(np.stack([rr, cc], axis=1))
    best = np.min(np.hypot(centres[:, 0] - office_labels[0].x, centres[:, 1] - office_labels[0].y))
    got = math.hypot(d49.x - office_labels[0].x, d49.y - office_labels[0].y)
    assert got == pytest.approx(best, abs=1e-9)
    assert len(notes) == 1 and notes[0].startswith("D49 (Johnny's cubicle): moved")
    assert "in an obstacle" in notes[0]


def test_snap_prefers_the_reachable_region(office_map: OccupancyMap) -> None:
    # on the store room's wall: the closed room's inside is nearer (3 cells with clearance)
    # than the room outside (4 cells), but unreachable
    lab = Label("S1", "Store", 7.58, 4.0)   # col 171.6 -> just left of the store wall at col 180
    on_wall = Label("S2", "Store wall", -1.0 + 181 * 0.05, -0.5 + 100.5 * 0.05)
    moved, notes = snap_to_free([lab, on_wall], office_map, 0.105)
    assert moved[0] == lab
    assert len(notes) == 1 and notes[0].startswith("S2 (Store wall): moved")
    r, c = office_map.map_to_cell(np.array([[moved[1].x, moved[1].y]]))[0]
    assert c < 180   # outside the closed store room (its inside starts at col 182)


def test_label_in_closed_pocket_is_reported_not_moved(office_map: OccupancyMap) -> None:
    inside = Label("S3", "In the store", -1.0 + 189 * 0.05, -0.5 + 104 * 0.05)
    moved, notes = snap_to_free([inside], office_map, 0.105)
    assert moved == [inside]
    assert len(notes) == 1 and "not connected" in notes[0]


def _staircase_room(tmp_path: Path) -> OccupancyMap:
    """4 m x 4 m at 0.05 m, saved: a diamond room whose walls are one-cell diagonal staircases.

    The wall cells touch only at their corners: an 8-connected grouping joins the inside to
    the outside through them, but no planner step does (a diagonal step needs both side
    cells open), so the inside is closed off for any robot.
    """
    from mapcal.gridmap import load_map, save_map

    g = np.zeros((80, 80), np.int8)
    g[[0, -1], :] = g[:, [0, -1]] = 100
    rr, cc = np.mgrid[0:80, 0:80]
    g[np.abs(rr - 40) + np.abs(cc - 40) == 14] = 100
    save_map(OccupancyMap.from_occupancy_grid(g, 0.05, (0.0, 0.0, 0.0)), tmp_path / "room.yaml")
    return load_map(tmp_path / "room.yaml")


def test_label_behind_a_corner_touching_wall_is_reported_as_the_planners_see_it(tmp_path: Path) -> None:
    """Grouped as the planners step (4-connected): the label inside the staircase room is in a
    region of its own, the warning says so and names the map it was checked on; the route
    planner (zero-radius robot) agrees that it cannot be reached from the outside."""
    from mapcal.nav.costmap import InflationParams
    from mapcal.nav.ros_params import NavParams
    from mapcal.nav.route import plan_route

    occ = _staircase_room(tmp_path)
    inside, outside = Label("IN", "Inside", 2.025, 2.025), Label("OUT", "Outside", 0.5, 0.5)
    point = NavParams(costmap=InflationParams(robot_radius=0.0, footprint_padding=0.0,
                                              inflation_enabled=False))
    assert not plan_route(occ, (0.5, 0.5), (2.025, 2.025), params=point).reachable
    moved, notes = snap_to_free([inside, outside], occ, 0.0)
    assert moved == [inside, outside]
    assert len(notes) == 1 and notes[0].startswith("IN (Inside) at (2.025, 2.025)")
    assert "not connected" in notes[0] and f"of {tmp_path / 'room.yaml'}" in notes[0]
    _, named = snap_to_free([inside], occ, 0.0, map_name="the fused map (fused_map.yaml)")
    assert "main free region of the fused map (fused_map.yaml)" in named[0]


def test_label_outside_map_and_near_wall(office_map: OccupancyMap) -> None:
    far = Label("X", "Outside", -5.0, 1.0)
    close = Label("W", "Near wall", 0.0, -0.5 + 2 * 0.05 + 0.5 * 0.05)  # first free row above the wall
    moved, notes = snap_to_free([far, close], office_map, 0.105)
    ok = _reference_acceptable(office_map, 0.105)
    for lab in moved:
        r, c = office_map.map_to_cell(np.array([[lab.x, lab.y]]))[0]
        assert ok[r, c]
    assert "outside the map" in notes[0] and "closer than 0.105 m" in notes[1]


def test_snap_does_not_mutate_and_checks_clearance(office_map: OccupancyMap,
                                                   office_labels: list[Label]) -> None:
    before = office_map.image.copy()
    snap_to_free(office_labels, office_map, 0.2)
    assert np.array_equal(before, office_map.image)
    with pytest.raises(InputError, match="clearance"):
        snap_to_free(office_labels, office_map, -1.0)
    with pytest.raises(PlanningError, match="no free cell"):
        snap_to_free(office_labels, office_map, 5.0)
    assert snap_to_free([], office_map, 0.1) == ([], [])


_yaml_values = st.recursive(
    st.none() | st.booleans() | st.integers(-5, 5) | st.floats(allow_nan=True) | st.text(max_size=5),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(
        st.sampled_from(["id", "name", "pose", "aliases", "frame", "labels", "x"]), inner, max_size=4),
    max_leaves=12)


@settings(max_examples=300, deadline=None)
@given(st.one_of(_yaml_values, st.fixed_dictionaries({"frame": st.just("map"),
                                                      "labels": st.lists(_yaml_values, max_size=3)})))
def test_any_document_gives_labels_or_input_error(doc: object) -> None:
    from mapcal.semantic.labels import labels_from_mapping

    try:
        labels = labels_from_mapping(doc, "fuzz.yaml")
    except InputError as exc:
        assert str(exc).startswith("fuzz.yaml")
        return
    assert all(math.isfinite(lab.x) and math.isfinite(lab.y) for lab in labels)


def test_written_pose_always_has_three_numbers(tmp_path: Path) -> None:
    labels = [Label("A", "A", 1.0, 2.0, None), Label("B", "B", 3.0, 4.0, 0.5)]
    path = save_labels(labels, tmp_path / "labels.yaml")
    import yaml

    doc = yaml.safe_load(path.read_text())["labels"]
    assert doc[0]["pose"] == [1.0, 2.0, 0.0] and doc[0]["any_heading"] is True
    assert doc[1]["pose"] == [3.0, 4.0, 0.5] and "any_heading" not in doc[1]
    assert load_labels(path) == labels                     # reading gives the heading-less label back


def test_any_heading_reads_and_is_checked(tmp_path: Path) -> None:
    p = tmp_path / "labels.yaml"
    p.write_text("labels:\n  - {id: A, pose: [1, 2, 0.0], any_heading: true}\n"
                 "  - {id: B, pose: [1, 2]}\n  - {id: C, pose: [1, 2, 0.3], any_heading: false}\n")
    a, b, c = load_labels(p)
    assert a.yaw is None and b.yaw is None and c.yaw == 0.3
    p.write_text("labels:\n  - {id: A, pose: [1, 2, 0.0], any_heading: maybe}\n")
    with pytest.raises(InputError, match="any_heading"):
        load_labels(p)


def test_save_refuses_what_load_would_refuse(tmp_path: Path) -> None:
    labels = [Label("D49", "Johnny", 1.0, 2.0), Label("d49", "Other", 3.0, 4.0)]
    with pytest.raises(InputError, match="ignoring case"):
        save_labels(labels, tmp_path / "labels.yaml")
    assert not (tmp_path / "labels.yaml").exists()


def test_a_label_on_the_upper_map_edge_is_on_the_map(tmp_path: Path) -> None:
    """The map is the closed rectangle, as mapcal route has it (gridmap.cell_on_map): a label
    on the upper-right corner lies in the last cell; a millimetre beyond it is outside."""
    from mapcal.gridmap import load_map, save_map

    g = np.zeros((40, 60), np.int8)                        # all free, 3.0 x 2.0 m at 0.05
    save_map(OccupancyMap.from_occupancy_grid(g, 0.05, (-1.0, -1.0, 0.0)), tmp_path / "free.yaml")
    occ = load_map(tmp_path / "free.yaml")
    corner, beyond = Label("C", "Corner", 2.0, 1.0), Label("B", "Beyond", 2.001, 1.0)
    moved, notes = snap_to_free([corner, beyond], occ, 0.0)
    assert moved[0] == corner and not any(n.startswith("C ") for n in notes)
    assert moved[1] != beyond and any("outside the map" in n for n in notes)
