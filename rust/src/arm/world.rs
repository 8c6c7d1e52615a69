//! The arm's world: obstacles with exact Euclidean distances.
//!
//! A world holds posed primitives (ball, cuboid, cylinder, capsule) and
//! triangle meshes — a closed, consistently oriented mesh is a solid — and,
//! optionally, an occupancy grid (the union of its closed occupied cells plus
//! everything outside its box, as everywhere in the crate). All queries are
//! exact up to floating-point rounding:
//!
//! - [`World::nearest`]: the signed distance from a point to the obstacle set
//!   (negative inside a solid primitive or a solid mesh, 0 inside a grid
//!   obstacle — never positive inside anything) and the nearest obstacle point;
//! - [`World::shape_gap`]: the distance from a robot body (any parry shape at
//!   a pose) to one obstacle, capped, with witness points.
//!
//! Distances between two shapes come from parry's GJK on support maps and its
//! BVH traversal of meshes; GJK stops when its upper and lower bounds agree to
//! about 1e-15 m, and [`GAP_SLACK`] is subtracted so that the reported
//! distance is a lower bound.
//!
//! Cylinders and capsules follow the URDF / MoveIt convention (axis z in the
//! object's frame); parry's own shapes are y-aligned, which the constructor
//! hides.

use std::sync::Arc;

use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::math::{Pose, Rotation, Vector};
use parry3d_f64::query::{self, ClosestPoints};
use parry3d_f64::shape::{Ball, Capsule, Cuboid, Cylinder, SharedShape, TriMesh, TriMeshFlags};

use crate::clearance::point_clearance;
use crate::error::{invalid, Result};
use crate::grid::Grid;

/// Subtracted from every shape–shape distance (m) so that it bounds the true
/// distance from below (GJK's termination gap is ~1e-15 m; this leaves room
/// for the rounding of poses of magnitude ~10 m).
pub const GAP_SLACK: f64 = 1e-9;

/// Index used for the grid part of a world in [`Nearest::obstacle`] and
/// [`World::shape_gap`].
pub const GRID: usize = usize::MAX;

/// A geometry in its own frame (metres). Cylinders and capsules are along z,
/// centred on the origin.
#[derive(Clone, Debug)]
pub enum Geometry {
    /// A ball of the given radius.
    Ball {
        /// Radius (m).
        radius: f64,
    },
    /// A box with the given half extents.
    Cuboid {
        /// Half side lengths (m).
        half_extents: Vector,
    },
    /// A solid cylinder along z.
    Cylinder {
        /// Radius (m).
        radius: f64,
        /// Half of the length along z (m).
        half_height: f64,
    },
    /// A capsule (the points within `radius` of the z segment).
    Capsule {
        /// Radius (m).
        radius: f64,
        /// Half of the segment's length (m).
        half_height: f64,
    },
    /// A triangle mesh; a solid when closed and consistently oriented.
    Mesh {
        /// Vertex positions (m).
        vertices: Vec<Vector>,
        /// Vertex indices of each triangle.
        triangles: Vec<[u32; 3]>,
        /// None: solid iff closed and consistently oriented; `Some(false)`:
        /// the surface only; `Some(true)`: a solid (an error unless closed).
        solid: Option<bool>,
    },
}

/// A geometry made into a parry shape, with the frame fix for z-aligned
/// primitives, its solidity and a point inside it.
#[derive(Clone)]
pub struct PosedShape {
    /// The parry shape.
    pub shape: SharedShape,
    /// Placement of the parry shape in the geometry's frame (rotates parry's
    /// y-axis onto z for cylinders).
    pub fix: Pose,
    /// True when the shape is a closed volume (primitives; closed meshes).
    pub solid: bool,
    /// A point of the geometry (its frame's origin for primitives, a vertex
    /// for meshes), used to detect one shape inside another.
    pub reference: Vector,
}

fn positive(name: &str, v: f64) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(invalid(format!("{name} must be finite and > 0, got {v}")))
    }
}

