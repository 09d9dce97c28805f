//! Parallel-plate compression of a liquid-filled spherical capsule
//! (Liu, Williams & Briscoe, seed 001, Section III, eqs. (2)–(23), after Feng
//! & Yang and Lardner & Pujara).
//!
//! This module owns the compression geometry, its two shooting formulations,
//! the outputs (force, internal pressure, contact angle and radius, lateral
//! extension, tension resultants, deformed profile) and the forward model that
//! lets the fitter identify a membrane law from a force–approach recording.
//! It is law-agnostic: anything implementing [`MembraneLaw`] works.
//!
//! # The problem
//! A spherical membrane of radius `r0`, optionally pre-inflated by a uniform
//! stretch `λs` (radius `r0 λs`), encloses an incompressible liquid and is
//! squeezed between two rigid, frictionless, parallel plates. The material
//! point at polar angle `ψ` of the undeformed sphere (measured from the axis of
//! symmetry, which is the loading axis) moves to the cylindrical position
//! `(ρ, η)`, `η` measured from the equatorial plane (seed 001, Fig. 2). With
//! `δ = ρ/r0` (the paper's (17)) the stretches are `λ2 = δ/sin ψ` and
//! `λ1 = |d(ρ, η)/dψ|/r0`. The plate is at `η = η̄`; the prescribed quantity is
//! the dimensionless approach `α = 1 − η̄/(r0 λs)` (Section II and Fig. 4),
//! as the paper recommends, not the contact angle `Γ`. By symmetry only the
//! upper half `0 ≤ ψ ≤ π/2` is solved.
//!
//! Tensions: the crate's laws give `t_α = ∂w/∂λ_α` per unit *reference*
//! length. Liu's `T1, T2` (eqs. (7)–(8)) are per unit *deformed* length:
//! `T1 = t1/λ2`, `T2 = t2/λ1`. For Mooney–Rivlin `t1/λ2` is exactly Liu's (7)
//! with `2hC1 = μ` (the law's modulus; see [`crate::mechanics::material::MooneyRivlin`]).
//!
//! ## Contact region, `0 ≤ ψ ≤ Γ` (the paper's (9)–(10))
//! The membrane lies flat on the plate (`η = η̄`, `δ' = λ1`, primes are
//! `d/dψ`); the plate reacts the pressure and, being frictionless, only the
//! in-plane equilibrium remains: `(sin ψ t1)' = t2`. Eliminating `λ2' =
//! (λ1 − λ2 cos ψ)/sin ψ` (their (10)) gives
//! `λ1' = [t2 − t1 cos ψ − ∂t1/∂λ2 (λ1 − λ2 cos ψ)] / (sin ψ ∂t1/∂λ1)`,
//! which is their (9) written with reference tensions. (Re-derived: the OCR
//! text of (9) has the sign of its first term inverted with respect to this
//! equilibrium; with `T1 = t1/λ2` the two agree up to that sign.)
//! At the pole `λ1 = λ2 = λ0` (their (19)); the equation is singular there and
//! is started from the regular series `λ1 = λ0 + cψ²`, `λ2 = λ0 + (c/3 + λ0/6)ψ²`,
//! `c = (3/8)[λ0/6 + (t0 − λ0 ∂t1/∂λ2)/(2 ∂t1/∂λ1)]` (derived here by inserting
//! the series into the equilibrium; `t0 = t1(λ0, λ0)`).
//!
//! ## Free region, `Γ ≤ ψ ≤ π/2` (the paper's (11)–(13), (17)–(18))
//! With `φ` the angle of the meridian tangent below the horizontal
//! (`φ = 0` at the contact edge, `π/2` at the equator) the kinematics are
//! `δ' = λ1 cos φ`, `(η/r0)' = −λ1 sin φ` and the equilibrium of an
//! axisymmetric membrane under the internal pressure `P` is
//! tangential `(sin ψ t1)' = t2 cos φ` and normal
//! `t1 φ' + t2 sin φ / sin ψ = (P r0) λ1 λ2` (`T1 κ1 + T2 κ2 = P` in
//! reference quantities). The paper writes the same system in `δ` and
//! `W = δ'` ((11)–(13)); the OCR of (13) is garbled, so the equations above
//! are re-derived from the membrane equilibrium and used instead.
//!
//! ## Conditions
//! Continuity of `λ1`, `λ2` at `ψ = Γ` (their (20)–(21)), a meridian tangent
//! to the plate there, `φ(Γ) = 0` (their (22)), a vertical meridian at the
//! equator, `φ(π/2) = π/2` (their (23)), the plate gap `η(π/2) = 0` given
//! `η(Γ) = η̄`, and the constant enclosed volume
//! `π r0³ ∫ δ² λ1 sin φ dψ = (2/3) π r0³ λs³` per half (Lardner & Pujara's
//! assumption, adopted in Section III). Three unknowns — the pole stretch `λ0`,
//! the contact angle `Γ` and the pressure `P` — meet these three conditions.
//!
//! ## Outputs
//! The plate force is `F = P π ρc²` (the flat contact disc transmits the
//! pressure; `ρc = r0 δ(Γ)`). Global equilibrium of the upper half also gives
//! `F = P π ρ̄² − 2π ρ̄ T1(equator)`, which the solver reports as a check.
//! Dimensionless forms are in units of the law's modulus `μ` (= `2hC1` for
//! Mooney–Rivlin and neo-Hookean): `F/(μ r0)`, `P r0/μ`, `T/μ`; Liu's
//! dimensionless force `y = F/(C1 h r0 λs²)` (Figs. 6–7) is `2F/(μ r0 λs²)`.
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
//!   40 % we get `ρ̄/r0 = 1.1295` against its 1.150. Hypotheses tested
//!   (test `table_one_is_a_capsule_pre_inflated_by_ten_percent`): another
//!   definition of the percentage (over the radius, or any one rescaling or
//!   shift of `α`: the model reaches 1.045 at `α = 0.2555` and 1.150 at
//!   0.4241, ratios 1.28 and 1.06) — no; the C1–E relation (cannot enter
//!   `ρ̄/r0`) or β (1.1292–1.1308 for β = 0…1) — no; a toroidal geometric
//!   estimate (1.067, 1.174) — no; **a capsule pre-inflated by `λs = 1.1`
//!   with `ρ̄` given over the radius at first contact `r0 λs`: 1.0447 and
//!   1.1513, both within 0.11 % of Table I** (λs = 1.05: 1.0392, 1.1451;
//!   1.15: 1.0474, 1.1545). So Table I is reproduced by `λs ≈ 1.1`, a value
//!   the text does not state for that table.
//! * The free-region shooting has an exponentially growing mode (gain ~10⁴
//!   across the meridian for `λs = 1`), hence the tight default tolerance.
//!
//! Both integrate with adaptive DOP853 (`ode_solvers`), each right-hand side
//! written autonomously (the independent variable carried as a state) for the
//! reason documented on [`super`]'s `State`.

use crate::identify::fit::{CurveCache, FitError, ForwardModel};
use crate::mechanics::material::{LawKind, MaterialError, MembraneLaw};
use nalgebra::{DMatrix, Matrix3, Vector3};
use ode_solvers::dop853::Dop853;
use ode_solvers::dop_shared::{OutputType, System};
use ode_solvers::SVector;
use std::cell::RefCell;
use std::f64::consts::{FRAC_PI_2, PI};

/// Contact region of formulation A: `(δ, λ1, ψ)`.
type ContactState = SVector<f64, 3>;
/// Free region of formulation A, integrated in `τ = ψ + φ` from `Γ` (contact
/// edge, `φ = 0`) to `π` (where `ψ = φ = π/2` on the solution):
/// `(δ, η/r0, λ1, v, ψ, φ)` with `v = ∫ δ² λ1 sin φ dψ` (volume of the upper
/// half over `π r0³`). Both `ψ` and `φ` increase along the meridian, so `τ`
/// is monotone; it behaves like `φ` where the meridian turns sharply (the
/// contact edge) and like `ψ` where it is nearly straight (the flanks of a
/// strongly compressed capsule), which keeps the shooting well conditioned
/// in both regimes (pure `ψ` or pure `φ` parameterisations are not).
type FreeState = SVector<f64, 6>;
/// Contact region of formulation B: `(δ, H = sin ψ t1/μ, ψ)`.
type ContactStateB = SVector<f64, 3>;
/// Free region of formulation B in `ψ`: `(δ, η/r0 − η̄/r0, φ, H = sin ψ t1/μ, v, ψ)`.
type FreeStateB = SVector<f64, 6>;

/// Approach at which a capsule close to `λs = 1` is first solved (by
/// homotopy from an inflated one); curves are continued from there.
const BOOTSTRAP_ALPHA: f64 = 0.3;

/// Segments of the free region in the multiple-shooting fallback
/// ([`CompressionSolver::newton_multiple`]).
const FREE_SEGMENTS: usize = 3;

/// The undeformed capsule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capsule {
    /// Radius `r0` of the stress-free sphere (any length unit; dimensional
    /// helpers take metres).
    pub radius: f64,
    /// Uniform pre-inflation stretch `λs ≥ 1` (1: the liquid is isotonic and
    /// the membrane initially stress free, as assumed in seed 001, Section IV A).
    pub prestretch: f64,
}

impl Capsule {
    /// The paper's microcapsule: `r0 = 32.5 µm` (65 µm diameter), `λs = 1`.
    pub const LIU_1996: Capsule = Capsule { radius: 32.5e-6, prestretch: 1.0 };

    pub fn new(radius: f64, prestretch: f64) -> Result<Self, CompressionError> {
        let c = Capsule { radius, prestretch };
        c.validate()?;
        Ok(c)
    }

