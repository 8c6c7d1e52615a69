"""Robot: loading, limits, FK and Jacobians against Pinocchio called directly."""

from __future__ import annotations

import importlib.metadata
import math
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

from hevc_otpa.robot import Robot, RobotDataNotFoundError, example_robot_data_dir
from robots import CONTINUOUS_URDF

PANDA_READY = [0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4]
UR_HOME = [0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0]


@pytest.fixture(scope="module")
def panda() -> Robot:
    return Robot.panda()


@pytest.fixture(scope="module")
def ur5() -> Robot:
    return Robot.ur5()


def fresh_model(robot: Robot) -> pin.Model:
    """The robot's URDF loaded by Pinocchio directly, with the same joints locked."""
    model = pin.buildModelFromUrdf(str(robot.urdf_path))
    lock = [model.getJointId(str(n)) for n in model.names[1:] if str(n) not in robot.joint_names]
    if lock:
        model = pin.buildReducedModel(model, lock, pin.neutral(model))
    return model


def urdf_limits(robot: Robot) -> dict[str, tuple[float, float, float, float]]:
    """{joint: (lower, upper, velocity, effort)} parsed from the URDF text."""
    root = ET.parse(robot.urdf_path).getroot()
    out = {}
    for j in root.iter("joint"):
        lim = j.find("limit")
        if j.get("type") in ("revolute", "prismatic") and lim is not None:
            out[j.get("name")] = tuple(
                float(lim.get(k)) for k in ("lower", "upper", "velocity", "effort")
            )
    return out


# ---------------------------------------------------------------- loading


def test_example_robot_data_dir_found():
    robots = example_robot_data_dir()
    assert (robots / "panda_description" / "urdf" / "panda.urdf").is_file()
    assert (robots / "ur_description" / "urdf" / "ur5_robot.urdf").is_file()


