//! Successor generation for the HEVC search: Jump Point Search on the
//! half-cell lattice (2D with 64-node bitset scans, any D node by node) and
//! the unpruned, exactly checked neighbourhood used by the complete
//! fallback search.

use super::lattice::{bit, Lattice, OFF};
use super::rules::{Memo, Rules};
use crate::grid::Grid;
use crate::los::line_of_sight;

/// The lattice nodes a search connects to the goal point (each in certified
/// sight of it); every jump stops on them.
#[derive(Debug, Clone, Default)]
pub(super) struct Targets {
    pub ids: Vec<u32>,
}

impl Targets {
    #[inline]
    pub fn contains(&self, id: u32) -> bool {
        self.ids.contains(&id)
    }
}

/// A successor generator: the pattern of a node's 3^D neighbourhood, the
/// moves to follow for a set of arrival directions, and the node a move
/// leads to (the next jump point, or the neighbour itself).
pub(super) trait Expand {
    fn pattern(&self, id: u32) -> u32;
    fn succ(&mut self, pat: u32, dirs: u32) -> u32;
    fn jump(&mut self, id: u32, m: usize) -> Option<u32>;
}

/// Linear padded-id offset of every neighbourhood index.
fn lin_offsets<const D: usize>(lat: &Lattice<D>, rules: &Rules<D>) -> Vec<isize> {
    (0..rules.n)
        .map(|k| {
            (0..D)
                .map(|a| rules.off[k][a] as isize * lat.pstrides[a] as isize)
                .sum()
        })
        .collect()
}

/// Steps after which a 3D diagonal jump stops at a (valid) node.
const MAX_DIAGONAL_STEPS: usize = 16;

/// Generic-D Jump Point Search, one node at a time.
pub(super) struct JpsN<'a, const D: usize> {
    lat: &'a Lattice<D>,
    rules: &'a Rules<D>,
    memo: &'a mut Memo,
    targets: &'a Targets,
    lin: Vec<isize>,
    /// Per move: linear offsets of its bounding-box nodes other than the origin.
    bbox_lin: Vec<Vec<isize>>,
}

impl<'a, const D: usize> JpsN<'a, D> {
    pub fn new(
        lat: &'a Lattice<D>,
        rules: &'a Rules<D>,
        memo: &'a mut Memo,
        targets: &'a Targets,
    ) -> Self {
        let lin = lin_offsets(lat, rules);
        let bbox_lin = (0..rules.n)
            .map(|m| {
                (0..rules.n)
                    .filter(|&k| k != rules.center && rules.bbox[m] >> k & 1 == 1)
                    .map(|k| lin[k])
                    .collect()
            })
            .collect();
        Self {
            lat,
            rules,
            memo,
            targets,
            lin,
            bbox_lin,
        }
    }

    #[inline]
    fn move_ok(&self, id: u32, m: usize) -> bool {
        if D == 3 && self.lat.is_interior(id) {
            return true;
        }
        self.bbox_lin[m]
            .iter()
            .all(|&o| self.lat.is_valid((id as isize + o) as u32))
    }
}

