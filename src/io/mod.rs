//! Files: everything keyhole reads from or writes for its users.
//!
//! This room owns the force–displacement recording format ([`recording`]:
//! reading, validating, writing), the import of testing-machine exports
//! into it ([`import`]), tissue presets ([`preset`]: the file schema
//! and, in [`preset::bundled`], the simulator's bundled presets with their
//! validated edits), the PNG
//! figures ([`plot`]) and the one atomic file writer they all write through
//! ([`atomic`]). It turns bytes into checked values and back, with errors
//! that name the file, line and field; it solves nothing.

pub mod atomic;
pub mod echo;
pub mod import;
pub mod plot;
pub mod preset;
pub mod recording;
