"""`mapcal navigate`: a scripted session through a real pipe, the robot visiting labels in turn."""

from __future__ import annotations

import io
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mapcal.cli import main
from mapcal.errors import InputError, QueryError
from mapcal.gridmap import load_map
from mapcal.jobs.routing import parse_pose
from mapcal.nav.costmap import INSCRIBED_INFLATED_OBSTACLE, build_costmap


def _navigate(files: dict[str, Path], stdin: str, *extra: str) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-m", "mapcal", "navigate", "--map", str(files["map"]),
           "--labels", str(files["labels"]), *extra]
    # cwd outside the checkout, so `-m mapcal` runs the installed package (with mapcal.nav)
    return subprocess.run(cmd, input=stdin, capture_output=True, text=True, timeout=300, cwd=files["dir"])


def _results(stdout: str) -> list[str]:
    """Result lines: everything after the menu's 'robot at' line that is not part of a menu."""
    lines = stdout.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("robot at")) + 1
    return [line for line in lines[start:] if not line.startswith(("  ", "labels (", "robot at"))]


def _json_results(stdout: str) -> list[dict]:
    """--json: every stdout line is one JSON object (DESIGN 5); the goals' results, errors left out."""
    docs = [json.loads(line) for line in stdout.splitlines()]
    return [d for d in docs if "error" not in d]


def test_scripted_session_visits_three_labels_in_turn(office_files: dict[str, Path]) -> None:
    script = ("2\ngo to the test bench\n\nnowhere in particular\n99\n"
              "Take me to Johnny\u2019s cubicle, please\nq\nD50\n")
    proc = _navigate(office_files, script, "--from", "0,1,0", "--json")
    assert proc.returncode == 0, proc.stderr
    assert "goal>" not in proc.stderr                   # no prompt when stdin is a pipe
    errors = [line for line in proc.stderr.splitlines() if line.startswith("error: ")]
    assert len(errors) == 2
    assert "no label matches 'nowhere in particular'" in errors[0] and "no label number 99" in errors[1]
    assert "labels (type a number" in proc.stderr        # the menu goes to stderr with --json
    every = [json.loads(line) for line in proc.stdout.splitlines()]  # stdout: JSON lines only
    assert [d.get("input") for d in every if "error" in d] == ["nowhere in particular", "99"]
    docs = _json_results(proc.stdout)
    assert [d["goal_label"]["id"] for d in docs] == ["D50", "B01", "D49"]   # 'q' ended the session
    occ_map = load_map(office_files["map"])
    costs = build_costmap(occ_map.to_occupancy_grid(), occ_map.resolution, occ_map.origin).costs
    pose = (0.0, 1.0)
    for d in docs:
        assert d["reachable"] is True
        assert (d["start"]["x"], d["start"]["y"]) == pytest.approx(pose)       # from the last goal
        way = np.asarray(d["waypoints"])
        assert way[0, :2] == pytest.approx(pose, abs=0.08)
        assert way[-1, :2] == pytest.approx((d["goal"]["x"], d["goal"]["y"]), abs=0.08)
        assert d["length_m"] >= math.dist(pose, (d["goal"]["x"], d["goal"]["y"])) - 1e-9
        rc = occ_map.map_to_cell(way[:, :2])
        assert np.all(costs[rc[:, 0], rc[:, 1]] < INSCRIBED_INFLATED_OBSTACLE)
        pose = (d["goal"]["x"], d["goal"]["y"])
        assert d["robot"][:2] == pytest.approx(pose)
    # D49 was drawn on the desk: it was moved off it first, and the robot went to the moved pose
    assert "D49 (Johnny's cubicle): moved" in proc.stderr
    assert docs[2]["goal"]["y"] < 4.275


def test_json_start_names_the_label_the_robot_stands_at(office_files: dict[str, Path]) -> None:
    """--from LABEL, then each goal reached: the next object's start carries that label's id, as
    route --json does for --from LABEL (a fresh-eyes review found id null)."""
    proc = _navigate(office_files, "D50\nD49\n", "--from", "B01", "--json")
    assert proc.returncode == 0, proc.stderr
    first, second = _json_results(proc.stdout)
    assert first["start"]["id"] == "B01" and second["start"]["id"] == "D50"
    coords = _json_results(_navigate(office_files, "D50\n", "--from", "0,1,0", "--json").stdout)
    assert coords[0]["start"]["id"] is None


