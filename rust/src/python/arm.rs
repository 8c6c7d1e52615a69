//! Bindings of the arm collision core: `CoreWorld`, `CoreRobot`, `CoreEnv`.
//!
//! Poses cross the seam as (4, 4) homogeneous matrices, geometries as
//! `(kind, params, vertices, triangles)` with kind in {"ball", "box",
//! "cylinder", "capsule", "mesh"} (params: radius; half extents; radius and
//! half height), spheres as (k, 4) rows `(x, y, z, r)`.

use std::sync::Arc;

use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2,
    PyReadonlyArray3, PyUntypedArrayMethods,
};
use parry3d_f64::math::Mat3;
use parry3d_f64::math::{Pose, Rotation, Vector};
use pyo3::prelude::*;
use rayon::prelude::*;

use super::{bad, detached, to_py_err, AnyGrid, CoreGrid};
use crate::arm::certify::{certify_segment, Certificate, CertifyOptions, Failure};
use crate::arm::check::{Env, Margins, Scratch, Verdict};
use crate::arm::kinematics::{Joint, JointKind, Kinematics};
use crate::arm::model::{Link, RobotModel};
use crate::arm::rrt::{rrt_connect, PlanOptions, PlanStatus};
use crate::arm::smooth::{certify_curve, CurveOptions, Spline};
use crate::arm::world::{Geometry, Obstacle, World, GRID};

/// A geometry as it crosses the seam.
type GeomSpec<'py> = (
    String,
    Vec<f64>,
    Option<PyReadonlyArray2<'py, f64>>,
    Option<PyReadonlyArray2<'py, i64>>,
);

fn pose_from(py: Python<'_>, name: &str, m: &[f64]) -> PyResult<Pose> {
    if m.len() != 16 || m.iter().any(|x| !x.is_finite()) {
        return Err(bad(py, format!("{name} must be a finite (4, 4) matrix")));
    }
    let r = Mat3::from_cols(
        Vector::new(m[0], m[4], m[8]),
        Vector::new(m[1], m[5], m[9]),
        Vector::new(m[2], m[6], m[10]),
    );
    let err = (r.transpose() * r - Mat3::IDENTITY)
        .to_cols_array()
        .iter()
        .fold(0.0f64, |a, x| a.max(x.abs()));
    if err > 1e-9 || r.determinant() < 0.0 {
        return Err(bad(
            py,
            format!("{name}: the rotation block is not a rotation (|RᵀR - I| = {err:.2e})"),
        ));
    }
    if m[12] != 0.0 || m[13] != 0.0 || m[14] != 0.0 || m[15] != 1.0 {
        return Err(bad(
            py,
            format!("{name}: the last row must be [0, 0, 0, 1]"),
        ));
    }
    let q = Rotation::from_mat3(&r).normalize();
    Ok(Pose::from_parts(Vector::new(m[3], m[7], m[11]), q))
}

fn pose_arg(py: Python<'_>, name: &str, m: &PyReadonlyArray2<'_, f64>) -> PyResult<Pose> {
    if m.shape() != [4, 4] {
        return Err(bad(
            py,
            format!("{name} must have shape (4, 4), got {:?}", m.shape()),
        ));
    }
    let v: Vec<f64> = m.as_array().iter().cloned().collect();
    pose_from(py, name, &v)
}

fn pose_to(p: &Pose) -> [f64; 16] {
    let r = Mat3::from_quat(p.rotation);
    let (c0, c1, c2) = (r.x_axis, r.y_axis, r.z_axis);
    let t = p.translation;
    [
        c0.x, c1.x, c2.x, t.x, c0.y, c1.y, c2.y, t.y, c0.z, c1.z, c2.z, t.z, 0.0, 0.0, 0.0, 1.0,
    ]
}

fn geometry(py: Python<'_>, where_: &str, g: &GeomSpec<'_>) -> PyResult<Geometry> {
    let (kind, p, v, f) = g;
    let need = |n: usize| -> PyResult<()> {
        if p.len() != n {
            return Err(bad(
                py,
                format!("{where_}: {kind} needs {n} parameters, got {}", p.len()),
            ));
        }
        Ok(())
    };
    Ok(match kind.as_str() {
        "ball" | "sphere" => {
            need(1)?;
            Geometry::Ball { radius: p[0] }
        }
        "box" => {
            need(3)?;
            Geometry::Cuboid { half_extents: Vector::new(p[0], p[1], p[2]) }
        }
        "cylinder" => {
            need(2)?;
            Geometry::Cylinder { radius: p[0], half_height: p[1] }
        }
        "capsule" => {
            need(2)?;
            Geometry::Capsule { radius: p[0], half_height: p[1] }
        }
        "mesh" | "surface" | "solid_mesh" => {
            let (Some(v), Some(f)) = (v, f) else {
                return Err(bad(py, format!("{where_}: a mesh needs vertices and triangles")));
            };
            if v.shape().len() != 2 || v.shape()[1] != 3 || f.shape()[1] != 3 {
                return Err(bad(py, format!("{where_}: vertices (N, 3) and triangles (M, 3) expected")));
            }
            let vertices = v.as_array().rows().into_iter().map(|r| Vector::new(r[0], r[1], r[2])).collect();
            let mut triangles = Vec::with_capacity(f.shape()[0]);
            for r in f.as_array().rows() {
                if r.iter().any(|&i| i < 0 || i > u32::MAX as i64) {
                    return Err(bad(py, format!("{where_}: triangle indices must be >= 0")));
                }
                triangles.push([r[0] as u32, r[1] as u32, r[2] as u32]);
            }
            let solid = match kind.as_str() {
                "surface" => Some(false),
                "solid_mesh" => Some(true),
                _ => None,
            };
            Geometry::Mesh { vertices, triangles, solid }
        }
        other => {
            return Err(bad(
                py,
                format!("{where_}: unknown geometry kind {other:?} (ball, box, cylinder, capsule, mesh, surface, solid_mesh)"),
            ))
        }
    })
}