    pub fn validate(&self) -> Result<(), CompressionError> {
        if !(self.radius > 0.0 && self.radius.is_finite() && self.prestretch >= 1.0 && self.prestretch < 3.0) {
            return Err(CompressionError::InvalidCapsule { radius: self.radius, prestretch: self.prestretch });
        }
        Ok(())
    }
}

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
    #[error("shooting did not converge at approach α = {alpha} (residual {residual:.3e} after {iterations} Newton iterations); the law may be outside its physical range there or the membrane may go slack")]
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
pub struct ProfilePoint {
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

/// First failure met inside a right-hand side (the integrator cannot return one).
#[derive(Debug, Clone)]
enum Failure {
    Material(MaterialError),
    /// A non-positive meridional tension or stiffness: the membrane goes slack.
    Slack,
}

type FailureCell = RefCell<Option<Failure>>;

/// Tensions per modulus and the two derivatives the shooting needs.
struct Tens {
    t1: f64,
    t2: f64,
    d11: f64,
    d12: f64,
}

fn tens<L: MembraneLaw + ?Sized>(law: &L, inv_mu: f64, l1: f64, l2: f64) -> Result<Tens, Failure> {
    let r = law.tensions(l1, l2).map_err(Failure::Material)?;
    let t = Tens { t1: r.t1 * inv_mu, t2: r.t2 * inv_mu, d11: r.dt1_dl1 * inv_mu, d12: r.dt1_dl2 * inv_mu };
    if !(t.d11 > 0.0 && t.t1.is_finite() && t.t2.is_finite()) {
        return Err(Failure::Slack);
    }
    Ok(t)
}

/// `1 − cos x` without cancellation.
fn one_m_cos(x: f64) -> f64 {
    let s = (0.5 * x).sin();
    2.0 * s * s
}

/// `λ1'` from the tangential equilibrium `(sin ψ t1)' = t2 cos φ`, with
/// `λ2' = (λ1 cos φ − λ2 cos ψ)/sin ψ`; `cos φ = 1` in contact.
fn lambda1_rate(t: &Tens, l1: f64, l2: f64, psi: f64, cos_phi: f64, one_m_cos_phi: f64) -> f64 {
    let (s, omc) = (psi.sin(), one_m_cos(psi));
    // t2 cos φ − t1 cos ψ and λ1 cos φ − λ2 cos ψ, grouped to avoid cancellation
    // near the pole where all the stretches are close.
    let a = (t.t2 - t.t1) - t.t2 * one_m_cos_phi + t.t1 * omc;
    let b = (l1 - l2) - l1 * one_m_cos_phi + l2 * omc;
    let _ = cos_phi;
    (a - t.d12 * b) / (s * t.d11)
}

struct ContactRhs<'a, 'f, L: MembraneLaw + ?Sized> {
    law: &'a L,
    inv_mu: f64,
    failure: &'f FailureCell,
}

impl<L: MembraneLaw + ?Sized> System<f64, ContactState> for ContactRhs<'_, '_, L> {
    fn system(&self, _x: f64, y: &ContactState, dy: &mut ContactState) {
        let (d, l1, psi) = (y[0], y[1], y[2]);
        let l2 = d / psi.sin();
        match tens(self.law, self.inv_mu, l1, l2) {
            Ok(t) => {
                dy[0] = l1;
                dy[1] = lambda1_rate(&t, l1, l2, psi, 1.0, 0.0);
                dy[2] = 1.0;
            }
            Err(e) => {
                self.failure.borrow_mut().get_or_insert(e);
                dy.fill(0.0);
            }
        }
    }
    fn solout(&mut self, _x: f64, _y: &ContactState, _dy: &ContactState) -> bool {
        self.failure.borrow().is_some()
    }
}

struct FreeRhs<'a, 'f, L: MembraneLaw + ?Sized> {
    law: &'a L,
    inv_mu: f64,
    /// `P r0/μ`.
    pressure: f64,
    failure: &'f FailureCell,
}

/// `dφ/dψ` from the normal equilibrium, and the tensions.
fn turning_rate<L: MembraneLaw + ?Sized>(
    law: &L,
    inv_mu: f64,
    pressure: f64,
    l1: f64,
    l2: f64,
    psi: f64,
    phi: f64,
) -> Result<(f64, Tens), Failure> {
    let t = tens(law, inv_mu, l1, l2)?;
    if t.t1.is_nan() || t.t1 <= 0.0 {
        return Err(Failure::Slack);
    }
    let rate = (pressure * l1 * l2 - t.t2 * phi.sin() / psi.sin()) / t.t1;
    if !(rate > 0.0 && rate.is_finite()) {
        // An inflected meridian cannot be parameterised by φ (and is not a
        // compressed capsule).
        return Err(Failure::Slack);
    }
    Ok((rate, t))
}

impl<L: MembraneLaw + ?Sized> System<f64, FreeState> for FreeRhs<'_, '_, L> {
    /// Derivatives with respect to `τ = ψ + φ`: the `ψ`-derivatives times
    /// `dψ/dτ = 1/(1 + dφ/dψ)`.
    fn system(&self, _x: f64, y: &FreeState, dy: &mut FreeState) {
        let (d, l1, psi, phi) = (y[0], y[2], y[4], y[5]);
        let l2 = d / psi.sin();
        match turning_rate(self.law, self.inv_mu, self.pressure, l1, l2, psi, phi) {
            Ok((rate, t)) => {
                let m = 1.0 / (1.0 + rate);
                let (sf, cf) = phi.sin_cos();
                dy[0] = m * l1 * cf;
                dy[1] = -m * l1 * sf;
                dy[2] = m * lambda1_rate(&t, l1, l2, psi, cf, one_m_cos(phi));
                dy[3] = m * d * d * l1 * sf;
                dy[4] = m;
                dy[5] = m * rate;
            }
            Err(e) => {
                self.failure.borrow_mut().get_or_insert(e);
                dy.fill(0.0);
            }
        }
    }
    fn solout(&mut self, _x: f64, _y: &FreeState, _dy: &FreeState) -> bool {
        self.failure.borrow().is_some()
    }
}

/// Why a single shot failed.
#[derive(Debug, Clone)]
enum ShotError {
    Material(MaterialError),
    /// Slack membrane, integrator failure or non-finite result.
    Integration,
}

impl From<Failure> for ShotError {
    fn from(f: Failure) -> Self {
        match f {
            Failure::Material(e) => ShotError::Material(e),
            Failure::Slack => ShotError::Integration,
        }
    }
}

/// Physical shooting unknowns of formulation A.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Unknowns {
    pole_stretch: f64,
    contact_angle: f64,
    pressure: f64,
}

/// End states of one shot of formulation A.
#[derive(Debug, Clone, Copy)]
struct ShotEnd {
    contact: ContactState,
    free: FreeState,
}

/// A converged point of the continuation in scaled unknowns.
#[derive(Debug, Clone, Copy)]
struct Shot {
    alpha: f64,
    q: [f64; 3],
    /// End states when the shot was converged by multiple shooting (a single
    /// shot from `q` would amplify the integration error again).
    end: Option<ShotEnd>,
}

/// The parallel-plate compression solver for one law and capsule.
pub struct CompressionSolver<'a, L: MembraneLaw + ?Sized> {
    law: &'a L,
    capsule: Capsule,
    options: CompressionOptions,
}

/// Integrates `rhs` from `x0` to `x1` and returns the end state.
fn integrate<const N: usize, S: System<f64, SVector<f64, N>>>(
    rhs: S,
    x0: f64,
    x1: f64,
    y0: SVector<f64, N>,
    rtol: f64,
    atol: f64,
    failure: &FailureCell,
) -> Result<SVector<f64, N>, ShotError> {
    let mut stepper = Dop853::new(rhs, x0, x1, 1.0, y0, rtol, atol);
    stepper.set_output(OutputType::Sparse);
    let res = stepper.integrate();
    if let Some(f) = failure.take() {
        return Err(f.into());
    }
    res.map_err(|_| ShotError::Integration)?;
    let y = *stepper.y_out().last().ok_or(ShotError::Integration)?;
    if y.iter().all(|v| v.is_finite()) {
        Ok(y)
    } else {
        Err(ShotError::Integration)
    }
}

impl<'a, L: MembraneLaw + ?Sized> CompressionSolver<'a, L> {
    pub fn new(law: &'a L, capsule: Capsule, options: CompressionOptions) -> Result<Self, CompressionError> {
        capsule.validate()?;
        if !(options.rtol >= 1e-13 && options.rtol <= 1e-3) {
            return Err(CompressionError::InvalidTolerance { rtol: options.rtol });
        }
        Ok(Self { law, capsule, options })
    }

    pub fn capsule(&self) -> Capsule {
        self.capsule
    }

    fn inv_mu(&self) -> f64 {
        1.0 / self.law.modulus()
    }

    fn lambda_s(&self) -> f64 {
        self.capsule.prestretch
    }

    /// Pressure `P r0/μ` of the free inflated sphere: `2 t(λs, λs)/λs²`
    /// (Laplace's law `P = 2T/(r0 λs)` with `T = t/λs`).
    fn inflation_pressure(&self) -> Result<f64, MaterialError> {
        let ls = self.lambda_s();
        Ok(2.0 * self.law.tensions(ls, ls)?.t1 * self.inv_mu() / (ls * ls))
    }

    /// Scaled unknowns → physical: offsets from the inflated sphere over `α`
    /// for `λ0` and `P`, and `Γ/α^{1/2}` (the geometric contact angle of a
    /// plate cutting a sphere), so that they stay of order one.
    fn unscale(&self, alpha: f64, q: [f64; 3]) -> Result<Unknowns, MaterialError> {
        Ok(Unknowns {
            pole_stretch: self.lambda_s() + alpha * q[0],
            contact_angle: alpha.sqrt() * q[1],
            pressure: self.inflation_pressure()? + alpha * q[2],
        })
    }

    fn scale(&self, alpha: f64, u: Unknowns) -> Result<[f64; 3], MaterialError> {
        Ok([
            (u.pole_stretch - self.lambda_s()) / alpha,
            u.contact_angle / alpha.sqrt(),
            (u.pressure - self.inflation_pressure()?) / alpha,
        ])
    }

    fn tolerances(&self) -> (f64, f64) {
        (self.options.rtol, 1e-2 * self.options.rtol)
    }

