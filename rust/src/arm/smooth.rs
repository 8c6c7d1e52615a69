//! Joint-space smoothing on uniform cubic B-splines: the SQP step QP
//! (energy, linearised clearance rows, bounds) assembled and solved with
//! Clarabel, and the chord cover that certifies every point of a curve.
//!
//! A curve has `n` spans of parameter length `h` and control points
//! `C_0 … C_{n+2}` (row-major `(n + 3) × nq`); the first and last three are
//! fixed (the path's ends, at rest), the QP's unknowns are `C_3 … C_{n-1}`,
//! joint-major: `x[j * nf + k] = C[3 + k][j]`, then one slack per soft row.
//! See `python/hevc_otpa/smoothing.py` for the algorithm around it.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
};
use rayon::prelude::*;

use super::certify::{certify_segment, CertifyOptions, Failure};
use super::check::{Env, Margins, Scratch};
use crate::error::{invalid, Result};

/// Uniform cubic B-spline basis at local parameter `u ∈ [0, 1]`, the
/// `order`-th derivative in `u` (0, 1 or 2).
pub fn basis(u: f64, order: u8) -> [f64; 4] {
    match order {
        0 => {
            let w = 1.0 - u;
            [
                w * w * w / 6.0,
                (3.0 * u * u * u - 6.0 * u * u + 4.0) / 6.0,
                (-3.0 * u * u * u + 3.0 * u * u + 3.0 * u + 1.0) / 6.0,
                u * u * u / 6.0,
            ]
        }
        1 => [
            -(1.0 - u) * (1.0 - u) / 2.0,
            (3.0 * u * u - 4.0 * u) / 2.0,
            (-3.0 * u * u + 2.0 * u + 1.0) / 2.0,
            u * u / 2.0,
        ],
        _ => [1.0 - u, 3.0 * u - 2.0, -3.0 * u + 1.0, u],
    }
}

/// A uniform cubic B-spline in joint space (borrowed control points).
#[derive(Clone, Copy)]
pub struct Spline<'a> {
    /// Control points, row-major `(n + 3) × nq`.
    pub control: &'a [f64],
    /// Coordinates.
    pub nq: usize,
    /// Total parameter length `S` (s ∈ [0, S]).
    pub length: f64,
}

impl<'a> Spline<'a> {
    /// Checks the shapes (at least 4 control points, finite, length > 0).
    pub fn new(control: &'a [f64], nq: usize, length: f64) -> Result<Self> {
        if nq == 0 || control.len() % nq != 0 || control.len() / nq < 4 {
            return Err(invalid(format!(
                "control must be (n + 3, {nq}) with n >= 1, got {} values",
                control.len()
            )));
        }
        if !(length.is_finite() && length > 0.0) || control.iter().any(|v| !v.is_finite()) {
            return Err(invalid("control and length must be finite, length > 0"));
        }
        Ok(Self {
            control,
            nq,
            length,
        })
    }

    /// Spans `n`.
    pub fn n_spans(&self) -> usize {
        self.control.len() / self.nq - 3
    }

    /// Span length `h`.
    pub fn h(&self) -> f64 {
        self.length / self.n_spans() as f64
    }

    /// Span index and local parameter of `s` (clamped to the curve).
    pub fn locate(&self, s: f64) -> (usize, f64) {
        let n = self.n_spans();
        let x = (s / self.h()).clamp(0.0, n as f64);
        let i = (x.floor() as usize).min(n - 1);
        (i, x - i as f64)
    }

    /// The `order`-th derivative in `s` at `s`, written to `out` (nq).
    pub fn eval(&self, s: f64, order: u8, out: &mut [f64]) {
        let (i, u) = self.locate(s);
        let b = basis(u, order);
        let scale = self.h().powi(-(order as i32));
        out.fill(0.0);
        for (k, bk) in b.iter().enumerate() {
            let c = &self.control[(i + k) * self.nq..(i + k + 1) * self.nq];
            for (o, cj) in out.iter_mut().zip(c) {
                *o += bk * scale * cj;
            }
        }
    }

