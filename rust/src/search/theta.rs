//! Theta* (Nash et al. 2007) and Lazy Theta* (Nash, Koenig & Tovey 2010)
//! over the cell-centre graph, with the certified line of sight.
//!
//! Theta* tries, for every relaxation `s → s'`, the straight segment from
//! `parent(s)` to `s'`; Lazy Theta* assumes it and verifies the line of
//! sight only when `s'` is expanded, falling back to its best expanded
//! neighbour. Both use the Euclidean heuristic. A start point off its cell's
//! centre becomes a virtual root whose only child is that centre; the goal
//! point is joined to its cell's centre.

use super::astar::{endpoint_node, no_path};
use super::graph::CellGraph;
use super::heap::{key, node_of};
use super::{dist, validate, Budget, Plan, Query, Stats, Workspace};
use crate::error::Result;
use crate::grid::Grid;
use crate::los::line_of_sight;

/// Which Theta* variant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variant {
    /// Line of sight checked at every relaxation.
    Eager,
    /// Line of sight checked once, at expansion.
    Lazy,
}

/// Theta* or Lazy Theta* from start to goal.
pub fn theta_star<const D: usize>(
    g: &Grid<D>,
    q: &Query<D>,
    ws: &mut Workspace,
    variant: Variant,
) -> Result<Plan<D>> {
    validate(g, q)?;
    let budget = Budget::new(q.limits);
    let graph = CellGraph::new(g, q.delta);
    // One extra node id: the virtual root at the start point (when the start
    // is not its cell's centre), whose only child is that centre; any-angle
    // parents can then reach back to the start point itself.
    ws.reset(g.len() + 1);
    let s = endpoint_node(&graph, ws, "start", &q.start)?;
    let t = endpoint_node(&graph, ws, "goal", &q.goal)?;
    let centre = |k: usize| Grid::<D>::centre(g.cell_of_index(k));
    let root = if centre(s) == q.start { s } else { g.len() };
    let pos = |k: usize| if k == root { q.start } else { centre(k) };
    let goal_c = centre(t);
    let mut stats = Stats::default();
    let delta = q.delta;
    ws.set(root, 0.0, root);
    if root != s {
        ws.close(root);
        ws.set(s, dist(&q.start, &centre(s)), root);
    }
    let g0 = ws.g(s);
    let h0 = dist(&centre(s), &goal_c);
    ws.heap.push(key(g0 + h0, h0, s as u32));
    stats.generated = 1;
    while let Some(top) = ws.heap.pop() {
        let k = node_of(top) as usize;
        if ws.is_closed(k) {
            continue;
        }
        let c = g.cell_of_index(k);
        if variant == Variant::Lazy && ws.parent(k) != k {
            let p = ws.parent(k);
            stats.los_checks += 1;
            if !line_of_sight(g, &pos(p), &Grid::<D>::centre(c), delta) {
                // Fall back to the best expanded neighbour (one always exists:
                // the node that generated k through a valid move).
                let mut best = (f64::INFINITY, k);
                graph.for_each_move(ws, k, c, |ws, n, _, cost| {
                    if ws.is_closed(n) && ws.g(n) + cost < best.0 {
                        best = (ws.g(n) + cost, n);
                    }
                });
                ws.set(k, best.0, best.1);
            }
        }
        if k == t {
            stats.runtime_s = budget.elapsed();
            return Ok(Plan {
                path: trace(ws, q, root, t, pos),
                stats,
            });
        }
        budget.check(stats.expanded)?;
        ws.close(k);
        stats.expanded += 1;
        let gk = ws.g(k);
        let pk = ws.parent(k);
        let (gp, pp) = (ws.g(pk), pos(pk));
        graph.for_each_move(ws, k, c, |ws, n, cn, cost| {
            if ws.is_closed(n) {
                return;
            }
            let pn = Grid::<D>::centre(cn);
            let (cand, par) = match variant {
                Variant::Lazy => (gp + dist(&pp, &pn), pk),
                Variant::Eager => {
                    // Path 2 through parent(k) when it sees n, else path 1.
                    let via_parent = gp + dist(&pp, &pn);
                    if pk != k && via_parent < ws.g_of(n) && {
                        stats.los_checks += 1;
                        line_of_sight(g, &pp, &pn, delta)
                    } {
                        (via_parent, pk)
                    } else {
                        (gk + cost, k)
                    }
                }
            };
            if cand < ws.g_of(n) {
                ws.set(n, cand, par);
                let h = dist(&pn, &goal_c);
                ws.heap.push(key(cand + h, h, n as u32));
                stats.generated += 1;
            }
        });
    }
    Err(no_path(g, q, &stats))
}

/// `[start, parents…, goal]` from the parent chain ending at `t`.
fn trace<const D: usize>(
    ws: &Workspace,
    q: &Query<D>,
    root: usize,
    t: usize,
    pos: impl Fn(usize) -> [f64; D],
) -> Vec<[f64; D]> {
    let mut chain = vec![t];
    while *chain.last().unwrap() != root {
        chain.push(ws.parent(*chain.last().unwrap()));
    }
    let mut path: Vec<[f64; D]> = chain.iter().rev().map(|&k| pos(k)).collect();
    if path[0] != q.start {
        path.insert(0, q.start);
    }
    if *path.last().unwrap() != q.goal {
        path.push(q.goal);
    }
    path
}
