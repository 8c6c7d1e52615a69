//! Unit tests of HEVC: lattice exactness, JPS exactness against a brute-force
//! lattice Dijkstra, Δ-safety (certified check and independent sampling),
//! street queries against the octile optimum, errors, the turn penalty, 3D.

use super::*;
use crate::clearance::point_clearance;
use crate::error::Error;
use crate::los::{line_of_sight, point_valid_zero};
use crate::movingai::{parse_map, parse_scen};
use crate::search::astar::astar;
use crate::search::theta::{theta_star, Variant};
use crate::search::visgraph::{visgraph, VisGraph};
use crate::search::{Limits, Query, Workspace};
use std::collections::BinaryHeap;

use crate::testutil::{grid_from_rows as grid2, lcg};

fn random_grid<const D: usize>(shape: [usize; D], density: f64, seed: u64) -> Grid<D> {
    let mut s = seed;
    let n: usize = shape.iter().product();
    let occ = (0..n).map(|_| lcg(&mut s) < density).collect();
    Grid::new(occ, shape, 1.0, [0.0; D]).unwrap()
}

fn q<const D: usize>(start: [f64; D], goal: [f64; D], delta: f64) -> Query<D> {
    Query {
        start,
        goal,
        delta,
        limits: Limits::default(),
    }
}

/// Brute-force lattice Dijkstra with the JPS move rule (every bounding-box
/// node valid), from lattice point `s` to `t`; `None` if unreachable.
fn lattice_dijkstra<const D: usize>(lat: &Lattice<D>, s: [f64; D], t: [f64; D]) -> Option<f64> {
    let (si, ti) = (lat.id_of_point(&s)?, lat.id_of_point(&t)?);
    if !lat.is_valid(si) || !lat.is_valid(ti) {
        return None;
    }
    let n = 3usize.pow(D as u32);
    let offs: Vec<[i64; D]> = (0..n)
        .map(|mut k| {
            let mut o = [0i64; D];
            for x in o.iter_mut() {
                *x = (k % 3) as i64 - 1;
                k /= 3;
            }
            o
        })
        .filter(|o| o.iter().any(|&x| x != 0))
        .collect();
    let lin = |o: &[i64; D]| -> isize {
        (0..D)
            .map(|a| o[a] as isize * lat.pstrides[a] as isize)
            .sum()
    };
    let mut dist = vec![f64::INFINITY; lat.plen];
    #[derive(PartialEq)]
    struct E(f64, u32);
    impl Eq for E {}
    impl PartialOrd for E {
        fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
            Some(self.cmp(o))
        }
    }
    impl Ord for E {
        fn cmp(&self, o: &Self) -> std::cmp::Ordering {
            o.0.total_cmp(&self.0)
        }
    }
    let mut h = BinaryHeap::new();
    dist[si as usize] = 0.0;
    h.push(E(0.0, si));
    while let Some(E(d, u)) = h.pop() {
        if d > dist[u as usize] {
            continue;
        }
        if u == ti {
            return Some(d);
        }
        for o in &offs {
            let k = o.iter().filter(|&&x| x != 0).count();
            // bounding box
            let mut ok = true;
            for m in 1..(1u32 << D) {
                let mut b = [0i64; D];
                let mut skip = false;
                for a in 0..D {
                    if m >> a & 1 == 1 {
                        if o[a] == 0 {
                            skip = true;
                        }
                        b[a] = o[a];
                    }
                }
                if skip {
                    continue;
                }
                if !lat.is_valid((u as isize + lin(&b)) as u32) {
                    ok = false;
                    break;
                }
            }
            if !ok {
                continue;
            }
            let v = (u as isize + lin(o)) as u32;
            let nd = d + 0.5 * (k as f64).sqrt();
            if nd < dist[v as usize] {
                dist[v as usize] = nd;
                h.push(E(nd, v));
            }
        }
    }
    None
}

