//! The robot's collision model: its links' exact geometry (the URDF
//! collision shapes and meshes), the fitted spheres that cover each link, the
//! self-collision pairs and the motion bounds the certificates use.
//!
//! Rule (used by [`crate::arm::check`] and [`crate::arm::certify`]): a link
//! is first tested through a ball around it, then through its spheres (both
//! contain the link, so their distances bound the link's from below); only
//! when those bounds fall below the margin is the exact geometry measured
//! (parry, see [`crate::arm::world`]). The spheres therefore only speed
//! things up: a verdict is always decided on the exact geometry's distance,
//! minus [`crate::arm::world::GAP_SLACK`].

use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::math::{Pose, Vector};

use crate::arm::kinematics::Kinematics;
use crate::arm::world::{Geometry, PosedShape};
use crate::error::{invalid, Result};

/// Bulge tolerance (m) and piece budget of a link mesh's convex cover.
const COVER_TOL: f64 = 0.001;
const COVER_MAX: usize = 48;

/// One collision shape of a link.
#[derive(Clone)]
pub struct LinkShape {
    /// Placement of the parry shape in the link's joint frame (geometry
    /// placement · frame fix).
    pub local: Pose,
    /// The shape.
    pub shape: PosedShape,
    /// Local AABB of the shape in the joint frame.
    aabb_local: Aabb,
    /// For a mesh: convex pieces covering its surface (in the shape's own
    /// frame), a fast lower bound on its distances; empty for primitives.
    pub pieces: Vec<Piece>,
    /// Groups of consecutive (neighbouring) pieces: enclosing sphere (centre,
    /// radius) and the range of `pieces`.
    pub groups: Vec<(Vector, f64, std::ops::Range<usize>)>,
}

/// Pieces per group in [`LinkShape::groups`].
const GROUP: usize = 6;

/// Enclosing spheres of runs of `GROUP` consecutive pieces (the cover emits
/// them in the order of its spatial splits, so a run is compact).
fn group_pieces(pieces: &[Piece]) -> Vec<(Vector, f64, std::ops::Range<usize>)> {
    (0..pieces.len())
        .step_by(GROUP)
        .map(|a| {
            let b = (a + GROUP).min(pieces.len());
            let run = &pieces[a..b];
            let c = run.iter().map(|p| p.centre).sum::<Vector>() / run.len() as f64;
            let r = run
                .iter()
                .map(|p| (p.centre - c).length() + p.radius)
                .fold(0.0, f64::max);
            (c, r * (1.0 + 1e-12) + 1e-12, a..b)
        })
        .collect()
}

/// A convex piece of a mesh's cover: the hull of a patch of its triangles.
#[derive(Clone)]
pub struct Piece {
    /// The hull (a parry convex polyhedron or a single triangle).
    pub shape: PosedShape,
    /// Bounding sphere (centre in the mesh's frame, radius).
    pub centre: Vector,
    /// See `centre`.
    pub radius: f64,
}

