"""Closed-loop simulation of a disc robot among moving discs (paper §14.6, Table 3).

``run_episode`` plans with any planner by name, retimes the path under the
robot's limits, tracks it, monitors the predicted clearance and replans;
``success_rate`` runs the seeded perturbation workload below; ``plot_episode``
draws one episode. See :mod:`hevc_otpa.sim.executor` for the world and the
executor (identical for every planner).

The workload (``success_rate``; every number is a keyword argument)
--------------------------------------------------------------------
* Map: ``ho.maps.random_map(density, (64, 64), seed)`` at 0.125 m per cell —
  an 8 m × 8 m room with 10 / 20 / 30 % of boxes and discs 0.16–1 m across.
* Robot: a disc of radius R = 0.2 m, ``Limits(v_max=1.0 m/s, a_max=1.5 m/s²)``
  (DWA also ω ≤ 3 rad/s, dω/dt ≤ 10 rad/s²); planners use Δ = 0.25 m
  (R + 5 cm); control step 0.05 s; time limit 30 s; goal tolerance 0.15 m.
* Query: ``ho.maps.random_queries(grid, 1, clearance=Δ, min_dist=0.5)``
  (start and goal ≥ 5.7 m apart unless the free component is small), kept
  only if a Δ-safe static path exists (A* — the reference route below, the
  same for every planner) and that route is at least ``min_route = 0.4`` of
  the map diagonal long (4.5 m): on a short route every disc would converge
  on the robot at once.
* Moving discs: ``n_obstacles = 4`` discs of radius 0.15–0.3 m and speed
  0.3–0.7 m/s (below the robot's 1 m/s, so a dodge is always possible in the
  open), alternating ``"bounce"`` and ``"random_walk"`` (1 rad/√s). Disc k
  is aimed to cross the reference route at arc fraction ~ U(0.2, 0.8)
  at the time the robot would get there at 0.6 v_max (± 1 s), at 50–130°
  to the route direction, and starts at least 1 m from the robot.

Why: the room is small enough that an episode costs ~0.1–0.3 s of CPU
(3000 episodes for the full benchmark on 2 cores), large enough that a
path has several corners and passes obstacles within a few Δ; discs slower
than the robot and perfectly sensed (position and velocity) make every
collision a failure of the plan/monitor/replan loop rather than a hopeless
ambush, while crossing routes aimed at the robot make replanning necessary
in most episodes.
"""

from __future__ import annotations

from .dwa import DWAConfig
from .executor import Episode, ExecutorConfig, Limits, ReplanEvent, run_episode
from .obstacles import MODES, DiscSet, MovingDisc
from .planners import (
    KNOWN_PLANNERS,
    available_planners,
    planner_available,
)
from .retime import TimedPath, retime
from .workload import Scenario, SuccessRate, make_scenario, success_rate


def plot_episode(episode, path, **kwargs):
    """Write a PNG of ``episode`` to ``path`` (see :func:`hevc_otpa.sim.plot.plot_episode`)."""
    from .plot import plot_episode as _plot

    return _plot(episode, path, **kwargs)


__all__ = [
    "KNOWN_PLANNERS",
    "MODES",
    "DWAConfig",
    "DiscSet",
    "Episode",
    "ExecutorConfig",
    "Limits",
    "MovingDisc",
    "ReplanEvent",
    "Scenario",
    "SuccessRate",
    "TimedPath",
    "available_planners",
    "make_scenario",
    "planner_available",
    "plot_episode",
    "retime",
    "run_episode",
    "success_rate",
]
