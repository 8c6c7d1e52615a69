//! Exact Euclidean distance transform of a binary occupancy array.
//!
//! [`edt`] returns, for every cell of a 1-, 2- or 3-D C-order array, the
//! Euclidean distance from the cell centre to the nearest *occupied* cell
//! centre, with an independent spacing per axis. It matches
//! `scipy.ndimage.distance_transform_edt(~occupied, sampling=sampling)` to
//! floating-point precision (except on an array without any occupied cell,
//! see [`edt`]).
//!
//! # Algorithm
//!
//! The squared distance is separable, so the transform is one 1-D pass per
//! axis:
//!
//! 1. along axis 0 (the outermost, most strided axis), the plain two-sweep
//!    distance in cells to the nearest occupied cell of the same line. The
//!    sweeps walk whole rows/planes at a time (vectorised over the contiguous
//!    inner index), in parallel over column chunks, each chunk writing its own
//!    contiguous `n0 × width` buffer;
//! 2. along each remaining axis, the lower envelope of parabolas of
//!    Felzenszwalb & Huttenlocher (2012), in floating point for any spacing.
//!    The pops compare fractions (no division on the critical path) and the
//!    envelope is read back without branches. Work goes plane by plane (a
//!    plane = all cells with one axis-0 index; planes in parallel), so each
//!    plane is gathered from the chunk buffers once and stays in cache for
//!    the remaining passes; the strided axis 1 of a 3-D plane is processed in
//!    tiles of 16 adjacent lines copied into a small contiguous buffer.
//!    The last pass takes the square root on the fly. When there are too few
//!    planes to keep every thread busy, the planes go one at a time with rows
//!    and tiles in parallel instead.
//!
//! Scratch memory is allocated once per rayon job and reused for every line.

use rayon::prelude::*;

use crate::error::invalid;

/// Number of adjacent strided lines processed together in a 3-D plane.
const TILE: usize = 16;

/// Largest supported axis length (the passes index lines with `u32`).
const MAX_AXIS: usize = (u32::MAX / 2) as usize;

/// Exact Euclidean distance transform: the distance from each cell centre to
/// the nearest occupied cell centre.
///
/// * `occupied`: C-order (row-major, last axis contiguous) array of `shape`.
/// * `shape`: 1, 2 or 3 axis lengths, each > 0.
/// * `sampling`: the spacing along each axis (one finite value > 0 per axis).
///
/// Returns a C-order `f64` array of the same shape, `0.0` on occupied cells.
/// It equals `scipy.ndimage.distance_transform_edt(~occupied,
/// sampling=sampling)` to floating-point precision.
///
/// When **no cell is occupied**, every value is `f64::INFINITY` (there is no
/// occupied cell to be near). SciPy returns meaningless finite values there
/// (the distance to a fictitious feature at index `(-1, 0, 0)`, an artefact of
/// its "no feature" sentinel); the `edt` package returns infinity too. More
/// generally a cell is infinitely far exactly when the array has no occupied
/// cell.
///
/// # Errors
///
/// [`crate::Error::InvalidInput`] when `shape` has 0 or more than 3 axes or an
/// axis of length 0 or more than `2^31 - 1`, when `occupied.len()` is not the
/// product of `shape`, when `sampling.len()` differs from the number of axes,
/// when a spacing is not finite or not > 0, or when the spacings are so
/// extreme that squared distances would leave the `f64` range (smallest
/// spacing below ~1.5e-154, grid extent `Σ shape[i]·sampling[i]` above 1e150,
/// or extent / smallest spacing above 1e100).
pub fn edt(occupied: &[bool], shape: &[usize], sampling: &[f64]) -> crate::Result<Vec<f64>> {
    let (dims, spacing) = validate(occupied, shape, sampling)?;
    Ok(transform(occupied, dims, spacing))
}

