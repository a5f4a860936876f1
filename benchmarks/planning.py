"""Planning benchmarks: potential field vs scikit-image MCP and SciPy, A*, DWA step vs a loop.

One run prints, for office-like grids of 1000^2, 2000^2 and 4000^2 cells (20 %
obstacles): our full potential field (CSR graph construction + SciPy's
compiled Dijkstra, from the traversal-cost grid), scikit-image's
``MCP_Geometric`` (construction + ``find_costs``), SciPy's dijkstra on a CSR
built the straightforward way (COO edge lists -> CSR), a plain heapq
Dijkstra (small grids only), and a single-query A*; then one DWA control step
(20 x 40 samples, 1.7 s horizon at 0.1 s) against a loop-per-sample Python
DWA with the same critics, checking both choose the same command.

Usage::

    python benchmarks/planning.py                      # full run
    python benchmarks/planning.py --sizes 500 --repeat 1 --heapq-max 500   # quick
"""

from __future__ import annotations

import argparse
import heapq
import math
import sys
import time
from functools import partial
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from mapcal.nav.costmap import build_costmap  # noqa: E402
from mapcal.nav.dijkstra import NEIGHBOURS, NavfnParams, astar, build_graph, navfn_potential, traversal_costs  # noqa: E402
from mapcal.nav.dwa import (  # noqa: E402
    DWAParams,
    LocalGrid,
    dwa_step,
    dynamic_window,
    path_fields,
    rollout_steps,
    sample_velocities,
)
from mapcal.nav.path import densify  # noqa: E402


