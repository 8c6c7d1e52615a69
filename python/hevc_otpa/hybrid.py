"""``hybrid_astar``: Hybrid A* (Dolgov et al. 2008/2010) for a car-like disc robot.

The search runs in the Rust core (``rust/src/search/hybrid_astar.rs``, whose
module docs give the algorithm, the heuristic and its admissibility proof, and
the certification argument). In short:

* states ``(x, y, θ)`` kept continuous in the nodes, closed set over
  ``cell × heading bin``;
* motion primitives: arcs of curvature ``{−1/R, 0, +1/R}`` and arc length
  ``step``, forward only (the Dubins car) or also in reverse
  (``reverse=True``, the Reeds–Shepp car, reverse driving costs
  ``reverse_cost ×`` its length);
* heuristic ``max(Dubins or Euclidean distance, 2D obstacle-aware bound)``;
* analytic expansion to the goal by the shortest Δ-safe Dubins word (all
  six), or — with a free goal heading (``goal_heading=None``) — by the
  arc-then-straight path that turns until the heading points at the goal.
  The goal is reached only that way, so the path ends exactly at the goal
  position (and heading, when given);
* **certified** clearance: every arc is covered by chords with the exact
  chord clearance ``≥ Δ + sagitta``; the returned dense poses are those chord
  end points, so the polyline ``path`` is itself Δ-safe. At Δ = 0 straight
  pieces follow the classic grid rules (may touch, never cross) and arcs stay
  strictly outside the obstacles.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from .errors import InvalidInputError, UnrepresentablePathError
from .grid import OccupancyGrid, _point
from .planning import MAX_EXPANSIONS, _with_margin
from .result import PlanResult

__all__ = ["DEFAULT_TURNING_RADIUS_CELLS", "hybrid_astar"]

#: default minimum turning radius, in cells (``turning_radius=None`` gives
#: this many times ``grid.resolution`` metres)
DEFAULT_TURNING_RADIUS_CELLS = 2.0


def _number(v, name: str, *, positive: bool = False, at_least: float | None = None) -> float:
    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        raise InvalidInputError(f"{name} must be a number, got {v!r}")
    v = float(v)
    if not math.isfinite(v):
        raise InvalidInputError(f"{name} must be finite, got {v}")
    if positive and not v > 0:
        raise InvalidInputError(f"{name} must be > 0, got {v}")
    if at_least is not None and v < at_least:
        raise InvalidInputError(f"{name} must be >= {at_least}, got {v}")
    return v


def _count(v, name: str, *, low: int, high: int | None = None) -> int:
    if isinstance(v, bool) or not isinstance(v, numbers.Integral):
        raise InvalidInputError(f"{name} must be an integer, got {v!r}")
    v = int(v)
    if v < low or (high is not None and v > high):
        rng = f">= {low}" if high is None else f"in {low}..{high}"
        raise InvalidInputError(f"{name} must be {rng}, got {v}")
    return v


def hybrid_astar(
    grid: OccupancyGrid,
    start,
    goal,
    clearance: float = 0.0,
    *,
    start_heading: float = 0.0,
    goal_heading: float | None = None,
    turning_radius: float | None = None,
    step: float | None = None,
    heading_bins: int = 72,
    reverse: bool = False,
    reverse_cost: float = 2.0,
    max_expansions: int | None = None,
    timeout: float | None = None,
) -> PlanResult:
    """Plan a Δ-safe, curvature-bounded path for a car-like disc robot (2D grids).

    Parameters
    ----------
    grid : OccupancyGrid
        A 2D grid.
    start, goal : (2,) float
        World positions, metres, inside the grid with D ≥ ``clearance``.
    clearance : float
        The margin Δ, metres (the disc's radius plus any safety margin).
    start_heading : float
        Start heading, radians (counter-clockwise from +x).
    goal_heading : float or None
        Goal heading, radians; ``None`` leaves it free (the path then ends
        with a straight piece pointing at the goal).
    turning_radius : float, optional
        Minimum turning radius R, metres; default
        ``DEFAULT_TURNING_RADIUS_CELLS * grid.resolution`` (2 cells).
    step : float, optional
        Arc length of a motion primitive, metres; default ``√2 · resolution``
        (one cell diagonal).
    heading_bins : int
        Heading bins of the closed set (default 72, i.e. 5°).
    reverse : bool
        Allow reverse motions (Reeds–Shepp car); the analytic expansion still
        drives forward.
    reverse_cost : float
        Cost multiplier of reverse driving (≥ 1).
    max_expansions, timeout : optional
        Search limits (expansions; seconds). Hitting one raises ``SearchLimitError``.

    Returns
    -------
    PlanResult
        ``path`` (K, 2): the positions of the dense poses (the certified chord
        end points, start..goal); ``extra["poses"]`` (K, 3) x, y, heading;
        ``extra["directions"]`` (K-1,) +1 forward / −1 reverse per chord;
        ``extra["arc_length"]`` the driven arc length (m; ``length`` is that of
        the polyline, slightly shorter); ``extra["turning_radius"]``,
        ``extra["step"]`` (m), ``extra["heading_bins"]``, ``extra["reverse"]``.
        ``min_clearance`` is the exact minimum of D over ``path``.

    Raises
    ------
    InvalidInputError
        Malformed input (NaN, wrong shape, R ≤ 0, a 3D grid, …), start/goal
        outside the grid or blocked.
    NoPathError
        No Δ-safe path found (``SearchLimitError`` when a limit was hit).
    """
    if not isinstance(grid, OccupancyGrid):
        raise InvalidInputError(f"grid must be an OccupancyGrid, got {type(grid).__name__}")
    if grid.ndim != 2:
        raise InvalidInputError(f"hybrid A* is 2D only, got a {grid.ndim}D grid")
    clearance = _number(clearance, "clearance", at_least=0.0)
    s = _point(start, 2, "start")
    g = _point(goal, 2, "goal")
    start_heading = _number(start_heading, "start_heading")
    if goal_heading is not None:
        goal_heading = _number(goal_heading, "goal_heading")
    res = float(grid.resolution)
    if turning_radius is None:
        turning_radius = DEFAULT_TURNING_RADIUS_CELLS * res
    turning_radius = _number(turning_radius, "turning_radius", positive=True)
    step = math.sqrt(2.0) * res if step is None else _number(step, "step", positive=True)
    heading_bins = _count(heading_bins, "heading_bins", low=1, high=65536)
    if not isinstance(reverse, (bool, np.bool_)):
        raise InvalidInputError(f"reverse must be a bool, got {reverse!r}")
    reverse_cost = _number(reverse_cost, "reverse_cost", at_least=1.0)
    if max_expansions is not None:
        max_expansions = min(_count(max_expansions, "max_expansions", low=0), MAX_EXPANSIONS)
    if timeout is not None:
        timeout = _number(timeout, "timeout", positive=True)

    def run(margin: float) -> PlanResult:
        raw = grid._core.plan_hybrid(
            [s[0], s[1], start_heading],
            g,
            goal_heading,
            margin,
            turning_radius,
            step,
            heading_bins,
            bool(reverse),
            reverse_cost,
            max_expansions,
            timeout,
        )
        return _result(grid, raw, s, g, clearance, turning_radius, step, heading_bins, reverse)

    try:
        return run(clearance)
    except UnrepresentablePathError:
        return _with_margin(grid, run, clearance, "hybrid-astar")


def _result(grid, raw, s, g, clearance, turning_radius, step, heading_bins, reverse) -> PlanResult:
    poses, dirs, expanded, generated, los, runtime, arc_length = raw
    path = np.ascontiguousarray(poses[:, :2])
    res = PlanResult.from_path(
        grid,
        path,
        method="hybrid-astar",
        clearance=clearance,
        nodes_expanded=expanded,
        runtime_s=runtime,
        nodes_generated=generated,
        los_checks=los,
        start=s,
        goal=g,
        extra={
            "poses": poses,
            "directions": dirs,
            "arc_length": float(arc_length),
            "turning_radius": turning_radius,
            "step": step,
            "heading_bins": heading_bins,
            "reverse": bool(reverse),
        },
    )
    # the certified positions (the given start and goal, ulp moves) in the poses
    if len(res.path) == len(poses):
        poses[:, :2] = res.path
    else:
        _sync_poses(res, poses, dirs)
    return res


def _sync_poses(res: PlanResult, poses: np.ndarray, dirs: np.ndarray) -> None:
    """Poses and directions for a certified path with added waypoints (a copy
    of a pinned end, a halved chord): an added point takes the heading and
    the direction of the chord it lies on."""
    path = res.path
    tol = 1e-9 * (1.0 + float(np.max(np.abs(path))))
    chord = np.empty(len(path))  # original pose index, x.5 inside chord x → x + 1
    j = 0
    for k, p in enumerate(path):
        if j < len(poses) and np.all(np.abs(p - poses[j, :2]) <= tol):
            chord[k] = j
            j += 1
        else:
            chord[k] = j - 0.5
    heading = poses[np.clip(np.floor(chord).astype(int), 0, len(poses) - 1), 2]
    seg = np.clip(np.floor((chord[:-1] + chord[1:]) / 2).astype(int), 0, max(len(dirs) - 1, 0))
    res.extra["poses"] = np.column_stack([path, heading])
    res.extra["directions"] = np.asarray(dirs)[seg] if len(dirs) else np.asarray(dirs)
