"""MoveIt messages as YAML: ``moveit_msgs/PlanningScene`` and ``MotionPlanRequest``.

:func:`scene_from_moveit` (also ``ho.Scene.from_moveit``) reads the world
collision objects of a planning scene — boxes (``dimensions: [x, y, z]``,
full sides), cylinders (``[height, radius]``, axis z), spheres
(``[radius]``) and meshes (``vertices`` / ``triangles``), each placed by its
``primitive_poses`` / ``mesh_poses`` (``position``, ``orientation`` as an
``[x, y, z, w]`` quaternion), relative to the object's ``pose`` when
present — and the allowed-collision-matrix entries between robot links and
world objects (as :attr:`Scene.allowed_contacts`). Frames: the robot base is
the world frame (objects must use it, or the empty / "world" frame id).

:func:`load_moveit_request` reads a motion plan request's start joint state
and joint-space goal constraints (:class:`MotionPlanRequest`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InvalidInputError

__all__ = ["MotionPlanRequest", "load_moveit_request", "scene_from_moveit", "acm_pairs"]

_WORLD_FRAMES = ("", "world", "/world", "panda_link0", "base_link", "map")


def _load(data: Any, what: str) -> Mapping:
    if isinstance(data, Mapping):
        return data
    if isinstance(data, (str, os.PathLike)):
        import yaml

        p = Path(data)
        try:
            text = p.read_text()
        except OSError as e:
            raise InvalidInputError(f"cannot read {what} file {p}: {e}") from None
        try:
            out = yaml.safe_load(text)
        except yaml.YAMLError as e:
            raise InvalidInputError(f"{p}: not valid YAML: {e}") from None
        if not isinstance(out, Mapping):
            raise InvalidInputError(f"{p}: a {what} must be a mapping")
        return out
    raise InvalidInputError(f"{what} must be a path or a mapping, got {type(data).__name__}")


def _quat_matrix(q: Any, where: str) -> np.ndarray:
    try:
        x, y, z, w = (float(v) for v in q)
    except (TypeError, ValueError):
        raise InvalidInputError(f"{where}: orientation must be [x, y, z, w], got {q!r}") from None
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not (math.isfinite(n) and abs(n - 1.0) < 1e-3):
        raise InvalidInputError(f"{where}: orientation must be a unit quaternion, got {q!r}")
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _pose(p: Any, where: str) -> np.ndarray:
    """4x4 transform of a geometry_msgs/Pose mapping (missing parts: identity)."""
    m = np.eye(4)
    if p is None:
        return m
    if not isinstance(p, Mapping):
        raise InvalidInputError(f"{where}: a pose must be a mapping, got {p!r}")
    pos = p.get("position", (0.0, 0.0, 0.0))
    if isinstance(pos, Mapping):
        pos = (pos.get("x", 0.0), pos.get("y", 0.0), pos.get("z", 0.0))
    ori = p.get("orientation", (0.0, 0.0, 0.0, 1.0))
    if isinstance(ori, Mapping):
        ori = (ori.get("x", 0.0), ori.get("y", 0.0), ori.get("z", 0.0), ori.get("w", 1.0))
    t = np.asarray(pos, dtype=np.float64)
    if t.shape != (3,) or not np.all(np.isfinite(t)):
        raise InvalidInputError(f"{where}: position must be 3 finite numbers, got {pos!r}")
    m[:3, :3] = _quat_matrix(ori, where)
    m[:3, 3] = t
    return m


def acm_pairs(data: Mapping) -> set[tuple[str, str]]:
    """Pairs (sorted) marked allowed in a scene's ``allowed_collision_matrix``."""
    acm = data.get("allowed_collision_matrix") or {}
    names = list(acm.get("entry_names") or [])
    rows = acm.get("entry_values") or []
    out: set[tuple[str, str]] = set()
    for i, row in enumerate(rows):
        vals = row.get("enabled") if isinstance(row, Mapping) else row
        for j, v in enumerate(vals or []):
            if v and i < len(names) and j < len(names) and i != j:
                a, b = sorted((str(names[i]), str(names[j])))
                out.add((a, b))
    return out


