"""Issue 10 in nav: checked route-cache entries, bounded sizes, exit 2 instead of tracebacks."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mapcal.cli import main
from mapcal.errors import SizeLimitError
from mapcal.nav.costmap import InflationParams, compute_cost, inflate
from mapcal.nav.field_cache import FieldCache
from mapcal.nav.route import plan_route


def _route(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


# --------------------------------------------------------------------------- cache
def _damage(path: Path, how: str) -> None:
    if how == "zeroed":
        data = bytearray(path.read_bytes())
        header = len(data) - int(np.load(path).nbytes)
        data[header:] = bytes(len(data) - header)
        path.write_bytes(bytes(data))
    elif how == "nan":
        arr = np.load(path)
        arr = arr.astype(arr.dtype) if arr.dtype.kind == "f" else arr
        if arr.dtype.kind == "f":
            arr[...] = np.nan
        else:
            arr[...] = 0
        np.save(path, arr)
    elif how == "random":
        path.write_bytes(np.random.default_rng(0).bytes(path.stat().st_size))
    elif how == "empty":
        path.write_bytes(b"")
    elif how == "directory":
        path.unlink()
        path.mkdir()
        (path / "x").write_text("x")


@pytest.mark.parametrize("how", ["zeroed", "nan", "random", "empty", "directory"])
def test_damaged_cache_entries_are_discarded_and_recomputed(office_map, tmp_path, how):
    cache = tmp_path / "cache"
    start, goal = (-0.5, -1.5), (4.0, -1.0)
    fresh = plan_route(office_map, start, goal)
    first = plan_route(office_map, start, goal, cache_dir=cache)
    assert first.reachable and not first.notes
    for entry in sorted(cache.glob("potential-*.npy")) + sorted(cache.glob("costs-*.npy")):
        _damage(entry, how)
    again = plan_route(office_map, start, goal, cache_dir=cache)
    assert again.reachable == fresh.reachable
    assert again.cost == pytest.approx(fresh.cost)
    assert np.allclose(again.waypoints, fresh.waypoints)
    assert any("discarded and recomputed" in n for n in again.notes), again.notes
    third = plan_route(office_map, start, goal, cache_dir=cache)   # the entry was rewritten
    assert not any("discarded" in n for n in third.notes)


def test_zeroed_potential_never_routes_through_a_wall(office_map, tmp_path):
    cache = tmp_path / "cache"
    enclosed = (-0.1, 1.1)  # inside the closed box
    res = plan_route(office_map, (-0.5, -1.5), enclosed, cache_dir=cache)
    assert not res.reachable
    for entry in cache.glob("potential-*.npy"):
        _damage(entry, "zeroed")
    assert not plan_route(office_map, (-0.5, -1.5), enclosed, cache_dir=cache).reachable


def test_entry_for_other_inputs_is_not_used(tmp_path):
    fc = FieldCache(tmp_path)
    fc.save("potential", "k", np.arange(6.0).reshape(2, 3), {"goal_cell": [1, 2]})
    assert fc.load("potential", "k", (2, 3), {"goal_cell": [1, 2]}) is not None
    assert fc.load("potential", "k", (2, 3), {"goal_cell": [0, 0]}) is None
    assert fc.notes and "other inputs" in fc.notes[0]


def test_failed_route_with_a_new_cache_folder_leaves_nothing(capsys, office_files, tmp_path):
    cache = tmp_path / "new" / "cache"
    code, _, err = _route(capsys, "route", "go to nowhere", "--map", office_files / "map.yaml",
                          "--labels", office_files / "labels.yaml", "--from", "0,-1",
                          "--cache", cache)
    assert code == 2 and err.count("\n") == 1
    assert not (tmp_path / "new").exists()


# --------------------------------------------------------------------------- sizes
def test_inflation_table_is_bounded_by_the_map_not_the_resolution():
    static = np.zeros((40, 50), np.uint8)
    static[20, 10:30] = 254
    params = InflationParams(inflation_radius=0.55)
    cm = inflate(static, 1e-5, params)   # 55000 cells of radius: a 3e9-entry table before
    d = cm.distance
    want = np.where(d * 1e-5 <= params.inflation_radius, compute_cost(d, 1e-5, params), 0)
    assert np.array_equal(cm.costs, np.maximum(static, want.astype(np.uint8)))


def test_route_memory_estimate_refuses_with_the_figure(office_map, monkeypatch):
    monkeypatch.setenv("MAPCAL_MAX_MEMORY", "100K")
    with pytest.raises(SizeLimitError, match=r"astar on 120 x 80 cells needs about [\d.]+ [KM]iB"):
        plan_route(office_map, (-0.5, -1.5), (4.0, -1.0), planner="astar")


@pytest.mark.parametrize("extra, needle", [
    (["--to", "1e308,0"], "--to"),
    (["--to", "1,1", "--planner", "prm", "--seed", "-1"], "--seed"),
    (["--to", "1,1", "--planner", "prm", "--seed", str(2**64)], "--seed"),
    (["--to", "1,1", "--planner", "prm", "--time-budget", "1e9"], "--time-budget"),
])
def test_out_of_range_values_exit_2(capsys, office_files, extra, needle):
    code, _, err = _route(capsys, "route", "--map", office_files / "map.yaml", "--from", "0,-1",
                          *extra)
    assert code == 2 and err.count("\n") == 1 and needle in err, err


def test_labels_at_1e308_exit_2(capsys, office_files, tmp_path):
    d = tmp_path / "lab"
    d.mkdir()
    (d / "labels.yaml").write_text("labels:\n  - {id: FAR, pose: [1.0e+308, 0.0]}\n")
    code, _, err = _route(capsys, "route", "go to FAR", "--map", office_files / "map.yaml",
                          "--labels", d / "labels.yaml", "--from", "0,-1")
    assert code == 2 and err.count("\n") == 1 and "pose[0]" in err


def test_label_ids_with_mathtext_draw_route_png(capsys, office_files, tmp_path):
    d = tmp_path / "lab"
    d.mkdir()
    (d / "labels.yaml").write_text("labels:\n  - {id: '$\\frac{a}{$', pose: [3.5, -1.0]}\n"
                                   "  - {id: '$x^2$', pose: [0.0, -1.0]}\n")
    code, out, err = _route(capsys, "route", "go to $\\frac{a}{$", "--map", office_files / "map.yaml",
                            "--labels", d / "labels.yaml", "--from", "$x^2$", "--out",
                            tmp_path / "out", "--json")
    assert code == 0, err
    assert json.loads(out)["goal"]["id"] == "$\\frac{a}{$"
    assert (tmp_path / "out" / "route.png").read_bytes()[:4] == b"\x89PNG"