def test_text_session_prints_menu_and_one_line_per_goal(office_files: dict[str, Path]) -> None:
    proc = _navigate(office_files, "1\nfrom C00 to D50\nlist\nfred\n", "--from", "C00")
    assert proc.returncode == 0, proc.stderr
    menu = proc.stdout.splitlines()[:6]
    assert menu[1].split()[:2] == ["1", "D49"] and menu[4].split()[:2] == ["4", "C00"]
    assert menu[5] == "robot at (0.000, 1.000, yaw 0.000)"
    results = _results(proc.stdout)
    assert len(results) == 3
    assert results[0].startswith("D49 (Johnny's cubicle): path ")
    assert results[1].startswith("C00 (Corridor start) -> D50 (Frederick's cubicle): path ")
    assert results[2].startswith("D50 (Frederick's cubicle): path 0.00 m")   # already there
    assert proc.stdout.count("labels (type a number") == 2                   # 'list' showed it again


def test_simulated_hop(office_files: dict[str, Path]) -> None:
    proc = _navigate(office_files, "C00\n", "--from", "1.6,1.0,3.14159", "--simulate", "--json")
    assert proc.returncode == 0, proc.stderr
    (doc,) = _json_results(proc.stdout)
    sim = doc["simulation"]
    assert sim["arrived"] is True and sim["collisions"] == 0
    assert sim["final_error_m"] < 0.25
    assert doc["robot"][:2] == pytest.approx([0.0, 1.0], abs=0.25)           # where the robot stopped


