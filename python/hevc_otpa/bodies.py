"""The robot's collision bodies in the Rust core (``CoreRobot``).

Reads a :class:`~hevc_otpa.robot.Robot`'s Pinocchio model (joint tree,
placements, axes, limits, frames), its collision geometry (the URDF
collision meshes and primitives, exact) and its fitted covering spheres
(:mod:`hevc_otpa.collision`), grouped by link, and the self-collision pairs
(all link pairs minus the SRDF's ``disable_collisions`` and minus links on
the same or adjacent joints).

Collision geometry maps one to one: meshes (coal BVH models) as triangle
meshes (solid when closed), boxes, spheres, cylinders and capsules as the
same primitives, convex polytopes as their hulls; cones and ellipsoids (which
parry's queries do not take) as the circumscribed polyhedra of
:func:`hevc_otpa.collision.geometry_triangles`, which contain them, so the
model stays conservative.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from . import _core
from .errors import InvalidInputError

if TYPE_CHECKING:  # pragma: no cover
    from .robot import Robot

__all__ = ["core_robot", "geometry_spec"]

_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def _joint(jmodel: Any) -> tuple[str, tuple[float, float, float]]:
    """(kind, unit axis) of a Pinocchio 1-DoF joint model."""
    short = jmodel.shortname()
    if short in ("JointModelRX", "JointModelRY", "JointModelRZ"):
        return "revolute", _AXES[short[-1]]
    if short in ("JointModelPX", "JointModelPY", "JointModelPZ"):
        return "prismatic", _AXES[short[-1]]
    if short == "JointModelRevoluteUnaligned":
        return "revolute", tuple(float(x) for x in np.asarray(jmodel.extract().axis))
    if short == "JointModelPrismaticUnaligned":
        return "prismatic", tuple(float(x) for x in np.asarray(jmodel.extract().axis))
    raise InvalidInputError(
        f"joint model {short} is not supported by the collision core "
        "(revolute and prismatic joints only)"
    )


def geometry_spec(geom: Any, where: str) -> tuple[str, list[float], Any, Any]:
    """``(kind, params, vertices, triangles)`` of one coal geometry (see the module docs)."""
    from .collision import _mesh_arrays, geometry_triangles

    kind = type(geom).__name__
    ssr = float(geom.getSweptSphereRadius()) if hasattr(geom, "getSweptSphereRadius") else 0.0
    if ssr != 0.0:
        raise InvalidInputError(
            f"{where}: geometries inflated by a swept-sphere radius ({ssr}) are not supported"
        )
    if kind == "Box":
        return "box", [float(x) for x in np.asarray(geom.halfSide)], None, None
    if kind == "Sphere":
        return "ball", [float(geom.radius)], None, None
    if kind == "Cylinder":
        return "cylinder", [float(geom.radius), float(geom.halfLength)], None, None
    if kind == "Capsule":
        return "capsule", [float(geom.radius), float(geom.halfLength)], None, None
    if hasattr(geom, "tri_indices") or hasattr(geom, "points"):
        V, F = _mesh_arrays(geom)
        return "mesh", [], np.ascontiguousarray(V), np.ascontiguousarray(F, dtype=np.int64)
    if kind in ("Cone", "Ellipsoid"):
        tris, _, _ = geometry_triangles(geom)
        V, inv = np.unique(tris.reshape(-1, 3), axis=0, return_inverse=True)
        F = inv.reshape(-1, 3).astype(np.int64)
        return "mesh", [], np.ascontiguousarray(V), F
    raise InvalidInputError(f"{where}: collision geometry of type {kind} is not supported")


def core_robot(robot: Robot) -> Any:
    """Build the ``_core.CoreRobot`` of ``robot`` (its links in the order of
    ``robot.collision_spheres.link_names``)."""
    from .collision import _link_pairs, _links_of
    from .world import _components

    model = robot.model
    nj = model.njoints
    parents = [0] + [int(model.parents[j]) for j in range(1, nj)]
    placements = np.stack([model.jointPlacements[j].homogeneous for j in range(nj)])
    kinds, axes, q_index = ["universe"], [(0.0, 0.0, 1.0)], [0]
    for j in range(1, nj):
        kind, axis = _joint(model.joints[j])
        kinds.append(kind)
        axes.append(axis)
        q_index.append(int(model.idx_qs[j]))
    sm = robot.collision_spheres
    gos = _links_of(robot)
    links = []
    for k, name in enumerate(sm.link_names):
        fid = int(sm.link_frame_ids[k])
        joint = int(model.frames[fid].parentJoint)
        shapes = []
        for go in gos.get(fid, []):
            kind, params, V, F = geometry_spec(go.geometry, f"link {name!r} geometry {go.name!r}")
            M = np.ascontiguousarray(go.placement.homogeneous)
            if kind != "mesh":
                shapes.append((kind, params, M, V, F))
                continue
            # one shape per connected component: closed ones are solids
            for part, Vc, Fc in _components(V, F, None):
                shapes.append(
                    (
                        part,
                        [],
                        M,
                        np.ascontiguousarray(Vc),
                        np.ascontiguousarray(Fc, dtype=np.int64),
                    )
                )
        mask = sm.link == k
        spheres = np.ascontiguousarray(np.column_stack([sm.centres_joint[mask], sm.radii[mask]]))
        links.append((str(name), joint, shapes, spheres.reshape(-1, 4)))
    pairs = _link_pairs(robot, sm)
    frames = [
        (int(f.parentJoint), np.ascontiguousarray(f.placement.homogeneous)) for f in model.frames
    ]
    return _core.CoreRobot(
        parents,
        np.ascontiguousarray(placements),
        kinds,
        np.asarray(axes, dtype=np.float64),
        q_index,
        links,
        [(int(a), int(b)) for a, b in pairs],
        [float(x) for x in robot.lower],
        [float(x) for x in robot.upper],
        frames,
    )
