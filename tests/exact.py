"""Exact (rational) checker of returned paths, for the tests and the benchmark.

Independent of the Rust core: Python ``fractions.Fraction`` on the binary
values of the floats, and a different formulation.

* The obstacle set O is the union of the closed occupied cells
  ``[o + s·i, o + s·(i+1)]`` (exact rationals from the float ``o`` and ``s``)
  plus everything outside the grid's closed box.
* Δ > 0: a segment is safe when its distance to every occupied box and to the
  outside is ≥ Δ, compared as squares. Segment–box distance: 0 when the
  segment meets the box (slab clipping); otherwise the minimum over the
  end-point-to-box distances, the box-corner-to-segment distances and (3D)
  the box-edge-to-segment distances (between disjoint convex polytopes the
  closest pair involves a vertex, or an edge–edge pair).
* Δ = 0: every point of the segment is valid — the free cells among those
  whose closure contains it are non-empty and face-connected (no interior of
  O, no pinch). Validity is constant between consecutive plane crossings, so
  the end points, the crossings and one point per piece decide.

A float pre-filter (numpy) skips boxes farther than Δ + 1e-6 cells, a margin
a million times the float error; everything closer is decided exactly.
"""

from __future__ import annotations

import math
from fractions import Fraction as F
from itertools import product

import numpy as np

from brute import boxes as float_boxes
from brute import segment_boxes_distance


class ExactGrid:
    """A grid's occupancy with its exact world frame."""

    def __init__(self, grid):
        self.occ = np.asarray(grid.occupied, dtype=bool)
        self.shape = self.occ.shape
        self.d = self.occ.ndim
        self.s_f = float(grid.resolution)
        self.o_f = np.asarray(grid.origin, dtype=np.float64)
        self.s = F(self.s_f)
        self.o = [F(float(v)) for v in self.o_f]
        self.idx = np.argwhere(self.occ)
        self.lo_f, self.hi_f = float_boxes(self.occ, self.s_f, self.o_f)

    def plane(self, a: int, k: int) -> F:
        return self.o[a] + self.s * k

    def blocked(self, c) -> bool:
        if any(k < 0 or k >= n for k, n in zip(c, self.shape, strict=True)):
            return True
        return bool(self.occ[tuple(c)])

    def near(self, p, q, r: float) -> np.ndarray:
        """Indices of the occupied cells within float distance r of p → q."""
        if len(self.idx) == 0:
            return np.zeros(0, dtype=int)
        d = segment_boxes_distance(p, q, self.lo_f, self.hi_f)
        return np.flatnonzero(d <= r + 1e-6 * self.s_f)

    def box(self, i: int):
        c = self.idx[i]
        return (
            [self.plane(a, int(c[a])) for a in range(self.d)],
            [self.plane(a, int(c[a]) + 1) for a in range(self.d)],
        )


# --------------------------------------------------------------- Δ > 0 pieces
def _dot(u, v):
    return sum(a * b for a, b in zip(u, v, strict=True))


def _sub(u, v):
    return [a - b for a, b in zip(u, v, strict=True)]


def point_box_d2(x, lo, hi) -> F:
    s = F(0)
    for a in range(len(x)):
        g = lo[a] - x[a] if x[a] < lo[a] else (x[a] - hi[a] if x[a] > hi[a] else F(0))
        s += g * g
    return s


def point_segment_d2(x, p, q) -> F:
    v = _sub(q, p)
    vv = _dot(v, v)
    t = F(0) if vv == 0 else min(F(1), max(F(0), _dot(_sub(x, p), v) / vv))
    y = [p[a] + t * v[a] for a in range(len(p))]
    w = _sub(x, y)
    return _dot(w, w)


def segment_segment_d2(p1, q1, p2, q2) -> F:
    """Closest points of two segments (Ericson, Real-Time Collision Detection
    §5.1.9), exact in rational arithmetic."""
    d1, d2, r = _sub(q1, p1), _sub(q2, p2), _sub(p1, p2)
    a, e, f = _dot(d1, d1), _dot(d2, d2), _dot(d2, r)

    def clamp(x):
        return min(F(1), max(F(0), x))

    if a == 0 and e == 0:
        return _dot(r, r)
    if a == 0:
        s, t = F(0), clamp(f / e)
    else:
        c = _dot(d1, r)
        if e == 0:
            t, s = F(0), clamp(-c / a)
        else:
            b = _dot(d1, d2)
            den = a * e - b * b
            s = clamp((b * f - c * e) / den) if den != 0 else F(0)
            t = (b * s + f) / e
            if t < 0:
                t, s = F(0), clamp(-c / a)
            elif t > 1:
                t, s = F(1), clamp((b - c) / a)
    c1 = [p1[i] + s * d1[i] for i in range(len(p1))]
    c2 = [p2[i] + t * d2[i] for i in range(len(p2))]
    w = _sub(c1, c2)
    return _dot(w, w)


