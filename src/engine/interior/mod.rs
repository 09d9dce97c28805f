//! Interior tissue: the organ's parenchyma as nearly incompressible
//! tetrahedral finite elements.
//!
//! # The law
//!
//! Davies et al. (seed 000, Section 1) note, citing Carter and Davies (1996),
//! that compression tests on ex-vivo pig spleen *interior* tissue are modelled
//! extremely well by Demiray's exponential law, and (Section 3) that interior
//! spleen tissue is virtually incompressible. Demiray's stored energy is
//! seed 000 eq. (3.1):
//!
//! `W = μ/(2γ) {exp(γ(v1² + v2² + v3² − 3)) − 1}`,  with `v1 v2 v3 = 1`,
//!
//! where the `v_i` are the principal stretches. The seed imposes `det F = 1`
//! exactly through a Lagrange-multiplier pressure. A real-time displacement
//! finite-element code cannot carry one multiplier per element cheaply, so
//! [`Demiray3d`] uses the standard *nearly incompressible* extension with an
//! isochoric/volumetric split:
//!
//! `W(F) = μ/(2γ) (exp(γ(Ī1 − 3)) − 1) + (κ/2)(ln J)²`,
//! `J = det F`,  `Ī1 = J^(−2/3) tr(FᵀF)`.
//!
//! * `Ī1` is the first invariant of the *isochoric* part `J^(−1/3) F` of the
//!   deformation, so the first term reacts only to change of shape, and for
//!   `J = 1` it is exactly (3.1) (`Ī1 = v1² + v2² + v3²`). Without the split a
//!   pure dilation would also be resisted by the exponential term, coupling
//!   shape and volume stiffness in a way that (3.1), written for `det F = 1`,
//!   does not describe.
//! * The penalty `(κ/2)(ln J)²` with bulk modulus `κ ≫ μ` enforces `J ≈ 1`.
//!   `ln J` rather than `(J − 1)²` because it is symmetric in `J ↔ 1/J`
//!   (compressing to half the volume costs what doubling it does) and because
//!   its energy grows without bound as `J → 0⁺` (the pressure `κ ln J / J`
//!   diverges), so an element resists collapse; `(κ/2)(J − 1)²` costs only
//!   `κ/2` at `J = 0` and lets a compressed element pass smoothly through
//!   inversion.
//!
//! `γ = 0` is accepted and is the neo-Hookean limit `W = μ/2 (Ī1 − 3) + …`
//! (evaluated with `material::exp_pair`, no cancellation for small `γ`). In the small-strain
//! limit the law is linear elasticity with shear modulus `μ` and bulk modulus
//! `κ` (checked in the tests). Units: N/mm² (MPa) for `μ` and `κ`, mm for
//! positions, so element energies are in N·mm (mJ) and forces in N.
//!
//! # Derivatives
//!
//! With `H = F⁻ᵀ = cof F / J`, `a = J^(−2/3)` and `I1 = tr(FᵀF)` the
//! ingredients are (`F` indexed `ij`, `kl`):
//!
//! * `∂J/∂F = J H`, hence `∂ ln J/∂F = H` and
//!   `∂²ln J/∂F_ij∂F_kl = ∂H_ij/∂F_kl = −H_il H_kj`;
//! * `∂Ī1/∂F = D = a (2F − (2/3) I1 H)`;
//! * `∂²Ī1/∂F_ij∂F_kl = a [2δ_ik δ_jl − (4/3)(F_ij H_kl + H_ij F_kl)
//!   + (4/9) I1 H_ij H_kl + (2/3) I1 H_il H_kj]`.
//!
//! With `ψ(x) = μ/(2γ)(exp(γx) − 1)`, `ψ' = μ/2 e`, `ψ'' = γ ψ'` (`e = exp(γx)`),
//! the first Piola–Kirchhoff stress and the tangent are
//!
//! * `P = ψ' D + κ ln J H`,
//! * `∂P/∂F = ψ'' D⊗D + ψ' ∂²Ī1/∂F² + κ H⊗H + κ ln J ∂²ln J/∂F²`.
//!
//! Each piece is a small function below; all are checked against finite
//! differences in the tests. The tangent is symmetric but need not be
//! positive definite far from `F = I` (`W` is not convex in `F`; e.g.
//! `(ln J)²` is concave in `J` for `J > e`), so an implicit solver must
//! project or regularise element Hessians where it needs definiteness.
//!
//! # Elements
//!
//! [`TetElement`] is the constant-strain (linear) tetrahedron, the solid
//! counterpart of [`crate::engine::capsule::MembraneElement`]: reference edge
//! matrix `Dm = [X1 − X0, X2 − X0, X3 − X0]`, current edges `Ds` likewise,
//! `F = Ds Dm⁻¹` and element energy `V0 · W(F)`. Everything is on the stack:
//! [`TetElement::evaluate`] runs thousands of times per real-time step.

