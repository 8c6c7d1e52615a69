"""The arm's world: obstacles with exact distances, held by the Rust core.

A :class:`World` is what the robot's collision checks, clearances and
certified segments run against. Build it from an :class:`~hevc_otpa.Scene`
(primitives and meshes: the exact geometry is the truth, never a grid) or
from an :class:`~hevc_otpa.OccupancyGrid` (a sensed world: the closed
occupied cells plus everything outside the grid). :func:`as_world` accepts
either, or a world, or ``None`` (an empty world).

Distances are exact (parry point projections and GJK on the shapes, the
run-length cell enumeration on grids) and signed: negative inside a solid
primitive or a closed mesh component, 0 inside a grid obstacle, never
positive inside anything. Mesh objects are split into connected
components; a closed component is a solid (its winding repaired when
inconsistent), an open one is a surface; ``Mesh(solid=False)`` keeps the
surface only.

A world is immutable and owns its data: it is built from a snapshot of the
scene's numbers and mesh contents, and cached on a hash of that content
(:attr:`World.key`), so rewriting a mesh file or mutating an array after the
fact can never change what the core checks against.

Allowed contacts (:attr:`World.allowed_contacts`) are ``(robot link,
obstacle name)`` pairs that are never reported — a base standing on its
mounting plate — as in MoveIt's allowed collision matrix. Nothing is
excluded silently: every other pair is checked, the fixed base included.
"""

from __future__ import annotations

import hashlib
import math
import weakref
from collections import OrderedDict
from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

import numpy as np

from . import _core
from .errors import InvalidInputError

if TYPE_CHECKING:  # pragma: no cover
    from .grid import OccupancyGrid
    from .scene import Scene

__all__ = ["World", "as_world"]

_SCENE_CACHE: OrderedDict[str, World] = OrderedDict()
_SCENE_CACHE_SIZE = 16
_GRID_CACHE: weakref.WeakKeyDictionary[Any, dict] = weakref.WeakKeyDictionary()


def _pose(rotation: np.ndarray, translation) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = rotation
    m[:3, 3] = translation
    return m


