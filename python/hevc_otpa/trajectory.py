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

__all__ = ["TimeScaling", "Trajectory", "JOINT_TRAJECTORY_UNITS"]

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
    scaling : TimeScaling or None
        ``s(t)``; with :attr:`path` it makes :meth:`sample` exact.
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
    scaling: TimeScaling | None = None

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
