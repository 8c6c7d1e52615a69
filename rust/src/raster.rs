//! Conservative rasterisation of solid primitives and triangle meshes into a
//! 3D occupancy grid: the heavy half of `hevc_otpa.Scene.to_grid`.
//!
//! # Contract
//!
//! The grid follows `DESIGN.md`: cell `(i, j, k)` is the closed box
//! `origin + s·[i, i+1] × [j, j+1] × [k, k+1]`, the first axis is world x and
//! the output slice is C-ordered (`(i·ny + j)·nz + k`). Every function here
//! **sets** a cell iff its closed box, grown by [`EPS`] cell units on every
//! side, touches the (closed, solid) primitive, and never clears a cell. So
//!
//! * every cell the geometry touches is occupied (conservative), and
//! * no cell farther than `EPS · s` from the geometry is (tight).
//!
//! Each cell test is exact in exact arithmetic (see the test functions'
//! comments for the proofs); `EPS = 1e-6` cells absorbs floating-point
//! rounding, which is ~1e-13 cells for coordinates of up to 10^3 cells, so
//! rounding can only make a test answer "touches".
//!
//! Internally everything works in *cell units* `u = (x − origin) / s`, where a
//! cell is `[i, i+1]³`. The work is parallel over x-slabs of the grid (rayon):
//! each primitive is bucketed by the slabs its bounding box spans, and a slab
//! tests only the cells inside each of its primitives' bounding boxes.
//!
//! Closed meshes are filled solid by ray parity along z at the cell centres
//! ([`fill_solid`]), with exact integer orientation predicates and symbolic
//! perturbation, so a ray through a vertex or an edge is counted correctly.
//!
//! This module knows nothing of Python; its pyo3 binding is
//! `rasterize_scene` in `python/mod.rs`.

use rayon::prelude::*;

use crate::error::{invalid, Result};
use crate::grid::MAX_CELLS;

/// Every cell is grown by this much (cell units) on each side before it is
/// tested, so that rounding errors can only add cells, never drop one.
pub const EPS: f64 = 1e-6;

/// Numbers per row of a flat box array: centre (3), size (3, full side
/// lengths), rotation (9, row-major; world = centre + R · local).
pub const BOX_ROW: usize = 15;
/// Numbers per row of a flat sphere array: centre (3), radius.
pub const SPHERE_ROW: usize = 4;
/// Numbers per row of a flat cylinder array: centre (3), axis (3, the
/// cylinder's local z in world, need not be normalised), radius, height.
pub const CYLINDER_ROW: usize = 8;

/// Rotation matrices must be orthonormal to this tolerance (max entry of
/// `RᵀR − I`); they are then re-orthonormalised.
const ROT_TOL: f64 = 1e-6;

/// Mesh xy coordinates are quantised to multiples of `1 / QUANT` cells for the
/// exact parity predicates of [`fill_solid`] (an error of ≤ 2.4e-7 cells per
/// coordinate, well inside [`EPS`]).
const QUANT: f64 = (1u64 << 21) as f64;
/// Largest |xy| (cell units) of a vertex of a mesh to be filled, so that the
/// quantised integers and their orientation products fit in `i64` / `i128`.
const MAX_FILL_COORD: f64 = (1u64 << 30) as f64;

// ------------------------------------------------------------------- grid

/// The geometry of the output grid (world metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridSpec {
    /// Cells per axis `(nx, ny, nz)`.
    pub shape: [usize; 3],
    /// World coordinate of the corner of cell `(0, 0, 0)`.
    pub origin: [f64; 3],
    /// Cell side, metres.
    pub resolution: f64,
}

impl GridSpec {
    /// Validates the shape (non-empty, at most `MAX_CELLS` cells), origin
    /// (finite) and resolution (finite, > 0).
    pub fn new(shape: [usize; 3], origin: [f64; 3], resolution: f64) -> Result<Self> {
        if shape.contains(&0) {
            return Err(invalid(format!(
                "grid shape must be positive, got {shape:?}"
            )));
        }
        let n = shape
            .iter()
            .try_fold(1usize, |a, &b| a.checked_mul(b))
            .filter(|&n| n <= MAX_CELLS);
        if n.is_none() {
            return Err(invalid(format!(
                "grid of shape {shape:?} exceeds the limit of {MAX_CELLS} cells; use a coarser resolution"
            )));
        }
        if origin.iter().any(|o| !o.is_finite()) {
            return Err(invalid(format!("origin must be finite, got {origin:?}")));
        }
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(invalid(format!(
                "resolution must be finite and > 0, got {resolution}"
            )));
        }
        Ok(Self {
            shape,
            origin,
            resolution,
        })
    }

    /// Number of cells, `nx · ny · nz`.
    pub fn num_cells(&self) -> usize {
        self.shape.iter().product()
    }

    /// World point → cell units.
    fn cell_units(&self, x: &[f64; 3]) -> [f64; 3] {
        std::array::from_fn(|d| (x[d] - self.origin[d]) / self.resolution)
    }

    fn check_out(&self, out: &[bool]) -> Result<()> {
        if out.len() != self.num_cells() {
            return Err(invalid(format!(
                "output has {} cells, the grid {:?} has {}",
                out.len(),
                self.shape,
                self.num_cells()
            )));
        }
        Ok(())
    }
}

// ------------------------------------------------------------- primitives

/// A solid oriented box (world metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrientedBox {
    /// Centre.
    pub center: [f64; 3],
    /// Full side lengths along the box's local axes.
    pub size: [f64; 3],
    /// Rotation, `rotation[r][c]`; column `c` is local axis `c` in world, and
    /// a local point `l` is at `center + rotation · l`.
    pub rotation: [[f64; 3]; 3],
}

/// A solid sphere (world metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ball {
    /// Centre.
    pub center: [f64; 3],
    /// Radius.
    pub radius: f64,
}

/// A solid finite circular cylinder (world metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cylinder {
    /// Centre (the midpoint of the axis segment).
    pub center: [f64; 3],
    /// Axis direction (normalised on use).
    pub axis: [f64; 3],
    /// Radius.
    pub radius: f64,
    /// Full length along the axis.
    pub height: f64,
}

/// A triangle mesh (world metres). `solid`: also fill its interior (the mesh
/// must then be closed: every edge used by an even number of faces).
#[derive(Clone, Debug, PartialEq)]
pub struct TriMesh {
    /// Vertex positions.
    pub vertices: Vec<[f64; 3]>,
    /// Triangles as vertex indices.
    pub faces: Vec<[u32; 3]>,
    /// Fill the enclosed volume.
    pub solid: bool,
}

/// Everything to rasterise.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SceneSpec {
    /// Oriented boxes.
    pub boxes: Vec<OrientedBox>,
    /// Spheres.
    pub spheres: Vec<Ball>,
    /// Cylinders.
    pub cylinders: Vec<Cylinder>,
    /// Triangle meshes.
    pub meshes: Vec<TriMesh>,
}

fn finite3(name: &str, v: &[f64; 3]) -> Result<()> {
    if v.iter().any(|x| !x.is_finite()) {
        return Err(invalid(format!("{name} must be finite, got {v:?}")));
    }
    Ok(())
}

fn positive(name: &str, v: f64) -> Result<()> {
    if !(v.is_finite() && v > 0.0) {
        return Err(invalid(format!("{name} must be finite and > 0, got {v}")));
    }
    Ok(())
}

fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn sub(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn scale(a: &[f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

fn normalized(a: &[f64; 3]) -> [f64; 3] {
    scale(a, 1.0 / dot(a, a).sqrt())
}

/// Columns of `r` after Gram–Schmidt (the validated rotation, made exactly
/// orthonormal up to rounding).
fn orthonormal_columns(r: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let c0 = normalized(&[r[0][0], r[1][0], r[2][0]]);
    let c1 = [r[0][1], r[1][1], r[2][1]];
    let c1 = normalized(&sub(&c1, &scale(&c0, dot(&c0, &c1))));
    let c2 = cross(&c0, &c1);
    [c0, c1, c2]
}

impl OrientedBox {
    /// Checks finiteness, positive sizes and a proper rotation.
    pub fn validate(&self, name: &str) -> Result<()> {
        finite3(&format!("{name}.center"), &self.center)?;
        for d in 0..3 {
            positive(&format!("{name}.size[{d}]"), self.size[d])?;
        }
        let r = &self.rotation;
        if r.iter().flatten().any(|x| !x.is_finite()) {
            return Err(invalid(format!(
                "{name}.rotation must be finite, got {r:?}"
            )));
        }
        let mut err = 0.0f64;
        for a in 0..3 {
            for b in 0..3 {
                let g: f64 = (0..3).map(|k| r[k][a] * r[k][b]).sum();
                err = err.max((g - if a == b { 1.0 } else { 0.0 }).abs());
            }
        }
        let c = orthonormal_columns(r);
        let det = dot(&cross(&c[0], &c[1]), &[r[0][2], r[1][2], r[2][2]]);
        if err > ROT_TOL || det <= 0.0 {
            return Err(invalid(format!(
                "{name}.rotation must be a proper rotation matrix (orthonormal, det +1), got {r:?}"
            )));
        }
        Ok(())
    }

    /// Parses rows of [`BOX_ROW`] numbers (see there) and validates each box.
    pub fn from_rows(rows: &[f64]) -> Result<Vec<Self>> {
        rows_of(rows, BOX_ROW, "boxes")?
            .enumerate()
            .map(|(n, r)| {
                let b = Self {
                    center: [r[0], r[1], r[2]],
                    size: [r[3], r[4], r[5]],
                    rotation: [
                        [r[6], r[7], r[8]],
                        [r[9], r[10], r[11]],
                        [r[12], r[13], r[14]],
                    ],
                };
                b.validate(&format!("boxes[{n}]"))?;
                Ok(b)
            })
            .collect()
    }
}

impl Ball {
    /// Checks a finite centre and a positive radius.
    pub fn validate(&self, name: &str) -> Result<()> {
        finite3(&format!("{name}.center"), &self.center)?;
        positive(&format!("{name}.radius"), self.radius)
    }

    /// Parses rows of [`SPHERE_ROW`] numbers and validates each sphere.
    pub fn from_rows(rows: &[f64]) -> Result<Vec<Self>> {
        rows_of(rows, SPHERE_ROW, "spheres")?
            .enumerate()
            .map(|(n, r)| {
                let b = Self {
                    center: [r[0], r[1], r[2]],
                    radius: r[3],
                };
                b.validate(&format!("spheres[{n}]"))?;
                Ok(b)
            })
            .collect()
    }
}

impl Cylinder {
    /// Checks a finite centre, a finite non-zero axis, positive radius and height.
    pub fn validate(&self, name: &str) -> Result<()> {
        finite3(&format!("{name}.center"), &self.center)?;
        finite3(&format!("{name}.axis"), &self.axis)?;
        let n2 = dot(&self.axis, &self.axis);
        if !(n2.is_finite() && n2 > 1e-24) {
            return Err(invalid(format!(
                "{name}.axis must be a non-zero vector, got {:?}",
                self.axis
            )));
        }
        positive(&format!("{name}.radius"), self.radius)?;
        positive(&format!("{name}.height"), self.height)
    }

    /// Parses rows of [`CYLINDER_ROW`] numbers and validates each cylinder.
    pub fn from_rows(rows: &[f64]) -> Result<Vec<Self>> {
        rows_of(rows, CYLINDER_ROW, "cylinders")?
            .enumerate()
            .map(|(n, r)| {
                let c = Self {
                    center: [r[0], r[1], r[2]],
                    axis: [r[3], r[4], r[5]],
                    radius: r[6],
                    height: r[7],
                };
                c.validate(&format!("cylinders[{n}]"))?;
                Ok(c)
            })
            .collect()
    }
}

impl TriMesh {
    /// Builds a mesh from flat `(V·3)` vertex coordinates and `(F·3)` vertex
    /// indices, checking finiteness and index bounds.
    pub fn from_flat(vertices: &[f64], faces: &[i64], solid: bool, name: &str) -> Result<Self> {
        if vertices.len() % 3 != 0 || faces.len() % 3 != 0 {
            return Err(invalid(format!(
                "{name}: vertices and faces must have 3 columns, got {} and {} numbers",
                vertices.len(),
                faces.len()
            )));
        }
        let nv = vertices.len() / 3;
        if nv > u32::MAX as usize {
            return Err(invalid(format!("{name}: too many vertices ({nv})")));
        }
        if let Some(x) = vertices.iter().find(|x| !x.is_finite()) {
            return Err(invalid(format!(
                "{name}: vertices must be finite, found {x}"
            )));
        }
        if let Some(f) = faces.iter().find(|&&f| f < 0 || f as usize >= nv) {
            return Err(invalid(format!(
                "{name}: face index {f} out of range for {nv} vertices"
            )));
        }
        Ok(Self {
            vertices: vertices.chunks(3).map(|v| [v[0], v[1], v[2]]).collect(),
            faces: faces
                .chunks(3)
                .map(|f| [f[0] as u32, f[1] as u32, f[2] as u32])
                .collect(),
            solid,
        })
    }
}

/// Checks finite vertices and in-range face indices.
fn validate_mesh(vertices: &[[f64; 3]], faces: &[[u32; 3]], name: &str) -> Result<()> {
    let nv = vertices.len();
    if let Some(v) = vertices.iter().find(|v| v.iter().any(|x| !x.is_finite())) {
        return Err(invalid(format!(
            "{name}: vertices must be finite, found {v:?}"
        )));
    }
    if let Some(f) = faces.iter().flatten().find(|&&f| f as usize >= nv) {
        return Err(invalid(format!(
            "{name}: face index {f} out of range for {nv} vertices"
        )));
    }
    Ok(())
}

fn rows_of<'a>(
    rows: &'a [f64],
    width: usize,
    name: &str,
) -> Result<std::slice::ChunksExact<'a, f64>> {
    if rows.len() % width != 0 {
        return Err(invalid(format!(
            "{name} must have {width} numbers per row, got {} numbers",
            rows.len()
        )));
    }
    Ok(rows.chunks_exact(width))
}

impl SceneSpec {
    /// Builds a scene from flat row arrays ([`BOX_ROW`], [`SPHERE_ROW`],
    /// [`CYLINDER_ROW`] numbers per row) and `(vertices, faces, solid)` meshes.
    pub fn from_rows(
        boxes: &[f64],
        spheres: &[f64],
        cylinders: &[f64],
        meshes: &[(Vec<f64>, Vec<i64>, bool)],
    ) -> Result<Self> {
        Ok(Self {
            boxes: OrientedBox::from_rows(boxes)?,
            spheres: Ball::from_rows(spheres)?,
            cylinders: Cylinder::from_rows(cylinders)?,
            meshes: meshes
                .iter()
                .enumerate()
                .map(|(n, (v, f, s))| TriMesh::from_flat(v, f, *s, &format!("meshes[{n}]")))
                .collect::<Result<_>>()?,
        })
    }
}

// ------------------------------------------------------------ the driver

/// A primitive in cell units: its bounding box and a per-cell test.
trait Shape: Sync {
    /// The test, built once per (slab, shape) visit.
    type Test: CellTest;
    /// Axis-aligned bounds `(lo, hi)`, cell units.
    fn bounds(&self) -> ([f64; 3], [f64; 3]);
    /// Prepares the per-cell test.
    fn prepare(&self) -> Self::Test;
}

trait CellTest {
    /// Whether the closed cell `[lo, lo + 1]³`, grown by [`EPS`], touches the shape.
    fn touches(&self, lo: &[f64; 3]) -> bool;
}

/// Inclusive index ranges `[i0, i1, j0, j1, k0, k1]` of the cells whose grown
/// boxes meet the bounds, clamped to the grid; `None` when empty.
fn cell_range(bounds: ([f64; 3], [f64; 3]), shape: [usize; 3]) -> Option<[usize; 6]> {
    let (lo, hi) = bounds;
    let mut r = [0usize; 6];
    for d in 0..3 {
        // cell i meets [lo, hi] iff i - EPS <= hi and i + 1 + EPS >= lo
        let a = (lo[d] - 1.0 - EPS).ceil().max(0.0);
        let b = (hi[d] + EPS).floor().min(shape[d] as f64 - 1.0);
        if a.partial_cmp(&b)
            .is_none_or(|o| o == std::cmp::Ordering::Greater)
        {
            return None; // empty, or NaN
        }
        r[2 * d] = a as usize;
        r[2 * d + 1] = b as usize;
    }
    Some(r)
}

/// For each x-slab, the indices of the items whose range `[r[0], r[1]]`
/// covers it (CSR: `starts` has `nx + 1` entries).
fn buckets(ranges: &[Option<[usize; 6]>], nx: usize) -> (Vec<usize>, Vec<u32>) {
    let mut starts = vec![0usize; nx + 1];
    for r in ranges.iter().flatten() {
        for i in r[0]..=r[1] {
            starts[i + 1] += 1;
        }
    }
    for i in 0..nx {
        starts[i + 1] += starts[i];
    }
    let mut fill = starts.clone();
    let mut items = vec![0u32; starts[nx]];
    for (n, r) in ranges.iter().enumerate() {
        if let Some(r) = r {
            for i in r[0]..=r[1] {
                items[fill[i]] = n as u32;
                fill[i] += 1;
            }
        }
    }
    (starts, items)
}

/// Sets every cell of `out` (C order, `shape`) that one of `shapes` touches.
fn rasterize_shapes<S: Shape>(shape: [usize; 3], shapes: &[S], out: &mut [bool]) {
    let [nx, ny, nz] = shape;
    if shapes.is_empty() {
        return;
    }
    let ranges: Vec<Option<[usize; 6]>> = shapes
        .par_iter()
        .with_min_len(1024)
        .map(|s| cell_range(s.bounds(), shape))
        .collect();
    let (starts, items) = buckets(&ranges, nx);
    out.par_chunks_mut(ny * nz)
        .enumerate()
        .for_each(|(i, slab)| {
            for &n in &items[starts[i]..starts[i + 1]] {
                let n = n as usize;
                let r = ranges[n].expect("bucketed items have a range");
                let test = shapes[n].prepare();
                for j in r[2]..=r[3] {
                    let row = &mut slab[j * nz..(j + 1) * nz];
                    for k in r[4]..=r[5] {
                        if !row[k] && test.touches(&[i as f64, j as f64, k as f64]) {
                            row[k] = true;
                        }
                    }
                }
            }
        });
}

// ------------------------------------------------------------------ boxes

/// Oriented box vs cell by the separating axis theorem. Two convex polytopes
/// are disjoint iff their projections onto some axis are disjoint, and for
/// two boxes it suffices to try the 3 + 3 face normals and the 9 cross
/// products of an edge of each (Gottschalk et al. 1996). A cross product
/// that vanishes (parallel edges) gives the zero axis, on which nothing
/// separates — testing fewer axes can only answer "touches", so the test is
/// conservative in any case and exact when all axes are tried. Any computed
/// axis `L` is a valid candidate, and both projection radii are computed
/// for that same `L`, so rounding in `L` itself cannot make the test unsafe.
#[derive(Clone, Copy)]
struct BoxTest {
    /// Centre minus the offset `(0.5, 0.5, 0.5)` of a cell centre from its corner.
    c: [f64; 3],
    axes: [[f64; 3]; 15],
    /// Sum of both projection radii on each axis (box + grown cell).
    rad: [f64; 15],
    lo: [f64; 3],
    hi: [f64; 3],
}

impl BoxTest {
    fn new(g: &GridSpec, b: &OrientedBox) -> Self {
        let s = g.resolution;
        let u = orthonormal_columns(&b.rotation);
        let h = [
            0.5 * b.size[0] / s,
            0.5 * b.size[1] / s,
            0.5 * b.size[2] / s,
        ];
        let c = g.cell_units(&b.center);
        let e = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let mut axes = [[0.0; 3]; 15];
        axes[..3].copy_from_slice(&e);
        axes[3..6].copy_from_slice(&u);
        for i in 0..3 {
            for j in 0..3 {
                axes[6 + 3 * i + j] = cross(&e[i], &u[j]);
            }
        }
        let hb = 0.5 + EPS;
        let rad = std::array::from_fn(|a| {
            let l = &axes[a];
            let ra: f64 = (0..3).map(|j| h[j] * dot(l, &u[j]).abs()).sum();
            ra + hb * (l[0].abs() + l[1].abs() + l[2].abs())
        });
        let ext: [f64; 3] = std::array::from_fn(|d| (0..3).map(|j| h[j] * u[j][d].abs()).sum());
        Self {
            c: std::array::from_fn(|d| c[d] - 0.5),
            axes,
            rad,
            lo: std::array::from_fn(|d| c[d] - ext[d]),
            hi: std::array::from_fn(|d| c[d] + ext[d]),
        }
    }
}

impl Shape for BoxTest {
    type Test = Self;
    fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        (self.lo, self.hi)
    }
    fn prepare(&self) -> Self {
        *self
    }
}

