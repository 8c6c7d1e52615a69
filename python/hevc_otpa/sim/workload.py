"""The seeded perturbation workload and ``success_rate`` (paper Table 3).

See the :mod:`hevc_otpa.sim` docstring for the workload and why it was chosen.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import maps, planning
from ..errors import InvalidInputError, PlanningError
from ..grid import OccupancyGrid
from .executor import Episode, Limits, run_episode
from .obstacles import DiscSet, MovingDisc

__all__ = ["Scenario", "SuccessRate", "make_scenario", "success_rate"]

_SCENARIO_KEYS = (
    "min_route",
    "resolution",
    "robot_radius",
    "clearance",
    "disc_speed",
    "disc_radius",
    "v_nominal",
)


@dataclass
class Scenario:
    """One seeded problem: the static ``grid``, ``start``/``goal`` (2,) metres,
    the moving ``obstacles`` and the static A* ``route`` (K, 2) they were aimed at."""

    grid: OccupancyGrid
    start: np.ndarray
    goal: np.ndarray
    obstacles: list
    route: np.ndarray
    robot_radius: float
    clearance: float
    seed: tuple


def _aim(route, grid, rng, speed, radius, mode, t_arrive, dt=0.05):
    """A disc that reaches ``route``'s point at arc fraction f at ``t_arrive`` s."""
    seg = np.linalg.norm(np.diff(route, axis=0), axis=1)
    s = np.r_[0.0, np.cumsum(seg)]
    f = rng.uniform(0.2, 0.8)
    target = f * s[-1]
    i = min(int(np.searchsorted(s, target, side="right")) - 1, len(seg) - 1)
    tang = (route[i + 1] - route[i]) / max(seg[i], 1e-12)
    point = route[i] + (target - s[i]) * tang
    ang = np.arctan2(tang[1], tang[0]) + rng.choice([-1, 1]) * np.deg2rad(rng.uniform(50, 130))
    u = speed * np.array([np.cos(ang), np.sin(ang)])
    lo, hi = grid.bounds
    point = np.clip(point, lo + radius + 1e-6, hi - radius - 1e-6)
    t_go = max(0.0, t_arrive(target) + rng.uniform(-1.0, 1.0))
    # run the (reversible) bounce motion backwards from the crossing point
    back = DiscSet([MovingDisc(point, radius, -u, mode="bounce")], grid.bounds)
    for _ in range(int(round(t_go / dt))):
        back.step(dt)
    return MovingDisc(back.c[0], radius, -back.u[0], mode=mode, turn_sigma=1.0)


def make_scenario(
    density: str = "moderate",
    seed=0,
    shape=(64, 64),
    n_obstacles: int = 4,
    resolution: float = 0.125,
    robot_radius: float = 0.2,
    clearance: float | None = None,
    disc_speed=(0.3, 0.7),
    disc_radius=(0.15, 0.3),
    v_nominal: float = 0.6,
    min_route: float = 0.4,
) -> Scenario:
    """Build the seeded scenario ``seed`` (an int or a sequence of ints)."""
    if density not in maps.FILL:
        raise InvalidInputError(f"density must be one of {sorted(maps.FILL)}, got {density!r}")
    if int(n_obstacles) < 0:
        raise InvalidInputError(f"n_obstacles must be >= 0, got {n_obstacles}")
    R = float(robot_radius)
    delta = R + max(0.05, 0.25 * R) if clearance is None else float(clearance)
    rng = np.random.default_rng(seed)
    for _ in range(100):
        occ = maps.random_map(density, shape, int(rng.integers(2**31)))
        grid = OccupancyGrid(occ, resolution)
        try:
            st, go = maps.random_queries(grid, 1, delta, int(rng.integers(2**31)), min_dist=0.5)
            route = planning.plan(grid, st[0], go[0], method="astar", clearance=delta).path
        except (PlanningError, InvalidInputError):
            continue
        start, goal = st[0], go[0]
        if grid.clearance(start[None])[0] < delta:
            continue
        seg = np.linalg.norm(np.diff(route, axis=0), axis=1)
        # a long enough route spreads the discs' crossings out in time (on a
        # short one every disc converges on the robot at once: an ambush)
        lo, hi = grid.bounds
        if seg.sum() < min_route * float(np.linalg.norm(hi - lo)):
            continue
        discs = []
        for k in range(int(n_obstacles)):
            for _ in range(50):
                d = _aim(
                    route,
                    grid,
                    rng,
                    rng.uniform(*disc_speed),
                    rng.uniform(*disc_radius),
                    "bounce" if k % 2 == 0 else "random_walk",
                    lambda arc: arc / (v_nominal * 1.0),
                )
                if np.linalg.norm(np.asarray(d.center) - start) > R + d.radius + 1.0:
                    discs.append(d)
                    break
        return Scenario(grid, start, goal, discs, route, R, delta, tuple(np.atleast_1d(seed)))
    raise InvalidInputError(f"could not build a solvable {density} scenario for seed {seed}")