/// Independent check: dense samples along every segment are valid points
/// (Δ = 0) or have clearance ≥ Δ (Δ > 0).
fn sampled_safe<const D: usize>(g: &Grid<D>, path: &[[f64; D]], delta: f64) -> bool {
    for w in path.windows(2) {
        let len = dist(&w[0], &w[1]);
        let n = ((len * 16.0).ceil() as usize).max(1);
        for k in 0..=n {
            let t = k as f64 / n as f64;
            let mut x = [0.0; D];
            for a in 0..D {
                x[a] = w[0][a] + t * (w[1][a] - w[0][a]);
            }
            let ok = if delta > 0.0 {
                point_clearance(g, &x, f64::INFINITY).0 >= delta - 1e-9
            } else {
                point_valid_zero(g, &x)
            };
            if !ok {
                return false;
            }
        }
    }
    true
}

fn check_path<const D: usize>(g: &Grid<D>, qq: &Query<D>, p: &Plan<D>) {
    assert_eq!(p.path[0], qq.start);
    assert_eq!(*p.path.last().unwrap(), qq.goal);
    for w in p.path.windows(2) {
        assert!(
            line_of_sight(g, &w[0], &w[1], qq.delta),
            "segment {w:?} fails the certified check (Δ = {})",
            qq.delta
        );
    }
    assert!(
        sampled_safe(g, &p.path, qq.delta),
        "sampling finds a violation"
    );
}

#[test]
fn lattice_clearance_and_validity_are_exact() {
    for (seed, dens) in [(1u64, 0.1), (2, 0.3), (3, 0.5)] {
        let g = random_grid([9, 7], dens, seed);
        for delta in [0.0, 0.5, 0.75, 1.0, 1.3] {
            let lat = Lattice::build(&g, delta);
            for cx in 0..=18usize {
                for cy in 0..=14usize {
                    let u = [cx as f64 * 0.5, cy as f64 * 0.5];
                    let id = lat.id_of_point(&u).unwrap();
                    let exact = point_clearance(&g, &u, f64::INFINITY).0;
                    let d = lat.dval(id) as f64;
                    assert!(
                        d <= exact + 1e-12 && exact - d <= 1.0 / 256.0 + 1e-9,
                        "{u:?}"
                    );
                    let want = if delta > 0.0 {
                        exact >= delta
                    } else {
                        point_valid_zero(&g, &u)
                    };
                    assert_eq!(lat.is_valid(id), want, "{u:?} Δ={delta}");
                }
            }
        }
    }
    let g3 = random_grid([5, 4, 6], 0.2, 9);
    for delta in [0.0, 0.5, 0.8] {
        let lat = Lattice::build(&g3, delta);
        for cx in 0..=10usize {
            for cy in 0..=8usize {
                for cz in 0..=12usize {
                    let u = [cx as f64 * 0.5, cy as f64 * 0.5, cz as f64 * 0.5];
                    let id = lat.id_of_point(&u).unwrap();
                    let exact = point_clearance(&g3, &u, f64::INFINITY).0;
                    assert!(exact - lat.dval(id) as f64 <= 1.0 / 256.0 + 1e-9);
                    let want = if delta > 0.0 {
                        exact >= delta
                    } else {
                        point_valid_zero(&g3, &u)
                    };
                    assert_eq!(lat.is_valid(id), want, "{u:?} Δ={delta}");
                    // interior bit: the node and its 26 neighbours are valid
                    let mut all = true;
                    for o in 0..27usize {
                        let off = [
                            (o % 3) as i64 - 1,
                            (o / 3 % 3) as i64 - 1,
                            (o / 9) as i64 - 1,
                        ];
                        let n =
                            (0..3).fold(id as i64, |acc, a| acc + off[a] * lat.pstrides[a] as i64);
                        all &= lat.is_valid(n as u32);
                    }
                    assert_eq!(lat.is_interior(id), all);
                }
            }
        }
    }
}

