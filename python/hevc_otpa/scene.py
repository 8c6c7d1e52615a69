"""Obstacle scenes for the arm: boxes, spheres, cylinders and triangle meshes.

The world frame is the robot's base frame; units are metres and radians.

.. code-block:: python

    import hevc_otpa as ho

    scene = ho.Scene(
        boxes=[ho.Box(center=(0.5, 0.0, -0.02), size=(1.2, 0.8, 0.04))],
        spheres=[ho.Sphere(center=(0.5, 0.2, 0.3), radius=0.05)],
        cylinders=[ho.Cylinder(center=(0.6, -0.2, 0.15), radius=0.03, height=0.3)],
        meshes=[ho.Mesh(path="part.stl", pose=((0.4, 0.0, 0.1), (0.0, 0.0, 1.57)), scale=0.001)],
    )
    grid = scene.to_grid(resolution=0.01)   # conservative 3D ho.OccupancyGrid
    scene.save("scene.yaml"); ho.Scene.load("scene.yaml") == scene

Orientation ``rpy = (roll, pitch, yaw)`` follows URDF: ``R = Rz(yaw) Ry(pitch)
Rx(roll)`` (fixed axes x, y, z), and a local point ``l`` of a primitive is at
``center + R @ l``. A box's ``size`` is its full side lengths along its local
axes; a cylinder's axis is its local z, ``height`` its full length. A mesh's
``pose`` is a 4x4 homogeneous transform or a pair ``(xyz, rpy)``; a vertex
``v`` of the file is placed at ``R @ (scale * v) + xyz`` (``scale`` a number or
three per-axis factors). ``solid`` says whether the mesh's interior is
an obstacle too: ``None`` (default) fills the closed (watertight) connected
components, ``True`` requires every component closed, ``False`` keeps the
surface only.

Rasterisation (``Scene.to_grid``) is **conservative and tight**: a cell is
occupied iff its closed box, grown by 1e-6 cells, touches the geometry (exact
sphere–box, oriented box–box (separating axes), cylinder–box (an exact
slab-clipping test) and triangle–box (Akenine-Möller) tests, plus the cells
whose centres lie inside closed mesh components, by exact ray crossing counts:
nonzero winding for consistently oriented components, parity otherwise, so
overlapping shells stay solid). The work is done
by the Rust core (``rust/src/raster.rs``); a numpy implementation of the same
tests is the fallback when the extension lacks ``rasterize_scene``.

File format
-----------
``Scene.load`` / ``Scene.save`` read and write YAML (``.yaml``/``.yml``) or JSON
(``.json``) with this schema (version 1)::

    version: 1            # optional, default 1
    units: m              # optional; only "m"
    name: lab bench       # optional, free text (read, not kept by Scene)
    description: ...      # optional, free text (read, not kept by Scene)
    boxes:                # each: center, size, optional rpy (default 0) and name
      - {name: bench_top, center: [0.45, 0.0, -0.02], size: [1.5, 1.2, 0.04], rpy: [0, 0, 0]}
    spheres:              # each: center, radius, optional name
      - {center: [0.55, -0.07, 0.04], radius: 0.03}
    cylinders:            # each: center, radius, height, optional rpy and name
      - {center: [0.85, 0.0, 0.3], radius: 0.04, height: 0.6, rpy: [0, 0, 0]}
    meshes:               # each: path, optional pose, scale (default 1), solid, name
      - path: parts/fixture.stl          # relative to the scene file's folder
        pose: {xyz: [0.4, 0.0, 0.1], rpy: [0, 0, 1.57]}   # or 4 rows of 4 numbers
        scale: 0.001                     # or [sx, sy, sz]
        solid: null                      # null (auto), true or false

Every section is optional. Unknown keys are errors (they are usually typos);
bad values raise ``ValueError`` (``ho.InvalidInputError``) naming the file, the
entry and the field, e.g. ``scene.yaml: boxes[2] (wall): Box.size[1] must be
> 0, got -0.01``. Numbers such as ``1e-3`` are read as floats.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import re
from collections import OrderedDict
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import _core
from .errors import InvalidInputError
from .grid import OccupancyGrid

__all__ = [
    "Box",
    "Capsule",
    "Cylinder",
    "Mesh",
    "Scene",
    "Sphere",
    "matrix_to_rpy",
    "rasterize",
    "rpy_to_matrix",
]

SCHEMA_VERSION = 1
#: Cells are grown by this much (cell units) before each test (as in Rust).
EPS = 1e-6


# ----------------------------------------------------------------- helpers
def rpy_to_matrix(rpy) -> np.ndarray:
    """(roll, pitch, yaw) → 3x3 rotation ``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (URDF)."""
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def matrix_to_rpy(rot) -> tuple[float, float, float]:
    """3x3 rotation → (roll, pitch, yaw), the inverse of :func:`rpy_to_matrix`
    (pitch in [-π/2, π/2])."""
    m = np.asarray(rot, dtype=np.float64)
    pitch = math.asin(max(-1.0, min(1.0, -m[2, 0])))
    if abs(m[2, 0]) < 1.0 - 1e-12:
        roll = math.atan2(m[2, 1], m[2, 2])
        yaw = math.atan2(m[1, 0], m[0, 0])
    else:  # gimbal lock: put everything in yaw
        roll = 0.0
        yaw = math.atan2(-m[0, 1], m[1, 1])
    return (roll, pitch, yaw)


def _floats(value, n: int, where: str) -> tuple[float, ...]:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidInputError(f"{where} must be {n} numbers, got {value!r}") from None
    if arr.shape != (n,):
        raise InvalidInputError(f"{where} must be {n} numbers, got {value!r}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{where} must be finite, got {arr.tolist()}")
    return tuple(float(v) for v in arr)


def _positive(value, where: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InvalidInputError(f"{where} must be a number, got {value!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise InvalidInputError(f"{where} must be finite and > 0, got {v}")
    return v


def _positive3(value, where: str) -> tuple[float, float, float]:
    v = _floats(value, 3, where)
    for i, x in enumerate(v):
        if x <= 0:
            raise InvalidInputError(f"{where}[{i}] must be > 0, got {x}")
    return v  # type: ignore[return-value]


def _name(value, where: str) -> str | None:
    if value is not None and not isinstance(value, str):
        raise InvalidInputError(f"{where} must be a string or None, got {value!r}")
    return value


def _set(obj, name: str, value) -> None:
    object.__setattr__(obj, name, value)


# -------------------------------------------------------------- primitives
@dataclass(frozen=True)
class Box:
    """A solid box: ``center`` (m), full side lengths ``size`` (m) along its
    local axes, orientation ``rpy`` (rad)."""

    center: tuple[float, float, float]
    size: tuple[float, float, float]
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    name: str | None = None

    def __post_init__(self):
        _set(self, "center", _floats(self.center, 3, "Box.center"))
        _set(self, "size", _positive3(self.size, "Box.size"))
        _set(self, "rpy", _floats(self.rpy, 3, "Box.rpy"))
        _set(self, "name", _name(self.name, "Box.name"))

    @property
    def rotation(self) -> np.ndarray:
        """3x3 rotation; its columns are the local axes in world."""
        return rpy_to_matrix(self.rpy)

    @property
    def volume(self) -> float:
        return float(np.prod(self.size))

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        """Exact axis-aligned bounds (lo, hi)."""
        ext = np.abs(self.rotation) @ (0.5 * np.asarray(self.size))
        c = np.asarray(self.center)
        return c - ext, c + ext

    def distance(self, points) -> np.ndarray:
        """Exact distance from (N, 3) points to the solid box (0 inside)."""
        loc = (np.asarray(points, dtype=np.float64) - self.center) @ self.rotation
        return np.linalg.norm(np.maximum(np.abs(loc) - 0.5 * np.asarray(self.size), 0.0), axis=1)


@dataclass(frozen=True)
class Sphere:
    """A solid ball: ``center`` (m), ``radius`` (m)."""

    center: tuple[float, float, float]
    radius: float
    name: str | None = None

    def __post_init__(self):
        _set(self, "center", _floats(self.center, 3, "Sphere.center"))
        _set(self, "radius", _positive(self.radius, "Sphere.radius"))
        _set(self, "name", _name(self.name, "Sphere.name"))

    @property
    def volume(self) -> float:
        return 4.0 / 3.0 * math.pi * self.radius**3

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        c = np.asarray(self.center)
        return c - self.radius, c + self.radius

    def distance(self, points) -> np.ndarray:
        d = np.linalg.norm(np.asarray(points, dtype=np.float64) - self.center, axis=1)
        return np.maximum(d - self.radius, 0.0)


@dataclass(frozen=True)
class Cylinder:
    """A solid circular cylinder: ``center`` (m, mid-axis), ``radius``,
    ``height`` (full length, m) along its local z axis, orientation ``rpy``."""

    center: tuple[float, float, float]
    radius: float
    height: float
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    name: str | None = None

    def __post_init__(self):
        _set(self, "center", _floats(self.center, 3, "Cylinder.center"))
        _set(self, "radius", _positive(self.radius, "Cylinder.radius"))
        _set(self, "height", _positive(self.height, "Cylinder.height"))
        _set(self, "rpy", _floats(self.rpy, 3, "Cylinder.rpy"))
        _set(self, "name", _name(self.name, "Cylinder.name"))

    @property
    def rotation(self) -> np.ndarray:
        return rpy_to_matrix(self.rpy)

    @property
    def axis(self) -> np.ndarray:
        """Unit axis (the local z) in world."""
        return self.rotation[:, 2]

    @property
    def volume(self) -> float:
        return math.pi * self.radius**2 * self.height

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        a = self.axis
        ext = np.abs(a) * 0.5 * self.height + self.radius * np.sqrt(np.maximum(1.0 - a * a, 0.0))
        c = np.asarray(self.center)
        return c - ext, c + ext

    def distance(self, points) -> np.ndarray:
        loc = (np.asarray(points, dtype=np.float64) - self.center) @ self.rotation
        dr = np.maximum(np.hypot(loc[:, 0], loc[:, 1]) - self.radius, 0.0)
        dz = np.maximum(np.abs(loc[:, 2]) - 0.5 * self.height, 0.0)
        return np.hypot(dr, dz)


@dataclass(frozen=True)
class Capsule:
    """A solid capsule: the points within ``radius`` (m) of the segment of
    full ``length`` (m) along the local z axis through ``center``, oriented by ``rpy``."""

    center: tuple[float, float, float]
    radius: float
    length: float
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    name: str | None = None

    def __post_init__(self):
        _set(self, "center", _floats(self.center, 3, "Capsule.center"))
        _set(self, "radius", _positive(self.radius, "Capsule.radius"))
        length = float(self.length) if isinstance(self.length, (int, float)) else self.length
        if not (isinstance(length, float) and math.isfinite(length) and length >= 0):
            raise InvalidInputError(f"Capsule.length must be finite and >= 0, got {self.length!r}")
        _set(self, "length", length)
        _set(self, "rpy", _floats(self.rpy, 3, "Capsule.rpy"))
        _set(self, "name", _name(self.name, "Capsule.name"))

    @property
    def rotation(self) -> np.ndarray:
        return rpy_to_matrix(self.rpy)

    @property
    def axis(self) -> np.ndarray:
        """Unit axis (the local z) in world."""
        return self.rotation[:, 2]

    def ends(self) -> tuple[np.ndarray, np.ndarray]:
        """The two end points of the axis segment (m)."""
        c, h = np.asarray(self.center), 0.5 * self.length * self.axis
        return c - h, c + h

    @property
    def volume(self) -> float:
        return math.pi * self.radius**2 * (self.length + 4.0 * self.radius / 3.0)

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        a, b = self.ends()
        return np.minimum(a, b) - self.radius, np.maximum(a, b) + self.radius

    def distance(self, points) -> np.ndarray:
        p = np.asarray(points, dtype=np.float64)
        a, b = self.ends()
        ab = b - a
        t = np.clip((p - a) @ ab / max(float(ab @ ab), 1e-300), 0.0, 1.0)
        d = np.linalg.norm(p - (a + t[:, None] * ab), axis=1)
        return np.maximum(d - self.radius, 0.0)


def _read_mesh(path: str):
    """(sha256 of the file's bytes, vertices (V, 3), faces (F, 3), closed (F,))."""
    try:
        data = Path(path).read_bytes()
    except OSError as e:
        raise InvalidInputError(f"Mesh.path: cannot read {path}: {e}") from None
    sha = hashlib.sha256(data).hexdigest()
    hit = _MESHES.get(sha)
    if hit is None:
        hit = _parse_mesh(data, Path(path).suffix.lower().lstrip(".") or "stl", path)
        _MESHES[sha] = hit
        while len(_MESHES) > 32:
            _MESHES.popitem(last=False)
    return (sha, *hit)


_MESHES: OrderedDict[str, tuple] = OrderedDict()


def _parse_mesh(data: bytes, file_type: str, path: str):
    """(vertices (V, 3) float64, faces (F, 3) int64, closed (F,) bool) of mesh
    bytes; ``closed[f]``: face f's connected component is a closed surface."""
    import io

    import trimesh

    try:
        m = trimesh.load(io.BytesIO(data), file_type=file_type, force="mesh")
    except Exception as e:  # trimesh raises many types
        raise InvalidInputError(f"Mesh.path: cannot read {path}: {e}") from None
    if not isinstance(m, trimesh.Trimesh) or len(m.faces) == 0:
        raise InvalidInputError(f"Mesh.path: no triangles in {path}")
    v = np.ascontiguousarray(m.vertices, dtype=np.float64)
    f = np.ascontiguousarray(m.faces, dtype=np.int64)
    label, closed, _ = _mesh_components(len(v), f)
    mask = closed[label]
    for a in (v, f, mask):
        a.flags.writeable = False
    return v, f, mask


def _mesh_components(nv: int, faces: np.ndarray):
    """Connected components of the faces (through shared vertices): the
    component index of each face, and per component whether it is closed
    (every edge used by an even number of faces) and consistently oriented
    (every edge used as often in each direction), as in raster.rs."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    graph = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(nv, nv))
    _, vlabel = connected_components(graph, directed=False)
    comps, flabel = np.unique(vlabel[faces[:, 0]], return_inverse=True)
    und = np.sort(e, axis=1)
    keep = und[:, 0] != und[:, 1]
    sign = np.where(e[:, 0] < e[:, 1], 1, -1)[keep]
    key, inv, count = np.unique(und[keep], axis=0, return_inverse=True, return_counts=True)
    net = np.zeros(len(key), dtype=np.int64)
    np.add.at(net, inv.ravel(), sign)
    elabel = np.searchsorted(comps, vlabel[key[:, 0]])
    closed = np.ones(len(comps), dtype=bool)
    closed[elabel[count % 2 == 1]] = False
    oriented = np.ones(len(comps), dtype=bool)
    oriented[elabel[net != 0]] = False
    return flabel.ravel(), closed, oriented


def _pose(value) -> tuple:
    """Normalise a pose to ``((x, y, z), (r, p, y))`` or a 4x4 tuple of rows."""
    if value is None:
        return ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    if isinstance(value, Mapping):
        unknown = set(value) - {"xyz", "rpy"}
        if unknown:
            raise InvalidInputError(
                f"Mesh.pose: unknown key(s) {sorted(unknown)} (expected xyz, rpy)"
            )
        return (
            _floats(value.get("xyz", (0, 0, 0)), 3, "Mesh.pose.xyz"),
            _floats(value.get("rpy", (0, 0, 0)), 3, "Mesh.pose.rpy"),
        )
    if isinstance(value, (list, tuple)) and len(value) == 2:
        return (_floats(value[0], 3, "Mesh.pose xyz"), _floats(value[1], 3, "Mesh.pose rpy"))
    try:
        m = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        m = None
    if m is not None and m.shape == (2, 3):
        return (_floats(m[0], 3, "Mesh.pose xyz"), _floats(m[1], 3, "Mesh.pose rpy"))
    if m is None or m.shape != (4, 4):
        raise InvalidInputError(f"Mesh.pose must be a 4x4 transform or (xyz, rpy), got {value!r}")
    if not np.all(np.isfinite(m)):
        raise InvalidInputError("Mesh.pose must be finite")
    if not np.allclose(m[3], [0, 0, 0, 1], atol=1e-9):
        raise InvalidInputError(f"Mesh.pose: last row must be [0, 0, 0, 1], got {m[3].tolist()}")
    rot = m[:3, :3]
    if not np.allclose(rot.T @ rot, np.eye(3), atol=1e-6) or np.linalg.det(rot) <= 0:
        raise InvalidInputError(
            "Mesh.pose: the 3x3 block must be a rotation (orthonormal, det +1); "
            "put scaling in Mesh.scale"
        )
    return tuple(tuple(float(x) for x in row) for row in m)


@dataclass(frozen=True)
class Mesh:
    """A triangle mesh from any file ``trimesh`` reads (STL, OBJ, PLY, GLB, ...).

    ``pose``: 4x4 transform or ``(xyz, rpy)`` (also ``{"xyz": ..., "rpy": ...}``);
    ``scale``: a positive number or three; ``solid``: ``None`` = fill the
    interior iff the mesh is closed, ``True`` = require a closed mesh, ``False``
    = surface only. The path is stored absolute; the file is read (and cached)
    on construction.
    """

    path: str
    pose: tuple = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    scale: float | tuple[float, float, float] = 1.0
    solid: bool | None = None
    name: str | None = None
    #: SHA-256 of the file's bytes when the mesh was built (part of equality).
    sha256: str = field(default="", init=False, repr=False)

    def __post_init__(self):
        if not isinstance(self.path, (str, os.PathLike)):
            raise InvalidInputError(f"Mesh.path must be a path, got {self.path!r}")
        p = Path(self.path).expanduser()
        if not p.is_file():
            raise InvalidInputError(f"Mesh.path: file not found: {p}")
        _set(self, "path", str(p.resolve()))
        _set(self, "pose", _pose(self.pose))
        if np.ndim(self.scale) == 0:
            _set(self, "scale", _positive(self.scale, "Mesh.scale"))
        else:
            _set(self, "scale", _positive3(self.scale, "Mesh.scale"))
        if self.solid not in (None, True, False):
            raise InvalidInputError(f"Mesh.solid must be None, True or False, got {self.solid!r}")
        _set(self, "name", _name(self.name, "Mesh.name"))
        # own a snapshot of the file: rewriting it later changes nothing here
        sha, v, f, closed = _read_mesh(self.path)
        _set(self, "sha256", sha)
        _set(self, "_data", (v, f, closed))
        if self.solid is True and not self.closed:
            raise InvalidInputError(
                f"Mesh.solid is True but {self.path} is not a closed (watertight) mesh"
            )

    def _raw(self):
        return self._data  # type: ignore[attr-defined]

    @classmethod
    def from_arrays(
        cls, vertices: Any, triangles: Any, *, pose: Any = None, name: str | None = None
    ) -> Mesh:
        """A mesh from (V, 3) vertices (m) and (F, 3) triangles: written once
        as a binary STL into the cache folder (named by its content), so the
        scene can still be saved and reloaded."""
        import trimesh

        from .collision import cache_dir

        V = np.asarray(vertices, dtype=np.float64)
        F = np.asarray(triangles, dtype=np.int64)
        if V.ndim != 2 or V.shape[1] != 3 or F.ndim != 2 or F.shape[1] != 3 or len(F) == 0:
            raise InvalidInputError(
                "Mesh.from_arrays: vertices (V, 3) and triangles (F, 3) expected"
            )
        if not np.all(np.isfinite(V)) or F.min() < 0 or F.max() >= len(V):
            raise InvalidInputError("Mesh.from_arrays: non-finite vertices or bad triangle indices")
        data = trimesh.Trimesh(V, F, process=False).export(file_type="stl")
        folder = (cache_dir() or Path.cwd() / ".hevc_otpa_cache") / "meshes"
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"{hashlib.sha256(data).hexdigest()[:24]}.stl"
        if not path.exists():
            tmp = path.with_suffix(f".tmp{os.getpid()}")
            tmp.write_bytes(data)
            os.replace(tmp, path)
        return cls(path=str(path), pose=np.eye(4) if pose is None else pose, name=name)

    @property
    def transform(self) -> np.ndarray:
        """4x4 homogeneous pose (without the scale)."""
        if len(self.pose) == 2:
            t = np.eye(4)
            t[:3, :3] = rpy_to_matrix(self.pose[1])
            t[:3, 3] = self.pose[0]
            return t
        return np.array(self.pose, dtype=np.float64)

    @property
    def closed(self) -> bool:
        """Whether every connected component is a closed surface."""
        return bool(self._raw()[2].all())

    def fill_mask(self) -> np.ndarray:
        """(F,) bool: the faces whose enclosed volume is an obstacle — those of
        the closed components when ``solid`` is None, all (True) or none (False)."""
        mask = self._raw()[2]
        if self.solid is None:
            return mask
        return np.full(len(mask), bool(self.solid))

    @property
    def is_solid(self) -> bool:
        """Whether any interior is filled (see :meth:`fill_mask`)."""
        return bool(self.fill_mask().any())

    def triangles(self) -> tuple[np.ndarray, np.ndarray]:
        """World vertices (V, 3) and faces (F, 3) int64."""
        v, f, _ = self._raw()
        t = self.transform
        return np.ascontiguousarray((v * np.asarray(self.scale)) @ t[:3, :3].T + t[:3, 3]), f

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        v, _ = self.triangles()
        return v.min(axis=0), v.max(axis=0)

    def distance(self, points) -> np.ndarray:
        """Exact distance from (N, 3) points to the mesh surface, 0 inside its
        filled part (generalised winding number > 1/2, which assumes consistently
        oriented components); brute force over the triangles, for diagnostics."""
        v, f = self.triangles()
        tri = v[f]
        solid = tri[self.fill_mask()]
        p = np.asarray(points, dtype=np.float64)
        out = np.empty(len(p))
        step = max(1, 200_000 // max(1, len(tri)))
        for s in range(0, len(p), step):
            q = p[s : s + step]
            d = _point_triangle_distance(q, tri)
            if len(solid):
                d[_winding_number(q, solid) > 0.5] = 0.0
            out[s : s + step] = d
        return out


_PRIMITIVES = {
    "boxes": Box,
    "spheres": Sphere,
    "cylinders": Cylinder,
    "capsules": Capsule,
    "meshes": Mesh,
}


# ------------------------------------------------------------------- scene
@dataclass(frozen=True)
class Scene:
    """Obstacles in the robot's base frame (metres). Lists are stored as tuples;
    entries may be given as the dataclasses or as dicts of their fields."""

    boxes: tuple[Box, ...] = field(default=())
    spheres: tuple[Sphere, ...] = field(default=())
    cylinders: tuple[Cylinder, ...] = field(default=())
    meshes: tuple[Mesh, ...] = field(default=())
    capsules: tuple[Capsule, ...] = field(default=())
    #: ``(robot link, object name)`` contacts never reported (a base on its
    #: mounting plate), as in MoveIt's allowed collision matrix.
    allowed_contacts: tuple[tuple[str, str], ...] = field(default=())

    def __post_init__(self):
        for key, cls in _PRIMITIVES.items():
            items = getattr(self, key)
            if items is None:
                items = ()
            if isinstance(items, (cls, Mapping, str)) or not isinstance(items, Iterable):
                raise InvalidInputError(f"Scene.{key} must be a list of {cls.__name__}")
            out = []
            for n, it in enumerate(items):
                if isinstance(it, Mapping):
                    it = _from_entry(cls, it, f"{key}[{n}]", None)
                elif not isinstance(it, cls):
                    raise InvalidInputError(
                        f"Scene.{key}[{n}] must be a {cls.__name__}, got {type(it).__name__}"
                    )
                out.append(it)
            _set(self, key, tuple(out))
        pairs = []
        for n, pair in enumerate(self.allowed_contacts or ()):
            if (
                isinstance(pair, (str, bytes))
                or len(pair) != 2
                or not all(isinstance(x, str) and x for x in pair)
            ):
                raise InvalidInputError(
                    f"Scene.allowed_contacts[{n}] must be a (robot link, object name) pair, "
                    f"got {pair!r}"
                )
            pairs.append((pair[0], pair[1]))
        names = {o.name for o in self.objects() if o.name}
        for link, obj in pairs:
            if obj not in names:
                raise InvalidInputError(
                    f"Scene.allowed_contacts: ({link!r}, {obj!r}) names no object of the scene; "
                    f"named objects are {sorted(names)}"
                )
        _set(self, "allowed_contacts", tuple(sorted(set(pairs))))

    # ------------------------------------------------------------ basics
    def __len__(self) -> int:
        return len(self.objects())

    def objects(self) -> list:
        """All primitives, boxes first, then spheres, cylinders, capsules, meshes."""
        return [*self.boxes, *self.spheres, *self.cylinders, *self.capsules, *self.meshes]

    def content_key(self) -> str:
        """SHA-256 of every number of the scene and its meshes' bytes (what
        caches of grids and worlds are keyed on)."""
        key = self.__dict__.get("_content_key")
        if key is None:
            from .world import content_hash

            parts: list[Any] = [SCHEMA_VERSION, self.allowed_contacts]
            for o in self.objects():
                fields = [getattr(o, f) for f in _FIELDS[type(o)] if f != "path"]
                parts.append((type(o).__name__, fields, getattr(o, "sha256", None)))
            key = content_hash(*parts)
            _set(self, "_content_key", key)
        return key

    @classmethod
    def from_moveit(cls, data: Any) -> Scene:
        """A scene from a ``moveit_msgs/PlanningScene`` YAML file or dict
        (see :mod:`hevc_otpa.moveit`)."""
        from .moveit import scene_from_moveit

        return scene_from_moveit(data)

    def world(self):
        """The exact :class:`~hevc_otpa.world.World` of this scene (cached on
        :meth:`content_key`)."""
        from .world import World

        return World.from_scene(self)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned extent (lo (3,), hi (3,)) of all geometry, metres."""
        if len(self) == 0:
            raise InvalidInputError("the scene is empty: it has no bounds")
        boxes = [o.aabb() for o in self.objects()]
        return np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)

    # ------------------------------------------------------------ grids
    def to_grid(
        self, resolution: float, bounds=None, padding: float = 1.0, backend: str = "auto"
    ) -> OccupancyGrid:
        """A conservative 3D :class:`~hevc_otpa.OccupancyGrid` of the scene.

        Parameters
        ----------
        resolution : float
            Cell side, metres.
        bounds : ((xmin, ymin, zmin), (xmax, ymax, zmax)), optional
            The grid's box: its origin is the lower corner and it has
            ``ceil(extent / resolution)`` cells per axis. Default: the scene's
            extent grown by ``padding`` metres on every side, snapped outwards to
            multiples of ``resolution`` (so grids of one resolution align).
        padding : float
            Growth of the default bounds, metres (ignored with ``bounds``).
        backend : {"auto", "rust", "numpy"}
            "auto" uses the Rust core when it has ``rasterize_scene``.

        Every cell whose closed box touches an obstacle is occupied (cells are
        tested grown by 1e-6 cells, so rounding can only add cells); no cell
        farther than that from the geometry is.
        """
        shape, origin = self.grid_geometry(resolution, bounds, padding)
        occ = rasterize(self, shape, origin, float(resolution), backend=backend)
        return OccupancyGrid(occ, resolution=float(resolution), origin=origin)

    def grid_geometry(
        self, resolution: float, bounds=None, padding: float = 1.0
    ) -> tuple[tuple[int, int, int], tuple[float, float, float]]:
        """The ``(shape, origin)`` that :meth:`to_grid` uses (same arguments)."""
        try:
            s = float(resolution)
        except (TypeError, ValueError):
            raise InvalidInputError(f"resolution must be a number, got {resolution!r}") from None
        if not (math.isfinite(s) and s > 0):
            raise InvalidInputError(f"resolution must be finite and > 0, got {resolution}")
        if bounds is None:
            pad = float(padding)
            if not (math.isfinite(pad) and pad >= 0):
                raise InvalidInputError(f"padding must be finite and >= 0, got {padding}")
            lo, hi = self.bounds()
            # snap outwards to the lattice of multiples of s (1e-9-cell slack for rounding)
            lo = np.floor((lo - pad) / s + 1e-9) * s
            hi = np.ceil((hi + pad) / s - 1e-9) * s
        else:
            try:
                b = np.asarray(bounds, dtype=np.float64)
            except (TypeError, ValueError):
                b = None
            if b is None or b.shape != (2, 3) or not np.all(np.isfinite(b)):
                raise InvalidInputError(
                    f"bounds must be ((xmin, ymin, zmin), (xmax, ymax, zmax)), got {bounds!r}"
                )
            lo, hi = b
            if np.any(hi <= lo):
                raise InvalidInputError(
                    f"bounds must have max > min on every axis, got {b.tolist()}"
                )
        shape = tuple(
            int(max(1, math.ceil((b - a) / s - 1e-9))) for a, b in zip(lo, hi, strict=True)
        )
        n = math.prod(shape)
        if n > _core.MAX_CELLS:
            raise InvalidInputError(
                f"a grid of {shape} = {n} cells exceeds the limit of {_core.MAX_CELLS} cells; "
                "use a coarser resolution or tighter bounds"
            )
        return shape, tuple(float(v) for v in lo)  # type: ignore[return-value]

    def clearance(self, points) -> np.ndarray:
        """Exact distance (metres) from (N, 3) world points to the scene's
        geometry itself (0 inside a solid; ``inf`` for an empty scene)."""
        p = np.asarray(points, dtype=np.float64)
        if p.ndim == 1:
            p = p[None, :]
        if p.ndim != 2 or p.shape[1] != 3:
            raise InvalidInputError(f"points must have shape (N, 3), got {np.shape(points)}")
        if not np.all(np.isfinite(p)):
            raise InvalidInputError("points must be finite (found NaN or inf)")
        d = np.full(len(p), np.inf)
        for o in self.objects():
            d = np.minimum(d, o.distance(p))
        return d

    # ------------------------------------------------------------ files
    @classmethod
    def from_dict(cls, data: Mapping, base_dir=None) -> Scene:
        """Build from the file schema (see the module docstring); relative mesh
        paths are resolved against ``base_dir`` (default: the working directory)."""
        if not isinstance(data, Mapping):
            raise InvalidInputError(f"a scene must be a mapping, got {type(data).__name__}")
        allowed = {"version", "units", "name", "description", "allowed_contacts", *_PRIMITIVES}
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise InvalidInputError(
                f"unknown top-level key(s) {unknown} (expected {sorted(allowed)})"
            )
        version = data.get("version", SCHEMA_VERSION)
        if version != SCHEMA_VERSION:
            raise InvalidInputError(f"version must be {SCHEMA_VERSION}, got {version!r}")
        units = data.get("units", "m")
        if units not in ("m", "meter", "meters", "metre", "metres"):
            raise InvalidInputError(f"units must be 'm' (metres), got {units!r}")
        kw: dict[str, Any] = {}
        for key, kind in _PRIMITIVES.items():
            items = data.get(key) or []
            if not isinstance(items, list):
                raise InvalidInputError(f"{key} must be a list, got {type(items).__name__}")
            kw[key] = [_from_entry(kind, it, f"{key}[{n}]", base_dir) for n, it in enumerate(items)]
        contacts = data.get("allowed_contacts") or []
        if not isinstance(contacts, list):
            raise InvalidInputError(
                f"allowed_contacts must be a list of [link, object] pairs, got {contacts!r}"
            )
        kw["allowed_contacts"] = [tuple(c) if isinstance(c, list) else c for c in contacts]
        return cls(**kw)

    def to_dict(self, base_dir=None) -> dict[str, Any]:
        """The file schema as plain Python data; mesh paths relative to
        ``base_dir`` when given."""
        out: dict[str, Any] = {"version": SCHEMA_VERSION, "units": "m"}
        for key in _PRIMITIVES:
            items = getattr(self, key)
            if items:
                out[key] = [_to_entry(it, base_dir) for it in items]
        if self.allowed_contacts:
            out["allowed_contacts"] = [list(p) for p in self.allowed_contacts]
        return out

    @classmethod
    def load(cls, path) -> Scene:
        """Read a ``.yaml``/``.yml`` or ``.json`` scene file."""
        path = Path(path)
        kind = _file_kind(path)
        try:
            text = path.read_text()
        except OSError as e:
            raise InvalidInputError(f"cannot read scene file {path}: {e}") from None
        try:
            data = json.loads(text) if kind == "json" else _yaml_load(text)
        except ValueError as e:  # JSONDecodeError / YAMLError subclass ValueError here
            raise InvalidInputError(f"{path}: not valid {kind.upper()}: {e}") from None
        if data is None:
            data = {}
        try:
            return cls.from_dict(data, base_dir=path.parent)
        except InvalidInputError as e:
            raise InvalidInputError(f"{path}: {e}") from None

    def save(self, path) -> None:
        """Write a ``.yaml``/``.yml`` or ``.json`` scene file (mesh paths relative
        to its folder)."""
        import yaml

        path = Path(path)
        kind = _file_kind(path)
        data = self.to_dict(base_dir=path.parent)
        if kind == "json":
            path.write_text(json.dumps(data, indent=2) + "\n")
        else:
            body = yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)
            path.write_text("# hevc_otpa scene (schema: hevc_otpa/scene.py)\n" + body)

    # ------------------------------------------------------ visualisation
    def to_trimesh(self, sections: int = 32):
        """All geometry as one ``trimesh.Trimesh`` (spheres and cylinders
        tessellated; for display, not for rasterisation)."""
        import trimesh

        parts = []
        for b in self.boxes:
            t = np.eye(4)
            t[:3, :3], t[:3, 3] = b.rotation, b.center
            parts.append(trimesh.creation.box(extents=b.size, transform=t))
        for sp in self.spheres:
            m = trimesh.creation.icosphere(subdivisions=3, radius=sp.radius)
            parts.append(m.apply_translation(sp.center))
        for c in self.cylinders:
            t = np.eye(4)
            t[:3, :3], t[:3, 3] = c.rotation, c.center
            parts.append(
                trimesh.creation.cylinder(
                    radius=c.radius, height=c.height, sections=sections, transform=t
                )
            )
        for c in self.capsules:
            t = np.eye(4)
            t[:3, :3], t[:3, 3] = c.rotation, c.center
            cap = trimesh.creation.capsule(
                height=c.length, radius=c.radius, count=[sections, sections]
            )
            parts.append(cap.apply_transform(t))
        for m in self.meshes:
            v, f = m.triangles()
            parts.append(trimesh.Trimesh(v, f, process=False))
        return trimesh.util.concatenate(parts) if parts else trimesh.Trimesh()


