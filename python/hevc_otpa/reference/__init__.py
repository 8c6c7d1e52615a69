"""Pure-Python reference planners (the baseline the Rust core is measured against).

``astar``, ``theta_star`` and ``lazy_theta_star`` take a grid (``occupied``,
``resolution``, ``origin``), world start/goal points and a clearance Δ in
metres, and return a :class:`hevc_otpa.result.PlanResult`. They share the
exact geometry of :mod:`hevc_otpa.reference.geometry`. Plain Python with
``heapq``: readable and reasonably fast, not vectorised.
"""

from __future__ import annotations

from .astar import astar
from .theta_star import lazy_theta_star, theta_star

__all__ = ["astar", "lazy_theta_star", "theta_star"]
