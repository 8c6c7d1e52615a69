//! The half-cell lattice of one grid and one margin Δ: the exact clearance D
//! at every lattice node, the node validity bits, and (2D) the row/column
//! bitsets the jump scans read 64 nodes at a time.
//!
//! Node ids are C-order indices over the *padded* lattice: lattice point
//! `c` (doubled coordinates, `c_a ∈ [0, 2 n_a]`, point `u = c / 2` in cell
//! units) has padded coordinates `c + 1`, and the ring of padding nodes
//! around the lattice is invalid, so neighbour lookups never leave the
//! arrays.
//!
//! Exact D by one EDT: the nearest point of a closed integer box (an
//! occupied cell, or the outside of the grid, a union of half-spaces at
//! integer planes) to a half-integer point is its clamp onto the box, again
//! a half-integer point. So D at lattice nodes is the distance to the set of
//! lattice points lying in a closed occupied box or on the grid boundary,
//! which a separable squared EDT (Felzenszwalb–Huttenlocher) on the lattice
//! computes exactly in integers. The value kept per node is `4 D²` (the
//! squared distance in lattice steps), saturated at `u16::MAX`, i.e. exact
//! for D < 127.99 cells, and is turned into the validity bits and a linear
//! `floor(256 D)` kept for the clearance penalty.

use rayon::prelude::*;

use super::rules::{Memo, Rules};
use crate::clearance::point_clearance;
use crate::grid::Grid;

/// Saturation value of the stored `4 D²`.
pub(super) const SAT: u16 = u16::MAX;
/// Largest padded lattice accepted (nodes); beyond it `build` records an error.
pub(super) const MAX_NODES: usize = 1 << 30;
/// Bit offset of padded coordinate 0 in a 2D scan row (leaves room for
/// 64-bit windows that start before the row).
pub(super) const OFF: usize = 64;

/// Per-(grid, Δ) precomputed lattice data for [`hevc`](super::hevc):
/// immutable, `Send + Sync`, cache it per grid and margin.
#[derive(Debug, Clone)]
pub struct Lattice<const D: usize> {
    pub(super) delta: f64,
    pub(super) grid_shape: [usize; D],
    pub(super) grid_occupied: usize,
    /// Padded lattice shape, `2 n_a + 3`.
    pub(super) pshape: [usize; D],
    /// C-order strides of the padded lattice.
    pub(super) pstrides: [usize; D],
    /// Number of padded nodes.
    pub(super) plen: usize,
    /// `floor(256 D)` per padded node (0 on padding), saturated at
    /// `u16::MAX` (D ≥ 255.99 cells): a lower bound of D within 1/256 cell,
    /// used by the clearance penalty (validity uses the exact values).
    pub(super) dq: Vec<u16>,
    /// Validity bit per padded node.
    pub(super) valid: Vec<u64>,
    /// 3D: "this node and its 26 neighbours are valid" bit per padded node.
    pub(super) interior: Vec<u64>,
    /// 3D: per axis `a` and direction (`2a` negative, `2a + 1` positive), one
    /// bit line per axis-parallel lattice line: a node's bit is set when a
    /// straight jump in that direction must stop there (the node is invalid,
    /// or has a forced neighbour for that arrival direction). Line `l` (the
    /// other coordinates in C order) is at words `l * line_words[a] ..`,
    /// coordinate `c_a` at bit `c_a + OFF`.
    pub(super) stops: Vec<Vec<u64>>,
    pub(super) line_words: Vec<usize>,
    /// 2D: validity rows along axis 1, one per padded axis-0 index,
    /// `row_words` words each, padded axis-1 coordinate `b` at bit `b + OFF`.
    pub(super) rows: Vec<u64>,
    pub(super) row_words: usize,
    /// 2D: validity columns along axis 0 (the transpose of `rows`).
    pub(super) cols: Vec<u64>,
    pub(super) col_words: usize,
    /// 2D: convex corners of the obstacle union (vertices with exactly one
    /// blocked cell of four; outside counts as blocked), one column of bits
    /// over y per x, `corner_words` words each.
    pub(super) corners: Vec<u64>,
    pub(super) corner_words: usize,
    /// 2D: the convex corners with their bucket index, for the exact
    /// length-only search.
    pub(super) convex: Option<crate::search::tangent::Corners>,
    /// Set when the lattice could not be built (too large).
    pub(super) error: Option<String>,
    /// Seconds spent in `build`.
    pub(super) build_s: f64,
}

