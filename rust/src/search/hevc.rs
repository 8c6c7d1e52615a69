//! HEVC: the paper's hybrid-expansion planner (being written).
