"""Sphere collision model: coverage, kinematics, gradients, certified motions, self-collision.

Every check is independent of the code under test where it matters: mesh
surfaces are sampled with trimesh from the URDF mesh files and placed with
Pinocchio's geometry placements; sphere centres are recomputed from
Pinocchio frame placements; distances come from ``grid.clearance`` (exact);
self-collisions are confirmed with coal on the real collision geometry.
"""

from __future__ import annotations

import math

import coal
import numpy as np
import pinocchio as pin
import pytest
import trimesh

import hevc_otpa as ho
from hevc_otpa import collision as col

RES = 0.02
ORIGIN = (-1.2, -1.2, -0.3)
SHAPE = (120, 120, 90)  # 2.4 x 2.4 x 1.8 m


class S:
    """The sphere checker (:mod:`hevc_otpa.collision`) behind the pre-core
    ``Robot`` API: these tests pin down the sphere model the core uses as its
    fast conservative bound."""

    def __init__(self, robot: ho.Robot) -> None:
        self.r = robot
        self.chk = robot._collision()

    def clearance(self, q, grid, **kw):
        return self.chk.clearance(self.r.data, np.asarray(q, dtype=float), grid, **kw)

    def self_clearance(self, q, **kw):
        return self.chk.self_clearance(self.r.data, np.asarray(q, dtype=float), **kw)

    def is_safe(self, q, grid, clearance=0.0):
        q = np.asarray(q, dtype=float)
        if not self.r.within_limits(q) or self.self_clearance(q) < 0.0:
            return False
        return grid is None or self.clearance(q, grid, gradient=False) >= clearance

    def certify_segment(self, qa, qb, grid, delta=0.0, **kw):
        qa, qb = (np.asarray(x, dtype=float) for x in (qa, qb))
        return self.chk.certify_segment(
            self.r.data, qa, qb, grid, float(delta), lower=self.r.lower, upper=self.r.upper, **kw
        )

    def segment_is_safe(self, qa, qb, grid, delta=0.0, **kw):
        return self.certify_segment(qa, qb, grid, delta, **kw).safe


def _grid_with_boxes(boxes) -> ho.OccupancyGrid:
    occ = np.zeros(SHAPE, dtype=bool)
    o = np.asarray(ORIGIN)
    for lo, hi in boxes:
        a = np.floor((np.asarray(lo) - o) / RES).astype(int)
        b = np.ceil((np.asarray(hi) - o) / RES).astype(int)
        occ[a[0] : b[0], a[1] : b[1], a[2] : b[2]] = True
    return ho.OccupancyGrid(occ, resolution=RES, origin=ORIGIN)


SCENE_BOXES = [
    ((-1.2, -1.2, -0.3), (1.2, 1.2, -0.06)),  # table under the robot
    ((0.45, -0.25, -0.06), (0.65, 0.25, 0.35)),  # block in front
    ((-0.55, 0.3, -0.06), (-0.3, 0.5, 0.7)),  # pillar behind-left
    ((-0.2, -0.7, 0.55), (0.25, -0.45, 0.75)),  # shelf on the right
]


@pytest.fixture(scope="module")
def panda() -> ho.Robot:
    return ho.Robot.panda()


@pytest.fixture(scope="module")
def ur5() -> ho.Robot:
    return ho.Robot.ur5()


@pytest.fixture(scope="module")
def grid() -> ho.OccupancyGrid:
    return _grid_with_boxes(SCENE_BOXES)


# --------------------------------------------------------------------------
# Independent surface samples of the collision geometry
# --------------------------------------------------------------------------


