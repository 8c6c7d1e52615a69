"""What the exact world certificate (issue 12) costs: A*, HEVC and
``plan_trajectory``, this build against a baseline build, in one run.

Two persistent worker processes — this checkout, and a baseline package
given as a directory that contains ``hevc_otpa/`` (e.g. an older commit's
wheel unpacked) — load the same workloads once and then run them in
alternating rounds (A B A B …), so both see the same machine load. Per query
the median over rounds is taken; the figure is the ratio of the summed
medians (new / baseline), with the median of per-query ratios beside it.

Workloads (as in the existing benchmarks):

* ``astar``: the 100 longest queries of ``Berlin_0_512`` at Δ = 0, the core
  call of ``hevc-otpa bench search`` and ``ho.plan`` end to end;
* ``hevc``: 8 street maps × 12 queries spread over each ``.scen`` file at
  Δ = 0 and 1 cell, the core's search time (``hevc-otpa bench hevc``) and
  ``ho.plan`` end to end;
* ``pipeline``: ``plan_trajectory`` on the demo task and 4 seeded variants
  (``benches/bench_pipeline.py``'s tasks, the scene as the exact world),
  grids built once.

Run: ``python benches/bench_safety_overhead.py --baseline DIR [--rounds 5]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


# ------------------------------------------------------------------ worker
def _worker() -> None:
    import numpy as np

    import hevc_otpa as ho
    from hevc_otpa import maps

    loads = {}

    def astar():
        m, s = maps.street_map("Berlin_0_512")
        g = ho.OccupancyGrid.from_movingai(m)
        sc = sorted(maps.load_scen(s), key=lambda q: -q.optimal)[:100]
        qs = [
            ([q.start[0] + 0.5, q.start[1] + 0.5], [q.goal[0] + 0.5, q.goal[1] + 0.5]) for q in sc
        ]
        return g, qs

    def hevc():
        out = []
        for path in maps.street_maps(512)[:8]:
            g = ho.OccupancyGrid.from_movingai(path)
            sc = maps.load_scen(path.with_name(path.name + ".scen"))
            pick = [sc[int(k)] for k in np.linspace(0, len(sc) - 1, 40)]
            pts = [
                ([q.start[0] + 0.5, q.start[1] + 0.5], [q.goal[0] + 0.5, q.goal[1] + 0.5])
                for q in pick
            ]
            d = g.clearance(np.array([p for ab in pts for p in ab]))
            ok = [ab for i, ab in enumerate(pts) if min(d[2 * i], d[2 * i + 1]) >= 1.0][:12]
            for delta in (0.0, 1.0):
                g._core.prepare("hevc", delta)
            out.append((g, ok))
        return out

    def pipeline():
        sys.path.insert(0, str(ROOT / "benches"))
        from bench_pipeline import DEMO_TARGET, SCENE, variant

        from hevc_otpa.pipeline import reach_bounds, scene_grid

        robot = ho.Robot.panda()
        base = ho.Scene.load(SCENE).to_dict()
        rng = np.random.default_rng(0)
        tasks = [(base, np.array(DEMO_TARGET))] + [variant(base, rng, 0.03) for _ in range(4)]
        scenes = [ho.Scene.from_dict(sd) for sd, _ in tasks]
        worlds = [(sc, scene_grid(sc, 0.02, reach_bounds(robot))) for sc in scenes]
        targets = [t for _, t in tasks]
        for (sc, grid), target in zip(worlds, targets, strict=True):  # warm-up
            try:
                ho.plan_trajectory(robot, sc, robot.ready, target, 0.02, grid=grid, seed=1)
            except ho.PlanningError:
                pass
        return robot, worlds, targets

    def run(name: str) -> dict[str, list[float]]:
        if name not in loads:
            loads[name] = {"astar": astar, "hevc": hevc, "pipeline": pipeline}[name]()
        data = loads[name]
        out: dict[str, list[float]] = {}

        def rec(key, v):
            out.setdefault(key, []).append(v)

        if name == "astar":
            g, qs = data
            for a, b in qs:
                t0 = time.perf_counter()
                g._core.plan("astar", a, b, 0.0)
                rec("A* core call", time.perf_counter() - t0)
                t0 = time.perf_counter()
                ho.plan(g, a, b, method="astar")
                rec("A* ho.plan", time.perf_counter() - t0)
        elif name == "hevc":
            for g, qs in data:
                for delta in (0.0, 1.0):
                    for a, b in qs:
                        r = g._core.plan("hevc", a, b, delta)
                        rec(f"HEVC Δ={delta:g} core search", r[4])
                        t0 = time.perf_counter()
                        ho.plan(g, a, b, method="hevc", clearance=delta)
                        rec(f"HEVC Δ={delta:g} ho.plan", time.perf_counter() - t0)
        else:
            robot, worlds, targets = data
            for k, ((sc, grid), target) in enumerate(zip(worlds, targets, strict=True)):
                t0 = time.perf_counter()
                try:
                    ho.plan_trajectory(robot, sc, robot.ready, target, 0.02, grid=grid, seed=k + 1)
                    rec("plan_trajectory", time.perf_counter() - t0)
                except ho.PlanningError:
                    rec("plan_trajectory", float("nan"))
        return out

    for line in sys.stdin:
        cmd = line.strip()
        if cmd == "quit":
            break
        print(json.dumps(run(cmd)), flush=True)


# ------------------------------------------------------------------ driver
def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--baseline", required=True, help="directory holding the baseline hevc_otpa/")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--suites", nargs="*", default=["astar", "hevc", "pipeline"])
    ap.add_argument("--out", default="bench_out")
    a = ap.parse_args()
    from tqdm import tqdm

    data = {"HEVC_OTPA_DATA": str(ROOT / "data")}
    env_new = dict(os.environ, **data)
    env_old = dict(os.environ, PYTHONPATH=str(Path(a.baseline).resolve()), **data)
    procs = {
        k: subprocess.Popen(
            [sys.executable, __file__, "--worker"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            env=env,
        )
        for k, env in (("baseline", env_old), ("new", env_new))
    }
    times: dict[str, dict[str, list[list[float]]]] = {"baseline": {}, "new": {}}
    order = ["baseline", "new"]
    for suite in a.suites:
        for _ in ("warm-up",):  # load the workloads in both workers first
            for k in order:
                procs[k].stdin.write(suite + "\n")
                procs[k].stdin.flush()
                procs[k].stdout.readline()
        for r in tqdm(range(a.rounds), desc=suite):
            for k in order if r % 2 == 0 else order[::-1]:
                procs[k].stdin.write(suite + "\n")
                procs[k].stdin.flush()
                res = json.loads(procs[k].stdout.readline())
                for key, v in res.items():
                    times[k].setdefault(key, []).append(v)
    for p in procs.values():
        p.stdin.write("quit\n")
        p.stdin.flush()
        p.wait()

    import numpy as np

    rows = []
    for key in times["new"]:
        old = np.nanmedian(np.array(times["baseline"][key]), axis=0)
        new = np.nanmedian(np.array(times["new"][key]), axis=0)
        ok = np.isfinite(old) & np.isfinite(new)
        rows.append(
            {
                "workload": key,
                "queries": int(ok.sum()),
                "baseline median ms": 1e3 * float(np.median(old[ok])),
                "new median ms": 1e3 * float(np.median(new[ok])),
                "new/baseline (sum of medians)": float(new[ok].sum() / old[ok].sum()),
                "new/baseline (median per query)": float(np.median(new[ok] / old[ok])),
            }
        )
    cols = list(rows[0])
    text = "| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n"
    for r in rows:
        text += (
            "| "
            + " | ".join(f"{v:.4g}" if isinstance(v, float) else str(v) for v in r.values())
            + " |\n"
        )
    text += f"\n{a.rounds} alternating rounds; load average {os.getloadavg()[0]:.1f} at the end.\n"
    print(text)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "safety_overhead.md").write_text(text)
    (out / "safety_overhead.json").write_text(
        json.dumps({"rows": rows, "rounds": a.rounds}, indent=2)
    )


if __name__ == "__main__":
    if "--worker" in sys.argv:
        _worker()
    else:
        main()
