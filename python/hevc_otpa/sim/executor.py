"""``run_episode``: a disc robot follows a planned path among moving discs.

The world (one control step of ``dt`` seconds)
-----------------------------------------------
* The robot is a disc of radius R with position p and velocity v; it starts
  at rest. Each step it applies an acceleration a with ``|a| ≤ a_max``, then
  ``v ← clip(v + a dt, |v| ≤ v_max)`` (a projection onto the speed ball, so
  ``|Δv| ≤ a_max dt`` still holds) and ``p ← p + v dt``: within a step the
  robot moves on a straight segment, so the recorded positions *are* the
  continuous motion and the finite differences of the series are exactly the
  velocities and accelerations that were applied.
* Discs (:class:`~hevc_otpa.sim.obstacles.MovingDisc`) move on straight
  segments between their recorded positions as well.
* Truth: the clearance over a step is ``min(segment_clearance(p_k, p_k+1),
  min_j dist(0, [p_k − c_j,k, p_k+1 − c_j,k+1]) − r_j) − R`` — exact for the
  continuous motion (the static part through the core's exact segment
  clearance, the discs in closed form on the relative segment). A step with
  negative clearance is a collision; the episode stops there.

The executor (the same for every planner)
-----------------------------------------
* The planner sees the static map with every disc painted in as the capsule
  it sweeps over the next ``paint_horizon`` seconds at its current velocity
  (cells whose centre lies within ``r_j + s/√2`` of the capsule axis); when
  the robot or the goal lies inside a capsule, half and then zero prediction
  (the discs' current footprints) are tried.
* Paths are retimed by :func:`~hevc_otpa.sim.retime.retime` (corner fillets
  within ``corner_tolerance``, a forward–backward pass at ``accel_fraction``
  × a_max) and tracked with ``a = a_ref + kp (p_ref − p) + kd (v_ref − v)``
  clipped to ``a_max``.
* Monitor, every step: the reference over the next ``horizon`` seconds
  against the static map (exact ``grid.clearance``; threatened below
  ``R + (Δ − R)/2``) and against the discs predicted at constant velocity
  (threatened below Δ), and the tracking error (actuation bound:
  ``|p − p_ref| > track_error``). A threat triggers a replan from the current
  state at most every ``replan_interval`` seconds: first the old remainder
  retimed from the current state (no planner call) if that clears the
  threat, else the planner from the current position to a rejoin point on
  the old path ``rejoin_margin`` beyond the threatened stretch (the first
  point there with painted D ≥ Δ), else to the goal. If the current position
  has painted D < Δ it is first pushed up the gradient of D (at most
  ``max_push`` metres, the push segment statically safe). If every attempt
  fails the robot brakes at ``a_max`` and retries.
* ``local="dwa"`` (the default for ``"hybrid-astar"``): the global path is
  followed by :func:`~hevc_otpa.sim.dwa.dwa_command` every step; the global
  path is replanned from the current pose when the robot makes less than
  ``stuck_progress`` metres of progress in ``stuck_time`` seconds.
* Refresh (all executors alike): every ``refresh_interval`` seconds the
  planner is asked for a path from the current position to the goal on the
  currently painted map; it replaces the current path when it is shorter
  than ``refresh_gain`` × the remaining length and its reference is not
  threatened — so a detour taken around a disc that has since moved away
  is abandoned instead of driven to the end.
* Emergency (all executors alike): if the command's predicted motion over
  the stopping time + 0.5 s comes within ``brake_margin`` of a disc
  (constant-velocity prediction) — or, while braking after a failed replan,
  within Δ − R + ``brake_margin`` — the holonomic robot takes the best of
  braking, coasting and side-steps (full acceleration in one of 16
  directions for 0.2–1.5 s, then braking; :meth:`_Run.evade`, largest
  predicted clearance over ``horizon``); the
  unicycle (DWA) robot brakes if that predicts more clearance (DWA itself
  already scores every rollout against the predicted discs).
* Planning time is measured (``Episode.planning_times``) but the simulated
  clock does not wait for the planner, so an episode is deterministic for a
  given seed — unless a wall-clock ``plan_timeout`` cuts a search short. For
  bit-reproducible episodes set ``plan_timeout=None`` and give each planner
  a deterministic budget in ``planner_options`` (``max_expansions``; RRT*:
  ``iterations``), as :mod:`hevc_otpa.reproduction` does.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import InvalidInputError, PlanningError
from ..grid import OccupancyGrid
from . import planners as _pl
from .dwa import DWAConfig, dwa_command
from .obstacles import DiscSet
from .retime import TimedPath, retime

__all__ = ["Episode", "ExecutorConfig", "Limits", "ReplanEvent", "run_episode"]


def _positive(value, name: str, allow_zero: bool = False) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InvalidInputError(f"{name} must be a number, got {value!r}") from None
    ok = np.isfinite(x) and (x >= 0 if allow_zero else x > 0)
    if not ok:
        raise InvalidInputError(
            f"{name} must be finite and {'>=' if allow_zero else '>'} 0, got {x}"
        )
    return x


@dataclass(frozen=True)
class Limits:
    """Actuation limits shared by every executor.

    v_max : m/s, bound on |v|.  a_max : m/s², bound on |dv/dt| (2D vector).
    omega_max : rad/s, alpha_max : rad/s² — turn rate and its rate, used by
    the unicycle (DWA) executor only.
    """

    v_max: float = 1.0
    a_max: float = 1.5
    omega_max: float = 3.0
    alpha_max: float = 10.0

    def __post_init__(self):
        for name in ("v_max", "a_max", "omega_max", "alpha_max"):
            object.__setattr__(self, name, _positive(getattr(self, name), f"Limits.{name}"))


@dataclass(frozen=True)
class ExecutorConfig:
    """Executor parameters (identical for every planner; see the module docstring).

    Distances in metres, times in seconds, gains in 1/s² (kp) and 1/s (kd).
    """

    corner_tolerance: float = 0.02
    accel_fraction: float = 0.6
    kp: float = 9.0
    kd: float = 6.0
    horizon: float = 1.5
    horizon_step: float = 0.1
    paint_horizon: float | None = None  # None: = horizon
    track_error: float = 0.15
    replan_interval: float = 0.3
    rejoin_margin: float = 1.0
    max_push: float = 0.6
    plan_timeout: float | None = 0.05  # s per planner call; None: no wall-clock limit
    brake_margin: float = 0.03
    stuck_time: float = 2.0
    stuck_progress: float = 0.2
    refresh_interval: float = 1.0
    refresh_gain: float = 0.9
    dwa: DWAConfig = field(default_factory=DWAConfig)


@dataclass
class ReplanEvent:
    """One planning attempt: time (s), robot position (2,), kind ("initial",
    "rejoin", "goal", "retime", "global"), success, the new (K, 2) path (None
    on failure), planning wall time (s; 0 for "retime") and a message."""

    t: float
    position: np.ndarray
    kind: str
    success: bool
    path: np.ndarray | None
    planning_time: float
    message: str = ""


@dataclass
class Episode:
    """The outcome and record of one episode.

    Attributes
    ----------
    success : bool
        Reached the goal within tolerance and the time limit, without collision.
    collided : bool
    reason : str
        ``"goal"``, ``"collision"`` or ``"timeout"``.
    min_clearance : float
        Minimum over the whole continuous motion of the robot's true clearance
        (static map and discs) minus its radius, metres; = ``step_clearance.min()``.
    replans : int
        Planner calls after the initial plan.
    time_to_goal : float
        Seconds (NaN unless ``success``).
    path_length : float
        Distance travelled, metres.
    planning_time : float
        Total planner wall time, seconds; ``planning_times`` per call.
    t : (N,) float64
        Times, seconds (``t[k] = k dt``).
    position, velocity : (N, 2) float64
        Robot centre (m) and the velocity applied over step k−1 → k (m/s;
        ``velocity[0] = 0``, so ``velocity[k] = (position[k] − position[k−1]) / dt``).
    reference : (N, 2) float64
        The tracked reference point (DWA: the carrot), NaN while braking.
    heading : (N,) float64
        Robot heading, radians.
    obstacle_positions : (N, M, 2) float64
        Disc centres; ``obstacle_radii`` (M,).
    step_clearance : (N,) float64
        True clearance − R over step k−1 → k (``[0]``: at the start), metres.
    mode : (N,) str
        ``"track"``, ``"dwa"``, ``"brake"`` or ``"emergency"`` for step k−1 → k.
    events : list of ReplanEvent
    """

    success: bool
    collided: bool
    reason: str
    min_clearance: float
    replans: int
    time_to_goal: float
    path_length: float
    planning_time: float
    planning_times: list
    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    reference: np.ndarray
    heading: np.ndarray
    obstacle_positions: np.ndarray
    obstacle_radii: np.ndarray
    step_clearance: np.ndarray
    mode: np.ndarray
    events: list
    planner: str
    local: str
    seed: int
    start: np.ndarray
    goal: np.ndarray
    robot_radius: float
    clearance: float
    limits: Limits
    dt: float
    goal_tolerance: float
    grid: OccupancyGrid = field(repr=False)

    @property
    def initial_path(self) -> np.ndarray | None:
        for e in self.events:
            if e.success and e.path is not None:
                return e.path
        return None


# --------------------------------------------------------------------------- geometry


def _seg_point_dist(a, b):
    """Distance from the origin to segments a → b, each (M, 2) → (M,)."""
    v = b - a
    vv = np.einsum("ij,ij->i", v, v)
    t = np.where(vv > 0, -np.einsum("ij,ij->i", a, v) / np.where(vv > 0, vv, 1), 0.0)
    t = np.clip(t, 0.0, 1.0)
    return np.linalg.norm(a + t[:, None] * v, axis=1)


def _paint(grid: OccupancyGrid, discs: DiscSet, horizon: float) -> OccupancyGrid:
    """The static occupancy plus every disc's predicted capsule (conservative)."""
    if len(discs) == 0:
        return grid
    occ = np.array(grid.occupied, copy=True)
    s = grid.resolution
    lo = np.asarray(grid.origin)
    pad = s * np.sqrt(0.5)
    for c, u, r in zip(discs.c, discs.u, discs.r, strict=True):
        e = c + u * horizon
        reach = r + pad
        bmin = np.minimum(c, e) - reach
        bmax = np.maximum(c, e) + reach
        i0 = np.clip(np.floor((bmin - lo) / s).astype(int), 0, np.array(occ.shape))
        i1 = np.clip(np.ceil((bmax - lo) / s).astype(int), 0, np.array(occ.shape))
        if np.any(i1 <= i0):
            continue
        xs = lo[0] + s * (np.arange(i0[0], i1[0]) + 0.5)
        ys = lo[1] + s * (np.arange(i0[1], i1[1]) + 0.5)
        X, Y = np.meshgrid(xs, ys, indexing="ij")
        P = np.stack([X.ravel() - c[0], Y.ravel() - c[1]], 1)
        d = e - c
        dd = float(d @ d)
        tt = np.clip(P @ d / dd, 0, 1) if dd > 0 else np.zeros(len(P))
        dist = np.linalg.norm(P - tt[:, None] * d, axis=1).reshape(X.shape)
        occ[i0[0] : i1[0], i0[1] : i1[1]] |= dist <= reach
    return OccupancyGrid(occ, s, grid.origin)