def test_example_robot_data_missing_gives_clear_error(monkeypatch, tmp_path):
    def no_dist(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.delenv("EXAMPLE_ROBOT_DATA_MODEL_DIR", raising=False)
    monkeypatch.setattr(importlib.metadata, "distribution", no_dist)
    monkeypatch.setattr(sys, "path", [str(tmp_path)])
    monkeypatch.setattr(sys, "prefix", str(tmp_path))
    monkeypatch.setattr(sys, "base_prefix", str(tmp_path))
    with pytest.raises(RobotDataNotFoundError, match="example-robot-data not found"):
        example_robot_data_dir()


def test_env_var_overrides_location(monkeypatch):
    robots = example_robot_data_dir()
    monkeypatch.setenv("EXAMPLE_ROBOT_DATA_MODEL_DIR", str(robots))
    assert example_robot_data_dir() == robots


def test_panda_has_7_dof_after_locking_fingers(panda):
    assert panda.nq == panda.nv == 7
    assert panda.model.nq == 7
    assert panda.joint_names == [f"panda_joint{i}" for i in range(1, 8)]
    assert panda.ee_frame == "panda_hand_tcp"
    assert panda.model.frames[panda.ee_frame_id].name == "panda_hand_tcp"
    assert bool(np.all(panda.is_revolute))


def test_ur5_joints_and_ee(ur5):
    assert ur5.nq == ur5.nv == 6
    assert ur5.ee_frame == "tool0"
    assert ur5.joint_names[0] == "shoulder_pan_joint"
    assert bool(np.all(ur5.is_revolute))


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_limits_equal_the_urdf(name, panda, ur5):
    robot = {"panda": panda, "ur5": ur5}[name]
    lim = urdf_limits(robot)
    expected = np.array([lim[j] for j in robot.joint_names])
    np.testing.assert_array_equal(robot.lower, expected[:, 0])
    np.testing.assert_array_equal(robot.upper, expected[:, 1])
    np.testing.assert_array_equal(robot.velocity_limit, expected[:, 2])
    np.testing.assert_array_equal(robot.effort_limit, expected[:, 3])
    assert not robot.lower.flags.writeable


def test_ready_poses(panda, ur5):
    np.testing.assert_allclose(panda.ready, PANDA_READY, atol=1e-4)  # SRDF "default"
    np.testing.assert_allclose(ur5.ready, UR_HOME, atol=1e-12)
    assert panda.within_limits(panda.ready) and ur5.within_limits(ur5.ready)
    assert panda.srdf_path is not None and panda.srdf_path.name == "panda.srdf"


def test_collision_model_with_srdf_pairs_removed(panda):
    g = panda.collision_model
    assert g.ngeoms > 0
    n_all = g.ngeoms * (g.ngeoms - 1) // 2
    assert 0 < len(g.collisionPairs) < n_all


def test_other_example_robots_load():
    r = Robot.from_example_robot_data("ur10", load_geometry=False)
    assert r.nq == 6 and r.ee_frame == "tool0"
    with pytest.raises(ValueError, match="name 'no_such_robot'"):
        Robot.from_example_robot_data("no_such_robot")


# ---------------------------------------------------------- kinematics


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_fk_and_jacobian_match_pinocchio(name, panda, ur5):
    robot = {"panda": panda, "ur5": ur5}[name]
    model = fresh_model(robot)
    data = model.createData()
    fid = model.getFrameId(robot.ee_frame)
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = rng.uniform(robot.lower, robot.upper)
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacement(model, data, fid)
        T = data.oMf[fid].homogeneous
        np.testing.assert_allclose(robot.fk(q), T, atol=1e-12)
        np.testing.assert_allclose(robot.ee_pose(q), T, atol=1e-12)
        np.testing.assert_allclose(robot.ee_position(q), T[:3, 3], atol=1e-12)
        for ref in ("LOCAL_WORLD_ALIGNED", "LOCAL", "WORLD"):
            J = pin.computeFrameJacobian(model, data, q, fid, pin.ReferenceFrame.names[ref])
            np.testing.assert_allclose(robot.jacobian(q, reference=ref), J, atol=1e-12)
        assert robot.jacobian(q).shape == (6, robot.nv)


def test_jacobian_matches_finite_differences(panda):
    rng = np.random.default_rng(2)
    q = rng.uniform(panda.lower, panda.upper)
    J = panda.jacobian(q)  # LOCAL_WORLD_ALIGNED: linear rows = d(position)/dq
    h = 1e-6
    num = np.empty((3, panda.nv))
    for i in range(panda.nv):
        dq = np.zeros(panda.nq)
        dq[i] = h
        num[:, i] = (panda.ee_position(q + dq) - panda.ee_position(q - dq)) / (2 * h)
    np.testing.assert_allclose(J[:3], num, atol=1e-7)


def test_fk_frames(panda):
    q = panda.ready
    names = ["panda_link3", "panda_hand_tcp"]
    poses = panda.fk_frames(q, names)
    assert poses.shape == (2, 4, 4)
    np.testing.assert_allclose(poses[1], panda.fk(q), atol=1e-14)
    np.testing.assert_allclose(poses[0], panda.fk(q, frame="panda_link3"), atol=1e-14)
    assert panda.fk_frames(q).shape == (panda.model.nframes, 4, 4)


def test_planar_fk_matches_closed_form():
    lengths = [1.0, 0.7, 0.4]
    robot = Robot.planar(lengths, [2.0, 1.0, 0.5])
    assert robot.nq == 3 and robot.ee_frame == "ee"
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform(-math.pi, math.pi, 3)
        phi = np.cumsum(q)
        x = sum(L * math.cos(p) for L, p in zip(lengths, phi, strict=True))
        y = sum(L * math.sin(p) for L, p in zip(lengths, phi, strict=True))
        T = robot.fk(q)
        np.testing.assert_allclose(T[:3, 3], [x, y, 0.0], atol=1e-12)
        c, s = math.cos(phi[-1]), math.sin(phi[-1])
        np.testing.assert_allclose(T[:3, :3], [[c, -s, 0], [s, c, 0], [0, 0, 1]], atol=1e-12)
        # Closed-form planar Jacobian: dx/dq_i = -sum_{k>=i} L_k sin(phi_k), ...
        J = robot.jacobian(q)
        for i in range(3):
            jx = -sum(L * math.sin(p) for L, p in zip(lengths[i:], phi[i:], strict=True))
            jy = sum(L * math.cos(p) for L, p in zip(lengths[i:], phi[i:], strict=True))
            np.testing.assert_allclose(J[:, i], [jx, jy, 0, 0, 0, 1], atol=1e-12)
    assert pin.computeTotalMass(robot.model) == pytest.approx(3.5)
    np.testing.assert_array_equal(robot.lower, [-math.pi] * 3)


def test_planar_rejects_bad_lengths():
    with pytest.raises(ValueError, match="lengths"):
        Robot.planar([1.0, -0.5])
    with pytest.raises(ValueError, match="masses"):
        Robot.planar([1.0, 0.5], [1.0])


# ---------------------------------------------------------- validation


@pytest.mark.parametrize(
    "bad, what",
    [
        (np.zeros(6), r"q must have shape \(7,\)"),
        (np.zeros((7, 1)), r"q must have shape \(7,\)"),
        ([0, 0, 0, math.nan, 0, 0, 0], "q must be finite"),
        ([0, 0, 0, math.inf, 0, 0, 0], "q must be finite"),
        ("abc", "q must"),
    ],
)
def test_bad_q_raises_value_error_naming_q(panda, bad, what):
    with pytest.raises(ValueError, match=what):
        panda.fk(bad)
    with pytest.raises(ValueError, match=what):
        panda.jacobian(bad)
    with pytest.raises(ValueError, match=what):
        panda.ee_position(bad)


def test_bad_frame_and_reference(panda):
    with pytest.raises(ValueError, match="frame 'nope'"):
        panda.fk(panda.ready, frame="nope")
    with pytest.raises(ValueError, match="reference"):
        panda.jacobian(panda.ready, reference="BODY")


def test_unknown_ee_frame(panda):
    with pytest.raises(ValueError, match="ee_frame 'nope'"):
        Robot.from_urdf(panda.urdf_path, ee_frame="nope", load_geometry=False)
    with pytest.raises(FileNotFoundError, match="path"):
        Robot.from_urdf("/nonexistent/robot.urdf")


def test_continuous_joints_converted_or_rejected(tmp_path):
    path = tmp_path / "cont.urdf"
    path.write_text(CONTINUOUS_URDF)
    robot = Robot.from_urdf(path, ee_frame="tip")
    assert robot.nq == robot.nv == 2
    assert robot.lower[0] == -math.inf and robot.upper[0] == math.inf
    assert robot.lower[1] == -2.0 and robot.upper[1] == 2.0
    np.testing.assert_array_equal(robot.velocity_limit, [2.0, 3.0])
    np.testing.assert_array_equal(robot.effort_limit, [5.0, 4.0])
    # Same kinematics as Pinocchio's own (cos, sin) model of the URDF.
    ref = pin.buildModelFromUrdf(str(path))
    data = ref.createData()
    fid = ref.getFrameId("tip")
    for a, b in [(0.3, -0.4), (4.0, 1.2), (-7.0, 0.1)]:
        pin.framesForwardKinematics(ref, data, np.array([math.cos(a), math.sin(a), b]))
        np.testing.assert_allclose(robot.fk([a, b]), data.oMf[fid].homogeneous, atol=1e-12)
    with pytest.raises(ValueError, match="continuous joints"):
        Robot.from_urdf(path, ee_frame="tip", continuous="error")
    # A raw Pinocchio model with the (cos, sin) joint is rejected clearly.
    with pytest.raises(ValueError, match="nq=2, nv=1"):
        Robot(ref, ee_frame="tip")


def test_copy_has_own_data(panda):
    other = panda.copy()
    assert other.data is not panda.data and other.model is panda.model
    np.testing.assert_array_equal(other.fk(panda.ready), panda.fk(panda.ready))
