"""Hybrid A* (``hevc_otpa.hybrid.hybrid_astar``) against independent truth.

* Δ-safety of the returned polyline by the brute-force exact checker
  (``brute.py``), and of the arcs between the poses by brute-force point
  distances sampled on the reconstructed arcs;
* kinematics, recomputed from the returned poses: the heading change over
  every chord is at most that of an arc of radius R with that chord, the
  chord direction is the mean of its end headings (forward) or its opposite
  (reverse), the circle through consecutive positions has radius ≥ R;
* start pose and goal (position, heading) reached exactly;
* Dubins: obstacle-free lengths equal an independent constructive reference
  (tangent lines between turning circles, three-circle chains) and the
  closed forms of simple cases;
* determinism, reverse motion, errors and limits.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import brute
import hevc_otpa as ho
from hevc_otpa.hybrid import hybrid_astar


def wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def arc_lengths(poses):
    """Arc length of each chord of an arc with the end headings of the poses."""
    c = np.linalg.norm(np.diff(poses[:, :2], axis=0), axis=1)
    half = np.abs(wrap(np.diff(poses[:, 2]))) / 2
    with np.errstate(invalid="ignore", divide="ignore"):
        f = np.where(half > 1e-12, half / np.sin(half), 1.0)
    return c * f


def check_kinematics(res, start, start_heading, goal, goal_heading, radius, tol=1e-6):
    poses = res.extra["poses"]
    dirs = res.extra["directions"]
    assert poses.shape == (len(res.path), 3) and dirs.shape == (len(poses) - 1,)
    np.testing.assert_allclose(poses[0, :2], start, atol=1e-12)
    assert abs(wrap(poses[0, 2] - start_heading)) < 1e-12
    np.testing.assert_allclose(poses[-1, :2], goal, atol=1e-5 * radius)
    if goal_heading is not None:
        assert abs(wrap(poses[-1, 2] - goal_heading)) < 1e-6
    d = np.diff(poses[:, :2], axis=0)
    chord = np.linalg.norm(d, axis=1)
    assert np.all(chord > 0)
    dth = wrap(np.diff(poses[:, 2]))
    # an arc of curvature <= 1/R with chord c turns by at most 2 asin(c / 2R)
    bound = 2 * np.arcsin(np.minimum(1.0, chord / (2 * radius)))
    assert np.all(np.abs(dth) <= bound + tol)
    # the chord of an arc points along the mean heading (driving direction)
    phi = np.arctan2(d[:, 1], d[:, 0])
    mean = poses[:-1, 2] + dth / 2
    err = wrap(phi - mean - np.where(dirs < 0, np.pi, 0.0))
    assert np.all(np.abs(err) < 1e-6)
    # circumradius of consecutive positions (same driving direction) >= R
    p = poses[:, :2]
    for i in range(len(p) - 2):
        if dirs[i] != dirs[i + 1]:
            continue
        a, b, c = p[i], p[i + 1], p[i + 2]
        area2 = abs((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
        if area2 < 1e-15:
            continue
        rad = np.linalg.norm(b - a) * np.linalg.norm(c - b) * np.linalg.norm(c - a) / (2 * area2)
        assert rad >= radius * (1 - 1e-6), (i, rad, radius)


def arc_points(poses, dirs, per=4):
    """Points sampled strictly inside the arcs between consecutive poses."""
    out = []
    for (x0, y0, t0), (x1, y1, t1), dr in zip(poses[:-1], poses[1:], dirs, strict=True):
        dth = float(wrap(t1 - t0))
        for f in np.arange(1, per + 1) / (per + 1):
            if abs(dth) < 1e-12:
                out.append((x0 + f * (x1 - x0), y0 + f * (y1 - y0)))
                continue
            # circle through both poses tangent to their headings
            c = math.hypot(x1 - x0, y1 - y0)
            rho = c / (2 * abs(math.sin(dth / 2)))
            k = math.copysign(1.0, dth) * dr / rho  # signed curvature per signed length
            s = dr * f * rho * abs(dth)
            t = t0 + k * s
            out.append(
                (x0 + (math.sin(t) - math.sin(t0)) / k, y0 - (math.cos(t) - math.cos(t0)) / k)
            )
    return np.array(out)


@pytest.mark.parametrize("density", ["sparse", "moderate", "dense"])
@pytest.mark.parametrize("delta_cells", [0.0, 0.5, 1.0])
def test_delta_safe_and_kinematic_on_generated_maps(density, delta_cells):
    res = 0.1
    occ = ho.maps.random_map(density, (48, 40), seed=11)
    g = ho.OccupancyGrid(occ, res, (-1.0, 0.5))
    delta = delta_cells * res
    # endpoints with room to manoeuvre: a cell centre at D = Δ can often only
    # translate along an axis (e.g. in a one-cell corridor at Δ = half a cell)
    starts, goals = ho.maps.random_queries(g, 10, clearance=delta + 1.5 * res, seed=4)
    rng = np.random.default_rng(5)
    radius = 1.5 * res
    found = 0
    for k, (a, b) in enumerate(zip(starts, goals, strict=True)):
        # roughly towards the goal (a random heading often faces a wall point-blank)
        h0 = float(math.atan2(*(b - a)[::-1]) + rng.uniform(-0.7, 0.7))
        h1 = None if k % 2 else float(rng.uniform(-np.pi, np.pi))
        try:
            r = hybrid_astar(
                g,
                a,
                b,
                delta,
                start_heading=h0,
                goal_heading=h1,
                turning_radius=radius,
                max_expansions=30000,
            )
        except ho.NoPathError:
            continue
        found += 1
        assert r.method == "hybrid-astar"
        check_kinematics(r, a, h0, b, h1, radius)
        ref = brute.path_min_clearance(g, r.path)
        assert abs(r.min_clearance - ref) <= 1e-9
        if delta > 0:
            assert brute.is_delta_safe(g, r.path, delta)
        else:
            assert brute.is_zero_valid(g, r.path)
        pts = arc_points(r.extra["poses"], r.extra["directions"])
        d = brute.point_distance(g, pts)
        assert d.min() >= delta - 1e-9
        assert r.length == pytest.approx(np.linalg.norm(np.diff(r.path, axis=0), axis=1).sum())
        np.testing.assert_allclose(
            r.extra["arc_length"], arc_lengths(r.extra["poses"]).sum(), rtol=1e-6
        )
    assert found >= 3, f"only {found} of 10 queries planned"


@pytest.mark.parametrize("density", ["sparse", "moderate", "dense"])
def test_reverse_paths_delta_safe_and_kinematic(density):
    res = 0.05
    delta = 0.5 * res
    occ = ho.maps.random_map(density, (40, 40), seed=21)
    g = ho.OccupancyGrid(occ, res)
    starts, goals = ho.maps.random_queries(g, 8, clearance=delta + 1.5 * res, seed=6)
    rng = np.random.default_rng(7)
    found = 0
    for k, (a, b) in enumerate(zip(starts, goals, strict=True)):
        h0 = float(rng.uniform(-np.pi, np.pi))  # any heading: it may back up
        h1 = None if k % 2 else float(rng.uniform(-np.pi, np.pi))
        try:
            r = hybrid_astar(
                g,
                a,
                b,
                delta,
                start_heading=h0,
                goal_heading=h1,
                reverse=True,
                max_expansions=30000,
            )
        except ho.NoPathError:
            continue
        found += 1
        assert r.extra["reverse"] and r.extra["turning_radius"] == pytest.approx(2 * res)
        check_kinematics(r, a, h0, b, h1, 2 * res)
        assert brute.is_delta_safe(g, r.path, delta)
        pts = arc_points(r.extra["poses"], r.extra["directions"])
        assert brute.point_distance(g, pts).min() >= delta - 1e-9
    assert found >= 4, f"only {found} of 8 queries planned"


def test_free_goal_heading_ends_straight_at_the_goal(empty):
    rng = np.random.default_rng(3)
    for _ in range(10):
        a, b = rng.uniform(6, 14, size=(2, 2))
        h0 = float(rng.uniform(-np.pi, np.pi))
        r = hybrid_astar(empty, a, b, 0.1, start_heading=h0, turning_radius=0.8)
        poses = r.extra["poses"]
        check_kinematics(r, a, h0, b, None, 0.8)
        # the last piece drives straight at the goal: constant final heading,
        # pointing from the second-last pose to the goal
        d = poses[-1, :2] - poses[-2, :2]
        assert abs(wrap(math.atan2(d[1], d[0]) - poses[-1, 2])) < 1e-6
        assert abs(wrap(poses[-1, 2] - poses[-2, 2])) < 1e-9


def test_zero_clearance_arcs_stay_outside_obstacles():
    occ = ho.maps.random_map("dense", (40, 40), seed=3)
    g = ho.OccupancyGrid(occ, 1.0)
    starts, goals = ho.maps.random_queries(g, 6, seed=8)
    found = 0
    for a, b in zip(starts, goals, strict=True):
        try:
            r = hybrid_astar(g, a, b, 0.0, turning_radius=1.5, max_expansions=30000)
        except ho.NoPathError:
            continue
        found += 1
        poses, dirs = r.extra["poses"], r.extra["directions"]
        curved = np.abs(wrap(np.diff(poses[:, 2]))) > 1e-12
        pts = arc_points(poses, dirs, per=6).reshape(len(dirs), 6, 2)[curved].reshape(-1, 2)
        if len(pts):
            assert brute.point_distance(g, pts).min() > 0
        assert brute.is_zero_valid(g, r.path)
    assert found >= 3


def test_deterministic():
    occ = ho.maps.random_map("moderate", (48, 48), seed=2)
    g = ho.OccupancyGrid(occ, 0.05)
    (a, *_), (b, *_) = ho.maps.random_queries(g, 1, clearance=0.05, seed=1)
    kw = dict(start_heading=1.0, goal_heading=-2.0, max_expansions=50000)
    r1 = hybrid_astar(g, a, b, 0.05, **kw)
    r2 = hybrid_astar(g, a, b, 0.05, **kw)
    assert np.array_equal(r1.extra["poses"], r2.extra["poses"])
    assert r1.nodes_expanded == r2.nodes_expanded


# --------------------------------------------------------------------- Dubins


def dubins_reference(s, t, r):
    """Shortest Dubins length by construction: for each pair of turning circles
    the outer/inner tangent (CSC) and the chains of three circles (CCC)."""

    def centre(p, side):  # side +1 left, -1 right
        return np.array([p[0] - side * r * math.sin(p[2]), p[1] + side * r * math.cos(p[2])])

    def turn(h_from, h_to, side):
        return ((side * (h_to - h_from)) % (2 * math.pi)) * r

    best = math.inf
    for s1 in (1, -1):
        for s3 in (1, -1):
            c1, c3 = centre(s, s1), centre(t, s3)
            v = c3 - c1
            dist = float(np.linalg.norm(v))
            psi = math.atan2(v[1], v[0])
            if s1 == s3:  # outer tangent: parallel to the centre line
                ell, phi = dist, psi
            elif dist >= 2 * r:  # inner tangent
                ell = math.sqrt(dist * dist - 4 * r * r)
                phi = psi + s1 * math.atan2(2 * r, ell)
            else:
                ell = None
            if ell is not None:
                best = min(best, turn(s[2], phi, s1) + ell + turn(phi, t[2], s3))
            if s1 == s3 and 0 < dist <= 4 * r:  # CCC
                m = (c1 + c3) / 2
                hgt = math.sqrt(max(0.0, 4 * r * r - dist * dist / 4))
                perp = np.array([-v[1], v[0]]) / dist
                for cm in (m + hgt * perp, m - hgt * perp):
                    p1, p2 = (c1 + cm) / 2, (cm + c3) / 2
                    h1 = math.atan2(p1[1] - c1[1], p1[0] - c1[0]) + s1 * math.pi / 2
                    h2 = math.atan2(p2[1] - cm[1], p2[0] - cm[0]) - s1 * math.pi / 2
                    best = min(best, turn(s[2], h1, s1) + turn(h1, h2, -s1) + turn(h2, t[2], s1))
    return best


@pytest.fixture(scope="module")
def empty():
    return ho.OccupancyGrid(np.zeros((200, 200), dtype=bool), 0.1)


def test_dubins_lengths_match_constructive_reference(empty):
    rng = np.random.default_rng(12)
    for _ in range(25):
        a = rng.uniform(8, 12, size=2)
        b = rng.uniform(8, 12, size=2)
        h0, h1 = rng.uniform(-np.pi, np.pi, size=2)
        radius = float(rng.uniform(0.3, 1.5))
        r = hybrid_astar(
            empty, a, b, 0.05, start_heading=h0, goal_heading=h1, turning_radius=radius
        )
        ref = dubins_reference((*a, h0), (*b, h1), radius)
        got = arc_lengths(r.extra["poses"]).sum()
        assert got == pytest.approx(ref, rel=1e-6, abs=1e-9)
        assert r.length <= got + 1e-12  # chords are never longer than their arcs
        assert got >= np.linalg.norm(b - a) - 1e-12
        check_kinematics(r, a, h0, b, h1, radius)


def test_dubins_closed_forms(empty):
    radius = 1.0
    # straight ahead: the segment itself
    r = hybrid_astar(empty, (5, 5), (9, 5), start_heading=0.0, goal_heading=0.0)
    assert arc_lengths(r.extra["poses"]).sum() == pytest.approx(4.0, abs=1e-9)
    assert r.length == pytest.approx(4.0, abs=1e-9)
    # quarter circle to the left
    r = hybrid_astar(
        empty, (5, 5), (6, 6), start_heading=0.0, goal_heading=np.pi / 2, turning_radius=radius
    )
    assert arc_lengths(r.extra["poses"]).sum() == pytest.approx(np.pi / 2, rel=1e-9)
    # U-turn to the right: a half circle
    r = hybrid_astar(
        empty, (10, 10), (10, 8), start_heading=0.0, goal_heading=np.pi, turning_radius=radius
    )
    assert arc_lengths(r.extra["poses"]).sum() == pytest.approx(np.pi, rel=1e-9)
    # free goal heading, goal straight ahead: a straight line
    r = hybrid_astar(empty, (5, 5), (5, 9), start_heading=np.pi / 2, turning_radius=radius)
    assert r.length == pytest.approx(4.0, abs=1e-9)
    assert np.allclose(r.extra["poses"][:, 2], np.pi / 2)


# -------------------------------------------------------------------- reverse


def corridor_grid():
    """A room (x < 10 cells) and a dead-end corridor 3 cells wide along +x."""
    occ = np.ones((40, 24), dtype=bool)
    occ[1:10, 1:23] = False  # room
    occ[10:35, 10:13] = False  # corridor y in [10, 13], dead end at x = 35
    return ho.OccupancyGrid(occ, 1.0)


def test_reverse_backs_out_of_a_dead_end():
    g = corridor_grid()
    kw = dict(start_heading=0.0, goal_heading=np.pi / 2, turning_radius=3.0, clearance=0.4)
    start, goal = (30.5, 11.5), (5.5, 18.5)
    with pytest.raises(ho.NoPathError):  # forward only: no room to turn
        hybrid_astar(g, start, goal, reverse=False, max_expansions=200000, **kw)
    r = hybrid_astar(g, start, goal, reverse=True, max_expansions=200000, **kw)
    dirs = r.extra["directions"]
    assert (dirs < 0).any() and set(np.unique(dirs)) <= {-1, 1}
    check_kinematics(r, start, 0.0, goal, np.pi / 2, 3.0)
    assert brute.is_delta_safe(g, r.path, 0.4)
    assert brute.point_distance(g, arc_points(r.extra["poses"], dirs)).min() >= 0.4 - 1e-9


# --------------------------------------------------------------------- errors


def test_bad_input_raises_clear_errors(empty):
    occ = np.zeros((20, 20), dtype=bool)
    occ[5, 5] = True
    g = ho.OccupancyGrid(occ, 1.0)
    with pytest.raises(ho.InvalidInputError, match="start .* is blocked"):
        hybrid_astar(g, (5.5, 5.5), (15.5, 15.5))
    with pytest.raises(ho.InvalidInputError, match="goal .* is blocked"):
        hybrid_astar(g, (1.5, 1.5), (5.5, 5.5))
    with pytest.raises(ho.InvalidInputError, match="start must be finite"):
        hybrid_astar(g, (np.nan, 1.5), (15.5, 15.5))
    with pytest.raises(ho.InvalidInputError, match=r"goal must have shape \(2,\)"):
        hybrid_astar(g, (1.5, 1.5), (15.5, 15.5, 0.0))
    with pytest.raises(ho.InvalidInputError, match="start_heading must be finite"):
        hybrid_astar(g, (1.5, 1.5), (15.5, 15.5), start_heading=np.inf)
    with pytest.raises(ho.InvalidInputError, match="goal_heading must be finite"):
        hybrid_astar(g, (1.5, 1.5), (15.5, 15.5), goal_heading=np.nan)
    for bad in (0.0, -1.0, np.nan):
        with pytest.raises(ho.InvalidInputError, match="turning_radius"):
            hybrid_astar(g, (1.5, 1.5), (15.5, 15.5), turning_radius=bad)
    with pytest.raises(ho.InvalidInputError, match="step must be > 0"):
        hybrid_astar(g, (1.5, 1.5), (15.5, 15.5), step=0.0)
    with pytest.raises(ho.InvalidInputError, match="heading_bins"):
        hybrid_astar(g, (1.5, 1.5), (15.5, 15.5), heading_bins=0)
    with pytest.raises(ho.InvalidInputError, match="clearance must be >= 0"):
        hybrid_astar(g, (1.5, 1.5), (15.5, 15.5), clearance=-0.1)
    with pytest.raises(ho.InvalidInputError, match="reverse_cost"):
        hybrid_astar(g, (1.5, 1.5), (15.5, 15.5), reverse=True, reverse_cost=0.5)
    with pytest.raises(ho.InvalidInputError, match="outside the grid"):
        hybrid_astar(g, (1.5, 1.5), (25.5, 15.5))
    g3 = ho.OccupancyGrid(np.zeros((8, 8, 8), dtype=bool), 1.0)
    with pytest.raises(ho.InvalidInputError, match="2D only"):
        hybrid_astar(g3, (1.5, 1.5), (5.5, 5.5))
    with pytest.raises(ho.InvalidInputError, match="grid must be an OccupancyGrid"):
        hybrid_astar(occ, (1.5, 1.5), (5.5, 5.5))


def test_limits_and_unreachable():
    occ = np.zeros((30, 30), dtype=bool)
    occ[15, :] = True  # a wall across the map
    g = ho.OccupancyGrid(occ, 1.0)
    with pytest.raises(ho.NoPathError) as e:
        hybrid_astar(g, (3.5, 3.5), (27.5, 3.5))
    assert not isinstance(e.value, ho.SearchLimitError)
    occ[15, 28:] = False  # a gap: reachable, but not in 5 expansions
    g = ho.OccupancyGrid(occ, 1.0)
    with pytest.raises(ho.SearchLimitError, match="max_expansions"):
        hybrid_astar(g, (3.5, 3.5), (27.5, 3.5), max_expansions=5)
    r = hybrid_astar(g, (3.5, 3.5), (27.5, 3.5), turning_radius=1.0)
    assert brute.is_zero_valid(g, r.path)
