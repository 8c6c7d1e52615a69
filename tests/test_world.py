"""The arm's world (hevc_otpa.world, rust/src/arm/world.rs) against closed forms,
coal, brute-force triangle distances and the grid's exact clearance."""

from __future__ import annotations

import math

import coal
import numpy as np
import pytest
import trimesh

import hevc_otpa as ho
from hevc_otpa import _core
from hevc_otpa.scene import _point_triangle_distance, _winding_number, rpy_to_matrix


def _rand_rot(rng):
    return rpy_to_matrix(rng.uniform(-math.pi, math.pi, 3))


def _pose(R, t):
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = R, t
    return m


# ---------------------------------------------------- closed-form references
def _sd_box(p, half):
    q = np.abs(p) - half
    out = np.linalg.norm(np.maximum(q, 0.0), axis=1)
    return np.where(np.all(q <= 0, axis=1), q.max(axis=1), out)


def _sd_cylinder(p, r, hh):
    rho = np.hypot(p[:, 0], p[:, 1]) - r
    z = np.abs(p[:, 2]) - hh
    out = np.hypot(np.maximum(rho, 0.0), np.maximum(z, 0.0))
    return np.where((rho <= 0) & (z <= 0), np.maximum(rho, z), out)


def _sd_capsule(p, r, hh):
    z = np.clip(p[:, 2], -hh, hh)
    return np.linalg.norm(p - np.stack([0 * z, 0 * z, z], 1), axis=1) - r


KINDS = {
    "box": lambda rng: ("box", list(rng.uniform(0.05, 0.5, 3))),
    "ball": lambda rng: ("ball", [rng.uniform(0.05, 0.5)]),
    "cylinder": lambda rng: ("cylinder", [rng.uniform(0.05, 0.4), rng.uniform(0.05, 0.4)]),
    "capsule": lambda rng: ("capsule", [rng.uniform(0.05, 0.4), rng.uniform(0.0, 0.4)]),
}


def _closed_form(kind, params, local):
    if kind == "box":
        return _sd_box(local, np.asarray(params))
    if kind == "ball":
        return np.linalg.norm(local, axis=1) - params[0]
    if kind == "cylinder":
        return _sd_cylinder(local, *params)
    return _sd_capsule(local, *params)


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_point_distances_match_closed_forms(kind):
    rng = np.random.default_rng(hash(kind) % 2**32)
    worst = 0.0
    for _ in range(40):
        _, params = KINDS[kind](rng)
        R, t = _rand_rot(rng), rng.uniform(-1, 1, 3)
        w = _core.CoreWorld([("o", kind, params, _pose(R, t), None, None)])
        pts = t + rng.normal(size=(200, 3)) * 0.4
        d, near, idx = w.distance(pts)
        want = _closed_form(kind, params, (pts - t) @ R)
        worst = max(worst, float(np.abs(d - want).max()))
        assert np.all(idx == 0)
        # the nearest point lies on the surface, at |d| from the point
        assert np.allclose(np.linalg.norm(pts - near, axis=1), np.abs(d), atol=1e-9)
    assert worst < 1e-9, worst


def test_sphere_distances_match_coal():
    """Sphere–primitive distances: world point distance minus the radius vs coal's GJK."""
    rng = np.random.default_rng(7)
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    worst = 0.0
    for trial in range(300):
        kind = sorted(KINDS)[trial % 4]
        _, params = KINDS[kind](rng)
        R, t = _rand_rot(rng), rng.uniform(-1, 1, 3)
        if kind == "box":
            shape = coal.Box(*(2 * np.asarray(params)))
        elif kind == "ball":
            shape = coal.Sphere(params[0])
        elif kind == "cylinder":
            shape = coal.Cylinder(params[0], 2 * params[1])
        else:
            shape = coal.Capsule(params[0], 2 * params[1])
        w = _core.CoreWorld([("o", kind, params, _pose(R, t), None, None)])
        c = t + rng.normal(size=3) * 0.6
        r = rng.uniform(0.01, 0.1)
        d, _, _ = w.distance(c[None])
        res.clear()
        tf_o = coal.Transform3s(R, t)
        tf_s = coal.Transform3s(np.eye(3), c)
        dc = coal.distance(shape, tf_o, coal.Sphere(r), tf_s, req, res)
        if dc > 1e-6:  # disjoint: coal's distance is exact there
            worst = max(worst, abs((d[0] - r) - dc))
        else:
            assert d[0] - r <= 1e-9
    assert worst < 1e-7, worst


def test_inside_solids_is_never_positive():
    rng = np.random.default_rng(3)
    for kind in KINDS:
        _, params = KINDS[kind](rng)
        w = _core.CoreWorld([("o", kind, params, np.eye(4), None, None)])
        pts = rng.uniform(-0.5, 0.5, size=(2000, 3))
        d, _, _ = w.distance(pts)
        inside = _closed_form(kind, params, pts) < 0
        assert inside.any()
        assert np.all(d[inside] < 0)


def _mesh_world(m: trimesh.Trimesh, kind="mesh"):
    V = np.ascontiguousarray(m.vertices, dtype=np.float64)
    F = np.ascontiguousarray(m.faces, dtype=np.int64)
    return _core.CoreWorld([("m", kind, [], np.eye(4), V, F)])


