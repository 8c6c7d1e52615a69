"""pytest-benchmark suites: the Rust core against the pure-Python reference and
scipy (run with ``make bench`` or ``pytest benches --benchmark-enable``).
Fixtures are built outside the timed calls."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

import hevc_otpa as ho
from hevc_otpa.maps import load_scen, street_map


@pytest.fixture(scope="module")
def street():
    m, s = street_map("Berlin_0_512")
    g = ho.OccupancyGrid.from_movingai(m)
    sc = sorted(load_scen(s), key=lambda q: -q.optimal)[:5]
    return g, [
        ([q.start[0] + 0.5, q.start[1] + 0.5], [q.goal[0] + 0.5, q.goal[1] + 0.5]) for q in sc
    ]


def _run(fn, queries):
    return [fn(a, b) for a, b in queries]


@pytest.mark.benchmark(group="astar-512-longest5")
def test_astar_rust(benchmark, street):
    g, qs = street
    benchmark(_run, lambda a, b: ho.plan(g, a, b, method="astar"), qs)


@pytest.mark.benchmark(group="astar-512-longest5")
def test_astar_reference(benchmark, street):
    g, qs = street
    benchmark.pedantic(_run, args=(lambda a, b: ho.reference.astar(g, a, b), qs), rounds=3)


@pytest.mark.benchmark(group="theta-512-longest1")
def test_theta_rust(benchmark, street):
    g, qs = street
    benchmark(_run, lambda a, b: ho.plan(g, a, b, method="theta*"), qs[:1])


@pytest.mark.benchmark(group="theta-512-longest1")
def test_theta_reference(benchmark, street):
    g, qs = street
    benchmark.pedantic(_run, args=(lambda a, b: ho.reference.theta_star(g, a, b), qs[:1]), rounds=1)


@pytest.fixture(scope="module")
def occ1024():
    occ = ho.maps.load_movingai(street_map("Berlin_0_512")[0])
    return np.ascontiguousarray(np.repeat(np.repeat(occ, 2, axis=0), 2, axis=1))


@pytest.mark.benchmark(group="edt-1024")
def test_edt_rust(benchmark, occ1024):
    benchmark(ho.edt, occ1024, 1.0)


@pytest.mark.benchmark(group="edt-1024")
def test_edt_scipy(benchmark, occ1024):
    free = ~occ1024
    benchmark(ndimage.distance_transform_edt, free)


@pytest.mark.benchmark(group="clearance-10k-points")
def test_clearance_points(benchmark, street):
    g, _ = street
    pts = np.random.default_rng(0).uniform(0, 512, (10_000, 2))
    benchmark(g.clearance, pts)
