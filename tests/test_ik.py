"""IK: seeded random reachable targets, verified by independent forward kinematics."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest

from hevc_otpa.ik import REASONS, IKConfig, IKResult, solve_ik
from hevc_otpa.robot import Robot
from robots import CONTINUOUS_URDF

N_TARGETS = 100


@pytest.fixture(scope="module")
def panda() -> Robot:
    return Robot.panda(load_geometry=False)


@pytest.fixture(scope="module")
def ur5() -> Robot:
    return Robot.ur5(load_geometry=False)


@pytest.fixture(scope="module")
def robots(panda, ur5) -> dict[str, Robot]:
    return {"panda": panda, "ur5": ur5}


class IndependentFK:
    """Pose of the ee frame from a Pinocchio model built here, not the robot's."""

    def __init__(self, robot: Robot):
        model = pin.buildModelFromUrdf(str(robot.urdf_path))
        lock = [
            model.getJointId(str(n)) for n in model.names[1:] if str(n) not in robot.joint_names
        ]
        if lock:
            model = pin.buildReducedModel(model, lock, pin.neutral(model))
        self.model, self.data = model, model.createData()
        self.fid = model.getFrameId(robot.ee_frame)

    def __call__(self, q: np.ndarray) -> np.ndarray:
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.fid].homogeneous.copy()


def pose_errors(T: np.ndarray, target: np.ndarray) -> tuple[float, float]:
    pos = float(np.linalg.norm(T[:3, 3] - target[:3, 3]))
    rot = float(np.linalg.norm(pin.log3(T[:3, :3].T @ target[:3, :3])))
    return pos, rot


def random_targets(robot: Robot, n: int, seed: int) -> list[np.ndarray]:
    fk = IndependentFK(robot)
    rng = np.random.default_rng(seed)
    return [fk(rng.uniform(robot.lower, robot.upper)) for _ in range(n)]


def inside(robot: Robot, q: np.ndarray) -> bool:
    return bool(np.all(q >= robot.lower) and np.all(q <= robot.upper))


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_random_reachable_poses(name, robots):
    robot = robots[name]
    fk = IndependentFK(robot)
    cfg = IKConfig()
    n_ok = 0
    for target in random_targets(robot, N_TARGETS, seed=10):
        res = robot.ik(target, robot.ready)
        assert isinstance(res, IKResult) and res.reason in REASONS
        assert res.q.shape == (robot.nq,)
        if res.success:
            n_ok += 1
            assert res.reason == "converged"
            assert inside(robot, res.q)
            pos, rot = pose_errors(fk(res.q), target)
            assert pos < cfg.tol_pos and rot < cfg.tol_rot
            assert res.pos_error == pytest.approx(pos, abs=1e-12)
            assert res.rot_error == pytest.approx(rot, abs=1e-9)
    assert n_ok >= 0.99 * N_TARGETS


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_position_only_targets(name, robots):
    robot = robots[name]
    fk = IndependentFK(robot)
    n_ok = 0
    for target in random_targets(robot, 50, seed=11):
        res = solve_ik(robot, target[:3, 3], robot.ready)
        if res.success:
            n_ok += 1
            assert inside(robot, res.q)
            assert np.linalg.norm(fk(res.q)[:3, 3] - target[:3, 3]) < 1e-4
            assert math.isnan(res.rot_error)
    assert n_ok >= 49


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_unreachable_target(name, robots):
    robot = robots[name]
    T = np.eye(4)
    T[:3, 3] = [10.0, 0.0, 0.5]  # 10 m away
    for target in (T, T[:3, 3]):
        res = robot.ik(target, robot.ready)
        assert not res.success
        assert res.reason == "unreachable"
        assert res.pos_error > 8.0
        assert inside(robot, res.q)


def test_joint_limit_reason():
    # Tip target needs q1 = 1 rad but the limits are ±0.5 rad.
    robot = Robot.planar([1.0, 0.7], lower=-0.5, upper=0.5)
    x = [1.7 * math.cos(1.0), 1.7 * math.sin(1.0), 0.0]
    res = robot.ik(x, [0.0, 0.0], max_restarts=5)
    assert not res.success and res.reason == "joint_limit"
    assert inside(robot, res.q)


def test_unreachable_orientation_of_planar_arm():
    robot = Robot.planar([1.0, 0.7])
    T = np.eye(4)
    T[:3, :3] = pin.rpy.rpyToMatrix(1.0, 0.0, 0.0)  # tilted out of the plane
    T[:3, 3] = [1.0, 0.5, 0.0]
    res = robot.ik(T, [0.3, 0.3], max_restarts=5)
    assert not res.success and res.reason == "unreachable"


def test_planar_position_ik_closed_form():
    robot = Robot.planar([1.0, 0.7])
    res = robot.ik([1.2, 0.5, 0.0], [0.3, 0.3])
    assert res.success
    q1, q2 = res.q
    x = math.cos(q1) + 0.7 * math.cos(q1 + q2)
    y = math.sin(q1) + 0.7 * math.sin(q1 + q2)
    assert math.hypot(x - 1.2, y - 0.5) < 1e-4


def test_same_seed_same_result(panda):
    # Targets that need random restarts exercise the seeded generator.
    hard = []
    for target in random_targets(panda, 60, seed=12):
        res = panda.ik(target, panda.ready, time_budget=None)
        if res.restarts > 0:
            hard.append((target, res))
        if len(hard) == 3:
            break
    assert hard, "no target needed a restart"
    for target, first in hard:
        again = panda.ik(target, panda.ready, time_budget=None)
        np.testing.assert_array_equal(again.q, first.q)
        assert (again.iterations, again.restarts, again.success) == (
            first.iterations,
            first.restarts,
            first.success,
        )
    # The global numpy random state is neither used nor disturbed.
    state = np.random.get_state()[1].copy()  # noqa: NPY002 (the legacy global state)
    panda.ik(hard[0][0], panda.ready, time_budget=None)
    np.testing.assert_array_equal(np.random.get_state()[1], state)  # noqa: NPY002


