//! The rules a recording is checked against: what makes text a v1
//! recording, the rig and its radii, finite numbers, cycles, time order and
//! equal column lengths.

use super::read::*;
use super::*;

impl Recording {
    /// Lengths of the columns other than displacement, by canonical name.
    pub(super) fn other_column_lengths(&self) -> Vec<(&'static str, usize)> {
        let mut lengths = vec![(Column::Force.canonical(), self.force_n.len())];
        if let Some(time) = &self.time_s {
            lengths.push((Column::Time.canonical(), time.len()));
        }
        if let Some(cycle) = &self.cycle {
            lengths.push((Column::Cycle.canonical(), cycle.len()));
        }
        lengths
    }

    pub(super) fn check_column_lengths(&self, file: &str) -> Result<(), RecordingError> {
        let expected = self.displacement_mm.len();
        match self.other_column_lengths().into_iter().find(|&(_, len)| len != expected) {
            Some((column, len)) => Err(RecordingError::ColumnLengthMismatch {
                file: file.to_string(),
                column: column.to_string(),
                len,
                expected,
            }),
            None => Ok(()),
        }
    }
}

pub(super) fn same_key(a: &str, b: &str) -> bool {
    a.trim().eq_ignore_ascii_case(b.trim())
}

/// Rejects text that is not a v1 recording at all: empty text, a profile
/// file, a missing or different format version.
pub(super) fn check_is_recording(text: &str, preamble: &Preamble, file: &str) -> Result<(), RecordingError> {
    let not_a_recording =
        |reason: &str| RecordingError::NotARecording { file: file.to_string(), reason: reason.to_string() };
    if text.trim().is_empty() {
        return Err(not_a_recording("the file is empty"));
    }
    if text.contains('\r') && !text.contains('\n') {
        return Err(not_a_recording(
            "its lines end in a carriage return only (classic Mac line ends); save it with LF or CRLF line ends",
        ));
    }
    // Profiles share the directory and the `#` style, so say what it is.
    if find_meta(&preamble.metadata, KEY_PROFILE).is_some() {
        return Err(not_a_recording("it is a keyhole profile (`# keyhole-profile: ...`), not a recording"));
    }
    let version = find_meta(&preamble.metadata, KEY_VERSION)
        .ok_or_else(|| RecordingError::MissingKey { file: file.to_string(), key: KEY_VERSION.to_string() })?;
    if version.value != FORMAT_VERSION {
        return Err(RecordingError::UnsupportedVersion {
            file: file.to_string(),
            line: version.line,
            version: echo(&version.value),
        });
    }
    Ok(())
}

/// The experiment: `# geometry:` absent or `indentation`, or `compression`
/// with a positive `capsule_radius_mm` and an optional `prestretch` in [1, 3).
pub(super) fn read_rig(metadata: &[MetaLine], file: &str) -> Result<Rig, RecordingError> {
    let Some(entry) = find_meta(metadata, KEY_GEOMETRY) else { return Ok(Rig::Indentation) };
    let value = entry.value.trim().to_ascii_lowercase();
    if value == GEOMETRY_INDENTATION {
        return Ok(Rig::Indentation);
    }
    if value == GEOMETRY_BULK_SPHERE || value == GEOMETRY_BULK_PUNCH {
        let shape = if value == GEOMETRY_BULK_SPHERE { BulkShape::Sphere } else { BulkShape::Punch };
        return read_bulk(metadata, shape, file);
    }
    if value != GEOMETRY_COMPRESSION {
        return Err(RecordingError::UnknownGeometry {
            file: file.to_string(),
            line: entry.line,
            value: echo(&entry.value),
        });
    }
    let (capsule_radius_mm, _) = positive_radius(metadata, KEY_CAPSULE, file)?;
    let prestretch = match find_meta(metadata, KEY_PRESTRETCH) {
        None => 1.0,
        Some(m) => {
            let v = parse_finite(&m.value, file, m.line, &key_field(&m.key))?;
            if !(1.0..3.0).contains(&v) {
                return Err(RecordingError::BadPrestretch { file: file.to_string(), line: m.line, value: v });
            }
            v
        }
    };
    Ok(Rig::Compression { capsule_radius_mm, prestretch })
}

