//! Why the runtime could not do what was asked.

use crate::io::preset::bundled;
use crate::sim::spleen::SceneError;

/// Why the runtime could not do what was asked.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    #[error("building the scene: {0}")]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Presets(#[from] bundled::PresetsError),
    #[error(transparent)]
    Preset(#[from] crate::io::preset::PresetError),
    #[error(transparent)]
    Metrics(#[from] crate::sim::metrics::MetricsError),
    #[error("{0}")]
    BadCommand(String),
    /// A step failed in the engine (it was undone; the physics pauses).
    #[error("{0}")]
    Engine(String),
    #[error("the physics thread has stopped")]
    Stopped,
    #[error("the physics thread panicked: {0}")]
    Panicked(String),
}
