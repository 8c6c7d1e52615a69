//! Compares A*, Theta*, Lazy Theta*, HEVC (and, at Δ = 0, the exact
//! visibility graph) on MovingAI street queries, interleaved per query, in
//! one run: expansions, runtime medians and means, length ratios.
//!
//! `cargo run --release --example hevc_probe -- [options]`
//!
//! * `--dir DIR`       map directory (default data/movingai-street/512)
//! * `--per-map N`     queries sampled per map (default 40; stratified over the
//!   scenario buckets, deterministic)
//! * `--maps K`        only the first K maps
//! * `--delta D`       margin in cells (default 0; repeatable: `--delta 0 --delta 1`)
//! * `--all`           every scenario line (overrides --per-map)
//! * `--no-theta`      skip Theta* / Lazy Theta* (slow)
//! * `--no-vis`        skip the visibility graph
//! * `--weights a,b,g,l,band`  HEVC weights (default: `Weights::default()`)
//! * `--zero`          HEVC with β = γ = λ = 0 (also reported next to the default)
//! * `--check`         certify every returned segment again (line of sight)
//! * `--worst N`       print the N worst HEVC/optimum length ratios

use std::time::Instant;

use hevc_otpa::los::line_of_sight;
use hevc_otpa::movingai::{parse_map, parse_scen, Scenario};
use hevc_otpa::search::hevc::{hevc_report, turn_total, Lattice, Weights};
use hevc_otpa::search::visgraph::{visgraph, VisGraph};
use hevc_otpa::search::{astar::astar, theta::theta_star, theta::Variant, Plan, Query, Workspace};
use hevc_otpa::Grid;

#[derive(Default, Clone)]
struct Acc {
    name: String,
    n: usize,
    fails: usize,
    exp: Vec<f64>,
    time: Vec<f64>,
    len: Vec<f64>,
    turn: Vec<f64>,
}

fn median(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut w = v.to_vec();
    w.sort_by(|a, b| a.total_cmp(b));
    w[w.len() / 2]
}
fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

