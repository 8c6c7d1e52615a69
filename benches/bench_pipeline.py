"""End-to-end ``plan_trajectory`` on the lab-bench demo scene and seeded variants.

Workload: the demo task (Panda, home = ready pose, target above the
specimen, Δ = 2 cm, 2 cm grid) and ``--variants`` seeded variants of it: every
object except the bench top moved by up to ±``--jitter`` m in x and y
(the instrument also in z), the target drawn uniformly in the box
x ∈ [0.42, 0.58], y ∈ [-0.14, 0.14], z ∈ [0.16, 0.26] m above the tray.

Reported per run: success (a certified trajectory came back), the grid build
(rasterisation + EDT bounds + HEVC lattice, paid once per scene) separately
from the planning time, each stage's share, the tracking error with 10 %
model error (seeded), and the curvature variance of the end-effector path:
the A* path, the HEVC path, the unsmoothed joint path's FK and the final
smoothed trajectory. Same-process baseline: OMPL RRT-Connect in joint space
(our certified motion validator) + shortcutting + the same ``retime`` — the
structure of mplib's planner — on the same tasks.

Run: ``python benches/bench_pipeline.py [--variants 20] [--out bench_out]``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

import hevc_otpa as ho
from hevc_otpa import metrics as mt
from hevc_otpa.pipeline import reach_bounds, scene_grid

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "examples" / "scenes" / "lab_bench.yaml"
DEMO_TARGET = (0.45, -0.10, 0.22)
DELTA = 0.02
CURVATURE_STEP = 0.005  # m
STAGES = ("search", "ik", "smoothing", "retiming", "certification")


def variant(base: dict, rng: np.random.Generator, jitter: float) -> tuple[dict, np.ndarray]:
    d = json.loads(json.dumps(base))
    for key in ("boxes", "spheres", "cylinders"):
        for obj in d.get(key, []):
            if obj.get("name") == "bench_top":
                continue
            dz = rng.uniform(-jitter, jitter) if "instrument" in str(obj.get("name")) else 0.0
            c = obj["center"]
            obj["center"] = [
                c[0] + rng.uniform(-jitter, jitter),
                c[1] + rng.uniform(-jitter, jitter),
                c[2] + dz,
            ]
    target = rng.uniform([0.42, -0.14, 0.16], [0.58, 0.14, 0.26])
    return d, target


def ompl_baseline(robot, grid, q0, qg, seed):
    """RRT-Connect in joint space to the same goal configuration, shortcut,
    retimed (mplib's structure, with our certified motion validator)."""
    from hevc_otpa.jointpath import plan_joint_space

    t0 = time.perf_counter()
    res = plan_joint_space(robot, grid, q0, qg, DELTA, time_limit=2.0, seed=seed)
    t_plan = time.perf_counter() - t0
    t1 = time.perf_counter()
    traj = ho.retime(robot, res.path)
    t_ret = time.perf_counter() - t1
    return {
        "time": time.perf_counter() - t0,
        "plan": t_plan,
        "retime": t_ret,
        "duration": traj.duration,
    }


def run(n_variants: int, seed: int, jitter: float, track: bool) -> dict:
    robot = ho.Robot.panda()
    base = ho.Scene.load(SCENE).to_dict()
    rng = np.random.default_rng(seed)
    tasks = [(base, np.array(DEMO_TARGET))]
    for _ in range(n_variants):
        tasks.append(variant(base, rng, jitter))
    q0 = np.array(robot.ready)
    rows = []
    for k, (sd, target) in enumerate(tqdm(tasks, desc="plan_trajectory", unit="task")):
        scene = ho.Scene.from_dict(sd)
        t0 = time.perf_counter()
        grid = scene_grid(scene, 0.02, reach_bounds(robot))
        t_raster = time.perf_counter() - t0
        row: dict = {"task": k, "target": target.tolist(), "raster_s": t_raster}
        try:
            traj = ho.plan_trajectory(robot, None, q0, target, DELTA, grid=grid, seed=k + 1)
        except ho.PlanningError as e:
            row.update(success=False, stage=e.stage, error=str(e)[:300])
            rows.append(row)
            continue
        except ValueError as e:
            row.update(success=False, stage="input", error=str(e)[:300])
            rows.append(row)
            continue
        # the grid stage here is the lattice build (rasterisation was timed above)
        row.update(
            success=True,
            grid_s=t_raster + traj.stages["grid"],
            plan_s=traj.stages["total"],
            stages={s: traj.stages[s] for s in STAGES},
            duration=traj.duration,
            min_clearance=traj.metrics["min_clearance"],
            peaks={
                "velocity": traj.metrics["peak_velocity_ratio_max"],
                "acceleration": traj.metrics["peak_acceleration_ratio_max"],
                "torque": traj.metrics["peak_torque_ratio_max"],
            },
            smoothing=traj.metrics["smoothing"],
            route=traj.metrics["joint_route"],
        )
        # curvature of the end-effector path at each stage, every path resampled
        # at the same arc-length step (corners' discrete curvature ~ 1/step)
        ee_ck = traj.metrics["ee_clearance"]
        astar = ho.plan(grid, robot.ee_position(q0), target, method="astar", clearance=ee_ck)
        jp = traj.joint_path
        dense = [jp[0]]
        for a, b in zip(jp[:-1], jp[1:], strict=True):
            n = max(1, int(np.ceil(np.abs(b - a).max() / 0.005)))
            dense.extend(a + (b - a) * t for t in np.linspace(0, 1, n + 1)[1:])
        fk_joint = np.array([robot.ee_position(q) for q in dense])
        sm = traj.path(np.linspace(*traj.path.path_interval, 2000))
        fk_smooth = np.array([robot.ee_position(q) for q in sm])
        curves = {
            "astar": astar.path,
            "hevc": traj.search_path,
            "unsmoothed_fk": fk_joint,
            "smoothed": fk_smooth,
        }
        rs = {k: mt.resample(v, CURVATURE_STEP) for k, v in curves.items()}
        row["curvature_var"] = {k: mt.curvature_var(v) for k, v in rs.items()}
        row["curvature_max"] = {k: float(mt.curvature_profile(v)[0].max()) for k, v in rs.items()}
        if track:
            tr = ho.track(robot, traj, model_error=0.1, seed=k)
            row["tracking"] = {
                "ee_rms": tr.ee_error_rms,
                "ee_max": tr.ee_error_max,
                "final": tr.final_error,
                "energy": tr.energy,
            }
        try:
            row["ompl"] = ompl_baseline(robot, grid, q0, traj.q[-1], k + 1)
        except ho.PlanningError as e:
            row["ompl"] = {"error": str(e)[:200]}
        rows.append(row)
    return {"rows": rows, "seed": seed, "jitter": jitter, "delta": DELTA}


def summarize(res: dict) -> dict:
    rows = res["rows"]
    ok = [r for r in rows if r["success"]]
    out = {"tasks": len(rows), "success": len(ok), "rate": len(ok) / len(rows)}
    if not ok:
        return out
    plan = np.array([r["plan_s"] for r in ok])
    out["plan_ms_median"] = 1e3 * float(np.median(plan))
    out["plan_ms_p90"] = 1e3 * float(np.percentile(plan, 90))
    out["grid_ms_median"] = 1e3 * float(np.median([r["grid_s"] for r in ok]))
    tot = plan.sum()
    out["stage_share"] = {s: float(sum(r["stages"][s] for r in ok) / tot) for s in STAGES}
    out["stage_ms_median"] = {
        s: 1e3 * float(np.median([r["stages"][s] for r in ok])) for s in STAGES
    }
    out["min_clearance_min"] = float(min(r["min_clearance"] for r in ok))
    out["peaks_max"] = {k: float(max(r["peaks"][k] for r in ok)) for k in ok[0]["peaks"]}
    statuses = ("smoothed", "start-spline", "polyline")
    out["smoothing_status"] = {s: sum(r["smoothing"]["status"] == s for r in ok) for s in statuses}
    out["routes"] = {s: sum(r["route"] == s for r in ok) for s in ("workspace", "joint-space")}
    for key in ("astar", "hevc", "unsmoothed_fk", "smoothed"):
        out[f"curvature_var_median_{key}"] = float(np.median([r["curvature_var"][key] for r in ok]))
    if "tracking" in ok[0]:
        rms = np.array([r["tracking"]["ee_rms"] for r in ok])
        out["tracking_rms_mm_median"] = 1e3 * float(np.median(rms))
        out["tracking_rms_mm_max"] = 1e3 * float(rms.max())
        demo = ok[0]["tracking"]["ee_rms"] if rows[0]["success"] else None
        out["tracking_rms_mm_demo"] = None if demo is None else 1e3 * float(demo)
    both = [r for r in ok if r.get("ompl") and "time" in r["ompl"]]
    om = [r["ompl"] for r in both]
    if om:
        out["ompl_ms_median"] = 1e3 * float(np.median([o["time"] for o in om]))
        out["ompl_plan_ms_median"] = 1e3 * float(np.median([o["plan"] for o in om]))
        pairs = [(r["plan_s"], r["ompl"]["time"]) for r in both]
        out["ompl_over_ours_median_ratio"] = float(np.median([b / a for a, b in pairs]))
        dur = [(r["duration"], r["ompl"]["duration"]) for r in both]
        out["duration_ours_over_ompl_median"] = float(np.median([a / b for a, b in dur]))
    return out


def plot(res: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in res["rows"] if r["success"]]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    bottom = np.zeros(len(ok))
    x = np.arange(len(ok))
    for s in STAGES:
        v = np.array([1e3 * r["stages"][s] for r in ok])
        axes[0].bar(x, v, bottom=bottom, label=s)
        bottom += v
    axes[0].set_xlabel("task (0 = demo)")
    axes[0].set_ylabel("planning time (ms)")
    axes[0].set_title("plan_trajectory per task, by stage (grid build excluded)")
    axes[0].legend(fontsize=8)
    om = [1e3 * r["ompl"]["time"] if r.get("ompl") and "time" in r["ompl"] else np.nan for r in ok]
    axes[1].scatter(bottom, om, s=14)
    lim = [0, np.nanmax([*bottom, *om]) * 1.05]
    axes[1].plot(lim, lim, "k--", lw=0.8)
    axes[1].set_xlabel("HEVC-OTPA plan_trajectory (ms)")
    axes[1].set_ylabel("RRT-Connect + shortcut + retime (ms)")
    axes[1].set_title("same tasks, same process")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variants", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jitter", type=float, default=0.03)
    ap.add_argument("--no-track", action="store_true")
    ap.add_argument("--out", default="bench_out")
    a = ap.parse_args()
    res = run(a.variants, a.seed, a.jitter, not a.no_track)
    summary = summarize(res)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    text = json.dumps({"summary": summary, **res}, indent=1, default=float)
    (out / "pipeline.json").write_text(text)
    plot(res, out / "pipeline.png")
    print(json.dumps(summary, indent=1))
    for r in res["rows"]:
        if not r["success"]:
            print(f"task {r['task']} failed at {r['stage']}: {r['error']}")


if __name__ == "__main__":
    main()