def office_grid(n: int, seed: int = 0) -> np.ndarray:
    """An n x n OccupancyGrid: 5 m rooms (0.05 m cells) with doors, desks and clutter, ~20 % occupied."""
    rng = np.random.default_rng(seed)
    g = np.zeros((n, n), np.int8)
    room = 100
    for k in range(0, n, room):
        g[k:k + 3, :] = 100
        g[:, k:k + 3] = 100
    for k in range(0, n, room):  # doors
        for j in range(room // 2, n, room):
            g[k:k + 3, j - 10:j + 10] = 0
            g[j - 10:j + 10, k:k + 3] = 0
    blocks = rng.random((n // 10, n // 10)) < 0.14
    g[np.kron(blocks, np.ones((10, 10), bool))[:n, :n]] = 100
    g[:, [0, -1]] = 100
    g[[0, -1], :] = 100
    return g


def best_of(fn, repeat: int) -> tuple[float, object]:
    best, out = math.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def scipy_naive(trav: np.ndarray, goal: tuple[int, int]) -> np.ndarray:
    """Reference: edge lists per direction, COO -> CSR, then scipy's dijkstra."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    h, w = trav.shape
    idx = np.arange(h * w).reshape(h, w)
    rows, cols, vals = [], [], []
    fin = np.isfinite(trav)
    for dr, dc, step in NEIGHBOURS:
        r0, r1 = max(0, -dr), h - max(0, dr)
        c0, c1 = max(0, -dc), w - max(0, dc)
        a = (slice(r0, r1), slice(c0, c1))
        b = (slice(r0 + dr, r1 + dr), slice(c0 + dc, c1 + dc))
        ok = fin[a] & fin[b]
        if dr and dc:
            ok &= fin[b[0], a[1]] & fin[a[0], b[1]]
        rows.append(idx[a][ok])
        cols.append(idx[b][ok])
        vals.append(step * 0.5 * (trav[a][ok] + trav[b][ok]))
    m = coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                   shape=(h * w, h * w)).tocsr()
    return dijkstra(m, directed=True, indices=goal[0] * w + goal[1]).reshape(h, w)


def heapq_dijkstra(trav: np.ndarray, goal: tuple[int, int]) -> np.ndarray:
    """Reference: textbook Dijkstra with heapq, one Python step per cell."""
    h, w = trav.shape
    t = trav.tolist()
    dist = [[math.inf] * w for _ in range(h)]
    dist[goal[0]][goal[1]] = 0.0
    pq = [(0.0, goal[0], goal[1])]
    while pq:
        d, r, c = heapq.heappop(pq)
        if d > dist[r][c]:
            continue
        for dr, dc, step in NEIGHBOURS:
            rr, cc = r + dr, c + dc
            if not (0 <= rr < h and 0 <= cc < w) or t[rr][cc] == math.inf:
                continue
            if dr and dc and (t[r + dr][c] == math.inf or t[r][c + dc] == math.inf):
                continue
            nd = d + step * 0.5 * (t[r][c] + t[rr][cc])
            if nd < dist[rr][cc]:
                dist[rr][cc] = nd
                heapq.heappush(pq, (nd, rr, cc))
    return np.array(dist)


def bench_fields(sizes: list[int], repeat: int, heapq_max: int) -> None:
    try:
        from skimage.graph import MCP_Geometric
    except ImportError:
        MCP_Geometric = None
        print("scikit-image is not installed: the MCP_Geometric column is skipped "
              "(pip install scikit-image in the benchmark environment)")
    print(f"\nPotential field, full grid from the goal (best of {repeat}), seconds")
    print(f"{'grid':>10s} {'ours':>7s} {'(graph':>7s} {'+dijk)':>7s} {'MCP':>7s} {'(build':>7s} "
          f"{'+find)':>7s} {'ours/MCP':>9s} {'scipy':>7s} {'heapq':>7s} {'A* 1q':>7s} {'max|diff|':>10s}")
    for n in sizes:
        grid = office_grid(n)
        cm = build_costmap(grid, 0.05, (0.0, 0.0, 0.0))
        trav = traversal_costs(cm.costs, NavfnParams())
        free = np.argwhere(np.isfinite(trav))
        goal = tuple(int(v) for v in free[np.argmin(np.abs(free - n // 2).sum(axis=1))])
        start = tuple(int(v) for v in free[np.argmin(np.abs(free - [n // 5, n // 5]).sum(axis=1))])
        t_graph, graph = best_of(partial(build_graph, trav), repeat)
        t_dijk, pot = best_of(partial(navfn_potential, trav, goal, graph), repeat)
        ours = t_graph + t_dijk
        row = f"{n:>5d}^2    {ours:7.3f} {t_graph:7.3f} {t_dijk:7.3f}"
        diff = 0.0
        if MCP_Geometric is not None:
            costs = np.where(np.isfinite(trav), trav, -1.0)
            t_b, mcp = best_of(partial(MCP_Geometric, costs, fully_connected=True), repeat)
            t_f, (mcp_pot, _) = best_of(partial(mcp.find_costs, [goal]), repeat)
            row += f" {t_b + t_f:7.3f} {t_b:7.3f} {t_f:7.3f} {ours / (t_b + t_f):9.2f}"
        else:
            row += f" {'-':>7s} {'-':>7s} {'-':>7s} {'-':>9s}"
        t_s, ref = best_of(partial(scipy_naive, trav, goal), 1)
        fin = np.isfinite(ref)
        diff = float(np.max(np.abs(pot[fin] - ref[fin]))) if fin.any() else 0.0
        row += f" {t_s:7.3f}"
        if n <= heapq_max:
            t_h, ref_h = best_of(partial(heapq_dijkstra, trav, goal), 1)
            diff = max(diff, float(np.max(np.abs(pot[fin] - ref_h[fin]))))
            row += f" {t_h:7.2f}"
        else:
            row += f" {'-':>7s}"
        t_a, (a_cost, _) = best_of(partial(astar, trav, start, goal, NavfnParams().neutral_cost), 1)
        assert abs(a_cost - pot[start]) <= 1e-6 * pot[start], "A* cost differs from Dijkstra's"
        row += f" {t_a:7.3f} {diff:10.2e}"
        print(row, flush=True)
        del graph, pot, ref
    print("ours = build_graph + navfn_potential from the traversal-cost grid; MCP = MCP_Geometric("
          "costs) + find_costs; scipy = COO->CSR build + scipy dijkstra; heapq = pure Python;\n"
          "A* 1q = one start-goal query (includes its O(N) graph build); max|diff| = our field vs "
          "scipy / heapq on the same graph (MCP_Geometric allows corner cutting, so it differs).")


def loop_dwa(pose, vel, grid: LocalGrid, path: np.ndarray, p: DWAParams):
    """Reference DWA: one sample at a time, one trajectory point at a time, the same critics
    and the same look-ups (costmap cell, nearest plan point, arc length along the plan)."""
    samples = sample_velocities(dynamic_window(vel, p, math.hypot(*(path[-1] - pose[:2]))), p)
    n = rollout_steps(samples, p)
    costs, index, plan, s_along = grid.costs, grid.path_index, grid.path_xy, grid.path_s
    h, w = costs.shape
    x0, y0, res = grid.origin[0], grid.origin[1], grid.resolution
    end = plan[-1]
    d = plan[-1] - plan[-2]
    front = end + p.forward_point_distance * d / math.hypot(*d)
    s_goal = s_along[-1]

    def to_plan(px: float, py: float) -> tuple[float, float]:
        r = min(max(math.floor((py - y0) / res), 0), h - 1)
        c = min(max(math.floor((px - x0) / res), 0), w - 1)
        j = index[r, c]
        dist = math.hypot(px - plan[j, 0], py - plan[j, 1])
        return dist, abs(s_goal - s_along[j]) + dist

    best, best_cost = (0.0, 0.0), math.inf
    for v, wz in samples.tolist():
        x, y, th = pose
        worst, legal = 0, True
        for k in range(1, n + 1):
            t = p.sim_time * k / n
            if abs(wz) < 1e-9:
                px, py = x + v * t * math.cos(th), y + v * t * math.sin(th)
            else:
                px = x + v / wz * (math.sin(th + wz * t) - math.sin(th))
                py = y - v / wz * (math.cos(th + wz * t) - math.cos(th))
            c, r = math.floor((px - x0) / res), math.floor((py - y0) / res)
            if not (0 <= r < h and 0 <= c < w) or costs[r, c] >= 253:
                legal = False
                break
            worst = max(worst, int(costs[r, c]))
        if not legal:
            continue
        eth = th + wz * p.sim_time
        fx, fy = px + p.forward_point_distance * math.cos(eth), py + p.forward_point_distance * math.sin(eth)
        pd, gd = to_plan(px, py)
        pf, _ = to_plan(fx, fy)
        total = (p.path_distance_bias * (pd + pf) + p.goal_distance_bias * (
            gd + math.hypot(fx - front[0], fy - front[1])) + p.occdist_scale * worst)
        if total < best_cost:
            best, best_cost = (v, wz), total
    return best, best_cost


def bench_dwa(repeat: int) -> None:
    shared = [c for c in (REPO.parent / "shared", REPO.parent.parent / "shared") if (c / "data").is_dir()]
    if shared:
        from mapcal.gridmap import load_map

        occ = load_map(shared[0] / "data/ros_maps/turtlebot3_navigation2_map/map.yaml")
        grid_in, res, origin = occ.to_occupancy_grid(), occ.resolution, occ.origin
        pose = np.array([-2.0, -0.5, 0.3])
        where = "TurtleBot3 world map"
    else:
        grid_in, res, origin = office_grid(400), 0.05, (0.0, 0.0, 0.0)
        pose = np.array([2.6, 2.6, 0.3])
        where = "synthetic office"
    cm = build_costmap(grid_in, res, origin)
    base = DWAParams.turtlebot3_burger()
    p = DWAParams(**{**base.__dict__, "vx_samples": 20, "vth_samples": 40, "sim_time": 1.7,
                     "sim_granularity": base.max_vel_x * 0.1,
                     "angular_sim_granularity": base.max_vel_theta * 0.1})
    path = densify(pose[:2] + np.linspace(0.0, 1.5, 61)[:, None] * np.array([math.cos(0.4), math.sin(0.4)]),
                   res / 4)
    index, s_along = path_fields(cm.shape, path, res, cm.origin)
    lg = LocalGrid(cm.costs, res, cm.origin, path_xy=path, path_index=index, path_s=s_along)
    goal_index = len(path) - 1
    print(f"\nDWA control step on the {where} (20 x 40 samples, 1.7 s at 0.1 s), best of {repeat}")
    print(f"{'velocity':>14s} {'samples':>8s} {'steps':>6s} {'ours ms':>8s} {'loop ms':>8s} {'ratio':>6s} "
          "same command")
    for vel in [(0.0, 0.0), (0.15, 0.5), (0.22, -1.5)]:
        samples = sample_velocities(dynamic_window(vel, p, 1.5), p)
        t_v, res_v = best_of(partial(dwa_step, pose, vel, lg, path, p, goal_index=goal_index),
                             max(repeat, 20))
        t_l, (cmd, cost) = best_of(partial(loop_dwa, pose, vel, lg, path, p), repeat)
        same = abs(cmd[0] - res_v.v) < 1e-12 and abs(cmd[1] - res_v.w) < 1e-12 \
            and abs(cost - res_v.cost) < 1e-9 * max(1.0, cost)
        print(f"{str(vel):>14s} {len(samples):8d} {rollout_steps(samples, p):6d} {t_v * 1e3:8.2f} "
              f"{t_l * 1e3:8.1f} {t_l / t_v:6.0f} {same}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=[1000, 2000, 4000],
                    help="grid sizes (cells per side)")
    ap.add_argument("--repeat", type=int, default=3, help="repetitions (best is reported)")
    ap.add_argument("--heapq-max", type=int, default=1000,
                    help="largest grid for the pure-Python heapq reference")
    ap.add_argument("--skip-fields", action="store_true")
    ap.add_argument("--skip-dwa", action="store_true")
    args = ap.parse_args(argv)
    if not args.skip_fields:
        bench_fields(args.sizes, args.repeat, args.heapq_max)
    if not args.skip_dwa:
        bench_dwa(args.repeat)
    return 0


if __name__ == "__main__":
    sys.exit(main())
