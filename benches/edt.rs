//! Criterion bench of the exact Euclidean distance transform.
//!
//! Fixtures (built once, outside the timed loop):
//! * `street_1024x1024`: the MovingAI street map `Berlin_0_512` upscaled 2×
//!   (25% blocked), or, if the data file is missing, deterministic random
//!   axis-aligned rectangles (~35% occupied);
//! * `random_256^3_10pct`: a 256³ grid with 10% of the cells occupied at
//!   random (deterministic xorshift).
//!
//! Run with `cargo bench --bench edt`.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

use hevc_otpa::edt::edt;

/// xorshift64* generator (deterministic fixtures, no extra dependency).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// MovingAI map `path` as `occupied[x, y]` (C order, x = column), upscaled by
/// `factor` along both axes. `None` if the file cannot be read or parsed.
fn movingai_upscaled(path: &str, factor: usize) -> Option<(Vec<bool>, [usize; 2])> {
    let text = std::fs::read_to_string(path).ok()?;
    let rows: Vec<&[u8]> = text
        .lines()
        .skip(4)
        .map(str::as_bytes)
        .filter(|r| !r.is_empty())
        .collect();
    let (h, w) = (rows.len(), rows.first()?.len());
    let (nx, ny) = (w * factor, h * factor);
    let mut occ = vec![false; nx * ny];
    for x in 0..nx {
        for y in 0..ny {
            let c = *rows[y / factor].get(x / factor)?;
            occ[x * ny + y] = matches!(c, b'@' | b'O' | b'T' | b'W');
        }
    }
    Some((occ, [nx, ny]))
}

/// Random axis-aligned rectangles covering ~35% of an `n × n` grid.
fn rectangles(n: usize, seed: u64) -> Vec<bool> {
    let mut rng = Rng(seed);
    let mut occ = vec![false; n * n];
    let mut count = 0;
    while (count as f64) < 0.35 * (n * n) as f64 {
        let (w, h) = (
            4 + (rng.unit() * 60.0) as usize,
            4 + (rng.unit() * 60.0) as usize,
        );
        let (x0, y0) = (
            (rng.unit() * n as f64) as usize,
            (rng.unit() * n as f64) as usize,
        );
        for x in x0..(x0 + w).min(n) {
            for y in y0..(y0 + h).min(n) {
                if !occ[x * n + y] {
                    occ[x * n + y] = true;
                    count += 1;
                }
            }
        }
    }
    occ
}

fn random_3d(n: usize, density: f64, seed: u64) -> Vec<bool> {
    let mut rng = Rng(seed);
    (0..n * n * n).map(|_| rng.unit() < density).collect()
}

fn bench_edt(c: &mut Criterion) {
    let mut group = c.benchmark_group("edt");
    group.sample_size(10);

    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/data/movingai-street/512/Berlin_0_512.map"
    );
    let (street, shape2) = movingai_upscaled(path, 2).unwrap_or_else(|| {
        eprintln!("{path} not found: using random rectangles instead");
        (rectangles(1024, 7), [1024, 1024])
    });
    group.bench_function("street_1024x1024", |b| {
        b.iter(|| edt(black_box(&street), &shape2, &[1.0, 1.0]).unwrap())
    });

    let cube = random_3d(256, 0.1, 42);
    group.bench_function("random_256^3_10pct", |b| {
        b.iter(|| edt(black_box(&cube), &[256, 256, 256], &[1.0, 1.0, 1.0]).unwrap())
    });

    group.finish();
}

criterion_group!(benches, bench_edt);
criterion_main!(benches);
