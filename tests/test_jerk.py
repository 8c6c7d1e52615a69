"""Jerk limits in retiming (issue 11, item 4).

Every check is against an independent numerical reference: third finite
differences of the trajectory's own positions at a fine rate (and of its
1 kHz accelerations), or a quadrature of the unfiltered scaling — never the
analytic jerk the code computes itself.
"""

from __future__ import annotations

from importlib import resources

import numpy as np
import pytest
from scipy.integrate import quad

import hevc_otpa as ho
from hevc_otpa.retiming import (
    DEFAULT_JERK_LIMITS,
    chord_length_path,
    continuous_peaks,
    resolve_jerk_limit,
)
from hevc_otpa.trajectory import SmoothedTimeScaling, TimeScaling, Trajectory

PANDA_JERK = 7500.0


@pytest.fixture(scope="module")
def panda():
    return ho.Robot.panda(load_geometry=False)


def fd_jerk(traj: Trajectory, rate: float) -> np.ndarray:
    """Per-joint peak |third difference of positions| / h³ at ``rate`` Hz,
    less its rounding noise (8 position roundings of ~4 ulp each).

    The third difference is the jerk averaged against a quadratic B-spline
    over 3h, so it never exceeds the true peak (the reference bound)."""
    t = np.linspace(0.0, traj.duration, int(traj.duration * rate) + 1)
    h = t[1] - t[0]
    q, _, _ = traj.sample(t)
    noise = 8 * 4 * np.finfo(float).eps * np.abs(q).max(axis=0) / h**3
    return np.abs(np.diff(q, 3, axis=0)).max(axis=0) / h**3 - noise


def dense_ratios(traj: Trajectory, rate: float = 50_000.0) -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(0.0, traj.duration, int(traj.duration * rate) + 2)
    _, qd, qdd = traj.sample(t)
    lim = traj.limits
    return (
        np.abs(qd).max(0) / np.asarray(lim["velocity"]),
        np.abs(qdd).max(0) / np.asarray(lim["acceleration"]),
    )


@pytest.fixture(scope="module")
def walks(panda):
    """Jerk-limited (default) and unlimited retimings of three seeded walks."""
    out = []
    for seed in range(3):
        path = chord_length_path(panda.random_walk(6, seed=seed))
        out.append((path, ho.retime(panda, path), ho.retime(panda, path, jerk_limit=None)))
    return out


def test_default_is_the_panda_datasheet(panda, walks):
    assert DEFAULT_JERK_LIMITS["panda"] == (PANDA_JERK,) * 7
    assert resolve_jerk_limit(panda).tolist() == [PANDA_JERK] * 7
    for _, traj, _ in walks:
        assert traj.limits["jerk"] == [PANDA_JERK] * 7
        assert isinstance(traj.scaling, SmoothedTimeScaling)
        assert traj.qddd is not None and traj.jerk is traj.qddd


def test_every_sample_within_the_jerk_limit(walks):
    for _, traj, _ in walks:
        dt = np.diff(traj.t)
        # what a 1 kHz controller sees: differences of the commanded accelerations
        assert (np.abs(np.diff(traj.qdd, axis=0)) / dt[:, None]).max() <= PANDA_JERK
        # and of the positions (third differences at the sample rate)
        q = traj.q
        fd1k = np.abs(np.diff(q, 3, axis=0)).max() / dt[0] ** 3
        assert fd1k <= PANDA_JERK * (1 + 1e-6)
        assert np.abs(traj.qddd).max() <= PANDA_JERK
        assert traj.metrics["peak_jerk_ratio_max"] <= 1.0


def test_between_samples_against_positions_at_50_khz(walks):
    for _, traj, _ in walks:
        ref = fd_jerk(traj, 50_000.0)  # rounding noise here: ~0.5 rad/s³
        assert ref.max() <= PANDA_JERK * (1 + 1e-6)
        bound = np.asarray(traj.metrics["peak_jerk_ratio"]) * PANDA_JERK
        assert np.all(ref <= bound * (1 + 1e-6))  # the stated bound is never below the motion
        assert np.all(bound <= ref * (1 + 1e-2) + 1.0)  # ... and not loose


