"""Inverse kinematics: damped least squares with adaptive damping (paper §6).

Each workspace waypoint x* is mapped to a configuration θ by solving (§6)

    θ_k = argmin_{θ ∈ Θ} ‖f(θ) − x*‖² + η ‖θ − θ_{k−1}‖²

with damped-least-squares steps Δθ = (JᵀJ + μI)⁻¹ Jᵀ (x* − f(θ)) and a
damping μ > 0 chosen adaptively. :func:`solve_ik` implements it as follows.

Residual and Jacobian
    Position residual e_p = p* − p(θ) (world, metres). For a pose target,
    rotation residual e_R = log3(R* R(θ)ᵀ) (world axes, radians; its norm is
    the rotation angle between the two orientations), scaled by
    ``rot_weight`` (m/rad). The matching Jacobian is the end-effector frame
    Jacobian in ``LOCAL_WORLD_ALIGNED`` (linear rows: velocity of the frame
    origin; angular rows: world angular velocity, the first-order change of
    e_R up to sign). Frame placement and Jacobian come from one
    ``pin.computeFrameJacobian`` call.

Adaptive damping (error-based Levenberg–Marquardt)
    μ = λ · E(θ) + μ_min,   E = ½ ‖W e‖²
    (``damping`` = λ, ``damping_min`` = μ_min). Far from the target (large E)
    the step is short and gradient-like, which keeps the iteration stable
    near singularities; as E → 0 the damping vanishes to μ_min and the step
    becomes Gauss–Newton, so convergence is quadratic. This is the rule of
    Sugihara, "Solvability-unconcerned inverse kinematics by the
    Levenberg–Marquardt method" (IEEE T-RO 2011), with a smaller λ
    (0.1 instead of 1: fewer iterations on the Panda/UR5 benchmarks, see
    ``benches/bench_ik.py``). The 6×6 form Δθ = Jᵀ (J Jᵀ + μI)⁻¹ e is used
    (one Cholesky solve, LAPACK ``dposv``; J Jᵀ + μI is positive definite).

Continuity term η ‖θ − θ_prev‖²
    With ``q_prev`` given, each step also minimises η ‖θ + Δθ − θ_prev‖²,
    but only inside the (damped) null space of the task:
    Δθ = z + Jᵀ (J Jᵀ + μI)⁻¹ (e − J z),  z = −η/(μ+η) · (θ − θ_prev).
    Put into the normal equations of §6 with the task damping kept at μ,
    this is the step of the penalised objective with the penalty acting in
    the task's null space. It therefore never pulls the end effector off
    the target (a plain penalty biases the minimiser by O(η), larger than
    the tolerances); on a redundant arm (Panda) it selects, among the exact
    solutions, one close to θ_prev; on a non-redundant arm (UR5) the null
    space is (almost) empty and θ_prev acts only through the unwrapping
    below. The pull is weak while the error is large (μ ≫ η) and strong
    near the solution.

Joint limits
    Every iterate is kept inside [lower + m, upper − m] (m =
    ``limit_margin``): coordinates that a step would push out are set on
    their bound and the step is re-solved for the remaining joints with the
    blocked columns removed (one active-set pass); revolute joints whose
    range spans at least 2π are instead wrapped by 2π (same pose). The
    returned solution is therefore inside the limits. Revolute joints with
    such a range (the UR5's ±2π joints, converted URDF continuous joints) are
    finally unwrapped: among the 2π-equivalent angles inside the limits, the
    one closest to ``q_prev`` (else ``q_seed``) is returned.

Random restarts
    An attempt stops when it converges (position error < ``tol_pos`` and,
    for a pose, rotation angle < ``tol_rot``), after ``max_iterations``
    Jacobian evaluations, or when E has not decreased by 1 % over
    ``stall_iterations`` iterations. A failed attempt is restarted from a
    configuration drawn uniformly from the central ``restart_spread``
    fraction of each joint range, by a ``numpy.random.Generator`` seeded
    with ``config.seed`` (the global random state is never used), until
    ``max_restarts`` or ``time_budget`` is exhausted. Results are
    deterministic for the same inputs and seed unless the time budget cuts
    the restarts short (``time_budget=None`` removes that source).

Python overhead is kept low (≈10 µs per iteration on the Panda, measured):
one Pinocchio call for pose and Jacobian, one 6×6 Cholesky solve, buffers
reused, no SE3 objects built in the loop.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from .errors import InvalidInputError

if TYPE_CHECKING:  # pragma: no cover
    from .robot import Robot

__all__ = ["IKConfig", "IKResult", "REASONS", "solve_ik"]

#: Possible values of :attr:`IKResult.reason`.
REASONS = ("converged", "unreachable", "joint_limit", "not_converged")

_TWO_PI = 2.0 * math.pi
_EYE3 = np.eye(3)
_lapack_dposv = lapack.dposv
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class IKConfig:
    """Settings of :func:`solve_ik` (units in brackets).

    Attributes
    ----------
    tol_pos : float
        Success threshold on the position error ‖p − p*‖ [m]. Default 1e-4.
    tol_rot : float
        Success threshold on the rotation angle between the achieved and
        target orientations [rad]; ignored for position-only targets.
        Default 1e-3.
    max_iterations : int
        Jacobian evaluations per attempt. Default 100.
    damping : float
        λ of the damping rule μ = λ·E + μ_min, E = ½‖W e‖² (W e in metres,
        rotation rows scaled by ``rot_weight``) [1/rad²]. Default 0.1.
    damping_min : float
        μ_min [m²/rad²]: the damping left at the solution. Default 1e-6.
    rot_weight : float
        Weight of the rotation residual relative to the position residual
        [m/rad]. Default 1.0.
    continuity : float
        η of the continuity term η‖θ − θ_prev‖² (used when ``q_prev`` is
        given; applied in the task null space, see the module docstring)
        [m²/rad²]. 0 disables it. Default 0.01.
    stall_iterations : int
        An attempt is abandoned when E has not decreased by 1 % for this
        many consecutive iterations. Default 6.
    time_budget : float or None
        Wall-clock budget for random restarts [s]: no new attempt starts
        once it is spent (the first attempt always runs). None: no limit.
        Default 0.05.
    max_restarts : int
        Maximum number of random restarts after the first attempt. Default 200.
    restart_spread : float
        Restarts are drawn uniformly from the central fraction
        ``restart_spread`` of each joint range (0 < spread ≤ 1; unbounded
        joints: [−π, π]). Default 0.7.
    limit_margin : float
        Solutions are kept at least this far inside the limits [rad or m].
        Default 1e-9.
    seed : int
        Seed of the restart generator (``numpy.random.default_rng(seed)``).
        Default 0.
    """

    tol_pos: float = 1e-4
    tol_rot: float = 1e-3
    max_iterations: int = 100
    damping: float = 0.1
    damping_min: float = 1e-6
    rot_weight: float = 1.0
    continuity: float = 1e-2
    stall_iterations: int = 6
    time_budget: float | None = 0.05
    max_restarts: int = 200
    restart_spread: float = 0.7
    limit_margin: float = 1e-9
    seed: int = 0

    def __post_init__(self) -> None:
        positive = ("tol_pos", "tol_rot", "damping_min", "rot_weight")
        nonneg = ("damping", "continuity", "limit_margin")
        for name in positive + nonneg:
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InvalidInputError(f"IKConfig.{name} must be a finite number, got {v!r}")
            if name in positive and v <= 0:
                raise InvalidInputError(f"IKConfig.{name} must be > 0, got {v!r}")
            if v < 0:
                raise InvalidInputError(f"IKConfig.{name} must be >= 0, got {v!r}")
        for name in ("max_iterations", "stall_iterations", "max_restarts", "seed"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
                raise InvalidInputError(f"IKConfig.{name} must be an integer, got {v!r}")
            if name in ("max_iterations", "stall_iterations") and v < 1:
                raise InvalidInputError(f"IKConfig.{name} must be >= 1, got {v!r}")
            if v < 0:
                raise InvalidInputError(f"IKConfig.{name} must be >= 0, got {v!r}")
        tb = self.time_budget
        if tb is not None and (not isinstance(tb, (int, float)) or math.isnan(tb) or tb < 0):
            raise InvalidInputError(f"IKConfig.time_budget must be >= 0 or None, got {tb!r}")
        sp = self.restart_spread
        if not isinstance(sp, (int, float)) or not 0.0 < sp <= 1.0:
            raise InvalidInputError(f"IKConfig.restart_spread must be in (0, 1], got {sp!r}")

    def replace(self, **changes: Any) -> IKConfig:
        """A copy with some fields replaced (unknown names raise ``TypeError``)."""
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class IKResult:
    """Outcome of :func:`solve_ik`.

    Attributes
    ----------
    q : (nq,) float64
        The configuration found (inside the joint limits). On failure: the
        best configuration over all attempts (smallest weighted error).
    success : bool
        True iff ``pos_error < tol_pos`` and (pose targets) ``rot_error < tol_rot``.
    pos_error : float
        ‖p(q) − p*‖ [m].
    rot_error : float
        Angle between R(q) and R* [rad]; NaN for position-only targets.
    iterations : int
        Jacobian evaluations over all attempts.
    reason : str
        ``"converged"``: within tolerances (``success``).
        ``"unreachable"``: the target position is farther from the arm's
        first joint than the arm can reach (:attr:`Robot.reach`, checked
        before iterating; no restarts are spent), or the best of at least
        three attempts stalled at a non-zero residual with no joint held at
        a limit: the least-squares error cannot be reduced further, the
        target is (numerically) outside the workspace, e.g. an orientation a
        planar arm cannot take.
        ``"joint_limit"``: the best attempt ended with joints held at their
        limits (the error would decrease only by leaving them): the target
        may be reachable only outside the limits.
        ``"not_converged"``: the iteration, restart or time budget ran out
        while the best attempt was still making progress (or fewer than
        three attempts ran).
    restarts : int
        Random restarts used (0 if the first attempt succeeded).
    runtime_s : float
        Wall-clock time of the call [s].
    """

    q: np.ndarray
    success: bool
    pos_error: float
    rot_error: float
    iterations: int
    reason: str
    restarts: int = 0
    runtime_s: float = 0.0


class _Prepared:
    """Per-(robot, margin, spread) constants of the solver, cached on the robot."""

    __slots__ = ("anywrap", "hi", "hi_list", "lo", "lo_list", "rhi", "rlo", "wrap", "wrap_idx")

    def __init__(self, robot: Robot, margin: float, spread: float) -> None:
        lower = np.asarray(robot.lower, dtype=np.float64)
        upper = np.asarray(robot.upper, dtype=np.float64)
        m = np.minimum(margin, 0.25 * (upper - lower))
        self.lo = lower + m
        self.hi = upper - m
        self.wrap = np.asarray(robot.is_revolute, dtype=bool) & ((self.hi - self.lo) >= _TWO_PI)
        self.anywrap = bool(self.wrap.any())
        self.wrap_idx = [int(i) for i in np.flatnonzero(self.wrap)]
        self.lo_list = self.lo.tolist()
        self.hi_list = self.hi.tolist()
        flo = np.where(np.isfinite(self.lo), self.lo, -math.pi)
        fhi = np.where(np.isfinite(self.hi), self.hi, math.pi)
        mid, half = 0.5 * (flo + fhi), 0.5 * (fhi - flo)
        self.rlo = mid - spread * half
        self.rhi = mid + spread * half


_DEFAULT_CONFIG = IKConfig()


def _prepared(robot: Robot, cfg: IKConfig) -> _Prepared:
    key = (cfg.limit_margin, cfg.restart_spread)
    cache = robot.__dict__.setdefault("_ik_cache", {})
    prep = cache.get(key)
    if prep is None:
        prep = cache[key] = _Prepared(robot, cfg.limit_margin, cfg.restart_spread)
    return prep


def _parse_target(target: Any) -> tuple[np.ndarray, np.ndarray | None]:
    """(position (3,), rotation (3, 3) or None) from a (3,) / (4, 4) target or SE3."""
    if isinstance(target, pin.SE3):
        target = target.homogeneous
    try:
        t = np.asarray(target, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(
            f"target must be a (3,) position or a (4, 4) pose, got {type(target).__name__}"
        ) from exc
    if t.shape == (3,):
        if not np.isfinite(t).all():
            raise InvalidInputError(f"target must be finite, got {t.tolist()}")
        return t.copy(), None
    if t.shape == (4, 4):
        rows = t.tolist()
        if not all(map(math.isfinite, rows[0] + rows[1] + rows[2] + rows[3])):
            raise InvalidInputError("target must be finite, got a pose containing NaN/inf")
        (a, b, c, _), (d, e, f, _), (g, h, i, _), last = rows
        det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
        R = t[:3, :3]
        if (
            last != [0.0, 0.0, 0.0, 1.0]
            or abs(det - 1.0) > 1e-6
            or np.abs(R.T.dot(R) - _EYE3).max() > 1e-6
        ):
            raise InvalidInputError(
                "target (4, 4) must be a homogeneous transform: orthonormal rotation "
                "(det +1) and last row [0, 0, 0, 1]"
            )
        return t[:3, 3].copy(), np.ascontiguousarray(R)
    raise InvalidInputError(
        f"target must have shape (3,) (position) or (4, 4) (pose), got shape {t.shape}"
    )


def _errors(robot: Robot, q: np.ndarray, pt: np.ndarray, Rt: np.ndarray | None) -> tuple:
    model, data = robot.model, robot.data
    pin.forwardKinematics(model, data, q)
    M = pin.updateFramePlacement(model, data, robot.ee_frame_id)
    pe = float(np.linalg.norm(M.translation - pt))
    re = math.nan if Rt is None else float(np.linalg.norm(pin.log3(Rt @ M.rotation.T)))
    return pe, re


def solve_ik(
    robot: Robot,
    target: Any,
    q_seed: Any,
    config: IKConfig | None = None,
    q_prev: Any = None,
) -> IKResult:
    """Joint configuration placing the end effector at ``target``.

    Damped least squares with error-based adaptive damping, joint limits,
    a continuity term and seeded random restarts; see the module docstring
    for the algorithm.

    Parameters
    ----------
    robot : Robot
        The arm; its ``data`` workspace is used (not thread-safe).
    target : (3,) or (4, 4) array-like, or pinocchio.SE3
        End-effector position [m] (position only), or homogeneous pose in
        the world frame (position and orientation).
    q_seed : (nq,) array-like
        Initial configuration [rad, m]; projected into the limits.
    config : IKConfig, optional
        Solver settings (default ``IKConfig()``).
    q_prev : (nq,) array-like, optional
        Previous solution θ_{k−1} for the continuity term η‖θ − θ_{k−1}‖²
        and the unwrapping of ≥2π-range revolute joints.

    Returns
    -------
    IKResult

    Raises
    ------
    ValueError
        (:class:`~hevc_otpa.errors.InvalidInputError`) for a malformed
        ``target``, ``q_seed`` or ``q_prev`` (wrong shape, NaN/inf, a
        non-rigid pose); the message names the argument.
    """
    t_start = time.perf_counter()
    cfg = _DEFAULT_CONFIG if config is None else config
    if not isinstance(cfg, IKConfig):
        raise InvalidInputError(f"config must be an IKConfig, got {type(cfg).__name__}")
    pt, Rt = _parse_target(target)
    seed = np.array(robot.check_q(q_seed, "q_seed"), dtype=np.float64)
    prev = None if q_prev is None else np.array(robot.check_q(q_prev, "q_prev"), dtype=np.float64)
    prep = _prepared(robot, cfg)
    lo, hi = prep.lo, prep.hi
    q = np.minimum(np.maximum(seed, lo), hi)

    full = Rt is not None
    m = 6 if full else 3  # task dimension
    tol_p2 = cfg.tol_pos * cfg.tol_pos
    tol_r2 = cfg.tol_rot * cfg.tol_rot
    w = cfg.rot_weight
    w2 = w * w
    scale = np.array([1.0, 1.0, 1.0, w, w, w]) if full and w != 1.0 else None
    eta = cfg.continuity if prev is not None else 0.0
    lam_half = 0.5 * cfg.damping
    mu_min = cfg.damping_min
    maxit = cfg.max_iterations
    stall_n = cfg.stall_iterations
    wrap, anywrap = prep.wrap, prep.anywrap

    model, data = robot.model, robot.data
    fid = robot.ee_frame_id
    oMf = data.oMf
    cfj = pin.computeFrameJacobian
    log3 = pin.log3
    dot = np.dot
    npmin, npmax = np.minimum, np.maximum
    posv = _dposv

    e = np.empty(m)
    e_p = e[:3]
    e_r = e[3:]
    A = np.empty((m, m))
    A_diag = np.einsum("ii->i", A)  # writable view of the diagonal

    unreachable_pos = (
        math.isfinite(robot.reach)
        and float(np.linalg.norm(pt - robot.reach_center)) > robot.reach + cfg.tol_pos
    )
    max_restarts = 0 if unreachable_pos else cfg.max_restarts
    budget = math.inf if cfg.time_budget is None else cfg.time_budget
    rng = None

    iterations = 0
    best_E = math.inf
    best_q = q
    best_limited = False
    best_stalled = False
    attempts = 0

    while True:
        attempts += 1
        stall_best = math.inf
        stall_count = 0
        converged = stalled = False
        last_limited = -1  # iteration index of the last step blocked by a limit
        E = math.inf
        for it in range(maxit):
            iterations += 1
            J = cfj(model, data, q, fid, _LWA)
            M = oMf[fid]
            np.subtract(pt, M.translation, out=e_p)
            ep2 = dot(e_p, e_p)
            if full:
                e_r[:] = log3(dot(Rt, M.rotation.T))
                er2 = dot(e_r, e_r)
                if ep2 < tol_p2 and er2 < tol_r2:
                    converged = True
                    break
                E = ep2 + w2 * er2
            else:
                J = J[:3]
                if ep2 < tol_p2:
                    converged = True
                    break
                E = ep2
            if E < stall_best * 0.99:
                stall_best = E
                stall_count = 0
            else:
                stall_count += 1
                if stall_count >= stall_n:
                    stalled = True
                    break
            if scale is not None:
                J = J * scale[:, None]
                ew = e * scale
            else:
                ew = e
            # Adaptive damping: mu = lambda * E / 2 + mu_min.
            mu = lam_half * E + mu_min
            dot(J, J.T, out=A)
            A_diag += mu
            if eta:
                # Continuity term, in the damped null space of the task.
                z = (-eta / (mu + eta)) * (q - prev)
                qn = q + z + dot(J.T, posv(A, ew - dot(J, z))[1])
            else:
                qn = q + dot(J.T, posv(A, ew)[1])
            qc = npmin(npmax(qn, lo), hi)
            over = qc != qn
            if over.any():
                if anywrap:
                    wr = over & wrap
                    if wr.any():
                        qn[wr] = lo[wr] + np.mod(qn[wr] - lo[wr], _TWO_PI)
                        over &= ~wrap
                        qc = npmin(npmax(qn, lo), hi)
                if over.any():
                    # Active set: block the offending joints on their bound and
                    # re-solve the step for the others.
                    last_limited = it
                    dfix = np.where(over, qc - q, 0.0)
                    Jf = J.copy()
                    Jf[:, over] = 0.0
                    dot(Jf, Jf.T, out=A)
                    A_diag += mu
                    qn = q + dfix + dot(Jf.T, posv(A, ew - dot(J, dfix))[1])
                    if anywrap:
                        wr = wrap & ((qn > hi) | (qn < lo))
                        if wr.any():
                            qn[wr] = lo[wr] + np.mod(qn[wr] - lo[wr], _TWO_PI)
                    qc = npmin(npmax(qn, lo), hi)
            q = qc
        if converged:
            return _finish(
                robot, q, ep2, er2 if full else math.nan, seed, prev, prep, pt, Rt, cfg,
                iterations, attempts, t_start,
            )  # fmt: skip
        # The attempt failed: was it held by a limit during its last stall window?
        limited = last_limited >= 0 and it - last_limited <= stall_n
        if E < best_E:
            best_E, best_q, best_limited, best_stalled = E, q, limited, stalled
        if attempts > max_restarts or time.perf_counter() - t_start > budget:
            break
        if rng is None:
            rng = np.random.default_rng(cfg.seed)
        q = rng.uniform(prep.rlo, prep.rhi)

    if unreachable_pos or (best_stalled and not best_limited and attempts >= 3):
        reason = "unreachable"
    elif best_limited:
        reason = "joint_limit"
    else:
        reason = "not_converged"
    q_out = np.array(best_q)
    pe, re = _errors(robot, q_out, pt, Rt)
    return IKResult(
        q=q_out,
        success=False,
        pos_error=pe,
        rot_error=re,
        iterations=iterations,
        reason=reason,
        restarts=attempts - 1,
        runtime_s=time.perf_counter() - t_start,
    )


def _finish(
    robot: Robot,
    q: np.ndarray,
    ep2: float,
    er2: float,
    seed: np.ndarray,
    prev: np.ndarray | None,
    prep: _Prepared,
    pt: np.ndarray,
    Rt: np.ndarray | None,
    cfg: IKConfig,
    iterations: int,
    attempts: int,
    t_start: float,
) -> IKResult:
    """Successful exit: unwrap ≥2π-range joints toward the reference, report errors.

    ``ep2``/``er2`` are the squared errors at ``q`` (``er2`` NaN for position
    targets).
    """
    q = np.array(q)
    pe, re = math.sqrt(ep2), math.sqrt(er2)
    if prep.anywrap:
        ref = prev if prev is not None else seed
        qu = q.tolist()
        changed = False
        for j in prep.wrap_idx:
            qj = qu[j]
            k = round((ref[j] - qj) / _TWO_PI)
            if k:
                lo_j, hi_j = prep.lo_list[j], prep.hi_list[j]
                if math.isfinite(lo_j):
                    k = max(k, math.ceil((lo_j - qj) / _TWO_PI))
                if math.isfinite(hi_j):
                    k = min(k, math.floor((hi_j - qj) / _TWO_PI))
                if k:
                    qu[j] = qj + _TWO_PI * k
                    changed = True
        if changed:
            qa = np.array(qu)
            pu, ru = _errors(robot, qa, pt, Rt)
            # A 2π shift leaves the pose unchanged up to rounding; keep it
            # only if the tolerances still hold.
            if pu < cfg.tol_pos and (Rt is None or ru < cfg.tol_rot):
                q, pe, re = qa, pu, ru
    return IKResult(
        q=q,
        success=True,
        pos_error=pe,
        rot_error=re,
        iterations=iterations,
        reason="converged",
        restarts=attempts - 1,
        runtime_s=time.perf_counter() - t_start,
    )


def _dposv(A: np.ndarray, b: np.ndarray) -> tuple:
    """Solve the SPD system ``A x = b`` (LAPACK dposv); returns ``(_, x, info)``."""
    c, x, info = _lapack_dposv(A, b)
    if info != 0:  # not positive definite (non-finite input): least squares
        x = np.linalg.lstsq(A, b, rcond=None)[0]
    return c, x, info