@dataclass
class SuccessRate:
    """Outcome of ``success_rate``.

    rate : fraction of successful episodes; collisions / timeouts : counts;
    mean_replans; mean_time_to_goal (s, successful episodes);
    median_planning_time (s per planner call); episodes : list of Episode.
    """

    method: str
    density: str
    trials: int
    rate: float
    collisions: int
    timeouts: int
    mean_replans: float
    mean_time_to_goal: float
    median_planning_time: float
    min_clearance: float
    episodes: list = field(default_factory=list, repr=False)

    def summary(self) -> dict:
        d = {k: getattr(self, k) for k in self.__dataclass_fields__ if k != "episodes"}
        d["seeds_failed"] = [e.seed for e in self.episodes if not e.success]
        return d


def success_rate(
    method: str,
    density: str = "moderate",
    trials: int = 100,
    seed: int = 0,
    shape=(64, 64),
    n_obstacles: int = 4,
    progress: bool = True,
    keep_episodes: bool = True,
    **kw,
) -> SuccessRate:
    """Run ``trials`` seeded episodes of the workload with ``method``.

    Trial i uses scenario seed ``(seed, i)`` for every method, so all
    planners face the same maps, queries and discs. Keyword arguments
    ``resolution``, ``robot_radius``, ``clearance``, ``disc_speed``,
    ``disc_radius``, ``v_nominal`` shape the scenario; the rest go to
    :func:`run_episode` (e.g. ``limits``, ``dt``, ``time_limit``,
    ``planner_options``, ``config``).
    """
    trials = int(trials)
    if trials < 1:
        raise InvalidInputError(f"trials must be >= 1, got {trials}")
    skw = {k: kw.pop(k) for k in _SCENARIO_KEYS if k in kw}
    kw.setdefault("limits", Limits())
    it = range(trials)
    if progress:
        from tqdm.auto import tqdm

        it = tqdm(it, desc=f"{method} {density}", leave=False)
    episodes: list[Episode] = []
    for i in it:
        sc = make_scenario(density, (int(seed), i), shape, n_obstacles, **skw)
        ep = run_episode(
            sc.grid,
            sc.start,
            sc.goal,
            planner=method,
            obstacles=sc.obstacles,
            robot_radius=sc.robot_radius,
            clearance=sc.clearance,
            seed=int(seed) * 100_003 + i,
            **kw,
        )
        if not keep_episodes:
            ep.grid = None
            ep.events = [e for e in ep.events if not e.success]
        episodes.append(ep)
    ok = [e for e in episodes if e.success]
    times = [t for e in episodes for t in e.planning_times]
    return SuccessRate(
        method=method,
        density=density,
        trials=trials,
        rate=len(ok) / trials,
        collisions=sum(e.collided for e in episodes),
        timeouts=sum(e.reason == "timeout" for e in episodes),
        mean_replans=float(np.mean([e.replans for e in episodes])),
        mean_time_to_goal=float(np.mean([e.time_to_goal for e in ok])) if ok else float("nan"),
        median_planning_time=float(np.median(times)) if times else float("nan"),
        min_clearance=float(min(e.min_clearance for e in episodes)),
        episodes=episodes if keep_episodes else [],
    )
