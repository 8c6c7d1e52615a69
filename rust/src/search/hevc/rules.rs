//! Jump Point Search successor rules on the 3^D neighbourhood, derived from
//! the diagonal-first canonical ordering for any D (no corner cutting).
//!
//! A move `m` from node `x` is *valid* when every node of its bounding box
//! (`x + s`, `s_a ∈ {0, m_a}`) is valid. Reached from `p = x − d`, a valid
//! move `m` is a successor of `(x, d)` when it is
//!
//! * *natural*: `m_a ∈ {0, d_a}` for every axis (the moves a diagonal-first
//!   path may take after `d`), or
//! * *forced*: no path from `p` to `x + m` that avoids `x` — one move, or two
//!   moves through another node of the neighbourhood — is strictly shorter
//!   than `d, m`, or equally long and canonical (its second move's support is
//!   contained in its first's, with equal signs).
//!
//! Why it is exact: replacing a pruned pair `d, m` by its witness either
//! shortens the path or, at equal length, removes one inversion of the
//! move-size sequence (equal length forces the same multiset of move sizes —
//! 1, √2, √3 have no other equal pair sums — and the canonical witness puts
//! the larger move first). So among the optimal paths, one minimising
//! inversions never takes a pruned move, and JPS, which follows every
//! unpruned move, finds it. Checking only the 3^D neighbourhood finds fewer
//! witnesses than exist, which only keeps more moves (safe). In 2D the rule
//! reduces to the classic no-corner-cutting rules (Harabor & Grastien 2014):
//! diagonal moves have no forced neighbours, a straight move has forced
//! neighbours where a side node is valid and the node behind it is not.

/// Neighbourhood geometry and the successor rule for dimension `D`.
#[derive(Debug)]
pub(super) struct Rules<const D: usize> {
    /// 3^D.
    pub n: usize,
    /// Index of the centre (offset 0).
    pub center: usize,
    /// Offset per neighbourhood index (`idx = Σ (o_a + 1) 3^a`).
    pub off: Vec<[i32; D]>,
    /// Bounding-box nodes of the move from the centre, as a pattern mask.
    pub bbox: Vec<u32>,
    /// Natural successors per arrival direction.
    pub natural: Vec<u32>,
    /// Proper non-empty sub-directions of each direction (for diagonal jumps).
    pub subdirs: Vec<Vec<usize>>,
    /// Number of non-zero components per direction.
    pub order: Vec<u32>,
    /// Mask of every non-centre index.
    pub all: u32,
    /// D = 2: successor table `[pattern (9 bits) * 9 + d]`.
    table: Vec<u32>,
}

/// Direction flag meaning "no arrival direction: every valid move".
pub(super) const ALL: u32 = 1 << 31;

impl<const D: usize> Rules<D> {
    pub fn new() -> Self {
        let n = 3usize.pow(D as u32);
        let center = (n - 1) / 2;
        let off: Vec<[i32; D]> = (0..n)
            .map(|mut k| {
                let mut o = [0i32; D];
                for oa in o.iter_mut() {
                    *oa = (k % 3) as i32 - 1;
                    k /= 3;
                }
                o
            })
            .collect();
        let mut r = Rules {
            n,
            center,
            off,
            bbox: vec![0; n],
            natural: vec![0; n],
            subdirs: vec![Vec::new(); n],
            order: vec![0; n],
            all: ((1u64 << n) - 1) as u32 & !(1 << center),
            table: Vec::new(),
        };
        for m in 0..n {
            r.order[m] = r.off[m].iter().filter(|&&x| x != 0).count() as u32;
            r.bbox[m] = r.box_mask(&[0; D], &r.off[m].clone());
            for k in 0..n {
                if k == center {
                    continue;
                }
                let sub = (0..D).all(|a| r.off[k][a] == 0 || r.off[k][a] == r.off[m][a]);
                if sub && m != center {
                    r.natural[m] |= 1 << k;
                    if k != m {
                        r.subdirs[m].push(k);
                    }
                }
            }
        }
        if D == 2 {
            let mut t = vec![0u32; 512 * n];
            for pat in 0..512u32 {
                if pat >> center & 1 == 0 {
                    continue;
                }
                for d in 0..n {
                    if d != center {
                        t[pat as usize * n + d] = r.succ_generic(pat, d);
                    }
                }
            }
            r.table = t;
        }
        r
    }

