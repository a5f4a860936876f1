"""mapcal route: JSON contract, --out files, bad requests -> exit 2 with one line, nothing written."""

from __future__ import annotations

import json

import pytest

from mapcal.atomic import MARKER
from mapcal.cli import main

KEYS = {"start", "goal", "planner", "reachable", "length_m", "cost", "plan_ms", "waypoints"}


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_json_to_coordinates(capsys, office_files):
    code, out, err = run(capsys, "route", "--map", office_files / "map.yaml", "--from", "0,-1",
                         "--to", "3.5,-1,1.5708", "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert set(doc) == KEYS and doc["reachable"] is True
    assert doc["goal"]["yaw"] == pytest.approx(1.5708) and doc["goal"]["id"] is None
    assert doc["waypoints"][-1] == pytest.approx([3.5, -1.0, 1.5708])


def test_label_query_with_simulation_and_out(capsys, office_files, tmp_path):
    out_dir = tmp_path / "out"
    code, out, err = run(capsys, "route", "go to D49", "--map", office_files / "map.yaml",
                         "--labels", office_files / "labels.yaml", "--from", "B01", "--simulate",
                         "--out", out_dir, "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert set(doc) == KEYS | {"simulation"}
    assert doc["goal"]["id"] == "D49" and doc["start"]["id"] == "B01"
    assert doc["simulation"]["arrived"] and doc["simulation"]["collisions"] == 0
    assert sorted(p.name for p in out_dir.iterdir()) == [MARKER, "route.csv", "route.json",
                                                         "route.png"]
    lines = (out_dir / "route.csv").read_text().splitlines()
    assert lines[0] == "x,y,yaw" and len(lines) == len(doc["waypoints"]) + 1
    assert json.loads((out_dir / "route.json").read_text()) == doc
    assert (out_dir / "route.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_from_to_query_and_negative_coordinates(capsys, office_files):
    code, out, _ = run(capsys, "route", "from B01 to D50", "--map", office_files / "map.yaml",
                       "--labels", office_files / "labels.yaml")
    assert code == 0 and "reachable" in out and "length" in out and "cost" in out
    code, out, _ = run(capsys, "route", "--map", office_files / "map.yaml", "--from", "-0.5,-1.5",
                       "--to", "0.5,1.0", "--planner", "astar")
    assert code == 0 and "astar" in out


def test_snapped_goal_is_reported(capsys, office_files):
    code, _, err = run(capsys, "route", "--map", office_files / "map.yaml", "--from", "0,-1",
                       "--to", f"{-1 + 60.5 * 0.05},1.0")
    assert code == 0 and "goal snapped" in err


BAD = [
    (["--from", "0,-1", "--to", "30,0"], "outside the map"),
    (["--from", "0,-1", "--to", "-0.1,1.1"], "enclosed"),
    (["--from", "0,-1", "--to", "4.3,1.3"], "inflation"),
    (["--from", "0,-1", "--to", "1,2,3,4"], "--to"),
    (["--from", "0,-1"], "no goal"),
    (["--to", "1,1"], "no start"),
    (["D49", "--from", "0,-1"], "--labels"),
    (["--from", "B01", "--to", "1,1"], "--labels"),
    (["--from", "0,-1", "--to", "1,1", "--params", "PARAMS"], "robot_radiuss"),
    (["--from", "0,-1", "--to", "1,1", "--params", "MISSING"], "not found"),
]


@pytest.mark.parametrize("extra,match", BAD)
def test_bad_requests_exit_2_one_line_nothing_written(capsys, office_files, tmp_path, extra, match):
    (tmp_path / "params").mkdir()
    params = tmp_path / "params" / "p.yaml"
    params.write_text("robot_radiuss: 0.3\n")
    extra = [str(params) if a == "PARAMS" else str(tmp_path / "params" / "missing.yaml")
             if a == "MISSING" else a for a in extra]
    out_dir = tmp_path / "out"
    code, out, err = run(capsys, "route", "--map", office_files / "map.yaml", "--out", out_dir, *extra)
    assert code == 2
    assert err.startswith("error: ") and err.count("\n") == 1 and match in err, err
    assert not out_dir.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["in", "params"])


def test_unknown_label_and_unknown_planner(capsys, office_files):
    code, _, err = run(capsys, "route", "go to the kitchen", "--map", office_files / "map.yaml",
                       "--labels", office_files / "labels.yaml", "--from", "0,-1")
    assert code == 2 and err.startswith("error: ") and err.count("\n") == 1
    code, _, err = run(capsys, "route", "--map", office_files / "map.yaml", "--from", "0,-1",
                       "--to", "1,1", "--planner", "bogus")
    assert code == 2 and err.count("\n") == 1 and "unknown planner" in err and "dijkstra" in err
