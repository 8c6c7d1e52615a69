"""Joint-space smoothing (paper §7, §11, §14.4): a cubic B-spline QP with
linearised clearance constraints, solved by SQP and certified.

Representation
    A uniform cubic B-spline θ(s), s ∈ [0, S] (S = joint-space length of
    the input path, rad), with control points C_0 … C_{n+2} for n spans.
    It is C2 everywhere; the first and last three control points are the
    start and goal, so the path starts and ends exactly there at rest
    (θ' = θ'' = 0) — what the retiming stage wants. By the convex-hull
    property, control points inside the joint limits keep the whole curve
    inside them.

QP (one per SQP iteration; assembled and solved by the core with the
clarabel crate, ``_core.bspline_step_qp``, see rust/src/arm/smooth.rs)
    minimise ∫‖θ''(s)‖² ds (exact: θ'' is piecewise linear in s)
    subject to the fixed end points, joint-limit and trust-region bounds on
    the control points, and, at sample points s_j of every span and every
    collision link i near an obstacle, its exact clearance (the Rust core:
    link geometry against the world) linearised with its gradient from the
    witness points:
    d_i(θ_k(s_j)) + ∇d_i · (θ(s_j) − θ_k(s_j)) ≥ min(Δ + margin, d_i(θ_k(s_j)))
    where the iterate is clear (the right-hand side keeps it feasible, so the
    energy never increases from one accepted iterate to the next), and ≥
    Δ + margin with an ℓ1-penalised slack where it is not (restoring).
    A step is accepted when the sampled clearance does not get worse.

Certification (never sampled)
    The curve is covered by chords. On a chord of parameter length h the
    curve deviates from the chord by at most h²/8 · max|θ_j''| per joint
    (θ'' is piecewise linear, so its maximum is at the breakpoints); a
    point of link i moves at most Σ_j ρ_ij δ_j for joint deviations δ (ρ:
    :meth:`Robot.motion_bounds`). Each chord is certified by the core's
    segment certificate (what :meth:`Robot.certify_segment` runs) at Δ + that
    bound (self-collision at twice it), so every point of the curve is
    Δ-safe; the cover and its certificates run in the core, chords in
    parallel (``CoreEnv.certify_bspline``). A failing chord is
    halved (the allowance shrinks 4×) before the curve is declared unsafe.

A round's result that does not certify adds constraint samples along the
failing chord and the SQP continues (``max_rounds``); then the earlier
iterates and the start spline are tried; when nothing smooth certifies, the
certified input polyline is returned as a rest-to-rest path with a warning —
never an unsafe path.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
from toppra.interpolator import AbstractGeometricPath

from . import _core, metrics
from .errors import InvalidInputError, SmoothingError

__all__ = ["BSplinePath", "RestToRestPath", "SmoothingInfo", "smooth", "certify_path"]


def _basis(u: np.ndarray, order: int) -> np.ndarray:
    """Uniform cubic B-spline basis (T, 4) at local parameters u ∈ [0, 1], d^order/du^order."""
    u = np.asarray(u, dtype=np.float64)
    if order == 0:
        w = 1.0 - u
        return (
            np.stack([w**3, 3 * u**3 - 6 * u**2 + 4, -3 * u**3 + 3 * u**2 + 3 * u + 1, u**3], -1)
            / 6
        )
    if order == 1:
        return np.stack([-((1 - u) ** 2), 3 * u**2 - 4 * u, -3 * u**2 + 2 * u + 1, u**2], -1) / 2
    if order == 2:
        return np.stack([1 - u, 3 * u - 2, -3 * u + 1, u], -1)
    raise ValueError("order must be 0, 1 or 2")


class BSplinePath(AbstractGeometricPath):
    """Uniform cubic B-spline joint path θ(s), s ∈ [0, ``length``] (rad).

    ``control`` (n + 3, nq) control points for n spans. Evaluate with
    ``path(s, order)`` → (nq,) or (T, nq); ``ss_waypoints`` (W,) gives, for
    each waypoint of the path it was fitted to, the parameter of the closest
    curve point (monotone).
    """

    def __init__(self, control: np.ndarray, length: float, ss_waypoints=None) -> None:
        C = np.asarray(control, dtype=np.float64)
        if C.ndim != 2 or C.shape[0] < 4:
            raise InvalidInputError(f"control must be (n + 3, nq) with n >= 1, got {C.shape}")
        self.control = C
        self.n_spans = C.shape[0] - 3
        self.length = float(length)
        self.h = self.length / self.n_spans
        self.ss_waypoints = None if ss_waypoints is None else np.asarray(ss_waypoints, float)

    @property
    def dof(self) -> int:
        return int(self.control.shape[1])

    @property
    def path_interval(self) -> np.ndarray:
        return np.array([0.0, self.length])

    @property
    def breakpoints(self) -> np.ndarray:
        """Span boundaries (n + 1,) in s."""
        return np.linspace(0.0, self.length, self.n_spans + 1)

    def _locate(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = np.clip(s / self.h, 0.0, self.n_spans)
        i = np.minimum(np.floor(x).astype(np.int64), self.n_spans - 1)
        return i, x - i

    def __call__(self, path_positions, order: int = 0) -> np.ndarray:
        s = np.asarray(path_positions, dtype=np.float64)
        scalar = s.ndim == 0
        i, u = self._locate(np.atleast_1d(s))
        B = _basis(u, order) / self.h**order  # (T, 4)
        idx = i[:, None] + np.arange(4)[None]
        out = np.einsum("tk,tkj->tj", B, self.control[idx])
        return out[0] if scalar else out

    def second_derivative_bound(self, s0: float, s1: float) -> np.ndarray:
        """max over [s0, s1] of |θ_j''(s)| per joint (exact: θ'' is piecewise linear)."""
        bp = self.breakpoints
        inner = bp[(bp > s0) & (bp < s1)]
        pts = np.concatenate([[s0], inner, [s1]])
        return np.abs(self(pts, 2)).max(axis=0)

    def energy(self) -> float:
        """∫‖θ''(s)‖² ds over the whole path (exact)."""
        C = self.control
        d = C[:-2] - 2 * C[1:-1] + C[2:]  # per-span-boundary second differences
        a, b = d[:-1], d[1:]
        per_span = (np.sum(a * a, 1) + np.sum(a * b, 1) + np.sum(b * b, 1)) / 3.0
        return float(per_span.sum() / self.h**3)


class RestToRestPath(AbstractGeometricPath):
    """A certified joint polyline as a C1 rest-to-rest path: on each segment
    θ = q_k + (q_{k+1} − q_k)(3σ² − 2σ³) with σ the local parameter, so the
    robot stops at every waypoint. The smoothing fallback; s ∈ [0, S] with
    S the polyline length (rad)."""

    def __init__(self, waypoints: np.ndarray) -> None:
        Q = np.asarray(waypoints, dtype=np.float64)
        seg = np.linalg.norm(np.diff(Q, axis=0), axis=1)
        keep = np.concatenate([[True], seg > 0])
        self.q = Q[keep]
        seg = seg[seg > 0]
        if len(self.q) < 2:
            raise InvalidInputError("the path has no motion (all waypoints equal)")
        self.ss_waypoints = np.concatenate([[0.0], np.cumsum(seg)])
        self.length = float(self.ss_waypoints[-1])

    @property
    def dof(self) -> int:
        return int(self.q.shape[1])

    @property
    def path_interval(self) -> np.ndarray:
        return np.array([0.0, self.length])

    def __call__(self, path_positions, order: int = 0) -> np.ndarray:
        s = np.asarray(path_positions, dtype=np.float64)
        scalar = s.ndim == 0
        s1 = np.clip(np.atleast_1d(s), 0.0, self.length)
        k = np.clip(np.searchsorted(self.ss_waypoints, s1, side="right") - 1, 0, len(self.q) - 2)
        L = self.ss_waypoints[k + 1] - self.ss_waypoints[k]
        sig = (s1 - self.ss_waypoints[k]) / L
        dq = self.q[k + 1] - self.q[k]
        if order == 0:
            out = self.q[k] + dq * (3 * sig**2 - 2 * sig**3)[:, None]
        elif order == 1:
            out = dq * ((6 * sig - 6 * sig**2) / L)[:, None]
        elif order == 2:
            out = dq * ((6 - 12 * sig) / L**2)[:, None]
        else:
            raise ValueError("order must be 0, 1 or 2")
        return out[0] if scalar else out


@dataclass
class SmoothingInfo:
    """What :func:`smooth` did: ``status`` ("smoothed", "start-spline",
    "polyline"), SQP ``iterations`` (QPs solved), ``accepted`` steps,
    ``qp_time`` and ``certify_time`` (s), ``energy_initial`` / ``energy``
    (∫‖θ''‖² ds of the start spline and of the result), ``chords`` of the
    final certificate and its largest chord deviation bound (m)."""

    status: str
    iterations: int = 0
    accepted: int = 0
    qp_time: float = 0.0
    certify_time: float = 0.0
    linearize_time: float = 0.0
    total_time: float = 0.0
    energy_initial: float = math.nan
    energy: float = math.nan
    chords: int = 0
    max_deviation: float = 0.0
    history: list[dict[str, Any]] = field(default_factory=list)


@dataclass
class Certificate:
    safe: bool
    chords: int
    max_deviation: float
    failed_at: float | None = None  # s where the first failing chord starts
    reason: str = ""
    failed_end: float | None = None  # and ends


def certify_path(
    robot: Any,
    path: BSplinePath,
    grid: Any,
    clearance: float,
    *,
    max_deviation: float = 0.003,
    self_margin: float = 0.0,
    max_split: int = 4,
) -> Certificate:
    """Certify every point of a B-spline path Δ-safe by a chord cover (module doc).

    Chords are grown span by span while the deviation bound stays below
    ``max_deviation`` (m); a span whose bound alone exceeds it is split. A
    chord that fails is halved (up to ``max_split`` times) before the curve
    is declared unsafe: the failure may come from the allowance, not the curve.
    """
    safe, chords, worst, f0, f1, reason = robot.collision_env(grid).certify_bspline(
        np.ascontiguousarray(path.control, dtype=np.float64),
        float(path.length),
        float(clearance),
        float(self_margin),
        float(max_deviation),
        int(max_split),
    )
    if safe:
        return Certificate(True, int(chords), float(worst))
    return Certificate(False, int(chords), float(worst), f0, str(reason), f1)


def _interpolating_control(P: np.ndarray) -> np.ndarray:
    """Control points (n + 3) whose B-spline passes through P_0..P_n at the span
    boundaries, with triple end points (rest at both ends)."""
    n = len(P) - 1
    # unknowns C_3..C_{n-1}; boundary k (k = 0..n) value = (C_k + 4 C_{k+1} + C_{k+2}) / 6
    nc = n + 3
    C = np.zeros((nc, P.shape[1]))
    C[:3] = P[0]
    C[-3:] = P[-1]
    m = nc - 6
    if m <= 0:
        return C
    # equations at interior boundaries k = 2..n-2 determine C_3..C_{n-1}
    rows = []
    rhs = []
    for k in range(1, n):
        row = np.zeros(m)
        r = 6.0 * P[k]
        for off, w in ((0, 1.0), (1, 4.0), (2, 1.0)):
            idx = k + off
            if 3 <= idx <= nc - 4:
                row[idx - 3] += w
            else:
                r = r - w * C[idx]
        rows.append(row)
        rhs.append(r)
    A = np.array(rows)
    Bm = np.array(rhs)
    sol, *_ = np.linalg.lstsq(A, Bm, rcond=None)
    C[3:-3] = sol
    return C


def _energy_matrix(n_spans: int) -> sp.csc_matrix:
    """(n + 3)² matrix E with Σ_span ∫‖θ_uu‖² du = tr(Cᵀ E C)."""
    nc = n_spans + 3
    D = sp.diags([1.0, -2.0, 1.0], [0, 1, 2], shape=(nc - 2, nc))
    t = np.full(nc - 2, 2.0)
    t[0] = t[-1] = 1.0
    T = sp.diags([np.full(nc - 3, 0.5), t, np.full(nc - 3, 0.5)], [-1, 0, 1])
    return (D.T @ T @ D / 3.0).tocsc()


class _Linearizer:
    """Exact link clearances at many configurations (the Rust core, in
    parallel) and their gradients: values ``min(d, cap)`` (T, L) per link,
    ``grad(t, e)`` → (m, nv) for selected (sample, link) pairs."""

    def __init__(self, robot: Any, world: Any, cap: float) -> None:
        self.env = robot.collision_env(world)
        self.cap = cap

    def __call__(self, Q: np.ndarray) -> tuple[np.ndarray, Any]:
        vals, G = self.env.link_clearances_many(np.ascontiguousarray(Q), self.cap)
        vals, G = np.asarray(vals), np.asarray(G)

        def grad(t: np.ndarray, e: np.ndarray) -> np.ndarray:
            return G[t, e]

        return vals, grad


def smooth(
    robot: Any,
    joint_path: Any,
    grid: Any,
    clearance: float,
    *,
    spacing: float = 0.15,
    margin: float = 0.005,
    activation: float = 0.03,
    samples_per_span: int = 2,
    trust_region: float = 0.1,
    max_trust_region: float = 0.4,
    min_trust_region: float = 0.005,
    max_iterations: int = 12,
    max_rounds: int = 3,
    slack_weight: float = 1e5,
    tolerance: float = 0.01,
    max_deviation: float = 0.003,
    self_margin: float = 0.0,
    fallback: bool = True,
    certified_input: bool | None = None,
) -> tuple[AbstractGeometricPath, SmoothingInfo]:
    """Smooth a certified joint path into a certified C2 cubic B-spline.

    Parameters
    ----------
    robot : Robot
    joint_path : JointPath or (N, nq) array
        Waypoints whose straight segments are Δ-safe (e.g. from
        :func:`hevc_otpa.workspace_to_joint_path`).
    grid : Scene, World or OccupancyGrid (3D)
        The world the curve must keep Δ from (a Scene: its exact geometry).
    clearance : float
        Δ (m), for every collision link of the robot along the whole curve.
    spacing : float
        Control-point spacing along the input path (rad); sets the span count.
    margin : float
        Extra clearance (m) the linearised constraints ask for, so that the
        certified chord cover (which needs Δ + deviation) usually passes.
    activation : float
        Links with clearance below Δ + activation (m) get constraints.
    samples_per_span : int
        Constraint sample points per span.
    trust_region, min_trust_region, max_trust_region : float
        Box radius (rad) on the control-point step: starts at
        ``trust_region``, halved on a rejected step, doubled (up to
        ``max_trust_region``) on an accepted one.
    max_iterations : int
        QPs per round (0: fit and certify only).
    slack_weight : float
        ℓ1 penalty (per metre) on the slack of the soft constraints of
        samples below Δ + margin/2 (restoring clearance).
    max_rounds : int
        SQP rounds: a round whose result fails the certificate adds
        constraint samples along the failing chord and continues (with half
        the QP budget).
    tolerance : float
        Stop when an accepted step lowers ∫‖θ''‖² by less than this fraction.
    max_deviation : float
        Chord-cover deviation bound per chord (m), see :func:`certify_path`.
    fallback : bool
        When nothing smooth certifies, return the certified input polyline
        as a rest-to-rest :class:`RestToRestPath` with a warning (else raise).
    certified_input : bool, optional
        Whether the input segments are already certified at this Δ. Default:
        True only for a ``JointPath`` whose diagnostics say it was certified
        at a clearance ≥ Δ (and ``self_margin`` is 0); otherwise the polyline
        is certified segment by segment before it is used as the fallback.

    Returns
    -------
    path : BSplinePath (or RestToRestPath on fallback)
        Usable directly by :func:`hevc_otpa.retime` (a toppra geometric path).
    info : SmoothingInfo

    Raises
    ------
    InvalidInputError
        Malformed input (shape, NaN, limits, Δ < 0).
    SmoothingError
        The QP solver failed, or nothing certified and ``fallback`` is off;
        ``partial`` holds the input waypoints.
    """
    t_start = time.perf_counter()
    Q = np.asarray(getattr(joint_path, "q", joint_path), dtype=np.float64)
    if Q.ndim != 2 or Q.shape[1] != robot.nq or len(Q) < 2 or not np.isfinite(Q).all():
        raise InvalidInputError(
            f"joint_path must be a finite (N >= 2, {robot.nq}) array, got shape {Q.shape}"
        )
    delta = float(clearance)
    if not (math.isfinite(delta) and delta >= 0):
        raise InvalidInputError(f"clearance must be finite and >= 0, got {clearance!r}")
    from .world import as_world

    world = as_world(grid)
    for name, v in (
        ("spacing", spacing),
        ("trust_region", trust_region),
        ("max_trust_region", max_trust_region),
        ("min_trust_region", min_trust_region),
        ("max_deviation", max_deviation),
    ):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise InvalidInputError(f"{name} must be finite and > 0, got {v!r}")
    for name, v in (("margin", margin), ("activation", activation), ("self_margin", self_margin)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
            raise InvalidInputError(f"{name} must be finite and >= 0, got {v!r}")
    for name, v, least in (
        ("samples_per_span", samples_per_span, 1),
        ("max_rounds", max_rounds, 1),
        ("max_iterations", max_iterations, 0),
    ):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < least:
            raise InvalidInputError(f"{name} must be an integer >= {least}, got {v!r}")
    if not (np.all(Q >= robot.lower) and np.all(Q <= robot.upper)):
        raise InvalidInputError("joint_path leaves the joint limits")

    L = metrics.path_length(Q)
    if L == 0.0:
        raise InvalidInputError("joint_path has no motion (all waypoints equal)")
    P = metrics.resample(Q, segments=max(3, math.ceil(L / spacing)))
    n = len(P) - 1
    nq = robot.nq
    info = SmoothingInfo(status="start-spline")

    def waypoint_params(path: BSplinePath) -> np.ndarray:
        ss = np.linspace(0.0, path.length, 20 * path.n_spans + 1)
        curve = path(ss)
        out = np.empty(len(Q))
        lo = 0
        for w, q in enumerate(Q):
            j = lo + int(np.argmin(np.linalg.norm(curve[lo:] - q, axis=1)))
            out[w] = ss[j]
            lo = j
        out[0], out[-1] = 0.0, path.length
        return out

    def certify(path: BSplinePath) -> Certificate:
        t0 = time.perf_counter()
        c = certify_path(
            robot, path, world, delta, max_deviation=max_deviation, self_margin=self_margin
        )
        info.certify_time += time.perf_counter() - t0
        return c

    lower = np.broadcast_to(robot.lower, (n + 3, nq))
    upper = np.broadcast_to(robot.upper, (n + 3, nq))
    C = np.clip(_interpolating_control(P), lower, upper)
    current = BSplinePath(C, L)
    info.energy_initial = current.energy()
    best: BSplinePath | None = None
    best_cert: Certificate | None = None
    cert = Certificate(False, 0, 0.0, reason="not certified")

    # --- the QP pieces that do not change between iterations
    free = np.arange(3, n)  # control points C_3..C_{n-1}
    nf = len(free)
    lin = _Linearizer(robot, world, cap=delta + activation + 1e-9)
    radius = float(trust_region)
    if nf == 0:
        max_iterations = 0

    lo_q = np.ascontiguousarray(robot.lower, dtype=np.float64)
    hi_q = np.ascontiguousarray(robot.upper, dtype=np.float64)

    # constraint samples s_j (span i, local u); certificate failures add more
    us = (np.arange(samples_per_span) + 0.5) / samples_per_span
    S: dict[str, np.ndarray] = {}

    def set_samples(s_new: np.ndarray) -> None:
        x = np.clip(s_new / current.h, 0.0, n - 1e-12)
        i = np.floor(x).astype(np.int64)
        S["s"], S["i"] = s_new, i
        S["B"] = _basis(x - i, 0)  # (T, 4)
        ci = i[:, None] + np.arange(4)[None]  # (T, 4) control-point index
        S["ci"] = ci
        S["free"] = (ci >= 3) & (ci < n)
        S["fidx"] = np.where(S["free"], ci - 3, 0)

    set_samples((np.repeat(np.arange(n), samples_per_span) + np.tile(us, n)) * current.h)

    def linearize(path: BSplinePath) -> tuple[np.ndarray, np.ndarray, Any]:
        t0 = time.perf_counter()
        Qs = path(S["s"])
        vals, grad = lin(Qs)
        info.linearize_time += time.perf_counter() - t0
        return Qs, vals, grad

    iterate = current
    accepted: list[BSplinePath] = []
    Qs, vals, grads = linearize(iterate)
    # the sampled check asks for Δ + margin/2, or what the fixed end
    # configurations allow (a goal can sit closer than that to an obstacle)
    ends = lin(np.array([Q[0], Q[-1]]))[0].min()
    accept_at = delta + max(0.0, min(0.5 * margin, 0.5 * (ends - delta)))
    budget = max_iterations
    for _round in range(max_rounds):
        while info.iterations < budget:
            t_lp, e_lp = np.nonzero(vals < delta + activation)
            m_lin = len(t_lp)
            G = grads(t_lp, e_lp)  # (m, nq)
            v = vals[t_lp, e_lp]
            # keep the current iterate feasible where it is clear; where it is
            # not, ask for what a step inside the trust region can give
            # clear samples: hard, never worse than now (so the current iterate
            # is feasible); samples below Δ + margin/2 (restoring): soft, with
            # an ℓ1-penalised slack asking for Δ + margin
            soft = v < accept_at
            target = np.where(soft, delta + margin, np.minimum(delta + margin, v))
            # g·θ(s) ≥ target − v + g·θ_k(s), assembled and solved in the core
            rhs = target - v + np.einsum("mj,mj->m", G, Qs[t_lp])
            t0 = time.perf_counter()
            status, Cn, _, _ = _core.bspline_step_qp(
                iterate.control,
                L,
                S["s"][t_lp],
                np.ascontiguousarray(G),
                rhs,
                soft,
                lo_q,
                hi_q,
                radius,
                slack_weight,
            )
            info.qp_time += time.perf_counter() - t0
            info.iterations += 1
            record: dict[str, Any] = {"status": status, "radius": radius, "constraints": m_lin}
            info.history.append(record)
            if status not in ("Solved", "AlmostSolved"):
                radius /= 2
                if radius < min_trust_region:
                    break
                continue
            cand = BSplinePath(np.asarray(Cn), L)
            e_new, e_old = cand.energy(), iterate.energy()
            record["energy"] = e_new
            Qc, vc, gc = linearize(cand)
            # sampled check (the certificate comes at the end of the round);
            # while the iterate is not clear, a step that raises the worst
            # clearance is kept
            safe_now = vals.min() >= accept_at
            if vc.min() < accept_at and (safe_now or vc.min() <= vals.min()):
                record["rejected"] = f"sampled clearance {vc.min():.4f} m"
                radius /= 2
                if radius < min_trust_region:
                    break
                continue
            info.accepted += 1
            accepted.append(cand)
            iterate, Qs, vals, grads = cand, Qc, vc, gc
            radius = min(2 * radius, max_trust_region)
            if vc.min() >= accept_at and e_old - e_new <= tolerance * e_old:
                break
        # certify this round's result; a failure adds constraint samples
        # along the failing chord and the SQP continues from there
        if not accepted:
            break
        c_cert = certify(accepted[-1])
        cert = c_cert
        info.history.append(
            {"certify": c_cert.safe, "reason": c_cert.reason, "failed_at": c_cert.failed_at}
        )
        if c_cert.safe:
            best, best_cert = accepted[-1], c_cert
            break
        if c_cert.failed_at is None or c_cert.failed_end is None or _round == max_rounds - 1:
            break
        f0, f1 = c_cert.failed_at, c_cert.failed_end
        extra = np.linspace(f0, f1, 9)
        set_samples(np.union1d(S["s"], extra))
        Qs, vals, grads = linearize(iterate)
        budget = info.iterations + max_iterations // 2
        radius = max(radius, trust_region)

    if best is None:  # walk back through the earlier iterates and the start spline
        for cand in [*reversed(accepted[:-1]), current]:
            c_cert = certify(cand)
            cert = c_cert
            info.history.append({"certify": c_cert.safe, "reason": c_cert.reason})
            if c_cert.safe:
                best, best_cert = cand, c_cert
                break

    info.total_time = time.perf_counter() - t_start
    if best is not None:
        best.ss_waypoints = waypoint_params(best)
        info.status = "start-spline" if best is current else "smoothed"
        info.energy = best.energy()
        info.chords = best_cert.chords
        info.max_deviation = best_cert.max_deviation
        return best, info
    msg = (
        f"no smooth candidate certified Δ = {delta} m after {info.iterations} QPs "
        f"(last failure: {cert.reason or 'see history'})"
    )
    if not fallback:
        raise SmoothingError(msg, partial=Q)
    if certified_input is None:
        # trusted only when a JointPath says it was certified for this Δ
        diag = getattr(joint_path, "diagnostics", None) or {}
        certified_input = (
            diag.get("certified") is True
            and float(diag.get("clearance", -1.0)) >= delta
            and self_margin <= 0.0
        )
    if not certified_input:
        for k in range(len(Q) - 1):
            c = robot.certify_segment(Q[k], Q[k + 1], world, delta, self_margin=self_margin)
            if not c.safe:
                raise SmoothingError(
                    f"{msg}, and the input segment {k}→{k + 1} does not certify ({c.reason})",
                    partial=Q,
                )
    warnings.warn(f"smoothing: {msg}; returning the unsmoothed certified path", stacklevel=2)
    info.status = "polyline"
    poly = RestToRestPath(Q)
    info.energy = math.nan
    return poly, info
