//! Tissue presets: the TOML file schema that `keyhole fit` writes and the
//! engine and simulator load, with its validation and safe writing (private
//! `schema`, its items re-exported here), and the simulator's catalogue of
//! bundled presets with validated live edits, saving, the preset's curve and
//! damage tension ([`bundled`]). It checks and converts values; the mechanics
//! it asks for (curves, damage tension) are solved by [`crate::mechanics`].

pub mod bundled;
mod schema;

pub use schema::*;
