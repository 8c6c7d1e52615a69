"""Exact clearance and certified line of sight against the brute-force checker."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import brute
import hevc_otpa as ho


@st.composite
def grids(draw, ndim):
    shape = tuple(draw(st.integers(3, 12 if ndim == 2 else 6)) for _ in range(ndim))
    seed = draw(st.integers(0, 2**31))
    density = draw(st.sampled_from([0.0, 0.05, 0.15, 0.35]))
    rng = np.random.default_rng(seed)
    occ = rng.random(shape) < density
    res = draw(st.sampled_from([1.0, 0.25, 0.05]))
    origin = tuple(draw(st.sampled_from([0.0, -1.5, 2.25])) for _ in range(ndim))
    return ho.OccupancyGrid(occ, res, origin), rng


def _random_points(g, rng, n, margin=0.1):
    lo, hi = g.bounds
    span = hi - lo
    return rng.uniform(lo - margin * span, hi + margin * span, size=(n, g.ndim))


@pytest.mark.parametrize("ndim", [2, 3])
def test_point_clearance_matches_brute_force(ndim):
    @settings(max_examples=60)
    @given(grids(ndim))
    def check(gr):
        g, rng = gr
        pts = _random_points(g, rng, 40)
        # include lattice points (corners, edge midpoints, centres), where ties are exact
        lat = g.origin + g.resolution * rng.integers(0, 2 * min(g.shape) + 1, (20, ndim)) / 2
        pts = np.vstack([pts, lat])
        d, near = g.nearest_obstacle(pts)
        ref = brute.point_distance(g, pts)
        np.testing.assert_allclose(d, ref, atol=1e-9)
        # the nearest point is a point of O at exactly that distance
        ok = d > 0
        np.testing.assert_allclose(np.linalg.norm(pts[ok] - near[ok], axis=1), d[ok], atol=1e-9)
        np.testing.assert_allclose(brute.point_distance(g, near[ok]), 0.0, atol=1e-9)

    check()


@pytest.mark.parametrize("ndim", [2, 3])
def test_segment_clearance_matches_brute_force(ndim):
    @settings(max_examples=60)
    @given(grids(ndim))
    def check(gr):
        g, rng = gr
        for p, q in _random_points(g, rng, 16, margin=0.0).reshape(8, 2, ndim):
            ours = g.segment_clearance(p, q)
            ref = brute.segment_distance(g, p, q)
            assert abs(ours - ref) <= 1e-9, (p, q, ours, ref)

    check()


@pytest.mark.parametrize("ndim", [2, 3])
def test_line_of_sight_never_false_positive(ndim):
    @settings(max_examples=60)
    @given(grids(ndim), st.sampled_from([0.3, 0.5, 1.0, 2.0]))
    def check(gr, delta_cells):
        g, rng = gr
        delta = delta_cells * g.resolution
        for p, q in _random_points(g, rng, 24, margin=0.0).reshape(12, 2, ndim):
            ref = brute.segment_distance(g, p, q)
            los = g.line_of_sight(p, q, delta)
            if los:
                assert ref >= delta - 1e-9
            elif ref > delta + 1e-9:
                pytest.fail(f"false negative: clearance {ref} > {delta} but LoS said False")

    check()


@settings(max_examples=150)
@given(grids(2))
def test_zero_margin_los_matches_rules(gr):
    """Δ = 0: touch allowed, interiors and corner pinches not (brute rules a-c)."""
    g, rng = gr
    lat = g.origin + g.resolution * rng.integers(0, 2 * min(g.shape) + 1, (30, 2)) / 2
    pts = np.vstack([lat, _random_points(g, rng, 10, margin=0.0)])
    for i in range(0, len(pts) - 1, 2):
        p, q = pts[i], pts[i + 1]
        # a path's validity also needs its end points valid (not inside O)
        ends_ok = g._core.point_valid_zero(list(p)) and g._core.point_valid_zero(list(q))
        expected = ends_ok and brute.is_zero_valid(g, np.array([p, q]))
        assert g.line_of_sight(p, q, 0.0) == expected, (p, q)


def test_gradient_points_away_from_obstacle():
    occ = np.zeros((20, 20), dtype=bool)
    occ[9:11, 9:11] = True  # box [0.9, 1.1]^2, far from the grid border
    g = ho.OccupancyGrid(occ, 0.1)
    pts = np.array([[0.7, 1.0], [1.0, 1.3], [1.25, 1.25]])
    d, grad = g.clearance_and_gradient(pts)
    np.testing.assert_allclose(d, [0.2, 0.2, np.hypot(0.15, 0.15)], atol=1e-12)
    np.testing.assert_allclose(grad, [[-1, 0], [0, 1], [np.sqrt(0.5), np.sqrt(0.5)]], atol=1e-12)
    # finite differences agree
    eps = 1e-6
    for k in range(2):
        e = np.zeros(2)
        e[k] = eps
        fd = (g.clearance(pts + e) - g.clearance(pts - e)) / (2 * eps)
        np.testing.assert_allclose(fd, grad[:, k], atol=1e-6)


def test_distance_field_matches_brute():
    occ = ho.maps.random_map("moderate", (24, 20), seed=1)
    g = ho.OccupancyGrid(occ, 0.5, (1.0, 2.0))
    idx = np.argwhere(np.ones(g.shape, bool))
    np.testing.assert_allclose(
        g.distance_field().ravel(), brute.point_distance(g, g.cell_to_world(idx)), atol=1e-9
    )


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda g: g.clearance(np.zeros((3, 3))), r"shape \(N, 2\)"),
        (lambda g: g.clearance([[np.nan, 0.0]]), "finite"),
        (lambda g: g.segment_clearance([0, 0, 0], [1, 1]), r"p must have shape \(2,\)"),
        (lambda g: g.line_of_sight([0, 0], [1, 1], -0.1), "clearance must be finite and >= 0"),
        (lambda g: g.line_of_sight([0, 0], [1, np.inf], 0.1), "q must be finite"),
    ],
)
def test_query_errors(call, match):
    g = ho.OccupancyGrid(np.zeros((4, 4), bool))
    with pytest.raises(ValueError, match=match):
        call(g)
