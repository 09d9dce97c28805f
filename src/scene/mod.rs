//! Scenarios: assembled experiments on the tissue engine that run headless,
//! such as the clamped-patch probe indentation that reproduces the seed
//! paper's rig and is checked against the axisymmetric solver, and the
//! spleen probed by instruments.

pub mod patch;
pub mod spleen;
