"""Global planning on a costmap: navfn-style potential field, path back-tracking, A*.

The planning graph is the costmap's 8-connected grid. A cell's traversal
cost is ``neutral_cost + cost_factor * cost`` (navfn's ``setCostmap`` with
``COST_NEUTRAL`` 50 and ``COST_FACTOR`` 0.8; without navfn's integer
truncation), capped at ``lethal_cost - 1``; unknown cells cost
``lethal_cost`` when ``allow_unknown`` and inscribed/lethal cells are
impassable. An edge between neighbouring cells a, b costs
``step * (t_a + t_b) / 2`` with step 1 (side) or sqrt(2) (diagonal), so costs
are symmetric and the potential from the goal is also the cost-to-go of
every start. Diagonal moves that would cut the corner of an impassable cell
are not edges.

This module holds the cost model and the reference implementations: the
potential field here is exact Dijkstra by SciPy's compiled
``scipy.sparse.csgraph.dijkstra`` on a CSR matrix built in a few vectorised
passes (fixed stride, one node per padded cell, each edge stored once and
searched undirected). It is the test oracle of the route planner's compiled
bucket-queue Dijkstra (:mod:`mapcal.nav.bucket_field`, the same costs without
a graph; ~10x faster and without the CSR's ~0.8 GB at 4000^2). The A* here, the test oracle
of the route planner's compiled A* (:mod:`mapcal.nav.astar_field`, ~20x faster on the Intel
lab map: no graph, no re-runs), is Dijkstra on reduced costs
``w(u, v) - h(u) + h(v)`` with the consistent heuristic ``h = neutral_cost *
euclidean distance`` (cells), which expands exactly A*'s nodes, bounded by
``limit`` (doubled until the goal is reached) inside a window around start
and goal that grows until no path leaving it can be cheaper.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from mapcal.errors import ParamsError
from mapcal.nav.costmap import INSCRIBED_INFLATED_OBSTACLE, NO_INFORMATION

if TYPE_CHECKING:
    from scipy.sparse import csr_matrix

#: navfn's cost of a free cell, per cell step (navfn.h COST_NEUTRAL).
COST_NEUTRAL = 50.0
#: navfn's scale from costmap cost to traversal cost (navfn.h COST_FACTOR): spreads
#: costs over 50..251 so that paths keep to the middle of corridors.
COST_FACTOR = 0.8

#: 8-neighbourhood as (d_row, d_col, step length in cells); sides first. The first of each
#: opposite pair forms :data:`HALF_NEIGHBOURS`, enough to store a symmetric graph.
NEIGHBOURS: tuple[tuple[int, int, float], ...] = (
    (0, 1, 1.0), (1, 0, 1.0), (0, -1, 1.0), (-1, 0, 1.0),
    (1, 1, math.sqrt(2.0)), (1, -1, math.sqrt(2.0)),
    (-1, 1, math.sqrt(2.0)), (-1, -1, math.sqrt(2.0)),
)
HALF_NEIGHBOURS: tuple[tuple[int, int, float], ...] = (
    (0, 1, 1.0), (1, 0, 1.0), (1, 1, math.sqrt(2.0)), (1, -1, math.sqrt(2.0)),
)


@dataclass(frozen=True)
class NavfnParams:
    """Global planner parameters (navfn / global_planner names and defaults).

    Attributes
    ----------
    neutral_cost : float
        Traversal cost of a free cell (50).
    cost_factor : float
        Multiplier of the costmap cost (navfn 0.8; global_planner uses 3.0).
    lethal_cost : int
        Traversal cost of unknown cells with ``allow_unknown``; passable cells are
        capped at ``lethal_cost - 1`` (253).
    allow_unknown : bool
        Plan through unknown (255) cells (True).
    tolerance : float
        Metres; a start or goal in an impassable cell moves to the nearest
        passable cell within this distance (Nav2 navfn 0.5).
    """

    neutral_cost: float = COST_NEUTRAL
    cost_factor: float = COST_FACTOR
    lethal_cost: int = 253
    allow_unknown: bool = True
    tolerance: float = 0.5

    def __post_init__(self) -> None:
        checks = (("neutral_cost", self.neutral_cost, 0.0, False),
                  ("cost_factor", self.cost_factor, 0.0, True),
                  ("tolerance", self.tolerance, 0.0, True))
        for name, value, low, inclusive in checks:
            if not isinstance(value, (int, float)) or isinstance(value, bool) \
                    or not math.isfinite(value) or value < low or (value == low and not inclusive):
                rule = ">=" if inclusive else ">"
                raise ParamsError(f"planner parameter {name!r} must be a finite number {rule} "
                                  f"{low:g}, got {value!r}")
        if not isinstance(self.lethal_cost, int) or not 2 <= self.lethal_cost <= 255:
            raise ParamsError(f"planner parameter 'lethal_cost' must be an integer in 2..255, "
                              f"got {self.lethal_cost!r}")


def traversal_costs(costs: np.ndarray, params: NavfnParams) -> np.ndarray:
    """Per-cell traversal cost of a costmap (navfn's ``setCostmap`` mapping).

    Parameters
    ----------
    costs : ndarray of shape (H, W), uint8
        costmap_2d costs.
    params : NavfnParams

    Returns
    -------
    ndarray of shape (H, W), float64
        ``min(neutral + factor * c, lethal_cost - 1)`` for c < 253,
        ``lethal_cost`` for unknown cells with ``allow_unknown``, inf elsewhere.
    """
    c = np.asarray(costs)
    t = np.minimum(params.neutral_cost + params.cost_factor * c.astype(np.float64),
                   float(params.lethal_cost - 1))
    t[c >= INSCRIBED_INFLATED_OBSTACLE] = np.inf
    if params.allow_unknown:
        t[c == NO_INFORMATION] = float(params.lethal_cost)
    return t


def passable_cells(costs: np.ndarray, params: NavfnParams) -> np.ndarray:
    """Cells with a finite traversal cost (``np.isfinite(traversal_costs(costs, params))``), bool.

    Parameters
    ----------
    costs : ndarray of shape (H, W), uint8
        costmap_2d costs.
    params : NavfnParams
        ``allow_unknown`` decides whether unknown (255) cells are passable.
    """
    c = np.asarray(costs)
    ok = c < INSCRIBED_INFLATED_OBSTACLE
    if params.allow_unknown:
        ok |= c == NO_INFORMATION
    return ok


@dataclass(frozen=True)
class GridGraph:
    """The 8-connected planning graph as CSR, one node per cell of the padded grid.

    The grid is padded by one impassable cell on every side; node
    ``(r + 1) * (W + 2) + (c + 1)`` is cell (r, c). Every node has 8 entries
    (fixed stride, so the CSR needs no compaction); non-edges carry weight inf,
    which Dijkstra never relaxes through. An undirected graph stores each
    edge once (4 entries per node, :data:`HALF_NEIGHBOURS`) and is searched
    with ``directed=False``, which SciPy runs on the matrix and its transpose:
    half the construction work of the 8-entry directed form.

    Attributes
    ----------
    matrix : scipy.sparse.csr_matrix of shape (N, N)
        Edge costs, N = (H + 2) * (W + 2).
    shape : (H, W)
        The unpadded grid.
    undirected : bool
        True when ``matrix`` holds each edge once.
    """

    matrix: csr_matrix
    shape: tuple[int, int]
    undirected: bool = False

    def node(self, rc: tuple[int, int]) -> int:
        """Node index of cell (row, col)."""
        return (int(rc[0]) + 1) * (self.shape[1] + 2) + int(rc[1]) + 1

    def unpad(self, values: np.ndarray) -> np.ndarray:
        """Per-node values as an (H, W) grid."""
        h, w = self.shape
        return values.reshape(h + 2, w + 2)[1:-1, 1:-1]


def build_graph(trav: np.ndarray, undirected: bool = True) -> GridGraph:
    """8-connected CSR graph over finite traversal costs, built without Python loops over cells.

    Parameters
    ----------
    trav : ndarray of shape (H, W), float64
        Traversal costs from :func:`traversal_costs` (inf = impassable).
    undirected : bool
        Store each edge once (default; for the potential field) or in both
        directions (needed by :func:`astar`'s reduced, asymmetric costs).

    Returns
    -------
    GridGraph
    """
    offsets = HALF_NEIGHBOURS if undirected else NEIGHBOURS
    h, w = trav.shape
    tp = np.pad(np.asarray(trav, dtype=np.float64), 1, constant_values=np.inf)
    hp, wp = tp.shape
    n, k = hp * wp, len(offsets)
    finite = np.isfinite(tp)
    data = np.empty((hp, wp, k), dtype=np.float64)
    data[[0, -1], :, :] = np.inf
    data[:, [0, -1], :] = np.inf
    targets = np.empty((hp, wp, k), dtype=np.int32)
    flat = np.arange(n, dtype=np.int32).reshape(hp, wp)
    for j, (dr, dc, step) in enumerate(offsets):
        out = data[1:-1, 1:-1, j]
        np.add(trav, tp[1 + dr:hp - 1 + dr, 1 + dc:wp - 1 + dc], out=out)
        out *= 0.5 * step
        if dr and dc:  # no corner cutting past an impassable side cell
            side_ok = finite[1 + dr:hp - 1 + dr, 1:-1] & finite[1:-1, 1 + dc:wp - 1 + dc]
            np.copyto(out, np.inf, where=~side_ok)
        np.add(flat, dr * wp + dc, out=targets[:, :, j])
    for edge in (targets[0], targets[-1], targets[:, 0], targets[:, -1]):
        edge[...] = np.clip(edge, 0, n - 1)
    from scipy.sparse import csr_matrix  # here, not at the top: `mapcal --help` must not load SciPy

    indptr = np.arange(0, n * k + 1, k, dtype=np.int32 if n * k < 2**31 else np.int64)
    matrix = csr_matrix((data.reshape(-1), targets.reshape(-1), indptr), shape=(n, n))
    return GridGraph(matrix=matrix, shape=(h, w), undirected=undirected)


def navfn_potential(trav: np.ndarray, goal_rc: tuple[int, int],
                    graph: GridGraph | None = None) -> np.ndarray:
    """Potential field: least cost from every cell to the goal (exact 8-connected Dijkstra).

    Parameters
    ----------
    trav : ndarray of shape (H, W), float64
        Traversal costs (:func:`traversal_costs`).
    goal_rc : (row, col)
        Goal cell, row from the bottom; must be passable.
    graph : GridGraph, optional
        A graph already built from ``trav``.

    Returns
    -------
    ndarray of shape (H, W), float64
        Cost to the goal in traversal-cost units (cells x cost), 0 at the goal,
        inf where impassable or not connected to the goal.
    """
    if not math.isfinite(float(trav[goal_rc])):
        raise ValueError(f"goal cell {goal_rc} is impassable")
    from scipy.sparse.csgraph import dijkstra

    g = graph if graph is not None else build_graph(trav)
    dist = dijkstra(g.matrix, directed=not g.undirected, indices=g.node(goal_rc))
    return np.ascontiguousarray(g.unpad(dist))


def _edge_cost(trav_flat: np.ndarray, width: int, a: int, dr: int, dc: int, step: float) -> float:
    """Cost of the edge from flat cell a by (dr, dc), inf if not an edge (no bounds check)."""
    b = a + dr * width + dc
    tb = trav_flat.item(b)
    if dr and dc and not (math.isfinite(trav_flat.item(a + dr * width))
                          and math.isfinite(trav_flat.item(a + dc))):
        return math.inf
    return step * 0.5 * (trav_flat.item(a) + tb)


def descend(potential: np.ndarray, trav: np.ndarray, start_rc: tuple[int, int]) -> np.ndarray:
    """Back-track the cheapest path from a start cell down the potential to the goal.

    Each step moves to the neighbour n minimising ``edge(cur, n) + potential[n]``;
    on an exact Dijkstra field this reproduces an optimal path (the loop runs
    once per path cell, not per map cell).

    Parameters
    ----------
    potential : ndarray of shape (H, W)
        From :func:`navfn_potential`.
    trav : ndarray of shape (H, W)
        The traversal costs the potential was computed on.
    start_rc : (row, col)
        Start cell, row from the bottom.

    Returns
    -------
    ndarray of shape (K, 2), int64
        (row, col) cells from start to goal (potential 0).

    Raises
    ------
    ValueError
        When the start has no finite potential.
    """
    h, w = potential.shape
    pot = np.pad(np.asarray(potential, dtype=np.float64), 1, constant_values=np.inf).ravel()
    tf = np.pad(np.asarray(trav, dtype=np.float64), 1, constant_values=np.inf).ravel()
    wp = w + 2
    cur = (start_rc[0] + 1) * wp + start_rc[1] + 1
    if not math.isfinite(pot.item(cur)):
        raise ValueError(f"start cell {start_rc} has no path to the goal")
    cells = [cur]
    for _ in range(h * w):
        if pot.item(cur) == 0.0:
            break
        best, best_val = -1, math.inf
        for dr, dc, step in NEIGHBOURS:
            nb = cur + dr * wp + dc
            val = pot.item(nb) + _edge_cost(tf, wp, cur, dr, dc, step)
            if val < best_val:
                best, best_val = nb, val
        if best < 0 or pot.item(best) >= pot.item(cur):
            raise ValueError(f"descent stalled at cell {divmod(cur, wp)} (potential not exact)")
        cur = best
        cells.append(cur)
    flat = np.asarray(cells, dtype=np.int64)
    return np.stack([flat // wp - 1, flat % wp - 1], axis=1)


def path_cost(trav: np.ndarray, cells: np.ndarray) -> float:
    """Sum of edge costs along a cell path (traversal-cost units).

    Parameters
    ----------
    trav : ndarray of shape (H, W)
    cells : ndarray of shape (K, 2)
        Consecutive 8-neighbour (row, col) cells.
    """
    if len(cells) < 2:
        return 0.0
    t = trav[cells[:, 0], cells[:, 1]]
    step = np.hypot(*np.diff(cells, axis=0).T)
    return float(np.sum(step * 0.5 * (t[:-1] + t[1:])))


def _astar_full(trav: np.ndarray, start_rc: tuple[int, int], goal_rc: tuple[int, int],
                neutral_cost: float) -> tuple[float, np.ndarray]:
    """A* over the whole grid as Dijkstra on reduced costs, bounded and re-run with a doubled bound."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    g = build_graph(trav, undirected=False)
    s, t = g.node(start_rc), g.node(goal_rc)
    h, w = g.shape
    rr, cc = np.divmod(np.arange((h + 2) * (w + 2)), w + 2)
    hval = neutral_cost * np.hypot(rr - 1.0 - goal_rc[0], cc - 1.0 - goal_rc[1])
    m = g.matrix
    rows = np.repeat(np.arange(m.shape[0]), np.diff(m.indptr))
    reduced = csr_matrix((np.maximum(m.data - hval[rows] + hval[m.indices], 1e-9),
                          m.indices, m.indptr), shape=m.shape)
    finite = reduced.data[np.isfinite(reduced.data)]
    total = float(finite.sum()) + 1.0
    limit = max(1.0, 0.25 * float(hval[s]))
    while True:
        dist, pred = dijkstra(reduced, directed=True, indices=s, return_predecessors=True,
                              limit=limit)
        if math.isfinite(dist[t]) or limit > total:
            break
        limit *= 2.0
    if not math.isfinite(dist[t]):
        return math.inf, np.empty((0, 2), dtype=np.int64)
    chain = [t]
    while chain[-1] != s:
        chain.append(int(pred[chain[-1]]))
    r, c = np.divmod(np.asarray(chain[::-1], dtype=np.int64), w + 2)
    cells = np.stack([r - 1, c - 1], axis=1)
    return path_cost(trav, cells), cells


def astar(trav: np.ndarray, start_rc: tuple[int, int], goal_rc: tuple[int, int],
          neutral_cost: float, margin: int | None = None) -> tuple[float, np.ndarray]:
    """Exact single-query A* with the heuristic ``neutral_cost * euclidean distance`` (SciPy; reference).

    The reference of :func:`mapcal.nav.astar_field.astar_potential`, which ``--planner astar``
    runs: this one builds a CSR graph of the window and re-runs SciPy's Dijkstra as its
    bound doubles, ~20x slower.

    The search runs in a window around start and goal (margin cells on every
    side). Its result is accepted only when no path leaving the window can be
    cheaper: any such path passes a cell b outside, so it costs at least
    ``neutral_cost * (|s - b| + |b - g|)``, minimal on the ring just outside
    the window. Otherwise the margin doubles (up to the whole grid).

    Parameters
    ----------
    trav : ndarray of shape (H, W)
        Traversal costs; every passable cell costs at least ``neutral_cost``.
    start_rc, goal_rc : (row, col)
        Passable cells, rows from the bottom.
    neutral_cost : float
        Lower bound of the traversal cost per cell step (makes h consistent).
    margin : int, optional
        First window margin in cells (default: a quarter of the start-goal
        distance, at least 16).

    Returns
    -------
    cost : float
        Least path cost (traversal-cost units), inf when unreachable.
    cells : ndarray of shape (K, 2)
        (row, col) cells from start to goal (empty when unreachable).
    """
    if not (math.isfinite(float(trav[start_rc])) and math.isfinite(float(trav[goal_rc]))):
        raise ValueError("start or goal cell is impassable")
    h, w = trav.shape
    (sr, sc), (gr, gc) = start_rc, goal_rc
    k = margin if margin is not None else max(16, int(0.25 * math.hypot(sr - gr, sc - gc)))
    while True:
        r0, r1 = max(0, min(sr, gr) - k), min(h, max(sr, gr) + k + 1)
        c0, c1 = max(0, min(sc, gc) - k), min(w, max(sc, gc) + k + 1)
        whole = r0 == 0 and c0 == 0 and r1 == h and c1 == w
        cost, cells = _astar_full(trav[r0:r1, c0:c1], (sr - r0, sc - c0), (gr - r0, gc - c0),
                                  neutral_cost)
        if whole:
            break
        if math.isfinite(cost) and cost <= _outside_bound(trav.shape, (r0, r1, c0, c1),
                                                          start_rc, goal_rc, neutral_cost):
            break
        k = 2 * k + 1
    if not math.isfinite(cost):
        return cost, cells
    return cost, cells + np.array([r0, c0])


def _outside_bound(shape: tuple[int, int], box: tuple[int, int, int, int], s: tuple[int, int],
                   g: tuple[int, int], neutral_cost: float) -> float:
    """Lower bound of any path from s to g through a cell outside ``box`` (rows r0..r1-1, cols c0..c1-1)."""
    h, w = shape
    r0, r1, c0, c1 = box
    rows, cols = [], []
    if r0 > 0:
        rows.append(np.full(c1 - c0, r0 - 1))
        cols.append(np.arange(c0, c1))
    if r1 < h:
        rows.append(np.full(c1 - c0, r1))
        cols.append(np.arange(c0, c1))
    if c0 > 0:
        rows.append(np.arange(r0, r1))
        cols.append(np.full(r1 - r0, c0 - 1))
    if c1 < w:
        rows.append(np.arange(r0, r1))
        cols.append(np.full(r1 - r0, c1))
    if not rows:
        return math.inf
    rr, cc = np.concatenate(rows), np.concatenate(cols)
    d = np.hypot(rr - s[0], cc - s[1]) + np.hypot(rr - g[0], cc - g[1])
    return float(neutral_cost * d.min())
