"""plan_trajectory on a sample of the bundled MotionBenchMaker problems:
every returned trajectory starts and ends at the requested states at rest,
stays inside its limits at every sample (RNEA torque computed here), and
keeps Δ on the robot's meshes at 100 Hz by coal (an independent checker).
All 300 problems: ``python benches/bench_mbm.py`` (BENCHMARKS.md)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import hevc_otpa as ho
from arm_reference import CoalReference
from hevc_otpa import motionbenchmaker as mbm


@pytest.fixture(scope="module")
def robot():
    return mbm.robot()


CASES = [(s, 7 + 31 * k, d) for k, s in enumerate(mbm.SCENARIOS) for d in (0.0, 0.005)]


@pytest.mark.parametrize(("scenario", "index", "delta"), CASES)
def test_trajectory_keeps_its_promises(robot, scenario, index, delta):
    p = mbm.problem(scenario, index)
    q0, qg = p.request.start_q(robot), p.request.goal_q(robot)
    traj = ho.plan_trajectory(robot, p.scene, q0, qg, delta, seed=2)
    assert traj.metrics["route"] == "joint-space"
    assert traj.metrics["certified_clearance"] == delta
    np.testing.assert_allclose(traj.q[0], q0, atol=1e-9)
    np.testing.assert_allclose(traj.q[-1], qg, atol=1e-9)
    np.testing.assert_allclose(traj.qd[[0, -1]], 0.0, atol=1e-9)
    lim = traj.limits
    assert np.all(np.abs(traj.qd) <= np.asarray(lim["velocity"]))
    assert np.all(np.abs(traj.qdd) <= np.asarray(lim["acceleration"]))
    data = robot.model.createData()
    tau = np.array(
        [
            pin.rnea(robot.model, data, q, v, a)
            for q, v, a in zip(traj.q, traj.qd, traj.qdd, strict=True)
        ]
    )
    assert np.all(np.abs(tau) <= np.asarray(lim["torque"]))
    assert np.all(traj.q >= robot.lower) and np.all(traj.q <= robot.upper)
    ref = CoalReference(robot, p.scene)
    stride = round(0.01 / (traj.t[1] - traj.t[0]))
    d = [ref.distances(q)[0] for q in np.vstack([traj.q[::stride], traj.q[-1:]])]
    assert min(d) >= delta - 1e-9, min(d)


def test_same_seed_same_trajectory(robot):
    p = mbm.problem("bookshelf_small_panda", 12)
    q0, qg = p.request.start_q(robot), p.request.goal_q(robot)
    a = ho.plan_trajectory(robot, p.scene, q0, qg, 0.0, seed=5)
    b = ho.plan_trajectory(robot, p.scene, q0, qg, 0.0, seed=5)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.t, b.t)


def test_unreachable_goal_names_the_stage(robot):
    p = mbm.problem("box_panda", 3)
    q0 = p.request.start_q(robot)
    inside = p.request.goal_q(robot).copy()
    # a goal configuration in collision: refused by the IK/goal stage, with the reason
    for k in range(200):
        q = robot.random_configuration(k)
        if not robot.is_safe(q, p.scene, 0.0):
            inside = q
            break
    with pytest.raises(ho.PlanningError, match="not Δ-safe"):
        ho.plan_trajectory(robot, p.scene, q0, inside, 0.0)
