"""hevc_otpa — certified-clearance trajectory planning (HEVC-OTPA).

``import hevc_otpa as ho`` is light: the arm stages (Pinocchio, TOPP-RA,
Clarabel, OMPL) and plotting are imported on first use.
"""

from __future__ import annotations

from importlib import import_module

from . import maps, reference
from ._core import __version__
from .errors import (
    InvalidInputError,
    NoPathError,
    PlanningError,
    RetimingError,
    SearchLimitError,
    SmoothingError,
    UnrepresentablePathError,
)
from .grid import OccupancyGrid, edt
from .planning import PlanResult, Weights, plan, plan_many

_LAZY = {
    # name: (module, attribute)
    "Robot": ("robot", "Robot"),
    "IKResult": ("ik", "IKResult"),
    "IKConfig": ("ik", "IKConfig"),
    "Scene": ("scene", "Scene"),
    "Box": ("scene", "Box"),
    "Sphere": ("scene", "Sphere"),
    "Cylinder": ("scene", "Cylinder"),
    "Capsule": ("scene", "Capsule"),
    "World": ("world", "World"),
    "load_moveit_request": ("moveit", "load_moveit_request"),
    "MotionPlanRequest": ("moveit", "MotionPlanRequest"),
    "Mesh": ("scene", "Mesh"),
    "workspace_to_joint_path": ("jointpath", "workspace_to_joint_path"),
    "JointPath": ("jointpath", "JointPath"),
    "plan_joint": ("jointpath", "plan_joint"),
    "IKError": ("jointpath", "IKError"),
    "JointPathError": ("jointpath", "JointPathError"),
    "smooth": ("smoothing", "smooth"),
    "retime": ("retiming", "retime"),
    "Trajectory": ("trajectory", "Trajectory"),
    "ComputedTorque": ("control", "ComputedTorque"),
    "track": ("control", "track"),
    "TrackingResult": ("control", "TrackingResult"),
    "plan_trajectory": ("pipeline", "plan_trajectory"),
    "sim": ("sim", None),
    "reproduce": ("reproduction", "reproduce"),
    "bench": ("bench", None),
    "motionbenchmaker": ("motionbenchmaker", None),
    "arm_sim": ("arm_sim", None),
    "execute": ("arm_sim.execute", "execute"),
    "Execution": ("arm_sim.execute", "Execution"),
    "arm_success_rate": ("arm_sim.workload", "arm_success_rate"),
    "MovingObstacle": ("arm_sim.obstacles", "MovingObstacle"),
    "ConstantVelocity": ("arm_sim.obstacles", "ConstantVelocity"),
    "Waypoints": ("arm_sim.obstacles", "Waypoints"),
    "RandomWalk": ("arm_sim.obstacles", "RandomWalk"),
}

__all__ = [
    "__version__",
    "InvalidInputError",
    "NoPathError",
    "OccupancyGrid",
    "PlanResult",
    "PlanningError",
    "RetimingError",
    "SearchLimitError",
    "UnrepresentablePathError",
    "SmoothingError",
    "Weights",
    "edt",
    "maps",
    "plan",
    "plan_many",
    "reference",
    *_LAZY,
]


def __getattr__(name: str):
    if name in _LAZY:
        module, attr = _LAZY[name]
        mod = import_module(f".{module}", __name__)
        value = mod if attr is None else getattr(mod, attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'hevc_otpa' has no attribute {name!r}")
