"""Planner calls by name, the same way for every method.

Every planner is called as ``ho.plan(grid, start, goal, method=m,
clearance=Δ, timeout=..., **options)``. Sampling planners (``"rrt*"``,
``"rrt-connect"``) additionally get ``seed``; ``"hybrid-astar"`` gets
``start_heading`` (and ``goal_heading`` / ``turning_radius`` from the
options) and may back up.
"""

from __future__ import annotations

import numpy as np

from .. import planning
from ..errors import InvalidInputError, NoPathError
from ..grid import OccupancyGrid

__all__ = ["KNOWN_PLANNERS", "available_planners", "call_planner", "planner_available"]

#: the planners the simulator can drive (``ho.plan`` methods for 2D maps)
KNOWN_PLANNERS = ("hevc", "astar", "theta*", "lazy-theta*", "rrt*", "rrt-connect", "hybrid-astar")
SAMPLING = ("rrt*", "rrt-connect")


def planner_available(method: str) -> bool:
    """True if the simulator can drive ``method``."""
    return method in KNOWN_PLANNERS


def available_planners() -> tuple[str, ...]:
    """The planners of :data:`KNOWN_PLANNERS`."""
    return KNOWN_PLANNERS


def check_planner(method) -> str:
    """Validate a planner name (``InvalidInputError``)."""
    if not isinstance(method, str):
        raise InvalidInputError(f"planner must be a string, got {type(method).__name__}")
    if method not in KNOWN_PLANNERS:
        raise InvalidInputError(f"planner must be one of {sorted(KNOWN_PLANNERS)}, got {method!r}")
    return method


def _kwargs(method, start, goal, clearance, seed, options) -> dict:
    kw = dict(options)
    if method in SAMPLING and seed is not None:
        kw.setdefault("seed", int(seed))
    if method == "hybrid-astar":
        heading = float(np.arctan2(goal[1] - start[1], goal[0] - start[0]))
        kw.setdefault("start_heading", heading)
        kw.setdefault("reverse", True)  # the robot may back out of a dead end
    return kw


def call_planner(
    method: str,
    grid: OccupancyGrid,
    start,
    goal,
    clearance: float,
    *,
    timeout: float | None,
    seed: int | None = None,
    options: dict | None = None,
):
    """Plan with ``method`` → (K, 2) path (positions only; hybrid poses are
    reduced to their x, y) and the ``PlanResult``. Planner errors propagate."""
    start = np.asarray(start, dtype=np.float64)
    goal = np.asarray(goal, dtype=np.float64)
    kw = _kwargs(method, start, goal, clearance, seed, options or {})
    if method == "hybrid-astar":
        # the unicycle can turn on the spot: when no car path leaves the
        # current heading, plan from the other headings (DWA turns the robot)
        h0 = kw.pop("start_heading")
        err: Exception | None = None
        for dh in (0.0, 0.5 * np.pi, -0.5 * np.pi, np.pi):
            try:
                res = planning.plan(
                    grid,
                    start,
                    goal,
                    method=method,
                    clearance=clearance,
                    timeout=timeout,
                    start_heading=h0 + dh,
                    **kw,
                )
                break
            except NoPathError as e:
                err = e
        else:
            assert err is not None
            raise err
    else:
        res = planning.plan(
            grid, start, goal, method=method, clearance=clearance, timeout=timeout, **kw
        )
    path = np.asarray(res.path, dtype=np.float64)[:, :2]
    return np.ascontiguousarray(path), res
