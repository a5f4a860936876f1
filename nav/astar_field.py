"""Exact single-query A* on the padded costmap, compiled (the route's ``--planner astar``).

The graph and costs are the bucket-queue Dijkstra's (:mod:`mapcal.nav.bucket_field`:
navfn's cost model, 8-connected, no corner cutting past an impassable side
cell), searched straight on the uint8 costmap through the 256-entry cost
table. The search runs from the goal towards the start, so its labels are
costs to the goal, as the Dijkstra field's, and the path is traced with the
same steepest descent (:func:`mapcal.nav.bucket_field.descend_padded`).

The heuristic is ``h(v) = hmin * |v - start|`` (cells, Euclidean) with
``hmin`` just below the smallest traversal cost: every edge of step length
``l`` costs at least ``l * hmin``, so h is consistent and each cell is closed
once, with its exact cost. The open set is a binary heap ordered by
``f = g + h``, ties broken towards the smaller h (the deeper cell), with lazy
deletion (a cell whose label improves is pushed again; stale entries are
skipped when popped).

Why not the bucket queue: Dial's buckets are exact only when every edge costs
at least the bucket width (:mod:`mapcal.nav.bucket_field`), but A*'s reduced
edge costs ``w(u, v) - h(u) + h(v)`` fall to 0 on steps straight towards the
start, so there is no positive width and the in-bucket order would matter.

Labels of closed cells are exact; open cells carry upper bounds, unreached
cells inf. The descent from the start only steps onto cells whose label is
exact (a neighbour's upper bound never undercuts the exact predecessor), so
the traced path is optimal.

The search runs in the C twin of :func:`_astar` (``mapcal.nav._native``; the
same steps in the same floating-point order, identical fields) when it is
built, else in the numba kernel (:mod:`mapcal.nav.jit`). SciPy's windowed
A* (:func:`mapcal.nav.dijkstra.astar`) is the reference implementation.
"""

from __future__ import annotations

import math

import numpy as np

from mapcal.nav.bucket_field import search_inputs
from mapcal.nav.jit import compiled, kernel_engine, native_kernels

__all__ = ["astar_potential"]

#: Factor below the smallest traversal cost used as the heuristic's scale: keeps h
#: consistent through the rounding of the Euclidean distances.
_H_MARGIN = 1.0 - 1e-9
#: Heap entries to start with (grows by doubling).
_FIRST_HEAP = 1024


