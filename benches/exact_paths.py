"""Exact check of many returned paths (issue 12): every method of ``ho.plan``
on seeded small random grids (random resolution and origin, Δ = 0, on and
around half-integers of the cell size, 2D and 3D — ``tests/exact.py``'s
``random_case``), each returned path checked in rational arithmetic: Δ-safety
of the float waypoints, ``min_clearance`` never above the exact minimum, the
end points. Prints the counts; exit status 1 if any violation was found.

Run: ``python benches/exact_paths.py --paths 100000 [--jobs 2] [--seed 0]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))


def _chunk(args: tuple[int, int, int]) -> dict:
    """Plan and check cases until ``want`` paths were returned (seeded per chunk)."""
    import hevc_otpa as ho
    from exact import ExactGrid, check_result, random_case

    seed, chunk, want = args
    rng = np.random.default_rng([seed, chunk])
    out = {"paths": 0, "cases": 0, "violating": 0, "outcomes": Counter(), "examples": []}
    while out["paths"] < want:
        case = random_case(rng)
        if case is None:
            continue
        grid, a, b, delta, method, options = case
        out["cases"] += 1
        try:
            res = ho.plan(grid, a, b, method=method, clearance=delta, **options)
        except ho.PlanningError as e:
            out["outcomes"][f"{method}: {type(e).__name__}"] += 1
            continue
        out["paths"] += 1
        out["outcomes"][f"{method}: path"] += 1
        problems = check_result(ExactGrid(grid), res, delta, a, b, grid)
        if problems:
            out["violating"] += 1
            if len(out["examples"]) < 20:
                out["examples"].append(
                    {
                        "method": method,
                        "clearance": delta,
                        "resolution": grid.resolution,
                        "origin": list(grid.origin),
                        "problems": problems[:3],
                    }
                )
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--paths", type=int, default=100_000)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="bench_out")
    a = ap.parse_args()
    from tqdm import tqdm

    per = 500
    chunks = [(a.seed, k, min(per, a.paths - k * per)) for k in range((a.paths + per - 1) // per)]
    tot = {"paths": 0, "cases": 0, "violating": 0, "outcomes": Counter(), "examples": []}
    t0 = time.perf_counter()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    with ProcessPoolExecutor(a.jobs) as ex:
        bar = tqdm(ex.map(_chunk, chunks), total=len(chunks), desc="paths", unit="500")
        for r in bar:
            for k in ("paths", "cases", "violating"):
                tot[k] += r[k]
            tot["outcomes"].update(r["outcomes"])
            tot["examples"] += r["examples"]
            bar.set_postfix(checked=tot["paths"], violating=tot["violating"])
            # running totals on disk, so that an interrupted run still reports
            (out / "exact_paths.json").write_text(
                json.dumps({**tot, "outcomes": dict(tot["outcomes"])})
            )
    tot["seconds"] = time.perf_counter() - t0
    print(
        f"{tot['paths']} paths checked exactly ({tot['cases']} cases), "
        f"{tot['violating']} violating, {tot['seconds']:.0f} s"
    )
    for k, v in sorted(tot["outcomes"].items()):
        print(f"  {k}: {v}")
    for e in tot["examples"]:
        print("  VIOLATION", e)
    tot["outcomes"] = dict(tot["outcomes"])
    (out / "exact_paths.json").write_text(json.dumps(tot, indent=2))
    return 1 if tot["violating"] else 0


if __name__ == "__main__":
    sys.exit(main())
