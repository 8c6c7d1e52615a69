//! The pyo3 seam: numpy arrays in and out, the GIL released around every
//! transform and search, core errors mapped to the Python exception
//! hierarchy of `hevc_otpa.errors` in one place ([`to_py_err`]), and panics
//! caught before they reach Python.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::{Arc, Mutex, OnceLock};

use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayDyn, PyArrayMethods, PyReadonlyArray2,
    PyReadonlyArrayDyn, PyUntypedArrayMethods,
};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use rayon::prelude::*;

mod arm;
mod smooth;

use crate::certify::{certify_path, line_of_sight_world, rounding_margin, Certifier};
use crate::clearance::{point_clearance, segment_clearance};
use crate::error::Error;
use crate::grid::Grid;
use crate::los::point_valid_zero;
use crate::search::hevc::{hevc, Lattice, Weights};
use crate::search::hybrid_astar::{hybrid_astar, HybridConfig, HybridQuery};
use crate::search::visgraph::{visgraph, VisGraph};
use crate::search::{
    astar::astar, check_endpoint, theta::theta_star, theta::Variant, Limits, Plan, Query, Workspace,
};

/// (D per point, nearest obstacle point per point).
type DistAndNearest<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray2<f64>>);

/// Maps a core error to the matching `hevc_otpa.errors` exception.
fn to_py_err(py: Python<'_>, e: Error) -> PyErr {
    let (cls, msg) = match &e {
        Error::InvalidInput(m) => ("InvalidInputError", m.clone()),
        Error::NoPath(_) => ("NoPathError", e.to_string()),
        Error::LimitReached(_) => ("SearchLimitError", e.to_string()),
    };
    match py.import("hevc_otpa.errors").and_then(|m| m.getattr(cls)) {
        Ok(t) => PyErr::from_type(t.cast_into().expect("exception class"), msg),
        Err(err) => err,
    }
}

/// Runs `f` without the GIL, turning a panic into a Python `RuntimeError`.
fn detached<T: Send>(py: Python<'_>, f: impl FnOnce() -> T + Send) -> PyResult<T> {
    py.detach(|| catch_unwind(AssertUnwindSafe(f)))
        .map_err(|p| {
            let msg = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown".into());
            PyRuntimeError::new_err(format!(
                "internal error in hevc_otpa core (please report): {msg}"
            ))
        })
}

fn bad(py: Python<'_>, msg: String) -> PyErr {
    to_py_err(py, Error::InvalidInput(msg))
}

#[derive(Clone)]
enum AnyGrid {
    G2(Arc<Grid<2>>),
    G3(Arc<Grid<3>>),
}

/// The Rust side of `OccupancyGrid`: immutable, shareable across threads,
/// with the per-grid planner data (HEVC lattices per Δ, the visibility
/// graph) built on first use and cached.
#[pyclass(frozen, module = "hevc_otpa._core", name = "CoreGrid")]
struct CoreGrid {
    inner: AnyGrid,
    lattices2: Mutex<Vec<(u64, Arc<Lattice<2>>)>>,
    lattices3: Mutex<Vec<(u64, Arc<Lattice<3>>)>>,
    vis: OnceLock<Arc<VisGraph>>,
}

/// How many HEVC lattices (one per Δ) a grid keeps.
const LATTICE_CACHE: usize = 4;

fn cached_lattice<const D: usize>(
    cache: &Mutex<Vec<(u64, Arc<Lattice<D>>)>>,
    g: &Grid<D>,
    delta: f64,
) -> Arc<Lattice<D>> {
    let key = delta.to_bits();
    let mut c = cache.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(i) = c.iter().position(|(k, _)| *k == key) {
        let hit = c.remove(i);
        let lat = hit.1.clone();
        c.push(hit); // most recently used last
        return lat;
    }
    let lat = Arc::new(Lattice::build(g, delta));
    if c.len() >= LATTICE_CACHE {
        c.remove(0);
    }
    c.push((key, lat.clone()));
    lat
}

fn arr<const D: usize>(py: Python<'_>, name: &str, v: &[f64]) -> PyResult<[f64; D]> {
    if v.len() != D {
        return Err(bad(
            py,
            format!("{name} must have {D} coordinates, got {}", v.len()),
        ));
    }
    let mut out = [0.0; D];
    out.copy_from_slice(v);
    Ok(out)
}

