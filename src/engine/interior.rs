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

use crate::math::{norm, sub, V3};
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

fn positive(name: &'static str, value: f64) -> Result<f64, MaterialError> {
    if value > 0.0 && value.is_finite() {
        Ok(value)
    } else {
        Err(MaterialError::InvalidParameter { law: LAW, name, value, why: "must be positive and finite" })
    }
}

fn non_negative(name: &'static str, value: f64) -> Result<f64, MaterialError> {
    if value >= 0.0 && value.is_finite() {
        Ok(value)
    } else {
        Err(MaterialError::InvalidParameter { law: LAW, name, value, why: "must be non-negative and finite" })
    }
}

/// Nearly incompressible Demiray law for interior tissue: seed 000 eq. (3.1)
/// on the isochoric part of `F` plus a `(κ/2)(ln J)²` volume penalty (see the
/// [module documentation](self)). `μ` and `κ` in N/mm², `γ` dimensionless.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Demiray3d {
    mu: f64,
    gamma: f64,
    bulk: f64,
}

/// Kinematic quantities of `F` shared by energy, stress and tangent.
#[derive(Debug, Clone, Copy)]
struct Kinematics {
    /// `J = det F > 0`.
    j: f64,
    ln_j: f64,
    /// `a = J^(−2/3)`.
    a: f64,
    /// `I1 = tr(FᵀF)`.
    i1: f64,
    /// `Ī1 = J^(−2/3) I1`.
    i1_bar: f64,
    /// `H = F⁻ᵀ = cof F / J`.
    h: Mat3,
}

/// Cofactor matrix, `cof F = ∂(det F)/∂F = J F⁻ᵀ`; its rows are cross
/// products of the rows of `F`.
fn cofactor(f: &Mat3) -> Mat3 {
    [
        [
            f[1][1] * f[2][2] - f[1][2] * f[2][1],
            f[1][2] * f[2][0] - f[1][0] * f[2][2],
            f[1][0] * f[2][1] - f[1][1] * f[2][0],
        ],
        [
            f[0][2] * f[2][1] - f[0][1] * f[2][2],
            f[0][0] * f[2][2] - f[0][2] * f[2][0],
            f[0][1] * f[2][0] - f[0][0] * f[2][1],
        ],
        [
            f[0][1] * f[1][2] - f[0][2] * f[1][1],
            f[0][2] * f[1][0] - f[0][0] * f[1][2],
            f[0][0] * f[1][1] - f[0][1] * f[1][0],
        ],
    ]
}

/// `J`, `Ī1`, `F⁻ᵀ`, …; rejects non-finite `F` and `J ≤ 0`.
fn kinematics(f: &Mat3) -> Result<Kinematics, InteriorError> {
    let i1: f64 = f.iter().flatten().map(|v| v * v).sum();
    // A finite sum of squares means every entry of F is finite.
    if !i1.is_finite() {
        return Err(InteriorError::NonFinite { index: None });
    }
    let cof = cofactor(f);
    let j = f[0][0] * cof[0][0] + f[0][1] * cof[0][1] + f[0][2] * cof[0][2];
    if !(j > 0.0 && j.is_finite()) {
        return Err(InteriorError::Inverted { index: None, volume_ratio: j });
    }
    // `J^(−2/3) = exp(−(2/3) ln J)` reuses the logarithm the volumetric term
    // needs anyway: one `exp` instead of a (software, several times slower)
    // `cbrt`, in the hottest loop of a time step.
    let ln_j = j.ln();
    let a = (-2.0 / 3.0 * ln_j).exp();
    let inv_j = 1.0 / j;
    let mut h = cof;
    h.iter_mut().flatten().for_each(|v| *v *= inv_j);
    Ok(Kinematics { j, ln_j, a, i1, i1_bar: a * i1, h })
}

/// `∂Ī1/∂F = J^(−2/3) (2F − (2/3) I1 F⁻ᵀ)`.
fn grad_isochoric_i1(k: &Kinematics, f: &Mat3) -> Mat3 {
    let mut d = [[0.0; 3]; 3];
    let c = 2.0 / 3.0 * k.i1;
    for i in 0..3 {
        for j in 0..3 {
            d[i][j] = k.a * (2.0 * f[i][j] - c * k.h[i][j]);
        }
    }
    d
}

/// Adds `s · ∂²Ī1/∂F∂F`:
/// `a [2δ_ik δ_jl − (4/3)(F_ij H_kl + H_ij F_kl) + (4/9) I1 H_ij H_kl + (2/3) I1 H_il H_kj]`.
fn add_hess_isochoric_i1(out: &mut Tangent, s: f64, k: &Kinematics, f: &Mat3) {
    let sa = s * k.a;
    let c_fh = sa * (4.0 / 3.0);
    let c_hh = sa * (4.0 / 9.0) * k.i1;
    let c_tr = sa * (2.0 / 3.0) * k.i1;
    let h = &k.h;
    for i in 0..3 {
        for j in 0..3 {
            let row = &mut out[3 * i + j];
            for kk in 0..3 {
                for l in 0..3 {
                    let mut v = -c_fh * (f[i][j] * h[kk][l] + h[i][j] * f[kk][l])
                        + c_hh * h[i][j] * h[kk][l]
                        + c_tr * h[i][l] * h[kk][j];
                    if i == kk && j == l {
                        v += 2.0 * sa;
                    }
                    row[3 * kk + l] += v;
                }
            }
        }
    }
}

