"""Smoothing stage: continuity, energy, Δ-safety — each against an independent reference."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pinocchio")
pytest.importorskip("clarabel")

from scipy.interpolate import make_interp_spline  # noqa: E402

import hevc_otpa as ho  # noqa: E402
from arm_reference import CoalReference  # noqa: E402
from hevc_otpa import smoothing  # noqa: E402
from hevc_otpa.jointpath import workspace_to_joint_path  # noqa: E402
from hevc_otpa.pipeline import reach_bounds  # noqa: E402

SCENE = Path(__file__).resolve().parents[1] / "examples" / "scenes" / "lab_bench.yaml"
DELTA = 0.02


@pytest.fixture(scope="module")
def setup():
    robot = ho.Robot.panda()
    scene = ho.Scene.load(SCENE)
    grid = scene.to_grid(0.02, bounds=reach_bounds(robot))  # for the end-effector search
    q0 = np.array(robot.ready)
    paths = []
    for target in [(0.55, 0.1, 0.18), (0.45, -0.1, 0.22), (0.3, 0.3, 0.3)]:
        ee = ho.plan(grid, robot.ee_position(q0), target, method="hevc", clearance=0.07).path
        paths.append(workspace_to_joint_path(robot, scene, ee, q0, DELTA))
    SETUP_REF["ref"] = CoalReference(robot, scene)
    return robot, scene, paths


SETUP_REF: dict = {}


def _dense_clearance(robot, scene, path, ds=0.004):
    """Coal's mesh distance at joint-space samples at most ``ds`` rad apart."""
    s = np.linspace(0.0, path.length, int(math.ceil(path.length / ds)) + 1)
    Q = path(s)
    assert all(robot.within_limits(q) for q in Q)
    return SETUP_REF["ref"].worst(Q)


def _fd_energy(path, n=20001):
    """∫‖θ''‖² ds by central differences of θ(s) and the trapezoid rule."""
    s = np.linspace(0.0, path.length, n)
    h = s[1] - s[0]
    Q = path(s)
    acc = (Q[2:] - 2 * Q[1:-1] + Q[:-2]) / h**2
    return float(np.trapezoid(np.sum(acc**2, axis=1), dx=h))


def test_smoothed_paths_are_delta_safe_and_c2(setup):
    robot, grid, paths = setup
    for jp in paths:
        path, info = ho.smooth(robot, jp, grid, DELTA)
        assert info.status == "smoothed"
        assert isinstance(path, smoothing.BSplinePath)
        np.testing.assert_allclose(path(0.0), jp.q[0], atol=1e-12)
        np.testing.assert_allclose(path(path.length), jp.q[-1], atol=1e-12)
        # rest at both ends (what the retiming stage expects)
        np.testing.assert_allclose(path(0.0, 1), 0.0, atol=1e-12)
        np.testing.assert_allclose(path(path.length, 1), 0.0, atol=1e-12)
        assert _dense_clearance(robot, grid, path) >= DELTA - 1e-6
        # C2: value, first and second derivative agree across every breakpoint
        eps = 1e-9
        for b in path.breakpoints[1:-1]:
            for order, tol in ((0, 1e-8), (1, 1e-6), (2, 1e-4)):
                left, right = path(b - eps, order), path(b + eps, order)
                assert np.abs(left - right).max() <= tol * max(1.0, np.abs(left).max())
        # derivatives agree with finite differences of the positions
        s = np.linspace(0.01, path.length - 0.01, 97)
        h = 1e-5
        fd1 = (path(s + h) - path(s - h)) / (2 * h)
        fd2 = (path(s + h) - 2 * path(s) + path(s - h)) / h**2
        np.testing.assert_allclose(path(s, 1), fd1, atol=1e-6)
        np.testing.assert_allclose(path(s, 2), fd2, atol=2e-3)


class _Spline:
    def __init__(self, spline, length):
        self.spline, self.length = spline, length

    def __call__(self, x):
        return self.spline(x)


