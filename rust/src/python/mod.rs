//! The pyo3 seam: numpy arrays in and out, the GIL released around every
//! transform and search, core errors mapped to the Python exception
//! hierarchy of `hevc_otpa.errors` in one place ([`to_py_err`]), and panics
//! caught before they reach Python.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Arc;

use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyReadonlyArray2,
    PyReadonlyArrayDyn, PyUntypedArrayMethods,
};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use rayon::prelude::*;

use crate::clearance::{point_clearance, segment_clearance};
use crate::error::Error;
use crate::grid::Grid;
use crate::los::{line_of_sight, point_valid_zero};
use crate::search::{
    astar::astar, theta::theta_star, theta::Variant, Limits, Plan, Query, Workspace,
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

/// The Rust side of `OccupancyGrid`: immutable, shareable across threads.
#[pyclass(frozen, module = "hevc_otpa._core", name = "CoreGrid")]
struct CoreGrid {
    inner: AnyGrid,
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
#[derive(Clone, Copy)]
enum Method {
    AStar,
    Theta,
    LazyTheta,
}

fn method(py: Python<'_>, name: &str) -> PyResult<Method> {
    Ok(match name {
        "astar" | "a*" => Method::AStar,
        "theta*" | "theta" => Method::Theta,
        "lazy-theta*" | "lazy_theta*" | "lazy-theta" => Method::LazyTheta,
        other => return Err(bad(py, format!("unknown method {other:?}"))),
    })
}

thread_local! {
    /// One reusable search workspace per thread (the Python thread and each
    /// rayon worker), so repeated queries do not reallocate node arrays.
    static WORKSPACE: std::cell::RefCell<Workspace> = std::cell::RefCell::new(Workspace::new());
}

fn run_tls<const D: usize>(g: &Grid<D>, m: Method, q: &Query<D>) -> Result<Plan<D>, Error> {
    WORKSPACE.with(|ws| run(g, m, q, &mut ws.borrow_mut()))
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
    let delta = clearance / g.resolution();
    let (s, t) = if delta == 0.0 {
        (g.to_cell_units_snapped(&s), g.to_cell_units_snapped(&t))
    } else {
        (g.to_cell_units(&s), g.to_cell_units(&t))
    };
    Ok(Query {
        start: s,
        goal: t,
        delta,
        limits,
    })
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
        Ok(Self { inner })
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
            let delta = clearance / g.resolution();
            let (a, b) = if delta == 0.0 {
                (g.to_cell_units_snapped(&a), g.to_cell_units_snapped(&b))
            } else {
                (g.to_cell_units(&a), g.to_cell_units(&b))
            };
            Ok(line_of_sight(g, &a, &b, delta))
        })
    }

    /// Whether a point is a valid Δ = 0 location (not inside O, not a pinch).
    fn point_valid_zero(&self, py: Python<'_>, p: Vec<f64>) -> PyResult<bool> {
        finite(py, "p", &p)?;
        with_grid!(self, g, D, {
            let a = g.to_cell_units_snapped(&arr::<D>(py, "p", &p)?);
            Ok(point_valid_zero(g, &a))
        })
    }

    /// One query: returns (path (K, d), expanded, generated, los_checks, runtime_s).
    #[pyo3(signature = (method_name, start, goal, clearance, max_expansions=None, timeout=None))]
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
    ) -> PyResult<Bound<'py, PyAny>> {
        let m = method(py, method_name)?;
        let lim = limits(py, max_expansions, timeout)?;
        let r = with_grid!(self, g, D, {
            let q = query::<D>(py, g, &start, &goal, clearance, lim)?;
            let g = g.clone();
            detached(py, move || run_tls(&g, m, &q).map(|p| raw(&g, p)))?
        });
        plan_tuple(py, r.map_err(|e| to_py_err(py, e))?, self.ndim())
    }

    /// Many queries in parallel (rayon, GIL released). Returns a list with, per
    /// query, either the plan tuple or the exception instance.
    #[pyo3(signature = (method_name, starts, goals, clearance, max_expansions=None, timeout=None))]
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
    ) -> PyResult<Vec<Bound<'py, PyAny>>> {
        let m = method(py, method_name)?;
        let lim = limits(py, max_expansions, timeout)?;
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
            let g = g.clone();
            detached(py, move || {
                qs.par_iter()
                    .with_max_len(1)
                    .map_init(Workspace::new, |ws, q| {
                        run(&g, m, q, ws).map(|p| raw(&g, p))
                    })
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
    m.add_function(wrap_pyfunction!(edt, m)?)?;
    m.add_function(wrap_pyfunction!(num_threads, m)?)?;
    Ok(())
}
