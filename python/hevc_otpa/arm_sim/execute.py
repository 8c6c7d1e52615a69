"""The arm's real-time loop (paper §14, step 6; issue 14): execute a planned
trajectory among moving obstacles, monitor Δ and the torque, stop with jerk
limits and replan from rest.

:func:`execute` simulates, at 1 kHz, the plant of :func:`hevc_otpa.track`
(a copy of the robot's model with seeded inertia errors, integrated with
RK4 from ``ABA``) under the nominal-model computed-torque law, while a
monitor runs every ``control_period`` (20 ms by default):

1. **Monitor.** The remaining reference over ``[t, t + horizon]`` is cut in
   0.1 s windows; each window's reference samples (every 10 ms) are joined by
   joint-space chords and the chords are *certified* by the core
   (``certify_many``) at ``Δ + tracking_margin + chord`` against the
   obstacles' predicted sweep over that window (see
   :mod:`~hevc_otpa.arm_sim.obstacles`); ``chord`` bounds how far the curve
   strays from its chord (``Σ_j ρ_lj a_max,j h²/8``), so a certified window
   means the reference keeps the margin at every instant against every
   position the obstacle can take. The torque demanded over the last period
   is compared with the effort limits.
2. **Threat → stop.** On a threat the reference switches to a jerk-limited
   stop computed by Ruckig from the reference's current position, velocity
   and acceleration (velocity interface, target rest; the robot's velocity,
   acceleration and jerk limits — 7500 rad/s³ on the Panda). The stop is
   certified the same way (5 ms chords, against the static world and the
   sweeps over its duration); if it cannot be (an obstacle faster than the
   arm can brake), the arm still brakes and the event says so.
3. **Replan from rest.** From the threat on (while braking, from where the
   stop will end), then every ``retry_period`` until one is found, a
   certified continuation is sought: ``planner="rrt-connect"`` plans in the Rust core
   (certified RRT-Connect, iteration-capped so the result is deterministic)
   against the static scene plus the obstacles' sweep over
   ``plan_horizon``, then :func:`~hevc_otpa.smooth` (certified chord cover)
   and :func:`~hevc_otpa.retime` (velocity, acceleration, torque and jerk
   limits); the new trajectory starts at rest, so the joint is continuous
   in position, velocity and acceleration. ``planner="ompl"`` is the
   baseline: :func:`~hevc_otpa.plan_trajectory` from scratch with OMPL
   RRT-Connect. A continuation is adopted only if its first
   ``horizon + control_period`` seconds are certified against the sweeps
   predicted for the times it will run, and it starts once the stop has
   ended and the replan's latency has passed. Until then the arm stays at rest.

This is **v1: stop, then replan from rest** — always a certified state to
fall back on; no blending into a new trajectory while moving.

Latency and determinism
-----------------------
Planning takes wall-clock time the simulation must charge. With
``latency="deadline"`` (default) a replan is charged ``replan_deadline``
seconds of simulated time whatever it measured (recorded, flagged ``late``
when it exceeded the deadline): the same seed gives the same
:class:`Execution` (:meth:`Execution.same_as`). ``latency="measured"`` charges
the measured wall-clock latency (rounded up to a control period) and drops
continuations that missed the deadline: realistic, not reproducible.

Accounting
----------
The record holds, every millisecond, the plant state, the reference, the
applied and demanded torque, the obstacle positions and the *true* exact
clearance (static scene ∪ obstacles at their true poses, capped at
``record_cap``). A clearance below Δ is a violation; ≤ 0 a contact. It is
counted as **caused by the arm** when the arm was following a planned
trajectory at that instant, and as **unavoidable** when it was braking or at
rest (passive safety: the obstacle came to the arm).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import InvalidInputError, PlanningError
from .obstacles import ObstacleSet, combined_world

__all__ = ["MODES", "PLANNERS", "Event", "Execution", "execute", "stop_trajectory"]

#: the replanners: ours (smoothed and retimed, or the certified polyline timed
#: by Ruckig) and the from-scratch OMPL baseline
PLANNERS = ("rrt-connect", "rrt-connect-ruckig", "ompl")
#: reference modes recorded per tick
MODES = ("track", "stop", "hold")
TRACK, STOP, HOLD = 0, 1, 2
DT = 1e-3  # plant and reference rate, s
WINDOW = 0.1  # monitor window, s
MONITOR_STEP = 10  # ticks between monitored reference samples
STOP_STEP = 5  # ticks between certified stop samples
TORQUE_SHARE = 0.8  # share of the effort limit a Ruckig-timed continuation may use


@dataclass(frozen=True)
class Event:
    """One event of an execution.

    ``kind``: ``"threat"`` (predicted Δ violation: ``window`` start s,
    ``predicted_clearance`` m), ``"torque"`` (demand over the effort limits),
    ``"stop"`` (``duration`` s, ``certified``), ``"at-rest"``, ``"replan"``
    (``outcome``: "ok" or why not; ``latency``: wall-clock s from the start of
    the replan to the certified continuation, ``plan_s`` the planning part,
    the one charged as delay with ``latency="measured"``; ``late``),
    ``"resume"``, ``"goal"``, ``"violation"`` / ``"contact"`` (first true
    clearance below Δ / ≤ 0, with ``cause``), ``"failure"`` (``reason``).
    ``latency`` is wall-clock and is not compared by :meth:`Execution.same_as`.
    """

    t: float
    kind: str
    info: dict = field(default_factory=dict)
    latency: float | None = None


@dataclass(eq=False)
class Execution:
    """Record of :func:`execute` (arrays sampled every millisecond).

    Attributes
    ----------
    t : (N,) s
    q, qd : (N, nq) plant state (rad, rad/s)
    q_ref, qd_ref, qdd_ref : (N, nq) the reference the controller tracked
    tau, tau_demand : (N, nq) applied (saturated) and demanded torque, N·m
    mode : (N,) int8, index into :data:`MODES`
    clearance, clearance_static, clearance_moving : (N,) true exact
        clearance (m, capped at ``record_cap``) of the plant's configuration
        to the scene ∪ obstacles, the scene, the obstacles at their true poses
    obstacle_positions : (N, n_obstacles, 3) centres (NaN when absent)
    events : list of Event
    success : bool
        Goal reached, no contact, every step ≥ Δ.
    reason : str
        "goal", or why not ("contact", "violation", "timeout", ...).
    reached_goal : bool
    time_to_goal : float or None, s
    min_clearance : float, m
    contact, violation : bool
    arm_caused : bool
        A violation or contact while following a planned trajectory.
    unavoidable : bool
        Violations/contacts only while braking or at rest.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_ref: np.ndarray
    qd_ref: np.ndarray
    qdd_ref: np.ndarray
    tau: np.ndarray
    tau_demand: np.ndarray
    mode: np.ndarray
    clearance: np.ndarray
    clearance_static: np.ndarray
    clearance_moving: np.ndarray
    obstacle_positions: np.ndarray
    events: list
    success: bool
    reason: str
    reached_goal: bool
    time_to_goal: float | None
    min_clearance: float
    contact: bool
    violation: bool
    arm_caused: bool
    unavoidable: bool
    delta: float
    effort_limit: np.ndarray
    limits: dict
    info: dict = field(default_factory=dict)

    # ------------------------------------------------------------ summaries
    def events_of(self, kind: str) -> list[Event]:
        return [e for e in self.events if e.kind == kind]

    @property
    def replans(self) -> int:
        return len(self.events_of("replan"))

    @property
    def stops(self) -> int:
        return len(self.events_of("stop"))

    @property
    def replan_latencies(self) -> np.ndarray:
        """Wall-clock latency (s) of every replan attempt (threat-free ones included)."""
        return np.array([e.latency for e in self.events_of("replan")], dtype=np.float64)

    @property
    def continuation_latencies(self) -> np.ndarray:
        """Wall-clock seconds of the replans that produced a certified continuation."""
        return np.array(
            [e.latency for e in self.events_of("replan") if e.info.get("outcome") == "ok"],
            dtype=np.float64,
        )

    def same_as(self, other: Execution) -> bool:
        """Equal up to wall-clock fields (latencies): the determinism check."""
        arrays = (
            "t q qd q_ref qd_ref qdd_ref tau tau_demand mode clearance "
            "clearance_static clearance_moving obstacle_positions"
        ).split()
        for a in arrays:
            x, y = getattr(self, a), getattr(other, a)
            if x.shape != y.shape or not np.array_equal(x, y, equal_nan=True):
                return False
        ev = [(e.t, e.kind, _strip(e.info)) for e in self.events]
        ew = [(e.t, e.kind, _strip(e.info)) for e in other.events]
        return ev == ew and (self.success, self.reason) == (other.success, other.reason)

    def __repr__(self) -> str:
        ttg = "-" if self.time_to_goal is None else f"{self.time_to_goal:.2f} s"
        return (
            f"Execution(success={self.success}, reason={self.reason!r}, time_to_goal={ttg}, "
            f"min_clearance={self.min_clearance:.4f} m, stops={self.stops}, "
            f"replans={self.replans}, events={len(self.events)})"
        )

    # ------------------------------------------------------------ plot
    def plot(self, path: str | Path, title: str | None = None) -> Path:
        """PNG: true clearance (scene, obstacles, Δ), |τ|/limit per joint,
        reference speed and mode, with the events as vertical lines."""
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
        a1.plot(self.t, 1e3 * self.clearance_static, label="scene", lw=1)
        a1.plot(self.t, 1e3 * self.clearance_moving, label="moving obstacles", lw=1)
        a1.plot(self.t, 1e3 * self.clearance, "k", label="min", lw=1.5)
        a1.axhline(1e3 * self.delta, color="r", ls="--", lw=1, label="Δ")
        a1.set_ylabel("true clearance (mm)")
        a1.legend(fontsize=7, ncol=4)
        a1.grid(True)
        ratio = np.abs(self.tau_demand) / self.effort_limit
        for j in range(ratio.shape[1]):
            a2.plot(self.t, ratio[:, j], lw=0.8, label=f"j{j + 1}")
        a2.axhline(1.0, color="k", ls="--", lw=1)
        a2.set_ylabel("|τ demand| / limit")
        a2.legend(fontsize=6, ncol=7)
        a2.grid(True)
        a3.plot(self.t, np.linalg.norm(self.qd_ref, axis=1), label="‖q̇_ref‖ (rad/s)")
        a3.plot(self.t, self.mode, drawstyle="steps-post", label="mode (0 track, 1 stop, 2 hold)")
        a3.set_xlabel("t (s)")
        a3.legend(fontsize=7)
        a3.grid(True)
        colors = {
            "threat": "orange",
            "stop": "red",
            "replan": "purple",
            "resume": "green",
            "goal": "blue",
            "violation": "black",
            "contact": "black",
            "failure": "black",
        }
        for e in self.events:
            c = colors.get(e.kind)
            if c is None:
                continue
            for ax in (a1, a2, a3):
                ax.axvline(e.t, color=c, lw=0.8, alpha=0.6)
        a1.set_title(title or repr(self), fontsize=8)
        fig.tight_layout()
        out = Path(path)
        fig.savefig(out, dpi=100)
        plt.close(fig)
        return out


