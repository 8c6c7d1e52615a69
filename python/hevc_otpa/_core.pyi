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
    def line_of_sight(self, p: list[float], q: list[float], clearance: float) -> bool: ...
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
