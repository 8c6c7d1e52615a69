//! Length-only HEVC against the exact references on MovingAI street maps:
//! `visgraph` at Δ = 0 and the tangent visibility graph at every Δ.
//!
//! `cargo run --release --example exact_probe -- DIR PER_MAP DELTA [MAPS]`
//! (PER_MAP = 0: every query). Prints one line per failure and a summary.

use std::time::Instant;

use hevc_otpa::los::line_of_sight;
use hevc_otpa::movingai::{parse_map, parse_scen};
use hevc_otpa::search::hevc::{hevc_report, Lattice, Weights};
use hevc_otpa::search::tangent::{tangent_route, TangentGraph};
use hevc_otpa::search::visgraph::{visgraph, VisGraph};
use hevc_otpa::search::{Query, Workspace};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let dir = a
        .get(1)
        .cloned()
        .unwrap_or("data/movingai-street/256".into());
    let per_map: usize = a.get(2).map(|s| s.parse().unwrap()).unwrap_or(10);
    let delta: f64 = a.get(3).map(|s| s.parse().unwrap()).unwrap_or(0.0);
    let max_maps: usize = a.get(4).map(|s| s.parse().unwrap()).unwrap_or(usize::MAX);
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.ends_with(".map"))
        .collect();
    names.sort();
    let (mut n, mut bad, mut worst, mut sum) = (0usize, 0usize, 0.0f64, 0.0f64);
    let (mut t_h, mut t_r, mut t_b) = (0.0, 0.0, 0.0);
    let mut ws = Workspace::new();
    let mut times = Vec::new();
    let mut times_old = Vec::new();
    let mut t_old = 0.0;
    for name in names.iter().take(max_maps) {
        let g = parse_map(
            &std::fs::read_to_string(format!("{dir}/{name}")).unwrap(),
            1.0,
        )
        .unwrap();
        let sc = parse_scen(&std::fs::read_to_string(format!("{dir}/{name}.scen")).unwrap());
        let t0 = Instant::now();
        let lat = Lattice::build(&g, delta);
        let tl = t0.elapsed().as_secs_f64();
        let t0 = Instant::now();
        let (vg, tg) = if delta == 0.0 {
            (Some(VisGraph::build(&g)), None)
        } else {
            (None, Some(TangentGraph::build(&g, delta).unwrap()))
        };
        t_b += t0.elapsed().as_secs_f64();
        let step = sc.len().checked_div(per_map).unwrap_or(1).max(1);
        let mut nm = 0;
        for s in sc.iter().step_by(step) {
            let q = Query {
                start: [s.start[0] as f64 + 0.5, s.start[1] as f64 + 0.5],
                goal: [s.goal[0] as f64 + 0.5, s.goal[1] as f64 + 0.5],
                delta,
                limits: Default::default(),
            };
            let t0 = Instant::now();
            let reference = if let Some(vg) = &vg {
                visgraph(&g, vg, &q, &mut ws).map(|p| p.length())
            } else {
                tangent_route(&g, tg.as_ref().unwrap(), &q).map(|r| r.length)
            };
            t_r += t0.elapsed().as_secs_f64();
            // Baseline in the same run: the jump-point search alone (a turn
            // weight of 1e-300 keeps the old code path, with the same path).
            let mut old = Weights::length_only();
            old.gamma = 1e-300;
            let t0 = Instant::now();
            let _ = hevc_report(&g, &lat, &q, &old, &mut ws);
            let dt_old = t0.elapsed().as_secs_f64();
            let t0 = Instant::now();
            let res = hevc_report(&g, &lat, &q, &Weights::length_only(), &mut ws);
            let dt = t0.elapsed().as_secs_f64();
            t_h += dt;
            t_old += dt_old;
            times.push(dt);
            times_old.push(dt_old);
            match (reference, res) {
                (Ok(l), Ok((p, rep))) => {
                    n += 1;
                    nm += 1;
                    let lh = p.length();
                    let ratio = lh / l;
                    sum += ratio;
                    worst = worst.max(ratio);
                    let unsafe_seg = p
                        .path
                        .windows(2)
                        .any(|w| !line_of_sight(&g, &w[0], &w[1], delta));
                    let tol = if delta == 0.0 { 1e-9 } else { 1e-4 };
                    if ratio > 1.0 + tol || ratio < 1.0 - 1e-9 || unsafe_seg {
                        bad += 1;
                        println!(
                            "{name} {:?}->{:?}: hevc {lh:.9} ref {l:.9} ratio {ratio:.9} exact {} ({:.9}) unsafe {unsafe_seg}",
                            s.start, s.goal, rep.exact, rep.exact_length
                        );
                    }
                }
                (Err(e), Err(f)) => {
                    let _ = (e, f);
                }
                (r, h) => {
                    bad += 1;
                    println!(
                        "{name} {:?}->{:?}: ref {:?} hevc {:?}",
                        s.start,
                        s.goal,
                        r.map(|_| ()),
                        h.map(|_| ())
                    );
                }
            }
        }
        eprintln!("{name}: {nm} queries, lattice {tl:.3}s");
    }
    times.sort_by(|a, b| a.partial_cmp(b).unwrap());
    times_old.sort_by(|a, b| a.partial_cmp(b).unwrap());
    println!(
        "jump-point search alone (baseline, same run): total {:.3}s, median {:.3} ms; exact/baseline: total {:.2}x, median {:.2}x",
        t_old,
        times_old.get(times_old.len() / 2).copied().unwrap_or(0.0) * 1e3,
        t_h / t_old.max(1e-12),
        times.get(times.len() / 2).copied().unwrap_or(0.0) / times_old.get(times_old.len() / 2).copied().unwrap_or(1.0)
    );
    println!(
        "delta {delta}: {n} queries, {bad} bad, mean ratio {:.7}, max {:.7}; hevc total {:.3}s (median {:.3} ms), reference queries {:.3}s, reference builds {:.3}s",
        sum / n.max(1) as f64,
        worst,
        t_h,
        times.get(times.len() / 2).copied().unwrap_or(0.0) * 1e3,
        t_r,
        t_b
    );
}
