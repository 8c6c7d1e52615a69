"""Independent, exact, brute-force geometry checker for the test suite.

Deliberately a different formulation from the planners' code: numpy over
ALL occupied cells at once, world units, closed-form distances.

* The obstacle set O is the union of the closed boxes of the occupied cells
  plus everything outside the grid's closed box; D(x) is the distance to O.
* Segment-to-box distance: 0 when the segment meets the closed box (slab
  clipping); otherwise, in 2D, the minimum of the end-point-to-box and
  box-corner-to-segment distances; in 3D, the minimum of the
  end-point-to-box distances and the 12 box edges' segment-to-segment
  distances. (Between disjoint convex polytopes the closest pair involves
  a vertex, or in 3D an edge–edge pair.)
* Distance from a segment inside the grid box to the outside: the minimum
  over its end points; 0 if an end point is outside or on the boundary.
* Δ = 0 validity (2D), rules (a)–(c) of the design: the segment stays in the
  closed grid box, (a) misses the open interiors of the occupied cells,
  (b) has no piece of positive length along a grid line with both adjacent
  cells blocked (outside counts as blocked), (c) contains no pinch vertex.

Every function takes either a grid-like object (``occupied``,
``resolution``, ``origin``) or a bool array plus ``resolution`` / ``origin``.
"""

from __future__ import annotations

from itertools import product

import numpy as np


def unpack(grid, resolution=None, origin=None):
    """``(occupied bool ndarray, resolution float, origin (d,) float64)``."""
    if isinstance(grid, np.ndarray):
        occupied = grid.astype(bool)
        resolution = 1.0 if resolution is None else float(resolution)
        origin = np.zeros(occupied.ndim) if origin is None else np.asarray(origin, dtype=float)
    else:
        occupied = np.asarray(grid.occupied, dtype=bool)
        resolution = float(grid.resolution)
        origin = np.asarray(grid.origin, dtype=float)
    return occupied, resolution, origin


def boxes(grid, resolution=None, origin=None):
    """World ``(lo, hi)``, each (M, d), of every occupied cell's closed box."""
    occupied, s, o = unpack(grid, resolution, origin)
    idx = np.argwhere(occupied).astype(float)
    return o + s * idx, o + s * (idx + 1.0)


def grid_box(grid, resolution=None, origin=None):
    """World ``(lo, hi)``, each (d,), of the whole grid."""
    occupied, s, o = unpack(grid, resolution, origin)
    return o, o + s * np.asarray(occupied.shape, dtype=float)


# ---------------------------------------------------------------------------
# elementary distances (vectorised)
# ---------------------------------------------------------------------------


def point_box_distance(x, lo, hi):
    """Distance from point(s) x (..., d) to boxes [lo, hi] (M, d) → (..., M)."""
    x = np.asarray(x, dtype=float)[..., None, :]
    gap = np.maximum(np.maximum(lo - x, x - hi), 0.0)
    return np.sqrt(np.sum(gap * gap, axis=-1))


def point_segment_distance(x, a, b):
    """Distance from points x (..., d) to segments a → b (broadcast (..., d))."""
    x, a, b = (np.asarray(v, dtype=float) for v in (x, a, b))
    v = b - a
    vv = np.sum(v * v, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(vv > 0, np.sum((x - a) * v, axis=-1) / vv, 0.0)
    t = np.clip(t, 0.0, 1.0)
    return np.linalg.norm(a + t[..., None] * v - x, axis=-1)


def segment_segment_distance(a0, a1, b0, b1):
    """Exact distance between segments a0 → a1 and b0 → b1 (broadcast (..., d)).

    The squared distance is a convex quadratic on the unit square of the two
    parameters: its minimum is on the square's boundary (the four end-point
    to segment distances) or at the interior critical point when the lines
    are not parallel.
    """
    a0, a1, b0, b1 = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (a0, a1, b0, b1)))
    u, w, r = a1 - a0, b1 - b0, a0 - b0
    best = np.minimum.reduce(
        [
            point_segment_distance(a0, b0, b1),
            point_segment_distance(a1, b0, b1),
            point_segment_distance(b0, a0, a1),
            point_segment_distance(b1, a0, a1),
        ]
    )
    uu, uw, ww = (np.sum(x * y, axis=-1) for x, y in ((u, u), (u, w), (w, w)))
    ur, wr = np.sum(u * r, axis=-1), np.sum(w * r, axis=-1)
    denom = uu * ww - uw * uw
    ok = denom > 1e-12 * np.maximum(uu * ww, 1e-300)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(ok, (uw * wr - ww * ur) / denom, -1.0)
        t = np.where(ok, (uu * wr - uw * ur) / denom, -1.0)
    inner = ok & (s >= 0) & (s <= 1) & (t >= 0) & (t <= 1)
    gap = r + s[..., None] * u - t[..., None] * w
    return np.where(inner, np.minimum(best, np.linalg.norm(gap, axis=-1)), best)


