"""The fast paths of ``ho.retime`` against their references (issue 11 item 3).

Each shortcut the retimer takes for speed is checked against the code it
replaces or an independent computation:

- ``_Toppra`` (coefficients once per grid, batched RNEA, toppra's seidel
  wrapper called directly) against ``_toppra_solve`` (toppra's ``TOPPRA``
  with its own constraint classes): the same path velocities, bit for bit,
  and the same failures;
- ``_Rnea`` (``pin.rneaInParallel``) against ``pin.rnea`` sample by sample;
- ``SmoothedTimeScaling.derivatives`` (per-piece cubics) against
  ``derivatives_reference`` (the window integral), ``time_at`` against it;
- ``_SpanTaylor`` against the path's own derivatives;
- ``smooth_peaks`` against dense sampling (never below it, close above it);
- the retimer's torques against ``pin.rnea`` per sample, and determinism.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import toppra as ta

import hevc_otpa as ho
import hevc_otpa.retiming as rt
from hevc_otpa.retiming import PolylinePath, chord_length_path
from hevc_otpa.smoothing import BSplinePath
from hevc_otpa.trajectory import SmoothedTimeScaling, TimeScaling, path_third_derivative


@pytest.fixture(scope="module")
def panda():
    return ho.Robot.panda(load_geometry=False)


def _bspline(panda, seed: int) -> BSplinePath:
    """A uniform cubic B-spline through a Panda random walk (rest to rest:
    repeated end control points), like the smoothing stage's output."""
    w = panda.random_walk(6, seed=seed)
    C = np.vstack([w[:1], w[:1], w, w[-1:], w[-1:]])
    length = float(np.linalg.norm(np.diff(w, axis=0), axis=1).sum())
    return BSplinePath(C, length)


def _paths(panda):
    return [
        ("walk-spline", chord_length_path(panda.random_walk(6, seed=3))),
        ("bspline", _bspline(panda, 4)),
        ("polyline", PolylinePath(panda.random_walk(4, seed=5))),
    ]


def _limits(panda):
    return rt.resolve_limits(panda)


@pytest.mark.parametrize("k", range(3))
def test_fast_toppra_is_toppra(panda, k):
    name, path = _paths(panda)[k]
    lim = _limits(panda)
    gp = rt._make_gridpoints(path, None)
    rnea = rt._Rnea(panda.model)
    fast_tau = rt._Toppra(path, gp, rnea)
    fast_free = rt._Toppra(path, gp, None)
    rng = np.random.default_rng(k)
    for scale in (1.0, 0.9, None):
        if scale is None:  # per-joint tightening, as the loop does it
            f = rng.uniform(0.9, 1.0, size=(3, panda.nq))
        else:
            f = np.full((3, panda.nq), scale)
        v, a, tau = lim.velocity * f[0], lim.acceleration * f[1], lim.torque * f[2]
        for t, fast in ((tau, fast_tau), (None, fast_free)):
            ref, _ = rt._toppra_solve(path, gp, v, a, t, panda.model)
            got = fast.solve(v, a, t)
            assert ref is not None and got is not None, name
            np.testing.assert_array_equal(got, ref)


def test_fast_toppra_fails_where_toppra_fails(panda):
    # torque limits below gravity: infeasible for both
    path = chord_length_path(panda.random_walk(4, seed=1))
    lim = _limits(panda)
    gp = rt._make_gridpoints(path, None)
    tau = 0.05 * lim.torque
    ref, _ = rt._toppra_solve(path, gp, lim.velocity, lim.acceleration, tau, panda.model)
    got = rt._Toppra(path, gp, rt._Rnea(panda.model)).solve(lim.velocity, lim.acceleration, tau)
    assert ref is None and got is None
    # and retime still reports it as before (the torque constraint, by gravity)
    with pytest.raises(ho.RetimingError) as e:
        ho.retime(panda, path, torque_scale=0.05)
    assert e.value.constraint == "torque"


def test_batched_rnea_is_rnea(panda):
    rng = np.random.default_rng(0)
    model = panda.model
    data = model.createData()
    rnea = rt._Rnea(model)
    for n in (0, 1, 2, 517):
        q = rng.uniform(panda.lower, panda.upper, size=(n, panda.nq))
        v = rng.normal(size=(n, panda.nq))
        a = rng.normal(size=(n, panda.nq)) * 10
        got = rnea(q, v, a)
        assert got.shape == (n, panda.nq)
        ref = np.array([pin.rnea(model, data, q[k], v[k], a[k]) for k in range(n)]).reshape(
            n, panda.nq
        )
        np.testing.assert_array_equal(got, ref)
        np.testing.assert_array_equal(rt._rnea_loop(model, q, v, a), ref)


def _smoothed(panda, w: float):
    path = _bspline(panda, 6)
    lim = _limits(panda)
    gp = rt._make_gridpoints(path, None)
    sd, _ = rt._toppra_solve(path, gp, lim.velocity, lim.acceleration, lim.torque, panda.model)
    return path, SmoothedTimeScaling(TimeScaling(gp, sd), w)


