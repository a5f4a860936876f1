"""Exports for navigation stacks: map_server files, named poses, a Nav2 route graph.

``mapcal export MAP.yaml --format F --out DIR [--labels labels.yaml]`` writes:

``ros1``
    ``map.yaml`` + ``map.pgm`` as ROS 1 ``map_saver`` writes them (trinary
    254 / 0 / 205, ``occupied_thresh: 0.65``, ``free_thresh: 0.196``,
    ``negate: 0``, no ``mode`` key); with labels also ``poses.yaml``.
``nav2``
    The same with ``mode: trinary`` (Nav2's ``map_saver_cli``); with labels
    also ``poses.yaml`` and ``waypoints.yaml``.
``geojson``
    ``route_graph.geojson``: a Nav2 Route Server graph whose nodes are the
    labels (needs labels).

The thresholds are never 0.25 (``map_saver_cli``'s default ``free_thresh``):
with 0.25 the unknown gray 205 (p = 0.196) reads back as *free*.

``poses.yaml`` — named poses, one ``geometry_msgs/Pose`` per label, keyed by
label id, in the map frame::

    frame_id: map
    poses:
      D49:
        name: Johnny's cubicle
        aliases: [johnny]
        pose: [x, y, theta]          # metres, radians (nav2_docking dock-database style)
        has_heading: true            # false: the label has no heading, theta is 0.0
        position: {x: .., y: .., z: 0.0}
        orientation: {x: 0.0, y: 0.0, z: sin(theta/2), w: cos(theta/2)}

``waypoints.yaml`` — the Nav2 RViz panel's waypoint file (load it with the
panel's "Load WPs"): ``waypoints: {waypoint0: {pose: [x, y, z], orientation:
[w, x, y, z]}, ...}`` in label order (the panel writes ``w`` first).

``route_graph.geojson`` follows ``nav2_route/graphs/sample_graph.geojson``: a
``FeatureCollection`` with the sample's ``name``, ``crs`` and
``date_generated`` members; ``Point`` node features with integer
``properties.id``, ``frame: map`` and ``metadata`` (``label_id``, ``name``,
``aliases``, ``yaw`` or ``kind: via``); ``MultiLineString`` edge features with
``id``, ``startid``, ``endid`` and ``metadata`` (``length_m``, ``kind``). Node
and edge ids share one space (nodes 0..N-1, edges after), and fit Nav2's
``uint16`` request ids. No fixed ``cost`` is written, so the Route Server's
edge scorers (``DistanceScorer``, ...) decide.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from mapcal.atomic import atomic_write_bytes
from mapcal.errors import InputError
from mapcal.gridmap import OccupancyMap, save_map
from mapcal.semantic.labels import Label
from mapcal.yamlio import dump_yaml

if TYPE_CHECKING:   # annotations only: route_graph loads SciPy, which `mapcal --help` must not
    from mapcal.semantic.route_graph import RouteGraph

__all__ = [
    "FORMATS",
    "MAX_ROUTE_ID",
    "export_map",
    "poses_document",
    "route_graph_geojson",
    "waypoints_document",
    "write_poses",
    "write_route_graph",
    "write_waypoints",
]

#: Export formats of ``mapcal export``.
FORMATS = ("ros1", "nav2", "geojson")

#: Largest node / edge id a Nav2 ``ComputeRoute`` request can name (``uint16``).
MAX_ROUTE_ID = 65535

#: The ``crs`` member of Nav2's sample graphs (a QGIS artefact the loader ignores).
SAMPLE_CRS = {"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::3857"}}


def _date_generated() -> str:
    """Now, in the Nav2 sample's date style; ``$SOURCE_DATE_EPOCH`` (reproducible builds) wins."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH", "")
    stamp = time.gmtime(int(epoch)) if epoch.isascii() and epoch.isdigit() else time.localtime()
    return time.strftime("%a %b %d %I:%M:%S %p %Z %Y", stamp)


def _yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by ``yaw`` radians about +z."""
    return (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))


def export_map(occ_map: OccupancyMap, out_dir: Path, fmt: str) -> list[Path]:
    """Write ``map.yaml`` + ``map.pgm`` into ``out_dir`` as map_saver does.

    Parameters
    ----------
    occ_map : OccupancyMap
        The map; its OccupancyGrid values decide the gray values (254 / 0 / 205).
    out_dir : Path
        An existing folder.
    fmt : {"ros1", "nav2"}
        ``nav2`` adds ``mode: trinary``.

    Returns
    -------
    list of Path
        The YAML and the PGM.
    """
    if fmt not in ("ros1", "nav2"):
        raise InputError(f"--format {fmt!r} has no map files; use ros1 or nav2")
    y = save_map(occ_map, Path(out_dir) / "map.yaml", mode_key=(fmt == "nav2"))
    return [y, y.with_suffix(".pgm")]


def _r(value: float, digits: int = 6) -> float:
    """Round for files: 6 decimals = micrometres (positions), 9 for unit quaternions."""
    return round(float(value), digits) + 0.0   # + 0.0 turns -0.0 into 0.0


def poses_document(labels: Sequence[Label]) -> dict[str, Any]:
    """Named poses of ``labels`` (layout in the module docstring), map frame.

    Positions are rounded to micrometres, angles to 1e-9 rad.
    """
    poses: dict[str, Any] = {}
    for lab in labels:
        theta = 0.0 if lab.yaw is None else _r(lab.yaw, 9)
        qx, qy, qz, qw = (_r(q, 9) for q in _yaw_quaternion(theta))
        x, y = _r(lab.x), _r(lab.y)
        entry: dict[str, Any] = {"name": lab.name}
        if lab.aliases:
            entry["aliases"] = list(lab.aliases)
        entry.update({
            "pose": [x, y, theta],
            "has_heading": lab.yaw is not None,
            "position": {"x": x, "y": y, "z": 0.0},
            "orientation": {"x": qx, "y": qy, "z": qz, "w": qw},
        })
        poses[lab.id] = entry
    return {"frame_id": "map", "poses": poses}


def waypoints_document(labels: Sequence[Label]) -> dict[str, Any]:
    """The Nav2 RViz panel's waypoint file for ``labels`` (orientation ``[w, x, y, z]``)."""
    out: dict[str, Any] = {}
    for i, lab in enumerate(labels):
        qx, qy, qz, qw = (_r(q, 9) for q in _yaw_quaternion(0.0 if lab.yaw is None else lab.yaw))
        out[f"waypoint{i}"] = {"pose": [_r(lab.x), _r(lab.y), 0.0],
                               "orientation": [qw, qx, qy, qz]}
    return {"waypoints": out}


