"""A route graph over the labels: nodes at named places, collision-free straight edges.

The graph is what the Nav2 Route Server consumes (:mod:`mapcal.semantic.export`
writes it as GeoJSON). Nav2 follows a route edge as the straight line between
its two nodes, so every edge here is a straight segment that is checked to be
collision-free on the inflated costmap (every sample along it, 1/8 cell
apart, has a cost below ``INSCRIBED_INFLATED_OBSTACLE``; unknown cells are
not crossed). Building it:

1. *Straight edges*: label pairs (all pairs for up to 64 labels, else each
   label's 12 nearest) whose segment is free.
2. *Pruning*: an edge i–j is dropped when some label k has free edges i–k and
   k–j with ``d(i,k) + d(k,j) <= (1 + detour) * d(i,j)`` — going through k is
   almost as short, so the graph stays sparse while shortest routes over it
   stay within ``detour`` of those over the full visibility graph.
3. *Planned connections*: one multi-source Dijkstra from all labels at once
   (navfn-style traversal costs on the same costmap, known space only) grows
   a shortest-path tree from every label over its region of nearest cells.
   Two labels whose regions touch are geodesic neighbours, joined by the
   cheapest path through their common border (a geodesic Delaunay graph:
   connected wherever the free space is). The union of these paths is a
   roadmap whose branches follow the trees cell for cell, so paths to
   different neighbours share their trunk and part at *junctions*; routes
   through the graph pass junctions instead of detouring via other labels.
   Each roadmap branch between labels and junctions is cut into the fewest
   straight free pieces (greedy farthest-visible); junctions and corners
   become ``via`` nodes.
4. *Detour pruning*: longest first, a link is dropped when the rest of the
   graph joins its ends within ``(1 + detour)`` of its length; via nodes
   left without links are dropped.

Every edge is listed in both directions (Nav2 edges are directed).
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, dijkstra
from scipy.spatial import cKDTree

from mapcal.gridmap import OccupancyMap, cell_to_map, map_to_cell
from mapcal.nav.costmap import INSCRIBED_INFLATED_OBSTACLE, Costmap, InflationParams, build_costmap
from mapcal.nav.dijkstra import NavfnParams, build_graph, traversal_costs
from mapcal.semantic.labels import Label

__all__ = ["GraphEdge", "GraphNode", "RouteGraph", "build_route_graph", "segments_free"]

#: Samples per cell along a checked segment.
SAMPLES_PER_CELL = 8
#: Up to this many labels every pair is tried for a straight edge; beyond, each label's nearest.
ALL_PAIRS_UP_TO = 64
STRAIGHT_NEIGHBOURS = 12
#: Samples checked at once by :func:`segments_free` (bounds memory).
CHUNK_SAMPLES = 2_000_000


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
    out = np.zeros(len(p), dtype=bool)
    if len(p) == 0:
        return out
    counts = np.ceil(np.hypot(*(q - p).T) / costmap.resolution * SAMPLES_PER_CELL).astype(np.int64) + 1
    chunk = np.cumsum(counts) // CHUNK_SAMPLES
    for c in np.unique(chunk):
        sel = np.flatnonzero(chunk == c)
        out[sel] = _segments_free_chunk(costmap, p[sel], q[sel], counts[sel], max_cost)
    return out


def _segments_free_chunk(costmap: Costmap, p: np.ndarray, q: np.ndarray, counts: np.ndarray,
                         max_cost: int) -> np.ndarray:
    seg = np.repeat(np.arange(len(p)), counts)
    first = np.cumsum(counts) - counts
    k = np.arange(int(counts.sum())) - np.repeat(first, counts)
    t = k / np.maximum(np.repeat(counts, counts) - 1, 1)
    pts = p[seg] + (q[seg] - p[seg]) * t[:, None]
    row, col = map_to_cell(pts, costmap.resolution, costmap.origin).T
    h, w = costmap.shape
    inside = (row >= 0) & (row < h) & (col >= 0) & (col < w)
    ok = inside.copy()
    ok[inside] = costmap.costs[row[inside], col[inside]] <= max_cost
    bad = np.bincount(seg, weights=~ok, minlength=len(p))
    return bad == 0


def _candidate_pairs(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(i, j) with i < j: all pairs for few labels, else each label's nearest neighbours."""
    n = len(xy)
    if n <= ALL_PAIRS_UP_TO:
        return np.triu_indices(n, k=1)
    _, nb = cKDTree(xy).query(xy, k=min(n, STRAIGHT_NEIGHBOURS + 1))
    i = np.repeat(np.arange(n), nb.shape[1])
    j = nb.ravel()
    lo, hi = np.minimum(i, j), np.maximum(i, j)
    keep = lo != hi
    pairs = np.unique(np.stack([lo[keep], hi[keep]], axis=1), axis=0)
    return pairs[:, 0], pairs[:, 1]


