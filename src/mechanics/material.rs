//! Constitutive laws of thin, incompressible, isotropic membranes.
//!
//! This module owns the membrane strain-energy functions and everything
//! derived from them: the energy `w(λ1, λ2)` per unit *reference* area, the
//! tensions `t_α = ∂w/∂λ_α` (force per unit reference length) and their
//! derivatives, and the same energy written in terms of the 2-D right
//! Cauchy–Green tensor `C` (second Piola–Kirchhoff tension and tangent) so
//! that one law object drives both the axisymmetric solver
//! ([`crate::mechanics::membrane`]) and triangle finite elements.
//!
//! Every law here is a function of the two invariants of `C`,
//! `I1 = tr C = λ1² + λ2²` and `I2 = det C = λ1²λ2²` (Davies et al., seed 000,
//! Section 3). A law therefore only hand-codes `W(I1, I2)` and its first and
//! second partial derivatives ([`MembraneLaw::invariants`]); the stretch and
//! tensor forms are derived once, generically, by the chain rule. All hand-
//! coded derivatives are checked against finite differences in the tests.
//!
//! Thickness is folded into the modulus: `μ` has units of N/mm (shear modulus
//! times thickness). Every law is linear in its modulus, which the fitter
//! exploits (see [`MembraneLaw::modulus`]).

use serde::{Deserialize, Serialize};
use std::fmt;

/// Largest exponent accepted inside `exp`: beyond it `f64` overflows.
const MAX_EXPONENT: f64 = 700.0;

/// Errors a law can report instead of returning inf/NaN.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MaterialError {
    #[error("stretches must be positive and finite, got λ1 = {l1}, λ2 = {l2}")]
    InvalidStretch { l1: f64, l2: f64 },
    #[error("Cauchy–Green invariants out of range (I1 = {i1}, I2 = {i2}): need I2 > 0, both finite")]
    InvalidInvariants { i1: f64, i2: f64 },
    #[error(
        "{law} energy overflows f64 at I1 = {i1:.4}, I2 = {i2:.4}: the exponent of the exponential law is {exponent:.1}, above {MAX_EXPONENT}; the stretch is far outside the law's physical range"
    )]
    EnergyOverflow { law: &'static str, i1: f64, i2: f64, exponent: f64 },
    #[error("invalid parameter {name} = {value} for the {law} law: {why}")]
    InvalidParameter { law: &'static str, name: &'static str, value: f64, why: &'static str },
}

/// `W(I1, I2)` and its first and second partial derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InvariantDerivatives {
    pub w: f64,
    pub w1: f64,
    pub w2: f64,
    pub w11: f64,
    pub w12: f64,
    pub w22: f64,
}

/// Response in principal-stretch form: tensions per unit reference length and
/// their derivatives (`∂t2/∂λ1 = ∂t1/∂λ2` by symmetry of second derivatives).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StretchResponse {
    pub t1: f64,
    pub t2: f64,
    pub dt1_dl1: f64,
    pub dt1_dl2: f64,
    pub dt2_dl2: f64,
}

/// Response in tensor form for finite elements. `C` is given in Voigt order
/// `c = (C11, C22, C12)`; `grad = ∂W/∂c` and `hess = ∂²W/∂c²` treat `C12 = C21`
/// as one variable, so the second Piola–Kirchhoff tension is
/// `S11 = 2 grad[0]`, `S22 = 2 grad[1]`, `S12 = grad[2]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TensorResponse {
    pub w: f64,
    pub grad: [f64; 3],
    pub hess: [[f64; 3]; 3],
}

/// A hyperelastic membrane law written in the invariants of `C`.
pub trait MembraneLaw: fmt::Debug + Send + Sync {
    /// Short identifier, as used on the command line and in presets.
    fn name(&self) -> &'static str;

    /// The modulus `μ` (N/mm) by which the energy scales linearly:
    /// `W(I1, I2; μ, …) = μ · W(I1, I2; 1, …)`.
    fn modulus(&self) -> f64;

