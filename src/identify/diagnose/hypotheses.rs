//! The catalogue of left-out physics: each entry extends the elastic
//! Fung–Demiray indentation model (seed 000, Section 4.2, `f = 2π|Λ| + ε`) by
//! a few parameters and has a one-line physical description. This module owns
//! the elastic core (unit-modulus curves from
//! [`crate::mechanics::membrane::IndentationSolver`] interpolated by a cubic
//! spline, [`ElasticCore`]), the forward model of every entry ([`Candidate`],
//! a [`ForwardModel`] over the sample indices of a [`Samples`] set) and the
//! plate-bending stiffness; it must not score or choose between entries (the
//! pipeline in [`super`] does).

use crate::identify::fit::{FitError, ForwardModel};
use crate::math::linear_fit;
use crate::mechanics::material::FungDemiray;
use crate::mechanics::membrane::{Geometry, IndentationSolver, Prestretched, SolverOptions};
use nalgebra::DMatrix;
use std::cell::RefCell;
use std::collections::HashMap;
use std::f64::consts::PI;
use std::rc::Rc;

use super::locate::Phase;

/// The samples of one or more recordings of one specimen, flattened.
#[derive(Debug, Clone)]
pub struct Samples {
    pub geometry: Geometry,
    pub depth: Vec<f64>,
    pub force: Vec<f64>,
    pub time: Vec<f64>,
    pub cycle: Vec<u32>,
    pub phase: Vec<Phase>,
    /// Index ranges of each recording (series) in the flat arrays.
    pub series: Vec<std::ops::Range<usize>>,
}

impl Samples {
    pub fn len(&self) -> usize {
        self.depth.len()
    }
    pub fn is_empty(&self) -> bool {
        self.depth.is_empty()
    }
    pub fn max_depth(&self) -> f64 {
        self.depth.iter().copied().fold(0.0, f64::max)
    }
    /// Highest cycle index in any recording.
    pub fn cycles(&self) -> u32 {
        self.cycle.iter().copied().max().unwrap_or(1)
    }
    /// Whether the time axis carries information beyond a single ramp: a
    /// hold, an unloading leg, several cycles or recordings.
    pub fn has_time_structure(&self) -> bool {
        self.series.len() > 1 || self.phase.iter().any(|p| *p != Phase::Loading)
    }
}

/// The catalogue entries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kind {
    None,
    ViscoelasticRelaxation,
    Preconditioning,
    BendingStiffness,
    Pretension,
    DisplacementOffset,
    InstrumentCompliance,
}

/// One extra parameter of an entry: name, admissible range, starting values,
/// finite-difference step.
#[derive(Debug, Clone, Copy)]
pub struct Extra {
    pub name: &'static str,
    pub lo: f64,
    pub hi: f64,
    pub starts: &'static [f64],
    pub step: f64,
}

impl Kind {
    pub const ALL: [Kind; 7] = [
        Kind::None,
        Kind::ViscoelasticRelaxation,
        Kind::Preconditioning,
        Kind::BendingStiffness,
        Kind::Pretension,
        Kind::DisplacementOffset,
        Kind::InstrumentCompliance,
    ];

