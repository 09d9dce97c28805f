//! Probe indentation of a clamped circular membrane (Davies et al., seed 000,
//! Section 4).
//!
//! This module owns the indentation geometry, the shooting solver and its
//! outputs (force, the constant `Λ`, shooting parameters, deformed profile).
//! It is law-agnostic: anything implementing [`MembraneLaw`] works.
//!
//! The problem (seed 000, eqs. (4.1)–(4.12)) and how it is solved (states,
//! scaling, DOP853, the shooting unknowns and the continuation), with why
//! not as in the paper, are in `docs/models/indentation.md` (§ The problem,
//! § How it is solved).

use super::shooting::{
    self, backtrack, fd_jacobian, max_norm, solve2, tracking_residual, NewtonFailure, Point, ShotError,
};
use crate::mechanics::material::{MaterialError, MembraneLaw};
use ode_solvers::dop_shared::System;
use ode_solvers::SVector;
use std::cell::RefCell;
use std::f64::consts::PI;

/// `(u/A, z/A, H/(μA), λ1 − 1, R/A)`. `R/A` is carried as a state (with
/// `d(R/A)/ds = R/A`) so that the system is autonomous: `ode_solvers` 0.6's
/// DOP853 evaluates non-autonomous right-hand sides at wrong stage abscissae
/// (605 steps instead of 9 on a linear test problem; see the unit test
/// `integrator_is_efficient_on_autonomous_systems`).
type State = SVector<f64, 5>;

/// The rig: flat probe of radius `a` inside a clamp of radius `A` (mm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geometry {
    pub probe_radius: f64,
    pub clamp_radius: f64,
}

impl Geometry {
    /// The seed's rig: `a = 2.25 mm`, `A = 22.35 mm` (seed 000, Section 2.1).
    pub const SEED_RIG: Geometry = Geometry { probe_radius: 2.25, clamp_radius: 22.35 };

    pub fn new(probe_radius: f64, clamp_radius: f64) -> Result<Self, SolveError> {
        let g = Geometry { probe_radius, clamp_radius };
        g.validate()?;
        Ok(g)
    }

    pub fn validate(&self) -> Result<(), SolveError> {
        let (a, big_a) = (self.probe_radius, self.clamp_radius);
        if !(a > 0.0 && a.is_finite() && big_a.is_finite() && a < big_a) {
            return Err(SolveError::InvalidGeometry { probe_radius: a, clamp_radius: big_a });
        }
        let (lo, hi) = crate::bounds::LENGTH_RANGE_MM;
        let ratio = big_a / a;
        if !(a >= lo && big_a <= hi) || ratio < MIN_CLAMP_OVER_PROBE {
            return Err(SolveError::GeometryOutOfRange { probe_radius: a, clamp_radius: big_a });
        }
        Ok(())
    }

    /// The deepest probe depth this rig allows (mm): [`MAX_DEPTH_PER_SPAN`]
    /// times the annulus' span `A − a`.
    pub fn max_depth(&self) -> f64 {
        MAX_DEPTH_PER_SPAN * (self.clamp_radius - self.probe_radius)
    }

    /// Refuses a depth that is not finite or deeper than [`Geometry::max_depth`].
    pub fn check_depth(&self, depth: f64) -> Result<f64, SolveError> {
        if !depth.is_finite() {
            return Err(SolveError::InvalidDepth { depth });
        }
        if depth > self.max_depth() {
            return Err(SolveError::DepthBeyondGeometry {
                depth,
                limit: self.max_depth(),
                probe_radius: self.probe_radius,
                clamp_radius: self.clamp_radius,
            });
        }
        Ok(depth)
    }
}

/// Deepest depth over the annulus' span `A − a`: at `d = 2(A − a)` the
/// membrane is a cone of slope 63° with mean meridian stretch √5 ≈ 2.24, well
/// past where soft tissue tears (the seed's data reach `d ≈ 0.8(A − a)`);
/// deeper requests are refused at once instead of being solved for minutes.
pub const MAX_DEPTH_PER_SPAN: f64 = 2.0;