def test_velocity_acceleration_torque_still_hold(walks):
    for _, traj, _ in walks:
        lim = traj.limits
        assert (np.abs(traj.qd) / np.asarray(lim["velocity"])).max() <= 1.0
        assert (np.abs(traj.qdd) / np.asarray(lim["acceleration"])).max() <= 1.0
        assert (np.abs(traj.tau) / np.asarray(lim["torque"])).max() <= 1.0
        v, a = dense_ratios(traj)
        assert v.max() <= 1.0 + 1e-12 and a.max() <= 1.0 + 1e-12
        s, _, _ = traj.scaling.evaluate(traj.t)
        vpk, apk = continuous_peaks(traj.path, traj.scaling, s)  # bounds, never below
        vd, ad = dense_ratios(traj, rate=200_000.0)
        assert np.all(vd * np.asarray(lim["velocity"]) <= vpk * (1 + 1e-9))
        assert np.all(ad * np.asarray(lim["acceleration"]) <= apk * (1 + 1e-9))


def test_starts_and_ends_at_rest_on_the_path(walks):
    for path, traj, _ in walks:
        s0, s1 = path.path_interval
        np.testing.assert_array_equal(traj.q[0], path(s0))
        np.testing.assert_array_equal(traj.q[-1], path(s1))
        for x in (traj.qd, traj.qdd):
            assert np.all(x[0] == 0) and np.all(x[-1] == 0)


def test_duration_cost_against_toppra_without_jerk(walks):
    for _, traj, free in walks:
        ratio = traj.duration / free.duration
        assert 0.99 <= ratio <= 1.3
        m = traj.metrics
        assert traj.duration == pytest.approx(
            m["duration_constant_acceleration"] + m["jerk_window_s"], abs=1e-12
        )


def test_off_switch(panda, walks):
    path, _, free = walks[0]
    assert free.qddd is None and free.limits["jerk"] is None
    assert isinstance(free.scaling, TimeScaling)
    assert free.metrics["peak_jerk_ratio_max"] is None
    off = ho.retime(panda, path, jerk_limit=False)
    np.testing.assert_array_equal(off.q, free.q)
    # what the limits are for: TOPP-RA alone jumps its accelerations
    assert np.abs(free.jerk).max() > PANDA_JERK
    # robots without a datasheet value are retimed without a jerk limit by default
    ur5 = ho.Robot.ur5(load_geometry=False)
    assert resolve_jerk_limit(ur5) is None


def test_scalar_and_per_joint_limits(panda, walks):
    path = walks[1][0]
    lim = np.array([3000.0, 2000.0, 3000.0, 3000.0, 4000.0, 4000.0, 4000.0])
    traj = ho.retime(panda, path, jerk_limit=lim)
    assert traj.limits["jerk"] == lim.tolist()
    assert np.all(fd_jerk(traj, 20_000.0) <= lim * (1 + 1e-6))
    assert np.all(np.abs(np.diff(traj.qdd, axis=0)) / np.diff(traj.t)[:, None] <= lim)
    ur5 = ho.Robot.ur5(load_geometry=False)
    t5 = ho.retime(ur5, ur5.random_walk(4, seed=1), jerk_limit=500.0)
    assert np.abs(t5.qddd).max() <= 500.0
    assert fd_jerk(t5, 20_000.0).max() <= 500.0 * (1 + 1e-6)


@pytest.mark.parametrize(
    "bad", [-1.0, 0.0, np.nan, np.inf, [7500.0] * 3, "fast", [7500.0] * 6 + [-1.0]]
)
def test_bad_jerk_limits(panda, bad):
    path = chord_length_path(panda.random_walk(3, seed=0))
    with pytest.raises(ho.InvalidInputError, match="jerk_limit"):
        ho.retime(panda, path, jerk_limit=bad)


def test_true_needs_a_default():
    planar = ho.Robot.planar([0.5, 0.4])
    with pytest.raises(ho.InvalidInputError, match="no default jerk limit"):
        ho.retime(planar, [[0.0, 0.0], [1.0, 0.5]], jerk_limit=True)


def test_same_input_same_result(panda, walks):
    path, traj, _ = walks[2]
    again = ho.retime(panda, path)
    for name in ("t", "q", "qd", "qdd", "qddd", "tau"):
        np.testing.assert_array_equal(getattr(again, name), getattr(traj, name))


def test_jerk_error_when_it_cannot_hold(panda, monkeypatch):
    # force a filter 10x too short and forbid lengthening and tightening: the
    # violation must be reported as the jerk constraint, at a sample
    import hevc_otpa.retiming as rt

    est = rt._window_estimate
    monkeypatch.setattr(rt, "_window_estimate", lambda *a: 0.1 * est(*a))
    monkeypatch.setattr(rt, "_WINDOW_ROUNDS", 1)
    path = chord_length_path(panda.random_walk(6, seed=0))
    with pytest.raises(ho.RetimingError, match="jerk limit still exceeded") as e:
        ho.retime(panda, path, max_tighten=0, slow_down=False)
    assert e.value.constraint == "jerk"
    assert e.value.index is not None and e.value.partial


