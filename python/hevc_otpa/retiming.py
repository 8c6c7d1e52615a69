"""Retiming: time-optimal path parameterisation under joint limits (paper §8, §14.5).

:func:`retime` turns a geometric joint path ``q(s)`` into a
:class:`~hevc_otpa.trajectory.Trajectory` with TOPP-RA (``toppra`` 0.6,
``seidel`` solver, ``ParametrizeConstAccel`` output) under

- joint velocity limits ``|q̇| ≤ v_max`` (URDF ``velocity`` × ``velocity_scale``),
- joint acceleration limits ``|q̈| ≤ a_max`` (see :func:`default_acceleration_limit`,
  × ``acceleration_scale``),
- joint torque limits ``|RNEA(q, q̇, q̈)| ≤ τ_max`` (URDF ``effort`` ×
  ``torque_scale``), Pinocchio's RNEA being the inverse dynamics,

and then **verifies the output independently**: RNEA torque and positions on
every sample, velocity and acceleration over the whole motion — on each piece
where the path's spline span and TOPP-RA's constant path acceleration are
fixed, ``q̈`` is a quadratic in ``s`` whose peak is computed exactly
(:func:`continuous_peaks`), so the bound holds between the samples as well.
TOPP-RA enforces the limits at its gridpoints only; between them (and at
switching points) its output overshoots. When a check fails the violated
per-joint limits handed to TOPP-RA are tightened by the measured overshoot
(aiming 0.1 % below; from the second tightening on, the grid is refined) and
the problem is solved again, up to ``max_tighten`` times. A trajectory is
returned only if every check is within ``tolerance`` (default 0) of every
limit; otherwise :class:`RetimingError` says which constraint failed.

**Jerk limits** (``jerk_limit=``, default the Panda's datasheet 7500 rad/s³,
:data:`DEFAULT_JERK_LIMITS`): TOPP-RA's output steps the path acceleration,
so joint accelerations jump. The jerk-limited timing is that output through
a moving average of length ``w`` (a box FIR filter,
:class:`~hevc_otpa.trajectory.SmoothedTimeScaling`), which turns each step
into a ramp: ``s⃛ = (s̈(t) − s̈(t−w)) / w``. ``w`` starts at the largest jump
of ``q′ s̈`` over the jerk limit and is lengthened by the measured excess;
if that stops helping (the path's own ``q⁽³⁾ṡ³ + 3q″ṡs̈`` dominate), the
velocity and acceleration limits handed to TOPP-RA are tightened instead.
Jerk, velocity and acceleration are then bounded over the whole motion
(:func:`smooth_peaks`: on each piece they are polynomials in ``t`` of
degree ≤ 8, bounded by their Bernstein coefficients — never below the peak)
and torque is checked on every sample, all under the same tightening loop.

:func:`trapezoidal_timing` is the simple reference: stop at each waypoint,
time-optimal trapezoidal (or triangular) velocity profile along each
straight joint-space segment under the same velocity/acceleration limits.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from .errors import InvalidInputError, RetimingError
from .trajectory import (
    SmoothedTimeScaling,
    TimeScaling,
    Trajectory,
    path_knots,
    path_third_derivative,
)

__all__ = [
    "DEFAULT_ACCELERATION_LIMITS",
    "DEFAULT_JERK_LIMITS",
    "GENERIC_ACCELERATION_FACTOR",
    "PolylinePath",
    "RetimeLimits",
    "chord_length_path",
    "continuous_peaks",
    "default_acceleration_limit",
    "default_jerk_limit",
    "limit_ratios",
    "resolve_jerk_limit",
    "resolve_limits",
    "retime",
    "smooth_peaks",
    "trapezoidal_timing",
]

#: Joint acceleration limits (rad/s²) for known robots, by ``Robot.name``.
#: Panda: Franka Emika's datasheet ("Panda: Robot and interface specifications",
#: joint-space acceleration limits ``q̈_max``).
DEFAULT_ACCELERATION_LIMITS: dict[str, tuple[float, ...]] = {
    "panda": (15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0),
    "panda_collision": (15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0),
}

#: Joint jerk limits (rad/s³) for known robots, by ``Robot.name``: the
#: controller refuses motions above them. Panda: Franka Emika's datasheet
#: ("Panda: Robot and interface specifications", joint-space jerk limits
#: ``q⃛_max`` = 7500 rad/s³ on every joint). Robots without an entry (UR5,
#: planar arms, custom URDFs) have no published jerk limit and are retimed
#: without one unless ``retime(..., jerk_limit=...)`` sets it.
DEFAULT_JERK_LIMITS: dict[str, tuple[float, ...]] = {
    "panda": (7500.0,) * 7,
    "panda_collision": (7500.0,) * 7,
    "panda_mbm": (7500.0,) * 7,
}

#: Robots without datasheet values (UR5, planar arms, custom URDFs) get
#: ``a_max = GENERIC_ACCELERATION_FACTOR × v_max`` rad/s² per joint: full
#: speed is reached from rest in 0.5 s (UR5: 6.3 rad/s², planar default 4 rad/s²).
GENERIC_ACCELERATION_FACTOR = 2.0

# Absolute slack (rad) of the position check: retiming cannot change the
# geometry, so a path that leaves the joint limits is rejected outright.
_POSITION_SLACK = 1e-6
# Largest grid the refinement may reach.
_MAX_GRIDPOINTS = 4000
# A tightened limit aims this factor below the nominal one (0.1 %), so that
# the re-solved trajectory lands inside rather than on the limit.
_AIM = 1.001

_log = logging.getLogger(__name__)


# --------------------------------------------------------------------------
# Limits
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class RetimeLimits:
    """Per-joint limits used for timing and verification.

    Attributes
    ----------
    velocity : (nq,) float64
        ``v_max``, rad/s (already × ``velocity_scale``).
    acceleration : (nq,) float64
        ``a_max``, rad/s² (already × ``acceleration_scale``).
    torque : (nq,) float64 or None
        ``τ_max``, N·m (already × ``torque_scale``); None = not enforced.
    """

    velocity: np.ndarray
    acceleration: np.ndarray
    torque: np.ndarray | None

    def as_dict(self) -> dict:
        return {
            "velocity": self.velocity.tolist(),
            "acceleration": self.acceleration.tolist(),
            "torque": None if self.torque is None else self.torque.tolist(),
        }


def _positive_scalar(x: Any, name: str) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name} must be a positive number, got {x!r}") from exc
    if not math.isfinite(v) or v <= 0:
        raise InvalidInputError(f"{name} must be a positive finite number, got {x!r}")
    return v


def _per_joint(x: Any, nq: int, name: str) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name} must be a number or a ({nq},) array") from exc
    if a.ndim == 0:
        a = np.full(nq, float(a))
    if a.shape != (nq,):
        raise InvalidInputError(f"{name} must be a scalar or have shape ({nq},), got {a.shape}")
    if not np.all(np.isfinite(a)) or np.any(a <= 0):
        raise InvalidInputError(f"{name} must be positive and finite, got {a.tolist()}")
    return a


def default_acceleration_limit(robot: Any) -> np.ndarray:
    """Default joint acceleration limits (rad/s²) of ``robot``.

    :data:`DEFAULT_ACCELERATION_LIMITS` for known robots (the Panda's
    datasheet values ``[15, 7.5, 10, 12.5, 15, 20, 20]``), otherwise
    :data:`GENERIC_ACCELERATION_FACTOR` × the URDF velocity limits.
    """
    known = DEFAULT_ACCELERATION_LIMITS.get(str(getattr(robot, "name", "")))
    if known is not None and len(known) == robot.nq:
        return np.array(known, dtype=np.float64)
    return GENERIC_ACCELERATION_FACTOR * np.asarray(robot.velocity_limit, dtype=np.float64)


def default_jerk_limit(robot: Any) -> np.ndarray | None:
    """Default joint jerk limits (rad/s³) of ``robot``, or None (no limit).

    :data:`DEFAULT_JERK_LIMITS` for known robots (the Panda's datasheet:
    7500 rad/s³ on every joint); None for every other robot.
    """
    known = DEFAULT_JERK_LIMITS.get(str(getattr(robot, "name", "")))
    if known is not None and len(known) == robot.nq:
        return np.array(known, dtype=np.float64)
    return None


def resolve_jerk_limit(robot: Any, jerk_limit: Any = "auto") -> np.ndarray | None:
    """The (nq,) jerk limits (rad/s³) :func:`retime` enforces, or None (off).

    ``"auto"`` (the default): :func:`default_jerk_limit`; ``None`` or
    ``False``: off; ``True``: the robot's default (an error when it has
    none); a positive scalar or (nq,) array-like: those limits.

    Raises
    ------
    InvalidInputError
        A limit that is not positive and finite, a wrong shape, or ``True``
        for a robot without a default.
    """
    if isinstance(jerk_limit, str):
        if jerk_limit != "auto":
            raise InvalidInputError(
                f"jerk_limit must be 'auto', None/False, True, a number or a "
                f"({robot.nq},) array, got {jerk_limit!r}"
            )
        return default_jerk_limit(robot)
    if jerk_limit is None or jerk_limit is False:
        return None
    if jerk_limit is True:
        j = default_jerk_limit(robot)
        if j is None:
            raise InvalidInputError(
                f"robot {getattr(robot, 'name', '?')!r} has no default jerk limit "
                f"(DEFAULT_JERK_LIMITS); pass jerk_limit= in rad/s^3"
            )
        return j
    return _per_joint(jerk_limit, robot.nq, "jerk_limit")


def resolve_limits(
    robot: Any,
    *,
    velocity_scale: float = 1.0,
    acceleration_limit: Any = None,
    acceleration_scale: float = 1.0,
    torque_scale: float = 1.0,
    torque: bool = True,
    velocity_limit: Any = None,
    torque_limit: Any = None,
) -> RetimeLimits:
    """The :class:`RetimeLimits` of ``robot`` with overrides and scale factors applied.

    ``velocity_limit`` / ``acceleration_limit`` / ``torque_limit`` (scalar
    or (nq,)) replace the URDF velocity, default acceleration and URDF
    effort limits before scaling.

    Raises
    ------
    InvalidInputError
        A scale is not positive and finite, or a limit is not positive and
        finite (e.g. a URDF without velocity/effort limits and no override).
    """
    nq = robot.nq
    vs = _positive_scalar(velocity_scale, "velocity_scale")
    as_ = _positive_scalar(acceleration_scale, "acceleration_scale")
    ts = _positive_scalar(torque_scale, "torque_scale")
    v = _per_joint(
        robot.velocity_limit if velocity_limit is None else velocity_limit,
        nq,
        "velocity_limit" if velocity_limit is not None else "robot.velocity_limit",
    )
    a = _per_joint(
        default_acceleration_limit(robot) if acceleration_limit is None else acceleration_limit,
        nq,
        "acceleration_limit",
    )
    tau = None
    if torque:
        tau = _per_joint(
            robot.effort_limit if torque_limit is None else torque_limit,
            nq,
            "torque_limit" if torque_limit is not None else "robot.effort_limit",
        )
        tau = tau * ts
    return RetimeLimits(velocity=v * vs, acceleration=a * as_, torque=tau)


# --------------------------------------------------------------------------
# Paths
# --------------------------------------------------------------------------


def _waypoints(waypoints: Any, nq: int, name: str = "path") -> np.ndarray:
    try:
        w = np.asarray(waypoints, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(
            f"{name} must be a toppra AbstractGeometricPath or an (N, {nq}) array, "
            f"got {type(waypoints).__name__}"
        ) from exc
    if w.ndim != 2 or w.shape[1] != nq:
        raise InvalidInputError(
            f"{name} must have shape (N, {nq}) (nq of the robot), got {w.shape}"
        )
    if w.shape[0] < 2:
        raise InvalidInputError(f"{name} needs at least 2 waypoints, got {w.shape[0]}")
    if not np.isfinite(w).all():
        bad = int(np.argmax(~np.isfinite(w).all(axis=1)))
        raise InvalidInputError(f"{name} must be finite; waypoint {bad} is {w[bad].tolist()}")
    return w


def chord_length_path(waypoints: Any) -> Any:
    """A ``toppra.SplineInterpolator`` through ``waypoints`` over normalised chord length.

    ``ss_waypoints[i]`` is the joint-space polyline length up to waypoint
    ``i`` divided by the total (so ``s ∈ [0, 1]``); the spline uses
    ``not-a-knot`` end conditions (a straight line for two waypoints).

    The spline passes through the waypoints but bulges between them: it
    does **not** certify clearance (nor joint limits) between waypoints —
    use the smoothing stage's certified path for that.

    Parameters
    ----------
    waypoints : (N, nq) array-like, N >= 2, no two consecutive equal.
    """
    import toppra as ta

    w = np.asarray(waypoints, dtype=np.float64)
    seg = np.linalg.norm(np.diff(w, axis=0), axis=1)
    if np.any(seg <= 0):
        i = int(np.argmax(seg <= 0))
        raise InvalidInputError(
            f"path waypoints {i} and {i + 1} coincide; remove repeated waypoints"
        )
    ss = np.concatenate(([0.0], np.cumsum(seg))) / seg.sum()
    ss[-1] = 1.0
    return ta.SplineInterpolator(ss, w)


def _abstract_path_class() -> Any:
    from toppra.interpolator import AbstractGeometricPath

    return AbstractGeometricPath


class PolylinePath(_abstract_path_class()):  # type: ignore[misc]
    """The joint-space polyline through waypoints, as a toppra geometric path.

    ``s ∈ [0, W-1]``; segment ``i`` is ``s ∈ [i, i+1]`` with
    ``q(s) = w_i + (s - i)(w_{i+1} - w_i)``. ``ss_waypoints = [0, 1, …, W-1]``.

    Parameters
    ----------
    waypoints : (W, nq) array-like, W >= 2.
    """

    def __init__(self, waypoints: Any):
        w = np.asarray(waypoints, dtype=np.float64)
        if w.ndim != 2 or w.shape[0] < 2:
            raise InvalidInputError(f"waypoints must be (W >= 2, nq), got {w.shape}")
        self._w = w
        self._dw = np.diff(w, axis=0)
        self.ss_waypoints = np.arange(w.shape[0], dtype=np.float64)

    def __call__(self, path_positions: Any, order: int = 0) -> np.ndarray:
        s = np.asarray(path_positions, dtype=np.float64)
        flat = s.reshape(-1)
        i = np.clip(np.floor(flat).astype(np.int64), 0, self._dw.shape[0] - 1)
        if order == 0:
            out = self._w[i] + (flat - i)[:, None] * self._dw[i]
        elif order == 1:
            out = self._dw[i].copy()
        elif order >= 2:
            out = np.zeros((flat.size, self.dof))
        else:
            raise InvalidInputError(f"order must be >= 0, got {order}")
        return out[0] if s.ndim == 0 else out.reshape(*s.shape, self.dof)

    @property
    def dof(self) -> int:
        return int(self._w.shape[1])

    @property
    def path_interval(self) -> np.ndarray:
        return np.array([0.0, float(self._w.shape[0] - 1)])

    @property
    def waypoints(self) -> tuple[np.ndarray, np.ndarray]:
        return self.ss_waypoints, self._w


# --------------------------------------------------------------------------
# Verification
# --------------------------------------------------------------------------


def _rnea_loop(model: Any, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    """RNEA sample by sample (``pin.rnea`` in a Python loop): the reference."""
    data = model.createData()
    rnea = pin.rnea
    return np.array([rnea(model, data, q[k], qd[k], qdd[k]) for k in range(q.shape[0])]).reshape(
        q.shape
    )


class _Rnea:
    """Pinocchio's RNEA on a batch of samples: ``pin.rneaInParallel`` on one
    thread (the same C++ ``rnea`` per column, so the same torques as
    :func:`_rnea_loop` bit for bit, without a Python call per sample).

    Note: pinocchio sets OpenMP's default thread count to the ``num_threads``
    it is given (1) for the rest of the process. Falls back to the loop when
    the binding is missing (pinocchio built without OpenMP)."""

    def __init__(self, model: Any):
        self.model = model
        fn = getattr(pin, "rneaInParallel", None)
        self._fn = fn
        self._pool = None if fn is None else pin.ModelPool(model, 1)

    def __call__(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=np.float64)
        n = q.shape[0]
        if self._fn is None or n == 0:
            return _rnea_loop(self.model, q, qd, qdd)
        out = self._fn(1, self._pool, q.T, np.asarray(qd, float).T, np.asarray(qdd, float).T)
        return np.asarray(out).reshape(-1, n).T.reshape(n, -1)


def _rnea_series(
    model: Any, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, rnea: _Rnea | None = None
) -> np.ndarray:
    """``RNEA(q[k], qd[k], qdd[k])`` for every sample k, (N, nv)."""
    return (rnea or _Rnea(model))(q, qd, qdd).reshape(q.shape)


def limit_ratios(
    qd: np.ndarray, qdd: np.ndarray, tau: np.ndarray | None, limits: RetimeLimits
) -> dict[str, np.ndarray]:
    """Per-joint peak ``|x| / limit`` over the samples for each limited quantity.

    Returns ``{"velocity": (nq,), "acceleration": (nq,)[, "torque": (nq,)]}``.
    """
    out = {
        "velocity": np.abs(qd).max(axis=0) / limits.velocity,
        "acceleration": np.abs(qdd).max(axis=0) / limits.acceleration,
    }
    if tau is not None and limits.torque is not None:
        out["torque"] = np.abs(tau).max(axis=0) / limits.torque
    return out


def _knots(path: Any) -> np.ndarray | None:
    """The s values between which ``path`` is one polynomial (spans, waypoints)."""
    return path_knots(path)


class _SpanTaylor:
    """``q'``, ``q''``, ``q⁽³⁾`` of a path that is a cubic between its
    :func:`path_knots` (every path class of this package, toppra's splines),
    from each span's Taylor expansion about its midpoint (``path(·, 1)``,
    ``path(·, 2)`` and :func:`path_third_derivative` there, computed once):
    equal to the path's own evaluation up to rounding, at a fraction of the
    cost for many points. At a knot, the right-hand span."""

    def __init__(self, path: Any, knots: np.ndarray):
        s0, s1 = (float(x) for x in path.path_interval)
        k = np.unique(np.clip(np.concatenate(([s0], knots, [s1])), s0, s1))
        self.s0, self.s1 = s0, s1
        self.knots = k
        self.mid = 0.5 * (k[:-1] + k[1:])
        m = self.mid.size
        self.d1 = np.asarray(path(self.mid, 1), dtype=np.float64).reshape(m, -1)
        self.d2 = np.asarray(path(self.mid, 2), dtype=np.float64).reshape(m, -1)
        self.d3 = path_third_derivative(path, self.mid)

    @classmethod
    def of(cls, path: Any) -> _SpanTaylor | None:
        knots = path_knots(path)
        return None if knots is None else cls(path, knots)

    def third(self, s: np.ndarray) -> np.ndarray:
        """``q⁽³⁾(s)``, as :func:`path_third_derivative` computes it (same values)."""
        flat = np.asarray(s, dtype=np.float64).reshape(-1)
        i = np.searchsorted(self.knots, flat, side="right") - 1
        np.clip(i, 0, self.mid.size - 1, out=i)
        return self.d3[i]

    def __call__(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        flat = np.asarray(s, dtype=np.float64).reshape(-1)
        i = np.searchsorted(self.knots, flat, side="right") - 1
        np.clip(i, 0, self.mid.size - 1, out=i)
        ds = (flat - self.mid[i])[:, None]
        d3 = self.d3[i]
        d2 = self.d2[i] + ds * d3
        d1 = self.d1[i] + ds * (self.d2[i] + 0.5 * ds * d3)
        return d1, d2, d3


def _quadratic_peak(f: np.ndarray) -> np.ndarray:
    """max |f| over [-1, 1] of the quadratics with values ``f[0], f[1], f[2]``
    at -1, 0, 1 (arrays of any matching shape)."""
    fa, fm, fb = f
    c1 = 0.5 * (fb - fa)
    c2 = 0.5 * (fa + fb) - fm
    peak = np.maximum(np.abs(fa), np.abs(fb))
    with np.errstate(divide="ignore", invalid="ignore"):
        x = -c1 / (2.0 * c2)
        inside = (c2 != 0) & (np.abs(x) < 1.0)
        vertex = np.abs(fm - c1 * c1 / (4.0 * c2))
    return np.where(inside, np.maximum(peak, vertex), peak)


def continuous_peaks(
    path: Any, scaling: TimeScaling, sample_s: np.ndarray, *, _table: _SpanTaylor | None = None
) -> tuple[np.ndarray, np.ndarray] | None:
    """Per-joint peaks of ``|q̇|`` and ``|q̈|`` over the whole motion, between
    the samples too (rad/s, rad/s²), or None for a path of unknown structure.

    Every path class of this package is a polynomial of degree ≤ 3 in ``s``
    between its knots (``breakpoints`` or ``ss_waypoints``). On a piece where
    the span and TOPP-RA's constant path acceleration ``u`` are fixed,
    ``q̈(s) = q''(s)(ṡ_a² + 2u(s − s_a)) + q'(s)·u`` is a quadratic in ``s``, so
    its peak is exact (up to rounding) from three evaluations. ``|q̇|`` is
    bounded by its larger end value plus ``h²/8 · max|q⃛|`` on pieces no
    longer than one sample interval ``h`` (``sample_s`` are the samples' path
    parameters; ``q⃛ = dq̈/ds · ṡ``), within ~1e-4 relative of the true peak.
    """
    if isinstance(scaling, SmoothedTimeScaling):  # a jerk-limited timing
        pk = smooth_peaks(path, scaling, scaling.time_at(sample_s), _table=_table)
        return None if pk is None else (pk[0], pk[1])
    table = _SpanTaylor.of(path) if _table is None else _table
    if table is None:
        return None
    knots = table.knots
    gp = scaling.gridpoints
    inner = knots[(knots > gp[0]) & (knots < gp[-1])]
    cuts = np.unique(np.concatenate([gp, inner, np.clip(sample_s, gp[0], gp[-1])]))
    sa, sb = cuts[:-1], cuts[1:]
    sm = 0.5 * (sa + sb)
    sb_in = np.nextafter(sb, sa)  # the end of this piece, not the next span's start
    idx = np.clip(np.searchsorted(gp, sm, side="right") - 1, 0, gp.size - 2)
    u, v0, s0 = scaling.accelerations[idx], scaling.velocities[idx], gp[idx]
    n = sa.size
    pts = np.concatenate([sa, sm, sb_in])
    d1, d2, _ = table(pts)
    d1, d2 = d1.reshape(3, n, -1), d2.reshape(3, n, -1)
    sd2 = np.maximum(v0 * v0 + 2.0 * u * (pts.reshape(3, n) - s0), 0.0)
    acc = d2 * sd2[..., None] + d1 * u[None, :, None]
    # |q̇| ≤ max(|q̇_a|, |q̇_b|) + h²/8 · max|q⃛| (q̇ is C² on the piece), with
    # q⃛ = dq̈/ds · ṡ and dq̈/ds the derivative of the quadratic.
    sd = np.sqrt(sd2)
    vel_ends = np.maximum(np.abs(d1[0] * sd[0][:, None]), np.abs(d1[2] * sd[2][:, None]))
    half = 0.5 * (sb - sa)
    c1 = 0.5 * (acc[2] - acc[0])
    c2 = 0.5 * (acc[0] + acc[2]) - acc[1]
    with np.errstate(divide="ignore", invalid="ignore"):
        jerk = (np.abs(c1) + 2.0 * np.abs(c2)) / half[:, None] * np.maximum(sd[0], sd[2])[:, None]
        h = np.where(sd[0] + sd[2] > 0, 2.0 * (sb - sa) / (sd[0] + sd[2]), 0.0)
    vel = vel_ends + np.nan_to_num(h[:, None] ** 2 / 8.0 * jerk)
    return vel.max(axis=0), _quadratic_peak(acc).max(axis=0)


# Degree of q̇ (the highest of q̇, q̈, q⃛) in t on a piece of a SmoothedTimeScaling:
# q'(s) is quadratic in s, s_f cubic in t, ṡ_f quadratic → 2·3 + 2 = 8.
_PIECE_DEGREE = 8
# Bernstein subintervals per piece: the bound exceeds the peak by O((h/m)²)
# (at 1 kHz pieces, m = 1 is within ~1e-5 relative of the dense peak).
_BERNSTEIN_SPLIT = 1
_BERNSTEIN: dict[str, np.ndarray] = {}


def _bernstein_matrix() -> tuple[np.ndarray, np.ndarray]:
    """(nodes, M): Chebyshev nodes x_k on [-1, 1] and the matrix taking the
    values of a degree-8 polynomial at them to its Bernstein coefficients on
    :data:`_BERNSTEIN_SPLIT` equal subintervals of [-1, 1] (stacked)."""
    if "M" not in _BERNSTEIN:
        d = _PIECE_DEGREE
        k = np.arange(d + 1)
        x = np.cos((2 * k + 1) * np.pi / (2 * (d + 1)))
        vinv = np.linalg.inv(np.vander(x, d + 1, increasing=True))  # values -> power coeffs
        comb = np.array([[math.comb(i, n) for n in range(d + 1)] for i in range(d + 1)], float)
        to_bern = np.array(
            [[math.comb(r, n) / math.comb(d, n) if n <= r else 0.0 for n in range(d + 1)]
             for r in range(d + 1)]
        )  # fmt: skip
        blocks = []
        m = _BERNSTEIN_SPLIT
        for j in range(m):
            a, w = -1.0 + 2.0 * j / m, 2.0 / m
            # power coefficients in y ∈ [0, 1] of p(a + w y): c'_n = Σ_i c_i C(i, n) a^(i-n) w^n
            P = np.zeros((d + 1, d + 1))
            for i in range(d + 1):
                for n in range(i + 1):
                    P[n, i] = comb[i, n] * a ** (i - n) * w**n
            blocks.append(to_bern @ P @ vinv)
        _BERNSTEIN["x"], _BERNSTEIN["M"] = x, np.vstack(blocks)
    return _BERNSTEIN["x"], _BERNSTEIN["M"]


def smooth_peaks(
    path: Any,
    scaling: SmoothedTimeScaling,
    times: np.ndarray | None = None,
    *,
    _table: _SpanTaylor | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Per-joint upper bounds of ``|q̇|``, ``|q̈|``, ``|q⃛|`` over the whole
    motion of a jerk-limited timing, between the samples too (rad/s, rad/s²,
    rad/s³), or None for a path of unknown structure.

    The motion is cut into pieces at the ``times`` (the samples), the
    scaling's :attr:`~SmoothedTimeScaling.knots` and the times the path
    parameter crosses a path knot. On a piece, ``s_f(t)`` is a cubic and
    ``q(s)`` a cubic, so ``q̇``, ``q̈`` and ``q⃛ = q⁽³⁾ṡ³ + 3q''ṡs̈ + q's⃛`` are
    polynomials in ``t`` of degree ≤ 8; each is interpolated exactly from its
    values at 9 Chebyshev nodes and bounded by the largest absolute
    Bernstein coefficient (the convex-hull property: never below the true
    peak, up to rounding; above it by at most ~h²/8·|p''| for a piece of
    length h — under 1e-4 relative at 1 kHz in the tests).
    """
    table = _SpanTaylor.of(path) if _table is None else _table
    if table is None:
        return None
    D = scaling.duration
    inner = table.knots[1:-1]  # the path knots strictly inside the interval
    cuts = [scaling.knots, scaling.time_at(inner), [0.0, D]]
    if times is not None:
        cuts.append(np.asarray(times, dtype=np.float64).reshape(-1))
    c = np.unique(np.clip(np.concatenate(cuts), 0.0, D))
    c = c[np.concatenate(([True], np.diff(c) > 1e-12 * max(D, 1.0)))]
    c[-1] = D
    ta, tb = c[:-1], c[1:]
    x, M = _bernstein_matrix()
    n, k = ta.size, x.size
    tm, hw = 0.5 * (ta + tb), 0.5 * (tb - ta)
    # Each piece lies in one cubic of the scaling and one span of the path
    # (both are cut points): evaluate them per piece, at its 9 nodes (k, n).
    mid, sm, sdm, sddm, s3m = scaling._pieces()
    ip = np.clip(np.searchsorted(scaling.knots, tm, side="right") - 1, 0, mid.size - 1)
    dt = (tm - mid[ip])[None, :] + hw[None, :] * x[:, None]
    j3, a2, v1 = s3m[ip], sddm[ip], sdm[ip]
    sdd = a2 + dt * j3
    sd = np.maximum(v1 + dt * (a2 + 0.5 * dt * j3), 0.0)
    s = np.clip(sm[ip] + dt * (v1 + dt * (0.5 * a2 + dt * (j3 / 6.0))), table.s0, table.s1)
    sm_ = s[k // 2]  # the middle node (x = 0 for odd k)
    ispan = np.searchsorted(table.knots, sm_, side="right") - 1
    np.clip(ispan, 0, table.mid.size - 1, out=ispan)
    ds = (s - table.mid[ispan][None, :])[..., None]  # (k, n, 1)
    D3 = table.d3[ispan][None]  # (1, n, nq)
    D2 = table.d2[ispan][None]
    d2 = D2 + ds * D3
    d1 = table.d1[ispan][None] + ds * (D2 + 0.5 * ds * D3)
    sd_, sdd_, s3_ = sd[..., None], sdd[..., None], j3[None, :, None]
    V = np.empty((3, k, n, d1.shape[-1]))
    np.multiply(d1, sd_, out=V[0])  # q̇
    V[1] = d2 * (sd_ * sd_) + d1 * sdd_  # q̈
    V[2] = D3 * (sd_ * sd_ * sd_) + 3.0 * d2 * (sd_ * sdd_) + d1 * s3_  # q⃛
    # Bernstein coefficients of every piece, joint and quantity: (splits·9, 3, n·nq).
    # einsum's own loop, not BLAS: OpenBLAS hands this 9-row product to its
    # threads at some sizes (15 ms instead of 1 ms on a loaded 2-core machine)
    bc = np.einsum("ij,qjm->iqm", M, V.reshape(3, k, -1))
    peak = np.maximum(bc.max(axis=0), -bc.min(axis=0))  # (3, n·nq)
    out = peak.reshape(3, n, -1).max(axis=1)
    return out[0], out[1], out[2]


def _window_estimate(path: Any, base: TimeScaling, jerk: np.ndarray) -> float:
    """First guess of the filter length (s): the largest jump of ``q' s̈``
    of the constant-acceleration scaling (at rest: its first and last
    accelerations) over what the jerk limit leaves of it next to the path's
    own terms ``|3q''ṡs̈| + |q⁽³⁾ṡ³|`` there (the jump's larger side; at
    most half the limit is set aside for them), so that the first window
    tried usually holds."""
    g = base.gridpoints
    du = np.diff(np.concatenate(([0.0], base.accelerations, [0.0])))  # at each gridpoint
    ua = np.abs(np.concatenate(([0.0], base.accelerations)))
    ub = np.abs(np.concatenate((base.accelerations, [0.0])))
    n = du.size
    d1 = np.asarray(path(g, 1), dtype=np.float64).reshape(n, -1)
    d2 = np.asarray(path(g, 2), dtype=np.float64).reshape(n, -1)
    d3 = path_third_derivative(path, g)
    v = base.velocities[:, None]
    own = 3.0 * np.abs(d2) * v * np.maximum(ua, ub)[:, None] + np.abs(d3) * v**3
    # at most twice the bare estimate (the terms may not add up at the jump)
    room = np.maximum(jerk[None, :] - own, 0.5 * jerk[None, :])
    w = float(np.max(np.abs(d1 * du[:, None]) / room))
    # aim just below the limit: the estimate is usually the exact need
    return max(w * _AIM, 1e-4)


# Rounds of lengthening the filter window before the limits are tightened instead.
_WINDOW_ROUNDS = 12
# The peaks of a jerk-limited timing are bounded on pieces of (at most) this
# many sample intervals (4 ms at 1 kHz: bounds within ~1e-4 of the peaks).
_PIECE_SAMPLES = 4


def _fit_window(
    path: Any,
    base: TimeScaling,
    jerk: np.ndarray,
    tol: float,
    rate: float,
    table: _SpanTaylor | None = None,
) -> tuple[SmoothedTimeScaling, np.ndarray, tuple | None]:
    """The shortest filter (found by lengthening from :func:`_window_estimate`
    by the measured jerk excess) whose :func:`smooth_peaks` jerk bound is
    within ``jerk`` — or, when lengthening stops helping (the path's own
    ``q⁽³⁾ṡ³ + 3q''ṡs̈`` terms dominate), the last one tried.

    Returns the scaling, its 1/rate sample times and its peaks."""
    if table is None:
        table = _SpanTaylor.of(path)
    w = _window_estimate(path, base, jerk)
    prev = math.inf
    for _ in range(_WINDOW_ROUNDS):
        sc = SmoothedTimeScaling(base, w)
        t = _sample_times(sc.duration, rate)
        pk = None if table is None else smooth_peaks(path, sc, t[::_PIECE_SAMPLES], _table=table)
        if pk is not None:
            jpk = pk[2]
        else:  # unknown path structure: the samples decide
            s, sd, sdd, s3 = sc.derivatives(t)
            jpk = np.abs(_sample_jerk(path, s, sd, sdd, s3)).max(axis=0)
        r = float(np.max(jpk / jerk))
        if r <= 1.0 + tol or r >= prev * (1.0 - 1e-4):  # within, or no longer helping
            return sc, t, pk
        prev = r
        w *= r * _AIM
    return sc, t, pk


def _window_at(
    path: Any, base: TimeScaling, window: float, rate: float, table: Any
) -> tuple[SmoothedTimeScaling, np.ndarray, tuple | None]:
    """:func:`_fit_window`'s output for a given filter ``window`` (s)."""
    sc = SmoothedTimeScaling(base, window)
    t = _sample_times(sc.duration, rate)
    pk = None if table is None else smooth_peaks(path, sc, t[::_PIECE_SAMPLES], _table=table)
    return sc, t, pk


def _dilation(violated: dict[str, np.ndarray]) -> float:
    """The uniform slow-down ``k`` that brings every measured excess back
    within its limit: velocity ∝ 1/k, acceleration and the dynamic part of the
    torque ∝ 1/k², jerk ∝ 1/k³ (gravity does not scale: the check decides)."""
    power = {"velocity": 1.0, "acceleration": 2.0, "torque": 2.0, "jerk": 3.0}
    k = max(float(r.max()) ** (1.0 / power[kind]) for kind, r in violated.items())
    return k * _AIM


def _sample_jerk(
    path: Any, s: np.ndarray, sd: np.ndarray, sdd: np.ndarray, sddd: np.ndarray
) -> np.ndarray:
    """``q⃛ = q⁽³⁾ṡ³ + 3q''ṡs̈ + q's⃛`` at path parameters ``s`` (rad/s³)."""
    n = s.size
    d1 = np.asarray(path(s, 1), dtype=np.float64).reshape(n, -1)
    d2 = np.asarray(path(s, 2), dtype=np.float64).reshape(n, -1)
    d3 = path_third_derivative(path, s)
    return d3 * (sd**3)[:, None] + 3.0 * d2 * (sd * sdd)[:, None] + d1 * sddd[:, None]


def _energy(t: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> float:
    """``∫ |τᵀ q̇| dt`` (J) by the trapezoid rule."""
    if t.size < 2:
        return 0.0
    p = np.abs(np.einsum("ij,ij->i", tau, qd))
    return float(np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(t)))


def _sample_times(duration: float, rate: float) -> np.ndarray:
    n = max(1, int(math.ceil(duration * rate - 1e-9)))
    return np.linspace(0.0, duration, n + 1)


def _ratio_metrics(ratios: dict[str, np.ndarray]) -> dict:
    m: dict[str, Any] = {}
    for k in ("velocity", "acceleration", "torque", "jerk"):
        if k in ratios:
            m[f"peak_{k}_ratio"] = ratios[k].tolist()
            m[f"peak_{k}_ratio_max"] = float(ratios[k].max())
        else:
            m[f"peak_{k}_ratio"] = None
            m[f"peak_{k}_ratio_max"] = None
    return m


# --------------------------------------------------------------------------
# TOPP-RA
# --------------------------------------------------------------------------


def _make_gridpoints(path: Any, gridpoints: Any) -> np.ndarray:
    s0, s1 = (float(x) for x in path.path_interval)
    ssw = getattr(path, "ss_waypoints", None)
    if gridpoints is None:
        bp = getattr(path, "breakpoints", None)
        if bp is not None:
            # a spline: its second derivative changes at the breakpoints only
            n = int(min(max(100, 8 * (len(bp) - 1)), 1000))
            extras = (bp,)
        else:
            n_seg = 0 if ssw is None else max(len(ssw) - 1, 0)
            n = int(min(max(100, 10 * n_seg), 1000))
            extras = (ssw,)
        gp = np.linspace(s0, s1, n + 1)
        # Put the waypoints or spline breakpoints on the grid: the path's
        # second derivative changes there.
        for extra in extras:
            if extra is not None:
                e = np.asarray(extra, dtype=np.float64).reshape(-1)
                gp = np.union1d(gp, np.clip(e[np.isfinite(e)], s0, s1))
        return _dedupe(gp, s1 - s0)
    if isinstance(gridpoints, (int, np.integer)):
        if gridpoints < 2:
            raise InvalidInputError(f"gridpoints must be >= 2, got {gridpoints}")
        return np.linspace(s0, s1, int(gridpoints))
    gp = np.asarray(gridpoints, dtype=np.float64).reshape(-1)
    if gp.size < 2 or not np.isfinite(gp).all() or np.any(np.diff(gp) <= 0):
        raise InvalidInputError("gridpoints must be a strictly increasing finite array, size >= 2")
    if abs(gp[0] - s0) > 1e-12 or abs(gp[-1] - s1) > 1e-12:
        raise InvalidInputError(
            f"gridpoints must start at {s0} and end at {s1} (the path interval), "
            f"got {gp[0]} .. {gp[-1]}"
        )
    gp[0], gp[-1] = s0, s1
    return gp


def _dedupe(gp: np.ndarray, span: float) -> np.ndarray:
    keep = np.concatenate(([True], np.diff(gp) > 1e-9 * span))
    out = gp[keep]
    out[-1] = gp[-1]
    return out


def _refine(gp: np.ndarray) -> np.ndarray:
    return np.sort(np.concatenate((gp, 0.5 * (gp[1:] + gp[:-1]))))


def _toppra_solve(
    path: Any,
    gp: np.ndarray,
    vel: np.ndarray,
    acc: np.ndarray,
    tau: np.ndarray | None,
    model: Any,
) -> tuple[np.ndarray | None, Any]:
    """Run TOPP-RA; return (path velocities at the gridpoints or None, instance)."""
    import toppra.algorithm as talgo
    import toppra.constraint as tc

    interp = tc.DiscretizationType.Interpolation
    constraints = [
        tc.JointVelocityConstraint(vel),
        tc.JointAccelerationConstraint(np.column_stack((-acc, acc)), discretization_scheme=interp),
    ]
    if tau is not None:
        data = model.createData()
        rnea = pin.rnea

        def inv_dyn(q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
            return rnea(model, data, q, v, a)

        constraints.append(
            tc.JointTorqueConstraint(
                inv_dyn,
                np.column_stack((-tau, tau)),
                np.zeros(tau.size),
                discretization_scheme=interp,
            )
        )
    inst = talgo.TOPPRA(
        constraints,
        path,
        gridpoints=gp,
        solver_wrapper="seidel",
        parametrizer="ParametrizeConstAccel",
    )
    toppra_log = logging.getLogger("toppra")
    level = toppra_log.level
    toppra_log.setLevel(logging.ERROR)  # failures are reported as exceptions below
    try:
        _, sd, _ = inst.compute_parameterization(0.0, 0.0)
    finally:
        toppra_log.setLevel(level)
    if sd is None or not np.all(np.isfinite(sd)):
        return None, inst
    return np.maximum(np.asarray(sd, dtype=np.float64), 0.0), inst


def _fixed_constraint_class() -> Any:
    from toppra.constraint.linear_constraint import LinearConstraint

    class _Fixed(LinearConstraint):
        """A canonical linear constraint with precomputed coefficients."""

        def __init__(self, params: tuple, dof: int, identical: bool):
            super().__init__()
            self._params = params
            self.dof = dof
            self.identical = identical

        def compute_constraint_params(self, path: Any, gridpoints: Any, *a: Any, **k: Any) -> tuple:
            return self._params

    return _Fixed


class _Toppra:
    """TOPP-RA on a fixed grid, as :func:`_toppra_solve` computes it, faster.

    The same problem (toppra's velocity, interpolated acceleration and
    interpolated torque constraints, zero friction), the same ``seidel``
    solver wrapper and the same reachability passes (toppra's
    ``compute_controllable_sets`` and greedy forward pass, with its
    safeguards) — so the same path velocities — but the path and its
    inverse dynamics are evaluated once per grid for all tightening rounds
    (``c = RNEA(q, 0, 0)``, ``a = RNEA(q, 0, q') − c``,
    ``b = RNEA(q, q', q'') − c``, batched), the constraint objects are built
    without toppra's per-joint string formatting, and the passes call the
    solver wrapper directly. Returns None where toppra would fail; the
    caller then runs :func:`_toppra_solve` for toppra's own diagnostics.
    """

    def __init__(self, path: Any, gp: np.ndarray, rnea: _Rnea | None):
        from toppra.constraint.linear_constraint import canlinear_colloc_to_interpolate

        self._interp = canlinear_colloc_to_interpolate
        self.path, self.gp = path, gp
        n = gp.size
        p = np.asarray(path(gp, 0), dtype=np.float64).reshape(n, -1)
        ps = np.asarray(path(gp, 1), dtype=np.float64).reshape(n, -1)
        pss = np.asarray(path(gp, 2), dtype=np.float64).reshape(n, -1)
        self.dof = dof = ps.shape[1]
        self.ps = ps
        self._acc_abc = (ps, pss, np.zeros_like(ps))
        self._tau_abc = None
        self.gravity: np.ndarray | None = None
        if rnea is not None:
            zero = np.zeros_like(ps)
            c = rnea(p, zero, zero)
            #: RNEA(q, 0, 0) at the gridpoints: the gravity torque
            self.gravity = c
            a = rnea(p, zero, ps) - c
            b = rnea(p, ps, pss) - c
            self._tau_abc = (a, b, c + 0.0 * np.sign(ps))  # toppra's zero dry friction
        self._eye = np.vstack((np.eye(dof), -np.eye(dof)))
        self._fixed = _fixed_constraint_class()

    def _linear(self, abc: tuple, lim: np.ndarray) -> Any:
        g = np.concatenate((lim, lim))  # upper limits, then minus the lower ones (-(-lim))
        params = self._interp(*abc, self._eye, g, None, None, self.gp, identical=True)
        return self._fixed(params, self.dof, True)

    def solve(self, vel: np.ndarray, acc: np.ndarray, tau: np.ndarray | None) -> np.ndarray | None:
        from toppra._CythonUtils import _create_velocity_constraint
        from toppra.constants import MAX_TRIES, SMALL, TINY
        from toppra.solverwrapper.cy_seidel_solverwrapper import seidelWrapper

        vlim = np.vstack((-np.asarray(vel, float), np.asarray(vel, float))).T
        _, _, xb = _create_velocity_constraint(self.ps, vlim)
        xbound = np.array(xb)
        xbound[:, 0] = xb[:, 1]
        xbound[:, 1] = -xb[:, 0]
        cons = [
            self._fixed((None, None, None, None, None, None, xbound), self.dof, False),
            self._linear(self._acc_abc, np.asarray(acc, float)),
        ]
        if tau is not None:
            if self._tau_abc is None:
                return None
            cons.append(self._linear(self._tau_abc, np.asarray(tau, float)))
        sw = seidelWrapper(cons, self.path, self.gp, solve_lp1d=True)
        solve = sw.solve_stagewise_optim
        N = sw.get_no_stages()
        nan = math.nan
        # backward pass: controllable sets (toppra's compute_controllable_sets)
        K = np.zeros((N + 1, 2))
        g_up = np.zeros(sw.get_no_vars())
        g_up[0], g_up[1] = 1e-9, -1.0
        g_lo = -g_up
        sw.setup_solver()
        lo, hi = 0.0, 0.0
        for i in range(N - 1, -1, -1):
            x_up = solve(i, None, g_up, nan, nan, lo, hi)[1]
            x_lo = solve(i, None, g_lo, nan, nan, lo, hi)[1]
            if x_lo < 0:
                x_lo = 0.0
            if math.isnan(x_lo) or math.isnan(x_up):
                return None
            K[i, 0], K[i, 1] = lo, hi = x_lo, x_up
        sw.close_solver()
        if SMALL < K[0, 0] or K[0, 1] + SMALL < 0.0:  # the start at rest is not controllable
            return None
        # forward pass (toppra's compute_parameterization)
        deltas = sw.get_deltas()
        xs = np.zeros(N + 1)
        g_f = np.zeros(sw.get_no_vars())
        g_f[1] = -1.0
        x, tries, i = 0.0, 0, 0
        sw.setup_solver()
        Kl = K.tolist()
        while i < N:
            g_f[0] = -2.0 * deltas[i]
            k0, k1 = Kl[i + 1]
            u = nan if math.isnan(x) else solve(i, None, g_f, x, x, k0, k1)[0]
            if math.isnan(u):
                if tries < MAX_TRIES:
                    x = max(x - TINY, 0.999 * x)
                    xs[i] = x
                    tries += 1
                    continue
                return None
            tries = 0
            x_next = x + 2 * deltas[i] * u
            x_next = max(x_next - TINY, 0.9999 * x_next)
            x = min(k1, max(k0, x_next))
            xs[i + 1] = x
            i += 1
        sw.close_solver()
        sd = np.sqrt(xs)
        if not np.all(np.isfinite(sd)):
            return None
        return np.maximum(sd, 0.0)


def _failure_index(inst: Any) -> int | None:
    """Grid index where the feasible or controllable set first becomes empty."""
    try:
        X = inst.compute_feasible_sets()
        bad = np.flatnonzero(np.isnan(X).any(axis=1))
        if bad.size:
            return int(bad[0])
        K = inst.compute_controllable_sets(0.0, 0.0)
        bad = np.flatnonzero(np.isnan(K).any(axis=1))
        if bad.size:
            return int(bad[-1])
    except Exception:  # pragma: no cover - diagnostics only
        return None
    return None


def _gravity_check(
    model: Any,
    path: Any,
    gp: np.ndarray,
    tau: np.ndarray,
    joint_names: list[str],
    rnea: _Rnea | None = None,
    gravity: np.ndarray | None = None,
) -> None:
    """Raise RetimingError('torque') if holding the arm still already exceeds τ_max.

    ``gravity``: ``RNEA(q(gp), 0, 0)`` when already computed (by :class:`_Toppra`)."""
    g = gravity
    if g is None:
        q = np.asarray(path(gp, 0), dtype=np.float64).reshape(gp.size, -1)
        zero = np.zeros((q.shape[0], model.nv))
        g = (rnea or _Rnea(model))(q, zero, zero)  # RNEA(q, 0, 0): the gravity torque
    ratio = np.abs(g) / tau
    if np.any(ratio > 1.0):
        i = int(np.flatnonzero((ratio > 1.0).any(axis=1))[0])
        j = int(np.argmax(ratio[i]))
        raise RetimingError(
            f"torque limit infeasible: gravity alone needs {g[i, j]:+.3f} N*m at joint "
            f"{joint_names[j]!r} (limit {tau[j]:.3f} N*m) at path gridpoint {i} "
            f"(s = {gp[i]:.6g}), the first infeasible one of {gp.size}",
            constraint="torque",
            index=i,
        )


def _validate_path(robot: Any, path: Any) -> tuple[Any, np.ndarray | None]:
    AbstractGeometricPath = _abstract_path_class()
    if isinstance(path, AbstractGeometricPath):
        if int(path.dof) != robot.nq:
            raise InvalidInputError(f"path has dof {path.dof}, the robot has nq = {robot.nq}")
        s0, s1 = (float(x) for x in path.path_interval)
        if not (math.isfinite(s0) and math.isfinite(s1) and s1 > s0):
            raise InvalidInputError(f"path interval must be finite and increasing, got {s0}, {s1}")
        return path, None
    w = _waypoints(path, robot.nq)
    return chord_length_path(w), w


def retime(
    robot: Any,
    path: Any,
    *,
    velocity_scale: float = 1.0,
    acceleration_limit: Any = None,
    acceleration_scale: float = 1.0,
    torque_scale: float = 1.0,
    torque: bool = True,
    rate: float = 1000.0,
    gridpoints: Any = None,
    tolerance: float = 0.0,
    max_tighten: int = 6,
    slow_down: bool = True,
    velocity_limit: Any = None,
    torque_limit: Any = None,
    jerk_limit: Any = "auto",
) -> Trajectory:
    """Time-optimal, verified timing of a joint path (TOPP-RA + independent checks).

    Parameters
    ----------
    robot : hevc_otpa.Robot
        Supplies the model (RNEA), joint names, position/velocity/effort limits.
    path : toppra.interpolator.AbstractGeometricPath or (N, nq) array-like
        The geometric path ``q(s)``. A path object exposing ``ss_waypoints``
        (toppra's ``SplineInterpolator``, the smoothing stage's path) gets
        :attr:`Trajectory.waypoint_times`. An array of waypoints is
        interpolated by :func:`chord_length_path` — a cubic spline that does
        **not** certify clearance between the waypoints.
    velocity_scale, acceleration_scale, torque_scale : float
        Factors (> 0) on the URDF velocity limits, the acceleration limits
        and the URDF effort limits.
    acceleration_limit : float or (nq,) array-like, optional
        rad/s²; default :func:`default_acceleration_limit` (Panda datasheet
        values; 2 × v_max otherwise).
    torque : bool
        Enforce (and verify) the torque limits.
    rate : float
        Output sampling rate, Hz: the samples are uniform over
        ``[0, duration]`` with ``ceil(duration × rate)`` intervals.
    gridpoints : int or (K,) array-like, optional
        TOPP-RA grid (count or explicit values spanning the path interval).
        Default: for a spline with ``breakpoints`` (the smoothing stage's
        path), ``max(100, 8 × spans)`` uniform points plus the breakpoints;
        otherwise ``max(100, 10 × segments)`` plus the ``ss_waypoints``
        (≤ 1000 uniform points either way).
    tolerance : float
        Allowed relative excess over a limit (default 0: none). Velocity and
        acceleration are checked over the whole motion, between the samples
        too (:func:`continuous_peaks`, for the package's path classes and
        toppra's interpolators); torque on every sample. Positions must stay
        within the joint limits up to 1e-6 rad (retiming cannot fix geometry).
    max_tighten : int
        Maximum number of tighten-and-resolve rounds after the first solve.
    slow_down : bool
        The last resort when tightening does not converge (or a jerk excess
        the filter cannot remove): the last timing slowed down uniformly by
        the factor that brings every measured excess within its limit
        (q̇ / k, q̈ / k², q⃛ / k³), then verified like every other round.
    velocity_limit, torque_limit : float or (nq,) array-like, optional
        Replace the URDF velocity (rad/s) / effort (N·m) limits before scaling.
    jerk_limit : "auto", None, False, True, float or (nq,) array-like
        Joint jerk limits, rad/s³ (:func:`resolve_jerk_limit`). ``"auto"``
        (default): :data:`DEFAULT_JERK_LIMITS` — 7500 rad/s³ on every joint
        of the Panda (its datasheet), off for robots without an entry;
        None/False: off (TOPP-RA's constant-acceleration output, whose
        acceleration jumps). When on, TOPP-RA's profile ``s(t)`` is passed
        through a moving average of length ``w`` (:class:`SmoothedTimeScaling`,
        ``w`` fitted so the jerk bound holds; the motion lasts ``w`` longer —
        about 2 ms on the Panda) and the jerk is verified between the samples
        as well (:func:`smooth_peaks`, with velocity and acceleration);
        :attr:`Trajectory.qddd` holds it at the samples.

    Returns
    -------
    Trajectory
        ``metrics`` holds ``duration``, per-joint and overall peak ratios
        (``peak_velocity_ratio[_max]`` etc., relative to the nominal limits),
        ``energy`` (J), ``tighten_iterations``, ``initial_peak_ratio`` (the
        first TOPP-RA solution's peaks, i.e. the overshoot before tightening),
        ``tighten_history``, ``gridpoints`` and ``toppra_time_s``; with jerk
        limits also ``peak_jerk_ratio[_max]`` (between the samples too),
        ``peak_jerk_ratio_samples[_max]``, ``jerk_window_s`` (the filter length)
        and ``duration_constant_acceleration`` (the filtered TOPP-RA duration);
        ``limits`` the nominal (``jerk`` included, or None) and tightened limits.

    Raises
    ------
    InvalidInputError
        Malformed path, non-positive scale/rate/limit, NaN, nq mismatch.
    RetimingError
        ``constraint="position"``: the path leaves the joint limits (index =
        sample); ``"torque"``: gravity alone exceeds an effort limit (index =
        gridpoint) or TOPP-RA is infeasible only with the torque constraint;
        ``"solver"``: TOPP-RA failed otherwise; ``"velocity"`` /
        ``"acceleration"`` / ``"torque"`` / ``"jerk"`` with a sample index:
        still violated after ``max_tighten`` rounds.
    """
    t_start = time.perf_counter()
    rate = _positive_scalar(rate, "rate")
    try:
        tol = float(tolerance)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"tolerance must be a number >= 0, got {tolerance!r}") from exc
    if not math.isfinite(tol) or tol < 0:
        raise InvalidInputError(f"tolerance must be finite and >= 0, got {tolerance!r}")
    if isinstance(max_tighten, bool) or not isinstance(max_tighten, (int, np.integer)):
        raise InvalidInputError(f"max_tighten must be an int >= 0, got {max_tighten!r}")
    if max_tighten < 0:
        raise InvalidInputError(f"max_tighten must be >= 0, got {max_tighten}")
    limits = resolve_limits(
        robot,
        velocity_scale=velocity_scale,
        acceleration_limit=acceleration_limit,
        acceleration_scale=acceleration_scale,
        torque_scale=torque_scale,
        torque=torque,
        velocity_limit=velocity_limit,
        torque_limit=torque_limit,
    )
    gpath, _ = _validate_path(robot, path)
    gp = _make_gridpoints(gpath, gridpoints)
    model = robot.model
    names = list(robot.joint_names)
    rnea = _Rnea(model)
    fast: _Toppra | None = None
    if limits.torque is not None:
        fast = _Toppra(gpath, gp, rnea)
        _gravity_check(model, gpath, gp, limits.torque, names, rnea=rnea, gravity=fast.gravity)
    # the path's derivatives span by span (None: a path of unknown structure)
    table = _SpanTaylor.of(gpath)

    jerk = resolve_jerk_limit(robot, jerk_limit)
    eff = {"velocity": limits.velocity.copy(), "acceleration": limits.acceleration.copy()}
    if limits.torque is not None:
        eff["torque"] = limits.torque.copy()
    nominal = {"velocity": limits.velocity, "acceleration": limits.acceleration}
    if limits.torque is not None:
        nominal["torque"] = limits.torque
    if jerk is not None:
        nominal["jerk"] = jerk
    history: list[dict] = []
    toppra_time = 0.0
    lower = np.asarray(robot.lower, dtype=np.float64)
    upper = np.asarray(robot.upper, dtype=np.float64)

    # the last resort when tightening does not converge: the last timing
    # dilated uniformly by ``dilation`` (q̇ / k, q̈ / k², q⃛ / k³), re-verified
    # ``last``: (gridpoints, ṡ at them, filter window, violations) of the
    # last solved round, the timing a slow-down starts from
    dilation, last = 1.0, None
    for it in range(max_tighten + 2):
        if dilation > 1.0:
            gp, sd_last, window_last, _ = last
            base = TimeScaling(gp, sd_last / dilation)
        else:
            t0 = time.perf_counter()
            if fast is None or fast.gp is not gp:
                fast = _Toppra(gpath, gp, rnea if limits.torque is not None else None)
            sd = fast.solve(eff["velocity"], eff["acceleration"], eff.get("torque"))
            inst = None
            if sd is None:  # toppra itself, for its diagnostics (the same solution)
                sd, inst = _toppra_solve(
                    gpath, gp, eff["velocity"], eff["acceleration"], eff.get("torque"), model
                )
            for _retry in range(2):
                # seidel's 2-variable LP is numerically fragile on some intervals
                # (seen on the last interval of rest-to-rest splines, where the
                # path derivatives vanish): refine the grid around the failure
                if sd is not None:
                    break
                idx = _failure_index(inst)
                if idx is None:
                    break
                a, b = gp[max(idx - 1, 0)], gp[min(idx + 1, gp.size - 1)]
                gp = _dedupe(np.union1d(gp, np.linspace(a, b, 7)), gp[-1] - gp[0])
                sd, inst = _toppra_solve(
                    gpath, gp, eff["velocity"], eff["acceleration"], eff.get("torque"), model
                )
            toppra_time += time.perf_counter() - t0
            if sd is None and slow_down and last is not None:
                # a tightened re-solve failed (seidel is fragile on refined
                # grids near rest ends): slow the previous round's timing down
                dilation = _dilation(last[3])
                continue
            if sd is None:
                idx = _failure_index(inst)
                constraint = "solver"
                if eff.get("torque") is not None:
                    sd_free, _ = _toppra_solve(
                        gpath, gp, eff["velocity"], eff["acceleration"], None, model
                    )
                    if sd_free is not None:
                        constraint = "torque"
                where = f" at path gridpoint {idx} (s = {gp[idx]:.6g})" if idx is not None else ""
                raise RetimingError(
                    f"TOPP-RA found no feasible parameterisation{where} "
                    f"(constraint: {constraint}; tightening round {it}, {gp.size} gridpoints)",
                    constraint=constraint,
                    index=idx,
                    partial=history or None,
                )
            base = TimeScaling(gp, sd)
        qddd = None
        if jerk is None:
            scaling = base
            T = scaling.duration
            t = _sample_times(T, rate)
            s, sdot, sddot = scaling.evaluate(t)
        else:
            # the jerk-limited timing: TOPP-RA's profile through a box filter
            if dilation > 1.0:
                scaling, t, jpeaks = _window_at(gpath, base, window_last * dilation, rate, table)
            else:
                scaling, t, jpeaks = _fit_window(gpath, base, jerk, tol, rate, table=table)
            T = scaling.duration
            s, sdot, sddot, s3 = scaling.derivatives(t)
        p = np.asarray(gpath(s, 0), dtype=np.float64).reshape(t.size, -1)
        dp = np.asarray(gpath(s, 1), dtype=np.float64).reshape(t.size, -1)
        ddp = np.asarray(gpath(s, 2), dtype=np.float64).reshape(t.size, -1)
        q = p
        qd = dp * sdot[:, None]
        qdd = ddp * (sdot * sdot)[:, None] + dp * sddot[:, None]
        if jerk is not None:
            d3 = path_third_derivative(gpath, s) if table is None else table.third(s)
            qddd = d3 * (sdot**3)[:, None] + 3.0 * ddp * (sdot * sddot)[:, None] + dp * s3[:, None]
        tau = _rnea_series(model, q, qd, qdd, rnea)

        finite = np.isfinite(q).all() and np.isfinite(qd).all() and np.isfinite(qdd).all()
        if not (finite and np.isfinite(tau).all()):
            raise RetimingError(
                "the path or its timing produced non-finite samples (NaN/inf in q, qd, qdd "
                "or tau): the geometric path must be finite and twice differentiable",
                constraint="path",
            )
        out = ~((q >= lower - _POSITION_SLACK) & (q <= upper + _POSITION_SLACK))
        if out.any():
            k, j = (int(x) for x in np.argwhere(out)[0])
            raise RetimingError(
                f"position limit violated by the path: joint {names[j]!r} reaches "
                f"{q[k, j]:.6f} rad outside [{lower[j]:.6f}, {upper[j]:.6f}] at sample {k} "
                f"(t = {t[k]:.4f} s, s = {s[k]:.6g})",
                constraint="position",
                index=k,
            )
        ratios = limit_ratios(qd, qdd, tau if limits.torque is not None else None, limits)
        if jerk is None:
            peaks = continuous_peaks(gpath, scaling, s, _table=table)
        else:
            ratios["jerk"] = np.abs(qddd).max(axis=0) / jerk
            jerk_samples = ratios["jerk"].copy()
            peaks = None if jpeaks is None else (jpeaks[0], jpeaks[1])
            if jpeaks is not None:
                ratios["jerk"] = np.maximum(ratios["jerk"], jpeaks[2] / jerk)
        if peaks is not None:
            ratios["velocity"] = np.maximum(ratios["velocity"], peaks[0] / limits.velocity)
            ratios["acceleration"] = np.maximum(
                ratios["acceleration"], peaks[1] / limits.acceleration
            )
        history.append(
            {
                "round": it,
                "gridpoints": int(gp.size),
                "duration": float(T),
                **{f"{k}_ratio_max": float(r.max()) for k, r in ratios.items()},
                **({} if jerk is None else {"jerk_window_s": scaling.window}),
            }
        )
        violated = {k: r for k, r in ratios.items() if r.max() > 1.0 + tol}
        if not violated:
            break
        if dilation > 1.0 or (it >= max_tighten and not slow_down):
            kind = max(violated, key=lambda k: violated[k].max())
            j = int(np.argmax(violated[kind]))
            series = {"velocity": qd, "acceleration": qdd, "torque": tau, "jerk": qddd}[kind]
            k = int(np.argmax(np.abs(series[:, j])))
            unit = {"velocity": "rad/s", "acceleration": "rad/s^2", "torque": "N*m"}.get(
                kind, "rad/s^3"
            )
            raise RetimingError(
                f"{kind} limit still exceeded after {it} tightening rounds"
                + (f" and a uniform slow-down by {dilation:.4f}" if dilation > 1.0 else "")
                + f": joint "
                f"{names[j]!r} reaches {abs(series[k, j]):.4f} {unit} "
                f"(limit {nominal[kind][j]:.4f}, ratio {violated[kind][j]:.4f}) "
                f"at sample {k} (t = {t[k]:.4f} s)",
                constraint=kind,
                index=k,
                partial=history,
            )
        last = (gp, base.velocities.copy(), getattr(scaling, "window", None), violated)
        # out of rounds, or a jerk excess the filter could not remove (the
        # path's own terms dominate, or TOPP-RA's profile keeps a sharp
        # corner): slow this verified timing down uniformly instead
        if slow_down and (it >= max_tighten or set(violated) == {"jerk"}):
            dilation = _dilation(violated)
            continue
        for kind, r in violated.items():
            if kind == "jerk":
                # Lengthening the filter did not help: the path's own terms
                # (q⁽³⁾ṡ³ + 3q''ṡs̈) are too large. Slow the whole motion down.
                rj = float(r.max()) * _AIM
                eff["velocity"] = eff["velocity"] / rj ** (1.0 / 3.0)
                eff["acceleration"] = eff["acceleration"] / math.sqrt(rj)
                continue
            bad = r > 1.0 + tol
            # Tighten by the measured overshoot, aiming just below the nominal limit.
            eff[kind] = np.divide(eff[kind], r * _AIM, out=eff[kind].copy(), where=bad)
        if it >= 1 and gp.size < _MAX_GRIDPOINTS:
            gp = _refine(gp)

    waypoint_times = None
    ssw = getattr(gpath, "ss_waypoints", None)
    if ssw is not None:
        waypoint_times = scaling.time_at(np.asarray(ssw, dtype=np.float64))
    first = history[0]
    metrics = {
        "duration": float(T),
        **_ratio_metrics(ratios),
        "energy": _energy(t, qd, tau),
        "tighten_iterations": len(history) - 1,
        "initial_peak_ratio": {
            k.removesuffix("_ratio_max"): v for k, v in first.items() if k.endswith("_ratio_max")
        },
        "tighten_history": history,
        "gridpoints": int(gp.size),
        "toppra_time_s": toppra_time,
    }
    if jerk is not None:
        metrics["jerk_window_s"] = scaling.window
        metrics["duration_constant_acceleration"] = scaling.base.duration
        metrics["peak_jerk_ratio_samples"] = jerk_samples.tolist()
        metrics["peak_jerk_ratio_samples_max"] = float(jerk_samples.max())
    limits_d = {
        **limits.as_dict(),
        "jerk": None if jerk is None else jerk.tolist(),
        "position": {"lower": lower.tolist(), "upper": upper.tolist()},
        "solver": {k: v.tolist() for k, v in eff.items()},
        "velocity_scale": float(velocity_scale),
        "acceleration_scale": float(acceleration_scale),
        "torque_scale": float(torque_scale),
        "tolerance": tol,
    }
    return Trajectory(
        t=t,
        q=q,
        qd=qd,
        qdd=qdd,
        tau=tau,
        joint_names=names,
        limits=limits_d,
        metrics=metrics,
        stages={"retiming": time.perf_counter() - t_start},
        waypoint_times=waypoint_times,
        path=gpath,
        scaling=scaling,
        qddd=qddd,
    )


# --------------------------------------------------------------------------
# Reference: stop-at-every-waypoint trapezoidal timing
# --------------------------------------------------------------------------


def trapezoidal_timing(
    robot: Any,
    waypoints: Any,
    *,
    velocity_scale: float = 1.0,
    acceleration_limit: Any = None,
    acceleration_scale: float = 1.0,
    rate: float = 1000.0,
    velocity_limit: Any = None,
) -> Trajectory:
    """Stop-and-go reference timing along the joint-space polyline.

    Each straight segment ``w_i → w_{i+1}`` is traversed from rest to rest
    with the time-optimal trapezoidal (triangular when too short to reach
    the cruise speed) profile of its path parameter: with
    ``Δ = w_{i+1} - w_i``, cruise speed ``min_j v_j / |Δ_j|`` and
    acceleration ``min_j a_j / |Δ_j|`` (per unit of the segment), so every
    joint respects its velocity and acceleration limit and all joints start
    and stop together. Torque limits are **not** enforced (``tau`` and the
    torque ratio are reported).

    Parameters
    ----------
    robot : hevc_otpa.Robot
    waypoints : (W, nq) array-like
        Repeated consecutive waypoints are passed with no pause.
    velocity_scale, acceleration_limit, acceleration_scale, rate, velocity_limit
        As in :func:`retime`.

    Returns
    -------
    Trajectory
        With ``path`` = a :class:`PolylinePath` (so :meth:`Trajectory.sample`
        is exact), ``waypoint_times`` and the same ``metrics`` ratios.
    """
    t_start = time.perf_counter()
    rate = _positive_scalar(rate, "rate")
    limits = resolve_limits(
        robot,
        velocity_scale=velocity_scale,
        acceleration_limit=acceleration_limit,
        acceleration_scale=acceleration_scale,
        torque=False,
        velocity_limit=velocity_limit,
    )
    w_all = _waypoints(waypoints, robot.nq, "waypoints")
    moving = np.abs(np.diff(w_all, axis=0)).max(axis=1) > 0
    keep = np.concatenate(([True], moving))
    w = w_all[keep]
    if w.shape[0] < 2:
        raise InvalidInputError("waypoints must not all be equal (nothing to time)")
    # Index of each input waypoint in the de-duplicated polyline.
    which = np.cumsum(keep) - 1
    path = PolylinePath(w)
    gps: list[float] = [0.0]
    vels: list[float] = [0.0]
    for i, d in enumerate(np.abs(np.diff(w, axis=0))):
        nz = d > 0
        vs = float(np.min(limits.velocity[nz] / d[nz]))  # segment units / s
        acc = float(np.min(limits.acceleration[nz] / d[nz]))  # segment units / s²
        s_acc = 0.5 * vs * vs / acc  # distance to reach cruise speed
        if 2.0 * s_acc < 1.0:
            gps += [i + s_acc, i + 1.0 - s_acc, i + 1.0]
            vels += [vs, vs, 0.0]
        else:  # triangular: peak speed sqrt(acc) reached at mid-segment
            gps += [i + 0.5, i + 1.0]
            vels += [math.sqrt(acc), 0.0]
    scaling = TimeScaling(gps, vels)
    T = scaling.duration
    t = _sample_times(T, rate)
    s, sdot, sddot = scaling.evaluate(t)
    q = path(s, 0)
    dp = path(s, 1)
    qd = dp * sdot[:, None]
    qdd = dp * sddot[:, None]
    tau = _rnea_series(robot.model, q, qd, qdd)
    lim_t = RetimeLimits(
        limits.velocity,
        limits.acceleration,
        np.asarray(robot.effort_limit, dtype=np.float64),
    )
    with np.errstate(divide="ignore", invalid="ignore"):
        ratios = limit_ratios(qd, qdd, tau, lim_t)
    metrics = {
        "duration": float(T),
        **_ratio_metrics(ratios),
        "energy": _energy(t, qd, tau),
        "tighten_iterations": 0,
    }
    return Trajectory(
        t=t,
        q=q,
        qd=qd,
        qdd=qdd,
        tau=tau,
        joint_names=list(robot.joint_names),
        limits={
            **limits.as_dict(),
            "velocity_scale": float(velocity_scale),
            "acceleration_scale": float(acceleration_scale),
        },
        metrics=metrics,
        stages={"retiming": time.perf_counter() - t_start},
        waypoint_times=scaling.time_at(path.ss_waypoints)[which],
        path=path,
        scaling=scaling,
    )
