//! The probe-indentation recording format, version 1: reading, validating
//! and writing force–displacement recordings.
//!
//! This module owns the format (spec: `shared/spec/recording-format.md`).
//! A recording is plain CSV with `# key: value` metadata lines on top:
//!
//! ```text
//! # keyhole-recording: 1
//! # sample: cap2
//! # probe_radius_mm: 2.25
//! # clamp_radius_mm: 22.35
//! # rate_mm_per_s: 1.0
//! time_s,displacement_mm,force_N
//! 0.00,0.000,0.0000
//! ```
//!
//! Project extension (documented in `docs/recording-format.md`): a
//! recording of a capsule squeezed between parallel plates says so with
//! `# geometry: compression` and gives `# capsule_radius_mm` (and optionally
//! `# prestretch`) instead of the probe and clamp radii; its
//! `displacement_mm` is the total plate approach and `force_N` the force on
//! one plate ([`Rig::Compression`]).
//!
//! The reader rejects bad input with a [`RecordingError`] whose message names
//! the file and, where it applies, the 1-based line and the column; it never
//! panics. The writer ([`Recording::write`]) only writes what the reader
//! accepts, and writes atomically.

use std::fmt::Write as _;
use std::fs;
use super::atomic::WriteError;
use std::path::{Path, PathBuf};

/// The only format version this module reads and writes.
const FORMAT_VERSION: &str = "1";
/// Fewer rows than this cannot describe a curve (the spec's minimum).
const MIN_ROWS: usize = 3;

const KEY_VERSION: &str = "keyhole-recording";
/// First key of the profile files that sit next to recordings.
const KEY_PROFILE: &str = "keyhole-profile";
const KEY_PROBE: &str = "probe_radius_mm";
const KEY_CLAMP: &str = "clamp_radius_mm";
const KEY_SAMPLE: &str = "sample";
const KEY_RATE: &str = "rate_mm_per_s";
/// Project extension: which experiment (`indentation`, the default, or `compression`).
const KEY_GEOMETRY: &str = "geometry";
const KEY_CAPSULE: &str = "capsule_radius_mm";
const KEY_PRESTRETCH: &str = "prestretch";
const GEOMETRY_INDENTATION: &str = "indentation";
const GEOMETRY_COMPRESSION: &str = "compression";
/// Keys the writer takes from the typed fields, in the order it writes them.
const TYPED_KEYS: [&str; 8] =
    [KEY_VERSION, KEY_GEOMETRY, KEY_CAPSULE, KEY_PRESTRETCH, KEY_PROBE, KEY_CLAMP, KEY_SAMPLE, KEY_RATE];

/// The experiment a recording comes from (`# geometry:`, a project
/// extension of the shared format; absent means indentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rig {
    /// Probe indentation of a clamped membrane (the shared format): the
    /// radii are in [`Recording::probe_radius_mm`] and
    /// [`Recording::clamp_radius_mm`].
    Indentation,
    /// A liquid-filled capsule between parallel plates (seed 001):
    /// `displacement_mm` is the total plate approach (the reduction of the
    /// gap from first contact, `2 r0 λs α`) and `force_N` the force on one
    /// plate. The probe and clamp radii do not apply (0).
    Compression {
        /// Radius `r0` of the stress-free capsule.
        capsule_radius_mm: f64,
        /// Pre-inflation stretch `λs` (1: stress free at first contact).
        prestretch: f64,
    },
}

/// One force–displacement recording (format v1).
///
/// The typed fields are the truth for the keys they cover: the writer takes
/// `keyhole-recording`, `probe_radius_mm`, `clamp_radius_mm`, `sample` and
/// `rate_mm_per_s` from them, and every other metadata entry from
/// [`metadata`](Recording::metadata).
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// Every `# key: value` line in file order, unknown keys included.
    pub metadata: Vec<(String, String)>,
    pub probe_radius_mm: f64,
    pub clamp_radius_mm: f64,
    pub sample: Option<String>,
    pub rate_mm_per_s: Option<f64>,
    pub time_s: Option<Vec<f64>>,
    pub displacement_mm: Vec<f64>,
    pub force_n: Vec<f64>,
    pub cycle: Option<Vec<u32>>,
    /// Which experiment (indentation unless `# geometry: compression`).
    pub rig: Rig,
    /// Things the reader ignored but a user may want to know (unknown columns).
    pub warnings: Vec<String>,
}

/// Why a recording could not be read or written. Every message names the
/// file, and the line and column where they apply.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}: not a keyhole recording: {reason}")]
    NotARecording { file: String, reason: String },
    #[error("{file}:{line}: unsupported keyhole-recording version `{version}` (this reader knows version 1)")]
    UnsupportedVersion { file: String, line: usize, version: String },
    #[error("{file}: missing required metadata line `# {key}: ...`")]
    MissingKey { file: String, key: String },
    #[error("{file}:{line}: missing required column `{column}` (header: {header})")]
    MissingColumn { file: String, line: usize, column: String, header: String },
    #[error("{file}:{line}: columns `{first}` and `{second}` both mean `{column}`")]
    DuplicateColumn { file: String, line: usize, column: String, first: String, second: String },
    #[error("{file}:{line}: {field}: not a number: `{value}`")]
    NotNumeric { file: String, line: usize, field: String, value: String },
    #[error("{file}:{line}: {field}: not a finite number: `{value}`")]
    NotFinite { file: String, line: usize, field: String, value: String },
    #[error("{file}:{line}: key `{key}`: a radius must be positive, got {value}")]
    NegativeRadius { file: String, line: usize, key: String, value: f64 },
    #[error("{file}:{line}: probe_radius_mm ({probe}) must be smaller than clamp_radius_mm ({clamp})")]
    ProbeNotSmallerThanClamp { file: String, line: usize, probe: f64, clamp: f64 },
    #[error("{file}:{line}: column `{column}`: time decreases from {previous} to {value}")]
    DecreasingTime { file: String, line: usize, column: String, previous: f64, value: f64 },
    #[error("{file}:{line}: column `{column}`: a cycle must be an integer >= 1, got `{value}`")]
    BadCycle { file: String, line: usize, column: String, value: String },
    #[error("{file}:{line}: row has {found} cells but the header has {expected}")]
    BadRow { file: String, line: usize, expected: usize, found: usize },
    #[error("{file}: only {rows} data rows; a recording needs at least 3")]
    TooFewRows { file: String, rows: usize },
    #[error("{file}:{line}: malformed CSV: {message}")]
    Malformed { file: String, line: usize, message: String },
    #[error("{file}: column `{column}` has {len} values but displacement_mm has {expected}")]
    ColumnLengthMismatch { file: String, column: String, len: usize, expected: usize },
    #[error("{}: cannot write: {source}", path.display())]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: file exists; refusing to overwrite it", path.display())]
    WouldOverwrite { path: PathBuf },
    #[error("{file}:{line}: key `geometry`: unknown geometry `{value}` (known: indentation, compression)")]
    UnknownGeometry { file: String, line: usize, value: String },
    #[error("{file}:{line}: key `prestretch`: a pre-inflation stretch must lie in [1, 3), got {value}")]
    BadPrestretch { file: String, line: usize, value: f64 },
    #[error("{file}:{line}: column `{column}`: plate approach {value} mm is not less than the capsule's diameter {diameter} mm")]
    ApproachBeyondDiameter { file: String, line: usize, column: String, value: f64, diameter: f64 },
}