/// Narrowest annulus the shooting solver handles: the clamp radius must be
/// at least this many probe radii (the seed's rig has 9.9). A narrower
/// annulus is a thin ring whose boundary layer the solver does not resolve.
pub const MIN_CLAMP_OVER_PROBE: f64 = 1.05;

/// Accuracy controls of the shooting solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverOptions {
    /// Relative tolerance of the integrator; the force is accurate to about
    /// this relative level (see the tolerance-convergence test).
    pub rtol: f64,
    /// Newton iterations allowed per depth before the step is bisected.
    pub max_newton: usize,
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions { rtol: 1e-10, max_newton: 12 }
    }
}

impl SolverOptions {
    pub fn with_rtol(rtol: f64) -> Self {
        SolverOptions { rtol, ..Default::default() }
    }
}

/// Why a solve failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    #[error("invalid geometry: probe radius {probe_radius} mm must be positive and smaller than the clamp radius {clamp_radius} mm")]
    InvalidGeometry { probe_radius: f64, clamp_radius: f64 },
    #[error("the rig's radii a = {probe_radius} mm, A = {clamp_radius} mm are outside what the solver handles: each within [1e-9, 1e4] mm and A/a ≥ {MIN_CLAMP_OVER_PROBE}")]
    GeometryOutOfRange { probe_radius: f64, clamp_radius: f64 },
    #[error("invalid probe depth {depth} mm: must be finite")]
    InvalidDepth { depth: f64 },
    #[error("probe depth {depth} mm is deeper than this rig allows: at most {limit} mm = {MAX_DEPTH_PER_SPAN} × (clamp radius {clamp_radius} mm − probe radius {probe_radius} mm)")]
    DepthBeyondGeometry { depth: f64, limit: f64, probe_radius: f64, clamp_radius: f64 },
    #[error("invalid solver tolerance {rtol}: must lie in [1e-14, 1e-2]")]
    InvalidTolerance { rtol: f64 },
    #[error("at depth {depth} mm the material law failed: {source}")]
    Material { depth: f64, source: MaterialError },
    #[error("shooting did not converge at depth {depth} mm ({}after {iterations} Newton iterations); the law may be outside its physical range there", shooting::residual_words(*residual))]
    NoConvergence { depth: f64, residual: f64, iterations: usize },
}

/// One converged indentation state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solution {
    /// Probe depth `d` (mm).
    pub depth: f64,
    /// Membrane force on the probe `f = 2π|Λ|` (N), without any offset.
    pub force: f64,
    /// The constant `Λ = R t1 sin η` (N; negative for `d > 0`).
    pub lambda: f64,
    /// Shooting parameter `η*`, the meridian angle at the probe edge (rad).
    pub eta_probe: f64,
    /// Shooting parameter `λ1*`, the meridional stretch at the probe edge.
    pub lambda1_probe: f64,
    /// Newton iterations spent on this depth (0 for `d ≤ 0`).
    pub newton_iterations: usize,
    /// Far-end residual `max(|r(A) − A|, |z(A)|)` (mm).
    pub residual_mm: f64,
}

/// One point of a deformed profile (mm, N/mm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProfilePoint {
    pub big_r: f64,
    pub r: f64,
    pub z: f64,
    pub lambda1: f64,
    pub lambda2: f64,
    pub t1: f64,
    pub t2: f64,
}

/// Right-hand side of the shooting system in `s = ln(R/A)` and scaled states
/// `y = (u/A, z/A, H/(μA), λ1 − 1)`; `lambda` is `Λ/(μA)`.
struct Rhs<'a, 'f, L: MembraneLaw + ?Sized> {
    law: &'a L,
    inv_mu: f64,
    lambda: f64,
    /// First law failure met during the shot (the integrator cannot return one).
    failure: &'f RefCell<Option<MaterialError>>,
}

/// Derived quantities at one point of the shot.
struct Local {
    l1: f64,
    l2: f64,
    t1: f64,
    t2: f64,
    cos: f64,
    sin: f64,
    /// `λ1 cos η − 1`, computed without cancellation.
    l1cos_m1: f64,
    dt1_dl1: f64,
    dt1_dl2: f64,
}

