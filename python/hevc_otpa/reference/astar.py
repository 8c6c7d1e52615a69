"""Pure-Python A* over cell centres: the baseline for the Rust planners.

The graph (shared with :mod:`.theta_star`):

* nodes are cells; a cell is a node iff it is free (Δ = 0) or its centre has
  D ≥ Δ (Δ > 0);
* moves join neighbouring centres (8-connected in 2D, 26 in 3D) and cost
  their Euclidean length (1, √2, √3 cells);
* with Δ = 0 a move is allowed iff every cell of its bounding box is free
  (the MovingAI no-corner-cutting rule); with Δ > 0 iff the centre-to-centre
  segment is Δ-safe, exactly.

The start and goal are world points; the path is ``[start, centre of the
start cell (if different), ..., centre of the goal cell, goal (if
different)]`` and the first and last little segments must be valid too.
Internally everything is in cell units; results are in world metres.
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from itertools import product

import numpy as np

from .. import metrics
from ..errors import InvalidInputError, NoPathError, SearchLimitError
from ..result import PlanResult
from . import geometry as geo

SQRT2 = math.sqrt(2.0)
SQRT3 = math.sqrt(3.0)


@dataclass(frozen=True)
class Move:
    """A move to a neighbouring cell.

    Attributes
    ----------
    step : tuple[int, ...]
        Cell offset, each component in {-1, 0, 1}.
    offset : int
        The same offset as an index step in the padded flat grid.
    cost : float
        Euclidean length, cells.
    box : tuple[int, ...]
        Flat index steps of the other cells in the move's bounding box
        (checked for Δ = 0).
    """

    step: tuple
    offset: int
    cost: float
    box: tuple


def make_moves(cg: geo.CellGrid) -> list[Move]:
    """The 3^d - 1 neighbour moves of a grid, straight moves first."""
    moves = []
    for step in product((-1, 0, 1), repeat=cg.ndim):
        if not any(step):
            continue
        corners = product(*[(0, s) if s else (0,) for s in step])
        box = tuple(
            sum(c * s for c, s in zip(corner, cg.strides, strict=True))
            for corner in corners
            if any(corner) and corner != step
        )
        offset = sum(s * st for s, st in zip(step, cg.strides, strict=True))
        moves.append(Move(step, offset, math.sqrt(sum(s * s for s in step)), box))
    moves.sort(key=lambda m: m.cost)
    return moves


@dataclass
class SearchSpace:
    """The search graph of one query, in cell units.

    Attributes
    ----------
    cg : CellGrid
    delta : float
        Clearance Δ in cells.
    start, goal : (d,) float ndarray
        Query points, cells.
    start_node, goal_node : int
        Padded flat indices of the start and goal cells.
    node_ok : list[bool]
        Per padded flat index: is the cell a node.
    node_clearance : list[float] | None
        Δ > 0 only: ``min(D(centre), Δ + 1)`` per padded flat index (a lower
        bound of D at the centre, exact below Δ + 1), for the Lipschitz
        pre-test of moves.
    moves : list[Move]
    move_table : list[tuple[int, float, tuple]]
        ``(offset, cost, box)`` of each move, for the inner loop.
    los_checks : int
        Segment tests performed so far (Δ > 0 moves and any-angle checks).
    """

    cg: geo.CellGrid
    delta: float
    start: np.ndarray
    goal: np.ndarray
    start_node: int = 0
    goal_node: int = 0
    node_ok: list = field(default_factory=list, repr=False)
    node_clearance: list | None = field(default=None, repr=False)
    moves: list = field(default_factory=list, repr=False)
    move_table: list = field(default_factory=list, repr=False)
    los_checks: int = 0

    # -- coordinates ------------------------------------------------------

    def cell_of(self, node: int) -> tuple:
        """Cell index (unpadded) of a padded flat index."""
        cell = []
        for stride in self.cg.strides:
            c, node = divmod(node, stride)
            cell.append(c - 1)
        return tuple(cell)

    def centre(self, node: int) -> tuple:
        """Centre of a node, cells."""
        return tuple(c + 0.5 for c in self.cell_of(node))

    # -- validity ---------------------------------------------------------

    def segment_ok(self, p: Sequence[float], q: Sequence[float]) -> bool:
        """Line of sight p → q (cells) for this query's Δ, exact."""
        self.los_checks += 1
        if self.delta > 0.0:
            return geo.segment_is_safe(self.cg, p, q, self.delta)
        return geo.zero_los(self.cg, p, q)

    @cached_property
    def move_checker(self):
        """A function ``(node, target, cost, box) -> bool``: is the move allowed.

        The caller has already checked that ``target`` is a node. Δ = 0: every
        other cell of the move's bounding box (``box``, flat index steps) is
        free. Δ > 0: the centre-to-centre segment is Δ-safe — accepted at once
        when the Lipschitz bound from D at the two centres proves it, else
        tested exactly.
        """
        free = self.cg.free_flat
        if self.delta == 0.0:

            def box_rule(node: int, target: int, cost: float, box: tuple) -> bool:
                for b in box:
                    if not free[node + b]:
                        return False
                return True

            return box_rule
        clearance, delta = self.node_clearance, self.delta

        def safe_move(node: int, target: int, cost: float, box: tuple) -> bool:
            if geo.lipschitz_bound(clearance[node], clearance[target], cost) >= delta + 1e-12:
                return True
            return self.segment_ok(self.centre(node), self.centre(target))

        return safe_move

    def neighbours(self, node: int) -> list[tuple[int, float]]:
        """``(target, cost in cells)`` for every allowed move out of ``node``."""
        node_ok, move_ok = self.node_ok, self.move_checker
        return [
            (node + offset, cost)
            for offset, cost, box in self.move_table
            if node_ok[node + offset] and move_ok(node, node + offset, cost, box)
        ]

    def octile_heuristic(self):
        """A function node → octile distance (cells) to the goal cell's centre
        (the exact 8/26-connected distance on an empty grid)."""
        if self.cg.ndim == 3:
            goal = self.cell_of(self.goal_node)
            return lambda node: octile(self.cell_of(node), goal)
        width = self.cg.strides[0]
        gi, gj = divmod(self.goal_node, width)
        diag = 2.0 - SQRT2

        def octile_2d(node: int) -> float:
            i, j = divmod(node, width)
            dx, dy = abs(i - gi), abs(j - gj)
            return dx + dy - diag * (dx if dx < dy else dy)

        return octile_2d