impl<const D: usize> JpsN<'_, D> {
    /// Straight jump along one axis (3D), on the precomputed stop line of
    /// its direction: the first stop ahead is a jump point when valid and a
    /// dead end when not; a target on the line ahead stops it first.
    fn scan_line(&mut self, id: u32, m: usize) -> Option<u32> {
        let lat = self.lat;
        let o = self.rules.off[m];
        let a = (0..D).find(|&b| o[b] != 0).unwrap();
        let dir = o[a];
        let c = lat.pcoords(id);
        let lw = lat.line_words[a];
        let which = 2 * a + (dir > 0) as usize;
        let line = &lat.stops[which][lat.line_of(&c, a) * lw..(lat.line_of(&c, a) + 1) * lw];
        // nearest target on this line ahead
        let mut cap = usize::MAX;
        for &t in &self.targets.ids {
            let tc = lat.pcoords(t);
            if (0..D).all(|b| b == a || tc[b] == c[b]) {
                let ahead = if dir > 0 { tc[a] > c[a] } else { tc[a] < c[a] };
                if ahead {
                    cap = cap.min(tc[a].abs_diff(c[a]));
                }
            }
        }
        let mut k = 1usize; // steps from id
        loop {
            let p = if dir > 0 { c[a] + k } else { c[a] - k };
            let w = if dir > 0 {
                win(line, p + OFF)
            } else {
                win(line, p + OFF - 63).reverse_bits()
            };
            let run = w.trailing_zeros() as usize;
            // the target is met first (targets are valid, so ties go to it)
            if cap >= k && cap - k < 64 && cap - k <= run {
                let step = (cap as i64) * dir as i64 * lat.pstrides[a] as i64;
                return Some((id as i64 + step) as u32);
            }
            if run < 64 {
                let kk = k + run;
                let x = (id as i64 + (kk as i64) * dir as i64 * lat.pstrides[a] as i64) as u32;
                return if lat.is_valid(x) { Some(x) } else { None };
            }
            k += 64;
        }
    }
}

impl<const D: usize> Expand for JpsN<'_, D> {
    #[inline]
    fn pattern(&self, id: u32) -> u32 {
        let mut p = 0u32;
        for (k, &o) in self.lin.iter().enumerate() {
            if self.lat.is_valid((id as isize + o) as u32) {
                p |= 1 << k;
            }
        }
        p
    }

    fn succ(&mut self, pat: u32, dirs: u32) -> u32 {
        self.rules.succ(self.memo, pat, dirs)
    }

    fn jump(&mut self, id: u32, m: usize) -> Option<u32> {
        let rules = self.rules;
        if D == 3 && rules.order[m] == 1 {
            return self.scan_line(id, m);
        }
        let mut x = id;
        let mut steps = 0usize;
        loop {
            if !self.move_ok(x, m) {
                return None;
            }
            x = (x as isize + self.lin[m]) as u32;
            if self.targets.contains(x) {
                return Some(x);
            }
            steps += 1;
            // Bounded jumping: in 3D a diagonal jump re-scans its 2D and
            // straight sub-directions at every step (O(n²) nodes per jump in
            // open space). Stopping early only adds a jump point — every
            // node may be one — so the search stays optimal on the lattice.
            if D == 3 && steps >= MAX_DIAGONAL_STEPS {
                return Some(x);
            }
            if !(D == 3 && self.lat.is_interior(x)) {
                let pat = self.pattern(x);
                if rules.forced(self.memo, pat, m) {
                    return Some(x);
                }
            }
            for &s in &rules.subdirs[m] {
                if self.jump(x, s).is_some() {
                    return Some(x);
                }
            }
        }
    }
}

/// 64 bits of `v` starting at bit `pos`.
#[inline(always)]
fn win(v: &[u64], pos: usize) -> u64 {
    let w = pos >> 6;
    let s = pos & 63;
    if s == 0 {
        v[w]
    } else {
        (v[w] >> s) | (v[w + 1] << (64 - s))
    }
}

/// 2D Jump Point Search with straight scans 64 nodes at a time (Harabor &
/// Grastien's block-based JPS): along a row the stop set is "node invalid,
/// or a side node valid whose predecessor along the row is not".
pub(super) struct Jps2<'a, const D: usize> {
    lat: &'a Lattice<D>,
    rules: &'a Rules<D>,
    memo: &'a mut Memo,
    targets: &'a Targets,
    /// Target padded coordinates.
    tc: Vec<(usize, usize)>,
    pb: usize,
    rw: usize,
    cw: usize,
    spread: [u32; 8],
}