impl CellTest for BoxTest {
    fn touches(&self, lo: &[f64; 3]) -> bool {
        let t = sub(&self.c, lo); // box centre − cell centre
        (0..15).all(|a| dot(&self.axes[a], &t).abs() <= self.rad[a])
    }
}

/// Sets every cell that one of `boxes` touches (see the module contract).
pub fn rasterize_boxes(grid: &GridSpec, boxes: &[OrientedBox], out: &mut [bool]) -> Result<()> {
    grid.check_out(out)?;
    for (n, b) in boxes.iter().enumerate() {
        b.validate(&format!("boxes[{n}]"))?;
    }
    let tests: Vec<BoxTest> = boxes.iter().map(|b| BoxTest::new(grid, b)).collect();
    rasterize_shapes(grid.shape, &tests, out);
    Ok(())
}

// ---------------------------------------------------------------- spheres

/// Sphere vs cell: they touch iff the distance from the centre to the
/// (grown) cell is at most the radius — the clamped-coordinate distance to a
/// box is exact.
#[derive(Clone, Copy)]
struct BallTest {
    c: [f64; 3],
    r: f64,
}

impl Shape for BallTest {
    type Test = Self;
    fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        (
            std::array::from_fn(|d| self.c[d] - self.r),
            std::array::from_fn(|d| self.c[d] + self.r),
        )
    }
    fn prepare(&self) -> Self {
        *self
    }
}