# ---------------------------------------------------------------------------
# input validation
# ---------------------------------------------------------------------------


def check_clearance(clearance: float) -> float:
    """Validate Δ (metres): finite and ≥ 0."""
    try:
        value = float(clearance)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"clearance must be a number, got {clearance!r}") from exc
    if not math.isfinite(value) or value < 0.0:
        raise InvalidInputError(f"clearance must be finite and >= 0, got {clearance!r}")
    return value


def check_point(cg: geo.CellGrid, point, name: str) -> np.ndarray:
    """Validate a world point and return it in cell units."""
    try:
        arr = np.asarray(point, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name} must be {cg.ndim} numbers, got {point!r}") from exc
    if arr.shape != (cg.ndim,):
        raise InvalidInputError(
            f"{name} must have length {cg.ndim} (the grid is {cg.ndim}D), got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{name} contains NaN or infinity: {arr.tolist()}")
    u = cg.to_cells(arr)
    if not geo.inside(cg, u):
        lo = cg.origin
        hi = cg.origin + cg.resolution * np.asarray(cg.shape)
        raise InvalidInputError(
            f"{name} {arr.tolist()} is outside the grid [{lo.tolist()}, {hi.tolist()}]"
        )
    return u


def check_limits(max_expansions, timeout) -> tuple[float, float]:
    """Validate the search limits; ``inf`` where unlimited."""
    if max_expansions is None:
        max_exp = math.inf
    elif isinstance(max_expansions, (int, np.integer)) and max_expansions >= 0:
        max_exp = int(max_expansions)
    else:
        raise InvalidInputError(f"max_expansions must be an int >= 0, got {max_expansions!r}")
    if timeout is None:
        limit = math.inf
    else:
        try:
            limit = float(timeout)
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(f"timeout must be seconds, got {timeout!r}") from exc
        if math.isnan(limit) or limit <= 0.0:
            raise InvalidInputError(f"timeout must be > 0 seconds, got {timeout!r}")
    return max_exp, limit


