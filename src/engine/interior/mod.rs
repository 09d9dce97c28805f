//! Interior tissue: the organ's parenchyma as nearly incompressible
//! tetrahedral finite elements.
//!
//! This room owns the 3-D law ([`Demiray3d`]), the constant-strain
//! tetrahedron ([`TetElement`]) and the force field over a tetrahedral
//! mesh, and the axisymmetric mean-dilatation ring element for bodies of
//! revolution ([`ring`]); it knows nothing of the capsule, contact or the
//! solver. The law, its derivatives and the tetrahedron are written out in
//! `docs/models/interior.md` (§ The law, § Derivatives, § Elements), the
//! ring in its module doc; every derivative is checked against finite
//! differences in the tests.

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
pub mod ring;
#[cfg(test)]
mod tests;

pub use element::TetElement;
pub use field::Interior;
pub use law::Demiray3d;
