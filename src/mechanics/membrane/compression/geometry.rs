//! The undeformed capsule and what both formulations share of the meridian
//! equations: the law's tensions per modulus and the failure a right-hand
//! side records.

use super::super::shooting::ShotError;
use super::CompressionError;
use crate::mechanics::material::{MaterialError, MembraneLaw};
use std::cell::RefCell;

/// The undeformed capsule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RestCapsule {
    /// Radius `r0` of the stress-free sphere (any length unit; dimensional
    /// helpers take metres).
    pub radius: f64,
    /// Uniform pre-inflation stretch `λs ≥ 1` (1: the liquid is isotonic and
    /// the membrane initially stress free, as assumed in seed 001, Section IV A).
    pub prestretch: f64,
}

impl RestCapsule {
    /// The paper's microcapsule: `r0 = 32.5 µm` (65 µm diameter), `λs = 1`.
    pub const LIU_1996: RestCapsule = RestCapsule { radius: 32.5e-6, prestretch: 1.0 };

    pub fn new(radius: f64, prestretch: f64) -> Result<Self, CompressionError> {
        let c = RestCapsule { radius, prestretch };
        c.validate()?;
        Ok(c)
    }

    pub fn validate(&self) -> Result<(), CompressionError> {
        if !(self.radius > 0.0 && self.radius.is_finite() && self.prestretch >= 1.0 && self.prestretch < 3.0) {
            return Err(CompressionError::InvalidCapsule { radius: self.radius, prestretch: self.prestretch });
        }
        Ok(())
    }
}

/// First failure met inside a right-hand side (the integrator cannot return one).
#[derive(Debug, Clone)]
pub(super) enum Failure {
    Material(MaterialError),
    /// A non-positive meridional tension or stiffness: the membrane goes slack.
    Slack,
}

pub(super) type FailureCell = RefCell<Option<Failure>>;

/// Tensions per modulus and the two derivatives the shooting needs.
pub(super) struct Tens {
    pub(super) t1: f64,
    pub(super) t2: f64,
    pub(super) d11: f64,
    pub(super) d12: f64,
}

pub(super) fn tens<L: MembraneLaw + ?Sized>(law: &L, inv_mu: f64, l1: f64, l2: f64) -> Result<Tens, Failure> {
    let r = law.tensions(l1, l2).map_err(Failure::Material)?;
    let t = Tens { t1: r.t1 * inv_mu, t2: r.t2 * inv_mu, d11: r.dt1_dl1 * inv_mu, d12: r.dt1_dl2 * inv_mu };
    if !(t.d11 > 0.0 && t.t1.is_finite() && t.t2.is_finite()) {
        return Err(Failure::Slack);
    }
    Ok(t)
}

/// `1 − cos x` without cancellation.
pub(super) fn one_m_cos(x: f64) -> f64 {
    let s = (0.5 * x).sin();
    2.0 * s * s
}

impl From<Failure> for ShotError {
    fn from(f: Failure) -> Self {
        match f {
            Failure::Material(e) => ShotError::Material(e),
            Failure::Slack => ShotError::Integration,
        }
    }
}