fn sample(sc: &[Scenario], per_map: usize) -> Vec<Scenario> {
    if per_map >= sc.len() {
        return sc.to_vec();
    }
    // stratified: evenly spaced over the file (buckets are in increasing order)
    (0..per_map)
        .map(|i| sc[(i * sc.len() + sc.len() / (2 * per_map)) / per_map])
        .collect()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mut dir = concat!(env!("CARGO_MANIFEST_DIR"), "/data/movingai-street/512").to_string();
    let mut per_map = 40usize;
    let mut maps_limit = usize::MAX;
    let mut deltas: Vec<f64> = Vec::new();
    let mut all = false;
    let mut theta = true;
    let mut vis = true;
    let mut zero = false;
    let mut check = false;
    let mut worst = 0usize;
    let mut show = 0.0f64;
    let mut w = Weights::default();
    let mut i = 1;
    while i < args.len() {
        match args[i].as_str() {
            "--dir" => {
                dir = args[i + 1].clone();
                i += 1
            }
            "--per-map" => {
                per_map = args[i + 1].parse().unwrap();
                i += 1
            }
            "--maps" => {
                maps_limit = args[i + 1].parse().unwrap();
                i += 1
            }
            "--delta" => {
                deltas.push(args[i + 1].parse().unwrap());
                i += 1
            }
            "--weights" => {
                let v: Vec<f64> = args[i + 1].split(',').map(|s| s.parse().unwrap()).collect();
                w = Weights {
                    alpha: v[0],
                    beta: v[1],
                    gamma: v[2],
                    lam: v[3],
                    band: v[4],
                };
                i += 1
            }
            "--worst" => {
                worst = args[i + 1].parse().unwrap();
                i += 1
            }
            "--show" => {
                show = args[i + 1].parse().unwrap();
                i += 1
            }
            "--all" => all = true,
            "--no-theta" => theta = false,
            "--no-vis" => vis = false,
            "--zero" => zero = true,
            "--check" => check = true,
            a => panic!("unknown argument {a}"),
        }
        i += 1;
    }
    if deltas.is_empty() {
        deltas.push(0.0);
    }
    let mut maps: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| {
            let p = e.ok()?.path();
            (p.extension()? == "map").then(|| p.to_string_lossy().into_owned())
        })
        .collect();
    maps.sort();
    maps.truncate(maps_limit);
    let mut ws = Workspace::new();
    for &delta in &deltas {
        let mut names = vec!["astar".to_string()];
        if theta {
            names.push("theta*".into());
            names.push("lazy-theta*".into());
        }
        names.push("hevc".into());
        if zero {
            names.push("hevc(b=g=l=0)".into());
        }
        let use_vis = vis && delta == 0.0;
        if use_vis {
            names.push("visgraph".into());
        }
        let mut acc: Vec<Acc> = names
            .iter()
            .map(|n| Acc {
                name: n.clone(),
                ..Default::default()
            })
            .collect();
        let mut opt_ratio = Vec::new(); // hevc / octile optimum
        let mut opt_ratio0 = Vec::new();
        let mut above_opt = Vec::new();
        let mut ratios_vs_vis = Vec::new();
        let mut build_lat = Vec::new();
        let mut build_vis = Vec::new();
        let mut fallbacks = 0usize;
        let mut reopened = 0u64;
        let mut nq = 0usize;
        // per length class: (hevc time, astar time) pairs
        let mut by_len: Vec<Vec<(f64, f64, f64, f64)>> = vec![Vec::new(); 5];
        let mut worst_list: Vec<(f64, String, Scenario)> = Vec::new();
        for mp in &maps {
            let g: Grid<2> = parse_map(&std::fs::read_to_string(mp).unwrap(), 1.0).unwrap();
            let sc = parse_scen(&std::fs::read_to_string(format!("{mp}.scen")).unwrap());
            let qs = if all {
                sc.clone()
            } else {
                sample(&sc, per_map)
            };
            let lat = Lattice::build(&g, delta);
            build_lat.push(lat.build_seconds());
            let vg = if use_vis {
                let t = Instant::now();
                let v = VisGraph::build(&g);
                build_vis.push(t.elapsed().as_secs_f64());
                Some(v)
            } else {
                None
            };
            let short = mp.rsplit('/').next().unwrap().to_string();
            for s in &qs {
                let q = Query {
                    start: [s.start[0] as f64 + 0.5, s.start[1] as f64 + 0.5],
                    goal: [s.goal[0] as f64 + 0.5, s.goal[1] as f64 + 0.5],
                    delta,
                    limits: Default::default(),
                };
                nq += 1;
                let mut res: Vec<Option<(Plan<2>, f64)>> = Vec::new();
                for name in &names {
                    let t = Instant::now();
                    let r = match name.as_str() {
                        "astar" => astar(&g, &q, &mut ws),
                        "theta*" => theta_star(&g, &q, &mut ws, Variant::Eager),
                        "lazy-theta*" => theta_star(&g, &q, &mut ws, Variant::Lazy),
                        "hevc" => hevc_report(&g, &lat, &q, &w, &mut ws).map(|(p, r)| {
                            if r.fallback {
                                fallbacks += 1;
                            }
                            reopened += r.reopened;
                            p
                        }),
                        "hevc(b=g=l=0)" => {
                            hevc_report(&g, &lat, &q, &Weights::length_only(), &mut ws)
                                .map(|(p, _)| p)
                        }
                        "visgraph" => visgraph(&g, vg.as_ref().unwrap(), &q, &mut ws),
                        _ => unreachable!(),
                    };
                    let el = t.elapsed().as_secs_f64();
                    res.push(r.ok().map(|p| (p, el)));
                }
                for (k, r) in res.iter().enumerate() {
                    let a = &mut acc[k];
                    a.n += 1;
                    match r {
                        None => a.fails += 1,
                        Some((p, _)) => {
                            if check {
                                for s in p.path.windows(2) {
                                    assert!(
                                        line_of_sight(&g, &s[0], &s[1], delta),
                                        "{} segment fails LoS on {short} {s:?}",
                                        a.name
                                    );
                                }
                            }
                        }
                    }
                }
                // ratios need all methods to succeed
                if res.iter().any(|r| r.is_none()) {
                    continue;
                }
                for (k, r) in res.iter().enumerate() {
                    let (p, _) = r.as_ref().unwrap();
                    acc[k].exp.push(p.stats.expanded as f64);
                    acc[k].time.push(p.stats.runtime_s);
                    acc[k].len.push(p.length());
                    acc[k].turn.push(turn_total(&p.path));
                }
                let hi = names.iter().position(|n| n == "hevc").unwrap();
                let hl = res[hi].as_ref().unwrap().0.length();
                let cls = match s.optimal {
                    x if x < 16.0 => 0,
                    x if x < 64.0 => 1,
                    x if x < 256.0 => 2,
                    x if x < 512.0 => 3,
                    _ => 4,
                };
                by_len[cls].push((
                    res[hi].as_ref().unwrap().0.stats.runtime_s,
                    res[0].as_ref().unwrap().0.stats.runtime_s,
                    res[hi].as_ref().unwrap().0.stats.expanded as f64,
                    res[0].as_ref().unwrap().0.stats.expanded as f64,
                ));
                if delta == 0.0 {
                    opt_ratio.push(hl / s.optimal);
                    if hl > s.optimal + 1e-6 {
                        above_opt.push((short.clone(), *s, hl));
                    }
                    if let Some(zi) = names.iter().position(|n| n == "hevc(b=g=l=0)") {
                        opt_ratio0.push(res[zi].as_ref().unwrap().0.length() / s.optimal);
                    }
                }
                if let Some(vi) = names.iter().position(|n| n == "visgraph") {
                    let vl = res[vi].as_ref().unwrap().0.length();
                    let r = if vl > 0.0 { hl / vl } else { 1.0 };
                    ratios_vs_vis.push(r);
                    worst_list.push((r, short.clone(), *s));
                    if show > 0.0 && r > show {
                        println!("SHOW {short} {:?}->{:?} ratio {r:.4}", s.start, s.goal);
                        println!("  hevc {:?}", res[hi].as_ref().unwrap().0.path);
                        println!("  vis  {:?}", res[vi].as_ref().unwrap().0.path);
                    }
                }
            }
        }
        println!(
            "\n=== delta = {delta} cells, {} maps, {nq} queries, weights {:?}",
            maps.len(),
            w
        );
        println!(
            "{:<16} {:>6} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}",
            "method", "fails", "exp.mean", "exp.med", "ms.mean", "ms.med", "len.mean", "turn.mean"
        );
        for a in &acc {
            println!(
                "{:<16} {:>6} {:>10.1} {:>10.1} {:>10.3} {:>10.3} {:>10.2} {:>10.3}",
                a.name,
                a.fails,
                mean(&a.exp),
                median(&a.exp),
                mean(&a.time) * 1e3,
                median(&a.time) * 1e3,
                mean(&a.len),
                mean(&a.turn)
            );
        }
        let hi = names.iter().position(|n| n == "hevc").unwrap();
        println!("ratios HEVC / method (per-query ratio: mean, median; ratio of sums):");
        for (k, a) in acc.iter().enumerate() {
            if k == hi {
                continue;
            }
            let h = &acc[hi];
            let pr = |x: &[f64], y: &[f64]| -> (f64, f64, f64) {
                let r: Vec<f64> = x
                    .iter()
                    .zip(y)
                    .map(|(a, b)| if *b > 0.0 { a / b } else { 1.0 })
                    .collect();
                (
                    mean(&r),
                    median(&r),
                    x.iter().sum::<f64>() / y.iter().sum::<f64>(),
                )
            };
            let e = pr(&h.exp, &a.exp);
            let t = pr(&h.time, &a.time);
            let l = pr(&h.len, &a.len);
            println!(
                "  vs {:<14} expansions {:.3} {:.3} {:.3} | runtime {:.3} {:.3} {:.3} | length {:.4} {:.4} {:.4}",
                a.name, e.0, e.1, e.2, t.0, t.1, t.2, l.0, l.1, l.2
            );
        }
        for (c, v) in by_len.iter().enumerate() {
            if v.is_empty() {
                continue;
            }
            let r: Vec<f64> = v.iter().map(|x| x.0 / x.1).collect();
            println!(
                "  length class {c} (<16,<64,<256,<512,>=512): n {}, hevc ms {:.4}, astar ms {:.4}, time ratio mean {:.3} median {:.3}, exp {:.1} vs {:.1}",
                v.len(),
                mean(&v.iter().map(|x| x.0).collect::<Vec<_>>()) * 1e3,
                mean(&v.iter().map(|x| x.1).collect::<Vec<_>>()) * 1e3,
                mean(&r),
                median(&r),
                mean(&v.iter().map(|x| x.2).collect::<Vec<_>>()),
                mean(&v.iter().map(|x| x.3).collect::<Vec<_>>()),
            );
        }
        if delta == 0.0 {
            println!(
                "HEVC / octile optimum: mean {:.4}, above optimum (+1e-6): {} of {}",
                mean(&opt_ratio),
                above_opt.len(),
                opt_ratio.len()
            );
            if !opt_ratio0.is_empty() {
                println!(
                    "HEVC(b=g=l=0) / octile optimum: mean {:.4}",
                    mean(&opt_ratio0)
                );
            }
            for (m, s, l) in above_opt.iter().take(20) {
                println!(
                    "  above: {m} {:?} -> {:?} opt {} hevc {l}",
                    s.start, s.goal, s.optimal
                );
            }
        }
        if !ratios_vs_vis.is_empty() {
            let mx = ratios_vs_vis.iter().cloned().fold(0.0, f64::max);
            println!(
                "HEVC / visgraph length: mean {:.5}, max {:.4}",
                mean(&ratios_vs_vis),
                mx
            );
            worst_list.sort_by(|a, b| b.0.total_cmp(&a.0));
            for (r, m, s) in worst_list.iter().take(worst) {
                println!(
                    "  worst {r:.4} {m} {:?} -> {:?} opt {}",
                    s.start, s.goal, s.optimal
                );
            }
        }
        println!(
            "HEVC fallbacks: {fallbacks} of {nq}; reopened records {reopened}; lattice build median {:.1} ms{}",
            median(&build_lat) * 1e3,
            if build_vis.is_empty() {
                String::new()
            } else {
                format!(
                    "; visgraph build median {:.1} ms, max {:.1} ms",
                    median(&build_vis) * 1e3,
                    build_vis.iter().cloned().fold(0.0, f64::max) * 1e3
                )
            }
        );
    }
}
