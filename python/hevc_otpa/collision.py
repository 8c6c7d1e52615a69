"""Sphere collision model of a robot arm: fitting, clearance, self-collision, certified motions.

Each link of a :class:`~hevc_otpa.robot.Robot` is covered by a few spheres
(1-8) fitted automatically to its collision geometry (the URDF collision
meshes and primitives in ``robot.collision_model``). All queries use those
spheres:

- ``clearance(q, grid)``: ``min_i D(c_i(q)) - r_i`` over the spheres of the
  moving links, with its exact gradient ``∇D(c_i)ᵀ J_i(q)``;
- ``self_clearance(q)``: ``min |c_a - c_b| - r_a - r_b`` over the sphere
  pairs of the link pairs that may collide (the collision pairs of
  ``robot.collision_model``, i.e. all pairs minus the SRDF
  ``<disable_collisions>``, minus links on the same or adjacent joints);
- ``certify_segment(q_a, q_b, grid, Δ)``: a motion check that is never a
  false "safe" (see below).

Conservativeness
----------------
The spheres of a link cover its collision geometry: every point of every
collision object of the link lies in the union of the link's spheres. Meshes
and boxes are used as triangles; spheres, cylinders, capsules, cones and
ellipsoids are replaced by circumscribed convex polyhedra that contain them.
A triangle lies inside a ball iff its three vertices do (the ball is convex),
so the fit checks each triangle against each sphere exactly; a triangle that
no single sphere contains is split in four, recursively, and a piece whose
edges are below ``FitOptions.leaf_edge`` makes the sphere that needs the
least growth grow until it holds the piece. When that is done every triangle
is covered exactly, with no sampling tolerance; a second pass re-checks it.
Interior grid points (spacing ``FitOptions.interior_spacing``) are covered as
well, so no obstacle cell bigger than that spacing can hide inside a link
without touching a sphere. The geometry lies inside the spheres, hence
``D(c_i) - r_i`` is a lower bound on the true link-obstacle distance, and a
negative sphere self-clearance is implied by any true mesh contact.

Certified motion check
----------------------
Along ``q(t) = q_a + t (q_b - q_a)``, ``t ∈ [0, 1]``, the centre of sphere i
moves with velocity ``Σ_j J_ij(q) Δq_j``, where the column ``J_ij`` has norm
``a_ij`` = the distance from the centre to joint j's axis (revolute) or 1
(prismatic). Two bounds hold for ``|t - s| <= τ``:

- global: ``a_ij <= ρ_ij``, where ``ρ_ij`` is the chain length from joint
  j's origin to the centre (sum of the joint-placement offsets of the joints
  between them, plus the local offset of the centre, plus the travel of any
  prismatic joint in between): ``|c_i(t) - c_i(s)| <= L_i τ`` with
  ``L_i = Σ_j ρ_ij |Δq_j|``;
- local: ``a_ij(t)`` is the distance to an axis that is fixed in joint j's
  child frame, in which the centre moves only through the joints k after j,
  so ``|a_ij(t) - a_ij(s)| <= Σ_{k>j} ρ_ik |Δq_k| |t - s|`` and
  ``|c_i(t) - c_i(s)| <= A_i τ + B_i τ²/2`` with ``A_i = Σ_j a_ij(s)|Δq_j|``
  (exact at the sample) and ``B_i = Σ_j |Δq_j| Σ_{k>j} ρ_ik |Δq_k|``.

``D`` is 1-Lipschitz, so a sample with margin ``m_i = D(c_i) - r_i - Δ >= 0``
certifies sphere i on ``|t - s| <= τ_i``, the largest τ whose displacement
bound is ``<= m_i``. An interval between two samples is certified when, for
every sphere, the two certified radii add up to its length; otherwise it is
subdivided. Self-collision pairs use the global bound of the joints that are
not common to both spheres (a common joint moves both rigidly). A sample with
a negative margin, or an interval that is still uncertified when shorter than
``min_step`` (``‖Δq‖∞``, rad or m), makes the check fail.

Distances
---------
Exact distances ``D`` come from the Rust core (``grid._core.clearance``),
whose cost grows with D (it enumerates the occupied columns within D). A
per-grid cache of the cell-centre EDT gives cheap bounds
``lb <= D <= ub`` (:class:`_GridBounds`); ``clearance`` uses them to skip the
spheres that cannot be the minimum, and the motion check uses ``lb`` (sound)
for spheres far from everything and exact, capped distances near obstacles.
The obstacle set is the grid's (occupied closed cells plus everything outside
the grid). The fixed base's spheres are left out of the obstacle clearance
unless ``include_static=True`` (a base bolted to a table would otherwise
always touch it); they take part in self-collision.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import weakref
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from .errors import InvalidInputError

__all__ = [
    "CACHE_ENV_VAR",
    "CollisionChecker",
    "FitOptions",
    "SegmentCertificate",
    "SphereModel",
    "cache_dir",
    "fit_link_spheres",
    "geometry_triangles",
    "fit_sphere_model",
    "load_spheres_yaml",
    "save_spheres_yaml",
]

#: Environment variable naming the cache folder of fitted sphere models
#: (set it to an empty string to disable the cache).
CACHE_ENV_VAR = "HEVC_OTPA_CACHE_DIR"

_FIT_VERSION = 1
_SQRT3 = math.sqrt(3.0)


# --------------------------------------------------------------------------
# Options, results
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class FitOptions:
    """Settings of the sphere fit.

    Attributes
    ----------
    max_spheres, min_spheres : int
        Bounds on the number of spheres per link.
    sphere_cost : float
        Metres. The count k is chosen per link to minimise
        ``union volume / surface area + sphere_cost · k``; the first term
        is, up to a constant, the mean thickness by which the spheres inflate
        the link, so an extra sphere must thin it by ``sphere_cost``.
    leaf_edge : float
        Triangles no single sphere contains are split down to this edge
        length (m) before a sphere grows to hold them; the growth is about
        this size.
    interior_spacing : float
        Spacing (m) of the interior grid points that must also be covered.
    fit_points : int
        Number of surface samples used to place the spheres.
    seed : int
        Seed of the random parts (subsampling, k-means++ starts).
    """

    max_spheres: int = 8
    min_spheres: int = 1
    sphere_cost: float = 0.002
    leaf_edge: float = 0.002
    interior_spacing: float = 0.01
    fit_points: int = 800
    seed: int = 0


@dataclass
class SphereModel:
    """Spheres attached to the links of a robot.

    Attributes
    ----------
    link_names : list of str
        The links (Pinocchio frame names, normally URDF links) that have spheres.
    link_frame_ids : (L,) int64
        Pinocchio frame index of each link.
    link : (S,) int64
        Index into ``link_names`` of each sphere.
    joint : (S,) int64
        Pinocchio joint the sphere moves with (0: the fixed base).
    centres_joint : (S, 3) float64
        Centres in the parent-joint frame, metres.
    centres_local : (S, 3) float64
        Centres in the link frame, metres.
    radii : (S,) float64
        Radii, metres.
    source : str
        ``"fitted"``, ``"cache"``, ``"override"`` or ``"fitted+override"``.
    """

    link_names: list[str]
    link_frame_ids: np.ndarray
    link: np.ndarray
    joint: np.ndarray
    centres_joint: np.ndarray
    centres_local: np.ndarray
    radii: np.ndarray
    source: str = "fitted"
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def n_spheres(self) -> int:
        return int(self.radii.shape[0])

    def counts(self) -> dict[str, int]:
        """Number of spheres per link."""
        return {n: int(np.sum(self.link == i)) for i, n in enumerate(self.link_names)}

    def for_link(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(centres in the link frame (k, 3), radii (k,)) of one link."""
        if name not in self.link_names:
            raise InvalidInputError(f"link {name!r} has no spheres; links are {self.link_names}")
        m = self.link == self.link_names.index(name)
        return self.centres_local[m].copy(), self.radii[m].copy()

    def to_dict(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """``{link: (centres_local (k, 3), radii (k,))}``, the format of
        :meth:`Robot.set_collision_spheres`."""
        return {n: self.for_link(n) for n in self.link_names}


@dataclass(frozen=True)
class SegmentCertificate:
    """Outcome of :meth:`CollisionChecker.certify_segment`.

    Attributes
    ----------
    safe : bool
        True only if every configuration of the segment is certified safe.
    reason : str
        ``"certified"``, ``"limits"``, ``"collision"`` (a sample violates Δ),
        ``"self-collision"``, ``"min-step"`` (too close to call) or
        ``"max-evaluations"``.
    evaluations : int
        Configurations evaluated.
    t : float or None
        Parameter in [0, 1] of the violating sample or of the uncertified interval.
    """

    safe: bool
    reason: str
    evaluations: int
    t: float | None = None


# --------------------------------------------------------------------------
# Collision geometry as triangles (geometry frame)
# --------------------------------------------------------------------------


def _apply(M: Any, P: np.ndarray) -> np.ndarray:
    """Rigid transform ``M`` (pin.SE3) applied to points (N, 3)."""
    return P @ np.asarray(M.rotation).T + np.asarray(M.translation)


def _apply_inv(M: Any, P: np.ndarray) -> np.ndarray:
    """Inverse of ``M`` applied to points (N, 3)."""
    return (P - np.asarray(M.translation)) @ np.asarray(M.rotation)


def _mesh_arrays(geom: Any) -> tuple[np.ndarray, np.ndarray]:
    """(vertices, triangles) of a coal BVH model or convex polytope."""
    if hasattr(geom, "tri_indices") and hasattr(geom, "num_tris"):
        V = np.asarray(geom.vertices(), dtype=np.float64).reshape(-1, 3)
        F = np.empty((geom.num_tris, 3), dtype=np.int64)
        for i in range(geom.num_tris):
            t = geom.tri_indices(i)
            F[i] = (t[0], t[1], t[2])
        return V, F
    from scipy.spatial import ConvexHull  # convex polytope: triangulate its hull

    V = np.asarray(geom.points(), dtype=np.float64).reshape(-1, 3)
    return V, np.asarray(ConvexHull(V).simplices, dtype=np.int64)


def _ball_polyhedron() -> tuple[np.ndarray, np.ndarray]:
    """A convex polyhedron containing the unit ball (every face plane at
    distance >= 1 from the origin): a subdivided icosahedron, scaled up."""
    import trimesh

    ico = trimesh.creation.icosphere(subdivisions=3)
    V, F = np.asarray(ico.vertices), np.asarray(ico.faces)
    n = np.asarray(ico.face_normals)
    inr = float(np.min(np.abs(np.einsum("ij,ij->i", n, V[F[:, 0]]))))
    return V / inr, F


_SECTIONS = 64  # polygon sides of circumscribed prisms/pyramids


def _prism(r: float, z0: float, z1: float, apex: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Prism (or pyramid, apex at z1) over the regular polygon circumscribing
    the circle of radius r: it contains the cylinder (cone)."""
    n = _SECTIONS
    R = r / math.cos(math.pi / n)
    th = 2 * math.pi * np.arange(n) / n
    ring = np.stack([R * np.cos(th), R * np.sin(th), np.full(n, z0)], -1)
    i = np.arange(n)
    j = (i + 1) % n
    if apex:
        V = np.concatenate([ring, [[0.0, 0.0, z0], [0.0, 0.0, z1]]])
        c0, tip = n, n + 1
        F = np.concatenate(
            [np.stack([i, j, np.full(n, tip)], -1), np.stack([j, i, np.full(n, c0)], -1)]
        )
        return V, F
    top = ring.copy()
    top[:, 2] = z1
    V = np.concatenate([ring, top, [[0.0, 0.0, z0], [0.0, 0.0, z1]]])
    c0, c1 = 2 * n, 2 * n + 1
    F = np.concatenate(
        [
            np.stack([i, j, n + j], -1),
            np.stack([i, n + j, n + i], -1),
            np.stack([j, i, np.full(n, c0)], -1),
            np.stack([n + i, n + j, np.full(n, c1)], -1),
        ]
    )
    return V, F


def _interior_grid(lo: np.ndarray, hi: np.ndarray, step: float) -> np.ndarray:
    axes = [np.arange(a + 0.5 * step, b, step) for a, b in zip(lo, hi, strict=True)]
    if any(len(ax) == 0 for ax in axes):
        return np.zeros((0, 3))
    return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)


def _inside_mesh(V: np.ndarray, F: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Points inside a closed triangle mesh: parity of the crossings of the
    upward vertical ray. A ray through an edge or vertex exactly (grid points
    sit at cell centres, so this is rare) may misclassify that point, which
    only adds or drops one interior sample: the surface coverage does not
    depend on it."""
    inside = np.zeros(len(P), dtype=bool)
    A, B, C = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    chunk = max(1, 2_000_000 // max(1, len(F)))
    for s in range(0, len(P), chunk):
        p = P[s : s + chunk]
        x, y = p[:, 0:1], p[:, 1:2]
        ax, ay, bx, by, cx, cy = A[:, 0], A[:, 1], B[:, 0], B[:, 1], C[:, 0], C[:, 1]
        det = (by - cy) * (ax - cx) + (cx - bx) * (ay - cy)
        ok = det != 0
        with np.errstate(divide="ignore", invalid="ignore"):
            l1 = ((by - cy) * (x - cx) + (cx - bx) * (y - cy)) / det
            l2 = ((cy - ay) * (x - cx) + (ax - cx) * (y - cy)) / det
            l3 = 1 - l1 - l2
            hit = ok & (l1 > 0) & (l2 > 0) & (l3 > 0)
            z = l1 * A[:, 2] + l2 * B[:, 2] + l3 * C[:, 2]
            cross = hit & (z > p[:, 2:3])
        inside[s : s + chunk] = (np.count_nonzero(cross, axis=1) % 2) == 1
    return inside


def _is_closed(F: np.ndarray) -> bool:
    e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    return bool(len(F)) and bool(np.all(counts == 2))


def geometry_triangles(
    geom: Any, interior_spacing: float = 0.01
) -> tuple[np.ndarray, np.ndarray, float]:
    """Triangles enclosing one coal collision geometry, in its own frame.

    Meshes and boxes give their own triangles; spheres, cylinders, capsules,
    cones and ellipsoids are replaced by circumscribed convex polyhedra
    (64-gon prisms/pyramids, a scaled subdivided icosahedron), which contain
    them, so covering the triangles (and the interior) covers the geometry.

    Returns
    -------
    triangles : (T, 3, 3)
        Vertex coordinates, metres.
    interior : (M, 3)
        Grid points (spacing ``interior_spacing``) inside the geometry.
    swept : float
        The geometry's swept-sphere radius (coal inflation), to add to the radii.
    """
    kind = type(geom).__name__
    ssr = float(geom.getSweptSphereRadius()) if hasattr(geom, "getSweptSphereRadius") else 0.0
    parts: list[tuple[np.ndarray, np.ndarray]] = []
    interior = np.zeros((0, 3))
    step = interior_spacing
    if kind == "Sphere":
        r = float(geom.radius)
        V, F = _ball_polyhedron()
        parts.append((V * r, F))
        g = _interior_grid(np.full(3, -r), np.full(3, r), step)
        interior = g[np.linalg.norm(g, axis=1) < r]
    elif kind == "Ellipsoid":
        radii = np.asarray(geom.radii, dtype=np.float64)
        V, F = _ball_polyhedron()
        parts.append((V * radii, F))
        g = _interior_grid(-radii, radii, step)
        interior = g[np.sum((g / radii) ** 2, axis=1) < 1.0]
    elif kind == "Box":
        hs = np.asarray(geom.halfSide, dtype=np.float64)
        V = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * hs
        F = np.array(
            [
                [0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3],
            ]
        )  # fmt: skip
        parts.append((V, F))
        interior = _interior_grid(-hs, hs, step)
    elif kind in ("Cylinder", "Capsule", "Cone"):
        r, hl = float(geom.radius), float(geom.halfLength)
        parts.append(_prism(r, -hl, hl, apex=kind == "Cone"))
        if kind == "Capsule":
            V, F = _ball_polyhedron()
            parts += [(V * r + [0.0, 0.0, -hl], F), (V * r + [0.0, 0.0, hl], F)]
        zext = hl + (r if kind == "Capsule" else 0.0)
        g = _interior_grid(np.array([-r, -r, -zext]), np.array([r, r, zext]), step)
        rho = np.hypot(g[:, 0], g[:, 1])
        if kind == "Cylinder":
            interior = g[(rho < r) & (np.abs(g[:, 2]) < hl)]
        elif kind == "Capsule":
            interior = g[np.hypot(rho, g[:, 2] - np.clip(g[:, 2], -hl, hl)) < r]
        else:
            interior = g[(np.abs(g[:, 2]) < hl) & (rho < r * (hl - g[:, 2]) / (2 * hl))]
    elif hasattr(geom, "tri_indices") or hasattr(geom, "points"):
        V, F = _mesh_arrays(geom)
        parts.append((V, F))
        if _is_closed(F):
            g = _interior_grid(V.min(0), V.max(0), step)
            if len(g):
                interior = g[_inside_mesh(V, F, g)]
    else:
        raise InvalidInputError(
            f"collision geometry of type {kind} is not supported by the sphere fit; "
            "give the link's spheres with Robot.set_collision_spheres"
        )
    tris = np.concatenate([V[F] for V, F in parts]) if parts else np.zeros((0, 3, 3))
    return tris, interior, ssr


# --------------------------------------------------------------------------
# Sphere fitting
# --------------------------------------------------------------------------


def _area_samples(tris: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` points uniform on the triangles (by area), plus every vertex."""
    e1, e2 = tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    area = 0.5 * np.linalg.norm(np.cross(e1, e2), axis=1)
    if area.sum() <= 0:
        return tris.reshape(-1, 3)
    k = rng.choice(len(tris), n, p=area / area.sum())
    u, v = rng.random((2, n))
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    pts = tris[k, 0] + u[:, None] * e1[k] + v[:, None] * e2[k]
    return np.concatenate([pts, np.unique(tris.reshape(-1, 3), axis=0)])


def _enclosing_centres(P: np.ndarray, labels: np.ndarray, c: np.ndarray, iters: int) -> np.ndarray:
    """Bădoiu-Clarkson iterations towards the minimum enclosing ball centre of
    every cluster at once (clusters padded into a (k, n_max, 3) block)."""
    k = len(c)
    order = np.argsort(labels, kind="stable")
    counts = np.bincount(labels, minlength=k)
    n_max = int(counts.max())
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    pos = np.arange(len(P)) - np.repeat(starts, counts)
    block = np.zeros((k, n_max, 3))
    valid = np.zeros((k, n_max), dtype=bool)
    block[labels[order], pos] = P[order]
    valid[labels[order], pos] = True
    c = c.copy()
    ks = np.arange(k)
    for t in range(1, iters + 1):
        diff = block - c[:, None]
        d2 = np.einsum("knd,knd->kn", diff, diff)
        d2[~valid] = -1.0
        far = block[ks, np.argmax(d2, axis=1)]
        c = c + (far - c) / (t + 1)
    return c


def _kcenter(P: np.ndarray, init: np.ndarray, iters: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """Lloyd-style minimax clustering: Voronoi assignment, enclosing-ball centres."""
    c = init.copy()
    labels = None
    for _ in range(iters):
        d2 = np.sum((P[:, None, :] - c[None]) ** 2, axis=2)
        new = np.argmin(d2, axis=1)
        empty = np.flatnonzero(np.bincount(new, minlength=len(c)) == 0)
        if len(empty):  # re-seed empty clusters at the worst-covered points
            worst = np.argsort(np.min(d2, axis=1))[::-1][: len(empty)]
            c[empty[: len(worst)]] = P[worst]
            labels = None
            continue
        if labels is not None and np.array_equal(new, labels):
            break
        first = labels is None
        labels = new
        if first:  # start from the cluster means, later from the previous centres
            c = np.array([np.bincount(labels, P[:, a], len(c)) for a in range(3)]).T
            c /= np.bincount(labels, minlength=len(c))[:, None]
        c = _enclosing_centres(P, labels, c, 25 if first else 10)
    d2 = np.sum((P[:, None, :] - c[None]) ** 2, axis=2)
    labels = np.argmin(d2, axis=1)
    used = np.bincount(labels, minlength=len(c)) > 0
    c, remap = c[used], np.cumsum(used) - 1
    labels = remap[labels]
    c = _enclosing_centres(P, labels, c, 60)
    r = np.sqrt(
        np.maximum.reduceat(
            np.sum((P - c[labels]) ** 2, axis=1)[np.argsort(labels, kind="stable")],
            np.concatenate([[0], np.cumsum(np.bincount(labels))[:-1]]),
        )
    )
    return c, r


def _initial_centres(P: np.ndarray, k: int, rng: np.random.Generator) -> list[np.ndarray]:
    """Starts: k slices along the principal axis, and one k-means++ draw."""
    mean = P.mean(axis=0)
    _, _, vt = np.linalg.svd(P - mean, full_matrices=False)
    s = (P - mean) @ vt[0]
    edges = np.quantile(s, np.linspace(0, 1, k + 1))
    idx = np.clip(np.searchsorted(edges, s, side="right") - 1, 0, k - 1)
    inits = [np.array([P[idx == i].mean(axis=0) if np.any(idx == i) else mean for i in range(k)])]
    c = [P[rng.integers(len(P))]]
    for _ in range(1, k):
        d2 = np.min(np.sum((P[:, None] - np.array(c)[None]) ** 2, axis=2), axis=1)
        tot = d2.sum()
        c.append(P[rng.choice(len(P), p=d2 / tot)] if tot > 0 else P[rng.integers(len(P))])
    inits.append(np.array(c))
    return inits


def _inflate_points(c: np.ndarray, r: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Radii such that every point lies in some sphere (the closest one grows)."""
    r = r.copy()
    if len(P) == 0:
        return r
    dist = np.sqrt(np.sum((P[:, None, :] - c[None]) ** 2, axis=2))
    best = np.argmin(dist - r[None], axis=1)
    need = dist[np.arange(len(P)), best]
    np.maximum.at(r, best, need)
    return r


def _inflate_triangles(
    c: np.ndarray, r: np.ndarray, tris: np.ndarray, leaf: float, check_only: bool = False
) -> tuple[np.ndarray, int]:
    """Radii such that every triangle lies in the union of the spheres.

    A triangle lies in a ball iff its three vertices do (convexity). A
    triangle that no single sphere contains is split into four until its
    longest edge is below ``leaf``; such a leaf is then put inside the sphere
    that needs the least growth. Returns the radii and the number of leaves
    that needed growth (0 means the input already covered the triangles).
    """
    r = r.copy()
    grown = 0
    todo = tris
    while len(todo):
        diff = todo[:, :, None, :] - c[None, None]  # (T, 3, k, 3)
        dist = np.sqrt(np.sum(diff * diff, axis=3))  # (T, 3, k)
        worst = dist.max(axis=1)  # (T, k): a sphere holds the triangle iff worst <= r
        inside = np.any(worst <= r[None], axis=1)
        todo, worst = todo[~inside], worst[~inside]
        if not len(todo):
            break
        e = np.stack([todo[:, 1] - todo[:, 0], todo[:, 2] - todo[:, 1], todo[:, 0] - todo[:, 2]], 1)
        emax = np.linalg.norm(e, axis=2).max(axis=1)
        small = emax <= leaf
        if small.any():
            if check_only:
                return r, int(small.sum())
            w = worst[small]
            best = np.argmin(w - r[None], axis=1)
            np.maximum.at(r, best, w[np.arange(len(w)), best])
            grown += int(small.sum())
        big = todo[~small]
        if not len(big):
            break
        a, b, cc = big[:, 0], big[:, 1], big[:, 2]
        ab, bc, ca = 0.5 * (a + b), 0.5 * (b + cc), 0.5 * (cc + a)
        todo = np.concatenate(
            [
                np.stack([a, ab, ca], 1),
                np.stack([ab, b, bc], 1),
                np.stack([ca, bc, cc], 1),
                np.stack([ab, bc, ca], 1),
            ]
        )
    return r, grown


def _union_volume(c: np.ndarray, r: np.ndarray, rng: np.random.Generator, n: int = 10000) -> float:
    """Monte-Carlo volume of a union of balls (m³)."""
    lo, hi = (c - r[:, None]).min(0), (c + r[:, None]).max(0)
    P = lo + (hi - lo) * rng.random((n, 3))
    inside = np.any(np.sum((P[:, None] - c[None]) ** 2, axis=2) <= (r * r)[None], axis=1)
    return float(np.prod(hi - lo) * inside.mean())


def fit_link_spheres(
    triangles: np.ndarray,
    interior: np.ndarray,
    options: FitOptions | None = None,
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Fit covering spheres to one link (triangles (T, 3, 3) and interior points, one frame).

    For every sphere count from ``min_spheres`` to ``max_spheres`` and two
    starts (slices along the principal axis; k-means++), minimax clustering
    of surface and interior samples places the spheres, which are grown to
    cover a denser sample set; the candidate with the smallest
    ``union volume × (1 + sphere_cost · k)`` wins. The winner is then grown
    until it provably contains every triangle (:func:`_inflate_triangles`)
    and every interior point, and checked again.

    Returns
    -------
    centres (k, 3), radii (k,), stats (dict)
    """
    opts = options or FitOptions()
    rng = np.random.default_rng(opts.seed)
    surf_fit = _area_samples(triangles, opts.fit_points, rng)
    inner_fit = (
        interior[rng.choice(len(interior), min(len(interior), opts.fit_points // 3), replace=False)]
        if len(interior)
        else interior
    )
    fitp = np.concatenate([surf_fit, inner_fit])
    if len(fitp) > 2 * opts.fit_points:
        fitp = fitp[rng.choice(len(fitp), 2 * opts.fit_points, replace=False)]
    dense = np.concatenate([_area_samples(triangles, 4 * opts.fit_points, rng), interior])
    e1, e2 = triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]
    area = max(float(0.5 * np.linalg.norm(np.cross(e1, e2), axis=1).sum()), 1e-12)
    cands = []
    kmax = max(opts.min_spheres, min(opts.max_spheres, len(fitp)))
    for k in range(max(1, opts.min_spheres), kmax + 1):
        for init in _initial_centres(fitp, k, rng):
            c, r = _kcenter(fitp, init)
            r = _inflate_points(c, r, dense)
            vol = _union_volume(c, r, rng)
            cands.append((vol / area + opts.sphere_cost * len(r), vol, c, r))
    _, vol, c, r = min(cands, key=lambda x: x[0])
    r, grown = _inflate_triangles(c, r, triangles, opts.leaf_edge)
    r = _inflate_points(c, r, interior)
    # independent re-check: every triangle inside one sphere after subdivision
    _, missing = _inflate_triangles(c, r, triangles, opts.leaf_edge, check_only=True)
    if missing:  # cannot happen: kept as a hard guarantee
        raise RuntimeError(f"sphere fit left {missing} triangle pieces uncovered")
    stats = {
        "triangles": int(len(triangles)),
        "interior_points": int(len(interior)),
        "leaves_grown": grown,
        "union_volume": _union_volume(c, r, rng),
    }
    return c, r, stats


def _signature(robot: Any, options: FitOptions) -> str:
    """Cache key: URDF path + mtime, fit settings and every collision object."""
    items: list[Any] = [_FIT_VERSION, asdict(options)]
    up = getattr(robot, "urdf_path", None)
    if up is not None and Path(up).exists():
        st = Path(up).stat()
        items.append([str(up), st.st_mtime_ns, st.st_size])
    model = robot.model
    for go in robot.collision_model.geometryObjects:
        g = go.geometry
        entry: list[Any] = [
            go.name,
            str(model.names[go.parentJoint]),
            str(model.frames[go.parentFrame].name) if go.parentFrame < model.nframes else "",
            np.round(go.placement.homogeneous, 12).tolist(),
            type(g).__name__,
        ]
        for attr in ("radius", "halfLength", "halfSide", "radii"):
            if hasattr(g, attr):
                entry.append(np.round(np.asarray(getattr(g, attr), dtype=float), 12).tolist())
        if hasattr(g, "vertices"):
            V = np.ascontiguousarray(np.asarray(g.vertices(), dtype=np.float64))
            entry.append(hashlib.sha1(V.tobytes()).hexdigest())
            entry.append(int(getattr(g, "num_tris", 0)))
        if go.meshPath and os.path.exists(go.meshPath):
            entry.append([go.meshPath, os.stat(go.meshPath).st_mtime_ns])
        items.append(entry)
    return hashlib.sha256(json.dumps(items, sort_keys=True).encode()).hexdigest()[:20]


def cache_dir() -> Path | None:
    """Folder of the fitted-sphere cache: ``$HEVC_OTPA_CACHE_DIR``, else
    ``$XDG_CACHE_HOME/hevc_otpa``, else ``~/.cache/hevc_otpa``; None if
    ``$HEVC_OTPA_CACHE_DIR`` is set to an empty string."""
    env = os.environ.get(CACHE_ENV_VAR)
    if env is not None:
        return Path(env) if env.strip() else None
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "hevc_otpa"


def _links_of(robot: Any) -> dict[int, list[Any]]:
    """Link frame id -> its geometry objects (in collision-model order)."""
    model = robot.model
    links: dict[int, list[Any]] = {}
    for go in robot.collision_model.geometryObjects:
        fid = int(go.parentFrame)
        if not (0 <= fid < model.nframes) or model.frames[fid].parentJoint != go.parentJoint:
            # fall back to the joint's own frame
            fid = int(model.getFrameId(model.names[go.parentJoint]))
        links.setdefault(fid, []).append(go)
    return links


def _model_from_joint_centres(
    robot: Any,
    per_link: Mapping[int, tuple[np.ndarray, np.ndarray]],
    source: str,
    stats: dict[str, Any] | None = None,
) -> SphereModel:
    model = robot.model
    names, fids, link, joint, cj, cl, rr = [], [], [], [], [], [], []
    for fid, (c_joint, radii) in per_link.items():
        c_joint = np.asarray(c_joint, dtype=np.float64).reshape(-1, 3)
        radii = np.asarray(radii, dtype=np.float64).reshape(-1)
        if len(radii) == 0:
            continue
        frame = model.frames[fid]
        names.append(str(frame.name))
        fids.append(fid)
        k = len(names) - 1
        link += [k] * len(radii)
        joint += [int(frame.parentJoint)] * len(radii)
        cj.append(c_joint)
        cl.append(_apply_inv(frame.placement, c_joint))
        rr.append(radii)
    return SphereModel(
        link_names=names,
        link_frame_ids=np.asarray(fids, dtype=np.int64),
        link=np.asarray(link, dtype=np.int64),
        joint=np.asarray(joint, dtype=np.int64),
        centres_joint=np.concatenate(cj) if cj else np.zeros((0, 3)),
        centres_local=np.concatenate(cl) if cl else np.zeros((0, 3)),
        radii=np.concatenate(rr) if rr else np.zeros(0),
        source=source,
        stats=stats or {},
    )


def fit_sphere_model(
    robot: Any, options: FitOptions | None = None, *, use_cache: bool = True
) -> SphereModel:
    """Fit (or load from the cache) the covering spheres of every link of ``robot``.

    The cache file is ``<cache_dir()>/spheres_<robot name>_<key>.npz``, the
    key hashing the URDF path and mtime, the fit settings and every
    collision object (type, size, placement, mesh vertices).
    """
    opts = options or FitOptions()
    key = _signature(robot, opts)
    folder = cache_dir() if use_cache else None
    label = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in str(robot.name))
    path = folder / f"spheres_{label}_{key}.npz" if folder is not None else None
    links = _links_of(robot)
    if path is not None and path.is_file():
        try:
            with np.load(path, allow_pickle=False) as z:
                frame, centres, radii = z["frame"], z["centres"], z["radii"]
            per_link = {}
            for fid in links:
                m = frame == fid
                per_link[fid] = (centres[m], radii[m])
            if all(len(r) for _, r in per_link.values()) and len(frame) == len(radii):
                return _model_from_joint_centres(robot, per_link, "cache")
        except (OSError, KeyError, ValueError):
            pass  # unreadable: refit
    per_link, stats = {}, {}
    for fid, gos in links.items():
        tris, inner, swept = [], [], 0.0
        for go in gos:
            t, i, ssr = geometry_triangles(go.geometry, opts.interior_spacing)
            M = go.placement
            tris.append(_apply(M, t.reshape(-1, 3)).reshape(-1, 3, 3))
            if len(i):
                inner.append(_apply(M, i))
            swept = max(swept, ssr)
        c, r, st = fit_link_spheres(
            np.concatenate(tris), np.concatenate(inner) if inner else np.zeros((0, 3)), opts
        )
        per_link[fid] = (c, r + swept)
        stats[str(robot.model.frames[fid].name)] = st
    sm = _model_from_joint_centres(robot, per_link, "fitted", stats)
    if path is not None and per_link:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            frames = np.concatenate(
                [np.full(len(r), fid, dtype=np.int64) for fid, (_, r) in per_link.items()]
            )
            tmp = path.with_suffix(f".tmp{os.getpid()}.npz")
            np.savez(tmp, frame=frames, centres=sm.centres_joint, radii=sm.radii)
            os.replace(tmp, path)
        except OSError:
            pass  # read-only cache: keep the fit in memory only
    return sm


# --------------------------------------------------------------------------
# Overrides and YAML
# --------------------------------------------------------------------------


def _parse_link_entry(name: str, value: Any) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(value, Mapping):
        cs = value.get("centres", value.get("centers"))
        rs = value.get("radii")
        if cs is None or rs is None:
            raise InvalidInputError(f"spheres of {name!r}: expected keys 'centres' and 'radii'")
    elif isinstance(value, (list, tuple)) and value and isinstance(value[0], Mapping):
        cs = [v.get("centre", v.get("center")) for v in value]
        rs = [v.get("radius") for v in value]
    else:
        try:
            cs, rs = value
        except (TypeError, ValueError):
            raise InvalidInputError(
                f"spheres of {name!r} must be (centres (k, 3), radii (k,)), "
                "{'centres': ..., 'radii': ...} or a list of {'centre', 'radius'}"
            ) from None
    try:
        c = np.asarray(cs, dtype=np.float64).reshape(-1, 3)
        r = np.asarray(rs, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise InvalidInputError(f"spheres of {name!r}: centres/radii are not numeric") from None
    if len(c) != len(r):
        raise InvalidInputError(f"spheres of {name!r}: {len(c)} centres but {len(r)} radii")
    if not (np.all(np.isfinite(c)) and np.all(np.isfinite(r)) and np.all(r >= 0)):
        raise InvalidInputError(f"spheres of {name!r}: centres and radii must be finite, r >= 0")
    return c, r


def override_sphere_model(
    robot: Any,
    base: SphereModel | None,
    spheres: Mapping[str, Any],
    *,
    replace_all: bool = False,
) -> SphereModel:
    """``base`` with the spheres of the links in ``spheres`` replaced.

    ``spheres`` maps a link (frame) name to its spheres, centres in the link
    frame. With ``replace_all`` (or no ``base``) only the given links have spheres.
    """
    model = robot.model
    per_link: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    if base is not None and not replace_all:
        for i, fid in enumerate(base.link_frame_ids):
            m = base.link == i
            per_link[int(fid)] = (base.centres_joint[m], base.radii[m])
    for name, value in spheres.items():
        if not model.existFrame(str(name)):
            raise InvalidInputError(f"link {name!r} is not a frame of {model.name!r}")
        fid = int(model.getFrameId(str(name)))
        c, r = _parse_link_entry(str(name), value)
        placement = model.frames[fid].placement
        per_link[fid] = (_apply(placement, c), r)
    src = "override" if (base is None or replace_all) else f"{base.source}+override"
    return _model_from_joint_centres(robot, per_link, src)


def load_spheres_yaml(path: str | os.PathLike[str]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Read ``{link: [{centre: [x, y, z], radius: r}, ...]}`` (or
    ``{link: {centres: [[...]], radii: [...]}}``) from a YAML file."""
    import yaml

    data = yaml.safe_load(Path(path).read_text())
    if not isinstance(data, Mapping):
        raise InvalidInputError(f"{path}: expected a mapping link -> spheres")
    if isinstance(data.get("spheres"), Mapping):  # the layout save_spheres_yaml writes
        data = data["spheres"]
    return {str(k): _parse_link_entry(str(k), v) for k, v in data.items()}


def save_spheres_yaml(spheres: SphereModel, path: str | os.PathLike[str]) -> None:
    """Write a sphere model as YAML (centres in the link frames, metres)."""
    import yaml

    out = {
        name: [
            {"centre": [float(x) for x in c], "radius": float(r)}  # full precision
            for c, r in zip(*spheres.for_link(name), strict=True)
        ]
        for name in spheres.link_names
    }
    Path(path).write_text(yaml.safe_dump({"spheres": out}, sort_keys=False))


# --------------------------------------------------------------------------
# Self-collision pairs
# --------------------------------------------------------------------------


def _srdf_disabled(srdf_path: Path | None) -> set[frozenset[str]]:
    if srdf_path is None or not Path(srdf_path).is_file():
        return set()
    import xml.etree.ElementTree as ET

    root = ET.fromstring(Path(srdf_path).read_text())
    return {
        frozenset((d.get("link1", ""), d.get("link2", ""))) for d in root.iter("disable_collisions")
    }


def _link_pairs(robot: Any, sm: SphereModel) -> list[tuple[int, int]]:
    """Pairs (i < j) of indices into ``sm.link_names`` checked for self-collision."""
    model, gm = robot.model, robot.collision_model
    index = {int(f): i for i, f in enumerate(sm.link_frame_ids)}
    link_joint = [int(model.frames[int(f)].parentJoint) for f in sm.link_frame_ids]
    frame_of = {}
    for fid, gos in _links_of(robot).items():
        for go in gos:
            frame_of[go.name] = fid
    candidates: set[tuple[int, int]] = set()
    if len(gm.collisionPairs):
        for cp in gm.collisionPairs:
            fa = frame_of.get(gm.geometryObjects[cp.first].name)
            fb = frame_of.get(gm.geometryObjects[cp.second].name)
            if fa in index and fb in index and fa != fb:
                a, b = sorted((index[fa], index[fb]))
                candidates.add((a, b))
        # links with override spheres but no geometry: pair them like any link
        geom_links = set(frame_of.values())
        extra = [i for i, f in enumerate(sm.link_frame_ids) if int(f) not in geom_links]
        disabled = _srdf_disabled(getattr(robot, "srdf_path", None))
        for a in extra:
            for b in range(len(sm.link_names)):
                if a != b and frozenset((sm.link_names[a], sm.link_names[b])) not in disabled:
                    candidates.add(tuple(sorted((a, b))))  # type: ignore[arg-type]
    else:
        disabled = _srdf_disabled(getattr(robot, "srdf_path", None))
        for a in range(len(sm.link_names)):
            for b in range(a + 1, len(sm.link_names)):
                if frozenset((sm.link_names[a], sm.link_names[b])) not in disabled:
                    candidates.add((a, b))
    out = []
    for a, b in sorted(candidates):
        ja, jb = link_joint[a], link_joint[b]
        if ja == jb or model.parents[ja] == jb or model.parents[jb] == ja:
            continue  # rigidly attached or adjacent
        out.append((a, b))
    return out


# --------------------------------------------------------------------------
# The checker
# --------------------------------------------------------------------------


class _GridBounds:
    """Cheap bounds lb <= D(x) <= ub from the grid's cell-centre EDT.

    For x in a free cell with centre m, and ``e`` the distance from m to the
    nearest occupied cell centre: every occupied cube is at distance
    >= e - √3 s/2 from m, and |x - m| <= √3 s/2, so
    ``D(x) >= min(e - √3 s, b(x))`` and ``D(x) <= min(e + √3 s/2, b(x))``,
    b(x) being the exact distance to the outside of the grid. D = 0 in
    occupied cells and outside the grid.
    """

    def __init__(self, grid: Any) -> None:
        from .grid import edt

        self.s = float(grid.resolution)
        self.lo, self.hi = (np.asarray(b, dtype=np.float64) for b in grid.bounds)
        self.shape = np.asarray(grid.shape, dtype=np.int64)
        self.flat = edt(grid.occupied, self.s).ravel()
        self._fstrides = np.array(
            [self.shape[1] * self.shape[2], self.shape[2], 1], dtype=np.float64
        )

    def __call__(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(lb, ub) for points (N, 3)."""
        d_lo = x - self.lo
        b = np.minimum(d_lo, self.hi - x).min(axis=1)
        inside = b > 0  # strictly inside the grid box, so the cell index is valid
        lin = np.floor(d_lo * (1.0 / self.s)) @ self._fstrides
        e = self.flat[np.where(inside, lin, 0.0).astype(np.int64)]
        e = np.where(inside, e, 0.0)
        lb = np.maximum(np.minimum(e - _SQRT3 * self.s, b), 0.0)
        ub = np.where(e > 0, np.minimum(e + 0.5 * _SQRT3 * self.s, b), 0.0)
        return lb, ub


_BOUNDS: weakref.WeakKeyDictionary[Any, _GridBounds] = weakref.WeakKeyDictionary()


def _grid_bounds(grid: Any) -> _GridBounds:
    gb = _BOUNDS.get(grid)
    if gb is None:
        gb = _GridBounds(grid)
        _BOUNDS[grid] = gb
    return gb


def _tau(m: np.ndarray, A: np.ndarray, B: np.ndarray, L: np.ndarray) -> np.ndarray:
    """Largest τ with A τ + B τ²/2 <= m or L τ <= m (m >= 0): the certified radius.

    A, B, L >= 0. Where a rate is 0 the tiny denominator floor turns m > 0
    into a huge radius and m = 0 into 0 (never certifies beyond the sample).
    """
    quad = 2.0 * m / (A + np.sqrt(A * A + 2.0 * B * m) + 1e-300)
    return np.maximum(quad, m / (L + 1e-300))


class CollisionChecker:
    """Vectorised sphere queries for one robot and sphere model.

    Immutable once built; every query takes the Pinocchio ``data`` to write
    into (a :class:`~hevc_otpa.robot.Robot` passes its own), so one checker
    can serve several :meth:`Robot.copy` instances.
    """

    def __init__(self, robot: Any, spheres: SphereModel) -> None:
        model = robot.model
        self.model = model
        self.spheres = spheres
        S = spheres.n_spheres
        nj, nv = model.njoints, model.nv
        self.n_spheres = S
        self.radii = spheres.radii.copy()
        self.joint = spheres.joint.copy()
        self.link = spheres.link.copy()
        # centres: (3 nj x 4) stacked joint placements @ (4 x S) local centres
        self._cl_h = np.concatenate([spheres.centres_joint, np.ones((S, 1))], axis=1).T.copy()
        a = np.arange(3)
        self._flat = ((3 * self.joint[:, None] + a[None]) * S + np.arange(S)[:, None]).astype(
            np.int64
        )
        self._nj = nj
        # support mask (S, nv) and joint kinds
        kinds = []
        for j in range(1, nj):
            short = model.joints[j].shortname()
            kinds.append(
                "revolute"
                if short.startswith(("JointModelR", "JointModelSpherical"))
                else ("prismatic" if short.startswith("JointModelP") else "other")
            )
        self._kinds = kinds
        mask = np.zeros((S, nv), dtype=bool)
        for s in range(S):
            for j in model.supports[int(self.joint[s])]:
                if j != 0:
                    mask[s, model.idx_vs[j]] = True
        self.support = mask
        self._maskf = mask.astype(np.float64)
        self.rho = self._chain_bounds(robot)
        self._revolute = np.array([k == "revolute" for k in kinds], dtype=bool)
        self._other = any(k == "other" for k in kinds)
        # spheres of moving links (environment clearance excludes the fixed base)
        self.moving = self.joint != 0
        self._env_all = np.arange(S)
        self._env_moving = np.flatnonzero(self.moving)
        # self-collision sphere pairs
        self.link_pairs = _link_pairs(robot, spheres)
        pa, pb = [], []
        for la, lb in self.link_pairs:
            ia, ib = np.flatnonzero(self.link == la), np.flatnonzero(self.link == lb)
            A_, B_ = np.meshgrid(ia, ib, indexing="ij")
            pa.append(A_.ravel())
            pb.append(B_.ravel())
        self.pair_a = np.concatenate(pa) if pa else np.zeros(0, dtype=np.int64)
        self.pair_b = np.concatenate(pb) if pb else np.zeros(0, dtype=np.int64)
        self.pair_rsum = self.radii[self.pair_a] + self.radii[self.pair_b]
        noncommon = self.support[self.pair_a] ^ self.support[self.pair_b]
        self._pair_rho = (self.rho[self.pair_a] + self.rho[self.pair_b]) * noncommon
        self.rmax = float(self.radii.max()) if S else 0.0

    # ------------------------------------------------------------ set-up
    def _chain_bounds(self, robot: Any) -> np.ndarray:
        """ρ (S, nv): configuration-independent bound on the distance from
        each sphere centre to the origin of each supporting joint (revolute),
        1 for prismatic joints, inf for other joint types."""
        model = self.model
        S, nv = self.n_spheres, model.nv
        rho = np.zeros((S, nv))
        offs = [
            float(np.linalg.norm(model.jointPlacements[j].translation))
            for j in range(model.njoints)
        ]
        travel = np.zeros(model.njoints)
        for j in range(1, model.njoints):
            if self._kinds[j - 1] == "prismatic":
                i = model.idx_qs[j]
                travel[j] = max(abs(model.lowerPositionLimit[i]), abs(model.upperPositionLimit[i]))
            elif self._kinds[j - 1] == "other":
                travel[j] = math.inf
        cn = np.linalg.norm(self.spheres.centres_joint, axis=1)
        for s in range(S):
            chain = [j for j in model.supports[int(self.joint[s])] if j != 0]
            # |c - o_j| <= |c_local| + Σ_{k after j in the chain} (|offset_k| + travel_k)
            acc = cn[s]
            for j in reversed(chain):
                kind = self._kinds[j - 1]
                rho[s, model.idx_vs[j]] = (
                    1.0 if kind == "prismatic" else (math.inf if kind == "other" else acc)
                )
                acc = acc + offs[j] + travel[j]
        return rho

    # ------------------------------------------------------------ kinematics
    def _placements(self, data: pin.Data) -> np.ndarray:
        return np.array([M.homogeneous for M in data.oMi.tolist()])

    def centres_from_placements(self, H: np.ndarray) -> np.ndarray:
        """World centres (S, 3) [or (T, S, 3)] from joint placements (nj, 4, 4) [(T, nj, 4, 4)]."""
        if H.ndim == 3:
            P = H[:, :3, :].reshape(3 * self._nj, 4) @ self._cl_h
            return P.reshape(-1)[self._flat]
        T = H.shape[0]
        P = H[:, :, :3, :].reshape(T, 3 * self._nj, 4) @ self._cl_h
        return P.reshape(T, -1)[:, self._flat]

    def centres_batch(
        self, data: pin.Data, Q: np.ndarray, *, jacobians: bool = False
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """World sphere centres (T, S, 3) at every row of Q (T, nv), and the
        world-frame joint Jacobians (T, 6, nv) when ``jacobians``."""
        model, T = self.model, len(Q)
        H = np.empty((T, self._nj, 4, 4))
        J = np.empty((T, 6, model.nv)) if jacobians else None
        for t in range(T):
            if jacobians:
                pin.computeJointJacobians(model, data, Q[t])
                J[t] = data.J
            else:
                pin.forwardKinematics(model, data, Q[t])
            H[t] = self._placements(data)
        return self.centres_from_placements(H), J

    def link_spheres(
        self, data: pin.Data, q: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        pin.forwardKinematics(self.model, data, q)
        return (
            self.centres_from_placements(self._placements(data)),
            self.radii.copy(),
            self.link.copy(),
        )

    def _point_gradients(
        self, J: np.ndarray, c: np.ndarray, g: np.ndarray, idx: np.ndarray
    ) -> np.ndarray:
        """∇D(c)ᵀ J_c for spheres ``idx``: g·(v_j + ω_j × c) = g·v_j + ω_j·(c × g)."""
        v, w = J[:3], J[3:]
        return (g @ v + np.cross(c, g) @ w) * self._maskf[idx]

    # ------------------------------------------------------------ queries
    def clearance(
        self,
        data: pin.Data,
        q: np.ndarray,
        grid: Any,
        *,
        return_all: bool = False,
        gradient: bool = True,
        include_static: bool = False,
        cap: float | None = None,
    ) -> Any:
        """See :meth:`hevc_otpa.robot.Robot.clearance`."""
        if grid.ndim != 3:
            raise InvalidInputError(f"grid must be 3D for a robot arm, got {grid.ndim}D")
        idx = self._env_all if include_static else self._env_moving
        if gradient:
            pin.computeJointJacobians(self.model, data, q)
        else:
            pin.forwardKinematics(self.model, data, q)
        c_all = self.centres_from_placements(self._placements(data))
        c = c_all[idx]
        r = self.radii[idx]
        core = grid._core
        if len(idx) == 0:
            if return_all:
                return (np.zeros(0), np.zeros((0, self.model.nv))) if gradient else np.zeros(0)
            return (math.inf, np.zeros(self.model.nv)) if gradient else math.inf
        if return_all:
            big = math.inf if cap is None else float(cap)
            d, near = core.clearance(c, big)
            val = np.minimum(d, big) - r
            if not gradient:
                return val
            gD = self._unit(c, d, near)
            return val, self._point_gradients(np.asarray(data.J), c, gD, idx)
        if cap is None:
            # EDT bounds prune the spheres that cannot be the minimum; the
            # rest get exact distances, capped just above the best upper bound
            lb, ub = _grid_bounds(grid)(c)
            best = float(np.min(ub - r))
            cand = np.flatnonzero(lb - r <= best)
            C = best + float(r[cand].max()) + 1e-9
        else:  # lower bound min(D, cap) - r
            cand = np.arange(len(idx))
            C = float(cap)
        d, near = core.clearance(c[cand], C)
        vals = np.minimum(d, C) - r[cand]
        j = int(np.argmin(vals))
        m_u = float(vals[j])
        k = int(cand[j])
        d_k, near_k = float(d[j]), near[j]
        value = float(m_u)
        if not gradient:
            return value
        grad = np.zeros(self.model.nv)
        if np.isfinite(near_k).all() and d_k > 0:
            g = (c[k] - near_k) / d_k
            J = data.J
            x, y, z = c[k]
            cg = np.array([y * g[2] - z * g[1], z * g[0] - x * g[2], x * g[1] - y * g[0]])
            grad = (g @ J[:3] + cg @ J[3:]) * self._maskf[idx[k]]
        return value, grad

    @staticmethod
    def _unit(c: np.ndarray, d: np.ndarray, near: np.ndarray) -> np.ndarray:
        g = np.zeros_like(c)
        ok = (d > 0) & np.isfinite(near).all(axis=1)
        g[ok] = (c[ok] - near[ok]) / d[ok, None]
        return g

    def self_clearance(self, data: pin.Data, q: np.ndarray, *, return_all: bool = False) -> Any:
        """See :meth:`hevc_otpa.robot.Robot.self_clearance`."""
        pin.forwardKinematics(self.model, data, q)
        c = self.centres_from_placements(self._placements(data))
        d = np.linalg.norm(c[self.pair_a] - c[self.pair_b], axis=1) - self.pair_rsum
        if return_all:
            return d
        return float(d.min()) if len(d) else math.inf

    # ------------------------------------------------------------ motions
    def certify_segment(
        self,
        data: pin.Data,
        qa: np.ndarray,
        qb: np.ndarray,
        grid: Any,
        delta: float,
        *,
        lower: np.ndarray,
        upper: np.ndarray,
        self_margin: float | None = 0.0,
        include_static: bool = False,
        min_step: float = 1e-4,
        max_evaluations: int = 20000,
        initial_step: float = 0.1,
    ) -> SegmentCertificate:
        """Certify the straight joint-space segment ``qa → qb`` (see the module doc).

        ``grid`` may be None (self-collision and limits only); ``self_margin``
        None skips self-collision.
        """
        if grid is not None and grid.ndim != 3:
            raise InvalidInputError(f"grid must be 3D for a robot arm, got {grid.ndim}D")
        if not (math.isfinite(delta) and delta >= 0):
            raise InvalidInputError(f"clearance must be finite and >= 0, got {delta}")
        if not (
            np.all(qa >= lower)
            and np.all(qa <= upper)
            and np.all(qb >= lower)
            and np.all(qb <= upper)
        ):
            return SegmentCertificate(False, "limits", 0, 0.0)
        if self._other:
            raise InvalidInputError("certified motion checks support revolute and prismatic joints")
        dq = np.abs(qb - qa)
        span = float(dq.max()) if len(dq) else 0.0
        idx = self._env_all if include_static else self._env_moving
        use_env = grid is not None and len(idx) > 0
        use_self = self_margin is not None and len(self.pair_a) > 0
        # per-segment constants
        rho = self.rho[idx]
        L = rho @ dq  # global rate bound per env sphere
        w = rho * dq  # ρ_ik |Δq_k|
        m_rev = self._maskf[idx] * self._revolute * dq  # |Δq_j| for revolute supporting j
        # B_i = Σ_k w_ik Σ_{j<k} m_ij
        B = np.sum(w * (np.cumsum(m_rev, axis=1) - m_rev), axis=1)
        Lp = self._pair_rho @ dq
        inv_lp = np.where(Lp > 0, 1.0 / np.maximum(Lp, 1e-300), np.inf)
        r_env = self.radii[idx]
        maskf = self._maskf[idx]
        # Exact distances are computed up to a cap (their cost grows with D);
        # spheres whose EDT lower bound already reaches the cap use that bound.
        l_max = float(L.max()) if len(L) else 0.0
        cap = delta + self.rmax + min(l_max, initial_step) + 1e-3
        core = grid._core if use_env else None
        bounds = _grid_bounds(grid) if use_env else None

        def evaluate(ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, float | None, str]:
            T = len(ts)
            C, J = self.centres_batch(data, qa + ts[:, None] * (qb - qa), jacobians=use_env)
            tau_e = np.zeros((T, 0))
            tau_p = np.zeros((T, 0))
            if use_env:
                assert bounds is not None and core is not None
                Ce = C[:, idx]
                flat = Ce.reshape(-1, 3)
                lb, _ = bounds(flat)
                near = np.flatnonzero(lb < cap)
                if len(near):
                    d, _ = core.clearance(flat[near], cap)
                    lb[near] = np.maximum(lb[near], np.minimum(d, cap))
                m = lb.reshape(T, -1) - r_env - delta
                bad = np.flatnonzero((m < 0).any(axis=1))
                if len(bad):
                    return tau_e, tau_p, float(ts[bad[0]]), "collision"
                # a_ij = |v_j + ω_j × c_i| (world-frame joint twists in J):
                # |v|² + 2 c·(v × ω) + |ω|²|c|² - (ω·c)²
                v, om = J[:, :3, :], J[:, 3:, :]  # (T, 3, nv)
                vx, vy, vz = v[:, 0], v[:, 1], v[:, 2]
                wx, wy, wz = om[:, 0], om[:, 1], om[:, 2]
                vxw = np.stack([vy * wz - vz * wy, vz * wx - vx * wz, vx * wy - vy * wx], 1)
                cw = Ce @ om
                a2 = (
                    (v * v).sum(1)[:, None, :]
                    + 2.0 * (Ce @ vxw)
                    + (om * om).sum(1)[:, None, :] * (Ce * Ce).sum(2)[:, :, None]
                    - cw * cw
                )
                # + 1e-7 m/rad covers the round-off of the expanded form
                # (sqrt of a ~1e-14 m² error near an axis)
                a_ij = (np.sqrt(np.maximum(a2, 0.0)) + 1e-7) * maskf  # (T, E, nv)
                tau_e = _tau(m, a_ij @ dq, B[None], L[None])
            if use_self:
                dd = C[:, self.pair_a] - C[:, self.pair_b]
                dp = np.sqrt(np.einsum("tpk,tpk->tp", dd, dd)) - self.pair_rsum - self_margin
                bad = np.flatnonzero((dp < 0).any(axis=1))
                if len(bad):
                    return tau_e, tau_p, float(ts[bad[0]]), "self-collision"
                tau_p = dp * inv_lp[None]
            return tau_e, tau_p, None, ""

        if span == 0.0:
            te, tp, tf, why = evaluate(np.zeros(1))
            return SegmentCertificate(tf is None, why or "certified", 1, tf)
        n0 = int(min(256, max(1, math.ceil(float(L.max() if len(L) else 0.0) / initial_step))))
        ts = np.linspace(0.0, 1.0, n0 + 1)
        te, tp, tf, why = evaluate(ts)
        n_eval = len(ts)
        if tf is not None:
            return SegmentCertificate(False, why, n_eval, tf)
        tmin = min_step / span
        while True:
            gap = np.diff(ts)
            ok = np.ones(len(gap), dtype=bool)
            need = np.full(len(gap), np.inf)
            if te.shape[1]:
                s = te[:-1] + te[1:]
                ok &= np.all(s >= gap[:, None], axis=1)
                need = np.minimum(need, s.min(axis=1))
            if tp.shape[1]:
                s = tp[:-1] + tp[1:]
                ok &= np.all(s >= gap[:, None], axis=1)
                need = np.minimum(need, s.min(axis=1))
            todo = np.flatnonzero(~ok)
            if len(todo) == 0:
                return SegmentCertificate(True, "certified", n_eval, None)
            if np.any(gap[todo] <= tmin):
                k = todo[np.argmin(gap[todo])]
                return SegmentCertificate(False, "min-step", n_eval, float(ts[k]))
            # pieces per interval: enough for the current certified radii, 2..16
            pieces = np.clip(np.ceil(gap[todo] / np.maximum(need[todo], 1e-300)), 2, 16).astype(
                np.int64
            )
            new = np.concatenate(
                [ts[k] + gap[k] * np.arange(1, p) / p for k, p in zip(todo, pieces, strict=True)]
            )
            if n_eval + len(new) > max_evaluations:
                return SegmentCertificate(False, "max-evaluations", n_eval, float(ts[todo[0]]))
            te2, tp2, tf, why = evaluate(new)
            n_eval += len(new)
            if tf is not None:
                return SegmentCertificate(False, why, n_eval, tf)
            ts = np.concatenate([ts, new])
            order = np.argsort(ts, kind="stable")
            ts = ts[order]
            te = np.concatenate([te, te2])[order]
            tp = np.concatenate([tp, tp2])[order]