# --------------------------------------------------------------------------- validation


def _check_inputs(grid, start, goal, robot_radius, clearance, limits, dt, time_limit, tol):
    if not isinstance(grid, OccupancyGrid):
        raise InvalidInputError(f"grid must be an OccupancyGrid, got {type(grid).__name__}")
    if grid.ndim != 2:
        raise InvalidInputError(f"grid must be 2D, got {grid.ndim}D")
    pts = {}
    for name, val in (("start", start), ("goal", goal)):
        try:
            a = np.asarray(val, dtype=np.float64)
        except (TypeError, ValueError):
            raise InvalidInputError(f"{name} must be 2 numbers, got {val!r}") from None
        if a.shape != (2,):
            raise InvalidInputError(f"{name} must have shape (2,), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise InvalidInputError(f"{name} must be finite, got {a.tolist()}")
        if not grid.in_bounds(a)[0]:
            lo, hi = grid.bounds
            raise InvalidInputError(
                f"{name} {a.tolist()} is outside the grid {lo.tolist()}..{hi.tolist()}"
            )
        pts[name] = a
    R = _positive(robot_radius, "robot_radius")
    if clearance is None:
        clearance = R + max(0.05, 0.25 * R)
    clearance = _positive(clearance, "clearance")
    if clearance < R:
        raise InvalidInputError(f"clearance Δ={clearance} must be >= robot_radius {R}")
    if not isinstance(limits, Limits):
        raise InvalidInputError(
            f"limits must be a hevc_otpa.sim.Limits, got {type(limits).__name__}"
        )
    dt = _positive(dt, "dt")
    time_limit = _positive(time_limit, "time_limit")
    tol = _positive(tol, "goal_tolerance")
    d0 = float(grid.clearance(pts["start"][None])[0])
    if d0 <= R:
        raise InvalidInputError(
            f"start {pts['start'].tolist()} is inside an obstacle: clearance {d0:.4g} m "
            f"<= robot_radius {R}"
        )
    dg = float(grid.clearance(pts["goal"][None])[0])
    if dg < clearance:
        raise InvalidInputError(
            f"goal {pts['goal'].tolist()} has clearance {dg:.4g} m < Δ = {clearance}"
        )
    return pts["start"], pts["goal"], R, clearance, dt, time_limit, tol


# --------------------------------------------------------------------------- the episode


class _Run:
    """The mutable state of one episode (kept out of ``run_episode`` for clarity)."""

    def __init__(
        self, grid, start, goal, planner, local, discs, R, delta, limits, dt, cfg, seed, options
    ):
        self.grid = grid
        self.goal = goal
        self.planner = planner
        self.local = local
        self.discs = discs
        self.R = R
        self.delta = delta
        self.limits = limits
        self.dt = dt
        self.cfg = cfg
        self.seed = seed
        self.options = dict(options or {})
        self.paint_h = cfg.horizon if cfg.paint_horizon is None else cfg.paint_horizon
        self.static_threat = R + 0.5 * (delta - R)
        self.a_ref = limits.a_max * cfg.accel_fraction
        self.taus = np.arange(0.0, cfg.horizon + 1e-9, cfg.horizon_step)
        self.p = start.copy()
        self.v = np.zeros(2)
        self.theta = float(np.arctan2(goal[1] - start[1], goal[0] - start[0]))
        self.w = 0.0
        self.path: np.ndarray | None = None  # current (K, 2) global/remaining path
        self.ref: TimedPath | None = None
        self.t_ref = 0.0
        self.next_try = 0.0
        self.events: list[ReplanEvent] = []
        self.planning_times: list[float] = []
        self.n_calls = 0
        self.progress_mark = (0.0, 0.0)  # (time, arc progress) for stuck detection
        self.next_refresh = cfg.refresh_interval

    # ------------------------------------------------------------- planning
    def _plan(self, grid, start, goal):
        self.n_calls += 1
        t0 = time.perf_counter()
        try:
            path, _ = _pl.call_planner(
                self.planner,
                grid,
                start,
                goal,
                self.delta,
                timeout=self.cfg.plan_timeout,
                seed=self.seed * 1000 + self.n_calls,
                options=self.options,
            )
            msg = ""
        except (PlanningError, InvalidInputError) as e:
            path, msg = None, f"{type(e).__name__}: {e}"
        dt = time.perf_counter() - t0
        self.planning_times.append(dt)
        return path, dt, msg

    def _push(self, grid):
        """The current position, pushed up the painted D until D ≥ Δ (or None)."""
        x = self.p.copy()
        pts = [x.copy()]
        moved = 0.0
        for _ in range(6):
            d, g = grid.clearance_and_gradient(x[None])
            if d[0] >= self.delta:
                return np.array(pts)
            if not np.any(g[0]):
                return None
            step = (self.delta - d[0]) + 0.25 * grid.resolution
            y = x + step * g[0]
            moved += step
            if moved > self.cfg.max_push or self.grid.segment_clearance(x, y) <= self.R:
                return None
            x = y
            pts.append(x.copy())
        return None

    def _threat(self, ref: TimedPath, t0: float):
        """Monitor a reference from its local time t0: (threatened, position of the
        last threatened sample or None)."""
        pos, _, _, _ = ref.sample(t0 + self.taus, accel=False)
        bad = self.grid.clearance(pos) < self.static_threat
        if len(self.discs):
            c = self.discs.predict(self.taus)  # (T, M, 2)
            dd = (np.linalg.norm(pos[:, None] - c, axis=-1) - self.discs.r).min(axis=1)
            bad |= dd < self.delta
        if bad.any():
            return True, pos[np.flatnonzero(bad)[-1]]
        return False, None

    def _timed(self, path) -> TimedPath:
        """``path`` retimed under the limits from the robot's current speed along it."""
        return retime(
            path,
            self.limits.v_max,
            self.a_ref,
            self.cfg.corner_tolerance,
            _proj_speed(self.v, path),
        )

    def _adopt(self, path, now, kind, plan_dt, msg=""):
        path = _dedup(path)
        self.path = path
        self.ref = self._timed(path)
        self.t_ref = now
        self.events.append(ReplanEvent(now, self.p.copy(), kind, True, path, plan_dt, msg))

    def _fail(self, now, kind, plan_dt, msg):
        self.events.append(ReplanEvent(now, self.p.copy(), kind, False, None, plan_dt, msg))

    def replan(self, now: float, threat_at=None) -> bool:
        """Replan from the current state (module docstring). ``threat_at``: the
        last threatened reference point, if known. True on success."""
        self.next_try = now + self.cfg.replan_interval
        # shorter predictions if the robot (or the goal) is inside a painted capsule
        for frac in (1.0, 0.5, 0.0):
            painted = _paint(self.grid, self.discs, frac * self.paint_h)
            head = self._push(painted)
            if head is not None and painted.clearance(self.goal[None])[0] >= self.delta:
                break
        if self.path is None:
            kind = "initial" if not self.events else "goal"
            if head is None:
                self._fail(now, kind, 0.0, "start blocked by a predicted disc")
                return False
            path, dt, msg = self._plan(painted, head[-1], self.goal)
            if path is None:
                self._fail(now, kind, dt, msg)
                return False
            self._adopt(np.vstack([head[:-1], path]), now, kind, dt)
            return True
        old = self.path
        old_s = _arc(old)
        s_now = _nearest_arc(old, old_s, self.p)
        s_threat = s_now if threat_at is None else _nearest_arc(old, old_s, threat_at)
        # 1) the old remainder, retimed from here
        rest = np.vstack([self.p, _locate(old, old_s, s_now), old[old_s > s_now + 1e-9]])
        if self.grid.segment_clearance(rest[0], rest[1]) >= self.static_threat:
            cand = self._timed(rest)
            bad, where = self._threat(cand, 0.0)
            if not bad:
                self._adopt(rest, now, "retime", 0.0)
                return True
            s_threat = max(s_threat, _nearest_arc(old, old_s, where))
        if head is None:
            self._fail(now, "rejoin", 0.0, "current position blocked by a predicted disc")
            self.ref = None
            return False
        # 2) rejoin the old path beyond the threatened stretch
        s_from = max(s_threat, s_now) + self.cfg.rejoin_margin
        if s_from < old_s[-1]:
            s = np.arange(s_from, old_s[-1], 0.25)
            ok = painted.clearance(_locate(old, old_s, s)) >= self.delta
            if ok.any():
                s_join = float(s[np.argmax(ok)])
                join = _locate(old, old_s, s_join)[0]
                path, dt, msg = self._plan(painted, head[-1], join)
                if path is not None:
                    new = np.vstack([head[:-1], path, old[old_s > s_join + 1e-9]])
                    self._adopt(new, now, "rejoin", dt)
                    return True
                self._fail(now, "rejoin", dt, msg)
        # 3) straight to the goal
        path, dt, msg = self._plan(painted, head[-1], self.goal)
        if path is not None:
            self._adopt(np.vstack([head[:-1], path]), now, "goal", dt)
            return True
        self._fail(now, "goal", dt, msg)
        self.ref = None
        return False

    def refresh(self, now: float) -> bool:
        """Opportunistic replan to the goal (module docstring); True if adopted."""
        if self.path is None or self.ref is None:
            return False
        self.next_refresh = now + self.cfg.refresh_interval
        old = self.path
        old_s = _arc(old)
        remaining = old_s[-1] - _nearest_arc(old, old_s, self.p)
        if remaining < 2 * self.cfg.rejoin_margin:
            return False
        painted = _paint(self.grid, self.discs, self.paint_h)
        if painted.clearance(self.p[None])[0] < self.delta:
            return False
        if painted.clearance(self.goal[None])[0] < self.delta:
            return False
        path, dt, msg = self._plan(painted, self.p, self.goal)
        if path is None:
            self._fail(now, "refresh", dt, msg)
            return False
        if _arc(path)[-1] >= self.cfg.refresh_gain * remaining:
            return False
        cand = self._timed(path)
        if self._threat(cand, 0.0)[0]:
            return False
        self._adopt(path, now, "refresh", dt)
        return True

    def _arc_of(self, ref: TimedPath) -> float:
        """Arc length of the point of ``ref`` nearest to the robot."""
        return _nearest_arc(ref.points, ref.s, self.p)

    # ------------------------------------------------------------- control
    def track_accel(self, now):
        pos, vel, acc, _ = self.ref.sample([now - self.t_ref])
        a = acc[0] + self.cfg.kp * (pos[0] - self.p) + self.cfg.kd * (vel[0] - self.v)
        return _clip_norm(a, self.limits.a_max), pos[0]

    def brake_accel(self):
        sp = np.linalg.norm(self.v)
        if sp == 0:
            return np.zeros(2)
        return -self.v / sp * min(self.limits.a_max, sp / self.dt)

    def predicted_margin(self, v_next, braking: bool) -> float:
        """Min clearance − R to the discs (constant-velocity prediction) of the robot
        moving at ``v_next`` (braking at a_max if ``braking``)."""
        if len(self.discs) == 0:
            return np.inf
        sp = float(np.linalg.norm(v_next))
        t_stop = sp / self.limits.a_max
        taus = np.arange(0.0, t_stop + 0.5 + 1e-9, self.cfg.horizon_step)
        if braking and sp > 0:
            tt = np.minimum(taus, t_stop)
            dist = sp * tt - 0.5 * self.limits.a_max * tt * tt
            pos = self.p + np.outer(dist / sp, v_next)
        else:
            pos = self.p + np.outer(taus, v_next)
        c = self.discs.predict(taus)
        return float((np.linalg.norm(pos[:, None] - c, axis=-1) - self.discs.r).min() - self.R)

    def evade(self) -> tuple[np.ndarray, float]:
        """Emergency manoeuvre of the holonomic robot: among braking, coasting
        and side-steps — full acceleration in one of 16 directions for 0.2,
        0.4, 0.8 or the whole ``horizon`` seconds, then braking (speed
        clipped at v_max) — the one with the largest predicted minimum
        clearance over ``horizon`` (static map exact, discs at constant
        velocity) → (next velocity, margin). Short side-steps matter in
        pockets, where a full-horizon dash in any direction meets a wall."""
        lim, h = self.limits, self.cfg.horizon_step
        n_t = int(round(self.cfg.horizon / h))
        ang = np.linspace(0, 2 * np.pi, 16, endpoint=False)
        dirs = np.stack([np.cos(ang), np.sin(ang)], 1)
        pushes = [0.2, 0.4, 0.8, self.cfg.horizon]
        acc = np.vstack([np.zeros(2), *[lim.a_max * dirs for _ in pushes]])
        push_t = np.r_[np.inf, np.repeat(pushes, len(ang))]  # coast: "push" nothing, forever
        cands = len(acc) + 1  # + braking
        push_t = np.r_[push_t, 0.0]
        acc = np.vstack([acc, np.zeros(2)])
        vel = np.empty((cands, n_t, 2))
        v = np.repeat(self.v[None], cands, 0)
        for j in range(n_t):
            tj = j * h
            sp = np.linalg.norm(v, axis=1, keepdims=True)
            brake = -v / np.maximum(sp, 1e-300) * np.minimum(lim.a_max, sp / h)
            pushing = (tj < push_t)[:, None] & np.isfinite(push_t)[:, None]
            coasting = ~np.isfinite(push_t)[:, None]
            a = np.where(pushing, acc, np.where(coasting, 0.0, brake))
            v = v + a * h
            n = np.linalg.norm(v, axis=1, keepdims=True)
            v = np.where(n > lim.v_max, v * lim.v_max / np.maximum(n, 1e-300), v)
            vel[:, j] = v
        pos = self.p + np.cumsum(vel * h, axis=1)  # (C, T, 2)
        taus = h * np.arange(1, n_t + 1)
        clr = self.grid.clearance(pos.reshape(-1, 2)).reshape(cands, n_t)
        if len(self.discs):
            c = self.discs.predict(taus)  # (T, M, 2)
            dd = (np.linalg.norm(pos[:, :, None] - c[None], axis=-1) - self.discs.r).min(-1)
            clr = np.minimum(clr, dd)
        # 1-Lipschitz slack between samples, then the robot radius
        slack = 0.5 * h * np.linalg.norm(vel, axis=-1)
        margin = (clr - slack).min(axis=1) - self.R
        k = int(np.argmax(margin))
        sp = float(np.linalg.norm(self.v))
        if push_t[k] == 0.0:  # braking
            first = -self.v / sp * min(lim.a_max, sp / self.dt) if sp > 0 else np.zeros(2)
        else:
            first = acc[k]
        return _clip_norm(self.v + first * self.dt, lim.v_max), float(margin[k])


def _dedup(path) -> np.ndarray:
    p = np.asarray(path, dtype=np.float64)
    return p[np.r_[True, np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-9]]


def _arc(path) -> np.ndarray:
    """(K,) arc length at the vertices of a (K, 2) polyline."""
    return np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))]