impl CellTest for BallTest {
    fn touches(&self, lo: &[f64; 3]) -> bool {
        let mut d2 = 0.0;
        for d in 0..3 {
            let below = (lo[d] - EPS) - self.c[d];
            let above = self.c[d] - (lo[d] + 1.0 + EPS);
            let g = below.max(above).max(0.0);
            d2 += g * g;
        }
        d2 <= self.r * self.r
    }
}

/// Sets every cell that one of `spheres` touches (see the module contract).
pub fn rasterize_spheres(grid: &GridSpec, spheres: &[Ball], out: &mut [bool]) -> Result<()> {
    grid.check_out(out)?;
    for (n, b) in spheres.iter().enumerate() {
        b.validate(&format!("spheres[{n}]"))?;
    }
    let tests: Vec<BallTest> = spheres
        .iter()
        .map(|b| BallTest {
            c: grid.cell_units(&b.center),
            r: b.radius / grid.resolution,
        })
        .collect();
    rasterize_shapes(grid.shape, &tests, out);
    Ok(())
}

// -------------------------------------------------------------- cylinders

/// The 12 edges of a box as pairs of corner indices (bit d of an index picks
/// the low or high side on axis d).
const BOX_EDGES: [(usize, usize); 12] = [
    (0, 1),
    (2, 3),
    (4, 5),
    (6, 7),
    (0, 2),
    (1, 3),
    (4, 6),
    (5, 7),
    (0, 4),
    (1, 5),
    (2, 6),
    (3, 7),
];

/// Cylinder vs cell, exact. Let `a` be the unit axis, `c` the centre, `h`
/// the half-height, `r` the radius, `P` the projection onto the plane ⊥ `a`
/// and `Slab = {x : |a·(x − c)| ≤ h}`. The cylinder is
/// `{x ∈ Slab : ‖P(x − c)‖ ≤ r}`, so it meets the cell box `B` iff some
/// `x ∈ B ∩ Slab` has `‖P(x − c)‖ ≤ r`, i.e. iff the 2D distance from `P c`
/// to the convex polygon `P(B ∩ Slab)` is at most `r`. `B ∩ Slab` is a convex
/// polytope whose vertices are points where three independent constraints
/// are active: three box faces (a box corner inside the slab) or two box
/// faces and one slab plane (a box edge crossing a slab plane; two parallel
/// slab planes are never independent). So `P(B ∩ Slab)` is the convex hull of
/// the projections of those ≤ 8 + 24 points, and the test is a 2D hull plus a
/// point–polygon distance: exact up to rounding (covered by [`EPS`]), with no
/// iteration and no bounding-volume approximation.
#[derive(Clone, Copy)]
struct CylTest {
    c: [f64; 3],
    a: [f64; 3],
    e1: [f64; 3],
    e2: [f64; 3],
    r: f64,
    h: f64,
    ext: [f64; 3],
}

impl CylTest {
    fn new(g: &GridSpec, cy: &Cylinder) -> Self {
        let a = normalized(&cy.axis);
        // any unit vector not parallel to a, then an orthonormal frame
        let t = if a[0].abs() < 0.6 {
            [1.0, 0.0, 0.0]
        } else {
            [0.0, 1.0, 0.0]
        };
        let e1 = normalized(&cross(&a, &t));
        let e2 = cross(&a, &e1);
        let r = cy.radius / g.resolution;
        let h = 0.5 * cy.height / g.resolution;
        Self {
            c: g.cell_units(&cy.center),
            a,
            e1,
            e2,
            r,
            h,
            ext: std::array::from_fn(|d| a[d].abs() * h + r * (1.0 - a[d] * a[d]).max(0.0).sqrt()),
        }
    }
}

impl Shape for CylTest {
    type Test = Self;
    fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        (
            std::array::from_fn(|d| self.c[d] - self.ext[d]),
            std::array::from_fn(|d| self.c[d] + self.ext[d]),
        )
    }
    fn prepare(&self) -> Self {
        *self
    }
}