def _surface_points(go, n: int, rng: np.random.Generator) -> np.ndarray:
    """Points on one geometry object's surface, in its own frame (trimesh / analytic)."""
    g = go.geometry
    kind = type(g).__name__
    if kind == "Box":
        m = trimesh.creation.box(extents=2 * np.asarray(g.halfSide))
        pts, _ = trimesh.sample.sample_surface(m, n, seed=int(rng.integers(1 << 31)))
        return np.concatenate([pts, m.vertices])
    if kind == "Sphere":
        u = rng.normal(size=(n, 3))
        return g.radius * u / np.linalg.norm(u, axis=1, keepdims=True)
    if kind in ("Cylinder", "Capsule"):
        r, hl = g.radius, g.halfLength
        th = rng.uniform(0, 2 * np.pi, n)
        z = rng.uniform(-hl, hl, n)
        side = np.stack([r * np.cos(th), r * np.sin(th), z], 1)
        if kind == "Cylinder":
            rho = r * np.sqrt(rng.random(n))
            caps = np.stack([rho * np.cos(th), rho * np.sin(th), np.where(z > 0, hl, -hl)], 1)
        else:
            u = rng.normal(size=(n, 3))
            u = r * u / np.linalg.norm(u, axis=1, keepdims=True)
            caps = u + np.where(u[:, 2:] > 0, hl, -hl) * np.array([0, 0, 1.0])
        return np.concatenate([side, caps])
    mesh = trimesh.load(go.meshPath, force="mesh")
    mesh.apply_scale(np.asarray(go.meshScale))
    pts, _ = trimesh.sample.sample_surface(mesh, n, seed=int(rng.integers(1 << 31)))
    return np.concatenate([pts, mesh.vertices])


@pytest.mark.parametrize("name", ["panda", "ur5", "panda_collision"])
def test_spheres_cover_collision_geometry(name):
    robot = ho.Robot.from_example_robot_data(name)
    sm = robot.collision_spheres
    gm = robot.collision_model
    gd = pin.GeometryData(gm)
    data = robot.model.createData()
    rng = np.random.default_rng(1)
    assert sm.n_spheres > 0
    for _ in range(3):
        q = robot.random_configuration(rng)
        pin.updateGeometryPlacements(robot.model, data, gm, gd, q)
        centres, radii, link = robot.link_spheres(q)
        for i, go in enumerate(gm.geometryObjects):
            lname = robot.model.frames[go.parentFrame].name
            k = sm.link_names.index(lname)
            pts = _surface_points(go, 1500, rng)
            M = gd.oMg[i]
            world = pts @ np.asarray(M.rotation).T + np.asarray(M.translation)
            mine = link == k
            excess = np.min(
                np.linalg.norm(world[:, None] - centres[mine][None], axis=2) - radii[mine][None],
                axis=1,
            )
            assert excess.max() <= 1e-9, (name, go.name, excess.max())


def test_sphere_counts_and_sizes(panda, ur5):
    for robot in (panda, ur5):
        sm = robot.collision_spheres
        counts = sm.counts()
        assert all(1 <= c <= 8 for c in counts.values()), counts
        assert set(counts) == {
            robot.model.frames[go.parentFrame].name for go in robot.collision_model.geometryObjects
        }
        assert np.all(sm.radii > 0) and np.all(sm.radii < 0.2)


def test_interior_points_are_covered(panda):
    """Grid points inside the closed link meshes are inside the spheres too."""
    sm = panda.collision_spheres
    for go in panda.collision_model.geometryObjects:
        if type(go.geometry).__name__ == "Box":
            continue
        # interior grid points at a spacing the fit did not use
        tris, inner, _ = col.geometry_triangles(go.geometry, interior_spacing=0.007)
        assert len(inner) > 0
        M = go.placement
        inner_j = inner @ np.asarray(M.rotation).T + np.asarray(M.translation)
        frame = panda.model.frames[go.parentFrame]
        F = frame.placement
        inner_l = (inner_j - np.asarray(F.translation)) @ np.asarray(F.rotation)
        c, r = sm.for_link(frame.name)
        excess = np.min(np.linalg.norm(inner_l[:, None] - c[None], axis=2) - r[None], axis=1)
        assert excess.max() <= 1e-9, (go.name, excess.max())


