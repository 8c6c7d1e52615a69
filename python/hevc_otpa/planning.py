"""``plan`` and ``plan_many``: one entry point for every 2D/3D grid planner.

Methods: ``"astar"`` (8/26-connected, MovingAI rules), ``"theta*"``,
``"lazy-theta*"``. Every returned path is Δ-safe, certified exactly by the
core, and its ``min_clearance`` is the exact minimum of D over the path.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import metrics
from .errors import InvalidInputError, PlanningError
from .grid import OccupancyGrid, _point, _points
from .result import PlanResult

__all__ = ["METHODS", "Weights", "plan", "plan_many"]

#: planners implemented in the Rust core
METHODS = ("astar", "theta*", "lazy-theta*")


@dataclass(frozen=True)
class Weights:
    """Edge-cost weights of the HEVC planner (paper §5): α·length + β·φΔ + γ·κ,
    priority f = g + h + λ·φΔ(n)."""

    alpha: float = 1.0
    beta: float = 0.0
    gamma: float = 0.0
    lam: float = 0.0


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


def _result(grid: OccupancyGrid, raw, method: str, clearance: float) -> PlanResult:
    path, expanded, generated, los, runtime = raw
    return PlanResult(
        path=path,
        length=metrics.path_length(path),
        nodes_expanded=int(expanded),
        runtime_s=float(runtime),
        min_clearance=grid.path_clearance(path),
        method=method,
        clearance=clearance,
        nodes_generated=int(generated),
        los_checks=int(los),
        turn_total=metrics.turn_total(path),
        curvature_var=metrics.curvature_var(path),
    )


def plan(
    grid: OccupancyGrid,
    start,
    goal,
    method: str = "theta*",
    clearance: float = 0.0,
    weights: Weights | None = None,
    max_expansions: int | None = None,
    timeout: float | None = None,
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
        Cost weights (HEVC only).
    max_expansions, timeout : optional
        Search limits (expansions; seconds). Hitting one raises ``SearchLimitError``.

    Raises
    ------
    InvalidInputError
        Malformed input, start/goal outside the grid or blocked.
    NoPathError
        No Δ-safe path exists (``SearchLimitError`` when a limit was hit).
    """
    clearance = _check(grid, method, clearance)
    s = _point(start, grid.ndim, "start")
    g = _point(goal, grid.ndim, "goal")
    raw = grid._core.plan(method, s, g, clearance, max_expansions, timeout)
    return _result(grid, raw, method, clearance)


def plan_many(
    grid: OccupancyGrid,
    starts,
    goals,
    method: str = "theta*",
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
    if errors not in ("raise", "none", "return"):
        raise InvalidInputError(f"errors must be 'raise', 'none' or 'return', got {errors!r}")
    s = _points(starts, grid.ndim, "starts")
    g = _points(goals, grid.ndim, "goals")
    if s.shape != g.shape:
        raise InvalidInputError(f"starts {s.shape} and goals {g.shape} must have the same shape")
    out: list = []
    for raw in grid._core.plan_many(method, s, g, clearance, max_expansions, timeout):
        if isinstance(raw, BaseException):
            if errors == "raise":
                raise raw
            out.append(None if errors == "none" else raw)
        else:
            out.append(_result(grid, raw, method, clearance))
    return out


_ = PlanningError  # re-exported through the package
