"""Occupancy grids, the exact distance transform and exact clearance queries.

Conventions (DESIGN.md): a grid has ``resolution`` s (cell side, metres) and
an ``origin`` (world coordinate of the corner of cell 0). Cell ``(i, j[, k])``
covers ``origin + s*[i, i+1] x s*[j, j+1] (x ...)``; the first array axis is
world x. The obstacle set O is the union of the *closed* occupied cells plus
everything outside the grid; D(x) is the Euclidean distance from x to O.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._core import MAX_CELLS, CoreGrid
from ._core import edt as _edt
from .errors import InvalidInputError

__all__ = ["OccupancyGrid", "edt"]


def _as_occupancy(occupied, name: str = "occupied") -> np.ndarray:
    arr = np.asarray(occupied)
    if arr.dtype != np.bool_:
        raise InvalidInputError(
            f"{name} must be a bool array, got dtype {arr.dtype}; pass e.g. `{name} > 0`"
        )
    if arr.ndim not in (2, 3):
        raise InvalidInputError(f"{name} must be 2D or 3D, got {arr.ndim}D with shape {arr.shape}")
    if 0 in arr.shape:
        raise InvalidInputError(f"{name} is empty: shape {arr.shape}")
    if arr.size > MAX_CELLS:
        raise InvalidInputError(
            f"grid of {arr.size} cells exceeds the limit of {MAX_CELLS} cells; "
            "use a coarser resolution"
        )
    return arr


def edt(occupied, sampling=1.0) -> np.ndarray:
    """Exact Euclidean distance transform.

    Parameters
    ----------
    occupied : (nx, ny[, nz]) bool
        True where a cell is occupied.
    sampling : float or sequence of float
        Cell spacing per axis (metres), positive and finite.

    Returns
    -------
    (nx, ny[, nz]) float64
        For each cell, the distance from its centre to the nearest occupied
        cell centre (0 on occupied cells): the same as
        ``scipy.ndimage.distance_transform_edt(~occupied, sampling=sampling)``.
    """
    arr = np.asarray(occupied)
    if arr.dtype != np.bool_:
        raise InvalidInputError(f"occupied must be a bool array, got dtype {arr.dtype}")
    arr = np.ascontiguousarray(arr)
    samp = np.atleast_1d(np.asarray(sampling, dtype=np.float64))
    if samp.shape == (1,):
        samp = np.repeat(samp, arr.ndim)
    if samp.shape != (arr.ndim,):
        raise InvalidInputError(
            f"sampling must be a number or {arr.ndim} numbers (one per axis), got {samp.tolist()}"
        )
    return _edt(arr, [float(s) for s in samp])


def _points(points, ndim: int, name: str = "points") -> np.ndarray:
    p = np.asarray(points, dtype=np.float64)
    if p.ndim == 1:
        p = p[None, :]
    if p.ndim != 2 or p.shape[1] != ndim:
        raise InvalidInputError(f"{name} must have shape (N, {ndim}), got {np.shape(points)}")
    if not np.all(np.isfinite(p)):
        raise InvalidInputError(f"{name} must be finite (found NaN or inf)")
    return np.ascontiguousarray(p)


def _point(p, ndim: int, name: str) -> list[float]:
    a = np.asarray(p, dtype=np.float64)
    if a.shape != (ndim,):
        raise InvalidInputError(f"{name} must have shape ({ndim},), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InvalidInputError(f"{name} must be finite, got {a.tolist()}")
    return a.tolist()


class OccupancyGrid:
    """An immutable 2D or 3D occupancy grid with exact clearance queries.

    Parameters
    ----------
    occupied : (nx, ny[, nz]) bool
        True where occupied. Copied: the grid owns its (read-only) occupancy,
        so later changes to the caller's array cannot reach it.
    resolution : float
        Cell side, metres.
    origin : sequence of float, optional
        World coordinate (metres) of the corner of cell 0; default zeros.
    """

    def __init__(self, occupied, resolution: float = 1.0, origin=None):
        occ = _as_occupancy(occupied)
        try:
            resolution = float(resolution)
        except (TypeError, ValueError):
            raise InvalidInputError(f"resolution must be a number, got {resolution!r}") from None
        if not (np.isfinite(resolution) and resolution > 0):
            raise InvalidInputError(f"resolution must be finite and > 0, got {resolution}")
        if origin is None:
            origin = (0.0,) * occ.ndim
        origin = tuple(float(o) for o in np.asarray(origin, dtype=np.float64).reshape(-1))
        if len(origin) != occ.ndim:
            raise InvalidInputError(f"origin must have {occ.ndim} coordinates, got {len(origin)}")
        if not all(np.isfinite(origin)):
            raise InvalidInputError(f"origin must be finite, got {origin}")
        # Own the data: the Rust core copies it too, so the two always agree.
        own = np.array(occ, dtype=np.bool_, order="C", copy=True)
        own.flags.writeable = False
        self._core = CoreGrid(own, resolution, list(origin))
        self._occupied = own
        self._resolution = resolution
        self._origin = origin

    # ---------------------------------------------------------------- loading
    @classmethod
    def from_movingai(cls, path, resolution: float = 1.0, origin=None) -> OccupancyGrid:
        """Load a MovingAI ``.map`` file. MovingAI cell (x, y) — column x, row
        y — becomes ``occupied[x, y]`` with centre ``origin + s*(x+0.5, y+0.5)``."""
        from .maps import load_movingai

        return cls(load_movingai(path), resolution=resolution, origin=origin)

    @classmethod
    def from_image(
        cls,
        path,
        resolution: float,
        origin=None,
        threshold: float = 0.5,
        negate: bool = False,
    ) -> OccupancyGrid:
        """Load a PNG occupancy image (ROS map convention).

        Pixels darker than ``threshold`` (grey level in [0, 1]) are occupied
        (``negate=True`` inverts this). Image row 0 is the top of the map and
        world y points up, so pixel (row r, column c) of an H-row image is
        cell ``(c, H - 1 - r)``.
        """
        from matplotlib.image import imread  # light enough, but keep imports lazy

        if not (0.0 <= threshold <= 1.0):
            raise InvalidInputError(f"threshold must be in [0, 1], got {threshold}")
        img = np.asarray(imread(str(path)), dtype=np.float64)
        if img.ndim == 3:  # RGB(A): luminance of RGB, ignore alpha
            img = img[..., :3] @ np.array([0.299, 0.587, 0.114])
        if img.max() > 1.0:
            img = img / 255.0
        occ = img < threshold
        if negate:
            occ = ~occ
        return cls(np.ascontiguousarray(occ[::-1, :].T), resolution=resolution, origin=origin)

    # ------------------------------------------------------------- properties
    @property
    def occupied(self) -> np.ndarray:
        """(nx, ny[, nz]) bool, read-only."""
        return self._occupied

    @property
    def shape(self) -> tuple[int, ...]:
        return self._occupied.shape

    @property
    def ndim(self) -> int:
        return self._occupied.ndim

    @property
    def resolution(self) -> float:
        """Cell side, metres."""
        return self._resolution

    @property
    def origin(self) -> tuple[float, ...]:
        """World coordinate of the corner of cell 0, metres."""
        return self._origin

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) world corners of the grid, metres, each (d,)."""
        lo = np.asarray(self._origin)
        return lo, lo + self._resolution * np.asarray(self.shape, dtype=np.float64)

    def __repr__(self) -> str:
        return (
            f"OccupancyGrid(shape={self.shape}, resolution={self._resolution}, "
            f"origin={self._origin}, occupied={int(self._occupied.sum())})"
        )

    # ------------------------------------------------------------ conversions
    def world_to_cell(self, points) -> np.ndarray:
        """(N, d) world points → (N, d) int64 indices of the cells containing them
        (may lie outside the grid)."""
        p = _points(points, self.ndim)
        return np.floor((p - np.asarray(self._origin)) / self._resolution).astype(np.int64)

    def cell_to_world(self, cells) -> np.ndarray:
        """(N, d) cell indices → (N, d) world coordinates of the cell centres."""
        c = np.asarray(cells, dtype=np.float64).reshape(-1, self.ndim)
        return np.asarray(self._origin) + self._resolution * (c + 0.5)

    def in_bounds(self, points) -> np.ndarray:
        """(N,) bool: the points lie in the closed grid box."""
        p = _points(points, self.ndim)
        lo, hi = self.bounds
        return np.all((p >= lo) & (p <= hi), axis=1)

    # --------------------------------------------------------------- queries
    def clearance(self, points) -> np.ndarray:
        """Exact D(x) at (N, d) world points → (N,) metres (0 outside the grid)."""
        d, _ = self._core.clearance(_points(points, self.ndim))
        return d

    def nearest_obstacle(self, points) -> tuple[np.ndarray, np.ndarray]:
        """Exact D(x) (N,) and the nearest point of O (N, d), world metres."""
        return self._core.clearance(_points(points, self.ndim))

    def clearance_and_gradient(self, points) -> tuple[np.ndarray, np.ndarray]:
        """Exact D(x) (N,) and its gradient (N, d), the unit vector from the
        nearest obstacle point to x (zeros where D = 0, where D is not
        differentiable)."""
        p = _points(points, self.ndim)
        d, near = self._core.clearance(p)
        grad = np.zeros_like(p)
        ok = d > 0
        grad[ok] = (p[ok] - near[ok]) / d[ok, None]
        return d, grad

    def segment_clearance(self, p, q) -> float:
        """Exact minimum of D over the segment p → q, metres."""
        return self._core.segment_clearance(_point(p, self.ndim, "p"), _point(q, self.ndim, "q"))

    def path_clearance(self, path) -> float:
        """Exact minimum of D over a (K, d) polyline, metres."""
        return self._core.path_clearance(_points(path, self.ndim, "path"))

    def line_of_sight(self, p, q, clearance: float = 0.0) -> bool:
        """True iff the segment p → q is Δ-safe for Δ = ``clearance`` metres,
        decided exactly for the given floats (rational arithmetic where
        floating point cannot decide).

        Δ > 0: every point of the segment has D ≥ Δ. Δ = 0: the segment never
        enters an occupied cell's interior nor slips between cells that touch
        only at a corner; end-point coordinates within float rounding
        (:meth:`snap_tolerance`) of a cell face or the half-cell lattice count
        as lying on it. Never a false True."""
        return self._core.line_of_sight(
            _point(p, self.ndim, "p"), _point(q, self.ndim, "q"), float(clearance)
        )

    def snap_tolerance(self) -> np.ndarray:
        """(d,) metres: start, goal and line-of-sight end points this close to
        the half-cell lattice (cell corners, edge midpoints, centres) along an
        axis count as lying on it — 8 ε (|x|max + n·s) per axis, a few units in
        the last place of the coordinates."""
        lo, hi = self.bounds
        big = np.maximum(np.abs(lo), np.abs(hi))
        n = np.asarray(self.shape, dtype=np.float64)
        return 8.0 * np.finfo(np.float64).eps * (big + n * self._resolution)

    def rounding_margin(self, clearance: float = 0.0) -> float:
        """Metres: a margin covering every rounding between cell units and the
        float waypoints of this grid (the planners replan at Δ + margin when no
        float waypoints keep Δ exactly)."""
        return self._core.rounding_margin(float(clearance))

    def distance_field(self) -> np.ndarray:
        """Exact D at every cell centre, (nx, ny[, nz]) float64 metres."""
        idx = np.stack(np.meshgrid(*[np.arange(n) for n in self.shape], indexing="ij"), -1)
        centres = self.cell_to_world(idx.reshape(-1, self.ndim))
        return self.clearance(centres).reshape(self.shape)

    def save_npz(self, path) -> None:
        """Save occupancy, resolution and origin to ``path`` (.npz)."""
        np.savez_compressed(
            Path(path), occupied=self._occupied, resolution=self._resolution, origin=self._origin
        )

    @classmethod
    def load_npz(cls, path) -> OccupancyGrid:
        z = np.load(Path(path))
        return cls(z["occupied"], float(z["resolution"]), tuple(z["origin"]))
