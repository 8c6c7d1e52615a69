"""The seeded workloads of the paper's Tables 1–3 and the chunk that runs them.

A :class:`Chunk` is one (workload, method, seed range) task; :func:`run_chunk`
runs it in any process and returns its rows (one per query, execution,
episode or arm task — every metric of :data:`hevc_otpa.metrics.METRICS` it
measures, and its seed). Nothing in a chunk depends on another chunk, on the
process or on the clock except the measured times (``runtime_ms``,
``wall_ms``, ``plan_*_ms``), so the same chunk gives the same rows anywhere.

Workloads
---------
``plan/street``          Table 1: the 30 MovingAI street maps of 256² (1 m
                         cells), queries spread over each ``.scen`` file.
``plan/<density>``       Tables 1 and 3 (runtime per density): generated
                         128² maps of 0.1 m cells (``ho.maps.random_map``),
                         seeded queries. Both at Δ = 0 and Δ = 1 cell.
``execute/<density>``    Tables 1 (precision error), 2 and 3 (energy, cycle
                         time): the disc robot of :mod:`hevc_otpa.sim`
                         executes the method's path on the seeded map of a
                         Table 3 episode without moving discs — the same
                         executor (retiming with corner fillets, tracking,
                         monitoring) for every method; Hybrid A* is followed
                         by DWA, as in the paper's "Hybrid A*-DWA".
``episode/<density>``    Table 3 success rate: the episodes of
                         :func:`hevc_otpa.sim.success_rate` (four moving discs).
``arm/lab-bench``        Table 2, arm: ``ho.plan_trajectory(..., method=m)``
                         on seeded variants of the lab-bench scene, then
                         ``ho.track`` with 10 % model error.

Budgets (:data:`BUDGET`): every planner call gets the same deterministic
budget, about 60 ms of this machine's time (the paper's RRT* and Hybrid
A*-DWA run 51–58 ms on its moderate map): RRT* 800 iterations, Hybrid A*
12,000 expansions per attempt, the grid planners 250,000 expansions (more
than the cells of any map here: never binding). A wall-clock limit would
make the rows depend on the machine's load.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from .. import maps, metrics, planning
from ..errors import InvalidInputError, PlanningError
from ..grid import OccupancyGrid

__all__ = [
    "ARM_METHODS",
    "BUDGET",
    "DENSITIES",
    "LABELS",
    "METHODS",
    "Chunk",
    "Sizes",
    "chunks",
    "run_chunk",
]

#: the paper's five methods (``ho.plan`` names), in its table order
METHODS = ("astar", "theta*", "rrt*", "hybrid-astar", "hevc")
#: the 3D end-effector planners of the arm (Hybrid A* is a 2D car planner)
ARM_METHODS = ("astar", "theta*", "rrt*", "hevc")
LABELS = {
    "astar": "A*",
    "theta*": "Theta*",
    "rrt*": "RRT* (smoothed)",
    "hybrid-astar": "Hybrid A*-DWA",
    "hevc": "HEVC-OTPA",
}
DENSITIES = ("sparse", "moderate", "dense")

#: the per-call planning budget, in each planner's deterministic unit (module docstring)
BUDGET: dict[str, dict[str, int]] = {
    "astar": {"max_expansions": 250_000},
    "theta*": {"max_expansions": 250_000},
    "hevc": {"max_expansions": 250_000},
    "hybrid-astar": {"max_expansions": 12_000},
    "rrt*": {"iterations": 800},
}

#: seeds of the workloads: disjoint streams, so no workload reuses another's draws
SEED_STREAM = {"plan": 11, "execute": 12, "episode": 13, "arm": 14, "sweep": 15}
#: generated maps of Table 1: shape (cells) and cell size (m)
PLAN_SHAPE, PLAN_RESOLUTION = (128, 128), 0.1
#: lab-bench arm task: Δ (m) and the demo target (m)
ARM_DELTA, ARM_TARGET = 0.02, (0.45, -0.10, 0.22)


@dataclass(frozen=True)
class Sizes:
    """How many seeds each workload runs (``quick`` or full), and per chunk."""

    street_maps: int = 30
    street_queries: int = 4  # per map and Δ
    plan_maps: int = 20  # per density
    plan_queries: int = 5  # per map and Δ
    execute: int = 200  # per density and method
    episodes: int = 1000  # per density and method
    arm: int = 20  # lab-bench variants per method
    chunk: int = 50  # episodes / executions / queries per chunk

    @classmethod
    def quick(cls) -> Sizes:
        return cls(
            street_maps=1,
            street_queries=2,
            plan_maps=1,
            plan_queries=2,
            execute=2,
            episodes=3,
            arm=1,
            chunk=50,
        )


@dataclass(frozen=True)
class Chunk:
    """One task: ``workload`` (e.g. ``"episode/dense"``), ``method``, seeds
    ``lo``..``hi`` − 1 of that workload, and the run's base ``seed``."""

    workload: str
    method: str
    lo: int
    hi: int
    seed: int = 0
    options: tuple = ()  # sorted (key, value) pairs (the DWA sweep's configuration)

    @property
    def key(self) -> str:
        """A file-name-safe, unique name of the chunk."""
        m = self.method.replace("*", "-star")
        w = self.workload.replace("/", "-")
        opt = "".join(f"_{k}-{v}" for k, v in self.options)
        return f"{w}__{m}{opt}__s{self.seed}__{self.lo:05d}-{self.hi:05d}"


