"""Exact 8-connected Dijkstra on the grid with a bucket queue, compiled with numba.

The same graph and costs as :mod:`mapcal.nav.dijkstra` (navfn's cost model: a
cell costs ``neutral_cost + cost_factor * cost``; an edge a-b costs ``step *
(t_a + t_b) / 2``; no corner cutting past an impassable side cell), searched
straight on the traversal-cost grid: no graph is built.

Why a bucket queue is exact here (Dial's algorithm with bucket width delta
no larger than the smallest edge cost): labels are grouped into buckets
``[k delta, (k + 1) delta)``. When bucket k is reached, every node whose true
distance lies in it already carries that distance (its predecessor on a
shortest path is at least delta closer, so it was settled in an earlier bucket
and relaxed the edge), and relaxing from bucket k only produces labels of
``k delta + delta`` or more. So the order inside a bucket does not matter,
and every node is settled once with its exact distance. The smallest edge cost
is at least the smallest passable traversal cost (``neutral_cost``), the
largest at most ``sqrt(2) * max t``, so a ring of ``ceil(sqrt(2) max t /
delta) + 2`` buckets holds every pending label (10 with navfn's defaults).

The per-cell work is one bucket pop and eight neighbour look-ups through a
256-entry cost table on the uint8 costmap (one byte read per neighbour):
``benchmarks/planning.py`` measured the whole route (costmap included) at
1.3-1.7x ROS navfn's C++ full-field propagation and 0.15x scikit-image's
MCP_Geometric on 1000^2-4000^2 office grids, needing none of a CSR graph's
memory (~0.8 GB at 4000^2).

The search runs in the ahead-of-time C twin of :func:`_dial` when it is built
(``mapcal.nav._native``; the same steps, identical fields), else in the numba
kernel, compiled on first use and cached on disk (:mod:`mapcal.nav.jit`).
"""

from __future__ import annotations

import math

import numpy as np

from mapcal.nav.costmap import LETHAL_OBSTACLE
from mapcal.nav.dijkstra import NavfnParams, traversal_costs
from mapcal.nav.jit import compiled, kernel_engine, native_kernels, numba_loaded

__all__ = ["bucket_potential", "descend_padded", "pad_costs", "traversal_lut"]

#: Factor below the smallest traversal cost used as the bucket width: a safety margin
#: for floating-point rounding of labels that sit exactly on a bucket boundary.
_WIDTH_MARGIN = 1.0 - 1e-9
#: Cells per bucket to start with (grows by doubling; a 4000^2 office wavefront needs ~10^4).
_FIRST_CAPACITY = 8192


def pad_costs(costs: np.ndarray) -> np.ndarray:
    """The costmap with a one-cell lethal (254) border, uint8, C order.

    Parameters
    ----------
    costs : ndarray of shape (H, W), uint8
        costmap_2d costs, row 0 = bottom.

    Returns
    -------
    ndarray of shape (H + 2, W + 2), uint8
    """
    return np.pad(np.asarray(costs, dtype=np.uint8), 1, constant_values=LETHAL_OBSTACLE)


def traversal_lut(params: NavfnParams) -> np.ndarray:
    """Traversal cost of each costmap value 0..255 (inf = impassable), float64.

    ``traversal_lut(p)[costs]`` equals :func:`mapcal.nav.dijkstra.traversal_costs`.
    """
    return traversal_costs(np.arange(256, dtype=np.uint8)[None, :], params)[0]