def segment_meets_box(p, q, lo, hi) -> bool:
    t0, t1 = F(0), F(1)
    for a in range(len(p)):
        d = q[a] - p[a]
        if d == 0:
            if p[a] < lo[a] or p[a] > hi[a]:
                return False
            continue
        ta, tb = (lo[a] - p[a]) / d, (hi[a] - p[a]) / d
        if ta > tb:
            ta, tb = tb, ta
        t0, t1 = max(t0, ta), min(t1, tb)
        if t0 > t1:
            return False
    return True


def segment_box_d2(p, q, lo, hi) -> F:
    if segment_meets_box(p, q, lo, hi):
        return F(0)
    best = min(point_box_d2(p, lo, hi), point_box_d2(q, lo, hi))
    d = len(p)
    corners = [list(c) for c in product(*[(lo[a], hi[a]) for a in range(d)])]
    if d == 2:
        for c in corners:
            best = min(best, point_segment_d2(c, p, q))
    else:
        for i, ci in enumerate(corners):
            for cj in corners[i + 1 :]:
                if sum(x != y for x, y in zip(ci, cj, strict=True)) == 1:  # a box edge
                    best = min(best, segment_segment_d2(p, q, ci, cj))
    return best


def outside_distance(eg: ExactGrid, x) -> F:
    """Exact distance from x to the outside of the grid box (0 if on/outside)."""
    best = None
    for a in range(eg.d):
        lo, hi = eg.plane(a, 0), eg.plane(a, eg.shape[a])
        g = min(x[a] - lo, hi - x[a])
        if g <= 0:
            return F(0)
        best = g if best is None else min(best, g)
    return best


# ---------------------------------------------------------------- Δ = 0 pieces
def point_valid_zero(eg: ExactGrid, x) -> bool:
    """The free cells whose closure contains x are non-empty and face-connected."""
    options = []
    for a in range(eg.d):
        k = math.floor((x[a] - eg.o[a]) / eg.s)
        options.append((k - 1, k) if x[a] == eg.plane(a, k) else (k,))
    free = [c for c in product(*options) if not eg.blocked(c)]
    if not free:
        return False
    seen, todo = {free[0]}, [free[0]]
    while todo:
        c = todo.pop()
        for o in free:
            if o not in seen and sum(abs(i - j) for i, j in zip(c, o, strict=True)) == 1:
                seen.add(o)
                todo.append(o)
    return len(seen) == len(free)


def segment_valid_zero(eg: ExactGrid, p, q) -> bool:
    ts = {F(0), F(1)}
    for a in range(eg.d):
        d = q[a] - p[a]
        if d == 0:
            continue
        ka = math.floor((min(p[a], q[a]) - eg.o[a]) / eg.s)
        kb = math.floor((max(p[a], q[a]) - eg.o[a]) / eg.s)
        for k in range(ka, kb + 2):
            t = (eg.plane(a, k) - p[a]) / d
            if 0 < t < 1:
                ts.add(t)
    ts = sorted(ts)
    pts = list(ts) + [(u + v) / 2 for u, v in zip(ts, ts[1:], strict=False)]
    return all(point_valid_zero(eg, [p[a] + t * (q[a] - p[a]) for a in range(eg.d)]) for t in pts)


# -------------------------------------------------------------------- paths
def path_violations(eg: ExactGrid, path, delta: float) -> list[str]:
    """Exact Δ-safety of the float waypoints ``path`` (K, d): the list of
    violations found (empty = safe)."""
    path = np.asarray(path, dtype=np.float64)
    dq = F(float(delta))
    exact = [[F(float(v)) for v in x] for x in path]
    out = []
    segs = list(range(len(path) - 1)) or [None]
    for i in segs:
        a, b = (0, 0) if i is None else (i, i + 1)
        p, q = exact[a], exact[b]
        if delta > 0:
            for x in (p, q):
                if outside_distance(eg, x) < dq:
                    out.append(f"segment {i}: an end point is closer than Δ to the grid's outside")
            for k in eg.near(path[a], path[b], float(delta)):
                lo, hi = eg.box(int(k))
                if segment_box_d2(p, q, lo, hi) < dq * dq:
                    out.append(f"segment {i}: closer than Δ to cell {eg.idx[k].tolist()}")
        else:
            if len(eg.near(path[a], path[b], 0.0)) == 0 and all(
                outside_distance(eg, x) > 0 for x in (p, q)
            ):
                continue  # farther than 1e-6 cells from every obstacle
            if not segment_valid_zero(eg, p, q):
                out.append(f"segment {i}: breaks the Δ = 0 rules")
    return out


