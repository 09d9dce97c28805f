//! Mechanics: the continuum models of the seed papers, solved off-line and
//! exactly.
//!
//! This room owns the constitutive laws of the capsule membrane
//! ([`material`]: Fung–Demiray, Mooney–Rivlin, neo-Hookean), the
//! axisymmetric membrane boundary value problems solved by shooting
//! ([`membrane`]: probe indentation of a clamped disc, the capsule between
//! plates), the small-strain indentation of a thick specimen by a sphere or
//! punch ([`bulk`]) and the small-deformation theory of a capsule in shear flow
//! ([`shear`]). It is the reference the engine and the fitter are checked
//! against, so it depends on nothing else of the crate: no files, no
//! meshes, no engine, no progress bars.

pub mod bulk;
pub mod material;
pub mod membrane;
pub mod shear;