/// The Rust world: exact distances to posed primitives, meshes and
/// optionally an occupancy grid. Immutable.
#[pyclass(frozen, module = "hevc_otpa._core", name = "CoreWorld")]
pub(super) struct CoreWorld {
    inner: Arc<World>,
}

#[pymethods]
impl CoreWorld {
    /// `obstacles`: list of `(name, kind, params, pose (4, 4), vertices, triangles)`.
    #[new]
    #[pyo3(signature = (obstacles, grid=None))]
    #[allow(clippy::type_complexity)]
    fn new(
        py: Python<'_>,
        obstacles: Vec<(
            String,
            String,
            Vec<f64>,
            PyReadonlyArray2<'_, f64>,
            Option<PyReadonlyArray2<'_, f64>>,
            Option<PyReadonlyArray2<'_, i64>>,
        )>,
        grid: Option<&CoreGrid>,
    ) -> PyResult<Self> {
        let mut parts = Vec::with_capacity(obstacles.len());
        for (i, (name, kind, params, pose, v, f)) in obstacles.into_iter().enumerate() {
            let where_ = format!("obstacle {i} ({name:?})");
            let g = geometry(py, &where_, &(kind, params, v, f))?;
            let p = pose_arg(py, &format!("{where_} pose"), &pose)?;
            parts.push((name, g, p, where_));
        }
        let obs = detached(py, move || {
            parts
                .into_iter()
                .map(|(name, g, p, w)| {
                    Obstacle::new(name, &g, p)
                        .map_err(|e| crate::error::invalid(format!("{w}: {e}")))
                })
                .collect::<Result<Vec<_>, _>>()
        })?
        .map_err(|e| to_py_err(py, e))?;
        let world = match grid.map(|g| g.inner.clone()) {
            None => World::new(obs),
            Some(AnyGrid::G3(g)) => World::with_grid(g, obs),
            Some(AnyGrid::G2(_)) => return Err(bad(py, "grid must be 3D for an arm world".into())),
        };
        Ok(Self {
            inner: Arc::new(world),
        })
    }

    /// Obstacle names, in index order.
    #[getter]
    fn names(&self) -> Vec<String> {
        self.inner
            .obstacles()
            .iter()
            .map(|o| o.name.clone())
            .collect()
    }

    /// True when the world includes a grid.
    #[getter]
    fn has_grid(&self) -> bool {
        self.inner.grid().is_some()
    }

    /// Signed distance (m) from (N, 3) points, capped at `cap`; nearest
    /// obstacle points (NaN beyond the cap) and the obstacle index (-1 for
    /// none, -2 for the grid).
    #[pyo3(signature = (points, cap=f64::INFINITY))]
    #[allow(clippy::type_complexity)]
    fn distance<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
        cap: f64,
    ) -> PyResult<(
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray1<i64>>,
    )> {
        if points.shape()[1] != 3 {
            return Err(bad(
                py,
                format!("points must have shape (N, 3), got {:?}", points.shape()),
            ));
        }
        let pts: Vec<Vector> = points
            .as_array()
            .rows()
            .into_iter()
            .map(|r| Vector::new(r[0], r[1], r[2]))
            .collect();
        if pts.iter().any(|p| !p.is_finite()) {
            return Err(bad(py, "points must be finite".into()));
        }
        if cap.is_nan() || cap < 0.0 {
            return Err(bad(py, format!("cap must be >= 0, got {cap}")));
        }
        let w = self.inner.clone();
        let res: Vec<_> = detached(py, move || {
            pts.par_iter()
                .map(|p| w.nearest(*p, cap, |_| false))
                .collect()
        })?;
        let n = res.len();
        let d: Vec<f64> = res.iter().map(|r| r.distance).collect();
        let mut near = Vec::with_capacity(3 * n);
        let mut idx = Vec::with_capacity(n);
        for r in &res {
            near.extend([r.point.x, r.point.y, r.point.z]);
            idx.push(if r.obstacle == GRID {
                -2
            } else if r.obstacle >= self.inner.obstacles().len() {
                -1
            } else {
                r.obstacle as i64
            });
        }
        Ok((
            d.into_pyarray(py),
            numpy::ndarray::Array2::from_shape_vec((n, 3), near)
                .expect("shape")
                .into_pyarray(py),
            idx.into_pyarray(py),
        ))
    }
}

