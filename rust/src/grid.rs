//! The occupancy grid: an immutable model of the obstacle set O.
//!
//! Besides the occupancy bits the grid keeps a run-length encoding of the
//! occupied cells along the last axis ("pillars"): every pillar (one cell of
//! the first `D - 1` axes) stores its maximal runs of occupied cells as
//! half-open index ranges `[a, b)`, i.e. closed boxes `[a, b]` along the
//! last axis. Exact point and segment distances to O enumerate runs instead
//! of cells (`clearance.rs`), which is both exact and cheap.

use crate::error::{invalid, Result};

/// Largest grid accepted, in cells (guards memory: 1 byte + runs per cell).
pub const MAX_CELLS: usize = 1 << 28;

/// Largest float spacing of the coordinates inside a grid box, as a fraction
/// of the cell side (2⁻¹⁶).
pub const RESOLVABLE: f64 = 1.0 / (1u64 << 16) as f64;

/// An immutable `D`-dimensional occupancy grid (`D` = 2 or 3).
#[derive(Debug, Clone)]
pub struct Grid<const D: usize> {
    shape: [usize; D],
    strides: [usize; D],
    occ: Vec<bool>,
    resolution: f64,
    origin: [f64; D],
    run_start: Vec<u32>,
    runs: Vec<[u32; 2]>,
    n_occupied: usize,
    /// Per axis, the snapping tolerance of [`Grid::to_cell_units_snapped`], cells.
    snap_tol: [f64; D],
    /// Valid Δ = 0 moves per cell of the cell-centre graph, built on first use.
    pub(crate) zero_moves: std::sync::OnceLock<Vec<u32>>,
}