/// True when every undirected edge is used by exactly two triangles with
/// opposite orientations (a closed, consistently oriented surface).
fn closed_oriented(triangles: &[[u32; 3]]) -> bool {
    let mut directed: Vec<(u32, u32)> = Vec::with_capacity(triangles.len() * 3);
    for t in triangles {
        for k in 0..3 {
            directed.push((t[k], t[(k + 1) % 3]));
        }
    }
    directed.sort_unstable();
    if directed.windows(2).any(|w| w[0] == w[1]) {
        return false;
    }
    directed
        .iter()
        .all(|&(a, b)| directed.binary_search(&(b, a)).is_ok())
}

/// Number of connected components of the triangles (through shared vertices).
fn components(n_vertices: usize, triangles: &[[u32; 3]]) -> usize {
    let mut parent: Vec<usize> = (0..n_vertices).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for t in triangles {
        for k in 1..3 {
            let (a, b) = (
                find(&mut parent, t[0] as usize),
                find(&mut parent, t[k] as usize),
            );
            if a != b {
                parent[a] = b;
            }
        }
    }
    let mut used = vec![false; n_vertices];
    for t in triangles {
        for &v in t {
            used[v as usize] = true;
        }
    }
    (0..n_vertices)
        .filter(|&v| used[v] && find(&mut parent, v) == v)
        .count()
}

fn signed_volume(vertices: &[Vector], triangles: &[[u32; 3]]) -> f64 {
    triangles
        .iter()
        .map(|t| {
            let (a, b, c) = (
                vertices[t[0] as usize],
                vertices[t[1] as usize],
                vertices[t[2] as usize],
            );
            a.dot(b.cross(c)) / 6.0
        })
        .sum()
}

impl Geometry {
    /// Validates the geometry and makes its parry shape.
    pub fn to_shape(&self) -> Result<PosedShape> {
        // parry's cylinders and capsules are y-aligned: R_x(+90°) maps y onto z.
        let y_to_z = Pose::from_rotation(Rotation::from_rotation_x(std::f64::consts::FRAC_PI_2));
        Ok(match self {
            Geometry::Ball { radius } => PosedShape {
                shape: SharedShape::new(Ball::new(positive("ball radius", *radius)?)),
                fix: Pose::IDENTITY,
                solid: true,
                reference: Vector::ZERO,
            },
            Geometry::Cuboid { half_extents: h } => {
                for (a, v) in [h.x, h.y, h.z].iter().enumerate() {
                    positive(&format!("box half extent [{a}]"), *v)?;
                }
                PosedShape {
                    shape: SharedShape::new(Cuboid::new(*h)),
                    fix: Pose::IDENTITY,
                    solid: true,
                    reference: Vector::ZERO,
                }
            }
            Geometry::Cylinder {
                radius,
                half_height,
            } => PosedShape {
                shape: SharedShape::new(Cylinder::new(
                    positive("cylinder half height", *half_height)?,
                    positive("cylinder radius", *radius)?,
                )),
                fix: y_to_z,
                solid: true,
                reference: Vector::ZERO,
            },
            Geometry::Capsule {
                radius,
                half_height,
            } => {
                if !(half_height.is_finite() && *half_height >= 0.0) {
                    return Err(invalid(format!(
                        "capsule half height must be finite and >= 0, got {half_height}"
                    )));
                }
                PosedShape {
                    shape: SharedShape::new(Capsule::new_z(
                        *half_height,
                        positive("capsule radius", *radius)?,
                    )),
                    fix: Pose::IDENTITY,
                    solid: true,
                    reference: Vector::ZERO,
                }
            }
            Geometry::Mesh {
                vertices,
                triangles,
                solid: want,
            } => {
                if triangles.is_empty() {
                    return Err(invalid("mesh has no triangles"));
                }
                if let Some(v) = vertices.iter().find(|v| !v.is_finite()) {
                    return Err(invalid(format!("mesh vertex {v} is not finite")));
                }
                let n = vertices.len() as u32;
                if let Some(t) = triangles.iter().find(|t| t.iter().any(|&i| i >= n)) {
                    return Err(invalid(format!(
                        "mesh triangle {t:?} indexes past the {n} vertices"
                    )));
                }
                let mut tris = triangles.clone();
                let closed = closed_oriented(&tris);
                if *want == Some(true) && !closed {
                    return Err(invalid(
                        "mesh is declared solid but is not closed and consistently oriented",
                    ));
                }
                let solid = closed && *want != Some(false);
                if solid && components(vertices.len(), &tris) > 1 {
                    // parry's inside test (pseudo-normals of the nearest
                    // feature) is only sound for a single closed surface
                    return Err(invalid(
                        "a solid mesh must be one connected component: pass each component \
                         as its own mesh (overlapping closed shells would report points \
                         inside one shell as outside)",
                    ));
                }
                if solid && signed_volume(vertices, &tris) < 0.0 {
                    // inward-facing: flip so that the pseudo-normals point out
                    for t in &mut tris {
                        t.swap(1, 2);
                    }
                }
                let flags = if solid {
                    TriMeshFlags::ORIENTED
                } else {
                    TriMeshFlags::empty()
                };
                let mesh = TriMesh::with_flags(vertices.clone(), tris, flags)
                    .map_err(|e| invalid(format!("mesh: {e}")))?;
                PosedShape {
                    shape: SharedShape::new(mesh),
                    fix: Pose::IDENTITY,
                    solid,
                    reference: vertices[triangles[0][0] as usize],
                }
            }
        })
    }
}