/// A bulk rig: a positive `indenter_radius_mm`, an optional positive
/// `specimen_thickness_mm` and an optional `base` (bonded or sliding).
fn read_bulk(metadata: &[MetaLine], shape: BulkShape, file: &str) -> Result<Rig, RecordingError> {
    let (indenter_radius_mm, _) = positive_radius(metadata, KEY_INDENTER, file)?;
    let specimen_thickness_mm = match find_meta(metadata, KEY_THICKNESS) {
        None => None,
        Some(_) => Some(positive_radius(metadata, KEY_THICKNESS, file)?.0),
    };
    let base = match find_meta(metadata, KEY_BASE) {
        None => Base::Bonded,
        Some(m) => Base::parse(&m.value).ok_or_else(|| RecordingError::UnknownBase {
            file: file.to_string(),
            line: m.line,
            value: m.value.clone(),
        })?,
    };
    Ok(Rig::Bulk(BulkRig { shape, indenter_radius_mm, specimen_thickness_mm, base }))
}

/// The probe and clamp radii: present, finite, positive, probe < clamp.
pub(super) fn read_radii(metadata: &[MetaLine], file: &str) -> Result<(f64, f64), RecordingError> {
    let probe = positive_radius(metadata, KEY_PROBE, file)?;
    let clamp = positive_radius(metadata, KEY_CLAMP, file)?;
    if probe.0 >= clamp.0 {
        return Err(RecordingError::ProbeNotSmallerThanClamp {
            file: file.to_string(),
            line: probe.1,
            probe: probe.0,
            clamp: clamp.0,
        });
    }
    Ok((probe.0, clamp.0))
}

/// A required radius and the line it is on.
pub(super) fn positive_radius(metadata: &[MetaLine], key: &str, file: &str) -> Result<(f64, usize), RecordingError> {
    let entry = find_meta(metadata, key)
        .ok_or_else(|| RecordingError::MissingKey { file: file.to_string(), key: key.to_string() })?;
    let value = parse_finite(&entry.value, file, entry.line, &key_field(&entry.key))?;
    if value <= 0.0 {
        return Err(RecordingError::NegativeRadius {
            file: file.to_string(),
            line: entry.line,
            key: entry.key.clone(),
            value,
        });
    }
    Ok((value, entry.line))
}

/// An optional numeric key: absent is fine, present must be a finite number.
pub(super) fn optional_number(metadata: &[MetaLine], key: &str, file: &str) -> Result<Option<f64>, RecordingError> {
    find_meta(metadata, key)
        .map(|entry| parse_finite(&entry.value, file, entry.line, &key_field(&entry.key)))
        .transpose()
}

pub(super) fn key_field(key: &str) -> String {
    format!("key `{key}`")
}

pub(super) fn column_field(name: &str) -> String {
    format!("column `{}`", echo(name))
}

/// Parses a finite f64. Rust's parser accepts `nan`, `inf` and `infinity`,
/// so those reach the finiteness check and are reported as such.
pub(super) fn parse_finite(value: &str, file: &str, line: usize, field: &str) -> Result<f64, RecordingError> {
    let number = value.trim().parse::<f64>().map_err(|_| RecordingError::NotNumeric {
        file: file.to_string(),
        line,
        field: field.to_string(),
        value: echo(value),
    })?;
    if !number.is_finite() {
        return Err(RecordingError::NotFinite {
            file: file.to_string(),
            line,
            field: field.to_string(),
            value: echo(value),
        });
    }
    Ok(number)
}

/// Holds keep time equal; only a step backwards is an error.
pub(super) fn check_time_order(
    columns: &Columns,
    time: f64,
    file: &str,
    line: usize,
    layout: &Layout,
) -> Result<(), RecordingError> {
    match columns.time.as_ref().and_then(|t| t.last()) {
        Some(&previous) if time < previous => Err(RecordingError::DecreasingTime {
            file: file.to_string(),
            line,
            column: layout.name_of(Column::Time),
            previous,
            value: time,
        }),
        _ => Ok(()),
    }
}

/// A cycle index is a whole number from 1 up.
pub(super) fn parse_cycle(cell: &str, file: &str, line: usize, name: &str) -> Result<u32, RecordingError> {
    match cell.trim().parse::<u32>() {
        Ok(cycle) if cycle >= 1 => Ok(cycle),
        _ => {
            Err(RecordingError::BadCycle { file: file.to_string(), line, column: name.to_string(), value: echo(cell) })
        }
    }
}

pub(super) use crate::io::echo::echo;