@compiled
def _astar(c: np.ndarray, lut: np.ndarray, wp: int, dist: np.ndarray, done: np.ndarray,
           source: int, target: int, hmin: float, cap0: int) -> int:  # pragma: no cover - compiled
    """A* from ``source`` until ``target`` is closed; fills ``dist`` / ``done``, returns cells closed.

    The heap starts with ``cap0`` entries and doubles when full.
    """
    sq2h = 0.5 * math.sqrt(2.0)
    offs = np.array([1, -1, wp, -wp, wp + 1, wp - 1, -wp + 1, -wp - 1], dtype=np.int64)
    side_a = np.array([0, 0, 0, 0, wp, wp, -wp, -wp], dtype=np.int64)
    side_b = np.array([0, 0, 0, 0, 1, -1, 1, -1], dtype=np.int64)
    wgt = np.array([0.5, 0.5, 0.5, 0.5, sq2h, sq2h, sq2h, sq2h])
    tr, tc = target // wp, target % wp
    cap = cap0
    hf = np.empty(cap)
    hh = np.empty(cap)
    hn = np.empty(cap, dtype=np.int64)
    dr, dc = float(source // wp - tr), float(source % wp - tc)
    h0 = hmin * math.sqrt(dr * dr + dc * dc)
    dist[source] = 0.0
    hf[0], hh[0], hn[0] = h0, h0, source
    n = 1
    closed = 0
    while n > 0:
        u = hn[0]
        n -= 1
        if n > 0:  # the last entry to the root, sifted down
            f, h, x = hf[n], hh[n], hn[n]
            i = 0
            while True:
                k = 2 * i + 1
                if k >= n:
                    break
                if k + 1 < n and (hf[k + 1] < hf[k] or (hf[k + 1] == hf[k] and hh[k + 1] < hh[k])):
                    k += 1
                if hf[k] < f or (hf[k] == f and hh[k] < h):
                    hf[i], hh[i], hn[i] = hf[k], hh[k], hn[k]
                    i = k
                else:
                    break
            hf[i], hh[i], hn[i] = f, h, x
        if done[u]:
            continue  # a stale entry: the cell was closed with a smaller label
        done[u] = 1
        closed += 1
        if u == target:
            break
        du = dist[u]
        tu = lut[c[u]]
        for j in range(8):
            v = u + offs[j]
            if done[v]:
                continue  # closed: its label is exact (consistent h)
            tv = lut[c[v]]
            if tv == np.inf:
                continue
            if j >= 4 and (lut[c[u + side_a[j]]] == np.inf or lut[c[u + side_b[j]]] == np.inf):
                continue  # no corner cutting
            nd = du + wgt[j] * (tu + tv)
            if nd < dist[v]:
                dist[v] = nd
                dr, dc = float(v // wp - tr), float(v % wp - tc)
                h = hmin * math.sqrt(dr * dr + dc * dc)
                f = nd + h
                if n == cap:
                    cap *= 2
                    bf, bh, bn = np.empty(cap), np.empty(cap), np.empty(cap, dtype=np.int64)
                    bf[:n], bh[:n], bn[:n] = hf[:n], hh[:n], hn[:n]
                    hf, hh, hn = bf, bh, bn
                i = n  # sift up
                n += 1
                while i > 0:
                    p = (i - 1) // 2
                    if f < hf[p] or (f == hf[p] and h < hh[p]):
                        hf[i], hh[i], hn[i] = hf[p], hh[p], hn[p]
                        i = p
                    else:
                        break
                hf[i], hh[i], hn[i] = f, h, v
    return closed


def astar_potential(costs_padded: np.ndarray, lut: np.ndarray, goal_rc: tuple[int, int],
                    start_rc: tuple[int, int], engine: str = "auto") -> np.ndarray:
    """Costs to the goal from an A* search from the goal until the start is closed.

    Parameters
    ----------
    costs_padded : ndarray of shape (H + 2, W + 2), uint8
        From :func:`mapcal.nav.bucket_field.pad_costs`.
    lut : ndarray of shape (256,), float64
        Traversal cost per costmap value (:func:`mapcal.nav.bucket_field.traversal_lut`);
        finite values must be > 0.
    goal_rc, start_rc : (row, col)
        Unpadded cells (row from the bottom); the goal must be passable.
    engine : {"auto", "native", "numba"}
        Kernel (:func:`mapcal.nav.jit.kernel_engine`); all give the same field.

    Returns
    -------
    ndarray of shape (H + 2, W + 2), float64
        Cost to the goal in traversal-cost units (cells x cost): exact on the
        closed cells (the start among them when it is reachable, enough for
        :func:`mapcal.nav.bucket_field.descend_padded` from it), an upper bound
        on the open ones, inf elsewhere (the start too when it is unreachable).

    Raises
    ------
    ValueError
        When the goal is impassable, a cell is outside the grid, the grid's outer
        ring is not impassable (:func:`mapcal.nav.bucket_field.check_ring`), or a
        finite traversal cost is not positive.
    """
    cp, table, goal, (tmin, _) = search_inputs(costs_padded, lut, goal_rc, "A*'s heuristic")
    wp = cp.shape[1]
    if not (0 <= start_rc[0] < cp.shape[0] - 2 and 0 <= start_rc[1] < wp - 2):
        raise ValueError(f"start cell {start_rc} is outside the grid")
    start = (start_rc[0] + 1) * wp + start_rc[1] + 1
    hmin = tmin * _H_MARGIN   # the bound over the table: consistent on any map
    c = cp.reshape(-1)
    dist = np.full(c.size, np.inf)
    done = np.zeros(c.size, dtype=np.uint8)
    if kernel_engine(engine) == "native":
        kernels = native_kernels()
        assert kernels is not None  # kernel_engine said it is built
        kernels.astar(c, table, wp, dist, done, goal, start, hmin, _FIRST_HEAP)
    else:
        _astar(c, table, wp, dist, done, goal, start, hmin, _FIRST_HEAP)
    return dist.reshape(cp.shape)
