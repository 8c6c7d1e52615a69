//! Length-only HEVC against the exact references on the street maps: equal
//! to `visgraph` (1e-9 relative) at Δ = 0, and within 1e-4 of (never below)
//! the tangent visibility graph at Δ = 1 and 2 cells; every returned segment
//! certified again by `line_of_sight` (the Python suite adds the brute-force
//! checker). The fast test samples; the full sweep is
//! `cargo test --release --test exact -- --ignored --nocapture`.

use hevc_otpa::los::line_of_sight;
use hevc_otpa::movingai::{parse_map, parse_scen, Scenario};
use hevc_otpa::search::hevc::{hevc_report, Lattice, Weights};
use hevc_otpa::search::tangent::{tangent_route, TangentGraph};
use hevc_otpa::search::visgraph::{visgraph, VisGraph};
use hevc_otpa::search::{Query, Workspace};
use rayon::prelude::*;

fn map_names(size: u32) -> Vec<String> {
    let dir = format!("{}/data/movingai-street/{size}", env!("CARGO_MANIFEST_DIR"));
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.ends_with(".map"))
        .map(|n| format!("{dir}/{n}"))
        .collect();
    names.sort();
    names
}

/// (queries compared, failures) for one map, every `every`-th query, at Δ.
fn check_map(path: &str, every: usize, delta: f64) -> (usize, Vec<String>) {
    let g = parse_map(&std::fs::read_to_string(path).unwrap(), 1.0).unwrap();
    let sc: Vec<Scenario> = parse_scen(&std::fs::read_to_string(format!("{path}.scen")).unwrap());
    let lat = Lattice::build(&g, delta);
    let vg = (delta == 0.0).then(|| VisGraph::build(&g));
    let tg = (delta > 0.0).then(|| TangentGraph::build(&g, delta).unwrap());
    let mut ws = Workspace::new();
    let (mut n, mut bad) = (0, Vec::new());
    for s in sc.iter().step_by(every) {
        let q = Query {
            start: [s.start[0] as f64 + 0.5, s.start[1] as f64 + 0.5],
            goal: [s.goal[0] as f64 + 0.5, s.goal[1] as f64 + 0.5],
            delta,
            limits: Default::default(),
        };
        let reference = match &vg {
            Some(vg) => visgraph(&g, vg, &q, &mut ws).map(|p| p.length()),
            None => tangent_route(&g, tg.as_ref().unwrap(), &q).map(|r| r.length),
        };
        let hevc = hevc_report(&g, &lat, &q, &Weights::length_only(), &mut ws);
        match (reference, hevc) {
            (Ok(l), Ok((p, rep))) => {
                n += 1;
                let ratio = p.length() / l;
                let hi = if delta == 0.0 { 1.0 + 1e-9 } else { 1.0 + 1e-4 };
                let safe = p
                    .path
                    .windows(2)
                    .all(|w| line_of_sight(&g, &w[0], &w[1], delta));
                if !(ratio <= hi && ratio >= 1.0 - 1e-9 && safe && rep.exact) {
                    bad.push(format!(
                        "{path} {:?}->{:?} Δ={delta}: HEVC {} vs exact {l} (ratio {ratio}), safe {safe}, exact {}",
                        s.start,
                        s.goal,
                        p.length(),
                        rep.exact
                    ));
                }
            }
            // both say blocked / unreachable: agree
            (Err(_), Err(_)) => {}
            (r, h) => bad.push(format!(
                "{path} {:?}->{:?} Δ={delta}: reference {:?}, HEVC {:?}",
                s.start,
                s.goal,
                r.map(|_| ()),
                h.map(|_| ())
            )),
        }
    }
    (n, bad)
}

fn sweep(size: u32, maps: usize, every: usize, deltas: &[f64]) -> (usize, Vec<String>) {
    let jobs: Vec<(String, f64)> = map_names(size)
        .into_iter()
        .take(maps)
        .flat_map(|m| deltas.iter().map(move |&d| (m.clone(), d)))
        .collect();
    let res: Vec<_> = jobs
        .par_iter()
        .map(|(m, d)| check_map(m, every, *d))
        .collect();
    let mut out = (0, Vec::new());
    for (n, b) in res {
        out.0 += n;
        out.1.extend(b);
    }
    out
}

#[test]
fn sampled_exact_street_queries() {
    let (n, bad) = sweep(256, 4, 60, &[0.0, 1.0, 2.0]);
    assert!(n > 100, "{n} queries");
    assert!(bad.is_empty(), "{bad:#?}");
    let (n, bad) = sweep(512, 1, 150, &[0.0, 1.0]);
    assert!(n > 10, "{n} queries");
    assert!(bad.is_empty(), "{bad:#?}");
}

#[test]
#[ignore = "full sweep, tens of minutes: cargo test --release --test exact -- --ignored --nocapture"]
fn full_exact_street_sweep() {
    for (size, maps, every, deltas) in [
        (256, usize::MAX, 1, vec![0.0, 1.0, 2.0]),
        (512, usize::MAX, 30, vec![0.0, 1.0, 2.0]),
    ] {
        let (n, bad) = sweep(size, maps, every, &deltas);
        println!(
            "{size} maps, every {every}th query, Δ {deltas:?}: {n} queries compared, {} failures",
            bad.len()
        );
        for b in &bad {
            println!("  {b}");
        }
        assert!(bad.is_empty());
    }
}
