//! Progress reporting of the library's long computations, without a
//! terminal: the fit, the diagnosis, the blind evaluation and the engine's
//! indentation rigs tick a [`Progress`] and the caller (the binary's
//! progress bar, a test's [`Silent`]) decides what a tick shows. A
//! cross-layer vocabulary like [`crate::bounds`]: this module owns only
//! that interface; it draws nothing and depends on no CLI crate.

/// What a long computation reports as it goes. Every method has a no-op
/// default; the computations call it from worker threads, hence `Sync`.
pub trait Progress: Sync {
    /// `n` more units of work are done (model evaluations, fitted
    /// hypotheses, evaluated cases: the caller's function says which).
    fn advance(&self, _n: u64) {}
}

/// Progress that shows nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Progress for Silent {}