impl<L: MembraneLaw + ?Sized> Rhs<'_, '_, L> {
    fn local(&self, y: &State) -> Result<Local, MaterialError> {
        let rr = y[4];
        let l2 = 1.0 + y[0] / rr;
        let l1 = 1.0 + y[3];
        let resp = self.law.tensions(l1, l2)?;
        let h = y[2];
        let rho = h.hypot(self.lambda);
        let (cos, sin) = if rho > 0.0 { (h / rho, self.lambda / rho) } else { (1.0, 0.0) };
        // 1 − cos η = Λ²/(ρ(ρ + H)) for H > 0: exact where cos η ≈ 1.
        let one_m_cos = if h > 0.0 && rho > 0.0 { self.lambda * self.lambda / (rho * (rho + h)) } else { 1.0 - cos };
        Ok(Local {
            l1,
            l2,
            t1: resp.t1 * self.inv_mu,
            t2: resp.t2 * self.inv_mu,
            cos,
            sin,
            l1cos_m1: y[3] * cos - one_m_cos,
            dt1_dl1: resp.dt1_dl1 * self.inv_mu,
            dt1_dl2: resp.dt1_dl2 * self.inv_mu,
        })
    }
}

impl<L: MembraneLaw + ?Sized> System<f64, State> for Rhs<'_, '_, L> {
    fn system(&self, _s: f64, y: &State, dy: &mut State) {
        match self.local(y) {
            Ok(p) => {
                let rr = y[4];
                dy[4] = rr;
                dy[0] = rr * p.l1cos_m1;
                dy[1] = rr * p.l1 * p.sin;
                dy[2] = rr * p.t2;
                let l1cos_m_l2 = p.l1cos_m1 - y[0] / rr;
                dy[3] = ((p.t2 * p.cos - p.t1) - p.dt1_dl2 * l1cos_m_l2) / p.dt1_dl1;
            }
            Err(e) => {
                self.failure.borrow_mut().get_or_insert(e);
                dy.fill(0.0);
            }
        }
    }
    fn solout(&mut self, _s: f64, _y: &State, _dy: &State) -> bool {
        self.failure.borrow().is_some()
    }
}

/// The probe-indentation solver for one law and rig.
pub struct IndentationSolver<'a, L: MembraneLaw + ?Sized> {
    law: &'a L,
    geometry: Geometry,
    options: SolverOptions,
}

/// Scaled shooting unknowns and their Newton state along a continuation.
#[derive(Clone, Copy, Debug)]
pub(super) struct Shot {
    delta: f64,
    q: [f64; 2],
}

impl Point<2> for Shot {
    fn at(&self) -> f64 {
        self.delta
    }
    fn q(&self) -> [f64; 2] {
        self.q
    }
}

pub(super) type Mat2 = [[f64; 2]; 2];

impl<'a, L: MembraneLaw + ?Sized> IndentationSolver<'a, L> {
    pub fn new(law: &'a L, geometry: Geometry, options: SolverOptions) -> Result<Self, SolveError> {
        geometry.validate()?;
        if !(options.rtol >= 1e-14 && options.rtol <= 1e-2) {
            return Err(SolveError::InvalidTolerance { rtol: options.rtol });
        }
        Ok(Self { law, geometry, options })
    }

    pub fn geometry(&self) -> Geometry {
        self.geometry
    }

    fn s_probe(&self) -> f64 {
        (self.geometry.probe_radius / self.geometry.clamp_radius).ln()
    }

    fn a_hat(&self) -> f64 {
        self.geometry.probe_radius / self.geometry.clamp_radius
    }

    /// Initial state and `Λ/(μA)` of a shot from scaled unknowns `q` at `δ = d/A`.
    fn start(&self, delta: f64, q: [f64; 2]) -> Result<(State, f64), MaterialError> {
        let eta = q[0] * delta;
        let e1 = q[1] * delta * delta;
        let t1 = self.law.tensions(1.0 + e1, 1.0)?.t1 / self.law.modulus();
        let ah = self.a_hat();
        let y0 = State::from([0.0, delta, ah * t1 * eta.cos(), e1, ah]);
        Ok((y0, ah * t1 * eta.sin()))
    }

