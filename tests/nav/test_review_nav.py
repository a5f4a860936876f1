"""A new user's review: inflation_radius below the inscribed radius, collisions said plainly,
the count of keys not used."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from mapcal.cli import main
from mapcal.jobs.routing import route_summary_lines
from mapcal.nav.costmap import (
    FREE_SPACE,
    INSCRIBED_INFLATED_OBSTACLE,
    LETHAL_OBSTACLE,
    InflationParams,
    build_costmap,
    inflation_warning,
)
from mapcal.nav.ros_params import read_params_mapping
from mapcal.nav.route import RouteResult
from mapcal.nav.sim import SimulationResult

NAV2_WORDS = re.compile(r"the configured inflation radius \(0\.550 m\) is smaller than the computed "
                        r"inscribed radius \(0\.610 m\) of the footprint")


def test_inflation_radius_below_inscribed_radius_warns_as_nav2() -> None:
    r = read_params_mapping({"robot_radius": 0.6}, "i.yaml")
    (w,) = r.warnings
    assert w.startswith("i.yaml: ") and NAV2_WORDS.search(w)
    # equal radii, the defaults, a disabled inflation layer: no warning (Nav2 warns on '<')
    assert inflation_warning(InflationParams(robot_radius=0.54, footprint_padding=0.01)) is None
    assert inflation_warning(InflationParams()) is None
    assert read_params_mapping({"robot_radius": 0.6, "inflation_layer": {"enabled": False}},
                               "i.yaml").warnings == ()
    # a footprint polygon's inscribed radius (0.3 + 0.01 padding) against inflation_radius 0.2
    fp = read_params_mapping({"footprint": [[-0.3, -0.3], [-0.3, 0.3], [0.3, 0.3], [0.3, -0.3]],
                              "inflation_radius": 0.2}, "f.yaml")
    (w,) = fp.warnings
    assert "inflation radius (0.200 m) is smaller than the computed inscribed radius (0.310 m)" in w


def test_cells_beyond_the_inflation_radius_stay_free_as_in_costmap_2d() -> None:
    """costmap_2d costs a cell only within ceil(inflation_radius / res) cells of a lethal cell:
    253 there when d * res <= inscribed radius, nothing beyond - even inside the inscribed
    radius. mapcal reproduces that (and warns), it does not invent an inscribed band."""
    res, p = 0.05, InflationParams(robot_radius=0.6)
    g = np.zeros((1, 40), np.int8)
    g[0, 0] = 100
    costs = build_costmap(g, res, (0.0, 0.0, 0.0), p).costs[0]
    cell_radius = math.ceil(p.inflation_radius / res)                     # 11
    d = np.arange(40)
    expected = np.where(d == 0, LETHAL_OBSTACLE,
                        np.where(d <= cell_radius, INSCRIBED_INFLATED_OBSTACLE, FREE_SPACE))
    assert np.array_equal(costs, expected)
    assert (d[costs == FREE_SPACE] * res <= p.inscribed_radius).any()   # free within 0.61 m


def test_route_cli_prints_one_warning_line(capsys, office_files, tmp_path) -> None:
    params = tmp_path / "p" / "i.yaml"
    params.parent.mkdir()
    params.write_text("robot_radius: 0.3\ninflation_radius: 0.2\n")
    code = main(["route", "--map", str(office_files / "map.yaml"), "--from", "0,-1", "--to",
                 "0.5,-1", "--params", str(params)])
    err = capsys.readouterr().err
    assert code == 0, err
    warnings = [line for line in err.splitlines() if line.startswith("warning: ")]
    assert len(warnings) == 1 and "inflation radius (0.200 m) is smaller than the computed " \
        "inscribed radius (0.310 m)" in warnings[0]


def _sim(arrived: bool, collisions: int, reason: str = "arrived") -> SimulationResult:
    return SimulationResult(arrived=arrived, final_error_m=0.098, final_yaw_error=0.07,
                            time_s=165.2, min_clearance_m=-0.04 if collisions else 0.2,
                            collisions=collisions, trajectory=np.zeros((1, 3)), reason=reason)


def test_a_run_that_collided_does_not_read_as_a_clean_arrival() -> None:
    assert _sim(True, 0).outcome() == "arrived, no collisions"
    assert _sim(True, 15).outcome() == "arrived but COLLIDED 15 times (the robot overlapped an " \
        "obstacle)"
    assert _sim(True, 1).outcome(with_time=True).startswith("arrived in 165.2 s but COLLIDED once")
    assert _sim(False, 2, "timeout after 300 s").outcome().startswith(
        "did NOT arrive (timeout after 300 s) but COLLIDED 2 times")
    route = RouteResult(start=(0.0, 0.0, math.nan), goal=(1.0, 0.0, math.nan), planner="dijkstra",
                        reachable=True, length_m=1.0, cost=10.0, plan_ms=1.0,
                        waypoints=np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]),
                        simulation=_sim(True, 15))
    line = route_summary_lines(route, {"id": "D49"})[1]
    assert line.startswith("simulation: arrived in 165.2 s but COLLIDED 15 times")
    assert "min clearance -0.040 m" in line
    # the JSON keys stay as DESIGN.md has them
    sim = route.to_json_dict()["simulation"]
    assert sim["arrived"] is True and sim["collisions"] == 15


def _warned_count(warning: str) -> int:
    return int(re.search(r": (\d+) keys? not used;", warning).group(1))


def test_the_count_of_keys_not_used_is_the_keys_listed() -> None:
    """A grouped entry (the local costmap's own keys, a DWB critic's namespace) counts each key."""
    local = {"local_costmap": {"global_frame": "odom", "robot_base_frame": "base", "width": 3,
                               "height": 3, "resolution": 0.05}}
    (w,) = read_params_mapping(local, "l.yaml").warnings
    assert _warned_count(w) == 4 and "global_frame, robot_base_frame, height, resolution" in w
    (w,) = read_params_mapping({**local, "robot_radiuss": 0.2}, "l.yaml").warnings
    assert _warned_count(w) == 5
    dwb = {"controller_server": {"ros__parameters": {
        "controller_plugins": ["FollowPath"],
        "FollowPath": {"plugin": "dwb_core::DWBLocalPlanner",
                       "PathDist": {"scale": 32.0, "foo": 1.0, "bar": 2.0}}}}}
    (w,) = read_params_mapping(dwb, "d.yaml").warnings
    assert _warned_count(w) == 3 and "FollowPath.PathDist (3 parameters)" in w


def test_the_tb3_local_costmap_file_counts_its_nine_keys(shared_dir) -> None:
    from mapcal.nav.ros_params import read_nav_params

    path = shared_dir / "data" / "ros_params" / "tb3_ros1_local_costmap_params.yaml"
    if not path.is_file():
        pytest.skip(f"{path} not present")
    (w,) = read_nav_params(path).warnings
    assert _warned_count(w) == 9 and "(9 in all)" in w


def test_docs_table_of_keys_not_used_matches_the_warnings(shared_dir) -> None:
    """docs/ros_params.md's last column ("keys not used (of them unknown)") is what the warning
    says for each real file."""
    from pathlib import Path

    from mapcal.nav.ros_params import read_nav_params

    repo = Path(__file__).resolve().parents[2]
    rows = re.findall(r"^\| ((?:tests/nav/data/)?[\w.]+\.yaml) \|.*\| (\d+) \((\d+)",
                      (repo / "docs" / "ros_params.md").read_text(), re.MULTILINE)
    assert len(rows) >= 18
    for name, count, unknown in rows:
        path = repo / name if name.startswith("tests/") else \
            shared_dir / "data" / "ros_params" / name
        r = read_nav_params(path)
        said = [_warned_count(w) for w in r.warnings if "not used" in w]
        assert (said[0] if said else 0, len(r.unknown)) == (int(count), int(unknown)), name
