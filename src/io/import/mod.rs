//! Machine exports in: this room turns the files testing machines write
//! (Instron Bluehill CSV, Zwick/Roell testXpert xlsx and CSV/TXT, Mach-1
//! and CellScale text, any CSV/TSV) into keyhole recordings, with
//! provenance. The stages are one file each: [`sniff`] (which format),
//! [`table`] (the tolerant reader: encodings, line ends, delimiters,
//! quotes, decimal commas, thousands separators, units rows, repeated
//! headers), one reader per vendor, [`columns`] (which column is what,
//! named by header or flag), [`units`] (conversion to s, mm, N),
//! [`sign`] (`--invert`), [`contact`] (`--contact`, first contact from the
//! noise floor) and [`provenance`] (the `# source_*` lines). It reads and
//! converts; it fits nothing, and every error names the file, line and
//! column.

pub mod cellscale;
pub mod columns;
pub mod contact;
pub mod generic;
pub mod instron;
pub mod mach1;
pub mod provenance;
pub mod sign;
pub mod sniff;
pub mod table;
pub mod units;
pub mod zwick;

pub use columns::{ColumnChoice, ColumnRef};
pub use contact::{Contact, ContactPoint};
pub use sign::Invert;
pub use table::Decimal;
pub use zwick::SheetChoice;

use crate::io::recording::{BulkRig, Recording, RecordingError};
use std::path::Path;

/// The export formats (`--format`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Format {
    #[default]
    Auto,
    Instron,
    Zwick,
    Mach1,
    CellScale,
    Csv,
}

impl Format {
    /// The name written in `# source_format`.
    pub fn id(self) -> &'static str {
        match self {
            Format::Auto => "auto",
            Format::Instron => "instron-bluehill-csv",
            Format::Zwick => "zwick-testxpert",
            Format::Mach1 => "mach1-text",
            Format::CellScale => "cellscale-csv",
            Format::Csv => "generic-csv",
        }
    }
}

/// The experiment the recording describes (the geometry flags).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Setup {
    /// A clamped membrane under a flat probe.
    Indentation { probe_radius_mm: f64, clamp_radius_mm: f64 },
    /// A capsule between parallel plates.
    Compression { capsule_radius_mm: f64, prestretch: f64 },
    /// A thick specimen under a sphere or flat punch.
    Bulk(BulkRig),
}

/// Everything `keyhole import` can be told.
#[derive(Debug, Clone)]
pub struct ImportOptions {
    pub format: Format,
    pub sheet: Option<SheetChoice>,
    pub columns: ColumnChoice,
    pub invert: Invert,
    pub contact: Contact,
    /// `None`: sniff the decimal mark.
    pub decimal: Option<Decimal>,
    pub setup: Setup,
}

/// One imported recording and what was done to make it.
#[derive(Debug, Clone)]
pub struct Imported {
    pub recording: Recording,
    /// Human-readable notes (sign change, contact, skipped lines).
    pub notes: Vec<String>,
    /// The sheet it came from (workbooks).
    pub sheet: Option<String>,
}

