"""End-effector path → certified joint path (issue "Arm, part 1").

:func:`workspace_to_joint_path` turns a (K, 3) end-effector path (e.g. from
``ho.plan(grid3d, ..., method="theta*")``) into a joint path whose every
configuration and every straight joint-space segment is Δ-safe for the whole
arm (sphere model against the grid, joint limits, self-collision), certified
with :meth:`Robot.segment_is_safe`.

Workspace route
    The ee path is densified (``step`` metres), each point is solved by IK
    (position only, or position + the start orientation) seeded from the
    previous solution with the continuity term and no random restarts; while
    the arm's clearance is below ``Δ + margin`` the configuration is pushed
    along the null-space projection (I − J⁺J) of the clearance gradient and
    re-solved onto the target. A joint jump ``‖Δq‖∞ > max_joint_step``, an
    IK failure, or a segment that does not certify ends the route.

Joint-space route (fallback)
    A Δ-safe goal configuration is found by IK at the path's last point
    (null-space pushed, several seeds), then OMPL RRT-Connect plans in the
    joint box with our certified motion validator, shortcut with
    ``PathSimplifier`` and re-certified (:mod:`hevc_otpa.ompl_backend`).
    Intermediate ee points are then not followed.

``JointPath.route`` says which route produced the result; its diagnostics
record why the workspace route was abandoned.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import InvalidInputError, PlanningError
from .world import as_world


class IKError(PlanningError):
    """No (safe) inverse-kinematics solution for a required target."""

    stage = "ik"


class JointPathError(PlanningError):
    """Neither the workspace route nor joint-space planning gave a certified path."""

    stage = "joint path"


@dataclass
class JointPath:
    """Result of :func:`workspace_to_joint_path`.

    Attributes
    ----------
    q : (N, nq) float64
        Joint waypoints, ``q[0]`` = the start; every configuration and every
        straight segment ``q[i] → q[i+1]`` is certified Δ-safe.
    route : {"workspace", "joint-space"}
        "workspace": ``q[i]`` places the end effector on ``ee_path[i]``
        (the densified input path). "joint-space": planned by OMPL between the
        start and a goal IK solution; intermediate points are not followed.
    ee_path : (N, 3) float64
        The end-effector targets (workspace route) or FK positions of ``q``
        (joint-space route).
    diagnostics : dict
        Timings, IK errors, clearances, and for a fallback the reason the
        workspace route failed (``workspace_failure``).
    """

    q: np.ndarray
    route: str
    ee_path: np.ndarray
    diagnostics: dict[str, Any] = field(default_factory=dict)


#: Joint-space planners of :func:`plan_joint`.
JOINT_PLANNERS = ("rrt-connect", "ompl-rrt-connect", "ompl-rrtstar")


def plan_joint(
    robot: Any,
    world: Any,
    q_start: Any,
    q_goal: Any,
    clearance: float = 0.0,
    *,
    planner: str = "rrt-connect",
    timeout: float = 1.0,
    seed: int = 1,
    range: float = 0.6,  # noqa: A002 (OMPL's name for the extension length)
    simplify: bool = True,
    shortcuts: int = 24,
    self_clearance: float = 0.0,
) -> JointPath:
    """A certified joint-space path ``q_start → q_goal`` (a :class:`JointPath`,
    route ``"joint-space"``).

    ``planner="rrt-connect"`` runs RRT-Connect in the Rust core: every tree
    state passes :meth:`Robot.is_safe` and every edge is certified
    (:meth:`Robot.segment_is_safe`) at ``clearance`` (Δ, m), then the path is
    shortcut greedily and at ``shortcuts`` random pairs, each new segment
    certified. ``"ompl-rrt-connect"`` / ``"ompl-rrtstar"`` run OMPL with the
    same checks (the baseline). ``range`` is the longest tree edge (rad),
    ``timeout`` the search budget (s); the same seed gives the same path.

    Raises
    ------
    InvalidInputError
        Bad shapes, a start or goal that is not Δ-safe, an unknown planner.
    JointPathError
        No path within the budget (the message says which limit stopped it).
    """
    from .world import as_world

    w = as_world(world)
    qa, qb = robot.check_q(q_start, "q_start"), robot.check_q(q_goal, "q_goal")
    if planner not in JOINT_PLANNERS:
        raise InvalidInputError(f"planner must be one of {JOINT_PLANNERS}, got {planner!r}")
    t0 = time.perf_counter()
    if planner != "rrt-connect":
        for name, q in (("q_start", qa), ("q_goal", qb)):
            v = robot.check(q, w, clearance, self_clearance=self_clearance)
            if v[0] != "safe":
                raise InvalidInputError(f"{name} is not Δ-safe: {v}")
        res = plan_joint_space(
            robot,
            w,
            qa,
            qb,
            clearance,
            planner=planner.removeprefix("ompl-").replace("-", ""),
            time_limit=timeout,
            seed=seed,
            simplify=simplify,
        )
        Q = np.asarray(res.path)
        stats = {"status": res.status, "raw_waypoints": len(res.raw_path), **res.stats}
    else:
        status, Q, stats = robot.collision_env(w).plan(
            qa,
            qb,
            float(clearance),
            float(self_clearance),
            float(range),
            float(timeout),
            200_000,
            int(seed),
            int(shortcuts),
            bool(simplify),
        )
        if status in ("invalid-start", "invalid-goal"):
            which = "q_start" if status == "invalid-start" else "q_goal"
            q = qa if which == "q_start" else qb
            v = robot.check(q, w, clearance, self_clearance=self_clearance)
            raise InvalidInputError(f"{which} is not Δ-safe: {v}")
        if status != "solved":
            raise JointPathError(
                f"rrt-connect found no certified joint path ({status} after "
                f"{stats['iterations']} extensions, {stats['nodes']} nodes, "
                f"{stats['search_s']:.3f} s)"
            )
        Q = np.asarray(Q)
    ee = np.array([robot.ee_position(q) for q in Q])
    diag = {
        "planner": planner,
        "runtime_s": time.perf_counter() - t0,
        "certified": True,
        "clearance": float(clearance),
        **stats,
    }
    return JointPath(Q, "joint-space", ee, diag)


def plan_joint_space(
    robot: Any,
    grid: Any,
    q_a: np.ndarray,
    q_b: np.ndarray,
    clearance: float,
    *,
    planner: str = "rrtconnect",
    time_limit: float = 2.0,
    seed: int = 1,
    simplify: bool = True,
) -> Any:
    """A certified joint-space path ``q_a → q_b`` by OMPL (``OMPLResult``):
    states must be Δ-safe (:meth:`Robot.is_safe`) and every edge certified
    (:meth:`Robot.segment_is_safe`); unbounded joints are sampled in [−π, π]."""
    from . import ompl_backend

    grid = as_world(grid)
    lo = np.where(np.isfinite(robot.lower), robot.lower, -math.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, math.pi)
    return ompl_backend.plan_joint_path(
        lo,
        hi,
        q_a,
        q_b,
        lambda q: robot.is_safe(q, grid, clearance),
        lambda a, b: robot.segment_is_safe(a, b, grid, clearance),
        planner=planner,
        time_limit=time_limit,
        seed=seed,
        simplify=simplify,
    )


def densify(path: np.ndarray, step: float) -> np.ndarray:
    """Insert points so consecutive points are at most ``step`` apart (endpoints kept)."""
    out = [path[0]]
    for a, b in zip(path[:-1], path[1:], strict=True):
        n = max(1, math.ceil(float(np.linalg.norm(b - a)) / step))
        t = np.arange(1, n + 1)[:, None] / n
        out.extend(a + t * (b - a))
    return np.asarray(out, dtype=np.float64)


class _Failure(Exception):
    def __init__(self, index: int, reason: str) -> None:
        super().__init__(reason)
        self.index = index
        self.reason = reason


def _target(p: np.ndarray, R: np.ndarray | None) -> np.ndarray:
    if R is None:
        return p
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


def _push(
    robot: Any,
    grid: Any,
    q: np.ndarray,
    target: np.ndarray,
    want: float,
    cfg: Any,
    rows: int,
    iters: int,
    max_step: float,
    tol: float,
) -> tuple[np.ndarray, float, int]:
    """Null-space ascent of the arm clearance at a fixed ee target.

    The direction is the null-space projection of Σ_i w_i ∇c_i over the
    links below ``want`` (w_i = want − c_i, c_i the exact link clearance):
    pushing only the single closest link zig-zags when two of them compete
    (e.g. a wrist between an instrument and a tray wall)."""

    cap = want + 1e-9  # values above want are not used

    def evaluate(qv: np.ndarray) -> tuple[float, np.ndarray]:
        vals, grads = robot.clearance(qv, grid, return_all=True, cap=cap)
        w = np.maximum(want - vals, 0.0)
        return float(vals.min()), (w @ grads if w.any() else grads[int(np.argmin(vals))])

    c, g = evaluate(q)
    n = 0
    step = max_step
    while c < want and n < iters and step > 1e-4:
        n += 1
        J = robot.jacobian(q)[:rows]
        N = np.eye(robot.nv) - np.linalg.pinv(J, rcond=1e-6) @ J
        d = N @ g
        m = float(np.abs(d).max())
        if m < 1e-12:
            break
        cand = np.clip(q + (step / m) * d, robot.lower, robot.upper)
        sol = robot.ik(target, cand, config=cfg, q_prev=cand)
        if not sol.success or sol.pos_error > tol:
            step *= 0.5
            continue
        c2, g2 = evaluate(sol.q)
        if c2 > c:
            q, c, g = sol.q, c2, g2
        else:
            step *= 0.5
    return q, float(c), n


def workspace_to_joint_path(
    robot: Any,
    grid: Any,
    ee_path: Any,
    q_start: Any,
    clearance: float,
    *,
    step: float = 0.005,
    margin: float = 0.01,
    keep_orientation: bool = False,
    max_joint_step: float = 0.15,
    start_tolerance: float = 0.01,
    ik_tolerance: float = 1e-4,
    ik_config: Any = None,
    nullspace_iterations: int = 10,
    nullspace_step: float = 0.05,
    fallback: bool = True,
    q_goal: Any = None,
    goal_attempts: int = 8,
    planner: str = "rrt-connect",
    time_limit: float = 2.0,
    seed: int = 1,
    simplify: bool = True,
    certify: bool = True,
) -> JointPath:
    """Convert an end-effector path into a certified Δ-safe joint path.

    Parameters
    ----------
    robot : Robot
    grid : Scene, World or OccupancyGrid (3D)
        The world every configuration and segment is certified against.
    ee_path : (K, 3) array-like
        End-effector positions (m), world frame, K >= 1; the first must be
        within ``start_tolerance`` of FK(``q_start``) (it is replaced by it).
    q_start : (nq,)
        Start configuration; must be Δ-safe.
    clearance : float
        Δ (m) for every robot sphere along the whole motion.
    step : float
        Maximum spacing of the densified ee path (m).
    margin : float
        Null-space pushing runs while the arm clearance is below Δ + margin.
    keep_orientation : bool
        Hold the start orientation of the end effector (pose IK) instead of
        position-only targets.
    max_joint_step : float
        Largest allowed ‖q_k − q_{k−1}‖∞ between consecutive points (rad / m).
    ik_tolerance : float
        Position error accepted per point (m).
    ik_config : IKConfig, optional
        Base IK settings (restarts are disabled on the workspace route).
    nullspace_iterations, nullspace_step : int, float
        Budget and max joint step (rad) of the clearance push per point.
    fallback : bool
        Plan in joint space with OMPL when the workspace route fails.
    q_goal : (nq,), optional
        Goal configuration for the fallback (default: found by IK).
    goal_attempts : int
        IK seeds tried for a Δ-safe goal configuration.
    planner, time_limit, seed, simplify
        Fallback planner settings (see :func:`hevc_otpa.ompl_backend.plan_joint_path`);
        ``seed`` also fixes the goal IK restarts. OMPL's RNG is process-global.
    certify : bool
        Certify every straight segment of the workspace route (default). With
        False only the configurations are checked (Δ-safe, with the
        null-space margin) and ``diagnostics["certified"]`` is False: for a
        caller that certifies the final motion itself, e.g. the smoothing
        stage's chord cover, which is ~2× cheaper than certifying the
        5 mm segments one by one.

    Raises
    ------
    InvalidInputError
        Malformed input, unsafe start, or ee_path[0] far from FK(q_start).
    IKError
        The last ee point has no Δ-safe IK solution (e.g. unreachable).
    JointPathError
        Both routes failed (or the workspace route failed and ``fallback``
        is off).
    """
    from .ik import IKConfig

    t0 = time.perf_counter()
    delta = float(clearance)
    if not (math.isfinite(delta) and delta >= 0):
        raise InvalidInputError(f"clearance must be finite and >= 0, got {clearance!r}")
    grid = as_world(grid)  # a Scene, World or 3D OccupancyGrid
    P = np.asarray(ee_path, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 3 or len(P) < 1 or not np.isfinite(P).all():
        raise InvalidInputError(f"ee_path must be a finite (K, 3) array, got shape {P.shape}")
    if not (step > 0 and max_joint_step > 0):
        raise InvalidInputError("step and max_joint_step must be > 0")
    q0 = robot.check_q(q_start, "q_start").copy()
    verdict = robot.check(q0, grid, delta)
    if verdict[0] != "safe":
        raise InvalidInputError(f"q_start is not Δ-safe: {verdict}")
    M0 = robot.fk(q0)
    p0 = M0[:3, 3]
    if float(np.linalg.norm(P[0] - p0)) > start_tolerance:
        raise InvalidInputError(
            f"ee_path[0] = {P[0].tolist()} is {np.linalg.norm(P[0] - p0):.4f} m from "
            f"FK(q_start) = {p0.tolist()} (start_tolerance {start_tolerance} m)"
        )
    P = P.copy()
    P[0] = p0
    R = M0[:3, :3].copy() if keep_orientation else None
    rows = 6 if keep_orientation else 3
    base = IKConfig() if ik_config is None else ik_config
    cfg = base.replace(max_restarts=0, time_budget=None)
    dense = densify(P, float(step)) if len(P) > 1 else P

    def push(q: np.ndarray, target: np.ndarray, iters: int) -> tuple[np.ndarray, float, int]:
        return _push(
            robot, grid, q, target, delta + margin, cfg, rows, iters, nullspace_step, ik_tolerance
        )

    diag: dict[str, Any] = {"n_input": len(P), "n_dense": len(dense), "clearance": delta}

    # ------------------------------------------------------------ workspace route
    t1 = time.perf_counter()
    qs = [q0]
    pushes = 0
    min_c = float(robot.clearance(q0, grid, gradient=False))
    max_err = 0.0
    try:
        q = q0
        for k in range(1, len(dense)):
            tgt = _target(dense[k], R)
            sol = robot.ik(tgt, q, config=cfg, q_prev=q)
            if not sol.success or sol.pos_error > ik_tolerance:
                raise _Failure(
                    k, f"IK failed at point {k} ({sol.reason}, error {sol.pos_error:.2e} m)"
                )
            qn, c, n = push(sol.q, tgt, nullspace_iterations)
            pushes += n
            jump = float(np.abs(qn - q).max())
            if jump > max_joint_step:
                raise _Failure(
                    k, f"joint jump {jump:.3f} > max_joint_step {max_joint_step} at point {k}"
                )
            if c < delta or not robot.is_safe(qn, grid, delta):
                raise _Failure(k, f"configuration at point {k} not Δ-safe (clearance {c:.4f} m)")
            if certify and not robot.segment_is_safe(q, qn, grid, delta):
                raise _Failure(k, f"segment {k - 1}→{k} does not certify Δ-safe")
            max_err = max(max_err, float(np.linalg.norm(robot.ee_position(qn) - dense[k])))
            min_c = min(min_c, c)
            qs.append(qn)
            q = qn
    except _Failure as f:
        failure: _Failure | None = f
    else:
        failure = None
    diag["workspace_s"] = time.perf_counter() - t1
    diag["nullspace_steps"] = pushes
    if failure is None:
        diag.update(
            max_ee_error=max_err,
            min_clearance=min_c,
            runtime_s=time.perf_counter() - t0,
            certified=bool(certify),
        )
        return JointPath(np.array(qs), "workspace", dense, diag)
    diag["workspace_failure"] = failure.reason
    diag["workspace_failed_at"] = failure.index
    diag["workspace_points_done"] = len(qs)
    if not fallback:
        raise JointPathError(f"workspace route failed: {failure.reason} (fallback disabled)")

    # ------------------------------------------------------------ joint-space route
    goal = dense[-1]
    tgt = _target(goal, R)
    if q_goal is not None:
        qg = robot.check_q(q_goal, "q_goal").copy()
        if not robot.is_safe(qg, grid, delta):
            raise IKError("q_goal is not Δ-safe")
    else:
        qg = None
        reasons = []
        seeds = [qs[-1], q0, np.asarray(robot.ready)]
        for a in range(goal_attempts):
            seed_q = seeds[a] if a < len(seeds) else robot.random_configuration(seed * 1000 + a)
            sol = robot.ik(tgt, seed_q, config=base.replace(seed=seed * 1000 + a))
            reasons.append(sol.reason)
            if not sol.success or sol.pos_error > ik_tolerance:
                if sol.reason == "unreachable":
                    break
                continue
            cand, c, _ = push(sol.q, tgt, 3 * nullspace_iterations)
            if robot.is_safe(cand, grid, delta):
                qg = cand
                break
        if qg is None:
            raise IKError(
                f"no Δ-safe IK solution for the final ee target {goal.tolist()} "
                f"(IK outcomes: {sorted(set(reasons))}; workspace route: {failure.reason})"
            )
    t2 = time.perf_counter()
    try:
        res = plan_joint(
            robot,
            grid,
            q0,
            qg,
            delta,
            planner=planner,
            timeout=time_limit,
            seed=seed,
            simplify=simplify,
        )
    except PlanningError as exc:
        raise JointPathError(
            f"workspace route failed ({failure.reason}) and joint-space planning failed: {exc}"
        ) from exc
    diag["joint_space_s"] = time.perf_counter() - t2
    diag["joint_planner"] = dict(res.diagnostics)
    Q = res.q
    ee = np.array([robot.ee_position(qv) for qv in Q])
    diag["goal_ee_error"] = float(np.linalg.norm(ee[-1] - goal))
    diag["min_clearance"] = float(robot.clearance_many(Q, grid).min())
    diag["runtime_s"] = time.perf_counter() - t0
    diag["certified"] = True
    return JointPath(Q, "joint-space", ee, diag)