/// HEVC with β = γ = λ = 0 is never longer than the lattice optimum (the JPS
/// exactness argument) and finds a path exactly when one exists (Δ = 0),
/// resp. whenever the lattice graph or A* has one (Δ > 0).
#[test]
fn never_longer_than_the_lattice_optimum_2d() {
    let mut ws = Workspace::new();
    let mut s = 77u64;
    let mut found = 0;
    for seed in 0..24u64 {
        let dens = [0.1, 0.2, 0.3, 0.4][seed as usize % 4];
        let g = random_grid([21, 17], dens, 100 + seed);
        for delta in [0.0, 0.5, 1.0] {
            let lat = Lattice::build(&g, delta);
            for _ in 0..12 {
                let a = [
                    (lcg(&mut s) * 42.0).floor() * 0.5,
                    (lcg(&mut s) * 34.0).floor() * 0.5,
                ];
                let b = [
                    (lcg(&mut s) * 42.0).floor() * 0.5,
                    (lcg(&mut s) * 34.0).floor() * 0.5,
                ];
                let ia = lat.id_of_point(&a).unwrap();
                let ib = lat.id_of_point(&b).unwrap();
                if !lat.is_valid(ia) || !lat.is_valid(ib) {
                    continue;
                }
                let qq = q(a, b, delta);
                let opt = lattice_dijkstra(&lat, a, b);
                let r = hevc(&g, &lat, &qq, &Weights::length_only(), &mut ws);
                match (&r, opt) {
                    (Ok(p), Some(o)) => {
                        found += 1;
                        check_path(&g, &qq, p);
                        assert!(
                            p.length() <= o + 1e-9,
                            "seed {seed} Δ {delta} {a:?}->{b:?}: {} > lattice {o}",
                            p.length()
                        );
                    }
                    (Ok(p), None) => {
                        assert!(delta > 0.0, "Δ = 0 path where the lattice has none");
                        check_path(&g, &qq, p);
                    }
                    (Err(Error::NoPath(_)), None) => {}
                    (e, o) => panic!("seed {seed} Δ {delta} {a:?}->{b:?}: {e:?} vs lattice {o:?}"),
                }
                // completeness against A* (cell centres)
                let (ca, cb) = (
                    [a[0].floor().min(20.0) + 0.5, a[1].floor().min(16.0) + 0.5],
                    [b[0].floor().min(20.0) + 0.5, b[1].floor().min(16.0) + 0.5],
                );
                let qc = q(ca, cb, delta);
                if let Ok(pa) = astar(&g, &qc, &mut ws) {
                    let ph = hevc(&g, &lat, &qc, &Weights::length_only(), &mut ws)
                        .expect("A* finds a path, HEVC must too");
                    check_path(&g, &qc, &ph);
                    assert!(ph.length() <= pa.length() + 1e-9 || delta > 0.0);
                }
            }
        }
    }
    assert!(found > 200, "too few reachable pairs: {found}");
}

#[test]
fn default_weights_are_safe_and_arbitrary_endpoints_work() {
    let mut ws = Workspace::new();
    let mut s = 5u64;
    for seed in 0..16u64 {
        let g = random_grid([19, 23], 0.25, 300 + seed);
        for delta in [0.0, 0.35, 0.8] {
            let lat = Lattice::build(&g, delta);
            for _ in 0..10 {
                let a = [lcg(&mut s) * 19.0, lcg(&mut s) * 23.0];
                let b = [lcg(&mut s) * 19.0, lcg(&mut s) * 23.0];
                let qq = q(a, b, delta);
                for w in [Weights::default(), Weights::length_only()] {
                    match hevc(&g, &lat, &qq, &w, &mut ws) {
                        Ok(p) => check_path(&g, &qq, &p),
                        Err(Error::InvalidInput(_)) => {
                            let ok = if delta > 0.0 {
                                point_clearance(&g, &a, delta).0 >= delta
                                    && point_clearance(&g, &b, delta).0 >= delta
                            } else {
                                point_valid_zero(&g, &a) && point_valid_zero(&g, &b)
                            };
                            assert!(!ok, "valid endpoints rejected");
                        }
                        Err(Error::NoPath(_)) => {
                            // then the cell-centre A* has no path either
                            let ca = [a[0].floor() + 0.5, a[1].floor() + 0.5];
                            let cb = [b[0].floor() + 0.5, b[1].floor() + 0.5];
                            let qc = q(ca, cb, delta);
                            if line_of_sight(&g, &a, &ca, delta)
                                && line_of_sight(&g, &b, &cb, delta)
                            {
                                assert!(astar(&g, &qc, &mut ws).is_err());
                            }
                        }
                        Err(e) => panic!("{e:?}"),
                    }
                }
            }
        }
    }
}

fn street(name: &str) -> (Grid<2>, Vec<crate::movingai::Scenario>) {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/data/movingai-street/");
    let g = parse_map(
        &std::fs::read_to_string(format!("{dir}{name}")).unwrap(),
        1.0,
    )
    .unwrap();
    let sc = parse_scen(&std::fs::read_to_string(format!("{dir}{name}.scen")).unwrap());
    (g, sc)
}

