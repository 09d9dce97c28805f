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
//! The model — a sphere of radius `r0`, pre-inflated by `λs`, squeezed
//! between rigid frictionless plates at the approach `α = 1 − η̄/(r0 λs)` —
//! is written out in `docs/models/compression.md` (§ The problem, § Contact
//! region, § Free region, § Conditions, § Outputs), with the free-region
//! equations re-derived where the OCR of (13) is garbled.
//!
//! Two formulations solve it: **A**, the solver (`ψ` in contact, `τ = ψ + φ`
//! in the free region, Newton on `(λ0, Γ, P)` with continuation in `α` and a
//! multiple-shooting fallback), and **B**, the cross-check
//! ([`CompressionSolver::solve_alternative`], Feng & Yang's parameterisation
//! with `Γ` prescribed); they agree to ~1e-12. Both are written out, with the
//! limits found (the wrinkle-free limit `α*`, Table I, the growing mode), in
//! `docs/models/compression.md` (§ Two formulations, § Limits found).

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
