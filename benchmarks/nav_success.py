"""Navigation success on real ROS maps: plan (Dijkstra) + drive (DWA) between random pairs.

For every map, draws random start/goal pairs of passable cells that the
planner connects (straight-line distance between --min-dist and --max-dist
metres, random goal heading), plans with :func:`mapcal.nav.route.plan_route` and
drives the simulated TurtleBot3 Burger with DWA. Prints, per map, the share of
runs that arrived within the goal tolerances without collision, and the
reasons of the others.

Usage::

    python benchmarks/nav_success.py                 # 50 pairs on each map
    python benchmarks/nav_success.py --pairs 5 --maps turtlebot3_navigation2_map
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import math
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from mapcal.gridmap import load_map  # noqa: E402
from mapcal.nav.costmap import build_costmap  # noqa: E402
from mapcal.nav.dijkstra import NavfnParams, traversal_costs  # noqa: E402
from mapcal.nav.dwa import DWAParams  # noqa: E402
from mapcal.nav.ros_params import NavParams  # noqa: E402
from mapcal.nav.route import plan_route  # noqa: E402

MAPS = {
    "turtlebot3_navigation2_map": "ros_maps/turtlebot3_navigation2_map/map.yaml",
    "nav2_bringup_tb3_sandbox": "ros_maps/nav2_bringup_tb3_sandbox/tb3_sandbox.yaml",
    "nav2_bringup_depot": "ros_maps/nav2_bringup_depot/depot.yaml",
    "nav2_bringup_warehouse": "ros_maps/nav2_bringup_warehouse/warehouse.yaml",
    "willow_full": "ros_maps/willow_full/willow-full-0.05.yaml",
    "intel_lab": "ros_maps/intel_lab/intel.yaml",
}


def find_shared() -> Path:
    for cand in (REPO.parent / "shared", REPO.parent.parent / "shared"):
        if (cand / "data").is_dir():
            return cand / "data"
    raise SystemExit("../shared/data not found beside the repository")


def draw_pairs(occ_map, n: int, min_d: float, max_d: float, rng: np.random.Generator):
    """Random (start, goal) map-frame poses in one connected passable component."""
    import cv2

    cm = build_costmap(occ_map.to_occupancy_grid(), occ_map.resolution, occ_map.origin)
    passable = np.isfinite(traversal_costs(cm.costs, NavfnParams(allow_unknown=False)))
    # keep off the inflation ramp's steepest part so start poses are not already in contact
    ok = passable & (cm.costs < 128)
    _, labels = cv2.connectedComponents(passable.astype(np.uint8), connectivity=8)
    cells = np.argwhere(ok)
    pairs = []
    tries = 0
    while len(pairs) < n and tries < 200 * n:
        tries += 1
        a, b = cells[rng.integers(len(cells), size=2)]
        if labels[tuple(a)] != labels[tuple(b)]:
            continue
        xy = occ_map.cell_to_map(np.array([a, b]))
        d = float(np.hypot(*(xy[1] - xy[0])))
        if min_d <= d <= max_d:
            pairs.append(((*xy[0], rng.uniform(-math.pi, math.pi)),
                          (*xy[1], rng.uniform(-math.pi, math.pi))))
    return pairs


def run_map(name: str, path: Path, n: int, min_d: float, max_d: float, seed: int,
            params: NavParams) -> dict:
    occ_map = load_map(path)
    rng = np.random.default_rng(seed)
    pairs = draw_pairs(occ_map, n, min_d, max_d, rng)
    reasons: collections.Counter[str] = collections.Counter()
    ok, t_sim, t_wall, errs, details = 0, 0.0, 0.0, [], []
    for start, goal in pairs:
        t0 = time.perf_counter()
        r = plan_route(occ_map, start, goal, simulate=True, params=params)
        t_wall += time.perf_counter() - t0
        if not r.reachable:
            reasons["planner: " + r.notes[-1][:60]] += 1
            continue
        s = r.simulation
        t_sim += s.time_s
        if s.arrived and s.collisions == 0:
            ok += 1
            errs.append(s.final_error_m)
        elif s.collisions:
            reasons[f"collision ({s.reason})"] += 1
        else:
            reasons[s.reason.split(":")[0].split(" after")[0]] += 1
            details.append(f"  {name}: {start[0]:.2f},{start[1]:.2f} -> {goal[0]:.2f},{goal[1]:.2f}: "
                           f"{s.reason}")
    return {"map": name, "runs": len(pairs), "ok": ok, "reasons": dict(reasons),
            "sim_s": t_sim, "wall_s": t_wall, "mean_err": float(np.mean(errs)) if errs else math.nan,
            "details": details}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--pairs", type=int, default=50, help="runs per map (default 50)")
    ap.add_argument("--maps", nargs="*", default=list(MAPS) + ["demo"],
                    help="map names (default: all, plus maps/demo/sensor_map.yaml if present)")
    ap.add_argument("--min-dist", type=float, default=1.0, help="min start-goal distance, m")
    ap.add_argument("--max-dist", type=float, default=8.0, help="max start-goal distance, m")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--allow-unknown", choices=("true", "false"), default=None,
                    help="override the planner's allow_unknown")
    ap.add_argument("--dwa", choices=("turtlebot3", "noetic"), default="turtlebot3",
                    help="DWA weights: TurtleBot3 Burger's (default) or dwa_local_planner's noetic defaults")
    args = ap.parse_args(argv)
    data = find_shared()
    params = NavParams() if args.dwa == "turtlebot3" else NavParams(dwa=DWAParams())
    if args.allow_unknown is not None:
        params = dataclasses.replace(params, planner=dataclasses.replace(
            params.planner, allow_unknown=args.allow_unknown == "true"))
    print(f"DWA weights: {args.dwa} (path {params.dwa.path_distance_bias}, goal "
          f"{params.dwa.goal_distance_bias}, occdist {params.dwa.occdist_scale}); "
          f"planner allow_unknown: {params.planner.allow_unknown}")
    print(f"{'map':30s} {'runs':>5s} {'arrived':>8s} {'rate':>7s} {'mean err':>9s} "
          f"{'sim s':>8s} {'wall s':>7s}  failures")
    total_ok = total = 0
    for name in args.maps:
        path = REPO / "maps" / "demo" / "sensor_map.yaml" if name == "demo" else data / MAPS[name]
        if not path.is_file():
            print(f"{name:30s} (missing: {path})")
            continue
        res = run_map(name, path, args.pairs, args.min_dist, args.max_dist, args.seed, params)
        total_ok += res["ok"]
        total += res["runs"]
        rate = res["ok"] / res["runs"] if res["runs"] else math.nan
        print(f"{name:30s} {res['runs']:5d} {res['ok']:8d} {rate:7.1%} {res['mean_err']:9.3f} "
              f"{res['sim_s']:8.0f} {res['wall_s']:7.1f}  {res['reasons'] or '-'}", flush=True)
        for line in res["details"]:
            print(line, flush=True)
    if total:
        print(f"{'all':30s} {total:5d} {total_ok:8d} {total_ok / total:7.1%}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
