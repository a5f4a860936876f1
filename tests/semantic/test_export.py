"""Exports: map_saver files, named poses, the Nav2 route graph, and `mapcal export`."""

from __future__ import annotations

import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from mapcal.atomic import MARKER
from mapcal.cli import main
from mapcal.errors import InputError
from mapcal.gridmap import OccupancyMap, load_map
from mapcal.nav.costmap import InflationParams
from mapcal.semantic.export import poses_document, route_graph_geojson, waypoints_document
from mapcal.semantic.labels import Label, load_labels, snap_to_free
from mapcal.semantic.route_graph import build_route_graph

SAVER_KEYS_ROS1 = {"image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh"}


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def _saver_rule(grid: np.ndarray) -> np.ndarray:
    """What map_saver makes of OccupancyGrid values: 0 free (0..25), 100 occupied (>= 65), else -1."""
    g = grid.astype(int)
    return np.where((g >= 0) & (g <= 25), 0, np.where(g >= 65, 100, -1))


# ------------------------------------------------------------------ map files


@pytest.mark.parametrize("fmt", ["ros1", "nav2"])
def test_map_files_follow_map_saver(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                   office_files: dict[str, Path], office_map: OccupancyMap,
                                   fmt: str) -> None:
    out = tmp_path / "out"
    rc, stdout, err = _run(capsys, "export", str(office_files["map"]), "--format", fmt,
                           "--out", str(out), "--labels", str(office_files["labels"]))
    assert rc == 0, err
    expected = {"map.yaml", "map.pgm", "poses.yaml"} | ({"waypoints.yaml"} if fmt == "nav2" else set())
    assert {p.name for p in out.iterdir()} == expected | {MARKER}
    assert {Path(line).name for line in stdout.split()} == expected
    doc = yaml.safe_load((out / "map.yaml").read_text())
    keys = SAVER_KEYS_ROS1 | ({"mode"} if fmt == "nav2" else set())
    assert set(doc) == keys
    assert doc["occupied_thresh"] == 0.65 and doc["free_thresh"] == 0.196 and doc["negate"] == 0
    assert doc["image"] == "map.pgm" and doc.get("mode", "trinary") == "trinary"
    assert doc["resolution"] == 0.05 and doc["origin"] == [-1.0, -0.5, 0.0]
    raw = (out / "map.pgm").read_bytes()
    assert raw.startswith(b"P5\n# CREATOR: map_saver.cpp 0.050 m/pix\n200 120\n255\n")
    pixels = cv2.imread(str(out / "map.pgm"), cv2.IMREAD_UNCHANGED)
    assert set(np.unique(pixels)) <= {0, 205, 254}
    for dialect in ("nav2", "ros1"):
        back = load_map(out / "map.yaml", dialect=dialect)
        assert np.array_equal(back.to_occupancy_grid(), office_map.to_occupancy_grid())
    assert "D49 (Johnny's cubicle): moved" in err


def test_real_map_saver_file_is_reproduced(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                           shared_dir: Path) -> None:
    src = shared_dir / "data" / "ros_maps" / "turtlebot3_navigation2_map" / "map.yaml"
    out = tmp_path / "tb3"
    rc, _, err = _run(capsys, "export", str(src), "--format", "ros1", "--out", str(out))
    assert rc == 0, err
    original = cv2.imread(str(src.with_suffix(".pgm")), cv2.IMREAD_UNCHANGED)
    exported = cv2.imread(str(out / "map.pgm"), cv2.IMREAD_UNCHANGED)
    assert np.array_equal(original, exported)            # a map_saver map comes back pixel for pixel
    theirs = yaml.safe_load(src.read_text())
    ours = yaml.safe_load((out / "map.yaml").read_text())
    assert set(ours) == set(theirs)
    for key in ("resolution", "negate", "occupied_thresh", "free_thresh"):
        assert float(ours[key]) == pytest.approx(float(theirs[key]))
    assert ours["origin"] == pytest.approx(theirs["origin"])


def test_scale_mode_map_is_written_trinary(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                          shared_dir: Path) -> None:
    src_dir = shared_dir / "data" / "ros_maps" / "nav2_map_server_test"
    doc = yaml.safe_load((src_dir / "testmap.yaml").read_text())
    doc.update(mode="scale", image=str(src_dir / doc["image"]))
    (tmp_path / "in").mkdir()
    src = tmp_path / "in" / "scale.yaml"
    src.write_text(yaml.safe_dump(doc))
    out = tmp_path / "out"
    rc, _, err = _run(capsys, "export", str(src), "--format", "nav2", "--out", str(out))
    assert rc == 0, err
    before = load_map(src).to_occupancy_grid()
    after = load_map(out / "map.yaml").to_occupancy_grid()
    assert np.array_equal(after, _saver_rule(before))


