//! Compares A*, Theta*, Lazy Theta*, HEVC (and, at Δ = 0, the exact
//! visibility graph) on MovingAI street queries, interleaved per query, in
//! one run: expansions, runtime (means, medians, per-query ratio
//! distribution), lengths against A*, Theta*, the octile optimum and the
//! visibility-graph optimum, turning, clearance.
//!
//! `cargo run --release --example hevc_probe -- [options]`
//!
//! * `--dir DIR`       map directory (default data/movingai-street/512)
//! * `--per-map N`     queries per map (default 40), evenly spaced over the
//!   `.scen` file (which is sorted by difficulty bucket), deterministic
//! * `--all`           every scenario line (overrides --per-map)
//! * `--maps K`, `--filter STR`, `--query sx,sy,gx,gy`  restrict maps/queries
//! * `--delta D`       margin in cells (default 0; repeatable)
//! * `--methods a,b`   subset of astar, theta*, lazy-theta*, hevc,
//!   hevc(b=g=l=0), visgraph
//! * `--no-theta`, `--no-vis`  skip Theta*/Lazy Theta* (slow), the visgraph
//! * `--weights a,b,g,l,band`  HEVC weights (default `Weights::default()`)
//! * `--zero`          also HEVC with β = γ = λ = 0
//! * `--reps N`        time every query N times, methods interleaved; the
//!   per-query runtime is the median (the first query also warms caches)
//! * `--check`         certify every returned segment again (line of sight)
//! * `--clearance`     exact minimum clearance and in-band share per method
//! * `--worst N`, `--show R`  list the worst cases
//! * `--3d N BOXES QUERIES DELTA [a,b,g,l,band]`  3D mode: an N³ grid with
//!   random boxes, A* vs HEVC (`PROBE_THETA3D=1` adds Theta*)
//!
//! `PROBE_VERBOSE=1` prints every timed run.

use std::time::Instant;

use hevc_otpa::clearance::{point_clearance, segment_clearance};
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
    gen: Vec<f64>,
    los: Vec<f64>,
    minclr: Vec<f64>,
    inband: Vec<f64>,
}

