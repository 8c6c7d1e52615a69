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
        Minimum of D(x) over every point of the path, metres: a certified
        lower bound of the exact value, never above it (the float value less
        a rounding bound of ~1e-13 relative, or exactly Δ where the exact
        test proved D ≥ Δ along a segment that hugs Δ).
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
        start=None,
        goal=None,
    ) -> PlanResult:
        """A certified result for ``path`` on ``grid``, with the derived fields
        (length, minimum clearance, turning and curvature) computed once, here.

        The float waypoints are certified Δ-safe *exactly* (rational
        arithmetic where the float test cannot decide; ``rust/src/certify.rs``):
        waypoints rounding left an ulp on the wrong side of Δ are moved by
        single ulps. ``start`` / ``goal`` (the caller's points) become
        ``path[0]`` / ``path[-1]`` when they are exactly Δ-safe. Raises
        ``UnrepresentablePathError`` when no such waypoints exist.
        """
        from . import metrics
        from .errors import UnrepresentablePathError

        out = grid._core.certify_path(
            np.ascontiguousarray(path, dtype=np.float64),
            float(clearance),
            None if start is None else [float(v) for v in start],
            None if goal is None else [float(v) for v in goal],
        )
        if out is None:
            raise UnrepresentablePathError(
                f"{method}: the path is Δ-safe in cell units but no float64 waypoints "
                f"near it keep Δ = {clearance} m exactly"
            )
        path, lower = out
        length, turn_total, curvature_var = metrics.path_summary(path)
        return cls(
            path=path,
            length=length,
            nodes_expanded=int(nodes_expanded),
            runtime_s=float(runtime_s),
            min_clearance=float(lower),
            method=method,
            clearance=float(clearance),
            nodes_generated=int(nodes_generated),
            los_checks=int(los_checks),
            turn_total=turn_total,
            curvature_var=curvature_var,
            extra={} if extra is None else extra,
        )
