"""Planning benchmarks: ``mapcal route`` vs ROS navfn's C++ and scikit-image's MCP, cache, numba, DWA.

One run prints, on office-like grids of 1000^2, 2000^2 and 4000^2 cells
(0.05 m, 5 m rooms with doors, 14 % clutter; start and goal in opposite
corners):

* ``plan_ms`` of :func:`mapcal.nav.route.plan_route` end to end (costmap,
  inflation, field, path; in-process, warm), against ROS navfn's own C++
  full-field propagation (``../shared/reference/navfn``, built with g++ -O2,
  timing reference only) on the same costmap and against scikit-image's
  ``MCP_Geometric`` construction + ``find_costs``, interleaved, medians;
* the path cost against exact 8-connected Dijkstra (SciPy on a CSR graph);
* ``mapcal route --json`` in a fresh process: its ``plan_ms``, wall time and
  peak memory (max RSS);
* numba: install size, a cold compile (empty cache) and a warm cache load, in
  fresh processes, as ``mapcal route`` runs;
* the route cache: first query vs repeated queries to one goal;
* one DWA control step against the loop-per-sample reference
  (:mod:`mapcal.nav.dwa_reference`).

Usage::

    python benchmarks/planning.py                          # full run (~5 min on 2 cores)
    python benchmarks/planning.py --sizes 500 --repeat 1   # quick
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import tempfile
import time
from functools import partial
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from mapcal.gridmap import OccupancyMap, save_map  # noqa: E402
from mapcal.nav.costmap import build_costmap  # noqa: E402
from mapcal.nav.dijkstra import NavfnParams, navfn_potential, traversal_costs  # noqa: E402
from mapcal.nav.dwa import (  # noqa: E402
    DWAParams,
    LocalGrid,
    dwa_step,
    dynamic_window,
    path_fields,
    rollout_steps,
    sample_velocities,
)
from mapcal.nav.dwa_reference import loop_dwa_command  # noqa: E402
from mapcal.nav.path import densify  # noqa: E402
from mapcal.nav.route import plan_route  # noqa: E402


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


def shared_dir() -> Path | None:
    for cand in (REPO.parent / "shared", REPO.parent.parent / "shared"):
        if (cand / "reference").is_dir():
            return cand
    return None


def corner_cells(cm_costs: np.ndarray, n: int) -> tuple[tuple[int, int], tuple[int, int]]:
    """Free cells nearest to (0.05 n, 0.05 n) and (0.95 n, 0.95 n), as in navfn's office benchmark."""
    free = np.argwhere(cm_costs == 0)
    a, b = (free[np.argmin(np.abs(free - round(f * n)).sum(axis=1))] for f in (0.05, 0.95))
    return (int(a[0]), int(a[1])), (int(b[0]), int(b[1]))


def fresh_route(yaml_path: Path, start_xy: tuple[float, float], goal_xy: tuple[float, float],
                env: dict[str, str] | None = None, extra: tuple[str, ...] = ()) -> dict:
    """``mapcal route --json`` in a new process: its plan_ms, wall time and peak memory (wait4's max RSS)."""
    cmd = [sys.executable, "-m", "mapcal", "route", "--map", str(yaml_path), "--from",
           f"{start_xy[0]:.3f},{start_xy[1]:.3f}", "--to", f"{goal_xy[0]:.3f},{goal_xy[1]:.3f}", "--json",
           *extra]
    full_env = {**os.environ, **(env or {})}
    t0 = time.perf_counter()
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # child: stdout into the pipe, then become `python -m mapcal route`
        os.close(r)
        os.dup2(w, 1)
        os.chdir("/")
        os.execve(sys.executable, cmd, full_env)
    os.close(w)
    with os.fdopen(r) as f:
        out = f.read()
    _, status, usage = os.wait4(pid, 0)
    if status != 0:
        raise SystemExit(f"mapcal route failed ({' '.join(cmd)})")
    return {"plan_ms": json.loads(out)["plan_ms"], "wall_s": time.perf_counter() - t0,
            "rss_mib": usage.ru_maxrss / 1024}