/// Adds `s · ∂²(ln J)/∂F∂F = s · ∂(F⁻ᵀ)_ij/∂F_kl = −s H_il H_kj`
/// (`∂ ln J/∂F = F⁻ᵀ` itself is [`Kinematics::h`]).
fn add_hess_ln_j(out: &mut Tangent, s: f64, h: &Mat3) {
    for i in 0..3 {
        for j in 0..3 {
            let row = &mut out[3 * i + j];
            for kk in 0..3 {
                for l in 0..3 {
                    row[3 * kk + l] -= s * h[i][l] * h[kk][j];
                }
            }
        }
    }
}

/// Adds `s · A⊗B` (`[3i + j][3k + l] += s A_ij B_kl`).
fn add_outer(out: &mut Tangent, s: f64, a: &Mat3, b: &Mat3) {
    for (row, &ai) in out.iter_mut().zip(a.iter().flatten()) {
        let sai = s * ai;
        for (v, &bk) in row.iter_mut().zip(b.iter().flatten()) {
            *v += sai * bk;
        }
    }
}

impl Demiray3d {
    /// Default interior shear modulus, N/mm² (2 kPa); see [`Demiray3d::spleen_default`].
    pub const SPLEEN_MU: f64 = 2.0e-3;
    /// Default exponent γ (dimensionless); see [`Demiray3d::spleen_default`].
    pub const SPLEEN_GAMMA: f64 = 2.0;
    /// Default bulk-to-shear ratio `κ/μ` (small-strain Poisson ratio ≈ 0.495).
    pub const SPLEEN_BULK_RATIO: f64 = 100.0;

    /// Validates `μ > 0`, `κ > 0` and `γ ≥ 0`, all finite.
    pub fn new(mu: f64, gamma: f64, bulk: f64) -> Result<Self, MaterialError> {
        Ok(Self { mu: positive("mu", mu)?, gamma: non_negative("gamma", gamma)?, bulk: positive("bulk", bulk)? })
    }

    /// Placeholder parameters for spleen parenchyma:
    /// `μ = 2.0e-3 N/mm²` (2 kPa), `γ = 2.0`, `κ = 100 μ` (Poisson ratio ≈ 0.495).
    ///
    /// Honest provenance: seed 000 fits only the *capsule* (membrane law
    /// (3.5); its γ lies between 0.9 and 2.7 for samples cap1–cap3) and gives
    /// no values for the interior law; the Carter and Davies (1996) fit it
    /// cites is not in the project's sources. These are order-of-magnitude
    /// choices: elastography reports put spleen parenchyma stiffness in the
    /// range of a few kPa, `γ` is borrowed from the capsule fits, and
    /// `κ = 100 μ` is the usual compromise between near-incompressibility and
    /// the conditioning of an implicit solve. Replace them with a fit to
    /// interior-tissue compression data.
    pub fn spleen_default() -> Self {
        Self { mu: Self::SPLEEN_MU, gamma: Self::SPLEEN_GAMMA, bulk: Self::SPLEEN_BULK_RATIO * Self::SPLEEN_MU }
    }

