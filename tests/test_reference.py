"""Tests of the pure-Python reference planners (hevc_otpa.reference)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

import brute
import hevc_otpa as ho
from hevc_otpa import reference
from hevc_otpa.errors import InvalidInputError, NoPathError, SearchLimitError
from hevc_otpa.reference import geometry as geo
from hevc_otpa.result import PlanResult

REPO = Path(__file__).resolve().parents[1]
STREET = REPO / "data" / "movingai-street"

PLANNERS = {
    "astar": reference.astar,
    "theta*": reference.theta_star,
    "lazy-theta*": reference.lazy_theta_star,
}


@dataclass
class StandInGrid:
    """Any object with these attributes will do for the reference planners."""

    occupied: np.ndarray
    resolution: float = 1.0
    origin: tuple = (0.0, 0.0)

    @property
    def shape(self):
        return self.occupied.shape

    @property
    def ndim(self):
        return self.occupied.ndim


def make_grid(occupied, resolution=1.0, origin=None):
    occupied = np.asarray(occupied, dtype=bool)
    origin = tuple(float(x) for x in (origin if origin is not None else [0.0] * occupied.ndim))
    return ho.OccupancyGrid(occupied, resolution=resolution, origin=origin)


def parse_movingai(path):
    """Occupancy ``[x, y]`` of a MovingAI map, parsed here independently."""
    lines = Path(path).read_text().splitlines()
    height = int(lines[1].split()[1])
    rows = lines[4 : 4 + height]
    return np.array([[ch not in ".GS" for ch in row] for row in rows]).T


def load_scen(path):
    """Queries ``(bucket, (sx, sy), (gx, gy), optimal length)`` of a .scen file."""
    out = []
    for line in Path(path).read_text().splitlines()[1:]:
        f = line.split("\t")
        if len(f) >= 9:
            out.append((int(f[0]), (int(f[4]), int(f[5])), (int(f[6]), int(f[7])), float(f[8])))
    return out


def street_sample(maps=("Berlin_0_256", "Paris_1_256", "NewYork_2_256"), per_map=10):
    """``per_map`` queries per map spread over the length range, longest included."""
    cases = []
    for name in maps:
        queries = sorted(load_scen(STREET / "256" / f"{name}.map.scen"), key=lambda q: q[3])
        picks = np.linspace(0, len(queries) - 1, per_map).round().astype(int)
        cases += [(name, queries[k]) for k in picks]
    return cases


_GRIDS: dict = {}


def street_grid(name):
    if name not in _GRIDS:
        _GRIDS[name] = ho.OccupancyGrid.from_movingai(str(STREET / "256" / f"{name}.map"))
    return _GRIDS[name]


def centre(cell):
    return (cell[0] + 0.5, cell[1] + 0.5)


def check_result(res, start, goal, method, clearance):
    assert isinstance(res, PlanResult)
    assert res.method == method and res.clearance == clearance
    assert res.path.dtype == np.float64 and res.path.ndim == 2
    np.testing.assert_array_equal(res.path[0], np.asarray(start, dtype=float))
    np.testing.assert_array_equal(res.path[-1], np.asarray(goal, dtype=float))
    seg = np.linalg.norm(np.diff(res.path, axis=0), axis=1)
    assert res.length == pytest.approx(seg.sum(), abs=1e-9)
    assert res.nodes_expanded >= 0 and res.nodes_generated >= 1 and res.runtime_s >= 0


# ---------------------------------------------------------------------------
# Δ = 0 on MovingAI street maps
# ---------------------------------------------------------------------------

SAMPLE = street_sample()


@pytest.mark.parametrize(("name", "query"), SAMPLE, ids=[f"{n}-{q[0]}" for n, q in SAMPLE])
def test_astar_matches_scen_optimum(name, query):
    grid = street_grid(name)
    _, s, g, optimal = query
    res = reference.astar(grid, centre(s), centre(g))
    check_result(res, centre(s), centre(g), "astar", 0.0)
    assert res.length == pytest.approx(optimal, abs=1e-6)


@pytest.mark.parametrize(("name", "query"), SAMPLE, ids=[f"{n}-{q[0]}" for n, q in SAMPLE])
@pytest.mark.parametrize("method", ["theta*", "lazy-theta*"])
def test_theta_star_not_longer_and_valid(name, query, method):
    grid = street_grid(name)
    _, s, g, optimal = query
    res = PLANNERS[method](grid, centre(s), centre(g))
    check_result(res, centre(s), centre(g), method, 0.0)
    assert res.length <= optimal + 1e-6
    assert brute.is_zero_valid(grid.occupied, res.path)
    assert res.min_clearance == pytest.approx(brute.path_min_clearance(grid.occupied, res.path))


def test_astar_street_path_is_valid_and_certified():
    grid = street_grid("Berlin_0_256")
    _, s, g, _ = sorted(load_scen(STREET / "256" / "Berlin_0_256.map.scen"), key=lambda q: q[3])[
        400
    ]
    res = reference.astar(grid, centre(s), centre(g))
    assert brute.is_zero_valid(grid.occupied, res.path)
    assert res.min_clearance == pytest.approx(brute.path_min_clearance(grid.occupied, res.path))


# ---------------------------------------------------------------------------
# Δ > 0 on small random grids
# ---------------------------------------------------------------------------


def random_grid(seed, shape, density):
    rng = np.random.default_rng(seed)
    occ = rng.random(shape) < density
    res = 0.25
    origin = tuple(-1.0 + 0.5 * a for a in range(len(shape)))
    return make_grid(occ, resolution=res, origin=origin), rng


def random_free_point(grid, rng, clearance, tries=500):
    """A random world point (a cell centre half the time) that is joined to its
    cell's centre by a segment with D ≥ clearance (brute)."""
    occ, res, origin = np.asarray(grid.occupied), grid.resolution, np.asarray(grid.origin)
    n = np.asarray(occ.shape)
    for _ in range(tries):
        u = rng.random(len(n)) * n
        if rng.random() < 0.5:
            u = np.floor(u) + 0.5
        x, c = origin + res * u, origin + res * (np.floor(u) + 0.5)
        if brute.segment_distance(occ, x, c, res, origin) >= clearance:
            return x
    pytest.skip("no free point found")