def _locate(path, s_vert, s) -> np.ndarray:
    """Points at arc lengths ``s`` of a polyline → (T, 2)."""
    s = np.clip(np.atleast_1d(np.asarray(s, dtype=np.float64)), 0.0, s_vert[-1])
    if len(path) == 1:
        return np.repeat(path, len(s), 0)
    i = np.clip(np.searchsorted(s_vert, s, side="right") - 1, 0, len(path) - 2)
    ds = s_vert[i + 1] - s_vert[i]
    f = np.where(ds > 0, (s - s_vert[i]) / np.where(ds > 0, ds, 1), 0.0)
    return path[i] + f[:, None] * (path[i + 1] - path[i])


def _nearest_arc(path, s_vert, p) -> float:
    """Arc length of the point of the polyline nearest to ``p``."""
    if len(path) < 2:
        return 0.0
    a = path[:-1]
    v = path[1:] - a
    vv = np.einsum("ij,ij->i", v, v)
    t = np.clip(np.einsum("ij,ij->i", p - a, v) / np.where(vv > 0, vv, 1), 0, 1)
    d = np.linalg.norm(a + t[:, None] * v - p, axis=1)
    k = int(np.argmin(d))
    return float(s_vert[k] + t[k] * np.sqrt(vv[k]))


def _proj_speed(v, path) -> float:
    d = path[1] - path[0] if len(path) > 1 else np.zeros(2)
    n = np.linalg.norm(d)
    return max(0.0, float(v @ d) / n) if n > 0 else 0.0