fn finite(py: Python<'_>, name: &str, v: &[f64]) -> PyResult<()> {
    if v.iter().any(|x| !x.is_finite()) {
        return Err(bad(py, format!("{name} must be finite, got {v:?}")));
    }
    Ok(())
}

/// Method name → planner.
#[derive(Clone, Copy, PartialEq)]
enum Method {
    AStar,
    Theta,
    LazyTheta,
    Hevc,
    VisGraph,
}

fn method(py: Python<'_>, name: &str) -> PyResult<Method> {
    Ok(match name {
        "astar" | "a*" => Method::AStar,
        "theta*" | "theta" => Method::Theta,
        "lazy-theta*" | "lazy_theta*" | "lazy-theta" => Method::LazyTheta,
        "hevc" => Method::Hevc,
        "visgraph" => Method::VisGraph,
        other => return Err(bad(py, format!("unknown method {other:?}"))),
    })
}

/// A planner bound to its per-grid data, ready to run queries.
enum Planner<const D: usize> {
    Grid(Method),
    Hevc(Arc<Lattice<D>>, Weights),
    /// Only constructed for 2D grids.
    Vis(Arc<VisGraph>),
}

impl<const D: usize> Planner<D> {
    fn run(&self, g: &Grid<D>, q: &Query<D>, ws: &mut Workspace) -> Result<Plan<D>, Error> {
        match self {
            Planner::Grid(m) => run(g, *m, q, ws),
            Planner::Hevc(lat, w) => hevc(g, lat, q, w, ws),
            Planner::Vis(vg) => {
                // D == 2 here (see CoreGrid::planner); reinterpret the types.
                let g2 = (g as &dyn std::any::Any)
                    .downcast_ref::<Grid<2>>()
                    .expect("2D grid");
                let q2 = (q as &dyn std::any::Any)
                    .downcast_ref::<Query<2>>()
                    .expect("2D query");
                let p = visgraph(g2, vg, q2, ws)?;
                let path = p
                    .path
                    .iter()
                    .map(|u| std::array::from_fn(|a| u[a]))
                    .collect();
                Ok(Plan {
                    path,
                    stats: p.stats,
                })
            }
        }
    }

    fn run_tls(&self, g: &Grid<D>, q: &Query<D>) -> Result<Plan<D>, Error> {
        WORKSPACE.with(|ws| self.run(g, q, &mut ws.borrow_mut()))
    }
}

fn weights(py: Python<'_>, w: Option<Vec<f64>>) -> PyResult<Weights> {
    match w {
        None => Ok(Weights::default()),
        Some(v) if v.len() == 5 => Ok(Weights {
            alpha: v[0],
            beta: v[1],
            gamma: v[2],
            lam: v[3],
            band: v[4],
        }),
        Some(v) => Err(bad(
            py,
            format!("weights must be (alpha, beta, gamma, lam, band), got {v:?}"),
        )),
    }
}

thread_local! {
    /// One reusable search workspace per thread (the Python thread and each
    /// rayon worker), so repeated queries do not reallocate node arrays.
    static WORKSPACE: std::cell::RefCell<Workspace> = std::cell::RefCell::new(Workspace::new());
}

fn run<const D: usize>(
    g: &Grid<D>,
    m: Method,
    q: &Query<D>,
    ws: &mut Workspace,
) -> Result<Plan<D>, Error> {
    match m {
        Method::AStar => astar(g, q, ws),
        Method::Theta => theta_star(g, q, ws, Variant::Eager),
        Method::LazyTheta => theta_star(g, q, ws, Variant::Lazy),
        Method::Hevc | Method::VisGraph => unreachable!("bound through Planner"),
    }
}

/// A plan as plain data for Python: (path (K, d) world, expanded, generated, los_checks, runtime_s).
type RawPlan = (Vec<f64>, usize, u64, u64, u64, f64);

fn raw<const D: usize>(g: &Grid<D>, p: Plan<D>) -> RawPlan {
    let mut flat = Vec::with_capacity(p.path.len() * D);
    for u in &p.path {
        flat.extend_from_slice(&g.to_world(u));
    }
    (
        flat,
        p.path.len(),
        p.stats.expanded,
        p.stats.generated,
        p.stats.los_checks,
        p.stats.runtime_s,
    )
}

