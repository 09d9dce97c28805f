//! The shooting machinery shared by the membrane solvers: one integration
//! with its failure cell, the finite-difference Jacobian, the backtracking
//! line search, the damped Newton iteration, and continuation with a secant
//! predictor that bisects the step on failure. It is generic over the number
//! `N` of shooting unknowns (2 for indentation and compression's formulation
//! B, 3 and 15 for formulation A's single and multiple shooting) and knows
//! nothing of the membrane equations themselves.

use crate::mechanics::material::MaterialError;
use ode_solvers::dop853::Dop853;
use ode_solvers::dop_shared::{OutputType, System};
use ode_solvers::SVector;
use std::cell::RefCell;

/// Why a single shot failed.
#[derive(Debug, Clone)]
pub(super) enum ShotError {
    Material(MaterialError),
    /// Integrator failure, a non-finite result or (compression) a slack
    /// membrane.
    Integration,
}

impl From<MaterialError> for ShotError {
    fn from(e: MaterialError) -> Self {
        ShotError::Material(e)
    }
}

/// A Newton solve that failed: why, and the max-norm of the scaled residual
/// at its last iterate (NaN when not even the first shot succeeded).
#[derive(Debug, Clone)]
pub(super) struct NewtonFailure {
    pub cause: ShotError,
    pub residual: f64,
}

impl From<ShotError> for NewtonFailure {
    fn from(cause: ShotError) -> Self {
        NewtonFailure { cause, residual: f64::NAN }
    }
}

/// Runs a Newton iteration `run` that follows the residual norm of its
/// current iterate in the `&mut f64` it is given, and attaches that norm to
/// its failure.
pub(super) fn tracking_residual<T>(run: impl FnOnce(&mut f64) -> Result<T, ShotError>) -> Result<T, NewtonFailure> {
    let mut last = f64::NAN;
    run(&mut last).map_err(|cause| NewtonFailure { cause, residual: last })
}

/// Integrates `rhs` from `x0` to `x1` with adaptive DOP853 and returns the end
/// state. A right-hand side cannot return an error to the integrator, so it
/// records the first one in `failure` (and stops the integration from its
/// `solout`); that failure is reported in preference to the integrator's own.
pub(super) fn integrate<const N: usize, S, F>(
    rhs: S,
    x0: f64,
    x1: f64,
    y0: SVector<f64, N>,
    rtol: f64,
    atol: f64,
    failure: &RefCell<Option<F>>,
) -> Result<SVector<f64, N>, ShotError>
where
    S: System<f64, SVector<f64, N>>,
    F: Into<ShotError>,
{
    let mut stepper = Dop853::new(rhs, x0, x1, 1.0, y0, rtol, atol);
    stepper.set_output(OutputType::Sparse);
    let res = stepper.integrate();
    if let Some(f) = failure.take() {
        return Err(f.into());
    }
    res.map_err(|_| ShotError::Integration)?;
    stepper.y_out().last().copied().ok_or(ShotError::Integration)
}

/// The end state of an integration, which must be finite.
pub(super) fn finite<const N: usize>(y: SVector<f64, N>) -> Result<SVector<f64, N>, ShotError> {
    if y.iter().all(|v| v.is_finite()) {
        Ok(y)
    } else {
        Err(ShotError::Integration)
    }
}

/// Max-norm of a residual.
pub(super) fn max_norm(f: &[f64]) -> f64 {
    f.iter().fold(0.0f64, |m, v| m.max(v.abs()))
}

/// Forward-difference Jacobian of `shoot` at `q`, where `f0 = shoot(q)`; the
/// step of unknown `k` is `√rtol · max(|q_k|, 10⁻²)`.
pub(super) fn fd_jacobian<const N: usize, E>(
    q: &[f64; N],
    f0: &[f64; N],
    rtol: f64,
    mut shoot: impl FnMut(&[f64; N]) -> Result<[f64; N], E>,
) -> Result<[[f64; N]; N], E> {
    let mut j = [[0.0; N]; N];
    for k in 0..N {
        let h = rtol.sqrt() * q[k].abs().max(1e-2);
        let mut qp = *q;
        qp[k] += h;
        let fp = shoot(&qp)?;
        for i in 0..N {
            j[i][k] = (fp[i] - f0[i]) / h;
        }
    }
    Ok(j)
}

