"""Moving obstacles in arm scenes: primitives with a motion, their pose at a
time and a conservative swept volume over a horizon.

An obstacle is a rigid primitive (:class:`MovingObstacle`: a sphere, a box or
a capsule) of fixed orientation whose reference point follows a *motion*:

- :class:`ConstantVelocity` — ``p(t) = start + velocity · t``;
- :class:`Waypoints` — piecewise linear through ``(times[k], points[k])``,
  held before the first and after the last (an obstacle that stops in the
  way, a box moved into the path and left there);
- :class:`RandomWalk` — a seeded piecewise-linear walk at constant speed,
  a new random heading every ``step`` seconds, reflected inside ``bounds``.

``appear`` / ``disappear`` (s) make an obstacle exist only on
``[appear, disappear)``; before it appears the executor does not know it.

Prediction and swept volumes
----------------------------
:meth:`MovingObstacle.sweep` returns core primitives whose union contains
every point the obstacle occupies over ``[ta, tb]``, as predicted at time
``t_obs``, so the exact clearance to the sweep lower-bounds the clearance to
the obstacle at every instant of the interval:

- scripted motions (constant velocity, waypoints) are known to the
  predictor: for each linear piece of the motion inside the interval the
  primitive swept along it — a sphere gives a capsule (exact), a box the
  convex hull of its 16 corners (exact: a translated convex set), a capsule
  moving along its axis a longer capsule (exact), otherwise the hull of its
  end points ⊕ a polytope circumscribing its radius (conservative);
- a random walk is not predictable: its sweep is the *reachable set*, the
  primitive inflated by ``speed × (tb − t_obs)`` around its position at
  ``t_obs`` (conservative for any motion within that speed).

Worlds
------
The static scene's :class:`~hevc_otpa.World` is built once; the moving
primitives go in a small ``CoreWorld`` of their own (rebuilt each time they
move: a handful of primitives, tens of microseconds), and a clearance is the
minimum of the two — exact, since the distance to a union is the minimum of
the distances. :func:`combined_world` puts the static scene and the sweeps in
one :class:`~hevc_otpa.World` for the planner (the core has no incremental
insertion; rebuilding the static primitives is cheap for primitive scenes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import _core
from ..errors import InvalidInputError

__all__ = [
    "ConstantVelocity",
    "MovingObstacle",
    "ObstacleSet",
    "RandomWalk",
    "Waypoints",
    "combined_world",
]

SHAPES = ("sphere", "box", "capsule")


def _vec3(value: Any, name: str) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidInputError(f"{name} must be 3 numbers, got {value!r}") from None
    if a.shape != (3,):
        raise InvalidInputError(f"{name} must have shape (3,), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InvalidInputError(f"{name} must be finite, got {a.tolist()}")
    return a


def _positive(value: Any, name: str, allow_zero: bool = False) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InvalidInputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(x) or x < 0 or (x == 0 and not allow_zero):
        raise InvalidInputError(f"{name} must be finite and {'>=' if allow_zero else '>'} 0")
    return x


# --------------------------------------------------------------------- motions
@dataclass(frozen=True)
class ConstantVelocity:
    """``p(t) = start + velocity · t`` (m, m/s)."""

    start: Any
    velocity: Any = (0.0, 0.0, 0.0)

    def __post_init__(self):
        object.__setattr__(self, "start", _vec3(self.start, "ConstantVelocity.start"))
        object.__setattr__(self, "velocity", _vec3(self.velocity, "ConstantVelocity.velocity"))

    predictable = True

    @property
    def max_speed(self) -> float:
        return float(np.linalg.norm(self.velocity))

    def position(self, t: float) -> np.ndarray:
        return self.start + self.velocity * float(t)

    def positions(self, t: np.ndarray) -> np.ndarray:
        return self.start + np.asarray(t, dtype=np.float64)[:, None] * self.velocity

    def knots(self, ta: float, tb: float) -> np.ndarray:
        """Positions at ``ta``, at the motion's breakpoints inside, and at ``tb``."""
        return np.array([self.position(ta), self.position(tb)])