def bench_route(sizes: list[int], repeat: int, exact_max: int) -> None:
    ref = shared_dir()
    time_navfn = None
    if ref is not None:
        sys.path.insert(0, str(ref / "reference" / "navfn"))
        time_navfn = __import__("navfn_bench").time_navfn  # the reference's timing helper
    else:
        print("../shared/reference/navfn not found: the navfn column is skipped")
    try:
        from skimage.graph import MCP_Geometric
    except ImportError:
        MCP_Geometric = None
        print("scikit-image is not installed: the MCP_Geometric column is skipped")
    print(f"\nRoute planning end to end, medians of {repeat} interleaved runs, ms")
    print(f"{'grid':>8s} {'ours':>8s} {'navfn':>8s} {'MCP':>8s} {'ours/navfn':>11s} {'ours/MCP':>9s} "
          f"{'cost vs exact':>14s} | fresh process: {'plan_ms':>8s} {'wall s':>7s} {'max RSS MiB':>11s}")
    for n in sizes:
        grid = office_grid(n)
        occ = OccupancyMap.from_occupancy_grid(grid, 0.05, (0.0, 0.0, 0.0))
        cm = build_costmap(grid, 0.05, (0.0, 0.0, 0.0))
        s, g = corner_cells(cm.costs, n)
        sxy, gxy = tuple(occ.cell_to_map(np.array(s))), tuple(occ.cell_to_map(np.array(g)))
        ours, navfn, mcp = [], [], []
        plan_route(occ, sxy, gxy)  # compile / load the kernels once
        for _ in range(repeat):
            r = plan_route(occ, sxy, gxy)
            ours.append(r.plan_ms)
            if time_navfn is not None:
                navfn += time_navfn(cm.costs, s, g, reps=1)
            if MCP_Geometric is not None:
                trav = traversal_costs(cm.costs, NavfnParams())
                costs = np.where(np.isfinite(trav), trav, -1.0)
                t0 = time.perf_counter()
                m = MCP_Geometric(costs, fully_connected=True)
                m.find_costs([g])
                mcp.append((time.perf_counter() - t0) * 1e3)
                del m, costs, trav
        o = statistics.median(ours)
        nv = statistics.median(navfn) if navfn else math.nan
        mc = statistics.median(mcp) if mcp else math.nan
        if n <= exact_max:
            exact = float(navfn_potential(traversal_costs(cm.costs, NavfnParams()), g)[s])
            dev = f"{(r.cost - exact) / exact:+.1e}"
        else:
            dev = "-"
        with tempfile.TemporaryDirectory() as tmp:
            save_map(occ, Path(tmp) / "office.yaml")
            fresh = fresh_route(Path(tmp) / "office.yaml", sxy, gxy)
        print(f"{n:>6d}^2 {o:8.1f} {nv:8.1f} {mc:8.1f} {o / nv:11.2f} {o / mc:9.3f} {dev:>14s} | "
              f"{'':15s}{fresh['plan_ms']:8.1f} {fresh['wall_s']:7.2f} {fresh['rss_mib']:11.0f}", flush=True)
    print("ours = plan_route's plan_ms (occupancy grid -> costmap + inflation -> bucket-queue Dijkstra "
          "-> path, smoothed);\nnavfn = NavFn::propNavFnDijkstra full field (C++, -O2) on the same "
          "costmap; MCP = MCP_Geometric(costs) + find_costs([goal]);\ncost vs exact = (ours - exact "
          "Dijkstra) / exact at the start; fresh process = `mapcal route --json` in a new interpreter.")


