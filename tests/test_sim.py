"""Closed-loop simulation (hevc_otpa.sim): determinism, success in the open, a
collision that must be detected, limits from the recorded series, an
independent recomputation of the clearance, disc motion models, bad input.

The independent truth is ``brute`` (exact segment-to-box distances over all
occupied cells) plus closed-form segment distances for the discs — not the
simulator's own code path. No timing assertions.
"""

from __future__ import annotations

import numpy as np
import pytest

import brute
import hevc_otpa as ho
import hevc_otpa.sim as sim
from hevc_otpa.sim import Limits, MovingDisc

GRID_PLANNERS = ["hevc", "astar", "theta*"]
ALL_PLANNERS = ["hevc", "astar", "theta*", "rrt*", "hybrid-astar"]


def open_grid(n=48, s=0.125):
    return ho.OccupancyGrid(np.zeros((n, n), dtype=bool), s)


def corridor_grid():
    """A 10 m x 1 m corridor (walls 1 cell thick), 0.125 m cells: 0.75 m free."""
    occ = np.zeros((80, 8), dtype=bool)
    occ[:, 0] = occ[:, -1] = True
    return ho.OccupancyGrid(occ, 0.125)


def independent_clearance(ep):
    """(N,) true clearance − R per step from the recorded series only."""
    P, C, r, R = ep.position, ep.obstacle_positions, ep.obstacle_radii, ep.robot_radius
    out = np.empty(len(P))
    out[0] = brute.point_distance(ep.grid, P[:1])[0]
    if len(r):
        out[0] = min(out[0], float((np.linalg.norm(C[0] - P[0], axis=1) - r).min()))
    for k in range(1, len(P)):
        d = brute.segment_distance(ep.grid, P[k - 1], P[k])
        if len(r):
            rel0, rel1 = P[k - 1] - C[k - 1], P[k] - C[k]
            dd = brute.point_segment_distance(np.zeros((len(r), 2)), rel0, rel1) - r
            d = min(d, float(dd.min()))
        out[k] = d
    return out - R


def check_limits(ep, tol=1e-9):
    dt = ep.dt
    v = np.diff(ep.position, axis=0) / dt
    np.testing.assert_allclose(v, ep.velocity[1:], atol=1e-9)
    speed = np.linalg.norm(v, axis=1)
    assert speed.max() <= ep.limits.v_max * (1 + tol) + 1e-12
    acc = np.linalg.norm(np.diff(np.vstack([np.zeros(2), v]), axis=0), axis=1) / dt
    assert acc.max() <= ep.limits.a_max * (1 + 1e-6) + 1e-9


@pytest.fixture(scope="module")
def moderate_scenario():
    return sim.make_scenario("moderate", (7, 3))


# ---------------------------------------------------------------- determinism


@pytest.mark.parametrize("planner", GRID_PLANNERS)
def test_episode_deterministic(moderate_scenario, planner):
    sc = moderate_scenario
    runs = [
        sim.run_episode(sc.grid, sc.start, sc.goal, planner, sc.obstacles, seed=5) for _ in range(2)
    ]
    a, b = runs
    assert a.reason == b.reason and a.replans == b.replans
    np.testing.assert_array_equal(a.position, b.position)
    np.testing.assert_array_equal(a.obstacle_positions, b.obstacle_positions)
    np.testing.assert_array_equal(a.step_clearance, b.step_clearance)


def test_random_walk_depends_on_seed(moderate_scenario):
    sc = moderate_scenario
    assert any(d.mode == "random_walk" for d in sc.obstacles)
    a = sim.run_episode(sc.grid, sc.start, sc.goal, "hevc", sc.obstacles, seed=1, time_limit=3)
    b = sim.run_episode(sc.grid, sc.start, sc.goal, "hevc", sc.obstacles, seed=2, time_limit=3)
    assert not np.array_equal(a.obstacle_positions, b.obstacle_positions)


# ---------------------------------------------------------------- success in the open


@pytest.mark.parametrize("planner", ALL_PLANNERS)
def test_success_open_map(planner):
    g = open_grid()
    far = MovingDisc((5.5, 0.6), 0.2, (0.0, 0.3), mode="bounce")
    ep = sim.run_episode(g, (0.6, 0.6), (5.2, 5.0), planner, [far], seed=0)
    assert ep.success and ep.reason == "goal" and not ep.collided
    assert np.linalg.norm(ep.position[-1] - ep.goal) <= ep.goal_tolerance
    assert ep.min_clearance >= 0
    assert ep.time_to_goal == pytest.approx(ep.t[-1])
    assert ep.path_length >= np.linalg.norm(ep.goal - ep.start) - ep.goal_tolerance
    check_limits(ep)


