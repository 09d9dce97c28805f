//! Multiple shooting of formulation A, its fallback where the single shot's
//! growing mode stalls Newton near the slack limit (`docs/models/compression.md` § Limits found).

use super::super::shooting::{finite, integrate, NewtonFailure, ShotError};
use super::formulation_a::{CompressionSolver, FreeState, Shot, ShotEnd};
use crate::mechanics::material::MembraneLaw;
use nalgebra::{DMatrix, DVector};
use std::cell::RefCell;
use std::f64::consts::PI;

/// Segments of the free region in the multiple-shooting fallback
/// ([`CompressionSolver::newton_multiple`]).
pub(super) const FREE_SEGMENTS: usize = 3;

/// Unknowns of the multiple shooting: the three scaled unknowns of the
/// single shot, then the six free-region states at each inner break point.
const NZ: usize = 3 + 6 * (FREE_SEGMENTS - 1);

impl<L: MembraneLaw + ?Sized> CompressionSolver<'_, L> {
    /// Break points `τ_k = Γ + (π − Γ) k/n` of the free region in the
    /// multiple-shooting formulation.
    fn free_breaks(gamma: f64) -> [f64; FREE_SEGMENTS + 1] {
        std::array::from_fn(|k| gamma + (PI - gamma) * k as f64 / FREE_SEGMENTS as f64)
    }

    /// Multiple shooting of formulation A: the free region is split into
    /// [`FREE_SEGMENTS`] segments in `τ`, each started from its own unknown
    /// state (`z[3 + 6(k−1)..]` for segment `k ≥ 1`); the residuals are the
    /// three end conditions followed by the state jumps at the break points.
    /// Each segment amplifies the integration error by only its own share of
    /// the growing mode's gain.
    fn shoot_multiple(&self, alpha: f64, z: &[f64; NZ]) -> Result<([f64; NZ], ShotEnd), ShotError> {
        let u = self.unscale(alpha, [z[0], z[1], z[2]]).map_err(ShotError::Material)?;
        let g = u.contact_angle;
        let yc = self.shoot_contact(&u)?;
        let (rtol, atol) = self.tolerances();
        let breaks = Self::free_breaks(g);
        let failure = RefCell::new(None);
        let free = |y: FreeState, a: f64, b: f64| {
            integrate(self.free_rhs(u.pressure, &failure), a, b, y, rtol, atol, &failure).and_then(finite)
        };
        let mut y = free(self.free_start(alpha, &yc, g), breaks[0], breaks[1])?;
        let mut f = [0.0; NZ];
        for k in 1..FREE_SEGMENTS {
            let start = FreeState::from_column_slice(&z[3 + 6 * (k - 1)..3 + 6 * k]);
            for i in 0..6 {
                f[3 + 6 * (k - 1) + i] = y[i] - start[i];
            }
            y = free(start, breaks[k], breaks[k + 1])?;
        }
        let end = ShotEnd { contact: yc, free: y };
        f[..3].copy_from_slice(&self.residual(alpha, &end));
        if f.iter().all(|v| v.is_finite()) {
            Ok((f, end))
        } else {
            Err(ShotError::Integration)
        }
    }

    /// Initial break-point states for [`Self::shoot_multiple`]: a single shot
    /// from `q`, sampled at the break points.
    pub(super) fn multiple_guess(&self, alpha: f64, q: [f64; 3]) -> Result<[f64; NZ], ShotError> {
        let u = self.unscale(alpha, q).map_err(ShotError::Material)?;
        let g = u.contact_angle;
        let yc = self.shoot_contact(&u)?;
        let (rtol, atol) = self.tolerances();
        let breaks = Self::free_breaks(g);
        let failure = RefCell::new(None);
        let mut y = self.free_start(alpha, &yc, g);
        let mut z = [0.0; NZ];
        z[..3].copy_from_slice(&q);
        for k in 1..FREE_SEGMENTS {
            y = integrate(self.free_rhs(u.pressure, &failure), breaks[k - 1], breaks[k], y, rtol, atol, &failure)
                .and_then(finite)?;
            z[3 + 6 * (k - 1)..3 + 6 * k].copy_from_slice(y.as_slice());
        }
        Ok(z)
    }

    /// Damped Newton on the multiple-shooting unknowns (the fallback of
    /// [`Self::newton`] where the single shot's growing mode stalls it),
    /// with the same convergence tests.
    pub(super) fn newton_multiple(&self, alpha: f64, q: [f64; 3]) -> Result<(Shot, usize, f64), NewtonFailure> {
        let z = self.multiple_guess(alpha, q)?;
        let lin = |j: &[[f64; NZ]; NZ], b: &[f64; NZ]| {
            let dz = DMatrix::from_fn(NZ, NZ, |i, k| j[i][k]).lu().solve(&DVector::from_column_slice(b))?;
            Some(std::array::from_fn(|k| dz[k]))
        };
        let c = self.damped_newton(false).solve(z, |z| self.shoot_multiple(alpha, z), lin)?;
        Ok((Shot { alpha, q: [c.q[0], c.q[1], c.q[2]], end: Some(c.payload) }, c.iterations, c.residual))
    }
}