    /// `max |θ_j''|` over `[s0, s1]` per joint (exact: θ'' is piecewise
    /// linear, so the maximum is at the ends or an interior breakpoint).
    pub fn second_derivative_bound(&self, s0: f64, s1: f64, out: &mut [f64]) {
        let n = self.n_spans();
        let mut tmp = vec![0.0; self.nq];
        out.fill(0.0);
        let mut take = |s: f64, out: &mut [f64]| {
            self.eval(s, 2, &mut tmp);
            for (o, t) in out.iter_mut().zip(&tmp) {
                *o = o.max(t.abs());
            }
        };
        take(s0, out);
        for k in 1..n {
            let b = self.length * k as f64 / n as f64;
            if b > s0 && b < s1 {
                take(b, out);
            }
        }
        take(s1, out);
    }
}

/// `E` (`nc × nc`, dense) with `Σ_span ∫‖θ_uu‖² du = tr(Cᵀ E C)`.
pub fn energy_matrix(n_spans: usize) -> Vec<f64> {
    let nc = n_spans + 3;
    let mut e = vec![0.0; nc * nc];
    // E = Dᵀ T D / 3, D_r = e_r − 2 e_{r+1} + e_{r+2} (r < nc − 2),
    // T tridiagonal: diagonal 2 (1 at both ends), off-diagonal ½
    let d = [1.0, -2.0, 1.0];
    let m = nc - 2;
    for r in 0..m {
        for r2 in r.saturating_sub(1)..(r + 2).min(m) {
            let t = if r == r2 {
                if r == 0 || r == m - 1 {
                    1.0
                } else {
                    2.0
                }
            } else {
                0.5
            };
            for (a, da) in d.iter().enumerate() {
                for (b, db) in d.iter().enumerate() {
                    e[(r + a) * nc + r2 + b] += t * da * db / 3.0;
                }
            }
        }
    }
    e
}

/// One linearised clearance row: `grad · θ(s) ≥ rhs` at the sample `s`,
/// soft rows with an ℓ1-penalised slack (`grad · θ(s) + slack ≥ rhs`).
#[derive(Clone, Debug)]
pub struct Row {
    /// Curve parameter of the sample.
    pub s: f64,
    /// Gradient of the clearance (nq).
    pub grad: Vec<f64>,
    /// Right-hand side in θ(s).
    pub rhs: f64,
    /// Soft (slack) or hard.
    pub soft: bool,
}

/// The step QP around an iterate.
pub struct StepQp<'a> {
    /// The iterate (its fixed control points enter the constants).
    pub spline: Spline<'a>,
    /// Clearance rows.
    pub rows: &'a [Row],
    /// Joint limits (nq each).
    pub lower: &'a [f64],
    /// Joint limits (nq each).
    pub upper: &'a [f64],
    /// Trust-region radius (rad) around the iterate's free control points.
    pub radius: f64,
    /// ℓ1 penalty per unit slack.
    pub slack_weight: f64,
}

/// What [`solve_step`] returns.
#[derive(Clone, Debug)]
pub struct StepSolution {
    /// Clarabel's status.
    pub status: SolverStatus,
    /// The new control points (the iterate's, free ones replaced), row-major.
    pub control: Vec<f64>,
    /// The raw solution vector (free control points joint-major, slacks).
    pub x: Vec<f64>,
    /// Multipliers of the rows of `A` (KKT checks).
    pub z: Vec<f64>,
    /// Interior-point iterations.
    pub iterations: u32,
}

/// The matrices of a step QP in Clarabel's form: minimise ½xᵀPx + qᵀx
/// subject to `A x + s = b`, `s ≥ 0` (`P` upper triangular).
pub struct QpData {
    /// Quadratic cost (upper triangle).
    pub p: CscMatrix<f64>,
    /// Linear cost.
    pub q: Vec<f64>,
    /// Constraints.
    pub a: CscMatrix<f64>,
    /// Right-hand side.
    pub b: Vec<f64>,
}