/// Why an export could not be imported; each message names the file and,
/// where it applies, the line (or sheet row) and column.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    #[error("{}: {source}", path.display())]
    Io {
        path: std::path::PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}: cannot read as {format}: {reason}")]
    Unreadable { file: String, format: &'static str, reason: String },
    #[error("{place}: {what} (header: {header})")]
    NoColumn { place: String, what: String, header: String },
    #[error("{place}: column {column}: `{value}`: {reason}")]
    Cell { place: String, column: String, value: String, reason: String },
    #[error("{place}: column `{column}`: unknown unit `{unit}`: {why}; set the units with --units TIME,LENGTH,FORCE (e.g. --units s,mm,N)")]
    UnknownUnit { place: String, column: String, unit: String, why: String },
    #[error("{place}: column `{column}` states no unit (none in the header or a units row); give them with --units TIME,LENGTH,FORCE (e.g. --units s,mm,N)")]
    MissingUnit { place: String, column: String },
    #[error("{place}: column `{column}`: time goes back from {previous} s to {value} s (time must not decrease; two tests in one file? split it, or choose a sheet with --sheet)")]
    TimeBackwards { place: String, column: String, previous: f64, value: f64 },
    #[error("{file}: {reason}")]
    Data { file: String, reason: String },
    #[error(transparent)]
    Recording(#[from] RecordingError),
}

/// Imports the export at `path` (several recordings for `--sheet all`).
pub fn import_file(path: &Path, options: &ImportOptions) -> Result<Vec<Imported>, ImportError> {
    let bytes = std::fs::read(path).map_err(|source| ImportError::Io { path: path.to_path_buf(), source })?;
    import_bytes(&bytes, &path.display().to_string(), options)
}

/// Imports an export held in memory; `file` names it in messages and in `# source_file`.
pub fn import_bytes(bytes: &[u8], file: &str, options: &ImportOptions) -> Result<Vec<Imported>, ImportError> {
    let workbook = sniff::is_workbook(bytes);
    let (text, encoding) = if workbook { (String::new(), "xlsx") } else { table::decode(bytes) };
    let format = match options.format {
        Format::Auto => sniff::detect(bytes, (!workbook).then_some(text.as_str())),
        f => f,
    };
    let unreadable = |reason: String| ImportError::Unreadable { file: file.to_string(), format: format.id(), reason };
    if options.sheet.is_some() && !workbook {
        return Err(ImportError::Data {
            file: file.to_string(),
            reason: "--sheet applies to workbooks (.xlsx) only".into(),
        });
    }
    let tables = if workbook {
        if !matches!(format, Format::Zwick | Format::Csv) {
            return Err(unreadable("the file is a workbook; use --format zwick (or auto)".into()));
        }
        zwick::read_xlsx(bytes, options.sheet.as_ref()).map_err(unreadable)?
    } else {
        let mut t = match format {
            Format::Instron => instron::read(&text),
            Format::Zwick => zwick::read_text(&text),
            Format::Mach1 => mach1::read(&text),
            Format::CellScale => cellscale::read(&text),
            Format::Csv | Format::Auto => generic::read(&text),
        }
        .map_err(unreadable)?;
        if let Some(d) = options.decimal {
            t.decimal = d;
        }
        vec![t]
    };
    tables.iter().map(|t| convert(t, file, format, encoding, options)).collect()
}

/// One table to one recording: columns, units, time order, sign, contact,
/// provenance, geometry; the result passes the recording validator.
fn convert(
    table: &table::Table,
    file: &str,
    format: Format,
    encoding: &str,
    options: &ImportOptions,
) -> Result<Imported, ImportError> {
    let mut ch = columns::extract(table, file, &options.columns)?;
    if let Some(time) = &ch.time {
        for (i, w) in time.values.windows(2).enumerate() {
            if w[1] < w[0] {
                return Err(ImportError::TimeBackwards {
                    place: table.place(file, ch.lines[i + 1]),
                    column: crate::io::echo::echo(&time.header),
                    previous: w[0],
                    value: w[1],
                });
            }
        }
    }
    if ch.lines.len() < 3 {
        return Err(ImportError::Data {
            file: file.to_string(),
            reason: format!("only {} data rows; a recording needs at least 3", ch.lines.len()),
        });
    }
    let mut displacement = std::mem::take(&mut ch.displacement.values);
    let mut force = std::mem::take(&mut ch.force.values);
    let sign = sign::apply(options.invert, &mut displacement, &mut force);
    let mut notes = vec![sign.how.clone()];
    let contact = match options.contact {
        Contact::None => None,
        Contact::At(mm) => Some(ContactPoint {
            index: displacement.iter().position(|&d| d >= mm).unwrap_or(0),
            shift_mm: mm,
            uncertainty_mm: 0.0,
            baseline_n: 0.0,
            noise_n: 0.0,
            method: format!("given: --contact {mm}"),
        }),
        Contact::Auto => Some(contact::detect(&displacement, &force).ok_or_else(|| ImportError::Data {
            file: file.to_string(),
            reason: "--contact auto: the force never rises clearly above its noise floor; give --contact <mm> or --contact none".into(),
        })?),
    };
    let start = contact.as_ref().map_or(0, |c| c.index);
    if let Some(c) = &contact {
        notes.push(format!(
            "contact at {:.6} mm ± {:.2e} mm (row {}, line {}); force tare {:.4e} N; {} approach rows dropped",
            c.shift_mm,
            c.uncertainty_mm,
            c.index + 1,
            ch.lines[c.index],
            c.baseline_n,
            c.index
        ));
    }
    let shift = contact.as_ref().map_or(0.0, |c| c.shift_mm);
    let tare = contact.as_ref().map_or(0.0, |c| c.baseline_n);
    let d: Vec<f64> = displacement[start..].iter().map(|v| v - shift).collect();
    let f: Vec<f64> = force[start..].iter().map(|v| v - tare).collect();
    let mut rec = match options.setup {
        Setup::Indentation { probe_radius_mm, clamp_radius_mm } => {
            Recording::new(probe_radius_mm, clamp_radius_mm, d, f)
        }
        Setup::Compression { capsule_radius_mm, prestretch } => {
            Recording::new_compression(capsule_radius_mm, prestretch, d, f)
        }
        Setup::Bulk(rig) => Recording::new_bulk(rig, d, f),
    };
    rec.time_s = ch.time.as_ref().map(|t| t.values[start..].to_vec());
    for (k, v) in provenance::lines(file, format.id(), table, &ch, &sign, contact.as_ref(), start, encoding) {
        rec.metadata.push((k, v));
    }
    let vendor = provenance::vendor_fields(&table.meta);
    rec.sample = vendor.sample.or_else(|| table.sheet.clone());
    if vendor.rate_mm_per_s.is_some() {
        rec.rate_mm_per_s = vendor.rate_mm_per_s;
    }
    if table.repeated_headers > 0 {
        notes.push(format!("{} repeated header block(s) skipped", table.repeated_headers));
    }
    for s in table.skipped.iter().take(5) {
        notes.push(format!("{}: skipped non-data line {s}", file));
    }
    // The validator is the last word: what is imported reads back.
    let text = rec.to_csv_string();
    let checked = Recording::parse(&text, &format!("{file} (imported)"))?;
    Ok(Imported { recording: checked, notes, sheet: table.sheet.clone() })
}