# ------------------------------------------------------------ file details
_FIELDS = {
    Box: ("center", "size", "rpy", "name"),
    Sphere: ("center", "radius", "name"),
    Cylinder: ("center", "radius", "height", "rpy", "name"),
    Capsule: ("center", "radius", "length", "rpy", "name"),
    Mesh: ("path", "pose", "scale", "solid", "name"),
}


def _from_entry(cls, entry, where: str, base_dir):
    if not isinstance(entry, Mapping):
        raise InvalidInputError(f"{where}: must be a mapping of fields, got {entry!r}")
    label = f"{where} ({entry['name']})" if isinstance(entry.get("name"), str) else where
    fields = _FIELDS[cls]
    unknown = sorted(set(entry) - set(fields))
    if unknown:
        raise InvalidInputError(
            f"{label}: unknown field(s) {unknown} for {cls.__name__} (expected {list(fields)})"
        )
    required = [f.name for f in dataclasses.fields(cls) if f.default is dataclasses.MISSING]
    missing = [f for f in required if f not in entry]
    if missing:
        raise InvalidInputError(f"{label}: missing field(s) {missing} for {cls.__name__}")
    kw = dict(entry)
    if cls is Mesh and base_dir is not None and isinstance(kw["path"], str):
        p = Path(kw["path"]).expanduser()
        kw["path"] = str(p if p.is_absolute() else Path(base_dir) / p)
    try:
        return cls(**kw)
    except InvalidInputError as e:
        raise InvalidInputError(f"{label}: {e}") from None