def test_dwa_executor_open_map():
    """The DWA local planner (the hybrid-astar executor) over a Theta* path."""
    g = open_grid()
    ep = sim.run_episode(g, (0.6, 0.6), (5.2, 5.0), "theta*", [], local="dwa", seed=0)
    assert ep.success and set(ep.mode[1:]) <= {"dwa", "brake", "emergency"}
    check_limits(ep)


# ---------------------------------------------------------------- collisions


@pytest.mark.parametrize("planner", GRID_PLANNERS)
@pytest.mark.parametrize("local", ["track", "dwa"])
def test_unavoidable_collision_is_detected(planner, local):
    """A disc twice as fast as the robot, driven down a corridor too narrow to let
    it pass: no executor can avoid it, and the collision must be reported."""
    g = corridor_grid()
    disc = MovingDisc((9.0, 0.5), 0.3, (-2.0, 0.0), mode="constant")
    ep = sim.run_episode(g, (0.5, 0.5), (9.5, 0.5), planner, [disc], seed=0, local=local)
    assert ep.collided and not ep.success and ep.reason == "collision"
    assert ep.min_clearance < 0
    truth = independent_clearance(ep)
    assert truth.min() < 0  # confirmed from the recorded series alone
    assert truth[:-1].min() >= 0  # and the episode stopped at the first bad step
    assert ep.min_clearance == pytest.approx(truth.min(), abs=1e-9)


def test_collision_between_samples_is_caught():
    """A disc passing through the robot's position *between* two recorded steps:
    the end points are clear, the swept check is not."""
    g = open_grid()
    # 24 m/s: 1.2 m per 0.05 s step, disc radius 0.1: jumps over the robot
    disc = MovingDisc((2.0, 4.6), 0.1, (0.0, -24.0), mode="constant")
    ep = sim.run_episode(g, (2.0, 4.0), (2.0, 5.5), "hevc", [disc], seed=0, time_limit=1.0)
    k = len(ep.t) - 1
    ends = min(
        np.linalg.norm(ep.position[k] - ep.obstacle_positions[k, 0]),
        np.linalg.norm(ep.position[k - 1] - ep.obstacle_positions[k - 1, 0]),
    )
    assert ep.collided
    assert ends - 0.1 - ep.robot_radius > 0  # invisible at the samples
    assert independent_clearance(ep).min() < 0


# ---------------------------------------------------------------- recorded series


@pytest.mark.parametrize("planner", GRID_PLANNERS)
def test_series_respect_limits_and_clearance(moderate_scenario, planner):
    sc = moderate_scenario
    lim = Limits(v_max=0.8, a_max=1.2)
    ep = sim.run_episode(sc.grid, sc.start, sc.goal, planner, sc.obstacles, limits=lim, seed=3)
    check_limits(ep)
    n = len(ep.t)
    assert ep.position.shape == (n, 2) and ep.obstacle_positions.shape == (n, 4, 2)
    assert ep.reference.shape == (n, 2) and ep.mode.shape == (n,)
    np.testing.assert_allclose(ep.t, np.arange(n) * ep.dt)
    truth = independent_clearance(ep)
    np.testing.assert_allclose(ep.step_clearance, truth, atol=1e-9)
    assert ep.min_clearance == pytest.approx(truth.min(), abs=1e-9)
    assert ep.collided == (truth.min() < 0)
    assert ep.path_length == pytest.approx(
        np.linalg.norm(np.diff(ep.position, axis=0), axis=1).sum()
    )
    assert ep.planning_time == pytest.approx(sum(ep.planning_times))
    assert ep.replans == len(ep.planning_times) - 1


def test_dwa_series_respect_limits(moderate_scenario):
    sc = moderate_scenario
    ep = sim.run_episode(
        sc.grid, sc.start, sc.goal, "theta*", sc.obstacles, local="dwa", seed=3, time_limit=15
    )
    check_limits(ep)
    np.testing.assert_allclose(ep.step_clearance, independent_clearance(ep), atol=1e-9)