    fn rhs<'f>(&self, lambda: f64, failure: &'f RefCell<Option<MaterialError>>) -> Rhs<'a, 'f, L> {
        Rhs { law: self.law, inv_mu: 1.0 / self.law.modulus(), lambda, failure }
    }

    fn tolerances(&self, delta: f64) -> (f64, f64) {
        let rtol = self.options.rtol;
        (rtol, (1e-2 * rtol * delta * delta).max(1e-300))
    }

    /// Integrates one shot and returns the scaled far-end residual
    /// `(u(A)/(Aδ²), z(A)/(Aδ))`.
    fn shoot(&self, delta: f64, q: [f64; 2]) -> Result<[f64; 2], ShotError> {
        let (y0, lambda) = self.start(delta, q).map_err(ShotError::Material)?;
        let (rtol, atol) = self.tolerances(delta);
        let failure = RefCell::new(None);
        let y = shooting::integrate(self.rhs(lambda, &failure), self.s_probe(), 0.0, y0, rtol, atol, &failure)?;
        let f = [y[0] / (delta * delta), y[1] / delta];
        if f.iter().all(|v| v.is_finite()) {
            Ok(f)
        } else {
            Err(ShotError::Integration)
        }
    }

    fn fd_jacobian(&self, delta: f64, q: [f64; 2], f0: [f64; 2]) -> Result<Mat2, ShotError> {
        fd_jacobian(&q, &f0, self.options.rtol, |qp| self.shoot(delta, *qp))
    }

    /// Newton–Broyden iteration at fixed `δ` from guess `q`. `jac` carries the
    /// Jacobian between depths. A failure carries the residual norm of the
    /// last iterate.
    fn newton(&self, delta: f64, q: [f64; 2], jac: &mut Option<Mat2>) -> Result<(Shot, usize, f64), NewtonFailure> {
        tracking_residual(|last| self.newton_broyden(delta, q, jac, last))
    }

    /// [`Self::newton`]'s iteration; `last` follows the residual norm of the
    /// current iterate, and `fresh` says whether the Jacobian was just
    /// evaluated.
    fn newton_broyden(
        &self,
        delta: f64,
        mut q: [f64; 2],
        jac: &mut Option<Mat2>,
        last: &mut f64,
    ) -> Result<(Shot, usize, f64), ShotError> {
        let rtol = self.options.rtol;
        let ftol = (10.0 * rtol).max(1e-14);
        let mut f = self.shoot(delta, q)?;
        *last = max_norm(&f);
        let mut fresh = false;
        if jac.is_none() {
            *jac = Some(self.fd_jacobian(delta, q, f)?);
            fresh = true;
        }
        for it in 0..self.options.max_newton {
            let fnorm = max_norm(&f);
            if fnorm <= ftol {
                return Ok((Shot { delta, q }, it, fnorm));
            }
            let j = jac.expect("jacobian set above");
            let Some(dq) = solve2(j, [-f[0], -f[1]], 1e-14) else {
                if fresh {
                    return Err(ShotError::Integration);
                }
                *jac = Some(self.fd_jacobian(delta, q, f)?);
                fresh = true;
                continue;
            };
            // Backtracking on the residual norm.
            let accepted = backtrack(
                &q,
                &dq,
                10,
                fresh,
                |qt| self.shoot(delta, *qt),
                |alpha, ft| max_norm(ft) < (1.0 - 0.25 * alpha) * fnorm || max_norm(ft) <= ftol,
            );
            let Some((qn, fnew)) = accepted else {
                if fresh {
                    return Err(ShotError::Integration);
                }
                *jac = Some(self.fd_jacobian(delta, q, f)?);
                fresh = true;
                continue;
            };
            let s = [qn[0] - q[0], qn[1] - q[1]];
            let step_small = s[0].abs().max(s[1].abs()) <= 10.0 * rtol * q[0].abs().max(q[1].abs()).max(1.0);
            // Broyden's rank-one update keeps the Jacobian useful for the next depth.
            let mut j = jac.expect("jacobian set above");
            let js = [j[0][0] * s[0] + j[0][1] * s[1], j[1][0] * s[0] + j[1][1] * s[1]];
            let ss = s[0] * s[0] + s[1] * s[1];
            if ss > 0.0 {
                for i in 0..2 {
                    let y = fnew[i] - f[i] - js[i];
                    for k in 0..2 {
                        j[i][k] += y * s[k] / ss;
                    }
                }
                *jac = Some(j);
            }
            fresh = false;
            q = qn;
            f = fnew;
            *last = max_norm(&f);
            if step_small {
                return Ok((Shot { delta, q }, it + 1, max_norm(&f)));
            }
        }
        let fnorm = max_norm(&f);
        if fnorm <= 1e3 * ftol {
            // Noise floor of the integrator reached: accept.
            return Ok((Shot { delta, q }, self.options.max_newton, fnorm));
        }
        Err(ShotError::Integration)
    }

    /// A first solution at a small depth, where the scaled unknowns are close
    /// to their Föppl limit; a few starting guesses make it robust for any
    /// law and rig.
    fn bootstrap(&self, delta: f64) -> Result<(Shot, Option<Mat2>), SolveError> {
        let mut last = None;
        for &k in &[1.8, 3.0, 1.0, 5.0, 0.5] {
            for &m in &[0.4, 0.2, 0.8, 1.6] {
                let q = [-k, m * k * k];
                let mut jac = None;
                match self.newton(delta, q, &mut jac) {
                    Ok((shot, _, _)) => return Ok((shot, jac)),
                    Err(e) => last = Some(e),
                }
            }
        }
        Err(self.shot_error(delta, last))
    }

    /// A first solution at `δ` from the unscaled guess `(η*, λ1* − 1)` at the
    /// probe edge (a slack membrane's tension-field cone, [`super::slack`]).
    pub(super) fn bootstrap_from(&self, delta: f64, eta: f64, e1: f64) -> Result<(Shot, Option<Mat2>), SolveError> {
        let mut jac = None;
        let q = [eta / delta, e1 / (delta * delta)];
        let (shot, _, _) = self.newton(delta, q, &mut jac).map_err(|e| self.shot_error(delta, Some(e)))?;
        Ok((shot, jac))
    }

    /// The solver's error for a failed solve at `δ`; the residual of
    /// [`SolveError::NoConvergence`] is the last iterate's, in mm (as
    /// [`Solution::residual_mm`]).
    fn shot_error(&self, delta: f64, e: Option<NewtonFailure>) -> SolveError {
        let depth = delta * self.geometry.clamp_radius;
        let iterations = self.options.max_newton;
        match e {
            Some(NewtonFailure { cause: ShotError::Material(source), .. }) => SolveError::Material { depth, source },
            Some(NewtonFailure { residual, .. }) => {
                SolveError::NoConvergence { depth, residual: residual * depth, iterations }
            }
            None => SolveError::NoConvergence { depth, residual: f64::NAN, iterations },
        }
    }

    fn solution(&self, shot: Shot, iterations: usize, fnorm: f64) -> Result<Solution, SolveError> {
        let (y0, lambda_hat) = self
            .start(shot.delta, shot.q)
            .map_err(|source| SolveError::Material { depth: shot.delta * self.geometry.clamp_radius, source })?;
        let _ = y0;
        let big_a = self.geometry.clamp_radius;
        let lambda = lambda_hat * self.law.modulus() * big_a;
        let d = shot.delta;
        Ok(Solution {
            depth: d * big_a,
            force: 2.0 * PI * lambda.abs(),
            lambda,
            eta_probe: shot.q[0] * d,
            lambda1_probe: 1.0 + shot.q[1] * d * d,
            newton_iterations: iterations,
            residual_mm: fnorm * d * big_a,
        })
    }

    /// Solves one depth (continuation from a small depth internally).
    pub fn solve(&self, depth: f64) -> Result<Solution, SolveError> {
        Ok(self.solve_curve(&[depth])?.remove(0))
    }

    /// Solves a force–displacement curve. Depths may come in any order and
    /// repeat; results are returned in input order. Depths `≤ 0` mean the
    /// probe is not pushing the membrane: zero force.
    pub fn solve_curve(&self, depths: &[f64]) -> Result<Vec<Solution>, SolveError> {
        self.solve_curve_after(depths, 0.0, |delta| self.bootstrap(delta.min(0.01)))
    }

    /// [`Self::solve_curve`] for a membrane that carries no force until the
    /// probe depth exceeds `onset` (mm; a slack membrane, see
    /// [`super::slack`]): depths `≤ onset` get zero force, and the
    /// continuation starts at the shallowest depth beyond it from
    /// `first(δ)`, a converged shot at or near `δ = d/A`.
    pub(super) fn solve_curve_after(
        &self,
        depths: &[f64],
        onset: f64,
        first: impl Fn(f64) -> Result<(Shot, Option<Mat2>), SolveError>,
    ) -> Result<Vec<Solution>, SolveError> {
        for &d in depths {
            self.geometry.check_depth(d)?;
        }
        let big_a = self.geometry.clamp_radius;
        let mut order: Vec<usize> = (0..depths.len()).filter(|&i| depths[i] > onset).collect();
        order.sort_by(|&i, &j| depths[i].total_cmp(&depths[j]));
        let mut out: Vec<Option<Solution>> = vec![None; depths.len()];
        for (i, &d) in depths.iter().enumerate() {
            if d <= onset {
                out[i] = Some(Solution {
                    depth: d,
                    force: 0.0,
                    lambda: 0.0,
                    eta_probe: 0.0,
                    lambda1_probe: 1.0,
                    newton_iterations: 0,
                    residual_mm: 0.0,
                });
            }
        }
        let mut history: Vec<Shot> = Vec::with_capacity(2);
        let mut jac: Option<Mat2> = None;
        let mut prev: Option<Solution> = None;
        for &i in &order {
            let delta = depths[i] / big_a;
            if let Some(p) = prev.filter(|p| p.depth == depths[i]) {
                out[i] = Some(p);
                continue;
            }
            if history.is_empty() {
                let (shot, j) = first(delta)?;
                history.push(shot);
                jac = j;
            }
            let (shot, iters, fnorm) = self.continue_to(delta, &mut history, &mut jac, 0)?;
            let sol = self.solution(shot, iters, fnorm)?;
            out[i] = Some(sol);
            prev = Some(sol);
        }
        Ok(out.into_iter().map(|s| s.expect("every depth solved")).collect())
    }

    /// Continuation step to `δ` with a secant predictor; bisects on failure
    /// with a fresh Jacobian.
    fn continue_to(
        &self,
        delta: f64,
        history: &mut Vec<Shot>,
        jac: &mut Option<Mat2>,
        depth_level: usize,
    ) -> Result<(Shot, usize, f64), SolveError> {
        let mut newton = |delta, guess| {
            let mut j = *jac;
            let r = self.newton(delta, guess, &mut j);
            *jac = if r.is_ok() { j } else { None };
            r
        };
        let fail = |delta, e| self.shot_error(delta, Some(e));
        shooting::continue_to(delta, history, depth_level, 12, &|d| d, &mut newton, &fail)
    }

    /// Deformed profile of a converged solution at the given reference radii
    /// (each in `[a, A]`, ascending). Integrates node to node, so values at the
    /// nodes are as accurate as the force.
    pub fn profile(&self, sol: &Solution, radii: &[f64]) -> Result<Vec<ProfilePoint>, SolveError> {
        let g = self.geometry;
        let big_a = g.clamp_radius;
        let mu = self.law.modulus();
        if sol.depth <= 0.0 {
            return Ok(radii.iter().map(|&r| flat_point(r)).collect());
        }
        let delta = sol.depth / big_a;
        let q = [sol.eta_probe / delta, (sol.lambda1_probe - 1.0) / (delta * delta)];
        let material = |source| SolveError::Material { depth: sol.depth, source };
        let (mut y, lambda_hat) = self.start(delta, q).map_err(material)?;
        let (rtol, atol) = self.tolerances(delta);
        let mut s = self.s_probe();
        let mut pts = Vec::with_capacity(radii.len());
        for &rr in radii {
            if !(rr >= g.probe_radius * (1.0 - 1e-12) && rr <= big_a * (1.0 + 1e-12)) {
                return Err(SolveError::InvalidGeometry { probe_radius: rr, clamp_radius: big_a });
            }
            let s_next = (rr / big_a).ln().clamp(self.s_probe(), 0.0);
            if s_next > s {
                let failure = RefCell::new(None);
                let rhs = self.rhs(lambda_hat, &failure);
                y = shooting::integrate(rhs, s, s_next, y, rtol, atol, &failure).map_err(|e| match e {
                    ShotError::Material(e) => material(e),
                    ShotError::Integration => {
                        SolveError::NoConvergence { depth: sol.depth, residual: f64::NAN, iterations: 0 }
                    }
                })?;
                s = s_next;
            }
            let failure = RefCell::new(None);
            let p = self.rhs(lambda_hat, &failure).local(&y).map_err(material)?;
            let big_r = y[4] * big_a;
            pts.push(ProfilePoint {
                big_r,
                r: big_r + y[0] * big_a,
                z: y[1] * big_a,
                lambda1: p.l1,
                lambda2: p.l2,
                t1: p.t1 * mu,
                t2: p.t2 * mu,
            });
        }
        Ok(pts)
    }

    /// `n` equally spaced reference radii from `a` to `A`.
    pub fn uniform_radii(&self, n: usize) -> Vec<f64> {
        let (a, b) = (self.geometry.probe_radius, self.geometry.clamp_radius);
        let n = n.max(2);
        (0..n).map(|i| if i + 1 == n { b } else { a + (b - a) * i as f64 / (n - 1) as f64 }).collect()
    }
}