def _to_entry(obj, base_dir) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for f in _FIELDS[type(obj)]:
        v = getattr(obj, f)
        if f == "name" and v is None:
            continue
        if f == "path" and base_dir is not None:
            try:
                v = os.path.relpath(v, Path(base_dir).resolve())
            except ValueError:  # another drive
                pass
        if f == "pose":
            v = {"xyz": list(v[0]), "rpy": list(v[1])} if len(v) == 2 else [list(row) for row in v]
        elif isinstance(v, tuple):
            v = list(v)
        out[f] = v
    return out


def _file_kind(path: Path) -> str:
    ext = path.suffix.lower()
    if ext in (".yaml", ".yml"):
        return "yaml"
    if ext == ".json":
        return "json"
    raise InvalidInputError(f"scene files must end in .yaml, .yml or .json, got {path.name!r}")


def _yaml_loader():
    import yaml

    class Loader(yaml.SafeLoader):
        """SafeLoader that also reads 1e-3 (no dot; a string in YAML 1.1) as a float."""

    Loader.add_implicit_resolver(
        "tag:yaml.org,2002:float",
        re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
        list("-+0123456789"),
    )
    return Loader


def _yaml_load(text: str):
    import yaml

    try:
        return yaml.load(text, Loader=_yaml_loader())  # noqa: S506 (a SafeLoader subclass)
    except yaml.YAMLError as e:
        raise ValueError(str(e)) from None