    /// `W(I1, I2)` and its partial derivatives; the one thing a law hand-codes.
    fn invariants(&self, i1: f64, i2: f64) -> Result<InvariantDerivatives, MaterialError>;

    /// Energy per unit reference area `w(λ1, λ2)`.
    fn energy(&self, l1: f64, l2: f64) -> Result<f64, MaterialError> {
        let (i1, i2) = stretch_invariants(l1, l2)?;
        Ok(self.invariants(i1, i2)?.w)
    }

    /// Tensions `t_α = ∂w/∂λ_α` and their derivatives, by the chain rule through
    /// `I1 = λ1² + λ2²`, `I2 = λ1²λ2²`:
    /// `t1 = 2λ1(W1 + λ2²W2)`,
    /// `∂t1/∂λ1 = 2(W1 + λ2²W2) + 4λ1²(W11 + 2λ2²W12 + λ2⁴W22)`,
    /// `∂t1/∂λ2 = 4λ1λ2(W2 + W11 + I1 W12 + I2 W22)`, and symmetrically for t2.
    fn tensions(&self, l1: f64, l2: f64) -> Result<StretchResponse, MaterialError> {
        let (i1, i2) = stretch_invariants(l1, l2)?;
        let d = self.invariants(i1, i2)?;
        let (a1, a2) = (l1 * l1, l2 * l2);
        let g1 = d.w1 + a2 * d.w2;
        let g2 = d.w1 + a1 * d.w2;
        Ok(StretchResponse {
            t1: 2.0 * l1 * g1,
            t2: 2.0 * l2 * g2,
            dt1_dl1: 2.0 * g1 + 4.0 * a1 * (d.w11 + 2.0 * a2 * d.w12 + a2 * a2 * d.w22),
            dt1_dl2: 4.0 * l1 * l2 * (d.w2 + d.w11 + i1 * d.w12 + i2 * d.w22),
            dt2_dl2: 2.0 * g2 + 4.0 * a2 * (d.w11 + 2.0 * a1 * d.w12 + a1 * a1 * d.w22),
        })
    }

    /// Energy and gradient with respect to `c = (C11, C22, C12)`: what
    /// [`MembraneLaw::tensor`] gives without the Hessian, for the energy and
    /// force passes that make up most of a time step.
    fn tensor_gradient(&self, c: [f64; 3]) -> Result<(f64, [f64; 3]), MaterialError> {
        let i1 = c[0] + c[1];
        let i2 = c[0] * c[1] - c[2] * c[2];
        check_invariants(i1, i2)?;
        let d = self.invariants(i1, i2)?;
        Ok((d.w, [d.w1 + d.w2 * c[1], d.w1 + d.w2 * c[0], -2.0 * d.w2 * c[2]]))
    }

    /// Energy, gradient and Hessian with respect to `c = (C11, C22, C12)`.
    /// With `a = ∂I1/∂c = (1, 1, 0)` and `b = ∂I2/∂c = (C22, C11, −2C12)`:
    /// `grad = W1 a + W2 b`, `hess = W11 aaᵀ + W12(abᵀ + baᵀ) + W22 bbᵀ + W2 ∂²I2/∂c²`.
    fn tensor(&self, c: [f64; 3]) -> Result<TensorResponse, MaterialError> {
        let i1 = c[0] + c[1];
        let i2 = c[0] * c[1] - c[2] * c[2];
        check_invariants(i1, i2)?;
        let d = self.invariants(i1, i2)?;
        let a = [1.0, 1.0, 0.0];
        let b = [c[1], c[0], -2.0 * c[2]];
        let d2i2 = [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -2.0]];
        let mut grad = [0.0; 3];
        let mut hess = [[0.0; 3]; 3];
        for i in 0..3 {
            grad[i] = d.w1 * a[i] + d.w2 * b[i];
            for j in 0..3 {
                hess[i][j] =
                    d.w11 * a[i] * a[j] + d.w12 * (a[i] * b[j] + b[i] * a[j]) + d.w22 * b[i] * b[j] + d.w2 * d2i2[i][j];
            }
        }
        Ok(TensorResponse { w: d.w, grad, hess })
    }
}