@dataclass(frozen=True)
class Waypoints:
    """Piecewise-linear motion through ``points[k]`` at ``times[k]`` (s,
    increasing), held at the first point before ``times[0]`` and at the last
    after ``times[-1]``."""

    times: Any
    points: Any

    def __post_init__(self):
        t = np.asarray(self.times, dtype=np.float64)
        p = np.asarray(self.points, dtype=np.float64)
        if t.ndim != 1 or t.size < 1 or p.shape != (t.size, 3):
            raise InvalidInputError(
                f"Waypoints: times (K,) and points (K, 3), got {t.shape} and {p.shape}"
            )
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(p))):
            raise InvalidInputError("Waypoints: times and points must be finite")
        if np.any(np.diff(t) <= 0):
            raise InvalidInputError("Waypoints: times must be strictly increasing")
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "points", p)

    predictable = True

    @property
    def max_speed(self) -> float:
        if self.times.size < 2:
            return 0.0
        v = np.linalg.norm(np.diff(self.points, axis=0), axis=1) / np.diff(self.times)
        return float(v.max())

    def positions(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=np.float64)
        return np.stack([np.interp(t, self.times, self.points[:, i]) for i in range(3)], axis=-1)

    def position(self, t: float) -> np.ndarray:
        return self.positions(np.array([float(t)]))[0]

    def knots(self, ta: float, tb: float) -> np.ndarray:
        inner = self.times[(self.times > ta) & (self.times < tb)]
        return self.positions(np.r_[ta, inner, tb])


@dataclass(frozen=True)
class RandomWalk:
    """A seeded random walk at constant ``speed`` (m/s): a uniformly random
    heading every ``step`` s, reflected to stay inside ``bounds`` (lower,
    upper corners, m; default: ±1 m around the start). Not predictable: the
    executor only knows its speed bound (see the module docs)."""

    start: Any
    speed: float
    seed: int = 0
    step: float = 0.1
    bounds: Any = None
    duration: float = 60.0
    _knots: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        start = _vec3(self.start, "RandomWalk.start")
        object.__setattr__(self, "start", start)
        speed = _positive(self.speed, "RandomWalk.speed", allow_zero=True)
        step = _positive(self.step, "RandomWalk.step")
        duration = _positive(self.duration, "RandomWalk.duration")
        object.__setattr__(self, "speed", speed)
        object.__setattr__(self, "step", step)
        object.__setattr__(self, "duration", duration)
        if self.bounds is None:
            lo, hi = start - 1.0, start + 1.0
        else:
            lo, hi = (_vec3(b, "RandomWalk.bounds") for b in self.bounds)
            if np.any(hi <= lo) or np.any(start < lo) or np.any(start > hi):
                raise InvalidInputError("RandomWalk.bounds must hold the start, lower < upper")
        object.__setattr__(self, "bounds", (lo, hi))
        rng = np.random.default_rng(self.seed)
        n = int(math.ceil(duration / step)) + 1
        pts = np.empty((n + 1, 3))
        pts[0] = start
        for k in range(n):
            d = rng.normal(size=3)
            d /= max(np.linalg.norm(d), 1e-12)
            p = pts[k] + speed * step * d
            # reflect inside the box (a reflected step is no longer than the step)
            p = np.where(p < lo, 2 * lo - p, p)
            p = np.where(p > hi, 2 * hi - p, p)
            pts[k + 1] = np.clip(p, lo, hi)
        object.__setattr__(self, "_knots", pts)

    predictable = False

    @property
    def max_speed(self) -> float:
        return self.speed

    def positions(self, t: np.ndarray) -> np.ndarray:
        t = np.clip(np.asarray(t, dtype=np.float64), 0.0, None)
        tk = np.arange(len(self._knots)) * self.step
        return np.stack([np.interp(t, tk, self._knots[:, i]) for i in range(3)], axis=-1)

    def position(self, t: float) -> np.ndarray:
        return self.positions(np.array([float(t)]))[0]

    def knots(self, ta: float, tb: float) -> np.ndarray:
        tk = np.arange(len(self._knots)) * self.step
        inner = tk[(tk > ta) & (tk < tb)]
        return self.positions(np.r_[ta, inner, tb])