/// Checks the arguments and pads `shape`/`sampling` to three axes as
/// `(n0, n1, n2)`: 2-D `(a, b)` becomes `(a, 1, b)`, 1-D `(a)` becomes
/// `(a, 1, 1)`. Axes of length 1 are no-ops for the transform.
fn validate(
    occupied: &[bool],
    shape: &[usize],
    sampling: &[f64],
) -> crate::Result<([usize; 3], [f64; 3])> {
    let ndim = shape.len();
    if ndim == 0 || ndim > 3 {
        return Err(invalid(format!(
            "shape must have 1, 2 or 3 dimensions, got {ndim} ({shape:?})"
        )));
    }
    if sampling.len() != ndim {
        return Err(invalid(format!(
            "sampling must have one value per axis ({ndim}), got {} ({sampling:?})",
            sampling.len()
        )));
    }
    for (i, &s) in sampling.iter().enumerate() {
        if !(s.is_finite() && s > 0.0) {
            return Err(invalid(format!(
                "sampling[{i}] must be finite and > 0, got {s}"
            )));
        }
    }
    let mut total: usize = 1;
    for (i, &n) in shape.iter().enumerate() {
        if n == 0 {
            return Err(invalid(format!(
                "shape[{i}] must be > 0 (empty array), got {shape:?}"
            )));
        }
        if n > MAX_AXIS {
            return Err(invalid(format!(
                "shape[{i}] must be at most {MAX_AXIS}, got {n}"
            )));
        }
        total = total
            .checked_mul(n)
            .ok_or_else(|| invalid(format!("shape {shape:?} has too many cells")))?;
    }
    if occupied.len() != total {
        return Err(invalid(format!(
            "occupied has {} cells but shape {shape:?} needs {total}",
            occupied.len()
        )));
    }
    // Squared distances (up to extent²) and the passes' squared cell units
    // (up to (extent / min spacing)², times a line length in the pop test)
    // must stay well inside f64: this only rejects absurd spacings.
    let extent: f64 = shape
        .iter()
        .zip(sampling)
        .map(|(&n, &s)| n as f64 * s)
        .sum();
    let smin = sampling.iter().copied().fold(f64::INFINITY, f64::min);
    if !(smin * smin >= f64::MIN_POSITIVE && extent <= 1e150 && extent / smin <= 1e100) {
        return Err(invalid(format!(
            "sampling {sampling:?} is out of the supported range for shape {shape:?} \
             (squared distances would leave the f64 range)"
        )));
    }
    Ok(match ndim {
        1 => ([shape[0], 1, 1], [sampling[0], 1.0, 1.0]),
        2 => ([shape[0], 1, shape[1]], [sampling[0], 1.0, sampling[1]]),
        _ => (
            [shape[0], shape[1], shape[2]],
            [sampling[0], sampling[1], sampling[2]],
        ),
    })
}

/// The transform on validated, 3-axis-padded input.
fn transform(occupied: &[bool], dims: [usize; 3], spacing: [f64; 3]) -> Vec<f64> {
    let [n0, n1, n2] = dims;
    let [s0, s1, s2] = spacing;
    let plane = n1 * n2;
    let chunks = axis0_pass(occupied, n0, plane);
    let mut out = vec![0.0f64; n0 * plane];

    if plane == 1 {
        // 1-D: the two-sweep distance is already exact.
        let g = &chunks.bufs[0];
        out.par_iter_mut().zip(g.par_iter()).for_each(|(o, &d)| {
            *o = if (d as usize) < n0 {
                d as f64 * s0
            } else {
                f64::INFINITY
            };
        });
        return out;
    }

    let threads = rayon::current_num_threads().max(1);
    if n0 >= 4 * threads || n1 == 1 {
        // Planes in parallel, each one entirely in one thread's cache.
        out.par_chunks_mut(plane).enumerate().for_each_init(
            || Scratch::new(n1.max(n2), TILE * n1),
            |scratch, (i, dst)| {
                chunks.gather_plane(i, dst, s0);
                if n1 > 1 {
                    let mut c0 = 0;
                    while c0 < n2 {
                        let t = TILE.min(n2 - c0);
                        let tile = &mut scratch.tile[..t * n1];
                        gather_tile(dst, n2, c0, tile);
                        for line in tile.chunks_exact_mut(n1) {
                            scratch.env.lower_envelope(line, s1, false);
                        }
                        scatter_tile(tile, n1, c0, dst);
                        c0 += t;
                    }
                }
                rows_pass(dst, n2, s2, &mut scratch.env);
            },
        );
    } else {
        // Few thick planes (3-D only): one plane at a time, rows and tiles
        // of each plane in parallel. `tiles` holds the plane's columns as
        // contiguous lines, tile by tile.
        let mut tiles = vec![0.0f64; plane];
        for (i, dst) in out.chunks_mut(plane).enumerate() {
            chunks.gather_plane(i, dst, s0);
            {
                let src: &[f64] = dst;
                tiles.par_chunks_mut(TILE * n1).enumerate().for_each_init(
                    || Envelope::new(n1),
                    |env, (ti, tile)| {
                        gather_tile(src, n2, ti * TILE, tile);
                        for line in tile.chunks_exact_mut(n1) {
                            env.lower_envelope(line, s1, false);
                        }
                    },
                );
            }
            dst.par_chunks_mut(n2).enumerate().for_each(|(j, row)| {
                for (ti, tile) in tiles.chunks(TILE * n1).enumerate() {
                    let c0 = ti * TILE;
                    for (k, v) in row[c0..c0 + tile.len() / n1].iter_mut().enumerate() {
                        *v = tile[k * n1 + j];
                    }
                }
            });
            dst.par_chunks_mut(n2)
                .for_each_init(|| Envelope::new(n2), |env, row| rows_pass(row, n2, s2, env));
        }
    }
    out
}

