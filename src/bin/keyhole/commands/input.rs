//! What `fit` and `diagnose` read: a keyhole recording, or a machine
//! export imported in memory when the geometry flags are given (the same
//! import `keyhole import` writes, so both give the same result).

use crate::args::FitGeometry;
use crate::commands::import::ExportArgs;
use anyhow::{bail, Result};
use keyhole::io::import;
use keyhole::io::recording::Recording;
use std::path::Path;

/// Whether the file starts (after a BOM and blank lines) with the
/// `# keyhole-recording` line.
fn is_recording(path: &Path) -> bool {
    let Ok(bytes) = std::fs::read(path) else { return true };
    let text = String::from_utf8_lossy(&bytes[..bytes.len().min(4096)]).into_owned();
    let text = text.trim_start_matches('\u{feff}');
    text.lines().map(str::trim).find(|l| !l.is_empty()).is_some_and(|l| {
        l.strip_prefix('#').is_some_and(|rest| rest.trim_start().to_ascii_lowercase().starts_with("keyhole-recording"))
    })
}

/// Reads `path` as a recording, or imports it as an export when it is not
/// one and geometry flags are given. Warnings and import notes go to stderr.
pub fn load(path: &Path, geometry: Option<FitGeometry>, export: &ExportArgs) -> Result<Recording> {
    let rec = if is_recording(path) || !export.has_geometry() {
        Recording::read(path).map_err(|e| {
            if is_recording(path) {
                anyhow::Error::new(e)
            } else {
                anyhow::anyhow!(
                    "{e}\n  (to read a testing-machine export directly, give its geometry, e.g. --geometry indentation --probe-radius-mm A --clamp-radius-mm B or --geometry bulk-sphere --indenter-radius-mm R; or convert it first with `keyhole import`)"
                )
            }
        })?
    } else {
        let options = export.options(geometry)?;
        let mut imported = import::import_file(path, &options)?;
        if imported.len() != 1 {
            bail!("{}: {} recordings in the export; choose one with --sheet NAME|N", path.display(), imported.len());
        }
        let one = imported.remove(0);
        for note in &one.notes {
            eprintln!("keyhole: import: {note}");
        }
        one.recording
    };
    check_geometry_flag(path, geometry, &rec)?;
    Ok(rec)
}

/// `fit` warns when the small-depth power contradicts the recording's
/// geometry (`diagnose` reports it among its notes).
pub fn warn_geometry(path: &Path, rec: &Recording) {
    if let Some(m) = keyhole::identify::geometry::mismatch(rec) {
        eprintln!("keyhole: warning: {}: {m}", path.display());
    }
}

/// `diagnose` on a bulk recording writes no preset: a preset is a membrane
/// law, and the bulk modulus is Young's modulus of a thick specimen.
pub fn check_for_diagnose(path: &Path, rec: &Recording, preset_out: bool) -> Result<()> {
    if let keyhole::io::recording::Rig::Bulk(b) = rec.rig {
        if preset_out {
            bail!(
                "{}: a {} recording: --preset-out writes a membrane preset, which a bulk modulus does not make; leave it out (the diagnosis reports E_MPa and the effects)",
                path.display(),
                b.shape.id()
            );
        }
    }
    Ok(())
}

/// `--geometry bulk-*` against a recording that says otherwise (and back).
fn check_geometry_flag(path: &Path, geometry: Option<FitGeometry>, rec: &Recording) -> Result<()> {
    use keyhole::io::recording::{BulkShape, Rig};
    let says = match rec.rig {
        Rig::Indentation => "indentation",
        Rig::Compression { .. } => "compression",
        Rig::Bulk(b) if b.shape == BulkShape::Sphere => "bulk-sphere",
        Rig::Bulk(_) => "bulk-punch",
    };
    let asked = match geometry {
        Some(FitGeometry::BulkSphere) => "bulk-sphere",
        Some(FitGeometry::BulkPunch) => "bulk-punch",
        Some(_) if matches!(rec.rig, Rig::Bulk(_)) => "a membrane geometry",
        _ => return Ok(()),
    };
    if asked != says {
        bail!("{}: --geometry {asked}, but the recording is a {says} recording", path.display());
    }
    Ok(())
}
