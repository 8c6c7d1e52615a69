"""Hybrid A* planning time on generated 128×128 maps, with HEVC and A* as
baselines on the same queries, in one process.

    .venv/bin/python benches/bench_hybrid_astar.py [--queries 20] [--seeds 0 1 2]

Maps: ``ho.maps.random_map(density, (128, 128), seed)`` at 0.05 m cells;
queries: ``ho.maps.random_queries(grid, n, clearance=Δ + 1.5 cells, seed)``
(endpoints with room to turn), Δ = 1 cell, R = 2 cells (defaults), forward
only, start heading towards the goal, goal heading free and given (half the
queries each). Hybrid A* runs with ``max_expansions=100000``; its failures
(NoPathError / SearchLimitError) are counted, not timed. Times are the core's
``runtime_s`` (search only) and the wall time of the Python call, medians
over the queries Hybrid A* solved; HEVC and A* are timed on the same queries.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

import hevc_otpa as ho
from hevc_otpa.hybrid import hybrid_astar

RES = 0.05
DELTA = 1 * RES


def _timed(fn):
    t = time.perf_counter()
    r = fn()
    return r, time.perf_counter() - t


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--queries", type=int, default=20, help="queries per map")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="map seeds")
    args = ap.parse_args(argv)
    print(
        f"128x128 maps, {RES} m cells, clearance {DELTA} m, R = 2 cells, "
        f"{args.queries} queries x seeds {args.seeds}"
    )
    print(
        f"{'density':9} {'solved':>8} {'hybrid ms':>10} {'(wall)':>8} {'expanded':>9} "
        f"{'hevc ms':>8} {'astar ms':>9} {'hyb/hevc':>9} {'hyb/A*':>7} {'len hyb/A*':>11}"
    )
    for density in ("sparse", "moderate", "dense"):
        hyb, wall, exp, hevc, astar, ratio_len = [], [], [], [], [], []
        n = fails = 0
        for seed in args.seeds:
            g = ho.OccupancyGrid(ho.maps.random_map(density, (128, 128), seed), RES)
            starts, goals = ho.maps.random_queries(
                g, args.queries, clearance=DELTA + 1.5 * RES, seed=100 + seed
            )
            ho.plan(g, starts[0], goals[0], method="hevc", clearance=DELTA)  # lattice warm-up
            rng = np.random.default_rng(seed)
            for k, (a, b) in enumerate(zip(starts, goals, strict=True)):
                n += 1
                h0 = math.atan2(b[1] - a[1], b[0] - a[0])
                h1 = None if k % 2 else float(rng.uniform(-np.pi, np.pi))
                try:
                    r, w = _timed(
                        lambda g=g, a=a, b=b, h0=h0, h1=h1: hybrid_astar(
                            g,
                            a,
                            b,
                            DELTA,
                            start_heading=h0,
                            goal_heading=h1,
                            max_expansions=100_000,
                        )
                    )
                except ho.NoPathError:
                    fails += 1
                    continue
                hyb.append(r.runtime_s)
                wall.append(w)
                exp.append(r.nodes_expanded)
                rh = ho.plan(g, a, b, method="hevc", clearance=DELTA)
                ra = ho.plan(g, a, b, method="astar", clearance=DELTA)
                hevc.append(rh.runtime_s)
                astar.append(ra.runtime_s)
                ratio_len.append(r.extra["arc_length"] / ra.length)
        if not hyb:
            print(f"{density:9} {'0/' + str(n):>8}")
            continue
        mh, mv, ma = (1e3 * float(np.median(x)) for x in (hyb, hevc, astar))
        print(
            f"{density:9} {f'{n - fails}/{n}':>8} {mh:10.3f} {1e3 * np.median(wall):8.3f} "
            f"{int(np.median(exp)):9d} {mv:8.3f} {ma:9.3f} {mh / mv:9.1f} {mh / ma:7.1f} "
            f"{np.median(ratio_len):11.3f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
