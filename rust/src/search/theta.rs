//! Theta* (Nash et al. 2007) and Lazy Theta* (Nash, Koenig & Tovey 2010)
//! over the cell-centre graph, with the certified line of sight.
//!
//! Theta* tries, for every relaxation `s → s'`, the straight segment from
//! `parent(s)` to `s'`; Lazy Theta* assumes it and verifies the line of
//! sight only when `s'` is expanded, falling back to its best expanded
//! neighbour. Both use the Euclidean heuristic. The start and goal points are
//! joined to their cell centres and, when the line of sight allows, the
//! centres are skipped.

use super::astar::{assemble, endpoint_node, no_path};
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
    ws.reset(g.len());
    let s = endpoint_node(&graph, ws, "start", &q.start)?;
    let t = endpoint_node(&graph, ws, "goal", &q.goal)?;
    let pos = |k: usize| Grid::<D>::centre(g.cell_of_index(k));
    let goal_c = pos(t);
    let mut stats = Stats::default();
    let delta = q.delta;
    ws.set(s, 0.0, s);
    let h0 = dist(&pos(s), &goal_c);
    ws.heap.push(key(h0, h0, s as u32));
    stats.generated = 1;
    while let Some(top) = ws.heap.pop() {
        let k = node_of(top) as usize;
        if ws.is_closed(k) {
            continue;
        }
        let c = g.cell_of_index(k);
        if variant == Variant::Lazy && k != s {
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
            let path = shortcut_ends(g, assemble(g, ws, q, s, t), delta, &mut stats);
            return Ok(Plan { path, stats });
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

/// Drops the start/goal cell centres when the start/goal see the next/previous waypoint.
fn shortcut_ends<const D: usize>(
    g: &Grid<D>,
    mut path: Vec<[f64; D]>,
    delta: f64,
    stats: &mut Stats,
) -> Vec<[f64; D]> {
    if path.len() >= 3 {
        stats.los_checks += 1;
        if line_of_sight(g, &path[0], &path[2], delta) {
            path.remove(1);
        }
    }
    let n = path.len();
    if n >= 3 {
        stats.los_checks += 1;
        if line_of_sight(g, &path[n - 3], &path[n - 1], delta) {
            path.remove(n - 2);
        }
    }
    path
}