/// The Rust robot collision model: kinematics, links (exact geometry and
/// covering spheres), self pairs, limits. Immutable.
#[pyclass(frozen, module = "hevc_otpa._core", name = "CoreRobot")]
pub(super) struct CoreRobot {
    inner: Arc<RobotModel>,
    frames: Vec<(usize, Pose)>,
}

/// A link as it crosses the seam: `(name, joint, shapes, spheres (k, 4))`
/// with shapes `(kind, params, placement (4, 4), vertices, triangles)`.
type LinkSpec<'py> = (
    String,
    usize,
    Vec<(
        String,
        Vec<f64>,
        PyReadonlyArray2<'py, f64>,
        Option<PyReadonlyArray2<'py, f64>>,
        Option<PyReadonlyArray2<'py, i64>>,
    )>,
    PyReadonlyArray2<'py, f64>,
);

#[pymethods]
impl CoreRobot {
    /// Joints `0..J` (0 = universe): `parents (J,)`, `placements (J, 4, 4)`,
    /// `kinds` ("universe", "revolute", "prismatic"), unit `axes (J, 3)`,
    /// `q_index (J,)`; `links`; `self_pairs` (link index pairs); limits;
    /// `frames`: `(parent joint, placement (4, 4))` for [`Self::frame_placements`].
    #[new]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        parents: Vec<usize>,
        placements: PyReadonlyArray3<'_, f64>,
        kinds: Vec<String>,
        axes: PyReadonlyArray2<'_, f64>,
        q_index: Vec<usize>,
        links: Vec<LinkSpec<'_>>,
        self_pairs: Vec<(usize, usize)>,
        lower: Vec<f64>,
        upper: Vec<f64>,
        frames: Vec<(usize, PyReadonlyArray2<'_, f64>)>,
    ) -> PyResult<Self> {
        let nj = parents.len();
        if placements.shape() != [nj, 4, 4]
            || axes.shape() != [nj, 3]
            || kinds.len() != nj
            || q_index.len() != nj
        {
            return Err(bad(py, format!("joint arrays must describe {nj} joints")));
        }
        let pl = placements.as_array();
        let ax = axes.as_array();
        let mut joints = Vec::with_capacity(nj);
        for j in 0..nj {
            let m: Vec<f64> = pl
                .slice(numpy::ndarray::s![j, .., ..])
                .iter()
                .cloned()
                .collect();
            let placement = pose_from(py, &format!("placements[{j}]"), &m)?;
            let a = Vector::new(ax[[j, 0]], ax[[j, 1]], ax[[j, 2]]);
            let kind = match (j, kinds[j].as_str()) {
                (0, _) => JointKind::Revolute(Vector::Z),
                (_, "revolute") => JointKind::Revolute(a),
                (_, "prismatic") => JointKind::Prismatic(a),
                (_, k) => {
                    return Err(bad(
                        py,
                        format!("joint {j}: kind {k:?} is not revolute or prismatic"),
                    ))
                }
            };
            joints.push(Joint {
                parent: if j == 0 { 0 } else { parents[j] },
                placement,
                kind,
                q_index: q_index[j],
            });
        }
        let kin = Kinematics::new(joints).map_err(|e| to_py_err(py, e))?;
        let mut built = Vec::with_capacity(links.len());
        for (name, joint, shapes, spheres) in links {
            let mut gs = Vec::with_capacity(shapes.len());
            for (k, (kind, params, placement, v, f)) in shapes.into_iter().enumerate() {
                let where_ = format!("link {name:?} shape {k}");
                let g = geometry(py, &where_, &(kind, params, v, f))?;
                let p = pose_arg(py, &format!("{where_} placement"), &placement)?;
                gs.push((g, p));
            }
            if spheres.shape().len() != 2 || (spheres.shape()[0] > 0 && spheres.shape()[1] != 4) {
                return Err(bad(
                    py,
                    format!("link {name:?}: spheres must have shape (k, 4)"),
                ));
            }
            let sp: Vec<(Vector, f64)> = spheres
                .as_array()
                .rows()
                .into_iter()
                .map(|r| (Vector::new(r[0], r[1], r[2]), r[3]))
                .collect();
            let link =
                detached(py, || Link::new(name, joint, &gs, sp))?.map_err(|e| to_py_err(py, e))?;
            built.push(link);
        }
        let model =
            RobotModel::new(kin, built, self_pairs, lower, upper).map_err(|e| to_py_err(py, e))?;
        let mut fr = Vec::with_capacity(frames.len());
        for (i, (j, m)) in frames.into_iter().enumerate() {
            if j >= model.kin.njoints() {
                return Err(bad(py, format!("frame {i}: parent joint {j} out of range")));
            }
            fr.push((j, pose_arg(py, &format!("frame {i}"), &m)?));
        }
        Ok(Self {
            inner: Arc::new(model),
            frames: fr,
        })
    }