def _straight_links(costmap: Costmap, xy: np.ndarray, detour: float) -> list[tuple[int, int]]:
    """Free straight label pairs, minus those a third label bridges within (1 + detour)."""
    i, j = _candidate_pairs(xy)
    free = segments_free(costmap, xy[i], xy[j])
    i, j = i[free], j[free]
    if len(i) == 0:
        return []
    n = len(xy)
    d = np.hypot(*(xy[i] - xy[j]).T)
    via = csr_matrix((np.concatenate([d, d]) + 1e-12, (np.concatenate([i, j]), np.concatenate([j, i]))),
                     shape=(n, n)).toarray()
    via[via == 0] = np.inf
    keep = np.ones(len(i), dtype=bool)
    for start in range(0, len(i), 4096):       # chunks of edges x all middle labels
        sl = slice(start, start + 4096)
        two_hop = np.min(via[i[sl]] + via[j[sl]], axis=1)
        keep[sl] = two_hop > (1.0 + detour) * d[sl]
    return list(zip(i[keep].tolist(), j[keep].tolist(), strict=True))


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


@dataclass(frozen=True)
class _Neighbour:
    """Two labels whose geodesic regions touch, and the cheapest path between them."""

    a: int
    b: int
    cost: float             # traversal-cost units
    cells: np.ndarray       # (K, 2) grid cells (row from bottom, col) from label a to label b