impl<'a, const D: usize> Jps2<'a, D> {
    pub fn new(
        lat: &'a Lattice<D>,
        rules: &'a Rules<D>,
        memo: &'a mut Memo,
        targets: &'a Targets,
    ) -> Self {
        assert_eq!(D, 2);
        let pb = lat.pshape[D - 1];
        let tc = targets
            .ids
            .iter()
            .map(|&t| (t as usize / pb, t as usize % pb))
            .collect();
        let mut spread = [0u32; 8];
        for (x, s) in spread.iter_mut().enumerate() {
            for j in 0..3 {
                if x >> j & 1 == 1 {
                    *s |= 1 << (3 * j);
                }
            }
        }
        Self {
            lat,
            rules,
            memo,
            targets,
            tc,
            pb,
            rw: lat.row_words,
            cw: lat.col_words,
            spread,
        }
    }

    #[inline(always)]
    fn row(&self, a: usize) -> &[u64] {
        &self.lat.rows[a * self.rw..(a + 1) * self.rw]
    }
    #[inline(always)]
    fn col(&self, b: usize) -> &[u64] {
        &self.lat.cols[b * self.cw..(b + 1) * self.cw]
    }
    #[inline(always)]
    fn v(&self, a: usize, b: usize) -> bool {
        bit(&self.lat.rows[a * self.rw..], b + OFF)
    }

    /// Scan a line (`main`, with side lines `s1`, `s2`) from position `p0`
    /// in direction `dir`: the first stop at or after `p0`, `Some` if it is a
    /// valid node (a jump point) and `None` if it is an invalid node.
    #[inline(always)]
    fn scan(
        main: &[u64],
        s1: &[u64],
        s2: &[u64],
        p0: usize,
        dir: i32,
        cap: Option<usize>,
    ) -> Option<usize> {
        if dir > 0 {
            let mut p = p0;
            loop {
                let pos = p + OFF;
                let mv = win(main, pos);
                let forced =
                    (win(s1, pos) & !win(s1, pos - 1)) | (win(s2, pos) & !win(s2, pos - 1));
                let mut stop = !mv | forced;
                if let Some(c) = cap {
                    if c >= p && c < p + 64 {
                        stop |= 1 << (c - p);
                    }
                }
                if stop != 0 {
                    let k = stop.trailing_zeros();
                    return if mv >> k & 1 == 1 {
                        Some(p + k as usize)
                    } else {
                        None
                    };
                }
                p += 64;
            }
        } else {
            let mut p = p0;
            loop {
                // bit 63 of the window is position p
                let pos = p + OFF - 63;
                let mv = win(main, pos);
                let forced =
                    (win(s1, pos) & !win(s1, pos + 1)) | (win(s2, pos) & !win(s2, pos + 1));
                let mut stop = !mv | forced;
                if let Some(c) = cap {
                    if c <= p && c + 64 > p {
                        stop |= 1 << (63 - (p - c));
                    }
                }
                if stop != 0 {
                    let k = stop.leading_zeros();
                    return if mv >> (63 - k) & 1 == 1 {
                        Some(p - k as usize)
                    } else {
                        None
                    };
                }
                p -= 64;
            }
        }
    }

    /// Nearest target on the line `fixed` of the other axis, at or beyond
    /// `from` in direction `dir` along axis `along` (0 or 1).
    #[inline]
    fn cap(&self, along: usize, fixed: usize, from: usize, dir: i32) -> Option<usize> {
        let mut best: Option<usize> = None;
        for &(ta, tb) in &self.tc {
            let (on, t) = if along == 1 { (ta, tb) } else { (tb, ta) };
            if on == fixed && ((dir > 0 && t >= from) || (dir < 0 && t <= from)) {
                best = Some(match best {
                    None => t,
                    Some(x) if dir > 0 => x.min(t),
                    Some(x) => x.max(t),
                });
            }
        }
        best
    }

    /// Straight jump along axis 1 on row `a`, first node `b0`.
    #[inline]
    fn scan_b(&self, a: usize, b0: usize, dir: i32) -> Option<usize> {
        let cap = if self.tc.is_empty() {
            None
        } else {
            self.cap(1, a, b0, dir)
        };
        Self::scan(self.row(a), self.row(a - 1), self.row(a + 1), b0, dir, cap)
    }
    /// Straight jump along axis 0 on column `b`, first node `a0`.
    #[inline]
    fn scan_a(&self, b: usize, a0: usize, dir: i32) -> Option<usize> {
        let cap = if self.tc.is_empty() {
            None
        } else {
            self.cap(0, b, a0, dir)
        };
        Self::scan(self.col(b), self.col(b - 1), self.col(b + 1), a0, dir, cap)
    }
}

