"""Planner calls by name, the same way for every method.

Every planner is called as ``ho.plan(grid, start, goal, method=m,
clearance=Δ, timeout=..., **options)``. Sampling planners (``"rrt*"``,
``"rrt-connect"``) additionally get ``seed``; ``"hybrid-astar"`` gets
``start_heading`` (and ``goal_heading`` / ``turning_radius`` from the
options). When ``ho.plan`` does not know ``"hybrid-astar"`` yet, the call
falls back to :func:`hevc_otpa.hybrid.hybrid_astar`. A planner that is
neither in :data:`hevc_otpa.planning.METHODS` nor accepted by ``ho.plan``
raises :class:`PlannerUnavailableError`.
"""

from __future__ import annotations

import functools
import importlib
import inspect

import numpy as np

from .. import planning
from ..errors import InvalidInputError, NoPathError, PlanningError
from ..grid import OccupancyGrid

__all__ = [
    "KNOWN_PLANNERS",
    "PlannerUnavailableError",
    "available_planners",
    "call_planner",
    "planner_available",
]

#: the planners the simulator knows how to call (some may not be built yet)
KNOWN_PLANNERS = ("hevc", "astar", "theta*", "lazy-theta*", "rrt*", "rrt-connect", "hybrid-astar")
SAMPLING = ("rrt*", "rrt-connect")


class PlannerUnavailableError(InvalidInputError):
    """The planner name is known to the simulator but not implemented in this build."""


def _plan_accepts(method: str) -> bool:
    """Can ``ho.plan`` run ``method`` in this build? (listed in its METHODS and
    the backing module importable; for names it does not list, a probe call)."""
    if method in getattr(planning, "METHODS", ()):
        backing = {"hybrid-astar": "hevc_otpa.hybrid", "rrt*": "hevc_otpa.sampling"}
        backing["rrt-connect"] = backing["rrt*"]
        if method in backing:
            try:
                importlib.import_module(backing[method])
            except ImportError:
                return False
        return True
    grid = _probe_grid()
    kw = _kwargs(method, np.array([0.5, 0.5]), np.array([6.5, 6.5]), 0.0, None, {})
    try:
        planning.plan(grid, [0.5, 0.5], [6.5, 6.5], method=method, clearance=0.0, **kw)
    except (TypeError, ImportError):
        return False
    except InvalidInputError as e:
        return "method" not in str(e)
    except PlanningError:
        return True
    return True


@functools.cache
def _probe_grid() -> OccupancyGrid:
    return OccupancyGrid(np.zeros((8, 8), dtype=bool), 1.0)


def _hybrid_module():
    try:
        return importlib.import_module("hevc_otpa.hybrid")
    except ImportError:
        return None


@functools.cache
def _route(method: str) -> str | None:
    """ "plan" (through ho.plan), "hybrid" (hevc_otpa.hybrid), or None."""
    if _plan_accepts(method):
        return "plan"
    if method == "hybrid-astar":
        mod = _hybrid_module()
        if mod is not None and hasattr(mod, "hybrid_astar"):
            return "hybrid"
    return None


def planner_available(method: str) -> bool:
    """True if ``method`` can be called in this build."""
    if method not in KNOWN_PLANNERS and method not in getattr(planning, "METHODS", ()):
        return False
    return _route(method) is not None


def available_planners() -> tuple[str, ...]:
    """The planners of :data:`KNOWN_PLANNERS` callable in this build."""
    return tuple(m for m in KNOWN_PLANNERS if planner_available(m))


def check_planner(method) -> str:
    """Validate a planner name (``InvalidInputError`` / ``PlannerUnavailableError``)."""
    if not isinstance(method, str):
        raise InvalidInputError(f"planner must be a string, got {type(method).__name__}")
    known = set(KNOWN_PLANNERS) | set(getattr(planning, "METHODS", ()))
    if method not in known:
        raise InvalidInputError(f"planner must be one of {sorted(known)}, got {method!r}")
    if _route(method) is None:
        raise PlannerUnavailableError(
            f"planner {method!r} is not available in this build "
            f"(available: {', '.join(available_planners())})"
        )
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
    route = _route(method)
    if route == "plan" and method == "hybrid-astar":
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
    elif route == "plan":
        res = planning.plan(
            grid, start, goal, method=method, clearance=clearance, timeout=timeout, **kw
        )
    elif route == "hybrid":
        fn = _hybrid_module().hybrid_astar
        heading = kw.pop("start_heading")
        if "timeout" in inspect.signature(fn).parameters:
            kw.setdefault("timeout", timeout)
        res = fn(grid, start, goal, clearance, start_heading=heading, **kw)
    else:
        raise PlannerUnavailableError(f"planner {method!r} is not available in this build")
    path = np.asarray(res.path, dtype=np.float64)[:, :2]
    return np.ascontiguousarray(path), res
