//! Criterion benches of the exact clearance queries on a 512×512 street map:
//! point clearance, segment clearance, and the certified line of sight at
//! Δ = 0 and Δ = 2 cells. Fixtures are built outside the timed loops.

use criterion::{criterion_group, criterion_main, Criterion};
use hevc_otpa::clearance::{point_clearance, segment_clearance};
use hevc_otpa::los::line_of_sight;
use hevc_otpa::movingai::parse_map;

fn lcg(s: &mut u64) -> f64 {
    *s = s
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*s >> 11) as f64) / ((1u64 << 53) as f64)
}

fn bench(c: &mut Criterion) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/data/movingai-street/512/Berlin_0_512.map"
    );
    let g = parse_map(&std::fs::read_to_string(path).unwrap(), 1.0).unwrap();
    let mut s = 1u64;
    let pts: Vec<[f64; 2]> = (0..1000)
        .map(|_| [lcg(&mut s) * 512.0, lcg(&mut s) * 512.0])
        .collect();
    // segments of 10-40 cells between free cell centres
    let mut segs = Vec::new();
    while segs.len() < 1000 {
        let p = [lcg(&mut s) * 512.0, lcg(&mut s) * 512.0];
        let a = lcg(&mut s) * std::f64::consts::TAU;
        let l = 10.0 + 30.0 * lcg(&mut s);
        let q = [p[0] + l * a.cos(), p[1] + l * a.sin()];
        if g.contains(&q) {
            segs.push((p, q));
        }
    }
    let mut group = c.benchmark_group("clearance_street512");
    group.sample_size(20);
    group.bench_function("point_1000", |b| {
        b.iter(|| {
            pts.iter()
                .map(|p| point_clearance(&g, p, f64::INFINITY).0)
                .sum::<f64>()
        })
    });
    group.bench_function("segment_1000", |b| {
        b.iter(|| {
            segs.iter()
                .map(|(p, q)| segment_clearance(&g, p, q))
                .sum::<f64>()
        })
    });
    for delta in [0.0, 2.0] {
        group.bench_function(format!("los_delta{delta}_1000"), |b| {
            b.iter(|| {
                segs.iter()
                    .filter(|(p, q)| line_of_sight(&g, p, q, delta))
                    .count()
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
