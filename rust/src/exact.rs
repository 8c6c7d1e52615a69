//! Exact predicates on world coordinates, in rational arithmetic.
//!
//! Every finite `f64` is a dyadic rational, so the geometry a user receives —
//! float waypoints, the grid planes `origin + k·resolution`, the margin Δ —
//! can be decided exactly with big rationals. These predicates cost
//! microseconds; the world certificate (`certify.rs`) calls them only where
//! its floating-point test cannot decide, i.e. where a path hugs Δ or
//! touches an obstacle to within rounding.
//!
//! Semantics (DESIGN.md): O is the union of the closed occupied cells plus
//! everything outside the closed grid box. Δ > 0: a segment is safe when its
//! distance to O is at least Δ. Δ = 0: every point of the segment must be
//! valid — not in the interior of O and not a pinch (the free cells around
//! the point, in its local cube, are face-connected; `los::cube_valid`).

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{Signed, ToPrimitive, Zero};

use crate::grid::Grid;
use crate::los::cube_valid;

/// An exact rational number.
pub type Q = BigRational;

/// The exact value of a finite float.
pub fn q(x: f64) -> Q {
    Q::from_float(x).expect("finite float")
}

fn qi(k: i64) -> Q {
    Q::from_integer(BigInt::from(k))
}

/// The exact value of a float point.
pub fn point<const D: usize>(x: &[f64; D]) -> [Q; D] {
    std::array::from_fn(|a| q(x[a]))
}

/// The grid's world frame in exact arithmetic: plane `k` of axis `a` is at
/// `origin[a] + k·resolution`.
pub struct Frame<const D: usize> {
    origin: [Q; D],
    res: Q,
    shape: [usize; D],
}

impl<const D: usize> Frame<D> {
    /// The exact frame of `g`.
    pub fn new(g: &Grid<D>) -> Self {
        Self {
            origin: point(&g.origin()),
            res: q(g.resolution()),
            shape: g.shape(),
        }
    }

    /// World coordinate (exact) of grid plane `k` on axis `a`.
    pub fn plane(&self, a: usize, k: i64) -> Q {
        &self.origin[a] + &self.res * qi(k)
    }

    /// `(k, on)` with `plane(k) ≤ x < plane(k + 1)` and `on` iff
    /// `x == plane(k)`; `guess` is a float estimate of `(x - origin) / s`.
    pub fn locate(&self, a: usize, x: &Q, guess: f64) -> (i64, bool) {
        let lim = 4 * self.shape[a] as i64 + 4;
        let mut k = if guess.is_finite() {
            (guess.floor() as i64).clamp(-lim, lim)
        } else {
            0
        };
        while self.plane(a, k) > *x {
            k -= 1;
        }
        while self.plane(a, k + 1) <= *x {
            k += 1;
        }
        (k, self.plane(a, k) == *x)
    }

    /// Float estimate of the cell-unit coordinates of an exact point.
    fn guess(&self, x: &[Q; D]) -> [f64; D] {
        std::array::from_fn(|a| {
            ((&x[a] - &self.origin[a]) / &self.res)
                .to_f64()
                .unwrap_or(0.0)
        })
    }
}

/// Whether the closed segment `p → q` keeps a distance of at least
/// `sqrt(delta_sq)` from the closed box `[lo, hi]`, exactly.
///
/// The squared distance from `p + t·(q − p)` to the box is a convex
/// piecewise quadratic in `t`; on each piece between the parameters where an
/// axis enters or leaves its slab it is one quadratic, minimised in closed
/// form at the clamped vertex.
pub fn segment_box_clear<const D: usize>(
    p: &[Q; D],
    q: &[Q; D],
    lo: &[Q; D],
    hi: &[Q; D],
    delta_sq: &Q,
) -> bool {
    let d: [Q; D] = std::array::from_fn(|a| &q[a] - &p[a]);
    let zero = Q::zero();
    let one = qi(1);
    let mut ts = vec![zero.clone(), one.clone()];
    for a in 0..D {
        if !d[a].is_zero() {
            for b in [&lo[a], &hi[a]] {
                let t = (b - &p[a]) / &d[a];
                if t > zero && t < one {
                    ts.push(t);
                }
            }
        }
    }
    ts.sort();
    ts.dedup();
    let two = qi(2);
    for w in ts.windows(2) {
        let m = (&w[0] + &w[1]) / &two;
        // f(t) = A t² + B t + C on this piece: the axes outside their slab.
        let (mut aa, mut bb, mut cc) = (Q::zero(), Q::zero(), Q::zero());
        for a in 0..D {
            let x = &p[a] + &m * &d[a];
            let b = if x < lo[a] {
                &lo[a]
            } else if x > hi[a] {
                &hi[a]
            } else {
                continue;
            };
            let r = &p[a] - b;
            aa += &d[a] * &d[a];
            bb += &two * &d[a] * &r;
            cc += &r * &r;
        }
        let t = if aa.is_positive() {
            let v = -&bb / (&two * &aa);
            if v < w[0] {
                w[0].clone()
            } else if v > w[1] {
                w[1].clone()
            } else {
                v
            }
        } else {
            w[0].clone()
        };
        let f = &aa * &t * &t + &bb * &t + &cc;
        if f < *delta_sq {
            return false;
        }
    }
    true
}

