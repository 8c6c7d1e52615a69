//! The cell-centre graph shared by A*, Theta* and Lazy Theta*: nodes are
//! cells (id = linear index), moves go to the 8 (2D) or 26 (3D) neighbours.
//!
//! * Δ = 0: a node is a free cell; a move is valid iff every cell of the
//!   move's bounding box is free (MovingAI: no corner cutting). The move
//!   masks are computed once per grid, in parallel, and cached on it.
//! * Δ > 0: a node needs D(centre) ≥ Δ and a move needs a Δ-safe segment.
//!   Node clearances are cached per query; a move between nodes whose
//!   clearances both exceed Δ + |move|/2 is safe by the 1-Lipschitz bound
//!   (every point of it is within |move|/2 of an endpoint), otherwise the
//!   exact segment clearance decides.

use rayon::prelude::*;

use super::Workspace;
use crate::clearance::{point_clearance, segment_clearance_capped};
use crate::grid::Grid;

/// One neighbour offset.
#[derive(Debug, Clone, Copy)]
pub struct Move<const D: usize> {
    /// Offset in cells.
    pub off: [i64; D],
    /// Linear-index offset.
    pub lin: isize,
    /// Euclidean length, cells.
    pub cost: f64,
}

/// The 3^D − 1 neighbour moves of a grid.
pub fn moves<const D: usize>(g: &Grid<D>) -> Vec<Move<D>> {
    let mut out = Vec::new();
    let n = 3usize.pow(D as u32);
    let strides = g.strides();
    for code in 0..n {
        // Lexicographic order, last axis fastest (as `itertools.product`), so
        // the reference planners visit neighbours in the same order.
        let mut off = [0i64; D];
        let mut c = code;
        for o in off.iter_mut().rev() {
            *o = (c % 3) as i64 - 1;
            c /= 3;
        }
        if off.iter().all(|&o| o == 0) {
            continue;
        }
        let lin: isize = (0..D).map(|a| off[a] as isize * strides[a] as isize).sum();
        let cost = (off.iter().filter(|&&o| o != 0).count() as f64).sqrt();
        out.push(Move { off, lin, cost });
    }
    out
}

/// Octile distance (its 3D analogue in 3D), cells: the exact 8/26-connected
/// distance on an empty grid — an admissible, consistent A* heuristic.
#[inline]
pub fn octile<const D: usize>(a: &[f64; D], b: &[f64; D]) -> f64 {
    const S2: f64 = std::f64::consts::SQRT_2;
    let x = (a[0] - b[0]).abs();
    let y = (a[1] - b[1]).abs();
    if D == 2 {
        let (lo, hi) = if x < y { (x, y) } else { (y, x) };
        return (S2 - 1.0) * lo + hi;
    }
    let z = (a[D - 1] - b[D - 1]).abs();
    let hi = x.max(y).max(z);
    let lo = x.min(y).min(z);
    let mid = x + y + z - hi - lo;
    const S3: f64 = 1.732_050_807_568_877_2;
    S3 * lo + S2 * (mid - lo) + (hi - mid)
}

fn zero_move_mask<const D: usize>(g: &Grid<D>, mv: &[Move<D>], c: [usize; D]) -> u32 {
    let ci = c.map(|x| x as i64);
    if g.blocked(ci) {
        return 0;
    }
    let mut mask = 0u32;
    'moves: for (k, m) in mv.iter().enumerate() {
        // every cell c + s, s_a in {0, off_a}
        let mut nz = [0usize; 3];
        let mut cnt = 0;
        for a in 0..D {
            if m.off[a] != 0 {
                nz[cnt] = a;
                cnt += 1;
            }
        }
        for sub in 1..(1u32 << cnt) {
            let mut cell = ci;
            for (j, &a) in nz[..cnt].iter().enumerate() {
                if sub >> j & 1 == 1 {
                    cell[a] += m.off[a];
                }
            }
            if g.blocked(cell) {
                continue 'moves;
            }
        }
        mask |= 1 << k;
    }
    mask
}

