"""The paper's planners side by side on the generated maps (Tables 1 and 3).

For each density (``ho.maps.random_map``, 128² cells of 0.1 m) and seeded
queries at Δ = 1 cell: HEVC, A*, Theta*, Hybrid A* (R = 2 cells, forward,
free goal heading), RRT-Connect, and RRT* at a ladder of time budgets. All
methods run in this process on the same queries. Reported per method:
median planning time, path length relative to HEVC's, nodes expanded,
minimum clearance, curvature variance (paths resampled every 0.05 m), and
for RRT* the smallest budget whose median length is within 5 % of HEVC's.

Run: ``python benches/bench_baselines.py [--queries 20] [--out bench_out]``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

import hevc_otpa as ho
from hevc_otpa import metrics as mt

RES = 0.1
DELTA = 1.0 * RES
BUDGETS = (0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0)
GRID_METHODS = ("hevc", "astar", "theta*", "hybrid-astar", "rrt-connect")


def _run(grid, a, b, method, budget=None, seed=1):
    opts = {}
    if method in ("rrt*", "rrt-connect"):
        opts = {"timeout": budget, "seed": seed}
    if method == "hybrid-astar":
        d = b - a
        opts = {"start_heading": float(np.arctan2(d[1], d[0])), "timeout": 5.0}
    t0 = time.perf_counter()
    try:
        r = ho.plan(grid, a, b, method=method, clearance=DELTA, **opts)
    except ho.NoPathError:
        return None
    wall = time.perf_counter() - t0
    rs = mt.resample(r.path, 0.5 * RES)
    return {
        "time": wall,
        "length": r.length,
        "expanded": r.nodes_expanded,
        "min_clearance": r.min_clearance,
        "curvature_var": mt.curvature_var(rs),
    }


def run(queries: int, seed: int) -> dict:
    out = {}
    for density in ("sparse", "moderate", "dense"):
        occ = ho.maps.random_map(density, (128, 128), seed=seed)
        grid = ho.OccupancyGrid(occ, RES)
        starts, goals = ho.maps.random_queries(grid, queries, clearance=DELTA + RES, seed=seed + 1)
        rows = []
        for k, (a, b) in enumerate(
            tqdm(list(zip(starts, goals, strict=True)), desc=density, unit="query")
        ):
            row = {m: _run(grid, a, b, m, budget=5.0, seed=k + 1) for m in GRID_METHODS}
            if row["hevc"] is None:
                continue
            for T in BUDGETS:
                row[f"rrt*@{T}"] = _run(grid, a, b, "rrt*", budget=T, seed=k + 1)
            rows.append(row)
        out[density] = rows
    return out


def summarize(res: dict) -> dict:
    summary = {}
    for density, rows in res.items():
        s: dict = {"queries": len(rows)}
        methods = [*GRID_METHODS, *(f"rrt*@{T}" for T in BUDGETS)]
        for m in methods:
            ok = [r for r in rows if r.get(m)]
            if not ok:
                continue
            s[m] = {
                "solved": len(ok),
                "time_ms_median": 1e3 * float(np.median([r[m]["time"] for r in ok])),
                "length_over_hevc_median": float(
                    np.median([r[m]["length"] / r["hevc"]["length"] for r in ok])
                ),
                "expanded_median": float(np.median([r[m]["expanded"] for r in ok])),
                "min_clearance_min": float(min(r[m]["min_clearance"] for r in ok)),
                "curvature_var_median": float(np.median([r[m]["curvature_var"] for r in ok])),
            }
        within = [
            T
            for T in BUDGETS
            if f"rrt*@{T}" in s and s[f"rrt*@{T}"]["length_over_hevc_median"] <= 1.05
        ]
        s["rrt*_budget_within_5pct"] = within[0] if within else None
        summary[density] = s
    return summary


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--queries", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="bench_out")
    a = ap.parse_args()
    res = run(a.queries, a.seed)
    summary = summarize(res)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "baselines.json").write_text(json.dumps({"summary": summary, "rows": res}, indent=1))
    for density, s in summary.items():
        print(f"\n{density}: {s['queries']} queries, Δ = {DELTA} m")
        head = ("method", "solved", "ms", "len/HEVC", "expanded", "curv var")
        print(f"  {head[0]:<14}{head[1]:>7}{head[2]:>9}" + "".join(f"{h:>10}" for h in head[3:]))
        for m, v in s.items():
            if isinstance(v, dict):
                print(
                    f"  {m:<14}{v['solved']:>7}{v['time_ms_median']:>9.2f}"
                    f"{v['length_over_hevc_median']:>10.3f}{v['expanded_median']:>10.0f}"
                    f"{v['curvature_var_median']:>10.2f}"
                )
        print(f"  RRT* budget within 5 % of HEVC's length: {s['rrt*_budget_within_5pct']} s")


if __name__ == "__main__":
    main()