/// Squared distance from the origin to the segment `p`–`q` (2D).
fn seg_dist2(p: [f64; 2], q: [f64; 2]) -> f64 {
    let d = [q[0] - p[0], q[1] - p[1]];
    let l2 = d[0] * d[0] + d[1] * d[1];
    let t = if l2 > 0.0 {
        (-(p[0] * d[0] + p[1] * d[1]) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = [p[0] + t * d[0], p[1] + t * d[1]];
    x[0] * x[0] + x[1] * x[1]
}

fn cross2(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Squared distance from the origin to the convex hull of `pts` (2D;
/// reorders `pts`). Monotone chain; collinear points are dropped.
fn hull_dist2(pts: &mut [[f64; 2]]) -> f64 {
    pts.sort_unstable_by(|p, q| p[0].total_cmp(&q[0]).then(p[1].total_cmp(&q[1])));
    let n = pts.len();
    if n == 1 {
        return pts[0][0] * pts[0][0] + pts[0][1] * pts[0][1];
    }
    let mut hull = [[0.0f64; 2]; 66];
    let mut k = 0usize;
    for i in 0..n {
        while k >= 2 && cross2(hull[k - 2], hull[k - 1], pts[i]) <= 0.0 {
            k -= 1;
        }
        hull[k] = pts[i];
        k += 1;
    }
    let lower = k + 1;
    for i in (0..n - 1).rev() {
        while k >= lower && cross2(hull[k - 2], hull[k - 1], pts[i]) <= 0.0 {
            k -= 1;
        }
        hull[k] = pts[i];
        k += 1;
    }
    // hull[0..k] is counter-clockwise with hull[k-1] == hull[0]
    let hull = &hull[..k];
    let mut inside = k >= 4; // at least a triangle
    let mut best = f64::INFINITY;
    for w in hull.windows(2) {
        if cross2(w[0], w[1], [0.0, 0.0]) < 0.0 {
            inside = false;
        }
        best = best.min(seg_dist2(w[0], w[1]));
    }
    if inside {
        0.0
    } else {
        best
    }
}

impl CellTest for CylTest {
    fn touches(&self, lo: &[f64; 3]) -> bool {
        // Quick answers from the cell centre m: the grown cell lies within
        // sqrt(3)·(0.5 + EPS) of m.
        let m = [lo[0] + 0.5, lo[1] + 0.5, lo[2] + 0.5];
        let w = sub(&m, &self.c);
        let (z, x, y) = (dot(&self.a, &w), dot(&self.e1, &w), dot(&self.e2, &w));
        let dr = ((x * x + y * y).sqrt() - self.r).max(0.0);
        let dz = (z.abs() - self.h).max(0.0);
        let d2 = dr * dr + dz * dz;
        if d2 == 0.0 {
            return true; // the centre is inside
        }
        let half_diag = 3f64.sqrt() * (0.5 + EPS) + 1e-9;
        if d2 > half_diag * half_diag {
            return false;
        }
        // Exact test on the vertices of B ∩ Slab (see the type's docs).
        let mut s = [0.0; 8];
        let mut p = [[0.0; 2]; 8];
        for (v, (sv, pv)) in s.iter_mut().zip(p.iter_mut()).enumerate() {
            let corner: [f64; 3] = std::array::from_fn(|d| {
                if v >> d & 1 == 1 {
                    lo[d] + 1.0 + EPS
                } else {
                    lo[d] - EPS
                }
            });
            let q = sub(&corner, &self.c);
            *sv = dot(&self.a, &q);
            *pv = [dot(&self.e1, &q), dot(&self.e2, &q)];
        }
        let mut pts = [[0.0; 2]; 32];
        let mut n = 0;
        for v in 0..8 {
            if s[v].abs() <= self.h {
                pts[n] = p[v];
                n += 1;
            }
        }
        for &(u, v) in &BOX_EDGES {
            for t in [-self.h, self.h] {
                if (s[u] - t) * (s[v] - t) < 0.0 {
                    let l = (t - s[u]) / (s[v] - s[u]);
                    pts[n] = [
                        p[u][0] + l * (p[v][0] - p[u][0]),
                        p[u][1] + l * (p[v][1] - p[u][1]),
                    ];
                    n += 1;
                }
            }
        }
        n > 0 && hull_dist2(&mut pts[..n]) <= self.r * self.r
    }
}

/// Sets every cell that one of `cylinders` touches (see the module contract).
pub fn rasterize_cylinders(
    grid: &GridSpec,
    cylinders: &[Cylinder],
    out: &mut [bool],
) -> Result<()> {
    grid.check_out(out)?;
    for (n, c) in cylinders.iter().enumerate() {
        c.validate(&format!("cylinders[{n}]"))?;
    }
    let tests: Vec<CylTest> = cylinders.iter().map(|c| CylTest::new(grid, c)).collect();
    rasterize_shapes(grid.shape, &tests, out);
    Ok(())
}

// -------------------------------------------------------------- triangles

/// A triangle in cell units.
#[derive(Clone, Copy)]
struct Tri([[f64; 3]; 3]);

/// Triangle vs cell by the separating axis theorem (Akenine-Möller 2001):
/// the 3 cell face normals (the bounding-box overlap), the triangle normal
/// and the 9 cross products of a cell edge with a triangle edge. Degenerate
/// (zero) axes separate nothing, so the test stays conservative for
/// degenerate triangles; projections on each computed axis are exact
/// supports for that axis, as for boxes.
struct TriTest {
    lo: [f64; 3],
    hi: [f64; 3],
    axes: [[f64; 3]; 10],
    pmin: [f64; 10],
    pmax: [f64; 10],
    rb: [f64; 10],
}

impl Shape for Tri {
    type Test = TriTest;
    fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        let v = &self.0;
        (
            std::array::from_fn(|d| v[0][d].min(v[1][d]).min(v[2][d])),
            std::array::from_fn(|d| v[0][d].max(v[1][d]).max(v[2][d])),
        )
    }
    fn prepare(&self) -> TriTest {
        let v = &self.0;
        let f = [sub(&v[1], &v[0]), sub(&v[2], &v[1]), sub(&v[0], &v[2])];
        let e = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let mut axes = [[0.0; 3]; 10];
        axes[0] = cross(&f[0], &f[1]);
        for i in 0..3 {
            for j in 0..3 {
                axes[1 + 3 * i + j] = cross(&e[i], &f[j]);
            }
        }
        let mut pmin = [0.0; 10];
        let mut pmax = [0.0; 10];
        let mut rb = [0.0; 10];
        for a in 0..10 {
            let l = &axes[a];
            let p = [dot(l, &v[0]), dot(l, &v[1]), dot(l, &v[2])];
            pmin[a] = p[0].min(p[1]).min(p[2]);
            pmax[a] = p[0].max(p[1]).max(p[2]);
            rb[a] = (0.5 + EPS) * (l[0].abs() + l[1].abs() + l[2].abs());
        }
        let (lo, hi) = self.bounds();
        TriTest {
            lo,
            hi,
            axes,
            pmin,
            pmax,
            rb,
        }
    }
}

impl CellTest for TriTest {
    fn touches(&self, lo: &[f64; 3]) -> bool {
        for d in 0..3 {
            if self.lo[d] > lo[d] + 1.0 + EPS || self.hi[d] < lo[d] - EPS {
                return false;
            }
        }
        let m = [lo[0] + 0.5, lo[1] + 0.5, lo[2] + 0.5];
        (0..10).all(|a| {
            let c = dot(&self.axes[a], &m);
            self.pmin[a] <= c + self.rb[a] && self.pmax[a] >= c - self.rb[a]
        })
    }
}

fn cell_tris(grid: &GridSpec, vertices: &[[f64; 3]], faces: &[[u32; 3]]) -> Vec<Tri> {
    let u: Vec<[f64; 3]> = vertices.iter().map(|v| grid.cell_units(v)).collect();
    faces
        .iter()
        .map(|f| Tri([u[f[0] as usize], u[f[1] as usize], u[f[2] as usize]]))
        .collect()
}

/// Sets every cell that one of the triangles touches (surface only; see
/// [`fill_solid`] for the interior).
pub fn rasterize_triangles(
    grid: &GridSpec,
    vertices: &[[f64; 3]],
    faces: &[[u32; 3]],
    out: &mut [bool],
) -> Result<()> {
    grid.check_out(out)?;
    validate_mesh(vertices, faces, "mesh")?;
    rasterize_shapes(grid.shape, &cell_tris(grid, vertices, faces), out);
    Ok(())
}

// ------------------------------------------------------------ solid fill

/// Orientation of `(p, a, b)` in exact integer arithmetic, with the
/// simulation-of-simplicity tie-break: `p` is perturbed to `p + (ε, ε²)`, so
/// the result is never zero for `a ≠ b`. Returns `(sign, value)`.
fn orient_sos(p: [i64; 2], a: [i64; 2], b: [i64; 2]) -> (i8, i128) {
    let (ax, ay) = ((a[0] - p[0]) as i128, (a[1] - p[1]) as i128);
    let (bx, by) = ((b[0] - p[0]) as i128, (b[1] - p[1]) as i128);
    let e = ax * by - ay * bx;
    if e != 0 {
        return (e.signum() as i8, e);
    }
    // cross(a − p − δ, b − p − δ) = e + cross(b − a, δ) = e + d.x ε² − d.y ε
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let s = if dy != 0 { -dy.signum() } else { dx.signum() };
    (s as i8, 0)
}

/// Sets every cell whose centre lies inside the closed mesh (crossings of
/// the ray along +z from each cell centre: nonzero winding for consistently
/// oriented components, parity otherwise; each connected component on its
/// own, see `fill_checked`). Together with [`rasterize_triangles`] for
/// the surface this gives every cell the solid touches: a cell that meets the
/// solid but not its surface lies wholly inside, centre included.
///
/// Exactness: x and y are quantised to `1/QUANT` cells (≤ 2.4e-7 cells per
/// coordinate, shared vertices stay shared, so the quantised surface is
/// still closed), and the point-in-projected-triangle predicates are exact
/// integer orientations with a consistent symbolic perturbation, so the
/// signed and unsigned crossing counts of each vertical line are those of a
/// generic line, even through vertices and edges. The inside/outside
/// answer is thus exact for the quantised solid, which differs from the
/// real one only within ~4e-7 cells of the surface — where the surface pass
/// has occupied the cells anyway. Crossing heights use exact barycentrics.
pub fn fill_solid(
    grid: &GridSpec,
    vertices: &[[f64; 3]],
    faces: &[[u32; 3]],
    out: &mut [bool],
) -> Result<()> {
    grid.check_out(out)?;
    validate_mesh(vertices, faces, "mesh")?;
    fill_checked(grid, vertices, faces, out, "mesh")
}

/// Connected components of the faces (through shared vertices), each with
/// whether it is consistently oriented: every edge is used as often in one
/// direction as in the other, so the surface is an integer cycle and its
/// winding number is well defined. Fails unless the mesh is closed: every
/// edge used by an even number of faces (a closed surface mod 2, which is
/// what ray parity needs; every watertight mesh qualifies).
fn components(nv: usize, faces: &[[u32; 3]], name: &str) -> Result<Vec<(Vec<u32>, bool)>> {
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }
    let mut parent: Vec<u32> = (0..nv as u32).collect();
    for f in faces {
        let a = find(&mut parent, f[0]);
        for &v in &f[1..] {
            let b = find(&mut parent, v);
            if a != b {
                parent[b as usize] = a;
            }
        }
    }
    let mut comp_of = vec![u32::MAX; nv];
    let mut comps: Vec<(Vec<u32>, bool)> = Vec::new();
    for (n, f) in faces.iter().enumerate() {
        let r = find(&mut parent, f[0]) as usize;
        if comp_of[r] == u32::MAX {
            comp_of[r] = comps.len() as u32;
            comps.push((Vec::new(), true));
        }
        comps[comp_of[r] as usize].0.push(n as u32);
    }
    let mut edges: Vec<(u32, u32, i32)> = faces
        .iter()
        .flat_map(|f| [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])])
        .filter(|(a, b)| a != b)
        .map(|(a, b)| if a < b { (a, b, 1) } else { (b, a, -1) })
        .collect();
    edges.par_sort_unstable();
    for run in edges.chunk_by(|x, y| (x.0, x.1) == (y.0, y.1)) {
        if run.len() % 2 == 1 {
            return Err(invalid(format!(
                "{name} is not closed: edge {:?} is used by {} face(s); \
                 only closed (watertight) meshes can be filled solid",
                (run[0].0, run[0].1),
                run.len()
            )));
        }
        if run.iter().map(|e| e.2).sum::<i32>() != 0 {
            let r = find(&mut parent, run[0].0) as usize;
            comps[comp_of[r] as usize].1 = false;
        }
    }
    Ok(comps)
}

