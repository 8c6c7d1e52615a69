"""The robot collision model of the Rust core (hevc_otpa.bodies, rust/src/arm)
against Pinocchio (forward kinematics) and coal on the URDF collision meshes
(distances, verdicts, self pairs, certified segments)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import hevc_otpa as ho
from arm_reference import CoalReference
from hevc_otpa import motionbenchmaker as mbm

TREE_URDF = """<?xml version="1.0"?>
<robot name="tree">
  <link name="base"/>
  <link name="a1"/><link name="a2"/><link name="b1"/><link name="b2"/><link name="tipb"/>
  <joint name="ja1" type="revolute"><parent link="base"/><child link="a1"/>
    <origin xyz="0.1 0 0.2" rpy="0.3 0 0.1"/><axis xyz="0 0.6 0.8"/>
    <limit effort="5" velocity="2" lower="-2" upper="2"/></joint>
  <joint name="ja2" type="prismatic"><parent link="a1"/><child link="a2"/>
    <origin xyz="0 0.3 0" rpy="0 0.5 0"/><axis xyz="1 0 0"/>
    <limit effort="5" velocity="1" lower="-0.2" upper="0.3"/></joint>
  <joint name="jb1" type="revolute"><parent link="base"/><child link="b1"/>
    <origin xyz="-0.1 0 0.2" rpy="0 0 -0.4"/><axis xyz="1 0 0"/>
    <limit effort="5" velocity="2" lower="-2" upper="2"/></joint>
  <joint name="jb2" type="revolute"><parent link="b1"/><child link="b2"/>
    <origin xyz="0 0 0.4" rpy="0.2 0.1 0"/><axis xyz="0 0 1"/>
    <limit effort="5" velocity="2" lower="-3" upper="3"/></joint>
  <joint name="jtip" type="fixed"><parent link="b2"/><child link="tipb"/>
    <origin xyz="0.05 0 0.3" rpy="0 0 1.0"/></joint>
</robot>
"""


@pytest.fixture(scope="module")
def panda():
    return ho.Robot.panda()


@pytest.fixture(scope="module")
def mbm_robot():
    return mbm.robot()


@pytest.fixture(scope="module")
def bench():
    return ho.Scene.load("examples/scenes/lab_bench.yaml")


# --------------------------------------------------------------- kinematics
def _fk_error(robot, n=50, seed=0):
    rng = np.random.default_rng(seed)
    core, data = robot.collision_core, robot.model.createData()
    err = 0.0
    for _ in range(n):
        q = robot.random_configuration(rng)
        pin.forwardKinematics(robot.model, data, q)
        pin.updateFramePlacements(robot.model, data)
        J, F = core.joint_placements(q), core.frame_placements(q)
        err = max(err, max(np.abs(J[j] - data.oMi[j].homogeneous).max() for j in range(len(J))))
        err = max(err, max(np.abs(F[f] - data.oMf[f].homogeneous).max() for f in range(len(F))))
    return err


@pytest.mark.parametrize("which", ["panda", "ur5", "mbm"])
def test_fk_matches_pinocchio(which, panda, mbm_robot):
    robot = {"panda": panda, "mbm": mbm_robot}.get(which) or ho.Robot.ur5()
    assert _fk_error(robot) < 1e-12


def test_fk_matches_pinocchio_on_a_tree(tmp_path):
    path = tmp_path / "tree.urdf"
    path.write_text(TREE_URDF)
    robot = ho.Robot.from_urdf(path, ee_frame="tipb", load_geometry=False)
    assert robot.model.parents[robot.model.getJointId("jb1")] == 0  # two branches
    # no geometry: the core needs only the kinematics
    robot.set_collision_spheres(
        {"a2": (np.zeros((1, 3)), np.array([0.05])), "b2": (np.zeros((1, 3)), np.array([0.05]))},
        replace_all=True,
    )
    assert _fk_error(robot, n=100) < 1e-12


def _configs(robot, problems, n, rng, spread=0.15):
    """Random configurations: uniform, and near the problems' (tight) goals and starts."""
    out = []
    for k in range(n):
        if k % 3 == 0:
            out.append(robot.random_configuration(rng))
        else:
            p = problems[k % len(problems)]
            base = p.request.goal_q(robot) if k % 3 == 1 else p.request.start_q(robot)
            q = base + rng.normal(scale=spread, size=robot.nq)
            out.append(np.clip(q, robot.lower, robot.upper))
    return np.array(out)


def _near_contact(robot, ref, Q, rng, lo=-0.005, hi=0.03, iters=12):
    """Configurations whose coal world distance is drawn from [lo, hi] m: bisect
    on the segment from the problem's start (clear) towards each row of Q."""
    out = []
    for q_far, q in Q:
        target = rng.uniform(lo, hi)
        a, b = 0.0, 1.0
        if ref.distances(q)[0] > target or ref.distances(q_far)[0] < target:
            continue
        for _ in range(iters):
            m = 0.5 * (a + b)
            if ref.distances(q_far + m * (q - q_far))[0] > target:
                a = m
            else:
                b = m
        out.append(q_far + a * (q - q_far))
    return np.array(out)


