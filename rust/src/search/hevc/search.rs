//! The HEVC search loop: best-first search over jump points with
//! Theta*-style any-angle parents and the multi-objective cost, plus the
//! scratch memory it reuses across queries.

use super::jump::{Expand, Targets};
use super::lattice::Lattice;
use super::rules::{Memo, ALL};
use super::Weights;
use crate::error::Result;
use crate::grid::Grid;
use crate::los::line_of_sight;
use crate::search::heap::{key, node_of, IndexedHeap, NOT_IN_HEAP};
use crate::search::{dist, Budget, Stats};

/// Slot of the start point.
pub(super) const START: u32 = 0;
/// Slot of the goal point.
pub(super) const GOAL: u32 = 1;
const NONE: u32 = u32::MAX;

/// One search record (a jump point, or the start/goal point).
#[derive(Debug, Clone, Copy)]
pub(super) struct Rec {
    pub node: u32,
    pub parent: u32,
    /// Cost-to-come (exact once settled).
    pub g: f64,
    /// Cost-to-come without the last link's clearance penalty.
    pub glb: f64,
    /// Arrival directions seen (bit per neighbourhood index, or `ALL`).
    pub dirs: u32,
    /// Arrival directions already expanded.
    pub done: u32,
    /// Best certified predecessor (a jump segment, or a verified shortcut)
    /// and its cost without the link penalty: the fallback when an assumed
    /// shortcut fails its line of sight.
    pub alt: u32,
    pub galt: f64,
    /// `UNVERIFIED` / `PEN_PENDING`.
    pub flags: u8,
}

/// The link `parent → node` is an assumed shortcut whose line of sight is
/// checked when the node is popped (Lazy Theta*).
const UNVERIFIED: u8 = 1;
/// The link's clearance penalty is not yet in `g` (added when popped).
const PEN_PENDING: u8 = 2;

/// Node id → slot map: dense with generation tags for moderate lattices, a
/// hash table for huge (3D) ones.
#[derive(Debug)]
enum SlotMap {
    Dense {
        tag: Vec<u32>,
        slot: Vec<u32>,
        gen: u32,
    },
    Hash {
        keys: Vec<u32>,
        vals: Vec<u32>,
        used: usize,
    },
}

/// Lattices up to this many padded nodes use the dense slot map.
const DENSE_MAX: usize = 1 << 23;

/// Reusable per-thread search memory.
#[derive(Debug)]
pub(super) struct Scratch {
    map: SlotMap,
    pub recs: Vec<Rec>,
    pos: Vec<u32>,
    heap: IndexedHeap,
    pub memo: Memo,
}

impl Default for Scratch {
    fn default() -> Self {
        Self {
            map: SlotMap::Dense {
                tag: Vec::new(),
                slot: Vec::new(),
                gen: 0,
            },
            recs: Vec::new(),
            pos: Vec::new(),
            heap: IndexedHeap::default(),
            memo: Memo::default(),
        }
    }
}

#[inline]
fn hash(k: u32) -> usize {
    (k.wrapping_mul(0x9E37_79B9) ^ (k >> 16)) as usize
}

impl Scratch {
    /// Starts a new query over a lattice of `plen` padded nodes.
    pub fn reset(&mut self, plen: usize) {
        self.recs.clear();
        self.pos.clear();
        self.heap.clear();
        let want_dense = plen <= DENSE_MAX;
        match (&mut self.map, want_dense) {
            (SlotMap::Dense { tag, slot, gen }, true) => {
                if tag.len() < plen {
                    tag.resize(plen, 0);
                    slot.resize(plen, 0);
                }
                *gen = gen.wrapping_add(1);
                if *gen == 0 {
                    tag.iter_mut().for_each(|t| *t = 0);
                    *gen = 1;
                }
            }
            (SlotMap::Hash { keys, used, .. }, false) => {
                if *used > 0 {
                    keys.iter_mut().for_each(|k| *k = NONE);
                    *used = 0;
                }
            }
            (m, true) => {
                *m = SlotMap::Dense {
                    tag: vec![0; plen],
                    slot: vec![0; plen],
                    gen: 1,
                }
            }
            (m, false) => {
                *m = SlotMap::Hash {
                    keys: vec![NONE; 1 << 16],
                    vals: vec![0; 1 << 16],
                    used: 0,
                }
            }
        }
    }

