"""Tests of the brute-force geometry checker itself (tests/brute.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import brute


def grid_with(shape, cells):
    """Bool grid of ``shape`` with the listed cells occupied."""
    occ = np.zeros(shape, dtype=bool)
    for c in cells:
        occ[c] = True
    return occ


# ---------------------------------------------------------------------------
# hand-made cases with known answers
# ---------------------------------------------------------------------------


def test_point_distance_single_box_2d():
    occ = grid_with((10, 10), [(4, 4)])
    pts = [(2.5, 4.5), (3.0, 3.0), (4.5, 4.5), (4.0, 5.0), (5.5, 7.0), (0.0, 3.0), (9.5, 9.7)]
    want = [1.5, math.sqrt(2.0), 0.0, 0.0, math.hypot(0.5, 2.0), 0.0, 0.3]
    assert brute.point_distance(occ, pts) == pytest.approx(want, abs=1e-12)


def test_point_distance_scaled_and_shifted():
    occ = grid_with((10, 10), [(4, 4)])
    res, origin = 0.1, (1.0, -2.0)
    pts = np.array([(2.5, 4.5), (3.0, 3.0)]) * res + origin
    got = brute.point_distance(occ, pts, resolution=res, origin=origin)
    assert got == pytest.approx([0.15, math.sqrt(2.0) * res], abs=1e-12)
    assert brute.point_distance(occ, [(0.99, 0.0)], resolution=res, origin=origin)[0] == 0.0


def test_point_distance_empty_grid_is_boundary_distance():
    occ = np.zeros((6, 4), dtype=bool)
    assert brute.point_distance(occ, [(3.0, 1.5), (0.2, 3.9)]) == pytest.approx([1.5, 0.1])


def test_point_distance_3d():
    occ = grid_with((10, 10, 10), [(4, 4, 4)])
    got = brute.point_distance(occ, [(3.0, 3.0, 3.0), (4.5, 4.5, 6.0), (4.5, 4.5, 4.5)])
    assert got == pytest.approx([math.sqrt(3.0), 1.0, 0.0], abs=1e-12)


def test_segment_grazing_a_corner_2d():
    occ = grid_with((10, 10), [(4, 4)])
    assert brute.segment_distance(occ, (3.0, 5.0), (5.0, 3.0)) == 0.0  # through corner (4, 4)
    assert brute.segment_distance(occ, (3.0, 5.1), (5.1, 3.0)) == 0.0  # clips the corner
    d = brute.segment_distance(occ, (3.0, 4.9), (4.9, 3.0))  # line x + y = 7.9
    assert d == pytest.approx(0.1 / math.sqrt(2.0), abs=1e-12)
    # passes beside the box: closest to the corner (5, 5)
    assert brute.segment_distance(occ, (3.0, 7.5), (7.5, 3.0)) == pytest.approx(0.5 / math.sqrt(2))


def test_segment_endpoint_and_through_box_2d():
    occ = grid_with((10, 10), [(4, 4)])
    # end point nearest: (4.5, 6) is 1 above the box
    assert brute.segment_distance(occ, (4.5, 6.0), (4.5, 6.5)) == pytest.approx(1.0)
    assert brute.segment_distance(occ, (2.5, 4.5), (7.5, 4.6)) == 0.0  # straight through
    # along the wall edge y = 5 (touching)
    assert brute.segment_distance(occ, (3.0, 5.0), (6.0, 5.0)) == 0.0
    # parallel to the wall at 0.5
    assert brute.segment_distance(occ, (2.5, 5.5), (7.5, 5.5)) == pytest.approx(0.5)


def test_segment_distance_to_outside_is_at_endpoints():
    occ = np.zeros((10, 10), dtype=bool)
    assert brute.segment_distance(occ, (1.0, 5.0), (8.0, 5.0)) == pytest.approx(1.0)
    assert brute.segment_distance(occ, (5.0, 5.0), (11.0, 5.0)) == 0.0


def test_segment_distance_3d_parallel_and_skew_edges():
    occ = grid_with((10, 10, 10), [(4, 4, 4)])
    # parallel to the box edge x = y = 4 at distance sqrt(2)
    d = brute.segment_distance(occ, (3.0, 3.0, 2.0), (3.0, 3.0, 8.0))
    assert d == pytest.approx(math.sqrt(2.0), abs=1e-12)
    # skew: the line (t, 10 - t, 5.5) passes over the top edge's corner (4, 5, 5) / (5, 5, 5)
    d = brute.segment_distance(occ, (2.0, 8.0, 5.5), (8.0, 2.0, 5.5))
    assert d == pytest.approx(0.5, abs=1e-12)
    # parallel to the top edge (5, y, 5), offset (0.7, 1.2)
    p, q = np.array([5.7, 3.0, 6.2]), np.array([5.7, 7.0, 6.2])
    assert brute.segment_distance(occ, p, q) == pytest.approx(math.hypot(0.7, 1.2), abs=1e-12)


def test_segment_segment_distance_cases():
    ssd = brute.segment_segment_distance
    z = np.zeros(3)
    ex, ey = np.eye(3)[0], np.eye(3)[1]
    assert ssd(z, ex, z + ey, ex + ey) == pytest.approx(1.0)  # parallel
    assert ssd(z, ex, z + 2 * ex, 3 * ex) == pytest.approx(1.0)  # collinear, apart
    crossing = ssd(np.array([0.5, -1, 1]), np.array([0.5, 1, 1]), z, ex)
    assert crossing == pytest.approx(1.0)  # skew, interior closest points
    assert ssd(z, z, ex, ex) == pytest.approx(1.0)  # degenerate points


def test_zero_valid_hand_cases():
    # cells (1, 1) and (2, 2) blocked: pinch at vertex (2, 2)
    occ = grid_with((4, 4), [(1, 1), (2, 2)])
    assert not brute.is_zero_valid(occ, [(1.5, 2.5), (2.5, 1.5)])  # slips through the pinch
    assert not brute.is_zero_valid(occ, [(0.5, 0.5), (3.5, 3.5)])  # crosses blocked cells
    assert brute.is_zero_valid(occ, [(3.0, 2.0), (1.0, 0.0)])  # touches (1, 1)'s corner
    assert brute.is_zero_valid(occ, [(0.0, 1.0), (4.0, 1.0)])  # along the wall edge y = 1
    assert not brute.is_zero_valid(occ, [(2.0, 2.0), (2.0, 2.0)])  # a pinch point
    assert not brute.is_zero_valid(occ, [(2.0, 2.0), (2.0, 3.0)])  # leaves from a pinch
    assert not brute.is_zero_valid(occ, [(1.5, 1.5), (1.5, 1.5)])  # inside (1, 1)

    occ = grid_with((4, 4), [(1, 1), (1, 2), (2, 1), (2, 2)])
    assert not brute.is_zero_valid(occ, [(1.0, 2.0), (3.0, 2.0)])  # between two blocked cells
    assert brute.is_zero_valid(occ, [(0.0, 1.0), (4.0, 1.0)])  # one side free
    assert brute.is_zero_valid(occ, [(0.0, 0.0), (4.0, 0.0)])  # along the grid border
    assert not brute.is_zero_valid(occ, [(0.0, 0.0), (4.5, 0.0)])  # leaves the grid

    occ = grid_with((4, 2), [(0, 0), (1, 0), (2, 0), (3, 0)])
    assert not brute.is_zero_valid(occ, [(0.0, 0.0), (4.0, 0.0)])  # border beside a wall
    assert brute.is_zero_valid(occ, [(0.0, 1.0), (4.0, 1.0)])  # top edge of the wall

    occ = grid_with((4, 4), [(1, 1)])
    assert brute.is_zero_valid(occ, [(1.5, 2.5), (2.5, 1.5)])  # touches one corner only
    assert not brute.is_zero_valid(occ, [(0.5, 2.5), (2.5, 0.5)])  # through (1, 1)


def test_zero_valid_scaled_polyline():
    occ = grid_with((4, 4), [(1, 1), (2, 2)])
    res, origin = 0.5, (-1.0, 3.0)
    w = lambda *p: tuple(np.array(p) * res + origin)  # noqa: E731
    assert brute.is_zero_valid(occ, [w(0.5, 0.5), w(3.5, 0.5), w(3.5, 3.5)], 1e-9, res, origin)
    # a polyline whose corner is the pinch vertex
    assert not brute.is_zero_valid(occ, [w(1.5, 2.5), w(2, 2), w(2.5, 1.5)], 1e-9, res, origin)


def test_is_delta_safe_and_path_min_clearance():
    occ = grid_with((10, 10), [(4, 4)])
    path = [(2.5, 5.5), (2.5, 6.5), (7.5, 6.5)]
    assert brute.path_min_clearance(occ, path) == pytest.approx(1.5)
    assert brute.is_delta_safe(occ, path, 1.5)
    assert not brute.is_delta_safe(occ, path, 1.5 + 1e-6)


# ---------------------------------------------------------------------------
# against dense sampling on random grids
# ---------------------------------------------------------------------------


@st.composite
def grid_and_segment(draw, ndim):
    """A small random grid and a segment inside it; end points are sometimes
    snapped to cell centres or lattice vertices (the degenerate cases)."""
    shape = tuple(draw(st.integers(2, 6)) for _ in range(ndim))
    seed = draw(st.integers(0, 2**32 - 1))
    density = draw(st.sampled_from([0.0, 0.15, 0.3, 0.5]))
    occ = np.random.default_rng(seed).random(shape) < density
    ends = []
    for _ in range(2):
        kind = draw(st.sampled_from(["free", "centre", "vertex"]))
        pt = []
        for n in shape:
            x = draw(st.floats(0.0, float(n), allow_nan=False))
            if kind == "centre":
                x = min(math.floor(x), n - 1) + 0.5
            elif kind == "vertex":
                x = float(round(x))
            pt.append(x)
        ends.append(np.array(pt))
    return occ, ends[0], ends[1]


def sampled_min(occ, p, q, count, res=1.0, origin=None):
    ts = np.linspace(0.0, 1.0, count)
    pts = p[None] + ts[:, None] * (q - p)[None]
    return brute.point_distance(occ, pts, resolution=res, origin=origin).min()


@pytest.mark.parametrize("ndim", [2, 3])
def test_segment_distance_against_sampling(ndim):
    @settings(max_examples=150 if ndim == 2 else 80, deadline=None, derandomize=True)
    @given(grid_and_segment(ndim))
    def check(case):
        occ, p, q = case
        res, origin = 0.5, np.arange(ndim) - 1.0
        pw, qw = p * res + origin, q * res + origin
        exact = brute.segment_distance(occ, pw, qw, resolution=res, origin=origin)
        count = 401
        step = np.linalg.norm(qw - pw) / (count - 1)
        sampled = sampled_min(occ, pw, qw, count, res, origin)
        assert sampled >= exact - 1e-12
        assert sampled <= exact + step / 2 + 1e-12

    check()


@settings(max_examples=150, deadline=None, derandomize=True)
@given(grid_and_segment(2))
def test_zero_valid_consistent_with_clearance_and_interiors(case):
    occ, p, q = case
    valid = brute.is_zero_valid(occ, [p, q])
    if brute.segment_distance(occ, p, q) > 1e-9:
        assert valid  # strictly clear of O: certainly valid
    # a sample deep inside an occupied cell or outside the grid makes it invalid
    ts = np.linspace(0.0, 1.0, 201)
    pts = p[None] + ts[:, None] * (q - p)[None]
    cells = np.floor(pts).astype(int)
    frac = pts - cells
    deep = np.all((frac > 1e-6) & (frac < 1 - 1e-6), axis=1)
    inside = np.all((cells >= 0) & (cells < np.array(occ.shape)), axis=1)
    hit = deep & inside
    if np.any(occ[tuple(cells[hit].T)]):
        assert not valid


def test_zero_valid_is_2d_only():
    with pytest.raises(NotImplementedError):
        brute.is_zero_valid(np.zeros((2, 2, 2), dtype=bool), [(0.5, 0.5, 0.5), (1, 1, 1)])