def _strip(info: dict) -> tuple:
    return tuple(sorted((k, repr(v)) for k, v in info.items() if k not in ("late", "plan_s")))


# ---------------------------------------------------------------- helpers
def _limits(robot: Any, jerk_limit: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    from ..retiming import default_acceleration_limit, resolve_jerk_limit

    v = np.asarray(robot.velocity_limit, dtype=np.float64)
    a = default_acceleration_limit(robot)
    j = resolve_jerk_limit(robot, jerk_limit)
    if j is None:
        j = 500.0 * a  # no datasheet value: a jerk bound reaching a_max in 2 ms
    return v, a, np.asarray(j, dtype=np.float64)


def stop_trajectory(
    q: Any, qd: Any, qdd: Any, vmax: Any, amax: Any, jmax: Any, *, synchronization: str = "time"
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Ruckig's jerk-limited stop from ``(q, qd, qdd)`` to rest, sampled
    every millisecond: ``(Q, V, A, duration)`` (the last sample at rest)."""
    import ruckig

    q, qd, qdd = (np.asarray(x, dtype=np.float64) for x in (q, qd, qdd))
    n = q.size
    inp = ruckig.InputParameter(n)
    inp.control_interface = ruckig.ControlInterface.Velocity
    inp.synchronization = {
        "time": ruckig.Synchronization.Time,
        "none": ruckig.Synchronization.No,
        "phase": ruckig.Synchronization.Phase,
    }[synchronization]
    inp.current_position = q.tolist()
    inp.current_velocity = qd.tolist()
    inp.current_acceleration = np.clip(qdd, -np.asarray(amax), np.asarray(amax)).tolist()
    inp.target_velocity = [0.0] * n
    inp.target_acceleration = [0.0] * n
    inp.max_velocity = np.asarray(vmax, dtype=np.float64).tolist()
    inp.max_acceleration = np.asarray(amax, dtype=np.float64).tolist()
    inp.max_jerk = np.asarray(jmax, dtype=np.float64).tolist()
    otg = ruckig.Ruckig(n)
    tr = ruckig.Trajectory(n)
    res = otg.calculate(inp, tr)
    if res not in (ruckig.Result.Working, ruckig.Result.Finished):
        raise PlanningError(f"ruckig could not compute a stop: {res}")
    dur = float(tr.duration)
    m = int(math.ceil(dur / DT - 1e-9))
    Q, V, A = np.empty((m + 1, n)), np.empty((m + 1, n)), np.empty((m + 1, n))
    for i in range(m + 1):
        p, v, a = tr.at_time(min(i * DT, dur))
        Q[i], V[i], A[i] = p, v, a
    V[-1] = 0.0
    A[-1] = 0.0
    return Q, V, A, dur


def _rest_to_rest(a, b, vmax, amax, jmax) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """a → b on the straight joint-space segment, rest to rest, sampled every
    ms: Ruckig's time-optimal jerk-limited profile of the segment parameter
    ``s ∈ [0, 1]`` (``q = a + s (b − a)``) under ``|ṡ| ≤ min_j v_j/|d_j|``
    and likewise for ``s̈``, ``s⃛``, so every joint keeps its limits."""
    import ruckig

    d = b - a
    ad = np.maximum(np.abs(d), 1e-300)
    inp = ruckig.InputParameter(1)
    inp.current_position = [0.0]
    inp.current_velocity = [0.0]
    inp.current_acceleration = [0.0]
    inp.target_position = [1.0]
    inp.target_velocity = [0.0]
    inp.target_acceleration = [0.0]
    inp.max_velocity = [float(np.min(np.asarray(vmax) / ad))]
    inp.max_acceleration = [float(np.min(np.asarray(amax) / ad))]
    inp.max_jerk = [float(np.min(np.asarray(jmax) / ad))]
    tr = ruckig.Trajectory(1)
    res = ruckig.Ruckig(1).calculate(inp, tr)
    if res not in (ruckig.Result.Working, ruckig.Result.Finished):
        raise PlanningError(f"ruckig could not time a segment: {res}")
    dur = float(tr.duration)
    m = int(math.ceil(dur / DT - 1e-9))
    out = np.array([[x[0] for x in tr.at_time(min(i * DT, dur))] for i in range(m + 1)])
    sv, vv, av = np.clip(out[:, 0], 0.0, 1.0), out[:, 1], out[:, 2]
    Q = a + sv[:, None] * d
    V = vv[:, None] * d
    A = av[:, None] * d
    Q[-1], V[-1], A[-1] = b, 0.0, 0.0
    return Q, V, A


class _Ref:
    """A reference sampled at the plant ticks from ``k0``; held after its end."""

    def __init__(self, k0: int, Q: np.ndarray, V: np.ndarray, A: np.ndarray, kind: int):
        self.k0, self.Q, self.V, self.A, self.kind = k0, Q, V, A, kind
        self.n = len(Q)

    def at(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        i = k - self.k0
        if i < 0:
            i = 0
        if i >= self.n:
            return self.Q[-1], np.zeros_like(self.V[-1]), np.zeros_like(self.A[-1]), True
        return self.Q[i], self.V[i], self.A[i], False

    def window(self, k_from: int, k_to: int, step: int) -> tuple[np.ndarray, np.ndarray]:
        """Reference positions at ticks k_from, k_from+step, ..., k_to (held
        after the end) and those ticks."""
        ks = np.arange(k_from, k_to + 1, step)
        if ks[-1] != k_to:
            ks = np.r_[ks, k_to]
        idx = np.clip(ks - self.k0, 0, self.n - 1)
        return self.Q[idx], ks

    @property
    def end_tick(self) -> int:
        return self.k0 + self.n - 1


def _sample_traj(traj: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    m = int(math.floor(traj.duration / DT + 1e-9))
    ts = traj.t[0] + np.arange(m + 1) * DT
    Q, V, A = traj.sample(ts)
    if m * DT < traj.duration - 1e-9:  # end exactly on the trajectory's last sample
        Q = np.vstack([Q, traj.q[-1]])
        V = np.vstack([V, traj.qd[-1]])
        A = np.vstack([A, traj.qdd[-1]])
    return np.asarray(Q), np.asarray(V), np.asarray(A)


def _as_float(x: Any, name: str, lo: float = 0.0, strict: bool = False) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise InvalidInputError(f"{name} must be a number, got {x!r}") from None
    if not math.isfinite(v) or v < lo or (strict and v == lo):
        raise InvalidInputError(f"{name} must be finite and {'>' if strict else '>='} {lo}")
    return v


# ---------------------------------------------------------------- the loop
class _Loop:
    def __init__(self, robot, scene, traj, obstacles, opts):
        from ..world import as_world

        self.robot = robot
        self.scene = scene
        self.static = as_world(scene)
        self.static_env = robot.collision_env(self.static)
        self.obs = ObstacleSet(robot, obstacles)
        self.o = opts
        self.q_goal = np.array(traj.q[-1], dtype=np.float64)
        self.vmax, self.amax, self.jmax = _limits(robot, opts["jerk_limit"])
        self.lower = np.asarray(robot.lower, dtype=np.float64)
        self.upper = np.asarray(robot.upper, dtype=np.float64)
        rho = np.asarray(robot.motion_bounds(), dtype=np.float64)  # (L, nv)
        # how far a link strays from the chord of a sampled stretch of h s
        self.chord = {
            step: float((rho @ (self.amax * (step * DT) ** 2 / 8.0)).max())
            for step in (MONITOR_STEP, STOP_STEP)
        }
        self.delta = opts["clearance"]
        self.margin = self.delta + opts["tracking_margin"]
        self.events: list[Event] = []
        self.replan_count = 0

    # ------------------------------------------------------------ checks
    def certify_windows(
        self, Qs: np.ndarray, ks: np.ndarray, k_obs: int, step: int, with_static: bool
    ) -> tuple[bool, float | None, float]:
        """Certify the chords between the rows of Qs (at ticks ks) against the
        sweeps predicted at tick k_obs, window by window (and the scene).
        Returns (safe, first unsafe window start s or None, predicted min
        clearance to the sweep of that window or +inf)."""
        if len(Qs) < 2:
            Qs = np.vstack([Qs, Qs])
            ks = np.r_[ks, ks]
        margin = self.margin + self.chord[step]
        QA, QB = np.ascontiguousarray(Qs[:-1]), np.ascontiguousarray(Qs[1:])
        if with_static:
            ok, _ = self.static_env.certify_many(QA, QB, margin, 0.0, 1e-4, 20000, 0.01)
            ok = np.asarray(ok)
            if not ok.all():
                i = int(np.argmin(ok))
                return False, ks[i] * DT, -1.0
        if not len(self.obs):
            return True, None, math.inf
        t_obs = k_obs * DT
        w = int(round(WINDOW / DT))
        win = (ks[:-1] - ks[0]) // w
        for j in np.unique(win):
            sel = np.nonzero(win == j)[0]
            ta, tb = ks[sel[0]] * DT, ks[sel[-1] + 1] * DT
            env = self.obs.sweep_env(t_obs, ta, tb)
            if env is None:
                continue
            ok, _ = env.certify_many(
                np.ascontiguousarray(QA[sel]), np.ascontiguousarray(QB[sel]),
                margin, 0.0, 1e-4, 20000, 0.01,
            )  # fmt: skip
            if not np.all(ok):
                rows = np.unique(np.r_[sel, sel + 1])
                d, _ = env.min_clearance_over(np.ascontiguousarray(Qs[rows]), 0.2)
                return False, ta, float(d)
        return True, None, math.inf

    # ------------------------------------------------------------ planning
    def plan_from_rest(self, k: int, q_rest: np.ndarray) -> tuple[Any, str, float]:
        """A certified continuation q_rest → goal planned at tick k: (traj or
        None, outcome, wall-clock latency)."""
        from ..pipeline import plan_trajectory
        from ..retiming import retime
        from ..smoothing import smooth

        o = self.o
        t = k * DT
        self.replan_count += 1
        seed = int(o["seed_base"] * 1000 + self.replan_count)
        t0 = time.perf_counter()
        sweeps = self.obs.sweeps(t, t, t + o["plan_horizon"])
        world = combined_world(self.scene, sweeps)
        env = self.robot.collision_env(world)
        try:
            if env.check(q_rest, self.margin, 0.0)[0] != "safe":
                return None, "start-blocked", time.perf_counter() - t0
            if env.check(self.q_goal, self.margin, 0.0)[0] != "safe":
                return None, "goal-blocked", time.perf_counter() - t0
            if o["planner"] == "ompl":
                traj = plan_trajectory(
                    self.robot, world, q_rest, self.q_goal, clearance=self.margin,
                    route="joint", planner="ompl-rrt-connect", seed=seed,
                    joint_space_time_limit=o["ompl_time_limit"], jerk_limit=o["jerk_limit"],
                )  # fmt: skip
            else:
                status, Q, stats = env.plan(
                    q_rest, self.q_goal, self.margin, 0.0, 0.6, 30.0,
                    int(o["plan_iterations"]), seed, 24, True,
                )  # fmt: skip
                if status != "solved":
                    return None, f"no-path ({status})", time.perf_counter() - t0
                if o["planner"] == "rrt-connect-ruckig":
                    samples = self.polyline(np.asarray(Q))
                    return samples, "ok", time.perf_counter() - t0
                path, _ = smooth(
                    self.robot, np.asarray(Q), world, self.margin, certified_input=True
                )
                traj = retime(self.robot, path, jerk_limit=o["jerk_limit"])
        except PlanningError as e:
            return None, f"{type(e).__name__}: {str(e)[:80]}", time.perf_counter() - t0
        return _sample_traj(traj), "ok", time.perf_counter() - t0

    def polyline(self, P: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The certified polyline P timed rest to rest on each segment by
        Ruckig (:func:`_rest_to_rest`: the straight joint-space segment, so
        every configuration is one the planner certified), within the
        velocity, acceleration and jerk limits; accelerations and jerks are
        halved until the nominal torque stays within TORQUE_SHARE of the
        effort limits (the rest is for the feedback on the imperfect plant)."""
        model, data = self.robot.model, self.robot.data
        effort = np.asarray(self.robot.effort_limit, dtype=np.float64)
        scale = 1.0
        for _ in range(4):
            parts = [
                _rest_to_rest(a, b, self.vmax, scale * self.amax, scale * self.jmax)
                for a, b in zip(P[:-1], P[1:], strict=True)
                if np.any(a != b)
            ]
            Q = np.vstack([p[0] for p in parts])
            V = np.vstack([p[1] for p in parts])
            A = np.vstack([p[2] for p in parts])
            ok = all(
                np.all(np.abs(pin.rnea(model, data, Q[i], V[i], A[i])) <= TORQUE_SHARE * effort)
                for i in range(0, len(Q), 10)
            )
            if ok:
                return Q, V, A
            scale *= 0.5
        raise PlanningError("the polyline's nominal torque exceeds the effort limits")


def execute(
    robot: Any,
    scene: Any,
    trajectory: Any,
    obstacles: Any = (),
    *,
    controller: Any = None,
    model_error: float = 0.1,
    torque_noise: Any = 0.0,
    seed: int = 0,
    clearance: float = 0.02,
    tracking_margin: float = 0.005,
    horizon: float = 0.5,
    control_period: float = 0.02,
    replan_deadline: float = 0.25,
    retry_period: float = 0.1,
    plan_horizon: float = 1.0,
    planner: str = "rrt-connect",
    latency: str = "deadline",
    time_limit: float | None = None,
    plan_iterations: int = 20000,
    ompl_time_limit: float = 1.0,
    jerk_limit: Any = "auto",
    record_cap: float = 0.1,
) -> Execution:
    """Execute ``trajectory`` on the simulated arm among moving ``obstacles``
    (see the module docs for the loop).

    Parameters
    ----------
    robot : Robot
    scene : Scene, World or None
        The static world.
    trajectory : Trajectory
        The planned motion (e.g. :func:`~hevc_otpa.plan_trajectory` at
        ``clearance + tracking_margin``); its last sample is the goal.
    obstacles : sequence of MovingObstacle
    controller : ComputedTorque, optional
    model_error, torque_noise, seed
        As :func:`hevc_otpa.track`; ``seed`` also seeds every replan.
    clearance : float
        Δ (m) the plant must keep.
    tracking_margin : float
        Extra margin (m) the references are certified at, for the tracking error.
    horizon : float
        Monitored look-ahead, s (≥ the longest stop plus a control period).
    control_period : float
        Monitor period, s (a multiple of 1 ms).
    replan_deadline : float
        Budget of a replan, s (see "Latency and determinism").
    retry_period : float
        Time between replan attempts while at rest, s.
    plan_horizon : float
        The obstacles' sweep the planner avoids covers ``[t, t + plan_horizon]``.
    planner : {"rrt-connect", "rrt-connect-ruckig", "ompl"}
        The replanner: the core's certified RRT-Connect then smoothing and
        retiming; the same path timed segment by segment by Ruckig (rest to
        rest along the straight joint-space segments the planner certified;
        no smoothing or TOPP-RA: about 10x faster to compute, slower motion);
        or the from-scratch OMPL baseline (``plan_trajectory``).
    latency : {"deadline", "measured"}
    time_limit : float, optional
        Give up after this many seconds (default ``duration + 10``).
    plan_iterations : int
        Iteration cap of the core's RRT-Connect.
    jerk_limit
        As :func:`~hevc_otpa.retime` (and the stop's jerk bound).
    record_cap : float
        True clearances are exact below this (m) and recorded as the cap above.

    Returns
    -------
    Execution
    """
    from ..control import ComputedTorque, perturbed_model
    from ..trajectory import Trajectory

    # ------------------------------------------------------------ validation
    if not isinstance(trajectory, Trajectory):
        raise InvalidInputError(f"trajectory must be a Trajectory, got {type(trajectory).__name__}")
    nq = robot.nq
    if trajectory.nq != nq or list(trajectory.joint_names) != list(robot.joint_names):
        raise InvalidInputError("trajectory joints differ from the robot's")
    if not (np.all(np.isfinite(trajectory.q)) and np.all(np.isfinite(trajectory.qd))):
        raise InvalidInputError("trajectory has non-finite samples")
    if len(trajectory.t) < 2:
        raise InvalidInputError("trajectory must have at least 2 samples")
    ctrl = ComputedTorque() if controller is None else controller
    if not isinstance(ctrl, ComputedTorque):
        raise InvalidInputError(f"controller must be a ComputedTorque, got {type(ctrl).__name__}")
    kp, kd = ctrl.gains(nq)
    delta = _as_float(clearance, "clearance")
    opts = {
        "clearance": delta,
        "tracking_margin": _as_float(tracking_margin, "tracking_margin"),
        "horizon": _as_float(horizon, "horizon", strict=True),
        "plan_horizon": _as_float(plan_horizon, "plan_horizon"),
        "replan_deadline": _as_float(replan_deadline, "replan_deadline", strict=True),
        "retry_period": _as_float(retry_period, "retry_period", strict=True),
        "planner": planner,
        "latency": latency,
        "plan_iterations": int(plan_iterations),
        "ompl_time_limit": _as_float(ompl_time_limit, "ompl_time_limit", strict=True),
        "jerk_limit": jerk_limit,
        "seed_base": int(seed) if isinstance(seed, (int, np.integer)) else 0,
    }
    if planner not in PLANNERS:
        raise InvalidInputError(f"planner must be one of {PLANNERS}, got {planner!r}")
    if latency not in ("deadline", "measured"):
        raise InvalidInputError(f"latency must be 'deadline' or 'measured', got {latency!r}")
    cp = _as_float(control_period, "control_period", strict=True)
    period = int(round(cp / DT))
    if period < 1 or abs(period * DT - cp) > 1e-9:
        raise InvalidInputError(f"control_period must be a multiple of 1 ms, got {cp}")
    cap = _as_float(record_cap, "record_cap", strict=True)
    try:
        noise_std = np.broadcast_to(np.asarray(torque_noise, dtype=np.float64), (nq,)).copy()
    except ValueError as exc:
        raise InvalidInputError(f"torque_noise must be a scalar or ({nq},)") from exc
    if not np.isfinite(noise_std).all() or np.any(noise_std < 0):
        raise InvalidInputError("torque_noise must be finite and >= 0")
    T_limit = (
        float(trajectory.duration) + 10.0
        if time_limit is None
        else _as_float(time_limit, "time_limit", strict=True)
    )
    loop = _Loop(robot, scene, trajectory, obstacles, opts)
    effort = np.asarray(robot.effort_limit, dtype=np.float64).copy()

    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    nominal = robot.model
    nd = nominal.createData()
    real, factors = perturbed_model(nominal, model_error, rng)
    rd = real.createData()
    rnea, aba = pin.rnea, pin.aba

    # ------------------------------------------------------------ state
    Q0, V0, A0 = _sample_traj(trajectory)
    ref = _Ref(0, Q0, V0, A0, TRACK)
    pending: _Ref | None = None  # an adopted continuation that starts later
    q = np.array(Q0[0])
    v = np.array(V0[0])
    k_max = int(math.ceil(T_limit / DT))
    n_obs = len(loop.obs)
    rec = {name: [] for name in "t q qd q_ref qd_ref qdd_ref tau tau_demand mode cm pos".split()}
    mode = TRACK
    next_try = None  # tick of the next replan attempt while at rest
    reached = False
    reason = "timeout"
    h_ticks = int(round(opts["horizon"] / DT))
    sat_recent = False
    first_violation = None
    first_contact = None
    k = 0
    while True:
        t = k * DT
        # ---------------------------------------------------- monitor
        if k % period == 0:
            if pending is not None and k >= pending.k0:
                ref, pending, mode = pending, None, TRACK
                loop.events.append(Event(t, "resume", {}))
            if mode == TRACK:
                threat = None
                if sat_recent:
                    threat = ("torque", None, None)
                    loop.events.append(Event(t, "torque", {"period_end": t}))
                else:
                    Qs, ks = ref.window(k, min(k + h_ticks, max(ref.end_tick, k)), MONITOR_STEP)
                    ok, ta, dpred = loop.certify_windows(Qs, ks, k, MONITOR_STEP, False)
                    if not ok:
                        threat = ("clearance", ta, dpred)
                        loop.events.append(
                            Event(t, "threat", {"window": ta, "predicted_clearance": dpred})
                        )
                if threat is not None and not ref.at(k)[3]:
                    qr, vr, ar, _ = ref.at(k)
                    SQ, SV, SA, dur = stop_trajectory(qr, vr, ar, loop.vmax, loop.amax, loop.jmax)
                    Qs, ks = SQ[::STOP_STEP], k + np.arange(0, len(SQ), STOP_STEP)
                    if ks[-1] != k + len(SQ) - 1:
                        Qs, ks = np.vstack([Qs, SQ[-1]]), np.r_[ks, k + len(SQ) - 1]
                    ok, _, _ = loop.certify_windows(Qs, ks, k, STOP_STEP, True)
                    within = bool(np.all(SQ >= loop.lower) and np.all(SQ <= loop.upper))
                    ref = _Ref(k, SQ, SV, SA, STOP)
                    mode = STOP
                    loop.events.append(
                        Event(t, "stop", {"duration": dur, "certified": bool(ok and within)})
                    )
                    next_try = k  # plan from where the stop ends while braking
            if mode == STOP and k >= ref.end_tick:
                mode = HOLD
                q_rest = np.array(ref.Q[-1])
                ref = _Ref(k, q_rest[None, :], np.zeros((1, nq)), np.zeros((1, nq)), HOLD)
                loop.events.append(Event(t, "at-rest", {}))
                if pending is None and next_try is None:
                    next_try = k
            if mode in (STOP, HOLD) and pending is None and next_try is not None and k >= next_try:
                q_rest = np.array(ref.Q[-1])
                samples, outcome, lat = loop.plan_from_rest(k, q_rest)
                traj = samples
                late = lat > opts["replan_deadline"]
                if opts["latency"] == "deadline":
                    delay = opts["replan_deadline"]
                else:
                    delay = lat
                    if late and outcome == "ok":
                        outcome, traj = "deadline-missed", None
                k_start = k + int(math.ceil(delay / (period * DT) - 1e-9)) * period
                if mode == STOP:  # never before the stop has ended
                    k_start = max(k_start, int(math.ceil(ref.end_tick / period)) * period)
                if traj is not None:
                    NQ, NV, NA = samples
                    if np.abs(NQ[0] - q_rest).max() > 1e-6:
                        outcome, traj = "start-mismatch", None
                t_cert = time.perf_counter()
                if traj is not None:
                    cand = _Ref(k_start, NQ, NV, NA, TRACK)
                    h_end = k_start + int(round((opts["horizon"] + period * DT) / DT))
                    Qs, ks = cand.window(k_start, min(h_end, cand.end_tick), MONITOR_STEP)
                    ok, ta, _ = loop.certify_windows(Qs, ks, k, MONITOR_STEP, False)
                    if not ok:
                        outcome, traj = f"continuation-threatened@{ta:.2f}", None
                    else:
                        pending = cand
                # wall-clock: planning (charged as the delay) + certifying the start
                lat_total = lat + (time.perf_counter() - t_cert)
                loop.events.append(
                    Event(
                        t,
                        "replan",
                        {
                            "outcome": outcome,
                            "start": k_start * DT if traj is not None else None,
                            "late": bool(late),
                            "plan_s": lat,
                        },
                        latency=lat_total,
                    )
                )
                next_try = (
                    None if pending is not None else k + int(round(opts["retry_period"] / DT))
                )
            sat_recent = False

        # ---------------------------------------------------- control + plant
        qr, vr, ar, done = ref.at(k)
        if mode == TRACK and done and k >= ref.end_tick:
            reached = True
        a_cmd = ar + kd * (vr - v) + kp * (qr - q)
        demand = rnea(nominal, nd, q, v, a_cmd)
        if np.any(noise_std > 0):
            demand = demand + rng.normal(0.0, 1.0, size=nq) * noise_std
        tau = np.clip(demand, -effort, effort)
        if np.any(tau != demand):
            sat_recent = True
        # true clearance to the moving obstacles (the scene's: batched below)
        if n_obs:
            env = loop.obs.env_at(t)
            cm = float(env.clearance(q, cap)[0]) if env is not None else cap
        else:
            cm = cap
        rec["t"].append(t)
        rec["q"].append(q.copy())
        rec["qd"].append(v.copy())
        rec["q_ref"].append(np.array(qr))
        rec["qd_ref"].append(np.array(vr))
        rec["qdd_ref"].append(np.array(ar))
        rec["tau"].append(tau)
        rec["tau_demand"].append(demand)
        rec["mode"].append(mode)
        rec["cm"].append(cm)
        rec["pos"].append(loop.obs.positions(t))
        if cm < delta and first_violation is None:
            first_violation = (t, mode)
        if cm <= 0 and first_contact is None:
            first_contact = (t, mode)
        if reached:
            loop.events.append(Event(t, "goal", {}))
            reason = "goal"
            break
        if k >= k_max:
            loop.events.append(Event(t, "failure", {"reason": "timeout"}))
            break
        # RK4, two 0.5 ms substeps, torque held
        h = DT / 2
        for _ in range(2):
            a1 = aba(real, rd, q, v, tau)
            v2 = v + 0.5 * h * a1
            q2 = q + 0.5 * h * v
            a2 = aba(real, rd, q2, v2, tau)
            v3 = v + 0.5 * h * a2
            q3 = q + 0.5 * h * v2
            a3 = aba(real, rd, q3, v3, tau)
            v4 = v + h * a3
            q4 = q + h * v3
            a4 = aba(real, rd, q4, v4, tau)
            q = q + (h / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4)
            v = v + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        k += 1

    # ------------------------------------------------------------ the record
    Q = np.array(rec["q"])
    cs = np.minimum(np.asarray(loop.static_env.clearance_many(np.ascontiguousarray(Q), cap)), cap)
    cm = np.minimum(np.array(rec["cm"]), cap)
    c = np.minimum(cs, cm)
    modes = np.array(rec["mode"], dtype=np.int8)
    viol = c < delta
    contact = bool(np.any(c <= 0))
    arm_caused = bool(np.any(viol & (modes == TRACK)))
    unavoidable = bool(np.any(viol)) and not arm_caused
    for kind, mask in (("violation", viol), ("contact", c <= 0)):
        if np.any(mask):
            i = int(np.argmax(mask))
            cause = "arm" if modes[i] == TRACK else "obstacle"
            loop.events.append(
                Event(float(rec["t"][i]), kind, {"clearance": float(c[i]), "cause": cause})
            )
    loop.events.sort(key=lambda e: e.t)
    success = reached and not np.any(viol)
    if reached and np.any(viol):
        reason = "contact" if contact else "violation"
    return Execution(
        t=np.array(rec["t"]),
        q=Q,
        qd=np.array(rec["qd"]),
        q_ref=np.array(rec["q_ref"]),
        qd_ref=np.array(rec["qd_ref"]),
        qdd_ref=np.array(rec["qdd_ref"]),
        tau=np.array(rec["tau"]),
        tau_demand=np.array(rec["tau_demand"]),
        mode=modes,
        clearance=c,
        clearance_static=cs,
        clearance_moving=cm,
        obstacle_positions=np.array(rec["pos"]).reshape(len(Q), n_obs, 3),
        events=loop.events,
        success=bool(success),
        reason=reason,
        reached_goal=bool(reached),
        time_to_goal=float(rec["t"][-1]) if reached else None,
        min_clearance=float(c.min()),
        contact=contact,
        violation=bool(np.any(viol)),
        arm_caused=arm_caused,
        unavoidable=unavoidable,
        delta=delta,
        effort_limit=effort,
        limits={"velocity": loop.vmax, "acceleration": loop.amax, "jerk": loop.jmax},
        info={
            "mass_factors": factors,
            "kp": kp.tolist(),
            "kd": kd.tolist(),
            "control_period": period * DT,
            "planner": planner,
            "latency": latency,
            "horizon": opts["horizon"],
            "record_cap": cap,
        },
    )