/// A posed obstacle of a [`World`].
#[derive(Clone)]
pub struct Obstacle {
    /// Name (MoveIt object id or scene name), for allowed contacts and reports.
    pub name: String,
    shape: PosedShape,
    /// World pose of the parry shape (object pose · frame fix).
    pose: Pose,
    aabb: Aabb,
}

impl Obstacle {
    /// An obstacle `geometry` at world `pose`.
    pub fn new(name: impl Into<String>, geometry: &Geometry, pose: Pose) -> Result<Self> {
        if !pose.is_finite() {
            return Err(invalid("obstacle pose must be finite"));
        }
        let shape = geometry.to_shape()?;
        let pose = pose * shape.fix;
        let aabb = shape.shape.compute_aabb(&pose);
        Ok(Self {
            name: name.into(),
            shape,
            pose,
            aabb,
        })
    }

    /// The world AABB.
    pub fn aabb(&self) -> &Aabb {
        &self.aabb
    }

    /// True for a solid (signed distances inside).
    pub fn solid(&self) -> bool {
        self.shape.solid
    }

    /// Signed distance from `p` and the nearest boundary point.
    fn nearest(&self, p: Vector) -> (f64, Vector) {
        let proj = self.shape.shape.project_point(&self.pose, p, false);
        let d = (p - proj.point).length();
        if proj.is_inside && self.shape.solid {
            (-d, proj.point)
        } else {
            (d, proj.point)
        }
    }
}

/// Distance from `p` to the box (0 inside).
#[inline]
pub fn aabb_distance(b: &Aabb, p: Vector) -> f64 {
    let d = (b.mins - p).max(p - b.maxs).max(Vector::ZERO);
    d.length()
}

/// True when a box distance `d` (0 for overlapping boxes) proves the shapes
/// inside are at least `cap` apart. Overlapping boxes prove nothing, even
/// for a cap <= 0: the shapes may overlap.
#[inline]
fn far(d: f64, cap: f64) -> bool {
    d > 0.0 && d >= cap
}

/// Distance between two boxes (0 when they overlap).
#[inline]
pub fn aabb_gap(a: &Aabb, b: &Aabb) -> f64 {
    let d = (a.mins - b.maxs).max(b.mins - a.maxs).max(Vector::ZERO);
    d.length()
}

/// The nearest obstacle point of a [`World::nearest`] query.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Nearest {
    /// Signed distance (m), capped: `cap` when nothing is closer.
    pub distance: f64,
    /// The nearest obstacle point (NaN when nothing is closer than `cap`).
    pub point: Vector,
    /// Index of the obstacle, [`GRID`] for the grid, `usize::MAX - 1` for none.
    pub obstacle: usize,
}