/// Real street queries: never longer than the octile optimum, never shorter
/// than the exact any-angle optimum, Δ-safe; the visibility graph is never
/// longer than Theta*.
#[test]
fn street_queries_against_the_optimum() {
    let mut ws = Workspace::new();
    for name in [
        "256/Berlin_0_256.map",
        "256/Denver_2_256.map",
        "256/Paris_1_256.map",
    ] {
        let (g, sc) = street(name);
        let lat = Lattice::build(&g, 0.0);
        let vg = VisGraph::build(&g);
        let step = sc.len() / 12;
        for s in sc.iter().step_by(step) {
            let qq = q(
                [s.start[0] as f64 + 0.5, s.start[1] as f64 + 0.5],
                [s.goal[0] as f64 + 0.5, s.goal[1] as f64 + 0.5],
                0.0,
            );
            for w in [Weights::length_only(), Weights::default()] {
                let p = hevc(&g, &lat, &qq, &w, &mut ws).unwrap();
                check_path(&g, &qq, &p);
                if w == Weights::length_only() {
                    assert!(
                        p.length() <= s.optimal + 1e-6,
                        "{name} {s:?}: {}",
                        p.length()
                    );
                }
                let v = visgraph(&g, &vg, &qq, &mut ws).unwrap();
                assert!(
                    v.length() <= p.length() + 1e-9,
                    "{name} {s:?}: vis {} > hevc {}",
                    v.length(),
                    p.length()
                );
            }
            let v = visgraph(&g, &vg, &qq, &mut ws).unwrap();
            check_path(&g, &qq, &v);
            let t = theta_star(&g, &qq, &mut ws, Variant::Eager).unwrap();
            assert!(v.length() <= t.length() + 1e-9);
        }
        // Δ = 1 on the same map
        let lat1 = Lattice::build(&g, 1.0);
        for s in sc.iter().step_by(step * 2) {
            let qq = q(
                [s.start[0] as f64 + 0.5, s.start[1] as f64 + 0.5],
                [s.goal[0] as f64 + 0.5, s.goal[1] as f64 + 0.5],
                1.0,
            );
            match (
                hevc(&g, &lat1, &qq, &Weights::default(), &mut ws),
                astar(&g, &qq, &mut ws),
            ) {
                (Ok(p), _) => check_path(&g, &qq, &p),
                (Err(_), Err(_)) => {}
                (Err(e), Ok(_)) => panic!("A* finds a Δ = 1 path, HEVC fails: {e:?}"),
            }
        }
    }
}

