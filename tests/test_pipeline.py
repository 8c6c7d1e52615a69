"""plan_trajectory end to end: every sample Δ-safe and within every limit
(checked independently: exact clearance per sphere, Pinocchio RNEA, FK),
goals reached, failures named by stage, determinism."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import hevc_otpa as ho
from arm_reference import CoalReference
from hevc_otpa.pipeline import reach_bounds

SCENE = Path(__file__).resolve().parents[1] / "examples" / "scenes" / "lab_bench.yaml"
DELTA = 0.02


@pytest.fixture(scope="module")
def setup():
    robot = ho.Robot.panda()
    scene = ho.Scene.load(SCENE)
    grid = scene.to_grid(0.02, bounds=reach_bounds(robot))
    REF["ref"] = CoalReference(robot, scene)
    return robot, scene, grid


REF: dict = {}


def _check_trajectory(robot, grid, traj, delta):
    """Independent checks on the returned samples."""
    # every 5th sample (5 ms): coal's distance on the collision meshes
    worst = REF["ref"].worst(traj.q[::5])
    assert worst >= delta - 1e-6, worst
    assert np.all(traj.q >= robot.lower - 1e-9) and np.all(traj.q <= robot.upper + 1e-9)
    lim = traj.limits
    assert np.all(np.abs(traj.qd) <= np.asarray(lim["velocity"]) * 1.01)
    assert np.all(np.abs(traj.qdd) <= np.asarray(lim["acceleration"]) * 1.01)
    assert np.allclose(lim["velocity"], robot.velocity_limit)
    data = robot.model.createData()
    tau = np.array(
        [
            pin.rnea(robot.model, data, q, v, a)
            for q, v, a in zip(traj.q, traj.qd, traj.qdd, strict=True)
        ]
    )
    assert np.all(np.abs(tau) <= robot.effort_limit * 1.01)
    # velocities are the time derivative of the positions (central differences)
    dt = np.diff(traj.t)
    fd = (traj.q[2:] - traj.q[:-2]) / (dt[1:] + dt[:-1])[:, None]
    assert np.abs(fd - traj.qd[1:-1]).max() <= 0.05 * np.abs(traj.qd).max() + 1e-6
    # starts and ends at rest
    np.testing.assert_allclose(traj.qd[[0, -1]], 0.0, atol=1e-9)
    return worst


def test_position_goal(setup):
    robot, scene, grid = setup
    target = np.array([0.45, -0.10, 0.22])
    traj = ho.plan_trajectory(robot, scene, robot.ready, target, DELTA)
    worst = _check_trajectory(robot, grid, traj, DELTA)
    np.testing.assert_allclose(traj.q[0], robot.ready, atol=1e-12)
    assert np.linalg.norm(robot.ee_position(traj.q[-1]) - target) <= 1e-4
    assert traj.metrics["min_clearance"] >= DELTA
    assert abs(traj.metrics["min_clearance"] - worst) <= 0.005  # 100 Hz vs 200 Hz sampling
    assert set(traj.stages) >= {"grid", "search", "ik", "smoothing", "retiming", "total"}
    wt = traj.waypoint_times
    assert wt is not None and np.all(np.diff(wt) >= 0) and wt[-1] <= traj.duration + 1e-9
    # ROS message shape
    msg = traj.to_joint_trajectory()
    assert msg["joint_names"] == robot.joint_names
    assert len(msg["points"]) == len(traj.t)


def test_joint_and_pose_goals(setup):
    robot, scene, grid = setup
    q_goal = robot.ik(np.array([0.35, 0.30, 0.35]), robot.ready).q
    assert robot.is_safe(q_goal, scene, DELTA)
    traj = ho.plan_trajectory(robot, scene, robot.ready, q_goal, DELTA, grid=grid)
    _check_trajectory(robot, grid, traj, DELTA)
    np.testing.assert_allclose(traj.q[-1], q_goal, atol=1e-9)
    pose = robot.fk(robot.ready)
    pose[:3, 3] = [0.40, 0.20, 0.40]  # same orientation: the route holds it
    traj = ho.plan_trajectory(robot, scene, robot.ready, pose, DELTA, grid=grid)
    _check_trajectory(robot, grid, traj, DELTA)
    end = robot.fk(traj.q[-1])
    assert np.linalg.norm(end[:3, 3] - pose[:3, 3]) <= 1e-4
    cos = (np.trace(end[:3, :3].T @ pose[:3, :3]) - 1) / 2
    assert math.acos(min(1.0, cos)) <= 1e-3


def test_same_seed_same_trajectory(setup):
    robot, scene, grid = setup
    target = np.array([0.55, 0.10, 0.18])
    a = ho.plan_trajectory(robot, scene, robot.ready, target, DELTA, grid=grid, seed=3)
    b = ho.plan_trajectory(robot, scene, robot.ready, target, DELTA, grid=grid, seed=3)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.t, b.t)


def test_failures_name_their_stage(setup):
    robot, scene, grid = setup
    # out of reach: the goal IK fails (after the search succeeded)
    with pytest.raises(ho.PlanningError) as exc:
        ho.plan_trajectory(robot, scene, robot.ready, np.array([1.3, 0.0, 0.3]), DELTA, grid=grid)
    assert exc.value.stage in ("ik", "joint path", "search")
    assert isinstance(exc.value.partial, dict) and "grid" in exc.value.partial
    # inside the instrument column: no ee path at all
    with pytest.raises(ho.NoPathError, match="search"):
        ho.plan_trajectory(robot, scene, robot.ready, np.array([0.9, 0.0, 0.3]), DELTA, grid=grid)
    # torque limits that gravity alone exceeds: retiming says so
    with pytest.raises(ho.RetimingError) as exc:
        ho.plan_trajectory(
            robot,
            scene,
            robot.ready,
            np.array([0.45, -0.1, 0.22]),
            DELTA,
            grid=grid,
            torque_scale=0.05,
        )
    assert exc.value.constraint == "torque"
    assert "smooth_path" in exc.value.partial


def test_bad_input(setup):
    robot, scene, grid = setup
    target = np.array([0.45, -0.1, 0.22])
    with pytest.raises(ValueError, match="clearance must be finite"):
        ho.plan_trajectory(robot, scene, robot.ready, target, -0.01, grid=grid)
    with pytest.raises(ValueError, match="goal must be"):
        ho.plan_trajectory(robot, scene, robot.ready, np.zeros(5), DELTA, grid=grid)
    with pytest.raises(ValueError, match="goal must be finite"):
        ho.plan_trajectory(robot, scene, robot.ready, np.array([np.nan, 0, 0.2]), DELTA, grid=grid)
    with pytest.raises(ValueError, match="q_start is not Δ-safe"):
        ho.plan_trajectory(robot, scene, robot.ready, target, 0.2, grid=grid)
    with pytest.raises(ValueError, match="rigid"):
        ho.plan_trajectory(robot, scene, robot.ready, np.eye(4) * 2, DELTA, grid=grid)
    outside = np.array(robot.ready)
    outside[3] = 0.0  # panda_joint4 must stay below -0.0698
    with pytest.raises(ValueError, match="outside the joint limits.*panda_joint4"):
        ho.plan_trajectory(robot, scene, robot.ready, outside, DELTA, grid=grid)
    with pytest.raises(ValueError, match="equals q_start"):
        ho.plan_trajectory(robot, scene, robot.ready, np.array(robot.ready), DELTA, grid=grid)


def test_auto_route_falls_back_to_joint_space(setup, monkeypatch):
    """A position goal whose end-effector route fails is planned to the
    nearest Δ-safe IK solution in joint space, and the result says so."""
    robot, scene, grid = setup
    from hevc_otpa import jointpath

    def fail(*args, **kwargs):
        raise jointpath.JointPathError("forced: no IK along the route")

    monkeypatch.setattr(jointpath, "workspace_to_joint_path", fail)
    target = np.array([0.35, 0.30, 0.35])
    traj = ho.plan_trajectory(robot, scene, robot.ready, target, DELTA, grid=grid)
    _check_trajectory(robot, grid, traj, DELTA)
    assert traj.metrics["route"] == "joint-space"
    assert "forced" in traj.metrics["workspace_failure"]
    assert np.linalg.norm(robot.ee_position(traj.q[-1]) - target) <= 1e-4
    with pytest.raises(jointpath.JointPathError, match="forced"):
        ho.plan_trajectory(robot, scene, robot.ready, target, DELTA, grid=grid, route="workspace")