# ------------------------------------------------------------------ poses


def test_poses_and_waypoints_documents(office_labels: list[Label]) -> None:
    poses = poses_document(office_labels)
    assert poses["frame_id"] == "map" and list(poses["poses"]) == ["D49", "D50", "B01", "C00"]
    for lab in office_labels:
        p = poses["poses"][lab.id]
        assert p["pose"][:2] == pytest.approx([lab.x, lab.y], abs=1e-6)
        assert p["has_heading"] is (lab.yaw is not None)
        q = p["orientation"]
        assert math.hypot(q["z"], q["w"]) == pytest.approx(1.0) and q["x"] == q["y"] == 0.0
        assert 2 * math.atan2(q["z"], q["w"]) == pytest.approx(lab.yaw or 0.0, abs=1e-8)
    assert poses["poses"]["D49"]["aliases"] == ["johnny"] and "aliases" not in poses["poses"]["C00"]
    way = waypoints_document(office_labels)["waypoints"]
    assert list(way) == ["waypoint0", "waypoint1", "waypoint2", "waypoint3"]
    w, x, y, z = way["waypoint0"]["orientation"]
    assert (w, z) == pytest.approx((math.cos(math.pi / 4), math.sin(math.pi / 4)))
    assert way["waypoint0"]["pose"] == pytest.approx([office_labels[0].x, office_labels[0].y, 0.0])


def test_poses_file_loads_with_safe_load(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                         office_files: dict[str, Path], office_map: OccupancyMap) -> None:
    out = tmp_path / "out"
    assert _run(capsys, "export", str(office_files["map"]), "--format", "ros1", "--out", str(out),
                "--labels", str(office_files["labels"]))[0] == 0
    doc = yaml.safe_load((out / "poses.yaml").read_text(encoding="utf-8"))
    snapped, _ = snap_to_free(load_labels(office_files["labels"]), office_map,
                              InflationParams().inscribed_radius)
    got = {k: v["pose"][:2] for k, v in doc["poses"].items()}
    assert got == {lab.id: pytest.approx([lab.x, lab.y], abs=1e-6) for lab in snapped}


# ------------------------------------------------------------------ route graph


def _sample(shared_dir: Path) -> dict:
    return json.loads((shared_dir / "data" / "formats" / "nav2_route" / "sample_graph.geojson").read_text())


def _obstacle_distance(occ_map: OccupancyMap) -> np.ndarray:
    """Metres from each cell centre to the nearest occupied cell centre (cv2, OccupancyGrid order)."""
    grid = occ_map.to_occupancy_grid()
    return cv2.distanceTransform((grid < 100).astype(np.uint8), cv2.DIST_L2,
                                 cv2.DIST_MASK_PRECISE) * occ_map.resolution


def _segment_clearance(occ_map: OccupancyMap, dist: np.ndarray, a: list[float], b: list[float]) -> float:
    t = np.linspace(0.0, 1.0, 400)[:, None]
    pts = np.asarray(a) + (np.asarray(b) - np.asarray(a)) * t
    rc = occ_map.map_to_cell(pts)
    grid = occ_map.to_occupancy_grid()
    assert np.all(grid[rc[:, 0], rc[:, 1]] >= 0), "edge crosses unknown space"
    return float(dist[rc[:, 0], rc[:, 1]].min())