def _clip_norm(a, m):
    n = float(np.linalg.norm(a))
    return a * (m / n) if n > m else a


def run_episode(
    grid: OccupancyGrid,
    start,
    goal,
    planner: str = "hevc",
    obstacles=(),
    robot_radius: float = 0.2,
    limits: Limits | None = None,
    clearance: float | None = None,
    dt: float = 0.05,
    time_limit: float = 30.0,
    goal_tolerance: float = 0.15,
    seed: int = 0,
    planner_options: dict | None = None,
    local: str | None = None,
    config: ExecutorConfig | None = None,
) -> Episode:
    """Simulate one episode (module docstring) and return its :class:`Episode`.

    Parameters
    ----------
    grid : OccupancyGrid
        The static 2D map.
    start, goal : (2,) float
        World metres; the start must have clearance > ``robot_radius``, the
        goal clearance ≥ Δ.
    planner : str
        A name from :data:`hevc_otpa.sim.KNOWN_PLANNERS`.
    obstacles : sequence of MovingDisc
    robot_radius : float
        R, metres.
    limits : Limits
        Actuation limits (default ``Limits()``).
    clearance : float, optional
        The planners' margin Δ ≥ R (default ``R + max(0.05, R/4)``).
    dt, time_limit : float
        Control step and episode length, seconds.
    goal_tolerance : float
        Metres.
    seed : int
        Seeds the random-walk discs and the sampling planners.
    planner_options : dict, optional
        Extra keyword arguments for the planner (e.g. ``weights``).
    local : {"track", "dwa"}, optional
        Local executor; default ``"dwa"`` for ``"hybrid-astar"``, else ``"track"``.
    config : ExecutorConfig, optional
    """
    limits = Limits() if limits is None else limits
    start, goal, R, delta, dt, time_limit, tol = _check_inputs(
        grid, start, goal, robot_radius, clearance, limits, dt, time_limit, goal_tolerance
    )
    planner = _pl.check_planner(planner)
    if local is None:
        local = "dwa" if planner == "hybrid-astar" else "track"
    if local not in ("track", "dwa"):
        raise InvalidInputError(f"local must be 'track' or 'dwa', got {local!r}")
    if planner_options is not None and not isinstance(planner_options, dict):
        raise InvalidInputError(
            f"planner_options must be a dict, got {type(planner_options).__name__}"
        )
    try:
        seed = int(seed)
    except (TypeError, ValueError):
        raise InvalidInputError(f"seed must be an integer, got {seed!r}") from None
    cfg = ExecutorConfig() if config is None else config
    if not isinstance(cfg, ExecutorConfig):
        raise InvalidInputError(f"config must be an ExecutorConfig, got {type(cfg).__name__}")
    discs = DiscSet(obstacles, grid.bounds, seed)
    if len(discs):
        gap = np.linalg.norm(discs.c - start, axis=1) - discs.r
        if gap.min() <= R:
            k = int(np.argmin(gap))
            raise InvalidInputError(
                f"obstacles[{k}] overlaps the robot at the start (gap {gap[k]:.3g} m <= R {R})"
            )
    run = _Run(
        grid, start, goal, planner, local, discs, R, delta, limits, dt, cfg, seed, planner_options
    )

    n_max = int(np.ceil(time_limit / dt - 1e-9))
    T = [0.0]
    P = [start.copy()]
    Vs = [np.zeros(2)]
    REF = [np.full(2, np.nan)]
    HEAD = [run.theta]
    OBS = [discs.c.copy()]
    d0 = float(grid.clearance(start[None])[0])
    if len(discs):
        d0 = min(d0, float((np.linalg.norm(discs.c - start, axis=1) - discs.r).min()))
    CLR = [d0 - R]
    MODE = ["start"]
    reason = "timeout"
    run.replan(0.0, None)
    if local == "dwa" and run.path is not None:
        d = run.path[1] - run.path[0] if len(run.path) > 1 else goal - start
        run.theta = float(np.arctan2(d[1], d[0]))
        HEAD[0] = run.theta
    for k in range(1, n_max + 1):
        now = (k - 1) * dt
        mode = "brake"
        ref_pt = np.full(2, np.nan)
        if local == "track":
            if run.ref is None:
                if now >= run.next_try:
                    run.replan(now, None)
            else:
                bad, s_bad = run._threat(run.ref, now - run.t_ref)
                pos_now = run.ref.sample([now - run.t_ref], accel=False)[0][0]
                off = np.linalg.norm(pos_now - run.p) > cfg.track_error
                if (bad or off) and now >= run.next_try:
                    run.replan(now, s_bad)
                elif not (bad or off) and now >= run.next_refresh:
                    run.refresh(now)
            if run.ref is not None:
                a, ref_pt = run.track_accel(now)
                mode = "track"
            else:
                a = run.brake_accel()
            v_new = _clip_norm(run.v + a * dt, limits.v_max)
            braking = run.ref is None
            m_cmd = run.predicted_margin(v_new, braking)
            if m_cmd < cfg.brake_margin + (delta - R if braking else 0.0):
                # emergency: brake or evade, whichever keeps more clearance
                v_e, m_e = run.evade()
                if m_e > m_cmd and (m_cmd < cfg.brake_margin or braking):
                    v_new, mode = v_e, "emergency"
            th_new = float(np.arctan2(v_new[1], v_new[0])) if np.any(v_new) else run.theta
        else:
            v_new, th_new, mode, ref_pt = _dwa_step(run, now, goal)
        p_new = run.p + v_new * dt
        c_old = discs.c.copy()
        discs.step(dt)
        clr = (
            grid.segment_clearance(run.p, p_new)
            if np.any(p_new != run.p)
            else float(grid.clearance(run.p[None])[0])
        )
        if len(discs):
            dd = _seg_point_dist(run.p - c_old, p_new - discs.c) - discs.r
            clr = min(clr, float(dd.min()))
        run.p, run.v, run.theta = p_new, v_new, th_new
        T.append(k * dt)
        P.append(p_new.copy())
        Vs.append(v_new.copy())
        REF.append(ref_pt)
        HEAD.append(th_new)
        OBS.append(discs.c.copy())
        CLR.append(clr - R)
        MODE.append(mode)
        if clr - R < 0:
            reason = "collision"
            break
        if np.linalg.norm(p_new - goal) <= tol:
            reason = "goal"
            break
    P = np.array(P)
    CLR = np.array(CLR)
    success = reason == "goal"
    return Episode(
        success=success,
        collided=reason == "collision",
        reason=reason,
        min_clearance=float(CLR.min()),
        replans=max(0, run.n_calls - 1),
        time_to_goal=float(T[-1]) if success else float("nan"),
        path_length=float(np.linalg.norm(np.diff(P, axis=0), axis=1).sum()),
        planning_time=float(sum(run.planning_times)),
        planning_times=list(run.planning_times),
        t=np.array(T),
        position=P,
        velocity=np.array(Vs),
        reference=np.array(REF),
        heading=np.array(HEAD),
        obstacle_positions=np.array(OBS).reshape(len(T), len(discs), 2),
        obstacle_radii=discs.r.copy(),
        step_clearance=CLR,
        mode=np.array(MODE),
        events=run.events,
        planner=planner,
        local=local,
        seed=seed,
        start=start,
        goal=goal,
        robot_radius=R,
        clearance=delta,
        limits=limits,
        dt=dt,
        goal_tolerance=tol,
        grid=grid,
    )


