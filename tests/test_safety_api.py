"""Regression tests for issue 12 ("Safety promises hold exactly at the API"),
one per finding; paths are checked in exact arithmetic (``tests/exact.py``).
Item 4 (the grid owns its data) is ``test_grid.py::test_owns_its_occupancy...``."""

from __future__ import annotations

import numpy as np
import pytest

import hevc_otpa as ho
from exact import ExactGrid, check_result, path_violations
from hevc_otpa.retiming import chord_length_path, continuous_peaks


@pytest.fixture(scope="module")
def readme():
    occupied = ho.maps.random_map("moderate", (200, 150), seed=1)
    grid = ho.OccupancyGrid(occupied, resolution=0.05, origin=(0.0, 0.0))
    starts, goals = ho.maps.random_queries(grid, 30, clearance=0.1, seed=2)
    return occupied, grid, starts, goals


# ------------------------------------------------- 1. rounding to world floats
def test_readme_example_holds_for_all_30_queries(readme):
    # HEVC queries 13 and 20 used to return min_clearance 0.0999999999999986
    _, grid, starts, goals = readme
    eg = ExactGrid(grid)
    for s, g in zip(starts, goals, strict=True):
        res = ho.plan(grid, s, g, method="hevc", clearance=0.1)
        assert res.min_clearance >= 0.1
        assert check_result(eg, res, 0.1, s, g, grid) == []


@pytest.mark.parametrize(("method", "delta"), [("astar", 0.025), ("theta*", 0.05)])
def test_half_cell_margins_hold_exactly(readme, method, delta):
    # A* at Δ = half a cell: 13 of 30 paths used to come back below Δ
    _, grid, starts, goals = readme
    eg = ExactGrid(grid)
    for s, g in list(zip(starts, goals, strict=True))[:12]:
        try:
            res = ho.plan(grid, s, g, method=method, clearance=delta)
        except ho.UnrepresentablePathError:
            continue  # a 2Δ-wide passage no float can follow: refused, not returned
        assert check_result(eg, res, delta, s, g, grid) == []


def test_utm_like_origin(readme):
    # origin 4.9e6 m: paths used to come back 1.9e-10 m short of Δ
    occupied, _, starts, goals = readme
    o = np.array([4.9e6, 5.3e6])
    grid = ho.OccupancyGrid(occupied, resolution=0.05, origin=tuple(o))
    eg = ExactGrid(grid)
    for s, g in list(zip(starts + o, goals + o, strict=True))[:10]:
        res = ho.plan(grid, s, g, method="hevc", clearance=0.1)
        assert res.min_clearance >= 0.1
        assert check_result(eg, res, 0.1, s, g, grid) == []


@pytest.mark.parametrize("method", ["hevc", "theta*", "visgraph", "rrt-connect"])
def test_zero_margin_corner_touches_stay_out_of_cells(readme, method):
    # Δ = 0: corner-touching paths used to enter cell interiors by up to 2e-15 cells
    _, grid, starts, goals = readme
    eg = ExactGrid(grid)
    opts = {"seed": 3, "timeout": 0.2} if method == "rrt-connect" else {}
    for s, g in list(zip(starts, goals, strict=True))[:8]:
        try:
            res = ho.plan(grid, s, g, method=method, clearance=0.0, **opts)
        except ho.NoPathError:
            assert method == "rrt-connect"  # its budget may run out
            continue
        assert check_result(eg, res, 0.0, s, g, grid) == []


def test_min_clearance_is_a_lower_bound_and_raw_rounding_was_not():
    # the core's raw rounding of a hugging path lands below Δ; the result does not
    occ = np.zeros((4, 5), dtype=bool)
    occ[:, 2] = True  # a wall over y ∈ [2, 3] cells
    grid = ho.OccupancyGrid(occ, resolution=0.05)
    eg = ExactGrid(grid)
    a, b = [0.025, 0.175], [0.175, 0.175]  # y = 3.5 cells: Δ = ½ cell above the wall
    raw = grid._core.plan("astar", a, b, 0.025)[0]
    assert path_violations(eg, raw, 0.025) != []
    res = ho.plan(grid, a, b, method="astar", clearance=0.025)
    assert check_result(eg, res, 0.025, a, b, grid) == []
    assert res.min_clearance == 0.025