def bench_numba() -> None:
    import importlib.util

    sizes = []
    for mod in ("numba", "llvmlite"):
        spec = importlib.util.find_spec(mod)
        if spec and spec.origin:
            root = Path(spec.origin).parent
            sizes.append(sum(f.stat().st_size for f in root.rglob("*") if f.is_file()) / 2**20)
    print(f"\nnumba: installed size numba + llvmlite {sum(sizes):.0f} MiB "
          f"({' + '.join(f'{v:.0f}' for v in sizes)})")
    n = 1000
    grid = office_grid(n)
    occ = OccupancyMap.from_occupancy_grid(grid, 0.05, (0.0, 0.0, 0.0))
    cm = build_costmap(grid, 0.05, (0.0, 0.0, 0.0))
    s, g = corner_cells(cm.costs, n)
    sxy, gxy = tuple(occ.cell_to_map(np.array(s))), tuple(occ.cell_to_map(np.array(g)))
    with tempfile.TemporaryDirectory() as tmp:
        save_map(occ, Path(tmp) / "office.yaml")
        # the per-user cache only, as for an installed (read-only) site-packages
        env = {"NUMBA_CACHE_DIR": str(Path(tmp) / "numba-cache")}
        cold = fresh_route(Path(tmp) / "office.yaml", sxy, gxy, env)
        warm = fresh_route(Path(tmp) / "office.yaml", sxy, gxy, env)
        cache = ("--cache", str(Path(tmp) / "route-cache"))
        miss = fresh_route(Path(tmp) / "office.yaml", sxy, gxy, env, cache)
        hit = fresh_route(Path(tmp) / "office.yaml", sxy, gxy, env, cache)
    print(f"  mapcal route at {n}^2 in a fresh process: cold (empty cache, compiles): plan_ms "
          f"{cold['plan_ms']:.0f}, wall {cold['wall_s']:.2f} s; warm (cache loaded): plan_ms "
          f"{warm['plan_ms']:.0f}, wall {warm['wall_s']:.2f} s")
    print(f"  with --cache: first query (fills it) plan_ms {miss['plan_ms']:.0f}, wall "
          f"{miss['wall_s']:.2f} s; repeated query (route cache hit, no numba) plan_ms "
          f"{hit['plan_ms']:.0f}, wall {hit['wall_s']:.2f} s")


def bench_cache(n: int, queries: int) -> None:
    grid = office_grid(n)
    occ = OccupancyMap.from_occupancy_grid(grid, 0.05, (0.0, 0.0, 0.0))
    cm = build_costmap(grid, 0.05, (0.0, 0.0, 0.0))
    cells = np.argwhere(cm.costs == 0)
    rng = np.random.default_rng(0)
    goal = occ.cell_to_map(cells[np.argmin(np.abs(cells - n // 2).sum(axis=1))])
    starts = occ.cell_to_map(cells[rng.integers(len(cells), size=queries + 1)])
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        plan_route(occ, starts[0], goal, cache_dir=Path(tmp))
        first = time.perf_counter() - t0
        times = []
        for st in starts[1:]:
            t0 = time.perf_counter()
            plan_route(occ, st, goal, cache_dir=Path(tmp))
            times.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    plan_route(occ, starts[1], goal)
    uncached = time.perf_counter() - t0
    med = statistics.median(times)
    print(f"\nRoute cache at {n}^2 ({queries} repeated queries to one goal): first query (field "
          f"computed and stored) {first * 1e3:.0f} ms, repeated median {med * 1e3:.0f} ms: speed-up "
          f"{first / med:.1f} x (uncached single query {uncached * 1e3:.0f} ms: {uncached / med:.1f} x)")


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
        t_l, (cmd, cost) = best_of(partial(loop_dwa_command, pose, vel, lg, path, p), repeat)
        same = abs(cmd[0] - res_v.v) < 1e-12 and abs(cmd[1] - res_v.w) < 1e-12 \
            and abs(cost - res_v.cost) < 1e-9 * max(1.0, cost)
        print(f"{str(vel):>14s} {len(samples):8d} {rollout_steps(samples, p):6d} {t_v * 1e3:8.2f} "
              f"{t_l * 1e3:8.1f} {t_l / t_v:6.0f} {same}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=[1000, 2000, 4000],
                    help="grid sizes (cells per side)")
    ap.add_argument("--repeat", type=int, default=3, help="interleaved repetitions (median reported)")
    ap.add_argument("--exact-max", type=int, default=4000,
                    help="largest grid for the exact SciPy Dijkstra cost check")
    ap.add_argument("--cache-size", type=int, default=2000, help="grid size of the route-cache test")
    ap.add_argument("--skip-numba", action="store_true")
    ap.add_argument("--skip-dwa", action="store_true")
    args = ap.parse_args(argv)
    bench_route(args.sizes, args.repeat, args.exact_max)
    if not args.skip_numba:
        bench_numba()
    bench_cache(args.cache_size, 5)
    if not args.skip_dwa:
        bench_dwa(args.repeat)
    return 0


if __name__ == "__main__":
    sys.exit(main())