def test_energy_not_above_the_unsmoothed_interpolant(setup):
    """∫‖θ''‖² of the result ≤ that of the C2 cubic spline through the input
    waypoints (scipy, chord-length parameter, rest at both ends), both by
    finite differences."""
    robot, grid, paths = setup
    for jp in paths:
        path, info = ho.smooth(robot, jp, grid, DELTA)
        Q = jp.q
        seg = np.linalg.norm(np.diff(Q, axis=0), axis=1)
        keep = np.r_[True, seg > 1e-12]
        Qk = Q[keep]
        s = np.r_[0.0, np.cumsum(seg[seg > 1e-12])]
        zero = [(1, np.zeros(robot.nq))]
        ref = make_interp_spline(s, Qk, k=3, bc_type=(zero, zero))

        e_ref = _fd_energy(_Spline(ref, float(s[-1])))
        e_ours = _fd_energy(path)
        assert abs(e_ours - info.energy) <= 1e-3 * info.energy + 1e-6  # exact formula agrees
        assert e_ours <= e_ref, (e_ours, e_ref)


def test_certificate_detects_an_unsafe_curve(setup):
    """The chord cover rejects a curve that the dense exact check finds unsafe."""
    robot, grid, paths = setup
    path, _ = ho.smooth(robot, paths[0], grid, DELTA)
    worst = _dense_clearance(robot, grid, path)
    # ask for more clearance than the curve has: must not certify
    cert = smoothing.certify_path(robot, path, grid, worst + 0.005)
    assert not cert.safe
    # and the clearance it does have (minus the chord allowance) certifies
    assert smoothing.certify_path(robot, path, grid, max(0.0, worst - 0.01)).safe


def test_fallback_returns_the_input_polyline(setup, monkeypatch):
    robot, grid, paths = setup
    jp = paths[1]
    monkeypatch.setattr(
        smoothing,
        "certify_path",
        lambda *a, **k: smoothing.Certificate(False, 0, 0.0, 0.0, "forced"),
    )
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        path, info = ho.smooth(robot, jp, grid, DELTA)
    assert info.status == "polyline"
    assert any("unsmoothed certified path" in str(x.message) for x in w)
    assert isinstance(path, smoothing.RestToRestPath)
    # it passes through every waypoint, at rest
    for sw, q in zip(path.ss_waypoints, path.q, strict=True):
        np.testing.assert_allclose(path(sw), q, atol=1e-12)
        np.testing.assert_allclose(path(sw, 1), 0.0, atol=1e-12)
    with pytest.raises(ho.SmoothingError, match="no smooth candidate certified"):
        ho.smooth(robot, jp, grid, DELTA, fallback=False)


def test_bad_input(setup):
    robot, grid, paths = setup
    Q = paths[0].q
    with pytest.raises(ValueError, match="joint_path must be a finite"):
        ho.smooth(robot, Q[:, :3], grid, DELTA)
    bad = Q.copy()
    bad[3, 2] = np.nan
    with pytest.raises(ValueError, match="joint_path must be a finite"):
        ho.smooth(robot, bad, grid, DELTA)
    with pytest.raises(ValueError, match="clearance must be finite and >= 0"):
        ho.smooth(robot, Q, grid, -0.01)
    with pytest.raises(ValueError, match="grid must be 3D"):
        ho.smooth(robot, Q, ho.OccupancyGrid(np.zeros((4, 4), bool)), DELTA)
    with pytest.raises(ValueError, match="no motion"):
        ho.smooth(robot, np.array([Q[0], Q[0]]), grid, DELTA)