def test_line_of_sight_never_rounds_to_true():
    occ = np.zeros((10, 10), dtype=bool)
    occ[1, 1] = True
    grid = ho.OccupancyGrid(occ, resolution=0.05)
    # y = 0.2: the exact distance to the box top 2·0.05 is exactly the float 0.1
    assert grid.line_of_sight([0.1, 0.2], [0.3, 0.2], 0.1)
    assert not grid.line_of_sight([0.1, 0.2], [0.3, 0.2], np.nextafter(0.1, 1.0))
    assert not grid.line_of_sight([0.1, np.nextafter(0.2, 0.0)], [0.3, 0.2], 0.1)


# ------------------------------------------------- 2. limits at every sample
def _dense_ratios(traj, rate=50_000.0):
    t = np.linspace(traj.t[0], traj.t[-1], int(traj.duration * rate) + 2)
    _, qd, qdd = traj.sample(t)
    lim = traj.limits
    return (
        np.abs(qd).max(0) / np.asarray(lim["velocity"]),
        np.abs(qdd).max(0) / np.asarray(lim["acceleration"]),
    )


@pytest.mark.parametrize("seed", range(8))
def test_retime_default_keeps_every_sample_and_every_instant_within_limits(seed):
    # used to accept 1 % excess: 36 of 42 bench plans were over a limit
    robot = ho.Robot.panda()
    traj = ho.retime(robot, chord_length_path(robot.random_walk(6, seed=seed)))
    lim = traj.limits
    assert (np.abs(traj.qd) / np.asarray(lim["velocity"])).max() <= 1.0
    assert (np.abs(traj.qdd) / np.asarray(lim["acceleration"])).max() <= 1.0
    assert (np.abs(traj.tau) / np.asarray(lim["torque"])).max() <= 1.0
    v, a = _dense_ratios(traj)  # between the 1 kHz samples (50 kHz)
    assert v.max() <= 1.0 + 1e-12
    assert a.max() <= 1.0 + 1e-12


@pytest.mark.parametrize("seed", range(4))
def test_continuous_peaks_bound_the_motion_between_samples(seed):
    robot = ho.Robot.panda()
    traj = ho.retime(robot, chord_length_path(robot.random_walk(5, seed=10 + seed)))
    s, _, _ = traj.scaling.evaluate(traj.t - traj.t[0])
    vpk, apk = continuous_peaks(traj.path, traj.scaling, s)
    lim = traj.limits
    v, a = _dense_ratios(traj, rate=200_000.0)
    v, a = v * np.asarray(lim["velocity"]), a * np.asarray(lim["acceleration"])
    assert np.all(a <= apk * (1 + 1e-9) + 1e-12)  # the acceleration peak is exact...
    assert np.all(apk <= a + 1e-3 * np.asarray(lim["acceleration"]))  # ...not loose
    assert np.all(v <= vpk * (1 + 1e-9) + 1e-12)
    assert np.all(vpk <= v * (1 + 1e-3) + 1e-9)


def test_demo_trajectory_within_limits():
    # the demo reached 2.610753 rad/s (limit 2.61) and -7.502091 rad/s² (7.5)
    robot = ho.Robot.panda()
    from importlib import resources

    scene = ho.Scene.load(str(resources.files("hevc_otpa") / "data" / "scenes" / "lab_bench.yaml"))
    traj = ho.plan_trajectory(robot, scene, robot.ready, np.array([0.45, -0.10, 0.22]), 0.02)
    lim = traj.limits
    assert (np.abs(traj.qd) / np.asarray(lim["velocity"])).max() <= 1.0
    assert (np.abs(traj.qdd) / np.asarray(lim["acceleration"])).max() <= 1.0
    v, a = _dense_ratios(traj, rate=20_000.0)
    assert max(v.max(), a.max()) <= 1.0 + 1e-12


