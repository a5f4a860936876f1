"""mapcal route: JSON contract, --out files, bad requests -> exit 2 with one line, nothing written."""

from __future__ import annotations

import json
import math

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
    (["--from", "0,-1", "--to", "1,1", "--params", "PARAMS", "--strict-params"],
     "robot_radiuss (did you mean 'robot_radius'?)"),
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


@pytest.mark.parametrize(("option", "value"), [("--to", "1,2,3,4"), ("--to", "1,inf"),
                                               ("--from", "1,2,3,4"), ("--from", "nan,1")])
def test_bad_pose_hint_fits_the_option(capsys, office_files, option, value):
    """--from takes a label, --to does not (a labelled goal is a QUERY): each error says its own."""
    ends = {"--from": "0,-1", "--to": "1,1", option: value}
    code, _, err = run(capsys, "route", "--map", office_files / "map.yaml",
                       "--from", ends["--from"], "--to", ends["--to"])
    assert code == 2 and err.count("\n") == 1
    assert err.startswith(f"error: {option} '{value}': give X,Y or X,Y,YAW")
    if option == "--to":
        assert "or a label" not in err and "use a QUERY for labels" in err
    else:
        assert err.rstrip().endswith("or a label")


def test_unknown_label_and_unknown_planner(capsys, office_files):
    code, _, err = run(capsys, "route", "go to the kitchen", "--map", office_files / "map.yaml",
                       "--labels", office_files / "labels.yaml", "--from", "0,-1")
    assert code == 2 and err.startswith("error: ") and err.count("\n") == 1
    code, _, err = run(capsys, "route", "--map", office_files / "map.yaml", "--from", "0,-1",
                       "--to", "1,1", "--planner", "bogus")
    assert code == 2 and err.count("\n") == 1 and "unknown planner" in err and "dijkstra" in err


# ------------------------------------------------------------------ scripting contracts (issue 11)

def test_json_on_unreachable_goal_prints_the_object_and_exits_2(capsys, office_files):
    code, out, err = run(capsys, "route", "--map", office_files / "map.yaml", "--from", "0,-1",
                         "--to", "-0.1,1.1", "--json")
    assert code == 2 and err.startswith("error: ") and "enclosed" in err
    doc = json.loads(out)
    assert doc["reachable"] is False and "enclosed" in doc["reason"]
    assert doc["goal"]["x"] == pytest.approx(-0.1) and doc["waypoints"] == []


@pytest.mark.parametrize("to", ["-0.1,1.1", "30,1"])  # planned and unreachable; refused before planning
def test_json_failures_report_no_length_alike(capsys, office_files, to):
    """Every failure has the same empty route: length_m and cost null (not 0.0 in one of them)."""
    code, out, _ = run(capsys, "route", "--map", office_files / "map.yaml", "--from", "0,-1",
                       "--to", to, "--json")
    doc = json.loads(out)
    assert code == 2 and doc["reachable"] is False
    assert doc["length_m"] is None and doc["cost"] is None and doc["waypoints"] == []


def test_json_on_bad_request_still_prints_an_object(capsys, office_files):
    code, out, err = run(capsys, "route", "--map", office_files / "map.yaml", "--from", "0,-1",
                         "--to", "30,1", "--json")
    assert code == 2 and "outside the map" in err
    doc = json.loads(out)
    assert doc["reachable"] is False and "outside the map" in doc["reason"]
    # the same keys as a planned route (DESIGN 5), empty where nothing was planned
    assert {"start", "goal", "planner", "length_m", "cost", "plan_ms", "waypoints"} <= set(doc)
    assert doc["waypoints"] == [] and doc["length_m"] is None


def test_json_of_a_failure_before_planning_reports_what_was_resolved(capsys, office_files, tmp_path):
    """A label whose pose is off the map: the start and goal were resolved (the goal from the
    label, with its id and name), the planner is the default one; --simulate gives
    "simulation": null (the key is there, nothing was driven)."""
    labels = tmp_path / "labels.yaml"
    labels.write_text("frame: map\nlabels:\n  - {id: FAR, name: Far away, pose: [30.0, 1.0, 0.5]}\n")
    code, out, err = run(capsys, "route", "go to FAR", "--map", office_files / "map.yaml",
                         "--labels", labels, "--from", "0,-1,1", "--json", "--simulate")
    assert code == 2 and "outside the map" in err
    doc = json.loads(out)
    assert set(doc) == KEYS | {"simulation", "reason"} and doc["simulation"] is None
    assert doc["planner"] == "dijkstra" and doc["reachable"] is False and doc["plan_ms"] is None
    assert doc["goal"] == {"id": "FAR", "name": "Far away", "x": 30.0, "y": 1.0, "yaw": 0.5}
    assert doc["start"] == {"id": None, "x": 0.0, "y": -1.0, "yaw": 1.0}


