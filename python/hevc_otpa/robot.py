"""Robot arms: a Pinocchio model, its limits, forward kinematics and Jacobians.

:class:`Robot` wraps a (possibly reduced) Pinocchio ``Model`` with a reusable
``Data`` workspace, the collision ``GeometryModel``, the end-effector frame and
the joint limits read from the URDF. Every kinematic quantity is computed by
Pinocchio; this module only loads models, validates inputs and converts
results to numpy arrays.

Conventions
-----------
- Configurations ``q`` are ``(nq,) float64`` arrays in radians (revolute
  joints) or metres (prismatic joints), ordered like :attr:`Robot.joint_names`.
  Every joint of a :class:`Robot` has one degree of freedom, so ``nq == nv``.
- Poses are ``(4, 4) float64`` homogeneous transforms from the frame to the
  world (robot base) frame; positions are metres.
- Jacobians are ``(6, nv) float64``: rows 0-2 linear velocity (m/s per joint
  unit), rows 3-5 angular velocity (rad/s per joint unit).

URDF ``continuous`` joints (Pinocchio represents them by ``(cos, sin)``, so
``nq != nv``) are converted to revolute joints with infinite position limits
by :meth:`Robot.from_urdf` (``continuous="revolute"``, the default) or
rejected (``continuous="error"``). Neither the Panda nor the UR5 of
``example-robot-data`` has one: the Panda's joints are revolute with URDF
limits and its two finger joints are prismatic (locked here); the UR5's six
joints are revolute with ±2π limits (±π for the elbow).
"""

from __future__ import annotations

import importlib.metadata
import math
import os
import sys
import weakref
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from . import _core
from .errors import InvalidInputError

if TYPE_CHECKING:  # pragma: no cover
    from .ik import IKResult

__all__ = [
    "ERD_ENV_VAR",
    "Robot",
    "RobotDataNotFoundError",
    "example_robot_data_dir",
]

#: Environment variable that overrides where ``example-robot-data``'s
#: ``robots/`` folder is looked for (the name the upstream loader uses).
ERD_ENV_VAR = "EXAMPLE_ROBOT_DATA_MODEL_DIR"

_REFERENCE_FRAMES = {
    "LOCAL": pin.ReferenceFrame.LOCAL,
    "WORLD": pin.ReferenceFrame.WORLD,
    "LOCAL_WORLD_ALIGNED": pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
}

# SRDF group states tried, in order, for the "ready" configuration.
_READY_STATE_NAMES = ("ready", "default", "home", "neutral", "zero")

# A common UR "home": shoulder lifted, elbow bent, wrist down (away from the
# straight-arm singularity at q = 0, which the middle of the UR limits is).
_UR_HOME = (0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0)


class RobotDataNotFoundError(FileNotFoundError):
    """The ``example-robot-data`` files (URDF/SRDF/meshes) could not be found."""


@dataclass(frozen=True)
class _ERDEntry:
    urdf: str  # relative to the robots/ folder
    srdf: str | None
    ee_frame: str | None
    locked: tuple[str, ...] = ()
    ready: tuple[float, ...] | None = None


_PANDA_FINGERS = ("panda_finger_joint1", "panda_finger_joint2")

# Robots of example-robot-data with a known end effector. Others load through
# the generic ``<name>_description/urdf/<name>.urdf`` search.
_ERD_ROBOTS: dict[str, _ERDEntry] = {
    "panda": _ERDEntry(
        "panda_description/urdf/panda.urdf",
        "panda_description/srdf/panda.srdf",
        "panda_hand_tcp",
        _PANDA_FINGERS,
    ),
    # Same kinematics; collision geometry made of spheres and cylinders.
    "panda_collision": _ERDEntry(
        "panda_description/urdf/panda_collision.urdf",
        "panda_description/srdf/panda.srdf",
        "panda_hand_tcp",
        _PANDA_FINGERS,
    ),
    "ur3": _ERDEntry("ur_description/urdf/ur3_robot.urdf", None, "tool0", (), _UR_HOME),
    "ur5": _ERDEntry(
        "ur_description/urdf/ur5_robot.urdf", "ur_description/srdf/ur5.srdf", "tool0", (), _UR_HOME
    ),
    "ur10": _ERDEntry("ur_description/urdf/ur10_robot.urdf", None, "tool0", (), _UR_HOME),
    "ur3_limited": _ERDEntry(
        "ur_description/urdf/ur3_joint_limited_robot.urdf", None, "tool0", (), _UR_HOME
    ),
    "ur5_limited": _ERDEntry(
        "ur_description/urdf/ur5_joint_limited_robot.urdf",
        "ur_description/srdf/ur5_joint_limited_robot.srdf",
        "tool0",
        (),
        _UR_HOME,
    ),
    "ur10_limited": _ERDEntry(
        "ur_description/urdf/ur10_joint_limited_robot.urdf", None, "tool0", (), _UR_HOME
    ),
}


# --------------------------------------------------------------------------
# Locating example-robot-data
# --------------------------------------------------------------------------


def _is_robots_dir(path: Path) -> bool:
    try:
        return path.is_dir() and any(path.glob("*_description"))
    except OSError:
        return False


def example_robot_data_dir() -> Path:
    """The ``robots/`` folder of the installed ``example-robot-data`` package.

    The PyPI wheel ships only data, under
    ``<site-packages>/cmeel.prefix/share/example-robot-data/robots/``. It is
    looked for, in order, in ``$EXAMPLE_ROBOT_DATA_MODEL_DIR``, the files
    recorded by the installed distribution (``importlib.metadata``), the
    ``cmeel.prefix`` of every ``sys.path`` entry, and ``<prefix>/share`` of
    ``sys.prefix``, ``sys.base_prefix`` and ``/opt/openrobots``.

    Returns
    -------
    pathlib.Path
        Absolute path of the ``robots`` folder; URDF ``package://`` URIs
        resolve against its grandparent (the ``share`` folder).

    Raises
    ------
    RobotDataNotFoundError
        If none of the candidate folders exists.
    """
    candidates: list[Path] = []
    env = os.environ.get(ERD_ENV_VAR)
    if env:
        candidates.append(Path(env))
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        dist = None
    if dist is not None:
        for f in dist.files or ():
            parts = Path(str(f)).parts
            if "example-robot-data" in parts and "robots" in parts:
                i = parts.index("example-robot-data")
                candidates.append(Path(str(dist.locate_file(Path(*parts[: i + 1])))) / "robots")
                break
    for entry in sys.path:
        if entry:
            candidates.append(
                Path(entry) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
            )
    for prefix in dict.fromkeys((sys.prefix, sys.base_prefix, "/opt/openrobots", "/usr/local")):
        candidates.append(Path(prefix) / "share" / "example-robot-data" / "robots")
    for c in candidates:
        if _is_robots_dir(c):
            return c.resolve()
    searched = "\n  ".join(str(c) for c in dict.fromkeys(candidates))
    raise RobotDataNotFoundError(
        "example-robot-data not found: install it with `pip install example-robot-data` "
        f"(it provides <site-packages>/cmeel.prefix/share/example-robot-data/robots) or set "
        f"${ERD_ENV_VAR} to its robots/ folder. Searched:\n  {searched}"
    )


