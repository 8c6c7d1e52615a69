"""The staged solve of the paper (§10, §14): scene → trajectory.

:func:`plan_trajectory` runs, in order, and times each stage:

grid
    ``scene.to_grid`` over the robot's reach box (cached per scene,
    resolution and bounds) and the HEVC lattice for the end-effector margin
    (cached by the grid). Reported separately: it is paid once per scene.
search
    HEVC (or another ``ho.plan`` method) in 3D for the end-effector point,
    with margin ``ee_clearance`` (default Δ + the largest hand sphere,
    lowered to what the start and goal points allow).
ik
    :func:`hevc_otpa.workspace_to_joint_path` — damped-least-squares IK
    along the densified path with the null-space clearance push, certified
    segment by segment (OMPL RRT-Connect in joint space as the fallback);
    for a joint or pose goal, the last configuration is joined to the goal
    configuration by a certified segment (or an RRT-Connect plan).
smoothing
    :func:`hevc_otpa.smooth` — the B-spline SQP, certified by its chord cover.
retiming
    :func:`hevc_otpa.retime` — TOPP-RA with velocity, acceleration and
    torque limits, verified independently on the samples.
certification
    An independent check of the sampled trajectory: exact sphere clearance
    and joint limits at every sample of a 100 Hz subsampling (the chord
    cover of the smoothing stage already certified every point of the
    geometric path the samples lie on).

Every failure raises a ``PlanningError`` subclass naming its stage and
carrying the partial results (``exc.partial``, a dict).
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from typing import Any

import numpy as np
import pinocchio as pin

from . import metrics as mt
from .errors import InvalidInputError, NoPathError, PlanningError
from .world import as_world

__all__ = ["plan_trajectory", "reach_bounds", "scene_grid", "sampled_clearance"]

_GRID_CACHE: OrderedDict[tuple, Any] = OrderedDict()
_GRID_CACHE_SIZE = 4


class CertificationError(PlanningError):
    """The final, independent check of the sampled trajectory failed (a bug guard)."""

    stage = "certification"


def reach_bounds(robot: Any, margin: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned box (m) that holds every robot sphere in every configuration."""
    c = np.asarray(robot.reach_center, dtype=np.float64)
    r = float(robot.reach)
    if not math.isfinite(r):
        raise InvalidInputError(f"robot {robot.name!r} has an unbounded reach: pass bounds=")
    chk = robot._collision()
    pad = r + float(chk.rmax) + margin
    return c - pad, c + pad


def scene_grid(scene: Any, resolution: float, bounds: Any) -> Any:
    """``scene.to_grid(resolution, bounds)``, cached on the scene's content
    (numbers and mesh bytes, :meth:`Scene.content_key`)."""
    lo, hi = (np.asarray(b, dtype=np.float64) for b in bounds)
    key = (scene.content_key(), float(resolution), lo.tobytes(), hi.tobytes())
    grid = _GRID_CACHE.get(key)
    if grid is None:
        grid = scene.to_grid(resolution, bounds=(lo, hi))
        _GRID_CACHE[key] = grid
        while len(_GRID_CACHE) > _GRID_CACHE_SIZE:
            _GRID_CACHE.popitem(last=False)
    else:
        _GRID_CACHE.move_to_end(key)
    return grid


def sampled_clearance(robot: Any, world: Any, Q: np.ndarray) -> np.ndarray:
    """Exact clearance (T,) of the robot's collision geometry to ``world`` (a
    Scene, World or OccupancyGrid) at each row of Q (T, nq), metres."""
    return robot.clearance_many(np.atleast_2d(np.asarray(Q, dtype=np.float64)), world, cap=10.0)