    /// Number of configuration coordinates.
    #[getter]
    fn nq(&self) -> usize {
        self.inner.nq()
    }

    /// Link names, in index order.
    #[getter]
    fn link_names(&self) -> Vec<String> {
        self.inner.links.iter().map(|l| l.name.clone()).collect()
    }

    /// World placements (J, 4, 4) of every joint frame at `q`.
    fn joint_placements<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let q = qvec(py, &q, self.inner.nq(), "q")?;
        let mut poses = Vec::new();
        self.inner.kin.forward(&q, &mut poses);
        Ok(stack_poses(py, &poses))
    }

    /// World placements (F, 4, 4) of the frames given at construction.
    fn frame_placements<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let q = qvec(py, &q, self.inner.nq(), "q")?;
        let mut poses = Vec::new();
        self.inner.kin.forward(&q, &mut poses);
        let fr: Vec<Pose> = self.frames.iter().map(|(j, p)| poses[*j] * *p).collect();
        Ok(stack_poses(py, &fr))
    }

    /// Motion bounds (L, nq): `rho[l, i]` bounds the distance (m) from the
    /// origin of coordinate i's joint to any point of link l (1 for
    /// prismatic joints, 0 when the coordinate does not move the link).
    fn rho<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let (n, nq) = (self.inner.links.len(), self.inner.nq());
        let v: Vec<f64> = (0..n)
            .flat_map(|l| (0..nq).map(move |i| (l, i)))
            .map(|(l, i)| self.inner.rho(l, i))
            .collect();
        numpy::ndarray::Array2::from_shape_vec((n, nq), v)
            .expect("shape")
            .into_pyarray(py)
    }

    /// Link balls at the zero pose: (L, 4) rows of centre (joint frame) and radius; and reaches (L,).
    fn link_bounds<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>) {
        let n = self.inner.links.len();
        let mut b = Vec::with_capacity(4 * n);
        let mut r = Vec::with_capacity(n);
        for l in &self.inner.links {
            b.extend([l.ball.0.x, l.ball.0.y, l.ball.0.z, l.ball.1]);
            r.push(l.reach);
        }
        (
            numpy::ndarray::Array2::from_shape_vec((n, 4), b)
                .expect("shape")
                .into_pyarray(py),
            r.into_pyarray(py),
        )
    }
}

fn stack_poses<'py>(py: Python<'py>, poses: &[Pose]) -> Bound<'py, PyArray3<f64>> {
    let mut flat = Vec::with_capacity(16 * poses.len());
    for p in poses {
        flat.extend(pose_to(p));
    }
    numpy::ndarray::Array3::from_shape_vec((poses.len(), 4, 4), flat)
        .expect("shape")
        .into_pyarray(py)
}

fn qvec(
    py: Python<'_>,
    q: &PyReadonlyArray1<'_, f64>,
    nq: usize,
    name: &str,
) -> PyResult<Vec<f64>> {
    let v: Vec<f64> = q.as_array().iter().cloned().collect();
    if v.len() != nq {
        return Err(bad(
            py,
            format!("{name} must have {nq} entries, got {}", v.len()),
        ));
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err(bad(py, format!("{name} must be finite, got {v:?}")));
    }
    Ok(v)
}

fn qrows(
    py: Python<'_>,
    q: &PyReadonlyArray2<'_, f64>,
    nq: usize,
    name: &str,
) -> PyResult<Vec<Vec<f64>>> {
    if q.shape()[1] != nq {
        return Err(bad(
            py,
            format!("{name} must have shape (N, {nq}), got {:?}", q.shape()),
        ));
    }
    let rows: Vec<Vec<f64>> = q
        .as_array()
        .rows()
        .into_iter()
        .map(|r| r.to_vec())
        .collect();
    if rows.iter().flatten().any(|x| !x.is_finite()) {
        return Err(bad(py, format!("{name} must be finite")));
    }
    Ok(rows)
}

/// A robot in a world with its allowed contacts: the checks and certificates.
#[pyclass(frozen, module = "hevc_otpa._core", name = "CoreEnv")]
pub(super) struct CoreEnv {
    inner: Arc<Env>,
}

fn verdict_tuple(v: Verdict) -> (&'static str, i64, i64, f64) {
    let src = |s: usize| if s == GRID { -2 } else { s as i64 };
    match v {
        Verdict::Safe => ("safe", -1, -1, f64::INFINITY),
        Verdict::Limits(i) => ("limits", i as i64, -1, f64::NAN),
        Verdict::Collision {
            link,
            source,
            distance,
        } => ("collision", link as i64, src(source), distance),
        Verdict::SelfCollision { a, b, distance } => {
            ("self-collision", a as i64, b as i64, distance)
        }
    }
}