/// Assembles the step QP (see the module docs for the variable layout):
/// rows `−(grad · θ_free(s)) − slack ≤ −(rhs − grad · θ_fixed(s))`, then
/// `x ≤ hi`, `−x ≤ −lo` (limits ∩ trust region), `−slack ≤ 0`.
pub fn assemble_step(qp: &StepQp<'_>) -> Result<QpData> {
    let sp = qp.spline;
    let nq = sp.nq;
    let n = sp.n_spans();
    let nc = n + 3;
    if n < 4 {
        return Err(invalid(
            "a step QP needs at least 4 spans (a free control point)",
        ));
    }
    if qp.lower.len() != nq || qp.upper.len() != nq {
        return Err(invalid("lower and upper must have nq entries"));
    }
    if !(qp.radius.is_finite() && qp.radius > 0.0) {
        return Err(invalid("radius must be finite and > 0"));
    }
    let nf = n - 3;
    let nx = nq * nf;
    let soft: Vec<usize> = (0..qp.rows.len()).filter(|&r| qp.rows[r].soft).collect();
    let ns = soft.len();
    let nv = nx + ns;
    let h3 = sp.h().powi(3);
    let e = energy_matrix(n);
    let c = sp.control;
    let is_free = |k: usize| (3..n).contains(&k);

    // P = kron(I_nq, 2 E_ff) / h³ (upper triangle), q = 2 E_fx C_fixed / h³
    let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
    let mut q = vec![0.0; nv];
    for j in 0..nq {
        for a in 0..nf {
            for b in a..nf.min(a + 4) {
                let v = e[(a + 3) * nc + b + 3];
                if v != 0.0 {
                    pi.push(j * nf + a);
                    pj.push(j * nf + b);
                    pv.push(2.0 * v / h3);
                }
            }
            let mut lin = 0.0;
            for k in (0..3).chain(n..nc) {
                lin += e[(a + 3) * nc + k] * c[k * nq + j];
            }
            q[j * nf + a] = 2.0 * lin / h3;
        }
    }
    for (k, _) in soft.iter().enumerate() {
        q[nx + k] = qp.slack_weight;
    }

    let (mut ai, mut aj, mut av) = (Vec::new(), Vec::new(), Vec::new());
    let mut b = Vec::with_capacity(qp.rows.len() + 2 * nx + ns);
    let mut slack_of = vec![usize::MAX; qp.rows.len()];
    for (k, &r) in soft.iter().enumerate() {
        slack_of[r] = k;
    }
    for (r, row) in qp.rows.iter().enumerate() {
        if row.grad.len() != nq || !row.rhs.is_finite() || row.grad.iter().any(|g| !g.is_finite()) {
            return Err(invalid(format!(
                "row {r}: grad must be finite (nq), rhs finite"
            )));
        }
        let (i, u) = sp.locate(row.s);
        let w = basis(u, 0);
        let mut fixed = 0.0;
        for (k, wk) in w.iter().enumerate() {
            let ci = i + k;
            for j in 0..nq {
                if is_free(ci) {
                    let v = -wk * row.grad[j];
                    if v != 0.0 {
                        ai.push(r);
                        aj.push(j * nf + ci - 3);
                        av.push(v);
                    }
                } else {
                    fixed += wk * c[ci * nq + j] * row.grad[j];
                }
            }
        }
        if row.soft {
            ai.push(r);
            aj.push(nx + slack_of[r]);
            av.push(-1.0);
        }
        b.push(-(row.rhs - fixed));
    }
    let m0 = qp.rows.len();
    for j in 0..nq {
        for k in 0..nf {
            let x0 = c[(k + 3) * nq + j];
            let hi = qp.upper[j].min(x0 + qp.radius);
            let v = j * nf + k;
            ai.push(m0 + v);
            aj.push(v);
            av.push(1.0);
            b.push(hi);
        }
    }
    for j in 0..nq {
        for k in 0..nf {
            let x0 = c[(k + 3) * nq + j];
            let lo = qp.lower[j].max(x0 - qp.radius);
            let v = j * nf + k;
            ai.push(m0 + nx + v);
            aj.push(v);
            av.push(-1.0);
            b.push(-lo);
        }
    }
    for k in 0..ns {
        ai.push(m0 + 2 * nx + k);
        aj.push(nx + k);
        av.push(-1.0);
        b.push(0.0);
    }
    let m = b.len();
    Ok(QpData {
        p: CscMatrix::new_from_triplets(nv, nv, pi, pj, pv),
        q,
        a: CscMatrix::new_from_triplets(m, nv, ai, aj, av),
        b,
    })
}

