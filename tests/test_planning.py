"""Conformance suite: every grid planner, against independent truth.

* Δ-safety of every returned path by the brute-force exact checker, and its
  ``min_clearance`` equal to the brute-force value;
* A* lengths equal the MovingAI ``.scen`` optimal lengths, any-angle planners
  are never longer;
* the Rust planners agree with the pure-Python reference planners;
* bad input raises a ValueError naming the problem; limits and no-path raise
  the planning errors.
"""

from __future__ import annotations

import numpy as np
import pytest

import brute
import hevc_otpa as ho
from hevc_otpa.maps import load_scen, street_map, street_maps

METHODS = ["hevc", "astar", "theta*", "lazy-theta*"]


def _queries(name, every):
    m, s = street_map(name)
    g = ho.OccupancyGrid.from_movingai(m)
    return g, [
        (np.array(q.start) + 0.5, np.array(q.goal) + 0.5, q.optimal) for q in load_scen(s)[::every]
    ]


@pytest.fixture(scope="module")
def street_sample():
    """Every 60th query of every 256 street map (~480 queries)."""
    return [_queries(p.stem, 60) for p in street_maps(256)]


def test_astar_reproduces_scen_optimum(street_sample):
    n = 0
    for g, qs in street_sample:
        starts = np.array([a for a, _, _ in qs])
        goals = np.array([b for _, b, _ in qs])
        for (_, _, opt), r in zip(qs, ho.plan_many(g, starts, goals, method="astar"), strict=True):
            assert abs(r.length - opt) <= 1e-6
            n += 1
    assert n > 400


@pytest.mark.parametrize("method", ["theta*", "lazy-theta*"])
def test_any_angle_not_longer_than_optimum(street_sample, method):
    for g, qs in street_sample:
        starts = np.array([a for a, _, _ in qs])
        goals = np.array([b for _, b, _ in qs])
        for (_, _, opt), r in zip(qs, ho.plan_many(g, starts, goals, method=method), strict=True):
            assert r.length <= opt + 1e-6


@pytest.mark.parametrize("method", METHODS)
def test_street_paths_valid_by_brute_force(method):
    g, qs = _queries("Sydney_1_256", 150)
    for a, b, _ in qs:
        r = ho.plan(g, a, b, method=method)
        assert brute.is_zero_valid(g, r.path)
        np.testing.assert_allclose(r.path[0], a)
        np.testing.assert_allclose(r.path[-1], b)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("density", ["sparse", "moderate", "dense"])
@pytest.mark.parametrize("delta_cells", [0.0, 0.5, 1.0, 2.0])
def test_delta_safe_on_generated_maps(method, density, delta_cells):
    res = 0.1
    occ = ho.maps.random_map(density, (48, 40), seed=7)
    g = ho.OccupancyGrid(occ, res, (-1.0, 0.5))
    delta = delta_cells * res
    starts, goals = ho.maps.random_queries(g, 6, clearance=delta, seed=3)
    found = 0
    for a, b in zip(starts, goals, strict=True):
        try:
            r = ho.plan(g, a, b, method=method, clearance=delta)
        except ho.NoPathError:
            continue
        found += 1
        ref = brute.path_min_clearance(g, r.path)
        assert abs(r.min_clearance - ref) <= 1e-9
        if delta > 0:
            assert brute.is_delta_safe(g, r.path, delta)
        else:
            assert brute.is_zero_valid(g, r.path)
    assert found >= 3


@pytest.mark.parametrize("delta_cells", [0.0, 0.7])
def test_3d_paths_delta_safe(delta_cells):
    occ = ho.maps.random_map("moderate", (14, 12, 10), seed=2)
    g = ho.OccupancyGrid(occ, 0.05)
    delta = delta_cells * 0.05
    starts, goals = ho.maps.random_queries(g, 4, clearance=delta, seed=1)
    for method in METHODS:
        for a, b in zip(starts, goals, strict=True):
            try:
                r = ho.plan(g, a, b, method=method, clearance=delta)
            except ho.NoPathError:
                continue
            assert abs(r.min_clearance - brute.path_min_clearance(g, r.path)) <= 1e-9
            assert r.min_clearance >= delta - 1e-12
            if delta == 0:  # the interior of no occupied cell is entered: sampled check
                s = np.linspace(0, 1, 50)[:, None]
                for p, q in zip(r.path[:-1], r.path[1:], strict=True):
                    pts = p + s * (q - p)
                    cells = g.world_to_cell(pts)
                    inside = np.all(
                        (pts - g.cell_to_world(cells)) ** 2 < (0.5 * 0.05 - 1e-9) ** 2, axis=1
                    )
                    assert not np.any(g.occupied[tuple(cells[inside].T)])