#[test]
fn errors() {
    let g = grid2(&["......", ".@@...", ".@@...", "......"]);
    let lat = Lattice::build(&g, 0.0);
    let lat1 = Lattice::build(&g, 0.5);
    let mut ws = Workspace::new();
    let w = Weights::default();
    let inv = |r: Result<Plan<2>>| matches!(r, Err(Error::InvalidInput(_)));
    // start inside an occupied cell / outside / NaN
    assert!(inv(hevc(
        &g,
        &lat,
        &q([1.5, 1.5], [5.5, 3.5], 0.0),
        &w,
        &mut ws
    )));
    assert!(inv(hevc(
        &g,
        &lat,
        &q([-0.5, 1.5], [5.5, 3.5], 0.0),
        &w,
        &mut ws
    )));
    assert!(inv(hevc(
        &g,
        &lat,
        &q([f64::NAN, 1.5], [5.5, 3.5], 0.0),
        &w,
        &mut ws
    )));
    // goal too close for the margin
    assert!(inv(hevc(
        &g,
        &lat1,
        &q([4.5, 0.5], [3.2, 1.5], 0.5),
        &w,
        &mut ws
    )));
    // lattice built for another Δ / grid
    assert!(inv(hevc(
        &g,
        &lat,
        &q([0.5, 0.5], [5.5, 3.5], 0.5),
        &w,
        &mut ws
    )));
    let g2 = grid2(&["......", "......", "......", "......"]);
    assert!(inv(hevc(
        &g2,
        &lat,
        &q([0.5, 0.5], [5.5, 3.5], 0.0),
        &w,
        &mut ws
    )));
    // bad weights
    let mut bw = w;
    bw.alpha = 0.0;
    assert!(inv(hevc(
        &g,
        &lat,
        &q([0.5, 0.5], [5.5, 3.5], 0.0),
        &bw,
        &mut ws
    )));
    bw = w;
    bw.beta = -1.0;
    assert!(inv(hevc(
        &g,
        &lat,
        &q([0.5, 0.5], [5.5, 3.5], 0.0),
        &bw,
        &mut ws
    )));
    // pinch point as start
    let gp = grid2(&["....", ".@..", "..@.", "...."]);
    let latp = Lattice::build(&gp, 0.0);
    assert!(inv(hevc(
        &gp,
        &latp,
        &q([2.0, 2.0], [0.5, 3.5], 0.0),
        &w,
        &mut ws
    )));
    // unreachable: a closed wall
    let gw = grid2(&["..@..", "..@..", "..@..", "..@.."]);
    let latw = Lattice::build(&gw, 0.0);
    let r = hevc(&gw, &latw, &q([0.5, 0.5], [4.5, 3.5], 0.0), &w, &mut ws);
    assert!(matches!(r, Err(Error::NoPath(_))), "{r:?}");
    // slipping through a pinch is not allowed
    let gs = grid2(&["..@..", "..@..", "...@.", "...@."]);
    let lats = Lattice::build(&gs, 0.0);
    let r = hevc(&gs, &lats, &q([0.5, 0.5], [4.5, 3.5], 0.0), &w, &mut ws);
    assert!(matches!(r, Err(Error::NoPath(_))), "{r:?}");
    // limits
    let mut occ = random_grid([60, 60], 0.2, 4).occupancy().to_vec();
    occ[0] = false;
    occ[60 * 60 - 1] = false;
    let big = Grid::new(occ, [60, 60], 1.0, [0.0, 0.0]).unwrap();
    let latb = Lattice::build(&big, 0.0);
    let mut lq = q([0.5, 0.5], [59.5, 59.5], 0.0);
    lq.limits.max_expansions = Some(1);
    match hevc(&big, &latb, &lq, &w, &mut ws) {
        Err(Error::LimitReached(_)) | Err(Error::NoPath(_)) => {}
        Err(e) => panic!("{e:?}"),
        Ok(p) => assert!(p.stats.expanded <= 1),
    }
}

/// Baffles force an S-shaped shortest route; an open channel above offers a
/// slightly longer route with fewer turns.
fn baffles() -> Grid<2> {
    let (w, h) = (30usize, 16usize);
    let mut rows = vec![vec![b'.'; w]; h];
    for (x, y0, y1) in [(10usize, 3usize, 12usize), (15, 6, 15), (20, 3, 12)] {
        for row in rows.iter_mut().take(y1 + 1).skip(y0) {
            row[x] = b'@';
        }
    }
    let rows: Vec<String> = rows
        .into_iter()
        .map(|r| String::from_utf8(r).unwrap())
        .collect();
    let refs: Vec<&str> = rows.iter().map(|s| s.as_str()).collect();
    grid2(&refs)
}

/// The turn penalty lowers the total turning on the same query.
#[test]
fn turn_penalty_smooths() {
    let g = baffles();
    let lat = Lattice::build(&g, 0.0);
    let mut ws = Workspace::new();
    let qq = q([2.5, 13.5], [27.5, 13.5], 0.0);
    let p0 = hevc(&g, &lat, &qq, &Weights::length_only(), &mut ws).unwrap();
    let mut smooth = Weights::length_only();
    smooth.gamma = 4.0;
    let p1 = hevc(&g, &lat, &qq, &smooth, &mut ws).unwrap();
    check_path(&g, &qq, &p1);
    let (t0, t1) = (turn_total(&p0.path), turn_total(&p1.path));
    eprintln!(
        "γ=0: {t0} {} {:?}\nγ=4: {t1} {} {:?}",
        p0.length(),
        p0.path,
        p1.length(),
        p1.path
    );
    assert!(t1 < t0 - 0.1, "γ did not lower the turning: {t0} -> {t1}");
    assert!(p1.length() > p0.length());
}