#[inline]
pub(super) fn bit(v: &[u64], i: usize) -> bool {
    v[i >> 6] >> (i & 63) & 1 == 1
}

struct SyncPtr<T>(*mut T);
unsafe impl<T> Sync for SyncPtr<T> {}
unsafe impl<T> Send for SyncPtr<T> {}
impl<T> SyncPtr<T> {
    #[inline]
    fn get(&self) -> *mut T {
        self.0
    }
}

/// One 1D lower-envelope pass: `out[p] = min_q f[q] + (p - q)²`, with
/// `u32::MAX` in `f` meaning "no seed"; results saturate at `SAT`.
fn envelope(f: &[u32], out: &mut [u32], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    let mut k = 0usize;
    for q in 0..n {
        if f[q] == u32::MAX {
            continue;
        }
        let fq = f[q] as i64 + (q * q) as i64;
        let mut s;
        loop {
            if k == 0 {
                s = f64::NEG_INFINITY;
                break;
            }
            let r = v[k - 1];
            let fr = f[r] as i64 + (r * r) as i64;
            s = (fq - fr) as f64 / (2 * (q - r)) as f64;
            if s <= z[k - 1] {
                k -= 1;
            } else {
                break;
            }
        }
        v[k] = q;
        z[k] = s;
        k += 1;
    }
    let mut j = 0usize;
    for (p, o) in out.iter_mut().enumerate() {
        if k == 0 {
            *o = u32::MAX;
            continue;
        }
        while j + 1 < k && z[j + 1] <= p as f64 {
            j += 1;
        }
        let r = v[j];
        let dp = p as i64 - r as i64;
        let val = f[r] as i64 + dp * dp;
        *o = if val >= SAT as i64 {
            u32::MAX
        } else {
            val as u32
        };
    }
}

/// In-place separable squared EDT over a C-order array of `4 D²` values
/// (`SAT` = no seed yet), along every axis.
fn edt_inplace<const D: usize>(d4: &mut [u16], shape: [usize; D], strides: [usize; D]) {
    let len = d4.len();
    for a in 0..D {
        let n = shape[a];
        let stride = strides[a];
        let outer = len / (n * stride);
        // Lines along axis a: (outer index o, inner offset i < stride).
        // Blocks of up to 32 consecutive inner offsets share cache lines.
        const B: usize = 32;
        let nblocks = stride.div_ceil(B);
        let ptr = SyncPtr(d4.as_mut_ptr());
        (0..outer * nblocks).into_par_iter().for_each_init(
            || {
                (
                    vec![0u32; n * B],
                    vec![0u32; n],
                    vec![0u32; n],
                    vec![0usize; n],
                    vec![0f64; n],
                )
            },
            |(buf, f, out, v, z), t| {
                let o = t / nblocks;
                let i0 = (t % nblocks) * B;
                let i1 = (i0 + B).min(stride);
                let w = i1 - i0;
                let base = o * n * stride;
                let p = ptr.get();
                // Gather (disjoint per task: each task owns its lines).
                for k in 0..n {
                    let row = base + k * stride + i0;
                    for i in 0..w {
                        // SAFETY: index < len; lines of different tasks are disjoint.
                        let x = unsafe { *p.add(row + i) };
                        buf[i * n + k] = if x == SAT { u32::MAX } else { x as u32 };
                    }
                }
                for i in 0..w {
                    f.copy_from_slice(&buf[i * n..(i + 1) * n]);
                    envelope(f, out, v, z);
                    buf[i * n..(i + 1) * n].copy_from_slice(out);
                }
                for k in 0..n {
                    let row = base + k * stride + i0;
                    for i in 0..w {
                        let x = buf[i * n + k];
                        let y = if x >= SAT as u32 { SAT } else { x as u16 };
                        // SAFETY: as above.
                        unsafe { *p.add(row + i) = y };
                    }
                }
            },
        );
    }
}