impl Recording {
    /// Reads and validates the recording at `path`.
    pub fn read(path: &Path) -> Result<Recording, RecordingError> {
        let name = path.display().to_string();
        let bytes = fs::read(path).map_err(|source| RecordingError::Io { path: path.to_path_buf(), source })?;
        // A binary file is "not a recording", not an I/O failure.
        let text = String::from_utf8(bytes).map_err(|_| RecordingError::NotARecording {
            file: name.clone(),
            reason: "the file is not UTF-8 text".into(),
        })?;
        Recording::parse(&text, &name)
    }

    /// Parses and validates a recording held in `text`; `source_name` names
    /// it in error messages and warnings.
    pub fn parse(text: &str, source_name: &str) -> Result<Recording, RecordingError> {
        let file = source_name;
        // Spreadsheet exports often start with a byte-order mark.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let preamble = scan_preamble(text);
        check_is_recording(text, &preamble, file)?;
        let header = preamble.header.ok_or_else(|| RecordingError::NotARecording {
            file: file.to_string(),
            reason: "no header row after the metadata lines".into(),
        })?;
        let rig = read_rig(&preamble.metadata, file)?;
        let (probe_radius_mm, clamp_radius_mm) = match rig {
            Rig::Indentation => read_radii(&preamble.metadata, file)?,
            Rig::Compression { .. } => (0.0, 0.0),
        };
        let rate_mm_per_s = optional_number(&preamble.metadata, KEY_RATE, file)?;
        let sample = find_meta(&preamble.metadata, KEY_SAMPLE).map(|m| m.value.clone());
        let max_displacement = match rig {
            Rig::Indentation => None,
            Rig::Compression { capsule_radius_mm, prestretch } => Some(2.0 * capsule_radius_mm * prestretch),
        };
        let mut columns = read_columns(&text[header.offset..], header.line, file, max_displacement)?;
        if matches!(rig, Rig::Compression { .. }) {
            for key in [KEY_PROBE, KEY_CLAMP] {
                if let Some(m) = find_meta(&preamble.metadata, key) {
                    columns.warnings.push(format!(
                        "{file}:{}: key `{}` ignored: a compression recording has no probe or clamp",
                        m.line, m.key
                    ));
                }
            }
        }
        Ok(Recording {
            metadata: preamble.metadata.into_iter().map(|m| (m.key, m.value)).collect(),
            probe_radius_mm,
            clamp_radius_mm,
            sample,
            rate_mm_per_s,
            time_s: columns.time,
            displacement_mm: columns.displacement,
            force_n: columns.force,
            cycle: columns.cycle,
            rig,
            warnings: columns.warnings,
        })
    }

    /// New compression recording (`# geometry: compression`): capsule radius
    /// `r0` (mm), pre-inflation `λs`, total plate approach (mm) and plate
    /// force (N).
    pub fn new_compression(
        capsule_radius_mm: f64,
        prestretch: f64,
        approach_mm: Vec<f64>,
        force_n: Vec<f64>,
    ) -> Recording {
        let mut rec = Recording::new(0.0, 0.0, approach_mm, force_n);
        rec.metadata = vec![
            (KEY_VERSION.to_string(), FORMAT_VERSION.to_string()),
            (KEY_GEOMETRY.to_string(), GEOMETRY_COMPRESSION.to_string()),
            (KEY_CAPSULE.to_string(), format_float(capsule_radius_mm)),
            (KEY_PRESTRETCH.to_string(), format_float(prestretch)),
        ];
        rec.rig = Rig::Compression { capsule_radius_mm, prestretch };
        rec
    }

    /// For a compression recording, the dimensionless approach of each row,
    /// `α = d/(2 r0 λs)`; `None` for indentation.
    pub fn approach(&self) -> Option<Vec<f64>> {
        match self.rig {
            Rig::Indentation => None,
            Rig::Compression { capsule_radius_mm, prestretch } => {
                Some(self.displacement_mm.iter().map(|d| d / (2.0 * capsule_radius_mm * prestretch)).collect())
            }
        }
    }

    /// Number of data rows.
    pub fn len(&self) -> usize {
        self.displacement_mm.len()
    }

    pub fn is_empty(&self) -> bool {
        self.displacement_mm.is_empty()
    }

    /// The value of the first metadata entry whose key matches `key`
    /// (ignoring case and surrounding spaces).
    pub fn meta(&self, key: &str) -> Option<&str> {
        self.metadata.iter().find(|(k, _)| same_key(k, key)).map(|(_, v)| v.as_str())
    }

    /// Replaces the value of the first entry matching `key`, or appends one.
    /// For a key with a typed field the field follows too: `sample` always,
    /// the numeric keys when `value` parses as a number (the writer takes
    /// those keys from the fields, so an unparsable value is not written).
    pub fn set_meta(&mut self, key: &str, value: impl Into<String>) {
        let value = value.into();
        self.sync_typed_field(key, &value);
        match self.metadata.iter_mut().find(|(k, _)| same_key(k, key)) {
            Some(entry) => entry.1 = value,
            None => self.metadata.push((key.trim().to_string(), value)),
        }
    }

