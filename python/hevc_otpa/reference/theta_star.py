"""Pure-Python Theta* and Lazy Theta* (any-angle search over the A* graph).

Same nodes and moves as :mod:`.astar`. The search tree is rooted at the
start point itself: when the start is not its cell's centre, a virtual root
node sits at the start point and the start cell's centre is its only child
(so a path may leave the start point in any direction with line of sight).

* Basic Theta* (Nash, Daniel, Koenig, Felner 2007): relaxing a valid move
  s → s', if ``line_of_sight(parent(s), s')`` the candidate is
  ``g(parent(s)) + |parent(s) - s'|`` with parent ``parent(s)``, otherwise
  ``g(s) + |s - s'|`` with parent s.
* Lazy Theta* (Nash, Koenig, Tovey 2010): relaxations assume line of sight;
  when a node is popped its parent link is verified and, if it fails, the
  node is re-attached to its best closed neighbour.

Euclidean heuristic to the goal cell's centre. Line of sight is the exact
Δ-safe test for Δ > 0 (with a Lipschitz pre-test on D at the two ends) and
the Δ = 0 no-crossing/no-pinch test otherwise, in 2D and 3D.
"""

from __future__ import annotations

import heapq
import math
import time

import numpy as np

from ..errors import NoPathError
from ..result import PlanResult
from . import geometry as geo
from .astar import Limits, SearchSpace, build_space, full_path, make_result


def _dist(a, b) -> float:
    """Euclidean distance summed axis by axis (the same rounding as the Rust core,
    so both break ties identically)."""
    return math.sqrt(sum((x - y) * (x - y) for x, y in zip(a, b, strict=True)))


def _f32(h: float) -> float:
    """``h`` rounded to float32: the open-list tie-break precision of the Rust core."""
    return float(np.float32(h))


class Tree:
    """Search-tree state of an any-angle search (cell units).

    Node ids are padded flat cell indices; id ``root`` may be the extra
    virtual node at the start point (index ``len(space.node_ok)``).

    Attributes
    ----------
    g : list[float]
        Path cost from the start point, cells.
    parent : list[int]
        Parent node id; the root is its own parent.
    closed : bytearray
    pos : dict[int, tuple]
        Cached node positions (centres; the virtual root is the start point).
    """

    def __init__(self, space: SearchSpace):
        self.space = space
        n = len(space.node_ok)
        self.g = [math.inf] * (n + 1)
        self.parent = [-1] * (n + 1)
        self.closed = bytearray(n + 1)
        self.pos: dict[int, tuple] = {}
        first = space.start_node
        start = tuple(float(x) for x in space.start)
        if start == space.centre(first):
            self.root = first
        else:
            self.root = n
            self.pos[n] = start
            self.g[n] = 0.0
            self.closed[n] = 1
        self.parent[self.root] = self.root
        self.parent[first] = self.root
        self.g[first] = _dist(self.position(self.root), self.position(first))
        self.clearance_root = (
            geo.point_clearance(space.cg, space.start) if space.delta > 0.0 else 0.0
        )

    def position(self, node: int) -> tuple:
        """Node position, cells."""
        p = self.pos.get(node)
        if p is None:
            p = self.pos[node] = self.space.centre(node)
        return p

    def line_of_sight(self, a: int, b: int) -> bool:
        """Is the segment between nodes ``a`` and ``b`` valid for this query's Δ."""
        space = self.space
        pa, pb = self.position(a), self.position(b)
        if space.delta > 0.0:
            da = self.clearance_root if a == self.root else space.node_clearance[a]
            db = self.clearance_root if b == self.root else space.node_clearance[b]
            if geo.lipschitz_bound(da, db, _dist(pa, pb)) >= space.delta + 1e-12:
                return True
        return space.segment_ok(pa, pb)

    def path(self, goal: int) -> list:
        """Node positions from the root to ``goal``."""
        chain = [goal]
        while self.parent[chain[-1]] != chain[-1]:
            chain.append(self.parent[chain[-1]])
        return [self.position(c) for c in reversed(chain)]


def _search(grid, start, goal, clearance, max_expansions, timeout, lazy: bool) -> PlanResult:
    """Theta* (``lazy=False``) or Lazy Theta* (``lazy=True``); see the module docs."""
    t0 = time.perf_counter()
    limits = Limits(max_expansions, timeout, t0)
    space = build_space(grid, start, goal, clearance)
    tree = Tree(space)
    g, parent, closed = tree.g, tree.parent, tree.closed
    target = space.goal_node
    goal_pos = space.centre(target)
    first = space.start_node
    h0 = _dist(tree.position(first), goal_pos)
    heap = [(g[first] + h0, _f32(h0), first)]
    expanded, generated = 0, 1
    while heap:
        _, _, node = heapq.heappop(heap)
        if closed[node]:
            continue
        if lazy and parent[node] != node and not tree.line_of_sight(parent[node], node):
            reattach(tree, node)
        if node == target:
            break
        closed[node] = 1
        limits.check(expanded)
        expanded += 1
        for nxt, cost in space.neighbours(node):
            if closed[nxt]:
                continue
            cand, via = relax(tree, node, nxt, cost, lazy)
            if cand < g[nxt]:
                g[nxt] = cand
                parent[nxt] = via
                h = _dist(tree.position(nxt), goal_pos)
                heapq.heappush(heap, (cand + h, _f32(h), nxt))
                generated += 1
    else:
        raise NoPathError(f"no path from start to goal (expanded {expanded} nodes)")
    cells_path = full_path(space, tree.path(target))
    runtime = time.perf_counter() - t0
    method = "lazy-theta*" if lazy else "theta*"
    return make_result(space, cells_path, method, float(clearance), expanded, generated, runtime)


def relax(tree: Tree, node: int, nxt: int, cost: float, lazy: bool) -> tuple[float, int]:
    """Candidate ``(g, parent)`` for ``nxt`` reached from ``node`` by a valid move.

    Path 2 (through ``parent(node)``) when it has line of sight (assumed for
    Lazy Theta*), else path 1 (through ``node``)."""
    up = tree.parent[node]
    if up != node:
        via = tree.g[up] + _dist(tree.position(up), tree.position(nxt))
        # Only a path 2 that would improve g(nxt) is worth a line-of-sight test.
        if lazy or (via < tree.g[nxt] and tree.line_of_sight(up, nxt)):
            return via, up
    return tree.g[node] + cost, node


def reattach(tree: Tree, node: int) -> None:
    """Lazy Theta*'s SetVertex repair: parent ``node`` to its best closed neighbour."""
    best, via = math.inf, -1
    for nbr, cost in tree.space.neighbours(node):
        if tree.closed[nbr] and tree.g[nbr] + cost < best:
            best, via = tree.g[nbr] + cost, nbr
    tree.g[node], tree.parent[node] = best, via


def theta_star(grid, start, goal, clearance=0.0, max_expansions=None, timeout=None) -> PlanResult:
    """Basic Theta* (Nash et al. 2007). Arguments and errors as :func:`.astar.astar`;
    ``method="theta*"``."""
    return _search(grid, start, goal, clearance, max_expansions, timeout, lazy=False)


def lazy_theta_star(
    grid, start, goal, clearance=0.0, max_expansions=None, timeout=None
) -> PlanResult:
    """Lazy Theta* (Nash, Koenig, Tovey 2010). Arguments and errors as
    :func:`.astar.astar`; ``method="lazy-theta*"``."""
    return _search(grid, start, goal, clearance, max_expansions, timeout, lazy=True)