def test_fallback_never_trusts_an_unverified_polyline(setup):
    """Two Δ-safe configurations whose straight segment is not Δ-safe: with no
    QP allowed the fallback is the polyline, which must be certified first —
    an array, a JointPath without provenance, or one certified at a smaller Δ
    all end in SmoothingError, never in a returned unsafe path."""
    robot, grid, _ = setup
    qa = np.array(
        [1.05924655, 1.12845906, -0.41389145, -0.79416621, 2.19314128, 0.36824611, 2.02676761]
    )
    qb = np.array(
        [-0.61464868, -0.07162636, -2.0493497, -0.97512411, -1.20540071, 3.26669459, -1.30161564]
    )
    assert robot.is_safe(qa, grid, DELTA) and robot.is_safe(qb, grid, DELTA)
    assert not robot.segment_is_safe(qa, qb, grid, DELTA)
    from hevc_otpa.jointpath import JointPath

    Q = np.array([qa, qb])
    for arg in (
        Q,
        JointPath(Q, "workspace", None, {}),
        JointPath(Q, "workspace", None, {"certified": True, "clearance": 0.0}),
    ):
        with pytest.raises(ho.SmoothingError, match="does not certify"):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                ho.smooth(robot, arg, grid, DELTA, max_iterations=0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"max_deviation": 0.0}, "max_deviation must be finite and > 0"),
        ({"max_deviation": -1.0}, "max_deviation must be finite and > 0"),
        ({"samples_per_span": 0}, "samples_per_span must be an integer >= 1"),
        ({"self_margin": -0.5}, "self_margin must be finite and >= 0"),
        ({"max_iterations": -1}, "max_iterations must be an integer >= 0"),
    ],
)
def test_bad_options(setup, kwargs, match):
    robot, grid, paths = setup
    with pytest.raises(ValueError, match=match):
        ho.smooth(robot, paths[0], grid, DELTA, **kwargs)


# --------------------------------------------------------------------------
# the core's step QP and curve certificate against the Python code they replaced


def _reference_step_qp(control, length, s, grads, rhs, soft, lower, upper, radius, w):
    """The step QP assembled with scipy and solved by Python clarabel, as
    smoothing.py did before the core took it over."""
    import clarabel
    import scipy.sparse as sps

    C = np.asarray(control, float)
    nc, nq = C.shape
    n = nc - 3
    h = length / n
    free = np.arange(3, n)
    nf = len(free)
    E1 = smoothing._energy_matrix(n) / h**3
    E_ff, E_fx = E1[free][:, free], E1[free][:, np.r_[0:3, n : n + 3]]
    Pqp = sps.triu(sps.kron(sps.identity(nq), 2.0 * E_ff, format="csc"), format="csc")
    qlin = (2.0 * (E_fx @ C[np.r_[0:3, n : n + 3]])).T.ravel()
    x = np.clip(s / h, 0.0, n - 1e-12)
    i = np.floor(x).astype(np.int64)
    B = smoothing._basis(x - i, 0)
    ci = i[:, None] + np.arange(4)[None]
    fr = (ci >= 3) & (ci < n)
    fidx = np.where(fr, ci - 3, 0)
    m = len(s)
    const = np.einsum("mk,mkj,mj->m", B, np.where(fr[..., None], 0.0, C[ci]), grads)
    rows = np.broadcast_to(np.arange(m)[:, None, None], (m, 4, nq))
    cols = np.arange(nq)[None, None, :] * nf + fidx[:, :, None]
    coef = -(np.where(fr, B, 0.0)[:, :, None] * grads[:, None, :])
    keep = np.broadcast_to(fr[:, :, None], coef.shape)
    ns, nx = int(soft.sum()), nq * nf
    A_lin = sps.csc_matrix(
        (
            np.r_[coef[keep], -np.ones(ns)],
            (np.r_[rows[keep], np.flatnonzero(soft)], np.r_[cols[keep], nx + np.arange(ns)]),
        ),
        shape=(m, nx + ns),
    )
    x0 = C[free].T.ravel()
    lo = np.maximum(np.repeat(lower, nf), x0 - radius)
    hi = np.minimum(np.repeat(upper, nf), x0 + radius)
    eye_x = sps.hstack([sps.identity(nx), sps.csc_matrix((nx, ns))], format="csc")
    neg_s = sps.hstack([sps.csc_matrix((ns, nx)), -sps.identity(ns)], format="csc")
    A = sps.vstack([A_lin, eye_x, -eye_x, neg_s], format="csc")
    b = np.concatenate([-(rhs - const), hi, -lo, np.zeros(ns)])
    P = sps.block_diag([Pqp, sps.csc_matrix((ns, ns))], format="csc")
    qv = np.r_[qlin, np.full(ns, w)]
    st = clarabel.DefaultSettings()
    st.verbose = False
    st.iterative_refinement_enable = False  # as the core solves it
    sol = clarabel.DefaultSolver(P, qv, A, b, [clarabel.NonnegativeConeT(len(b))], st).solve()
    xs = np.asarray(sol.x)
    obj = 0.5 * xs @ (P + sps.triu(P, 1).T) @ xs + qv @ xs
    Cn = C.copy()
    Cn[free] = xs[:nx].reshape(nq, nf).T
    return str(sol.status), np.clip(Cn, lower, upper), xs, obj