    pub fn id(self) -> &'static str {
        match self {
            Kind::None => "none",
            Kind::ViscoelasticRelaxation => "viscoelastic_relaxation",
            Kind::Preconditioning => "preconditioning",
            Kind::BendingStiffness => "bending_stiffness",
            Kind::Pretension => "pretension",
            Kind::DisplacementOffset => "displacement_offset",
            Kind::InstrumentCompliance => "instrument_compliance",
        }
    }

    pub fn from_id(id: &str) -> Option<Kind> {
        Kind::ALL.into_iter().find(|k| k.id() == id)
    }

    pub fn description(self) -> &'static str {
        match self {
            Kind::None => "elastic Fung–Demiray membrane with a force offset (the baseline)",
            Kind::ViscoelasticRelaxation => {
                "quasi-linear viscoelasticity (Fung): the elastic force relaxes with a one-term Prony series"
            }
            Kind::Preconditioning => "the tissue softens over repeated cycles: μ_c = μ[1 − s(1 − e^(−(c−1)/c0))]",
            Kind::BendingStiffness => {
                "the wall resists bending: a clamped plate of rigidity D under a rigid punch adds a force linear in d"
            }
            Kind::Pretension => {
                "the membrane was pre-stretched by λ0 in its clamp (solved in the boundary value problem)"
            }
            Kind::DisplacementOffset => "the contact point was misread: the membrane is reached at d = δ, not d = 0",
            Kind::InstrumentCompliance => {
                "the probe/load cell deflects: measured d = membrane depth + c·F (compliance c)"
            }
        }
    }

    /// Extra parameters beyond `(mu, gamma, offset_N)`.
    pub fn extras(self) -> &'static [Extra] {
        match self {
            Kind::None => &[],
            Kind::ViscoelasticRelaxation => &[
                Extra { name: "g", lo: 0.0, hi: 0.95, starts: &[0.1, 0.3], step: 1e-5 },
                Extra { name: "log10_tau_s", lo: -1.5, hi: 4.0, starts: &[0.0, 0.7, 1.3, 2.0], step: 1e-5 },
            ],
            Kind::Preconditioning => &[
                Extra { name: "s", lo: 0.0, hi: 0.95, starts: &[0.1, 0.25], step: 1e-5 },
                Extra { name: "c0", lo: 0.2, hi: 20.0, starts: &[0.5, 1.0, 3.0], step: 1e-5 },
            ],
            Kind::BendingStiffness => {
                &[Extra { name: "D_N_mm", lo: 0.0, hi: 1e3, starts: &[0.0, 0.05, 0.2], step: 1e-6 }]
            }
            Kind::Pretension => {
                &[Extra { name: "prestrain", lo: 0.0, hi: 0.5, starts: &[0.01, 0.03, 0.08], step: 1e-5 }]
            }
            Kind::DisplacementOffset => {
                &[Extra { name: "delta_mm", lo: -5.0, hi: 5.0, starts: &[-1.5, -0.5, 0.5, 1.5], step: 1e-5 }]
            }
            Kind::InstrumentCompliance => {
                &[Extra { name: "c_mm_per_N", lo: 0.0, hi: 20.0, starts: &[0.1, 0.4, 1.0], step: 1e-5 }]
            }
        }
    }

    /// The parameter whose recovery the blind evaluation checks.
    pub fn main_param(self) -> Option<&'static str> {
        match self {
            Kind::None => None,
            Kind::ViscoelasticRelaxation => Some("g"),
            Kind::Preconditioning => Some("softening_last"),
            Kind::BendingStiffness => Some("D_N_mm"),
            Kind::Pretension => Some("prestrain"),
            Kind::DisplacementOffset => Some("delta_mm"),
            Kind::InstrumentCompliance => Some("c_mm_per_N"),
        }
    }

    /// Whether the samples can show this effect at all.
    pub fn applicable(self, s: &Samples) -> bool {
        match self {
            Kind::ViscoelasticRelaxation => s.has_time_structure(),
            Kind::Preconditioning => s.cycles() >= 3,
            _ => true,
        }
    }

    /// The measurement that tells this entry from the others.
    pub fn telltale(self) -> &'static str {
        match self {
            Kind::None => "",
            Kind::ViscoelasticRelaxation => "a hold at constant depth (relaxation) or a second probe rate",
            Kind::Preconditioning => {
                "repeated cycles with a rest between them (softening persists, relaxation recovers)"
            }
            Kind::BendingStiffness => "dense data below 3 mm and a thicker or thinner wall of the same tissue",
            Kind::Pretension => "the sample's free size before clamping, or data below 3 mm",
            Kind::DisplacementOffset => "an independent contact detection (force threshold or imaging at touch-down)",
            Kind::InstrumentCompliance => "a push against a rigid surface to calibrate the rig's deflection",
        }
    }
}

/// Names of every parameter of an entry, in θ order.
pub fn param_names(kind: Kind) -> Vec<String> {
    let mut v = vec!["mu".to_string(), "gamma".to_string(), "offset_N".to_string()];
    v.extend(kind.extras().iter().map(|e| e.name.to_string()));
    v
}

/// Bounds of `(mu, gamma, offset_N)`.
const BASE_BOUNDS: [(f64, f64); 3] = [(1e-6, 100.0), (0.0, 20.0), (-10.0, 10.0)];