/// `(exp(γx), exp(γx) − 1)` for the exponential laws, from one
/// transcendental call.
///
/// Why not always `expm1`: it is about 1.7× slower than `exp` here, and this
/// is the hottest call of a time step. For `γ ≥ 1e-3`, `exp(γx) − 1` has an
/// absolute error of a few ulp of 1, so the energy `μ/(2γ)(exp(γx) − 1)`
/// is off by at most ~1e-13 μ per unit size: far below the rounding of any
/// energy sum it enters (only its relative accuracy at strains below ~1e-8
/// suffers, and nothing uses that), while the derivatives use `exp(γx)`
/// itself. Below `γ = 1e-3` that bound grows like 1/γ, so `expm1` keeps
/// the `γ → 0` (neo-Hookean) limit exact.
pub(crate) fn exp_pair(exponent: f64, gamma: f64) -> (f64, f64) {
    if gamma >= 1e-3 {
        let e = exponent.exp();
        (e, e - 1.0)
    } else {
        let em1 = exponent.exp_m1();
        (em1 + 1.0, em1)
    }
}

fn stretch_invariants(l1: f64, l2: f64) -> Result<(f64, f64), MaterialError> {
    if !(l1 > 0.0 && l2 > 0.0 && l1.is_finite() && l2.is_finite()) {
        return Err(MaterialError::InvalidStretch { l1, l2 });
    }
    let i2 = (l1 * l2) * (l1 * l2);
    Ok((l1 * l1 + l2 * l2, i2))
}

fn check_invariants(i1: f64, i2: f64) -> Result<(), MaterialError> {
    if i2 > 0.0 && i1.is_finite() && i2.is_finite() {
        Ok(())
    } else {
        Err(MaterialError::InvalidInvariants { i1, i2 })
    }
}

fn positive(law: &'static str, name: &'static str, value: f64) -> Result<f64, MaterialError> {
    if value > 0.0 && value.is_finite() {
        Ok(value)
    } else {
        Err(MaterialError::InvalidParameter { law, name, value, why: "must be positive and finite" })
    }
}

fn non_negative(law: &'static str, name: &'static str, value: f64) -> Result<f64, MaterialError> {
    if value >= 0.0 && value.is_finite() {
        Ok(value)
    } else {
        Err(MaterialError::InvalidParameter { law, name, value, why: "must be non-negative and finite" })
    }
}

/// Fung–Demiray membrane law, Davies et al. (seed 000) eq. (3.5):
/// `w = μ/(2γ) (exp(γ(I1 + 1/I2 − 3)) − 1)`, the membrane reduction of
/// Demiray's 3-D law (3.1) with `v3 = 1/(λ1λ2)`. Its tensions are (4.7)–(4.8).
/// `γ = 0` is accepted and is the neo-Hookean limit `C1 = μ/2`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FungDemiray {
    mu: f64,
    gamma: f64,
}

impl FungDemiray {
    pub fn new(mu: f64, gamma: f64) -> Result<Self, MaterialError> {
        Ok(Self { mu: positive("fung-demiray", "mu", mu)?, gamma: non_negative("fung-demiray", "gamma", gamma)? })
    }
    pub fn gamma(&self) -> f64 {
        self.gamma
    }
}