def test_uniform_slow_down_rescues_a_timing_tightening_cannot(panda, monkeypatch):
    # the same 10x too short filter, lengthening forbidden: the last resort
    # slows the verified timing down uniformly, and every limit holds
    import hevc_otpa.retiming as rt

    est = rt._window_estimate
    monkeypatch.setattr(rt, "_window_estimate", lambda *a: 0.1 * est(*a))
    monkeypatch.setattr(rt, "_WINDOW_ROUNDS", 1)
    path = chord_length_path(panda.random_walk(6, seed=0))
    traj = ho.retime(panda, path, max_tighten=0)
    free = ho.retime(panda, path, jerk_limit=None)
    assert traj.duration > free.duration
    lim = traj.limits
    assert np.all(fd_jerk(traj, 20_000.0) <= np.asarray(lim["jerk"]) * (1 + 1e-6))
    assert np.all(np.abs(traj.qd) <= np.asarray(lim["velocity"]))
    assert np.all(np.abs(traj.qdd) <= np.asarray(lim["acceleration"]))


def test_smoothed_scaling_against_quadrature():
    base = TimeScaling([0.0, 0.2, 0.5, 0.9, 1.0], [0.0, 1.5, 2.0, 1.0, 0.0])
    w = 0.05
    sc = SmoothedTimeScaling(base, w)
    assert sc.duration == pytest.approx(base.duration + w)

    def s_base(u: float) -> float:
        return float(base.evaluate(np.array([u]))[0][0])

    ts = np.linspace(0.0, sc.duration, 23)
    s, sd, sdd, sddd = sc.derivatives(ts)
    ref = [quad(s_base, t - w, t, points=list(base.times), limit=200)[0] / w for t in ts]
    np.testing.assert_allclose(s, ref, atol=1e-12)
    h = 1e-6
    for k, t in enumerate(ts[1:-1], start=1):
        sp, sm = sc.evaluate(np.array([t + h, t - h]))[0]
        assert sd[k] == pytest.approx((sp - sm) / (2 * h), abs=1e-6)
    # acceleration starts and ends at 0 and is continuous (jerk bounded)
    assert sdd[0] == 0.0 and sdd[-1] == 0.0
    fine = np.linspace(0.0, sc.duration, 200_001)
    acc = sc.evaluate(fine)[2]
    jmax = np.abs(base.accelerations).max() * 2 / w
    assert np.abs(np.diff(acc)).max() / (fine[1] - fine[0]) <= jmax * (1 + 1e-9)
    # time_at inverts s(t)
    tt = sc.time_at(np.array([0.1, 0.5, 0.95]))
    np.testing.assert_allclose(sc.evaluate(tt)[0], [0.1, 0.5, 0.95], atol=1e-13)
    assert sc.time_at(1.0) == sc.duration and sc.time_at(0.0) == 0.0


def test_trajectory_jerk_api(walks, tmp_path):
    _, traj, free = walks[0]
    np.testing.assert_allclose(traj.sample_jerk(traj.t[1:-1]), traj.qddd[1:-1], atol=1e-6)
    d = traj.to_dict()
    back = Trajectory.from_dict(d)
    np.testing.assert_array_equal(back.qddd, traj.qddd)
    # without qddd, jerk is the finite difference of the sampled accelerations
    j = free.jerk
    assert j.shape == free.qdd.shape
    np.testing.assert_allclose(j[0], (free.qdd[1] - free.qdd[0]) / (free.t[1] - free.t[0]))


def test_plan_trajectory_default_on_for_the_demo(panda):
    robot = ho.Robot.panda()
    scene = ho.Scene.load(str(resources.files("hevc_otpa") / "data" / "scenes" / "lab_bench.yaml"))
    traj = ho.plan_trajectory(robot, scene, robot.ready, np.array([0.45, -0.10, 0.22]), 0.02)
    assert traj.limits["jerk"] == [PANDA_JERK] * 7
    assert fd_jerk(traj, 20_000.0).max() <= PANDA_JERK * (1 + 1e-6)
    dt = np.diff(traj.t)
    assert (np.abs(np.diff(traj.qdd, axis=0)) / dt[:, None]).max() <= PANDA_JERK
    v, a = dense_ratios(traj, rate=20_000.0)
    assert max(v.max(), a.max()) <= 1.0 + 1e-12