def test_geojson_has_the_nav2_sample_structure(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                               shared_dir: Path, office_files: dict[str, Path],
                                               office_map: OccupancyMap) -> None:
    out = tmp_path / "out"
    rc, _, err = _run(capsys, "export", str(office_files["map"]), "--format", "geojson",
                      "--out", str(out), "--labels", str(office_files["labels"]))
    assert rc == 0, err
    ours = json.loads((out / "route_graph.geojson").read_text(encoding="utf-8"))
    sample = _sample(shared_dir)
    assert set(ours) == set(sample) and ours["type"] == sample["type"] == "FeatureCollection"
    assert ours["crs"] == sample["crs"] and ours["name"] == sample["name"]

    def kinds(doc: dict) -> set[tuple]:
        return {(f["type"], f["geometry"]["type"], "startid" in f["properties"]) for f in doc["features"]}

    assert kinds(ours) == kinds(sample) == {("Feature", "Point", False), ("Feature", "MultiLineString", True)}
    nodes = {f["properties"]["id"]: f for f in ours["features"] if f["geometry"]["type"] == "Point"}
    edges = [f for f in ours["features"] if f["geometry"]["type"] == "MultiLineString"]
    ids = [f["properties"]["id"] for f in ours["features"]]
    assert len(ids) == len(set(ids)) and all(isinstance(i, int) and 0 <= i <= 65535 for i in ids)
    assert all(f["properties"]["frame"] == "map" for f in nodes.values())
    label_nodes = {f["properties"]["metadata"]["label_id"]: f for f in nodes.values()
                   if f["properties"]["metadata"]["kind"] == "label"}
    assert set(label_nodes) == {"D49", "D50", "B01", "C00"}
    assert label_nodes["D49"]["properties"]["metadata"]["name"] == "Johnny's cubicle"
    pairs = {(e["properties"]["startid"], e["properties"]["endid"]) for e in edges}
    dist = _obstacle_distance(office_map)
    for e in edges:
        s, t = e["properties"]["startid"], e["properties"]["endid"]
        assert (t, s) in pairs                                  # both directions
        (line,) = e["geometry"]["coordinates"]
        assert line == [nodes[s]["geometry"]["coordinates"], nodes[t]["geometry"]["coordinates"]]
        assert _segment_clearance(office_map, dist, *line) > 0.105   # robot radius
    # what Nav2's GeoJsonGraphFileLoader accepts as metadata: primitives, arrays of primitives, objects
    def loadable(meta: dict) -> bool:
        prim = (str, int, float, bool)
        return all(isinstance(v, prim) or (isinstance(v, list) and all(isinstance(x, prim) for x in v))
                   or (isinstance(v, dict) and loadable(v)) for v in meta.values())

    assert all(loadable(f["properties"]["metadata"]) for f in ours["features"])
    n = max(nodes) + 1
    adj = csr_matrix((np.ones(len(pairs)), tuple(np.array(sorted(pairs)).T)), shape=(n, n))
    assert connected_components(adj, directed=True, connection="strong")[0] == 1


def test_straight_only_leaves_rooms_apart(office_map: OccupancyMap, office_labels: list[Label]) -> None:
    labels, _ = snap_to_free(office_labels, office_map, 0.105)
    graph, notes = build_route_graph(office_map, labels, planned=False)
    assert len(graph.nodes) == len(labels)
    assert all(e.kind == "straight" for e in graph.edges)
    graph, notes = build_route_graph(office_map, labels, planned=True)
    assert any(e.kind == "planned" for e in graph.edges)
    assert not any("unconnected" in n for n in notes)


def test_pruning_keeps_the_graph_sparse(office_map: OccupancyMap) -> None:
    # three labels on one line along the corridor: A-C is redundant through B
    labs = [Label("A", "A", 0.5, 1.0), Label("B", "B", 3.0, 1.0), Label("C", "C", 5.5, 1.0)]
    graph, notes = build_route_graph(office_map, labs)
    links = {(e.start, e.end) for e in graph.edges}
    assert links == {(0, 1), (1, 0), (1, 2), (2, 1)} and notes == []
    assert route_graph_geojson(graph, generated="x")["date_generated"] == "x"


def test_unreachable_groups_are_reported(office_map: OccupancyMap) -> None:
    inside_store = Label("S", "Store", -1.0 + 189 * 0.05, -0.5 + 104 * 0.05)
    labs = [Label("A", "A", 0.5, 1.0), inside_store]
    graph, notes = build_route_graph(office_map, labs)
    assert graph.edges == ()
    assert any("2 unconnected groups" in n for n in notes)
    with pytest.raises(InputError, match="refuses a graph without nodes or edges"):
        route_graph_geojson(graph)       # Nav2's loader would reject the file


def test_label_in_collision_has_no_edges(office_map: OccupancyMap) -> None:
    labs = [Label("A", "A", 0.5, 1.0), Label("B", "B", 3.0, 1.0), Label("W", "Wall", 3.0, 2.05)]
    graph, notes = build_route_graph(office_map, labs)
    assert all(2 not in (e.start, e.end) for e in graph.edges)
    assert any(n.startswith("W (Wall)") and "collision" in n for n in notes)


