//! The one bridge between keyhole's fits and the `levenberg-marquardt`
//! crate: a [`Bounded`] least-squares problem whose parameters are projected
//! into their bounds on every update, whose residuals and Jacobian come from
//! the caller's model, and which keeps the message of the last evaluation
//! that failed (the crate itself reports only `User("residuals")`). The
//! indentation fit ([`super::fit`]) and the diagnosis's fits
//! ([`super::diagnose::optimum`]) both minimise through it; what they scale,
//! count or predict stays in their closures.

use crate::identify::fit::FitError;
use levenberg_marquardt::LeastSquaresProblem;
use nalgebra::{DMatrix, DVector, Dyn, Owned};
use std::cell::RefCell;

/// Projects a parameter vector into its bounds, in place.
pub type Project<'a> = &'a dyn Fn(&mut [f64]);
/// Residuals (model − data, in the caller's scaling) at a parameter vector.
pub type Residuals<'a> = &'a dyn Fn(&[f64]) -> Result<Vec<f64>, FitError>;
/// The residuals' Jacobian (rows: points, columns: parameters).
pub type Jacobian<'a> = &'a dyn Fn(&[f64]) -> Result<DMatrix<f64>, FitError>;

/// A least-squares problem over bounded parameters (see the module doc).
pub struct Bounded<'a> {
    project: Project<'a>,
    residuals: Residuals<'a>,
    jacobian: Jacobian<'a>,
    theta: DVector<f64>,
    failure: RefCell<Option<String>>,
}

impl<'a> Bounded<'a> {
    /// The problem started at `start`, which must lie within the bounds
    /// (every later update is projected into them).
    pub fn new(start: &[f64], project: Project<'a>, residuals: Residuals<'a>, jacobian: Jacobian<'a>) -> Self {
        let theta = DVector::from_column_slice(start);
        Bounded { project, residuals, jacobian, theta, failure: RefCell::new(None) }
    }

    /// The current parameters.
    pub fn theta(&self) -> &[f64] {
        self.theta.as_slice()
    }

    /// Why the model last failed to evaluate, if it did.
    pub fn failure(&self) -> Option<String> {
        self.failure.borrow().clone()
    }

    fn keep<T>(&self, r: Result<T, FitError>) -> Option<T> {
        r.map_err(|e| *self.failure.borrow_mut() = Some(e.to_string())).ok()
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Bounded<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        let mut t: Vec<f64> = x.iter().copied().collect();
        (self.project)(&mut t);
        self.theta = DVector::from_vec(t);
    }
    fn params(&self) -> DVector<f64> {
        self.theta.clone()
    }
    fn residuals(&self) -> Option<DVector<f64>> {
        self.keep((self.residuals)(self.theta.as_slice())).map(DVector::from_vec)
    }
    fn jacobian(&self) -> Option<DMatrix<f64>> {
        self.keep((self.jacobian)(self.theta.as_slice()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use levenberg_marquardt::LevenbergMarquardt;

    /// A line through three points: with its slope's bound inactive the
    /// minimiser finds the exact line; with the bound below the optimum
    /// every iterate stays inside it; and a model that fails says why.
    #[test]
    fn minimises_within_the_bounds_and_keeps_the_failure() {
        let (x, y) = ([0.0, 1.0, 2.0], [1.0, 3.0, 5.0]);
        let residuals = |t: &[f64]| Ok(x.iter().zip(&y).map(|(x, y)| t[0] * x + t[1] - y).collect());
        let jacobian = |_: &[f64]| Ok(DMatrix::from_fn(3, 2, |i, k| if k == 0 { x[i] } else { 1.0 }));
        let wide = |t: &mut [f64]| t[0] = t[0].clamp(0.0, 10.0);
        let (p, _) = LevenbergMarquardt::new().minimize(Bounded::new(&[0.5, 0.0], &wide, &residuals, &jacobian));
        assert!((p.theta()[0] - 2.0).abs() < 1e-8 && (p.theta()[1] - 1.0).abs() < 1e-8, "{:?}", p.theta());
        let seen = RefCell::new(vec![]);
        let project = |t: &mut [f64]| {
            t[0] = t[0].clamp(0.0, 1.0);
            seen.borrow_mut().push(t[0]);
        };
        let (p, report) =
            LevenbergMarquardt::new().minimize(Bounded::new(&[0.5, 0.0], &project, &residuals, &jacobian));
        assert!(!seen.borrow().is_empty() && seen.borrow().iter().all(|&s| (0.0..=1.0).contains(&s)));
        assert!(p.theta()[0] <= 1.0 && report.objective_function < 0.1 * 0.5 * (1.0 + 2.5 * 2.5 + 4.0 * 4.0));
        let project = |t: &mut [f64]| t[0] = t[0].clamp(0.0, 1.0);
        let failing = |_: &[f64]| Err(FitError::NoConvergence("the model broke".into()));
        let (p, report) = LevenbergMarquardt::new().minimize(Bounded::new(&[0.5, 0.0], &project, &failing, &jacobian));
        assert!(!report.termination.was_successful());
        assert!(p.failure().unwrap().contains("the model broke"));
    }
}