/// `J x = b` for a 2×2 system by Cramer's rule; `None` when
/// `|det J| ≤ rel · max|J_ik|²` or the determinant is not finite.
pub(super) fn solve2(j: [[f64; 2]; 2], b: [f64; 2], rel: f64) -> Option<[f64; 2]> {
    let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
    let scale = j.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    if det.abs() <= rel * scale * scale || !det.is_finite() {
        return None;
    }
    Some([(b[0] * j[1][1] - j[0][1] * b[1]) / det, (j[0][0] * b[1] - j[1][0] * b[0]) / det])
}

/// Backtracking line search along `dq`: tries `q + s dq` for `s = 1, 1/2, …`
/// (at most `tries` values; only `s = 1` unless `halve`) and returns the first
/// trial whose shot succeeds and that `accept(s, &shot)` takes.
pub(super) fn backtrack<const N: usize, T, E>(
    q: &[f64; N],
    dq: &[f64; N],
    tries: usize,
    halve: bool,
    mut shoot: impl FnMut(&[f64; N]) -> Result<T, E>,
    mut accept: impl FnMut(f64, &T) -> bool,
) -> Option<([f64; N], T)> {
    let mut s = 1.0;
    for _ in 0..tries {
        let qt: [f64; N] = std::array::from_fn(|k| q[k] + s * dq[k]);
        if let Ok(t) = shoot(&qt) {
            if accept(s, &t) {
                return Some((qt, t));
            }
        }
        if !halve {
            break;
        }
        s *= 0.5;
    }
    None
}

/// Largest Newton step relative to the unknowns, `max_k |dq_k|/(1 + |q_k|)`.
pub(super) fn step_size<const N: usize>(q: &[f64; N], dq: &[f64; N]) -> f64 {
    (0..N).fold(0.0f64, |m, k| m.max(dq[k].abs() / (1.0 + q[k].abs())))
}

/// A damped Newton iteration with a fresh finite-difference Jacobian every
/// iteration, converged on the residual or on the size of the Newton step.
///
/// Judging convergence on the step too matters where the shooting has an
/// exponentially growing mode: the residual then has a floor well above the
/// integrator's tolerance while the unknowns themselves are determined to
/// about that tolerance.
#[derive(Debug, Clone, Copy)]
pub(super) struct DampedNewton {
    /// Integrator tolerance (sets the finite-difference steps).
    pub rtol: f64,
    /// Converged when the residual's max-norm is at most this.
    pub ftol: f64,
    /// Converged when the relative Newton step ([`step_size`]) is at most this.
    pub step_tol: f64,
    pub max_iter: usize,
    /// Accept, after `max_iter` iterations, a last step of at most this many
    /// `step_tol` (the iteration stalled at the residual's noise floor).
    pub stall_accept: Option<f64>,
    /// When the shot of a converged final step fails: keep that step (true)
    /// or fall back to the previous iterate (false).
    pub keep_unshot_step: bool,
}

/// A converged damped Newton solve: the unknowns, what their last shot
/// returned besides the residual, the iterations and the residual's norm.
pub(super) struct Converged<const N: usize, T> {
    pub q: [f64; N],
    pub payload: T,
    pub iterations: usize,
    pub residual: f64,
}

impl DampedNewton {
    /// Solves `shoot(q).0 = 0` from `q`; `lin` solves `J x = b`.
    pub fn solve<const N: usize, T>(
        &self,
        q: [f64; N],
        shoot: impl Fn(&[f64; N]) -> Result<([f64; N], T), ShotError>,
        lin: impl Fn(&[[f64; N]; N], &[f64; N]) -> Option<[f64; N]>,
    ) -> Result<Converged<N, T>, NewtonFailure> {
        tracking_residual(|last| self.iterate(q, &shoot, &lin, last))
    }

