"""The Rust collision core against coal (through Pinocchio) and the pre-core
sphere checker, in one process.

    python benches/bench_collision_core.py [--validate 10000] [--out bench_out]

1. Configuration checks on MotionBenchMaker scenes (the benchmark Panda, all
   links and self pairs): ``robot.is_safe`` (exact geometry near contact)
   and ``robot.is_safe_many`` per configuration, against coal's
   ``computeCollisions`` (stopping at the first contact, MoveIt's kind of
   check) and ``computeDistances``, for configurations clear by more than the
   sphere bound and for configurations near contact (coal distance 0–3 cm).
2. Segment certificates (0.1 rad per joint) on the bench scene: the core
   against the pre-core Python certificate (spheres against the 2 cm grid),
   on the same segments and the same grid world, and the core on the exact scene.
3. Rejected-but-safe rate: configurations within 1–3 cm of the scene whose
   meshes are at least Δ + 1 mm clear, refused by the core (0 by
   construction) and by the sphere model.
4. ``--validate N``: N random configurations (uniform and bisected to near
   contact) over the three scenarios and the bench: answers that disagree
   with coal (accepted while closer than Δ; refused while Δ + 1 mm clear).

Medians over the configurations; each configuration is timed for every
method in the same loop, interleaved.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import hevc_otpa as ho  # noqa: E402
from arm_reference import CoalReference  # noqa: E402
from hevc_otpa import motionbenchmaker as mbm  # noqa: E402
from hevc_otpa.pipeline import reach_bounds  # noqa: E402

SCENE = Path(__file__).resolve().parents[1] / "examples" / "scenes" / "lab_bench.yaml"


def _timed(f, reps=5):
    """Median of ``reps`` timings of f() (s)."""
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter_ns()
        f()
        ts.append(time.perf_counter_ns() - t0)
    return statistics.median(ts) * 1e-9


def _collide(ref):
    """coal's boolean check (first contact) on the reference's pairs."""

    def f(q):
        return pin.computeCollisions(ref.robot.model, ref.data, ref.gm, ref.gd, q, True)

    return f


def _near(robot, ref, start, goals, rng, lo, hi):
    """Configurations with coal world distance in [lo, hi] (bisection from start)."""
    out = []
    for g in goals:
        target = rng.uniform(lo, hi)
        if ref.distances(g)[0] > target or ref.distances(start)[0] < target:
            continue
        a, b = 0.0, 1.0
        for _ in range(14):
            m = 0.5 * (a + b)
            if ref.distances(start + m * (g - start))[0] > target:
                a = m
            else:
                b = m
        out.append(start + a * (g - start))
    return np.array(out)


def config_checks(robot, n, rng):
    rows = {"clear": [], "near": []}
    for sc in tqdm(mbm.SCENARIOS, desc="config checks"):
        for p in mbm.problems(sc, range(1, 101, 34)):
            ref = CoalReference(robot, p.scene)
            env = robot.collision_env(p.scene)
            collide = _collide(ref)
            spheres = robot._collision()
            start = p.request.start_q(robot)
            goals = np.clip(
                p.request.goal_q(robot) + rng.normal(scale=0.3, size=(n, 7)),
                robot.lower,
                robot.upper,
            )
            near = _near(robot, ref, start, goals, rng, 0.0, 0.03)
            uniform = np.array([robot.random_configuration(rng) for _ in range(4 * n)])
            # "clear by more than the sphere bound": every sphere clear of the
            # scene and of the other links' spheres
            clear = []
            for q in uniform:
                c, r, _ = robot.link_spheres(q)
                d, _ = p.scene.world().distance(c)
                free = (d - r).min() > 0.0 and spheres.self_clearance(robot.data, q) > 0.0
                if free and len(clear) < n:
                    clear.append(q)
            for label, Q in (("clear", np.array(clear)), ("near", near)):
                scene = p.scene
                for q in Q:
                    t_ours = _timed(lambda q=q, env=env: env.check(q, 0.0, 0.0))
                    t_api = _timed(lambda q=q, scene=scene: robot.is_safe(q, scene, 0.0))
                    t_coal = _timed(lambda q=q, collide=collide: collide(q))
                    t_dist = _timed(lambda q=q, ref=ref: ref.distances(q), reps=1)
                    rows[label].append((t_ours, t_api, t_coal, t_dist))
                t_batch = _timed(lambda Q=Q, scene=scene: robot.is_safe_many(Q, scene, 0.0), reps=3)
                rows[label + "_batch"] = rows.get(label + "_batch", []) + [t_batch / max(1, len(Q))]
    out = {}
    for label in ("clear", "near"):
        a = np.array(rows[label])
        med = np.median(a, axis=0)
        out[label] = {
            "configurations": len(a),
            "core_us": med[0] * 1e6,
            "is_safe_us": med[1] * 1e6,
            "is_safe_many_us_per_q": float(np.median(rows[label + "_batch"])) * 1e6,
            "coal_computeCollisions_us": med[2] * 1e6,
            "coal_computeDistances_us": med[3] * 1e6,
            "speedup_vs_coal_collisions": float(np.median(a[:, 2] / a[:, 1])),
            "speedup_core_call_vs_coal": float(np.median(a[:, 2] / a[:, 0])),
        }
    return out


def segments(robot_panda, n, rng):
    scene = ho.Scene.load(SCENE)
    grid = scene.to_grid(0.02, bounds=reach_bounds(robot_panda))
    gworld = ho.World.from_grid(grid, allowed_contacts=[("panda_link0", "grid")])
    chk = robot_panda._collision()
    rows = []
    done = 0
    pbar = tqdm(total=n, desc="segments")
    while done < n:
        qa = robot_panda.random_configuration(rng)
        qb = np.clip(qa + rng.choice([-0.1, 0.1], size=7), robot_panda.lower, robot_panda.upper)
        if not (robot_panda.is_safe(qa, gworld, 0.01) and robot_panda.is_safe(qb, gworld, 0.01)):
            continue
        done += 1
        pbar.update()

        def old(qa=qa, qb=qb):
            return chk.certify_segment(
                robot_panda.data,
                qa,
                qb,
                grid,
                0.01,
                lower=robot_panda.lower,
                upper=robot_panda.upper,
            ).safe

        t_old = _timed(old, reps=3)
        t_grid = _timed(lambda qa=qa, qb=qb: robot_panda.segment_is_safe(qa, qb, gworld, 0.01))
        t_exact = _timed(lambda qa=qa, qb=qb: robot_panda.segment_is_safe(qa, qb, scene, 0.01))
        rows.append(
            (
                t_old,
                t_grid,
                t_exact,
                old(),
                robot_panda.segment_is_safe(qa, qb, gworld, 0.01),
                robot_panda.segment_is_safe(qa, qb, scene, 0.01),
            )
        )
    pbar.close()
    a = np.array(rows, dtype=float)
    return {
        "segments": len(a),
        "python_spheres_grid_us": float(np.median(a[:, 0])) * 1e6,
        "core_grid_us": float(np.median(a[:, 1])) * 1e6,
        "core_exact_scene_us": float(np.median(a[:, 2])) * 1e6,
        "speedup_grid": float(np.median(a[:, 0] / a[:, 1])),
        "speedup_exact": float(np.median(a[:, 0] / a[:, 2])),
        "certified_python": int(a[:, 3].sum()),
        "certified_core_grid": int(a[:, 4].sum()),
        "certified_core_exact": int(a[:, 5].sum()),
    }


def rejected_but_safe(robot, n, rng):
    out = {}
    for delta in (0.0, 0.005, 0.01):
        refused = total = refused_spheres = 0
        for sc in mbm.SCENARIOS:
            p = mbm.problem(sc, 1 + int(rng.integers(100)))
            ref = CoalReference(robot, p.scene)
            start = p.request.start_q(robot)
            goals = np.clip(
                p.request.goal_q(robot) + rng.normal(scale=0.3, size=(n, 7)),
                robot.lower,
                robot.upper,
            )
            Q = _near(robot, ref, start, goals, rng, delta + 0.01, delta + 0.03)
            w_world = p.scene.world()
            for q in Q:
                w, s = ref.distances(q)
                if w < delta + 1e-3 or s < 1e-3:
                    continue
                total += 1
                refused += not robot.is_safe(q, p.scene, delta)
                c, r, _ = robot.link_spheres(q)
                d, _ = w_world.distance(c)
                refused_spheres += (d - r).min() < delta or robot._collision().self_clearance(
                    robot.data, q
                ) < 0
        out[f"delta_{delta}"] = {
            "configurations": total,
            "refused_core": refused,
            "refused_spheres": refused_spheres,
        }
    return out


def validate(robot_mbm, robot_panda, n, rng):
    bad_opt = bad_ref = checked = near = 0
    jobs = [(robot_mbm, p) for sc in mbm.SCENARIOS for p in mbm.problems(sc, range(1, 101, 10))]
    per = math.ceil(n / (len(jobs) + 1))
    pbar = tqdm(total=n, desc="validate")
    bench = ho.Scene.load(SCENE)
    jobs.append((robot_panda, None))
    for robot, p in jobs:
        scene = bench if p is None else p.scene
        ref = CoalReference(robot, scene)
        if p is None:
            start = robot.ready
            targets = np.clip(
                robot.ready + rng.normal(scale=0.6, size=(per, 7)), robot.lower, robot.upper
            )
        else:
            start = p.request.start_q(robot)
            targets = np.clip(
                p.request.goal_q(robot) + rng.normal(scale=0.3, size=(per, 7)),
                robot.lower,
                robot.upper,
            )
        Q = np.concatenate(
            [
                _near(robot, ref, start, targets[: per // 2], rng, -0.005, 0.03),
                np.array([robot.random_configuration(rng) for _ in range(per - per // 2)]),
            ]
        )
        for delta in (0.0, 0.01):
            ok = robot.is_safe_many(Q, scene, delta)
            for q, a in zip(Q, ok, strict=True):
                w, s = ref.distances(q)
                checked += 1
                near += delta <= w <= delta + 0.03
                bad_opt += bool(a) and (w < delta - 1e-6 or s < -1e-6)
                bad_ref += (not a) and w >= delta + 1e-3 and s >= 1e-3
        pbar.update(len(Q))
    pbar.close()
    return {
        "checked": checked,
        "within_3cm_of_delta": near,
        "optimistic": bad_opt,
        "refused_although_clear_by_1mm": bad_ref,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--configs", type=int, default=40, help="configurations per scene and kind")
    ap.add_argument("--segments", type=int, default=60)
    ap.add_argument("--validate", type=int, default=0, help="configurations to validate")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    robot = mbm.robot()
    panda = ho.Robot.panda()
    res = {
        "config_checks": config_checks(robot, args.configs, rng),
        "segments": segments(panda, args.segments, rng),
        "rejected_but_safe": rejected_but_safe(robot, args.configs, rng),
    }
    if args.validate:
        res["validation"] = validate(robot, panda, args.validate, rng)
    text = json.dumps(res, indent=2, default=float)
    print(text)
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "collision_core.json").write_text(text)


if __name__ == "__main__":
    main()