/// Stiffness `k = F/w` (N/mm) of a clamped circular plate of rigidity `D`
/// (N·mm) and radius `A`, loaded through a rigid flat punch of radius `a`
/// bonded to it (zero slope at `r = a` and `r = A`).
///
/// Kirchhoff plate theory, axisymmetric bending (Timoshenko & Woinowsky-Krieger,
/// *Theory of Plates and Shells*, 2nd ed., §§15–18): with shear `Q = F/(2πr)`
/// the slope is `φ = C2/r + 2C3 r + k(2r ln r + r)`, `k = F/(8πD)`; the two
/// zero-slope conditions fix `C2, C3`, and the punch deflection is
/// `w = −∫_a^A φ dr = −[C2 ln(A/a) + C3(A² − a²) + k(A² ln A − a² ln a)]`.
/// For `a → 0` this is the point-loaded clamped plate `w = F A²/(16πD)`.
/// Added to the membrane force (superposition of bending and stretching),
/// it is the small-deflection correction that seed 001 (Liu et al.) points
/// to when its membrane model under-predicts forces below about 15 % approach.
pub fn plate_stiffness(d_rigidity: f64, geometry: Geometry) -> f64 {
    let big_a = geometry.clamp_radius;
    let beta = geometry.probe_radius / big_a;
    // Work at A = 1 (w scales as A²) with F = 1.
    let k = 1.0 / (8.0 * PI);
    let (a, la) = (beta, beta.ln());
    let c3 = -k * (1.0 - a * a * (2.0 * la + 1.0)) / (2.0 * (1.0 - a * a));
    let c2 = -2.0 * c3 - k;
    let w_hat = -(c2 * (-la) + c3 * (1.0 - a * a) + k * (-a * a * la));
    d_rigidity / (w_hat * big_a * big_a)
}

/// Natural cubic spline through `(x_i, y_i)`, `x` ascending.
#[derive(Debug, Clone)]
pub struct Spline {
    x: Vec<f64>,
    y: Vec<f64>,
    m: Vec<f64>,
}

impl Spline {
    pub fn natural(x: Vec<f64>, y: Vec<f64>) -> Spline {
        let n = x.len();
        let mut m = vec![0.0; n];
        if n > 2 {
            // Tridiagonal system for the second derivatives (Thomas algorithm).
            let mut c = vec![0.0; n];
            let mut d = vec![0.0; n];
            for i in 1..n - 1 {
                let (h0, h1) = (x[i] - x[i - 1], x[i + 1] - x[i]);
                let rhs = 6.0 * ((y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0);
                let diag = 2.0 * (h0 + h1) - h0 * c[i - 1];
                c[i] = h1 / diag;
                d[i] = (rhs - h0 * d[i - 1]) / diag;
            }
            for i in (1..n - 1).rev() {
                m[i] = d[i] - c[i] * m[i + 1];
            }
        }
        Spline { x, y, m }
    }

    /// Value and slope at `t` (clamped to the node range; linear beyond it).
    pub fn eval(&self, t: f64) -> (f64, f64) {
        let n = self.x.len();
        let i = match self.x.partition_point(|&v| v <= t) {
            0 => 0,
            k if k >= n => n - 2,
            k => k - 1,
        };
        let h = self.x[i + 1] - self.x[i];
        let (a, b) = ((self.x[i + 1] - t) / h, (t - self.x[i]) / h);
        let (m0, m1) = (self.m[i], self.m[i + 1]);
        let f = a * self.y[i] + b * self.y[i + 1] + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * h * h / 6.0;
        let df = (self.y[i + 1] - self.y[i]) / h + ((1.0 - 3.0 * a * a) * m0 + (3.0 * b * b - 1.0) * m1) * h / 6.0;
        (f, df)
    }
}

/// Unit-modulus indentation curves `U(d; γ, λ0) = f/μ`, solved on a depth
/// grid and cached per `(γ, λ0)`.
///
/// Every model is linear in `μ` (all laws scale with their modulus), so one
/// solved unit curve per `(γ, λ0)` serves every sample: the cost of a model
/// evaluation is one small solve (cached) plus a pass over the samples.
#[derive(Debug)]
pub struct ElasticCore {
    pub geometry: Geometry,
    grid: Vec<f64>,
    options: SolverOptions,
    cache: RefCell<HashMap<(u64, u64), Rc<Spline>>>,
}

/// Grid nodes of the elastic core. 97 nodes over the range keep the spline
/// error near 1e-7 of the force, far below any realistic noise.
const CORE_NODES: usize = 97;

impl ElasticCore {
    /// A core covering depths up to `max_depth` (plus room for a contact-point
    /// shift of the displacement-offset entry).
    pub fn new(geometry: Geometry, max_depth: f64) -> ElasticCore {
        let top = (max_depth + 5.5) * 1.02;
        let grid = (0..CORE_NODES).map(|i| top * i as f64 / (CORE_NODES - 1) as f64).collect();
        ElasticCore { geometry, grid, options: SolverOptions::with_rtol(1e-9), cache: RefCell::new(HashMap::new()) }
    }