impl<const D: usize> Expand for Jps2<'_, D> {
    #[inline]
    fn pattern(&self, id: u32) -> u32 {
        let (a, b) = (id as usize / self.pb, id as usize % self.pb);
        let mut p = 0u32;
        for o0 in 0..3 {
            let r = (win(self.row(a + o0 - 1), b - 1 + OFF) & 7) as usize;
            p |= self.spread[r] << o0;
        }
        p
    }

    fn succ(&mut self, pat: u32, dirs: u32) -> u32 {
        self.rules.succ(self.memo, pat, dirs)
    }

    fn jump(&mut self, id: u32, m: usize) -> Option<u32> {
        let o = self.rules.off[m];
        let (mut a, mut b) = (id as usize / self.pb, id as usize % self.pb);
        let pb = self.pb;
        if o[0] == 0 {
            return self
                .scan_b(a, (b as i64 + o[1] as i64) as usize, o[1])
                .map(|nb| (a * pb + nb) as u32);
        }
        if o[1] == 0 {
            return self
                .scan_a(b, (a as i64 + o[0] as i64) as usize, o[0])
                .map(|na| (na * pb + b) as u32);
        }
        let (da, db) = (o[0] as i64, o[1] as i64);
        loop {
            let na = (a as i64 + da) as usize;
            let nb = (b as i64 + db) as usize;
            if !(self.v(na, b) && self.v(a, nb) && self.v(na, nb)) {
                return None;
            }
            a = na;
            b = nb;
            let idn = (a * pb + b) as u32;
            if !self.tc.is_empty() && self.targets.contains(idn) {
                return Some(idn);
            }
            if self.scan_a(b, (a as i64 + da) as usize, o[0]).is_some()
                || self.scan_b(a, (b as i64 + db) as usize, o[1]).is_some()
            {
                return Some(idn);
            }
        }
    }
}

/// The unpruned neighbourhood with every move checked exactly (the complete
/// fallback): a move is taken when its bounding-box nodes are valid (which
/// certifies it, see the module docs of `hevc`) or, failing that, when the
/// certified line of sight accepts it.
pub(super) struct Full<'a, const D: usize> {
    g: &'a Grid<D>,
    lat: &'a Lattice<D>,
    rules: &'a Rules<D>,
    delta: f64,
    lin: Vec<isize>,
    /// Check every move with the line of sight, even bounding-box-valid ones.
    strict: bool,
    pub los_checks: u64,
}

impl<'a, const D: usize> Full<'a, D> {
    pub fn new(
        g: &'a Grid<D>,
        lat: &'a Lattice<D>,
        rules: &'a Rules<D>,
        delta: f64,
        strict: bool,
    ) -> Self {
        let lin = lin_offsets(lat, rules);
        Self {
            g,
            lat,
            rules,
            delta,
            lin,
            strict,
            los_checks: 0,
        }
    }
}

impl<const D: usize> Expand for Full<'_, D> {
    fn pattern(&self, id: u32) -> u32 {
        let mut p = 0u32;
        for (k, &o) in self.lin.iter().enumerate() {
            if self.lat.is_valid((id as isize + o) as u32) {
                p |= 1 << k;
            }
        }
        p
    }

    fn succ(&mut self, pat: u32, _dirs: u32) -> u32 {
        pat & self.rules.all
    }

    fn jump(&mut self, id: u32, m: usize) -> Option<u32> {
        let n = (id as isize + self.lin[m]) as u32;
        let pat = self.pattern(id);
        let bb = self.rules.bbox[m];
        if !self.strict && pat & bb == bb {
            return Some(n);
        }
        self.los_checks += 1;
        if line_of_sight(self.g, &self.lat.point(id), &self.lat.point(n), self.delta) {
            Some(n)
        } else {
            None
        }
    }
}