@pytest.mark.parametrize("density", ["sparse", "moderate", "dense"])
@pytest.mark.parametrize("delta_cells", [0.0, 0.5, 1.0, 2.0])
def test_hevc_complete_relative_to_astar(density, delta_cells):
    """Whenever the Δ-constrained A* finds a path, HEVC finds one too."""
    occ = ho.maps.random_map(density, (40, 36), seed=11)
    g = ho.OccupancyGrid(occ, 1.0)
    starts, goals = ho.maps.random_queries(g, 8, clearance=delta_cells, seed=5)
    for a, b in zip(starts, goals, strict=True):
        try:
            ho.plan(g, a, b, method="astar", clearance=delta_cells)
        except ho.NoPathError:
            continue
        r = ho.plan(g, a, b, method="hevc", clearance=delta_cells)
        assert brute.path_min_clearance(g, r.path) >= delta_cells - 1e-9


@pytest.mark.parametrize(("method", "ref"), [("astar", "astar"), ("theta*", "theta_star")])
def test_rust_agrees_with_reference(method, ref):
    for name in ["Berlin_0_256", "Milan_2_256"]:
        g, qs = _queries(name, 120)
        for a, b, _ in qs:
            r = ho.plan(g, a, b, method=method)
            p = getattr(ho.reference, ref)(g, a, b)
            assert abs(r.length - p.length) <= 1e-9


def test_lazy_theta_agrees_with_reference_closely():
    """Lazy Theta* parents depend on floating-point ties between collinear
    candidates; the two implementations agree on length within 1%."""
    g, qs = _queries("Berlin_0_256", 120)
    for a, b, opt in qs:
        r = ho.plan(g, a, b, method="lazy-theta*")
        p = ho.reference.lazy_theta_star(g, a, b)
        assert abs(r.length - p.length) <= 0.01 * opt


def test_plan_many_equals_plan_and_is_deterministic():
    g, qs = _queries("Denver_1_256", 90)
    starts = np.array([a for a, _, _ in qs])
    goals = np.array([b for _, b, _ in qs])
    many = ho.plan_many(g, starts, goals, method="theta*")
    again = ho.plan_many(g, starts, goals, method="theta*")
    for a, b, r, r2 in zip(starts, goals, many, again, strict=True):
        one = ho.plan(g, a, b, method="theta*")
        np.testing.assert_array_equal(one.path, r.path)
        np.testing.assert_array_equal(r2.path, r.path)
        assert one.nodes_expanded == r.nodes_expanded


def _walled():
    occ = np.zeros((20, 20), bool)
    occ[10, :] = True
    return ho.OccupancyGrid(occ, 0.5)


@pytest.mark.parametrize("method", METHODS)
def test_no_path_and_limits(method):
    g = _walled()
    with pytest.raises(ho.NoPathError, match="not reachable"):
        ho.plan(g, [1.0, 1.0], [9.0, 9.0], method=method)
    comb = np.zeros((60, 60), bool)  # a serpentine: every route needs many turns
    for k, x in enumerate(range(5, 60, 6)):
        comb[x, 0:52] = True if k % 2 == 0 else False
        if k % 2:
            comb[x, 8:60] = True
    g2 = ho.OccupancyGrid(comb, 0.5)
    with pytest.raises(ho.SearchLimitError, match="max_expansions = 3"):
        ho.plan(g2, [0.5, 0.5], [28.75, 29.75], method=method, max_expansions=3)
    assert issubclass(ho.SearchLimitError, ho.PlanningError)
    many = ho.plan_many(
        g, [[1.0, 1.0], [1.0, 1.0]], [[9.0, 9.0], [4.0, 4.0]], method=method, errors="none"
    )
    assert many[0] is None and many[1] is not None


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"start": [5.2, 1.0]}, r"start \[5.2, 1.0\] is blocked"),
        ({"goal": [11.0, 1.0]}, "outside the grid bounds"),
        ({"goal": [np.nan, 1.0]}, "goal must be finite"),
        ({"start": [1.0, 1.0, 1.0]}, r"start must have shape \(2,\)"),
        ({"clearance": -0.1}, "clearance must be finite and >= 0, got -0.1"),
        ({"clearance": 0.3}, "clearance 0.2.* is below the margin 0.3"),
        ({"method": "dijkstra"}, "method must be one of"),
        ({"timeout": -1.0}, "timeout must be finite and > 0"),
        ({"max_expansions": -3}, "max_expansions must be >= 0"),
    ],
)
def test_bad_input(kwargs, match):
    occ = np.zeros((20, 10), bool)
    occ[10, :5] = True  # cells x=10, y=0..4 → world [5, 5.5] x [0, 2.5]
    g = ho.OccupancyGrid(occ, 0.5)
    args = {"start": [1.0, 0.2], "goal": [9.0, 1.0], "method": "astar", "clearance": 0.0}
    args.update(kwargs)
    if "clearance" in kwargs and kwargs["clearance"] == 0.3:
        args["start"] = [1.0, 0.2]  # 0.2 m from the grid border
    with pytest.raises(ValueError, match=match):
        ho.plan(g, args.pop("start"), args.pop("goal"), **args)


def test_bad_grid_argument():
    with pytest.raises(ValueError, match="grid must be an OccupancyGrid"):
        ho.plan(np.zeros((3, 3), bool), [0.5, 0.5], [1.5, 1.5])
