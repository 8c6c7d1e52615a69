"""Success rate under moving-disc perturbations (paper Table 3), every planner on
the same seeded episodes, the same executor and the same limits.

Run:  .venv/bin/python benches/success_rate.py --quick
      .venv/bin/python benches/success_rate.py --trials 200 --out bench_out/success_rate

For each density (sparse / moderate / dense) and planner, N seeded episodes of
the :mod:`hevc_otpa.sim` workload (trial i uses scenario seed (seed, i) for every
planner). Prints a table (success rate, collisions, timeouts, mean replans,
median planning time per planner call, mean time to goal), writes
``success_rate.json`` and ``success_rate.png`` (bars) to ``--out``. Planners not
available in this build are reported as missing. ``--jobs 2`` runs the
(planner, density) cells in parallel processes.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import hevc_otpa.sim as sim

PLANNERS = ("hevc", "astar", "theta*", "rrt*", "hybrid-astar")
DENSITIES = ("sparse", "moderate", "dense")
PAPER = {"hevc": 96.8, "astar": 82.4, "theta*": 85.1, "rrt*": 87.9, "hybrid-astar": 91.6}


def run_cell(args):
    method, density, trials, seed, progress = args
    t0 = time.perf_counter()
    r = sim.success_rate(
        method, density, trials=trials, seed=seed, progress=progress, keep_episodes=False
    )
    out = r.summary()
    out["wall_s"] = time.perf_counter() - t0
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="20 trials per cell")
    ap.add_argument("--planners", default=",".join(PLANNERS))
    ap.add_argument("--densities", default=",".join(DENSITIES))
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", default="bench_out/success_rate")
    a = ap.parse_args(argv)
    trials = 20 if a.quick else a.trials
    planners = a.planners.split(",")
    densities = a.densities.split(",")
    missing = [m for m in planners if not sim.planner_available(m)]
    run = [m for m in planners if m not in missing]
    cells = [(m, d, trials, a.seed, a.jobs == 1) for d in densities for m in run]
    from tqdm.auto import tqdm

    results = []
    if a.jobs > 1:
        with ProcessPoolExecutor(a.jobs) as ex:
            for r in tqdm(ex.map(run_cell, cells), total=len(cells), desc="cells"):
                results.append(r)
    else:
        for c in tqdm(cells, desc="cells"):
            results.append(run_cell(c))
    table = {(r["method"], r["density"]): r for r in results}
    print(f"\nsuccess rate under perturbations, {trials} episodes per cell, seed {a.seed}")
    head = (
        f"{'density':9s} {'planner':13s} {'rate':>6s} {'coll':>5s} {'tout':>5s} "
        f"{'replans':>8s} {'plan ms':>8s} {'t_goal s':>8s} {'min clr':>8s}"
    )
    print(head)
    print("-" * len(head))
    for d in densities:
        for m in planners:
            if m in missing:
                print(f"{d:9s} {m:13s} {'missing (not available in this build)':>40s}")
                continue
            r = table[(m, d)]
            print(
                f"{d:9s} {m:13s} {100 * r['rate']:5.1f}% {r['collisions']:5d} {r['timeouts']:5d} "
                f"{r['mean_replans']:8.2f} {1e3 * r['median_planning_time']:8.3f} "
                f"{r['mean_time_to_goal']:8.2f} {r['min_clearance']:+8.3f}"
            )
    print("\noverall (all densities):")
    for m in run:
        rs = [table[(m, d)] for d in densities]
        ok = sum(r["rate"] * r["trials"] for r in rs)
        n = sum(r["trials"] for r in rs)
        print(f"  {m:13s} {100 * ok / n:5.1f}%   (paper: {PAPER.get(m, float('nan'))}%)")
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    doc = {
        "trials": trials,
        "seed": a.seed,
        "missing": missing,
        "workload": (sim.__doc__ or "").split("The workload", 1)[-1].strip(),
        "results": results,
        "paper_overall_percent": PAPER,
    }
    (out / "success_rate.json").write_text(json.dumps(doc, indent=1, default=float))
    _plot(table, planners, densities, missing, out / "success_rate.png", trials)
    print(f"wrote {out / 'success_rate.json'} and {out / 'success_rate.png'}")
    return 0


def _plot(table, planners, densities, missing, path, trials):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    run = [m for m in planners if m not in missing]
    fig, ax = plt.subplots(figsize=(7.5, 3.8))
    w = 0.8 / max(1, len(run))
    x = np.arange(len(densities))
    for k, m in enumerate(run):
        rates = [100 * table[(m, d)]["rate"] for d in densities]
        coll = [100 * table[(m, d)]["collisions"] / trials for d in densities]
        ax.bar(x + k * w, rates, w, label=m)
        ax.bar(x + k * w, coll, w, bottom=0, color="k", alpha=0.35)
    ax.set_xticks(x + w * (len(run) - 1) / 2, densities)
    ax.set_ylabel("success rate (%)  [dark: collisions]")
    ax.set_ylim(0, 105)
    ttl = f"success under moving discs, {trials} episodes per bar"
    if missing:
        ttl += f" (missing: {', '.join(missing)})"
    ax.set_title(ttl, fontsize=9)
    ax.legend(fontsize=8, ncol=len(run), loc="lower center")
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