def _dump_yaml(doc: dict[str, Any], header: str) -> bytes:
    body = dump_yaml(doc, sort_keys=False, default_flow_style=None, allow_unicode=True)
    return (header + body).encode("utf-8")


def write_poses(labels: Sequence[Label], path: Path) -> Path:
    """Write :func:`poses_document` to ``path`` (atomic)."""
    header = ("# mapcal named poses: one geometry_msgs/Pose per label, map frame.\n"
              "# pose: [x, y, theta] in metres / radians; has_heading false means any heading.\n")
    return atomic_write_bytes(path, _dump_yaml(poses_document(labels), header))


def write_waypoints(labels: Sequence[Label], path: Path) -> Path:
    """Write :func:`waypoints_document` to ``path`` (atomic)."""
    header = ("# Nav2 RViz panel waypoints (frame map), one per mapcal label in labels order;\n"
              "# orientation is [w, x, y, z] as the panel writes it.\n")
    return atomic_write_bytes(path, _dump_yaml(waypoints_document(labels), header))


def route_graph_geojson(graph: RouteGraph, *, generated: str | None = None) -> dict[str, Any]:
    """The GeoJSON document of ``graph`` in the Nav2 Route Server layout.

    Parameters
    ----------
    graph : RouteGraph
        Nodes and directed edges (map frame, metres).
    generated : str, optional
        ``date_generated`` text (default: now, in the sample's ``date`` style).

    Returns
    -------
    dict
        ``FeatureCollection`` ready for ``json.dumps``.

    Raises
    ------
    InputError
        No node or no edge (Nav2's ``GeoJsonGraphFileLoader`` refuses such a
        graph), or more ids than a Nav2 request can address (``uint16``).
    """
    if not graph.nodes or not graph.edges:
        raise InputError(
            f"route graph has {len(graph.nodes)} node(s) and {len(graph.edges)} edge(s): Nav2's "
            "GeoJsonGraphFileLoader refuses a graph without nodes or edges; give at least two "
            "labels that the robot can travel between")
    last = len(graph.nodes) + len(graph.edges) - 1
    if last > MAX_ROUTE_ID:
        raise InputError(f"route graph needs ids up to {last}, more than Nav2's uint16 ids allow "
                         f"({MAX_ROUTE_ID}); export fewer labels")
    features: list[dict[str, Any]] = []
    for node in graph.nodes:
        if node.label is not None:
            meta: dict[str, Any] = {"kind": "label", "label_id": node.label.id,
                                    "name": node.label.name}
            if node.label.aliases:
                meta["aliases"] = list(node.label.aliases)
            if node.label.yaw is not None:
                meta["yaw"] = _r(node.label.yaw, 9)
        else:
            meta = {"kind": "via"}
        features.append({
            "type": "Feature",
            "properties": {"id": node.id, "frame": "map", "metadata": meta},
            "geometry": {"type": "Point", "coordinates": [_r(node.x), _r(node.y)]},
        })
    for edge in graph.edges:
        a, b = graph.node(edge.start), graph.node(edge.end)
        features.append({
            "type": "Feature",
            "properties": {"id": edge.id, "startid": edge.start, "endid": edge.end,
                           "metadata": {"length_m": _r(edge.length_m), "kind": edge.kind}},
            "geometry": {"type": "MultiLineString",
                         "coordinates": [[[_r(a.x), _r(a.y)], [_r(b.x), _r(b.y)]]]},
        })
    return {
        "type": "FeatureCollection",
        "name": "graph",
        "crs": SAMPLE_CRS,
        "date_generated": generated if generated is not None else _date_generated(),
        "features": features,
    }


def write_route_graph(graph: RouteGraph, path: Path, *, generated: str | None = None) -> Path:
    """Write :func:`route_graph_geojson` to ``path`` (atomic, UTF-8, one feature per line)."""
    doc = route_graph_geojson(graph, generated=generated)
    head = {k: v for k, v in doc.items() if k != "features"}
    lines = ["{"] + [f"    {json.dumps(k)}: {json.dumps(v, ensure_ascii=False)}," for k, v in head.items()]
    feats = [json.dumps(f, ensure_ascii=False) for f in doc["features"]]
    lines.append('    "features": [')
    lines += [f"        {f}," for f in feats[:-1]] + ([f"        {feats[-1]}"] if feats else [])
    lines += ["    ]", "}"]
    return atomic_write_bytes(path, ("\n".join(lines) + "\n").encode("utf-8"))