    /// Short identifier, as in errors and reports.
    pub fn name(&self) -> &'static str {
        LAW
    }
    /// Small-strain shear modulus `μ` (N/mm²).
    pub fn mu(&self) -> f64 {
        self.mu
    }
    /// Exponential stiffening parameter `γ` (dimensionless).
    pub fn gamma(&self) -> f64 {
        self.gamma
    }
    /// Small-strain bulk modulus `κ` (N/mm²).
    pub fn bulk(&self) -> f64 {
        self.bulk
    }
    /// Small-strain Poisson ratio `ν = (3κ − 2μ) / (2(3κ + μ))`.
    pub fn poisson_ratio(&self) -> f64 {
        (3.0 * self.bulk - 2.0 * self.mu) / (2.0 * (3.0 * self.bulk + self.mu))
    }

    /// Demiray's scalar function of seed 000 eq. (3.1),
    /// `ψ(x) = μ/(2γ)(exp(γx) − 1)` at `x = Ī1 − 3`, with `ψ' = μ/2 exp(γx)`
    /// and `ψ'' = γ ψ'`. `γ = 0` gives the neo-Hookean `ψ = μx/2`.
    fn isochoric(&self, k: &Kinematics) -> Result<(f64, f64, f64), InteriorError> {
        let (mu, g) = (self.mu, self.gamma);
        let x = k.i1_bar - 3.0;
        let exponent = g * x;
        let overflow = || MaterialError::EnergyOverflow { law: LAW, i1: k.i1_bar, i2: k.j * k.j, exponent };
        if exponent > MAX_EXPONENT {
            return Err(overflow().into());
        }
        let (e, em1) = crate::mechanics::material::exp_pair(exponent, g);
        let psi = if g > 0.0 { 0.5 * mu * em1 / g } else { 0.5 * mu * x };
        let d1 = 0.5 * mu * e;
        let d2 = g * d1;
        if !(psi.is_finite() && d1.is_finite() && d2.is_finite()) {
            return Err(overflow().into());
        }
        Ok((psi, d1, d2))
    }

    /// Volumetric energy `U = (κ/2)(ln J)²`.
    fn volumetric(&self, k: &Kinematics) -> f64 {
        0.5 * self.bulk * k.ln_j * k.ln_j
    }

    /// Stored energy `W(F)` per unit reference volume (N/mm²).
    pub fn energy_density(&self, f: &Mat3) -> Result<f64, InteriorError> {
        let k = kinematics(f)?;
        Ok(self.isochoric(&k)?.0 + self.volumetric(&k))
    }

    /// `W` and the first Piola–Kirchhoff stress `P = ∂W/∂F = ψ' ∂Ī1/∂F + κ ln J F⁻ᵀ`.
    pub fn stress(&self, f: &Mat3) -> Result<(f64, Mat3), InteriorError> {
        let k = kinematics(f)?;
        let (psi, d1, _) = self.isochoric(&k)?;
        Ok((psi + self.volumetric(&k), self.piola(&k, &grad_isochoric_i1(&k, f), d1)))
    }

    /// `P = ψ' D + κ ln J F⁻ᵀ` from `D = ∂Ī1/∂F` and `ψ'`.
    fn piola(&self, k: &Kinematics, d: &Mat3, d1: f64) -> Mat3 {
        let p_vol = self.bulk * k.ln_j;
        let mut p = [[0.0; 3]; 3];
        for ((pi, di), hi) in p.iter_mut().zip(d).zip(&k.h) {
            for ((pij, dij), hij) in pi.iter_mut().zip(di).zip(hi) {
                *pij = d1 * dij + p_vol * hij;
            }
        }
        p
    }

    /// `W`, `P = ∂W/∂F` and the tangent `∂²W/∂F∂F` (see [`Tangent`] for the
    /// indexing): `ψ'' D⊗D + ψ' ∂²Ī1/∂F² + κ F⁻ᵀ⊗F⁻ᵀ + κ ln J ∂²ln J/∂F²` with
    /// `D = ∂Ī1/∂F`. The tangent has major symmetry.
    pub fn stress_and_tangent(&self, f: &Mat3) -> Result<(f64, Mat3, Tangent), InteriorError> {
        let k = kinematics(f)?;
        let (psi, d1, d2) = self.isochoric(&k)?;
        let d = grad_isochoric_i1(&k, f);
        let p = self.piola(&k, &d, d1);
        let mut t = [[0.0; 9]; 9];
        add_outer(&mut t, d2, &d, &d);
        add_hess_isochoric_i1(&mut t, d1, &k, f);
        add_outer(&mut t, self.bulk, &k.h, &k.h);
        add_hess_ln_j(&mut t, self.bulk * k.ln_j, &k.h);
        Ok((psi + self.volumetric(&k), p, t))
    }
}

/// Precomputed reference data of one linear (constant-strain) tetrahedron.
#[derive(Debug, Clone, Copy)]
pub struct TetElement {
    /// Index of the element in its mesh, reported in errors.
    pub index: usize,
    pub nodes: [usize; 4],
    /// `Dm⁻¹`, with `Dm = [X1 − X0, X2 − X0, X3 − X0]` (edges as columns).
    dm_inv: Mat3,
    /// Reference volume `V0 = det(Dm)/6 > 0`.
    pub volume: f64,
}

impl TetElement {
    /// Builds the element from its reference (stress-free) node positions.
    /// Rejects tetrahedra whose volume is tiny relative to the product of
    /// their edge lengths from node 0 ([`InteriorError::Degenerate`]) and
    /// negatively oriented ones ([`InteriorError::InvertedReference`]).
    pub fn new(index: usize, nodes: [usize; 4], x: [V3; 4]) -> Result<Self, InteriorError> {
        let e = [sub(x[1], x[0]), sub(x[2], x[0]), sub(x[3], x[0])];
        // Dm[i][a] = e[a][i].
        let dm = [[e[0][0], e[1][0], e[2][0]], [e[0][1], e[1][1], e[2][1]], [e[0][2], e[1][2], e[2][2]]];
        let cof = cofactor(&dm);
        let det = dm[0][0] * cof[0][0] + dm[0][1] * cof[0][1] + dm[0][2] * cof[0][2];
        let volume = det / 6.0;
        let scale = norm(e[0]) * norm(e[1]) * norm(e[2]);
        if !(det.abs() > 1e-12 * scale && det.is_finite()) {
            return Err(InteriorError::Degenerate { index, nodes, volume });
        }
        if det < 0.0 {
            return Err(InteriorError::InvertedReference { index, nodes, volume });
        }
        // Dm⁻¹ = cof(Dm)ᵀ / det.
        let mut dm_inv = [[0.0; 3]; 3];
        for a in 0..3 {
            for i in 0..3 {
                dm_inv[a][i] = cof[i][a] / det;
            }
        }
        Ok(Self { index, nodes, dm_inv, volume })
    }

    /// `∂F_ij/∂x_{n,k} = δ_ik b[n][j]`: `b[a + 1] = Dm⁻¹[a]`, `b[0] = −Σ_a Dm⁻¹[a]`.
    fn shape_gradients(&self) -> [V3; 4] {
        let d = &self.dm_inv;
        let b0 = [-(d[0][0] + d[1][0] + d[2][0]), -(d[0][1] + d[1][1] + d[2][1]), -(d[0][2] + d[1][2] + d[2][2])];
        [b0, d[0], d[1], d[2]]
    }