/// Face-connectivity of free-cell sets of the `2^m` cells around a point:
/// `conn[m][mask]` is true when `mask` is non-empty and face-connected.
fn conn_tables() -> [Vec<bool>; 4] {
    let mut out: [Vec<bool>; 4] = Default::default();
    for (m, t) in out.iter_mut().enumerate() {
        let n = 1usize << m;
        *t = (0..(1usize << n))
            .map(|mask| {
                if mask == 0 {
                    return false;
                }
                let first = mask & mask.wrapping_neg();
                let mut reach = first;
                loop {
                    let mut next = reach;
                    for c in 0..n {
                        if reach >> c & 1 == 1 {
                            for b in 0..m {
                                next |= 1 << (c ^ (1 << b));
                            }
                        }
                    }
                    next &= mask;
                    if next == reach {
                        break;
                    }
                    reach = next;
                }
                reach == mask
            })
            .collect();
    }
    out
}

impl<const D: usize> Lattice<D> {
    /// Builds the lattice of `g` for margin `delta` (cell units; a negative
    /// or non-finite margin builds the Δ = 0 lattice, and
    /// [`hevc`](super::hevc) then rejects queries whose Δ differs).
    pub fn build(g: &Grid<D>, delta: f64) -> Lattice<D> {
        let t0 = std::time::Instant::now();
        let gs = g.shape();
        let mut pshape = [0usize; D];
        for a in 0..D {
            pshape[a] = 2 * gs[a] + 3;
        }
        let mut pstrides = [1usize; D];
        for a in (0..D.saturating_sub(1)).rev() {
            pstrides[a] = pstrides[a + 1] * pshape[a + 1];
        }
        let plen = pshape.iter().try_fold(1usize, |acc, &s| acc.checked_mul(s));
        let mut lat = Lattice {
            delta,
            grid_shape: gs,
            grid_occupied: g.n_occupied(),
            pshape,
            pstrides,
            plen: 0,
            dq: Vec::new(),
            valid: Vec::new(),
            interior: Vec::new(),
            stops: Vec::new(),
            line_words: Vec::new(),
            rows: Vec::new(),
            row_words: 0,
            cols: Vec::new(),
            col_words: 0,
            corners: Vec::new(),
            corner_words: 0,
            convex: None,
            error: None,
            build_s: 0.0,
        };
        let plen = match plen {
            Some(n) if n <= MAX_NODES => n,
            _ => {
                lat.error = Some(format!(
                    "grid {gs:?} is too large for the HEVC half-cell lattice (limit {MAX_NODES} nodes)"
                ));
                return lat;
            }
        };
        lat.plen = plen;
        let d = if delta.is_finite() && delta > 0.0 {
            delta
        } else {
            0.0
        };
        let mut d4 = seeds(g, pshape, pstrides);
        edt_inplace(&mut d4, pshape, pstrides);
        lat.valid = validity(g, &d4, pshape, pstrides, d);
        // 4D² -> floor(256 D), in place
        d4.par_iter_mut().for_each(|v| {
            *v = if *v == SAT {
                u16::MAX
            } else {
                ((*v as f64).sqrt() * 128.0).floor().min(u16::MAX as f64) as u16
            };
        });
        lat.dq = d4;
        if D == 3 {
            lat.interior = interior_bits(&lat.valid, pshape, pstrides);
            lat.build_stops();
        }
        if D == 2 {
            lat.build_scan_bitsets();
            lat.build_corners(g);
            let g2 = (g as &dyn std::any::Any)
                .downcast_ref::<Grid<2>>()
                .expect("2D grid");
            lat.convex = Some(crate::search::tangent::Corners::of(g2));
        }
        lat.build_s = t0.elapsed().as_secs_f64();
        lat
    }

    /// The margin Δ (cell units) this lattice was built for.
    pub fn delta(&self) -> f64 {
        self.delta
    }

    /// Seconds `build` took.
    pub fn build_seconds(&self) -> f64 {
        self.build_s
    }

    /// Number of valid lattice nodes.
    pub fn n_valid(&self) -> usize {
        self.valid.iter().map(|w| w.count_ones() as usize).sum()
    }