MOTIONS = (ConstantVelocity, Waypoints, RandomWalk)


# ----------------------------------------------------------------- geometry
def _rpy(rpy) -> np.ndarray:
    from ..scene import rpy_to_matrix

    return np.asarray(rpy_to_matrix(rpy), dtype=np.float64)


def _frame_z(axis: np.ndarray) -> np.ndarray:
    """A rotation whose z column is the unit ``axis``."""
    z = axis / np.linalg.norm(axis)
    a = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(a, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _pose(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = R
    m[:3, 3] = p
    return m


def _icosahedron() -> np.ndarray:
    """Unit-circumradius icosahedron vertices (12, 3)."""
    g = (1.0 + 5.0**0.5) / 2.0
    v = []
    for a in (-1.0, 1.0):
        for b in (-g, g):
            v += [(0.0, a, b), (a, b, 0.0), (b, 0.0, a)]
    v = np.array(v)
    return v / np.linalg.norm(v[0])


_ICO = _icosahedron()
#: inradius of the unit-circumradius icosahedron: scale by 1/_ICO_IN to circumscribe a ball
_ICO_IN = 0.7946544722917661


def _hull_mesh(points: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Convex hull (vertices, outward faces) of ``points``, None if flat."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = ConvexHull(points)
    except (QhullError, ValueError):
        return None
    v = points[hull.vertices]
    index = np.full(len(points), -1, dtype=np.int64)
    index[hull.vertices] = np.arange(len(hull.vertices))
    f = index[hull.simplices]
    c = v.mean(axis=0)
    a, b, d = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    n = np.cross(b - a, d - a)
    flip = np.einsum("ij,ij->i", n, a - c) < 0
    f[flip] = f[flip][:, ::-1]
    return np.ascontiguousarray(v), np.ascontiguousarray(f)


def _capsule(name: str, a: np.ndarray, b: np.ndarray, r: float) -> tuple:
    d = b - a
    L = float(np.linalg.norm(d))
    if L < 1e-12:
        return (name, "ball", [r], _pose(np.eye(3), a), None, None)
    return (name, "capsule", [r, 0.5 * L], _pose(_frame_z(d), 0.5 * (a + b)), None, None)


def _points_sweep(name: str, pts: np.ndarray, r: float) -> tuple:
    """A convex primitive holding the hull of ``pts`` ⊕ ball(r)."""
    c = pts.mean(axis=0)
    u, s, vt = np.linalg.svd(pts - c)
    if s.size == 0 or s[0] < 1e-12:  # one point
        return (name, "ball", [max(r, 1e-9)], _pose(np.eye(3), c), None, None)
    if s.size < 2 or s[1] < 1e-9 * max(1.0, s[0]):  # collinear: a capsule
        t = (pts - c) @ vt[0]
        return _capsule(name, c + t.min() * vt[0], c + t.max() * vt[0], max(r, 1e-9))
    if r > 0:
        pts = (pts[:, None, :] + (r / _ICO_IN) * _ICO[None, :, :]).reshape(-1, 3)
    mesh = _hull_mesh(pts)
    if mesh is None:  # flat and r == 0: thicken by a micrometre (conservative)
        pts = (pts[:, None, :] + (1e-6 / _ICO_IN) * _ICO[None, :, :]).reshape(-1, 3)
        mesh = _hull_mesh(pts)
    v, f = mesh
    return (name, "solid_mesh", [], np.eye(4), v, f)


@dataclass(frozen=True)
class MovingObstacle:
    """A rigid primitive with a motion (see the module docs).

    Parameters
    ----------
    shape : {"sphere", "box", "capsule"}
    size : float or sequence
        sphere: radius; box: (3,) full edge lengths; capsule: (radius, length)
        (length of the axis segment, along the local z), metres.
    motion : ConstantVelocity, Waypoints or RandomWalk
        The centre's motion, m.
    rpy : (3,)
        Fixed orientation (roll, pitch, yaw), rad.
    appear, disappear : float
        The obstacle exists on ``[appear, disappear)`` (s).
    name : str
    """

    shape: str
    size: Any
    motion: Any
    rpy: Any = (0.0, 0.0, 0.0)
    appear: float = 0.0
    disappear: float = math.inf
    name: str = "moving"

    def __post_init__(self):
        if self.shape not in SHAPES:
            raise InvalidInputError(f"shape must be one of {SHAPES}, got {self.shape!r}")
        if not isinstance(self.motion, MOTIONS):
            raise InvalidInputError(
                f"motion must be one of {[m.__name__ for m in MOTIONS]}, "
                f"got {type(self.motion).__name__}"
            )
        if self.shape == "sphere":
            size = (_positive(np.asarray(self.size).reshape(-1)[0], "sphere radius"),)
        elif self.shape == "box":
            size = tuple(_positive(x, "box size") for x in _vec3(self.size, "box size"))
        else:
            s = np.asarray(self.size, dtype=np.float64).reshape(-1)
            if s.shape != (2,):
                raise InvalidInputError(f"capsule size is (radius, length), got {self.size!r}")
            size = (_positive(s[0], "capsule radius"), _positive(s[1], "capsule length", True))
        object.__setattr__(self, "size", size)
        object.__setattr__(self, "rpy", tuple(_vec3(self.rpy, "rpy").tolist()))
        a = float(self.appear)
        d = float(self.disappear)
        if not (math.isfinite(a) and a >= 0) or math.isnan(d) or d <= a:
            raise InvalidInputError(f"need 0 <= appear < disappear, got {a}, {d}")
        object.__setattr__(self, "appear", a)
        object.__setattr__(self, "disappear", d)
        R = _rpy(self.rpy)
        if self.shape == "sphere":
            local, radius = np.zeros((1, 3)), size[0]
        elif self.shape == "box":
            h = 0.5 * np.array(size)
            sgn = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)])
            local, radius = sgn * h, 0.0
        else:
            local, radius = np.array([[0, 0, -0.5 * size[1]], [0, 0, 0.5 * size[1]]]), size[0]
        object.__setattr__(self, "_R", R)
        object.__setattr__(self, "_support", local @ R.T)
        object.__setattr__(self, "_radius", float(radius))

    # ------------------------------------------------------------ state
    def present(self, t: float) -> bool:
        return self.appear <= t < self.disappear

    def position(self, t: float) -> np.ndarray:
        return self.motion.position(t)

    def pose(self, t: float) -> np.ndarray:
        """(4, 4) pose at ``t`` (whether present or not)."""
        return _pose(self._R, self.position(t))

    @property
    def bounding_radius(self) -> float:
        """Radius (m) of a ball about the centre holding the primitive."""
        return float(np.linalg.norm(self._support, axis=1).max()) + self._radius

    def primitive(self, t: float, name: str | None = None) -> tuple:
        """The core obstacle tuple at ``t`` (exact pose)."""
        n = name or self.name
        p = self.position(t)
        if self.shape == "sphere":
            return (n, "ball", [self.size[0]], _pose(np.eye(3), p), None, None)
        if self.shape == "box":
            return (n, "box", [0.5 * s for s in self.size], _pose(self._R, p), None, None)
        return (n, "capsule", [self.size[0], 0.5 * self.size[1]], _pose(self._R, p), None, None)

    def scene_object(self, t: float) -> Any:
        """The ``ho.Sphere`` / ``ho.Box`` / ``ho.Capsule`` at ``t`` (for
        plots and independent references)."""
        from ..scene import Box, Capsule, Sphere

        c = tuple(self.position(t).tolist())
        if self.shape == "sphere":
            return Sphere(center=c, radius=self.size[0], name=self.name)
        if self.shape == "box":
            return Box(center=c, size=self.size, rpy=self.rpy, name=self.name)
        return Capsule(
            center=c, radius=self.size[0], length=self.size[1], rpy=self.rpy, name=self.name
        )

    # ------------------------------------------------------------ prediction
    def sweep(self, t_obs: float, ta: float, tb: float) -> list[tuple]:
        """Core primitives covering the obstacle over ``[ta, tb]`` as predicted
        at ``t_obs`` (``t_obs <= ta <= tb``); empty if it is not visible at
        ``t_obs`` or gone before ``ta``."""
        if not self.present(t_obs) or ta >= self.disappear:
            return []
        tb = min(tb, self.disappear)
        if not self.motion.predictable:
            p = self.motion.position(t_obs)
            grow = self.motion.max_speed * max(tb - t_obs, 0.0)
            return [_points_sweep(f"{self.name}~", p + self._support, self._radius + grow)]
        K = self.motion.knots(ta, tb)
        out = []
        for k in range(max(1, len(K) - 1)):
            a, b = K[k], K[min(k + 1, len(K) - 1)]
            name = f"{self.name}~{k}"
            if self.shape == "sphere":
                out.append(_capsule(name, a, b, self._radius))
            elif np.linalg.norm(b - a) < 1e-12:
                out.append(_fixed(self, a, name))
            else:
                pts = np.vstack([a + self._support, b + self._support])
                out.append(_points_sweep(name, pts, self._radius))
        return out


