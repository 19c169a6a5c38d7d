//! Measurements computed from the state of the last step (SPEC §4).

pub mod stress_bin;

pub use stress_bin::StressSample;
