//! One file per subcommand, each a `run` taking its parsed arguments; what
//! several of them share is in [`shared`].

pub mod compress;
pub mod diagnose;
pub mod fit;
pub mod fit_bulk;
pub mod import;
pub mod indent;
#[cfg(feature = "gui")]
pub mod render;
pub mod shear;
#[cfg(feature = "gui")]
pub mod simulator;
pub mod synth;

mod input;
mod shared;