def _why(verdict: tuple, delta: float) -> str:
    """A :meth:`Robot.check` verdict in words."""
    kind, a, b, d = verdict
    if kind == "limits":
        return f"joint {a} is outside its limits"
    if kind == "collision":
        hint = ""
        if d <= 0.0:
            hint = (
                "; if the robot stands on it, declare the contact in the scene's "
                f"allowed_contacts, e.g. [{a}, {b}]"
            )
        return f"link {a} is {d:.4f} m from {b!r} (< Δ = {delta} m){hint}"
    return f"links {a} and {b} are {d:.4f} m apart (self-collision)"


def _goal(robot: Any, goal: Any, kind: str | None) -> tuple[str, np.ndarray]:
    g = np.asarray(goal, dtype=np.float64)
    if not np.isfinite(g).all():
        raise InvalidInputError(f"goal must be finite, got {g.tolist()}")
    if kind is None:
        if g.shape == (4, 4):
            kind = "pose"
        elif g.shape == (robot.nq,) and robot.nq != 3:
            kind = "joints"
        elif g.shape == (3,) and robot.nq != 3:
            kind = "position"
        else:
            raise InvalidInputError(
                f"goal must be ({robot.nq},) joints, (3,) position or (4, 4) pose, got shape "
                f"{g.shape} (pass goal_kind= when nq == 3)"
            )
    expected = {"joints": (robot.nq,), "position": (3,), "pose": (4, 4)}
    if kind not in expected:
        raise InvalidInputError(f"goal_kind must be one of {sorted(expected)}, got {kind!r}")
    if g.shape != expected[kind]:
        raise InvalidInputError(f"a {kind} goal must have shape {expected[kind]}, got {g.shape}")
    if kind == "pose":
        R = g[:3, :3]
        if not (np.allclose(R.T @ R, np.eye(3), atol=1e-6) and np.allclose(g[3], [0, 0, 0, 1])):
            raise InvalidInputError("a pose goal must be a rigid homogeneous transform")
    return kind, g


def _hand_radius(robot: Any) -> float:
    """Largest sphere radius on the links carried by the last joint (m)."""
    chk = robot._collision()
    last = chk.joint.max()
    r = chk.radii[chk.joint == last]
    return float(r.max()) if len(r) else 0.0


def _join(robot, grid, qa, qb, delta, seed, time_limit) -> np.ndarray:
    """Certified joint path qa → qb: the straight segment or an RRT-Connect plan."""
    if np.array_equal(qa, qb):
        return np.array([qa])
    if robot.segment_is_safe(qa, qb, grid, delta):
        return np.array([qa, qb])
    from .jointpath import plan_joint

    return plan_joint(robot, grid, qa, qb, delta, timeout=time_limit, seed=seed).q


def _ee_metrics(robot: Any, traj: Any, stride: int) -> dict[str, Any]:
    model, data = robot.model, robot.data
    fid = robot.ee_frame_id
    idx = np.r_[0 : len(traj.t) : stride, len(traj.t) - 1]
    idx = np.unique(idx)
    P = np.empty((len(idx), 3))
    acc = np.empty(len(idx))
    for k, i in enumerate(idx):
        pin.forwardKinematics(model, data, traj.q[i], traj.qd[i], traj.qdd[i])
        pin.updateFramePlacements(model, data)
        P[k] = data.oMf[fid].translation
        a = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        acc[k] = float(np.linalg.norm(a.linear))
    kappa, w = mt.curvature_profile(P)
    return {
        "ee_path": P,
        "length": mt.path_length(P),
        "curvature_max": float(kappa.max()) if len(kappa) else 0.0,
        "curvature_mean": mt.mean_curvature(P),
        "curvature_var": mt.curvature_var(P),
        "max_ee_acceleration": float(acc.max()),
    }