/// [`fill_solid`] on a validated mesh (closed, or an error): each connected component is
/// filled on its own and the results are united, so overlapping closed
/// shells stored in one mesh stay solid where they overlap. A consistently
/// oriented component is filled by the nonzero winding rule (signed
/// crossings), which also keeps self-overlapping parts solid; any other
/// closed component by parity.
fn fill_checked(
    grid: &GridSpec,
    vertices: &[[f64; 3]],
    faces: &[[u32; 3]],
    out: &mut [bool],
    name: &str,
) -> Result<()> {
    let u: Vec<[f64; 3]> = vertices.iter().map(|v| grid.cell_units(v)).collect();
    let mut q = Vec::with_capacity(u.len());
    for v in &u {
        if v[0].abs() > MAX_FILL_COORD || v[1].abs() > MAX_FILL_COORD {
            return Err(invalid(format!(
                "mesh vertex {v:?} (cell units) is too far from the grid to fill the mesh solid"
            )));
        }
        q.push([(v[0] * QUANT).round() as i64, (v[1] * QUANT).round() as i64]);
    }
    for (comp, oriented) in components(vertices.len(), faces, name)? {
        let tris: Vec<[u32; 3]> = comp.iter().map(|&n| faces[n as usize]).collect();
        fill_component(grid, &u, &q, &tris, oriented, out);
    }
    Ok(())
}

/// Fills the cells whose centres one closed component encloses (see
/// [`fill_solid`]); only the component's own bounding box is visited.
fn fill_component(
    grid: &GridSpec,
    u: &[[f64; 3]],
    q: &[[i64; 2]],
    faces: &[[u32; 3]],
    oriented: bool,
    out: &mut [bool],
) {
    let [nx, ny, nz] = grid.shape;
    // column range of each triangle: centres (i + 0.5) within its quantised xy box
    let ranges: Vec<Option<[usize; 6]>> = faces
        .iter()
        .map(|f| {
            let mut r = [0usize; 6];
            for d in 0..2 {
                let vals = [
                    q[f[0] as usize][d],
                    q[f[1] as usize][d],
                    q[f[2] as usize][d],
                ];
                let lo = *vals.iter().min().unwrap() as f64 / QUANT;
                let hi = *vals.iter().max().unwrap() as f64 / QUANT;
                let a = (lo - 0.5).ceil().max(0.0);
                let b = (hi - 0.5).floor().min(grid.shape[d] as f64 - 1.0);
                if a.partial_cmp(&b)
                    .is_none_or(|o| o == std::cmp::Ordering::Greater)
                {
                    return None;
                }
                r[2 * d] = a as usize;
                r[2 * d + 1] = b as usize;
            }
            Some(r)
        })
        .collect();
    let Some((i0, i1, j0, j1)) = ranges
        .iter()
        .flatten()
        .map(|r| (r[0], r[1], r[2], r[3]))
        .reduce(|a, b| (a.0.min(b.0), a.1.max(b.1), a.2.min(b.2), a.3.max(b.3)))
    else {
        return; // no column of the grid passes through the component
    };
    // Crossings lie within the component's z range, so the index K of the
    // first cell above a crossing lies in [kb, ke], and only cells
    // kb..ke can be enclosed (below kb and from ke up the crossing count
    // above a cell is 0 or the closed total, which is even / zero).
    let (zmin, zmax) = faces
        .iter()
        .flatten()
        .map(|&v| u[v as usize][2])
        .fold((f64::INFINITY, f64::NEG_INFINITY), |a, z| {
            (a.0.min(z), a.1.max(z))
        });
    let kidx = |z: f64| (z - 0.5).ceil().clamp(0.0, nz as f64) as usize;
    let (kb, ke) = (kidx(zmin), kidx(zmax));
    if kb >= ke {
        return;
    }
    let nk = ke - kb;
    let nj = j1 - j0 + 1;
    let (starts, items) = buckets(&ranges, nx);
    let half = (QUANT / 2.0) as i64;
    out[i0 * ny * nz..(i1 + 1) * ny * nz]
        .par_chunks_mut(ny * nz)
        .enumerate()
        .for_each(|(di, slab)| {
            let i = i0 + di;
            let mine = &items[starts[i]..starts[i + 1]];
            if mine.is_empty() {
                return;
            }
            // signed (or plain) crossing counts per column, by K − kb
            let mut counts = vec![0i32; nj * (nk + 1)];
            let px = (2 * i as i64 + 1) * half;
            for &n in mine {
                let f = faces[n as usize];
                let r = ranges[n as usize].expect("bucketed items have a range");
                let [a, b, c] = [q[f[0] as usize], q[f[1] as usize], q[f[2] as usize]];
                if a == b || b == c || c == a {
                    continue; // zero projected area: a generic line misses it
                }
                let zs = [
                    u[f[0] as usize][2],
                    u[f[1] as usize][2],
                    u[f[2] as usize][2],
                ];
                for j in r[2]..=r[3] {
                    let p = [px, (2 * j as i64 + 1) * half];
                    let (s0, e0) = orient_sos(p, b, c);
                    let (s1, e1) = orient_sos(p, c, a);
                    let (s2, e2) = orient_sos(p, a, b);
                    if s0 != s1 || s1 != s2 {
                        continue;
                    }
                    // p is inside the projection; s0 is its orientation (the
                    // sign of the normal's z), e0 + e1 + e2 twice its area
                    let tot = (e0 + e1 + e2) as f64;
                    let z = (e0 as f64 * zs[0] + e1 as f64 * zs[1] + e2 as f64 * zs[2]) / tot;
                    // cells k with centre k + 0.5 < z lie below this crossing
                    let kk = kidx(z).clamp(kb, ke);
                    counts[(j - j0) * (nk + 1) + kk - kb] += if oriented { s0 as i32 } else { 1 };
                }
            }
            for jj in 0..nj {
                let cj = &counts[jj * (nk + 1)..(jj + 1) * (nk + 1)];
                let row = &mut slab[(j0 + jj) * nz..(j0 + jj + 1) * nz];
                let mut acc = 0i32;
                for k in (kb..ke).rev() {
                    acc += cj[k + 1 - kb];
                    if (oriented && acc != 0) || (!oriented && acc & 1 == 1) {
                        row[k] = true;
                    }
                }
            }
        });
}

