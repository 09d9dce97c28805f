//! The capsule law the physics thread edits live between steps.

use crate::mechanics::material::{Law, LawKind, MaterialError, MembraneLaw};
use std::sync::atomic::{AtomicU64, AtomicU8, Ordering};

/// A membrane law whose kind and parameters can change between steps while
/// the capsule elements hold a shared reference to it. Only the physics
/// thread writes it, and never during a step, so a reader never sees a
/// half-changed law.
#[derive(Debug)]
pub struct LiveLaw {
    kind: AtomicU8,
    mu: AtomicU64,
    shape: AtomicU64,
}

fn kind_code(k: LawKind) -> u8 {
    match k {
        LawKind::FungDemiray => 0,
        LawKind::MooneyRivlin => 1,
        LawKind::NeoHookean => 2,
    }
}

impl LiveLaw {
    pub fn new(law: Law) -> Self {
        let l = Self { kind: AtomicU8::new(0), mu: AtomicU64::new(0), shape: AtomicU64::new(0) };
        l.set(law);
        l
    }

    /// Replaces the law (takes effect at the next evaluation).
    pub fn set(&self, law: Law) {
        let p = law.params();
        self.kind.store(kind_code(law.kind()), Ordering::Relaxed);
        self.mu.store(p[0].to_bits(), Ordering::Relaxed);
        self.shape.store(p.get(1).copied().unwrap_or(0.0).to_bits(), Ordering::Relaxed);
    }

    /// The current law.
    pub fn get(&self) -> Result<Law, MaterialError> {
        let mu = f64::from_bits(self.mu.load(Ordering::Relaxed));
        let shape = f64::from_bits(self.shape.load(Ordering::Relaxed));
        let kind = match self.kind.load(Ordering::Relaxed) {
            0 => LawKind::FungDemiray,
            1 => LawKind::MooneyRivlin,
            _ => LawKind::NeoHookean,
        };
        let params = [mu, shape];
        kind.build(&params[..kind.param_names().len()])
    }
}

impl MembraneLaw for LiveLaw {
    fn name(&self) -> &'static str {
        self.get().map(|l| l.name()).unwrap_or("live")
    }
    fn modulus(&self) -> f64 {
        f64::from_bits(self.mu.load(Ordering::Relaxed))
    }
    fn invariants(&self, i1: f64, i2: f64) -> Result<crate::mechanics::material::InvariantDerivatives, MaterialError> {
        self.get()?.invariants(i1, i2)
    }
}