def chunks(sizes: Sizes, seed: int = 0, methods=METHODS) -> list[Chunk]:
    """Every chunk of the paper's evaluation, in a fixed order."""
    out: list[Chunk] = []

    def split(workload, method, n):
        for lo in range(0, n, sizes.chunk):
            out.append(Chunk(workload, method, lo, min(n, lo + sizes.chunk), seed))

    n_street = sizes.street_maps * sizes.street_queries
    n_plan = sizes.plan_maps * sizes.plan_queries
    for m in methods:
        split("plan/street", m, n_street)
        for d in DENSITIES:
            split(f"plan/{d}", m, n_plan)
    for m in methods:
        for d in DENSITIES:
            split(f"execute/{d}", m, sizes.execute)
    for m in methods:
        if m in ARM_METHODS:
            split("arm/lab-bench", m, sizes.arm)
    for m in methods:
        for d in DENSITIES:
            split(f"episode/{d}", m, sizes.episodes)
    return out


def run_chunk(chunk: Chunk, sizes: Sizes | None = None) -> list[dict[str, Any]]:
    """Run one chunk → its rows (see the module docstring)."""
    sizes = Sizes() if sizes is None else sizes
    kind, name = chunk.workload.split("/", 1)
    if kind == "plan":
        return _plan_rows(chunk, name, sizes)
    if kind in ("execute", "episode", "sweep"):
        return _episode_rows(chunk, kind, name)
    if kind == "arm":
        return _arm_rows(chunk)
    raise InvalidInputError(f"unknown workload {chunk.workload!r}")


# ----------------------------------------------------------------- Table 1: planning


@lru_cache(maxsize=8)
def _street(index: int) -> tuple[OccupancyGrid, list]:
    path = maps.street_maps(256)[index]
    grid = OccupancyGrid.from_movingai(path, resolution=1.0)
    return grid, maps.load_scen(path.with_name(path.name + ".scen"))


@lru_cache(maxsize=8)
def _generated(density: str, seed: int, index: int) -> OccupancyGrid:
    ss = np.random.SeedSequence([SEED_STREAM["plan"], seed, DENSITIES.index(density), index])
    occ = maps.random_map(density, PLAN_SHAPE, int(ss.generate_state(1)[0]))
    return OccupancyGrid(occ, PLAN_RESOLUTION)


