"""Scenes: validation, YAML/JSON files, and conservative, tight rasterisation.

Conservativeness is checked against an independent exact distance: a small
second-order cone program (Clarabel) for the distance between a cell box and a
primitive, on every cell near the primitive's surface. Cells whose centre lies
inside the primitive must be occupied, cells whose centre is farther than half
a cell diagonal must be free, and for the rest the SOCP decides: free cells
must be at a positive distance, occupied ones touch (to the 1e-6-cell growth
of the rasteriser).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import clarabel
import numpy as np
import pytest
import scipy.sparse as sp
import trimesh
from scipy import ndimage
from scipy.spatial.transform import Rotation

import hevc_otpa as ho
from hevc_otpa import _core
from hevc_otpa.scene import (
    Box,
    Cylinder,
    Mesh,
    Scene,
    Sphere,
    matrix_to_rpy,
    rasterize,
    rpy_to_matrix,
)

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "scenes"
HAVE_RUST = hasattr(_core, "rasterize_scene")
BACKENDS = ["numpy", "rust"] if HAVE_RUST else ["numpy"]
SQ3 = math.sqrt(3.0)


# ------------------------------------------------------- independent checker
def socp_distance(lo, hi, prim) -> float:
    """Distance between the box [lo, hi] and a primitive by a conic program:
    min t s.t. ||p - q|| <= t, p in the box, q in the primitive."""
    rows, b, cones = [], [], []

    def row(*coefs):
        r = np.zeros(7)
        for k, v in coefs:
            r[k] += v
        return r

    rows.append(row((6, -1.0)))
    b.append(0.0)
    for i in range(3):
        rows.append(row((i, -1.0), (3 + i, 1.0)))
        b.append(0.0)
    cones.append(clarabel.SecondOrderConeT(4))
    for i in range(3):
        rows += [row((i, 1.0)), row((i, -1.0))]
        b += [hi[i], -lo[i]]
    cones.append(clarabel.NonnegativeConeT(6))
    c = np.asarray(prim.center)
    if isinstance(prim, Sphere):
        rows.append(np.zeros(7))
        b.append(prim.radius)
        for i in range(3):
            rows.append(row((3 + i, -1.0)))
            b.append(-c[i])
        cones.append(clarabel.SecondOrderConeT(4))
    elif isinstance(prim, Box):
        rot, h = rpy_to_matrix(prim.rpy), 0.5 * np.asarray(prim.size)
        for j in range(3):
            u = rot[:, j]
            rows += [np.r_[0, 0, 0, u, 0], np.r_[0, 0, 0, -u, 0]]
            b += [h[j] + u @ c, h[j] - u @ c]
        cones.append(clarabel.NonnegativeConeT(6))
    else:  # Cylinder
        rot, hh = rpy_to_matrix(prim.rpy), 0.5 * prim.height
        a = rot[:, 2]
        rows += [np.r_[0, 0, 0, a, 0], np.r_[0, 0, 0, -a, 0]]
        b += [hh + a @ c, hh - a @ c]
        cones.append(clarabel.NonnegativeConeT(2))
        rows.append(np.zeros(7))
        b.append(prim.radius)
        for j in range(2):
            rows.append(np.r_[0, 0, 0, -rot[:, j], 0])
            b.append(-rot[:, j] @ c)
        cones.append(clarabel.SecondOrderConeT(3))
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-11
    q = np.zeros(7)
    q[6] = 1.0
    sol = clarabel.DefaultSolver(
        sp.csc_matrix((7, 7)), q, sp.csc_matrix(np.array(rows)), np.array(b), cones, settings
    ).solve()
    assert str(sol.status) in ("Solved", "AlmostSolved"), sol.status
    x = np.asarray(sol.x)
    return float(np.linalg.norm(x[:3] - x[3:6]))


def random_primitive(kind: str, rng) -> Box | Sphere | Cylinder:
    """A primitive of 1-6 cells in a grid of unit cells, centred near (8, 8, 8)."""
    c = 8.0 + rng.uniform(-1, 1, 3)
    rpy = rng.uniform(-math.pi, math.pi, 3)
    if kind == "sphere":
        return Sphere(center=c, radius=rng.uniform(0.3, 3.5))
    if kind == "box":
        return Box(center=c, size=rng.uniform(0.3, 6.0, 3), rpy=rpy)
    return Cylinder(center=c, radius=rng.uniform(0.2, 3.0), height=rng.uniform(0.3, 6.0), rpy=rpy)


def grown_volume(prim, rho: float) -> float:
    """Volume of the primitive grown by rho (Steiner's formula; exact for convex bodies)."""
    if isinstance(prim, Sphere):
        return 4 / 3 * math.pi * (prim.radius + rho) ** 3
    if isinstance(prim, Box):
        a, b, c = prim.size
        return (
            a * b * c
            + 2 * (a * b + b * c + a * c) * rho
            + math.pi * (a + b + c) * rho**2
            + 4 / 3 * math.pi * rho**3
        )
    r, h = prim.radius, prim.height
    return (
        math.pi * r * r * h
        + (2 * math.pi * r * h + 2 * math.pi * r * r) * rho
        + (math.pi * h + math.pi**2 * r) * rho**2
        + 4 / 3 * math.pi * rho**3
    )


def shell_check(prim, occs: dict[str, np.ndarray]):
    """Classify the cells near `prim` (grid of unit cells at the origin) and
    check each occupancy in `occs` against the classification."""
    lo, hi = prim.aabb()
    a = np.maximum(np.floor(lo).astype(int) - 1, 0)
    b = np.minimum(np.floor(hi).astype(int) + 1, 15)
    idx = np.stack(np.meshgrid(*[np.arange(a[d], b[d] + 1) for d in range(3)], indexing="ij"), -1)
    idx = idx.reshape(-1, 3)
    dc = prim.distance(idx + 0.5)  # exact distance of the cell centres
    inside = dc == 0
    far = dc > SQ3 / 2 + 1e-6
    shell = np.flatnonzero(~inside & ~far)
    d = np.array([socp_distance(idx[k], idx[k] + 1.0, prim) for k in shell])
    for name, occ in occs.items():
        o = occ[idx[:, 0], idx[:, 1], idx[:, 2]]
        assert o[inside].all(), f"{name}: a cell whose centre is inside {prim} is free"
        assert not o[far].any(), f"{name}: a cell farther than half a diagonal is occupied"
        os_ = o[shell]
        assert np.all(d[~os_] > 5e-7), f"{name}: free cell(s) touch {prim}: {d[~os_].min()}"
        assert np.all(d[os_] < 2e-6), f"{name}: occupied cell(s) away from {prim}: {d[os_].max()}"
        # outside the candidate box nothing is set
        assert occ.sum() == o.sum()
    return len(shell)


# ------------------------------------------------------------ conservative
@pytest.mark.parametrize("kind", ["sphere", "box", "cylinder"])
def test_rasterisation_is_exact_on_random_poses(kind):
    rng = np.random.default_rng({"sphere": 1, "box": 2, "cylinder": 3}[kind])
    checked = 0
    for _ in range(15):
        prim = random_primitive(kind, rng)
        scene = Scene(**{kind + "s" if kind != "box" else "boxes": [prim]})
        occs = {be: rasterize(scene, (16, 16, 16), (0, 0, 0), 1.0, backend=be) for be in BACKENDS}
        checked += shell_check(prim, occs)
        for occ in occs.values():  # not grossly over-conservative
            assert occ.sum() <= grown_volume(prim, SQ3)
    assert checked > 600  # cells decided by the conic program


def test_touching_is_occupied_exactly_at_cell_boundaries():
    # box faces exactly on grid planes: the closed neighbouring cells touch
    s = 0.05
    box = Box(center=(0.5, 0.5, 0.5), size=(0.2, 0.1, 0.3))  # [0.4,0.6]x[0.45,0.55]x[0.35,0.65]
    for be in BACKENDS:
        occ = rasterize(Scene(boxes=[box]), (20, 20, 20), (0, 0, 0), s, backend=be)
        want = np.zeros_like(occ)
        want[7:13, 8:12, 6:14] = True
        np.testing.assert_array_equal(occ, want)
        # a sphere reaching exactly to a cell corner
        sph = Sphere(center=(0.5, 0.5, 0.5), radius=math.sqrt(3) * 0.05)
        occ = rasterize(Scene(spheres=[sph]), (20, 20, 20), (0, 0, 0), s, backend=be)
        assert occ[8, 8, 8] and occ[11, 11, 11]  # their corners (0.45,)*3, (0.55,)*3 lie on it
        assert not occ[7, 10, 10]  # [0.35, 0.4] x ...: 0.1 away in x > r = 0.0866


@pytest.mark.parametrize("kind", ["sphere", "box", "cylinder"])
def test_dense_samples_and_volume_at_1cm(kind):
    rng = np.random.default_rng(7)
    s = 0.01
    for _ in range(3):
        p = random_primitive(kind, rng)
        # scale to metres: ~3..50 cells at 1 cm
        if isinstance(p, Sphere):
            p = Sphere(center=np.asarray(p.center) * 0.02, radius=p.radius * 0.02)
        elif isinstance(p, Box):
            p = Box(center=np.asarray(p.center) * 0.02, size=np.asarray(p.size) * 0.02, rpy=p.rpy)
        else:
            p = Cylinder(
                center=np.asarray(p.center) * 0.02,
                radius=p.radius * 0.02,
                height=p.height * 0.02,
                rpy=p.rpy,
            )
        scene = Scene(**{kind + "s" if kind != "box" else "boxes": [p]})
        g = scene.to_grid(s, padding=0.02)
        occ = g.occupied
        assert occ.sum() * s**3 <= grown_volume(p, SQ3 * s)
        assert occ.sum() * s**3 >= p.volume  # the cells cover the solid
        # samples of the solid (interior and surface) lie in occupied cells
        lo, hi = p.aabb()
        pts = rng.uniform(lo, hi, (200_000, 3))
        pts = pts[p.distance(pts) == 0]
        surf = _surface_samples(p, rng, 50_000)
        for q in (pts, surf):
            cells = g.world_to_cell(q)
            assert occ[cells[:, 0], cells[:, 1], cells[:, 2]].all()


def _surface_samples(p, rng, n):
    if isinstance(p, Sphere):
        v = rng.normal(size=(n, 3))
        return np.asarray(p.center) + p.radius * v / np.linalg.norm(v, axis=1, keepdims=True)
    if isinstance(p, Box):
        loc = rng.uniform(-0.5, 0.5, (n, 3))
        ax = rng.integers(0, 3, n)
        loc[np.arange(n), ax] = rng.choice([-0.5, 0.5], n)
        return np.asarray(p.center) + (loc * p.size) @ rpy_to_matrix(p.rpy).T
    ang = rng.uniform(0, 2 * np.pi, n)
    z = rng.uniform(-0.5, 0.5, n) * p.height
    rad = np.where(rng.random(n) < 0.7, p.radius, p.radius * np.sqrt(rng.random(n)))
    z = np.where(rad < p.radius, np.sign(z) * 0.5 * p.height, z)
    loc = np.stack([rad * np.cos(ang), rad * np.sin(ang), z], axis=1)
    return np.asarray(p.center) + loc @ rpy_to_matrix(p.rpy).T


@pytest.mark.skipif(not HAVE_RUST, reason="the extension lacks rasterize_scene")
def test_rust_and_numpy_agree(tmp_path):
    rng = np.random.default_rng(11)
    mesh = trimesh.creation.icosphere(subdivisions=2, radius=0.07)
    mesh.export(tmp_path / "ico.stl")
    open_box = trimesh.creation.box(extents=(0.1, 0.05, 0.08))
    open_box.update_faces(np.arange(len(open_box.faces)) != 0)
    open_box.export(tmp_path / "open.stl")
    scene = Scene(
        boxes=[
            Box(rng.uniform(-0.3, 0.3, 3), rng.uniform(0.02, 0.2, 3), rng.uniform(-3, 3, 3))
            for _ in range(4)
        ],
        spheres=[Sphere(rng.uniform(-0.3, 0.3, 3), rng.uniform(0.01, 0.1)) for _ in range(4)],
        cylinders=[
            Cylinder(
                rng.uniform(-0.3, 0.3, 3),
                rng.uniform(0.01, 0.08),
                rng.uniform(0.02, 0.3),
                rng.uniform(-3, 3, 3),
            )
            for _ in range(4)
        ],
        meshes=[
            Mesh(tmp_path / "ico.stl", pose=((0.1, -0.1, 0.05), (0.3, 0.2, 0.1))),
            Mesh(tmp_path / "open.stl", pose=((-0.2, 0.2, 0.0), (0.0, 0.4, 0.0))),
        ],
    )
    assert scene.meshes[0].is_solid and not scene.meshes[1].is_solid
    for res in (0.013, 0.02):
        a = scene.to_grid(res, padding=0.05, backend="rust").occupied
        b = scene.to_grid(res, padding=0.05, backend="numpy").occupied
        np.testing.assert_array_equal(a, b)


# ------------------------------------------------------------------ meshes
@pytest.mark.parametrize("pose_kind", ["xyz_rpy", "matrix"])
def test_box_mesh_equals_the_analytic_box(tmp_path, pose_kind):
    trimesh.creation.box(extents=(1.0, 1.0, 1.0)).export(tmp_path / "cube.stl")
    xyz, rpy, scale = (0.31, -0.12, 0.2), (0.3, -0.5, 1.1), (0.17, 0.09, 0.23)
    pose = (xyz, rpy)
    if pose_kind == "matrix":
        pose = np.eye(4)
        pose[:3, :3], pose[:3, 3] = rpy_to_matrix(rpy), xyz
    mesh = Mesh(path=tmp_path / "cube.stl", pose=pose, scale=scale)
    assert mesh.is_solid
    box = Box(center=xyz, size=scale, rpy=rpy)
    bounds = ((0.0, -0.35, -0.05), (0.6, 0.15, 0.45))
    for be in BACKENDS:
        gm = Scene(meshes=[mesh]).to_grid(0.01, bounds=bounds, backend=be)
        gb = Scene(boxes=[box]).to_grid(0.01, bounds=bounds, backend=be)
        np.testing.assert_array_equal(gm.occupied, gb.occupied)
        assert gm.occupied.sum() > 1000


def test_icosphere_mesh_is_the_sphere_up_to_one_cell(tmp_path):
    r = 0.1
    trimesh.creation.icosphere(subdivisions=3, radius=r).export(tmp_path / "ico.stl")
    centre = (0.03, -0.02, 0.05)
    mesh = Mesh(path=str(tmp_path / "ico.stl"), pose=(centre, (0, 0, 0)))
    sph = Sphere(center=centre, radius=r)
    bounds = ((-0.15, -0.15, -0.15), (0.2, 0.2, 0.2))
    for be in BACKENDS:
        om = Scene(meshes=[mesh]).to_grid(0.01, bounds=bounds, backend=be).occupied
        osph = Scene(spheres=[sph]).to_grid(0.01, bounds=bounds, backend=be).occupied
        assert np.all(osph[om])  # the icosphere is inscribed in the sphere
        grown = ndimage.binary_dilation(om, structure=np.ones((3, 3, 3), bool))
        assert np.all(grown[osph])  # and it misses at most one cell layer
        assert om.sum() > 0.9 * osph.sum()


def test_overlapping_shells_and_mixed_components(tmp_path):
    # two overlapping closed shells in one file: parity over the whole mesh
    # would hollow out their overlap; each component is filled on its own
    a = trimesh.creation.icosphere(subdivisions=2, radius=0.08).apply_translation((-0.04, 0, 0))
    b = trimesh.creation.icosphere(subdivisions=2, radius=0.08).apply_translation((0.04, 0, 0))
    trimesh.util.concatenate([a, b]).export(tmp_path / "two.stl")
    # a closed cube plus an open plate (one triangle pair) in one file
    cube = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    plate = trimesh.Trimesh(
        [[0.1, -0.05, 0], [0.2, -0.05, 0], [0.2, 0.05, 0], [0.1, 0.05, 0]], [[0, 1, 2], [0, 2, 3]]
    )
    trimesh.util.concatenate([cube, plate]).export(tmp_path / "mixed.stl")
    bounds = ((-0.15, -0.15, -0.15), (0.25, 0.15, 0.15))
    two = Mesh(tmp_path / "two.stl")
    mixed = Mesh(tmp_path / "mixed.stl")
    assert two.closed and not mixed.closed and mixed.is_solid
    assert mixed.fill_mask().sum() == 12
    spheres = Scene(spheres=[Sphere((-0.04, 0, 0), 0.08), Sphere((0.04, 0, 0), 0.08)])
    for be in BACKENDS:
        g = Scene(meshes=[two]).to_grid(0.01, bounds, backend=be)
        osph = spheres.to_grid(0.01, bounds, backend=be).occupied
        om = g.occupied
        assert om[15, 15, 15] and g.clearance([[0.0, 0.0, 0.0]])[0] == 0.0
        assert np.all(osph[om])
        assert np.all(ndimage.binary_dilation(om, np.ones((3, 3, 3), bool))[osph])
        gm = Scene(meshes=[mixed]).to_grid(0.01, bounds, backend=be)
        gb = Scene(boxes=[Box((0, 0, 0), (0.1, 0.1, 0.1))]).to_grid(0.01, bounds, backend=be)
        cube_cells = gb.occupied
        assert np.all(gm.occupied[cube_cells])  # the closed cube is filled
        assert gm.occupied.sum() > cube_cells.sum()  # plus the plate's cells
    with pytest.raises(ValueError, match="not a closed"):
        Mesh(tmp_path / "mixed.stl", solid=True)


def test_surface_only_and_solid_flags(tmp_path):
    m = trimesh.creation.box(extents=(0.2, 0.2, 0.2))
    m.export(tmp_path / "closed.stl")
    m.update_faces(np.arange(len(m.faces)) >= 2)  # drop one side
    m.export(tmp_path / "open.stl")
    bounds = ((-0.2, -0.2, -0.2), (0.2, 0.2, 0.2))
    shell = Scene(meshes=[Mesh(tmp_path / "closed.stl", solid=False)]).to_grid(0.02, bounds)
    solid = Scene(meshes=[Mesh(tmp_path / "closed.stl")]).to_grid(0.02, bounds)
    opened = Scene(meshes=[Mesh(tmp_path / "open.stl")]).to_grid(0.02, bounds)
    assert not shell.occupied[10, 10, 10] and solid.occupied[10, 10, 10]
    assert not opened.occupied[10, 10, 10] and opened.occupied.sum() < shell.occupied.sum()
    with pytest.raises(ValueError, match="Mesh.solid is True but .* not a closed"):
        Mesh(tmp_path / "open.stl", solid=True)


# --------------------------------------------------------------- files
def _full_scene(tmp_path) -> Scene:
    trimesh.creation.box(extents=(0.1, 0.1, 0.1)).export(tmp_path / "part.stl")
    return Scene(
        boxes=[
            Box((0.5, 0.0, -0.02), (1.2, 0.8, 0.04), name="top"),
            Box((0.1, 0.2, 0.3), (0.1,) * 3, (0.1, 0.2, 0.3)),
        ],
        spheres=[Sphere((0.5, 0.2, 0.3), 0.05, name="ball")],
        cylinders=[Cylinder((0.6, -0.2, 0.15), 0.03, 0.3, (0.0, 0.5, 0.0))],
        meshes=[
            Mesh(tmp_path / "part.stl", pose=((0.4, 0.0, 0.1), (0.0, 0.0, 1.57)), scale=0.5),
            Mesh(
                tmp_path / "part.stl", pose=np.eye(4), scale=(1.0, 2.0, 0.5), solid=False, name="m"
            ),
        ],
    )


@pytest.mark.parametrize("ext", ["yaml", "yml", "json"])
def test_file_round_trip(tmp_path, ext):
    scene = _full_scene(tmp_path)
    sub = tmp_path / "scenes"
    sub.mkdir()
    path = sub / f"scene.{ext}"
    scene.save(path)
    text = path.read_text()
    assert "../part.stl" in text  # mesh paths are written relative to the file
    assert Scene.load(path) == scene
    if ext == "json":
        assert json.loads(text)["version"] == 1


def test_yaml_reads_exponents_and_resolves_mesh_paths(tmp_path):
    trimesh.creation.box(extents=(1, 1, 1)).export(tmp_path / "p.stl")
    (tmp_path / "s.yaml").write_text(
        "spheres:\n  - {center: [0, 0, 5e-1], radius: 1e-2}\nmeshes:\n  - path: p.stl\n"
    )
    s = Scene.load(tmp_path / "s.yaml")
    assert s.spheres[0] == Sphere((0, 0, 0.5), 0.01)
    assert Path(s.meshes[0].path) == (tmp_path / "p.stl").resolve()


@pytest.mark.parametrize("name", ["lab_bench", "shelf"])
def test_example_scenes(tmp_path, name):
    scene = Scene.load(EXAMPLES / f"{name}.yaml")
    assert len(scene) >= 10
    scene.save(tmp_path / "again.yaml")
    assert Scene.load(tmp_path / "again.yaml") == scene
    lo, hi = scene.bounds()
    assert abs(lo[2] + 0.04) < 1e-9  # bench/table top surface at z = 0
    g = scene.to_grid(0.02)
    assert g.ndim == 3 and g.clearance([[0.0, 0.0, 0.3]])[0] > 0.1  # room for the robot base
    np.testing.assert_array_less(g.bounds[0], lo - 1.0 + 1e-9)
    np.testing.assert_array_less(hi + 1.0 - 1e-9, g.bounds[1])
    np.testing.assert_array_less(g.bounds[1] - g.bounds[0], hi - lo + 2.0 + 0.04 + 1e-9)


def test_lab_bench_layout():
    scene = Scene.load(EXAMPLES / "lab_bench.yaml")
    names = {o.name: o for o in scene.objects()}
    tray = names["tray_floor"]
    assert abs(np.hypot(*tray.center[:2]) - 0.5) < 0.05  # tray ~0.5 m in front of the base
    g = scene.to_grid(0.02)
    # the tray's walls are obstacles; above its floor, under the instrument, is free
    assert g.clearance([[0.355, 0.0, 0.04]])[0] == 0.0
    assert g.clearance([[0.50, 0.0, 0.2]])[0] > 0.1
    assert scene.clearance([[0.7, 0.0, 0.56]])[0] == 0.0  # inside the overhanging arm


# ---------------------------------------------------------------- errors
@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: Box((0, 0, 0), (1, -1, 1)), r"Box\.size\[1\] must be > 0, got -1"),
        (lambda: Box((0, 0), (1, 1, 1)), r"Box\.center must be 3 numbers"),
        (lambda: Box((0, 0, 0), (1, 1, 1), rpy=(0, np.inf, 0)), r"Box\.rpy must be finite"),
        (lambda: Sphere((0, 0, 0), 0.0), r"Sphere\.radius must be finite and > 0, got 0"),
        (lambda: Sphere((0, 0, np.nan), 1.0), r"Sphere\.center must be finite"),
        (lambda: Sphere((0, 0, 0), "big"), r"Sphere\.radius must be a number"),
        (lambda: Cylinder((0, 0, 0), 0.1, -2.0), r"Cylinder\.height must be finite and > 0"),
        (lambda: Cylinder((0, 0, 0), np.nan, 1.0), r"Cylinder\.radius must be finite and > 0"),
        (lambda: Mesh("no/such/file.stl"), r"Mesh\.path: file not found"),
        (lambda: Scene(boxes=[Sphere((0, 0, 0), 1.0)]), r"Scene\.boxes\[0\] must be a Box"),
        (lambda: Scene(spheres=Sphere((0, 0, 0), 1.0)), r"Scene\.spheres must be a list"),
        (lambda: Scene().bounds(), "the scene is empty"),
        (lambda: Scene(spheres=[Sphere((0, 0, 0), 1)]).to_grid(0.0), "resolution must be finite"),
        (
            lambda: Scene(spheres=[Sphere((0, 0, 0), 1)]).to_grid(0.1, bounds=((0, 0, 0), (1, 1))),
            "bounds must be",
        ),
        (
            lambda: Scene(spheres=[Sphere((0, 0, 0), 1)]).to_grid(1e-4),
            "exceeds the limit of .* cells",
        ),
        (
            lambda: Scene.from_dict({"boxes": [{"center": [0, 0, 0], "sise": [1, 1, 1]}]}),
            r"boxes\[0\]: unknown field\(s\) \['sise'\] for Box",
        ),
        (
            lambda: Scene.from_dict({"cylinders": [{"center": [0, 0, 0], "radius": 1}]}),
            r"cylinders\[0\]: missing field\(s\) \['height'\]",
        ),
        (lambda: Scene.from_dict({"version": 2}), "version must be 1"),
        (lambda: Scene.from_dict({"units": "mm"}), "units must be 'm'"),
        (lambda: Scene.from_dict({"obstacles": []}), r"unknown top-level key\(s\) \['obstacles'\]"),
    ],
)
def test_bad_fields_raise_value_errors_naming_them(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_bad_mesh_pose_and_file_errors(tmp_path):
    trimesh.creation.box(extents=(1, 1, 1)).export(tmp_path / "p.stl")
    skew = np.eye(4)
    skew[0, 1] = 0.5
    with pytest.raises(ValueError, match=r"Mesh\.pose: the 3x3 block must be a rotation"):
        Mesh(tmp_path / "p.stl", pose=skew)
    with pytest.raises(ValueError, match=r"Mesh\.pose must be a 4x4 transform or \(xyz, rpy\)"):
        Mesh(tmp_path / "p.stl", pose=np.eye(3))
    with pytest.raises(ValueError, match=r"Mesh\.scale\[2\] must be > 0"):
        Mesh(tmp_path / "p.stl", scale=(1, 1, 0))
    (tmp_path / "junk.stl").write_text("not a mesh")
    with pytest.raises(ValueError, match=r"Mesh\.path: (cannot read|no triangles)"):
        Mesh(tmp_path / "junk.stl")
    bad = tmp_path / "bad.yaml"
    bad.write_text("boxes:\n  - {name: wall, center: [0, 0, 0], size: [1, 1, -0.01]}\n")
    with pytest.raises(
        ValueError, match=r"bad\.yaml: boxes\[0\] \(wall\): Box\.size\[2\] must be > 0"
    ):
        Scene.load(bad)
    (tmp_path / "m.yaml").write_text("meshes:\n  - {path: missing.stl}\n")
    with pytest.raises(ValueError, match=r"m\.yaml: meshes\[0\]: Mesh\.path: file not found"):
        Scene.load(tmp_path / "m.yaml")
    (tmp_path / "broken.yaml").write_text("boxes: [\n")
    with pytest.raises(ValueError, match="not valid YAML"):
        Scene.load(tmp_path / "broken.yaml")
    with pytest.raises(ValueError, match=r"must end in \.yaml, \.yml or \.json"):
        Scene().save(tmp_path / "scene.txt")


# --------------------------------------------------------- misc behaviour
def test_rpy_convention_matches_urdf():
    rng = np.random.default_rng(3)
    for rpy in rng.uniform(-3, 3, (20, 3)):
        rpy[1] = np.clip(rpy[1], -1.5, 1.5)
        want = Rotation.from_euler("xyz", rpy).as_matrix()  # extrinsic x, y, z = URDF rpy
        np.testing.assert_allclose(rpy_to_matrix(rpy), want, atol=1e-12)
        np.testing.assert_allclose(rpy_to_matrix(matrix_to_rpy(want)), want, atol=1e-12)


def test_bounds_and_default_grid_extent():
    s = Scene(
        boxes=[Box((0, 0, 0), (2, 1, 1), rpy=(0, 0, math.pi / 2))],
        cylinders=[Cylinder((3, 0, 0), 0.5, 2.0, rpy=(math.pi / 2, 0, 0))],  # axis along -y
    )
    lo, hi = s.bounds()
    np.testing.assert_allclose(lo, [-0.5, -1.0, -0.5], atol=1e-12)
    np.testing.assert_allclose(hi, [3.5, 1.0, 0.5], atol=1e-12)
    g = s.to_grid(0.25)
    np.testing.assert_allclose(g.bounds[0], lo - 1.0, atol=1e-9)
    np.testing.assert_allclose(g.bounds[1], hi + 1.0, atol=1e-9)
    g = s.to_grid(0.3, bounds=((-1, -1, -1), (4, 1.2, 1)))
    assert g.shape == (17, 8, 7) and g.origin == (-1.0, -1.0, -1.0)


def test_clearance_brackets_the_grid_distance(tmp_path):
    """O_grid contains the scene and lies within one cell diagonal of it, so
    D_grid <= D_scene <= D_grid + s*sqrt(3) (away from the grid's border)."""
    trimesh.creation.icosphere(subdivisions=2, radius=0.05).export(tmp_path / "ico.stl")
    scene = Scene.load(EXAMPLES / "lab_bench.yaml")
    scene = Scene(
        boxes=scene.boxes,
        spheres=scene.spheres,
        cylinders=scene.cylinders,
        meshes=[Mesh(tmp_path / "ico.stl", pose=((0.2, 0.3, 0.2), (0, 0, 0)))],
    )
    s = 0.02
    g = scene.to_grid(s)
    rng = np.random.default_rng(5)
    lo, hi = scene.bounds()
    pts = rng.uniform(lo, hi + [0, 0, 0.3], (3000, 3))
    ds = scene.clearance(pts)
    dg = g.clearance(pts)
    near = ds < 0.5
    assert near.sum() > 2000
    assert np.all(dg <= ds + 1e-12)
    assert np.all(ds[near] <= dg[near] + s * SQ3 + 1e-9)
    # the icosphere mesh distance is that of the inscribed polyhedron
    m = scene.meshes[0]
    q = np.array([[0.2, 0.3, 0.2], [0.2, 0.3, 0.3], [0.35, 0.3, 0.2]])
    np.testing.assert_allclose(m.distance(q), [0.0, 0.05, 0.1], atol=2e-3)


def test_lazy_top_level_names():
    # `ho.Scene` etc. are the scene module's classes once exported from the package
    for name in ("Scene", "Box", "Sphere", "Cylinder", "Mesh"):
        if hasattr(ho, name):
            assert getattr(ho, name) is globals()[name]