@compiled
def _dial(c: np.ndarray, lut: np.ndarray, wp: int, dist: np.ndarray, done: np.ndarray,
          buf: np.ndarray, cap: int, count: np.ndarray, state: np.ndarray, stop: int,
          delta: float) -> bool:  # pragma: no cover - compiled
    """Run the bucket queue until done (True) or until a bucket is nearly full (False).

    ``buf`` holds ``len(count)`` buckets of ``cap`` flat cell indices each;
    ``state`` is (current bucket k, position in it, pending entries) and lets
    the caller grow ``buf`` and call again where the run stopped. Settled cells
    are not checked when relaxing (their label cannot improve), which is
    cheaper than loading the flag.
    """
    nb = count.shape[0]
    sq2h = 0.5 * math.sqrt(2.0)
    inv = 1.0 / delta
    offs = np.array([1, -1, wp, -wp, wp + 1, wp - 1, -wp + 1, -wp - 1], dtype=np.int64)
    side_a = np.array([0, 0, 0, 0, wp, wp, -wp, -wp], dtype=np.int64)
    side_b = np.array([0, 0, 0, 0, 1, -1, 1, -1], dtype=np.int64)
    wgt = np.array([0.5, 0.5, 0.5, 0.5, sq2h, sq2h, sq2h, sq2h])
    k, i, pending = state[0], state[1], state[2]
    while pending > 0:
        slot = k % nb
        base = slot * cap
        m = count[slot]
        fill = count.max()  # an upper bound of every bucket's fill until the next bucket
        while i < m:
            if fill > cap - 8:
                state[0], state[1], state[2] = k, i, pending
                return False
            u = buf[base + i]
            i += 1
            if done[u]:
                continue
            done[u] = 1
            du = dist[u]
            tu = lut[c[u]]
            for j in range(8):
                v = u + offs[j]
                tv = lut[c[v]]
                if tv == np.inf:
                    continue
                if j >= 4 and (lut[c[u + side_a[j]]] == np.inf or lut[c[u + side_b[j]]] == np.inf):
                    continue  # no corner cutting
                nd = du + wgt[j] * (tu + tv)
                old = dist[v]
                if nd < old:
                    dist[v] = nd
                    kb = int(nd * inv)
                    if kb <= k:
                        kb = k + 1
                    if old != np.inf and int(old * inv) == kb:
                        continue  # already queued in that bucket
                    s2 = kb % nb
                    buf[s2 * cap + count[s2]] = v
                    count[s2] += 1
                    fill = max(fill, count[s2])
                    pending += 1
        pending -= m
        count[slot] = 0
        i = 0
        if stop >= 0 and done[stop]:
            break  # every label up to the stop cell's bucket is exact (module docstring)
        k += 1
    state[0], state[1], state[2] = k, i, pending
    return True


def check_ring(costs_padded: np.ndarray, lut: np.ndarray) -> None:
    """ValueError unless the padded grid is at least 3 x 3, the cost table has 256 entries
    and the grid's outer ring is impassable.

    The kernels step to the neighbours of every passable cell they reach without
    bounds checks: the impassable ring :func:`pad_costs` adds is what keeps them
    inside the arrays. O(perimeter).
    """
    if costs_padded.ndim != 2 or min(costs_padded.shape) < 3:
        raise ValueError(f"padded costmap must be 2-D and at least 3 x 3, got shape "
                         f"{costs_padded.shape}")
    if lut.shape != (256,):   # the kernels index it by every uint8 cost
        raise ValueError(f"the cost table must have 256 entries, got shape {lut.shape}")
    ring = np.concatenate([costs_padded[0], costs_padded[-1], costs_padded[1:-1, 0],
                           costs_padded[1:-1, -1]])
    if not np.isinf(lut[ring]).all():
        raise ValueError("the padded costmap's outer ring must be impassable (use pad_costs)")


def search_inputs(costs_padded: np.ndarray, lut: np.ndarray, goal_rc: tuple[int, int],
                  search: str) -> tuple[np.ndarray, np.ndarray, int, tuple[float, float]]:
    """The padded costmap and cost table as the kernels take them, checked.

    Returns the costmap (uint8, C order), the table (float64), the goal's flat
    index in the padded grid (``goal_rc`` is an unpadded (row, col)) and the
    smallest and largest finite traversal cost over the table (bounds that hold
    on any map). Raises ValueError when the grid's outer ring is not impassable
    (:func:`check_ring`), the goal is outside the grid or impassable, or a finite
    cost is not positive (``search`` names what needs it).
    """
    cp = np.ascontiguousarray(costs_padded, dtype=np.uint8)
    table = np.ascontiguousarray(lut, dtype=np.float64)
    check_ring(cp, table)
    goal = (goal_rc[0] + 1) * cp.shape[1] + goal_rc[1] + 1
    if not (0 <= goal_rc[0] < cp.shape[0] - 2 and 0 <= goal_rc[1] < cp.shape[1] - 2):
        raise ValueError(f"goal cell {goal_rc} is outside the {cp.shape[0] - 2} x "
                         f"{cp.shape[1] - 2} grid")
    if not math.isfinite(float(table[cp.flat[goal]])):
        raise ValueError(f"goal cell {goal_rc} is impassable")
    finite = table[np.isfinite(table)]
    tmin, tmax = float(finite.min()), float(finite.max())
    if tmin <= 0.0:
        raise ValueError(f"traversal costs must be > 0 for {search}")
    return cp, table, goal, (tmin, tmax)