# --------------------------------------------------------------------------
# Kinematics
# --------------------------------------------------------------------------


@pytest.mark.parametrize("which", ["panda", "ur5"])
def test_link_spheres_match_pinocchio(which, panda, ur5):
    robot = panda if which == "panda" else ur5
    sm = robot.collision_spheres
    data = robot.model.createData()
    rng = np.random.default_rng(2)
    for _ in range(10):
        q = robot.random_configuration(rng)
        centres, radii, link = robot.link_spheres(q)
        pin.framesForwardKinematics(robot.model, data, q)
        for i, name in enumerate(sm.link_names):
            M = data.oMf[robot.model.getFrameId(name)]
            c_local, r = sm.for_link(name)
            expect = np.array([M.act(c) for c in c_local])
            np.testing.assert_allclose(centres[link == i], expect, atol=1e-12)
            np.testing.assert_allclose(radii[link == i], r)


# --------------------------------------------------------------------------
# Clearance and its gradient
# --------------------------------------------------------------------------


def _independent_clearance(robot, q, grid):
    centres, radii, _ = robot.link_spheres(q)
    moving = robot.collision_spheres.joint != 0
    return np.min(grid.clearance(centres[moving]) - radii[moving])


def test_clearance_is_exact_min(panda, grid):
    rng = np.random.default_rng(3)
    for _ in range(60):
        q = panda.random_configuration(rng)
        v, g = S(panda).clearance(q, grid)
        assert v == pytest.approx(_independent_clearance(panda, q, grid), abs=1e-12)
        assert S(panda).clearance(q, grid, gradient=False) == v
        vals = S(panda).clearance(q, grid, return_all=True, gradient=False)
        assert vals.min() == pytest.approx(v, abs=1e-12)
        # a cap gives a lower bound
        assert S(panda).clearance(q, grid, gradient=False, cap=0.05) <= v + 1e-12


def test_edt_bounds_bracket_exact_distance(grid):
    rng = np.random.default_rng(4)
    P = rng.uniform(-1.4, 1.7, (20000, 3))
    lb, ub = col._grid_bounds(grid)(P)
    D = grid.clearance(P)
    assert np.all(lb <= D + 1e-12) and np.all(D <= ub + 1e-12)


def test_clearance_gradient_matches_finite_differences(panda, grid):
    rng = np.random.default_rng(5)
    checked = 0
    eps = 1e-6
    while checked < 12:
        q = panda.random_configuration(rng)
        vals, G = S(panda).clearance(q, grid, return_all=True)
        v, g = S(panda).clearance(q, grid)
        if v <= 0.01:
            continue
        srt = np.sort(vals)
        if srt[1] - srt[0] < 1e-3:  # near a switch of the active sphere: min not smooth
            continue
        fd = np.empty(panda.nq)
        fd_all = np.empty((len(vals), panda.nq))
        for j in range(panda.nq):
            e = np.zeros(panda.nq)
            e[j] = eps
            fd[j] = (
                S(panda).clearance(q + e, grid, gradient=False)
                - S(panda).clearance(q - e, grid, gradient=False)
            ) / (2 * eps)
            fd_all[:, j] = (
                S(panda).clearance(q + e, grid, return_all=True, gradient=False)
                - S(panda).clearance(q - e, grid, return_all=True, gradient=False)
            ) / (2 * eps)
        np.testing.assert_allclose(g, fd, atol=1e-5)
        ok = vals > 0.01  # D differentiable away from the obstacles
        np.testing.assert_allclose(G[ok], fd_all[ok], atol=1e-4)
        checked += 1


def test_is_safe(panda, grid):
    q = panda.ready.copy()
    v = S(panda).clearance(q, grid, gradient=False)
    assert v > 0.05
    assert S(panda).is_safe(q, grid, 0.0)
    assert S(panda).is_safe(q, grid, v - 1e-6)
    assert not S(panda).is_safe(q, grid, v + 1e-6)
    q_out = q.copy()
    q_out[3] = panda.upper[3] + 0.01
    assert not S(panda).is_safe(q_out, grid, 0.0)
    assert S(panda).is_safe(q, None)


