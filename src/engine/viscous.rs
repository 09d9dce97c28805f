//! Quasi-linear viscoelasticity (QLV) on the engine: a wrapper force field
//! that makes any elastic field (the capsule) relax in time.
//!
//! Fung's QLV (*Biomechanics*, 2nd ed., §7.6) writes the force as the
//! convolution of a reduced relaxation function with the rate of the
//! elastic force, `f(t) = ∫ G(t − s) ḟ_e(s) ds`, with the normalised Prony
//! series `G(t) = g∞ + Σ g_i e^{−t/τ_i}`, `g∞ = 1 − Σ g_i` (so
//! `G(t) = 1 − Σ g_i (1 − e^{−t/τ_i})`, the form `keyhole diagnose` fits and
//! writes to a preset's `[viscoelastic]` table). Here `f_e` is the elastic
//! field's whole nodal gradient vector, so every node relaxes with the same
//! kernel, as QLV's separable form prescribes.
//!
//! With the elastic force linear in time over each step of length `Δt`
//! (piecewise-linear history), the convolution has the exact recursive update
//! of the analysis' `qlv_recursive` ([`crate::identify::diagnose::hypotheses`]):
//! `h_i^k = e_i h_i^{k−1} + φ_i (f_e^k − f_e^{k−1})`, `e_i = e^{−Δt/τ_i}`,
//! `φ_i = τ_i(1 − e_i)/Δt`, and `f^k = g∞ f_e^k + Σ g_i h_i^k`. Within a step
//! the history is frozen, so the step's force is affine in the elastic one:
//! `f(x) = c f_e(x) + b` with `c = g∞ + Σ g_i φ_i` and
//! `b = Σ g_i (e_i h_i^{k−1} − φ_i f_e^{k−1})`. That is the gradient of the
//! energy `c E_e(x) + b·x`, whose Hessian is `c K_e(x)`: the backward-Euler
//! step stays a minimisation, and its Newton iteration keeps the elastic
//! field's sparsity. After each accepted step the scene calls
//! [`Viscous::commit_step`] to advance the history.

use super::solver::{EngineError, ForceField, HessianSink, V3};
use std::sync::Mutex;

/// A normalised Prony series: relaxed fractions `g_i` and times `τ_i` (s).
#[derive(Debug, Clone, PartialEq)]
pub struct Prony {
    pub g: Vec<f64>,
    pub tau: Vec<f64>,
}

impl Prony {
    /// Checks `0 ≤ g_i`, `Σ g_i < 1`, `τ_i > 0`, one `τ` per `g`.
    pub fn new(g: Vec<f64>, tau: Vec<f64>) -> Result<Prony, EngineError> {
        if g.len() != tau.len() {
            return Err(EngineError::Invalid(format!("Prony series has {} g but {} τ", g.len(), tau.len())));
        }
        if g.iter().any(|&v| !(v >= 0.0 && v.is_finite())) || g.iter().sum::<f64>() >= 1.0 {
            return Err(EngineError::Invalid(format!("Prony fractions {g:?} must be ≥ 0 and sum below 1")));
        }
        if tau.iter().any(|&t| !(t > 0.0 && t.is_finite())) {
            return Err(EngineError::Invalid(format!("Prony times {tau:?} s must be positive")));
        }
        Ok(Prony { g, tau })
    }

    /// From a preset's `[viscoelastic]` table.
    pub fn from_preset(v: &crate::io::preset::Viscoelastic) -> Result<Prony, EngineError> {
        Prony::new(v.g.clone(), v.tau_s.clone())
    }

    /// The equilibrium fraction `g∞ = 1 − Σ g_i`.
    pub fn g_inf(&self) -> f64 {
        1.0 - self.g.iter().sum::<f64>()
    }

    /// The reduced relaxation function `G(t) = 1 − Σ g_i (1 − e^{−t/τ_i})`.
    pub fn relaxation(&self, t: f64) -> f64 {
        1.0 - self.g.iter().zip(&self.tau).map(|(g, tau)| g * -(-t / tau).exp_m1()).sum::<f64>()
    }
}

