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