/// Copies columns `c0..c0 + t` (`t = tile.len() / n1`) of the `n1 × n2`
/// plane into `tile` as `t` contiguous lines of length `n1`.
#[inline]
fn gather_tile(plane: &[f64], n2: usize, c0: usize, tile: &mut [f64]) {
    let n1 = plane.len() / n2;
    let t = tile.len() / n1;
    for (j, row) in plane.chunks_exact(n2).enumerate() {
        for (k, &v) in row[c0..c0 + t].iter().enumerate() {
            tile[k * n1 + j] = v;
        }
    }
}

/// Inverse of [`gather_tile`].
#[inline]
fn scatter_tile(tile: &[f64], n1: usize, c0: usize, plane: &mut [f64]) {
    let n2 = plane.len() / n1;
    let t = tile.len() / n1;
    for (j, row) in plane.chunks_exact_mut(n2).enumerate() {
        for (k, v) in row[c0..c0 + t].iter_mut().enumerate() {
            *v = tile[k * n1 + j];
        }
    }
}

/// Last pass, along the contiguous axis (length `n2`), with the square root.
#[inline]
fn rows_pass(dst: &mut [f64], n2: usize, s2: f64, env: &mut Envelope) {
    if n2 > 1 {
        for line in dst.chunks_exact_mut(n2) {
            env.lower_envelope(line, s2, true);
        }
    } else {
        for v in dst.iter_mut() {
            *v = v.sqrt();
        }
    }
}

/// Result of the axis-0 pass: distances in cells, by column chunk.
struct Axis0 {
    /// Chunk `c` covers the in-plane indices `c * width ..`, as an
    /// `n0 × w_c` row-major buffer. A value `>= n0` means "no occupied cell
    /// on this line".
    bufs: Vec<Vec<u32>>,
    width: usize,
    n0: usize,
}

impl Axis0 {
    /// Writes plane `i` as squared distances (`s0` = axis-0 spacing).
    #[inline]
    fn gather_plane(&self, i: usize, dst: &mut [f64], s0: f64) {
        let n0 = self.n0;
        for (c, chunk) in self.bufs.iter().enumerate() {
            let w = chunk.len() / n0;
            let start = c * self.width;
            for (o, &d) in dst[start..start + w]
                .iter_mut()
                .zip(&chunk[i * w..(i + 1) * w])
            {
                let x = d as f64 * s0;
                *o = if (d as usize) < n0 {
                    x * x
                } else {
                    f64::INFINITY
                };
            }
        }
    }
}

/// Two-sweep distance (in cells) along axis 0 to the nearest occupied cell,
/// for the `n0 × plane` array `occupied`.
fn axis0_pass(occupied: &[bool], n0: usize, plane: usize) -> Axis0 {
    let threads = rayon::current_num_threads().max(1);
    // Enough chunks to balance the load, wide enough to vectorise.
    let width = plane
        .div_ceil(8 * threads)
        .next_multiple_of(16)
        .max(64)
        .min(plane);
    let nchunks = plane.div_ceil(width);
    let none = n0 as u32; // n0 <= MAX_AXIS, so none + n0 never overflows
    let bufs = (0..nchunks)
        .into_par_iter()
        .map(|c| {
            let start = c * width;
            let w = width.min(plane - start);
            let mut g = vec![0u32; n0 * w];
            // Forward sweep.
            for (d, &o) in g[..w].iter_mut().zip(&occupied[start..start + w]) {
                *d = if o { 0 } else { none };
            }
            for i in 1..n0 {
                let (prev, cur) = g[(i - 1) * w..(i + 1) * w].split_at_mut(w);
                let occ = &occupied[i * plane + start..i * plane + start + w];
                for ((d, &p), &o) in cur.iter_mut().zip(prev.iter()).zip(occ) {
                    // 0 if occupied, else p + 1 (branch-free, vectorises).
                    *d = (p + 1) & u32::from(o).wrapping_sub(1);
                }
            }
            // Backward sweep.
            for i in (0..n0 - 1).rev() {
                let (cur, next) = g[i * w..(i + 2) * w].split_at_mut(w);
                for (d, &nx) in cur.iter_mut().zip(next.iter()) {
                    *d = (*d).min(nx + 1);
                }
            }
            g
        })
        .collect();
    Axis0 { bufs, width, n0 }
}