def test_params_file_sets_the_robot_size(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                         office_files: dict[str, Path], office_map: OccupancyMap) -> None:
    params = office_files["dir"] / "nav2_params.yaml"
    params.write_text("global_costmap:\n  global_costmap:\n    ros__parameters:\n"
                      "      robot_radius: 0.2\n      footprint_padding: 0.0\n"
                      "      inflation_layer:\n        inflation_radius: 0.6\n")
    out = tmp_path / "out"
    rc, _, err = _run(capsys, "export", str(office_files["map"]), "--format", "geojson", "--out", str(out),
                      "--labels", str(office_files["labels"]), "--params", str(params))
    assert rc == 0, err
    assert "with 0.200 m clearance" in err
    doc = json.loads((out / "route_graph.geojson").read_text())
    nodes = {f["properties"]["id"]: f["geometry"]["coordinates"] for f in doc["features"]
             if f["geometry"]["type"] == "Point"}
    dist = _obstacle_distance(office_map)
    edges = [f for f in doc["features"] if f["geometry"]["type"] == "MultiLineString"]
    assert edges
    for e in edges:
        a, b = nodes[e["properties"]["startid"]], nodes[e["properties"]["endid"]]
        assert _segment_clearance(office_map, dist, a, b) > 0.2


# ------------------------------------------------------------------ bad input


@pytest.mark.parametrize(
    ("case", "needle"),
    [
        ("missing map", "not found"),
        ("bad labels", "labels[0]"),
        ("geojson without labels", "--labels"),
        ("negative radius", "--robot-radius"),
        ("out holds input", "the folder of the input"),
        ("out not empty", "not empty"),
    ],
)
def test_bad_input_exit_2_one_line_nothing_written(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                   office_files: dict[str, Path], case: str,
                                                   needle: str) -> None:
    out = tmp_path / "out"
    args = ["export", str(office_files["map"]), "--format", "nav2", "--out", str(out)]
    if case == "missing map":
        args[1] = str(office_files["dir"] / "nope.yaml")
    elif case == "bad labels":
        bad = office_files["dir"] / "bad.yaml"
        bad.write_text("frame: map\nlabels:\n  - {id: A, pose: [1]}\n")
        args += ["--labels", str(bad)]
    elif case == "geojson without labels":
        args[3] = "geojson"
    elif case == "negative radius":
        args += ["--robot-radius", "-0.1"]
    elif case == "out holds input":
        out = office_files["dir"]
        args[5] = str(out)
        args.append("--force")
    elif case == "out not empty":
        out.mkdir()
        (out / "keep.txt").write_text("mine")
    before = sorted(p.name for p in tmp_path.rglob("*"))
    rc, stdout, err = _run(capsys, *args)
    assert rc == 2 and stdout == ""
    assert err.count("\n") == 1 and err.startswith("error: ") and needle in err
    assert sorted(p.name for p in tmp_path.rglob("*")) == before     # nothing written, inputs intact


def test_force_replaces_an_existing_export(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                           office_files: dict[str, Path]) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "old.txt").write_text("old")
    rc, _, err = _run(capsys, "export", str(office_files["map"]), "--format", "ros1", "--out", str(out),
                      "--force")
    assert rc == 2 and "mapcal wrote" in err          # a folder of the user's is never replaced
    assert {p.name for p in out.iterdir()} == {"old.txt"}
    (out / "old.txt").unlink()
    rc, _, err = _run(capsys, "export", str(office_files["map"]), "--format", "nav2", "--out", str(out))
    assert rc == 0, err
    rc, _, err = _run(capsys, "export", str(office_files["map"]), "--format", "ros1", "--out", str(out),
                      "--force")
    assert rc == 0, err
    assert {p.name for p in out.iterdir()} == {"map.yaml", "map.pgm", MARKER}
    assert "mode" not in yaml.safe_load((out / "map.yaml").read_text())


def test_graph_routes_are_not_long_detours(office_map: OccupancyMap, office_labels: list[Label]) -> None:
    from scipy.sparse.csgraph import dijkstra

    from mapcal.nav.route import plan_route

    labels, _ = snap_to_free(office_labels, office_map, InflationParams().inscribed_radius)
    graph, notes = build_route_graph(office_map, labels)
    assert notes == []
    n = len(graph.nodes)
    xy = np.array([[nd.x, nd.y] for nd in graph.nodes])
    s = np.array([e.start for e in graph.edges])
    t = np.array([e.end for e in graph.edges])
    mat = csr_matrix((np.hypot(*(xy[s] - xy[t]).T), (s, t)), shape=(n, n))
    over_graph = dijkstra(mat, directed=True, indices=range(len(labels)))
    for a in range(len(labels)):
        for b in range(len(labels)):
            if a == b:
                continue
            planned = plan_route(office_map, (labels[a].x, labels[a].y), (labels[b].x, labels[b].y))
            assert planned.reachable
            # every label pair: graph route within 1.3x (shortcut ratio) of the planner's path, + slack
            # for the planner's smoothing and the graph's straight pieces
            assert over_graph[a, b] <= 1.3 * planned.length_m + 0.5


