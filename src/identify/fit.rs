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

use crate::identify::progress::Progress;
use crate::math::linear_fit;
use crate::mechanics::material::{LawKind, MembraneLaw};
use crate::mechanics::membrane::{Geometry, IndentationSolver, SolveError, SolverOptions};
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{DMatrix, DVector, Dyn, Owned};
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
}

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
}

impl IndentationModel {
    pub fn new(law: LawKind, geometry: Geometry, options: SolverOptions) -> Self {
        Self { law, geometry, options, cache: CurveCache::default() }
    }

    /// Membrane force per unit modulus, `F(d; shape) = 2π|Λ|/μ`.
    pub fn unit_curve(&self, shape: &[f64], x: &[f64]) -> Result<Vec<f64>, FitError> {
        self.cache.get_or_solve(shape, x, || {
            let mut p = vec![1.0];
            p.extend_from_slice(shape);
            let law = self.law.build(&p)?;
            let solver = IndentationSolver::new(&law, self.geometry, self.options)?;
            Ok(solver.solve_curve(x)?.iter().map(|s| s.force / law.modulus()).collect())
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

impl ForwardModel for IndentationModel {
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
}

impl FitResult {
    pub fn value(&self, name: &str) -> Option<f64> {
        self.names.iter().position(|n| n == name).map(|i| self.values[i])
    }
    pub fn error(&self, name: &str) -> Option<f64> {
        self.names.iter().position(|n| n == name).map(|i| self.stderr[i])
    }
}

struct Problem<'m, M: ForwardModel> {
    model: &'m M,
    x: &'m [f64],
    y: &'m [f64],
    theta: DVector<f64>,
    progress: Option<&'m dyn Progress>,
}

impl<M: ForwardModel> LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_, M> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        let mut t: Vec<f64> = x.iter().copied().collect();
        self.model.project(&mut t);
        self.theta = DVector::from_vec(t);
    }
    fn params(&self) -> DVector<f64> {
        self.theta.clone()
    }
    fn residuals(&self) -> Option<DVector<f64>> {
        if let Some(p) = self.progress {
            p.advance(1);
        }
        let pred = self.model.predict(self.theta.as_slice(), self.x).ok()?;
        Some(DVector::from_iterator(self.x.len(), pred.iter().zip(self.y).map(|(p, y)| p - y)))
    }
    fn jacobian(&self) -> Option<DMatrix<f64>> {
        self.model.jacobian(self.theta.as_slice(), self.x).ok()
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
    let starts = model.starts(x, y)?;
    let lm = LevenbergMarquardt::new().with_patience(60).with_tol(1e-12);
    let mut best: Option<(f64, DVector<f64>, usize)> = None;
    let mut last_reason = String::new();
    // The best grid start nearly always wins; the runner-up guards against a
    // start in the wrong valley of a multi-modal objective.
    for start in starts.iter().take(2) {
        let problem = Problem { model, x, y, theta: DVector::from_vec(start.clone()), progress };
        let (problem, report) = lm.minimize(problem);
        if !report.termination.was_successful()
            && !matches!(report.termination, levenberg_marquardt::TerminationReason::LostPatience)
        {
            last_reason = format!("{:?}", report.termination);
            continue;
        }
        let ssr = 2.0 * report.objective_function;
        if best.as_ref().is_none_or(|b| ssr < b.0) {
            best = Some((ssr, problem.theta.clone(), report.number_of_evaluations));
        }
    }
    let (ssr, theta, evaluations) = best.ok_or(FitError::NoConvergence(last_reason))?;
    let theta: Vec<f64> = theta.iter().copied().collect();
    let pred = model.predict(&theta, x)?;
    let residuals: Vec<f64> = pred.iter().zip(y).map(|(p, y)| p - y).collect();
    let jac = model.jacobian(&theta, x)?;
    let (stderr, correlation) = covariance(&jac, ssr, x.len());
    let t = student_t_975(x.len() - p);
    let ci95 = theta.iter().zip(&stderr).map(|(v, s)| (v - t * s, v + t * s)).collect();
    Ok(FitResult {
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

/// Standard errors and correlation matrix from `cov = s²(JᵀJ)⁻¹`. A singular
/// `JᵀJ` (unidentifiable parameters) gives infinite errors, not a panic.
fn covariance(j: &DMatrix<f64>, ssr: f64, n: usize) -> (Vec<f64>, Vec<Vec<f64>>) {
    let p = j.ncols();
    let s2 = ssr / (n - p) as f64;
    let jtj = j.transpose() * j;
    match jtj.clone().try_inverse() {
        Some(inv) => {
            let cov = inv * s2;
            let se: Vec<f64> = (0..p).map(|i| cov[(i, i)].max(0.0).sqrt()).collect();
            let corr = (0..p)
                .map(|a| (0..p).map(|b| cov[(a, b)] / (se[a] * se[b]).max(f64::MIN_POSITIVE)).collect())
                .collect();
            (se, corr)
        }
        None => (vec![f64::INFINITY; p], vec![vec![f64::NAN; p]; p]),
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

    #[test]
    fn student_t_matches_tables() {
        assert!((student_t_975(10) - 2.228).abs() < 1e-3);
        assert!((student_t_975(1000) - 1.962).abs() < 1e-3);
    }
}