    /// Whether lattice point `c` (doubled coordinates) is a node (D ≥ Δ, or
    /// the Δ = 0 point rule).
    pub fn is_node(&self, c: [usize; D]) -> bool {
        if self.error.is_some() {
            return false;
        }
        let mut id = 0;
        for a in 0..D {
            if c[a] > 2 * self.grid_shape[a] {
                return false;
            }
            id += (c[a] + 1) * self.pstrides[a];
        }
        bit(&self.valid, id)
    }

    /// D at a padded node id, a lower bound within 1/256 cell.
    #[inline]
    pub(super) fn dval(&self, id: u32) -> f32 {
        self.dq[id as usize] as f32 * (1.0 / 256.0)
    }

    #[inline]
    pub(super) fn is_valid(&self, id: u32) -> bool {
        bit(&self.valid, id as usize)
    }

    #[inline]
    pub(super) fn is_interior(&self, id: u32) -> bool {
        bit(&self.interior, id as usize)
    }

    /// Padded coordinates of a node id.
    #[inline]
    pub(super) fn pcoords(&self, id: u32) -> [usize; D] {
        let mut k = id as usize;
        let mut c = [0usize; D];
        for a in 0..D {
            c[a] = k / self.pstrides[a];
            k -= c[a] * self.pstrides[a];
        }
        c
    }

    /// The point (cell units) of a node id.
    #[inline]
    pub(super) fn point(&self, id: u32) -> [f64; D] {
        let c = self.pcoords(id);
        let mut u = [0.0; D];
        for a in 0..D {
            u[a] = (c[a] as f64 - 1.0) * 0.5;
        }
        u
    }

    /// Node id of a point whose coordinates are exact multiples of ½ inside
    /// the closed grid box, else `None`.
    pub(super) fn id_of_point(&self, u: &[f64; D]) -> Option<u32> {
        let mut id = 0usize;
        for a in 0..D {
            let c = u[a] * 2.0;
            if c != c.round() || c < 0.0 || c > (2 * self.grid_shape[a]) as f64 {
                return None;
            }
            id += (c as usize + 1) * self.pstrides[a];
        }
        Some(id as u32)
    }

    /// Bits `y0..y0+64` of corner column `x` (2D).
    #[inline]
    pub(super) fn corner_window(&self, x: usize, y0: usize) -> u64 {
        let v = &self.corners[x * self.corner_words..(x + 1) * self.corner_words];
        let (w, s) = (y0 >> 6, y0 & 63);
        if s == 0 {
            v[w]
        } else {
            (v[w] >> s) | (v[w + 1] << (64 - s))
        }
    }

    /// Line index and position of node coordinates `c` for axis `a`.
    #[inline]
    pub(super) fn line_of(&self, c: &[usize; D], a: usize) -> usize {
        let mut l = 0;
        for b in 0..D {
            if b != a {
                l = l * self.pshape[b] + c[b];
            }
        }
        l
    }

    fn build_stops(&mut self) {
        let rules = super::rules::<D>();
        let nb = rules.n;
        let lin: Vec<isize> = (0..nb)
            .map(|k| {
                (0..D)
                    .map(|b| rules.off[k][b] as isize * self.pstrides[b] as isize)
                    .sum()
            })
            .collect();
        let mut stops = Vec::with_capacity(2 * D);
        let mut words = Vec::with_capacity(D);
        for a in 0..D {
            let n = self.pshape[a];
            let lw = (n + OFF).div_ceil(64) + 2;
            let nlines = self.plen / n;
            let (pshape, pstrides) = (self.pshape, self.pstrides);
            let (valid, interior) = (&self.valid, &self.interior);
            let mut dirs = [0usize; 2];
            for (j, sgn) in [-1i32, 1].into_iter().enumerate() {
                let mut o = [0i32; D];
                o[a] = sgn;
                dirs[j] = Rules::<D>::idx(&o).unwrap();
            }
            let mut neg = vec![0u64; nlines * lw];
            let mut pos = vec![0u64; nlines * lw];
            neg.par_chunks_mut(lw)
                .zip(pos.par_chunks_mut(lw))
                .enumerate()
                .for_each_init(Memo::default, |memo, (l, (ln, lp))| {
                    let mut rest = l;
                    let mut base = 0usize;
                    for b in (0..D).rev() {
                        if b != a {
                            let cb = rest % pshape[b];
                            rest /= pshape[b];
                            base += cb * pstrides[b];
                        }
                    }
                    for k in 0..n {
                        let id = base + k * pstrides[a];
                        let i = k + OFF;
                        let (w, bitm) = (i >> 6, 1u64 << (i & 63));
                        if !bit(valid, id) {
                            ln[w] |= bitm;
                            lp[w] |= bitm;
                            continue;
                        }
                        if bit(interior, id) {
                            continue;
                        }
                        let mut pat = 0u32;
                        for (kk, &o) in lin.iter().enumerate() {
                            if bit(valid, (id as isize + o) as usize) {
                                pat |= 1 << kk;
                            }
                        }
                        if rules.forced(memo, pat, dirs[0]) {
                            ln[w] |= bitm;
                        }
                        if rules.forced(memo, pat, dirs[1]) {
                            lp[w] |= bitm;
                        }
                    }
                });
            stops.push(neg);
            stops.push(pos);
            words.push(lw);
        }
        self.stops = stops;
        self.line_words = words;
    }

