//! A* over cell centres (8-connected in 2D, 26 in 3D) with the octile
//! heuristic: the MovingAI baseline, whose Δ = 0 lengths equal the `.scen`
//! optimal lengths.

use super::graph::{octile, CellGraph};
use super::{check_endpoint, validate, Budget, Plan, Query, Stats, Workspace};
use crate::error::{Error, Result};
use crate::grid::Grid;
use crate::los::line_of_sight;

/// Checks that a start/goal point is safe and that it connects to the centre
/// of a cell it lies in; returns that cell's id. A point on a cell face (or
/// edge, corner) lies in every cell whose closure holds it: the containing
/// cell is tried first, then its neighbours across those planes (so a valid
/// start on an obstacle's face is used, as the any-angle planners do).
pub(crate) fn endpoint_node<const D: usize>(
    graph: &CellGraph<'_, D>,
    ws: &mut Workspace,
    name: &str,
    u: &[f64; D],
) -> Result<usize> {
    let g = graph.grid;
    let delta = graph.delta;
    check_endpoint(g, name, u, delta)?;
    let world = g.to_world(u);
    let base = g.cell_containing(u);
    let on_plane: Vec<usize> = (0..D)
        .filter(|&a| base[a] >= 1 && u[a] == base[a] as f64)
        .collect();
    for mask in 0..1usize << on_plane.len() {
        let mut c = base;
        for (bit, &a) in on_plane.iter().enumerate() {
            if mask >> bit & 1 == 1 {
                c[a] -= 1;
            }
        }
        let k = g.index(c);
        let centre = Grid::<D>::centre(c);
        if graph.node_ok(ws, k) && (centre == *u || line_of_sight(g, u, &centre, delta)) {
            return Ok(k);
        }
    }
    Err(Error::NoPath(format!(
        "{name} {world:?} does not connect to the centre of a cell it lies in with the \
         margin; cell-centre planners start and end at cell centres (use method=\"hevc\")"
    )))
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
        k = ws.parent(k);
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

/// The error for an exhausted search.
pub(crate) fn no_path<const D: usize>(g: &Grid<D>, q: &Query<D>, stats: &Stats) -> Error {
    Error::NoPath(format!(
        "goal {:?} is not reachable from start {:?} with clearance {} m ({} nodes expanded)",
        g.to_world(&q.goal),
        g.to_world(&q.start),
        q.delta * g.resolution(),
        stats.expanded
    ))
}

/// Where relaxed successors go: the equal-f fast lane or the radix heap.
struct Open<'a, const D: usize> {
    lane: &'a mut Vec<(u32, f64)>,
    flimit: f64,
    goal: [f64; D],
    generated: &'a mut u64,
}

impl<const D: usize> Open<'_, D> {
    #[inline(always)]
    fn relax(
        &mut self,
        ws: &mut Workspace,
        k: usize,
        gk: f64,
        n: usize,
        cn: [usize; D],
        cost: f64,
    ) {
        let gn = gk + cost;
        if gn < ws.g_of(n) && !ws.is_closed(n) {
            ws.set(n, gn, k);
            let f = gn + octile(&Grid::<D>::centre(cn), &self.goal);
            if f <= self.flimit {
                self.lane.push((n as u32, f));
            } else {
                ws.radix.push(f, n as u32);
            }
            *self.generated += 1;
        }
    }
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
    let mut stats = Stats::default();
    ws.set(s, 0.0, s);
    let h0 = octile(&Grid::<D>::centre(g.cell_of_index(s)), &goal_c);
    stats.generated = 1;
    ws.radix.push(h0, s as u32);
    // Fast lane: a successor whose f equals the f being expanded (within
    // EPS) is a minimum of the open list already (f is monotone under a
    // consistent heuristic), so it is expanded next without touching the
    // heap. Choosing among minimal-f nodes is free in A*. The open list is a
    // monotone radix heap over f quantised to 2^-30 cells; together the two
    // keep the cost within 1e-8 cells of the optimum.
    const EPS: f64 = 1e-12;
    let mut lane: Vec<(u32, f64)> = Vec::new();
    loop {
        let (k, fk) = match lane.pop() {
            Some((k, f)) => (k as usize, f),
            None => match ws.radix.pop() {
                Some((f, n)) => (n as usize, f),
                None => break,
            },
        };
        if ws.is_closed(k) {
            continue; // a stale duplicate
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
        let gk = ws.g(k);
        let c = g.cell_of_index(k);
        let flimit = fk + EPS * (1.0 + fk);
        let mut open = Open {
            lane: &mut lane,
            flimit,
            goal: goal_c,
            generated: &mut stats.generated,
        };
        if let Some(mut mask) = graph.zero_mask(k) {
            // Δ = 0 hot path, written out so the relaxation inlines.
            while mask != 0 {
                let m = &graph.moves[mask.trailing_zeros() as usize];
                mask &= mask - 1;
                let mut cn = c;
                for a in 0..D {
                    cn[a] = (cn[a] as i64 + m.off[a]) as usize;
                }
                open.relax(ws, k, gk, (k as isize + m.lin) as usize, cn, m.cost);
            }
        } else {
            graph.for_each_move(ws, k, c, |ws, n, cn, cost| {
                open.relax(ws, k, gk, n, cn, cost)
            });
        }
    }
    Err(no_path(g, q, &stats))
}
