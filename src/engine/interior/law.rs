//! The 3-D Demiray law: energy, stress and tangent of the deformation
//! gradient, and the invariants they are built from.

use crate::mechanics::material::MaterialError;

use super::*;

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
/// on the isochoric part of `F` plus a `(κ/2)(ln J)²` volume penalty (see
/// `docs/models/interior.md` § The law). `μ` and `κ` in N/mm², `γ` dimensionless.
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
pub(super) fn cofactor(f: &Mat3) -> Mat3 {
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

    /// The isochoric part alone, `ψ(Ī1)`, its stress `ψ' ∂Ī1/∂F` and tangent
    /// `ψ'' D⊗D + ψ' ∂²Ī1/∂F²`, for elements that integrate the volume term
    /// apart (the mean-dilatation ring of [`super::ring`]). The volume term
    /// `(κ/2)(ln J)²` of [`Demiray3d::bulk`] is left out.
    pub fn isochoric_stress_and_tangent(&self, f: &Mat3) -> Result<(f64, Mat3, Tangent), InteriorError> {
        let k = kinematics(f)?;
        let (psi, d1, d2) = self.isochoric(&k)?;
        let d = grad_isochoric_i1(&k, f);
        let mut p = d;
        p.iter_mut().flatten().for_each(|v| *v *= d1);
        let mut t = [[0.0; 9]; 9];
        add_outer(&mut t, d2, &d, &d);
        add_hess_isochoric_i1(&mut t, d1, &k, f);
        Ok((psi, p, t))
    }
}