# --------------------------------------------------------------------------
# Self-collision
# --------------------------------------------------------------------------


def _coal_self_collision(robot, q, data, gd, pairs_links) -> bool:
    """Coal on the real meshes, restricted to the link pairs the spheres check."""
    gm = robot.collision_model
    pin.updateGeometryPlacements(robot.model, data, gm, gd, q)
    for k, cp in enumerate(gm.collisionPairs):
        la = robot.model.frames[gm.geometryObjects[cp.first].parentFrame].name
        lb = robot.model.frames[gm.geometryObjects[cp.second].parentFrame].name
        if frozenset((la, lb)) in pairs_links and pin.computeCollision(gm, gd, k):
            return True
    return False


@pytest.mark.parametrize("which", ["panda", "ur5"])
def test_self_collision_ready_free_and_sound(which, panda, ur5):
    robot = panda if which == "panda" else ur5
    assert S(robot).self_clearance(robot.ready) > 0.0
    chk = robot._collision()
    names = robot.collision_spheres.link_names
    pairs = {frozenset((names[a], names[b])) for a, b in chk.link_pairs}
    assert pairs
    gd = pin.GeometryData(robot.collision_model)
    data = robot.model.createData()
    assert not _coal_self_collision(robot, robot.ready, data, gd, pairs)
    rng = np.random.default_rng(6)
    hits = 0
    for _ in range(400):
        q = robot.random_configuration(rng)
        if _coal_self_collision(robot, q, data, gd, pairs):
            hits += 1
            assert S(robot).self_clearance(q) < 0.0  # the spheres contain the meshes
    assert hits > 0


def test_folded_arm_is_flagged(panda, grid):
    # elbow fully bent, wrist folded back: the hand hits the shoulder links
    q = np.array([0.0, 0.3, 0.0, -3.0, 0.0, 0.6, 0.78])
    assert panda.within_limits(q)
    chk = panda._collision()
    names = panda.collision_spheres.link_names
    pairs = {frozenset((names[a], names[b])) for a, b in chk.link_pairs}
    gd = pin.GeometryData(panda.collision_model)
    assert _coal_self_collision(panda, q, panda.model.createData(), gd, pairs)
    assert S(panda).self_clearance(q) < 0
    assert not S(panda).is_safe(q, grid, 0.0)
    assert not S(panda).segment_is_safe(panda.ready, q, None)
    cert = S(panda).certify_segment(panda.ready, q, None)
    assert cert.reason == "self-collision"


# --------------------------------------------------------------------------
# Certified motions
# --------------------------------------------------------------------------


def _segment_violation(robot, qa, qb, grid, delta, n=2000) -> float:
    """Worst (most negative) margin over n+1 samples: exact D of every moving sphere."""
    chk = robot._collision()
    moving = chk.moving
    worst = math.inf
    for t in np.linspace(0.0, 1.0, n + 1):
        q = qa + t * (qb - qa)
        c, r, _ = robot.link_spheres(q)
        m = np.min(grid.clearance(c[moving]) - r[moving] - delta) if grid is not None else 0.0
        s = S(robot).self_clearance(q)
        worst = min(worst, m, s)
    return worst


def test_certified_segments_are_safe_at_fine_sampling(panda, grid):
    rng = np.random.default_rng(7)
    delta = 0.03
    certified = rejected = 0
    tries = 0
    while certified < 6 and tries < 400:
        tries += 1
        qa = panda.random_configuration(rng)
        qb = np.clip(qa + rng.uniform(-0.8, 0.8, panda.nq), panda.lower, panda.upper)
        if not (S(panda).is_safe(qa, grid, delta) and S(panda).is_safe(qb, grid, delta)):
            continue
        cert = S(panda).certify_segment(qa, qb, grid, delta)
        if not cert.safe:
            rejected += 1
            continue
        certified += 1
        assert _segment_violation(panda, qa, qb, grid, delta) >= 0.0
    assert certified >= 6, (certified, rejected, tries)


