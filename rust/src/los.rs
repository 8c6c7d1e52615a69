//! Certified line of sight: is the segment `p → q` Δ-safe?
//!
//! * Δ > 0: the exact segment clearance (`clearance.rs`) is at least Δ.
//! * Δ = 0 (the classic grid case): the segment may touch obstacle
//!   boundaries but never enter the interior of O, and may not slip through
//!   a point where free cells touch only across a blocked corner or edge
//!   (the MovingAI no-corner-cutting rule for any-angle segments).
//!
//! The Δ = 0 test walks the grid hyperplanes the segment crosses (a DDA).
//! Between crossings the segment lies in a fixed set of cells (one cell, or
//! the 2^m cells around a grid line/plane it runs along); at each crossing
//! point the cells around that point form a small cube. We track the set of
//! free cells the segment can "be in" and, at each crossing, let it spread
//! only across faces shared by free cells of that local cube. The segment is
//! valid iff the set never becomes empty. All comparisons of crossing
//! parameters are exact for lattice endpoints (equal rationals round to the
//! same float), so vertex passages are detected exactly.

use crate::clearance::segment_clearance_capped;
use crate::grid::Grid;

/// Whether the segment `p → q` (cell units) is Δ-safe, Δ in cell units.
/// Never returns a false `true`.
pub fn line_of_sight<const D: usize>(g: &Grid<D>, p: &[f64; D], q: &[f64; D], delta: f64) -> bool {
    if delta > 0.0 {
        segment_clearance_capped(g, p, q, delta, Some(delta)) >= delta
    } else {
        los_zero(g, p, q)
    }
}

/// Free-cell bit set of the local cube at a location: bit `m` is set when the
/// cell chosen by mask `m` (bit a set ⇒ upper cell on on-plane axis a) is free.
#[inline]
fn cube_free<const D: usize>(g: &Grid<D>, low: &[i64; D], planes: u8) -> u8 {
    let mut free = 0u8;
    for m in 0..(1u8 << D) {
        if m & !planes != 0 {
            continue;
        }
        let mut c = *low;
        for (a, ca) in c.iter_mut().enumerate() {
            if m >> a & 1 == 1 {
                *ca += 1;
            }
        }
        if !g.blocked(c) {
            free |= 1 << m;
        }
    }
    free
}

/// Spread a set of cells (bit set over masks) to everything face-connected
/// through free cells of the cube whose on-plane axes are `planes`.
#[inline]
fn spread<const D: usize>(start: u8, free: u8, planes: u8) -> u8 {
    let mut reach = start & free;
    loop {
        let mut next = reach;
        for m in 0..(1u8 << D) {
            if reach >> m & 1 == 1 {
                for a in 0..D {
                    if planes >> a & 1 == 1 {
                        next |= 1 << (m ^ (1 << a));
                    }
                }
            }
        }
        next &= free;
        if next == reach {
            return reach;
        }
        reach = next;
    }
}

/// Whether the point `u` (cell units) is a valid location for Δ = 0: inside
/// the closed grid box, touching at least one free cell, and not a pinch
/// (its free surrounding cells are face-connected).
pub fn point_valid_zero<const D: usize>(g: &Grid<D>, u: &[f64; D]) -> bool {
    if !g.contains(u) {
        return false;
    }
    let mut low = [0i64; D];
    let mut planes = 0u8;
    for a in 0..D {
        let f = u[a].floor();
        if f == u[a] {
            planes |= 1 << a;
            low[a] = f as i64 - 1;
        } else {
            low[a] = f as i64;
        }
    }
    cube_valid(g, &low, planes)
}

/// Whether a location whose local cube is given by its lower cell `low` and
/// its on-plane axes `planes` is valid for Δ = 0: it touches at least one
/// free cell, and its free cells are face-connected (not a pinch).
pub(crate) fn cube_valid<const D: usize>(g: &Grid<D>, low: &[i64; D], planes: u8) -> bool {
    let free = cube_free(g, low, planes);
    if free == 0 {
        return false;
    }
    let first = free & free.wrapping_neg();
    spread::<D>(first, free, planes) == free
}

