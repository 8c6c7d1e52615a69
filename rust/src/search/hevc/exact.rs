//! Length-only HEVC in 2D: the exact shortest Δ-safe path, found by a lazy
//! A* over the taut paths of the tangent geometry (`search::tangent`),
//! pruned by the fast jump-point path's length.
//!
//! A state is "arrived at corner v, wrapping in sense σ, along the tangent
//! leaving (corner u, sense τ)" — the key (u, τ, v, σ) fixes the tangent
//! segment and its arrival direction; its cost-to-come depends on the
//! predecessor state only through the arc turned at u. Successors are the
//! bitangents to corners inside the ellipse {p : |c p| + |p goal| ≤ U − g + 3Δ}
//! (U = the jump-point path's length, a certified upper bound) whose ends
//! lie in both sectors and that continue the turn taut; the segment's line
//! of sight is checked when its state is popped (lazily, like Lazy Theta*:
//! it is the same segment for every predecessor), the arc's when it is
//! generated (it depends on the predecessor). A popped state is dropped
//! when an expanded state at the same (corner, sense) dominates it: it
//! entered no later in the turn and `g_A + Δ·arc ≤ g_B` over a clear arc.
//!
//! Why it is exact: the Euclidean heuristic is consistent for segments and
//! arcs, every taut path is a path of this state graph, and a shortest
//! Δ-safe path is taut (module docs of `search::tangent`); states whose
//! lower bound exceeds U cannot be on a path shorter than the one we have.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use crate::error::Result;
use crate::grid::Grid;
use crate::search::heap::{f_of, key, node_of, OpenList};
use crate::search::tangent::{
    arc_clear, bitangent, in_sector, on_circle, segment_clear, tangent_from_point,
    tangent_to_point, turn, Corners, Route, Wrap,
};
use crate::search::{dist, Budget, Stats};

const START: u32 = u32::MAX - 1;
const GOAL: u32 = u32::MAX;
const VERIFIED: u8 = 1;
const CLOSED: u8 = 2;
const DEAD: u8 = 4;

#[derive(Debug, Clone, Copy)]
struct St {
    corner: u32,
    s: i8,
    /// Arrival direction on `corner` (unit).
    u: [f64; 2],
    /// Departure direction on the predecessor's corner.
    u_dep: [f64; 2],
    /// Arrival point and departure point of the incoming segment.
    pt: [f64; 2],
    from: [f64; 2],
    g: f64,
    parent: u32,
    flags: u8,
}

/// Multiply-shift hasher for the small integer keys.
#[derive(Default)]
pub(super) struct KeyHasher(u64);
impl Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0.rotate_left(8) ^ b as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        }
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0 ^ v)
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .rotate_left(29);
    }
}
type Map<K, V> = HashMap<K, V, BuildHasherDefault<KeyHasher>>;

/// Reusable memory of the exact search.
#[derive(Default)]
pub(super) struct ExactScratch {
    states: Vec<St>,
    index: Map<u64, u32>,
    dominance: Map<u64, Vec<u32>>,
    open: OpenList,
    cand: Vec<u32>,
}

#[inline]
fn skey(pc: u32, ps: i8, c: u32, s: i8) -> u64 {
    ((pc as u64) << 32 | c as u64) ^ ((ps < 0) as u64) << 63 ^ ((s < 0) as u64) << 62
}

/// What the exact search did.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct ExactStats {
    pub expanded: u64,
    pub generated: u64,
    pub los: u64,
    pub arcs: u64,
}

