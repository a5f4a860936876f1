"""The planner table: the one source of planner names, CLI help and OMPL names."""

from __future__ import annotations

import math
import subprocess
import sys

import pytest

from mapcal.nav import ompl_planner
from mapcal.nav.planners import OMPL_PLANNERS, PLANNERS, get_planner, planner_help, planner_names
from mapcal.nav.route import PLANNERS as ROUTE_PLANNERS
from mapcal.nav.route import plan_route


def test_names_come_from_the_table():
    assert planner_names() == tuple(p.name for p in PLANNERS) == ROUTE_PLANNERS
    assert planner_names()[0] == "dijkstra"
    assert len(set(planner_names())) == len(PLANNERS)
    assert {p.name: p.ompl_class for p in PLANNERS if p.needs_ompl} == OMPL_PLANNERS
    assert ompl_planner.OMPL_PLANNERS is OMPL_PLANNERS
    assert {"dijkstra", "astar"} <= {p.name for p in PLANNERS if not p.needs_ompl}
    assert get_planner("bogus") is None


def test_cli_help_lists_every_row():
    out = subprocess.run([sys.executable, "-m", "mapcal", "route", "--help"], capture_output=True,
                         text=True, check=True, cwd="/").stdout
    flat = "".join(out.split())  # argparse re-wraps the text (also at hyphens)
    for p in PLANNERS:
        assert "".join(f"{p.name}: {p.description}".split()) in flat
    assert "".join(planner_help().split()) in flat


@pytest.mark.parametrize("name", ["dijkstra", "astar"])
def test_grid_planners_are_exact_and_agree(office_map, name):
    r = plan_route(office_map, (0.0, -1.0), (3.5, 1.0), planner=name)
    ref = plan_route(office_map, (0.0, -1.0), (3.5, 1.0), planner="dijkstra")
    assert r.reachable and r.planner == name and math.isfinite(r.cost)
    assert r.cost == pytest.approx(ref.cost, rel=1e-9)