use crate::mechanics::material::MaterialError;

/// Name of the law in errors and reports.
const LAW: &str = "demiray-3d";

/// Largest exponent accepted inside `exp` (as in [`crate::mechanics::material`]): beyond
/// it `f64` overflows.
const MAX_EXPONENT: f64 = 700.0;

/// 3×3 matrix, row-major: `m[i][j]`.
pub type Mat3 = [[f64; 3]; 3];

/// Fourth-order tangent `∂²W/∂F∂F` with `F` flattened row-major: entry
/// `[3i + j][3k + l]` is `∂²W/∂F_ij∂F_kl`.
pub type Tangent = [[f64; 9]; 9];

/// Errors of the interior law and its elements, instead of inf/NaN or panics.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InteriorError {
    /// Invalid parameter or energy overflow, reported by the law. Overflow uses
    /// [`MaterialError::EnergyOverflow`] with `law = "demiray-3d"`,
    /// `i1 = Ī1`, `i2 = J² = det C` and `exponent = γ(Ī1 − 3)`. Its message
    /// text names the membrane exponent `γ(I1 + 1/I2 − 3)` of
    /// [`crate::mechanics::material`]; the value printed is the 3-D `γ(Ī1 − 3)`.
    #[error(transparent)]
    Material(#[from] MaterialError),
    /// `J = det F ≤ 0`: the element is inverted or collapsed. `index` is the
    /// element's index when raised by [`TetElement`], `None` from the bare law.
    #[error("{} is inverted or collapsed: volume ratio J = det F = {volume_ratio:e} (need J > 0)", which(.index))]
    Inverted { index: Option<usize>, volume_ratio: f64 },
    /// `F` contains NaN or infinity (node positions are not finite).
    #[error("{} has a non-finite deformation gradient (node positions contain NaN or inf)", which(.index))]
    NonFinite { index: Option<usize> },
    /// The reference tetrahedron has (nearly) zero volume.
    #[error("tetrahedron {index} (nodes {nodes:?}) is degenerate: reference volume {volume:e}")]
    Degenerate { index: usize, nodes: [usize; 4], volume: f64 },
    /// The reference tetrahedron has negative orientation:
    /// `(X1 − X0) · ((X2 − X0) × (X3 − X0)) < 0`. Swap two nodes.
    #[error(
        "tetrahedron {index} (nodes {nodes:?}) is inverted in the reference configuration: signed volume {volume:e} (swap two nodes)"
    )]
    InvertedReference { index: usize, nodes: [usize; 4], volume: f64 },
}

fn which(index: &Option<usize>) -> String {
    match index {
        Some(i) => format!("tetrahedron {i}"),
        None => "the deformation".to_string(),
    }
}

impl InteriorError {
    /// Attaches an element index to a law-level error.
    fn at(self, element: usize) -> Self {
        match self {
            InteriorError::Inverted { index: None, volume_ratio } => {
                InteriorError::Inverted { index: Some(element), volume_ratio }
            }
            InteriorError::NonFinite { index: None } => InteriorError::NonFinite { index: Some(element) },
            other => other,
        }
    }
}

mod element;
mod field;
mod law;
#[cfg(test)]
mod tests;

pub use element::TetElement;
pub use field::Interior;
pub use law::Demiray3d;