def plan_trajectory(
    robot: Any,
    scene: Any,
    q_start: Any,
    goal: Any,
    clearance: float = 0.02,
    *,
    goal_kind: str | None = None,
    resolution: float = 0.02,
    bounds: Any = None,
    grid: Any = None,
    method: str = "hevc",
    search_options: dict | None = None,
    ee_clearance: float | None = None,
    keep_orientation: bool | None = None,
    ik_step: float = 0.005,
    smoothing: dict | None = None,
    velocity_scale: float = 1.0,
    acceleration_scale: float = 1.0,
    torque_scale: float = 1.0,
    acceleration_limit: Any = None,
    rate: float = 1000.0,
    seed: int = 1,
    joint_space_time_limit: float = 2.0,
    route: str = "auto",
    planner: str = "rrt-connect",
    jerk_limit: Any = "auto",
) -> Any:
    """Plan a Δ-safe, smooth, time-optimal trajectory from ``q_start`` to ``goal``.

    Parameters
    ----------
    robot : Robot
    scene : Scene or World
        Obstacles in the robot's base frame (m): the exact geometry every
        certificate is checked against. None: the grid is the world (declare
        a base standing on it with ``World.from_grid(grid, allowed_contacts=...)``
        passed as ``scene``).
    q_start : (nq,)
        Start configuration (rad); must be Δ-safe.
    goal : (nq,) joints, (3,) position or (4, 4) pose of the end-effector frame
    clearance : float
        Δ (m): every robot sphere keeps at least Δ from every obstacle along
        the whole trajectory.
    goal_kind : {"joints", "position", "pose"}, optional
        Needed only when the shape of ``goal`` is ambiguous.
    resolution, bounds
        Grid cell size (m) and box; default box: :func:`reach_bounds`.
    grid : OccupancyGrid, optional
        A prebuilt 3D grid for the end-effector search (skips the grid stage).
    method : str
        End-effector planner (``ho.plan`` method), default ``"hevc"``.
    search_options : dict, optional
        Extra keyword arguments for that ``ho.plan`` call (limits such as
        ``max_expansions``; RRT*: ``iterations``, ``seed``).
    ee_clearance : float, optional
        Margin of the end-effector point path (m).
    keep_orientation : bool, optional
        Hold the start orientation along the path (default: True for a pose
        goal whose orientation equals the start's within 1e-3 rad).
    ik_step : float
        Spacing of the IK targets along the end-effector path (m).
    smoothing : dict, optional
        Keyword options for :func:`hevc_otpa.smooth`.
    velocity_scale, acceleration_scale, torque_scale, acceleration_limit, rate, jerk_limit
        Passed to :func:`hevc_otpa.retime` (``jerk_limit="auto"``: the
        robot's datasheet jerk limits, 7500 rad/s³ for the Panda; None: off).
    seed : int
        Seeds every randomised step (IK restarts, OMPL): same seed, same result.
    route : {"auto", "joint", "workspace"}
        "joint": plan in joint space (:func:`hevc_otpa.plan_joint`) to the
        goal configuration (for a position or pose goal: the distinct Δ-safe
        IK solutions of seeded restarts, nearest ``q_start`` first, the first
        one reachable); no grid is built. "workspace": the HEVC end-effector
        path and IK along it (joint-space planning only where that route
        fails). "auto": "joint" for a joint goal; for a position or pose
        goal the end-effector route, and the joint route when that fails.
        ``metrics["route"]`` says what was taken and
        ``metrics["workspace_failure"]`` why the end-effector route was left.
    planner : str
        The joint-space planner (:data:`hevc_otpa.jointpath.JOINT_PLANNERS`):
        "rrt-connect" (the Rust core) or an OMPL baseline.

    Returns
    -------
    Trajectory
        ``metrics``: ``length`` (m, end effector), ``min_clearance`` (m,
        sampled), ``certified_clearance`` (Δ the path was certified for),
        ``curvature_max`` (rad/m), ``curvature_var`` ((rad/m)²), ``duration``
        (s), ``max_ee_acceleration`` (m/s²), ``energy`` (J), the smoothing
        diagnostics and the final end-effector error; ``stages`` (s per
        stage, ``total`` excludes ``grid``); ``waypoint_times``.

    Raises
    ------
    InvalidInputError
        Malformed input or an unsafe start.
    IKError, NoPathError, JointPathError, SmoothingError, RetimingError
        The stage that failed, with ``partial`` results.
    """
    from .jointpath import (
        JOINT_PLANNERS,
        IKError,
        JointPathError,
        workspace_to_joint_path,
    )
    from .planning import plan

    stages: dict[str, float] = {}
    partial: dict[str, Any] = {}
    delta = float(clearance)
    if not (math.isfinite(delta) and delta >= 0):
        raise InvalidInputError(f"clearance must be finite and >= 0, got {clearance!r}")
    q0 = robot.check_q(q_start, "q_start").copy()
    kind, g = _goal(robot, goal, goal_kind)
    if route not in ("auto", "joint", "workspace"):
        raise InvalidInputError(f"route must be 'auto', 'joint' or 'workspace', got {route!r}")
    if planner not in JOINT_PLANNERS:
        raise InvalidInputError(f"planner must be one of {JOINT_PLANNERS}, got {planner!r}")
    if scene is None and grid is None:
        raise InvalidInputError("give a scene or a grid")
    if grid is not None and getattr(grid, "ndim", None) != 3:
        raise InvalidInputError("grid must be a 3D OccupancyGrid")
    # the truth the certificates use: the scene's exact geometry (the grid
    # only guides the end-effector search), or the grid when it is the world
    world = as_world(scene) if scene is not None else as_world(grid)
    partial["world"] = world
    joint_route = route == "joint" or (route == "auto" and kind == "joints")
    verdict = robot.check(q0, world, delta)
    if verdict[0] != "safe":
        raise InvalidInputError(f"q_start is not Δ-safe: {_why(verdict, delta)}")
    M0 = robot.fk(q0)
    p0 = M0[:3, 3].copy()
    q_goal: np.ndarray | None = None
    R_goal: np.ndarray | None = None
    if kind == "joints":
        q_goal = robot.check_q(g, "goal").copy()
        if not robot.within_limits(q_goal):
            bad = [
                f"{n} = {v:.4f} not in [{lo:.4f}, {hi:.4f}]"
                for n, v, lo, hi in zip(
                    robot.joint_names, q_goal, robot.lower, robot.upper, strict=True
                )
                if not lo <= v <= hi
            ]
            raise InvalidInputError(f"the goal configuration is outside the joint limits: {bad}")
        if np.array_equal(q_goal, q0):
            raise InvalidInputError("the goal configuration equals q_start: nothing to plan")
        verdict = robot.check(q_goal, world, delta)
        if verdict[0] != "safe":
            raise IKError(
                f"the goal configuration is not Δ-safe: {_why(verdict, delta)}", partial=partial
            )
        p_goal = robot.fk(q_goal)[:3, 3].copy()
    elif kind == "position":
        p_goal = g.copy()
    else:
        p_goal = g[:3, 3].copy()
        R_goal = g[:3, :3].copy()
    if keep_orientation is None:
        keep_orientation = False
        if R_goal is not None:
            cos = (np.trace(M0[:3, :3].T @ R_goal) - 1.0) / 2.0
            keep_orientation = math.acos(min(1.0, max(-1.0, cos))) <= 1e-3
    res = None
    fallback: str | None = None
    workspace_error: PlanningError | None = None
    if not joint_route:
        try:
            # -------------------------------------------------------------- grid
            t0 = time.perf_counter()
            if grid is None:
                bnds = reach_bounds(robot) if bounds is None else bounds
                grid = scene_grid(scene, resolution, bnds)
            partial["grid"] = grid
            d_ends = grid.clearance(np.array([p0, p_goal]))
            if ee_clearance is None:
                ee_clearance = min(delta + _hand_radius(robot), 0.95 * float(d_ends.min()))
                ee_clearance = max(ee_clearance, 0.0)
            if method == "hevc":  # build the lattice here: a per-grid cost, not a per-query one
                grid._core.prepare("hevc", float(ee_clearance))
            stages["grid"] = time.perf_counter() - t0

            # -------------------------------------------------------------- search
            t0 = time.perf_counter()
            try:
                res = plan(
                    grid,
                    p0,
                    p_goal,
                    method=method,
                    clearance=float(ee_clearance),
                    **(search_options or {}),
                )
            except InvalidInputError as e:
                raise NoPathError(
                    f"search: end-effector path endpoints invalid at ee_clearance "
                    f"{ee_clearance:.4f} m: {e}",
                    partial=partial,
                ) from e
            except NoPathError as e:
                raise type(e)(f"search: {e}", partial=partial) from e
            partial["ee_path"] = res.path
            stages["search"] = time.perf_counter() - t0

            # -------------------------------------------------------------- ik
            t0 = time.perf_counter()
            try:
                jp = workspace_to_joint_path(
                    robot,
                    world,
                    res.path,
                    q0,
                    delta,
                    step=ik_step,
                    keep_orientation=bool(keep_orientation),
                    seed=seed,
                    time_limit=joint_space_time_limit,
                    certify=False,  # the smoothing stage certifies the curve it returns
                )
            except (IKError, JointPathError) as e:
                e.partial = partial
                raise
            Q = jp.q
            if kind in ("joints", "pose"):
                if q_goal is None:  # pose: IK seeded at the end of the route
                    target = g
                    best = None
                    for a, seed_q in enumerate([Q[-1], q0, robot.ready]):
                        sol = robot.ik(target, seed_q, q_prev=Q[-1], seed=seed * 100 + a)
                        if sol.success and robot.is_safe(sol.q, world, delta):
                            best = sol.q
                            break
                    if best is None:
                        raise IKError(
                            f"no Δ-safe IK solution for the goal pose (last reason: {sol.reason})",
                            partial=partial,
                        )
                    q_goal = best
                try:
                    tail = _join(robot, world, Q[-1], q_goal, delta, seed, joint_space_time_limit)
                except PlanningError as e:
                    raise JointPathError(
                        f"ik: cannot connect the route's end to the goal configuration: {e}",
                        partial=partial,
                    ) from e
                Q = np.vstack([Q, tail[1:]])
            partial["joint_path"] = Q
            stages["ik"] = time.perf_counter() - t0

            return _finish(
                robot, world, q0, Q, jp, res, kind, p_goal, R_goal, delta, stages, partial,
                smoothing, velocity_scale, acceleration_scale, torque_scale, acceleration_limit,
                rate, method, ee_clearance, grid, jerk_limit=jerk_limit,
            )  # fmt: skip
        except PlanningError as e:
            if route != "auto":
                raise
            # a position or pose goal the end-effector route cannot serve:
            # plan to the nearest Δ-safe IK solution in joint space instead
            fallback = f"{e.stage}: {e}"
            partial["workspace_failure"] = fallback
            workspace_error = e
    try:
        return _plan_in_joint_space(
            robot, world, q0, g, q_goal, kind, p_goal, R_goal, delta, stages, partial,
            planner, joint_space_time_limit, seed, fallback, smoothing, velocity_scale,
            acceleration_scale, torque_scale, acceleration_limit, rate, method, jerk_limit,
        )  # fmt: skip
    except PlanningError as e:
        if workspace_error is None:
            raise
        # both routes failed: the end-effector route's stage and reason
        # first, then why joint space could not serve the goal either
        workspace_error.args = (f"{workspace_error} (joint-space fallback: {e.stage}: {e})",)
        workspace_error.partial = partial
        raise workspace_error from e


