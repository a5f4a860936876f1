"""A new user's review: labels outside the map, the main free region, queries echoed as typed,
navigate's goal name."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mapcal.cli import main
from mapcal.errors import InputError, PlanningError, QueryError
from mapcal.gridmap import OccupancyMap
from mapcal.semantic.labels import Label, check_labels_on_map, save_labels, snap_to_free
from mapcal.semantic.query import parse_route_query


def _building() -> OccupancyMap:
    """12 x 8 m at 0.05 m: a walled 4 x 4 m building (cells 40..120) in a larger free outside,
    with a closed 1 x 1 m store room inside it. The outside is the largest free area."""
    g = np.zeros((160, 240), np.int8)
    g[40:42, 40:122] = g[120:122, 40:122] = 100
    g[40:122, 40:42] = g[40:122, 120:122] = 100
    g[60:82, 60:62] = g[60:82, 80:82] = g[60:62, 60:82] = g[80:82, 60:82] = 100  # the store
    return OccupancyMap.from_occupancy_grid(g, 0.05, (0.0, 0.0, 0.0))


INSIDE = (Label("A", "Room A", 4.5, 4.5), Label("B", "Room B", 5.5, 2.5))
IN_STORE = Label("S", "Store", 3.55, 3.55)


def test_largest_region_alone_reads_the_building_as_cut_off() -> None:
    """Without a trajectory the outside (largest) is the main region: both rooms are 'not
    connected' - what the reviewer saw on the RMF office; the trajectory and the labels fix it."""
    occ = _building()
    _, notes = snap_to_free([*INSIDE, IN_STORE], occ, 0.115)
    assert sum("not connected" in n for n in notes) == 3
    assert all("(the largest free area)" in n for n in notes)


@pytest.mark.parametrize("how", ["driven", "labels"])
def test_main_region_is_where_the_robot_drove_or_most_labels_are(how: str) -> None:
    occ = _building()
    driven = np.column_stack([np.linspace(2.5, 5.5, 50), np.full(50, 5.0)]) if how == "driven" \
        else None
    _, notes = snap_to_free([*INSIDE, IN_STORE], occ, 0.115, driven_xy=driven,
                            by_labels=how == "labels")
    # the store is really cut off and still warned; the rooms the robot drives in are not
    assert len(notes) == 1 and notes[0].startswith("S (Store) at (3.550, 3.550)")
    assert "not connected" in notes[0]
    words = "the free space the robot drove through" if how == "driven" \
        else "the free area holding most labels"
    assert words in notes[0]


def test_a_label_in_a_wall_moves_into_the_driven_region_not_outside() -> None:
    occ = _building()
    on_wall = Label("W", "On the wall", 2.025, 4.0)   # the building's left wall (cols 40-41)
    driven = np.array([[2.5, 5.0], [5.0, 5.0]])
    (moved,), _ = snap_to_free([on_wall], occ, 0.115, driven_xy=driven)
    assert moved.x > 2.1 + 0.115                       # inside the building
    (outside,), _ = snap_to_free([on_wall], occ, 0.115)
    assert outside.x < 2.0 - 0.115                     # the largest area (outside) without it


def test_driven_positions_off_every_region_fall_back() -> None:
    """Trajectory points on walls (as the RMF office's, where the robot stood under lights on
    the walls) count for nothing; with by_labels the labels decide."""
    occ = _building()
    on_walls = np.array([[2.02, 3.0], [6.02, 5.0], [-5.0, 1.0]])
    _, notes = snap_to_free([*INSIDE], occ, 0.115, driven_xy=on_walls, by_labels=True)
    assert notes == []
    _, notes = snap_to_free([*INSIDE], occ, 0.115, driven_xy=on_walls)
    assert len(notes) == 2 and all("the largest free area" in n for n in notes)


def test_labels_outside_the_map_are_refused_in_one_line(office_map: OccupancyMap) -> None:
    labels = [Label("IN", "Inside", 0.0, 1.0), Label("FAR", "Far away", 15.5, 13.4),
              Label("X2", "Also far", -30.0, 1.0)]
    with pytest.raises(InputError) as err:
        check_labels_on_map(labels, office_map, "--labels l.yaml")
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith("--labels l.yaml: 2 of 3 labels lie outside")
    assert "FAR (Far away) (15.500, 13.400) is outside the map (x -1.000..9.000" in msg
    assert "X2 (-30.000, 1.000)" in msg and "IN" not in msg.split("outside")[0]
    check_labels_on_map(labels[:1], office_map, "--labels l.yaml")  # on the map: no error


def test_export_refuses_labels_outside_the_map(tmp_path: Path, office_files: dict[str, Path],
                                               capsys: pytest.CaptureFixture[str]) -> None:
    """As mapcal route refuses a start or goal outside the map: exit 2, one error line, nothing
    written (it used to move the label up to 18 m onto one cell)."""
    labels = tmp_path / "lab" / "labels.yaml"
    labels.parent.mkdir()
    save_labels([Label("C00", "Corridor", 0.0, 1.0), Label("TB", "Test bench", 15.5, 13.4)],
                labels)
    for no_snap in ([], ["--no-snap"]):
        out = tmp_path / f"out{len(no_snap)}"
        rc = main(["export", str(office_files["map"]), "--format", "nav2", "--labels",
                   str(labels), "--out", str(out), *no_snap])
        err = capsys.readouterr().err
        assert rc == 2 and not out.exists()
        (line,) = err.strip().splitlines()
        assert line.startswith("error: --labels ") and "TB (Test bench) (15.500, 13.400) is " \
            "outside the map" in line and "moved" not in line