    /// Deformation gradient `F = Ds Dm⁻¹` at current positions `x` (all nodes
    /// of the mesh).
    pub fn deformation_gradient(&self, x: &[V3]) -> Mat3 {
        let x0 = x[self.nodes[0]];
        let ds = [sub(x[self.nodes[1]], x0), sub(x[self.nodes[2]], x0), sub(x[self.nodes[3]], x0)];
        let mut f = [[0.0; 3]; 3];
        for (i, fi) in f.iter_mut().enumerate() {
            for (j, fij) in fi.iter_mut().enumerate() {
                *fij = ds[0][i] * self.dm_inv[0][j] + ds[1][i] * self.dm_inv[1][j] + ds[2][i] * self.dm_inv[2][j];
            }
        }
        f
    }

    /// Energy `V0 · W(F)` of the element at current positions `x`.
    pub fn energy(&self, law: &Demiray3d, x: &[V3]) -> Result<f64, InteriorError> {
        let f = self.deformation_gradient(x);
        Ok(self.volume * law.energy_density(&f).map_err(|e| e.at(self.index))?)
    }

    /// Energy `V0 · W`, its gradient per node (`grad[n][i] = ∂E/∂x_{n,i}`,
    /// minus the elastic force) and, if `hess` is given, the 12×12 Hessian
    /// (node-major, `hess[3n + i][3m + j]`). No heap allocation.
    ///
    /// `grad[n][i] = V0 Σ_j P_ij b_nj`,
    /// `hess[3n + i][3m + k] = V0 Σ_jl A_ijkl b_nj b_ml` with `A = ∂P/∂F`.
    pub fn evaluate(
        &self,
        law: &Demiray3d,
        x: &[V3],
        grad: &mut [V3; 4],
        hess: Option<&mut [[f64; 12]; 12]>,
    ) -> Result<f64, InteriorError> {
        let f = self.deformation_gradient(x);
        let b = self.shape_gradients();
        let v = self.volume;
        let (w, p) = match hess {
            None => law.stress(&f).map_err(|e| e.at(self.index))?,
            Some(h) => {
                let (w, p, a) = law.stress_and_tangent(&f).map_err(|e| e.at(self.index))?;
                // t[3i + j][3m + k] = Σ_l A[3i + j][3k + l] b[m][l].
                let mut t = [[0.0; 12]; 9];
                for (trow, arow) in t.iter_mut().zip(&a) {
                    for (m, bm) in b.iter().enumerate() {
                        for kk in 0..3 {
                            trow[3 * m + kk] =
                                arow[3 * kk] * bm[0] + arow[3 * kk + 1] * bm[1] + arow[3 * kk + 2] * bm[2];
                        }
                    }
                }
                // hess[3n + i][c] = V0 Σ_j b[n][j] t[3i + j][c].
                for (n, bn) in b.iter().enumerate() {
                    for i in 0..3 {
                        let (s0, s1, s2) = (v * bn[0], v * bn[1], v * bn[2]);
                        let (t0, t1, t2) = (&t[3 * i], &t[3 * i + 1], &t[3 * i + 2]);
                        for (c, hc) in h[3 * n + i].iter_mut().enumerate() {
                            *hc = s0 * t0[c] + s1 * t1[c] + s2 * t2[c];
                        }
                    }
                }
                (w, p)
            }
        };
        for (gn, bn) in grad.iter_mut().zip(&b) {
            for (i, gi) in gn.iter_mut().enumerate() {
                *gi = v * (p[i][0] * bn[0] + p[i][1] * bn[1] + p[i][2] * bn[2]);
            }
        }
        Ok(v * w)
    }
}

/// The interior as a force field of the engine: every tetrahedron an element.
pub struct Interior {
    pub law: Demiray3d,
    pub elements: Vec<TetElement>,
    /// Per-element gradients of the parallel pass.
    scratch: std::sync::Mutex<Vec<[V3; 4]>>,
}

impl Interior {
    /// Elements on `tets` (vertex positions are the stress-free state).
    pub fn new(law: Demiray3d, vertices: &[V3], tets: &[[usize; 4]]) -> Result<Self, InteriorError> {
        let elements = tets
            .iter()
            .enumerate()
            .map(|(i, t)| TetElement::new(i, *t, [vertices[t[0]], vertices[t[1]], vertices[t[2]], vertices[t[3]]]))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self { law, elements, scratch: Default::default() })
    }
}

impl From<InteriorError> for crate::engine::solver::EngineError {
    fn from(e: InteriorError) -> Self {
        crate::engine::solver::EngineError::Element(e.to_string())
    }
}

impl crate::engine::solver::ForceField for Interior {
    fn stencils(&self) -> Vec<Vec<usize>> {
        self.elements.iter().map(|e| e.nodes.to_vec()).collect()
    }

    fn energy(&self, x: &[V3]) -> Result<f64, crate::engine::solver::EngineError> {
        crate::engine::solver::parallel_energy(&self.elements, |e| Ok(e.energy(&self.law, x)?))
    }