/// Exact minimum clearance along a path and the fraction of its length
/// (sampled every 0.25 cell) with D < Δ + 1.
fn clearance_stats(g: &Grid<2>, path: &[[f64; 2]], delta: f64) -> (f64, f64) {
    let mut mn = f64::INFINITY;
    let (mut inb, mut tot) = (0.0, 0.0);
    for w in path.windows(2) {
        mn = mn.min(segment_clearance(g, &w[0], &w[1]));
        let len = ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt();
        let n = ((len * 4.0).ceil() as usize).max(1);
        for k in 0..n {
            let t = (k as f64 + 0.5) / n as f64;
            let x = [
                w[0][0] + t * (w[1][0] - w[0][0]),
                w[0][1] + t * (w[1][1] - w[0][1]),
            ];
            if point_clearance(g, &x, delta + 1.0).0 < delta + 1.0 {
                inb += len / n as f64;
            }
            tot += len / n as f64;
        }
    }
    (mn, if tot > 0.0 { inb / tot } else { 0.0 })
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

/// 3D mode: `--3d N BOXES QUERIES DELTA`: an N³ grid with random boxes.
fn run_3d(args: &[String]) {
    let n: usize = args[0].parse().unwrap();
    let nbox: usize = args[1].parse().unwrap();
    let nq: usize = args[2].parse().unwrap();
    let delta: f64 = args[3].parse().unwrap();
    let mut s = 12345u64;
    let mut rnd = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64) / ((1u64 << 53) as f64)
    };
    let mut occ = vec![false; n * n * n];
    for _ in 0..nbox {
        let sz = [
            (rnd() * n as f64 * 0.25) as usize + 1,
            (rnd() * n as f64 * 0.25) as usize + 1,
            (rnd() * n as f64 * 0.25) as usize + 1,
        ];
        let lo = [
            (rnd() * (n - sz[0]) as f64) as usize,
            (rnd() * (n - sz[1]) as f64) as usize,
            (rnd() * (n - sz[2]) as f64) as usize,
        ];
        for x in lo[0]..lo[0] + sz[0] {
            for y in lo[1]..lo[1] + sz[1] {
                for z in lo[2]..lo[2] + sz[2] {
                    occ[(x * n + y) * n + z] = true;
                }
            }
        }
    }
    let g: Grid<3> = Grid::new(occ, [n, n, n], 1.0, [0.0; 3]).unwrap();
    let t = Instant::now();
    let lat = Lattice::build(&g, delta);
    println!(
        "3D {n}^3, {nbox} boxes ({:.1}% occupied), delta {delta}: lattice build {:.0} ms ({} valid nodes)",
        100.0 * g.n_occupied() as f64 / g.len() as f64,
        t.elapsed().as_secs_f64() * 1e3,
        lat.n_valid()
    );
    let mut ws = Workspace::new();
    let w = if args.len() > 4 {
        let v: Vec<f64> = args[4].split(',').map(|s| s.parse().unwrap()).collect();
        Weights {
            alpha: v[0],
            beta: v[1],
            gamma: v[2],
            lam: v[3],
            band: v[4],
        }
    } else {
        Weights::default()
    };
    let (mut ta, mut th, mut ea, mut eh, mut la, mut lh, mut k) =
        (Vec::new(), Vec::new(), 0.0, 0.0, 0.0, 0.0, 0);
    let mut fails = (0, 0);
    let mut fb = 0;
    let (mut tt, mut tl, mut ltt, mut et) = (Vec::new(), Vec::new(), 0.0, 0.0);
    while k < nq {
        let a = [rnd() * n as f64, rnd() * n as f64, rnd() * n as f64];
        let b = [rnd() * n as f64, rnd() * n as f64, rnd() * n as f64];
        let c = |p: [f64; 3]| [p[0].floor() + 0.5, p[1].floor() + 0.5, p[2].floor() + 0.5];
        let q = Query {
            start: c(a),
            goal: c(b),
            delta,
            limits: Default::default(),
        };
        let ra = astar(&g, &q, &mut ws);
        if matches!(ra, Err(hevc_otpa::Error::InvalidInput(_))) {
            continue;
        }
        k += 1;
        let rh = hevc_report(&g, &lat, &q, &w, &mut ws);
        if std::env::var("PROBE_THETA3D").is_ok() {
            if let (Ok(t), Ok(l)) = (
                theta_star(&g, &q, &mut ws, Variant::Eager),
                theta_star(&g, &q, &mut ws, Variant::Lazy),
            ) {
                tt.push(t.stats.runtime_s);
                tl.push(l.stats.runtime_s);
                ltt += t.length();
                et += t.stats.expanded as f64;
            }
        }
        match (&ra, &rh) {
            (Ok(pa), Ok((ph, rep))) => {
                for sg in ph.path.windows(2) {
                    assert!(line_of_sight(&g, &sg[0], &sg[1], delta));
                }
                ta.push(pa.stats.runtime_s);
                th.push(ph.stats.runtime_s);
                ea += pa.stats.expanded as f64;
                eh += ph.stats.expanded as f64;
                la += pa.length();
                lh += ph.length();
                if rep.fallback {
                    fb += 1;
                }
            }
            (Ok(_), Err(e)) => panic!("A* found a path, HEVC failed: {e:?}"),
            (Err(_), Ok(_)) => fails.0 += 1,
            (Err(_), Err(_)) => fails.1 += 1,
        }
    }
    if !tt.is_empty() {
        println!(
            "  theta* {:.2} ms mean ({:.2} median), {:.0} exp, length {:.1}/query; lazy-theta* {:.2} ms mean",
            mean(&tt) * 1e3,
            median(&tt) * 1e3,
            et / tt.len() as f64,
            ltt / tt.len() as f64,
            mean(&tl) * 1e3
        );
        println!("  hevc length/query {:.1}", lh / ta.len() as f64);
    }
    println!(
        "  {} paths: A* {:.2} ms mean ({:.2} median), {:.0} exp; HEVC {:.2} ms mean ({:.2} median), {:.0} exp; length HEVC/A* {:.4}; fallbacks {fb}; only HEVC {}, neither {}",
        ta.len(),
        mean(&ta) * 1e3,
        median(&ta) * 1e3,
        ea / ta.len() as f64,
        mean(&th) * 1e3,
        median(&th) * 1e3,
        eh / ta.len() as f64,
        lh / la,
        fails.0,
        fails.1
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() > 1 && args[1] == "--3d" {
        run_3d(&args[2..]);
        return;
    }
    let mut dir = concat!(env!("CARGO_MANIFEST_DIR"), "/data/movingai-street/512").to_string();
    let mut per_map = 40usize;
    let mut maps_limit = usize::MAX;
    let mut deltas: Vec<f64> = Vec::new();
    let mut all = false;
    let mut theta = true;
    let mut vis = true;
    let mut zero = false;
    let mut check = false;
    let mut clr = false;
    let mut worst = 0usize;
    let mut show = 0.0f64;
    let mut only: Option<Vec<String>> = None;
    let mut reps = 1usize;
    let mut filter: Option<String> = None;
    let mut only_q: Option<[usize; 4]> = None;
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
            "--methods" => {
                only = Some(args[i + 1].split(',').map(|s| s.to_string()).collect());
                i += 1
            }
            "--query" => {
                let v: Vec<usize> = args[i + 1].split(',').map(|s| s.parse().unwrap()).collect();
                only_q = Some([v[0], v[1], v[2], v[3]]);
                i += 1
            }
            "--filter" => {
                filter = Some(args[i + 1].clone());
                i += 1
            }
            "--reps" => {
                reps = args[i + 1].parse().unwrap();
                i += 1
            }
            "--all" => all = true,
            "--no-theta" => theta = false,
            "--no-vis" => vis = false,
            "--zero" => zero = true,
            "--check" => check = true,
            "--clearance" => clr = true,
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
    if let Some(f) = &filter {
        maps.retain(|m| m.contains(f.as_str()));
    }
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
        if let Some(o) = &only {
            names.retain(|n| o.contains(n));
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
        let mut slow = Vec::new();
        let mut astar_only = 0usize;
        let mut turn_cmp = [0usize; 3];
        // per length class: (hevc time, astar time) pairs
        let mut by_len: Vec<Vec<(f64, f64, f64, f64)>> = vec![Vec::new(); 5];
        let mut worst_list: Vec<(f64, String, Scenario)> = Vec::new();
        for mp in &maps {
            let g: Grid<2> = parse_map(&std::fs::read_to_string(mp).unwrap(), 1.0).unwrap();
            let sc = parse_scen(&std::fs::read_to_string(format!("{mp}.scen")).unwrap());
            let mut qs = if all {
                sc.clone()
            } else {
                sample(&sc, per_map)
            };
            if let Some(o) = only_q {
                qs = sc
                    .iter()
                    .filter(|s| s.start == [o[0], o[1]] && s.goal == [o[2], o[3]])
                    .cloned()
                    .collect();
            }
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
            // warm-up: per-grid lazy caches (A*'s move masks) and scratch memory
            if let Some(s) = qs.iter().max_by(|a, b| a.optimal.total_cmp(&b.optimal)) {
                let q = Query {
                    start: [s.start[0] as f64 + 0.5, s.start[1] as f64 + 0.5],
                    goal: [s.goal[0] as f64 + 0.5, s.goal[1] as f64 + 0.5],
                    delta,
                    limits: Default::default(),
                };
                let _ = astar(&g, &q, &mut ws);
                let _ = hevc_report(&g, &lat, &q, &w, &mut ws);
                if theta {
                    let _ = theta_star(&g, &q, &mut ws, Variant::Eager);
                }
            }
            for s in &qs {
                let q = Query {
                    start: [s.start[0] as f64 + 0.5, s.start[1] as f64 + 0.5],
                    goal: [s.goal[0] as f64 + 0.5, s.goal[1] as f64 + 0.5],
                    delta,
                    limits: Default::default(),
                };
                nq += 1;
                let mut res: Vec<Option<(Plan<2>, f64)>> = vec![None; names.len()];
                let mut times: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
                // interleaved repetitions; the per-query runtime is the median
                for rep in 0..reps {
                    for (k, name) in names.iter().enumerate() {
                        let t = Instant::now();
                        let r = match name.as_str() {
                            "astar" => astar(&g, &q, &mut ws),
                            "theta*" => theta_star(&g, &q, &mut ws, Variant::Eager),
                            "lazy-theta*" => theta_star(&g, &q, &mut ws, Variant::Lazy),
                            "hevc" => hevc_report(&g, &lat, &q, &w, &mut ws).map(|(p, r)| {
                                if rep == 0 && r.fallback {
                                    fallbacks += 1;
                                }
                                if rep == 0 {
                                    reopened += r.dir_reexpansions;
                                }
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
                        if let Ok(p) = &r {
                            times[k].push(p.stats.runtime_s);
                            if std::env::var("PROBE_VERBOSE").is_ok() {
                                println!("  {name} rep {rep}: {:.4} ms", p.stats.runtime_s * 1e3);
                            }
                        }
                        if rep == 0 {
                            res[k] = r.ok().map(|p| (p, el));
                        }
                    }
                }
                for (k, r) in res.iter_mut().enumerate() {
                    if let Some((p, _)) = r {
                        p.stats.runtime_s = median(&times[k]);
                    }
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
                if let (Some(ai), Some(hi2)) = (
                    names.iter().position(|n| n == "astar"),
                    names.iter().position(|n| n == "hevc"),
                ) {
                    if res[ai].is_some() && res[hi2].is_none() {
                        astar_only += 1;
                        println!(
                            "  A* found a path, HEVC did not: {short} {:?}->{:?}",
                            s.start, s.goal
                        );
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
                    acc[k].gen.push(p.stats.generated as f64);
                    acc[k].los.push(p.stats.los_checks as f64);
                    if clr {
                        let (mn, ib) = clearance_stats(&g, &p.path, delta);
                        acc[k].minclr.push(mn);
                        acc[k].inband.push(ib);
                    }
                }
                if names.len() < 2 {
                    continue;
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
                slow.push((
                    res[hi].as_ref().unwrap().0.stats.runtime_s
                        / res[0].as_ref().unwrap().0.stats.runtime_s,
                    short.clone(),
                    *s,
                    res[hi].as_ref().unwrap().0.stats,
                    res[0].as_ref().unwrap().0.stats,
                ));
                by_len[cls].push((
                    res[hi].as_ref().unwrap().0.stats.runtime_s,
                    res[0].as_ref().unwrap().0.stats.runtime_s,
                    res[hi].as_ref().unwrap().0.stats.expanded as f64,
                    res[0].as_ref().unwrap().0.stats.expanded as f64,
                ));
                if delta == 0.0 && s.optimal > 0.0 {
                    opt_ratio.push(hl / s.optimal);
                    if hl > s.optimal + 1e-6 {
                        above_opt.push((short.clone(), *s, hl));
                    }
                    if let Some(zi) = names.iter().position(|n| n == "hevc(b=g=l=0)") {
                        let t1 = turn_total(&res[hi].as_ref().unwrap().0.path);
                        let t0 = turn_total(&res[zi].as_ref().unwrap().0.path);
                        if t1 < t0 - 1e-9 {
                            turn_cmp[0] += 1;
                        } else if t1 > t0 + 1e-9 {
                            turn_cmp[2] += 1;
                        } else {
                            turn_cmp[1] += 1;
                        }
                        if s.optimal > 0.0 {
                            opt_ratio0.push(res[zi].as_ref().unwrap().0.length() / s.optimal);
                        }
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
        let _ = "gen.mean los.mean";
        for a in &acc {
            println!(
                "{:<16} {:>6} {:>10.1} {:>10.1} {:>10.3} {:>10.3} {:>10.2} {:>10.3}  gen {:>9.1} los {:>9.1}",
                a.name,
                a.fails,
                mean(&a.exp),
                median(&a.exp),
                mean(&a.time) * 1e3,
                median(&a.time) * 1e3,
                mean(&a.len),
                mean(&a.turn),
                mean(&a.gen),
                mean(&a.los)
            );
        }
        if clr {
            for a in &acc {
                println!(
                    "  {:<16} min clearance mean {:.3} cells, fraction of length within Δ+1: {:.3}",
                    a.name,
                    mean(&a.minclr),
                    mean(&a.inband)
                );
            }
        }
        if names.len() < 2 {
            continue;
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
        slow.sort_by(|a, b| b.0.total_cmp(&a.0));
        if !slow.is_empty() {
            let n = slow.len() as f64;
            let above = slow.iter().filter(|x| x.0 > 1.0).count() as f64;
            let q = |f: f64| slow[((1.0 - f) * (n - 1.0)) as usize].0;
            let fast_astar: Vec<f64> = slow
                .iter()
                .filter(|x| x.0 > 1.0)
                .map(|x| x.4.runtime_s * 1e3)
                .collect();
            println!(
                "  per-query runtime ratio HEVC/A*: p10 {:.3} p25 {:.3} p50 {:.3} p75 {:.3} p90 {:.3}; {:.1}% of queries above 1 (their A* median {:.3} ms)",
                q(0.10), q(0.25), q(0.5), q(0.75), q(0.9), 100.0 * above / n, median(&fast_astar)
            );
        }
        for (r, m, s, h, a) in slow.iter().take(worst) {
            println!(
                "  slowest {r:.2} {m} {:?}->{:?} opt {:.1}: hevc {:?} | astar {:?}",
                s.start, s.goal, s.optimal, h, a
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
        println!("queries where A* found a path and HEVC did not: {astar_only}");
        if turn_cmp.iter().sum::<usize>() > 0 {
            println!(
                "turn_total of HEVC (these weights) vs HEVC(b=g=l=0), per query: lower {}, equal {}, higher {}",
                turn_cmp[0], turn_cmp[1], turn_cmp[2]
            );
        }
        println!(
            "HEVC fallbacks: {fallbacks} of {nq}; direction re-expansions {reopened}; lattice build median {:.1} ms{}",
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