@pytest.mark.parametrize("flip", [False, True])
def test_mesh_distances_match_brute_force(flip, tmp_path):
    """A closed mesh (either orientation) is a solid: brute-force triangle
    distances outside, never positive inside (generalised winding number)."""
    rng = np.random.default_rng(11)
    m = trimesh.creation.icosphere(subdivisions=2, radius=0.3)
    m.vertices[:, 0] *= 1.6
    if flip:
        m.faces = m.faces[:, ::-1]
    tri = m.vertices[m.faces]
    pts = rng.uniform(-0.7, 0.7, size=(400, 3))
    brute = _point_triangle_distance(pts, tri)
    inside = np.abs(_winding_number(pts, tri)) > 0.5
    assert inside.any()
    d, _, _ = _mesh_world(m, "mesh").distance(pts)
    assert np.all(d[inside] < 0)
    assert np.allclose(np.abs(d), brute, atol=1e-9)
    d, _, _ = _mesh_world(m, "surface").distance(pts)
    assert np.allclose(d, brute, atol=1e-9)


def test_overlapping_shells_are_split_by_the_scene(tmp_path):
    """Two overlapping closed shells in one file: the core refuses them as one
    solid (its inside test is per shell); the scene passes one solid per shell."""
    rng = np.random.default_rng(12)
    a = trimesh.creation.icosphere(subdivisions=2, radius=0.3)
    b = trimesh.creation.box(extents=(0.2, 0.9, 0.2))
    m = trimesh.util.concatenate([a, b])
    with pytest.raises(ValueError, match="one connected component"):
        _mesh_world(m, "mesh")
    path = tmp_path / "two.stl"
    m.export(path)
    mesh = ho.Mesh(path=str(path), name="two")
    w = ho.Scene(meshes=[mesh]).world()
    pts = rng.uniform(-0.6, 0.6, size=(600, 3))
    V, F = mesh.triangles()  # the file's (float32) vertices
    tri = V[F]
    inside = (np.abs(_winding_number(pts, a.vertices[a.faces])) > 0.5) | (
        np.abs(_winding_number(pts, b.vertices[b.faces])) > 0.5
    )
    d, _ = w.distance(pts)
    assert np.all(d[inside] < 0)
    assert np.allclose(d[~inside], _point_triangle_distance(pts[~inside], tri), atol=1e-9)


def test_scene_world_splits_meshes_and_repairs_winding(tmp_path):
    box = trimesh.creation.box(extents=(0.2, 0.2, 0.2))
    box.faces[:3] = box.faces[:3, ::-1]  # inconsistent winding, still closed
    plate = trimesh.Trimesh(
        vertices=[[0, 0, 1], [1, 0, 1], [0, 1, 1]], faces=[[0, 1, 2]], process=False
    )
    path = tmp_path / "parts.stl"
    trimesh.util.concatenate([box, plate]).export(path)
    scene = ho.Scene(meshes=[ho.Mesh(path=str(path), name="parts")])
    w = scene.world()
    assert len(w.names) == 2 and set(w.objects) == {"parts"}
    d, _ = w.distance([[0.0, 0.0, 0.0], [0.2, 0.2, 1.5]])
    assert d[0] == pytest.approx(-0.1, abs=1e-6)  # inside the repaired box (STL: float32)
    assert d[1] == pytest.approx(0.5, abs=1e-6)  # above the open plate


def test_grid_world_matches_grid_clearance():
    rng = np.random.default_rng(5)
    occ = rng.random((20, 18, 16)) < 0.05
    g = ho.OccupancyGrid(occ, resolution=0.05, origin=(-0.3, 0.2, -0.1))
    w = ho.World.from_grid(g)
    lo, hi = (np.asarray(b) for b in g.bounds)
    pts = rng.uniform(lo - 0.05, hi + 0.05, size=(500, 3))
    d, _ = w.distance(pts)
    assert np.allclose(d, g.clearance(pts), atol=1e-12)


def test_scene_content_key_tracks_mesh_bytes(tmp_path):
    """A rewritten mesh file gives a different world (issue 12, item 3)."""
    path = tmp_path / "block.stl"
    trimesh.creation.box(extents=(0.1, 0.1, 0.1)).export(path)
    spec = {"meshes": [{"path": str(path), "name": "block"}]}
    s1 = ho.Scene.from_dict(spec)
    trimesh.creation.box(extents=(0.3, 0.1, 0.1)).export(path)  # same path, new content
    s2 = ho.Scene.from_dict(spec)
    assert s1.content_key() != s2.content_key()
    assert s1 != s2
    p = [[0.1, 0.0, 0.0]]
    assert s1.world().distance(p)[0][0] == pytest.approx(0.05, abs=1e-6)
    assert s2.world().distance(p)[0][0] < 0  # inside the new, longer block
    # s1 owns its snapshot: unchanged by the rewrite
    assert s1.world().distance(p)[0][0] == pytest.approx(0.05, abs=1e-6)


def test_bad_world_input_is_rejected():
    with pytest.raises(ValueError, match="radius must be finite and > 0"):
        _core.CoreWorld([("o", "ball", [-1.0], np.eye(4), None, None)])
    with pytest.raises(ValueError, match="not a rotation"):
        _core.CoreWorld([("o", "ball", [1.0], np.diag([2.0, 1, 1, 1]), None, None)])
    with pytest.raises(ValueError, match="unknown geometry kind"):
        _core.CoreWorld([("o", "cone", [1.0, 1.0], np.eye(4), None, None)])
    with pytest.raises(ValueError, match="indexes past"):
        _core.CoreWorld([("m", "mesh", [], np.eye(4), np.zeros((3, 3)), np.array([[0, 1, 5]]))])
    w = ho.Scene(spheres=[ho.Sphere(center=(0, 0, 0), radius=0.1)]).world()
    with pytest.raises(ValueError, match="finite"):
        w.distance([[np.nan, 0, 0]])
    with pytest.raises(ValueError, match="names no object"):
        ho.Scene(
            boxes=[ho.Box(center=(0, 0, 0), size=(1, 1, 1), name="a")],
            allowed_contacts=[("panda_link0", "b")],
        )
