//! Formulation A, the solver (`docs/models/compression.md` § Two formulations): `ψ` in the contact
//! region, `τ = ψ + φ` in the free region, unknowns `(λ0, Γ, P)` by damped
//! Newton and continuation in `α`, with the multiple-shooting fallback of
//! [`super::multiple_shooting`] near the slack limit.

use super::super::shooting::{self, finite, integrate, DampedNewton, NewtonFailure, Point, ShotError};
use super::geometry::{one_m_cos, tens, Failure, FailureCell, Tens};
use super::{CompressionError, CompressionOptions, CompressionProfilePoint, CompressionSolution, RestCapsule};
use crate::mechanics::material::{MaterialError, MembraneLaw};
use crate::progress::Progress;
use nalgebra::{Matrix3, Vector3};
use ode_solvers::dop_shared::System;
use ode_solvers::SVector;
use std::cell::RefCell;
use std::f64::consts::{FRAC_PI_2, PI};

/// Contact region of formulation A: `(δ, λ1, ψ)`.
pub(super) type ContactState = SVector<f64, 3>;
/// Free region of formulation A, integrated in `τ = ψ + φ` from `Γ` (contact
/// edge, `φ = 0`) to `π` (where `ψ = φ = π/2` on the solution):
/// `(δ, η/r0, λ1, v, ψ, φ)` with `v = ∫ δ² λ1 sin φ dψ` (volume of the upper
/// half over `π r0³`). Both `ψ` and `φ` increase along the meridian, so `τ`
/// is monotone; it behaves like `φ` where the meridian turns sharply (the
/// contact edge) and like `ψ` where it is nearly straight (the flanks of a
/// strongly compressed capsule), which keeps the shooting well conditioned
/// in both regimes (pure `ψ` or pure `φ` parameterisations are not).
pub(super) type FreeState = SVector<f64, 6>;

/// Approach at which a capsule close to `λs = 1` is first solved (by
/// homotopy from an inflated one); curves are continued from there.
const BOOTSTRAP_ALPHA: f64 = 0.3;

/// `λ1'` from the tangential equilibrium `(sin ψ t1)' = t2 cos φ`, with
/// `λ2' = (λ1 cos φ − λ2 cos ψ)/sin ψ`; `cos φ = 1` in contact.
pub(super) fn lambda1_rate(t: &Tens, l1: f64, l2: f64, psi: f64, cos_phi: f64, one_m_cos_phi: f64) -> f64 {
    let (s, omc) = (psi.sin(), one_m_cos(psi));
    // t2 cos φ − t1 cos ψ and λ1 cos φ − λ2 cos ψ, grouped to avoid cancellation
    // near the pole where all the stretches are close.
    let a = (t.t2 - t.t1) - t.t2 * one_m_cos_phi + t.t1 * omc;
    let b = (l1 - l2) - l1 * one_m_cos_phi + l2 * omc;
    let _ = cos_phi;
    (a - t.d12 * b) / (s * t.d11)
}

pub(super) struct ContactRhs<'a, 'f, L: MembraneLaw + ?Sized> {
    pub(super) law: &'a L,
    pub(super) inv_mu: f64,
    pub(super) failure: &'f FailureCell,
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

pub(super) struct FreeRhs<'a, 'f, L: MembraneLaw + ?Sized> {
    pub(super) law: &'a L,
    pub(super) inv_mu: f64,
    /// `P r0/μ`.
    pub(super) pressure: f64,
    pub(super) failure: &'f FailureCell,
}

/// `dφ/dψ` from the normal equilibrium, and the tensions.
pub(super) fn turning_rate<L: MembraneLaw + ?Sized>(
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

/// Physical shooting unknowns of formulation A.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Unknowns {
    pub(super) pole_stretch: f64,
    pub(super) contact_angle: f64,
    pub(super) pressure: f64,
}

/// End states of one shot of formulation A.
#[derive(Debug, Clone, Copy)]
pub(super) struct ShotEnd {
    pub(super) contact: ContactState,
    pub(super) free: FreeState,
}

/// A converged point of the continuation in scaled unknowns.
#[derive(Debug, Clone, Copy)]
pub(super) struct Shot {
    pub(super) alpha: f64,
    pub(super) q: [f64; 3],
    /// End states when the shot was converged by multiple shooting (a single
    /// shot from `q` would amplify the integration error again).
    pub(super) end: Option<ShotEnd>,
}

impl Point<3> for Shot {
    fn at(&self) -> f64 {
        self.alpha
    }
    fn q(&self) -> [f64; 3] {
        self.q
    }
}

/// The parallel-plate compression solver for one law and capsule.
pub struct CompressionSolver<'a, L: MembraneLaw + ?Sized> {
    pub(super) law: &'a L,
    pub(super) capsule: RestCapsule,
    pub(super) options: CompressionOptions,
}

