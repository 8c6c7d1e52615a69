"""Type stubs for the Rust extension ``hevc_otpa._core`` (see rust/src/python/mod.rs).

All coordinates are world metres; arrays are float64 unless stated.
"""

from typing import Any

import numpy as np
import numpy.typing as npt

__version__: str
MAX_CELLS: int

class CoreGrid:
    """Immutable Rust grid: occupancy (C-order bool) + run-length pillars."""

    def __init__(
        self, occupied: npt.NDArray[np.bool_], resolution: float, origin: list[float]
    ) -> None: ...
    @property
    def ndim(self) -> int: ...
    def clearance(
        self, points: npt.NDArray[np.float64], cap: float | None = None
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(N,) exact D and (N, d) nearest obstacle points (NaN beyond ``cap``)."""
    def segment_clearance(self, p: list[float], q: list[float]) -> float: ...
    def path_clearance(self, path: npt.NDArray[np.float64]) -> float: ...
    def line_of_sight(self, p: list[float], q: list[float], clearance: float) -> bool:
        """Exact: the segment is Δ-safe for the given floats (never a false True)."""
    def certify_path(
        self,
        path: npt.NDArray[np.float64],
        clearance: float,
        start: list[float] | None = None,
        goal: list[float] | None = None,
    ) -> tuple[npt.NDArray[np.float64], float] | None:
        """(path (K', d) with ulp moves, min-clearance lower bound), exactly Δ-safe;
        None when no float waypoints near the given ones keep Δ."""
    def rounding_margin(self, clearance: float) -> float: ...
    def point_valid_zero(self, p: list[float]) -> bool: ...
    def prepare(self, method_name: str, clearance: float) -> None: ...
    def check_endpoint(self, p: list[float], clearance: float, name: str) -> None: ...
    def plan(
        self,
        method_name: str,
        start: list[float],
        goal: list[float],
        clearance: float,
        max_expansions: int | None = None,
        timeout: float | None = None,
        weights: list[float] | None = None,
    ) -> tuple[npt.NDArray[np.float64], int, int, int, float]:
        """(path (K, d), expanded, generated, los_checks, runtime_s)."""
    def plan_hybrid(
        self,
        start_pose: list[float],
        goal: list[float],
        goal_heading: float | None,
        clearance: float,
        turning_radius: float,
        step: float,
        heading_bins: int = 72,
        reverse: bool = False,
        reverse_cost: float = 2.0,
        max_expansions: int | None = None,
        timeout: float | None = None,
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int8], int, int, int, float, float]:
        """Hybrid A* (2D): (poses (K, 3) x, y, heading; directions (K-1,) ±1;
        expanded, generated, los_checks, runtime_s, arc_length_m)."""
    def plan_many(
        self,
        method_name: str,
        starts: npt.NDArray[np.float64],
        goals: npt.NDArray[np.float64],
        clearance: float,
        max_expansions: int | None = None,
        timeout: float | None = None,
        weights: list[float] | None = None,
    ) -> list[Any]:
        """Per query the ``plan`` tuple or the exception instance."""

def edt(occupied: npt.NDArray[np.bool_], sampling: list[float]) -> npt.NDArray[np.float64]: ...
def num_threads() -> int: ...
def bspline_step_qp(
    control: npt.NDArray[np.float64],
    length: float,
    s: npt.NDArray[np.float64],
    grads: npt.NDArray[np.float64],
    rhs: npt.NDArray[np.float64],
    soft: npt.NDArray[np.bool_],
    lower: npt.NDArray[np.float64],
    upper: npt.NDArray[np.float64],
    radius: float,
    slack_weight: float,
) -> tuple[str, npt.NDArray[np.float64], npt.NDArray[np.float64], int]: ...
def hevc_default_weights() -> tuple[float, float, float, float, float]: ...
def rasterize_scene(
    shape: list[int],
    origin: list[float],
    resolution: float,
    boxes: npt.NDArray[np.float64],
    spheres: npt.NDArray[np.float64],
    cylinders: npt.NDArray[np.float64],
    meshes: list[tuple[npt.NDArray[np.float64], npt.NDArray[np.int64], bool]],
) -> npt.NDArray[np.bool_]:
    """(nx, ny, nz) conservative occupancy of the scene's primitives."""

# ---------------------------------------------------------------- the arm core
Matrix4 = npt.NDArray[np.float64]  # (4, 4) homogeneous transform
GeometrySpec = tuple[str, list[float], npt.NDArray[np.float64] | None, npt.NDArray[np.int64] | None]

class CoreWorld:
    """Exact signed distances to posed primitives, meshes and an optional 3D grid."""

    def __init__(
        self,
        obstacles: list[
            tuple[
                str,
                str,
                list[float],
                Matrix4,
                npt.NDArray[np.float64] | None,
                npt.NDArray[np.int64] | None,
            ]
        ],
        grid: CoreGrid | None = None,
    ) -> None: ...
    @property
    def names(self) -> list[str]: ...
    @property
    def has_grid(self) -> bool: ...
    def distance(
        self, points: npt.NDArray[np.float64], cap: float = ...
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.int64]]:
        """(signed distance (N,), nearest obstacle points (N, 3), obstacle index (N,))."""

class CoreRobot:
    """Kinematics, link geometry and covering spheres, self pairs, limits."""

    def __init__(
        self,
        parents: list[int],
        placements: npt.NDArray[np.float64],
        kinds: list[str],
        axes: npt.NDArray[np.float64],
        q_index: list[int],
        links: list[
            tuple[
                str,
                int,
                list[
                    tuple[
                        str,
                        list[float],
                        Matrix4,
                        npt.NDArray[np.float64] | None,
                        npt.NDArray[np.int64] | None,
                    ]
                ],
                npt.NDArray[np.float64],
            ]
        ],
        self_pairs: list[tuple[int, int]],
        lower: list[float],
        upper: list[float],
        frames: list[tuple[int, Matrix4]],
    ) -> None: ...
    @property
    def nq(self) -> int: ...
    @property
    def link_names(self) -> list[str]: ...
    def joint_placements(self, q: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]: ...
    def frame_placements(self, q: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]: ...
    def rho(self) -> npt.NDArray[np.float64]: ...
    def link_bounds(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...

class CoreEnv:
    """A robot in a world with its allowed contacts: checks and certificates."""

    def __init__(
        self, robot: CoreRobot, world: CoreWorld, allowed: list[tuple[int, int]] = ...
    ) -> None: ...
    @property
    def self_pairs(self) -> list[tuple[int, int]]: ...
    def check(
        self, q: npt.NDArray[np.float64], clearance: float = 0.0, self_clearance: float = 0.0
    ) -> tuple[str, int, int, float]: ...
    def check_many(
        self, qs: npt.NDArray[np.float64], clearance: float = 0.0, self_clearance: float = 0.0
    ) -> npt.NDArray[np.bool_]: ...
    def link_clearances(
        self, q: npt.NDArray[np.float64], cap: float = 1.0
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    def link_clearances_many(
        self, qs: npt.NDArray[np.float64], cap: float = 1.0
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    def clearance(
        self, q: npt.NDArray[np.float64], cap: float = 1.0
    ) -> tuple[float, npt.NDArray[np.float64], int]: ...
    def clearance_many(
        self, qs: npt.NDArray[np.float64], cap: float = 1.0
    ) -> npt.NDArray[np.float64]: ...
    def min_clearance_over(
        self, qs: npt.NDArray[np.float64], cap: float = 1.0
    ) -> tuple[float, int]: ...
    def pair_clearances(
        self, q: npt.NDArray[np.float64], cap: float = 1.0
    ) -> npt.NDArray[np.float64]: ...
    def certify(
        self,
        q_a: npt.NDArray[np.float64],
        q_b: npt.NDArray[np.float64],
        clearance: float = 0.0,
        self_clearance: float = 0.0,
        min_step: float = 1e-4,
        max_evaluations: int = 20000,
        band: float = 0.01,
    ) -> tuple[bool, str, int, int, int, float]: ...
    def certify_many(
        self,
        qa: npt.NDArray[np.float64],
        qb: npt.NDArray[np.float64],
        clearance: float = 0.0,
        self_clearance: float = 0.0,
        min_step: float = 1e-4,
        max_evaluations: int = 20000,
        band: float = 0.01,
    ) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.uint64]]: ...
    def certify_bspline(
        self,
        control: npt.NDArray[np.float64],
        length: float,
        clearance: float = 0.0,
        self_clearance: float = 0.0,
        max_deviation: float = 0.003,
        max_split: int = 4,
        min_step: float = 1e-4,
        max_evaluations: int = 20000,
        band: float = 0.01,
    ) -> tuple[bool, int, float, float | None, float | None, str]: ...
