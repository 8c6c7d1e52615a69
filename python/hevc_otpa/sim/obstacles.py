"""Moving disc obstacles: ``MovingDisc`` (the user-facing description) and
``DiscSet`` (the vectorised state the simulator steps).

Motion within one control step is the straight segment between the recorded
positions (positions are updated, then reflected at the walls in ``"bounce"``
mode), so the recorded series *is* the continuous motion and the simulator's
collision check over a step is exact. This is the simulator's definition of
the disc motion: on a step with a reflection the chord from the old to the
reflected position stays inside the box but does not touch the wall — an
elastic disc would reach up to |u⊥|·dt/2 further (1.75 cm at 0.7 m/s and
dt = 0.05 s), so a robot in that sliver next to a wall is not grazed here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidInputError

__all__ = ["MODES", "DiscSet", "MovingDisc"]

#: motion models of a disc
MODES = ("constant", "bounce", "random_walk")


def _vec2(value, name: str) -> tuple[float, float]:
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidInputError(f"{name} must be 2 numbers, got {value!r}") from None
    if a.shape != (2,):
        raise InvalidInputError(f"{name} must have shape (2,), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InvalidInputError(f"{name} must be finite, got {a.tolist()}")
    return float(a[0]), float(a[1])


@dataclass(frozen=True)
class MovingDisc:
    """A disc obstacle moving in the plane.

    Parameters
    ----------
    center : (2,) float
        Initial centre, world metres.
    radius : float
        Radius, metres (> 0).
    velocity : (2,) float
        Initial velocity, m/s.
    mode : str
        ``"constant"``: straight line at constant velocity (may leave the map).
        ``"bounce"``: constant speed, reflected elastically so the whole disc
        stays inside ``bounds`` (default: the grid's box).
        ``"random_walk"``: like ``"bounce"`` but the heading diffuses,
        ``heading += turn_sigma * sqrt(dt) * N(0, 1)`` every step, speed kept.
    turn_sigma : float
        Heading diffusion of ``"random_walk"``, rad/√s.
    bounds : ((2,), (2,)), optional
        (lower, upper) corners of the box for ``"bounce"``/``"random_walk"``.
    seed : int, optional
        Seed of this disc's random walk; default: derived from the episode
        seed and the disc's index, so an episode is reproducible either way.
    """

    center: tuple[float, float]
    radius: float
    velocity: tuple[float, float] = (0.0, 0.0)
    mode: str = "constant"
    turn_sigma: float = 1.0
    bounds: tuple | None = None
    seed: int | None = None

    def __post_init__(self):
        object.__setattr__(self, "center", _vec2(self.center, "MovingDisc.center"))
        object.__setattr__(self, "velocity", _vec2(self.velocity, "MovingDisc.velocity"))
        try:
            r = float(self.radius)
        except (TypeError, ValueError):
            raise InvalidInputError(
                f"MovingDisc.radius must be a number, got {self.radius!r}"
            ) from None
        if not (np.isfinite(r) and r > 0):
            raise InvalidInputError(f"MovingDisc.radius must be finite and > 0, got {r}")
        object.__setattr__(self, "radius", r)
        if self.mode not in MODES:
            raise InvalidInputError(f"MovingDisc.mode must be one of {MODES}, got {self.mode!r}")
        ts = float(self.turn_sigma)
        if not (np.isfinite(ts) and ts >= 0):
            raise InvalidInputError(f"MovingDisc.turn_sigma must be finite and >= 0, got {ts}")
        object.__setattr__(self, "turn_sigma", ts)
        if self.bounds is not None:
            lo = _vec2(self.bounds[0], "MovingDisc.bounds[0]")
            hi = _vec2(self.bounds[1], "MovingDisc.bounds[1]")
            if not (hi[0] - lo[0] > 2 * r and hi[1] - lo[1] > 2 * r):
                raise InvalidInputError(
                    f"MovingDisc.bounds {lo}..{hi} must be wider than the disc diameter {2 * r}"
                )
            object.__setattr__(self, "bounds", (lo, hi))


class DiscSet:
    """The state of M discs: centres (M, 2), velocities (M, 2), radii (M,).

    ``step(dt)`` advances every disc by one control step; ``predict(tau)``
    gives the constant-velocity prediction the planners are allowed to use.
    """

    def __init__(self, discs, grid_bounds, seed: int = 0):
        discs = list(discs)
        for k, d in enumerate(discs):
            if not isinstance(d, MovingDisc):
                raise InvalidInputError(
                    f"obstacles[{k}] must be a hevc_otpa.sim.MovingDisc, got {type(d).__name__}"
                )
        self.discs = discs
        m = len(discs)
        self.c = np.array([d.center for d in discs], dtype=np.float64).reshape(m, 2)
        self.u = np.array([d.velocity for d in discs], dtype=np.float64).reshape(m, 2)
        self.r = np.array([d.radius for d in discs], dtype=np.float64).reshape(m)
        glo, ghi = (np.asarray(b, dtype=np.float64) for b in grid_bounds)
        self.lo = np.empty((m, 2))
        self.hi = np.empty((m, 2))
        for k, d in enumerate(discs):
            lo, hi = (glo, ghi) if d.bounds is None else map(np.asarray, d.bounds)
            self.lo[k] = np.asarray(lo) + d.radius
            self.hi[k] = np.asarray(hi) - d.radius
            if d.mode != "constant" and (
                np.any(self.c[k] < self.lo[k]) or np.any(self.c[k] > self.hi[k])
            ):
                raise InvalidInputError(
                    f"obstacles[{k}] ({d.mode}) must start with the whole disc inside its "
                    f"bounds, centre {list(d.center)} radius {d.radius}"
                )
        self.reflect = np.array([d.mode != "constant" for d in discs], dtype=bool)
        self.walk = np.array([d.mode == "random_walk" for d in discs], dtype=bool)
        self._walkers = [int(k) for k in np.flatnonzero(self.walk)]
        self.sigma = np.array([d.turn_sigma for d in discs], dtype=np.float64)
        self.rngs = [
            np.random.default_rng(d.seed if d.seed is not None else [int(seed), k])
            for k, d in enumerate(discs)
        ]

    def __len__(self) -> int:
        return len(self.r)

    def step(self, dt: float) -> None:
        """Advance by ``dt`` seconds (in place)."""
        if len(self) == 0:
            return
        for k in self._walkers:  # scalar math: a handful of discs, every control step
            ux, uy = float(self.u[k, 0]), float(self.u[k, 1])
            speed = math.hypot(ux, uy)
            heading = math.atan2(uy, ux)
            heading += float(self.sigma[k]) * math.sqrt(dt) * self.rngs[k].standard_normal()
            self.u[k, 0] = speed * math.cos(heading)
            self.u[k, 1] = speed * math.sin(heading)
        c = self.c + self.u * dt
        for _ in range(4):  # a fast disc may cross a narrow box more than once
            low = self.reflect[:, None] & (c < self.lo)
            high = self.reflect[:, None] & (c > self.hi)
            if not (low.any() or high.any()):
                break
            c = np.where(low, 2 * self.lo - c, c)
            c = np.where(high, 2 * self.hi - c, c)
            self.u = np.where(low | high, -self.u, self.u)
        self.c = np.where(self.reflect[:, None], np.minimum(np.maximum(c, self.lo), self.hi), c)

    def predict(self, tau) -> np.ndarray:
        """Constant-velocity prediction of the centres at times ``tau`` (T,) ahead
        → (T, M, 2)."""
        tau = np.asarray(tau, dtype=np.float64)
        return self.c[None] + tau[:, None, None] * self.u[None]