/// The exact shortest Δ-safe route from `start` to `goal` among routes no
/// longer than `upper` (cells), or `None` when there is none (the
/// caller's path of length `upper` is then optimal). `r` = Δ (cells).
#[allow(clippy::too_many_arguments)]
pub(super) fn exact_route(
    g: &Grid<2>,
    cs: &Corners,
    r: f64,
    start: [f64; 2],
    goal: [f64; 2],
    upper: f64,
    budget: &Budget,
    sc: &mut ExactScratch,
    out: &mut ExactStats,
) -> Result<Option<Route>> {
    let cap = upper * (1.0 + 1e-9) + 1e-9;
    sc.states.clear();
    sc.index.clear();
    sc.dominance.clear();
    sc.open.clear();
    let h = |p: &[f64; 2]| dist(p, &goal);
    sc.states.push(St {
        corner: START,
        s: 0,
        u: [0.0; 2],
        u_dep: [0.0; 2],
        pt: start,
        from: start,
        g: 0.0,
        parent: u32::MAX,
        flags: VERIFIED,
    });
    sc.open.push(key(h(&start), h(&start), 0));
    while let Some(top) = sc.open.pop() {
        let k = node_of(top) as usize;
        let st = sc.states[k];
        if st.flags & (CLOSED | DEAD) != 0 || f_of(top) > st.g + h(&st.pt) + 1e-12 * (1.0 + st.g) {
            continue;
        }
        if st.flags & VERIFIED == 0 {
            out.los += 1;
            if !segment_clear(g, &st.from, &st.pt, r) {
                sc.states[k].flags |= DEAD;
                continue;
            }
            sc.states[k].flags |= VERIFIED;
        }
        if st.corner == GOAL {
            return Ok(Some(route(g, cs, r, start, goal, &sc.states, k)));
        }
        budget.check(out.expanded)?;
        if st.corner != START {
            let dk = (st.corner as u64) << 1 | (st.s < 0) as u64;
            let c = cs.pos[st.corner as usize];
            let q = cs.quad[st.corner as usize];
            let doms = sc.dominance.entry(dk).or_default();
            let dominated = doms.iter().any(|&a| {
                let a = &sc.states[a as usize];
                match turn(a.u, st.u, st.s) {
                    Some(phi) => {
                        a.g + r * phi <= st.g + 1e-12 * (1.0 + st.g)
                            && arc_clear(g, c, q, r, a.u, st.u)
                    }
                    None => false,
                }
            });
            if dominated {
                sc.states[k].flags |= CLOSED;
                continue;
            }
            doms.push(k as u32);
        }
        sc.states[k].flags |= CLOSED;
        out.expanded += 1;
        expand(g, cs, r, goal, cap, k, sc, out);
    }
    Ok(None)
}

