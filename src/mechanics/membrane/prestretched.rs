//! A membrane law seen from a uniformly pre-stretched flat state, so that
//! the indentation solver can solve a clamped membrane under in-plane
//! pre-tension (seed 000, Section 4, with the pre-stretch inside the
//! boundary value problem). It owns only this change of reference
//! configuration; the laws themselves live in [`crate::mechanics::material`].

use crate::mechanics::material::{InvariantDerivatives, MaterialError, MembraneLaw};

/// A membrane law seen from a uniformly pre-stretched flat state: the clamped
/// membrane of the rig had stress-free radius `A/λ0` and was stretched
/// equibiaxially by `λ0` to the clamp radius `A` before the probe touched it
/// (in-plane pre-tension). Passing this law to [`super::IndentationSolver`] solves the
/// indentation boundary value problem with the pre-stretch inside it: the
/// solver's reference configuration is the pre-stretched flat disc, so the
/// clamp `r(A) = A` and the stuck probe `r(a) = a` keep `λ2 = λ0` relative to
/// the stress-free state, and every stretch the solver sees is multiplied by
/// `λ0` before the law is evaluated.
///
/// Energy per unit *pre-stretched* area is `w̃(λ1, λ2) = w(λ0λ1, λ0λ2)/λ0²`, so
/// in invariants `W̃(I1, I2) = W(λ0²I1, λ0⁴I2)/λ0²` and its derivatives follow by
/// the chain rule (`W̃1 = W1`, `W̃2 = λ0²W2`, `W̃11 = λ0²W11`, `W̃12 = λ0⁴W12`,
/// `W̃22 = λ0⁶W22`). The tensions `t̃α = ∂w̃/∂λα` are forces per unit
/// pre-stretched length, which is what the equilibrium equations (4.9)–(4.10)
/// of seed 000 need when lengths are measured in the pre-stretched state.
/// `λ0 = 1` is the plain law. At small depth the membrane carries the
/// pre-tension `T0 = t̃(1, 1)` and the force is linear,
/// `f ≈ 2π T0 d / ln(A/a)` (a membrane of uniform tension under a central
/// load), instead of the Föppl `d³` law of a stress-free membrane.
#[derive(Debug, Clone, Copy)]
pub struct Prestretched<'a, L: MembraneLaw + ?Sized> {
    law: &'a L,
    lambda0: f64,
}

impl<'a, L: MembraneLaw + ?Sized> Prestretched<'a, L> {
    /// `λ0` must be finite and at least 1 (a slack membrane, `λ0 < 1`, has no
    /// taut flat state: it wrinkles instead).
    pub fn new(law: &'a L, lambda0: f64) -> Result<Self, MaterialError> {
        if !(1.0..3.0).contains(&lambda0) {
            return Err(MaterialError::InvalidParameter {
                law: "prestretched",
                name: "lambda0",
                value: lambda0,
                why: "the pre-stretch must lie in [1, 3): below 1 the clamped membrane is slack and wrinkles",
            });
        }
        Ok(Self { law, lambda0 })
    }

    pub fn lambda0(&self) -> f64 {
        self.lambda0
    }

    /// Pre-tension `T0` of the flat state (N/mm, per unit current length).
    pub fn pretension(&self) -> Result<f64, MaterialError> {
        Ok(self.tensions(1.0, 1.0)?.t1)
    }
}

impl<L: MembraneLaw + ?Sized> MembraneLaw for Prestretched<'_, L> {
    fn name(&self) -> &'static str {
        self.law.name()
    }

    fn modulus(&self) -> f64 {
        self.law.modulus()
    }

    fn invariants(&self, i1: f64, i2: f64) -> Result<InvariantDerivatives, MaterialError> {
        seen_from(self.law, self.lambda0, i1, i2)
    }
}