    pub fn unit(&self, gamma: f64, lambda0: f64) -> Result<Rc<Spline>, FitError> {
        let key = (gamma.to_bits(), lambda0.to_bits());
        if let Some(s) = self.cache.borrow().get(&key) {
            return Ok(s.clone());
        }
        let law = FungDemiray::new(1.0, gamma)?;
        let depths = &self.grid[1..];
        let sols = if lambda0 == 1.0 {
            IndentationSolver::new(&law, self.geometry, self.options)?.solve_curve(depths)?
        } else {
            let pre = Prestretched::new(&law, lambda0)?;
            IndentationSolver::new(&pre, self.geometry, self.options)?.solve_curve(depths)?
        };
        let mut y = vec![0.0];
        y.extend(sols.iter().map(|s| s.force));
        let spline = Rc::new(Spline::natural(self.grid.clone(), y));
        let mut cache = self.cache.borrow_mut();
        if cache.len() > 64 {
            cache.clear();
        }
        cache.insert(key, spline.clone());
        Ok(spline)
    }
}

/// `U` at depth `d` (zero force when the probe is not pushing).
fn at(u: &Spline, d: f64) -> f64 {
    if d <= 0.0 {
        0.0
    } else {
        u.eval(d).0
    }
}

/// One catalogue entry as a forward model over sample indices.
pub struct Candidate<'s> {
    pub kind: Kind,
    pub samples: &'s Samples,
    pub core: ElasticCore,
    /// The fitted baseline `(mu, gamma, offset_N)` that seeds the starts.
    pub base: Option<[f64; 3]>,
}

impl<'s> Candidate<'s> {
    pub fn new(kind: Kind, samples: &'s Samples, base: Option<[f64; 3]>) -> Self {
        Candidate { kind, samples, core: ElasticCore::new(samples.geometry, samples.max_depth()), base }
    }

    fn bounds(&self) -> Vec<(f64, f64)> {
        let mut b = BASE_BOUNDS.to_vec();
        b.extend(self.kind.extras().iter().map(|e| (e.lo, e.hi)));
        b
    }

    /// Predicted force at every sample.
    pub fn predict_all(&self, theta: &[f64]) -> Result<Vec<f64>, FitError> {
        let s = self.samples;
        let (mu, gamma, eps) = (theta[0], theta[1], theta[2]);
        let lambda0 = if self.kind == Kind::Pretension { 1.0 + theta[3] } else { 1.0 };
        let u = self.core.unit(gamma, lambda0)?;
        let n = s.len();
        let out = match self.kind {
            Kind::None | Kind::Pretension => (0..n).map(|i| mu * at(&u, s.depth[i]) + eps).collect(),
            Kind::BendingStiffness => {
                let k = plate_stiffness(theta[3], s.geometry);
                (0..n).map(|i| mu * at(&u, s.depth[i]) + k * s.depth[i].max(0.0) + eps).collect()
            }
            Kind::DisplacementOffset => (0..n).map(|i| mu * at(&u, s.depth[i] - theta[3]) + eps).collect(),
            Kind::Preconditioning => {
                let (soft, c0) = (theta[3], theta[4]);
                (0..n)
                    .map(|i| {
                        let c = s.cycle[i].max(1) as f64;
                        mu * (1.0 - soft * (1.0 - (-(c - 1.0) / c0).exp())) * at(&u, s.depth[i]) + eps
                    })
                    .collect()
            }
            Kind::InstrumentCompliance => {
                (0..n).map(|i| mu * membrane_depth_force(&u, mu, theta[3], s.depth[i]) + eps).collect()
            }
            Kind::ViscoelasticRelaxation => {
                let (g, tau) = (theta[3], 10f64.powf(theta[4]));
                let mut out = vec![0.0; n];
                for r in &s.series {
                    qlv_recursive(&s.time[r.clone()], r.clone().map(|i| mu * at(&u, s.depth[i])), g, tau)
                        .into_iter()
                        .zip(r.clone())
                        .for_each(|(f, i)| out[i] = f + eps);
                }
                out
            }
        };
        Ok(out)
    }

