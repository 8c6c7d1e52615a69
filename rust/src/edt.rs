//! Exact Euclidean distance transform (placeholder until the real module lands).
use crate::error::{invalid, Result};
/// EDT placeholder.
pub fn edt(_occupied: &[bool], _shape: &[usize], _sampling: &[f64]) -> Result<Vec<f64>> {
    Err(invalid("edt is not built yet"))
}