def _queries(chunk: Chunk, name: str, sizes: Sizes):
    """(map id, grid, query seed, start, goal, Δ) for the chunk's seeds."""
    per_map = sizes.street_queries if name == "street" else sizes.plan_queries
    for i in range(chunk.lo, chunk.hi):
        m, q = divmod(i, per_map)
        if name == "street":
            grid, scen = _street(m % len(maps.street_maps(256)))
            # queries spread evenly over the file (its buckets grow in length)
            k = ((2 * q + 1) * len(scen)) // (2 * per_map)
            k += (chunk.seed * 7919 + m) % max(1, len(scen) // (2 * per_map))
            # the first query from there whose ends are valid at both margins
            for sc in [*scen[min(k, len(scen) - 1) :], *scen]:
                ends = grid.cell_to_world(np.array([sc.start, sc.goal]))
                if grid.clearance(ends).min() >= grid.resolution:
                    break
            start, goal = ends
            map_id = maps.street_maps(256)[m % len(maps.street_maps(256))].stem
        else:
            grid = _generated(name, chunk.seed, m)
            s_, g_ = maps.random_queries(
                grid, per_map, clearance=grid.resolution, seed=chunk.seed * 1000 + m, min_dist=0.4
            )
            start, goal = s_[q], g_[q]
            map_id = f"{name}-{m}"
        for delta in (0.0, grid.resolution):
            yield map_id, grid, i, start, goal, delta


def _prepare(grid: OccupancyGrid, method: str, delta: float) -> float:
    """Per-grid preprocessing (the HEVC lattice, …), paid outside the timed query → s."""
    t0 = time.perf_counter()
    if method in planning.CORE_METHODS:
        grid._core.prepare(method, float(delta))
    return time.perf_counter() - t0


def _plan_rows(chunk: Chunk, name: str, sizes: Sizes) -> list[dict]:
    rows = []
    m = chunk.method
    for map_id, grid, i, start, goal, delta in _queries(chunk, name, sizes):
        prep = _prepare(grid, m, delta)
        row = _row(chunk, i, map_id=map_id, delta_m=delta, prep_ms=1e3 * prep)
        kw = dict(BUDGET[m])
        if m == "rrt*":
            kw["seed"] = 1 + i + 100_000 * chunk.seed
        if m == "hybrid-astar":
            d = goal - start
            kw.update(start_heading=float(math.atan2(d[1], d[0])), reverse=True)
        t0 = time.perf_counter()
        try:
            res = planning.plan(grid, start, goal, method=m, clearance=delta, **kw)
        except PlanningError as e:
            row.update(
                solved=False, failure=type(e).__name__, wall_ms=1e3 * (time.perf_counter() - t0)
            )
            rows.append(row)
            continue
        wall = time.perf_counter() - t0
        row.update(
            solved=True,
            length_m=float(res.length),
            nodes_expanded=int(res.nodes_expanded),
            runtime_ms=1e3 * float(res.runtime_s),
            wall_ms=1e3 * wall,
            min_clearance_m=float(res.min_clearance),
            turn_total_rad=float(res.turn_total),
        )
        rows.append(row)
    return rows


# ----------------------------------------------------------------- Tables 2 and 3: the disc robot


def _episode_rows(chunk: Chunk, kind: str, density: str) -> list[dict]:
    from .. import sim

    m = chunk.method
    stream = SEED_STREAM[kind]
    n_discs = 0 if kind == "execute" else 4
    options = dict(BUDGET[m])
    cfg = sim.ExecutorConfig(plan_timeout=None)
    if chunk.options:
        from dataclasses import replace

        cfg = replace(cfg, dwa=replace(cfg.dwa, **dict(chunk.options)))
    rows = []
    for i in range(chunk.lo, chunk.hi):
        sc = sim.make_scenario(density, (stream, chunk.seed, i), n_obstacles=n_discs)
        t0 = time.perf_counter()
        ep = sim.run_episode(
            sc.grid,
            sc.start,
            sc.goal,
            planner=m,
            obstacles=sc.obstacles,
            robot_radius=sc.robot_radius,
            clearance=sc.clearance,
            seed=(stream * 1_000_003 + chunk.seed) * 100_003 + i,
            planner_options=options,
            config=cfg,
        )
        wall = time.perf_counter() - t0
        row = _row(chunk, i, delta_m=sc.clearance, wall_ms=1e3 * wall)
        row.update(_episode_metrics(ep))
        rows.append(row)
    return rows


def _episode_metrics(ep) -> dict[str, Any]:
    """The metrics of one executed episode (definitions: :data:`hevc_otpa.metrics.METRICS`)."""
    times = np.asarray(ep.planning_times) * 1e3
    limit_hits = sum(
        1 for e in ep.events if not e.success and "SearchLimitError" in (e.message or "")
    )
    out: dict[str, Any] = {
        "success": bool(ep.success),
        "collision": bool(ep.collided),
        "reason": ep.reason,
        "min_clearance_m": float(ep.min_clearance),
        "replans": int(ep.replans),
        "planner_calls": len(times),
        "limit_hits": int(limit_hits),
        "plan_median_ms": float(np.median(times)) if len(times) else None,
        "plan_max_ms": float(times.max()) if len(times) else None,
        "cycle_time_s": float(ep.time_to_goal) if ep.success else None,
        "distance_m": float(ep.path_length),
        "energy_j": metrics.mechanical_energy(ep.velocity),
        "max_acceleration": metrics.max_acceleration(ep.velocity, ep.dt),
    }
    path = ep.initial_path
    if path is not None and len(ep.position) > 1:
        out["length_m"] = metrics.path_length(path)
        out["tracking_error_cm"] = 100 * metrics.tracking_error(ep.position, path)
        out["precision_error_cm"] = 100 * metrics.precision_error(ep.position, path)
        walked = metrics.resample(ep.position, 0.05)
        if len(walked) > 2:
            out["curvature_mean"] = metrics.mean_curvature(walked)
            out["curvature_var"] = metrics.curvature_var(walked)
    return out


# ----------------------------------------------------------------- Table 2: the arm


@lru_cache(maxsize=1)
def _lab_bench() -> dict:
    from pathlib import Path

    from ..scene import Scene

    return Scene.load(Path(__file__).parents[1] / "data" / "scenes" / "lab_bench.yaml").to_dict()


def lab_bench_variant(task: int, seed: int = 0, jitter: float = 0.03):
    """Task 0: the demo (lab bench, demo target); task k > 0: every object but
    the bench top moved by up to ± ``jitter`` m (the instrument also in z),
    target uniform in [0.42, 0.58] × [−0.14, 0.14] × [0.16, 0.26] m."""
    import json

    from ..scene import Scene

    base = _lab_bench()
    if task == 0:
        return Scene.from_dict(base), np.array(ARM_TARGET)
    rng = np.random.default_rng([SEED_STREAM["arm"], seed, task])
    d = json.loads(json.dumps(base))
    for key in ("boxes", "spheres", "cylinders"):
        for obj in d.get(key, []):
            if obj.get("name") == "bench_top":
                continue
            c = obj["center"]
            dz = rng.uniform(-jitter, jitter) if "instrument" in str(obj.get("name")) else 0.0
            obj["center"] = [
                c[0] + rng.uniform(-jitter, jitter),
                c[1] + rng.uniform(-jitter, jitter),
                c[2] + dz,
            ]
    return Scene.from_dict(d), rng.uniform([0.42, -0.14, 0.16], [0.58, 0.14, 0.26])


@lru_cache(maxsize=1)
def _panda():
    from ..robot import Robot

    return Robot.panda()


def _arm_rows(chunk: Chunk) -> list[dict]:
    from ..control import ComputedTorque, track
    from ..pipeline import plan_trajectory

    robot = _panda()
    m = chunk.method
    rows = []
    for k in range(chunk.lo, chunk.hi):
        scene, target = lab_bench_variant(k, chunk.seed)
        opts = dict(BUDGET[m])
        if m == "rrt*":
            opts["seed"] = 1 + k + 100_000 * chunk.seed
        row = _row(chunk, k, delta_m=ARM_DELTA)
        t0 = time.perf_counter()
        try:
            traj = plan_trajectory(
                robot,
                scene,
                robot.ready,
                target,
                ARM_DELTA,
                method=m,
                search_options=opts,
                seed=k + 1,
            )
        except (PlanningError, InvalidInputError) as e:
            row.update(
                success=False,
                failure=f"{getattr(e, 'stage', 'input')}: {type(e).__name__}",
                wall_ms=1e3 * (time.perf_counter() - t0),
            )
            rows.append(row)
            continue
        run = track(robot, traj, controller=ComputedTorque(kp=400.0), model_error=0.1, seed=k)
        tm = traj.metrics
        row.update(
            success=True,
            wall_ms=1e3 * (time.perf_counter() - t0),
            runtime_ms=1e3 * float(traj.stages["total"]),
            length_m=float(tm["length"]),
            min_clearance_m=float(tm["min_clearance"]),
            curvature_mean=float(tm["curvature_mean"]),
            curvature_var=float(tm["curvature_var"]),
            max_acceleration=float(tm["max_ee_acceleration"]),
            tracking_error_cm=100 * float(run.ee_error_rms),
            energy_j=float(run.energy),
            cycle_time_s=float(traj.duration),
            joint_route=str(tm["joint_route"]),
        )
        rows.append(row)
    return rows


def _row(chunk: Chunk, i: int, **kw) -> dict[str, Any]:
    kind, name = chunk.workload.split("/", 1)
    row = {
        "table": {"plan": "1", "execute": "2", "episode": "3", "arm": "2-arm", "sweep": "sweep"}[
            kind
        ],
        "kind": kind,
        "workload": name,
        "method": chunk.method,
        "config": ",".join(f"{k}={v}" for k, v in chunk.options),
        "run_seed": chunk.seed,
        "seed": i,
    }
    row.update(kw)
    return row