/// `W̃(I1, I2) = W(λ0²I1, λ0⁴I2)/λ0²` and its derivatives (the chain rule of
/// [`Prestretched`]'s doc): `law` seen from a flat state stretched by `λ0`
/// from its free state (`λ0 < 1`: a slack one, [`super::slack::Slack`]).
pub(super) fn seen_from<L: MembraneLaw + ?Sized>(
    law: &L,
    lambda0: f64,
    i1: f64,
    i2: f64,
) -> Result<InvariantDerivatives, MaterialError> {
    let l2 = lambda0 * lambda0;
    let d = law.invariants(l2 * i1, l2 * l2 * i2)?;
    Ok(InvariantDerivatives {
        w: d.w / l2,
        w1: d.w1,
        w2: l2 * d.w2,
        w11: l2 * d.w11,
        w12: l2 * l2 * d.w12,
        w22: l2 * l2 * l2 * d.w22,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanics::material::FungDemiray;
    use crate::mechanics::membrane::{Geometry, IndentationSolver, SolverOptions};
    use std::f64::consts::PI;

    #[test]
    fn unit_prestretch_reproduces_the_plain_solver() {
        let law = FungDemiray::new(0.17, 2.7).unwrap();
        let pre = Prestretched::new(&law, 1.0).unwrap();
        let depths = [1.0, 4.0, 9.0, 14.0];
        let opts = SolverOptions::default();
        let a = IndentationSolver::new(&law, Geometry::SEED_RIG, opts).unwrap().solve_curve(&depths).unwrap();
        let b = IndentationSolver::new(&pre, Geometry::SEED_RIG, opts).unwrap().solve_curve(&depths).unwrap();
        for (x, y) in a.iter().zip(&b) {
            assert!((x.force - y.force).abs() <= 1e-9 * x.force, "{} vs {}", x.force, y.force);
        }
    }

    /// A pre-tensioned membrane is linear at small depth: `f ≈ 2π T0 d / ln(A/a)`.
    #[test]
    fn prestretched_membrane_is_linear_at_small_depth() {
        let law = FungDemiray::new(0.2, 2.0).unwrap();
        let pre = Prestretched::new(&law, 1.05).unwrap();
        let t0 = pre.pretension().unwrap();
        let g = Geometry::SEED_RIG;
        let solver = IndentationSolver::new(&pre, g, SolverOptions::default()).unwrap();
        let ln = (g.clamp_radius / g.probe_radius).ln();
        let mut errs = vec![];
        for d in [0.02, 0.01] {
            let f = solver.solve(d).unwrap().force;
            let lin = 2.0 * PI * t0 * d / ln;
            errs.push((f - lin).abs() / lin);
        }
        // The relative deviation is O(d²): it falls about fourfold when d halves.
        assert!(errs[1] < 1e-3, "{errs:?}");
        assert!(errs[1] < 0.35 * errs[0], "{errs:?}");
    }

    /// The hand-coded chain rule of the pre-stretched invariants against
    /// central differences of the energy and its first derivatives.
    #[test]
    fn prestretched_invariant_derivatives_match_finite_differences() {
        let law = FungDemiray::new(0.3, 1.5).unwrap();
        let pre = Prestretched::new(&law, 1.08).unwrap();
        let (i1, i2) = (2.3, 1.2);
        let d = pre.invariants(i1, i2).unwrap();
        let h = 1e-6;
        let f = |a: f64, b: f64| pre.invariants(a, b).unwrap();
        let close = |x: f64, y: f64| (x - y).abs() <= 1e-6 * (1.0 + y.abs());
        assert!(close(d.w1, (f(i1 + h, i2).w - f(i1 - h, i2).w) / (2.0 * h)));
        assert!(close(d.w2, (f(i1, i2 + h).w - f(i1, i2 - h).w) / (2.0 * h)));
        assert!(close(d.w11, (f(i1 + h, i2).w1 - f(i1 - h, i2).w1) / (2.0 * h)));
        assert!(close(d.w12, (f(i1, i2 + h).w1 - f(i1, i2 - h).w1) / (2.0 * h)));
        assert!(close(d.w22, (f(i1, i2 + h).w2 - f(i1, i2 - h).w2) / (2.0 * h)));
    }

    #[test]
    fn slack_prestretch_is_rejected() {
        let law = FungDemiray::new(0.3, 1.5).unwrap();
        assert!(Prestretched::new(&law, 0.98).is_err());
        assert!(Prestretched::new(&law, f64::NAN).is_err());
    }
}