def _verdict_stats(robot, scene, Q, delta, ref):
    """Counts of (optimistic, refused although ≥ Δ + 1 mm clear, within 1–3 cm of Δ)."""
    ours = robot.is_safe_many(Q, scene, delta)
    optimistic = refused = near = 0
    for q, ok in zip(Q, ours, strict=True):
        w, s = ref.distances(q)
        if ok and not (w >= delta - 1e-6 and s >= -1e-6):
            optimistic += 1
        if not ok and w >= delta + 1e-3 and s >= 1e-3:
            refused += 1
        near += delta + 0.01 <= w <= delta + 0.03
    assert ours.tolist() == [robot.is_safe(q, scene, delta) for q in Q]  # batch == single
    return optimistic, refused, near


@pytest.mark.parametrize("scenario", mbm.SCENARIOS)
def test_verdicts_match_coal_on_motionbenchmaker(scenario, mbm_robot):
    """Never accepted while the meshes are closer than Δ; always accepted when
    they are Δ + 1 mm clear (world and self pairs): uniform configurations and
    configurations bisected to within [-5, 30] mm of the obstacles."""
    rng = np.random.default_rng(sum(map(ord, scenario)))
    p = mbm.problem(scenario, 1 + rng.integers(100))
    ref = CoalReference(mbm_robot, p.scene)
    start = p.request.start_q(mbm_robot)
    towards = np.clip(
        p.request.goal_q(mbm_robot) + rng.normal(scale=0.3, size=(60, 7)),
        mbm_robot.lower,
        mbm_robot.upper,
    )
    near = _near_contact(mbm_robot, ref, [(start, q) for q in towards], rng)
    uniform = np.array([mbm_robot.random_configuration(rng) for _ in range(40)])
    assert len(near) >= 20
    for delta in (0.0, 0.01):
        Q = np.concatenate([uniform, near + 0.0])
        if delta:
            pairs = [(start, q) for q in towards[:20]]
            Q = np.concatenate(
                [Q, _near_contact(mbm_robot, ref, pairs, rng, delta - 0.005, delta + 0.03)]
            )
        opt, refused, n_near = _verdict_stats(mbm_robot, p.scene, Q, delta, ref)
        assert opt == 0 and refused == 0, (scenario, p.index, delta, opt, refused)


def test_verdicts_match_coal_on_the_bench(panda, bench):
    rng = np.random.default_rng(21)
    ref = CoalReference(panda, bench)
    Q = np.array([panda.random_configuration(rng) for _ in range(150)])
    # and configurations near the bench: perturbations of the ready pose
    Q = np.concatenate([Q, panda.ready + rng.normal(scale=0.5, size=(150, panda.nq))])
    Q = np.clip(Q, panda.lower, panda.upper)
    for delta in (0.0, 0.02):
        opt, refused, near = _verdict_stats(panda, bench, Q, delta, ref)
        assert opt == 0 and refused == 0, (delta, opt, refused)


def test_exact_clearance_matches_coal(mbm_robot):
    """robot.clearance is the exact mesh distance (where disjoint), and its
    gradient matches finite differences of coal's distance."""
    p = mbm.problem("bookshelf_small_panda", 3)
    ref = CoalReference(mbm_robot, p.scene)
    rng = np.random.default_rng(4)
    checked = 0
    for q in _configs(mbm_robot, [p], 60, rng):
        w, _ = ref.distances(q)
        v, g = mbm_robot.clearance(q, p.scene, cap=2.0)
        if w > 1e-4:
            assert v == pytest.approx(w, abs=2e-6), (v, w)
        else:
            assert v <= 1e-9
        if 0.005 < w < 0.5:
            eps = 1e-6
            fd = np.array(
                [
                    (ref.distances(q + eps * e)[0] - ref.distances(q - eps * e)[0]) / (2 * eps)
                    for e in np.eye(mbm_robot.nq)
                ]
            )
            if np.abs(fd - g).max() < 1e-3 * max(1.0, np.abs(fd).max()):
                checked += 1
            else:  # the nearest pair may switch within ±eps; the value must still agree
                assert v == pytest.approx(w, abs=2e-6)
    assert checked >= 10


def test_every_motionbenchmaker_start_and_goal_is_accepted(mbm_robot):
    refused = []
    for sc in mbm.SCENARIOS:
        for p in mbm.problems(sc):
            for tag, q in (
                ("start", p.request.start_q(mbm_robot)),
                ("goal", p.request.goal_q(mbm_robot)),
            ):
                v = mbm_robot.check(q, p.scene, 0.0)
                if v[0] != "safe":
                    refused.append((p.name, tag, v))
    assert refused == []


