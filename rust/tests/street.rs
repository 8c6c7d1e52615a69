//! Street-map conformance of the Rust planners against the MovingAI optimal
//! lengths. The fast test samples every 40th query of the 256 maps and every 150th of
//! the 512 maps; the full
//! sweep (every query of the 256 maps and 3,000+ of the 512 maps) is
//! `cargo test --release --test street -- --ignored`.

use hevc_otpa::movingai::{parse_map, parse_scen, Scenario};
use hevc_otpa::search::{astar::astar, theta::theta_star, theta::Variant, Query, Workspace};
use rayon::prelude::*;

fn maps(size: u32) -> Vec<(String, hevc_otpa::Grid<2>, Vec<Scenario>)> {
    let dir = format!("{}/data/movingai-street/{size}", env!("CARGO_MANIFEST_DIR"));
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.ends_with(".map"))
        .collect();
    names.sort();
    names
        .into_iter()
        .map(|n| {
            let g =
                parse_map(&std::fs::read_to_string(format!("{dir}/{n}")).unwrap(), 1.0).unwrap();
            let sc = parse_scen(&std::fs::read_to_string(format!("{dir}/{n}.scen")).unwrap());
            (n, g, sc)
        })
        .collect()
}

fn query(s: &Scenario) -> Query<2> {
    Query {
        start: [s.start[0] as f64 + 0.5, s.start[1] as f64 + 0.5],
        goal: [s.goal[0] as f64 + 0.5, s.goal[1] as f64 + 0.5],
        delta: 0.0,
        limits: Default::default(),
    }
}

/// (queries, A* mismatches, Theta* longer, Lazy Theta* longer), with the failures listed.
fn sweep(size: u32, every: usize) -> (usize, Vec<String>, Vec<String>, Vec<String>) {
    let all: Vec<_> = maps(size)
        .into_par_iter()
        .map(|(name, g, sc)| {
            let mut ws = Workspace::new();
            let (mut n, mut a, mut t, mut l) = (0, vec![], vec![], vec![]);
            for s in sc.iter().step_by(every) {
                let q = query(s);
                n += 1;
                let la = astar(&g, &q, &mut ws).unwrap().length();
                if (la - s.optimal).abs() > 1e-6 {
                    a.push(format!("{name} {s:?}: A* {la}"));
                }
                let lt = theta_star(&g, &q, &mut ws, Variant::Eager)
                    .unwrap()
                    .length();
                if lt > s.optimal + 1e-6 {
                    t.push(format!("{name} {s:?}: Theta* {lt}"));
                }
                let ll = theta_star(&g, &q, &mut ws, Variant::Lazy).unwrap().length();
                if ll > s.optimal + 1e-6 {
                    l.push(format!("{name} {s:?}: Lazy Theta* {ll}"));
                }
            }
            (n, a, t, l)
        })
        .collect();
    let mut out = (0, vec![], vec![], vec![]);
    for (n, a, t, l) in all {
        out.0 += n;
        out.1.extend(a);
        out.2.extend(t);
        out.3.extend(l);
    }
    out
}

#[test]
fn sampled_street_queries() {
    for (size, every) in [(256, 40), (512, 150)] {
        let (n, a, t, l) = sweep(size, every);
        assert!(n > 300, "{n} queries");
        assert!(a.is_empty(), "A* off the optimum: {a:?}");
        assert!(t.is_empty(), "Theta* longer than the optimum: {t:?}");
        assert!(
            l.len() * 1000 <= n,
            "Lazy Theta* longer than the optimum too often: {l:?}"
        );
    }
}

#[test]
#[ignore = "full sweep, ~minutes: cargo test --release --test street -- --ignored --nocapture"]
fn full_street_sweep() {
    for (size, every) in [(256, 1), (512, 13)] {
        let (n, a, t, l) = sweep(size, every);
        println!(
            "{size} maps: {n} queries; A* mismatches {}; Theta* longer {}; Lazy Theta* longer {}",
            a.len(),
            t.len(),
            l.len()
        );
        for s in t.iter().chain(&l) {
            println!("  {s}");
        }
        assert!(a.is_empty(), "{a:?}");
        assert!(t.len() * 1000 <= n && l.len() * 1000 <= n);
    }
}
