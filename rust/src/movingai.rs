//! MovingAI benchmark files (`.map`, `.scen`), for tests and benches.
//!
//! MovingAI cell (x, y) — column x, row y — is grid cell `[x, y]`.

use crate::error::{invalid, Result};
use crate::grid::Grid;

/// Parses a `.map` text into a 2D grid with the given resolution, origin 0.
pub fn parse_map(text: &str, resolution: f64) -> Result<Grid<2>> {
    let mut lines = text.lines();
    let (mut w, mut h) = (0usize, 0usize);
    for line in lines.by_ref() {
        let mut it = line.split_whitespace();
        match (it.next(), it.next()) {
            (Some("height"), Some(v)) => h = v.parse().map_err(|_| invalid("bad map height"))?,
            (Some("width"), Some(v)) => w = v.parse().map_err(|_| invalid("bad map width"))?,
            (Some("map"), None) => break,
            _ => {}
        }
    }
    let mut occ = vec![false; w * h];
    let mut rows = 0;
    for (y, line) in lines.take(h).enumerate() {
        let bytes = line.as_bytes();
        if bytes.len() < w {
            return Err(invalid(format!(
                "map row {y} has {} < {w} characters",
                bytes.len()
            )));
        }
        for x in 0..w {
            occ[x * h + y] = matches!(bytes[x], b'@' | b'O' | b'T' | b'W');
        }
        rows += 1;
    }
    if rows != h {
        return Err(invalid(format!("map has {rows} rows, header says {h}")));
    }
    Grid::new(occ, [w, h], resolution, [0.0, 0.0])
}

/// One `.scen` query: start and goal cells and the optimal octile length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scenario {
    /// Difficulty bucket.
    pub bucket: u32,
    /// Start cell (x, y).
    pub start: [usize; 2],
    /// Goal cell (x, y).
    pub goal: [usize; 2],
    /// Optimal 8-connected length without corner cutting, cells.
    pub optimal: f64,
}

/// Parses a `.scen` text.
pub fn parse_scen(text: &str) -> Vec<Scenario> {
    text.lines()
        .skip(1)
        .filter_map(|line| {
            let f: Vec<&str> = line.split('\t').collect();
            if f.len() < 9 {
                return None;
            }
            let n = |i: usize| f[i].parse::<usize>().ok();
            Some(Scenario {
                bucket: f[0].parse().ok()?,
                start: [n(4)?, n(5)?],
                goal: [n(6)?, n(7)?],
                optimal: f[8].parse().ok()?,
            })
        })
        .collect()
}
