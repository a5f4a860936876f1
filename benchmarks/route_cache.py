"""Repeated routes to one goal with the potential-field cache (``plan_route(cache_dir=...)``).

On an office-like 2000^2 map (0.05 m cells) the first query to a goal builds
the costmap and the goal's potential field and stores both; later queries to
the same goal from other starts load them (memory-mapped) and only trace the
path. A changed map gets new entries (the key hashes the map's content), which
the last row shows. Times are wall-clock of ``plan_route`` (no simulation).

Usage::

    python benchmarks/route_cache.py              # 2000^2, 10 repeated queries
    python benchmarks/route_cache.py --size 800 --queries 3
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

from planning import office_grid  # noqa: E402

from mapcal.gridmap import OccupancyMap  # noqa: E402
from mapcal.nav.costmap import build_costmap  # noqa: E402
from mapcal.nav.dijkstra import NavfnParams, traversal_costs  # noqa: E402
from mapcal.nav.route import plan_route  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--size", type=int, default=2000, help="cells per side (default 2000)")
    ap.add_argument("--queries", type=int, default=10, help="repeated queries to the goal")
    args = ap.parse_args(argv)
    grid = office_grid(args.size)
    occ = OccupancyMap.from_occupancy_grid(grid, 0.05, (0.0, 0.0, 0.0))
    cm = build_costmap(occ.to_occupancy_grid(), 0.05, occ.origin)
    passable = np.isfinite(traversal_costs(cm.costs, NavfnParams()))
    cells = np.argwhere(passable & (cm.costs == 0))
    rng = np.random.default_rng(0)
    goal = occ.cell_to_map(cells[np.argmin(np.abs(cells - args.size // 2).sum(axis=1))])
    starts = occ.cell_to_map(cells[rng.integers(len(cells), size=args.queries + 1)])
    with tempfile.TemporaryDirectory() as tmp:
        cache = Path(tmp) / "cache"
        t0 = time.perf_counter()
        first = plan_route(occ, starts[0], goal, cache_dir=cache)
        t_first = time.perf_counter() - t0
        times, costs = [], []
        for s in starts[1:]:
            t0 = time.perf_counter()
            r = plan_route(occ, s, goal, cache_dir=cache)
            times.append(time.perf_counter() - t0)
            costs.append(r.cost)
        t0 = time.perf_counter()
        uncached = plan_route(occ, starts[1], goal)
        t_nocache = time.perf_counter() - t0
        assert abs(uncached.cost - costs[0]) <= 1e-9 * uncached.cost, "cached route differs"
        grid2 = grid.copy()
        grid2[5:15, 5:15] = 100  # the map changes
        occ2 = OccupancyMap.from_occupancy_grid(grid2, 0.05, (0.0, 0.0, 0.0))
        t0 = time.perf_counter()
        plan_route(occ2, starts[1], goal, cache_dir=cache)
        t_changed = time.perf_counter() - t0
        size_mb = sum(f.stat().st_size for f in cache.iterdir()) / 2**20
    med = statistics.median(times)
    print(f"map {args.size}^2 cells, goal ({goal[0]:.2f}, {goal[1]:.2f}) m, {args.queries} repeated queries")
    print(f"  first query (costmap + field, stored)   {t_first * 1e3:9.1f} ms  reachable={first.reachable}")
    print(f"  repeated queries, median (min..max)     {med * 1e3:9.1f} ms  "
          f"({min(times) * 1e3:.1f}..{max(times) * 1e3:.1f})")
    print(f"  speed-up first / repeated               {t_first / med:9.1f} x")
    print(f"  same query without a cache              {t_nocache * 1e3:9.1f} ms  (same cost: yes)")
    print(f"  after the map changed (new entries)     {t_changed * 1e3:9.1f} ms")
    print(f"  cache size                              {size_mb:9.1f} MiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