/// Convex pieces whose union covers every triangle of a mesh: the triangles
/// are split (median of their centroids along the longest axis) until the
/// hull of each patch bulges at most `tol` m beyond the mesh (measured at the
/// hull faces' centroids and edge midpoints) or `max` pieces are made. Each
/// hull contains its patch, so a distance to the pieces is a lower bound on
/// the distance to the mesh's surface; `tol` only sets how tight.
pub fn convex_cover(
    vertices: &[Vector],
    triangles: &[[u32; 3]],
    tol: f64,
    max: usize,
) -> Vec<Piece> {
    use parry3d_f64::query::PointQuery;
    use parry3d_f64::shape::{ConvexPolyhedron, SharedShape, TriMesh, Triangle};
    use parry3d_f64::transformation::convex_hull;

    let Ok(mesh) = TriMesh::new(vertices.to_vec(), triangles.to_vec()) else {
        return Vec::new();
    };
    let centroid = |t: &[u32; 3]| {
        (vertices[t[0] as usize] + vertices[t[1] as usize] + vertices[t[2] as usize]) / 3.0
    };
    let piece = |shape: SharedShape, pts: &[Vector]| {
        let mut lo = Vector::splat(f64::INFINITY);
        let mut hi = Vector::splat(f64::NEG_INFINITY);
        for p in pts {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        let centre = (lo + hi) * 0.5;
        let radius = pts
            .iter()
            .map(|p| (*p - centre).length())
            .fold(0.0, f64::max)
            * (1.0 + 1e-12);
        Piece {
            shape: PosedShape {
                shape,
                fix: Pose::IDENTITY,
                solid: true,
                reference: pts[0],
            },
            centre,
            radius: radius + 1e-12,
        }
    };
    let mut out = Vec::new();
    let mut todo: Vec<Vec<usize>> = vec![(0..triangles.len()).collect()];
    while let Some(patch) = todo.pop() {
        let mut pts: Vec<Vector> = patch
            .iter()
            .flat_map(|&t| triangles[t].iter().map(|&v| vertices[v as usize]))
            .collect();
        pts.sort_by(|a, b| {
            a.to_array()
                .partial_cmp(&b.to_array())
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        pts.dedup();
        if patch.len() == 1 {
            let t = &triangles[patch[0]];
            let tri = Triangle::new(
                vertices[t[0] as usize],
                vertices[t[1] as usize],
                vertices[t[2] as usize],
            );
            out.push(piece(SharedShape::new(tri), &pts));
            continue;
        }
        let hull = ConvexPolyhedron::from_convex_hull(&pts);
        let fits = hull.is_some() && out.len() + todo.len() + 1 >= max || {
            // bulge: how far the hull's faces stand off the mesh
            let (hv, hf) = convex_hull(&pts);
            hull.is_some()
                && hf.iter().all(|f| {
                    let (a, b, c) = (hv[f[0] as usize], hv[f[1] as usize], hv[f[2] as usize]);
                    [
                        (a + b + c) / 3.0,
                        (a + b) * 0.5,
                        (b + c) * 0.5,
                        (c + a) * 0.5,
                    ]
                    .iter()
                    .all(|p| mesh.distance_to_local_point(*p, false) <= tol)
                })
        };
        if fits {
            let hull = hull.expect("checked");
            out.push(piece(SharedShape::new(hull), &pts));
            continue;
        }
        // split at the median centroid along the longest axis
        let cs: Vec<Vector> = patch.iter().map(|&t| centroid(&triangles[t])).collect();
        let (mut lo, mut hi) = (cs[0], cs[0]);
        for c in &cs {
            lo = lo.min(*c);
            hi = hi.max(*c);
        }
        let ext = hi - lo;
        let axis = if ext.x >= ext.y && ext.x >= ext.z {
            0
        } else if ext.y >= ext.z {
            1
        } else {
            2
        };
        let mut idx: Vec<usize> = (0..patch.len()).collect();
        idx.sort_by(|&a, &b| {
            cs[a][axis]
                .partial_cmp(&cs[b][axis])
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        let half = idx.len() / 2;
        todo.push(idx[..half].iter().map(|&k| patch[k]).collect());
        todo.push(idx[half..].iter().map(|&k| patch[k]).collect());
    }
    out
}

/// A link: the collision bodies that move with one joint.
#[derive(Clone)]
pub struct Link {
    /// Name (URDF link), used by the allowed-contact lists.
    pub name: String,
    /// The joint it moves with (0: the fixed base).
    pub joint: usize,
    /// Exact geometry.
    pub shapes: Vec<LinkShape>,
    /// Covering spheres: centres in the joint frame (m) and radii (m).
    pub spheres: Vec<(Vector, f64)>,
    /// A ball (joint frame) containing the geometry and every sphere.
    pub ball: (Vector, f64),
    /// Largest distance from the joint origin to a point of the geometry or
    /// to a sphere centre (m).
    pub reach: f64,
    /// Corners (joint frame) of a box holding the geometry, the sphere
    /// centres and the ball centre: every point whose motion bounds a
    /// distance of this link lies in it.
    pub corners: [Vector; 8],
}

impl Link {
    /// A link of `shapes` (each a geometry and its placement in the joint
    /// frame) and covering `spheres` (joint frame).
    pub fn new(
        name: impl Into<String>,
        joint: usize,
        shapes: &[(Geometry, Pose)],
        spheres: Vec<(Vector, f64)>,
    ) -> Result<Self> {
        let name = name.into();
        let mut out = Vec::with_capacity(shapes.len());
        // points that bound the link: geometry AABB corners, sphere extents
        let mut pts: Vec<(Vector, f64)> = Vec::new();
        let mut reach: f64 = 0.0;
        for (g, placement) in shapes {
            let shape = g
                .to_shape()
                .map_err(|e| invalid(format!("link {name:?}: {e}")))?;
            let local = *placement * shape.fix;
            let aabb_local = shape.shape.compute_aabb(&local);
            // exact reach: vertices for meshes, a bounding sphere for primitives
            match g {
                Geometry::Mesh { vertices, .. } => {
                    for v in vertices {
                        let p = placement.transform_point(*v);
                        reach = reach.max(p.length());
                        pts.push((p, 0.0));
                    }
                }
                _ => {
                    let bs = shape.shape.compute_bounding_sphere(&local);
                    reach = reach.max(bs.center.length() + bs.radius);
                    pts.push((bs.center, bs.radius));
                }
            }
            let pieces = match g {
                Geometry::Mesh {
                    vertices,
                    triangles,
                    ..
                } => convex_cover(vertices, triangles, COVER_TOL, COVER_MAX),
                _ => Vec::new(),
            };
            let groups = group_pieces(&pieces);
            out.push(LinkShape {
                local,
                shape,
                aabb_local,
                pieces,
                groups,
            });
        }
        let geometry_pts = pts.clone();
        for (i, (c, r)) in spheres.iter().enumerate() {
            if !(c.is_finite() && r.is_finite() && *r >= 0.0) {
                return Err(invalid(format!(
                    "link {name:?}: sphere {i} ({c}, {r}) is invalid"
                )));
            }
            reach = reach.max(c.length());
            pts.push((*c, *r));
        }
        let ball = if pts.is_empty() {
            (Vector::ZERO, 0.0)
        } else {
            let mut lo = Vector::splat(f64::INFINITY);
            let mut hi = Vector::splat(f64::NEG_INFINITY);
            for (c, r) in &pts {
                lo = lo.min(*c - Vector::splat(*r));
                hi = hi.max(*c + Vector::splat(*r));
            }
            let centre = (lo + hi) * 0.5;
            let radius = pts
                .iter()
                .map(|(c, r)| (*c - centre).length() + r)
                .fold(0.0, f64::max);
            (centre, radius * (1.0 + 1e-12) + 1e-12)
        };
        // the moving points: geometry (a primitive by its bounding sphere),
        // sphere centres, the ball centre
        let mut lo = ball.0;
        let mut hi = ball.0;
        let centres = spheres.iter().map(|(c, _)| (*c, 0.0));
        for (c, r) in geometry_pts.iter().copied().chain(centres) {
            lo = lo.min(c - Vector::splat(r));
            hi = hi.max(c + Vector::splat(r));
        }
        let corners = std::array::from_fn(|k| {
            Vector::new(
                if k & 1 == 0 { lo.x } else { hi.x },
                if k & 2 == 0 { lo.y } else { hi.y },
                if k & 4 == 0 { lo.z } else { hi.z },
            )
        });
        Ok(Self {
            name,
            joint,
            shapes: out,
            spheres,
            ball,
            reach,
            corners,
        })
    }

    /// World AABB of shape `k` at the link's joint placement `joint_pose`.
    pub fn shape_aabb(&self, k: usize, joint_pose: &Pose) -> Aabb {
        let s = &self.shapes[k];
        // transform the local box (cheaper than recomputing a mesh's)
        s.aabb_local.transform_by(joint_pose)
    }
}

/// The robot's collision model (immutable).
#[derive(Clone)]
pub struct RobotModel {
    /// Kinematics.
    pub kin: Kinematics,
    /// Links with geometry.
    pub links: Vec<Link>,
    /// Link pairs checked for self-collision.
    pub self_pairs: Vec<(usize, usize)>,
    /// Position limits (rad or m).
    pub lower: Vec<f64>,
    /// See `lower`.
    pub upper: Vec<f64>,
    /// `rho[l * nq + i]`: bound (m) on the distance from the origin of the
    /// joint of coordinate `i` to any point of link `l`, over all
    /// configurations, when that joint moves link `l`; 1 for prismatic
    /// joints; 0 when it does not move the link.
    rho: Vec<f64>,
    /// `joint_of[i]`: the joint of coordinate `i`.
    joint_of: Vec<usize>,
    /// `moves[l * nq + i]`: coordinate `i` moves link `l`.
    moves: Vec<bool>,
}

impl RobotModel {
    /// Builds the model; `self_pairs` index `links`.
    pub fn new(
        kin: Kinematics,
        links: Vec<Link>,
        self_pairs: Vec<(usize, usize)>,
        lower: Vec<f64>,
        upper: Vec<f64>,
    ) -> Result<Self> {
        let nq = kin.nq();
        if lower.len() != nq || upper.len() != nq {
            return Err(invalid(format!(
                "limits must have {nq} entries, got {} and {}",
                lower.len(),
                upper.len()
            )));
        }
        for i in 0..nq {
            if lower[i].is_nan() || upper[i].is_nan() || lower[i] > upper[i] {
                return Err(invalid(format!(
                    "limits of coordinate {i} are invalid: [{}, {}]",
                    lower[i], upper[i]
                )));
            }
        }
        for l in &links {
            if l.joint >= kin.njoints() {
                return Err(invalid(format!(
                    "link {:?} moves with joint {} but the tree has {} joints",
                    l.name,
                    l.joint,
                    kin.njoints()
                )));
            }
        }
        for &(a, b) in &self_pairs {
            if a >= links.len() || b >= links.len() || a == b {
                return Err(invalid(format!("self pair ({a}, {b}) is invalid")));
            }
        }
        let mut joint_of = vec![0; nq];
        for (j, jt) in kin.joints().iter().enumerate().skip(1) {
            joint_of[jt.q_index] = j;
        }
        // travel of each joint's frame origin caused by its own motion
        let travel: Vec<f64> = (0..kin.njoints())
            .map(|j| {
                if j == 0 || kin.is_revolute(j) {
                    0.0
                } else {
                    let i = kin.joints()[j].q_index;
                    lower[i].abs().max(upper[i].abs())
                }
            })
            .collect();
        let mut rho = vec![0.0; links.len() * nq];
        let mut moves = vec![false; links.len() * nq];
        for (l, link) in links.iter().enumerate() {
            let chain = kin.supports(link.joint);
            // walk from the link's joint back to the root, accumulating the
            // offsets between consecutive joint origins
            let mut acc = link.reach;
            for (pos, &j) in chain.iter().enumerate().rev() {
                let i = kin.joints()[j].q_index;
                moves[l * nq + i] = true;
                rho[l * nq + i] = if kin.is_revolute(j) { acc } else { 1.0 };
                let _ = pos;
                acc += kin.joints()[j].placement.translation.length() + travel[j];
            }
        }
        Ok(Self {
            kin,
            links,
            self_pairs,
            lower,
            upper,
            rho,
            joint_of,
            moves,
        })
    }

    /// Configuration dimension.
    pub fn nq(&self) -> usize {
        self.kin.nq()
    }

    /// See the field docs of `rho`.
    #[inline]
    pub fn rho(&self, l: usize, i: usize) -> f64 {
        self.rho[l * self.nq() + i]
    }

    /// True when coordinate `i` moves link `l`.
    #[inline]
    pub fn moves(&self, l: usize, i: usize) -> bool {
        self.moves[l * self.nq() + i]
    }

    /// The joint of coordinate `i`.
    #[inline]
    pub fn joint_of(&self, i: usize) -> usize {
        self.joint_of[i]
    }

    /// True when `q` lies within the position limits (and is finite).
    pub fn within_limits(&self, q: &[f64]) -> bool {
        q.iter()
            .zip(self.lower.iter().zip(&self.upper))
            .all(|(x, (lo, hi))| *x >= *lo && *x <= *hi)
    }
}