    /// New recording with required metadata (keyhole-recording: 1,
    /// probe/clamp radii) and columns.
    pub fn new(probe_radius_mm: f64, clamp_radius_mm: f64, displacement_mm: Vec<f64>, force_n: Vec<f64>) -> Recording {
        Recording {
            metadata: vec![
                (KEY_VERSION.to_string(), FORMAT_VERSION.to_string()),
                (KEY_PROBE.to_string(), format_float(probe_radius_mm)),
                (KEY_CLAMP.to_string(), format_float(clamp_radius_mm)),
            ],
            probe_radius_mm,
            clamp_radius_mm,
            sample: None,
            rate_mm_per_s: None,
            time_s: None,
            displacement_mm,
            force_n,
            cycle: None,
            rig: Rig::Indentation,
            warnings: Vec::new(),
        }
    }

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
        super::atomic::write_new_file(path, text.as_bytes(), overwrite).map_err(|e| match e {
            WriteError::Exists => RecordingError::WouldOverwrite { path: path.to_path_buf() },
            WriteError::Io(source) => RecordingError::Write { path: path.to_path_buf(), source },
        })
    }

    fn sync_typed_field(&mut self, key: &str, value: &str) {
        let number = value.trim().parse::<f64>().ok();
        if same_key(key, KEY_SAMPLE) {
            self.sample = Some(value.to_string());
        } else if same_key(key, KEY_PROBE) {
            self.probe_radius_mm = number.unwrap_or(self.probe_radius_mm);
        } else if same_key(key, KEY_CLAMP) {
            self.clamp_radius_mm = number.unwrap_or(self.clamp_radius_mm);
        } else if same_key(key, KEY_RATE) {
            self.rate_mm_per_s = number.or(self.rate_mm_per_s);
        } else if let Rig::Compression { capsule_radius_mm, prestretch } = &mut self.rig {
            if same_key(key, KEY_CAPSULE) {
                *capsule_radius_mm = number.unwrap_or(*capsule_radius_mm);
            } else if same_key(key, KEY_PRESTRETCH) {
                *prestretch = number.unwrap_or(*prestretch);
            }
        }
    }

    /// Metadata in writing order: typed keys from the fields, then the rest
    /// of `metadata` in its own order.
    fn ordered_metadata(&self) -> Vec<(String, String)> {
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

    fn header_names(&self) -> Vec<&'static str> {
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
    fn row_cells(&self, row: usize) -> Vec<String> {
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

    /// Lengths of the columns other than displacement, by canonical name.
    fn other_column_lengths(&self) -> Vec<(&'static str, usize)> {
        let mut lengths = vec![(Column::Force.canonical(), self.force_n.len())];
        if let Some(time) = &self.time_s {
            lengths.push((Column::Time.canonical(), time.len()));
        }
        if let Some(cycle) = &self.cycle {
            lengths.push((Column::Cycle.canonical(), cycle.len()));
        }
        lengths
    }

    fn common_row_count(&self) -> usize {
        self.other_column_lengths().into_iter().map(|(_, len)| len).fold(self.displacement_mm.len(), usize::min)
    }

    fn check_column_lengths(&self, file: &str) -> Result<(), RecordingError> {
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

// ---------------------------------------------------------------------------
// Reading: the preamble (metadata lines before the header row)
// ---------------------------------------------------------------------------

/// A `# key: value` line, with its line number for error messages.
struct MetaLine {
    key: String,
    value: String,
    line: usize,
}

/// Where the header row starts in the text.
struct HeaderPos {
    offset: usize,
    line: usize,
}

struct Preamble {
    metadata: Vec<MetaLine>,
    header: Option<HeaderPos>,
}

/// Collects the metadata lines and finds the header row: the first line that
/// is neither blank nor a `#` line. `#` lines without a colon are comments.
fn scan_preamble(text: &str) -> Preamble {
    let mut metadata = Vec::new();
    let mut offset = 0;
    for (index, raw) in text.split_inclusive('\n').enumerate() {
        let line = index + 1;
        let trimmed = raw.trim();
        if let Some(comment) = trimmed.strip_prefix('#') {
            // Split at the first colon only: values may contain colons.
            if let Some((key, value)) = comment.split_once(':') {
                metadata.push(MetaLine { key: key.trim().to_string(), value: value.trim().to_string(), line });
            }
        } else if !trimmed.is_empty() {
            return Preamble { metadata, header: Some(HeaderPos { offset, line }) };
        }
        offset += raw.len();
    }
    Preamble { metadata, header: None }
}

/// Rejects text that is not a v1 recording at all: empty text, a profile
/// file, a missing or different format version.
fn check_is_recording(text: &str, preamble: &Preamble, file: &str) -> Result<(), RecordingError> {
    let not_a_recording =
        |reason: &str| RecordingError::NotARecording { file: file.to_string(), reason: reason.to_string() };
    if text.trim().is_empty() {
        return Err(not_a_recording("the file is empty"));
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
            version: version.value.clone(),
        });
    }
    Ok(())
}

fn find_meta<'a>(metadata: &'a [MetaLine], key: &str) -> Option<&'a MetaLine> {
    metadata.iter().find(|m| same_key(&m.key, key))
}

fn same_key(a: &str, b: &str) -> bool {
    a.trim().eq_ignore_ascii_case(b.trim())
}

