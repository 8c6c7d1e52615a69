"""Smoothing stage speed (issue 11, item 3): the current ``hevc_otpa.smooth``
against the implementation it replaced, in the same process on the same inputs.

The old implementation is ``python/hevc_otpa/smoothing.py`` as of ``--old-ref``
(default f4f5bf6, the last commit before the QP and the curve certificate moved
into the core), read with ``git show`` and imported as a module of the installed
package, so both run on the same collision core and the same joint paths.

Inputs (seeded):

- MotionBenchMaker (Panda, the benchmark robot): ``--per-scenario`` problems of
  each bundled scenario (indices 1, 1 + k, 1 + 2k, …), joint path by
  ``ho.plan_joint(..., clearance=0, seed=1)``, smoothed at Δ = 0;
- the lab-bench scene (``ho.Robot.panda()``): ``--bench-tasks`` random joint
  tasks, start and goal uniform in the joint limits with 3 cm clearance
  (``numpy.random.default_rng(--seed)``), joint path by ``ho.plan_joint`` at
  Δ = 2 cm, smoothed at Δ = 2 cm.

Each input is smoothed ``--repeat`` times by each implementation, old and new
interleaved (the order alternates per input); a row's time is the median of its
repeats. Reported per workload: median and p95 time (ms) old / new and the
ratio, the status counts, the path quality of the results (∫‖θ''‖² ds, the
curve's joint-space length, the minimum clearance at 1000 samples of the curve
by the core's exact check — the certificate holds for every point, the samples
only compare the two), and whether the new result is bit-identical across
repeats (same inputs → same path).

Run: ``/work/main/.venv/bin/python benches/bench_smoothing.py [--per-scenario 10]
[--bench-tasks 20] [--repeat 3] [--out bench_out/smoothing.json]``
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
from tqdm import tqdm

import hevc_otpa as ho
from hevc_otpa import motionbenchmaker as mbm
from hevc_otpa import smoothing as new_smoothing

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "examples" / "scenes" / "lab_bench.yaml"
BENCH_DELTA = 0.02
BENCH_CLEAR = 0.03


def load_old(ref: str):
    """smoothing.py at ``ref`` as the module ``hevc_otpa._smoothing_old``."""
    src = subprocess.run(
        ["git", "-C", str(ROOT), "show", f"{ref}:python/hevc_otpa/smoothing.py"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    tmp = Path(tempfile.mkdtemp()) / "smoothing_old.py"
    tmp.write_text(src)
    name = "hevc_otpa._smoothing_old"
    spec = importlib.util.spec_from_file_location(name, tmp)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def mbm_inputs(per_scenario: int):
    robot = mbm.robot()
    out = []
    for sc in mbm.SCENARIOS:
        n = len(mbm._index(sc))
        step = max(1, n // per_scenario)
        for idx in range(1, 1 + step * per_scenario, step):
            p = mbm.problem(sc, idx)
            q0, q1 = p.request.start_q(robot), p.request.goal_q(robot)
            try:
                jp = ho.plan_joint(robot, p.scene, q0, q1, 0.0, seed=1, timeout=5.0)
            except ho.PlanningError:
                continue
            out.append((f"{sc}/{idx:04d}", robot, p.scene, jp, 0.0))
    return out


def bench_inputs(n_tasks: int, seed: int):
    robot = ho.Robot.panda()
    scene = ho.Scene.load(SCENE)
    rng = np.random.default_rng(seed)
    lo, hi = np.asarray(robot.lower), np.asarray(robot.upper)

    def clear_q():
        while True:
            q = rng.uniform(lo, hi)
            if robot.is_safe(q, scene, BENCH_CLEAR):
                return q

    out = []
    k = 0
    while len(out) < n_tasks and k < 5 * n_tasks:
        k += 1
        q0, q1 = clear_q(), clear_q()
        try:
            jp = ho.plan_joint(robot, scene, q0, q1, BENCH_DELTA, seed=k, timeout=5.0)
        except ho.PlanningError:
            continue
        out.append((f"bench/{k:02d}", robot, scene, jp, BENCH_DELTA))
    return out


def quality(robot, world, path) -> dict:
    s = np.linspace(0.0, float(path.path_interval[1]), 1000)
    Q = np.ascontiguousarray(path(s))
    length = float(np.linalg.norm(np.diff(Q, axis=0), axis=1).sum())
    cl, _ = robot.collision_env(world).min_clearance_over(Q, 10.0)
    energy = path.energy() if hasattr(path, "energy") else math.nan
    return {"energy": energy, "length": length, "min_clearance": float(cl)}


def run_one(mod, robot, world, jp, delta):
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        path, info = mod.smooth(robot, jp, world, delta)
    return time.perf_counter() - t0, path, info


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-scenario", type=int, default=10)
    ap.add_argument("--bench-tasks", type=int, default=20)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--old-ref", default="f4f5bf6")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()

    old = load_old(args.old_ref)
    inputs = [("MotionBenchMaker (Δ = 0)", mbm_inputs(args.per_scenario))]
    inputs.append((f"lab bench, random joint tasks (Δ = {BENCH_DELTA} m)", []))
    inputs[1] = (inputs[1][0], bench_inputs(args.bench_tasks, args.seed))
    rows = []
    total = sum(len(v) for _, v in inputs)
    bar = tqdm(total=total, desc="smooth old/new", unit="path")
    for wl, items in inputs:
        for k, (name, robot, world, jp, delta) in enumerate(items):
            t = {"old": [], "new": []}
            res = {}
            controls = []
            for r in range(args.repeat):
                order = ("old", "new") if (k + r) % 2 == 0 else ("new", "old")
                for which in order:
                    mod = old if which == "old" else new_smoothing
                    dt, path, info = run_one(mod, robot, world, jp, delta)
                    t[which].append(dt)
                    res[which] = (path, info)
                    if which == "new":
                        controls.append(
                            np.array(getattr(path, "control", getattr(path, "q", None)))
                        )
            row = {"workload": wl, "name": name, "waypoints": len(jp.q)}
            for which in ("old", "new"):
                path, info = res[which]
                row[which] = {
                    "time": float(np.median(t[which])),
                    "status": info.status,
                    "qps": info.iterations,
                    **quality(robot, world, path),
                }
            row["deterministic"] = all(np.array_equal(controls[0], c) for c in controls[1:])
            rows.append(row)
            bar.update(1)
            bar.set_postfix(
                old=f"{1e3 * row['old']['time']:.0f}ms", new=f"{1e3 * row['new']['time']:.0f}ms"
            )
    bar.close()

    def pct(v, p):
        return float(np.percentile(v, p)) if len(v) else math.nan

    print()
    print(f"smoothing, old = smoothing.py@{args.old_ref}, new = this tree; ms, median of "
          f"{args.repeat} runs per path; {ho._core.num_threads()} threads")  # fmt: skip
    print()
    print(
        "| workload | paths | old median | new median | ratio | old p95 | new p95 | p95 ratio "
        "| QPs old / new | status new (old) | deterministic |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---|")
    for wl, _ in inputs:
        rs = [r for r in rows if r["workload"] == wl]
        to = np.array([r["old"]["time"] for r in rs]) * 1e3
        tn = np.array([r["new"]["time"] for r in rs]) * 1e3
        st = {}
        for r in rs:
            st.setdefault(r["new"]["status"], [0, 0])[0] += 1
            st.setdefault(r["old"]["status"], [0, 0])[1] += 1
        sts = ", ".join(f"{k} {a} ({b})" for k, (a, b) in sorted(st.items()))
        qo = np.mean([r["old"]["qps"] for r in rs])
        qn = np.mean([r["new"]["qps"] for r in rs])
        det = sum(r["deterministic"] for r in rs)
        print(
            f"| {wl} | {len(rs)} | {np.median(to):.1f} | {np.median(tn):.1f} "
            f"| {np.median(to) / np.median(tn):.1f}× | {pct(to, 95):.1f} | {pct(tn, 95):.1f} "
            f"| {pct(to, 95) / pct(tn, 95):.1f}× | {qo:.1f} / {qn:.1f} | {sts} | {det}/{len(rs)} |"
        )
    print()
    print(
        "| workload | ∫‖θ''‖² old | new | length (rad) old | new | min clearance (mm) old | new "
        "| worst new − old clearance (mm) |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for wl, _ in inputs:
        rs = [r for r in rows if r["workload"] == wl]

        def med(which, key, rs=rs):
            return float(np.nanmedian([r[which][key] for r in rs]))

        worst = min(r["new"]["min_clearance"] - r["old"]["min_clearance"] for r in rs)
        mn = min(r["new"]["min_clearance"] for r in rs)
        mo = min(r["old"]["min_clearance"] for r in rs)
        print(
            f"| {wl} | {med('old', 'energy'):.2f} | {med('new', 'energy'):.2f} "
            f"| {med('old', 'length'):.3f} | {med('new', 'length'):.3f} "
            f"| {1e3 * mo:.1f} (median {1e3 * med('old', 'min_clearance'):.1f}) "
            f"| {1e3 * mn:.1f} (median {1e3 * med('new', 'min_clearance'):.1f}) "
            f"| {1e3 * worst:+.1f} |"
        )
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(rows, indent=1))
        print(f"\nrows: {args.out}")


if __name__ == "__main__":
    main()