def test_seed_outside_limits_is_projected(panda):
    target = panda.fk(panda.ready)
    seed = np.array(panda.ready)
    seed[3] = 1.0  # above the elbow's upper limit (-0.0698)
    res = panda.ik(target, seed)
    assert res.success and inside(panda, res.q)


def test_continuity_pulls_toward_previous_solution(panda):
    rng = np.random.default_rng(13)
    closer = 0
    trials = 0
    for target in random_targets(panda, 12, seed=14):
        q_star = solve_ik(panda, target, panda.ready).q
        q_prev = np.clip(q_star + rng.normal(0.0, 0.3, panda.nq), panda.lower, panda.upper)
        with_prev = panda.ik(target, panda.ready, q_prev=q_prev, continuity=0.1)
        without = panda.ik(target, panda.ready, continuity=0.0)
        if with_prev.success and without.success:
            trials += 1
            closer += np.linalg.norm(with_prev.q - q_prev) < np.linalg.norm(without.q - q_prev)
    assert trials >= 10 and closer >= 0.8 * trials


def test_wide_range_joints_unwrapped_toward_seed(ur5):
    """UR5 ±2π joints: a 2π-equivalent angle inside the limits closer to the seed is not left."""
    wide = (ur5.upper - ur5.lower) >= 2 * math.pi
    seed = np.array(ur5.ready)
    for target in random_targets(ur5, 40, seed=15):
        res = ur5.ik(target, seed)
        assert res.success
        for j in np.flatnonzero(wide):
            for k in (-1, 1):
                alt = res.q[j] + 2 * math.pi * k
                if ur5.lower[j] <= alt <= ur5.upper[j]:
                    assert abs(res.q[j] - seed[j]) <= abs(alt - seed[j]) + 1e-9


def test_continuous_joint_robot_unwrapped(tmp_path):
    path = tmp_path / "cont.urdf"
    path.write_text(CONTINUOUS_URDF)
    robot = Robot.from_urdf(path, ee_frame="tip")
    seed = np.array([4 * math.pi + 0.2, 0.1])
    target = robot.fk([0.5, 0.4])[:3, 3]
    res = robot.ik(target, seed)
    assert res.success
    assert abs(res.q[0] - seed[0]) <= math.pi  # the 4π-shifted copy of the solution
    np.testing.assert_allclose(robot.fk(res.q)[:3, 3], target, atol=1e-4)


def test_robot_ik_delegates_with_overrides(panda):
    target = random_targets(panda, 1, seed=16)[0]
    res = panda.ik(target, tol_pos=1e-7, tol_rot=1e-6)  # default seed: ready
    assert res.success and res.pos_error < 1e-7 and res.rot_error < 1e-6
    direct = solve_ik(panda, target, panda.ready, IKConfig(tol_pos=1e-7, tol_rot=1e-6))
    np.testing.assert_array_equal(direct.q, res.q)
    with pytest.raises(TypeError):
        panda.ik(target, no_such_option=1)


def test_se3_target_accepted(panda):
    target = random_targets(panda, 1, seed=17)[0]
    res = panda.ik(pin.SE3(target), panda.ready)
    assert res.success


# ---------------------------------------------------------- validation


@pytest.mark.parametrize(
    "target, what",
    [
        (np.zeros(2), r"target must have shape \(3,\)"),
        (np.zeros((4, 3)), r"target must have shape \(3,\)"),
        (np.array([0.3, math.nan, 0.5]), "target must be finite"),
        (np.full((4, 4), math.nan), "target must be finite"),
        (np.diag([2.0, 1.0, 1.0, 1.0]), "target .* homogeneous transform"),
        (np.diag([1.0, 1.0, -1.0, 1.0]), "target .* homogeneous transform"),
        ("xyz", "target must"),
    ],
)
def test_bad_target(panda, target, what):
    with pytest.raises(ValueError, match=what):
        panda.ik(target, panda.ready)


@pytest.mark.parametrize(
    "q, what",
    [
        (np.zeros(6), r"q_seed must have shape \(7,\)"),
        ([0, 0, 0, -1, 0, math.nan, 0], "q_seed must be finite"),
    ],
)
def test_bad_seed(panda, q, what):
    with pytest.raises(ValueError, match=what):
        solve_ik(panda, [0.4, 0.0, 0.4], q)


def test_bad_q_prev(panda):
    with pytest.raises(ValueError, match=r"q_prev must have shape \(7,\)"):
        panda.ik([0.4, 0.0, 0.4], panda.ready, q_prev=np.zeros(3))
    with pytest.raises(ValueError, match="q_prev must be finite"):
        panda.ik([0.4, 0.0, 0.4], panda.ready, q_prev=[math.inf] * 7)


@pytest.mark.parametrize(
    "field, value, what",
    [
        ("tol_pos", -1.0, "tol_pos must be > 0"),
        ("tol_rot", math.nan, "tol_rot must be a finite number"),
        ("max_iterations", 0, "max_iterations must be >= 1"),
        ("restart_spread", 1.5, "restart_spread"),
        ("time_budget", -0.1, "time_budget"),
        ("seed", 1.5, "seed must be an integer"),
    ],
)
def test_bad_config(field, value, what):
    with pytest.raises(ValueError, match=what):
        IKConfig(**{field: value})


def test_config_is_frozen():
    cfg = IKConfig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.tol_pos = 1.0  # type: ignore[misc]
    assert cfg.replace(seed=3).seed == 3 and cfg.seed == 0