    fn push_rec(&mut self, node: u32) -> u32 {
        let s = self.recs.len() as u32;
        self.recs.push(Rec {
            node,
            parent: NONE,
            g: f64::INFINITY,
            glb: f64::INFINITY,
            dirs: 0,
            done: 0,
            alt: NONE,
            galt: f64::INFINITY,
            flags: 0,
        });
        self.pos.push(NOT_IN_HEAP);
        s
    }

    /// The slot of lattice node `node`, created (unreached) if new.
    #[inline]
    pub fn slot(&mut self, node: u32) -> u32 {
        let next = self.recs.len() as u32;
        let (s, new) = match &mut self.map {
            SlotMap::Dense { tag, slot, gen } => {
                let i = node as usize;
                if tag[i] == *gen {
                    (slot[i], false)
                } else {
                    tag[i] = *gen;
                    slot[i] = next;
                    (next, true)
                }
            }
            SlotMap::Hash { keys, vals, used } => {
                if (*used + 1) * 2 > keys.len() {
                    let cap = keys.len() * 2;
                    let mut nk = vec![NONE; cap];
                    let mut nv = vec![0u32; cap];
                    for (k, v) in keys.iter().zip(vals.iter()) {
                        if *k != NONE {
                            let mut h = hash(*k) & (cap - 1);
                            while nk[h] != NONE {
                                h = (h + 1) & (cap - 1);
                            }
                            nk[h] = *k;
                            nv[h] = *v;
                        }
                    }
                    *keys = nk;
                    *vals = nv;
                }
                let mask = keys.len() - 1;
                let mut h = hash(node) & mask;
                loop {
                    if keys[h] == node {
                        break (vals[h], false);
                    }
                    if keys[h] == NONE {
                        keys[h] = node;
                        vals[h] = next;
                        *used += 1;
                        break (next, true);
                    }
                    h = (h + 1) & mask;
                }
            }
        };
        if new {
            self.push_rec(node);
        }
        s
    }
}

/// The multi-objective cost (module docs of `hevc`).
#[derive(Debug, Clone, Copy)]
pub(super) struct Cost<'a, const D: usize> {
    pub lat: &'a Lattice<D>,
    pub w: Weights,
    /// Top of the soft band, Δ + band.
    pub top: f64,
}