/// Whether the exact world point `x` is a valid Δ = 0 location: inside the
/// closed grid box, not in the interior of O and not a pinch.
pub fn point_valid_zero<const D: usize>(g: &Grid<D>, frame: &Frame<D>, x: &[Q; D]) -> bool {
    let guess = frame.guess(x);
    let shape = g.shape();
    let mut low = [0i64; D];
    let mut planes = 0u8;
    for a in 0..D {
        let (k, on) = frame.locate(a, &x[a], guess[a]);
        let n = shape[a] as i64;
        if k < 0 || k > n || (k == n && !on) {
            return false;
        }
        if on {
            planes |= 1 << a;
            low[a] = k - 1;
        } else {
            low[a] = k;
        }
    }
    cube_valid(g, &low, planes)
}

/// The exact Δ = 0 rule for the segment `p → q` (world, exact), on the
/// parameter ranges `ranges` (each `[t0, t1] ⊆ [0, 1]`): every point there is
/// valid. The validity of a point depends only on which cells' closures
/// contain it, which is constant between consecutive plane crossings, so it
/// suffices to test the range ends, every crossing and one point of every
/// piece between crossings. Cost grows with the planes crossed in the ranges.
pub fn segment_valid_zero<const D: usize>(
    g: &Grid<D>,
    frame: &Frame<D>,
    p: &[Q; D],
    q: &[Q; D],
    ranges: &[(Q, Q)],
) -> bool {
    let at = |t: &Q| -> [Q; D] { std::array::from_fn(|a| &p[a] + t * (&q[a] - &p[a])) };
    let two = qi(2);
    for (t0, t1) in ranges {
        let (x0, x1) = (at(t0), at(t1));
        let (g0, g1) = (frame.guess(&x0), frame.guess(&x1));
        let mut ts = vec![t0.clone(), t1.clone()];
        for a in 0..D {
            let d = &q[a] - &p[a];
            if d.is_zero() {
                continue;
            }
            let (ka, _) = frame.locate(a, &x0[a], g0[a]);
            let (kb, _) = frame.locate(a, &x1[a], g1[a]);
            for k in ka.min(kb)..=ka.max(kb) + 1 {
                let t = (frame.plane(a, k) - &p[a]) / &d;
                if t > *t0 && t < *t1 {
                    ts.push(t);
                }
            }
        }
        ts.sort();
        ts.dedup();
        if !point_valid_zero(g, frame, &at(&ts[0])) {
            return false;
        }
        for w in ts.windows(2) {
            if !point_valid_zero(g, frame, &at(&w[1]))
                || !point_valid_zero(g, frame, &at(&((&w[0] + &w[1]) / &two)))
            {
                return false;
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::grid_from_rows as grid;

    fn qp(x: [f64; 2]) -> [Q; 2] {
        point(&x)
    }

    #[test]
    fn segment_box_distance_is_exact() {
        let lo = qp([1.0, 1.0]);
        let hi = qp([2.0, 2.0]);
        // horizontal segment at y = 2.5: distance exactly 0.5
        let (p, q) = (qp([0.0, 2.5]), qp([3.0, 2.5]));
        assert!(segment_box_clear(&p, &q, &lo, &hi, &(q_(0.5) * q_(0.5))));
        let above = q_(0.5) + Q::new(BigInt::from(1), BigInt::from(1u64) << 80);
        assert!(!segment_box_clear(&p, &q, &lo, &hi, &(&above * &above)));
        // a diagonal passing the corner (2, 2) at distance 3/5 (3-4-5 direction)
        let (p, q) = (
            qp([2.0 - 4.0, 2.0 + 3.0 + 0.75]),
            qp([2.0 + 4.0, 2.0 - 3.0 + 0.75]),
        );
        // line 3x + 4y = 3·2 + 4·2.75 = 17; distance of (2,2) is |6 + 8 − 17| / 5 = 3/5
        let d = Q::new(BigInt::from(3), BigInt::from(5));
        assert!(segment_box_clear(&p, &q, &lo, &hi, &(&d * &d)));
        let d2 = &d * &d + Q::new(BigInt::from(1), BigInt::from(1u64) << 100);
        assert!(!segment_box_clear(&p, &q, &lo, &hi, &d2));
    }

    fn q_(x: f64) -> Q {
        q(x)
    }

    #[test]
    fn clip_and_zero_rules() {
        let g = grid(&["....", ".@..", "..@.", "...."]);
        let f = Frame::new(&g);
        let all = [(Q::zero(), qi(1))];
        // touching the top edge of (1,1) along y = 1 is valid; slipping through the pinch (2,2) is not
        assert!(segment_valid_zero(
            &g,
            &f,
            &qp([0.0, 1.0]),
            &qp([4.0, 1.0]),
            &all
        ));
        assert!(!segment_valid_zero(
            &g,
            &f,
            &qp([1.5, 2.5]),
            &qp([2.5, 1.5]),
            &all
        ));
        assert!(!segment_valid_zero(
            &g,
            &f,
            &qp([0.5, 0.5]),
            &qp([3.5, 3.5]),
            &all
        ));
        assert!(!point_valid_zero(&g, &f, &qp([2.0, 2.0])));
        assert!(point_valid_zero(&g, &f, &qp([1.0, 1.0])));
    }
}