/// Solves the step QP with Clarabel: its default settings, quiet, without
/// iterative refinement of the KKT solves (a quarter of the time on these
/// problems; the step is a proposal that is clipped, checked and certified,
/// and agrees with the refined solution to ~1e-4 rad).
pub fn solve_step(qp: &StepQp<'_>) -> Result<StepSolution> {
    let d = assemble_step(qp)?;
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .iterative_refinement_enable(false)
        .build()
        .map_err(|e| invalid(format!("clarabel settings: {e}")))?;
    let cones = [NonnegativeConeT(d.b.len())];
    let mut solver = DefaultSolver::new(&d.p, &d.q, &d.a, &d.b, &cones, settings)
        .map_err(|e| invalid(format!("clarabel: {e}")))?;
    solver.solve();
    let sp = qp.spline;
    let (nq, n) = (sp.nq, sp.n_spans());
    let nf = n - 3;
    let x = solver.solution.x.clone();
    let mut control = sp.control.to_vec();
    for j in 0..nq {
        for k in 0..nf {
            let v = x[j * nf + k].clamp(qp.lower[j], qp.upper[j]);
            control[(k + 3) * nq + j] = v;
        }
    }
    Ok(StepSolution {
        status: solver.solution.status,
        control,
        x,
        z: solver.solution.z.clone(),
        iterations: solver.solution.iterations,
    })
}

/// Options of [`certify_curve`].
#[derive(Clone, Copy, Debug)]
pub struct CurveOptions {
    /// Chord deviation bound per chord (m).
    pub max_deviation: f64,
    /// Halvings of a failing chord before the curve is declared unsafe.
    pub max_split: u32,
    /// Options of each chord's segment certificate.
    pub segment: CertifyOptions,
}

/// What [`certify_curve`] found.
#[derive(Clone, Debug)]
pub struct CurveCertificate {
    /// Every point Δ-safe.
    pub safe: bool,
    /// Certified chords (all of them when safe).
    pub chords: usize,
    /// Largest deviation bound of a certified chord (m).
    pub max_deviation: f64,
    /// The first failing chord `(s0, s1)` and why (None when safe).
    pub failed: Option<(f64, f64, Option<Failure>)>,
}

struct Piece {
    s0: f64,
    s1: f64,
    e_env: f64,
    e_all: f64,
    depth: u32,
}

