//! Soft-tissue finite elements: the capsule (membrane triangles using the
//! laws of [`crate::material`]), the meshes they live on, and the implicit
//! nonlinear solver that brings them to equilibrium.
//!
//! Separation of concerns follows SOFA: meshes ([`mesh`]) hold topology and
//! reference geometry, force fields ([`capsule`]) turn positions into
//! energy, forces and stiffness, and the solver ([`solver`]) owns the Newton
//! iteration, the sparse factorisation and the constraints. Nothing here
//! knows about rendering.
//!
//! Status: the capsule force field, the quasi-static solver and the
//! clamped-patch meshes exist; the interior tetrahedral force field, the
//! dynamic (backward-Euler) stepper and organ meshes are still to come.

pub mod capsule;
pub mod interior;
pub mod mesh;
pub mod organ;
pub mod solver;
