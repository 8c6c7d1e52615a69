"""Time-parameterised joint trajectories: :class:`Trajectory` and :class:`TimeScaling`.

A :class:`Trajectory` is what the retiming stage returns (and what the
tracking simulation consumes): joint positions, velocities, accelerations
and nominal torques sampled at a fixed rate, plus the limits it was timed
against, metrics and, when it came from a geometric path, that path and the
time scaling ``s(t)`` so that :meth:`Trajectory.sample` can evaluate it
exactly at any time.

Units: time s; joint positions rad (m for prismatic joints), velocities
rad/s, accelerations rad/s², torques N·m (N for prismatic joints).
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InvalidInputError

__all__ = [
    "JOINT_TRAJECTORY_UNITS",
    "SmoothedTimeScaling",
    "TimeScaling",
    "Trajectory",
    "path_knots",
    "path_third_derivative",
]

#: Units of the fields of :meth:`Trajectory.to_joint_trajectory` (revolute joints).
JOINT_TRAJECTORY_UNITS = {
    "positions": "rad",
    "velocities": "rad/s",
    "accelerations": "rad/s^2",
    "effort": "N*m",
    "time_from_start": "s",
}

_CSV_FIELDS = (("q", "rad"), ("qd", "rad/s"), ("qdd", "rad/s^2"), ("tau", "N*m"))


class TimeScaling:
    """A piecewise constant-acceleration time scaling ``s(t)`` of a path parameter.

    Between consecutive ``gridpoints`` ``s_i < s_{i+1}`` the path
    acceleration ``s̈`` is constant, ``u_i = (ṡ_{i+1}² - ṡ_i²) / (2 (s_{i+1} - s_i))``,
    and the interval takes ``2 (s_{i+1} - s_i) / (ṡ_i + ṡ_{i+1})`` seconds.
    This is the parametrisation TOPP-RA's ``ParametrizeConstAccel`` outputs
    (and a trapezoidal velocity profile is one with four gridpoints), here
    evaluated vectorised.

    Parameters
    ----------
    gridpoints : (K,) array-like
        Strictly increasing path parameters, K >= 2.
    velocities : (K,) array-like
        Path velocities ``ṡ`` (>= 0) at the gridpoints, in path units per
        second; no two consecutive ones may both be 0.
    """

    def __init__(self, gridpoints: Any, velocities: Any):
        ss = np.asarray(gridpoints, dtype=np.float64).reshape(-1)
        sd = np.asarray(velocities, dtype=np.float64).reshape(-1)
        if ss.size < 2 or sd.shape != ss.shape:
            raise InvalidInputError(
                f"gridpoints and velocities must be (K,) arrays with K >= 2 of equal length, "
                f"got shapes {ss.shape} and {sd.shape}"
            )
        if not (np.isfinite(ss).all() and np.isfinite(sd).all()):
            raise InvalidInputError("gridpoints and velocities must be finite")
        ds = np.diff(ss)
        if np.any(ds <= 0):
            i = int(np.argmax(ds <= 0))
            raise InvalidInputError(f"gridpoints must be strictly increasing (index {i})")
        if np.any(sd < 0):
            raise InvalidInputError(f"velocities must be >= 0, got min {sd.min()}")
        vsum = sd[:-1] + sd[1:]
        if np.any(vsum <= 0):
            i = int(np.argmax(vsum <= 0))
            raise InvalidInputError(
                f"path velocity is 0 at both ends of interval {i}: the scaling never advances"
            )
        self.gridpoints = ss
        self.velocities = sd
        #: (K-1,) constant path acceleration on each interval, path units/s².
        self.accelerations = 0.5 * (sd[1:] ** 2 - sd[:-1] ** 2) / ds
        #: (K,) time of each gridpoint, s.
        self.times = np.concatenate(([0.0], np.cumsum(2.0 * ds / vsum)))

    @property
    def duration(self) -> float:
        """Total time, s."""
        return float(self.times[-1])

    def evaluate(self, t: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``s(t)``, ``ṡ(t)``, ``s̈(t)`` at times ``t`` (any shape), s.

        Times before 0 / after :attr:`duration` return the end parameter at
        rest (``ṡ = s̈ = 0``). At a gridpoint time the acceleration of the
        following interval is returned.
        """
        ta = np.asarray(t, dtype=np.float64)
        flat = ta.reshape(-1)
        idx = np.clip(np.searchsorted(self.times, flat, side="right") - 1, 0, self.times.size - 2)
        dt = flat - self.times[idx]
        u = self.accelerations[idx]
        v0 = self.velocities[idx]
        s = self.gridpoints[idx] + dt * v0 + 0.5 * u * dt * dt
        sd = v0 + u * dt
        before, after = flat < 0.0, flat > self.times[-1]
        s = np.clip(s, self.gridpoints[0], self.gridpoints[-1])
        sd = np.maximum(sd, 0.0)
        s[before], s[after] = self.gridpoints[0], self.gridpoints[-1]
        sd[before | after] = 0.0
        u = u.copy()
        u[before | after] = 0.0
        return s.reshape(ta.shape), sd.reshape(ta.shape), u.reshape(ta.shape)

    def time_at(self, s: Any) -> np.ndarray:
        """Inverse of ``s(t)``: the time (s) at which the parameter reaches ``s``.

        ``s`` is clipped to ``[gridpoints[0], gridpoints[-1]]``.
        """
        sa = np.clip(np.asarray(s, dtype=np.float64), self.gridpoints[0], self.gridpoints[-1])
        flat = sa.reshape(-1)
        idx = np.clip(
            np.searchsorted(self.gridpoints, flat, side="right") - 1, 0, self.gridpoints.size - 2
        )
        delta = flat - self.gridpoints[idx]
        v0 = self.velocities[idx]
        u = self.accelerations[idx]
        # Root of 0.5 u dt² + v0 dt - delta = 0 in the cancellation-free form.
        root = np.sqrt(np.maximum(v0 * v0 + 2.0 * u * delta, 0.0))
        denom = v0 + root
        with np.errstate(divide="ignore", invalid="ignore"):
            dt = np.where(delta > 0, 2.0 * delta / np.where(denom > 0, denom, 1.0), 0.0)
        return (self.times[idx] + dt).reshape(sa.shape)

    def __repr__(self) -> str:
        return f"TimeScaling(K={self.gridpoints.size}, duration={self.duration:.4f} s)"


