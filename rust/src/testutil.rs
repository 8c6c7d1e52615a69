//! Helpers shared by the unit tests of several modules.

use crate::grid::Grid;

/// A 64-bit LCG step → uniform in [0, 1): seeded, dependency-free test data.
pub fn lcg(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*state >> 11) as f64) / ((1u64 << 53) as f64)
}

/// A 2D grid of 1 m cells drawn as rows of text: `rows[y]` runs over x and
/// `@` marks an occupied cell (so `occupied[x, y]`).
pub fn grid_from_rows(rows: &[&str]) -> Grid<2> {
    let h = rows.len();
    let w = rows[0].len();
    let mut occ = vec![false; w * h];
    for (y, r) in rows.iter().enumerate() {
        for (x, ch) in r.chars().enumerate() {
            occ[x * h + y] = ch == '@';
        }
    }
    Grid::new(occ, [w, h], 1.0, [0.0, 0.0]).unwrap()
}