    fn build_corners(&mut self, g: &Grid<D>) {
        let (w, h) = (self.grid_shape[0], self.grid_shape[D - 1]);
        self.corner_words = (h + 1).div_ceil(64) + 2;
        let cw = self.corner_words;
        let mut bits = vec![0u64; (w + 1) * cw];
        bits.par_chunks_mut(cw).enumerate().for_each(|(x, col)| {
            for y in 0..=h {
                let mut nb = 0;
                for cx in [x as i64 - 1, x as i64] {
                    for cy in [y as i64 - 1, y as i64] {
                        let mut c = [0i64; D];
                        c[0] = cx;
                        c[D - 1] = cy;
                        if g.blocked(c) {
                            nb += 1;
                        }
                    }
                }
                if nb == 1 {
                    col[y >> 6] |= 1 << (y & 63);
                }
            }
        });
        self.corners = bits;
    }

    fn build_scan_bitsets(&mut self) {
        let (pa, pb) = (self.pshape[0], self.pshape[D - 1]);
        self.row_words = (pb + OFF).div_ceil(64) + 2;
        self.col_words = (pa + OFF).div_ceil(64) + 2;
        let mut rows = vec![0u64; pa * self.row_words];
        let mut cols = vec![0u64; pb * self.col_words];
        for a in 0..pa {
            for b in 0..pb {
                if bit(&self.valid, a * self.pstrides[0] + b) {
                    let i = b + OFF;
                    rows[a * self.row_words + (i >> 6)] |= 1 << (i & 63);
                    let j = a + OFF;
                    cols[b * self.col_words + (j >> 6)] |= 1 << (j & 63);
                }
            }
        }
        self.rows = rows;
        self.cols = cols;
    }
}

/// Initial EDT array: 0 at seeds (padding, grid boundary, lattice points in
/// a closed occupied box), `SAT` elsewhere.
fn seeds<const D: usize>(g: &Grid<D>, pshape: [usize; D], pstrides: [usize; D]) -> Vec<u16> {
    let plen: usize = pshape.iter().product();
    let gs = g.shape();
    let mut out = vec![SAT; plen];
    out.par_chunks_mut(4096)
        .enumerate()
        .for_each(|(ci, chunk)| {
            for (k, o) in chunk.iter_mut().enumerate() {
                let mut id = ci * 4096 + k;
                let mut c = [0i64; D];
                let mut edge = false;
                for a in 0..D {
                    let x = id / pstrides[a];
                    id -= x * pstrides[a];
                    c[a] = x as i64 - 1;
                    if c[a] <= 0 || c[a] >= 2 * gs[a] as i64 {
                        edge = true;
                    }
                }
                if edge {
                    *o = 0;
                    continue;
                }
                // cells touching the point: even coordinate -> two cells, odd -> one
                let mut lo = [0i64; D];
                let mut even = 0u32;
                for a in 0..D {
                    if c[a] % 2 == 0 {
                        lo[a] = c[a] / 2 - 1;
                        even |= 1 << a;
                    } else {
                        lo[a] = (c[a] - 1) / 2;
                    }
                }
                let mut hit = false;
                for m in 0..(1u32 << D) {
                    if m & !even != 0 {
                        continue;
                    }
                    let mut cell = lo;
                    for a in 0..D {
                        if m >> a & 1 == 1 {
                            cell[a] += 1;
                        }
                    }
                    if g.blocked(cell) {
                        hit = true;
                        break;
                    }
                }
                if hit {
                    *o = 0;
                }
            }
        });
    out
}

