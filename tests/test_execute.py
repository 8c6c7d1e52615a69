"""The arm's real-time loop (issue 14): ho.execute among moving obstacles.

Every check is against an independent reference: coal on the URDF meshes
(tests/arm_reference.py) or the core's clearance recomputed from the
recorded states and obstacle poses; the limits are checked on the recorded
reference samples by finite differences."""

from __future__ import annotations

import math

import numpy as np
import pytest

import hevc_otpa as ho
from arm_reference import CoalReference
from hevc_otpa.arm_sim import ConstantVelocity, MovingObstacle, Waypoints, execute
from hevc_otpa.arm_sim.execute import DT, HOLD, STOP, TRACK

DELTA = 0.02
MARGIN = 0.005


@pytest.fixture(scope="module")
def setup():
    robot = ho.Robot.panda()
    scene = ho.Scene.load("examples/scenes/lab_bench.yaml")
    first = ho.plan_trajectory(
        robot, scene, robot.ready, np.array([0.30, 0.40, 0.35]),
        clearance=DELTA + MARGIN,
    )  # fmt: skip
    traj = ho.plan_trajectory(
        robot, scene, first.q[-1], np.array([0.30, -0.40, 0.30]),
        clearance=DELTA + MARGIN,
    )  # fmt: skip
    return robot, scene, traj


def _ee(robot, traj, t):
    q, _, _ = traj.sample([t])
    return robot.fk(q[0])[:3, 3]


def _parked_box(robot, traj):
    """A box slid onto the arm's path (arriving just before the arm) and left there."""
    for u in (0.7, 0.65, 0.6, 0.55, 0.5):
        target = _ee(robot, traj, u * traj.duration)
        box = ho.Box(center=target, size=(0.1, 0.1, 0.1), name="box")
        if robot.clearance(traj.q[-1], ho.Scene(boxes=[box]), gradient=False) > DELTA + 0.03:
            break
    t_seen = 0.2  # the arm is moving by then
    start = target + np.array([0.0, 0.0, 0.5])
    return MovingObstacle(
        "box", (0.1, 0.1, 0.1), Waypoints([t_seen, t_seen + 0.3], [start, target]),
        appear=t_seen, name="box",
    )  # fmt: skip


@pytest.fixture(scope="module")
def parked(setup):
    robot, scene, traj = setup
    ob = _parked_box(robot, traj)
    ex = execute(robot, scene, traj, [ob], seed=3, clearance=DELTA, tracking_margin=MARGIN)
    return ob, ex


@pytest.fixture(scope="module")
def unavoidable(setup):
    """A ball at 6 m/s aimed at the hand, visible 60 ms before it arrives:
    far less than the arm needs to brake."""
    robot, scene, traj = setup
    t_hit = round(0.5 * traj.duration, 2)
    target = _ee(robot, traj, t_hit)
    v = np.array([0.0, -6.0, 0.0])
    t_seen = t_hit - 0.06
    t_seen = math.floor(t_seen / 0.02) * 0.02  # visible at a monitor tick
    ob = MovingObstacle(
        "sphere", 0.04, ConstantVelocity(target - v * t_hit, v),
        appear=t_seen, disappear=t_hit + 0.3, name="ball",
    )  # fmt: skip
    ex = execute(robot, scene, traj, [ob], seed=1, clearance=DELTA, tracking_margin=MARGIN)
    return ob, ex


