//! Parallel-plate compression of a liquid-filled spherical capsule
//! (Liu, Williams & Briscoe, seed 001, Section III, eqs. (2)–(23), after Feng
//! & Yang and Lardner & Pujara).
//!
//! This module owns the compression geometry, its two shooting formulations,
//! the outputs (force, internal pressure, contact angle and radius, lateral
//! extension, tension resultants, deformed profile) and the forward model that
//! lets the fitter identify a membrane law from a force–approach recording.
//! It is law-agnostic: anything implementing [`MembraneLaw`](crate::mechanics::material::MembraneLaw) works.
//!
//! # The model
//! Written out in `docs/models/compression.md`: the problem (§ The problem:
//! a sphere of radius `r0`, pre-inflated by `λs`, squeezed between rigid
//! frictionless plates at the approach `α = 1 − η̄/(r0 λs)`, Section II and
//! Fig. 4), the contact region (§ Contact region, the paper's (9)–(10),
//! started from a regular series at the pole, their (19)), the free region
//! (§ Free region, their (11)–(13), (17)–(18), re-derived from the membrane
//! equilibrium because the OCR of (13) is garbled), the conditions
//! (§ Conditions, their (20)–(23) and the constant volume) and the outputs
//! (§ Outputs: `F = P π ρc²`, checked against the global equilibrium of the
//! upper half). Tensions: the crate's laws give `t_α` per unit reference
//! length, Liu's `T1 = t1/λ2`, `T2 = t2/λ1` (eqs. (7)–(8)) are per unit
//! deformed length.
//!
//! # Two formulations
//! * **A** (the solver): independent variable `ψ` in contact with states
//!   `(δ, λ1)`, and `τ = ψ + φ` in the free region with states
//!   `(δ, η/r0, λ1, volume, ψ, φ)` (see the `FreeState` doc for why), the derivative
//!   of the tangential equilibrium for `λ1'`; unknowns `(λ0, Γ, P)` by Newton
//!   with a finite-difference Jacobian and continuation in `α`.
//! * **B** (the cross-check, [`CompressionSolver::solve_alternative`]): Feng &
//!   Yang's parameterisation — the contact angle `Γ` is prescribed and `α` is an
//!   output — the first integral `H = sin ψ t1` carried as a state with `λ1`
//!   recovered from `t1(λ1, λ2) = H/sin ψ` by an inner Newton solve (the
//!   paper's route), `ψ` as the independent variable in the free region too
//!   with the equator condition `φ(π/2) = π/2`. Unknowns `(λ0, P)` for each
//!   `Γ`, and an outer secant iteration on `Γ` to hit the prescribed `α`.
//!   The two agree to ~1e-12 (test `second_formulation_agrees`).
//!
//! # Limits found
//! * For a stress-free capsule (`λs = 1`) the centre of the contact disc is in
//!   compression (`λ0 < 1`, `T1, T2 < 0` there) for moderate approaches, and
//!   the meridional tension at the contact edge falls to zero as `α`
//!   decreases: the independent reference solver
//!   (`shared/data/reference-compression`) puts that limit at `α* = 0.2061`
//!   (Mooney–Rivlin β = 0.1) and 0.2069 (neo-Hookean). Below `α*` the
//!   wrinkle-free membrane equations of the paper have no solution, and the
//!   solver returns [`CompressionError::NoConvergence`]. Near `α*` the
//!   single shot stalls (from `α ≈ 0.237` MR / 0.243 NH down, where
//!   `T1(Γ)/μ ≈ 0.002` and the meridian turns sharply at the contact edge:
//!   the growing mode amplifies the integration error); there Newton falls
//!   back on multiple shooting (the free region split into
//!   three segments in `τ`, each with its own start state, 12
//!   extra unknowns matched at the break points), which reaches the
//!   reference's lowest row `α = 0.21` for both laws and agrees with all its
//!   rows to 1.2e-8 (tests/compression.rs). A slight pre-inflation
//!   (`λs ≳ 1.02`) removes the limit.
//! * **Table I.** With `λs = 1` the paper's 20 % row has no state and at
//!   40 % we get `ρ̄/r0 = 1.1295` against its 1.150; a capsule pre-inflated
//!   by `λs = 1.1` reproduces the table to 0.11 % (hypotheses tested and
//!   figures: `docs/models/compression.md` § Table I; test
//!   `table_one_is_a_capsule_pre_inflated_by_ten_percent`).
//! * The free-region shooting has an exponentially growing mode (gain ~10⁴
//!   across the meridian for `λs = 1`), hence the tight default tolerance.
//!
//! Both integrate with adaptive DOP853 (`ode_solvers`), each right-hand side
//! written autonomously (the independent variable carried as a state) for the
//! reason documented on the indentation solver's state type
//! (`ode_solvers` 0.6 evaluates non-autonomous right-hand sides at wrong
//! stage abscissae).

mod fit_model;
mod formulation_a;
mod formulation_b;
mod geometry;
mod multiple_shooting;
#[cfg(test)]
mod tests;

pub use fit_model::{modulus_for_young, young_thickness_per_modulus, CompressionModel};
pub use formulation_a::CompressionSolver;
pub use geometry::RestCapsule;