def _dwa_step(run: _Run, now: float, goal):
    """One DWA control step; replans the global path when stuck or missing."""
    cfg, lim, dt = run.cfg, run.limits, run.dt
    if run.planner == "hybrid-astar":
        run.options["start_heading"] = run.theta
    if run.path is None:
        if now >= run.next_try:
            run.replan(now, None)
            run.progress_mark = (now, _progress(run))
    elif now >= run.next_refresh and run.refresh(now):
        run.progress_mark = (now, _progress(run))
    elif now - run.progress_mark[0] >= cfg.stuck_time:
        if _progress(run) - run.progress_mark[1] < cfg.stuck_progress and now >= run.next_try:
            old_path, old_ref = run.path, run.ref
            run.path = run.ref = None
            if not run.replan(now, None):
                run.path, run.ref = old_path, old_ref
        run.progress_mark = (now, _progress(run))
    # without a global path DWA still runs, aimed at the goal: standing
    # still is no defence against a moving disc
    carrot = goal if run.path is None else _carrot(run, cfg.dwa.lookahead)
    heading = np.array([np.cos(run.theta), np.sin(run.theta)])
    sp = float(run.v @ heading)  # signed: DWA may back up
    vc, wc, ok = dwa_command(
        run.p, run.theta, sp, run.w, carrot, goal, run.grid, run.discs, run.R, lim, dt, cfg.dwa
    )
    mode = "dwa" if ok else "emergency"
    run.w = wc
    th = run.theta + wc * dt
    v_new = vc * np.array([np.cos(th), np.sin(th)])
    if not ok or run.predicted_margin(v_new, False) < cfg.brake_margin:
        vb = np.sign(sp) * max(0.0, abs(sp) - lim.a_max * dt) * heading
        if run.predicted_margin(vb, True) > run.predicted_margin(v_new, False):
            v_new, th, mode, run.w = vb, run.theta, "emergency", 0.0
    return v_new, th, mode, carrot


def _progress(run: _Run) -> float:
    """Arc length along the current global path of the point nearest the robot."""
    if run.ref is None:
        return 0.0
    return run._arc_of(run.ref)


def _carrot(run: _Run, lookahead: float) -> np.ndarray:
    if run.ref is None:
        return run.goal
    s = _progress(run)
    return run.ref.locate([s + lookahead])[0]