def test_json_of_a_failure_names_the_planner_the_params_file_chose(capsys, office_files, tmp_path):
    params = tmp_path / "p.yaml"
    params.write_text("planner_server:\n  ros__parameters:\n    GridBased:\n"
                      "      plugin: nav2_navfn_planner::NavfnPlanner\n      use_astar: true\n")
    code, out, _ = run(capsys, "route", "--map", office_files / "map.yaml", "--from", "0,-1",
                       "--to", "30,1", "--params", params, "--json")
    doc = json.loads(out)
    assert code == 2 and doc["planner"] == "astar" and "simulation" not in doc
    assert doc["goal"]["x"] == 30.0 and doc["start"]["y"] == -1.0


def test_json_of_an_unknown_planner_names_no_planner(capsys, office_files):
    code, out, err = run(capsys, "route", "--map", office_files / "map.yaml", "--from", "0,-1",
                         "--to", "1,1", "--planner", "bogus", "--json")
    doc = json.loads(out)
    assert code == 2 and "unknown planner" in err and doc["planner"] is None


def test_json_of_a_start_that_does_not_resolve_keeps_the_goal(capsys, office_files):
    code, out, _ = run(capsys, "route", "--map", office_files / "map.yaml", "--labels",
                       office_files / "labels.yaml", "--from", "NOWHERE", "--to", "1,1", "--json")
    doc = json.loads(out)
    assert code == 2 and doc["start"] is None and doc["goal"] == {"id": None, "x": 1.0, "y": 1.0,
                                                                    "yaw": None}


def test_json_of_an_unreachable_goal_with_simulate_has_simulation_null(capsys, office_files):
    code, out, _ = run(capsys, "route", "--map", office_files / "map.yaml", "--from", "0,-1",
                       "--to", "-0.1,1.1", "--json", "--simulate")
    doc = json.loads(out)
    assert code == 2 and doc["reachable"] is False and "simulation" in doc
    assert doc["simulation"] is None and doc["planner"] == "dijkstra"


def test_json_on_an_unknown_label_has_every_key(capsys, office_files, tmp_path):
    labels = tmp_path / "labels.yaml"
    labels.write_text("frame: map\nlabels:\n  - {id: D49, name: desk, pose: [0.0, -1.0, 0.0]}\n")
    code, out, err = run(capsys, "route", "go to D99", "--map", office_files / "map.yaml",
                         "--labels", labels, "--from", "0,-1", "--json")
    assert code == 2 and err.count("\n") == 1
    doc = json.loads(out)
    assert doc["reachable"] is False and "D99" in doc["reason"].upper()
    assert {"start", "goal", "planner", "length_m", "cost", "plan_ms", "waypoints"} <= set(doc)


def test_json_gives_the_snapped_goal(capsys, office_files):
    wall_x = -1 + 60.5 * 0.05
    code, out, err = run(capsys, "route", "--map", office_files / "map.yaml", "--from", "0,-1",
                         "--to", f"{wall_x},1.0", "--json")
    assert code == 0, err
    doc = json.loads(out)
    snap = doc["goal"]["snapped"]
    assert doc["goal"]["x"] == pytest.approx(wall_x)          # as requested ...
    assert snap["distance_m"] > 0 and abs(snap["x"] - wall_x) == pytest.approx(snap["distance_m"],
                                                                            abs=0.08)
    assert doc["waypoints"][-1][:2] == pytest.approx([snap["x"], snap["y"]])   # ... and where it went
    assert "snapped" not in doc["start"]


def test_simulation_that_does_not_arrive_exits_3(capsys, office_files, tmp_path):
    slow = tmp_path / "slow.yaml"
    slow.write_text("recovery_behavior_enabled: false\noscillation_timeout: 5.0\n"
                    "DWAPlannerROS:\n  max_vel_theta: 0.05\n  min_vel_theta: 0.0\n"
                    "  angular_dist_threshold: 0.0\n  acc_lim_theta: 0.05\n")
    code, out, err = run(capsys, "route", "--map", office_files / "map.yaml", "--from", "0,-1,3.14159",
                         "--to", "1.5,-1", "--simulate", "--json", "--params", slow)
    assert code == 3, err
    sim = json.loads(out)["simulation"]
    assert sim["arrived"] is False and sim["reason"] != "arrived"