# ------------------------------------------------- 6. Hybrid A*, huge radius
@pytest.mark.parametrize("radius", [1e9, 1e15, 1e17])
def test_hybrid_astar_refuses_radii_beyond_the_map(radius):
    # R = 1e9 m ended 1.55 m past the goal; 1e17 m returned a single pose
    grid = ho.OccupancyGrid(np.zeros((20, 20), dtype=bool), 1.0)
    with pytest.raises(ho.InvalidInputError, match="turning_radius .* exceeds"):
        ho.plan(grid, [2.5, 2.5], [17.5, 12.5], method="hybrid-astar", turning_radius=radius)


@pytest.mark.parametrize("heading", [None, 0.0, 1.0])
def test_hybrid_astar_ends_exactly_at_the_goal(heading):
    occ = ho.maps.random_map("sparse", (40, 30), seed=4)
    grid = ho.OccupancyGrid(occ, 0.1)
    s, g = ho.maps.random_queries(grid, 3, clearance=0.1, seed=5)
    eg = ExactGrid(grid)
    for a, b in zip(s, g, strict=True):
        try:
            res = ho.plan(
                grid,
                a,
                b,
                method="hybrid-astar",
                clearance=0.1,
                goal_heading=heading,
                turning_radius=5e3,  # straight driving, within the bound (1000 diagonals)
            )
        except ho.NoPathError:
            continue
        assert res.path[-1].tolist() == list(b)
        assert res.extra["poses"][-1, :2].tolist() == list(b)
        assert check_result(eg, res, 0.1, a, b, grid) == []


# ------------------------------------------------- 7. Δ = 0 snapping
def test_zero_margin_snapping_is_float_rounding_only():
    occ = np.zeros((6, 5), dtype=bool)
    occ[2, 2] = True  # cell [2, 3] × [2, 3]
    grid = ho.OccupancyGrid(occ, 1.0)
    # 9e-10 cells inside the occupied cell used to be accepted and moved
    with pytest.raises(ho.InvalidInputError, match="blocked"):
        ho.plan(grid, [2.0 + 9e-10, 2.5], [5.5, 4.5], method="hevc")
    # a segment 9e-8 m deep in a wall at resolution 100 used to be accepted
    wall = ho.OccupancyGrid(occ, 100.0)
    assert not wall.line_of_sight([300.0 - 9e-8, 50.0], [300.0 - 9e-8, 450.0], 0.0)
    assert wall.line_of_sight([300.0, 50.0], [300.0, 450.0], 0.0)  # on the face: a touch
    # within float rounding (origin + 3 s at s = 0.05) a face point counts as on the face
    g5 = ho.OccupancyGrid(occ, 0.05, origin=(-1.5, 0.0))
    start = [-1.5 + 3 * 0.05, 2.5 * 0.05]
    res = ho.plan(g5, start, [-1.5 + 5.5 * 0.05, 4.5 * 0.05], method="hevc")
    assert check_result(ExactGrid(g5), res, 0.0, start, res.path[-1], g5) == []
    assert np.all(np.abs(res.path[0] - start) <= g5.snap_tolerance())
    assert np.all(g5.snap_tolerance() < 1e-13)


# ------------------------------------------------- 8. tiny Δ
def test_positive_margin_that_underflows_is_refused():
    grid = ho.OccupancyGrid(np.zeros((5, 5), dtype=bool), 2.0)
    with pytest.raises(ho.InvalidInputError, match="vanishes at resolution 2"):
        ho.plan(grid, [1.0, 1.0], [9.0, 9.0], clearance=5e-324)


