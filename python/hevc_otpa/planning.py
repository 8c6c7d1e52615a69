"""``plan`` and ``plan_many``: one entry point for every 2D/3D grid planner.

Methods: ``"hevc"`` (the paper's hybrid-expansion planner over the half-cell
lattice, see ``rust/src/search/hevc.rs``), ``"astar"`` (8/26-connected,
MovingAI rules), ``"theta*"``, ``"lazy-theta*"`` and ``"visgraph"`` (exact
any-angle shortest paths, 2D, Δ = 0) run in the Rust core;
``"hybrid-astar"`` (Hybrid A* over (x, y, heading) with a minimum turning
radius, 2D, Rust core, :mod:`hevc_otpa.hybrid`) and ``"rrt*"`` /
``"rrt-connect"`` (OMPL with our certified checks, :mod:`hevc_otpa.sampling`)
are the paper's other baselines. Every returned path is Δ-safe, certified
exactly for the float waypoints returned (``rust/src/certify.rs``), and its
``min_clearance`` is a lower bound of the exact minimum of D over the path.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._core import hevc_default_weights
from .errors import InvalidInputError, NoPathError, PlanningError, UnrepresentablePathError
from .grid import OccupancyGrid, _point, _points
from .result import PlanResult

__all__ = ["METHODS", "Weights", "plan", "plan_many"]

#: planners implemented in the Rust core's grid search
CORE_METHODS = ("hevc", "astar", "theta*", "lazy-theta*", "visgraph")
#: every method ``plan`` accepts
METHODS = (*CORE_METHODS, "hybrid-astar", "rrt*", "rrt-connect")

_DEFAULT = hevc_default_weights()


@dataclass(frozen=True)
class Weights:
    """Edge-cost weights of the HEVC planner (paper §5), in cell units so that
    they do not depend on the grid resolution.

    Edge cost ``alpha·|pq| + beta·|pq|·φΔ(p, q) + gamma·κ`` where φΔ is the mean
    shortfall of D below the soft band ``[Δ, Δ + band]`` along the edge and
    κ = 1 − cos(turn angle); priority ``f = g + h + lam·φΔ(n)``. The defaults
    are the core's (``rust/src/search/hevc.rs``, ``Weights::default``, where
    the measurements behind them are given). ``Weights.length_only()`` gives
    the pure any-angle shortest-path planner.
    """

    alpha: float = _DEFAULT[0]
    beta: float = _DEFAULT[1]
    gamma: float = _DEFAULT[2]
    lam: float = _DEFAULT[3]
    band: float = _DEFAULT[4]  # cells

    @classmethod
    def length_only(cls) -> Weights:
        return cls(alpha=1.0, beta=0.0, gamma=0.0, lam=0.0, band=0.0)

    def as_tuple(self) -> list[float]:
        return [
            float(self.alpha),
            float(self.beta),
            float(self.gamma),
            float(self.lam),
            float(self.band),
        ]


def _weights(weights) -> list[float] | None:
    if weights is None:
        return None
    if not isinstance(weights, Weights):
        raise InvalidInputError(
            f"weights must be a hevc_otpa.Weights, got {type(weights).__name__}"
        )
    return weights.as_tuple()


def _check(grid, method: str, clearance: float):
    if not isinstance(grid, OccupancyGrid):
        raise InvalidInputError(f"grid must be an OccupancyGrid, got {type(grid).__name__}")
    if method not in METHODS:
        raise InvalidInputError(f"method must be one of {METHODS}, got {method!r}")
    try:
        clearance = float(clearance)
    except (TypeError, ValueError):
        raise InvalidInputError(f"clearance must be a number, got {clearance!r}") from None
    if not (np.isfinite(clearance) and clearance >= 0):
        raise InvalidInputError(f"clearance must be finite and >= 0, got {clearance}")
    return clearance


#: ``max_expansions`` above this count as unlimited (the core counts in 63 bits)
MAX_EXPANSIONS = 2**63 - 1


def _limits(max_expansions, timeout) -> tuple[int | None, float | None]:
    """Validated search limits: a non-negative integer count (huge values mean
    unlimited) and a finite positive number of seconds."""
    if max_expansions is not None:
        if isinstance(max_expansions, (bool, np.bool_)) or not isinstance(
            max_expansions, (int, np.integer)
        ):
            raise InvalidInputError(
                f"max_expansions must be a non-negative integer or None, got {max_expansions!r}"
            )
        if max_expansions < 0:
            raise InvalidInputError(f"max_expansions must be >= 0, got {max_expansions}")
        max_expansions = min(int(max_expansions), MAX_EXPANSIONS)
    if timeout is not None:
        try:
            timeout = float(timeout)
        except (TypeError, ValueError):
            raise InvalidInputError(
                f"timeout must be a number of seconds, got {timeout!r}"
            ) from None
        if not (np.isfinite(timeout) and timeout > 0):
            raise InvalidInputError(f"timeout must be finite and > 0 seconds, got {timeout}")
    return max_expansions, timeout


def _result(grid: OccupancyGrid, raw, method: str, clearance: float, start, goal) -> PlanResult:
    path, expanded, generated, los, runtime = raw
    return PlanResult.from_path(
        grid,
        path,
        method=method,
        clearance=clearance,
        nodes_expanded=expanded,
        runtime_s=runtime,
        nodes_generated=generated,
        los_checks=los,
        start=start,
        goal=goal,
    )


def _with_margin(grid: OccupancyGrid, run, clearance: float, method: str):
    """Rerun a planner at Δ + the grid's rounding margin after its path at Δ
    could not be represented in floats; the result is certified at Δ."""
    margin = grid.rounding_margin(clearance)
    try:
        return run(clearance + margin)
    except (InvalidInputError, NoPathError) as e:
        raise UnrepresentablePathError(
            f"{method}: the only paths found keep Δ = {clearance} m in exact arithmetic but "
            f"not in float64 coordinates, and none keeps Δ + {margin:.3g} m ({e})"
        ) from None


def plan(
    grid: OccupancyGrid,
    start,
    goal,
    method: str = "hevc",
    clearance: float = 0.0,
    weights: Weights | None = None,
    max_expansions: int | None = None,
    timeout: float | None = None,
    **options,
) -> PlanResult:
    """Plan a Δ-safe path from ``start`` to ``goal`` (world metres, (d,)).

    Parameters
    ----------
    grid : OccupancyGrid
    start, goal : (d,) float
        World points inside the grid with D ≥ ``clearance``.
    method : str
        One of :data:`METHODS`.
    clearance : float
        The margin Δ, metres (0 = classic grid rules: touch, never cross).
    weights : Weights, optional
        Cost weights (HEVC only; default ``Weights()``).
    max_expansions, timeout : optional
        Search limits (expansions; seconds). Hitting one raises ``SearchLimitError``.
        For ``"rrt*"`` / ``"rrt-connect"`` ``timeout`` is the planning budget
        (RRT* refines until it runs out) and a failure is ``NoPathError``.
    **options
        Method-specific: ``"hybrid-astar"`` takes ``start_heading``,
        ``goal_heading``, ``turning_radius``, ``step``, ``heading_bins``,
        ``reverse`` (:func:`hevc_otpa.hybrid.hybrid_astar`); ``"rrt*"`` /
        ``"rrt-connect"`` take ``seed``, ``max_range``, ``simplify``
        (:func:`hevc_otpa.sampling.plan_rrt`).

    Raises
    ------
    InvalidInputError
        Malformed input, start/goal outside the grid or blocked.
    NoPathError
        No Δ-safe path exists (``SearchLimitError`` when a limit was hit).
    """
    clearance = _check(grid, method, clearance)
    if method in CORE_METHODS:
        max_expansions, timeout = _limits(max_expansions, timeout)
    if method == "hybrid-astar":
        from .hybrid import hybrid_astar

        if weights is not None:
            raise InvalidInputError("weights apply to method='hevc' only")
        return hybrid_astar(
            grid,
            start,
            goal,
            clearance,
            max_expansions=max_expansions,
            timeout=timeout,
            **options,
        )
    s = _point(start, grid.ndim, "start")
    g = _point(goal, grid.ndim, "goal")
    if method in ("rrt*", "rrt-connect"):
        from .sampling import plan_rrt

        if weights is not None or max_expansions is not None:
            raise InvalidInputError(f"{method} takes timeout (seconds), not weights/max_expansions")
        # endpoint validity with the same checks and messages as the core planners
        grid._core.check_endpoint(s, clearance, "start")
        grid._core.check_endpoint(g, clearance, "goal")
        return plan_rrt(grid, s, g, clearance, method, timeout=timeout, **options)
    if options:
        raise InvalidInputError(f"unexpected options for method {method!r}: {sorted(options)}")
    w = _weights(weights)
    raw = grid._core.plan(method, s, g, clearance, max_expansions, timeout, w)
    try:
        return _result(grid, raw, method, clearance, s, g)
    except UnrepresentablePathError:
        return _with_margin(
            grid,
            lambda d: _result(
                grid,
                grid._core.plan(method, s, g, d, max_expansions, timeout, w),
                method,
                clearance,
                s,
                g,
            ),
            clearance,
            method,
        )


def plan_many(
    grid: OccupancyGrid,
    starts,
    goals,
    method: str = "hevc",
    clearance: float = 0.0,
    weights: Weights | None = None,
    max_expansions: int | None = None,
    timeout: float | None = None,
    errors: str = "raise",
) -> list[PlanResult | None]:
    """Run many queries in parallel (all cores, GIL released).

    ``starts`` and ``goals`` are (N, d) world points. With ``errors="raise"``
    the first failing query's exception is raised; with ``errors="none"``
    failed queries give ``None`` (and ``errors="return"`` gives the exception
    instance in their place).
    """
    clearance = _check(grid, method, clearance)
    if method not in CORE_METHODS:
        raise InvalidInputError(
            f"plan_many runs the core planners {CORE_METHODS}; call plan() per query for {method!r}"
        )
    if errors not in ("raise", "none", "return"):
        raise InvalidInputError(f"errors must be 'raise', 'none' or 'return', got {errors!r}")
    max_expansions, timeout = _limits(max_expansions, timeout)
    s = _points(starts, grid.ndim, "starts")
    g = _points(goals, grid.ndim, "goals")
    if s.shape != g.shape:
        raise InvalidInputError(f"starts {s.shape} and goals {g.shape} must have the same shape")
    out: list = []
    raw_all = grid._core.plan_many(
        method, s, g, clearance, max_expansions, timeout, _weights(weights)
    )
    for a, b, raw in zip(s, g, raw_all, strict=True):
        if not isinstance(raw, BaseException):
            try:
                out.append(_result(grid, raw, method, clearance, a, b))
                continue
            except UnrepresentablePathError:
                try:
                    out.append(
                        plan(grid, a, b, method, clearance, weights, max_expansions, timeout)
                    )
                    continue
                except PlanningError as e:
                    raw = e
        if errors == "raise":
            raise raw
        out.append(None if errors == "none" else raw)
    return out


_ = PlanningError  # re-exported through the package