def pick_cell(cg: geo.CellGrid, u: np.ndarray, is_node) -> tuple | None:
    """The cell holding point ``u``: the first node among the cells whose closed
    boxes contain it (floor cell first), or None."""
    floor_cell = tuple(min(math.floor(x), n - 1) for x, n in zip(u, cg.shape, strict=True))
    candidates = [floor_cell] + [c for c in geo.around_cells(u) if c != floor_cell]
    for cell in candidates:
        if all(0 <= c < n for c, n in zip(cell, cg.shape, strict=True)) and is_node(cell):
            return cell
    return None


def build_space(grid, start, goal, clearance: float) -> SearchSpace:
    """Validate a query and build its search graph.

    Raises
    ------
    InvalidInputError
        Bad grid, start, goal or clearance; start or goal blocked.
    NoPathError
        Start or goal cannot be joined to the centre of its cell.
    """
    cg = geo.cell_grid(grid)
    delta_m = check_clearance(clearance)
    delta = delta_m / cg.resolution
    u_start = check_point(cg, start, "start")
    u_goal = check_point(cg, goal, "goal")
    space = SearchSpace(cg, delta, u_start, u_goal)
    space.moves = make_moves(cg)
    space.move_table = [(m.offset, m.cost, m.box) for m in space.moves]
    if delta == 0.0:
        space.node_ok = cg.free_flat
    else:
        capped = geo.capped_centre_clearance(cg, delta + 1.0)
        padded = np.pad(capped, 1, constant_values=0.0)
        space.node_clearance = padded.ravel().tolist()
        space.node_ok = (padded >= delta).ravel().tolist()
    ends = {}
    for name, u in (("start", u_start), ("goal", u_goal)):
        check_not_blocked(cg, u, delta, delta_m, name)
        cell = pick_cell(cg, u, lambda c: space.node_ok[cg.flat(c)])
        if cell is None:
            raise NoPathError(f"{name}: no cell containing it has a centre with D >= clearance")
        centre = tuple(c + 0.5 for c in cell)
        if tuple(u) != centre and not space.segment_ok(u, centre):
            raise NoPathError(f"{name}: the segment to the centre of its cell is not safe")
        ends[name] = cg.flat(cell)
    space.start_node, space.goal_node = ends["start"], ends["goal"]
    return space


def check_not_blocked(cg: geo.CellGrid, u: np.ndarray, delta: float, delta_m: float, name: str):
    """Raise if the point ``u`` (cells) is blocked: D < Δ, or for Δ = 0 not a
    valid free location (inside an occupied cell or at a pinch)."""
    if delta > 0.0:
        d = geo.point_clearance(cg, u)
        if d < delta:
            world = cg.to_world(u).tolist()
            raise InvalidInputError(
                f"{name} {world} is blocked: its clearance {d * cg.resolution:.6g} m "
                f"is below clearance={delta_m:.6g} m"
            )
    elif not geo.zero_point_ok(cg, u):
        world = cg.to_world(u).tolist()
        raise InvalidInputError(
            f"{name} {world} is blocked: it lies in an occupied cell (or at a pinch "
            "vertex between two diagonal occupied cells)"
        )


# ---------------------------------------------------------------------------
# results
# ---------------------------------------------------------------------------


def full_path(space: SearchSpace, centres: list) -> np.ndarray:
    """Cell-unit path ``[start, centres..., goal]`` (ends dropped when equal
    to the first/last centre), as a (K, d) ndarray."""
    points = [tuple(p) for p in centres]
    start, goal = tuple(space.start), tuple(space.goal)
    if start != points[0]:
        points.insert(0, start)
    if goal != points[-1]:
        points.append(goal)
    return np.asarray(points, dtype=float)


def make_result(
    space: SearchSpace,
    cells_path: np.ndarray,
    method: str,
    clearance: float,
    expanded: int,
    generated: int,
    runtime: float,
) -> PlanResult:
    """Package a cell-unit path as a :class:`PlanResult` in world units.

    ``min_clearance`` is the exact minimum of D over the whole path (metres).
    """
    cg = space.cg
    world = cg.to_world(cells_path)
    length = float(np.sum(np.linalg.norm(np.diff(cells_path, axis=0), axis=1))) * cg.resolution
    return PlanResult(
        path=world,
        length=length,
        nodes_expanded=expanded,
        runtime_s=runtime,
        min_clearance=geo.path_clearance(cg, cells_path) * cg.resolution,
        method=method,
        clearance=clearance,
        nodes_generated=generated,
        los_checks=space.los_checks,
        turn_total=metrics.turn_total(world),
        curvature_var=metrics.curvature_var(world),
    )