/// The Δ = 0 segment test (module docs).
pub fn los_zero<const D: usize>(g: &Grid<D>, p: &[f64; D], q: &[f64; D]) -> bool {
    // The end points belong to the segment: neither may be inside O or a pinch.
    if !point_valid_zero(g, p) || !point_valid_zero(g, q) {
        return false;
    }
    let mut d = [0.0; D];
    let mut cur = [0i64; D]; // cell index on moving axes
    let mut next_t = [f64::INFINITY; D];
    let mut cplanes = 0u8; // axes along which the segment stays on a grid plane
    let mut low = [0i64; D];
    for a in 0..D {
        d[a] = q[a] - p[a];
        if d[a] == 0.0 {
            let f = p[a].floor();
            if f == p[a] {
                cplanes |= 1 << a;
                low[a] = f as i64 - 1;
            } else {
                low[a] = f as i64;
            }
            cur[a] = low[a]; // the fixed cell index on this axis (fast path)
        } else if d[a] > 0.0 {
            cur[a] = p[a].floor() as i64;
            next_t[a] = (cur[a] as f64 + 1.0 - p[a]) / d[a];
        } else {
            cur[a] = p[a].ceil() as i64 - 1;
            next_t[a] = (cur[a] as f64 - p[a]) / d[a];
        }
    }
    if d.iter().all(|&x| x == 0.0) {
        return true;
    }
    // Step the cell index of moving axis `a` across its next plane.
    let advance = |a: usize, cur: &mut [i64; D], next_t: &mut [f64; D]| {
        if d[a] > 0.0 {
            cur[a] += 1;
            next_t[a] = (cur[a] as f64 + 1.0 - p[a]) / d[a];
        } else {
            cur[a] -= 1;
            next_t[a] = (cur[a] as f64 - p[a]) / d[a];
        }
    };
    // Cells of the current piece: the cube over the constant planes.
    let piece_low = |low: &[i64; D], cur: &[i64; D]| -> [i64; D] {
        let mut l = *low;
        for a in 0..D {
            if d[a] != 0.0 {
                l[a] = cur[a];
            }
        }
        l
    };
    // A piece running along a grid edge (3D: two constant planes) is valid
    // only where the free cells around the edge are face-connected: between
    // two occupied cells that touch along the edge it would slip through.
    let along_edge = cplanes.count_ones() >= 2;
    let free0 = cube_free(g, &piece_low(&low, &cur), cplanes);
    let mut state = free0; // bit set over masks with bits only on cplanes
    if state == 0 || (along_edge && !cube_valid(g, &piece_low(&low, &cur), cplanes)) {
        return false;
    }
    loop {
        let t = next_t.iter().cloned().fold(f64::INFINITY, f64::min);
        if t >= 1.0 {
            return true;
        }
        // Fast path: inside cell interiors, crossing one face at a time, the
        // walk reduces to "the next cell must be free" (classic grid LoS).
        if cplanes == 0 {
            let mut crossing = None;
            let mut count = 0;
            for a in 0..D {
                if next_t[a] == t {
                    crossing = Some(a);
                    count += 1;
                }
            }
            if count == 1 {
                advance(crossing.unwrap(), &mut cur, &mut next_t);
                if g.blocked(cur) {
                    return false;
                }
                continue;
            }
        }
        // Crossing event: axes X cross a plane at t.
        let mut xplanes = 0u8;
        let mut ev_low = piece_low(&low, &cur);
        let mut prev_bits = 0u8;
        let mut next_bits = 0u8;
        for a in 0..D {
            if next_t[a] == t {
                xplanes |= 1 << a;
                if d[a] > 0.0 {
                    // cells cur (bit 0) and cur+1 (bit 1)
                    next_bits |= 1 << a;
                } else {
                    // cells cur-1 (bit 0) and cur (bit 1)
                    ev_low[a] = cur[a] - 1;
                    prev_bits |= 1 << a;
                }
            }
        }
        let planes = cplanes | xplanes;
        let free = cube_free(g, &ev_low, planes);
        // The crossing point itself must be valid (DESIGN.md: every point of
        // the segment, not a pinch). In 2D a pinch never lets the state
        // through anyway; in 3D a segment can pass a vertex where its own
        // channel is face-connected while another free cell there is cut
        // off, which the point rule refuses.
        if free == 0 || spread::<D>(free & free.wrapping_neg(), free, planes) != free {
            return false;
        }
        // Lift the state into the event cube (set the X bits to the side we
        // come from), spread, and project onto the side we go to.
        let mut lifted = 0u8;
        for m in 0..(1u8 << D) {
            if state >> m & 1 == 1 {
                lifted |= 1 << (m | prev_bits);
            }
        }
        let reach = spread::<D>(lifted, free, planes);
        let mut new_state = 0u8;
        for m in 0..(1u8 << D) {
            if reach >> m & 1 == 1 && (m & xplanes) == next_bits {
                new_state |= 1 << (m & !xplanes);
            }
        }
        // Advance the moving axes that crossed.
        for a in 0..D {
            if xplanes >> a & 1 == 1 {
                advance(a, &mut cur, &mut next_t);
            }
        }
        if t < 1.0 {
            // The next piece must be free where we can reach it.
            let piece_free = cube_free(g, &piece_low(&low, &cur), cplanes);
            state = new_state & piece_free;
            if state == 0 || (along_edge && !cube_valid(g, &piece_low(&low, &cur), cplanes)) {
                return false;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::testutil::grid_from_rows as grid;

    #[test]
    fn a_3d_segment_through_a_pinch_vertex_is_refused() {
        // found by benches/exact_paths.py: along the plane y = 1 through the
        // vertex (2, 1, 2), where blocked (2,0,1) and (1,0,2) meet along an
        // edge and (2,1,2) touches at the corner: free (2,0,2) is cut off there
        let mut occ = vec![false; 6 * 6 * 5];
        for &(x, y, z) in &[(2usize, 0usize, 1usize), (1, 0, 2), (2, 1, 2)] {
            occ[(x * 6 + y) * 5 + z] = true;
        }
        let g = Grid::<3>::new(occ, [6, 6, 5], 1.0, [0.0; 3]).unwrap();
        assert!(!point_valid_zero(&g, &[2.0, 1.0, 2.0]));
        assert!(!los_zero(&g, &[4.0, 1.0, 1.0], &[1.0, 1.0, 2.5]));
        // the same motion one cell higher passes no pinch
        assert!(los_zero(&g, &[4.0, 1.0, 2.0], &[1.0, 1.0, 3.5]));
    }

    #[test]
    fn pinch_and_touch() {
        // cells (1,1) and (2,2) blocked: pinch at vertex (2,2)
        let g = grid(&["....", ".@..", "..@.", "...."]);
        // diagonal through the pinch vertex (2,2) from (1.5,2.5) to (2.5,1.5): slips between
        assert!(!los_zero(&g, &[1.5, 2.5], &[2.5, 1.5]));
        // the other diagonal crosses both blocked cells
        assert!(!los_zero(&g, &[0.5, 0.5], &[3.5, 3.5]));
        // (3,0)->(1,2) passes vertex (2,1) and then enters blocked (1,1)
        assert!(!los_zero(&g, &[3.0, 0.0], &[1.0, 2.0]));
        // (3,2)->(1,0) passes vertex (2,1) from free (2,1) to free (1,0): a touch of (1,1)
        assert!(los_zero(&g, &[3.0, 2.0], &[1.0, 0.0]));
        // along the top edge of blocked cell (1,1): y = 1, x from 0.5.. no: from (0,1) to (4,1)
        assert!(los_zero(&g, &[0.0, 1.0], &[4.0, 1.0]));
        // pinch vertex is not a valid point
        assert!(!point_valid_zero(&g, &[2.0, 2.0]));
        assert!(point_valid_zero(&g, &[1.0, 1.0]));
        assert!(!point_valid_zero(&g, &[1.5, 1.5]));
    }

    #[test]
    fn along_edge_between_blocked_cells_is_invalid() {
        let g = grid(&["....", ".@@.", ".@@.", "...."]);
        // y = 2 line between (1,1),(1,2) ... runs along shared edge inside the block
        assert!(!los_zero(&g, &[1.0, 2.0], &[3.0, 2.0]));
        assert!(los_zero(&g, &[0.0, 1.0], &[4.0, 1.0]));
        assert!(los_zero(&g, &[1.0, 0.0], &[1.0, 4.0]));
        // grid border
        assert!(los_zero(&g, &[0.0, 0.0], &[4.0, 0.0]));
        assert!(!los_zero(&g, &[0.0, 0.0], &[4.5, 0.0]));
    }

    #[test]
    fn diagonal_touching_one_corner_is_valid() {
        let g = grid(&["....", ".@..", "....", "...."]);
        // line x + y = 4 passes vertex (2,2), a corner of blocked (1,1) only: a valid touch
        assert!(los_zero(&g, &[1.5, 2.5], &[2.5, 1.5]));
        // line x + y = 3 runs through the interior of (1,1)
        assert!(!los_zero(&g, &[0.5, 2.5], &[2.5, 0.5]));
        // but the segment (0.5,0.5) -> (2.5,2.5) crosses (1,1)
        assert!(!los_zero(&g, &[0.5, 0.5], &[2.5, 2.5]));
    }

    #[test]
    fn axis_parallel_segment_uses_its_own_row() {
        // regression: the constant axis must index the segment's row, not row 0
        let g = grid(&[".@.", "...", "..."]);
        assert!(los_zero(&g, &[0.5, 1.5], &[2.5, 1.5]));
        assert!(!los_zero(&g, &[0.5, 0.5], &[2.5, 0.5]));
    }

    #[test]
    fn along_an_edge_between_cells_touching_there_is_invalid() {
        // 3D: (0,0,1) and (1,1,1) touch along the edge x = y = 1 of layer 1.
        let mut occ = vec![false; 2 * 2 * 3];
        for c in [[0usize, 0, 1], [1, 1, 1]] {
            occ[c[0] * 6 + c[1] * 3 + c[2]] = true;
        }
        let g = Grid::<3>::new(occ, [2, 2, 3], 1.0, [0.0; 3]).unwrap();
        assert!(point_valid_zero(&g, &[1.0, 1.0, 1.0]));
        assert!(point_valid_zero(&g, &[1.0, 1.0, 2.0]));
        assert!(!point_valid_zero(&g, &[1.0, 1.0, 1.5]));
        assert!(!los_zero(&g, &[1.0, 1.0, 1.0], &[1.0, 1.0, 2.0]));
        assert!(!los_zero(&g, &[1.0, 1.0, 0.5], &[1.0, 1.0, 2.5]));
        // along the free edge x = 1, y = 0 (the grid side) it is a touch
        assert!(los_zero(&g, &[1.0, 0.0, 0.5], &[1.0, 0.0, 2.5]));
    }

    #[test]
    fn delta_positive_uses_exact_clearance() {
        let g = grid(&["....", ".@..", "....", "...."]);
        // horizontal segment y = 2.5: distance to box [1,2]x[1,2] is 0.5
        assert!(line_of_sight(&g, &[0.5, 2.5], &[3.5, 2.5], 0.5));
        assert!(!line_of_sight(&g, &[0.5, 2.5], &[3.5, 2.5], 0.5 + 1e-9));
    }
}
