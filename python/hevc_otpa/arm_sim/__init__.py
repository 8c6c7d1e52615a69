"""The arm's real-time loop among moving obstacles (issue 14).

- :mod:`.obstacles` — moving primitives (sphere, box, capsule) with a
  motion (:class:`ConstantVelocity`, :class:`Waypoints`, :class:`RandomWalk`,
  appear/disappear times) and their conservative swept volumes;
- :mod:`.execute` — :func:`execute`: the 1 kHz plant under computed torque,
  the 50 Hz monitor, jerk-limited stops (Ruckig) and certified replanning
  from rest, recorded in an :class:`Execution`;
- :mod:`.workload` — seeded episodes on the bench scene and MotionBenchMaker
  and :func:`arm_success_rate` (with the OMPL stop-and-replan baseline).
"""

from .execute import MODES, Event, Execution, execute, stop_trajectory
from .obstacles import (
    ConstantVelocity,
    MovingObstacle,
    ObstacleSet,
    RandomWalk,
    Waypoints,
    combined_world,
)
from .workload import WORKLOADS, SuccessRate, arm_success_rate, episode

__all__ = [
    "MODES",
    "WORKLOADS",
    "SuccessRate",
    "arm_success_rate",
    "episode",
    "ConstantVelocity",
    "Event",
    "Execution",
    "MovingObstacle",
    "ObstacleSet",
    "RandomWalk",
    "Waypoints",
    "combined_world",
    "execute",
    "stop_trajectory",
]