# ------------------------------------------------------------- rasterising
def _scene_arrays(scene: Scene):
    """The flat arrays of the Rust binding (rows as in ``raster.rs``)."""
    boxes = np.zeros((len(scene.boxes), 15))
    for n, b in enumerate(scene.boxes):
        boxes[n] = [*b.center, *b.size, *b.rotation.ravel()]
    balls = [[*s.center, s.radius] for s in scene.spheres]
    cyls = [[*c.center, *c.axis, c.radius, c.height] for c in scene.cylinders]
    for c in scene.capsules:  # the union of a cylinder and two end balls
        balls += [[*e, c.radius] for e in c.ends()]
        if c.length > 0:
            cyls.append([*c.center, *c.axis, c.radius, c.length])
    spheres = np.array(balls, dtype=np.float64).reshape(-1, 4)
    cyl = np.array(cyls, dtype=np.float64).reshape(-1, 8)
    meshes = []
    for m in scene.meshes:
        v, f = m.triangles()
        mask = m.fill_mask()
        parts = [(f, True)] if mask.all() else [(f, False)] if not mask.any() else []
        if not parts:  # some closed components: fill those only
            parts = [(f[~mask], False), (f[mask], True)]
        for faces, solid in parts:
            meshes.append((v, np.ascontiguousarray(faces, dtype=np.int64), solid))
    return boxes, spheres, cyl, meshes