    /// Initial contact state at `ψ0` from the pole series.
    fn pole_start(&self, lambda0: f64, psi0: f64) -> Result<ContactState, ShotError> {
        let r = self.law.tensions(lambda0, lambda0).map_err(ShotError::Material)?;
        if r.dt1_dl1.is_nan() || r.dt1_dl1 <= 0.0 {
            return Err(ShotError::Integration);
        }
        let c = 0.375 * (lambda0 / 6.0 + (r.t1 - lambda0 * r.dt1_dl2) / (2.0 * r.dt1_dl1));
        let d = lambda0 * psi0 + c / 3.0 * psi0.powi(3);
        Ok(ContactState::from([d, lambda0 + c * psi0 * psi0, psi0]))
    }

    fn pole_angle(gamma: f64) -> f64 {
        1e-3 * gamma
    }

    /// One shot of formulation A.
    fn shoot_raw(&self, alpha: f64, u: Unknowns) -> Result<ShotEnd, ShotError> {
        let g = u.contact_angle;
        if !(g > 0.0 && g < FRAC_PI_2 && u.pole_stretch > 0.0 && u.pressure.is_finite()) {
            return Err(ShotError::Integration);
        }
        let (rtol, atol) = self.tolerances();
        let psi0 = Self::pole_angle(g);
        let y0 = self.pole_start(u.pole_stretch, psi0)?;
        let failure = RefCell::new(None);
        let rhs = ContactRhs { law: self.law, inv_mu: self.inv_mu(), failure: &failure };
        let yc = integrate(rhs, psi0, g, y0, rtol, atol, &failure)?;
        let zeta0 = self.lambda_s() * (1.0 - alpha);
        let yf0 = FreeState::from([yc[0], zeta0, yc[1], 0.0, g, 0.0]);
        let rhs = FreeRhs { law: self.law, inv_mu: self.inv_mu(), pressure: u.pressure, failure: &failure };
        let yf = integrate(rhs, g, PI, yf0, rtol, atol, &failure)?;
        Ok(ShotEnd { contact: yc, free: yf })
    }

    /// Scaled residuals of formulation A at `τ = π`: `ψ = π/2` (then also
    /// `φ = π/2`: the meridian is vertical at the equator), the plate gap
    /// `η = 0` (over `α`) and the volume (over `α²`: the volume displaced by
    /// the plates is `O(α²)`).
    fn residual(&self, alpha: f64, end: &ShotEnd) -> [f64; 3] {
        let ls = self.lambda_s();
        let y = &end.free;
        [y[4] - FRAC_PI_2, y[1] / alpha, (y[3] - 2.0 / 3.0 * ls.powi(3)) / (alpha * alpha)]
    }

    fn shoot(&self, alpha: f64, q: [f64; 3]) -> Result<[f64; 3], ShotError> {
        let u = self.unscale(alpha, q).map_err(ShotError::Material)?;
        let end = self.shoot_raw(alpha, u)?;
        let f = self.residual(alpha, &end);
        if f.iter().all(|v| v.is_finite()) {
            Ok(f)
        } else {
            Err(ShotError::Integration)
        }
    }

    fn fd_jacobian(&self, alpha: f64, q: [f64; 3], f0: [f64; 3]) -> Result<Matrix3<f64>, ShotError> {
        let mut j = Matrix3::zeros();
        for k in 0..3 {
            let h = self.options.rtol.sqrt() * q[k].abs().max(1e-2);
            let mut qp = q;
            qp[k] += h;
            let fp = self.shoot(alpha, qp)?;
            for i in 0..3 {
                j[(i, k)] = (fp[i] - f0[i]) / h;
            }
        }
        Ok(j)
    }

    /// Damped Newton at fixed `α` from the guess `q`, with a fresh
    /// finite-difference Jacobian each iteration.
    ///
    /// Convergence is judged on the Newton step, not only on the residual:
    /// the free-region shooting has an exponentially growing mode (its
    /// amplification reaches ~10⁴ over the meridian of an initially stress-free
    /// capsule, whose tensions are small against the pressure), so the
    /// residual has a floor of about `10⁴ rtol` while the unknowns themselves
    /// are determined to about `rtol`.
    fn newton(&self, alpha: f64, mut q: [f64; 3]) -> Result<(Shot, usize, f64), ShotError> {
        let rtol = self.options.rtol;
        let ftol = (10.0 * rtol).max(1e-13);
        let step_tol = (10.0 * rtol).max(1e-13);
        let mut f = self.shoot(alpha, q)?;
        let mut size = f64::INFINITY;
        for it in 0..self.options.max_newton {
            let fnorm = norm3(f);
            if fnorm <= ftol {
                return Ok((Shot { alpha, q, end: None }, it, fnorm));
            }
            let j = self.fd_jacobian(alpha, q, f)?;
            let Some(dq) = j.lu().solve(&Vector3::new(-f[0], -f[1], -f[2])) else {
                return Err(ShotError::Integration);
            };
            size = (0..3).fold(0.0f64, |m, k| m.max(dq[k].abs() / (1.0 + q[k].abs())));
            if size <= step_tol {
                let qn = [q[0] + dq[0], q[1] + dq[1], q[2] + dq[2]];
                let fn_ = self.shoot(alpha, qn).unwrap_or(f);
                return Ok((Shot { alpha, q: qn, end: None }, it + 1, norm3(fn_)));
            }
            let mut step = 1.0;
            let mut accepted = None;
            for _ in 0..12 {
                let qt = [q[0] + step * dq[0], q[1] + step * dq[1], q[2] + step * dq[2]];
                if let Ok(ft) = self.shoot(alpha, qt) {
                    if norm3(ft) < (1.0 - 1e-4 * step) * fnorm {
                        accepted = Some((qt, ft));
                        break;
                    }
                }
                step *= 0.5;
            }
            match accepted {
                Some((qn, fnew)) => {
                    q = qn;
                    f = fnew;
                }
                // The residual's noise floor: the step is already negligible.
                None if size <= 1e4 * step_tol => return Ok((Shot { alpha, q, end: None }, it + 1, fnorm)),
                None => return Err(ShotError::Integration),
            }
        }
        if size <= 1e3 * step_tol {
            // Stalled at the noise floor with negligible steps.
            return Ok((Shot { alpha, q, end: None }, self.options.max_newton, norm3(f)));
        }
        Err(ShotError::Integration)
    }

    /// Break points `τ_k = Γ + (π − Γ) k/n` of the free region in the
    /// multiple-shooting formulation.
    fn free_breaks(gamma: f64) -> [f64; FREE_SEGMENTS + 1] {
        std::array::from_fn(|k| gamma + (PI - gamma) * k as f64 / FREE_SEGMENTS as f64)
    }

    /// Multiple shooting of formulation A: the free region is split into
    /// [`FREE_SEGMENTS`] segments in `τ`, each started from its own unknown
    /// state (`z[3 + 6(k−1)..]` for segment `k ≥ 1`); the residuals are the
    /// three end conditions followed by the state jumps at the break points.
    /// Each segment amplifies the integration error by only its own share of
    /// the growing mode's gain.
    fn shoot_multiple(&self, alpha: f64, z: &[f64]) -> Result<(Vec<f64>, ShotEnd), ShotError> {
        let u = self.unscale(alpha, [z[0], z[1], z[2]]).map_err(ShotError::Material)?;
        let g = u.contact_angle;
        if !(g > 0.0 && g < FRAC_PI_2 && u.pole_stretch > 0.0 && u.pressure.is_finite()) {
            return Err(ShotError::Integration);
        }
        let (rtol, atol) = self.tolerances();
        let psi0 = Self::pole_angle(g);
        let y0 = self.pole_start(u.pole_stretch, psi0)?;
        let failure = RefCell::new(None);
        let rhs = ContactRhs { law: self.law, inv_mu: self.inv_mu(), failure: &failure };
        let yc = integrate(rhs, psi0, g, y0, rtol, atol, &failure)?;
        let zeta0 = self.lambda_s() * (1.0 - alpha);
        let breaks = Self::free_breaks(g);
        let free = |y: FreeState, a: f64, b: f64| {
            let rhs = FreeRhs { law: self.law, inv_mu: self.inv_mu(), pressure: u.pressure, failure: &failure };
            integrate(rhs, a, b, y, rtol, atol, &failure)
        };
        let mut y = free(FreeState::from([yc[0], zeta0, yc[1], 0.0, g, 0.0]), breaks[0], breaks[1])?;
        let mut jumps = Vec::with_capacity(6 * (FREE_SEGMENTS - 1));
        for k in 1..FREE_SEGMENTS {
            let start = FreeState::from_column_slice(&z[3 + 6 * (k - 1)..3 + 6 * k]);
            jumps.extend((0..6).map(|i| y[i] - start[i]));
            y = free(start, breaks[k], breaks[k + 1])?;
        }
        let end = ShotEnd { contact: yc, free: y };
        let mut f = self.residual(alpha, &end).to_vec();
        f.extend(jumps);
        if f.iter().all(|v| v.is_finite()) {
            Ok((f, end))
        } else {
            Err(ShotError::Integration)
        }
    }

    /// Initial break-point states for [`Self::shoot_multiple`]: a single shot
    /// from `q`, sampled at the break points.
    fn multiple_guess(&self, alpha: f64, q: [f64; 3]) -> Result<Vec<f64>, ShotError> {
        let u = self.unscale(alpha, q).map_err(ShotError::Material)?;
        let g = u.contact_angle;
        if !(g > 0.0 && g < FRAC_PI_2 && u.pole_stretch > 0.0) {
            return Err(ShotError::Integration);
        }
        let (rtol, atol) = self.tolerances();
        let psi0 = Self::pole_angle(g);
        let y0 = self.pole_start(u.pole_stretch, psi0)?;
        let failure = RefCell::new(None);
        let rhs = ContactRhs { law: self.law, inv_mu: self.inv_mu(), failure: &failure };
        let yc = integrate(rhs, psi0, g, y0, rtol, atol, &failure)?;
        let breaks = Self::free_breaks(g);
        let mut y = FreeState::from([yc[0], self.lambda_s() * (1.0 - alpha), yc[1], 0.0, g, 0.0]);
        let mut z = q.to_vec();
        for k in 1..FREE_SEGMENTS {
            let rhs = FreeRhs { law: self.law, inv_mu: self.inv_mu(), pressure: u.pressure, failure: &failure };
            y = integrate(rhs, breaks[k - 1], breaks[k], y, rtol, atol, &failure)?;
            z.extend(y.iter());
        }
        Ok(z)
    }

