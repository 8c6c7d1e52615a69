"""Retiming speed (issue 11 item 3): ``ho.retime`` against the retimer of a reference commit.

The reference retimer is the reference commit's ``retiming.py``,
``trajectory.py`` and ``errors.py`` (``git show REF:python/hevc_otpa/...``)
copied into a temporary package and imported beside the current
``hevc_otpa``, so both run in the same process, on the same path objects,
with the same robot models, alternately (old, new, old, new, ...), after a
warm-up of each. Default reference: ``9802ac4`` (main before this work).

Workloads (seeded, reproducible):

- ``mbm``: the first ``--mbm`` MotionBenchMaker problems of each bundled
  scenario, joint path by ``ho.plan_joint`` (Δ = 0, seed 1) on the
  benchmark's Panda, smoothed by ``ho.smooth`` as in the pipeline (falling
  back to ``chord_length_path`` if smoothing fails) — as in
  ``benches/bench_jerk.py``;
- ``walks``: ``--walks`` Panda joint random walks (``Robot.random_walk(6,
  seed=k)``) through ``chord_length_path``;
- ``demo``: the demo's smoothed joint path (``plan_trajectory`` on the
  lab-bench scene, ready pose → (0.45, -0.10, 0.22), Δ = 2 cm).

Both retimers run with their defaults (URDF velocity and effort limits,
datasheet accelerations, the Panda's 7,500 rad/s³ jerk limit, 1 kHz). Per
path: the median over ``--repeats`` calls of each; the durations (new /
old); the new trajectory's peak ratios as the retimer reports them (between
the samples too) and an independent re-check of its samples: velocity and
acceleration from ``traj.qd``/``traj.qdd``, torque recomputed by
``pin.rnea`` sample by sample, jerk from third differences of positions
sampled at 20 kHz.

Run: ``PYTHONPATH=python .venv/bin/python benches/bench_retime_speed.py [--mbm 12] [--walks 20]``
"""

from __future__ import annotations

import argparse
import importlib
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
from retime_paths import demo_paths, mbm_paths, walk_paths

try:
    from tqdm import tqdm
except ImportError:  # pragma: no cover
    tqdm = None

REPO = Path(__file__).resolve().parents[1]
_FILES = ("errors.py", "trajectory.py", "retiming.py")