def rasterize(scene: Scene, shape, origin, resolution: float, backend: str = "auto") -> np.ndarray:
    """The conservative (nx, ny, nz) bool occupancy of ``scene`` on the grid
    ``shape``/``origin``/``resolution`` (see :meth:`Scene.to_grid`)."""
    shape = tuple(int(n) for n in shape)
    origin = tuple(float(o) for o in origin)
    have_rust = hasattr(_core, "rasterize_scene")
    if backend not in ("auto", "rust", "numpy"):
        raise InvalidInputError(f"backend must be 'auto', 'rust' or 'numpy', got {backend!r}")
    if backend == "rust" and not have_rust:
        raise InvalidInputError(
            "backend='rust': this build of hevc_otpa._core lacks rasterize_scene"
        )
    arrays = _scene_arrays(scene)
    if backend == "rust" or (backend == "auto" and have_rust):
        return _core.rasterize_scene(  # type: ignore[attr-defined]
            list(shape), list(origin), float(resolution), *arrays
        )
    return _np_rasterize(shape, origin, float(resolution), *arrays)


# numpy fallback: the same tests as raster.rs, vectorised over candidate cells.
_MAX_CHUNK = 1 << 19
_OFFS = np.array([[(v >> d) & 1 for d in range(3)] for v in range(8)], dtype=np.float64)
_EDGES = np.array(
    [(0, 1), (2, 3), (4, 5), (6, 7), (0, 2), (1, 3), (4, 6), (5, 7), (0, 4), (1, 5), (2, 6), (3, 7)]
)
_PAIRS = np.array([(a, b) for a in range(32) for b in range(a, 32)])


