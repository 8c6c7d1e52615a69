"""Property tests at the public API, checked in exact arithmetic (issue 12).

Every path every ``ho.plan`` method returns on small random grids — random
resolution and origin (UTM-like ones included), Δ = 0, on and a few ulps
around half-integers of the cell size, 2D and 3D — is checked with
``fractions.Fraction`` on the binary values of the returned floats by
``tests/exact.py`` (closed-form segment–box distances, the Δ = 0 rules point
by point), as are ``min_clearance`` (never above the exact minimum) and the
end points. ``benches/exact_paths.py`` runs the same check on 100,000 paths.
"""

from __future__ import annotations

from fractions import Fraction as F

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import hevc_otpa as ho
from exact import (
    METHODS_2D,
    METHODS_3D,
    ExactGrid,
    check_result,
    random_case,
    segment_box_d2,
    segment_valid_zero,
)

METHODS = sorted(set(METHODS_2D) | set(METHODS_3D))


@pytest.mark.parametrize("method", METHODS)
@settings(max_examples=60)
@given(seed=st.integers(0, 2**32 - 1))
def test_every_returned_path_is_exactly_safe(method, seed):
    case = random_case(np.random.default_rng(seed), method)
    if case is None:
        return
    grid, a, b, delta, m, options = case
    try:
        res = ho.plan(grid, a, b, method=m, clearance=delta, **options)
    except ho.NoPathError:
        return
    assert check_result(ExactGrid(grid), res, delta, a, b, grid) == []


@settings(max_examples=30)
@given(seed=st.integers(0, 2**32 - 1))
def test_plan_many_paths_are_exactly_safe(seed):
    rng = np.random.default_rng(seed)
    case = random_case(rng, "hevc")
    if case is None:
        return
    grid, a, b, delta, _, _ = case
    for method in ("hevc", "astar"):
        out = ho.plan_many(grid, [a, b], [b, a], method=method, clearance=delta, errors="none")
        for res, s, g in zip(out, (a, b), (b, a), strict=True):
            if res is not None:
                assert check_result(ExactGrid(grid), res, delta, s, g, grid) == []


def _exact_segment_distance_at_least(eg, p, q, d) -> bool:
    pe, qe = [F(float(v)) for v in p], [F(float(v)) for v in q]
    dd = F(float(d))
    for k in range(len(eg.idx)):
        lo, hi = eg.box(k)
        if segment_box_d2(pe, qe, lo, hi) < dd * dd:
            return False
    for x in (pe, qe):
        for a in range(eg.d):
            lo, hi = eg.plane(a, 0), eg.plane(a, eg.shape[a])
            if x[a] - lo < dd or hi - x[a] < dd:
                return False
    return True


@settings(max_examples=150)
@given(seed=st.integers(0, 2**32 - 1))
def test_line_of_sight_is_exact(seed):
    # Δ > 0: True iff the exact distance is ≥ d, for d at and one ulp around
    # the float-computed clearance (where a rounded test answers wrongly).
    # Δ = 0: the exact rules, for end points off the lattice (no snapping).
    rng = np.random.default_rng(seed)
    case = random_case(rng, "astar")
    if case is None:
        return
    grid = case[0]
    eg = ExactGrid(grid)
    lo, hi = grid.bounds
    p, q = rng.uniform(lo, hi), rng.uniform(lo, hi)
    d = grid.segment_clearance(p, q)
    for dd in (d, np.nextafter(d, np.inf), np.nextafter(d, 0.0)):
        if dd > 1e-200:  # (a positive Δ that vanishes in cell units is refused)
            assert grid.line_of_sight(p, q, dd) == _exact_segment_distance_at_least(eg, p, q, dd)
    pe, qe = [F(float(v)) for v in p], [F(float(v)) for v in q]
    assert grid.line_of_sight(p, q, 0.0) == segment_valid_zero(eg, pe, qe)