def test_segment_through_obstacle_is_rejected(panda):
    q_mid = panda.ready.copy()
    hand = panda.fk(q_mid, "panda_hand")[:3, 3]
    lo, hi = hand - 0.04, hand + 0.04
    g = _grid_with_boxes([(lo, hi)])
    qa, qb = q_mid.copy(), q_mid.copy()
    qa[0] -= 0.9
    qb[0] += 0.9
    delta = 0.01
    assert S(panda).is_safe(qa, g, delta) and S(panda).is_safe(qb, g, delta)
    assert not S(panda).is_safe(q_mid, g, 0.0)
    cert = S(panda).certify_segment(qa, qb, g, delta)
    assert not cert.safe and cert.reason == "collision"
    assert 0.0 < cert.t < 1.0
    assert not S(panda).segment_is_safe(qa, qb, g, delta)
    # the same motion without the obstacle is certified
    empty = _grid_with_boxes([])
    assert S(panda).segment_is_safe(qa, qb, empty, delta)


def test_segment_limits_and_trivial(panda, grid):
    q = panda.ready.copy()
    assert S(panda).segment_is_safe(q, q, grid, 0.02)
    bad = q.copy()
    bad[1] = panda.upper[1] + 0.1
    cert = S(panda).certify_segment(q, bad, grid, 0.02)
    assert not cert.safe and cert.reason == "limits"
    with pytest.raises(ValueError):
        S(panda).segment_is_safe(q, q, grid, -0.1)


def test_tight_segment_never_falsely_certified(panda):
    """The hand sweeps past a block; Δ is swept across the true minimum
    clearance of the motion: certified only when truly Δ-safe, and tight."""
    q_mid = panda.ready.copy()
    hand = panda.fk(q_mid, "panda_hand")[:3, 3]
    c, r, _ = panda.link_spheres(q_mid)
    lo = np.array([(c[:, 0] + r).max() + 0.04, -0.05, hand[2] - 0.1])
    g = _grid_with_boxes([(lo, lo + [0.1, 0.1, 0.2])])
    qa, qb = q_mid.copy(), q_mid.copy()
    qa[0] -= 0.4
    qb[0] += 0.4
    outcomes = []
    for delta in np.linspace(0.026, 0.036, 6):
        assert S(panda).is_safe(qa, g, delta) and S(panda).is_safe(qb, g, delta)
        worst = _segment_violation(panda, qa, qb, g, delta, n=2000)
        safe = S(panda).segment_is_safe(qa, qb, g, delta)
        if safe:
            assert worst >= 0.0, (delta, worst)
        outcomes.append((safe, worst))
    assert outcomes[0][0] and outcomes[0][1] > 0  # clear by a few mm: certified
    assert not outcomes[-1][0] and outcomes[-1][1] < 0


