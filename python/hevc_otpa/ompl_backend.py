"""Joint-space sampling-based planning with OMPL (the ``ompl`` 2.0 nanobind package).

A thin wrapper: a box-bounded ``RealVectorStateSpace``, a Python validity
checker on the joint vector, a Python :class:`ompl.base.MotionValidator`
subclass that calls *our* certified motion check (OMPL's own discrete
motion check steps over thin walls), RRT-Connect or RRT*, a time budget,
``PathSimplifier`` shortcutting, and a final segment-by-segment
re-certification of the returned path with the caller's check: a path is
never returned uncertified.

Notes on the bindings (measured with ompl 2.0.1)
------------------------------------------------
* ``RuntimeError: std::bad_cast`` from ``solve(...)`` comes from the
  *return value* of a Python callback: nanobind's ``bool`` caster is strict
  and refuses ``numpy.bool_`` (e.g. ``grid.clearance(...)[0] >= delta``) or
  ints; the conversion failure inside the ``std::function`` wrapper surfaces
  as ``std::bad_cast``. Return a Python ``bool`` — every callback here is
  wrapped in ``bool(...)``. (Python exceptions raised in a callback do
  propagate out of ``solve`` unchanged.)
* Plain callables work as validity checkers; states are
  ``RealVectorStateType`` and support ``state[i]`` (and explicit slices
  ``state[0:n]``, not ``state[:]``).
* Subclassing ``ob.MotionValidator`` from Python works (``checkMotion(s1,
  s2)`` is the only overridable overload); it is kept alive by this module
  for the life of the setup.
* ``ompl.util.RNG.setSeed`` is process-global. Calling it again after
  sampling has started logs an error but does reset the seed generator, so
  re-seeding right before building the setup/planner/simplifier makes a run
  reproducible; the log message is silenced here. Not thread-safe.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import InvalidInputError, PlanningError

PLANNERS = ("rrtconnect", "rrtstar")


class OMPLPlanningError(PlanningError):
    """OMPL found no (certified) joint-space path within the budget."""

    stage = "joint-space planning"


@dataclass
class OMPLResult:
    """A certified joint-space path from :func:`plan_joint_path`.

    Attributes
    ----------
    path : (N, n) float64
        Waypoints start..goal; every consecutive pair passed ``certify``.
    planner : str
    status : str
        OMPL's planner status string.
    runtime_s : float
        Wall-clock time of the whole call (planning + simplify + certify).
    simplified : bool
        True if the shortcut path was returned (False: the raw planner path,
        because the shortcut did not re-certify or simplification was off).
    raw_path : (M, n) float64
        The planner's path before shortcutting.
    stats : dict
        Counts of validity / motion checks and timings.
    """

    path: np.ndarray
    planner: str
    status: str
    runtime_s: float
    simplified: bool
    raw_path: np.ndarray
    stats: dict[str, Any] = field(default_factory=dict)


def _import_ompl():
    try:
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou
    except ImportError as exc:  # pragma: no cover - dependency missing
        raise ImportError("joint-space planning needs the 'ompl' package") from exc
    return ob, og, ou


def seed_ompl(seed: int) -> None:
    """Seed OMPL's process-global RNG (silencing its "already started" log)."""
    _, _, ou = _import_ompl()
    if int(seed) <= 0:
        raise InvalidInputError(f"seed must be a positive integer (OMPL ignores 0), got {seed}")
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    try:
        ou.RNG.setSeed(int(seed))
    finally:
        ou.setLogLevel(level)


def _path_array(path: Any, n: int) -> np.ndarray:
    return np.array(
        [[path.getState(i)[j] for j in range(n)] for i in range(path.getStateCount())],
        dtype=np.float64,
    ).reshape(-1, n)


def certify_path(path: np.ndarray, certify: Callable[[np.ndarray, np.ndarray], bool]) -> int:
    """Index ``i`` of the first segment ``path[i] → path[i+1]`` that fails, or -1."""
    for i in range(len(path) - 1):
        if not certify(path[i], path[i + 1]):
            return i
    return -1