/// Certifies every point of the curve Δ-safe (`m`: Δ and the self margin)
/// by a chord cover: on a chord of parameter length `l` the curve deviates
/// per joint by at most `l²/8 · max|θ_j''|`, a point of link `i` by at most
/// `Σ_j ρ_ij δ_j`; each chord is certified at Δ + that bound (self pairs at
/// twice it). Chords grow span by span while the bound stays below
/// `max_deviation` (a span whose bound alone exceeds it is split); a failing
/// chord is halved up to `max_split` times. Chords are certified in
/// parallel; the verdict is the same as certifying them in order.
pub fn certify_curve(
    env: &Env,
    sp: &Spline<'_>,
    m: &Margins,
    o: &CurveOptions,
) -> Result<CurveCertificate> {
    let r = &env.robot;
    let nq = r.nq();
    if sp.nq != nq {
        return Err(invalid(format!("control must have {nq} columns")));
    }
    if !(o.max_deviation.is_finite() && o.max_deviation > 0.0) {
        return Err(invalid("max_deviation must be finite and > 0"));
    }
    let within = sp.control.chunks(nq).all(|c| {
        c.iter()
            .enumerate()
            .all(|(j, v)| *v >= r.lower[j] - 1e-12 && *v <= r.upper[j] + 1e-12)
    });
    if !within {
        return Ok(CurveCertificate {
            safe: false,
            chords: 0,
            max_deviation: 0.0,
            failed: Some((0.0, 0.0, Some(Failure::Limits))),
        });
    }
    let nl = r.links.len();
    let dev = |s0: f64, s1: f64| -> (f64, f64) {
        let mut d = vec![0.0; nq];
        sp.second_derivative_bound(s0, s1, &mut d);
        let f = (s1 - s0) * (s1 - s0) / 8.0;
        let mut e = 0.0f64;
        for l in 0..nl {
            let v: f64 = (0..nq).map(|j| r.rho(l, j) * f * d[j]).sum();
            e = e.max(v);
        }
        (e, e)
    };
    let n = sp.n_spans();
    let bp = |k: usize| sp.length * k as f64 / n as f64;
    let mut pieces = Vec::new();
    let mut k = 0;
    while k < n {
        let s0 = bp(k);
        let (e_env, e_all) = dev(s0, bp(k + 1));
        if e_env > o.max_deviation {
            let parts = (e_env / o.max_deviation).sqrt().ceil() as usize;
            let (a0, a1) = (s0, bp(k + 1));
            for p in 0..parts {
                let a = a0 + (a1 - a0) * p as f64 / parts as f64;
                let b = if p + 1 == parts {
                    a1
                } else {
                    a0 + (a1 - a0) * (p + 1) as f64 / parts as f64
                };
                let (e1, e2) = dev(a, b);
                pieces.push(Piece {
                    s0: a,
                    s1: b,
                    e_env: e1,
                    e_all: e2,
                    depth: 0,
                });
            }
            k += 1;
            continue;
        }
        let mut j = k + 1;
        let mut best = (e_env, e_all);
        while j < n {
            let cand = dev(s0, bp(j + 1));
            if cand.0 > o.max_deviation {
                break;
            }
            best = cand;
            j += 1;
        }
        pieces.push(Piece {
            s0,
            s1: bp(j),
            e_env: best.0,
            e_all: best.1,
            depth: 0,
        });
        k = j;
    }

    let mut chords = 0usize;
    let mut worst = 0.0f64;
    let mut failed: Option<(f64, f64, Option<Failure>)> = None;
    while !pieces.is_empty() {
        let verdicts: Vec<Result<Option<Failure>>> = pieces
            .par_iter()
            .map_init(Scratch::default, |s, p| {
                let mut qa = vec![0.0; nq];
                let mut qb = vec![0.0; nq];
                sp.eval(p.s0, 0, &mut qa);
                sp.eval(p.s1, 0, &mut qb);
                let mm = Margins::new(m.world + p.e_env, m.self_ + 2.0 * p.e_all)?;
                Ok(certify_segment(env, &qa, &qb, &mm, &o.segment, s)?.failure)
            })
            .collect();
        let mut next = Vec::new();
        for (p, v) in pieces.iter().zip(verdicts) {
            match v? {
                None => {
                    chords += 1;
                    worst = worst.max(p.e_env);
                }
                Some(f) => {
                    if p.depth < o.max_split && p.e_env > 0.0 {
                        // the allowance may be what failed: halving quarters it
                        let mid = 0.5 * (p.s0 + p.s1);
                        for (a, b) in [(p.s0, mid), (mid, p.s1)] {
                            let (e1, e2) = dev(a, b);
                            next.push(Piece {
                                s0: a,
                                s1: b,
                                e_env: e1,
                                e_all: e2,
                                depth: p.depth + 1,
                            });
                        }
                    } else if failed.is_none_or(|(a, _, _)| p.s0 < a) {
                        failed = Some((p.s0, p.s1, Some(f)));
                    }
                }
            }
        }
        if failed.is_some() {
            // unsafe whatever the rest gives; only earlier chords could be
            // reported first, and the verdict does not depend on them
            break;
        }
        pieces = next;
    }
    Ok(CurveCertificate {
        safe: failed.is_none(),
        chords,
        max_deviation: worst,
        failed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Energy by the matrix against a fine midpoint rule on θ''.
    #[test]
    fn energy_matrix_matches_quadrature() {
        let nq = 2;
        let n = 6;
        let c: Vec<f64> = (0..(n + 3) * nq)
            .map(|k| ((k * 37 % 11) as f64 * 0.3).sin())
            .collect();
        let sp = Spline::new(&c, nq, 2.0).unwrap();
        let e = energy_matrix(n);
        let nc = n + 3;
        let mut tr = 0.0;
        for j in 0..nq {
            for a in 0..nc {
                for b in 0..nc {
                    tr += c[a * nq + j] * e[a * nc + b] * c[b * nq + j];
                }
            }
        }
        let exact = tr / sp.h().powi(3);
        let steps = 200_000;
        let mut quad = 0.0;
        let mut d2 = vec![0.0; nq];
        for k in 0..steps {
            let s = (k as f64 + 0.5) * sp.length / steps as f64;
            sp.eval(s, 2, &mut d2);
            quad += d2.iter().map(|v| v * v).sum::<f64>() * sp.length / steps as f64;
        }
        assert!(
            (exact - quad).abs() <= 1e-6 * exact.max(1.0),
            "{exact} {quad}"
        );
    }

    /// Basis: partition of unity, derivatives by finite differences.
    #[test]
    fn basis_derivatives() {
        for &u in &[0.0, 0.2, 0.5, 0.9, 1.0] {
            let b0 = basis(u, 0);
            assert!((b0.iter().sum::<f64>() - 1.0).abs() < 1e-14);
            let eps = 1e-6;
            let (lo, hi) = (basis(u - eps, 0), basis(u + eps, 0));
            let (l1, h1) = (basis(u - eps, 1), basis(u + eps, 1));
            let (b1, b2) = (basis(u, 1), basis(u, 2));
            for k in 0..4 {
                assert!(((hi[k] - lo[k]) / (2.0 * eps) - b1[k]).abs() < 1e-8);
                assert!(((h1[k] - l1[k]) / (2.0 * eps) - b2[k]).abs() < 1e-6);
            }
        }
    }

    /// The step QP's solution satisfies its KKT conditions (checked on the
    /// assembled matrices, independently of the solver): primal
    /// feasibility, stationarity with z ≥ 0, complementarity.
    #[test]
    fn step_solution_is_a_kkt_point() {
        let nq = 3;
        let n = 9;
        let nc = n + 3;
        let mut c = vec![0.0; nc * nq];
        for k in 0..nc {
            let t = k as f64 / (nc - 1) as f64;
            c[k * nq] = t;
            c[k * nq + 1] = (3.0 * t).sin() * 0.5;
            c[k * nq + 2] = if k % 2 == 0 { 0.2 } else { -0.2 };
        }
        for k in 0..3 {
            for j in 0..nq {
                c[k * nq + j] = c[j];
                c[(nc - 1 - k) * nq + j] = c[(nc - 1) * nq + j];
            }
        }
        let sp = Spline::new(&c, nq, 3.0).unwrap();
        let rows = vec![
            Row {
                s: 1.1,
                grad: vec![0.0, 1.0, 0.0],
                rhs: 0.3,
                soft: false,
            },
            Row {
                s: 1.9,
                grad: vec![0.3, -1.0, 0.2],
                rhs: 0.5,
                soft: true,
            },
        ];
        let lower = vec![-1.0; nq];
        let upper = vec![1.5; nq];
        let qp = StepQp {
            spline: sp,
            rows: &rows,
            lower: &lower,
            upper: &upper,
            radius: 0.4,
            slack_weight: 10.0,
        };
        let sol = solve_step(&qp).unwrap();
        assert_eq!(sol.status, SolverStatus::Solved);
        let d = assemble_step(&qp).unwrap();
        let x = &sol.x;
        let nv = x.len();
        // full symmetric P x, Aᵀ z from the triplet-built matrices
        let mut px = vec![0.0; nv];
        for col in 0..nv {
            for p in d.p.colptr[col]..d.p.colptr[col + 1] {
                let row = d.p.rowval[p];
                px[row] += d.p.nzval[p] * x[col];
                if row != col {
                    px[col] += d.p.nzval[p] * x[row];
                }
            }
        }
        let mut ax = vec![0.0; d.b.len()];
        for col in 0..nv {
            for p in d.a.colptr[col]..d.a.colptr[col + 1] {
                ax[d.a.rowval[p]] += d.a.nzval[p] * x[col];
            }
        }
        for (i, (axi, bi)) in ax.iter().zip(&d.b).enumerate() {
            assert!(*axi <= bi + 1e-6, "row {i} infeasible: {axi} > {bi}");
        }
        // stationarity P x + q + Aᵀ z = 0 with z ≥ 0, complementarity
        let z = &sol.z;
        let mut r = px.clone();
        for (ri, qi) in r.iter_mut().zip(&d.q) {
            *ri += qi;
        }
        for col in 0..nv {
            for p in d.a.colptr[col]..d.a.colptr[col + 1] {
                r[col] += d.a.nzval[p] * z[d.a.rowval[p]];
            }
        }
        let scale = d.q.iter().fold(1.0f64, |a, v| a.max(v.abs()));
        for (i, ri) in r.iter().enumerate() {
            assert!(ri.abs() <= 1e-6 * scale, "stationarity {i}: {ri}");
        }
        for (i, zi) in z.iter().enumerate() {
            assert!(*zi >= -1e-9, "z[{i}] = {zi}");
            assert!((zi * (d.b[i] - ax[i])).abs() <= 1e-6, "complementarity {i}");
        }
        // the hard row holds, the soft row is met by its slack
        let mut th = vec![0.0; nq];
        Spline::new(&sol.control, nq, 3.0)
            .unwrap()
            .eval(1.1, 0, &mut th);
        assert!(th[1] >= 0.3 - 1e-6);
    }
}