    /// Damped Newton on the multiple-shooting unknowns (the fallback of
    /// [`Self::newton`] where the single shot's growing mode stalls it),
    /// with the same convergence tests.
    fn newton_multiple(&self, alpha: f64, q: [f64; 3]) -> Result<(Shot, usize, f64), ShotError> {
        let rtol = self.options.rtol;
        let ftol = (10.0 * rtol).max(1e-13);
        let step_tol = (10.0 * rtol).max(1e-13);
        let mut z = self.multiple_guess(alpha, q)?;
        let n = z.len();
        let maxnorm = |f: &[f64]| f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let (mut f, mut end) = self.shoot_multiple(alpha, &z)?;
        let done = |z: &[f64], end: ShotEnd| Shot { alpha, q: [z[0], z[1], z[2]], end: Some(end) };
        for it in 0..self.options.max_newton {
            let fnorm = maxnorm(&f);
            if fnorm <= ftol {
                return Ok((done(&z, end), it, fnorm));
            }
            let mut j = DMatrix::zeros(n, n);
            for k in 0..n {
                let h = rtol.sqrt() * z[k].abs().max(1e-2);
                let mut zp = z.clone();
                zp[k] += h;
                let (fp, _) = self.shoot_multiple(alpha, &zp)?;
                for i in 0..n {
                    j[(i, k)] = (fp[i] - f[i]) / h;
                }
            }
            let rhs = nalgebra::DVector::from_iterator(n, f.iter().map(|v| -v));
            let Some(dz) = j.lu().solve(&rhs) else {
                return Err(ShotError::Integration);
            };
            let size = (0..n).fold(0.0f64, |m, k| m.max(dz[k].abs() / (1.0 + z[k].abs())));
            if size <= step_tol {
                let zn: Vec<f64> = (0..n).map(|k| z[k] + dz[k]).collect();
                return match self.shoot_multiple(alpha, &zn) {
                    Ok((fz, ez)) => Ok((done(&zn, ez), it + 1, maxnorm(&fz))),
                    Err(_) => Ok((done(&z, end), it + 1, fnorm)),
                };
            }
            let mut step = 1.0;
            let mut accepted = None;
            for _ in 0..12 {
                let zt: Vec<f64> = (0..n).map(|k| z[k] + step * dz[k]).collect();
                if let Ok((ft, et)) = self.shoot_multiple(alpha, &zt) {
                    if maxnorm(&ft) < (1.0 - 1e-4 * step) * fnorm {
                        accepted = Some((zt, ft, et));
                        break;
                    }
                }
                step *= 0.5;
            }
            match accepted {
                Some((zn, fz, ez)) => {
                    z = zn;
                    f = fz;
                    end = ez;
                }
                None if size <= 1e4 * step_tol => return Ok((done(&z, end), it + 1, fnorm)),
                None => return Err(ShotError::Integration),
            }
        }
        Err(ShotError::Integration)
    }

    /// A first solution near `α`. For a clearly pre-inflated capsule the
    /// inflated sphere is a good guess (`λ0 = λs`, `P` = inflation pressure,
    /// `Γ ≈ α^{1/2}`). Near `λs = 1` the contact problem degenerates at small
    /// approach (the membrane starts stress free), so the first solution is
    /// reached by a homotopy: solve a capsule inflated to `λs + 0.3` at
    /// `α = 0.01`, continue it in `α` to [`BOOTSTRAP_ALPHA`], then deflate it
    /// to the requested `λs` at fixed approach.
    fn bootstrap(&self, alpha: f64) -> Result<Shot, CompressionError> {
        let mut last = None;
        if self.lambda_s() >= 1.1 {
            for &g in &[1.0, 0.5, 2.0] {
                match self.newton(alpha, [0.0, g, 0.0]) {
                    Ok((shot, _, _)) => return Ok(shot),
                    Err(e) => last = Some(e),
                }
            }
        }
        let _ = last;
        self.homotopy_bootstrap()
    }

    fn with_prestretch(&self, prestretch: f64) -> CompressionSolver<'a, L> {
        CompressionSolver { law: self.law, capsule: Capsule { prestretch, ..self.capsule }, options: self.options }
    }

    fn homotopy_bootstrap(&self) -> Result<Shot, CompressionError> {
        let target = self.lambda_s();
        let a0 = 0.01;
        let alpha = BOOTSTRAP_ALPHA;
        let mut ls = target + 0.3;
        let start = self.with_prestretch(ls);
        let first = start.newton(a0, [0.0, 1.0, 0.0]).map_err(|e| self.shot_error(a0, Some(e)))?.0;
        let mut history = vec![first];
        let (mut shot, _, _) = start.continue_to(alpha, &mut history, 0)?;
        let mut u = start.unscale(alpha, shot.q).map_err(|source| CompressionError::Material { alpha, source })?;
        // Deflate in steps; the unknowns are carried as offsets from the inflated
        // sphere of the current λs, which vary smoothly with λs.
        let mut step = 0.05;
        let mut prev: Option<(f64, [f64; 3])> = None;
        while ls > target {
            let next = (ls - step).max(target);
            let cur = self.with_prestretch(ls);
            let off = cur.scale(alpha, u).map_err(|source| CompressionError::Material { alpha, source })?;
            let guess = match prev {
                Some((lp, qp)) if lp != ls => {
                    let t = (next - ls) / (ls - lp);
                    [0, 1, 2].map(|k| off[k] + t * (off[k] - qp[k]))
                }
                _ => off,
            };
            let nxt = self.with_prestretch(next);
            match nxt.newton(alpha, guess) {
                Ok((s, _, _)) => {
                    prev = Some((ls, off));
                    ls = next;
                    shot = s;
                    u = nxt.unscale(alpha, s.q).map_err(|source| CompressionError::Material { alpha, source })?;
                    step = (step * 1.5).min(0.1);
                }
                Err(e) => {
                    step *= 0.5;
                    if step < 1e-4 {
                        return Err(self.shot_error(alpha, Some(e)));
                    }
                }
            }
        }
        Ok(shot)
    }

    fn shot_error(&self, alpha: f64, e: Option<ShotError>) -> CompressionError {
        match e {
            Some(ShotError::Material(source)) => CompressionError::Material { alpha, source },
            _ => CompressionError::NoConvergence { alpha, residual: f64::NAN, iterations: self.options.max_newton },
        }
    }

    fn check_alpha(alpha: f64) -> Result<(), CompressionError> {
        if alpha > 0.0 && alpha < 1.0 {
            Ok(())
        } else {
            Err(CompressionError::InvalidApproach { alpha })
        }
    }

    /// Solves one approach (continuation from a small approach internally).
    pub fn solve(&self, alpha: f64) -> Result<CompressionSolution, CompressionError> {
        Ok(self.solve_curve(&[alpha])?.remove(0))
    }

    /// Solves a force–approach curve by continuation in `α`. Approaches may
    /// come in any order and repeat; results are returned in input order.
    pub fn solve_curve(&self, alphas: &[f64]) -> Result<Vec<CompressionSolution>, CompressionError> {
        for &a in alphas {
            Self::check_alpha(a)?;
        }
        let mut order: Vec<usize> = (0..alphas.len()).collect();
        order.sort_by(|&i, &j| alphas[i].total_cmp(&alphas[j]));
        let mut out: Vec<Option<CompressionSolution>> = vec![None; alphas.len()];
        let mut history: Vec<Shot> = Vec::with_capacity(2);
        let mut prev: Option<CompressionSolution> = None;
        for &i in &order {
            let alpha = alphas[i];
            if let Some(p) = prev.filter(|p| p.alpha == alpha) {
                out[i] = Some(p);
                continue;
            }
            if history.is_empty() {
                let a0 = if self.lambda_s() >= 1.1 { alpha.min(0.02) } else { BOOTSTRAP_ALPHA };
                history.push(self.bootstrap(a0)?);
            }
            let (shot, iters, fnorm) = self.continue_to(alpha, &mut history, 0)?;
            let sol = self.solution(shot, iters, fnorm)?;
            out[i] = Some(sol);
            prev = Some(sol);
        }
        Ok(out.into_iter().map(|s| s.expect("every approach solved")).collect())
    }

    /// Continuation step to `α` with a secant predictor (in `ln α`); halves
    /// the step on failure.
    fn continue_to(
        &self,
        alpha: f64,
        history: &mut Vec<Shot>,
        level: usize,
    ) -> Result<(Shot, usize, f64), CompressionError> {
        let last = *history.last().expect("history seeded");
        if last.alpha == alpha {
            return Ok((last, 0, 0.0));
        }
        // Long steps are split so that the secant predictor stays accurate.
        let ratio = alpha / last.alpha;
        if level == 0 && !(0.5..=2.0).contains(&ratio) {
            let n = (ratio.ln().abs() / 2f64.ln()).ceil() as usize;
            for k in 1..n {
                let a = last.alpha * ratio.powf(k as f64 / n as f64);
                self.continue_to(a, history, 1)?;
            }
            return self.continue_to(alpha, history, 1);
        }
        if level == 0 && (alpha - last.alpha).abs() > 0.1 {
            let mid = 0.5 * (alpha + last.alpha);
            self.continue_to(mid, history, 1)?;
            return self.continue_to(alpha, history, 1);
        }
        let guess = predict(history, alpha);
        let attempt = self.newton(alpha, guess).or_else(|_| self.newton_multiple(alpha, guess));
        match attempt {
            Ok((shot, it, fnorm)) => {
                if history.len() == 2 {
                    history.remove(0);
                }
                history.push(shot);
                Ok((shot, it, fnorm))
            }
            Err(e) => {
                if level >= 14 {
                    return Err(self.shot_error(alpha, Some(e)));
                }
                let mid = 0.5 * (last.alpha + alpha);
                self.continue_to(mid, history, level + 1)?;
                self.continue_to(alpha, history, level + 1)
            }
        }
    }

    fn solution(&self, shot: Shot, iterations: usize, fnorm: f64) -> Result<CompressionSolution, CompressionError> {
        let alpha = shot.alpha;
        let material = |source| CompressionError::Material { alpha, source };
        let u = self.unscale(alpha, shot.q).map_err(material)?;
        let end = match shot.end {
            Some(end) => end,
            None => self.shoot_raw(alpha, u).map_err(|e| self.shot_error(alpha, Some(e)))?,
        };
        self.assemble(alpha, u, &end, iterations, fnorm)
    }

    fn assemble(
        &self,
        alpha: f64,
        u: Unknowns,
        end: &ShotEnd,
        iterations: usize,
        residual: f64,
    ) -> Result<CompressionSolution, CompressionError> {
        let ls = self.lambda_s();
        let material = |source| CompressionError::Material { alpha, source };
        let rc = end.contact[0];
        let rbar = end.free[0];
        let l1e = end.free[2];
        let r = self.law.tensions(l1e, rbar).map_err(material)?;
        // At the equator ψ = π/2, so λ2 = δ̄.
        let t1 = r.t1 * self.inv_mu() / rbar;
        let t2 = r.t2 * self.inv_mu() / l1e;
        let force = PI * u.pressure * rc * rc;
        let global = PI * u.pressure * rbar * rbar - 2.0 * PI * rbar * t1;
        Ok(CompressionSolution {
            alpha,
            prestretch: ls,
            force,
            pressure: u.pressure,
            contact_angle: u.contact_angle,
            contact_radius: rc,
            lateral_extension: rbar,
            pole_stretch: u.pole_stretch,
            equator_t1: t1,
            equator_t2: t2,
            volume_ratio: end.free[3] / (2.0 / 3.0 * ls.powi(3)),
            equilibrium_defect: (force - global).abs(),
            newton_iterations: iterations,
            residual,
        })
    }

    /// Deformed meridian of a converged solution at `n_contact` equally spaced
    /// angles in `[0, Γ]` and `n_free` in `[Γ, π/2]`, integrating node to node
    /// (values at the nodes are as accurate as the force). The pole point is
    /// the series value.
    pub fn profile(
        &self,
        sol: &CompressionSolution,
        n_contact: usize,
        n_free: usize,
    ) -> Result<Vec<ProfilePoint>, CompressionError> {
        let alpha = sol.alpha;
        let err = |e| self.shot_error(alpha, Some(e));
        let material = |source| CompressionError::Material { alpha, source };
        let (rtol, atol) = self.tolerances();
        let g = sol.contact_angle;
        let psi0 = Self::pole_angle(g);
        let eta_plate = self.lambda_s() * (1.0 - alpha);
        let mut pts = Vec::with_capacity(n_contact + n_free);
        let inv_mu = self.inv_mu();
        let point = |psi: f64,
                     rho: f64,
                     eta: f64,
                     phi: f64,
                     l1: f64,
                     in_contact: bool|
         -> Result<ProfilePoint, CompressionError> {
            let l2 = if psi > 0.0 { rho / psi.sin() } else { l1 };
            let r = self.law.tensions(l1, l2).map_err(material)?;
            Ok(ProfilePoint {
                psi,
                rho,
                eta,
                phi,
                lambda1: l1,
                lambda2: l2,
                tension1: r.t1 * inv_mu / l2,
                tension2: r.t2 * inv_mu / l1,
                in_contact,
            })
        };
        pts.push(point(0.0, 0.0, eta_plate, 0.0, sol.pole_stretch, true)?);
        let mut y = self.pole_start(sol.pole_stretch, psi0).map_err(err)?;
        let mut x = psi0;
        let n_contact = n_contact.max(2);
        for k in 1..n_contact {
            let target = g * k as f64 / (n_contact - 1) as f64;
            let failure = RefCell::new(None);
            let rhs = ContactRhs { law: self.law, inv_mu, failure: &failure };
            y = integrate(rhs, x, target, y, rtol, atol, &failure).map_err(err)?;
            x = target;
            pts.push(point(x, y[0], eta_plate, 0.0, y[1], true)?);
        }
        let mut yf = FreeState::from([y[0], eta_plate, y[1], 0.0, g, 0.0]);
        let n_free = n_free.max(2);
        let mut tau = g;
        for k in 1..n_free {
            let target = g + (PI - g) * k as f64 / (n_free - 1) as f64;
            let failure = RefCell::new(None);
            let rhs = FreeRhs { law: self.law, inv_mu, pressure: sol.pressure, failure: &failure };
            yf = integrate(rhs, tau, target, yf, rtol, atol, &failure).map_err(err)?;
            tau = target;
            pts.push(point(yf[4], yf[0], yf[1], yf[5], yf[2], false)?);
        }
        Ok(pts)
    }
}