def test_base_is_checked_and_contacts_are_declared(panda, bench):
    """The fixed base is checked like any link (issue 12, item 5); a declared
    contact is the only way a base may touch its mounting surface."""
    undeclared = ho.Scene(boxes=bench.boxes, spheres=bench.spheres, cylinders=bench.cylinders)
    # the base stands on the bench top: touching is a contact, even at Δ = 0
    v = panda.check(panda.ready, undeclared, 0.0)
    assert v[:3] == ("collision", "panda_link0", "bench_top")
    assert panda.is_safe(panda.ready, bench, 0.02)
    # a box cutting 10 cm into the base: refused even though no moving link is near it
    cut = ho.Scene(
        boxes=[*bench.boxes, ho.Box(center=(0.0, -0.12, 0.1), size=(0.2, 0.1, 0.2), name="cut")],
        allowed_contacts=bench.allowed_contacts,
    )
    assert panda.check(panda.ready, cut, 0.0)[:3] == ("collision", "panda_link0", "cut")


def test_fingers_set_the_opening():
    closed = ho.Robot.panda(fingers=0.0)
    wide = ho.Robot.panda(fingers=0.04)
    q = closed.ready

    def gap(r):
        left, right = r.fk(q, "panda_leftfinger"), r.fk(q, "panda_rightfinger")
        return np.linalg.norm(left[:3, 3] - right[:3, 3])

    assert gap(wide) - gap(closed) == pytest.approx(0.08, abs=1e-9)
    with pytest.raises(ValueError, match="fingers"):
        ho.Robot.panda(fingers=0.5)


# ---------------------------------------------------------- certified motion
def _dense_min(robot, ref, qa, qb, step=0.001):
    """Coal's minimum world distance over samples `step` m of hand motion apart
    (the hand moves farthest of all links here)."""
    ts = np.linspace(0.0, 1.0, 201)
    hand = np.array([robot.fk(qa + t * (qb - qa), "panda_hand")[:3, 3] for t in ts])
    length = np.linalg.norm(np.diff(hand, axis=0), axis=1).sum()
    n = int(max(2, math.ceil(length / step)))
    return min(ref.distances(qa + t * (qb - qa))[0] for t in np.linspace(0, 1, n + 1))


def test_certified_segments_hold_under_dense_sampling(mbm_robot):
    p = mbm.problem("table_pick_panda", 7)
    ref = CoalReference(mbm_robot, p.scene)
    rng = np.random.default_rng(8)
    ends = (p.request.goal_q(mbm_robot), p.request.start_q(mbm_robot))
    certified = 0
    for k in range(40):
        lo, hi = mbm_robot.lower, mbm_robot.upper
        qa = np.clip(ends[k % 2] + rng.normal(scale=0.1, size=7), lo, hi)
        qb = np.clip(qa + rng.normal(scale=0.1, size=7), lo, hi)
        delta = (0.0, 0.005, 0.01)[k % 3]
        c = mbm_robot.certify_segment(qa, qb, p.scene, delta)
        if c.safe:
            certified += 1
            assert _dense_min(mbm_robot, ref, qa, qb) >= delta - 1e-6
    assert certified >= 10


def test_segment_through_an_obstacle_is_rejected(panda):
    q = panda.ready.copy()
    hand = panda.fk(q, "panda_hand")[:3, 3]
    scene = ho.Scene(spheres=[ho.Sphere(center=tuple(hand), radius=0.03, name="s")])
    qa, qb = q.copy(), q.copy()
    qa[0] -= 0.8
    qb[0] += 0.8
    assert panda.is_safe(qa, scene, 0.01) and panda.is_safe(qb, scene, 0.01)
    c = panda.certify_segment(qa, qb, scene, 0.01)
    assert not c.safe and c.reason == "collision" and 0 < c.t < 1
    assert panda.segment_is_safe(qa, qb, None, 0.01)


def test_segment_and_check_inputs(panda, bench):
    q = panda.ready
    bad = q.copy()
    bad[1] = panda.upper[1] + 0.1
    assert panda.certify_segment(q, bad, bench).reason == "limits"
    assert panda.check(bad, bench)[0:2] == ("limits", "panda_joint2")
    with pytest.raises(ValueError, match="clearance must be finite and >= 0"):
        panda.is_safe(q, bench, -0.1)
    with pytest.raises(ValueError, match="must be finite"):
        panda.is_safe(np.full(7, np.nan), bench)
    with pytest.raises(ValueError, match="7"):
        panda.is_safe(np.zeros(6), bench)
    with pytest.raises(ValueError, match="Scene, an OccupancyGrid"):
        panda.is_safe(q, "bench")
    batch = panda.certify_segments(np.stack([q, q]), np.stack([q + 0.05, bad]), bench, 0.02)
    assert batch.tolist() == [panda.segment_is_safe(q, q + 0.05, bench, 0.02), False]