@pytest.mark.parametrize(
    ("args", "needle"),
    [(["--from", "nowhere"], "no label matches 'nowhere'"),
     (["--from", "1,2,3,4"], "X,Y or X,Y,YAW"),
     (["--from", "-9,1"], "outside the map"),
     (["--from", "C00", "--planner", "bogus"], "--planner 'bogus'")],
)
def test_bad_start_exit_2(office_files: dict[str, Path], args: list[str], needle: str,
                          monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setattr(sys, "stdin", io.StringIO("D49\n"))
    rc = main(["navigate", "--map", str(office_files["map"]), "--labels", str(office_files["labels"]),
               *args])
    out, err = capsys.readouterr()
    assert rc == 2
    lines = [line for line in err.splitlines() if line.startswith("error:")]
    assert len(lines) == 1 and needle in lines[0] and out == ""


def test_parse_pose() -> None:
    assert parse_pose("1,2") == (1.0, 2.0, None)
    assert parse_pose(" -1.5, 2 ,0.5") == (-1.5, 2.0, 0.5)
    assert parse_pose("D49") is None
    assert parse_pose("101") is None          # a single number is a label id (room number)
    for bad in ("1,2,3,4", "nan,1", "1,inf"):
        with pytest.raises(InputError):
            parse_pose(bad)


def test_terminal_session_prompts(office_files: dict[str, Path]) -> None:
    pty = pytest.importorskip("pty")
    import os

    master, slave = pty.openpty()
    try:
        os.write(master, b"fred\nq\n")
        cmd = [sys.executable, "-m", "mapcal", "navigate", "--map", str(office_files["map"]),
               "--labels", str(office_files["labels"]), "--from", "C00"]
        proc = subprocess.run(cmd, stdin=slave, capture_output=True, text=True, timeout=300,
                              cwd=office_files["dir"])
    finally:
        os.close(slave)
        os.close(master)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.count("goal> ") == 2                # before "fred" and before "q"
    assert "D50 (Frederick's cubicle): path " in proc.stdout


def test_params_and_cache(office_files: dict[str, Path], tmp_path: Path) -> None:
    params = tmp_path / "params.yaml"
    params.write_text("robot_radius: 0.2\nfootprint_padding: 0.0\n")
    cache = tmp_path / "cache"
    proc = _navigate(office_files, "D50\nD49\nD50\n", "--from", "C00", "--params", str(params),
                     "--cache", str(cache), "--json")
    assert proc.returncode == 0, proc.stderr
    assert "with 0.200 m clearance" in proc.stderr              # labels snapped for the bigger robot
    docs = _json_results(proc.stdout)
    assert [d["reachable"] for d in docs] == [True, True, True]
    assert docs[0]["waypoints"] != docs[2]["waypoints"]          # different starts ...
    assert docs[2]["goal"] == docs[0]["goal"]                   # ... same goal, served from the cache
    assert any(cache.iterdir())


def test_unreachable_goal_keeps_the_robot(office_files: dict[str, Path], tmp_path: Path) -> None:
    from mapcal.semantic.labels import Label, load_labels, save_labels

    labels = load_labels(office_files["labels"])
    store = Label("S3", "In the store", -1.0 + 189 * 0.05, -0.5 + 104 * 0.05)    # closed room
    path = save_labels([*labels, store], tmp_path / "labels.yaml")
    files = {"map": office_files["map"], "labels": path, "dir": tmp_path}
    proc = _navigate(files, "S3\nD50\n", "--from", "0,1")
    assert proc.returncode == 0, proc.stderr
    first, second = _results(proc.stdout)
    assert first.startswith("S3 (In the store): unreachable from (0.000, 1.000)") and "robot stays" in first
    assert second.startswith("D50 (Frederick's cubicle): path ")


def _session_of(ids: list[str]):
    from mapcal.jobs.navigate import Session
    from mapcal.semantic.labels import Label

    labels = [Label(id=i, name=f"room {i}", x=float(k), y=0.0, yaw=None) for k, i in enumerate(ids)]
    return Session(labels, (0.0, 0.0, None), plan=None, out=sys.stdout, err=sys.stderr)


def test_menu_numbers_and_numeric_label_ids() -> None:
    s = _session_of(["A", "101", "2"])
    assert s.goal_of("1")[1].id == "A"                 # a menu number
    assert s.goal_of("101")[1].id == "101"             # a room number that is a label id
    with pytest.raises(InputError, match="both menu number 2 .* and label 2"):
        s.goal_of("2")                                 # menu entry 2 is '101', label '2' differs
    assert s.goal_of("3")[1].id == "2"
    with pytest.raises(InputError, match="no label number 7"):
        s.goal_of("7")


def test_non_ascii_digits_are_queries_not_numbers() -> None:
    s = _session_of(["A", "B"])
    with pytest.raises(QueryError):                    # '²'.isdigit() is True, int('²') fails
        s.goal_of("\u00b2")


@pytest.mark.parametrize(("line", "coords"), [("3,9", "3,9"), ("go to -1.5, 2", "-1.5, 2"),
                                             ("from A to 2;0.5", "2;0.5")])
def test_a_position_line_is_refused_as_a_position_not_as_an_unknown_label(line, coords) -> None:
    s = _session_of(["A", "B"])
    with pytest.raises(InputError) as info:
        s.goal_of(line)
    assert str(info.value).startswith(f"'{coords}' is a position: navigate takes goals by label only")
    assert "no label matches" not in str(info.value)
    assert f"mapcal route --to {coords.replace(' ', '')}" in str(info.value)


def test_a_label_named_like_a_position_is_still_a_label() -> None:
    s = _session_of(["A", "3,9"])
    assert s.goal_of("3,9")[1].id == "3,9"
    with pytest.raises(QueryError, match="(?i)no label matches 'B-1,2'"):  # no position in it
        s.goal_of("go to B-1,2")


def test_a_position_goal_in_a_session_says_so(office_files: dict[str, Path]) -> None:
    proc = _navigate(office_files, "3,9\nD50\n", "--from", "0,1,0")
    assert proc.returncode == 0, proc.stderr
    errors = [line for line in proc.stderr.splitlines() if line.startswith("error: ")]
    assert len(errors) == 1 and "'3,9' is a position" in errors[0]
    assert len(_results(proc.stdout)) == 1  # the session went on to D50


def test_unwritable_cache_fails_before_the_session(office_files: dict[str, Path], tmp_path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    proc = _navigate(office_files, "1\n", "--from", "0,1", "--cache", str(blocker / "sub"))
    assert proc.returncode == 2 and proc.stderr.startswith("error: --cache")
    assert "labels (" not in proc.stdout