    #[inline]
    pub fn idx(o: &[i32; D]) -> Option<usize> {
        let mut k = 0usize;
        let mut p = 1usize;
        for &x in o.iter() {
            if !(-1..=1).contains(&x) {
                return None;
            }
            k += (x + 1) as usize * p;
            p *= 3;
        }
        Some(k)
    }

    /// Pattern mask of the box spanned by neighbourhood offsets `a` and `b`.
    fn box_mask(&self, a: &[i32; D], b: &[i32; D]) -> u32 {
        let mut mask = 0u32;
        let mut free = [0usize; D];
        let mut cnt = 0;
        for ax in 0..D {
            if a[ax] != b[ax] {
                free[cnt] = ax;
                cnt += 1;
            }
        }
        for s in 0..(1u32 << cnt) {
            let mut o = *a;
            for (j, &ax) in free[..cnt].iter().enumerate() {
                if s >> j & 1 == 1 {
                    o[ax] = b[ax];
                }
            }
            mask |= 1 << Self::idx(&o).unwrap();
        }
        mask
    }

    /// Whether the move between neighbourhood offsets `a` and `b` (adjacent)
    /// is valid in `pat`.
    fn move_ok(&self, pat: u32, a: &[i32; D], b: &[i32; D]) -> bool {
        let m = self.box_mask(a, b);
        pat & m == m
    }

    /// Valid moves out of the centre.
    #[inline]
    pub fn valid_moves(&self, pat: u32) -> u32 {
        let mut out = 0;
        for m in 0..self.n {
            if m != self.center && pat & self.bbox[m] == self.bbox[m] {
                out |= 1 << m;
            }
        }
        out
    }

    /// Successors of `(centre, d)` under the pattern (the module rule).
    pub fn succ_generic(&self, pat: u32, d: usize) -> u32 {
        let len = |o: &[i32; D]| (o.iter().filter(|&&x| x != 0).count() as f64).sqrt();
        let mut p = self.off[d];
        for x in p.iter_mut() {
            *x = -*x;
        }
        let ld = len(&self.off[d]);
        let mut out = 0u32;
        for m in 0..self.n {
            if m == self.center || pat & self.bbox[m] != self.bbox[m] {
                continue;
            }
            if self.natural[d] >> m & 1 == 1 {
                out |= 1 << m;
                continue;
            }
            let nn = self.off[m];
            if nn == p {
                continue;
            }
            let total = ld + len(&nn);
            // one move p -> n
            let mut o1 = [0i32; D];
            for a in 0..D {
                o1[a] = nn[a] - p[a];
            }
            if o1.iter().all(|x| (-1..=1).contains(x)) && self.move_ok(pat, &p, &nn) {
                continue;
            }
            // two moves p -> y -> n through y != centre
            let mut pruned = false;
            for y in 0..self.n {
                if y == self.center || pat >> y & 1 == 0 {
                    continue;
                }
                let oy = self.off[y];
                if oy == p || oy == nn {
                    continue;
                }
                let mut m1 = [0i32; D];
                let mut m2 = [0i32; D];
                for a in 0..D {
                    m1[a] = oy[a] - p[a];
                    m2[a] = nn[a] - oy[a];
                }
                if !m1.iter().all(|x| (-1..=1).contains(x))
                    || !m2.iter().all(|x| (-1..=1).contains(x))
                {
                    continue;
                }
                if !self.move_ok(pat, &p, &oy) || !self.move_ok(pat, &oy, &nn) {
                    continue;
                }
                let l = len(&m1) + len(&m2);
                let nested = (0..D).all(|a| m2[a] == 0 || m2[a] == m1[a]);
                if l < total - 1e-9 || ((l - total).abs() <= 1e-9 && nested) {
                    pruned = true;
                    break;
                }
            }
            if !pruned {
                out |= 1 << m;
            }
        }
        out
    }

    /// Successors for a direction set (`ALL` = every valid move), using the
    /// 2D table or the memo.
    #[inline]
    pub fn succ(&self, memo: &mut Memo, pat: u32, dirs: u32) -> u32 {
        if dirs & ALL != 0 {
            return self.valid_moves(pat);
        }
        let mut out = 0;
        let mut ds = dirs;
        while ds != 0 {
            let d = ds.trailing_zeros() as usize;
            ds &= ds - 1;
            out |= self.succ_one(memo, pat, d);
        }
        out
    }

