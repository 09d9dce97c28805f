//! Files: everything keyhole reads from or writes for its users.
//!
//! This room owns the force–displacement recording format ([`recording`]),
//! tissue preset files ([`preset`]) and the simulator's bundled presets
//! with their validated edits ([`presets`]), and the PNG figures
//! ([`plot`]). It turns bytes into checked values and back, with errors
//! that name the file, line and field; it solves nothing.

pub mod atomic;
pub mod plot;
pub mod preset;
pub mod presets;
pub mod recording;