class Limits:
    """Expansion and wall-clock limits of one search."""

    def __init__(self, max_expansions, timeout, t0: float):
        self.max_expansions, self.timeout = check_limits(max_expansions, timeout)
        self.t0 = t0

    def check(self, expanded: int) -> None:
        """Raise :class:`SearchLimitError` when a limit is hit (before expanding)."""
        if expanded >= self.max_expansions:
            raise SearchLimitError(f"max_expansions={self.max_expansions} reached")
        if expanded % 256 == 0 and time.perf_counter() - self.t0 > self.timeout:
            raise SearchLimitError(
                f"timeout={self.timeout:g} s reached after {expanded} expansions"
            )


# ---------------------------------------------------------------------------
# A*
# ---------------------------------------------------------------------------


def octile(a: Sequence[float], b: Sequence[float]) -> float:
    """Octile distance (2D) / its 3D analogue between two points, cells."""
    d = sorted((abs(x - y) for x, y in zip(a, b, strict=True)), reverse=True)
    if len(d) == 2:
        return d[0] + (SQRT2 - 1.0) * d[1]
    return d[0] + (SQRT2 - 1.0) * d[1] + (SQRT3 - SQRT2) * d[2]


def astar(grid, start, goal, clearance=0.0, max_expansions=None, timeout=None) -> PlanResult:
    """Shortest 8/26-connected path between cell centres (see the module docs).

    Parameters
    ----------
    grid
        Object with ``occupied`` ((n_x, n_y[, n_z]) bool), ``resolution`` (m)
        and ``origin`` ((d,) m).
    start, goal : (d,) array-like
        World points, metres.
    clearance : float
        Δ in metres (≥ 0).
    max_expansions : int, optional
        Stop with :class:`SearchLimitError` after this many expansions.
    timeout : float, optional
        Stop with :class:`SearchLimitError` after this many seconds.

    Returns
    -------
    PlanResult
        ``method="astar"``; ``runtime_s`` covers validation, graph set-up, search
        and path reconstruction (not the exact min-clearance certificate).
        ``nodes_expanded`` counts popped nodes that were expanded (not the goal).

    Raises
    ------
    InvalidInputError (ValueError), NoPathError, SearchLimitError
    """
    t0 = time.perf_counter()
    limits = Limits(max_expansions, timeout, t0)
    space = build_space(grid, start, goal, clearance)
    heuristic = space.octile_heuristic()
    move_ok, table, node_ok = space.move_checker, space.move_table, space.node_ok
    n = len(node_ok)
    g = [math.inf] * n
    parent = [-1] * n
    closed = bytearray(n)
    source, target = space.start_node, space.goal_node
    g[source] = 0.0
    heap = [(heuristic(source), heuristic(source), source)]
    expanded, generated = 0, 1
    push, pop = heapq.heappush, heapq.heappop
    while heap:
        _, _, node = pop(heap)
        if closed[node]:
            continue
        if node == target:
            break
        closed[node] = 1
        limits.check(expanded)
        expanded += 1
        g_node = g[node]
        for offset, cost, box in table:
            nxt = node + offset
            cand = g_node + cost
            if not node_ok[nxt] or closed[nxt] or cand >= g[nxt]:
                continue
            if not move_ok(node, nxt, cost, box):
                continue
            g[nxt] = cand
            parent[nxt] = node
            h = heuristic(nxt)
            push(heap, (cand + h, h, nxt))
            generated += 1
    else:
        raise NoPathError(f"no path from start to goal (expanded {expanded} nodes)")
    chain = [target]
    while chain[-1] != source:
        chain.append(parent[chain[-1]])
    cells_path = full_path(space, [space.centre(c) for c in reversed(chain)])
    runtime = time.perf_counter() - t0
    return make_result(space, cells_path, "astar", float(clearance), expanded, generated, runtime)
