"""Sphere collision model benchmark: fit, clearance, self-collision, certified motions.

Workload (seeded, reproducible): a 3D occupancy grid of 2 cm cells,
``ho.OccupancyGrid(occ, resolution=0.02, origin=(-1, -1, -0.5))`` of
100 x 100 x 100 cells (2 x 2 x 2 m), with a table top under the robot
(z < -0.04), a block in front, a pillar behind and a shelf at the side.
Configurations are drawn uniformly within the joint limits with
``numpy.random.default_rng(--seed)``; segments start at a configuration that
is Δ-safe (``is_safe``: sphere clearance, self-collision, limits) and end
at ``q + U(-s, s)`` rad per joint, s = 0.5 and 1.5 (clipped to the limits),
also Δ-safe. Δ = 2 cm.

Reported (wall-clock ``time.perf_counter``, same process, after warm-up):
per-call median µs of ``robot.clearance`` (value + gradient, exact minimum),
value only, all spheres, ``self_clearance``, ``is_safe``, ``link_spheres``;
per-segment median of ``segment_is_safe`` (certified, rejected, all) and the
number of configurations it evaluated; the sphere fit itself (cache off) and
the spheres' conservativeness per link: union volume over mesh volume and the
largest distance from the union's surface to the link's surface (the
"overhang", estimated against 200k surface samples, so within ~1 mm).

Run: ``/work/main/.venv/bin/python benches/bench_collision.py [--n 2000] [--segments 300]``
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time

import numpy as np

import hevc_otpa as ho
from hevc_otpa import collision as col

ORIGIN = (-1.0, -1.0, -0.5)
RES = 0.02
SHAPE = (100, 100, 100)
BOXES = [
    ((-1.0, -1.0, -0.5), (1.0, 1.0, -0.04)),  # table
    ((0.45, -0.25, -0.04), (0.65, 0.25, 0.35)),  # block in front
    ((-0.55, 0.3, -0.04), (-0.3, 0.5, 0.7)),  # pillar
    ((-0.2, -0.7, 0.55), (0.25, -0.45, 0.75)),  # shelf
]
DELTA = 0.02
SPANS = (0.5, 1.5)  # segment end = start + U(-span, span) rad per joint


def make_grid() -> ho.OccupancyGrid:
    occ = np.zeros(SHAPE, dtype=bool)
    o = np.asarray(ORIGIN)
    for lo, hi in BOXES:
        a = np.floor((np.asarray(lo) - o) / RES).astype(int)
        b = np.ceil((np.asarray(hi) - o) / RES).astype(int)
        occ[a[0] : b[0], a[1] : b[1], a[2] : b[2]] = True
    return ho.OccupancyGrid(occ, resolution=RES, origin=ORIGIN)


def per_call_us(fn, args_list) -> float:
    """Median over calls of one call's wall time, µs."""
    for a in args_list[:20]:
        fn(*a)
    ts = np.empty(len(args_list))
    for i, a in enumerate(args_list):
        t0 = time.perf_counter()
        fn(*a)
        ts[i] = time.perf_counter() - t0
    return float(np.median(ts) * 1e6)


def conservativeness(robot: ho.Robot, rng: np.random.Generator) -> dict[str, tuple[float, float]]:
    """Per link: (union volume / mesh volume, max overhang in mm)."""
    import trimesh
    from scipy.spatial import cKDTree

    sm = robot.collision_spheres
    out = {}
    links = col._links_of(robot)
    for fid, gos in links.items():
        name = robot.model.frames[fid].name
        tris = []
        for go in gos:
            t, _, _ = col.geometry_triangles(go.geometry)
            tris.append(col._apply(go.placement, t.reshape(-1, 3)).reshape(-1, 3, 3))
        tris = np.concatenate(tris)
        mesh = trimesh.Trimesh(tris.reshape(-1, 3), np.arange(len(tris) * 3).reshape(-1, 3))
        mesh.merge_vertices()
        vol = abs(mesh.volume) if mesh.is_watertight else float("nan")
        c, r = (
            sm.centres_joint[sm.link == sm.link_names.index(name)],
            sm.radii[sm.link == sm.link_names.index(name)],
        )
        union = col._union_volume(c, r, rng, n=200_000)
        surf, _ = trimesh.sample.sample_surface(mesh, 200_000, seed=int(rng.integers(1 << 31)))
        tree = cKDTree(surf)
        u = rng.normal(size=(4000, 3))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        bnd = (c[:, None] + r[:, None, None] * u[None]).reshape(-1, 3)
        inside_other = np.any(
            np.linalg.norm(bnd[:, None] - c[None], axis=2) < r[None] - 1e-9, axis=1
        )
        bnd = bnd[~inside_other]
        over = float(tree.query(bnd)[0].max()) if len(bnd) else 0.0
        out[name] = (union / vol if vol == vol and vol > 0 else float("nan"), over * 1e3)
    return out