/// Validity bits: Δ > 0: D ≥ Δ; Δ = 0: the pinch-aware point rule
/// (`los::point_valid_zero`), evaluated with a connectivity table.
fn validity<const D: usize>(
    g: &Grid<D>,
    d4: &[u16],
    pshape: [usize; D],
    pstrides: [usize; D],
    delta: f64,
) -> Vec<u64> {
    let plen: usize = pshape.iter().product();
    let gs = g.shape();
    let conn = conn_tables();
    let words = plen.div_ceil(64);
    let mut out = vec![0u64; words];
    let sat_d = (SAT as f64 * 0.25).sqrt();
    out.par_chunks_mut(64).enumerate().for_each(|(ci, chunk)| {
        for (wi, w) in chunk.iter_mut().enumerate() {
            let base = (ci * 64 + wi) * 64;
            for bitpos in 0..64 {
                let id0 = base + bitpos;
                if id0 >= plen {
                    break;
                }
                let mut id = id0;
                let mut c = [0i64; D];
                let mut outside = false;
                for a in 0..D {
                    let x = id / pstrides[a];
                    id -= x * pstrides[a];
                    c[a] = x as i64 - 1;
                    if c[a] < 0 || c[a] > 2 * gs[a] as i64 {
                        outside = true;
                    }
                }
                if outside {
                    continue;
                }
                let ok = if delta > 0.0 {
                    let v = d4[id0];
                    if v == SAT && delta > sat_d {
                        let mut u = [0.0; D];
                        for a in 0..D {
                            u[a] = c[a] as f64 * 0.5;
                        }
                        point_clearance(g, &u, delta).0 >= delta
                    } else {
                        (v as f64 * 0.25).sqrt() >= delta
                    }
                } else {
                    let mut lo = [0i64; D];
                    let mut axes = [0usize; 3];
                    let mut m = 0usize;
                    for a in 0..D {
                        if c[a] % 2 == 0 {
                            lo[a] = c[a] / 2 - 1;
                            axes[m] = a;
                            m += 1;
                        } else {
                            lo[a] = (c[a] - 1) / 2;
                        }
                    }
                    let mut free = 0usize;
                    for s in 0..(1usize << m) {
                        let mut cell = lo;
                        for (j, &a) in axes[..m].iter().enumerate() {
                            if s >> j & 1 == 1 {
                                cell[a] += 1;
                            }
                        }
                        if !g.blocked(cell) {
                            free |= 1 << s;
                        }
                    }
                    conn[m][free]
                };
                if ok {
                    *w |= 1 << bitpos;
                }
            }
        }
    });
    out
}

/// "Node and all 26 neighbours valid" bits (3D), by a separable 3-wide
/// erosion over bytes.
fn interior_bits<const D: usize>(
    valid: &[u64],
    pshape: [usize; D],
    pstrides: [usize; D],
) -> Vec<u64> {
    let plen: usize = pshape.iter().product();
    let mut cur: Vec<u8> = (0..plen)
        .into_par_iter()
        .map(|i| bit(valid, i) as u8)
        .collect();
    let mut nxt = vec![0u8; plen];
    for a in 0..D {
        let s = pstrides[a];
        nxt.par_iter_mut().enumerate().for_each(|(i, o)| {
            *o = if i >= s && i + s < plen {
                cur[i - s] & cur[i] & cur[i + s]
            } else {
                0
            };
        });
        std::mem::swap(&mut cur, &mut nxt);
    }
    let mut out = vec![0u64; plen.div_ceil(64)];
    out.par_iter_mut().enumerate().for_each(|(wi, w)| {
        for b in 0..64 {
            let i = wi * 64 + b;
            if i < plen && cur[i] == 1 {
                *w |= 1 << b;
            }
        }
    });
    out
}
