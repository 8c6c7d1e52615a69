"""Joint-space planning in the core (ho.plan_joint): certified paths on
MotionBenchMaker problems, checked independently (coal on the meshes along
every segment), determinism, failures."""

from __future__ import annotations

import numpy as np
import pytest

import hevc_otpa as ho
from arm_reference import CoalReference
from hevc_otpa import motionbenchmaker as mbm


@pytest.fixture(scope="module")
def robot():
    return mbm.robot()


@pytest.mark.parametrize(
    ("scenario", "index"), [(s, 1 + 37 * k) for k, s in enumerate(mbm.SCENARIOS)]
)
@pytest.mark.parametrize("delta", [0.0, 0.005])
def test_paths_are_certified_and_clear(robot, scenario, index, delta):
    p = mbm.problem(scenario, index)
    q0, q1 = p.request.start_q(robot), p.request.goal_q(robot)
    if delta > 0 and not (robot.is_safe(q0, p.scene, delta) and robot.is_safe(q1, p.scene, delta)):
        pytest.skip("the problem's goal is closer than Δ to an obstacle")
    jp = ho.plan_joint(robot, p.scene, q0, q1, delta, seed=3, timeout=10.0)
    Q = jp.q
    np.testing.assert_array_equal(Q[0], q0)
    np.testing.assert_array_equal(Q[-1], q1)
    assert all(robot.within_limits(q) for q in Q)
    # every segment certified by the core, and clear by coal at 20 mrad steps
    assert robot.certify_segments(Q[:-1], Q[1:], p.scene, delta).all()
    ref = CoalReference(robot, p.scene)
    assert ref.dense(Q, dq_max=0.02) >= delta - 1e-6
    assert jp.route == "joint-space" and jp.diagnostics["certified"]


def test_same_seed_same_path(robot):
    p = mbm.problem("box_panda", 12)
    q0, q1 = p.request.start_q(robot), p.request.goal_q(robot)
    a = ho.plan_joint(robot, p.scene, q0, q1, seed=7, timeout=30.0)
    b = ho.plan_joint(robot, p.scene, q0, q1, seed=7, timeout=30.0)
    np.testing.assert_array_equal(a.q, b.q)


def test_ompl_baseline_uses_the_same_checks(robot):
    p = mbm.problem("table_pick_panda", 5)
    q0, q1 = p.request.start_q(robot), p.request.goal_q(robot)
    jp = ho.plan_joint(robot, p.scene, q0, q1, planner="ompl-rrt-connect", timeout=20.0, seed=2)
    assert robot.certify_segments(jp.q[:-1], jp.q[1:], p.scene).all()


def test_failures(robot):
    p = mbm.problem("box_panda", 3)
    q0, q1 = p.request.start_q(robot), p.request.goal_q(robot)
    # push the grasp pose along joint 2 until it collides
    inside = next(
        q
        for d in np.linspace(0.0, 1.5, 61)
        if robot.within_limits(q := q1 + d * np.eye(7)[1]) and not robot.is_safe(q, p.scene)
    )
    with pytest.raises(ValueError, match="q_goal is not Δ-safe"):
        ho.plan_joint(robot, p.scene, q0, inside)
    with pytest.raises(ValueError, match="planner must be one of"):
        ho.plan_joint(robot, p.scene, q0, q1, planner="prm")
    with pytest.raises(ValueError, match="range must be finite and > 0"):
        ho.plan_joint(robot, p.scene, q0, q1, range=0.0)
    # a budget of no time: either the direct segment works or it says so
    try:
        ho.plan_joint(robot, p.scene, q0, q1, timeout=0.0)
    except ho.PlanningError as e:
        assert "timeout" in str(e)
