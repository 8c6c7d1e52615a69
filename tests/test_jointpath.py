"""workspace_to_joint_path and the OMPL backend (issue "Arm, part 1")."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import hevc_otpa as ho
from arm_reference import CoalReference

pytest.importorskip("pinocchio")
pytest.importorskip("ompl")

from hevc_otpa import ompl_backend  # noqa: E402
from hevc_otpa.jointpath import IKError, JointPath, workspace_to_joint_path  # noqa: E402

SCENE = Path(__file__).resolve().parents[1] / "examples" / "scenes" / "lab_bench.yaml"
DELTA = 0.01


@pytest.fixture(scope="module")
def setup():
    scene = ho.Scene.load(SCENE)
    robot = ho.Robot.panda()
    q0 = np.array(robot.ready)
    # the grid guides the end-effector search; the scene is the world
    return robot, scene.to_grid(0.02), q0, scene, CoalReference(robot, scene)


def _independent_check(robot, ref, Q, delta, dq_max=0.002):
    """Fine joint-space sampling of coal's mesh distance (and the limits)."""
    assert all(robot.within_limits(q) for q in Q)
    worst = ref.dense(Q, dq_max)
    assert worst >= delta - 1e-6, worst
    return worst


def test_workspace_route_follows_theta_star_path(setup):
    robot, grid, q0, scene, ref = setup
    p0 = robot.ee_position(q0)
    ee = ho.plan(grid, p0, (0.35, 0.35, 0.35), method="theta*", clearance=0.06).path
    jp = workspace_to_joint_path(robot, scene, ee, q0, DELTA, step=0.005)
    assert isinstance(jp, JointPath)
    assert jp.route == "workspace"
    assert jp.q.shape == (len(jp.ee_path), robot.nq)
    np.testing.assert_array_equal(jp.q[0], q0)
    # consecutive dense targets at most 5 mm apart, passing through the input waypoints
    assert np.linalg.norm(np.diff(jp.ee_path, axis=0), axis=1).max() <= 0.005 + 1e-12
    for w in ee[1:]:
        assert np.linalg.norm(jp.ee_path - w, axis=1).min() < 1e-9
    # FK at the waypoints matches the targets; midpoints stay near the polyline
    fk = np.array([robot.ee_position(q) for q in jp.q])
    assert np.linalg.norm(fk - jp.ee_path, axis=1).max() < 2e-4
    mids = np.array(
        [robot.ee_position(0.5 * (a + b)) for a, b in zip(jp.q[:-1], jp.q[1:], strict=True)]
    )
    chord = 0.5 * (jp.ee_path[:-1] + jp.ee_path[1:])
    assert np.linalg.norm(mids - chord, axis=1).max() < 2e-3
    assert np.abs(np.diff(jp.q, axis=0)).max() <= 0.15
    _independent_check(robot, ref, jp.q, DELTA)


def test_keep_orientation(setup):
    robot, grid, q0, scene, ref = setup
    p0 = robot.ee_position(q0)
    ee = np.array([p0, p0 + (0.0, 0.15, -0.1)])
    jp = workspace_to_joint_path(robot, scene, ee, q0, DELTA, keep_orientation=True)
    assert jp.route == "workspace"
    R0 = robot.fk(q0)[:3, :3]
    for q in jp.q:
        R = robot.fk(q)[:3, :3]
        assert np.linalg.norm(R.T @ R0 - np.eye(3)) < 1e-2
    _independent_check(robot, ref, jp.q, DELTA)


def _through_obstacle(robot, q0):
    # the middle waypoint is inside the instrument head: the ee cannot follow it
    p0 = robot.ee_position(q0)
    return np.array([p0, (0.55, 0.0, 0.46), (0.3, -0.3, 0.35)])