use crate::mechanics::material::MaterialError;

/// Accuracy controls.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompressionOptions {
    /// Relative tolerance of the integrator; the force is accurate to about
    /// this relative level (see the tolerance-convergence test).
    pub rtol: f64,
    /// Newton iterations allowed per approach before the continuation step is
    /// halved.
    pub max_newton: usize,
}

impl Default for CompressionOptions {
    fn default() -> Self {
        CompressionOptions { rtol: 1e-12, max_newton: 20 }
    }
}

impl CompressionOptions {
    pub fn with_rtol(rtol: f64) -> Self {
        CompressionOptions { rtol, ..Default::default() }
    }
}

/// Why a compression solve failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CompressionError {
    #[error("invalid capsule: radius {radius} must be positive and finite, prestretch {prestretch} in [1, 3)")]
    InvalidCapsule { radius: f64, prestretch: f64 },
    #[error(
        "invalid approach α = {alpha}: the dimensionless approach 1 − η̄/(r0 λs) must lie strictly between 0 and 1"
    )]
    InvalidApproach { alpha: f64 },
    #[error("invalid contact angle Γ = {gamma}: must lie strictly between 0 and π/2")]
    InvalidContactAngle { gamma: f64 },
    #[error("invalid solver tolerance {rtol}: must lie in [1e-13, 1e-3]")]
    InvalidTolerance { rtol: f64 },
    #[error("at approach α = {alpha} the material law failed: {source}")]
    Material { alpha: f64, source: MaterialError },
    #[error("shooting did not converge at approach α = {alpha} ({}after {iterations} Newton iterations); the law may be outside its physical range there or the membrane may go slack", super::shooting::residual_words(*residual))]
    NoConvergence { alpha: f64, residual: f64, iterations: usize },
}

/// One converged compression state, dimensionless (lengths over `r0`,
/// tensions over the law's modulus `μ`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompressionSolution {
    /// Dimensionless approach `α = 1 − η̄/(r0 λs)`.
    pub alpha: f64,
    /// Pre-inflation stretch of the capsule solved.
    pub prestretch: f64,
    /// Plate force `F/(μ r0)`.
    pub force: f64,
    /// Internal pressure `P r0/μ` (over the outside pressure).
    pub pressure: f64,
    /// Contact angle `Γ` (rad), on the undeformed sphere.
    pub contact_angle: f64,
    /// Contact radius `ρc/r0`.
    pub contact_radius: f64,
    /// Lateral extension `ρ̄/r0` (equatorial radius; Table I).
    pub lateral_extension: f64,
    /// Pole stretch `λ0` (their (19)).
    pub pole_stretch: f64,
    /// Meridional tension at the equator `T1/μ` (per deformed length).
    pub equator_t1: f64,
    /// Circumferential tension at the equator `T2/μ` (per deformed length).
    pub equator_t2: f64,
    /// Enclosed volume over its prescribed value `(4/3)π r0³ λs³`, from the
    /// integrated volume state.
    pub volume_ratio: f64,
    /// `|F − (P π ρ̄² − 2π ρ̄ T1)|/(μ r0)`: global equilibrium of the upper half.
    pub equilibrium_defect: f64,
    /// Newton iterations spent on this approach.
    pub newton_iterations: usize,
    /// Scaled shooting residual at convergence.
    pub residual: f64,
}

impl CompressionSolution {
    /// Force (N) for a law modulus `μ` (N/m) and radius `r0` (m).
    pub fn force_newton(&self, modulus_n_per_m: f64, radius_m: f64) -> f64 {
        self.force * modulus_n_per_m * radius_m
    }
    /// Internal pressure (Pa) for a law modulus `μ` (N/m) and radius `r0` (m).
    pub fn pressure_pascal(&self, modulus_n_per_m: f64, radius_m: f64) -> f64 {
        self.pressure * modulus_n_per_m / radius_m
    }
    /// Liu's dimensionless force `y = F/(C1 h r0 λs²)` (Figs. 6–7), with `μ = 2C1h`.
    pub fn liu_force(&self) -> f64 {
        2.0 * self.force / (self.prestretch * self.prestretch)
    }
    /// Contact radius (m) for a radius `r0` (m).
    pub fn contact_radius_m(&self, radius_m: f64) -> f64 {
        self.contact_radius * radius_m
    }
}

/// One point of the deformed meridian (dimensionless: lengths over `r0`,
/// tensions over `μ`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompressionProfilePoint {
    /// Polar angle on the undeformed sphere.
    pub psi: f64,
    /// `ρ/r0`.
    pub rho: f64,
    /// `η/r0` (height above the equatorial plane).
    pub eta: f64,
    /// Meridian angle below the horizontal (0 in contact, π/2 at the equator).
    pub phi: f64,
    pub lambda1: f64,
    pub lambda2: f64,
    /// Liu's `T1 = t1/λ2` (meridional, per deformed length) over `μ`.
    pub tension1: f64,
    /// Liu's `T2 = t2/λ1` (circumferential, per deformed length) over `μ`.
    pub tension2: f64,
    /// Whether the point is in the contact disc.
    pub in_contact: bool,
}
