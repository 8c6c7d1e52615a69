"""Jerk limits (issue 11 item 4): cost in duration against TOPP-RA without them.

Each path is retimed twice by ``hevc_otpa.retime`` with the default limits
(URDF velocity and effort, Franka datasheet accelerations, 1 kHz output):
``jerk_limit=None`` (TOPP-RA's constant-acceleration output, the reference)
and the default ``jerk_limit="auto"`` (7500 rad/s³ per joint for the Panda).

Workloads (seeded, reproducible):

- ``demo``: the demo's smoothed joint path (``plan_trajectory`` on the
  built-in lab-bench scene, ready pose → (0.45, -0.10, 0.22), Δ = 2 cm);
- ``walks``: ``--walks`` Panda joint random walks (``Robot.random_walk(6,
  seed=k)``, k = 0..walks-1) through ``chord_length_path``;
- ``mbm``: ``--mbm`` MotionBenchMaker problems per bundled scenario (the
  first ones), joint path by ``ho.plan_joint`` (RRT-Connect in the core,
  Δ = 0, seed 1) on the benchmark's Panda, smoothed by ``ho.smooth`` as in
  the pipeline (falling back to ``chord_length_path`` if smoothing fails).

Reported per workload: the duration ratio (jerk-limited / TOPP-RA)
median / p95 / max; the peak jerk ratio |q⃛| / limit at the 1 kHz samples
(analytic ``traj.qddd``), between the samples (the retimer's bound,
``metrics["peak_jerk_ratio_max"]``) and by an independent reference (third
differences of the positions sampled at 20 kHz); TOPP-RA's own jerk at its
1 kHz samples (differences of its accelerations); the filter window; and
the retime wall time of both (median, ms, one call each after a warm-up).

Run: ``PYTHONPATH=python .venv/bin/python benches/bench_jerk.py [--walks 20] [--mbm 5]``
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np
from retime_paths import demo_paths, mbm_paths, walk_paths

import hevc_otpa as ho
from hevc_otpa.retiming import retime

try:
    from tqdm import tqdm
except ImportError:  # pragma: no cover
    tqdm = None


def fd_jerk_ratio(traj, limit: np.ndarray, rate: float = 20_000.0) -> float:
    t = np.linspace(0.0, traj.duration, int(traj.duration * rate) + 1)
    h = t[1] - t[0]
    q, _, _ = traj.sample(t)
    return float((np.abs(np.diff(q, 3, axis=0)).max(axis=0) / h**3 / limit).max())


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def measure(robot, path) -> dict:
    free, t_free = timed(lambda: retime(robot, path, jerk_limit=None))
    try:
        jl, t_jl = timed(lambda: retime(robot, path))
    except ho.RetimingError as e:
        return {"failed": f"{e.constraint}: {e}"}
    lim = np.asarray(jl.limits["jerk"])
    return {
        "ratio": jl.duration / free.duration,
        "duration": jl.duration,
        "duration_free": free.duration,
        "jerk_samples": float((np.abs(jl.qddd) / lim).max()),
        "jerk_between": float(jl.metrics["peak_jerk_ratio_max"]),
        "jerk_fd": fd_jerk_ratio(jl, lim),
        "toppra_jerk": float((np.abs(free.jerk) / lim).max()),
        "window_ms": 1e3 * jl.metrics["jerk_window_s"],
        "ms": 1e3 * t_jl,
        "ms_free": 1e3 * t_free,
        "vel": jl.metrics["peak_velocity_ratio_max"],
        "acc": jl.metrics["peak_acceleration_ratio_max"],
        "tau": jl.metrics["peak_torque_ratio_max"],
    }


def pct(x, q):
    return float(np.percentile(np.asarray(x), q))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--walks", type=int, default=20)
    ap.add_argument("--mbm", type=int, default=5, help="problems per MotionBenchMaker scenario")
    ap.add_argument("--no-demo", action="store_true")
    args = ap.parse_args()

    t_start = time.perf_counter()
    workloads = []
    if not args.no_demo:
        workloads.append(("demo", *demo_paths()))
    workloads.append(("walks", *walk_paths(args.walks)))
    if args.mbm > 0:
        workloads.append(("mbm", *mbm_paths(args.mbm)))

    rows = {}
    for name, robot, paths in workloads:
        retime(robot, paths[0][1])  # warm-up (imports, caches)
        it = paths if tqdm is None else tqdm(paths, desc=name, leave=False)
        rows[name] = [(pname, measure(robot, path)) for pname, path in it]

    print(f"\n{platform.node()} · {platform.python_version()} · {time.strftime('%Y-%m-%d %H:%M')}")
    print(
        "\n| workload | paths | failed | duration ratio median / p95 / max "
        "| peak jerk ratio: samples / between (bound) / 20 kHz FD | TOPP-RA jerk ratio (1 kHz) "
        "median / max | window ms median | v / a / τ ratio max "
        "| retime ms: jerk / TOPP-RA (median) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for name, rs in rows.items():
        ok = [r for _, r in rs if "failed" not in r]
        bad = [(p, r["failed"]) for p, r in rs if "failed" in r]
        if not ok:
            print(f"| {name} | {len(rs)} | {len(bad)} | – | – | – | – | – | – |")
            continue
        ratio = [r["ratio"] for r in ok]

        def mx(k, ok=ok):
            return max(r[k] for r in ok)

        print(
            f"| {name} | {len(rs)} | {len(bad)} "
            f"| {np.median(ratio):.4f} / {pct(ratio, 95):.4f} / {max(ratio):.4f} "
            f"| {mx('jerk_samples'):.4f} / {mx('jerk_between'):.4f} / {mx('jerk_fd'):.4f} "
            f"| {np.median([r['toppra_jerk'] for r in ok]):.2f} / {mx('toppra_jerk'):.2f} "
            f"| {np.median([r['window_ms'] for r in ok]):.2f} "
            f"| {mx('vel'):.4f} / {mx('acc'):.4f} / {mx('tau'):.4f} "
            f"| {np.median([r['ms'] for r in ok]):.0f} "
            f"/ {np.median([r['ms_free'] for r in ok]):.0f} |"
        )
        for p, why in bad:
            print(f"  failed {p}: {why[:160]}")
    dd = [r for _, rs in rows.items() for _, r in rs if "failed" not in r]
    if dd:
        allr = [r["ratio"] for r in dd]
        print(
            f"\nall {len(dd)} paths: duration ratio median {np.median(allr):.4f}, "
            f"p95 {pct(allr, 95):.4f}, max {max(allr):.4f}; demo durations "
            + ", ".join(
                f"{r['duration_free']:.4f} s → {r['duration']:.4f} s"
                for _, r in rows.get("demo", [])
                if "failed" not in r
            )
        )
    print(f"total {time.perf_counter() - t_start:.0f} s")


if __name__ == "__main__":
    main()