def test_fallback_joint_space_is_certified_and_seeded(setup):
    robot, grid, q0, scene, ref = setup
    ee = _through_obstacle(robot, q0)
    jp = workspace_to_joint_path(robot, scene, ee, q0, DELTA, seed=7)
    assert jp.route == "joint-space"
    assert "workspace_failure" in jp.diagnostics
    np.testing.assert_array_equal(jp.q[0], q0)
    assert np.linalg.norm(robot.ee_position(jp.q[-1]) - ee[-1]) < 2e-4
    for a, b in zip(jp.q[:-1], jp.q[1:], strict=True):
        assert robot.segment_is_safe(a, b, scene, DELTA)
    _independent_check(robot, ref, jp.q, DELTA)
    again = workspace_to_joint_path(robot, scene, ee, q0, DELTA, seed=7)
    np.testing.assert_array_equal(again.q, jp.q)


def test_no_fallback_raises(setup):
    robot, grid, q0, scene, ref = setup
    with pytest.raises(ho.PlanningError, match="workspace route failed"):
        workspace_to_joint_path(
            robot, scene, _through_obstacle(robot, q0), q0, DELTA, fallback=False
        )


def test_unreachable_target_raises(setup):
    robot, grid, q0, scene, ref = setup
    p0 = robot.ee_position(q0)
    with pytest.raises(IKError, match="no Δ-safe IK solution") as info:
        workspace_to_joint_path(robot, scene, np.array([p0, (1.6, 0.0, 0.4)]), q0, DELTA)
    assert isinstance(info.value, ho.PlanningError)
    assert "unreachable" in str(info.value)


def test_bad_inputs(setup):
    robot, grid, q0, scene, ref = setup
    p0 = robot.ee_position(q0)
    with pytest.raises(ValueError, match="ee_path"):
        workspace_to_joint_path(robot, scene, np.zeros((2, 2)), q0, DELTA)
    with pytest.raises(ValueError, match="FK"):
        workspace_to_joint_path(robot, scene, np.array([p0 + 0.1, p0]), q0, DELTA)


# ---------------------------------------------------------------- OMPL backend


def _box_world():
    def valid(q):  # returns numpy.bool_: the wrapper must convert (nanobind bad_cast)
        return ~((40 < q[0] < 60) & (q[1] < 80))

    def motion(a, b):
        ts = np.linspace(0.0, 1.0, 400)
        return all(valid(a + t * (b - a)) for t in ts)

    return valid, motion


@pytest.mark.parametrize("planner", ["rrtconnect", "rrtstar"])
def test_ompl_backend_certified(planner):
    valid, motion = _box_world()
    res = ompl_backend.plan_joint_path(
        [0, 0],
        [100, 100],
        [5.5, 5.5],
        [90.5, 90.5],
        valid,
        motion,
        planner=planner,
        time_limit=1.0,  # an easy problem; the budget only matters on a loaded machine
        seed=3,
    )
    np.testing.assert_array_equal(res.path[0], [5.5, 5.5])
    np.testing.assert_array_equal(res.path[-1], [90.5, 90.5])
    assert ompl_backend.certify_path(res.path, motion) == -1
    assert res.stats["motion_calls"] > 0


def test_ompl_backend_seeded():
    valid, motion = _box_world()
    runs = [
        ompl_backend.plan_joint_path(
            [0, 0], [100, 100], [5.5, 5.5], [90.5, 90.5], valid, motion, seed=s, time_limit=0.5
        ).raw_path
        for s in (5, 5, 6)
    ]
    np.testing.assert_array_equal(runs[0], runs[1])


def test_ompl_backend_never_returns_uncertified():
    valid, motion = _box_world()
    with pytest.raises(ho.PlanningError, match="re-certify"):
        ompl_backend.plan_joint_path(
            [0, 0],
            [100, 100],
            [5.5, 5.5],
            [90.5, 90.5],
            valid,
            motion,
            time_limit=0.2,
            seed=3,
            certify=lambda a, b: False,
        )
    with pytest.raises(ho.PlanningError, match="no exact"):
        ompl_backend.plan_joint_path(
            [0, 0],
            [100, 100],
            [5.5, 5.5],
            [90.5, 90.5],
            valid,
            lambda a, b: False,
            time_limit=0.05,
            seed=3,
        )