    fn accumulate(
        &self,
        x: &[V3],
        grad: &mut [V3],
        mut hess: Option<&mut crate::engine::solver::HessianSink>,
    ) -> Result<f64, crate::engine::solver::EngineError> {
        if hess.is_none() {
            return crate::engine::solver::parallel_gradient(
                &self.elements,
                |e| e.nodes,
                |e, g| Ok(e.evaluate(&self.law, x, g, None)?),
                &self.scratch,
                grad,
            );
        }
        let mut total = 0.0;
        let mut g = [[0.0; 3]; 4];
        let mut h = [[0.0; 12]; 12];
        for (stencil, e) in self.elements.iter().enumerate() {
            total += e.evaluate(&self.law, x, &mut g, hess.is_some().then_some(&mut h))?;
            for (k, &n) in e.nodes.iter().enumerate() {
                for i in 0..3 {
                    grad[n][i] += g[k][i];
                }
            }
            if let Some(sink) = hess.as_deref_mut() {
                sink.add_stencil(stencil, h.as_flattened());
            }
        }
        Ok(total)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanics::material::{FungDemiray, MembraneLaw};

    const GAMMAS: [f64; 4] = [0.0, 0.5, 2.0, 10.0];

    fn matmul(a: &Mat3, b: &Mat3) -> Mat3 {
        let mut c = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                c[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
            }
        }
        c
    }

    /// Rotation by `angle` about the (normalised) `axis` (Rodrigues).
    fn rotation(axis: V3, angle: f64) -> Mat3 {
        let n = norm(axis);
        let (x, y, z) = (axis[0] / n, axis[1] / n, axis[2] / n);
        let (s, c) = angle.sin_cos();
        let t = 1.0 - c;
        [
            [c + x * x * t, x * y * t - z * s, x * z * t + y * s],
            [y * x * t + z * s, c + y * y * t, y * z * t - x * s],
            [z * x * t - y * s, z * y * t + x * s, c + z * z * t],
        ]
    }

    fn diag(l: V3) -> Mat3 {
        [[l[0], 0.0, 0.0], [0.0, l[1], 0.0], [0.0, 0.0, l[2]]]
    }

    fn identity() -> Mat3 {
        diag([1.0, 1.0, 1.0])
    }

