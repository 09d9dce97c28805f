//! What several commands share: the checks that output files may be written.

use anyhow::{bail, Result};
use std::path::{Path, PathBuf};

/// Refuses an existing `path` unless `force`. A symlink counts as existing
/// even when it dangles (it is what the user named, and writing through or
/// over it is a replacement), as in the atomic writer.
pub fn check_writable(path: &Option<PathBuf>, force: bool) -> Result<()> {
    if let Some(p) = path {
        if std::fs::symlink_metadata(p).is_ok() && !force {
            bail!("{} exists; pass --force to overwrite it", p.display());
        }
    }
    Ok(())
}

/// Refuses two output flags naming one file (`--out X --plot X` would write
/// the recording and then the figure over it).
pub fn check_distinct(outputs: &[(&str, &Option<PathBuf>)]) -> Result<()> {
    let named: Vec<(&str, PathBuf)> =
        outputs.iter().filter_map(|(flag, p)| p.as_ref().map(|p| (*flag, same_file_key(p)))).collect();
    for (i, (fa, pa)) in named.iter().enumerate() {
        for (fb, pb) in &named[i + 1..] {
            if pa == pb {
                bail!("{fa} and {fb} name the same file {}; give each output its own name", pa.display());
            }
        }
    }
    Ok(())
}

/// The absolute path of `p` with its directory resolved where it exists, so
/// `x.png` and `./x.png` compare equal.
fn same_file_key(p: &Path) -> PathBuf {
    let abs = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    match (abs.parent().and_then(|d| d.canonicalize().ok()), abs.file_name()) {
        (Some(dir), Some(name)) => dir.join(name),
        _ => abs,
    }
}
