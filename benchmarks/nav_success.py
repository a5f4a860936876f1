"""Navigation success: plan (Dijkstra) + drive (DWA, with recoveries) on real maps and hard scenes.

Real maps: for every map, draws random start/goal pairs of passable cells that
the planner connects (straight-line distance between --min-dist and --max-dist
metres, random goal heading), plans with :func:`mapcal.nav.route.plan_route`
and drives the simulated TurtleBot3 Burger with DWA. Hard set
(:mod:`mapcal.synth.nav_scenes`): doors 1-3 cells wider than the robot, U-turns
round wall tips, dead-end corridors, starts facing a wall (--hard N per family).
Prints, per map or family, the share of runs that arrived within the goal
tolerances without collision, the reasons of the others, and how many runs
needed which recovery behaviour; --json FILE writes every run (with its
recoveries) for inspection.

Usage::

    python benchmarks/nav_success.py                 # 50 pairs on each map + 25 hard scenes per family
    python benchmarks/nav_success.py --pairs 5 --maps turtlebot3_navigation2_map --hard 0
    python benchmarks/nav_success.py --pairs 0 --hard 25 --json hard.json
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import json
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
from mapcal.nav.route import RouteResult, plan_route  # noqa: E402
from mapcal.synth.nav_scenes import FAMILIES, hard_scenes  # noqa: E402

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


def record(where: str, start, goal, r: RouteResult, wall_s: float) -> dict:
    """One run as a JSON-able dict (with the recoveries that fired)."""
    out = {"where": where, "start": [float(v) for v in start], "goal": [float(v) for v in goal],
           "reachable": bool(r.reachable), "wall_s": round(wall_s, 3)}
    if not r.reachable:
        out["reason"] = "planner: " + r.notes[-1]
        return out
    s = r.simulation
    out.update(arrived=bool(s.arrived), collisions=int(s.collisions), reason=s.reason,
               time_s=float(s.time_s), replans=int(s.replans),
               recoveries=[e.to_json_dict() for e in s.recoveries])
    return out


def summarise(name: str, runs: list[dict]) -> dict:
    """Arrivals, failure reasons and recovery counts of a group of runs."""
    reasons: collections.Counter[str] = collections.Counter()
    fired: collections.Counter[str] = collections.Counter()
    ok, details = 0, []
    for run in runs:
        if not run["reachable"]:
            reasons[run["reason"][:70]] += 1
            continue
        for b in sorted({e["behavior"] for e in run["recoveries"]}):
            fired[b] += 1
        if run["arrived"] and run["collisions"] == 0:
            ok += 1
            continue
        key = f"collision ({run['reason']})" if run["collisions"] else \
            run["reason"].split(":")[0].split(" after")[0]
        reasons[key] += 1
        details.append(f"  {name}: {run['start'][0]:.2f},{run['start'][1]:.2f} -> "
                       f"{run['goal'][0]:.2f},{run['goal'][1]:.2f}: {run['reason']} "
                       f"(recoveries: {[e['behavior'] for e in run['recoveries']]})")
    with_rec = sum(1 for r in runs if r.get("recoveries"))
    return {"name": name, "runs": len(runs), "ok": ok, "reasons": dict(reasons),
            "fired": dict(fired), "with_recovery": with_rec, "details": details,
            "sim_s": sum(r.get("time_s", 0.0) for r in runs), "wall_s": sum(r["wall_s"] for r in runs)}


def run_map(name: str, path: Path, n: int, min_d: float, max_d: float, seed: int,
            params: NavParams) -> list[dict]:
    occ_map = load_map(path)
    rng = np.random.default_rng(seed)
    runs = []
    for start, goal in draw_pairs(occ_map, n, min_d, max_d, rng):
        t0 = time.perf_counter()
        r = plan_route(occ_map, start, goal, simulate=True, params=params)
        runs.append(record(name, start, goal, r, time.perf_counter() - t0))
    return runs


def run_hard(n: int, seed: int, params: NavParams) -> dict[str, list[dict]]:
    out: dict[str, list[dict]] = {f: [] for f in FAMILIES}
    for scene in hard_scenes(n, seed):
        t0 = time.perf_counter()
        r = plan_route(scene.occ_map, scene.start, scene.goal, simulate=True, params=params)
        rec = record(f"{scene.family}: {scene.detail}", scene.start, scene.goal, r, time.perf_counter() - t0)
        out[scene.family].append(rec)
    return out


def print_row(res: dict) -> None:
    rate = res["ok"] / res["runs"] if res["runs"] else math.nan
    fired = ", ".join(f"{k} {v}" for k, v in sorted(res["fired"].items())) or "-"
    print(f"{res['name']:30s} {res['runs']:5d} {res['ok']:8d} {rate:7.1%} {res['with_recovery']:9d} "
          f"{res['sim_s']:8.0f} {res['wall_s']:7.1f}  recoveries: {fired}; failures: {res['reasons'] or '-'}",
          flush=True)
    for line in res["details"]:
        print(line, flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--pairs", type=int, default=50, help="runs per map (default 50)")
    ap.add_argument("--maps", nargs="*", default=list(MAPS) + ["demo"],
                    help="map names (default: all, plus maps/demo/sensor_map.yaml if present)")
    ap.add_argument("--min-dist", type=float, default=1.0, help="min start-goal distance, m")
    ap.add_argument("--max-dist", type=float, default=8.0, help="max start-goal distance, m")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--hard", type=int, default=25, help="hard scenes per family (0: none)")
    ap.add_argument("--json", metavar="FILE", help="write every run (with its recoveries) as JSON")
    ap.add_argument("--allow-unknown", choices=("true", "false"), default=None,
                    help="override the planner's allow_unknown")
    ap.add_argument("--dwa", choices=("turtlebot3", "noetic"), default="turtlebot3",
                    help="DWA weights: TurtleBot3 Burger's (default) or dwa_local_planner's noetic defaults")
    args = ap.parse_args(argv)
    data = find_shared() if args.pairs > 0 else REPO
    params = NavParams() if args.dwa == "turtlebot3" else NavParams(dwa=DWAParams())
    if args.allow_unknown is not None:
        params = dataclasses.replace(params, planner=dataclasses.replace(
            params.planner, allow_unknown=args.allow_unknown == "true"))
    print(f"DWA weights: {args.dwa} (path {params.dwa.path_distance_bias}, goal "
          f"{params.dwa.goal_distance_bias}, occdist {params.dwa.occdist_scale}); "
          f"planner allow_unknown: {params.planner.allow_unknown}")
    header = (f"{'map / family':30s} {'runs':>5s} {'arrived':>8s} {'rate':>7s} {'recovered':>9s} "
              f"{'sim s':>8s} {'wall s':>7s}  (recovered = runs in which a recovery fired)")
    all_runs: list[dict] = []
    total_ok = total = 0
    if args.pairs > 0:
        print(header)
        for name in args.maps:
            path = REPO / "maps" / "demo" / "sensor_map.yaml" if name == "demo" else data / MAPS[name]
            if not path.is_file():
                print(f"{name:30s} (missing: {path})")
                continue
            runs = run_map(name, path, args.pairs, args.min_dist, args.max_dist, args.seed, params)
            all_runs += runs
            res = summarise(name, runs)
            total_ok, total = total_ok + res["ok"], total + res["runs"]
            print_row(res)
        if total:
            print(f"{'all maps':30s} {total:5d} {total_ok:8d} {total_ok / total:7.1%}")
    if args.hard > 0:
        print(f"\nHard set (mapcal.synth.nav_scenes, seed {args.seed})")
        print(header)
        hard_ok = hard_total = 0
        for family, runs in run_hard(args.hard, args.seed, params).items():
            all_runs += runs
            res = summarise(family, runs)
            hard_ok, hard_total = hard_ok + res["ok"], hard_total + res["runs"]
            print_row(res)
        print(f"{'all hard':30s} {hard_total:5d} {hard_ok:8d} {hard_ok / max(hard_total, 1):7.1%}")
    if args.json:
        Path(args.json).write_text(json.dumps(all_runs, indent=1) + "\n")
        print(f"wrote {len(all_runs)} runs to {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
