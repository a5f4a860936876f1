"""Export a map (and its labels) for ROS navigation stacks: map_server files, poses, a route graph.

:func:`export_to_folder` is the whole ``mapcal export`` job.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

from mapcal.atomic import atomic_output_dir, prepare_output, with_images
from mapcal.errors import InputError
from mapcal.nav.costmap import InflationParams, inflation_warning

#: Largest --robot-radius / --inflation-radius accepted, metres (a robot, not a building).
MAX_RADIUS_M = 20.0


@dataclass(frozen=True)
class ExportResult:
    """What an export wrote: the files (their names in the output folder), notes and warnings."""

    files: list[str]
    notes: list[str]
    warnings: list[str] = dataclasses.field(default_factory=list)


def inflation_params(params_path: Path | None = None, *, robot_radius: float | None = None,
                     inflation_radius: float | None = None, strict: bool = False,
                     warnings: list[str] | None = None) -> InflationParams:
    """Costmap parameters: a ROS parameter file, then explicit radii (metres) over it.

    ``robot_radius`` replaces the file's footprint too (the robot becomes that
    disc). The file's warning (keys not used) is appended to ``warnings``, then
    Nav2's warning when the final ``inflation_radius`` is smaller than the
    inscribed radius (:func:`mapcal.nav.costmap.inflation_warning`);
    ``strict`` makes unknown keys errors (``--strict-params``).
    """
    base = InflationParams()
    found: list[str] = []
    if params_path is not None:
        from mapcal.nav.ros_params import read_nav_params

        loaded = read_nav_params(params_path, strict=strict)
        base = loaded.params.costmap
        radii = inflation_warning(base)  # said below, for the radii after the options
        found += [w for w in loaded.warnings if radii is None or not w.endswith(radii)]
    for name, value in (("robot_radius", robot_radius), ("inflation_radius", inflation_radius)):
        if value is not None and not 0 <= value <= MAX_RADIUS_M:  # also refuses NaN
            raise InputError(f"--{name.replace('_', '-')} {value:g}: must be 0..{MAX_RADIUS_M:g} "
                             f"metres ({name} of a robot's costmap)")
    if robot_radius is not None:  # the robot becomes that disc: the file's footprint no longer applies
        base = dataclasses.replace(base, robot_radius=robot_radius, footprint=())
    if inflation_radius is not None:
        base = dataclasses.replace(base, inflation_radius=inflation_radius)
    radii = inflation_warning(base)
    if radii is not None:
        given = [f"--{n}" for n, v in (("robot-radius", robot_radius),
                                        ("inflation-radius", inflation_radius)) if v is not None]
        source = " and ".join(given) or f"--params {params_path}"
        found.append(f"{source}: {radii}")
    if warnings is not None:
        warnings.extend(found)
    return base


def check_route_graph_size(n_labels: int) -> None:
    """Refuse, before any work, a route graph whose ids cannot fit Nav2's uint16 request ids.

    A graph joining ``n`` labels has ``n`` nodes and at least ``2 (n - 1)``
    directed edges in one id space, so ``3 n - 2`` ids; above
    :data:`~mapcal.semantic.export.MAX_ROUTE_ID` it cannot be exported.
    """
    from mapcal.semantic.export import MAX_ROUTE_ID

    if 3 * n_labels - 2 > MAX_ROUTE_ID:
        raise InputError(f"--labels: {n_labels} labels need at least {3 * n_labels - 2} route "
                         f"graph ids (a node per label and 2 directed edges to join each one), "
                         f"more than Nav2's uint16 ids allow ({MAX_ROUTE_ID}); export at most "
                         f"{(MAX_ROUTE_ID + 2) // 3} labels")


def export_to_folder(map_path: Path, fmt: str, out: Path, *, labels_path: Path | None = None,
                     inflation: InflationParams | None = None, dialect: str = "nav2",
                     snap: bool = True, straight_only: bool = False,
                     force: bool = False, params_path: Path | None = None) -> ExportResult:
    """Write the export of ``fmt`` (``ros1``, ``nav2`` or ``geojson``) into ``out`` atomically.

    Parameters
    ----------
    map_path : Path
        map_server YAML of the map to export.
    fmt : str
        One of :data:`mapcal.semantic.export.FORMATS`.
    labels_path : Path or None
        ``labels.yaml`` (map frame): poses / waypoints, the route graph's nodes.
    inflation : InflationParams or None
        Costmap used to move labels off obstacles and check graph edges.
    snap : bool
        Move labels in or too near an obstacle to the nearest reachable free cell.
    straight_only : bool
        GeoJSON: only straight label-to-label edges.
    params_path : Path or None
        The ROS parameter file ``inflation`` came from (an input: ``--out``
        may not overlap its folder).

    Raises
    ------
    InputError
        A label lies outside the map (``mapcal route`` refuses a start or goal there).
    """
    from mapcal.gridmap import load_map
    from mapcal.semantic.export import (
        export_map,
        write_poses,
        write_route_graph,
        write_waypoints,
    )
    from mapcal.semantic.labels import check_labels_on_map, load_labels, snap_to_free
    from mapcal.semantic.route_graph import build_route_graph

    target = prepare_output(out, force=force, inputs=[
        *with_images("MAP.yaml", map_path), ("--labels", labels_path), ("--params", params_path)])
    if fmt == "geojson" and labels_path is None:
        raise InputError("--format geojson: the route graph's nodes are labels; pass --labels labels.yaml")
    params = inflation or InflationParams()
    labels = load_labels(labels_path) if labels_path is not None else []
    if fmt == "geojson":
        check_route_graph_size(len(labels))
    occ_map = load_map(map_path, dialect=dialect)
    notes: list[str] = []
    if labels:  # as mapcal route refuses a start or goal outside the map
        check_labels_on_map(labels, occ_map, f"--labels {labels_path}")
    if labels and snap:
        # the labels' main region is the one holding most of them (as calibrate's fallback):
        # the largest free area can be the space outside the building
        labels, notes = snap_to_free(labels, occ_map, params.inscribed_radius, by_labels=True)
    written: list[Path] = []
    with atomic_output_dir(target) as tmp:
        if fmt in ("ros1", "nav2"):
            written += export_map(occ_map, tmp, fmt)
            if labels:
                written.append(write_poses(labels, tmp / "poses.yaml"))
            if labels and fmt == "nav2":
                written.append(write_waypoints(labels, tmp / "waypoints.yaml"))
        else:
            graph, graph_notes = build_route_graph(occ_map, labels, inflation=params,
                                                   planned=not straight_only)
            notes += graph_notes
            written.append(write_route_graph(graph, tmp / "route_graph.geojson"))
    return ExportResult([p.name for p in written], notes, list(occ_map.warnings))
