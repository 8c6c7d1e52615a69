//! Unit tests of HEVC.