/// The cell graph for one Δ.
pub struct CellGraph<'a, const D: usize> {
    /// The grid.
    pub grid: &'a Grid<D>,
    /// Margin, cell units.
    pub delta: f64,
    /// Neighbour moves.
    pub moves: Vec<Move<D>>,
    zero: Option<&'a [u32]>,
    cap: f64,
}

impl<'a, const D: usize> CellGraph<'a, D> {
    /// Builds (or fetches the cached) graph for margin `delta` (cell units).
    pub fn new(grid: &'a Grid<D>, delta: f64) -> Self {
        let mv = moves(grid);
        let zero = if delta == 0.0 {
            Some(
                grid.zero_moves
                    .get_or_init(|| {
                        (0..grid.len())
                            .into_par_iter()
                            .with_min_len(4096)
                            .map(|k| zero_move_mask(grid, &mv, grid.cell_of_index(k)))
                            .collect()
                    })
                    .as_slice(),
            )
        } else {
            None
        };
        let cap = delta + (D as f64).sqrt() / 2.0 + 1e-9;
        Self {
            grid,
            delta,
            moves: mv,
            zero,
            cap,
        }
    }

    /// The precomputed Δ = 0 move mask of node `k` (bit j = `moves[j]` is
    /// valid), or `None` for Δ > 0. Lets a search inline its hot loop.
    #[inline]
    pub fn zero_mask(&self, k: usize) -> Option<u32> {
        self.zero.map(|z| z[k])
    }

    /// Node clearance, cached in the workspace (conservatively rounded down
    /// to f32; capped a little above Δ + half the longest move).
    #[inline]
    fn node_clearance(&self, ws: &mut Workspace, k: usize) -> f64 {
        if let Some(v) = ws.cached(k) {
            return v as f64;
        }
        let c = Grid::<D>::centre(self.grid.cell_of_index(k));
        let v = point_clearance(self.grid, &c, self.cap).0;
        let mut f = v as f32;
        if f as f64 > v {
            f = f.next_down();
        }
        ws.store(k, f);
        f as f64
    }

    /// Whether cell `k` is a node of the graph.
    #[inline]
    pub fn node_ok(&self, ws: &mut Workspace, k: usize) -> bool {
        match self.zero {
            Some(_) => !self.grid.occupancy()[k],
            None => self.node_clearance(ws, k) >= self.delta,
        }
    }

    /// Calls `f(ws, neighbour id, neighbour cell, move cost)` for every valid
    /// move out of node `k` (cell `c`, which must itself be a node).
    #[inline]
    pub fn for_each_move(
        &self,
        ws: &mut Workspace,
        k: usize,
        c: [usize; D],
        mut f: impl FnMut(&mut Workspace, usize, [usize; D], f64),
    ) {
        if let Some(z) = self.zero {
            let mut mask = z[k];
            while mask != 0 {
                let j = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                let m = &self.moves[j];
                let mut n = c;
                for a in 0..D {
                    n[a] = (n[a] as i64 + m.off[a]) as usize;
                }
                f(ws, (k as isize + m.lin) as usize, n, m.cost);
            }
            return;
        }
        let ck = self.node_clearance(ws, k);
        let shape = self.grid.shape();
        for m in &self.moves {
            let mut n = [0usize; D];
            let mut inside = true;
            for a in 0..D {
                let x = c[a] as i64 + m.off[a];
                if x < 0 || x as usize >= shape[a] {
                    inside = false;
                    break;
                }
                n[a] = x as usize;
            }
            if !inside {
                continue;
            }
            let kn = (k as isize + m.lin) as usize;
            let cn = self.node_clearance(ws, kn);
            if cn < self.delta {
                continue;
            }
            let ok = ck.min(cn) >= self.delta + 0.5 * m.cost || {
                let p = Grid::<D>::centre(c);
                let q = Grid::<D>::centre(n);
                segment_clearance_capped(self.grid, &p, &q, self.delta, Some(self.delta))
                    >= self.delta
            };
            if ok {
                f(ws, kn, n, m.cost);
            }
        }
    }
}