    /// Derived parameters reported beside θ (e.g. the softening reached by
    /// the last cycle, the plate stiffness).
    pub fn derived(&self, theta: &[f64]) -> Vec<(String, f64)> {
        match self.kind {
            Kind::Preconditioning => {
                let c = self.samples.cycles() as f64;
                vec![("softening_last".into(), theta[3] * (1.0 - (-(c - 1.0) / theta[4]).exp()))]
            }
            Kind::BendingStiffness => {
                vec![("k_plate_N_per_mm".into(), plate_stiffness(theta[3], self.samples.geometry))]
            }
            Kind::ViscoelasticRelaxation => vec![("tau_s".into(), 10f64.powf(theta[4]))],
            Kind::InstrumentCompliance if theta[3] > 0.0 => vec![("k_rig_N_per_mm".into(), 1.0 / theta[3])],
            _ => vec![],
        }
    }

    /// Starting points: the baseline with each grid value of the extras,
    /// `μ` and `ε` re-solved linearly, best first.
    fn grid_starts(&self) -> Result<Vec<Vec<f64>>, FitError> {
        let base = match self.base {
            Some(b) => b,
            None => return self.baseline_starts(),
        };
        let extras = self.kind.extras();
        let mut combos: Vec<Vec<f64>> = vec![vec![]];
        for e in extras {
            combos = combos.iter().flat_map(|c| e.starts.iter().map(move |&v| [c.clone(), vec![v]].concat())).collect();
        }
        let mut scored = vec![];
        for c in combos {
            let mut t = vec![base[0], base[1], 0.0];
            t.extend(c);
            let Ok(p) = self.predict_all(&t) else { continue };
            let Some((a, eps, ssr)) = linear_fit(&p, &self.samples.force) else { continue };
            if a > 0.0 {
                t[0] *= a;
                t[2] = eps;
                if self.kind == Kind::BendingStiffness {
                    t[3] *= a;
                }
                scored.push((ssr, t));
            }
        }
        scored.sort_by(|a, b| a.0.total_cmp(&b.0));
        Ok(scored.into_iter().map(|(_, t)| t).collect())
    }

    /// Baseline starts: `μ`, `ε` by linear least squares on a `γ` grid.
    fn baseline_starts(&self) -> Result<Vec<Vec<f64>>, FitError> {
        let mut scored = vec![];
        for g in [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.5, 8.0, 10.0] {
            let Ok(u) = self.core.unit(g, 1.0) else { continue };
            let p: Vec<f64> = self.samples.depth.iter().map(|&d| at(&u, d)).collect();
            let Some((mu, eps, ssr)) = linear_fit(&p, &self.samples.force) else { continue };
            if mu > 0.0 {
                scored.push((ssr, vec![mu, g, eps]));
            }
        }
        if scored.is_empty() {
            return Err(FitError::NoConvergence("the force does not rise with depth as a membrane's does".into()));
        }
        scored.sort_by(|a, b| a.0.total_cmp(&b.0));
        Ok(scored.into_iter().map(|(_, t)| t).collect())
    }
}

/// Membrane force per unit modulus when the rig deflects: the measured depth
/// is `d = d_m + c μ U(d_m)`; `d_m` solves it by safeguarded Newton (the left
/// side increases monotonically with `d_m`).
fn membrane_depth_force(u: &Spline, mu: f64, c: f64, d: f64) -> f64 {
    if d <= 0.0 {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0, d);
    let mut x = d;
    for _ in 0..60 {
        let (f, df) = u.eval(x);
        let g = x + c * mu * f - d;
        if g.abs() <= 1e-13 * d {
            break;
        }
        if g > 0.0 {
            hi = x;
        } else {
            lo = x;
        }
        let mut next = x - g / (1.0 + c * mu * df);
        if !(next > lo && next < hi) {
            next = 0.5 * (lo + hi);
        }
        x = next;
    }
    at(u, x)
}