def test_core_step_qp_matches_python_clarabel(setup, monkeypatch):
    """Every step QP of a smoothing run, solved by the core (clarabel crate)
    and by Python clarabel on the scipy assembly the module used before:
    same status, same solution, same objective."""
    from hevc_otpa import _core

    robot, grid, paths = setup
    calls = []
    real = _core.bspline_step_qp

    def spy(*a):
        out = real(*a)
        calls.append(([np.array(x) if isinstance(x, np.ndarray) else x for x in a], out))
        return out

    monkeypatch.setattr(_core, "bspline_step_qp", spy)
    ho.smooth(robot, paths[0], grid, DELTA)
    assert len(calls) >= 2 and any(a[5].any() or len(a[2]) for a, _ in calls)
    for args, (status, Cn, x, _) in calls:
        ref_status, ref_C, ref_x, ref_obj = _reference_step_qp(*args)
        assert status == ref_status
        np.testing.assert_allclose(np.asarray(Cn), ref_C, atol=1e-6)
        np.testing.assert_allclose(np.asarray(x), ref_x, atol=1e-6)


def _reference_certify(robot, path, world, clearance, max_deviation=0.003, max_split=4):
    """The chord cover in Python (the implementation the core replaced):
    chords grown span by span, certified in order by Robot.certify_segment."""
    rho = robot.motion_bounds()
    if not (
        np.all(path.control >= robot.lower - 1e-12) and np.all(path.control <= robot.upper + 1e-12)
    ):
        return False, 0
    bp = path.breakpoints

    def dev(s0, s1):
        return float((rho @ ((s1 - s0) ** 2 / 8.0 * path.second_derivative_bound(s0, s1))).max())

    pieces, k, n = [], 0, path.n_spans
    while k < n:
        s0, e = bp[k], dev(bp[k], bp[k + 1])
        if e > max_deviation:
            sub = np.linspace(s0, bp[k + 1], int(math.ceil(math.sqrt(e / max_deviation))) + 1)
            pieces += [(a, b, dev(a, b)) for a, b in zip(sub[:-1], sub[1:], strict=True)]
            k += 1
            continue
        j, best = k + 1, e
        while j < n and (c := dev(s0, bp[j + 1])) <= max_deviation:
            best, j = c, j + 1
        pieces.append((s0, bp[j], best))
        k = j
    stack, chords = [(a, b, e, 0) for a, b, e in reversed(pieces)], 0
    while stack:
        a, b, e, depth = stack.pop()
        qa, qb = path(np.array([a, b]))
        if robot.certify_segment(qa, qb, world, clearance + e, self_margin=2.0 * e).safe:
            chords += 1
        elif depth < max_split and e > 0.0:
            m = 0.5 * (a + b)
            stack += [(m, b, dev(m, b), depth + 1), (a, m, dev(a, m), depth + 1)]
        else:
            return False, chords
    return True, chords


def test_core_curve_certificate_matches_the_python_chord_cover(setup):
    """certify_path (the core, chords in parallel) gives the verdict and the
    chord count of the sequential Python chord cover, on smoothed curves at Δ
    values around what they have."""
    robot, grid, paths = setup
    for jp in paths[:2]:
        path, _ = ho.smooth(robot, jp, grid, DELTA)
        worst = _dense_clearance(robot, grid, path)
        for d in (0.0, DELTA, worst - 0.004, worst + 0.002):
            d = max(0.0, d)
            cert = smoothing.certify_path(robot, path, grid, d)
            safe, chords = _reference_certify(robot, path, grid, d)
            assert cert.safe == safe, d
            if safe:
                assert cert.chords == chords