fn plan_tuple<'py>(py: Python<'py>, r: RawPlan, d: usize) -> PyResult<Bound<'py, PyAny>> {
    let (flat, k, e, gen, los, t) = r;
    let path = flat.into_pyarray(py).reshape([k, d])?;
    Ok((path, e, gen, los, t).into_pyobject(py)?.into_any())
}

fn query<const D: usize>(
    py: Python<'_>,
    g: &Grid<D>,
    start: &[f64],
    goal: &[f64],
    clearance: f64,
    limits: Limits,
) -> PyResult<Query<D>> {
    let s = arr::<D>(py, "start", start)?;
    let t = arr::<D>(py, "goal", goal)?;
    let delta = margin_cells(py, g, clearance)?;
    // Within float rounding of the half-cell lattice, ends are taken to be on
    // it (the returned path starts at the given point if that is exactly
    // safe, otherwise at the nearest float of the lattice point that is).
    Ok(Query {
        start: g.to_cell_units_snapped(&s),
        goal: g.to_cell_units_snapped(&t),
        delta,
        limits,
    })
}

/// Δ in cell units; a positive Δ must stay positive there.
fn margin_cells<const D: usize>(py: Python<'_>, g: &Grid<D>, clearance: f64) -> PyResult<f64> {
    if !(clearance.is_finite() && clearance >= 0.0) {
        return Err(bad(
            py,
            format!("clearance must be finite and >= 0, got {clearance}"),
        ));
    }
    let delta = clearance / g.resolution();
    if clearance > 0.0 && delta < f64::MIN_POSITIVE {
        return Err(bad(
            py,
            format!(
                "clearance {clearance:e} m is positive but vanishes at resolution {} m \
                 (clearance / resolution underflows); use 0 for the touch-allowed rules \
                 or a margin >= {:e} m",
                g.resolution(),
                f64::MIN_POSITIVE * g.resolution()
            ),
        ));
    }
    Ok(delta)
}

fn limits(py: Python<'_>, max_expansions: Option<i64>, timeout: Option<f64>) -> PyResult<Limits> {
    if let Some(m) = max_expansions {
        if m < 0 {
            return Err(bad(py, format!("max_expansions must be >= 0, got {m}")));
        }
    }
    if let Some(t) = timeout {
        if !(t.is_finite() && t > 0.0) {
            return Err(bad(
                py,
                format!("timeout must be finite and > 0 seconds, got {t}"),
            ));
        }
    }
    Ok(Limits {
        max_expansions: max_expansions.map(|m| m as u64),
        timeout,
    })
}

macro_rules! with_grid {
    ($self:expr, $g:ident, $D:ident, $body:expr) => {
        match &$self.inner {
            AnyGrid::G2($g) => {
                const $D: usize = 2;
                $body
            }
            AnyGrid::G3($g) => {
                const $D: usize = 3;
                $body
            }
        }
    };
}

impl CoreGrid {
    /// Binds a method to this grid's cached data (building it without the GIL).
    fn planner<const D: usize>(
        &self,
        py: Python<'_>,
        m: Method,
        delta: f64,
        w: Weights,
    ) -> PyResult<Planner<D>> {
        Ok(match m {
            Method::Hevc => {
                if !(delta.is_finite() && delta >= 0.0) {
                    return Err(bad(
                        py,
                        format!("clearance must be finite and >= 0, got {delta}"),
                    ));
                }
                let lat = match &self.inner {
                    AnyGrid::G2(g) => {
                        let l = detached(py, || cached_lattice(&self.lattices2, g, delta))?;
                        (&l as &dyn std::any::Any)
                            .downcast_ref::<Arc<Lattice<D>>>()
                            .unwrap()
                            .clone()
                    }
                    AnyGrid::G3(g) => {
                        let l = detached(py, || cached_lattice(&self.lattices3, g, delta))?;
                        (&l as &dyn std::any::Any)
                            .downcast_ref::<Arc<Lattice<D>>>()
                            .unwrap()
                            .clone()
                    }
                };
                Planner::Hevc(lat, w)
            }
            Method::VisGraph => match &self.inner {
                AnyGrid::G2(g) => {
                    if delta != 0.0 {
                        return Err(bad(
                            py,
                            "method \"visgraph\" is exact for clearance = 0 only".into(),
                        ));
                    }
                    let vg = detached(py, || {
                        self.vis
                            .get_or_init(|| Arc::new(VisGraph::build(g)))
                            .clone()
                    })?;
                    Planner::Vis(vg)
                }
                AnyGrid::G3(_) => {
                    return Err(bad(py, "method \"visgraph\" is 2D only".into()));
                }
            },
            other => Planner::Grid(other),
        })
    }
}

