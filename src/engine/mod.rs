//! Soft-tissue finite elements: the capsule (membrane triangles using the
//! laws of [`crate::mechanics::material`]), the meshes they live on, and the implicit
//! nonlinear solver that brings them to equilibrium.
//!
//! Separation of concerns follows SOFA: meshes ([`mesh`], [`organ`]) hold
//! topology and reference geometry, force fields ([`capsule`], [`interior`],
//! and the contact and attachment fields elsewhere) turn positions into
//! energy, forces and stiffness, and the solver ([`solver`]) owns the Newton
//! iteration, the time integration and the constraints, with the sparse
//! factor in [`factor`] and the element loops' helper threads in
//! [`workers`]. Nothing here knows about rendering.

pub mod capsule;
pub mod factor;
pub mod interior;
pub mod mesh;
pub mod organ;
pub mod solver;
pub mod viscous;
pub mod volume;
pub mod workers;
