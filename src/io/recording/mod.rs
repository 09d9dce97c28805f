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
//! accepts, and writes atomically. The stages are private files: `read`
//! (preamble, header and rows), `validate` (the rules values are checked
//! against) and `write` (file text and the atomic write).

use std::path::PathBuf;

mod read;
#[cfg(test)]
mod tests;
mod validate;
mod write;

use validate::same_key;
use write::format_float;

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
/// Project extension: bulk indentation of a thick specimen (see [`Rig::Bulk`]).
const GEOMETRY_BULK_SPHERE: &str = "bulk-sphere";
const GEOMETRY_BULK_PUNCH: &str = "bulk-punch";
const KEY_INDENTER: &str = "indenter_radius_mm";
const KEY_THICKNESS: &str = "specimen_thickness_mm";
const KEY_BASE: &str = "base";
/// Keys the writer takes from the typed fields, in the order it writes them.
const TYPED_KEYS: [&str; 11] = [
    KEY_VERSION,
    KEY_GEOMETRY,
    KEY_CAPSULE,
    KEY_PRESTRETCH,
    KEY_INDENTER,
    KEY_THICKNESS,
    KEY_BASE,
    KEY_PROBE,
    KEY_CLAMP,
    KEY_SAMPLE,
    KEY_RATE,
];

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
    /// A rigid indenter pressed into a thick specimen (`# geometry:
    /// bulk-sphere` or `bulk-punch`): `displacement_mm` is the indentation
    /// depth from first contact and `force_N` the indenter force. The probe
    /// and clamp radii do not apply (0).
    Bulk(BulkRig),
}

/// The indenter and specimen of a bulk-indentation recording.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BulkRig {
    /// Sphere or flat cylindrical punch.
    pub shape: BulkShape,
    /// Sphere radius `R`, or punch radius `a` (`# indenter_radius_mm`).
    pub indenter_radius_mm: f64,
    /// Specimen thickness `h` (`# specimen_thickness_mm`); `None`: a half-space.
    pub specimen_thickness_mm: Option<f64>,
    /// How the specimen's underside is held (`# base`, default bonded).
    pub base: Base,
}

/// The indenter of a bulk recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BulkShape {
    /// A rigid sphere (`bulk-sphere`).
    Sphere,
    /// A rigid flat-ended cylinder (`bulk-punch`).
    Punch,
}

/// The specimen's underside in a bulk recording (`# base:`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Base {
    /// Glued to the rigid substrate (`bonded`).
    Bonded,
    /// Free to slide on a lubricated substrate (`sliding`).
    Sliding,
}

impl BulkShape {
    /// The `# geometry:` value.
    pub fn id(self) -> &'static str {
        match self {
            BulkShape::Sphere => GEOMETRY_BULK_SPHERE,
            BulkShape::Punch => GEOMETRY_BULK_PUNCH,
        }
    }
}

impl Base {
    /// The `# base:` value.
    pub fn id(self) -> &'static str {
        match self {
            Base::Bonded => "bonded",
            Base::Sliding => "sliding",
        }
    }

    /// Parses `bonded` or `sliding` (case and spaces ignored).
    pub fn parse(text: &str) -> Option<Base> {
        match text.trim().to_ascii_lowercase().as_str() {
            "bonded" => Some(Base::Bonded),
            "sliding" => Some(Base::Sliding),
            _ => None,
        }
    }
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
    // The OS error is in the message, not also a `source` (printed twice).
    #[error("{}: cannot read: {error}", path.display())]
    Io { path: PathBuf, error: std::io::Error },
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
    #[error("{}: cannot write: {error}", path.display())]
    Write { path: PathBuf, error: std::io::Error },
    #[error("{}: file exists; refusing to overwrite it", path.display())]
    WouldOverwrite { path: PathBuf },
    #[error("{file}:{line}: key `geometry`: unknown geometry `{value}` (known: indentation, compression, bulk-sphere, bulk-punch)")]
    UnknownGeometry { file: String, line: usize, value: String },
    #[error("{file}:{line}: key `prestretch`: a pre-inflation stretch must lie in [1, 3), got {value}")]
    BadPrestretch { file: String, line: usize, value: f64 },
    #[error("{file}:{line}: column `{column}`: plate approach {value} mm is not less than the capsule's diameter {diameter} mm")]
    ApproachBeyondDiameter { file: String, line: usize, column: String, value: f64, diameter: f64 },
    #[error("{file}:{line}: key `base`: unknown base `{value}` (known: bonded, sliding)")]
    UnknownBase { file: String, line: usize, value: String },
}

impl Recording {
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

    /// New bulk-indentation recording (`# geometry: bulk-sphere|bulk-punch`):
    /// indentation depth (mm) from first contact and indenter force (N).
    pub fn new_bulk(rig: BulkRig, depth_mm: Vec<f64>, force_n: Vec<f64>) -> Recording {
        let mut rec = Recording::new(0.0, 0.0, depth_mm, force_n);
        rec.metadata = vec![(KEY_VERSION.to_string(), FORMAT_VERSION.to_string())];
        rec.rig = Rig::Bulk(rig);
        rec
    }

    /// For a compression recording, the dimensionless approach of each row,
    /// `α = d/(2 r0 λs)`; `None` for indentation.
    pub fn approach(&self) -> Option<Vec<f64>> {
        match self.rig {
            Rig::Indentation | Rig::Bulk(_) => None,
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
        } else if let Rig::Bulk(bulk) = &mut self.rig {
            if same_key(key, KEY_INDENTER) {
                bulk.indenter_radius_mm = number.unwrap_or(bulk.indenter_radius_mm);
            } else if same_key(key, KEY_THICKNESS) {
                bulk.specimen_thickness_mm = number.or(bulk.specimen_thickness_mm);
            } else if same_key(key, KEY_BASE) {
                bulk.base = Base::parse(value).unwrap_or(bulk.base);
            }
        } else if let Rig::Compression { capsule_radius_mm, prestretch } = &mut self.rig {
            if same_key(key, KEY_CAPSULE) {
                *capsule_radius_mm = number.unwrap_or(*capsule_radius_mm);
            } else if same_key(key, KEY_PRESTRETCH) {
                *prestretch = number.unwrap_or(*prestretch);
            }
        }
    }
}