#[test]
fn three_d_against_the_lattice_optimum() {
    let mut ws = Workspace::new();
    let mut s = 3u64;
    let mut found = 0;
    for seed in 0..10u64 {
        let g = random_grid([7, 6, 8], [0.1, 0.25][seed as usize % 2], 500 + seed);
        for delta in [0.0, 0.5] {
            let lat = Lattice::build(&g, delta);
            for _ in 0..8 {
                let a = [
                    (lcg(&mut s) * 14.0).floor() * 0.5,
                    (lcg(&mut s) * 12.0).floor() * 0.5,
                    (lcg(&mut s) * 16.0).floor() * 0.5,
                ];
                let b = [
                    (lcg(&mut s) * 14.0).floor() * 0.5,
                    (lcg(&mut s) * 12.0).floor() * 0.5,
                    (lcg(&mut s) * 16.0).floor() * 0.5,
                ];
                let (ia, ib) = (lat.id_of_point(&a).unwrap(), lat.id_of_point(&b).unwrap());
                if !lat.is_valid(ia) || !lat.is_valid(ib) {
                    continue;
                }
                let qq = q(a, b, delta);
                let opt = lattice_dijkstra(&lat, a, b);
                match (hevc(&g, &lat, &qq, &Weights::length_only(), &mut ws), opt) {
                    (Ok(p), Some(o)) => {
                        found += 1;
                        check_path(&g, &qq, &p);
                        assert!(
                            p.length() <= o + 1e-9,
                            "3D {a:?}->{b:?}: {} > {o}",
                            p.length()
                        );
                        let pd = hevc(&g, &lat, &qq, &Weights::default(), &mut ws).unwrap();
                        check_path(&g, &qq, &pd);
                    }
                    (Ok(p), None) => {
                        assert!(delta > 0.0);
                        check_path(&g, &qq, &p);
                    }
                    (Err(Error::NoPath(_)), None) => {}
                    (e, o) => panic!("3D {a:?}->{b:?} Δ {delta}: {e:?} vs {o:?}"),
                }
            }
        }
    }
    assert!(found > 40, "{found}");
}

/// The visibility graph is the exact optimum on hand-made maps.
#[test]
fn visgraph_hand_made() {
    let mut ws = Workspace::new();
    // one block: around its corner
    let g = grid2(&["......", "..@@..", "..@@..", "......"]);
    let vg = VisGraph::build(&g);
    let p = visgraph(&g, &vg, &q([0.5, 2.5], [5.5, 1.5], 0.0), &mut ws).unwrap();
    // (0.5,2.5) -> corner (2,3)? no: around the bottom (y = 3): via (2,3),(4,3)
    let want =
        (1.5f64.powi(2) + 0.5f64.powi(2)).sqrt() + 2.0 + (1.5f64.powi(2) + 1.5f64.powi(2)).sqrt();
    let alt =
        (1.5f64.powi(2) + 1.5f64.powi(2)).sqrt() + 2.0 + (1.5f64.powi(2) + 0.5f64.powi(2)).sqrt();
    assert!(
        (p.length() - want.min(alt)).abs() < 1e-9,
        "{:?} {}",
        p.path,
        p.length()
    );
    check_path(&g, &q([0.5, 2.5], [5.5, 1.5], 0.0), &p);
    // a wall with a gap: straight through when aligned
    let g = grid2(&["...@...", "...@...", ".......", "...@...", "...@..."]);
    let vg = VisGraph::build(&g);
    let p = visgraph(&g, &vg, &q([0.5, 2.5], [6.5, 2.5], 0.0), &mut ws).unwrap();
    assert_eq!(p.path.len(), 2);
    assert!((p.length() - 6.0).abs() < 1e-12);
    // diagonal through the gap is visible
    let p = visgraph(&g, &vg, &q([0.5, 0.5], [6.5, 4.5], 0.0), &mut ws).unwrap();
    assert_eq!(p.path.len(), 2);
    // top to top: down through the gap, bending at its corners (3,2) and (4,2)
    let p = visgraph(&g, &vg, &q([0.5, 0.5], [6.5, 0.5], 0.0), &mut ws).unwrap();
    let want = 2.0 * (2.5f64.powi(2) + 1.5f64.powi(2)).sqrt() + 1.0;
    assert!((p.length() - want).abs() < 1e-9, "{:?}", p.path);
    assert_eq!(p.path, vec![[0.5, 0.5], [3.0, 2.0], [4.0, 2.0], [6.5, 0.5]]);
    // a pinch cannot be crossed
    let g = grid2(&["..@..", "..@..", "...@.", "...@."]);
    let vg = VisGraph::build(&g);
    assert!(matches!(
        visgraph(&g, &vg, &q([0.5, 0.5], [4.5, 3.5], 0.0), &mut ws),
        Err(Error::NoPath(_))
    ));
    // Δ > 0 is rejected
    assert!(matches!(
        visgraph(&g, &vg, &q([0.5, 0.5], [4.5, 3.5], 0.5), &mut ws),
        Err(Error::InvalidInput(_))
    ));
    // random maps: never longer than Theta*, never shorter than HEVC's valid paths allow
    let mut s = 1u64;
    for seed in 0..12u64 {
        let g = random_grid([17, 15], 0.25, 900 + seed);
        let vg = VisGraph::build(&g);
        let lat = Lattice::build(&g, 0.0);
        for _ in 0..10 {
            let a = [
                (lcg(&mut s) * 17.0).floor() + 0.5,
                (lcg(&mut s) * 15.0).floor() + 0.5,
            ];
            let b = [
                (lcg(&mut s) * 17.0).floor() + 0.5,
                (lcg(&mut s) * 15.0).floor() + 0.5,
            ];
            let qq = q(a, b, 0.0);
            let (Ok(v), Ok(t)) = (
                visgraph(&g, &vg, &qq, &mut ws),
                theta_star(&g, &qq, &mut ws, Variant::Eager),
            ) else {
                assert!(hevc(&g, &lat, &qq, &Weights::length_only(), &mut ws).is_err());
                continue;
            };
            check_path(&g, &qq, &v);
            assert!(v.length() <= t.length() + 1e-9);
            let h = hevc(&g, &lat, &qq, &Weights::length_only(), &mut ws).unwrap();
            assert!(v.length() <= h.length() + 1e-9);
        }
    }
}