def bucket_potential(costs_padded: np.ndarray, lut: np.ndarray, goal_rc: tuple[int, int],
                     stop_rc: tuple[int, int] | None = None, engine: str = "auto") -> np.ndarray:
    """Exact potential field (least cost to the goal) on a padded costmap.

    Parameters
    ----------
    costs_padded : ndarray of shape (H + 2, W + 2), uint8
        From :func:`pad_costs`.
    lut : ndarray of shape (256,), float64
        Traversal cost per costmap value (:func:`traversal_lut`); finite values must be > 0.
    goal_rc : (row, col)
        Goal cell in unpadded (row from the bottom, col) indices; must be passable.
    stop_rc : (row, col), optional
        Stop once this cell's bucket is settled: the field is then exact for
        every cell no costlier than it (enough for :func:`descend_padded` from
        it) and an upper bound or inf elsewhere. Default: the whole field.
    engine : {"auto", "native", "numba"}
        Kernel (:func:`mapcal.nav.jit.kernel_engine`); all give the same field.

    Returns
    -------
    ndarray of shape (H + 2, W + 2), float64
        Cost to the goal in traversal-cost units (cells x cost); inf where
        impassable or unreached.

    Raises
    ------
    ValueError
        When the goal is impassable, a cell is outside the grid, the grid's outer
        ring is not impassable (:func:`check_ring`), or a finite traversal cost is
        not positive.
    """
    cp, table, goal, (tmin, tmax) = search_inputs(costs_padded, lut, goal_rc, "the bucket queue")
    wp = cp.shape[1]
    delta = tmin * _WIDTH_MARGIN
    nbuckets = math.ceil(math.sqrt(2.0) * tmax / delta) + 2
    if stop_rc is not None and not (0 <= stop_rc[0] < cp.shape[0] - 2
                                    and 0 <= stop_rc[1] < wp - 2):
        raise ValueError(f"stop cell {stop_rc} is outside the grid")
    stop = -1 if stop_rc is None else (stop_rc[0] + 1) * wp + stop_rc[1] + 1
    c = cp.reshape(-1)
    dist = np.full(c.size, np.inf)
    done = np.zeros(c.size, dtype=np.uint8)
    if kernel_engine(engine) == "native":
        kernels = native_kernels()
        assert kernels is not None  # kernel_engine said it is built
        kernels.dial(c, table, wp, dist, done, goal, stop, delta, nbuckets, _FIRST_CAPACITY)
        return dist.reshape(cp.shape)
    cap = _FIRST_CAPACITY
    buf = np.empty(nbuckets * cap, dtype=np.int32)
    count = np.zeros(nbuckets, dtype=np.int64)
    state = np.zeros(3, dtype=np.int64)
    dist[goal] = 0.0
    buf[0], count[0], state[2] = goal, 1, 1
    while not _dial(c, table, wp, dist, done, buf, cap, count, state, stop, delta):
        bigger = np.empty(nbuckets * 2 * cap, dtype=np.int32)
        for b in range(nbuckets):  # a few buckets, a few times per run
            bigger[2 * b * cap:2 * b * cap + count[b]] = buf[b * cap:b * cap + count[b]]
        buf, cap = bigger, 2 * cap
    return dist.reshape(cp.shape)


@compiled
def _descend(pot: np.ndarray, cp: np.ndarray, lut: np.ndarray,
             start: int) -> np.ndarray:  # pragma: no cover - compiled
    """Steepest descent on flat padded arrays; returns the visited flat indices (-1 on a stall)."""
    wp = pot.shape[1]
    p = pot.ravel()
    c = cp.ravel()
    sq2 = math.sqrt(2.0)
    offs = np.array([1, wp, -1, -wp, wp + 1, wp - 1, -wp + 1, -wp - 1], dtype=np.int64)
    side_a = np.array([0, 0, 0, 0, wp, wp, -wp, -wp], dtype=np.int64)
    side_b = np.array([0, 0, 0, 0, 1, -1, 1, -1], dtype=np.int64)
    out = np.empty(1024, dtype=np.int64)
    out[0] = start
    m = 1
    cur = start
    while p[cur] != 0.0:
        best, best_val = -1, np.inf
        tc = lut[c[cur]]
        for j in range(8):
            v = cur + offs[j]
            tv = lut[c[v]]
            if tv == np.inf:
                continue
            if j >= 4:
                if lut[c[cur + side_a[j]]] == np.inf or lut[c[cur + side_b[j]]] == np.inf:
                    continue
                val = p[v] + sq2 * 0.5 * (tc + tv)
            else:
                val = p[v] + 0.5 * (tc + tv)
            if val < best_val:
                best, best_val = v, val
        if best < 0 or p[best] >= p[cur]:
            out[m] = -1
            return out[:m + 1]
        cur = best
        if m == out.shape[0]:
            bigger = np.empty(2 * m, dtype=np.int64)
            bigger[:m] = out
            out = bigger
        out[m] = cur
        m += 1
    return out[:m]


