"""Tracking: computed-torque control of a simulated, imperfectly known arm (paper §12).

:func:`track` runs a :class:`~hevc_otpa.trajectory.Trajectory` on a
simulated "real arm" — a copy of the robot's Pinocchio model whose link
masses and rotational inertias are perturbed by a seeded random factor —
under the paper's computed-torque law evaluated with the **nominal** model:

``τ = M(θ)(θ̈_d + K_d (θ̇_d − θ̇) + K_p (θ_d − θ)) + C(θ, θ̇)θ̇ + G(θ)``

(one ``pin.rnea(q, q̇, a_cmd)`` call, which is exactly that expression).

Simulation
----------
- The controller runs at the trajectory's sample times (or every ``dt``
  seconds) with a zero-order hold: the commanded torque is constant over a
  control period.
- The applied torque is ``clip(τ + noise, −effort, +effort)``; ``noise`` is
  seeded Gaussian, ``torque_noise`` its standard deviation in **N·m** (scalar
  or per joint), drawn once per control period.
- The plant integrates ``θ̈ = ABA_real(θ, θ̇, τ)`` with classic RK4 using
  ``substeps`` steps per control period (default: steps of at most 0.5 ms,
  i.e. 2 substeps at 1 kHz). Joint limits are not modelled.
- The plant starts exactly on the desired initial state.

With ``model_error = 0`` the remaining error comes from the zero-order hold
(the commanded acceleration lags the desired one within each period, an
error of order ``dt × jerk``) and RK4's truncation; it shrinks with the
control period (see ``tests/test_control.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from .errors import InvalidInputError
from .trajectory import Trajectory

__all__ = [
    "ComputedTorque",
    "TrackingResult",
    "perturbed_model",
    "track",
]

#: Default proportional gain, 1/s² (natural frequency 20 rad/s ≈ 3.2 Hz).
DEFAULT_KP = 400.0


@dataclass(frozen=True)
class ComputedTorque:
    """Computed-torque (inverse-dynamics) controller with nominal-model feedforward.

    Parameters
    ----------
    kp : float or (nq,) array-like
        Proportional gain of the error dynamics ``ë + K_d ė + K_p e = 0``,
        1/s² (default 400: ω_n = 20 rad/s).
    kd : float or (nq,) array-like, optional
        Derivative gain, 1/s; default ``2 √kp`` (critically damped).
    """

    kp: Any = DEFAULT_KP
    kd: Any = None

    def gains(self, nq: int) -> tuple[np.ndarray, np.ndarray]:
        """``(kp, kd)`` as ``(nq,)`` arrays (validated: finite, kp > 0, kd >= 0)."""
        try:
            kp = np.broadcast_to(np.asarray(self.kp, dtype=np.float64), (nq,)).copy()
            kd = (
                2.0 * np.sqrt(np.maximum(kp, 0.0))
                if self.kd is None
                else np.broadcast_to(np.asarray(self.kd, dtype=np.float64), (nq,)).copy()
            )
        except ValueError as exc:
            raise InvalidInputError(
                f"kp and kd must be scalars or ({nq},) arrays, got {self.kp!r}, {self.kd!r}"
            ) from exc
        if not (np.isfinite(kp).all() and np.isfinite(kd).all()) or np.any(kp <= 0):
            raise InvalidInputError(f"kp must be positive and finite, got {kp.tolist()}")
        if np.any(kd < 0):
            raise InvalidInputError(f"kd must be >= 0, got {kd.tolist()}")
        return kp, kd

    def torque(
        self,
        model: Any,
        data: Any,
        q: np.ndarray,
        qd: np.ndarray,
        q_des: np.ndarray,
        qd_des: np.ndarray,
        qdd_des: np.ndarray,
    ) -> np.ndarray:
        """The control law with ``model`` as the nominal model: ``(nq,)`` N·m."""
        kp, kd = self.gains(model.nv)
        a_cmd = qdd_des + kd * (qd_des - qd) + kp * (q_des - q)
        return pin.rnea(model, data, q, qd, a_cmd)


def perturbed_model(model: Any, model_error: float, seed: Any = 0) -> tuple[Any, np.ndarray]:
    """A copy of ``model`` with each body's inertia scaled by a seeded factor.

    For every joint body ``i`` a factor ``f_i ~ U[1 − model_error, 1 + model_error]``
    multiplies its mass and its rotational inertia about the centre of mass
    (the centre of mass is kept): a density error of the link.

    Returns
    -------
    (pin.Model, (njoints - 1,) float64)
        The perturbed model and the factors.
    """
    e = float(model_error)
    if not math.isfinite(e) or not 0.0 <= e < 1.0:
        raise InvalidInputError(f"model_error must be in [0, 1), got {model_error!r}")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    real = pin.Model(model)
    factors = rng.uniform(1.0 - e, 1.0 + e, size=model.njoints - 1)
    for i in range(1, model.njoints):
        inert = model.inertias[i]
        f = float(factors[i - 1])
        real.inertias[i] = pin.Inertia(
            inert.mass * f, np.array(inert.lever), np.array(inert.inertia) * f
        )
    return real, factors


@dataclass(eq=False)
class TrackingResult:
    """Outcome of :func:`track`.

    Attributes
    ----------
    t : (N,) float64
        Control instants, s.
    q, qd : (N, nq) float64
        Simulated joint positions (rad) and velocities (rad/s) at ``t``.
    tau : (N, nq) float64
        Applied (noisy, saturated) torque held over ``[t_k, t_{k+1})``, N·m.
    q_desired : (N, nq) float64
    ee, ee_desired : (N, 3) float64
        Actual and desired end-effector positions, m (world frame).
    ee_acceleration : (N, 3) float64
        Linear acceleration of the simulated end-effector frame origin, m/s².
    ee_error_rms, ee_error_max : float
        RMS / max over samples of ``‖ee − ee_desired‖``, m.
    final_error : float
        ``‖ee[-1] − ee_desired[-1]‖`` at the end of the trajectory, m.
    joint_error_rms, joint_error_max : float
        RMS / max over samples of ``‖q − q_desired‖`` (Euclidean over joints), rad.
    energy : float
        ``∫ |τᵀ θ̇| dt`` of the applied torque on the simulated motion, J
        (integrated at the RK4 stages).
    max_ee_acceleration : float
        Max ``‖ee_acceleration‖``, m/s².
    saturation_fraction : float
        Fraction of control periods in which at least one joint torque was clipped.
    effort_limit : (nq,) float64
        The saturation limits used, N·m.
    mass_factors : (njoints - 1,) float64
        The plant's inertia factors (see :func:`perturbed_model`).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    q_desired: np.ndarray
    ee: np.ndarray
    ee_desired: np.ndarray
    ee_acceleration: np.ndarray
    ee_error_rms: float
    ee_error_max: float
    final_error: float
    joint_error_rms: float
    joint_error_max: float
    energy: float
    max_ee_acceleration: float
    saturation_fraction: float
    effort_limit: np.ndarray
    mass_factors: np.ndarray
    info: dict = field(default_factory=dict)

    @property
    def ee_error(self) -> np.ndarray:
        """(N,) ``‖ee − ee_desired‖`` per sample, m."""
        return np.linalg.norm(self.ee - self.ee_desired, axis=1)

    def plot(self, path: str | Path) -> Path:
        """Write a PNG: EE tracking error over time and |τ| / effort limit per joint."""
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        ax1.plot(self.t, 1e3 * self.ee_error)
        ax1.set_ylabel("EE error (mm)")
        ax1.grid(True)
        ratio = np.abs(self.tau) / self.effort_limit
        for j in range(ratio.shape[1]):
            ax2.plot(self.t, ratio[:, j], label=f"j{j + 1}")
        ax2.axhline(1.0, color="k", ls="--", lw=1)
        ax2.set_ylabel("|τ| / effort limit")
        ax2.set_xlabel("t (s)")
        ax2.legend(ncol=4, fontsize=7)
        ax2.grid(True)
        fig.tight_layout()
        out = Path(path)
        fig.savefig(out, dpi=100)
        plt.close(fig)
        return out

    def __repr__(self) -> str:
        return (
            f"TrackingResult(samples={self.t.size}, ee_error_rms={self.ee_error_rms:.3e} m, "
            f"ee_error_max={self.ee_error_max:.3e} m, final_error={self.final_error:.3e} m, "
            f"energy={self.energy:.3f} J, saturation={self.saturation_fraction:.3f})"
        )