impl MembraneLaw for FungDemiray {
    fn name(&self) -> &'static str {
        "fung-demiray"
    }
    fn modulus(&self) -> f64 {
        self.mu
    }
    /// With `x = I1 + 1/I2 − 3` and `e = exp(γx)`:
    /// `W1 = μe/2`, `W2 = −μe/(2I2²)`, `W11 = μγe/2`, `W12 = −μγe/(2I2²)`,
    /// `W22 = μe/2 (γ/I2⁴ + 2/I2³)`.
    fn invariants(&self, i1: f64, i2: f64) -> Result<InvariantDerivatives, MaterialError> {
        check_invariants(i1, i2)?;
        let (mu, g) = (self.mu, self.gamma);
        let inv = 1.0 / i2;
        let x = i1 + inv - 3.0;
        let exponent = g * x;
        if exponent > MAX_EXPONENT {
            return Err(MaterialError::EnergyOverflow { law: "fung-demiray", i1, i2, exponent });
        }
        let (e, em1) = exp_pair(exponent, g);
        let w = if g > 0.0 { 0.5 * mu * em1 / g } else { 0.5 * mu * x };
        let half = 0.5 * mu * e;
        Ok(InvariantDerivatives {
            w,
            w1: half,
            w2: -half * inv * inv,
            w11: half * g,
            w12: -half * g * inv * inv,
            w22: half * (g * inv.powi(4) + 2.0 * inv.powi(3)),
        })
    }
}

/// Mooney–Rivlin membrane law, Liu, Williams & Briscoe (seed 001) eq. (2):
/// `W* = C1[(I1* − 3) + β(I2* − 3)]` with the 3-D invariants of an
/// incompressible sheet, `I1* = I1 + 1/I2` and `I2* = I1/I2 + I2`.
/// Parametrised by `μ = 2C1` (so that `β = 0` is [`NeoHookean`] with the same
/// `μ`, and both match Fung–Demiray as `γ → 0`) and `β = C2/C1`. Its tension
/// `t1 = 2C1(λ1 − λ1⁻³λ2⁻²)(1 + βλ2²)` is `λ2` times the Cauchy tension of
/// Liu's eq. (7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MooneyRivlin {
    mu: f64,
    beta: f64,
}

impl MooneyRivlin {
    pub fn new(mu: f64, beta: f64) -> Result<Self, MaterialError> {
        Ok(Self { mu: positive("mooney-rivlin", "mu", mu)?, beta: non_negative("mooney-rivlin", "beta", beta)? })
    }
    pub fn beta(&self) -> f64 {
        self.beta
    }
}

impl MembraneLaw for MooneyRivlin {
    fn name(&self) -> &'static str {
        "mooney-rivlin"
    }
    fn modulus(&self) -> f64 {
        self.mu
    }
    /// `W = μ/2[(I1 + 1/I2 − 3) + β(I1/I2 + I2 − 3)]`.
    fn invariants(&self, i1: f64, i2: f64) -> Result<InvariantDerivatives, MaterialError> {
        check_invariants(i1, i2)?;
        let (h, b) = (0.5 * self.mu, self.beta);
        let inv = 1.0 / i2;
        let inv2 = inv * inv;
        let inv3 = inv2 * inv;
        Ok(InvariantDerivatives {
            w: h * ((i1 + inv - 3.0) + b * (i1 * inv + i2 - 3.0)),
            w1: h * (1.0 + b * inv),
            w2: h * (-inv2 + b * (1.0 - i1 * inv2)),
            w11: 0.0,
            w12: -h * b * inv2,
            w22: h * (2.0 * inv3 + 2.0 * b * i1 * inv3),
        })
    }
}

/// Neo-Hookean membrane law, Liu et al. (seed 001) eq. (2) with `β = 0`:
/// `w = μ/2 (I1 + 1/I2 − 3)`, `μ = 2C1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NeoHookean {
    mu: f64,
}

impl NeoHookean {
    pub fn new(mu: f64) -> Result<Self, MaterialError> {
        Ok(Self { mu: positive("neo-hookean", "mu", mu)? })
    }
}