    /// Deformation gradients covering: identity, near identity, large stretch
    /// (principal stretches up to 2 and down to 0.6) with rotations on both
    /// sides, simple shear, and volume changes (J from ≈ 0.4 to ≈ 2).
    fn test_gradients() -> Vec<Mat3> {
        let r1 = rotation([1.0, 2.0, -0.5], 0.7);
        let r2 = rotation([-0.3, 0.4, 1.0], -1.1);
        let shear = [[1.0, 0.6, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let mut fs = vec![
            identity(),
            [[1.01, 0.02, -0.01], [0.005, 0.99, 0.015], [-0.02, 0.01, 1.003]],
            diag([2.0, 0.6, 1.0 / 1.2]),
            diag([2.0, 0.6, 1.1]),
            diag([0.6, 0.6, 0.6]),
            diag([1.25, 1.25, 1.25]),
            shear,
        ];
        fs.push(matmul(&r1, &matmul(&diag([2.0, 0.6, 0.9]), &r2)));
        fs.push(matmul(&r2, &matmul(&diag([0.6, 1.5, 1.3]), &r1)));
        fs.push(matmul(&r1, &matmul(&shear, &diag([1.0, 0.7, 1.8]))));
        fs.push(matmul(&r1, &diag([1.0 / 0.6, 0.6, 1.0])));
        fs
    }

    fn laws() -> Vec<Demiray3d> {
        GAMMAS.iter().map(|&g| Demiray3d::new(2.0e-3, g, 0.2).unwrap()).collect()
    }

    fn max_abs<'a>(v: impl IntoIterator<Item = &'a f64>) -> f64 {
        v.into_iter().fold(0.0f64, |m, x| m.max(x.abs()))
    }

    #[test]
    #[allow(clippy::needless_range_loop)] // r, c are flat indices of F as well as of A.
    fn stress_and_tangent_match_finite_differences() {
        for law in laws() {
            for f in test_gradients() {
                let (w, p, a) = law.stress_and_tangent(&f).unwrap();
                assert_eq!(w, law.energy_density(&f).unwrap());
                assert_eq!((w, p), law.stress(&f).unwrap());
                let p_scale = max_abs(p.iter().flatten()) + law.mu();
                let a_scale = max_abs(a.iter().flatten());
                let h = 1e-6;
                for r in 0..9 {
                    let (i, j) = (r / 3, r % 3);
                    let (mut fp, mut fm) = (f, f);
                    fp[i][j] += h;
                    fm[i][j] -= h;
                    let fd = (law.energy_density(&fp).unwrap() - law.energy_density(&fm).unwrap()) / (2.0 * h);
                    assert!(
                        (fd - p[i][j]).abs() < 1e-7 * p_scale,
                        "γ = {}, F = {f:?}: P[{i}][{j}] = {} vs FD {fd}",
                        law.gamma(),
                        p[i][j]
                    );
                    let (_, pp) = law.stress(&fp).unwrap();
                    let (_, pm) = law.stress(&fm).unwrap();
                    for c in 0..9 {
                        let fd = (pp[c / 3][c % 3] - pm[c / 3][c % 3]) / (2.0 * h);
                        assert!(
                            (fd - a[c][r]).abs() < 1e-6 * a_scale,
                            "γ = {}, F = {f:?}: A[{c}][{r}] = {} vs FD {fd}",
                            law.gamma(),
                            a[c][r]
                        );
                        assert!((a[c][r] - a[r][c]).abs() <= 1e-12 * a_scale, "tangent not symmetric");
                    }
                }
            }
        }
    }

    fn reference_tet() -> [V3; 4] {
        [[0.1, -0.2, 0.05], [1.3, 0.1, -0.1], [0.4, 1.1, 0.2], [0.3, 0.2, 1.4]]
    }

    fn deformed_tet() -> Vec<V3> {
        // Stretches ≈ 1.6 / 0.7, some shear, J ≠ 1.
        vec![[0.0, -0.1, 0.3], [1.9, 0.3, -0.2], [0.2, 1.2, 0.6], [0.5, 0.1, 1.2]]
    }

    #[test]
    fn element_gradient_and_hessian_match_finite_differences() {
        let e = TetElement::new(0, [0, 1, 2, 3], reference_tet()).unwrap();
        for law in laws() {
            let x = deformed_tet();
            let mut g = [[0.0; 3]; 4];
            let mut h = [[0.0; 12]; 12];
            let w = e.evaluate(&law, &x, &mut g, Some(&mut h)).unwrap();
            assert_eq!(w, e.energy(&law, &x).unwrap());
            let mut g2 = [[0.0; 3]; 4];
            e.evaluate(&law, &x, &mut g2, None).unwrap();
            assert_eq!(g, g2);
            let g_scale = max_abs(g.iter().flatten());
            let h_scale = max_abs(h.iter().flatten());
            assert!(g_scale > 0.0 && h_scale > 0.0);
            let step = 1e-6;
            for n in 0..4 {
                for i in 0..3 {
                    let (mut xp, mut xm) = (x.clone(), x.clone());
                    xp[n][i] += step;
                    xm[n][i] -= step;
                    let fd = (e.energy(&law, &xp).unwrap() - e.energy(&law, &xm).unwrap()) / (2.0 * step);
                    assert!(
                        (fd - g[n][i]).abs() < 1e-7 * g_scale,
                        "γ = {}: grad {n},{i} = {} vs FD {fd}",
                        law.gamma(),
                        g[n][i]
                    );
                    let (mut gp, mut gm) = ([[0.0; 3]; 4], [[0.0; 3]; 4]);
                    e.evaluate(&law, &xp, &mut gp, None).unwrap();
                    e.evaluate(&law, &xm, &mut gm, None).unwrap();
                    for m in 0..4 {
                        for j in 0..3 {
                            let fd = (gp[m][j] - gm[m][j]) / (2.0 * step);
                            let exact = h[3 * m + j][3 * n + i];
                            assert!(
                                (fd - exact).abs() < 1e-6 * h_scale,
                                "γ = {}: hess [{m},{j}][{n},{i}] = {exact} vs FD {fd}",
                                law.gamma()
                            );
                            assert!((exact - h[3 * n + i][3 * m + j]).abs() <= 1e-12 * h_scale);
                        }
                    }
                }
            }
            // Forces of an isolated element balance (translation invariance).
            for i in 0..3 {
                let sum: f64 = g.iter().map(|gn| gn[i]).sum();
                assert!(sum.abs() < 1e-12 * g_scale);
            }
        }
    }

    #[test]
    fn affine_deformation_is_reproduced() {
        let x0 = reference_tet();
        let e = TetElement::new(0, [0, 1, 2, 3], x0).unwrap();
        let f = test_gradients()[7];
        let x: Vec<V3> = x0.iter().map(|p| [0, 1, 2].map(|i| (0..3).map(|j| f[i][j] * p[j]).sum::<f64>())).collect();
        let fe = e.deformation_gradient(&x);
        for i in 0..3 {
            for j in 0..3 {
                assert!((fe[i][j] - f[i][j]).abs() < 1e-13);
            }
        }
        let law = Demiray3d::spleen_default();
        let w = e.energy(&law, &x).unwrap();
        let expect = e.volume * law.energy_density(&f).unwrap();
        assert!((w - expect).abs() < 1e-12 * expect);
        // V0 = |e1 · (e2 × e3)| / 6 for the reference tetrahedron.
        let ed = [sub(x0[1], x0[0]), sub(x0[2], x0[0]), sub(x0[3], x0[0])];
        let triple = ed[0][0] * (ed[1][1] * ed[2][2] - ed[1][2] * ed[2][1])
            - ed[0][1] * (ed[1][0] * ed[2][2] - ed[1][2] * ed[2][0])
            + ed[0][2] * (ed[1][0] * ed[2][1] - ed[1][1] * ed[2][0]);
        assert!((e.volume - triple / 6.0).abs() < 1e-15);
    }

    #[test]
    fn rigid_motion_is_stress_free() {
        let x0 = reference_tet();
        let e = TetElement::new(0, [0, 1, 2, 3], x0).unwrap();
        let r = rotation([0.3, -1.0, 0.8], 2.1);
        let x: Vec<V3> = x0
            .iter()
            .map(|p| {
                let q = [0, 1, 2].map(|i| (0..3).map(|j| r[i][j] * p[j]).sum::<f64>());
                [q[0] + 3.0, q[1] - 1.0, q[2] + 2.0]
            })
            .collect();
        for law in laws() {
            let mut g = [[0.0; 3]; 4];
            let w = e.evaluate(&law, &x, &mut g, None).unwrap();
            // Round-off level relative to μ (a 10 % strain gives W ≈ 1e-2 μ).
            assert!(w.abs() < 1e-13 * law.mu() * e.volume, "γ = {}: W = {w}", law.gamma());
            assert!(g.iter().flatten().all(|v| v.abs() < 1e-12 * law.mu()), "γ = {}: {g:?}", law.gamma());
            // And the law is frame-indifferent: W(RF) = W(F).
            for f in test_gradients() {
                let a = law.energy_density(&f).unwrap();
                let b = law.energy_density(&matmul(&r, &f)).unwrap();
                assert!((a - b).abs() < 1e-12 * (a.abs() + law.mu()));
            }
        }
    }

    /// Seed 000 eq. (3.1) with the principal stretches `v`.
    fn demiray_31(mu: f64, gamma: f64, v: V3) -> f64 {
        let x = v[0] * v[0] + v[1] * v[1] + v[2] * v[2] - 3.0;
        if gamma == 0.0 {
            0.5 * mu * x
        } else {
            mu / (2.0 * gamma) * ((gamma * x).exp() - 1.0)
        }
    }

    #[test]
    fn isochoric_deformations_give_the_seed_law() {
        let r1 = rotation([1.0, 0.0, 1.0], 0.4);
        let r2 = rotation([0.0, 1.0, 0.2], -0.9);
        for law in laws() {
            for l in [0.6f64, 0.8, 1.0, 1.3, 2.0] {
                let v = [l, 1.0 / l.sqrt(), 1.0 / l.sqrt()];
                let w = law.energy_density(&diag(v)).unwrap();
                let expect = demiray_31(law.mu(), law.gamma(), v);
                assert!((w - expect).abs() < 1e-12 * expect.abs().max(law.mu()), "γ = {}, λ = {l}", law.gamma());
            }
            for (l1, l2) in [(2.0, 0.6), (1.5, 1.2), (0.7, 0.8)] {
                let v = [l1, l2, 1.0 / (l1 * l2)];
                let f = matmul(&r1, &matmul(&diag(v), &r2));
                let w = law.energy_density(&f).unwrap();
                let expect = demiray_31(law.mu(), law.gamma(), v);
                assert!((w - expect).abs() < 1e-11 * expect, "γ = {}, v = {v:?}: {w} vs {expect}", law.gamma());
                // The capsule's membrane law (3.5) is (3.1) with v3 = 1/(λ1λ2).
                let membrane = FungDemiray::new(law.mu(), law.gamma()).unwrap().energy(l1, l2).unwrap();
                assert!((w - membrane).abs() < 1e-11 * membrane);
            }
        }
    }

    #[test]
    fn small_strain_limit_is_linear_elasticity() {
        for law in laws() {
            let (mu, kappa) = (law.mu(), law.bulk());
            let (w, p, a) = law.stress_and_tangent(&identity()).unwrap();
            assert_eq!(w, 0.0);
            assert!(p.iter().flatten().all(|v| v.abs() < 1e-15 * mu));
            // A_ijkl = μ(δik δjl + δil δjk) + (κ − 2μ/3) δij δkl.
            let d = |a: usize, b: usize| if a == b { 1.0 } else { 0.0 };
            for (r, arow) in a.iter().enumerate() {
                for (c, &arc) in arow.iter().enumerate() {
                    let (i, j, k, l) = (r / 3, r % 3, c / 3, c % 3);
                    let expect =
                        mu * (d(i, k) * d(j, l) + d(i, l) * d(j, k)) + (kappa - 2.0 * mu / 3.0) * d(i, j) * d(k, l);
                    assert!((arc - expect).abs() < 1e-12 * kappa, "γ = {}: A[{r}][{c}]", law.gamma());
                }
            }
            // Simple shear by s: W = μ s²/2 + O(s⁴).
            let s = 1e-4;
            let w = law.energy_density(&[[1.0, s, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]).unwrap();
            assert!((w / (0.5 * mu * s * s) - 1.0).abs() < 1e-6, "γ = {}: shear W = {w}", law.gamma());
            // Uniform dilation by e: W = (κ/2)(tr ε)² = 9κe²/2 + O(e³).
            let e = 1e-5;
            let w = law.energy_density(&diag([1.0 + e; 3])).unwrap();
            assert!((w / (4.5 * kappa * e * e) - 1.0).abs() < 1e-4, "γ = {}: dilation W = {w}", law.gamma());
        }
        let spleen = Demiray3d::spleen_default();
        assert_eq!(spleen.mu(), 2.0e-3);
        assert_eq!(spleen.gamma(), 2.0);
        assert!((spleen.bulk() - 0.2).abs() < 1e-15);
        assert!((spleen.poisson_ratio() - 0.495).abs() < 5e-4, "ν = {}", spleen.poisson_ratio());
        assert_eq!(Demiray3d::new(spleen.mu(), spleen.gamma(), spleen.bulk()).unwrap(), spleen);
    }

    #[test]
    fn gamma_zero_is_the_limit_of_small_gamma() {
        let f = test_gradients()[7];
        let w0 = Demiray3d::new(2.0e-3, 0.0, 0.2).unwrap().stress_and_tangent(&f).unwrap();
        let ws = Demiray3d::new(2.0e-3, 1e-12, 0.2).unwrap().stress_and_tangent(&f).unwrap();
        assert!((w0.0 - ws.0).abs() < 1e-10 * w0.0);
        assert!(w0.1.iter().flatten().zip(ws.1.iter().flatten()).all(|(a, b)| (a - b).abs() < 1e-9 * 2.0e-3));
    }

    #[test]
    fn failures_are_errors_not_inf_or_nan() {
        let law = Demiray3d::new(2.0e-3, 10.0, 0.2).unwrap();
        // λ = 2 at γ = 10 is fine and finite.
        let (w, p, a) = law.stress_and_tangent(&diag([2.0, 0.5, 1.0])).unwrap();
        assert!(
            w.is_finite() && p.iter().flatten().all(|v| v.is_finite()) && a.iter().flatten().all(|v| v.is_finite())
        );
        // Far outside: a named overflow error from every entry point.
        let big = diag([9.0, 1.0 / 3.0, 1.0 / 3.0]);
        for err in [
            law.energy_density(&big).unwrap_err(),
            law.stress(&big).unwrap_err(),
            law.stress_and_tangent(&big).unwrap_err(),
        ] {
            assert!(
                matches!(err, InteriorError::Material(MaterialError::EnergyOverflow { law: "demiray-3d", .. })),
                "{err}"
            );
            assert!(err.to_string().contains("overflows"));
        }
        // Overflow in ψ'' = γψ' even though the exponent (0 at F = I) is in range.
        let huge_gamma = Demiray3d::new(10.0, 1e308, 1.0).unwrap();
        let err = huge_gamma.stress(&identity()).unwrap_err();
        assert!(matches!(err, InteriorError::Material(MaterialError::EnergyOverflow { .. })), "{err}");
        // Inverted, collapsed and non-finite deformations.
        let mirror = diag([-1.0, 1.0, 1.0]);
        assert!(
            matches!(law.energy_density(&mirror), Err(InteriorError::Inverted { index: None, volume_ratio }) if volume_ratio == -1.0)
        );
        assert!(matches!(law.stress_and_tangent(&diag([1.0, 0.0, 1.0])), Err(InteriorError::Inverted { .. })));
        let mut nan = identity();
        nan[1][2] = f64::NAN;
        assert!(matches!(law.stress(&nan), Err(InteriorError::NonFinite { index: None })));
        assert!(matches!(law.energy_density(&diag([f64::INFINITY, 1.0, 1.0])), Err(InteriorError::NonFinite { .. })));
        // A strongly compressed but valid element stays finite (γ = 0: no exponential).
        let nh = Demiray3d::new(2.0e-3, 0.0, 0.2).unwrap();
        let (w, p, _) = nh.stress_and_tangent(&diag([1e-3, 1.0, 1.0])).unwrap();
        assert!(w.is_finite() && p.iter().flatten().all(|v| v.is_finite()));

        // Element level: the index is reported.
        let x0 = reference_tet();
        let e = TetElement::new(7, [0, 1, 2, 3], x0).unwrap();
        let mut x = x0.to_vec();
        x[3] = [x0[3][0], x0[3][1], -2.0]; // node 3 pushed through the opposite face
        let mut g = [[0.0; 3]; 4];
        let mut h = [[0.0; 12]; 12];
        let err = e.evaluate(&law, &x, &mut g, Some(&mut h)).unwrap_err();
        assert!(matches!(err, InteriorError::Inverted { index: Some(7), volume_ratio } if volume_ratio < 0.0), "{err}");
        assert!(err.to_string().contains("tetrahedron 7"));
        assert!(matches!(e.energy(&law, &x), Err(InteriorError::Inverted { index: Some(7), .. })));
        x[3][0] = f64::NAN;
        assert!(matches!(e.evaluate(&law, &x, &mut g, None), Err(InteriorError::NonFinite { index: Some(7) })));

        // Reference tetrahedra: flat, collapsed, non-finite, negatively oriented.
        let flat = [[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.5, 0.5, 0.0]];
        assert!(matches!(TetElement::new(3, [0, 1, 2, 3], flat), Err(InteriorError::Degenerate { index: 3, .. })));
        let point = [[1.0; 3]; 4];
        assert!(matches!(TetElement::new(4, [0, 1, 2, 3], point), Err(InteriorError::Degenerate { index: 4, .. })));
        let mut bad = reference_tet();
        bad[2][1] = f64::NAN;
        assert!(matches!(TetElement::new(5, [0, 1, 2, 3], bad), Err(InteriorError::Degenerate { .. })));
        let mut swapped = reference_tet();
        swapped.swap(1, 2);
        assert!(matches!(
            TetElement::new(6, [0, 2, 1, 3], swapped),
            Err(InteriorError::InvertedReference { index: 6, volume, .. }) if volume < 0.0
        ));

        // Parameters.
        assert!(Demiray3d::new(-1.0, 1.0, 1.0).is_err());
        assert!(Demiray3d::new(0.0, 1.0, 1.0).is_err());
        assert!(Demiray3d::new(1.0, -0.1, 1.0).is_err());
        assert!(Demiray3d::new(1.0, f64::INFINITY, 1.0).is_err());
        assert!(Demiray3d::new(1.0, 1.0, 0.0).is_err());
        assert!(matches!(
            Demiray3d::new(1.0, 1.0, f64::NAN),
            Err(MaterialError::InvalidParameter { law: "demiray-3d", name: "bulk", .. })
        ));
        assert!(Demiray3d::new(1.0, 0.0, 1.0).is_ok());
    }
}
