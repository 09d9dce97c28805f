//! Formulation B, the cross-check (`docs/models/compression.md` § Two formulations): Feng & Yang's
//! prescribed contact angle, the first integral `H = sin ψ t1` with an inner
//! solve for `λ1`, Newton on `(λ0, P)` and a secant iteration on `Γ`.

use super::super::shooting::{
    backtrack, fd_jacobian, finite, integrate, max_norm, solve2, step_size, tracking_residual, NewtonFailure, ShotError,
};
use super::formulation_a::CompressionSolver;
use super::geometry::{tens, Failure, FailureCell, Tens};
use super::{CompressionError, CompressionSolution};
use crate::mechanics::material::MembraneLaw;
use ode_solvers::dop_shared::System;
use ode_solvers::SVector;
use std::cell::RefCell;
use std::f64::consts::{FRAC_PI_2, PI};

/// Contact region of formulation B: `(δ, H = sin ψ t1/μ, ψ)`.
pub(super) type ContactStateB = SVector<f64, 3>;
/// Free region of formulation B in `ψ`: `(δ, η/r0 − η̄/r0, φ, H = sin ψ t1/μ, v, ψ)`.
pub(super) type FreeStateB = SVector<f64, 6>;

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
        let yc = integrate(rhs, psi0, gamma, y0, rtol, atol, &failure).and_then(finite)?;
        let l2c = yc[0] / gamma.sin();
        let (l1c, _) = solve_lambda1(self.law, inv_mu, yc[1] / gamma.sin(), l2c, l2c).map_err(ShotError::from)?;
        let yf0 = FreeStateB::from([yc[0], 0.0, 0.0, yc[1], 0.0, gamma]);
        let rhs = FreeRhsB { law: self.law, inv_mu, pressure, guess: std::cell::Cell::new(l1c), failure: &failure };
        let yf = integrate(rhs, gamma, FRAC_PI_2, yf0, rtol, atol, &failure).and_then(finite)?;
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
    fn newton_b(&self, gamma: f64, x: [f64; 2], scale: f64) -> Result<ShotB, NewtonFailure> {
        tracking_residual(|last| self.newton_b_iterate(gamma, x, scale, last))
    }

    /// [`Self::newton_b`]'s iteration; `last` follows the residual norm.
    fn newton_b_iterate(&self, gamma: f64, mut x: [f64; 2], scale: f64, last: &mut f64) -> Result<ShotB, ShotError> {
        let tol = (10.0 * self.options.rtol).max(1e-13);
        let shoot = |x: &[f64; 2]| self.shoot_b(gamma, x[0], x[1], scale);
        let (mut f, mut out) = shoot(&x)?;
        for _ in 0..self.options.max_newton {
            let fnorm = max_norm(&f);
            *last = fnorm;
            let j = fd_jacobian(&x, &f, self.options.rtol, |xp| shoot(xp).map(|(fp, _)| fp))?;
            let dx = solve2(j, [-f[0], -f[1]], 0.0).ok_or(ShotError::Integration)?;
            let accepted = backtrack(&x, &dx, 12, true, shoot, |step, (ft, _)| max_norm(ft) < fnorm || step < 1e-3);
            let found = accepted.is_some();
            if let Some((xt, (ft, ot))) = accepted {
                x = xt;
                f = ft;
                out = ot;
                *last = max_norm(&f);
            }
            let size = step_size(&x, &dx);
            if !found || size <= tol {
                return if size <= 1e4 * tol { Ok(out) } else { Err(ShotError::Integration) };
            }
        }
        Ok(out)
    }

    /// The same state by formulation B (`docs/models/compression.md` § Two formulations): Feng & Yang's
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