    fn iterate<const N: usize, T>(
        &self,
        mut q: [f64; N],
        shoot: &impl Fn(&[f64; N]) -> Result<([f64; N], T), ShotError>,
        lin: &impl Fn(&[[f64; N]; N], &[f64; N]) -> Option<[f64; N]>,
        last: &mut f64,
    ) -> Result<Converged<N, T>, ShotError> {
        let done = |q, payload, iterations, residual| Converged { q, payload, iterations, residual };
        let (mut f, mut payload) = shoot(&q)?;
        let mut size = f64::INFINITY;
        for it in 0..self.max_iter {
            let fnorm = max_norm(&f);
            *last = fnorm;
            if fnorm <= self.ftol {
                return Ok(done(q, payload, it, fnorm));
            }
            let j = fd_jacobian(&q, &f, self.rtol, |qp| shoot(qp).map(|(fp, _)| fp))?;
            let Some(dq) = lin(&j, &f.map(|v| -v)) else {
                return Err(ShotError::Integration);
            };
            size = step_size(&q, &dq);
            if size <= self.step_tol {
                let qn: [f64; N] = std::array::from_fn(|k| q[k] + dq[k]);
                return Ok(match shoot(&qn) {
                    Ok((fq, pq)) => done(qn, pq, it + 1, max_norm(&fq)),
                    Err(_) if self.keep_unshot_step => done(qn, payload, it + 1, fnorm),
                    Err(_) => done(q, payload, it + 1, fnorm),
                });
            }
            let accepted = backtrack(&q, &dq, 12, true, shoot, |s, (ft, _)| max_norm(ft) < (1.0 - 1e-4 * s) * fnorm);
            match accepted {
                Some((qn, (fnew, pn))) => {
                    q = qn;
                    f = fnew;
                    payload = pn;
                }
                // The residual's noise floor: the step is already negligible.
                None if size <= 1e4 * self.step_tol => return Ok(done(q, payload, it + 1, fnorm)),
                None => return Err(ShotError::Integration),
            }
        }
        *last = max_norm(&f);
        match self.stall_accept {
            // Stalled at the noise floor with negligible steps.
            Some(k) if size <= k * self.step_tol => Ok(done(q, payload, self.max_iter, max_norm(&f))),
            _ => Err(ShotError::Integration),
        }
    }
}

/// A converged point of a continuation: its parameter and scaled unknowns.
pub(super) trait Point<const N: usize>: Copy {
    fn at(&self) -> f64;
    fn q(&self) -> [f64; N];
}

/// Secant predictor from the last two points of `history`, linear in
/// `map(parameter)`; the last point alone when there is one.
pub(super) fn predict<const N: usize, P: Point<N>>(history: &[P], x: f64, map: impl Fn(f64) -> f64) -> [f64; N] {
    match history {
        [a, b] if b.at() != a.at() => {
            let t = (map(x) - map(b.at())) / (map(b.at()) - map(a.at()));
            let (qa, qb) = (a.q(), b.q());
            std::array::from_fn(|k| qb[k] + t * (qb[k] - qa[k]))
        }
        [.., b] => b.q(),
        [] => unreachable!("history seeded before prediction"),
    }
}

/// One continuation step to the parameter `x`: Newton from the secant
/// predictor (`newton`), keeping the last two converged points in `history`;
/// on failure the step is bisected, down to `max_level` levels, where the
/// failure is reported through `fail(x, failure)`.
pub(super) fn continue_to<const N: usize, P: Point<N>, E>(
    x: f64,
    history: &mut Vec<P>,
    level: usize,
    max_level: usize,
    map: &impl Fn(f64) -> f64,
    newton: &mut impl FnMut(f64, [f64; N]) -> Result<(P, usize, f64), NewtonFailure>,
    fail: &impl Fn(f64, NewtonFailure) -> E,
) -> Result<(P, usize, f64), E> {
    let last = *history.last().expect("history seeded");
    if last.at() == x {
        return Ok((last, 0, 0.0));
    }
    let guess = predict(history, x, map);
    match newton(x, guess) {
        Ok((point, it, fnorm)) => {
            if history.len() == 2 {
                history.remove(0);
            }
            history.push(point);
            Ok((point, it, fnorm))
        }
        Err(e) => {
            if level >= max_level {
                return Err(fail(x, e));
            }
            let mid = 0.5 * (last.at() + x);
            continue_to(mid, history, level + 1, max_level, map, newton, fail)?;
            continue_to(x, history, level + 1, max_level, map, newton, fail)
        }
    }
}

/// `far-end residual 1.2e-3 ` when the residual is known, else nothing (a
/// failed integration has no residual to report).
pub(crate) fn residual_words(residual: f64) -> String {
    if residual.is_finite() {
        format!("far-end residual {residual:.3e} ")
    } else {
        String::new()
    }
}
