//! Validation rigs: the seed papers' experiments rebuilt on the engine, to
//! check it against the exact mechanics.
//!
//! This room owns the clamped-patch probe indentation ([`patch`]) and its
//! hold scenario ([`hold`]), the same patch on rapier3d's own FEM soft
//! bodies ([`rapier_patch`]), the capsule between plates ([`plates`]) and
//! the capsule in shear flow ([`shear_flow`]), and a sphere pressed into a
//! thick specimen ([`bulk`]), the large-strain reference of the bulk
//! models. Rigs are experiments, not the product: the simulator never uses
//! them, and they change nothing in the engine.

pub mod bulk;
pub mod hold;
pub mod patch;
pub mod plates;
pub mod rapier_patch;
pub mod shear_flow;