def _geodesic_neighbours(costmap: Costmap, rc: np.ndarray, usable: np.ndarray) -> list[_Neighbour]:
    """Label pairs whose nearest-label regions touch (one multi-source Dijkstra), cheapest first.

    Uses the planner's grid graph (:func:`mapcal.nav.dijkstra.build_graph`): node
    ``GridGraph.node((r, c))`` of the padded grid, CSR weights, inf = no edge.
    """
    trav = traversal_costs(costmap.costs, NavfnParams(allow_unknown=False))
    graph = build_graph(trav, undirected=False)   # every edge in both directions: scanned below
    h, w = costmap.shape
    inside = (rc[:, 0] >= 0) & (rc[:, 0] < h) & (rc[:, 1] >= 0) & (rc[:, 1] < w)
    ok = usable & inside
    ok[ok] = np.isfinite(trav[rc[ok, 0], rc[ok, 1]])
    node = np.array([graph.node((int(r), int(c))) if o else -1 for (r, c), o in zip(rc, ok, strict=True)],
                    dtype=np.int64)
    src_nodes, first = np.unique(node[ok], return_index=True)
    if len(src_nodes) < 2:
        return []
    label_of_src = np.flatnonzero(ok)[first]           # one label per source cell
    dist, pred, src = dijkstra(graph.matrix, directed=True, indices=src_nodes,
                               return_predecessors=True, min_only=True)
    label_of_node = np.full(len(dist), -1, dtype=np.int64)
    reached = src >= 0
    label_of_node[reached] = label_of_src[np.searchsorted(src_nodes, src[reached])]
    best: dict[int, tuple[float, int, int]] = {}
    mat = graph.matrix
    for start in range(0, mat.shape[0], 1 << 20):       # node chunks bound the memory
        stop = min(start + (1 << 20), mat.shape[0])
        lo, hi = mat.indptr[start], mat.indptr[stop]
        u = np.repeat(np.arange(start, stop), np.diff(mat.indptr[start:stop + 1]))
        v = mat.indices[lo:hi].astype(np.int64)
        wgt = mat.data[lo:hi]
        la, lb = label_of_node[u], label_of_node[v]
        border = (la >= 0) & (lb >= 0) & (la < lb) & np.isfinite(wgt)
        if not border.any():
            continue
        u, v, la, lb = u[border], v[border], la[border], lb[border]
        total = dist[u] + wgt[border] + dist[v]
        key = la * len(rc) + lb
        order = np.lexsort((total, key))
        keys, firsts = np.unique(key[order], return_index=True)
        for k, e in zip(keys.tolist(), order[firsts].tolist(), strict=True):
            if k not in best or total[e] < best[k][0]:
                best[k] = (float(total[e]), int(u[e]), int(v[e]))
    out = []
    for k, (total, u0, v0) in sorted(best.items(), key=lambda kv: kv[1][0]):
        nodes = np.concatenate([_walk(pred, u0)[::-1], _walk(pred, v0)])
        r, c = nodes // (w + 2) - 1, nodes % (w + 2) - 1
        out.append(_Neighbour(k // len(rc), k % len(rc), total, np.stack([r, c], axis=1)))
    return out


def _walk(pred: np.ndarray, start: int) -> np.ndarray:
    """Node chain from ``start`` back to its Dijkstra source (scipy predecessors, -9999 at sources)."""
    chain = [start]
    nxt = int(pred[start])
    while nxt >= 0:
        chain.append(nxt)
        nxt = int(pred[nxt])
    return np.asarray(chain, dtype=np.int64)


def _roadmap(neighbours: list[_Neighbour], label_cells: dict[int, tuple[int, int]]
             ) -> list[tuple[int | tuple[int, int], int | tuple[int, int], np.ndarray]]:
    """Union of the neighbour paths as chains between key cells.

    The paths run down shortest-path trees (one per label), so paths that
    share a label share its tree's trunk cell for cell; where they part is a
    junction. Key cells are label cells and cells whose number of union
    neighbours is not 2 (junctions, ends). Returns chains
    ``(start, end, cells)``, where start/end is a label index or a junction
    cell (row, col) and ``cells`` the (K, 2) cells from start to end.
    """
    pairs = []
    for nb in neighbours:
        c = [(int(rc[0]), int(rc[1])) for rc in nb.cells]
        pairs += [(p, q) if p < q else (q, p) for p, q in zip(c[:-1], c[1:], strict=True) if p != q]
    adjacency: dict[tuple[int, int], set[tuple[int, int]]] = {}
    for p, q in set(pairs):
        adjacency.setdefault(p, set()).add(q)
        adjacency.setdefault(q, set()).add(p)
    label_at = {cell: lab for lab, cell in label_cells.items()}
    key = {cell for cell, nb in adjacency.items() if len(nb) != 2} | (set(label_at) & set(adjacency))
    chains = []
    seen: set[tuple[tuple[int, int], tuple[int, int]]] = set()
    for start in sorted(key):
        for first in sorted(adjacency[start]):
            if (start, first) in seen:
                continue
            walk = [start, first]
            while walk[-1] not in key:
                nxt = next(c for c in adjacency[walk[-1]] if c != walk[-2])
                walk.append(nxt)
            seen.add((start, first))
            seen.add((walk[-1], walk[-2]))
            ends = [label_at.get(walk[0], walk[0]), label_at.get(walk[-1], walk[-1])]
            chains.append((ends[0], ends[1], np.array(walk, dtype=np.int64)))
    return chains


def build_route_graph(
    occ_map: OccupancyMap,
    labels: Sequence[Label],
    *,
    inflation: InflationParams | None = None,
    detour: float = 0.05,
    planned: bool = True,
) -> tuple[RouteGraph, list[str]]:
    """Build the route graph of ``labels`` on ``occ_map``.

    Parameters
    ----------
    occ_map : OccupancyMap
        The (calibrated) map.
    labels : sequence of Label
        Places in the map frame (metres); they should be in free space
        (:func:`mapcal.semantic.labels.snap_to_free` with the inscribed radius).
    inflation : InflationParams, optional
        Costmap parameters (robot radius, inflation); ROS defaults otherwise.
    detour : float
        Pruning tolerance of straight edges, a fraction of the direct distance (>= 0).
    planned : bool
        Add planned connections between geodesic neighbours (module docstring);
        without them labels that no straight edge joins stay apart.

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
    usable = segments_free(costmap, xy, xy)
    for lab, ok in zip(labels, usable, strict=True):
        if not ok:
            notes.append(f"{lab.describe()} at ({lab.x:.3f}, {lab.y:.3f}) is in collision on the "
                         "inflated costmap (or outside the map, or in unknown space): no edges")
    nodes = [GraphNode(i, float(x), float(y), lab)
             for i, (lab, (x, y)) in enumerate(zip(labels, xy, strict=True))]
    links: list[tuple[int, int, str]] = [(a, b, "straight") for a, b in _straight_links(costmap, xy, detour)]
    if planned and n > 1:
        links += _planned_links(costmap, xy, usable, nodes, links)
    nodes, links = _prune_detours(nodes, links, detour)
    if n > 1:
        notes += _unconnected(labels, nodes, links)
    edges: list[GraphEdge] = []
    next_id = len(nodes)
    for a, b, kind in links:
        length = math.hypot(nodes[b].x - nodes[a].x, nodes[b].y - nodes[a].y)
        for s, e in ((a, b), (b, a)):
            edges.append(GraphEdge(next_id, s, e, length, kind))
            next_id += 1
    return RouteGraph(tuple(nodes), tuple(edges)), notes


def _planned_links(costmap: Costmap, xy: np.ndarray, usable: np.ndarray, nodes: list[GraphNode],
                   links: list[tuple[int, int, str]]) -> list[tuple[int, int, str]]:
    """Straight pieces along the geodesic roadmap; appends via nodes (junctions, corners) to ``nodes``."""
    res, origin = costmap.resolution, costmap.origin
    rc = map_to_cell(xy, res, origin)
    neighbours = _geodesic_neighbours(costmap, rc, usable)
    if not neighbours:
        return []
    label_cells: dict[int, tuple[int, int]] = {}
    for nb in neighbours:
        for lab, cell in ((nb.a, nb.cells[0]), (nb.b, nb.cells[-1])):
            label_cells.setdefault(lab, (int(cell[0]), int(cell[1])))
    junction: dict[tuple[int, int], int] = {}

    def node_of(end: int | tuple[int, int]) -> int:
        if isinstance(end, int):
            return end
        if end not in junction:
            cx, cy = cell_to_map(np.array(end), res, origin)
            nodes.append(GraphNode(len(nodes), float(cx), float(cy), None))
            junction[end] = len(nodes) - 1
        return junction[end]

    have = {(min(a, b), max(a, b)) for a, b, _ in links}
    out: list[tuple[int, int, str]] = []
    for start, end, cells in _roadmap(neighbours, label_cells):
        s_id, e_id = node_of(start), node_of(end)
        pts = cell_to_map(cells, res, origin)
        pts[0] = (nodes[s_id].x, nodes[s_id].y)
        pts[-1] = (nodes[e_id].x, nodes[e_id].y)
        corners = _simplify(costmap, pts)
        chain = [s_id]
        for cx, cy in corners[1:-1]:
            nodes.append(GraphNode(len(nodes), float(cx), float(cy), None))
            chain.append(len(nodes) - 1)
        chain.append(e_id)
        for a, b in zip(chain[:-1], chain[1:], strict=True):
            if a != b and (min(a, b), max(a, b)) not in have:
                out.append((a, b, "planned"))
                have.add((min(a, b), max(a, b)))
    return out


def _bounded_distance(adj: dict[int, dict[int, float]], a: int, b: int, limit: float) -> float:
    """Shortest distance from a to b over ``adj`` (heapq Dijkstra), inf beyond ``limit``."""
    best = {a: 0.0}
    heap = [(0.0, a)]
    while heap:
        d, u = heapq.heappop(heap)
        if u == b:
            return d
        if d > best.get(u, math.inf):
            continue
        for v, w in adj[u].items():
            nd = d + w
            if nd <= limit and nd < best.get(v, math.inf):
                best[v] = nd
                heapq.heappush(heap, (nd, v))
    return math.inf


def _prune_detours(nodes: list[GraphNode], links: list[tuple[int, int, str]], detour: float
                   ) -> tuple[list[GraphNode], list[tuple[int, int, str]]]:
    """Drop links the rest of the graph replaces within (1 + detour), longest first; drop idle vias.

    Label nodes keep their ids (0..N-1); via nodes are renumbered after them.
    """
    xy = {nd.id: (nd.x, nd.y) for nd in nodes}
    length = {(a, b): math.dist(xy[a], xy[b]) for a, b, _ in links}
    adj: dict[int, dict[int, float]] = {nd.id: {} for nd in nodes}
    for (a, b), d in length.items():
        adj[a][b] = adj[b][a] = d
    kept = []
    for a, b, kind in sorted(links, key=lambda link: -length[(link[0], link[1])]):
        d = length[(a, b)]
        del adj[a][b], adj[b][a]
        if _bounded_distance(adj, a, b, (1.0 + detour) * d + 1e-9) <= (1.0 + detour) * d + 1e-9:
            continue
        adj[a][b] = adj[b][a] = d
        kept.append((a, b, kind))
    used = {a for a, _, _ in kept} | {b for _, b, _ in kept}
    renum: dict[int, int] = {}
    out_nodes: list[GraphNode] = []
    for nd in nodes:
        if nd.label is not None or nd.id in used:
            renum[nd.id] = len(out_nodes)
            out_nodes.append(GraphNode(len(out_nodes), nd.x, nd.y, nd.label))
    order = {link: i for i, link in enumerate(links)}
    kept.sort(key=lambda link: order[link])
    return out_nodes, [(renum[a], renum[b], kind) for a, b, kind in kept]


def _unconnected(labels: Sequence[Label], nodes: list[GraphNode],
                 links: list[tuple[int, int, str]]) -> list[str]:
    """A note listing the label groups when the graph is not connected."""
    n = len(nodes)
    a = np.array([link[0] for link in links], dtype=np.int64)
    b = np.array([link[1] for link in links], dtype=np.int64)
    mat = csr_matrix((np.ones(len(a)), (a, b)), shape=(n, n))
    count, comp = connected_components(mat, directed=False)
    groups: dict[int, list[str]] = {}
    for i, lab in enumerate(labels):
        groups.setdefault(int(comp[i]), []).append(lab.id)
    if len(groups) < 2:
        return []
    shown = sorted(groups.values(), key=len, reverse=True)
    listing = "; ".join(", ".join(g[:10]) + (" ..." if len(g) > 10 else "") for g in shown[:10])
    return [f"route graph has {len(groups)} unconnected groups (no path between them on the "
            f"costmap): {listing}"]