# ---------------------------------------------------------------- must show
def test_unavoidable_collision_is_a_failure_confirmed_by_coal(setup, unavoidable):
    robot, scene, _ = setup
    ob, ex = unavoidable
    assert not ex.success
    assert ex.violation and ex.contact
    assert ex.unavoidable and not ex.arm_caused  # the arm was braking when hit
    kinds = [e.kind for e in ex.events]
    assert "threat" in kinds and "stop" in kinds and "contact" in kinds
    # the exact minimum distance, recomputed from the recorded states and poses
    i = int(np.argmin(ex.clearance_moving))
    assert ex.min_clearance == pytest.approx(min(ex.clearance_moving[i], ex.clearance_static[i]))
    pos = ex.obstacle_positions[:, 0]
    present = ~np.isnan(pos[:, 0])
    idx = np.nonzero(present)[0]
    ours = []
    coal_d = []
    for k in idx[:: max(1, len(idx) // 40)].tolist() + [i]:
        sc = ho.Scene(spheres=[ho.Sphere(center=pos[k], radius=0.04, name="ball")])
        d_core = robot.clearance(ex.q[k], sc, gradient=False, cap=1.0)
        d_coal = CoalReference(robot, sc).distances(ex.q[k])[0]
        ours.append(min(ex.clearance_moving[k], ex.info["record_cap"]))
        coal_d.append(d_coal)
        if 0 < d_core < 0.99:
            assert d_coal == pytest.approx(d_core, abs=2e-4)
        assert min(d_core, ex.info["record_cap"]) == pytest.approx(ex.clearance_moving[k], abs=1e-9)
    # coal agrees that the arm was touched
    assert coal_d[-1] <= 1e-6
    assert ex.clearance_moving[i] <= 0


def test_parked_obstacle_safe_stop_then_certified_continuation(setup, parked):
    robot, scene, traj = setup
    ob, ex = parked
    assert ex.success, ex
    assert ex.reached_goal and ex.reason == "goal"
    kinds = [e.kind for e in ex.events]
    for k in ("threat", "stop", "at-rest", "replan", "resume", "goal"):
        assert k in kinds, kinds
    stops = ex.events_of("stop")
    assert all(e.info["certified"] for e in stops)
    assert any(e.info["outcome"] == "ok" for e in ex.events_of("replan"))
    assert ex.min_clearance >= DELTA
    # the goal is the planned one
    assert np.abs(ex.q_ref[-1] - traj.q[-1]).max() < 1e-9
    # independent: the resumed reference against the box where it rests and
    # the scene, by coal on the meshes (every 10 ms)
    t_resume = ex.events_of("resume")[-1].t
    sel = np.nonzero(ex.t >= t_resume)[0][::10]
    box = ob.scene_object(ex.t[-1])
    both = ho.Scene(
        boxes=list(scene.boxes) + [box], spheres=scene.spheres, cylinders=scene.cylinders,
        allowed_contacts=scene.allowed_contacts,
    )  # fmt: skip
    ref = CoalReference(robot, both)
    worst = ref.worst(ex.q_ref[sel])
    assert worst >= DELTA + MARGIN - 1e-6
    # and the executed (plant) states keep Δ by coal too
    assert ref.worst(ex.q[sel]) >= DELTA


def test_limits_during_stops_and_torque(setup, parked, unavoidable):
    robot, _, _ = setup
    for _, ex in (parked, unavoidable):
        vmax, amax, jmax = (ex.limits[k] for k in ("velocity", "acceleration", "jerk"))
        stop = ex.mode == STOP
        assert stop.any()
        assert np.all(np.abs(ex.qd_ref[stop]) <= vmax * (1 + 1e-9))
        assert np.all(np.abs(ex.qdd_ref[stop]) <= amax * (1 + 1e-9))
        # jerk by finite differences over every pair of ticks touching a stop
        pair = stop[1:] | stop[:-1]
        jerk = np.diff(ex.qdd_ref, axis=0) / DT
        assert np.all(np.abs(jerk[pair]) <= jmax * (1 + 1e-6))
        # positions within the joint limits
        assert np.all(ex.q_ref >= robot.lower - 1e-9) and np.all(ex.q_ref <= robot.upper + 1e-9)
        # applied torque within the effort limits at every step
        assert np.all(np.abs(ex.tau) <= ex.effort_limit + 1e-12)
    # in the parked episode the demand itself never saturated
    _, ex = parked
    assert np.all(np.abs(ex.tau_demand) <= ex.effort_limit)
    # at rest really means at rest
    assert np.all(ex.qd_ref[ex.mode == HOLD] == 0)
    assert (ex.mode == TRACK).any()


def test_same_seed_same_execution(setup, parked):
    robot, scene, traj = setup
    ob, ex = parked
    again = execute(robot, scene, traj, [ob], seed=3, clearance=DELTA, tracking_margin=MARGIN)
    assert again.same_as(ex)
    other = execute(
        robot, scene, traj, [ob], seed=4, clearance=DELTA, tracking_margin=MARGIN, time_limit=0.3
    )
    assert not other.same_as(ex)


def test_sweep_covers_the_motion():
    """The sweep's clearance lower-bounds the true one at sampled instants."""
    robot = ho.Robot.panda()
    from hevc_otpa.arm_sim import ObstacleSet, RandomWalk

    obs = [
        MovingObstacle("capsule", (0.04, 0.15), ConstantVelocity([0.6, 0.5, 0.4], [0, -0.8, 0]),
                       rpy=(0.3, 0.2, 0.1)),
        MovingObstacle("box", (0.1, 0.08, 0.12),
                       Waypoints([0.0, 0.2, 0.5],
                                 [[0.5, 0.3, 0.6], [0.5, 0.0, 0.5], [0.4, 0, 0.5]]),
                       rpy=(0.0, 0.4, 0.2)),
        MovingObstacle("sphere", 0.05, RandomWalk([0.5, -0.2, 0.4], 0.7, seed=2)),
    ]  # fmt: skip
    s = ObstacleSet(robot, obs)
    rng = np.random.default_rng(0)
    Q = np.array([robot.random_configuration(k) for k in range(12)])
    env = s.sweep_env(0.0, 0.0, 0.5)
    d_sweep = np.asarray(env.clearance_many(Q, 1.0))
    for t in rng.uniform(0.0, 0.5, 8):
        d_true = np.asarray(s.env_at(float(t)).clearance_many(Q, 1.0))
        assert np.all(d_sweep <= d_true + 1e-9)


def test_bad_input(setup):
    robot, scene, traj = setup
    ob = MovingObstacle("sphere", 0.05, ConstantVelocity([1, 1, 1], [0, 0, 0]))
    with pytest.raises(ValueError):
        execute(robot, scene, traj, [ob], clearance=-0.01)
    with pytest.raises(ValueError):
        execute(robot, scene, traj, [ob], horizon=float("nan"))
    with pytest.raises(ValueError):
        execute(robot, scene, traj, [ob], control_period=0.0205)
    with pytest.raises(ValueError):
        execute(robot, scene, "not a trajectory", [ob])
    with pytest.raises(ValueError):
        execute(robot, scene, traj, ["not an obstacle"])
    with pytest.raises(ho.InvalidInputError):
        MovingObstacle("sphere", 0.05, ConstantVelocity([1, 1], [0, 0, 0]))
    with pytest.raises(ho.InvalidInputError):
        MovingObstacle("box", (0.1, 0.1), ConstantVelocity([1, 1, 1]))
    with pytest.raises(ho.InvalidInputError):
        MovingObstacle("sphere", float("nan"), ConstantVelocity([1, 1, 1]))
    with pytest.raises(ho.InvalidInputError):
        MovingObstacle("cone", 0.1, ConstantVelocity([1, 1, 1]))
    with pytest.raises(ho.InvalidInputError):
        Waypoints([0.0, 0.0], [[0, 0, 0], [1, 1, 1]])
    with pytest.raises(ho.InvalidInputError):
        MovingObstacle("sphere", 0.05, ConstantVelocity([1, 1, 1]), appear=1.0, disappear=0.5)
    with pytest.raises(ho.InvalidInputError):
        execute(robot, scene, traj, [ob], planner="magic")


def test_ruckig_continuation_within_limits_and_certified(setup):
    """The rrt-connect-ruckig continuation: every reference sample within the
    velocity, acceleration and jerk limits (not only during stops), and the
    resumed reference keeps Δ + margin from the parked box by coal."""
    robot, scene, traj = setup
    ob = _parked_box(robot, traj)
    ex = execute(
        robot, scene, traj, [ob], seed=3, clearance=DELTA, tracking_margin=MARGIN,
        planner="rrt-connect-ruckig",
    )  # fmt: skip
    assert ex.success, ex
    vmax, amax, jmax = (ex.limits[k] for k in ("velocity", "acceleration", "jerk"))
    t_resume = ex.events_of("resume")[-1].t
    after = ex.t >= t_resume
    assert np.all(np.abs(ex.qd_ref[after]) <= vmax * (1 + 1e-9))
    assert np.all(np.abs(ex.qdd_ref[after]) <= amax * (1 + 1e-9))
    jerk = np.abs(np.diff(ex.qdd_ref, axis=0)) / DT
    assert np.all(jerk[after[1:] & after[:-1]] <= jmax * (1 + 1e-6))
    both = ho.Scene(
        boxes=list(scene.boxes) + [ob.scene_object(ex.t[-1])], spheres=scene.spheres,
        cylinders=scene.cylinders, allowed_contacts=scene.allowed_contacts,
    )  # fmt: skip
    assert CoalReference(robot, both).worst(ex.q_ref[after][::10]) >= DELTA + MARGIN - 1e-6


def test_success_rate_smoke():
    sr = ho.arm_success_rate("box-parked", 1, seed=0, progress=False)
    s = sr.summary()
    assert s["episodes"] == 1 and 0.0 <= s["success"] <= 1.0
    assert set(s) >= {"arm_caused", "unavoidable", "latency_p95", "time_to_goal_median"}