/// Result of [`World::shape_gap`]: a lower bound on the signed distance
/// between a body and an obstacle, with witnesses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gap {
    /// Lower bound on the signed distance (m): the separation minus
    /// [`GAP_SLACK`] when disjoint, the negative penetration depth (minus the
    /// slack) when the shapes overlap or touch; `cap` when they are at least
    /// `cap` apart.
    pub distance: f64,
    /// A point of the body: the closest one, or the deepest one when they overlap (NaN when unknown).
    pub body_point: Vector,
    /// The matching point of the obstacle (NaN when unknown).
    pub obstacle_point: Vector,
    /// Unit direction in which moving `body_point` increases the distance (NaN when unknown).
    pub normal: Vector,
}

/// A [`Gap`] without witnesses (distance to be set).
pub const FAR: Gap = Gap {
    distance: f64::INFINITY,
    body_point: Vector::NAN,
    obstacle_point: Vector::NAN,
    normal: Vector::NAN,
};

impl Gap {
    fn far(cap: f64) -> Self {
        Gap {
            distance: cap,
            body_point: Vector::NAN,
            obstacle_point: Vector::NAN,
            normal: Vector::NAN,
        }
    }
    /// Overlapping (or touching) with no depth known: just below zero.
    fn overlapping() -> Self {
        Gap {
            distance: -GAP_SLACK,
            body_point: Vector::NAN,
            obstacle_point: Vector::NAN,
            normal: Vector::NAN,
        }
    }
}

/// A robot body at a world pose, as [`World::shape_gap`] takes it.
pub struct BodyAt<'a> {
    /// The body's shape (with its frame fix already folded into `pose`).
    pub shape: &'a PosedShape,
    /// World pose of the parry shape.
    pub pose: Pose,
    /// World AABB of the body.
    pub aabb: Aabb,
}

/// The penetration of two overlapping convex shapes (parry's contact, EPA),
/// as a [`Gap`]; just below zero, without witnesses, when a mesh is involved.
fn penetration(a: &PosedShape, pa: &Pose, b: &PosedShape, pb: &Pose) -> Gap {
    // a mesh's contact runs EPA on every overlapping triangle (milliseconds):
    // "overlapping" is all a verdict needs
    if a.shape.as_trimesh().is_some() || b.shape.as_trimesh().is_some() {
        return Gap::overlapping();
    }
    match query::contact(pa, &*a.shape, pb, &*b.shape, 0.0) {
        Ok(Some(c)) if c.dist <= 0.0 => Gap {
            distance: c.dist - GAP_SLACK,
            body_point: c.point1,
            obstacle_point: c.point2,
            normal: -c.normal1,
        },
        _ => Gap::overlapping(),
    }
}

/// True when one solid mesh holds the other shape entirely (parry's mesh
/// distance only sees the surfaces).
pub fn contains(a: &PosedShape, pa: &Pose, b: &PosedShape, pb: &Pose) -> bool {
    let a_in_b = b.solid
        && b.shape.as_trimesh().is_some()
        && b.shape.contains_point(pb, pa.transform_point(a.reference));
    let b_in_a = a.solid
        && a.shape.as_trimesh().is_some()
        && a.shape.contains_point(pa, pb.transform_point(b.reference));
    a_in_b || b_in_a
}

/// Closest points between a triangle mesh and a convex primitive, up to
/// `cap`: a best-first BVH search in the mesh's frame whose node bound is the
/// *exact* distance from the node's centre to the primitive minus the node's
/// radius (parry's own bound compares the node with the primitive's AABB,
/// which for a long rotated shelf board covers every node and prunes nothing).
fn mesh_convex(
    mesh: &TriMesh,
    pm: &Pose,
    convex: &PosedShape,
    pc: &Pose,
    cap: f64,
) -> ClosestPoints {
    let pose12 = pm.inv_mul(pc); // the primitive in the mesh's frame
    let shape = &*convex.shape;
    let hit = mesh.bvh().find_best(
        cap,
        |node, _| {
            let h = node.aabb().half_extents().length();
            (shape.distance_to_point(&pose12, node.center(), true) - h).max(0.0)
        },
        |i, best| {
            let tri = mesh.triangle(i);
            match query::closest_points(&Pose::IDENTITY, &tri, &pose12, shape, best) {
                Ok(ClosestPoints::WithinMargin(p1, p2)) => {
                    Some(((p1 - p2).length(), ClosestPoints::WithinMargin(p1, p2)))
                }
                Ok(ClosestPoints::Intersecting) | Err(_) => {
                    Some((f64::NEG_INFINITY, ClosestPoints::Intersecting))
                }
                Ok(ClosestPoints::Disjoint) => None,
            }
        },
    );
    match hit {
        Some((_, (_, ClosestPoints::WithinMargin(p1, p2)))) => {
            ClosestPoints::WithinMargin(pm.transform_point(p1), pm.transform_point(p2))
        }
        Some((_, (_, ClosestPoints::Intersecting))) => ClosestPoints::Intersecting,
        _ => ClosestPoints::Disjoint,
    }
}

