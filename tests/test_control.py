"""Computed-torque tracking on a simulated, perturbed arm.

What "numerical level" means here: with the exact model the closed loop is
``ë + K_d ė + K_p e = 0`` in continuous time, so from e(0) = 0 the error
stays 0. Two things remain in the simulation: RK4 truncation (checked to be
negligible: holding a pose gives ~1e-15 m, and 8 substeps instead of 2
change a moving run by < 1e-9 m), and the zero-order hold of the torque over
each 1 ms control period, which makes the applied acceleration lag the
desired one by O(dt). The hold error is first order in the control period
(checked: 4× faster control → < 0.4× the error) and ~5e-5 m RMS at 1 kHz for
the default gains on a full-speed Panda motion — that is the floor the
``model_error = 0`` assertions use.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import hevc_otpa as ho
from hevc_otpa.control import ComputedTorque, perturbed_model, track
from hevc_otpa.errors import InvalidInputError
from hevc_otpa.retiming import retime
from hevc_otpa.trajectory import Trajectory
from robots import joint_walk


@pytest.fixture(scope="module")
def panda():
    return ho.Robot.panda(load_geometry=False)


def waypoints(robot, seed=1, n=4, step=0.6):
    return joint_walk(robot, seed, n, step)


@pytest.fixture(scope="module")
def traj(panda):
    """A time-optimal (full-speed) Panda motion, ~1.1 s at 1 kHz."""
    return retime(panda, waypoints(panda))


def hold_trajectory(robot, q, duration=0.5, rate=1000.0):
    t = np.linspace(0.0, duration, int(duration * rate) + 1)
    qs = np.tile(q, (t.size, 1))
    zeros = np.zeros_like(qs)
    data = robot.model.createData()
    g = pin.computeGeneralizedGravity(robot.model, data, q)
    return Trajectory(t, qs, zeros, zeros.copy(), np.tile(g, (t.size, 1)), robot.joint_names)


def test_exact_model_hold_is_exact(panda):
    res = track(panda, hold_trajectory(panda, panda.ready), model_error=0.0)
    assert res.ee_error_max < 1e-12
    assert res.joint_error_max < 1e-12
    assert res.saturation_fraction == 0.0


def test_exact_model_moving_is_discretisation_limited(panda, traj):
    res = track(panda, traj, model_error=0.0)
    assert res.ee_error_rms < 1e-4
    assert res.ee_error_max < 3e-4
    assert res.final_error < 1e-4
    # RK4 is converged: more plant substeps change nothing measurable.
    fine = track(panda, traj, model_error=0.0, substeps=8)
    assert np.abs(fine.ee - res.ee).max() < 1e-9
    # The remaining error is the zero-order hold: first order in the control period.
    faster = track(panda, traj, model_error=0.0, dt=traj.t[1] / 4)
    assert faster.ee_error_rms < 0.4 * res.ee_error_rms


def test_model_error_bounded(panda, traj):
    exact = track(panda, traj, model_error=0.0)
    res = track(panda, traj, model_error=0.1, seed=0)
    assert res.ee_error_rms < 5e-3
    assert res.final_error < 5e-3
    assert res.ee_error_rms > exact.ee_error_rms  # the model error is felt ...
    stiff = track(panda, traj, ComputedTorque(kp=1600.0), model_error=0.1, seed=0)
    assert stiff.ee_error_rms < res.ee_error_rms  # ... and higher gains reduce it
    assert np.all(np.abs(res.mass_factors - 1.0) <= 0.1)


def test_seeded(panda, traj):
    a = track(panda, traj, model_error=0.1, torque_noise=0.5, seed=3)
    b = track(panda, traj, model_error=0.1, torque_noise=0.5, seed=3)
    c = track(panda, traj, model_error=0.1, torque_noise=0.5, seed=4)
    for name in ("q", "qd", "tau", "ee"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert a.energy == b.energy
    assert not np.array_equal(a.mass_factors, c.mass_factors)
    assert not np.array_equal(a.q, c.q)


def test_perturbed_model(panda):
    real, f = perturbed_model(panda.model, 0.1, seed=7)
    assert f.shape == (panda.model.njoints - 1,)
    for i in range(1, panda.model.njoints):
        nom, per = panda.model.inertias[i], real.inertias[i]
        assert per.mass == pytest.approx(nom.mass * f[i - 1])
        np.testing.assert_allclose(per.lever, nom.lever)  # centre of mass kept
        np.testing.assert_allclose(per.inertia, nom.inertia * f[i - 1])
    assert panda.model.inertias[1].mass != real.inertias[1].mass  # nominal untouched
    same, f0 = perturbed_model(panda.model, 0.0)
    assert np.all(f0 == 1.0)


def test_energy_matches_trapezoid(panda, traj):
    res = track(panda, traj, model_error=0.1)
    power = np.abs(np.sum(res.tau * res.qd, axis=1))
    assert res.energy == pytest.approx(np.trapezoid(power, res.t), rel=1e-2)
    # And close to the nominal energy of the plan itself.
    assert res.energy == pytest.approx(traj.metrics["energy"], rel=0.1)


def test_saturation_respected(panda, traj):
    # 20 N*m noise on 12 N*m wrist motors: the actuators clip often.
    res = track(panda, traj, model_error=0.1, torque_noise=20.0, seed=1)
    assert np.all(np.abs(res.tau) <= panda.effort_limit + 1e-12)
    assert 0.0 < res.saturation_fraction <= 1.0
    quiet = track(panda, traj, model_error=0.1)
    assert quiet.saturation_fraction == 0.0


def test_ee_acceleration(panda, traj):
    res = track(panda, traj, model_error=0.0)
    # Independent check: second differences of the simulated EE positions.
    h = res.t[1] - res.t[0]
    dd = (res.ee[2:] - 2 * res.ee[1:-1] + res.ee[:-2]) / h**2
    fd_max = np.linalg.norm(dd, axis=1).max()
    assert res.max_ee_acceleration == pytest.approx(fd_max, rel=0.05)
    np.testing.assert_allclose(res.ee_desired[0], panda.ee_position(traj.q[0]), atol=1e-12)


def test_result_fields_and_plot(panda, traj, tmp_path):
    res = track(panda, traj)
    n = traj.t.size
    assert res.q.shape == res.qd.shape == res.tau.shape == (n, panda.nq)
    assert res.ee.shape == res.ee_desired.shape == (n, 3)
    assert res.ee_error_max >= res.ee_error_rms > 0
    assert res.joint_error_max >= res.joint_error_rms > 0
    assert res.final_error == pytest.approx(np.linalg.norm(res.ee[-1] - res.ee_desired[-1]))
    assert res.info["kd"] == pytest.approx([40.0] * panda.nq)  # 2 sqrt(400)
    out = res.plot(tmp_path / "track.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_gains():
    kp, kd = ComputedTorque(kp=[100.0, 400.0]).gains(2)
    np.testing.assert_allclose(kd, [20.0, 40.0])
    kp, kd = ComputedTorque(kp=9.0, kd=1.0).gains(3)
    np.testing.assert_allclose(kp, 9.0)
    np.testing.assert_allclose(kd, 1.0)
    with pytest.raises(InvalidInputError, match="kp"):
        ComputedTorque(kp=-1.0).gains(2)
    with pytest.raises(InvalidInputError, match="kd"):
        ComputedTorque(kd=-1.0).gains(2)
    with pytest.raises(InvalidInputError, match="kp and kd"):
        ComputedTorque(kp=[1.0, 2.0, 3.0]).gains(2)


def test_bad_inputs(panda, traj):
    planar = ho.Robot.planar([0.5, 0.5])
    with pytest.raises(InvalidInputError, match="joints"):
        track(planar, traj)
    with pytest.raises(InvalidInputError, match="Trajectory"):
        track(panda, traj.q)
    for bad in (1.0, -0.1, float("nan")):
        with pytest.raises(InvalidInputError, match="model_error"):
            track(panda, traj, model_error=bad)
    with pytest.raises(InvalidInputError, match="dt"):
        track(panda, traj, dt=0.0)
    with pytest.raises(InvalidInputError, match="substeps"):
        track(panda, traj, substeps=0)
    with pytest.raises(InvalidInputError, match="torque_noise"):
        track(panda, traj, torque_noise=-1.0)
    with pytest.raises(InvalidInputError, match="controller"):
        track(panda, traj, controller=object())
