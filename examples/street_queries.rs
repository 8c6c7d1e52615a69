//! Runs the 100 longest queries of a 512 street map with one planner and
//! prints the total expansions: `cargo run --release --example street_queries -- astar`.
//! (Profiling aid; the benchmarks proper are in `benches/`.)
use hevc_otpa::movingai::{parse_map, parse_scen};
use hevc_otpa::search::{astar::astar, theta::theta_star, theta::Variant, Query, Workspace};

fn main() {
    let method = std::env::args().nth(1).unwrap_or_else(|| "astar".into());
    let reps: usize = std::env::args()
        .nth(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(3);
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/data/movingai-street/512/");
    let g = parse_map(
        &std::fs::read_to_string(format!("{dir}Berlin_0_512.map")).unwrap(),
        1.0,
    )
    .unwrap();
    let mut sc =
        parse_scen(&std::fs::read_to_string(format!("{dir}Berlin_0_512.map.scen")).unwrap());
    sc.sort_by(|a, b| b.optimal.total_cmp(&a.optimal));
    let mut ws = Workspace::new();
    let mut total = 0;
    let t = std::time::Instant::now();
    for _ in 0..reps {
        for s in sc.iter().take(100) {
            let q = Query {
                start: [s.start[0] as f64 + 0.5, s.start[1] as f64 + 0.5],
                goal: [s.goal[0] as f64 + 0.5, s.goal[1] as f64 + 0.5],
                delta: 0.0,
                limits: Default::default(),
            };
            let p = match method.as_str() {
                "astar" => astar(&g, &q, &mut ws),
                "theta" => theta_star(&g, &q, &mut ws, Variant::Eager),
                _ => theta_star(&g, &q, &mut ws, Variant::Lazy),
            }
            .unwrap();
            total += p.stats.expanded;
        }
    }
    println!(
        "{method}: {total} expansions, {:.2} ms/query wall",
        t.elapsed().as_secs_f64() * 1e3 / (reps * 100) as f64
    );
}