class World:
    """Obstacles with exact distances (see the module docs).

    Attributes
    ----------
    names : tuple of str
        Obstacle names in core order (scene objects without a name get
        ``"<kind>[<index>]"``; a mesh split into components gets ``"#k"``
        suffixes).
    objects : tuple of str
        For each obstacle, the scene object it came from (its name).
    allowed_contacts : frozenset of (str, str)
        ``(robot link, scene object name)`` pairs never reported.
    has_grid : bool
        Whether a grid is part of the world.
    key : str
        Content hash (numbers and mesh bytes) the caches use.
    """

    def __init__(
        self,
        core: Any,
        *,
        objects: Iterable[str] = (),
        allowed_contacts: Iterable[tuple[str, str]] = (),
        key: str = "",
    ) -> None:
        self._core = core
        self.names = tuple(core.names)
        self.objects = tuple(objects) or self.names
        if len(self.objects) != len(self.names):
            raise InvalidInputError("objects must name the scene object of every obstacle")
        pairs = frozenset((str(a), str(b)) for a, b in allowed_contacts)
        known = set(self.objects) | ({"grid"} if core.has_grid else set())
        for link, obj in pairs:
            if obj not in known:
                raise InvalidInputError(
                    f"allowed contact ({link!r}, {obj!r}): no object {obj!r} in the world; "
                    f"objects are {sorted(known)}"
                )
        self.allowed_contacts = pairs
        self.has_grid = bool(core.has_grid)
        self.key = key

    # ------------------------------------------------------------ builders
    @classmethod
    def empty(cls) -> World:
        """A world without obstacles (self-collision and limits only)."""
        return cls(_core.CoreWorld([]), key="empty")

    @classmethod
    def from_scene(cls, scene: Scene) -> World:
        """The exact world of ``scene`` (cached on its content key)."""
        key = scene.content_key()
        w = _SCENE_CACHE.get(key)
        if w is not None:
            _SCENE_CACHE.move_to_end(key)
            return w
        obstacles, objects = _scene_obstacles(scene)
        w = cls(
            _core.CoreWorld(obstacles),
            objects=objects,
            allowed_contacts=scene.allowed_contacts,
            key=key,
        )
        _SCENE_CACHE[key] = w
        while len(_SCENE_CACHE) > _SCENE_CACHE_SIZE:
            _SCENE_CACHE.popitem(last=False)
        return w

    @classmethod
    def from_grid(
        cls, grid: OccupancyGrid, allowed_contacts: Iterable[tuple[str, str]] = ()
    ) -> World:
        """The obstacle set of a 3D grid (cached per grid; grids are
        immutable). ``allowed_contacts``: ``(link, "grid")`` pairs that skip
        the grid for that link — e.g. a base standing on a sensed floor —
        declared explicitly, as MoveIt's ``<octomap>`` ACM entry."""
        if grid.ndim != 3:
            raise InvalidInputError(f"grid must be 3D for a robot arm, got {grid.ndim}D")
        pairs = tuple(sorted((str(a), str(b)) for a, b in allowed_contacts))
        cache = _GRID_CACHE.setdefault(grid, {})
        w = cache.get(pairs)
        if w is None:
            w = cls(
                _core.CoreWorld([], grid._core),
                allowed_contacts=pairs,
                key=f"grid:{id(grid)}:{pairs}",
            )
            cache[pairs] = w
        return w

    # ------------------------------------------------------------ queries
    def distance(self, points: Any, cap: float = math.inf) -> tuple[np.ndarray, np.ndarray]:
        """Signed exact distance (N,) from (N, 3) points (m), capped at ``cap``,
        and the nearest obstacle points (N, 3) (NaN beyond the cap)."""
        p = np.atleast_2d(np.asarray(points, dtype=np.float64))
        if p.ndim != 2 or p.shape[1] != 3:
            raise InvalidInputError(f"points must have shape (N, 3), got {np.shape(points)}")
        d, near, _ = self._core.distance(np.ascontiguousarray(p), float(cap))
        return d, near

    def allowed_indices(self, link_names: list[str]) -> list[tuple[int, int]]:
        """The allowed contacts as (link index, obstacle index) pairs for a
        robot with ``link_names``; unknown links raise ``ValueError``."""
        index = {n: i for i, n in enumerate(link_names)}
        out = []
        for link, obj in sorted(self.allowed_contacts):
            if link not in index:
                raise InvalidInputError(
                    f"allowed contact ({link!r}, {obj!r}): the robot has no link {link!r}; "
                    f"links are {link_names}"
                )
            if obj == "grid" and self.has_grid:
                out.append((index[link], -2))
            out += [(index[link], k) for k, o in enumerate(self.objects) if o == obj]
        return out

    def __repr__(self) -> str:
        g = ", grid" if self.has_grid else ""
        return f"World({len(self.names)} obstacles{g}, key={self.key[:12]!r})"


def as_world(obj: Any) -> World:
    """A :class:`World` from a ``Scene``, an ``OccupancyGrid``, a ``World`` or ``None``."""
    if obj is None:
        return _EMPTY()
    if isinstance(obj, World):
        return obj
    from .grid import OccupancyGrid
    from .scene import Scene

    if isinstance(obj, Scene):
        return World.from_scene(obj)
    if isinstance(obj, OccupancyGrid):
        return World.from_grid(obj)
    raise InvalidInputError(
        f"world must be a Scene, an OccupancyGrid, a World or None, got {type(obj).__name__}"
    )


_empty: list[World] = []


def _EMPTY() -> World:
    if not _empty:
        _empty.append(World.empty())
    return _empty[0]


