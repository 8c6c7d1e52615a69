//! Exact any-angle shortest paths (Δ = 0, 2D) by a visibility graph (being written).