#[pymethods]
impl CoreGrid {
    #[new]
    fn new(
        py: Python<'_>,
        occupied: PyReadonlyArrayDyn<'_, bool>,
        resolution: f64,
        origin: Vec<f64>,
    ) -> PyResult<Self> {
        let shape = occupied.shape().to_vec();
        let occ = occupied
            .as_slice()
            .map_err(|_| bad(py, "occupied must be C-contiguous".into()))?
            .to_vec();
        let inner = match shape.len() {
            2 => {
                let o = arr::<2>(py, "origin", &origin)?;
                AnyGrid::G2(Arc::new(
                    detached(py, || Grid::new(occ, [shape[0], shape[1]], resolution, o))?
                        .map_err(|e| to_py_err(py, e))?,
                ))
            }
            3 => {
                let o = arr::<3>(py, "origin", &origin)?;
                AnyGrid::G3(Arc::new(
                    detached(py, || {
                        Grid::new(occ, [shape[0], shape[1], shape[2]], resolution, o)
                    })?
                    .map_err(|e| to_py_err(py, e))?,
                ))
            }
            n => return Err(bad(py, format!("occupied must be 2D or 3D, got {n}D"))),
        };
        Ok(Self {
            inner,
            lattices2: Mutex::new(Vec::new()),
            lattices3: Mutex::new(Vec::new()),
            vis: OnceLock::new(),
        })
    }

    /// Number of dimensions.
    #[getter]
    fn ndim(&self) -> usize {
        match self.inner {
            AnyGrid::G2(_) => 2,
            AnyGrid::G3(_) => 3,
        }
    }

