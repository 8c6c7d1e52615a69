"""Limit excess of returned trajectories (issue 12, item 2): the peak
velocity / acceleration / torque ratios of every trajectory ``plan_trajectory``
returns on MotionBenchMaker problems (the bundled scenarios, joint goals) and
of ``ho.retime`` on seeded joint-space random walks (Panda, UR5), at the 1 kHz
samples and, for velocity and acceleration, densely between them (20 kHz,
exact ``traj.sample``). Independent check: torque by Pinocchio's RNEA called
here. A ratio above 1 is an excess.

Run: ``python benches/limits_sweep.py [--per-scenario 10] [--walks 40]``.
(The pipeline benchmark's own 21 tasks report their peaks in
``benches/bench_pipeline.py``.)
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pinocchio as pin
from tqdm import tqdm

import hevc_otpa as ho
from hevc_otpa import motionbenchmaker as mbm
from hevc_otpa.retiming import chord_length_path


def ratios(robot, traj) -> dict[str, float]:
    lim = traj.limits
    v, a, t = (np.asarray(lim[k]) for k in ("velocity", "acceleration", "torque"))
    data = robot.model.createData()
    tau = np.array(
        [
            pin.rnea(robot.model, data, q, qd, qdd)
            for q, qd, qdd in zip(traj.q, traj.qd, traj.qdd, strict=True)
        ]
    )
    dense = np.linspace(traj.t[0], traj.t[-1], int(traj.duration * 20_000) + 2)
    _, dqd, dqdd = traj.sample(dense)
    return {
        "velocity (samples)": float((np.abs(traj.qd) / v).max()),
        "acceleration (samples)": float((np.abs(traj.qdd) / a).max()),
        "torque (samples, RNEA)": float((np.abs(tau) / t).max()),
        "velocity (20 kHz)": float((np.abs(dqd) / v).max()),
        "acceleration (20 kHz)": float((np.abs(dqdd) / a).max()),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--per-scenario", type=int, default=10)
    ap.add_argument("--walks", type=int, default=40)
    ap.add_argument("--clearance", type=float, default=0.01)
    ap.add_argument("--out", default="bench_out")
    a = ap.parse_args()
    rows = []
    robot = mbm.robot()
    for sc in mbm.SCENARIOS:
        for p in tqdm(list(mbm.problems(sc))[: a.per_scenario], desc=sc):
            q0, q1 = p.request.start_q(robot), p.request.goal_q(robot)
            try:
                traj = ho.plan_trajectory(robot, p.scene, q0, q1, a.clearance)
            except (ho.PlanningError, ValueError) as e:
                rows.append({"source": p.name, "ok": False, "error": type(e).__name__})
                continue
            rows.append({"source": p.name, "ok": True, **ratios(robot, traj)})
    for name in ("panda", "ur5"):
        r = getattr(ho.Robot, name)()
        for seed in tqdm(range(a.walks), desc=f"retime {name}"):
            traj = ho.retime(r, chord_length_path(r.random_walk(6, seed=seed)))
            rows.append({"source": f"walk {name} {seed}", "ok": True, **ratios(r, traj)})
    ok = [r for r in rows if r["ok"]]
    keys = [k for k in ok[0] if k not in ("source", "ok")]
    print(f"{len(ok)} trajectories ({len(rows) - len(ok)} MotionBenchMaker problems not solved)")
    for k in keys:
        worst = max(ok, key=lambda r: r[k])
        over = sum(r[k] > 1.0 for r in ok)
        print(f"  {k}: max ratio {worst[k]:.6f} ({worst['source']}), {over} above 1")
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "limits_sweep.json").write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