def segment_hits_boxes(p, q, lo, hi):
    """(M,) bool: does the segment p → q meet the closed box [lo, hi] (slab clipping)."""
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    v = q - p
    t_min = np.zeros(len(lo))
    t_max = np.ones(len(lo))
    hit = np.ones(len(lo), dtype=bool)
    for a in range(len(p)):
        if v[a] == 0.0:
            hit &= (lo[:, a] <= p[a]) & (p[a] <= hi[:, a])
            continue
        with np.errstate(over="ignore"):  # tiny v[a]: ±inf is the right answer
            t1, t2 = (lo[:, a] - p[a]) / v[a], (hi[:, a] - p[a]) / v[a]
        t_min = np.maximum(t_min, np.minimum(t1, t2))
        t_max = np.minimum(t_max, np.maximum(t1, t2))
    return hit & (t_min <= t_max)


def box_corners(lo, hi):
    """(M, 2^d, d) corners of boxes."""
    d = lo.shape[1]
    masks = np.array(list(product((0, 1), repeat=d)), dtype=bool)  # (2^d, d)
    return np.where(masks[None], hi[:, None, :], lo[:, None, :])


def box_edges(lo, hi):
    """(M, 12, 2, 3) edge end points of 3D boxes."""
    corners = box_corners(lo, hi)  # index = 4 bx + 2 by + bz
    pairs = [(i, i ^ (1 << k)) for i in range(8) for k in range(3) if not i & (1 << k)]
    return np.stack([np.stack([corners[:, i], corners[:, j]], axis=1) for i, j in pairs], axis=1)


def segment_boxes_distance(p, q, lo, hi):
    """(M,) exact distances from the segment p → q to the closed boxes."""
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    if len(lo) == 0:
        return np.zeros(0)
    ends = np.minimum(point_box_distance(p, lo, hi), point_box_distance(q, lo, hi))
    if len(p) == 2:
        other = point_segment_distance(box_corners(lo, hi), p, q).min(axis=1)
    else:
        edges = box_edges(lo, hi)
        other = segment_segment_distance(edges[:, :, 0], edges[:, :, 1], p, q).min(axis=1)
    dist = np.minimum(ends, other)
    return np.where(segment_hits_boxes(p, q, lo, hi), 0.0, dist)


def outside_distance(x, glo, ghi):
    """Distance from point x to the outside of the grid box (0 if not strictly inside)."""
    x = np.asarray(x, dtype=float)
    return max(0.0, float(np.min(np.minimum(x - glo, ghi - x))))


# ---------------------------------------------------------------------------
# public checks
# ---------------------------------------------------------------------------


def point_distance(grid, points, resolution=None, origin=None):
    """Exact D at world points (N, d) → (N,) metres."""
    lo, hi = boxes(grid, resolution, origin)
    glo, ghi = grid_box(grid, resolution, origin)
    points = np.atleast_2d(np.asarray(points, dtype=float))
    out = np.empty(len(points))
    for k, x in enumerate(points):
        d_out = outside_distance(x, glo, ghi)
        d_box = point_box_distance(x, lo, hi).min() if len(lo) else np.inf
        out[k] = min(d_out, d_box)
    return out


def segment_distance(grid, p, q, resolution=None, origin=None):
    """Exact min over the segment p → q (world) of D, metres."""
    lo, hi = boxes(grid, resolution, origin)
    glo, ghi = grid_box(grid, resolution, origin)
    d_out = min(outside_distance(p, glo, ghi), outside_distance(q, glo, ghi))
    d_box = segment_boxes_distance(p, q, lo, hi).min() if len(lo) else np.inf
    return float(min(d_out, d_box))