fn certificate_tuple(c: Certificate) -> (bool, &'static str, i64, i64, usize, f64) {
    let src = |s: usize| if s == GRID { -2 } else { s as i64 };
    let (why, a, b) = match c.failure {
        None => ("certified", -1, -1),
        Some(Failure::Limits) => ("limits", -1, -1),
        Some(Failure::Collision { link, source }) => ("collision", link as i64, src(source)),
        Some(Failure::SelfCollision { a, b }) => ("self-collision", a as i64, b as i64),
        Some(Failure::MinStep) => ("min-step", -1, -1),
        Some(Failure::MaxEvaluations) => ("max-evaluations", -1, -1),
    };
    (c.safe(), why, a, b, c.evaluations, c.t)
}

/// Batches smaller than this run on the calling thread.
const PAR_MIN: usize = 64;

thread_local! {
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::new(Scratch::default());
}

fn with_scratch<T>(f: impl FnOnce(&mut Scratch) -> T) -> T {
    SCRATCH.with(|s| f(&mut s.borrow_mut()))
}

fn check_cap(py: Python<'_>, cap: f64) -> PyResult<()> {
    if cap.is_nan() || cap <= 0.0 {
        return Err(bad(py, format!("cap must be > 0, got {cap}")));
    }
    Ok(())
}

fn margins(py: Python<'_>, world: f64, self_: f64) -> PyResult<Margins> {
    Margins::new(world, self_).map_err(|e| to_py_err(py, e))
}

fn options(
    py: Python<'_>,
    min_step: f64,
    max_evaluations: usize,
    band: f64,
) -> PyResult<CertifyOptions> {
    if !(min_step.is_finite() && min_step > 0.0) {
        return Err(bad(
            py,
            format!("min_step must be finite and > 0, got {min_step}"),
        ));
    }
    if !(band.is_finite() && band >= 0.0) {
        return Err(bad(py, format!("band must be finite and >= 0, got {band}")));
    }
    if max_evaluations < 2 {
        return Err(bad(
            py,
            format!("max_evaluations must be >= 2, got {max_evaluations}"),
        ));
    }
    Ok(CertifyOptions {
        min_step,
        max_evaluations,
        band,
    })
}

#[pymethods]
impl CoreEnv {
    /// `allowed`: (link index, obstacle index) contacts that are never
    /// reported; obstacle index -2 is the world's grid.
    #[new]
    #[pyo3(signature = (robot, world, allowed=Vec::new()))]
    fn new(
        py: Python<'_>,
        robot: &CoreRobot,
        world: &CoreWorld,
        allowed: Vec<(usize, i64)>,
    ) -> PyResult<Self> {
        let mut pairs = Vec::with_capacity(allowed.len());
        for (l, i) in allowed {
            let source = match i {
                -2 => GRID,
                i if i >= 0 => i as usize,
                _ => {
                    return Err(bad(
                        py,
                        format!("allowed contact ({l}, {i}): bad obstacle index"),
                    ))
                }
            };
            pairs.push((l, source));
        }
        let env = Env::new(robot.inner.clone(), world.inner.clone(), &pairs)
            .map_err(|e| to_py_err(py, e))?;
        Ok(Self {
            inner: Arc::new(env),
        })
    }

    /// Verdict at `q`: `(kind, a, b, distance)` with kind in {"safe",
    /// "limits", "collision", "self-collision"}; for a collision `a` is the
    /// link and `b` the obstacle (-2: grid), for a self-collision the links.
    #[pyo3(signature = (q, clearance=0.0, self_clearance=0.0))]
    fn check(
        &self,
        py: Python<'_>,
        q: PyReadonlyArray1<'_, f64>,
        clearance: f64,
        self_clearance: f64,
    ) -> PyResult<(&'static str, i64, i64, f64)> {
        let q = qvec(py, &q, self.inner.robot.nq(), "q")?;
        let m = margins(py, clearance, self_clearance)?;
        let env = self.inner.clone();
        let v = detached(py, move || with_scratch(|s| env.check(&q, &m, s)))?;
        Ok(verdict_tuple(v))
    }