def test_snapped_labels_are_free_on_the_costmap(office_map: OccupancyMap, office_labels: list[Label]) -> None:
    from mapcal.nav.costmap import INSCRIBED_INFLATED_OBSTACLE, build_costmap

    for params in (InflationParams(), InflationParams(robot_radius=0.3), InflationParams(robot_radius=0.2,
                                                                                           footprint_padding=0.0)):
        labels, _ = snap_to_free(office_labels, office_map, params.inscribed_radius)
        costs = build_costmap(office_map.to_occupancy_grid(), office_map.resolution, office_map.origin,
                              params).costs
        rc = office_map.map_to_cell(np.array([[lab.x, lab.y] for lab in labels]))
        assert np.all(costs[rc[:, 0], rc[:, 1]] < INSCRIBED_INFLATED_OBSTACLE)


@pytest.mark.parametrize("seed", range(8))
def test_random_maps_edges_free_and_connectivity_matches_reachability(seed: int) -> None:
    from scipy.sparse.csgraph import connected_components as components

    from mapcal.nav.route import plan_route

    rng = np.random.default_rng(seed)
    grid = np.zeros((90, 90), dtype=np.int8)
    grid[[0, -1], :] = 100
    grid[:, [0, -1]] = 100
    for _ in range(9):                                   # random walls and blocks
        r, c = rng.integers(2, 80, size=2)
        h, w = (rng.integers(1, 4), rng.integers(10, 60)) if rng.random() < 0.5 else \
            (rng.integers(10, 60), rng.integers(1, 4))
        grid[r:r + h, c:c + w] = 100
    occ_map = OccupancyMap.from_occupancy_grid(grid, 0.05, (0.0, 0.0, 0.0))
    raw = [Label(f"L{i}", f"place {i}", *rng.uniform(0.2, 4.3, size=2)) for i in range(6)]
    labels, _ = snap_to_free(raw, occ_map, InflationParams().inscribed_radius)
    graph, _ = build_route_graph(occ_map, labels)
    dist = _obstacle_distance(occ_map)
    xy = {nd.id: (nd.x, nd.y) for nd in graph.nodes}
    for e in graph.edges:
        assert _segment_clearance(occ_map, dist, xy[e.start], xy[e.end]) > InflationParams().robot_radius
    n = len(graph.nodes)
    pairs = np.array([[e.start, e.end] for e in graph.edges]).reshape(-1, 2)
    _, comp = components(csr_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n)),
                         directed=False)
    for a in range(len(labels)):
        for b in range(a + 1, len(labels)):
            reach = plan_route(occ_map, labels[a].pose[:2], labels[b].pose[:2],
                               params=None).reachable
            assert (comp[a] == comp[b]) == reach, (labels[a].id, labels[b].id)


# ------------------------------------------------------------------ --params with a footprint

def test_export_snaps_with_the_footprint_inscribed_radius(tmp_path: Path,
                                                          capsys: pytest.CaptureFixture[str],
                                                          office_files: dict[str, Path]) -> None:
    (tmp_path / "params").mkdir()
    params = tmp_path / "params" / "jackal.yaml"   # outside --out's folder (the --out guard)
    params.write_text("footprint: '[[-0.21, -0.165], [-0.21, 0.165], [0.21, 0.165], [0.21, -0.165]]'\n"
                      "footprint_padding: 0.1\nodometry_topic: odom\n")
    rc, _, err = _run(capsys, "export", str(office_files["map"]), "--format", "nav2", "--labels",
                      str(office_files["labels"]), "--out", str(tmp_path / "out"), "--params", str(params))
    assert rc == 0, err
    assert "with 0.265 m clearance" in err                 # Jackal's inscribed radius, not 0.205
    assert err.count("warning: ") == 1 and "odometry_topic" in err
    rc, _, err = _run(capsys, "export", str(office_files["map"]), "--format", "nav2", "--labels",
                      str(office_files["labels"]), "--out", str(tmp_path / "out2"), "--params",
                      str(params), "--strict-params")
    assert rc == 2 and "odometry_topic" in err and not (tmp_path / "out2").exists()


def test_export_help_names_the_nav2_versions_that_load_waypoints(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["export", "--help"])
    text = capsys.readouterr().out
    assert "Jazzy and later" in text and "waypoint mode" in text
