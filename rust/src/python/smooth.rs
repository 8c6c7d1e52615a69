//! Bindings of the smoothing QP (`crate::arm::smooth`): one SQP step.

use numpy::PyUntypedArrayMethods;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;

use super::{bad, detached, to_py_err};
use crate::arm::smooth::{solve_step, Row, Spline, StepQp};

/// One SQP step of the B-spline smoothing QP, assembled and solved with
/// Clarabel: minimise ∫‖θ''‖² ds + `slack_weight` · Σ slack over the free
/// control points C_3 … C_{n-1} of `control` (n + 3, nq) subject to
/// `grads[r] · θ(s[r]) (+ slack_r if soft[r]) ≥ rhs[r]`, the joint limits and
/// the trust region `radius` around the current free control points.
/// Returns `(status, control (n + 3, nq) clipped to the limits, x, iterations)`.
#[pyfunction]
#[pyo3(signature = (control, length, s, grads, rhs, soft, lower, upper, radius, slack_weight))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub(super) fn bspline_step_qp<'py>(
    py: Python<'py>,
    control: PyReadonlyArray2<'py, f64>,
    length: f64,
    s: PyReadonlyArray1<'py, f64>,
    grads: PyReadonlyArray2<'py, f64>,
    rhs: PyReadonlyArray1<'py, f64>,
    soft: PyReadonlyArray1<'py, bool>,
    lower: PyReadonlyArray1<'py, f64>,
    upper: PyReadonlyArray1<'py, f64>,
    radius: f64,
    slack_weight: f64,
) -> PyResult<(
    String,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<f64>>,
    u32,
)> {
    let nq = control.shape()[1];
    let m = s.len();
    if grads.shape() != [m, nq] || rhs.len() != m || soft.len() != m {
        return Err(bad(
            py,
            format!("s, grads, rhs and soft must have {m} rows (grads ({m}, {nq}))"),
        ));
    }
    let c: Vec<f64> = control.as_array().iter().copied().collect();
    let (s, g, r, f) = (
        s.as_array(),
        grads.as_array(),
        rhs.as_array(),
        soft.as_array(),
    );
    let rows: Vec<Row> = (0..m)
        .map(|k| Row {
            s: s[k],
            grad: g.row(k).to_vec(),
            rhs: r[k],
            soft: f[k],
        })
        .collect();
    let lo = lower.as_array().to_vec();
    let hi = upper.as_array().to_vec();
    let sol = detached(py, move || {
        let spline = Spline::new(&c, nq, length)?;
        solve_step(&StepQp {
            spline,
            rows: &rows,
            lower: &lo,
            upper: &hi,
            radius,
            slack_weight,
        })
    })?
    .map_err(|e| to_py_err(py, e))?;
    let nc = sol.control.len() / nq;
    let ctrl = numpy::ndarray::Array2::from_shape_vec((nc, nq), sol.control)
        .expect("shape")
        .into_pyarray(py);
    Ok((
        format!("{:?}", sol.status),
        ctrl,
        sol.x.into_pyarray(py),
        sol.iterations,
    ))
}