/// The search checks shortcuts from either end; the certified line of sight
/// must not depend on the direction.
#[test]
fn line_of_sight_is_symmetric() {
    let mut s = 21u64;
    for seed in 0..20u64 {
        let g = random_grid([13, 11], 0.3, 700 + seed);
        for _ in 0..300 {
            let lattice = lcg(&mut s) < 0.7;
            let mut pt = || {
                let (x, y) = (lcg(&mut s) * 13.0, lcg(&mut s) * 11.0);
                if lattice {
                    [(x * 2.0).floor() * 0.5, (y * 2.0).floor() * 0.5]
                } else {
                    [x, y]
                }
            };
            let (a, b) = (pt(), pt());
            for delta in [0.0, 0.5, 1.0] {
                assert_eq!(
                    line_of_sight(&g, &a, &b, delta),
                    line_of_sight(&g, &b, &a, delta),
                    "{a:?} {b:?} Δ={delta}"
                );
            }
        }
    }
}

#[test]
fn lattice_and_visgraph_are_send_and_sync() {
    fn assert_send_sync<T: Send + Sync>() {}
    assert_send_sync::<Lattice<2>>();
    assert_send_sync::<Lattice<3>>();
    assert_send_sync::<VisGraph>();
}

/// At Δ > 0 a diagonal lattice move can be safe although both its side
/// nodes are not: the jump search then misses the passage and the complete
/// fallback must find (and certify) it. Cases found on random grids.
#[test]
fn fallback_finds_diagonal_squeezes() {
    let mut ws = Workspace::new();
    for (seed, delta, a, b) in [
        (5362u64, 0.6, [3.0, 4.0], [7.0, 4.0]),
        (5610, 0.6, [2.0, 1.0], [5.5, 6.0]),
        (5863, 0.7, [6.0, 1.0], [4.5, 5.5]),
    ] {
        let g = random_grid([9, 9], 0.35, seed);
        let lat = Lattice::build(&g, delta);
        assert_eq!(
            lattice_dijkstra(&lat, a, b),
            None,
            "the jump graph has no path"
        );
        let qq = q(a, b, delta);
        for w in [Weights::length_only(), Weights::default()] {
            let (p, r) = hevc_report(&g, &lat, &qq, &w, &mut ws).unwrap();
            assert!(r.fallback);
            check_path(&g, &qq, &p);
        }
    }
}