impl<'a, L: MembraneLaw + ?Sized> CompressionSolver<'a, L> {
    pub fn new(law: &'a L, capsule: RestCapsule, options: CompressionOptions) -> Result<Self, CompressionError> {
        capsule.validate()?;
        if !(options.rtol >= 1e-13 && options.rtol <= 1e-3) {
            return Err(CompressionError::InvalidTolerance { rtol: options.rtol });
        }
        Ok(Self { law, capsule, options })
    }

    pub fn capsule(&self) -> RestCapsule {
        self.capsule
    }

    pub(super) fn inv_mu(&self) -> f64 {
        1.0 / self.law.modulus()
    }

    pub(super) fn lambda_s(&self) -> f64 {
        self.capsule.prestretch
    }

    /// Pressure `P r0/μ` of the free inflated sphere: `2 t(λs, λs)/λs²`
    /// (Laplace's law `P = 2T/(r0 λs)` with `T = t/λs`).
    pub(super) fn inflation_pressure(&self) -> Result<f64, MaterialError> {
        let ls = self.lambda_s();
        Ok(2.0 * self.law.tensions(ls, ls)?.t1 * self.inv_mu() / (ls * ls))
    }

    /// Scaled unknowns → physical: offsets from the inflated sphere over `α`
    /// for `λ0` and `P`, and `Γ/α^{1/2}` (the geometric contact angle of a
    /// plate cutting a sphere), so that they stay of order one.
    pub(super) fn unscale(&self, alpha: f64, q: [f64; 3]) -> Result<Unknowns, MaterialError> {
        Ok(Unknowns {
            pole_stretch: self.lambda_s() + alpha * q[0],
            contact_angle: alpha.sqrt() * q[1],
            pressure: self.inflation_pressure()? + alpha * q[2],
        })
    }

    pub(super) fn scale(&self, alpha: f64, u: Unknowns) -> Result<[f64; 3], MaterialError> {
        Ok([
            (u.pole_stretch - self.lambda_s()) / alpha,
            u.contact_angle / alpha.sqrt(),
            (u.pressure - self.inflation_pressure()?) / alpha,
        ])
    }

    pub(super) fn tolerances(&self) -> (f64, f64) {
        (self.options.rtol, 1e-2 * self.options.rtol)
    }

    /// Initial contact state at `ψ0` from the pole series.
    pub(super) fn pole_start(&self, lambda0: f64, psi0: f64) -> Result<ContactState, ShotError> {
        let r = self.law.tensions(lambda0, lambda0).map_err(ShotError::Material)?;
        if r.dt1_dl1.is_nan() || r.dt1_dl1 <= 0.0 {
            return Err(ShotError::Integration);
        }
        let c = 0.375 * (lambda0 / 6.0 + (r.t1 - lambda0 * r.dt1_dl2) / (2.0 * r.dt1_dl1));
        let d = lambda0 * psi0 + c / 3.0 * psi0.powi(3);
        Ok(ContactState::from([d, lambda0 + c * psi0 * psi0, psi0]))
    }

    pub(super) fn pole_angle(gamma: f64) -> f64 {
        1e-3 * gamma
    }

    /// One shot of formulation A.
    pub(super) fn shoot_raw(&self, alpha: f64, u: Unknowns) -> Result<ShotEnd, ShotError> {
        let g = u.contact_angle;
        let yc = self.shoot_contact(&u)?;
        let (rtol, atol) = self.tolerances();
        let failure = RefCell::new(None);
        let yf =
            integrate(self.free_rhs(u.pressure, &failure), g, PI, self.free_start(alpha, &yc, g), rtol, atol, &failure)
                .and_then(finite)?;
        Ok(ShotEnd { contact: yc, free: yf })
    }

