//! One length-only HEVC query with its report: `exact_one MAP SX SY GX GY DELTA`.
use hevc_otpa::movingai::parse_map;
use hevc_otpa::search::hevc::{hevc_report, Lattice, Weights};
use hevc_otpa::search::{Query, Workspace};
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let g = parse_map(&std::fs::read_to_string(&a[1]).unwrap(), 1.0).unwrap();
    let v: Vec<f64> = a[2..7].iter().map(|s| s.parse().unwrap()).collect();
    let q = Query {
        start: [v[0] + 0.5, v[1] + 0.5],
        goal: [v[2] + 0.5, v[3] + 0.5],
        delta: v[4],
        limits: Default::default(),
    };
    let lat = Lattice::build(&g, v[4]);
    let (p, rep) =
        hevc_report(&g, &lat, &q, &Weights::length_only(), &mut Workspace::new()).unwrap();
    println!("length {} waypoints {} {rep:?}", p.length(), p.path.len());
}