def track(
    robot: Any,
    traj: Trajectory,
    controller: ComputedTorque | None = None,
    *,
    model_error: float = 0.1,
    torque_noise: Any = 0.0,
    seed: Any = 0,
    dt: float | None = None,
    substeps: int | None = None,
) -> TrackingResult:
    """Simulate computed-torque tracking of ``traj`` on a perturbed copy of ``robot``.

    Parameters
    ----------
    robot : hevc_otpa.Robot
        The nominal model (used by the controller and for kinematics).
    traj : Trajectory
        Desired motion; ``traj.joint_names`` must match the robot's.
    controller : ComputedTorque, optional
        Default ``ComputedTorque()`` (kp = 400, kd = 40).
    model_error : float
        Relative inertia error of the plant, in [0, 1) (see :func:`perturbed_model`).
    torque_noise : float or (nq,) array-like
        Standard deviation of additive Gaussian torque noise, N·m, per control period.
    seed : int or numpy Generator
        Seeds the model perturbation and the noise.
    dt : float, optional
        Control period, s; default: the trajectory's own samples (then its
        stored ``q, qd, qdd`` are the references), otherwise the references
        come from :meth:`Trajectory.sample`.
    substeps : int, optional
        RK4 steps per control period; default ``ceil(period / 0.5 ms)``.

    Returns
    -------
    TrackingResult
    """
    if not isinstance(traj, Trajectory):
        raise InvalidInputError(f"traj must be a Trajectory, got {type(traj).__name__}")
    nq = robot.nq
    if traj.nq != nq:
        raise InvalidInputError(f"traj has {traj.nq} joints, the robot has nq = {nq}")
    if list(traj.joint_names) != list(robot.joint_names):
        raise InvalidInputError(
            f"traj joint names {traj.joint_names} differ from the robot's {robot.joint_names}"
        )
    ctrl = ComputedTorque() if controller is None else controller
    if not isinstance(ctrl, ComputedTorque):
        raise InvalidInputError(f"controller must be a ComputedTorque, got {type(ctrl).__name__}")
    kp, kd = ctrl.gains(nq)
    if dt is None:
        t = traj.t - traj.t[0]
        q_des, qd_des, qdd_des = traj.q, traj.qd, traj.qdd
    else:
        dtf = float(dt)
        if not math.isfinite(dtf) or dtf <= 0:
            raise InvalidInputError(f"dt must be a positive finite number, got {dt!r}")
        n = max(1, int(math.ceil(traj.duration / dtf - 1e-9)))
        t = np.linspace(0.0, traj.duration, n + 1)
        q_des, qd_des, qdd_des = traj.sample(t + traj.t[0])
    if t.size < 2:
        raise InvalidInputError("traj must have at least 2 samples to track")
    periods = np.diff(t)
    if substeps is None:
        subs = np.maximum(1, np.ceil(periods / 5e-4 - 1e-9)).astype(int)
    else:
        if isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer)):
            raise InvalidInputError(f"substeps must be an int >= 1, got {substeps!r}")
        if substeps < 1:
            raise InvalidInputError(f"substeps must be >= 1, got {substeps}")
        subs = np.full(periods.size, int(substeps))
    try:
        noise_std = np.broadcast_to(np.asarray(torque_noise, dtype=np.float64), (nq,)).copy()
    except ValueError as exc:
        raise InvalidInputError(
            f"torque_noise must be a scalar or ({nq},) array, got {torque_noise!r}"
        ) from exc
    if not np.isfinite(noise_std).all() or np.any(noise_std < 0):
        raise InvalidInputError(f"torque_noise must be finite and >= 0, got {torque_noise!r}")
    effort = np.asarray(robot.effort_limit, dtype=np.float64).copy()
    if np.any(~(effort > 0)):
        raise InvalidInputError(f"robot.effort_limit must be positive, got {effort.tolist()}")

    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    nominal = robot.model
    nd = nominal.createData()
    real, factors = perturbed_model(nominal, model_error, rng)
    rd = real.createData()
    N = t.size
    noise = (
        rng.normal(0.0, 1.0, size=(N, nq)) * noise_std
        if np.any(noise_std > 0)
        else np.zeros((N, nq))
    )

    Q = np.empty((N, nq))
    V = np.empty((N, nq))
    TAU = np.empty((N, nq))
    A = np.empty((N, nq))
    saturated = np.zeros(N, dtype=bool)
    q = np.array(q_des[0], dtype=np.float64)
    v = np.array(qd_des[0], dtype=np.float64)
    energy = 0.0
    rnea, aba = pin.rnea, pin.aba
    for k in range(N):
        a_cmd = qdd_des[k] + kd * (qd_des[k] - v) + kp * (q_des[k] - q)
        tau = rnea(nominal, nd, q, v, a_cmd) + noise[k]
        clipped = np.clip(tau, -effort, effort)
        saturated[k] = bool(np.any(clipped != tau))
        Q[k], V[k], TAU[k] = q, v, clipped
        a1 = aba(real, rd, q, v, clipped)
        A[k] = a1
        if k == N - 1:
            break
        h = periods[k] / subs[k]
        for sub in range(subs[k]):
            if sub:
                a1 = aba(real, rd, q, v, clipped)
            v2 = v + 0.5 * h * a1
            q2 = q + 0.5 * h * v
            a2 = aba(real, rd, q2, v2, clipped)
            v3 = v + 0.5 * h * a2
            q3 = q + 0.5 * h * v2
            a3 = aba(real, rd, q3, v3, clipped)
            v4 = v + h * a3
            q4 = q + h * v3
            a4 = aba(real, rd, q4, v4, clipped)
            # |τᵀθ̇| with RK4's stage weights (Simpson's rule on the step).
            energy += (h / 6.0) * (
                abs(clipped @ v)
                + 2.0 * abs(clipped @ v2)
                + 2.0 * abs(clipped @ v3)
                + abs(clipped @ v4)
            )
            q = q + (h / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4)
            v = v + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)

    # Kinematics of the simulated and the desired motion.
    fid = robot.ee_frame_id
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    ee = np.empty((N, 3))
    ee_acc = np.empty((N, 3))
    ee_des = np.empty((N, 3))
    fk, upd, facc = (
        pin.forwardKinematics,
        pin.updateFramePlacement,
        pin.getFrameClassicalAcceleration,
    )
    for k in range(N):
        fk(real, rd, Q[k], V[k], A[k])
        ee[k] = upd(real, rd, fid).translation
        ee_acc[k] = facc(real, rd, fid, lwa).linear
        fk(nominal, nd, q_des[k])
        ee_des[k] = upd(nominal, nd, fid).translation

    err = np.linalg.norm(ee - ee_des, axis=1)
    jerr = np.linalg.norm(Q - q_des, axis=1)
    return TrackingResult(
        t=t,
        q=Q,
        qd=V,
        tau=TAU,
        q_desired=np.array(q_des, dtype=np.float64),
        ee=ee,
        ee_desired=ee_des,
        ee_acceleration=ee_acc,
        ee_error_rms=float(np.sqrt(np.mean(err * err))),
        ee_error_max=float(err.max()),
        final_error=float(err[-1]),
        joint_error_rms=float(np.sqrt(np.mean(jerr * jerr))),
        joint_error_max=float(jerr.max()),
        energy=float(energy),
        max_ee_acceleration=float(np.linalg.norm(ee_acc, axis=1).max()),
        saturation_fraction=float(saturated[:-1].mean()),
        effort_limit=effort,
        mass_factors=factors,
        info={
            "kp": kp.tolist(),
            "kd": kd.tolist(),
            "model_error": float(model_error),
            "torque_noise": noise_std.tolist(),
            "substeps": int(subs.max()),
            "control_period": float(periods.mean()),
        },
    )
