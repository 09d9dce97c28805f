//! Scenarios: assembled experiments on the tissue engine that run headless,
//! such as the clamped-patch probe indentation that reproduces the seed
//! paper's rig and is checked against the axisymmetric solver, and the
//! spleen probed by instruments; [`rapier_patch`] runs the same patch on
//! rapier3d's own FEM soft bodies for the side-by-side benchmark; [`world`]
//! is the rapier3d rigid world of instruments and surroundings.

pub mod hold;
pub mod patch;
pub mod plates;
pub mod rapier_patch;
pub mod shear_flow;
pub mod spleen;
pub mod world;
