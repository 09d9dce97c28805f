//! Each combination fitted to its optimum within its bounds: starting points
//! from the grids of the entries and from the fits of other combinations
//! (their values by parameter name), a Levenberg–Marquardt run (the
//! `levenberg-marquardt` crate) from each of the best few, the best kept;
//! then the standard errors from the Jacobian at the optimum, with any
//! direction the data do not determine reported as undetermined (no number),
//! and every parameter that sits on a bound named. This module owns the fit
//! of one [`Model`] ([`fit`], [`Fitted`]); it must not choose between models.

use super::compose::Model;
use crate::identify::least_squares::Bounded;
use crate::math::linear_fit;
use levenberg_marquardt::LevenbergMarquardt;
use nalgebra::{DMatrix, SymmetricEigen};

/// A fitted combination.
#[derive(Debug, Clone)]
pub struct Fitted {
    pub names: Vec<String>,
    pub values: Vec<f64>,
    /// Standard errors, `None` where the data do not determine the parameter.
    pub stderr: Vec<Option<f64>>,
    pub rss: f64,
    pub rms: f64,
    /// Parameters on a bound, and whether that bound is physical.
    pub on_bound: Vec<(String, bool)>,
    pub prediction: Vec<f64>,
    pub evaluations: usize,
}

impl Fitted {
    pub fn value(&self, name: &str) -> Option<f64> {
        self.names.iter().position(|n| n == name).map(|i| self.values[i])
    }
    pub fn error(&self, name: &str) -> Option<f64> {
        self.names.iter().position(|n| n == name).and_then(|i| self.stderr[i])
    }
    /// Named values, for seeding other fits.
    pub fn named(&self) -> Vec<(String, f64)> {
        self.names.iter().cloned().zip(self.values.iter().copied()).collect()
    }
    /// Whether every parameter in `names` has a finite standard error and
    /// sits inside its bounds.
    pub fn identified(&self, names: &[String]) -> bool {
        names.iter().all(|n| self.error(n).is_some_and(f64::is_finite) && !self.on_bound.iter().any(|(b, _)| b == n))
    }
}

/// Forward differences (backward at an upper bound). `μ`, `ε` and the
/// drift enter linearly, so their columns are exact; the other steps sit well
/// above the elastic core's solver tolerance (1e-9), and the O(h) truncation
/// error only slows Levenberg–Marquardt, never biases the optimum (the
/// residuals are exact).
pub fn jacobian(model: &Model, theta: &[f64]) -> Result<DMatrix<f64>, crate::identify::fit::FitError> {
    jacobian_from(model, theta, &model.predict_all(theta)?)
}

/// [`jacobian`] from the prediction `base` at `theta`, already computed by
/// the caller (Levenberg–Marquardt asks for the residuals at a point, then
/// for the Jacobian there: one model evaluation of every `p + 1` saved).
pub fn jacobian_from(
    model: &Model,
    theta: &[f64],
    base: &[f64],
) -> Result<DMatrix<f64>, crate::identify::fit::FitError> {
    let n = base.len();
    let mut j = DMatrix::zeros(n, theta.len());
    for k in 0..theta.len() {
        let mut h = model.step(k, theta);
        if theta[k] + h > model.params[k].hi {
            h = -h;
        }
        let mut tp = theta.to_vec();
        tp[k] += h;
        let fp = model.predict_all(&tp)?;
        for i in 0..n {
            j[(i, k)] = (fp[i] - base[i]) / h;
        }
    }
    Ok(j)
}

/// Most grid combinations scored per seed.
const MAX_COMBOS: usize = 60;