impl<const D: usize> Grid<D> {
    /// Builds a grid from C-order occupancy (`occ.len() == prod(shape)`, last
    /// axis contiguous), the cell side `resolution` (m) and the world
    /// coordinate `origin` (m) of the grid's corner at index 0.
    pub fn new(
        occ: Vec<bool>,
        shape: [usize; D],
        resolution: f64,
        origin: [f64; D],
    ) -> Result<Self> {
        if D == 0 || D > 3 {
            return Err(invalid(format!("grid must be 2D or 3D, got {D}D")));
        }
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(invalid(format!(
                "resolution must be finite and > 0, got {resolution}"
            )));
        }
        for (a, &o) in origin.iter().enumerate() {
            if !o.is_finite() {
                return Err(invalid(format!("origin[{a}] must be finite, got {o}")));
            }
        }
        let mut n: usize = 1;
        let mut snap_tol = [0.0; D];
        for (a, &s) in shape.iter().enumerate() {
            if s == 0 {
                return Err(invalid(format!("grid is empty: shape[{a}] = 0")));
            }
            if s > u32::MAX as usize / 2 {
                return Err(invalid(format!("shape[{a}] = {s} is too large")));
            }
            n = n.saturating_mul(s);
            // The grid box must be finite and its cells far wider than the
            // float spacing of the coordinates there (the world certificate
            // moves waypoints by single ulps; `certify.rs`).
            let upper = origin[a] + s as f64 * resolution;
            let big = origin[a].abs().max(upper.abs());
            let spacing = big.next_up() - big;
            if !upper.is_finite() || spacing > resolution * RESOLVABLE {
                return Err(invalid(format!(
                    "origin[{a}] = {:e} with resolution {resolution:e} m: float64 coordinates near \
                     {big:e} m are {spacing:e} m apart, too coarse to resolve cells of \
                     {resolution} m (move the origin closer to the map or use larger cells)",
                    origin[a]
                )));
            }
            snap_tol[a] = 8.0 * f64::EPSILON * (big / resolution + s as f64);
        }
        if n > MAX_CELLS {
            return Err(invalid(format!(
                "grid of {n} cells exceeds the limit of {MAX_CELLS} cells; use a coarser resolution"
            )));
        }
        if occ.len() != n {
            return Err(invalid(format!(
                "occupancy has {} values but shape {:?} needs {n}",
                occ.len(),
                shape
            )));
        }
        let mut strides = [1usize; D];
        for a in (0..D.saturating_sub(1)).rev() {
            strides[a] = strides[a + 1] * shape[a + 1];
        }
        let nz = shape[D - 1];
        let npillars = n / nz;
        let mut run_start = Vec::with_capacity(npillars + 1);
        let mut runs = Vec::new();
        let mut n_occupied = 0;
        for p in 0..npillars {
            run_start.push(runs.len() as u32);
            let col = &occ[p * nz..(p + 1) * nz];
            let mut k = 0;
            while k < nz {
                if col[k] {
                    let a = k;
                    while k < nz && col[k] {
                        k += 1;
                    }
                    n_occupied += k - a;
                    runs.push([a as u32, k as u32]);
                } else {
                    k += 1;
                }
            }
        }
        run_start.push(runs.len() as u32);
        if runs.len() > u32::MAX as usize {
            return Err(invalid("too many occupied runs"));
        }
        Ok(Self {
            shape,
            strides,
            occ,
            resolution,
            origin,
            run_start,
            runs,
            n_occupied,
            snap_tol,
            zero_moves: std::sync::OnceLock::new(),
        })
    }

    /// Number of cells per axis.
    pub fn shape(&self) -> [usize; D] {
        self.shape
    }
    /// C-order strides in cells.
    pub fn strides(&self) -> [usize; D] {
        self.strides
    }
    /// Cell side, metres.
    pub fn resolution(&self) -> f64 {
        self.resolution
    }
    /// World coordinate of the grid corner at index 0, metres.
    pub fn origin(&self) -> [f64; D] {
        self.origin
    }
    /// Total number of cells.
    pub fn len(&self) -> usize {
        self.occ.len()
    }
    /// Always false: empty grids are rejected at construction.
    pub fn is_empty(&self) -> bool {
        self.occ.is_empty()
    }
    /// Number of occupied cells.
    pub fn n_occupied(&self) -> usize {
        self.n_occupied
    }
    /// The occupancy bits, C order.
    pub fn occupancy(&self) -> &[bool] {
        &self.occ
    }

    /// Linear index of an in-bounds cell.
    #[inline]
    pub fn index(&self, c: [usize; D]) -> usize {
        let mut k = 0;
        for a in 0..D {
            k += c[a] * self.strides[a];
        }
        k
    }

    /// Inverse of [`Grid::index`].
    #[inline]
    pub fn cell_of_index(&self, mut k: usize) -> [usize; D] {
        let mut c = [0usize; D];
        for a in 0..D {
            c[a] = k / self.strides[a];
            k -= c[a] * self.strides[a];
        }
        c
    }

    /// Whether cell `c` (possibly out of bounds) is blocked; outside counts as blocked.
    #[inline]
    pub fn blocked(&self, c: [i64; D]) -> bool {
        let mut k = 0usize;
        for a in 0..D {
            if c[a] < 0 || c[a] as usize >= self.shape[a] {
                return true;
            }
            k += c[a] as usize * self.strides[a];
        }
        self.occ[k]
    }

    /// Runs `[a, b)` of occupied cells along the last axis in pillar `p`
    /// (pillar index = linear index over the first `D - 1` axes).
    #[inline]
    pub fn pillar_runs(&self, p: usize) -> &[[u32; 2]] {
        let s = self.run_start[p] as usize;
        let e = self.run_start[p + 1] as usize;
        &self.runs[s..e]
    }

    /// World metres → cell units.
    #[inline]
    pub fn to_cell_units(&self, x: &[f64; D]) -> [f64; D] {
        let mut u = [0.0; D];
        for a in 0..D {
            u[a] = (x[a] - self.origin[a]) / self.resolution;
        }
        u
    }

    /// World metres → cell units, with coordinates within float rounding of
    /// the half-cell lattice snapped onto it. World points such as
    /// `origin + 3 s` rarely convert to exact multiples (e.g.
    /// `(0.05 - -1.5) / 0.05`), and the Δ = 0 rules depend on whether a point
    /// lies exactly on a grid plane. The tolerance ([`Grid::snap_tolerance`])
    /// is 8 ε (|x|max / s + n) cells per axis — a few units in the last place
    /// of the coordinates, never a physical distance.
    #[inline]
    pub fn to_cell_units_snapped(&self, x: &[f64; D]) -> [f64; D] {
        let mut u = self.to_cell_units(x);
        for (a, v) in u.iter_mut().enumerate() {
            let r = (*v * 2.0).round() / 2.0;
            if (*v - r).abs() <= self.snap_tol[a] {
                *v = r;
            }
        }
        u
    }

    /// The snapping tolerance of axis `a`, cells (see
    /// [`Grid::to_cell_units_snapped`]).
    pub fn snap_tolerance(&self, a: usize) -> f64 {
        self.snap_tol[a]
    }

    /// Cell units → world metres, correctly rounded (one rounding of the
    /// exact `origin + u·resolution`).
    #[inline]
    pub fn to_world(&self, u: &[f64; D]) -> [f64; D] {
        let mut x = [0.0; D];
        for a in 0..D {
            x[a] = u[a].mul_add(self.resolution, self.origin[a]);
        }
        x
    }

    /// Whether the point (cell units) lies in the closed grid box `[0, n]`.
    #[inline]
    pub fn contains(&self, u: &[f64; D]) -> bool {
        (0..D).all(|a| u[a] >= 0.0 && u[a] <= self.shape[a] as f64)
    }

    /// The cell containing `u` (cell units), clamped into the grid.
    #[inline]
    pub fn cell_containing(&self, u: &[f64; D]) -> [usize; D] {
        let mut c = [0usize; D];
        for a in 0..D {
            let f = u[a].floor();
            c[a] = if f < 0.0 {
                0
            } else {
                (f as usize).min(self.shape[a] - 1)
            };
        }
        c
    }

    /// Cell centre in cell units.
    #[inline]
    pub fn centre(c: [usize; D]) -> [f64; D] {
        let mut u = [0.0; D];
        for a in 0..D {
            u[a] = c[a] as f64 + 0.5;
        }
        u
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_match_occupancy() {
        let occ = vec![
            true, true, false, true, //
            false, false, false, false, //
            true, true, true, true,
        ];
        let g = Grid::<2>::new(occ, [3, 4], 1.0, [0.0, 0.0]).unwrap();
        assert_eq!(g.pillar_runs(0), &[[0, 2], [3, 4]]);
        assert!(g.pillar_runs(1).is_empty());
        assert_eq!(g.pillar_runs(2), &[[0, 4]]);
        assert_eq!(g.n_occupied(), 7);
        assert!(g.blocked([-1, 0]));
        assert!(g.blocked([0, 0]));
        assert!(!g.blocked([1, 3]));
        assert_eq!(g.index([2, 1]), 9);
        assert_eq!(g.cell_of_index(9), [2, 1]);
    }

    #[test]
    fn rejects_bad_input() {
        assert!(Grid::<2>::new(vec![], [0, 3], 1.0, [0.0, 0.0]).is_err());
        assert!(Grid::<2>::new(vec![false; 4], [2, 2], -1.0, [0.0, 0.0]).is_err());
        assert!(Grid::<2>::new(vec![false; 4], [2, 2], f64::NAN, [0.0, 0.0]).is_err());
        assert!(Grid::<2>::new(vec![false; 3], [2, 2], 1.0, [0.0, 0.0]).is_err());
        assert!(Grid::<2>::new(vec![false; 4], [2, 2], 1.0, [f64::INFINITY, 0.0]).is_err());
    }
}