/// Closest points of two posed shapes up to `cap` (parry, with
/// [`mesh_convex`] for a mesh against a convex primitive).
fn closest(a: &PosedShape, pa: &Pose, b: &PosedShape, pb: &Pose, cap: f64) -> ClosestPoints {
    match (a.shape.as_trimesh(), b.shape.as_trimesh()) {
        (Some(m), None) if b.shape.is_convex() => mesh_convex(m, pa, b, pb, cap),
        (None, Some(m)) if a.shape.is_convex() => match mesh_convex(m, pb, a, pa, cap) {
            ClosestPoints::WithinMargin(p2, p1) => ClosestPoints::WithinMargin(p1, p2),
            other => other,
        },
        // every pair of the shapes built here is supported; be conservative anyway
        _ => query::closest_points(pa, &*a.shape, pb, &*b.shape, cap)
            .unwrap_or(ClosestPoints::Intersecting),
    }
}

/// Lower bound on the signed distance between two posed shapes, capped.
pub fn gap_between(a: &PosedShape, pa: &Pose, b: &PosedShape, pb: &Pose, cap: f64) -> Gap {
    // a margin of 0 makes parry's mesh traversal prune every node: ask for
    // a little more and cap the answer
    match closest(a, pa, b, pb, cap.max(1e-6)) {
        ClosestPoints::Intersecting => penetration(a, pa, b, pb),
        ClosestPoints::WithinMargin(p1, p2) => {
            if contains(a, pa, b, pb) {
                return Gap::overlapping();
            }
            let d = (p1 - p2).length() - GAP_SLACK;
            if d >= cap {
                Gap::far(cap)
            } else {
                Gap {
                    distance: d,
                    body_point: p1,
                    obstacle_point: p2,
                    normal: (p1 - p2).normalize_or_zero(),
                }
            }
        }
        ClosestPoints::Disjoint => {
            if contains(a, pa, b, pb) {
                Gap::overlapping()
            } else {
                Gap::far(cap)
            }
        }
    }
}

/// Obstacles with exact distances (see the module docs). Immutable once
/// built, shareable across threads.
#[derive(Clone, Default)]
pub struct World {
    obstacles: Vec<Obstacle>,
    grid: Option<Arc<Grid<3>>>,
    /// Per cell of the grid: the distance (cells) from its centre to the
    /// nearest occupied cell centre (the EDT), for O(1) distance bounds.
    edt: Arc<Vec<f32>>,
}

/// √3 (cells): a point of a cell is within √3/2 of its centre, and the
/// nearest occupied cube within √3/2 of its own centre.
const SQRT3: f64 = 1.732_050_807_568_877_2;

impl World {
    /// A world of posed obstacles.
    pub fn new(obstacles: Vec<Obstacle>) -> Self {
        Self {
            obstacles,
            grid: None,
            edt: Arc::new(Vec::new()),
        }
    }

    /// The obstacle set of an occupancy grid (its closed occupied cells plus
    /// everything outside its box), optionally with more obstacles.
    pub fn with_grid(grid: Arc<Grid<3>>, obstacles: Vec<Obstacle>) -> Self {
        let shape = grid.shape();
        let e = crate::edt::edt(grid.occupancy(), &shape, &[1.0; 3])
            .map(|d| d.into_iter().map(|x| x as f32).collect())
            .unwrap_or_default();
        Self {
            obstacles,
            grid: Some(grid),
            edt: Arc::new(e),
        }
    }

