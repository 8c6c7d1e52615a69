//! Criterion benches of Hybrid A* (`search::hybrid_astar`) on generated
//! 128×128 maps of the three densities (sparse 10%, moderate 20%, dense 30%
//! occupied: seeded random boxes and discs with a free one-cell border, the
//! obstacle model of `hevc_otpa.maps.random_map` with a Rust generator), 10
//! solvable queries per map at Δ = 1 cell, R = 2 cells, forward only, goal
//! heading given. Fixtures (maps, queries, the solvability filter) are built
//! outside the timed loops; A* on the same queries is the baseline.
//!
//! Needs in Cargo.toml:
//! `[[bench]] name = "hybrid_astar", path = "benches/hybrid_astar.rs", harness = false`.

use criterion::{criterion_group, criterion_main, Criterion};
use hevc_otpa::clearance::point_clearance;
use hevc_otpa::search::astar::astar;
use hevc_otpa::search::hybrid_astar::{hybrid_astar, HybridConfig, HybridQuery};
use hevc_otpa::search::{Limits, Query, Workspace};
use hevc_otpa::Grid;

const N: usize = 128;
const DELTA: f64 = 1.0;

struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64) / ((1u64 << 53) as f64)
    }
}

/// Random boxes and discs (sizes 2–12% of the side) until `fill` is occupied.
fn random_map(fill: f64, seed: u64) -> Grid<2> {
    let mut rng = Lcg(seed);
    let mut occ = vec![false; N * N];
    let mut count = 0usize;
    while (count as f64) < fill * (N * N) as f64 {
        let (cx, cy) = (rng.next() * N as f64, rng.next() * N as f64);
        let (sx, sy) = (
            (0.02 + 0.10 * rng.next()) * N as f64,
            (0.02 + 0.10 * rng.next()) * N as f64,
        );
        let disc = rng.next() < 0.5;
        let r = (sx + sy) / 4.0;
        for x in 1..N - 1 {
            for y in 1..N - 1 {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let inside = if disc {
                    (px - cx).powi(2) + (py - cy).powi(2) <= r * r
                } else {
                    (px - cx).abs() <= sx / 2.0 && (py - cy).abs() <= sy / 2.0
                };
                if inside && !occ[x * N + y] {
                    occ[x * N + y] = true;
                    count += 1;
                }
            }
        }
    }
    Grid::new(occ, [N, N], 1.0, [0.0, 0.0]).unwrap()
}

/// 10 queries between cell centres with D ≥ Δ + 1.5 that Hybrid A* solves
/// within 100 000 expansions.
fn queries(g: &Grid<2>, cfg: &HybridConfig, seed: u64) -> Vec<HybridQuery> {
    let mut rng = Lcg(seed);
    let mut out = Vec::new();
    let mut tries = 0;
    while out.len() < 10 && tries < 2000 {
        tries += 1;
        let mut pick = || loop {
            let c = [
                (rng.next() * N as f64) as usize,
                (rng.next() * N as f64) as usize,
            ];
            let u = Grid::<2>::centre(c);
            if point_clearance(g, &u, DELTA + 1.5).0 >= DELTA + 1.5 {
                return (u, (rng.next() - 0.5) * std::f64::consts::TAU);
            }
        };
        let (s, hs) = pick();
        let (t, ht) = pick();
        if (s[0] - t[0]).hypot(s[1] - t[1]) < 0.25 * N as f64 * std::f64::consts::SQRT_2 {
            continue;
        }
        let q = HybridQuery {
            start: [s[0], s[1], hs],
            goal: t,
            goal_heading: Some(ht),
            delta: DELTA,
            limits: Limits {
                max_expansions: Some(100_000),
                timeout: None,
            },
        };
        if hybrid_astar(g, &q, cfg).is_ok() {
            out.push(q);
        }
    }
    out
}

fn bench(c: &mut Criterion) {
    let cfg = HybridConfig::default();
    for (name, fill, seed) in [
        ("sparse", 0.10, 1u64),
        ("moderate", 0.20, 2),
        ("dense", 0.30, 3),
    ] {
        let g = random_map(fill, seed);
        let qs = queries(&g, &cfg, seed + 100);
        let aq: Vec<Query<2>> = qs
            .iter()
            .map(|q| Query {
                start: [q.start[0], q.start[1]],
                goal: q.goal,
                delta: DELTA,
                limits: Limits::default(),
            })
            .collect();
        let mut ws = Workspace::new();
        let mut group = c.benchmark_group(format!("random128_{name}_{}queries", qs.len()));
        group.sample_size(10);
        group.bench_function("hybrid_astar", |b| {
            b.iter(|| {
                qs.iter()
                    .map(|q| hybrid_astar(&g, q, &cfg).unwrap().stats.expanded)
                    .sum::<u64>()
            })
        });
        group.bench_function("astar", |b| {
            b.iter(|| {
                aq.iter()
                    .map(|q| astar(&g, q, &mut ws).map(|p| p.stats.expanded).unwrap_or(0))
                    .sum::<u64>()
            })
        });
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