    /// The contact region of a shot of formulation A (single or multiple):
    /// checks the unknowns and integrates from the pole series to `ψ = Γ`.
    pub(super) fn shoot_contact(&self, u: &Unknowns) -> Result<ContactState, ShotError> {
        let g = u.contact_angle;
        if !(g > 0.0 && g < FRAC_PI_2 && u.pole_stretch > 0.0 && u.pressure.is_finite()) {
            return Err(ShotError::Integration);
        }
        let (rtol, atol) = self.tolerances();
        let psi0 = Self::pole_angle(g);
        let y0 = self.pole_start(u.pole_stretch, psi0)?;
        let failure = RefCell::new(None);
        let rhs = ContactRhs { law: self.law, inv_mu: self.inv_mu(), failure: &failure };
        integrate(rhs, psi0, g, y0, rtol, atol, &failure).and_then(finite)
    }

    /// Free-region state at the contact edge `τ = Γ` (`φ = 0`, the plate
    /// height `η̄/r0 = λs(1 − α)`, no volume yet) from the contact end `yc`.
    pub(super) fn free_start(&self, alpha: f64, yc: &ContactState, gamma: f64) -> FreeState {
        FreeState::from([yc[0], self.lambda_s() * (1.0 - alpha), yc[1], 0.0, gamma, 0.0])
    }