def _plan_in_joint_space(
    robot, world, q0, g, q_goal, kind, p_goal, R_goal, delta, stages, partial,
    planner, joint_space_time_limit, seed, fallback, smoothing, velocity_scale,
    acceleration_scale, torque_scale, acceleration_limit, rate, method, jerk_limit,
):  # fmt: skip
    """The joint-space route: to ``q_goal``, or to the nearest reachable Δ-safe
    IK solution of ``g``; ``fallback`` is why the end-effector route was left."""
    from .jointpath import plan_joint

    # ------------------------------------------------------- joint-space route
    # (a joint goal; route="joint"; or the fallback of route="auto" when the
    # end-effector route fails for a position or pose goal)
    res = None
    stages["grid"] = stages.get("grid", 0.0)
    t0 = time.perf_counter()
    if q_goal is None:
        goals = _safe_ik_solutions(robot, world, g, q0, delta, seed, partial)
    else:
        goals = [q_goal]
    stages["ik"] = stages.get("ik", 0.0) + time.perf_counter() - t0
    t0 = time.perf_counter()
    # the nearest reachable IK solution: try them nearest first
    for k, qg in enumerate(goals):
        try:
            jp = plan_joint(
                robot,
                world,
                q0,
                qg,
                delta,
                planner=planner,
                timeout=joint_space_time_limit,
                seed=seed,
            )
            break
        except PlanningError as e:
            if k + 1 == len(goals):
                e.partial = partial
                raise
    if fallback is not None:
        jp.route = "joint-space"
        jp.diagnostics["workspace_failure"] = fallback
    Q = jp.q
    partial["joint_path"] = Q
    stages["search"] = stages.get("search", 0.0) + time.perf_counter() - t0
    return _finish(
        robot, world, q0, Q, jp, res, kind, p_goal, R_goal, delta, stages, partial,
        smoothing, velocity_scale, acceleration_scale, torque_scale, acceleration_limit,
        rate, method, float("nan"), None, jerk_limit=jerk_limit,
    )  # fmt: skip