/// Generates the successors of state `k`.
#[allow(clippy::too_many_arguments)]
fn expand(
    g: &Grid<2>,
    cs: &Corners,
    r: f64,
    goal: [f64; 2],
    cap: f64,
    k: usize,
    sc: &mut ExactScratch,
    out: &mut ExactStats,
) {
    let st = sc.states[k];
    let at_start = st.corner == START;
    let (c, q) = if at_start {
        (st.pt, [0i8; 2])
    } else {
        (cs.pos[st.corner as usize], cs.quad[st.corner as usize])
    };
    let offer = |sc: &mut ExactScratch, kk: u64, mut ns: St| {
        let f = ns.g + dist(&ns.pt, &goal);
        match sc.index.get(&kk) {
            Some(&i) => {
                let old = &mut sc.states[i as usize];
                if old.flags & (CLOSED | DEAD) != 0 || old.g <= ns.g {
                    return;
                }
                old.g = ns.g;
                old.parent = ns.parent;
                sc.open.push(key(f, f - ns.g, i));
            }
            None => {
                let i = sc.states.len() as u32;
                ns.flags = 0;
                sc.states.push(ns);
                sc.index.insert(kk, i);
                sc.open.push(key(f, f - ns.g, i));
            }
        }
    };
    // The goal, in sight of the departure point.
    if !at_start {
        for _ in 0..1 {
            let Some(ud) = tangent_to_point(c, r, st.s, goal) else {
                break;
            };
            if !in_sector(ud, q) {
                break;
            }
            let Some(phi) = turn(st.u, ud, st.s) else {
                break;
            };
            let dep = on_circle(c, r, ud);
            let gn = st.g + r * phi + dist(&dep, &goal);
            if gn > cap {
                break;
            }
            out.arcs += 1;
            if !arc_clear(g, c, q, r, st.u, ud) {
                break;
            }
            out.generated += 1;
            let ns = St {
                corner: GOAL,
                s: 0,
                u: [0.0; 2],
                u_dep: ud,
                pt: goal,
                from: dep,
                g: gn,
                parent: k as u32,
                flags: 0,
            };
            offer(sc, skey(st.corner, st.s, GOAL, 0), ns);
        }
    }
    // Candidate corners: inside the ellipse with foci c and the goal.
    let reach = cap - st.g + 3.0 * r;
    let f2 = dist(&c, &goal);
    if reach < f2 {
        return;
    }
    let a = 0.5 * reach;
    let fh = 0.5 * f2;
    let b = (a * a - fh * fh).max(0.0).sqrt();
    let (ct, stn) = if f2 > 0.0 {
        ((goal[0] - c[0]) / f2, (goal[1] - c[1]) / f2)
    } else {
        (1.0, 0.0)
    };
    let ex = (a * a * ct * ct + b * b * stn * stn).sqrt();
    let ey = (a * a * stn * stn + b * b * ct * ct).sqrt();
    let m = [0.5 * (c[0] + goal[0]), 0.5 * (c[1] + goal[1])];
    let mut cand = std::mem::take(&mut sc.cand);
    cand.clear();
    cs.for_each_in([m[0] - ex, m[1] - ey], [m[0] + ex, m[1] + ey], |v| {
        cand.push(v)
    });
    for &v in &cand {
        if v == st.corner {
            continue;
        }
        let pv = cs.pos[v as usize];
        if dist(&c, &pv) + dist(&pv, &goal) > reach {
            continue;
        }
        let qv = cs.quad[v as usize];
        for sv in [1i8, -1] {
            let (ud, ua, phi) = if at_start {
                let Some(ua) = tangent_from_point(c, pv, r, sv) else {
                    continue;
                };
                ([0.0; 2], ua, 0.0)
            } else {
                let Some((ud, ua)) = bitangent(c, st.s, pv, sv, r) else {
                    continue;
                };
                if !in_sector(ud, q) {
                    continue;
                }
                let Some(phi) = turn(st.u, ud, st.s) else {
                    continue;
                };
                (ud, ua, phi)
            };
            if !in_sector(ua, qv) {
                continue;
            }
            let dep = if at_start { c } else { on_circle(c, r, ud) };
            let arr = on_circle(pv, r, ua);
            let gn = st.g + r * phi + dist(&dep, &arr);
            if gn + dist(&arr, &goal) > cap {
                continue;
            }
            let kk = skey(st.corner, st.s, v, sv);
            if let Some(&i) = sc.index.get(&kk) {
                let old = &sc.states[i as usize];
                if old.flags & (CLOSED | DEAD) != 0 || old.g <= gn {
                    continue;
                }
            }
            if !at_start && phi > 0.0 {
                out.arcs += 1;
                if !arc_clear(g, c, q, r, st.u, ud) {
                    continue;
                }
            }
            out.generated += 1;
            let ns = St {
                corner: v,
                s: sv,
                u: ua,
                u_dep: ud,
                pt: arr,
                from: dep,
                g: gn,
                parent: k as u32,
                flags: 0,
            };
            offer(sc, kk, ns);
        }
    }
    sc.cand = cand;
}

fn route(
    _g: &Grid<2>,
    cs: &Corners,
    r: f64,
    start: [f64; 2],
    goal: [f64; 2],
    states: &[St],
    goal_state: usize,
) -> Route {
    let mut wraps = Vec::new();
    let mut child = goal_state;
    let mut k = states[goal_state].parent as usize;
    while states[k].corner != START {
        let st = &states[k];
        wraps.push(Wrap {
            c: cs.pos[st.corner as usize],
            s: st.s,
            u_in: st.u,
            u_out: states[child].u_dep,
        });
        child = k;
        k = st.parent as usize;
    }
    wraps.reverse();
    Route {
        start,
        goal,
        r,
        wraps,
        length: states[goal_state].g,
        stats: Stats::default(),
    }
}
