"""MotionBenchMaker: the standard arm benchmark, bundled (Panda, 3 scenarios).

The problems (``moveit_msgs`` PlanningScene + MotionPlanRequest YAML, 100 per
scenario) and the benchmark's own Panda (URDF, SRDF, collision meshes) come
from MotionBenchMaker (Chamzas et al., RA-L 2022) as redistributed with the
VAMP planner (Kavraki Lab, Apache 2.0); see
``data/motionbenchmaker-panda/README.md``. The problems are read straight
from the bundled tarball.

.. code-block:: python

    from hevc_otpa import motionbenchmaker as mbm
    robot = mbm.robot()                      # fingers fixed 6.5 cm open, hard joint limits
    for p in mbm.problems("box_panda"):
        q0, q1 = p.request.start_q(robot), p.request.goal_q(robot)
        robot.is_safe(q0, p.scene)           # True for every start and goal
"""

from __future__ import annotations

import functools
import tarfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import InvalidInputError

__all__ = ["DATA_DIR", "SCENARIOS", "Problem", "problem", "problems", "robot"]

DATA_DIR = Path(__file__).parent / "data" / "motionbenchmaker-panda"
_TAR = DATA_DIR / "problems.tar.bz2"
#: The scenarios bundled here (the full benchmark has seven).
SCENARIOS = ("table_pick_panda", "bookshelf_small_panda", "box_panda")


@dataclass(frozen=True)
class Problem:
    """One benchmark problem: ``scenario``, ``index`` (1-based as in the files),
    the planning ``scene`` and the ``request`` (start and joint goal)."""

    scenario: str
    index: int
    scene: Any
    request: Any

    @property
    def name(self) -> str:
        return f"{self.scenario}/{self.index:04d}"


@functools.lru_cache(maxsize=1)
def _members() -> dict[str, bytes]:
    with tarfile.open(_TAR, "r:bz2") as tf:
        return {
            m.name: tf.extractfile(m).read()  # type: ignore[union-attr]
            for m in tf.getmembers()
            if m.isfile() and m.name.endswith(".yaml")
        }


def robot() -> Any:
    """The benchmark's Panda (``panda.urdf`` + SRDF; fingers are fixed joints
    6.5 cm open; end effector ``panda_hand``)."""
    from .robot import Robot

    d = DATA_DIR / "robot"
    return Robot.from_urdf(
        d / "panda.urdf",
        ee_frame="panda_hand",
        package_dirs=[d],
        srdf=d / "panda.srdf",
        name="panda_mbm",
    )


def _index(scenario: str) -> list[int]:
    if scenario not in SCENARIOS:
        raise InvalidInputError(f"scenario {scenario!r} is not bundled; scenarios are {SCENARIOS}")
    prefix = f"problems/{scenario}/request"
    return sorted(int(n[len(prefix) : -5]) for n in _members() if n.startswith(prefix))


def problem(scenario: str, index: int) -> Problem:
    """Problem ``index`` (1-based) of ``scenario``."""
    import yaml

    from .moveit import load_moveit_request, scene_from_moveit

    if index not in _index(scenario):
        raise InvalidInputError(f"{scenario} has no problem {index}")
    m = _members()
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # the C parser: 10x faster
    scene = yaml.load(m[f"problems/{scenario}/scene{index:04d}.yaml"], Loader=loader)  # noqa: S506
    req = yaml.load(m[f"problems/{scenario}/request{index:04d}.yaml"], Loader=loader)  # noqa: S506
    return Problem(scenario, index, scene_from_moveit(scene), load_moveit_request(req))


def problems(scenario: str, indices: Any = None) -> Iterator[Problem]:
    """The problems of ``scenario`` (all, or the given 1-based indices), in order."""
    for i in _index(scenario) if indices is None else indices:
        yield problem(scenario, int(i))