fn predict(history: &[Shot], alpha: f64) -> [f64; 3] {
    match history {
        [a, b] if b.alpha != a.alpha => {
            let t = (alpha.ln() - b.alpha.ln()) / (b.alpha.ln() - a.alpha.ln());
            [0, 1, 2].map(|k| b.q[k] + t * (b.q[k] - a.q[k]))
        }
        [.., b] => b.q,
        [] => unreachable!("history seeded before prediction"),
    }
}

fn norm3(f: [f64; 3]) -> f64 {
    f.iter().fold(0.0f64, |m, v| m.max(v.abs()))
}

/// `λ1` from `t1(λ1, λ2)/μ = target` by Newton's method (formulation B's
/// algebraic step; `t1` increases with `λ1`). `guess` is the warm start.
fn solve_lambda1<L: MembraneLaw + ?Sized>(
    law: &L,
    inv_mu: f64,
    target: f64,
    l2: f64,
    guess: f64,
) -> Result<(f64, Tens), Failure> {
    let mut l1 = guess;
    for _ in 0..60 {
        let t = tens(law, inv_mu, l1, l2)?;
        let dl = (target - t.t1) / t.d11;
        let next = if l1 + dl > 0.0 { l1 + dl } else { 0.5 * l1 };
        if (next - l1).abs() <= 1e-15 * l1 {
            let t = tens(law, inv_mu, next, l2)?;
            return Ok((next, t));
        }
        l1 = next;
    }
    Err(Failure::Slack)
}

struct ContactRhsB<'a, 'f, L: MembraneLaw + ?Sized> {
    law: &'a L,
    inv_mu: f64,
    guess: std::cell::Cell<f64>,
    failure: &'f FailureCell,
}

impl<L: MembraneLaw + ?Sized> System<f64, ContactStateB> for ContactRhsB<'_, '_, L> {
    fn system(&self, _x: f64, y: &ContactStateB, dy: &mut ContactStateB) {
        let (d, h, psi) = (y[0], y[1], y[2]);
        let sp = psi.sin();
        let l2 = d / sp;
        match solve_lambda1(self.law, self.inv_mu, h / sp, l2, self.guess.get()) {
            Ok((l1, t)) => {
                self.guess.set(l1);
                dy[0] = l1;
                dy[1] = t.t2;
                dy[2] = 1.0;
            }
            Err(e) => {
                self.failure.borrow_mut().get_or_insert(e);
                dy.fill(0.0);
            }
        }
    }
    fn solout(&mut self, _x: f64, _y: &ContactStateB, _dy: &ContactStateB) -> bool {
        self.failure.borrow().is_some()
    }
}

struct FreeRhsB<'a, 'f, L: MembraneLaw + ?Sized> {
    law: &'a L,
    inv_mu: f64,
    pressure: f64,
    guess: std::cell::Cell<f64>,
    failure: &'f FailureCell,
}

impl<L: MembraneLaw + ?Sized> System<f64, FreeStateB> for FreeRhsB<'_, '_, L> {
    fn system(&self, _x: f64, y: &FreeStateB, dy: &mut FreeStateB) {
        let (d, phi, h, psi) = (y[0], y[2], y[3], y[5]);
        let sp = psi.sin();
        let l2 = d / sp;
        match solve_lambda1(self.law, self.inv_mu, h / sp, l2, self.guess.get()) {
            Ok((l1, t)) => {
                self.guess.set(l1);
                let (sf, cf) = phi.sin_cos();
                dy[0] = l1 * cf;
                dy[1] = -l1 * sf;
                dy[2] = (self.pressure * l1 * l2 - t.t2 * sf / sp) / t.t1;
                dy[3] = t.t2 * cf;
                dy[4] = d * d * l1 * sf;
                dy[5] = 1.0;
            }
            Err(e) => {
                self.failure.borrow_mut().get_or_insert(e);
                dy.fill(0.0);
            }
        }
    }
    fn solout(&mut self, _x: f64, _y: &FreeStateB, _dy: &FreeStateB) -> bool {
        self.failure.borrow().is_some()
    }
}

/// Result of formulation B at one prescribed contact angle.
#[derive(Debug, Clone, Copy)]
struct ShotB {
    alpha: f64,
    pole_stretch: f64,
    pressure: f64,
    contact_radius: f64,
    lateral_extension: f64,
}