/// Starting points, best first: for each seed (named values from another
/// fit), every parameter it names is taken from it and the others run over
/// their grids; each candidate's `μ` and `ε` are re-solved by linear least
/// squares on its predicted curve (all laws are linear in the modulus), and
/// candidates are ranked by their residual.
pub fn starts(model: &Model, seeds: &[Vec<(String, f64)>], keep: usize) -> Vec<Vec<f64>> {
    let y = &model.samples.force;
    let mut scored: Vec<(f64, Vec<f64>)> = vec![];
    for seed in seeds {
        let from_seed: Vec<Option<f64>> =
            model.params.iter().map(|p| seed.iter().find(|(n, _)| *n == p.name).map(|(_, v)| *v)).collect();
        let mut combos: Vec<Vec<f64>> = vec![vec![]];
        for (p, given) in model.params.iter().zip(&from_seed) {
            let options: Vec<f64> = match given {
                Some(v) => vec![*v],
                None if p.starts.is_empty() => vec![0.5 * (p.lo + p.hi)],
                None => p.starts.clone(),
            };
            combos = combos.iter().flat_map(|c| options.iter().map(move |&v| [c.as_slice(), &[v]].concat())).collect();
            combos.truncate(MAX_COMBOS);
        }
        for mut t in combos {
            model.project(&mut t);
            let Ok(p) = model.predict_all(&t) else { continue };
            let ssr: f64 = p.iter().zip(y).map(|(p, y)| (p - y).powi(2)).sum();
            scored.push((ssr, t.clone()));
            let eps = t[2];
            let curve: Vec<f64> = p.iter().map(|v| v - eps).collect();
            if let Some((a, e, ssr)) = linear_fit(&curve, y) {
                if a > 0.0 && a.is_finite() {
                    t[0] *= a;
                    t[2] = e;
                    if let Some(i) = model.index("D_N_mm") {
                        t[i] *= a;
                    }
                    model.project(&mut t);
                    scored.push((ssr, t));
                }
            }
        }
    }
    scored.retain(|s| s.0.is_finite());
    scored.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<Vec<f64>> = vec![];
    for (_, t) in scored {
        let close = |a: &Vec<f64>| a.iter().zip(&t).all(|(x, y)| (x - y).abs() <= 1e-6 * (x.abs() + y.abs() + 1e-9));
        if !out.iter().any(close) {
            out.push(t);
        }
        if out.len() >= keep {
            break;
        }
    }
    out
}

/// Fits `model` to the samples' forces with noise `sigma` from each start;
/// the best optimum wins.
pub fn fit(model: &Model, starts: &[Vec<f64>], sigma: f64) -> Result<Fitted, String> {
    let y = &model.samples.force;
    let n = y.len();
    let p = model.params.len();
    if n <= p {
        return Err(format!("{n} samples cannot determine {p} parameters"));
    }
    if starts.is_empty() {
        return Err("no admissible starting point".into());
    }
    let lm = LevenbergMarquardt::new().with_patience(40).with_tol(1e-10);
    let mut best: Option<(f64, Vec<f64>, usize)> = None;
    let mut evaluations = 0;
    let mut last = String::new();
    let project = |t: &mut [f64]| model.project(t);
    // The last prediction, for the Jacobian at the same point.
    let latest: std::cell::RefCell<Option<(Vec<f64>, Vec<f64>)>> = Default::default();
    let residuals = |t: &[f64]| {
        let pred = model.predict_all(t)?;
        let r = pred.iter().zip(y).map(|(p, y)| (p - y) / sigma).collect();
        *latest.borrow_mut() = Some((t.to_vec(), pred));
        Ok(r)
    };
    let scaled_jacobian = |t: &[f64]| {
        let cached = latest.borrow();
        let j = match cached.as_ref() {
            Some((at, pred)) if at.as_slice() == t => jacobian_from(model, t, pred)?,
            _ => jacobian(model, t)?,
        };
        Ok(j / sigma)
    };
    for s in starts {
        let (problem, report) = lm.minimize(Bounded::new(s, &project, &residuals, &scaled_jacobian));
        evaluations += report.number_of_evaluations;
        if !report.objective_function.is_finite() {
            last = format!("{:?}", report.termination);
            continue;
        }
        let chi2 = 2.0 * report.objective_function;
        if best.as_ref().is_none_or(|b| chi2 < b.0) {
            best = Some((chi2, problem.theta().to_vec(), 0));
        }
    }
    let (_, theta, _) = best.ok_or_else(|| format!("Levenberg–Marquardt failed from every start ({last})"))?;
    let prediction = model.predict_all(&theta).map_err(|e| e.to_string())?;
    let rss: f64 = prediction.iter().zip(y).map(|(p, y)| (p - y).powi(2)).sum();
    let j = jacobian_from(model, &theta, &prediction).map_err(|e| e.to_string())? / sigma;
    let chi2_red = rss / ((n - p) as f64 * sigma * sigma);
    let stderr = standard_errors(&j, chi2_red.max(1.0));
    let on_bound = model
        .params
        .iter()
        .zip(&theta)
        .filter_map(|(q, &v)| {
            let tol = 1e-6 * (q.hi - q.lo);
            if v <= q.lo + tol {
                Some((q.name.clone(), q.lo_physical))
            } else if v >= q.hi - tol {
                Some((q.name.clone(), q.hi_physical))
            } else {
                None
            }
        })
        .collect();
    Ok(Fitted {
        names: model.names(),
        values: theta,
        stderr,
        rms: (rss / n as f64).sqrt(),
        rss,
        on_bound,
        prediction,
        evaluations,
    })
}