def test_tiny_positive_margin_does_not_touch():
    occ = np.zeros((6, 6), dtype=bool)
    occ[2:4, 2:4] = True
    grid = ho.OccupancyGrid(occ, 1.0)
    for method in ("hevc", "astar", "theta*"):
        res = ho.plan(grid, [0.5, 0.5], [5.5, 5.5], method=method, clearance=1e-300)
        assert path_violations(ExactGrid(grid), res.path, 1e-300) == []
        assert res.min_clearance >= 1e-300


# ------------------------------------------------- 9. bad input, consistency
def test_max_expansions_is_validated():
    grid = ho.OccupancyGrid(np.zeros((8, 8), dtype=bool), 1.0)
    res = ho.plan(grid, [0.5, 0.5], [7.5, 7.5], method="astar", max_expansions=2**70)
    assert res.nodes_expanded > 0  # huge means unlimited (it was an OverflowError)
    with pytest.raises(ho.InvalidInputError, match="max_expansions must be a non-negative"):
        ho.plan(grid, [0.5, 0.5], [7.5, 7.5], max_expansions=1.5)  # was a TypeError
    with pytest.raises(ho.InvalidInputError, match="max_expansions"):
        ho.plan_many(grid, [[0.5, 0.5]], [[7.5, 7.5]], max_expansions="10")


@pytest.mark.parametrize("s", [1e300, 1e-300])
def test_extreme_resolutions_give_true_lengths(s):
    # used to give length inf / 0.0
    grid = ho.OccupancyGrid(np.zeros((10, 4), dtype=bool), s)
    res = ho.plan(grid, [0.5 * s, 0.5 * s], [9.5 * s, 0.5 * s], method="astar")
    assert res.length == pytest.approx(9.0 * s, rel=1e-12)


def test_origin_that_cannot_resolve_cells_is_refused():
    # origin=1e308 used to be accepted with an empty box
    with pytest.raises(ho.InvalidInputError, match="origin"):
        ho.OccupancyGrid(np.zeros((4, 4), dtype=bool), 1.0, origin=(1e308, 0.0))
    with pytest.raises(ho.InvalidInputError, match="too coarse to resolve cells"):
        ho.OccupancyGrid(np.zeros((4, 4), dtype=bool), 1e-3, origin=(1e12, 0.0))


@pytest.mark.parametrize("method", ["astar", "theta*", "lazy-theta*", "hevc", "visgraph"])
def test_start_on_an_obstacle_face_is_accepted_by_every_planner(method):
    # [2.0, 2.5] on the face of the occupied cell (2, 2): astar, theta* and
    # lazy-theta* raised NoPathError while hevc accepted it
    occ = np.zeros((6, 5), dtype=bool)
    occ[2, 2] = True
    grid = ho.OccupancyGrid(occ, 1.0)
    for start in ([2.0, 2.5], [3.0, 2.5], [2.5, 3.0], [2.5, 2.0]):
        res = ho.plan(grid, start, [5.5, 4.5], method=method)
        assert res.path[0].tolist() == start
        assert check_result(ExactGrid(grid), res, 0.0, start, [5.5, 4.5], grid) == []


def test_no_slipping_along_an_edge_between_cells_that_touch_there():
    # 3D Δ = 0: (0,0,1) and (1,1,1) touch only along the edge x = y = 1; a
    # segment along that edge slips between them (found in this review:
    # the cell-unit line of sight accepted it)
    occ = np.zeros((2, 2, 3), dtype=bool)
    occ[0, 0, 1] = occ[1, 1, 1] = True
    for s in (1.0, 0.1):
        grid = ho.OccupancyGrid(occ, s)
        assert not grid.line_of_sight([s, s, s], [s, s, 2 * s], 0.0)
        res = ho.plan(grid, [0.5 * s, 0.5 * s, 0.5 * s], [1.5 * s, 1.5 * s, 2.5 * s], method="hevc")
        assert path_violations(ExactGrid(grid), res.path, 0.0) == []
