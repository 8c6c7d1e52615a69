"""The arm's real-time loop (issue 14): success rate among moving obstacles.

Seeded episodes (``hevc_otpa.arm_sim.workload``) on the bench scene and a
MotionBenchMaker scenario — a hand-sized capsule crossing at 0.2–1 m/s, a
box moved into the path and left there, a ball that stops in the way — run
by ``ho.execute`` with each replanner:

- ``rrt-connect``: stop, then the core's certified RRT-Connect + smoothing +
  TOPP-RA (jerk-limited) from rest;
- ``rrt-connect-ruckig``: stop, then the same certified path timed segment by
  segment by Ruckig (no smoothing/TOPP-RA);
- ``ompl``: the baseline, stop and replan from scratch with
  ``plan_trajectory(..., planner="ompl-rrt-connect")``.

Latency is charged as measured (``latency="measured"``: a continuation that
misses ``replan_deadline`` is dropped and retried), so the planners compete on
equal terms; the machine's load shows in the numbers.

    python benches/arm_success_rate.py --episodes 20 --out bench_out/arm_success_rate.md
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from hevc_otpa.arm_sim import WORKLOADS, arm_success_rate, episode, execute


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=20, help="episodes per workload and planner")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workloads", nargs="+", default=list(WORKLOADS))
    ap.add_argument("--scenarios", nargs="+", default=["bench", "box_panda"])
    ap.add_argument("--planners", nargs="+", default=["rrt-connect", "rrt-connect-ruckig", "ompl"])
    ap.add_argument("--latency", default="measured", choices=["measured", "deadline"])
    ap.add_argument("--deadline", type=float, default=0.25, help="replan deadline, s")
    ap.add_argument("--out", type=Path, default=None, help="Markdown table file")
    ap.add_argument("--json", type=Path, default=None, help="per-episode rows (JSON)")
    ap.add_argument("--plots", type=Path, default=None, help="write one example plot per workload")
    args = ap.parse_args(argv)

    rows, per_episode = [], []
    t_all = time.perf_counter()
    for scenario in args.scenarios:
        for wl in args.workloads:
            for planner in args.planners:
                t0 = time.perf_counter()
                sr = arm_success_rate(
                    wl, args.episodes, args.seed, scenario=scenario, planner=planner,
                    latency=args.latency, replan_deadline=args.deadline,
                )  # fmt: skip
                s = sr.summary()
                s["wall_s"] = time.perf_counter() - t0
                rows.append(s)
                per_episode += [{"scenario": scenario, "workload": wl, "planner": planner, **r}
                                for r in sr.rows]  # fmt: skip
                print(json.dumps(s), file=sys.stderr, flush=True)
            if args.plots is not None:
                args.plots.mkdir(parents=True, exist_ok=True)
                ep = episode(wl, args.seed, scenario)
                ex = execute(ep.robot, ep.scene, ep.trajectory, ep.obstacles, seed=args.seed)
                ex.plot(args.plots / f"arm_{scenario}_{wl}.png", title=f"{scenario}/{wl}: {ex!r}")

    lines = [
        f"Arm real-time loop, {args.episodes} episodes per row (seeds {args.seed}.."
        f"{args.seed + args.episodes - 1}), latency charged: {args.latency}, "
        f"deadline {args.deadline * 1e3:.0f} ms, Δ = 20 mm (+5 mm tracking margin), "
        f"model error 10 %, total {time.perf_counter() - t_all:.0f} s wall.",
        "",
        "| scenario | workload | replanner | success | arm-caused | unavoidable | timeouts "
        "| time to goal (median, s) | continuation latency median / p95 (ms) "
        "| attempts latency p95 (ms) | stops |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in rows:
        att = [
            x
            for r in per_episode
            if (r["scenario"], r["workload"], r["planner"])
            == (s["scenario"], s["workload"], s["planner"])
            for x in r["attempt_latencies"]
        ]
        att95 = f"{1e3 * np.percentile(att, 95):.0f}" if att else "-"
        lines.append(
            f"| {s['scenario']} | {s['workload']} | {s['planner']} | "
            f"{100 * s['success']:.0f} % | {s['arm_caused']} | {s['unavoidable']} | "
            f"{s['timeouts']} | {s['time_to_goal_median']:.2f} | "
            f"{1e3 * s['latency_median']:.0f} / {1e3 * s['latency_p95']:.0f} | {att95} | "
            f"{s['stops']} |"
        )
    # pooled per replanner
    lines += ["", "| replanner | episodes | success | arm-caused | unavoidable | "
              "time to goal (median, s) | continuation latency median / p95 (ms) |",
              "|---|---|---|---|---|---|---|"]  # fmt: skip
    for planner in args.planners:
        rs = [r for r in per_episode if r["planner"] == planner]
        lat = [x for r in rs for x in r["latencies"]]
        ttg = [r["time_to_goal"] for r in rs if r["success"]]
        lines.append(
            f"| {planner} | {len(rs)} | {100 * np.mean([r['success'] for r in rs]):.1f} % | "
            f"{sum(r['arm_caused'] for r in rs)} | {sum(r['unavoidable'] for r in rs)} | "
            f"{np.median(ttg) if ttg else float('nan'):.2f} | "
            f"{1e3 * np.median(lat) if lat else float('nan'):.0f} / "
            f"{1e3 * np.percentile(lat, 95) if lat else float('nan'):.0f} |"
        )
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(per_episode, indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