def test_retime_limits():
    path = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.5], [0.5, 0.2], [3.0, 3.0]])
    ref = sim.retime(path, v_max=1.0, a=0.9, corner_tolerance=0.02)
    t = np.linspace(0, ref.duration, 4000)
    pos, vel, acc, s = ref.sample(t)
    assert np.linalg.norm(vel, axis=1).max() <= 1.0 + 1e-9
    assert np.all(np.diff(s) >= -1e-12)
    np.testing.assert_allclose(pos[0], path[0])
    np.testing.assert_allclose(pos[-1], path[-1])
    assert np.linalg.norm(vel[-1]) == 0
    # the filleted curve stays within the corner tolerance of the polyline
    dev = [
        min(brute.point_segment_distance(p, a, b) for a, b in zip(path[:-1], path[1:], strict=True))
        for p in ref.points
    ]
    assert max(dev) <= 0.02 + 1e-9


# ---------------------------------------------------------------- disc motion models


def test_bounce_stays_in_bounds():
    bounds = ((1.0, 1.0), (4.0, 3.0))
    d = MovingDisc((2.0, 2.0), 0.3, (2.7, -1.9), mode="bounce", bounds=bounds)
    ds = sim.DiscSet([d], ((0, 0), (6, 6)))
    for _ in range(5000):
        ds.step(0.05)
        c = ds.c[0]
        assert 1.3 - 1e-12 <= c[0] <= 3.7 + 1e-12 and 1.3 - 1e-12 <= c[1] <= 2.7 + 1e-12
        assert np.linalg.norm(ds.u[0]) == pytest.approx(np.hypot(2.7, -1.9))


def test_random_walk_reproducible_and_bounded():
    d = MovingDisc((3.0, 3.0), 0.2, (0.5, 0.0), mode="random_walk", turn_sigma=2.0)

    def track(seed):
        ds = sim.DiscSet([d], ((0, 0), (6, 6)), seed=seed)
        out = []
        for _ in range(400):
            ds.step(0.05)
            out.append(ds.c[0].copy())
        return np.array(out)

    a, b, c = track(4), track(4), track(5)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert a.min() >= 0.2 - 1e-12 and a.max() <= 5.8 + 1e-12
    own = MovingDisc((3.0, 3.0), 0.2, (0.5, 0.0), mode="random_walk", seed=99)
    np.testing.assert_array_equal(
        sim.DiscSet([own], ((0, 0), (6, 6)), seed=1).predict([0.0]),
        sim.DiscSet([own], ((0, 0), (6, 6)), seed=2).predict([0.0]),
    )


def test_constant_disc_moves_straight():
    ds = sim.DiscSet([MovingDisc((1.0, 1.0), 0.2, (10.0, 1.0))], ((0, 0), (2, 2)))
    for _ in range(10):
        ds.step(0.1)
    np.testing.assert_allclose(ds.c[0], (11.0, 2.0))


# ---------------------------------------------------------------- workload


def test_success_rate_small():
    r = sim.success_rate("hevc", "sparse", trials=2, seed=1, progress=False)
    assert r.trials == 2 and len(r.episodes) == 2 and 0 <= r.rate <= 1
    assert r.collisions == sum(e.collided for e in r.episodes)
    a = sim.make_scenario("sparse", (1, 0))
    np.testing.assert_array_equal(r.episodes[0].start, a.start)
    np.testing.assert_array_equal(r.episodes[0].grid.occupied, a.grid.occupied)


def test_plot_episode(tmp_path, moderate_scenario):
    sc = moderate_scenario
    ep = sim.run_episode(sc.grid, sc.start, sc.goal, "hevc", sc.obstacles, seed=0, time_limit=5)
    out = sim.plot_episode(ep, tmp_path / "ep.png")
    assert out.exists() and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# ---------------------------------------------------------------- bad input


def bad(match, **kw):
    args = dict(grid=open_grid(), start=(1.0, 1.0), goal=(4.0, 4.0))
    args.update(kw)
    with pytest.raises(ho.InvalidInputError, match=match):
        sim.run_episode(**args)