impl<const D: usize> Cost<'_, D> {
    /// Soft-band shortfall at a lattice node.
    #[inline]
    pub fn node_pen(&self, id: u32) -> f64 {
        (self.top - self.lat.dval(id) as f64).max(0.0)
    }

    /// ∫ max(0, Δ + band − D) ds along `a → b`: samples every ≤ 1 cell, D
    /// taken at the nearest lattice node (exact there); stretches whose
    /// 1-Lipschitz lower bound clears the band are skipped.
    pub fn seg_pen(&self, a: &[f64; D], b: &[f64; D]) -> f64 {
        let len = dist(a, b);
        if len == 0.0 || self.w.band <= 0.0 {
            return 0.0;
        }
        let n = len.ceil().max(1.0) as usize;
        let s = len / n as f64;
        let top = self.top as f32;
        // |x − nearest lattice node| ≤ √D / 4
        let slack = (D as f32).sqrt() * 0.25;
        let mut step = [0.0; D];
        let mut x0 = [0.0; D];
        for i in 0..D {
            // doubled coordinates, shifted by the padding ring and ½ for rounding
            step[i] = 2.0 * (b[i] - a[i]) / n as f64;
            x0[i] = 2.0 * a[i] + 0.5 * step[i] + 1.5;
        }
        let strides = self.lat.pstrides;
        let mut acc = 0.0f32;
        let mut k = 0usize;
        while k < n {
            let kf = k as f64;
            let mut id = 0usize;
            for i in 0..D {
                id += (x0[i] + kf * step[i]) as usize * strides[i];
            }
            let dn = self.lat.dval(id as u32);
            let sf = top - dn;
            if sf > 0.0 {
                acc += sf;
                k += 1;
            } else {
                let free = (dn - slack - top) as f64;
                k += if free > s { (free / s) as usize } else { 1 };
            }
        }
        acc as f64 * s
    }

    /// κ = 1 − cos(turn) at `a` between `prev → a` and `a → b`.
    #[inline]
    pub fn kappa(prev: &[f64; D], a: &[f64; D], b: &[f64; D]) -> f64 {
        let (mut uv, mut uu, mut vv) = (0.0, 0.0, 0.0);
        for i in 0..D {
            let u = a[i] - prev[i];
            let v = b[i] - a[i];
            uv += u * v;
            uu += u * u;
            vv += v * v;
        }
        if uu < 1e-24 || vv < 1e-24 {
            return 0.0;
        }
        (1.0 - uv / (uu * vv).sqrt()).clamp(0.0, 2.0)
    }

    /// Cost of the edge `a → b` entered from `prev`.
    #[inline]
    pub fn edge(&self, prev: Option<&[f64; D]>, a: &[f64; D], b: &[f64; D]) -> f64 {
        let mut c = self.edge_lb(prev, a, b);
        if self.w.beta > 0.0 {
            c += self.w.beta * self.seg_pen(a, b);
        }
        c
    }

    /// The edge cost without its clearance penalty (a lower bound).
    #[inline]
    pub fn edge_lb(&self, prev: Option<&[f64; D]>, a: &[f64; D], b: &[f64; D]) -> f64 {
        let mut c = self.w.alpha * dist(a, b);
        if self.w.gamma > 0.0 {
            if let Some(p) = prev {
                c += self.w.gamma * Self::kappa(p, a, b);
            }
        }
        c
    }
}

/// Everything one search needs.
pub(super) struct Ctx<'a, const D: usize> {
    pub g: &'a Grid<D>,
    pub lat: &'a Lattice<D>,
    pub cost: Cost<'a, D>,
    pub delta: f64,
    pub start: [f64; D],
    pub goal: [f64; D],
    /// Lattice nodes in certified sight of the start.
    pub seeds: Vec<u32>,
    /// Lattice nodes in certified sight of the goal.
    pub targets: Targets,
    /// Δ-offset termination: expanded nodes this close to the goal try to
    /// connect to it directly.
    pub term_radius: f64,
}

/// Whether `c` continues the ray `a → b` beyond `b` (same direction).
#[inline]
fn collinear<const D: usize>(a: &[f64; D], b: &[f64; D], c: &[f64; D]) -> bool {
    let mut uv = 0.0;
    let mut uu = 0.0;
    let mut vv = 0.0;
    for i in 0..D {
        let u = b[i] - a[i];
        let v = c[i] - b[i];
        uv += u * v;
        uu += u * u;
        vv += v * v;
    }
    uu > 0.0 && vv > 0.0 && (uv * uv - uu * vv).abs() <= 1e-12 * uu * vv && uv > 0.0
}

/// Search counters beyond [`Stats`].
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Counters {
    pub dir_reexpansions: u64,
}

