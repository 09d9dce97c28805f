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

/// The geometry check: the power of force against depth at small depth
/// separates a clamped membrane (≈ 3) from a sphere (1.5) or punch (1) on
/// a thick specimen. A warning when the recording's geometry disagrees.
pub fn geometry_check(rec: &Recording) -> Option<String> {
    use keyhole::identify::bulk_fit::small_depth_power;
    use keyhole::io::recording::{BulkShape, Rig};
    let p = small_depth_power(&rec.displacement_mm, &rec.force_n, 0.3)?;
    let (expected, name) = match rec.rig {
        Rig::Indentation => (3.0, "a clamped membrane"),
        Rig::Bulk(b) if b.shape == BulkShape::Sphere => (1.5, "a sphere on a thick specimen"),
        Rig::Bulk(_) => (1.0, "a flat punch on a thick specimen"),
        Rig::Compression { .. } => return None,
    };
    let nearest = [(3.0, "indentation (membrane)"), (1.5, "bulk-sphere"), (1.0, "bulk-punch")]
        .into_iter()
        .min_by(|a, b| (a.0 - p).abs().total_cmp(&(b.0 - p).abs()))?;
    ((nearest.0 - expected).abs() > 1e-9).then(|| {
        format!(
            "geometry: force grows as depth^{p:.2} at small depth, as for {} (power {}), not {name} (power {expected}); is the geometry right?",
            nearest.1, nearest.0
        )
    })
}

/// `diagnose` analyses membrane (and compression) recordings: a bulk
/// recording is refused with its geometry evidence; a geometry that the
/// small-depth power contradicts is warned about.
pub fn check_for_diagnose(path: &Path, rec: &Recording) -> Result<()> {
    if let keyhole::io::recording::Rig::Bulk(b) = rec.rig {
        let power = keyhole::identify::bulk_fit::small_depth_power(&rec.displacement_mm, &rec.force_n, 0.3);
        bail!(
            "{}: a {} recording: diagnose's catalogue models a clamped membrane; fit its modulus with `keyhole fit`{}",
            path.display(),
            b.shape.id(),
            power.map(|p| format!(" (force grows as depth^{p:.2} at small depth)")).unwrap_or_default()
        );
    }
    if let Some(w) = geometry_check(rec) {
        eprintln!("keyhole: warning: {}: {w}", path.display());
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
