//! Identification: from a recorded force–displacement curve to the tissue's
//! parameters, and from a misfit to the physics that was left out.
//!
//! This room owns the least-squares fit of a law to a recording with its
//! uncertainty ([`fit`], minimised through the one bounded
//! Levenberg–Marquardt bridge of [`least_squares`]; the modulus of a bulk-indentation recording in
//! [`bulk_fit`]), the evidence of which rig a curve shows ([`geometry`]),
//! the mismatch diagnosis that scores a catalogue of
//! left-out effects ([`diagnose`]), the blind generator that tests it
//! ([`synth`]) and the [`Progress`] those long computations tick. It reads recordings and calls the mechanics; it draws no
//! figures, writes no files and knows nothing of the engine or the window.

pub mod bulk_fit;
pub mod diagnose;
pub mod fit;
pub mod geometry;
pub mod least_squares;
pub mod synth;

pub use crate::progress::{Progress, Silent};