/// `(e, φ) = (e^{−Δt/τ}, τ(1 − e^{−Δt/τ})/Δt)`, the latter without
/// cancellation for small `Δt/τ` (as in `qlv_recursive`).
fn decay(dt: f64, tau: f64) -> (f64, f64) {
    let x = dt / tau;
    let phi = if x < 1e-6 { 1.0 - 0.5 * x } else { -(-x).exp_m1() / x };
    ((-x).exp(), phi)
}

/// The convolution state: last accepted elastic gradient and the Prony
/// history vectors, and the step's constant `b` derived from them; `spare`
/// is the buffer the next accepted gradient is written into, so that
/// advancing the history in the physics step allocates nothing.
struct History {
    previous: Vec<V3>,
    spare: Vec<V3>,
    h: Vec<Vec<V3>>,
    constant: Vec<V3>,
    /// The step the factors are for (it may change between steps:
    /// [`Viscous::set_dt`]).
    step: StepFactors,
}

/// What depends on the step length `dt`: `(e_i, φ_i)` and `c = g∞ + Σ g_i φ_i`.
/// The history vectors do not: the recursion is exact for a
/// piecewise-linear elastic force whatever the steps' lengths.
#[derive(Debug, Clone)]
struct StepFactors {
    dt: f64,
    factors: Vec<(f64, f64)>,
    scale: f64,
}

impl StepFactors {
    fn new(prony: &Prony, dt: f64) -> Result<Self, EngineError> {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(EngineError::Invalid(format!("viscoelastic time step {dt} s must be positive")));
        }
        let factors: Vec<(f64, f64)> = prony.tau.iter().map(|&tau| decay(dt, tau)).collect();
        let scale = prony.g_inf() + prony.g.iter().zip(&factors).map(|(g, (_, phi))| g * phi).sum::<f64>();
        Ok(Self { dt, factors, scale })
    }
}

/// An elastic field made quasi-linearly viscoelastic (module doc).
pub struct Viscous<F: ForceField> {
    pub inner: F,
    prony: Prony,
    history: Mutex<History>,
    /// The inner field's gradient of the evaluation in progress, kept
    /// between evaluations so that a warm step allocates nothing
    /// (`tests/allocation.rs`).
    scratch: Mutex<Vec<V3>>,
}

impl<F: ForceField> Viscous<F> {
    /// Wraps `inner` for steps of `dt` (s), starting from a body that has
    /// rested at `x0` for all time (history equal to the elastic force there).
    pub fn new(inner: F, prony: Prony, dt: f64, x0: &[V3]) -> Result<Self, EngineError> {
        let step = StepFactors::new(&prony, dt)?;
        let mut previous = vec![[0.0; 3]; x0.len()];
        inner.accumulate(x0, &mut previous, None)?;
        let h = vec![previous.clone(); prony.g.len()];
        let field = Self {
            inner,
            prony,
            history: Mutex::new(History {
                previous,
                spare: vec![[0.0; 3]; x0.len()],
                h,
                constant: vec![[0.0; 3]; x0.len()],
                step,
            }),
            scratch: Mutex::new(vec![[0.0; 3]; x0.len()]),
        };
        field.update_constant(&mut field.lock());
        Ok(field)
    }

    pub fn prony(&self) -> &Prony {
        &self.prony
    }

    pub fn dt(&self) -> f64 {
        self.lock().step.dt
    }

    /// Makes the next steps `dt` long (s): the decay factors and `c` are
    /// recomputed, the history is kept (it does not depend on the step).
    pub fn set_dt(&self, dt: f64) -> Result<(), EngineError> {
        let step = StepFactors::new(&self.prony, dt)?;
        let mut guard = self.lock();
        guard.step = step;
        self.update_constant(&mut guard);
        Ok(())
    }

