//! Soft-tissue finite elements. This room owns the meshes that hold
//! topology and reference geometry ([`mesh`]: the triangle mesh and the
//! generated patch and capsule shapes; [`organ`]: organ surfaces loaded,
//! checked and tetrahedralised, and the bundled spleen), the force fields
//! that turn positions into energy, forces and stiffness ([`capsule`]: the
//! membrane triangles using the laws of [`crate::mechanics::material`];
//! [`interior`]: the tetrahedra of the 3-D Demiray law, and its
//! axisymmetric rings; [`volume`]: the enclosed-liquid constraint;
//! [`viscous`]: the quasi-linear viscoelastic wrapper), and the implicit nonlinear solver that brings them to
//! equilibrium or steps them in time ([`solver`]: Newton iteration, time
//! integration, constraints and anchor springs, with the sparse Cholesky
//! factor in [`factor`] and the element loops' helper threads in
//! [`workers`]); separation of concerns follows SOFA. It must not touch
//! rendering, the instruments or the scene (the instruments' contact fields
//! live in [`crate::sim`]), nor any file other than the organ meshes that
//! [`organ`] loads.

pub mod capsule;
pub mod factor;
pub mod interior;
pub mod mesh;
pub mod organ;
pub mod solver;
pub mod viscous;
pub mod volume;
pub mod workers;