class BruteGraph:
    """Independent A* optimum: Dijkstra over the same graph (nodes: centres with
    D ≥ Δ; moves: neighbours whose centre-to-centre segment has D ≥ Δ), with
    every distance from brute.py."""

    def __init__(self, grid, clearance):
        occ = np.asarray(grid.occupied)
        self.res, self.origin = grid.resolution, np.asarray(grid.origin)
        self.shape = np.asarray(occ.shape)
        cells = np.argwhere(np.ones(occ.shape, dtype=bool))
        self.centres = self.origin + self.res * (cells + 0.5)
        d_centre = brute.point_distance(occ, self.centres, self.res, self.origin)
        self.index = {tuple(c): k for k, c in enumerate(cells)}
        rows, cols, costs = [], [], []
        steps = [np.asarray(s) - 1 for s in np.ndindex(*(3,) * occ.ndim) if any(x != 1 for x in s)]
        for k, c in enumerate(cells):
            if d_centre[k] < clearance:
                continue
            for step in steps:
                other = self.index.get(tuple(c + step))
                if other is None or other < k or d_centre[other] < clearance:
                    continue  # each undirected move once
                a, b = self.centres[k], self.centres[other]
                if brute.segment_distance(occ, a, b, self.res, self.origin) >= clearance:
                    rows += [k, other]
                    cols += [other, k]
                    costs += [self.res * np.linalg.norm(step)] * 2
        n = len(cells)
        self.graph = coo_matrix((costs, (rows, cols)), shape=(n, n)).tocsr()

    def cell_of(self, x):
        u = (np.asarray(x) - self.origin) / self.res
        return self.index[tuple(np.minimum(np.floor(u).astype(int), self.shape - 1))]

    def length(self, start, goal):
        """Length of the optimal [start, centres..., goal] path (inf if none)."""
        a, b = self.cell_of(start), self.cell_of(goal)
        dist = dijkstra(self.graph, indices=a)[b]
        ends = np.linalg.norm(start - self.centres[a]) + np.linalg.norm(goal - self.centres[b])
        return dist + ends


