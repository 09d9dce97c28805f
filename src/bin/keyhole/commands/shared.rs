//! What several commands share: the check that an output file may be written.

use anyhow::{bail, Result};
use std::path::PathBuf;

/// Refuses an existing `path` unless `force`.
pub fn check_writable(path: &Option<PathBuf>, force: bool) -> Result<()> {
    if let Some(p) = path {
        if p.exists() && !force {
            bail!("{} exists; pass --force to overwrite it", p.display());
        }
    }
    Ok(())
}
