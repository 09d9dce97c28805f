//! The physics thread of the interactive simulator.
//!
//! This module owns running the spleen scene ([`Simulation`](crate::sim::spleen::Simulation)) for a front
//! end: [`Physics`] is the scene with everything the simulator adds around
//! it (two instruments — a probe and a grasper — driven to target poses,
//! grasping on jaw closure, live tissue edits, scripted motion, the capsule's
//! tension field, exercise metrics); [`Runtime`] runs a `Physics` on its own
//! `std::thread`, stepping against the wall clock (with a catch-up limit)
//! whatever the frame rate, at the configured time step or, when the
//! machine cannot keep real time at it, a longer one ([`StepLadder`]), taking [`Command`]s over
//! a channel and handing out the latest [`Snapshot`] without ever waiting
//! for the UI: the physics publishes with `try_lock` into an
//! `Arc<Mutex<Arc<Snapshot>>>` slot and simply retries next step if the UI
//! happens to hold it (the UI holds it only to clone an `Arc`).
//!
//! Live edits of the capsule law take effect at the next step through
//! [`LiveLaw`], the law object the capsule elements hold: its parameters
//! are atomics the physics thread changes between steps. An interior edit
//! rebuilds the force fields on the same organ (about as long as one
//! `Simulation::new`, at most every [`REBUILD_INTERVAL`] in real time),
//! keeping positions, velocities, instruments, grasp and time. Engine
//! errors never panic: the step is undone, the physics pauses and the
//! snapshot carries the message.
//!
//! The tension ratio of a capsule triangle is its largest principal tension
//! (seed 000 eqs. (4.7)–(4.8): `t_α = ∂w/∂λ_α`, N per mm of reference
//! length) over the preset's damage tension
//! ([`crate::io::preset::bundled::damage_tension`]). The principal stretches come from
//! the triangle's metric: with reference and current edge Gram matrices
//! `G₀`, `G`, the eigenvalues of `G₀⁻¹G` are `λ1²`, `λ2²`.

mod config;
mod error;
mod live_law;
mod messages;
mod physics;
mod script;
mod step_ladder;
mod surface;
mod thread;

#[cfg(test)]
mod tests;

pub use config::{Pacing, SceneConfig};
pub use error::RuntimeError;
pub use live_law::LiveLaw;
pub use messages::{Command, InstrumentState, SceneInfo, Snapshot};
pub use physics::{default_poses, top_of, Physics, DEFAULT_STANDOFF, MAX_PUSH_FORCE, REBUILD_INTERVAL};
pub use script::{follow, Script, MAX_TIP_SPEED};
pub use step_ladder::StepLadder;
pub use surface::{SurfaceMesh, TensionField};
pub use thread::Runtime;