# --------------------------------------------------------------------------
# Input validation
# --------------------------------------------------------------------------


def _as_vector(x: Any, n: int, name: str) -> np.ndarray:
    """``x`` as a finite ``(n,) float64`` array, or InvalidInputError naming ``name``."""
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(
            f"{name} must be a numeric array of shape ({n},), got {type(x).__name__}"
        ) from exc
    if a.shape != (n,):
        raise InvalidInputError(f"{name} must have shape ({n},), got shape {a.shape}")
    if not np.isfinite(a).all():
        raise InvalidInputError(f"{name} must be finite, got {a.tolist()}")
    return a


# --------------------------------------------------------------------------
# URDF / SRDF helpers
# --------------------------------------------------------------------------


def _q(x: Any) -> np.ndarray:
    """``x`` as a float64 array for the core, which checks its length and finiteness."""
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"a configuration must be numeric, got {type(x).__name__}") from exc
    if a.ndim != 1:
        raise InvalidInputError(f"a configuration must be a 1-D array, got shape {a.shape}")
    return a


def _as_rows(Q: Any, n: int) -> np.ndarray:
    """Q as a C-contiguous (N, n) float64 array."""
    try:
        A = np.asarray(Q, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidInputError(f"configurations must be numbers, got {type(Q).__name__}") from None
    A = np.atleast_2d(A)
    if A.ndim != 2 or A.shape[1] != n:
        raise InvalidInputError(f"configurations must have shape (N, {n}), got {np.shape(Q)}")
    return np.ascontiguousarray(A)


def _convert_continuous(xml: str) -> tuple[str, list[str]]:
    """Rewrite URDF ``continuous`` joints as ``revolute``; return the new XML and their names."""
    root = ET.fromstring(xml)
    names = []
    for joint in root.iter("joint"):
        if joint.get("type") == "continuous":
            names.append(joint.get("name", "?"))
            joint.set("type", "revolute")
            limit = joint.find("limit")
            if limit is None:
                limit = ET.SubElement(joint, "limit")
                limit.set("effort", "0")
                limit.set("velocity", "0")
            # Placeholder bounds: replaced by ±inf once the model is built.
            limit.set("lower", str(-math.pi))
            limit.set("upper", str(math.pi))
    if not names:
        return xml, names
    return ET.tostring(root, encoding="unicode"), names


def _continuous_joint_names(xml: str) -> list[str]:
    root = ET.fromstring(xml)
    return [j.get("name", "?") for j in root.iter("joint") if j.get("type") == "continuous"]


def _srdf_states(srdf_xml: str) -> dict[str, dict[str, float]]:
    """SRDF ``group_state`` name -> {joint name: value} (first ``value`` of each joint)."""
    states: dict[str, dict[str, float]] = {}
    root = ET.fromstring(srdf_xml)
    for gs in root.iter("group_state"):
        values = {}
        for j in gs.iter("joint"):
            name, value = j.get("name"), j.get("value")
            if name is not None and value is not None:
                values[name] = float(value.split()[0])
        states.setdefault(gs.get("name", ""), {}).update(values)
    return states


def _srdf_end_effector(srdf_xml: str) -> str | None:
    root = ET.fromstring(srdf_xml)
    for ee in root.iter("end_effector"):
        link = ee.get("parent_link")
        if link:
            return link
    return None


def _pick_state(states: Mapping[str, Mapping[str, float]]) -> Mapping[str, float] | None:
    for name in _READY_STATE_NAMES:
        if name in states:
            return states[name]
    return next(iter(states.values()), None)


def _joint_kind(jmodel: Any) -> str:
    """'revolute', 'prismatic' or 'other' for a Pinocchio joint model."""
    short = jmodel.shortname()
    if short.startswith(("JointModelR", "JointModelSpherical")):
        return "revolute"
    if short.startswith("JointModelP"):
        return "prismatic"
    return "other"


def _middle(lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Middle of the limits; where a bound is infinite, 0 projected into the limits."""
    lower = np.asarray(lower, dtype=np.float64)
    upper = np.asarray(upper, dtype=np.float64)
    finite = np.isfinite(lower) & np.isfinite(upper)
    mid = 0.5 * (np.where(finite, lower, 0.0) + np.where(finite, upper, 0.0))
    return np.where(finite, mid, np.clip(0.0, lower, upper))


# --------------------------------------------------------------------------
# Robot
# --------------------------------------------------------------------------


class Robot:
    """A serial (or tree) arm of 1-DoF joints, backed by a Pinocchio model.

    Build one with :meth:`panda`, :meth:`ur5`, :meth:`from_example_robot_data`,
    :meth:`from_urdf` or :meth:`planar`; the constructor takes an existing
    Pinocchio model.

    Parameters
    ----------
    model : pinocchio.Model
        Kinematic/dynamic model; every joint must have ``nq == nv == 1``.
    collision_model : pinocchio.GeometryModel, optional
        Collision geometry attached to ``model`` (empty if omitted).
    ee_frame : str
        Name of the end-effector frame of ``model``.
    name : str
        Label used in ``repr`` and benchmark tables.
    srdf_path, urdf_path : path-like, optional
        Where the model came from (informational).
    ready : (nq,) array-like, optional
        A "ready" configuration; defaults to the middle of the limits
        (0 for unbounded joints). Must lie inside the limits.

    Attributes
    ----------
    model : pinocchio.Model
        The (reduced) model; ``model.nq == model.nv``.
    data : pinocchio.Data
        Reusable workspace for ``model``. The kinematics methods and the IK
        write into it, so a ``Robot`` is not thread-safe: use :meth:`copy`
        per thread.
    collision_model : pinocchio.GeometryModel
        Collision geometry (SRDF-disabled pairs removed when an SRDF was given).
    ee_frame : str
        End-effector frame name; ``ee_frame_id`` its Pinocchio frame index.
    nq, nv : int
        Configuration and velocity dimensions (equal).
    joint_names : list of str
        Names of the joints, in configuration order.
    lower, upper : (nq,) float64
        Position limits from the URDF, rad or m (±inf for converted
        continuous joints). Read-only arrays.
    velocity_limit : (nv,) float64
        Maximum joint speed from the URDF, rad/s or m/s.
    effort_limit : (nv,) float64
        Maximum joint effort from the URDF, N·m or N.
    is_revolute : (nq,) bool
        True for angular coordinates (revolute, converted continuous).
    ready : (nq,) float64
        SRDF ready/default state (Panda: ``[0, -π/4, 0, -3π/4, 0, π/2, π/4]``),
        a robot-specific home (UR: ``[0, -π/2, π/2, -π/2, -π/2, 0]``) or the
        middle of the limits.
    srdf_path, urdf_path : pathlib.Path or None
        Source files.
    reach : float
        Upper bound (m) on the distance from :attr:`reach_center` to the
        end-effector frame origin over all configurations (inf if unknown).
    reach_center : (3,) float64
        World position of the first joint of the end-effector chain.
    """

    def __init__(
        self,
        model: pin.Model,
        collision_model: pin.GeometryModel | None = None,
        *,
        ee_frame: str,
        name: str = "robot",
        srdf_path: str | os.PathLike[str] | None = None,
        urdf_path: str | os.PathLike[str] | None = None,
        ready: Any = None,
    ) -> None:
        for j in range(1, model.njoints):
            if model.nqs[j] != 1 or model.nvs[j] != 1:
                raise InvalidInputError(
                    f"joint {model.names[j]!r} ({model.joints[j].shortname()}) has "
                    f"nq={model.nqs[j]}, nv={model.nvs[j]}: Robot supports 1-DoF joints only "
                    "(revolute, prismatic; URDF continuous joints are converted by from_urdf)"
                )
        if not isinstance(ee_frame, str) or not model.existFrame(ee_frame):
            names = [f.name for f in model.frames]
            raise InvalidInputError(
                f"ee_frame {ee_frame!r} is not a frame of model {model.name!r}; "
                f"last frames are {names[-8:]}"
            )
        self.model = model
        self.data = model.createData()
        self.collision_model = (
            collision_model if collision_model is not None else pin.GeometryModel()
        )
        self.name = name
        self.ee_frame = ee_frame
        self.ee_frame_id = int(model.getFrameId(ee_frame))
        self.nq = int(model.nq)
        self.nv = int(model.nv)
        self.joint_names = [str(model.names[j]) for j in range(1, model.njoints)]
        self.srdf_path = Path(srdf_path) if srdf_path is not None else None
        self.urdf_path = Path(urdf_path) if urdf_path is not None else None
        self.lower = self._frozen(model.lowerPositionLimit)
        self.upper = self._frozen(model.upperPositionLimit)
        self.velocity_limit = self._frozen(model.velocityLimit)
        self.effort_limit = self._frozen(model.effortLimit)
        if np.any(self.lower > self.upper):
            bad = [
                n
                for n, lo, hi in zip(self.joint_names, self.lower, self.upper, strict=True)
                if lo > hi
            ]
            raise InvalidInputError(f"model has lower > upper position limits for joints {bad}")
        kinds = [_joint_kind(model.joints[j]) for j in range(1, model.njoints)]
        self.is_revolute = self._frozen(np.array([k == "revolute" for k in kinds], dtype=bool))
        if ready is None:
            ready_q = _middle(self.lower, self.upper)
        else:
            ready_q = _as_vector(ready, self.nq, "ready")
            if not self.within_limits(ready_q):
                raise InvalidInputError(
                    f"ready must lie inside the joint limits, got {ready_q.tolist()}"
                )
        self.ready = self._frozen(ready_q)
        self.reach_center, self.reach = self._reach_bound()
        self._ik_cache: dict[Any, Any] = {}

    @staticmethod
    def _frozen(a: Any) -> np.ndarray:
        out = np.array(a, copy=True)
        if out.dtype != bool:
            out = out.astype(np.float64)
        out.flags.writeable = False
        return out

    def _reach_bound(self) -> tuple[np.ndarray, float]:
        """(centre, radius) of a sphere containing every reachable ee-frame origin."""
        m = self.model
        frame = m.frames[self.ee_frame_id]
        chain = [j for j in m.supports[frame.parentJoint] if j != 0]
        if not chain:
            p = frame.placement.translation.copy()
            return p, 0.0
        first = chain[0]
        if m.parents[first] != 0:
            return np.zeros(3), math.inf
        center = np.array(m.jointPlacements[first].translation, dtype=np.float64)
        reach = float(np.linalg.norm(frame.placement.translation))
        for j in chain:
            if j != first:
                reach += float(np.linalg.norm(m.jointPlacements[j].translation))
            kind = _joint_kind(m.joints[j])
            if kind == "prismatic":
                i = m.idx_qs[j]
                reach += float(max(abs(m.lowerPositionLimit[i]), abs(m.upperPositionLimit[i])))
            elif kind != "revolute":
                return center, math.inf
        return center, reach

    # ------------------------------------------------------------------
    # Constructors
    # ------------------------------------------------------------------

    @classmethod
    def panda(cls, *, fingers: float | None = None, load_geometry: bool = True) -> Robot:
        """Franka Emika Panda from ``example-robot-data``, fingers locked.

        7 revolute joints; end effector ``panda_hand_tcp`` (between the
        fingertips); ready pose ``[0, -π/4, 0, -3π/4, 0, π/2, π/4]`` from
        the SRDF. The two prismatic finger joints are removed with
        ``pin.buildReducedModel``, each at ``fingers`` metres from the hand's
        centre plane (0 to 0.04; default: the SRDF's opening), so the gap
        between the fingers is ``2 * fingers``.
        """
        locked = None
        if fingers is not None:
            f = float(fingers)
            if not (math.isfinite(f) and 0.0 <= f <= 0.04):
                raise InvalidInputError(
                    f"fingers must be an opening per finger in [0, 0.04] m, got {fingers!r}"
                )
            locked = {name: f for name in _PANDA_FINGERS}
        return cls.from_example_robot_data(
            "panda", locked_joints=locked, load_geometry=load_geometry
        )

    @classmethod
    def ur5(cls, *, load_geometry: bool = True) -> Robot:
        """Universal Robots UR5 from ``example-robot-data`` (``ur5_robot.urdf``).

        6 revolute joints, limits ±2π (elbow ±π); end effector ``tool0``
        (the flange). The SRDF has no group state, so :attr:`ready` is the
        usual UR home ``[0, -π/2, π/2, -π/2, -π/2, 0]`` (the middle of the
        limits, q = 0, is the straight-arm singularity).
        """
        return cls.from_example_robot_data("ur5", load_geometry=load_geometry)

    @classmethod
    def from_example_robot_data(
        cls,
        name: str,
        *,
        ee_frame: str | None = None,
        locked_joints: Sequence[str] | Mapping[str, float] | None = None,
        load_geometry: bool = True,
    ) -> Robot:
        """Load a robot shipped by ``example-robot-data``.

        Parameters
        ----------
        name : str
            ``"panda"``, ``"panda_collision"`` (sphere/cylinder collision
            geometry), ``"ur3"``, ``"ur5"``, ``"ur10"``, ``"ur3_limited"``,
            ``"ur5_limited"``, ``"ur10_limited"``, or any ``<name>`` with a
            ``<something>_description/urdf/<name>.urdf`` file (e.g.
            ``"xarm7"``, ``"z1"``, ``"so100"``).
        ee_frame : str, optional
            Overrides the end-effector frame (default: the table's frame,
            else the SRDF end effector, else the most distal frame).
        locked_joints : list of names or {name: value}, optional
            Overrides the joints to lock (default: the table's, e.g. the Panda
            fingers).
        load_geometry : bool
            Load the collision meshes (a few ms); otherwise an empty model.

        Raises
        ------
        RobotDataNotFoundError
            If ``example-robot-data`` is not installed.
        ValueError
            If ``name`` is unknown.
        """
        robots = example_robot_data_dir()
        entry = _ERD_ROBOTS.get(name)
        if entry is None:
            urdfs = sorted(robots.glob(f"*_description/urdf/{name}.urdf"))
            if not urdfs:
                known = sorted(
                    set(_ERD_ROBOTS) | {p.stem for p in robots.glob("*_description/urdf/*.urdf")}
                )
                raise InvalidInputError(
                    f"name {name!r} is not an example-robot-data robot; known: {known}"
                )
            urdf = urdfs[0]
            srdfs = sorted(urdf.parent.parent.glob(f"srdf/{name}.srdf"))
            entry = _ERDEntry(
                str(urdf.relative_to(robots)),
                str(srdfs[0].relative_to(robots)) if srdfs else None,
                None,
            )
        locked = entry.locked if locked_joints is None else locked_joints
        return cls.from_urdf(
            robots / entry.urdf,
            ee_frame=ee_frame or entry.ee_frame,
            package_dirs=[robots.parent.parent],
            srdf=(robots / entry.srdf) if entry.srdf else None,
            locked_joints=locked,
            name=name,
            ready=entry.ready,
            load_geometry=load_geometry,
        )

    @classmethod
    def from_urdf(
        cls,
        path: str | os.PathLike[str],
        ee_frame: str | None = None,
        package_dirs: Sequence[str | os.PathLike[str]] | None = None,
        srdf: str | os.PathLike[str] | None = None,
        locked_joints: Sequence[str] | Mapping[str, float] | None = None,
        *,
        name: str | None = None,
        ready: Any = None,
        load_geometry: bool = True,
        continuous: str = "revolute",
    ) -> Robot:
        """Load a robot from a URDF file (and optionally its SRDF).

        Parameters
        ----------
        path : path-like
            The URDF file.
        ee_frame : str, optional
            End-effector frame name; default: the SRDF ``end_effector``
            parent link, else the most distal frame of the model.
        package_dirs : list of path-like, optional
            Folders against which ``package://`` mesh URIs resolve. The URDF's
            folder and, when installed, ``example-robot-data``'s ``share``
            folder are always appended.
        srdf : path-like, optional
            SRDF file: its ``group_state`` ``ready``/``default``/``home``
            gives :attr:`ready` and the locked joints' values, its
            ``disable_collisions`` entries are removed from the collision pairs.
        locked_joints : list of names or {name: value}, optional
            Joints removed with ``pin.buildReducedModel``. Without values,
            a joint is locked at its SRDF state value, else at 0 projected
            into its limits.
        name : str, optional
            Label (default: the URDF robot name).
        ready : (nq,) array-like, optional
            Overrides the SRDF ready state (for the reduced model).
        load_geometry : bool
            Load the collision geometry.
        continuous : {"revolute", "error"}
            What to do with URDF ``continuous`` joints: convert them into
            revolute joints with infinite limits (IK unwraps them toward the
            seed), or raise ``ValueError``.

        Raises
        ------
        FileNotFoundError
            If ``path`` or ``srdf`` does not exist.
        ValueError
            Unknown ``ee_frame``/locked joint, ``continuous`` joints with
            ``continuous="error"``, or joints with more than one DoF.
        """
        urdf_path = Path(path)
        if not urdf_path.is_file():
            raise FileNotFoundError(f"path: URDF file {str(urdf_path)!r} does not exist")
        if continuous not in ("revolute", "error"):
            raise InvalidInputError(f"continuous must be 'revolute' or 'error', got {continuous!r}")
        xml = urdf_path.read_text()
        if continuous == "error":
            names = _continuous_joint_names(xml)
            if names:
                raise InvalidInputError(
                    f"URDF {urdf_path.name!r} has continuous joints {names} (cos/sin "
                    "representation, nq != nv); pass continuous='revolute' to convert them"
                )
            converted: list[str] = []
        else:
            xml, converted = _convert_continuous(xml)

        dirs = [str(Path(d)) for d in (package_dirs or ())]
        dirs.append(str(urdf_path.resolve().parent))
        try:
            dirs.append(str(example_robot_data_dir().parent.parent))
        except RobotDataNotFoundError:
            pass

        model = pin.buildModelFromXML(xml)
        for jname in converted:
            i = model.idx_qs[model.getJointId(jname)]
            model.lowerPositionLimit[i] = -math.inf
            model.upperPositionLimit[i] = math.inf
        if load_geometry:
            geom = pin.buildGeomFromUrdfString(
                model, xml, pin.GeometryType.COLLISION, package_dirs=dirs
            )
        else:
            geom = pin.GeometryModel()

        srdf_path = None
        srdf_xml = None
        state: Mapping[str, float] = {}
        srdf_ee = None
        if srdf is not None:
            srdf_path = Path(srdf)
            if not srdf_path.is_file():
                raise FileNotFoundError(f"srdf: SRDF file {str(srdf_path)!r} does not exist")
            srdf_xml = srdf_path.read_text()
            state = _pick_state(_srdf_states(srdf_xml)) or {}
            srdf_ee = _srdf_end_effector(srdf_xml)

        # Reference configuration of the full model (used for the locked
        # joints): the SRDF state, else Pinocchio's neutral, inside the limits.
        q_ref = pin.neutral(model)
        for j in range(1, model.njoints):
            if model.nqs[j] == 1:
                i = model.idx_qs[j]
                v = state.get(model.names[j], q_ref[i])
                q_ref[i] = min(max(v, model.lowerPositionLimit[i]), model.upperPositionLimit[i])

        lock_ids = []
        if locked_joints:
            values = locked_joints if isinstance(locked_joints, Mapping) else {}
            for jname in locked_joints:
                if not model.existJointName(jname):
                    raise InvalidInputError(
                        f"locked_joints: {jname!r} is not a joint of {model.name!r}; "
                        f"joints are {[str(n) for n in model.names[1:]]}"
                    )
                jid = model.getJointId(jname)
                if jname in values:
                    if model.nqs[jid] != 1:
                        raise InvalidInputError(
                            f"locked_joints: {jname!r} has {model.nqs[jid]} coordinates; "
                            "lock it without a value"
                        )
                    q_ref[model.idx_qs[jid]] = float(values[jname])
                lock_ids.append(jid)
        if lock_ids:
            model, geom = pin.buildReducedModel(model, geom, lock_ids, q_ref)

        geom.addAllCollisionPairs()
        if srdf_xml is not None and load_geometry:
            pin.removeCollisionPairsFromXML(model, geom, srdf_xml, False)

        if ee_frame is None:
            if srdf_ee is not None and model.existFrame(srdf_ee):
                ee_frame = srdf_ee
            else:
                ee_frame = cls._most_distal_frame(model)
        if ready is None and state:
            r = _middle(np.asarray(model.lowerPositionLimit), np.asarray(model.upperPositionLimit))
            hit = False
            for j in range(1, model.njoints):
                if model.nqs[j] == 1 and model.names[j] in state:
                    r[model.idx_qs[j]] = state[model.names[j]]
                    hit = True
            if hit:
                ready = np.clip(r, model.lowerPositionLimit, model.upperPositionLimit)
        return cls(
            model,
            geom,
            ee_frame=ee_frame,
            name=name or str(model.name),
            srdf_path=srdf_path.resolve() if srdf_path is not None else None,
            urdf_path=urdf_path.resolve(),
            ready=ready,
        )

    @staticmethod
    def _most_distal_frame(model: pin.Model) -> str:
        depth = [len(model.supports[f.parentJoint]) for f in model.frames]
        best = max(range(len(depth)), key=lambda i: (depth[i], i))
        return str(model.frames[best].name)

    @classmethod
    def planar(
        cls,
        lengths: Sequence[float],
        masses: Sequence[float] | None = None,
        *,
        lower: float | Sequence[float] = -math.pi,
        upper: float | Sequence[float] = math.pi,
        velocity_limit: float | Sequence[float] = 2.0,
        effort_limit: float | Sequence[float] = 50.0,
        mass_model: str = "rod",
        name: str | None = None,
    ) -> Robot:
        """A planar chain of revolute-Z joints in the world XY plane.

        Joint 1 is at the origin; joint i+1 sits ``lengths[i]`` metres along
        the x axis of link i; the end-effector frame ``"ee"`` is at the tip
        of the last link. At ``q`` the tip is at
        ``x = Σ L_i cos(q_1 + … + q_i)``, ``y = Σ L_i sin(q_1 + … + q_i)``,
        ``z = 0``. Gravity (Pinocchio's default −z) is normal to the plane,
        so it produces no joint torque (a horizontal arm).

        Parameters
        ----------
        lengths : sequence of float
            Link lengths, metres (> 0).
        masses : sequence of float, optional
            Link masses, kg (> 0; default 1 kg each).
        lower, upper : float or sequence
            Position limits, rad (default ±π).
        velocity_limit, effort_limit : float or sequence
            rad/s and N·m.
        mass_model : {"rod", "point"}
            ``"rod"``: uniform thin rod (centre of mass at L/2, inertia
            m L²/12 about its centre); ``"point"``: point mass at the tip.
        """
        lengths_a = np.asarray(lengths, dtype=np.float64).reshape(-1)
        n = lengths_a.size
        if n == 0 or not np.all(np.isfinite(lengths_a)) or np.any(lengths_a <= 0):
            raise InvalidInputError(f"lengths must be positive and finite, got {lengths!r}")
        masses_a = (
            np.ones(n) if masses is None else np.asarray(masses, dtype=np.float64).reshape(-1)
        )
        if masses_a.shape != (n,) or not np.all(np.isfinite(masses_a)) or np.any(masses_a <= 0):
            raise InvalidInputError(f"masses must be {n} positive finite values, got {masses!r}")
        if mass_model not in ("rod", "point"):
            raise InvalidInputError(f"mass_model must be 'rod' or 'point', got {mass_model!r}")

        def per_joint(v: float | Sequence[float], arg: str) -> np.ndarray:
            a = np.broadcast_to(np.asarray(v, dtype=np.float64), (n,)).copy()
            if not np.all(~np.isnan(a)):
                raise InvalidInputError(f"{arg} must not contain NaN, got {v!r}")
            return a

        lo, hi = per_joint(lower, "lower"), per_joint(upper, "upper")
        vmax, emax = (
            per_joint(velocity_limit, "velocity_limit"),
            per_joint(effort_limit, "effort_limit"),
        )
        if np.any(lo >= hi):
            raise InvalidInputError(f"lower must be < upper, got {lo.tolist()} / {hi.tolist()}")

        model = pin.Model()
        model.name = name or f"planar{n}"
        parent, prev_frame = 0, 0
        for i in range(n):
            offset = pin.SE3(np.eye(3), np.array([lengths_a[i - 1] if i else 0.0, 0.0, 0.0]))
            jid = model.addJoint(
                parent,
                pin.JointModelRZ(),
                offset,
                f"joint{i + 1}",
                emax[i : i + 1],
                vmax[i : i + 1],
                lo[i : i + 1],
                hi[i : i + 1],
            )
            L, m = lengths_a[i], masses_a[i]
            if mass_model == "rod":
                inertia = pin.Inertia(
                    m, np.array([L / 2, 0.0, 0.0]), np.diag([0.0, m * L * L / 12, m * L * L / 12])
                )
            else:
                inertia = pin.Inertia(m, np.array([L, 0.0, 0.0]), np.zeros((3, 3)))
            model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
            jf = model.addJointFrame(jid, prev_frame)
            prev_frame = model.addBodyFrame(f"link{i + 1}", jid, pin.SE3.Identity(), jf)
            parent = jid
        tip = pin.SE3(np.eye(3), np.array([lengths_a[-1], 0.0, 0.0]))
        model.addFrame(pin.Frame("ee", parent, prev_frame, tip, pin.FrameType.OP_FRAME))
        return cls(model, pin.GeometryModel(), ee_frame="ee", name=model.name)

    # ------------------------------------------------------------------
    # Utilities
    # ------------------------------------------------------------------

    def copy(self) -> Robot:
        """A robot sharing the (immutable) model with its own ``Data`` workspace."""
        other = object.__new__(Robot)
        other.__dict__.update(self.__dict__)
        other.data = self.model.createData()
        other._ik_cache = {}
        return other

    def check_q(self, q: Any, name: str = "q") -> np.ndarray:
        """``q`` as a finite ``(nq,) float64`` array (no copy when already one).

        Raises
        ------
        ValueError
            (:class:`~hevc_otpa.errors.InvalidInputError`) naming ``name`` if
            the shape is wrong or a value is NaN/inf.
        """
        return _as_vector(q, self.nq, name)

    def within_limits(self, q: Any, tol: float = 0.0) -> bool:
        """True iff ``lower - tol <= q <= upper + tol`` for every joint."""
        qa = _as_vector(q, self.nq, "q")
        return bool(np.all(qa >= self.lower - tol) and np.all(qa <= self.upper + tol))

    def random_configuration(self, rng: np.random.Generator | int | None = None) -> np.ndarray:
        """A configuration drawn uniformly within the limits, ``(nq,) float64``.

        Unbounded coordinates are drawn in [-π, π]. ``rng`` is a numpy
        ``Generator`` or a seed (``None``: a fresh, unseeded generator).
        """
        gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        lo = np.where(np.isfinite(self.lower), self.lower, -math.pi)
        hi = np.where(np.isfinite(self.upper), self.upper, math.pi)
        return gen.uniform(lo, hi)

    def random_walk(
        self, n: int, step: float = 0.6, seed: int = 0, inset: float = 0.2
    ) -> np.ndarray:
        """``n`` seeded joint waypoints (n, nq) from :attr:`ready`: steps uniform
        in ±``step`` per joint (rad), kept ``inset`` inside the limits — a
        test and benchmark workload for the joint-space stages."""
        rng = np.random.default_rng(seed)
        w = [np.array(self.ready)]
        for _ in range(int(n) - 1):
            w.append(
                np.clip(
                    w[-1] + rng.uniform(-step, step, self.nq),
                    self.lower + inset,
                    self.upper - inset,
                )
            )
        return np.array(w)

    def _frame_id(self, frame: str | int | None) -> int:
        if frame is None:
            return self.ee_frame_id
        if isinstance(frame, str):
            if not self.model.existFrame(frame):
                raise InvalidInputError(f"frame {frame!r} is not a frame of {self.name!r}")
            return int(self.model.getFrameId(frame))
        fid = int(frame)
        if not 0 <= fid < self.model.nframes:
            raise InvalidInputError(f"frame index {frame} out of range [0, {self.model.nframes})")
        return fid

    # ------------------------------------------------------------------
    # Kinematics (all computed by Pinocchio)
    # ------------------------------------------------------------------

    def fk(self, q: Any, frame: str | int | None = None) -> np.ndarray:
        """Pose of a frame (default: the end effector) at ``q``.

        Parameters
        ----------
        q : (nq,) array-like
            Configuration, rad / m.
        frame : str or int, optional
            Frame name or index; default :attr:`ee_frame`.

        Returns
        -------
        (4, 4) float64
            Homogeneous transform frame → world; translation in metres.
        """
        qa = _as_vector(q, self.nq, "q")
        fid = self._frame_id(frame)
        pin.forwardKinematics(self.model, self.data, qa)
        return np.array(pin.updateFramePlacement(self.model, self.data, fid).homogeneous)

    def ee_pose(self, q: Any) -> np.ndarray:
        """End-effector pose at ``q``: ``(4, 4) float64`` (same as :meth:`fk`)."""
        return self.fk(q)

    def ee_position(self, q: Any) -> np.ndarray:
        """End-effector position at ``q``: ``(3,) float64``, metres, world frame."""
        qa = _as_vector(q, self.nq, "q")
        pin.forwardKinematics(self.model, self.data, qa)
        M = pin.updateFramePlacement(self.model, self.data, self.ee_frame_id)
        return np.array(M.translation)

    def fk_frames(self, q: Any, frames: Sequence[str | int] | None = None) -> np.ndarray:
        """Poses of several frames at ``q``.

        Parameters
        ----------
        q : (nq,) array-like
        frames : sequence of names or indices, optional
            Default: every frame of the model, in index order.

        Returns
        -------
        (F, 4, 4) float64
            Homogeneous transforms frame → world, in the order of ``frames``.
        """
        qa = _as_vector(q, self.nq, "q")
        pin.framesForwardKinematics(self.model, self.data, qa)
        ids = range(self.model.nframes) if frames is None else [self._frame_id(f) for f in frames]
        oMf = self.data.oMf
        return np.array([oMf[i].homogeneous for i in ids]).reshape(-1, 4, 4)

    def jacobian(
        self,
        q: Any,
        frame: str | int | None = None,
        reference: str | pin.ReferenceFrame = "LOCAL_WORLD_ALIGNED",
    ) -> np.ndarray:
        """Frame Jacobian at ``q`` (``pin.computeFrameJacobian``).

        Parameters
        ----------
        q : (nq,) array-like
        frame : str or int, optional
            Default: the end effector.
        reference : {"LOCAL_WORLD_ALIGNED", "WORLD", "LOCAL"} or pin.ReferenceFrame
            Frame in which the spatial velocity is expressed.
            ``LOCAL_WORLD_ALIGNED`` (default): velocity of the frame origin
            and angular velocity, both in world axes.

        Returns
        -------
        (6, nv) float64
            Rows 0-2 linear (m/s per unit joint speed), rows 3-5 angular (rad/s).
        """
        qa = _as_vector(q, self.nq, "q")
        fid = self._frame_id(frame)
        if isinstance(reference, str):
            rf = _REFERENCE_FRAMES.get(reference.upper())
            if rf is None:
                raise InvalidInputError(
                    f"reference must be one of {sorted(_REFERENCE_FRAMES)}, got {reference!r}"
                )
        else:
            rf = reference
        return pin.computeFrameJacobian(self.model, self.data, qa, fid, rf)

    # ------------------------------------------------------------------
    # Inverse kinematics
    # ------------------------------------------------------------------

    def ik(
        self,
        target: Any,
        q_seed: Any = None,
        *,
        config: Any = None,
        q_prev: Any = None,
        **overrides: Any,
    ) -> IKResult:
        """Inverse kinematics of the end effector; see :func:`hevc_otpa.ik.solve_ik`.

        Parameters
        ----------
        target : (3,) or (4, 4) array-like
            Position (m) or homogeneous pose of the end-effector frame.
        q_seed : (nq,) array-like, optional
            Initial guess (default :attr:`ready`).
        config : IKConfig, optional
            Solver settings; keyword ``overrides`` (e.g. ``tol_pos=1e-5``,
            ``seed=3``) replace fields of it.
        q_prev : (nq,) array-like, optional
            Previous waypoint's solution for the continuity term.
        """
        from .ik import IKConfig, solve_ik

        cfg = IKConfig() if config is None else config
        if overrides:
            cfg = cfg.replace(**overrides)
        return solve_ik(self, target, self.ready if q_seed is None else q_seed, cfg, q_prev=q_prev)

    # ------------------------------------------------------------------
    # Collision model: the fitted spheres (collision.py) and the Rust core
    # (bodies.py, world.py) that decides on the exact geometry
    # ------------------------------------------------------------------

    def _collision(self) -> Any:
        """The sphere checker of :mod:`hevc_otpa.collision` (plots, fitting;
        the pre-core reference implementation)."""
        checker = self.__dict__.get("_collision_checker")
        if checker is None:
            from .collision import CollisionChecker, fit_sphere_model

            checker = CollisionChecker(self, fit_sphere_model(self))
            self._collision_checker = checker
        return checker

    @property
    def collision_spheres(self) -> Any:
        """The :class:`~hevc_otpa.collision.SphereModel` (fitted to the URDF
        collision geometry on first use and cached on disk; see
        :mod:`hevc_otpa.collision`)."""
        return self._collision().spheres

    def set_collision_spheres(self, spheres: Any, *, replace_all: bool = False) -> None:
        """Override link spheres: ``{link: (centres_local (k, 3), radii (k,))}``
        (centres in the link frame, metres), a ``SphereModel``, or a YAML file
        path (:func:`hevc_otpa.collision.load_spheres_yaml`). Links not given
        keep their fitted spheres unless ``replace_all``. The spheres must
        cover the link geometry: they only accelerate the checks, whose
        verdicts are decided on the exact geometry."""
        from . import collision as col

        if isinstance(spheres, col.SphereModel):
            model = spheres
        else:
            if isinstance(spheres, (str, os.PathLike)):
                spheres = col.load_spheres_yaml(spheres)
            base = None if replace_all else self.collision_spheres
            model = col.override_sphere_model(self, base, spheres, replace_all=replace_all)
        self._collision_checker = col.CollisionChecker(self, model)
        self.__dict__.pop("_core_robot", None)
        self.__dict__.pop("_envs", None)

    @property
    def collision_core(self) -> Any:
        """The Rust collision model (``_core.CoreRobot``), built on first use."""
        core = self.__dict__.get("_core_robot")
        if core is None:
            from .bodies import core_robot

            core = core_robot(self)
            self._core_robot = core
        return core

    @property
    def collision_links(self) -> list[str]:
        """Names of the links with collision geometry, in core order."""
        return list(self.collision_core.link_names)

    def collision_env(self, world: Any) -> Any:
        """The core's check object (``_core.CoreEnv``) for ``world`` (a
        ``Scene``, ``OccupancyGrid``, ``World`` or None), cached per world."""
        last = self.__dict__.get("_last_env")
        if last is not None and last[0] is world:  # the common case: one world, many checks
            return last[1]
        from .world import as_world

        w = as_world(world)
        envs = self.__dict__.get("_envs")
        if envs is None:
            envs = weakref.WeakKeyDictionary()
            self._envs = envs
        env = envs.get(w)
        if env is None:
            env = _core.CoreEnv(
                self.collision_core, w._core, w.allowed_indices(self.collision_links)
            )
            envs[w] = env
        self._last_env = (world, env)
        return env

    def motion_bounds(self) -> np.ndarray:
        """(L, nv): bound (m per rad, or 1 for prismatic joints) on how fast
        any point of each collision link moves per unit of each coordinate."""
        return np.asarray(self.collision_core.rho())

    def link_spheres(self, q: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World sphere centres (S, 3), radii (S,) and link index (S,) (into
        ``collision_spheres.link_names``) at ``q``."""
        return self._collision().link_spheres(self.data, _as_vector(q, self.nq, "q"))

    def clearance(
        self,
        q: Any,
        world: Any,
        *,
        return_all: bool = False,
        gradient: bool = True,
        cap: float = 1.0,
    ) -> Any:
        """Exact clearance (m) of the robot's collision geometry to ``world``.

        The minimum over the links (the fixed base included, allowed contacts
        excepted) of the exact link–obstacle distance, capped at ``cap`` m
        (negative inside a solid), with its gradient (nv,) from the witness
        points: ``(value, gradient)``, or the value alone with
        ``gradient=False``. ``return_all=True`` gives per link (L,) values and
        (L, nv) gradients (links in :attr:`collision_links` order).
        ``world``: a ``Scene``, ``OccupancyGrid`` or ``World``.
        """
        qa = _as_vector(q, self.nq, "q")
        env = self.collision_env(world)
        if return_all:
            d, _, g = env.link_clearances(qa, float(cap))
            return (np.asarray(d), np.asarray(g)) if gradient else np.asarray(d)
        value, grad, _ = env.clearance(qa, float(cap))
        return (float(value), np.asarray(grad)) if gradient else float(value)

    def clearance_many(self, Q: Any, world: Any, *, cap: float = 1.0) -> np.ndarray:
        """:meth:`clearance` values (N,) at the rows of Q (N, nq), in parallel."""
        return np.asarray(self.collision_env(world).clearance_many(_as_rows(Q, self.nq), cap))

    def self_clearance(self, q: Any, *, return_all: bool = False, cap: float = 1.0) -> Any:
        """Exact distance (m, capped) between the links of the self pairs:
        the minimum, or (P,) per pair with ``return_all``."""
        qa = _as_vector(q, self.nq, "q")
        d = np.asarray(self.collision_env(None).pair_clearances(qa, float(cap)))
        if return_all:
            return d
        return float(d.min()) if len(d) else math.inf

    def is_safe(
        self,
        q: Any,
        world: Any,
        clearance: float = 0.0,
        *,
        self_clearance: float = 0.0,
        self_margin: float | None = None,
    ) -> bool:
        """Inside the limits, every link ≥ ``clearance`` (Δ, m) from ``world``
        (None: no obstacles) and every self pair ≥ ``self_clearance`` apart.

        Never optimistic: decided on the exact geometry (minus 1e-9 m); a
        configuration whose exact clearances exceed the margins by 1e-9 m is
        accepted. ``self_margin`` is the former name of ``self_clearance``.
        """
        sm = self_clearance if self_margin is None else self_margin
        kind = self.collision_env(world).check(_q(q), float(clearance), float(sm))[0]
        return kind == "safe"

    def check(
        self, q: Any, world: Any, clearance: float = 0.0, *, self_clearance: float = 0.0
    ) -> tuple[str, str | None, str | None, float]:
        """Why ``q`` is (not) safe: ``(verdict, a, b, distance)`` with verdict
        ``"safe"``, ``"limits"`` (a: the joint), ``"collision"`` (a: link,
        b: obstacle) or ``"self-collision"`` (a, b: links); ``distance`` is
        the lower bound found (m)."""
        from .world import as_world

        qa = _as_vector(q, self.nq, "q")
        w = as_world(world)
        kind, a, b, d = self.collision_env(w).check(qa, float(clearance), float(self_clearance))
        links = self.collision_links
        if kind == "limits":
            return kind, self.joint_names[a], None, float("nan")
        if kind == "collision":
            return kind, links[a], ("grid" if b == -2 else w.names[b]), float(d)
        if kind == "self-collision":
            return kind, links[a], links[b], float(d)
        return kind, None, None, float(d)

    def is_safe_many(
        self, Q: Any, world: Any, clearance: float = 0.0, *, self_clearance: float = 0.0
    ) -> np.ndarray:
        """:meth:`is_safe` (N,) bool at the rows of Q (N, nq), in parallel."""
        return np.asarray(
            self.collision_env(world).check_many(
                _as_rows(Q, self.nq), float(clearance), float(self_clearance)
            )
        )

    def segment_is_safe(
        self, q_a: Any, q_b: Any, world: Any, clearance: float = 0.0, **kwargs: Any
    ) -> bool:
        """Certified check of the joint-space segment ``q_a → q_b`` (never a
        false True); options as :meth:`certify_segment`."""
        return self.certify_segment(q_a, q_b, world, clearance, **kwargs).safe

    def certify_segment(
        self,
        q_a: Any,
        q_b: Any,
        world: Any,
        clearance: float = 0.0,
        *,
        self_clearance: float = 0.0,
        self_margin: float | None = None,
        min_step: float = 1e-4,
        max_evaluations: int = 20000,
        band: float = 0.01,
    ) -> Any:
        """Certify every configuration of ``q_a → q_b`` (a ``SegmentCertificate``).

        Each link moves at most ``Σ_i ρ_li |Δq_i|`` metres per unit of the
        segment parameter (:meth:`motion_bounds`, sharpened at each sample by
        the link's distance to each joint axis); a sample whose exact
        clearance exceeds Δ by m certifies the neighbourhood that bound keeps
        within m, and the segment is split until the certified neighbourhoods
        cover it (see ``rust/src/arm/certify.rs``). ``reason``: "certified",
        "limits", "collision", "self-collision", "min-step" (an interval
        shorter than ``min_step`` rad could not be certified: the segment
        passes within a hair of Δ) or "max-evaluations".
        """
        from .collision import SegmentCertificate

        sm = self_clearance if self_margin is None else self_margin
        safe, why, _, _, evals, t = self.collision_env(world).certify(
            _q(q_a),
            _q(q_b),
            float(clearance),
            float(sm),
            float(min_step),
            int(max_evaluations),
            float(band),
        )
        return SegmentCertificate(bool(safe), str(why), int(evals), None if safe else float(t))

    def certify_segments(
        self,
        QA: Any,
        QB: Any,
        world: Any,
        clearance: float = 0.0,
        *,
        self_clearance: float = 0.0,
        min_step: float = 1e-4,
        max_evaluations: int = 20000,
        band: float = 0.01,
    ) -> np.ndarray:
        """:meth:`segment_is_safe` (N,) for the segments ``QA[k] → QB[k]``, in parallel."""
        safe, _ = self.collision_env(world).certify_many(
            _as_rows(QA, self.nq),
            _as_rows(QB, self.nq),
            float(clearance),
            float(self_clearance),
            float(min_step),
            int(max_evaluations),
            float(band),
        )
        return np.asarray(safe)

    def __repr__(self) -> str:
        return (
            f"Robot(name={self.name!r}, nq={self.nq}, ee_frame={self.ee_frame!r}, "
            f"joints={self.joint_names})"
        )
