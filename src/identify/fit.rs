//! Offline fitting: membrane-law parameters and a force offset identified
//! from a force–displacement recording by nonlinear least squares over the
//! boundary value problem (Davies et al., seed 000, Section 4.2). This module
//! owns the forward-model abstraction ([`ForwardModel`]), the
//! probe-indentation forward model ([`IndentationModel`]), the data-subset
//! rule of the paper (Section 4.3), the fit itself (robust start +
//! Levenberg–Marquardt from the `levenberg-marquardt` crate) and the
//! uncertainty report (standard errors, 95 % intervals, correlations from the
//! Jacobian at the optimum); it solves through the mechanics and must not read
//! or write files, print, or draw.

use crate::identify::least_squares::Bounded;
use crate::math::linear_fit;
use crate::mechanics::material::{LawKind, MembraneLaw};
use crate::mechanics::membrane::{Geometry, IndentationSolver, SolveError, SolverOptions};
use crate::progress::Progress;
use levenberg_marquardt::LevenbergMarquardt;
use nalgebra::DMatrix;
use std::cell::RefCell;

/// Why a fit failed.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    #[error("forward model failed: {0}")]
    Solve(#[from] SolveError),
    #[error("invalid law parameters: {0}")]
    Material(#[from] crate::mechanics::material::MaterialError),
    #[error("{n} data points cannot determine {p} parameters: need more points than parameters")]
    TooFewPoints { n: usize, p: usize },
    #[error("no data point has displacement ≥ {min_depth} mm, so the paper's subset rule selects nothing")]
    EmptySubset { min_depth: f64 },
    #[error("least squares did not converge: {0}")]
    NoConvergence(String),
    #[error("the data have {distinct} distinct displacement value(s), which cannot determine {p} parameters: the displacement must take more distinct values than there are parameters")]
    TooFewDistinct { distinct: usize, p: usize },
    #[error(transparent)]
    Bounds(#[from] crate::bounds::BoundsError),
}

/// Most distinct abscissae at which a forward model is solved directly;
/// beyond it [`IndentationModel`] solves at [`MODEL_NODES`] nodes and
/// interpolates (a long recording costs what a short one does).
pub const MAX_DIRECT_DEPTHS: usize = 1000;
/// Nodes of the interpolated forward model (uniform in depth, local cubic
/// interpolation: relative error below 1e-6 of the force, checked by the
/// unit test `interpolated_model_matches_direct_solves`).
pub const MODEL_NODES: usize = 1000;
/// Iterations (residual evaluations) one Levenberg–Marquardt run may take
/// per parameter before it reports "did not converge".
pub const LM_PATIENCE: usize = 60;

/// A model whose parameters a recording can determine.
pub trait ForwardModel {
    /// Parameter names as they appear in reports, e.g. `["mu", "gamma", "offset_N"]`.
    fn param_names(&self) -> Vec<String>;
    /// Predicted force (N) at each displacement (mm).
    fn predict(&self, theta: &[f64], x: &[f64]) -> Result<Vec<f64>, FitError>;
    /// Jacobian `∂prediction/∂θ`, one row per point.
    fn jacobian(&self, theta: &[f64], x: &[f64]) -> Result<DMatrix<f64>, FitError>;
    /// Starting points, best first, found without a user guess.
    fn starts(&self, x: &[f64], y: &[f64]) -> Result<Vec<Vec<f64>>, FitError>;
    /// Projects θ onto the admissible set (e.g. γ ≥ 0).
    fn project(&self, theta: &mut [f64]);
    /// How the model is evaluated at `x` when not directly at every point
    /// (e.g. "solved at 1000 depths, interpolated to 10⁶ rows"), for the report.
    fn evaluation_note(&self, _x: &[f64]) -> Option<String> {
        None
    }
}

/// The distinct values of `x`, ascending (NaN-free input).
fn distinct_sorted(x: &[f64]) -> Vec<f64> {
    let mut d = x.to_vec();
    d.sort_by(f64::total_cmp);
    d.dedup();
    d
}

/// The last solved unit-modulus curve of a forward model, keyed by its shape
/// parameters and abscissae: residuals and Jacobian are requested at the same
/// θ, and solving the curve is the expensive part of both.
#[derive(Debug, Default)]
pub struct CurveCache(RefCell<Option<CachedCurve>>);

/// Shape parameters, abscissae and the curve solved for them.
type CachedCurve = (Vec<f64>, Vec<f64>, Vec<f64>);

impl CurveCache {
    /// The cached curve for `(shape, x)`, or `solve()` stored in its place.
    pub fn get_or_solve(
        &self,
        shape: &[f64],
        x: &[f64],
        solve: impl FnOnce() -> Result<Vec<f64>, FitError>,
    ) -> Result<Vec<f64>, FitError> {
        if let Some((s, xs, f)) = self.0.borrow().as_ref() {
            if s == shape && xs == x {
                return Ok(f.clone());
            }
        }
        let f = solve()?;
        *self.0.borrow_mut() = Some((shape.to_vec(), x.to_vec(), f.clone()));
        Ok(f)
    }
}

/// Probe indentation of a clamped membrane with a force offset:
/// θ = (law parameters…, ε).
///
/// The model is `f_k = 2πΛ(μ, shape, d_k) + ε` (Section 4.2). Every law of
/// [`crate::mechanics::material`] is linear in its modulus, so `2πΛ = μ F(d; shape)`:
/// the Jacobian columns of `μ` and `ε` are exact and free, and the robust start
/// needs no user guess — for each shape value on a grid, `μ` and `ε` follow
/// from a 2×2 linear least-squares problem, and the best grid point starts
/// the nonlinear fit. Other geometries or extra physics implement
/// [`ForwardModel`] and reuse [`fit_model`].
pub struct IndentationModel {
    pub law: LawKind,
    pub geometry: Geometry,
    pub options: SolverOptions,
    cache: CurveCache,
    /// The last abscissae and their distinct values (sorting 10⁶ depths at
    /// every evaluation would cost more than the interpolated model).
    distinct: RefCell<Option<DistinctDepths>>,
}

/// Abscissae as given, and their distinct values in increasing order.
type DistinctDepths = (Vec<f64>, std::rc::Rc<Vec<f64>>);

impl IndentationModel {
    pub fn new(law: LawKind, geometry: Geometry, options: SolverOptions) -> Self {
        Self { law, geometry, options, cache: CurveCache::default(), distinct: RefCell::new(None) }
    }

    /// The distinct values of `x`, ascending, remembered for the last `x`.
    fn distinct_of(&self, x: &[f64]) -> std::rc::Rc<Vec<f64>> {
        if let Some((xs, d)) = self.distinct.borrow().as_ref() {
            if xs == x {
                return d.clone();
            }
        }
        let d = std::rc::Rc::new(distinct_sorted(x));
        *self.distinct.borrow_mut() = Some((x.to_vec(), d.clone()));
        d
    }

    /// Membrane force per unit modulus, `F(d; shape) = 2π|Λ|/μ`: solved once
    /// per distinct depth, or with more than [`MAX_DIRECT_DEPTHS`] distinct
    /// depths, at [`MODEL_NODES`] uniform nodes and interpolated (local cubic).
    pub fn unit_curve(&self, shape: &[f64], x: &[f64]) -> Result<Vec<f64>, FitError> {
        self.cache.get_or_solve(shape, x, || {
            let mut p = vec![1.0];
            p.extend_from_slice(shape);
            let law = self.law.build(&p)?;
            let solver = IndentationSolver::new(&law, self.geometry, self.options)?;
            let distinct = self.distinct_of(x);
            if distinct.len() <= MAX_DIRECT_DEPTHS {
                let f: Vec<f64> = solver.solve_curve(&distinct)?.iter().map(|s| s.force / law.modulus()).collect();
                return Ok(x
                    .iter()
                    .map(|v| f[distinct.binary_search_by(|d| d.total_cmp(v)).expect("every x is in distinct")])
                    .collect());
            }
            let (lo, hi) = (distinct[0].max(0.0), distinct[distinct.len() - 1]);
            let nodes: Vec<f64> =
                (0..MODEL_NODES).map(|i| lo + (hi - lo) * i as f64 / (MODEL_NODES - 1) as f64).collect();
            let f: Vec<f64> = solver.solve_curve(&nodes)?.iter().map(|s| s.force / law.modulus()).collect();
            Ok(x.iter().map(|&v| if v <= 0.0 { 0.0 } else { cubic_at(&nodes, &f, v) }).collect())
        })
    }

    fn n_law(&self) -> usize {
        self.law.param_names().len()
    }

    fn shape_grid(&self) -> Vec<Vec<f64>> {
        match self.law {
            LawKind::FungDemiray => [0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.5, 8.0, 10.0]
                .iter()
                .map(|&g| vec![g])
                .collect(),
            LawKind::MooneyRivlin => {
                [0.0, 0.05, 0.1, 0.2, 0.35, 0.5, 0.75, 1.0, 1.5, 2.0].iter().map(|&b| vec![b]).collect()
            }
            LawKind::NeoHookean => vec![vec![]],
        }
    }
}

/// Local cubic (four-point Lagrange) interpolation of `f` on the uniform
/// ascending `nodes` at `v` (clamped to the nodes' span).
fn cubic_at(nodes: &[f64], f: &[f64], v: f64) -> f64 {
    let n = nodes.len();
    let h = (nodes[n - 1] - nodes[0]) / (n - 1) as f64;
    let t = ((v - nodes[0]) / h).clamp(0.0, (n - 1) as f64);
    let i0 = (t.floor() as usize).saturating_sub(1).min(n - 4);
    let mut sum = 0.0;
    for j in 0..4 {
        let mut w = 1.0;
        for k in 0..4 {
            if k != j {
                w *= (t - (i0 + k) as f64) / (j as f64 - k as f64);
            }
        }
        sum += w * f[i0 + j];
    }
    sum
}

impl ForwardModel for IndentationModel {
    fn evaluation_note(&self, x: &[f64]) -> Option<String> {
        let distinct = self.distinct_of(x).len();
        (distinct > MAX_DIRECT_DEPTHS).then(|| {
            format!(
                "the model was solved at {MODEL_NODES} uniform depths and interpolated (local cubic, relative error < 1e-6) to the {} rows ({distinct} distinct depths); residuals and statistics are over every row",
                x.len()
            )
        })
    }

    fn param_names(&self) -> Vec<String> {
        let mut v: Vec<String> = self.law.param_names().iter().map(|s| s.to_string()).collect();
        v.push("offset_N".into());
        v
    }

    fn predict(&self, theta: &[f64], x: &[f64]) -> Result<Vec<f64>, FitError> {
        let n = self.n_law();
        let f = self.unit_curve(&theta[1..n], x)?;
        Ok(f.iter().map(|fi| theta[0] * fi + theta[n]).collect())
    }

    /// Exact columns for `μ` (the unit curve) and `ε` (ones); shape columns by
    /// central differences of the unit curve, with a step well above the
    /// solver's noise floor (rtol) and well below the curvature scale.
    fn jacobian(&self, theta: &[f64], x: &[f64]) -> Result<DMatrix<f64>, FitError> {
        let n = self.n_law();
        let shape = &theta[1..n];
        let base = self.unit_curve(shape, x)?;
        let mut j = DMatrix::zeros(x.len(), n + 1);
        for (i, &b) in base.iter().enumerate() {
            j[(i, 0)] = b;
            j[(i, n)] = 1.0;
        }
        for k in 0..shape.len() {
            let h = 1e-4 * shape[k].abs().max(0.05);
            let (mut sp, mut sm) = (shape.to_vec(), shape.to_vec());
            sp[k] += h;
            sm[k] -= h;
            let (lo, step) = if sm[k] < 0.0 { (shape.to_vec(), h) } else { (sm, 2.0 * h) };
            let fp = self.unit_curve(&sp, x)?;
            let fm = self.unit_curve(&lo, x)?;
            for i in 0..x.len() {
                j[(i, k + 1)] = theta[0] * (fp[i] - fm[i]) / step;
            }
        }
        // Leave the cache on the base point, where the next residual is asked.
        self.unit_curve(shape, x)?;
        Ok(j)
    }

    fn starts(&self, x: &[f64], y: &[f64]) -> Result<Vec<Vec<f64>>, FitError> {
        // A depth beyond the rig is the data's fault, not the grid's: say so.
        if let Some(&d) = self.distinct_of(x).last() {
            self.geometry.check_depth(d)?;
        }
        let mut scored = vec![];
        for shape in self.shape_grid() {
            let f = match self.unit_curve(&shape, x) {
                Ok(f) => f,
                Err(_) => continue, // a grid value outside the law's range for these depths
            };
            let Some((mu, eps, ssr)) = linear_fit(&f, y) else { continue };
            if mu > 0.0 {
                let mut t = vec![mu];
                t.extend(shape);
                t.push(eps);
                scored.push((ssr, t));
            }
        }
        if scored.is_empty() {
            return Err(FitError::NoConvergence(
                "no starting point: the data do not rise with displacement as any admissible parameter set predicts"
                    .into(),
            ));
        }
        scored.sort_by(|a, b| a.0.total_cmp(&b.0));
        Ok(scored.into_iter().map(|(_, t)| t).collect())
    }

    /// Keeps the modulus positive and shape parameters within four times
    /// their grid range, so a wild trial step cannot leave the law's domain.
    fn project(&self, theta: &mut [f64]) {
        theta[0] = theta[0].max(1e-12);
        for (k, (lo, hi)) in self.law.shape_ranges().iter().enumerate() {
            theta[1 + k] = theta[1 + k].clamp(*lo, 4.0 * hi);
        }
    }
}

/// The paper's M-point subset (Section 4.3): split `[d_min, d_max]` into
/// `M − 1` equal intervals and take, for each node `d_min + (k−1)(d_max −
/// d_min)/(M−1)`, the data point closest to it. Returns sorted, distinct indices.
pub fn paper_subset(displacement: &[f64], m: usize, min_depth: f64) -> Result<Vec<usize>, FitError> {
    crate::bounds::count_in_range("subset size M", m, (1, crate::bounds::MAX_CURVE_POINTS))?;
    crate::bounds::finite("subset minimum depth (mm)", min_depth)?;
    let eligible: Vec<usize> = (0..displacement.len()).filter(|&i| displacement[i] >= min_depth).collect();
    if eligible.is_empty() {
        return Err(FitError::EmptySubset { min_depth });
    }
    let d_max = eligible.iter().map(|&i| displacement[i]).fold(f64::MIN, f64::max);
    let m = m.max(1);
    let mut picked: Vec<usize> = (0..m)
        .map(|k| {
            let target = if m == 1 { d_max } else { min_depth + k as f64 * (d_max - min_depth) / (m - 1) as f64 };
            *eligible
                .iter()
                .min_by(|&&a, &&b| (displacement[a] - target).abs().total_cmp(&(displacement[b] - target).abs()))
                .expect("eligible is not empty")
        })
        .collect();
    picked.sort_unstable();
    picked.dedup();
    Ok(picked)
}

/// Outcome of a fit, with its uncertainty.
#[derive(Debug, Clone)]
pub struct FitResult {
    pub names: Vec<String>,
    pub values: Vec<f64>,
    /// Standard errors from `s²(JᵀJ)⁻¹`, `s² = SSR/(n − p)`.
    pub stderr: Vec<f64>,
    /// 95 % confidence intervals (Student t with `n − p` degrees of freedom).
    pub ci95: Vec<(f64, f64)>,
    pub correlation: Vec<Vec<f64>>,
    /// Residuals (model − data) at the points used, in their order.
    pub residuals: Vec<f64>,
    pub rms: f64,
    pub n_points: usize,
    pub evaluations: usize,
    /// Parameters the data cannot determine (their standard error, interval
    /// and correlations are NaN, reported as null, never 0).
    pub undetermined: Vec<String>,
    /// What the report should say about how the fit was done (undetermined
    /// parameters, an interpolated model).
    pub notes: Vec<String>,
}

impl FitResult {
    pub fn value(&self, name: &str) -> Option<f64> {
        self.names.iter().position(|n| n == name).map(|i| self.values[i])
    }
    pub fn error(&self, name: &str) -> Option<f64> {
        self.names.iter().position(|n| n == name).map(|i| self.stderr[i])
    }
}

/// Fits any [`ForwardModel`] to `(x, y)` from its own robust starts.
pub fn fit_model<M: ForwardModel>(
    model: &M,
    x: &[f64],
    y: &[f64],
    progress: Option<&dyn Progress>,
) -> Result<FitResult, FitError> {
    let p = model.param_names().len();
    if x.len() <= p {
        return Err(FitError::TooFewPoints { n: x.len(), p });
    }
    if x.len() != y.len() {
        return Err(FitError::NoConvergence(format!("{} abscissae but {} forces", x.len(), y.len())));
    }
    if let Some(i) = (0..x.len()).find(|&i| !(x[i].is_finite() && y[i].is_finite())) {
        crate::bounds::finite(&format!("abscissa of point {i}"), x[i])?;
        crate::bounds::finite(&format!("force of point {i} (N)"), y[i])?;
    }
    let distinct = distinct_sorted(x).len();
    if distinct <= p {
        return Err(FitError::TooFewDistinct { distinct, p });
    }
    let scale = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    crate::bounds::in_range("largest |force| of the data (N)", scale, crate::bounds::FORCE_SCALE_RANGE_N)?;
    let starts = model.starts(x, y)?;
    let lm = LevenbergMarquardt::new().with_patience(LM_PATIENCE).with_tol(1e-12);
    let mut best: Option<(f64, Vec<f64>, usize)> = None;
    let mut last_reason = String::new();
    // The best grid start nearly always wins; the runner-up guards against a
    // start in the wrong valley of a multi-modal objective.
    let project = |t: &mut [f64]| model.project(t);
    let residuals = |t: &[f64]| {
        if let Some(p) = progress {
            p.advance(1);
        }
        Ok(model.predict(t, x)?.iter().zip(y).map(|(p, y)| p - y).collect())
    };
    let jacobian = |t: &[f64]| model.jacobian(t, x);
    for start in starts.iter().take(2) {
        let (problem, report) = lm.minimize(Bounded::new(start, &project, &residuals, &jacobian));
        if !report.termination.was_successful()
            && !matches!(report.termination, levenberg_marquardt::TerminationReason::LostPatience)
        {
            last_reason = termination_words(&report.termination, problem.failure().as_deref());
            continue;
        }
        let ssr = 2.0 * report.objective_function;
        if best.as_ref().is_none_or(|b| ssr < b.0) {
            best = Some((ssr, problem.theta().to_vec(), report.number_of_evaluations));
        }
    }
    let (ssr, theta, evaluations) = best.ok_or(FitError::NoConvergence(last_reason))?;
    let pred = model.predict(&theta, x)?;
    let residuals: Vec<f64> = pred.iter().zip(y).map(|(p, y)| p - y).collect();
    let jac = model.jacobian(&theta, x)?;
    let Covariance { stderr, correlation, undetermined } = covariance(&jac, ssr, x.len());
    let t = student_t_975(x.len() - p);
    let ci95 = theta.iter().zip(&stderr).map(|(v, s)| (v - t * s, v + t * s)).collect();
    let names = model.param_names();
    let undetermined: Vec<String> = undetermined.iter().map(|&k| names[k].clone()).collect();
    let mut notes = vec![];
    if !undetermined.is_empty() {
        notes.push(format!(
            "the data do not determine {}: no standard error, interval or correlation is given for it (the Jacobian is rank-deficient there)",
            undetermined.join(", ")
        ));
    }
    notes.extend(model.evaluation_note(x));
    Ok(FitResult {
        undetermined,
        notes,
        names: model.param_names(),
        values: theta,
        stderr,
        ci95,
        correlation,
        rms: (ssr / x.len() as f64).sqrt(),
        residuals,
        n_points: x.len(),
        evaluations,
    })
}

/// Standard errors, correlations and the undetermined parameters of a fit.
struct Covariance {
    stderr: Vec<f64>,
    correlation: Vec<Vec<f64>>,
    undetermined: Vec<usize>,
}

/// Relative singular value of the column-scaled Jacobian below which a
/// direction of parameter space counts as undetermined by the data.
const RANK_TOLERANCE: f64 = 1e-9;

/// Standard errors and correlation matrix from `cov = s²(JᵀJ)⁺`, by the SVD
/// of the column-scaled Jacobian `J D⁻¹` (so units do not matter). A
/// parameter with a share above 1e-6 in a direction whose singular value is
/// below [`RANK_TOLERANCE`] of the largest (or in a zero column) is
/// undetermined: NaN error and correlations, listed, never 0.
fn covariance(j: &DMatrix<f64>, ssr: f64, n: usize) -> Covariance {
    let p = j.ncols();
    let s2 = ssr / (n - p) as f64;
    let norms: Vec<f64> = (0..p).map(|c| j.column(c).norm()).collect();
    let mut scaled = j.clone();
    for (c, &nc) in norms.iter().enumerate() {
        if nc > 0.0 && nc.is_finite() {
            scaled.column_mut(c).scale_mut(1.0 / nc);
        }
    }
    let svd = scaled.svd(false, true);
    let (sv, vt) = (svd.singular_values, svd.v_t.expect("v_t requested"));
    let smax = sv.iter().fold(0.0f64, |m, v| m.max(*v));
    let mut undetermined: Vec<usize> = (0..p).filter(|&c| !(norms[c] > 0.0 && norms[c].is_finite())).collect();
    let mut pinv = DMatrix::<f64>::zeros(p, p);
    for (i, &si) in sv.iter().enumerate() {
        let v = vt.row(i).transpose();
        if si.is_finite() && si > RANK_TOLERANCE * smax {
            pinv += &v * v.transpose() / (si * si);
        } else {
            undetermined.extend((0..p).filter(|&c| v[c] * v[c] > 1e-6));
        }
    }
    undetermined.sort_unstable();
    undetermined.dedup();
    let bad = |c: usize| undetermined.contains(&c);
    let se: Vec<f64> =
        (0..p).map(|c| if bad(c) { f64::NAN } else { (s2 * pinv[(c, c)]).max(0.0).sqrt() / norms[c] }).collect();
    let correlation = (0..p)
        .map(|a| {
            (0..p)
                .map(|b| {
                    let d = (pinv[(a, a)] * pinv[(b, b)]).sqrt();
                    if bad(a) || bad(b) || d.is_nan() || d <= 0.0 {
                        f64::NAN
                    } else {
                        (pinv[(a, b)] / d).clamp(-1.0, 1.0)
                    }
                })
                .collect()
        })
        .collect();
    Covariance { stderr: se, correlation, undetermined }
}

/// Why Levenberg–Marquardt stopped, in words (not the crate's debug names).
fn termination_words(t: &levenberg_marquardt::TerminationReason, failure: Option<&str>) -> String {
    use levenberg_marquardt::TerminationReason as T;
    match t {
        T::User(what) => format!(
            "the forward model failed to evaluate the {what} at a trial step: {}",
            failure.unwrap_or("no reason given")
        ),
        T::NoImprovementPossible(what) => format!("no further improvement possible ({what} tolerance too small)"),
        T::Numerical(what) => format!("a non-finite number appeared in the {what}"),
        T::NoParameters | T::NoResiduals => "the problem has no parameters or no residuals".into(),
        T::WrongDimensions(what) => format!("the {what} has the wrong dimensions"),
        T::LostPatience => format!("did not converge in {LM_PATIENCE} evaluations per parameter"),
        other => format!("{other:?}"),
    }
}

fn student_t_975(dof: usize) -> f64 {
    use statrs::distribution::{ContinuousCDF, StudentsT};
    StudentsT::new(0.0, 1.0, dof.max(1) as f64).map(|d| d.inverse_cdf(0.975)).unwrap_or(1.959964)
}

/// Which points of a recording a fit uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Subset {
    /// Every point.
    All,
    /// The paper's rule: `m` points with displacement ≥ `min_depth`.
    Paper { m: usize, min_depth: f64 },
}

/// Indices of the points a subset rule selects.
pub fn select(displacement: &[f64], subset: Subset) -> Result<Vec<usize>, FitError> {
    match subset {
        Subset::All => Ok((0..displacement.len()).collect()),
        Subset::Paper { m, min_depth } => paper_subset(displacement, m, min_depth),
    }
}

/// Fits a membrane law and force offset to an indentation recording's points.
pub fn fit_indentation(
    law: LawKind,
    geometry: Geometry,
    displacement: &[f64],
    force: &[f64],
    subset: Subset,
    options: SolverOptions,
    progress: Option<&dyn Progress>,
) -> Result<(FitResult, Vec<usize>), FitError> {
    let used = select(displacement, subset)?;
    let x: Vec<f64> = used.iter().map(|&i| displacement[i]).collect();
    let y: Vec<f64> = used.iter().map(|&i| force[i]).collect();
    let model = IndentationModel::new(law, geometry, options);
    Ok((fit_model(&model, &x, &y, progress)?, used))
}

/// Noise-free indentation curve `2πΛ + ε` for given law parameters (a
/// convenience for synthetic data and plots).
pub fn indentation_curve(
    law: LawKind,
    params: &[f64],
    offset: f64,
    geometry: Geometry,
    depths: &[f64],
    options: SolverOptions,
) -> Result<Vec<f64>, FitError> {
    let l = law.build(params)?;
    let solver = IndentationSolver::new(&l, geometry, options)?;
    Ok(solver.solve_curve(depths)?.iter().map(|s| s.force + offset).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_subset_picks_closest_points() {
        let d: Vec<f64> = (0..=160).map(|i| i as f64 * 0.1).collect();
        let idx = paper_subset(&d, 5, 6.0).unwrap();
        let picked: Vec<f64> = idx.iter().map(|&i| d[i]).collect();
        let expect = [6.0, 8.5, 11.0, 13.5, 16.0];
        for (p, e) in picked.iter().zip(expect) {
            assert!((p - e).abs() < 1e-9, "{picked:?}");
        }
        assert!(paper_subset(&d, 5, 20.0).is_err());
        // More nodes than points: distinct indices only.
        assert_eq!(paper_subset(&[6.0, 7.0, 8.0], 40, 6.0).unwrap(), vec![0, 1, 2]);
    }

    /// `y = (a + b) x + c x²` with `fail_above`: a, b are not separately
    /// determined; the model fails for `c > fail_above`.
    struct Toy {
        fail_above: f64,
    }

    impl ForwardModel for Toy {
        fn param_names(&self) -> Vec<String> {
            vec!["a".into(), "b".into(), "c".into()]
        }
        fn predict(&self, t: &[f64], x: &[f64]) -> Result<Vec<f64>, FitError> {
            if t[2] > self.fail_above {
                return Err(FitError::NoConvergence(format!("toy model refuses c = {}", t[2])));
            }
            Ok(x.iter().map(|v| (t[0] + t[1]) * v + t[2] * v * v).collect())
        }
        fn jacobian(&self, t: &[f64], x: &[f64]) -> Result<DMatrix<f64>, FitError> {
            self.predict(t, x)?;
            Ok(DMatrix::from_fn(x.len(), 3, |i, k| [x[i], x[i], x[i] * x[i]][k]))
        }
        fn starts(&self, _: &[f64], _: &[f64]) -> Result<Vec<Vec<f64>>, FitError> {
            Ok(vec![vec![0.5, 0.5, 0.5]])
        }
        fn project(&self, _: &mut [f64]) {}
    }

    fn toy_data() -> (Vec<f64>, Vec<f64>) {
        let x: Vec<f64> = (1..=20).map(|i| i as f64 * 0.1).collect();
        let y = x.iter().enumerate().map(|(i, v)| 2.0 * v + 0.3 * v * v + 1e-3 * ((i * 7 % 5) as f64 - 2.0)).collect();
        (x, y)
    }

    #[test]
    fn an_undetermined_parameter_has_no_error_never_zero() {
        let (x, y) = toy_data();
        let r = fit_model(&Toy { fail_above: f64::INFINITY }, &x, &y, None).unwrap();
        assert_eq!(r.undetermined, vec!["a".to_string(), "b".to_string()], "{r:?}");
        assert!(r.stderr[0].is_nan() && r.stderr[1].is_nan(), "{:?}", r.stderr);
        assert!(r.stderr[2].is_finite() && r.stderr[2] > 0.0);
        assert!(r.correlation[0][2].is_nan() && (r.correlation[2][2] - 1.0).abs() < 1e-12);
        assert!(r.notes.iter().any(|n| n.contains("do not determine a, b")), "{:?}", r.notes);
    }

    #[test]
    fn a_failing_model_is_reported_in_words() {
        let (x, y) = toy_data();
        let e = fit_model(&Toy { fail_above: 0.0 }, &x, &y, None).unwrap_err().to_string();
        assert!(e.contains("toy model refuses c = 0.5") && !e.contains("User("), "{e}");
    }

    #[test]
    fn depth_that_never_changes_and_absurd_forces_are_refused() {
        let model = IndentationModel::new(LawKind::FungDemiray, Geometry::SEED_RIG, SolverOptions::default());
        let e = fit_model(&model, &[5.0; 5], &[0.1, 0.11, 0.1, 0.09, 0.1], None).unwrap_err();
        assert!(matches!(e, FitError::TooFewDistinct { distinct: 1, p: 3 }), "{e}");
        let d: Vec<f64> = (1..=10).map(|i| i as f64).collect();
        let f =
            indentation_curve(LawKind::FungDemiray, &[0.2, 2.0], 0.0, Geometry::SEED_RIG, &d, SolverOptions::default())
                .unwrap();
        for k in [1e300, 1e-300] {
            let y: Vec<f64> = f.iter().map(|v| v * k).collect();
            let e = fit_model(&model, &d, &y, None).unwrap_err().to_string();
            assert!(e.contains("largest |force|") && e.contains("allowed range"), "{e}");
        }
    }

    #[test]
    fn interpolated_model_matches_direct_solves() {
        let model = IndentationModel::new(LawKind::FungDemiray, Geometry::SEED_RIG, SolverOptions::default());
        // More distinct depths than MAX_DIRECT_DEPTHS: interpolated.
        let many: Vec<f64> = (0..=3 * MAX_DIRECT_DEPTHS).map(|i| 0.5 + 19.5 * (i as f64 * 0.618).fract()).collect();
        assert!(model.evaluation_note(&many).is_some());
        let interp = model.unit_curve(&[2.5], &many).unwrap();
        let probe: Vec<f64> = many.iter().step_by(97).copied().collect();
        assert!(model.evaluation_note(&probe).is_none());
        let direct = model.unit_curve(&[2.5], &probe).unwrap();
        for (k, (d, f)) in probe.iter().zip(&direct).enumerate() {
            let i = interp[k * 97];
            assert!((i - f).abs() <= 1e-6 * f.abs() + 1e-12, "d = {d}: interpolated {i}, direct {f}");
        }
    }

    #[test]
    fn student_t_matches_tables() {
        assert!((student_t_975(10) - 2.228).abs() < 1e-3);
        assert!((student_t_975(1000) - 1.962).abs() < 1e-3);
    }
}