    /// Lower and upper bounds (cells) on the grid distance at `u` (cell
    /// units, inside the grid box) from the cell-centre EDT:
    /// `e - √3 <= D(u) <= e + √3/2` (and D is at most the distance to the
    /// grid box's outside, `out`).
    #[inline]
    fn grid_bounds(&self, g: &Grid<3>, u: &[f64; 3]) -> (f64, f64) {
        let shape = g.shape();
        let mut out = f64::INFINITY;
        for a in 0..3 {
            out = out.min(u[a]).min(shape[a] as f64 - u[a]);
        }
        if out <= 0.0 || self.edt.is_empty() {
            return (0.0_f64.min(out), out.max(0.0));
        }
        let c = g.cell_containing(u);
        let e = self.edt[g.index(c)] as f64;
        // f32 storage: a relative 1e-7 and an absolute 1e-6 cell of slack
        let lb = (e * (1.0 - 1e-6) - SQRT3 - 1e-6).min(out);
        let ub = (e * (1.0 + 1e-6) + 0.5 * SQRT3 + 1e-6).min(out);
        (lb, ub)
    }

    /// The obstacles.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }

    /// The grid source, if any.
    pub fn grid(&self) -> Option<&Grid<3>> {
        self.grid.as_deref()
    }

    /// Number of sources a body can be tested against: the obstacles, then
    /// the grid (index [`GRID`]) if present.
    pub fn sources(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.obstacles.len()).chain(self.grid.as_ref().map(|_| GRID))
    }

    /// Signed distance from `p` to the obstacle set, capped at `cap` (m),
    /// with the nearest obstacle point. `skip(i)` leaves obstacle `i` out.
    pub fn nearest(&self, p: Vector, cap: f64, skip: impl Fn(usize) -> bool) -> Nearest {
        let mut best = Nearest {
            distance: cap,
            point: Vector::NAN,
            obstacle: usize::MAX - 1,
        };
        for (i, o) in self.obstacles.iter().enumerate() {
            if skip(i) || far(aabb_distance(&o.aabb, p), best.distance) {
                continue;
            }
            let (d, q) = o.nearest(p);
            if d < best.distance {
                best = Nearest {
                    distance: d,
                    point: q,
                    obstacle: i,
                };
            }
        }
        if self.grid.is_some() && !skip(GRID) && best.distance > 0.0 {
            let n = self.source_nearest(GRID, p, best.distance);
            if n.distance < best.distance {
                best = n;
            }
        }
        best
    }

    /// World position of a point of obstacle `i` (None for the grid).
    pub fn reference(&self, i: usize) -> Option<Vector> {
        self.obstacles
            .get(i)
            .map(|o| o.pose.transform_point(o.shape.reference))
    }

    /// [`World::nearest`] restricted to source `i` (an obstacle index or [`GRID`]).
    pub fn source_nearest(&self, i: usize, p: Vector, cap: f64) -> Nearest {
        let none = Nearest {
            distance: cap,
            point: Vector::NAN,
            obstacle: usize::MAX - 1,
        };
        if i == GRID {
            let Some(g) = &self.grid else {
                return none;
            };
            let s = g.resolution();
            let u = g.to_cell_units(&[p.x, p.y, p.z]);
            let (lb, ub) = self.grid_bounds(g, &u);
            if lb * s >= cap {
                return none;
            }
            // the exact query costs more the larger its cap: the EDT bounds it
            let (d, near) = point_clearance(g, &u, (cap / s).min(ub));
            let d = d * s;
            if d >= cap {
                return none;
            }
            let w = near.map(|n| g.to_world(&n)).unwrap_or([f64::NAN; 3]);
            return Nearest {
                distance: d,
                point: Vector::from(w),
                obstacle: GRID,
            };
        }
        let o = &self.obstacles[i];
        if far(aabb_distance(&o.aabb, p), cap) {
            return none;
        }
        let (d, q) = o.nearest(p);
        if d >= cap {
            none
        } else {
            Nearest {
                distance: d,
                point: q,
                obstacle: i,
            }
        }
    }

    /// A cheap lower bound on the signed distance from `p` to source `i`,
    /// capped at `cap`: exact for obstacles, the cell-centre EDT bound for
    /// the grid (at most √3 cells below the exact value).
    pub fn source_lower(&self, i: usize, p: Vector, cap: f64) -> f64 {
        if i != GRID {
            return self.source_nearest(i, p, cap).distance;
        }
        let Some(g) = &self.grid else {
            return cap;
        };
        let s = g.resolution();
        let (lb, _) = self.grid_bounds(g, &g.to_cell_units(&[p.x, p.y, p.z]));
        (lb * s).min(cap)
    }

    /// Lower bound on the distance from a body to source `i` (an obstacle
    /// index or [`GRID`]), capped at `cap` (m), with witness points.
    pub fn shape_gap(&self, i: usize, body: &BodyAt<'_>, cap: f64) -> Gap {
        if i == GRID {
            return self.grid_gap(body, cap);
        }
        let o = &self.obstacles[i];
        if far(aabb_gap(&o.aabb, &body.aabb), cap) {
            return Gap::far(cap);
        }
        gap_between(body.shape, &body.pose, &o.shape, &o.pose, cap)
    }

    /// [`World::shape_gap`] against the grid: the occupied runs near the body
    /// as boxes, and the outside of the grid box.
    fn grid_gap(&self, body: &BodyAt<'_>, cap: f64) -> Gap {
        let Some(g) = &self.grid else {
            return Gap::far(cap);
        };
        let s = g.resolution();
        let o = g.origin();
        let shape = g.shape();
        // distance to the outside of the grid box, from the body's AABB (the
        // AABB bounds the body, so this is a lower bound)
        let mut outside = f64::INFINITY;
        for a in 0..3 {
            let lo = body.aabb.mins[a] - o[a];
            let hi = o[a] + s * shape[a] as f64 - body.aabb.maxs[a];
            outside = outside.min(lo.min(hi));
        }
        let no_witness = |d: f64| Gap {
            distance: d,
            body_point: Vector::NAN,
            obstacle_point: Vector::NAN,
            normal: Vector::NAN,
        };
        if outside <= 0.0 {
            return no_witness(outside.min(-GAP_SLACK));
        }
        let mut best = if outside < cap {
            no_witness(outside)
        } else {
            Gap::far(cap)
        };
        let reach = best.distance;
        let lo_c = |a: usize| (((body.aabb.mins[a] - reach - o[a]) / s).floor().max(0.0)) as usize;
        let hi_c = |a: usize| {
            ((((body.aabb.maxs[a] + reach - o[a]) / s).ceil()).max(0.0) as usize).min(shape[a])
        };
        let (x0, x1, y0, y1) = (lo_c(0), hi_c(0), lo_c(1), hi_c(1));
        let (zlo, zhi) = (
            (body.aabb.mins[2] - reach - o[2]) / s,
            (body.aabb.maxs[2] + reach - o[2]) / s,
        );
        let strides = g.strides();
        for x in x0..x1 {
            for y in y0..y1 {
                let pillar = x * strides[0] / shape[2] + y * strides[1] / shape[2];
                for r in g.pillar_runs(pillar) {
                    let (za, zb) = (r[0] as f64, r[1] as f64);
                    if zb < zlo || za > zhi {
                        continue;
                    }
                    let mins = Vector::new(o[0] + s * x as f64, o[1] + s * y as f64, o[2] + s * za);
                    let maxs = Vector::new(mins.x + s, mins.y + s, o[2] + s * zb);
                    let cell = Aabb::new(mins, maxs);
                    if far(aabb_gap(&cell, &body.aabb), best.distance) {
                        continue;
                    }
                    let boxed = PosedShape {
                        shape: SharedShape::new(Cuboid::new((maxs - mins) * 0.5)),
                        fix: Pose::IDENTITY,
                        solid: true,
                        reference: Vector::ZERO,
                    };
                    let gap = gap_between(
                        body.shape,
                        &body.pose,
                        &boxed,
                        &Pose::from_translation(cell.center()),
                        best.distance,
                    );
                    if gap.distance < best.distance {
                        best = gap;
                        if best.distance < 0.0 {
                            return best;
                        }
                    }
                }
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_cube_mesh(flip: bool) -> Geometry {
        let v: Vec<Vector> = (0..8)
            .map(|i| Vector::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64))
            .collect();
        let mut t: Vec<[u32; 3]> = vec![
            [0, 2, 1],
            [1, 2, 3],
            [4, 5, 6],
            [5, 7, 6],
            [0, 1, 4],
            [1, 5, 4],
            [2, 6, 3],
            [3, 6, 7],
            [0, 4, 2],
            [2, 4, 6],
            [1, 3, 5],
            [3, 7, 5],
        ];
        if flip {
            for x in &mut t {
                x.swap(1, 2);
            }
        }
        Geometry::Mesh {
            vertices: v,
            triangles: t,
            solid: None,
        }
    }

    #[test]
    fn closed_cube_mesh_is_a_solid_either_orientation() {
        for flip in [false, true] {
            let o = Obstacle::new("cube", &unit_cube_mesh(flip), Pose::IDENTITY).unwrap();
            assert!(o.solid());
            let w = World::new(vec![o]);
            let inside = w.nearest(Vector::new(0.5, 0.5, 0.25), 10.0, |_| false);
            assert!((inside.distance + 0.25).abs() < 1e-12, "{inside:?}");
            let out = w.nearest(Vector::new(2.0, 0.5, 0.5), 10.0, |_| false);
            assert!((out.distance - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn open_mesh_is_not_solid() {
        let Geometry::Mesh {
            vertices,
            mut triangles,
            ..
        } = unit_cube_mesh(false)
        else {
            unreachable!()
        };
        triangles.pop();
        let o = Obstacle::new(
            "open",
            &Geometry::Mesh {
                vertices,
                triangles,
                solid: None,
            },
            Pose::IDENTITY,
        )
        .unwrap();
        assert!(!o.solid());
    }

    #[test]
    fn primitive_distances_match_closed_forms() {
        let pose = Pose::from_parts(Vector::new(0.3, -0.2, 0.5), Rotation::from_rotation_y(0.4));
        let cyl = Obstacle::new(
            "c",
            &Geometry::Cylinder {
                radius: 0.1,
                half_height: 0.2,
            },
            pose,
        )
        .unwrap();
        let w = World::new(vec![cyl]);
        // a point on the object's local +x axis at 0.3 m: 0.2 m from the side
        let p = pose.transform_point(Vector::new(0.3, 0.0, 0.1));
        let n = w.nearest(p, 10.0, |_| false);
        assert!((n.distance - 0.2).abs() < 1e-12, "{n:?}");
        // beyond the top cap along z (cylinders are z-aligned)
        let p = pose.transform_point(Vector::new(0.0, 0.0, 0.5));
        assert!((w.nearest(p, 10.0, |_| false).distance - 0.3).abs() < 1e-12);
        // inside: negative, nearest face
        let p = pose.transform_point(Vector::new(0.0, 0.0, 0.15));
        assert!((w.nearest(p, 10.0, |_| false).distance + 0.05).abs() < 1e-12);
    }

    #[test]
    fn gap_detects_a_body_inside_a_solid_mesh() {
        let cube = Obstacle::new("cube", &unit_cube_mesh(false), Pose::IDENTITY).unwrap();
        let w = World::new(vec![cube]);
        let ball = Geometry::Ball { radius: 0.1 }.to_shape().unwrap();
        let pose = Pose::translation(0.5, 0.5, 0.5);
        let body = BodyAt {
            shape: &ball,
            pose,
            aabb: ball.shape.compute_aabb(&pose),
        };
        assert!(w.shape_gap(0, &body, 1.0).distance <= 0.0);
        let pose = Pose::translation(0.5, 0.5, 1.5);
        let body = BodyAt {
            shape: &ball,
            pose,
            aabb: ball.shape.compute_aabb(&pose),
        };
        let g = w.shape_gap(0, &body, 1.0);
        assert!((g.distance - 0.4).abs() < 1e-8, "{g:?}");
    }
}