def _safe_ik_solutions(robot, world, target, q0, delta, seed, partial) -> list[np.ndarray]:
    """The distinct Δ-safe IK solutions of ``target``, nearest ``q0`` (joint
    distance) first, from restarts seeded at q0, the ready pose and seeded
    random configurations."""
    from .ik import IKConfig
    from .jointpath import IKError, _push

    target = np.asarray(target, dtype=np.float64)
    rows = 3 if target.shape == (3,) else 6
    seeds = [q0, np.asarray(robot.ready)] + [
        robot.random_configuration(seed * 1000 + k) for k in range(6)
    ]
    found: list[tuple[float, np.ndarray]] = []
    reasons = set()
    for k, sq in enumerate(seeds):
        sol = robot.ik(target, sq, q_prev=q0, seed=seed * 100 + k)
        reasons.add(sol.reason)
        if not sol.success:
            continue
        q = sol.q
        if not robot.is_safe(q, world, delta):
            # converged but too close: climb the clearance in the null space
            # of the end-effector task (as the workspace route does)
            q, _, _ = _push(robot, world, q, target, delta + 0.01, IKConfig(), rows, 40, 0.05, 1e-4)
            if not robot.is_safe(q, world, delta):
                reasons.add("converged, not Δ-safe after the null-space push")
                continue
        if all(np.abs(q - qf).max() > 1e-3 for _, qf in found):
            found.append((float(np.linalg.norm(q - q0)), q))
    if not found:
        raise IKError(
            f"no Δ-safe IK solution for the goal (IK outcomes: {sorted(reasons)})",
            partial=partial,
        )
    found.sort(key=lambda x: x[0])
    return [q for _, q in found]