def path_min_clearance(grid, path, resolution=None, origin=None):
    """Exact min of D over the polyline ``path`` (K, d), metres."""
    path = np.atleast_2d(np.asarray(path, dtype=float))
    if len(path) == 1:
        return float(point_distance(grid, path, resolution, origin)[0])
    return min(
        segment_distance(grid, a, b, resolution, origin)
        for a, b in zip(path[:-1], path[1:], strict=True)
    )


def is_delta_safe(grid, path, delta, tol=1e-9, resolution=None, origin=None):
    """True iff every point of the polyline has D ≥ delta - tol (metres)."""
    return path_min_clearance(grid, path, resolution, origin) >= delta - tol


def _blocked_padded(occupied):
    """Occupancy padded by one blocked cell: ``pad[i + 1, j + 1]`` is cell (i, j)."""
    return np.pad(occupied, 1, constant_values=True)


def segment_zero_valid(grid, p, q, tol=1e-9, resolution=None, origin=None):
    """Rules (a)–(c) for one 2D segment p → q (world points)."""
    occupied, s, o = unpack(grid, resolution, origin)
    if occupied.ndim != 2:
        raise NotImplementedError("brute Δ = 0 validity is 2D only")
    n = np.asarray(occupied.shape, dtype=float)
    p = (np.asarray(p, dtype=float) - o) / s  # cell units from here on
    q = (np.asarray(q, dtype=float) - o) / s
    if np.any(np.minimum(p, q) < -tol) or np.any(np.maximum(p, q) > n + tol):
        return False  # leaves the grid box
    pad = _blocked_padded(occupied)
    if np.linalg.norm(q - p) <= tol:  # a point: it must touch a free cell
        lo = np.floor(p - tol).astype(int) + 1
        hi = np.floor(p + tol).astype(int) + 1
        if pad[lo[0] : hi[0] + 1, lo[1] : hi[1] + 1].all():
            return False
    # (a) open interiors, shrunk by tol
    idx = np.argwhere(occupied).astype(float)
    if len(idx) and segment_hits_boxes(p, q, idx + tol, idx + 1.0 - tol).any():
        return False
    # (b) runs along grid lines
    for axis in (0, 1):
        other = 1 - axis
        if abs(q[other] - p[other]) > tol:
            continue
        line = np.round(p[other])
        if abs(p[other] - line) > tol:
            continue
        lo, hi = sorted((p[axis], q[axis]))
        ks = np.arange(np.floor(lo), np.ceil(hi))
        overlap = np.minimum(hi, ks + 1) - np.maximum(lo, ks)
        ks = ks[overlap > tol].astype(int)
        m = int(line)
        if axis == 0:  # along y = m: cells (k, m - 1) and (k, m)
            both = pad[ks + 1, m] & pad[ks + 1, m + 1]
        else:  # along x = m: cells (m - 1, k) and (m, k)
            both = pad[m, ks + 1] & pad[m + 1, ks + 1]
        if both.any():
            return False
    # (c) pinch vertices on the segment
    lo = np.floor(np.minimum(p, q) - tol).astype(int)
    hi = np.ceil(np.maximum(p, q) + tol).astype(int)
    xs, ys = np.meshgrid(np.arange(lo[0], hi[0] + 1), np.arange(lo[1], hi[1] + 1), indexing="ij")
    verts = np.stack([xs.ravel(), ys.ravel()], axis=1)
    verts = verts[np.all((verts >= 0) & (verts <= n.astype(int)), axis=1)]
    on = point_segment_distance(verts.astype(float), p, q) <= tol
    k, m = verts[on, 0], verts[on, 1]
    b00, b10, b01, b11 = pad[k, m], pad[k + 1, m], pad[k, m + 1], pad[k + 1, m + 1]
    pinch = (b00 & b11 & ~b10 & ~b01) | (b10 & b01 & ~b00 & ~b11)
    return not pinch.any()


def is_zero_valid(grid, path, tol=1e-9, resolution=None, origin=None):
    """True iff every segment of the 2D polyline ``path`` obeys rules (a)–(c)."""
    path = np.atleast_2d(np.asarray(path, dtype=float))
    if len(path) == 1:
        path = np.vstack([path, path])
    return all(
        segment_zero_valid(grid, a, b, tol, resolution, origin)
        for a, b in zip(path[:-1], path[1:], strict=True)
    )