    #[inline]
    pub fn succ_one(&self, memo: &mut Memo, pat: u32, d: usize) -> u32 {
        if D == 2 {
            return self.table[pat as usize * self.n + d];
        }
        memo.get(pat, d as u32, || self.succ_generic(pat, d))
    }

    /// Whether `(centre, d)` has a forced (non-natural) successor.
    #[inline]
    pub fn forced(&self, memo: &mut Memo, pat: u32, d: usize) -> bool {
        self.succ_one(memo, pat, d) & !self.natural[d] != 0
    }
}

/// Direct-mapped cache of 3D successor masks keyed by (pattern, direction).
#[derive(Debug, Default)]
pub(super) struct Memo {
    keys: Vec<u32>,
    vals: Vec<u32>,
    pub misses: u64,
}

const MEMO_BITS: u32 = 16;

impl Memo {
    #[inline]
    fn get(&mut self, pat: u32, d: u32, f: impl FnOnce() -> u32) -> u32 {
        if self.keys.is_empty() {
            self.keys = vec![u32::MAX; 1 << MEMO_BITS];
            self.vals = vec![0; 1 << MEMO_BITS];
        }
        // pattern has 27 bits (its centre bit is always set), d < 27: the
        // key drops the centre bit to fit 32 bits.
        let key = ((pat & !(1 << 13)) << 5) | d;
        let slot = (key.wrapping_mul(0x9E37_79B9) >> (32 - MEMO_BITS)) as usize;
        if self.keys[slot] == key {
            return self.vals[slot];
        }
        self.misses += 1;
        let v = f();
        self.keys[slot] = key;
        self.vals[slot] = v;
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn free_space_has_no_forced_neighbours() {
        let r2 = Rules::<2>::new();
        let full2 = (1u32 << 9) - 1;
        for d in 0..9 {
            if d != r2.center {
                assert_eq!(r2.succ_generic(full2, d), r2.natural[d], "2D d={d}");
            }
        }
        let r3 = Rules::<3>::new();
        let full3 = (1u32 << 27) - 1;
        for d in 0..27 {
            if d != r3.center {
                assert_eq!(r3.succ_generic(full3, d), r3.natural[d], "3D d={d}");
            }
        }
    }

    /// The generic rule equals the classic 2D no-corner-cutting rules.
    #[test]
    fn matches_classic_2d_rules() {
        let r = Rules::<2>::new();
        let v = |pat: u32, o: [i32; 2]| pat >> Rules::<2>::idx(&o).unwrap() & 1 == 1;
        for pat in 0..512u32 {
            if pat >> 4 & 1 == 0 {
                continue;
            }
            for d in 0..9 {
                if d == 4 {
                    continue;
                }
                let od = r.off[d];
                if !v(pat, [-od[0], -od[1]]) {
                    continue; // the parent must be valid
                }
                // also the arrival move itself must be valid
                let back = Rules::<2>::idx(&[-od[0], -od[1]]).unwrap();
                if pat & r.bbox[back] != r.bbox[back] {
                    continue;
                }
                let got = r.succ_generic(pat, d);
                let mut want = 0u32;
                let valid_moves = r.valid_moves(pat);
                if od[0] != 0 && od[1] != 0 {
                    want = r.natural[d] & valid_moves;
                } else {
                    let (ax, s) = if od[0] != 0 { (0, od[0]) } else { (1, od[1]) };
                    want |= r.natural[d] & valid_moves;
                    for side in [-1, 1] {
                        let mut sn = [0, 0];
                        sn[1 - ax] = side;
                        let mut behind = sn;
                        behind[ax] = -s;
                        if v(pat, sn) && !v(pat, behind) {
                            let mut dg = sn;
                            dg[ax] = s;
                            for o in [sn, dg] {
                                let k = Rules::<2>::idx(&o).unwrap();
                                if valid_moves >> k & 1 == 1 {
                                    want |= 1 << k;
                                }
                            }
                        }
                    }
                }
                assert_eq!(got, want, "pat {pat:09b} d {od:?}");
            }
        }
    }
}
