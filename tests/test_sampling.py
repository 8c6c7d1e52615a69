"""RRT* / RRT-Connect baselines (OMPL) through ``ho.plan``: certified like the rest."""

from __future__ import annotations

import numpy as np
import pytest

import brute
import hevc_otpa as ho

SAMPLING = ["rrt*", "rrt-connect"]


@pytest.mark.parametrize("method", SAMPLING)
@pytest.mark.parametrize("density", ["sparse", "moderate", "dense"])
@pytest.mark.parametrize("delta_cells", [0.0, 1.0])
def test_delta_safe_by_brute_force(method, density, delta_cells):
    res = 0.1
    g = ho.OccupancyGrid(ho.maps.random_map(density, (40, 36), seed=4), res, (0.5, -1.0))
    delta = delta_cells * res
    starts, goals = ho.maps.random_queries(g, 4, clearance=delta, seed=2)
    found = 0
    for k, (a, b) in enumerate(zip(starts, goals, strict=True)):
        try:
            r = ho.plan(g, a, b, method=method, clearance=delta, timeout=0.2, seed=k + 1)
        except ho.NoPathError:
            continue
        found += 1
        np.testing.assert_array_equal(r.path[0], a)
        np.testing.assert_array_equal(r.path[-1], b)
        assert abs(r.min_clearance - brute.path_min_clearance(g, r.path)) <= 1e-9
        if delta > 0:
            assert brute.is_delta_safe(g, r.path, delta)
        else:
            assert brute.is_zero_valid(g, r.path)
        assert r.nodes_expanded >= 2  # OMPL's tree has at least start and goal
        assert r.length <= r.extra["raw_length"] + 1e-9  # shortcutting never lengthens
    assert found >= 2


def test_rrt_star_never_shorter_than_the_exact_shortest_path():
    """Visibility-graph lengths are the exact Δ = 0 optimum: RRT* cannot beat them."""
    g = ho.OccupancyGrid(ho.maps.random_map("moderate", (48, 48), seed=9), 1.0)
    starts, goals = ho.maps.random_queries(g, 4, seed=6)
    for a, b in zip(starts, goals, strict=True):
        opt = ho.plan(g, a, b, method="visgraph").length
        r = ho.plan(g, a, b, method="rrt*", timeout=0.3, seed=5)
        assert r.length >= opt - 1e-6


def test_seeded_runs_are_reproducible():
    g = ho.OccupancyGrid(ho.maps.random_map("dense", (40, 40), seed=1), 1.0)
    (a,), (b,) = ho.maps.random_queries(g, 1, seed=8)
    # RRT-Connect stops at its first solution, so the run does not depend on timing
    one = ho.plan(g, a, b, method="rrt-connect", seed=11)
    two = ho.plan(g, a, b, method="rrt-connect", seed=11)
    np.testing.assert_array_equal(one.path, two.path)
    assert one.nodes_expanded == two.nodes_expanded
    other = ho.plan(g, a, b, method="rrt-connect", seed=12)
    assert not np.array_equal(other.path, one.path)


def test_no_path_and_bad_input():
    occ = np.zeros((20, 20), bool)
    occ[10, :] = True
    g = ho.OccupancyGrid(occ, 0.5)
    with pytest.raises(ho.NoPathError, match="rrt-connect"):
        ho.plan(g, [1.0, 1.0], [9.0, 9.0], method="rrt-connect", timeout=0.05)
    with pytest.raises(ValueError, match=r"start \[5.2, 1.0\] is blocked"):
        ho.plan(g, [5.2, 1.0], [9.0, 1.0], method="rrt*")
    with pytest.raises(ValueError, match="below the margin"):
        ho.plan(g, [1.0, 1.0], [4.8, 1.0], method="rrt*", clearance=0.5)
    with pytest.raises(ValueError, match="timeout must be > 0"):
        ho.plan(g, [1.0, 1.0], [1.0, 4.0], method="rrt*", timeout=0.0)
    with pytest.raises(ValueError, match="seed must be a positive integer"):
        ho.plan(g, [1.0, 1.0], [1.0, 4.0], method="rrt*", seed=0)
    with pytest.raises(ValueError, match="not weights/max_expansions"):
        ho.plan(g, [1.0, 1.0], [1.0, 4.0], method="rrt*", max_expansions=10)
    with pytest.raises(ValueError, match="unexpected options"):
        ho.plan(g, [1.0, 1.0], [1.0, 4.0], method="astar", seed=3)
    with pytest.raises(ValueError, match="plan_many runs the core planners"):
        ho.plan_many(g, [[1.0, 1.0]], [[1.0, 4.0]], method="rrt*")


def test_3d_rrt_connect_delta_safe():
    g = ho.OccupancyGrid(ho.maps.random_map("moderate", (14, 12, 10), seed=2), 0.05)
    delta = 0.035
    starts, goals = ho.maps.random_queries(g, 3, clearance=delta, seed=1)
    for a, b in zip(starts, goals, strict=True):
        try:
            r = ho.plan(g, a, b, method="rrt-connect", clearance=delta, timeout=0.5, seed=2)
        except ho.NoPathError:
            continue
        assert abs(r.min_clearance - brute.path_min_clearance(g, r.path)) <= 1e-9
        assert r.min_clearance >= delta - 1e-12


def test_iteration_budget_is_deterministic_and_certified():
    """``iterations`` replaces the wall-clock budget: same seed, same path, at any load."""
    res = 0.1
    g = ho.OccupancyGrid(ho.maps.random_map("moderate", (40, 36), seed=4), res)
    starts, goals = ho.maps.random_queries(g, 3, clearance=res, seed=5)
    for k, (a, b) in enumerate(zip(starts, goals, strict=True)):
        runs = [
            ho.plan(g, a, b, method="rrt*", clearance=res, iterations=3000, seed=k + 1)
            for _ in range(2)
        ]
        np.testing.assert_array_equal(runs[0].path, runs[1].path)
        assert runs[0].nodes_expanded == runs[1].nodes_expanded
        assert runs[0].extra["iterations"] == 3000 and runs[0].extra["timeout"] is None
        assert brute.is_delta_safe(g, runs[0].path, res)
    for bad in (0, -3, 2.5, True):
        with pytest.raises(ValueError, match="iterations must be a positive integer"):
            ho.plan(g, starts[0], goals[0], method="rrt*", clearance=res, iterations=bad)