@pytest.mark.parametrize("delta_cells", [0.5, 1.0, 2.0])
@pytest.mark.parametrize("seed", range(4))
def test_delta_positive_paths_are_safe_2d(delta_cells, seed):
    density = {0.5: 0.12, 1.0: 0.05, 2.0: 0.025}[delta_cells]
    grid, rng = random_grid(seed, shape=(18, 18), density=density)
    delta = delta_cells * grid.resolution
    occ, res, origin = grid.occupied, grid.resolution, grid.origin
    optimum = BruteGraph(grid, delta)
    solved = 0
    for _ in range(3):
        start = random_free_point(grid, rng, delta)
        goal = random_free_point(grid, rng, delta)
        try:
            a = reference.astar(grid, start, goal, clearance=delta)
        except NoPathError:
            assert not np.isfinite(optimum.length(start, goal))
            continue
        solved += 1
        check_result(a, start, goal, "astar", delta)
        assert a.length == pytest.approx(optimum.length(start, goal), abs=1e-9)
        results = [a]
        for method in ("theta*", "lazy-theta*"):
            t = PLANNERS[method](grid, start, goal, clearance=delta)
            check_result(t, start, goal, method, delta)
            assert t.length <= a.length + 1e-9
            results.append(t)
        for r in results:
            assert brute.is_delta_safe(occ, r.path, delta, 1e-9, res, origin)
            want = brute.path_min_clearance(occ, r.path, res, origin)
            assert r.min_clearance == pytest.approx(want, abs=1e-9)
            assert r.min_clearance >= delta
    assert solved


@pytest.mark.parametrize("delta_cells", [0.0, 0.5, 1.0])
def test_paths_3d(delta_cells):
    grid, rng = random_grid(7, shape=(7, 6, 5), density=0.12)
    delta = delta_cells * grid.resolution
    occ, res, origin = grid.occupied, grid.resolution, grid.origin
    optimum = BruteGraph(grid, delta) if delta > 0 else None
    solved = 0
    for _ in range(3):
        start = random_free_point(grid, rng, max(delta, 1e-6))
        goal = random_free_point(grid, rng, max(delta, 1e-6))
        results = []
        for method, plan in PLANNERS.items():
            try:
                r = plan(grid, start, goal, clearance=delta)
            except NoPathError:
                continue
            check_result(r, start, goal, method, delta)
            results.append(r)
        if not results:
            continue
        solved += 1
        assert len(results) == 3
        astar_len = results[0].length
        if delta > 0:
            assert astar_len == pytest.approx(optimum.length(start, goal), abs=1e-9)
        for r in results:
            assert r.length <= astar_len + 1e-9
            assert brute.is_delta_safe(occ, r.path, delta, 1e-9, res, origin)
            want = brute.path_min_clearance(occ, r.path, res, origin)
            assert r.min_clearance == pytest.approx(want, abs=1e-9)
            assert_not_through_cells(grid, r.path)
    assert solved


def assert_not_through_cells(grid, path):
    """No sample of the path is deep inside an occupied cell."""
    occ = np.asarray(grid.occupied)
    for a, b in zip(path[:-1], path[1:], strict=True):
        ts = np.linspace(0, 1, 101)[:, None]
        u = ((a + ts * (b - a)) - np.asarray(grid.origin)) / grid.resolution
        cells = np.floor(u).astype(int)
        frac = u - cells
        deep = np.all((frac > 1e-6) & (frac < 1 - 1e-6), axis=1)
        cells = np.minimum(cells[deep], np.asarray(occ.shape) - 1)
        assert not occ[tuple(cells.T)].any()


# ---------------------------------------------------------------------------
# the shared geometry against brute.py
# ---------------------------------------------------------------------------


def random_segments(rng, shape, count):
    """Segments with free, cell-centre and lattice-vertex end points."""
    n = np.asarray(shape)
    for _ in range(count):
        ends = []
        for _ in range(2):
            kind = rng.integers(3)
            if kind == 0:
                ends.append(rng.random(len(n)) * n)
            elif kind == 1:
                ends.append(rng.integers(0, n) + 0.5)
            else:
                ends.append(rng.integers(0, n + 1).astype(float))
        yield ends