impl<const D: usize> Ctx<'_, D> {
    #[inline]
    fn pt(&self, sc: &Scratch, s: u32) -> [f64; D] {
        match s {
            START => self.start,
            GOAL => self.goal,
            _ => self.lat.point(sc.recs[s as usize].node),
        }
    }

    #[inline]
    fn prev_pt(&self, sc: &Scratch, s: u32) -> Option<[f64; D]> {
        if s == START {
            None
        } else {
            Some(self.pt(sc, sc.recs[s as usize].parent))
        }
    }

    #[inline]
    fn priority(&self, id: u32, g: f64, p: &[f64; D]) -> (f64, f64) {
        let h = self.cost.w.alpha * dist(p, &self.goal);
        let mut f = g + h;
        if self.cost.w.lam > 0.0 {
            f += self.cost.w.lam * self.cost.node_pen(id);
        }
        (f, h)
    }

    fn push(&self, sc: &mut Scratch, s: u32) {
        let r = sc.recs[s as usize];
        let p = self.pt(sc, s);
        let (f, h) = if s == GOAL {
            (r.g, 0.0)
        } else {
            self.priority(r.node, r.g, &p)
        };
        sc.heap.push_or_decrease(key(f.max(0.0), h, s), &mut sc.pos);
    }

    /// Offers the goal point to slot `u`: through `parent(u)` when it sees
    /// the goal (Theta* path 2), else through `u` (`known`: `u` is a target).
    fn relax_goal(&self, sc: &mut Scratch, stats: &mut Stats, u: u32, known: bool) {
        let ru = sc.recs[u as usize];
        if u != START {
            let par = ru.parent;
            let ppar = self.pt(sc, par);
            let c2 = sc.recs[par as usize].g
                + self
                    .cost
                    .edge(self.prev_pt(sc, par).as_ref(), &ppar, &self.goal);
            if c2 < sc.recs[GOAL as usize].g {
                stats.los_checks += 1;
                if line_of_sight(self.g, &ppar, &self.goal, self.delta) {
                    let gr = &mut sc.recs[GOAL as usize];
                    gr.g = c2;
                    gr.parent = par;
                    self.push(sc, GOAL);
                    return;
                }
            }
        }
        let pu = self.pt(sc, u);
        let c1 = ru.g
            + self
                .cost
                .edge(self.prev_pt(sc, u).as_ref(), &pu, &self.goal);
        if c1 < sc.recs[GOAL as usize].g && {
            known || {
                stats.los_checks += 1;
                line_of_sight(self.g, &pu, &self.goal, self.delta)
            }
        } {
            let gr = &mut sc.recs[GOAL as usize];
            gr.g = c1;
            gr.parent = u;
            self.push(sc, GOAL);
        }
    }

    /// Jump point `j` reached from slot `u` by a jump in direction `m`.
    /// Costs are lower bounds here (no clearance penalty) and a shortcut
    /// through `parent(u)` is assumed visible; both are settled when `j` is
    /// popped ([`Ctx::settle`]).
    fn generate(&self, sc: &mut Scratch, cnt: &mut Counters, j: u32, u: u32, m: usize) {
        let slot = sc.slot(j);
        let pj = self.lat.point(j);
        let ru = sc.recs[u as usize];
        let pu = self.pt(sc, u);
        let c1 = ru.g + self.cost.edge_lb(self.prev_pt(sc, u).as_ref(), &pu, &pj);
        let mut best = (c1, u, 0u8);
        if u != START {
            let par = ru.parent;
            let ppar = self.pt(sc, par);
            let c2 = sc.recs[par as usize].g
                + self
                    .cost
                    .edge_lb(self.prev_pt(sc, par).as_ref(), &ppar, &pj);
            if c2 < c1 {
                // A jump continuing the parent's direction needs no check:
                // two collinear certified segments through a valid node.
                let f = if collinear(&ppar, &pu, &pj) {
                    0
                } else {
                    UNVERIFIED
                };
                best = (c2, par, f);
            }
        }
        let pen = if self.cost.w.beta > 0.0 {
            PEN_PENDING
        } else {
            0
        };
        let bitm = 1u32 << m;
        let rec = &mut sc.recs[slot as usize];
        // Expanded records keep their cost (Theta*: no reopening, which with
        // lazily settled costs would let an optimistic bound reopen a node
        // forever); a new arrival direction still re-queues them.
        if rec.done == 0 {
            if c1 < rec.galt {
                rec.galt = c1;
                rec.alt = u;
            }
            if best.0 < rec.glb - 1e-12 * (1.0 + best.0) {
                if rec.flags & UNVERIFIED == 0 && rec.parent != NONE && rec.glb < rec.galt {
                    rec.galt = rec.glb;
                    rec.alt = rec.parent;
                }
                rec.g = best.0;
                rec.glb = best.0;
                rec.parent = best.1;
                rec.flags = best.2 | pen;
                rec.dirs |= bitm;
                self.push(sc, slot);
                return;
            }
        }
        if rec.dirs & bitm == 0 {
            rec.dirs |= bitm;
            if rec.done != 0 {
                cnt.dir_reexpansions += 1;
            }
            if sc.pos[slot as usize] == NOT_IN_HEAP {
                self.push(sc, slot);
            }
        }
    }

    /// Settles a popped record: checks an assumed shortcut (falling back to
    /// the best jump-segment predecessor) and adds the pending clearance
    /// penalty. Returns whether its cost rose (then it is re-queued).
    fn settle(&self, sc: &mut Scratch, stats: &mut Stats, u: u32) -> bool {
        let mut r = sc.recs[u as usize];
        if r.flags == 0 {
            return false;
        }
        let p = self.pt(sc, u);
        let mut rose = false;
        if r.flags & UNVERIFIED != 0 {
            stats.los_checks += 1;
            let pp = self.pt(sc, r.parent);
            if !line_of_sight(self.g, &p, &pp, self.delta) {
                r.parent = r.alt;
                r.g = r.galt;
                r.glb = r.galt;
                rose = true;
            }
        }
        if r.flags & PEN_PENDING != 0 {
            let pen = self.cost.w.beta * self.cost.seg_pen(&self.pt(sc, r.parent), &p);
            if pen > 0.0 {
                r.g = r.glb + pen;
                rose = true;
            }
        }
        r.flags = 0;
        sc.recs[u as usize] = r;
        if rose {
            self.push(sc, u);
        }
        rose
    }

    /// Runs the search with successor generator `exp`. `Ok(None)` when the
    /// open list empties without reaching the goal.
    pub fn run<E: Expand>(
        &self,
        exp: &mut E,
        sc: &mut Scratch,
        budget: &Budget,
        stats: &mut Stats,
        cnt: &mut Counters,
    ) -> Result<Option<Vec<[f64; D]>>> {
        sc.reset(self.lat.plen);
        sc.push_rec(NONE); // START
        sc.recs[START as usize].g = 0.0;
        sc.recs[START as usize].parent = START;
        sc.push_rec(NONE); // GOAL
        for &s in &self.seeds {
            let slot = sc.slot(s);
            let p = self.lat.point(s);
            let c = self.cost.edge_lb(None, &self.start, &p);
            let pen = if self.cost.w.beta > 0.0 {
                PEN_PENDING
            } else {
                0
            };
            let r = &mut sc.recs[slot as usize];
            r.dirs |= ALL;
            if c < r.glb {
                r.g = c;
                r.glb = c;
                r.parent = START;
                r.galt = c;
                r.alt = START;
                r.flags = pen;
            }
            self.push(sc, slot);
        }
        stats.generated += self.seeds.len() as u64;
        while let Some(top) = sc.heap.pop(&mut sc.pos) {
            let u = node_of(top);
            if u == GOAL {
                return Ok(Some(self.reconstruct(sc)));
            }
            if self.settle(sc, stats, u) {
                continue;
            }
            budget.check(stats.expanded)?;
            stats.expanded += 1;
            let r = sc.recs[u as usize];
            let pending = r.dirs & !r.done;
            sc.recs[u as usize].done |= pending;
            if pending == 0 {
                continue;
            }
            let x = r.node;
            if self.targets.contains(x) {
                self.relax_goal(sc, stats, u, true);
            } else if self.term_radius > 0.0
                && dist(&self.lat.point(x), &self.goal) <= self.term_radius
            {
                self.relax_goal(sc, stats, u, false);
            }
            let pat = exp.pattern(x);
            let mut sm = exp.succ(pat, pending);
            while sm != 0 {
                let m = sm.trailing_zeros() as usize;
                sm &= sm - 1;
                if let Some(j) = exp.jump(x, m) {
                    stats.generated += 1;
                    self.generate(sc, cnt, j, u, m);
                }
            }
        }
        Ok(None)
    }

    fn reconstruct(&self, sc: &Scratch) -> Vec<[f64; D]> {
        let mut pts = vec![self.goal];
        let mut s = sc.recs[GOAL as usize].parent;
        let mut guard = sc.recs.len() + 2;
        while s != START && guard > 0 {
            pts.push(self.pt(sc, s));
            s = sc.recs[s as usize].parent;
            guard -= 1;
        }
        pts.push(self.start);
        pts.reverse();
        pts.dedup();
        if pts.len() == 1 {
            pts.push(self.goal);
        }
        pts
    }
}
