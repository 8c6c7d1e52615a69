"""Independent references for the arm tests: coal (through Pinocchio) on the
URDF collision geometry against a scene's primitives."""

from __future__ import annotations

import math

import coal
import numpy as np
import pinocchio as pin

import hevc_otpa as ho


def add_scene_objects(gm, scene):
    """Add the scene's primitives to the Pinocchio geometry model ``gm`` as
    coal shapes in the world frame; ``[(geometry index, object name)]``."""
    objs = []
    for o in scene.objects():
        if isinstance(o, ho.Box):
            g, R = coal.Box(*o.size), o.rotation
        elif isinstance(o, ho.Sphere):
            g, R = coal.Sphere(o.radius), np.eye(3)
        elif isinstance(o, ho.Cylinder):
            g, R = coal.Cylinder(o.radius, o.height), o.rotation
        else:
            raise NotImplementedError(type(o))
        go = pin.GeometryObject(
            f"obs_{o.name}", 0, 0, pin.SE3(R, np.asarray(o.center, dtype=float)), g
        )
        objs.append((gm.addGeometryObject(go), o.name))
    return objs


class CoalReference:
    """Coal distances on the URDF collision geometry: every robot geometry
    against every scene object (minus allowed contacts), and the geometry of
    the core's self pairs."""

    def __init__(self, robot, scene):
        self.robot = robot
        gm = robot.collision_model.copy()
        links = {}
        for k, go in enumerate(gm.geometryObjects):
            links[k] = str(robot.model.frames[go.parentFrame].name)
        n_robot = len(gm.geometryObjects)
        objs = add_scene_objects(gm, scene)
        gm.removeAllCollisionPairs()
        self.world_pairs, self.self_pairs = [], []
        allowed = set(scene.allowed_contacts)
        for k in range(n_robot):
            for j, name in objs:
                if (links[k], name) not in allowed:
                    self.world_pairs.append(len(gm.collisionPairs))
                    gm.addCollisionPair(pin.CollisionPair(k, j))
        names = robot.collision_links
        core_pairs = {
            frozenset((names[a], names[b])) for a, b in robot.collision_env(None).self_pairs
        }
        for a in range(n_robot):
            for b in range(a + 1, n_robot):
                if frozenset((links[a], links[b])) in core_pairs:
                    self.self_pairs.append(len(gm.collisionPairs))
                    gm.addCollisionPair(pin.CollisionPair(a, b))
        self.gm, self.gd = gm, pin.GeometryData(gm)
        self.data = robot.model.createData()

    def distances(self, q):
        """(min world distance, min self distance), metres (≤ 0 in contact)."""
        pin.computeDistances(self.robot.model, self.data, self.gm, self.gd, q)
        d = np.array([r.min_distance for r in self.gd.distanceResults])
        w = d[self.world_pairs].min() if self.world_pairs else math.inf
        s = d[self.self_pairs].min() if self.self_pairs else math.inf
        return float(w), float(s)

    def worst(self, Q, delta=0.0):
        """Smallest world distance over the rows of Q (m)."""
        return min(self.distances(q)[0] for q in Q)

    def dense(self, Q, dq_max=0.002):
        """Smallest world distance along the polyline Q sampled every ``dq_max`` rad."""
        worst = math.inf
        for a, b in zip(Q[:-1], Q[1:], strict=True):
            n = max(2, math.ceil(float(np.abs(b - a).max()) / dq_max) + 1)
            worst = min(worst, self.worst(a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)))
        return worst