@pytest.mark.parametrize("ndim", [2, 3])
def test_segment_clearance_matches_brute(ndim):
    rng = np.random.default_rng(11 + ndim)
    for _ in range(60):
        shape = tuple(rng.integers(3, 9, size=ndim))
        occ = rng.random(shape) < rng.choice([0.05, 0.2, 0.4])
        cg = geo.cell_grid(make_grid(occ))
        for p, q in random_segments(rng, shape, 8):
            want = brute.segment_distance(occ, p, q)
            assert geo.segment_clearance(cg, p, q) == pytest.approx(want, abs=1e-9)
            delta = max(want + rng.choice([-0.1, 0.1]), 1e-3)
            assert geo.segment_is_safe(cg, p, q, delta) == (want >= delta)


def test_segment_clearance_long_segment_chunks():
    occ = np.zeros((60, 40), dtype=bool)
    occ[30, 25] = occ[5, 5] = occ[55, 30] = True
    cg = geo.cell_grid(make_grid(occ))
    p, q = np.array([0.5, 0.7]), np.array([59.5, 39.2])
    assert geo.segment_clearance(cg, p, q) == pytest.approx(brute.segment_distance(occ, p, q))


def test_zero_los_matches_brute_2d():
    rng = np.random.default_rng(5)
    for trial in range(160):
        shape = tuple(rng.integers(3, 9, size=2)) if trial % 16 else (40, 31)
        occ = rng.random(shape) < rng.choice([0.1, 0.3, 0.5])
        cg = geo.cell_grid(make_grid(occ))
        for p, q in random_segments(rng, shape, 10):
            want = brute.segment_zero_valid(occ, p, q)
            assert geo.zero_los_2d(cg, p[0], p[1], q[0], q[1]) == want, (occ, p, q)
            assert geo.zero_los_nd(cg, p, q) == want, (occ, p, q)


def test_zero_los_3d_consistent():
    rng = np.random.default_rng(6)
    for _ in range(60):
        shape = tuple(rng.integers(3, 6, size=3))
        occ = rng.random(shape) < 0.25
        cg = geo.cell_grid(make_grid(occ))
        for p, q in random_segments(rng, shape, 10):
            ok = geo.zero_los(cg, p, q)
            if brute.segment_distance(occ, p, q) > 1e-9:
                assert ok
            if ok:
                assert_not_through_cells(make_grid(occ), np.array([p, q]))


def test_zero_los_3d_pinched_edge_and_vertex():
    occ = np.zeros((2, 2, 2), dtype=bool)
    occ[0, 0, :] = occ[1, 1, :] = True  # two columns touching along the edge x = y = 1
    cg = geo.cell_grid(make_grid(occ))
    assert not geo.zero_los(cg, (0.5, 1.5, 0.5), (1.5, 0.5, 0.5))  # slips through the edge
    assert geo.zero_los(cg, (0.5, 1.5, 0.5), (0.5, 1.5, 1.5))
    occ = np.zeros((2, 2, 2), dtype=bool)
    occ[0, 0, 0] = occ[1, 1, 1] = True  # a free path around the vertex exists
    cg = geo.cell_grid(make_grid(occ))
    assert geo.zero_los(cg, (1.5, 0.5, 0.5), (0.5, 1.5, 1.5))  # through the vertex (1, 1, 1)


def test_from_movingai_matches_independent_parse():
    path = STREET / "256" / "Berlin_0_256.map"
    grid = street_grid("Berlin_0_256")
    np.testing.assert_array_equal(np.asarray(grid.occupied), parse_movingai(path))
    assert grid.resolution == 1.0 and tuple(grid.origin) == (0.0, 0.0)


@pytest.mark.parametrize("method", list(PLANNERS))
def test_accepts_any_grid_like_object(method):
    occ = np.zeros((10, 8), dtype=bool)
    occ[4, 2:7] = True
    real = PLANNERS[method](make_grid(occ, 0.5, (1.0, -1.0)), (1.25, 1.25), (5.75, 1.25))
    duck = PLANNERS[method](StandInGrid(occ, 0.5, (1.0, -1.0)), (1.25, 1.25), (5.75, 1.25))
    np.testing.assert_array_equal(real.path, duck.path)
    assert real.length == duck.length and real.min_clearance == duck.min_clearance