def test_lipschitz_bounds_hold(panda):
    """Sphere displacement over a segment never exceeds the bounds used to certify."""
    chk = panda._collision()
    idx = np.flatnonzero(chk.moving)
    rng = np.random.default_rng(9)
    data = panda.model.createData()
    for _ in range(4):
        qa = panda.random_configuration(rng)
        qb = np.clip(qa + rng.uniform(-1.0, 1.0, panda.nq), panda.lower, panda.upper)
        dq = np.abs(qb - qa)
        L = chk.rho[idx] @ dq
        w = chk.rho[idx] * dq
        m_rev = chk._maskf[idx] * chk._revolute * dq
        B = np.sum(w * (np.cumsum(m_rev, axis=1) - m_rev), axis=1)
        ts = np.linspace(0, 1, 201)
        C = np.array([panda.link_spheres(qa + t * (qb - qa))[0][idx] for t in ts])
        for s_i in range(0, len(ts), 20):
            q = qa + ts[s_i] * (qb - qa)
            # independent Jacobian of each sphere centre: frame Jacobian + lever arm
            pin.computeJointJacobians(panda.model, data, q)
            pin.updateFramePlacements(panda.model, data)
            A = np.empty(len(idx))
            for n_, i in enumerate(idx):
                fid = int(chk.spheres.link_frame_ids[chk.link[i]])
                Jf = pin.getFrameJacobian(
                    panda.model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
                )
                lever = C[s_i, n_] - data.oMf[fid].translation
                Jc = Jf[:3] + np.cross(Jf[3:].T, lever).T
                a = np.linalg.norm(Jc, axis=0)
                assert np.all(a <= chk.rho[i] + 1e-9)  # distance to axis <= chain bound
                A[n_] = a @ dq
            tau = np.abs(ts - ts[s_i])
            disp = np.linalg.norm(C - C[s_i], axis=2)  # (T, E)
            assert np.all(disp <= L[None] * tau[:, None] + 1e-9)
            bound = A[None] * tau[:, None] + 0.5 * B[None] * tau[:, None] ** 2
            assert np.all(disp <= bound + 1e-9)


# --------------------------------------------------------------------------
# Overrides, YAML, cache
# --------------------------------------------------------------------------


def _small_robot() -> ho.Robot:
    """A 2-link planar arm with one box per link (fast to fit)."""
    base = ho.Robot.planar([0.4, 0.3])
    model = base.model
    gm = pin.GeometryModel()
    for i, L in enumerate([0.4, 0.3]):
        jid = model.getJointId(f"joint{i + 1}")
        fid = model.getFrameId(f"link{i + 1}")
        placement = pin.SE3(np.eye(3), np.array([L / 2, 0, 0]))
        go = pin.GeometryObject(f"link{i + 1}_0", jid, fid, placement, coal.Box(L, 0.05, 0.05))
        gm.addGeometryObject(go)
    gm.addAllCollisionPairs()
    return ho.Robot(model, gm, ee_frame="ee", name="boxes2")


def test_cache_and_override(tmp_path, monkeypatch):
    monkeypatch.setenv(col.CACHE_ENV_VAR, str(tmp_path))
    robot = _small_robot()
    sm = robot.collision_spheres
    assert sm.source == "fitted"
    files = list(tmp_path.glob("spheres_boxes2_*.npz"))
    assert len(files) == 1
    again = _small_robot().collision_spheres
    assert again.source == "cache"
    np.testing.assert_array_equal(again.radii, sm.radii)
    np.testing.assert_allclose(again.centres_local, sm.centres_local)
    # override one link
    robot.set_collision_spheres({"link2": (np.array([[0.15, 0.0, 0.0]]), np.array([0.2]))})
    c, r = robot.collision_spheres.for_link("link2")
    np.testing.assert_allclose(c, [[0.15, 0.0, 0.0]])
    np.testing.assert_allclose(r, [0.2])
    assert robot.collision_spheres.for_link("link1")[1].shape == sm.for_link("link1")[1].shape
    q = np.array([0.3, -0.4])
    centres, radii, link = robot.link_spheres(q)
    M = robot.fk(q, "link2")
    np.testing.assert_allclose(centres[link == 1][0], M[:3, :3] @ [0.15, 0, 0] + M[:3, 3])
    # YAML round trip
    path = tmp_path / "spheres.yaml"
    col.save_spheres_yaml(robot.collision_spheres, path)
    other = _small_robot()
    other.set_collision_spheres(path, replace_all=True)
    np.testing.assert_allclose(other.collision_spheres.radii, robot.collision_spheres.radii)
    with pytest.raises(ValueError):
        robot.set_collision_spheres({"nope": ([[0, 0, 0]], [0.1])})
    with pytest.raises(ValueError):
        robot.set_collision_spheres({"link1": ([[0, 0, 0]], [0.1, 0.2])})