/// Per-thread scratch memory of the plane-parallel path.
struct Scratch {
    env: Envelope,
    tile: Vec<f64>,
}

impl Scratch {
    fn new(line: usize, tile: usize) -> Self {
        Scratch {
            env: Envelope::new(line),
            tile: vec![0.0; tile],
        }
    }
}

/// Buffers of the lower envelope of parabolas for lines of length <= `n`.
///
/// Everything is in index units of the line's axis: sample `q` sits at
/// `x = q` and carries the height `g = f / s²`.
struct Envelope {
    /// Vertex position of each envelope parabola.
    x: Vec<f64>,
    /// Its height.
    g: Vec<f64>,
    /// `g + x²`, cached for the intersections.
    h: Vec<f64>,
    /// Left boundary of each parabola's interval, as the fraction `zn / zd`
    /// with `zd > 0`: the pop test compares fractions with two
    /// multiplications instead of waiting on a division.
    zn: Vec<f64>,
    /// Denominators of the boundaries.
    zd: Vec<f64>,
    /// Per sample: the index of the envelope parabola starting there, or 0.
    own: Vec<u32>,
}

impl Envelope {
    fn new(n: usize) -> Self {
        Envelope {
            x: vec![0.0; n],
            g: vec![0.0; n],
            h: vec![0.0; n],
            zn: vec![0.0; n],
            zd: vec![1.0; n],
            own: vec![0; n + 1],
        }
    }