// ------------------------------------------------------------------ scene

/// Rasterises a whole scene into a new C-ordered `(nx, ny, nz)` occupancy:
/// every cell touched by a box, sphere, cylinder or mesh triangle, plus the
/// interiors of the meshes marked `solid` (which must be closed).
pub fn rasterize_scene(grid: &GridSpec, scene: &SceneSpec) -> Result<Vec<bool>> {
    for (n, m) in scene.meshes.iter().enumerate() {
        let name = format!("meshes[{n}]");
        validate_mesh(&m.vertices, &m.faces, &name)?;
    }
    let mut out = vec![false; grid.num_cells()];
    rasterize_boxes(grid, &scene.boxes, &mut out)?;
    rasterize_spheres(grid, &scene.spheres, &mut out)?;
    rasterize_cylinders(grid, &scene.cylinders, &mut out)?;
    let tris: Vec<Tri> = scene
        .meshes
        .iter()
        .flat_map(|m| cell_tris(grid, &m.vertices, &m.faces))
        .collect();
    rasterize_shapes(grid.shape, &tris, &mut out);
    for (n, m) in scene.meshes.iter().enumerate().filter(|(_, m)| m.solid) {
        fill_checked(
            grid,
            &m.vertices,
            &m.faces,
            &mut out,
            &format!("meshes[{n}]"),
        )?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const I3: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

    /// Deterministic xorshift in [0, 1).
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
        fn range(&mut self, a: f64, b: f64) -> f64 {
            a + (b - a) * self.next()
        }
    }

    fn rot(r: f64, p: f64, y: f64) -> [[f64; 3]; 3] {
        let (cr, sr, cp, sp, cy, sy) = (r.cos(), r.sin(), p.cos(), p.sin(), y.cos(), y.sin());
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    }

    fn grid(n: usize) -> GridSpec {
        GridSpec::new([n, n, n], [0.0; 3], 1.0).unwrap()
    }

    fn idx(g: &GridSpec, c: [usize; 3]) -> usize {
        (c[0] * g.shape[1] + c[1]) * g.shape[2] + c[2]
    }

    /// Cells containing sample points of the solid must be occupied.
    fn assert_samples_covered(g: &GridSpec, occ: &[bool], pts: &[[f64; 3]]) {
        for p in pts {
            let c: [usize; 3] = std::array::from_fn(|d| p[d].floor() as usize);
            assert!(occ[idx(g, c)], "sample {p:?} in a free cell {c:?}");
        }
    }

    #[test]
    fn sphere_touching_a_corner_and_a_face() {
        let g = grid(8);
        let mut occ = vec![false; g.num_cells()];
        // centre (4, 4, 4) is the corner shared by 8 cells; r = 1 exactly
        // reaches cells (2, 4, 4) (face at x = 3) but not their diagonal neighbours
        let b = Ball {
            center: [4.0, 4.0, 4.0],
            radius: 1.0,
        };
        rasterize_spheres(&g, &[b], &mut occ).unwrap();
        assert!(occ[idx(&g, [2, 4, 4])] && occ[idx(&g, [5, 3, 3])]);
        assert!(!occ[idx(&g, [2, 2, 4])] && !occ[idx(&g, [6, 4, 4])]);
        assert_eq!(occ.iter().filter(|&&o| o).count(), 8 + 6 * 4);
    }

    #[test]
    fn axis_aligned_box_occupies_touching_closed_cells() {
        let g = grid(10);
        let mut occ = vec![false; g.num_cells()];
        let b = OrientedBox {
            center: [4.0, 4.5, 4.25],
            size: [2.0, 1.0, 0.5],
            rotation: I3,
        };
        rasterize_boxes(&g, &[b], &mut occ).unwrap();
        // x in [3, 5] touches cells 2..=5, y in [4, 5] touches 3..=5, z in [4, 4.5] touches 3..=4
        let mut expect = vec![false; g.num_cells()];
        for i in 2..=5 {
            for j in 3..=5 {
                for k in 3..=4 {
                    expect[idx(&g, [i, j, k])] = true;
                }
            }
        }
        assert_eq!(occ, expect);
    }

    #[test]
    fn rotated_box_and_cylinder_cover_their_samples_and_stay_tight() {
        let g = grid(24);
        let mut rng = Rng(0x9e3779b97f4a7c15);
        for _ in 0..20 {
            let r = rot(
                rng.range(-3.0, 3.0),
                rng.range(-1.5, 1.5),
                rng.range(-3.0, 3.0),
            );
            let c = [
                rng.range(9.0, 15.0),
                rng.range(9.0, 15.0),
                rng.range(9.0, 15.0),
            ];
            let b = OrientedBox {
                center: c,
                size: [
                    rng.range(0.3, 6.0),
                    rng.range(0.3, 6.0),
                    rng.range(0.3, 6.0),
                ],
                rotation: r,
            };
            let cy = Cylinder {
                center: c,
                axis: [r[0][2], r[1][2], r[2][2]],
                radius: rng.range(0.2, 3.0),
                height: rng.range(0.3, 6.0),
            };
            let mut ob = vec![false; g.num_cells()];
            let mut oc = vec![false; g.num_cells()];
            rasterize_boxes(&g, &[b], &mut ob).unwrap();
            rasterize_cylinders(&g, &[cy], &mut oc).unwrap();
            let (mut pb, mut pc) = (vec![], vec![]);
            for _ in 0..20000 {
                let l = [
                    rng.range(-0.5, 0.5),
                    rng.range(-0.5, 0.5),
                    rng.range(-0.5, 0.5),
                ];
                // boxes: points on the surface too (push one coordinate to ±0.5)
                let mut lb = l;
                lb[(rng.next() * 3.0) as usize] = if rng.next() < 0.5 { -0.5 } else { 0.5 };
                for loc in [l, lb] {
                    let sz = b.size;
                    let s = [loc[0] * sz[0], loc[1] * sz[1], loc[2] * sz[2]];
                    pb.push(std::array::from_fn(|d| {
                        c[d] + r[d][0] * s[0] + r[d][1] * s[1] + r[d][2] * s[2]
                    }));
                }
                let (ang, rad) = (rng.range(0.0, 6.3), cy.radius * rng.next().sqrt());
                let s = [rad * ang.cos(), rad * ang.sin(), l[2] * cy.height];
                pc.push(std::array::from_fn(|d| {
                    c[d] + r[d][0] * s[0] + r[d][1] * s[1] + r[d][2] * s[2]
                }));
            }
            assert_samples_covered(&g, &ob, &pb);
            assert_samples_covered(&g, &oc, &pc);
            // tight: the occupied cells lie within one cell diagonal of the solid
            let diag = 3f64.sqrt();
            let vb = b.size[0] * b.size[1] * b.size[2];
            let sb = 2.0 * (b.size[0] * b.size[1] + b.size[1] * b.size[2] + b.size[0] * b.size[2]);
            let mb = std::f64::consts::PI * (b.size[0] + b.size[1] + b.size[2]);
            let grown =
                vb + sb * diag + mb * diag * diag + 4.0 / 3.0 * std::f64::consts::PI * diag.powi(3);
            assert!((ob.iter().filter(|&&o| o).count() as f64) <= grown);
        }
    }

    fn cube_mesh(lo: [f64; 3], hi: [f64; 3]) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        let v: Vec<[f64; 3]> = (0..8)
            .map(|i| std::array::from_fn(|d| if i >> d & 1 == 1 { hi[d] } else { lo[d] }))
            .collect();
        // two triangles per face, corners by bit index
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let f = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        (v, f)
    }

    #[test]
    fn closed_cube_mesh_equals_the_box_even_on_cell_centres() {
        let g = grid(12);
        // faces at x = 3.5 (cell centres!) and other awkward coordinates
        for (lo, hi) in [
            ([3.5, 2.5, 1.0], [8.5, 9.5, 7.0]),
            ([2.3, 4.0, 3.7], [9.1, 6.0, 10.2]),
        ] {
            let (v, f) = cube_mesh(lo, hi);
            let mut om = vec![false; g.num_cells()];
            rasterize_triangles(&g, &v, &f, &mut om).unwrap();
            fill_solid(&g, &v, &f, &mut om).unwrap();
            let mut ob = vec![false; g.num_cells()];
            let b = OrientedBox {
                center: std::array::from_fn(|d| 0.5 * (lo[d] + hi[d])),
                size: std::array::from_fn(|d| hi[d] - lo[d]),
                rotation: I3,
            };
            rasterize_boxes(&g, &[b], &mut ob).unwrap();
            assert_eq!(om, ob);
        }
    }

    #[test]
    fn overlapping_shells_in_one_mesh_stay_solid() {
        let g = grid(12);
        let (b1, b2) = (
            ([2.2, 2.3, 2.1], [7.7, 6.6, 8.2]),
            ([4.4, 3.9, 3.3], [9.6, 9.1, 10.4]),
        );
        let (mut v, mut f) = cube_mesh(b1.0, b1.1);
        let (v2, f2) = cube_mesh(b2.0, b2.1);
        f.extend(f2.iter().map(|t| t.map(|i| i + 8)));
        v.extend(v2);
        let mut ob = vec![false; g.num_cells()];
        for (lo, hi) in [b1, b2] {
            let b = OrientedBox {
                center: std::array::from_fn(|d| 0.5 * (lo[d] + hi[d])),
                size: std::array::from_fn(|d| hi[d] - lo[d]),
                rotation: I3,
            };
            rasterize_boxes(&g, &[b], &mut ob).unwrap();
        }
        // consistently oriented, then with one face flipped (parity path)
        for flip in [false, true] {
            let mut f = f.clone();
            if flip {
                f[3].swap(0, 1);
            }
            assert_eq!(
                components(v.len(), &f, "m")
                    .unwrap()
                    .iter()
                    .filter(|c| c.1)
                    .count(),
                if flip { 1 } else { 2 }
            );
            let mut om = vec![false; g.num_cells()];
            rasterize_triangles(&g, &v, &f, &mut om).unwrap();
            fill_solid(&g, &v, &f, &mut om).unwrap();
            assert_eq!(om, ob);
        }
    }

    #[test]
    fn open_mesh_cannot_be_filled() {
        let g = grid(4);
        let (v, f) = cube_mesh([1.0; 3], [2.0; 3]);
        let mut occ = vec![false; g.num_cells()];
        let err = fill_solid(&g, &v, &f[..11], &mut occ).unwrap_err();
        assert!(err.to_string().contains("not closed"), "{err}");
    }

    #[test]
    fn bad_inputs_name_the_field() {
        let g = grid(4);
        let mut occ = vec![false; g.num_cells()];
        let b = OrientedBox {
            center: [1.0; 3],
            size: [1.0, -1.0, 1.0],
            rotation: I3,
        };
        let e = rasterize_boxes(&g, &[b], &mut occ).unwrap_err();
        assert!(e.to_string().contains("boxes[0].size[1]"), "{e}");
        let e = Ball::from_rows(&[0.0, 0.0, f64::NAN, 1.0]).unwrap_err();
        assert!(e.to_string().contains("spheres[0].center"), "{e}");
        let e = rasterize_spheres(&g, &[], &mut occ[1..]).unwrap_err();
        assert!(e.to_string().contains("output has"), "{e}");
        assert!(GridSpec::new([1 << 20, 1 << 20, 1], [0.0; 3], 1.0).is_err());
    }

    #[test]
    fn scene_is_the_union() {
        let g = GridSpec::new([20, 16, 12], [-1.0, -0.8, -0.2], 0.1).unwrap();
        let scene = SceneSpec {
            boxes: vec![OrientedBox {
                center: [0.0, 0.0, 0.0],
                size: [0.5, 0.3, 0.2],
                rotation: rot(0.1, 0.2, 0.3),
            }],
            spheres: vec![Ball {
                center: [0.5, 0.2, 0.3],
                radius: 0.15,
            }],
            cylinders: vec![Cylinder {
                center: [-0.5, 0.3, 0.4],
                axis: [0.0, 0.3, 1.0],
                radius: 0.1,
                height: 0.4,
            }],
            meshes: vec![],
        };
        let occ = rasterize_scene(&g, &scene).unwrap();
        let mut each = vec![false; g.num_cells()];
        rasterize_boxes(&g, &scene.boxes, &mut each).unwrap();
        rasterize_spheres(&g, &scene.spheres, &mut each).unwrap();
        rasterize_cylinders(&g, &scene.cylinders, &mut each).unwrap();
        assert_eq!(occ, each);
        assert!(occ.iter().any(|&o| o));
    }
}