def _fixed(ob: MovingObstacle, p: np.ndarray, name: str) -> tuple:
    if ob.shape == "box":
        return (name, "box", [0.5 * s for s in ob.size], _pose(ob._R, p), None, None)
    if ob.shape == "capsule":
        return (name, "capsule", [ob.size[0], 0.5 * ob.size[1]], _pose(ob._R, p), None, None)
    return (name, "ball", [ob.size[0]], _pose(np.eye(3), p), None, None)


class ObstacleSet:
    """The moving obstacles of an episode and their small core worlds.

    ``env_at(t)`` / ``sweep_env(t_obs, ta, tb)`` are core check objects
    (``_core.CoreEnv``) for the robot against the true primitives at ``t`` /
    the predicted sweep; ``None`` when there is nothing to check.
    """

    def __init__(self, robot: Any, obstacles: Any = ()) -> None:
        obs = [] if obstacles is None else list(obstacles)
        for k, o in enumerate(obs):
            if not isinstance(o, MovingObstacle):
                raise InvalidInputError(
                    f"obstacles[{k}] must be a MovingObstacle, got {type(o).__name__}"
                )
        self.obstacles = tuple(obs)
        self._robot_core = robot.collision_core

    def __len__(self) -> int:
        return len(self.obstacles)

    def positions(self, t: float) -> np.ndarray:
        """(n, 3) centres at ``t``; NaN rows for obstacles not present."""
        out = np.full((len(self.obstacles), 3), np.nan)
        for k, o in enumerate(self.obstacles):
            if o.present(t):
                out[k] = o.position(t)
        return out

    def primitives(self, t: float) -> list[tuple]:
        return [
            o.primitive(t, f"{o.name}#{k}") for k, o in enumerate(self.obstacles) if o.present(t)
        ]

    def sweeps(self, t_obs: float, ta: float, tb: float) -> list[tuple]:
        out: list[tuple] = []
        for o in self.obstacles:
            out += o.sweep(t_obs, ta, tb)
        return out

    def _env(self, prims: list[tuple]) -> Any:
        if not prims:
            return None
        return _core.CoreEnv(self._robot_core, _core.CoreWorld(prims), [])

    def env_at(self, t: float) -> Any:
        return self._env(self.primitives(t))

    def sweep_env(self, t_obs: float, ta: float, tb: float) -> Any:
        return self._env(self.sweeps(t_obs, ta, tb))


def combined_world(scene: Any, extra: list[tuple]) -> Any:
    """One :class:`~hevc_otpa.World` with the static ``scene`` (a Scene, or
    None) and the core obstacle tuples ``extra`` (sweeps): what the planner
    certifies against."""
    from ..world import World, _scene_obstacles

    obs, objects = _scene_obstacles(scene) if scene is not None else ([], [])
    allowed = scene.allowed_contacts if scene is not None else ()
    names = [e[0] for e in extra]
    return World(
        _core.CoreWorld(list(obs) + list(extra)),
        objects=list(objects) + names,
        allowed_contacts=allowed,
        key="",
    )
