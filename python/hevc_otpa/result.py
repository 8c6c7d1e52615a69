"""``PlanResult``: what every planner returns, Rust or reference Python."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class PlanResult:
    """A Δ-safe path and the search statistics.

    Attributes
    ----------
    path : (K, d) float64
        Waypoints in world metres, ``path[0]`` is the start, ``path[-1]`` the goal.
    length : float
        Euclidean length of the polyline, metres.
    nodes_expanded : int
        Nodes popped from the open list and expanded.
    runtime_s : float
        Wall-clock time of the search, seconds.
    min_clearance : float
        Exact minimum of D(x) over every point of the path, metres.
    method : str
        Planner that produced the path.
    clearance : float
        The margin Δ (metres) the path was planned and certified for.
    nodes_generated, los_checks : int
        Nodes pushed to the open list; line-of-sight tests performed.
    turn_total : float
        Sum of absolute turn angles at interior waypoints, radians.
    curvature_var : float
        See :func:`hevc_otpa.metrics.curvature_variance`.
    """

    path: np.ndarray
    length: float
    nodes_expanded: int
    runtime_s: float
    min_clearance: float
    method: str = ""
    clearance: float = 0.0
    nodes_generated: int = 0
    los_checks: int = 0
    turn_total: float = 0.0
    curvature_var: float = 0.0
    extra: dict = field(default_factory=dict)

    @classmethod
    def from_path(
        cls,
        grid,
        path: np.ndarray,
        *,
        method: str,
        clearance: float,
        nodes_expanded: int,
        runtime_s: float,
        nodes_generated: int = 0,
        los_checks: int = 0,
        extra: dict | None = None,
    ) -> PlanResult:
        """A result for ``path`` on ``grid``, with the derived fields (length,
        exact minimum clearance, turning and curvature) computed once, here."""
        from . import metrics

        return cls(
            path=path,
            length=metrics.path_length(path),
            nodes_expanded=int(nodes_expanded),
            runtime_s=float(runtime_s),
            min_clearance=grid.path_clearance(path),
            method=method,
            clearance=float(clearance),
            nodes_generated=int(nodes_generated),
            los_checks=int(los_checks),
            turn_total=metrics.turn_total(path),
            curvature_var=metrics.curvature_var(path),
            extra={} if extra is None else extra,
        )