def load_reference(ref: str, tmp: Path):
    """The reference commit's retimer as the package ``hevc_otpa_ref``."""
    pkg = tmp / "hevc_otpa_ref"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    for f in _FILES:
        src = subprocess.run(
            ["git", "-C", str(REPO), "show", f"{ref}:python/hevc_otpa/{f}"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
        (pkg / f).write_text(src)
    sha = subprocess.run(
        ["git", "-C", str(REPO), "rev-parse", "--short", ref],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    sys.path.insert(0, str(tmp))
    return importlib.import_module("hevc_otpa_ref.retiming"), sha


def call(fn, robot, path):
    t0 = time.perf_counter()
    try:
        out = fn(robot, path)
    except Exception as e:  # both packages' RetimingError
        if type(e).__name__ != "RetimingError":
            raise
        return f"{getattr(e, 'constraint', '?')}: {str(e)[:120]}", time.perf_counter() - t0
    return out, time.perf_counter() - t0


def recheck(robot, traj) -> dict:
    """Independent ratios of the new trajectory's samples (and 20 kHz jerk)."""
    m = traj.limits
    v = np.abs(traj.qd).max(axis=0) / np.asarray(m["velocity"])
    a = np.abs(traj.qdd).max(axis=0) / np.asarray(m["acceleration"])
    data = robot.model.createData()
    tau = np.array(
        [
            pin.rnea(robot.model, data, q, qd, qdd)
            for q, qd, qdd in zip(traj.q, traj.qd, traj.qdd, strict=True)
        ]
    )
    t_ratio = np.abs(tau).max(axis=0) / np.asarray(m["torque"])
    out = {
        "v": float(v.max()),
        "a": float(a.max()),
        "tau": float(t_ratio.max()),
        "tau_diff": float(np.abs(tau - traj.tau).max()),
    }
    if m.get("jerk") is not None:
        t = np.linspace(0.0, traj.duration, int(traj.duration * 20_000.0) + 1)
        h = t[1] - t[0]
        q, _, _ = traj.sample(t)
        fd = np.abs(np.diff(q, 3, axis=0)).max(axis=0) / h**3
        out["j_fd"] = float((fd / np.asarray(m["jerk"])).max())
    return out


def measure(old, new, robot, path, repeats: int) -> dict:
    t_old, t_new = [], []
    r_old = r_new = None
    for _ in range(repeats):
        r_old, dt = call(old, robot, path)
        t_old.append(dt)
        r_new, dt = call(new, robot, path)
        t_new.append(dt)
    row = {"ms_old": 1e3 * np.median(t_old), "ms_new": 1e3 * np.median(t_new)}
    if isinstance(r_old, str):
        row["fail_old"] = r_old
    if isinstance(r_new, str):
        row["fail_new"] = r_new
    if isinstance(r_new, str) or isinstance(r_old, str):
        return row
    mo, mn = r_old.metrics, r_new.metrics
    row.update(
        dur_old=r_old.duration,
        dur_new=r_new.duration,
        dur_ratio=r_new.duration / r_old.duration,
        rounds_old=mo["tighten_iterations"],
        rounds_new=mn["tighten_iterations"],
        **{
            f"pk_{k}": mn[f"peak_{k}_ratio_max"] or 0.0
            for k in ("velocity", "acceleration", "torque", "jerk")
        },
        **{
            f"pk_old_{k}": mo[f"peak_{k}_ratio_max"] or 0.0
            for k in ("velocity", "acceleration", "torque", "jerk")
        },
        chk=recheck(robot, r_new),
    )
    return row


def pct(x, q):
    return float(np.percentile(np.asarray(x, dtype=float), q))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ref", default="9802ac4", help="git commit of the reference retimer")
    ap.add_argument("--mbm", type=int, default=12, help="problems per MotionBenchMaker scenario")
    ap.add_argument("--walks", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=3, help="calls of each retimer per path")
    ap.add_argument("--no-demo", action="store_true")
    args = ap.parse_args()

    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        ref_mod, sha = load_reference(args.ref, Path(tmp))
        new_mod = importlib.import_module("hevc_otpa.retiming")
        assert Path(ref_mod.__file__).parent != Path(new_mod.__file__).parent
        old, new = ref_mod.retime, new_mod.retime

        workloads = []
        if args.mbm > 0:
            workloads.append(("mbm", *mbm_paths(args.mbm)))
        if args.walks > 0:
            workloads.append(("walks", *walk_paths(args.walks)))
        if not args.no_demo:
            workloads.append(("demo", *demo_paths()))

        rows: dict[str, list] = {}
        for name, robot, paths in workloads:
            call(old, robot, paths[0][1])  # warm-up (imports, caches)
            call(new, robot, paths[0][1])
            it = paths if tqdm is None else tqdm(paths, desc=name, leave=False)
            rows[name] = [
                (pname, measure(old, new, robot, path, args.repeats)) for pname, path in it
            ]

    print(
        f"\n{platform.node()} · Python {platform.python_version()} · "
        f"{time.strftime('%Y-%m-%d %H:%M')} · reference {sha} · new = {new_mod.__file__}"
    )
    print(f"load average at the end: {' '.join(f'{x:.1f}' for x in __import__('os').getloadavg())}")
    print(
        "\n| workload | paths | failed old / new | retime ms old: median / p95 "
        "| new: median / p95 | speed-up (old / new): of medians / median per path / min "
        "| duration new / old: median / max | tightening rounds old / new (mean) |"
    )
    print("|---|---|---|---|---|---|---|---|")
    allrows = []
    for name, rs in rows.items():
        ok = [r for _, r in rs if "dur_ratio" in r]
        allrows += [r for _, r in rs]
        fo = sum("fail_old" in r for _, r in rs)
        fn = sum("fail_new" in r for _, r in rs)
        to = [r["ms_old"] for _, r in rs]
        tn = [r["ms_new"] for _, r in rs]
        sp = [r["ms_old"] / r["ms_new"] for _, r in rs]
        dr = [r["dur_ratio"] for r in ok] or [float("nan")]
        print(
            f"| {name} | {len(rs)} | {fo} / {fn} "
            f"| {np.median(to):.1f} / {pct(to, 95):.1f} | {np.median(tn):.1f} / {pct(tn, 95):.1f} "
            f"| **{np.median(to) / np.median(tn):.1f}×** / {np.median(sp):.1f}× / {min(sp):.1f}× "
            f"| {np.median(dr):.6f} / {max(dr):.6f} "
            f"| {np.mean([r['rounds_old'] for r in ok]):.2f} / "
            f"{np.mean([r['rounds_new'] for r in ok]):.2f} |"
        )
    to = [r["ms_old"] for r in allrows]
    tn = [r["ms_new"] for r in allrows]
    print(
        f"| **all** | {len(allrows)} | {sum('fail_old' in r for r in allrows)} / "
        f"{sum('fail_new' in r for r in allrows)} | {np.median(to):.1f} / {pct(to, 95):.1f} "
        f"| {np.median(tn):.1f} / {pct(tn, 95):.1f} | **{np.median(to) / np.median(tn):.1f}×** / "
        f"{np.median([a / b for a, b in zip(to, tn, strict=True)]):.1f}× / "
        f"{min(a / b for a, b in zip(to, tn, strict=True)):.1f}× | | |"
    )

    print(
        "\nPeak ratios of the new trajectories (max over paths): as reported by the retimer "
        "(between samples too) / independent re-check of the samples (τ by pin.rnea per "
        "sample; jerk by 20 kHz third differences of positions). Old retimer's reported "
        "peaks in brackets.\n"
    )
    print(
        "| workload | velocity | acceleration | torque | jerk "
        "| max abs τ(new) − τ(pin.rnea loop) N·m |"
    )
    print("|---|---|---|---|---|---|")
    for name, rs in rows.items():
        ok = [r for _, r in rs if "dur_ratio" in r]
        if not ok:
            continue

        def mx(key, ok=ok):
            return max(r[key] for r in ok)

        def cx(key, ok=ok):
            return max(r["chk"].get(key, 0.0) for r in ok)

        print(
            f"| {name} | {mx('pk_velocity'):.4f} / {cx('v'):.4f} [{mx('pk_old_velocity'):.4f}] "
            f"| {mx('pk_acceleration'):.4f} / {cx('a'):.4f} [{mx('pk_old_acceleration'):.4f}] "
            f"| {mx('pk_torque'):.4f} / {cx('tau'):.4f} [{mx('pk_old_torque'):.4f}] "
            f"| {mx('pk_jerk'):.4f} / {cx('j_fd'):.4f} [{mx('pk_old_jerk'):.4f}] "
            f"| {cx('tau_diff'):.1e} |"
        )
    for name, rs in rows.items():
        for p, r in rs:
            for k in ("fail_old", "fail_new"):
                if k in r:
                    print(f"  {name} {p} {k.removeprefix('fail_')} retimer failed: {r[k]}")
    dd = [r for r in allrows if "dur_ratio" in r]
    longer = [r for r in dd if r["dur_ratio"] > 1.0]
    print(
        f"\n{len(dd)} paths timed by both: duration new/old median "
        f"{np.median([r['dur_ratio'] for r in dd]):.6f}, max {max(r['dur_ratio'] for r in dd):.6f}"
        f" ({len(longer)} longer than the reference, none by more than 0.5 %: "
        f"{all(r['dur_ratio'] <= 1.005 for r in dd)})"
    )
    print(f"total {time.perf_counter() - t_start:.0f} s")


if __name__ == "__main__":
    main()