# ---------------------------------------------------------------------------
# errors
# ---------------------------------------------------------------------------


def small_grid():
    occ = np.zeros((10, 8), dtype=bool)
    occ[4, 2:7] = True
    return make_grid(occ, resolution=0.5, origin=(1.0, -1.0))


@pytest.mark.parametrize("method", list(PLANNERS))
def test_bad_inputs(method):
    plan = PLANNERS[method]
    grid = small_grid()
    ok_start, ok_goal = (1.25, -0.75), (5.75, 2.75)
    with pytest.raises(InvalidInputError, match=r"start .* blocked"):
        plan(grid, (3.25, 1.25), ok_goal)  # inside occupied cell (4, 4)
    with pytest.raises(InvalidInputError, match=r"start .* blocked"):
        plan(grid, (2.75, 1.25), ok_goal, clearance=0.5)  # 0.25 m from the wall
    with pytest.raises(InvalidInputError, match=r"goal .* outside the grid"):
        plan(grid, ok_start, (6.25, 0.0))
    with pytest.raises(InvalidInputError, match=r"goal .* outside the grid"):
        plan(grid, ok_start, (2.0, -1.01))
    with pytest.raises(InvalidInputError, match=r"start .* NaN"):
        plan(grid, (math.nan, 0.0), ok_goal)
    with pytest.raises(InvalidInputError, match=r"clearance .* >= 0"):
        plan(grid, ok_start, ok_goal, clearance=-0.1)
    with pytest.raises(InvalidInputError, match=r"clearance"):
        plan(grid, ok_start, ok_goal, clearance=math.inf)
    with pytest.raises(InvalidInputError, match=r"start must have length 2"):
        plan(grid, (1.25, -0.75, 0.0), ok_goal)
    with pytest.raises(InvalidInputError, match=r"goal must have length 2"):
        plan(grid, ok_start, 3.0)
    with pytest.raises(InvalidInputError, match=r"max_expansions"):
        plan(grid, ok_start, ok_goal, max_expansions=-1)
    assert issubclass(InvalidInputError, ValueError)


@pytest.mark.parametrize("method", list(PLANNERS))
def test_no_path_and_limits(method):
    plan = PLANNERS[method]
    occ = np.zeros((12, 12), dtype=bool)
    occ[7:10, 7:10] = True
    occ[8, 8] = False  # the goal cell, walled off
    grid = make_grid(occ)
    with pytest.raises(NoPathError, match="no path"):
        plan(grid, (0.5, 0.5), (8.5, 8.5))
    with pytest.raises(NoPathError):
        plan(grid, (0.5, 0.5), (8.5, 8.5), clearance=0.0, max_expansions=10_000)
    with pytest.raises(SearchLimitError, match="max_expansions"):
        plan(grid, (0.5, 0.5), (11.5, 11.5), max_expansions=5)
    with pytest.raises(SearchLimitError, match="timeout"):
        plan(grid, (0.5, 0.5), (11.5, 11.5), timeout=1e-9)
    # a goal that is free but whose clearance disc cannot be reached
    occ = np.zeros((12, 12), dtype=bool)
    occ[:, 5] = True
    occ[0, 5] = False  # a one-cell gap at the border: open for Δ ≤ 0.5, closed above
    grid = make_grid(occ)
    assert plan(grid, (0.5, 0.5), (0.5, 11.5)).length > 0
    assert plan(grid, (2.5, 2.5), (2.5, 9.5), clearance=0.5).min_clearance == 0.5
    with pytest.raises(NoPathError):
        plan(grid, (2.5, 2.5), (2.5, 9.5), clearance=0.6)


@pytest.mark.parametrize("method", list(PLANNERS))
def test_start_equals_goal_and_off_centre_points(method):
    grid = small_grid()
    res = PLANNERS[method](grid, (1.25, -0.75), (1.25, -0.75))
    np.testing.assert_array_equal(res.path, [[1.25, -0.75]])
    assert res.length == 0.0
    res = PLANNERS[method](grid, (1.1, -0.9), (5.9, 2.9))
    check_result(res, (1.1, -0.9), (5.9, 2.9), method, 0.0)
    assert brute.is_zero_valid(grid.occupied, res.path, 1e-9, grid.resolution, grid.origin)