    /// The factor `c` on the elastic force within a step.
    pub fn instantaneous_scale(&self) -> f64 {
        self.lock().step.scale
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, History> {
        self.history.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// `b = Σ g_i (e_i h_i − φ_i f_e^{prev})`.
    fn update_constant(&self, s: &mut History) {
        let History { previous, h, constant, step, .. } = s;
        constant.iter_mut().for_each(|b| *b = [0.0; 3]);
        for ((g, (e, phi)), hi) in self.prony.g.iter().zip(&step.factors).zip(h.iter()) {
            for ((b, hn), pn) in constant.iter_mut().zip(hi).zip(previous.iter()) {
                for i in 0..3 {
                    b[i] += g * (e * hn[i] - phi * pn[i]);
                }
            }
        }
    }

    /// The elastic field's gradient at `x` (every node).
    pub fn elastic_gradient(&self, x: &[V3]) -> Result<Vec<V3>, EngineError> {
        let mut g = vec![[0.0; 3]; x.len()];
        self.inner.accumulate(x, &mut g, None)?;
        Ok(g)
    }

    /// Advances the history by one step of `dt` ending at the accepted
    /// positions `x`. Call exactly once after each accepted step.
    pub fn commit_step(&self, x: &[V3]) -> Result<(), EngineError> {
        let mut guard = self.lock();
        let s = &mut *guard;
        let mut fe = std::mem::take(&mut s.spare);
        fe.clear();
        fe.resize(x.len(), [0.0; 3]);
        self.inner.accumulate(x, &mut fe, None)?;
        for ((e, phi), hi) in s.step.factors.iter().zip(s.h.iter_mut()) {
            for ((hn, f), p) in hi.iter_mut().zip(&fe).zip(&s.previous) {
                for i in 0..3 {
                    hn[i] = e * hn[i] + phi * (f[i] - p[i]);
                }
            }
        }
        s.spare = std::mem::replace(&mut s.previous, fe);
        self.update_constant(s);
        Ok(())
    }
}

fn dot_all(b: &[V3], x: &[V3]) -> f64 {
    b.iter().zip(x).map(|(b, x)| b[0] * x[0] + b[1] * x[1] + b[2] * x[2]).sum()
}

impl<F: ForceField> ForceField for Viscous<F> {
    fn stencils(&self) -> Vec<Vec<usize>> {
        self.inner.stencils()
    }

    fn energy(&self, x: &[V3]) -> Result<f64, EngineError> {
        let e = self.inner.energy(x)?;
        let s = self.lock();
        Ok(s.step.scale * e + dot_all(&s.constant, x))
    }

    fn accumulate(&self, x: &[V3], grad: &mut [V3], hess: Option<&mut HessianSink>) -> Result<f64, EngineError> {
        let mut own = self.scratch.lock().unwrap_or_else(|e| e.into_inner());
        own.clear();
        own.resize(x.len(), [0.0; 3]);
        let scale = self.instantaneous_scale();
        let e = match hess {
            Some(sink) => self.inner.accumulate(x, &mut own, Some(&mut sink.scaled(scale)))?,
            None => self.inner.accumulate(x, &mut own, None)?,
        };
        let s = self.lock();
        for ((g, o), b) in grad.iter_mut().zip(own.iter()).zip(&s.constant) {
            for i in 0..3 {
                g[i] += scale * o[i] + b[i];
            }
        }
        Ok(scale * e + dot_all(&s.constant, x))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::capsule::Capsule;
    use crate::engine::mesh::annulus;
    use crate::engine::solver::TissueSystem;
    use crate::mechanics::material::NeoHookean;

    fn deformed(reference: &[V3], s: f64) -> Vec<V3> {
        reference
            .iter()
            .enumerate()
            .map(|(n, p)| {
                let k = n as f64;
                let r = p[0].hypot(p[1]);
                [
                    p[0] * (1.0 + 0.05 * s),
                    p[1] * (1.0 + 0.03 * s * (0.7 * k).cos()),
                    s * (3.0 - 0.4 * r) + 0.02 * k.sin(),
                ]
            })
            .collect()
    }

    fn fixed_rings(ring: &[usize]) -> Vec<bool> {
        let last = *ring.iter().max().unwrap();
        ring.iter().map(|&r| r == 0 || r == last).collect()
    }

    #[test]
    fn gradient_and_hessian_match_finite_differences() {
        let law = NeoHookean::new(0.2).unwrap();
        let (mesh, ring) = annulus(1.0, 4.0, 8);
        let x0 = mesh.vertices.clone();
        let prony = Prony::new(vec![0.3, 0.2], vec![0.5, 4.0]).unwrap();
        let field = Viscous::new(Capsule::new(&law, &mesh).unwrap(), prony, 0.1, &x0).unwrap();
        // A non-trivial history: two committed steps.
        field.commit_step(&deformed(&x0, 0.5)).unwrap();
        field.commit_step(&deformed(&x0, 1.0)).unwrap();
        let x = deformed(&x0, 1.3);
        let mut grad = vec![[0.0; 3]; x.len()];
        let e = field.accumulate(&x, &mut grad, None).unwrap();
        assert!((e - field.energy(&x).unwrap()).abs() < 1e-12 * e.abs().max(1.0));
        let h = 1e-6;
        let fd = crate::testing::central_gradient(&x, h, |y| field.energy(y).unwrap());
        for (n, i) in (0..x.len()).flat_map(|n| (0..3).map(move |i| (n, i))) {
            assert!(
                (fd[n][i] - grad[n][i]).abs() < 1e-6 * (1.0 + grad[n][i].abs()),
                "g[{n}][{i}]: {} vs {}",
                fd[n][i],
                grad[n][i]
            );
        }
        // Hessian over the free dofs against differences of the gradient.
        let fixed = fixed_rings(&ring);
        let system = TissueSystem::new(&fixed, vec![Box::new(&field)]).unwrap();
        let k = system.dense_hessian(&x).unwrap();
        let nd = system.n_free_dofs();
        let free: Vec<usize> = (0..x.len()).filter(|&n| !fixed[n]).collect();
        let mut worst = 0.0f64;
        for (cb, &nb) in free.iter().enumerate() {
            for j in 0..3 {
                let (xp, xm) = crate::testing::nudged(&x, nb, j, h);
                let (mut gp, mut gm) = (vec![[0.0; 3]; x.len()], vec![[0.0; 3]; x.len()]);
                field.accumulate(&xp, &mut gp, None).unwrap();
                field.accumulate(&xm, &mut gm, None).unwrap();
                for (ra, &na) in free.iter().enumerate() {
                    for i in 0..3 {
                        let fd = (gp[na][i] - gm[na][i]) / (2.0 * h);
                        let an = k[(3 * ra + i) * nd + 3 * cb + j];
                        worst = worst.max((fd - an).abs());
                    }
                }
            }
        }
        let scale = k.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(worst < 1e-6 * scale, "Hessian off by {worst} (largest entry {scale})");
        // And it is exactly c times the elastic stiffness.
        let capsule = Capsule::new(&law, &mesh).unwrap();
        let ke = TissueSystem::new(&fixed, vec![Box::new(capsule)]).unwrap().dense_hessian(&x).unwrap();
        let c = field.instantaneous_scale();
        assert!(c > field.prony().g_inf() && c < 1.0);
        for (a, b) in k.iter().zip(&ke) {
            assert!((a - c * b).abs() <= 1e-12 * scale);
        }
    }

    #[test]
    fn without_relaxation_it_is_the_elastic_field() {
        let law = NeoHookean::new(0.2).unwrap();
        let (mesh, _) = annulus(1.0, 4.0, 8);
        let x0 = mesh.vertices.clone();
        let prony = Prony::new(vec![0.0], vec![1.0]).unwrap();
        let field = Viscous::new(Capsule::new(&law, &mesh).unwrap(), prony, 0.05, &x0).unwrap();
        let capsule = Capsule::new(&law, &mesh).unwrap();
        assert_eq!(field.instantaneous_scale(), 1.0);
        for s in [0.3, 0.9, 1.4] {
            let x = deformed(&x0, s);
            let (mut gv, mut ge) = (vec![[0.0; 3]; x.len()], vec![[0.0; 3]; x.len()]);
            let ev = field.accumulate(&x, &mut gv, None).unwrap();
            let ee = capsule.accumulate(&x, &mut ge, None).unwrap();
            assert_eq!(ev, ee);
            assert_eq!(gv, ge);
            field.commit_step(&x).unwrap();
        }
    }

    #[test]
    fn held_deformation_relaxes_as_the_prony_series() {
        // Step to a deformation in one step and hold it: the force follows
        // G(t) exactly after the first step (piecewise-linear history).
        let law = NeoHookean::new(0.2).unwrap();
        let (mesh, _) = annulus(1.0, 4.0, 8);
        let x0 = mesh.vertices.clone();
        let prony = Prony::new(vec![0.4], vec![1.0]).unwrap();
        let dt = 0.01;
        let field = Viscous::new(Capsule::new(&law, &mesh).unwrap(), prony.clone(), dt, &x0).unwrap();
        let x = deformed(&x0, 1.0);
        let fe = field.elastic_gradient(&x).unwrap();
        let probe = |g: &[V3]| g.iter().map(|v| v[2]).sum::<f64>() + 0.3 * g[5][0];
        let mut grad = vec![[0.0; 3]; x.len()];
        for k in 1..=300 {
            grad.iter_mut().for_each(|g| *g = [0.0; 3]);
            field.accumulate(&x, &mut grad, None).unwrap();
            field.commit_step(&x).unwrap();
            // Ramp over the first step: G averaged over it, then G(t − Δt/2)
            // to O(Δt²/τ²).
            let t = k as f64 * dt - 0.5 * dt;
            let want = prony.relaxation(t);
            let got = probe(&grad) / probe(&fe);
            assert!((got - want).abs() < 1e-4, "t = {t}: {got} vs {want}");
        }
    }

    /// A held deformation relaxes the same when the step length changes
    /// during the hold (2× and 4× longer steps, then back): the history
    /// does not depend on the steps, only the factors do.
    #[test]
    fn the_step_may_change_during_a_hold() {
        let law = NeoHookean::new(0.2).unwrap();
        let (mesh, _) = annulus(1.0, 4.0, 8);
        let x0 = mesh.vertices.clone();
        let prony = Prony::new(vec![0.3, 0.2], vec![0.3, 2.0]).unwrap();
        let field = Viscous::new(Capsule::new(&law, &mesh).unwrap(), prony.clone(), 0.01, &x0).unwrap();
        let x = deformed(&x0, 1.0);
        let fe = field.elastic_gradient(&x).unwrap();
        let probe = |g: &[V3]| g.iter().map(|v| v[2]).sum::<f64>() + 0.3 * g[5][0];
        let mut t = 0.0;
        let mut checked = 0;
        for (steps, dt) in [(20, 0.01), (10, 0.02), (25, 0.04), (30, 0.01)] {
            field.set_dt(dt).unwrap();
            assert_eq!(field.dt(), dt);
            for _ in 0..steps {
                let mut grad = vec![[0.0; 3]; x.len()];
                field.accumulate(&x, &mut grad, None).unwrap();
                field.commit_step(&x).unwrap();
                t += dt;
                // After the first (ramp) step of 0.01 s the force is G(t − 0.005) exactly
                // for a held deformation, whatever the later steps' lengths.
                let want = prony.relaxation(t - 0.005);
                let got = probe(&grad) / probe(&fe);
                assert!((got - want).abs() < 2e-4, "t = {t}: {got} vs {want}");
                checked += 1;
            }
        }
        assert_eq!(checked, 85);
        assert!(field.set_dt(0.0).is_err() && field.set_dt(f64::NAN).is_err());
        assert_eq!(field.dt(), 0.01, "a refused step length changes nothing");
    }

    #[test]
    fn bad_series_are_refused() {
        assert!(Prony::new(vec![0.6, 0.5], vec![1.0, 2.0]).is_err());
        assert!(Prony::new(vec![0.2], vec![0.0]).is_err());
        assert!(Prony::new(vec![0.2], vec![1.0, 2.0]).is_err());
        assert!(Prony::new(vec![-0.1], vec![1.0]).is_err());
    }
}
