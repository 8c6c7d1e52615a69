"""Exact grid geometry for the pure-Python reference planners.

Everything here works in **cell units**: a world point ``x`` maps to
``u = (x - origin) / resolution``; cell ``i`` (per axis) covers ``[i, i + 1]``
and its centre is ``i + 0.5``. The obstacle set O is the union of the closed
boxes of the occupied cells plus everything outside the closed grid box
``[0, n_a]``; ``D(u)`` is the Euclidean distance from ``u`` to O (see
``/work/shared/DESIGN.md``).

Two segment tests are provided:

* ``segment_is_safe`` (Δ > 0): the exact minimum of D over the segment is at
  least Δ. The minimum is computed exactly by minimising, per nearby occupied
  box, the convex piecewise-quadratic squared distance along the segment
  (numpy over the boxes of a window around the segment).
* ``zero_los`` (Δ = 0): the segment never enters the interior of O and never
  slips between free cells that touch only across a blocked corner (2D) or
  edge (3D). It tracks the set of free cells the segment can be "in" and, at
  every point where it crosses a grid line/plane, lets that set spread only
  across faces shared by free cells around the point. Endpoints must be
  valid points (inside the grid, touching a free cell, and not a pinch: the
  free cells around them are face-connected). A fast cell walk handles 2D;
  a general routine handles any dimension.

Tolerance: ``EPS`` (cell units) decides when a coordinate lies on a grid
line and when a segment passes through a lattice vertex. For segments whose
endpoints are cell centres (half-integers) all these decisions are exact.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from itertools import product

import numpy as np

#: Geometric tolerance in cell units (on-grid-line and vertex-passage tests).
EPS = 1e-9
#: Long segments are checked in sub-segments of at most this many cells, so
#: that only the occupied cells near the segment are examined.
CHUNK = 8.0
#: First window radius (cells) when searching for the nearest obstacle.
_FIRST_RADIUS = 4.0

Point = Sequence[float]


@dataclass(frozen=True)
class CellGrid:
    """An occupancy grid prepared for geometric queries in cell units.

    Attributes
    ----------
    occupied : (n_0, ..., n_{d-1}) bool ndarray
        True where a cell is blocked; axis 0 is world x.
    resolution : float
        Cell side, metres.
    origin : (d,) float64 ndarray
        World coordinate of the grid corner at index 0, metres.
    free_flat : list[bool]
        ``not occupied`` on the grid padded by one blocked cell on every side,
        flattened in C order (index with :meth:`flat`).
    strides : tuple[int, ...]
        C-order strides of the padded grid, in elements.
    """

    occupied: np.ndarray
    resolution: float
    origin: np.ndarray
    free_flat: list = field(repr=False)
    strides: tuple

    @property
    def shape(self) -> tuple:
        """Grid shape in cells."""
        return self.occupied.shape

    @property
    def ndim(self) -> int:
        """Number of dimensions (2 or 3)."""
        return self.occupied.ndim

    def to_cells(self, world: Point) -> np.ndarray:
        """World point(s) (metres) → cell units."""
        return (np.asarray(world, dtype=float) - self.origin) / self.resolution

    def to_world(self, cells: Point) -> np.ndarray:
        """Cell-unit point(s) → world metres."""
        return np.asarray(cells, dtype=float) * self.resolution + self.origin

    def flat(self, cell: Sequence[int]) -> int:
        """Index of ``cell`` (may be one step outside the grid) in ``free_flat``."""
        return sum((c + 1) * s for c, s in zip(cell, self.strides, strict=True))

    def is_free(self, cell: Sequence[int]) -> bool:
        """True iff ``cell`` is inside the grid and not occupied."""
        for c, n in zip(cell, self.occupied.shape, strict=True):
            if c < 0 or c >= n:
                return False
        return self.free_flat[self.flat(cell)]


def cell_grid(grid) -> CellGrid:
    """Build a :class:`CellGrid` from any object with ``occupied``,
    ``resolution`` and ``origin`` attributes (e.g. ``hevc_otpa.OccupancyGrid``)."""
    occupied = np.asarray(grid.occupied, dtype=bool)
    if occupied.ndim not in (2, 3):
        raise ValueError(f"grid: occupied must be 2D or 3D, got shape {occupied.shape}")
    resolution = float(grid.resolution)
    if not (math.isfinite(resolution) and resolution > 0):
        raise ValueError(f"grid: resolution must be finite and > 0, got {resolution}")
    origin = np.asarray(grid.origin, dtype=float).reshape(-1)
    if origin.shape != (occupied.ndim,) or not np.all(np.isfinite(origin)):
        raise ValueError(f"grid: origin must be {occupied.ndim} finite numbers, got {origin}")
    padded = np.pad(~occupied, 1, constant_values=False)
    strides = tuple(int(np.prod(padded.shape[a + 1 :])) for a in range(padded.ndim))
    return CellGrid(occupied, resolution, origin, padded.ravel(order="C").tolist(), strides)


# ---------------------------------------------------------------------------
# Δ > 0: exact clearance
# ---------------------------------------------------------------------------


def inside(cg: CellGrid, u: Point) -> bool:
    """True iff ``u`` (cell units) lies in the closed grid box."""
    return all(0.0 <= x <= n for x, n in zip(u, cg.shape, strict=True))


def boundary_distance(cg: CellGrid, u: Point) -> float:
    """Distance (cells) from ``u`` to the outside of the grid; 0 if not inside."""
    if not inside(cg, u):
        return 0.0
    return min(min(x, n - x) for x, n in zip(u, cg.shape, strict=True))


def boxes_distance(cells: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Exact minimum distance from segment ``a → b`` to a union of unit boxes.

    Parameters
    ----------
    cells : (M, d) int ndarray
        Lower corners of the closed boxes ``[c, c + 1]`` (cell units).
    a, b : (d,) float ndarray
        Segment end points, cell units.

    Returns
    -------
    float
        ``min_t min_boxes dist(a + t (b - a), box)`` in cells (``inf`` if M = 0).

    For one box the squared distance along the segment is convex and
    piecewise quadratic in t, with breakpoints where a coordinate crosses a
    box face. On each piece it is ``sum_a (A_a + B_a t)^2`` over the axes on
    which the point is outside the slab; its minimiser is clamped to the
    piece.
    """
    if len(cells) == 0:
        return math.inf
    lo = cells.astype(float)  # (M, d)
    hi = lo + 1.0
    v = b - a
    m, d = lo.shape
    with np.errstate(divide="ignore", invalid="ignore"):
        t_lo = (lo - a) / v
        t_hi = (hi - a) / v
    breaks = np.concatenate([np.zeros((m, 1)), t_lo, t_hi, np.ones((m, 1))], axis=1)
    breaks = np.where(np.isfinite(breaks), breaks, 0.0)
    breaks = np.sort(np.clip(breaks, 0.0, 1.0), axis=1)  # (M, 2d + 2)
    t0, t1 = breaks[:, :-1], breaks[:, 1:]  # pieces (M, P)
    mid = 0.5 * (t0 + t1)
    x_mid = a + mid[..., None] * v  # (M, P, d)
    below = x_mid < lo[:, None, :]
    above = x_mid > hi[:, None, :]
    # gap_a(t) = A + B t on this piece (zero where inside the slab)
    coef_a = np.where(below, lo[:, None, :] - a, np.where(above, a - hi[:, None, :], 0.0))
    coef_b = np.where(below, -v, np.where(above, v, 0.0))
    quad = np.sum(coef_b * coef_b, axis=-1)
    lin = np.sum(coef_a * coef_b, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_star = np.where(quad > 0.0, -lin / quad, t0)
    t_star = np.clip(t_star, t0, t1)
    gap = coef_a + coef_b * t_star[..., None]
    return math.sqrt(float(np.min(np.sum(gap * gap, axis=-1))))


def window_cells(cg: CellGrid, lo: np.ndarray, hi: np.ndarray, radius: float) -> np.ndarray:
    """Occupied cells whose boxes overlap the box ``[lo - radius, hi + radius]``.

    Any occupied cell not returned is farther than ``radius`` from every
    point of ``[lo, hi]``. Returns an (M, d) int ndarray of cell indices.
    """
    start = [max(0, math.floor(x - radius)) for x in lo]
    stop = [min(n, math.ceil(x + radius)) for x, n in zip(hi, cg.shape, strict=True)]
    if any(s >= e for s, e in zip(start, stop, strict=True)):
        return np.zeros((0, cg.ndim), dtype=np.int64)
    window = cg.occupied[tuple(slice(s, e) for s, e in zip(start, stop, strict=True))]
    return np.argwhere(window) + np.asarray(start)


def chunk_clearance(cg: CellGrid, a: np.ndarray, b: np.ndarray, limit: float) -> float:
    """``min(limit, exact distance from segment a → b to the occupied boxes)``.

    Searches windows of growing radius around the segment until the nearest
    box found is no farther than the window radius (then no box outside the
    window can be nearer), or the radius reaches ``limit``. Cell units.
    """
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    radius = min(limit, _FIRST_RADIUS)
    while True:
        found = boxes_distance(window_cells(cg, lo, hi, radius), a, b)
        if found <= radius or radius >= limit:
            return min(found, limit)
        radius = min(limit, 4.0 * radius)


def chunks(p: np.ndarray, q: np.ndarray) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Split the segment ``p → q`` into consecutive pieces of length ≤ ``CHUNK``."""
    count = max(1, math.ceil(float(np.linalg.norm(q - p)) / CHUNK))
    for k in range(count):
        yield p + (q - p) * (k / count), p + (q - p) * ((k + 1) / count)


def segment_clearance(cg: CellGrid, p: Point, q: Point, cutoff: float = math.inf) -> float:
    """Exact ``min(cutoff, min over the segment p → q of D)``, cell units.

    ``p == q`` gives the point clearance ``D(p)``. Zero if the segment leaves
    the grid box. The distance from a segment inside the grid box to the
    outside is attained at an end point (it is a minimum of linear functions).
    """
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    best = min(cutoff, boundary_distance(cg, p), boundary_distance(cg, q))
    for a, b in chunks(p, q):
        if best <= 0.0:
            break
        best = min(best, chunk_clearance(cg, a, b, best))
    return best


def point_clearance(cg: CellGrid, u: Point) -> float:
    """Exact D(u) in cells."""
    return segment_clearance(cg, u, u)


def segment_is_safe(cg: CellGrid, p: Point, q: Point, delta: float) -> bool:
    """True iff every point of the segment ``p → q`` has D ≥ ``delta`` (cells, exact)."""
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    if min(boundary_distance(cg, p), boundary_distance(cg, q)) < delta:
        return False
    return all(chunk_clearance(cg, a, b, delta) >= delta for a, b in chunks(p, q))


def lipschitz_bound(d_a: float, d_b: float, length: float) -> float:
    """Lower bound on min D over a segment of ``length`` from D at its ends.

    D is 1-Lipschitz, so D(x) ≥ max(d_a - |x - a|, d_b - |x - b|), whose
    minimum over the segment is ``(d_a + d_b - length) / 2``. Any lower bounds
    of D at the ends may be passed.
    """
    return 0.5 * (d_a + d_b - length)


def capped_centre_clearance(cg: CellGrid, cap: float) -> np.ndarray:
    """``min(cap, D(centre))`` for every cell centre (cells), exact below ``cap``.

    Takes the minimum, over the integer offsets ``o`` whose box distance
    ``sqrt(sum_a max(|o_a| - 1/2, 0)^2)`` from a centre is below ``cap``, of
    that distance wherever the cell at the offset is occupied; then the
    distance to the grid boundary. A grid-wide precomputation (numpy).
    """
    shape = cg.shape
    reach = math.ceil(cap + 0.5)
    best2 = np.full(shape, cap * cap)
    for offset in product(range(-reach, reach + 1), repeat=cg.ndim):
        dist2 = sum(max(abs(o) - 0.5, 0.0) ** 2 for o in offset)
        if dist2 >= cap * cap:
            continue
        dst = tuple(slice(max(0, -o), n - max(0, o)) for o, n in zip(offset, shape, strict=True))
        src = tuple(slice(max(0, o), n - max(0, -o)) for o, n in zip(offset, shape, strict=True))
        target = best2[dst]
        np.minimum(target, np.where(cg.occupied[src], dist2, np.inf), out=target)
    clearance = np.sqrt(best2)
    for axis, n in enumerate(shape):
        centres = np.arange(n) + 0.5
        edge = np.minimum(centres, n - centres)
        view = [None] * cg.ndim
        view[axis] = slice(None)
        clearance = np.minimum(clearance, edge[tuple(view)])
    return clearance


def path_clearance(cg: CellGrid, points: np.ndarray) -> float:
    """Exact minimum of D over the polyline ``points`` ((K, d), cell units).

    Collinear runs are merged first and each segment is only examined below
    the running minimum, so long grid paths cost little.
    """
    pts = merge_collinear(np.asarray(points, dtype=float))
    if len(pts) == 1:
        return point_clearance(cg, pts[0])
    best = math.inf
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        best = segment_clearance(cg, a, b, best)
    return best


def merge_collinear(points: np.ndarray) -> np.ndarray:
    """Drop interior points ``b`` of ``a, b, c`` when ``b`` lies on the segment ``a → c``.

    Exact test (zero cross product, forward direction), so the union of the
    segments, and hence min D over it, is unchanged.
    """
    kept = [points[0]]
    for k in range(1, len(points) - 1):
        a, b, c = kept[-1], points[k], points[k + 1]
        ab, bc = b - a, c - b
        cross = np.outer(ab, bc) - np.outer(bc, ab)
        if np.all(cross == 0.0) and float(ab @ bc) > 0.0:
            continue
        kept.append(b)
    if len(points) > 1:
        kept.append(points[-1])
    return np.asarray(kept)


# ---------------------------------------------------------------------------
# Δ = 0: touching allowed, crossing and slipping through pinches forbidden
# ---------------------------------------------------------------------------


def around_cells(u: Point) -> list[tuple[int, ...]]:
    """The cells whose closed boxes contain ``u`` (1, 2, 4 or 8 of them).

    A coordinate within ``EPS`` of an integer k contributes both k - 1 and k.
    """
    choices = []
    for x in u:
        k = round(x)
        choices.append((k - 1, k) if abs(x - k) <= EPS else (math.floor(x),))
    return list(product(*choices))


def spread(start: set, free: set) -> set:
    """Cells of ``free`` face-connected to ``start`` through cells of ``free``.

    All cells come from one local 2^k cube, so two cells are face neighbours
    iff they differ in exactly one coordinate.
    """
    reached = set(start) & free
    frontier = list(reached)
    while frontier:
        cell = frontier.pop()
        for other in free - reached:
            if sum(x != y for x, y in zip(cell, other, strict=True)) == 1:
                reached.add(other)
                frontier.append(other)
    return reached


def zero_point_ok(cg: CellGrid, u: Point) -> bool:
    """True iff ``u`` is a valid Δ = 0 location.

    Inside the closed grid box, touching at least one free cell, and not a
    pinch: the free cells around it are face-connected.
    """
    if not inside(cg, u):
        return False
    free = {c for c in around_cells(u) if cg.is_free(c)}
    return bool(free) and spread({next(iter(free))}, free) == free


def is_pinch_2d(cg: CellGrid, k: int, m: int) -> bool:
    """True iff lattice vertex ``(k, m)`` has exactly two diagonal free cells (2D)."""
    s0 = cg.strides[0]
    base = (k + 1) * s0 + (m + 1)  # padded index of cell (k, m)
    f = cg.free_flat
    f00, f10, f01, f11 = f[base - s0 - 1], f[base - 1], f[base - s0], f[base]
    return (f00 and f11 and not f10 and not f01) or (f10 and f01 and not f00 and not f11)


def zero_los(cg: CellGrid, p: Point, q: Point) -> bool:
    """Δ = 0 line of sight from ``p`` to ``q`` (cell units); see the module docs."""
    if cg.ndim == 2:
        return zero_los_2d(cg, p[0], p[1], q[0], q[1])
    return zero_los_nd(cg, p, q)


def _endpoint_ok_2d(cg: CellGrid, x: float, y: float) -> bool:
    """2D end-point test: not a pinch vertex (other failures show up in the walk)."""
    k, m = round(x), round(y)
    if abs(x - k) <= EPS and abs(y - m) <= EPS:
        return not is_pinch_2d(cg, k, m)
    return True


def _run_along_x_2d(cg: CellGrid, x0: float, x1: float, y: float) -> bool:
    """Horizontal segment ``(x0, y) → (x1, y)`` with x0 ≤ x1 (2D, Δ = 0)."""
    s0, f = cg.strides[0], cg.free_flat
    first, last = math.floor(x0 + EPS), math.ceil(x1 - EPS) - 1  # cells met with length > EPS
    m = round(y)
    if abs(y - m) > EPS:  # inside row floor(y): every cell met must be free
        j = math.floor(y)
        return all(f[(k + 1) * s0 + j + 1] for k in range(first, last + 1))
    for k in range(first, last + 1):  # on grid line y = m: not both sides blocked
        if not (f[(k + 1) * s0 + m] or f[(k + 1) * s0 + m + 1]):
            return False
    return not any(is_pinch_2d(cg, k, m) for k in range(math.ceil(x0), math.floor(x1) + 1))


def _run_along_y_2d(cg: CellGrid, x: float, y0: float, y1: float) -> bool:
    """Vertical segment ``(x, y0) → (x, y1)`` with y0 ≤ y1 (2D, Δ = 0)."""
    s0, f = cg.strides[0], cg.free_flat
    first, last = math.floor(y0 + EPS), math.ceil(y1 - EPS) - 1
    k = round(x)
    if abs(x - k) > EPS:
        i = math.floor(x)
        return all(f[(i + 1) * s0 + j + 1] for j in range(first, last + 1))
    for j in range(first, last + 1):
        if not (f[k * s0 + j + 1] or f[(k + 1) * s0 + j + 1]):
            return False
    return not any(is_pinch_2d(cg, k, m) for m in range(math.ceil(y0), math.floor(y1) + 1))


def zero_los_2d(cg: CellGrid, px: float, py: float, qx: float, qy: float) -> bool:
    """Δ = 0 line of sight in 2D by a cell walk (Amanatides–Woo).

    Every cell the segment passes through must be free; where it passes
    exactly through a lattice vertex from a cell to its diagonal neighbour,
    at least one of the two side cells must be free (else it slips through a
    pinch). Axis-aligned segments may run along a grid line unless both
    cells beside it are blocked, and may not pass a pinch vertex.
    """
    nx, ny = cg.shape
    if not (0.0 <= px <= nx and 0.0 <= py <= ny and 0.0 <= qx <= nx and 0.0 <= qy <= ny):
        return False
    if not (_endpoint_ok_2d(cg, px, py) and _endpoint_ok_2d(cg, qx, qy)):
        return False
    vx, vy = qx - px, qy - py
    if abs(vx) <= EPS and abs(vy) <= EPS:
        return zero_point_ok(cg, (px, py))
    if abs(vy) <= EPS:
        return _run_along_x_2d(cg, min(px, qx), max(px, qx), py)
    if abs(vx) <= EPS:
        return _run_along_y_2d(cg, px, min(py, qy), max(py, qy))
    s0, f = cg.strides[0], cg.free_flat
    sx, sy = (1, 1 if vy > 0 else -1) if vx > 0 else (-1, 1 if vy > 0 else -1)
    i = math.floor(px + EPS) if sx > 0 else math.ceil(px - EPS) - 1  # first cell, in the
    j = math.floor(py + EPS) if sy > 0 else math.ceil(py - EPS) - 1  # direction of motion
    ax, ay = abs(vx), abs(vy)
    a = (i + 1 - px) if sx > 0 else (px - i)  # x-distance to the first vertical line
    b = (j + 1 - py) if sy > 0 else (py - j)
    kx = max(0, math.ceil(ax - EPS - a))  # vertical lines crossed before the end
    ky = max(0, math.ceil(ay - EPS - b))
    # diff = a*ay - b*ax; |diff| / |v| is the distance from the next vertex to the line
    diff, tie = a * ay - b * ax, EPS * math.hypot(vx, vy)
    step_x, step_y = sx * s0, sy
    idx = (i + 1) * s0 + (j + 1)
    if not f[idx]:
        return False
    while kx and ky:
        if diff < -tie:  # the vertical line comes first
            idx += step_x
            diff += ay
            kx -= 1
        elif diff > tie:
            idx += step_y
            diff -= ax
            ky -= 1
        else:  # through a vertex, to the diagonal cell
            if not (f[idx + step_x] or f[idx + step_y]):
                return False
            idx += step_x + step_y
            diff += ay - ax
            kx -= 1
            ky -= 1
        if not f[idx]:
            return False
    step, count = (step_x, kx) if kx else (step_y, ky)  # a straight run of cells remains
    return all(f[idx + step : idx + step * (count + 1) : step]) if count else True


def _breakpoints(p: np.ndarray, v: np.ndarray) -> list[float]:
    """Sorted parameters t in [0, 1] where ``p + t v`` crosses a grid line/plane,
    with 0 and 1, merged when closer than ``EPS`` along the segment."""
    ts = [0.0, 1.0]
    for x, dx in zip(p, v, strict=True):
        if abs(dx) > EPS:
            lo, hi = sorted((x, x + dx))
            ts.extend((k - x) / dx for k in range(math.ceil(lo), math.floor(hi) + 1))
    ts = sorted(t for t in ts if 0.0 <= t <= 1.0)
    tol = EPS / float(np.max(np.abs(v)))
    merged = [ts[0]]
    for t in ts[1:]:
        if t - merged[-1] > tol:
            merged.append(t)
    merged[-1] = 1.0
    return merged


def zero_los_nd(cg: CellGrid, p: Point, q: Point) -> bool:
    """Δ = 0 line of sight in any dimension (the local-cube reach-set rule).

    The segment is cut at every crossing with a grid line/plane. Each piece
    lies in a fixed set of cells (those whose closed boxes contain it); the
    segment can be "in" the free ones. At each crossing point the reachable
    set spreads across faces of free cells around that point and is then
    restricted to the next piece's cells; it must never become empty.
    """
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    if not (zero_point_ok(cg, p) and zero_point_ok(cg, q)):
        return False
    v = q - p
    if float(np.max(np.abs(v))) <= EPS:
        return True
    ts = _breakpoints(p, v)
    state = None
    for k in range(len(ts) - 1):
        piece = {c for c in around_cells(p + 0.5 * (ts[k] + ts[k + 1]) * v) if cg.is_free(c)}
        if state is None:
            state = piece
        else:
            around = {c for c in around_cells(p + ts[k] * v) if cg.is_free(c)}
            state = spread(state, around) & piece
        if not state:
            return False
    return True
