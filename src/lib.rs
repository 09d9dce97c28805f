//! keyhole: mechanics, fitting and real-time simulation of soft tissue for
//! laparoscopic surgical training.
//!
//! Rooms of the library (each module's doc says what it owns):
//! * [`material`] — membrane constitutive laws (Fung–Demiray, Mooney–Rivlin,
//!   neo-Hookean) in stretch and Cauchy–Green form.
//! * [`membrane`] — axisymmetric membrane boundary value problems: probe
//!   indentation (shooting solver) and the capsule between plates.
//! * [`shear`] — small-deformation theory of a capsule in simple shear flow.
//! * [`recording`] — the force–displacement recording format (read/write).
//! * [`fit`] — least-squares identification of law parameters from recordings.
//! * [`preset`] — tissue preset files written by the fitter.
//! * [`plot`] — PNG figures of curves, profiles and fits.
//! * [`tissue`] — finite elements of soft tissue (capsule membrane elements,
//!   interior tetrahedra, meshes and organs, the implicit solver).
//! * [`instrument`] — laparoscopic instruments through trocar ports and their
//!   contact with tissue (parry3d queries, penalties inside the implicit solve).
//! * [`diagnose`] — where a recording and the elastic model differ, which
//!   left-out physics explains it (a catalogue scored by BIC), and the fit after.
//! * [`synth`] — synthetic recordings with a hidden effect, and the blind
//!   evaluation of [`diagnose`] on them.
//! * [`scene`] — assembled headless scenarios on the tissue engine, the
//!   stepped spleen simulation and the rapier3d rigid world.
//! * [`presets`] — the simulator's bundled presets (cap1–cap3, default),
//!   validated live edits, saving, the preset's curve and damage tension.
//! * [`metrics`] — exercise metrics (path length, economy of motion, forces,
//!   over-stress events) and their CSV/JSON/recording export.
//! * [`controls`] — input state to instrument-handle and laparoscope commands
//!   (fulcrum inversion, limits, the binding table).
//! * [`runtime`] — the physics thread: the spleen scene stepped in real time
//!   against commands, publishing snapshots without waiting on the UI.
//! * [`render`] (feature `gui`) — the wgpu renderer of the laparoscopic view.
//! * [`ui`] (feature `gui`) — the interactive simulator: window, panels,
//!   physics thread.
//!
//! Nothing but [`render`] and [`ui`] depends on a window or a GPU; without the `gui`
//! feature the library builds with no GPU stack at all.

pub mod controls;
pub mod diagnose;
pub mod fit;
pub mod instrument;
pub mod material;
pub mod membrane;
pub mod metrics;
pub mod plot;
pub mod preset;
pub mod presets;
pub mod recording;
#[cfg(feature = "gui")]
pub mod render;
pub mod runtime;
pub mod scene;
pub mod shear;
pub mod synth;
pub mod tissue;
#[cfg(feature = "gui")]
pub mod ui;