impl<L: MembraneLaw + ?Sized> CompressionSolver<'_, L> {
    /// One shot of formulation B at prescribed `Γ`: returns the residuals
    /// `(φ(π/2) − π/2, (v − v0)/s²)` (`s` a scale) and the outputs.
    fn shoot_b(&self, gamma: f64, lambda0: f64, pressure: f64, scale: f64) -> Result<([f64; 2], ShotB), ShotError> {
        let (rtol, atol) = self.tolerances();
        let inv_mu = self.inv_mu();
        let psi0 = 5e-4 * gamma;
        let y = self.pole_start(lambda0, psi0)?;
        let t1 = tens(self.law, inv_mu, y[1], y[0] / psi0.sin()).map_err(ShotError::from)?.t1;
        let y0 = ContactStateB::from([y[0], psi0.sin() * t1, psi0]);
        let failure = RefCell::new(None);
        let rhs = ContactRhsB { law: self.law, inv_mu, guess: std::cell::Cell::new(y[1]), failure: &failure };
        let yc = integrate(rhs, psi0, gamma, y0, rtol, atol, &failure)?;
        let l2c = yc[0] / gamma.sin();
        let (l1c, _) = solve_lambda1(self.law, inv_mu, yc[1] / gamma.sin(), l2c, l2c).map_err(ShotError::from)?;
        let yf0 = FreeStateB::from([yc[0], 0.0, 0.0, yc[1], 0.0, gamma]);
        let rhs = FreeRhsB { law: self.law, inv_mu, pressure, guess: std::cell::Cell::new(l1c), failure: &failure };
        let yf = integrate(rhs, gamma, FRAC_PI_2, yf0, rtol, atol, &failure)?;
        let ls = self.lambda_s();
        let f = [yf[2] - FRAC_PI_2, (yf[4] - 2.0 / 3.0 * ls.powi(3)) / (scale * scale)];
        let out = ShotB {
            alpha: 1.0 + yf[1] / ls,
            pole_stretch: lambda0,
            pressure,
            contact_radius: yc[0],
            lateral_extension: yf[0],
        };
        if f.iter().chain([out.alpha].iter()).all(|v| v.is_finite()) {
            Ok((f, out))
        } else {
            Err(ShotError::Integration)
        }
    }

    /// Newton on `(λ0, P)` at prescribed `Γ` (formulation B).
    fn newton_b(&self, gamma: f64, mut x: [f64; 2], scale: f64) -> Result<ShotB, ShotError> {
        let tol = (10.0 * self.options.rtol).max(1e-13);
        let (mut f, mut out) = self.shoot_b(gamma, x[0], x[1], scale)?;
        for _ in 0..self.options.max_newton {
            let mut j = [[0.0; 2]; 2];
            for k in 0..2 {
                let h = self.options.rtol.sqrt() * x[k].abs().max(1e-2);
                let mut xp = x;
                xp[k] += h;
                let (fp, _) = self.shoot_b(gamma, xp[0], xp[1], scale)?;
                for i in 0..2 {
                    j[i][k] = (fp[i] - f[i]) / h;
                }
            }
            let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            if det == 0.0 || !det.is_finite() {
                return Err(ShotError::Integration);
            }
            let dx = [(-f[0] * j[1][1] + j[0][1] * f[1]) / det, (-j[0][0] * f[1] + j[1][0] * f[0]) / det];
            let mut step = 1.0;
            let fnorm = f[0].abs().max(f[1].abs());
            let mut accepted = false;
            for _ in 0..12 {
                let xt = [x[0] + step * dx[0], x[1] + step * dx[1]];
                if let Ok((ft, ot)) = self.shoot_b(gamma, xt[0], xt[1], scale) {
                    if ft[0].abs().max(ft[1].abs()) < fnorm || step < 1e-3 {
                        x = xt;
                        f = ft;
                        out = ot;
                        accepted = true;
                        break;
                    }
                }
                step *= 0.5;
            }
            let size = (dx[0].abs() / (1.0 + x[0].abs())).max(dx[1].abs() / (1.0 + x[1].abs()));
            if !accepted || size <= tol {
                return if size <= 1e4 * tol { Ok(out) } else { Err(ShotError::Integration) };
            }
        }
        Ok(out)
    }

    /// The same state by formulation B (see the module doc): Feng & Yang's
    /// prescribed contact angle, the first integral `H = sin ψ t1` with an inner
    /// solve for `λ1`, `ψ` as independent variable throughout, Newton on
    /// `(λ0, P)` and a secant iteration on `Γ` until `α` matches. It is started
    /// from formulation A's solution and exists to cross-check it; returns a
    /// solution whose `force`, `pressure`, `contact_angle`, `contact_radius`,
    /// `lateral_extension` and `pole_stretch` come from formulation B alone
    /// (the equator tensions and checks are not recomputed: NaN).
    pub fn solve_alternative(&self, reference: &CompressionSolution) -> Result<CompressionSolution, CompressionError> {
        let alpha = reference.alpha;
        Self::check_alpha(alpha)?;
        let err = |e| self.shot_error(alpha, Some(e));
        let mut x = [reference.pole_stretch, reference.pressure];
        let mut g0 = reference.contact_angle;
        let mut b0 = self.newton_b(g0, x, alpha).map_err(err)?;
        let mut g1 = g0 * (1.0 + 1e-4);
        let mut b1 = self.newton_b(g1, [b0.pole_stretch, b0.pressure], alpha).map_err(err)?;
        for it in 0..30 {
            let (e0, e1) = (b0.alpha - alpha, b1.alpha - alpha);
            if e1.abs() <= (10.0 * self.options.rtol).max(1e-13) || e1 == e0 {
                let force = PI * b1.pressure * b1.contact_radius * b1.contact_radius;
                return Ok(CompressionSolution {
                    alpha: b1.alpha,
                    prestretch: self.lambda_s(),
                    force,
                    pressure: b1.pressure,
                    contact_angle: g1,
                    contact_radius: b1.contact_radius,
                    lateral_extension: b1.lateral_extension,
                    pole_stretch: b1.pole_stretch,
                    equator_t1: f64::NAN,
                    equator_t2: f64::NAN,
                    volume_ratio: f64::NAN,
                    equilibrium_defect: f64::NAN,
                    newton_iterations: it,
                    residual: e1.abs(),
                });
            }
            let g2 = g1 - e1 * (g1 - g0) / (e1 - e0);
            x = [
                b1.pole_stretch + (b1.pole_stretch - b0.pole_stretch) * (g2 - g1) / (g1 - g0),
                b1.pressure + (b1.pressure - b0.pressure) * (g2 - g1) / (g1 - g0),
            ];
            let b2 = self.newton_b(g2, x, alpha).map_err(err)?;
            (g0, b0) = (g1, b1);
            (g1, b1) = (g2, b2);
        }
        Err(CompressionError::NoConvergence { alpha, residual: (b1.alpha - alpha).abs(), iterations: 30 })
    }
}

/// `Eh` of a law per unit of its modulus: the small-strain in-plane Young
/// modulus times thickness of an incompressible sheet, `Eh = (3/4) ∂t1/∂λ1`
/// at the identity (`∂t1/∂λ1 = 4Gh`, `E = 3G`). It is 3 for neo-Hookean and
/// Fung–Demiray and `3(1 + β)` for Mooney–Rivlin (`E = 6(C1 + C2)`).
pub fn young_thickness_per_modulus<L: MembraneLaw + ?Sized>(law: &L) -> Result<f64, MaterialError> {
    Ok(0.75 * law.tensions(1.0, 1.0)?.dt1_dl1 / law.modulus())
}

/// The law modulus `μ` (N/m) of a law kind with the given shape parameters
/// whose small-strain `Eh` equals `young_pa × thickness_m`.
pub fn modulus_for_young(kind: LawKind, shape: &[f64], young_pa: f64, thickness_m: f64) -> Result<f64, MaterialError> {
    let mut p = vec![1.0];
    p.extend_from_slice(shape);
    let unit = kind.build(&p)?;
    Ok(young_pa * thickness_m / young_thickness_per_modulus(&unit)?)
}

/// Parallel-plate compression as a forward model for [`crate::identify::fit`]:
/// `x` = dimensionless approach `α`, `y` = plate force (N).
///
/// Parameters θ, in order: the law modulus `μ` in N/m (`= 2C1h` for
/// Mooney–Rivlin and neo-Hookean; [`modulus_for_young`] converts from `E`
/// and `h`), then the law's shape parameters (`gamma` for Fung–Demiray,
/// `beta` for Mooney–Rivlin) unless they are fixed with
/// [`CompressionModel::fix_shape`] (Liu et al. fix `β = 0.1`), then an
/// optional force offset `offset_N` (default on: it absorbs a transducer
/// zero, as in [`crate::identify::fit::IndentationModel`]; a contact-point offset in
/// `α` would be the other natural nuisance parameter but makes the model
/// non-linear in it and is not provided). The force is linear in `μ`:
/// `F = μ r0 F̂(α; shape)`, so the `μ` and offset columns of the Jacobian
/// are exact and the robust start is a linear least-squares problem per
/// shape-grid value.
pub struct CompressionModel {
    pub law: LawKind,
    /// Capsule with its radius in metres.
    pub capsule: Capsule,
    pub options: CompressionOptions,
    fixed_shape: Option<Vec<f64>>,
    with_offset: bool,
    /// Last unit-modulus curve (`F/μ` in metres).
    cache: CurveCache,
}

impl CompressionModel {
    pub fn new(law: LawKind, capsule: Capsule, options: CompressionOptions) -> Self {
        Self { law, capsule, options, fixed_shape: None, with_offset: true, cache: CurveCache::default() }
    }

    /// Holds the shape parameters at the given values (not fitted).
    pub fn fix_shape(mut self, shape: &[f64]) -> Self {
        self.fixed_shape = Some(shape.to_vec());
        self
    }

    /// Whether a force offset is fitted (default true).
    pub fn with_offset(mut self, on: bool) -> Self {
        self.with_offset = on;
        self
    }

    fn n_shape_free(&self) -> usize {
        if self.fixed_shape.is_some() {
            0
        } else {
            self.law.shape_names().len()
        }
    }

    fn shape_of(&self, theta: &[f64]) -> Vec<f64> {
        match &self.fixed_shape {
            Some(s) => s.clone(),
            None => theta[1..1 + self.law.shape_names().len()].to_vec(),
        }
    }

    /// Force per unit modulus (m): `r0 F̂(α; shape)`.
    pub fn unit_curve(&self, shape: &[f64], x: &[f64]) -> Result<Vec<f64>, FitError> {
        self.cache.get_or_solve(shape, x, || {
            let mut p = vec![1.0];
            p.extend_from_slice(shape);
            let law = self.law.build(&p)?;
            let solver = CompressionSolver::new(&law, self.capsule, self.options).map_err(to_fit)?;
            let r0 = self.capsule.radius;
            Ok(solver.solve_curve(x).map_err(to_fit)?.iter().map(|s| s.force * r0).collect())
        })
    }

    fn shape_grid(&self) -> Vec<Vec<f64>> {
        if let Some(s) = &self.fixed_shape {
            return vec![s.clone()];
        }
        match self.law {
            LawKind::FungDemiray => [0.0, 0.5, 1.0, 2.0, 4.0].iter().map(|&g| vec![g]).collect(),
            LawKind::MooneyRivlin => [0.0, 0.1, 0.3, 1.0].iter().map(|&b| vec![b]).collect(),
            LawKind::NeoHookean => vec![vec![]],
        }
    }
}