@pytest.mark.parametrize("w", [4e-4, 3e-3, 0.05])
def test_piecewise_cubic_scaling_matches_the_window_integral(panda, w):
    _, sc = _smoothed(panda, w)
    D = sc.duration
    t = np.concatenate([np.linspace(-0.01, D + 0.01, 20_001), sc.knots])
    got = sc.derivatives(t)
    ref = sc.derivatives_reference(t)
    for g, r, name in zip(got[:3], ref[:3], ("s", "sd", "sdd"), strict=True):
        scale = max(float(np.abs(r).max()), 1.0)
        assert np.abs(g - r).max() <= 1e-10 * scale, name
    # jerk: the same piece convention away from the knots
    inner = np.linspace(0.0, D, 20_001)[1:-1]
    gap = np.abs(inner[:, None] - sc.knots[None, :]).min(axis=1)
    inner = inner[gap > 1e-9]
    g3, r3 = sc.derivatives(inner)[3], sc.derivatives_reference(inner)[3]
    assert np.abs(g3 - r3).max() <= 1e-9 * np.abs(r3).max()
    # the ends: at rest, exactly
    s0, sd0, sdd0, _ = sc.derivatives(np.array([0.0, D]))
    assert sd0.tolist() == [0.0, 0.0] and sdd0.tolist() == [0.0, 0.0]
    assert s0[0] == sc.gridpoints[0] and s0[1] == sc.gridpoints[-1]
    # time_at inverts s(t) (checked with the reference evaluation)
    ss = np.linspace(sc.gridpoints[0], sc.gridpoints[-1], 997)
    tt = sc.time_at(ss)
    assert np.abs(sc.derivatives_reference(tt)[0] - ss).max() <= 1e-12 * ss[-1]
    assert np.all(np.diff(tt) > 0)
    assert tt[0] == 0.0 and tt[-1] == D


@pytest.mark.parametrize("k", range(3))
def test_span_table_is_the_path(panda, k):
    path = _paths(panda)[k][1]
    s0, s1 = (float(x) for x in path.path_interval)
    s = np.concatenate([np.linspace(s0, s1, 3001), rt.path_knots(path)])
    table = rt._SpanTaylor.of(path)
    d1, d2, d3 = table(s)
    r1 = np.asarray(path(s, 1)).reshape(s.size, -1)
    r2 = np.asarray(path(s, 2)).reshape(s.size, -1)
    r3 = path_third_derivative(path, s)
    knot = np.isin(s, rt.path_knots(path))
    # C2 paths agree everywhere; the polyline's q' jumps at its knots, where
    # the table takes the right-hand span as the path does
    for g, r in ((d1, r1), (d2, r2)):
        np.testing.assert_allclose(g[~knot], r[~knot], rtol=0, atol=1e-9 * np.abs(r).max())
    np.testing.assert_array_equal(d3, r3)
    np.testing.assert_array_equal(table.third(s), r3)
    if k < 2:  # C2 splines: also at the knots
        np.testing.assert_allclose(d1, r1, rtol=0, atol=1e-9 * np.abs(r1).max())


@pytest.mark.parametrize("w", [5e-4, 4e-3])
def test_smooth_peaks_bound_dense_sampling(panda, w):
    path, sc = _smoothed(panda, w)
    t = rt._sample_times(sc.duration, 1000.0)
    bound = rt.smooth_peaks(path, sc, t[::4])
    fine = np.linspace(0.0, sc.duration, 400_001)
    s, sd, sdd, sddd = sc.derivatives_reference(fine)
    d1 = np.asarray(path(s, 1)).reshape(s.size, -1)
    d2 = np.asarray(path(s, 2)).reshape(s.size, -1)
    d3 = path_third_derivative(path, s)
    dense = (
        np.abs(d1 * sd[:, None]).max(axis=0),
        np.abs(d2 * (sd * sd)[:, None] + d1 * sdd[:, None]).max(axis=0),
        np.abs(d3 * (sd**3)[:, None] + 3 * d2 * (sd * sdd)[:, None] + d1 * sddd[:, None]).max(
            axis=0
        ),
    )
    for b, d in zip(bound, dense, strict=True):
        assert np.all(b >= d * (1 - 1e-9))  # never below the motion's peak
        assert np.all(b <= d * 1.1 + 1e-9 * d.max())  # a bound, not a gross one


def test_retime_torques_are_rnea_per_sample_and_deterministic(panda):
    path = _bspline(panda, 7)
    a = ho.retime(panda, path)
    b = ho.retime(panda, path)
    data = panda.model.createData()
    ref = np.array([pin.rnea(panda.model, data, *x) for x in zip(a.q, a.qd, a.qdd, strict=True)])
    np.testing.assert_array_equal(a.tau, ref)
    for f in ("t", "q", "qd", "qdd", "tau", "qddd"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    assert a.metrics["peak_jerk_ratio_max"] <= 1.0
    for k in ("velocity", "acceleration", "torque"):
        assert a.metrics[f"peak_{k}_ratio_max"] <= 1.0


def test_toppra_spline_path_retimes_like_before(panda):
    # an explicit toppra interpolator (no breakpoints attribute: ss_waypoints knots)
    w = panda.random_walk(5, seed=9)
    path = ta.SplineInterpolator(np.linspace(0, 1, w.shape[0]), w)
    traj = ho.retime(panda, path)
    assert traj.metrics["peak_jerk_ratio_max"] <= 1.0
    assert traj.metrics["peak_acceleration_ratio_max"] <= 1.0
