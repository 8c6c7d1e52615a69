"""The geometric paths the retiming benchmarks time (``bench_jerk.py``,
``bench_retime_speed.py``): the demo trajectory's path, seeded Panda random
walks, and MotionBenchMaker joint paths through ``plan_joint`` + ``smooth``."""

from __future__ import annotations

from importlib import resources

import numpy as np

import hevc_otpa as ho
from hevc_otpa import motionbenchmaker as mbm
from hevc_otpa.retiming import chord_length_path


def demo_paths():
    robot = ho.Robot.panda()
    scene = ho.Scene.load(str(resources.files("hevc_otpa") / "data" / "scenes" / "lab_bench.yaml"))
    traj = ho.plan_trajectory(
        robot, scene, robot.ready, np.array([0.45, -0.10, 0.22]), 0.02, jerk_limit=None
    )
    return robot, [("demo", traj.path)]


def walk_paths(n: int):
    robot = ho.Robot.panda(load_geometry=False)
    return robot, [(f"walk{k}", chord_length_path(robot.random_walk(6, seed=k))) for k in range(n)]


def mbm_paths(per: int):
    robot = mbm.robot()
    out = []
    for sc in mbm.SCENARIOS:
        for p in mbm.problems(sc, range(1, per + 1)):
            q0, q1 = p.request.start_q(robot), p.request.goal_q(robot)
            try:
                jp = ho.plan_joint(robot, p.scene, q0, q1, 0.0, seed=1)
            except ho.PlanningError:
                continue
            try:
                path, _ = ho.smooth(robot, jp.q, p.scene, 0.0)
            except ho.PlanningError:
                path = chord_length_path(jp.q)
            out.append((p.name, path))
    return robot, out