def _descend_python(p: np.ndarray, c: np.ndarray, lut: np.ndarray, wp: int,
                    start: int) -> np.ndarray:
    """:func:`_descend` in plain Python: touches only the path's cells and their neighbours.

    For fields memory-mapped from the route cache (read-only arrays would make
    numba compile a new specialisation) and processes that have not loaded numba.
    """
    sq2h = 0.5 * math.sqrt(2.0)
    steps = ((1, 0, 0, 0.5), (wp, 0, 0, 0.5), (-1, 0, 0, 0.5), (-wp, 0, 0, 0.5),
             (wp + 1, wp, 1, sq2h), (wp - 1, wp, -1, sq2h), (-wp + 1, -wp, 1, sq2h),
             (-wp - 1, -wp, -1, sq2h))
    table = [float(v) for v in lut]
    out = [start]
    cur = start
    while p.item(cur) != 0.0:
        best, best_val = -1, math.inf
        tc = table[c.item(cur)]
        for off, side_a, side_b, weight in steps:
            v = cur + off
            tv = table[c.item(v)]
            if tv == math.inf:
                continue
            if side_a and (table[c.item(cur + side_a)] == math.inf
                           or table[c.item(cur + side_b)] == math.inf):
                continue  # no corner cutting
            val = p.item(v) + weight * (tc + tv)
            if val < best_val:
                best, best_val = v, val
        if best < 0 or p.item(best) >= p.item(cur):
            out.append(-1)
            break
        cur = best
        out.append(cur)
    return np.asarray(out, dtype=np.int64)


def descend_padded(pot_padded: np.ndarray, costs_padded: np.ndarray, lut: np.ndarray,
                   start_rc: tuple[int, int], use_kernel: bool | None = None) -> np.ndarray:
    """Back-track the cheapest path from a start cell down a padded potential to the goal.

    The compiled counterpart of :func:`mapcal.nav.dijkstra.descend` (same
    neighbour order and tie-breaking), on the padded arrays of :func:`bucket_potential`.

    Parameters
    ----------
    pot_padded : ndarray of shape (H + 2, W + 2), float64
    costs_padded : ndarray of shape (H + 2, W + 2), uint8
    lut : ndarray of shape (256,), float64
    start_rc : (row, col)
        Start cell, unpadded indices.
    use_kernel : bool, optional
        Trace with the numba kernel (True) or in plain Python (False, the same
        steps; a few ms per 1000 path cells). Default: the C extension's
        descent when it is built (same steps again), else the kernel when numba is
        already loaded in this process and the field is a writeable array, so
        that a route from a cached (memory-mapped, read-only) field neither
        imports numba (~1.3 s in a fresh process) nor compiles a read-only
        specialisation.

    Returns
    -------
    ndarray of shape (K, 2), int64
        (row, col) cells (unpadded) from start to goal.

    Raises
    ------
    ValueError
        When the start has no finite potential, or the descent stalls
        (the potential is not exact there).
    """
    check_ring(np.asarray(costs_padded), np.asarray(lut, dtype=np.float64))
    if pot_padded.shape != costs_padded.shape:
        raise ValueError(f"potential shape {pot_padded.shape} differs from the costmap's "
                         f"{costs_padded.shape}")
    wp = pot_padded.shape[1]
    if not (0 <= start_rc[0] < pot_padded.shape[0] - 2 and 0 <= start_rc[1] < wp - 2):
        raise ValueError(f"start cell {start_rc} is outside the grid")
    start = (start_rc[0] + 1) * wp + start_rc[1] + 1
    if not math.isfinite(float(pot_padded.flat[start])):
        raise ValueError(f"start cell {start_rc} has no path to the goal")
    kernels = native_kernels() if use_kernel is None else None
    if use_kernel is None:
        use_kernel = numba_loaded() and bool(pot_padded.flags.writeable)
    if kernels is not None:  # the C twin: any buffer (also a memory-mapped field), no start-up
        flat = np.frombuffer(kernels.descend(
            np.ascontiguousarray(pot_padded, dtype=np.float64).reshape(-1),
            np.ascontiguousarray(costs_padded, dtype=np.uint8).reshape(-1),
            np.ascontiguousarray(lut, dtype=np.float64), wp, start), dtype=np.int64)
    elif use_kernel:
        flat = _descend(np.ascontiguousarray(pot_padded, dtype=np.float64),
                        np.ascontiguousarray(costs_padded, dtype=np.uint8),
                        np.ascontiguousarray(lut, dtype=np.float64), start)
    else:
        flat = _descend_python(np.asarray(pot_padded, dtype=np.float64).reshape(-1),
                               np.asarray(costs_padded, dtype=np.uint8).reshape(-1),
                               np.asarray(lut, dtype=np.float64), wp, start)
    if flat[-1] < 0:
        r, c = divmod(int(flat[-2]), wp)
        raise ValueError(f"descent stalled at cell {(r - 1, c - 1)} (potential not exact)")
    return np.stack([flat // wp - 1, flat % wp - 1], axis=1)