fn to_fit(e: CompressionError) -> FitError {
    FitError::NoConvergence(format!("compression forward model: {e}"))
}

impl ForwardModel for CompressionModel {
    fn param_names(&self) -> Vec<String> {
        let mut v = vec!["mu_N_per_m".to_string()];
        if self.fixed_shape.is_none() {
            v.extend(self.law.shape_names().iter().map(|s| s.to_string()));
        }
        if self.with_offset {
            v.push("offset_N".into());
        }
        v
    }

    fn predict(&self, theta: &[f64], x: &[f64]) -> Result<Vec<f64>, FitError> {
        let f = self.unit_curve(&self.shape_of(theta), x)?;
        let off = if self.with_offset { theta[1 + self.n_shape_free()] } else { 0.0 };
        Ok(f.iter().map(|fi| theta[0] * fi + off).collect())
    }

    /// Exact columns for `μ` and the offset; shape columns by central
    /// differences (one-sided at a bound), step `10⁻⁴` of the value.
    fn jacobian(&self, theta: &[f64], x: &[f64]) -> Result<DMatrix<f64>, FitError> {
        let ns = self.n_shape_free();
        let shape = self.shape_of(theta);
        let base = self.unit_curve(&shape, x)?;
        let mut j = DMatrix::zeros(x.len(), theta.len());
        for (i, &b) in base.iter().enumerate() {
            j[(i, 0)] = b;
            if self.with_offset {
                j[(i, 1 + ns)] = 1.0;
            }
        }
        for k in 0..ns {
            let h = 1e-4 * shape[k].abs().max(0.05);
            let (mut sp, mut sm) = (shape.clone(), shape.clone());
            sp[k] += h;
            sm[k] -= h;
            let (lo, step) = if sm[k] < 0.0 { (shape.clone(), h) } else { (sm, 2.0 * h) };
            let fp = self.unit_curve(&sp, x)?;
            let fm = self.unit_curve(&lo, x)?;
            for i in 0..x.len() {
                j[(i, 1 + k)] = theta[0] * (fp[i] - fm[i]) / step;
            }
        }
        self.unit_curve(&shape, x)?;
        Ok(j)
    }

    fn starts(&self, x: &[f64], y: &[f64]) -> Result<Vec<Vec<f64>>, FitError> {
        let mut scored = vec![];
        for shape in self.shape_grid() {
            let Ok(f) = self.unit_curve(&shape, x) else { continue };
            let (mu, off) = if self.with_offset {
                let n = f.len() as f64;
                let (sf, sy) = (f.iter().sum::<f64>(), y.iter().sum::<f64>());
                let sff: f64 = f.iter().map(|v| v * v).sum();
                let sfy: f64 = f.iter().zip(y).map(|(a, b)| a * b).sum();
                let det = n * sff - sf * sf;
                if det == 0.0 || det.is_nan() {
                    continue;
                }
                let mu = (n * sfy - sf * sy) / det;
                (mu, (sy - mu * sf) / n)
            } else {
                let sff: f64 = f.iter().map(|v| v * v).sum();
                (f.iter().zip(y).map(|(a, b)| a * b).sum::<f64>() / sff, 0.0)
            };
            if mu.is_nan() || mu <= 0.0 {
                continue;
            }
            let ssr: f64 = f.iter().zip(y).map(|(a, b)| (mu * a + off - b).powi(2)).sum();
            let mut t = vec![mu];
            if self.fixed_shape.is_none() {
                t.extend(shape);
            }
            if self.with_offset {
                t.push(off);
            }
            scored.push((ssr, t));
        }
        if scored.is_empty() {
            return Err(FitError::NoConvergence("no starting point for the compression model".into()));
        }
        scored.sort_by(|a, b| a.0.total_cmp(&b.0));
        Ok(scored.into_iter().map(|(_, t)| t).collect())
    }