def _components(v: np.ndarray, f: np.ndarray, solid: bool | None):
    """Mesh components as (kind, vertices, faces): closed ones as solids (winding
    made consistent), open ones (or all, with ``solid=False``) as surfaces."""
    from .scene import _mesh_components

    label, closed, oriented = _mesh_components(len(v), f)
    out = []
    for c in range(len(closed)):
        faces = f[label == c]
        used, inv = np.unique(faces, return_inverse=True)
        vc, fc = v[used], inv.reshape(-1, 3)
        if solid is False or not closed[c]:
            out.append(("surface", vc, fc))
            continue
        if not oriented[c]:
            fc = _orient(fc)
            if fc is None:  # not orientable (e.g. a Klein bottle): a surface
                out.append(("surface", vc, inv.reshape(-1, 3)))
                continue
        out.append(("solid_mesh", vc, fc))
    return out


def _orient(faces: np.ndarray) -> np.ndarray | None:
    """Faces of one closed component flipped to a consistent orientation
    (breadth-first over shared edges); None if that is impossible."""
    from collections import deque

    F = faces.copy()
    edges: dict[tuple[int, int], list[int]] = {}
    for i, t in enumerate(F):
        for k in range(3):
            a, b = int(t[k]), int(t[(k + 1) % 3])
            edges.setdefault((min(a, b), max(a, b)), []).append(i)
    done = np.zeros(len(F), dtype=bool)
    for seed in range(len(F)):
        if done[seed]:
            continue
        done[seed] = True
        todo = deque([seed])
        while todo:
            i = todo.popleft()
            for k in range(3):
                a, b = int(F[i][k]), int(F[i][(k + 1) % 3])
                for j in edges[(min(a, b), max(a, b))]:
                    if j == i:
                        continue
                    t = F[j]
                    # consistent neighbours use the shared edge as (b, a)
                    same = any(int(t[m]) == a and int(t[(m + 1) % 3]) == b for m in range(3))
                    if done[j]:
                        if same:
                            return None
                        continue
                    if same:
                        F[j] = t[::-1]
                    done[j] = True
                    todo.append(j)
    return F


def _scene_obstacles(scene: Scene) -> tuple[list[tuple], list[str]]:
    """CoreWorld obstacle tuples and the scene object name of each."""
    obs: list[tuple] = []
    objects: list[str] = []

    def add(name: str, obj: str, kind: str, params, pose, v=None, f=None) -> None:
        obs.append((name, kind, [float(x) for x in params], pose, v, f))
        objects.append(obj)

    for i, b in enumerate(scene.boxes):
        name = b.name or f"box[{i}]"
        add(name, name, "box", np.asarray(b.size) / 2.0, _pose(b.rotation, b.center))
    for i, s in enumerate(scene.spheres):
        name = s.name or f"sphere[{i}]"
        add(name, name, "ball", [s.radius], _pose(np.eye(3), s.center))
    for i, c in enumerate(scene.cylinders):
        name = c.name or f"cylinder[{i}]"
        add(name, name, "cylinder", [c.radius, c.height / 2.0], _pose(c.rotation, c.center))
    for i, c in enumerate(getattr(scene, "capsules", ())):
        name = c.name or f"capsule[{i}]"
        add(name, name, "capsule", [c.radius, c.length / 2.0], _pose(c.rotation, c.center))
    for i, m in enumerate(scene.meshes):
        name = m.name or f"mesh[{i}]"
        v, f = m.triangles()
        parts = _components(np.asarray(v, dtype=np.float64), np.asarray(f, dtype=np.int64), m.solid)
        for k, (kind, vc, fc) in enumerate(parts):
            label = name if len(parts) == 1 else f"{name}#{k}"
            add(
                label,
                name,
                kind,
                [],
                np.eye(4),
                np.ascontiguousarray(vc, dtype=np.float64),
                np.ascontiguousarray(fc, dtype=np.int64),
            )
    return obs, objects


def content_hash(*parts: Any) -> str:
    """SHA-256 of numbers, strings and arrays (arrays by dtype, shape and bytes)."""
    h = hashlib.sha256()
    for p in parts:
        if isinstance(p, np.ndarray):
            h.update(str((p.dtype.str, p.shape)).encode())
            h.update(np.ascontiguousarray(p).tobytes())
        else:
            h.update(repr(p).encode())
        h.update(b"\x00")
    return h.hexdigest()