/// The experiment: `# geometry:` absent or `indentation`, or `compression`
/// with a positive `capsule_radius_mm` and an optional `prestretch` in [1, 3).
fn read_rig(metadata: &[MetaLine], file: &str) -> Result<Rig, RecordingError> {
    let Some(entry) = find_meta(metadata, KEY_GEOMETRY) else { return Ok(Rig::Indentation) };
    let value = entry.value.trim().to_ascii_lowercase();
    if value == GEOMETRY_INDENTATION {
        return Ok(Rig::Indentation);
    }
    if value != GEOMETRY_COMPRESSION {
        return Err(RecordingError::UnknownGeometry {
            file: file.to_string(),
            line: entry.line,
            value: entry.value.clone(),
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

/// The probe and clamp radii: present, finite, positive, probe < clamp.
fn read_radii(metadata: &[MetaLine], file: &str) -> Result<(f64, f64), RecordingError> {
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
fn positive_radius(metadata: &[MetaLine], key: &str, file: &str) -> Result<(f64, usize), RecordingError> {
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
fn optional_number(metadata: &[MetaLine], key: &str, file: &str) -> Result<Option<f64>, RecordingError> {
    find_meta(metadata, key)
        .map(|entry| parse_finite(&entry.value, file, entry.line, &key_field(&entry.key)))
        .transpose()
}

fn key_field(key: &str) -> String {
    format!("key `{key}`")
}

fn column_field(name: &str) -> String {
    format!("column `{name}`")
}

/// Parses a finite f64. Rust's parser accepts `nan`, `inf` and `infinity`,
/// so those reach the finiteness check and are reported as such.
fn parse_finite(value: &str, file: &str, line: usize, field: &str) -> Result<f64, RecordingError> {
    let number = value.trim().parse::<f64>().map_err(|_| RecordingError::NotNumeric {
        file: file.to_string(),
        line,
        field: field.to_string(),
        value: value.to_string(),
    })?;
    if !number.is_finite() {
        return Err(RecordingError::NotFinite {
            file: file.to_string(),
            line,
            field: field.to_string(),
            value: value.to_string(),
        });
    }
    Ok(number)
}

// ---------------------------------------------------------------------------
// Reading: the header row and the data rows
// ---------------------------------------------------------------------------

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Column {
    Time,
    Displacement,
    Force,
    Cycle,
}

impl Column {
    fn canonical(self) -> &'static str {
        match self {
            Column::Time => "time_s",
            Column::Displacement => "displacement_mm",
            Column::Force => "force_N",
            Column::Cycle => "cycle",
        }
    }

    /// Recognises a header cell. Case and all whitespace are ignored, so
    /// `Load (N)`, `load(n)` and ` FORCE_N ` all match; the aliases are the
    /// headers test machines commonly export.
    fn from_header(name: &str) -> Option<Column> {
        let normalised: String = name.chars().filter(|c| !c.is_whitespace()).flat_map(char::to_lowercase).collect();
        match normalised.as_str() {
            "time_s" | "time(s)" => Some(Column::Time),
            "displacement_mm" | "displacement(mm)" | "extension(mm)" => Some(Column::Displacement),
            "force_n" | "force(n)" | "load(n)" => Some(Column::Force),
            "cycle" => Some(Column::Cycle),
            _ => None,
        }
    }
}

/// What each header cell means, with the header text kept for messages.
struct Layout {
    roles: Vec<Option<Column>>,
    names: Vec<String>,
    line: usize,
}

impl Layout {
    /// The header text as written, for naming the column in messages.
    fn name_of(&self, column: Column) -> String {
        self.roles
            .iter()
            .position(|&role| role == Some(column))
            .map_or_else(|| column.canonical().to_string(), |i| self.names[i].clone())
    }
}

/// The data columns as read.
#[derive(Default)]
struct Columns {
    time: Option<Vec<f64>>,
    displacement: Vec<f64>,
    force: Vec<f64>,
    cycle: Option<Vec<u32>>,
    warnings: Vec<String>,
}

/// Reads the header row and the data rows. `data` starts at the header row,
/// which is line `header_line` of the file.
/// `max_displacement`: displacements must stay below it (a compression
/// recording's capsule diameter).
fn read_columns(
    data: &str,
    header_line: usize,
    file: &str,
    max_displacement: Option<f64>,
) -> Result<Columns, RecordingError> {
    // Flexible so that we report wrong cell counts ourselves, with the line;
    // `#` lines among the rows are comments, as in the preamble.
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(data.as_bytes());
    let lines = LineIndex::new(data, header_line);
    let mut records = reader.records();
    let header = match records.next() {
        Some(record) => record.map_err(|e| csv_error(e, &lines, file))?,
        None => return Err(RecordingError::NotARecording { file: file.to_string(), reason: "no header row".into() }),
    };
    let layout = read_layout(&header, header_line, file)?;
    let mut columns = Columns {
        time: layout.roles.contains(&Some(Column::Time)).then(Vec::new),
        cycle: layout.roles.contains(&Some(Column::Cycle)).then(Vec::new),
        warnings: unknown_column_warnings(&layout, file),
        ..Columns::default()
    };
    for record in records {
        let record = record.map_err(|e| csv_error(e, &lines, file))?;
        let line = lines.line_of(record.position());
        // A whitespace-only line reads as one empty cell: a blank line.
        if record.len() == 1 && record[0].is_empty() {
            continue;
        }
        read_row(&record, line, &layout, file, &mut columns)?;
        if let (Some(max), Some(&d)) = (max_displacement, columns.displacement.last()) {
            if d >= max {
                return Err(RecordingError::ApproachBeyondDiameter {
                    file: file.to_string(),
                    line,
                    column: layout.name_of(Column::Displacement),
                    value: d,
                    diameter: max,
                });
            }
        }
    }
    if columns.displacement.len() < MIN_ROWS {
        return Err(RecordingError::TooFewRows { file: file.to_string(), rows: columns.displacement.len() });
    }
    Ok(columns)
}

/// Maps each header cell to its column and checks the required ones exist.
fn read_layout(header: &csv::StringRecord, line: usize, file: &str) -> Result<Layout, RecordingError> {
    let names: Vec<String> = header.iter().map(str::to_string).collect();
    let roles: Vec<Option<Column>> = names.iter().map(|n| Column::from_header(n)).collect();
    // Two cells meaning the same column would make the data ambiguous.
    for (i, role) in roles.iter().enumerate() {
        if let Some(j) = role.and_then(|r| roles[..i].iter().position(|&o| o == Some(r))) {
            return Err(RecordingError::DuplicateColumn {
                file: file.to_string(),
                line,
                column: roles[i].map_or("", Column::canonical).to_string(),
                first: names[j].clone(),
                second: names[i].clone(),
            });
        }
    }
    for required in [Column::Displacement, Column::Force] {
        if !roles.contains(&Some(required)) {
            return Err(RecordingError::MissingColumn {
                file: file.to_string(),
                line,
                column: required.canonical().to_string(),
                header: names.join(","),
            });
        }
    }
    Ok(Layout { roles, names, line })
}

fn unknown_column_warnings(layout: &Layout, file: &str) -> Vec<String> {
    layout
        .roles
        .iter()
        .zip(&layout.names)
        .filter(|(role, _)| role.is_none())
        .map(|(_, name)| format!("{file}:{}: unknown column `{name}` ignored", layout.line))
        .collect()
}

/// Parses one data row into `columns`, checking cell count, numbers,
/// cycles and that time does not go backwards.
fn read_row(
    record: &csv::StringRecord,
    line: usize,
    layout: &Layout,
    file: &str,
    columns: &mut Columns,
) -> Result<(), RecordingError> {
    if record.len() != layout.roles.len() {
        return Err(RecordingError::BadRow {
            file: file.to_string(),
            line,
            expected: layout.roles.len(),
            found: record.len(),
        });
    }
    for ((cell, role), name) in record.iter().zip(&layout.roles).zip(&layout.names) {
        let Some(role) = role else { continue };
        match role {
            Column::Cycle => push_cycle(columns, parse_cycle(cell, file, line, name)?),
            Column::Time => {
                let time = parse_finite(cell, file, line, &column_field(name))?;
                check_time_order(columns, time, file, line, layout)?;
                columns.time.get_or_insert_with(Vec::new).push(time);
            }
            Column::Displacement => columns.displacement.push(parse_finite(cell, file, line, &column_field(name))?),
            Column::Force => columns.force.push(parse_finite(cell, file, line, &column_field(name))?),
        }
    }
    Ok(())
}

fn push_cycle(columns: &mut Columns, cycle: u32) {
    columns.cycle.get_or_insert_with(Vec::new).push(cycle);
}

/// Holds keep time equal; only a step backwards is an error.
fn check_time_order(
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
fn parse_cycle(cell: &str, file: &str, line: usize, name: &str) -> Result<u32, RecordingError> {
    match cell.trim().parse::<u32>() {
        Ok(cycle) if cycle >= 1 => Ok(cycle),
        _ => Err(RecordingError::BadCycle {
            file: file.to_string(),
            line,
            column: name.to_string(),
            value: cell.to_string(),
        }),
    }
}

/// Maps byte offsets in the data part to line numbers of the original file.
/// We count lines ourselves: the csv reader's own line numbers drift on
/// blank lines and CRLF endings, but its byte offsets are reliable.
struct LineIndex<'a> {
    data: &'a str,
    newlines: Vec<usize>,
    header_line: usize,
}

impl<'a> LineIndex<'a> {
    fn new(data: &'a str, header_line: usize) -> LineIndex<'a> {
        let newlines = data.match_indices('\n').map(|(i, _)| i).collect();
        LineIndex { data, newlines, header_line }
    }

    /// The file line on which the record at `position` starts. The csv
    /// reader may place a record's offset before the blank lines or the
    /// `\n` of a CRLF that precede it, so skip whitespace to its first cell.
    fn line_of(&self, position: Option<&csv::Position>) -> usize {
        let byte = position.and_then(|p| usize::try_from(p.byte()).ok()).unwrap_or(0);
        let start = self
            .data
            .get(byte..)
            .and_then(|rest| rest.find(|c: char| !c.is_whitespace()))
            .map_or(byte, |skip| byte + skip);
        let line_within = self.newlines.partition_point(|&nl| nl < start);
        self.header_line.saturating_add(line_within)
    }
}

fn csv_error(error: csv::Error, lines: &LineIndex, file: &str) -> RecordingError {
    RecordingError::Malformed {
        file: file.to_string(),
        line: lines.line_of(error.position()),
        message: error.to_string(),
    }
}

// ---------------------------------------------------------------------------
// Writing
// ---------------------------------------------------------------------------

/// Shortest round-trip text of `value`. `{}` never uses an exponent, so tiny
/// or huge values would print hundreds of digits; those use `{:e}`, which
/// round-trips just as exactly.
fn format_float(value: f64) -> String {
    let magnitude = value.abs();
    if magnitude != 0.0 && !(1e-5..1e16).contains(&magnitude) {
        format!("{value:e}")
    } else {
        format!("{value}")
    }
}

/// A metadata value must stay on its line.
fn one_line(text: &str) -> String {
    text.replace(['\r', '\n'], " ")
}

/// A key must stay on its line and must not contain the key/value colon.
fn clean_key(key: &str) -> String {
    one_line(key).replace(':', "_")
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEAD: &str = "# keyhole-recording: 1\n# probe_radius_mm: 2.25\n# clamp_radius_mm: 22.35\n";

    /// A valid recording text with the given header and rows after `HEAD`.
    fn text_with(header: &str, rows: &[&str]) -> String {
        format!("{HEAD}{header}\n{}\n", rows.join("\n"))
    }

    fn parse_err(text: &str) -> RecordingError {
        Recording::parse(text, "t.csv").expect_err("expected a parse error")
    }

    fn three_rows() -> [&'static str; 3] {
        ["0.0,0.0", "0.5,0.1", "1.0,0.3"]
    }

    #[test]
    fn parses_metadata_in_order_with_unknown_keys_and_comments() {
        let text = "# keyhole-recording: 1\n# a plain comment\n# sample: cap2\n\
                    # probe_radius_mm: 2.25\n# clamp_radius_mm: 22.35\n# rate_mm_per_s: 1.0\n\
                    # model: w = mu: x\n#\ndisplacement_mm,force_N\n0,0\n1,1\n2,4\n";
        let rec = Recording::parse(text, "t.csv").unwrap();
        let keys: Vec<&str> = rec.metadata.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(
            keys,
            ["keyhole-recording", "sample", "probe_radius_mm", "clamp_radius_mm", "rate_mm_per_s", "model"]
        );
        assert_eq!(rec.meta("model"), Some("w = mu: x"));
        assert_eq!(rec.sample.as_deref(), Some("cap2"));
        assert_eq!(rec.rate_mm_per_s, Some(1.0));
        assert_eq!((rec.probe_radius_mm, rec.clamp_radius_mm), (2.25, 22.35));
        assert_eq!(rec.force_n, [0.0, 1.0, 4.0]);
        assert!(rec.warnings.is_empty());
    }

    #[test]
    fn metadata_keys_are_trimmed_and_case_insensitive() {
        let text = "#  Keyhole-Recording : 1\n# PROBE_RADIUS_MM:2\n# Clamp_Radius_mm: 20\n\
                    displacement_mm,force_N\n0,0\n1,1\n2,4\n";
        let rec = Recording::parse(text, "t.csv").unwrap();
        assert_eq!(rec.probe_radius_mm, 2.0);
        assert_eq!(rec.meta("probe_radius_mm"), Some("2"));
        assert_eq!(rec.metadata[1].0, "PROBE_RADIUS_MM", "original key kept");
    }

    #[test]
    fn missing_required_key_is_an_error() {
        for key in [KEY_VERSION, KEY_PROBE, KEY_CLAMP] {
            let head: String = HEAD.lines().filter(|l| !l.contains(key)).map(|l| format!("{l}\n")).collect();
            let text = format!("{head}displacement_mm,force_N\n0,0\n1,1\n2,2\n");
            match parse_err(&text) {
                RecordingError::MissingKey { key: k, .. } => assert_eq!(k, key),
                other => panic!("{key}: {other}"),
            }
        }
    }

    #[test]
    fn missing_required_column_is_an_error() {
        let err = parse_err(&text_with("time_s,force_N", &three_rows()));
        assert!(matches!(&err, RecordingError::MissingColumn { column, line: 4, .. } if column == "displacement_mm"));
        assert!(err.to_string().starts_with("t.csv:4: missing required column `displacement_mm`"));
        let err = parse_err(&text_with("displacement_mm,time_s", &three_rows()));
        assert!(matches!(&err, RecordingError::MissingColumn { column, .. } if column == "force_N"));
    }

    #[test]
    fn non_numeric_cell_names_file_line_and_column() {
        let err = parse_err(&text_with("displacement_mm,force_N", &["0,0", "1,abc", "2,2"]));
        assert!(matches!(err, RecordingError::NotNumeric { line: 6, .. }));
        assert_eq!(err.to_string(), "t.csv:6: column `force_N`: not a number: `abc`");
        let err = parse_err(&text_with("displacement_mm,force_N", &["0,0", ",1", "2,2"]));
        assert!(matches!(err, RecordingError::NotNumeric { .. }), "empty cell");
    }

    #[test]
    fn nan_and_infinite_values_are_errors() {
        for bad in ["nan", "NaN", "inf", "-inf", "infinity", "1e999"] {
            let err = parse_err(&text_with("displacement_mm,force_N", &["0,0", &format!("{bad},1"), "2,2"]));
            assert!(matches!(err, RecordingError::NotFinite { line: 6, .. }), "{bad}: {err}");
            assert!(err.to_string().contains("column `displacement_mm`"));
        }
        let text = HEAD.replace("2.25", "nan") + "displacement_mm,force_N\n0,0\n1,1\n2,2\n";
        assert!(matches!(parse_err(&text), RecordingError::NotFinite { line: 2, .. }));
    }

    #[test]
    fn negative_or_zero_radius_is_an_error() {
        for bad in ["-2.25", "0", "-0"] {
            let text = HEAD.replace("2.25", bad) + "displacement_mm,force_N\n0,0\n1,1\n2,2\n";
            let err = parse_err(&text);
            assert!(matches!(&err, RecordingError::NegativeRadius { line: 2, key, .. } if key == KEY_PROBE), "{bad}");
        }
        let text = HEAD.replace("22.35", "-1") + "displacement_mm,force_N\n0,0\n1,1\n2,2\n";
        assert!(matches!(parse_err(&text), RecordingError::NegativeRadius { line: 3, .. }));
    }

    #[test]
    fn probe_must_be_smaller_than_clamp() {
        for clamp in ["2.25", "1"] {
            let text = HEAD.replace("22.35", clamp) + "displacement_mm,force_N\n0,0\n1,1\n2,2\n";
            let err = parse_err(&text);
            assert!(matches!(err, RecordingError::ProbeNotSmallerThanClamp { .. }), "{clamp}: {err}");
            assert!(err.to_string().starts_with("t.csv:2:"));
        }
    }

    #[test]
    fn decreasing_time_is_an_error_but_holds_are_fine() {
        let rec = Recording::parse(
            &text_with("time_s,displacement_mm,force_N", &["0,0,0", "1,1,1", "1,1,0.9", "2,0,0"]),
            "t.csv",
        )
        .unwrap();
        assert_eq!(rec.time_s, Some(vec![0.0, 1.0, 1.0, 2.0]));
        let err = parse_err(&text_with("time_s,displacement_mm,force_N", &["0,0,0", "1,1,1", "0.5,1,1"]));
        assert!(matches!(err, RecordingError::DecreasingTime { line: 7, .. }), "{err}");
        assert!(err.to_string().contains("column `time_s`"));
    }

    #[test]
    fn fewer_than_three_rows_is_an_error() {
        let err = parse_err(&text_with("displacement_mm,force_N", &["0,0", "1,1"]));
        assert!(matches!(err, RecordingError::TooFewRows { rows: 2, .. }));
        let err = parse_err(&format!("{HEAD}displacement_mm,force_N\n"));
        assert!(matches!(err, RecordingError::TooFewRows { rows: 0, .. }));
        assert_eq!(Recording::parse(&text_with("displacement_mm,force_N", &three_rows()), "t.csv").unwrap().len(), 3);
    }

    #[test]
    fn unknown_columns_are_ignored_with_a_warning() {
        let rec = Recording::parse(&text_with("displacement_mm,strain,force_N", &["0,9,0", "1,9,1", "2,x,4"]), "t.csv")
            .unwrap();
        assert_eq!(rec.force_n, [0.0, 1.0, 4.0]);
        assert_eq!(rec.warnings.len(), 1);
        assert!(rec.warnings[0].contains("`strain`"), "{:?}", rec.warnings);
        assert!(rec.warnings[0].starts_with("t.csv:4:"));
    }

    #[test]
    fn column_order_is_free() {
        let rec = Recording::parse(
            &text_with("cycle,force_N,time_s,displacement_mm", &["1,0.0,0,0", "1,0.5,1,1", "2,0.2,2,0.5"]),
            "t.csv",
        )
        .unwrap();
        assert_eq!(rec.displacement_mm, [0.0, 1.0, 0.5]);
        assert_eq!(rec.force_n, [0.0, 0.5, 0.2]);
        assert_eq!(rec.time_s, Some(vec![0.0, 1.0, 2.0]));
        assert_eq!(rec.cycle, Some(vec![1, 1, 2]));
    }

    #[test]
    fn header_matching_ignores_case_and_spaces_and_accepts_aliases() {
        for header in [
            " DISPLACEMENT_MM , Force_n ",
            "Extension (mm),Load (N)",
            "displacement (mm),force (N)",
            "\"Extension (mm)\",\"LOAD (N)\"",
        ] {
            let rec = Recording::parse(&text_with(header, &three_rows()), "t.csv")
                .unwrap_or_else(|e| panic!("{header}: {e}"));
            assert_eq!(rec.force_n, [0.0, 0.1, 0.3], "{header}");
            assert!(rec.warnings.is_empty(), "{header}");
        }
        for header in ["Time (s),Extension (mm),Load (N)", "time (s),displacement_mm,force_N"] {
            let rec = Recording::parse(&text_with(header, &["0,0,0", "1,1,1", "2,2,2"]), "t.csv").unwrap();
            assert_eq!(rec.time_s, Some(vec![0.0, 1.0, 2.0]), "{header}");
        }
    }

    #[test]
    fn duplicate_column_is_an_error() {
        let err = parse_err(&text_with("displacement_mm,force_N,Load (N)", &["0,0,0", "1,1,1", "2,2,2"]));
        assert!(matches!(err, RecordingError::DuplicateColumn { .. }), "{err}");
    }

    #[test]
    fn cycle_must_be_an_integer_from_one() {
        for bad in ["0", "-1", "1.5", "abc", ""] {
            let err =
                parse_err(&text_with("displacement_mm,force_N,cycle", &["0,0,1", &format!("1,1,{bad}"), "2,2,2"]));
            assert!(matches!(err, RecordingError::BadCycle { line: 6, .. }), "{bad}: {err}");
            assert!(err.to_string().contains("column `cycle`"));
        }
    }

    #[test]
    fn blank_lines_after_header_are_skipped_and_lines_stay_true() {
        let text = format!("{HEAD}displacement_mm,force_N\n\n0,0\n   \n1,1\n\n2,2\n\n");
        assert_eq!(Recording::parse(&text, "t.csv").unwrap().len(), 3);
        // Line 9 is `1,x`: header on 4, then blank, `0,0`, spaces, blank.
        let text = format!("{HEAD}displacement_mm,force_N\n\n0,0\n   \n\n1,x\n");
        assert_eq!(parse_err(&text).to_string(), "t.csv:9: column `force_N`: not a number: `x`");
        let text = format!("{HEAD}displacement_mm,force_N\n0,0\n# a comment\n1,1\n2,x\n");
        assert!(parse_err(&text).to_string().starts_with("t.csv:8:"));
    }

    #[test]
    fn wrong_cell_count_is_a_bad_row() {
        let err = parse_err(&text_with("displacement_mm,force_N", &["0,0", "1,1,1", "2,2"]));
        assert!(matches!(err, RecordingError::BadRow { line: 6, expected: 2, found: 3, .. }), "{err}");
        let err = parse_err(&text_with("displacement_mm,force_N", &["0,0", "1", "2,2"]));
        assert!(matches!(err, RecordingError::BadRow { found: 1, .. }), "{err}");
    }

    #[test]
    fn other_versions_are_unsupported() {
        let err =
            parse_err(&(HEAD.replace("recording: 1", "recording: 2") + "displacement_mm,force_N\n0,0\n1,1\n2,2\n"));
        assert!(matches!(&err, RecordingError::UnsupportedVersion { line: 1, version, .. } if version == "2"));
    }

    #[test]
    fn profiles_and_empty_files_are_not_recordings() {
        let profile = "# keyhole-profile: 1\n# probe_radius_mm: 2.25\nR_mm,r_mm\n1,2\n";
        let err = parse_err(profile);
        assert!(matches!(err, RecordingError::NotARecording { .. }));
        assert!(err.to_string().contains("profile"), "{err}");
        for empty in ["", "  \n\n", "\u{feff}"] {
            assert!(matches!(parse_err(empty), RecordingError::NotARecording { .. }), "{empty:?}");
        }
        assert!(matches!(parse_err(HEAD), RecordingError::NotARecording { .. }), "no header");
    }

    #[test]
    fn crlf_line_endings_and_byte_order_mark_are_accepted() {
        let text =
            format!("\u{feff}{}", text_with("displacement_mm,force_N", &["0,0", "1,1", "2,x"]).replace('\n', "\r\n"));
        assert!(parse_err(&text).to_string().starts_with("t.csv:7: column `force_N`"));
        let ok = text.replace('x', "2");
        assert_eq!(Recording::parse(&ok, "t.csv").unwrap().force_n, [0.0, 1.0, 2.0]);
    }

    #[test]
    fn bad_optional_rate_is_an_error() {
        let text = format!("{HEAD}# rate_mm_per_s: fast\ndisplacement_mm,force_N\n0,0\n1,1\n2,2\n");
        assert_eq!(parse_err(&text).to_string(), "t.csv:4: key `rate_mm_per_s`: not a number: `fast`");
    }

    #[test]
    fn garbage_never_panics() {
        let garbage = [
            "\0\0\0",
            ",,,,\n,,,\n",
            "#\n#:\n# :\n:::",
            "\"unterminated\n",
            "# keyhole-recording: 1\n# probe_radius_mm: 1\n# clamp_radius_mm: 2\n\"a\nb\",\"c\n1,2\n",
            "# keyhole-recording: 1\n# probe_radius_mm: 1\n# clamp_radius_mm: 2\ndisplacement_mm,force_N\n\"1\n2\",3\n4,5\n6,7\n",
            "\u{feff}\u{feff}# keyhole-recording: 1",
            "displacement_mm,force_N\n1,2\n3,4\n5,6\n",
            "# keyhole-recording: 1\n# probe_radius_mm: 1e400\n# clamp_radius_mm: 2\n",
            "ÿÿÿ\r\r\r",
        ];
        for text in garbage {
            let result = std::panic::catch_unwind(|| Recording::parse(text, "g.csv"));
            let result = result.unwrap_or_else(|_| panic!("panicked on {text:?}"));
            let err = result.expect_err(text);
            assert!(err.to_string().starts_with("g.csv"), "{err}");
        }
    }

    fn full_recording() -> Recording {
        let mut rec = Recording::new(2.25, 22.35, vec![0.0, 0.1, 1e-300, 1.0 / 3.0], vec![-0.0, 5e20, 0.2, 7.0]);
        rec.time_s = Some(vec![0.0, 0.05, 0.05, 1.0]);
        rec.cycle = Some(vec![1, 1, 2, 2]);
        rec.set_meta("sample", "cap2");
        rec.set_meta("rate_mm_per_s", "2");
        rec.set_meta("operator", "a: b");
        rec
    }

    #[test]
    fn round_trip_keeps_data_and_metadata() {
        let plain = Recording::new(2.25, 22.35, vec![0.5, 1.0, 1.5], vec![0.1, 0.2, 0.3]);
        assert_eq!(Recording::parse(&plain.to_csv_string(), "p.csv").unwrap(), plain);
        let rec = full_recording();
        let back = Recording::parse(&rec.to_csv_string(), "r.csv").unwrap();
        assert_eq!(back, rec);
        assert_eq!(back.displacement_mm[2].to_bits(), 1e-300f64.to_bits());
        assert!(back.force_n[0].is_sign_negative());
    }

    #[test]
    fn writer_puts_typed_keys_first_then_the_rest() {
        let mut rec = full_recording();
        rec.metadata.insert(0, ("note".into(), "first in vec".into()));
        rec.probe_radius_mm = 3.0; // fields win over stale metadata strings
        let text = rec.to_csv_string();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            &lines[..8],
            [
                "# keyhole-recording: 1",
                "# probe_radius_mm: 3",
                "# clamp_radius_mm: 22.35",
                "# sample: cap2",
                "# rate_mm_per_s: 2",
                "# note: first in vec",
                "# operator: a: b",
                "time_s,displacement_mm,force_N,cycle",
            ]
        );
        assert_eq!(lines[9], "0.05,0.1,5e20,1");
    }

    #[test]
    fn set_meta_replaces_or_appends_and_syncs_fields() {
        let mut rec = Recording::new(1.0, 10.0, vec![], vec![]);
        assert!(rec.is_empty());
        rec.set_meta("Probe_Radius_mm", "1.5");
        assert_eq!(rec.probe_radius_mm, 1.5);
        assert_eq!(rec.meta("probe_radius_mm"), Some("1.5"));
        assert_eq!(rec.metadata.len(), 3, "replaced, not appended");
        rec.set_meta("lab", "x");
        assert_eq!(rec.meta("LAB"), Some("x"));
        assert_eq!(rec.metadata.len(), 4);
        assert_eq!(rec.meta("absent"), None);
    }

    #[test]
    fn write_refuses_to_overwrite_and_leaves_no_temp_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.csv");
        let rec = full_recording();
        rec.write(&path, false).unwrap();
        assert_eq!(Recording::read(&path).unwrap(), rec);
        let err = rec.write(&path, false).unwrap_err();
        assert!(matches!(err, RecordingError::WouldOverwrite { .. }));
        assert!(err.to_string().contains("out.csv"));
        let mut changed = rec.clone();
        changed.force_n[3] = 8.0;
        changed.write(&path, true).unwrap();
        assert_eq!(Recording::read(&path).unwrap().force_n[3], 8.0);
        let names: Vec<_> = fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names, ["out.csv"]);
    }

    #[test]
    fn write_refuses_what_the_reader_would_reject() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.csv");
        let short = Recording::new(1.0, 10.0, vec![0.0, 1.0], vec![0.0, 1.0]);
        assert!(matches!(short.write(&path, false), Err(RecordingError::TooFewRows { .. })));
        let mut ragged = Recording::new(1.0, 10.0, vec![0.0, 1.0, 2.0], vec![0.0, 1.0]);
        assert!(matches!(ragged.write(&path, false), Err(RecordingError::ColumnLengthMismatch { .. })));
        ragged.force_n = vec![0.0, f64::NAN, 1.0];
        assert!(matches!(ragged.write(&path, false), Err(RecordingError::NotFinite { .. })));
        assert!(!path.exists());
    }

    #[test]
    fn read_missing_file_names_the_path() {
        let err = Recording::read(Path::new("no/such/file.csv")).unwrap_err();
        assert!(matches!(err, RecordingError::Io { .. }));
        assert!(err.to_string().starts_with("no/such/file.csv: "), "{err}");
    }

    #[test]
    fn reads_reference_cap1() {
        let rec = Recording::read(Path::new("../shared/data/reference-indentation/cap1.csv")).unwrap();
        assert_eq!(rec.len(), 32);
        assert_eq!(rec.displacement_mm[0], 0.5);
        assert_eq!(rec.meta("mu_N_per_mm"), Some("0.174839"));
        assert_eq!(rec.sample.as_deref(), Some("cap1"));
        assert_eq!(rec.time_s, None);
        assert!(rec.warnings.is_empty());
    }

    #[test]
    fn reference_profile_is_not_a_recording() {
        let err = Recording::read(Path::new("../shared/data/reference-indentation/cap1-profile-d6.csv")).unwrap_err();
        assert!(matches!(err, RecordingError::NotARecording { .. }), "{err}");
        assert!(err.to_string().contains("cap1-profile-d6.csv"));
        assert!(err.to_string().contains("profile"));
    }

    const COMPRESSION_HEAD: &str = "# keyhole-recording: 1\n# geometry: compression\n# capsule_radius_mm: 0.0325\n";

    #[test]
    fn compression_recording_reads_without_probe_and_clamp() {
        let text =
            format!("{COMPRESSION_HEAD}# prestretch: 1.05\ndisplacement_mm,force_N\n0.01,1e-4\n0.02,3e-4\n0.03,7e-4\n");
        let rec = Recording::parse(&text, "c.csv").unwrap();
        assert_eq!(rec.rig, Rig::Compression { capsule_radius_mm: 0.0325, prestretch: 1.05 });
        let alpha = rec.approach().unwrap();
        assert!((alpha[1] - 0.02 / (2.0 * 0.0325 * 1.05)).abs() < 1e-15);
        assert!(rec.warnings.is_empty());
        // Prestretch defaults to 1; `indentation` is the shared format.
        let plain = format!("{COMPRESSION_HEAD}displacement_mm,force_N\n0.01,1\n0.02,2\n0.03,3\n");
        assert_eq!(
            Recording::parse(&plain, "c.csv").unwrap().rig,
            Rig::Compression { capsule_radius_mm: 0.0325, prestretch: 1.0 }
        );
        let ind = format!("# geometry: Indentation\n{}", text_with("displacement_mm,force_N", &three_rows()));
        assert_eq!(Recording::parse(&ind, "i.csv").unwrap().rig, Rig::Indentation);
        assert_eq!(Recording::parse(&ind, "i.csv").unwrap().approach(), None);
    }

    #[test]
    fn compression_recording_bad_input_is_named() {
        let rows = "displacement_mm,force_N\n0.01,1\n0.02,2\n0.03,3\n";
        let e = parse_err(&format!("# keyhole-recording: 1\n# geometry: tension\n{rows}"));
        assert!(matches!(e, RecordingError::UnknownGeometry { line: 2, .. }), "{e}");
        assert!(e.to_string().contains("t.csv:2") && e.to_string().contains("tension"), "{e}");
        let e = parse_err(&format!("# keyhole-recording: 1\n# geometry: compression\n{rows}"));
        assert!(matches!(&e, RecordingError::MissingKey { key, .. } if key == "capsule_radius_mm"), "{e}");
        let e = parse_err(&format!("# keyhole-recording: 1\n# geometry: compression\n# capsule_radius_mm: -1\n{rows}"));
        assert!(matches!(e, RecordingError::NegativeRadius { line: 3, .. }), "{e}");
        let e = parse_err(&format!("{COMPRESSION_HEAD}# prestretch: 0.9\n{rows}"));
        assert!(matches!(e, RecordingError::BadPrestretch { line: 4, .. }), "{e}");
        let e = parse_err(&format!("{COMPRESSION_HEAD}# prestretch: lots\n{rows}"));
        assert!(matches!(e, RecordingError::NotNumeric { line: 4, .. }), "{e}");
        // An approach of a whole diameter (0.065 mm) or more is impossible.
        let e = parse_err(&format!("{COMPRESSION_HEAD}displacement_mm,force_N\n0.01,1\n0.065,2\n0.03,3\n"));
        assert!(matches!(e, RecordingError::ApproachBeyondDiameter { line: 6, .. }), "{e}");
        assert!(e.to_string().contains("diameter"), "{e}");
        // The shared format's rules still hold in a compression recording.
        let e = parse_err(&format!("{COMPRESSION_HEAD}displacement_mm,force_N\n0.01,1\n0.02,nan\n0.03,3\n"));
        assert!(matches!(e, RecordingError::NotFinite { line: 6, .. }), "{e}");
        let e = parse_err(&format!("{COMPRESSION_HEAD}force_N\n1\n2\n3\n"));
        assert!(matches!(e, RecordingError::MissingColumn { .. }), "{e}");
        // Probe and clamp keys do not apply: kept, warned about.
        let rec = Recording::parse(&format!("{COMPRESSION_HEAD}# probe_radius_mm: 2\n{rows}"), "t.csv").unwrap();
        assert_eq!(rec.warnings.len(), 1);
        assert!(rec.warnings[0].contains("probe_radius_mm"), "{:?}", rec.warnings);
    }

    #[test]
    fn compression_recording_round_trips() {
        let mut rec = Recording::new_compression(0.0325, 1.02, vec![0.0, 0.01, 0.03], vec![0.0, 1e-4, 9e-4]);
        rec.set_meta("sample", "liu");
        rec.set_meta("prestretch", "1.03");
        assert_eq!(rec.rig, Rig::Compression { capsule_radius_mm: 0.0325, prestretch: 1.03 });
        let text = rec.to_csv_string();
        assert!(
            text.starts_with(
                "# keyhole-recording: 1\n# geometry: compression\n# capsule_radius_mm: 0.0325\n# prestretch: 1.03\n"
            ),
            "{text}"
        );
        assert!(!text.contains("probe_radius_mm"));
        assert_eq!(Recording::parse(&text, "c.csv").unwrap(), rec);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.csv");
        rec.write(&path, false).unwrap();
        assert!(matches!(rec.write(&path, false), Err(RecordingError::WouldOverwrite { .. })));
    }
}