    pub(super) fn free_rhs<'f>(&self, pressure: f64, failure: &'f FailureCell) -> FreeRhs<'a, 'f, L> {
        FreeRhs { law: self.law, inv_mu: self.inv_mu(), pressure, failure }
    }

    /// Scaled residuals of formulation A at `τ = π`: `ψ = π/2` (then also
    /// `φ = π/2`: the meridian is vertical at the equator), the plate gap
    /// `η = 0` (over `α`) and the volume (over `α²`: the volume displaced by
    /// the plates is `O(α²)`).
    pub(super) fn residual(&self, alpha: f64, end: &ShotEnd) -> [f64; 3] {
        let ls = self.lambda_s();
        let y = &end.free;
        [y[4] - FRAC_PI_2, y[1] / alpha, (y[3] - 2.0 / 3.0 * ls.powi(3)) / (alpha * alpha)]
    }

    pub(super) fn shoot(&self, alpha: f64, q: [f64; 3]) -> Result<[f64; 3], ShotError> {
        let u = self.unscale(alpha, q).map_err(ShotError::Material)?;
        let end = self.shoot_raw(alpha, u)?;
        let f = self.residual(alpha, &end);
        if f.iter().all(|v| v.is_finite()) {
            Ok(f)
        } else {
            Err(ShotError::Integration)
        }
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
    pub(super) fn newton(&self, alpha: f64, q: [f64; 3]) -> Result<(Shot, usize, f64), NewtonFailure> {
        let lin = |j: &[[f64; 3]; 3], b: &[f64; 3]| {
            let dq = Matrix3::from_fn(|i, k| j[i][k]).lu().solve(&Vector3::from(*b))?;
            Some([dq[0], dq[1], dq[2]])
        };
        let c = self.damped_newton(true).solve(q, |q| self.shoot(alpha, *q).map(|f| (f, ())), lin)?;
        Ok((Shot { alpha, q: c.q, end: None }, c.iterations, c.residual))
    }

    /// The damped Newton iteration of both shootings, with the tolerances of
    /// these options; `single` accepts a stall at the noise floor after the
    /// last iteration and keeps a converged step whose shot fails.
    pub(super) fn damped_newton(&self, single: bool) -> DampedNewton {
        let rtol = self.options.rtol;
        DampedNewton {
            rtol,
            ftol: (10.0 * rtol).max(1e-13),
            step_tol: (10.0 * rtol).max(1e-13),
            max_iter: self.options.max_newton,
            stall_accept: single.then_some(1e3),
            keep_unshot_step: single,
        }
    }

    /// A first solution near `α`. For a clearly pre-inflated capsule the
    /// inflated sphere is a good guess (`λ0 = λs`, `P` = inflation pressure,
    /// `Γ ≈ α^{1/2}`). Near `λs = 1` the contact problem degenerates at small
    /// approach (the membrane starts stress free), so the first solution is
    /// reached by a homotopy: solve a capsule inflated to `λs + 0.3` at
    /// `α = 0.01`, continue it in `α` to [`BOOTSTRAP_ALPHA`], then deflate it
    /// to the requested `λs` at fixed approach.
    pub(super) fn bootstrap(&self, alpha: f64) -> Result<Shot, CompressionError> {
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

    pub(super) fn with_prestretch(&self, prestretch: f64) -> CompressionSolver<'a, L> {
        CompressionSolver { law: self.law, capsule: RestCapsule { prestretch, ..self.capsule }, options: self.options }
    }

    pub(super) fn homotopy_bootstrap(&self) -> Result<Shot, CompressionError> {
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

    /// The solver's error for a failed solve at `α`; the residual of
    /// [`CompressionError::NoConvergence`] is the last iterate's scaled one
    /// (as [`CompressionSolution::residual`]).
    pub(super) fn shot_error(&self, alpha: f64, e: Option<NewtonFailure>) -> CompressionError {
        let iterations = self.options.max_newton;
        match e {
            Some(NewtonFailure { cause: ShotError::Material(source), .. }) => {
                CompressionError::Material { alpha, source }
            }
            Some(NewtonFailure { residual, .. }) => CompressionError::NoConvergence { alpha, residual, iterations },
            None => CompressionError::NoConvergence { alpha, residual: f64::NAN, iterations },
        }
    }

    pub(super) fn check_alpha(alpha: f64) -> Result<(), CompressionError> {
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
        self.solve_curve_with(alphas, None)
    }

    /// [`Self::solve_curve`], advancing `progress` once per solved approach
    /// (a curve at the most points the CLI allows takes seconds).
    pub fn solve_curve_with(
        &self,
        alphas: &[f64],
        progress: Option<&dyn Progress>,
    ) -> Result<Vec<CompressionSolution>, CompressionError> {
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
            if let Some(p) = progress {
                p.advance(1);
            }
        }
        Ok(out.into_iter().map(|s| s.expect("every approach solved")).collect())
    }

    /// Continuation step to `α` with a secant predictor (in `ln α`); halves
    /// the step on failure.
    pub(super) fn continue_to(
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
        // Multiple shooting where the single shot fails; a failure reports the
        // last residual either of them reached.
        let mut newton = |alpha, guess| {
            self.newton(alpha, guess).or_else(|single| {
                self.newton_multiple(alpha, guess).map_err(|multiple| {
                    let residual = if multiple.residual.is_nan() { single.residual } else { multiple.residual };
                    NewtonFailure { residual, ..multiple }
                })
            })
        };
        let fail = |alpha, e| self.shot_error(alpha, Some(e));
        shooting::continue_to(alpha, history, level, 14, &f64::ln, &mut newton, &fail)
    }

    pub(super) fn solution(
        &self,
        shot: Shot,
        iterations: usize,
        fnorm: f64,
    ) -> Result<CompressionSolution, CompressionError> {
        let alpha = shot.alpha;
        let material = |source| CompressionError::Material { alpha, source };
        let u = self.unscale(alpha, shot.q).map_err(material)?;
        let end = match shot.end {
            Some(end) => end,
            None => self.shoot_raw(alpha, u).map_err(|e| self.shot_error(alpha, Some(e.into())))?,
        };
        self.assemble(alpha, u, &end, iterations, fnorm)
    }

    pub(super) fn assemble(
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
    ) -> Result<Vec<CompressionProfilePoint>, CompressionError> {
        let alpha = sol.alpha;
        let err = |e: ShotError| self.shot_error(alpha, Some(e.into()));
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
         -> Result<CompressionProfilePoint, CompressionError> {
            let l2 = if psi > 0.0 { rho / psi.sin() } else { l1 };
            let r = self.law.tensions(l1, l2).map_err(material)?;
            Ok(CompressionProfilePoint {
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
            y = integrate(rhs, x, target, y, rtol, atol, &failure).and_then(finite).map_err(err)?;
            x = target;
            pts.push(point(x, y[0], eta_plate, 0.0, y[1], true)?);
        }
        let mut yf = self.free_start(alpha, &y, g);
        let n_free = n_free.max(2);
        let mut tau = g;
        for k in 1..n_free {
            let target = g + (PI - g) * k as f64 / (n_free - 1) as f64;
            let failure = RefCell::new(None);
            let rhs = self.free_rhs(sol.pressure, &failure);
            yf = integrate(rhs, tau, target, yf, rtol, atol, &failure).and_then(finite).map_err(err)?;
            tau = target;
            pts.push(point(yf[4], yf[0], yf[1], yf[5], yf[2], false)?);
        }
        Ok(pts)
    }
}