/// Quasi-linear viscoelasticity (Fung, *Biomechanics*, 2nd ed., §7.6):
/// `F(t) = ∫ G(t − s) dFe(s)` with `G = (1 − g) + g e^{−t/τ}` (normalised,
/// `G(0) = 1`), so `F = (1 − g)Fe + gH` with `H' = Fe' − H/τ`. For `Fe`
/// piecewise linear in time between samples the update of `H` over a step
/// `Δ` is exact: `H ← e^{−Δ/τ}H + (ΔFe/Δ) τ (1 − e^{−Δ/τ})`. The recording is
/// taken to start from rest (`H = Fe` at the first sample).
pub fn qlv_recursive(time: &[f64], fe: impl Iterator<Item = f64>, g: f64, tau: f64) -> Vec<f64> {
    let fe: Vec<f64> = fe.collect();
    let mut out = Vec::with_capacity(fe.len());
    let mut h = fe.first().copied().unwrap_or(0.0);
    for k in 0..fe.len() {
        if k > 0 {
            let dt = time[k] - time[k - 1];
            let df = fe[k] - fe[k - 1];
            if dt > 0.0 {
                let e = (-dt / tau).exp();
                // τ(1 − e^{−Δ/τ})/Δ without cancellation for small Δ/τ.
                let x = dt / tau;
                let phi = if x < 1e-6 { 1.0 - 0.5 * x } else { -(-x).exp_m1() / x };
                h = e * h + df * phi;
            } else {
                h += df;
            }
        }
        out.push((1.0 - g) * fe[k] + g * h);
    }
    out
}

impl ForwardModel for Candidate<'_> {
    fn param_names(&self) -> Vec<String> {
        param_names(self.kind)
    }

    /// `x` holds sample indices.
    fn predict(&self, theta: &[f64], x: &[f64]) -> Result<Vec<f64>, FitError> {
        let all = self.predict_all(theta)?;
        Ok(x.iter().map(|&i| all[i as usize]).collect())
    }

    /// Forward differences (backward at an upper bound): the base point's
    /// curve is cached, so a column costs one pass over the samples, plus one
    /// curve solve for `γ` and for the pre-strain. `μ` and `ε` enter linearly;
    /// `γ`'s step sits well above the core's solver tolerance (1e-9), and the
    /// O(h) truncation error only slows Levenberg–Marquardt, never biases the
    /// optimum (the residuals are exact).
    fn jacobian(&self, theta: &[f64], x: &[f64]) -> Result<DMatrix<f64>, FitError> {
        let bounds = self.bounds();
        let mut steps = vec![1e-6 * theta[0].abs().max(1e-6), 1e-4 * theta[1].abs().max(0.05), 1e-6];
        steps.extend(self.kind.extras().iter().map(|e| e.step));
        let base = self.predict(theta, x)?;
        let mut j = DMatrix::zeros(x.len(), theta.len());
        for k in 0..theta.len() {
            let mut h = steps[k];
            if theta[k] + h > bounds[k].1 {
                h = -h;
            }
            let mut tp = theta.to_vec();
            tp[k] += h;
            let fp = self.predict(&tp, x)?;
            for i in 0..x.len() {
                j[(i, k)] = (fp[i] - base[i]) / h;
            }
        }
        Ok(j)
    }

    fn starts(&self, _x: &[f64], _y: &[f64]) -> Result<Vec<Vec<f64>>, FitError> {
        let mut s = self.grid_starts()?;
        // The grid scores every extra-parameter combination at the baseline's
        // curve (no new solves); one Levenberg–Marquardt run from its best
        // point suffices for an extension, the baseline keeps two γ starts.
        if self.base.is_some() {
            s.truncate(1);
        }
        if s.is_empty() {
            return Err(FitError::NoConvergence(format!("no admissible start for {}", self.kind.id())));
        }
        Ok(s)
    }

    fn project(&self, theta: &mut [f64]) {
        for (t, (lo, hi)) in theta.iter_mut().zip(self.bounds()) {
            *t = if t.is_finite() { t.clamp(lo, hi) } else { lo.max(0.0).min(hi) };
        }
    }
}

/// A catalogue entry with the force offset held at zero: the physical
/// alternatives to a free offset (a load cell tared at contact reads zero
/// before the probe touches), tested when the baseline's offset is
/// unphysical. θ is the entry's θ without `offset_N`.
pub struct ZeroOffset<'s>(pub Candidate<'s>);

