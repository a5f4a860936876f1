"""A route graph over the labels: nodes at named places, collision-free straight edges.

The graph is what the Nav2 Route Server consumes (:mod:`semantic.export`
writes it as GeoJSON). Nav2 follows a route edge as the straight line between
its two nodes, so every edge here is a straight segment that is checked to be
collision-free on the inflated costmap (every sample along it, 1/8 cell
apart, has a cost below ``INSCRIBED_INFLATED_OBSTACLE``; unknown cells are
not crossed). Building it:

1. *Straight edges*: every pair of labels whose segment is free.
2. *Pruning*: an edge i–j is dropped when some label k has free edges i–k and
   k–j with ``d(i,k) + d(k,j) <= (1 + detour) * d(i,j)`` — going through k is
   almost as short, so the graph stays sparse while shortest routes over it
   stay within ``detour`` of those over the full visibility graph.
3. *Planned connections*: labels that no straight edge connects (rooms behind
   doors) are joined by a global plan (navfn-style Dijkstra on the same
   costmap, through known space only) between the nearest pair of labels of two
   unconnected groups; the plan is cut into the fewest straight free pieces
   (greedy farthest-visible), whose corners become extra ``via`` nodes.

Every edge is listed in both directions (Nav2 edges are directed).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, dijkstra

from mapcal.gridmap import OccupancyMap
from nav.costmap import INSCRIBED_INFLATED_OBSTACLE, Costmap, InflationParams, build_costmap
from nav.dijkstra import NavfnParams, build_graph, descend, navfn_potential, traversal_costs
from semantic.labels import Label

__all__ = ["GraphEdge", "GraphNode", "RouteGraph", "build_route_graph", "segments_free"]

#: Samples per cell along a checked segment.
SAMPLES_PER_CELL = 8


@dataclass(frozen=True)
class GraphNode:
    """A route-graph node in the map frame (metres); ``label`` is None for a via node."""

    id: int
    x: float
    y: float
    label: Label | None = None


@dataclass(frozen=True)
class GraphEdge:
    """A directed straight edge between two nodes; ``kind`` is ``straight`` or ``planned``."""

    id: int
    start: int
    end: int
    length_m: float
    kind: str


@dataclass(frozen=True)
class RouteGraph:
    """Nodes (labels first, in input order, then via nodes) and directed edges."""

    nodes: tuple[GraphNode, ...]
    edges: tuple[GraphEdge, ...]

    def node(self, node_id: int) -> GraphNode:
        """The node with id ``node_id``."""
        return self.nodes[node_id]


def segments_free(costmap: Costmap, starts: np.ndarray, ends: np.ndarray,
                  max_cost: int = INSCRIBED_INFLATED_OBSTACLE - 1) -> np.ndarray:
    """Whether straight segments stay on cells with cost <= ``max_cost``.

    Parameters
    ----------
    costmap : Costmap
        Costs in OccupancyGrid order (row 0 = bottom), its origin and resolution.
    starts, ends : ndarray of shape (N, 2)
        Segment end points in the map frame, metres.
    max_cost : int
        Highest acceptable cost (252: anything below inscribed; 255 unknown and
        253/254 are refused).

    Returns
    -------
    ndarray of shape (N,), bool
        True where every sample along the segment (spacing 1/8 cell, end
        points included) lies inside the map on an acceptable cell.
    """
    p = np.asarray(starts, dtype=float).reshape(-1, 2)
    q = np.asarray(ends, dtype=float).reshape(-1, 2)
    if len(p) == 0:
        return np.zeros(0, dtype=bool)
    res = costmap.resolution
    length = np.hypot(*(q - p).T)
    counts = np.ceil(length / res * SAMPLES_PER_CELL).astype(np.int64) + 1
    seg = np.repeat(np.arange(len(p)), counts)
    first = np.cumsum(counts) - counts
    k = np.arange(int(counts.sum())) - np.repeat(first, counts)
    t = k / np.maximum(np.repeat(counts, counts) - 1, 1)
    pts = p[seg] + (q[seg] - p[seg]) * t[:, None]
    x0, y0 = costmap.origin[0], costmap.origin[1]
    col = np.floor((pts[:, 0] - x0) / res).astype(np.int64)
    row = np.floor((pts[:, 1] - y0) / res).astype(np.int64)
    h, w = costmap.shape
    inside = (row >= 0) & (row < h) & (col >= 0) & (col < w)
    ok = inside.copy()
    ok[inside] = costmap.costs[row[inside], col[inside]] <= max_cost
    bad = np.bincount(seg, weights=~ok, minlength=len(p))
    return bad == 0


def _straight_pairs(costmap: Costmap, xy: np.ndarray) -> np.ndarray:
    """(N, N) bool: label pairs joined by a free straight segment (diagonal False)."""
    n = len(xy)
    i, j = np.triu_indices(n, k=1)
    free = segments_free(costmap, xy[i], xy[j])
    out = np.zeros((n, n), dtype=bool)
    out[i[free], j[free]] = True
    return out | out.T


def _prune(adj: np.ndarray, dist: np.ndarray, detour: float) -> np.ndarray:
    """Drop edges i-j that a third node k bridges within (1 + detour) of d(i, j)."""
    n = len(adj)
    if n < 3:
        return adj
    via = np.where(adj, dist, np.inf)
    # best two-hop length i -> k -> j over k, for all (i, j) at once
    two_hop = np.min(via[:, :, None] + via[None, :, :], axis=1)
    redundant = adj & (two_hop <= (1.0 + detour) * dist)
    return adj & ~redundant


def _simplify(costmap: Costmap, path_xy: np.ndarray, window: int = 400) -> np.ndarray:
    """Fewest-corner straight free pieces along a planned path (greedy farthest visible)."""
    keep = [0]
    i, last = 0, len(path_xy) - 1
    while i < last:
        cand = np.arange(i + 1, min(last, i + window) + 1)
        free = segments_free(costmap, np.repeat(path_xy[i:i + 1], len(cand), axis=0), path_xy[cand])
        j = int(cand[np.flatnonzero(free)[-1]]) if free.any() else i + 1
        keep.append(j)
        i = j
    return path_xy[keep]


class _Groups:
    """Union-find over label indices."""

    def __init__(self, labels_of: np.ndarray) -> None:
        self.parent = list(range(int(labels_of.max()) + 1 if len(labels_of) else 0))
        self.of = [int(c) for c in labels_of]

    def root(self, a: int) -> int:
        g = self.of[a]
        while self.parent[g] != g:
            g = self.parent[g]
        return g

    def join(self, a: int, b: int) -> None:
        self.parent[self.root(a)] = self.root(b)

    def count(self) -> int:
        return len({self.root(a) for a in range(len(self.of))})


class _Connector:
    """Planned label-to-label connections on one costmap, potentials cached per source label.

    Plans go through known space only (``allow_unknown`` False). A computed
    potential also tells which labels are reachable at all, so pairs across
    unreachable groups are skipped without planning.
    """

    def __init__(self, costmap: Costmap, xy: np.ndarray, placeable: np.ndarray) -> None:
        self.costmap = costmap
        self.xy = xy
        self.placeable = placeable
        self.trav = traversal_costs(costmap.costs, NavfnParams(allow_unknown=False))
        self.graph = build_graph(self.trav)
        res, (x0, y0) = costmap.resolution, costmap.origin[:2]
        self.rc = np.stack([np.floor((xy[:, 1] - y0) / res), np.floor((xy[:, 0] - x0) / res)],
                           axis=1).astype(np.int64)
        self.potentials: dict[int, np.ndarray] = {}
        self.reach_class: dict[int, int] = {}

    def _potential(self, a: int) -> np.ndarray:
        if a not in self.potentials:
            pot = navfn_potential(self.trav, (int(self.rc[a, 0]), int(self.rc[a, 1])), self.graph)
            self.potentials[a] = pot
            cls = self.reach_class.get(a, len(self.potentials))
            finite = np.isfinite(pot[self.rc[:, 0], self.rc[:, 1]]) & self.placeable
            for k in np.flatnonzero(finite):
                self.reach_class.setdefault(int(k), cls)
        return self.potentials[a]

    def known_apart(self, a: int, b: int) -> bool:
        """True when a computed potential showed that a and b cannot reach each other."""
        for p, q in ((a, b), (b, a)):
            if p in self.reach_class and self.reach_class.get(q) != self.reach_class[p]:
                return True
        return False

    def corners(self, a: int, b: int) -> np.ndarray | None:
        """Simplified planned path from label a to label b (map frame, (K, 2)), None if unreachable."""
        if not (self.placeable[a] and self.placeable[b]) or self.known_apart(a, b):
            return None
        src, dst = (b, a) if b in self.potentials and a not in self.potentials else (a, b)
        pot = self._potential(src)
        if not math.isfinite(pot[self.rc[dst, 0], self.rc[dst, 1]]):
            return None
        cells = descend(pot, self.trav, (int(self.rc[dst, 0]), int(self.rc[dst, 1])))
        res, (x0, y0) = self.costmap.resolution, self.costmap.origin[:2]
        centres = np.stack([x0 + (cells[:, 1] + 0.5) * res, y0 + (cells[:, 0] + 0.5) * res], axis=1)
        path = np.vstack([self.xy[dst], centres[1:-1], self.xy[src]])
        out = _simplify(self.costmap, path)
        return out if src == b else out[::-1]


def _add_chain(conn: _Connector, corners: np.ndarray, a: int, b: int, nodes: list[GraphNode],
               links: list[tuple[int, int, str]], merge_m: float) -> None:
    """Add the planned connection a -> corners -> b with straight links.

    An inner corner reuses an existing via node within ``merge_m`` when both
    straight pieces to and from that node are free; otherwise it becomes a new
    via node. Links already present are not added twice.
    """
    chain = [a]
    for k in range(1, len(corners) - 1):
        prev = np.array([nodes[chain[-1]].x, nodes[chain[-1]].y])
        nxt = corners[k + 1]
        vias = [nd for nd in nodes if nd.label is None and nd.id != chain[-1]]
        chosen = None
        if vias:
            vxy = np.array([[nd.x, nd.y] for nd in vias])
            d = np.hypot(*(vxy - corners[k]).T)
            for idx in np.argsort(d)[: 4]:
                if d[idx] > merge_m:
                    break
                both = segments_free(conn.costmap, np.array([prev, vxy[idx]]), np.array([vxy[idx], nxt]))
                if both.all():
                    chosen = vias[idx].id
                    break
        if chosen is None:
            nodes.append(GraphNode(len(nodes), float(corners[k][0]), float(corners[k][1]), None))
            chosen = len(nodes) - 1
        chain.append(chosen)
    chain.append(b)
    have = {(min(s, e), max(s, e)) for s, e, _ in links}
    for s, e in zip(chain[:-1], chain[1:]):
        key = (min(s, e), max(s, e))
        if s != e and key not in have:
            links.append((s, e, "planned"))
            have.add(key)


def _graph_distances(nodes: list[GraphNode], links: list[tuple[int, int, str]], source: int) -> np.ndarray:
    """Shortest distances (m) over the current links from node ``source`` to every node."""
    n = len(nodes)
    if not links:
        out = np.full(n, np.inf)
        out[source] = 0.0
        return out
    a = np.array([link[0] for link in links])
    b = np.array([link[1] for link in links])
    xy = np.array([[nd.x, nd.y] for nd in nodes])
    w = np.maximum(np.hypot(*(xy[a] - xy[b]).T), 1e-9)
    mat = csr_matrix((np.concatenate([w, w]), (np.concatenate([a, b]), np.concatenate([b, a]))),
                     shape=(n, n))
    return dijkstra(mat, directed=True, indices=source)


def build_route_graph(
    occ_map: OccupancyMap,
    labels: Sequence[Label],
    *,
    inflation: InflationParams | None = None,
    detour: float = 0.05,
    planned: bool = True,
    shortcut_ratio: float = 1.3,
    neighbours: int = 4,
    merge_m: float = 0.5,
) -> tuple[RouteGraph, list[str]]:
    """Build the route graph of ``labels`` on ``occ_map``.

    Parameters
    ----------
    occ_map : OccupancyMap
        The (calibrated) map.
    labels : sequence of Label
        Places in the map frame (metres); they should be in free space
        (:func:`semantic.labels.snap_to_free` with the inscribed radius).
    inflation : InflationParams, optional
        Costmap parameters (robot radius, inflation); ROS defaults otherwise.
    detour : float
        Pruning tolerance of straight edges, a fraction of the direct distance (>= 0).
    planned : bool
        Add planned connections (extra via nodes): first to join groups of
        labels that straight edges leave apart (nearest pairs first), then
        *shortcuts*: a label and one of its ``neighbours`` nearest labels get
        a direct planned connection when the graph's route between them is
        longer than ``shortcut_ratio`` times the planned path.
    shortcut_ratio : float
        See ``planned`` (> 1).
    neighbours : int
        See ``planned`` (>= 0).
    merge_m : float
        A planned corner reuses an existing via node this close (metres) when
        the straight pieces through it stay free, so that connections share
        corridor corners instead of stacking near-duplicate nodes.

    Returns
    -------
    graph : RouteGraph
        Label nodes first (node id = label index), via nodes after, then edges
        with ids following the node ids (one id space, as in Nav2's samples).
    notes : list of str
        Labels in collision (no edges), groups left unconnected.
    """
    grid = occ_map.to_occupancy_grid()
    costmap = build_costmap(grid, occ_map.resolution, occ_map.origin, inflation)
    n = len(labels)
    xy = np.array([[lab.x, lab.y] for lab in labels], dtype=float).reshape(-1, 2)
    notes: list[str] = []
    placeable = segments_free(costmap, xy, xy)
    for lab, ok in zip(labels, placeable):
        if not ok:
            notes.append(f"{lab.describe()} at ({lab.x:.3f}, {lab.y:.3f}) is in collision on the "
                         "inflated costmap (or outside the map, or in unknown space): no edges")
    dist = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
    adj = _prune(_straight_pairs(costmap, xy), dist, detour) if n else np.zeros((0, 0), bool)

    nodes = [GraphNode(i, float(x), float(y), lab) for i, (lab, (x, y)) in enumerate(zip(labels, xy))]
    links: list[tuple[int, int, str]] = [(int(i), int(j), "straight")
                                         for i, j in zip(*np.nonzero(np.triu(adj)))]
    if planned and n > 1:
        conn = _Connector(costmap, xy, placeable)
        _, comp = connected_components(csr_matrix(adj), directed=False)
        groups = _Groups(comp)
        _join_groups(conn, dist, groups, nodes, links, merge_m)
        _add_shortcuts(conn, dist, nodes, links, shortcut_ratio, neighbours, merge_m)
        if groups.count() > 1:
            parts: dict[int, list[str]] = {}
            for a in range(n):
                parts.setdefault(groups.root(a), []).append(labels[a].id)
            listing = "; ".join(", ".join(v) for v in parts.values())
            notes.append(f"route graph has {len(parts)} unconnected groups (no path between them on "
                         f"the costmap): {listing}")

    edges: list[GraphEdge] = []
    next_id = len(nodes)
    for a, b, kind in links:
        length = math.hypot(nodes[b].x - nodes[a].x, nodes[b].y - nodes[a].y)
        for s, e in ((a, b), (b, a)):
            edges.append(GraphEdge(next_id, s, e, length, kind))
            next_id += 1
    return RouteGraph(tuple(nodes), tuple(edges)), notes


def _join_groups(conn: _Connector, dist: np.ndarray, groups: _Groups, nodes: list[GraphNode],
                 links: list[tuple[int, int, str]], merge_m: float) -> None:
    """Kruskal-style: nearest label pairs of different groups first, until one group remains."""
    i, j = np.triu_indices(len(dist), k=1)
    order = np.argsort(dist[i, j], kind="stable")
    for a, b in zip(i[order].tolist(), j[order].tolist()):
        if groups.count() == 1:
            break
        if groups.root(a) == groups.root(b):
            continue
        corners = conn.corners(a, b)
        if corners is not None:
            _add_chain(conn, corners, a, b, nodes, links, merge_m)
            groups.join(a, b)


def _add_shortcuts(conn: _Connector, dist: np.ndarray, nodes: list[GraphNode],
                   links: list[tuple[int, int, str]], ratio: float, neighbours: int,
                   merge_m: float) -> None:
    """Direct planned connections to near labels the graph only reaches by a long detour."""
    n = len(dist)
    for a in range(n):
        if not conn.placeable[a]:
            continue
        near = [int(b) for b in np.argsort(dist[a], kind="stable") if b != a][:neighbours]
        graph_d = _graph_distances(nodes, links, a)
        for b in near:
            if graph_d[b] <= ratio * dist[a, b]:
                continue  # the planned path is at least the straight distance: no gain possible
            corners = conn.corners(a, b)
            if corners is None:
                continue
            length = float(np.sum(np.hypot(*np.diff(corners, axis=0).T)))
            if graph_d[b] > ratio * length:
                _add_chain(conn, corners, a, b, nodes, links, merge_m)
                graph_d = _graph_distances(nodes, links, a)