fn flat_point(big_r: f64) -> ProfilePoint {
    ProfilePoint { big_r, r: big_r, z: 0.0, lambda1: 1.0, lambda2: 1.0, t1: 0.0, t2: 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ode_solvers::dop853::Dop853;
    use ode_solvers::dop_shared::OutputType;

    struct Linear;
    impl System<f64, State> for Linear {
        fn system(&self, _x: f64, y: &State, dy: &mut State) {
            dy[0] = -0.004 * y[4];
            dy[1] = -0.05;
            dy[2] = 0.02;
            dy[3] = -0.03 * y[3];
            dy[4] = y[4];
        }
    }

    /// Guards the workaround documented on [`State`]: written autonomously, a
    /// smooth problem takes a handful of DOP853 steps and is accurate.
    #[test]
    fn integrator_is_efficient_on_autonomous_systems() {
        let y0 = State::from([0.0, 0.27, 0.036, 0.1, 1.0]);
        let mut st = Dop853::new(Linear, 0.0, 2.3, 1.0, y0, 1e-10, 1e-14);
        st.set_output(OutputType::Sparse);
        let stats = st.integrate().unwrap();
        assert!(stats.accepted_steps < 40, "{} steps", stats.accepted_steps);
        let y = st.y_out().last().unwrap();
        assert!((y[0] - (-0.004 * (2.3f64.exp() - 1.0))).abs() < 1e-11);
        assert!((y[3] - 0.1 * (-0.069f64).exp()).abs() < 1e-11);
    }

    /// A solve that runs out of Newton iterations reports the far-end
    /// residual of its last iterate, not NaN.
    #[test]
    fn failed_solve_reports_a_finite_residual() {
        let law = crate::mechanics::material::FungDemiray::new(0.17, 2.7).unwrap();
        let opts = SolverOptions { max_newton: 0, ..SolverOptions::default() };
        let err = IndentationSolver::new(&law, Geometry::SEED_RIG, opts).unwrap().solve(5.0).unwrap_err();
        let SolveError::NoConvergence { residual, .. } = err else { panic!("{err}") };
        assert!(residual.is_finite() && residual > 0.0, "{residual}");
        assert!(!err.to_string().contains("NaN"), "{err}");
    }
}