/// Standard errors from `cov = s (JᵀJ)⁻¹` (J already divided by σ, `s` the
/// reduced χ² floored at 1, so a model that misses the data is not
/// credited with noise-level precision). The columns are scaled to unit
/// norm and `JᵀJ` is decomposed into eigenpairs: directions with eigenvalue
/// below 1e-10 of the largest are not determined by the data, and every
/// parameter with weight on them gets `None` instead of a number.
pub fn standard_errors(j: &DMatrix<f64>, s: f64) -> Vec<Option<f64>> {
    let p = j.ncols();
    let norms: Vec<f64> = (0..p).map(|k| j.column(k).norm()).collect();
    let mut scaled = j.clone();
    for (k, &nk) in norms.iter().enumerate() {
        if nk > 0.0 && nk.is_finite() {
            scaled.column_mut(k).scale_mut(1.0 / nk);
        }
    }
    let a = scaled.transpose() * scaled;
    if a.iter().any(|v| !v.is_finite()) {
        return vec![None; p];
    }
    let eig = SymmetricEigen::new(a);
    let top = eig.eigenvalues.iter().copied().fold(0.0, f64::max);
    let tol = 1e-10 * top;
    (0..p)
        .map(|k| {
            if !(norms[k] > 0.0 && norms[k].is_finite()) {
                return None;
            }
            let mut var = 0.0;
            for (m, &lam) in eig.eigenvalues.iter().enumerate() {
                let v = eig.eigenvectors[(k, m)];
                if lam <= tol {
                    if v * v > 1e-6 {
                        return None;
                    }
                } else {
                    var += v * v / lam;
                }
            }
            let se = (s * var).sqrt() / norms[k];
            se.is_finite().then_some(se)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A line `y = a x + b` with a duplicated column: `a`, `b` determined,
    /// the two copies not; the determined errors equal the textbook ones.
    #[test]
    fn undetermined_directions_have_no_standard_error() {
        let x: Vec<f64> = (0..20).map(|i| i as f64).collect();
        let j = DMatrix::from_fn(20, 2, |i, k| if k == 0 { x[i] } else { 1.0 });
        let se = standard_errors(&j, 1.0);
        let n = 20.0;
        let sxx: f64 = x.iter().map(|v| (v - 9.5).powi(2)).sum();
        assert!((se[0].unwrap() - (1.0 / sxx).sqrt()).abs() < 1e-9);
        assert!((se[1].unwrap() - (1.0 / n + 9.5 * 9.5 / sxx).sqrt()).abs() < 1e-9);
        let j = DMatrix::from_fn(20, 3, |i, k| if k == 0 { x[i] } else { 1.0 });
        let se = standard_errors(&j, 1.0);
        assert!(se[0].is_some() && se[1].is_none() && se[2].is_none(), "{se:?}");
        // A column of zeros (a parameter the data never see).
        let j = DMatrix::from_fn(20, 2, |i, k| if k == 0 { x[i] } else { 0.0 });
        assert!(standard_errors(&j, 1.0)[1].is_none());
    }
}