    /// Exact D at (N, d) world points, metres, and the nearest obstacle points (N, d)
    /// (NaN where D exceeds `cap`).
    #[pyo3(signature = (points, cap=None))]
    fn clearance<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
        cap: Option<f64>,
    ) -> PyResult<DistAndNearest<'py>> {
        let n = points.shape()[0];
        let d = points.shape()[1];
        if d != self.ndim() {
            return Err(bad(
                py,
                format!("points must have shape (N, {}), got (N, {d})", self.ndim()),
            ));
        }
        let pts = points.as_array().to_owned().into_raw_vec_and_offset().0;
        finite(py, "points", &pts)?;
        let (dist, near) = with_grid!(self, g, D, {
            let g = g.clone();
            let cap = cap.map(|c| c / g.resolution()).unwrap_or(f64::INFINITY);
            detached(py, move || {
                let res: Vec<(f64, [f64; D])> = pts
                    .par_chunks(D)
                    .with_min_len(256)
                    .map(|x| {
                        let x = <[f64; D]>::try_from(x).unwrap();
                        let (v, nr) = point_clearance(&g, &g.to_cell_units(&x), cap);
                        (
                            v * g.resolution(),
                            nr.map(|u| g.to_world(&u)).unwrap_or([f64::NAN; D]),
                        )
                    })
                    .collect();
                let dist: Vec<f64> = res.iter().map(|r| r.0).collect();
                let near: Vec<f64> = res.iter().flat_map(|r| r.1).collect();
                (dist, near)
            })?
        });
        Ok((
            dist.into_pyarray(py),
            near.into_pyarray(py).reshape([n, d])?,
        ))
    }

    /// Exact minimum of D along the segment p → q, metres.
    fn segment_clearance(&self, py: Python<'_>, p: Vec<f64>, q: Vec<f64>) -> PyResult<f64> {
        finite(py, "p", &p)?;
        finite(py, "q", &q)?;
        with_grid!(self, g, D, {
            let (a, b) = (arr::<D>(py, "p", &p)?, arr::<D>(py, "q", &q)?);
            let (a, b) = (g.to_cell_units(&a), g.to_cell_units(&b));
            Ok(segment_clearance(g, &a, &b) * g.resolution())
        })
    }

    /// Exact minimum of D over a polyline (K, d), metres.
    fn path_clearance(&self, py: Python<'_>, path: PyReadonlyArray2<'_, f64>) -> PyResult<f64> {
        let d = path.shape()[1];
        if d != self.ndim() {
            return Err(bad(
                py,
                format!("path must have shape (K, {}), got (K, {d})", self.ndim()),
            ));
        }
        let pts = path.as_array().to_owned().into_raw_vec_and_offset().0;
        finite(py, "path", &pts)?;
        with_grid!(self, g, D, {
            let g = g.clone();
            detached(py, move || {
                let u: Vec<[f64; D]> = pts
                    .chunks(D)
                    .map(|x| g.to_cell_units(&<[f64; D]>::try_from(x).unwrap()))
                    .collect();
                let m = if u.len() == 1 {
                    point_clearance(&g, &u[0], f64::INFINITY).0
                } else {
                    u.par_windows(2)
                        .map(|w| segment_clearance(&g, &w[0], &w[1]))
                        .reduce(|| f64::INFINITY, f64::min)
                };
                m * g.resolution()
            })
        })
    }

    /// Whether the segment p → q is Δ-safe (metres). Never a false True.
    fn line_of_sight(
        &self,
        py: Python<'_>,
        p: Vec<f64>,
        q: Vec<f64>,
        clearance: f64,
    ) -> PyResult<bool> {
        finite(py, "p", &p)?;
        finite(py, "q", &q)?;
        if !(clearance.is_finite() && clearance >= 0.0) {
            return Err(bad(
                py,
                format!("clearance must be finite and >= 0, got {clearance}"),
            ));
        }
        with_grid!(self, g, D, {
            let (a, b) = (arr::<D>(py, "p", &p)?, arr::<D>(py, "q", &q)?);
            margin_cells(py, g, clearance)?;
            Ok(line_of_sight_world(g, &a, &b, clearance))
        })
    }

    /// Certifies a float world path exactly at `clearance` metres, moving
    /// unpinned waypoints by single ulps where rounding left a segment unsafe
    /// (`certify.rs`). `start` / `goal` (optional) replace the first / last
    /// waypoint and stay fixed when they are exactly safe. Returns
    /// `(path (K, d), min_clearance lower bound)`, or None when no float
    /// waypoints near the given ones keep the margin.
    #[pyo3(signature = (path, clearance, start=None, goal=None))]
    fn certify_path<'py>(
        &self,
        py: Python<'py>,
        path: PyReadonlyArray2<'py, f64>,
        clearance: f64,
        start: Option<Vec<f64>>,
        goal: Option<Vec<f64>>,
    ) -> PyResult<Option<(Bound<'py, PyArray2<f64>>, f64)>> {
        let (k, d) = (path.shape()[0], path.shape()[1]);
        if d != self.ndim() || k == 0 {
            return Err(bad(
                py,
                format!(
                    "path must have shape (K >= 1, {}), got ({k}, {d})",
                    self.ndim()
                ),
            ));
        }
        let flat = path.as_array().to_owned().into_raw_vec_and_offset().0;
        finite(py, "path", &flat)?;
        let out = with_grid!(self, g, D, {
            margin_cells(py, g, clearance)?;
            let mut pts: Vec<[f64; D]> = flat
                .chunks(D)
                .map(|x| <[f64; D]>::try_from(x).unwrap())
                .collect();
            let ends = [
                start.map(|v| arr::<D>(py, "start", &v)).transpose()?,
                goal.map(|v| arr::<D>(py, "goal", &v)).transpose()?,
            ];
            for e in ends.iter().flatten() {
                finite(py, "start/goal", e)?;
            }
            let g = g.clone();
            detached(py, move || {
                let cert = Certifier::new(&g, clearance);
                let mut pins = [false; 2];
                for (i, e) in ends.iter().enumerate() {
                    if let Some(x) = e {
                        if cert.segment(x, x).safe {
                            let at = if i == 0 { 0 } else { pts.len() - 1 };
                            pts[at] = *x;
                            pins[i] = true;
                        }
                    }
                }
                if pts.len() == 1 && pins != [true, true] {
                    pins = [false, false];
                }
                certify_path(&g, &mut pts, clearance, pins)
                    .map(|lb| (pts.iter().flatten().copied().collect::<Vec<f64>>(), lb))
            })?
        });
        match out {
            None => Ok(None),
            Some((flat, lb)) => {
                let k = flat.len() / d;
                Ok(Some((flat.into_pyarray(py).reshape([k, d])?, lb)))
            }
        }
    }

    /// A margin (metres) covering the rounding between cell-unit paths and
    /// float waypoints on this grid at `clearance` (see `certify.rs`).
    fn rounding_margin(&self, clearance: f64) -> f64 {
        match &self.inner {
            AnyGrid::G2(g) => rounding_margin(g.as_ref(), clearance),
            AnyGrid::G3(g) => rounding_margin(g.as_ref(), clearance),
        }
    }

    /// Whether a point is a valid Δ = 0 location (not inside O, not a pinch).
    fn point_valid_zero(&self, py: Python<'_>, p: Vec<f64>) -> PyResult<bool> {
        finite(py, "p", &p)?;
        with_grid!(self, g, D, {
            let a = g.to_cell_units_snapped(&arr::<D>(py, "p", &p)?);
            Ok(point_valid_zero(g, &a))
        })
    }

    /// Builds (and caches) what `method_name` needs for this grid at
    /// `clearance` metres — the HEVC lattice, the visibility graph — without
    /// running a query, so that a caller can pay it up front.
    fn prepare(&self, py: Python<'_>, method_name: &str, clearance: f64) -> PyResult<()> {
        let m = method(py, method_name)?;
        with_grid!(self, g, D, {
            self.planner::<D>(py, m, clearance / g.resolution(), Weights::default())
                .map(|_| ())
        })
    }

    /// Raises the planners' error unless world point `p` is a valid start or
    /// goal at `clearance` metres (inside the grid, finite, D ≥ Δ; Δ = 0: not
    /// inside O nor at a pinch); `name` goes in the message.
    fn check_endpoint(
        &self,
        py: Python<'_>,
        p: Vec<f64>,
        clearance: f64,
        name: &str,
    ) -> PyResult<()> {
        finite(py, name, &p)?;
        with_grid!(self, g, D, {
            let q = query::<D>(py, g, &p, &p, clearance, Limits::default())?;
            if !(q.delta.is_finite() && q.delta >= 0.0) {
                return Err(bad(
                    py,
                    format!("clearance must be finite and >= 0, got {clearance}"),
                ));
            }
            if !g.contains(&q.start) {
                return Err(bad(py, format!("{name} {p:?} is outside the grid bounds")));
            }
            check_endpoint(g, name, &q.start, q.delta).map_err(|e| to_py_err(py, e))
        })
    }

    /// One query: returns (path (K, d), expanded, generated, los_checks, runtime_s).
    #[pyo3(signature = (method_name, start, goal, clearance, max_expansions=None, timeout=None, weights=None))]
    #[allow(clippy::too_many_arguments)]
    fn plan<'py>(
        &self,
        py: Python<'py>,
        method_name: &str,
        start: Vec<f64>,
        goal: Vec<f64>,
        clearance: f64,
        max_expansions: Option<i64>,
        timeout: Option<f64>,
        weights: Option<Vec<f64>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let m = method(py, method_name)?;
        let lim = limits(py, max_expansions, timeout)?;
        let w = self::weights(py, weights)?;
        let r = with_grid!(self, g, D, {
            let q = query::<D>(py, g, &start, &goal, clearance, lim)?;
            let planner = self.planner::<D>(py, m, q.delta, w)?;
            let g = g.clone();
            detached(py, move || planner.run_tls(&g, &q).map(|p| raw(&g, p)))?
        });
        plan_tuple(py, r.map_err(|e| to_py_err(py, e))?, self.ndim())
    }

    /// Hybrid A* for a car-like disc robot (2D only; see
    /// `rust/src/search/hybrid_astar.rs`). Lengths in metres, angles in radians.
    /// Returns (poses (K, 3), directions (K-1,) int8, expanded, generated,
    /// los_checks, runtime_s, arc_length_m).
    #[pyo3(signature = (start_pose, goal, goal_heading, clearance, turning_radius, step,
                        heading_bins=72, reverse=false, reverse_cost=2.0,
                        max_expansions=None, timeout=None))]
    #[allow(clippy::too_many_arguments)]
    fn plan_hybrid<'py>(
        &self,
        py: Python<'py>,
        start_pose: Vec<f64>,
        goal: Vec<f64>,
        goal_heading: Option<f64>,
        clearance: f64,
        turning_radius: f64,
        step: f64,
        heading_bins: i64,
        reverse: bool,
        reverse_cost: f64,
        max_expansions: Option<i64>,
        timeout: Option<f64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let AnyGrid::G2(g) = &self.inner else {
            return Err(bad(py, "hybrid A* is 2D only, got a 3D grid".into()));
        };
        let lim = limits(py, max_expansions, timeout)?;
        if start_pose.len() != 3 {
            return Err(bad(
                py,
                format!(
                    "start_pose must be (x, y, heading), got {} values",
                    start_pose.len()
                ),
            ));
        }
        finite(py, "start_pose", &start_pose)?;
        finite(py, "goal", &goal)?;
        for (name, v) in [("turning_radius", turning_radius), ("step", step)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(
                    py,
                    format!("{name} must be finite and > 0 metres, got {v}"),
                ));
            }
        }
        if !(1..=65536).contains(&heading_bins) {
            return Err(bad(
                py,
                format!("heading_bins must be in 1..=65536, got {heading_bins}"),
            ));
        }
        let q = query::<2>(py, g, &start_pose[..2], &goal, clearance, lim)?;
        let res = g.resolution();
        let hq = HybridQuery {
            start: [q.start[0], q.start[1], start_pose[2]],
            goal: q.goal,
            goal_heading,
            delta: q.delta,
            limits: lim,
        };
        let cfg = HybridConfig {
            turning_radius: turning_radius / res,
            step: step / res,
            heading_bins: heading_bins as usize,
            reverse,
            reverse_cost,
            ..HybridConfig::default()
        };
        let g = g.clone();
        let r = detached(py, move || {
            hybrid_astar(&g, &hq, &cfg).map(|p| {
                let mut flat = Vec::with_capacity(p.poses.len() * 3);
                for u in &p.poses {
                    let w = g.to_world(&[u[0], u[1]]);
                    flat.extend_from_slice(&[w[0], w[1], u[2]]);
                }
                (flat, p.directions, p.stats, p.length * res)
            })
        })?
        .map_err(|e| to_py_err(py, e))?;
        let (flat, dirs, stats, length) = r;
        let k = flat.len() / 3;
        let poses = flat.into_pyarray(py).reshape([k, 3])?;
        Ok((
            poses,
            dirs.into_pyarray(py),
            stats.expanded,
            stats.generated,
            stats.los_checks,
            stats.runtime_s,
            length,
        )
            .into_pyobject(py)?
            .into_any())
    }

    /// Many queries in parallel (rayon, GIL released). Returns a list with, per
    /// query, either the plan tuple or the exception instance.
    #[pyo3(signature = (method_name, starts, goals, clearance, max_expansions=None, timeout=None, weights=None))]
    #[allow(clippy::too_many_arguments)]
    fn plan_many<'py>(
        &self,
        py: Python<'py>,
        method_name: &str,
        starts: PyReadonlyArray2<'py, f64>,
        goals: PyReadonlyArray2<'py, f64>,
        clearance: f64,
        max_expansions: Option<i64>,
        timeout: Option<f64>,
        weights: Option<Vec<f64>>,
    ) -> PyResult<Vec<Bound<'py, PyAny>>> {
        let m = method(py, method_name)?;
        let lim = limits(py, max_expansions, timeout)?;
        let w = self::weights(py, weights)?;
        let d = self.ndim();
        if starts.shape() != goals.shape() || starts.shape()[1] != d {
            return Err(bad(
                py,
                format!(
                    "starts and goals must both have shape (N, {d}), got {:?} and {:?}",
                    starts.shape(),
                    goals.shape()
                ),
            ));
        }
        let s = starts.as_array().to_owned().into_raw_vec_and_offset().0;
        let t = goals.as_array().to_owned().into_raw_vec_and_offset().0;
        let results: Vec<Result<RawPlan, Error>> = with_grid!(self, g, D, {
            let qs: Vec<Query<D>> = s
                .chunks(D)
                .zip(t.chunks(D))
                .map(|(a, b)| query::<D>(py, g, a, b, clearance, lim))
                .collect::<PyResult<_>>()?;
            let delta = clearance / g.resolution();
            let planner = self.planner::<D>(py, m, delta, w)?;
            let g = g.clone();
            detached(py, move || {
                qs.par_iter()
                    .with_max_len(1)
                    .map(|q| planner.run_tls(&g, q).map(|p| raw(&g, p)))
                    .collect()
            })?
        });
        results
            .into_iter()
            .map(|r| match r {
                Ok(r) => plan_tuple(py, r, d),
                Err(e) => Ok(to_py_err(py, e).into_value(py).into_bound(py).into_any()),
            })
            .collect()
    }
}

