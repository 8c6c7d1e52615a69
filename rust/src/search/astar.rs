//! A* over cell centres (8-connected in 2D, 26 in 3D) with the octile
//! heuristic: the MovingAI baseline, whose Δ = 0 lengths equal the `.scen`
//! optimal lengths.

use super::graph::{octile, CellGraph};
use super::{dist, validate, Budget, Entry, Plan, Query, Stats, Workspace};
use crate::clearance::point_clearance;
use crate::error::{invalid, Error, Result};
use crate::grid::Grid;
use crate::los::{line_of_sight, point_valid_zero};

/// Checks that a start/goal point is safe and that it connects to the centre
/// of its cell; returns that cell's id.
pub(crate) fn endpoint_node<const D: usize>(
    graph: &CellGraph<'_, D>,
    ws: &mut Workspace,
    name: &str,
    u: &[f64; D],
) -> Result<usize> {
    let g = graph.grid;
    let delta = graph.delta;
    let world = g.to_world(u);
    if delta > 0.0 {
        let d = point_clearance(g, u, delta).0;
        if d < delta {
            return Err(invalid(format!(
                "{name} {world:?} is blocked: its clearance {:.6} m is below the margin {:.6} m",
                d * g.resolution(),
                delta * g.resolution()
            )));
        }
    } else if !point_valid_zero(g, u) {
        return Err(invalid(format!(
            "{name} {world:?} is blocked (inside or pinched between occupied cells)"
        )));
    }
    let c = g.cell_containing(u);
    let k = g.index(c);
    let centre = Grid::<D>::centre(c);
    if !graph.node_ok(ws, k) || (centre != *u && !line_of_sight(g, u, &centre, delta)) {
        return Err(Error::NoPath(format!(
            "{name} {world:?} does not connect to the centre of its cell with the margin; \
             cell-centre planners start and end at cell centres (use method=\"hevc\")"
        )));
    }
    Ok(k)
}

/// Assembles `[start, centres…, goal]` from the parent chain ending at `goal_node`.
pub(crate) fn assemble<const D: usize>(
    g: &Grid<D>,
    ws: &Workspace,
    q: &Query<D>,
    start_node: usize,
    goal_node: usize,
) -> Vec<[f64; D]> {
    let mut nodes = vec![goal_node];
    let mut k = goal_node;
    while k != start_node {
        k = ws.parent[k] as usize;
        nodes.push(k);
    }
    nodes.reverse();
    let mut path = Vec::with_capacity(nodes.len() + 2);
    path.push(q.start);
    for &k in &nodes {
        let c = Grid::<D>::centre(g.cell_of_index(k));
        if *path.last().unwrap() != c {
            path.push(c);
        }
    }
    if *path.last().unwrap() != q.goal {
        path.push(q.goal);
    }
    path
}

/// A* from the start cell's centre to the goal cell's centre.
pub fn astar<const D: usize>(g: &Grid<D>, q: &Query<D>, ws: &mut Workspace) -> Result<Plan<D>> {
    validate(g, q)?;
    let budget = Budget::new(q.limits);
    let graph = CellGraph::new(g, q.delta);
    ws.reset(g.len());
    let s = endpoint_node(&graph, ws, "start", &q.start)?;
    let t = endpoint_node(&graph, ws, "goal", &q.goal)?;
    let goal_c = Grid::<D>::centre(g.cell_of_index(t));
    let h = |k: usize| octile(&Grid::<D>::centre(g.cell_of_index(k)), &goal_c);
    let mut stats = Stats::default();
    ws.set(s, 0.0, s as u32);
    ws.heap.push(Entry {
        f: h(s),
        g: 0.0,
        node: s as u32,
    });
    stats.generated = 1;
    while let Some(Entry { g: gk, node, .. }) = ws.heap.pop() {
        let k = node as usize;
        if ws.is_closed(k) || gk > ws.g[k] {
            continue;
        }
        if k == t {
            stats.runtime_s = budget.elapsed();
            return Ok(Plan {
                path: assemble(g, ws, q, s, t),
                stats,
            });
        }
        budget.check(stats.expanded)?;
        ws.close(k);
        stats.expanded += 1;
        graph.for_each_move(ws, k, |ws, n, cost| {
            if ws.is_closed(n) {
                return;
            }
            let gn = gk + cost;
            if gn < ws.g_of(n) {
                ws.set(n, gn, k as u32);
                ws.heap.push(Entry {
                    f: gn + h(n),
                    g: gn,
                    node: n as u32,
                });
                stats.generated += 1;
            }
        });
    }
    Err(Error::NoPath(format!(
        "goal {:?} is not reachable from start {:?} with clearance {} m ({} nodes expanded)",
        g.to_world(&q.goal),
        g.to_world(&q.start),
        q.delta * g.resolution(),
        stats.expanded
    )))
}

/// Length of a polyline, cell units.
pub fn polyline_length<const D: usize>(path: &[[f64; D]]) -> f64 {
    path.windows(2).map(|w| dist(&w[0], &w[1])).sum()
}