def plan_joint_path(
    lower: Any,
    upper: Any,
    start: Any,
    goal: Any,
    is_valid: Callable[[np.ndarray], bool],
    check_motion: Callable[[np.ndarray, np.ndarray], bool],
    *,
    planner: str = "rrtconnect",
    time_limit: float = 1.0,
    seed: int = 1,
    max_range: float | None = None,
    simplify: bool = True,
    simplify_time: float = 0.5,
    certify: Callable[[np.ndarray, np.ndarray], bool] | None = None,
    log_level: str = "warn",
    iterations: int | None = None,
) -> OMPLResult:
    """Plan ``start → goal`` in the joint box ``[lower, upper]`` with OMPL.

    Parameters
    ----------
    lower, upper : (n,) finite
        The box the planner samples in.
    start, goal : (n,)
        Both must satisfy ``is_valid``.
    is_valid : callable q -> bool
        State validity on a ``(n,) float64`` joint vector.
    check_motion : callable (q_a, q_b) -> bool
        The motion validator OMPL uses for every edge (must never return a
        false True, e.g. ``Robot.segment_is_safe``).
    planner : {"rrtconnect", "rrtstar"}
    time_limit : float
        Planning budget, seconds (RRT-Connect stops at its first solution;
        RRT* uses the whole budget, refining).
    seed : int > 0
        Seeds OMPL's process-global RNG right before building the setup.
    max_range : float, optional
        Planner step ("range", joint-space Euclidean); OMPL's default otherwise.
    simplify : bool
        Shortcut with ``PathSimplifier`` (reduceVertices, partialShortcutPath,
        reduceVertices), stages started only within ``simplify_time`` seconds.
    certify : callable (q_a, q_b) -> bool, optional
        Final segment-by-segment re-certification (default: ``check_motion``).
    iterations : int, optional
        A deterministic budget instead of ``time_limit``: the planner stops
        after this many evaluations of its termination condition (OMPL's
        planners evaluate it once per iteration), and every simplification
        stage runs (no ``simplify_time`` cut-off), so the same seed gives the
        same path on any machine and under any load.

    Raises
    ------
    InvalidInputError
        Bad shapes/bounds/seed, or start/goal invalid.
    OMPLPlanningError
        No exact solution in time, or no candidate path re-certifies.
    """
    ob, og, ou = _import_ompl()
    t0 = time.perf_counter()
    lo = np.asarray(lower, dtype=np.float64).ravel()
    hi = np.asarray(upper, dtype=np.float64).ravel()
    n = lo.size
    qs = np.asarray(start, dtype=np.float64).ravel()
    qg = np.asarray(goal, dtype=np.float64).ravel()
    if hi.size != n or qs.size != n or qg.size != n or n == 0:
        raise InvalidInputError("lower, upper, start and goal must all have the same length n >= 1")
    if not (np.isfinite(lo).all() and np.isfinite(hi).all() and np.all(lo < hi)):
        raise InvalidInputError("joint bounds must be finite with lower < upper")
    if planner not in PLANNERS:
        raise InvalidInputError(f"planner must be one of {PLANNERS}, got {planner!r}")
    if not (time_limit > 0):
        raise InvalidInputError(f"time_limit must be > 0, got {time_limit}")
    if iterations is not None and (
        isinstance(iterations, bool)
        or not isinstance(iterations, (int, np.integer))
        or iterations < 1
    ):
        raise InvalidInputError(f"iterations must be a positive integer, got {iterations!r}")
    for name, q in (("start", qs), ("goal", qg)):
        if not (np.isfinite(q).all() and np.all(q >= lo) and np.all(q <= hi)):
            raise InvalidInputError(f"{name} must be finite and inside the joint bounds")
        if not is_valid(q.copy()):
            raise InvalidInputError(f"{name} configuration is not valid (collision or margin)")
    certify = check_motion if certify is None else certify
    levels = {
        "none": ou.LogLevel.LOG_NONE,
        "error": ou.LogLevel.LOG_ERROR,
        "warn": ou.LogLevel.LOG_WARN,
        "info": ou.LogLevel.LOG_INFO,
        "debug": ou.LogLevel.LOG_DEBUG,
    }
    ou.setLogLevel(levels.get(log_level, ou.LogLevel.LOG_WARN))

    seed_ompl(seed)
    stats = {"valid_calls": 0, "motion_calls": 0}

    space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for i in range(n):
        bounds.setLow(i, float(lo[i]))
        bounds.setHigh(i, float(hi[i]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    si = ss.getSpaceInformation()

    def to_np(s: Any) -> np.ndarray:
        return np.array([s[i] for i in range(n)], dtype=np.float64)

    def valid(s: Any) -> bool:
        stats["valid_calls"] += 1
        # must be a Python bool: nanobind rejects numpy.bool_ (std::bad_cast)
        return bool(is_valid(to_np(s)))

    class _CertifiedMotion(ob.MotionValidator):
        def checkMotion(self, s1: Any, s2: Any, *rest: Any) -> bool:  # noqa: N802 (OMPL name)
            stats["motion_calls"] += 1
            return bool(is_valid(to_np(s2)) and check_motion(to_np(s1), to_np(s2)))

    ss.setStateValidityChecker(valid)
    mv = _CertifiedMotion(si)
    si.setMotionValidator(mv)
    a, b = space.allocState(), space.allocState()
    for i in range(n):
        a[i] = float(qs[i])
        b[i] = float(qg[i])
    ss.setStartAndGoalStates(a, b)
    p = og.RRTConnect(si) if planner == "rrtconnect" else og.RRTstar(si)
    if max_range is not None:
        p.setRange(float(max_range))
    ss.setPlanner(p)
    if planner == "rrtstar":
        ss.getProblemDefinition().setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    t1 = time.perf_counter()
    if iterations is None:
        ptc = ob.timedPlannerTerminationCondition(float(time_limit))
    else:
        count = [0]
        limit = int(iterations)

        def spent() -> bool:
            count[0] += 1
            return count[0] > limit

        ptc = ob.PlannerTerminationCondition(spent)
    status = ss.solve(ptc)
    stats["plan_s"] = time.perf_counter() - t1
    pdata = ob.PlannerData(si)
    p.getPlannerData(pdata)
    stats["vertices"] = int(pdata.numVertices())
    status_s = status.asString() if hasattr(status, "asString") else str(status)
    if not ss.haveExactSolutionPath():
        budget = f"{time_limit:g} s" if iterations is None else f"{iterations} iterations"
        raise OMPLPlanningError(
            f"OMPL {planner} found no exact joint-space path in {budget} "
            f"(status: {status_s}; {stats['valid_calls']} state and "
            f"{stats['motion_calls']} motion checks)"
        )
    path = ss.getSolutionPath()
    raw = _path_array(path, n)
    candidates: list[tuple[np.ndarray, bool]] = []
    if simplify and len(raw) > 2:
        t2 = time.perf_counter()
        ps = og.PathSimplifier(si)
        short = og.PathGeometric(path)
        # ropeShortcutPath interpolates at a fine resolution: thousands of
        # motion checks (seconds with a certified check), so it is not used
        ps.reduceVertices(short)
        timed = iterations is None
        if not timed or time.perf_counter() - t2 < simplify_time:
            ps.partialShortcutPath(short)
        if not timed or time.perf_counter() - t2 < simplify_time:
            ps.reduceVertices(short)
        stats["simplify_s"] = time.perf_counter() - t2
        candidates.append((_path_array(short, n), True))
    candidates.append((raw, False))
    t3 = time.perf_counter()
    for cand, was_simplified in candidates:
        # exact endpoints (OMPL copies states, but never trust a rounding)
        if not (np.array_equal(cand[0], qs) and np.array_equal(cand[-1], qg)):
            continue
        if all(is_valid(q.copy()) for q in cand) and certify_path(cand, certify) < 0:
            stats["certify_s"] = time.perf_counter() - t3
            return OMPLResult(
                path=cand,
                planner=planner,
                status=status_s,
                runtime_s=time.perf_counter() - t0,
                simplified=was_simplified,
                raw_path=raw,
                stats=stats,
            )
    raise OMPLPlanningError(
        f"OMPL {planner} returned a path that did not re-certify segment by segment "
        "(check_motion and certify disagree?)"
    )