def min_clearance_not_above(eg: ExactGrid, path, value: float) -> bool:
    """Whether the exact minimum of D over ``path`` is ≥ ``value``."""
    if value <= 0:
        return True
    path = np.asarray(path, dtype=np.float64)
    v = F(float(value))
    exact = [[F(float(x)) for x in w] for w in path]
    pairs = [(i, i + 1) for i in range(len(path) - 1)] or [(0, 0)]
    for a, b in pairs:
        for x in (exact[a], exact[b]):
            if outside_distance(eg, x) < v:
                return False
        for k in eg.near(path[a], path[b], float(value)):
            lo, hi = eg.box(int(k))
            if segment_box_d2(exact[a], exact[b], lo, hi) < v * v:
                return False
    return True


# ----------------------------------------------------------------- workload
#: awkward cell sizes (m): binary-friendly, decimal, thirds, tiny, large
RESOLUTIONS = (0.05, 0.1, 0.3, 1.0 / 3.0, 0.7, 1.0, 2.5, 1e-3, 123.456)
#: every planner of ``ho.plan`` per grid dimension
METHODS_2D = ("hevc", "astar", "theta*", "lazy-theta*", "visgraph", "hybrid-astar", "rrt-connect")
METHODS_3D = ("hevc", "astar", "theta*", "lazy-theta*", "rrt-connect")


def random_case(rng: np.random.Generator, method: str | None = None):
    """A seeded planning problem on a small random grid: ``(grid, start, goal,
    clearance, method, options)``. Random resolution and origin (including a
    UTM-like one), Δ = 0, on and a few ulps around half-integers of the cell
    size, or uniform; ends on the half-cell lattice (computed as a user would,
    ``origin + s*u``) or anywhere in free cells."""
    import hevc_otpa as ho

    dim = 2 if method in METHODS_2D and method not in METHODS_3D else int(rng.choice([2, 3]))
    if method is None:
        method = str(rng.choice(METHODS_2D if dim == 2 else METHODS_3D))
    if method in ("visgraph", "hybrid-astar"):
        dim = 2
    shape = tuple(int(n) for n in rng.integers(3, 13 if dim == 2 else 7, size=dim))
    occ = rng.random(shape) < rng.uniform(0.0, 0.35)
    s = float(rng.choice(RESOLUTIONS)) if rng.random() < 0.8 else float(rng.uniform(1e-3, 10))
    kind = rng.integers(3)
    origin = (
        np.zeros(dim)
        if kind == 0
        else rng.uniform(-50, 50, dim)
        if kind == 1
        else np.array([4.9e6, 5.3e6, 120.0][:dim]) + rng.uniform(-1, 1, dim)
    )
    grid = ho.OccupancyGrid(occ, resolution=s, origin=tuple(float(v) for v in origin))
    mode = rng.integers(4)
    if method == "visgraph" or mode == 0:
        delta = 0.0
    elif mode == 1:
        delta = int(rng.integers(1, 4)) * s / 2
    elif mode == 2:
        delta = int(rng.integers(1, 4)) * s / 2
        for _ in range(int(rng.integers(1, 3))):
            delta = float(np.nextafter(delta, np.inf if rng.random() < 0.5 else 0.0))
    else:
        delta = float(rng.uniform(0.0, 1.5 * s))
    pts = []
    for _ in range(64):
        if rng.random() < 0.7:  # the half-cell lattice, as a user computes it
            u = rng.integers(0, 2 * np.asarray(shape) + 1) / 2.0
            x = np.asarray(origin) + s * u
        else:
            x = np.asarray(origin) + s * rng.uniform(0, np.asarray(shape))
        try:
            grid._core.check_endpoint(list(x), delta, "end")
            pts.append(x)
        except ValueError:
            pass
        if len(pts) == 2:
            break
    if len(pts) < 2:
        return None
    options = {}
    if method == "rrt-connect":
        options = {"timeout": 0.05, "seed": int(rng.integers(1, 2**31))}
    return grid, pts[0], pts[1], delta, method, options


def check_result(eg: ExactGrid, res, clearance: float, start, goal, grid) -> list[str]:
    """Everything the API promises about a returned path, checked exactly."""
    problems = path_violations(eg, res.path, clearance)
    if clearance > 0 and not res.min_clearance >= clearance:
        problems.append(f"min_clearance {res.min_clearance!r} < Δ = {clearance!r}")
    if not min_clearance_not_above(eg, res.path, res.min_clearance):
        problems.append(f"min_clearance {res.min_clearance!r} is above the exact minimum")
    tol = grid.snap_tolerance()
    for name, want, got in (("start", start, res.path[0]), ("goal", goal, res.path[-1])):
        if np.any(np.abs(np.asarray(got) - np.asarray(want)) > tol):
            problems.append(f"path {name} {got.tolist()} is not the given {name} {list(want)}")
    return problems