def _finish(
    robot, world, q0, Q, jp, res, kind, p_goal, R_goal, delta, stages, partial,
    smoothing, velocity_scale, acceleration_scale, torque_scale, acceleration_limit,
    rate, method, ee_clearance, grid, jerk_limit="auto",
):  # fmt: skip
    """Smoothing, retiming, the final sampled check and the metrics."""
    from .retiming import retime
    from .smoothing import smooth

    # -------------------------------------------------------------- smoothing
    t0 = time.perf_counter()
    opts = {"certified_input": bool(jp.diagnostics.get("certified", False)), **(smoothing or {})}
    if len(Q) < 2 or not np.any(Q != Q[0]):
        raise InvalidInputError(
            "the goal is already reached at q_start (the joint path has no motion)"
        )
    try:
        path, sinfo = smooth(robot, Q, world, delta, **opts)
    except PlanningError as e:
        e.partial = partial
        raise
    partial["smooth_path"] = path
    stages["smoothing"] = time.perf_counter() - t0

    # -------------------------------------------------------------- retiming
    t0 = time.perf_counter()
    try:
        traj = retime(
            robot,
            path,
            velocity_scale=velocity_scale,
            acceleration_scale=acceleration_scale,
            torque_scale=torque_scale,
            acceleration_limit=acceleration_limit,
            rate=rate,
            jerk_limit=jerk_limit,
        )
    except PlanningError as e:
        e.partial = partial
        raise
    stages["retiming"] = time.perf_counter() - t0

    # -------------------------------------------------------------- certification
    t0 = time.perf_counter()
    stride = max(1, int(round(rate / 100.0)))
    sub = np.unique(np.r_[0 : len(traj.t) : stride, len(traj.t) - 1])
    Qs = traj.q[sub]
    within = np.all(Qs >= robot.lower - 1e-9) and np.all(Qs <= robot.upper + 1e-9)
    # the exact minimum over the samples (rows that cannot be the minimum are
    # pruned by the running value)
    cl_min, _ = robot.collision_env(world).min_clearance_over(np.ascontiguousarray(Qs), 10.0)
    partial["trajectory"] = traj
    if not within or cl_min < delta - 1e-9:
        raise CertificationError(
            f"certification: sampled trajectory violates Δ or the joint limits "
            f"(min clearance {cl_min:.4f} m, Δ = {delta} m, within limits: {within})",
            partial=partial,
        )
    ee = _ee_metrics(robot, traj, stride)
    stages["certification"] = time.perf_counter() - t0
    stages["total"] = sum(v for k, v in stages.items() if k != "grid")

    final = robot.fk(traj.q[-1])
    goal_error = float(np.linalg.norm(final[:3, 3] - p_goal))
    goal_rot_error = None
    if R_goal is not None:
        cos = (np.trace(final[:3, :3].T @ R_goal) - 1.0) / 2.0
        goal_rot_error = math.acos(min(1.0, max(-1.0, cos)))
    traj.stages = stages
    traj.metrics.update(
        {
            "length": ee["length"],
            "min_clearance": float(cl_min),
            "certified_clearance": delta,
            "curvature_max": ee["curvature_max"],
            "curvature_mean": ee["curvature_mean"],
            "curvature_var": ee["curvature_var"],
            "max_ee_acceleration": ee["max_ee_acceleration"],
            "final_ee_error": goal_error,
            "final_ee_rotation_error": goal_rot_error,
            "ee_clearance": float(ee_clearance),
            "route": jp.route,
            "search_method": method if res is not None else jp.diagnostics.get("planner"),
            "search_length": res.length if res is not None else None,
            "search_waypoints": len(res.path) if res is not None else len(Q),
            "joint_route": jp.route,
            "workspace_failure": jp.diagnostics.get("workspace_failure"),
            "joint_waypoints": len(Q),
            "smoothing": {
                "status": sinfo.status,
                "iterations": sinfo.iterations,
                "accepted": sinfo.accepted,
                "qp_time": sinfo.qp_time,
                "certify_time": sinfo.certify_time,
                "energy_initial": sinfo.energy_initial,
                "energy": sinfo.energy,
                "chords": sinfo.chords,
            },
        }
    )
    traj.ee_path = ee["ee_path"]
    traj.search_path = res.path if res is not None else None
    traj.joint_path = Q
    traj.grid = grid
    traj.world = world
    return traj
