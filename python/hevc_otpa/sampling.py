"""Sampling-based baselines on grids: OMPL's RRT* and RRT-Connect.

The paper's "RRT* (smoothed)" baseline. OMPL plans in the grid's bounding
box with *our* exact checks: a state is valid when D(x) ≥ Δ (Δ = 0: the
point touches but does not enter an occupied cell), and every edge is
checked by the core's certified line of sight — OMPL's own discrete motion
check (a fixed step along the edge) steps over thin walls and corners. The
planner's path is then shortcut by OMPL's ``PathSimplifier`` ("smoothed")
and re-certified segment by segment, so the result is Δ-safe like every
other planner's (:mod:`hevc_otpa.ompl_backend`).

RRT* uses its whole ``timeout`` refining the path; RRT-Connect stops at its
first solution. ``nodes_expanded`` is OMPL's own vertex count of the
planner's tree(s).
"""

from __future__ import annotations

import time

import numpy as np

from . import metrics
from .errors import InvalidInputError, NoPathError
from .result import PlanResult

#: ``ho.plan`` method name → OMPL planner of :mod:`hevc_otpa.ompl_backend`
PLANNERS = {"rrt*": "rrtstar", "rrt-connect": "rrtconnect"}

#: default budget (s) when ``timeout`` is not given
DEFAULT_TIMEOUT = {"rrt*": 1.0, "rrt-connect": 5.0}


def plan_rrt(
    grid,
    start: list[float],
    goal: list[float],
    clearance: float,
    method: str = "rrt*",
    *,
    timeout: float | None = None,
    seed: int = 1,
    max_range: float | None = None,
    simplify: bool = True,
    iterations: int | None = None,
) -> PlanResult:
    """Plan with OMPL on ``grid`` (2D or 3D) and return a certified ``PlanResult``.

    ``start``/``goal`` are validated world points (see :func:`hevc_otpa.plan`);
    ``timeout`` is the planning budget in seconds (default
    :data:`DEFAULT_TIMEOUT`), ``seed`` (> 0) seeds OMPL's process-global RNG,
    ``max_range`` is the tree's step in metres (OMPL's default: 20 % of the
    box diagonal). ``iterations`` replaces the time budget by a deterministic
    one (planner iterations; ``timeout`` is then not used): same seed, same
    path, whatever the machine's load. Raises ``NoPathError`` when no path is
    found in the budget.
    """
    from .ompl_backend import OMPLPlanningError, plan_joint_path

    if method not in PLANNERS:
        raise InvalidInputError(f"method must be one of {tuple(PLANNERS)}, got {method!r}")
    budget = DEFAULT_TIMEOUT[method] if timeout is None else float(timeout)
    if not (np.isfinite(budget) and budget > 0):
        raise InvalidInputError(f"timeout must be > 0 seconds, got {timeout!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed <= 0:
        raise InvalidInputError(f"seed must be a positive integer, got {seed!r}")
    if max_range is not None and not (np.isfinite(max_range) and max_range > 0):
        raise InvalidInputError(f"max_range must be > 0 metres, got {max_range!r}")
    core = grid._core
    lo, hi = grid.bounds
    delta = float(clearance)

    if delta > 0:

        def valid(x: np.ndarray) -> bool:
            # the planners' start/goal rule (ends within float rounding of the
            # lattice count as on it), so OMPL accepts what plan() accepted
            try:
                core.check_endpoint(x.tolist(), delta, "state")
            except ValueError:
                return False
            return True

    else:

        def valid(x: np.ndarray) -> bool:
            return core.point_valid_zero(x.tolist())

    def motion(a: np.ndarray, b: np.ndarray) -> bool:
        return core.line_of_sight(a.tolist(), b.tolist(), delta)

    t0 = time.perf_counter()
    try:
        res = plan_joint_path(
            lo,
            hi,
            start,
            goal,
            valid,
            motion,
            planner=PLANNERS[method],
            time_limit=budget,
            seed=int(seed),
            max_range=max_range,
            simplify=simplify,
            log_level="none",
            iterations=iterations,
        )
    except OMPLPlanningError as e:
        raise NoPathError(f"{method}: {e}") from None
    runtime = time.perf_counter() - t0
    path = res.path
    return PlanResult.from_path(
        grid,
        path,
        method=method,
        clearance=delta,
        nodes_expanded=res.stats.get("vertices", 0),
        runtime_s=runtime,
        nodes_generated=res.stats.get("valid_calls", 0),
        los_checks=res.stats.get("motion_calls", 0),
        start=start,
        goal=goal,
        extra={
            "raw_path": res.raw_path,
            "raw_length": metrics.path_length(res.raw_path),
            "simplified": res.simplified,
            "status": res.status,
            "plan_s": res.stats.get("plan_s"),
            "simplify_s": res.stats.get("simplify_s", 0.0),
            "timeout": budget if iterations is None else None,
            "iterations": iterations,
            "seed": int(seed),
        },
    )