def scene_from_moveit(data: Any, *, base_dir: Any = None) -> Any:
    """A :class:`~hevc_otpa.Scene` from a ``moveit_msgs/PlanningScene`` (path or dict).

    Objects with several primitives become one scene object per primitive,
    named ``"<id>/<k>"``; a single primitive keeps the object's id. An ACM
    entry allowing a robot link to touch an object becomes an allowed
    contact with each of its primitives.
    """
    from .scene import Box, Cylinder, Mesh, Scene, Sphere, matrix_to_rpy

    d = _load(data, "planning scene")
    world = d.get("world") or {}
    objs = world.get("collision_objects") or []
    boxes, spheres, cylinders, meshes = [], [], [], []
    parts_of: dict[str, list[str]] = {}
    for n, o in enumerate(objs):
        if not isinstance(o, Mapping):
            raise InvalidInputError(f"world.collision_objects[{n}] must be a mapping")
        oid = str(o.get("id") or f"object{n}")
        where = f"collision object {oid!r}"
        frame = (
            (o.get("header") or {}).get("frame_id", "")
            if isinstance(o.get("header"), Mapping)
            else ""
        )
        if frame not in _WORLD_FRAMES:
            raise InvalidInputError(
                f"{where}: frame_id {frame!r} is not the robot base frame (only base-frame "
                "objects are supported)"
            )
        op = o.get("operation", 0) if not isinstance(o.get("operation"), Mapping) else 0
        if op not in (0, "ADD", "add"):
            continue  # REMOVE / APPEND / MOVE carry no new geometry here
        base = _pose(o.get("pose"), where) if "pose" in o else np.eye(4)
        prims = o.get("primitives") or []
        poses = o.get("primitive_poses") or []
        ms = o.get("meshes") or []
        mposes = o.get("mesh_poses") or []
        if len(prims) != len(poses) or len(ms) != len(mposes):
            raise InvalidInputError(f"{where}: every primitive and mesh needs a pose")
        count = len(prims) + len(ms)
        names = [oid] if count == 1 else [f"{oid}/{k}" for k in range(count)]
        parts_of[oid] = names
        for k, (p, pp) in enumerate(zip(prims, poses, strict=True)):
            w = f"{where} primitive {k}"
            T = base @ _pose(pp, w)
            kind = str(p.get("type", "")).lower()
            dims = [float(x) for x in (p.get("dimensions") or [])]
            c, rpy, name = tuple(T[:3, 3]), matrix_to_rpy(T[:3, :3]), names[k]
            if kind in ("box", "1"):
                if len(dims) != 3:
                    raise InvalidInputError(f"{w}: a box needs dimensions [x, y, z]")
                boxes.append(Box(center=c, size=dims, rpy=rpy, name=name))
            elif kind in ("sphere", "2"):
                if len(dims) != 1:
                    raise InvalidInputError(f"{w}: a sphere needs dimensions [radius]")
                spheres.append(Sphere(center=c, radius=dims[0], name=name))
            elif kind in ("cylinder", "3"):
                if len(dims) != 2:
                    raise InvalidInputError(f"{w}: a cylinder needs dimensions [height, radius]")
                cylinders.append(
                    Cylinder(center=c, radius=dims[1], height=dims[0], rpy=rpy, name=name)
                )
            else:
                raise InvalidInputError(
                    f"{w}: primitive type {p.get('type')!r} is not supported "
                    "(box, sphere, cylinder)"
                )
        for k, (m, mp) in enumerate(zip(ms, mposes, strict=True)):
            w = f"{where} mesh {k}"
            T = base @ _pose(mp, w)
            V = np.asarray(
                [[v["x"], v["y"], v["z"]] if isinstance(v, Mapping) else v for v in m["vertices"]],
                dtype=np.float64,
            )
            F = np.asarray(
                [t["vertex_indices"] if isinstance(t, Mapping) else t for t in m["triangles"]],
                dtype=np.int64,
            )
            meshes.append(Mesh.from_arrays(V, F, pose=T, name=names[len(prims) + k]))
    allowed = []
    for a, b in acm_pairs(d):
        for link, obj in ((a, b), (b, a)):
            if obj in parts_of and link not in parts_of:
                allowed += [(link, part) for part in parts_of[obj]]
    return Scene(
        boxes=boxes,
        spheres=spheres,
        cylinders=cylinders,
        meshes=meshes,
        allowed_contacts=allowed,
    )


@dataclass(frozen=True)
class MotionPlanRequest:
    """The parts of a ``moveit_msgs/MotionPlanRequest`` a joint-space problem needs.

    Attributes
    ----------
    start : dict of str to float
        Start joint positions (rad or m), by joint name.
    goal : dict of str to float
        Goal joint positions from ``goal_constraints[0].joint_constraints``.
    group : str
        Planning group name.
    planner_id : str
    allowed_planning_time : float
        Seconds.
    """

    start: dict[str, float]
    goal: dict[str, float]
    group: str = ""
    planner_id: str = ""
    allowed_planning_time: float = 0.0
    extra: dict[str, Any] = field(default_factory=dict, repr=False)

    def _q(self, robot: Any, values: Mapping[str, float], what: str) -> np.ndarray:
        missing = [n for n in robot.joint_names if n not in values]
        if missing:
            raise InvalidInputError(f"the request's {what} has no value for joints {missing}")
        return np.array([float(values[n]) for n in robot.joint_names])

    def start_q(self, robot: Any) -> np.ndarray:
        """The start configuration in ``robot``'s joint order (extra joints, e.g.
        locked fingers, are ignored)."""
        return self._q(robot, self.start, "start state")

    def goal_q(self, robot: Any) -> np.ndarray:
        """The goal configuration in ``robot``'s joint order."""
        return self._q(robot, self.goal, "goal")


def load_moveit_request(data: Any) -> MotionPlanRequest:
    """Read a ``MotionPlanRequest`` (path or dict) with a joint-space goal."""
    d = _load(data, "motion plan request")
    js = (d.get("start_state") or {}).get("joint_state") or {}
    names, pos = js.get("name") or [], js.get("position") or []
    if len(names) != len(pos):
        raise InvalidInputError("start_state.joint_state: name and position differ in length")
    start = {str(n): float(p) for n, p in zip(names, pos, strict=True)}
    goals = d.get("goal_constraints") or []
    if not goals or not (goals[0].get("joint_constraints")):
        raise InvalidInputError(
            "goal_constraints[0].joint_constraints is missing: only joint-space goals are read"
        )
    goal = {str(c["joint_name"]): float(c["position"]) for c in goals[0]["joint_constraints"]}
    for k, v in {**start, **goal}.items():
        if not math.isfinite(v):
            raise InvalidInputError(f"joint {k!r} has a non-finite position {v}")
    return MotionPlanRequest(
        start=start,
        goal=goal,
        group=str(d.get("group_name", "")),
        planner_id=str(d.get("planner_id", "")),
        allowed_planning_time=float(d.get("allowed_planning_time", 0.0) or 0.0),
    )