    fn project(&self, theta: &mut [f64]) {
        theta[0] = theta[0].max(1e-12);
        if self.fixed_shape.is_none() {
            for (k, (lo, hi)) in self.law.shape_ranges().iter().enumerate() {
                theta[1 + k] = theta[1 + k].clamp(*lo, 4.0 * hi);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::identify::fit::fit_model;
    use crate::mechanics::material::{FungDemiray, MooneyRivlin, NeoHookean};

    fn mr() -> MooneyRivlin {
        MooneyRivlin::new(1.0, 0.1).unwrap()
    }

    fn solver<L: MembraneLaw + ?Sized>(law: &L, ls: f64) -> CompressionSolver<'_, L> {
        CompressionSolver::new(law, Capsule::new(1.0, ls).unwrap(), CompressionOptions::default()).unwrap()
    }

    /// Seed 001 Table I (Mooney–Rivlin, β = 0.1, λs = 1). Our 40 % value is
    /// 1.8 % below the paper's 1.150 and the paper's 20 % state does not exist
    /// as a wrinkle-free membrane: the meridional tension at the contact edge
    /// falls to zero at α = 0.2061 (reference solver; ours reaches 0.21 and
    /// has no state at 0.20). The reference solver agrees with our values, and
    /// tests/compression.rs finds that Table I is a capsule pre-inflated by
    /// λs = 1.1 (module doc). The assertions pin our λs = 1 values.
    #[test]
    fn table_one_lateral_extension() {
        let law = mr();
        let s = solver(&law, 1.0);
        let sol = s.solve(0.4).unwrap();
        let paper = 1.150;
        eprintln!(
            "Table I, α = 40 %: ρ̄/r0 = {:.5} (paper {paper}; {:+.2} %)",
            sol.lateral_extension,
            100.0 * (sol.lateral_extension / paper - 1.0)
        );
        assert!((sol.lateral_extension / paper - 1.0).abs() < 0.02);
        assert!((sol.lateral_extension - 1.12952).abs() < 1e-4, "{}", sol.lateral_extension);
        let near = s.solve(0.25).unwrap();
        eprintln!("α = 25 %: ρ̄/r0 = {:.5} (paper at 20 %: 1.045)", near.lateral_extension);
        assert!(near.lateral_extension > 1.0 && near.lateral_extension < 1.045);
        let low = s.solve(0.2);
        eprintln!("α = 20 %: {low:?}");
        assert!(matches!(low, Err(CompressionError::NoConvergence { .. })), "{low:?}");
    }

    /// Where the single shot converges (α = 0.3, λs = 1), the
    /// multiple-shooting fallback started from a perturbed guess finds the
    /// same unknowns and outputs, and its segments join continuously.
    #[test]
    fn multiple_shooting_agrees_with_the_single_shot() {
        let law = mr();
        let s = solver(&law, 1.0);
        let single = s.solve(0.3).unwrap();
        let q = s
            .scale(
                0.3,
                Unknowns {
                    pole_stretch: single.pole_stretch,
                    contact_angle: single.contact_angle,
                    pressure: single.pressure,
                },
            )
            .unwrap();
        let guess = [q[0] * 1.01, q[1] * 0.99, q[2] * 1.01];
        let (shot, iterations, residual) = s.newton_multiple(0.3, guess).unwrap();
        let z = s.multiple_guess(0.3, shot.q).unwrap();
        assert_eq!(z.len(), 3 + 6 * (FREE_SEGMENTS - 1));
        let multiple = s.solution(shot, iterations, residual).unwrap();
        eprintln!("multiple shooting at α = 0.3: {iterations} iterations, residual {residual:.1e}");
        for (a, b) in [
            (multiple.force, single.force),
            (multiple.pressure, single.pressure),
            (multiple.lateral_extension, single.lateral_extension),
            (multiple.contact_angle, single.contact_angle),
        ] {
            assert!((a / b - 1.0).abs() < 1e-9, "{a} vs {b}");
        }
        assert!(residual < 1e-9);
    }

    #[test]
    fn converges_under_tolerance() {
        let law = mr();
        let reference = solver(&law, 1.0).solve(0.45).unwrap();
        let mut prev = f64::INFINITY;
        for &rtol in &[1e-9, 1e-10, 1e-11] {
            let s = CompressionSolver::new(&law, Capsule::new(1.0, 1.0).unwrap(), CompressionOptions::with_rtol(rtol))
                .unwrap();
            let sol = s.solve(0.45).unwrap();
            let err = ((sol.force - reference.force) / reference.force)
                .abs()
                .max(((sol.lateral_extension - reference.lateral_extension) / reference.lateral_extension).abs());
            eprintln!("rtol {rtol:e}: relative error {err:.3e}");
            assert!(err < 1e4 * rtol.max(1e-12) && err <= prev.max(1e-9), "rtol {rtol}: {err}");
            prev = err;
        }
    }

    #[test]
    fn second_formulation_agrees() {
        let law = mr();
        let nh = NeoHookean::new(1.0).unwrap();
        let cases: Vec<(&dyn MembraneLaw, f64, f64)> = vec![(&law, 1.0, 0.3), (&law, 1.0, 0.58), (&nh, 1.2, 0.15)];
        for (l, ls, alpha) in cases {
            let s = solver(l, ls);
            let a = s.solve(alpha).unwrap();
            let b = s.solve_alternative(&a).unwrap();
            let rel = |x: f64, y: f64| ((x - y) / y).abs();
            let worst = [
                rel(b.force, a.force),
                rel(b.pressure, a.pressure),
                rel(b.lateral_extension, a.lateral_extension),
                rel(b.contact_angle, a.contact_angle),
                rel(b.contact_radius, a.contact_radius),
                rel(b.pole_stretch, a.pole_stretch),
            ]
            .into_iter()
            .fold(0.0f64, f64::max);
            eprintln!(
                "{} λs {ls} α {alpha}: F {:.9} vs {:.9}, worst relative difference {worst:.2e}",
                l.name(),
                a.force,
                b.force
            );
            assert!((b.alpha - alpha).abs() < 1e-9);
            assert!(worst < 1e-5, "{worst}");
        }
    }

    /// Virtual work: with an incompressible content the plates' work is the
    /// only work done, so `F = dE/d(2η̄)`, i.e. `F/(μ r0) = (1/(2λs)) dÊ/dα`
    /// with `Ê = 4π ∫ w sin ψ dψ / μ` (both halves). An exact identity of the
    /// equilibrium, independent of the shooting.
    #[test]
    fn force_is_the_derivative_of_the_stored_energy() {
        let law = mr();
        let s = solver(&law, 1.0);
        let energy = |sol: &CompressionSolution| {
            let pts = s.profile(sol, 600, 2400).unwrap();
            let mut e = 0.0;
            let f = |p: &ProfilePoint| law.energy(p.lambda1, p.lambda2).unwrap() * p.psi.sin();
            for w in pts.windows(2) {
                e += 0.5 * (f(&w[0]) + f(&w[1])) * (w[1].psi - w[0].psi);
            }
            4.0 * PI * e
        };
        let (a, h) = (0.45, 1e-3);
        let sols = s.solve_curve(&[a - h, a, a + h]).unwrap();
        let dw = (energy(&sols[2]) - energy(&sols[0])) / (2.0 * h) / 2.0;
        eprintln!("α {a}: F/(μ r0) = {:.7}, virtual work {:.7}", sols[1].force, dw);
        assert!((dw / sols[1].force - 1.0).abs() < 1e-4);
        // Global equilibrium of the upper half.
        assert!(sols[1].equilibrium_defect < 1e-9 * sols[1].force);
    }

    /// Small-approach limit (pre-inflated capsule): the solution tends to the
    /// inflated sphere — pressure to Laplace's `P0 r0/μ = 2t(λs, λs)/λs²`,
    /// pole stretch and equatorial radius to `λs`, `Γ → 0` — with corrections
    /// linear in `α` (checked by the ratio of the deviations at `α` and `2α`),
    /// and the contact-disc identity `F = P π ρc²`.
    #[test]
    fn small_approach_limit_is_the_inflated_sphere() {
        let law = NeoHookean::new(1.0).unwrap();
        let ls = 1.3;
        let s = solver(&law, ls);
        let p0 = 2.0 * law.tensions(ls, ls).unwrap().t1 / (ls * ls);
        let sols = s.solve_curve(&[1e-3, 2e-3]).unwrap();
        for x in &sols {
            eprintln!(
                "α {}: P {:.8} (P0 {p0:.8}), λ0 {:.6}, ρ̄ {:.6}, Γ {:.5}",
                x.alpha, x.pressure, x.pole_stretch, x.lateral_extension, x.contact_angle
            );
            assert!((x.pressure / p0 - 1.0).abs() < 10.0 * x.alpha);
            assert!((x.pole_stretch / ls - 1.0).abs() < 10.0 * x.alpha);
            assert!((x.lateral_extension / ls - 1.0).abs() < 10.0 * x.alpha);
            assert!(x.contact_angle < 0.05);
            assert!((x.force - PI * x.pressure * x.contact_radius.powi(2)).abs() < 1e-14);
        }
        let ratio = (sols[1].pressure - p0) / (sols[0].pressure - p0);
        eprintln!("(P − P0) ratio at 2α vs α: {ratio:.3}");
        assert!((ratio - 2.0).abs() < 0.2, "{ratio}");
    }

    #[test]
    fn volume_is_conserved() {
        let law = mr();
        let s = solver(&law, 1.0);
        for alpha in [0.3, 0.55] {
            let sol = s.solve(alpha).unwrap();
            assert!((sol.volume_ratio - 1.0).abs() < 1e-9);
            // Independent quadrature of the profile: V/2 = ∫ π ρ² |dη|.
            let pts = s.profile(&sol, 3, 4000).unwrap();
            let free: Vec<&ProfilePoint> = pts.iter().filter(|p| !p.in_contact).collect();
            let mut v = 0.0;
            for w in free.windows(2) {
                v += PI * 0.5 * (w[0].rho.powi(2) + w[1].rho.powi(2)) * (w[0].eta - w[1].eta);
            }
            let v0 = 2.0 / 3.0 * PI;
            eprintln!("α {alpha}: half volume {v:.8} vs {v0:.8}");
            assert!((v / v0 - 1.0).abs() < 1e-6);
        }
    }

    /// Seed 001 Section IV B–C: the burst state (α = 58 %) of the 65 µm capsule.
    /// With the modulus their force fit determined (C1 = 16.08 MPa, h = 2 µm,
    /// μ = 2C1h = 64.3 N/m) we get T2 ≈ 0.64 N/cm at the equator (paper ≈ 1.04)
    /// and P ≈ 3.1 MPa (paper ≈ 26 kPa); with E = 2.69 MPa converted correctly
    /// (E = 6C1(1 + β)) the modulus is 39× smaller and so are P and T. The
    /// paper's two numbers are not mutually consistent (their ratio P r0/T2 =
    /// 0.008 against 1.58 here; membrane equilibrium at the equator forces it
    /// to be of order ρ̄/r0 ≈ 1) so no single modulus reproduces both. We
    /// assert our self-consistent values and that the tension is within a
    /// factor of two of the paper's (the pressure cannot be).
    #[test]
    fn paper_capsule_at_burst() {
        let law = mr();
        let s = solver(&law, 1.0);
        let sol = s.solve(0.58).unwrap();
        let r0 = Capsule::LIU_1996.radius;
        let h = 2e-6;
        let mu_fit = 2.0 * 16.08e6 * h;
        let mu_e = modulus_for_young(LawKind::MooneyRivlin, &[0.1], 2.69e6, h).unwrap();
        for (name, mu) in [("C1 = 16.08 MPa (their fit)", mu_fit), ("E = 2.69 MPa, E = 6C1(1+β)", mu_e)] {
            eprintln!(
                "{name}: μ = {mu:.3} N/m, P = {:.4} kPa, T2(equator) = {:.4} N/cm, T1 = {:.4} N/cm, F = {:.4} mN, ρc = {:.2} µm",
                sol.pressure_pascal(mu, r0) / 1e3,
                sol.equator_t2 * mu / 100.0,
                sol.equator_t1 * mu / 100.0,
                sol.force_newton(mu, r0) * 1e3,
                sol.contact_radius_m(r0) * 1e6
            );
        }
        eprintln!(
            "dimensionless: P r0/μ = {:.5}, T2/μ = {:.5}, y = F/(C1 h r0) = {:.4}",
            sol.pressure,
            sol.equator_t2,
            sol.liu_force()
        );
        assert!((mu_fit / mu_e - 39.45).abs() < 0.1);
        let t2 = sol.equator_t2 * mu_fit / 100.0;
        assert!(t2 > 0.5 * 1.04 && t2 < 2.0 * 1.04, "{t2}");
        // T2 > T1 everywhere on the free surface and tensions rise towards the
        // equator (Fig. 9).
        let pts = s.profile(&sol, 5, 40).unwrap();
        assert!(pts.iter().filter(|p| !p.in_contact).all(|p| p.tension2 > p.tension1));
        assert!(sol.equator_t2 > pts[10].tension2);
        // Equator equilibrium: P ρ̄ ≥ T2 (normal equilibrium with T1 κ1 ≥ 0).
        assert!(sol.pressure * sol.lateral_extension > sol.equator_t2);
    }

    #[test]
    fn all_laws_work() {
        let fd = FungDemiray::new(1.0, 2.0).unwrap();
        let nh = NeoHookean::new(1.0).unwrap();
        let m = mr();
        let laws: [&dyn MembraneLaw; 3] = [&fd, &nh, &m];
        for l in laws {
            let sols = solver(l, 1.0).solve_curve(&[0.3, 0.5]).unwrap();
            eprintln!(
                "{}: F {:.5} {:.5}, ρ̄ {:.5} {:.5}",
                l.name(),
                sols[0].force,
                sols[1].force,
                sols[0].lateral_extension,
                sols[1].lateral_extension
            );
            assert!(sols[1].force > sols[0].force && sols[0].force > 0.0);
            assert!(sols[1].lateral_extension > sols[0].lateral_extension);
        }
    }

    #[test]
    fn bad_input_gives_named_errors() {
        let law = mr();
        let s = solver(&law, 1.0);
        for a in [0.0, -0.1, 1.0, 1.5, f64::NAN] {
            assert!(matches!(s.solve(a), Err(CompressionError::InvalidApproach { .. })), "{a}");
        }
        assert!(matches!(Capsule::new(-1.0, 1.0), Err(CompressionError::InvalidCapsule { .. })));
        assert!(matches!(Capsule::new(1.0, 0.9), Err(CompressionError::InvalidCapsule { .. })));
        assert!(matches!(
            CompressionSolver::new(&law, Capsule::LIU_1996, CompressionOptions::with_rtol(0.5)),
            Err(CompressionError::InvalidTolerance { .. })
        ));
        // Fung–Demiray at a large γ overflows at extreme approach: a named error.
        let stiff = FungDemiray::new(1.0, 60.0).unwrap();
        let r = solver(&stiff, 1.0).solve(0.9);
        eprintln!("{r:?}");
        assert!(matches!(r, Err(CompressionError::NoConvergence { .. }) | Err(CompressionError::Material { .. })));
        let e = s.solve(0.2).unwrap_err();
        assert!(e.to_string().contains("did not converge"), "{e}");
    }

    #[test]
    fn fits_the_modulus_from_a_force_curve() {
        let capsule = Capsule::LIU_1996;
        let mu = modulus_for_young(LawKind::NeoHookean, &[], 2.69e6, 2e-6).unwrap();
        let x: Vec<f64> = (0..9).map(|i| 0.26 + 0.04 * i as f64).collect();
        let model = CompressionModel::new(LawKind::NeoHookean, capsule, CompressionOptions::default());
        let unit = model.unit_curve(&[], &x).unwrap();
        let offset = 2e-6;
        let y: Vec<f64> = unit.iter().map(|f| mu * f + offset).collect();
        let fit = fit_model(&model, &x, &y, None).unwrap();
        eprintln!("fit: {:?} = {:?}", fit.names, fit.values);
        assert!((fit.value("mu_N_per_m").unwrap() / mu - 1.0).abs() < 1e-6);
        assert!((fit.value("offset_N").unwrap() - offset).abs() < 1e-9);
    }
}
