//! Criterion benches of HEVC against A* on a 512×512 MovingAI street map
//! (the 100 longest queries of Berlin_0_512), at Δ = 0 and Δ = 1 cell, plus
//! the exact visibility-graph query and the per-grid precomputations
//! (lattice, visibility graph). Fixtures are built outside the timed loops.
//! (Theta* takes ~90 ms per query here; `examples/hevc_probe.rs` compares it.)
//!
//! Needs in Cargo.toml:
//! `[[bench]] name = "hevc", path = "benches/hevc.rs", harness = false`.

use criterion::{criterion_group, criterion_main, Criterion};
use hevc_otpa::movingai::{parse_map, parse_scen};
use hevc_otpa::search::hevc::{hevc, Lattice, Weights};
use hevc_otpa::search::visgraph::{visgraph, VisGraph};
use hevc_otpa::search::{astar::astar, Query, Workspace};

fn queries(delta: f64) -> (hevc_otpa::Grid<2>, Vec<Query<2>>) {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/data/movingai-street/512/");
    let map = std::fs::read_to_string(format!("{dir}Berlin_0_512.map")).unwrap();
    let scen = std::fs::read_to_string(format!("{dir}Berlin_0_512.map.scen")).unwrap();
    let g = parse_map(&map, 1.0).unwrap();
    let mut sc = parse_scen(&scen);
    sc.sort_by(|a, b| b.optimal.total_cmp(&a.optimal));
    let mut ws = Workspace::new();
    let qs = sc
        .iter()
        .map(|s| Query {
            start: [s.start[0] as f64 + 0.5, s.start[1] as f64 + 0.5],
            goal: [s.goal[0] as f64 + 0.5, s.goal[1] as f64 + 0.5],
            delta,
            limits: Default::default(),
        })
        // at Δ = 1 keep the queries whose endpoints are Δ-safe and connected
        .filter(|q| astar(&g, q, &mut ws).is_ok())
        .take(100)
        .collect();
    (g, qs)
}

fn bench(c: &mut Criterion) {
    for delta in [0.0, 1.0] {
        let (g, qs) = queries(delta);
        let lat = Lattice::build(&g, delta);
        let mut ws = Workspace::new();
        let mut group = c.benchmark_group(format!("street512_longest100_delta{delta}"));
        group.sample_size(10);
        group.bench_function("astar", |b| {
            b.iter(|| {
                qs.iter()
                    .map(|q| astar(&g, q, &mut ws).unwrap().stats.expanded)
                    .sum::<u64>()
            })
        });
        for (name, w) in [
            ("hevc", Weights::default()),
            ("hevc_length_only", Weights::length_only()),
        ] {
            group.bench_function(name, |b| {
                b.iter(|| {
                    qs.iter()
                        .map(|q| hevc(&g, &lat, q, &w, &mut ws).unwrap().stats.expanded)
                        .sum::<u64>()
                })
            });
        }
        if delta == 0.0 {
            let vg = VisGraph::build(&g);
            group.bench_function("visgraph_query", |b| {
                b.iter(|| {
                    qs.iter()
                        .map(|q| visgraph(&g, &vg, q, &mut ws).unwrap().stats.expanded)
                        .sum::<u64>()
                })
            });
        }
        group.bench_function("lattice_build", |b| {
            b.iter(|| Lattice::build(&g, delta).n_valid())
        });
        group.finish();
    }
    let (g, _) = queries(0.0);
    let mut group = c.benchmark_group("street512_precompute");
    group.sample_size(10);
    group.bench_function("visgraph_build", |b| {
        b.iter(|| VisGraph::build(&g).n_edges())
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