def _cell_range(lo, hi, shape):
    a = np.maximum(np.ceil(np.asarray(lo) - 1.0 - EPS), 0)
    b = np.minimum(np.floor(np.asarray(hi) + EPS), np.asarray(shape) - 1)
    if not np.all(a <= b):
        return None
    return a.astype(np.int64), b.astype(np.int64)


def _cells(rng):
    """Yield (M, 3) int64 cell indices of the box range, in slabs of ≲ 2^19 cells."""
    (a, b) = rng
    per = int((b[1] - a[1] + 1) * (b[2] - a[2] + 1))
    step = max(1, _MAX_CHUNK // per)
    for i0 in range(int(a[0]), int(b[0]) + 1, step):
        i1 = min(int(b[0]), i0 + step - 1)
        g = np.mgrid[i0 : i1 + 1, a[1] : b[1] + 1, a[2] : b[2] + 1]
        yield g.reshape(3, -1).T


def _mark(occ, idx, hit):
    sel = idx[hit]
    occ[sel[:, 0], sel[:, 1], sel[:, 2]] = True


def _np_rasterize(shape, origin, s, boxes, spheres, cylinders, meshes) -> np.ndarray:
    occ = np.zeros(shape, dtype=bool)
    org = np.asarray(origin)
    eye = np.eye(3)
    for row in boxes:
        c = (row[:3] - org) / s
        h = 0.5 * row[3:6] / s
        u = row[6:].reshape(3, 3).T  # u[j] = local axis j
        axes = np.vstack([eye, u, np.cross(eye[:, None, :], u[None, :, :]).reshape(9, 3)])
        rad = np.abs(axes @ u.T) @ h + (0.5 + EPS) * np.abs(axes).sum(axis=1)
        ext = np.abs(u.T) @ h
        rng = _cell_range(c - ext, c + ext, shape)
        if rng is None:
            continue
        for idx in _cells(rng):
            t = (c - 0.5) - idx
            _mark(occ, idx, np.all(np.abs(t @ axes.T) <= rad, axis=1))
    for row in spheres:
        c, r = (row[:3] - org) / s, row[3] / s
        rng = _cell_range(c - r, c + r, shape)
        if rng is None:
            continue
        for idx in _cells(rng):
            g = np.maximum(np.maximum(idx - EPS - c, c - (idx + 1 + EPS)), 0.0)
            _mark(occ, idx, np.einsum("ij,ij->i", g, g) <= r * r)
    for row in cylinders:
        _np_cylinder(occ, (row[:3] - org) / s, row[3:6], row[6] / s, 0.5 * row[7] / s, shape)
    for v, f, solid in meshes:
        u = (np.asarray(v) - org) / s
        _np_triangles(occ, u[np.asarray(f)], shape)
        if solid:
            _np_fill(occ, u, np.asarray(f), shape)
    return occ


def _np_cylinder(occ, c, axis, r, h, shape):
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    t = np.array([1.0, 0, 0]) if abs(a[0]) < 0.6 else np.array([0, 1.0, 0])
    e1 = np.cross(a, t)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(a, e1)
    frame = np.stack([a, e1, e2], axis=1)  # world → (axial, x, y)
    ext = np.abs(a) * h + r * np.sqrt(np.maximum(1 - a * a, 0))
    rng = _cell_range(c - ext, c + ext, shape)
    if rng is None:
        return
    half_diag = math.sqrt(3) * (0.5 + EPS) + 1e-9
    for idx in _cells(rng):
        loc = (idx + 0.5 - c) @ frame
        dr = np.maximum(np.hypot(loc[:, 1], loc[:, 2]) - r, 0)
        dz = np.maximum(np.abs(loc[:, 0]) - h, 0)
        d2 = dr * dr + dz * dz
        hit = d2 == 0
        todo = np.flatnonzero(~hit & (d2 <= half_diag**2))
        for k in range(0, len(todo), 1024):
            sel = todo[k : k + 1024]
            hit[sel] = _np_cyl_exact(idx[sel], c, frame, r, h)
        _mark(occ, idx, hit)


def _np_cyl_exact(idx, c, frame, r, h):
    """The slab-clipping test of raster.rs on (M, 3) cells, with a different
    point–polygon distance: 0 ∈ hull iff the largest angular gap between the
    points is ≤ π; else the distance is the minimum over all point pairs'
    segments (each lies in the hull, and the hull's edges are among them)."""
    corners = idx[:, None, :] + _OFFS * (1 + 2 * EPS) - EPS - c  # (M, 8, 3)
    loc = corners @ frame
    sv, pv = loc[..., 0], loc[..., 1:]
    pts = [pv]
    valid = [np.abs(sv) <= h]
    su, sw = sv[:, _EDGES[:, 0]], sv[:, _EDGES[:, 1]]
    pu, pw = pv[:, _EDGES[:, 0]], pv[:, _EDGES[:, 1]]
    for t in (-h, h):
        cross = (su - t) * (sw - t) < 0
        lam = np.where(cross, (t - su) / np.where(cross, sw - su, 1.0), 0.0)
        pts.append(pu + lam[..., None] * (pw - pu))
        valid.append(cross)
    p = np.concatenate(pts, axis=1)  # (M, 32, 2)
    ok = np.concatenate(valid, axis=1)
    ang = np.where(ok, np.arctan2(p[..., 1], p[..., 0]), np.nan)
    ang = np.sort(ang, axis=1)  # NaN last
    nv = ok.sum(axis=1)
    gaps = np.diff(ang, axis=1)
    gaps = np.where(np.isnan(gaps), -np.inf, gaps).max(axis=1)
    last = ang[np.arange(len(ang)), np.maximum(nv - 1, 0)]
    wrap = ang[:, 0] + 2 * np.pi - last
    inside = (nv >= 3) & (np.maximum(gaps, wrap) <= np.pi)
    a, b = p[:, _PAIRS[:, 0]], p[:, _PAIRS[:, 1]]
    pair_ok = ok[:, _PAIRS[:, 0]] & ok[:, _PAIRS[:, 1]]
    d = b - a
    l2 = np.einsum("mpk,mpk->mp", d, d)
    lam = np.clip(-np.einsum("mpk,mpk->mp", a, d) / np.where(l2 > 0, l2, 1.0), 0, 1)
    x = a + lam[..., None] * d
    dist2 = np.where(pair_ok, np.einsum("mpk,mpk->mp", x, x), np.inf).min(axis=1)
    return (nv > 0) & (inside | (dist2 <= r * r))


def _expand(lo, hi):
    """All (item, cell) pairs of per-item inclusive index boxes lo..hi (n, d)."""
    dims = hi - lo + 1
    counts = np.prod(dims, axis=1)
    item = np.repeat(np.arange(len(lo)), counts)
    local = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    cells = np.empty((len(item), lo.shape[1]), dtype=np.int64)
    for d in range(lo.shape[1] - 1, -1, -1):
        n = dims[item, d]
        cells[:, d] = lo[item, d] + local % n
        local //= n
    return item, cells


def _chunks(counts):
    start, acc = 0, 0
    for n, c in enumerate(counts):
        acc += c
        if acc >= _MAX_CHUNK:
            yield start, n + 1
            start, acc = n + 1, 0
    if start < len(counts):
        yield start, len(counts)


def _np_triangles(occ, tri, shape):
    """Akenine-Möller triangle–box test on every (triangle, candidate cell) pair."""
    lo = np.maximum(np.ceil(tri.min(axis=1) - 1 - EPS), 0).astype(np.int64)
    hi = np.minimum(np.floor(tri.max(axis=1) + EPS), np.asarray(shape) - 1).astype(np.int64)
    keep = np.all(lo <= hi, axis=1)
    tri, lo, hi = tri[keep], lo[keep], hi[keep]
    if len(tri) == 0:
        return
    counts = np.prod(hi - lo + 1, axis=1)
    eye = np.eye(3)
    for a0, a1 in _chunks(counts):
        t = tri[a0:a1]
        f = np.stack([t[:, 1] - t[:, 0], t[:, 2] - t[:, 1], t[:, 0] - t[:, 2]], axis=1)
        axes = [np.cross(f[:, 0], f[:, 1])]
        axes += [np.cross(eye[i], f[:, j]) for i in range(3) for j in range(3)]
        item, cells = _expand(lo[a0:a1], hi[a0:a1])
        m = cells + 0.5
        hit = np.all(tri[a0:a1].min(axis=1)[item] <= cells + 1 + EPS, axis=1)
        hit &= np.all(tri[a0:a1].max(axis=1)[item] >= cells - EPS, axis=1)
        for ax in axes:
            p = np.einsum("tvk,tk->tv", t, ax)
            rb = (0.5 + EPS) * np.abs(ax).sum(axis=1)
            cpos = np.einsum("pk,pk->p", m, ax[item])
            hit &= (p.min(axis=1)[item] <= cpos + rb[item]) & (
                p.max(axis=1)[item] >= cpos - rb[item]
            )
        _mark(occ, cells, hit)


_QUANT = float(1 << 21)


def _orient_sign(ax, ay, bx, by, dx, dy):
    """Exact sign of ax*by - ay*bx for integer-valued float64 arrays (|.| < 2^53),
    with the raster.rs symbolic-perturbation tie-break; also the float value."""
    t1, t2 = ax * by, ay * bx
    e = t1 - t2
    unsure = np.abs(e) <= 1e-15 * (np.abs(t1) + np.abs(t2))
    sign = np.sign(e)
    for k in np.flatnonzero(unsure):  # rare: exact integers
        ex = int(ax[k]) * int(by[k]) - int(ay[k]) * int(bx[k])
        sign[k] = (ex > 0) - (ex < 0)
        e[k] = float(ex)
    tie = sign == 0
    e[tie] = 0.0
    sign[tie] = np.where(dy[tie] != 0, -np.sign(dy[tie]), np.sign(dx[tie]))
    return sign, e


def _np_fill(occ, u, faces, shape):
    """Fill the cells whose centres a closed mesh encloses (the raster.rs
    algorithm: per connected component, nonzero winding when consistently
    oriented, else parity, counted along +z from each cell centre)."""
    label, closed, oriented = _mesh_components(len(u), faces)
    if not closed.all():
        raise InvalidInputError("mesh is not closed: only closed meshes can be filled solid")
    q = np.rint(u[:, :2] * _QUANT)  # integer-valued floats
    for c in range(len(closed)):
        _np_fill_component(occ, u, q, faces[label == c], bool(oriented[c]), shape)


def _np_fill_component(occ, u, q, faces, oriented, shape):
    nz = shape[2]
    tq = q[faces]  # (F, 3, 2)
    za = u[faces][..., 2]
    lo = np.maximum(np.ceil(tq.min(axis=1) / _QUANT - 0.5), 0).astype(np.int64)
    hi = np.minimum(np.floor(tq.max(axis=1) / _QUANT - 0.5), np.asarray(shape[:2]) - 1)
    hi = hi.astype(np.int64)
    keep = np.all(lo <= hi, axis=1)
    tq, za, lo, hi = tq[keep], za[keep], lo[keep], hi[keep]
    if len(tq) == 0:
        return
    kb, ke = (int(np.clip(np.ceil(z - 0.5), 0, nz)) for z in (za.min(), za.max()))
    if kb >= ke:
        return
    c0, c1 = lo.min(axis=0), hi.max(axis=0)
    cross = np.zeros((c1[0] - c0[0] + 1, c1[1] - c0[1] + 1, ke - kb + 1), dtype=np.int64)
    counts = np.prod(hi - lo + 1, axis=1)
    for a0, a1 in _chunks(counts):
        item, col = _expand(lo[a0:a1], hi[a0:a1])
        t = tq[a0:a1][item]  # (P, 3, 2)
        p = (2 * col + 1) * (_QUANT / 2)
        signs, vals = [], []
        for i, j in ((1, 2), (2, 0), (0, 1)):  # E_k opposite vertex k
            a, b = t[:, i] - p, t[:, j] - p
            d = t[:, j] - t[:, i]
            sg, ev = _orient_sign(a[:, 0], a[:, 1], b[:, 0], b[:, 1], d[:, 0], d[:, 1])
            signs.append(sg)
            vals.append(ev)
        inside = (signs[0] == signs[1]) & (signs[1] == signs[2]) & (signs[0] != 0)
        tot = vals[0] + vals[1] + vals[2]
        inside &= tot != 0
        z_ = za[a0:a1][item]
        with np.errstate(invalid="ignore", divide="ignore"):
            z = (vals[0] * z_[:, 0] + vals[1] * z_[:, 1] + vals[2] * z_[:, 2]) / tot
        sel = np.flatnonzero(inside)
        kk = np.clip(np.ceil(z[sel] - 0.5), kb, ke).astype(np.int64) - kb
        w = signs[0][sel].astype(np.int64) if oriented else 1
        np.add.at(cross, (col[sel, 0] - c0[0], col[sel, 1] - c0[1], kk), w)
    # crossings above the centre of cell kb + k: those with index > k
    above = np.cumsum(cross[..., :0:-1], axis=2)[..., ::-1]
    filled = above != 0 if oriented else (above % 2).astype(bool)
    occ[c0[0] : c1[0] + 1, c0[1] : c1[1] + 1, kb:ke] |= filled


# ---------------------------------------------------------- mesh distances
def _point_triangle_distance(p: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """min over triangles of the exact point–triangle distance (Ericson 5.1.5),
    (N, 3) points x (T, 3, 3) triangles → (N,)."""
    a, b, c = tri[None, :, 0], tri[None, :, 1], tri[None, :, 2]
    x = p[:, None, :]
    ab, ac, ap = b - a, c - a, x - a

    def dot(u, v):
        return np.einsum("ntk,ntk->nt", *np.broadcast_arrays(u, v))

    d1, d2 = dot(ab, ap), dot(ac, ap)
    bp = x - b
    d3, d4 = dot(ab, bp), dot(ac, bp)
    cp = x - c
    d5, d6 = dot(ab, cp), dot(ac, cp)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    with np.errstate(invalid="ignore", divide="ignore"):
        denom = va + vb + vc
        v = vb / denom
        w = vc / denom
        q = a + v[..., None] * ab + w[..., None] * ac  # interior
        t_ab = d1 / (d1 - d3)
        t_ac = d2 / (d2 - d6)
        t_bc = (d4 - d3) / ((d4 - d3) + (d5 - d6))
    cases = [
        ((d1 <= 0) & (d2 <= 0), np.broadcast_to(a, q.shape)),
        ((d3 >= 0) & (d4 <= d3), np.broadcast_to(b, q.shape)),
        ((d6 >= 0) & (d5 <= d6), np.broadcast_to(c, q.shape)),
        ((vc <= 0) & (d1 >= 0) & (d3 <= 0), a + t_ab[..., None] * ab),
        ((vb <= 0) & (d2 >= 0) & (d6 <= 0), a + t_ac[..., None] * ac),
        ((va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0), b + t_bc[..., None] * (c - b)),
    ]
    done = np.zeros(q.shape[:2], dtype=bool)
    for cond, pt in cases:
        cond = cond & ~done
        q = np.where(cond[..., None], pt, q)
        done |= cond
    # degenerate triangles whose interior formula failed: fall back to the vertices
    bad = ~np.all(np.isfinite(q), axis=-1)
    if np.any(bad):
        q = np.where(bad[..., None], np.broadcast_to(a, q.shape), q)
    return np.sqrt(np.min(np.einsum("ntk,ntk->nt", x - q, x - q), axis=1))


def _winding_number(p: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Generalised winding number of (N, 3) points w.r.t. a closed mesh
    (Van Oosterom–Strackee solid angles); |w| ≈ 1 inside, 0 outside."""
    a = tri[None, :, 0] - p[:, None]
    b = tri[None, :, 1] - p[:, None]
    c = tri[None, :, 2] - p[:, None]
    la, lb, lc = (np.linalg.norm(v, axis=-1) for v in (a, b, c))
    num = np.einsum("ntk,ntk->nt", a, np.cross(b, c))
    den = (
        la * lb * lc
        + np.einsum("ntk,ntk->nt", a, b) * lc
        + np.einsum("ntk,ntk->nt", b, c) * la
        + np.einsum("ntk,ntk->nt", c, a) * lb
    )
    return np.abs(np.sum(2 * np.arctan2(num, den), axis=1) / (4 * np.pi))