def bench_robot(robot: ho.Robot, grid: ho.OccupancyGrid, n: int, n_seg: int, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    col.fit_sphere_model(robot, use_cache=False)
    fit_s = time.perf_counter() - t0
    sm = robot.collision_spheres
    Q = [robot.random_configuration(rng) for _ in range(n)]
    args = [(q, grid) for q in Q]
    res = {
        "fit_s": fit_s,
        "spheres": sm.n_spheres,
        "counts": sm.counts(),
        "radii": {k: sm.for_link(k)[1] for k in sm.link_names},
        "clearance": per_call_us(lambda q, g: robot.clearance(q, g), args),
        "clearance_value": per_call_us(lambda q, g: robot.clearance(q, g, gradient=False), args),
        "clearance_all": per_call_us(lambda q, g: robot.clearance(q, g, return_all=True), args),
        "self": per_call_us(lambda q, g: robot.self_clearance(q), args),
        "is_safe": per_call_us(lambda q, g: robot.is_safe(q, g, DELTA), args),
        "link_spheres": per_call_us(lambda q, g: robot.link_spheres(q), args),
    }
    free = [q for q in Q if robot.clearance(q, grid, gradient=False) > DELTA]
    res["clearance_free"] = per_call_us(
        lambda q, g: robot.clearance(q, g), [(q, grid) for q in free]
    )
    res["free_fraction"] = len(free) / len(Q)
    res["safe_fraction"] = float(np.mean([robot.is_safe(q, grid, DELTA) for q in Q]))
    res["segments"] = {}
    for span in SPANS:
        segs = []
        while len(segs) < n_seg:
            qa = robot.random_configuration(rng)
            if not robot.is_safe(qa, grid, DELTA):
                continue
            qb = np.clip(qa + rng.uniform(-span, span, robot.nq), robot.lower, robot.upper)
            if robot.is_safe(qb, grid, DELTA):
                segs.append((qa, qb))
        for qa, qb in segs[:10]:
            robot.certify_segment(qa, qb, grid, DELTA)
        times, evals, safe, reasons = [], [], [], {}
        for qa, qb in segs:
            t0 = time.perf_counter()
            cert = robot.certify_segment(qa, qb, grid, DELTA)
            times.append(time.perf_counter() - t0)
            evals.append(cert.evaluations)
            safe.append(cert.safe)
            reasons[cert.reason] = reasons.get(cert.reason, 0) + 1
        times, evals, safe = np.array(times) * 1e6, np.array(evals), np.array(safe)

        def med(x: np.ndarray) -> float:
            return float(np.median(x)) if len(x) else float("nan")

        res["segments"][span] = {
            "all": med(times),
            "safe": med(times[safe]),
            "unsafe": med(times[~safe]),
            "evals_safe": med(evals[safe]),
            "evals_unsafe": med(evals[~safe]),
            "reasons": reasons,
            "n": len(segs),
        }
    res["overhang"] = conservativeness(robot, rng)
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=2000, help="configurations per robot")
    ap.add_argument("--segments", type=int, default=300, help="segments per robot")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--robot", choices=["panda", "ur5", "all"], default="all")
    a = ap.parse_args(argv)
    grid = make_grid()
    names = ["panda", "ur5"] if a.robot == "all" else [a.robot]
    results = {}
    for name in names:
        robot = ho.Robot.from_example_robot_data(name)
        results[name] = bench_robot(robot, grid, a.n, a.segments, a.seed)

    print(
        f"# Sphere collision model — {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} CPUs, Python {sys.version.split()[0]}, numpy {np.__version__}"
    )
    print()
    print(
        f"Grid {SHAPE} cells of {RES} m, origin {ORIGIN}; Δ = {DELTA} m; "
        f"{a.n} configurations, {a.segments} segments per robot, seed {a.seed}."
    )
    print()
    print(
        "| robot | spheres | fit (s, cache off) | clearance + gradient µs | (collision-free q) "
        "| value only µs | all spheres µs | self_clearance µs | is_safe µs | link_spheres µs |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, r in results.items():
        print(
            f"| {name} | {r['spheres']} | {r['fit_s']:.2f} | {r['clearance']:.1f} | "
            f"{r['clearance_free']:.1f} | {r['clearance_value']:.1f} | {r['clearance_all']:.1f} | "
            f"{r['self']:.1f} | {r['is_safe']:.1f} | {r['link_spheres']:.1f} |"
        )
    print()
    print(
        "| robot | Δq per joint (rad) | segments | certified | segment_is_safe median µs (all) "
        "| certified | rejected | configurations evaluated: certified / rejected | outcomes |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for name, r in results.items():
        for span, sg in r["segments"].items():
            n_ok = sg["reasons"].get("certified", 0)
            print(
                f"| {name} | ±{span} | {sg['n']} | {n_ok} | {sg['all']:.0f} | {sg['safe']:.0f} | "
                f"{sg['unsafe']:.0f} | {sg['evals_safe']:.0f} / {sg['evals_unsafe']:.0f} | "
                f"{sg['reasons']} |"
            )
    print()
    print("| robot | link | spheres | radii (mm) | union / mesh volume | max overhang (mm) |")
    print("|---|---|---|---|---|---|")
    for name, r in results.items():
        for link, k in r["counts"].items():
            ratio, over = r["overhang"][link]
            radii = ", ".join(f"{1e3 * x:.0f}" for x in r["radii"][link])
            print(f"| {name} | {link} | {k} | {radii} | {ratio:.2f} | {over:.0f} |")
    print()
    for name, r in results.items():
        print(
            f"{name}: {100 * r['free_fraction']:.0f}% of the random configurations have sphere "
            f"clearance > Δ, {100 * r['safe_fraction']:.0f}% are is_safe (clearance and "
            "self-collision)."
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
