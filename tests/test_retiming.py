"""Retiming (TOPP-RA + verification) and the Trajectory container.

Independent truth: torques from a direct ``pinocchio.rnea`` call on a fresh
``Data``; velocities/accelerations against finite differences of ``q``; the
1D rest-to-rest bang-bang time as a lower bound on the duration; the
stop-at-every-waypoint trapezoidal timing as an upper bound.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pinocchio as pin
import pytest
import toppra as ta

import hevc_otpa as ho
from hevc_otpa.errors import InvalidInputError, RetimingError
from hevc_otpa.retiming import (
    PolylinePath,
    default_acceleration_limit,
    retime,
    trapezoidal_timing,
)
from hevc_otpa.trajectory import TimeScaling, Trajectory
from robots import joint_walk

PANDA_ACC = np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0])


@pytest.fixture(scope="module")
def panda():
    return ho.Robot.panda(load_geometry=False)


panda_waypoints = joint_walk


def gravity_planar(effort):
    """A 2-link planar arm with gravity in its plane (−y), so joint 1 carries the arm."""
    robot = ho.Robot.planar([0.5, 0.4], [2.0, 1.0], effort_limit=effort)
    robot.model.gravity = pin.Motion(np.array([0.0, -9.81, 0.0, 0.0, 0.0, 0.0]))
    return robot


def independent_rnea(model, q, qd, qdd):
    data = model.createData()
    return np.array([pin.rnea(model, data, a, b, c) for a, b, c in zip(q, qd, qdd, strict=True)])


def rest_to_rest_time(dist, v, a):
    """Minimum time to move a double integrator by ``dist`` from rest to rest, |v|<=v, |a|<=a."""
    dist = abs(dist)
    if dist >= v * v / a:
        return dist / v + v / a
    return 2.0 * math.sqrt(dist / a)


def check_trajectory(robot, traj, vmax, amax, taumax, tol=0.01):
    """Every limit on every sample, with independent RNEA and finite differences."""
    t, q, qd, qdd = traj.t, traj.q, traj.qd, traj.qdd
    assert t[0] == 0.0 and np.all(np.diff(t) > 0)
    assert np.all(np.abs(qd) <= vmax * (1 + tol))
    assert np.all(np.abs(qdd) <= amax * (1 + tol))
    assert np.all(q >= robot.lower - 1e-6) and np.all(q <= robot.upper + 1e-6)
    tau = independent_rnea(robot.model, q, qd, qdd)
    np.testing.assert_allclose(traj.tau, tau, atol=1e-9)
    if taumax is not None:
        assert np.all(np.abs(tau) <= taumax * (1 + tol))
    # Rest to rest.
    np.testing.assert_allclose(qd[0], 0.0, atol=1e-9)
    np.testing.assert_allclose(qd[-1], 0.0, atol=1e-6)
    # Central differences of q match qd to the Taylor bound h * max|qdd| / 2.
    h = np.diff(t)
    hh = h[:-1][:, None]
    fd = (q[2:] - q[:-2]) / (t[2:] - t[:-2])[:, None]
    bound = 0.5 * hh * amax * (1 + tol) + 1e-9
    assert np.all(np.abs(fd - qd[1:-1]) <= bound)
    # The second difference of q is a weighted mean of qdd over [t_{k-1}, t_{k+1}]:
    # it lies within the range of the neighbouring qdd samples (piecewise smooth qdd).
    dd = (q[2:] - 2 * q[1:-1] + q[:-2]) / (hh * hh)
    stack = np.stack([qdd[:-2], qdd[1:-1], qdd[2:]])
    slack = 0.02 * amax + 1e-6
    ok = (dd >= stack.min(axis=0) - slack) & (dd <= stack.max(axis=0) + slack)
    assert ok.mean() > 0.995, f"qdd inconsistent with q at {np.argwhere(~ok)[:5].tolist()}"


# --------------------------------------------------------------------------
# Limits, durations
# --------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("torque", [True, False])
def test_panda_limits_hold(panda, seed, torque):
    w = panda_waypoints(panda, seed)
    traj = retime(panda, w, torque=torque)
    check_trajectory(
        panda, traj, panda.velocity_limit, PANDA_ACC, panda.effort_limit if torque else None
    )
    assert traj.joint_names == panda.joint_names
    assert traj.metrics["duration"] == pytest.approx(traj.duration)
    for k in ("velocity", "acceleration"):
        assert traj.metrics[f"peak_{k}_ratio_max"] <= 1.01
        assert len(traj.metrics[f"peak_{k}_ratio"]) == panda.nq
    # The trajectory is time-optimal: some limit is active.
    assert (
        max(traj.metrics["peak_velocity_ratio_max"], traj.metrics["peak_acceleration_ratio_max"])
        > 0.99
    )


def test_scaled_limits_and_binding_torque(panda):
    w = panda_waypoints(panda, 1)
    # Fast accelerations, weak motors: the torque limit binds.
    traj = retime(panda, w, acceleration_scale=3.0, torque_scale=0.6, velocity_scale=0.9)
    taumax = 0.6 * panda.effort_limit
    check_trajectory(panda, traj, 0.9 * panda.velocity_limit, 3.0 * PANDA_ACC, taumax)
    assert traj.metrics["peak_torque_ratio_max"] > 0.97
    np.testing.assert_allclose(traj.limits["torque"], taumax)
    np.testing.assert_allclose(traj.limits["acceleration"], 3.0 * PANDA_ACC)
    assert traj.limits["torque_scale"] == 0.6


def test_energy_metric_independent(panda):
    traj = retime(panda, panda_waypoints(panda, 2))
    tau = independent_rnea(panda.model, traj.q, traj.qd, traj.qdd)
    power = np.abs(np.sum(tau * traj.qd, axis=1))
    assert traj.metrics["energy"] == pytest.approx(np.trapezoid(power, traj.t), rel=1e-9)
    assert traj.metrics["energy"] > 0


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_duration_between_lower_bound_and_trapezoidal(panda, seed):
    w = panda_waypoints(panda, seed)
    traj = retime(panda, w)
    trap = trapezoidal_timing(panda, w)
    assert traj.duration <= trap.duration
    # No trajectory can beat every joint's 1D rest-to-rest time for the net motion.
    d = w[-1] - w[0]
    lower = max(
        rest_to_rest_time(d[j], panda.velocity_limit[j], PANDA_ACC[j]) for j in range(panda.nq)
    )
    assert traj.duration >= lower
    assert traj.duration >= np.max(np.abs(d) / panda.velocity_limit)


def test_trapezoidal_reference(panda):
    w = panda_waypoints(panda, 3)
    w = np.vstack([w[:2], w[1:2], w[2:]])  # a repeated waypoint is passed without a pause
    trap = trapezoidal_timing(panda, w)
    check_trajectory(panda, trap, panda.velocity_limit, PANDA_ACC, None, tol=1e-9)
    wt = trap.waypoint_times
    assert wt.shape == (w.shape[0],) and wt[0] == 0.0
    assert wt[-1] == pytest.approx(trap.duration)
    assert wt[2] == wt[1] and np.all(np.diff(wt) >= 0)
    q, qd, _ = trap.sample(wt)
    np.testing.assert_allclose(q, w, atol=1e-9)
    np.testing.assert_allclose(qd, 0.0, atol=1e-9)  # stops at every waypoint
    # Straight segments: the motion between waypoints 0 and 1 is collinear.
    mid = trap.sample(np.linspace(wt[0], wt[1], 7))[0]
    d = (mid - w[0]) @ (w[1] - w[0]) / np.sum((w[1] - w[0]) ** 2)
    np.testing.assert_allclose(mid, w[0] + np.outer(d, w[1] - w[0]), atol=1e-12)
    # Each segment takes its closed-form synchronised trapezoid time.
    for a, b in ((0, 1), (2, 3)):  # rows of w (row 2 repeats row 1)
        dist = np.abs(w[b] - w[a])
        nz = dist > 0
        vs = np.min(panda.velocity_limit[nz] / dist[nz])
        acc = np.min(PANDA_ACC[nz] / dist[nz])
        assert wt[b] - wt[a] == pytest.approx(rest_to_rest_time(1.0, vs, acc), rel=1e-9)


def test_slow_down_when_tightening_is_not_allowed(panda):
    # the same coarse grid with no re-solve: the uniform slow-down of the
    # verified timing holds every limit at every sample
    w = panda_waypoints(panda, 0)
    traj = retime(panda, w, gridpoints=15, max_tighten=0)
    check_trajectory(panda, traj, panda.velocity_limit, PANDA_ACC, panda.effort_limit)


def test_tightening_fixes_overshoot(panda):
    # A coarse grid: TOPP-RA's output overshoots between its gridpoints.
    w = panda_waypoints(panda, 0)
    traj = retime(panda, w, gridpoints=15)
    first = traj.metrics["initial_peak_ratio"]
    assert max(first.values()) > 1.01  # the raw TOPP-RA output violated a limit ...
    assert traj.metrics["tighten_iterations"] >= 1  # ... so it was re-solved
    assert len(traj.metrics["tighten_history"]) == traj.metrics["tighten_iterations"] + 1
    check_trajectory(panda, traj, panda.velocity_limit, PANDA_ACC, panda.effort_limit)
    assert np.all(np.asarray(traj.limits["solver"]["acceleration"]) <= PANDA_ACC)


def test_never_returns_violation(panda):
    # Zero tolerance and no tightening allowed: a violated limit must raise.
    w = panda_waypoints(panda, 0)
    with pytest.raises(RetimingError) as exc:
        retime(panda, w, gridpoints=15, tolerance=0.0, max_tighten=0, slow_down=False)
    assert exc.value.constraint in ("velocity", "acceleration")
    assert exc.value.index is not None and "limit still exceeded" in str(exc.value)


# --------------------------------------------------------------------------
# Infeasible paths
# --------------------------------------------------------------------------


def test_gravity_exceeds_effort_planar():
    robot = gravity_planar(effort=5.0)  # holding the stretched arm needs ~11.8 N*m
    with pytest.raises(RetimingError) as exc:
        retime(robot, np.array([[0.0, 0.0], [1.0, 0.5]]))
    err = exc.value
    assert err.constraint == "torque" and err.index == 0
    assert "torque" in str(err) and "joint1" in str(err)
    assert err.stage == "retiming"
    # With enough torque the same path is fine, and the limit is checked independently.
    robot = gravity_planar(effort=40.0)
    traj = retime(robot, np.array([[0.0, 0.0], [1.0, 0.5]]))
    tau = independent_rnea(robot.model, traj.q, traj.qd, traj.qdd)
    assert np.all(np.abs(tau) <= 40.0 * 1.01)
    assert np.abs(tau[0, 0]) > 11.0  # gravity load present


def test_gravity_exceeds_effort_midway_reports_index():
    # Starts hanging down (no load) and swings up to horizontal: infeasible part-way.
    robot = gravity_planar(effort=8.0)
    traj_path = np.array([[-math.pi / 2, 0.0], [-0.3, 0.0], [0.0, 0.0]])
    with pytest.raises(RetimingError) as exc:
        retime(robot, traj_path, gridpoints=101)
    assert exc.value.constraint == "torque"
    assert 0 < exc.value.index < 100


def test_panda_weak_motors_raise(panda):
    with pytest.raises(RetimingError, match="torque") as exc:
        retime(panda, panda_waypoints(panda, 0), torque_scale=0.2)
    assert exc.value.constraint == "torque"
    # Without the torque constraint the same path times fine.
    retime(panda, panda_waypoints(panda, 0), torque_scale=0.2, torque=False)


def test_path_outside_joint_limits_raises():
    robot = ho.Robot.planar([0.5, 0.4])
    w = np.array([[0.0, 0.0], [3.0, 0.0], [3.1, 0.1], [0.0, 0.0]])  # the spline overshoots π
    with pytest.raises(RetimingError) as exc:
        retime(robot, w)
    assert exc.value.constraint == "position" and "joint1" in str(exc.value)


# --------------------------------------------------------------------------
# Paths, waypoint times, sampling
# --------------------------------------------------------------------------


def test_waypoint_times_follow_ss_waypoints(panda):
    w = panda_waypoints(panda, 4, n=6)
    ss = np.array([0.0, 0.7, 1.1, 2.0, 2.3, 3.0])  # any increasing parameterisation
    path = ta.SplineInterpolator(ss, w)
    traj = retime(panda, path)
    wt = traj.waypoint_times
    assert wt.shape == (6,) and np.all(np.diff(wt) > 0)
    assert wt[0] == 0.0 and wt[-1] == pytest.approx(traj.duration, abs=1e-12)
    q, _, _ = traj.sample(wt)
    np.testing.assert_allclose(q, w, atol=1e-9)
    assert traj.path is path
    check_trajectory(panda, traj, panda.velocity_limit, PANDA_ACC, panda.effort_limit)


def test_sample_matches_stored_samples(panda):
    traj = retime(panda, panda_waypoints(panda, 1), rate=500.0)
    assert np.allclose(np.diff(traj.t), traj.t[1] - traj.t[0]) and traj.t[1] <= 1 / 500.0
    q, qd, qdd = traj.sample(traj.t)
    np.testing.assert_allclose(q, traj.q, atol=1e-12)
    np.testing.assert_allclose(qd, traj.qd, atol=1e-12)
    np.testing.assert_allclose(qdd, traj.qdd, atol=1e-12)
    # Scalar time, and times off the sample grid agree with the Hermite fallback.
    qs, qds, _ = traj.sample(0.5 * (traj.t[10] + traj.t[11]))
    assert qs.shape == (panda.nq,)
    plain = Trajectory(traj.t, traj.q, traj.qd, traj.qdd, traj.tau, traj.joint_names)
    q2, qd2, qdd2 = plain.sample(traj.t)
    np.testing.assert_allclose(q2, traj.q, atol=1e-12)
    np.testing.assert_allclose(qd2, traj.qd, atol=1e-12)
    np.testing.assert_allclose(qdd2, traj.qdd, atol=1e-12)
    mid = 0.5 * (traj.t[:-1] + traj.t[1:])
    qe, qde, _ = traj.sample(mid)
    qh, qdh, _ = plain.sample(mid)
    assert np.abs(qe - qh).max() < 1e-6
    # the Hermite velocity misses q̈'s jumps at TOPP-RA switching points inside a
    # sample interval: by at most a quarter of the jump times the interval
    dt = traj.t[1] - traj.t[0]
    assert np.abs(qde - qdh).max() < 0.25 * dt * np.abs(np.diff(traj.qdd, axis=0)).max()
    # Outside the time span: at rest at the ends.
    qa, qda, qdda = traj.sample([-1.0, traj.duration + 1.0])
    np.testing.assert_allclose(qa, traj.q[[0, -1]], atol=1e-12)
    assert np.all(qda == 0) and np.all(qdda == 0)


def test_time_scaling_inverse():
    sc = TimeScaling([0.0, 0.1, 0.5, 1.0], [0.0, 2.0, 2.0, 0.0])
    assert sc.duration == pytest.approx(0.1 + 0.2 + 0.5)  # accelerate, cruise, stop
    t = np.linspace(0, sc.duration, 101)
    s, sd, sdd = sc.evaluate(t)
    np.testing.assert_allclose(sc.time_at(s), t, atol=1e-9)
    assert np.all(np.diff(s) >= 0) and sd.max() == pytest.approx(2.0)
    with pytest.raises(InvalidInputError, match="increasing"):
        TimeScaling([0.0, 0.0, 1.0], [0.0, 1.0, 0.0])
    with pytest.raises(InvalidInputError, match="never advances"):
        TimeScaling([0.0, 1.0], [0.0, 0.0])


def test_polyline_path_protocol():
    w = np.array([[0.0, 0.0], [1.0, 2.0], [1.0, 3.0]])
    p = PolylinePath(w)
    np.testing.assert_allclose(
        p(np.array([0.0, 0.5, 1.5, 2.0])), [[0, 0], [0.5, 1.0], [1.0, 2.5], [1.0, 3.0]]
    )
    np.testing.assert_allclose(p(0.25, 1), [1.0, 2.0])
    assert p.dof == 2 and list(p.path_interval) == [0.0, 2.0]


# --------------------------------------------------------------------------
# Export round trips
# --------------------------------------------------------------------------


def test_ros_csv_json_round_trip(panda, tmp_path):
    traj = retime(panda, panda_waypoints(panda, 0, n=3), rate=200.0)
    msg = traj.to_joint_trajectory()
    assert msg["joint_names"] == panda.joint_names
    assert msg["units"]["effort"] == "N*m" and msg["units"]["accelerations"] == "rad/s^2"
    assert len(msg["points"]) == len(traj)
    last = msg["points"][-1]["time_from_start"]
    assert isinstance(last["secs"], int) and 0 <= last["nsecs"] < 1_000_000_000
    assert last["secs"] + 1e-9 * last["nsecs"] == pytest.approx(traj.duration, abs=1e-9)
    json.dumps(msg)  # serialisable as is
    back = Trajectory.from_joint_trajectory(msg)
    np.testing.assert_allclose(back.t, traj.t, atol=1e-9)
    for name in ("q", "qd", "qdd", "tau"):
        np.testing.assert_array_equal(getattr(back, name), getattr(traj, name))

    traj.to_csv(tmp_path / "traj.csv")
    header = (tmp_path / "traj.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "t [s]" and header[1] == f"q_{panda.joint_names[0]} [rad]"
    assert f"qdd_{panda.joint_names[-1]} [rad/s^2]" in header
    back = Trajectory.from_csv(tmp_path / "traj.csv")
    assert back.joint_names == traj.joint_names
    for name in ("t", "q", "qd", "qdd", "tau"):
        np.testing.assert_array_equal(getattr(back, name), getattr(traj, name))

    traj.to_json(tmp_path / "traj.json")
    back = Trajectory.from_json(tmp_path / "traj.json")
    for name in ("t", "q", "qd", "qdd", "tau", "waypoint_times"):
        np.testing.assert_array_equal(getattr(back, name), getattr(traj, name))
    assert back.metrics["duration"] == traj.metrics["duration"]
    assert back.limits["velocity"] == traj.limits["velocity"]
    assert "Trajectory(nq=7" in repr(back)


# --------------------------------------------------------------------------
# Defaults and bad input
# --------------------------------------------------------------------------


def test_default_acceleration_limits(panda):
    np.testing.assert_array_equal(default_acceleration_limit(panda), PANDA_ACC)
    ur5 = ho.Robot.ur5(load_geometry=False)
    np.testing.assert_allclose(default_acceleration_limit(ur5), 2.0 * ur5.velocity_limit)
    planar = ho.Robot.planar([1.0, 1.0], velocity_limit=1.5)
    np.testing.assert_allclose(default_acceleration_limit(planar), [3.0, 3.0])


def test_ur5_retime(panda):
    ur5 = ho.Robot.ur5(load_geometry=False)
    w = np.array([ur5.ready, ur5.ready + 0.4, ur5.ready + np.linspace(-0.5, 0.5, 6)])
    traj = retime(ur5, w)
    check_trajectory(ur5, traj, ur5.velocity_limit, 2.0 * ur5.velocity_limit, ur5.effort_limit)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"velocity_scale": 0.0}, "velocity_scale"),
        ({"velocity_scale": -1.0}, "velocity_scale"),
        ({"acceleration_scale": float("nan")}, "acceleration_scale"),
        ({"torque_scale": 0}, "torque_scale"),
        ({"rate": 0.0}, "rate"),
        ({"rate": float("inf")}, "rate"),
        ({"acceleration_limit": -1.0}, "acceleration_limit"),
        ({"acceleration_limit": [1.0, 2.0]}, "acceleration_limit"),
        ({"tolerance": -0.1}, "tolerance"),
        ({"max_tighten": -1}, "max_tighten"),
        ({"max_tighten": 1.5}, "max_tighten"),
        ({"gridpoints": 1}, "gridpoints"),
        ({"gridpoints": [0.0, 0.5, 0.4, 1.0]}, "gridpoints"),
        ({"gridpoints": [0.0, 0.5]}, "gridpoints"),
    ],
)
def test_bad_options(panda, kwargs, match):
    with pytest.raises(InvalidInputError, match=match):
        retime(panda, panda_waypoints(panda, 0, n=3), **kwargs)


def test_bad_paths(panda):
    w = panda_waypoints(panda, 0, n=3)
    with pytest.raises(InvalidInputError, match=r"shape \(N, 7\)"):
        retime(panda, w[:, :6])
    with pytest.raises(InvalidInputError, match=r"shape \(N, 7\)"):
        retime(panda, w[0])
    with pytest.raises(InvalidInputError, match="at least 2"):
        retime(panda, w[:1])
    bad = w.copy()
    bad[1, 3] = np.nan
    with pytest.raises(InvalidInputError, match="finite; waypoint 1"):
        retime(panda, bad)
    with pytest.raises(InvalidInputError, match="coincide"):
        retime(panda, np.vstack([w[:2], w[1:]]))
    with pytest.raises(InvalidInputError, match="dof 2"):
        retime(panda, ta.SplineInterpolator([0, 1], [[0, 0], [1, 1]]))
    with pytest.raises(InvalidInputError, match="AbstractGeometricPath"):
        retime(panda, object())
    with pytest.raises(InvalidInputError, match="all be equal"):
        trapezoidal_timing(panda, np.vstack([w[0], w[0]]))


def test_solver_failure_is_attributed(monkeypatch):
    # Bypass the gravity pre-check: TOPP-RA itself then finds no feasible
    # parameterisation, and the error still names the torque constraint and
    # the first gridpoint whose feasible set is empty.
    import hevc_otpa.retiming as rt

    monkeypatch.setattr(rt, "_gravity_check", lambda *a, **k: None)
    robot = gravity_planar(effort=8.0)
    path = np.array([[-math.pi / 2, 0.0], [-0.3, 0.0], [0.0, 0.0]])
    with pytest.raises(RetimingError) as exc:
        retime(robot, path, gridpoints=101)
    assert exc.value.constraint == "torque"
    assert exc.value.index is not None and 0 < exc.value.index < 100
    assert "TOPP-RA found no feasible" in str(exc.value)


def test_non_finite_path_is_refused(panda):
    """A path object that yields NaN positions must not come back as a trajectory."""

    class Bad(PolylinePath):
        def __call__(self, s, order=0):
            out = np.array(super().__call__(s, order), dtype=float)
            if order == 0:
                out[..., 2] = np.nan
            return out

    q0 = np.array(panda.ready)
    with pytest.raises(RetimingError, match="non-finite"):
        retime(panda, Bad(np.array([q0, q0 + 0.3])), torque=False)
