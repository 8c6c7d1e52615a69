"""Seeded arm episodes among moving obstacles and the success rate.

Workloads (:data:`WORKLOADS`), each on a planned trajectory of the bench
scene (``examples/scenes/lab_bench.yaml``: ready pose → one of
:data:`BENCH_GOALS`) or of a MotionBenchMaker problem (``"mbm-*"``):

``crossing``
    a hand-sized capsule (radius 4 cm, 15 cm long) crossing the workspace
    in a straight line at 0.2–1 m/s, aimed at a point of the arm's path at
    about the time the arm passes there, visible from 0.8 m away;
``box-parked``
    a box (8–12 cm) moved into the path over 0.3–0.6 s, arriving up to 0.3 s
    before the arm passes, and left there;
``stops-in-way``
    a ball (r 5 cm) that moves to a point of the path at 0.3–0.6 m/s,
    arriving up to 0.3 s before the arm passes, stops there for 0.5–2 s, then
    leaves.

Every obstacle keeps ≥ Δ + 3 cm from the arm resting at its start and at
its goal over its whole life (sampled every 20 ms): one that runs into the
arm before it moves, or parks on its goal, makes an episode no loop can
serve. What it does to the arm *between* them is the test.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InvalidInputError, PlanningError
from .execute import Execution, execute
from .obstacles import ConstantVelocity, MovingObstacle, Waypoints

__all__ = ["BENCH_GOALS", "WORKLOADS", "Episode", "SuccessRate", "arm_success_rate", "episode"]

WORKLOADS = ("crossing", "box-parked", "stops-in-way")
#: end-effector positions on the bench (m, base frame)
BENCH_POINTS = {
    "left": (0.30, 0.40, 0.35),
    "right": (0.30, -0.40, 0.30),
    "tray_left": (0.45, 0.10, 0.22),
    "tray_right": (0.45, -0.10, 0.22),
}
#: the bench motions: (from, to); the arm first goes ready → from
BENCH_GOALS = (("left", "right"), ("right", "left"), ("left", "tray_right"), ("right", "tray_left"))
BENCH_SCENE = "examples/scenes/lab_bench.yaml"
DELTA = 0.02
MARGIN = 0.005


@functools.cache
def _bench() -> tuple[Any, Any]:
    from pathlib import Path

    from ..robot import Robot
    from ..scene import Scene

    root = Path(__file__).resolve().parents[3]
    path = root / BENCH_SCENE
    if path.exists():
        scene = Scene.load(path)
    else:  # installed without the examples: the same scene is bundled
        scene = Scene.load(
            Path(__file__).resolve().parents[1] / "data" / "scenes" / "lab_bench.yaml"
        )
    return Robot.panda(), scene


@functools.cache
def _bench_traj(goal_index: int) -> Any:
    from ..pipeline import plan_trajectory

    robot, scene = _bench()
    a, b = BENCH_GOALS[goal_index]
    first = plan_trajectory(
        robot, scene, robot.ready, np.array(BENCH_POINTS[a]), clearance=DELTA + MARGIN
    )
    return plan_trajectory(
        robot, scene, first.q[-1], np.array(BENCH_POINTS[b]), clearance=DELTA + MARGIN
    )


_UNPLANNABLE: set[tuple[str, int]] = set()


@functools.cache
def _mbm_case(scenario: str, index: int) -> tuple[Any, Any, Any]:
    from .. import motionbenchmaker as mbm
    from ..pipeline import plan_trajectory

    robot = mbm.robot()
    p = mbm.problem(scenario, index)
    q0, q1 = p.request.start_q(robot), p.request.goal_q(robot)
    traj = plan_trajectory(robot, p.scene, q0, q1, clearance=DELTA + MARGIN, seed=index)
    return robot, p.scene, traj


@functools.cache
def _eligible(scenario: str, limit: int = 10) -> tuple[int, ...]:
    """The first ``limit`` problems of a MotionBenchMaker scenario whose start
    and goal keep Δ + the tracking margin (picking problems often do not)."""
    from .. import motionbenchmaker as mbm

    robot = mbm.robot()
    out = []
    for p in mbm.problems(scenario):
        q0, q1 = p.request.start_q(robot), p.request.goal_q(robot)
        if robot.is_safe(q0, p.scene, DELTA + MARGIN) and robot.is_safe(
            q1, p.scene, DELTA + MARGIN
        ):
            out.append(p.index)
            if len(out) == limit:
                break
    if not out:
        raise InvalidInputError(f"{scenario}: no problem whose start and goal keep Δ")
    return tuple(out)


@dataclass
class Episode:
    """One seeded episode: its inputs and, once run, its :class:`Execution`."""

    workload: str
    seed: int
    robot: Any
    scene: Any
    trajectory: Any
    obstacles: list
    execution: Execution | None = None
    info: dict = field(default_factory=dict)


def _ee_path(robot: Any, traj: Any, stride: int = 10) -> tuple[np.ndarray, np.ndarray]:
    idx = np.r_[0 : len(traj.t) : stride, len(traj.t) - 1]
    return traj.t[idx], np.array([robot.fk(traj.q[i])[:3, 3] for i in idx])


def _spares(robot, ob: MovingObstacle, configs, need: float, step: float = 0.02) -> bool:
    """Whether the obstacle keeps ``need`` (m) from the arm resting at each of
    ``configs`` (start and goal) over its whole life (sampled every ``step``
    s, ≤ 10 s): an obstacle that runs into the arm standing at its start, or
    parks on its goal, makes an episode no planner can serve."""
    from .obstacles import ObstacleSet

    obs = ObstacleSet(robot, [ob])
    t_end = min(ob.disappear, ob.appear + 10.0)
    for t in np.arange(ob.appear, t_end, step):
        env = obs.env_at(float(t))
        for q in configs:
            if env.check(np.asarray(q, dtype=np.float64), need, 0.0)[0] != "safe":
                return False
    return True


def _make(workload: str, rng: np.random.Generator, robot, traj) -> tuple[list, dict]:
    T, P = _ee_path(robot, traj)
    q0, q1 = traj.q[0], traj.q[-1]
    need = DELTA + 0.03
    for _attempt in range(50):
        u = rng.uniform(0.3, 0.7)
        i = int(round(u * (len(P) - 1)))
        target, t_pass = P[i], T[i]
        heading = rng.uniform(0, 2 * math.pi)
        d = np.array([math.cos(heading), math.sin(heading), rng.uniform(-0.2, 0.2)])
        d /= np.linalg.norm(d)
        if workload == "crossing":
            speed = rng.uniform(0.2, 1.0)
            t_hit = t_pass + rng.uniform(-0.2, 0.2)
            start = target - d * speed * t_hit
            appear = max(0.0, t_hit - 0.8 / speed)
            ob = MovingObstacle(
                "capsule", (0.04, 0.15), ConstantVelocity(start, d * speed),
                rpy=tuple(rng.uniform(-math.pi, math.pi, 3)), appear=appear,
                disappear=t_hit + 0.8 / speed, name="hand",
            )  # fmt: skip
            if _spares(robot, ob, (q0, q1), need):
                return [ob], {"speed": speed, "t_hit": t_hit}
            continue
        if workload == "box-parked":
            size = rng.uniform(0.08, 0.12, 3)
            move = rng.uniform(0.3, 0.6)
            t_arrive = max(move, t_pass + rng.uniform(-0.3, 0.0))
            start = target + 0.5 * d
            ob = MovingObstacle(
                "box", size, Waypoints([t_arrive - move, t_arrive], [start, target]),
                rpy=(0.0, 0.0, rng.uniform(-math.pi, math.pi)), name="box",
            )  # fmt: skip
            if _spares(robot, ob, (q0, q1), need):
                return [ob], {"t_arrive": t_arrive}
            continue
        if workload == "stops-in-way":
            speed = rng.uniform(0.3, 0.6)
            dwell = rng.uniform(0.5, 2.0)
            # it arrives up to 0.3 s before the arm passes, from where it is at t = 0
            t_arrive = max(0.2, t_pass - rng.uniform(0.0, 0.3))
            start = target + speed * t_arrive * d
            t0 = 0.0
            away = target + 0.6 * np.cross(d, [0.0, 0.0, 1.0])
            ob = MovingObstacle(
                "sphere", 0.05,
                Waypoints([t0, t_arrive, t_arrive + dwell, t_arrive + dwell + 0.6 / speed],
                          [start, target, target, away]),
                name="ball",
            )  # fmt: skip
            if _spares(robot, ob, (q0, q1), need):
                return [ob], {"speed": speed, "dwell": dwell}
            continue
        raise InvalidInputError(f"workload must be one of {WORKLOADS}, got {workload!r}")
    raise PlanningError(f"{workload}: no obstacle placement clear of start and goal")


def episode(workload: str, seed: int, scenario: str = "bench") -> Episode:
    """The seeded episode ``seed`` of ``workload`` on ``scenario`` ("bench" or
    a MotionBenchMaker scenario name, e.g. "box_panda": one of its first ten
    problems whose start and goal keep Δ + the margin)."""
    rng = np.random.default_rng([seed, WORKLOADS.index(workload) if workload in WORKLOADS else 99])
    if scenario == "bench":
        robot, scene = _bench()
        g = int(rng.integers(len(BENCH_GOALS)))
        traj = _bench_traj(g)
        where = {"goal": BENCH_GOALS[g]}
    else:
        choices = _eligible(scenario)
        first = int(rng.integers(len(choices)))
        for k in range(len(choices)):  # the next problem if the planner fails on one
            index = int(choices[(first + k) % len(choices)])
            if (scenario, index) in _UNPLANNABLE and k + 1 < len(choices):
                continue
            try:
                robot, scene, traj = _mbm_case(scenario, index)
                break
            except PlanningError:
                _UNPLANNABLE.add((scenario, index))
                if k + 1 == len(choices):
                    raise
        where = {"problem": f"{scenario}/{index:04d}"}
    obstacles, info = _make(workload, rng, robot, traj)
    return Episode(workload, seed, robot, scene, traj, obstacles, info={**where, **info})


@dataclass
class SuccessRate:
    """Aggregate of :func:`arm_success_rate`."""

    workload: str
    scenario: str
    planner: str
    episodes: list
    rows: list

    def summary(self) -> dict:
        n = len(self.rows)
        ok = [r for r in self.rows if r["success"]]
        lat = np.array([x for r in self.rows for x in r["latencies"]], dtype=np.float64)
        ttg = np.array([r["time_to_goal"] for r in ok], dtype=np.float64)
        return {
            "workload": self.workload,
            "scenario": self.scenario,
            "planner": self.planner,
            "episodes": n,
            "success": len(ok) / n if n else float("nan"),
            "arm_caused": sum(r["arm_caused"] for r in self.rows),
            "unavoidable": sum(r["unavoidable"] for r in self.rows),
            "timeouts": sum(r["reason"] == "timeout" for r in self.rows),
            "time_to_goal_median": float(np.median(ttg)) if ttg.size else float("nan"),
            "replans": int(lat.size),
            "latency_median": float(np.median(lat)) if lat.size else float("nan"),
            "latency_p95": float(np.percentile(lat, 95)) if lat.size else float("nan"),
            "stops": sum(r["stops"] for r in self.rows),
        }


def arm_success_rate(
    workload: str = "crossing",
    episodes: int = 20,
    seed: int = 0,
    *,
    scenario: str = "bench",
    planner: str = "rrt-connect",
    latency: str = "deadline",
    progress: bool = True,
    keep: bool = False,
    **execute_options: Any,
) -> SuccessRate:
    """Run ``episodes`` seeded episodes (seeds ``seed, seed+1, ...``) of
    ``workload`` and aggregate (see :class:`SuccessRate.summary`); ``planner``
    "ompl" is the stop-and-replan-from-scratch baseline. ``keep`` keeps the
    executions (memory: ~1 MB each)."""
    if workload not in WORKLOADS:
        raise InvalidInputError(f"workload must be one of {WORKLOADS}, got {workload!r}")
    from tqdm.auto import tqdm

    rows, kept = [], []
    it = range(seed, seed + int(episodes))
    bar = tqdm(it, desc=f"{workload}/{scenario}/{planner}", disable=not progress, leave=False)
    for s in bar:
        ep = episode(workload, s, scenario)
        ex = execute(
            ep.robot, ep.scene, ep.trajectory, ep.obstacles, seed=s, clearance=DELTA,
            tracking_margin=MARGIN, planner=planner, latency=latency, **execute_options,
        )  # fmt: skip
        rows.append(
            {
                "seed": s,
                "success": ex.success,
                "reason": ex.reason,
                "arm_caused": ex.arm_caused,
                "unavoidable": ex.unavoidable,
                "time_to_goal": ex.time_to_goal,
                "nominal_duration": float(ep.trajectory.duration),
                "min_clearance": ex.min_clearance,
                "stops": ex.stops,
                "latencies": ex.continuation_latencies.tolist(),
                "attempt_latencies": ex.replan_latencies.tolist(),
            }
        )
        if keep:
            ep.execution = ex
            kept.append(ep)
        ok = sum(r["success"] for r in rows)
        bar.set_postfix(success=f"{ok}/{len(rows)}")
    return SuccessRate(workload, scenario, planner, kept, rows)
