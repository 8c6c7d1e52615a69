//! Criterion benches of the grid searches on a 512×512 MovingAI street map
//! (the 100 longest queries). Fixtures are loaded outside the timed loops.

use criterion::{criterion_group, criterion_main, Criterion};
use hevc_otpa::movingai::{parse_map, parse_scen};
use hevc_otpa::search::{astar::astar, theta::theta_star, theta::Variant, Query, Workspace};

fn queries() -> (hevc_otpa::Grid<2>, Vec<Query<2>>) {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/data/movingai-street/512/");
    let map = std::fs::read_to_string(format!("{dir}Berlin_0_512.map")).unwrap();
    let scen = std::fs::read_to_string(format!("{dir}Berlin_0_512.map.scen")).unwrap();
    let g = parse_map(&map, 1.0).unwrap();
    let mut sc = parse_scen(&scen);
    sc.sort_by(|a, b| b.optimal.total_cmp(&a.optimal));
    let qs = sc
        .iter()
        .take(100)
        .map(|s| Query {
            start: [s.start[0] as f64 + 0.5, s.start[1] as f64 + 0.5],
            goal: [s.goal[0] as f64 + 0.5, s.goal[1] as f64 + 0.5],
            delta: 0.0,
            limits: Default::default(),
        })
        .collect();
    (g, qs)
}

fn bench(c: &mut Criterion) {
    let (g, qs) = queries();
    let mut ws = Workspace::new();
    let mut group = c.benchmark_group("street512_longest100");
    group.sample_size(10);
    group.bench_function("astar", |b| {
        b.iter(|| {
            qs.iter()
                .map(|q| astar(&g, q, &mut ws).unwrap().stats.expanded)
                .sum::<u64>()
        })
    });
    for (name, v) in [("theta*", Variant::Eager), ("lazy-theta*", Variant::Lazy)] {
        group.bench_function(name, |b| {
            b.iter(|| {
                qs.iter()
                    .map(|q| theta_star(&g, q, &mut ws, v).unwrap().stats.expanded)
                    .sum::<u64>()
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