    /// True per row of `qs` (N, nq) where the configuration is safe; rayon.
    #[pyo3(signature = (qs, clearance=0.0, self_clearance=0.0))]
    fn check_many<'py>(
        &self,
        py: Python<'py>,
        qs: PyReadonlyArray2<'py, f64>,
        clearance: f64,
        self_clearance: f64,
    ) -> PyResult<Bound<'py, PyArray1<bool>>> {
        let rows = qrows(py, &qs, self.inner.robot.nq(), "qs")?;
        let m = margins(py, clearance, self_clearance)?;
        let env = self.inner.clone();
        // rayon pays off only for larger batches
        let check = |q: &Vec<f64>| with_scratch(|s| env.check(q, &m, s) == Verdict::Safe);
        let out: Vec<bool> = detached(py, || {
            if rows.len() >= PAR_MIN {
                rows.par_iter().map(check).collect()
            } else {
                rows.iter().map(check).collect()
            }
        })?;
        Ok(out.into_pyarray(py))
    }

    /// Exact per-link clearance (L,) to the world capped at `cap` (m), the
    /// witness points fixed to the links (L, 3) and the gradients (L, nq).
    #[pyo3(signature = (q, cap=1.0))]
    #[allow(clippy::type_complexity)]
    fn link_clearances<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray1<'py, f64>,
        cap: f64,
    ) -> PyResult<(
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<f64>>,
    )> {
        let nq = self.inner.robot.nq();
        let q = qvec(py, &q, nq, "q")?;
        check_cap(py, cap)?;
        let env = self.inner.clone();
        let (res, grads) = detached(py, move || {
            with_scratch(|s| {
                let res = env.link_clearances(&q, cap, s);
                let mut grads = vec![0.0; res.len() * nq];
                for (l, b) in res.iter().enumerate() {
                    env.gradient(l, b, s, &mut grads[l * nq..(l + 1) * nq]);
                }
                (res, grads)
            })
        })?;
        let n = res.len();
        let d: Vec<f64> = res.iter().map(|b| b.value).collect();
        let pts: Vec<f64> = res
            .iter()
            .flat_map(|b| [b.body_point.x, b.body_point.y, b.body_point.z])
            .collect();
        let a2 = |v: Vec<f64>, c: usize| {
            numpy::ndarray::Array2::from_shape_vec((n, c), v)
                .expect("shape")
                .into_pyarray(py)
        };
        Ok((d.into_pyarray(py), a2(pts, 3), a2(grads, nq)))
    }

    /// [`Self::link_clearances`] at every row of `qs` (T, nq), in parallel:
    /// values (T, L) and gradients (T, L, nq).
    #[pyo3(signature = (qs, cap=1.0))]
    #[allow(clippy::type_complexity)]
    fn link_clearances_many<'py>(
        &self,
        py: Python<'py>,
        qs: PyReadonlyArray2<'py, f64>,
        cap: f64,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray3<f64>>)> {
        let nq = self.inner.robot.nq();
        let rows = qrows(py, &qs, nq, "qs")?;
        check_cap(py, cap)?;
        let nl = self.inner.robot.links.len();
        let env = self.inner.clone();
        let res: Vec<(Vec<f64>, Vec<f64>)> = detached(py, move || {
            rows.par_iter()
                .map(|q| {
                    with_scratch(|s| {
                        let res = env.link_clearances(q, cap, s);
                        let mut g = vec![0.0; nl * nq];
                        for (l, b) in res.iter().enumerate() {
                            env.gradient(l, b, s, &mut g[l * nq..(l + 1) * nq]);
                        }
                        (res.iter().map(|b| b.value).collect(), g)
                    })
                })
                .collect()
        })?;
        let t = res.len();
        let mut d = Vec::with_capacity(t * nl);
        let mut g = Vec::with_capacity(t * nl * nq);
        for (a, b) in res {
            d.extend(a);
            g.extend(b);
        }
        Ok((
            numpy::ndarray::Array2::from_shape_vec((t, nl), d)
                .expect("shape")
                .into_pyarray(py),
            numpy::ndarray::Array3::from_shape_vec((t, nl, nq), g)
                .expect("shape")
                .into_pyarray(py),
        ))
    }

    /// Exact minimum clearance to the world (m, capped at `cap`), its
    /// gradient (nq,) and the link attaining it (-1 if none within the cap).
    #[pyo3(signature = (q, cap=1.0))]
    fn clearance<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray1<'py, f64>,
        cap: f64,
    ) -> PyResult<(f64, Bound<'py, PyArray1<f64>>, i64)> {
        let nq = self.inner.robot.nq();
        let q = qvec(py, &q, nq, "q")?;
        check_cap(py, cap)?;
        let env = self.inner.clone();
        let (b, l, g) = detached(py, move || {
            with_scratch(|s| {
                let (b, l) = env.min_clearance(&q, cap, s);
                let mut g = vec![0.0; nq];
                if l != usize::MAX {
                    env.gradient(l, &b, s, &mut g);
                }
                (b, l, g)
            })
        })?;
        Ok((
            b.value,
            g.into_pyarray(py),
            if l == usize::MAX { -1 } else { l as i64 },
        ))
    }

    /// Exact minimum clearance (N,) at each row of `qs`, capped (rayon).
    #[pyo3(signature = (qs, cap=1.0))]
    fn clearance_many<'py>(
        &self,
        py: Python<'py>,
        qs: PyReadonlyArray2<'py, f64>,
        cap: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let rows = qrows(py, &qs, self.inner.robot.nq(), "qs")?;
        check_cap(py, cap)?;
        let env = self.inner.clone();
        let out: Vec<f64> = detached(py, move || {
            rows.par_iter()
                .map(|q| with_scratch(|s| env.min_clearance(q, cap, s).0.value))
                .collect()
        })?;
        Ok(out.into_pyarray(py))
    }

    /// Exact minimum clearance over all rows of `qs` (m, capped at `cap`) and
    /// the row attaining it: rows are visited with the running minimum as
    /// their cap, so rows that cannot be the minimum cost only ball tests.
    #[pyo3(signature = (qs, cap=1.0))]
    fn min_clearance_over(
        &self,
        py: Python<'_>,
        qs: PyReadonlyArray2<'_, f64>,
        cap: f64,
    ) -> PyResult<(f64, i64)> {
        let rows = qrows(py, &qs, self.inner.robot.nq(), "qs")?;
        check_cap(py, cap)?;
        let env = self.inner.clone();
        let (v, k) = detached(py, move || {
            with_scratch(|s| {
                let mut best = (cap, -1i64);
                for (k, q) in rows.iter().enumerate() {
                    let (b, _) = env.min_clearance(q, best.0, s);
                    if b.value < best.0 {
                        best = (b.value, k as i64);
                    }
                }
                best
            })
        })?;
        Ok((v, k))
    }

    /// Exact distance (P,) between the links of each self pair at `q`, capped (m).
    #[pyo3(signature = (q, cap=1.0))]
    fn pair_clearances<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray1<'py, f64>,
        cap: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = qvec(py, &q, self.inner.robot.nq(), "q")?;
        check_cap(py, cap)?;
        let env = self.inner.clone();
        let out: Vec<f64> = detached(py, move || {
            with_scratch(|s| {
                env.forward(&q, s);
                (0..env.robot.self_pairs.len())
                    .map(|k| env.pair_bound(k, s, cap, cap))
                    .collect()
            })
        })?;
        Ok(out.into_pyarray(py))
    }

    /// The self pairs (P, 2) as link indices.
    #[getter]
    fn self_pairs(&self) -> Vec<(usize, usize)> {
        self.inner.robot.self_pairs.clone()
    }

    /// Certify the segment `q_a → q_b`: `(safe, reason, a, b, evaluations, t)`.
    #[pyo3(signature = (q_a, q_b, clearance=0.0, self_clearance=0.0, min_step=1e-4, max_evaluations=20000, band=0.01))]
    #[allow(clippy::too_many_arguments)]
    fn certify(
        &self,
        py: Python<'_>,
        q_a: PyReadonlyArray1<'_, f64>,
        q_b: PyReadonlyArray1<'_, f64>,
        clearance: f64,
        self_clearance: f64,
        min_step: f64,
        max_evaluations: usize,
        band: f64,
    ) -> PyResult<(bool, &'static str, i64, i64, usize, f64)> {
        let nq = self.inner.robot.nq();
        let qa = qvec(py, &q_a, nq, "q_a")?;
        let qb = qvec(py, &q_b, nq, "q_b")?;
        let m = margins(py, clearance, self_clearance)?;
        let o = options(py, min_step, max_evaluations, band)?;
        let env = self.inner.clone();
        let c = detached(py, move || {
            with_scratch(|s| certify_segment(&env, &qa, &qb, &m, &o, s))
        })?
        .map_err(|e| to_py_err(py, e))?;
        Ok(certificate_tuple(c))
    }

    /// RRT-Connect with certified edges and certified shortcutting:
    /// `(status, path (K, nq), stats)`; status in {"solved", "invalid-start",
    /// "invalid-goal", "timeout", "max-iterations"}.
    #[pyo3(signature = (q_start, q_goal, clearance=0.0, self_clearance=0.0, range=0.6, timeout=1.0, max_iterations=200_000, seed=1, shortcuts=24, simplify=true, band=0.01))]
    #[allow(clippy::too_many_arguments, clippy::type_complexity)]
    fn plan<'py>(
        &self,
        py: Python<'py>,
        q_start: PyReadonlyArray1<'py, f64>,
        q_goal: PyReadonlyArray1<'py, f64>,
        clearance: f64,
        self_clearance: f64,
        range: f64,
        timeout: f64,
        max_iterations: usize,
        seed: u64,
        shortcuts: usize,
        simplify: bool,
        band: f64,
    ) -> PyResult<(
        &'static str,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, pyo3::types::PyDict>,
    )> {
        let nq = self.inner.robot.nq();
        let qa = qvec(py, &q_start, nq, "q_start")?;
        let qb = qvec(py, &q_goal, nq, "q_goal")?;
        let m = margins(py, clearance, self_clearance)?;
        let certify = options(py, 1e-4, 20_000, band)?;
        let opts = PlanOptions {
            range,
            timeout,
            max_iterations,
            seed,
            shortcuts,
            simplify,
            certify,
        };
        let env = self.inner.clone();
        let plan = detached(py, move || rrt_connect(&env, &qa, &qb, &m, &opts))?
            .map_err(|e| to_py_err(py, e))?;
        let status = match plan.status {
            PlanStatus::Solved => "solved",
            PlanStatus::InvalidStart(_) => "invalid-start",
            PlanStatus::InvalidGoal(_) => "invalid-goal",
            PlanStatus::Timeout => "timeout",
            PlanStatus::MaxIterations => "max-iterations",
        };
        let k = plan.path.len();
        let flat: Vec<f64> = plan.path.into_iter().flatten().collect();
        let path = numpy::ndarray::Array2::from_shape_vec((k, nq), flat)
            .expect("shape")
            .into_pyarray(py);
        let stats = pyo3::types::PyDict::new(py);
        stats.set_item("raw_waypoints", plan.raw_waypoints)?;
        stats.set_item("iterations", plan.iterations)?;
        stats.set_item("nodes", plan.nodes)?;
        stats.set_item("certificates", plan.certificates)?;
        stats.set_item("checks", plan.checks)?;
        stats.set_item("evaluations", plan.evaluations)?;
        stats.set_item("search_s", plan.search_s)?;
        stats.set_item("simplify_s", plan.simplify_s)?;
        Ok((status, path, stats))
    }

    /// Certify every point of the uniform cubic B-spline with control points
    /// `control` (n + 3, nq) over s ∈ [0, `length`] by a chord cover
    /// (`crate::arm::smooth::certify_curve`), chords in parallel:
    /// `(safe, chords, max_deviation, failed_at, failed_end, reason)`.
    #[pyo3(signature = (control, length, clearance=0.0, self_clearance=0.0, max_deviation=0.003, max_split=4, min_step=1e-4, max_evaluations=20000, band=0.01))]
    #[allow(clippy::too_many_arguments, clippy::type_complexity)]
    fn certify_bspline(
        &self,
        py: Python<'_>,
        control: PyReadonlyArray2<'_, f64>,
        length: f64,
        clearance: f64,
        self_clearance: f64,
        max_deviation: f64,
        max_split: u32,
        min_step: f64,
        max_evaluations: usize,
        band: f64,
    ) -> PyResult<(bool, usize, f64, Option<f64>, Option<f64>, &'static str)> {
        let nq = self.inner.robot.nq();
        let c: Vec<f64> = qrows(py, &control, nq, "control")?.concat();
        let m = margins(py, clearance, self_clearance)?;
        let o = CurveOptions {
            max_deviation,
            max_split,
            segment: options(py, min_step, max_evaluations, band)?,
        };
        let env = self.inner.clone();
        let cert = detached(py, move || {
            let sp = Spline::new(&c, nq, length)?;
            certify_curve(&env, &sp, &m, &o)
        })?
        .map_err(|e| to_py_err(py, e))?;
        let (a, b, why) = match cert.failed {
            None => (None, None, "certified"),
            Some((a, b, f)) => (
                Some(a),
                Some(b),
                match f {
                    None => "failed",
                    Some(Failure::Limits) => "joint limits",
                    Some(Failure::Collision { .. }) => "collision",
                    Some(Failure::SelfCollision { .. }) => "self-collision",
                    Some(Failure::MinStep) => "min-step",
                    Some(Failure::MaxEvaluations) => "max-evaluations",
                },
            ),
        };
        Ok((cert.safe, cert.chords, cert.max_deviation, a, b, why))
    }

    /// Certify many segments `qa[k] → qb[k]` (rayon): (safe (N,), evaluations (N,)).
    #[pyo3(signature = (qa, qb, clearance=0.0, self_clearance=0.0, min_step=1e-4, max_evaluations=20000, band=0.01))]
    #[allow(clippy::too_many_arguments, clippy::type_complexity)]
    fn certify_many<'py>(
        &self,
        py: Python<'py>,
        qa: PyReadonlyArray2<'py, f64>,
        qb: PyReadonlyArray2<'py, f64>,
        clearance: f64,
        self_clearance: f64,
        min_step: f64,
        max_evaluations: usize,
        band: f64,
    ) -> PyResult<(Bound<'py, PyArray1<bool>>, Bound<'py, PyArray1<u64>>)> {
        let nq = self.inner.robot.nq();
        let a = qrows(py, &qa, nq, "qa")?;
        let b = qrows(py, &qb, nq, "qb")?;
        if a.len() != b.len() {
            return Err(bad(
                py,
                format!(
                    "qa and qb must have the same rows, got {} and {}",
                    a.len(),
                    b.len()
                ),
            ));
        }
        let m = margins(py, clearance, self_clearance)?;
        let o = options(py, min_step, max_evaluations, band)?;
        let env = self.inner.clone();
        let res: Vec<Result<Certificate, crate::Error>> = detached(py, move || {
            a.par_iter()
                .zip(b.par_iter())
                .map(|(x, y)| with_scratch(|s| certify_segment(&env, x, y, &m, &o, s)))
                .collect()
        })?;
        let mut safe = Vec::with_capacity(res.len());
        let mut ev = Vec::with_capacity(res.len());
        for r in res {
            let c = r.map_err(|e| to_py_err(py, e))?;
            safe.push(c.safe());
            ev.push(c.evaluations as u64);
        }
        Ok((safe.into_pyarray(py), ev.into_pyarray(py)))
    }
}
