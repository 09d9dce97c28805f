//! Axisymmetric membrane boundary value problems solved by shooting: probe
//! indentation of a clamped circular membrane (Davies et al., seed 000,
//! Section 4; [`IndentationSolver`], with in-plane pre-tension through
//! [`Prestretched`], and of a slack, wrinkling membrane through
//! [`SlackIndentation`]) and the liquid-filled capsule between parallel plates
//! (Liu, Williams & Briscoe, seed 001; [`compression`]). The shooting core —
//! integration with a failure cell, finite-difference Jacobian, damped
//! Newton, continuation — is written once for both. This room owns the
//! geometries, the solvers and their outputs; it is law-agnostic (anything
//! implementing [`crate::mechanics::material::MembraneLaw`]) and must not
//! depend on the engine, files or the user interface.

pub mod compression;
mod indentation;
mod prestretched;
mod shooting;
pub mod slack;

pub use indentation::{
    Geometry, IndentationSolver, ProfilePoint, Solution, SolveError, SolverOptions, MAX_DEPTH_PER_SPAN,
};
pub use prestretched::Prestretched;
pub use slack::{Slack, SlackIndentation};