class SmoothedTimeScaling:
    """A jerk-limited time scaling: a :class:`TimeScaling` through a moving average.

    ``s_f(t) = (1/w) ∫_{t-w}^{t} s(u) du`` with ``s`` the constant-acceleration
    scaling ``base`` (held at its end values outside ``[0, T]``) and ``w`` the
    ``window`` (s): a box (FIR) filter of the motion law, as in Biagiotti &
    Melchiorri, "FIR filters for online trajectory planning with time- and
    frequency-domain specifications" (Control Eng. Practice, 2012). Then

    - ``ṡ_f(t) = (s(t) - s(t-w)) / w``, ``s̈_f(t) = (ṡ(t) - ṡ(t-w)) / w``,
    - ``s⃛_f(t) = (s̈(t) - s̈(t-w)) / w``, piecewise constant and bounded,

    so ``s_f`` is C² (``s̈_f`` is continuous), starts and ends at rest with
    zero acceleration, and between consecutive :attr:`knots` (the base's
    gridpoint times and those times + ``w``) it is a cubic in ``t``. The
    motion lasts ``T + w``.

    Parameters
    ----------
    base : TimeScaling
    window : float
        Filter length ``w`` > 0, s.
    """

    def __init__(self, base: TimeScaling, window: float):
        w = float(window)
        if not (math.isfinite(w) and w > 0):
            raise InvalidInputError(f"window must be a positive finite number, got {window!r}")
        self.base = base
        self.window = w
        g, tt = base.gridpoints, base.times
        self._s0, self._s1 = float(g[0]), float(g[-1])
        #: Times (s) between which ``s_f`` is one cubic, increasing, from 0 to :attr:`duration`.
        self.knots = np.unique(np.concatenate((tt, tt + w)))
        self._knot_s: np.ndarray | None = None
        self._ext: tuple | None = None
        self._table: tuple | None = None

    @property
    def gridpoints(self) -> np.ndarray:
        """The base scaling's gridpoints (path parameters)."""
        return self.base.gridpoints

    @property
    def duration(self) -> float:
        """Total time ``T + w``, s."""
        return self.base.duration + self.window

    def _window_integral(self, t: np.ndarray, ref: np.ndarray) -> np.ndarray:
        """``∫_{t-w}^{t} (s(u) - ref) du``, summed interval by interval (no
        cancellation between large running integrals)."""
        b = self.base
        K = b.gridpoints.size
        if self._ext is None:
            # extended intervals: 0 = (-inf, 0] at s0, 1..K-1 the base's, K = [T, inf) at s1
            self._ext = (
                np.concatenate(([self._s0], b.gridpoints[:-1], [self._s1])),
                np.concatenate(([0.0], b.velocities[:-1], [0.0])),
                np.concatenate(([0.0], b.accelerations, [0.0])),
                np.concatenate(([0.0], b.times[:-1], [b.times[-1]])),
            )
        g, v, a, t0 = self._ext
        edges = b.times  # interval e (1..K-1) is [times[e-1], times[e]]
        lo, hi = t - self.window, t
        i_lo = np.searchsorted(edges, lo, side="right")
        i_hi = np.searchsorted(edges, hi, side="right")
        i_lo, i_hi = np.minimum(i_lo, K), np.minimum(i_hi, K)
        out = np.zeros_like(t)
        for off in range(int((i_hi - i_lo).max(initial=0)) + 1):
            e = np.minimum(i_lo + off, i_hi)
            live = (i_lo + off) <= i_hi
            start = np.where(e == 0, -np.inf, edges[np.maximum(e - 1, 0)])
            end = np.where(e >= K, np.inf, edges[np.minimum(e, K - 1)])
            x0 = np.maximum(lo, start) - t0[e]
            x1 = np.minimum(hi, end) - t0[e]
            x0 = np.where(live, x0, 0.0)
            x1 = np.where(live, np.maximum(x1, x0), 0.0)
            d = x1 - x0
            part = (
                (g[e] - ref) * d + 0.5 * v[e] * (x1 * x1 - x0 * x0) + a[e] * (x1**3 - x0**3) / 6.0
            )
            out += np.where(live, part, 0.0)
        return out

    def _pieces(self) -> tuple[np.ndarray, ...]:
        """Per piece between consecutive :attr:`knots`: its midpoint and the
        values ``s_f, ṡ_f, s̈_f, s⃛_f`` there (from the window integral), i.e.
        the exact Taylor coefficients of the piece's cubic."""
        if self._table is None:
            k = self.knots
            mid = 0.5 * (k[:-1] + k[1:])
            self._table = (mid, *self.derivatives_reference(mid))
        return self._table

    def derivatives(self, t: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``s_f``, ``ṡ_f``, ``s̈_f``, ``s⃛_f`` at times ``t`` (any shape), s.

        At a knot the jerk of the following piece is returned; times outside
        ``[0, duration]`` hold the end parameter at rest. Evaluated from the
        cubic of the piece holding ``t`` (its Taylor expansion about the
        piece's midpoint, computed once by :meth:`derivatives_reference`);
        equal to :meth:`derivatives_reference` up to rounding.
        """
        ta = np.asarray(t, dtype=np.float64)
        flat = ta.reshape(-1)
        mid, sm, sdm, sddm, s3m = self._pieces()
        i = np.searchsorted(self.knots, flat, side="right") - 1
        np.clip(i, 0, mid.size - 1, out=i)
        dt = flat - mid[i]
        j = s3m[i]
        a = sddm[i]
        v = sdm[i]
        sdd = a + dt * j
        sd = v + dt * (a + 0.5 * dt * j)
        s = sm[i] + dt * (v + dt * (0.5 * a + dt * (j / 6.0)))
        np.clip(s, self._s0, self._s1, out=s)
        np.maximum(sd, 0.0, out=sd)
        start, after = flat <= 0.0, flat >= self.duration
        s[start], s[after] = self._s0, self._s1
        sd[start] = 0.0
        sdd[start] = 0.0
        rest = (flat < 0.0) | after  # at t = 0 the jerk of the first piece
        for x in (sd, sdd, j):
            x[rest] = 0.0
        shape = ta.shape
        return s.reshape(shape), sd.reshape(shape), sdd.reshape(shape), j.reshape(shape)

    def derivatives_reference(
        self, t: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`derivatives` from the definition: the window integral of the
        base scaling and differences of its values (slower; the reference)."""
        ta = np.asarray(t, dtype=np.float64)
        flat = ta.reshape(-1)
        w = self.window
        s_now, sd_now, sdd_now = self.base.evaluate(flat)
        s_old, sd_old, sdd_old = self.base.evaluate(flat - w)
        s = s_old + self._window_integral(flat, s_old) / w
        s = np.clip(s, self._s0, self._s1)
        sd = np.maximum((s_now - s_old) / w, 0.0)
        sdd = (sd_now - sd_old) / w
        sddd = (sdd_now - sdd_old) / w
        before, after = flat <= 0.0, flat >= self.duration
        s[before], s[after] = self._s0, self._s1
        rest = (flat < 0.0) | after  # at t = 0 the jerk of the first piece
        for x in (sd, sdd, sddd):
            x[rest] = 0.0
        shape = ta.shape
        return s.reshape(shape), sd.reshape(shape), sdd.reshape(shape), sddd.reshape(shape)

    def evaluate(self, t: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``s(t)``, ``ṡ(t)``, ``s̈(t)`` at times ``t`` (as :meth:`TimeScaling.evaluate`)."""
        s, sd, sdd, _ = self.derivatives(t)
        return s, sd, sdd

    def time_at(self, s: Any) -> np.ndarray:
        """Inverse of ``s_f(t)``: the first time the parameter reaches ``s`` (s).

        The cubic piece holding ``s`` is found among the :attr:`knots`, then
        safeguarded Newton steps on that cubic (bisection when a step leaves
        the bracket) converge to rounding.
        """
        sa = np.clip(np.asarray(s, dtype=np.float64), self._s0, self._s1)
        out = np.empty(sa.size)
        full = sa.reshape(-1)
        first, last = full <= self._s0, full >= self._s1
        inner = ~(first | last)
        # the ends are reached at 0 and at the duration (at rest, where Newton
        # would converge only linearly): no iteration for them
        out[first], out[last] = 0.0, self.duration
        flat = full[inner]
        mid, sm, sdm, sddm, s3m = self._pieces()
        if self._knot_s is None:
            self._knot_s = self.derivatives(self.knots)[0]
        ks = self._knot_s
        i = np.clip(np.searchsorted(ks, flat, side="left") - 1, 0, ks.size - 2)
        lo, hi = self.knots[i].copy(), self.knots[i + 1].copy()
        m, c0, c1, c2, c3 = mid[i], sm[i], sdm[i], 0.5 * sddm[i], s3m[i] / 6.0
        with np.errstate(divide="ignore", invalid="ignore"):  # secant start in the bracket
            f = (flat - ks[i]) / (ks[i + 1] - ks[i])
        x = lo + np.where(np.isfinite(f), np.clip(f, 0.0, 1.0), 0.5) * (hi - lo)
        for _ in range(30 if flat.size else 0):
            dt = x - m
            r = c0 + dt * (c1 + dt * (c2 + dt * c3)) - flat
            fd = c1 + dt * (2.0 * c2 + 3.0 * dt * c3)
            lo = np.where(r < 0, x, lo)
            hi = np.where(r > 0, x, hi)
            with np.errstate(divide="ignore", invalid="ignore"):
                xn = x - r / fd
            bad = ~np.isfinite(xn) | (xn < lo) | (xn > hi)
            xn = np.where(bad, 0.5 * (lo + hi), xn)
            done = np.abs(xn - x) <= 1e-14 * self.duration
            x = xn
            if done.all():
                break
        out[inner] = x
        return out.reshape(sa.shape)

    def __repr__(self) -> str:
        return (
            f"SmoothedTimeScaling(K={self.base.gridpoints.size}, window={self.window:.4g} s, "
            f"duration={self.duration:.4f} s)"
        )


def path_knots(path: Any) -> np.ndarray | None:
    """The path parameters between which ``path`` is one polynomial
    (``breakpoints``, else ``ss_waypoints``), or None when unknown."""
    k = getattr(path, "breakpoints", None)
    if k is None:
        k = getattr(path, "ss_waypoints", None)
    return None if k is None else np.asarray(k, dtype=np.float64).reshape(-1)


def path_third_derivative(path: Any, s: Any) -> np.ndarray:
    """``q⁽³⁾(s)`` of a geometric path, (M, nq) for (M,) ``s``.

    Every path class of this package (and toppra's splines) is a polynomial
    of degree ≤ 3 between its :func:`path_knots`, so ``q''`` is linear on a
    span and ``q⁽³⁾`` its slope, computed exactly (up to rounding) from two
    ``path(·, 2)`` evaluations inside the span. For a path without known
    knots it is a central difference of ``q''`` (step 1e-5 of the interval).
    """
    flat = np.asarray(s, dtype=np.float64).reshape(-1)
    s0, s1 = (float(x) for x in path.path_interval)
    knots = path_knots(path)
    if knots is None or knots.size < 2:
        h = 1e-5 * (s1 - s0)
        a = np.clip(flat - h, s0, s1)
        b = np.clip(flat + h, s0, s1)
        d2a = np.asarray(path(a, 2), dtype=np.float64).reshape(flat.size, -1)
        d2b = np.asarray(path(b, 2), dtype=np.float64).reshape(flat.size, -1)
        return (d2b - d2a) / np.where(b > a, b - a, 1.0)[:, None]
    knots = np.unique(np.clip(np.concatenate(([s0], knots, [s1])), s0, s1))
    span = np.clip(np.searchsorted(knots, flat, side="right") - 1, 0, knots.size - 2)
    used, inv = np.unique(span, return_inverse=True)
    ka, kb = knots[used], knots[used + 1]
    pa, pb = ka + 0.25 * (kb - ka), ka + 0.75 * (kb - ka)
    n = used.size
    d2 = np.asarray(path(np.concatenate((pa, pb)), 2), dtype=np.float64).reshape(2, n, -1)
    slope = (d2[1] - d2[0]) / (pb - pa)[:, None]
    return slope[inv.reshape(-1)]


def _jsonable(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    if isinstance(x, Mapping):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    return x


def _matrix(x: Any, n: int | None, name: str, rows: int) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 2 or a.shape[0] != rows or (n is not None and a.shape[1] != n):
        want = f"({rows}, {n if n is not None else 'nq'})"
        raise InvalidInputError(f"{name} must have shape {want}, got {a.shape}")
    return a


@dataclass(eq=False)
class Trajectory:
    """A joint trajectory sampled in time.

    Attributes
    ----------
    t : (N,) float64
        Sample times, s, strictly increasing, ``t[0] == 0`` for retimed output.
    q, qd, qdd : (N, nq) float64
        Joint positions (rad), velocities (rad/s), accelerations (rad/s²).
    tau : (N, nq) float64
        Nominal joint torques ``RNEA(q, qd, qdd)`` of the model, N·m.
    joint_names : list of str
    limits : dict
        The limits the trajectory was timed against: ``velocity`` (rad/s),
        ``acceleration`` (rad/s²), ``torque`` (N·m or None) as (nq,) lists,
        the scale factors, and the tightened limits handed to the solver.
    metrics : dict
        Filled by :func:`~hevc_otpa.retiming.retime`: ``duration``,
        ``peak_velocity_ratio`` / ``peak_acceleration_ratio`` /
        ``peak_torque_ratio`` (per joint, peak ``|x| / limit``) and their
        ``*_max``, ``energy`` (J, ``∫ |τᵀ q̇| dt``), tightening diagnostics.
    stages : dict
        Seconds spent per pipeline stage.
    waypoint_times : (W,) float64 or None
        Time (s) at which each input waypoint is passed.
    path : toppra AbstractGeometricPath or None
        The geometric path ``q(s)`` the trajectory was timed from.
    scaling : TimeScaling, SmoothedTimeScaling or None
        ``s(t)``; with :attr:`path` it makes :meth:`sample` exact.
    qddd : (N, nq) float64 or None
        Joint jerks (rad/s³) at the samples when the timing is jerk-limited
        (a :class:`SmoothedTimeScaling`): the analytic
        ``q⁽³⁾ ṡ³ + 3 q'' ṡ s̈ + q' s⃛`` (the right-hand value at a knot).
        See :attr:`jerk`.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    joint_names: list[str]
    limits: dict = field(default_factory=dict)
    metrics: dict = field(default_factory=dict)
    stages: dict = field(default_factory=dict)
    waypoint_times: np.ndarray | None = None
    path: Any = None
    scaling: Any = None
    qddd: np.ndarray | None = None

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=np.float64).reshape(-1)
        if t.size < 1 or not np.isfinite(t).all():
            raise InvalidInputError("t must be a non-empty finite (N,) array")
        if t.size > 1 and np.any(np.diff(t) <= 0):
            raise InvalidInputError("t must be strictly increasing")
        self.t = t
        n = len(self.joint_names) if self.joint_names is not None else None
        self.q = _matrix(self.q, n, "q", t.size)
        nq = self.q.shape[1]
        self.qd = _matrix(self.qd, nq, "qd", t.size)
        self.qdd = _matrix(self.qdd, nq, "qdd", t.size)
        self.tau = _matrix(self.tau, nq, "tau", t.size)
        self.joint_names = (
            [f"joint{i + 1}" for i in range(nq)]
            if self.joint_names is None
            else [str(j) for j in self.joint_names]
        )
        if self.waypoint_times is not None:
            self.waypoint_times = np.asarray(self.waypoint_times, dtype=np.float64).reshape(-1)
        if self.qddd is not None:
            self.qddd = _matrix(self.qddd, nq, "qddd", t.size)

    # ------------------------------------------------------------------

    @property
    def nq(self) -> int:
        """Number of joints."""
        return int(self.q.shape[1])

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]``, s."""
        return float(self.t[-1] - self.t[0])

    def __len__(self) -> int:
        return int(self.t.size)

    @property
    def jerk(self) -> np.ndarray:
        """(N, nq) joint jerk at the samples, rad/s³.

        :attr:`qddd` when the trajectory carries it (jerk-limited timing);
        otherwise the finite difference of :attr:`qdd` over each sample
        interval (row k: ``(qdd[k+1] - qdd[k]) / (t[k+1] - t[k])``, the last
        row repeats the one before) — what a controller stepping at the
        sample rate sees when the accelerations jump.
        """
        if self.qddd is not None:
            return self.qddd
        if self.t.size < 2:
            return np.zeros_like(self.qdd)
        d = np.diff(self.qdd, axis=0) / np.diff(self.t)[:, None]
        return np.vstack((d, d[-1:]))

    def sample_jerk(self, times: Any) -> np.ndarray:
        """Joint jerk (rad/s³) at arbitrary ``times`` (s): (M, nq), or (nq,) for a scalar.

        Exact (``q⁽³⁾ ṡ³ + 3 q'' ṡ s̈ + q' s⃛``, the right-hand value at a
        knot) when the trajectory carries its :attr:`path` and a jerk-limited
        :attr:`scaling` (one with ``derivatives``); otherwise the slope of
        the linearly interpolated accelerations between the samples.
        """
        ta = np.asarray(times, dtype=np.float64)
        scalar = ta.ndim == 0
        flat = ta.reshape(-1)
        if not np.isfinite(flat).all():
            raise InvalidInputError("times must be finite")
        if self.path is not None and hasattr(self.scaling, "derivatives"):
            s, sd, sdd, sddd = self.scaling.derivatives(flat - self.t[0])
            d1 = np.asarray(self.path(s, 1), dtype=np.float64).reshape(flat.size, self.nq)
            d2 = np.asarray(self.path(s, 2), dtype=np.float64).reshape(flat.size, self.nq)
            d3 = path_third_derivative(self.path, s)
            j = d3 * (sd**3)[:, None] + 3.0 * d2 * (sd * sdd)[:, None] + d1 * sddd[:, None]
        elif self.t.size < 2:
            j = np.zeros((flat.size, self.nq))
        else:
            inside = (flat >= self.t[0]) & (flat <= self.t[-1])
            i = np.clip(np.searchsorted(self.t, flat, side="right") - 1, 0, self.t.size - 2)
            j = (self.qdd[i + 1] - self.qdd[i]) / (self.t[i + 1] - self.t[i])[:, None]
            j[~inside] = 0.0
        return j[0] if scalar else j

    def sample(self, times: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, velocities and accelerations at arbitrary ``times`` (s).

        Exact (``q(s(t))``, ``q'(s) ṡ``, ``q''(s) ṡ² + q'(s) s̈``) when the
        trajectory carries its geometric :attr:`path` and :attr:`scaling`;
        otherwise a cubic Hermite interpolation of the samples (``q`` from
        ``q, qd``, ``qd`` from ``qd, qdd``) and linear ``qdd``, which
        reproduces the stored samples at their times. Times outside
        ``[t[0], t[-1]]`` hold the end state at rest.

        Parameters
        ----------
        times : float or (M,) array-like

        Returns
        -------
        q, qd, qdd : (M, nq) float64, or (nq,) for a scalar time
        """
        ta = np.asarray(times, dtype=np.float64)
        scalar = ta.ndim == 0
        flat = ta.reshape(-1)
        if not np.isfinite(flat).all():
            raise InvalidInputError("times must be finite")
        if self.path is not None and self.scaling is not None:
            s, sd, sdd = self.scaling.evaluate(flat - self.t[0])
            p = np.asarray(self.path(s, 0), dtype=np.float64).reshape(flat.size, self.nq)
            dp = np.asarray(self.path(s, 1), dtype=np.float64).reshape(flat.size, self.nq)
            ddp = np.asarray(self.path(s, 2), dtype=np.float64).reshape(flat.size, self.nq)
            q, qd = p, dp * sd[:, None]
            qdd = ddp * (sd * sd)[:, None] + dp * sdd[:, None]
        else:
            q, qd, qdd = self._interpolate(flat)
        if scalar:
            return q[0], qd[0], qdd[0]
        return q, qd, qdd

    def _interpolate(self, tt: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n = self.t.size
        if n == 1:
            z = np.zeros((tt.size, self.nq))
            return np.repeat(self.q, tt.size, axis=0), z, z.copy()
        inside = (tt >= self.t[0]) & (tt <= self.t[-1])
        tc = np.clip(tt, self.t[0], self.t[-1])
        i = np.clip(np.searchsorted(self.t, tc, side="right") - 1, 0, n - 2)
        h = (self.t[i + 1] - self.t[i])[:, None]
        x = ((tc - self.t[i])[:, None]) / h

        def hermite(y: np.ndarray, dy: np.ndarray) -> np.ndarray:
            x2, x3 = x * x, x * x * x
            return (
                (2 * x3 - 3 * x2 + 1) * y[i]
                + (x3 - 2 * x2 + x) * h * dy[i]
                + (-2 * x3 + 3 * x2) * y[i + 1]
                + (x3 - x2) * h * dy[i + 1]
            )

        q = hermite(self.q, self.qd)
        qd = hermite(self.qd, self.qdd)
        qdd = (1 - x) * self.qdd[i] + x * self.qdd[i + 1]
        qd[~inside] = 0.0
        qdd[~inside] = 0.0
        return q, qd, qdd

    # ------------------------------------------------------------------
    # Export / import
    # ------------------------------------------------------------------

    def to_dict(self) -> dict:
        """A JSON-serialisable dict of the samples, names, limits, metrics and times."""
        return {
            "joint_names": list(self.joint_names),
            "units": {"t": "s", **{k: u for k, u in _CSV_FIELDS}},
            "t": self.t.tolist(),
            "q": self.q.tolist(),
            "qd": self.qd.tolist(),
            "qdd": self.qdd.tolist(),
            "tau": self.tau.tolist(),
            "duration": self.duration,
            "limits": _jsonable(self.limits),
            "metrics": _jsonable(self.metrics),
            "stages": _jsonable(self.stages),
            "waypoint_times": None if self.waypoint_times is None else self.waypoint_times.tolist(),
            **({} if self.qddd is None else {"qddd": self.qddd.tolist()}),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Trajectory:
        """Inverse of :meth:`to_dict` (the geometric path is not stored)."""
        try:
            return cls(
                t=d["t"],
                q=d["q"],
                qd=d["qd"],
                qdd=d["qdd"],
                tau=d["tau"],
                joint_names=list(d["joint_names"]),
                limits=dict(d.get("limits") or {}),
                metrics=dict(d.get("metrics") or {}),
                stages=dict(d.get("stages") or {}),
                waypoint_times=d.get("waypoint_times"),
                qddd=d.get("qddd"),
            )
        except KeyError as exc:
            raise InvalidInputError(f"trajectory dict is missing key {exc}") from exc

    def to_json(self, path: str | Path) -> None:
        """Write :meth:`to_dict` as JSON (non-finite numbers as ``Infinity``/``NaN``)."""
        Path(path).write_text(json.dumps(self.to_dict(), indent=1))

    @classmethod
    def from_json(cls, path: str | Path) -> Trajectory:
        """Read a file written by :meth:`to_json`."""
        return cls.from_dict(json.loads(Path(path).read_text()))

    def to_csv(self, path: str | Path) -> None:
        """Write one row per sample: ``t [s]``, then ``q_<joint> [rad]``,
        ``qd_<joint> [rad/s]``, ``qdd_<joint> [rad/s^2]``, ``tau_<joint> [N*m]``
        (full float64 precision)."""
        header = ["t [s]"] + [
            f"{k}_{name} [{unit}]" for k, unit in _CSV_FIELDS for name in self.joint_names
        ]
        data = np.column_stack([self.t, self.q, self.qd, self.qdd, self.tau])
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(header)
            for row in data:
                w.writerow([repr(float(v)) for v in row])

    @classmethod
    def from_csv(cls, path: str | Path) -> Trajectory:
        """Read a file written by :meth:`to_csv` (samples and joint names only)."""
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
        if not rows:
            raise InvalidInputError(f"{path}: empty CSV")
        header, body = rows[0], rows[1:]
        ncol = len(header) - 1
        if ncol <= 0 or ncol % 4 or header[0].split(" ")[0] != "t":
            raise InvalidInputError(f"{path}: not a trajectory CSV (header {header[:3]}...)")
        nq = ncol // 4
        names = [h.split(" ")[0][2:] for h in header[1 : 1 + nq]]
        data = np.array(body, dtype=np.float64).reshape(len(body), ncol + 1)
        cols = [data[:, 1 + k * nq : 1 + (k + 1) * nq] for k in range(4)]
        return cls(data[:, 0], cols[0], cols[1], cols[2], cols[3], joint_names=names)

    def to_joint_trajectory(self) -> dict:
        """The trajectory shaped like ROS ``trajectory_msgs/JointTrajectory``.

        Returns
        -------
        dict
            ``{"joint_names": [...], "points": [{"positions", "velocities",
            "accelerations", "effort", "time_from_start": {"secs", "nsecs"}}, ...],
            "units": {...}}``. ``time_from_start`` is rounded to the nanosecond.
        """
        points = []
        for k in range(self.t.size):
            ns = int(round((self.t[k] - self.t[0]) * 1e9))
            points.append(
                {
                    "positions": self.q[k].tolist(),
                    "velocities": self.qd[k].tolist(),
                    "accelerations": self.qdd[k].tolist(),
                    "effort": self.tau[k].tolist(),
                    "time_from_start": {"secs": ns // 1_000_000_000, "nsecs": ns % 1_000_000_000},
                }
            )
        return {
            "joint_names": list(self.joint_names),
            "points": points,
            "units": dict(JOINT_TRAJECTORY_UNITS),
        }

    @classmethod
    def from_joint_trajectory(cls, msg: Mapping[str, Any]) -> Trajectory:
        """Inverse of :meth:`to_joint_trajectory` (missing fields become zeros)."""
        names = list(msg["joint_names"])
        pts: Sequence[Mapping[str, Any]] = msg["points"]
        nq = len(names)

        def col(key: str) -> np.ndarray:
            return np.array([p.get(key) or [0.0] * nq for p in pts], dtype=np.float64).reshape(
                len(pts), nq
            )

        t = np.array(
            [p["time_from_start"]["secs"] + 1e-9 * p["time_from_start"]["nsecs"] for p in pts]
        )
        return cls(
            t, col("positions"), col("velocities"), col("accelerations"), col("effort"), names
        )

    def __repr__(self) -> str:
        ratios = ", ".join(
            f"{k}={self.metrics[f'peak_{k}_ratio_max']:.3f}"
            for k in ("velocity", "acceleration", "torque")
            if isinstance(self.metrics.get(f"peak_{k}_ratio_max"), (int, float))
            and math.isfinite(self.metrics[f"peak_{k}_ratio_max"])
        )
        return (
            f"Trajectory(nq={self.nq}, samples={self.t.size}, duration={self.duration:.4f} s"
            + (f", peak ratios: {ratios}" if ratios else "")
            + ")"
        )