impl MembraneLaw for NeoHookean {
    fn name(&self) -> &'static str {
        "neo-hookean"
    }
    fn modulus(&self) -> f64 {
        self.mu
    }
    fn invariants(&self, i1: f64, i2: f64) -> Result<InvariantDerivatives, MaterialError> {
        check_invariants(i1, i2)?;
        let h = 0.5 * self.mu;
        let inv = 1.0 / i2;
        Ok(InvariantDerivatives {
            w: h * (i1 + inv - 3.0),
            w1: h,
            w2: -h * inv * inv,
            w11: 0.0,
            w12: 0.0,
            w22: 2.0 * h * inv * inv * inv,
        })
    }
}

/// The laws the project knows, by name (command line, presets, reports).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LawKind {
    FungDemiray,
    MooneyRivlin,
    NeoHookean,
}

impl LawKind {
    pub fn id(self) -> &'static str {
        match self {
            LawKind::FungDemiray => "fung-demiray",
            LawKind::MooneyRivlin => "mooney-rivlin",
            LawKind::NeoHookean => "neo-hookean",
        }
    }

    /// Names of the law's parameters, modulus first (the fitter's order).
    pub fn param_names(self) -> &'static [&'static str] {
        match self {
            LawKind::FungDemiray => &["mu", "gamma"],
            LawKind::MooneyRivlin => &["mu", "beta"],
            LawKind::NeoHookean => &["mu"],
        }
    }

    /// Names of the shape parameters (all but the modulus).
    pub fn shape_names(self) -> &'static [&'static str] {
        &self.param_names()[1..]
    }

    /// Admissible range of each shape parameter, for the fitter's start search.
    pub fn shape_ranges(self) -> &'static [(f64, f64)] {
        match self {
            LawKind::FungDemiray => &[(0.0, 12.0)],
            LawKind::MooneyRivlin => &[(0.0, 2.0)],
            LawKind::NeoHookean => &[],
        }
    }

    /// Builds the law from its parameters in [`LawKind::param_names`] order.
    pub fn build(self, params: &[f64]) -> Result<Law, MaterialError> {
        let n = self.param_names().len();
        if params.len() != n {
            return Err(MaterialError::InvalidParameter {
                law: self.id(),
                name: "parameter count",
                value: params.len() as f64,
                why: "wrong number of parameters for this law",
            });
        }
        Ok(match self {
            LawKind::FungDemiray => Law::FungDemiray(FungDemiray::new(params[0], params[1])?),
            LawKind::MooneyRivlin => Law::MooneyRivlin(MooneyRivlin::new(params[0], params[1])?),
            LawKind::NeoHookean => Law::NeoHookean(NeoHookean::new(params[0])?),
        })
    }
}

impl fmt::Display for LawKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.id())
    }
}

/// A concrete law value: what presets store and the solvers take.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Law {
    FungDemiray(FungDemiray),
    MooneyRivlin(MooneyRivlin),
    NeoHookean(NeoHookean),
}

impl Law {
    pub fn kind(&self) -> LawKind {
        match self {
            Law::FungDemiray(_) => LawKind::FungDemiray,
            Law::MooneyRivlin(_) => LawKind::MooneyRivlin,
            Law::NeoHookean(_) => LawKind::NeoHookean,
        }
    }

    /// Parameters in [`LawKind::param_names`] order.
    pub fn params(&self) -> Vec<f64> {
        match self {
            Law::FungDemiray(l) => vec![l.mu, l.gamma],
            Law::MooneyRivlin(l) => vec![l.mu, l.beta],
            Law::NeoHookean(l) => vec![l.mu],
        }
    }

    fn inner(&self) -> &dyn MembraneLaw {
        match self {
            Law::FungDemiray(l) => l,
            Law::MooneyRivlin(l) => l,
            Law::NeoHookean(l) => l,
        }
    }
}

