"""IK benchmark: hevc_otpa's solver vs. Pinocchio's textbook CLIK example.

Workload (seeded, reproducible): ``--n`` joint configurations drawn uniformly
within the URDF limits with ``numpy.random.default_rng(--seed)``; each target
is the forward-kinematics pose (4×4) of the end-effector frame (Panda:
``panda_hand_tcp``, UR5: ``tool0``), computed with a separate Pinocchio
``Data``. Every solver starts from the robot's ready pose (Panda: SRDF
``[0, -π/4, 0, -3π/4, 0, π/2, π/4]``; UR5: home ``[0, -π/2, π/2, -π/2, -π/2, 0]``).

A result counts as a success iff, checked independently by FK on a fresh
``Data``: position error < 1e-4 m, rotation angle < 1e-3 rad, and
``lower <= q <= upper`` for every joint.

Baseline (clearly labelled "CLIK (pinocchio example)"): the loop of
stack-of-tasks/pinocchio ``examples/inverse-kinematics.py``, re-implemented
faithfully for a frame instead of a joint: error ``log6(oMf⁻¹ · oMdes)`` in the
local frame, ``J = −Jlog6(iMd⁻¹) · J_local``, ``v = −Jᵀ (J Jᵀ + 1e-12 I)⁻¹ err``,
``q ← integrate(q, 0.1 v)``, stop at ‖err‖ < 1e-4 or 1000 iterations, no
joint limits. Times are wall-clock (``time.perf_counter``) per call, in the
same process, after a short warm-up.

Run: ``/work/main/.venv/bin/python benches/bench_ik.py [--n 1000] [--robot panda|ur5|all]``
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time

import numpy as np
import pinocchio as pin
from numpy.linalg import norm, solve
from tqdm import tqdm

from hevc_otpa.ik import IKConfig, solve_ik
from hevc_otpa.robot import Robot

TOL_POS = 1e-4  # m
TOL_ROT = 1e-3  # rad


def make_targets(robot: Robot, n: int, seed: int) -> list[np.ndarray]:
    """``n`` reachable (4, 4) ee poses: FK of configurations uniform within the limits."""
    rng = np.random.default_rng(seed)
    data = robot.model.createData()
    out = []
    for _ in range(n):
        q = rng.uniform(robot.lower, robot.upper)
        pin.framesForwardKinematics(robot.model, data, q)
        out.append(data.oMf[robot.ee_frame_id].homogeneous.copy())
    return out


def check(robot: Robot, data: pin.Data, q: np.ndarray, T: np.ndarray) -> bool:
    """Independent success test: FK on ``data`` (not the solver's), tolerances, limits."""
    if q.shape != (robot.nq,) or not np.all(np.isfinite(q)):
        return False
    pin.framesForwardKinematics(robot.model, data, q)
    M = data.oMf[robot.ee_frame_id]
    pos = norm(M.translation - T[:3, 3])
    rot = norm(pin.log3(M.rotation.T @ T[:3, :3]))
    inside = bool(np.all(q >= robot.lower) and np.all(q <= robot.upper))
    return bool(pos < TOL_POS and rot < TOL_ROT and inside)


def clik_pinocchio_example(
    model: pin.Model, data: pin.Data, frame_id: int, oMdes: pin.SE3, q0: np.ndarray
) -> tuple[np.ndarray, bool, int]:
    """BASELINE: Pinocchio's ``examples/inverse-kinematics.py`` loop (frame version).

    Returns (q, converged by the example's own criterion, iterations).
    """
    q = q0.copy()
    eps = 1e-4
    IT_MAX = 1000
    DT = 1e-1
    damp = 1e-12
    i = 0
    while True:
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacement(model, data, frame_id)
        iMd = data.oMf[frame_id].actInv(oMdes)
        err = pin.log(iMd).vector  # in the frame
        if norm(err) < eps:
            success = True
            break
        if i >= IT_MAX:
            success = False
            break
        J = pin.computeFrameJacobian(model, data, q, frame_id)  # in the frame
        J = -np.dot(pin.Jlog6(iMd.inverse()), J)
        v = -J.T.dot(solve(J.dot(J.T) + damp * np.eye(6), err))
        q = pin.integrate(model, q, v * DT)
        i += 1
    return q, success, i


def run_ours(robot: Robot, targets: list[np.ndarray], cfg: IKConfig, desc: str) -> dict:
    data = robot.model.createData()
    seed = np.array(robot.ready)
    for T in make_targets(robot, 10, 12345):  # warm-up (caches, allocator)
        solve_ik(robot, T, seed, cfg)
    times, cpu, ok, its, restarts, reasons = [], [], [], [], [], {}
    for T in tqdm(targets, desc=desc, file=sys.stderr, leave=False):
        c0 = time.thread_time()
        t0 = time.perf_counter()
        res = solve_ik(robot, T, seed, cfg)
        times.append(time.perf_counter() - t0)
        cpu.append(time.thread_time() - c0)
        good = check(robot, data, res.q, T)
        if good != res.success:
            reasons["MISMATCH(success flag vs independent check)"] = (
                reasons.get("MISMATCH(success flag vs independent check)", 0) + 1
            )
        ok.append(good)
        its.append(res.iterations)
        restarts.append(res.restarts)
        reasons[res.reason] = reasons.get(res.reason, 0) + 1
    return summarize(times, cpu, ok, its, extra={"restarts": restarts, "reasons": reasons})


def run_baseline(robot: Robot, targets: list[np.ndarray], desc: str) -> dict:
    model = robot.model
    data = model.createData()
    check_data = model.createData()
    seed = np.array(robot.ready)
    fid = robot.ee_frame_id
    for T in make_targets(robot, 3, 12345):
        clik_pinocchio_example(model, data, fid, pin.SE3(T), seed)
    times, cpu, ok, its, conv = [], [], [], [], []
    for T in tqdm(targets, desc=desc, file=sys.stderr, leave=False):
        oMdes = pin.SE3(T)
        c0 = time.thread_time()
        t0 = time.perf_counter()
        q, converged, n_it = clik_pinocchio_example(model, data, fid, oMdes, seed)
        times.append(time.perf_counter() - t0)
        cpu.append(time.thread_time() - c0)
        ok.append(check(robot, check_data, q, T))
        its.append(n_it)
        conv.append(converged)
    return summarize(times, cpu, ok, its, extra={"converged_ignoring_limits": float(np.mean(conv))})


def summarize(
    times: list[float], cpu: list[float], ok: list[bool], its: list[int], extra: dict
) -> dict:
    t = np.asarray(times) * 1e3
    c = np.asarray(cpu) * 1e3
    return {
        "success": float(np.mean(ok)),
        "median_ms": float(np.median(t)),
        "p95_ms": float(np.percentile(t, 95)),
        "max_ms": float(t.max()),
        "cpu_median_ms": float(np.median(c)),
        "cpu_p95_ms": float(np.percentile(c, 95)),
        "mean_iter": float(np.mean(its)),
        "p95_iter": float(np.percentile(its, 95)),
        **extra,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=1000, help="targets per robot (default 1000)")
    ap.add_argument("--robot", choices=("panda", "ur5", "all"), default="all")
    ap.add_argument("--seed", type=int, default=0, help="target-generation seed (default 0)")
    ap.add_argument("--no-baseline", action="store_true", help="skip the CLIK baseline")
    args = ap.parse_args(argv)

    names = ["panda", "ur5"] if args.robot == "all" else [args.robot]
    cfg = IKConfig()
    rows = []
    for name in names:
        robot = Robot.from_example_robot_data(name, load_geometry=False)
        targets = make_targets(robot, args.n, args.seed)
        ours = run_ours(robot, targets, cfg, f"{name}: hevc_otpa")
        rows.append((name, "hevc_otpa solve_ik (LM, adaptive damping)", ours))
        if not args.no_baseline:
            base = run_baseline(robot, targets, f"{name}: CLIK baseline")
            rows.append((name, "CLIK (pinocchio example), baseline", base))

    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    print(
        f"\nIK benchmark: {args.n} seeded random reachable full-pose targets per robot "
        f"(seed {args.seed}), seed = ready pose; success = pos < {TOL_POS:g} m, "
        f"rot < {TOL_ROT:g} rad, inside joint limits (independent FK check).\n"
        f"python {platform.python_version()}, pinocchio {pin.__version__}, "
        f"numpy {np.__version__}, {os.cpu_count()} CPUs, load average "
        f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f}\n"
    )
    print(
        "| robot | method | success | median ms | p95 ms | max ms | "
        "CPU median ms | CPU p95 ms | mean iterations | p95 iterations |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name, method, r in rows:
        print(
            f"| {name} | {method} | {100 * r['success']:.1f}% | {r['median_ms']:.3f} | "
            f"{r['p95_ms']:.3f} | {r['max_ms']:.2f} | {r['cpu_median_ms']:.3f} | "
            f"{r['cpu_p95_ms']:.3f} | {r['mean_iter']:.1f} | {r['p95_iter']:.0f} |"
        )
    print(
        "\nTimes: wall clock per call (perf_counter); CPU = this thread's CPU time "
        "(thread_time), which excludes time the process waited for a core."
    )
    ncpu = os.cpu_count() or 1
    if load[0] > 0.5 * ncpu:
        print(
            f"WARNING: load average {load[0]:.2f} on {ncpu} CPUs: other processes compete "
            "for the cores, wall-clock percentiles are inflated."
        )
    print()
    for name, _method, r in rows:
        if "reasons" in r:
            restarts = np.asarray(r["restarts"])
            print(
                f"- {name}, hevc_otpa: reasons {r['reasons']}; "
                f"{100 * np.mean(restarts > 0):.1f}% of targets needed restarts "
                f"(max {restarts.max()})"
            )
        else:
            print(
                f"- {name}, CLIK baseline: converged by its own criterion (ignoring limits) "
                f"on {100 * r['converged_ignoring_limits']:.1f}% of targets"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