def test_query_errors_echo_the_text_as_typed() -> None:
    labels = [Label("D49", "Johnny's cubicle", 1.0, 2.0), Label("B01", "Bench", 3.0, 2.0)]
    with pytest.raises(QueryError, match=r"no label matches 'D4';"):
        parse_route_query("go to D4", labels)
    with pytest.raises(QueryError, match=r"no label matches 'XY9';"):
        parse_route_query("from XY9 to D49", labels)
    with pytest.raises(QueryError, match=r"no label matches 'Johnny Cubiclex';"):
        parse_route_query("Take me to Johnny Cubiclex please", labels)


def test_navigate_json_goal_has_the_label_name(office_files: dict[str, Path]) -> None:
    cmd = [sys.executable, "-m", "mapcal", "navigate", "--map", str(office_files["map"]),
           "--labels", str(office_files["labels"]), "--from", "C00", "--json"]
    proc = subprocess.run(cmd, input="D50\n", capture_output=True, text=True, timeout=300,
                          cwd=office_files["dir"])
    assert proc.returncode == 0, proc.stderr
    (doc,) = [json.loads(line) for line in proc.stdout.splitlines()]
    assert doc["goal"]["id"] == "D50" and doc["goal"]["name"] == "Frederick's cubicle"
    assert doc["start"]["name"] == "Corridor start"   # as start, and route --json's goal



def test_standing_still_does_not_outvote_driving() -> None:
    """A cell counts once: 500 poses standing in the store (as under a VLP light) lose to a
    tour of 40 cells through the building."""
    occ = _building()
    standing = np.tile([[3.55, 3.55]], (500, 1))
    tour = np.column_stack([np.linspace(2.5, 5.5, 40), np.full(40, 5.0)])
    _, notes = snap_to_free([*INSIDE, IN_STORE], occ, 0.115, driven_xy=np.vstack([standing, tour]))
    assert len(notes) == 1 and notes[0].startswith("S (Store)")


def test_export_warns_for_the_radii_it_uses(tmp_path: Path) -> None:
    """Nav2's inflation-radius warning, for the radii after --robot-radius / --inflation-radius."""
    from mapcal.jobs.export import inflation_params

    params = tmp_path / "i.yaml"
    params.write_text("robot_radius: 0.6\n")
    warned: list[str] = []
    inflation_params(params, warnings=warned)
    assert len(warned) == 1 and warned[0].startswith(f"--params {params}: the configured "
                                                     "inflation radius (0.550 m) is smaller")
    warned = []
    assert inflation_params(params, inflation_radius=0.7, warnings=warned).inflation_radius == 0.7
    assert warned == []                                  # the option fixed it: nothing to say
    inflation_params(None, robot_radius=0.7, warnings=warned)
    assert len(warned) == 1 and warned[0].startswith("--robot-radius: ") and "(0.710 m)" in warned[0]


def test_a_grid_too_coarse_for_the_robot_says_so() -> None:
    # the building above on 5 m cells (calibrate --resolution 5 --warp fast): every cell holds
    # a wall, so none is free
    coarse = OccupancyMap.from_occupancy_grid(np.full((3, 3), 100, np.int8), 5.0, (0.0, 0.0, 0.0))
    with pytest.raises(PlanningError, match=r"^the fused map: no free cell .* 0\.115 m .*"
                                            r"its cells are 5 m.*finer resolution"):
        snap_to_free([Label("A", "Room A", 7.5, 7.5)], coarse, 0.115, map_name="the fused map")
    with pytest.raises(PlanningError) as fine:   # a fine map that is all wall: no such hint
        snap_to_free([Label("A", "Room A", 0.5, 0.5)],
                     OccupancyMap.from_occupancy_grid(np.full((20, 20), 100, np.int8), 0.05,
                                                      (0.0, 0.0, 0.0)), 0.115)
    assert "finer resolution" not in str(fine.value)


def test_export_snaps_a_label_in_a_wall_into_the_building_not_outside(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """export (and navigate) take the region holding most labels as the main one, as calibrate
    does without a trajectory: with the largest free area (outside the building) a label on a
    wall moved 2.2 m out of the RMF office, where route snaps it 0.14 m."""
    from mapcal.gridmap import save_map

    (tmp_path / "m").mkdir()
    (tmp_path / "lab").mkdir()
    save_map(_building(), tmp_path / "m" / "map.yaml")
    on_wall = Label("W", "On the wall", 4.0, 2.05)        # the building's bottom wall, inside edge
    save_labels([*INSIDE, on_wall], tmp_path / "lab" / "labels.yaml")
    assert main(["export", str(tmp_path / "m" / "map.yaml"), "--format", "nav2", "--labels",
                 str(tmp_path / "lab" / "labels.yaml"), "--out", str(tmp_path / "out")]) == 0
    err = capsys.readouterr().err
    assert "not connected" not in err
    import yaml
    poses = yaml.safe_load((tmp_path / "out" / "poses.yaml").read_text())["poses"]
    x, y = poses["W"]["pose"][:2]
    assert 2.1 < y < 2.4 and 2.1 < x < 6.0      # inside the building, just off the wall