impl ZeroOffset<'_> {
    pub fn full(theta: &[f64]) -> Vec<f64> {
        let mut t = theta[..2].to_vec();
        t.push(0.0);
        t.extend_from_slice(&theta[2..]);
        t
    }
}

impl ForwardModel for ZeroOffset<'_> {
    fn param_names(&self) -> Vec<String> {
        let mut n = self.0.param_names();
        n.remove(2);
        n
    }
    fn predict(&self, theta: &[f64], x: &[f64]) -> Result<Vec<f64>, FitError> {
        self.0.predict(&ZeroOffset::full(theta), x)
    }
    fn jacobian(&self, theta: &[f64], x: &[f64]) -> Result<DMatrix<f64>, FitError> {
        Ok(self.0.jacobian(&ZeroOffset::full(theta), x)?.remove_column(2))
    }
    /// The inner starts with `μ` re-scaled by least squares through the origin.
    fn starts(&self, x: &[f64], y: &[f64]) -> Result<Vec<Vec<f64>>, FitError> {
        let mut out = vec![];
        for mut t in self.0.starts(x, y)? {
            t[2] = 0.0;
            let p = self.0.predict(&t, x)?;
            let (pp, py) = p.iter().zip(y).fold((0.0, 0.0), |(a, b), (p, y)| (a + p * p, b + p * y));
            if pp > 0.0 && py > 0.0 {
                let s = py / pp;
                t[0] *= s;
                if self.0.kind == Kind::BendingStiffness {
                    t[3] *= s;
                }
            }
            t.remove(2);
            out.push(t);
        }
        Ok(out)
    }
    fn project(&self, theta: &mut [f64]) {
        let mut t = ZeroOffset::full(theta);
        self.0.project(&mut t);
        t.remove(2);
        theta.copy_from_slice(&t);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plate_stiffness_tends_to_the_point_load_plate() {
        let g = Geometry::new(1e-6, 20.0).unwrap();
        let k = plate_stiffness(1.0, g);
        let exact = 16.0 * PI / 400.0;
        assert!((k - exact).abs() < 1e-6 * exact, "{k} vs {exact}");
        // A rigid punch of finite size stiffens the plate.
        assert!(plate_stiffness(1.0, Geometry::SEED_RIG) > 16.0 * PI / 22.35f64.powi(2));
    }

    #[test]
    fn spline_reproduces_a_cubic_inside_and_its_slope() {
        let x: Vec<f64> = (0..41).map(|i| i as f64 * 0.25).collect();
        let y: Vec<f64> = x.iter().map(|v| v * v * v).collect();
        let s = Spline::natural(x, y);
        let (f, df) = s.eval(5.1);
        assert!((f - 5.1f64.powi(3)).abs() < 1e-4 * 132.0, "{f}");
        assert!((df - 3.0 * 5.1 * 5.1).abs() < 1e-3 * 78.0, "{df}");
    }

    /// The exact recursive update against a fine explicit integration of
    /// `H' = Fe' − H/τ` for a ramp–hold input.
    #[test]
    fn qlv_recursion_matches_the_ode() {
        let time: Vec<f64> = (0..=100).map(|k| k as f64 * 0.2).collect();
        let fe: Vec<f64> = time.iter().map(|&t| t.min(6.0) * 0.5).collect();
        let (g, tau) = (0.3, 2.5);
        let f = qlv_recursive(&time, fe.iter().copied(), g, tau);
        // Fine RK-free integration: exact exponential decay plus constant slope.
        let (mut h, mut t) = (0.0, 0.0);
        let dt = 1e-4;
        let mut k = 1;
        while k < time.len() {
            let slope = if t < 6.0 { 0.5 } else { 0.0 };
            h += dt * (slope - h / tau);
            t += dt;
            if (t - time[k]).abs() < dt / 2.0 {
                let expect = (1.0 - g) * fe[k] + g * h;
                assert!((f[k] - expect).abs() < 1e-4, "t = {t}: {} vs {expect}", f[k]);
                k += 1;
            }
        }
        // Relaxation on the hold: F tends to (1 − g) Fe.
        assert!((f[100] - 0.7 * 3.0).abs() < 0.3 * 3.0 * (-14.0f64 / 2.5).exp() + 1e-9);
    }
}
