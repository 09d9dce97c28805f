//! keyhole: mechanics, fitting and real-time simulation of soft tissue for
//! laparoscopic surgical training.
//!
//! The crate is a stack of rooms, each depending only on the ones above it
//! (each room's module doc says what it owns and what it must not touch):
//!
//! | room | owns |
//! |---|---|
//! | [`bounds`] | input bounds: the one range error ([`bounds::BoundsError`]), its checks, the stated limits on sizes and step counts |
//! | [`math`] | the small-vector vocabulary (`[f64; 3]`), tetrahedron volume, the straight-line fit |
//! | [`progress`] | the [`progress::Progress`] the long computations tick (the binary draws it) |
//! | [`mechanics`] | membrane laws, the axisymmetric membrane problems (indentation, plates), shear-flow theory |
//! | [`identify`] | fitting laws to recordings, mismatch diagnosis, the blind generator |
//! | [`io`] | recordings, preset files and the bundled presets, PNG figures |
//! | [`engine`] | the soft-tissue finite elements, meshes, organs and the implicit solver |
//! | [`sim`] | instruments, the spleen scene, its rigid world, controls, metrics, the physics thread |
//! | [`rigs`] | validation scenes: the seed experiments rebuilt on the engine |
//! | [`render`] (feature `gui`) | the wgpu renderer of the laparoscopic view |
//! | [`ui`] (feature `gui`) | the interactive simulator: window, panels, gamepad |
//!
//! Nothing but [`render`] and [`ui`] depends on a window or a GPU; without
//! the `gui` feature the library builds with no GPU stack at all. The
//! command-line binary (`src/bin/keyhole/`, feature `cli`) is a thin layer
//! over these rooms.
//!
//! The types most programs start from are re-exported here.

pub mod bounds;
pub mod engine;
pub mod identify;
pub mod io;
pub mod math;
pub mod mechanics;
pub mod progress;
#[cfg(feature = "gui")]
pub mod render;
pub mod rigs;
pub mod sim;
#[cfg(test)]
mod testing;
#[cfg(feature = "gui")]
pub mod ui;

pub use engine::organ::TetMesh;
pub use identify::diagnose::{diagnose, Diagnosis};
pub use identify::fit::{fit_indentation, FitResult};
pub use io::preset::Preset;
pub use io::recording::Recording;
pub use mechanics::material::{FungDemiray, Law, LawKind, MembraneLaw, MooneyRivlin, NeoHookean};
pub use mechanics::membrane::IndentationSolver;
pub use sim::controls::Controls;
pub use sim::instrument::{Instrument, TrocarPose};
pub use sim::runtime::Runtime;
pub use sim::spleen::Simulation;
