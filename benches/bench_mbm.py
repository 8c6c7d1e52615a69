"""MotionBenchMaker: ours against the baseline a Python user would build today.

Every bundled problem (Panda, ``table_pick_panda``, ``bookshelf_small_panda``,
``box_panda``; 100 each) is planned in the same process by

- ``ours``: ``ho.plan_trajectory`` (Rust RRT-Connect with certified edges and
  shortcutting, smoothing, retiming, certification),
- ``ompl``: the same pipeline with OMPL's RRT-Connect + simplifier on our
  certified checker (``--ompl``, off by default: slow),
- ``coal+toppra``: ``benches/mbm_baseline.py`` — OMPL RRT-Connect, coal
  validity on the URDF meshes, MoveIt's default motion resolution, OMPL's
  simplifier, TOPP-RA (Δ = 0 only),

and every returned trajectory is checked the same way (exact clearance on
the meshes at 100 Hz, ends at rest, limits at the samples).

Run: ``python benches/bench_mbm.py [--per-scenario N] [--clearance 0.005]
[--ompl] [--no-baseline] [--out bench_out/mbm]``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import mbm_baseline  # noqa: E402

import hevc_otpa as ho  # noqa: E402


def coal_toppra(robot, scene, q0, qg, *, clearance: float, seed: int) -> dict:
    """The baseline as a ``motionbenchmaker`` method (Δ = 0 only)."""
    if clearance > 0:
        return {"ok": False, "error": "baseline checks collisions only (Δ = 0)", "stages": {}}
    return mbm_baseline.plan(robot, scene, q0, qg, seed=seed, timeout=ARGS.timeout)


def main() -> int:
    global ARGS
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--per-scenario", type=int, default=None, help="first N problems of each")
    p.add_argument("--scenarios", nargs="*", default=None)
    p.add_argument("--clearance", type=float, default=0.0, help="Δ, m")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--timeout", type=float, default=5.0, help="planning budget per problem, s")
    p.add_argument("--ompl", action="store_true", help="also OMPL on our checker")
    p.add_argument("--no-baseline", action="store_true", help="skip coal+toppra")
    p.add_argument("--out", default="bench_out/mbm")
    ARGS = p.parse_args()
    out = Path(ARGS.out)
    out.mkdir(parents=True, exist_ok=True)
    extra = {} if ARGS.no_baseline or ARGS.clearance > 0 else {"coal+toppra": coal_toppra}
    t0 = time.perf_counter()
    rows = ho.bench.motionbenchmaker(
        ARGS.scenarios,
        ARGS.per_scenario,
        clearance=ARGS.clearance,
        seed=ARGS.seed,
        methods=("ours", "ompl") if ARGS.ompl else ("ours",),
        extra_methods=extra,
        timeout=ARGS.timeout,
    )
    stem = f"mbm_d{ARGS.clearance * 1e3:g}mm"
    text = ho.bench.mbm_report(rows, out, stem)
    head = (
        f"## MotionBenchMaker, Δ = {ARGS.clearance * 1e3:g} mm "
        f"({time.perf_counter() - t0:.0f} s, {os.cpu_count()} CPUs, seed {ARGS.seed})\n\n"
    )
    (out / f"{stem}.md").write_text(head + text + "\n")
    (out / f"{stem}_args.json").write_text(json.dumps(vars(ARGS)))
    print(head + text)
    return 0


ARGS: argparse.Namespace

if __name__ == "__main__":
    raise SystemExit(main())