def test_split_coordinates_are_refused_with_the_fix(capsys, office_files):
    with pytest.raises(SystemExit) as exc:
        main(["route", "--map", str(office_files / "map.yaml"), "--from", "-1.5", "2.0", "--to", "1,1"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "did you mean --from -1.5,2.0?" in err and err.count("\n") == 1
    # a numeric label id followed by a numeric query is not a split pair
    code, _, err = run(capsys, "route", "102", "--map", office_files / "map.yaml", "--from", "101",
                       "--labels", office_files / "labels.yaml")
    assert code == 2 and "did you mean --from" not in err


def test_an_image_passed_as_map_says_so(capsys, office_files):
    code, _, err = run(capsys, "route", "--map", office_files / "map.pgm", "--from", "0,-1",
                       "--to", "1,1")
    assert code == 2 and "this is an image (PGM)" in err and "pass the YAML" in err


def test_params_warning_goes_to_stderr_and_strict_refuses(capsys, office_files, tmp_path):
    params = tmp_path / "p.yaml"
    params.write_text("inflation_layer:\n  inflation_radus: 0.3\n")
    code, out, err = run(capsys, "route", "--map", office_files / "map.yaml", "--from", "0,-1",
                         "--to", "1,-1", "--params", params, "--json")
    assert code == 0 and json.loads(out)["reachable"] is True
    assert err.count("warning: ") == 1 and "did you mean 'inflation_radius'" in err
    code, out, err = run(capsys, "route", "--map", office_files / "map.yaml", "--from", "0,-1",
                         "--to", "1,-1", "--params", params, "--strict-params")
    assert code == 2 and "inflation_radus" in err and out == ""


def test_params_use_astar_selects_astar(capsys, office_files, tmp_path):
    params = tmp_path / "p.yaml"
    params.write_text("planner_server:\n  ros__parameters:\n    GridBased:\n"
                      "      plugin: nav2_navfn_planner::NavfnPlanner\n      use_astar: true\n")
    code, out, _ = run(capsys, "route", "--map", office_files / "map.yaml", "--from", "0,-1",
                       "--to", "1,-1", "--params", params, "--json")
    assert code == 0 and json.loads(out)["planner"] == "astar"
    code, out, _ = run(capsys, "route", "--map", office_files / "map.yaml", "--from", "0,-1",
                       "--to", "1,-1", "--params", params, "--json", "--planner", "dijkstra")
    assert json.loads(out)["planner"] == "dijkstra"


def test_route_help_documents_exit_status_and_defaults(capsys):
    with pytest.raises(SystemExit):
        main(["route", "--help"])
    text = capsys.readouterr().out
    assert "3 with --simulate" in text and "--strict-params" in text
    assert "vx_samples 1..500" in text and "default_tolerance 0.0 -> 0.5" in text
    assert "track_unknown_space false -> true" in text


def test_params_warning_is_shown_when_the_goal_is_unreachable(capsys, office_files, tmp_path):
    params = tmp_path / "p.yaml"
    params.write_text("robot_radiuss: 0.3\n")
    code, out, err = run(capsys, "route", "--map", office_files / "map.yaml", "--from", "0,-1",
                         "--to", "-0.1,1.1", "--params", params)
    assert code == 2 and out == ""
    assert "warning: " in err and "robot_radiuss" in err and err.rstrip().splitlines()[-1].startswith(
        "error: ") and "enclosed" in err


@pytest.mark.parametrize(("given", "heading"), [(9.0, 9.0 - 2 * math.pi), (-20.0, -20.0 + 6 * math.pi),
                                                 (-math.pi, math.pi), (math.pi, math.pi), (0.5, 0.5)])
def test_yaws_are_shown_wrapped_to_minus_pi_pi(capsys, office_files, given, heading):
    """A yaw of 9 rad is the heading 9 - 2 pi: the JSON and the last waypoint say so."""
    code, out, err = run(capsys, "route", "--map", office_files / "map.yaml", "--from", f"0,-1,{given!r}",
                         "--to", f"3.5,-1,{given!r}", "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert -math.pi < heading <= math.pi
    for yaw in (doc["start"]["yaw"], doc["goal"]["yaw"], doc["waypoints"][-1][2]):
        assert yaw == pytest.approx(heading, abs=1e-12)
        assert -math.pi < yaw <= math.pi
