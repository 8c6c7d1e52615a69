//! `hevc_otpa` core: exact distance transforms, certified clearance and
//! any-angle grid search for the HEVC-OTPA planner.
//!
//! Conventions (see `DESIGN.md`): a grid of `shape` cells with side
//! `resolution` (metres) and world `origin`; the obstacle set O is the union
//! of the closed occupied cells plus everything outside the grid. Internally
//! every geometric query works in *cell units* (`u = (x - origin) /
//! resolution`), where cell `i` spans `[i, i + 1]` and the hybrid lattice
//! nodes (corners, edge midpoints, centres) are exact half-integers.
//!
//! The crate knows nothing of Python; `python` (feature `python`) is the only
//! module that does.
#![deny(missing_docs)]
// Geometry loops index several `[f64; D]` arrays by axis; iterators would obscure them.
#![allow(clippy::needless_range_loop)]

pub mod arm;
pub mod certify;
pub mod clearance;
pub mod edt;
pub mod error;
pub mod exact;
pub mod grid;
pub mod los;
pub mod movingai;
pub mod raster;
pub mod search;
#[cfg(test)]
mod testutil;

#[cfg(feature = "python")]
mod python;

pub use error::{Error, Result};
pub use grid::Grid;