    /// In place: `line[q] <- min_p line[p] + ((q - p) * s)²`, then the square
    /// root if `sqrt`. Infinite entries are ignored (an all-infinite line stays
    /// infinite). `line.len()` must be at most the buffers' `n`.
    #[inline]
    fn lower_envelope(&mut self, line: &mut [f64], s: f64, sqrt: bool) {
        let n = line.len();
        let s2 = s * s;
        let inv_s2 = 1.0 / s2;
        let (xs, gs, hs, zn, zd) = (
            &mut self.x[..n],
            &mut self.g[..n],
            &mut self.h[..n],
            &mut self.zn[..n],
            &mut self.zd[..n],
        );
        // Build the envelope; m = number of parabolas in it.
        let mut m = 0usize;
        for (q, &fq) in line.iter().enumerate() {
            if fq == f64::INFINITY {
                continue;
            }
            let xq = q as f64;
            let gq = fq * inv_s2;
            let hq = gq + xq * xq;
            if m == 0 {
                xs[0] = xq;
                gs[0] = gq;
                hs[0] = hq;
                zn[0] = f64::NEG_INFINITY;
                zd[0] = 1.0;
                m = 1;
                continue;
            }
            // Pop the parabolas that the new one hides completely: their
            // intersection num / den = (hq - h[k]) / (2 (xq - x[k])) with it
            // lies left of z[k] (both denominators are > 0).
            let mut k = m - 1;
            let mut num = hq - hs[k];
            let mut den = 2.0 * (xq - xs[k]);
            // z[0] is -inf, so the loop stops at k = 0 at the latest.
            while num * zd[k] <= zn[k] * den {
                k -= 1;
                num = hq - hs[k];
                den = 2.0 * (xq - xs[k]);
            }
            k += 1;
            xs[k] = xq;
            gs[k] = gq;
            hs[k] = hq;
            zn[k] = num;
            zd[k] = den;
            m = k + 1;
        }
        if m == 0 {
            return; // all infinite: nothing to do (sqrt(inf) = inf)
        }
        // Parabola k is the minimum on the integers q with z[k] < q <= z[k+1]:
        // the owner of q is the largest k whose first sample floor(z[k]) + 1
        // is <= q. Scatter each parabola's index at its first sample, then a
        // running max gives every sample its owner, without branches.
        let own = &mut self.own[..n + 1];
        own.fill(0);
        let last = (n - 1) as f64;
        for k in 1..m {
            // c in [-1, n - 1], so c + 1 truncates to floor(c) + 1 in [0, n].
            let c = (zn[k] / zd[k]).max(-1.0).min(last);
            own[(c + 1.0) as i64 as usize] = k as u32;
        }
        let mut k = 0u32;
        if sqrt {
            for (q, (v, &o)) in line.iter_mut().zip(own.iter()).enumerate() {
                k = k.max(o);
                let dx = q as f64 - xs[k as usize];
                *v = (s2 * (gs[k as usize] + dx * dx)).sqrt();
            }
        } else {
            for (q, (v, &o)) in line.iter_mut().zip(own.iter()).enumerate() {
                k = k.max(o);
                let dx = q as f64 - xs[k as usize];
                *v = s2 * (gs[k as usize] + dx * dx);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::Error;

    /// xorshift64* generator.
    struct Rng(u64);

    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
        }
        fn unit(&mut self) -> f64 {
            (self.next() >> 11) as f64 / (1u64 << 53) as f64
        }
        fn below(&mut self, n: usize) -> usize {
            (self.next() % n as u64) as usize
        }
    }

    fn unravel(mut i: usize, shape: &[usize]) -> Vec<usize> {
        let mut idx = vec![0; shape.len()];
        for a in (0..shape.len()).rev() {
            idx[a] = i % shape[a];
            i /= shape[a];
        }
        idx
    }

    fn brute(occ: &[bool], shape: &[usize], sampling: &[f64]) -> Vec<f64> {
        let coords: Vec<Vec<f64>> = (0..occ.len())
            .map(|i| {
                unravel(i, shape)
                    .iter()
                    .zip(sampling)
                    .map(|(&k, &s)| k as f64 * s)
                    .collect()
            })
            .collect();
        let occupied: Vec<usize> = (0..occ.len()).filter(|&i| occ[i]).collect();
        (0..occ.len())
            .map(|i| {
                occupied
                    .iter()
                    .map(|&j| {
                        coords[i]
                            .iter()
                            .zip(&coords[j])
                            .map(|(a, b)| (a - b) * (a - b))
                            .sum::<f64>()
                    })
                    .fold(f64::INFINITY, f64::min)
                    .sqrt()
            })
            .collect()
    }

    fn check(rng: &mut Rng, shape: &[usize], density: f64) {
        let n: usize = shape.iter().product();
        let occ: Vec<bool> = (0..n).map(|_| rng.unit() < density).collect();
        let sampling: Vec<f64> = shape.iter().map(|_| 0.2 + 2.0 * rng.unit()).collect();
        let got = edt(&occ, shape, &sampling).unwrap();
        let want = brute(&occ, shape, &sampling);
        assert_eq!(got.len(), n);
        for i in 0..n {
            if want[i].is_infinite() {
                assert_eq!(got[i], f64::INFINITY, "shape {shape:?} cell {i}");
            } else {
                assert!(
                    (got[i] - want[i]).abs() <= 1e-9,
                    "shape {shape:?} sampling {sampling:?} cell {i}: {} vs {}",
                    got[i],
                    want[i]
                );
            }
            if occ[i] {
                assert_eq!(got[i], 0.0);
            }
        }
    }

    #[test]
    fn matches_brute_force_1d() {
        let mut rng = Rng(0x1234_5678_9abc_def1);
        for _ in 0..200 {
            let shape = [1 + rng.below(60)];
            let density = [0.02, 0.1, 0.5][rng.below(3)];
            check(&mut rng, &shape, density);
        }
    }

    #[test]
    fn matches_brute_force_2d() {
        let mut rng = Rng(0x0bad_cafe_dead_beef);
        for _ in 0..200 {
            let shape = [1 + rng.below(40), 1 + rng.below(40)];
            let density = [0.005, 0.05, 0.3, 0.8][rng.below(4)];
            check(&mut rng, &shape, density);
        }
        // Wider than one axis-0 chunk and one tile.
        check(&mut rng, &[7, 300], 0.01);
        check(&mut rng, &[300, 5], 0.01);
    }

    #[test]
    fn matches_brute_force_3d() {
        let mut rng = Rng(0x5eed_0000_0000_0001);
        for _ in 0..120 {
            let shape = [1 + rng.below(14), 1 + rng.below(14), 1 + rng.below(14)];
            let density = [0.005, 0.05, 0.3][rng.below(3)];
            check(&mut rng, &shape, density);
        }
        check(&mut rng, &[3, 20, 37], 0.02);
        check(&mut rng, &[5, 33, 2], 0.05);
    }

    /// Both 3-D strategies (planes in parallel, or rows and tiles of one
    /// plane in parallel) are chosen from the thread count: force each.
    #[test]
    fn matches_brute_force_3d_both_strategies() {
        for threads in [1, 16] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut rng = Rng(0xfeed_beef_0000_0003 + threads as u64);
                for _ in 0..30 {
                    let shape = [4 + rng.below(8), 1 + rng.below(24), 1 + rng.below(24)];
                    let density = [0.005, 0.05, 0.3][rng.below(3)];
                    check(&mut rng, &shape, density);
                }
            });
        }
    }

    #[test]
    fn no_occupied_cell_is_infinite() {
        for shape in [&[5][..], &[3, 4], &[2, 3, 4]] {
            let n: usize = shape.iter().product();
            let d = edt(&vec![false; n], shape, &vec![0.5; shape.len()]).unwrap();
            assert!(d.iter().all(|&v| v == f64::INFINITY));
        }
    }

    #[test]
    fn all_occupied_is_zero() {
        let d = edt(&[true; 24], &[2, 3, 4], &[1.0, 2.0, 3.0]).unwrap();
        assert!(d.iter().all(|&v| v == 0.0));
    }

    #[test]
    fn single_cell_and_known_values() {
        assert_eq!(edt(&[true], &[1], &[1.0]).unwrap(), vec![0.0]);
        assert_eq!(
            edt(&[false], &[1, 1], &[1.0, 1.0]).unwrap(),
            vec![f64::INFINITY]
        );
        let occ = [true, false, false, false, false, false];
        let d = edt(&occ, &[2, 3], &[3.0, 4.0]).unwrap();
        assert_eq!(d, vec![0.0, 4.0, 8.0, 3.0, 5.0, 73f64.sqrt()]);
    }

    fn invalid_msg(r: crate::Result<Vec<f64>>) -> String {
        match r {
            Err(Error::InvalidInput(m)) => m,
            other => panic!("expected InvalidInput, got {other:?}"),
        }
    }

    #[test]
    fn errors() {
        let m = invalid_msg(edt(&[], &[], &[]));
        assert!(m.contains("shape") && m.contains('0'), "{m}");
        let m = invalid_msg(edt(&[true; 16], &[2, 2, 2, 2], &[1.0; 4]));
        assert!(m.contains("shape") && m.contains('4'), "{m}");
        let m = invalid_msg(edt(&[true; 5], &[2, 3], &[1.0, 1.0]));
        assert!(
            m.contains("occupied") && m.contains('5') && m.contains('6'),
            "{m}"
        );
        let m = invalid_msg(edt(&[true; 6], &[2, 3], &[1.0]));
        assert!(m.contains("sampling") && m.contains('1'), "{m}");
        let m = invalid_msg(edt(&[true; 6], &[2, 3], &[1.0, -0.5]));
        assert_eq!(m, "sampling[1] must be finite and > 0, got -0.5");
        for bad in [0.0, f64::NAN, f64::INFINITY, -0.0] {
            let m = invalid_msg(edt(&[true; 6], &[2, 3], &[bad, 1.0]));
            assert!(m.starts_with("sampling[0] must be finite and > 0"), "{m}");
        }
        for bad in [[1e-200, 1.0], [1e200, 1e200], [1e-60, 1e60]] {
            let m = invalid_msg(edt(&[true; 6], &[2, 3], &bad));
            assert!(m.contains("out of the supported range"), "{m}");
        }
        assert!(edt(&[true; 6], &[2, 3], &[1e-40, 1e40]).is_ok());
        let m = invalid_msg(edt(&[], &[3, 0], &[1.0, 1.0]));
        assert!(m.contains("shape[1]"), "{m}");
        let m = invalid_msg(edt(&[], &[0], &[1.0]));
        assert!(m.contains("shape[0]"), "{m}");
        let m = invalid_msg(edt(&[], &[usize::MAX, 2, 2], &[1.0; 3]));
        assert!(m.contains("shape"), "{m}");
    }
}