def test_bad_inputs():
    bad(r"start must be finite", start=(np.nan, 1.0))
    bad(r"start must have shape \(2,\)", start=(1.0, 1.0, 1.0))
    bad(r"goal .* is outside the grid", goal=(40.0, 1.0))
    bad(r"robot_radius must be finite and > 0, got -0.2", robot_radius=-0.2)
    bad(r"robot_radius must be finite and > 0, got nan", robot_radius=np.nan)
    bad(r"clearance Δ=0.1 must be >= robot_radius 0.2", clearance=0.1)
    bad(r"dt must be finite and > 0", dt=0.0)
    bad(r"planner must be one of", planner="dijkstra")
    bad(r"local must be 'track' or 'dwa'", local="mpc")
    bad(r"limits must be a hevc_otpa.sim.Limits", limits=(1.0, 1.0))
    bad(r"obstacles\[0\] must be a hevc_otpa.sim.MovingDisc", obstacles=[(1, 2, 3)])
    bad(
        r"obstacles\[0\] overlaps the robot at the start",
        obstacles=[MovingDisc((1.2, 1.0), 0.3, (0, 0))],
    )
    occ = np.zeros((48, 48), dtype=bool)
    occ[8, 8] = True
    g = ho.OccupancyGrid(occ, 0.125)
    bad(r"start \[1.0625, 1.0625\] is inside an obstacle", grid=g, start=(1.0625, 1.0625))
    bad(r"goal .* has clearance .* < Δ", grid=g, start=(4.0, 4.0), goal=(1.0625, 1.0625))
    bad(r"grid must be an OccupancyGrid", grid=np.zeros((4, 4)))
    with pytest.raises(ho.InvalidInputError, match=r"Limits.a_max must be finite and > 0"):
        Limits(a_max=-1)
    with pytest.raises(ho.InvalidInputError, match=r"MovingDisc.radius must be finite and > 0"):
        MovingDisc((0, 0), -1.0, (0, 0))
    with pytest.raises(ho.InvalidInputError, match=r"MovingDisc.mode must be one of"):
        MovingDisc((0, 0), 1.0, (0, 0), mode="zigzag")
    with pytest.raises(ho.InvalidInputError, match=r"MovingDisc.center must be finite"):
        MovingDisc((np.inf, 0), 1.0, (0, 0))
    with pytest.raises(ho.InvalidInputError, match=r"density must be one of"):
        sim.make_scenario("crowded")
    with pytest.raises(ho.InvalidInputError, match=r"must start with the whole disc inside"):
        sim.DiscSet([MovingDisc((0.1, 1.0), 0.3, (0, 0), mode="bounce")], ((0, 0), (5, 5)))


def test_hybrid_astar_runs_under_dwa(monkeypatch):
    """ "hybrid-astar" is driven by DWA and its first plan starts from the
    heading towards the goal (a spy on ho.plan records the call)."""
    from hevc_otpa import planning

    seen = []
    real = planning.plan

    def spy(*args, **kw):
        if kw.get("method") == "hybrid-astar":
            seen.append(kw["start_heading"])
        return real(*args, **kw)

    monkeypatch.setattr(planning, "plan", spy)
    ep = sim.run_episode(open_grid(), (0.6, 0.6), (5.2, 5.0), "hybrid-astar", [], seed=0)
    assert ep.local == "dwa" and ep.success
    assert seen[0] == pytest.approx(np.arctan2(4.4, 4.6))
    check_limits(ep)


def test_dwa_window_contains_in_place_rotation():
    """A robot at rest between two walls 1 cm beyond its radius, ahead and
    behind: every rollout with v ≠ 0 comes closer than R, so the only
    admissible commands are rotations on the spot (v = 0) — which the window
    must contain; in the open with only the velocity term it drives straight."""
    from hevc_otpa.sim.dwa import DWAConfig, dwa_command
    from hevc_otpa.sim.obstacles import DiscSet

    occ = np.zeros((48, 48), dtype=bool)
    occ[21, :] = occ[26, :] = True  # walls x ∈ [2.625, 2.75] and [3.25, 3.375]
    g = ho.OccupancyGrid(occ, 0.125)
    p = np.array([3.0, 3.0])
    discs = DiscSet([], g.bounds)
    lim = Limits()
    cfg = DWAConfig()
    v, w, ok = dwa_command(
        p, 0.0, 0.0, 0.0, p + [0.0, 2.0], p + [0.0, 2.0], g, discs, 0.24, lim, 0.05, cfg
    )
    assert ok and v == 0.0 and w > 0  # turning toward the carrot on the left
    speed_only = DWAConfig(progress=0.0, heading=0.0, clearance=0.0, velocity=1.0)
    g = open_grid()
    v, w, ok = dwa_command(
        p, 0.0, 0.5, 0.0, p + [3.0, 0.0], p + [3.0, 0.0], g, discs, 0.2, lim, 0.05, speed_only
    )
    assert ok and v > 0.5 and w == 0.0
