"""OMPL planners: valid paths on the costmap's validity, clear errors without OMPL."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from mapcal.errors import DependencyError
from mapcal.nav.costmap import build_costmap
from mapcal.nav.dijkstra import NavfnParams, traversal_costs
from mapcal.nav.path import densify
from mapcal.nav.route import plan_route

from .conftest import staircase_room

pytest.importorskip("ompl")


@pytest.mark.parametrize("planner", ["rrtconnect", "rrtstar", "prm", "informedrrtstar"])
def test_ompl_paths_stay_in_passable_cells(office_map, planner):
    r = plan_route(office_map, (0.0, -1.0), (3.5, -1.0, 0.3), planner=planner, time_budget=0.3)
    assert r.reachable and r.planner == planner
    cm = build_costmap(office_map.to_occupancy_grid(), 0.05, office_map.origin)
    passable = np.isfinite(traversal_costs(cm.costs, NavfnParams()))
    pts = densify(r.waypoints[:, :2], 0.01)
    rc = office_map.map_to_cell(pts)
    assert passable[rc[:, 0], rc[:, 1]].all()
    np.testing.assert_allclose(r.waypoints[-1], [3.5, -1.0, 0.3])
    dij = plan_route(office_map, (0.0, -1.0), (3.5, -1.0), planner="dijkstra")
    assert r.length_m >= 3.5 - 1e-6 and np.isfinite(r.cost) and r.cost > 0.5 * dij.cost


def test_ompl_enclosed_goal_unreachable(office_map):
    r = plan_route(office_map, (0.0, -1.0), (-0.1, 1.1), planner="rrtconnect", time_budget=0.2)
    assert not r.reachable and "enclosed" in r.notes[-1]


def test_missing_ompl_raises_dependency_error(office_map, monkeypatch):
    for name in [m for m in sys.modules if m == "ompl" or m.startswith("ompl.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "ompl", None)
    with pytest.raises(DependencyError, match="ompl"):
        plan_route(office_map, (0.0, -1.0), (3.5, -1.0), planner="rrtstar")


def test_no_nanobind_leak_report_at_exit(tmp_path):
    import subprocess
    import textwrap

    script = tmp_path / "run.py"
    script.write_text(textwrap.dedent("""
        import numpy as np
        from mapcal.nav.ompl_planner import plan_ompl
        free = np.ones((40, 40), bool)
        free[10:30, 20] = False
        r = plan_ompl(free, 0.05, (0.0, 0.0, 0.0), (0.5, 1.0), (1.5, 1.0), "rrtconnect", time_budget=0.5)
        print(len(r.xy))
    """))
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "leak" not in out.stderr.lower()


def test_ompl_start_behind_a_staircase_wall_is_enclosed_at_once(point_robot):
    """Cells touching only at corners are not joined: OMPL is not run, the reason is 'enclosed'.

    (Joined 8-connected, the start passed the pre-check and OMPL spent its budget, then
    advised a larger one.)
    """
    r = plan_route(staircase_room(False), (2.025, 2.025), (0.5, 0.5), params=point_robot,
                   planner="rrtconnect", time_budget=0.5)
    assert not r.reachable and "the start (2.02, 2.02) is enclosed" in r.notes[-1]
