//! Writing a recording: the typed fields first, then the other metadata,
//! the header and the rows, through [`crate::io::atomic`].

use super::read::Column;
use super::*;
use crate::io::atomic::WriteError;
use std::fmt::Write as _;
use std::path::Path;

impl Recording {
    /// The recording as file text: metadata lines (typed keys first), the
    /// header row, then the rows. Floats are written in shortest round-trip
    /// form. If columns differ in length only the common rows are written
    /// ([`write`](Recording::write) refuses such a recording instead).
    pub fn to_csv_string(&self) -> String {
        let mut out = String::new();
        for (key, value) in self.ordered_metadata() {
            // Writing to a String cannot fail.
            let _ = writeln!(out, "# {}: {}", clean_key(&key), one_line(&value));
        }
        out.push_str(&self.header_names().join(","));
        out.push('\n');
        for row in 0..self.common_row_count() {
            out.push_str(&self.row_cells(row).join(","));
            out.push('\n');
        }
        out
    }

    /// Writes to `path`; refuses with [`RecordingError::WouldOverwrite`] if
    /// the file exists and `overwrite` is false. Also refuses a recording
    /// that the reader would reject, so every written file reads back.
    /// The text goes through [`crate::io::atomic`], so a failure never leaves
    /// a half-written file and an existing one (even a dangling symlink) is
    /// replaced only with `overwrite`.
    pub fn write(&self, path: &Path, overwrite: bool) -> Result<(), RecordingError> {
        let name = path.display().to_string();
        self.check_column_lengths(&name)?;
        let text = self.to_csv_string();
        // Validate with the reader's own rules; messages say nothing was written.
        Recording::parse(&text, &format!("{name} (not written)"))?;
        crate::io::atomic::write_new_file(path, text.as_bytes(), overwrite).map_err(|e| match e {
            WriteError::Exists => RecordingError::WouldOverwrite { path: path.to_path_buf() },
            WriteError::Io(error) => RecordingError::Write { path: path.to_path_buf(), error },
        })
    }

    /// Metadata in writing order: typed keys from the fields, then the rest
    /// of `metadata` in its own order.
    pub(super) fn ordered_metadata(&self) -> Vec<(String, String)> {
        let mut lines = vec![(KEY_VERSION.to_string(), FORMAT_VERSION.to_string())];
        match self.rig {
            Rig::Indentation => {
                lines.push((KEY_PROBE.to_string(), format_float(self.probe_radius_mm)));
                lines.push((KEY_CLAMP.to_string(), format_float(self.clamp_radius_mm)));
            }
            Rig::Compression { capsule_radius_mm, prestretch } => {
                lines.push((KEY_GEOMETRY.to_string(), GEOMETRY_COMPRESSION.to_string()));
                lines.push((KEY_CAPSULE.to_string(), format_float(capsule_radius_mm)));
                lines.push((KEY_PRESTRETCH.to_string(), format_float(prestretch)));
            }
            Rig::Bulk(bulk) => {
                lines.push((KEY_GEOMETRY.to_string(), bulk.shape.id().to_string()));
                lines.push((KEY_INDENTER.to_string(), format_float(bulk.indenter_radius_mm)));
                if let Some(h) = bulk.specimen_thickness_mm {
                    lines.push((KEY_THICKNESS.to_string(), format_float(h)));
                }
                lines.push((KEY_BASE.to_string(), bulk.base.id().to_string()));
            }
        }
        if let Some(sample) = &self.sample {
            lines.push((KEY_SAMPLE.to_string(), sample.clone()));
        }
        if let Some(rate) = self.rate_mm_per_s {
            lines.push((KEY_RATE.to_string(), format_float(rate)));
        }
        let rest = self.metadata.iter().filter(|(k, _)| !TYPED_KEYS.iter().any(|typed| same_key(k, typed)));
        lines.extend(rest.cloned());
        lines
    }

    pub(super) fn header_names(&self) -> Vec<&'static str> {
        let mut names = Vec::with_capacity(4);
        if self.time_s.is_some() {
            names.push(Column::Time.canonical());
        }
        names.push(Column::Displacement.canonical());
        names.push(Column::Force.canonical());
        if self.cycle.is_some() {
            names.push(Column::Cycle.canonical());
        }
        names
    }

    /// The cells of row `row`, in the order of [`header_names`](Self::header_names).
    /// `row` must be below [`common_row_count`](Self::common_row_count).
    pub(super) fn row_cells(&self, row: usize) -> Vec<String> {
        let mut cells = Vec::with_capacity(4);
        if let Some(time) = &self.time_s {
            cells.push(format_float(time[row]));
        }
        cells.push(format_float(self.displacement_mm[row]));
        cells.push(format_float(self.force_n[row]));
        if let Some(cycle) = &self.cycle {
            cells.push(cycle[row].to_string());
        }
        cells
    }

    pub(super) fn common_row_count(&self) -> usize {
        self.other_column_lengths().into_iter().map(|(_, len)| len).fold(self.displacement_mm.len(), usize::min)
    }
}

/// Shortest round-trip text of `value`. `{}` never uses an exponent, so tiny
/// or huge values would print hundreds of digits; those use `{:e}`, which
/// round-trips just as exactly.
pub(super) fn format_float(value: f64) -> String {
    let magnitude = value.abs();
    if magnitude != 0.0 && !(1e-5..1e16).contains(&magnitude) {
        format!("{value:e}")
    } else {
        format!("{value}")
    }
}

/// A metadata value must stay on its line.
pub(super) fn one_line(text: &str) -> String {
    text.replace(['\r', '\n'], " ")
}

/// A key must stay on its line and must not contain the key/value colon.
pub(super) fn clean_key(key: &str) -> String {
    one_line(key).replace(':', "_")
}