/// Exact Euclidean distance transform, scipy-compatible (see `edt.rs`).
#[pyfunction]
fn edt<'py>(
    py: Python<'py>,
    occupied: PyReadonlyArrayDyn<'py, bool>,
    sampling: Vec<f64>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let shape = occupied.shape().to_vec();
    let occ = occupied
        .as_slice()
        .map_err(|_| bad(py, "occupied must be C-contiguous".into()))?;
    let out =
        detached(py, || crate::edt::edt(occ, &shape, &sampling))?.map_err(|e| to_py_err(py, e))?;
    out.into_pyarray(py).reshape(shape)
}

/// Conservative scene rasterisation (see `raster.rs`): the (nx, ny, nz) bool
/// occupancy of every cell the boxes, spheres, cylinders and mesh triangles
/// touch, plus the interiors of the solid meshes.
#[pyfunction]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn rasterize_scene<'py>(
    py: Python<'py>,
    shape: [usize; 3],
    origin: [f64; 3],
    resolution: f64,
    boxes: PyReadonlyArray2<'py, f64>,
    spheres: PyReadonlyArray2<'py, f64>,
    cylinders: PyReadonlyArray2<'py, f64>,
    meshes: Vec<(PyReadonlyArray2<'py, f64>, PyReadonlyArray2<'py, i64>, bool)>,
) -> PyResult<Bound<'py, PyArray3<bool>>> {
    use crate::raster;
    fn rows(
        py: Python<'_>,
        a: &PyReadonlyArray2<'_, f64>,
        name: &str,
        width: usize,
    ) -> PyResult<Vec<f64>> {
        if a.shape()[1] != width && a.shape()[0] != 0 {
            return Err(bad(
                py,
                format!("{name} must have shape (N, {width}), got {:?}", a.shape()),
            ));
        }
        Ok(a.as_array().iter().copied().collect())
    }
    let b = rows(py, &boxes, "boxes", raster::BOX_ROW)?;
    let s = rows(py, &spheres, "spheres", raster::SPHERE_ROW)?;
    let c = rows(py, &cylinders, "cylinders", raster::CYLINDER_ROW)?;
    let mut ms = Vec::with_capacity(meshes.len());
    for (n, (v, f, solid)) in meshes.iter().enumerate() {
        if v.shape()[1] != 3 || f.shape()[1] != 3 {
            return Err(bad(
                py,
                format!(
                    "meshes[{n}]: vertices and faces must have shape (N, 3), got {:?} and {:?}",
                    v.shape(),
                    f.shape()
                ),
            ));
        }
        let v: Vec<f64> = v.as_array().iter().copied().collect();
        let f: Vec<i64> = f.as_array().iter().copied().collect();
        ms.push((v, f, *solid));
    }
    let grid = raster::GridSpec::new(shape, origin, resolution).map_err(|e| to_py_err(py, e))?;
    let scene = raster::SceneSpec::from_rows(&b, &s, &c, &ms).map_err(|e| to_py_err(py, e))?;
    let occ = detached(py, move || raster::rasterize_scene(&grid, &scene))?
        .map_err(|e| to_py_err(py, e))?;
    occ.into_pyarray(py).reshape(shape)
}

/// The core's default HEVC weights (alpha, beta, gamma, lam, band).
#[pyfunction]
fn hevc_default_weights() -> (f64, f64, f64, f64, f64) {
    let w = Weights::default();
    (w.alpha, w.beta, w.gamma, w.lam, w.band)
}

/// Number of threads rayon uses.
#[pyfunction]
fn num_threads() -> usize {
    rayon::current_num_threads()
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("MAX_CELLS", crate::grid::MAX_CELLS)?;
    m.add_class::<CoreGrid>()?;
    m.add_class::<arm::CoreWorld>()?;
    m.add_class::<arm::CoreRobot>()?;
    m.add_class::<arm::CoreEnv>()?;
    m.add_function(wrap_pyfunction!(edt, m)?)?;
    m.add_function(wrap_pyfunction!(smooth::bspline_step_qp, m)?)?;
    m.add_function(wrap_pyfunction!(num_threads, m)?)?;
    m.add_function(wrap_pyfunction!(hevc_default_weights, m)?)?;
    m.add_function(wrap_pyfunction!(rasterize_scene, m)?)?;
    Ok(())
}