impl MembraneLaw for Law {
    fn name(&self) -> &'static str {
        self.inner().name()
    }
    fn modulus(&self) -> f64 {
        self.inner().modulus()
    }
    fn invariants(&self, i1: f64, i2: f64) -> Result<InvariantDerivatives, MaterialError> {
        self.inner().invariants(i1, i2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn laws() -> Vec<Law> {
        let mut v = vec![];
        for &g in &[0.0, 0.5, 2.68764, 10.0] {
            v.push(Law::FungDemiray(FungDemiray::new(0.174839, g).unwrap()));
        }
        v.push(Law::MooneyRivlin(MooneyRivlin::new(0.04, 0.3).unwrap()));
        v.push(Law::NeoHookean(NeoHookean::new(0.04).unwrap()));
        v
    }

    fn grid() -> Vec<f64> {
        vec![0.55, 0.8, 0.97, 1.0, 1.03, 1.3, 1.7, 2.0]
    }

    /// Central difference against `exact`: relative agreement, with an
    /// absolute floor for the round-off of differencing near a zero derivative.
    fn check(exact: f64, fd: f64, what: &str) {
        let scale = exact.abs().max(fd.abs());
        let err = (exact - fd).abs();
        assert!(err <= 2e-6 * scale + 1e-9, "{what}: exact {exact:e} vs finite difference {fd:e} (diff {err:e})");
    }

    #[test]
    fn invariant_derivatives_match_finite_differences() {
        for law in laws() {
            for &l1 in &grid() {
                for &l2 in &grid() {
                    let (i1, i2) = (l1 * l1 + l2 * l2, l1 * l1 * l2 * l2);
                    let d = law.invariants(i1, i2).unwrap();
                    let h1 = 1e-6 * i1;
                    let h2 = 1e-6 * i2;
                    let p1 = law.invariants(i1 + h1, i2).unwrap();
                    let m1 = law.invariants(i1 - h1, i2).unwrap();
                    let p2 = law.invariants(i1, i2 + h2).unwrap();
                    let m2 = law.invariants(i1, i2 - h2).unwrap();
                    let tag = format!("{} λ=({l1},{l2})", law.name());
                    check(d.w1, (p1.w - m1.w) / (2.0 * h1), &format!("{tag} W1"));
                    check(d.w2, (p2.w - m2.w) / (2.0 * h2), &format!("{tag} W2"));
                    check(d.w11, (p1.w1 - m1.w1) / (2.0 * h1), &format!("{tag} W11"));
                    check(d.w12, (p2.w1 - m2.w1) / (2.0 * h2), &format!("{tag} W12"));
                    check(d.w12, (p1.w2 - m1.w2) / (2.0 * h1), &format!("{tag} W21"));
                    check(d.w22, (p2.w2 - m2.w2) / (2.0 * h2), &format!("{tag} W22"));
                }
            }
        }
    }

    #[test]
    fn stretch_form_matches_finite_differences() {
        for law in laws() {
            for &l1 in &grid() {
                for &l2 in &grid() {
                    let r = law.tensions(l1, l2).unwrap();
                    let h = 1e-6;
                    let tag = format!("{} λ=({l1},{l2})", law.name());
                    let w = |a: f64, b: f64| law.energy(a, b).unwrap();
                    let t = |a: f64, b: f64| law.tensions(a, b).unwrap();
                    check(r.t1, (w(l1 + h, l2) - w(l1 - h, l2)) / (2.0 * h), &format!("{tag} t1"));
                    check(r.t2, (w(l1, l2 + h) - w(l1, l2 - h)) / (2.0 * h), &format!("{tag} t2"));
                    check(r.dt1_dl1, (t(l1 + h, l2).t1 - t(l1 - h, l2).t1) / (2.0 * h), &format!("{tag} dt1/dl1"));
                    check(r.dt1_dl2, (t(l1, l2 + h).t1 - t(l1, l2 - h).t1) / (2.0 * h), &format!("{tag} dt1/dl2"));
                    check(r.dt1_dl2, (t(l1 + h, l2).t2 - t(l1 - h, l2).t2) / (2.0 * h), &format!("{tag} dt2/dl1"));
                    check(r.dt2_dl2, (t(l1, l2 + h).t2 - t(l1, l2 - h).t2) / (2.0 * h), &format!("{tag} dt2/dl2"));
                }
            }
        }
    }

    #[test]
    fn tensor_form_matches_finite_differences_and_stretch_form() {
        for law in laws() {
            for &l1 in &grid() {
                for &l2 in &grid() {
                    // A sheared, rotated C with principal values λ1², λ2².
                    let th: f64 = 0.37;
                    let (c, s) = (th.cos(), th.sin());
                    let (a, b) = (l1 * l1, l2 * l2);
                    let cv = [a * c * c + b * s * s, a * s * s + b * c * c, (a - b) * c * s];
                    let r = law.tensor(cv).unwrap();
                    assert!((r.w - law.energy(l1, l2).unwrap()).abs() <= 1e-12 * r.w.abs().max(1e-12));
                    for i in 0..3 {
                        let h = 1e-6;
                        let mut p = cv;
                        let mut m = cv;
                        p[i] += h;
                        m[i] -= h;
                        let rp = law.tensor(p).unwrap();
                        let rm = law.tensor(m).unwrap();
                        let tag = format!("{} λ=({l1},{l2}) c[{i}]", law.name());
                        check(r.grad[i], (rp.w - rm.w) / (2.0 * h), &format!("{tag} grad"));
                        for j in 0..3 {
                            check(r.hess[j][i], (rp.grad[j] - rm.grad[j]) / (2.0 * h), &format!("{tag} hess[{j}]"));
                        }
                    }
                    let (w, grad) = law.tensor_gradient(cv).unwrap();
                    assert_eq!(w, r.w);
                    let scale = r.grad.iter().fold(0.0f64, |m, g| m.max(g.abs()));
                    for (g, e) in grad.iter().zip(&r.grad) {
                        assert!((g - e).abs() <= 1e-14 * scale, "{} tensor_gradient {g} vs tensor {e}", law.name());
                    }
                    // Principal tension from S: t1 = λ1 S1 in principal axes.
                    let rp = law.tensor([a, b, 0.0]).unwrap();
                    let t = law.tensions(l1, l2).unwrap();
                    check(t.t1, l1 * 2.0 * rp.grad[0], &format!("{} t1 = λ1 S11", law.name()));
                    check(t.t2, l2 * 2.0 * rp.grad[1], &format!("{} t2 = λ2 S22", law.name()));
                }
            }
        }
    }

    #[test]
    fn fung_demiray_tensions_are_paper_eq_4_7_and_4_8() {
        let (mu, g) = (0.174839, 2.68764);
        let law = FungDemiray::new(mu, g).unwrap();
        for &l1 in &grid() {
            for &l2 in &grid() {
                let e = (g * (l1 * l1 + l2 * l2 + 1.0 / (l1 * l1 * l2 * l2) - 3.0)).exp();
                let t1 = mu * (l1 - l2.powi(-2) * l1.powi(-3)) * e;
                let t2 = mu * (l2 - l1.powi(-2) * l2.powi(-3)) * e;
                // ∂t1/∂λ1 as printed in Section 4.2, step (3)(iii).
                let d = mu
                    * (1.0 + 3.0 * l1.powi(-4) * l2.powi(-2) + 2.0 * g * (l1 - l1.powi(-3) * l2.powi(-2)).powi(2))
                    * e;
                let r = law.tensions(l1, l2).unwrap();
                check(r.t1, t1, "t1 (4.7)");
                check(r.t2, t2, "t2 (4.8)");
                check(r.dt1_dl1, d, "dt1/dλ1 (Section 4.2)");
                assert!(r.dt1_dl1 > 0.0);
            }
        }
    }

    #[test]
    fn mooney_rivlin_matches_liu_eq_7_and_8() {
        let (c1, beta) = (0.02, 0.1);
        let law = MooneyRivlin::new(2.0 * c1, beta).unwrap();
        for &l1 in &grid() {
            for &l2 in &grid() {
                let r = law.tensions(l1, l2).unwrap();
                let t1 = 2.0 * c1 * (l1 / l2 - 1.0 / (l1 * l2).powi(3)) * (1.0 + beta * l2 * l2);
                let t2 = 2.0 * c1 * (l2 / l1 - 1.0 / (l1 * l2).powi(3)) * (1.0 + beta * l1 * l1);
                check(r.t1 / l2, t1, "Liu (7)");
                check(r.t2 / l1, t2, "Liu (8)");
            }
        }
    }

    #[test]
    fn small_gamma_is_neo_hookean_and_identity_is_stress_free() {
        let nh = NeoHookean::new(0.3).unwrap();
        let fd = FungDemiray::new(0.3, 1e-9).unwrap();
        let fd0 = FungDemiray::new(0.3, 0.0).unwrap();
        for &l in &grid() {
            let a = nh.tensions(l, 1.1).unwrap().t1;
            assert!((fd.tensions(l, 1.1).unwrap().t1 - a).abs() < 1e-8 * a.abs().max(1e-3));
            assert!((fd0.tensions(l, 1.1).unwrap().t1 - a).abs() < 1e-14 * a.abs().max(1e-3));
            assert!((fd0.energy(l, 1.1).unwrap() - nh.energy(l, 1.1).unwrap()).abs() < 1e-14);
        }
        for law in laws() {
            let r = law.tensions(1.0, 1.0).unwrap();
            assert_eq!(law.energy(1.0, 1.0).unwrap(), 0.0);
            assert!(r.t1.abs() < 1e-15 && r.t2.abs() < 1e-15);
            // Small-strain limit: in-plane modulus of an incompressible sheet.
            // ∂t1/∂λ1 at identity = 4μ (= 2μ(1+β)·2 for Mooney–Rivlin).
            let expect = match law {
                Law::MooneyRivlin(m) => 4.0 * m.modulus() * (1.0 + m.beta()),
                _ => 4.0 * law.modulus(),
            };
            assert!((r.dt1_dl1 - expect).abs() < 1e-12, "{}: {} vs {}", law.name(), r.dt1_dl1, expect);
        }
    }

    #[test]
    fn no_silent_overflow() {
        let law = FungDemiray::new(0.2, 10.0).unwrap();
        // λ up to 2 at γ = 10 is fine and finite.
        let r = law.tensions(2.0, 2.0).unwrap();
        assert!(r.t1.is_finite() && r.dt1_dl1.is_finite());
        // Far outside: a named error, not inf.
        let err = law.tensions(9.0, 1.0).unwrap_err();
        assert!(matches!(err, MaterialError::EnergyOverflow { .. }), "{err}");
        assert!(err.to_string().contains("overflows"));
        assert!(matches!(law.tensions(-1.0, 1.0), Err(MaterialError::InvalidStretch { .. })));
        assert!(matches!(law.tensions(f64::NAN, 1.0), Err(MaterialError::InvalidStretch { .. })));
        assert!(FungDemiray::new(-1.0, 1.0).is_err());
        assert!(FungDemiray::new(1.0, f64::INFINITY).is_err());
        assert!(LawKind::FungDemiray.build(&[1.0]).is_err());
    }

    #[test]
    fn modulus_scales_energy_linearly() {
        for kind in [LawKind::FungDemiray, LawKind::MooneyRivlin, LawKind::NeoHookean] {
            let mut p: Vec<f64> = vec![1.0; kind.param_names().len()];
            let a = kind.build(&p).unwrap().tensions(1.4, 0.9).unwrap();
            p[0] = 3.5;
            let b = kind.build(&p).unwrap().tensions(1.4, 0.9).unwrap();
            assert!((b.t1 - 3.5 * a.t1).abs() < 1e-12 * b.t1.abs());
        }
    }
}
